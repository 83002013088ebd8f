//! A measurement for issue 29, not a codec: how fast would a grid coding decode whose
//! coding order is cut into `R` runs ("regions"), each run predicting only from coded
//! neighbours in its own run, so that one SIMD lane decodes each run?
//!
//! The coding is the fast profile's temporal frame, simplified: grid positions in
//! sixteenths of a step (12 bits over the sequence's box), residuals in whole steps
//! through the closed loop, prediction = base position + the mean of the coded
//! neighbours' motion in the run (or the previous position's motion in the run), tokens
//! 0..31 direct and escapes with raw bits, static tables per frame and axis fitted to
//! the frame, 3 × R interleaved rANS lanes (32-bit states, 16-bit words, 12-bit
//! frequencies), word `j` of a step read in the order (axis, run). No rate-distortion
//! choice, no second-order or spatial frames; the first frame is given to the decoder.
//!
//! The decoders, every frame of every one checked against the encoder's reconstruction,
//! timed rep by rep in turn with the library's own fast-profile decoder on the same
//! sequence (`Decoder::new` timed alone too, so that its frames can be compared alone):
//! - `scalar, R = 1` and `scalar, R = 4`: a plain scalar loop, not tuned;
//! - `simd, R = 4`: the four runs in the four lanes of 128-bit vectors (SSE4.1), the
//!   table look-ups four scalar loads, the `f64` output in 256-bit AVX; variants with
//!   AVX2 gathers for the look-ups, with the mean in `f64`, and SSE4.1 alone.
//!
//! usage: cargo run --release -- DATASET_DIR [REPS]   (x86-64; the SIMD rows need AVX2)

#![allow(clippy::needless_range_loop)]

use std::arch::x86_64::*;
use std::path::Path;
use std::time::Instant;

const PROB_BITS: u32 = 12;
const SCALE: u32 = 1 << PROB_BITS;
const RANS_L: u32 = 1 << 16;
const DIRECT: u32 = 32;
const TOKENS: usize = DIRECT as usize + 32;

type P = [i32; 4]; // x y z and a zero lane

fn zigzag(r: i32) -> u32 {
    ((r << 1) ^ (r >> 31)) as u32
}

fn unzigzag(z: u32) -> i32 {
    ((z >> 1) as i32) ^ -((z & 1) as i32)
}

fn mean(d: i32, inverse: u32) -> i32 {
    ((i64::from(d) * i64::from(inverse) + (1 << 15)) >> 16) as i32
}

/// The coding positions cut into `runs` runs of `steps` positions (the last padded).
struct Layout {
    runs: usize,
    steps: usize,
    n: usize,
    /// The vertex of each position, `V` (a spare output row) for padding.
    order: Vec<u32>,
    /// Per position `p = k * steps + s`: its packed inverse (bit 31: the previous
    /// position in the run is a coded neighbour), the count of its other coded
    /// neighbours in its run, then those; `start[p]` is where it begins.
    code: Vec<u32>,
    start: Vec<u32>,
    /// The same entries in decoding order (step by step, the runs in turn), each
    /// followed by its vertex.
    by_step: Vec<u32>,
}

impl Layout {
    fn new(t: &dynmesh::traversal::Traversal, runs: usize, v: usize) -> Layout {
        let n = t.order().len();
        let steps = n.div_ceil(runs);
        let mut position = vec![0usize; v];
        for (i, &x) in t.order().iter().enumerate() {
            position[x as usize] = i;
        }
        let mut order = vec![v as u32; runs * steps];
        order[..n].copy_from_slice(t.order());
        let mut code = Vec::new();
        let mut start = Vec::new();
        for p in 0..runs * steps {
            start.push(code.len() as u32);
            let run = p / steps;
            let coded: Vec<usize> = if p < n {
                t.coded_neighbours(p)
                    .iter()
                    .map(|&x| position[x as usize])
                    .filter(|&q| q / steps == run && q < p)
                    .collect()
            } else {
                Vec::new()
            };
            let k = coded.len() as u32;
            let inv = (65536 + k / 2).checked_div(k).unwrap_or(0);
            let previous = (p % steps > 0).then(|| p - 1);
            let head = code.len();
            code.extend([inv, 0]);
            for &q in &coded {
                if Some(q) == previous {
                    code[head] |= 1 << 31;
                } else {
                    code.push(q as u32);
                }
            }
            code[head + 1] = (code.len() - head - 2) as u32;
        }
        let mut by_step = Vec::new();
        for s in 0..steps {
            for k in 0..runs {
                let p = k * steps + s;
                let c = &code[start[p] as usize..];
                by_step.extend_from_slice(&c[..2 + c[1] as usize]);
                by_step.push(order[p]);
            }
        }
        Layout {
            runs,
            steps,
            n,
            order,
            code,
            start,
            by_step,
        }
    }

