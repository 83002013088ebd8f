//! Rate-distortion optimised quantisation (encoder only: streams and decoders are
//! unchanged).
//!
//! The closed-loop quantiser of [`crate::quant`] rounds every residual to the nearest
//! step. At low rates most residuals are 0 or ±1, and a ±1 whose value lies just past
//! one half costs the token, the sign and a busier context for its neighbours, while
//! it removes little error. With rate-distortion optimisation the encoder weighs, for
//! each residual `x` (in steps) rounded to `q`, the index one step towards zero, `q'`,
//! and keeps the one with the smaller cost
//!
//! ```text
//! J(q) = (x - q)^2 + lambda * bits(q)
//! ```
//!
//! where `bits` is what the residual coder's models would spend on that magnitude in
//! its context at the start of the frame (token, escape bucket, sign). `q'` is only
//! considered while `|x - q'| <= 1`, so every coordinate still decodes within one step
//! of its input (within half a step without the optimisation).
//!
//! The models are those of the context and rANS residual codings (`residuals_ctx`,
//! `residuals_rans`); the paper's order-0 coding (`residual_coding` 0) is quantised
//! without the optimisation. With residual coding 3 the coder codes each residual less
//! its neighbour shift, which is chosen after quantisation; the rates here are those of
//! the unshifted residual (not modelled: the shift is not known yet). The same holds for
//! residual coding 4's temporal shift.

use crate::residual::contexts::{
    activity, magnitude_sums, models, CONTEXTS, ESC, N_LEVELS, TOKENS,
};
use crate::traversal::Traversal;

/// The Lagrange multiplier of the encoder's rate-distortion optimisation, in squared
/// steps per bit. `ln 2 / 6 ≈ 0.116` is the slope of an entropy-coded uniform
/// quantiser at high rate; the closed loop makes a coarser reconstruction cost more
/// (its error also enters the predictions of later vertices and frames), which the
/// measured optimum reflects (`docs/results/beyond-the-paper.md`, "Idea 3").
pub const RDO_LAMBDA: f64 = 0.1;

/// The grid coding's (the fast profile's) `lambda`, in squared steps per bit: its
/// residuals are priced by the frame's static tables ([`crate::grid`]).
pub const GRID_RDO_LAMBDA: f64 = 0.1;

/// Bits per magnitude token, per token model, and of the escape's first bucket, per
/// bucket model, as the residual coder's models stand at the start of a frame.
#[derive(Clone, Debug)]
pub(crate) struct RateTable {
    tokens: Vec<[f32; TOKENS]>,
    bucket0: Vec<f32>,
}

impl RateTable {
    /// A table from the bits of token `s` in model `t` and of bucket 0 in model `b`.
    pub fn new(
        token_bits: impl Fn(usize, usize) -> f32,
        bucket0_bits: impl Fn(usize) -> f32,
    ) -> Self {
        RateTable {
            tokens: (0..3 * CONTEXTS)
                .map(|t| std::array::from_fn(|s| token_bits(t, s)))
                .collect(),
            bucket0: (0..3 * N_LEVELS).map(bucket0_bits).collect(),
        }
    }

    /// Bits of magnitude `m <= ESC` with token model `t` and bucket model `b`, sign
    /// included.
    #[inline]
    fn bits(&self, t: usize, b: usize, m: u32) -> f32 {
        let token = self
            .tokens
            .get(t)
            .and_then(|row| row.get(m as usize))
            .copied()
            .unwrap_or(0.0);
        let escape = if m == ESC {
            self.bucket0.get(b).copied().unwrap_or(0.0)
        } else {
            0.0
        };
        token + escape + if m != 0 { 1.0 } else { 0.0 }
    }
}

impl RateTable {
    /// Adds to `total` the estimated bits of a residual of magnitude `m` with token
    /// model `t` and bucket model `b`: [`RateTable::bits`] of its token (and first
    /// bucket when it escapes), then twice its bucket's raw bits (two additions, in
    /// that order).
    #[inline]
    fn add_residual_bits(&self, total: &mut f64, t: usize, b: usize, m: u32) {
        *total += f64::from(self.bits(t, b, m.min(ESC)));
        if m >= ESC {
            let g = 31 - (m - ESC + 1).leading_zeros();
            *total += 2.0 * f64::from(g);
        }
    }

    /// What the residual coder would spend on `residuals` (coding order, x y z per
    /// vertex) with the models as they stand at the start of the frame: the sum of
    /// [`RateTable::bits`] in each residual's context, an escaped magnitude counted as
    /// its token, its first bucket and twice its bucket's raw bits. `mag` holds the
    /// frame's magnitudes by vertex and axis (as [`RdoQuantiser`] leaves them),
    /// `prev_mag` the previous frame's. An estimate for choosing between trials: the
    /// models adapt within the frame and residual coding 3 codes shifted values.
    #[cfg(test)]
    pub fn estimate(
        &self,
        traversal: &Traversal,
        residuals: &[i32],
        prev_mag: &[u16],
        mag: &[u16],
    ) -> f64 {
        let mut bits = 0.0f64;
        for (v, nb, r) in traversal.with_values(residuals) {
            let sums = magnitude_sums(mag, nb);
            let base = v as usize * 3;
            let mut before = 0;
            for (k, &x) in r.iter().enumerate() {
                let p = prev_mag.get(base + k).map_or(0, |&m| u32::from(m));
                let m = x.unsigned_abs();
                let (t, b) = models(k, activity(k, sums[k], nb.len() as u32, before, p), p);
                self.add_residual_bits(&mut bits, t, b, m);
                before = m.min(65535);
            }
        }
        bits
    }
}

