// dynmesh streams for the main thread: `openDynmesh(source)` opens a .dmc stream from bytes,
// a URL, a fetch Response or a Blob and decodes it off the main thread, in a Web Worker
// (dynmesh-worker.mjs) by default. It resolves as soon as the header and faces have
// arrived; frames decode as their bytes arrive, and any frame once the whole stream is in.

import { DynmeshError } from './dynmesh-wasm.mjs';
import { createCore } from './worker-core.mjs';

export { DynmeshError };

const defaultWasm = () => new URL('./dynmesh_wasm.wasm', import.meta.url);

async function wasmBytes(wasm) {
  if (wasm instanceof WebAssembly.Module) return wasm;
  if (wasm instanceof ArrayBuffer) return wasm;
  if (ArrayBuffer.isView(wasm)) return wasm.buffer.slice(wasm.byteOffset, wasm.byteOffset + wasm.byteLength);
  const url = wasm instanceof URL ? wasm : new URL(String(wasm), globalThis.location?.href);
  if (url.protocol === 'file:' && typeof process !== 'undefined') {
    // (a name in a variable: bundlers for the browser leave the import alone)
    const fs = 'node:fs/promises';
    const { readFile } = await import(fs);
    const b = await readFile(url);
    return b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength);
  }
  const r = await fetch(url);
  if (!r.ok) throw new DynmeshError(`the WebAssembly decoder ${url} did not load: HTTP ${r.status}`);
  return r.arrayBuffer();
}

/**
 * Where streams are decoded: a worker (a Web Worker, a Node worker thread or anything with
 * postMessage and message events) or, with `createWorker: null`, the calling thread.
 */
export class DynmeshWorker {
  /**
   * @param {object} [o]
   * @param {*} [o.wasm] the decoder: bytes, a WebAssembly.Module or a URL (default: dynmesh_wasm.wasm beside this module)
   * @param {(() => object) | null} [o.createWorker] makes the worker (default: a module Web Worker of dynmesh-worker.mjs); null decodes in this thread
   */
  constructor({ wasm = defaultWasm(), createWorker } = {}) {
    this.pending = new Map();
    this.nextId = 1;
    this.nextStream = 1;
    this.dead = null;
    if (createWorker === undefined) {
      if (typeof Worker === 'undefined') throw new DynmeshError('no Web Worker here: pass createWorker, or worker: false');
      createWorker = () => new Worker(new URL('./dynmesh-worker.mjs', import.meta.url), { type: 'module' });
    }
    const onReply = (m) => {
      const p = this.pending.get(m.id);
      if (!p) return;
      this.pending.delete(m.id);
      if (m.ok) p.resolve(m);
      else p.reject(new DynmeshError(m.message));
    };
    if (createWorker === null) {
      // the same requests, answered in this thread
      const handle = createCore((m) => queueMicrotask(() => onReply(m)));
      let queue = Promise.resolve();
      this.port = { postMessage: (m) => (queue = queue.then(() => handle(m)).catch(() => {})) };
    } else {
      const w = createWorker();
      this.worker = w;
      const onError = (err) => {
        this.dead = new DynmeshError(`the decoding worker stopped: ${err && err.message ? err.message : err}`);
        for (const p of this.pending.values()) p.reject(this.dead);
        this.pending.clear();
      };
      if (typeof w.on === 'function') {
        w.on('message', onReply);
        w.on('error', onError);
      } else {
        w.addEventListener('message', (ev) => onReply(ev.data));
        w.addEventListener('error', (ev) => onError(ev.message || ev));
      }
      this.port = w;
    }
    this.ready = wasmBytes(wasm).then((b) => this.request({ op: 'init', wasm: b }));
    this.ready.catch(() => {});
  }
  post(m, transfer = []) {
    if (this.dead) throw this.dead;
    this.port.postMessage(m, transfer);
  }
  request(m, transfer = []) {
    return new Promise((resolve, reject) => {
      if (this.dead) return reject(this.dead);
      const id = this.nextId++;
      this.pending.set(id, { resolve, reject });
      this.port.postMessage({ ...m, id }, transfer);
    });
  }
  /** Ends the worker: its streams answer no more. */
  terminate() {
    this.dead = new DynmeshError('the decoding worker was terminated');
    for (const p of this.pending.values()) p.reject(this.dead);
    this.pending.clear();
    this.worker?.terminate();
  }
}

let shared = null;

/** Fan triangles of faces `{ sizes, corners }`: a Uint32Array of 3 indices a triangle. */
export function triangulate(faces) {
  let n = 0;
  for (const s of faces.sizes) n += Math.max(0, s - 2);
  const out = new Uint32Array(n * 3);
  let at = 0;
  let o = 0;
  for (const s of faces.sizes) {
    for (let k = 1; k + 1 < s; k++) {
      out[o++] = faces.corners[at];
      out[o++] = faces.corners[at + k];
      out[o++] = faces.corners[at + k + 1];
    }
    at += s;
  }
  return out;
}

