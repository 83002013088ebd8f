// The WebAssembly decoder against the golden streams of format 1.0: every file decodes
// (pushed in pieces of 7 bytes) to the hash its manifest pins, which the native decoder
// also gives (crates/dynmesh/tests/golden.rs); seeking gives the same frames; bad
// streams are errors carrying the native decoder's message.
// Run: cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm, then
// node --test js/test/
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';
import { load, DynmeshError } from '../dynmesh-wasm.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const golden = join(root, 'testdata', 'golden', '1.0');
const wasm = readFileSync(join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm'));
const manifest = JSON.parse(readFileSync(join(golden, 'manifest.json'), 'utf8')).files;
const dm = await load(wasm);

// 64-bit FNV-1a over the bytes of little-endian u32s, as golden.rs defines it
function fnv(words) {
  let h = 0xcbf29ce484222325n;
  const prime = 0x100000001b3n;
  const mask = (1n << 64n) - 1n;
  for (const w of words) {
    for (let k = 0; k < 4; k++) {
      h ^= BigInt((w >>> (8 * k)) & 0xff);
      h = (h * prime) & mask;
    }
  }
  return h.toString(16).padStart(16, '0');
}

function hashOf(info, faces, frames) {
  const words = [info.vertexCount, frames.length, info.faceCount];
  let at = 0;
  for (const size of faces.sizes) {
    words.push(size);
    for (let i = 0; i < size; i++) words.push(faces.corners[at + i]);
    at += size;
  }
  for (const f of frames) for (const w of new Uint32Array(f.buffer, f.byteOffset, f.length)) words.push(w);
  return fnv(words);
}

test('every golden stream decodes to its pinned hash, pushed in pieces', () => {
  assert.ok(manifest.length >= 20);
  for (const entry of manifest) {
    const bytes = readFileSync(join(golden, entry.name));
    const d = new dm.StreamDecoder();
    const frames = [];
    for (let i = 0; i < bytes.length; i += 7) {
      d.push(bytes.subarray(i, i + 7));
      for (let f = d.poll(); f; f = d.poll()) frames.push(f);
    }
    d.finish();
    for (let f = d.poll(); f !== undefined; f = d.poll()) {
      assert.ok(f, `${entry.name}: the stream ended early`);
      frames.push(f);
    }
    assert.equal(hashOf(d.info(), d.faces(), frames), entry.hash, entry.name);
    d.free();
  }
});

test('seeking gives the frames of front-to-back decoding, in any order', () => {
  for (const entry of manifest) {
    const bytes = readFileSync(join(golden, entry.name));
    const whole = dm.decode(bytes);
    const s = new dm.SeekDecoder(bytes);
    const order = [...whole.frames.keys()].reverse();
    for (const i of [...order, 0, order.length - 1]) {
      const f = s.decodeFrame(i);
      assert.deepEqual(new Uint32Array(f.buffer), new Uint32Array(whole.frames[i].buffer), `${entry.name} frame ${i}`);
    }
    assert.throws(() => s.seek(whole.frames.length), DynmeshError);
    s.free();
  }
});

test('bad streams are errors with the native message', () => {
  const bytes = readFileSync(join(golden, manifest[0].name));
  // cut short
  assert.throws(() => dm.decode(bytes.subarray(0, bytes.length - 5)), (e) => e instanceof DynmeshError && /truncated/.test(e.message));
  // a flipped bit: a checksum error
  const bad = Uint8Array.from(bytes);
  bad[bad.length - 30] ^= 0x10;
  assert.throws(() => dm.decode(bad), DynmeshError);
  // a pre-1.0 stream
  const old = Uint8Array.from(bytes);
  old[8] = 11;
  old[9] = 0;
  assert.throws(() => dm.decode(old), (e) => /0\.11/.test(e.message) && /1\.0/.test(e.message));
  assert.throws(() => new dm.SeekDecoder(old), DynmeshError);
  // not a stream at all
  assert.throws(() => dm.decode(new Uint8Array([1, 2, 3])), DynmeshError);
});

test('a fetch Response decodes as its bytes arrive', async () => {
  for (const entry of manifest.slice(0, 6)) {
    const bytes = readFileSync(join(golden, entry.name));
    // a body that arrives in pieces of 5 bytes
    let at = 0;
    const body = new ReadableStream({
      pull(controller) {
        if (at >= bytes.length) return controller.close();
        controller.enqueue(bytes.subarray(at, at + 5));
        at += 5;
      },
    });
    const frames = [];
    const { info, faces, frameCount } = await dm.decodeResponse(new Response(body), (f, i) => {
      assert.equal(i, frames.length);
      frames.push(f);
    });
    assert.equal(frameCount, info.frameCount);
    assert.equal(hashOf(info, faces, frames), entry.hash, entry.name);
  }
  // a body cut short fails with the decoder's message
  const bytes = readFileSync(join(golden, manifest[0].name));
  await assert.rejects(
    dm.decodeResponse(new Response(bytes.subarray(0, bytes.length - 3)), () => {}),
    (e) => e instanceof DynmeshError && /truncated/.test(e.message),
  );
});
