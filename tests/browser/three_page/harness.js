// Test harness: builds three.js scenes the way a user would and hands back canvas pixels
// (RGBA, rows top first, base64) for tests/browser/test_three.py to check.
import * as THREE from 'three';
import { DDSLoader } from 'three/addons/loaders/DDSLoader.js';
import { KTX2Loader } from 'three/addons/loaders/KTX2Loader.js';
import { loadProbe, loadLightProbe, applyLookupCorrection, SUPPORTED_THREE } from '/static/cubeprobe-three.js';

function base64(bytes) {
  let text = '';
  for (let i = 0; i < bytes.length; i += 0x8000) text += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(text);
}

function makeRenderer(size) {
  const renderer = new THREE.WebGLRenderer({ antialias: false, alpha: false });
  renderer.setPixelRatio(1);
  renderer.setSize(size, size);
  renderer.toneMapping = THREE.NoToneMapping;
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  document.body.appendChild(renderer.domElement);
  return renderer;
}

function readCanvas(renderer) {
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const raw = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, raw);
  const out = new Uint8Array(w * h * 4);
  for (let row = 0; row < h; row++) out.set(raw.subarray((h - 1 - row) * w * 4, (h - row) * w * 4), row * w * 4);
  return out;
}

function camera(spec) {
  const cam = new THREE.PerspectiveCamera(spec.fov, 1, 0.1, 100);
  cam.position.fromArray(spec.position);
  cam.up.set(0, 1, 0);
  cam.lookAt(new THREE.Vector3().fromArray(spec.target));
  cam.updateMatrixWorld();
  return cam;
}

async function ktx2Loader(renderer) {
  // A user's KTX2Loader, tried first by loadProbe (no transcoder is needed for raw formats).
  return new KTX2Loader().setTranscoderPath('/node_modules/three/examples/jsm/libs/basis/').detectSupport(renderer);
}

// Stands in for a KTX2Loader that builds cube textures for raw formats (0.187's does not):
// the CompressedCubeTexture three's own compressed path builds, from ktx-parse.
async function cubeBuildingKtx2Loader() {
  const ktx = await import('/static/vendor/ktx-parse/ktx-parse.js');
  return {
    parse(buffer, onLoad) {
      const c = ktx.read(new Uint8Array(buffer));
      const half = c.vkFormat === 97;
      const faces = [0, 1, 2, 3, 4, 5].map((f) => ({ width: c.pixelWidth, height: c.pixelHeight,
        mipmaps: c.levels.map((level, i) => {
          const n = Math.max(1, c.pixelWidth >> i);
          const data = level.levelData.slice().subarray(f * n * n * 4 * (half ? 2 : 1), (f + 1) * n * n * 4 * (half ? 2 : 1));
          return { data: half ? new Uint16Array(data.slice().buffer) : data, width: n, height: n };
        }) }));
      onLoad(new THREE.CompressedCubeTexture(faces, THREE.RGBAFormat, half ? THREE.HalfFloatType : THREE.UnsignedByteType));
    },
  };
}

