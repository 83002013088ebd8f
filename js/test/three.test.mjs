// dynmesh-three.mjs in Node (no WebGL needed): the loader's geometry holds the decoded
// frames bit for bit, the player's clock follows the stream's frame rate (play, pause,
// loop, rate, setTime, seek), the normals match three's own, and the GLTFLoader plugin
// plays a glTF primitive with seam copies through its vertexMap.
// Run: cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm;
// (cd js && npm ci); node --test js/test/
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { tmpdir } from 'node:os';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';
import { BufferAttribute, BufferGeometry } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { load } from '../dynmesh-wasm.mjs';
import { DynmeshLoader, DynmeshGLTFPlugin, DynmeshPlayer, vertexNormals, streamTriangles, EXTENSION } from '../dynmesh-three.mjs';
import { openDynmesh, triangulate } from '../dynmesh.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const golden = join(root, 'testdata', 'golden', '1.0');
const wasm = readFileSync(join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm'));
const dm = await load(wasm);
const options = { worker: false, wasm };
const bits = (f) => Array.from(new Uint32Array(f.buffer, f.byteOffset, f.length));

test('DynmeshLoader: a geometry indexed by the faces, showing the frames sought bit for bit', async () => {
  const bytes = readFileSync(join(golden, 'timing_24fps_wave.dmc'));
  const whole = dm.decode(bytes);
  const { geometry, player, stream } = await new DynmeshLoader(undefined, options).parse(bytes);
  assert.deepEqual(Array.from(geometry.index.array), Array.from(triangulate(whole.faces)));
  const pos = geometry.attributes.position.array;
  assert.deepEqual(bits(pos), bits(whole.frames[0]));
  for (const i of [3, whole.frames.length - 1, 1]) {
    await player.seek(i);
    assert.equal(player.frame, i);
    assert.deepEqual(bits(pos), bits(whole.frames[i]), `frame ${i}`);
  }
  await assert.rejects(player.seek(whole.frames.length), /does not exist/);
  assert.ok(geometry.boundingSphere.radius > 0);
  stream.close();
});

test('DynmeshPlayer: time from the stream frame rate, play, pause, loop, rate', async () => {
  const bytes = readFileSync(join(golden, 'timing_24fps_wave.dmc'));
  const whole = dm.decode(bytes);
  assert.equal(whole.info.frameRate, 24);
  const { player } = await new DynmeshLoader(undefined, options).parse(bytes);
  const n = player.frameCount;
  assert.equal(player.frameRate, 24);
  assert.equal(player.duration, n / 24);
  const settle = async () => {
    await player._queue;
  };
  // paused: the clock stands
  player.update(1);
  await settle();
  assert.equal(player.frame, 0);
  player.play();
  player.update(2.5 / 24); // 2.5 frames in
  await settle();
  assert.equal(player.frame, 2);
  player.playbackRate = 2;
  player.update(1 / 24); // two more
  await settle();
  assert.equal(player.frame, 4);
  // past the end: loops
  player.playbackRate = 1;
  player.update(n / 24);
  await settle();
  assert.equal(player.frame, 4);
  player.pause();
  player.update(3 / 24);
  await settle();
  assert.equal(player.frame, 4);
  // held at the end without loop, and stopped
  player.loop = false;
  await player.setTime(1000);
  assert.equal(player.frame, n - 1);
  player.play().update(1);
  assert.equal(player.playing, false);
  await player.setTime(1 / 24);
  assert.equal(player.frame, 1);
  assert.deepEqual(bits(player.geometry.attributes.position.array), bits(whole.frames[1]));
  player.dispose();
});

test('per-frame normals: the area-weighted normals three computes, the same across seam copies', async () => {
  const bytes = readFileSync(join(golden, 'default_bending.dmc'));
  const whole = dm.decode(bytes);
  const tri = triangulate(whole.faces);
  const g = new BufferGeometry();
  g.setAttribute('position', new BufferAttribute(whole.frames[2].slice(), 3));
  g.setIndex(new BufferAttribute(tri, 1));
  g.computeVertexNormals();
  const ours = vertexNormals(whole.frames[2], tri, new Float32Array(whole.frames[2].length));
  const theirs = g.attributes.normal.array;
  for (let i = 0; i < ours.length; i++) assert.ok(Math.abs(ours[i] - theirs[i]) < 1e-5, `normal ${i}: ${ours[i]} against ${theirs[i]}`);
  // mapped: each copy takes its stream vertex's normal
  const map = Uint32Array.from([4, 0, 4]);
  const mapped = vertexNormals(whole.frames[2], tri, new Float32Array(9), map);
  assert.deepEqual(Array.from(mapped.subarray(0, 3)), Array.from(ours.subarray(12, 15)));
  assert.deepEqual(Array.from(mapped.subarray(6, 9)), Array.from(ours.subarray(12, 15)));
  // the player keeps them per frame
  const stream = await openDynmesh(bytes, options);
  const geometry = new BufferGeometry();
  const player = new DynmeshPlayer(stream, geometry, { normals: true });
  await player.seek(2);
  assert.deepEqual(Array.from(geometry.attributes.normal.array), Array.from(ours));
  assert.ok(player.normalsTime >= 0);
  stream.close();
});

// a .glb of one primitive: the stream's vertices, then copies of the first `k` of them that
// every other triangle uses instead (seams), indexed; POSITION is frame 0 through vertexMap
function glbOf(stream, frame0, tri, k) {
  const v = stream.info.vertexCount;
  const map = Uint32Array.from([...Array(v).keys(), ...Array(k).keys()]);
  const index = Uint32Array.from(tri, (x, i) => (Math.floor(i / 3) % 2 === 1 && x < k ? v + x : x));
  const position = new Float32Array(map.length * 3);
  map.forEach((s, i) => position.set(frame0.subarray(3 * s, 3 * s + 3), 3 * i));
  const parts = [position, index, map, stream.bytes];
  const views = [];
  let at = 0;
  for (const p of parts) {
    views.push({ buffer: 0, byteOffset: at, byteLength: p.byteLength });
    at += (p.byteLength + 3) & ~3;
  }
  const bin = new Uint8Array(at);
  parts.forEach((p, i) => bin.set(new Uint8Array(p.buffer, p.byteOffset, p.byteLength), views[i].byteOffset));
  const min = [0, 1, 2].map((c) => Math.min(...position.filter((_, i) => i % 3 === c)));
  const max = [0, 1, 2].map((c) => Math.max(...position.filter((_, i) => i % 3 === c)));
  const json = {
    asset: { version: '2.0' },
    extensionsUsed: [EXTENSION],
    buffers: [{ byteLength: bin.length }],
    bufferViews: views,
    accessors: [
      { bufferView: 0, componentType: 5126, count: map.length, type: 'VEC3', min, max },
      { bufferView: 1, componentType: 5125, count: index.length, type: 'SCALAR' },
      { bufferView: 2, componentType: 5125, count: map.length, type: 'SCALAR' },
    ],
    meshes: [
      {
        primitives: [
          {
            attributes: { POSITION: 0 },
            indices: 1,
            mode: 4,
            extensions: { [EXTENSION]: { bufferView: 3, vertexMap: 2, frameCount: stream.info.frameCount, frameRate: 12 } },
          },
        ],
      },
    ],
    nodes: [{ mesh: 0 }],
    scenes: [{ nodes: [0] }],
    scene: 0,
  };
  let text = new TextEncoder().encode(JSON.stringify(json));
  const pad = (b, fill) => {
    const out = new Uint8Array((b.length + 3) & ~3).fill(fill);
    out.set(b);
    return out;
  };
  text = pad(text, 0x20);
  const total = 12 + 8 + text.length + 8 + bin.length;
  const glb = new Uint8Array(total);
  const dv = new DataView(glb.buffer);
  dv.setUint32(0, 0x46546c67, true);
  dv.setUint32(4, 2, true);
  dv.setUint32(8, total, true);
  dv.setUint32(12, text.length, true);
  dv.setUint32(16, 0x4e4f534a, true);
  glb.set(text, 20);
  dv.setUint32(20 + text.length, bin.length, true);
  dv.setUint32(24 + text.length, 0x004e4942, true);
  glb.set(bin, 28 + text.length);
  return { glb, map, index };
}

test(`GLTFLoader plugin: ${EXTENSION} plays the primitive through its vertexMap`, async () => {
  const bytes = readFileSync(join(golden, 'default_grid.dmc'));
  const whole = dm.decode(bytes);
  const tri = triangulate(whole.faces);
  const { glb, map, index } = glbOf({ info: whole.info, bytes }, whole.frames[0], tri, 5);
  // the stream's faces from the primitive's: the seam copies map back
  assert.deepEqual(Array.from(streamTriangles(index, map.length, map)), Array.from(tri));
  const loader = new GLTFLoader();
  loader.register((parser) => new DynmeshGLTFPlugin(parser, options));
  const gltf = await loader.parseAsync(glb.buffer, '');
  const players = gltf.userData.dynmeshPlayers;
  assert.equal(players.length, 1);
  const player = players[0];
  assert.equal(player.frameRate, 12, "the extension's frame rate");
  let mesh;
  gltf.scene.traverse((o) => o.isMesh && (mesh = o));
  assert.equal(mesh.userData.dynmesh, player);
  const pos = mesh.geometry.attributes.position.array;
  for (const f of [0, whole.frames.length - 1, 1]) {
    await player.seek(f);
    const want = new Float32Array(pos.length);
    map.forEach((s, i) => want.set(whole.frames[f].subarray(3 * s, 3 * s + 3), 3 * i));
    assert.deepEqual(bits(pos), bits(want), `frame ${f}`);
  }
  // a wrong frame count is an error naming the primitive
  const bad = glbOf({ info: { ...whole.info, frameCount: whole.info.frameCount + 1 }, bytes }, whole.frames[0], tri, 5);
  const l2 = new GLTFLoader();
  l2.register((parser) => new DynmeshGLTFPlugin(parser, options));
  await assert.rejects(l2.parseAsync(bad.glb.buffer, ''), (e) => /mesh 0 primitive 0/.test(e.message) && /frames/.test(e.message));
  player.dispose();
});

test(`GLTFLoader plugin: the committed compressed glTF (two streams of external connectivity) decodes as dynmesh decode does`, async () => {
  const gltfPath = join(root, 'testdata', 'gltf', 'interp_compressed.gltf');
  const dir = mkdtempSync(join(tmpdir(), 'dynmesh-js-gltf-'));
  try {
    const pc2 = join(dir, 'interp.pc2');
    execFileSync('cargo', ['run', '--release', '--quiet', '--locked', '-p', 'dynmesh-cli', '--', 'decode', gltfPath, '-o', pc2], {
      cwd: root,
      stdio: ['ignore', 'ignore', 'inherit'],
    });
    const b = readFileSync(pc2);
    const vertices = b.readInt32LE(16);
    const frames = b.readInt32LE(28);
    const native = new Uint32Array(b.buffer.slice(b.byteOffset + 32, b.byteOffset + 32 + vertices * frames * 12));
    // three's FileLoader (the buffer's data: URI) reports progress with a browser class
    globalThis.ProgressEvent ??= class extends Event {
      constructor(type, init = {}) {
        super(type);
        Object.assign(this, init);
      }
    };
    const loader = new GLTFLoader();
    loader.register((parser) => new DynmeshGLTFPlugin(parser, options));
    const gltf = await loader.parseAsync(readFileSync(gltfPath, 'utf8'), '');
    const players = gltf.userData.dynmeshPlayers;
    assert.equal(players.length, 2);
    assert.equal(players.reduce((n, p) => n + p.stream.vertexCount, 0), vertices);
    for (let f = 0; f < frames; f++) {
      // the streams' vertices one after the other, as decode writes them
      const got = [];
      for (const p of players) {
        await p.seek(f);
        const frame = await p.stream.decodeFrame(f);
        const pos = p.geometry.attributes.position.array;
        p.vertexMap.forEach((s, j) => {
          for (let c = 0; c < 3; c++) assert.equal(pos[3 * j + c], frame[3 * s + c], `frame ${f} vertex ${j}`);
        });
        got.push(...bits(frame));
      }
      assert.deepEqual(got, Array.from(native.subarray(f * vertices * 3, (f + 1) * vertices * 3)), `frame ${f}`);
    }
    for (const p of players) p.dispose();
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
