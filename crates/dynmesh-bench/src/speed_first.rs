//! A speed-first sketch of a predictive decoder, measured beside dynmesh's: what issue
//! 9's 50 M vertex-frames per second would leave of the compression
//! (`docs/optimization-notes.md`, session 15). It is not a dynmesh format and nothing
//! reads its bytes but [`SpeedFirst::decode`].
//!
//! It keeps the parts of dynmesh that cost little and drops the rest:
//! - the same region-growing traversal ([`Traversal`]) and closed-loop quantisation:
//!   each coordinate is coded as `round((x - p) / step)` and decoded as
//!   `p + index × step`, so every coordinate decodes within `step / 2`;
//! - one predictor, `mvavg`: the vertex in the previous frame plus the mean motion of
//!   its coded neighbours, `p = prev + (S_now - S_before) / k`, where `S` is the sum of
//!   the `k` neighbours' positions. Each vertex keeps its `S` for the next frame, so a
//!   frame reads its neighbours in the current frame only. The first frame predicts a
//!   vertex by the mean of its coded neighbours (0 for a region's first vertex);
//! - no contexts, no adaptation within a frame: each axis codes tokens with a static
//!   table built from the previous frame's token counts (plus one), through rANS with
//!   one state per axis (three interleaved lanes) and a slot-to-token lookup table.
//!   Zigzag indexes below [`DIRECT`] are tokens; larger ones are an Exp-Golomb length
//!   token and raw bits, read from a separate bit stream.
//!
//! Sizes count what a container would need: the 16-bit rANS words, the three final
//! states, the raw bits rounded up to bytes and four bytes of lengths per frame.

use dynmesh::internals::{unzigzag, zigzag};
use dynmesh::{Sequence, Traversal};

const PROB_BITS: u32 = 12;
const SCALE: u32 = 1 << PROB_BITS;
/// Zigzag indexes below this are tokens themselves.
const DIRECT: u32 = 16;
/// `DIRECT` direct tokens, then one per Exp-Golomb length 0..=31.
const TOKENS: usize = DIRECT as usize + 32;
/// The lower bound of a normalised rANS state.
const RANS_L: u32 = 1 << 16;
/// Bytes of lengths (rANS words, raw words) a frame would carry in a container.
const FRAME_FRAMING: usize = 4;

/// The coded sequence.
pub struct SpeedFirst {
    frames: Vec<CodedFrame>,
    stencils: Stencils,
    step: f64,
}

struct CodedFrame {
    words: Vec<u16>,
    states: [u32; 3],
    raw: Vec<u64>,
    raw_bits: usize,
}

/// Each coded vertex's coded neighbours, as indexes in coding order.
struct Stencils {
    /// The vertex of each coding position.
    order: Vec<u32>,
    starts: Vec<u32>,
    neighbours: Vec<u32>,
    /// `1 / k` for `k` coded neighbours (0 when there are none).
    inverse_count: Vec<f64>,
}

impl Stencils {
    fn new(seq: &Sequence) -> Stencils {
        let v = seq.vertex_count();
        let traversal = Traversal::new(seq.connectivity(), v);
        let order = traversal.order().to_vec();
        let mut position = vec![0u32; v];
        for (i, &x) in order.iter().enumerate() {
            position[x as usize] = i as u32;
        }
        let mut starts = vec![0u32];
        let mut neighbours = Vec::new();
        let mut inverse_count = Vec::with_capacity(order.len());
        for i in 0..order.len() {
            let coded = traversal.coded_neighbours(i);
            neighbours.extend(coded.iter().map(|&n| position[n as usize]));
            starts.push(neighbours.len() as u32);
            inverse_count.push(if coded.is_empty() {
                0.0
            } else {
                1.0 / coded.len() as f64
            });
        }
        Stencils {
            order,
            starts,
            neighbours,
            inverse_count,
        }
    }

