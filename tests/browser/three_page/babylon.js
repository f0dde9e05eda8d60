// Babylon.js harness (the real @babylonjs/core package): does its loader take cubeprobe's
// KTX2 cube as a cube, and does it take the DDS one; what does a skybox show along each axis;
// app/static/cubeprobe-babylon.js's cubes on a mirror sphere, and their texels per level.
const B = '/node_modules/@babylonjs/core/';
const { Engine } = await import(B + 'Engines/engine.js');
const { Scene } = await import(B + 'scene.js');
const { CubeTexture } = await import(B + 'Materials/Textures/cubeTexture.js');
const { Texture } = await import(B + 'Materials/Textures/texture.js');
const { StandardMaterial } = await import(B + 'Materials/standardMaterial.js');
const { CreateBox } = await import(B + 'Meshes/Builders/boxBuilder.js');
const { FreeCamera } = await import(B + 'Cameras/freeCamera.js');
const { Vector3, Color3, Color4 } = await import(B + 'Maths/math.js');
const { DDSTools } = await import(B + 'Misc/dds.js');
const { CreateSphere } = await import(B + 'Meshes/Builders/sphereBuilder.js');
const { PBRMaterial } = await import(B + 'Materials/PBR/pbrMaterial.js');
const { loadProbe, ktx2ToDds, SUPPORTED_BABYLON } = await import('/static/cubeprobe-babylon.js');

const canvas = document.getElementById('c');
const engine = new Engine(canvas, false, { preserveDrawingBuffer: true, stencil: false });

function load(url) {
  return new Promise((resolve) => {
    const scene = new Scene(engine);
    const texture = new CubeTexture(url, scene, null, false, null,
      () => resolve({ scene, texture, error: null }),
      (message, exception) => resolve({ scene, texture, error: String(message ?? exception) }));
  });
}

async function skybox({ url, dirs }) {
  const bytes = await (await fetch(url)).arrayBuffer();
  const { scene, texture, error } = await load(url);
  const result = { error, isCube: texture.isCube, ready: texture.isReady() };
  if (url.endsWith('.dds')) {
    const info = DDSTools.GetDDSInfo(new Uint8Array(bytes));
    result.dds = { isCube: info.isCube, mipmapCount: info.mipmapCount, width: info.width,
      isRGB: info.isRGB, dxgiFormat: info.dxgiFormat ?? null, textureType: info.textureType };
  }
  if (error) { scene.dispose(); return result; }
  scene.clearColor = new Color4(0, 0, 0, 1);
  const box = CreateBox('sky', { size: 100 }, scene);
  const material = new StandardMaterial('sky', scene);
  material.backFaceCulling = false;
  material.disableLighting = true;
  material.diffuseColor = new Color3(0, 0, 0);
  material.specularColor = new Color3(0, 0, 0);
  texture.coordinatesMode = Texture.SKYBOX_MODE;
  material.reflectionTexture = texture;
  box.material = material;
  box.infiniteDistance = true;
  const camera = new FreeCamera('eye', new Vector3(0, 0, 0), scene);
  camera.fov = 0.2;
  camera.minZ = 0.1;
  await scene.whenReadyAsync();
  result.colours = [];
  for (const d of dirs) {
    camera.setTarget(new Vector3(d[0], d[1], d[2]));
    scene.render();
    const px = await engine.readPixels(7, 7, 1, 1);
    result.colours.push(Array.from(px).slice(0, 3));
  }
  scene.dispose();
  return result;
}

function base64(view) {
  const bytes = new Uint8Array(view.buffer, view.byteOffset, view.byteLength);
  let text = '';
  for (let i = 0; i < bytes.length; i += 0x8000) text += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(text);
}

