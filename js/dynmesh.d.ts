// Type declarations for dynmesh.mjs: streams decoded off the main thread.
import type { StreamInfo, Faces } from './dynmesh-wasm.js';
import { DynmeshError } from './dynmesh-wasm.js';

export { DynmeshError, StreamInfo, Faces };

/** The decoder's WebAssembly: bytes, a compiled module, or where to fetch it. */
export type WasmSource = BufferSource | WebAssembly.Module | URL | string;

/** Anything that posts messages and emits them: a Web Worker or a Node worker thread. */
export type WorkerLike =
  | { postMessage(message: unknown, transfer?: Transferable[]): void; addEventListener(type: string, f: (ev: any) => void): void; terminate(): void }
  | { postMessage(message: unknown, transfer?: unknown[]): void; on(type: string, f: (value: any) => void): void; terminate(): unknown };

export interface DynmeshWorkerOptions {
  /** Default: dynmesh_wasm.wasm beside dynmesh.mjs. */
  wasm?: WasmSource;
  /** Makes the worker (default: a module Web Worker of dynmesh-worker.mjs); null decodes in the calling thread. */
  createWorker?: (() => WorkerLike) | null;
}

/** Where streams are decoded; one request at a time, in order. */
export class DynmeshWorker {
  constructor(options?: DynmeshWorkerOptions);
  /** Resolves once the decoder is instantiated. */
  readonly ready: Promise<unknown>;
  terminate(): void;
}

export interface OpenOptions extends DynmeshWorkerOptions {
  /** true (default): a Web Worker shared by every stream opened so; false: the calling thread; or a worker of your own. */
  worker?: boolean | DynmeshWorker;
  /** The faces of a stream that stores none (external connectivity): 3 indices a triangle. */
  triangles?: Uint32Array;
}

export class DynmeshStream {
  readonly info: StreamInfo;
  readonly frameCount: number;
  readonly vertexCount: number;
  readonly faceCount: number;
  /** Frames per second, or null when the stream does not say. */
  readonly frameRate: number | null;
  readonly faces: Faces;
  /** The faces as triangles (fans of larger faces). */
  readonly triangles: Uint32Array;
  /** Floats per frame: 3 × vertexCount. */
  readonly frameLength: number;
  /** The stream's bytes, once loaded resolves (null before). */
  readonly byteLength: number | null;
  /** The byte length, once every byte is in and the stream's end is checked; rejects with a DynmeshError on a bad stream. */
  readonly loaded: Promise<number>;
  /** Milliseconds the worker took to decode the last frame (seeking included). */
  readonly decodeTime: number;
  /** Decodes frame i into target (a new array when absent); waits for its bytes while the stream arrives. Rejects with a DynmeshError. */
  decodeFrame(i: number, target?: Float32Array): Promise<Float32Array>;
  /** Sets the frame next() decodes. */
  seek(i: number): void;
  next(target?: Float32Array): Promise<Float32Array>;
  close(): void;
}

/** Opens a stream; resolves once its header and faces are in, before the rest has arrived. */
export function openDynmesh(
  source: ArrayBuffer | ArrayBufferView | string | URL | Response | Blob,
  options?: OpenOptions,
): Promise<DynmeshStream>;

/** Fan triangles of faces: 3 indices a triangle. */
export function triangulate(faces: Faces): Uint32Array;
