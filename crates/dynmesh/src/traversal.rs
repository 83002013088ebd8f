//! Breadth-first region growing over the connectivity (paper section 2; spec
//! `spec/README.md`, section "Traversal").
//!
//! The traversal depends on the connectivity only, so it is computed once per sequence
//! and reused for every frame, by the encoder and the decoder alike. It yields the order
//! in which vertices are coded and, for each, its prediction [`Stencil`].
//!
//! Algorithm, over the fan triangulation of the faces with degenerate triangles (a
//! repeated index) removed:
//! 1. Seeds: scan the triangles in index order; the first triangle not yet in a region
//!    seeds a new region. Its vertices, in the triangle's corner order, are coded on
//!    the spot when not coded yet, with a seed stencil ([`Stencil::Start`],
//!    [`Stencil::Edge`] or [`Stencil::Pair`], from the vertices of that triangle coded
//!    before). Its three edges are pushed on a FIFO, in corner order.
//! 2. Growing: pop an edge `(a, b)` with its inner triangle `(a, b, c)` (the region
//!    triangle that pushed it). Every triangle on that edge that is not in a region yet
//!    (in increasing triangle index; more than one on a non-manifold edge) joins the
//!    region; its third vertex `v`, when not coded yet, is coded with the gate stencil
//!    [`Stencil::Gate`]`{ a, b, c }`; its two other edges are pushed.
//! 3. When the FIFO is empty, go back to 1. One region therefore covers one
//!    edge-connected component; components that only touch at a vertex are separate
//!    regions and the shared vertex is coded in the first.
//! 4. Vertices in no (non-degenerate) triangle are coded last, in index order, with
//!    [`Stencil::Start`].
//!
//! With every vertex goes the list of its neighbours (over triangle edges) that were
//! coded before it: the support of the averaging predictors.
//!

use crate::predict::MAX_ROTATION_SUPPORT;
use crate::sequence::Connectivity;

/// How one vertex is predicted: which already coded vertices it may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stencil {
    /// No coded vertex to predict from: the first vertex of a region, or a vertex in no
    /// triangle.
    Start,
    /// One coded vertex `a` of the seed triangle.
    Edge {
        /// The coded vertex.
        a: u32,
    },
    /// Two coded vertices `a`, `b` of the seed triangle, with no triangle around them yet.
    Pair {
        /// First coded vertex.
        a: u32,
        /// Second coded vertex.
        b: u32,
    },
    /// Reached through the gate edge `(a, b)` of the region triangle `(a, b, c)`.
    Gate {
        /// Gate edge, first vertex (v').
        a: u32,
        /// Gate edge, second vertex (v'').
        b: u32,
        /// The vertex opposite the gate in the supporting triangle (v''').
        c: u32,
    },
}

/// The coding order of a connectivity and each vertex's prediction support.
#[derive(Clone, Debug)]
pub struct Traversal {
    order: Vec<u32>,
    stencils: Vec<Stencil>,
    /// `neighbour_starts[i]..neighbour_starts[i + 1]` indexes `neighbours` for the i-th
    /// coded vertex.
    neighbour_starts: Vec<u32>,
    neighbours: Vec<u32>,
    regions: usize,
    /// The non-degenerate triangles the traversal walked, in its order of them (spec
    /// section 5): what [`Traversal::parallelograms`] are built from.
    triangles: Vec<[u32; 3]>,
    /// The rotation supports (`mvrot`), built on first use.
    rotation: std::sync::OnceLock<RotationSupport>,
    /// The parallelograms (`multi-parallelogram`), built on first use.
    parallelograms: std::sync::OnceLock<Parallelograms>,
}

impl Traversal {
    /// Computes the traversal of `connectivity` over `vertex_count` vertices, in time
    /// linear in the number of corners.
    ///
    /// The faces must have been validated (indices below `vertex_count`).
    pub fn new(connectivity: &Connectivity, vertex_count: usize) -> Traversal {
        // the fan triangulation without degenerate triangles, in one pass
        let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(connectivity.triangle_count());
        for f in connectivity.faces() {
            if let Some((&f0, rest)) = f.split_first() {
                for w in rest.windows(2) {
                    let t = [f0, w[0], w[1]];
                    if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                        triangles.push(t);
                    }
                }
            }
        }
        let corners = Corners::new(&triangles, vertex_count);
        let adjacency = Adjacency::new(&corners);

