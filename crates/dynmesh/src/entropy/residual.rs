//! The per-axis residual coder: an adaptive 8-symbol model for -3..=3 and an escape,
//! with escaped magnitudes in a sign bit and a Rice code.

use super::golomb::{decode_rice, encode_rice, RiceStats};
use super::{AdaptiveModel, EntropyError, RangeDecoder, RangeEncoder, MODEL_INCREMENT};

/// Number of symbols of the residual model: seven small values and the escape.
pub const RESIDUAL_SYMBOLS: usize = 8;

/// The escape symbol (values outside -3..=3).
pub const ESCAPE_SYMBOL: usize = 7;

/// Largest residual magnitude the coder accepts, `2^30 - 1`.
pub const MAX_RESIDUAL: i32 = (1 << 30) - 1;

/// Smallest escaped magnitude; Rice codes carry `|v| - ESCAPE_OFFSET`.
pub const ESCAPE_OFFSET: u32 = 4;

/// The model symbol of residual `v`: `v + 3` for `-3..=3`, otherwise [`ESCAPE_SYMBOL`].
#[inline]
pub fn symbol_of(v: i32) -> usize {
    if (-3..=3).contains(&v) {
        (v + 3) as usize
    } else {
        ESCAPE_SYMBOL
    }
}

/// The Rice-coded part of an escaped residual, `|v| - 4`, or `None` if `v` is in
/// `-3..=3`.
#[inline]
pub fn escape_value(v: i32) -> Option<u32> {
    let m = v.unsigned_abs();
    m.checked_sub(ESCAPE_OFFSET)
}

/// The Rice parameter minimising the coded length of the escaped residuals among
/// `values` (0 if none is escaped).
pub fn escape_rice_parameter(values: &[i32]) -> u32 {
    let mut stats = RiceStats::new();
    for v in values.iter().filter_map(|&v| escape_value(v)) {
        stats.add(v);
    }
    stats.best_parameter()
}

/// Codes the residuals of one coordinate axis: one instance per axis.
///
/// It also counts the symbols it codes, so that the next frame can start from this
/// frame's statistics with [`ResidualCoder::from_histogram`]`(&coder.histogram())`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResidualCoder {
    model: AdaptiveModel,
    histogram: [u32; RESIDUAL_SYMBOLS],
}

impl Default for ResidualCoder {
    fn default() -> Self {
        Self::new()
    }
}

impl ResidualCoder {
    /// A coder with a flat model (all counts 1).
    pub fn new() -> Self {
        ResidualCoder {
            model: AdaptiveModel::new(RESIDUAL_SYMBOLS),
            histogram: [0; RESIDUAL_SYMBOLS],
        }
    }

    /// A coder whose model starts from a histogram of symbol occurrences (for
    /// example the previous frame's [`histogram`](Self::histogram)): the initial
    /// counts are `AdaptiveModel::from_counts` of the occurrences times
    /// [`MODEL_INCREMENT`] (saturating), i.e. each past occurrence weighs as much as a
    /// coded symbol, up to a total of `MODEL_INIT_LIMIT`.
    pub fn from_histogram(hist: &[u32; RESIDUAL_SYMBOLS]) -> Self {
        let counts = hist.map(|h| h.saturating_mul(MODEL_INCREMENT));
        ResidualCoder {
            model: AdaptiveModel::from_counts(&counts),
            histogram: [0; RESIDUAL_SYMBOLS],
        }
    }

    /// The adaptive model.
    pub fn model(&self) -> &AdaptiveModel {
        &self.model
    }

    /// How many times each symbol was coded by this coder (saturating).
    pub fn histogram(&self) -> [u32; RESIDUAL_SYMBOLS] {
        self.histogram
    }

    /// Codes residual `v`; escaped values use Rice parameter `k`.
    ///
    /// # Panics
    /// If `|v| > MAX_RESIDUAL` or `k > RICE_MAX_K`.
    pub fn encode_residual(&mut self, enc: &mut RangeEncoder, v: i32, k: u32) {
        assert!(
            v.unsigned_abs() <= MAX_RESIDUAL as u32,
            "residual {v} out of range"
        );
        let s = symbol_of(v);
        enc.encode_symbol(&mut self.model, s);
        self.histogram[s] = self.histogram[s].saturating_add(1);
        if let Some(e) = escape_value(v) {
            enc.encode_bits(u32::from(v < 0), 1);
            encode_rice(enc, e, k);
        }
    }

