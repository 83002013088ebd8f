//! The encoder: options, the one-shot [`encode`], and what it reports.

use crate::error::EncodeError;
use crate::format::chunk::{self, write_chunk};
pub use crate::format::header::ConnectivityCoding;
use crate::format::header::{Coding, Header, ResidualCoding, TraversalKind};
use crate::format::{conn_coder, connectivity, BITSTREAM_VERSION, SIGNATURE};
use crate::frame::{self, Carry, FrameParams, FrameState, QuantiseError};
use crate::predict::{BlendState, Predictor};
use crate::quant;
use crate::residuals::{self, Histograms};
use crate::residuals_ctx::CtxCoder;
use crate::residuals_rans::RansCoder;
use crate::sequence::{Connectivity, Sequence};
use crate::traversal::Traversal;

/// How coordinates are quantised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Quantisation {
    /// An absolute step `Δ`: every coordinate is decoded within `Δ/2`.
    Step(f64),
    /// `Δ` = the diagonal of the whole sequence's bounding box / `2^bits` (1..=30).
    Bits(u32),
    /// No loss: frames are stored as raw `f32`.
    Lossless,
}

/// Which predictor codes the frames after the first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PredictorChoice {
    /// The same predictor for every frame (a spatial one is used for frame 0 too).
    Fixed(Predictor),
    /// For every frame, each predictor of the set is tried and the one giving the
    /// fewest bytes is kept (the paper's combined predictor generalised).
    Auto(Vec<Predictor>),
}

/// Encoder settings. The defaults (bitstream version 3): 12 bits, the paper's combined
/// predictor (`Auto(vec![Angle, Mvavg])`, chosen per frame), the rANS residual coding
/// (context-modelled symbols, table-driven decoding), compressed connectivity with
/// degree-driven contexts (`Degree`) restoring the input order, parallelogram for the
/// first frame, vertices predicted in the connectivity decoder's order
/// (`TraversalKind::DecodingOrder`). The per-vertex `blend` predictor codes about 2%
/// smaller on the chicken but decodes about half as fast, so it is an option, not the
/// default (see `docs/results/beyond-the-paper.md`). The paper's own setup is the same
/// predictor with [`ResidualCoding::V1`] and `TraversalKind::RegionGrowing`.
#[derive(Clone, Debug, PartialEq)]
pub struct EncodeOptions {
    /// Quantisation.
    pub quantisation: Quantisation,
    /// Predictor of frames 1.. (and of frame 0 when spatial).
    pub predictor: PredictorChoice,
    /// Spatial predictor of frame 0 (parallelogram or average).
    pub spatial_predictor: Predictor,
    /// How the connectivity is coded. `Degree` (the default) writes a bitstream
    /// version 3 stream, `Compressed` a version 2 stream (as earlier releases did by
    /// default); `Simple` writes exactly the version 1 stream of earlier releases (with
    /// `ResidualCoding::V1`, the paper's predictors and `TraversalKind::RegionGrowing`).
    pub connectivity: ConnectivityCoding,
    /// With `Degree` or `Compressed`: let the codec choose the vertex and face order (and each
    /// face's first corner) instead of restoring the input's. The decoded sequence then
    /// has its vertices permuted: decoded vertex `EncodeStats::vertex_map[v]` is input
    /// vertex `v` (compare with [`reorder_vertices`] of the input). Ignored with `Simple`.
    pub reorder: bool,
    /// How residuals are entropy coded: `Rans` (the default: the context coding's
    /// symbols with table-driven rANS, bitstream version 3), `Context` (adaptive range
    /// coding of the same symbols, bitstream version 2: 0.2% smaller on the chicken,
    /// 1.4× slower to decode) or `V1` (the paper's order-0 models; with `Simple`
    /// connectivity and the paper's predictors this writes exactly the version 1 stream
    /// of earlier releases).
    pub residual_coding: ResidualCoding,
    /// The prediction order: the connectivity decoder's own order (`DecodingOrder`, the
    /// default, bitstream version 3; spec section 5.1) or the paper's breadth-first
    /// region growing (`RegionGrowing`, which every version reads; with it the other
    /// options write exactly the streams of earlier releases). Lossless streams have no
    /// traversal and ignore it. See `docs/results/connectivity.md`.
    pub traversal: TraversalKind,
}

