// Probe data in the page: six faces per mip level, in cubeprobe's conventions (+X, -X, +Y,
// -Y, +Z, -Z; each face top row first, exactly as the OpenGL cube-map table), read from a
// KTX2 file (ktx-parse, vendored) or sliced out of a PNG cross or strip.
//
// A probe is { size, pixel: 'rgba8' | 'rgba16f', seam: 'fov' | 'none', source,
//              levels: [{ size, faces: [6 x Uint8Array | Uint16Array] }],
//              filter: the KTX2's cubeprobe.filter record, or null }
// rgba8 faces hold sRGB-encoded bytes; rgba16f faces hold linear half floats.
import {
  KHR_SUPERCOMPRESSION_NONE,
  KHR_SUPERCOMPRESSION_ZSTD,
  read as readKtx2,
  VK_FORMAT_R8G8B8A8_SRGB,
  VK_FORMAT_R16G16B16A16_SFLOAT,
} from '../vendor/ktx-parse/ktx-parse.js';
import { decompress as zstdDecompress } from '../vendor/fzstd/fzstd.js';

export const FACE_NAMES = ['+X', '-X', '+Y', '-Y', '+Z', '-Z'];
const [PX, NX, PY, NY, PZ, NZ] = [0, 1, 2, 3, 4, 5];

// Same tables as renderer/encode/layouts.py: face -> [cell row, cell column, rotated 180].
export const LAYOUTS = {
  'cross-horizontal': {
    grid: [3, 4],
    cells: { [PY]: [0, 1], [NX]: [1, 0], [PZ]: [1, 1], [PX]: [1, 2], [NZ]: [1, 3], [NY]: [2, 1] },
  },
  'cross-vertical': {
    grid: [4, 3],
    cells: {
      [PY]: [0, 1],
      [NX]: [1, 0],
      [PZ]: [1, 1],
      [PX]: [1, 2],
      [NY]: [2, 1],
      [NZ]: [3, 1, true],
    },
  },
  'strip-horizontal': { grid: [1, 6], cells: Object.fromEntries([0, 1, 2, 3, 4, 5].map((f) => [f, [0, f]])) },
  'strip-vertical': { grid: [6, 1], cells: Object.fromEntries([0, 1, 2, 3, 4, 5].map((f) => [f, [f, 0]])) },
};

const text = (v) => {
  if (typeof v === 'string') return v.replace(/\0$/, '');
  return new TextDecoder().decode(v).replace(/\0$/, '');
};

export function probeFromKtx2(bytes, source = 'ktx2') {
  const c = readKtx2(new Uint8Array(bytes));
  if (c.faceCount !== 6) throw new Error(`KTX2 has faceCount ${c.faceCount}, expected a cube map (6)`);
  let pixel;
  if (c.vkFormat === VK_FORMAT_R8G8B8A8_SRGB) pixel = 'rgba8';
  else if (c.vkFormat === VK_FORMAT_R16G16B16A16_SFLOAT) pixel = 'rgba16f';
  else throw new Error(`KTX2 vkFormat ${c.vkFormat} is not one cubeprobe writes (43 or 97)`);
  const texel = pixel === 'rgba8' ? 4 : 8;
  let seam = 'none';
  if (c.keyValue['cubeprobe.seam'] !== undefined) {
    seam = JSON.parse(text(c.keyValue['cubeprobe.seam'])).mode;
  }
  // The prefilter record (README, "Image-based lighting"): which filter, and per level the
  // roughness it holds; the viewer's roughness slider reads its mapping from here.
  let filter = null;
  if (c.keyValue['cubeprobe.filter'] !== undefined) {
    filter = JSON.parse(text(c.keyValue['cubeprobe.filter']));
  }
  const levels = c.levels.map((level, l) => {
    let data = level.levelData;
    if (c.supercompressionScheme === KHR_SUPERCOMPRESSION_ZSTD) data = zstdDecompress(data);
    else if (c.supercompressionScheme !== KHR_SUPERCOMPRESSION_NONE) {
      throw new Error(`KTX2 supercompressionScheme ${c.supercompressionScheme} is not supported`);
    }
    const n = Math.max(1, c.pixelWidth >> l);
    const faceBytes = n * n * texel;
    if (data.byteLength < 6 * faceBytes) throw new Error(`KTX2 level ${l} is truncated`);
    const faces = [];
    for (let f = 0; f < 6; f++) {
      const copy = data.slice(f * faceBytes, (f + 1) * faceBytes); // own, aligned buffer
      faces.push(pixel === 'rgba8' ? copy : new Uint16Array(copy.buffer));
    }
    return { size: n, faces };
  });
  return { size: c.pixelWidth, pixel, seam, source, levels, filter };
}

