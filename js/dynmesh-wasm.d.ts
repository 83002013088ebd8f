// Type declarations for dynmesh-wasm.mjs.

/** A decoding error, carrying the native decoder's message. */
export class DynmeshError extends Error {}

/** What the stream's header says. */
export interface StreamInfo {
  vertexCount: number;
  frameCount: number;
  faceCount: number;
  cornerCount: number;
  /** Frames between key frames (0: frame 0 only). */
  keyframeInterval: number;
  /** Frames per second, or null when the stream does not say. */
  frameRate: number | null;
  lossless: boolean;
}

/** The faces: each face's corner count, then every face's vertex indices in order. */
export interface Faces {
  sizes: Uint32Array;
  corners: Uint32Array;
}

/** Decoder options. */
export interface DecodeOptions {
  /** The container's faces (3 vertex indices per triangle) of a stream of external
   * connectivity (format 1.1, e.g. a glTF primitive's DYNMESH_vertex_animation); a stream
   * that holds its own faces ignores them. */
  triangles?: Uint32Array | ArrayLike<number>;
}

export interface StreamDecoder {
  push(bytes: Uint8Array): void;
  finish(): void;
  /** Null until the header and faces have arrived. */
  info(): StreamInfo | null;
  faces(): Faces | null;
  /** The next frame, null when more bytes are needed, undefined at the end. */
  poll(): Float32Array | null | undefined;
  free(): void;
}

export interface SeekDecoder {
  readonly info: StreamInfo;
  /** Floats per frame: 3 × vertexCount. */
  readonly frameLength: number;
  faces(): Faces;
  seek(frame: number): void;
  decodeFrame(i: number, target?: Float32Array): Float32Array;
  /** The frame after the last one decoded or sought; undefined at the (checked) end. */
  next(target?: Float32Array): Float32Array | undefined;
  free(): void;
}

export interface Dynmesh {
  StreamDecoder: { new (options?: DecodeOptions): StreamDecoder };
  SeekDecoder: { new (bytes: Uint8Array, options?: DecodeOptions): SeekDecoder };
  decode(
    bytes: Uint8Array,
    options?: DecodeOptions,
  ): { info: StreamInfo; faces: Faces; frames: Float32Array[] };
  decodeResponse(
    response: { body: ReadableStream<Uint8Array> | null },
    onFrame: (frame: Float32Array, index: number) => void,
    options?: DecodeOptions,
  ): Promise<{ info: StreamInfo; faces: Faces; frameCount: number }>;
  exports: WebAssembly.Exports;
}

/** Instantiates the WebAssembly module from its bytes. */
export function load(wasmBytes: BufferSource | WebAssembly.Module): Promise<Dynmesh>;