    /// The prediction of coding position `i` from `cur` (this frame, decoded up to
    /// `i`) and `prev`; stores the neighbour sum for the next frame in `sums`.
    #[inline(always)]
    fn predict(
        &self,
        i: usize,
        cur: &[f64],
        prev: &[f64],
        sums: &mut [f64],
        first: bool,
    ) -> [f64; 3] {
        let ns = &self.neighbours[self.starts[i] as usize..self.starts[i + 1] as usize];
        let mut now = [0f64; 3];
        for &n in ns {
            let n = n as usize * 3;
            let c = &cur[n..n + 3];
            now[0] += c[0];
            now[1] += c[1];
            now[2] += c[2];
        }
        let inv = self.inverse_count[i];
        let before = &mut sums[i * 3..i * 3 + 3];
        let p = &prev[i * 3..i * 3 + 3];
        let mut out = [0f64; 3];
        for a in 0..3 {
            out[a] = if first {
                now[a] * inv
            } else {
                p[a] + (now[a] - before[a]) * inv
            };
            before[a] = now[a];
        }
        out
    }
}

/// A static table of one axis for one frame.
struct Table {
    /// `freq << 16 | cum` of every token (256 entries, so a `u8` token needs no check).
    interval: [u32; 256],
    /// The token of every slot.
    token: Box<[u8; SCALE as usize]>,
}

impl Table {
    /// Frequencies in proportion to `counts` plus one, summing to `SCALE`.
    fn new(counts: &[u32; 256]) -> Table {
        let total: u64 = counts[..TOKENS].iter().map(|&c| u64::from(c) + 1).sum();
        let spare = u64::from(SCALE) - TOKENS as u64;
        let mut freq = [0u32; TOKENS];
        for (f, &c) in freq.iter_mut().zip(counts) {
            *f = 1 + ((u64::from(c) + 1) * spare / total) as u32;
        }
        let most = (0..TOKENS).max_by_key(|&s| counts[s]).unwrap_or(0);
        freq[most] += SCALE - freq.iter().sum::<u32>();
        let mut interval = [0u32; 256];
        let mut token = Box::new([0u8; SCALE as usize]);
        let mut cum = 0u32;
        for (s, &f) in freq.iter().enumerate() {
            interval[s] = f << 16 | cum;
            token[cum as usize..(cum + f) as usize].fill(s as u8);
            cum += f;
        }
        Table { interval, token }
    }

    fn tables(counts: &[[u32; 256]; 3]) -> [Table; 3] {
        [
            Table::new(&counts[0]),
            Table::new(&counts[1]),
            Table::new(&counts[2]),
        ]
    }
}

/// `(token, raw bit count, raw value)` of a zigzag index.
fn tokenise(z: u32) -> (u32, u32, u32) {
    if z < DIRECT {
        (z, 0, 0)
    } else {
        let v = u64::from(z - DIRECT) + 1;
        let bits = 63 - v.leading_zeros();
        (DIRECT + bits, bits, (v - (1u64 << bits)) as u32)
    }
}

/// Raw bits, least significant first, in 64-bit words.
#[derive(Default)]
struct BitWriter {
    words: Vec<u64>,
    acc: u64,
    used: u32,
    bits: usize,
}

impl BitWriter {
    fn put(&mut self, value: u32, bits: u32) {
        if bits == 0 {
            return;
        }
        self.bits += bits as usize;
        let value = u64::from(value);
        self.acc |= value << self.used;
        if self.used + bits >= 64 {
            // `used` is above 32 here (a value has at most 31 bits): `taken` < 64
            self.words.push(self.acc);
            let taken = 64 - self.used;
            self.acc = value >> taken;
            self.used = bits - taken;
        } else {
            self.used += bits;
        }
    }

    fn finish(mut self) -> (Vec<u64>, usize) {
        self.words.push(self.acc);
        (self.words, self.bits)
    }
}

struct BitReader<'a> {
    words: &'a [u64],
    next: usize,
    acc: u64,
    left: u32,
}