        let mut t = Traversal::empty(vertex_count);
        // every edge gives its later coded end one coded neighbour: the list is
        // written in place (`Traversal::code`), with room for one whole neighbour list
        // past its final length
        t.neighbours = vec![0; adjacency.entries / 2 + adjacency.longest];
        let mut len = 0;
        let mut coded = vec![false; vertex_count];
        let mut in_region = vec![false; triangles.len()];
        // FIFO of half-edges `3 t + k`: side k of triangle t, the edge (corner k,
        // corner k + 1); consumed from `head`, emptied with each region
        let mut fifo: Vec<u32> = Vec::new();
        // the triangles on the edge being grown over
        let mut hits: Vec<u64> = Vec::new();

        for seed in 0..triangles.len() {
            if in_region[seed] {
                continue;
            }
            t.regions += 1;
            in_region[seed] = true;
            let tri = triangles[seed];
            for k in 0..3 {
                let v = tri[k];
                if coded[v as usize] {
                    continue;
                }
                let mut before = [0u32; 2];
                let mut m = 0;
                for &u in &tri[..k] {
                    if coded[u as usize] {
                        before[m] = u;
                        m += 1;
                    }
                }
                let stencil = match m {
                    0 => Stencil::Start,
                    1 => Stencil::Edge { a: before[0] },
                    _ => Stencil::Pair {
                        a: before[0],
                        b: before[1],
                    },
                };
                t.code(v, stencil, &adjacency, &mut coded, &mut len);
            }
            fifo.clear();
            let s3 = 3 * seed as u32;
            fifo.extend([s3, s3 + 1, s3 + 2]);
            let mut head = 0;
            while let Some(&h) = fifo.get(head) {
                head += 1;
                let (inner, side) = ((h / 3) as usize, (h % 3) as usize);
                let it = triangles[inner];
                let a = it[side];
                let b = it[NEXT[side]];
                let c = it[PREV[side]];
                // the triangles on edge (a, b), in increasing index: those around the
                // end with fewer triangles (a on a tie) that hold the other end;
                // collected without a branch per candidate
                let (ra, rb) = (corners.range(a), corners.range(b));
                let (short, other) = if rb.len() < ra.len() {
                    (rb, a)
                } else {
                    (ra, b)
                };
                if hits.len() < short.len() {
                    hits.resize(short.len(), 0);
                }
                // each hit as `2 * corner id + 1` when `other` is the corner after it
                let mut m = 0;
                for &[n, p, cc] in &corners.list[short] {
                    hits[m] = 2 * u64::from(cc) + u64::from(n == other);
                    m += usize::from((n == other) | (p == other));
                }
                for &hit in &hits[..m] {
                    let (cc, on_next) = ((hit / 2) as u32, hit % 2 == 1);
                    let next = (cc / 3) as usize;
                    if in_region[next] {
                        continue;
                    }
                    in_region[next] = true;
                    // the apex is the corner that is neither end of the edge
                    let k = (cc % 3) as usize;
                    let apex = if on_next { PREV[k] } else { NEXT[k] };
                    let v = triangles[next][apex];
                    if !coded[v as usize] {
                        t.code(
                            v,
                            Stencil::Gate { a, b, c },
                            &adjacency,
                            &mut coded,
                            &mut len,
                        );
                    }
                    // the two sides that touch the apex, in corner order
                    let n3 = 3 * next as u32;
                    fifo.push(n3 + PREV[apex] as u32);
                    fifo.push(n3 + apex as u32);
                }
            }
        }
        for v in 0..vertex_count {
            if !coded[v] {
                t.code(v as u32, Stencil::Start, &adjacency, &mut coded, &mut len);
            }
        }
        t.neighbours.truncate(len);
        t.triangles = triangles;
        t
    }

    /// No vertex coded yet, room for `vertex_count`.
    fn empty(vertex_count: usize) -> Traversal {
        let mut neighbour_starts = Vec::with_capacity(vertex_count + 1);
        neighbour_starts.push(0);
        Traversal {
            order: Vec::with_capacity(vertex_count),
            stencils: Vec::with_capacity(vertex_count),
            neighbour_starts,
            neighbours: Vec::new(),
            regions: 0,
            triangles: Vec::new(),
            rotation: std::sync::OnceLock::new(),
            parallelograms: std::sync::OnceLock::new(),
        }
    }

    /// Codes `v` next: its coded neighbours are written at `*len` of `self.neighbours`
    /// (the coded ones of its neighbours, in increasing index, kept without a branch
    /// per neighbour: each is written, and the length advances when it is coded).
    fn code(
        &mut self,
        v: u32,
        stencil: Stencil,
        adjacency: &Adjacency,
        coded: &mut [bool],
        len: &mut usize,
    ) {
        let all = adjacency.neighbours(v);
        let end = *len + all.len();
        if self.neighbours.len() < end {
            // (not with the room `Traversal::new` leaves)
            self.neighbours.resize(end, 0);
        }
        let out = &mut self.neighbours[*len..end];
        let mut m = 0;
        for &n in all {
            out[m] = n;
            m += usize::from(coded[n as usize]);
        }
        *len += m;
        coded[v as usize] = true;
        self.order.push(v);
        self.stencils.push(stencil);
        self.neighbour_starts.push(*len as u32);
    }

    /// Vertices in coding order; every vertex appears exactly once.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// The stencil of the i-th coded vertex.
    pub fn stencils(&self) -> &[Stencil] {
        &self.stencils
    }

    /// The neighbours of the i-th coded vertex that were coded before it.
    pub fn coded_neighbours(&self, i: usize) -> &[u32] {
        &self.neighbours[self.neighbour_starts[i] as usize..self.neighbour_starts[i + 1] as usize]
    }

    /// The vertices in coding order with their coded neighbours and their three values
    /// of `values` (coding order, x y z per vertex: a frame's residuals).
    pub fn with_values<'a>(
        &'a self,
        values: &'a [i32],
    ) -> impl Iterator<Item = (u32, &'a [u32], &'a [i32])> + 'a {
        self.order
            .iter()
            .zip(values.chunks_exact(3))
            .enumerate()
            .map(|(i, (&v, r))| (v, self.coded_neighbours(i), r))
    }

    /// The rotation support of the i-th coded vertex (spec section 5.1): its coded
    /// neighbours in [`Traversal::coded_neighbours`] order, then, while there are fewer
    /// than [`MAX_ROTATION_SUPPORT`], the other vertices coded before it that share an
    /// edge with one of its coded neighbours, the latest coded first; at most
    /// [`MAX_ROTATION_SUPPORT`] in all. Built for every vertex on the first call (time
    /// linear in the corners: each neighbour contributes at most 2 ×
    /// [`MAX_ROTATION_SUPPORT`] candidates, found by a binary search).
    pub fn rotation_support(&self, i: usize) -> &[u32] {
        let r = self.rotation.get_or_init(|| RotationSupport::new(self));
        &r.list[r.starts[i] as usize..r.starts[i + 1] as usize]
    }

    /// The parallelograms of the i-th coded vertex (spec section 5.2), for
    /// `multi-parallelogram`: empty unless its stencil is a gate; otherwise, for every
    /// triangle `(v, x, y)` around it (in the traversal's order of the triangles, `x`
    /// and `y` the corners after `v`'s) whose `x` and `y` were coded before it, and
    /// whose edge `(x, y)` lies on exactly one other triangle, `(x, y, z)` with `z`
    /// coded before it: `[x, y, z]`. Built for every vertex on the first call, in time
    /// linear in the corners.
    pub fn parallelograms(&self, i: usize) -> &[[u32; 3]] {
        let p = self
            .parallelograms
            .get_or_init(|| Parallelograms::new(self));
        match (p.starts.get(i), p.starts.get(i + 1)) {
            (Some(&s), Some(&e)) => &p.list[s as usize..e as usize],
            _ => &[],
        }
    }

    /// Number of regions grown (edge-connected components of the triangles).
    pub fn regions(&self) -> usize {
        self.regions
    }
}