/// The per-frame state of the optimisation: the rate table, the residual magnitudes
/// of the previous frame (by vertex and axis, as the coder keeps them) and those chosen
/// so far in this frame. With `estimating`, it also adds up what the chosen residuals
/// cost ([`RdoQuantiser::bits`]): the same sum, in the same order, as
/// [`RateTable::estimate`] of the frame, without a second pass over it.
pub(crate) struct RdoQuantiser<'a> {
    pub table: &'a RateTable,
    pub prev_mag: &'a [u16],
    pub cur_mag: &'a mut Vec<u16>,
    pub traversal: &'a Traversal,
    pub lambda: f64,
    pub estimating: bool,
    /// With `estimating`, the estimated bits of the residuals chosen since
    /// [`RdoQuantiser::start`].
    pub bits: f64,
}

impl RdoQuantiser<'_> {
    /// Prepares the magnitudes of this frame (one per vertex and axis).
    pub fn start(&mut self) {
        self.cur_mag.clear();
        self.cur_mag.resize(self.prev_mag.len(), 0);
        self.bits = 0.0;
    }

    /// The indexes of vertex `v` at coding position `i`: for each axis `q[k]` (the
    /// nearest index to `x[k]`, the residual in steps) or the index one step towards
    /// zero.
    #[inline]
    pub fn choose(&mut self, i: usize, v: u32, x: [f64; 3], mut q: [i32; 3]) -> [i32; 3] {
        let base = v as usize * 3;
        // only magnitudes 1..=ESC have a cheaper neighbour within one step
        if self.estimating || q.iter().any(|&qk| (1..=ESC).contains(&qk.unsigned_abs())) {
            let nb = self.traversal.coded_neighbours(i);
            let sums = magnitude_sums(self.cur_mag, nb);
            let mut before = 0;
            for k in 0..3 {
                let p = self.prev_mag.get(base + k).map_or(0, |&m| u32::from(m));
                let context = || models(k, activity(k, sums[k], nb.len() as u32, before, p), p);
                let m = q[k].unsigned_abs();
                let mut models_used = None;
                if (1..=ESC).contains(&m) {
                    let toward = q[k] - q[k].signum();
                    let e0 = x[k] - f64::from(q[k]);
                    let e1 = x[k] - f64::from(toward);
                    if e1.abs() <= 1.0 {
                        let (t, b) = context();
                        models_used = Some((t, b));
                        let j0 = e0 * e0 + self.lambda * f64::from(self.table.bits(t, b, m));
                        let j1 = e1 * e1 + self.lambda * f64::from(self.table.bits(t, b, m - 1));
                        if j1 < j0 {
                            q[k] = toward;
                        }
                    }
                }
                let m = q[k].unsigned_abs();
                if self.estimating {
                    let (t, b) = models_used.unwrap_or_else(context);
                    self.table.add_residual_bits(&mut self.bits, t, b, m);
                }
                before = m.min(65535);
            }
        }
        if let Some(slot) = self.cur_mag.get_mut(base..base + 3) {
            for (s, &qk) in slot.iter_mut().zip(&q) {
                *s = qk.unsigned_abs().min(65535) as u16;
            }
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::entropy::testutil::XorShift;
    use crate::residual::rans::tests::grid;

    #[test]
    fn the_running_estimate_is_the_frames_estimate() {
        // a 12 x 12 grid, residuals in steps from small to escaped
        let traversal = grid(12);
        let count = traversal.order().len();
        let table = RateTable::new(
            |t, s| 0.5 + ((t * 7 + s * 3) % 11) as f32 * 0.37,
            |b| 1.0 + b as f32 * 0.1,
        );
        let mut rng = XorShift::new(0x2545_f491_4f6c_dd1d);
        let prev_mag: Vec<u16> = (0..count * 3).map(|_| rng.below(40) as u16).collect();
        let mut cur_mag = Vec::new();
        let mut rdo = RdoQuantiser {
            table: &table,
            prev_mag: &prev_mag,
            cur_mag: &mut cur_mag,
            traversal: &traversal,
            lambda: RDO_LAMBDA,
            estimating: true,
            bits: f64::NAN,
        };
        rdo.start();
        let mut residuals = Vec::new();
        for (i, &v) in traversal.order().iter().enumerate() {
            let x: [f64; 3] = std::array::from_fn(|_| {
                let scale = [0.7, 3.0, 40.0][rng.below(3) as usize];
                f64::from(rng.below(20_000)) / 10_000.0 * scale - scale
            });
            let q = x.map(|xk| crate::quantise::quantise_steps(xk).unwrap());
            residuals.extend_from_slice(&rdo.choose(i, v, x, q));
        }
        let running = rdo.bits;
        let whole = table.estimate(&traversal, &residuals, &prev_mag, &cur_mag);
        assert!(running > 0.0);
        assert_eq!(running.to_bits(), whole.to_bits(), "{running} {whole}");
    }
}