impl BitReader<'_> {
    /// The zigzag index of escape token `token` (`>= DIRECT`): its raw bits are read
    /// here, off the hot path.
    #[cold]
    #[inline(never)]
    fn escape(&mut self, token: u32) -> u32 {
        let bits = token - DIRECT;
        let mut value = 0u64;
        let mut got = 0;
        while got < bits {
            if self.left == 0 {
                self.acc = self.words.get(self.next).copied().unwrap_or(0);
                self.next += 1;
                self.left = 64;
            }
            // at most 31 bits (`bits` < 32)
            let take = (bits - got).min(self.left);
            value |= (self.acc & ((1u64 << take) - 1)) << got;
            self.acc >>= take;
            self.left -= take;
            got += take;
        }
        DIRECT - 1 + (1u32 << bits) + value as u32
    }
}

impl SpeedFirst {
    /// Codes `seq` with quantisation step `step`.
    pub fn encode(seq: &Sequence, step: f64) -> SpeedFirst {
        let stencils = Stencils::new(seq);
        let n = stencils.order.len();
        let mut counts = [[0u32; 256]; 3];
        let mut sums = vec![0f64; n * 3];
        let mut prev = vec![0f64; n * 3];
        let mut cur = vec![0f64; n * 3];
        let mut frames = Vec::with_capacity(seq.frame_count());
        for (t, input) in seq.frames().enumerate() {
            let tables = Table::tables(&counts);
            counts = [[0u32; 256]; 3];
            std::mem::swap(&mut prev, &mut cur);
            let mut tokens = Vec::with_capacity(n * 3);
            let mut raw = BitWriter::default();
            for i in 0..n {
                let p = stencils.predict(i, &cur, &prev, &mut sums, t == 0);
                let x = &input[stencils.order[i] as usize * 3..][..3];
                for a in 0..3 {
                    let index = ((f64::from(x[a]) - p[a]) / step).round().clamp(-1e9, 1e9);
                    cur[i * 3 + a] = p[a] + index * step;
                    let (token, bits, value) = tokenise(zigzag(index as i64) as u32);
                    counts[a][token as usize] += 1;
                    raw.put(value, bits);
                    tokens.push(token as u8);
                }
            }
            frames.push(code_tokens(&tokens, &tables, raw));
        }
        SpeedFirst {
            frames,
            stencils,
            step,
        }
    }

    /// Bytes of the coded frames.
    pub fn len(&self) -> usize {
        self.frames
            .iter()
            .map(|f| f.words.len() * 2 + 12 + f.raw_bits.div_ceil(8) + FRAME_FRAMING)
            .sum()
    }

    /// Decodes every frame into `out` (one frame in the input's vertex order, reused),
    /// calling `sink` after each.
    pub fn decode(&self, out: &mut Vec<f32>, mut sink: impl FnMut(&[f32])) {
        let s = &self.stencils;
        let n = s.order.len();
        out.resize(n * 3, 0.0);
        let mut counts = [[0u32; 256]; 3];
        let mut sums = vec![0f64; n * 3];
        let mut prev = vec![0f64; n * 3];
        let mut cur = vec![0f64; n * 3];
        for (t, frame) in self.frames.iter().enumerate() {
            let tables = Table::tables(&counts);
            counts = [[0u32; 256]; 3];
            std::mem::swap(&mut prev, &mut cur);
            let mut states = frame.states;
            let mut words = frame.words.iter();
            let mut raw = BitReader {
                words: &frame.raw,
                next: 0,
                acc: 0,
                left: 0,
            };
            for i in 0..n {
                let mut offset = [0f64; 3];
                for a in 0..3 {
                    let x = states[a];
                    let slot = x & (SCALE - 1);
                    let token = tables[a].token[slot as usize];
                    let e = tables[a].interval[token as usize];
                    let mut y = (e >> 16) * (x >> PROB_BITS) + slot - (e & 0xffff);
                    if y < RANS_L {
                        y = y << 16 | u32::from(words.next().copied().unwrap_or(0));
                    }
                    states[a] = y;
                    counts[a][token as usize] += 1;
                    let token = u32::from(token);
                    let z = if token < DIRECT {
                        token
                    } else {
                        raw.escape(token)
                    };
                    offset[a] = unzigzag(u64::from(z)) as f64 * self.step;
                }
                let p = s.predict(i, &cur, &prev, &mut sums, t == 0);
                let c = &mut cur[i * 3..i * 3 + 3];
                c[0] = p[0] + offset[0];
                c[1] = p[1] + offset[1];
                c[2] = p[2] + offset[2];
            }
            for (c, &v) in cur.chunks_exact(3).zip(&s.order) {
                let o = &mut out[v as usize * 3..v as usize * 3 + 3];
                o[0] = c[0] as f32;
                o[1] = c[1] as f32;
                o[2] = c[2] as f32;
            }
            sink(out);
        }
    }
}