impl EncodeOptions {
    /// The residual coding [`encode`] uses ([`encode_with_coding`] overrides it).
    pub fn residual_coding(&self) -> ResidualCoding {
        self.residual_coding
    }
}

impl Default for EncodeOptions {
    fn default() -> Self {
        EncodeOptions {
            quantisation: Quantisation::Bits(12),
            predictor: PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
            spatial_predictor: Predictor::Parallelogram,
            connectivity: ConnectivityCoding::Degree,
            reorder: false,
            residual_coding: ResidualCoding::Rans,
            traversal: TraversalKind::DecodingOrder,
        }
    }
}

/// What the encoder produced, part by part.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EncodeStats {
    /// Bytes of the whole stream.
    pub bytes: usize,
    /// Bytes of signature, version, `HEAD` and `DEND`.
    pub bytes_header: usize,
    /// Bytes of the `CONN` chunk.
    pub bytes_connectivity: usize,
    /// Of `bytes_connectivity`, the bytes of the order section (vertex map, face
    /// positions and first corners; compressed coding only, else 0).
    pub bytes_connectivity_order: usize,
    /// The connectivity coding actually used (`Simple` when asked for, or when the
    /// compressed coder could not represent the mesh).
    pub connectivity: ConnectivityCoding,
    /// Faces the compressed coder stored in its fallback list (not manifold).
    pub connectivity_fallback_faces: usize,
    /// With `reorder`: for every input vertex, its index in the decoded sequence
    /// (empty when the input order is kept).
    pub vertex_map: Vec<u32>,
    /// Bytes of all `FRAM` chunks.
    pub bytes_frames: usize,
    /// The quantisation step used (0 for lossless).
    pub step: f64,
    /// How many frames each predictor coded, by predictor (frame 0 included).
    pub predictor_counts: Vec<(Predictor, usize)>,
    /// Bits of range-coded residual data (frame payloads less their fixed fields).
    pub residual_bits: u64,
    /// The order-0 entropy, in bits, of the coded residual symbols, taken per frame and
    /// axis (each frame's own symbol frequencies), plus the escape bits: what an ideal
    /// order-0 coder told each frame's statistics in advance would spend.
    pub residual_entropy_bits: f64,
}

/// Encodes a sequence into a stream.
pub fn encode(seq: &Sequence, options: &EncodeOptions) -> Result<Vec<u8>, EncodeError> {
    encode_with_stats(seq, options).map(|(b, _)| b)
}

fn check_counts(seq: &Sequence) -> Result<(u32, u32, u32, u32), EncodeError> {
    let c = seq.connectivity();
    let too = |what: &str| EncodeError::TooLarge(format!("{what} exceed 2^32 - 1"));
    Ok((
        u32::try_from(seq.vertex_count()).map_err(|_| too("vertices"))?,
        u32::try_from(seq.frame_count()).map_err(|_| too("frames"))?,
        u32::try_from(c.face_count()).map_err(|_| too("faces"))?,
        u32::try_from(c.corner_count()).map_err(|_| too("face corners"))?,
    ))
}

/// Encodes a sequence and reports what went where.
pub fn encode_with_stats(
    seq: &Sequence,
    options: &EncodeOptions,
) -> Result<(Vec<u8>, EncodeStats), EncodeError> {
    encode_with_progress(seq, options, &mut |_| {})
}

/// [`encode_with_stats`], calling `progress(frames_done)` after every frame.
pub fn encode_with_progress(
    seq: &Sequence,
    options: &EncodeOptions,
    progress: &mut dyn FnMut(usize),
) -> Result<(Vec<u8>, EncodeStats), EncodeError> {
    encode_with_coding(seq, options, options.residual_coding(), progress)
}

