// cubeprobe-babylon.js: load cubeprobe probes into Babylon.js with one call.
//
//   import * as BABYLON from '@babylonjs/core';
//   import { loadProbe } from '/static/cubeprobe-babylon.js';
//   const probe = await loadProbe('/cubemap/KEY.ktx2', { BABYLON, scene });
//   material.reflectionTexture = probe;           // or scene.environmentTexture = probe
//
// Written against Babylon.js's public API of 6.0 and later (CubeTexture's creation options
// with `buffer` and `forcedExtension`, its DDS loader with DX10 RGBA16F); tested with
// @babylonjs/core 9.37.1. `BABYLON` is the caller's namespace (or any object with
// CubeTexture): the module imports nothing by itself, and ktx-parse / fzstd (KTX2 only) are
// imported on demand from next to this file unless `ktxParse` / `zstdDecompress` (or their
// URLs) are given, so a copy of this one file works anywhere.
//
// Why not Babylon's own loaders or RawCubeTexture. Babylon's KTX2 loader does not take
// cubeprobe's uncompressed KTX2 cube (9.37.1: "Textures type does not support cascades").
// RawCubeTexture's public API uploads level 0 only: in 9.37.1 `updateRawCubeTexture`'s
// `level` argument uploads with the level-0 size under WebGL and is ignored under WebGPU,
// and `createRawCubeTextureFromUrl`'s mip generator passes the face index as the GL target.
// Babylon's DDS loader, public and on both engines, uploads every level of an uncompressed
// cube, half floats as half floats. So a KTX2 probe is rewritten here, in memory, into the
// DDS cube cubeprobe itself writes (renderer/encode/dds.py), and a DDS probe goes in as it is.
//
// Orientation. Babylon's world is left-handed and it samples cube maps by the OpenGL table
// in that world; cubeprobe's KTX2 faces follow the OpenGL table in its right-handed world
// (docs/outputs.md: Conventions) and its DDS faces are stored left-handed. So the KTX2 cube goes in
// mirrored (+X and -X swapped, every face mirrored left to right), which makes it the DDS
// cube: either way, Babylon's lookup along (x, y, z) shows what the probe saw along
// (-x, y, z), where Babylon's glTF loader puts that part of a right-handed scene.
//
// Colour. rgba8 probes hold sRGB bytes: the texture keeps Babylon's default gammaSpace =
// true, so PBR materials decode them to linear and StandardMaterial shows them as they are.
// rgba16f probes hold linear values: gammaSpace = false, so StandardMaterial encodes them.

export const SUPPORTED_BABYLON = '6.0 - 9.37 (tested with @babylonjs/core 9.37.1)';

const KTX2_MAGIC = [0xab, 0x4b, 0x54, 0x58, 0x20, 0x32, 0x30, 0xbb];
const VK_R8G8B8A8_SRGB = 43;
const VK_R16G16B16A16_SFLOAT = 97;
const DXGI_R16G16B16A16_FLOAT = 10;
const SEAM_KEY = 'cubeprobe.seam';
let loads = 0; // a fresh name per load: Babylon caches cube textures by name

async function bytesOf(source) {
  if (source instanceof ArrayBuffer) return new Uint8Array(source);
  if (ArrayBuffer.isView(source)) {
    return new Uint8Array(source.buffer, source.byteOffset, source.byteLength);
  }
  const response = await fetch(source);
  if (!response.ok) throw new Error(`cubeprobe: ${source}: HTTP ${response.status}`);
  return new Uint8Array(await response.arrayBuffer());
}

function moduleUrl(name) {
  return new URL(name, import.meta.url).href;
}

function isKtx2(bytes) {
  return KTX2_MAGIC.every((b, i) => bytes[i] === b);
}

function isDds(bytes) {
  return bytes[0] === 0x44 && bytes[1] === 0x44 && bytes[2] === 0x53 && bytes[3] === 0x20;
}

// --- KTX2 -> { size, pixel, seam, levels: [Uint8Array of the 6 faces, largest first] }

async function readKtx2(bytes, options) {
  const ktx = options.ktxParse ?? (await import(options.ktxParseUrl ?? moduleUrl('./vendor/ktx-parse/ktx-parse.js')));
  const container = ktx.read(bytes);
  const pixel = { [VK_R8G8B8A8_SRGB]: 'rgba8', [VK_R16G16B16A16_SFLOAT]: 'rgba16f' }[container.vkFormat];
  if (!pixel || container.faceCount !== 6) {
    throw new Error('cubeprobe: not a cubeprobe cube map (RGBA8 sRGB or RGBA16F, six faces)');
  }
  let unzstd = null;
  if (container.supercompressionScheme === 2) {
    unzstd = options.zstdDecompress
      ?? (await import(options.zstdUrl ?? moduleUrl('./vendor/fzstd/fzstd.js'))).decompress;
  } else if (container.supercompressionScheme !== 0) {
    throw new Error(`cubeprobe: unsupported supercompression ${container.supercompressionScheme}`);
  }
  const levels = container.levels.map((level) => (unzstd ? unzstd(level.levelData) : level.levelData));
  return { size: container.pixelWidth, pixel, seam: ktx2Seam(bytes), levels };
}

