//! The decoder's frame stage: a frame payload's predictor and reference, its residuals
//! through the residual coding, then reconstruction (prediction plus the dequantised
//! residuals) into `f32` output; a key frame resets everything adaptive.

use crate::error::DecodeError;
use crate::format::header::{Coding, Header};
use crate::frame::{self, FrameParams, FrameState};
use crate::grid::{GridResiduals, SegmentState, Stencil};
use crate::predict::Predictor;
use crate::residual::ResidualState;
use crate::sequence::Connectivity;
use crate::traversal::Traversal;
use std::sync::Arc;

/// The state after `HEAD` and `CONN`: everything frames need.
#[derive(Clone, Debug)]
pub(super) struct FrameDecoder {
    pub(super) header: Header,
    pub(super) connectivity: Connectivity,
    /// Shared by the copies that decode segments on other threads (with the supports
    /// and parallelograms it builds on first use).
    pub(super) traversal: Option<Arc<Traversal>>,
    pub(super) state: FrameState,
    /// The residual coding's state (reset at every key frame).
    pub(super) residual: ResidualState,
    pub(super) residuals: Vec<i32>,
    pub(super) frames_decoded: u32,
    /// The key frame of the segment being decoded.
    pub(super) segment_start: u32,
    pub(super) last_predictor: Option<Predictor>,
    /// How many frames back the last predictive frame predicted from.
    pub(super) last_reference: Option<usize>,
    /// When set, predictive frames stop after the entropy stage and leave their
    /// residuals in `pending` (the pipelined [`decode`] reconstructs them elsewhere).
    pub(super) defer_reconstruction: bool,
    pub(super) pending: Option<DecodedResiduals>,
    /// The same for grid frames: the frame after its entropy stage, whether it is a
    /// key frame, and residual buffers to reuse.
    pub(super) pending_grid: Option<(bool, GridResiduals)>,
    pub(super) grid_buffers: Vec<Vec<crate::grid::P>>,
    /// The grid coding's stencil and segment state (grid streams only).
    pub(super) grid: Option<GridDecoder>,
}

/// What a grid stream's frames need (spec `spec/grid.md`).
#[derive(Clone, Debug)]
pub(super) struct GridDecoder {
    /// Shared by the copies that decode segments on other threads; `None` in a parser
    /// that starts a segment's entropy stage while another thread still decodes the
    /// connectivity (`parallel::decode_with_early_start`): the entropy stage needs only
    /// the vertex count.
    pub(super) stencil: Option<Arc<Stencil>>,
    pub(super) segment: SegmentState,
}

/// One frame's payload and the stream offset of its first byte.
#[derive(Clone, Copy, Debug)]
pub(super) struct FramePayload<'a> {
    pub(super) bytes: &'a [u8],
    pub(super) offset: usize,
}

/// The reconstruction state a segment starts from: no frame yet, room for the frames
/// the header lets a frame predict from (a second-order predictor reads the frame
/// before the previous one).
pub(super) fn fresh_state(header: &Header, predictive: bool) -> FrameState {
    let v = if predictive {
        header.vertex_count as usize
    } else {
        0
    };
    let second_order = header.predictor_set.iter().any(|p| p.is_second_order());
    FrameState::new(v).with_window(usize::from(header.reference_window).max(if second_order {
        2
    } else {
        1
    }))
}

impl FrameDecoder {
    /// The frames' state after `CONN`: `grid` is `Some` for a grid stream (with its
    /// stencil, or `None` for the entropy stage alone), `traversal` for a predictive one.
    pub(super) fn new(
        header: Header,
        connectivity: Connectivity,
        traversal: Option<Arc<Traversal>>,
        grid: Option<Option<Arc<Stencil>>>,
    ) -> Self {
        let residual = ResidualState::new(
            header.residual_coding,
            traversal.as_ref().map_or(0, |t| t.order().len()),
        );
        FrameDecoder {
            state: fresh_state(&header, traversal.is_some()),
            grid: grid.map(|stencil| GridDecoder {
                segment: SegmentState::new(usize::from(header.reference_window)),
                stencil,
            }),
            header,
            connectivity,
            traversal,
            residual,
            residuals: Vec::new(),
            frames_decoded: 0,
            segment_start: 0,
            last_predictor: None,
            last_reference: None,
            defer_reconstruction: false,
            pending: None,
            pending_grid: None,
            grid_buffers: Vec::new(),
        }
    }

