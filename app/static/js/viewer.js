// The probe viewer: plain WebGL2 and one fullscreen triangle whose fragment shader turns each
// pixel into a world direction (right-handed, +Y up) and samples the probe with it.
//
// Each probe is uploaded twice (viewertextures.js), with the rows exactly as stored (no flips: cubeprobe's faces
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
//
// The shader is viewershader.js, the 2D overlay vieweroverlay.js, the input viewerinput.js.

import { lodForRoughness } from './ibl.js';
import { bindInput } from './viewerinput.js';
import { drawOverlay } from './vieweroverlay.js';
import { createProgram } from './viewershader.js';
import { releaseProbe, setFilter, uploadProbe } from './viewertextures.js';

const clampN = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
const RAD = Math.PI / 180;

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
    ({ prog: this.prog, u: this.u } = createProgram(gl));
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
    bindInput(this);
    this._resize();
    new ResizeObserver(() => this._resize()).observe(canvas.parentElement);
  }

  // ----- probes -------------------------------------------------------------------------



  _release() {
    for (const v of this.views) releaseProbe(this.gl, v.textures);
    this.views = [];
  }

  // views: [{ probe, label }], one (whole canvas) or two (side by side).
  setProbes(views) {
    this._release();
    this.views = views.map((v) => ({ ...v, textures: uploadProbe(this.gl, v.probe, this.nearest) }));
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
    if (refilter) for (const view of this.views) setFilter(this.gl, view.textures, this.nearest);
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
    drawOverlay(this.overlay, this.views, rects, { fwd, right, up }, this);
    if (this.onchange) this.onchange(this);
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


}
