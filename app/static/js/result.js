// The result panel: the facts of a render, its picture (the PNG itself, or the faces drawn
// as a cross), the download list, and the probe the viewer shows for it.
import { fetchStored, postRender } from './api.js';
import { renderDownloads } from './downloads.js';
import { crossBlob, LAYOUTS, probeFromImage, probeFromKtx2 } from './probe.js';
import { variant } from './requestdoc.js';
import { $, formatBytes } from './util.js';

let resultUrl = null;

export async function companionProbe(doc, signal) {
  // Equirect PNGs and face ZIPs are not sliced here: the viewer asks for the same probe as
  // an RGBA8 KTX2 (cached by the service like any render).
  const res = await postRender(variant(doc, { format: 'ktx2' }), signal);
  if (!res.ok) throw new Error(`${res.status} ${res.problem.detail}`);
  return probeFromKtx2(await (await fetchStored(res.info.url, signal)).arrayBuffer(), 'ktx2 (companion)');
}

export async function probeFor(info, doc, signal) {
  if (info.extension === 'ktx2') {
    return probeFromKtx2(await (await fetchStored(info.url, signal)).arrayBuffer(), 'ktx2');
  }
  if (info.extension === 'png' && LAYOUTS[info.layout]) {
    const blob = await (await fetchStored(info.url, signal)).blob();
    return probeFromImage(blob, info.layout, info.seam, `png ${info.layout}`);
  }
  return companionProbe(doc, signal);
}

// Returns the probe when it had to build one (KTX2 or companion), else null.
export async function showResult(info, doc, signal) {
  let builtProbe = null;
  $('#result').hidden = false;
  $('#result-empty').hidden = true;
  $('#result-key').textContent = info.key;
  $('#result-bytes').textContent = `${formatBytes(info.bytes)} (${info.bytes.toLocaleString('en')} bytes)`;
  $('#result-bytes').dataset.bytes = String(info.bytes);
  $('#result-render-ms').textContent = `${info.render_ms.toFixed(1)} ms render + ${info.encode_ms.toFixed(1)} ms encode`;
  const cache = $('#result-cache');
  cache.textContent = info.cache;
  cache.dataset.cache = info.cache;
  $('#result-what').textContent = [
    `${info.size}²`,
    `seam ${info.seam}`,
    info.format === 'png' ? info.layout : `ktx2 ${info.pixel}`,
    info.content_type,
  ].join(' · ');
  // The picture: the file itself when it is an image, else the faces drawn as a cross.
  let blob;
  const img = $('#result-image');
  if (info.extension === 'png') {
    blob = await (await fetchStored(info.url, signal)).blob();
    img.alt = `${info.layout} of probe ${info.key.slice(0, 12)}`;
  } else {
    let probe;
    if (info.extension === 'ktx2') {
      probe = probeFromKtx2(await (await fetchStored(info.url, signal)).arrayBuffer());
    } else {
      probe = await companionProbe(doc, signal);
    }
    builtProbe = probe;
    blob = await crossBlob(probe);
    img.alt = `faces of probe ${info.key.slice(0, 12)}, drawn as a horizontal cross`;
  }
  if (resultUrl) URL.revokeObjectURL(resultUrl);
  resultUrl = URL.createObjectURL(blob);
  await new Promise((resolve) => {
    img.onload = resolve;
    img.onerror = resolve;
    img.src = resultUrl;
  });
  img.dataset.key = info.key;
  $('#result-caption').textContent =
    info.extension === 'png' ? `${info.layout}, as stored` : 'faces drawn as a horizontal cross';
  renderDownloads($('#downloads'), info, doc);
  return builtProbe;
}
