//! The contexts of the rANS residual coding (spec `spec/residuals.md` section 2): how a
//! residual's model is chosen from the magnitudes the decoder already knows.
//!
//! Each residual `v` of axis `k` of the vertex at coding position `i` is coded as a
//! magnitude token with an adaptive model selected by a context, then a raw sign bit.
//! The context combines two magnitudes the decoder already knows:
//! - `n`: the mean magnitude of axis `k` over the vertex's neighbours coded before it in
//!   this frame (`Traversal::coded_neighbours`);
//! - `p`: the magnitude of the same vertex's residual on axis `k` in the previous frame.
//!
//! Both are quantised logarithmically and select one of `N_LEVELS * P_LEVELS` models per
//! axis. Tokens `0..ESC` are magnitudes; token `ESC` escapes to an Exp-Golomb code of
//! `|v| - ESC` whose bucket (`floor(log2(e + 1))`) has its own adaptive model per axis
//! and neighbour level. Models persist from frame to frame within a segment (no
//! per-frame parameters).

use crate::entropy::EntropyError;
use crate::error::DecodeError;

/// Magnitude tokens `0..ESC`, then the escape token `ESC`.
pub(crate) const ESC: u32 = 15;
pub(crate) const TOKENS: usize = ESC as usize + 1;
/// Exp-Golomb buckets: `e + 1 < 2^30`, so at most 30.
pub(crate) const BUCKETS: usize = 30;
/// Levels of the neighbour activity.
pub(crate) const N_LEVELS: usize = 7;
/// Levels of the previous-frame magnitude.
pub(crate) const P_LEVELS: usize = 5;
pub(crate) const CONTEXTS: usize = N_LEVELS * P_LEVELS;

/// `min(bit length of x, max)`: 0 → 0, 1 → 1, 2..3 → 2, 4..7 → 3, ...
#[inline]
pub(crate) fn level(x: u32, max: usize) -> usize {
    ((32 - x.leading_zeros()) as usize).min(max)
}

/// The token and bucket model indexes of axis `k` from the activity `a` and the
/// previous-frame magnitude `p` (shared with the rANS coding, which uses the same
/// contexts).
#[inline]
pub(crate) fn models(k: usize, a: u32, p: u32) -> (usize, usize) {
    let ln = level(a, N_LEVELS - 1);
    let lp = level(p, P_LEVELS - 1);
    ((k * N_LEVELS + ln) * P_LEVELS + lp, k * N_LEVELS + ln)
}

/// The per-axis sums of `mag` (magnitudes by vertex and axis) over `neighbours`: the
/// `sum` of [`activity`] for the three axes of a vertex.
#[inline]
pub(crate) fn magnitude_sums(mag: &[u16], neighbours: &[u32]) -> [u32; 3] {
    let mut s = [0u32; 3];
    for &u in neighbours {
        let u = u as usize * 3;
        if let Some(m) = mag.get(u..u + 3) {
            s[0] += u32::from(m[0]);
            s[1] += u32::from(m[1]);
            s[2] += u32::from(m[2]);
        }
    }
    s
}

/// The activity of axis `k` (spec `spec/residuals.md` section 2): `sum` is the
/// axis-`k` magnitude sum over the `n` coded neighbours, `before` the vertex's axis
/// `k - 1` magnitude in this frame, `p` its axis-`k` magnitude in the previous frame.
///
/// Only its level enters a context ([`models`]), and every activity from 32 on has the
/// top level, so above 63 the value returned is 63 (with a count below
/// [`SMALL_DIVISORS`] the quotient then needs no division: [`divide_small`]).
#[inline]
pub(crate) fn activity(k: usize, sum: u32, n: u32, before: u32, p: u32) -> u32 {
    if n == 0 {
        return (2 * p).min(63);
    }
    let (u, d) = if k == 0 {
        (2 * sum, n)
    } else {
        (2 * sum + 2 * before, n + 1)
    };
    if (d as usize) < SMALL_DIVISORS {
        // floor(min(u, 64 d - 1) / d) = min(floor(u / d), 63)
        divide_small(u.min(64 * d - 1), d as usize)
    } else {
        (u / d).min(63)
    }
}

/// Divisors below this divide by [`SMALL_RECIPROCALS`].
pub(crate) const SMALL_DIVISORS: usize = 64;

/// `ceil(2^32 / d)` for `d` in `1..SMALL_DIVISORS`, 0 for `d = 0`: for `u < 2^25`,
/// `floor(u / d) = (u * M) >> 32`, because `u * M / 2^32` exceeds `u / d` by less than
/// `2^-7`, and the fraction of `u / d` is at most `1 - 1/d` with `1/d > 2^-6`.
const SMALL_RECIPROCALS: [u64; SMALL_DIVISORS] = {
    let mut r = [0u64; SMALL_DIVISORS];
    let mut d = 1;
    while d < SMALL_DIVISORS {
        r[d] = (1u64 << 32).div_ceil(d as u64);
        d += 1;
    }
    r
};

/// `floor(u / d)` for `u < 2^25` and `d` in `1..SMALL_DIVISORS` (0 for `d = 0`), by a
/// multiplication instead of a division (which is slow and, in the entropy coders,
/// sits on their serial chains).
#[inline]
pub(crate) fn divide_small(u: u32, d: usize) -> u32 {
    let m = SMALL_RECIPROCALS.get(d).copied().unwrap_or(0);
    ((u64::from(u) * m) >> 32) as u32
}

/// The error of a frame's residual data that did not end as it should.
pub(crate) fn end_error(e: EntropyError, offset: usize, len: usize) -> DecodeError {
    match e {
        EntropyError::Overrun => DecodeError::Truncated {
            what: "a frame's residual data",
            offset: offset + len,
        },
        e => DecodeError::Format {
            what: format!("residual data: {e}"),
            offset,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The activity as spec `spec/residuals.md` writes it.
    fn activity_as_written(k: usize, sum: u32, n: u32, before: u32, p: u32) -> u32 {
        if n == 0 {
            2 * p
        } else if k == 0 {
            2 * sum / n
        } else {
            (2 * sum + 2 * before) / (n + 1)
        }
    }

    #[test]
    fn activities_have_the_levels_of_the_written_formula() {
        // every count up to past the reciprocals' table, sums dense where levels change
        // and then sparse up to the largest (65535 a neighbour)
        let mut sums: Vec<u32> = (0..2000).collect();
        sums.extend((2000..65_535 * 70).step_by(4999));
        for n in 0..70u32 {
            for &sum in sums.iter().filter(|&&s| s <= 65_535 * n.max(1)) {
                for (k, before) in [(0, 0), (1, 0), (1, 3), (2, 40), (2, 65_535)] {
                    for p in [0, 1, 2, 9, 31, 32, 65_535] {
                        let want = activity_as_written(k, sum, n, before, p);
                        let got = activity(k, sum, n, before, p);
                        assert_eq!(got, want.min(63), "{k} {sum} {n} {before} {p}");
                        assert_eq!(models(k, got, p), models(k, want, p));
                    }
                }
            }
        }
    }

    #[test]
    fn small_divisions_are_exact() {
        for d in 1..SMALL_DIVISORS {
            let mut u = 0u32;
            while u < 1 << 25 {
                assert_eq!(divide_small(u, d), u / d as u32, "{u} / {d}");
                u = if u < 5000 { u + 1 } else { u * 9 / 8 + 1 };
            }
            for u in [(1 << 25) - 1, (1 << 25) - 2] {
                assert_eq!(divide_small(u, d), u / d as u32, "{u} / {d}");
            }
        }
        assert_eq!(divide_small(12345, 0), 0);
    }
}