/// [`encode_with_progress`] with an explicit residual coding (any predictor works with
/// either).
pub fn encode_with_coding(
    seq: &Sequence,
    options: &EncodeOptions,
    residual_coding: ResidualCoding,
    progress: &mut dyn FnMut(usize),
) -> Result<(Vec<u8>, EncodeStats), EncodeError> {
    let (vertex_count, frame_count, face_count, corner_count) = check_counts(seq)?;
    if !options.spatial_predictor.is_spatial() {
        return Err(EncodeError::InvalidOption(format!(
            "the first-frame predictor must be spatial (parallelogram or average), not {}",
            options.spatial_predictor.name()
        )));
    }
    let (bbox_min, bbox_max) = seq.bounding_box();
    let diagonal = (0..3)
        .map(|k| {
            let d = f64::from(bbox_max[k]) - f64::from(bbox_min[k]);
            d * d
        })
        .sum::<f64>()
        .sqrt();
    let (coding, step) = match options.quantisation {
        Quantisation::Lossless => (Coding::Raw, 0.0),
        Quantisation::Step(s) => {
            if !(s.is_finite() && s > 0.0) {
                return Err(EncodeError::InvalidStep(s));
            }
            (Coding::Predictive, s)
        }
        Quantisation::Bits(b) => {
            if !(1..=30).contains(&b) {
                return Err(EncodeError::InvalidOption(format!(
                    "bits must be 1 to 30, not {b}"
                )));
            }
            // a sequence that does not move or has one point: any positive step is exact
            let d = if diagonal > 0.0 { diagonal } else { 1.0 };
            (Coding::Predictive, quant::step_for_bits(d, b))
        }
    };
    let (spatial, candidates) = match &options.predictor {
        PredictorChoice::Fixed(p) if p.is_spatial() => (*p, vec![*p]),
        PredictorChoice::Fixed(p) => (options.spatial_predictor, vec![*p]),
        PredictorChoice::Auto(set) => {
            if set.is_empty() {
                return Err(EncodeError::InvalidOption(
                    "auto needs at least one predictor".into(),
                ));
            }
            let mut s = set.clone();
            s.sort();
            s.dedup();
            (options.spatial_predictor, s)
        }
    };
    let header = Header {
        vertex_count,
        frame_count,
        face_count,
        corner_count,
        coding,
        traversal: if coding == Coding::Raw {
            TraversalKind::RegionGrowing
        } else {
            options.traversal
        },
        connectivity: ConnectivityCoding::Simple,
        timing: seq.timing(),
        step,
        origin: if coding == Coding::Raw {
            [0.0; 3]
        } else {
            bbox_min
        },
        spatial_predictor: spatial,
        predictor_set: candidates.clone(),
        residual_coding: if coding == Coding::Raw {
            ResidualCoding::V1
        } else {
            residual_coding
        },
    };

    let mut header = header;
    // a stream using no version 2 feature is written as version 1, byte for byte as
    // before (every version 2 decoder reads it; so does every version 1 decoder)
    let v2_prediction = header.residual_coding != ResidualCoding::V1
        || header.predictor_set.contains(&Predictor::Blend);
    let mut stats = EncodeStats {
        step,
        ..EncodeStats::default()
    };
    let variant = match options.connectivity {
        ConnectivityCoding::Simple => None,
        ConnectivityCoding::Compressed => Some(conn_coder::Variant::V1),
        ConnectivityCoding::Degree => Some(conn_coder::Variant::V2),
    };
    let coded = variant.and_then(|v| {
        conn_coder::write_variant(seq.connectivity(), seq.vertex_count(), options.reorder, v)
            .map(|c| (v, c))
    });
    // the oldest version with every feature the stream uses, so that every stream
    // stays byte for byte what earlier releases wrote for the same options (traversal 1
    // is a version 3 feature like the rANS residuals)
    let residual_version = if header.residual_coding == ResidualCoding::Rans
        || header.traversal == TraversalKind::DecodingOrder
    {
        BITSTREAM_VERSION
    } else if v2_prediction {
        2
    } else {
        1
    };
    let reordered;
    let mut face_order = Vec::new();
    let (version, conn_payload, seq) = match coded {
        None => (
            residual_version,
            connectivity::write(seq.connectivity()),
            seq,
        ),
        Some((v, c)) => {
            let (coding, version) = match v {
                conn_coder::Variant::V1 => (ConnectivityCoding::Compressed, 2u16),
                conn_coder::Variant::V2 => (ConnectivityCoding::Degree, BITSTREAM_VERSION),
            };
            header.connectivity = coding;
            stats.connectivity = coding;
            stats.bytes_connectivity_order = c.stats.order_bytes;
            stats.connectivity_fallback_faces = c.stats.fallback_faces;
            face_order = c.face_order;
            let seq = if options.reorder {
                reordered = reorder_vertices(seq, &c.new_index, c.connectivity)
                    .map_err(|e| EncodeError::InvalidOption(format!("reorder: {e}")))?;
                stats.vertex_map = c.new_index;
                &reordered
            } else {
                seq
            };
            (version.max(residual_version), c.payload, seq)
        }
    };
    let mut out = Vec::new();
    out.extend_from_slice(&SIGNATURE);
    out.extend_from_slice(&version.to_le_bytes());
    write_chunk(&mut out, chunk::HEAD, &header.write());
    stats.bytes_header = out.len() + chunk::OVERHEAD;
    let conn_start = out.len();
    write_chunk(&mut out, chunk::CONN, &conn_payload);
    stats.bytes_connectivity = out.len() - conn_start;
    let frames_start = out.len();

    match coding {
        Coding::Raw => {
            let mut payload = Vec::with_capacity(seq.vertex_count() * 12);
            for (i, f) in seq.frames().enumerate() {
                payload.clear();
                for c in f {
                    payload.extend_from_slice(&c.to_le_bytes());
                }
                write_chunk(&mut out, chunk::FRAM, &payload);
                progress(i + 1);
            }
        }
        Coding::Predictive => {
            let traversal = Traversal::of_kind(
                header.traversal,
                seq.connectivity(),
                seq.vertex_count(),
                &face_order,
            );
            let mut enc = FrameEncoder::new(&traversal, step, bbox_min, spatial, candidates);
            enc.coding = header.residual_coding;
            if enc.coding == ResidualCoding::Rans {
                enc.rans = Some(RansCoder::new(traversal.order().len()));
            }
            for (f, input) in seq.frames().enumerate() {
                let payload = enc.encode_frame(input).map_err(|e| match e {
                    QuantiseError::ResidualRange(vertex) => EncodeError::StepTooSmall {
                        step,
                        frame: f,
                        vertex,
                    },
                    QuantiseError::Overflow(vertex) => EncodeError::OutOfRange {
                        step,
                        frame: f,
                        vertex,
                    },
                })?;
                write_chunk(&mut out, chunk::FRAM, &payload);
                progress(f + 1);
            }
            stats.residual_bits = enc.residual_bits;
            stats.residual_entropy_bits = enc.entropy_bits();
            stats.predictor_counts = enc.counts.into_iter().filter(|c| c.1 > 0).collect();
        }
    }
    if coding == Coding::Raw {
        stats.predictor_counts = Vec::new();
    }
    stats.bytes_frames = out.len() - frames_start;
    write_chunk(&mut out, chunk::DEND, &[]);
    stats.bytes = out.len();
    Ok((out, stats))
}

