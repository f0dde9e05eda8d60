// The probe viewer: plain WebGL2 and one fullscreen triangle whose fragment shader turns each
// pixel into a world direction (right-handed, +Y up) and samples the probe with it.
//
// Each probe is uploaded twice, with the rows exactly as stored (no flips: cubeprobe's faces
// follow the OpenGL cube-map table, and UNPACK_FLIP_Y stays false):
// - as a TEXTURE_CUBE_MAP, which WebGL2 always filters seamlessly across face edges;
// - as a TEXTURE_2D_ARRAY of six layers (LINEAR, CLAMP_TO_EDGE), which the shader samples
//   face by face to emulate hardware without seamless cube filtering: it picks the major
//   axis, computes (sc, tc) from the GL table and filters inside that face alone, clamped
//   at its edges.
// With seam "fov" the faces were rendered with fov = 2*atan(N/(N-1)), so the shader scales
// the two minor components of the lookup vector by (N_L-1)/N_L on level L (README,
// "Conventions"); mip levels are blended by hand so each gets its own factor.
//
// Views: 'sky' (look around from inside), 'mirror' (a chrome ball in front of the camera;
// on a ggx chain it samples the level of the chosen roughness), 'diffuse' (a white
// Lambertian ball lit by the probe's spherical harmonics, see ibl.js), and a split of two probes side by side (seam fov | seam none) under one camera.

import { lodForRoughness, SH_GLSL } from './ibl.js';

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

const AXES = [
  { name: '+X', dir: [1, 0, 0], color: '#ff5a5a' },
  { name: '-X', dir: [-1, 0, 0], color: '#ff5a5a' },
  { name: '+Y', dir: [0, 1, 0], color: '#6bdc6b' },
  { name: '-Y', dir: [0, -1, 0], color: '#6bdc6b' },
  { name: '+Z', dir: [0, 0, 1], color: '#6aa8ff' },
  { name: '-Z', dir: [0, 0, -1], color: '#6aa8ff' },
];

const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const clampN = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
const RAD = Math.PI / 180;

function compile(gl, type, source) {
  const s = gl.createShader(type);
  gl.shaderSource(s, source);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
    throw new Error(`shader: ${gl.getShaderInfoLog(s)}`);
  }
  return s;
}

