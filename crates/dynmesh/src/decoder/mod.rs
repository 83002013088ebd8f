//! The decoder: the slice [`Decoder`] (which can seek), the push-style
//! [`StreamDecoder`], the one-shot [`decode`] (segments on several threads), and
//! [`inspect`].
//!
//! Both decoders run the same parser: it takes the unconsumed front of the input,
//! consumes one unit (signature and version, or one whole chunk) and reports what it
//! found, so feeding the bytes whole or in any split gives the same frames and the same
//! errors.
//!
//! Safe on untrusted input: every count is checked against [`Limits`] before anything is
//! allocated, a chunk may not claim more bytes than its contents can need (so a push
//! decoder never buffers without bound), every chunk's CRC-32 is verified, and no input
//! makes it panic.

mod frames;
mod parallel;
mod schedule;

use crate::connectivity;
use crate::error::DecodeError;
use crate::format::bytes::ByteReader;
use crate::format::chunk::{self, read_chunk, Chunk};
use crate::format::frame_group::{self, GroupCursor};
use crate::format::header::{Coding, ConnectivityCoding, Header, ResidualCoding};
use crate::format::{index, FORMAT_VERSION, SIGNATURE};
use crate::grid::Stencil;
use crate::limits::Limits;
use crate::predict::Predictor;
use crate::sequence::{Connectivity, Sequence};
use crate::traversal::Traversal;
use frames::{FrameDecoder, FramePayload};
use parallel::{decode_pipelined, decode_segments, sequential, PIPELINE_MIN_VERTEX_FRAMES};
use std::sync::Arc;

/// Decoder settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DecodeOptions {
    /// Caps on what the stream may make the decoder allocate.
    pub limits: Limits,
    /// Threads for [`decode`]: 0 (the default) uses the machine's parallelism where the
    /// sequence is large enough to pay, 1 decodes on the calling thread, 2 or more use
    /// that many. A stream of several segments (key frames) decodes its segments in
    /// parallel, a thread that finds none left taking over the entropy stage of a
    /// segment still being decoded (the two then pipelined); a stream of one segment
    /// pipelines the entropy stage of each frame and the reconstruction of the one
    /// before on two threads. The segments are shared out by their estimated cost (each
    /// frame's predictor), at most one segment split between two threads where they do
    /// not divide evenly (one decodes its first frames first, the other the rest last).
    /// A fast-profile stream with a seek index starts its segments' entropy stage while
    /// one thread decodes the connectivity; the frames held between the two stages take
    /// at most the memory of their output (so at most twice the output in all). The result (frames or error) is the same bit for bit
    /// whatever the number. The frame-by-frame decoders
    /// ([`Decoder`], [`StreamDecoder`]) always use the calling thread.
    pub threads: usize,
}

/// The smallest frame payload of a predictive stream with the paper's residual coding:
/// predictor id and three Rice parameters.
const MIN_V1_FRAME: u64 = 4;

/// Signature and version.
const PREAMBLE: usize = SIGNATURE.len() + 2;

/// Where the parser is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    Preamble,
    Head,
    Conn,
    Frames,
    /// After the last frame: the seek index, or `DEND`.
    End,
    Done,
}

/// What one parser step found.
enum Event {
    /// More input is needed (and more may come).
    NeedData,
    /// A unit was consumed; no frame yet.
    Progress,
    /// A frame was decoded into the output buffer.
    Frame,
    /// The stream ended properly.
    End,
}

/// The chunk-by-chunk state machine shared by both decoders.
#[derive(Clone, Debug)]
struct Parser {
    stage: Stage,
    /// Absolute stream offset of the next unconsumed byte.
    offset: usize,
    limits: Limits,
    header: Option<Header>,
    frames: Option<FrameDecoder>,
    /// The stream's format version (0 until read).
    version: u16,
    /// The group being read (its chunk, checksum checked, stays at the front of the
    /// input until its last frame is decoded).
    group: Option<GroupCursor>,
    /// Stream offsets of the segments' first groups, as read (front to back).
    key_offsets: Vec<u64>,
    /// False after a seek: `key_offsets` then misses segments, and the seek index is
    /// not compared with it.
    from_start: bool,
    /// Where the seek index started, once read.
    index_at: Option<u64>,
    /// Stream offset of the first byte after `CONN`.
    frames_at: usize,
    /// The container's faces, for a stream of external connectivity (until `CONN`).
    external: Option<Connectivity>,
}

impl Parser {
    fn new(options: &DecodeOptions, external: Option<Connectivity>) -> Self {
        Parser {
            external,
            stage: Stage::Preamble,
            offset: 0,
            limits: options.limits,
            header: None,
            frames: None,
            version: 0,
            group: None,
            key_offsets: Vec::new(),
            from_start: true,
            index_at: None,
            frames_at: 0,
        }
    }

    /// The largest payload the next chunk may have.
    fn max_payload(&self) -> u64 {
        match self.stage {
            // a group of one frame holds its first frame and count (at most 10 bytes
            // each), its length and the frame
            Stage::Frames => {
                (frame_group::MAX_GROUP_BYTES as u64).max(3 * 10 + self.max_frame_payload())
            }
            // the seek index: a count and an offset per segment
            Stage::End => match &self.header {
                Some(h) => 10 * (1 + u64::from(h.segment_count())),
                None => 0,
            },
            _ => self.max_frame_payload(),
        }
    }

