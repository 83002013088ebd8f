//! The encoder: options, the one-shot [`encode`], and what it reports.
//!
//! The stages, in the order a stream is written: quantisation and predictor set
//! (`Setup`), the connectivity (`CONN`), the segments (each a key frame and the
//! frames up to the next one, coded independently by a `FrameEncoder`, on several
//! threads when there are several segments), then the container: `HEAD`, `CONN`, the
//! frame groups, the seek index and `DEND`.

mod frame_encoder;
mod references;

use crate::connectivity;
pub use crate::connectivity::Order;
use crate::error::EncodeError;
use crate::format::chunk::{self, write_chunk};
use crate::format::frame_group::FrameWriter;
pub use crate::format::header::ConnectivityCoding;
use crate::format::header::{Coding, Header, ResidualCoding, MAX_REFERENCE_WINDOW};
use crate::format::{index, SIGNATURE};
use crate::frame::QuantiseError;
use crate::predict::Predictor;
use crate::quantise as quant;
use crate::sequence::{Connectivity, Sequence};
use crate::traversal::Traversal;
use frame_encoder::FrameEncoder;
use std::ops::Range;

/// How coordinates are quantised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Quantisation {
    /// An absolute step `Δ`: every coordinate is decoded within `Δ/2`, or within `Δ`
    /// with rate-distortion optimisation (`EncodeOptions::rdo`, the default).
    Step(f64),
    /// `Δ` = the diagonal of the whole sequence's bounding box / `2^bits` (1..=30).
    Bits(u32),
    /// No loss: frames are stored as raw `f32`.
    Lossless,
}

/// Which predictor codes the frames after a key frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PredictorChoice {
    /// The same predictor for every frame (a spatial one is used for key frames too).
    Fixed(Predictor),
    /// For every frame, each predictor of the set is tried and the one giving the
    /// fewest bytes is kept (the paper's combined predictor generalised).
    Auto(Vec<Predictor>),
}

/// Where the encoder puts key frames (independently decodable frames, each starting a
/// segment that a decoder can seek to and decode on a thread of its own).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KeyframeInterval {
    /// Frame 0 only.
    None,
    /// Every this many frames (0 means [`KeyframeInterval::None`]).
    Frames(u32),
    /// At most this many seconds apart at the sequence's frame rate
    /// ([`Sequence::frame_rate`], 30 fps where it has none), rounded to whole frames
    /// (at least 1), and spread evenly over the sequence: the fewest segments of at
    /// most that length, all of the same length but the last, up to one frame a
    /// segment shorter ([`KeyframeInterval::for_sequence`]). Segments of equal length
    /// keep every thread of a decoder busy until the end.
    Seconds(f64),
}

impl KeyframeInterval {
    /// The interval the encoder uses for a sequence of `frame_count` frames played at
    /// `fps` (0: frame 0 only): [`KeyframeInterval::frames`], except that `Seconds`
    /// spreads the key frames evenly: with `m` that many frames, `ceil(F / n)` for the
    /// `n = ceil(F / m)` segments of at most `m` frames that `F` frames need (400 frames
    /// at 5 s and 30 fps: 134, 134 and 132 frames instead of 150, 150 and 100).
    pub fn for_sequence(self, fps: Option<f32>, frame_count: usize) -> u32 {
        let most = self.frames(fps);
        let f = frame_count as u64;
        match self {
            KeyframeInterval::Seconds(_) if most > 0 && f > u64::from(most) => {
                // at most `most`, as ceil(F / ceil(F / m)) <= m
                f.div_ceil(f.div_ceil(u64::from(most))) as u32
            }
            _ => most,
        }
    }

    /// The longest interval in frames for a sequence played at `fps` (0: frame 0
    /// only): `Seconds` rounded to whole frames, at least 1.
    pub fn frames(self, fps: Option<f32>) -> u32 {
        match self {
            KeyframeInterval::None => 0,
            KeyframeInterval::Frames(n) => n,
            KeyframeInterval::Seconds(s) => {
                let fps = f64::from(fps.unwrap_or(DEFAULT_FRAME_RATE));
                let n = (s * fps).round();
                if n.is_finite() && n >= 1.0 {
                    n.min(f64::from(u32::MAX)) as u32
                } else {
                    1
                }
            }
        }
    }
}

impl std::fmt::Display for KeyframeInterval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            KeyframeInterval::None | KeyframeInterval::Frames(0) => f.write_str("none"),
            KeyframeInterval::Frames(n) => write!(f, "{n}"),
            KeyframeInterval::Seconds(s) => write!(f, "{s}s"),
        }
    }
}

