// dynmesh for three.js: DynmeshPlayer writes one decoded frame per tick into a
// BufferGeometry's position attribute (one frame in GPU memory, not one morph target per
// frame); DynmeshLoader loads a .dmc; DynmeshGLTFPlugin plays the glTF extension
// DYNMESH_vertex_animation (spec/extensions/DYNMESH_vertex_animation/).

import { BufferAttribute, BufferGeometry, DynamicDrawUsage, Loader } from 'three';
import { openDynmesh, DynmeshError } from './dynmesh.mjs';

export const EXTENSION = 'DYNMESH_vertex_animation';

/**
 * Area-weighted vertex normals of `positions` (3 floats a vertex) over `triangles`, into
 * `out` (3 floats a vertex); with `vertexMap`, `out` is per mapped vertex: out vertex i
 * takes the normal of vertex vertexMap[i] (seam copies share it, so no seam shows).
 */
export function vertexNormals(positions, triangles, out, vertexMap, scratch) {
  const n = positions.length;
  const acc = vertexMap ? (scratch && scratch.length === n ? scratch : new Float32Array(n)) : out;
  acc.fill(0);
  for (let t = 0; t < triangles.length; t += 3) {
    const a = 3 * triangles[t];
    const b = 3 * triangles[t + 1];
    const c = 3 * triangles[t + 2];
    const ux = positions[b] - positions[a];
    const uy = positions[b + 1] - positions[a + 1];
    const uz = positions[b + 2] - positions[a + 2];
    const vx = positions[c] - positions[a];
    const vy = positions[c + 1] - positions[a + 1];
    const vz = positions[c + 2] - positions[a + 2];
    const nx = uy * vz - uz * vy;
    const ny = uz * vx - ux * vz;
    const nz = ux * vy - uy * vx;
    acc[a] += nx;
    acc[a + 1] += ny;
    acc[a + 2] += nz;
    acc[b] += nx;
    acc[b + 1] += ny;
    acc[b + 2] += nz;
    acc[c] += nx;
    acc[c + 1] += ny;
    acc[c + 2] += nz;
  }
  for (let i = 0; i < n; i += 3) {
    const x = acc[i];
    const y = acc[i + 1];
    const z = acc[i + 2];
    const l = Math.sqrt(x * x + y * y + z * z);
    const k = l > 0 ? 1 / l : 0;
    acc[i] = x * k;
    acc[i + 1] = y * k;
    acc[i + 2] = z * k;
  }
  if (vertexMap) {
    for (let i = 0; i < vertexMap.length; i++) {
      const s = 3 * vertexMap[i];
      out[3 * i] = acc[s];
      out[3 * i + 1] = acc[s + 1];
      out[3 * i + 2] = acc[s + 2];
    }
  }
  return out;
}

const now = () => (globalThis.performance ? performance.now() : Date.now());

/**
 * Plays a stream on a geometry: `update(seconds)` once per tick (as three's AnimationMixer)
 * shows the frame at the player's time. Frames are decoded one at a time by the stream's
 * worker into a frame buffer and copied into the position attribute (mapped through
 * `vertexMap` when given: geometry vertex i is stream vertex vertexMap[i]).
 */
