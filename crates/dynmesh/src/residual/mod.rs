//! The residual coding stage (spec `spec/residuals.md`): how a frame's quantised
//! residuals are entropy coded, and the state each coding carries from frame to frame
//! within a segment.
//!
//! [`order0`] is the paper's coding (`residual_coding = 0`): per-axis adaptive order-0
//! models started from the previous frame's histogram, Rice escapes. [`rans`] is the
//! default (`residual_coding = 1`): interleaved rANS over context-modelled tokens
//! ([`contexts`]), each residual less a per-frame share of its previous-frame residual
//! and of its coded neighbours' mean residual. [`ResidualState`] owns either coding's
//! state and decodes a frame with it.

pub(crate) mod contexts;
pub(crate) mod order0;
pub(crate) mod rans;

use crate::error::DecodeError;
use crate::format::header::ResidualCoding;
use crate::traversal::Traversal;

/// A residual coding's state between frames of a segment (what a key frame resets).
#[derive(Clone, Debug)]
pub(crate) enum ResidualState {
    /// The order-0 coding: each axis's symbol histogram of the previous frame.
    Order0(order0::Histograms),
    /// The rANS coding: its models, magnitudes and previous residuals.
    Rans(rans::RansCoder),
}

impl ResidualState {
    /// The state a segment starts from, for frames of `vertex_count` vertices.
    pub fn new(coding: ResidualCoding, vertex_count: usize) -> Self {
        match coding {
            ResidualCoding::V1 => ResidualState::Order0([[0; 8]; 3]),
            ResidualCoding::RansTemporal => ResidualState::Rans(rans::RansCoder::new(vertex_count)),
        }
    }

    /// Decodes one frame's residual data (`payload`, at stream offset `offset`) into
    /// `out` (coding order, x y z per vertex), advancing the state.
    pub fn decode(
        &mut self,
        traversal: &Traversal,
        payload: &[u8],
        offset: usize,
        out: &mut Vec<i32>,
    ) -> Result<(), DecodeError> {
        match self {
            ResidualState::Order0(hist) => {
                *hist = order0::decode(payload, offset, traversal.order().len() * 3, hist, out)?;
                Ok(())
            }
            ResidualState::Rans(rans) => rans.decode_temporal(traversal, payload, offset, out),
        }
    }
}