/// The sequence with vertex `v` moved to index `new_index[v]` (a permutation of the
/// vertices) and the faces replaced by `faces` (already in the new numbering): what a
/// stream encoded with `reorder` decodes to, up to quantisation.
pub fn reorder_vertices(
    seq: &Sequence,
    new_index: &[u32],
    faces: Connectivity,
) -> Result<Sequence, crate::sequence::SequenceError> {
    let v = seq.vertex_count();
    let mut positions = vec![0.0f32; seq.positions().len()];
    for (f, frame) in seq.frames().enumerate() {
        let base = f * v * 3;
        for (i, p) in frame.chunks_exact(3).enumerate() {
            let j = new_index.get(i).map_or(i, |&j| j as usize);
            if j < v {
                positions[base + 3 * j..base + 3 * j + 3].copy_from_slice(p);
            }
        }
    }
    Ok(Sequence::new(v, faces, positions)?.with_timing(seq.timing()))
}

/// Codes frames one after the other, keeping the reconstruction and model state.
struct FrameEncoder<'t> {
    traversal: &'t Traversal,
    step: f64,
    origin: [f64; 3],
    spatial: Predictor,
    candidates: Vec<Predictor>,
    state: FrameState,
    hist: Histograms,
    residuals: Vec<i32>,
    /// a scratch reconstruction per candidate
    trial: Vec<f64>,
    /// what the scratch reconstruction carries to the next frame
    trial_carry: Carry,
    counts: Vec<(Predictor, usize)>,
    coding: ResidualCoding,
    blend: BlendState,
    ctx: CtxCoder,
    /// The rANS coder's state (with [`ResidualCoding::Rans`] only).
    rans: Option<RansCoder>,
    entropy_bits: f64,
    raw_bits: u64,
    residual_bits: u64,
}