    /// The largest payload the next chunk may have, or while frames are read the
    /// largest frame.
    fn max_frame_payload(&self) -> u64 {
        let h = self.header.as_ref();
        match (self.stage, h) {
            (Stage::Head, _) => 1 << 10,
            (Stage::Conn, Some(h)) => {
                // a varint of a face size or corner delta takes at most 10 bytes
                10 * (u64::from(h.face_count) + u64::from(h.corner_count))
                    + match h.connectivity {
                        ConnectivityCoding::Simple => 0,
                        ConnectivityCoding::Degree => 64,
                        ConnectivityCoding::External => 4,
                    }
            }
            (Stage::Frames, Some(h)) => match h.coding {
                Coding::Raw => 12 * u64::from(h.vertex_count),
                // per residual: a 16-bit symbol, a sign, and a Rice code of at most
                // 24 + 32 + 24 bits, so 97 bits; rounded up to 13 bytes
                Coding::Predictive => 5 + 39 * u64::from(h.vertex_count) + 16,
                // mode, distance, three tables of varints, states and word count; per
                // residual at most one rANS word and 4 bytes of raw bits (spec/grid.md 5)
                Coding::Grid => {
                    1 + 10 + 3 * (10 + 48 * 10) + 12 + 10 + 18 * u64::from(h.vertex_count)
                }
            },
            _ => 0,
        }
    }

    /// Consumes at most one unit from the front of `data` (which starts at
    /// `self.offset`); returns what it found and how many bytes it consumed. `at_end`
    /// says no more input will follow `data`. `out` receives a frame (`None` before the
    /// header is known).
    fn step(
        &mut self,
        data: &[u8],
        at_end: bool,
        out: Option<&mut [f32]>,
    ) -> Result<(Event, usize), DecodeError> {
        // an ancillary chunk between two chunks after HEAD is checked and skipped
        let between = matches!(self.stage, Stage::Conn | Stage::End)
            || (self.stage == Stage::Frames && self.group.is_none());
        if between && data.len() >= 4 && chunk::is_ancillary([data[0], data[1], data[2], data[3]]) {
            let kind = [data[0], data[1], data[2], data[3]];
            let Some((_, used)) =
                take_chunk(data, self.offset, kind, chunk::MAX_ANCILLARY as u64, at_end)?
            else {
                return Ok((Event::NeedData, 0));
            };
            self.offset += used;
            return Ok((Event::Progress, used));
        }
        match self.stage {
            Stage::Preamble => self.preamble(data, at_end),
            Stage::Frames => self.group_step(data, at_end, out),
            Stage::End => self.end_step(data, at_end),
            Stage::Done => {
                if data.is_empty() {
                    Ok((Event::End, 0))
                } else {
                    Err(DecodeError::Format {
                        what: "data after DEND".into(),
                        offset: self.offset,
                    })
                }
            }
            stage => {
                let kind = match stage {
                    Stage::Head => chunk::HEAD,
                    _ => chunk::CONN,
                };
                let Some((c, used)) =
                    take_chunk(data, self.offset, kind, self.max_payload(), at_end)?
                else {
                    return Ok((Event::NeedData, 0));
                };
                let event = self.on_chunk(&c)?;
                self.offset += used;
                Ok((event, used))
            }
        }
    }

    /// [`Parser::step`] while frames are read: decodes the next frame of the group at
    /// the front of `data` (reading the group's chunk first if none is open; a key
    /// frame's group starts a segment), and consumes the chunk with its last frame.
    fn group_step(
        &mut self,
        data: &[u8],
        at_end: bool,
        out: Option<&mut [f32]>,
    ) -> Result<(Event, usize), DecodeError> {
        let (max_frame, max_group) = (self.max_frame_payload(), self.max_payload());
        let (Some(fd), Some(out)) = (self.frames.as_mut(), out) else {
            return Err(DecodeError::Usage("no output buffer for a frame".into()));
        };
        let payload_offset = self.offset + 8;
        let group = match self.group.as_mut() {
            Some(g) => g,
            None => {
                let Some((c, used)) =
                    take_chunk(data, self.offset, chunk::FGRP, max_group, at_end)?
                else {
                    return Ok((Event::NeedData, 0));
                };
                let (h, f) = (&fd.header, fd.frames_decoded);
                // frames before the next key frame (or the end)
                let next_key = match h.keyframe_interval {
                    0 => h.frame_count,
                    k => h.key_frame_before(f).saturating_add(k).min(h.frame_count),
                };
                let cursor = GroupCursor::open(
                    c.payload,
                    c.payload_offset(),
                    used,
                    Some(u64::from(f)),
                    u64::from(next_key - f),
                )?;
                if h.is_key_frame(f) {
                    if self
                        .key_offsets
                        .last()
                        .is_none_or(|&o| o < self.offset as u64)
                    {
                        self.key_offsets.push(self.offset as u64);
                    }
                    fd.start_segment();
                }
                self.group.insert(cursor)
            }
        };
        // the group's chunk is still at the front of `data`, checked
        let Some(payload) = data.get(8..group.chunk_bytes - 4) else {
            return Err(DecodeError::Usage("a frame group went missing".into()));
        };
        // (the cursor moves on only once the frame has decoded: after an error, the
        // parser stays where it was, as it does before a FRAM chunk)
        let mut next = *group;
        let (start, len) = next.next_frame(payload, payload_offset, max_frame)?;
        let frame = FramePayload {
            bytes: &payload[start..start + len],
            offset: payload_offset + start,
        };
        fd.decode_frame(frame, out)?;
        *group = next;
        let mut used = 0;
        if group.done() {
            used = group.chunk_bytes;
            self.group = None;
            self.offset += used;
            if fd.frames_decoded == fd.header.frame_count {
                self.stage = Stage::End;
            }
        }
        Ok((Event::Frame, used))
    }

