//! The per-frame predictive loop, shared by the encoder and the decoder: visit the
//! vertices in traversal order, predict each from reconstructed positions, and
//! quantise (encoder) or apply (decoder) its residual.

use crate::predict::{self, BlendState, Predictor, Support};
use crate::quant;
use crate::traversal::Traversal;

/// Reconstructed positions of the previous and the current frame, in `f64`.
#[derive(Clone, Debug)]
pub(crate) struct FrameState {
    pub prev: Vec<f64>,
    pub cur: Vec<f64>,
    /// True once a frame has been reconstructed (so `prev` is meaningful after a swap).
    pub has_prev: bool,
}

impl FrameState {
    pub fn new(vertex_count: usize) -> Self {
        FrameState {
            prev: vec![0.0; vertex_count * 3],
            cur: vec![0.0; vertex_count * 3],
            has_prev: false,
        }
    }

    /// Makes the current frame the previous one.
    pub fn advance(&mut self) {
        std::mem::swap(&mut self.prev, &mut self.cur);
        self.has_prev = true;
    }
}

/// The parameters of one frame's prediction.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FrameParams {
    pub predictor: Predictor,
    pub step: f64,
    pub origin: [f64; 3],
}

#[inline]
fn predict_one(
    params: &FrameParams,
    traversal: &Traversal,
    i: usize,
    prev: &[f64],
    cur: &[f64],
) -> [f64; 3] {
    let s = Support {
        vertex: traversal.order()[i],
        stencil: traversal.stencils()[i],
        neighbours: traversal.coded_neighbours(i),
    };
    if params.predictor.is_spatial() {
        predict::predict_spatial(params.predictor, &s, cur, params.origin)
    } else {
        predict::predict_temporal(params.predictor, &s, prev, cur)
    }
}

/// Why a frame cannot be quantised with the chosen step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum QuantiseError {
    /// A residual of this vertex exceeds [`quant::MAX_RESIDUAL`] steps.
    ResidualRange(usize),
    /// A reconstruction of this vertex falls outside the `f32` range.
    Overflow(usize),
}

/// Encoder side: predicts, quantises and reconstructs every vertex of `input` into
/// `cur`; returns the residuals in coding order (x, y, z per vertex), or the vertex
/// where the step does not work.
pub(crate) fn quantise_frame(
    params: &FrameParams,
    traversal: &Traversal,
    input: &[f32],
    prev: &[f64],
    cur: &mut [f64],
    residuals: &mut Vec<i32>,
    blend: &mut BlendState,
) -> Result<(), QuantiseError> {
    residuals.clear();
    let adaptive = params.predictor == Predictor::Blend;
    for (i, &v) in traversal.order().iter().enumerate() {
        let pred = if adaptive {
            blend.predict(traversal, i, prev, cur)
        } else {
            predict_one(params, traversal, i, prev, cur)
        };
        let base = v as usize * 3;
        for k in 0..3 {
            let d = f64::from(input[base + k]) - pred[k];
            let q =
                quant::quantise(d, params.step).ok_or(QuantiseError::ResidualRange(v as usize))?;
            let r = quant::reconstruct(pred[k], q, params.step);
            // the decoder outputs f32 and rejects non-finite values
            if !(r as f32).is_finite() {
                return Err(QuantiseError::Overflow(v as usize));
            }
            residuals.push(q);
            cur[base + k] = r;
        }
        if adaptive {
            blend.record(v, cur);
        }
    }
    if adaptive {
        blend.end_frame();
    }
    Ok(())
}

/// Decoder side: reconstructs every vertex into `cur` from residuals in coding order.
pub(crate) fn reconstruct_frame(
    params: &FrameParams,
    traversal: &Traversal,
    residuals: &[i32],
    prev: &[f64],
    cur: &mut [f64],
    blend: &mut BlendState,
) {
    let adaptive = params.predictor == Predictor::Blend;
    for (i, (&v, r)) in traversal
        .order()
        .iter()
        .zip(residuals.chunks_exact(3))
        .enumerate()
    {
        let pred = if adaptive {
            blend.predict(traversal, i, prev, cur)
        } else {
            predict_one(params, traversal, i, prev, cur)
        };
        let base = v as usize * 3;
        for k in 0..3 {
            cur[base + k] = quant::reconstruct(pred[k], r[k], params.step);
        }
        if adaptive {
            blend.record(v, cur);
        }
    }
    if adaptive {
        blend.end_frame();
    }
}
