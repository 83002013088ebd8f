//! rANS (range asymmetric numeral systems) with count-driven frequency tables, for
//! `residual_coding` 1 (spec `spec/residuals.md` section 2).
//!
//! A stream carries [`LANES`] coder states, 32 bits each, and one shared sequence of
//! 16-bit words. The coder supports interleaved lanes (every operation names its lane;
//! a lane's state depends only on its own operations), but the bitstream uses one: the
//! residual contexts already chain the three axes of a vertex, three lanes decoded no
//! faster, and every lane costs 4 bytes of final state per frame. The decoder reads
//! forward; the encoder therefore codes the operations in reverse ([`RansEncoder`]
//! records them first).
//!
//! A [`RansModel`] is a table of at most `N` symbols whose frequencies (summing to
//! `2^PROB_BITS`) are rebuilt from adaptive counts every [`REBUILD_PERIOD`] symbols it
//! coded, so the cost of rebuilding is a small constant per symbol while the table
//! follows the statistics. Between rebuilds the table is static, and decoding a symbol
//! is a masked slot, a short walk over the cumulative bounds (small symbols are the
//! frequent ones), one multiply-add and at most one 16-bit refill.
//!
//! Everything is integer arithmetic. The decoder accepts untrusted bytes: it never
//! panics, allocates nothing and does bounded work per operation; reading past the end
//! yields zero words and is reported by [`RansDecoder::finish`].

use super::EntropyError;

/// Frequencies of a [`RansModel`] sum to `2^PROB_BITS`.
pub const PROB_BITS: u32 = 12;
/// `2^PROB_BITS`.
pub const PROB_SCALE: u32 = 1 << PROB_BITS;
/// The lower bound of a normalised state; states live in `[RANS_L, 2^32)`.
pub const RANS_L: u32 = 1 << 16;
/// States per stream (see the module documentation).
pub const LANES: usize = 1;
/// Bytes of the state header of a stream (`LANES` little-endian `u32`).
pub const STATE_BYTES: usize = 4 * LANES;
/// What one occurrence adds to its symbol's count (initial counts are 1 or a prior).
pub const COUNT_INCREMENT: u32 = 32;
/// Counts are halved (rounding up) at a rebuild when their total exceeds this.
pub const COUNT_LIMIT: u32 = 1 << 13;
/// A table is rebuilt after every `REBUILD_PERIOD` symbols it coded.
pub const REBUILD_PERIOD: u32 = 32;

/// `lane` if it exists, else the last lane.
#[inline]
const fn lane_index(lane: usize) -> usize {
    if lane < LANES {
        lane
    } else {
        LANES - 1
    }
}

/// The most raw bits one operation carries.
pub const MAX_RAW_BITS: u32 = 16;

/// An adaptive frequency table over `n <= N` symbols.
#[derive(Clone, Debug)]
pub struct RansModel<const N: usize> {
    /// `bound[s]` = cumulative frequency of the symbols `0..=s`; `PROB_SCALE` for
    /// unused symbols (never selected by the search).
    bound: [u16; N],
    /// `freq << 16 | cum` of every symbol.
    entry: [u32; N],
    counts: [u32; N],
    /// Symbols left to code before the next rebuild.
    left: u32,
    n: usize,
}

impl<const N: usize> RansModel<N> {
    /// A model over `n` symbols (`2 <= n <= N`, clamped) starting from `prior` counts
    /// (missing or zero entries count 1).
    pub fn new(n: usize, prior: &[u16]) -> Self {
        let n = n.clamp(2, N);
        let mut counts = [0u32; N];
        for (s, c) in counts.iter_mut().enumerate().take(n) {
            *c = u32::from(prior.get(s).copied().unwrap_or(1).max(1));
        }
        let mut m = RansModel {
            bound: [PROB_SCALE as u16; N],
            entry: [0; N],
            counts,
            left: 0,
            n,
        };
        m.rebuild();
        m
    }

