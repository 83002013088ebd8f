//! The grid coding's token tables (spec `spec/grid.md` section 4): one static table per
//! axis and frame, either derived from the previous frame's token counts or sent in
//! the frame.

use crate::error::DecodeError;
use crate::format::bytes::{ByteReader, ByteWriter};

/// Frequencies sum to `1 << PROB_BITS`.
pub const PROB_BITS: u32 = 12;
pub const SCALE: u32 = 1 << PROB_BITS;
/// Zigzag residuals below this are tokens themselves.
pub const DIRECT: u32 = 16;
/// `DIRECT` direct tokens, then one escape token per raw bit count 0 to 31.
pub const TOKENS: usize = DIRECT as usize + 32;

/// Token counts of one frame, per axis.
pub type Counts = [[u32; TOKENS]; 3];

/// The token and raw bits of zigzag residual `z`: `(token, raw bit count, raw value)`.
#[inline]
pub fn tokenise(z: u32) -> (u32, u32, u32) {
    if z < DIRECT {
        (z, 0, 0)
    } else {
        let v = u64::from(z - DIRECT) + 1;
        let bits = 63 - v.leading_zeros();
        (DIRECT + bits, bits, (v - (1u64 << bits)) as u32)
    }
}

/// A static table of one axis for one frame, as the encoder uses it (the decoder's
/// tables are [`super::lanes::LaneTables`]).
#[derive(Clone, Debug)]
pub struct Table {
    /// The frequencies (0 for a token the table cannot code).
    pub freq: [u32; TOKENS],
    /// `freq << 16 | cum` of every token.
    pub interval: [u32; TOKENS],
}

impl Table {
    /// The table of frequencies `freq` (summing to [`SCALE`]).
    fn from_freq(freq: [u32; TOKENS]) -> Table {
        let mut interval = [0u32; TOKENS];
        let mut cum = 0u32;
        for (e, &f) in interval.iter_mut().zip(&freq) {
            *e = f << 16 | cum;
            cum += f;
        }
        Table { freq, interval }
    }

    /// The table a frame derives from the previous frame's `counts` (spec 4.3): every
    /// token `1 + (count + 1) * (SCALE - TOKENS) / total`, where `total` sums `count +
    /// 1` over the tokens, and the most frequent token (the first of equals) takes
    /// what is left.
    pub fn derived(counts: &[u32; TOKENS]) -> Table {
        Table::from_freq(Table::derived_freq(counts))
    }

    /// The frequencies of [`Table::derived`].
    pub fn derived_freq(counts: &[u32; TOKENS]) -> [u32; TOKENS] {
        let total: u64 = counts.iter().map(|&c| u64::from(c) + 1).sum();
        let spare = u64::from(SCALE) - TOKENS as u64;
        let mut freq = [0u32; TOKENS];
        for (f, &c) in freq.iter_mut().zip(counts) {
            *f = 1 + ((u64::from(c) + 1) * spare / total) as u32;
        }
        let most = first_max(counts);
        freq[most] += SCALE - freq.iter().sum::<u32>();
        freq
    }

    /// The encoder's own table for `counts` (sent in the frame): every counted token
    /// at least 1, in proportion to its count, the most frequent taking the rest.
    pub fn fitted(counts: &[u32; TOKENS]) -> Table {
        let total: u64 = counts.iter().map(|&c| u64::from(c)).sum();
        let used = counts.iter().filter(|&&c| c > 0).count() as u64;
        let mut freq = [0u32; TOKENS];
        if total == 0 {
            freq[0] = SCALE;
            return Table::from_freq(freq);
        }
        let spare = u64::from(SCALE) - used;
        for (f, &c) in freq.iter_mut().zip(counts) {
            if c > 0 {
                *f = 1 + (u64::from(c) * spare / total) as u32;
            }
        }
        let most = first_max(counts);
        freq[most] += SCALE - freq.iter().sum::<u32>();
        Table::from_freq(freq)
    }

    /// What each token costs with this table, in bits: `12 - log2(f)` (a token of
    /// frequency 0 as one of frequency 1) plus its raw bits (section 4.4): the rate
    /// the encoder's rate-distortion choice prices a residual at.
    pub fn token_bits(&self) -> [f64; TOKENS] {
        std::array::from_fn(|t| {
            let raw = (t as u32).saturating_sub(DIRECT);
            f64::from(PROB_BITS) - f64::from(self.freq[t].max(1)).log2() + f64::from(raw)
        })
    }

