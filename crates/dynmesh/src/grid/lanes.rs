//! The grid coding's entropy stage (spec `spec/grid.md` sections 4.4 and 4.5): tokens through rANS
//! in three interleaved lanes (one per axis: 32-bit states, 16-bit words, 12-bit
//! frequencies), and the escapes' raw bits in a stream of their own.

use super::tables::{Table, DIRECT, PROB_BITS, SCALE, TOKENS};
use crate::error::DecodeError;

/// The lower bound of a normalised state; every lane starts (encoder) and ends
/// (decoder) there.
pub const RANS_L: u32 = 1 << 16;

/// rANS-codes `tokens` (token `j` on axis `j % 3`, in lane and table `j % 3`), last
/// first so that the decoder reads forward: the three final states and the words.
pub fn encode(tokens: &[u8], tables: &[Table; 3]) -> ([u32; 3], Vec<u16>) {
    let mut states = [RANS_L; 3];
    let mut words = Vec::with_capacity(tokens.len() / 4);
    for (j, &token) in tokens.iter().enumerate().rev() {
        let lane = j % 3;
        let e = tables[lane].interval[usize::from(token)];
        let (freq, cum) = (e >> 16, e & 0xffff);
        debug_assert!(freq > 0, "token {token} has no frequency");
        let mut x = states[lane];
        // (in 64 bits: a token of frequency SCALE, the only one, makes the bound 2^32)
        if u64::from(x) >= u64::from((RANS_L >> PROB_BITS) << 16) * u64::from(freq) {
            words.push(x as u16);
            x >>= 16;
        }
        states[lane] = ((x / freq) << PROB_BITS) + x % freq + cum;
    }
    words.reverse();
    (states, words)
}

/// Every word read and every lane back at [`RANS_L`]: the frame was coded as read.
pub fn check_end(
    states: [u32; 3],
    used: usize,
    words: usize,
    offset: usize,
) -> Result<(), DecodeError> {
    if used != words || states != [RANS_L; 3] {
        return Err(DecodeError::Format {
            what: format!(
                "a grid frame's rANS lanes end in state {states:?} after {used} of {words} \
                 words; [{RANS_L}; 3] after all of them expected"
            ),
            offset,
        });
    }
    Ok(())
}

#[derive(Clone)]
pub struct LaneTables {
    token: [[u8; SCALE as usize]; 3],
    interval: [[u32; 256]; 3],
}

impl std::fmt::Debug for LaneTables {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LaneTables").finish_non_exhaustive()
    }
}

impl LaneTables {
    pub fn new() -> Box<LaneTables> {
        Box::new(LaneTables {
            token: [[0; SCALE as usize]; 3],
            interval: [[0; 256]; 3],
        })
    }
    pub fn set(&mut self, a: usize, freq: &[u32; TOKENS]) {
        let mut cum = 0u32;
        for (s, &f) in freq.iter().enumerate() {
            self.interval[a][s] = f << 16 | cum;
            self.token[a][cum as usize..(cum + f) as usize].fill(s as u8);
            cum += f;
        }
    }
}

/// The decoder's three lanes over one frame's words: [`Lanes::residuals`] decodes a
/// position's three residuals and counts their tokens. The states live in a
/// [`LaneStates`] the caller keeps in a local, so that they stay in registers.
pub struct Lanes<'a> {
    tables: &'a LaneTables,
    words: &'a [u16],
}

/// The three lanes' rANS states and the next word to read.
#[derive(Clone, Copy, Debug)]
pub struct LaneStates {
    x: [u32; 3],
    next: usize,
}

impl LaneStates {
    /// The lanes at the frame's initial `states`.
    pub fn new(states: [u32; 3]) -> Self {
        LaneStates { x: states, next: 0 }
    }

    /// The lanes' states and the words read: [`check_end`]'s arguments.
    pub fn end(&self) -> ([u32; 3], usize) {
        (self.x, self.next)
    }
}

/// Token counts per lane, indexed by any `u8` so that counting needs no check.
pub type LaneCounts = [[u32; 256]; 3];

impl<'a> Lanes<'a> {
    /// The lanes of a frame with `tables`, reading `words`.
    pub fn new(tables: &'a LaneTables, words: &'a [u16]) -> Self {
        Lanes { tables, words }
    }

    /// The next position's residuals (x y z), the escapes' raw bits read from `raw`;
    /// `None` where the raw bits run out or name a residual beyond 32 bits.
    #[inline(always)]
    pub fn residuals(
        &self,
        st: &mut LaneStates,
        counts: &mut LaneCounts,
        raw: &mut BitReader<'_>,
    ) -> Option<[i32; 3]> {
        let words = self.words;
        let mut tokens = [0u8; 3];
        for lane in 0..3 {
            // one rANS step: the token, the state updated and renormalised without a branch
            let t = self.tables;
            let x = st.x[lane];
            let slot = x & (SCALE - 1);
            let token = t.token[lane][slot as usize];
            let e = t.interval[lane][usize::from(token)];
            let y = (e >> 16) * (x >> PROB_BITS) + slot - (e & 0xffff);
            let need = y < RANS_L;
            let w = u32::from(words.get(st.next).copied().unwrap_or(0));
            st.x[lane] = if need { y << 16 | w } else { y };
            st.next += usize::from(need);
            counts[lane][usize::from(token)] += 1;
            tokens[lane] = token;
        }
        let mut z = tokens.map(u32::from);
        if (z[0] | z[1] | z[2]) >= DIRECT {
            for z in &mut z {
                if *z >= DIRECT {
                    *z = raw.escape(*z)?;
                }
            }
        }
        Some(z.map(|z| ((z >> 1) as i32) ^ -((z & 1) as i32)))
    }
}

