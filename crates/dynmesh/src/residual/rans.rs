//! Table-driven residual coding (`residual_coding` 1, spec
//! `spec/residuals.md` section 2).
//!
//! The symbols and contexts ([`super::contexts`], spec `spec/residuals.md` section 2): a magnitude token `0..ESC` or the escape
//! `ESC` followed by an Exp-Golomb bucket and its raw bits, then a raw sign bit; the
//! token model is chosen by the mean magnitude of the coded neighbours (with the
//! previous axis of the same vertex) and the vertex's previous-frame magnitude. They
//! are coded with rANS over tables rebuilt from adaptive counts every 32 symbols
//! ([`RansModel`]).
//!
//! Each residual is coded less a share of its coded neighbours' mean
//! residual ([`neighbour_shift`]), after a share of the same
//! coding position's residual in the previous frame ([`temporal_shift`]).

use crate::entropy::{
    EntropyError, RansDecoder, RansEncoder, RansModel, MAX_RESIDUAL, STATE_BYTES,
};
use crate::error::DecodeError;
use crate::quantise::rdo::RateTable;
use crate::traversal::Traversal;

use crate::residual::contexts::{
    activity, divide_small, end_error, magnitude_sums, models, BUCKETS, CONTEXTS, ESC, N_LEVELS,
    P_LEVELS, SMALL_DIVISORS, TOKENS,
};

/// The initial counts of the token models of neighbour level `ln`: `32 >> d` (at least
/// 1) for a token at distance `d` from the magnitude the level suggests.
fn token_prior(ln: usize) -> [u16; TOKENS] {
    let mut c = [1u16; TOKENS];
    // level l: twice the mean neighbour magnitude is in [2^(l-1), 2^l)
    let centre = if ln < 2 { 0 } else { 1usize << (ln - 2) };
    for (t, x) in c.iter_mut().enumerate() {
        let d = t.abs_diff(centre.min(ESC as usize));
        *x = (32u16 >> d.min(5)).max(1);
    }
    c
}

/// The coder's state, carried from frame to frame; encoder and decoder keep identical
/// copies.
#[derive(Clone, Debug)]
pub(crate) struct RansCoder {
    /// Per vertex and axis (by vertex id): `min(|v|, 65535)` in the previous frame.
    prev_mag: Vec<u16>,
    /// The same for the current frame (valid for vertices coded so far).
    cur_mag: Vec<u16>,
    /// The neighbour share: the current frame's residuals by vertex and axis (valid for
    /// vertices coded so far); empty until a frame uses a share.
    cur_res: Vec<i32>,
    /// The temporal share: the previous frame's residuals in coding order (x y z per
    /// vertex); empty (all 0) until a frame has been coded with it.
    prev_res: Vec<i32>,
    /// Encoder side, the neighbour share: the mean residual magnitude of the last frame
    /// whose share was chosen ([`RansCoder::shift_frame`]); infinite before the first.
    last_magnitude: f64,
    tokens: Vec<RansModel<16>>,
    buckets: Vec<RansModel<32>>,
}

/// The neighbour share: the largest share (in eighths) of the coded neighbours' mean
/// residual that a frame may subtract from each residual.
pub(crate) const MAX_SHARE: u8 = 8;

/// The first byte of a frame's payload (at `offset`) and the rest, or `what` is
/// truncated.
fn shares_byte<'a>(
    payload: &'a [u8],
    offset: usize,
    what: &'static str,
) -> Result<(u8, &'a [u8]), DecodeError> {
    match payload.split_first() {
        Some((&b, rest)) => Ok((b, rest)),
        None => Err(DecodeError::Truncated { what, offset }),
    }
}

/// The temporal share: the largest temporal share (in sixteenths) of the previous
/// frame's residual that a frame may subtract from each residual.
pub(crate) const MAX_TEMPORAL_SHARE: u8 = 16;

/// The shares byte: `9 * temporal + neighbour` for a temporal share
/// `0..=MAX_TEMPORAL_SHARE` and a neighbour share `0..=MAX_SHARE`.
#[inline]
pub(crate) fn join_shares(temporal: u8, neighbour: u8) -> u8 {
    temporal * (MAX_SHARE + 1) + neighbour
}

/// The `(temporal, neighbour)` shares of a shares byte, or `None` above the largest
/// ([`join_shares`] of the two maxima, 152).
#[inline]
pub(crate) fn split_shares(byte: u8) -> Option<(u8, u8)> {
    let (t, n) = (byte / (MAX_SHARE + 1), byte % (MAX_SHARE + 1));
    (t <= MAX_TEMPORAL_SHARE).then_some((t, n))
}

/// `floor((share * p + 8) / 16)`, `round(share / 16 * p)` with halves up: what residual
/// coding 4 subtracts from a residual whose coding position had residual `p` in the
/// previous frame (`|p| < 2^30`, so the product fits easily).
#[inline]
pub(crate) fn temporal_shift(share: u8, p: i32) -> i64 {
    (i64::from(share) * i64::from(p) + 8) >> 4
}

/// `round(share / 8 * sum / n)` (halves up): what the neighbour share subtracts from a
/// residual whose `n` coded neighbours' residuals add up to `sum`; 0 without
/// neighbours or share.
#[inline]
pub(crate) fn neighbour_shift(share: u8, sum: i64, n: usize) -> i64 {
    if sum.unsigned_abs() < 1 << 20 && n < SMALL_DIVISORS {
        // floor((2 share sum + 8 n) / 16 n) = floor(floor((share sum + 4 n) / 8) / n),
        // with |share sum + 4 n| < 2^28 for every u8 share; without a branch on the
        // data: a zero share or sum gives floor(floor(n / 2) / n) = 0
        let y = (i64::from(share) * sum + 4 * n as i64) >> 3;
        return floor_div_small(y, n);
    }
    if n == 0 || share == 0 || sum == 0 {
        return 0;
    }
    let n = n as i64;
    (2 * i64::from(share) * sum + 8 * n).div_euclid(16 * n)
}

/// `floor(y / n)` for `|y| < 2^25` and `n` in `1..SMALL_DIVISORS`, and 0 for `n = 0`,
/// without a division or a branch: a negative `y` is `!u` for `u = -y - 1 >= 0`, and
/// `floor(!u / n) = !floor(u / n)`.
#[inline]
fn floor_div_small(y: i64, n: usize) -> i64 {
    let neg = y >> 63;
    let u = (y ^ neg) as u32;
    let any = -i64::from(n != 0);
    (i64::from(divide_small(u, n)) ^ neg) & any
}