    pub(super) fn frame_len(&self) -> usize {
        self.header.vertex_count as usize * 3
    }

    /// A key frame: everything adaptive starts afresh, as at frame 0 (spec section 7.5).
    pub(super) fn start_segment(&mut self) {
        self.segment_start = self.frames_decoded;
        let n = self.traversal.as_ref().map_or(0, |t| t.order().len());
        self.residual = ResidualState::new(self.header.residual_coding, n);
        // (with the reconstruction deferred, the other thread resets its own state)
        if !self.defer_reconstruction {
            self.state = fresh_state(&self.header, self.traversal.is_some());
        }
        self.last_predictor = None;
        self.last_reference = None;
        if let Some(g) = &mut self.grid {
            g.segment = SegmentState::new(usize::from(self.header.reference_window));
        }
    }

    pub(super) fn decode_frame(
        &mut self,
        fram: FramePayload<'_>,
        out: &mut [f32],
    ) -> Result<(), DecodeError> {
        if out.len() != self.frame_len() {
            return Err(DecodeError::Usage(format!(
                "output buffer holds {} floats; a frame needs {}",
                out.len(),
                self.frame_len()
            )));
        }
        match self.header.coding {
            Coding::Raw => self.decode_raw(fram, out)?,
            Coding::Predictive => self.decode_predictive(fram, out)?,
            Coding::Grid => self.decode_grid(fram, out)?,
        }
        self.frames_decoded += 1;
        Ok(())
    }

    fn decode_grid(&mut self, fram: FramePayload<'_>, out: &mut [f32]) -> Result<(), DecodeError> {
        let Some(g) = &mut self.grid else {
            return Err(DecodeError::Usage("not a grid stream".into()));
        };
        let grid = (self.header.origin, self.header.step);
        if self.defer_reconstruction {
            let key = self.frames_decoded == self.segment_start;
            let buffer = self.grid_buffers.pop().unwrap_or_default();
            let frame = crate::grid::decode_entropy(
                self.header.vertex_count as usize,
                &mut g.segment,
                fram.bytes,
                fram.offset,
                buffer,
            )?;
            self.pending_grid = Some((key, frame));
            return Ok(());
        }
        let Some(stencil) = &g.stencil else {
            return Err(DecodeError::Usage(
                "a grid frame before its connectivity".into(),
            ));
        };
        let back =
            crate::grid::decode_frame(stencil, &mut g.segment, fram.bytes, fram.offset, grid, out)?;
        self.last_reference = Some(back.max(1));
        Ok(())
    }