export class DynmeshPlayer {
  /**
   * @param {import('./dynmesh.mjs').DynmeshStream} stream
   * @param {BufferGeometry} geometry
   * @param {object} [o]
   * @param {Uint32Array} [o.vertexMap] geometry vertex -> stream vertex
   * @param {Uint32Array} [o.triangles] the stream's triangles (default: its faces), for the normals
   * @param {number} [o.frameRate] frames per second (default: the stream's, else 30)
   * @param {boolean} [o.loop] default true
   * @param {number} [o.playbackRate] default 1
   * @param {boolean} [o.normals] recompute the normals every frame (default false)
   */
  constructor(stream, geometry, { vertexMap, triangles, frameRate, loop = true, playbackRate = 1, normals = false } = {}) {
    this.stream = stream;
    this.geometry = geometry;
    this.vertexMap = vertexMap || null;
    this.frameRate = frameRate || stream.frameRate || 30;
    this.loop = loop;
    this.playbackRate = playbackRate;
    this.normals = normals;
    this.playing = false;
    /** Seconds into the clip. */
    this.time = 0;
    /** The frame shown (-1 before the first). */
    this.frame = -1;
    /** Milliseconds the last frame took to decode (in the worker), to arrive (asked to shown)
     * and to recompute its normals. */
    this.decodeTime = 0;
    this.latency = 0;
    this.normalsTime = 0;
    /** Called with (frameIndex) after each frame is shown. */
    this.onFrame = null;
    /** Called with (error) when a frame fails; playback pauses. */
    this.onError = null;
    const count = this.vertexMap ? this.vertexMap.length : stream.vertexCount;
    if (this.vertexMap) {
      for (const v of this.vertexMap) {
        if (v >= stream.vertexCount) throw new DynmeshError(`vertexMap names stream vertex ${v}; the stream has ${stream.vertexCount}`);
      }
    }
    this.buffer = new Float32Array(stream.frameLength);
    const position = new BufferAttribute(new Float32Array(count * 3), 3);
    position.setUsage(DynamicDrawUsage);
    geometry.setAttribute('position', position);
    // the stream's triangles, for the normals
    this.triangles = triangles || stream.triangles;
    this._scratch = this.vertexMap ? new Float32Array(stream.frameLength) : null;
    this._busy = false;
    this._queue = Promise.resolve();
  }
  get frameCount() {
    return this.stream.frameCount;
  }
  /** Seconds: frameCount / frameRate. */
  get duration() {
    return this.frameCount / this.frameRate;
  }
  play() {
    this.playing = true;
    return this;
  }
  pause() {
    this.playing = false;
    return this;
  }
  /** The frame at `t` seconds: looped or held at the ends. */
  frameAt(t) {
    const n = this.frameCount;
    let f = Math.floor(t * this.frameRate + 1e-6);
    if (this.loop) f = ((f % n) + n) % n;
    return Math.min(Math.max(f, 0), n - 1);
  }
  /** Goes to `t` seconds; resolves once its frame is shown. */
  setTime(t) {
    this.time = t;
    return this._show(this.frameAt(t));
  }
  /** Goes to frame `i`; resolves once it is shown. */
  seek(i) {
    if (!Number.isInteger(i) || i < 0 || i >= this.frameCount) {
      return Promise.reject(new DynmeshError(`frame ${i} does not exist: the stream has ${this.frameCount} frames`));
    }
    this.time = i / this.frameRate;
    return this._show(i);
  }
  /** Advances the clock by `dt` seconds when playing and asks for the frame of the time. */
  update(dt) {
    if (this.playing) {
      this.time += dt * this.playbackRate;
      if (!this.loop) {
        const end = (this.frameCount - 1) / this.frameRate;
        if (this.time >= end || this.time <= 0) {
          this.time = Math.min(Math.max(this.time, 0), end);
          this.playing = false;
        }
      } else if (this.time >= this.duration || this.time < 0) {
        this.time = ((this.time % this.duration) + this.duration) % this.duration;
      }
    }
    const f = this.frameAt(this.time);
    // one frame in flight at a time: a late frame is skipped, never queued
    if (f !== this.frame && !this._busy) this._show(f).catch(() => {});
    return this;
  }
  _show(i) {
    this._busy = true;
    const run = async () => {
      if (i === this.frame) return;
      const t0 = now();
      try {
        await this.stream.decodeFrame(i, this.buffer);
      } catch (e) {
        this.playing = false;
        if (this.onError) this.onError(e);
        throw e;
      }
      this.decodeTime = this.stream.decodeTime;
      this.latency = now() - t0;
      this._apply();
      this.frame = i;
      if (this.onFrame) this.onFrame(i);
    };
    const p = this._queue.then(run, run);
    this._queue = p.catch(() => {});
    p.finally(() => (this._busy = false)).catch(() => {});
    return p;
  }
  _apply() {
    const g = this.geometry;
    const position = g.attributes.position;
    const out = position.array;
    const f = this.buffer;
    const map = this.vertexMap;
    if (map) {
      for (let i = 0; i < map.length; i++) {
        const s = 3 * map[i];
        out[3 * i] = f[s];
        out[3 * i + 1] = f[s + 1];
        out[3 * i + 2] = f[s + 2];
      }
    } else {
      out.set(f);
    }
    position.needsUpdate = true;
    if (this.normals) {
      const t0 = now();
      let normal = g.attributes.normal;
      if (!normal || normal.count !== position.count || normal.itemSize !== 3 || !(normal.array instanceof Float32Array)) {
        normal = new BufferAttribute(new Float32Array(position.count * 3), 3);
        normal.setUsage(DynamicDrawUsage);
        g.setAttribute('normal', normal);
      }
      vertexNormals(f, this.triangles, normal.array, map, this._scratch);
      normal.needsUpdate = true;
      this.normalsTime = now() - t0;
    }
    if (this.frame < 0) {
      g.computeBoundingBox();
      g.computeBoundingSphere();
    }
  }
  /** Closes the stream (its worker keeps serving others). */
  dispose() {
    this.playing = false;
    this.stream.close();
  }
}

const workerOptions = (o) => ({ worker: o.worker, wasm: o.wasm, createWorker: o.createWorker });

/** A geometry for a stream on its own: frame 0 is shown once `player.seek(0)` resolves. */
export async function geometryOf(stream, playerOptions = {}) {
  const geometry = new BufferGeometry();
  const tri = stream.triangles;
  geometry.setIndex(new BufferAttribute(stream.vertexCount <= 65536 ? Uint16Array.from(tri) : tri, 1));
  const player = new DynmeshPlayer(stream, geometry, playerOptions);
  await player.seek(0);
  return { geometry, player, stream };
}

