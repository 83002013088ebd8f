//! The `HEAD` chunk: counts, coding mode, quantisation and prediction parameters.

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
}

/// The traversal that orders the vertices (`HEAD` byte 18).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TraversalKind {
    /// Breadth-first region growing (paper section 2), seeds in triangle order.
    #[default]
    RegionGrowing = 0,
    /// The triangles in the order the connectivity decoder produced their faces, each
    /// new vertex coded when its first triangle comes (spec section 5.1; bitstream
    /// version 3).
    DecodingOrder = 1,
}

impl TraversalKind {
    /// The name used by the CLI and the Python bindings.
    pub fn name(self) -> &'static str {
        match self {
            TraversalKind::RegionGrowing => "region-growing",
            TraversalKind::DecodingOrder => "decoding-order",
        }
    }

    /// The kind of a [`TraversalKind::name`].
    pub fn from_name(name: &str) -> Option<TraversalKind> {
        [TraversalKind::RegionGrowing, TraversalKind::DecodingOrder]
            .into_iter()
            .find(|k| k.name() == name)
    }
}

/// How the `CONN` chunk is coded (`HEAD` byte 21; bitstream version 2 and later).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ConnectivityCoding {
    /// Version 1's coding: face sizes and index deltas as varints.
    Simple = 0,
    /// The loop-machine (Edgebreaker-style) coder of spec section 4.2.
    Compressed = 1,
    /// The same loop machine with degree-driven symbol contexts (spec section 4.2.7;
    /// bitstream version 3).
    #[default]
    Degree = 2,
}

/// How a predictive frame's residuals are entropy coded (`HEAD` offset 22, a `u16`;
/// reserved and 0 in bitstream version 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ResidualCoding {
    /// Version 1: per-axis 8-symbol models started from the previous frame's
    /// histogram, Rice escapes (spec `spec/README.md`).
    #[default]
    V1 = 0,
    /// Context-adaptive magnitude models (spec `spec/prediction-v2.md`).
    Context = 1,
    /// Table-driven interleaved rANS with count-driven tables (spec
    /// `spec/residuals-rans.md`; bitstream version 3).
    Rans = 2,
    /// The rANS coding of each residual less a share of its coded neighbours' mean
    /// residual, the share chosen per frame (spec `spec/residuals-rans.md` section 7;
    /// bitstream version 4).
    RansNeighbour = 3,
    /// Residual coding 3 of each residual less, first, a share of the same coding
    /// position's residual in the previous frame, the share chosen per frame (spec
    /// `spec/residuals-rans.md` section 8; bitstream version 10).
    RansTemporal = 4,
}

impl ResidualCoding {
    /// Every residual coding, by id.
    pub const ALL: [ResidualCoding; 5] = [
        ResidualCoding::V1,
        ResidualCoding::Context,
        ResidualCoding::Rans,
        ResidualCoding::RansNeighbour,
        ResidualCoding::RansTemporal,
    ];