// The `cubeprobe.seam` key/value entry (KTX 2.0 section 3.11: u32 length, key NUL value).
function ktx2Seam(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let at = view.getUint32(56, true);
  const end = at + view.getUint32(60, true);
  const decoder = new TextDecoder();
  while (at + 4 <= end) {
    const length = view.getUint32(at, true);
    const entry = bytes.subarray(at + 4, at + 4 + length);
    const nul = entry.indexOf(0);
    if (decoder.decode(entry.subarray(0, nul)) === SEAM_KEY) {
      return JSON.parse(decoder.decode(entry.subarray(nul + 1)).replace(/\0+$/, ''));
    }
    at += 4 + length + ((4 - (length % 4)) % 4);
  }
  return null;
}

// --- the DDS cube cubeprobe writes: legacy A8R8G8B8 or DX10 RGBA16F, left-handed faces,
// each face's mip chain before the next face (DDS programming guide, "Cube maps")

function ddsHeader(size, levels, pixel) {
  const dx10 = pixel === 'rgba16f';
  const header = new DataView(new ArrayBuffer(dx10 ? 148 : 128));
  const put = (offset, value) => header.setUint32(offset, value >>> 0, true);
  put(0, 0x20534444); // 'DDS '
  put(4, 124);
  put(8, 0x1 | 0x2 | 0x4 | 0x1000 | 0x8 | (levels > 1 ? 0x20000 : 0)); // CAPS HEIGHT WIDTH PIXELFORMAT PITCH MIPMAPCOUNT
  put(12, size);
  put(16, size);
  put(20, size * (dx10 ? 8 : 4));
  put(28, levels);
  put(76, 32);
  if (dx10) {
    put(80, 0x4); // DDPF_FOURCC
    put(84, 0x30315844); // 'DX10'
  } else {
    put(80, 0x40 | 0x1); // DDPF_RGB | DDPF_ALPHAPIXELS
    put(88, 32);
    put(92, 0x00ff0000); put(96, 0x0000ff00); put(100, 0x000000ff); put(104, 0xff000000);
  }
  put(108, 0x8 | 0x1000 | (levels > 1 ? 0x400000 : 0)); // COMPLEX TEXTURE MIPMAP
  put(112, 0x200 | 0xfc00); // DDSCAPS2_CUBEMAP and all six faces
  if (dx10) {
    put(128, DXGI_R16G16B16A16_FLOAT);
    put(132, 3); // D3D10_RESOURCE_DIMENSION_TEXTURE2D
    put(136, 0x4); // D3D10_RESOURCE_MISC_TEXTURECUBE
    put(140, 1);
  }
  return new Uint8Array(header.buffer);
}

// KTX2 face `from` of one level, mirrored left to right, into the DDS face slot at `out`.
function mirroredFace(src, from, n, texel, dst, at, bgra) {
  const row = n * texel;
  const base = from * n * row;
  for (let y = 0; y < n; y++) {
    for (let x = 0; x < n; x++) {
      const s = base + y * row + x * texel;
      const d = at + y * row + (n - 1 - x) * texel;
      for (let k = 0; k < texel; k++) dst[d + k] = src[s + k];
      if (bgra) { dst[d] = src[s + 2]; dst[d + 2] = src[s]; }
    }
  }
}

function ddsOfKtx2(probe) {
  const texel = probe.pixel === 'rgba8' ? 4 : 8;
  const header = ddsHeader(probe.size, probe.levels.length, probe.pixel);
  const sizes = probe.levels.map((_, i) => Math.max(1, probe.size >> i));
  const total = header.length + 6 * sizes.reduce((sum, n) => sum + n * n * texel, 0);
  const out = new Uint8Array(total);
  out.set(header);
  let at = header.length;
  for (const from of [1, 0, 2, 3, 4, 5]) { // -X into the +X slot and back: left-handed
    probe.levels.forEach((data, i) => {
      const n = sizes[i];
      if (data.byteLength !== 6 * n * n * texel) throw new Error(`cubeprobe: KTX2 level ${i} has ${data.byteLength} bytes`);
      mirroredFace(data, from, n, texel, out, at, texel === 4);
      at += n * n * texel;
    });
  }
  return out;
}

