// The viewer's one program: a fullscreen triangle whose fragment shader turns each pixel into
// a world direction and samples the probe with it (see viewer.js for the conventions).

import { SH_GLSL } from './ibl.js';

const VS = `#version 300 es
out vec2 vNdc;
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  vNdc = p * 2.0 - 1.0;
  gl_Position = vec4(vNdc, 0.0, 1.0);
}`;

const FS = `#version 300 es
precision highp float;
precision highp sampler2DArray;
in vec2 vNdc;
out vec4 outColor;
uniform samplerCube uCube;
uniform sampler2DArray uFaces;
uniform vec3 uRight, uUp, uFwd;
uniform vec2 uTan;          // tan of half the field of view, x and y
uniform int uMode;          // 0 sky, 1 mirror sphere, 2 diffuse sphere (SH)
uniform float uRoughLod;    // >= 0: the mirror sphere samples this level (a ggx chain)
uniform bool uHasSh;        // uSh holds the probe's coefficients
uniform bool uPerFace;      // emulate non-seamless (per-face, edge-clamped) filtering
uniform bool uError;        // show |per-face - seamless| * uErrorGain instead of the probe
uniform float uErrorGain;
uniform bool uFovSeam;      // the probe was rendered with seam 'fov'
uniform bool uCorrect;      // apply the (N_L-1)/N_L lookup correction
uniform float uSize;        // base level edge, texels
uniform float uMaxLevel;    // last mip level
uniform float uExposure;    // display exposure (linear factor)
uniform float uLodBias;

float levelSize(float l) { return max(1.0, floor(uSize / exp2(l))); }

vec3 sampleLevel(vec3 d, float l, bool perFace) {
  float n = levelSize(l);
  float k = (uFovSeam && uCorrect) ? (n - 1.0) / n : 1.0;
  vec3 a = abs(d);
  float face, sc, tc, ma;
  if (a.x >= a.y && a.x >= a.z) {
    ma = a.x; face = d.x > 0.0 ? 0.0 : 1.0; sc = d.x > 0.0 ? -d.z : d.z; tc = -d.y;
  } else if (a.y >= a.z) {
    ma = a.y; face = d.y > 0.0 ? 2.0 : 3.0; sc = d.x; tc = d.y > 0.0 ? d.z : -d.z;
  } else {
    ma = a.z; face = d.z > 0.0 ? 4.0 : 5.0; sc = d.z > 0.0 ? d.x : -d.x; tc = -d.y;
  }
  if (perFace) {
    vec2 uv = 0.5 * (vec2(sc, tc) * (k / ma) + 1.0);
    return textureLod(uFaces, vec3(uv, face), l).rgb;
  }
  vec3 s = d;
  if (face < 2.0) s.yz *= k; else if (face < 4.0) s.xz *= k; else s.xy *= k;
  return textureLod(uCube, s, l).rgb;
}

vec3 probeWith(vec3 d, float lod, bool perFace) {
  float l = clamp(lod, 0.0, uMaxLevel);
  float l0 = floor(l);
  vec3 c = sampleLevel(d, l0, perFace);
  if (l > l0) c = mix(c, sampleLevel(d, min(l0 + 1.0, uMaxLevel), perFace), l - l0);
  return c;
}

// What the probe shows toward d; in error mode, how far a sampler without seamless cube
// filtering strays from a seamless one there (zero wherever the faces agree along edges).
vec3 probe(vec3 d, float lod) {
  if (uError) return abs(probeWith(d, lod, true) - probeWith(d, lod, false)) * uErrorGain;
  return probeWith(d, lod, uPerFace);
}

// Texels per radian at a face centre are N/2: the level whose texel matches the footprint.
float lodFor(vec3 d) {
  vec3 w = fwidth(d);
  return log2(max(length(w) * uSize * 0.5, 1e-8)) + uLodBias;
}

${SH_GLSL}
vec3 srgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

void main() {
  vec3 ray = normalize(uFwd + vNdc.x * uTan.x * uRight + vNdc.y * uTan.y * uUp);
  vec3 color;
  if (uMode >= 1) {
    // A unit sphere at the origin, seen from 3 units back along -uFwd.
    vec3 eye = -3.0 * uFwd;
    float b = dot(eye, ray);
    float disc = b * b - (dot(eye, eye) - 1.0);
    if (disc >= 0.0) {
      vec3 n = normalize(eye + ray * (-b - sqrt(disc)));
      vec3 r = reflect(ray, n);
      if (uMode == 2) color = uHasSh ? shDiffuse(n) : vec3(0.0);
      else color = probe(r, uRoughLod >= 0.0 ? uRoughLod : lodFor(r));
    } else {
      color = 0.35 * probe(ray, lodFor(ray));
    }
  } else {
    color = probe(ray, lodFor(ray));
  }
  outColor = vec4(srgb(uError ? color : color * uExposure), 1.0);
}`;

const UNIFORMS = [
  'uCube', 'uFaces', 'uRight', 'uUp', 'uFwd', 'uTan', 'uMode', 'uPerFace', 'uError',
  'uErrorGain', 'uFovSeam',
  'uCorrect', 'uSize', 'uMaxLevel', 'uExposure', 'uLodBias', 'uRoughLod', 'uHasSh', 'uSh',
];

function compile(gl, type, source) {
  const s = gl.createShader(type);
  gl.shaderSource(s, source);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
    throw new Error(`shader: ${gl.getShaderInfoLog(s)}`);
  }
  return s;
}

// The linked program and its uniform locations by name.
export function createProgram(gl) {
  const prog = gl.createProgram();
  gl.attachShader(prog, compile(gl, gl.VERTEX_SHADER, VS));
  gl.attachShader(prog, compile(gl, gl.FRAGMENT_SHADER, FS));
  gl.linkProgram(prog);
  if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) {
    throw new Error(`program: ${gl.getProgramInfoLog(prog)}`);
  }
  const u = Object.fromEntries(UNIFORMS.map((n) => [n, gl.getUniformLocation(prog, n)]));
  return { prog, u };
}
