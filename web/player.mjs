// The dynmesh player page: opens a .dmc or a glTF with DYNMESH_vertex_animation (file
// picker, drag and drop, ?url=), plays it with DynmeshPlayer, decoding in a Web Worker.
// scripts/build-web.sh bundles it with three.js, the worker and the wasm into one HTML file.
// For tests, `window.dynmeshPage` exposes { open(source, name), player, stream, state, error }.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DynmeshWorker, openDynmesh } from '../js/dynmesh.mjs';
import { DynmeshGLTFPlugin, geometryOf } from '../js/dynmesh-three.mjs';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);

// the worker and the decoder: inlined by the build, else beside the sources
const inline = globalThis.DYNMESH_INLINE;
const fromBase64 = (s) => Uint8Array.from(atob(s), (c) => c.charCodeAt(0));
const worker = new DynmeshWorker(
  inline
    ? {
        wasm: fromBase64(inline.wasm),
        createWorker: () => new Worker(URL.createObjectURL(new Blob([fromBase64(inline.worker)], { type: 'text/javascript' }))),
      }
    : {
        wasm: new URL('../target/wasm32-unknown-unknown/wasm/dynmesh_wasm.wasm', import.meta.url),
        createWorker: () => new Worker(new URL('../js/dynmesh-worker.mjs', import.meta.url), { type: 'module' }),
      },
);

const canvas = $('view');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x1d2025);
scene.add(new THREE.HemisphereLight(0xffffff, 0x444455, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.2);
sun.position.set(2, 4, 3);
scene.add(sun);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
const controls = new OrbitControls(camera, canvas);

const page = { player: null, stream: null, state: 'empty', error: null, object: null, open, frame: -1 };
globalThis.dynmeshPage = page;

function setState(state) {
  page.state = state;
  document.body.dataset.state = state;
}

function showError(e) {
  page.error = e.message || String(e);
  $('error').textContent = page.error;
  setState('error');
  $('play').disabled = true;
}

const kb = (n) => (n >= 1 << 20 ? `${(n / (1 << 20)).toFixed(2)} MB` : `${(n / 1024).toFixed(1)} KB`);

function resize() {
  const w = canvas.clientWidth;
  const h = canvas.clientHeight;
  if (canvas.width !== w || canvas.height !== h) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(1, h);
    camera.updateProjectionMatrix();
  }
}

function frameBox(box) {
  const size = box.getSize(new THREE.Vector3()).length() || 1;
  const center = box.getCenter(new THREE.Vector3());
  controls.target.copy(center);
  camera.position.copy(center).add(new THREE.Vector3(0.55, 0.35, 1).normalize().multiplyScalar(size * 1.3));
  camera.near = size / 100;
  camera.far = size * 100;
  camera.updateProjectionMatrix();
  controls.update();
}

function clear() {
  page.player?.dispose();
  if (page.object) scene.remove(page.object);
  page.player = page.stream = page.object = page.error = null;
  page.frame = -1;
}

function ui(player, bytes, name) {
  const stream = player.stream;
  const raw = stream.vertexCount * stream.frameCount * 12;
  const sizes = () => {
    const s = stream.byteLength;
    if (s && bytes && s !== bytes) return `stream <b>${kb(s)}</b> (file ${kb(bytes)}) against ${kb(raw)} raw (${(raw / s).toFixed(1)}×)`;
    return bytes ? `<b>${kb(bytes)}</b> against ${kb(raw)} raw (${(raw / bytes).toFixed(1)}×)` : `${kb(raw)} raw`;
  };
  $('name').textContent = `${name}: ${stream.vertexCount} vertices, ${stream.frameCount} frames at ${player.frameRate} fps`;
  $('sizes').innerHTML = sizes();
  const scrub = $('scrub');
  scrub.max = String(stream.frameCount - 1);
  scrub.disabled = false;
  $('play').disabled = false;
  player.onFrame = (i) => {
    page.frame = i;
    scrub.value = String(i);
    $('frame').textContent = `frame ${i + 1} / ${stream.frameCount}`;
    $('decode').textContent = `decode ${player.decodeTime.toFixed(2)} ms/frame (worker), ${player.latency.toFixed(1)} ms to screen`;
    $('normalsTime').textContent = player.normals ? `normals ${player.normalsTime.toFixed(2)} ms/frame` : '';
  };
  player.onError = showError;
  player.onFrame(player.frame);
}

