// The ship-grade meshopt+zstd peer of issue 29, as gltfpack ships vertex animation:
// triangles in vertex-cache order and vertices in fetch order (meshopt's optimizeVertexCache
// then optimizeVertexFetchRemap: MeshoptEncoder.reorderMesh(indices, true, false)), positions
// quantised to 16-bit integers at a stride of 8 bytes (x, y, z, 0, as KHR_mesh_quantization
// stores them), each frame the 16-bit wrapped difference from the previous one (frame 0 from
// zero), coded by meshopt's vertex codec version 1 (level 2, its default), the frames
// concatenated (u32 length, then the bytes) and put through zstd level 19 as one buffer.
// Decoding: zstd, meshopt per frame, the 16-bit running sum and the conversion to float32
// (origin + q * step), in the vertex fetch order. No imports: the codecs are passed in, so the
// same code runs in Node (run.mjs) and in the page (bench.mjs).

export const ZSTD_LEVEL = 19;
const MESHOPT_LEVEL = 2;
const MESHOPT_VERSION = 1;

/** The lowest corner of every frame's bounding box, per axis. */
export function lowest(positions) {
  const lo = [Infinity, Infinity, Infinity];
  for (let i = 0; i < positions.length; i += 3) {
    for (let k = 0; k < 3; k++) if (positions[i + k] < lo[k]) lo[k] = positions[i + k];
  }
  return lo;
}

/** Positions on the grid `origin + q * step`, as float32: what the decoder gives. */
export function onGrid(positions, origin, step) {
  const out = new Float32Array(positions.length);
  for (let i = 0; i < positions.length; i += 3) {
    for (let k = 0; k < 3; k++) out[i + k] = origin[k] + Math.round((positions[i + k] - origin[k]) / step) * step;
  }
  return out;
}

/**
 * Codes `positions` (frameCount × vertexCount × 3 floats) of a mesh with `triangles` at `step`.
 * Returns { frames, indices, meta, remap }: `frames` the zstd buffer of the coded frames,
 * `indices` the reordered triangles through meshopt's index codec and zstd, `remap[v]` the
 * fetch-order position of input vertex v, `meta` what the decoder needs.
 */
export function encodeShipGrade(positions, vertexCount, triangles, step, { MeshoptEncoder, zstdCompress }) {
  const frameCount = positions.length / (3 * vertexCount);
  const origin = lowest(positions);
  const tris = Uint32Array.from(triangles);
  // reorderMesh counts max(index) + 1 vertices; vertices no triangle uses go last
  let [remap, unique] = MeshoptEncoder.reorderMesh(tris, true, false);
  const full = new Uint32Array(vertexCount).fill(0xffffffff);
  full.set(remap.subarray(0, Math.min(remap.length, vertexCount)));
  for (let v = 0; v < vertexCount; v++) if (full[v] === 0xffffffff) full[v] = unique++;
  remap = full;
  const prev = new Uint16Array(vertexCount * 4);
  const delta = new Uint16Array(vertexCount * 4);
  const pieces = [];
  let rawLength = 0;
  for (let f = 0; f < frameCount; f++) {
    for (let v = 0; v < vertexCount; v++) {
      const at = (f * vertexCount + v) * 3;
      const o = remap[v] * 4;
      for (let k = 0; k < 3; k++) {
        const q = Math.round((positions[at + k] - origin[k]) / step);
        if (q < 0 || q > 0xffff) throw new Error(`step ${step} needs more than 16 bits (index ${q})`);
        delta[o + k] = q - prev[o + k];
        prev[o + k] = q;
      }
    }
    const coded = MeshoptEncoder.encodeVertexBufferLevel(new Uint8Array(delta.buffer), vertexCount, 8, MESHOPT_LEVEL, MESHOPT_VERSION);
    const len = new Uint8Array(new Uint32Array([coded.length]).buffer);
    pieces.push(len, coded);
    rawLength += 4 + coded.length;
  }
  const raw = new Uint8Array(rawLength);
  let off = 0;
  for (const p of pieces) {
    raw.set(p, off);
    off += p.length;
  }
  const indexBytes = MeshoptEncoder.encodeIndexBuffer(new Uint8Array(tris.buffer), tris.length, 4);
  return {
    frames: zstdCompress(raw, ZSTD_LEVEL),
    indices: zstdCompress(indexBytes, ZSTD_LEVEL),
    remap,
    meta: { vertexCount, frameCount, origin, step, rawLength },
  };
}

/**
 * Decodes every frame of `frames` (from encodeShipGrade) into `target` (3 × vertexCount
 * float32, fetch order), calling `onFrame(target, index)` after each.
 */
export function decodeShipGrade(frames, meta, { MeshoptDecoder, zstdDecompress }, target, onFrame) {
  const { vertexCount: n, frameCount, origin, step, rawLength } = meta;
  const raw = zstdDecompress(frames, new Uint8Array(rawLength));
  const words = new DataView(raw.buffer, raw.byteOffset, raw.byteLength);
  const bytes = new Uint8Array(n * 8);
  const delta = new Uint16Array(bytes.buffer);
  const sum = new Uint16Array(n * 4);
  const [ox, oy, oz] = origin;
  let off = 0;
  for (let f = 0; f < frameCount; f++) {
    const len = words.getUint32(off, true);
    off += 4;
    MeshoptDecoder.decodeVertexBuffer(bytes, n, 8, raw.subarray(off, off + len));
    off += len;
    for (let v = 0, i = 0, o = 0; v < n; v++, i += 4, o += 3) {
      const x = (sum[i] + delta[i]) & 0xffff;
      const y = (sum[i + 1] + delta[i + 1]) & 0xffff;
      const z = (sum[i + 2] + delta[i + 2]) & 0xffff;
      sum[i] = x;
      sum[i + 1] = y;
      sum[i + 2] = z;
      target[o] = ox + x * step;
      target[o + 1] = oy + y * step;
      target[o + 2] = oz + z * step;
    }
    onFrame(target, f);
  }
}

/** A 32-bit FNV-1a of a float32 array's bytes: the same frames give the same value. */
export function checksum(floats) {
  const b = new Uint8Array(floats.buffer, floats.byteOffset, floats.byteLength);
  let h = 0x811c9dc5;
  for (let i = 0; i < b.length; i++) h = Math.imul(h ^ b[i], 0x01000193) >>> 0;
  return h.toString(16).padStart(8, '0');
}
