// Type declarations for dynmesh-three.mjs.
import { BufferGeometry, Loader, LoadingManager } from 'three';
import type { GLTF, GLTFLoaderPlugin, GLTFParser } from 'three/addons/loaders/GLTFLoader.js';
import { DynmeshStream, DynmeshWorker, WasmSource, WorkerLike } from './dynmesh.js';

export const EXTENSION: 'DYNMESH_vertex_animation';

export interface PlayerOptions {
  /** Geometry vertex i is stream vertex vertexMap[i]. */
  vertexMap?: Uint32Array;
  /** The stream's triangles, for the normals (default: its faces). */
  triangles?: Uint32Array;
  /** Frames per second (default: the stream's, else 30). */
  frameRate?: number;
  /** Default true. */
  loop?: boolean;
  /** Default 1. */
  playbackRate?: number;
  /** Recompute the normals every frame (default false). */
  normals?: boolean;
}

/** One decoded frame per tick into geometry.attributes.position. */
export class DynmeshPlayer {
  constructor(stream: DynmeshStream, geometry: BufferGeometry, options?: PlayerOptions);
  readonly stream: DynmeshStream;
  readonly geometry: BufferGeometry;
  readonly frameCount: number;
  /** Seconds. */
  readonly duration: number;
  frameRate: number;
  loop: boolean;
  playbackRate: number;
  normals: boolean;
  readonly playing: boolean;
  /** Seconds into the clip. */
  time: number;
  /** The frame shown; -1 before the first. */
  readonly frame: number;
  /** Milliseconds the last frame took to decode, in the worker. */
  readonly decodeTime: number;
  /** Milliseconds from asking for the last frame to having it. */
  readonly latency: number;
  /** Milliseconds the last frame's normals took. */
  readonly normalsTime: number;
  onFrame: ((frame: number) => void) | null;
  onError: ((error: Error) => void) | null;
  play(): this;
  pause(): this;
  /** Resolves once the frame at t seconds is shown. */
  setTime(t: number): Promise<void>;
  /** Resolves once frame i is shown. */
  seek(i: number): Promise<void>;
  /** Call once per tick with the seconds since the last. */
  update(dt: number): this;
  frameAt(t: number): number;
  dispose(): void;
}

export interface DynmeshOptions extends PlayerOptions {
  worker?: boolean | DynmeshWorker;
  wasm?: WasmSource;
  createWorker?: (() => WorkerLike) | null;
}

export interface DynmeshResult {
  geometry: BufferGeometry;
  player: DynmeshPlayer;
  stream: DynmeshStream;
}

export class DynmeshLoader extends Loader<DynmeshResult> {
  constructor(manager?: LoadingManager, options?: DynmeshOptions);
  parse(source: ArrayBuffer | ArrayBufferView | Response | Blob): Promise<DynmeshResult>;
}

/** Players in gltf.userData.dynmeshPlayers and mesh.userData.dynmesh. */
export class DynmeshGLTFPlugin implements GLTFLoaderPlugin {
  constructor(parser: GLTFParser, options?: DynmeshOptions);
  readonly name: string;
  afterRoot(gltf: GLTF): Promise<void>;
}

export function geometryOf(stream: DynmeshStream, options?: PlayerOptions): Promise<DynmeshResult>;
export function vertexNormals(positions: Float32Array, triangles: Uint32Array, out: Float32Array, vertexMap?: Uint32Array, scratch?: Float32Array): Float32Array;
export function streamTriangles(index: ArrayLike<number> | null, count: number, vertexMap: Uint32Array): Uint32Array;
