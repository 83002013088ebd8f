//! Uniform scalar quantisation of prediction residuals (paper section 2.2).
//!
//! `q(d) = floor(d / step + 1/2)` and `r(i) = i * step`, in `f64`. The quantiser runs in
//! a closed loop: the encoder reconstructs each vertex exactly as the decoder will, and
//! later predictions read only reconstructions, so the error of every coordinate is at
//! most `step / 2` (before the final rounding of the output to `f32`). The encoder's
//! rate-distortion optimisation (`crate::quantise::rdo`) may then move an index one step towards
//! zero, which bounds the error by `step` instead.

pub(crate) mod rdo;

/// The largest residual magnitude a stream may carry, in steps. The encoder refuses a
/// step that would need more; the decoder never produces more.
pub const MAX_RESIDUAL: i64 = (1 << 30) - 1;

/// Quantises a residual: `floor(d / step + 0.5)`, or `None` beyond [`MAX_RESIDUAL`]
/// (and for non-finite input). (The frame loop quantises in steps, `quantise_steps`.)
#[cfg(test)]
#[inline]
pub fn quantise(d: f64, step: f64) -> Option<i32> {
    quantise_steps(d / step)
}

/// [`quantise`] of a residual already divided by the step: `floor(x + 0.5)`.
#[inline]
pub fn quantise_steps(x: f64) -> Option<i32> {
    let x = x + 0.5;
    // beyond this |floor(x)| exceeds MAX_RESIDUAL
    if x.is_nan() || x.abs() > (MAX_RESIDUAL + 1) as f64 {
        return None;
    }
    // floor without a libm call (x86-64 before SSE4.1 has no rounding instruction):
    // truncate, then step down where truncation rounded a negative value up
    let t = x as i64;
    let q = if (t as f64) > x { t - 1 } else { t };
    if q.abs() <= MAX_RESIDUAL {
        Some(q as i32)
    } else {
        None
    }
}

/// Reconstructs a coordinate from its prediction and quantised residual:
/// `pred + i * step`.
#[inline]
pub fn reconstruct(pred: f64, i: i32, step: f64) -> f64 {
    pred + f64::from(i) * step
}

/// The step for `bits` bits of precision: the bounding-box diagonal divided by
/// `2^bits`.
pub fn step_for_bits(diagonal: f64, bits: u32) -> f64 {
    diagonal / f64::from(bits).exp2()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_half_up_and_bounds_error() {
        assert_eq!(quantise(0.5, 1.0), Some(1));
        assert_eq!(quantise(-0.5, 1.0), Some(0));
        assert_eq!(quantise(-0.51, 1.0), Some(-1));
        assert_eq!(quantise(1e300, 1.0), None);
        assert_eq!(quantise(f64::NAN, 1.0), None);
        let step = 0.013;
        for k in 0..1000 {
            let d = (k as f64 - 500.0) * 0.00731;
            let i = quantise(d, step).unwrap();
            assert!((reconstruct(0.0, i, step) - d).abs() <= step / 2.0 + 1e-15);
        }
        assert_eq!(step_for_bits(8.0, 3), 1.0);
    }

    #[test]
    fn matches_floor_everywhere() {
        let reference = |d: f64, step: f64| {
            let q = (d / step + 0.5).floor();
            (q.abs() <= MAX_RESIDUAL as f64).then_some(q as i32)
        };
        let m = MAX_RESIDUAL as f64;
        let mut cases = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            -2.5,
            1e-300,
            -1e-300,
            f64::NAN,
        ];
        cases.extend([
            f64::INFINITY,
            f64::NEG_INFINITY,
            m,
            -m,
            m + 0.5,
            -m - 0.5,
            m + 1.0,
        ]);
        cases.extend([
            -m - 1.0,
            -m - 1.5,
            m + 1.5,
            m - 0.5,
            -m + 0.5,
            4.5e15,
            -4.5e15,
        ]);
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..100_000 {
            // xorshift: values across many magnitudes
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let mag = ((x >> 40) % 64) as i32 - 20;
            let v = (x as f64 / u64::MAX as f64 - 0.5) * 2f64.powi(mag);
            cases.push(v);
        }
        for &d in &cases {
            for step in [1.0, 0.013, 3.7] {
                assert_eq!(
                    quantise(d, step),
                    reference(d, step),
                    "d = {d}, step = {step}"
                );
            }
        }
    }
}