/** An open stream. Frames are decoded by its worker, one request at a time in order. */
export class DynmeshStream {
  constructor(worker, id, head) {
    this.worker = worker;
    this.id = id;
    this.info = head.info;
    this.frameCount = head.info.frameCount;
    this.vertexCount = head.info.vertexCount;
    this.faceCount = head.info.faceCount;
    /** Frames per second, or null when the stream does not say. */
    this.frameRate = head.info.frameRate;
    /** The faces: each face's corner count, then every face's vertex indices. */
    this.faces = head.faces;
    /** Floats per frame: 3 × vertexCount. */
    this.frameLength = head.info.vertexCount * 3;
    this.position = 0;
    /** Milliseconds the worker took to decode the last frame (seeking included). */
    this.decodeTime = 0;
    this.spare = [];
    this.closed = false;
    /** The stream's bytes, once `loaded` resolves (null before). */
    this.byteLength = null;
  }
  /** The faces as triangles (fans of larger faces): 3 indices a triangle. */
  get triangles() {
    return (this._triangles ??= triangulate(this.faces));
  }
  /**
   * Decodes frame `i` into `target` (a Float32Array of 3 × vertexCount; a new one when
   * absent). Waits for the frame's bytes while the stream is still arriving.
   */
  async decodeFrame(i, target) {
    if (this.closed) throw new DynmeshError('the stream is closed');
    if (target && target.length !== this.frameLength) {
      throw new DynmeshError(`the target holds ${target.length} floats; a frame is ${this.frameLength} (3 × ${this.vertexCount} vertices)`);
    }
    const scratch = this.spare.pop() || new ArrayBuffer(this.frameLength * 4);
    const r = await this.worker.request({ op: 'frame', stream: this.id, index: i, buffer: scratch }, [scratch]);
    const frame = new Float32Array(r.buffer);
    this.decodeTime = r.ms;
    this.position = i + 1;
    if (!target) return frame;
    target.set(frame);
    this.spare.push(r.buffer);
    return target;
  }
  /** Sets the frame `next()` decodes. */
  seek(i) {
    if (!Number.isInteger(i) || i < 0 || i >= this.frameCount) {
      throw new DynmeshError(`frame ${i} does not exist: the stream has ${this.frameCount} frames`);
    }
    this.position = i;
  }
  /** Decodes the frame at the position (see seek) and moves past it. */
  next(target) {
    return this.decodeFrame(this.position, target);
  }
  /** Frees the stream's decoders in the worker. */
  close() {
    if (this.closed) return;
    this.closed = true;
    if (!this.worker.dead) this.worker.post({ op: 'close', stream: this.id });
  }
}

async function pushBody(worker, id, reader) {
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    const chunk = value.byteOffset === 0 && value.byteLength === value.buffer.byteLength ? value : new Uint8Array(value);
    worker.post({ op: 'push', stream: id, bytes: chunk.buffer }, [chunk.buffer]);
  }
}

/**
 * Opens a stream.
 * @param {ArrayBuffer | ArrayBufferView | string | URL | Response | Blob} source
 * @param {object} [options]
 * @param {boolean | DynmeshWorker} [options.worker] true (default): a shared Web Worker; false: this thread; or a DynmeshWorker
 * @param {*} [options.wasm] the decoder's WebAssembly (bytes, Module or URL) for a new worker
 * @param {(() => object) | null} [options.createWorker] how to make that worker (see DynmeshWorker)
 * @param {Uint32Array} [options.triangles] the faces of a stream that stores none (external connectivity)
 * @returns {Promise<DynmeshStream>} once the header and faces are in; `stream.loaded` resolves once every byte is
 */
export async function openDynmesh(source, options = {}) {
  let worker = options.worker ?? true;
  if (worker === true) {
    if (!shared || shared.dead) shared = new DynmeshWorker({ wasm: options.wasm, createWorker: options.createWorker });
    worker = shared;
  } else if (worker === false) {
    worker = new DynmeshWorker({ wasm: options.wasm, createWorker: null });
  }
  await worker.ready;
  if (typeof source === 'string' || source instanceof URL) {
    const url = source;
    source = await fetch(url);
    if (!source.ok) throw new DynmeshError(`${url}: HTTP ${source.status} ${source.statusText}`);
  }
  const id = worker.nextStream++;
  const opened = worker.request({ op: 'open', stream: id, triangles: options.triangles });
  let body;
  if (source instanceof ArrayBuffer || ArrayBuffer.isView(source)) {
    const b = source instanceof ArrayBuffer ? new Uint8Array(source) : new Uint8Array(source.buffer, source.byteOffset, source.byteLength);
    const copy = b.slice();
    body = Promise.resolve(worker.post({ op: 'push', stream: id, bytes: copy.buffer }, [copy.buffer]));
  } else if (source && source.body !== undefined) {
    if (!source.body) throw new DynmeshError('the response has no body');
    body = pushBody(worker, id, source.body.getReader());
  } else if (source && typeof source.stream === 'function') {
    body = pushBody(worker, id, source.stream().getReader());
  } else {
    throw new DynmeshError('openDynmesh takes an ArrayBuffer, a typed array, a URL, a Response or a Blob');
  }
  // a body that fails (a network error) still ends the stream, so that every request on it is answered
  let bodyError = null;
  const loaded = body
    .catch((err) => (bodyError = err))
    .then(() => worker.request({ op: 'end', stream: id }))
    .then(
      (r) => {
        if (bodyError) throw bodyError;
        return r;
      },
      (err) => {
        throw bodyError ? new DynmeshError(`reading the stream failed: ${bodyError.message}`) : err;
      },
    );
  loaded.catch(() => {});
  // the header may fail first (a bad stream) or the body (a network error)
  const head = await Promise.race([opened, loaded.then(() => opened)]);
  const s = new DynmeshStream(worker, id, head);
  /** Resolves to the stream's byte length once every byte is in and indexed; rejects on a bad stream. */
  s.loaded = loaded.then((r) => (s.byteLength = r.byteLength));
  s.loaded.catch(() => {});
  return s;
}
