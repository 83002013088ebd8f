//! The `HEAD` chunk: counts, coding mode, quantisation, prediction and key-frame
//! parameters (spec `spec/README.md` section 3). Exactly [`HEAD_LEN`] bytes.

use super::bytes::{ByteReader, ByteWriter};
use crate::error::DecodeError;
use crate::predict::Predictor;
use crate::sequence::Timing;

/// How frame payloads are coded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coding {
    /// Lossless: every frame stores its `f32` coordinates as they are.
    Raw = 0,
    /// Predictive: quantised prediction residuals, entropy coded.
    Predictive = 1,
    /// The grid coding of the fast profile (format 1.1, `spec/grid.md`): positions on
    /// a fixed grid, coded losslessly with integer prediction.
    Grid = 2,
}

/// How the `CONN` chunk is coded (`HEAD` byte 18).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ConnectivityCoding {
    /// Face sizes and index deltas as varints (spec section 4.1): the fallback for a
    /// face list the compressed coder cannot represent.
    Simple = 0,
    /// The loop-machine (Edgebreaker-style) coder with degree-driven contexts (spec
    /// section 4.2).
    #[default]
    Degree = 1,
    /// No faces in the stream: its container holds them (format 1.1, spec section
    /// 4.3), and the decoder is given them. The vertices keep the input's order.
    External = 2,
}

/// How a predictive frame's residuals are entropy coded (`HEAD` byte 19; spec
/// `spec/residuals.md`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ResidualCoding {
    /// The paper's coding: per-axis order-0 models started from the previous frame's
    /// histogram, Rice escapes (spec `spec/residuals.md` section 1).
    V1 = 0,
    /// Interleaved rANS with context-modelled symbols, each residual less a per-frame
    /// share of the same coding position's residual in the previous frame and of its
    /// coded neighbours' mean residual (spec `spec/residuals.md` section 2).
    #[default]
    RansTemporal = 1,
}

impl ResidualCoding {
    /// Every residual coding, by id.
    pub const ALL: [ResidualCoding; 2] = [ResidualCoding::V1, ResidualCoding::RansTemporal];

    /// The name used on the command line and in the Python bindings.
    pub fn name(self) -> &'static str {
        match self {
            ResidualCoding::V1 => "v1",
            ResidualCoding::RansTemporal => "rans-temporal",
        }
    }

    /// Parses a name as [`ResidualCoding::name`] gives it.
    pub fn from_name(name: &str) -> Option<ResidualCoding> {
        ResidualCoding::ALL.into_iter().find(|c| c.name() == name)
    }
}

impl std::fmt::Display for ResidualCoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ResidualCoding {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ResidualCoding::from_name(s)
            .ok_or_else(|| format!("unknown residual coding {s:?} (rans-temporal or v1)"))
    }
}

/// Length of the `HEAD` payload.
pub const HEAD_LEN: usize = 64;

/// The largest reference window: a frame's reference byte counts up to 256 frames back.
pub const MAX_REFERENCE_WINDOW: u16 = 256;

/// The decoded `HEAD` chunk.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Vertices per frame.
    pub vertex_count: u32,
    /// Frames.
    pub frame_count: u32,
    /// Faces.
    pub face_count: u32,
    /// Face corners (sum of face sizes).
    pub corner_count: u32,
    /// Frame payload coding.
    pub coding: Coding,
    /// How `CONN` is coded.
    pub connectivity: ConnectivityCoding,
    /// Frame timing, if the source had one.
    pub timing: Option<Timing>,
    /// Playback rate in frames per second, if known (0 in the stream when not).
    pub frame_rate: Option<f32>,
    /// Quantisation step (predictive coding; 0 for raw).
    pub step: f64,
    /// The prediction of a region's first vertex in a spatially coded frame.
    pub origin: [f32; 3],
    /// Predictor of every key frame (always spatial).
    pub spatial_predictor: Predictor,
    /// Predictors frames may name (a frame's predictor must be in this set).
    pub predictor_set: Vec<Predictor>,
    /// Residual entropy coding.
    pub residual_coding: ResidualCoding,
    /// The farthest frame a predictive frame may predict from: 1 means the previous
    /// frame only; 2 to [`MAX_REFERENCE_WINDOW`] lets each frame name one of that many
    /// previous frames (of its segment) in its reference byte.
    pub reference_window: u16,
    /// Frames between key frames: frame `f` is a key frame when `f % K == 0`; 0 means
    /// frame 0 only (spec section 7.5).
    pub keyframe_interval: u32,
}