    /// Bits to code `counts` with this table (infinite where a counted token has no
    /// frequency).
    pub fn cost(&self, counts: &[u32; TOKENS]) -> f64 {
        let mut bits = 0.0;
        for (&c, &f) in counts.iter().zip(&self.freq) {
            if c > 0 {
                if f == 0 {
                    return f64::INFINITY;
                }
                bits += f64::from(c) * (f64::from(PROB_BITS) - f64::from(f).log2());
            }
        }
        bits
    }

    /// Writes the table as the frame carries it (spec 4.3): the number of tokens `n`
    /// listed, then the first `n` frequencies, varints.
    pub fn write(&self, w: &mut ByteWriter) {
        let n = self.freq.iter().rposition(|&f| f > 0).map_or(0, |i| i + 1);
        w.varint(n as u64);
        for &f in &self.freq[..n] {
            w.varint(u64::from(f));
        }
    }

    /// Reads a table [`Table::write`] wrote.
    #[cfg(test)]
    pub fn read(r: &mut ByteReader<'_>) -> Result<Table, DecodeError> {
        Table::read_freq(r).map(Table::from_freq)
    }

    /// The frequencies of a table [`Table::write`] wrote.
    pub fn read_freq(r: &mut ByteReader<'_>) -> Result<[u32; TOKENS], DecodeError> {
        let at = r.offset();
        let n = r.varint()?;
        if n == 0 || n > TOKENS as u64 {
            return Err(DecodeError::Format {
                what: format!("a grid table lists {n} tokens; 1 to {TOKENS} expected"),
                offset: at,
            });
        }
        let mut freq = [0u32; TOKENS];
        let mut sum = 0u64;
        for f in &mut freq[..n as usize] {
            let v = r.varint()?;
            sum += v.min(u64::from(SCALE) + 1);
            *f = v.min(u64::from(SCALE)) as u32;
        }
        if sum != u64::from(SCALE) {
            return Err(DecodeError::Format {
                what: format!("a grid table's frequencies sum to {sum}, not {SCALE}"),
                offset: at,
            });
        }
        Ok(freq)
    }
}

fn first_max(counts: &[u32; TOKENS]) -> usize {
    let mut most = 0;
    for (s, &c) in counts.iter().enumerate() {
        if c > counts[most] {
            most = s;
        }
    }
    most
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_sum_to_scale_and_round_trip() {
        let mut counts = [0u32; TOKENS];
        counts[0] = 900;
        counts[1] = 300;
        counts[5] = 2;
        counts[DIRECT as usize + 3] = 1;
        for t in [Table::derived(&counts), Table::fitted(&counts)] {
            assert_eq!(t.freq.iter().sum::<u32>(), SCALE);
            let mut w = ByteWriter::default();
            t.write(&mut w);
            let mut r = ByteReader::new(&w.bytes, 0, "test");
            let back = Table::read(&mut r).unwrap();
            assert_eq!(back.freq, t.freq);
            assert!(t.cost(&counts).is_finite());
        }
        let fitted = Table::fitted(&counts);
        assert_eq!(fitted.freq[2], 0);
        assert!(fitted.cost(&counts) < Table::derived(&[0; TOKENS]).cost(&counts));
        counts[2] = 1;
        assert!(fitted.cost(&counts).is_infinite());
    }

    #[test]
    fn bad_tables_are_errors() {
        for bytes in [vec![0u8], vec![49], vec![1, 0x80, 0x10], vec![2, 1, 1]] {
            let mut r = ByteReader::new(&bytes, 0, "test");
            assert!(Table::read(&mut r).is_err(), "{bytes:?}");
        }
    }

    #[test]
    fn tokens_cover_every_zigzag_value() {
        for z in [0, 1, 15, 16, 17, 1000, u32::MAX - 1, u32::MAX] {
            let (t, bits, v) = tokenise(z);
            assert!((t as usize) < TOKENS, "{z}");
            if z >= DIRECT {
                assert_eq!(DIRECT - 1 + (1u32 << bits) + v, z);
            }
        }
    }
}
