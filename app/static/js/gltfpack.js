// What the page uploads for a set of dropped or picked files: a .glb as it is, or a .gltf
// with its .bin and images made self-contained. Hand-written (no npm at run time): packing
// only rewrites `buffers[].uri` and `images[].uri` into data: URIs, leaving the rest of the
// JSON alone (extensions that point into buffers keep working), and writes it as the CLI's
// renderer/scenefile.py does (pyjson.js), so both give a file the same bytes and id.
import { dumps, get, isObj, parse, PyJsonError, set } from './pyjson.js';

const GLB_MAGIC = 0x46546c67; // 'glTF', little-endian
export const GLB_TYPE = 'model/gltf-binary';
export const GLTF_TYPE = 'model/gltf+json';
const IMAGE_TYPES = { png: 'image/png', jpg: 'image/jpeg', jpeg: 'image/jpeg', webp: 'image/webp', ktx2: 'image/ktx2' };

export class PackError extends Error {}

const extension = (name) => {
  const base = name.slice(name.lastIndexOf('/') + 1);
  const dot = base.lastIndexOf('.');
  return dot > 0 ? base.slice(dot + 1).toLowerCase() : '';
};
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

// The base64 comes from the browser's encoder; the media type is written as given (a Blob
// would lower-case it).
function dataUri(blob, type) {
  return new Promise((resolve, reject) => {
    const reader = new FileReader();
    reader.onload = () => resolve(`data:${type};base64,${reader.result.slice(reader.result.indexOf(',') + 1)}`);
    reader.onerror = () => reject(reader.error);
    reader.readAsDataURL(blob);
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
    json = parse(text);
  } catch (err) {
    if (!(err instanceof PyJsonError)) throw err;
    json = null; // not JSON: sent unchanged, so that the service's answer names the problem
  }
  if (!isObj(json)) {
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
  let changed = false;
  for (const kind of ['buffers', 'images']) {
    const list = get(json, kind);
    if (!Array.isArray(list)) continue;
    for (const [i, owner] of list.entries()) {
      const uri = isObj(owner) ? get(owner, 'uri') : undefined;
      // data: stays; other absolute URIs are left for the service to refuse by name.
      if (typeof uri !== 'string' || hasScheme(uri)) continue;
      const where = `${kind}[${i}].uri`;
      if (uri.startsWith('/')) throw new PackError(`${where}: ${uri} is not a relative file URI.`);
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
        continue;
      }
      let type = 'application/octet-stream';
      if (kind === 'images') {
        const given = get(owner, 'mimeType');
        type = (typeof given === 'string' && given) || IMAGE_TYPES[extension(entry.path)];
        if (!type) throw new PackError(`${where}: unknown image type of ${entry.path}.`);
      }
      used.add(entry);
      set(owner, 'uri', await dataUri(entry.file, type));
      changed = true;
    }
  }
  if (missing.length) {
    throw new PackError(
      `${baseName(main.path)} refers to files that were not given: ${missing.join('; ')}. ` +
        'Drop or choose the .gltf together with them (or their folder).',
    );
  }
  // Unchanged files go up byte for byte (their id is then the file's own SHA-256).
  const body = changed ? new Blob([dumps(json)], { type: GLTF_TYPE }) : main.file;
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