// A mirror sphere (StandardMaterial, reflectionTexture in CUBIC_MODE, nothing else lit) seen
// by a FreeCamera at view.position looking at the origin (vertical fov in degrees), with the
// cube from cubeprobe-babylon.js (via 'module') or Babylon's own DDS loader (via 'babylon').
// Returns the canvas (rows bottom first, as GL reads them), the texture's description and,
// with `texels`, every level of every face as Babylon reads its texels back. With `pbr`: a
// PBRMaterial (metallic 1, roughness 0, white) lit by the cube as scene.environmentTexture.
async function mirrorSphere({ url, via, size, view, segments, texels, pbr }) {
  canvas.width = size;
  canvas.height = size;
  engine.resize();
  const scene = new Scene(engine);
  let texture;
  if (via === 'module') {
    texture = await loadProbe(url, { BABYLON: { CubeTexture }, scene });
  } else {
    texture = await new Promise((resolve, reject) => {
      const cube = new CubeTexture(url, scene, null, false, null, () => resolve(cube),
        (message, exception) => reject(new Error(String(message ?? exception))));
    });
  }
  scene.clearColor = new Color4(0, 0, 0, 1);
  const ball = CreateSphere('ball', { diameter: 2, segments }, scene);
  if (pbr) {
    const material = new PBRMaterial('mirror', scene);
    material.metallic = 1;
    material.roughness = 0;
    material.albedoColor = new Color3(1, 1, 1);
    scene.environmentTexture = texture;
    ball.material = material;
  } else {
    const material = new StandardMaterial('mirror', scene);
    material.disableLighting = true;
    material.diffuseColor = new Color3(0, 0, 0);
    material.specularColor = new Color3(0, 0, 0);
    material.reflectionTexture = texture;
    ball.material = material;
  }
  const camera = new FreeCamera('eye', new Vector3(...view.position), scene);
  camera.setTarget(new Vector3(...view.target));
  camera.fov = (view.fov * Math.PI) / 180;
  camera.minZ = 0.1;
  await scene.whenReadyAsync();
  scene.render();
  const pixels = base64(await engine.readPixels(0, 0, size, size));
  const internal = texture.getInternalTexture();
  const info = { isCube: texture.isCube, gammaSpace: texture.gammaSpace, type: internal.type,
    coordinatesMode: texture.coordinatesMode, CUBIC_MODE: Texture.CUBIC_MODE,
    width: internal.width, className: texture.getClassName(),
    generateMipMaps: internal.generateMipMaps, cubeprobe: texture.metadata?.cubeprobe ?? null };
  const levels = [];
  for (let level = 0; texels && (internal.width >> level) >= 1; level++) {
    const faces = [];
    for (let face = 0; face < 6; face++) {
      const data = await texture.readPixels(face, level);
      faces.push({ kind: data.constructor.name, data: base64(data) });
    }
    levels.push(faces);
  }
  scene.dispose();
  return { pixels, info, levels };
}

async function toDds({ url }) {
  return base64(await ktx2ToDds(url));
}

// The module copied elsewhere (nothing next to it), given ktx-parse and fzstd by the caller.
async function fromACopy({ url }) {
  const copy = await import('/copy/cubeprobe-babylon.js');
  const ktxParse = await import('/static/vendor/ktx-parse/ktx-parse.js');
  const { decompress } = await import('/static/vendor/fzstd/fzstd.js');
  const scene = new Scene(engine);
  const probe = await copy.loadProbe(url, { BABYLON: { CubeTexture }, scene, ktxParse, zstdDecompress: decompress });
  let missing = null;
  try {
    await copy.loadProbe(url, { BABYLON: { CubeTexture }, scene });
  } catch (error) {
    missing = String(error);
  }
  const result = { info: probe.metadata.cubeprobe, isCube: probe.isCube, ready: probe.isReady(), missing };
  scene.dispose();
  return result;
}

window.babylon = { skybox, mirrorSphere, toDds, fromACopy, version: Engine.Version, SUPPORTED_BABYLON };
document.body.dataset.ready = 'true';