    fn decode_raw(&mut self, fram: FramePayload<'_>, out: &mut [f32]) -> Result<(), DecodeError> {
        if fram.bytes.len() != out.len() * 4 {
            return Err(DecodeError::Format {
                what: format!(
                    "raw frame {} holds {} bytes; {} expected",
                    self.frames_decoded,
                    fram.bytes.len(),
                    out.len() * 4
                ),
                offset: fram.offset,
            });
        }
        for (o, b) in out.iter_mut().zip(fram.bytes.chunks_exact(4)) {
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

    fn decode_predictive(
        &mut self,
        fram: FramePayload<'_>,
        out: &mut [f32],
    ) -> Result<(), DecodeError> {
        let Some(traversal) = &self.traversal else {
            return Err(DecodeError::Usage("not a predictive stream".into()));
        };
        let at = fram.offset;
        let Some((&id, payload)) = fram.bytes.split_first() else {
            return Err(DecodeError::Truncated {
                what: "a frame's predictor id",
                offset: at,
            });
        };
        let f = self.frames_decoded;
        // frames since the segment's key frame: what a frame may predict from
        let local = f - self.segment_start;
        // long-term references: bit 7 of the id byte says that a reference byte follows
        let window = u32::from(self.header.reference_window);
        let (id, long) = if window > 1 {
            (id & 0x7f, id & 0x80 != 0)
        } else {
            (id, false)
        };
        let predictor = Predictor::from_id(id).filter(|p| {
            if local == 0 {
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
        let (reference, payload, skip) = if long {
            let Some((&r, rest)) = payload.split_first() else {
                return Err(DecodeError::Truncated {
                    what: "a frame's reference",
                    offset: at + 1,
                });
            };
            let distance = u32::from(r) + 2;
            let reach = local.min(window);
            if distance > reach {
                return Err(DecodeError::Format {
                    what: format!(
                        "frame {f} predicts from {distance} frames back; at most {reach} possible"
                    ),
                    offset: at + 1,
                });
            }
            (distance as usize, rest, 2)
        } else {
            (1, payload, 1)
        };
        if predictor.is_second_order() && (local < 2 || reference != 1) {
            return Err(DecodeError::Format {
                what: format!(
                    "frame {f} names {} (the third frame of a segment and later, from the \
                     previous frame only)",
                    predictor.name()
                ),
                offset: at,
            });
        }
        self.residual
            .decode(traversal, payload, at + skip, &mut self.residuals)?;
        let frame = DecodedResiduals {
            frame: f,
            key: local == 0,
            offset: at,
            predictor,
            reference,
            residuals: std::mem::take(&mut self.residuals),
        };
        if self.defer_reconstruction {
            self.pending = Some(frame);
            return Ok(());
        }
        let result = frame.reconstruct(&self.header, traversal, &mut self.state, out);
        self.residuals = frame.residuals;
        result?;
        self.last_predictor = Some(predictor);
        self.last_reference = Some(reference);
        Ok(())
    }
}

/// One predictive frame after the entropy stage: what reconstruction needs.
#[derive(Clone, Debug)]
pub(super) struct DecodedResiduals {
    pub(super) frame: u32,
    /// The frame is a key frame (the first of its segment).
    pub(super) key: bool,
    /// Stream offset of the frame's payload (for errors).
    pub(super) offset: usize,
    pub(super) predictor: Predictor,
    /// How many frames back the frame predicts from (1: the previous frame).
    pub(super) reference: usize,
    pub(super) residuals: Vec<i32>,
}

impl DecodedResiduals {
    /// The reconstruction stage: predicts and applies the residuals into `state`, writes
    /// the frame to `out` and advances `state`.
    pub(super) fn reconstruct(
        &self,
        header: &Header,
        traversal: &Traversal,
        state: &mut FrameState,
        out: &mut [f32],
    ) -> Result<(), DecodeError> {
        let (f, at) = (self.frame, self.offset);
        let params = FrameParams {
            predictor: self.predictor,
            step: header.step,
            origin: header.origin.map(f64::from),
        };
        frame::reconstruct_frame(&params, traversal, &self.residuals, state, self.reference)
            .map_err(|e| DecodeError::Format {
                what: match e {
                    frame::QuantiseError::NoReference => {
                        format!("frame {f} predicts from a frame the decoder does not keep")
                    }
                    _ => format!("frame {f} has fewer residuals than vertices"),
                },
                offset: at,
            })?;
        // one test for the whole frame, so that the conversion loop vectorises
        let mut finite = true;
        for (o, &c) in out.iter_mut().zip(&state.cur) {
            let x = c as f32;
            finite &= x.is_finite();
            *o = x;
        }
        if !finite {
            return Err(DecodeError::Format {
                what: format!("frame {f} decodes to a non-finite coordinate"),
                offset: at,
            });
        }
        state.advance();
        Ok(())
    }
}