/// `starts[v]..starts[v + 1]`: where vertex `v`'s corners go in a list of the
/// triangles around each vertex (prefix sums of the corner counts).
pub(crate) fn corner_starts(triangles: &[[u32; 3]], vertex_count: usize) -> Vec<u32> {
    let mut starts = vec![0u32; vertex_count + 1];
    for t in triangles {
        for &v in t {
            starts[v as usize + 1] += 1;
        }
    }
    for v in 0..vertex_count {
        starts[v + 1] += starts[v];
    }
    starts
}

/// Every coding position's rotation support, as one CSR list.
#[derive(Clone, Debug, Default)]
struct RotationSupport {
    starts: Vec<u32>,
    list: Vec<u32>,
}

impl RotationSupport {
    fn new(t: &Traversal) -> Self {
        const K: usize = MAX_ROTATION_SUPPORT;
        let n = t.order.len();
        let mut rank = vec![0u32; n];
        for (i, &v) in t.order.iter().enumerate() {
            rank[v as usize] = i as u32;
        }
        // for each position j, its neighbours coded later, as positions (ascending, as
        // filled), and its neighbours coded earlier, the latest K by position
        let mut later_starts = vec![0u32; n + 1];
        for i in 0..n {
            for &u in t.coded_neighbours(i) {
                later_starts[rank[u as usize] as usize + 1] += 1;
            }
        }
        for j in 0..n {
            later_starts[j + 1] += later_starts[j];
        }
        let mut fill = later_starts.clone();
        let mut later = vec![0u32; later_starts[n] as usize];
        let mut earlier_starts = Vec::with_capacity(n + 1);
        earlier_starts.push(0u32);
        let mut earlier: Vec<u32> = Vec::new();
        let mut scratch: Vec<u32> = Vec::new();
        for i in 0..n {
            for &u in t.coded_neighbours(i) {
                let j = rank[u as usize] as usize;
                later[fill[j] as usize] = i as u32;
                fill[j] += 1;
            }
            scratch.clear();
            scratch.extend(t.coded_neighbours(i).iter().map(|&u| rank[u as usize]));
            scratch.sort_unstable_by(|a, b| b.cmp(a));
            earlier.extend(scratch.iter().take(K));
            earlier_starts.push(earlier.len() as u32);
        }

        let mut starts = Vec::with_capacity(n + 1);
        starts.push(0u32);
        let mut list: Vec<u32> = Vec::with_capacity(n * 8);
        // seen[p] == i + 1: position p is already a candidate (or a neighbour) of i
        let mut seen = vec![0u32; n];
        let mut candidates: Vec<u32> = Vec::new();
        for i in 0..n {
            let nb = t.coded_neighbours(i);
            list.extend(nb.iter().take(K));
            if nb.len() < K {
                let stamp = i as u32 + 1;
                for &u in nb {
                    seen[rank[u as usize] as usize] = stamp;
                }
                // K from each list (the earlier ones hold at most K), so that the top
                // `K - nb.len()` of their union, after dropping the neighbours
                // themselves, is among them
                candidates.clear();
                for &u in nb {
                    let j = rank[u as usize] as usize;
                    let e = &earlier[earlier_starts[j] as usize..earlier_starts[j + 1] as usize];
                    let l = &later[later_starts[j] as usize..later_starts[j + 1] as usize];
                    let below = l.partition_point(|&p| (p as usize) < i);
                    for &p in e.iter().chain(l[..below].iter().rev().take(K)) {
                        if seen[p as usize] != stamp {
                            seen[p as usize] = stamp;
                            candidates.push(p);
                        }
                    }
                }
                candidates.sort_unstable_by(|a, b| b.cmp(a));
                list.extend(
                    candidates
                        .iter()
                        .take(K - nb.len())
                        .map(|&p| t.order[p as usize]),
                );
            }
            starts.push(list.len() as u32);
        }
        RotationSupport { starts, list }
    }
}