    /// The name used on the command line and in the Python bindings.
    pub fn name(self) -> &'static str {
        match self {
            ResidualCoding::V1 => "v1",
            ResidualCoding::Context => "context",
            ResidualCoding::Rans => "rans",
            ResidualCoding::RansNeighbour => "rans-neighbour",
            ResidualCoding::RansTemporal => "rans-temporal",
        }
    }

    /// Parses a name as [`ResidualCoding::name`] gives it.
    pub fn from_name(name: &str) -> Option<ResidualCoding> {
        ResidualCoding::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// Length of the `HEAD` payload in bitstream version 1 (and later, without long-term
/// references).
pub const HEAD_LEN: usize = 52;

/// Length of the `HEAD` payload with long-term references (`flags` bit 1, bitstream
/// version 5): [`HEAD_LEN`] and the `u16` reference window.
pub const HEAD_LEN_REFERENCES: usize = HEAD_LEN + 2;

/// Length the `predictor_set_high` byte adds to the `HEAD` payload (`flags` bit 2,
/// bitstream version 7): predictors with ids 8 to 15.
pub const HEAD_LEN_PREDICTORS_HIGH: usize = 1;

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
    /// Vertex order.
    pub traversal: TraversalKind,
    /// How `CONN` is coded (always `Simple` in version 1 streams).
    pub connectivity: ConnectivityCoding,
    /// Frame timing, if the source had one.
    pub timing: Option<Timing>,
    /// Quantisation step (predictive coding; 0 for raw).
    pub step: f64,
    /// The prediction of a region's first vertex in a spatially coded frame.
    pub origin: [f32; 3],
    /// Predictor of frame 0 (always spatial).
    pub spatial_predictor: Predictor,
    /// Predictors frames may name (a frame's predictor must be in this set).
    pub predictor_set: Vec<Predictor>,
    /// Residual entropy coding (version 2 and later; [`ResidualCoding::V1`] in version 1).
    pub residual_coding: ResidualCoding,
    /// The farthest frame a predictive frame may predict from: 1 (every version) means
    /// the previous frame only; 2 to [`MAX_REFERENCE_WINDOW`] (bitstream version 5,
    /// `flags` bit 1) lets each frame name one of that many previous frames in its
    /// reference byte.
    pub reference_window: u16,
    /// The frames travel in `FGRP` chunks of one or more frames each instead of one
    /// `FRAM` chunk per frame (bitstream version 11, `flags` bit 3; spec `spec/README.md`
    /// section 7.4).
    pub frame_groups: bool,
}

const FLAG_TIMING: u8 = 1;
const FLAG_REFERENCES: u8 = 2;
const FLAG_PREDICTORS_HIGH: u8 = 4;
const FLAG_FRAME_GROUPS: u8 = 8;

/// The `predictor_set` bytes of `set`: bit `id` of the low byte for ids below 8, bit
/// `id - 8` of the high byte for ids 8 to 15.
fn predictor_bits(set: &[Predictor]) -> (u8, u8) {
    set.iter().fold((0, 0), |(low, high), p| match p.id() {
        id @ 0..=7 => (low | 1 << id, high),
        id => (low, high | 1 << (id - 8)),
    })
}

impl Header {
    /// Serialises to the `HEAD` payload.
    pub fn write(&self) -> Vec<u8> {
        let mut w = ByteWriter::default();
        w.u32(self.vertex_count);
        w.u32(self.frame_count);
        w.u32(self.face_count);
        w.u32(self.corner_count);
        w.u8(self.coding as u8);
        let references = self.coding == Coding::Predictive && self.reference_window > 1;
        let (set, set_high) = if self.coding == Coding::Predictive {
            predictor_bits(&self.predictor_set)
        } else {
            (0, 0)
        };
        w.u8(if self.timing.is_some() {
            FLAG_TIMING
        } else {
            0
        } | if references { FLAG_REFERENCES } else { 0 }
            | if set_high != 0 {
                FLAG_PREDICTORS_HIGH
            } else {
                0
            }
            | if self.frame_groups {
                FLAG_FRAME_GROUPS
            } else {
                0
            });
        w.u8(self.traversal as u8);
        w.u8(match self.coding {
            Coding::Raw => 0,
            Coding::Predictive => self.spatial_predictor.id(),
        });
        w.u8(set);
        w.u8(self.connectivity as u8);
        w.u16(self.residual_coding as u16);
        let t = self.timing.unwrap_or(Timing {
            start: 0.0,
            step: 0.0,
        });
        w.f32(t.start);
        w.f32(t.step);
        w.f64(self.step);
        for c in self.origin {
            w.f32(c);
        }
        debug_assert_eq!(w.bytes.len(), HEAD_LEN);
        if references {
            w.u16(self.reference_window);
        }
        if set_high != 0 {
            w.u8(set_high);
        }
        w.bytes
    }

