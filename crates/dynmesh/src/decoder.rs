//! The decoder: the streaming [`Decoder`], the one-shot [`decode`], and [`inspect`].
//!
//! Safe on untrusted input: every count is checked against [`Limits`] and against what
//! the remaining bytes could hold before anything is allocated; every chunk's CRC-32 is
//! verified; no input makes it panic.

use crate::error::DecodeError;
use crate::format::bytes::ByteReader;
use crate::format::chunk::{self, read_chunk, Chunk};
use crate::format::header::{Coding, Header};
use crate::format::{connectivity, BITSTREAM_VERSION, SIGNATURE};
use crate::frame::{self, FrameParams, FrameState};
use crate::limits::Limits;
use crate::predict::Predictor;
use crate::residuals::{self, Histograms};
use crate::sequence::{Connectivity, Sequence};
use crate::traversal::Traversal;

/// Decoder settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DecodeOptions {
    /// Caps on what the stream may make the decoder allocate.
    pub limits: Limits,
}

/// The smallest `FRAM` chunk of a predictive stream: framing, predictor id and three
/// Rice parameters.
const MIN_PREDICTIVE_FRAME: u64 = chunk::OVERHEAD as u64 + 4;

/// Decodes a stream frame by frame, holding two frames of state (`O(V)`).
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
#[derive(Debug)]
pub struct Decoder<'a> {
    reader: ByteReader<'a>,
    header: Header,
    connectivity: Connectivity,
    traversal: Option<Traversal>,
    state: FrameState,
    hist: Histograms,
    residuals: Vec<i32>,
    frames_decoded: u32,
    last_predictor: Option<Predictor>,
    finished: bool,
}

impl<'a> Decoder<'a> {
    /// Reads the signature, version, `HEAD` and `CONN` chunks and prepares to decode
    /// frames.
    pub fn new(bytes: &'a [u8], options: &DecodeOptions) -> Result<Self, DecodeError> {
        let limits = options.limits;
        if !bytes.starts_with(&SIGNATURE) {
            if SIGNATURE.starts_with(bytes) {
                return Err(DecodeError::Truncated {
                    what: "the signature",
                    offset: bytes.len(),
                });
            }
            return Err(DecodeError::NotDynmesh);
        }
        let mut r = ByteReader::new(bytes, 0, "the stream");
        r.take(SIGNATURE.len())?;
        let version = r.u16()?;
        if version == 0 || version > BITSTREAM_VERSION {
            return Err(DecodeError::UnsupportedVersion {
                found: version,
                max: BITSTREAM_VERSION,
            });
        }
        let head = expect_chunk(&mut r, chunk::HEAD)?;
        let header = Header::read(head.payload, head.payload_offset())?;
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
        let conn = expect_chunk(&mut r, chunk::CONN)?;
        let connectivity = connectivity::read(
            conn.payload,
            conn.payload_offset(),
            header.face_count,
            header.corner_count,
            header.vertex_count,
        )?;
        let v = header.vertex_count as usize;
        let traversal = match header.coding {
            Coding::Raw => None,
            Coding::Predictive => Some(Traversal::new(&connectivity, v)),
        };
        Ok(Decoder {
            reader: r,
            state: FrameState::new(if traversal.is_some() { v } else { 0 }),
            header,
            connectivity,
            traversal,
            hist: [[0; 8]; 3],
            residuals: Vec::new(),
            frames_decoded: 0,
            last_predictor: None,
            finished: false,
        })
    }

    /// The stream's header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The faces.
    pub fn connectivity(&self) -> &Connectivity {
        &self.connectivity
    }

    /// Floats per frame: `vertex_count * 3`.
    pub fn frame_len(&self) -> usize {
        self.header.vertex_count as usize * 3
    }

    /// Frames decoded so far.
    pub fn frames_decoded(&self) -> usize {
        self.frames_decoded as usize
    }

    /// The predictor of the frame decoded last (None for raw streams).
    pub fn last_predictor(&self) -> Option<Predictor> {
        self.last_predictor
    }

    /// Decodes the next frame into `out` (`frame_len()` floats) and returns `true`, or
    /// returns `false` when every frame has been decoded and the stream ended properly.
    pub fn next_frame_into(&mut self, out: &mut [f32]) -> Result<bool, DecodeError> {
        if out.len() != self.frame_len() {
            return Err(DecodeError::Usage(format!(
                "output buffer holds {} floats; a frame needs {}",
                out.len(),
                self.frame_len()
            )));
        }
        if self.frames_decoded == self.header.frame_count {
            if !self.finished {
                let end = expect_chunk(&mut self.reader, chunk::DEND)?;
                if !end.payload.is_empty() {
                    return Err(DecodeError::Format {
                        what: "DEND has a payload".into(),
                        offset: end.offset,
                    });
                }
                if self.reader.remaining() != 0 {
                    return Err(DecodeError::Format {
                        what: format!("{} bytes after DEND", self.reader.remaining()),
                        offset: self.reader.offset(),
                    });
                }
                self.finished = true;
            }
            return Ok(false);
        }
        let fram = expect_chunk(&mut self.reader, chunk::FRAM)?;
        match &self.traversal {
            None => self.decode_raw(&fram, out)?,
            Some(_) => self.decode_predictive(&fram, out)?,
        }
        self.frames_decoded += 1;
        Ok(true)
    }