    /// Recomputes the frequencies from the counts (halving them first when their total
    /// exceeds [`COUNT_LIMIT`]) and the point of the next rebuild.
    fn rebuild(&mut self) {
        let mut total: u32 = self.counts.iter().sum();
        if total > COUNT_LIMIT {
            total = 0;
            for c in self.counts.iter_mut() {
                *c = c.div_ceil(2);
                total += *c;
            }
        }
        // every symbol gets 1, the rest of the scale is shared in proportion to the
        // counts (rounded down); what rounding leaves goes to symbol 0
        let spare = PROB_SCALE - self.n as u32;
        let inv = (u64::from(spare) << 32) / u64::from(total.max(1));
        let mut freq = [0u32; N];
        for (f, &c) in freq.iter_mut().zip(&self.counts) {
            // unused symbols (count 0) get 0
            *f = u32::from(c != 0) + ((u64::from(c) * inv) >> 32) as u32;
        }
        let sum: u32 = freq.iter().sum();
        freq[0] += PROB_SCALE.saturating_sub(sum);
        let mut cum = 0;
        for ((e, b), &f) in self.entry.iter_mut().zip(&mut self.bound).zip(&freq) {
            *e = f << 16 | cum;
            cum += f;
            *b = cum.min(PROB_SCALE) as u16;
        }
        self.left = REBUILD_PERIOD;
    }

    /// Counts one occurrence of `s` (`< n`), rebuilding the table when it is due.
    #[inline]
    pub fn update(&mut self, s: usize) {
        if let Some(c) = self.counts.get_mut(s) {
            *c += COUNT_INCREMENT;
        }
        self.left -= 1;
        if self.left == 0 {
            self.rebuild();
        }
    }

    /// `(cum, freq)` of symbol `s` (`< n`).
    #[inline]
    pub fn interval(&self, s: usize) -> (u32, u32) {
        let e = self.entry.get(s).copied().unwrap_or(0);
        (e & 0xffff, e >> 16)
    }

    /// The symbol whose interval holds `slot` (`< PROB_SCALE`).
    #[inline]
    fn find(&self, slot: u32) -> usize {
        let slot = slot as u16;
        // small symbols are the frequent ones: a walk from 0 is short on average; the
        // last symbol's bound is PROB_SCALE > slot, so it stops within the table
        let mut s = 0;
        while s < N - 1 && self.bound[s] <= slot {
            s += 1;
        }
        s
    }

    /// What coding `s` costs now, in bits (`12 - log2(freq)`; an unused symbol costs
    /// as much as the rarest possible one).
    pub fn bits(&self, s: usize) -> f32 {
        let f = self.interval(s).1.max(1);
        (PROB_BITS as f32) - (f as f32).log2()
    }

    /// Symbols of the model.
    pub fn symbols(&self) -> usize {
        self.n
    }
}

/// One recorded coding operation: `lane`, interval `[cum, cum + freq)` of `2^scale`.
#[derive(Clone, Copy, Debug)]
struct Op {
    lane: u8,
    scale: u8,
    freq: u16,
    cum: u16,
}

/// `ceil(2^64 / f)` for every frequency `f` in `2..=PROB_SCALE` (entries 0 and 1
/// unused).
static FREQUENCY_RECIPROCALS: [u64; PROB_SCALE as usize + 1] = {
    let mut r = [0u64; PROB_SCALE as usize + 1];
    let mut f = 2;
    while f <= PROB_SCALE as usize {
        r[f] = u64::MAX / f as u64 + 1;
        f += 1;
    }
    r
};

/// `s / f` for a state `s` and a frequency `f` in `2..=PROB_SCALE`, without the
/// division that would sit on the encoder's serial chain: `s * ceil(2^64 / f) / 2^64`
/// exceeds `s / f` by less than `s / 2^64 < 2^-32`, while the fraction of `s / f` is at
/// most `1 - 1/f` with `1/f >= 2^-12`, so the integer part is the quotient.
#[inline]
fn divide_by_frequency(s: u32, f: u32) -> u32 {
    match FREQUENCY_RECIPROCALS.get(f as usize) {
        Some(&m) if f >= 2 => ((u128::from(s) * u128::from(m)) >> 64) as u32,
        _ => s / f.max(1),
    }
}

/// Records operations in decoding order, then writes them in reverse.
#[derive(Clone, Debug, Default)]
pub struct RansEncoder {
    ops: Vec<Op>,
    /// scratch for [`RansEncoder::finish_reusing`]
    words: Vec<u16>,
}

impl RansEncoder {
    /// An encoder with nothing recorded.
    pub fn new() -> Self {
        RansEncoder::default()
    }

    /// An encoder with room for `ops` operations recorded without reallocation.
    pub fn with_capacity(ops: usize) -> Self {
        RansEncoder {
            ops: Vec::with_capacity(ops),
            words: Vec::new(),
        }
    }