export class Viewer {
  constructor(canvas, overlay) {
    this.canvas = canvas;
    this.overlay = overlay;
    const gl = canvas.getContext('webgl2', {
      antialias: false,
      alpha: false,
      depth: false,
      preserveDrawingBuffer: true, // so tests and screenshots can read what is shown
    });
    if (!gl) throw new Error('this browser has no WebGL2');
    this.gl = gl;
    const prog = gl.createProgram();
    gl.attachShader(prog, compile(gl, gl.VERTEX_SHADER, VS));
    gl.attachShader(prog, compile(gl, gl.FRAGMENT_SHADER, FS));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) {
      throw new Error(`program: ${gl.getProgramInfoLog(prog)}`);
    }
    this.prog = prog;
    this.u = Object.fromEntries(UNIFORMS.map((n) => [n, gl.getUniformLocation(prog, n)]));
    this.vao = gl.createVertexArray();
    // Camera: yaw about +Y (0 looks toward -Z), pitch up from the horizon, vertical fov.
    this.yaw = 0;
    this.pitch = 0;
    this.fov = 75;
    this.mode = 'sky';
    this.perFace = false;
    this.error = false; // show the seam error view
    this.errorGain = 8;
    this.correct = true;
    this.nearest = false;
    this.exposure = 1;
    this.labels = true;
    this.roughness = 0; // mirror sphere on a ggx chain
    this.sh = null; // Float32Array(27): the shown probe's SH, three.js order
    this.views = []; // [{ probe, label, textures }]
    this.frames = 0;
    this.pending = false;
    this.onchange = null;
    this._bindInput();
    this._resize();
    new ResizeObserver(() => this._resize()).observe(canvas.parentElement);
  }

  // ----- probes -------------------------------------------------------------------------

  _upload(probe) {
    const gl = this.gl;
    const levels = probe.levels.length;
    const n = probe.size;
    const half = probe.pixel === 'rgba16f';
    const internal = half ? gl.RGBA16F : gl.SRGB8_ALPHA8;
    const type = half ? gl.HALF_FLOAT : gl.UNSIGNED_BYTE;
    gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    const cube = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_CUBE_MAP, cube);
    gl.texStorage2D(gl.TEXTURE_CUBE_MAP, levels, internal, n, n);
    const arr = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D_ARRAY, arr);
    gl.texStorage3D(gl.TEXTURE_2D_ARRAY, levels, internal, n, n, 6);
    probe.levels.forEach((level, l) => {
      const s = level.size;
      level.faces.forEach((face, f) => {
        gl.bindTexture(gl.TEXTURE_CUBE_MAP, cube);
        gl.texSubImage2D(gl.TEXTURE_CUBE_MAP_POSITIVE_X + f, l, 0, 0, s, s, gl.RGBA, type, face);
        gl.bindTexture(gl.TEXTURE_2D_ARRAY, arr);
        gl.texSubImage3D(gl.TEXTURE_2D_ARRAY, l, 0, 0, f, s, s, 1, gl.RGBA, type, face);
      });
    });
    const textures = { cube, arr, levels };
    this._filter(textures);
    return textures;
  }

  _filter(t) {
    const gl = this.gl;
    const mag = this.nearest ? gl.NEAREST : gl.LINEAR;
    // The shader asks for whole levels (textureLod at integers) and blends them itself.
    const min = t.levels > 1 ? (this.nearest ? gl.NEAREST_MIPMAP_NEAREST : gl.LINEAR_MIPMAP_NEAREST) : mag;
    for (const [target, tex] of [
      [gl.TEXTURE_CUBE_MAP, t.cube],
      [gl.TEXTURE_2D_ARRAY, t.arr],
    ]) {
      gl.bindTexture(target, tex);
      gl.texParameteri(target, gl.TEXTURE_MAG_FILTER, mag);
      gl.texParameteri(target, gl.TEXTURE_MIN_FILTER, min);
      gl.texParameteri(target, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
      gl.texParameteri(target, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
      gl.texParameteri(target, gl.TEXTURE_WRAP_R, gl.CLAMP_TO_EDGE);
    }
  }

  _release() {
    for (const v of this.views) {
      this.gl.deleteTexture(v.textures.cube);
      this.gl.deleteTexture(v.textures.arr);
    }
    this.views = [];
  }

  // views: [{ probe, label }], one (whole canvas) or two (side by side).
  setProbes(views) {
    this._release();
    this.views = views.map((v) => ({ ...v, textures: this._upload(v.probe) }));
    this.request();
  }

  // ----- camera and options -------------------------------------------------------------

  basis() {
    const cy = Math.cos(this.yaw * RAD);
    const sy = Math.sin(this.yaw * RAD);
    const cp = Math.cos(this.pitch * RAD);
    const sp = Math.sin(this.pitch * RAD);
    const fwd = [sy * cp, sp, -cy * cp];
    const right = [cy, 0, sy];
    const up = [
      right[1] * fwd[2] - right[2] * fwd[1],
      right[2] * fwd[0] - right[0] * fwd[2],
      right[0] * fwd[1] - right[1] * fwd[0],
    ];
    return { fwd, right, up };
  }

  lookAt(d) {
    const len = Math.hypot(d[0], d[1], d[2]);
    const [x, y, z] = d.map((c) => c / len);
    this.pitch = Math.asin(clampN(y, -1, 1)) / RAD;
    // Straight up or down: keep the current yaw (the picture's "up" then follows it).
    if (Math.hypot(x, z) > 1e-9) this.yaw = Math.atan2(x, -z) / RAD;
    this.request();
  }

  set(options) {
    let refilter = false;
    for (const [k, v] of Object.entries(options)) {
      if (k === 'nearest' && v !== this.nearest) refilter = true;
      this[k] = v;
    }
    if (refilter) for (const view of this.views) this._filter(view.textures);
    this.fov = clampN(this.fov, 10, 150);
    this.request();
  }

  // ----- drawing ------------------------------------------------------------------------

  _resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(this.canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(this.canvas.clientHeight * dpr));
    for (const c of [this.canvas, this.overlay]) {
      if (c.width !== w || c.height !== h) {
        c.width = w;
        c.height = h;
      }
    }
    this.request();
  }

  request() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.draw();
    });
  }

  // Viewport rectangles in canvas pixels, origin at the top left: the whole canvas, or two
  // halves with a one-pixel divider between them.
  viewports() {
    const { width: w, height: h } = this.canvas;
    if (this.views.length <= 1) return [{ x: 0, y: 0, w, h }];
    const half = Math.floor((w - 1) / 2);
    return [
      { x: 0, y: 0, w: half, h },
      { x: w - half, y: 0, w: half, h },
    ];
  }

  draw() {
    const gl = this.gl;
    const { width, height } = this.canvas;
    gl.viewport(0, 0, width, height);
    gl.clearColor(0.07, 0.08, 0.1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT);
    const { fwd, right, up } = this.basis();
    gl.useProgram(this.prog);
    gl.bindVertexArray(this.vao);
    const u = this.u;
    const rects = this.viewports();
    this.views.forEach((view, i) => {
      const r = rects[i];
      gl.viewport(r.x, height - r.y - r.h, r.w, r.h);
      const ty = Math.tan((this.fov * RAD) / 2);
      gl.uniform3fv(u.uRight, right);
      gl.uniform3fv(u.uUp, up);
      gl.uniform3fv(u.uFwd, fwd);
      gl.uniform2f(u.uTan, (ty * r.w) / r.h, ty);
      gl.uniform1i(u.uMode, { sky: 0, mirror: 1, diffuse: 2 }[this.mode] ?? 0);
      const ggx = view.probe.filter?.filter === 'ggx';
      gl.uniform1f(u.uRoughLod, ggx ? lodForRoughness(view.probe.filter, this.roughness) : -1);
      gl.uniform1i(u.uHasSh, this.sh ? 1 : 0);
      if (this.sh) gl.uniform3fv(u.uSh, this.sh);
      gl.uniform1i(u.uPerFace, this.perFace ? 1 : 0);
      gl.uniform1i(u.uError, this.error ? 1 : 0);
      gl.uniform1f(u.uErrorGain, this.errorGain);
      gl.uniform1i(u.uFovSeam, view.probe.seam === 'fov' ? 1 : 0);
      gl.uniform1i(u.uCorrect, this.correct ? 1 : 0);
      gl.uniform1f(u.uSize, view.probe.size);
      gl.uniform1f(u.uMaxLevel, view.textures.levels - 1);
      gl.uniform1f(u.uExposure, this.exposure);
      gl.uniform1f(u.uLodBias, 0);
      gl.activeTexture(gl.TEXTURE0);
      gl.bindTexture(gl.TEXTURE_CUBE_MAP, view.textures.cube);
      gl.uniform1i(u.uCube, 0);
      gl.activeTexture(gl.TEXTURE1);
      gl.bindTexture(gl.TEXTURE_2D_ARRAY, view.textures.arr);
      gl.uniform1i(u.uFaces, 1);
      gl.drawArrays(gl.TRIANGLES, 0, 3);
    });
    this.frames++;
    this._drawOverlay(rects, { fwd, right, up });
    if (this.onchange) this.onchange(this);
  }

  _drawOverlay(rects, cam) {
    const ctx = this.overlay.getContext('2d');
    const dpr = window.devicePixelRatio || 1;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, this.overlay.width, this.overlay.height);
    if (!this.views.length) return;
    ctx.font = `${Math.round(11 * dpr)}px ui-monospace, "DejaVu Sans Mono", monospace`;
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    this.views.forEach((view, i) => {
      const r = rects[i];
      ctx.save();
      ctx.beginPath();
      ctx.rect(r.x, r.y, r.w, r.h);
      ctx.clip();
      const ty = Math.tan((this.fov * RAD) / 2);
      const tx = (ty * r.w) / r.h;
      // Axis labels where the six axis directions are on screen (sky view).
      if (this.labels && this.mode === 'sky') {
        for (const a of AXES) {
          const z = dot(a.dir, cam.fwd);
          if (z <= 0.05) continue;
          const sx = dot(a.dir, cam.right) / z / tx;
          const sy = dot(a.dir, cam.up) / z / ty;
          if (Math.abs(sx) > 1.2 || Math.abs(sy) > 1.2) continue;
          const px = r.x + ((sx + 1) / 2) * r.w;
          const py = r.y + ((1 - sy) / 2) * r.h;
          pill(ctx, px, py, a.name, a.color, dpr);
        }
      }
      // Gizmo in the bottom-left corner: world axes as seen by the camera.
      const g = 34 * dpr;
      const cx = r.x + g + 12 * dpr;
      const cy = r.y + r.h - g - 12 * dpr;
      ctx.fillStyle = 'rgba(10, 12, 16, 0.55)';
      ctx.beginPath();
      ctx.arc(cx, cy, g + 8 * dpr, 0, 2 * Math.PI);
      ctx.fill();
      const ends = AXES.map((a) => ({
        ...a,
        x: cx + dot(a.dir, cam.right) * g,
        y: cy - dot(a.dir, cam.up) * g,
        z: dot(a.dir, cam.fwd),
      })).sort((p, q) => q.z - p.z); // far first
      for (const e of ends) {
        const positive = e.name[0] === '+';
        ctx.globalAlpha = positive ? 1 : 0.45;
        ctx.strokeStyle = e.color;
        ctx.lineWidth = 2 * dpr;
        if (positive) {
          ctx.beginPath();
          ctx.moveTo(cx, cy);
          ctx.lineTo(e.x, e.y);
          ctx.stroke();
        }
        ctx.fillStyle = e.color;
        ctx.beginPath();
        ctx.arc(e.x, e.y, (positive ? 7 : 4) * dpr, 0, 2 * Math.PI);
        ctx.fill();
        if (positive) {
          ctx.fillStyle = '#0b0d10';
          ctx.fillText(e.name[1], e.x, e.y + 0.5 * dpr);
        }
      }
      ctx.globalAlpha = 1;
      if (view.label) {
        ctx.textAlign = 'left';
        ctx.textBaseline = 'top';
        const w = ctx.measureText(view.label).width;
        ctx.fillStyle = 'rgba(10, 12, 16, 0.7)';
        ctx.fillRect(r.x + 8 * dpr, r.y + 8 * dpr, w + 12 * dpr, 20 * dpr);
        ctx.fillStyle = '#e8ecf2';
        ctx.fillText(view.label, r.x + 14 * dpr, r.y + 12 * dpr);
        ctx.textAlign = 'center';
        ctx.textBaseline = 'middle';
      }
      ctx.restore();
    });
  }

  // Pixels of the WebGL canvas after drawing the current state now: rows top first, RGBA.
  read(x, y, w, h) {
    this.draw();
    const gl = this.gl;
    const out = new Uint8Array(w * h * 4);
    gl.readPixels(x, this.canvas.height - y - h, w, h, gl.RGBA, gl.UNSIGNED_BYTE, out);
    const rows = new Uint8Array(w * h * 4);
    for (let j = 0; j < h; j++) {
      rows.set(out.subarray((h - 1 - j) * w * 4, (h - j) * w * 4), j * w * 4);
    }
    return rows;
  }

  // ----- input --------------------------------------------------------------------------

  _bindInput() {
    const c = this.overlay;
    let drag = null;
    c.addEventListener('pointerdown', (e) => {
      c.setPointerCapture(e.pointerId);
      drag = { x: e.clientX, y: e.clientY, yaw: this.yaw, pitch: this.pitch };
      c.classList.add('dragging');
    });
    c.addEventListener('pointermove', (e) => {
      if (!drag) return;
      // Grab the sky: a drag moves the picture with the pointer, at the view's scale.
      const perPixel = this.fov / Math.max(1, c.clientHeight);
      const sign = this.mode === 'sky' ? 1 : -1;
      this.yaw = drag.yaw - sign * (e.clientX - drag.x) * perPixel;
      this.pitch = clampN(drag.pitch + sign * (e.clientY - drag.y) * perPixel, -90, 90);
      this.request();
    });
    const end = (e) => {
      if (drag && c.hasPointerCapture(e.pointerId)) c.releasePointerCapture(e.pointerId);
      drag = null;
      c.classList.remove('dragging');
    };
    c.addEventListener('pointerup', end);
    c.addEventListener('pointercancel', end);
    c.addEventListener(
      'wheel',
      (e) => {
        e.preventDefault();
        this.set({ fov: this.fov * Math.exp(e.deltaY * 0.001) });
      },
      { passive: false },
    );
    c.addEventListener('dblclick', () => this.set({ fov: 75 }));
  }
}

function pill(ctx, x, y, text, color, dpr) {
  const w = ctx.measureText(text).width + 10 * dpr;
  const h = 16 * dpr;
  ctx.fillStyle = 'rgba(10, 12, 16, 0.7)';
  ctx.strokeStyle = color;
  ctx.lineWidth = 1.5 * dpr;
  ctx.beginPath();
  ctx.roundRect(x - w / 2, y - h / 2, w, h, h / 2);
  ctx.fill();
  ctx.stroke();
  ctx.fillStyle = color;
  ctx.fillText(text, x, y + 0.5 * dpr);
}
