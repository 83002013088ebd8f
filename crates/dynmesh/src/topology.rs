//! The topology report: what kind of surface a connectivity describes.
//!
//! Edges are the undirected edges of the faces as given (polygon sides, not the fan
//! triangulation's diagonals); an edge whose two ends are the same vertex (from a
//! repeated index) is not an edge. A boundary edge has one incident face side, a
//! non-manifold edge more than two. Components are sets of vertices joined by faces;
//! vertices in no face are counted as unreferenced, not as components.

use crate::sequence::Connectivity;

/// Counts describing a connectivity.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TopologyReport {
    /// Number of vertices (referenced or not).
    pub vertices: usize,
    /// Number of faces as given.
    pub faces: usize,
    /// Triangles of the fan triangulation.
    pub triangles: usize,
    /// Faces that are not triangles.
    pub polygons: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges with exactly one incident face side.
    pub boundary_edges: usize,
    /// Edges with more than two incident face sides.
    pub non_manifold_edges: usize,
    /// Connected components over the faces.
    pub components: usize,
    /// Vertices no face refers to.
    pub unreferenced_vertices: usize,
    /// Faces that repeat a vertex index.
    pub degenerate_faces: usize,
    /// Faces whose vertex set repeats an earlier face's (same corners, any rotation or
    /// winding).
    pub duplicate_faces: usize,
}

impl TopologyReport {
    /// Computes the report in `O(corners log corners)`.
    pub fn compute(connectivity: &Connectivity, vertex_count: usize) -> TopologyReport {
        let mut report = TopologyReport {
            vertices: vertex_count,
            faces: connectivity.face_count(),
            triangles: connectivity.triangle_count(),
            polygons: connectivity.face_sizes().filter(|&s| s != 3).count(),
            ..TopologyReport::default()
        };

        // edges: every face side (a, b) with a != b, as (min, max)
        let mut sides: Vec<(u32, u32)> = Vec::with_capacity(connectivity.corner_count());
        let mut referenced = vec![false; vertex_count];
        let mut dsu = DisjointSets::new(vertex_count);
        let mut keys: Vec<Vec<u32>> = Vec::with_capacity(connectivity.face_count());
        for face in connectivity.faces() {
            let n = face.len();
            let mut degenerate = false;
            for i in 0..n {
                let a = face[i];
                let b = face[(i + 1) % n];
                if (a as usize) < vertex_count {
                    referenced[a as usize] = true;
                }
                if a == b {
                    continue;
                }
                sides.push((a.min(b), a.max(b)));
                dsu.union(a as usize, b as usize);
            }
            let mut key = face.to_vec();
            key.sort_unstable();
            if key.windows(2).any(|w| w[0] == w[1]) {
                degenerate = true;
            }
            if degenerate {
                report.degenerate_faces += 1;
            }
            keys.push(key);
        }
        sides.sort_unstable();
        let mut i = 0;
        while i < sides.len() {
            let mut j = i + 1;
            while j < sides.len() && sides[j] == sides[i] {
                j += 1;
            }
            report.edges += 1;
            match j - i {
                1 => report.boundary_edges += 1,
                2 => {}
                _ => report.non_manifold_edges += 1,
            }
            i = j;
        }

        keys.sort_unstable();
        report.duplicate_faces = keys.windows(2).filter(|w| w[0] == w[1]).count();

        report.unreferenced_vertices = referenced.iter().filter(|&&r| !r).count();
        report.components = (0..vertex_count)
            .filter(|&v| referenced[v] && dsu.find(v) == v)
            .count();
        report
    }
}

/// Union-find over vertex indices, with path halving.
pub(crate) struct DisjointSets {
    parent: Vec<u32>,
}

impl DisjointSets {
    pub(crate) fn new(n: usize) -> Self {
        DisjointSets {
            parent: (0..n as u32).collect(),
        }
    }

    pub(crate) fn find(&mut self, mut v: usize) -> usize {
        while self.parent[v] as usize != v {
            let grand = self.parent[self.parent[v] as usize];
            self.parent[v] = grand;
            v = grand as usize;
        }
        v
    }

    pub(crate) fn union(&mut self, a: usize, b: usize) {
        if a >= self.parent.len() || b >= self.parent.len() {
            return;
        }
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            // the smaller root wins, so the result does not depend on union order
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.parent[hi] = lo as u32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedron_is_closed() {
        let c = Connectivity::from_triangles(&[[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]]);
        let r = TopologyReport::compute(&c, 4);
        assert_eq!(r.edges, 6);
        assert_eq!(r.boundary_edges, 0);
        assert_eq!(r.non_manifold_edges, 0);
        assert_eq!(r.components, 1);
        assert_eq!(r.triangles, 4);
    }

    #[test]
    fn awkward_mesh_is_counted() {
        // a fin of three triangles on edge (0,1), a separate quad, a degenerate and a
        // duplicate face, and vertex 9 in no face
        let c = Connectivity::from_polygons(&[
            vec![0u32, 1, 2],
            vec![1, 0, 3],
            vec![0, 1, 4],
            vec![5, 6, 7, 8],
            vec![5, 5, 6],
            vec![2, 0, 1],
        ]);
        let r = TopologyReport::compute(&c, 10);
        assert_eq!(r.faces, 6);
        assert_eq!(r.triangles, 7);
        assert_eq!(r.polygons, 1);
        // 01 has four sides; 56 has the quad's side and two of the degenerate face's
        assert_eq!(r.non_manifold_edges, 2);
        assert_eq!(r.components, 2);
        assert_eq!(r.unreferenced_vertices, 1);
        assert_eq!(r.degenerate_faces, 1);
        assert_eq!(r.duplicate_faces, 1);
        // edges: 01 12 20 03 13 04 14 56 67 78 85 = 11
        assert_eq!(r.edges, 11);
        // boundary: 03 13 04 14 67 78 85
        assert_eq!(r.boundary_edges, 7);
    }
}