/// The rANS lane every operation uses (the stream has one state).
const LANE: usize = 0;

/// Decodes one residual with token model `t` and bucket model `b`; returns it with its
/// capped magnitude, or `None` if it is out of range.
#[inline(always)]
fn decode_axis(
    dec: &mut RansDecoder<'_>,
    tokens: &mut [RansModel<16>],
    buckets: &mut [RansModel<32>],
    t: usize,
    b: usize,
) -> Option<(i32, u32)> {
    let mut m = dec.decode_symbol(LANE, tokens.get_mut(t)?) as u32;
    if m == ESC {
        m = decode_escape(dec, buckets.get_mut(b)?)?;
    }
    let r = if m != 0 && dec.decode_bit(LANE) == 1 {
        -(m as i32)
    } else {
        m as i32
    };
    Some((r, m.min(65535)))
}

/// The magnitude of an escaped residual (rare: kept out of the main loop).
#[cold]
#[inline(never)]
fn decode_escape(dec: &mut RansDecoder<'_>, bucket: &mut RansModel<32>) -> Option<u32> {
    let g = dec.decode_symbol(LANE, bucket) as u32;
    let e1 = (1u32 << g) | dec.decode_bits(LANE, g);
    let m = e1 - 1 + ESC;
    (m <= MAX_RESIDUAL as u32).then_some(m)
}

/// The neighbour share, encoder side: a residual (coding order), the sum of its coded
/// neighbours' residuals on its axis and their count.
type Term = (i64, i64, usize);

/// The neighbour share, encoder side: [`RansCoder::shift_frame`]'s buffers, kept from
/// frame to frame. `coded` receives the values to code.
#[derive(Clone, Debug, Default)]
pub(crate) struct ShiftBuffers {
    terms: Vec<Term>,
    pub coded: Vec<i32>,
}

/// [`RansCoder::shift_frame`]'s estimated cost of a value `r`: `1 + log2(1 + |r|)` bits
/// when `r != 0`, from a table for small magnitudes (the same values as computed).
struct ValueBits([f64; 64]);

impl ValueBits {
    fn new() -> Self {
        ValueBits(std::array::from_fn(|m| ValueBits::compute(m as u64)))
    }

    #[cold]
    #[inline(never)]
    fn compute(m: u64) -> f64 {
        if m == 0 {
            0.0
        } else {
            1.0 + (1.0 + m as f64).log2()
        }
    }

    #[inline]
    fn of(&self, r: i64) -> f64 {
        let m = r.unsigned_abs();
        self.0
            .get(m as usize)
            .copied()
            .unwrap_or_else(|| ValueBits::compute(m))
    }
}

/// The neighbour share: the coded values for `share` from [`RansCoder::shift_frame`]'s
/// terms (each residual less its shift) into `out`; false if one leaves the range.
fn shifted_values(terms: &[Term], share: u8, out: &mut Vec<i32>) -> bool {
    out.clear();
    out.reserve(terms.len());
    for &(x, sum, n) in terms {
        let c = x - neighbour_shift(share, sum, n);
        if c.abs() > i64::from(MAX_RESIDUAL) {
            return false;
        }
        out.push(c as i32);
    }
    true
}

/// The neighbour share, encoder side: what [`RansCoder::shift_terms`] adds up over a
/// frame's terms, in coding order (`mean` = a term's neighbour sum over their count).
/// A term without neighbours or with a zero sum adds (+-)0 to the fits' sums, which
/// changes neither (they start at +0, and a sum of non-zero terms is never -0).
#[derive(Clone, Copy, Debug, Default)]
struct ShiftSums {
    /// The least-squares fit's `x * mean` and `mean * mean`.
    xy: f64,
    yy: f64,
    /// The same over the terms whose value and mean are within the limit.
    clipped_xy: f64,
    clipped_yy: f64,
    /// Share 0's estimated cost.
    zero: f64,
    /// The mean residual magnitude.
    magnitude: f64,
}

/// The neighbour share, encoder side: the estimated costs of the shares
/// [`RansCoder::shift_frame`] has tried, by share (`None`: not tried; `Some(None)`: a
/// value leaves the coder's range).
struct ShareCosts([Option<Option<f64>>; MAX_SHARE as usize + 1]);

impl ShareCosts {
    /// The cheapest share tried that keeps every value in range, and its cost (share 0
    /// on ties and when none does).
    fn best(&self) -> (u8, f64) {
        let mut best = (0u8, f64::INFINITY);
        for (share, cost) in self.0.iter().enumerate() {
            if let Some(Some(c)) = *cost {
                if c < best.1 {
                    best = (share as u8, c);
                }
            }
        }
        best
    }

    /// Of `shares` (each at most [`MAX_SHARE`]), the ones not tried yet, at most three.
    fn untried(&self, shares: impl IntoIterator<Item = u8>) -> Vec<u8> {
        let mut out: Vec<u8> = Vec::with_capacity(3);
        for share in shares {
            if share <= MAX_SHARE
                && self.0[usize::from(share)].is_none()
                && !out.contains(&share)
                && out.len() < 3
            {
                out.push(share);
            }
        }
        out
    }

    /// Costs `shares` (at most three are taken) in one pass over `terms`, each added up
    /// in coding order as if alone.
    fn try_shares(&mut self, terms: &[Term], bits: &ValueBits, shares: &[u8]) {
        let costs = match *shares {
            [] => Vec::new(),
            [a] => share_pass(terms, bits, [a]).to_vec(),
            [a, b] => share_pass(terms, bits, [a, b]).to_vec(),
            [a, b, c, ..] => share_pass(terms, bits, [a, b, c]).to_vec(),
        };
        for (&share, cost) in shares.iter().zip(costs) {
            self.0[usize::from(share)] = Some(cost);
        }
    }
}

/// [`ShareCosts::try_shares`]' pass over the terms for `K` shares.
#[inline]
fn share_pass<const K: usize>(
    terms: &[Term],
    bits: &ValueBits,
    shares: [u8; K],
) -> [Option<f64>; K] {
    let (mut cost, mut ok) = ([0.0f64; K], [true; K]);
    for &(x, sum, n) in terms {
        for k in 0..K {
            let c = x - neighbour_shift(shares[k], sum, n);
            ok[k] &= c.abs() <= i64::from(MAX_RESIDUAL);
            cost[k] += bits.of(c);
        }
    }
    std::array::from_fn(|k| ok[k].then_some(cost[k]))
}