    fn len(&self) -> usize {
        self.runs * self.steps
    }
}

/// Position `p`'s prediction of its motion from `motion` and the run's previous `prev`.
fn predict(l: &Layout, p: usize, motion: &[P], prev: P) -> P {
    let c = &l.code[l.start[p] as usize..];
    let (packed, count) = (c[0], c[1] as usize);
    let with = -((packed >> 31) as i32);
    let mut d = [prev[0] & with, prev[1] & with, prev[2] & with, 0];
    for &q in &c[2..2 + count] {
        for a in 0..3 {
            d[a] = d[a].wrapping_add(motion[q as usize][a]);
        }
    }
    let inv = packed & 0x7fff_ffff;
    let alone = -i32::from(inv == 0);
    let mut m = [0; 4];
    for a in 0..3 {
        m[a] = mean(d[a], inv).wrapping_add(prev[a] & alone);
    }
    m
}

struct Tables {
    freq: [[u32; TOKENS]; 3],
}

fn normalise(counts: &[u32; TOKENS]) -> [u32; TOKENS] {
    let total: u64 = counts.iter().map(|&c| u64::from(c)).sum();
    let mut f = [0u32; TOKENS];
    if total == 0 {
        f[0] = SCALE;
        return f;
    }
    for s in 0..TOKENS {
        if counts[s] > 0 {
            f[s] = ((u64::from(counts[s]) * u64::from(SCALE) / total) as u32).max(1);
        }
    }
    let sum: u32 = f.iter().sum();
    let big = (0..TOKENS).max_by_key(|&s| f[s]).unwrap();
    f[big] = (f[big] as i64 + i64::from(SCALE) - i64::from(sum)) as u32;
    f
}

fn tokenise(z: u32) -> (u32, u32, u32) {
    if z < DIRECT {
        return (z, 0, 0);
    }
    let v = u64::from(z) - u64::from(DIRECT - 1);
    let bits = 63 - v.leading_zeros();
    (DIRECT + bits, bits, (v - (1u64 << bits)) as u32)
}

struct Frame {
    tables: Tables,
    states: Vec<u32>,
    /// Padded with 8 zero words.
    words: Vec<u16>,
    raw: Vec<u8>,
    word_count: usize,
    /// Tokens that escaped (raw bits follow).
    escapes: usize,
}

