// cubeprobe-three.js: load cubeprobe probes into three.js with one call.
//
//   import * as THREE from 'three';
//   import { loadProbe, loadLightProbe } from '/static/cubeprobe-three.js';
//   const probe = await loadProbe('/cubemap/KEY.ktx2', { three: THREE });
//   scene.environment = scene.background = probe;
//   scene.add(await loadLightProbe('/probe-sh.json', { three: THREE }));
//
// Written against three.js's public API of r163 and later (SRGBColorSpace, CubeTexture with
// DataTexture faces and mipmaps, envMapRotation in the envmap shader chunk); tested with
// three 0.187.0. The module imports nothing by itself: `three` is the caller's THREE
// namespace, and ktx-parse / fzstd (KTX2 only) are imported on demand from next to this file
// unless `ktxParse` / `zstdDecompress` (or their URLs) are given, so a copy of this one file
// works anywhere.
//
// Orientation. cubeprobe's KTX2 faces follow the OpenGL cube-map table in its right-handed,
// +Y-up world (docs/outputs.md, Conventions), which is three.js's world too. three.js negates x
// when it samples a CubeTexture that is not a render target (cube images are taken to be
// left-handed, like DDS files, which cubeprobe writes left-handed), so loadProbe hands three
// the KTX2 cube mirrored (+X and -X swapped, every face mirrored left to right) and the DDS
// cube as it is: either way a lookup along world direction d shows what the probe saw along d.

export const SUPPORTED_THREE = 'r163 - r187 (tested with 0.187.0)';

const KTX2_MAGIC = [0xab, 0x4b, 0x54, 0x58, 0x20, 0x32, 0x30, 0xbb];
const VK_R8G8B8A8_SRGB = 43;
const VK_R16G16B16A16_SFLOAT = 97;
// VK_FORMAT_BC7_SRGB_BLOCK, _BC6H_UFLOAT_BLOCK, _ASTC_4x4_SRGB_BLOCK
const VK_BLOCK = { 146: 'bc7', 143: 'bc6h', 158: 'astc-4x4' };
const DXGI_R16G16B16A16_FLOAT = 10;
const BLOCK_PIXELS = { bc7: true, bc6h: true, 'astc-4x4': true };
const SEAM_KEY = 'cubeprobe.seam';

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

// --- containers -> { size, pixel, seam, levels: [typed array of 6 faces, largest first] }

function isKtx2(bytes) {
  return KTX2_MAGIC.every((b, i) => bytes[i] === b);
}

function isDds(bytes) {
  return bytes[0] === 0x44 && bytes[1] === 0x44 && bytes[2] === 0x53 && bytes[3] === 0x20;
}

