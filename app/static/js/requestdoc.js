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
  samples: 1,
  exposure: 1,
};
export const PNG_ONLY = ['layout'];
export const KTX2_ONLY = ['pixel', 'mipmaps', 'supercompression'];
const FORMAT_FIELDS = ['format', 'layout', 'pixel', 'mipmaps', 'supercompression'];
const KEY_ORDER = ['size', 'position', 'near', 'far', 'seam', 'format', 'layout', 'pixel',
  'mipmaps', 'supercompression', 'samples', 'exposure', 'scene'];

// A copy of `doc` delivered another way: format fields replaced by `patch`.
export function variant(doc, patch) {
  const d = structuredClone(doc);
  for (const k of FORMAT_FIELDS) delete d[k];
  return ordered({ ...d, ...patch });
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
  const kind = f.format === 'png' ? f.layout : `${f.pixel}${f.mipmaps ? '-mips' : ''}`;
  return `probe-${info.size}-${kind}-${info.key.slice(0, 12)}.${info.extension}`;
}