/**
 * Loads a .dmc: `loader.loadAsync(url)` or `loader.parse(bytes)` give
 * `{ geometry, player, stream }`, frame 0 shown. The stream is opened while it downloads.
 * Options (the constructor's second argument): `worker`, `wasm`, `createWorker` (see
 * openDynmesh) and the player's `loop`, `playbackRate`, `normals`.
 */
export class DynmeshLoader extends Loader {
  constructor(manager, options = {}) {
    super(manager);
    this.options = options;
  }
  load(url, onLoad, onProgress, onError) {
    const full = this.manager.resolveURL(this.path + url);
    this.manager.itemStart(full);
    fetch(full, { headers: this.requestHeader, credentials: this.withCredentials ? 'include' : 'same-origin' })
      .then((r) => {
        if (!r.ok) throw new DynmeshError(`${full}: HTTP ${r.status} ${r.statusText}`);
        return this.parse(r);
      })
      .then(
        (result) => {
          onLoad?.(result);
          this.manager.itemEnd(full);
        },
        (e) => {
          if (onError) onError(e);
          else console.error(e);
          this.manager.itemError(full);
          this.manager.itemEnd(full);
        },
      );
  }
  /** Bytes, a Response or a Blob (anything openDynmesh takes). */
  async parse(source) {
    const stream = await openDynmesh(source, workerOptions(this.options));
    return geometryOf(stream, this.options);
  }
}

/** The stream's faces for a glTF primitive: its triangles mapped through vertexMap, without the degenerate. */
export function streamTriangles(index, count, vertexMap) {
  const n = index ? index.length : count;
  const out = new Uint32Array(n - (n % 3));
  let o = 0;
  for (let t = 0; t + 2 < n; t += 3) {
    const a = vertexMap[index ? index[t] : t];
    const b = vertexMap[index ? index[t + 1] : t + 1];
    const c = vertexMap[index ? index[t + 2] : t + 2];
    if (a === b || b === c || a === c) continue;
    out[o++] = a;
    out[o++] = b;
    out[o++] = c;
  }
  return out.slice(0, o);
}

/**
 * The GLTFLoader plugin of DYNMESH_vertex_animation:
 * `gltfLoader.register((parser) => new DynmeshGLTFPlugin(parser, options))`. Every primitive
 * with the extension gets a DynmeshPlayer (`mesh.userData.dynmesh`, and all of them in
 * `gltf.userData.dynmeshPlayers`), frame 0 shown. Options as DynmeshLoader's.
 */
export class DynmeshGLTFPlugin {
  constructor(parser, options = {}) {
    this.parser = parser;
    this.name = EXTENSION;
    this.options = options;
  }
  async afterRoot(gltf) {
    const parser = this.parser;
    const json = parser.json;
    const byGeometry = new Map();
    gltf.scene.traverse((obj) => {
      if (!obj.isMesh) return;
      const a = parser.associations.get(obj);
      if (!a || a.meshes === undefined) return;
      const prim = json.meshes[a.meshes].primitives[a.primitives ?? 0];
      const ext = prim && prim.extensions && prim.extensions[EXTENSION];
      if (!ext) return;
      if (!byGeometry.has(obj.geometry)) byGeometry.set(obj.geometry, { ext, meshes: [], where: `mesh ${a.meshes} primitive ${a.primitives ?? 0}` });
      byGeometry.get(obj.geometry).meshes.push(obj);
    });
    const players = [];
    for (const [geometry, { ext, meshes, where }] of byGeometry) {
      const [view, map] = await Promise.all([parser.getDependency('bufferView', ext.bufferView), parser.getDependency('accessor', ext.vertexMap)]);
      const vertexMap = map.array instanceof Uint32Array ? map.array : Uint32Array.from(map.array);
      const count = geometry.attributes.position.count;
      if (vertexMap.length !== count) {
        throw new DynmeshError(`${EXTENSION} on ${where}: vertexMap has ${vertexMap.length} entries for ${count} vertices`);
      }
      const triangles = streamTriangles(geometry.index && geometry.index.array, count, vertexMap);
      let stream;
      try {
        stream = await openDynmesh(new Uint8Array(view), { ...workerOptions(this.options), triangles });
      } catch (e) {
        throw new DynmeshError(`${EXTENSION} on ${where}: ${e.message}`);
      }
      if (ext.frameCount !== undefined && ext.frameCount !== stream.frameCount) {
        throw new DynmeshError(`${EXTENSION} on ${where}: the extension says ${ext.frameCount} frames, the stream has ${stream.frameCount}`);
      }
      const player = new DynmeshPlayer(stream, geometry, { ...this.options, vertexMap, triangles, frameRate: ext.frameRate || undefined });
      await player.seek(0);
      for (const m of meshes) {
        m.userData.dynmesh = player;
        m.frustumCulled = false;
      }
      players.push(player);
    }
    gltf.userData.dynmeshPlayers = players;
  }
}
