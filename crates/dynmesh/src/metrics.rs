//! Distortion and rate measures of a decoded sequence against its original.
//!
//! - `kg`: Karni and Gotsman's error, `100 * ||A - A'|| / ||A - E(A)||`, Frobenius norms
//!   over the `3V x F` matrix of coordinates, `E(A)` holding each frame's centroid.
//! - `kg_temporal`: the same with `E(A)` holding each vertex's mean position over time,
//!   as the MPEG-4 FAMC reference software computes it.
//! - `max_error`: the largest coordinate difference (L-infinity), and `max_error_rel`,
//!   `rmse_rel`: the largest Euclidean vertex error and the root mean square vertex
//!   error, both divided by the bounding-box diagonal of the original.
//!
//! Sums run in `f64`.

use crate::sequence::Sequence;

/// Distortion of a decoded sequence.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Distortion {
    /// KG error, per-frame centroid (Karni and Gotsman).
    pub kg: f64,
    /// KG error, per-vertex temporal mean (MPEG-4 FAMC).
    pub kg_temporal: f64,
    /// Largest absolute coordinate error.
    pub max_error: f64,
    /// Largest Euclidean vertex error over the bounding-box diagonal.
    pub max_error_rel: f64,
    /// Root mean square Euclidean vertex error over the bounding-box diagonal.
    pub rmse_rel: f64,
}

/// Compares `decoded` with `original`; both must have the same vertex and frame
/// counts (else `None`).
pub fn distortion(original: &Sequence, decoded: &Sequence) -> Option<Distortion> {
    let v = original.vertex_count();
    let f = original.frame_count();
    if decoded.vertex_count() != v || decoded.frame_count() != f {
        return None;
    }
    let a = original.positions();
    let b = decoded.positions();
    let mut err2 = 0.0f64;
    let mut max_abs = 0.0f64;
    let mut max_vertex2 = 0.0f64;
    for (pa, pb) in a.chunks_exact(3).zip(b.chunks_exact(3)) {
        let mut e2 = 0.0;
        for k in 0..3 {
            let d = f64::from(pa[k]) - f64::from(pb[k]);
            max_abs = max_abs.max(d.abs());
            e2 += d * d;
        }
        err2 += e2;
        max_vertex2 = max_vertex2.max(e2);
    }
    // spread about each frame's centroid
    let mut spread_frame = 0.0f64;
    for fr in original.frames() {
        let mut c = [0.0f64; 3];
        for p in fr.chunks_exact(3) {
            for k in 0..3 {
                c[k] += f64::from(p[k]);
            }
        }
        let c = c.map(|s| s / v as f64);
        for p in fr.chunks_exact(3) {
            for k in 0..3 {
                let d = f64::from(p[k]) - c[k];
                spread_frame += d * d;
            }
        }
    }
    // spread about each vertex's temporal mean
    let mut mean = vec![0.0f64; v * 3];
    for fr in original.frames() {
        for (m, &x) in mean.iter_mut().zip(fr) {
            *m += f64::from(x);
        }
    }
    for m in &mut mean {
        *m /= f as f64;
    }
    let mut spread_time = 0.0f64;
    for fr in original.frames() {
        for (m, &x) in mean.iter().zip(fr) {
            let d = f64::from(x) - m;
            spread_time += d * d;
        }
    }
    let (lo, hi) = original.bounding_box();
    let diag = (0..3)
        .map(|k| (f64::from(hi[k]) - f64::from(lo[k])).powi(2))
        .sum::<f64>()
        .sqrt();
    let ratio = |num: f64, den: f64| {
        if den > 0.0 {
            100.0 * num.sqrt() / den.sqrt()
        } else if num > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    };
    let rel = |x: f64| if diag > 0.0 { x / diag } else { 0.0 };
    Some(Distortion {
        kg: ratio(err2, spread_frame),
        kg_temporal: ratio(err2, spread_time),
        max_error: max_abs,
        max_error_rel: rel(max_vertex2.sqrt()),
        rmse_rel: rel((err2 / (v * f) as f64).sqrt()),
    })
}

/// Bits per vertex per frame: `bytes * 8 / (V * F)`.
pub fn bpvf(bytes: usize, vertices: usize, frames: usize) -> f64 {
    if vertices == 0 || frames == 0 {
        return 0.0;
    }
    bytes as f64 * 8.0 / (vertices as f64 * frames as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::Connectivity;

    #[test]
    fn kg_of_a_known_error() {
        let c = Connectivity::from_triangles(&[[0, 1, 2]]);
        // two frames; frame centroid spread and temporal spread differ
        let orig = Sequence::new(
            3,
            c.clone(),
            vec![
                0., 0., 0., 2., 0., 0., 0., 2., 0., 1., 1., 1., 3., 1., 1., 1., 3., 1.,
            ],
        )
        .unwrap();
        let mut p = orig.positions().to_vec();
        p[0] += 0.1;
        let dec = Sequence::new(3, c, p).unwrap();
        let d = distortion(&orig, &dec).unwrap();
        // spread about frame centroids: per frame 8/3 + ... = (2/3)^2*... computed: 16/3 per frame
        let spread: f64 = 2.0 * (16.0 / 3.0);
        assert!((d.kg - 100.0 * 0.1 / spread.sqrt()).abs() < 1e-6);
        // temporal spread: each coordinate moves by 1 between the two frames: 0.25*2 per coord
        let spread_t: f64 = 18.0 * 0.25;
        assert!((d.kg_temporal - 100.0 * 0.1 / spread_t.sqrt()).abs() < 1e-6);
        assert!((d.max_error - 0.1).abs() < 1e-7);
        assert!(distortion(&orig, &orig).unwrap().kg == 0.0);
        assert_eq!(bpvf(3, 3, 2), 4.0);
    }
}
