// The download list under the result: this result, and the same probe in the other formats,
// each rendered on its first click. One line of FORMATS adds a format to the list.
import { postRender } from './api.js';
import { downloadName, sameFormat, variant } from './requestdoc.js';
import { formatBytes } from './util.js';

export const FORMATS = [
  { label: 'PNG · horizontal cross', patch: { format: 'png', layout: 'cross-horizontal' } },
  { label: 'PNG · vertical cross', patch: { format: 'png', layout: 'cross-vertical' } },
  { label: 'PNG · equirect', patch: { format: 'png', layout: 'equirect' } },
  { label: 'ZIP · six PNG faces', patch: { format: 'png', layout: 'faces' } },
  { label: 'KTX2 · RGBA8 sRGB', patch: { format: 'ktx2' } },
  {
    label: 'KTX2 · RGBA16F, mips, zstd',
    patch: { format: 'ktx2', pixel: 'rgba16f', mipmaps: true, supercompression: 'zstd' },
  },
  { label: 'DDS · RGBA16F, mips', patch: { format: 'dds', pixel: 'rgba16f', mipmaps: true } },
  { label: 'SH · 9 coefficients (JSON)', patch: { format: 'sh' } },
];

// A link that renders `docFor` on its first click, then downloads the result.
function lazyLink(li, a, docFor) {
  a.href = '#';
  a.dataset.ready = 'false';
  a.title = 'Renders this variant on first click, then downloads it';
  a.addEventListener('click', async (e) => {
    if (a.dataset.ready === 'true') return;
    e.preventDefault();
    if (a.dataset.busy) return;
    a.dataset.busy = '1';
    const note = document.createElement('span');
    note.className = 'dl-note';
    note.textContent = ' rendering…';
    li.appendChild(note);
    try {
      const res = await postRender(docFor);
      if (!res.ok) {
        note.textContent = ` ${res.status}: ${res.problem.detail}`;
        return;
      }
      a.href = res.info.url;
      a.download = downloadName(res.info, docFor);
      a.dataset.ready = 'true';
      note.textContent = ` ${formatBytes(res.info.bytes)}`;
      a.click();
    } finally {
      delete a.dataset.busy;
    }
  });
}

export function renderDownloads(ul, info, doc) {
  ul.replaceChildren();
  const add = (label, docFor, ready) => {
    const li = document.createElement('li');
    const a = document.createElement('a');
    a.className = 'download';
    a.textContent = label;
    li.appendChild(a);
    if (ready) {
      a.href = ready.url;
      a.download = downloadName(ready, docFor);
      a.dataset.ready = 'true';
      const size = document.createElement('span');
      size.className = 'dl-note';
      size.textContent = ` ${formatBytes(ready.bytes)} · this result`;
      li.appendChild(size);
    } else lazyLink(li, a, docFor);
    ul.appendChild(li);
  };
  const own = FORMATS.find((v) => sameFormat(variant(doc, v.patch), doc));
  if (!own) add(`This result (.${info.extension})`, doc, info);
  for (const v of FORMATS) add(v.label, variant(doc, v.patch), v === own ? info : null);
}
