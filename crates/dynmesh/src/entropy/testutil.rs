//! Deterministic pseudo-random numbers for the tests.

/// Marsaglia's xorshift64.
pub struct XorShift(u64);

impl XorShift {
    pub fn new(seed: u64) -> Self {
        XorShift(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    pub fn next_u32(&mut self) -> u32 {
        (self.next_u64() >> 32) as u32
    }

    /// Uniform-ish in `0..n`, `n >= 1`.
    pub fn below(&mut self, n: u32) -> u32 {
        ((u64::from(self.next_u32()) * u64::from(n)) >> 32) as u32
    }

    /// A symbol drawn from the cumulative distribution `cdf` (last entry = scale).
    pub fn pick(&mut self, cdf: &[u32]) -> usize {
        let t = self.below(*cdf.last().unwrap());
        cdf.iter().position(|&c| t < c).unwrap()
    }
}