    /// [`Parser::step`] after the last frame: the seek index (checked against the
    /// segments read), then `DEND`, whose payload names the index's offset.
    fn end_step(&mut self, data: &[u8], at_end: bool) -> Result<(Event, usize), DecodeError> {
        let kind = if data.len() >= 4 && data[..4] == chunk::SIDX && self.index_at.is_none() {
            chunk::SIDX
        } else {
            chunk::DEND
        };
        let Some((c, used)) = take_chunk(data, self.offset, kind, self.max_payload(), at_end)?
        else {
            return Ok((Event::NeedData, 0));
        };
        let Some(h) = self.header.as_ref() else {
            return Err(DecodeError::Usage("no header".into()));
        };
        if kind == chunk::SIDX {
            let offsets = index::read(
                c.payload,
                c.payload_offset(),
                h.segment_count(),
                c.offset as u64,
            )?;
            if self.from_start && offsets != self.key_offsets {
                return Err(DecodeError::Format {
                    what: "the seek index does not match the stream's segments".into(),
                    offset: c.payload_offset(),
                });
            }
            self.index_at = Some(c.offset as u64);
            self.offset += used;
            return Ok((Event::Progress, used));
        }
        let named = match c.payload.len() {
            0 => None,
            8 => {
                let mut b = [0u8; 8];
                b.copy_from_slice(c.payload);
                Some(u64::from_le_bytes(b))
            }
            n => {
                return Err(DecodeError::Format {
                    what: format!("DEND holds {n} bytes (0, or 8 with a seek index)"),
                    offset: c.payload_offset(),
                })
            }
        };
        // (after a seek the index may lie before where reading began)
        if named != self.index_at && (self.from_start || named.is_none()) {
            return Err(DecodeError::Format {
                what: match named {
                    Some(o) => format!("DEND names a seek index at byte {o}, which is not there"),
                    None => "DEND does not name the seek index before it".into(),
                },
                offset: c.payload_offset(),
            });
        }
        self.stage = Stage::Done;
        self.offset += used;
        Ok((Event::End, used))
    }

    fn preamble(&mut self, data: &[u8], at_end: bool) -> Result<(Event, usize), DecodeError> {
        let n = data.len().min(SIGNATURE.len());
        if data[..n] != SIGNATURE[..n] {
            return Err(DecodeError::NotDynmesh);
        }
        if data.len() < PREAMBLE {
            if at_end {
                return Err(DecodeError::Truncated {
                    what: if data.len() < SIGNATURE.len() {
                        "the signature"
                    } else {
                        "the format version"
                    },
                    offset: self.offset + data.len(),
                });
            }
            return Ok((Event::NeedData, 0));
        }
        let version = u16::from_le_bytes([data[SIGNATURE.len()], data[SIGNATURE.len() + 1]]);
        // the same major version, a minor version this decoder knows
        if version >> 8 != FORMAT_VERSION >> 8 || version > FORMAT_VERSION {
            return Err(DecodeError::UnsupportedVersion {
                found: version,
                max: FORMAT_VERSION,
            });
        }
        self.version = version;
        self.stage = Stage::Head;
        self.offset += PREAMBLE;
        Ok((Event::Progress, PREAMBLE))
    }

    fn on_chunk(&mut self, c: &Chunk<'_>) -> Result<Event, DecodeError> {
        match self.stage {
            Stage::Head => {
                let header = Header::read(c.payload, c.payload_offset())?;
                if header.version() > self.version {
                    // the field that needs the later version
                    let (field, value, at) = if header.coding == Coding::Grid {
                        ("coding", header.coding as u8, 16)
                    } else {
                        ("conn_coding", header.connectivity as u8, 18)
                    };
                    return Err(DecodeError::Format {
                        what: format!(
                            "{field} {value} needs format {}, the stream says {}",
                            crate::format::version_name(header.version()),
                            crate::format::version_name(self.version)
                        ),
                        offset: c.payload_offset() + at,
                    });
                }
                let limits = self.limits;
                check_limit(
                    "vertex_count",
                    header.vertex_count.into(),
                    limits.max_vertices,
                )?;
                check_limit("frame_count", header.frame_count.into(), limits.max_frames)?;
                check_limit("face_count", header.face_count.into(), limits.max_faces)?;
                check_limit(
                    "corner_count",
                    header.corner_count.into(),
                    limits.max_corners,
                )?;
                // the frames kept for long-term references, beyond the previous one
                check_limit(
                    "bytes of kept reference frames",
                    (u64::from(header.reference_window) - 1)
                        .saturating_mul(u64::from(header.vertex_count))
                        .saturating_mul(24),
                    limits.max_reference_bytes,
                )?;
                self.header = Some(header);
                self.stage = Stage::Conn;
                Ok(Event::Progress)
            }
            Stage::Conn => {
                let Some(header) = self.header.clone() else {
                    return Err(DecodeError::Usage("CONN before HEAD".into()));
                };
                let (p, o) = (c.payload, c.payload_offset());
                let (f, k, n) = (header.face_count, header.corner_count, header.vertex_count);
                let external = self.external.take();
                let connectivity =
                    connectivity::read(header.connectivity, p, o, (f, k, n), external)?;
                let v = header.vertex_count as usize;
                let (traversal, grid) = match header.coding {
                    Coding::Raw => (None, None),
                    Coding::Predictive => (Some(Arc::new(Traversal::new(&connectivity, v))), None),
                    Coding::Grid => {
                        let t = Traversal::new(&connectivity, v);
                        (None, Some(Arc::new(Stencil::new(&t))))
                    }
                };
                self.frames = Some(FrameDecoder::new(
                    header,
                    connectivity,
                    traversal,
                    grid.map(Some),
                ));
                self.stage = Stage::Frames;
                self.frames_at = self.offset + c.payload.len() + chunk::OVERHEAD;
                Ok(Event::Progress)
            }
            _ => Err(DecodeError::Usage("no chunk expected here".into())),
        }
    }

