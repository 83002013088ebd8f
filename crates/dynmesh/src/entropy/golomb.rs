//! Golomb–Rice codes with a length limit, written as equiprobable bits.
//!
//! A value `v` with parameter `k` (divisor `2^k`) and quotient `q = v >> k` is coded as
//! `q` one bits, a zero bit, and the low `k` bits of `v` when `q < RICE_ESCAPE`;
//! otherwise as [`RICE_ESCAPE`] one bits followed by `v` in 32 bits. Every bit of the
//! unary part is its own 1-bit step of the range coder.

use super::{EntropyError, RangeDecoder, RangeEncoder};

/// Largest Rice parameter `k`.
pub const RICE_MAX_K: u32 = 24;

/// Quotient at which the unary part stops and the value is written in 32 bits.
pub const RICE_ESCAPE: u32 = 24;

/// Length in bits of the code of `value` with parameter `k`.
#[inline]
pub fn rice_length(value: u32, k: u32) -> u32 {
    let q = value >> k;
    if q < RICE_ESCAPE {
        q + 1 + k
    } else {
        RICE_ESCAPE + 32
    }
}

/// Writes `value` with parameter `k`.
///
/// # Panics
/// If `k > RICE_MAX_K`.
pub fn encode_rice(enc: &mut RangeEncoder, value: u32, k: u32) {
    assert!(k <= RICE_MAX_K, "Rice parameter {k} above {RICE_MAX_K}");
    let q = value >> k;
    if q < RICE_ESCAPE {
        for _ in 0..q {
            enc.encode_bits(1, 1);
        }
        enc.encode_bits(0, 1);
        enc.encode_bits(value & ((1 << k) - 1), k);
    } else {
        for _ in 0..RICE_ESCAPE {
            enc.encode_bits(1, 1);
        }
        enc.encode_bits(value, 32);
    }
}

/// Reads a value written by [`encode_rice`] with parameter `k`; reads at most
/// `RICE_ESCAPE + 32` bits.
///
/// Errors: [`EntropyError::InvalidParameter`] if `k > RICE_MAX_K`;
/// [`EntropyError::InvalidGolomb`] for an escape carrying a value whose quotient is
/// below [`RICE_ESCAPE`] (no encoder writes that).
pub fn decode_rice(dec: &mut RangeDecoder<'_>, k: u32) -> Result<u32, EntropyError> {
    if k > RICE_MAX_K {
        return Err(EntropyError::InvalidParameter);
    }
    let mut q = 0;
    while q < RICE_ESCAPE && dec.decode_bits(1) == 1 {
        q += 1;
    }
    if q < RICE_ESCAPE {
        Ok((q << k) | dec.decode_bits(k))
    } else {
        let value = dec.decode_bits(32);
        if value >> k < RICE_ESCAPE {
            Err(EntropyError::InvalidGolomb)
        } else {
            Ok(value)
        }
    }
}

/// Accumulates the exact coded length of a set of values for every parameter
/// `0..=RICE_MAX_K`, without storing the values.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RiceStats {
    bits: [u64; RICE_MAX_K as usize + 1],
}

impl Default for RiceStats {
    fn default() -> Self {
        Self::new()
    }
}

impl RiceStats {
    /// No values.
    pub fn new() -> Self {
        RiceStats {
            bits: [0; RICE_MAX_K as usize + 1],
        }
    }

    /// Adds one value.
    #[inline]
    pub fn add(&mut self, value: u32) {
        for (k, b) in self.bits.iter_mut().enumerate() {
            *b += u64::from(rice_length(value, k as u32));
        }
    }

    /// Total coded length in bits of the values added so far with parameter `k`.
    ///
    /// # Panics
    /// If `k > RICE_MAX_K`.
    pub fn length(&self, k: u32) -> u64 {
        self.bits[k as usize]
    }

    /// The parameter with the smallest total length (the smallest such `k` on ties;
    /// 0 when no values were added).
    pub fn best_parameter(&self) -> u32 {
        let mut best = 0;
        for k in 1..=RICE_MAX_K as usize {
            if self.bits[k] < self.bits[best] {
                best = k;
            }
        }
        best as u32
    }
}

/// The parameter `k` minimising the total coded length of `values` (smallest on ties).
pub fn best_rice_parameter(values: &[u32]) -> u32 {
    let mut stats = RiceStats::new();
    for &v in values {
        stats.add(v);
    }
    stats.best_parameter()
}

#[cfg(test)]
mod tests {
    use super::super::testutil::XorShift;
    use super::*;

    #[test]
    fn rice_round_trip_all_parameters_and_escapes() {
        let mut rng = XorShift::new(7);
        let mut enc = RangeEncoder::new();
        let mut written = Vec::new();
        for i in 0..20_000 {
            let k = rng.below(RICE_MAX_K + 1);
            let v = match i % 4 {
                0 => rng.next_u32(),
                1 => rng.next_u32() >> rng.below(32),
                2 => (RICE_ESCAPE << k).wrapping_sub(rng.below(3)), // around the cap
                _ => rng.below(1 << k.min(8)) * 3,
            };
            let v = if i == 0 { u32::MAX } else { v };
            encode_rice(&mut enc, v, k);
            written.push((v, k));
        }
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes);
        for &(v, k) in &written {
            assert_eq!(decode_rice(&mut dec, k), Ok(v));
        }
        dec.finish_exact().unwrap();
    }

    #[test]
    fn non_canonical_escape_and_bad_parameter_are_errors() {
        let mut enc = RangeEncoder::new();
        for _ in 0..RICE_ESCAPE {
            enc.encode_bits(1, 1);
        }
        enc.encode_bits(5, 32); // 5 >> 0 < RICE_ESCAPE: must have been a unary code
        let bytes = enc.finish();
        let mut dec = RangeDecoder::new(&bytes);
        assert_eq!(decode_rice(&mut dec, 0), Err(EntropyError::InvalidGolomb));
        let mut dec = RangeDecoder::new(&bytes);
        assert_eq!(
            decode_rice(&mut dec, 25),
            Err(EntropyError::InvalidParameter)
        );
    }

    #[test]
    fn best_parameter_matches_brute_force() {
        let mut rng = XorShift::new(99);
        for trial in 0..300 {
            let n = rng.below(200) as usize + (trial % 2);
            let shift = rng.below(32);
            let values: Vec<u32> = (0..n)
                .map(|_| {
                    if rng.below(50) == 0 {
                        rng.next_u32()
                    } else {
                        rng.next_u32() >> shift
                    }
                })
                .collect();
            let lengths: Vec<u64> = (0..=RICE_MAX_K)
                .map(|k| values.iter().map(|&v| u64::from(rice_length(v, k))).sum())
                .collect();
            let min = *lengths.iter().min().unwrap();
            let brute = lengths.iter().position(|&l| l == min).unwrap() as u32;
            assert_eq!(best_rice_parameter(&values), brute);
            // and the length formula is the real number of equiprobable bits written
            let mut enc = RangeEncoder::new();
            for &v in &values {
                encode_rice(&mut enc, v, brute);
            }
            let est = enc.bits_estimate();
            assert!(est.abs_diff(min) <= 2 + min / 256, "{est} vs {min}");
        }
        assert_eq!(best_rice_parameter(&[]), 0);
    }
}