// PNG cross or strip -> faces. The decoded bitmap keeps the file's bytes (no colour-space
// conversion, no premultiplication; face texels are opaque, so the 2D canvas round trip is
// exact).
export async function probeFromImage(blob, layout, seam, source = 'png') {
  const spec = LAYOUTS[layout];
  if (!spec) throw new Error(`layout '${layout}' cannot be sliced into faces`);
  const bitmap = await createImageBitmap(blob, {
    colorSpaceConversion: 'none',
    premultiplyAlpha: 'none',
  });
  const [rows, cols] = spec.grid;
  const { width, height } = bitmap;
  const n = width / cols;
  if (!Number.isInteger(n) || height !== n * rows) {
    bitmap.close();
    throw new Error(`image ${width}x${height} is not a ${cols}x${rows} grid of faces`);
  }
  const canvas = new OffscreenCanvas(width, height);
  const ctx = canvas.getContext('2d', { willReadFrequently: true });
  ctx.drawImage(bitmap, 0, 0);
  bitmap.close();
  const img = ctx.getImageData(0, 0, width, height).data;
  const faces = [];
  for (let f = 0; f < 6; f++) {
    const [r, col, rotated] = spec.cells[f];
    const face = new Uint8Array(n * n * 4);
    for (let y = 0; y < n; y++) {
      for (let x = 0; x < n; x++) {
        const sy = rotated ? n - 1 - y : y;
        const sx = rotated ? n - 1 - x : x;
        const src = ((r * n + sy) * width + col * n + sx) * 4;
        face.set(img.subarray(src, src + 4), (y * n + x) * 4);
      }
    }
    faces.push(face);
  }
  return { size: n, pixel: 'rgba8', seam, source, levels: [{ size: n, faces }], filter: null };
}

// IEEE half -> float.
export function halfToFloat(h) {
  const s = h & 0x8000 ? -1 : 1;
  const e = (h >> 10) & 0x1f;
  const m = h & 0x3ff;
  if (e === 0) return s * 2 ** -14 * (m / 1024);
  if (e === 31) return m ? NaN : s * Infinity;
  return s * 2 ** (e - 15) * (1 + m / 1024);
}

const linearToSrgb8 = (v) => {
  const c = Math.min(1, Math.max(0, v));
  const s = c <= 0.0031308 ? 12.92 * c : 1.055 * c ** (1 / 2.4) - 0.055;
  return Math.round(s * 255);
};

// Base level drawn as a horizontal cross (rgba16f: exposure, then sRGB), as a PNG blob.
export async function crossBlob(probe, exposure = 1) {
  const n = probe.size;
  const spec = LAYOUTS['cross-horizontal'];
  const canvas = new OffscreenCanvas(4 * n, 3 * n);
  const ctx = canvas.getContext('2d');
  for (let f = 0; f < 6; f++) {
    const face = probe.levels[0].faces[f];
    const rgba = new Uint8ClampedArray(n * n * 4);
    if (probe.pixel === 'rgba8') rgba.set(face);
    else {
      for (let i = 0; i < n * n; i++) {
        for (let ch = 0; ch < 3; ch++) {
          rgba[i * 4 + ch] = linearToSrgb8(halfToFloat(face[i * 4 + ch]) * exposure);
        }
        rgba[i * 4 + 3] = 255;
      }
    }
    const [r, c] = spec.cells[f];
    ctx.putImageData(new ImageData(rgba, n, n), c * n, r * n);
  }
  return canvas.convertToBlob({ type: 'image/png' });
}