/// The per-axis sums of `res` (residuals by vertex and axis) over `neighbours`.
#[inline]
fn residual_sums(res: &[i32], neighbours: &[u32]) -> [i64; 3] {
    let mut sums = [0i64; 3];
    for &u in neighbours {
        let u = u as usize * 3;
        if let Some(c) = res.get(u..u + 3) {
            for (s, &x) in sums.iter_mut().zip(c) {
                *s += i64::from(x);
            }
        }
    }
    sums
}

impl RansCoder {
    pub fn new(vertex_count: usize) -> Self {
        let mut tokens = Vec::with_capacity(3 * CONTEXTS);
        for _ in 0..3 {
            for ln in 0..N_LEVELS {
                for _ in 0..P_LEVELS {
                    tokens.push(RansModel::new(TOKENS, &token_prior(ln)));
                }
            }
        }
        RansCoder {
            prev_mag: vec![0; vertex_count * 3],
            cur_mag: vec![0; vertex_count * 3],
            cur_res: Vec::new(),
            prev_res: Vec::new(),
            last_magnitude: f64::INFINITY,
            tokens,
            buckets: vec![RansModel::new(BUCKETS, &[]); 3 * N_LEVELS],
        }
    }

    /// The axis magnitude sums over `neighbours` in this frame.
    #[inline]
    fn sums(&self, neighbours: &[u32]) -> [u32; 3] {
        magnitude_sums(&self.cur_mag, neighbours)
    }

    /// What the models would spend on each token and on the escape's first bucket now
    /// (for the encoder's rate-distortion optimisation).
    pub fn rate_table(&self) -> RateTable {
        RateTable::new(
            |t, s| self.tokens.get(t).map_or(0.0, |m| m.bits(s)),
            |b| self.buckets.get(b).map_or(0.0, |m| m.bits(0)),
        )
    }

    /// The residual magnitudes of the previous frame, by vertex and axis.
    pub fn prev_magnitudes(&self) -> &[u16] {
        &self.prev_mag
    }

    fn end_frame(&mut self) {
        std::mem::swap(&mut self.prev_mag, &mut self.cur_mag);
    }

    /// Codes one frame's residuals (coding order, x y z per vertex).
    #[cfg(test)]
    pub fn encode(&mut self, traversal: &Traversal, residuals: &[i32]) -> Vec<u8> {
        // a symbol and a sign per residual, most of the time
        let mut enc = RansEncoder::with_capacity(residuals.len() * 2);
        self.encode_reusing(traversal, residuals, &mut enc)
    }

    /// [`RansCoder::encode`] with the operation buffers of `enc` (left empty, capacity
    /// kept): frame after frame, nothing large is allocated. The neighbour share codes its
    /// shifted values ([`RansCoder::shift_frame`]) with this too.
    pub fn encode_reusing(
        &mut self,
        traversal: &Traversal,
        residuals: &[i32],
        enc: &mut RansEncoder,
    ) -> Vec<u8> {
        for (v, nb, r) in traversal.with_values(residuals) {
            let sums = self.sums(nb);
            let v = v as usize * 3;
            let mut before = 0;
            for (k, &x) in r.iter().enumerate() {
                let p = u32::from(self.prev_mag[v + k]);
                let (t, b) = models(k, activity(k, sums[k], nb.len() as u32, before, p), p);
                let m = x.unsigned_abs();
                if m < ESC {
                    enc.encode_symbol(LANE, &mut self.tokens[t], m as usize);
                } else {
                    enc.encode_symbol(LANE, &mut self.tokens[t], ESC as usize);
                    let e1 = m - ESC + 1;
                    let g = 31 - e1.leading_zeros();
                    enc.encode_symbol(LANE, &mut self.buckets[b], g as usize);
                    enc.encode_bits(LANE, e1 - (1 << g), g);
                }
                if m != 0 {
                    enc.encode_bits(LANE, u32::from(x < 0), 1);
                }
                let m = m.min(65535);
                self.cur_mag[v + k] = m as u16;
                before = m;
            }
        }
        self.end_frame();
        enc.finish_reusing()
    }

    /// The neighbour share, encoder side: the share (in eighths, `0..=MAX_SHARE`) of the
    /// coded neighbours' mean residual to subtract from this frame's residuals (coding
    /// order) and, when it is not 0, the values to code in `coded` (each residual less
    /// its shift). The share with the smallest estimated cost (`log2(1 + |c|)` plus a
    /// sign bit per non-zero value) whose values all stay in the coder's range, found
    /// from two least-squares fits: the plain one and one without the terms beyond 4
    /// times the last frame's mean magnitude ([`ShiftSums`]). Where both round to 0, it
    /// is 0 without a search (most of the chicken's frames; searching them cost a fifth
    /// of a fixed predictor's encode speed and found nothing). Otherwise the cheapest of
    /// 0, both fits and half the plain one, then of the cheapest share's neighbours one
    /// eighth either side until both cost more (a local minimum; up to three shares a
    /// pass over the terms). A few large residuals pull the plain fit far below the
    /// cheapest share (on gall_dog it is 0.2 to 2.4 where 5 costs least,
    /// `docs/results/beyond-the-paper.md`, session 10), and the cost need not be
    /// unimodal in the share, so a walk from the plain fit alone can stop short. Also
    /// returns the estimated costs of that share and of share 0.
    pub fn shift_frame(
        &mut self,
        traversal: &Traversal,
        residuals: &[i32],
        buffers: &mut ShiftBuffers,
    ) -> (u8, f64, f64) {
        let ShiftBuffers { terms, coded } = buffers;
        let bits = ValueBits::new();
        // the clipped fit's limit comes from the last frame (residual statistics change
        // slowly from frame to frame), so both fits take one pass
        let limit = 4.0 * self.last_magnitude + 1.0;
        let sums = self.shift_terms(traversal, residuals, terms, &bits, limit);
        self.last_magnitude = sums.magnitude;
        let ShiftSums {
            xy,
            yy,
            clipped_xy,
            clipped_yy,
            zero,
            ..
        } = sums;
        let share_of = |xy: f64, yy: f64| {
            if yy > 0.0 && xy > 0.0 {
                (8.0 * xy / yy).round().min(f64::from(MAX_SHARE)) as u8
            } else {
                0
            }
        };
        let (fit, clipped) = (share_of(xy, yy), share_of(clipped_xy, clipped_yy));
        if fit == 0 && clipped == 0 {
            return (0, zero, zero);
        }
        let mut costs = ShareCosts([None; MAX_SHARE as usize + 1]);
        costs.0[0] = Some(Some(zero));
        // the fits (and half of the plain one), then the cheapest share's neighbours
        // until both cost more
        let mut next = costs.untried([fit.div_ceil(2), fit, clipped]);
        while !next.is_empty() {
            costs.try_shares(terms, &bits, &next);
            let best = costs.best().0;
            next = costs.untried([best.saturating_sub(1), best + 1]);
        }
        let best = costs.best();
        // a chosen share has had its range checked, so this always fills `coded`
        if best.0 > 0 && !shifted_values(terms, best.0, coded) {
            return (0, zero, zero);
        }
        (best.0, best.1, zero)
    }

