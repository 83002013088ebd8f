//! Rotation-compensated motion-vector averaging (`mvrot-fast`, predictor id 9; spec
//! `spec/README.md` section 6.3, the supports section 5.1).
//!
//! `mvavg` carries a vertex's offset from its coded neighbours' mean unchanged from the
//! reference frame into this one, which is right for a translating neighbourhood and
//! wrong for a turning one. `mvrot-fast` turns the offset by the rotation that best maps
//! the vertex's wider coded neighbourhood (its [rotation support](crate::traversal::Traversal::rotation_support),
//! up to [`MAX_ROTATION_SUPPORT`] vertices) from the reference frame onto this one:
//!
//! `pred = avg(C, L) + R (P(v) - avg(P, L))`
//!
//! with `L` the coded neighbours. `R` is the least-squares rotation of the support's
//! points about their means (Horn's closed form: the unit quaternion is the dominant
//! eigenvector of a symmetric 4 × 4 matrix built from the points' cross-covariance).
//! Each vertex's [`Moments`] are computed once a frame, a fit adds up its support's,
//! and the quaternion comes from one step of inverse iteration at an upper bound of the
//! eigenvalue ([`bound_quaternion`]).
//! Only IEEE basic operations and square roots are used, in the order written here, so
//! encoder and decoder compute the same bits; where the fit is degenerate (no spread,
//! or a non-finite value) the prediction is `mvavg`'s.

use super::{add, motion, sub};

/// The most vertices a rotation support holds.
pub const MAX_ROTATION_SUPPORT: usize = 16;

/// Horn's symmetric matrix `N(h)` of cross-covariance `h` (`Sxy = h[0][1]` and so on),
/// each entry computed as written in spec section 6.3.
#[inline]
fn horn_matrix(h: &[[f64; 3]; 3]) -> [[f64; 4]; 4] {
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = *h;
    let (a01, a02, a03) = (syz - szy, szx - sxz, sxy - syx);
    let (a12, a13, a23) = (sxy + syx, szx + sxz, syz + szy);
    [
        [(sxx + syy) + szz, a01, a02, a03],
        [a01, (sxx - syy) - szz, a12, a13],
        [a02, a12, (syy - sxx) - szz, a23],
        [a03, a13, a23, (szz - sxx) - syy],
    ]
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

/// The terms one vertex adds to a `mvrot-fast` fit (predictor id 9; spec
/// `spec/README.md` section 6.3): with `a` its position in the reference frame
/// and `b` in this one, both less their frame's origin, `[a, b, a[r] * b[s] row by row, |a|², |b|²]`.
/// Each vertex's are computed once a frame, when it is reconstructed, and a fit adds
/// up its support's instead of re-centring every point.
///
/// Stored as `MOMENT_SLOTS` numbers (the last one always 0) aligned to 16 bytes, so that a
/// fit's sums take the terms in aligned pairs straight from memory: the same sums, in
/// the same order per term, with fewer instructions.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct Moments(pub(crate) [f64; MOMENT_SLOTS]);

impl Default for Moments {
    fn default() -> Self {
        Moments([0.0; MOMENT_SLOTS])
    }
}

/// How many terms [`Moments`] holds.
pub(crate) const MOMENT_TERMS: usize = 17;

/// [`MOMENT_TERMS`] rounded up to pairs.
const MOMENT_SLOTS: usize = MOMENT_TERMS + 1;

/// The [`Moments`] of a vertex at `p` in the previous frame and `c` in this one, given
/// the frames' origins.
#[inline]
pub(crate) fn moments(
    p: [f64; 3],
    c: [f64; 3],
    (origin_prev, origin_cur): ([f64; 3], [f64; 3]),
) -> Moments {
    let (a, b) = (sub(p, origin_prev), sub(c, origin_cur));
    let mut m = [0.0; MOMENT_SLOTS];
    m[..3].copy_from_slice(&a);
    m[3..6].copy_from_slice(&b);
    for r in 0..3 {
        for s in 0..3 {
            m[6 + 3 * r + s] = a[r] * b[s];
        }
    }
    m[15] = (a[0] * a[0] + a[1] * a[1]) + a[2] * a[2];
    m[16] = (b[0] * b[0] + b[1] * b[1]) + b[2] * b[2];
    Moments(m)
}

/// `sqrt(3)`, the largest eigenvalue Horn's matrix can have for a cross-covariance of
/// Frobenius norm 1.
const SQRT_3: f64 = 1.732_050_807_568_877_2;

/// The smallest length of a usable adjugate column (2^-40): its entries are products of
/// three eigenvalue gaps of a matrix whose entries are at most about 2, so only a
/// (nearly) repeated eigenvalue, where the column is rounding noise, comes this low.
const ADJUGATE_FLOOR: f64 = 1.0 / (1u64 << 40) as f64;

/// The rows (or columns) a cofactor keeps of a 4 × 4 matrix: all of `0..4` but one.
const KEEP: [[usize; 3]; 4] = [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]];

