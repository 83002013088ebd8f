//! How frame payloads are put into chunks (spec `spec/README.md` sections 2 and 7.4).
//!
//! Up to version 10 every frame is a `FRAM` chunk of its own: 12 bytes of framing per
//! frame, which is 2–8% of a small mesh's stream at low rates. From version 11 (`HEAD`
//! flags bit 3) the frames travel in `FGRP` chunks instead:
//!
//! ```text
//! FGRP payload = count:varint  (length:varint  frame payload:u8[length]) * count
//! ```
//!
//! Each frame payload is exactly what its `FRAM` chunk's payload would be. The CRC-32
//! then covers a group; a streaming decoder returns a group's frames once the whole
//! group has arrived. [`FrameWriter`] writes either layout; [`GroupCursor`] walks a
//! group's frames for the decoder.

use super::bytes::{ByteReader, ByteWriter};
use super::chunk::{self, write_chunk};
use crate::error::DecodeError;

/// A group of two frames or more MUST NOT have a payload above this many bytes, so that
/// a streaming decoder never buffers more than one such group (or one frame) at a time.
pub const MAX_GROUP_BYTES: usize = 1 << 16;

/// The encoder closes a group before a frame that would take its payload above this
/// many bytes (a larger frame makes a group of its own): a streaming decoder waits for
/// at most this much data before it gets the next frames.
pub const GROUP_TARGET_BYTES: usize = 1 << 14;

/// Bytes of `v` as a varint.
fn varint_len(v: usize) -> usize {
    let bits = usize::BITS - (v | 1).leading_zeros();
    bits.div_ceil(7) as usize
}

/// Writes frame payloads as chunks: one `FRAM` each, or (`grouped`) `FGRP` groups.
#[derive(Debug, Default)]
pub struct FrameWriter {
    grouped: bool,
    /// The chunks written so far.
    out: Vec<u8>,
    /// The open group: its frames' length varints and payloads (without the count).
    group: ByteWriter,
    group_frames: usize,
}

impl FrameWriter {
    /// A writer of `FRAM` chunks, or of `FGRP` groups when `grouped`.
    pub fn new(grouped: bool) -> Self {
        FrameWriter {
            grouped,
            ..FrameWriter::default()
        }
    }

    /// Appends the next frame's payload.
    pub fn push(&mut self, payload: &[u8]) {
        if !self.grouped {
            write_chunk(&mut self.out, chunk::FRAM, payload);
            return;
        }
        let added = varint_len(payload.len()) + payload.len();
        // (the count varint: at most 3 bytes for the frames a group of 64 KiB can hold)
        if self.group_frames > 0 && self.group.bytes.len() + added + 3 > GROUP_TARGET_BYTES {
            self.close_group();
        }
        self.group.varint(payload.len() as u64);
        self.group.bytes.extend_from_slice(payload);
        self.group_frames += 1;
    }

    fn close_group(&mut self) {
        if self.group_frames == 0 {
            return;
        }
        let mut payload = ByteWriter::default();
        payload.varint(self.group_frames as u64);
        payload.bytes.extend_from_slice(&self.group.bytes);
        write_chunk(&mut self.out, chunk::FGRP, &payload.bytes);
        self.group.bytes.clear();
        self.group_frames = 0;
    }

    /// The chunks of every frame pushed.
    pub fn finish(mut self) -> Vec<u8> {
        self.close_group();
        self.out
    }
}

/// The decoder's place in an `FGRP` chunk whose CRC has been checked: the frames left
/// in it and where the next one starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GroupCursor {
    /// Bytes of the whole chunk, framing included (what the parser consumes at the end).
    pub chunk_bytes: usize,
    /// Offset of the next frame's length in the chunk's payload.
    pos: usize,
    /// Frames left in the group.
    left: u64,
}

impl GroupCursor {
    /// Reads a group's count from its `payload` (at stream offset `offset`), for a
    /// chunk of `chunk_bytes` bytes; `frames_left` frames remain in the stream.
    pub fn open(
        payload: &[u8],
        offset: usize,
        chunk_bytes: usize,
        frames_left: u64,
    ) -> Result<GroupCursor, DecodeError> {
        let mut r = ByteReader::new(payload, offset, "an FGRP chunk");
        let count = r.varint()?;
        if count == 0 || count > frames_left {
            return Err(DecodeError::Format {
                what: format!(
                    "frame group of {count} frames where {frames_left} remain (at least 1)"
                ),
                offset,
            });
        }
        if count > 1 && payload.len() > MAX_GROUP_BYTES {
            return Err(DecodeError::Format {
                what: format!(
                    "frame group of {count} frames holds {} bytes; at most {MAX_GROUP_BYTES}",
                    payload.len()
                ),
                offset,
            });
        }
        Ok(GroupCursor {
            chunk_bytes,
            pos: r.offset() - offset,
            left: count,
        })
    }

    /// The next frame's payload as `(start, length)` in the group's `payload` (at stream
    /// offset `offset`); a frame may hold at most `max_frame` bytes. After the group's
    /// last frame the payload must end. (On an error the cursor may have moved: a caller
    /// that retries works on a copy.)
    pub fn next_frame(
        &mut self,
        payload: &[u8],
        offset: usize,
        max_frame: u64,
    ) -> Result<(usize, usize), DecodeError> {
        if self.left == 0 {
            return Err(DecodeError::Usage("no frame left in the group".into()));
        }
        let at = offset + self.pos;
        let rest = payload.get(self.pos..).unwrap_or_default();
        let mut r = ByteReader::new(rest, at, "a frame's length in an FGRP chunk");
        let len = r.varint()?;
        let start = self.pos + (r.offset() - at);
        let room = (payload.len() - start) as u64;
        if len > max_frame || len > room {
            return Err(DecodeError::Format {
                what: format!(
                    "a grouped frame claims {len} bytes; {} are possible here",
                    max_frame.min(room)
                ),
                offset: at,
            });
        }
        let len = len as usize;
        self.pos = start + len;
        self.left -= 1;
        if self.left == 0 && self.pos != payload.len() {
            return Err(DecodeError::Format {
                what: format!(
                    "{} bytes after the frame group's last frame",
                    payload.len() - self.pos
                ),
                offset: offset + self.pos,
            });
        }
        Ok((start, len))
    }

