//! Synthetic sequences of any size, for the scaling curve: an `n × n` vertex grid of
//! triangles (two per cell) carrying a travelling wave, so that every frame moves every
//! vertex smoothly, as a cloth or a skin does.

use dynmesh::{Connectivity, Sequence};

/// A grid of `n × n` vertices over `frames` frames.
pub fn wave_grid(n: usize, frames: usize) -> Result<Sequence, String> {
    let v = n * n;
    let mut tris = Vec::with_capacity(2 * (n - 1) * (n - 1));
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = (j * n + i) as u32;
            let b = a + 1;
            let c = a + n as u32;
            let d = c + 1;
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
    }
    let mut positions = Vec::with_capacity(v * 3 * frames);
    let tau = std::f64::consts::TAU;
    for f in 0..frames {
        let t = f as f64 / 30.0;
        for j in 0..n {
            for i in 0..n {
                let x = i as f64 / (n - 1) as f64;
                let y = j as f64 / (n - 1) as f64;
                let z =
                    0.05 * (tau * (2.0 * x - 0.7 * t)).sin() * (tau * (1.5 * y + 0.4 * t)).cos();
                let sway = 0.02 * (tau * (0.5 * t + y)).sin();
                positions.extend_from_slice(&[(x + sway) as f32, y as f32, z as f32]);
            }
        }
    }
    Sequence::new(v, Connectivity::from_triangles(&tris), positions).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    #[test]
    fn grid_has_the_expected_counts() {
        let s = super::wave_grid(4, 3).unwrap();
        assert_eq!(s.vertex_count(), 16);
        assert_eq!(s.frame_count(), 3);
        assert_eq!(s.connectivity().triangle_count(), 18);
        assert_ne!(s.frame(0), s.frame(2));
    }
}