    /// Moves to the key frame `key`, whose segment's first group starts at stream
    /// offset `offset` (the caller has checked it is a frame group of the stream).
    fn restart_at(&mut self, offset: usize, key: u32) {
        self.stage = Stage::Frames;
        self.offset = offset;
        self.group = None;
        self.from_start = false;
        self.index_at = None;
        if let Some(fd) = self.frames.as_mut() {
            fd.frames_decoded = key;
            fd.segment_start = key;
        }
    }

    /// True once frames can be decoded (header and connectivity read).
    fn ready(&self) -> bool {
        self.frames.is_some()
    }

    /// True when a frame chunk is expected next (not the end).
    fn wants_frame(&self) -> bool {
        self.stage == Stage::Frames
    }
}

/// Extracts the next chunk of `kind` from the front of `data` (at stream offset
/// `offset`), verifying its length bound and CRC; `None` when more data is needed.
fn take_chunk<'a>(
    data: &'a [u8],
    offset: usize,
    kind: [u8; 4],
    max_payload: u64,
    at_end: bool,
) -> Result<Option<(Chunk<'a>, usize)>, DecodeError> {
    let what = match kind {
        chunk::HEAD => "the HEAD chunk",
        chunk::CONN => "the CONN chunk",
        chunk::FGRP => "an FGRP chunk",
        chunk::SIDX => "the SIDX chunk",
        chunk::DEND => "the DEND chunk",
        _ => "an ancillary chunk",
    };
    let need_more = |have: usize| {
        if at_end {
            Err(DecodeError::Truncated {
                what,
                offset: offset + have,
            })
        } else {
            Ok(None)
        }
    };
    if data.len() >= 4 && data[..4] != kind {
        let mut found = [0u8; 4];
        found.copy_from_slice(&data[..4]);
        return Err(DecodeError::Format {
            what: format!(
                "expected chunk {}, found {}",
                chunk::kind_name(kind),
                chunk::kind_name(found)
            ),
            offset,
        });
    }
    if data.len() < 8 {
        return need_more(data.len());
    }
    let len = u32::from_le_bytes([data[4], data[5], data[6], data[7]]);
    if u64::from(len) > max_payload {
        return Err(DecodeError::Format {
            what: format!(
                "chunk {} claims {len} bytes; at most {max_payload} are possible here",
                chunk::kind_name(kind)
            ),
            offset,
        });
    }
    let total = chunk::OVERHEAD + len as usize;
    if data.len() < total {
        return need_more(data.len());
    }
    let mut r = ByteReader::new(&data[..total], offset, what);
    let c = read_chunk(&mut r)?;
    Ok(Some((c, total)))
}

fn check_limit(what: &'static str, value: u64, limit: u64) -> Result<(), DecodeError> {
    if value > limit {
        return Err(DecodeError::LimitExceeded { what, value, limit });
    }
    Ok(())
}

/// Decodes a stream held in memory, frame by frame, holding two frames of state
/// (`O(V)`; with long-term references the header's
/// `reference_window` frames, capped by [`Limits::max_reference_bytes`]).
///
/// [`Decoder::new`] reads everything up to the first frame; a stream cut short later
/// still yields every complete frame before the cut, then a truncation error.
///
/// ```
/// # use dynmesh::*;
/// let c = Connectivity::from_triangles(&[[0, 1, 2]]);
/// let seq = Sequence::new(3, c, vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]).unwrap();
/// let bytes = encode(&seq, &EncodeOptions::default()).unwrap();
/// let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
/// let mut frame = vec![0.0f32; dec.frame_len()];
/// while dec.next_frame_into(&mut frame).unwrap() {
///     // use the frame
/// }
/// ```
#[derive(Clone, Debug)]
pub struct Decoder<'a> {
    data: &'a [u8],
    pos: usize,
    parser: Parser,
    /// a copy of the header, so that it can be handed out without an `Option`
    header: Header,
    /// what [`Decoder::connectivity`] would return if the parser had none (it always
    /// has one after [`Decoder::new`]; this keeps the accessor free of panics)
    no_faces: Connectivity,
    /// Where each segment starts, found once (from the seek index, or by skipping from
    /// chunk to chunk through the whole stream) for every later seek.
    segments: std::sync::OnceLock<Vec<u64>>,
}

impl<'a> Decoder<'a> {
    /// Reads the signature, version, `HEAD` and `CONN` chunks and prepares to decode
    /// frames.
    pub fn new(bytes: &'a [u8], options: &DecodeOptions) -> Result<Self, DecodeError> {
        Self::open(bytes, options, None)
    }

    /// [`Decoder::new`] for a stream whose faces its container holds (external
    /// connectivity, spec section 4.3): `faces` are the container's, which must be the
    /// faces the stream was encoded with (the stream's checksum tells). A stream that
    /// holds its own faces ignores them.
    pub fn with_connectivity(
        bytes: &'a [u8],
        options: &DecodeOptions,
        faces: Connectivity,
    ) -> Result<Self, DecodeError> {
        Self::open(bytes, options, Some(faces))
    }

    fn open(
        bytes: &'a [u8],
        options: &DecodeOptions,
        external: Option<Connectivity>,
    ) -> Result<Self, DecodeError> {
        let mut parser = Parser::new(options, external);
        let mut pos = 0;
        while !parser.ready() {
            let (_, used) = parser.step(&bytes[pos..], true, None)?;
            pos += used;
        }
        let header = match &parser.frames {
            Some(f) => f.header.clone(),
            None => return Err(DecodeError::Usage("no header".into())),
        };
        Ok(Decoder::at(bytes, pos, parser, header))
    }

