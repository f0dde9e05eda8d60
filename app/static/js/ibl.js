// Image-based lighting in the viewer: the roughness -> mip level mapping a ggx chain records,
// the spherical harmonics of the shown probe (format "sh"), and the GLSL that lights a
// diffuse sphere with them.
import { fetchStored, postRender } from './api.js';
import { variant } from './requestdoc.js';

// The level that holds `roughness`, read from the chain's own record (cubeprobe.filter:
// levels[].roughness, which is L / (levels - 1) today), interpolated between recorded levels.
export function lodForRoughness(filter, roughness) {
  const levels = filter?.levels ?? [];
  if (!levels.length) return 0;
  const r = Math.min(1, Math.max(0, roughness));
  for (let i = 1; i < levels.length; i++) {
    const a = levels[i - 1];
    const b = levels[i];
    if (r <= b.roughness) {
      const t = b.roughness > a.roughness ? (r - a.roughness) / (b.roughness - a.roughness) : 0;
      return a.level + t * (b.level - a.level);
    }
  }
  return levels[levels.length - 1].level;
}

export const isGgx = (probe) => probe?.filter?.filter === 'ggx';

// The 9 coefficients of the same probe: { coefficients: [[r, g, b] x 9], ... } (README,
// "Spherical harmonics"), cached by the service like any render.
export async function fetchSh(doc, signal) {
  const res = await postRender(variant(doc, { format: 'sh' }), signal);
  if (!res.ok) throw new Error(`SH: ${res.status} ${res.problem.detail ?? res.problem.title}`);
  const body = await (await fetchStored(res.info.url, signal)).json();
  const c = body.coefficients;
  if (!Array.isArray(c) || c.length !== 9 || c.some((row) => !Array.isArray(row) || row.length !== 3)) {
    throw new Error('SH: the answer has no 9 x 3 coefficients');
  }
  return { key: res.info.key, coefficients: c.map((row) => row.map(Number)) };
}

// three.js SphericalHarmonics3.getIrradianceAt(normal), written out (its constants: the cosine
// lobe convolution A_l times the basis constants), then / pi: what a white Lambertian surface
// reflects. For the direction sky (L = 0.5 + 0.5 d) this is 0.5 + n / 3.
export const SH_GLSL = `
uniform vec3 uSh[9];
vec3 shIrradiance(vec3 n) {
  float x = n.x, y = n.y, z = n.z;
  vec3 e = uSh[0] * 0.886227;
  e += uSh[1] * 2.0 * 0.511664 * y;
  e += uSh[2] * 2.0 * 0.511664 * z;
  e += uSh[3] * 2.0 * 0.511664 * x;
  e += uSh[4] * 2.0 * 0.429043 * x * y;
  e += uSh[5] * 2.0 * 0.429043 * y * z;
  e += uSh[6] * (0.743125 * z * z - 0.247708);
  e += uSh[7] * 2.0 * 0.429043 * x * z;
  e += uSh[8] * 0.429043 * (x * x - y * y);
  return e;
}
vec3 shDiffuse(vec3 n) { return max(shIrradiance(n), 0.0) / 3.14159265358979; }
`;