/// Codes frame `q` (grid positions, in position order) after `base`.
fn encode_frame(l: &Layout, base: &[P], q: &[P], motion: &mut Vec<P>) -> Frame {
    let (runs, steps) = (l.runs, l.steps);
    motion.clear();
    motion.resize(l.len(), [0; 4]);
    let mut tokens = vec![0u8; l.len() * 3];
    let mut raw_items = vec![(0u32, 0u32); l.len() * 3];
    let mut counts = [[0u32; TOKENS]; 3];
    let mut escapes = 0;
    let mut prev = vec![[0i32; 4]; runs];
    for s in 0..steps {
        for k in 0..runs {
            let p = k * steps + s;
            let pred = predict(l, p, motion, prev[k]);
            // closed loop on the grid: positions in sixteenths of a step, residuals
            // in whole steps (the fast profile's rule)
            let mut m = pred;
            for a in 0..3 {
                let target = if p < l.n {
                    q[p][a] - base[p][a]
                } else {
                    pred[a]
                };
                let r = (target - pred[a] + 8).div_euclid(16);
                m[a] = pred[a] + (r << 4);
                let (t, bits, v) = tokenise(zigzag(r));
                let j = (s * 3 + a) * runs + k;
                tokens[j] = t as u8;
                raw_items[j] = (v, bits);
                counts[a][t as usize] += 1;
                escapes += usize::from(t >= DIRECT);
            }
            motion[p] = m;
            prev[k] = m;
        }
    }
    let freq = [
        normalise(&counts[0]),
        normalise(&counts[1]),
        normalise(&counts[2]),
    ];
    let mut cum = [[0u32; TOKENS]; 3];
    for a in 0..3 {
        let mut c = 0;
        for s in 0..TOKENS {
            cum[a][s] = c;
            c += freq[a][s];
        }
    }
    let mut states = vec![RANS_L; runs * 3];
    let mut words = Vec::new();
    for j in (0..tokens.len()).rev() {
        let k = j % runs;
        let a = (j / runs) % 3;
        let lane = a * runs + k;
        let t = usize::from(tokens[j]);
        let (f, c) = (freq[a][t], cum[a][t]);
        let mut x = states[lane];
        if u64::from(x) >= u64::from((RANS_L >> PROB_BITS) << 16) * u64::from(f) {
            words.push(x as u16);
            x >>= 16;
        }
        states[lane] = ((x / f) << PROB_BITS) + x % f + c;
    }
    words.reverse();
    let word_count = words.len();
    words.extend([0; 8]);
    let mut acc = 0u64;
    let mut used = 0;
    let mut raw = Vec::new();
    for &(v, bits) in &raw_items {
        acc |= u64::from(v) << used;
        used += bits;
        while used >= 8 {
            raw.push(acc as u8);
            acc >>= 8;
            used -= 8;
        }
    }
    if used > 0 {
        raw.push(acc as u8);
    }
    raw.extend([0; 8]);
    Frame {
        tables: Tables { freq },
        states,
        words,
        raw,
        word_count,
        escapes,
    }
}

/// The decoder's tables of one axis: slot to token (padded for 4-byte gathers) and
/// token to `freq << 16 | cum`.
struct LaneTables {
    token: [[u8; SCALE as usize + 4]; 3],
    interval: [[u32; 64]; 3],
}

impl LaneTables {
    fn set(&mut self, t: &Tables) {
        for a in 0..3 {
            let mut cum = 0u32;
            for (s, &f) in t.freq[a].iter().enumerate() {
                self.interval[a][s] = f << 16 | cum;
                self.token[a][cum as usize..(cum + f) as usize].fill(s as u8);
                cum += f;
            }
        }
    }
}

struct Raw<'a> {
    bytes: &'a [u8],
    next: usize,
    acc: u64,
    left: u32,
}

impl Raw<'_> {
    #[cold]
    #[inline(never)]
    fn escape(&mut self, token: u32) -> u32 {
        self.escape_inline(token)
    }

    #[inline(always)]
    fn escape_inline(&mut self, token: u32) -> u32 {
        let bits = token - DIRECT;
        while self.left < bits {
            self.acc |= u64::from(self.bytes[self.next]) << self.left;
            self.next += 1;
            self.left += 8;
        }
        let value = (self.acc & ((1u64 << bits) - 1)) as u32;
        self.acc >>= bits;
        self.left -= bits;
        DIRECT - 1 + (1u32 << bits) + value
    }
}

struct Output {
    origin: [f64; 4],
    scale: f64,
}

/// A frame to decode: its stream, and the decoder's tables and token counts.
struct Stream<'a> {
    layout: &'a Layout,
    frame: &'a Frame,
    tables: &'a mut LaneTables,
    counts: &'a mut [[u32; 64]; 3],
}

/// What a frame decodes from and into: the base frame, the frame's positions and
/// motion (position order), and the output (vertex order).
struct Buffers<'a> {
    base: &'a [P],
    cur: &'a mut [P],
    motion: &'a mut [P],
    out: &'a mut [[f32; 3]],
}

