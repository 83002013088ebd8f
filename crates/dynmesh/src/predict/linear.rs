//! The linear predictors: parallelogram, averaging, and their temporal extensions
//! (extended Lorenzo, motion-vector averaging).

use super::{add, motion, sub};

/// `a + b - c`, evaluated as `(a + b) - c`.
#[inline]
pub(super) fn parallelogram(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    sub(add(a, b), c)
}

/// The mean of the parallelograms `(x + y) - z` of `frame`'s positions, for each `[x,
/// y, z]` of `list`: summed in list order, then divided by the count (`list` is not
/// empty).
#[inline]
pub(crate) fn parallelograms(frame: &[f64], list: &[[u32; 3]]) -> [f64; 3] {
    let frame = frame.as_chunks::<3>().0;
    let mut s = [0.0f64; 3];
    for &[x, y, z] in list {
        s = add(
            s,
            parallelogram(frame[x as usize], frame[y as usize], frame[z as usize]),
        );
    }
    let n = list.len().max(1) as f64;
    [s[0] / n, s[1] / n, s[2] / n]
}

/// `(a + b) * 0.5`.
#[inline]
pub(super) fn midpoint(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        (a[0] + b[0]) * 0.5,
        (a[1] + b[1]) * 0.5,
        (a[2] + b[2]) * 0.5,
    ]
}

/// The mean of `frame`'s positions of `vertices`: summed in list order, then divided by
/// the count. The list is never empty for a gate stencil (it holds the gate's ends).
#[inline]
pub(crate) fn average(frame: &[f64], vertices: &[u32]) -> [f64; 3] {
    average_of(frame.as_chunks::<3>().0, vertices)
}

/// [`average`] over positions held as `[x, y, z]`.
#[inline]
pub(crate) fn average_of(frame: &[[f64; 3]], vertices: &[u32]) -> [f64; 3] {
    let mut s = [0.0f64; 3];
    for &v in vertices {
        s = add(s, frame[v as usize]);
    }
    let n = vertices.len().max(1) as f64;
    [s[0] / n, s[1] / n, s[2] / n]
}

/// Extended Lorenzo: `para(f) - para(f-1) + p(f-1)`; `prev` holds `a, b, c, v` of frame
/// f-1, `cur` holds `a, b, c` of frame f.
#[inline]
pub(crate) fn elp(prev: [[f64; 3]; 4], cur: [[f64; 3]; 3]) -> [f64; 3] {
    motion(
        parallelogram(cur[0], cur[1], cur[2]),
        parallelogram(prev[0], prev[1], prev[2]),
        prev[3],
    )
}