    /// True when every frame of the group has been read.
    pub fn done(&self) -> bool {
        self.left == 0
    }
}

/// The frames of an `FGRP` chunk's `payload` (at stream offset `offset`), as stream
/// offsets `(length field, payload, payload length)`: for listing a stream (checks
/// only the group's own framing).
pub fn frames_in_group(
    payload: &[u8],
    offset: usize,
) -> Result<Vec<(usize, usize, usize)>, DecodeError> {
    let mut g = GroupCursor::open(payload, offset, 0, u64::MAX)?;
    let mut out = Vec::new();
    while !g.done() {
        let field = offset + g.pos;
        let (start, len) = g.next_frame(payload, offset, u64::MAX)?;
        out.push((field, offset + start, len));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::chunk::read_chunk;

    fn chunks(bytes: &[u8]) -> Vec<([u8; 4], Vec<u8>)> {
        let mut r = ByteReader::new(bytes, 0, "test");
        let mut out = Vec::new();
        while r.remaining() > 0 {
            let c = read_chunk(&mut r).unwrap();
            out.push((c.kind, c.payload.to_vec()));
        }
        out
    }

    #[test]
    fn varint_lengths_match_the_varints() {
        for v in [0usize, 1, 127, 128, 16383, 16384, 1 << 21, usize::MAX] {
            let mut w = ByteWriter::default();
            w.varint(v as u64);
            assert_eq!(w.bytes.len(), varint_len(v), "{v}");
            assert_eq!(
                ByteReader::new(&w.bytes, 0, "t").varint().unwrap(),
                v as u64
            );
        }
    }

    #[test]
    fn groups_fill_to_the_target_and_read_back_in_order() {
        // 40 frames of 1000 bytes: 16 to a group (16 × 1002 + 1 <= 16384), so 3 groups
        let frames: Vec<Vec<u8>> = (0..40u8).map(|i| vec![i; 1000]).collect();
        let mut w = FrameWriter::new(true);
        for f in &frames {
            w.push(f);
        }
        let bytes = w.finish();
        let cs = chunks(&bytes);
        assert_eq!(cs.len(), 3);
        assert!(cs
            .iter()
            .all(|(k, p)| *k == chunk::FGRP && p.len() <= GROUP_TARGET_BYTES));
        let mut back = Vec::new();
        for (_, p) in &cs {
            for (_, at, len) in frames_in_group(p, 100).unwrap() {
                back.push(p[at - 100..at - 100 + len].to_vec());
            }
        }
        assert_eq!(back, frames);
        // ungrouped: one FRAM each, the payloads as they are
        let mut w = FrameWriter::new(false);
        for f in &frames[..3] {
            w.push(f);
        }
        let cs = chunks(&w.finish());
        assert_eq!(cs.len(), 3);
        assert!(cs
            .iter()
            .zip(&frames)
            .all(|((k, p), f)| *k == chunk::FRAM && p == f));
    }

    #[test]
    fn a_frame_beyond_the_target_is_a_group_of_its_own() {
        let mut w = FrameWriter::new(true);
        w.push(&[1; 10]);
        w.push(&vec![2; GROUP_TARGET_BYTES * 5]);
        w.push(&[3; 10]);
        let cs = chunks(&w.finish());
        let counts: Vec<u8> = cs.iter().map(|(_, p)| p[0]).collect();
        assert_eq!(counts, [1, 1, 1]);
        assert!(frames_in_group(&cs[1].1, 0).is_ok());
    }

    #[test]
    fn malformed_groups_are_refused() {
        let mut g = GroupCursor::open(&[2, 1, 7, 1, 8], 0, 0, 2).unwrap();
        assert_eq!(g.next_frame(&[2, 1, 7, 1, 8], 0, 16).unwrap(), (2, 1));
        assert_eq!(g.next_frame(&[2, 1, 7, 1, 8], 0, 16).unwrap(), (4, 1));
        assert!(g.done());
        // no frames, more frames than remain, an empty payload
        assert!(GroupCursor::open(&[0], 0, 0, 5).is_err());
        assert!(GroupCursor::open(&[3, 0, 0, 0], 0, 0, 2).is_err());
        assert!(GroupCursor::open(&[], 0, 0, 2).is_err());
        // a length past the payload or above the frame bound; bytes after the last frame
        let mut g = GroupCursor::open(&[1, 5, 0], 0, 0, 1).unwrap();
        assert!(g.next_frame(&[1, 5, 0], 0, 16).is_err());
        let mut g = GroupCursor::open(&[1, 2, 0, 0], 0, 0, 1).unwrap();
        assert!(g.next_frame(&[1, 2, 0, 0], 0, 1).is_err());
        let mut g = GroupCursor::open(&[1, 1, 0, 9], 0, 0, 1).unwrap();
        assert!(g.next_frame(&[1, 1, 0, 9], 0, 16).is_err());
        // a group of several frames above the bound
        let mut big = vec![2u8];
        big.extend(std::iter::repeat_n(0u8, MAX_GROUP_BYTES));
        assert!(GroupCursor::open(&big, 0, 0, 2).is_err());
        big[0] = 1;
        assert!(GroupCursor::open(&big, 0, 0, 2).is_ok());
    }
}
