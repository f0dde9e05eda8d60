// The three.js peer of bench/three_bench.py: GLTFLoader (with the Draco, KTX2 and meshopt
// decoders a user adds) parses a glTF file, a CubeCamera renders the six faces at N and
// readRenderTargetPixels reads each face back, as a headless probe script would.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { KTX2Loader } from 'three/addons/loaders/KTX2Loader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';

const renderer = new THREE.WebGLRenderer({ antialias: false });
renderer.setSize(16, 16);
renderer.outputColorSpace = THREE.SRGBColorSpace;
const loader = new GLTFLoader()
  .setDRACOLoader(new DRACOLoader().setDecoderPath('/node_modules/three/examples/jsm/libs/draco/'))
  .setKTX2Loader(new KTX2Loader().setTranscoderPath('/node_modules/three/examples/jsm/libs/basis/').detectSupport(renderer))
  .setMeshoptDecoder(MeshoptDecoder);
const scenes = {};

function probe(scene, n, position) {
  const target = new THREE.WebGLCubeRenderTarget(n);
  const camera = new THREE.CubeCamera(0.05, 1000, target);
  camera.position.fromArray(position);
  scene.add(camera);
  const pixels = new Uint8Array(n * n * 4);
  let sum = 0;
  camera.update(renderer, scene);
  for (let face = 0; face < 6; face++) {
    renderer.readRenderTargetPixels(target, 0, 0, n, n, pixels, face);
    sum += pixels[0];
  }
  scene.remove(camera);
  target.dispose();
  return sum;
}

// Parse the file and render its first probe: {ms} (parse + first render + readback).
window.loadScene = async (name, n, position) => {
  const data = await (await fetch(`/files/${name}`)).arrayBuffer();
  const t0 = performance.now();
  const gltf = await loader.parseAsync(data, '');
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0.5, 0.7, 1.0);
  scene.add(new THREE.AmbientLight(0xffffff, 0.1));
  scene.add(gltf.scene);
  probe(scene, n, position);
  scenes[name] = scene;
  return performance.now() - t0;
};

// A warm probe of a loaded scene: ms of render and readback.
window.probeScene = (name, n, position) => {
  const t0 = performance.now();
  probe(scenes[name], n, position);
  return performance.now() - t0;
};

document.body.dataset.ready = 'true';