    /// Decodes a residual written by [`encode_residual`](Self::encode_residual).
    ///
    /// Errors: those of [`decode_rice`], and [`EntropyError::ResidualOutOfRange`] for
    /// a magnitude above [`MAX_RESIDUAL`].
    pub fn decode_residual(
        &mut self,
        dec: &mut RangeDecoder<'_>,
        k: u32,
    ) -> Result<i32, EntropyError> {
        let s = dec.decode_symbol(&mut self.model);
        self.histogram[s] = self.histogram[s].saturating_add(1);
        if s != ESCAPE_SYMBOL {
            return Ok(s as i32 - 3);
        }
        let negative = dec.decode_bits(1) == 1;
        let e = decode_rice(dec, k)?;
        match e.checked_add(ESCAPE_OFFSET) {
            Some(m) if m <= MAX_RESIDUAL as u32 => {
                let m = m as i32;
                Ok(if negative { -m } else { m })
            }
            _ => Err(EntropyError::ResidualOutOfRange),
        }
    }

    /// Approximate cost in bits of coding `v` now with parameter `k` (model cost plus
    /// sign and Rice bits). Floating point; for encoder decisions only.
    pub fn cost_bits(&self, v: i32, k: u32) -> f64 {
        let s = symbol_of(v);
        let extra = escape_value(v).map_or(0, |e| 1 + super::golomb::rice_length(e, k));
        self.model.cost_bits(s) + f64::from(extra)
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::XorShift;
    use super::*;

    #[test]
    fn symbol_mapping() {
        assert_eq!(symbol_of(-3), 0);
        assert_eq!(symbol_of(0), 3);
        assert_eq!(symbol_of(3), 6);
        assert_eq!(symbol_of(4), ESCAPE_SYMBOL);
        assert_eq!(symbol_of(-4), ESCAPE_SYMBOL);
        assert_eq!(symbol_of(i32::MIN), ESCAPE_SYMBOL);
        assert_eq!(escape_value(-4), Some(0));
        assert_eq!(escape_value(MAX_RESIDUAL), Some((1 << 30) - 5));
        assert_eq!(escape_value(2), None);
    }

    fn random_residual(rng: &mut XorShift) -> i32 {
        let r = rng.below(1000);
        let mag = if r < 600 {
            0
        } else if r < 850 {
            1
        } else if r < 930 {
            rng.below(3) as i32 + 1
        } else if r < 990 {
            rng.below(60) as i32
        } else if r < 998 {
            rng.below(1 << 20) as i32
        } else {
            MAX_RESIDUAL - rng.below(3) as i32
        };
        if rng.below(2) == 0 {
            mag
        } else {
            -mag
        }
    }

    #[test]
    fn residual_round_trip_three_axes_two_frames() {
        let mut rng = XorShift::new(2024);
        let frames: Vec<Vec<[i32; 3]>> = (0..3)
            .map(|_| {
                (0..3000)
                    .map(|_| [0; 3].map(|_| random_residual(&mut rng)))
                    .collect()
            })
            .collect();
        let mut enc = RangeEncoder::new();
        let mut ks = Vec::new();
        let mut coders = [(); 3].map(|_| ResidualCoder::new());
        for frame in &frames {
            let k: [u32; 3] = [0, 1, 2].map(|a| {
                let axis: Vec<i32> = frame.iter().map(|v| v[a]).collect();
                escape_rice_parameter(&axis)
            });
            ks.push(k);
            for v in frame {
                for a in 0..3 {
                    coders[a].encode_residual(&mut enc, v[a], k[a]);
                }
            }
            coders = [0, 1, 2].map(|a| ResidualCoder::from_histogram(&coders[a].histogram()));
        }
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes);
        let mut coders = [(); 3].map(|_| ResidualCoder::new());
        for (frame, k) in frames.iter().zip(&ks) {
            for v in frame {
                for a in 0..3 {
                    assert_eq!(coders[a].decode_residual(&mut dec, k[a]), Ok(v[a]));
                }
            }
            coders = [0, 1, 2].map(|a| ResidualCoder::from_histogram(&coders[a].histogram()));
        }
        dec.finish_exact().unwrap();
    }

    #[test]
    fn out_of_range_magnitude_is_an_error() {
        let mut enc = RangeEncoder::new();
        let mut m = AdaptiveModel::new(RESIDUAL_SYMBOLS);
        enc.encode_symbol(&mut m, ESCAPE_SYMBOL);
        enc.encode_bits(0, 1);
        encode_rice(&mut enc, 1 << 30, 0);
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes);
        let mut c = ResidualCoder::new();
        assert_eq!(
            c.decode_residual(&mut dec, 0),
            Err(EntropyError::ResidualOutOfRange)
        );
    }

    #[test]
    fn from_histogram_favours_past_symbols() {
        let c = ResidualCoder::from_histogram(&[0, 2, 50, 900, 40, 1, 0, 7]);
        assert!(c.model().cost_bits(3) < 0.2);
        assert!(c.model().cost_bits(0) > 10.0);
        let big = ResidualCoder::from_histogram(&[u32::MAX; 8]);
        assert!(big.model().total() <= crate::entropy::MODEL_INIT_LIMIT);
    }
}
