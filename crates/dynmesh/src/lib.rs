//! dynmesh: connectivity-guided predictive compression of animated triangle meshes.
//!
//! An animated mesh is a [`Sequence`]: one fixed [`Connectivity`] and F frames of V
//! positions. The codec follows Stefanoski and Ostermann (2006): the connectivity is
//! stored once; each frame's vertices are visited in a breadth-first region-growing
//! order, predicted from already decoded vertices of this frame and the previous one,
//! and the quantised residuals are entropy coded.
//!
//! This crate does no file I/O; readers and writers for OBJ, OFF, PLY, PC2 and MDD live
//! in `dynmesh-io`.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod entropy;
pub mod sequence;
pub mod topology;

pub use sequence::{Connectivity, Sequence, SequenceError, Timing};
pub use topology::TopologyReport;