impl std::str::FromStr for KeyframeInterval {
    type Err = String;
    /// `none`, a number of frames (`48`) or of seconds (`2s`, `0.5s`).
    fn from_str(text: &str) -> Result<Self, String> {
        let bad =
            || format!("key-frame interval {text:?} is not `none`, N (frames) or Ns (seconds)");
        if text == "none" {
            return Ok(KeyframeInterval::None);
        }
        if let Some(s) = text.strip_suffix('s') {
            let s: f64 = s.parse().map_err(|_| bad())?;
            if !(s.is_finite() && s > 0.0) {
                return Err(bad());
            }
            return Ok(KeyframeInterval::Seconds(s));
        }
        match text.parse::<u32>() {
            Ok(0) => Ok(KeyframeInterval::None),
            Ok(n) => Ok(KeyframeInterval::Frames(n)),
            Err(_) => Err(bad()),
        }
    }
}

/// A named set of encoder options ([`EncodeOptions::from_profile`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Profile {
    /// The smallest files ([`EncodeOptions::default`]).
    #[default]
    Default,
    /// The paper's own setup ([`EncodeOptions::paper`]).
    Paper,
    /// Decoding first ([`EncodeOptions::fast`]): the grid coding (format 1.1).
    Fast,
}

impl Profile {
    /// Every profile.
    pub const ALL: [Profile; 3] = [Profile::Default, Profile::Paper, Profile::Fast];

    /// The name used by the CLI and the Python bindings.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Default => "default",
            Profile::Paper => "paper",
            Profile::Fast => "fast",
        }
    }
}

impl std::fmt::Display for Profile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Profile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Profile::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown profile {s:?} (default, paper or fast)"))
    }
}

/// The frame rate key-frame intervals in seconds assume for a sequence without one.
pub const DEFAULT_FRAME_RATE: f32 = 30.0;

/// The default key-frame interval: at most 5 seconds, spread evenly over the clip
/// ([`KeyframeInterval::Seconds`]). A seek then decodes at most 149
/// frames after a key frame (about 50 ms for the chicken's 3,030 vertices here), for at most
/// 5.8% more bytes on the shared sequences (median 0: most clips are shorter);
/// every 2 seconds costs the chicken 13.8% (`docs/results/keyframes.md`).
pub const DEFAULT_KEYFRAME_INTERVAL: KeyframeInterval = KeyframeInterval::Seconds(5.0);

/// Encoder settings. [`EncodeOptions::default`] is the default profile: 12 bits,
/// motion-vector averaging with its second-order and rotation-compensated refinements
/// chosen per frame, long-term references where the input repeats, the rANS residual
/// coding with temporal and neighbour shifts, the input's vertex and face order,
/// multi-parallelogram for key frames, rate-distortion optimised quantisation (every
/// coordinate within one step) and key frames at most 5 seconds apart.
/// [`EncodeOptions::paper`] is the paper's own setup.
#[derive(Clone, Debug, PartialEq)]
pub struct EncodeOptions {
    /// Quantisation.
    pub quantisation: Quantisation,
    /// Predictor of the frames after a key frame (and of key frames when spatial).
    pub predictor: PredictorChoice,
    /// Spatial predictor of key frames: `MultiParallelogram` (the default),
    /// `Parallelogram` (the paper's) or `Average`.
    pub spatial_predictor: Predictor,
    /// How much of the input's order the stream restores: [`Order::Full`] (the
    /// default: vertex order, face order and each face's first corner, exactly),
    /// [`Order::Vertices`] (the vertex order; the faces come in the coder's order, each
    /// from the corner the coder starts it at: enough for a point cache applied to the
    /// user's own mesh) or [`Order::Free`] (the coder's own order: the decoded vertices
    /// are renumbered, decoded vertex `EncodeStats::vertex_map[v]` being input vertex
    /// `v`; compare with [`reorder_vertices`] of the input).
    pub order: Order,
    /// How residuals are entropy coded: `RansTemporal` (the default) or `V1` (the
    /// paper's order-0 models).
    pub residual_coding: ResidualCoding,
    /// Threads: 0 (the default) uses the machine's parallelism; 1 runs everything on
    /// the calling thread. Segments are coded in parallel where there are several, else
    /// the predictor trials of `Auto`. The stream is the same whatever the number.
    pub threads: usize,
    /// Rate-distortion optimised quantisation (the default: on): where the nearest
    /// index costs more in bits than it saves in squared error, a residual takes the
    /// index one step towards zero (see `crate::quantise::rdo`; the grid coding prices it
    /// with its frame's tables). Every coordinate decodes within one step of its input
    /// instead of half a step. Not with [`ResidualCoding::V1`] (the paper's), which
    /// always rounds to the nearest index.
    pub rdo: bool,
    /// Long-term references: how many previous frames (of its segment) a frame may
    /// predict from. 0 (the default) lets the encoder choose: it looks up to 64 frames
    /// back (fewer where keeping them would cost a decoder more than 64 MiB) for frames
    /// that an older frame predicts better than the previous one, as in looping clips.
    /// With [`ResidualCoding::V1`] (the paper's setup) 0 means 1. 1 uses the previous
    /// frame only; 2 to 256 looks that far back. A decoder keeps the window's frames:
    /// `24 × V` bytes each.
    pub reference_window: usize,
    /// Look one frame ahead (the default: on) where `auto`'s two smallest trials of a
    /// frame of fewer than 2048 vertices are within 5% of each other: each is coded
    /// with the next frame after it, and the frame takes the one whose pair codes
    /// smaller. Not with [`ResidualCoding::V1`] (the paper's setup, which chooses frame
    /// by frame).
    pub lookahead: bool,
    /// Key frames ([`DEFAULT_KEYFRAME_INTERVAL`] by default).
    pub keyframe_interval: KeyframeInterval,
    /// Write the seek index (`SIDX`, the default: on) where the stream has more than
    /// one segment, so that a reader with random access finds every key frame without
    /// reading the frames before it.
    pub index: bool,
    /// Leave the faces out of the stream (default: off): for a container that keeps
    /// them, such as a glTF primitive (spec section 4.3). The stream (format 1.1) then
    /// holds a checksum of the faces instead, the vertices keep the input's order
    /// (`order` does not apply), and decoding needs the same faces
    /// ([`crate::Decoder::with_connectivity`], [`crate::decode_with_connectivity`]).
    pub external_connectivity: bool,
    /// How frames are coded: [`FrameCoding::Predictive`] (the default and the paper's)
    /// or [`FrameCoding::Grid`] (the fast profile's; the predictor, spatial predictor,
    /// residual coding and `lookahead` options do not apply to it, `rdo` does).
    pub frame_coding: FrameCoding,
}

