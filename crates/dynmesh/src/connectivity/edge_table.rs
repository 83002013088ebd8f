//! Directed edges of a triangle list, grouped by their first vertex: what the
//! connectivity coder looks sides up in.
//!
//! A hash map of every directed edge missed the cache on nearly every lookup once a mesh
//! had a few hundred thousand vertices (60% of encoding a million-vertex grid of 8
//! frames). Here the edges are laid out by their first vertex (counting sort, stable),
//! so a lookup scans that vertex's few edges, and meshes stored in any coherent order
//! read the table nearly in order.

use crate::traversal::corner_starts;

/// The sides `(a, b)` of a triangle list, grouped by `a`, in half-edge order within
/// each group (half-edge `3 t + s` is side `s` of triangle `t`, from corner `s` to
/// corner `s + 1`).
#[derive(Debug)]
pub(crate) struct EdgeTable {
    /// The entries of vertex `a` are `start[a]..start[a + 1]`.
    start: Vec<u32>,
    /// Each entry's second vertex.
    end: Vec<u32>,
    /// Each entry's half-edge.
    half: Vec<u32>,
}

impl EdgeTable {
    /// The table of every side of `tris` (vertices are `u32` indexes; the table's
    /// size follows the largest).
    pub(crate) fn new(tris: &[[u32; 3]]) -> EdgeTable {
        let vertices = tris
            .iter()
            .flatten()
            .map(|&v| v as usize + 1)
            .max()
            .unwrap_or(0);
        // (each vertex starts as many sides as it has corners)
        let start = corner_starts(tris, vertices);
        let mut fill = start.clone();
        let sides = 3 * tris.len();
        let (mut end, mut half) = (vec![0u32; sides], vec![0u32; sides]);
        for (k, t) in tris.iter().enumerate() {
            for s in 0..3 {
                let slot = &mut fill[t[s] as usize];
                end[*slot as usize] = t[(s + 1) % 3];
                half[*slot as usize] = (3 * k + s) as u32;
                *slot += 1;
            }
        }
        EdgeTable { start, end, half }
    }

    /// Entries in all (one per side).
    pub(crate) fn len(&self) -> usize {
        self.end.len()
    }

    /// The entry of the first side from `a` to `b` in half-edge order, if any.
    #[inline]
    pub(crate) fn first(&self, a: u32, b: u32) -> Option<usize> {
        let a = a as usize;
        let (lo, hi) = (*self.start.get(a)?, *self.start.get(a + 1)?);
        (lo..hi)
            .map(|e| e as usize)
            .find(|&e| self.end.get(e) == Some(&b))
    }

    /// The half-edge of entry `e`.
    #[inline]
    pub(crate) fn half(&self, e: usize) -> u32 {
        self.half[e]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn first_sides_match_a_hash_map_of_first_occurrences() {
        // a fan, a repeated triangle (duplicate sides) and a far vertex
        let tris = [[0, 1, 2], [0, 2, 3], [2, 1, 4], [0, 1, 2], [9, 3, 0]];
        let table = EdgeTable::new(&tris);
        assert_eq!(table.len(), 15);
        let mut first = HashMap::new();
        for (k, t) in tris.iter().enumerate() {
            for s in 0..3 {
                first
                    .entry((t[s], t[(s + 1) % 3]))
                    .or_insert((3 * k + s) as u32);
            }
        }
        for a in 0..12 {
            for b in 0..12 {
                let got = table.first(a, b).map(|e| table.half(e));
                assert_eq!(got, first.get(&(a, b)).copied(), "({a}, {b})");
            }
        }
        assert_eq!(EdgeTable::new(&[]).first(0, 1), None);
    }
}