/// Scalar decoder of any `R`: writes frame positions into `cur`, `f32` into `out`.
fn decode_scalar(stream: Stream<'_>, buffers: Buffers<'_>, o: &Output) {
    let Stream {
        layout: l,
        frame: fr,
        tables: tab,
        counts,
    } = stream;
    let Buffers {
        base,
        cur,
        motion,
        out,
    } = buffers;
    let runs = l.runs;
    tab.set(&fr.tables);
    let mut x = fr.states.clone();
    let mut next = 0usize;
    let mut raw = Raw {
        bytes: &fr.raw,
        next: 0,
        acc: 0,
        left: 0,
    };
    // (at most 4 runs)
    let mut prev = [[0i32; 4]; 4];
    let mut r = [[0i32; 4]; 4];
    for s in 0..l.steps {
        for a in 0..3 {
            for k in 0..runs {
                let lane = a * runs + k;
                let st = x[lane];
                let slot = st & (SCALE - 1);
                let token = tab.token[a][slot as usize];
                let e = tab.interval[a][usize::from(token)];
                let y = (e >> 16) * (st >> PROB_BITS) + slot - (e & 0xffff);
                let need = y < RANS_L;
                let w = u32::from(fr.words[next]);
                x[lane] = if need { y << 16 | w } else { y };
                next += usize::from(need);
                counts[a][usize::from(token)] += 1;
                let mut z = u32::from(token);
                if z >= DIRECT {
                    z = raw.escape(z);
                }
                r[k][a] = unzigzag(z);
            }
        }
        for k in 0..runs {
            let p = k * l.steps + s;
            let pred = predict(l, p, motion, prev[k]);
            let m = [
                pred[0].wrapping_add(r[k][0] << 4),
                pred[1].wrapping_add(r[k][1] << 4),
                pred[2].wrapping_add(r[k][2] << 4),
                0,
            ];
            prev[k] = m;
            motion[p] = m;
            let q = [base[p][0] + m[0], base[p][1] + m[1], base[p][2] + m[2], 0];
            cur[p] = q;
            let y = &mut out[l.order[p] as usize];
            for a in 0..3 {
                y[a] = (o.origin[a] + f64::from(q[a]) * o.scale) as f32;
            }
        }
    }
    assert_eq!(next, fr.word_count);
    assert!(x.iter().all(|&s| s == RANS_L));
}

/// Shuffle controls: for each 4-bit mask of lanes needing a word, each such lane's
/// word (the next unread ones, in lane order) zero-extended into its 32 bits.
fn word_shuffles() -> [[u8; 16]; 16] {
    let mut t = [[0x80u8; 16]; 16];
    for m in 0..16usize {
        let mut i = 0u8;
        for k in 0..4 {
            if m & (1 << k) != 0 {
                t[m][4 * k] = 2 * i;
                t[m][4 * k + 1] = 2 * i + 1;
                i += 1;
            }
        }
    }
    t
}