const FLAG_TIMING: u8 = 1;

/// The `predictor_set` field of `set`: bit `id` for every predictor.
fn predictor_bits(set: &[Predictor]) -> u16 {
    set.iter().fold(0, |bits, p| bits | 1 << p.id())
}

/// The checks of the reference window, step and origin shared by the predictive and
/// grid codings: what is wrong and its offset in `HEAD`.
fn check_grid(step: f64, origin: [f32; 3], reference_window: u16) -> Result<(), (String, usize)> {
    if !(1..=MAX_REFERENCE_WINDOW).contains(&reference_window) {
        return Err((
            format!("reference_window {reference_window} is not 1 to {MAX_REFERENCE_WINDOW}"),
            24,
        ));
    }
    if !(step.is_finite() && step > 0.0) {
        return Err((format!("step {step} is not positive and finite"), 44));
    }
    if !origin.iter().all(|c| c.is_finite()) {
        return Err(("origin is not finite".into(), 52));
    }
    Ok(())
}

impl Header {
    /// The smallest format version that holds this header's codings: 1.1 for external
    /// connectivity, else 1.0.
    pub fn version(&self) -> u16 {
        if self.connectivity == ConnectivityCoding::External || self.coding == Coding::Grid {
            super::VERSION_1_1
        } else {
            super::VERSION_1_0
        }
    }

    /// Serialises to the `HEAD` payload.
    pub fn write(&self) -> Vec<u8> {
        let mut w = ByteWriter::default();
        let predictive = self.coding == Coding::Predictive;
        w.u32(self.vertex_count);
        w.u32(self.frame_count);
        w.u32(self.face_count);
        w.u32(self.corner_count);
        w.u8(self.coding as u8);
        w.u8(if self.timing.is_some() {
            FLAG_TIMING
        } else {
            0
        });
        w.u8(self.connectivity as u8);
        w.u8(if predictive {
            self.residual_coding as u8
        } else {
            0
        });
        w.u8(if predictive {
            self.spatial_predictor.id()
        } else {
            0
        });
        w.u8(0);
        w.u16(if predictive {
            predictor_bits(&self.predictor_set)
        } else {
            0
        });
        w.u16(if self.coding == Coding::Raw {
            1
        } else {
            self.reference_window
        });
        w.u16(0);
        w.u32(self.keyframe_interval);
        let t = self.timing.unwrap_or(Timing {
            start: 0.0,
            step: 0.0,
        });
        w.f32(t.start);
        w.f32(t.step);
        w.f32(self.frame_rate.unwrap_or(0.0));
        w.f64(self.step);
        for c in self.origin {
            w.f32(c);
        }
        debug_assert_eq!(w.bytes.len(), HEAD_LEN);
        w.bytes
    }

    /// Frame `f` is a key frame: the first of a segment.
    pub fn is_key_frame(&self, f: u32) -> bool {
        f == 0 || (self.keyframe_interval > 0 && f.is_multiple_of(self.keyframe_interval))
    }

    /// The key frame at or before frame `f`.
    pub fn key_frame_before(&self, f: u32) -> u32 {
        match self.keyframe_interval {
            0 => 0,
            k => f - f % k,
        }
    }

    /// How many segments (key frames) the stream has.
    pub fn segment_count(&self) -> u32 {
        match self.keyframe_interval {
            0 => 1,
            k => self.frame_count.div_ceil(k),
        }
    }

