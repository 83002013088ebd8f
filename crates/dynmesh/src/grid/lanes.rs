//! The grid coding's entropy stage (spec `spec/grid.md` section 5): tokens through rANS
//! in three interleaved lanes (one per axis: 32-bit states, 16-bit words, 12-bit
//! frequencies), and the escapes' raw bits in a stream of their own.

use super::tables::{Table, DIRECT, PROB_BITS, SCALE};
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

/// The three lanes being decoded.
pub struct Lanes<'a> {
    pub states: [u32; 3],
    words: &'a [u16],
    next: usize,
}

impl<'a> Lanes<'a> {
    pub fn new(states: [u32; 3], words: &'a [u16]) -> Self {
        Lanes {
            states,
            words,
            next: 0,
        }
    }

    /// The next token of `lane` (coded with `table`).
    #[inline(always)]
    pub fn token(&mut self, lane: usize, table: &Table) -> u8 {
        let x = self.states[lane];
        let slot = x & (SCALE - 1);
        let token = table.token[slot as usize];
        let e = table.interval[usize::from(token)];
        let y = (e >> 16) * (x >> PROB_BITS) + slot - (e & 0xffff);
        // renormalise without a branch: a word is read (0 past the end) and kept only
        // when the state fell below RANS_L
        let need = (y < RANS_L) as usize;
        let w = match self.words.get(self.next) {
            Some(&w) => w,
            None => 0,
        };
        self.states[lane] = if need == 1 { y << 16 | u32::from(w) } else { y };
        self.next += need;
        token
    }

    /// Every word read and every lane back at [`RANS_L`]: the frame was coded as read.
    pub fn finish(&self, offset: usize) -> Result<(), DecodeError> {
        if self.next != self.words.len() || self.states != [RANS_L; 3] {
            return Err(DecodeError::Format {
                what: format!(
                    "a grid frame's rANS lanes end in state {:?} after {} of {} words; \
                     [{RANS_L}; 3] after all of them expected",
                    self.states,
                    self.next,
                    self.words.len()
                ),
                offset,
            });
        }
        Ok(())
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
    /// here, off the hot path; `None` past the end of the raw bits.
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
        Some(DIRECT - 1 + (1u32 << bits) + value)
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
        let mut lanes = Lanes::new(states, &words);
        let mut bits = BitReader::new(&raw);
        for (j, &z) in values.iter().enumerate() {
            let t = u32::from(lanes.token(j % 3, &tables[j % 3]));
            let back = if t < DIRECT {
                t
            } else {
                bits.escape(t).unwrap()
            };
            assert_eq!(back, z, "value {j}");
        }
        lanes.finish(0).unwrap();
        bits.finish(0).unwrap();
    }
}