/// Raw bits, least significant first, packed into bytes.
#[derive(Default)]
pub struct BitWriter {
    bytes: Vec<u8>,
    acc: u64,
    used: u32,
}

impl BitWriter {
    /// Appends the low `bits` (at most 31) bits of `value`.
    pub fn put(&mut self, value: u32, bits: u32) {
        self.acc |= u64::from(value) << self.used;
        self.used += bits;
        while self.used >= 8 {
            self.bytes.push(self.acc as u8);
            self.acc >>= 8;
            self.used -= 8;
        }
    }

    pub fn finish(mut self) -> Vec<u8> {
        if self.used > 0 {
            self.bytes.push(self.acc as u8);
        }
        self.bytes
    }
}

/// Reads what [`BitWriter`] wrote.
pub struct BitReader<'a> {
    bytes: &'a [u8],
    next: usize,
    acc: u64,
    left: u32,
}

impl<'a> BitReader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        BitReader {
            bytes,
            next: 0,
            acc: 0,
            left: 0,
        }
    }

    /// The zigzag residual of escape token `token` (`>= DIRECT`), its raw bits read
    /// here, off the hot path; `None` past the end of the raw bits, or for a value
    /// beyond 32 bits (spec/grid.md 4.4).
    #[cold]
    #[inline(never)]
    pub fn escape(&mut self, token: u32) -> Option<u32> {
        let bits = token - DIRECT;
        while self.left < bits {
            let b = *self.bytes.get(self.next)?;
            self.acc |= u64::from(b) << self.left;
            self.next += 1;
            self.left += 8;
        }
        let value = (self.acc & ((1u64 << bits) - 1)) as u32;
        self.acc >>= bits;
        self.left -= bits;
        (DIRECT - 1 + (1u32 << bits)).checked_add(value)
    }

    /// Every byte used, and the bits left over in the last one zero.
    pub fn finish(&self, offset: usize) -> Result<(), DecodeError> {
        if self.next != self.bytes.len() || self.acc != 0 {
            return Err(DecodeError::Format {
                what: format!(
                    "a grid frame's raw bits: {} of {} bytes used, or padding not zero",
                    self.next,
                    self.bytes.len()
                ),
                offset,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::tables::{tokenise, TOKENS};
    use super::*;

    #[test]
    fn an_escape_beyond_32_bits_is_refused() {
        // token 16 + 31 with all 31 raw bits set: 2^32 + 2^31 - 2, beyond u32
        let raw = [0xff, 0xff, 0xff, 0x7f];
        assert_eq!(BitReader::new(&raw).escape(DIRECT + 31), None);
        let raw = [0xf0, 0xff, 0xff, 0x7f];
        assert_eq!(BitReader::new(&raw).escape(DIRECT + 31), Some(u32::MAX));
    }

    #[test]
    fn tokens_and_raw_bits_round_trip() {
        let values: Vec<u32> = (0..3000u32)
            .map(|i| match i % 7 {
                0 => i * 7919,
                1 => u32::MAX - i,
                _ => i % 5,
            })
            .collect();
        let mut counts = [[0u32; TOKENS]; 3];
        let mut tokens = Vec::new();
        let mut raw = BitWriter::default();
        for (j, &z) in values.iter().enumerate() {
            let (t, bits, v) = tokenise(z);
            counts[j % 3][t as usize] += 1;
            tokens.push(t as u8);
            raw.put(v, bits);
        }
        let tables = [
            Table::fitted(&counts[0]),
            Table::fitted(&counts[1]),
            Table::fitted(&counts[2]),
        ];
        let (states, words) = encode(&tokens, &tables);
        let raw = raw.finish();
        let mut bits = BitReader::new(&raw);
        let mut lane_tables = LaneTables::new();
        for (a, t) in tables.iter().enumerate() {
            lane_tables.set(a, &t.freq);
        }
        let lanes = Lanes::new(&lane_tables, &words);
        let mut st = LaneStates::new(states);
        let mut c = [[0u32; 256]; 3];
        let out: Vec<[i32; 3]> = (0..values.len() / 3)
            .map(|_| lanes.residuals(&mut st, &mut c, &mut bits).unwrap())
            .collect();
        let (ends, used) = st.end();
        for (j, &z) in values.iter().enumerate() {
            let r = out[j / 3][j % 3];
            assert_eq!(((r << 1) ^ (r >> 31)) as u32, z, "value {j}");
        }
        for a in 0..3 {
            assert_eq!(&c[a][..TOKENS], &counts[a][..], "lane {a}");
        }
        check_end(ends, used, words.len(), 0).unwrap();
        bits.finish(0).unwrap();
    }
}
