// The peer coding of the browser bench (bench/web/shipgrade.mjs), in Node: encoded and decoded
// by meshoptimizer and zstd it gives the positions on its grid, in the fetch order its remap
// says, including vertices no triangle uses and frame deltas that wrap around 16 bits.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { MeshoptEncoder } from '../../bench/web/node_modules/meshoptimizer/meshopt_encoder.js';
import { MeshoptDecoder } from '../../bench/web/node_modules/meshoptimizer/meshopt_decoder.mjs';
import { decompress } from '../../bench/web/node_modules/fzstd/esm/index.mjs';
import { createRequire } from 'node:module';
import { encodeShipGrade, decodeShipGrade, onGrid, lowest } from '../../bench/web/shipgrade.mjs';

// the packages are installed in bench/web (scripts/setup-browser.sh)
const { init, compress } = createRequire(import.meta.url)('../../bench/web/node_modules/@bokuweb/zstd-wasm');

test('the ship-grade meshopt+zstd coding decodes to its grid, in fetch order', async () => {
  await Promise.all([init(), MeshoptEncoder.ready, MeshoptDecoder.ready]);
  // a 6 x 5 grid (30 vertices, 40 triangles) and one vertex no triangle uses, 4 frames
  const w = 6;
  const h = 5;
  const n = w * h + 1;
  const tris = [];
  for (let y = 0; y + 1 < h; y++) {
    for (let x = 0; x + 1 < w; x++) {
      const v = y * w + x;
      tris.push(v, v + 1, v + w, v + 1, v + w + 1, v + w);
    }
  }
  const step = 0.5;
  const frames = 4;
  const pos = new Float32Array(frames * n * 3);
  for (let f = 0; f < frames; f++) {
    for (let v = 0; v < n; v++) {
      const at = (f * n + v) * 3;
      pos[at] = (v % w) + 0.3 * Math.sin(f + v);
      pos[at + 1] = Math.floor(v / w) + 0.1 * f;
      pos[at + 2] = 0.05 * v * f;
    }
  }
  // vertex 0 jumps across almost the whole 16-bit range and back: deltas that wrap
  pos[0] = 32000;
  pos[n * 3] = -400;
  pos[2 * n * 3] = 32000;
  const { frames: coded, indices, remap, meta } = encodeShipGrade(pos, n, tris, step, { MeshoptEncoder, zstdCompress: compress });
  assert.ok(indices.length > 0);
  assert.deepEqual([...remap].sort((a, b) => a - b), [...Array(n).keys()], 'remap is a permutation');
  assert.equal(remap[n - 1], n - 1, 'the vertex no triangle uses goes last');
  assert.deepEqual(meta.origin, lowest(pos));
  const expected = onGrid(pos, meta.origin, step);
  let seen = 0;
  decodeShipGrade(coded, meta, { MeshoptDecoder, zstdDecompress: decompress }, new Float32Array(n * 3), (t, f) => {
    assert.equal(f, seen++);
    for (let v = 0; v < n; v++) {
      for (let k = 0; k < 3; k++) assert.equal(t[remap[v] * 3 + k], expected[(f * n + v) * 3 + k], `frame ${f} vertex ${v}`);
    }
  });
  assert.equal(seen, frames);
  // every coordinate within half a step of the input
  for (let i = 0; i < pos.length; i++) assert.ok(Math.abs(expected[i] - pos[i]) <= step / 2 + 1e-3);
  assert.throws(() => encodeShipGrade(pos, n, tris, 0.1, { MeshoptEncoder, zstdCompress: compress }), /more than 16 bits/);
});