/// Every coding position's parallelograms ([`Traversal::parallelograms`]), as one CSR
/// list.
#[derive(Clone, Debug, Default)]
struct Parallelograms {
    starts: Vec<u32>,
    list: Vec<[u32; 3]>,
}

impl Parallelograms {
    fn new(t: &Traversal) -> Self {
        let n = t.order.len();
        let mut rank = vec![u32::MAX; n];
        for (i, &v) in t.order.iter().enumerate() {
            if let Some(r) = rank.get_mut(v as usize) {
                *r = i as u32;
            }
        }
        let coded_before =
            |u: u32, i: usize| rank.get(u as usize).is_some_and(|&r| (r as usize) < i);
        let corners = Corners::new(&t.triangles, n);
        // across[3 t + s]: the other triangle on side s of triangle t, when its edge
        // lies on exactly two. Each edge is met once, from its lower end's triangles
        // (two sides of each hold that end), and grouped by its upper end with a stamp:
        // linear time, however many triangles an edge holds
        let mut across = vec![u32::MAX; t.triangles.len() * 3];
        // per upper end: the lower end whose edges were last grouped (+1), the count,
        // and the first two sides found
        let mut stamp = vec![0u32; n];
        let mut found = vec![(0u32, 0usize, 0usize); n];
        let mut touched: Vec<u32> = Vec::new();
        for a in 0..n as u32 {
            touched.clear();
            for &[_, _, c] in corners.around(a) {
                let ti = c / 3;
                let tri = t.triangles[ti as usize];
                for side in 0..3 {
                    let (p, q) = (tri[side], tri[(side + 1) % 3]);
                    let b = if p == a {
                        q
                    } else if q == a {
                        p
                    } else {
                        continue;
                    };
                    if b < a {
                        continue;
                    }
                    let id = 3 * ti as usize + side;
                    let (Some(st), Some(f)) =
                        (stamp.get_mut(b as usize), found.get_mut(b as usize))
                    else {
                        continue;
                    };
                    if *st != a + 1 {
                        *st = a + 1;
                        *f = (1, id, 0);
                        touched.push(b);
                    } else {
                        f.0 += 1;
                        if f.0 == 2 {
                            f.2 = id;
                        }
                    }
                }
            }
            for &b in &touched {
                if let Some(&(2, p, q)) = found.get(b as usize) {
                    // (triangle indexes are u32, as everywhere in the traversal)
                    across[p] = (q / 3) as u32;
                    across[q] = (p / 3) as u32;
                }
            }
        }
        let mut starts = Vec::with_capacity(n + 1);
        starts.push(0u32);
        let mut list = Vec::with_capacity(n * 2);
        for (i, (&v, stencil)) in t.order.iter().zip(&t.stencils).enumerate() {
            if matches!(stencil, Stencil::Gate { .. }) {
                for &[_, _, c] in corners.around(v) {
                    let (ti, k) = ((c / 3) as usize, (c % 3) as usize);
                    let tri = t.triangles[ti];
                    let (x, y) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                    if !(coded_before(x, i) && coded_before(y, i)) {
                        continue;
                    }
                    // the side opposite v is side k + 1
                    let Some(&other) = across.get(3 * ti + (k + 1) % 3) else {
                        continue;
                    };
                    let Some(ot) = t.triangles.get(other as usize) else {
                        continue;
                    };
                    let Some(z) = ot.iter().copied().find(|&u| u != x && u != y) else {
                        continue;
                    };
                    if coded_before(z, i) {
                        list.push([x, y, z]);
                    }
                }
            }
            starts.push(list.len() as u32);
        }
        Parallelograms { starts, list }
    }
}