    /// Records symbol `s` of `model` on `lane` and counts it in the model.
    #[inline]
    pub fn encode_symbol<const N: usize>(
        &mut self,
        lane: usize,
        model: &mut RansModel<N>,
        s: usize,
    ) {
        let (cum, freq) = model.interval(s);
        self.ops.push(Op {
            lane: lane as u8,
            scale: PROB_BITS as u8,
            freq: freq as u16,
            cum: cum as u16,
        });
        model.update(s);
    }

    /// Records the `n` low bits of `value` as raw bits on `lane`, at most
    /// [`MAX_RAW_BITS`] per operation (low parts first).
    pub fn encode_bits(&mut self, lane: usize, value: u32, n: u32) {
        let mut value = value;
        let mut n = n.min(32);
        while n > 0 {
            let k = n.min(MAX_RAW_BITS);
            self.ops.push(Op {
                lane: lane as u8,
                scale: k as u8,
                freq: 1,
                cum: (value & ((1 << k) - 1)) as u16,
            });
            value = value.checked_shr(k).unwrap_or(0);
            n -= k;
        }
    }

    /// The stream: the final states, then the words in decoding order.
    pub fn finish(mut self) -> Vec<u8> {
        self.finish_reusing()
    }

    /// [`RansEncoder::finish`], leaving the encoder empty with its buffers kept, so that
    /// coding frame after frame allocates nothing large.
    pub fn finish_reusing(&mut self) -> Vec<u8> {
        let mut x = [RANS_L; LANES];
        let words = &mut self.words;
        words.clear();
        for op in self.ops.iter().rev() {
            let lane = lane_index(usize::from(op.lane));
            let freq = u32::from(op.freq);
            let scale = u32::from(op.scale);
            let x_max = (u64::from(RANS_L >> scale) << 16) * u64::from(freq);
            let mut s = x[lane];
            if u64::from(s) >= x_max {
                words.push(s as u16);
                s >>= 16;
            }
            // raw bits (frequency 1) need no division: the same state, one shift;
            // symbols divide by their frequency's reciprocal
            x[lane] = if freq == 1 {
                (s << scale) + u32::from(op.cum)
            } else {
                let q = divide_by_frequency(s, freq);
                ((q << scale) + (s - q * freq)) + u32::from(op.cum)
            };
        }
        let mut out = Vec::with_capacity(STATE_BYTES + 2 * words.len());
        for s in x {
            out.extend_from_slice(&s.to_le_bytes());
        }
        for w in words.iter().rev() {
            out.extend_from_slice(&w.to_le_bytes());
        }
        self.ops.clear();
        out
    }

    /// Operations recorded so far.
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }
}

/// Decodes a stream written by [`RansEncoder`] over untrusted bytes.
#[derive(Clone, Debug)]
pub struct RansDecoder<'a> {
    x: [u32; LANES],
    input: &'a [u8],
    pos: usize,
    overrun: bool,
    invalid: bool,
}

impl<'a> RansDecoder<'a> {
    /// A decoder having read the states of `input`.
    pub fn new(input: &'a [u8]) -> Self {
        let mut d = RansDecoder {
            x: [RANS_L; LANES],
            input,
            pos: STATE_BYTES,
            overrun: false,
            invalid: false,
        };
        match input.get(..STATE_BYTES) {
            Some(head) => {
                for (x, b) in d.x.iter_mut().zip(head.chunks_exact(4)) {
                    *x = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                    if *x < RANS_L {
                        // no encoder writes such a state; keep the invariant
                        d.invalid = true;
                        *x = RANS_L;
                    }
                }
            }
            None => d.overrun = true,
        }
        d
    }

    #[inline]
    fn refill(&mut self, lane: usize) {
        if self.x[lane] < RANS_L {
            let w = match self.input.get(self.pos..self.pos + 2) {
                Some(b) => u32::from(u16::from_le_bytes([b[0], b[1]])),
                None => {
                    self.overrun = true;
                    0
                }
            };
            self.pos += 2;
            self.x[lane] = self.x[lane] << 16 | w;
        }
    }

    /// Decodes a symbol of `model` on `lane` (`< LANES`) and counts it in the model.
    #[inline(always)]
    pub fn decode_symbol<const N: usize>(
        &mut self,
        lane: usize,
        model: &mut RansModel<N>,
    ) -> usize {
        let lane = lane_index(lane);
        let x = self.x[lane];
        let slot = x & (PROB_SCALE - 1);
        let s = model.find(slot);
        let (cum, freq) = model.interval(s);
        // slot >= cum and slot - cum < freq by construction of the table
        self.x[lane] = freq * (x >> PROB_BITS) + slot.wrapping_sub(cum);
        self.refill(lane);
        model.update(s);
        s
    }