// Mirror sphere with scene.environment and scene.background from the probe; then the same
// probe as the background alone, seen from the centre along each of `dirs`.
async function mirrorScene({ url, size, view, dirs, sphere, cubeLoader, seam }) {
  const renderer = makeRenderer(size);
  const loader = cubeLoader ? await cubeBuildingKtx2Loader() : await ktx2Loader(renderer);
  const probe = await loadProbe(url, { three: THREE, ktx2Loader: loader, seam });
  const scene = new THREE.Scene();
  scene.environment = probe;
  scene.background = probe;
  const mesh = new THREE.Mesh(
    new THREE.SphereGeometry(1, sphere[0], sphere[1]),
    new THREE.MeshStandardMaterial({ color: 0xffffff, metalness: 1, roughness: 0 }),
  );
  scene.add(mesh);
  renderer.render(scene, camera(view));
  const mirror = base64(readCanvas(renderer));
  mesh.visible = false;
  const background = [];
  const half = size >> 1;
  for (const d of dirs) {
    renderer.render(scene, camera({ fov: 20, position: [0, 0, 0], target: d }));
    const px = readCanvas(renderer);
    background.push(Array.from(px.subarray((half * size + half) * 4, (half * size + half) * 4 + 3)));
  }
  const info = { ...probe.userData.cubeprobe, isCubeTexture: probe.isCubeTexture === true,
    instanceOfCubeTexture: probe instanceof THREE.CubeTexture, type: probe.type,
    colorSpace: probe.colorSpace, mapping: probe.mapping, mipmaps: probe.mipmaps.length,
    expected: { HalfFloatType: THREE.HalfFloatType, UnsignedByteType: THREE.UnsignedByteType,
      SRGBColorSpace: THREE.SRGBColorSpace, LinearSRGBColorSpace: THREE.LinearSRGBColorSpace,
      CubeReflectionMapping: THREE.CubeReflectionMapping } };
  renderer.dispose();
  renderer.domElement.remove();
  return { mirror, background, info };
}

// three's own DDSLoader. (1) A raw samplerCube lookup (OpenGL semantics, no three.js flip)
// of every mip level along each direction: one output pixel per (level, direction). (2) The
// faces as a THREE.CompressedCubeTexture (three's cube class for them) set as
// scene.background, seen from the centre along each direction: three.js's own sampling.
async function ddsAxes({ url, dirs }) {
  const renderer = makeRenderer(16);
  const texture = await new DDSLoader().loadAsync(url);
  const levels = texture.image[0].mipmaps.length;
  const target = new THREE.WebGLRenderTarget(dirs.length, levels, { type: THREE.UnsignedByteType });
  const material = new THREE.ShaderMaterial({
    glslVersion: THREE.GLSL3,
    uniforms: { map: { value: texture }, dirs: { value: dirs.map((d) => new THREE.Vector3().fromArray(d)) } },
    vertexShader: 'void main() { gl_Position = vec4(position.xy * 2.0, 0.0, 1.0); }',
    fragmentShader: `uniform samplerCube map; uniform vec3 dirs[${dirs.length}]; out vec4 color;
      void main() { ivec2 p = ivec2(gl_FragCoord.xy); color = textureLod(map, dirs[p.x], float(p.y)); }`,
  });
  const quad = new THREE.Scene();
  quad.add(new THREE.Mesh(new THREE.PlaneGeometry(1, 1), material));
  renderer.setRenderTarget(target);
  renderer.render(quad, new THREE.Camera());
  const px = new Uint8Array(dirs.length * levels * 4);
  renderer.readRenderTargetPixels(target, 0, 0, dirs.length, levels, px);
  renderer.setRenderTarget(null);

  const cube = new THREE.CompressedCubeTexture(texture.image, texture.format, texture.type);
  cube.colorSpace = THREE.SRGBColorSpace;
  cube.minFilter = THREE.LinearMipmapLinearFilter;
  cube.needsUpdate = true;
  const scene = new THREE.Scene();
  scene.background = cube;
  const size = 16, half = 8;
  const background = [];
  for (const d of dirs) {
    renderer.render(scene, camera({ fov: 10, position: [0, 0, 0], target: d }));
    const canvas = readCanvas(renderer);
    background.push(Array.from(canvas.subarray((half * size + half) * 4, (half * size + half) * 4 + 3)));
  }
  renderer.dispose();
  renderer.domElement.remove();
  const info = { faces: texture.image.length, levels, width: texture.image[0].width,
    format: texture.format, RGBAFormat: THREE.RGBAFormat };
  return { pixels: base64(px), background, info };
}

