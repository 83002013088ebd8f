//! Chunk framing: `type (4 ASCII letters) | length u32 | payload | crc32 u32`, where the
//! CRC-32 covers the type and the payload.

use super::bytes::ByteReader;
use super::crc32::Crc32;
use crate::error::DecodeError;

/// The header chunk.
pub const HEAD: [u8; 4] = *b"HEAD";
/// The connectivity chunk.
pub const CONN: [u8; 4] = *b"CONN";
/// One or more frames ([`super::frame_group`]).
pub const FGRP: [u8; 4] = *b"FGRP";
/// The seek index ([`super::index`]).
pub const SIDX: [u8; 4] = *b"SIDX";
/// The end of the stream (with the seek index's offset when there is one).
pub const DEND: [u8; 4] = *b"DEND";

/// The largest payload of an ancillary chunk (spec section 2).
pub const MAX_ANCILLARY: usize = 1 << 20;

/// True for an ancillary chunk type (first letter lowercase): a decoder that does not
/// know it checks its CRC and skips it.
pub fn is_ancillary(kind: [u8; 4]) -> bool {
    kind[0].is_ascii_lowercase()
}

/// Bytes of framing around every payload.
pub const OVERHEAD: usize = 12;

/// Appends one chunk to `out`.
pub fn write_chunk(out: &mut Vec<u8>, kind: [u8; 4], payload: &[u8]) {
    let len = u32::try_from(payload.len()).unwrap_or(u32::MAX);
    out.extend_from_slice(&kind);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(payload);
    let mut crc = Crc32::default();
    crc.update(&kind);
    crc.update(payload);
    out.extend_from_slice(&crc.finish().to_le_bytes());
}

/// One chunk read from a stream, checksum verified.
#[derive(Clone, Copy, Debug)]
pub struct Chunk<'a> {
    /// Its type.
    pub kind: [u8; 4],
    /// Its payload.
    pub payload: &'a [u8],
    /// Stream offset of the chunk's first byte.
    pub offset: usize,
}

impl Chunk<'_> {
    /// The type as text, for messages.
    pub fn name(&self) -> String {
        kind_name(self.kind)
    }

    /// Stream offset of the payload's first byte.
    pub fn payload_offset(&self) -> usize {
        self.offset + 8
    }
}

/// A chunk type as text (non-printable bytes escaped).
pub fn kind_name(kind: [u8; 4]) -> String {
    kind.iter()
        .map(|&b| {
            if b.is_ascii_graphic() {
                (b as char).to_string()
            } else {
                format!("\\x{b:02x}")
            }
        })
        .collect()
}

/// Reads the next chunk and verifies its CRC-32.
pub fn read_chunk<'a>(r: &mut ByteReader<'a>) -> Result<Chunk<'a>, DecodeError> {
    let offset = r.offset();
    let mut kind = [0u8; 4];
    kind.copy_from_slice(r.take(4)?);
    let len = r.u32()? as usize;
    if len > r.remaining() {
        return Err(DecodeError::Truncated {
            what: "a chunk payload",
            offset: r.offset() + r.remaining(),
        });
    }
    let payload = r.take(len)?;
    let stored = r.u32()?;
    let mut crc = Crc32::default();
    crc.update(&kind);
    crc.update(payload);
    if crc.finish() != stored {
        return Err(DecodeError::Checksum {
            chunk: kind_name(kind),
            offset,
        });
    }
    Ok(Chunk {
        kind,
        payload,
        offset,
    })
}