    /// Per residual (coding order), into `terms`: its value, the sum of its coded
    /// neighbours' residuals on its axis, and their count (`cur_res` serves as the
    /// residuals by vertex); returns the frame's [`ShiftSums`], the clipped fit's over
    /// the terms whose value and neighbours' mean are both within `limit`.
    fn shift_terms(
        &mut self,
        traversal: &Traversal,
        residuals: &[i32],
        terms: &mut Vec<Term>,
        bits: &ValueBits,
        limit: f64,
    ) -> ShiftSums {
        let order = traversal.order();
        self.cur_res.clear();
        self.cur_res.resize(order.len() * 3, 0);
        terms.clear();
        terms.reserve(residuals.len());
        let mut s = ShiftSums::default();
        for (v, nb, r) in traversal.with_values(residuals) {
            let sums = residual_sums(&self.cur_res, nb);
            let n = nb.len();
            for (&x, &sum) in r.iter().zip(&sums) {
                let x = i64::from(x);
                // without a branch on the data: with a zero sum (always so without
                // neighbours) the mean is 0
                let (xf, mean) = (x as f64, sum as f64 / n.max(1) as f64);
                s.xy += xf * mean;
                s.yy += mean * mean;
                // (a term outside the limit adds 0 to the clipped sums)
                let inside = f64::from(u8::from(xf.abs() <= limit && mean.abs() <= limit));
                s.clipped_xy += inside * (xf * mean);
                s.clipped_yy += inside * (mean * mean);
                s.zero += bits.of(x);
                s.magnitude += xf.abs();
                terms.push((x, sum, n));
            }
            let v = v as usize * 3;
            if let Some(c) = self.cur_res.get_mut(v..v + 3) {
                c.copy_from_slice(r);
            }
        }
        s.magnitude /= residuals.len().max(1) as f64;
        s
    }

    /// The temporal share, encoder side: the temporal share (in sixteenths,
    /// `0..=MAX_TEMPORAL_SHARE`) of the previous frame's residuals to subtract from this
    /// frame's (coding order), with the values left in `out` (each residual less its
    /// [`temporal_shift`]; the residuals themselves for share 0). Of 0, the
    /// least-squares fit and half of it, the share with the smallest estimated cost
    /// (`log2(1 + |c|)` plus a sign bit per non-zero value) whose values all stay in
    /// the coder's range. [`RansCoder::remember_residuals`] must follow once the frame
    /// is coded.
    pub fn temporal_frame(&self, residuals: &[i32], out: &mut Vec<i32>) -> u8 {
        out.clear();
        if self.prev_res.len() != residuals.len() {
            out.extend_from_slice(residuals);
            return 0;
        }
        let (mut xp, mut pp) = (0.0f64, 0.0f64);
        for (&x, &p) in residuals.iter().zip(&self.prev_res) {
            xp += f64::from(x) * f64::from(p);
            pp += f64::from(p) * f64::from(p);
        }
        let share = if pp > 0.0 && xp > 0.0 {
            let fit = (16.0 * xp / pp)
                .round()
                .clamp(0.0, f64::from(MAX_TEMPORAL_SHARE)) as u8;
            self.cheapest_temporal_share(residuals, [fit.div_ceil(2), fit])
        } else {
            0
        };
        if share == 0 {
            out.extend_from_slice(residuals);
        } else {
            out.extend(
                residuals
                    .iter()
                    .zip(&self.prev_res)
                    .map(|(&x, &p)| (i64::from(x) - temporal_shift(share, p)) as i32),
            );
        }
        share
    }

    /// Of 0 and `shares`, the one whose values cost least by [`ValueBits`] (the first
    /// on ties) and stay within the coder's range.
    fn cheapest_temporal_share(&self, residuals: &[i32], shares: [u8; 2]) -> u8 {
        let bits = ValueBits::new();
        let (mut cost, mut ok) = ([0.0f64; 3], [true; 3]);
        let candidates = [0, shares[0], shares[1]];
        for (&x, &p) in residuals.iter().zip(&self.prev_res) {
            for k in 0..3 {
                let c = i64::from(x) - temporal_shift(candidates[k], p);
                ok[k] &= c.abs() <= i64::from(MAX_RESIDUAL);
                cost[k] += bits.of(c);
            }
        }
        let mut best = 0;
        for k in 1..3 {
            if ok[k] && cost[k] < cost[best] {
                best = k;
            }
        }
        candidates[best]
    }

    /// The temporal share: keeps this frame's residuals (coding order) for the next
    /// frame's temporal shifts.
    pub fn remember_residuals(&mut self, residuals: &[i32]) {
        self.prev_res.clear();
        self.prev_res.extend_from_slice(residuals);
    }

    /// Codes `residuals` with the given neighbour `share` (the share byte
    /// not included); `None` if a shifted value leaves the coder's range.
    #[cfg(test)]
    pub fn encode_shifted(
        &mut self,
        traversal: &Traversal,
        residuals: &[i32],
        enc: &mut RansEncoder,
        share: u8,
    ) -> Option<Vec<u8>> {
        let mut terms = Vec::new();
        self.shift_terms(
            traversal,
            residuals,
            &mut terms,
            &ValueBits::new(),
            f64::INFINITY,
        );
        let mut coded = Vec::new();
        shifted_values(&terms, share, &mut coded)
            .then(|| self.encode_reusing(traversal, &coded, enc))
    }

    /// The share [`RansCoder::shift_frame`] chooses.
    #[cfg(test)]
    pub fn choose_share(&mut self, traversal: &Traversal, residuals: &[i32]) -> u8 {
        self.shift_frame(traversal, residuals, &mut ShiftBuffers::default())
            .0
    }