    fn decode_raw(&mut self, fram: &Chunk<'_>, out: &mut [f32]) -> Result<(), DecodeError> {
        if fram.payload.len() != out.len() * 4 {
            return Err(DecodeError::Format {
                what: format!(
                    "raw frame {} holds {} bytes; {} expected",
                    self.frames_decoded,
                    fram.payload.len(),
                    out.len() * 4
                ),
                offset: fram.offset,
            });
        }
        for (o, b) in out.iter_mut().zip(fram.payload.chunks_exact(4)) {
            let x = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            if !x.is_finite() {
                return Err(DecodeError::Format {
                    what: format!(
                        "raw frame {} holds a non-finite coordinate",
                        self.frames_decoded
                    ),
                    offset: fram.offset,
                });
            }
            *o = x;
        }
        Ok(())
    }

    fn decode_predictive(&mut self, fram: &Chunk<'_>, out: &mut [f32]) -> Result<(), DecodeError> {
        let Some(traversal) = &self.traversal else {
            return Err(DecodeError::Usage("not a predictive stream".into()));
        };
        let at = fram.payload_offset();
        let Some((&id, payload)) = fram.payload.split_first() else {
            return Err(DecodeError::Truncated {
                what: "a frame's predictor id",
                offset: at,
            });
        };
        let f = self.frames_decoded;
        let predictor = Predictor::from_id(id).filter(|p| {
            if f == 0 {
                *p == self.header.spatial_predictor
            } else {
                self.header.predictor_set.contains(p)
            }
        });
        let Some(predictor) = predictor else {
            return Err(DecodeError::Format {
                what: format!(
                    "frame {f} names predictor {id}, which the header does not allow here"
                ),
                offset: at,
            });
        };
        self.hist = residuals::decode(
            payload,
            at + 1,
            self.frame_len(),
            &self.hist,
            &mut self.residuals,
        )?;
        let params = FrameParams {
            predictor,
            step: self.header.step,
            origin: self.header.origin.map(f64::from),
        };
        frame::reconstruct_frame(
            &params,
            traversal,
            &self.residuals,
            &self.state.prev,
            &mut self.state.cur,
        );
        for (o, &c) in out.iter_mut().zip(&self.state.cur) {
            let x = c as f32;
            if !x.is_finite() {
                return Err(DecodeError::Format {
                    what: format!("frame {f} decodes to a non-finite coordinate"),
                    offset: at,
                });
            }
            *o = x;
        }
        self.state.advance();
        self.last_predictor = Some(predictor);
        Ok(())
    }
}

fn check_limit(what: &'static str, value: u64, limit: u64) -> Result<(), DecodeError> {
    if value > limit {
        return Err(DecodeError::LimitExceeded { what, value, limit });
    }
    Ok(())
}

fn expect_chunk<'a>(r: &mut ByteReader<'a>, kind: [u8; 4]) -> Result<Chunk<'a>, DecodeError> {
    if r.remaining() == 0 {
        return Err(DecodeError::Truncated {
            what: match kind {
                chunk::HEAD => "the HEAD chunk",
                chunk::CONN => "the CONN chunk",
                chunk::FRAM => "a FRAM chunk",
                _ => "the DEND chunk",
            },
            offset: r.offset(),
        });
    }
    let c = read_chunk(r)?;
    if c.kind != kind {
        return Err(DecodeError::Format {
            what: format!(
                "expected chunk {}, found {}",
                chunk::kind_name(kind),
                c.name()
            ),
            offset: c.offset,
        });
    }
    Ok(c)
}

/// Decodes a whole stream into a [`Sequence`]. The output size is checked against
/// `options.limits.max_output_bytes` first.
pub fn decode(bytes: &[u8], options: &DecodeOptions) -> Result<Sequence, DecodeError> {
    let mut dec = Decoder::new(bytes, options)?;
    let h = dec.header().clone();
    let total = u64::from(h.vertex_count) * u64::from(h.frame_count) * 12;
    check_limit("decoded bytes", total, options.limits.max_output_bytes)?;
    // the frames must fit the bytes left, or the output is not allocated
    let min_frame = match h.coding {
        Coding::Raw => chunk::OVERHEAD as u64 + 12 * u64::from(h.vertex_count),
        Coding::Predictive => MIN_PREDICTIVE_FRAME,
    };
    let needed = min_frame
        .saturating_mul(h.frame_count.into())
        .saturating_add(chunk::OVERHEAD as u64);
    let remaining = dec.reader.remaining() as u64;
    if needed > remaining {
        return Err(DecodeError::Truncated {
            what: "the frames the header announces",
            offset: bytes.len(),
        });
    }
    let n = dec.frame_len();
    let mut positions = vec![0.0f32; n * h.frame_count as usize];
    for f in positions.chunks_exact_mut(n) {
        if !dec.next_frame_into(f)? {
            break;
        }
    }
    let mut tail = vec![0.0f32; n];
    if dec.next_frame_into(&mut tail)? {
        return Err(DecodeError::Usage(
            "more frames than the header says".into(),
        ));
    }
    let connectivity = dec.connectivity.clone();
    Sequence::new(h.vertex_count as usize, connectivity, positions)
        .map(|s| s.with_timing(h.timing))
        .map_err(|e| DecodeError::Format {
            what: format!("decoded sequence is invalid: {e}"),
            offset: 0,
        })
}

/// One chunk of a stream, as [`inspect`] lists it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChunkInfo {
    /// The chunk type (`HEAD`, `CONN`, `FRAM`, `DEND`).
    pub kind: String,
    /// Offset of the chunk in the stream.
    pub offset: usize,
    /// Bytes of the chunk, framing included.
    pub bytes: usize,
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
        out.push(ChunkInfo {
            kind: c.name(),
            offset: c.offset,
            bytes: c.payload.len() + chunk::OVERHEAD,
        });
    }
    Ok((version, out))
}
