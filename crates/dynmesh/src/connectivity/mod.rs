//! The connectivity stage (`CONN`, spec `spec/README.md` section 4): the faces, coded
//! once per stream.
//!
//! [`compressed`] is the loop-machine coder with degree-driven contexts (the default,
//! `conn_coding = 1`); [`simple`] lists faces as varints (`conn_coding = 0`), the
//! fallback for a face list the compressed coder cannot represent. [`write`] chooses,
//! [`read`] decodes either. With external connectivity (`conn_coding = 2`, format 1.1)
//! the stream holds only a checksum of faces its container keeps ([`write_external`]).

pub mod compressed;
mod edge_table;
pub mod simple;

use crate::error::DecodeError;
use crate::format::crc32::Crc32;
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

/// The `CONN` payload of external connectivity (spec section 4.3): the CRC-32 of the
/// faces, so that a decoder given other faces says so.
pub fn write_external(c: &Connectivity) -> Coded {
    Coded {
        coding: ConnectivityCoding::External,
        payload: checksum(c).to_le_bytes().to_vec(),
        compressed: None,
    }
}

/// The CRC-32 of the faces: for each face in order, its size then its corners, each a
/// little-endian `u32`.
pub fn checksum(c: &Connectivity) -> u32 {
    let mut crc = Crc32::default();
    for face in c.faces() {
        crc.update(&(face.len() as u32).to_le_bytes());
        for v in face {
            crc.update(&v.to_le_bytes());
        }
    }
    crc.finish()
}

/// The faces a decoder is given for a stream of external connectivity, checked against
/// the header's counts and the stream's checksum.
fn check_external(
    payload: &[u8],
    offset: usize,
    (face_count, corner_count, vertex_count): (u32, u32, u32),
    given: Option<Connectivity>,
) -> Result<Connectivity, DecodeError> {
    let Some(c) = given else {
        return Err(DecodeError::Usage(
            "the stream's faces are held by its container (external connectivity, format \
             1.1): decode it with those faces (Decoder::with_connectivity)"
                .into(),
        ));
    };
    let stored: [u8; 4] = payload.try_into().map_err(|_| DecodeError::Format {
        what: format!(
            "an external connectivity's CONN payload is 4 bytes, not {}",
            payload.len()
        ),
        offset,
    })?;
    let mismatch = |what: String| DecodeError::Usage(format!("the faces given {what}"));
    if c.face_count() != face_count as usize || c.corner_count() != corner_count as usize {
        return Err(mismatch(format!(
            "are {} faces of {} corners; the stream's are {face_count} of {corner_count}",
            c.face_count(),
            c.corner_count()
        )));
    }
    if let Some(m) = c.max_index().filter(|&m| m >= vertex_count) {
        return Err(mismatch(format!(
            "name vertex {m}; the stream has {vertex_count} vertices"
        )));
    }
    let (want, got) = (u32::from_le_bytes(stored), checksum(&c));
    if want != got {
        return Err(mismatch(format!(
            "are not the stream's (checksum {got:08x}, the stream's {want:08x})"
        )));
    }
    Ok(c)
}

/// Decodes a `CONN` payload of `coding` (at stream offset `offset`): `face_count` faces
/// of `corner_count` corners, every index below `vertex_count`. `external` is the
/// container's faces, which a stream of external connectivity needs (and others
/// ignore).
pub fn read(
    coding: ConnectivityCoding,
    payload: &[u8],
    offset: usize,
    (face_count, corner_count, vertex_count): (u32, u32, u32),
    external: Option<Connectivity>,
) -> Result<Connectivity, DecodeError> {
    match coding {
        ConnectivityCoding::External => check_external(
            payload,
            offset,
            (face_count, corner_count, vertex_count),
            external,
        ),
        ConnectivityCoding::Simple => {
            simple::read(payload, offset, face_count, corner_count, vertex_count)
        }
        ConnectivityCoding::Degree => {
            compressed::read(payload, offset, face_count, corner_count, vertex_count)
        }
    }
}