    /// Decodes one raw bit on `lane` (`decode_bits(lane, 1)`).
    #[inline]
    pub fn decode_bit(&mut self, lane: usize) -> u32 {
        let lane = lane_index(lane);
        let x = self.x[lane];
        self.x[lane] = x >> 1;
        self.refill(lane);
        x & 1
    }

    /// Decodes `n` raw bits on `lane` (as [`RansEncoder::encode_bits`] wrote them).
    #[inline]
    pub fn decode_bits(&mut self, lane: usize, n: u32) -> u32 {
        let lane = lane_index(lane);
        let mut v = 0;
        let mut shift = 0;
        let mut n = n.min(32);
        while n > 0 {
            let k = n.min(MAX_RAW_BITS);
            let x = self.x[lane];
            v |= (x & ((1 << k) - 1)) << shift;
            self.x[lane] = x >> k;
            self.refill(lane);
            shift += k;
            n -= k;
        }
        v
    }

    /// Checks the stream ended where it should: no read past the end, every state back
    /// to its initial value and every word used.
    pub fn finish(&self) -> Result<(), EntropyError> {
        if self.overrun || self.pos > self.input.len() {
            Err(EntropyError::Overrun)
        } else if self.invalid || self.x.iter().any(|&x| x != RANS_L) {
            Err(EntropyError::InvalidStream)
        } else if self.pos != self.input.len() {
            Err(EntropyError::TrailingBytes)
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::XorShift;
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Item {
        Sym(usize, usize, usize),
        Bits(usize, u32, u32),
    }

    fn script(seed: u64, len: usize) -> Vec<Item> {
        let mut rng = XorShift::new(seed);
        (0..len)
            .map(|_| {
                let lane = rng.below(LANES as u32) as usize;
                if rng.below(5) == 0 {
                    let n = rng.below(33);
                    let v = rng.next_u32() & (((1u64 << n) - 1) as u32);
                    Item::Bits(lane, v, n)
                } else {
                    // skewed: mostly small symbols, model 0 or 1
                    let m = rng.below(2) as usize;
                    let s = (rng.below(16).min(rng.below(16)).min(rng.below(16))) as usize;
                    Item::Sym(lane, m, s)
                }
            })
            .collect()
    }

    fn models() -> (Vec<RansModel<16>>, RansModel<32>) {
        (
            vec![RansModel::new(16, &[]), RansModel::new(11, &[100, 50, 1])],
            RansModel::new(30, &[]),
        )
    }

    fn encode(items: &[Item]) -> Vec<u8> {
        let (mut m, _) = models();
        let mut enc = RansEncoder::new();
        for &it in items {
            match it {
                Item::Sym(lane, k, s) => {
                    let s = s % m[k].symbols();
                    enc.encode_symbol(lane, &mut m[k], s)
                }
                Item::Bits(lane, v, n) => enc.encode_bits(lane, v, n),
            }
        }
        enc.finish()
    }

    fn decode(bytes: &[u8], items: &[Item]) -> (Vec<Item>, Result<(), EntropyError>) {
        let (mut m, _) = models();
        let mut dec = RansDecoder::new(bytes);
        let out = items
            .iter()
            .map(|&it| match it {
                Item::Sym(lane, k, _) => Item::Sym(lane, k, dec.decode_symbol(lane, &mut m[k])),
                Item::Bits(lane, _, n) => Item::Bits(lane, dec.decode_bits(lane, n), n),
            })
            .collect();
        (out, dec.finish())
    }

    fn normalised(items: &[Item]) -> Vec<Item> {
        let (m, _) = models();
        items
            .iter()
            .map(|&it| match it {
                Item::Sym(l, k, s) => Item::Sym(l, k, s % m[k].symbols()),
                b => b,
            })
            .collect()
    }

    #[test]
    fn round_trips_symbols_and_bits() {
        for seed in 0..40 {
            let items = script(seed, (seed as usize * 97) % 3000);
            let bytes = encode(&items);
            let (back, end) = decode(&bytes, &items);
            assert_eq!(back, normalised(&items), "seed {seed}");
            assert_eq!(end, Ok(()), "seed {seed}");
        }
    }

    #[test]
    fn frequency_reciprocals_give_the_quotients() {
        // every frequency; states at both sides of multiples of it across the whole
        // u32 range, and the largest states
        for f in 1..=PROB_SCALE {
            let mut states = vec![0, 1, u32::MAX, u32::MAX - 1, RANS_L, RANS_L - 1];
            for k in [
                1u64,
                2,
                3,
                255,
                65_535,
                65_536,
                1 << 20,
                (1 << 32) / u64::from(f),
            ] {
                let m = k * u64::from(f);
                for s in [m.wrapping_sub(1), m, m + 1] {
                    if let Ok(s) = u32::try_from(s) {
                        states.push(s);
                    }
                }
            }
            for s in states {
                assert_eq!(divide_by_frequency(s, f), s / f, "{s} / {f}");
            }
        }
        let mut rng = XorShift::new(0x9e37_79b9);
        for _ in 0..1_000_000 {
            let f = rng.below(PROB_SCALE - 1) + 2;
            let s = rng.next_u32();
            assert_eq!(divide_by_frequency(s, f), s / f, "{s} / {f}");
        }
    }

    #[test]
    fn empty_stream_is_just_the_states() {
        let bytes = RansEncoder::new().finish();
        assert_eq!(bytes.len(), STATE_BYTES);
        assert_eq!(RansDecoder::new(&bytes).finish(), Ok(()));
    }

    #[test]
    fn skewed_symbols_cost_close_to_their_entropy() {
        // 10000 symbols, 90% zeros and 10% spread over 3: 0.63 bits each, plus the
        // warm-up of the tables and their 12-bit precision
        let mut rng = XorShift::new(7);
        let mut m = RansModel::<16>::new(16, &[]);
        let mut enc = RansEncoder::new();
        for _ in 0..10000 {
            let s = if rng.below(10) == 0 {
                1 + rng.below(3) as usize
            } else {
                0
            };
            enc.encode_symbol(0, &mut m, s);
        }
        let bits = enc.finish().len() * 8;
        assert!(bits < 10000 * 69 / 100, "{bits} bits");
    }

    #[test]
    fn tables_are_normalised() {
        let mut rng = XorShift::new(3);
        let mut m = RansModel::<32>::new(30, &[]);
        for i in 0..50_000 {
            let s = (rng.below(30).min(rng.below(30))) as usize;
            m.update(s);
            if i % 997 == 0 {
                let mut cum = 0;
                for s in 0..m.symbols() {
                    let (c, f) = m.interval(s);
                    assert_eq!(c, cum);
                    assert!(f >= 1);
                    cum += f;
                    assert_eq!(u32::from(m.bound[s]), cum);
                }
                assert_eq!(cum, PROB_SCALE);
            }
        }
    }

    #[test]
    fn rejects_truncation_and_corruption() {
        let items = script(11, 2000);
        let bytes = encode(&items);
        for cut in [
            0,
            1,
            STATE_BYTES - 1,
            STATE_BYTES,
            bytes.len() / 2,
            bytes.len() - 1,
        ] {
            let (_, end) = decode(&bytes[..cut], &items);
            assert!(end.is_err(), "cut {cut}");
        }
        let mut longer = bytes.clone();
        longer.extend_from_slice(&[0, 0]);
        assert_eq!(decode(&longer, &items).1, Err(EntropyError::TrailingBytes));
        let mut bad_state = bytes.clone();
        bad_state[..4].copy_from_slice(&5u32.to_le_bytes());
        assert!(decode(&bad_state, &items).1.is_err());
        let mut rng = XorShift::new(5);
        let mut detected = 0;
        for _ in 0..200 {
            let mut b = bytes.clone();
            let i = rng.below(b.len() as u32) as usize;
            b[i] ^= 1 << rng.below(8);
            let (back, end) = decode(&b, &items);
            if end.is_err() || back != normalised(&items) {
                detected += 1;
            }
        }
        // a flipped bit almost always changes the final states
        assert!(detected >= 195, "{detected}");
    }

    #[test]
    fn arbitrary_bytes_never_panic() {
        let items = script(2, 500);
        let mut rng = XorShift::new(9);
        for len in 0..64 {
            let b: Vec<u8> = (0..len * 7).map(|_| rng.next_u32() as u8).collect();
            let _ = decode(&b, &items);
        }
    }
}
