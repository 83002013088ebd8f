//! The range decoder over an untrusted byte slice.

use super::encoder::{IMPLICIT_TAIL_BYTES, MAX_BITS_PER_STEP, RANGE_TOP};
use super::model::AdaptiveModel;
use super::EntropyError;

/// A range decoder reading a stream written by [`RangeEncoder`](super::RangeEncoder).
///
/// Decoding never panics on any input and every call does a bounded amount of work.
/// Bytes past the end of the input read as zero; the stream format makes the decoder
/// read exactly [`IMPLICIT_TAIL_BYTES`] such bytes for a valid stream, and
/// [`finish`](Self::finish) reports an [`EntropyError::Overrun`] when it read more.
#[derive(Clone, Debug)]
pub struct RangeDecoder<'a> {
    input: &'a [u8],
    /// Bytes read so far, including implicit zero bytes past the end.
    pos: usize,
    range: u32,
    /// Offset of the stream's value from the current interval's low end; `< range`.
    code: u32,
    invalid: bool,
}

impl<'a> RangeDecoder<'a> {
    /// A decoder over `input`, having read its first four bytes.
    pub fn new(input: &'a [u8]) -> Self {
        let mut d = RangeDecoder {
            input,
            pos: 0,
            range: u32::MAX,
            code: 0,
            invalid: false,
        };
        for _ in 0..4 {
            d.code = (d.code << 8) | u32::from(d.next_byte());
        }
        if d.code >= d.range {
            // No encoder writes FF FF FF FF first; keep the invariant code < range.
            d.invalid = true;
            d.code = d.range - 1;
        }
        d
    }

    #[inline]
    fn next_byte(&mut self) -> u8 {
        let b = self.input.get(self.pos).copied().unwrap_or(0);
        self.pos = self.pos.saturating_add(1);
        b
    }

    #[inline]
    fn normalize(&mut self) {
        while self.range < RANGE_TOP {
            self.range <<= 8;
            self.code = (self.code << 8) | u32::from(self.next_byte());
        }
    }

    /// Narrows the interval to `[cum, cum + freq)` of `total` with `r = range / total`.
    #[inline]
    fn narrow(&mut self, r: u32, cum: u32, freq: u32, total: u32) {
        self.code -= r * cum;
        if cum + freq < total {
            self.range = r * freq;
        } else {
            self.range -= r * cum;
        }
        self.normalize();
    }

    /// Decodes one symbol with `model`'s current counts, then updates the model.
    #[inline]
    pub fn decode_symbol(&mut self, model: &mut AdaptiveModel) -> usize {
        let total = model.total();
        let r = self.range / total;
        let target = (self.code / r).min(total - 1);
        let (symbol, cum, freq) = model.find(target);
        self.narrow(r, cum, freq, total);
        model.update(symbol);
        symbol
    }

    /// Decodes one symbol with the counts of a model that is used once: the same as
    /// [`decode_symbol`](Self::decode_symbol) with a model of these counts (each at
    /// least 1, `total` their sum, at most `2^16`), without updating any model.
    #[inline]
    pub(crate) fn decode_with_counts(&mut self, counts: &[u32], total: u32) -> usize {
        let r = self.range / total;
        let target = (self.code / r).min(total - 1);
        // AdaptiveModel::find
        let last = counts.len() - 1;
        let mut cum = 0;
        let mut symbol = last;
        for (s, &c) in counts[..last].iter().enumerate() {
            if target < cum + c {
                symbol = s;
                break;
            }
            cum += c;
        }
        self.narrow(r, cum, counts[symbol], total);
        symbol
    }

    /// Decodes `n` equiprobable bits (`n <= 32`), the inverse of
    /// [`RangeEncoder::encode_bits`](super::RangeEncoder::encode_bits).
    ///
    /// # Panics
    /// If `n > 32` (a caller error, independent of the input bytes).
    pub fn decode_bits(&mut self, n: u32) -> u32 {
        assert!(n <= 32, "at most 32 bits per call");
        if n > MAX_BITS_PER_STEP {
            let high = self.decode_bits_step(n - 16);
            (high << 16) | self.decode_bits_step(16)
        } else {
            self.decode_bits_step(n)
        }
    }

    #[inline]
    fn decode_bits_step(&mut self, n: u32) -> u32 {
        if n == 0 {
            return 0;
        }
        let total = 1 << n;
        let r = self.range / total;
        let value = (self.code / r).min(total - 1);
        self.narrow(r, value, 1, total);
        value
    }

    /// Bytes read so far, counting implicit zero bytes past the end of the input.
    pub fn bytes_consumed(&self) -> usize {
        self.pos
    }

    /// Whether the decoder has read more implicit zero bytes than a valid stream needs.
    pub fn overrun(&self) -> bool {
        self.pos > self.input.len() + IMPLICIT_TAIL_BYTES
    }

    /// Checks the stream after the last decode: an error if the decoder read past the
    /// end of the input (beyond the [`IMPLICIT_TAIL_BYTES`] that every stream leaves
    /// implicit) or met a stream no encoder writes.
    pub fn finish(&self) -> Result<(), EntropyError> {
        if self.invalid {
            Err(EntropyError::InvalidStream)
        } else if self.overrun() {
            Err(EntropyError::Overrun)
        } else {
            Ok(())
        }
    }

    /// Like [`finish`](Self::finish), and also an [`EntropyError::TrailingBytes`] error
    /// if the decoder did not use the whole input. A valid stream decoded with the
    /// same operations that wrote it passes; use this when the input is exactly one
    /// stream.
    pub fn finish_exact(&self) -> Result<(), EntropyError> {
        self.finish()?;
        if self.pos < self.input.len() + IMPLICIT_TAIL_BYTES {
            Err(EntropyError::TrailingBytes)
        } else {
            Ok(())
        }
    }
}
