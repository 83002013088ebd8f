//! The paper's non-linear angle-preserving predictor (its section 2.1 and Fig. 2).
//!
//! In frame f-1 and in frame f an orthonormal frame is attached at the centre `m` of the
//! gate edge `(a, b)`: `y` along the edge (`b - a`), `x` in the plane of the supporting
//! triangle `(a, b, c)` (the part of `c - m` orthogonal to `y`), and `z = x × y`. The
//! coordinates of `p(f-1) - m(f-1)` in the old frame are carried into the new one. The
//! prediction is exact under rigid motion of the four vertices.
//!
//! Where either frame is degenerate (a gate edge of zero length, or a supporting
//! triangle whose `x` would be shorter than `1e-9` times the edge), the predictor falls
//! back to the extended Lorenzo predictor, which needs no frame.

use super::{add, sub};

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The local frame of a gate: its centre `m` and axes `x`, `y`, `z`.
pub(crate) struct LocalFrame {
    m: [f64; 3],
    x: [f64; 3],
    y: [f64; 3],
    z: [f64; 3],
}

/// The local frame of gate `(a, b)` and apex `c`, or `None` if degenerate.
#[inline]
pub(crate) fn local_frame(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Option<LocalFrame> {
    let m = [
        (a[0] + b[0]) * 0.5,
        (a[1] + b[1]) * 0.5,
        (a[2] + b[2]) * 0.5,
    ];
    let e = sub(b, a);
    let le = dot(e, e).sqrt();
    if le == 0.0 {
        return None;
    }
    let y = [e[0] / le, e[1] / le, e[2] / le];
    let w = sub(c, m);
    let x_raw = sub(w, scale(y, dot(w, y)));
    let lx = dot(x_raw, x_raw).sqrt();
    // written so that NaN also falls back
    if lx.is_nan() || lx <= 1e-9 * le {
        return None;
    }
    let x = [x_raw[0] / lx, x_raw[1] / lx, x_raw[2] / lx];
    let z = cross(x, y);
    Some(LocalFrame { m, x, y, z })
}

/// The coordinates of `p` in `f`: `(p - m) · x`, `· y`, `· z`.
#[inline]
pub(crate) fn coordinates(p: [f64; 3], f: &LocalFrame) -> [f64; 3] {
    let d = sub(p, f.m);
    [dot(d, f.x), dot(d, f.y), dot(d, f.z)]
}

/// The point with coordinates `q` in `f`: `m + ((q0 x + q1 y) + q2 z)`.
#[inline]
pub(crate) fn place(f: &LocalFrame, q: [f64; 3]) -> [f64; 3] {
    let r = add(add(scale(f.x, q[0]), scale(f.y, q[1])), scale(f.z, q[2]));
    add(f.m, r)
}

/// `prev` holds `a, b, c, v` of frame f-1; `cur` holds `a, b, c` of frame f.
pub(super) fn predict(prev: [[f64; 3]; 4], cur: [[f64; 3]; 3]) -> [f64; 3] {
    let (Some(old), Some(new)) = (
        local_frame(prev[0], prev[1], prev[2]),
        local_frame(cur[0], cur[1], cur[2]),
    ) else {
        return super::linear::elp(prev, cur);
    };
    place(&new, coordinates(prev[3], &old))
}