/// How an encoder codes frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FrameCoding {
    /// Closed-loop prediction with the predictors and residual codings of format 1.0.
    #[default]
    Predictive,
    /// The grid coding (format 1.1, `spec/grid.md`): positions in sixteenths of a step,
    /// integer prediction from the coded neighbours' motion and static per-frame tables
    /// through three rANS lanes. Decodes several times faster, in larger files; every
    /// coordinate within one step (half a step without `rdo`).
    Grid,
}

impl EncodeOptions {
    /// The options of `profile`.
    pub fn from_profile(profile: Profile) -> Self {
        match profile {
            Profile::Default => EncodeOptions::default(),
            Profile::Paper => EncodeOptions::paper(),
            Profile::Fast => EncodeOptions::fast(),
        }
    }

    /// The fast profile: the grid coding ([`FrameCoding::Grid`]) at the default's 12
    /// bits, rate-distortion optimisation, key frames and index; frames may predict from
    /// up to 32 frames back (fewer where keeping them would cost a decoder more than 64
    /// MiB). It keeps the vertex order only ([`Order::Vertices`]): what a player needs
    /// (the vertices stay aligned with their attributes; the faces come in the coder's
    /// order, as a renderer takes them and as gltfpack writes them), in a smaller
    /// stream that decodes faster (on the 48-frame horse 7% smaller and 6–10% faster
    /// than with [`Order::Full`], which restores the face order too).
    pub fn fast() -> Self {
        EncodeOptions {
            frame_coding: FrameCoding::Grid,
            order: Order::Vertices,
            ..EncodeOptions::default()
        }
    }

    /// The paper's own setup (Stefanoski and Ostermann, 2006): `angle` and `mvavg`
    /// chosen per frame, `parallelogram` for key frames, the order-0 residual coding,
    /// rounding to the nearest index (every coordinate within `step / 2`), the previous
    /// frame only. Quantisation, key frames and the index as the default's.
    pub fn paper() -> Self {
        EncodeOptions {
            predictor: PredictorChoice::Auto(vec![Predictor::Mvavg, Predictor::Angle]),
            spatial_predictor: Predictor::Parallelogram,
            residual_coding: ResidualCoding::V1,
            rdo: false,
            reference_window: 1,
            lookahead: false,
            ..EncodeOptions::default()
        }
    }
}

