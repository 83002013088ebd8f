//! A frame's residual payload (spec `spec/README.md`, section "Frame"): three Rice
//! parameters, then the range-coded residuals, x, y, z per vertex in coding order, each
//! axis with its own adaptive model started from the previous frame's symbol histogram
//! of that axis (paper section 2.3: probabilities adapted to the previous frame).

use crate::entropy::{self, RangeDecoder, RangeEncoder, ResidualCoder};
use crate::error::DecodeError;

/// Symbol histograms of one frame, per axis: symbols 0..=6 for -3..=3, 7 for escapes.
pub(crate) type Histograms = [[u32; 8]; 3];

/// The order-0 cost of what was coded, for reporting the coder's overhead.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct CodedSymbols {
    /// Bits of equiprobable escape data (sign and Rice code).
    pub raw_bits: u64,
}

/// Codes `residuals` (3 per vertex); returns the payload (Rice parameters first) and the
/// frame's histograms, which start the next frame's models.
pub(crate) fn encode(residuals: &[i32], start: &Histograms) -> (Vec<u8>, Histograms, CodedSymbols) {
    let mut ks = [0u32; 3];
    let mut axis_values: Vec<i32> = Vec::with_capacity(residuals.len() / 3);
    for (axis, k) in ks.iter_mut().enumerate() {
        axis_values.clear();
        axis_values.extend(residuals.iter().skip(axis).step_by(3));
        *k = entropy::escape_rice_parameter(&axis_values);
    }
    let mut coders = [
        ResidualCoder::from_histogram(&start[0]),
        ResidualCoder::from_histogram(&start[1]),
        ResidualCoder::from_histogram(&start[2]),
    ];
    let mut hist = [[0u32; 8]; 3];
    let mut enc = RangeEncoder::new();
    let mut coded = CodedSymbols::default();
    for r in residuals.chunks_exact(3) {
        for axis in 0..3 {
            let v = r[axis];
            let s = entropy::symbol_of(v);
            hist[axis][s] += 1;
            if s == entropy::ESCAPE_SYMBOL {
                coded.raw_bits +=
                    1 + u64::from(entropy::rice_length(v.unsigned_abs() - 4, ks[axis]));
            }
            coders[axis].encode_residual(&mut enc, v, ks[axis]);
        }
    }
    let mut payload = vec![ks[0] as u8, ks[1] as u8, ks[2] as u8];
    payload.extend_from_slice(&enc.finish());
    (payload, hist, coded)
}

/// Decodes `count` residuals (3 per vertex) from `payload` into `out`; returns the
/// frame's histograms.
pub(crate) fn decode(
    payload: &[u8],
    offset: usize,
    count: usize,
    start: &Histograms,
    out: &mut Vec<i32>,
) -> Result<Histograms, DecodeError> {
    let bad = |what: String| DecodeError::Format { what, offset };
    if payload.len() < 3 {
        return Err(DecodeError::Truncated {
            what: "a frame's Rice parameters",
            offset: offset + payload.len(),
        });
    }
    let ks = [
        u32::from(payload[0]),
        u32::from(payload[1]),
        u32::from(payload[2]),
    ];
    if let Some(k) = ks.iter().find(|&&k| k > entropy::RICE_MAX_K) {
        return Err(bad(format!(
            "Rice parameter {k} exceeds {}",
            entropy::RICE_MAX_K
        )));
    }
    let mut coders = [
        ResidualCoder::from_histogram(&start[0]),
        ResidualCoder::from_histogram(&start[1]),
        ResidualCoder::from_histogram(&start[2]),
    ];
    let mut hist = [[0u32; 8]; 3];
    let mut dec = RangeDecoder::new(&payload[3..]);
    out.clear();
    out.reserve(count);
    for _ in 0..count / 3 {
        for axis in 0..3 {
            let v = coders[axis]
                .decode_residual(&mut dec, ks[axis])
                .map_err(|e| bad(format!("residual data: {e}")))?;
            hist[axis][entropy::symbol_of(v)] += 1;
            out.push(v);
        }
    }
    dec.finish_exact().map_err(|e| match e {
        entropy::EntropyError::Overrun => DecodeError::Truncated {
            what: "a frame's residual data",
            offset: offset + payload.len(),
        },
        e => bad(format!("residual data: {e}")),
    })?;
    Ok(hist)
}
