// The decoding side of dynmesh.mjs: streams opened by id, bytes pushed as they arrive,
// frames decoded on request. It runs in a Web Worker (dynmesh-worker.mjs), in a Node
// worker thread, or in the calling thread (`worker: false`); the messages are the same.
//
// Requests (`id` when a reply is wanted):
//   { op: 'init', id, wasm }                         wasm: bytes or a WebAssembly.Module
//   { op: 'open', id, stream, triangles? }           replies { info, faces } once the header and faces are in
//   { op: 'push', stream, bytes }                    no reply; errors reach the stream's requests
//   { op: 'end', id, stream }                        replies once the whole stream is in and indexed
//   { op: 'frame', id, stream, index, buffer? }      replies { buffer, ms } (a Float32Array's buffer, transferred; ms decoding)
//   { op: 'close', stream }
// Replies: { id, ok: true, ... } or { id, ok: false, message }. A stream that fails (corrupt,
// truncated, out of memory) answers every later request with its error; other streams and
// later opens are not affected. A trap of the WebAssembly module (a bug, not a bad stream)
// fails every open stream with its message and the module is instantiated afresh.

import { load, DynmeshError } from './dynmesh-wasm.mjs';

// a request for a frame the stream does not have: fails that request, not the stream
class NoSuchFrame extends Error {}

const clock = () => (globalThis.performance ? performance.now() : Date.now());