    /// A decoder of a grid stream's entropy stage alone, ready once `HEAD` is read: it
    /// skips nothing but waits for nothing, since the entropy stage needs only the
    /// vertex count, while another copy decodes the connectivity and builds the
    /// stencil, which reconstruction needs ([`parallel::decode_with_early_start`]).
    /// `None` for a stream of another coding.
    fn open_entropy_only(
        bytes: &'a [u8],
        options: &DecodeOptions,
    ) -> Result<Option<Self>, DecodeError> {
        let mut parser = Parser::new(options, None);
        let mut pos = 0;
        while matches!(parser.stage, Stage::Preamble | Stage::Head) {
            let (_, used) = parser.step(&bytes[pos..], true, None)?;
            pos += used;
        }
        let Some(header) = parser.header.clone().filter(|h| h.coding == Coding::Grid) else {
            return Ok(None);
        };
        let mut frames = FrameDecoder::new(header.clone(), Connectivity::new(), None, Some(None));
        frames.defer_reconstruction = true;
        parser.frames = Some(frames);
        Ok(Some(Decoder::at(bytes, pos, parser, header)))
    }

    /// A decoder of `bytes` whose `parser` has read up to `pos`.
    fn at(bytes: &'a [u8], pos: usize, parser: Parser, header: Header) -> Self {
        Decoder {
            data: bytes,
            pos,
            parser,
            header,
            no_faces: Connectivity::new(),
            segments: std::sync::OnceLock::new(),
        }
    }

    /// The stream's header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The faces.
    pub fn connectivity(&self) -> &Connectivity {
        self.parser
            .frames
            .as_ref()
            .map_or(&self.no_faces, |f| &f.connectivity)
    }

    /// Floats per frame: `vertex_count * 3`.
    pub fn frame_len(&self) -> usize {
        self.header.vertex_count as usize * 3
    }

    /// Frames decoded so far.
    pub fn frames_decoded(&self) -> usize {
        self.parser
            .frames
            .as_ref()
            .map_or(0, |f| f.frames_decoded as usize)
    }

    /// The predictor of the frame decoded last (None for raw streams).
    pub fn last_predictor(&self) -> Option<Predictor> {
        self.parser.frames.as_ref().and_then(|f| f.last_predictor)
    }

    /// How many frames back the last decoded frame predicted from: 1 for the previous
    /// frame (and for frame 0, which predicts spatially), more with a long-term
    /// reference; `None` before the first frame and for lossless
    /// streams.
    pub fn last_reference(&self) -> Option<usize> {
        self.parser.frames.as_ref().and_then(|f| f.last_reference)
    }

    /// Bytes of input not consumed yet.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    /// Goes to frame `frame`: the next [`Decoder::next_frame_into`] returns it. Decodes
    /// from the key frame at or before it (spec section 7.5), found through the seek
    /// index when the stream has one and else by skipping from chunk to chunk; a seek
    /// forward within the segment being decoded just decodes on. The frames are the
    /// same bits as when decoded front to back.
    pub fn seek(&mut self, frame: usize) -> Result<(), DecodeError> {
        let h = &self.header;
        let frames = h.frame_count as usize;
        if frame >= frames {
            return Err(DecodeError::Usage(format!(
                "cannot seek to frame {frame}: the stream has {frames} frames"
            )));
        }
        let target = frame as u32;
        let key = h.key_frame_before(target);
        let at = self.frames_decoded();
        let in_segment = at <= frame
            && at < frames
            && h.key_frame_before(at as u32) == key
            && self.parser.stage == Stage::Frames;
        if !in_segment {
            let offset = self.segment_offset(key)?;
            self.parser.restart_at(offset, key);
            self.pos = offset;
        }
        let mut scratch = vec![0.0f32; self.frame_len()];
        while self.frames_decoded() < frame {
            if !self.next_frame_into(&mut scratch)? {
                return Err(DecodeError::Usage(
                    "the stream ended before the frame".into(),
                ));
            }
        }
        Ok(())
    }

    /// Stream offset of the first frame group of the segment starting at key frame
    /// `key`.
    fn segment_offset(&self, key: u32) -> Result<usize, DecodeError> {
        let segment = match self.header.keyframe_interval {
            0 => 0,
            k => (key / k) as usize,
        };
        if let Some(&o) = self.segment_offsets().and_then(|s| s.get(segment)) {
            return Ok(o as usize);
        }
        // (a stream cut short: its segments up to the one sought)
        self.scan_segments(Some(segment))?
            .get(segment)
            .map(|&o| o as usize)
            .ok_or(DecodeError::Truncated {
                what: "the frames before the key frame sought",
                offset: self.data.len(),
            })
    }

    /// Every segment's start, from the seek index or a scan of the whole stream (`None`
    /// where neither gives them all, as in a stream cut short); found once.
    fn segment_offsets(&self) -> Option<&[u64]> {
        if let Some(s) = self.segments.get() {
            return Some(s);
        }
        let found = self
            .index()
            .or_else(|| self.scan_segments(None).ok())
            .filter(|s| s.len() == self.header.segment_count() as usize)?;
        Some(self.segments.get_or_init(|| found))
    }

