//! The range encoder: 32-bit range, 64-bit low, LZMA-style carry propagation.

use super::model::AdaptiveModel;

/// Renormalisation threshold: the range is kept at or above `2^24`.
pub const RANGE_TOP: u32 = 1 << 24;

/// Largest total frequency [`RangeEncoder::encode`] accepts.
pub const MAX_TOTAL: u32 = 1 << 16;

/// Largest number of equiprobable bits coded in one step; wider values are split.
pub const MAX_BITS_PER_STEP: u32 = 16;

/// Number of bytes the decoder reads beyond the end of a stream written by
/// [`RangeEncoder::finish`]: they are implicit zero bytes.
pub const IMPLICIT_TAIL_BYTES: usize = 3;

/// A byte-oriented range encoder (see `spec/entropy.md` for the normative description).
///
/// State: `low` (up to 33 significant bits), `range` (32 bits, kept `>= 2^24` between
/// operations), one cached output byte and a count of pending bytes that a carry may
/// still change.
#[derive(Clone, Debug)]
pub struct RangeEncoder {
    low: u64,
    range: u32,
    cache: u8,
    /// Number of bytes not yet written: `cache` followed by `pending - 1` bytes 0xFF.
    pending: u64,
    /// The first byte leaving the cache is the always-zero virtual lead byte; skip it.
    skip_lead: bool,
    out: Vec<u8>,
}

impl Default for RangeEncoder {
    fn default() -> Self {
        Self::new()
    }
}

impl RangeEncoder {
    /// An encoder with an empty output.
    pub fn new() -> Self {
        Self::with_capacity(0)
    }

    /// An encoder whose output buffer starts with room for `bytes` bytes.
    pub fn with_capacity(bytes: usize) -> Self {
        RangeEncoder {
            low: 0,
            range: u32::MAX,
            cache: 0,
            pending: 1,
            skip_lead: true,
            out: Vec::with_capacity(bytes),
        }
    }

    /// Codes the interval `[cum, cum + freq)` of `total`.
    ///
    /// # Panics
    /// Unless `1 <= freq`, `cum + freq <= total` and `total <= 2^16`.
    #[inline]
    pub fn encode(&mut self, cum: u32, freq: u32, total: u32) {
        assert!(
            freq >= 1 && freq <= total && cum <= total - freq && total <= MAX_TOTAL,
            "invalid interval {cum}+{freq} of {total}"
        );
        let r = self.range / total;
        self.low += u64::from(r * cum);
        if cum + freq < total {
            self.range = r * freq;
        } else {
            self.range -= r * cum;
        }
        while self.range < RANGE_TOP {
            self.range <<= 8;
            self.shift_low();
        }
    }

    /// Codes `symbol` with `model`'s current counts, then updates the model.
    ///
    /// # Panics
    /// If `symbol` is not in the model's alphabet.
    #[inline]
    pub fn encode_symbol(&mut self, model: &mut AdaptiveModel, symbol: usize) {
        let (cum, freq) = model.interval(symbol);
        self.encode(cum, freq, model.total());
        model.update(symbol);
    }

    /// Codes the low `n` bits of `value` as equiprobable bits, `n <= 32`. Widths above
    /// 16 are coded as two steps: the high `n - 16` bits, then the low 16 bits.
    ///
    /// # Panics
    /// If `n > 32` or `value >= 2^n`.
    pub fn encode_bits(&mut self, value: u32, n: u32) {
        assert!(n <= 32, "at most 32 bits per call");
        assert!(
            n == 32 || value >> n == 0,
            "value {value} wider than {n} bits"
        );
        if n > MAX_BITS_PER_STEP {
            self.encode_bits_step(value >> 16, n - 16);
            self.encode_bits_step(value & 0xFFFF, 16);
        } else {
            self.encode_bits_step(value, n);
        }
    }

    #[inline]
    fn encode_bits_step(&mut self, value: u32, n: u32) {
        if n > 0 {
            self.encode(value, 1, 1 << n);
        }
    }

    /// Moves the top byte of `low` towards the output, resolving carries.
    #[inline]
    fn shift_low(&mut self) {
        if self.low < 0xFF00_0000 || self.low >= 1 << 32 {
            let carry = (self.low >> 32) as u8;
            let mut byte = self.cache;
            while self.pending > 0 {
                if self.skip_lead {
                    self.skip_lead = false;
                } else {
                    self.out.push(byte.wrapping_add(carry));
                }
                byte = 0xFF;
                self.pending -= 1;
            }
            self.cache = (self.low >> 24) as u8;
        }
        self.pending += 1;
        self.low = (self.low & 0x00FF_FFFF) << 8;
    }

    /// The exact length in bytes that [`finish`](Self::finish) would return now.
    pub fn bytes_so_far(&self) -> usize {
        self.out.len() + self.pending as usize - usize::from(self.skip_lead) + 1
    }

    /// An estimate of the information coded so far in bits, `8 * bytes` plus the
    /// leading zero bits of the range (within one bit of `-log2` of the coded
    /// interval's width, not counting the flush). Cheap; for statistics.
    pub fn bits_estimate(&self) -> u64 {
        let bytes = (self.out.len() as u64 + self.pending) - u64::from(self.skip_lead);
        8 * bytes + u64::from(self.range.leading_zeros())
    }

    /// Flushes the coder and returns the stream.
    ///
    /// The final value is `low` rounded up to a multiple of `2^24` (which lies inside
    /// the final interval because the range is at least `2^24`); only its top byte is
    /// written, the decoder supplies its three zero low bytes implicitly.
    pub fn finish(mut self) -> Vec<u8> {
        self.low = (self.low + u64::from(RANGE_TOP - 1)) & !u64::from(RANGE_TOP - 1);
        self.shift_low();
        self.shift_low();
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_stream_is_one_byte() {
        assert_eq!(RangeEncoder::new().finish(), vec![0]);
    }

    #[test]
    fn bytes_so_far_is_exact() {
        let mut e = RangeEncoder::new();
        let mut x = 0x1234_5678u32;
        for i in 0..5000u32 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            e.encode_bits(x & 0xFFF, 12);
            if i % 97 == 0 {
                // carries and 0xFF runs included
                assert_eq!(e.bytes_so_far(), e.clone().finish().len());
            }
        }
        assert_eq!(e.bytes_so_far(), e.finish().len());
    }

    #[test]
    fn carry_propagates_through_ff_runs() {
        // Coding the top of every interval drives low towards the range's upper end,
        // producing 0xFF runs that a later carry must turn into zeros.
        let mut e = RangeEncoder::new();
        for _ in 0..200 {
            e.encode_bits(255, 8);
        }
        e.encode_bits(1, 1);
        let bytes = e.finish();
        assert!(bytes.windows(4).any(|w| w == [0xFF; 4]));
        let mut d = super::super::RangeDecoder::new(&bytes);
        for _ in 0..200 {
            assert_eq!(d.decode_bits(8), 255);
        }
        assert_eq!(d.decode_bits(1), 1);
        d.finish_exact().unwrap();
    }
}
