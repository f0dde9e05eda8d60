// Babylon.js harness (the real @babylonjs/core package): does its loader take cubeprobe's
// KTX2 cube as a cube, and does it take the DDS one; what does a skybox show along each axis.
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

window.babylon = { skybox, version: Engine.Version };
document.body.dataset.ready = 'true';