    /// The seek index, when the stream ends with one that points at frame groups (its
    /// CRC checked; that each group starts its segment is checked as it is decoded).
    fn index(&self) -> Option<Vec<u64>> {
        let d = self.data;
        let end = d.len().checked_sub(chunk::OVERHEAD + 8)?;
        let mut r = ByteReader::new(&d[end..], end, "DEND");
        let dend = read_chunk(&mut r).ok()?;
        if dend.kind != chunk::DEND || dend.payload.len() != 8 {
            return None;
        }
        let mut b = [0u8; 8];
        b.copy_from_slice(dend.payload);
        let at = usize::try_from(u64::from_le_bytes(b)).ok()?;
        let mut r = ByteReader::new(d.get(at..end)?, at, "SIDX");
        let c = read_chunk(&mut r).ok()?;
        if c.kind != chunk::SIDX {
            return None;
        }
        let offsets = index::read(
            c.payload,
            c.payload_offset(),
            self.header.segment_count(),
            at as u64,
        )
        .ok()?;
        let groups = offsets.iter().all(|&o| {
            let o = o as usize;
            o >= self.parser.frames_at && d.get(o..o + 4) == Some(&chunk::FGRP[..])
        });
        groups.then_some(offsets)
    }

    /// The offsets of the segments' first groups, found by skipping from chunk to chunk
    /// after `CONN` (reading only each group's first frame and count), up to segment
    /// `until` when given.
    fn scan_segments(&self, until: Option<usize>) -> Result<Vec<u64>, DecodeError> {
        let h = &self.header;
        let mut out = Vec::new();
        let mut at = self.parser.frames_at;
        let mut frame = 0u64;
        while frame < u64::from(h.frame_count) && until.is_none_or(|u| out.len() <= u) {
            let d = self.data.get(at..).unwrap_or_default();
            if d.len() < 8 {
                return Err(DecodeError::Truncated {
                    what: "a chunk's framing",
                    offset: self.data.len(),
                });
            }
            let len = u32::from_le_bytes([d[4], d[5], d[6], d[7]]) as usize;
            let total = chunk::OVERHEAD + len;
            if d.len() < total {
                return Err(DecodeError::Truncated {
                    what: "a chunk",
                    offset: self.data.len(),
                });
            }
            if d[..4] == chunk::FGRP {
                let mut r = ByteReader::new(&d[8..8 + len], at + 8, "an FGRP chunk");
                let (first, count) = (r.varint()?, r.varint()?);
                if first != frame || count == 0 {
                    return Err(DecodeError::Format {
                        what: format!(
                            "frame group starts at frame {first}; frame {frame} expected"
                        ),
                        offset: at + 8,
                    });
                }
                if h.is_key_frame(first as u32) {
                    out.push(at as u64);
                }
                frame += count;
            } else if !chunk::is_ancillary([d[0], d[1], d[2], d[3]]) {
                return Err(DecodeError::Format {
                    what: format!(
                        "expected chunk FGRP, found {}",
                        chunk::kind_name([d[0], d[1], d[2], d[3]])
                    ),
                    offset: at,
                });
            }
            at += total;
        }
        Ok(out)
    }

    /// Decodes the next frame into `out` (`frame_len()` floats) and returns `true`, or
    /// returns `false` when every frame has been decoded and the stream ended properly
    /// (the `DEND` chunk, and nothing after it).
    pub fn next_frame_into(&mut self, out: &mut [f32]) -> Result<bool, DecodeError> {
        if out.len() != self.frame_len() {
            return Err(DecodeError::Usage(format!(
                "output buffer holds {} floats; a frame needs {}",
                out.len(),
                self.frame_len()
            )));
        }
        loop {
            let (event, used) = self
                .parser
                .step(&self.data[self.pos..], true, Some(&mut *out))?;
            self.pos += used;
            match event {
                Event::Frame => return Ok(true),
                Event::End => {
                    // nothing may follow DEND
                    self.parser.step(&self.data[self.pos..], true, None)?;
                    return Ok(false);
                }
                Event::Progress => {}
                Event::NeedData => {
                    return Err(DecodeError::Truncated {
                        what: "the stream",
                        offset: self.data.len(),
                    })
                }
            }
        }
    }
}

/// What [`StreamDecoder::poll`] has for the caller.
#[derive(Debug, PartialEq)]
pub enum Poll<'a> {
    /// The next frame, `vertex_count * 3` floats.
    Frame(&'a [f32]),
    /// Nothing yet: push more bytes (or call [`StreamDecoder::finish_input`]).
    NeedMoreData,
    /// The stream ended properly; no more frames.
    End,
}

/// A push decoder: bytes arrive in pieces of any size ([`StreamDecoder::push`]), frames
/// come out as soon as their chunk is complete ([`StreamDecoder::poll`]). It gives the
/// same frames and errors as [`Decoder`] on the same bytes, however they are split.
///
/// It buffers at most one chunk plus what was pushed beyond it, and a chunk may not
/// claim more bytes than its contents can need.
///
/// ```
/// # use dynmesh::*;
/// # let c = Connectivity::from_triangles(&[[0, 1, 2]]);
/// # let seq = Sequence::new(3, c, vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]).unwrap();
/// # let bytes = encode(&seq, &EncodeOptions::default()).unwrap();
/// let mut dec = StreamDecoder::new(&DecodeOptions::default());
/// let mut frames = 0;
/// for piece in bytes.chunks(7) {
///     dec.push(piece);
///     while let Poll::Frame(_frame) = dec.poll().unwrap() {
///         frames += 1;
///     }
/// }
/// dec.finish_input();
/// assert_eq!(dec.poll().unwrap(), Poll::End);
/// assert_eq!(frames, 1);
/// ```
#[derive(Debug)]
pub struct StreamDecoder {
    buf: Vec<u8>,
    start: usize,
    at_end: bool,
    frame: Vec<f32>,
    parser: Parser,
    failed: Option<DecodeError>,
}

impl StreamDecoder {
    /// A decoder waiting for its first bytes.
    pub fn new(options: &DecodeOptions) -> Self {
        Self::open(options, None)
    }