    /// Decodes one frame's rANS data without shares into `out` (coding order): the
    /// coding's core, for tests.
    #[cfg(test)]
    pub fn decode(
        &mut self,
        traversal: &Traversal,
        payload: &[u8],
        offset: usize,
        out: &mut Vec<i32>,
    ) -> Result<(), DecodeError> {
        self.decode_frame::<false>(traversal, payload, offset, out, 0)
    }

    /// Decodes one frame's neighbour share byte and rANS data into `out` (coding order),
    /// adding back each residual's neighbour shift: the coding without its temporal
    /// share, for tests.
    #[cfg(test)]
    pub fn decode_shifted(
        &mut self,
        traversal: &Traversal,
        payload: &[u8],
        offset: usize,
        out: &mut Vec<i32>,
    ) -> Result<(), DecodeError> {
        let (share, rest) = shares_byte(payload, offset, "a frame's neighbour share")?;
        if share > MAX_SHARE {
            return Err(DecodeError::Format {
                what: format!("neighbour share {share} above {MAX_SHARE}"),
                offset,
            });
        }
        self.decode_with_share(traversal, share, rest, offset + 1, out)
    }

    /// The coding after its neighbour share byte: decodes the rANS data `data` (at
    /// `offset`) into `out`, adding back the neighbour shifts of `share`. (Inlined into
    /// both codings: called through a function, the chicken decoded 5% slower.)
    #[inline(always)]
    fn decode_with_share(
        &mut self,
        traversal: &Traversal,
        share: u8,
        data: &[u8],
        offset: usize,
        out: &mut Vec<i32>,
    ) -> Result<(), DecodeError> {
        if share == 0 {
            return self.decode_frame::<false>(traversal, data, offset, out, 0);
        }
        self.cur_res.clear();
        self.cur_res.resize(traversal.order().len() * 3, 0);
        self.decode_frame::<true>(traversal, data, offset, out, share)
    }

    /// The temporal share: decodes one frame's payload (the shares byte, then the rANS
    /// data) into `out` (coding order), adding back each residual's neighbour shift,
    /// then its temporal shift, and keeps the residuals for the next frame.
    pub fn decode_temporal(
        &mut self,
        traversal: &Traversal,
        payload: &[u8],
        offset: usize,
        out: &mut Vec<i32>,
    ) -> Result<(), DecodeError> {
        let (shares, rest) = shares_byte(payload, offset, "a frame's shares")?;
        let Some((share, neighbour)) = split_shares(shares) else {
            return Err(DecodeError::Format {
                what: format!(
                    "shares byte {shares} above {}",
                    join_shares(MAX_TEMPORAL_SHARE, MAX_SHARE)
                ),
                offset,
            });
        };
        self.decode_with_share(traversal, neighbour, rest, offset + 1, out)?;
        // (no previous frame: every previous residual is 0, and so is every shift)
        if share > 0 && self.prev_res.len() == out.len() {
            for (x, &p) in out.iter_mut().zip(&self.prev_res) {
                let full = i64::from(*x) + temporal_shift(share, p);
                if full.abs() > i64::from(MAX_RESIDUAL) {
                    return Err(end_error(
                        EntropyError::ResidualOutOfRange,
                        offset,
                        payload.len(),
                    ));
                }
                *x = full as i32;
            }
        }
        self.remember_residuals(out);
        Ok(())
    }

    /// The frame loop of both codings; `SHIFT` (with `share > 0` and `cur_res` sized)
    /// adds each residual's neighbour shift.
    #[inline(always)]
    fn decode_frame<const SHIFT: bool>(
        &mut self,
        traversal: &Traversal,
        payload: &[u8],
        offset: usize,
        out: &mut Vec<i32>,
        share: u8,
    ) -> Result<(), DecodeError> {
        if payload.len() < STATE_BYTES {
            return Err(DecodeError::Truncated {
                what: "a frame's rANS states",
                offset: offset + payload.len(),
            });
        }
        let order = traversal.order();
        if self.cur_mag.len() != order.len() * 3 || self.tokens.len() != 3 * CONTEXTS {
            return Err(DecodeError::Usage("rANS state of another mesh".into()));
        }
        let mut dec = RansDecoder::new(payload);
        out.clear();
        out.reserve(order.len() * 3);
        let range = || end_error(EntropyError::ResidualOutOfRange, offset, 0);
        for (i, &v) in order.iter().enumerate() {
            let nb = traversal.coded_neighbours(i);
            let [s0, s1, s2] = self.sums(nb);
            let n = nb.len() as u32;
            let v = v as usize * 3;
            let Some(&[p0, p1, p2]) = self.prev_mag.get(v..v + 3) else {
                return Err(DecodeError::Usage("vertex outside the rANS state".into()));
            };
            let (p0, p1, p2) = (u32::from(p0), u32::from(p1), u32::from(p2));
            // the three axes unrolled
            let (t, b) = models(0, activity(0, s0, n, 0, p0), p0);
            let (r0, m0) = decode_axis(&mut dec, &mut self.tokens, &mut self.buckets, t, b)
                .ok_or_else(range)?;
            let (t, b) = models(1, activity(1, s1, n, m0, p1), p1);
            let (r1, m1) = decode_axis(&mut dec, &mut self.tokens, &mut self.buckets, t, b)
                .ok_or_else(range)?;
            let (t, b) = models(2, activity(2, s2, n, m1, p2), p2);
            let (r2, m2) = decode_axis(&mut dec, &mut self.tokens, &mut self.buckets, t, b)
                .ok_or_else(range)?;
            let r = [r0, r1, r2];
            out.extend_from_slice(&r);
            if let Some(c) = self.cur_mag.get_mut(v..v + 3) {
                c.copy_from_slice(&[m0 as u16, m1 as u16, m2 as u16]);
            }
        }
        if SHIFT {
            // a second pass, off the entropy decoder's serial chain: the residuals are
            // the coded values plus their shifts, in coding order
            for (i, (&v, r)) in order.iter().zip(out.chunks_exact_mut(3)).enumerate() {
                let nb = traversal.coded_neighbours(i);
                let sums = residual_sums(&self.cur_res, nb);
                for (x, &sum) in r.iter_mut().zip(&sums) {
                    let full = i64::from(*x) + neighbour_shift(share, sum, nb.len());
                    if full.abs() > i64::from(MAX_RESIDUAL) {
                        return Err(range());
                    }
                    *x = full as i32;
                }
                let v = v as usize * 3;
                if let Some(c) = self.cur_res.get_mut(v..v + 3) {
                    c.copy_from_slice(r);
                }
            }
        }
        self.end_frame();
        dec.finish()
            .map_err(|e| end_error(e, offset, payload.len()))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sequence::Connectivity;

    /// xorshift64 as a closure.
    fn rng(seed: u64) -> impl FnMut() -> u64 {
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x >> 11
        }
    }

