//! Welding: vertices whose positions are bit-identical in every frame (the copies an
//! exporter makes along UV and normal seams, or the three corners per triangle of a
//! non-indexed mesh) become one vertex for coding; a split map keeps the way back.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};

/// The result of [`weld`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Weld {
    /// For each original vertex, its welded vertex.
    pub split_map: Vec<u32>,
    /// For each welded vertex, the first original vertex welded into it.
    pub representatives: Vec<u32>,
}

/// Welds the `n` vertices of `frames` (frame after frame, `n * 3` floats each): two
/// vertices are welded when all their coordinates in all frames have the same bits
/// (so `0.0` and `-0.0` stay apart, and splitting restores the input bit for bit).
/// Welded vertices are numbered in order of first appearance.
pub fn weld(frames: &[f32], n: usize) -> Weld {
    let f = if n == 0 { 0 } else { frames.len() / (n * 3) };
    let same = |a: usize, b: usize| {
        (0..f).all(|fr| {
            let (pa, pb) = (fr * n * 3 + a * 3, fr * n * 3 + b * 3);
            (0..3).all(|k| frames[pa + k].to_bits() == frames[pb + k].to_bits())
        })
    };
    let mut buckets: HashMap<u64, Vec<u32>> = HashMap::new();
    let mut split_map = Vec::with_capacity(n);
    let mut representatives: Vec<u32> = Vec::new();
    for v in 0..n {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        for fr in 0..f {
            let p = fr * n * 3 + v * 3;
            for k in 0..3 {
                frames[p + k].to_bits().hash(&mut h);
            }
        }
        let bucket = buckets.entry(h.finish()).or_default();
        match bucket
            .iter()
            .find(|&&w| same(representatives[w as usize] as usize, v))
        {
            Some(&w) => split_map.push(w),
            None => {
                let w = representatives.len() as u32;
                representatives.push(v as u32);
                bucket.push(w);
                split_map.push(w);
            }
        }
    }
    Weld {
        split_map,
        representatives,
    }
}

/// The positions of the welded vertices (frame after frame).
pub fn welded_positions(frames: &[f32], n: usize, w: &Weld) -> Vec<f32> {
    let f = if n == 0 { 0 } else { frames.len() / (n * 3) };
    let mut out = Vec::with_capacity(f * w.representatives.len() * 3);
    for fr in 0..f {
        for &r in &w.representatives {
            let p = fr * n * 3 + r as usize * 3;
            out.extend_from_slice(&frames[p..p + 3]);
        }
    }
    out
}

/// Splits welded frames again: original vertex `i` gets welded vertex `split_map[i]`.
pub fn split_positions(welded: &[f32], split_map: &[u32]) -> Vec<f32> {
    let m = split_map.iter().map(|&w| w as usize + 1).max().unwrap_or(0);
    if m == 0 {
        return Vec::new();
    }
    let f = welded.len() / (m * 3).max(1);
    let wn = welded.len() / f.max(1) / 3;
    let mut out = Vec::with_capacity(f * split_map.len() * 3);
    for fr in 0..f {
        for &w in split_map {
            let p = fr * wn * 3 + w as usize * 3;
            out.extend_from_slice(&welded[p..p + 3]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welds_only_vertices_equal_in_every_frame() {
        // 4 vertices, 2 frames: 0 and 2 equal in both frames, 1 and 3 only in frame 0,
        // and 0.0 / -0.0 are different bits.
        let frames = [
            0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, //
            0.5, 0.5, 0.5, 2.0, 2.0, 2.0, 0.5, 0.5, 0.5, 2.0, 2.0, -0.0,
        ];
        let mut frames = frames.to_vec();
        frames[23] = 3.0;
        let w = weld(&frames, 4);
        assert_eq!(w.split_map, vec![0, 1, 0, 2]);
        assert_eq!(w.representatives, vec![0, 1, 3]);
        let welded = welded_positions(&frames, 4, &w);
        assert_eq!(welded.len(), 2 * 3 * 3);
        assert_eq!(split_positions(&welded, &w.split_map), frames);
        let z = [0.0f32, 0.0, 0.0, -0.0, 0.0, 0.0];
        assert_eq!(weld(&z, 2).representatives.len(), 2);
    }
}