impl Default for EncodeOptions {
    fn default() -> Self {
        EncodeOptions {
            quantisation: Quantisation::Bits(12),
            predictor: PredictorChoice::Auto(vec![
                Predictor::Mvavg,
                Predictor::Mvavg2,
                Predictor::MvrotFast,
            ]),
            spatial_predictor: Predictor::MultiParallelogram,
            order: Order::Full,
            residual_coding: ResidualCoding::RansTemporal,
            threads: 0,
            rdo: true,
            reference_window: 0,
            lookahead: true,
            keyframe_interval: DEFAULT_KEYFRAME_INTERVAL,
            index: true,
            external_connectivity: false,
            frame_coding: FrameCoding::Predictive,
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
    /// The connectivity coding actually used (`Simple` only when the compressed coder
    /// could not represent the mesh).
    pub connectivity: ConnectivityCoding,
    /// Faces the compressed coder stored in its fallback list (not manifold).
    pub connectivity_fallback_faces: usize,
    /// With [`Order::Free`]: for every input vertex, its index in the decoded sequence
    /// (empty when the input order is kept).
    pub vertex_map: Vec<u32>,
    /// Bytes of all `FGRP` chunks.
    pub bytes_frames: usize,
    /// Bytes of the seek index (`SIDX`, with the 8 bytes it adds to `DEND`).
    pub bytes_index: usize,
    /// Key frames (segments), frame 0 included.
    pub key_frames: usize,
    /// The key-frame interval in frames (0: frame 0 only).
    pub keyframe_interval: u32,
    /// The quantisation step used (0 for lossless).
    pub step: f64,
    /// Every coordinate decodes within this distance of its input (before the final
    /// rounding of the output to `f32`): `step / 2` when residuals are rounded to the
    /// nearest index, `step` with rate-distortion optimisation (`EncodeOptions::rdo`),
    /// 0 for lossless.
    pub error_bound: f64,
    /// How many frames each predictor coded, by predictor (key frames included).
    pub predictor_counts: Vec<(Predictor, usize)>,
    /// Bits of entropy-coded residual data (frame payloads less their fixed fields).
    pub residual_bits: u64,
    /// The order-0 entropy, in bits, of the coded residual symbols, taken per frame and
    /// axis (each frame's own symbol frequencies), plus the escape bits: what an ideal
    /// order-0 coder told each frame's statistics in advance would spend.
    pub residual_entropy_bits: f64,
    /// The stream's reference window (1: every frame predicts from the previous one).
    pub reference_window: usize,
    /// Frames predicted from an older frame than the previous one.
    pub long_term_frames: usize,
    /// Whole-frame trials the encoder quantised (each frame predicted and quantised with
    /// one predictor and reference; a frame's look ahead not counted): one a frame with
    /// a fixed predictor, with `auto` one per candidate not resting and per older
    /// reference tried. A measure of the encoder's work.
    pub quantised_trials: usize,
}

/// Encodes a sequence into a stream with `options` (for the statistics and progress
/// reports, [`Encoder`]).
pub fn encode(seq: &Sequence, options: &EncodeOptions) -> Result<Vec<u8>, EncodeError> {
    Encoder::new(options).encode(seq).map(|(b, _)| b)
}

/// The encoder: `Encoder::new(&options).with_progress(&mut report).encode(&seq)` gives
/// the stream and what went where ([`EncodeStats`]).
pub struct Encoder<'a> {
    options: &'a EncodeOptions,
    progress: Option<&'a mut dyn FnMut(usize)>,
}

impl<'a> Encoder<'a> {
    /// An encoder with these options.
    pub fn new(options: &'a EncodeOptions) -> Self {
        Encoder {
            options,
            progress: None,
        }
    }

    /// Calls `progress(frames_done)` as frames are coded (from the calling thread; with
    /// several segments in parallel the count grows by whole frames, not in frame
    /// order).
    pub fn with_progress(mut self, progress: &'a mut dyn FnMut(usize)) -> Self {
        self.progress = Some(progress);
        self
    }