// Raw samplerCube lookups (OpenGL semantics, no three.js flip) of `texture`'s level 0 along
// each of `dirs`, written unconverted (linear) into an 8-bit target: one pixel per direction.
function rawLookups(renderer, texture, dirs) {
  const target = new THREE.WebGLRenderTarget(dirs.length, 1, { type: THREE.UnsignedByteType });
  const material = new THREE.ShaderMaterial({
    glslVersion: THREE.GLSL3,
    uniforms: { map: { value: texture }, dirs: { value: dirs.map((d) => new THREE.Vector3().fromArray(d)) } },
    vertexShader: 'void main() { gl_Position = vec4(position.xy * 2.0, 0.0, 1.0); }',
    fragmentShader: `uniform samplerCube map; uniform vec3 dirs[${dirs.length}]; out vec4 color;
      void main() { color = textureLod(map, dirs[int(gl_FragCoord.x)], 0.0); }`,
  });
  const quad = new THREE.Scene();
  quad.add(new THREE.Mesh(new THREE.PlaneGeometry(1, 1), material));
  renderer.setRenderTarget(target);
  renderer.render(quad, new THREE.Camera());
  const px = new Uint8Array(dirs.length * 4);
  renderer.readRenderTargetPixels(target, 0, 0, dirs.length, 1, px);
  renderer.setRenderTarget(null);
  target.dispose();
  return Array.from(px);
}

// A block-compressed KTX2 probe: (1) three's stock KTX2Loader (what it returns, or its
// error) and raw lookups of its texture; (2) cubeprobe-three.js's loadProbe as
// scene.background, seen from the centre along each direction, and raw lookups of its texture.
async function compressedCube({ url, dirs }) {
  const renderer = makeRenderer(16);
  const gl = renderer.getContext();
  const extensions = gl.getSupportedExtensions().filter((e) => /compress/i.test(e));
  const buffer = await (await fetch(url)).arrayBuffer();
  const loader = await ktx2Loader(renderer);
  const stock = {};
  try {
    const texture = await new Promise((resolve, reject) => loader.parse(buffer.slice(0), resolve, reject));
    Object.assign(stock, { className: texture.constructor.name,
      isCompressedCubeTexture: texture.isCompressedCubeTexture === true, format: texture.format,
      colorSpace: texture.colorSpace, faces: texture.image.length, levels: texture.image[0].mipmaps.length,
      raw: rawLookups(renderer, texture, dirs) });
    texture.dispose();
  } catch (error) {
    stock.error = String(error?.message ?? error);
  }
  const probe = await loadProbe(url, { three: THREE, ktx2Loader: loader, renderer });
  const raw = rawLookups(renderer, probe, dirs);
  const scene = new THREE.Scene();
  scene.background = probe;
  const background = [];
  for (const d of dirs) {
    renderer.render(scene, camera({ fov: 10, position: [0, 0, 0], target: d }));
    const canvas = readCanvas(renderer);
    background.push(Array.from(canvas.subarray((8 * 16 + 8) * 4, (8 * 16 + 8) * 4 + 3)));
  }
  const ours = { ...probe.userData.cubeprobe, className: probe.constructor.name,
    format: probe.format, colorSpace: probe.colorSpace, levels: probe.image[0].mipmaps.length, raw };
  renderer.dispose();
  renderer.domElement.remove();
  const formats = { RGBA_BPTC_Format: THREE.RGBA_BPTC_Format, RGB_BPTC_UNSIGNED_Format: THREE.RGB_BPTC_UNSIGNED_Format,
    RGBA_ASTC_4x4_Format: THREE.RGBA_ASTC_4x4_Format,
    SRGBColorSpace: THREE.SRGBColorSpace, LinearSRGBColorSpace: THREE.LinearSRGBColorSpace };
  return { extensions, stock, ours, background, formats };
}