/** Opens bytes (ArrayBuffer or typed array), a Blob or a URL; `name` for the labels. */
async function open(source, name = 'stream') {
  clear();
  setState('loading');
  $('hint').style.display = 'none';
  $('error').textContent = '';
  try {
    let bytes = null;
    if (typeof source === 'string' || source instanceof URL) {
      const r = await fetch(source);
      if (!r.ok) throw new Error(`${source}: HTTP ${r.status} ${r.statusText}`);
      const head = r.headers.get('content-length');
      bytes = head ? Number(head) : null;
      if (/\.(glb|gltf)$/i.test(new URL(source, location.href).pathname)) source = await r.arrayBuffer();
      else source = r; // a .dmc streams: it opens before it has all arrived
    } else if (source instanceof Blob) {
      bytes = source.size;
      if (/\.(glb|gltf)$/i.test(name)) source = await source.arrayBuffer();
    }
    if (source instanceof ArrayBuffer || ArrayBuffer.isView(source)) {
      const u8 = source instanceof ArrayBuffer ? new Uint8Array(source) : new Uint8Array(source.buffer, source.byteOffset, source.byteLength);
      bytes = u8.length;
      if (u8[0] === 0x67 && u8[1] === 0x6c && u8[2] === 0x54 && u8[3] === 0x46) return await openGltf(u8, name);
    }
    const stream = await openDynmesh(source, { worker });
    const normals = $('normals').checked;
    const { geometry, player } = await geometryOf(stream, { normals });
    const material = new THREE.MeshStandardMaterial({ color: 0xd8a572, roughness: 0.7, side: THREE.DoubleSide, flatShading: !normals });
    const mesh = new THREE.Mesh(geometry, material);
    mesh.frustumCulled = false;
    start(mesh, player, bytes, name, [player], false);
    // once every byte is in: the camera takes in five frames of the clip (a walk leaves
    // frame 0's box), and the page is ready
    const n = await stream.loaded;
    const box = new THREE.Box3();
    for (const i of [0, 1, 2, 3, 4].map((k) => Math.round((k * (stream.frameCount - 1)) / 4))) {
      const f = await stream.decodeFrame(i);
      box.union(new THREE.Box3().setFromArray(f));
    }
    if (page.player !== player) return;
    frameBox(box);
    ui(player, n, name);
    setState('ready');
  } catch (e) {
    showError(e);
  }
}

async function openGltf(u8, name) {
  // a glTF's normals are frame 0's: recomputed per frame by default (the box clears it)
  $('normals').checked = true;
  const loader = new GLTFLoader();
  loader.register((parser) => new DynmeshGLTFPlugin(parser, { worker, normals: $('normals').checked }));
  const gltf = await loader.parseAsync(u8.slice().buffer, '');
  const players = gltf.userData.dynmeshPlayers || [];
  if (!players.length) throw new Error(`${name} has no primitive with DYNMESH_vertex_animation (write one with dynmesh encode in.glb -o out.glb)`);
  await Promise.all(players.map((p) => p.stream.loaded));
  start(gltf.scene, players[0], u8.length, name, players);
}

function start(object, player, bytes, name, all = [player], ready = true) {
  page.object = object;
  page.player = player;
  page.players = all;
  page.stream = player.stream;
  scene.add(object);
  frameBox(new THREE.Box3().setFromObject(object));
  ui(player, bytes, name);
  if (ready) setState('ready');
  if (params.get('autoplay') !== '0') play(true);
}

function play(on) {
  const p = page.player;
  if (!p) return;
  for (const q of page.players) on ? q.play() : q.pause();
  $('play').textContent = on ? 'Pause' : 'Play';
}

$('play').addEventListener('click', () => play(!page.player?.playing));
$('scrub').addEventListener('input', (e) => {
  play(false);
  for (const q of page.players || []) q.seek(Number(e.target.value)).catch(showError);
});
$('normals').addEventListener('change', (e) => {
  for (const q of page.players || []) {
    q.normals = e.target.checked;
    q.frame = -1; // show the frame again, with or without
  }
  page.object?.traverse((o) => {
    if (o.isMesh && o.material.flatShading !== undefined && !o.geometry.attributes.uv) {
      o.material.flatShading = !e.target.checked;
      o.material.needsUpdate = true;
    }
  });
});
$('file').addEventListener('change', (e) => {
  const f = e.target.files[0];
  if (f) open(f, f.name);
});
addEventListener('dragover', (e) => {
  e.preventDefault();
  document.body.classList.add('dragging');
});
addEventListener('dragleave', (e) => {
  if (!e.relatedTarget) document.body.classList.remove('dragging');
});
addEventListener('drop', (e) => {
  e.preventDefault();
  document.body.classList.remove('dragging');
  const f = e.dataTransfer.files[0];
  if (f) open(f, f.name);
});

let last = performance.now();
renderer.setAnimationLoop(() => {
  const t = performance.now();
  const dt = (t - last) / 1000;
  last = t;
  for (const q of page.players || []) q.update(dt);
  resize();
  controls.update();
  renderer.render(scene, camera);
});

// what to open first: the demo's inlined data, else ?url=
const data = $('dynmesh-data');
if (data && data.textContent.trim()) open(fromBase64(data.textContent.trim()), data.dataset.name || 'demo');
else if (params.get('url')) open(params.get('url'), params.get('url').split('/').pop());