// A few DDS header fields: the probe's pixel type, size and level count, and whether it is a
// cube with six faces (Babylon would otherwise load it as something else).
function ddsInfo(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const u32 = (offset) => view.getUint32(offset, true);
  if (bytes.byteLength < 128) throw new Error('cubeprobe: the DDS file is truncated');
  if ((u32(112) & 0xfe00) !== 0xfe00) throw new Error('cubeprobe: the DDS file is not a cube map with six faces');
  const dx10 = (u32(80) & 0x4) !== 0 && u32(84) === 0x30315844;
  let pixel;
  if (dx10 && bytes.byteLength >= 148 && u32(128) === DXGI_R16G16B16A16_FLOAT) pixel = 'rgba16f';
  else if (!dx10 && u32(88) === 32 && u32(92) === 0xff0000 && u32(96) === 0xff00 && u32(100) === 0xff) pixel = 'rgba8';
  else throw new Error('cubeprobe: only A8R8G8B8 and RGBA16F DDS cube maps are read');
  return { size: u32(16), pixel, levels: u32(8) & 0x20000 ? Math.max(1, u32(28)) : 1, seam: null };
}

/**
 * The DDS file of a cubeprobe KTX2 cube (URL, ArrayBuffer or typed array): the bytes the
 * service sends for the same request with `format: "dds"`, for engines that import DDS.
 * options: ktxParse / ktxParseUrl, zstdDecompress / zstdUrl.
 */
export async function ktx2ToDds(source, options = {}) {
  const bytes = await bytesOf(source);
  if (!isKtx2(bytes)) throw new Error('cubeprobe: not a KTX2 file');
  return ddsOfKtx2(await readKtx2(bytes, options));
}

/**
 * Load a cubeprobe KTX2 or DDS cube map as a Babylon CubeTexture with every mip level.
 * source: URL, ArrayBuffer or typed array. options: { BABYLON (required), scene (required),
 * ktxParse / ktxParseUrl, zstdDecompress / zstdUrl, seam ('fov' | 'none': for DDS files,
 * which do not record it; KTX2 files do), name }. Resolves once the texture is ready.
 * texture.metadata.cubeprobe = { size, pixel, levels, seam, lookupScales, loader }.
 */
export async function loadProbe(source, options = {}) {
  const BABYLON = options.BABYLON;
  if (!BABYLON || !BABYLON.CubeTexture) throw new Error('cubeprobe: pass { BABYLON }');
  if (!options.scene) throw new Error('cubeprobe: pass { scene }');
  const bytes = await bytesOf(source);
  let probe;
  let dds;
  let via;
  if (isKtx2(bytes)) {
    probe = await readKtx2(bytes, options);
    dds = ddsOfKtx2(probe);
    probe = { ...probe, levels: probe.levels.length };
    via = 'ktx-parse';
  } else if (isDds(bytes)) {
    probe = ddsInfo(bytes);
    dds = bytes;
    via = 'dds';
  } else {
    throw new Error('cubeprobe: neither a KTX2 nor a DDS file');
  }
  if (probe.size & (probe.size - 1)) {
    // Babylon's DDS loader halves a float width per level (9.37.1: 3 -> 1.5): a chain of
    // such a size never finishes loading, and what loads reads back black (tested at 48).
    throw new Error(`cubeprobe: Babylon's DDS loader does not load cube maps of ${probe.size} texels; ask for a power-of-two size`);
  }
  const name = options.name ?? `cubeprobe-${++loads}.dds`;
  const texture = await new Promise((resolve, reject) => {
    const cube = new BABYLON.CubeTexture(name, options.scene, {
      buffer: dds,
      forcedExtension: '.dds',
      noMipmap: false,
      onLoad: () => resolve(cube),
      onError: (message, exception) => reject(new Error(`cubeprobe: Babylon could not load the cube: ${message ?? exception}`)),
    });
  });
  texture.gammaSpace = probe.pixel === 'rgba8';
  return describe(texture, probe, via, options.seam);
}

function describe(texture, probe, via, seam) {
  const mode = probe.seam?.mode ?? seam ?? null; // a DDS carries no seam key: options.seam
  const lookupScales = Array.from({ length: probe.levels }, (_, i) => {
    const n = Math.max(1, probe.size >> i);
    return mode === 'fov' ? (n - 1) / n : 1;
  });
  texture.metadata = { ...(texture.metadata ?? {}), cubeprobe: { size: probe.size, pixel: probe.pixel, levels: probe.levels, seam: mode, lookupScales, loader: via } };
  return texture;
}
