// The WebAssembly decoder against the golden streams of every format version
// (testdata/golden/<version>/): every file decodes (pushed in pieces of 7 bytes) to the
// hash its manifest pins, which the native decoder also gives (crates/dynmesh/tests/golden.rs);
// seeking gives the same frames; bad streams are errors carrying the native decoder's
// message. A file of external connectivity (format 1.1) is decoded with the faces of its
// sidecar <name>.faces (for every face its size, then its indices, u32 little-endian),
// passed as `{ triangles }`; the JS API takes triangles only, so a sidecar with other
// faces is checked to be refused without them and otherwise skipped.
// Run: cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm, then
// node --test js/test/
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readFileSync, readdirSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';
import { load, DynmeshError } from '../dynmesh-wasm.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const goldenRoot = join(root, 'testdata', 'golden');
const wasm = readFileSync(join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm'));
const dm = await load(wasm);

// the sidecar's faces: { sizes, corners }, and the triangles when every face is one
function readFaces(path) {
  const b = readFileSync(path);
  const words = new Uint32Array(b.buffer.slice(b.byteOffset, b.byteOffset + b.length));
  const sizes = [];
  const corners = [];
  for (let at = 0; at < words.length; at += 1 + words[at]) {
    sizes.push(words[at]);
    corners.push(...words.subarray(at + 1, at + 1 + words[at]));
  }
  const triangles = sizes.every((s) => s === 3) ? Uint32Array.from(corners) : null;
  return { sizes, corners, triangles };
}

// every listed file of every version folder: { path, version, name, hash, bytes, faces, options }
const versions = readdirSync(goldenRoot).filter((v) => existsSync(join(goldenRoot, v, 'manifest.json'))).sort();
const files = versions.flatMap((version) => {
  const dir = join(goldenRoot, version);
  return JSON.parse(readFileSync(join(dir, 'manifest.json'), 'utf8')).files.map((e) => {
    const sidecar = join(dir, e.name.replace(/\.dmc$/, '.faces'));
    const faces = existsSync(sidecar) ? readFaces(sidecar) : null;
    return {
      ...e,
      version,
      path: `${version}/${e.name}`,
      bytes: readFileSync(join(dir, e.name)),
      faces,
      options: faces ? { triangles: faces.triangles } : {},
    };
  });
});
// the files the JS API can decode: all but those whose container faces are not triangles
const decodable = files.filter((f) => !f.faces || f.faces.triangles);
const manifest = files.filter((f) => f.version === '1.0');

test('the golden folders are all read', () => {
  assert.deepEqual(versions.slice(0, 2), ['1.0', '1.1']);
  assert.ok(manifest.length >= 20);
  assert.ok(files.filter((f) => f.version === '1.1').length >= 16);
  // external connectivity through { triangles }, and the grid coding, are both decoded
  assert.ok(decodable.filter((f) => f.faces).length >= 3);
  assert.ok(decodable.filter((f) => f.name.startsWith('fast_')).length >= 12);
});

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
  for (const entry of decodable) {
    const { bytes } = entry;
    const d = new dm.StreamDecoder(entry.options);
    const frames = [];
    for (let i = 0; i < bytes.length; i += 7) {
      d.push(bytes.subarray(i, i + 7));
      for (let f = d.poll(); f; f = d.poll()) frames.push(f);
    }
    d.finish();
    for (let f = d.poll(); f !== undefined; f = d.poll()) {
      assert.ok(f, `${entry.path}: the stream ended early`);
      frames.push(f);
    }
    const faces = d.faces();
    if (entry.faces) {
      // the decoder's faces are the container's
      assert.deepEqual([...faces.sizes], entry.faces.sizes, entry.path);
      assert.deepEqual([...faces.corners], entry.faces.corners, entry.path);
    }
    assert.equal(hashOf(d.info(), faces, frames), entry.hash, entry.path);
    d.free();
    // and so does the one-shot decoder
    const whole = dm.decode(bytes, entry.options);
    assert.equal(hashOf(whole.info, whole.faces, whole.frames), entry.hash, `${entry.path}: decode()`);
  }
});

test('a stream of external connectivity needs its faces', () => {
  const external = files.filter((f) => f.faces);
  assert.ok(external.length >= 4);
  for (const entry of external) {
    // without them, an error with the native message
    assert.throws(() => dm.decode(entry.bytes), (e) => e instanceof DynmeshError && /with_connectivity/.test(e.message), entry.path);
    assert.throws(() => new dm.SeekDecoder(entry.bytes), DynmeshError, entry.path);
    // other triangles: refused by the stream's checksum; polygons cut into triangles (fans):
    // refused for their counts
    let other;
    let refused;
    if (entry.faces.triangles) {
      other = Uint32Array.from(entry.faces.triangles).reverse();
      refused = /checksum/;
    } else {
      const fans = [];
      let at = 0;
      for (const size of entry.faces.sizes) {
        const c = entry.faces.corners.slice(at, at + size);
        for (let k = 1; k + 1 < size; k++) fans.push(c[0], c[k], c[k + 1]);
        at += size;
      }
      other = Uint32Array.from(fans);
      refused = /the faces given are .* the stream's are/;
    }
    assert.throws(() => dm.decode(entry.bytes, { triangles: other }), (e) => e instanceof DynmeshError && refused.test(e.message), entry.path);
    assert.throws(() => new dm.SeekDecoder(entry.bytes, { triangles: other }), DynmeshError, entry.path);
  }
});

test('seeking gives the frames of front-to-back decoding, in any order', () => {
  for (const entry of decodable) {
    const { bytes } = entry;
    const whole = dm.decode(bytes, entry.options);
    const s = new dm.SeekDecoder(bytes, entry.options);
    const order = [...whole.frames.keys()].reverse();
    for (const i of [...order, 0, order.length - 1]) {
      const f = s.decodeFrame(i);
      assert.deepEqual(new Uint32Array(f.buffer), new Uint32Array(whole.frames[i].buffer), `${entry.path} frame ${i}`);
    }
    assert.throws(() => s.seek(whole.frames.length), DynmeshError);
    s.free();
  }
});

test('bad streams are errors with the native message', () => {
  const { bytes } = manifest[0];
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
  // six files of 1.0, and 1.1's of external connectivity and the fast profile
  const some = [...manifest.slice(0, 6), ...decodable.filter((f) => f.version === '1.1' && (f.faces || f.name === 'fast_timing_24fps_wave.dmc'))];
  for (const entry of some) {
    const { bytes } = entry;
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
    }, entry.options);
    assert.equal(frameCount, info.frameCount);
    assert.equal(hashOf(info, faces, frames), entry.hash, entry.path);
  }
  // a body cut short fails with the decoder's message
  const { bytes } = manifest[0];
  await assert.rejects(
    dm.decodeResponse(new Response(bytes.subarray(0, bytes.length - 3)), () => {}),
    (e) => e instanceof DynmeshError && /truncated/.test(e.message),
  );
});
