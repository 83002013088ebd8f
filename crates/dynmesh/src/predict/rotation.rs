//! Rotation-compensated motion-vector averaging (`mvrot`, predictor id 8, bitstream
//! version 7; spec `spec/README.md` section 6.3, the supports section 5.2).
//!
//! `mvavg` carries a vertex's offset from its coded neighbours' mean unchanged from the
//! previous frame into this one, which is right for a translating neighbourhood and
//! wrong for a turning one. `mvrot` turns the offset by the rotation that best maps the
//! vertex's wider coded neighbourhood (its [rotation support](crate::traversal::Traversal::rotation_support),
//! up to [`MAX_ROTATION_SUPPORT`] vertices) from the previous frame onto this one:
//!
//! `pred = avg(C, L) + R (P(v) - avg(P, L))`
//!
//! with `L` the coded neighbours. `R` is the least-squares rotation of the support's
//! points about their means (Horn's closed form: the unit quaternion is the dominant
//! eigenvector of a symmetric 4 × 4 matrix built from the points' cross-covariance),
//! found by six squarings of that matrix, shifted to be positive definite and scaled to
//! trace 1.
//! Only IEEE basic operations and one square root per step are used, in the order
//! written here, so encoder and decoder compute the same bits; where the fit is
//! degenerate (no spread, or a non-finite value) the prediction is `mvavg`'s.

use super::{add, motion, sub};

/// The most vertices a rotation support holds.
pub const MAX_ROTATION_SUPPORT: usize = 16;

/// How many times the shifted matrix is squared: `M^64`, which separates the dominant
/// eigenvector well enough for every neighbourhood that is not nearly collinear
/// (measured: 4 squarings cost 7% on dance at 12 bits, 8 gained nothing).
const SQUARINGS: usize = 6;

/// The rotation of the support from frame `prev` to frame `cur` applied to `offset`, or
/// `None` when the fit is degenerate.
///
/// Spec section 6.3 (`mvrot`), step by step (`before`, `now`: the coded neighbours' means in
/// `prev` and `cur`):
/// 1. over the support in order, `a = P(w) - before`, `b = C(w) - now`; sums `sa`,
///    `sb` of `a` and `b` and `H[r][s]` of `a[r] * b[s]`;
/// 2. `H[r][s] -= sa[r] * (sb[s] / n)` (the cross-covariance about the support's own
///    means), and `h = sqrt(sum of H[r][s]^2)` (row by row); degenerate unless
///    `0 < h < inf`;
/// 3. `M = (N(H) + 2 h I) * (1 / (8 h))` with Horn's matrix `N(H)`;
/// 4. six times `M = M * M`;
/// 5. `q` = the column of `M` with the largest diagonal entry (the first on ties),
///    divided by its length (degenerate unless `0 < length < inf`); `R` = the rotation
///    of the unit quaternion `q`;
/// 6. the result is `R * offset`.
#[inline]
pub(crate) fn rotate(
    prev: &[[f64; 3]],
    cur: &[[f64; 3]],
    support: &[u32],
    (before, now): ([f64; 3], [f64; 3]),
    offset: [f64; 3],
) -> Option<[f64; 3]> {
    // one pass, about the coded neighbours' means (close to the support's, so the
    // correction below cancels little)
    let mut sa = [0.0f64; 3];
    let mut sb = [0.0f64; 3];
    let mut h = [[0.0f64; 3]; 3];
    for &w in support {
        let (p, c) = (prev[w as usize], cur[w as usize]);
        let (a, b) = (sub(p, before), sub(c, now));
        for r in 0..3 {
            sa[r] += a[r];
            sb[r] += b[r];
            for s in 0..3 {
                h[r][s] += a[r] * b[s];
            }
        }
    }
    let n = support.len() as f64;
    let mean_b = [sb[0] / n, sb[1] / n, sb[2] / n];
    let mut norm2 = 0.0f64;
    for r in 0..3 {
        for s in 0..3 {
            h[r][s] -= sa[r] * mean_b[s];
            norm2 += h[r][s] * h[r][s];
        }
    }
    let norm = norm2.sqrt();
    // written so that NaN is degenerate too
    if !(norm > 0.0 && norm < f64::INFINITY) {
        return None;
    }
    let q = dominant_quaternion(&h, norm)?;
    Some(apply(q, offset))
}

