// The golden streams decoded by the wasm module in the page, as a user's page would: fetched,
// decoded as the body arrives (decodeResponse), and by seeking backwards. Each stream's result
// is the 64-bit FNV-1a hash that testdata/golden/<version>/manifest.json pins (over
// little-endian u32s: vertex count, frame count, face count, each face's size and corners,
// then every coordinate's float bits, as crates/dynmesh/tests/golden.rs defines it). A stream
// of external connectivity (1.1) is decoded with the triangles of its sidecar <name>.faces
// (for every face its size, then its indices, u32 little-endian).
import { load, DynmeshError } from '../../../js/dynmesh-wasm.mjs';

const root = new URL('../../../', import.meta.url);
const golden = new URL('testdata/golden/', root);
const log = document.getElementById('log');

function fnv64(bytes) {
  let h = 0xcbf29ce484222325n;
  for (let i = 0; i < bytes.length; i++) h = ((h ^ BigInt(bytes[i])) * 0x100000001b3n) & 0xffffffffffffffffn;
  return h.toString(16).padStart(16, '0');
}

function hash(info, faces, frames) {
  const n = 3 + faces.sizes.length + faces.corners.length + frames.length * info.vertexCount * 3;
  const words = new Uint32Array(n);
  words.set([info.vertexCount, frames.length, info.faceCount]);
  let w = 3;
  let c = 0;
  for (const size of faces.sizes) {
    words[w++] = size;
    words.set(faces.corners.subarray(c, c + size), w);
    w += size;
    c += size;
  }
  for (const f of frames) {
    words.set(new Uint32Array(f.buffer, f.byteOffset, f.length), w);
    w += f.length;
  }
  return fnv64(new Uint8Array(words.buffer));
}

const fetched = async (url) => {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r;
};
const dm = await load(await (await fetched(new URL('target/wasm32-unknown-unknown/wasm/dynmesh_wasm.wasm', root))).arrayBuffer());
const bytesOf = async (path) => new Uint8Array(await (await fetched(new URL(path, golden))).arrayBuffer());

// the sidecar's triangles, or null when a face is not one (the JS API takes triangles only)
function triangles(bytes) {
  const words = new Uint32Array(bytes.buffer, bytes.byteOffset, bytes.length / 4);
  const out = [];
  for (let at = 0; at < words.length; at += 1 + words[at]) {
    if (words[at] !== 3) return null;
    out.push(words[at + 1], words[at + 2], words[at + 3]);
  }
  return Uint32Array.from(out);
}

window.golden = {
  /** { path: { streamed, sought } } for `paths` (VERSION/NAME.dmc; `sidecars`, those with
   * one): the hash of the frames decoded as the body arrives and of the frames decoded by
   * seeking from the last to the first; null for a sidecar of other faces than triangles. */
  async hashes(paths, sidecars) {
    const out = {};
    for (const name of paths) {
      let options = {};
      if (sidecars.includes(name)) {
        const t = triangles(await bytesOf(name.replace(/\.dmc$/, '.faces')));
        if (!t) {
          out[name] = null;
          continue;
        }
        options = { triangles: t };
      }
      const frames = [];
      const { info, faces } = await dm.decodeResponse(await fetched(new URL(name, golden)), (f) => frames.push(f), options);
      const s = new dm.SeekDecoder(await bytesOf(name), options);
      const sought = [];
      for (let i = info.frameCount - 1; i >= 0; i--) sought[i] = s.decodeFrame(i);
      s.free();
      out[name] = { streamed: hash(info, faces, frames), sought: hash(info, faces, sought) };
      log.textContent = `${name} ${out[name].streamed}`;
    }
    return out;
  },
  /** Decodes `name` changed by `edit` (cut to `cut` bytes, or bit `flip` of byte `at`
   * flipped): the error thrown, as { isDynmeshError, name, message }, or null. */
  async error(name, edit) {
    let bytes = await bytesOf(name);
    if (edit.cut !== undefined) bytes = bytes.subarray(0, edit.cut);
    if (edit.at !== undefined) bytes[edit.at] ^= 1 << edit.flip;
    try {
      dm.decode(bytes);
      return null;
    } catch (e) {
      return { isDynmeshError: e instanceof DynmeshError, name: e.name, message: e.message };
    }
  },
};
log.textContent = 'ready';
