//! The seek index (`SIDX`, spec `spec/README.md` section 8): where each segment's
//! first frame group starts, so that a reader with random access can go to any key
//! frame without reading the frames before it.
//!
//! ```text
//! SIDX payload = count:varint  first:varint  (delta:varint) * (count - 1)
//! DEND payload = empty | index_offset:u64     ; where the SIDX chunk starts
//! ```
//!
//! Offsets count from the stream's first byte; each later one is given as its
//! (positive) distance from the one before. The index is written after the frames, so a
//! streaming encoder can write it, and a stream without it (cut short, or from a pipe)
//! still decodes front to back.

use super::bytes::{ByteReader, ByteWriter};
use crate::error::DecodeError;

/// The `SIDX` payload for the segments starting at `offsets` (increasing).
pub fn write(offsets: &[u64]) -> Vec<u8> {
    let mut w = ByteWriter::default();
    w.varint(offsets.len() as u64);
    let mut prev = 0;
    for &o in offsets {
        w.varint(o - prev);
        prev = o;
    }
    w.bytes
}

/// Parses a `SIDX` payload (at stream offset `offset`) that must list `segments`
/// segments, each starting before `stream_len` and after the one before.
pub fn read(
    payload: &[u8],
    offset: usize,
    segments: u32,
    stream_len: u64,
) -> Result<Vec<u64>, DecodeError> {
    let mut r = ByteReader::new(payload, offset, "SIDX");
    let bad = |what: String| DecodeError::Format { what, offset };
    let count = r.varint()?;
    if count != u64::from(segments) {
        return Err(bad(format!(
            "the seek index lists {count} segments; the header makes {segments}"
        )));
    }
    let mut out = Vec::with_capacity(segments as usize);
    let mut prev = 0u64;
    for i in 0..count {
        let delta = r.varint()?;
        if i > 0 && delta == 0 {
            return Err(bad(format!(
                "segment {i} of the seek index does not move on"
            )));
        }
        prev = match prev.checked_add(delta) {
            Some(o) if o < stream_len => o,
            _ => {
                return Err(bad(format!(
                    "segment {i} of the seek index points past the stream"
                )))
            }
        };
        out.push(prev);
    }
    if r.remaining() != 0 {
        return Err(bad(format!(
            "{} bytes after the seek index's last entry",
            r.remaining()
        )));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_read_back_and_bad_indexes_are_refused() {
        let offsets = [90u64, 300, 301, 70_000];
        let p = write(&offsets);
        assert_eq!(read(&p, 0, 4, 80_000).unwrap(), offsets);
        // another count, past the stream, trailing bytes, a step of 0, cut short
        assert!(read(&p, 0, 3, 80_000).is_err());
        assert!(read(&p, 0, 4, 70_000).is_err());
        let mut long = p.clone();
        long.push(0);
        assert!(read(&long, 0, 4, 80_000).is_err());
        assert!(read(&write(&[5, 5]), 0, 2, 100).is_err());
        assert!(read(&p[..p.len() - 1], 0, 4, 80_000).is_err());
    }
}