macro_rules! simd_decoder {
    ($name:ident, $features:literal) => {
        /// The same streams for `R = 4`, the four runs in the four lanes.
        #[target_feature(enable = $features)]
        unsafe fn $name<const GATHER: bool, const INT_MEAN: bool, const AVX: bool>(
            stream: Stream<'_>,
            shuffles: &[[u8; 16]; 16],
            buffers: Buffers<'_>,
            o: &Output,
        ) {
            let Stream {
                layout: l,
                frame: fr,
                tables: tab,
                counts,
            } = stream;
            let Buffers {
                base,
                cur,
                motion,
                out,
            } = buffers;
            assert_eq!(l.runs, 4);
            tab.set(&fr.tables);
            let steps = l.steps;
            let mut xs = [
                _mm_loadu_si128(fr.states[0..4].as_ptr().cast()),
                _mm_loadu_si128(fr.states[4..8].as_ptr().cast()),
                _mm_loadu_si128(fr.states[8..12].as_ptr().cast()),
            ];
            let mut next = 0usize;
            let mut raw = Raw {
                bytes: &fr.raw,
                next: 0,
                acc: 0,
                left: 0,
            };
            let slot_mask = _mm_set1_epi32((SCALE - 1) as i32);
            let byte_mask = _mm_set1_epi32(0xff);
            let low16 = _mm_set1_epi32(0xffff);
            let zero = _mm_setzero_si128();
            let fifteen = _mm_set1_epi32(DIRECT as i32 - 1);
            let one = _mm_set1_epi32(1);
            let scale2 = _mm_set1_pd(o.scale);
            let origin_xy = _mm_loadu_pd(o.origin.as_ptr());
            let origin_z = _mm_loadu_pd(o.origin[2..].as_ptr());
            let mut prev = [zero; 4];
            let words = fr.words.as_ptr();
            let word_end = fr.words.len() - 8;
            let mut c = l.by_step.as_ptr();
            let half64 = _mm_set1_epi64x(1 << 15);
            let motion_p = motion.as_mut_ptr();
            for s in 0..steps {
                let mut rs = [zero; 3];
                macro_rules! axis {
                    ($a:expr) => {{
                        let a = $a;
                        let x = xs[a];
                        let slot = _mm_and_si128(x, slot_mask);
                        let (tok, e, t) = if GATHER {
                            let tok = _mm_and_si128(
                                _mm_i32gather_epi32::<1>(tab.token[a].as_ptr().cast(), slot),
                                byte_mask,
                            );
                            let e = _mm_i32gather_epi32::<4>(tab.interval[a].as_ptr().cast(), tok);
                            let t = [
                                _mm_extract_epi32::<0>(tok) as usize,
                                _mm_extract_epi32::<1>(tok) as usize,
                                _mm_extract_epi32::<2>(tok) as usize,
                                _mm_extract_epi32::<3>(tok) as usize,
                            ];
                            (tok, e, t)
                        } else {
                            let table = &tab.token[a];
                            let t = [
                                usize::from(table[_mm_extract_epi32::<0>(slot) as usize & 4095]),
                                usize::from(table[_mm_extract_epi32::<1>(slot) as usize & 4095]),
                                usize::from(table[_mm_extract_epi32::<2>(slot) as usize & 4095]),
                                usize::from(table[_mm_extract_epi32::<3>(slot) as usize & 4095]),
                            ];
                            let iv = &tab.interval[a];
                            let tok =
                                _mm_setr_epi32(t[0] as i32, t[1] as i32, t[2] as i32, t[3] as i32);
                            let e = _mm_setr_epi32(
                                iv[t[0] & 63] as i32,
                                iv[t[1] & 63] as i32,
                                iv[t[2] & 63] as i32,
                                iv[t[3] & 63] as i32,
                            );
                            (tok, e, t)
                        };
                        let freq = _mm_srli_epi32::<16>(e);
                        let cum = _mm_and_si128(e, low16);
                        let y = _mm_add_epi32(
                            _mm_mullo_epi32(freq, _mm_srli_epi32::<12>(x)),
                            _mm_sub_epi32(slot, cum),
                        );
                        let need = _mm_cmpeq_epi32(_mm_srli_epi32::<16>(y), zero);
                        let mask = _mm_movemask_ps(_mm_castsi128_ps(need)) as usize;
                        if next > word_end {
                            panic!("words overrun");
                        }
                        let window = _mm_loadl_epi64(words.add(next).cast());
                        let w = _mm_shuffle_epi8(
                            window,
                            _mm_loadu_si128(shuffles[mask].as_ptr().cast()),
                        );
                        xs[a] = _mm_blendv_epi8(y, _mm_or_si128(_mm_slli_epi32::<16>(y), w), need);
                        next += mask.count_ones() as usize;
                        let mut z = tok;
                        // counts for the next frame's tables (the fast profile derives them)
                        for &t in &t {
                            counts[a][t & 63] += 1;
                        }
                        if _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(tok, fifteen))) != 0 {
                            let mut v = t.map(|t| t as u32);
                            for t in &mut v {
                                if *t >= DIRECT {
                                    *t = raw.escape_inline(*t);
                                }
                            }
                            z = _mm_loadu_si128(v.as_ptr().cast());
                        }
                        rs[a] = _mm_slli_epi32::<4>(_mm_xor_si128(
                            _mm_srli_epi32::<1>(z),
                            _mm_sub_epi32(zero, _mm_and_si128(z, one)),
                        ));
                    }};
                }
                axis!(0);
                axis!(1);
                axis!(2);
                // residuals per run: [x y z 0]
                let t0 = _mm_unpacklo_epi32(rs[0], rs[1]);
                let t1 = _mm_unpackhi_epi32(rs[0], rs[1]);
                let t2 = _mm_unpacklo_epi32(rs[2], zero);
                let t3 = _mm_unpackhi_epi32(rs[2], zero);
                let rk = [
                    _mm_unpacklo_epi64(t0, t2),
                    _mm_unpackhi_epi64(t0, t2),
                    _mm_unpacklo_epi64(t1, t3),
                    _mm_unpackhi_epi64(t1, t3),
                ];
                for k in 0..4 {
                    let p = k * steps + s;
                    let packed = *c;
                    let count = *c.add(1) as usize;
                    let with = _mm_set1_epi32(-((packed >> 31) as i32));
                    let mut d = _mm_and_si128(prev[k], with);
                    let others = c.add(2);
                    for i in 0..count {
                        let q = *others.add(i) as usize;
                        d = _mm_add_epi32(d, _mm_loadu_si128(motion_p.add(q).cast()));
                    }
                    let vertex = *others.add(count) as usize;
                    c = others.add(count + 1);
                    let inv = packed & 0x7fff_ffff;
                    let alone = _mm_set1_epi32(-i32::from(inv == 0));
                    let mean = if INT_MEAN {
                        let invs = _mm_set1_epi64x(i64::from(inv));
                        let even = _mm_add_epi64(_mm_mul_epi32(d, invs), half64);
                        let odd =
                            _mm_add_epi64(_mm_mul_epi32(_mm_srli_epi64::<32>(d), invs), half64);
                        // the low 32 bits of a 64-bit >> 16 are the same logical or arithmetic
                        _mm_blend_epi16::<0b1100_1100>(
                            _mm_srli_epi64::<16>(even),
                            _mm_slli_epi64::<16>(odd),
                        )
                    } else {
                        let t = _mm256_add_pd(
                            _mm256_mul_pd(_mm256_cvtepi32_pd(d), _mm256_set1_pd(f64::from(inv))),
                            _mm256_set1_pd(32768.0),
                        );
                        _mm256_cvttpd_epi32(_mm256_floor_pd(_mm256_mul_pd(
                            t,
                            _mm256_set1_pd(1.0 / 65536.0),
                        )))
                    };
                    let m =
                        _mm_add_epi32(_mm_add_epi32(mean, _mm_and_si128(prev[k], alone)), rk[k]);
                    prev[k] = m;
                    _mm_storeu_si128(motion_p.add(p).cast(), m);
                    let q = _mm_add_epi32(_mm_loadu_si128(base.as_ptr().add(p).cast()), m);
                    _mm_storeu_si128(cur.as_mut_ptr().add(p).cast(), q);
                    let f = if AVX {
                        _mm256_cvtpd_ps(_mm256_add_pd(
                            _mm256_mul_pd(_mm256_cvtepi32_pd(q), _mm256_set1_pd(o.scale)),
                            _mm256_loadu_pd(o.origin.as_ptr()),
                        ))
                    } else {
                        let xy = _mm_add_pd(_mm_mul_pd(_mm_cvtepi32_pd(q), scale2), origin_xy);
                        let z = _mm_add_pd(
                            _mm_mul_pd(_mm_cvtepi32_pd(_mm_unpackhi_epi64(q, q)), scale2),
                            origin_z,
                        );
                        _mm_movelh_ps(_mm_cvtpd_ps(xy), _mm_cvtpd_ps(z))
                    };
                    let y = out[vertex].as_mut_ptr();
                    _mm_storel_epi64(y.cast(), _mm_castps_si128(f));
                    *y.add(2) = _mm_cvtss_f32(_mm_movehl_ps(f, f));
                }
            }
            assert_eq!(next, fr.word_count);
            let mut ends = [0u32; 12];
            for a in 0..3 {
                _mm_storeu_si128(ends[4 * a..].as_mut_ptr().cast(), xs[a]);
            }
            assert!(ends.iter().all(|&s| s == RANS_L));
        }
    };
}