/** Serves requests arriving through `handle(message)`, replying with `reply(message, transfer)`. */
export function createCore(reply) {
  let module = null; // the compiled WebAssembly module
  let dm = null; // its instance, wrapped
  const streams = new Map();

  const fail = (id, e) => {
    if (id !== undefined) reply({ id, ok: false, message: e.message, name: e.name });
  };

  // the whole bytes so far of a stream, in a buffer that doubles
  class Entry {
    constructor(triangles) {
      this.options = triangles ? { triangles } : undefined;
      this.bytes = new Uint8Array(1 << 16);
      this.length = 0;
      this.complete = false;
      this.error = null;
      this.head = null; // { info, faces }
      this.seekable = null; // a SeekDecoder once complete
      this.stream = new dm.StreamDecoder(this.options); // while bytes arrive
      this.next = 0; // the index of the stream decoder's next frame
      this.last = null; // { index, frame } the stream decoder's last frame
      this.waiting = []; // requests that need more bytes
      this.ended = [];
    }
    append(chunk) {
      if (this.length + chunk.length > this.bytes.length) {
        let n = this.bytes.length;
        while (n < this.length + chunk.length) n *= 2;
        const grown = new Uint8Array(n);
        grown.set(this.bytes.subarray(0, this.length));
        this.bytes = grown;
      }
      this.bytes.set(chunk, this.length);
      this.length += chunk.length;
      this.stream?.push(chunk);
    }
    // polls the stream decoder once: a frame, null (more bytes needed) or undefined (the end)
    poll() {
      const f = this.stream.poll();
      if (f) this.last = { index: this.next++, frame: f };
      if (!this.head && this.stream.info()) this.head = { info: this.stream.info(), faces: this.stream.faces() };
      return f;
    }
    // decodes frame `i` with what has arrived: the frame, or null when it needs more bytes
    frameSoFar(i) {
      if (this.last && this.last.index === i) return this.last.frame;
      if (i < this.next) {
        // behind the stream decoder: start again over the bytes so far
        this.stream.free();
        this.stream = new dm.StreamDecoder(this.options);
        this.stream.push(this.bytes.subarray(0, this.length));
        this.next = 0;
        this.last = null;
      }
      for (;;) {
        const f = this.poll();
        if (f === null) return null;
        if (f === undefined) throw new DynmeshError(`the stream ended before frame ${i}`);
        if (this.last.index === i) return f;
      }
    }
    free() {
      this.stream?.free();
      this.seekable?.free();
      this.stream = this.seekable = null;
    }
  }

  const checkIndex = (e, i) => {
    const n = e.head.info.frameCount;
    if (!Number.isInteger(i) || i < 0 || i >= n) {
      throw new NoSuchFrame(`frame ${i} does not exist: the stream has ${n} frames (0 to ${n - 1})`);
    }
  };

  // a frame into the request's buffer (when it fits), sent back transferred
  const answerFrame = (e, m) => {
    checkIndex(e, m.index);
    const n = e.head.info.vertexCount * 3;
    const out = m.buffer && m.buffer.byteLength === n * 4 ? new Float32Array(m.buffer) : new Float32Array(n);
    const t0 = clock();
    if (e.seekable) e.seekable.decodeFrame(m.index, out);
    else {
      const f = e.frameSoFar(m.index);
      if (!f) return false;
      out.set(f);
    }
    reply({ id: m.id, ok: true, index: m.index, buffer: out.buffer, ms: clock() - t0 }, [out.buffer]);
    return true;
  };

  // answers what the stream's state allows and keeps the rest waiting; a decoding error
  // is thrown with the unanswered requests still waiting
  const settle = (e) => {
    if (e.error) {
      for (const m of [...e.waiting, ...e.ended]) fail(m.id, e.error);
      e.waiting = [];
      e.ended = [];
      return;
    }
    const still = [];
    try {
      while (e.waiting.length) {
        const m = e.waiting[0];
        if (!e.head) e.poll();
        let done = false;
        if (!e.head) {
          // not yet
        } else if (m.op === 'open') {
          reply({ id: m.id, ok: true, ...e.head });
          done = true;
        } else {
          try {
            done = answerFrame(e, m);
          } catch (err) {
            // a frame that does not exist fails its request only
            if (!(err instanceof NoSuchFrame)) throw err;
            fail(m.id, new DynmeshError(err.message));
            done = true;
          }
        }
        e.waiting.shift();
        if (!done) still.push(m);
      }
    } finally {
      e.waiting = [...still, ...e.waiting];
    }
    if (e.seekable) {
      for (const m of e.ended) reply({ id: m.id, ok: true, byteLength: e.length });
      e.ended = [];
    }
  };

  const finish = (e) => {
    e.complete = true;
    e.stream.finish();
    if (!e.head) {
      e.poll(); // the end before the header: throws the decoder's message
      if (!e.head) throw new DynmeshError('the stream ended before its header and faces');
    }
    e.seekable = new dm.SeekDecoder(e.bytes.subarray(0, e.length), e.options);
    // the seeking decoder holds its own copy
    e.bytes = null;
    e.stream.free();
    e.stream = null;
    e.last = null;
    // `end` is answered once the end of the stream is checked (its last segment decoded,
    // at most one key-frame interval): a stream cut after its last frame fails too
    const ended = e.ended;
    e.ended = [];
    try {
      settle(e);
      const n = e.head.info.frameCount;
      if (n > 0) {
        e.seekable.seek(n - 1);
        const scratch = new Float32Array(e.head.info.vertexCount * 3);
        e.seekable.next(scratch);
        if (e.seekable.next(scratch) !== undefined) throw new DynmeshError(`the stream has more frames than its header's ${n}`);
      }
    } finally {
      e.ended = ended;
    }
    settle(e);
  };

  // runs `f` for stream `e`; a decoding error fails the stream, a trap fails every stream
  const guarded = (e, id, f) => {
    try {
      f();
    } catch (err) {
      if (err instanceof DynmeshError) {
        if (e) {
          e.error = err;
          e.free();
          settle(e);
        }
        fail(id, err);
        return;
      }
      // not a decoding error: the module may be in any state; start a fresh instance
      const broken = new DynmeshError(`the decoder failed (${err && err.message ? err.message : err}); open the stream again`);
      for (const s of streams.values()) {
        s.error = broken;
        s.stream = s.seekable = null;
        settle(s);
      }
      fail(id, broken);
      dm = null;
      load(module).then((x) => (dm = x), () => {});
    }
  };

  return async function handle(m) {
    if (m.op === 'init') {
      try {
        module = m.wasm instanceof WebAssembly.Module ? m.wasm : await WebAssembly.compile(m.wasm);
        dm = await load(module);
        reply({ id: m.id, ok: true });
      } catch (err) {
        fail(m.id, new DynmeshError(`the WebAssembly decoder did not load: ${err.message}`));
      }
      return;
    }
    if (!dm) {
      if (module) dm = await load(module);
      else return fail(m.id, new DynmeshError('the decoder is not initialised'));
    }
    if (m.op === 'open') {
      let e;
      guarded(null, m.id, () => {
        e = new Entry(m.triangles);
        streams.set(m.stream, e);
      });
      if (e) {
        e.waiting.push(m);
        guarded(e, undefined, () => settle(e));
      }
      return;
    }
    const e = streams.get(m.stream);
    if (!e) return fail(m.id, new DynmeshError(`no open stream ${m.stream}`));
    if (m.op === 'close') {
      e.free();
      streams.delete(m.stream);
      return;
    }
    if (e.error) return fail(m.id, e.error);
    if (m.op === 'push') {
      if (e.complete) return;
      guarded(e, undefined, () => {
        e.append(new Uint8Array(m.bytes));
        settle(e);
      });
    } else if (m.op === 'end') {
      e.ended.push(m);
      if (!e.complete) guarded(e, undefined, () => finish(e));
    } else if (m.op === 'frame') {
      e.waiting.push(m);
      guarded(e, undefined, () => settle(e));
    } else {
      fail(m.id, new DynmeshError(`unknown request ${m.op}`));
    }
  };
}

/** Serves a message port: a Web Worker's `self`, or a Node worker thread's `parentPort`. */
export function serve(port) {
  const handle = createCore((msg, transfer) => port.postMessage(msg, transfer || []));
  // one request at a time, in order
  let queue = Promise.resolve();
  const onMessage = (data) => {
    queue = queue.then(() => handle(data)).catch(() => {});
  };
  if (typeof port.on === 'function') port.on('message', onMessage);
  else port.addEventListener('message', (ev) => onMessage(ev.data));
  port.start?.();
}
