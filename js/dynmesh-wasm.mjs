// The dynmesh decoder in WebAssembly (crates/dynmesh-wasm), wrapped for JavaScript:
// `load(wasmBytes)` gives `{ StreamDecoder, SeekDecoder, decode, decodeResponse }`. Errors are thrown as
// `DynmeshError` carrying the native decoder's message.

export class DynmeshError extends Error {
  constructor(message) {
    super(message);
    this.name = 'DynmeshError';
  }
}

const FRAME = 1;
const NEED_DATA = 0;
const END = 2;

/** Instantiates the module from its bytes (a BufferSource) or a compiled WebAssembly.Module. */
export async function load(wasmBytes) {
  const made = await WebAssembly.instantiate(wasmBytes, {});
  const instance = made instanceof WebAssembly.Instance ? made : made.instance;
  const x = instance.exports;
  const mem = () => x.memory.buffer;
  const text = (ptr, len) => new TextDecoder().decode(new Uint8Array(mem(), ptr, len));
  const withBytes = (bytes, f) => {
    const n = bytes.length;
    const p = x.dm_alloc(n);
    new Uint8Array(mem(), p, n).set(bytes);
    try {
      return f(p, n);
    } finally {
      x.dm_free(p, n);
    }
  };
  // the container's triangles of a stream of external connectivity (format 1.1)
  const withTriangles = (triangles, f) => {
    const t = triangles instanceof Uint32Array ? triangles : Uint32Array.from(triangles);
    if (t.length % 3 !== 0) {
      throw new DynmeshError(`triangles: ${t.length} indices is not a multiple of 3`);
    }
    const p = x.dm_alloc(Math.max(4, t.length * 4));
    new Uint32Array(mem(), p, t.length).set(t);
    try {
      return f(p, t.length);
    } finally {
      x.dm_free(p, Math.max(4, t.length * 4));
    }
  };
  const scratch = (n, f) => {
    const p = x.dm_alloc(Math.max(4, n * 4));
    try {
      return f(p);
    } finally {
      x.dm_free(p, Math.max(4, n * 4));
    }
  };
  const errorOf = (fn, handle) =>
    scratch(1, (lenPtr) => {
      const p = fn(handle, lenPtr);
      const len = new Uint32Array(mem(), lenPtr, 1)[0];
      return new DynmeshError(text(p, len));
    });
  const infoOf = (fn, handle) =>
    scratch(7, (p) => {
      if (!fn(handle, p)) return null;
      const [vertexCount, frameCount, faceCount, cornerCount, keyframeInterval, fpsBits, coding] =
        new Uint32Array(mem(), p, 7);
      const fps = new Float32Array(new Uint32Array([fpsBits]).buffer)[0];
      return { vertexCount, frameCount, faceCount, cornerCount, keyframeInterval, frameRate: fps || null, lossless: coding === 0 };
    });
  const facesOf = (fn, handle, info) => {
    const ps = x.dm_alloc(Math.max(4, info.faceCount * 4));
    const pc = x.dm_alloc(Math.max(4, info.cornerCount * 4));
    try {
      fn(handle, ps, pc);
      return {
        sizes: new Uint32Array(mem(), ps, info.faceCount).slice(),
        corners: new Uint32Array(mem(), pc, info.cornerCount).slice(),
      };
    } finally {
      x.dm_free(ps, Math.max(4, info.faceCount * 4));
      x.dm_free(pc, Math.max(4, info.cornerCount * 4));
    }
  };

  /** Bytes pushed as they arrive, frames out as soon as they are complete.
   * `options.triangles`: the container's faces of a stream of external connectivity. */
  class StreamDecoder {
    constructor(options = {}) {
      this.h = options.triangles
        ? withTriangles(options.triangles, (p, n) => x.dm_stream_new_external(p, n))
        : x.dm_stream_new();
    }
    push(bytes) {
      withBytes(bytes, (p, n) => x.dm_stream_push(this.h, p, n));
    }
    finish() {
      x.dm_stream_finish(this.h);
    }
    /** The header's counts once the header and faces have arrived, else null. */
    info() {
      return infoOf(x.dm_stream_info, this.h);
    }
    faces() {
      const info = this.info();
      return info && facesOf(x.dm_stream_faces, this.h, info);
    }
    /** The next frame (a new Float32Array), null when more bytes are needed, or
     * undefined at the end of the stream; throws DynmeshError on a bad stream. */
    poll() {
      const r = x.dm_stream_poll(this.h);
      if (r === FRAME) {
        const n = this.info().vertexCount * 3;
        return new Float32Array(mem(), x.dm_stream_frame(this.h), n).slice();
      }
      if (r === NEED_DATA) return null;
      if (r === END) return undefined;
      throw errorOf(x.dm_stream_error, this.h);
    }
    free() {
      x.dm_stream_drop(this.h);
      this.h = 0;
    }
  }

  /** A whole stream, any frame in any order. */
  class SeekDecoder {
    constructor(bytes, options = {}) {
      this.h = options.triangles
        ? withTriangles(options.triangles, (t, m) =>
            withBytes(bytes, (p, n) => x.dm_decoder_new_external(p, n, t, m)))
        : withBytes(bytes, (p, n) => x.dm_decoder_new(p, n));
      if (!x.dm_decoder_ok(this.h)) {
        const e = errorOf(x.dm_decoder_error, this.h);
        x.dm_decoder_drop(this.h);
        throw e;
      }
      this.info = infoOf(x.dm_decoder_info, this.h);
      this.frameLength = this.info.vertexCount * 3;
      this.out = x.dm_alloc(this.frameLength * 4);
    }
    faces() {
      return facesOf(x.dm_decoder_faces, this.h, this.info);
    }
    seek(frame) {
      if (x.dm_decoder_seek(this.h, frame) !== FRAME) throw errorOf(x.dm_decoder_error, this.h);
    }
    /** Decodes frame `i` into `target` (a Float32Array of 3 × vertexCount). */
    decodeFrame(i, target = new Float32Array(this.frameLength)) {
      this.seek(i);
      if (x.dm_decoder_next(this.h, this.out) !== FRAME) throw errorOf(x.dm_decoder_error, this.h);
      target.set(new Float32Array(mem(), this.out, this.frameLength));
      return target;
    }
    /** Decodes the frame after the last one decoded (or sought) into `target`; undefined at
     * the end of the stream, which it checks is complete. */
    next(target = new Float32Array(this.frameLength)) {
      const r = x.dm_decoder_next(this.h, this.out);
      if (r === END) return undefined;
      if (r !== FRAME) throw errorOf(x.dm_decoder_error, this.h);
      target.set(new Float32Array(mem(), this.out, this.frameLength));
      return target;
    }
    free() {
      x.dm_free(this.out, this.frameLength * 4);
      x.dm_decoder_drop(this.h);
      this.h = 0;
    }
  }

  /** Decodes a whole stream: `{ info, faces, frames }` (frames: Float32Array each). */
  function decode(bytes, options = {}) {
    const d = new StreamDecoder(options);
    try {
      d.push(bytes);
      d.finish();
      const frames = [];
      for (;;) {
        const f = d.poll();
        if (f === undefined) break;
        if (f === null) throw new DynmeshError('the stream ended early');
        frames.push(f);
      }
      return { info: d.info(), faces: d.faces(), frames };
    } finally {
      d.free();
    }
  }

  /**
   * Decodes a fetch `Response` (or any object with a readable `body`) as it arrives:
   * calls `onFrame(frame, index)` for every frame as soon as it is complete and resolves
   * to `{ info, faces, frameCount }` at the end of the stream.
   */
  async function decodeResponse(response, onFrame, options = {}) {
    if (!response.body) throw new DynmeshError('the response has no body');
    const d = new StreamDecoder(options);
    let n = 0;
    const drain = () => {
      for (let f = d.poll(); f; f = d.poll()) onFrame(f, n++);
    };
    try {
      const reader = response.body.getReader();
      for (;;) {
        const { done, value } = await reader.read();
        if (done) break;
        d.push(value);
        drain();
      }
      d.finish();
      for (let f = d.poll(); f !== undefined; f = d.poll()) {
        if (f === null) throw new DynmeshError('the stream ended early');
        onFrame(f, n++);
      }
      return { info: d.info(), faces: d.faces(), frameCount: n };
    } finally {
      d.free();
    }
  }

  return { StreamDecoder, SeekDecoder, decode, decodeResponse, exports: x };
}