// A white Lambert sphere lit only by the LightProbe from the SH JSON at `url`, and three's
// SphericalHarmonics3.getIrradianceAt for each of `normals` (the reference).
async function lightProbeScene({ url, size, view, normals, sphere }) {
  const renderer = makeRenderer(size);
  const light = await loadLightProbe(url, { three: THREE });
  const scene = new THREE.Scene();
  scene.add(light);
  scene.add(new THREE.Mesh(new THREE.SphereGeometry(1, sphere[0], sphere[1]),
    new THREE.MeshLambertMaterial({ color: 0xffffff })));
  renderer.render(scene, camera(view));
  const pixels = base64(readCanvas(renderer));
  const irradiance = normals.map((n) => light.sh.getIrradianceAt(new THREE.Vector3().fromArray(n), new THREE.Vector3()).toArray());
  renderer.dispose();
  renderer.domElement.remove();
  return { pixels, irradiance, isLightProbe: light.isLightProbe === true };
}

// A mirror sphere whose MeshLambertMaterial samples its envMap directly (reflectivity 1, mix),
// with or without applyLookupCorrection.
async function directEnvScene({ url, size, view, sphere, correct }) {
  const renderer = makeRenderer(size);
  const probe = await loadProbe(url, { three: THREE });
  const material = new THREE.MeshLambertMaterial({ color: 0x000000, envMap: probe,
    combine: THREE.MixOperation, reflectivity: 1 });
  if (correct) applyLookupCorrection(material, probe, { three: THREE });
  const scene = new THREE.Scene();
  scene.add(new THREE.Mesh(new THREE.SphereGeometry(1, sphere[0], sphere[1]), material));
  renderer.render(scene, camera(view));
  const pixels = base64(readCanvas(renderer));
  renderer.dispose();
  renderer.domElement.remove();
  return { pixels, info: probe.userData.cubeprobe };
}

// A ggx chain from the service: a mirror sphere (MeshStandardMaterial, metalness 1, roughness
// 0) lit by scene.environment, then, for each of `levels`, a sphere that samples that one
// level of the chain (applyLookupCorrection's `level`) as a user of the prefiltered levels
// must: PMREM refilters level 0 and ignores the rest.
async function ggxScene({ url, size, view, sphere, levels }) {
  const renderer = makeRenderer(size);
  const probe = await loadProbe(url, { three: THREE, ktx2Loader: await ktx2Loader(renderer) });
  const geometry = new THREE.SphereGeometry(1, sphere[0], sphere[1]);
  const scene = new THREE.Scene();
  scene.environment = probe;
  const mesh = new THREE.Mesh(geometry,
    new THREE.MeshStandardMaterial({ color: 0xffffff, metalness: 1, roughness: 0 }));
  scene.add(mesh);
  const cam = camera(view);
  renderer.render(scene, cam);
  const mirror = base64(readCanvas(renderer));
  scene.environment = null;
  const rough = [];
  for (const level of levels) {
    const material = new THREE.MeshLambertMaterial({ color: 0x000000, envMap: probe,
      combine: THREE.MixOperation, reflectivity: 1 });
    mesh.material = applyLookupCorrection(material, probe, { three: THREE, level });
    renderer.render(scene, cam);
    rough.push(base64(readCanvas(renderer)));
  }
  const info = { ...probe.userData.cubeprobe, mipmaps: probe.mipmaps.length };
  renderer.dispose();
  renderer.domElement.remove();
  return { mirror, rough, info };
}

// The module copied elsewhere (nothing next to it), given ktx-parse and fzstd by the caller.
async function fromACopy({ url }) {
  const copy = await import('/copy/cubeprobe-three.js');
  const ktxParse = await import('/static/vendor/ktx-parse/ktx-parse.js');
  const { decompress } = await import('/static/vendor/fzstd/fzstd.js');
  const probe = await copy.loadProbe(url, { three: THREE, ktxParse, zstdDecompress: decompress });
  let missing = null;
  try {
    await copy.loadProbe(url, { three: THREE });
  } catch (error) {
    missing = String(error);
  }
  return { info: probe.userData.cubeprobe, isCubeTexture: probe.isCubeTexture, missing };
}

window.harness = { compressedCube, fromACopy, mirrorScene, ggxScene, ddsAxes, lightProbeScene, directEnvScene, revision: THREE.REVISION, SUPPORTED_THREE };
document.body.dataset.ready = 'true';
