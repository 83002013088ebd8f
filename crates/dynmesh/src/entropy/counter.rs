//! Order-0 entropy of symbol sequences, to measure the coder's overhead.

/// Counts symbol occurrences (symbols below 32) and reports their order-0 entropy.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Order0Counter {
    counts: [u64; super::MAX_SYMBOLS],
}

impl Order0Counter {
    /// No symbols counted.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts one occurrence of `symbol`.
    ///
    /// # Panics
    /// If `symbol >= 32`.
    pub fn add(&mut self, symbol: usize) {
        self.counts[symbol] += 1;
    }

    /// The occurrence counts.
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    /// Number of symbols counted.
    pub fn count(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// `n * H`: the total order-0 empirical entropy of the counted symbols in bits.
    pub fn entropy_bits(&self) -> f64 {
        entropy_bits(&self.counts)
    }
}

/// `n * H` in bits for a histogram: `sum(c * log2(n / c))`.
pub fn entropy_bits(counts: &[u64]) -> f64 {
    let n: u64 = counts.iter().sum();
    let nf = n as f64;
    counts
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| c as f64 * (nf / c as f64).log2())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entropy_of_simple_histograms() {
        assert_eq!(entropy_bits(&[]), 0.0);
        assert_eq!(entropy_bits(&[5, 0]), 0.0);
        assert!((entropy_bits(&[4, 4]) - 8.0).abs() < 1e-12);
        let mut c = Order0Counter::new();
        for s in [0, 1, 2, 3] {
            c.add(s);
        }
        assert_eq!(c.count(), 4);
        assert!((c.entropy_bits() - 8.0).abs() < 1e-12);
    }
}
