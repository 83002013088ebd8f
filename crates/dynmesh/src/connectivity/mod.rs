//! The connectivity stage (`CONN`, spec `spec/README.md` section 4): the faces, coded
//! once per stream.
//!
//! [`compressed`] is the loop-machine coder with degree-driven contexts (the default,
//! `conn_coding = 1`); [`simple`] lists faces as varints (`conn_coding = 0`), the
//! fallback for a face list the compressed coder cannot represent. [`write`] chooses,
//! [`read`] decodes either.

pub mod compressed;
mod edge_table;
pub mod simple;

use crate::error::DecodeError;
use crate::format::header::ConnectivityCoding;
use crate::sequence::Connectivity;

/// A coded connectivity.
#[derive(Clone, Debug)]
pub struct Coded {
    /// The coding used.
    pub coding: ConnectivityCoding,
    /// The `CONN` payload.
    pub payload: Vec<u8>,
    /// What the compressed coder produced (`None` for the simple coding): the faces in
    /// the decoded order, the vertex renumbering and the accounting.
    pub compressed: Option<compressed::Encoded>,
}

pub use compressed::Order;

/// Codes `c` (over `vertex_count` vertices): compressed, restoring as much of the
/// input's order as `order` asks, or the simple listing (which keeps everything) where
/// the compressed coder cannot represent the faces.
pub fn write(c: &Connectivity, vertex_count: usize, order: Order) -> Coded {
    match compressed::write(c, vertex_count, order) {
        Some(e) => Coded {
            coding: ConnectivityCoding::Degree,
            payload: e.payload.clone(),
            compressed: Some(e),
        },
        None => Coded {
            coding: ConnectivityCoding::Simple,
            payload: simple::write(c),
            compressed: None,
        },
    }
}

/// Decodes a `CONN` payload of `coding` (at stream offset `offset`): `face_count` faces
/// of `corner_count` corners, every index below `vertex_count`.
pub fn read(
    coding: ConnectivityCoding,
    payload: &[u8],
    offset: usize,
    (face_count, corner_count, vertex_count): (u32, u32, u32),
) -> Result<Connectivity, DecodeError> {
    match coding {
        ConnectivityCoding::Simple => {
            simple::read(payload, offset, face_count, corner_count, vertex_count)
        }
        ConnectivityCoding::Degree => {
            compressed::read(payload, offset, face_count, corner_count, vertex_count)
        }
    }
}