/// `(k + 1) % 3` and `(k + 2) % 3`.
const NEXT: [usize; 3] = [1, 2, 0];
const PREV: [usize; 3] = [2, 0, 1];

/// The corners around each vertex, in increasing triangle index: a CSR list built in
/// one pass, each entry the corner's id `3 t + k` (corner k of triangle t) and the
/// vertices of the two corners after it (`(k + 1) % 3`, then `(k + 2) % 3`), so that
/// scanning a vertex's corners for an edge or its neighbours reads no triangle.
struct Corners {
    starts: Vec<u32>,
    /// `[next vertex, previous vertex, corner id]` of each entry
    list: Vec<[u32; 3]>,
}

impl Corners {
    fn new(triangles: &[[u32; 3]], vertex_count: usize) -> Self {
        let starts = corner_starts(triangles, vertex_count);
        let mut fill = starts.clone();
        let len = starts[vertex_count] as usize;
        let mut list = vec![[0u32; 3]; len];
        for (i, t) in triangles.iter().enumerate() {
            let c = 3 * i as u32;
            for (k, entry) in [[t[1], t[2], c], [t[2], t[0], c + 1], [t[0], t[1], c + 2]]
                .into_iter()
                .enumerate()
            {
                let slot = &mut fill[t[k] as usize];
                list[*slot as usize] = entry;
                *slot += 1;
            }
        }
        Corners { starts, list }
    }