/// rANS-codes `tokens` (axis `j % 3` in lane and table `j % 3`), last first, so that
/// the decoder reads forward.
fn code_tokens(tokens: &[u8], tables: &[Table; 3], raw: BitWriter) -> CodedFrame {
    let mut states = [RANS_L; 3];
    let mut words = Vec::new();
    for (j, &token) in tokens.iter().enumerate().rev() {
        let lane = j % 3;
        let e = tables[lane].interval[usize::from(token)];
        let (freq, cum) = (e >> 16, e & 0xffff);
        let mut x = states[lane];
        if x >= ((RANS_L >> PROB_BITS) << 16) * freq {
            words.push(x as u16);
            x >>= 16;
        }
        states[lane] = ((x / freq) << PROB_BITS) + x % freq + cum;
    }
    words.reverse();
    let (raw, raw_bits) = raw.finish();
    CodedFrame {
        words,
        states,
        raw,
        raw_bits,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dynmesh::Connectivity;

    #[test]
    fn every_coordinate_decodes_within_half_a_step() {
        // a strip of quads, moving, with one vertex far away (escapes with raw bits)
        let mut tris = Vec::new();
        for i in 0..8u32 {
            tris.push([2 * i, 2 * i + 1, 2 * i + 3]);
            tris.push([2 * i, 2 * i + 3, 2 * i + 2]);
        }
        let c = Connectivity::from_triangles(&tris);
        let frames: Vec<Vec<f32>> = (0..6)
            .map(|f| {
                let t = f as f32 * 0.37;
                (0..18)
                    .flat_map(|v| {
                        let x = (v / 2) as f32 + (t + v as f32).sin() * 0.1;
                        let far = if v == 17 {
                            1000.0 * (f as f32 + 1.0)
                        } else {
                            0.0
                        };
                        [x, (v % 2) as f32 + t, far + t * t]
                    })
                    .collect()
            })
            .collect();
        let seq = Sequence::from_frames(c, &frames).unwrap();
        let step = 0.001;
        let code = SpeedFirst::encode(&seq, step);
        assert!(code.len() > 0);
        let mut out = Vec::new();
        let mut f = 0;
        code.decode(&mut out, |frame| {
            for (a, b) in frame.iter().zip(seq.frame(f)) {
                let tolerance = step / 2.0 * (1.0 + 1e-6) + f64::from(b.abs()) * 1e-7;
                assert!(
                    f64::from((a - b).abs()) <= tolerance,
                    "frame {f}: {a} vs {b}"
                );
            }
            f += 1;
        });
        assert_eq!(f, 6);
    }

    #[test]
    fn tokens_and_zigzag_round_trip() {
        for r in [
            0,
            1,
            -1,
            7,
            -8,
            8,
            1000,
            -1000,
            1 << 29,
            -(1 << 29),
            i32::MAX,
            i32::MIN,
        ] {
            let z = zigzag(i64::from(r)) as u32;
            assert_eq!(unzigzag(u64::from(z)), i64::from(r));
            let (token, bits, value) = tokenise(z);
            assert!((token as usize) < TOKENS);
            let mut w = BitWriter::default();
            w.put(value, bits);
            let (words, _) = w.finish();
            let mut rd = BitReader {
                words: &words,
                next: 0,
                acc: 0,
                left: 0,
            };
            let back = if token < DIRECT {
                token
            } else {
                rd.escape(token)
            };
            assert_eq!(back, z, "r {r}");
        }
    }
}