async function readKtx2(bytes, options) {
  const ktx = options.ktxParse ?? (await import(options.ktxParseUrl ?? moduleUrl('./vendor/ktx-parse/ktx-parse.js')));
  const container = ktx.read(bytes);
  const pixel = { [VK_R8G8B8A8_SRGB]: 'rgba8', [VK_R16G16B16A16_SFLOAT]: 'rgba16f', ...VK_BLOCK }[container.vkFormat];
  if (!pixel || container.faceCount !== 6) {
    throw new Error('cubeprobe: not a cubeprobe cube map (RGBA8 sRGB, RGBA16F, BC7, BC6H or ASTC 4x4; six faces)');
  }
  let unzstd = null;
  if (container.supercompressionScheme === 2) {
    unzstd = options.zstdDecompress
      ?? (await import(options.zstdUrl ?? moduleUrl('./vendor/fzstd/fzstd.js'))).decompress;
  } else if (container.supercompressionScheme !== 0) {
    throw new Error(`cubeprobe: unsupported supercompression ${container.supercompressionScheme}`);
  }
  const levels = container.levels.map((level) => {
    const raw = unzstd ? unzstd(level.levelData) : level.levelData;
    const copy = raw.slice(); // own, aligned buffer
    return pixel === 'rgba16f' ? new Uint16Array(copy.buffer) : copy;
  });
  return { size: container.pixelWidth, pixel, seam: ktx2Seam(bytes), levels, leftHanded: false };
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

// DDS as cubeprobe writes it (renderer/encode/dds.py): legacy A8R8G8B8 or DX10 RGBA16F, a
// cube with each face's mip chain before the next face. Parsed here (a few fields) because
// three's DDSLoader reads no float DDS and lives outside the THREE namespace.
function readDds(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const u32 = (offset) => view.getUint32(offset, true);
  const size = u32(16);
  const levelCount = u32(8) & 0x20000 ? Math.max(1, u32(28)) : 1;
  const cube = (u32(112) & 0xfe00) === 0xfe00;
  const dx10 = (u32(80) & 0x4) !== 0 && u32(84) === 0x30315844; // 'DX10'
  let pixel;
  let offset = 128;
  if (dx10) {
    if (u32(128) !== DXGI_R16G16B16A16_FLOAT || !(u32(136) & 0x4)) {
      throw new Error('cubeprobe: only DXGI_FORMAT_R16G16B16A16_FLOAT cube DDS files are read');
    }
    pixel = 'rgba16f';
    offset = 148;
  } else if (u32(88) === 32 && u32(92) === 0xff0000 && u32(96) === 0xff00 && u32(100) === 0xff) {
    pixel = 'rgba8';
  } else {
    throw new Error('cubeprobe: only A8R8G8B8 and RGBA16F DDS files are read');
  }
  if (!cube) throw new Error('cubeprobe: the DDS file is not a cube map with six faces');
  const texel = pixel === 'rgba8' ? 4 : 8;
  let expected = offset;
  for (let level = 0; level < levelCount; level++) expected += 6 * texel * Math.max(1, size >> level) ** 2;
  if (bytes.byteLength < expected) throw new Error(`cubeprobe: the DDS file is truncated (${bytes.byteLength} of ${expected} bytes)`);
  const levels = [];
  for (let level = 0; level < levelCount; level++) {
    const n = Math.max(1, size >> level);
    levels.push(pixel === 'rgba8' ? new Uint8Array(6 * n * n * 4) : new Uint16Array(6 * n * n * 4));
  }
  for (let face = 0; face < 6; face++) {
    for (let level = 0; level < levelCount; level++) {
      const n = Math.max(1, size >> level);
      const count = n * n * texel;
      const src = bytes.slice(offset, offset + count);
      offset += count;
      const dst = levels[level];
      if (pixel === 'rgba8') {
        for (let i = 0; i < count; i += 4) { // B, G, R, A -> R, G, B, A
          const at = face * count + i;
          dst[at] = src[i + 2]; dst[at + 1] = src[i + 1]; dst[at + 2] = src[i]; dst[at + 3] = src[i + 3];
        }
      } else {
        dst.set(new Uint16Array(src.buffer), face * n * n * 4);
      }
    }
  }
  return { size, pixel, seam: null, levels, leftHanded: true };
}

// --- the cube three.js wants: left-handed (see the top)

function splitFaces(data, n, mirror) {
  const faceLength = n * n * 4;
  if (!mirror) return [0, 1, 2, 3, 4, 5].map((f) => data.slice(f * faceLength, (f + 1) * faceLength));
  return [1, 0, 2, 3, 4, 5].map((from) => {
    const out = new data.constructor(faceLength);
    const base = from * faceLength;
    for (let row = 0; row < n; row++) {
      for (let col = 0; col < n; col++) {
        const src = base + (row * n + col) * 4;
        const dst = (row * n + (n - 1 - col)) * 4;
        out[dst] = data[src]; out[dst + 1] = data[src + 1];
        out[dst + 2] = data[src + 2]; out[dst + 3] = data[src + 3];
      }
    }
    return out;
  });
}

function cubeTexture(THREE, probe) {
  const type = probe.pixel === 'rgba8' ? THREE.UnsignedByteType : THREE.HalfFloatType;
  const faceTextures = (data, n) => splitFaces(data, n, !probe.leftHanded)
    .map((face) => new THREE.DataTexture(face, n, n, THREE.RGBAFormat, type));
  const sizes = probe.levels.map((_, i) => Math.max(1, probe.size >> i));
  const texture = new THREE.CubeTexture(faceTextures(probe.levels[0], sizes[0]));
  // Uncompressed cube textures list the levels below the base in .mipmaps, each with its six faces.
  texture.mipmaps = probe.levels.slice(1).map((data, i) => ({ image: faceTextures(data, sizes[i + 1]) }));
  texture.format = THREE.RGBAFormat;
  texture.type = type;
  texture.colorSpace = probe.pixel === 'rgba8' ? THREE.SRGBColorSpace : THREE.LinearSRGBColorSpace;
  texture.mapping = THREE.CubeReflectionMapping;
  texture.generateMipmaps = false;
  texture.minFilter = probe.levels.length > 1 ? THREE.LinearMipmapLinearFilter : THREE.LinearFilter;
  texture.magFilter = THREE.LinearFilter;
  texture.flipY = false;
  texture.needsUpdate = true;
  return texture;
}

// Block-compressed faces (bc7, bc6h, astc-4x4) cannot be mirrored without re-encoding them, and no
// relabelling of the six faces undoes a mirror (it would be a rotation). So the cube keeps the
// file's right-handed faces, is uploaded once, and is then flagged the way three.js flags the
// cubes it renders itself (isRenderTargetTexture: sampled without the x flip, never uploaded
// again). That flag needs the upload first, hence options.renderer.
function compressedCubeTexture(THREE, probe, renderer) {
  if (!renderer?.initTexture) {
    throw new Error(`cubeprobe: a ${probe.pixel} probe needs { renderer } (a WebGLRenderer that can sample it)`);
  }
  const hdr = probe.pixel === 'bc6h';
  const faces = [0, 1, 2, 3, 4, 5].map((f) => ({ width: probe.size, height: probe.size,
    mipmaps: probe.levels.map((data, i) => {
      const n = Math.max(1, probe.size >> i);
      const bytes = Math.ceil(n / 4) ** 2 * 16;
      return { data: data.subarray(f * bytes, (f + 1) * bytes), width: n, height: n };
    }) }));
  const format = { bc7: THREE.RGBA_BPTC_Format, bc6h: THREE.RGB_BPTC_UNSIGNED_Format,
    'astc-4x4': THREE.RGBA_ASTC_4x4_Format }[probe.pixel];
  const texture = new THREE.CompressedCubeTexture(faces, format, hdr ? THREE.HalfFloatType : THREE.UnsignedByteType);
  texture.colorSpace = hdr ? THREE.LinearSRGBColorSpace : THREE.SRGBColorSpace;
  texture.generateMipmaps = false;
  texture.minFilter = probe.levels.length > 1 ? THREE.LinearMipmapLinearFilter : THREE.LinearFilter;
  texture.magFilter = THREE.LinearFilter;
  texture.needsUpdate = true;
  renderer.initTexture(texture);
  texture.isRenderTargetTexture = true;
  return texture;
}

async function viaKtx2Loader(THREE, loader, bytes) {
  // three's KTX2Loader builds cube textures only for compressed formats (0.187 returns a 2D
  // DataTexture for our uncompressed cubes): use its parse only when it gives a cube, and
  // rebuild that cube left-handed like any other (its faces are the file's, right-handed).
  try {
    const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
    const texture = await new Promise((resolve, reject) => loader.parse(buffer, resolve, reject));
    const faces = texture?.isCubeTexture ? texture.image : null;
    const raw = faces?.length === 6 && faces.every((f) => f.mipmaps?.length > 0)
      && texture.format === THREE.RGBAFormat  // not block-compressed: texels we can mirror
      && (texture.type === THREE.UnsignedByteType || texture.type === THREE.HalfFloatType);
    if (raw) {
      const levels = faces[0].mipmaps.map((_, level) => {
        const parts = faces.map((f) => f.mipmaps[level].data);
        const out = new parts[0].constructor(parts.reduce((n, d) => n + d.length, 0));
        parts.forEach((d, i) => out.set(d, i * d.length));
        return out;
      });
      const pixel = texture.type === THREE.HalfFloatType ? 'rgba16f' : 'rgba8';
      texture.dispose();
      return { size: faces[0].width, pixel, seam: ktx2Seam(bytes), levels, leftHanded: false };
    }
    texture?.dispose?.();
  } catch (error) {
    console.debug('cubeprobe: KTX2Loader could not read the probe, using ktx-parse', error);
  }
  return null;
}

/**
 * Load a cubeprobe KTX2 or DDS cube map as a THREE.CubeTexture with every mip level.
 * source: URL, ArrayBuffer or typed array. options: { three (required), ktx2Loader (a
 * configured KTX2Loader to try first), ktxParse / ktxParseUrl, zstdDecompress / zstdUrl,
 * seam ('fov' | 'none': for DDS files, which do not record it; KTX2 files do), renderer (a
 * WebGLRenderer: needed for block-compressed KTX2 probes, bc7, bc6h and astc-4x4, see
 * compressedCubeTexture) }. Uncompressed probes give a THREE.CubeTexture, compressed ones a
 * THREE.CompressedCubeTexture.
 * texture.userData.cubeprobe = { size, pixel, levels, seam, lookupScales, loader }.
 */
export async function loadProbe(source, options = {}) {
  const THREE = options.three;
  if (!THREE || !THREE.CubeTexture) throw new Error('cubeprobe: pass { three: THREE }');
  const bytes = await bytesOf(source);
  let probe;
  let via = 'ktx-parse';
  if (isKtx2(bytes)) {
    probe = options.ktx2Loader ? await viaKtx2Loader(THREE, options.ktx2Loader, bytes) : null;
    if (probe) via = 'KTX2Loader';
    else probe = await readKtx2(bytes, options);
  } else if (isDds(bytes)) {
    probe = readDds(bytes);
    via = 'dds';
  } else {
    throw new Error('cubeprobe: neither a KTX2 nor a DDS file');
  }
  const texture = probe.pixel in BLOCK_PIXELS
    ? compressedCubeTexture(THREE, probe, options.renderer) : cubeTexture(THREE, probe);
  return describe(texture, probe, via, options.seam);
}

function describe(texture, probe, via, seam) {
  const { size } = probe;
  const levels = probe.levels.length;
  const mode = probe.seam?.mode ?? seam ?? null; // a DDS carries no seam key: options.seam
  const scales = Array.from({ length: levels }, (_, i) => {
    const n = Math.max(1, size >> i);
    return mode === 'fov' ? (n - 1) / n : 1;
  });
  texture.userData.cubeprobe = { size, pixel: probe.pixel, levels, seam: mode, lookupScales: scales, loader: via };
  return texture;
}

// --- the lookup correction for seam "fov" (docs/outputs.md: Seams), as a material patch

const LOOKUP_GLSL = /* glsl */ `
vec3 cubeprobeLookup( vec3 dir, float n ) {
  vec3 a = abs( dir );
  float k = ( n - 1.0 ) / n;
  if ( a.x >= a.y && a.x >= a.z ) dir.yz *= k;
  else if ( a.y >= a.z ) dir.xz *= k;
  else dir.xy *= k;
  return dir;
}
`;
const ENV_LOOKUP = 'textureCube( envMap, envMapRotation * reflectVec )';

/**
 * Make `material` look its envMap up with the seam correction of a `seam: "fov"` probe:
 * the two minor components of the lookup vector scaled by (N-1)/N, N the face size of level
 * 0 (which magnified and mirror-like lookups sample). For materials that sample the cube
 * directly (MeshBasicMaterial, MeshLambertMaterial, MeshPhongMaterial with envMap set):
 * MeshStandardMaterial and scene.environment go through PMREM, which resamples the cube
 * first. `probe`: a texture from loadProbe, or the face size. Chains an existing
 * onBeforeCompile. options.level: sample that one mip level (textureLod, with the correction
 * of its own size) instead of level 0: on a `filter: "ggx"` chain level L holds roughness
 * L / (levels - 1), and PMREM would refilter level 0 and ignore the rest.
 */
export function applyLookupCorrection(material, probe, options = {}) {
  const THREE = options.three;
  if (!THREE || !THREE.ShaderChunk) throw new Error('cubeprobe: pass { three: THREE }');
  const size = typeof probe === 'number' ? probe : probe?.userData?.cubeprobe?.size;
  if (!(size >= 2)) throw new Error('cubeprobe: the lookup correction needs a face size >= 2');
  const level = options.level ?? null;
  if (level !== null && !(Number.isInteger(level) && level >= 0 && size >> level >= 1)) {
    throw new Error(`cubeprobe: level must be a whole mip level of the ${size}-texel chain`);
  }
  const chunk = THREE.ShaderChunk.envmap_fragment;
  if (!chunk.includes(ENV_LOOKUP)) {
    throw new Error(`cubeprobe: this three.js (r${THREE.REVISION}) samples envMap differently; supported: ${SUPPORTED_THREE}`);
  }
  const lookup = 'cubeprobeLookup( envMapRotation * reflectVec, cubeprobeSize )';
  const corrected = chunk.replace(ENV_LOOKUP, level === null
    ? `textureCube( envMap, ${lookup} )`
    : `textureLod( envMap, ${lookup}, ${level.toFixed(1)} )`);
  const previous = material.onBeforeCompile;
  material.onBeforeCompile = (shader, renderer) => {
    previous?.call(material, shader, renderer);
    // A 1x1 level has k = 0: every lookup lands on its face's one texel.
    shader.uniforms.cubeprobeSize = { value: Math.max(1, size >> (level ?? 0)) };
    shader.fragmentShader = shader.fragmentShader
      .replace('#include <envmap_pars_fragment>', `#include <envmap_pars_fragment>\nuniform float cubeprobeSize;\n${LOOKUP_GLSL}`)
      .replace('#include <envmap_fragment>', corrected);
  };
  const key = material.customProgramCacheKey.bind(material);
  material.customProgramCacheKey = () => `${key()}|cubeprobe-lookup|${level}`;
  material.needsUpdate = true;
  return material;
}

/**
 * Load a cubeprobe `format: "sh"` JSON (URL or the parsed object) as a THREE.LightProbe:
 * nine [r, g, b] coefficients in the basis of three.js's SphericalHarmonics3.
 */
export async function loadLightProbe(source, options = {}) {
  const THREE = options.three;
  if (!THREE || !THREE.LightProbe) throw new Error('cubeprobe: pass { three: THREE }');
  let doc = source;
  if (typeof source === 'string' || source instanceof URL) {
    const response = await fetch(source);
    if (!response.ok) throw new Error(`cubeprobe: ${source}: HTTP ${response.status}`);
    doc = await response.json();
  }
  const c = doc && doc.coefficients;
  if (!Array.isArray(c) || c.length !== 9 || !c.every((v) => Array.isArray(v) && v.length === 3 && v.every(Number.isFinite))) {
    throw new Error('cubeprobe: "coefficients" must be nine [r, g, b] triples of numbers');
  }
  if (doc.basis !== undefined && doc.basis !== 'three.js SphericalHarmonics3') {
    throw new Error(`cubeprobe: SH basis "${doc.basis}" is not three.js's SphericalHarmonics3`);
  }
  const sh = new THREE.SphericalHarmonics3().fromArray(c.flat());
  return new THREE.LightProbe(sh, options.intensity ?? 1);
}
