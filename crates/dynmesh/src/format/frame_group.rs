//! How frame payloads are put into chunks (spec `spec/README.md` section 7): the frames
//! travel in `FGRP` chunks,
//!
//! ```text
//! FGRP payload = first:varint  count:varint  (length:varint  frame payload:u8[length]) * count
//! ```
//!
//! `first` is the number of the group's first frame, so that a decoder that jumps to a
//! group (seeking) knows where it is.
//!
//! The CRC-32 covers a group; a streaming decoder returns a group's frames once the
//! whole group has arrived. A key frame always starts a group, so that a decoder can
//! start at any key frame's group. [`FrameWriter`] writes the groups; [`GroupCursor`]
//! walks a group's frames for the decoder.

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

/// Writes frame payloads as `FGRP` chunks.
#[derive(Debug, Default)]
pub struct FrameWriter {
    /// The chunks written so far.
    out: Vec<u8>,
    /// The open group: its frames' length varints and payloads (without the count).
    group: ByteWriter,
    group_frames: usize,
    /// Frames pushed so far.
    pushed: u64,
}

impl FrameWriter {
    /// A writer with no frames yet.
    pub fn new() -> Self {
        FrameWriter::default()
    }

    /// Closes the open group, so that the next frame (a key frame) starts a group of
    /// its own; returns where that group will start in [`FrameWriter::finish`]'s bytes.
    pub fn start_segment(&mut self) -> usize {
        self.close_group();
        self.out.len()
    }

    /// Appends the next frame's payload.
    pub fn push(&mut self, payload: &[u8]) {
        let added = varint_len(payload.len()) + payload.len();
        // (the count varint: at most 3 bytes for the frames a group of 64 KiB can hold;
        // the first frame's number at most 5)
        if self.group_frames > 0 && self.group.bytes.len() + added + 8 > GROUP_TARGET_BYTES {
            self.close_group();
        }
        self.group.varint(payload.len() as u64);
        self.group.bytes.extend_from_slice(payload);
        self.group_frames += 1;
        self.pushed += 1;
    }

    fn close_group(&mut self) {
        if self.group_frames == 0 {
            return;
        }
        let mut payload = ByteWriter::default();
        payload.varint(self.pushed - self.group_frames as u64);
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
    /// Reads a group's first frame and count from its `payload` (at stream offset
    /// `offset`), for a chunk of `chunk_bytes` bytes; its first frame must be `first`
    /// (`None`: any), and `frames_left` frames remain in the segment (a group never
    /// reaches past the next key frame).
    pub fn open(
        payload: &[u8],
        offset: usize,
        chunk_bytes: usize,
        first: Option<u64>,
        frames_left: u64,
    ) -> Result<GroupCursor, DecodeError> {
        let mut r = ByteReader::new(payload, offset, "an FGRP chunk");
        let found = r.varint()?;
        if let Some(first) = first.filter(|&f| f != found) {
            return Err(DecodeError::Format {
                what: format!("frame group starts at frame {found}; frame {first} expected"),
                offset,
            });
        }
        let count = r.varint()?;
        if count == 0 || count > frames_left {
            return Err(DecodeError::Format {
                what: format!(
                    "frame group of {count} frames where {frames_left} remain before the \
                     next key frame or the end (at least 1)"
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
    let mut g = GroupCursor::open(payload, offset, 0, None, u64::MAX)?;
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
        // 40 frames of 1000 bytes: 16 to a group (16 × 1002 + 8 <= 16384), so 3 groups
        let frames: Vec<Vec<u8>> = (0..40u8).map(|i| vec![i; 1000]).collect();
        let mut w = FrameWriter::new();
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
    }

    #[test]
    fn a_segment_starts_a_group_and_reports_where() {
        let mut w = FrameWriter::new();
        assert_eq!(w.start_segment(), 0);
        w.push(&[1; 10]);
        w.push(&[2; 10]);
        let at = w.start_segment();
        w.push(&[3; 10]);
        // (an empty group is never written)
        assert_eq!(w.start_segment(), at + chunk::OVERHEAD + 2 + 11);
        let bytes = w.finish();
        let cs = chunks(&bytes);
        let firsts_counts: Vec<[u8; 2]> = cs.iter().map(|(_, p)| [p[0], p[1]]).collect();
        assert_eq!(firsts_counts, [[0, 2], [2, 1]]);
        assert_eq!(&bytes[at..at + 4], b"FGRP");
        assert_eq!(at, chunk::OVERHEAD + 2 + 22);
    }

    #[test]
    fn a_frame_beyond_the_target_is_a_group_of_its_own() {
        let mut w = FrameWriter::new();
        w.push(&[1; 10]);
        w.push(&vec![2; GROUP_TARGET_BYTES * 5]);
        w.push(&[3; 10]);
        let cs = chunks(&w.finish());
        let counts: Vec<u8> = cs.iter().map(|(_, p)| p[1]).collect();
        assert_eq!(counts, [1, 1, 1]);
        assert!(frames_in_group(&cs[1].1, 0).is_ok());
    }

    #[test]
    fn malformed_groups_are_refused() {
        let g2 = [0, 2, 1, 7, 1, 8];
        let mut g = GroupCursor::open(&g2, 0, 0, Some(0), 2).unwrap();
        assert_eq!(g.next_frame(&g2, 0, 16).unwrap(), (3, 1));
        assert_eq!(g.next_frame(&g2, 0, 16).unwrap(), (5, 1));
        assert!(g.done());
        // another first frame than expected
        assert!(GroupCursor::open(&g2, 0, 0, Some(4), 2).is_err());
        assert!(GroupCursor::open(&[4, 2, 1, 7, 1, 8], 0, 0, None, 2).is_ok());
        // no frames, more frames than remain (in the segment), an empty payload
        assert!(GroupCursor::open(&[0, 0], 0, 0, None, 5).is_err());
        assert!(GroupCursor::open(&[0, 3, 0, 0, 0], 0, 0, None, 2).is_err());
        assert!(GroupCursor::open(&[], 0, 0, None, 2).is_err());
        assert!(GroupCursor::open(&[0], 0, 0, None, 2).is_err());
        // a length past the payload or above the frame bound; bytes after the last frame
        let mut g = GroupCursor::open(&[0, 1, 5, 0], 0, 0, None, 1).unwrap();
        assert!(g.next_frame(&[0, 1, 5, 0], 0, 16).is_err());
        let mut g = GroupCursor::open(&[0, 1, 2, 0, 0], 0, 0, None, 1).unwrap();
        assert!(g.next_frame(&[0, 1, 2, 0, 0], 0, 1).is_err());
        let mut g = GroupCursor::open(&[0, 1, 1, 0, 9], 0, 0, None, 1).unwrap();
        assert!(g.next_frame(&[0, 1, 1, 0, 9], 0, 16).is_err());
        // a group of several frames above the bound
        let mut big = vec![0u8, 2];
        big.extend(std::iter::repeat_n(0u8, MAX_GROUP_BYTES));
        assert!(GroupCursor::open(&big, 0, 0, None, 2).is_err());
        big[1] = 1;
        assert!(GroupCursor::open(&big, 0, 0, None, 2).is_ok());
    }
}