    /// Where the corners of `v` are.
    #[inline]
    fn range(&self, v: u32) -> std::ops::Range<usize> {
        self.starts[v as usize] as usize..self.starts[v as usize + 1] as usize
    }

    /// The entries of `v`.
    #[inline]
    fn around(&self, v: u32) -> &[[u32; 3]] {
        &self.list[self.range(v)]
    }
}

/// Vertex neighbours over triangle edges, sorted and without repeats.
///
/// Built without sorting: vertices `u` are visited in increasing index and `u` is
/// appended to the list of each of its neighbours, so every list fills in increasing
/// order; a repeat of `u` (an edge on two triangles) can only follow `u` itself, and
/// overwrites it. Vertex `v`'s list lives at `2 * corner_starts[v]..end[v]` (a vertex
/// of `d` corners has at most `2 d` neighbours).
struct Adjacency {
    starts: Vec<u32>,
    end: Vec<u32>,
    list: Vec<u32>,
    /// Neighbours in all lists.
    entries: usize,
    /// The longest list.
    longest: usize,
}

impl Adjacency {
    fn new(corners: &Corners) -> Self {
        let vertex_count = corners.starts.len() - 1;
        let starts: Vec<u32> = corners.starts.iter().map(|&s| 2 * s).collect();
        let mut end = starts.clone();
        let mut list = vec![0u32; 2 * corners.list.len()];
        // the vertex last appended to each list
        let mut last = vec![u32::MAX; vertex_count];
        for u in 0..vertex_count as u32 {
            for &[n, p, _] in corners.around(u) {
                for w in [n, p] {
                    let w = w as usize;
                    let repeat = u32::from(last[w] == u);
                    let e = end[w] - repeat;
                    list[e as usize] = u;
                    end[w] = e + 1;
                    last[w] = u;
                }
            }
        }
        let (mut entries, mut longest) = (0, 0);
        for (&s, &e) in starts.iter().zip(&end).take(vertex_count) {
            let n = (e - s) as usize;
            entries += n;
            longest = longest.max(n);
        }
        Adjacency {
            starts,
            end,
            list,
            entries,
            longest,
        }
    }

