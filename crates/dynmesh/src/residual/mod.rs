//! The residual coding stage (spec `spec/residuals.md`): how a frame's quantised
//! residuals are entropy coded, and the state each coding carries from frame to frame
//! within a segment.
//!
//! [`order0`] is the paper's coding (`residual_coding = 0`): per-axis adaptive order-0
//! models started from the previous frame's histogram, Rice escapes. [`rans`] is the
//! default (`residual_coding = 1`): interleaved rANS over context-modelled tokens
//! ([`contexts`]), each residual less a per-frame share of its previous-frame residual
//! and of its coded neighbours' mean residual. [`ResidualState`] owns either coding's
//! state: it codes a frame ([`ResidualState::encode`]), decodes one
//! ([`ResidualState::decode`]) and gives the rate table the encoder's rate-distortion
//! optimisation weighs bits with ([`ResidualState::rate_table`]).

pub(crate) mod contexts;
pub(crate) mod order0;
pub(crate) mod rans;

use crate::entropy::RansEncoder;
use crate::error::DecodeError;
use crate::format::header::ResidualCoding;
use crate::quantise::rdo::RateTable;
use crate::traversal::Traversal;
use rans::{RansCoder, ShiftBuffers};

/// An encoder's working buffers for coding residuals, kept from frame to frame
/// (allocating the rANS operations anew in every trial made two threads barely faster
/// than one: each frame's new worker thread grew and trimmed its malloc arena).
#[derive(Clone, Debug, Default)]
pub(crate) struct EncodeBuffers {
    rans_ops: RansEncoder,
    /// the neighbour share's buffers, with the values coded (each less its shift)
    shift: ShiftBuffers,
    /// the residuals less their temporal shifts
    temporal: Vec<i32>,
}

/// One frame's residuals, coded.
#[derive(Clone, Debug)]
pub(crate) struct CodedResiduals {
    /// The frame payload's residual data.
    pub payload: Vec<u8>,
    /// The coding's state after the frame.
    pub state: ResidualState,
    /// Bits the order-0 coding spent on raw escape bits (0 for the rANS coding).
    pub raw_bits: u64,
    /// The rANS coding used a temporal share (chosen by an estimate).
    pub temporal: bool,
}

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

    /// The bytes of a payload that are fixed fields rather than coded residuals (the
    /// order-0 coding's three Rice parameters).
    pub fn fixed_bytes(&self) -> u64 {
        match self {
            ResidualState::Order0(_) => 3,
            ResidualState::Rans(_) => 0,
        }
    }

    /// What each symbol would cost now, and the previous frame's magnitudes, for the
    /// rate-distortion optimisation (the rANS coding only: the order-0 coding rounds to
    /// the nearest index).
    pub fn rate_table(&self) -> Option<(RateTable, &[u16])> {
        match self {
            ResidualState::Order0(_) => None,
            ResidualState::Rans(r) => Some((r.rate_table(), r.prev_magnitudes())),
        }
    }

    /// Codes one frame's `residuals` (coding order) from this state. With
    /// `temporal_share` false the rANS coding leaves the temporal share at 0.
    pub fn encode(
        &self,
        traversal: &Traversal,
        residuals: &[i32],
        buffers: &mut EncodeBuffers,
        temporal_share: bool,
    ) -> CodedResiduals {
        match self {
            ResidualState::Order0(hist) => {
                let (payload, hist, coded) = order0::encode(residuals, hist);
                CodedResiduals {
                    payload,
                    state: ResidualState::Order0(hist),
                    raw_bits: coded.raw_bits,
                    temporal: false,
                }
            }
            ResidualState::Rans(coder) => {
                let (payload, share, coder) = code_temporal(
                    coder.clone(),
                    traversal,
                    residuals,
                    buffers,
                    !temporal_share,
                );
                CodedResiduals {
                    payload,
                    state: ResidualState::Rans(coder),
                    raw_bits: 0,
                    temporal: share > 0,
                }
            }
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

/// The rANS coding's payload for `residuals` (coding order): the temporal share (0 with
/// `plain`, else the one [`RansCoder::temporal_frame`] estimates best), the values it
/// leaves coded with a neighbour share ([`code_neighbour_shifted`]), the two shares in
/// the first byte. Returns it with the temporal share and the coder as it stands after
/// the frame.
fn code_temporal(
    coder: RansCoder,
    traversal: &Traversal,
    residuals: &[i32],
    b: &mut EncodeBuffers,
    plain: bool,
) -> (Vec<u8>, u8, RansCoder) {
    let (share, values) = if plain {
        (0, residuals)
    } else {
        let share = coder.temporal_frame(residuals, &mut b.temporal);
        (share, &b.temporal[..])
    };
    let (mut payload, mut coder) =
        code_neighbour_shifted(coder, traversal, values, &mut b.shift, &mut b.rans_ops);
    coder.remember_residuals(residuals);
    // the neighbour share's byte becomes the shares byte
    if let Some(byte) = payload.first_mut() {
        *byte = rans::join_shares(share, *byte);
    }
    (payload, share, coder)
}

/// The neighbour-shifted payload for `values` (coding order): the neighbour share the
/// coder's estimate chooses, then the rANS data of the values less their shifts; where
/// the estimate promises little, the frame is coded without shift as well and the
/// smaller kept (the estimate can be wrong by a few percent). Returns the coder as it
/// stands after the kept coding.
fn code_neighbour_shifted(
    mut coder: RansCoder,
    traversal: &Traversal,
    values: &[i32],
    shift: &mut ShiftBuffers,
    ops: &mut RansEncoder,
) -> (Vec<u8>, RansCoder) {
    let (mut share, estimate, unshifted) = coder.shift_frame(traversal, values, shift);
    let plain = (share > 0 && estimate > 0.97 * unshifted).then(|| coder.clone());
    let coded = if share > 0 { &shift.coded } else { values };
    let mut bytes = coder.encode_reusing(traversal, coded, ops);
    if let Some(mut plain) = plain {
        let unshifted = plain.encode_reusing(traversal, values, ops);
        if unshifted.len() <= bytes.len() {
            (share, bytes, coder) = (0, unshifted, plain);
        }
    }
    let mut payload = Vec::with_capacity(bytes.len() + 1);
    payload.push(share);
    payload.extend_from_slice(&bytes);
    (payload, coder)
}