/// The cofactor `(-1)^(i+j) det(a without row i and column j)`, the 3 × 3 determinant
/// written `(m00 (m11 m22 - m12 m21) - m01 (m10 m22 - m12 m20)) + m02 (m10 m21 - m11
/// m20)`.
#[inline(always)]
fn cofactor(a: &[[f64; 4]; 4], i: usize, j: usize) -> f64 {
    let (r, c) = (KEEP[i], KEEP[j]);
    let m = |x: usize, y: usize| a[r[x]][c[y]];
    let d = (m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1))
        - m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0)))
        + m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0));
    if (i + j).is_multiple_of(2) {
        d
    } else {
        -d
    }
}

/// Horn's quaternion for cross-covariance `h` (Frobenius norm `norm`) by one step of
/// inverse iteration: with `S = h / norm` and `K = N(S)` Horn's matrix, `λ` is the
/// upper bound `bound / norm` of `K`'s largest eigenvalue (at most `sqrt(3)`), and the
/// quaternion is the column of the adjugate of `K - λ I` with the largest diagonal
/// magnitude (the first on ties), normalised. Where the fit is exact `λ` is the
/// eigenvalue and the column is its eigenvector; where it is not, the column is the
/// eigenvector's image under `(K - λ I)^-1`, which favours it.
#[inline]
fn bound_quaternion(h: &[[f64; 3]; 3], norm: f64, bound: f64) -> Option<[f64; 4]> {
    let unit = 1.0 / norm;
    let l = bound * unit;
    // written so that NaN takes the bound too
    let l = if l <= SQRT_3 { l } else { SQRT_3 };
    let mut a = horn_matrix(&h.map(|r| r.map(|x| x * unit)));
    for (k, row) in a.iter_mut().enumerate() {
        row[k] -= l;
    }
    let diag = [
        cofactor(&a, 0, 0),
        cofactor(&a, 1, 1),
        cofactor(&a, 2, 2),
        cofactor(&a, 3, 3),
    ];
    let mut best = 0;
    for k in 1..4 {
        if diag[k].abs() > diag[best].abs() {
            best = k;
        }
    }
    // row `best` of the cofactors, each arm with constant indices
    let q = match best {
        0 => [
            diag[0],
            cofactor(&a, 0, 1),
            cofactor(&a, 0, 2),
            cofactor(&a, 0, 3),
        ],
        1 => [
            cofactor(&a, 1, 0),
            diag[1],
            cofactor(&a, 1, 2),
            cofactor(&a, 1, 3),
        ],
        2 => [
            cofactor(&a, 2, 0),
            cofactor(&a, 2, 1),
            diag[2],
            cofactor(&a, 2, 3),
        ],
        _ => [
            cofactor(&a, 3, 0),
            cofactor(&a, 3, 1),
            cofactor(&a, 3, 2),
            diag[3],
        ],
    };
    let len = (((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3]).sqrt();
    // at unit scale a usable column is far above rounding noise; below the floor the
    // eigenvalue is (nearly) double, as for a collinear support, and the column noise
    if !(len > ADJUGATE_FLOOR && len < f64::INFINITY) {
        return None;
    }
    let inv = 1.0 / len;
    Some(q.map(|x| x * inv))
}

/// `mvrot-fast` at a gate (spec section 6.3): `mvrot`'s prediction with the rotation
/// fitted from the support's summed [`Moments`] (`moments` by vertex id) and found by
/// [`bound_quaternion`]. Falls back to `mvavg`'s `(now - before) + p` where the fit is
/// degenerate.
#[inline]
pub(crate) fn predict_fast(
    moments: &[Moments],
    support: &[u32],
    now: [f64; 3],
    before: [f64; 3],
    p: [f64; 3],
) -> [f64; 3] {
    match rotate_fast(moments, support, sub(p, before)) {
        Some(r) => add(now, r),
        None => motion(now, before, p),
    }
}

/// The rotation of [`predict_fast`] applied to `offset`, or `None` when the fit is
/// degenerate.
#[inline]
fn rotate_fast(moments: &[Moments], support: &[u32], offset: [f64; 3]) -> Option<[f64; 3]> {
    let mut sum = Moments::default();
    for &w in support {
        let m = moments.get(w as usize)?;
        for (s, &x) in sum.0.iter_mut().zip(&m.0) {
            *s += x;
        }
    }
    let sum = &sum.0;
    let inv = 1.0 / support.len() as f64;
    let mut h = [[0.0f64; 3]; 3];
    let mut norm2 = 0.0f64;
    for r in 0..3 {
        for s in 0..3 {
            h[r][s] = sum[6 + 3 * r + s] - sum[r] * (sum[3 + s] * inv);
            norm2 += h[r][s] * h[r][s];
        }
    }
    let norm = norm2.sqrt();
    // written so that NaN is degenerate too
    if !(norm > 0.0 && norm < f64::INFINITY) {
        return None;
    }
    let ga = sum[15] - ((sum[0] * sum[0] + sum[1] * sum[1]) + sum[2] * sum[2]) * inv;
    let gb = sum[16] - ((sum[3] * sum[3] + sum[4] * sum[4]) + sum[5] * sum[5]) * inv;
    let q = bound_quaternion(&h, norm, 0.5 * (ga + gb))?;
    Some(apply(q, offset))
}
