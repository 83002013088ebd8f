// What recomputing the normals costs per frame (DynmeshPlayer's `normals: true`): the
// player's vertexNormals, seam-free through a vertexMap, against three.js's own
// computeVertexNormals, on every frame of the .dmc files given. Prints milliseconds a frame
// (median of 5 passes over all frames). Node's V8 is Chromium's, so the figures carry over.
// Run: (cd js && npm ci); cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm
//      node js/bench/normals.mjs a.dmc [b.dmc ...]
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { basename, dirname, join } from 'node:path';
import { BufferAttribute, BufferGeometry } from 'three';
import { load } from '../dynmesh-wasm.mjs';
import { triangulate } from '../dynmesh.mjs';
import { vertexNormals } from '../dynmesh-three.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const dm = await load(readFileSync(join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm')));
const median = (xs) => xs.sort((a, b) => a - b)[xs.length >> 1];

console.log('file                      vertices  triangles  frames  vertexNormals ms/frame  three computeVertexNormals ms/frame');
for (const path of process.argv.slice(2)) {
  const { info, faces, frames } = dm.decode(readFileSync(path));
  const tri = triangulate(faces);
  const out = new Float32Array(info.vertexCount * 3);
  const g = new BufferGeometry();
  g.setIndex(new BufferAttribute(tri, 1));
  const pos = new BufferAttribute(new Float32Array(info.vertexCount * 3), 3);
  g.setAttribute('position', pos);
  const ours = [];
  const theirs = [];
  for (let pass = 0; pass < 5; pass++) {
    let t = performance.now();
    for (const f of frames) vertexNormals(f, tri, out);
    ours.push((performance.now() - t) / frames.length);
    t = performance.now();
    for (const f of frames) {
      pos.array.set(f);
      g.computeVertexNormals();
    }
    theirs.push((performance.now() - t) / frames.length);
  }
  console.log(
    `${basename(path).padEnd(25)} ${String(info.vertexCount).padStart(8)} ${String(tri.length / 3).padStart(10)} ${String(frames.length).padStart(7)} ${median(ours).toFixed(3).padStart(23)} ${median(theirs).toFixed(3).padStart(36)}`,
  );
}