    /// Encodes `seq`: the stream, and what the encoder produced part by part.
    pub fn encode(self, seq: &Sequence) -> Result<(Vec<u8>, EncodeStats), EncodeError> {
        let mut nothing = |_| {};
        let progress = self.progress.unwrap_or(&mut nothing);
        encode_stages(seq, self.options, progress)
    }
}

/// The stages, in order (module docs).
fn encode_stages(
    seq: &Sequence,
    options: &EncodeOptions,
    progress: &mut dyn FnMut(usize),
) -> Result<(Vec<u8>, EncodeStats), EncodeError> {
    let counts = check_counts(seq)?;
    let setup = Setup::new(seq, options)?;
    let mut stats = EncodeStats {
        step: setup.step,
        reference_window: 1,
        ..EncodeStats::default()
    };
    // the connectivity stage (the sequence as it decodes: faces in the coder's order
    // unless the full order is kept, vertices renumbered with `Order::Free`)
    let conn = if options.external_connectivity {
        let coded = connectivity::write_external(seq.connectivity());
        stats.connectivity = coded.coding;
        CodedConnectivity {
            coding: coded.coding,
            payload: coded.payload,
            faces: None,
            reordered: None,
        }
    } else {
        code_connectivity(seq, options.order, &mut stats)?
    };
    let seq = conn.reordered.as_ref().unwrap_or(seq);
    // the faces as they decode, over `seq`'s vertices
    let faces = conn.faces.as_ref().unwrap_or(seq.connectivity());
    // the segments
    let interval = options
        .keyframe_interval
        .for_sequence(seq.frame_rate(), seq.frame_count());
    let segments = segments(seq.frame_count(), interval);
    stats.keyframe_interval = interval;
    stats.key_frames = segments.len();
    let coded = match setup.coding {
        Coding::Raw => raw_segments(seq, &segments, progress),
        Coding::Predictive | Coding::Grid => {
            let code = match setup.coding {
                Coding::Grid => grid_segments,
                _ => predictive_segments,
            };
            code(
                (seq, faces),
                &setup,
                options,
                &segments,
                &mut stats,
                progress,
            )?
        }
    };
    // the container
    let header = Header {
        vertex_count: counts.0,
        frame_count: counts.1,
        face_count: counts.2,
        corner_count: counts.3,
        coding: setup.coding,
        connectivity: conn.coding,
        timing: seq.timing(),
        frame_rate: seq.frame_rate(),
        step: setup.step,
        origin: setup.origin,
        spatial_predictor: setup.spatial,
        predictor_set: setup.predictor_set.clone(),
        residual_coding: setup.residual_coding,
        reference_window: u16::try_from(stats.reference_window.max(1))
            .unwrap_or(MAX_REFERENCE_WINDOW),
        keyframe_interval: interval,
    };
    Ok((
        assemble(&header, &conn.payload, coded, options.index, &mut stats),
        stats,
    ))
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

/// The first stage: what the options make of this sequence.
struct Setup {
    coding: Coding,
    step: f64,
    origin: [f32; 3],
    spatial: Predictor,
    /// The predictors trials choose from.
    candidates: Vec<Predictor>,
    /// What the header allows: the candidates, and `mvavg` where a second-order
    /// predictor needs it for the frame after a key frame.
    predictor_set: Vec<Predictor>,
    residual_coding: ResidualCoding,
}

impl Setup {
    fn new(seq: &Sequence, options: &EncodeOptions) -> Result<Setup, EncodeError> {
        if !options.spatial_predictor.is_spatial() {
            return Err(EncodeError::InvalidOption(format!(
                "the key-frame predictor must be spatial (parallelogram, average or \
                 multi-parallelogram), not {}",
                options.spatial_predictor.name()
            )));
        }
        if options.reference_window > usize::from(MAX_REFERENCE_WINDOW) {
            return Err(EncodeError::InvalidOption(format!(
                "the reference window is at most {MAX_REFERENCE_WINDOW} frames, not {}",
                options.reference_window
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
        let predictive = match options.frame_coding {
            FrameCoding::Predictive => Coding::Predictive,
            FrameCoding::Grid => Coding::Grid,
        };
        let (coding, step) = match options.quantisation {
            Quantisation::Lossless => (Coding::Raw, 0.0),
            Quantisation::Step(s) => {
                if !(s.is_finite() && s > 0.0) {
                    return Err(EncodeError::InvalidStep(s));
                }
                (predictive, s)
            }
            Quantisation::Bits(b) => {
                if !(1..=30).contains(&b) {
                    return Err(EncodeError::InvalidOption(format!(
                        "bits must be 1 to 30, not {b}"
                    )));
                }
                // a sequence that does not move or has one point: any positive step is
                // exact
                let d = if diagonal > 0.0 { diagonal } else { 1.0 };
                (predictive, quant::step_for_bits(d, b))
            }
        };
        if coding == Coding::Grid {
            let widest = (0..3)
                .map(|k| f64::from(bbox_max[k]) - f64::from(bbox_min[k]))
                .fold(0.0, f64::max);
            if widest / step > crate::grid::MAX_STEPS {
                return Err(EncodeError::InvalidOption(format!(
                    "the fast profile's grid coding spans at most 2^26 steps; this sequence \
                     spans {:.0} at step {step} (use 26 bits or fewer)",
                    widest / step
                )));
            }
        }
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
        // a second-order predictor cannot code the frame after a key frame: mvavg does
        let mut predictor_set = candidates.clone();
        if predictor_set.iter().any(|p| p.is_second_order())
            && !predictor_set.contains(&Predictor::Mvavg)
        {
            predictor_set.push(Predictor::Mvavg);
            predictor_set.sort();
        }
        Ok(Setup {
            coding,
            step,
            origin: if coding == Coding::Raw {
                [0.0; 3]
            } else {
                bbox_min
            },
            spatial,
            candidates,
            predictor_set,
            residual_coding: if coding != Coding::Predictive {
                ResidualCoding::V1
            } else {
                options.residual_coding
            },
        })
    }
}

/// The coded connectivity, with the faces as they decode where the coder chose their
/// order: on the input's vertices (`faces`, where the vertex order is kept), or with the
/// whole sequence renumbered to the coder's order (`reordered`).
struct CodedConnectivity {
    coding: ConnectivityCoding,
    payload: Vec<u8>,
    faces: Option<Connectivity>,
    reordered: Option<Sequence>,
}

/// The connectivity stage ([`connectivity::write`]): the faces in the coder's order
/// where `order` lets it choose, and the sequence renumbered to the coder's vertex
/// order where `order` lets it choose that too. Where the vertices keep their order
/// the frames are not copied: only the faces change.
fn code_connectivity(
    seq: &Sequence,
    order: Order,
    stats: &mut EncodeStats,
) -> Result<CodedConnectivity, EncodeError> {
    let coded = connectivity::write(seq.connectivity(), seq.vertex_count(), order);
    stats.connectivity = coded.coding;
    let (mut faces, mut reordered) = (None, None);
    if let Some(c) = coded.compressed {
        stats.bytes_connectivity_order = c.stats.order_bytes;
        stats.connectivity_fallback_faces = c.stats.fallback_faces;
        let identity = |map: &[u32]| map.iter().enumerate().all(|(i, &j)| j as usize == i);
        match order {
            Order::Full => {}
            // (the coder's faces over the input's vertices, checked by decoding them)
            Order::Vertices if identity(&c.new_index) => faces = Some(c.connectivity),
            Order::Vertices | Order::Free => {
                let r = reorder_vertices(seq, &c.new_index, c.connectivity)
                    .map_err(|e| EncodeError::InvalidOption(format!("order: {e}")))?;
                if order == Order::Free {
                    stats.vertex_map = c.new_index;
                }
                reordered = Some(r);
            }
        }
    }
    Ok(CodedConnectivity {
        coding: coded.coding,
        payload: coded.payload,
        faces,
        reordered,
    })
}

/// The segments of `frames` frames with a key frame every `interval` (0: one segment).
fn segments(frames: usize, interval: u32) -> Vec<Range<usize>> {
    let k = match interval {
        0 => frames.max(1),
        k => k as usize,
    };
    (0..frames)
        .step_by(k)
        .map(|s| s..(s + k).min(frames))
        .collect()
}

/// One coded segment: its frames' payloads.
#[derive(Default)]
struct CodedSegment {
    payloads: Vec<Vec<u8>>,
}

fn raw_segments(
    seq: &Sequence,
    segments: &[Range<usize>],
    progress: &mut dyn FnMut(usize),
) -> Vec<CodedSegment> {
    let frames: Vec<&[f32]> = seq.frames().collect();
    let mut done = 0;
    segments
        .iter()
        .map(|r| CodedSegment {
            payloads: frames[r.clone()]
                .iter()
                .map(|f| {
                    done += 1;
                    progress(done);
                    let mut payload = Vec::with_capacity(f.len() * 4);
                    for c in *f {
                        payload.extend_from_slice(&c.to_le_bytes());
                    }
                    payload
                })
                .collect(),
        })
        .collect()
}

/// What one predictive segment's encoder reports besides the payloads.
#[derive(Default)]
struct SegmentReport {
    residual_bits: u64,
    entropy_bits: f64,
    long_term_frames: usize,
    quantised_trials: usize,
    farthest_reference: usize,
    counts: Vec<(Predictor, usize)>,
}

/// The threads `requested` means: 0 is the machine's parallelism.
fn thread_count(requested: usize) -> usize {
    match requested {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
}

/// The segments of a predictive stream, each coded by a fresh [`FrameEncoder`]: on up
/// to `threads` threads when there are several segments (each then runs its trials on
/// one thread), else one segment with its trials on the threads. The first error in
/// frame order wins, whatever the threads.
fn predictive_segments(
    (seq, faces): (&Sequence, &Connectivity),
    setup: &Setup,
    options: &EncodeOptions,
    segments: &[Range<usize>],
    stats: &mut EncodeStats,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<CodedSegment>, EncodeError> {
    let traversal = Traversal::new(faces, seq.vertex_count());
    let threads = thread_count(options.threads);
    let frames: Vec<&[f32]> = seq.frames().collect();
    let rdo = options.rdo && setup.residual_coding != ResidualCoding::V1;
    stats.error_bound = if rdo { setup.step } else { setup.step / 2.0 };
    let segment_threads = threads.min(segments.len()).max(1);
    let trial_threads = if segment_threads > 1 {
        1
    } else {
        threads.min(setup.candidates.len().max(1))
    };
    let code = |r: &Range<usize>, tick: &mut dyn FnMut()| {
        encode_segment(
            &traversal,
            &frames[r.clone()],
            r.start,
            setup,
            options,
            trial_threads,
            tick,
        )
    };
    let results = on_threads(segments, segment_threads, &code, progress);
    let mut coded = Vec::with_capacity(results.len());
    let mut counts: Vec<(Predictor, usize)> = Predictor::ALL.iter().map(|&p| (p, 0)).collect();
    let mut entropy_bits = 0.0;
    stats.reference_window = 1;
    for result in results {
        let (segment, report) = result?;
        stats.residual_bits += report.residual_bits;
        entropy_bits += report.entropy_bits;
        stats.long_term_frames += report.long_term_frames;
        stats.quantised_trials += report.quantised_trials;
        stats.reference_window = stats.reference_window.max(report.farthest_reference);
        for (c, r) in counts.iter_mut().zip(&report.counts) {
            c.1 += r.1;
        }
        coded.push(segment);
    }
    stats.residual_entropy_bits = entropy_bits;
    stats.predictor_counts = counts.into_iter().filter(|c| c.1 > 0).collect();
    Ok(coded)
}

/// The grid frames' kept window: `reference_window`, or with 0 up to 32 frames, fewer
/// where keeping them would cost a decoder more than 64 MiB (12 bytes a vertex).
fn grid_window(options: &EncodeOptions, vertices: usize) -> usize {
    match options.reference_window {
        0 => (64 << 20) / (12 * vertices.max(1)),
        w => w,
    }
    .clamp(1, 32.max(options.reference_window))
}

/// The segments of a grid stream, each coded afresh (on up to `threads` threads; with
/// a thread to spare for every segment, each segment's payloads are written on a second
/// thread while its next frame is coded closed loop).
fn grid_segments(
    (seq, faces): (&Sequence, &Connectivity),
    setup: &Setup,
    options: &EncodeOptions,
    segments: &[Range<usize>],
    stats: &mut EncodeStats,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<CodedSegment>, EncodeError> {
    let stencil = crate::grid::Stencil::new(&Traversal::new(faces, seq.vertex_count()));
    let threads = thread_count(options.threads);
    let window = grid_window(options, seq.vertex_count());
    // the rate-distortion choice, as the predictive frames' (every coordinate within a
    // step), or the nearest residuals (within half a step)
    let lambda = if options.rdo {
        crate::quantise::rdo::GRID_RDO_LAMBDA
    } else {
        0.0
    };
    stats.error_bound = if options.rdo {
        setup.step
    } else {
        setup.step / 2.0
    };
    let frames: Vec<&[f32]> = seq.frames().collect();
    let segment_threads = threads.min(segments.len()).max(1);
    // with a second thread for every segment, a segment's entropy coding runs on it
    // while its next frame is coded closed loop (the same payloads: they depend only on
    // what the closed loop hands over)
    let pipelined = threads >= 2 * segment_threads;
    let code = |r: &Range<usize>, tick: &mut dyn FnMut()| {
        let mut state = crate::grid::SegmentState::new(window);
        let mut q = Vec::new();
        let mut farthest = 1;
        let mut coded = |k: usize, frame: &[f32]| {
            crate::grid::to_steps(&stencil, frame, setup.origin, setup.step, &mut q);
            let coded = crate::grid::code_frame(&stencil, &mut state, &q, k == 0, lambda);
            farthest = farthest.max(coded.distance());
            coded
        };
        let frames = &frames[r.clone()];
        let payloads = if pipelined {
            std::thread::scope(|s| {
                // (a few frames in flight at most)
                let (tx, rx) = std::sync::mpsc::sync_channel::<crate::grid::CodedFrame>(2);
                let writer = s.spawn(move || {
                    rx.into_iter()
                        .map(crate::grid::CodedFrame::payload)
                        .collect::<Vec<_>>()
                });
                for (k, frame) in frames.iter().enumerate() {
                    if tx.send(coded(k, frame)).is_err() {
                        break;
                    }
                    tick();
                }
                drop(tx);
                writer.join().ok()
            })
            .filter(|p| p.len() == frames.len())
            .ok_or_else(|| EncodeError::InvalidOption("an encoder thread failed".into()))?
        } else {
            let mut payloads = Vec::with_capacity(frames.len());
            for (k, frame) in frames.iter().enumerate() {
                payloads.push(coded(k, frame).payload());
                tick();
            }
            payloads
        };
        Ok((CodedSegment { payloads }, farthest))
    };
    let results = on_threads(segments, segment_threads, &code, progress);
    let mut coded = Vec::with_capacity(results.len());
    stats.reference_window = 1;
    for result in results {
        let (segment, farthest) = result?;
        stats.reference_window = stats.reference_window.max(farthest);
        coded.push(segment);
    }
    Ok(coded)
}

/// Codes one segment, calling its argument after every frame.
type SegmentCoder<'a, T> =
    dyn Fn(&Range<usize>, &mut dyn FnMut()) -> Result<T, EncodeError> + Sync + 'a;

/// Codes `segments` with `code` on up to `threads` threads (workers take the next
/// segment in turn), the results in segment order; `progress` (on this thread) after
/// every frame.
fn on_threads<T: Send>(
    segments: &[Range<usize>],
    segment_threads: usize,
    code: &SegmentCoder<'_, T>,
    progress: &mut dyn FnMut(usize),
) -> Vec<Result<T, EncodeError>> {
    if segment_threads == 1 {
        let mut done = 0;
        segments
            .iter()
            .map(|r| {
                code(r, &mut || {
                    done += 1;
                    progress(done);
                })
            })
            .collect()
    } else {
        // workers take the next segment in turn; frames done come back by channel so
        // that `progress` runs on this thread
        let next = std::sync::atomic::AtomicUsize::new(0);
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let mut slots: Vec<Option<Result<T, EncodeError>>> =
            (0..segments.len()).map(|_| None).collect();
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..segment_threads)
                .map(|_| {
                    let tx = tx.clone();
                    let (next, code) = (&next, &code);
                    s.spawn(move || {
                        let mut mine = Vec::new();
                        loop {
                            let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            let Some(r) = segments.get(i) else { break };
                            let out = code(r, &mut || {
                                let _ = tx.send(());
                            });
                            mine.push((i, out));
                        }
                        mine
                    })
                })
                .collect();
            drop(tx);
            let mut done = 0;
            for () in rx {
                done += 1;
                progress(done);
            }
            for h in handles {
                // (a worker cannot panic on valid state; should one, its segments
                // stay empty and fail below)
                if let Ok(mine) = h.join() {
                    for (i, out) in mine {
                        slots[i] = Some(out);
                    }
                }
            }
        });
        slots
            .into_iter()
            .map(|s| {
                s.unwrap_or_else(|| {
                    Err(EncodeError::InvalidOption(
                        "an encoder thread failed".into(),
                    ))
                })
            })
            .collect()
    }
}

/// Codes one segment (`frames`, the first of which is frame `first` of the sequence)
/// from scratch, as a stream of its own would be; `tick` after every frame.
fn encode_segment(
    traversal: &Traversal,
    frames: &[&[f32]],
    first: usize,
    setup: &Setup,
    options: &EncodeOptions,
    trial_threads: usize,
    tick: &mut dyn FnMut(),
) -> Result<(CodedSegment, SegmentReport), EncodeError> {
    let step = setup.step;
    // the automatic choice leaves the paper's setup (v1 residuals) as the paper had it,
    // as the rate-distortion optimisation does
    let automatic = options.reference_window == 0 && setup.residual_coding != ResidualCoding::V1;
    // (a spatial predictor reads no earlier frame: nothing to plan)
    let temporal = setup.candidates.iter().any(|p| !p.is_spatial());
    let w = options.reference_window;
    let plan = if temporal && (w >= 2 || automatic) {
        let max = if w == 0 {
            references::auto_max_window(traversal.order().len())
        } else {
            w
        };
        references::plan(traversal, frames.iter().copied(), max)
    } else {
        references::Plan {
            window: 1,
            candidates: Vec::new(),
        }
    };
    // (a second-order predictor reads the frame before the previous one)
    let window = if setup.candidates.iter().any(|p| p.is_second_order()) {
        plan.window.max(2)
    } else {
        plan.window
    };
    let mut enc = FrameEncoder::new(
        traversal,
        step,
        setup.origin,
        setup.spatial,
        setup.candidates.clone(),
        window,
        setup.residual_coding,
    );
    enc.plan = plan.candidates;
    enc.threads = trial_threads;
    let rdo = options.rdo && setup.residual_coding != ResidualCoding::V1;
    enc.rdo_lambda = if rdo {
        crate::quantise::rdo::RDO_LAMBDA
    } else {
        0.0
    };
    // (the paper's setup chooses frame by frame, as the paper does)
    let look = options.lookahead && setup.residual_coding != ResidualCoding::V1;
    let mut payloads = Vec::with_capacity(frames.len());
    for (j, input) in frames.iter().enumerate() {
        let f = first + j;
        let next = frames.get(j + 1).copied().filter(|_| look);
        let payload = enc.encode_frame(input, next).map_err(|e| match e {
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
            // (the trials name only kept frames)
            QuantiseError::NoReference => {
                EncodeError::InvalidOption(format!("frame {f}: its reference frame is not kept"))
            }
        })?;
        payloads.push(payload);
        tick();
    }
    let report = SegmentReport {
        residual_bits: enc.residual_bits,
        entropy_bits: enc.entropy_bits(),
        long_term_frames: enc.long_term_frames,
        quantised_trials: enc.quantised_trials,
        farthest_reference: enc.farthest_reference,
        counts: enc.counts,
    };
    Ok((CodedSegment { payloads }, report))
}

/// The container stage: signature and version, `HEAD`, `CONN`, the frame groups (a key
/// frame always opens a group), the seek index and `DEND`.
fn assemble(
    header: &Header,
    conn_payload: &[u8],
    segments: Vec<CodedSegment>,
    with_index: bool,
    stats: &mut EncodeStats,
) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&SIGNATURE);
    out.extend_from_slice(&header.version().to_le_bytes());
    write_chunk(&mut out, chunk::HEAD, &header.write());
    stats.bytes_header = out.len() + chunk::OVERHEAD;
    let conn_start = out.len();
    write_chunk(&mut out, chunk::CONN, conn_payload);
    stats.bytes_connectivity = out.len() - conn_start;
    let frames_start = out.len();
    let mut writer = FrameWriter::new();
    let mut key_offsets = Vec::with_capacity(segments.len());
    for segment in &segments {
        key_offsets.push((frames_start + writer.start_segment()) as u64);
        for p in &segment.payloads {
            writer.push(p);
        }
    }
    out.extend_from_slice(&writer.finish());
    stats.bytes_frames = out.len() - frames_start;
    let index_start = out.len();
    if with_index && key_offsets.len() > 1 {
        write_chunk(&mut out, chunk::SIDX, &index::write(&key_offsets));
        stats.bytes_index = out.len() - index_start + 8;
        write_chunk(&mut out, chunk::DEND, &(index_start as u64).to_le_bytes());
    } else {
        write_chunk(&mut out, chunk::DEND, &[]);
    }
    stats.bytes = out.len();
    out
}

/// The sequence with vertex `v` moved to index `new_index[v]` (a permutation of the
/// vertices) and the faces replaced by `faces` (already in the new numbering): what a
/// stream encoded with [`Order::Free`] decodes to, up to quantisation.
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
    Ok(Sequence::new(v, faces, positions)?
        .with_timing(seq.timing())
        .with_frame_rate(seq.frame_rate()))
}
