//! The adaptive frequency table: counts, initialisation, update and halving.

/// Largest alphabet an [`AdaptiveModel`] supports.
pub const MAX_SYMBOLS: usize = 32;

/// Amount added to the count of a symbol each time it is coded.
pub const MODEL_INCREMENT: u32 = 32;

/// Largest total the model may reach; when an update makes the total exceed it, all
/// counts are halved (rounding up). The range coder requires totals of at most `2^16`.
pub const MODEL_LIMIT: u32 = 1 << 16;

/// Largest total of a model built by [`AdaptiveModel::from_counts`]; larger histograms
/// are scaled down proportionally so that the model can still adapt.
pub const MODEL_INIT_LIMIT: u32 = 1 << 15;

/// An adaptive order-0 frequency table over a small alphabet (1 to 32 symbols).
///
/// Every symbol always has a count of at least 1, so every symbol stays codable, and
/// the total never exceeds [`MODEL_LIMIT`]. Coding a symbol with
/// [`RangeEncoder::encode_symbol`](super::RangeEncoder::encode_symbol) or
/// [`RangeDecoder::decode_symbol`](super::RangeDecoder::decode_symbol) updates the
/// model after the symbol is coded: its count grows by [`MODEL_INCREMENT`], and when
/// the total exceeds [`MODEL_LIMIT`] every count `c` becomes `(c + 1) / 2`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdaptiveModel {
    counts: [u32; MAX_SYMBOLS],
    n: usize,
    total: u32,
}

impl AdaptiveModel {
    /// A model of `n` symbols, all with count 1.
    ///
    /// # Panics
    /// If `n` is 0 or larger than [`MAX_SYMBOLS`].
    pub fn new(n: usize) -> Self {
        assert!(
            (1..=MAX_SYMBOLS).contains(&n),
            "alphabet size {n} outside 1..={MAX_SYMBOLS}"
        );
        let mut counts = [0; MAX_SYMBOLS];
        counts[..n].fill(1);
        AdaptiveModel {
            counts,
            n,
            total: n as u32,
        }
    }

    /// A model whose initial counts follow an arbitrary histogram (one entry per
    /// symbol, the alphabet size is `hist.len()`).
    ///
    /// If the histogram's sum exceeds [`MODEL_INIT_LIMIT`], each count `h` becomes
    /// `floor(h * MODEL_INIT_LIMIT / sum)`; then every count below 1 becomes 1.
    ///
    /// # Panics
    /// If `hist` is empty or longer than [`MAX_SYMBOLS`].
    pub fn from_counts(hist: &[u32]) -> Self {
        let mut model = AdaptiveModel::new(hist.len());
        let sum: u64 = hist.iter().map(|&h| u64::from(h)).sum();
        let limit = u64::from(MODEL_INIT_LIMIT);
        let mut total = 0;
        for (c, &h) in model.counts.iter_mut().zip(hist) {
            let scaled = if sum > limit {
                (u64::from(h) * limit / sum) as u32
            } else {
                h
            };
            *c = scaled.max(1);
            total += *c;
        }
        model.total = total;
        model
    }

    /// The current counts, one per symbol.
    pub fn counts(&self) -> &[u32] {
        &self.counts[..self.n]
    }

    /// Number of symbols in the alphabet.
    pub fn alphabet_size(&self) -> usize {
        self.n
    }

    /// Sum of the counts (at most [`MODEL_LIMIT`]).
    pub fn total(&self) -> u32 {
        self.total
    }

    /// The cumulative count below `symbol` and the count of `symbol`.
    ///
    /// # Panics
    /// If `symbol` is not in the alphabet.
    #[inline]
    pub fn interval(&self, symbol: usize) -> (u32, u32) {
        assert!(symbol < self.n, "symbol {symbol} outside the alphabet");
        let cum = self.counts[..symbol].iter().sum();
        (cum, self.counts[symbol])
    }

    /// The symbol whose interval contains `target` (which must be below the total;
    /// larger targets map to the last symbol), with its cumulative count and count.
    #[inline]
    pub fn find(&self, target: u32) -> (usize, u32, u32) {
        let mut cum = 0;
        for (s, &c) in self.counts[..self.n - 1].iter().enumerate() {
            if target < cum + c {
                return (s, cum, c);
            }
            cum += c;
        }
        (self.n - 1, cum, self.counts[self.n - 1])
    }

    /// Records one occurrence of `symbol`: adds [`MODEL_INCREMENT`] to its count and
    /// halves all counts if the total then exceeds [`MODEL_LIMIT`].
    ///
    /// # Panics
    /// If `symbol` is not in the alphabet.
    #[inline]
    pub fn update(&mut self, symbol: usize) {
        self.counts[..self.n][symbol] += MODEL_INCREMENT;
        self.total += MODEL_INCREMENT;
        if self.total > MODEL_LIMIT {
            let mut total = 0;
            for c in &mut self.counts[..self.n] {
                *c = (*c + 1) >> 1;
                total += *c;
            }
            self.total = total;
        }
    }

    /// The ideal code length of `symbol` under the current counts, `-log2(p)` bits.
    /// (Floating point; for encoder decisions only, never for the bitstream.)
    pub fn cost_bits(&self, symbol: usize) -> f64 {
        let (_, freq) = self.interval(symbol);
        (f64::from(self.total) / f64::from(freq)).log2()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_and_update_keep_invariants() {
        let mut m = AdaptiveModel::new(8);
        assert_eq!(m.counts(), &[1; 8]);
        assert_eq!(m.total(), 8);
        for i in 0..100_000usize {
            let s = if i % 10 == 0 { 7 } else { 3 };
            m.update(s);
            assert!(m.total() <= MODEL_LIMIT);
            assert_eq!(m.total(), m.counts().iter().sum::<u32>());
            assert!(m.counts().iter().all(|&c| c >= 1));
        }
        // the rarely coded symbols decayed back to 1, the frequent ones dominate
        assert_eq!(m.counts()[0], 1);
        assert!(m.counts()[3] > 8 * m.counts()[7]);
    }

    #[test]
    fn from_counts_scales_and_fills_zeros() {
        let m = AdaptiveModel::from_counts(&[0, 5, 0, 7]);
        assert_eq!(m.counts(), &[1, 5, 1, 7]);
        assert_eq!(m.total(), 14);
        let m = AdaptiveModel::from_counts(&[u32::MAX, u32::MAX, 0, 1]);
        assert_eq!(m.counts(), &[16383, 16383, 1, 1]);
        assert!(m.total() <= MODEL_LIMIT);
    }

    #[test]
    fn find_inverts_interval() {
        let m = AdaptiveModel::from_counts(&[3, 1, 4, 1, 5, 9, 2, 6]);
        for s in 0..8 {
            let (cum, freq) = m.interval(s);
            for t in cum..cum + freq {
                assert_eq!(m.find(t), (s, cum, freq));
            }
        }
        assert!((m.cost_bits(5) - (31f64 / 9.0).log2()).abs() < 1e-12);
    }
}
