// The render request as the page edits it: the defaults the form shows, key order, and copies
// of a request delivered in another format.

// Defaults of renderer.request.RenderRequest for the fields the form shows.
export const DEFAULTS = {
  size: 256,
  position: [0, 0, 0],
  seam: 'fov',
  format: 'png',
  layout: 'cross-horizontal',
  pixel: 'rgba8',
  mipmaps: false,
  supercompression: 'none',
  filter: 'none',
  samples: 1,
  exposure: 1,
};
export const PNG_ONLY = ['layout'];
export const KTX2_ONLY = ['pixel', 'mipmaps', 'supercompression'];
const FORMAT_FIELDS = ['format', 'layout', 'pixel', 'mipmaps', 'supercompression'];
const KEY_ORDER = ['size', 'position', 'near', 'far', 'seam', 'format', 'layout', 'pixel',
  'mipmaps', 'supercompression', 'filter', 'samples', 'exposure', 'scene'];

// The service's own limit on SH probes (CUBEPROBE_MAX_SH_SIZE's default): SH needs no big cube.
export const MAX_SH_SIZE = 256;

// A copy of `doc` delivered another way: format fields replaced by `patch`, and the request
// kept valid for that format: "ggx" is a KTX2 chain only, "sh" takes no filter and has its
// own size limit (the coefficients barely change with the cube's size).
export function variant(doc, patch) {
  const d = structuredClone(doc);
  for (const k of FORMAT_FIELDS) delete d[k];
  const out = { ...d, ...patch };
  if (out.format === 'sh') {
    delete out.filter;
    if (typeof out.size === 'number' && out.size > MAX_SH_SIZE) out.size = MAX_SH_SIZE;
  } else if (out.filter === 'ggx' && out.format !== 'ktx2') delete out.filter;
  return ordered(out);
}

function formatOf(doc) {
  return Object.fromEntries(FORMAT_FIELDS.map((k) => [k, doc[k] ?? DEFAULTS[k]]));
}

export function sameFormat(a, b) {
  const fa = formatOf(a);
  const fb = formatOf(b);
  if (fa.format !== fb.format) return false;
  const keys = fa.format === 'png' ? ['layout'] : KTX2_ONLY;
  return keys.every((k) => fa[k] === fb[k]);
}

export function ordered(doc) {
  const out = {};
  for (const k of KEY_ORDER) if (k in doc) out[k] = doc[k];
  for (const k of Object.keys(doc)) if (!(k in out)) out[k] = doc[k];
  return out;
}

export function downloadName(info, doc) {
  const f = formatOf(doc);
  let kind = f.format === 'png' ? f.layout : `${f.pixel}${f.mipmaps ? '-mips' : ''}`;
  if (f.format === 'sh') kind = 'sh';
  const filter = doc.filter && doc.filter !== 'none' && f.format !== 'sh' ? `-${doc.filter}` : '';
  return `probe-${info.size}-${kind}${filter}-${info.key.slice(0, 12)}.${info.extension}`;
}
