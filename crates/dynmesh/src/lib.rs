//! dynmesh: connectivity-guided predictive compression of animated triangle meshes.
//!
//! An animated mesh is a [`Sequence`]: one fixed [`Connectivity`] and F frames of V
//! positions. The codec follows Stefanoski and Ostermann (2006): the connectivity is
//! stored once; each frame's vertices are visited in a breadth-first region-growing
//! order ([`traversal`]), predicted from already decoded vertices of this frame and
//! earlier ones ([`Predictor`]), quantised in a closed loop and entropy coded. Key
//! frames start segments that decode on their own ([`Decoder::seek`], and [`decode`]
//! on several threads). The format, 1.0 ([`FORMAT_VERSION`]), is specified in
//! `spec/README.md`; `docs/STRUCTURE.md` maps each stage to its module.
//!
//! ```
//! use dynmesh::{decode, encode, Connectivity, DecodeOptions, EncodeOptions, Quantisation, Sequence};
//! let faces = Connectivity::from_triangles(&[[0, 1, 2], [0, 2, 3]]);
//! let frame0 = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0];
//! let frame1 = frame0.map(|c| c + 0.25);
//! let seq = Sequence::from_frames(faces, &[frame0, frame1]).unwrap();
//! let options = EncodeOptions { quantisation: Quantisation::Step(0.001), ..Default::default() };
//! let bytes = encode(&seq, &options).unwrap();
//! let back = decode(&bytes, &DecodeOptions::default()).unwrap();
//! for (a, b) in seq.positions().iter().zip(back.positions()) {
//!     assert!((a - b).abs() <= 0.0005 + 1e-6);
//! }
//! ```
//!
//! This crate does no file I/O; readers and writers for OBJ, OFF, PLY, PC2 and MDD live
//! in `dynmesh-io`.
#![forbid(unsafe_code)]
// no input may make the library panic: no unwrap, expect, panic or unreachable outside
// tests (the fuzz targets check the rest)
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented
    )
)]
#![deny(missing_docs)]

// the pipeline's stages (docs/STRUCTURE.md puts them in the order a stream is written)
pub(crate) mod connectivity;
mod frame;
pub(crate) mod grid;
pub(crate) mod predict;
pub(crate) mod quantise;
mod residual;
pub mod traversal;
// (a library of primitives: the tests and the internals feature use more of it than the
// codec does)
#[allow(dead_code, unused_imports)]
pub(crate) mod entropy;
pub(crate) mod format;
// the public API
pub mod decoder;
pub mod encoder;
pub mod error;
pub mod limits;
pub mod metrics;
pub mod sequence;
pub mod topology;

/// Internals for the benchmark and the tests (the `internals` feature): not a stable
/// API, and not needed to encode or decode.
#[cfg(feature = "internals")]
pub mod internals {
    pub use crate::connectivity::{compressed, simple};
    pub use crate::format::bytes::{unzigzag, zigzag};
}

pub use decoder::{
    decode, decode_into, decode_with_connectivity, inspect, ChunkInfo, DecodeOptions, Decoder,
    Poll, StreamDecoder,
};
pub use encoder::{
    encode, reorder_vertices, ConnectivityCoding, EncodeOptions, EncodeStats, Encoder, FrameCoding,
    KeyframeInterval, Order, PredictorChoice, Profile, Quantisation,
};
pub use error::{DecodeError, EncodeError};
pub use format::header::{Coding, Header, ResidualCoding, MAX_REFERENCE_WINDOW};
pub use format::{is_dynmesh, version_name, FORMAT_VERSION, SIGNATURE};
pub use limits::Limits;
pub use metrics::{bpvf, distortion, Distortion};
pub use predict::{Predictor, MAX_ROTATION_SUPPORT};
pub use sequence::{Connectivity, Sequence, SequenceError, Timing};
pub use topology::TopologyReport;
pub use traversal::Traversal;