    /// Parses and validates a `HEAD` payload of a stream of bitstream `version`,
    /// starting at stream offset `offset`.
    pub fn read(payload: &[u8], offset: usize, version: u16) -> Result<Header, DecodeError> {
        let bad = |what: String, at: usize| DecodeError::Format {
            what,
            offset: offset + at,
        };
        // flags (offset 17) say whether the reference window follows the 52 bytes
        let known_flags = match version {
            11.. => FLAG_TIMING | FLAG_REFERENCES | FLAG_PREDICTORS_HIGH | FLAG_FRAME_GROUPS,
            7.. => FLAG_TIMING | FLAG_REFERENCES | FLAG_PREDICTORS_HIGH,
            5.. => FLAG_TIMING | FLAG_REFERENCES,
            _ => FLAG_TIMING,
        };
        // (flags first: they say how long the payload is)
        if let Some(&flags) = payload.get(17) {
            if flags & !known_flags != 0 {
                return Err(bad(format!("unknown flags 0x{flags:02x}"), 17));
            }
        }
        let flag =
            |bit: u8, since: u16| version >= since && payload.get(17).is_some_and(|f| f & bit != 0);
        let references = flag(FLAG_REFERENCES, 5);
        let predictors_high = flag(FLAG_PREDICTORS_HIGH, 7);
        let frame_groups = flag(FLAG_FRAME_GROUPS, 11);
        let expected = if references {
            HEAD_LEN_REFERENCES
        } else {
            HEAD_LEN
        } + if predictors_high {
            HEAD_LEN_PREDICTORS_HIGH
        } else {
            0
        };
        if payload.len() != expected {
            return Err(bad(
                format!(
                    "HEAD is {} bytes long; {expected} expected{}{}",
                    payload.len(),
                    if references {
                        " with long-term references"
                    } else {
                        ""
                    },
                    if predictors_high {
                        " with predictor_set_high"
                    } else {
                        ""
                    }
                ),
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
            c => return Err(bad(format!("unknown coding {c}"), 16)),
        };
        let flags = r.u8()?;
        let traversal = match (version, r.u8()?) {
            (_, 0) => TraversalKind::RegionGrowing,
            (3.., 1) if coding == Coding::Predictive => TraversalKind::DecodingOrder,
            (3.., 1) => return Err(bad("raw coding with traversal 1".into(), 18)),
            (_, t) => return Err(bad(format!("unknown traversal {t}"), 18)),
        };
        let spatial_id = r.u8()?;
        let set_bits = r.u8()?;
        let conn = r.u8()?;
        let connectivity = match (version, conn) {
            (_, 0) => ConnectivityCoding::Simple,
            (2.., 1) => ConnectivityCoding::Compressed,
            (3.., 2) => ConnectivityCoding::Degree,
            (1, _) => return Err(bad("reserved bytes are not zero".into(), 21)),
            (_, c) => return Err(bad(format!("unknown conn_coding {c}"), 21)),
        };
        let residual_coding = match (version, r.u16()?) {
            (_, 0) => ResidualCoding::V1,
            (2.., 1) if coding == Coding::Predictive => ResidualCoding::Context,
            (3.., 2) if coding == Coding::Predictive => ResidualCoding::Rans,
            (4.., 3) if coding == Coding::Predictive => ResidualCoding::RansNeighbour,
            (10.., 4) if coding == Coding::Predictive => ResidualCoding::RansTemporal,
            (1, _) => return Err(bad("reserved bytes are not zero".into(), 22)),
            (_, c) => return Err(bad(format!("unknown residual_coding {c}"), 22)),
        };
        let start = r.f32()?;
        let tstep = r.f32()?;
        let step = r.f64()?;
        let origin = [r.f32()?, r.f32()?, r.f32()?];
        let reference_window = if references {
            let w = r.u16()?;
            if coding != Coding::Predictive {
                return Err(bad("raw coding with long-term references".into(), 17));
            }
            if !(2..=MAX_REFERENCE_WINDOW).contains(&w) {
                return Err(bad(
                    format!("reference_window {w} is not 2 to {MAX_REFERENCE_WINDOW}"),
                    52,
                ));
            }
            w
        } else {
            1
        };
        let set_high = if predictors_high {
            let at = if references {
                HEAD_LEN_REFERENCES
            } else {
                HEAD_LEN
            };
            let high = r.u8()?;
            if coding != Coding::Predictive {
                return Err(bad("raw coding with predictor_set_high".into(), 17));
            }
            if high == 0 {
                return Err(bad("predictor_set_high is 0 with its flag set".into(), at));
            }
            high
        } else {
            0
        };
        if vertex_count == 0 {
            return Err(bad("vertex_count is 0".into(), 0));
        }
        if frame_count == 0 {
            return Err(bad("frame_count is 0".into(), 4));
        }
        let timing = if flags & FLAG_TIMING != 0 {
            if !start.is_finite() || !tstep.is_finite() {
                return Err(bad("timing is not finite".into(), 24));
            }
            Some(Timing { start, step: tstep })
        } else {
            None
        };
        let (spatial_predictor, predictor_set) = match coding {
            Coding::Raw => {
                if spatial_id != 0 || set_bits != 0 || set_high != 0 || step != 0.0 {
                    return Err(bad("raw coding with prediction parameters set".into(), 19));
                }
                (Predictor::Parallelogram, Vec::new())
            }
            Coding::Predictive => {
                let sp = Predictor::from_id(spatial_id)
                    .filter(|p| p.is_spatial())
                    .ok_or_else(|| {
                        bad(format!("spatial_predictor {spatial_id} is not spatial"), 19)
                    })?;
                // multi-parallelogram (id 10) is a version 9 predictor
                if version < 9 && sp == Predictor::MultiParallelogram {
                    return Err(bad(
                        format!("spatial_predictor {spatial_id} needs bitstream version 9"),
                        19,
                    ));
                }
                let set: Vec<Predictor> = Predictor::ALL
                    .into_iter()
                    .filter(|p| match p.id() {
                        id @ 0..=7 => set_bits & (1 << id) != 0,
                        id => set_high & (1 << (id - 8)) != 0,
                    })
                    .collect();
                let known = predictor_bits(&set);
                // mvavg2 (id 7) is a version 6 predictor, mvrot-fast (id 9) a version 8
                // one, multi-parallelogram (id 10) a version 9 one (ids 8 and up need
                // version 7's flag, checked above)
                let too_new = (version < 6 && set.iter().any(|p| p.is_second_order()))
                    || (version < 8 && set.contains(&Predictor::MvrotFast))
                    || (version < 9 && set.contains(&Predictor::MultiParallelogram));
                if set.is_empty() || known != (set_bits, set_high) || too_new {
                    return Err(bad(
                        if set_high == 0 {
                            format!("predictor_set 0x{set_bits:02x} is invalid")
                        } else {
                            format!(
                                "predictor_set 0x{set_bits:02x} with predictor_set_high 0x{set_high:02x} is invalid"
                            )
                        },
                        20,
                    ));
                }
                if !(step.is_finite() && step > 0.0) {
                    return Err(bad(format!("step {step} is not positive and finite"), 32));
                }
                if !origin.iter().all(|c| c.is_finite()) {
                    return Err(bad("origin is not finite".into(), 40));
                }
                (sp, set)
            }
        };
        Ok(Header {
            vertex_count,
            frame_count,
            face_count,
            corner_count,
            coding,
            traversal,
            connectivity,
            timing,
            step,
            origin,
            spatial_predictor,
            predictor_set,
            residual_coding,
            reference_window,
            frame_groups,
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
        }
        assert_eq!(
            ResidualCoding::from_name("rans-temporal"),
            Some(ResidualCoding::RansTemporal)
        );
        assert_eq!(ResidualCoding::from_name("huffman"), None);
    }
}