    /// [`StreamDecoder::new`] for a stream whose faces its container holds (see
    /// [`Decoder::with_connectivity`]).
    pub fn with_connectivity(options: &DecodeOptions, faces: Connectivity) -> Self {
        Self::open(options, Some(faces))
    }

    fn open(options: &DecodeOptions, external: Option<Connectivity>) -> Self {
        StreamDecoder {
            buf: Vec::new(),
            start: 0,
            at_end: false,
            frame: Vec::new(),
            parser: Parser::new(options, external),
            failed: None,
        }
    }

    /// Appends input.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 && self.start * 2 >= self.buf.len() {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// Declares that no more input will come: a stream that is not complete is then a
    /// truncation error.
    pub fn finish_input(&mut self) {
        self.at_end = true;
    }

    /// The header, once it has arrived (with the connectivity).
    pub fn header(&self) -> Option<&Header> {
        self.parser.frames.as_ref().map(|f| &f.header)
    }

    /// The faces, once they have arrived.
    pub fn connectivity(&self) -> Option<&Connectivity> {
        self.parser.frames.as_ref().map(|f| &f.connectivity)
    }

    /// Frames decoded so far.
    pub fn frames_decoded(&self) -> usize {
        self.parser
            .frames
            .as_ref()
            .map_or(0, |f| f.frames_decoded as usize)
    }

    /// Decodes as far as the input allows: the next frame, a request for more data,
    /// or the end. After an error every later call returns the same error.
    pub fn poll(&mut self) -> Result<Poll<'_>, DecodeError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        loop {
            if self.parser.ready() && self.frame.is_empty() {
                let n = self.parser.frames.as_ref().map_or(0, |f| f.frame_len());
                self.frame = vec![0.0; n];
            }
            let out = if self.parser.wants_frame() {
                Some(self.frame.as_mut_slice())
            } else {
                None
            };
            let step = self.parser.step(&self.buf[self.start..], self.at_end, out);
            let (event, used) = match step {
                Ok(s) => s,
                Err(e) => {
                    self.failed = Some(e.clone());
                    return Err(e);
                }
            };
            self.start += used;
            match event {
                Event::Progress => {}
                Event::Frame => return Ok(Poll::Frame(&self.frame)),
                Event::NeedData => return Ok(Poll::NeedMoreData),
                Event::End => {
                    // nothing may follow DEND
                    if let Err(e) = self.parser.step(&self.buf[self.start..], true, None) {
                        self.failed = Some(e.clone());
                        return Err(e);
                    }
                    return Ok(Poll::End);
                }
            }
        }
    }
}

/// Decodes a whole stream into a [`Sequence`]. The output size is checked against
/// `options.limits.max_output_bytes`, and against what the bytes can hold, first.
pub fn decode(bytes: &[u8], options: &DecodeOptions) -> Result<Sequence, DecodeError> {
    decode_stream(bytes, options, None)
}

/// [`decode`] for a stream whose faces its container holds (external connectivity,
/// spec section 4.3): `faces` must be those the stream was encoded with.
pub fn decode_with_connectivity(
    bytes: &[u8],
    options: &DecodeOptions,
    faces: Connectivity,
) -> Result<Sequence, DecodeError> {
    decode_stream(bytes, options, Some(faces))
}

/// [`decode`] into `out` instead of a new [`Sequence`]: every frame, one after the
/// other (`vertex_count * 3` floats each, `x y z` per vertex), on the threads of
/// `options`, with the same checks and the same floats; returns the header (the faces
/// are [`Decoder::connectivity`]'s). `out` is resized to the frames' length only when
/// it differs, so decoding clip after clip into one buffer allocates nothing and
/// touches no fresh memory (on several threads that is most of what a new output
/// costs: the first write to each of its pages). On an error `out` holds what was
/// decoded so far.
pub fn decode_into(
    bytes: &[u8],
    options: &DecodeOptions,
    out: &mut Vec<f32>,
) -> Result<Header, DecodeError> {
    let dec = open_and_decode(bytes, options, None, out)?;
    Ok(dec.header().clone())
}

/// Opens `bytes` and decodes every frame into `positions` (sized by
/// [`size_output`]) on `options`' threads; returns the decoder, after the stream's end.
fn open_and_decode<'a>(
    bytes: &'a [u8],
    options: &DecodeOptions,
    external: Option<Connectivity>,
    positions: &mut Vec<f32>,
) -> Result<Decoder<'a>, DecodeError> {
    if let Some(dec) = early_start(bytes, options, &external, positions) {
        return Ok(dec);
    }
    let mut dec = Decoder::open(bytes, options, external)?;
    decode_frames(&mut dec, bytes, options, positions)?;
    Ok(dec)
}

/// The threads `options` asks for (0: as many as the machine has).
fn thread_count(options: &DecodeOptions) -> usize {
    match options.threads {
        0 => std::thread::available_parallelism().map_or(1, |t| t.get()),
        t => t,
    }
}

/// Whether a second thread is used: always where asked for, and else only where it
/// pays.
fn second_thread_pays(options: &DecodeOptions, h: &Header) -> bool {
    options.threads >= 2
        || u64::from(h.vertex_count) * u64::from(h.frame_count) >= PIPELINE_MIN_VERTEX_FRAMES
}

/// [`parallel::decode_with_early_start`] where it applies: a grid stream of two segments
/// or more with a seek index, on two threads or more where a second thread pays. `None`
/// where it does not apply, and on any error: the caller then decodes the usual way,
/// which gives the same frames, or the error front-to-back decoding meets.
fn early_start<'a>(
    bytes: &'a [u8],
    options: &DecodeOptions,
    external: &Option<Connectivity>,
    positions: &mut Vec<f32>,
) -> Option<Decoder<'a>> {
    let threads = thread_count(options);
    if threads < 2 {
        return None;
    }
    let head = Decoder::open_entropy_only(bytes, options).ok()??;
    let h = head.header();
    if h.segment_count() < 2 || !second_thread_pays(options, h) {
        return None;
    }
    size_output(h, head.remaining(), bytes.len(), options, positions).ok()?;
    let (options, external) = (*options, external.clone());
    let open: parallel::Opener<'a> = Box::new(move || Decoder::open(bytes, &options, external));
    parallel::decode_with_early_start(head, open, positions, threads).ok()
}

