// What the page uploads for a set of dropped or picked files: a .glb as it is, or a .gltf
// with its .bin and images made self-contained. Hand-written (no npm at run time): packing
// only rewrites `buffers[].uri` and `images[].uri` into data: URIs, leaving every other byte
// of the JSON's meaning alone, so extensions that point into buffers keep working.

const GLB_MAGIC = 0x46546c67; // 'glTF', little-endian
export const GLB_TYPE = 'model/gltf-binary';
export const GLTF_TYPE = 'model/gltf+json';
const IMAGE_TYPES = { png: 'image/png', jpg: 'image/jpeg', jpeg: 'image/jpeg', webp: 'image/webp', ktx2: 'image/ktx2' };

export class PackError extends Error {}

const extension = (name) => name.slice(name.lastIndexOf('.') + 1).toLowerCase();
const baseName = (path) => path.slice(path.lastIndexOf('/') + 1);
const dirName = (path) => path.slice(0, path.lastIndexOf('/') + 1);

// 'a/./b/../c.bin' -> 'a/c.bin'; null when it climbs above the root.
function normalise(path) {
  const out = [];
  for (const part of path.split('/')) {
    if (part === '' || part === '.') continue;
    if (part === '..') {
      if (!out.length) return null;
      out.pop();
    } else out.push(part);
  }
  return out.join('/');
}

// An absolute URI (data:, http:, file: ...) is left as it is: the service answers for it.
const hasScheme = (uri) => /^[a-z][a-z0-9+.-]*:/i.test(uri);

async function isGlb(file) {
  if (file.size < 12) return false;
  const head = new DataView(await file.slice(0, 4).arrayBuffer());
  return head.getUint32(0, true) === GLB_MAGIC;
}

function dataUri(blob, type) {
  return new Promise((resolve, reject) => {
    const reader = new FileReader();
    reader.onload = () => resolve(reader.result);
    reader.onerror = () => reject(reader.error);
    reader.readAsDataURL(new Blob([blob], { type }));
  });
}

// entries: [{ file: File, path: 'folder/name.ext' }] (path is the name for picked files).
// Returns { body: Blob, type, name, packed: [paths], unused: [paths] } or throws PackError.
export async function packScene(entries) {
  const scenes = entries.filter((e) => ['glb', 'gltf'].includes(extension(e.path)));
  if (scenes.length === 0) {
    // A GLB under another name still counts.
    for (const e of entries) if (await isGlb(e.file)) scenes.push(e);
  }
  if (scenes.length === 0) {
    throw new PackError('No .glb or .gltf among the files: choose a .glb, or a .gltf with its files.');
  }
  if (scenes.length > 1) {
    throw new PackError(`One scene at a time: got ${scenes.map((e) => e.path).join(', ')}.`);
  }
  const main = scenes[0];
  const others = entries.filter((e) => e !== main);
  if (extension(main.path) === 'glb' || (await isGlb(main.file))) {
    return { body: main.file, type: GLB_TYPE, name: main.path, packed: [], unused: others.map((e) => e.path) };
  }
  const text = await main.file.text();
  let json;
  try {
    json = JSON.parse(text);
  } catch {
    json = null; // not JSON: sent unchanged, so that the service's answer names the problem
  }
  if (json === null || typeof json !== 'object' || Array.isArray(json)) {
    return { body: main.file, type: GLTF_TYPE, name: main.path, packed: [], unused: others.map((e) => e.path) };
  }
  const byPath = new Map(others.map((e) => [normalise(e.path), e]));
  const byName = new Map();
  for (const e of others) {
    const n = baseName(e.path);
    byName.set(n, byName.has(n) ? null : e); // null: two files of that name, ambiguous
  }
  const base = dirName(main.path);
  const used = new Set();
  const missing = [];
  const resolveUri = async (owner, where, fallbackType) => {
    const uri = owner.uri;
    if (typeof uri !== 'string' || hasScheme(uri)) return false;
    let relative;
    try {
      relative = decodeURIComponent(uri.split(/[?#]/)[0]);
    } catch {
      relative = uri;
    }
    const path = normalise(base + relative);
    const entry = (path !== null && byPath.get(path)) || byName.get(baseName(relative));
    if (!entry) {
      missing.push(`${where}: ${uri}`);
      return false;
    }
    used.add(entry);
    const type = owner.mimeType || fallbackType(entry.path);
    owner.uri = await dataUri(entry.file, type);
    return true;
  };
  let changed = false;
  for (const [i, buffer] of (Array.isArray(json.buffers) ? json.buffers : []).entries()) {
    if (buffer && typeof buffer === 'object') {
      changed = (await resolveUri(buffer, `buffers[${i}]`, () => 'application/octet-stream')) || changed;
    }
  }
  for (const [i, image] of (Array.isArray(json.images) ? json.images : []).entries()) {
    if (image && typeof image === 'object') {
      const type = (p) => IMAGE_TYPES[extension(p)] ?? 'application/octet-stream';
      changed = (await resolveUri(image, `images[${i}]`, type)) || changed;
    }
  }
  if (missing.length) {
    throw new PackError(
      `${baseName(main.path)} refers to files that were not given: ${missing.join('; ')}. ` +
        'Drop or choose the .gltf together with them (or their folder).',
    );
  }
  // Unchanged files go up byte for byte (their id is then the file's own SHA-256).
  const body = changed ? new Blob([JSON.stringify(json)], { type: GLTF_TYPE }) : main.file;
  return {
    body,
    type: GLTF_TYPE,
    name: main.path,
    packed: [...used].map((e) => e.path),
    unused: others.filter((e) => !used.has(e)).map((e) => e.path),
  };
}

// The files of a drop, folders walked (their paths relative to the drop), as entries.
export async function droppedEntries(dataTransfer) {
  const roots = [...(dataTransfer.items ?? [])]
    .filter((item) => item.kind === 'file')
    .map((item) => item.webkitGetAsEntry?.() ?? null);
  if (!roots.length || roots.some((r) => r === null)) {
    return [...dataTransfer.files].map((file) => ({ file, path: file.name }));
  }
  const out = [];
  const walk = async (entry, prefix) => {
    if (entry.isFile) {
      const file = await new Promise((resolve, reject) => entry.file(resolve, reject));
      out.push({ file, path: prefix + entry.name });
    } else if (entry.isDirectory) {
      const reader = entry.createReader();
      for (;;) {
        // readEntries answers in batches until an empty one.
        const batch = await new Promise((resolve, reject) => reader.readEntries(resolve, reject));
        if (!batch.length) break;
        for (const child of batch) await walk(child, `${prefix}${entry.name}/`);
      }
    }
  };
  for (const root of roots) await walk(root, '');
  return out;
}

export const pickedEntries = (files) => [...files].map((file) => ({ file, path: file.webkitRelativePath || file.name }));