    /// Parses and validates a `HEAD` payload starting at stream offset `offset`.
    pub fn read(payload: &[u8], offset: usize) -> Result<Header, DecodeError> {
        let bad = |what: String, at: usize| DecodeError::Format {
            what,
            offset: offset + at,
        };
        if payload.len() != HEAD_LEN {
            return Err(bad(
                format!("HEAD is {} bytes long; {HEAD_LEN} expected", payload.len()),
                0,
            ));
        }
        let mut r = ByteReader::new(payload, offset, "HEAD");
        let vertex_count = r.u32()?;
        let frame_count = r.u32()?;
        let face_count = r.u32()?;
        let corner_count = r.u32()?;
        let coding = match r.u8()? {
            0 => Coding::Raw,
            1 => Coding::Predictive,
            2 => Coding::Grid,
            c => return Err(bad(format!("unknown coding {c}"), 16)),
        };
        let flags = r.u8()?;
        if flags & !FLAG_TIMING != 0 {
            return Err(bad(format!("unknown flags 0x{flags:02x}"), 17));
        }
        let connectivity = match r.u8()? {
            0 => ConnectivityCoding::Simple,
            1 => ConnectivityCoding::Degree,
            2 => ConnectivityCoding::External,
            c => return Err(bad(format!("unknown conn_coding {c}"), 18)),
        };
        let residual_coding = match r.u8()? {
            0 => ResidualCoding::V1,
            1 if coding == Coding::Predictive => ResidualCoding::RansTemporal,
            c => return Err(bad(format!("unknown residual_coding {c}"), 19)),
        };
        let spatial_id = r.u8()?;
        if r.u8()? != 0 {
            return Err(bad("reserved byte 21 is not zero".into(), 21));
        }
        let set_bits = r.u16()?;
        let reference_window = r.u16()?;
        if r.u16()? != 0 {
            return Err(bad("reserved bytes 26-27 are not zero".into(), 26));
        }
        let keyframe_interval = r.u32()?;
        let start = r.f32()?;
        let tstep = r.f32()?;
        let fps = r.f32()?;
        let step = r.f64()?;
        let origin = [r.f32()?, r.f32()?, r.f32()?];
        if vertex_count == 0 {
            return Err(bad("vertex_count is 0".into(), 0));
        }
        if frame_count == 0 {
            return Err(bad("frame_count is 0".into(), 4));
        }
        let timing = if flags & FLAG_TIMING != 0 {
            if !start.is_finite() || !tstep.is_finite() {
                return Err(bad("timing is not finite".into(), 32));
            }
            Some(Timing { start, step: tstep })
        } else {
            None
        };
        if !(fps == 0.0 || (fps.is_finite() && fps > 0.0)) {
            return Err(bad(format!("frame_rate {fps} is not 0 or positive"), 40));
        }
        let frame_rate = (fps > 0.0).then_some(fps);
        let (spatial_predictor, predictor_set) = match coding {
            Coding::Raw => {
                if spatial_id != 0 || set_bits != 0 || step != 0.0 || reference_window != 1 {
                    return Err(bad("raw coding with prediction parameters set".into(), 19));
                }
                (Predictor::Parallelogram, Vec::new())
            }
            Coding::Grid => {
                if spatial_id != 0 || set_bits != 0 {
                    return Err(bad("grid coding with predictors set".into(), 20));
                }
                check_grid(step, origin, reference_window).map_err(|(w, at)| bad(w, at))?;
                (Predictor::Parallelogram, Vec::new())
            }
            Coding::Predictive => {
                let sp = Predictor::from_id(spatial_id)
                    .filter(|p| p.is_spatial())
                    .ok_or_else(|| {
                        bad(format!("spatial_predictor {spatial_id} is not spatial"), 20)
                    })?;
                let set: Vec<Predictor> = Predictor::ALL
                    .into_iter()
                    .filter(|p| set_bits & (1 << p.id()) != 0)
                    .collect();
                if set.is_empty() || predictor_bits(&set) != set_bits {
                    return Err(bad(
                        format!("predictor_set 0x{set_bits:04x} is invalid"),
                        22,
                    ));
                }
                check_grid(step, origin, reference_window).map_err(|(w, at)| bad(w, at))?;
                (sp, set)
            }
        };
        Ok(Header {
            vertex_count,
            frame_count,
            face_count,
            corner_count,
            coding,
            connectivity,
            timing,
            frame_rate,
            step,
            origin,
            spatial_predictor,
            predictor_set,
            residual_coding,
            reference_window,
            keyframe_interval,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::ResidualCoding;

    #[test]
    fn residual_coding_names_parse_back_and_the_list_is_in_id_order() {
        for (id, c) in ResidualCoding::ALL.into_iter().enumerate() {
            assert_eq!(c as usize, id);
            assert_eq!(ResidualCoding::from_name(c.name()), Some(c));
            assert_eq!(c.to_string().parse::<ResidualCoding>(), Ok(c));
        }
        assert_eq!(ResidualCoding::from_name("huffman"), None);
        assert!("rans".parse::<ResidualCoding>().is_err());
    }
}