impl<'t> FrameEncoder<'t> {
    fn new(
        traversal: &'t Traversal,
        step: f64,
        origin: [f32; 3],
        spatial: Predictor,
        candidates: Vec<Predictor>,
    ) -> Self {
        let n = traversal.order().len();
        FrameEncoder {
            traversal,
            step,
            origin: origin.map(f64::from),
            spatial,
            candidates,
            state: FrameState::new(n),
            hist: [[0; 8]; 3],
            residuals: Vec::with_capacity(n * 3),
            trial: vec![0.0; n * 3],
            trial_carry: Carry::default(),
            counts: Predictor::ALL.iter().map(|&p| (p, 0)).collect(),
            coding: ResidualCoding::V1,
            blend: BlendState::new(n),
            ctx: CtxCoder::new(n),
            rans: None,
            entropy_bits: 0.0,
            raw_bits: 0,
            residual_bits: 0,
        }
    }

    /// Codes one frame, or says which vertex the step does not work for.
    fn encode_frame(&mut self, input: &[f32]) -> Result<Vec<u8>, QuantiseError> {
        let choices: Vec<Predictor> = if self.state.has_prev {
            self.candidates.clone()
        } else {
            vec![self.spatial]
        };
        let mut best: Option<(Predictor, Vec<u8>, Histograms, u64)> = None;
        let mut best_state: Option<(Option<BlendState>, Option<CtxCoder>, Option<RansCoder>)> =
            None;
        for &p in &choices {
            let params = FrameParams {
                predictor: p,
                step: self.step,
                origin: self.origin,
            };
            let mut blend = if p == Predictor::Blend {
                Some(self.blend.clone())
            } else {
                None
            };
            let mut scratch = BlendState::new(0);
            frame::quantise_frame(
                &params,
                self.traversal,
                input,
                &self.state.prev,
                &self.state.carry_prev,
                &mut self.trial,
                &mut self.trial_carry,
                &mut self.residuals,
                blend.as_mut().unwrap_or(&mut scratch),
            )?;
            let mut rans = None;
            let (payload, hist, coded, ctx) = match self.coding {
                ResidualCoding::V1 => {
                    let (payload, hist, coded) = residuals::encode(&self.residuals, &self.hist);
                    (payload, hist, coded.raw_bits, None)
                }
                ResidualCoding::Context => {
                    let mut ctx = self.ctx.clone();
                    let payload = ctx.encode(self.traversal, &self.residuals);
                    (payload, self.hist, 0, Some(ctx))
                }
                ResidualCoding::Rans => {
                    let mut coder = self
                        .rans
                        .clone()
                        .unwrap_or_else(|| RansCoder::new(self.traversal.order().len()));
                    let payload = coder.encode(self.traversal, &self.residuals);
                    rans = Some(coder);
                    (payload, self.hist, 0, None)
                }
            };
            if best.as_ref().is_none_or(|b| payload.len() < b.1.len()) {
                best = Some((p, payload, hist, coded));
                // (None: the frame leaves that state as it was)
                best_state = Some((blend, ctx, rans));
                std::mem::swap(&mut self.state.cur, &mut self.trial);
                std::mem::swap(&mut self.state.carry_cur, &mut self.trial_carry);
            }
        }
        let (Some((p, payload, hist, raw_bits)), Some((blend, ctx, rans))) = (best, best_state)
        else {
            return Err(QuantiseError::ResidualRange(0));
        };
        if let Some(blend) = blend {
            self.blend = blend;
        }
        if let Some(ctx) = ctx {
            self.ctx = ctx;
        }
        if rans.is_some() {
            self.rans = rans;
        }
        let fixed = if self.coding == ResidualCoding::V1 {
            3
        } else {
            0
        };
        self.hist = hist;
        self.entropy_bits += hist.iter().map(|h| order0_bits(h)).sum::<f64>();
        self.raw_bits += raw_bits;
        self.residual_bits += (payload.len() as u64 - fixed) * 8;
        if let Some(c) = self.counts.iter_mut().find(|c| c.0 == p) {
            c.1 += 1;
        }
        self.state.advance();
        let mut out = Vec::with_capacity(payload.len() + 1);
        out.push(p.id());
        out.extend_from_slice(&payload);
        Ok(out)
    }

    fn entropy_bits(&self) -> f64 {
        self.entropy_bits + self.raw_bits as f64
    }
}

/// `-sum(n_s log2(n_s / n))` over a histogram.
fn order0_bits(h: &[u32]) -> f64 {
    let n: f64 = h.iter().map(|&c| f64::from(c)).sum();
    h.iter()
        .filter(|&&c| c > 0)
        .map(|&c| -f64::from(c) * (f64::from(c) / n).log2())
        .sum()
}
