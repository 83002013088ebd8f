// openDynmesh (dynmesh.mjs) in a Node worker thread and in this thread: the frames of the
// golden streams bit for bit as the synchronous decoder gives them, from bytes and from a
// Response that arrives in pieces (frames served before its end); bad streams reject with
// the native message and leave the worker answering.
// Run: cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm, then
// node --test js/test/
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';
import { Worker } from 'node:worker_threads';
import { load, DynmeshError } from '../dynmesh-wasm.mjs';
import { openDynmesh, DynmeshWorker } from '../dynmesh.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const golden = join(root, 'testdata', 'golden', '1.0');
const wasm = readFileSync(join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm'));
const manifest = JSON.parse(readFileSync(join(golden, 'manifest.json'), 'utf8')).files;
const dm = await load(wasm);
const bytesOf = (entry) => readFileSync(join(golden, entry.name));
const bits = (f) => new Uint32Array(f.buffer, f.byteOffset, f.length);

const thread = new DynmeshWorker({
  wasm,
  createWorker: () => new Worker(new URL('../dynmesh-node-worker.mjs', import.meta.url)),
});
after(() => thread.terminate());
const ways = [
  ['a worker thread', () => ({ worker: thread })],
  ['this thread', () => ({ worker: false, wasm })],
];

// a Response whose body arrives `size` bytes at a time, each piece after a macrotask
function slowResponse(bytes, size, state = {}) {
  state.at = 0;
  const body = new ReadableStream({
    async pull(controller) {
      await new Promise((r) => setTimeout(r, 0));
      if (state.at >= bytes.length) return controller.close();
      controller.enqueue(bytes.slice(state.at, state.at + size));
      state.at += size;
    },
  });
  return new Response(body);
}

for (const [way, opts] of ways) {
  test(`${way}: every golden stream's frames, in any order, as the synchronous decoder gives them`, async () => {
    for (const entry of manifest) {
      const bytes = bytesOf(entry);
      const whole = dm.decode(bytes);
      const s = await openDynmesh(bytes, opts());
      assert.equal(s.frameCount, whole.frames.length, entry.name);
      assert.equal(s.vertexCount, whole.info.vertexCount);
      assert.equal(s.frameRate, whole.info.frameRate);
      assert.deepEqual(s.faces.corners, whole.faces.corners);
      assert.equal(await s.loaded, bytes.length);
      const order = [...whole.frames.keys()].reverse();
      const target = new Float32Array(s.frameLength);
      for (const i of [...order, 0]) {
        assert.equal(await s.decodeFrame(i, target), target);
        assert.deepEqual(bits(target), bits(whole.frames[i]), `${entry.name} frame ${i}`);
      }
      s.seek(1 % s.frameCount);
      assert.deepEqual(bits(await s.next()), bits(whole.frames[1 % s.frameCount]));
      s.close();
    }
  });

  test(`${way}: a Response is open before its end and frames come as they arrive`, async () => {
    // the longest golden stream, in pieces of 64 bytes
    const entry = manifest.map((e) => [bytesOf(e).length, e]).sort((a, b) => b[0] - a[0])[0][1];
    const bytes = bytesOf(entry);
    const whole = dm.decode(bytes);
    const state = {};
    const s = await openDynmesh(slowResponse(bytes, 64, state), opts());
    assert.ok(state.at < bytes.length, `open waited for the whole stream (${state.at} of ${bytes.length} bytes)`);
    const f0 = await s.decodeFrame(0);
    assert.ok(state.at < bytes.length, 'frame 0 waited for the whole stream');
    assert.deepEqual(bits(f0), bits(whole.frames[0]));
    // forward, then back while bytes still arrive, then everything once in
    const last = whole.frames.length - 1;
    const asked = [1, 2, last, 0, 1].filter((i) => i <= last);
    const got = await Promise.all(asked.map((i) => s.decodeFrame(i)));
    asked.forEach((i, k) => assert.deepEqual(bits(got[k]), bits(whole.frames[i]), `frame ${i}`));
    assert.equal(await s.loaded, bytes.length);
    s.close();
  });

  test(`${way}: bad streams reject with the native message and the worker still answers`, async () => {
    const entry = manifest[0];
    const bytes = bytesOf(entry);
    const whole = dm.decode(bytes);
    // not a stream
    await assert.rejects(openDynmesh(new Uint8Array([1, 2, 3]), opts()), DynmeshError);
    // a pre-1.0 version
    const old = Uint8Array.from(bytes);
    old[8] = 11;
    old[9] = 0;
    await assert.rejects(openDynmesh(old, opts()), (e) => e instanceof DynmeshError && /0\.11/.test(e.message));
    // cut short by 5 bytes (the frames are in, the end is not), then at half
    const cut = await openDynmesh(slowResponse(bytes.subarray(0, bytes.length - 5), 16), opts());
    await assert.rejects(cut.loaded, (e) => e instanceof DynmeshError && /truncated/.test(e.message), 'cut short');
    await assert.rejects(cut.decodeFrame(0), (e) => /truncated/.test(e.message), 'a failed stream fails later requests');
    const long = manifest.map((e) => bytesOf(e)).sort((a, b) => b.length - a.length)[0];
    const half = await openDynmesh(slowResponse(long.subarray(0, long.length >> 1), 16), opts());
    await assert.rejects(half.decodeFrame(half.frameCount - 1), (e) => e instanceof DynmeshError && /truncated/.test(e.message));
    // a flipped bit in the frames: a checksum error, then the same error again
    const bad = Uint8Array.from(bytes);
    bad[bad.length - 30] ^= 0x10;
    const b = await openDynmesh(bad, opts()).catch((e) => e);
    if (!(b instanceof Error)) {
      const frames = Array.from({ length: b.frameCount }, (_, i) => b.decodeFrame(i).then(() => null, (e) => e));
      const errors = (await Promise.all(frames)).filter(Boolean);
      assert.ok(errors.length > 0 && errors.every((e) => e instanceof DynmeshError), 'a corrupt frame rejects');
      await assert.rejects(b.decodeFrame(0), DynmeshError);
    } else {
      assert.ok(b instanceof DynmeshError, String(b));
    }
    // a frame that does not exist fails that request only
    const good = await openDynmesh(bytes, opts());
    await assert.rejects(good.decodeFrame(good.frameCount), (e) => /does not exist/.test(e.message));
    await assert.rejects(good.decodeFrame(0, new Float32Array(1)), DynmeshError);
    assert.deepEqual(bits(await good.decodeFrame(0)), bits(whole.frames[0]));
    good.close();
  });
}

// a module whose dm_stream_new traps (`unreachable`), as a bug or running out of memory would
const trapping = Uint8Array.from([
  0x00, 0x61, 0x73, 0x6d, 0x01, 0x00, 0x00, 0x00,
  0x01, 0x05, 0x01, 0x60, 0x00, 0x01, 0x7f, // type: () -> i32
  0x03, 0x02, 0x01, 0x00, // one function of that type
  0x05, 0x03, 0x01, 0x00, 0x01, // one page of memory
  0x07, 0x1a, 0x02, 0x06, ...new TextEncoder().encode('memory'), 0x02, 0x00,
  0x0d, ...new TextEncoder().encode('dm_stream_new'), 0x00, 0x00,
  0x0a, 0x05, 0x01, 0x03, 0x00, 0x00, 0x0b, // body: unreachable
]);

for (const [way, make] of [
  ['a worker thread', () => new DynmeshWorker({ wasm: trapping, createWorker: () => new Worker(new URL('../dynmesh-node-worker.mjs', import.meta.url)) })],
  ['this thread', () => new DynmeshWorker({ wasm: trapping, createWorker: null })],
]) {
  test(`${way}: a trap in the decoder rejects the request and the worker still answers`, async () => {
    const w = make();
    try {
      const bytes = bytesOf(manifest[0]);
      for (let k = 0; k < 3; k++) {
        await assert.rejects(openDynmesh(bytes, { worker: w }), (e) => e instanceof DynmeshError && /the decoder failed/.test(e.message) && /unreachable/.test(e.message));
      }
    } finally {
      w.terminate();
    }
  });
}