    #[inline]
    fn neighbours(&self, v: u32) -> &[u32] {
        &self.list[self.starts[v as usize] as usize..self.end[v as usize] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_permutation(t: &Traversal, n: usize) {
        let mut seen = vec![false; n];
        for &v in t.order() {
            assert!(!seen[v as usize], "vertex {v} visited twice");
            seen[v as usize] = true;
        }
        assert!(seen.iter().all(|&s| s), "a vertex was not visited");
        assert_eq!(t.stencils().len(), n);
    }

    fn check_stencils_use_coded_vertices(t: &Traversal, n: usize) {
        let mut pos = vec![usize::MAX; n];
        for (i, &v) in t.order().iter().enumerate() {
            pos[v as usize] = i;
        }
        for (i, s) in t.stencils().iter().enumerate() {
            let refs: Vec<u32> = match *s {
                Stencil::Start => vec![],
                Stencil::Edge { a } => vec![a],
                Stencil::Pair { a, b } => vec![a, b],
                Stencil::Gate { a, b, c } => vec![a, b, c],
            };
            for r in refs.iter().chain(t.coded_neighbours(i)) {
                assert!(pos[*r as usize] < i, "stencil of step {i} uses uncoded {r}");
            }
        }
    }

    #[test]
    fn grid_is_grown_from_one_seed() {
        // 3x3 vertex grid, 8 triangles
        let mut tris = Vec::new();
        for y in 0..2u32 {
            for x in 0..2u32 {
                let v = y * 3 + x;
                tris.push([v, v + 1, v + 4]);
                tris.push([v, v + 4, v + 3]);
            }
        }
        let c = Connectivity::from_triangles(&tris);
        let t = Traversal::new(&c, 9);
        check_permutation(&t, 9);
        check_stencils_use_coded_vertices(&t, 9);
        assert_eq!(t.regions(), 1);
        assert_eq!(&t.order()[..3], &[0, 1, 4]);
        assert_eq!(t.stencils()[0], Stencil::Start);
        assert_eq!(t.stencils()[1], Stencil::Edge { a: 0 });
        assert_eq!(t.stencils()[2], Stencil::Pair { a: 0, b: 1 });
        assert!(t.stencils()[3..]
            .iter()
            .all(|s| matches!(s, Stencil::Gate { .. })));
    }

    /// A fin (non-manifold edge 0-1), two components touching at vertex 2, a degenerate
    /// triangle, a duplicate, a quad, and vertices 11, 12 in no face.
    fn awkward() -> Connectivity {
        Connectivity::from_polygons(&[
            vec![0u32, 1, 2],
            vec![1, 0, 3],
            vec![0, 1, 4],
            vec![2, 5, 6],
            vec![7, 7, 8],
            vec![0, 1, 2],
            vec![6, 5, 9, 10],
        ])
    }

    #[test]
    fn awkward_connectivity_visits_every_vertex_once() {
        let c = awkward();
        let t = Traversal::new(&c, 13);
        check_permutation(&t, 13);
        check_stencils_use_coded_vertices(&t, 13);
        assert_eq!(t.regions(), 2);
        let last: Vec<u32> = t.order()[t.order().len() - 4..].to_vec();
        assert_eq!(last, vec![7, 8, 11, 12]);
    }

    /// The rotation support as spec section 5.1 defines it, by brute force.
    fn support_by_definition(t: &Traversal, i: usize) -> Vec<u32> {
        let n = t.order().len();
        let mut pos = vec![0usize; n];
        for (k, &v) in t.order().iter().enumerate() {
            pos[v as usize] = k;
        }
        let adjacent = |u: u32, w: u32| {
            t.coded_neighbours(pos[u as usize]).contains(&w)
                || t.coded_neighbours(pos[w as usize]).contains(&u)
        };
        let nb = t.coded_neighbours(i);
        let mut s: Vec<u32> = nb.iter().copied().take(MAX_ROTATION_SUPPORT).collect();
        for p in (0..i).rev() {
            if s.len() >= MAX_ROTATION_SUPPORT {
                break;
            }
            let w = t.order()[p];
            if !nb.contains(&w) && nb.iter().any(|&u| adjacent(u, w)) {
                s.push(w);
            }
        }
        s
    }

    fn check_supports(t: &Traversal) {
        for i in 0..t.order().len() {
            assert_eq!(
                t.rotation_support(i),
                support_by_definition(t, i).as_slice(),
                "position {i}"
            );
        }
    }

    /// A 7 × 6 vertex grid's triangles, two a cell.
    fn grid_7x6() -> Vec<[u32; 3]> {
        let mut tris = Vec::new();
        for y in 0..5u32 {
            for x in 0..6u32 {
                let v = y * 7 + x;
                tris.push([v, v + 1, v + 8]);
                tris.push([v, v + 8, v + 7]);
            }
        }
        tris
    }

    #[test]
    fn rotation_supports_follow_their_definition() {
        let tris = grid_7x6();
        let grid = Traversal::new(&Connectivity::from_triangles(&tris), 42);
        check_supports(&grid);
        // an interior vertex late in the order has a full support of coded vertices
        let i = 30;
        let s = grid.rotation_support(i);
        assert!(s.len() > grid.coded_neighbours(i).len(), "{s:?}");
        check_supports(&Traversal::new(&awkward(), 13));
        // a fan of 40 triangles around vertex 0: high valence, caps at 16
        let fan: Vec<[u32; 3]> = (1..=40u32).map(|k| [0, k, k % 40 + 1]).collect();
        let t = Traversal::new(&Connectivity::from_triangles(&fan), 41);
        check_supports(&t);
        assert!((0..41).all(|i| t.rotation_support(i).len() <= MAX_ROTATION_SUPPORT));
        assert!((0..41).any(|i| t.rotation_support(i).len() == MAX_ROTATION_SUPPORT));
    }

    /// [`Traversal::parallelograms`] as its documentation defines them, over the
    /// triangles `tris` in the traversal's order, searched by brute force.
    fn parallelograms_by_definition(t: &Traversal, tris: &[[u32; 3]], i: usize) -> Vec<[u32; 3]> {
        let tris: Vec<[u32; 3]> = tris
            .iter()
            .copied()
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        let before = |u: u32| t.order()[..i].contains(&u);
        let v = t.order()[i];
        let mut out = Vec::new();
        if !matches!(t.stencils()[i], Stencil::Gate { .. }) {
            return out;
        }
        for (k, tri) in tris.iter().enumerate() {
            let Some(c) = tri.iter().position(|&u| u == v) else {
                continue;
            };
            let (x, y) = (tri[(c + 1) % 3], tri[(c + 2) % 3]);
            if !(before(x) && before(y)) {
                continue;
            }
            let others: Vec<&[u32; 3]> = tris
                .iter()
                .enumerate()
                .filter(|&(j, o)| j != k && o.contains(&x) && o.contains(&y))
                .map(|(_, o)| o)
                .collect();
            if let [o] = others.as_slice() {
                let z = o.iter().copied().find(|&u| u != x && u != y).unwrap();
                if before(z) {
                    out.push([x, y, z]);
                }
            }
        }
        out
    }

    fn check_parallelograms(t: &Traversal, tris: &[[u32; 3]]) {
        for i in 0..t.order().len() {
            assert_eq!(
                t.parallelograms(i),
                parallelograms_by_definition(t, tris, i).as_slice(),
                "position {i}"
            );
        }
        assert!(t.parallelograms(t.order().len()).is_empty());
    }

    #[test]
    fn parallelograms_follow_their_definition() {
        let tris = grid_7x6();
        let grid = Traversal::new(&Connectivity::from_triangles(&tris), 42);
        check_parallelograms(&grid, &tris);
        // inside the grid a vertex has more than the gate's parallelogram
        assert!((0..42).any(|i| grid.parallelograms(i).len() >= 2));
        // holes, a non-manifold edge, a duplicate triangle, a polygon, two regions
        let awkward = awkward();
        check_parallelograms(&Traversal::new(&awkward, 13), &awkward.triangles());
    }

    #[test]
    fn parallelograms_of_a_huge_book_are_built_in_linear_time() {
        // 100,000 triangles on one edge (0, 1), after as many triangles around each of
        // its ends that do not hold it: a construction that searched the edge's
        // triangles for every apex would visit 10^10 of them
        let n = 100_000u32;
        let mut tris: Vec<[u32; 3]> = (0..n).map(|k| [0, 2 + n + k, 2 + 2 * n + k]).collect();
        tris.extend((0..n).map(|k| [1, 2 + 3 * n + k, 2 + 4 * n + k]));
        tris.extend((0..n).map(|k| [0, 1, 2 + k]));
        // and a manifold strip along the book, so that its apexes have parallelograms
        tris.extend((0..n - 1).map(|k| [2 + k, 1, 2 + k + 1]));
        let v = 2 + 5 * n as usize;
        let t = Traversal::new(&Connectivity::from_triangles(&tris), v);
        let total: usize = (0..v).map(|i| t.parallelograms(i).len()).sum();
        assert!(total > 0);
        // spot checks against the definition
        for i in [5usize, v / 2, v - 1] {
            assert_eq!(
                t.parallelograms(i),
                parallelograms_by_definition(&t, &tris, i).as_slice(),
                "{i}"
            );
        }
    }

    #[test]
    fn rotation_supports_of_a_huge_fan_are_built_in_linear_time() {
        // every rim vertex is adjacent to the hub: a quadratic construction would
        // visit 10^10 pairs here
        let n = 100_000u32;
        let fan: Vec<[u32; 3]> = (1..=n).map(|k| [0, k, k % n + 1]).collect();
        let t = Traversal::new(&Connectivity::from_triangles(&fan), n as usize + 1);
        let last = t.order().len() - 1;
        assert!(t.rotation_support(last).len() <= MAX_ROTATION_SUPPORT);
        // spot checks against the definition (cheap for a vertex with 2-3 neighbours)
        let mut pos = vec![0usize; t.order().len()];
        for (k, &v) in t.order().iter().enumerate() {
            pos[v as usize] = k;
        }
        for i in [3usize, 1000, 50_000, last] {
            let nb = t.coded_neighbours(i);
            let s = t.rotation_support(i);
            assert_eq!(&s[..nb.len().min(16)], &nb[..nb.len().min(16)]);
            // the extras are coded before i, from the latest down
            let extra: Vec<usize> = s[nb.len().min(16)..]
                .iter()
                .map(|&w| pos[w as usize])
                .collect();
            assert!(extra.iter().all(|&p| p < i));
            assert!(extra.windows(2).all(|w| w[0] > w[1]), "{extra:?}");
        }
    }
}