    /// The traversal of an `n` × `n` grid of triangle pairs.
    pub(crate) fn grid(n: u32) -> Traversal {
        let mut tris = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let i = y * n + x;
                tris.push([i, i + 1, i + n]);
                tris.push([i + 1, i + n + 1, i + n]);
            }
        }
        Traversal::new(&Connectivity::from_triangles(&tris), (n * n) as usize + 2)
    }

    fn frames(count: usize, len: usize, seed: u64) -> Vec<Vec<i32>> {
        let mut r = rng(seed);
        (0..count)
            .map(|f| {
                (0..len)
                    .map(|i| {
                        let big = if f == 0 { 200 } else { 6 };
                        let m = (r() % big).min(r() % big) as i32;
                        let m = if i % 97 == 5 {
                            m * 100_003 % MAX_RESIDUAL
                        } else {
                            m
                        };
                        if r().is_multiple_of(2) {
                            -m
                        } else {
                            m
                        }
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn frames_round_trip() {
        let t = grid(9);
        let input = frames(6, t.order().len() * 3, 1);
        let mut enc = RansCoder::new(t.order().len());
        let mut dec = RansCoder::new(t.order().len());
        let mut out = Vec::new();
        for f in &input {
            let bytes = enc.encode(&t, f);
            dec.decode(&t, &bytes, 0, &mut out).unwrap();
            assert_eq!(&out, f);
        }
    }

    #[test]
    fn rate_table_estimates_what_a_frame_codes_to() {
        // the estimate auto ranks its trials by: the frame's bits from the models of
        // its start, within a few percent of what the adapting coder writes
        let t = grid(24);
        let n = t.order().len();
        let input = frames(8, n * 3, 7);
        let mut coder = RansCoder::new(n);
        for (f, frame) in input.iter().enumerate() {
            let table = coder.rate_table();
            let prev = coder.prev_magnitudes().to_vec();
            let mut mag = vec![0u16; n * 3];
            for (&v, r) in t.order().iter().zip(frame.chunks_exact(3)) {
                for (k, &x) in r.iter().enumerate() {
                    mag[v as usize * 3 + k] = x.unsigned_abs().min(65535) as u16;
                }
            }
            let estimate = table.estimate(&t, frame, &prev, &mag);
            let bits = (coder.encode(&t, frame).len() * 8) as f64;
            if f >= 2 {
                // (the first frames train the models, which start from priors)
                let ratio = estimate / bits;
                assert!(
                    (0.9..1.1).contains(&ratio),
                    "frame {f}: {estimate} / {bits}"
                );
            }
        }
    }

    #[test]
    fn neighbour_shift_rounds_halves_up() {
        // share / 8 * sum / n, to the nearest integer, halves towards +infinity
        assert_eq!(neighbour_shift(8, 3, 2), 2); // 1.5
        assert_eq!(neighbour_shift(8, -3, 2), -1); // -1.5
        assert_eq!(neighbour_shift(4, 5, 1), 3); // 2.5
        assert_eq!(neighbour_shift(4, -5, 1), -2); // -2.5
        assert_eq!(neighbour_shift(3, 10, 3), 1); // 1.25
        assert_eq!(neighbour_shift(0, 100, 3), 0);
        assert_eq!(neighbour_shift(8, 100, 0), 0);
        // the 64-bit path agrees with the 32-bit one at their border
        for sum in [
            (1i64 << 20) - 1,
            1 << 20,
            -(1 << 20),
            (1 << 20) + 7,
            5 << 30,
            -(5 << 30),
        ] {
            for n in [1usize, 3, 7, 70_000] {
                let want = (2 * 8 * i128::from(sum) + 8 * n as i128).div_euclid(16 * n as i128);
                assert_eq!(i128::from(neighbour_shift(8, sum, n)), want, "{sum} {n}");
            }
        }
        for share in 0..=MAX_SHARE {
            for n in 1..7usize {
                for sum in -50i64..50 {
                    let exact = f64::from(share) / 8.0 * sum as f64 / n as f64;
                    let want = (exact + 0.5).floor() as i64;
                    assert_eq!(neighbour_shift(share, sum, n), want, "{share} {sum} {n}");
                }
            }
        }
    }

    #[test]
    fn small_counts_divide_by_their_reciprocals_exactly() {
        // every count of the table, every share a byte holds, and sums over the
        // whole range of the reciprocal path (dense near 0, then every 997th, then its
        // ends), against the division it replaces
        let mut sums: Vec<i64> = (-5000..=5000).collect();
        sums.extend((-(1i64 << 20) + 1..1 << 20).step_by(997));
        sums.extend([(1 << 20) - 1, -(1 << 20) + 1, (1 << 20) - 2, -(1 << 20) + 2]);
        for n in 1..SMALL_DIVISORS {
            for share in (1..=MAX_SHARE).chain([9, 100, 255]) {
                for &sum in &sums {
                    let n64 = n as i64;
                    let want = (2 * i64::from(share) * sum + 8 * n64).div_euclid(16 * n64);
                    assert_eq!(neighbour_shift(share, sum, n), want, "{share} {sum} {n}");
                }
            }
        }
        for y in (-(1i64 << 25) + 1..1 << 25).step_by(9973) {
            for n in 1..SMALL_DIVISORS {
                assert_eq!(floor_div_small(y, n), y.div_euclid(n as i64), "{y} {n}");
            }
            assert_eq!(floor_div_small(y, 0), 0, "{y}");
        }
        // no neighbours or no share: no shift, whatever the sum
        for &sum in &sums {
            for share in 0..=MAX_SHARE {
                assert_eq!(neighbour_shift(share, sum, 0), 0, "{share} {sum}");
            }
            for n in 1..SMALL_DIVISORS {
                assert_eq!(neighbour_shift(0, sum, n), 0, "{sum} {n}");
            }
        }
    }

    #[test]
    fn value_bits_table_holds_the_computed_costs() {
        let bits = ValueBits::new();
        for r in -200i64..=200 {
            let expected = if r == 0 {
                0.0
            } else {
                1.0 + (1.0 + r.unsigned_abs() as f64).log2()
            };
            assert_eq!(bits.of(r).to_bits(), expected.to_bits(), "{r}");
        }
        assert_eq!(
            bits.of(i64::from(MAX_RESIDUAL)),
            ValueBits::compute(MAX_RESIDUAL as u64)
        );
    }

    #[test]
    fn temporal_shift_rounds_its_share_of_the_previous_residual() {
        let mut ps: Vec<i32> = (-5000..=5000).collect();
        ps.extend([
            MAX_RESIDUAL,
            -MAX_RESIDUAL,
            MAX_RESIDUAL - 1,
            -MAX_RESIDUAL + 1,
        ]);
        for share in 0..=MAX_TEMPORAL_SHARE {
            for &p in &ps {
                // round(share / 16 * p), halves up, in exact rationals
                let want = (2 * i64::from(share) * i64::from(p) + 16).div_euclid(32);
                assert_eq!(temporal_shift(share, p), want, "{share} {p}");
            }
            assert_eq!(temporal_shift(share, 0), 0);
        }
        assert_eq!(temporal_shift(8, 3), 2); // 1.5 rounds up
        assert_eq!(temporal_shift(8, -3), -1); // -1.5 rounds up
        assert_eq!(temporal_shift(16, -7), -7);
    }

    #[test]
    fn shares_bytes_hold_both_shares_and_nothing_else() {
        let mut seen = std::collections::BTreeSet::new();
        for t in 0..=MAX_TEMPORAL_SHARE {
            for n in 0..=MAX_SHARE {
                let b = join_shares(t, n);
                assert_eq!(split_shares(b), Some((t, n)));
                seen.insert(b);
            }
        }
        // every byte up to the largest is a pair, every byte above none
        assert_eq!(seen.len(), 153);
        assert_eq!(seen.last(), Some(&152));
        for b in 153..=255u8 {
            assert_eq!(split_shares(b), None, "{b}");
        }
    }

    /// The coding as the encoder codes a frame: the temporal share, the
    /// neighbour share chosen for what it leaves, the shares byte and the rANS data.
    fn encode_temporal(
        enc: &mut RansCoder,
        t: &Traversal,
        residuals: &[i32],
        temporal: Option<u8>,
    ) -> (u8, Vec<u8>) {
        let mut values = Vec::new();
        let chosen = enc.temporal_frame(residuals, &mut values);
        let share = temporal.unwrap_or(chosen);
        if share != chosen {
            values = residuals
                .iter()
                .enumerate()
                .map(|(i, &x)| {
                    let p = enc.prev_res.get(i).copied().unwrap_or(0);
                    (i64::from(x) - temporal_shift(share, p)) as i32
                })
                .collect();
        }
        let neighbour = enc.clone().choose_share(t, &values);
        let mut ops = RansEncoder::new();
        let mut payload = vec![join_shares(share, neighbour)];
        payload.extend(enc.encode_shifted(t, &values, &mut ops, neighbour).unwrap());
        enc.remember_residuals(residuals);
        (share, payload)
    }

    #[test]
    fn temporal_frames_round_trip_and_the_share_follows_the_data() {
        let t = grid(9);
        let n = t.order().len() * 3;
        let mut r = rng(11);
        // a persistent error (each position's own offset) plus noise, frame after
        // frame, then frames of independent noise
        let offset: Vec<i32> = (0..n).map(|_| (r() % 41) as i32 - 20).collect();
        let mut input: Vec<Vec<i32>> = (0..5)
            .map(|_| offset.iter().map(|&o| o + (r() % 5) as i32 - 2).collect())
            .collect();
        input.extend(frames(3, n, 7));
        // every share decodes to the residuals
        for fixed in (0..=MAX_TEMPORAL_SHARE).map(Some).chain([None]) {
            let mut enc = RansCoder::new(t.order().len());
            let mut dec = RansCoder::new(t.order().len());
            let mut out = Vec::new();
            let mut shares = Vec::new();
            for f in &input {
                let (share, payload) = encode_temporal(&mut enc, &t, f, fixed);
                dec.decode_temporal(&t, &payload, 0, &mut out).unwrap();
                assert_eq!(&out, f, "share {fixed:?}");
                shares.push(share);
            }
            if fixed.is_none() {
                // nothing to shift in the first frame; near the whole previous
                // residual while the offsets persist; none (or little) on the noise
                assert_eq!(shares[0], 0);
                assert!(shares[1..5].iter().all(|&s| s >= 12), "{shares:?}");
                assert!(shares[6..].iter().all(|&s| s <= 4), "{shares:?}");
            }
        }
    }

    #[test]
    fn temporal_frames_with_bad_shares_or_ranges_are_errors() {
        let t = grid(5);
        let n = t.order().len() * 3;
        let mut enc = RansCoder::new(t.order().len());
        let (_, payload) = encode_temporal(&mut enc, &t, &vec![3; n], Some(0));
        let mut dec = RansCoder::new(t.order().len());
        let mut out = Vec::new();
        for b in [153u8, 200, 255] {
            let mut bad = payload.clone();
            bad[0] = b;
            assert!(matches!(
                dec.clone().decode_temporal(&t, &bad, 0, &mut out),
                Err(DecodeError::Format { .. })
            ));
        }
        assert!(matches!(
            dec.clone().decode_temporal(&t, &[], 0, &mut out),
            Err(DecodeError::Truncated { .. })
        ));
        dec.decode_temporal(&t, &payload, 0, &mut out).unwrap();
        // residuals at the edge of the range, then a frame whose temporal shift would
        // carry them past it
        let edge = vec![MAX_RESIDUAL; n];
        let (_, payload) = encode_temporal(&mut enc, &t, &edge, Some(0));
        dec.decode_temporal(&t, &payload, 0, &mut out).unwrap();
        assert_eq!(out, edge);
        let (_, mut payload) = encode_temporal(&mut enc.clone(), &t, &vec![0; n], Some(0));
        payload[0] = join_shares(16, split_shares(payload[0]).unwrap().1);
        let mut far = dec.clone();
        // 0 + 16/16 * MAX is in range; a coded value of 1 on top is not: code 1s
        assert_eq!(
            far.decode_temporal(&t, &payload, 0, &mut out).ok(),
            Some(())
        );
        assert_eq!(out, edge);
        let (_, mut payload) = encode_temporal(&mut enc, &t, &vec![1; n], Some(0));
        payload[0] = join_shares(16, split_shares(payload[0]).unwrap().1);
        assert!(matches!(
            dec.decode_temporal(&t, &payload, 0, &mut out),
            Err(DecodeError::Format { .. })
        ));
    }

    #[test]
    fn shifted_frames_round_trip_with_every_share() {
        let t = grid(9);
        let n = t.order().len() * 3;
        // spatially coherent residuals (a smooth field plus noise) and random ones
        let mut r = rng(5);
        let smooth: Vec<i32> = (0..n)
            .map(|i| ((i / 3) % 9) as i32 - 4 + (r() % 3) as i32 - 1)
            .collect();
        let mut input = frames(4, n, 2);
        input.push(smooth);
        for share in 0..=MAX_SHARE {
            let mut enc = RansCoder::new(t.order().len());
            let mut dec = RansCoder::new(t.order().len());
            let mut ops = RansEncoder::new();
            let mut out = Vec::new();
            for f in &input {
                let mut payload = vec![share];
                payload.extend(enc.encode_shifted(&t, f, &mut ops, share).unwrap());
                dec.decode_shifted(&t, &payload, 0, &mut out).unwrap();
                assert_eq!(&out, f, "share {share}");
            }
        }
        // the encoder's choice fits, and on the coherent frame it is not 0
        let mut enc = RansCoder::new(t.order().len());
        let share = enc.choose_share(&t, &input[4]);
        assert!(share > 0, "share {share}");
        let mut ops = RansEncoder::new();
        assert!(enc.encode_shifted(&t, &input[4], &mut ops, share).is_some());
    }

    #[test]
    fn the_share_walks_past_a_fit_that_outliers_pull_down() {
        let t = grid(24);
        let mut r = rng(11);
        // a smooth field plus noise, and a few large residuals: their coded neighbours'
        // means are large where their own residuals are small, which pulls the
        // least-squares fit down
        let mut residuals = Vec::new();
        for &v in t.order() {
            let (x, y) = (f64::from(v % 24), f64::from(v / 24));
            for k in 0..3 {
                let smooth = 40.0 * (x / 3.0 + k as f64).sin() * (y / 4.0).cos();
                let noise = (r() % 9) as f64 - 4.0;
                let outlier = if v % 37 == 5 { 4000.0 } else { 0.0 };
                residuals.push((smooth + noise + outlier).round() as i32);
            }
        }
        let mut coder = RansCoder::new(t.order().len());
        let mut buffers = ShiftBuffers::default();
        // the clipped fit's limit comes from the frame before: a first frame of the
        // same residuals sets it
        coder.shift_frame(&t, &residuals, &mut buffers);
        let (share, estimate, zero) = coder.shift_frame(&t, &residuals, &mut buffers);
        let bits = ValueBits::new();
        let costs: Vec<f64> = (0..=MAX_SHARE)
            .map(|s| {
                let mut c = ShareCosts([None; MAX_SHARE as usize + 1]);
                c.try_shares(&buffers.terms, &bits, &[s]);
                c.0[usize::from(s)].unwrap().unwrap()
            })
            .collect();
        let cheapest = (0..costs.len())
            .min_by(|&a, &b| costs[a].total_cmp(&costs[b]))
            .unwrap();
        let (mut xy, mut yy) = (0.0, 0.0);
        for &(x, sum, n) in &buffers.terms {
            let mean = sum as f64 / n.max(1) as f64;
            xy += x as f64 * mean;
            yy += mean * mean;
        }
        let fit = (8.0 * xy / yy).round();
        assert_eq!(usize::from(share), cheapest, "costs {costs:?}");
        assert!(fit + 2.0 <= f64::from(share), "fit {fit}, share {share}");
        assert_eq!(estimate, costs[cheapest]);
        assert_eq!(zero, costs[0]);
        // the values to code are the residuals less the chosen share's shifts
        let mut expected = Vec::new();
        assert!(shifted_values(&buffers.terms, share, &mut expected));
        assert_eq!(buffers.coded, expected);
    }

    #[test]
    fn shifted_residuals_beyond_the_range_are_refused() {
        let t = grid(3);
        let n = t.order().len() * 3;
        // neighbours at +MAX, the vertex at -MAX: shifted by share 8 it would leave the range
        let f: Vec<i32> = (0..n)
            .map(|i| {
                if i / 3 == 1 {
                    -MAX_RESIDUAL
                } else {
                    MAX_RESIDUAL
                }
            })
            .collect();
        let mut enc = RansCoder::new(t.order().len());
        let mut ops = RansEncoder::new();
        assert!(enc.clone().encode_shifted(&t, &f, &mut ops, 8).is_none());
        // and choose_share never picks a share that does not fit
        let share = enc.choose_share(&t, &f);
        assert!(enc.encode_shifted(&t, &f, &mut ops, share).is_some());
        // a share byte above 8 is refused
        let mut dec = RansCoder::new(t.order().len());
        let mut out = Vec::new();
        assert!(dec
            .decode_shifted(&t, &[9, 0, 0, 1, 0], 0, &mut out)
            .is_err());
        assert!(dec.decode_shifted(&t, &[], 0, &mut out).is_err());
    }

    #[test]
    fn extreme_residuals_round_trip() {
        let t = grid(3);
        let n = t.order().len() * 3;
        let f: Vec<i32> = (0..n)
            .map(|i| match i % 4 {
                0 => MAX_RESIDUAL,
                1 => -MAX_RESIDUAL,
                2 => ESC as i32,
                _ => -(ESC as i32) + 1,
            })
            .collect();
        let mut enc = RansCoder::new(t.order().len());
        let mut dec = RansCoder::new(t.order().len());
        let bytes = enc.encode(&t, &f);
        let mut out = Vec::new();
        dec.decode(&t, &bytes, 0, &mut out).unwrap();
        assert_eq!(out, f);
    }

    #[test]
    fn corrupt_frames_are_errors() {
        let t = grid(6);
        let input = frames(1, t.order().len() * 3, 2);
        let bytes = RansCoder::new(t.order().len()).encode(&t, &input[0]);
        let mut out = Vec::new();
        for cut in 0..bytes.len() {
            assert!(RansCoder::new(t.order().len())
                .decode(&t, &bytes[..cut], 0, &mut out)
                .is_err());
        }
        let mut r = rng(3);
        for _ in 0..300 {
            let mut b = bytes.clone();
            let i = (r() as usize) % b.len();
            b[i] ^= 1 << (r() % 8);
            let res = RansCoder::new(t.order().len()).decode(&t, &b, 0, &mut out);
            assert!(res.is_err() || out != input[0] || b == bytes);
        }
    }
}