simd_decoder!(decode_simd, "avx2,sse4.1,popcnt");
simd_decoder!(decode_sse, "sse4.1,ssse3,popcnt");

struct Coded {
    layout: Layout,
    first: Vec<P>,
    frames: Vec<Frame>,
    truth: Vec<Vec<P>>,
}

fn code(
    seq: &dynmesh::Sequence,
    t: &dynmesh::traversal::Traversal,
    runs: usize,
    grid: &[Vec<P>],
) -> Coded {
    let layout = Layout::new(t, runs, seq.vertex_count());
    let per_position = |f: &Vec<P>| -> Vec<P> {
        let mut v = vec![[0; 4]; layout.len()];
        for p in 0..layout.n {
            v[p] = f[layout.order[p] as usize];
        }
        v
    };
    let first = per_position(&grid[0]);
    let mut motion = Vec::new();
    let mut frames = Vec::new();
    let mut truth = Vec::new();
    let mut base = first.clone();
    for g in &grid[1..] {
        let q = per_position(g);
        let fr = encode_frame(&layout, &base, &q, &mut motion);
        // the decoder's positions (padding follows its prediction)
        let mut cur = vec![[0; 4]; layout.len()];
        for p in 0..layout.len() {
            for a in 0..3 {
                cur[p][a] = base[p][a] + motion[p][a];
            }
        }
        frames.push(fr);
        truth.push(cur.clone());
        base = cur;
    }
    Coded {
        layout,
        first,
        frames,
        truth,
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = Path::new(args.get(1).expect("usage: simd-regions DATASET_DIR [REPS]"));
    let reps: usize = args.get(2).map_or(9, |r| r.parse().unwrap());
    let seq = dynmesh_io::read_sequence(path, &dynmesh_io::ReadOptions::default()).unwrap();
    let (v, f) = (seq.vertex_count(), seq.frame_count());
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for fr in seq.frames() {
        for c in fr.chunks_exact(3) {
            for a in 0..3 {
                lo[a] = lo[a].min(f64::from(c[a]));
                hi[a] = hi[a].max(f64::from(c[a]));
            }
        }
    }
    let step = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max) / 4095.0;
    let grid: Vec<Vec<P>> = seq
        .frames()
        .map(|fr| {
            fr.chunks_exact(3)
                .map(|c| {
                    let g = |a: usize| ((f64::from(c[a]) - lo[a]) / step * 16.0).round() as i32;
                    [g(0), g(1), g(2), 0]
                })
                .collect()
        })
        .collect();
    let t = dynmesh::traversal::Traversal::new(seq.connectivity(), v);
    let o = Output {
        origin: [lo[0], lo[1], lo[2], 0.0],
        scale: step / 16.0,
    };
    let vf = (v * (f - 1)) as f64;
    let shuffles = word_shuffles();
    let mut tab = Box::new(LaneTables {
        token: [[0; SCALE as usize + 4]; 3],
        interval: [[0; 64]; 3],
    });
    let simd = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("sse4.1");
    println!("{}: {v} vertices x {f} frames, 12 bits", path.display());
    // the library's fast profile on the same sequence, decoded side by side
    let stream = dynmesh::encode(&seq, &dynmesh::EncodeOptions::fast()).unwrap();
    let library = |frames: &mut Vec<f32>| {
        let mut dec = dynmesh::Decoder::new(&stream, &dynmesh::DecodeOptions::default()).unwrap();
        frames.resize(dec.frame_len(), 0.0);
        while dec.next_frame_into(frames).unwrap() {
            std::hint::black_box(&frames);
        }
    };
    println!(
        "library fast profile: {:.3} bpvf (whole stream)",
        stream.len() as f64 * 8.0 / (v * f) as f64
    );
    let codings: Vec<Coded> = [1usize, 4]
        .iter()
        .map(|&runs| code(&seq, &t, runs, &grid))
        .collect();
    for c in &codings {
        let bits: usize = c
            .frames
            .iter()
            .map(|fr| fr.word_count * 16 + (fr.raw.len() - 8) * 8)
            .sum();
        let escapes: usize = c.frames.iter().map(|fr| fr.escapes).sum();
        println!(
            "R = {}: {:.3} bpvf of tokens and raw bits (tables and states not counted), \
             escapes {:.2}% of tokens",
            c.layout.runs,
            bits as f64 / vf,
            escapes as f64 / (3.0 * vf) * 100.0
        );
    }
    let mut variants: Vec<(&str, usize)> = vec![
        ("library fast profile (setup included)", 0),
        ("library setup alone (Decoder::new)", 9),
        ("scalar, R = 1", 1),
        ("scalar, R = 4", 2),
    ];
    if simd {
        variants.extend([
            ("simd, R = 4, gathers", 3),
            ("simd, R = 4, f64 mean", 4),
            ("simd, R = 4", 5),
            ("simd, R = 4, SSE4.1 only", 6),
        ]);
    }
    let mut times = vec![Vec::new(); variants.len()];
    let mut lib_frames = Vec::new();
    let mut out = vec![[0f32; 3]; v + 1];
    for rep in 0..reps {
        for (slot, &(name, id)) in variants.iter().enumerate() {
            if id == 9 {
                let t0 = Instant::now();
                std::hint::black_box(
                    dynmesh::Decoder::new(&stream, &dynmesh::DecodeOptions::default()).unwrap(),
                );
                times[slot].push(t0.elapsed().as_secs_f64());
                continue;
            }
            if id == 0 {
                let t0 = Instant::now();
                library(&mut lib_frames);
                times[slot].push(t0.elapsed().as_secs_f64() * (f - 1) as f64 / f as f64);
                continue;
            }
            let c = &codings[usize::from(id != 1)];
            let n = c.layout.len();
            let mut base = c.first.clone();
            let mut cur = vec![[0; 4]; n];
            let mut motion = vec![[0; 4]; n];
            let mut counts = [[0u32; 64]; 3];
            let t0 = Instant::now();
            for (i, fr) in c.frames.iter().enumerate() {
                let l = &c.layout;
                // SAFETY: AVX2 and SSE4.1 were detected above (`simd`); the layout's
                // indices are in range by construction.
                let stream = Stream {
                    layout: l,
                    frame: fr,
                    tables: &mut tab,
                    counts: &mut counts,
                };
                let buffers = Buffers {
                    base: &base,
                    cur: &mut cur,
                    motion: &mut motion,
                    out: &mut out,
                };
                macro_rules! vector {
                    ($f:ident, $gather:expr, $int_mean:expr, $avx:expr) => {
                        unsafe { $f::<$gather, $int_mean, $avx>(stream, &shuffles, buffers, &o) }
                    };
                }
                match id {
                    3 => vector!(decode_simd, true, true, true),
                    4 => vector!(decode_simd, false, false, true),
                    5 => vector!(decode_simd, false, true, true),
                    6 => vector!(decode_sse, false, true, false),
                    _ => decode_scalar(stream, buffers, &o),
                }
                std::hint::black_box(&out);
                if rep == 0 {
                    assert!(cur == c.truth[i], "{name}: frame {} differs", i + 1);
                }
                std::mem::swap(&mut base, &mut cur);
            }
            times[slot].push(t0.elapsed().as_secs_f64());
            std::hint::black_box(&counts);
        }
    }
    let lib = median(times[0].clone());
    let setup = median(times[1].clone());
    println!(
        "library frames alone (setup's median taken off): {:.1} M vertex-frames/s",
        vf / (lib - setup) / 1e6
    );
    println!(
        "M vertex-frames/s of frames 1.., medians of {reps}, variants interleaved rep by rep:"
    );
    for (slot, &(name, _)) in variants.iter().enumerate() {
        let t = median(times[slot].clone());
        println!(
            "  {name}: {:.1} ({:.2} x the library)",
            vf / t / 1e6,
            lib / t
        );
    }
}