/// `m * m` for symmetric `m`, rows in and out; entry `(r, s)` is `((m[r][0] m[0][s] +
/// m[r][1] m[1][s]) + m[r][2] m[2][s]) + m[r][3] m[3][s]` (so the result is symmetric
/// bit for bit: the products of `(s, r)` are the same numbers).
#[inline]
#[allow(clippy::needless_range_loop)] // the indices are the formula
fn square(m: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut o = [[0.0f64; 4]; 4];
    for r in 0..4 {
        let mut acc = [0.0f64; 4];
        for s in 0..4 {
            acc[s] = m[r][0] * m[0][s];
        }
        for k in 1..4 {
            for s in 0..4 {
                acc[s] += m[r][k] * m[k][s];
            }
        }
        o[r] = acc;
    }
    o
}

/// Horn's quaternion for cross-covariance `h` (of Frobenius norm `norm`): the dominant
/// eigenvector of his matrix `N(h)`, by squaring `M = N(h) + 2 norm I`. `M`'s
/// eigenvalues are those of `N(h)` shifted above zero (they lie within `±sqrt(3)
/// norm`), and its trace is `8 norm`; scaled by `1 / (8 norm)` they sum to 1, so each
/// lies in `[0, 1]` and the largest is at least 1/4: after six squarings the entries
/// stay between `2^-256` and 1 and need no further scaling.
#[inline]
fn dominant_quaternion(h: &[[f64; 3]; 3], norm: f64) -> Option<[f64; 4]> {
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = *h;
    let shift = 2.0 * norm;
    let unit = 1.0 / (8.0 * norm);
    let (d0, d1, d2, d3) = (
        (((sxx + syy) + szz) + shift) * unit,
        (((sxx - syy) - szz) + shift) * unit,
        (((syy - sxx) - szz) + shift) * unit,
        (((szz - sxx) - syy) + shift) * unit,
    );
    let (a01, a02, a03) = ((syz - szy) * unit, (szx - sxz) * unit, (sxy - syx) * unit);
    let (a12, a13, a23) = ((sxy + syx) * unit, (szx + sxz) * unit, (syz + szy) * unit);
    let mut m = [
        [d0, a01, a02, a03],
        [a01, d1, a12, a13],
        [a02, a12, d2, a23],
        [a03, a13, a23, d3],
    ];
    for _ in 0..SQUARINGS {
        m = square(&m);
    }
    // the column of the largest diagonal entry (the first on ties)
    let mut best = 0;
    for k in 1..4 {
        if m[k][k] > m[best][best] {
            best = k;
        }
    }
    let q = [m[0][best], m[1][best], m[2][best], m[3][best]];
    let len = (((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3]).sqrt();
    if !(len > 0.0 && len < f64::INFINITY) {
        return None;
    }
    Some([q[0] / len, q[1] / len, q[2] / len, q[3] / len])
}

/// `R(q) d` for the unit quaternion `q = (w, x, y, z)`, with `R` written out row by row.
#[inline]
fn apply(q: [f64; 4], d: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let (ww, xx, yy, zz) = (w * w, x * x, y * y, z * z);
    let (xy, xz, yz, wx, wy, wz) = (x * y, x * z, y * z, w * x, w * y, w * z);
    let r = [
        [((ww + xx) - yy) - zz, 2.0 * (xy - wz), 2.0 * (xz + wy)],
        [2.0 * (xy + wz), ((ww - xx) + yy) - zz, 2.0 * (yz - wx)],
        [2.0 * (xz - wy), 2.0 * (yz + wx), ((ww - xx) - yy) + zz],
    ];
    let row = |k: usize| (r[k][0] * d[0] + r[k][1] * d[1]) + r[k][2] * d[2];
    [row(0), row(1), row(2)]
}

/// `mvrot` at a gate: `now` and `before` are the coded neighbours' means in this frame
/// and in the previous one, `p` the vertex in the previous frame. Falls back to
/// `mvavg`'s `(now - before) + p` where the fit is degenerate.
#[inline]
pub(crate) fn predict(
    prev: &[[f64; 3]],
    cur: &[[f64; 3]],
    support: &[u32],
    now: [f64; 3],
    before: [f64; 3],
    p: [f64; 3],
) -> [f64; 3] {
    let offset = sub(p, before);
    match rotate(prev, cur, support, (before, now), offset) {
        Some(r) => add(now, r),
        None => motion(now, before, p),
    }
}