/// Checks the output's size, against the limits and against what the `remaining`
/// bytes of the stream (of `stream_len`) can hold, and sizes `positions` for it (only
/// when its length differs); returns the length.
fn size_output(
    h: &Header,
    remaining: usize,
    stream_len: usize,
    options: &DecodeOptions,
    positions: &mut Vec<f32>,
) -> Result<usize, DecodeError> {
    let total = u64::from(h.vertex_count) * u64::from(h.frame_count) * 12;
    check_limit("decoded bytes", total, options.limits.max_output_bytes)?;
    // the frames must fit the bytes left, or the output is not allocated
    let min_frame = match h.coding {
        Coding::Raw => 12 * u64::from(h.vertex_count),
        // mode, three states, a word count
        Coding::Grid => 14,
        Coding::Predictive => match h.residual_coding {
            ResidualCoding::V1 => MIN_V1_FRAME,
            ResidualCoding::RansTemporal => 2 + crate::entropy::STATE_BYTES as u64,
        },
    };
    // each frame its length and payload, each segment a group's framing, first frame
    // and count, then DEND
    let needed = (min_frame + 1)
        .saturating_mul(h.frame_count.into())
        .saturating_add((chunk::OVERHEAD as u64 + 2).saturating_mul(h.segment_count().into()))
        .saturating_add(chunk::OVERHEAD as u64);
    if needed > remaining as u64 {
        return Err(DecodeError::Truncated {
            what: "the frames the header announces",
            offset: stream_len,
        });
    }
    let n = h.vertex_count as usize * 3;
    let len = n * h.frame_count as usize;
    if positions.len() != len {
        positions.clear();
        positions.resize(len, 0.0);
    }
    Ok(len)
}

/// Sizes `positions` ([`size_output`]) and decodes every frame into it, on `options`'
/// threads; returns the length.
fn decode_frames(
    dec: &mut Decoder<'_>,
    bytes: &[u8],
    options: &DecodeOptions,
    positions: &mut Vec<f32>,
) -> Result<usize, DecodeError> {
    let h = dec.header().clone();
    let len = size_output(&h, dec.remaining(), bytes.len(), options, positions)?;
    let threads = thread_count(options);
    let worth = second_thread_pays(options, &h);
    let segments = h.segment_count() as usize;
    let pipelines = h.coding != Coding::Raw && h.frame_count >= 2;
    // segments in parallel (a thread with no segment left helping another, the two
    // pipelined); on any error or disagreement of the segments the sequential decode
    // below gives the answer (the same frames, and the error front-to-back decoding
    // meets)
    let parallel =
        threads >= 2 && worth && segments >= 2 && decode_segments(dec, positions, threads).is_ok();
    if parallel {
    } else if threads >= 2 && worth && pipelines {
        decode_pipelined(dec, positions)?;
    } else {
        sequential(dec, positions)?;
    }
    Ok(len)
}

fn decode_stream(
    bytes: &[u8],
    options: &DecodeOptions,
    external: Option<Connectivity>,
) -> Result<Sequence, DecodeError> {
    let mut positions = Vec::new();
    let dec = open_and_decode(bytes, options, external, &mut positions)?;
    let h = dec.header().clone();
    let connectivity = dec.connectivity().clone();
    Sequence::with_finite_positions(h.vertex_count as usize, connectivity, positions)
        .map(|s| s.with_timing(h.timing).with_frame_rate(h.frame_rate))
        .map_err(|e| DecodeError::Format {
            what: format!("decoded sequence is invalid: {e}"),
            offset: 0,
        })
}

/// One chunk of a stream, as [`inspect`] lists it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChunkInfo {
    /// The chunk type (`HEAD`, `CONN`, `FGRP`, `SIDX`, `DEND`, or an ancillary one).
    pub kind: String,
    /// Offset of the chunk in the stream.
    pub offset: usize,
    /// Bytes of the chunk, framing included.
    pub bytes: usize,
    /// The bytes each frame in the chunk takes: for an `FGRP` group each frame's length
    /// field and payload (the group's framing, first frame and count aside); empty for
    /// the other chunks.
    pub frame_bytes: Vec<usize>,
}

/// Lists a stream's chunks with their sizes, checking framing and checksums only.
pub fn inspect(bytes: &[u8]) -> Result<(u16, Vec<ChunkInfo>), DecodeError> {
    if !bytes.starts_with(&SIGNATURE) {
        return Err(DecodeError::NotDynmesh);
    }
    let mut r = ByteReader::new(bytes, 0, "the stream");
    r.take(SIGNATURE.len())?;
    let version = r.u16()?;
    let mut out = Vec::new();
    while r.remaining() > 0 {
        let c = read_chunk(&mut r)?;
        let bytes = c.payload.len() + chunk::OVERHEAD;
        let frame_bytes = match c.kind {
            chunk::FGRP => frame_group::frames_in_group(c.payload, c.payload_offset())?
                .into_iter()
                .map(|(field, at, len)| at + len - field)
                .collect(),
            _ => Vec::new(),
        };
        out.push(ChunkInfo {
            kind: c.name(),
            offset: c.offset,
            bytes,
            frame_bytes,
        });
    }
    Ok((version, out))
}
