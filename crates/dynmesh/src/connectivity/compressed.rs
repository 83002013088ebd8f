//! The compressed `CONN` chunk (`conn_coding = 1`): a cut-border / Edgebreaker coder
//! (symbols C, R, L, E, S, M over an active boundary loop, range coded with adaptive
//! models whose contexts are degree-driven: whether the previous symbol was C, whether
//! the active loop has three nodes, and how many triangles the gate vertices have so
//! far), with a fallback list for the faces that are not part of an oriented
//! 2-manifold, and a separately coded order section that restores the input's vertex
//! and face order. `spec/README.md` section 4.2 is the normative description; this file
//! follows it step by step.
//!
//! Encoder outline ([`write()`]):
//! 1. Faces are split: a face joins the *manifold part* when it repeats no vertex and
//!    none of its fan triangles' directed edges is used by an earlier manifold face;
//!    every other face is a *fallback face*.
//! 2. Vertices are split into *wedges*: the corners of one vertex that are connected
//!    across shared edges (a non-manifold vertex has several wedges).
//! 3. Every boundary loop gets a dummy wedge and a fan of dummy triangles, which makes
//!    the manifold part closed.
//! 4. Each component is coded by the loop machine (`encode_component`).
//! 5. The decoder is run on the result; the encoder only returns streams that decode to
//!    exactly the intended connectivity.

use super::edge_table::EdgeTable;
use crate::entropy::{AdaptiveModel, RangeDecoder, RangeEncoder, MODEL_INIT_LIMIT};
use crate::error::DecodeError;
use crate::format::bytes::{unzigzag, zigzag, ByteReader, ByteWriter};
use crate::sequence::Connectivity;

const NONE: u32 = u32::MAX;

/// Loop-machine symbols.
const SYM_C: usize = 0;
const SYM_R: usize = 1;
const SYM_L: usize = 2;
const SYM_E: usize = 3;
const SYM_S: usize = 4;
const SYM_M: usize = 5;
const SYMBOLS: usize = 6;

/// Payload flag: the manifold part has polygons (diagonal bits are coded).
const FLAG_POLYGONS: u64 = 1;
/// Payload flag: the order section is empty and every value it
/// would hold is 0 (vertices in order of first slot, faces in decoding order, no
/// rotation).
const FLAG_CANONICAL: u64 = 2;
/// Payload flag: the order section holds the vertex map only; the faces are in
/// decoding order and start at their first slot (not with [`FLAG_CANONICAL`]).
const FLAG_VERTEX_ORDER: u64 = 4;

/// What the order section restores of the input's order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Order {
    /// The input's vertex order, face order and each face's first corner.
    #[default]
    Full,
    /// The input's vertex order; the faces in the coder's order, each from the corner
    /// the coder starts it at (what a point cache applied to the user's own mesh needs).
    Vertices,
    /// The coder's own vertex and face order: the order section is left out and the
    /// decoded vertices are renumbered.
    Free,
}

impl Order {
    /// Every level.
    pub const ALL: [Order; 3] = [Order::Full, Order::Vertices, Order::Free];

    /// The name used by the CLI and the Python bindings: `full`, `vertices`, `none`.
    pub fn name(self) -> &'static str {
        match self {
            Order::Full => "full",
            Order::Vertices => "vertices",
            Order::Free => "none",
        }
    }
}

impl std::fmt::Display for Order {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Order {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Order::ALL
            .into_iter()
            .find(|o| o.name() == s)
            .ok_or_else(|| format!("unknown order {s:?} (full, vertices or none)"))
    }
}

/// What the connectivity coder spent where.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ConnStats {
    /// Bytes of the order section (vertex map, face positions, rotations).
    pub order_bytes: usize,
    /// Faces coded by the fallback list.
    pub fallback_faces: usize,
    /// Dummy vertices (one per boundary loop of the manifold part).
    pub dummies: usize,
    /// Components of the manifold part.
    pub components: usize,
}

/// The encoder's output.
#[derive(Clone, Debug)]
pub struct Encoded {
    /// The `CONN` payload.
    pub payload: Vec<u8>,
    /// The connectivity it decodes to (the input's with [`Order::Full`]).
    pub connectivity: Connectivity,
    /// For every input vertex, its index in the decoded sequence (identity but with
    /// [`Order::Free`]).
    pub new_index: Vec<u32>,
    /// Accounting.
    pub stats: ConnStats,
}

// -------------------------------------------------------------------------------------
// adaptive Elias-gamma numbers

/// `u + 1` has bit length `b + 1`: the class `b` (0..=30) is an adaptive symbol, then
/// the `b` bits below the leading one are raw; class 31 is followed by 64 raw bits.
#[derive(Clone)]
struct Gamma {
    model: AdaptiveModel,
}

impl Gamma {
    fn new() -> Self {
        Gamma {
            model: AdaptiveModel::new(32),
        }
    }

    fn put(&mut self, enc: &mut RangeEncoder, u: u64) {
        let x = u.wrapping_add(1);
        let b = if x == 0 { 64 } else { 63 - x.leading_zeros() };
        if b < 31 {
            enc.encode_symbol(&mut self.model, b as usize);
            enc.encode_bits((x - (1 << b)) as u32, b);
        } else {
            enc.encode_symbol(&mut self.model, 31);
            enc.encode_bits((u >> 32) as u32, 32);
            enc.encode_bits(u as u32, 32);
        }
    }

    fn get(&mut self, dec: &mut RangeDecoder<'_>) -> u64 {
        let b = dec.decode_symbol(&mut self.model) as u32;
        if b < 31 {
            ((1u64 << b) | u64::from(dec.decode_bits(b))) - 1
        } else {
            let hi = u64::from(dec.decode_bits(32));
            (hi << 32) | u64::from(dec.decode_bits(32))
        }
    }
}

/// The models of the structure section.
struct Models {
    /// mixed count tables
    mix: Mix,
    /// offsets below [`OFFSET_ESCAPE`], and the escape
    offset_small: AdaptiveModel,
    dummy: [AdaptiveModel; 2],
    offset: Gamma,
    stack: Gamma,
    diagonal: Vec<AdaptiveModel>,
    size: Gamma,
    index: Gamma,
}

impl Models {
    fn new() -> Self {
        Models {
            mix: Mix::new(V2_FINE * V2_CONTEXTS, V2_CONTEXTS),
            offset_small: AdaptiveModel::new(OFFSET_ESCAPE + 1),
            dummy: [AdaptiveModel::new(2), AdaptiveModel::new(2)],
            offset: Gamma::new(),
            stack: Gamma::new(),
            diagonal: (0..9).map(|_| AdaptiveModel::new(2)).collect(),
            size: Gamma::new(),
            index: Gamma::new(),
        }
    }

    /// Codes a loop-machine symbol; `prev` is the component's previous symbol
    /// (`SYMBOLS` before its first) and `g` what the contexts look at.
    fn put_symbol(&mut self, enc: &mut RangeEncoder, prev: usize, g: Gate, sym: usize) {
        let (k, f) = v2_contexts(prev, g);
        let mut model = self.mix.model(f, k);
        enc.encode_symbol(&mut model, sym);
        self.mix.update(f, k, sym);
    }

    /// Decodes what [`put_symbol`](Self::put_symbol) coded (with the counts of
    /// [`Mix::model`], built without the model itself).
    fn get_symbol(&mut self, dec: &mut RangeDecoder<'_>, prev: usize, g: Gate) -> usize {
        let (k, f) = v2_contexts(prev, g);
        let (counts, total) = self.mix.counts(f, k);
        let sym = dec.decode_with_counts(&counts, total);
        self.mix.update(f, k, sym);
        sym
    }

    /// Codes an S or M offset: a symbol of `offset_small` for values below
    /// [`OFFSET_ESCAPE`], else the escape followed by a gamma number of the excess.
    fn put_offset(&mut self, enc: &mut RangeEncoder, v: u64) {
        if v < OFFSET_ESCAPE as u64 {
            enc.encode_symbol(&mut self.offset_small, v as usize);
        } else {
            enc.encode_symbol(&mut self.offset_small, OFFSET_ESCAPE);
            self.offset.put(enc, v - OFFSET_ESCAPE as u64);
        }
    }

    /// Decodes what [`put_offset`](Self::put_offset) coded.
    fn get_offset(&mut self, dec: &mut RangeDecoder<'_>) -> u64 {
        let v = dec.decode_symbol(&mut self.offset_small);
        if v < OFFSET_ESCAPE {
            v as u64
        } else {
            self.offset.get(dec).saturating_add(OFFSET_ESCAPE as u64)
        }
    }
}

/// What the symbol contexts of `conn_coding = 2` look at, at the gate `(p, q)`.
#[derive(Clone, Copy)]
struct Gate {
    /// triangles so far at the gate's first vertex (of node `p`)
    dx: u32,
    /// triangles so far at the gate's second vertex (of node `q = next(p)`)
    dy: u32,
    /// triangles so far at the vertex of `next(q)`
    dr: u32,
    /// triangles so far at the vertex of `prev(p)`
    dl: u32,
    /// the active loop has 3 nodes (0), 4 nodes (1) or more (2)
    len: usize,
}

impl Gate {
    fn new(deg: &[u32], vert: &[u32], next: &[u32], prev: &[u32], p: u32) -> Gate {
        let q = next[p as usize];
        let (r, o) = (next[q as usize], prev[p as usize]);
        let d = |n: u32| deg[vert[n as usize] as usize];
        Gate {
            dx: d(p),
            dy: d(q),
            dr: d(r),
            dl: d(o),
            len: if r == o {
                0
            } else if next[r as usize] == o {
                1
            } else {
                2
            },
        }
    }
}

/// Coarse symbol contexts of `conn_coding = 2`.
const V2_CONTEXTS: usize = 2 * 2 * 8 * 10;
/// Fine contexts per coarse context.
const V2_FINE: usize = 8 * 3 * 3;

/// The coarse and fine symbol contexts (spec 4.2.3).
fn v2_contexts(prev: usize, g: Gate) -> (usize, usize) {
    let not_c = usize::from(prev != SYM_C);
    let three = usize::from(g.len == 0);
    let dx = g.dx.min(7) as usize;
    let dy = g.dy.min(9) as usize;
    let k = ((not_c * 2 + three) * 8 + dx) * 10 + dy;
    let dr = g.dr.min(7) as usize;
    let dl = (g.dl.clamp(1, 3) - 1) as usize;
    (k, k * V2_FINE + (dl * 3 + g.len) * 8 + dr)
}

/// Offsets below this are one symbol of `conn_coding = 2`'s `offset_small` model.
const OFFSET_ESCAPE: usize = 15;

/// Adaptive counts of one symbol context of `conn_coding = 2`.
#[derive(Clone, Copy, Default)]
struct Counts {
    c: [u32; SYMBOLS],
    n: u32,
}

/// A context's counts are halved (rounding up) when their sum exceeds this.
const COUNT_LIMIT: u32 = 256;
/// Weight of a coarse count against the coarse table's floor of 1.
const COARSE_WEIGHT: u32 = 8;
/// Weight of the coarse distribution in the mix, in fine observations.
const COARSE_PRIOR: u32 = 16;

impl Counts {
    fn add(&mut self, sym: usize) {
        self.c[sym] += 1;
        self.n += 1;
        if self.n > COUNT_LIMIT {
            self.n = 0;
            for c in &mut self.c {
                *c = c.div_ceil(2);
                self.n += *c;
            }
        }
    }
}

/// The symbol statistics of `conn_coding = 2`: a coarse and a fine table of counts,
/// mixed into one frequency table per symbol.
struct Mix {
    fine: Vec<Counts>,
    coarse: Vec<Counts>,
}

impl Mix {
    fn new(fine: usize, coarse: usize) -> Self {
        Mix {
            fine: vec![Counts::default(); fine],
            coarse: vec![Counts::default(); coarse],
        }
    }

    /// The model of fine context `f` within coarse context `k` (spec 4.2.3): the
    /// coarse distribution `(8 c_k[s] + 1) / sum` in units of 1/4096 (rounded down),
    /// weighted as 16 observations, plus the fine counts.
    fn model(&self, f: usize, k: usize) -> AdaptiveModel {
        let (a, b) = (&self.fine[f], &self.coarse[k]);
        let tot: u64 = b.c.iter().map(|&c| u64::from(c * COARSE_WEIGHT + 1)).sum();
        let mut h = [0u32; SYMBOLS];
        for (s, h) in h.iter_mut().enumerate() {
            let q = (u64::from(b.c[s] * COARSE_WEIGHT + 1) * 4096 / tot) as u32;
            *h = a.c[s] * 4096 + COARSE_PRIOR * q;
        }
        AdaptiveModel::from_counts(&h)
    }

    /// The counts and total of [`model`](Self::model)`(f, k)`, computed the same way
    /// with two divisions instead of twelve (`Reciprocal`).
    #[inline]
    fn counts(&self, f: usize, k: usize) -> ([u32; SYMBOLS], u32) {
        let (a, b) = (&self.fine[f], &self.coarse[k]);
        // (every count is at most COUNT_LIMIT + 1, so the coarse weights are below
        // 2^12, their sum below 2^15, and the mixed counts below 2^21)
        let w = b.c.map(|c| u64::from(c * COARSE_WEIGHT + 1));
        let tot = Reciprocal::new(w.iter().sum());
        let mut h = [0u64; SYMBOLS];
        for s in 0..SYMBOLS {
            let q = tot.div(w[s] * 4096);
            h[s] = u64::from(a.c[s] * 4096) + u64::from(COARSE_PRIOR) * q;
        }
        // AdaptiveModel::from_counts
        let sum: u64 = h.iter().sum();
        let limit = u64::from(MODEL_INIT_LIMIT);
        let mut counts = [0u32; SYMBOLS];
        let mut total = 0;
        if sum > limit {
            let by = Reciprocal::new(sum);
            for (c, &h) in counts.iter_mut().zip(&h) {
                *c = (by.div(h * limit) as u32).max(1);
                total += *c;
            }
        } else {
            for (c, &h) in counts.iter_mut().zip(&h) {
                *c = (h as u32).max(1);
                total += *c;
            }
        }
        (counts, total)
    }

    fn update(&mut self, f: usize, k: usize, sym: usize) {
        self.fine[f].add(sym);
        self.coarse[k].add(sym);
    }
}

/// Division by a fixed `d >= 2` as a multiplication: `floor(x / d)` is the high word
/// of `x * m` with `m = ceil(2^64 / d)`, exactly, for every `x` with
/// `x * (m * d - 2^64) < 2^64` (then `x * m / 2^64 = x / d + delta` with
/// `0 <= delta < 1 / d`, which cannot reach the next integer). `m * d - 2^64 < d`, so
/// `x * d < 2^64` suffices: here `x < 2^36` and `d < 2^24`.
#[derive(Clone, Copy)]
struct Reciprocal {
    m: u64,
}

impl Reciprocal {
    #[inline]
    fn new(d: u64) -> Self {
        // (u64::MAX / d + 1 = ceil(2^64 / d) for every d >= 2; d = 1 gives 0 and is
        // never asked for)
        debug_assert!(d >= 2);
        Reciprocal {
            m: (u64::MAX / d.max(2)).wrapping_add(1),
        }
    }

    #[inline]
    fn div(self, x: u64) -> u64 {
        ((u128::from(x) * u128::from(self.m)) >> 64) as u64
    }
}

/// The rotation model of a triangle face whose corners (before rotation) have vertex
/// indices `v`: the first position of the smallest index (spec 4.2.7).
fn rotation_context(v: [u32; 3]) -> usize {
    (0..3).fold(0, |b, i| if v[i] < v[b] { i } else { b })
}

/// The models of the order section.
struct OrderModels {
    vertex: Gamma,
    position: Gamma,
    /// one model (`conn_coding = 1`: only the first is used) per position of the
    /// triangle's smallest vertex index
    rotation3: [AdaptiveModel; 3],
    rotation: Gamma,
}

impl OrderModels {
    fn new() -> Self {
        OrderModels {
            vertex: Gamma::new(),
            position: Gamma::new(),
            rotation3: [
                AdaptiveModel::new(3),
                AdaptiveModel::new(3),
                AdaptiveModel::new(3),
            ],
            rotation: Gamma::new(),
        }
    }
}

// -------------------------------------------------------------------------------------
// shared by encoder and decoder: the decoded triangles -> faces

/// Half-edge `h` of a triangle list: side `h % 3` of triangle `h / 3`.
fn he_next(h: u32) -> u32 {
    h - h % 3 + (h % 3 + 1) % 3
}

fn he_prev(h: u32) -> u32 {
    h - h % 3 + (h % 3 + 2) % 3
}

/// The (triangle, side, neighbour) triples whose diagonal bit is coded: for every
/// triangle `t` in order and side `s`, when the reversed side belongs to a real
/// triangle `u > t` (the first such side in the list when a stream repeats edges).
fn diagonal_sides(tris: &[[u32; 3]], real: &[bool]) -> Vec<(u32, u32)> {
    let first = EdgeTable::new(tris);
    let mut out = Vec::new();
    for (t, tri) in tris.iter().enumerate() {
        if !real[t] {
            continue;
        }
        for s in 0..3 {
            if let Some(e) = first.first(tri[(s + 1) % 3], tri[s]) {
                let g = first.half(e);
                let u = (g / 3) as usize;
                if u > t && real[u] {
                    out.push(((3 * t + s) as u32, u as u32));
                }
            }
        }
    }
    out
}

/// Groups the real triangles joined by set diagonal bits into faces and returns each
/// face's corner cycle (in slots), faces ordered by their first triangle, as one flat
/// face list (one buffer for all faces, not one per face). `None` when a group is not a
/// polygon with distinct corners.
fn faces_of_groups(
    tris: &[[u32; 3]],
    real: &[bool],
    joined: &[(u32, u32)],
) -> Option<Connectivity> {
    let n = tris.len();
    let mut out = Connectivity::with_capacity(n, 3 * n);
    if joined.is_empty() {
        // every real triangle is a face of its own
        for (tri, _) in tris.iter().zip(real).filter(|(_, &r)| r) {
            out.push_face(tri);
        }
        return Some(out);
    }
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut v: u32) -> u32 {
        while p[v as usize] != v {
            let g = p[p[v as usize] as usize];
            p[v as usize] = g;
            v = g;
        }
        v
    }
    for &(h, u) in joined {
        let a = find(&mut parent, h / 3);
        let b = find(&mut parent, u);
        if a != b {
            let (lo, hi) = (a.min(b), a.max(b));
            parent[hi as usize] = lo;
        }
    }
    // members of each group, in triangle order (a counting sort by group); the root is
    // the smallest member, so groups are numbered in the order of their first triangle
    let mut group_of = vec![NONE; n];
    let mut member_group = Vec::with_capacity(n);
    let mut sizes: Vec<usize> = Vec::new();
    for (t, &is_real) in real.iter().enumerate().take(n) {
        if !is_real {
            continue;
        }
        let r = find(&mut parent, t as u32) as usize;
        if group_of[r] == NONE {
            group_of[r] = sizes.len() as u32;
            sizes.push(0);
        }
        let g = group_of[r] as usize;
        sizes[g] += 1;
        member_group.push((t as u32, g));
    }
    let mut first = Vec::with_capacity(sizes.len() + 1);
    first.push(0usize);
    for &k in &sizes {
        first.push(first[first.len() - 1] + k);
    }
    let mut fill = first.clone();
    let mut members = vec![0u32; member_group.len()];
    for &(t, g) in &member_group {
        members[fill[g]] = t;
        fill[g] += 1;
    }
    // the directed sides of a group, sorted; its boundary sides (whose reverse is not
    // in the group), sorted by their first end; and the cycle they make (reused)
    let mut sides: Vec<(u32, u32)> = Vec::new();
    let mut succ: Vec<(u32, u32)> = Vec::new();
    let mut cycle: Vec<u32> = Vec::new();
    for g in 0..sizes.len() {
        let group = &members[first[g]..first[g + 1]];
        if let [t] = group {
            out.push_face(&tris[*t as usize]);
            continue;
        }
        sides.clear();
        for &t in group {
            let tri = tris[t as usize];
            for s in 0..3 {
                sides.push((tri[s], tri[(s + 1) % 3]));
            }
        }
        sides.sort_unstable();
        // every directed side at most once
        if sides.windows(2).any(|w| w[0] == w[1]) {
            return None;
        }
        succ.clear();
        succ.extend(
            sides
                .iter()
                .filter(|&&(a, b)| sides.binary_search(&(b, a)).is_err()),
        );
        // (sorted by first end already: `sides` is; one successor per corner)
        if succ.windows(2).any(|w| w[0].0 == w[1].0) {
            return None;
        }
        let count = succ.len();
        if count != group.len() + 2 {
            return None;
        }
        let next_of = |v: u32| -> Option<u32> {
            let i = succ.binary_search_by_key(&v, |&(a, _)| a).ok()?;
            Some(succ[i].1)
        };
        let start = tris[group[0] as usize][0];
        cycle.clear();
        cycle.push(start);
        let mut v = next_of(start)?;
        while v != start {
            if cycle.len() >= count {
                return None;
            }
            cycle.push(v);
            v = next_of(v)?;
        }
        if cycle.len() != count {
            return None;
        }
        out.push_face(&cycle);
    }
    Some(out)
}

// -------------------------------------------------------------------------------------
// the decoder

fn fmt_err(what: impl Into<String>, offset: usize) -> DecodeError {
    DecodeError::Format {
        what: what.into(),
        offset,
    }
}

/// Walk budget: the decoder follows at most this many loop links for S and M offsets.
pub fn walk_budget(triangles: u64) -> u64 {
    (1 << 24) + 64 * triangles
}

/// The loop machine's output: triangles over slots and the dummy flag of every slot.
struct Machine {
    tris: Vec<[u32; 3]>,
    dummy: Vec<bool>,
}

/// Runs the loop machine for `components` components (spec 4.2.4).
fn decode_machine(
    dec: &mut RangeDecoder<'_>,
    m: &mut Models,
    slots: u64,
    triangles: u64,
    components: u64,
) -> Result<Machine, String> {
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut dummy: Vec<bool> = Vec::new();
    // triangles decoded so far at every slot
    let mut deg: Vec<u32> = Vec::new();
    let mut vert: Vec<u32> = Vec::new();
    let mut next: Vec<u32> = Vec::new();
    let mut prev: Vec<u32> = Vec::new();
    let mut budget = walk_budget(triangles);
    fn new_node(v: u32, vert: &mut Vec<u32>, next: &mut Vec<u32>, prev: &mut Vec<u32>) -> u32 {
        vert.push(v);
        next.push(0);
        prev.push(0);
        (vert.len() - 1) as u32
    }
    for _ in 0..components {
        let s = dummy.len() as u32;
        if u64::from(s) + 3 > slots || tris.len() as u64 >= triangles {
            return Err("more slots or triangles than declared".into());
        }
        dummy.extend([false; 3]);
        deg.extend([1; 3]);
        tris.push([s, s + 1, s + 2]);
        let nb = new_node(s + 1, &mut vert, &mut next, &mut prev);
        let na = new_node(s, &mut vert, &mut next, &mut prev);
        let nc = new_node(s + 2, &mut vert, &mut next, &mut prev);
        for (a, b) in [(nb, na), (na, nc), (nc, nb)] {
            next[a as usize] = b;
            prev[b as usize] = a;
        }
        let mut gate = nb;
        let mut stack: Vec<u32> = Vec::new();
        let mut ctx = SYMBOLS;
        loop {
            if tris.len() as u64 >= triangles {
                return Err("more triangles than declared".into());
            }
            let p = gate;
            let q = next[p as usize];
            let (x, y) = (vert[p as usize], vert[q as usize]);
            let gt = Gate::new(&deg, &vert, &next, &prev, p);
            let sym = m.get_symbol(dec, ctx, gt);
            ctx = sym;
            match sym {
                SYM_C => {
                    let z = dummy.len() as u32;
                    if u64::from(z) >= slots {
                        return Err("more slots than declared".into());
                    }
                    let prev_dummy = usize::from(dummy.last().copied().unwrap_or(false));
                    dummy.push(dec.decode_symbol(&mut m.dummy[prev_dummy]) == 1);
                    deg.push(0);
                    tris.push([x, y, z]);
                    let nz = new_node(z, &mut vert, &mut next, &mut prev);
                    next[p as usize] = nz;
                    prev[nz as usize] = p;
                    next[nz as usize] = q;
                    prev[q as usize] = nz;
                    gate = nz;
                }
                SYM_R => {
                    let r = next[q as usize];
                    tris.push([x, y, vert[r as usize]]);
                    next[p as usize] = r;
                    prev[r as usize] = p;
                    gate = p;
                }
                SYM_L => {
                    let o = prev[p as usize];
                    tris.push([x, y, vert[o as usize]]);
                    next[o as usize] = q;
                    prev[q as usize] = o;
                    gate = o;
                }
                SYM_E => {
                    let o = prev[p as usize];
                    tris.push([x, y, vert[o as usize]]);
                    match stack.pop() {
                        Some(g) => gate = g,
                        None => break,
                    }
                }
                _ => {
                    // S: the tip is k >= 1 links after q; M: the tip is k links after
                    // the gate of the loop j places below the top of the stack
                    let at = if sym == SYM_S {
                        let k = m.get_offset(dec).saturating_add(1);
                        let mut at = q;
                        if k > budget {
                            return Err("split offsets exceed the walk budget".into());
                        }
                        budget -= k;
                        for _ in 0..k {
                            at = next[at as usize];
                        }
                        at
                    } else {
                        let j = m.stack.get(dec);
                        if j >= stack.len() as u64 {
                            return Err("merge with a loop that is not on the stack".into());
                        }
                        let g = stack.remove(stack.len() - 1 - j as usize);
                        let k = m.get_offset(dec);
                        if k > budget {
                            return Err("merge offsets exceed the walk budget".into());
                        }
                        budget -= k;
                        let mut at = g;
                        for _ in 0..k {
                            at = next[at as usize];
                        }
                        at
                    };
                    let z = vert[at as usize];
                    tris.push([x, y, z]);
                    let pred = prev[at as usize];
                    let zc = new_node(z, &mut vert, &mut next, &mut prev);
                    next[p as usize] = at;
                    prev[at as usize] = p;
                    next[pred as usize] = zc;
                    prev[zc as usize] = pred;
                    next[zc as usize] = q;
                    prev[q as usize] = zc;
                    if sym == SYM_S {
                        stack.push(p);
                    }
                    gate = zc;
                }
            }
            if let Some(t) = tris.last() {
                for &v in t {
                    deg[v as usize] = deg[v as usize].saturating_add(1);
                }
            }
        }
    }
    if tris.len() as u64 != triangles || dummy.len() as u64 != slots {
        return Err(format!(
            "the loop machine made {} triangles and {} slots, not the declared {triangles} and {slots}",
            tris.len(),
            dummy.len()
        ));
    }
    Ok(Machine { tris, dummy })
}

/// Parses a compressed `CONN` payload: `face_count` faces of `corner_count` corners in
/// total, every index below `vertex_count`.
pub fn read(
    payload: &[u8],
    offset: usize,
    face_count: u32,
    corner_count: u32,
    vertex_count: u32,
) -> Result<Connectivity, DecodeError> {
    let mut r = ByteReader::new(payload, offset, "CONN");
    let flags = r.varint()?;
    let known = FLAG_POLYGONS | FLAG_CANONICAL | FLAG_VERTEX_ORDER;
    if flags & !known != 0 {
        return Err(fmt_err(format!("unknown CONN flags {flags}"), offset));
    }
    let at = r.offset();
    let slots = r.varint()?;
    let triangles = r.varint()?;
    let components = r.varint()?;
    let corners = u64::from(corner_count);
    // dummy triangles: at most one per real triangle side; slots: at most 3 per triangle
    if triangles > 4 * corners || slots > 3 * triangles || 3 * components > slots {
        return Err(fmt_err(
            format!("CONN counts {slots} slots, {triangles} triangles, {components} components are impossible for {corner_count} corners"),
            at,
        ));
    }
    let len_a = r.varint()?;
    let at_a = r.offset();
    if len_a > r.remaining() as u64 {
        return Err(fmt_err("CONN structure section is truncated", at_a));
    }
    let a = r.take(len_a as usize)?;
    let at_b = r.offset();
    let b = r.rest();
    let bad_a = |what: String| fmt_err(what, at_a);
    let bad_b = |what: String| fmt_err(what, at_b);

    // section A: structure
    let mut dec = RangeDecoder::new(a);
    let mut m = Models::new();
    let machine = decode_machine(&mut dec, &mut m, slots, triangles, components).map_err(bad_a)?;
    let real: Vec<bool> = machine
        .tris
        .iter()
        .map(|t| t.iter().all(|&v| !machine.dummy[v as usize]))
        .collect();
    let mut joined = Vec::new();
    if flags & FLAG_POLYGONS != 0 {
        let sides = diagonal_sides(&machine.tris, &real);
        let mut count = vec![0u8; machine.tris.len()];
        for (h, u) in sides {
            let t = (h / 3) as usize;
            let ctx = usize::from(count[t].min(2)) * 3 + usize::from(count[u as usize].min(2));
            if dec.decode_symbol(&mut m.diagonal[ctx]) == 1 {
                joined.push((h, u));
                count[t] = count[t].saturating_add(1);
                count[u as usize] = count[u as usize].saturating_add(1);
            }
        }
    }
    let cycles = faces_of_groups(&machine.tris, &real, &joined)
        .ok_or_else(|| bad_a("diagonal bits join triangles that are not a polygon".into()))?;
    let manifold_faces = cycles.face_count() as u64;
    if manifold_faces > u64::from(face_count) {
        return Err(bad_a(format!(
            "{manifold_faces} manifold faces, but face_count is {face_count}"
        )));
    }
    let mut total_corners = cycles.corner_count() as u64;
    if total_corners > corners {
        return Err(bad_a("manifold faces exceed corner_count".into()));
    }
    let fallback_count = u64::from(face_count) - manifold_faces;
    // (the corner count bounds what the fallback faces hold)
    let mut fallback = Connectivity::new();
    let mut face = Vec::new();
    let mut prev: i64 = 0;
    for _ in 0..fallback_count {
        let size = m.size.get(&mut dec).saturating_add(3);
        total_corners = total_corners.saturating_add(size);
        if total_corners > corners {
            return Err(bad_a("fallback faces exceed corner_count".into()));
        }
        face.clear();
        for _ in 0..size {
            let d = unzigzag(m.index.get(&mut dec));
            let idx = prev
                .checked_add(d)
                .filter(|&i| i >= 0 && i < i64::from(vertex_count))
                .ok_or_else(|| bad_a("fallback index out of range".into()))?;
            face.push(idx as u32);
            prev = idx;
        }
        fallback.push_face(&face);
    }
    if total_corners != corners {
        return Err(bad_a(format!(
            "faces have {total_corners} corners, but corner_count is {corner_count}"
        )));
    }
    dec.finish_exact()
        .map_err(|e| bad_a(format!("structure section: {e}")))?;

    // section B: order
    let canonical = flags & FLAG_CANONICAL != 0;
    if canonical && !b.is_empty() {
        return Err(bad_b("canonical order with an order section".into()));
    }
    // the faces in decoding order, each from its first slot
    let faces_canonical = canonical || flags & FLAG_VERTEX_ORDER != 0;
    if canonical && flags & FLAG_VERTEX_ORDER != 0 {
        return Err(bad_b("both canonical flags set".into()));
    }
    let mut dec = RangeDecoder::new(b);
    let mut o = OrderModels::new();
    let mut map = vec![0u32; machine.dummy.len()];
    let mut prev: i64 = -1;
    for (s, &d) in machine.dummy.iter().enumerate() {
        if d {
            continue;
        }
        let v = prev
            .checked_add(1)
            .and_then(|p| {
                p.checked_add(if canonical {
                    0
                } else {
                    unzigzag(o.vertex.get(&mut dec))
                })
            })
            .filter(|&v| v >= 0 && v < i64::from(vertex_count))
            .ok_or_else(|| bad_b("vertex map entry out of range".into()))?;
        map[s] = v as u32;
        prev = v;
    }
    let mut positions = Vec::with_capacity(cycles.face_count());
    let mut taken = vec![false; face_count as usize];
    let mut prev: i64 = -1;
    for _ in 0..cycles.face_count() {
        let p = prev
            .checked_add(1)
            .and_then(|p| {
                p.checked_add(if faces_canonical {
                    0
                } else {
                    unzigzag(o.position.get(&mut dec))
                })
            })
            .filter(|&p| p >= 0 && p < i64::from(face_count))
            .ok_or_else(|| bad_b("face position out of range".into()))?;
        if std::mem::replace(&mut taken[p as usize], true) {
            return Err(bad_b(format!("face position {p} given twice")));
        }
        positions.push(p as usize);
        prev = p;
    }
    // each cycle's rotation (decoded in cycle order), and the cycle at each position
    let mut rotations = Vec::with_capacity(cycles.face_count());
    let mut cycle_at = vec![NONE; face_count as usize];
    for ((ci, cycle), &p) in cycles.faces().enumerate().zip(&positions) {
        let n = cycle.len();
        let rot = if faces_canonical {
            0
        } else if n == 3 {
            let v = [0, 1, 2].map(|i| map[cycle[i] as usize]);
            dec.decode_symbol(&mut o.rotation3[rotation_context(v)]) as u64
        } else {
            o.rotation.get(&mut dec)
        };
        if rot >= n as u64 {
            return Err(bad_b(format!("rotation {rot} of a face of {n} corners")));
        }
        rotations.push(rot as usize);
        cycle_at[p] = ci as u32;
    }
    if !canonical {
        dec.finish_exact()
            .map_err(|e| bad_b(format!("order section: {e}")))?;
    }
    let mut fallback = fallback.faces();
    let mut c = Connectivity::with_capacity(face_count as usize, corner_count as usize);
    let mut face = Vec::new();
    for &ci in &cycle_at {
        if ci != NONE {
            let (cycle, rot) = (cycles.face(ci as usize), rotations[ci as usize]);
            face.clear();
            face.extend(
                cycle[rot..]
                    .iter()
                    .chain(&cycle[..rot])
                    .map(|&s| map[s as usize]),
            );
            c.push_face(&face);
        } else {
            match fallback.next() {
                Some(f) => c.push_face(f),
                None => return Err(bad_b("fewer faces than face_count".into())),
            }
        }
    }
    Ok(c)
}

// -------------------------------------------------------------------------------------
// the encoder

/// The manifold part in wedge space, closed with dummy triangles.
struct Closed {
    /// triangles over wedges
    tris: Vec<[u32; 3]>,
    /// input face of each triangle, `NONE` for dummy triangles
    face: Vec<u32>,
    /// input vertex of each wedge, `NONE` for dummy wedges
    vertex: Vec<u32>,
    twin: Vec<u32>,
}

fn build_closed(c: &Connectivity) -> Option<(Closed, Vec<bool>)> {
    // the fans of the faces with distinct corners: the candidates, in face order
    let mut fans: Vec<[u32; 3]> = Vec::new();
    let mut fan_face: Vec<u32> = Vec::new();
    for (f, corners) in c.faces().enumerate() {
        let mut sorted = corners.to_vec();
        sorted.sort_unstable();
        if sorted.windows(2).any(|w| w[0] == w[1]) {
            continue;
        }
        for i in 1..corners.len() - 1 {
            fans.push([corners[0], corners[i], corners[i + 1]]);
            fan_face.push(f as u32);
        }
    }
    // a face is kept unless one of its sides is a side of a face kept before: `used`
    // holds, at each side's first entry, the half-edge that side became (NONE: not
    // kept)
    let sides = EdgeTable::new(&fans);
    let mut used = vec![NONE; sides.len()];
    let side_entry = |t: &[u32; 3], s: usize| sides.first(t[s], t[(s + 1) % 3]);
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut face: Vec<u32> = Vec::new();
    let mut manifold = vec![false; c.face_count()];
    let mut at = 0;
    while at < fans.len() {
        let f = fan_face[at];
        let len = fan_face[at..].iter().take_while(|&&g| g == f).count();
        let fan = &fans[at..at + len];
        at += len;
        let clash = fan
            .iter()
            .any(|t| (0..3).any(|s| side_entry(t, s).is_some_and(|e| used[e] != NONE)));
        if clash {
            continue;
        }
        manifold[f as usize] = true;
        for t in fan {
            let k = tris.len() as u32;
            for s in 0..3 {
                if let Some(e) = side_entry(t, s) {
                    used[e] = 3 * k + s as u32;
                }
            }
            tris.push(*t);
            face.push(f);
        }
    }
    let n = tris.len();
    let twin_of = |tris: &[[u32; 3]], used: &[u32], h: usize| {
        let t = tris[h / 3];
        sides
            .first(t[(h % 3 + 1) % 3], t[h % 3])
            .map_or(NONE, |e| used[e])
    };
    // wedges: union corner h (at from(h)) with corner next(twin(h)) (at the same vertex)
    let mut parent: Vec<u32> = (0..3 * n as u32).collect();
    fn find(p: &mut [u32], mut v: u32) -> u32 {
        while p[v as usize] != v {
            let g = p[p[v as usize] as usize];
            p[v as usize] = g;
            v = g;
        }
        v
    }
    for h in 0..3 * n {
        let tw = twin_of(&tris, &used, h);
        if tw != NONE {
            let a = find(&mut parent, h as u32);
            let b = find(&mut parent, he_next(tw));
            if a != b {
                parent[a.max(b) as usize] = a.min(b);
            }
        }
    }
    let mut wedge_of_root = vec![NONE; 3 * n];
    let mut vertex: Vec<u32> = Vec::new();
    let mut wt: Vec<[u32; 3]> = vec![[0; 3]; n];
    for h in 0..3 * n {
        let r = find(&mut parent, h as u32) as usize;
        if wedge_of_root[r] == NONE {
            wedge_of_root[r] = vertex.len() as u32;
            vertex.push(tris[h / 3][h % 3]);
        }
        wt[h / 3][h % 3] = wedge_of_root[r];
    }
    // boundary loops -> dummy fans
    let mut out_boundary = vec![NONE; vertex.len()];
    let mut boundary = Vec::new();
    for h in 0..3 * n {
        if twin_of(&tris, &used, h) == NONE {
            let w = wt[h / 3][h % 3];
            if out_boundary[w as usize] != NONE {
                return None;
            }
            out_boundary[w as usize] = h as u32;
            boundary.push(h as u32);
        }
    }
    let mut seen = vec![false; 3 * n];
    let mut all = wt;
    let mut faces = face;
    for &h0 in &boundary {
        if seen[h0 as usize] {
            continue;
        }
        let d = vertex.len() as u32;
        vertex.push(NONE);
        let mut h = h0;
        loop {
            seen[h as usize] = true;
            let a = all[(h / 3) as usize][(h % 3) as usize];
            let b = all[(h / 3) as usize][((h % 3 + 1) % 3) as usize];
            all.push([b, a, d]);
            faces.push(NONE);
            h = out_boundary[b as usize];
            if h == NONE {
                return None;
            }
            if h == h0 {
                break;
            }
            if seen[h as usize] {
                return None;
            }
        }
    }
    // twins in wedge space: every half-edge must have exactly one (no side twice)
    let map = EdgeTable::new(&all);
    let mut twin = vec![NONE; all.len() * 3];
    for (k, t) in all.iter().enumerate() {
        for s in 0..3 {
            let h = (3 * k + s) as u32;
            if map.half(map.first(t[s], t[(s + 1) % 3])?) != h {
                return None;
            }
            twin[h as usize] = map.half(map.first(t[(s + 1) % 3], t[s])?);
        }
    }
    Some((
        Closed {
            tris: all,
            face: faces,
            vertex,
            twin,
        },
        manifold,
    ))
}

/// Loop-machine state of the encoder.
struct EncMachine<'c> {
    cl: &'c Closed,
    vert: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
    he: Vec<u32>,
    loop_id: Vec<u32>,
    he_node: Vec<u32>,
    done: Vec<bool>,
    slot_of: Vec<u32>,
    /// decoded triangles over slots, and the wedge-space triangle of each
    out: Vec<[u32; 3]>,
    out_src: Vec<u32>,
    slot_wedge: Vec<u32>,
    /// triangles coded so far at every slot
    deg: Vec<u32>,
    loops: u32,
    walked: u64,
}

impl EncMachine<'_> {
    fn node(&mut self, slot: u32, he: u32, lp: u32) -> u32 {
        let n = self.vert.len() as u32;
        self.vert.push(slot);
        self.next.push(0);
        self.prev.push(0);
        self.he.push(he);
        self.loop_id.push(lp);
        self.he_node[he as usize] = n;
        n
    }

    fn new_slot(&mut self, w: u32) -> u32 {
        let s = self.slot_wedge.len() as u32;
        self.slot_of[w as usize] = s;
        self.slot_wedge.push(w);
        self.deg.push(0);
        s
    }

    fn emit(&mut self, t: [u32; 3]) {
        for &v in &t {
            self.deg[v as usize] = self.deg[v as usize].saturating_add(1);
        }
        self.out.push(t);
    }

    fn tip(&self, h: u32) -> u32 {
        let t = self.cl.tris[(h / 3) as usize];
        t[((h % 3 + 2) % 3) as usize]
    }

    fn link(&mut self, a: u32, b: u32) {
        self.next[a as usize] = b;
        self.prev[b as usize] = a;
    }

    fn set_he(&mut self, n: u32, he: u32) {
        self.he[n as usize] = he;
        self.he_node[he as usize] = n;
    }

    /// Codes the component of wedge-space triangle `seed`.
    fn component(
        &mut self,
        seed: u32,
        enc: &mut RangeEncoder,
        m: &mut Models,
        budget: u64,
    ) -> Option<()> {
        let cl = self.cl;
        let t = cl.tris[seed as usize];
        self.done[seed as usize] = true;
        let s: Vec<u32> = t.iter().map(|&w| self.new_slot(w)).collect();
        self.emit([s[0], s[1], s[2]]);
        self.out_src.push(seed);
        let h0 = 3 * seed;
        let lp = self.loops;
        self.loops += 1;
        let nb = self.node(s[1], cl.twin[h0 as usize], lp);
        let na = self.node(s[0], cl.twin[(h0 + 2) as usize], lp);
        let nc = self.node(s[2], cl.twin[(h0 + 1) as usize], lp);
        self.link(nb, na);
        self.link(na, nc);
        self.link(nc, nb);
        let mut gate = nb;
        let mut cur = lp;
        let mut stack: Vec<(u32, u32)> = Vec::new();
        let mut ctx = SYMBOLS;
        loop {
            let p = gate;
            let q = self.next[p as usize];
            let h = self.he[p as usize];
            let k = h / 3;
            if self.done[k as usize] {
                return None;
            }
            self.done[k as usize] = true;
            let (hn, hp) = (he_next(h), he_prev(h));
            let z = self.tip(h);
            self.he_node[h as usize] = NONE;
            let (x, y) = (self.vert[p as usize], self.vert[q as usize]);
            let gt = Gate::new(&self.deg, &self.vert, &self.next, &self.prev, p);
            let sym;
            if self.slot_of[z as usize] == NONE {
                sym = SYM_C;
                m.put_symbol(enc, ctx, gt, sym);
                let is_dummy = cl.vertex[z as usize] == NONE;
                let prev_dummy = self
                    .slot_wedge
                    .last()
                    .is_some_and(|&w| cl.vertex[w as usize] == NONE);
                enc.encode_symbol(&mut m.dummy[usize::from(prev_dummy)], usize::from(is_dummy));
                let zs = self.new_slot(z);
                self.emit([x, y, zs]);
                let nz = self.node(zs, cl.twin[hn as usize], cur);
                self.set_he(p, cl.twin[hp as usize]);
                self.link(p, nz);
                self.link(nz, q);
                gate = nz;
            } else {
                let zs = self.slot_of[z as usize];
                self.emit([x, y, zs]);
                let o = self.prev[p as usize];
                let right = self.he_node[hn as usize] != NONE;
                let left = self.he_node[hp as usize] != NONE;
                if right && self.he_node[hn as usize] != q || left && self.he_node[hp as usize] != o
                {
                    return None;
                }
                if right && left {
                    sym = SYM_E;
                    m.put_symbol(enc, ctx, gt, sym);
                    self.he_node[hn as usize] = NONE;
                    self.he_node[hp as usize] = NONE;
                    match stack.pop() {
                        Some((g, l)) => {
                            gate = g;
                            cur = l;
                        }
                        None => {
                            self.out_src.push(k);
                            return Some(());
                        }
                    }
                } else if right {
                    sym = SYM_R;
                    m.put_symbol(enc, ctx, gt, sym);
                    self.he_node[hn as usize] = NONE;
                    let r = self.next[q as usize];
                    self.set_he(p, cl.twin[hp as usize]);
                    self.link(p, r);
                    gate = p;
                } else if left {
                    sym = SYM_L;
                    m.put_symbol(enc, ctx, gt, sym);
                    self.he_node[hp as usize] = NONE;
                    self.set_he(o, cl.twin[hn as usize]);
                    self.link(o, q);
                    gate = o;
                } else {
                    // find the node of z whose gap holds this triangle's corner at z
                    let mut e = he_next(cl.twin[hp as usize]);
                    let mut steps = 0usize;
                    while self.he_node[e as usize] == NONE {
                        e = he_next(cl.twin[e as usize]);
                        steps += 1;
                        if steps > cl.twin.len() {
                            return None;
                        }
                    }
                    let at = self.he_node[e as usize];
                    let l = self.loop_id[at as usize];
                    let pred = self.prev[at as usize];
                    if l == cur {
                        sym = SYM_S;
                        m.put_symbol(enc, ctx, gt, sym);
                        let mut walk = q;
                        let mut kk = 0u64;
                        let nl = self.loops;
                        self.loops += 1;
                        while walk != at {
                            self.loop_id[walk as usize] = nl;
                            walk = self.next[walk as usize];
                            kk += 1;
                        }
                        self.walked += kk;
                        if kk == 0 || self.walked > budget {
                            return None;
                        }
                        m.put_offset(enc, kk - 1);
                        let zc = self.node(zs, cl.twin[hn as usize], nl);
                        self.set_he(p, cl.twin[hp as usize]);
                        self.link(p, at);
                        self.link(pred, zc);
                        self.link(zc, q);
                        stack.push((p, cur));
                        cur = nl;
                        gate = zc;
                    } else {
                        sym = SYM_M;
                        m.put_symbol(enc, ctx, gt, sym);
                        let j = stack.iter().rev().position(|e| e.1 == l)?;
                        let (g, _) = stack.remove(stack.len() - 1 - j);
                        m.stack.put(enc, j as u64);
                        let mut walk = g;
                        let mut kk = 0u64;
                        while walk != at {
                            walk = self.next[walk as usize];
                            kk += 1;
                            if kk > self.vert.len() as u64 {
                                return None;
                            }
                        }
                        self.walked += kk;
                        if self.walked > budget {
                            return None;
                        }
                        m.put_offset(enc, kk);
                        // relabel the merged loop
                        let mut walk = at;
                        loop {
                            self.loop_id[walk as usize] = cur;
                            walk = self.next[walk as usize];
                            if walk == at {
                                break;
                            }
                        }
                        let zc = self.node(zs, cl.twin[hn as usize], cur);
                        self.set_he(p, cl.twin[hp as usize]);
                        self.link(p, at);
                        self.link(pred, zc);
                        self.link(zc, q);
                        gate = zc;
                    }
                }
            }
            self.out_src.push(k);
            ctx = sym;
        }
    }
}

/// Encodes `c` (over `vertex_count` vertices). `None` when the coder cannot represent
/// it (the caller then uses the simple coding); never for connectivities whose
/// manifold part it can close, which is all of them in practice.
pub fn write(c: &Connectivity, vertex_count: usize, order: Order) -> Option<Encoded> {
    let reorder = order == Order::Free;
    let faces_canonical = order != Order::Full;
    let face_count = u32::try_from(c.face_count()).ok()?;
    let corner_count = u32::try_from(c.corner_count()).ok()?;
    let vcount = u32::try_from(vertex_count).ok()?;
    let (cl, manifold) = build_closed(c)?;
    let nt = cl.tris.len();
    let mut em = EncMachine {
        cl: &cl,
        vert: Vec::new(),
        next: Vec::new(),
        prev: Vec::new(),
        he: Vec::new(),
        loop_id: Vec::new(),
        he_node: vec![NONE; 3 * nt],
        done: vec![false; nt],
        slot_of: vec![NONE; cl.vertex.len()],
        out: Vec::with_capacity(nt),
        out_src: Vec::with_capacity(nt),
        slot_wedge: Vec::new(),
        deg: Vec::new(),
        loops: 0,
        walked: 0,
    };
    let budget = walk_budget(nt as u64);
    let mut enc = RangeEncoder::new();
    let mut m = Models::new();
    let mut components = 0u64;
    for k in 0..nt {
        if em.done[k] || cl.face[k] == NONE {
            continue;
        }
        em.component(k as u32, &mut enc, &mut m, budget)?;
        components += 1;
    }
    if em.done.iter().any(|d| !d) || em.out.len() != nt {
        return None;
    }
    // diagonal bits
    let dummy: Vec<bool> = em
        .slot_wedge
        .iter()
        .map(|&w| cl.vertex[w as usize] == NONE)
        .collect();
    let real: Vec<bool> = em
        .out_src
        .iter()
        .map(|&k| cl.face[k as usize] != NONE)
        .collect();
    let polygons = c.faces().zip(&manifold).any(|(f, &man)| man && f.len() > 3);
    let mut joined = Vec::new();
    if polygons {
        let sides = diagonal_sides(&em.out, &real);
        let mut count = vec![0u8; em.out.len()];
        for (h, u) in sides {
            let t = (h / 3) as usize;
            let same = cl.face[em.out_src[t] as usize] == cl.face[em.out_src[u as usize] as usize];
            let ctx = usize::from(count[t].min(2)) * 3 + usize::from(count[u as usize].min(2));
            enc.encode_symbol(&mut m.diagonal[ctx], usize::from(same));
            if same {
                joined.push((h, u));
                count[t] = count[t].saturating_add(1);
                count[u as usize] = count[u as usize].saturating_add(1);
            }
        }
    }
    let cycles = faces_of_groups(&em.out, &real, &joined)?;
    // the input face of each group
    let mut group_face = Vec::with_capacity(cycles.face_count());
    let mut seen = vec![false; c.face_count()];
    for (t, &k) in em.out_src.iter().enumerate() {
        let f = cl.face[k as usize];
        if real[t] && !std::mem::replace(&mut seen[f as usize], true) {
            group_face.push(f);
        }
    }
    if group_face.len() != cycles.face_count() {
        return None;
    }
    // the final index of every input vertex
    let mut new_index: Vec<u32> = (0..vcount).collect();
    if reorder {
        let mut assigned = vec![NONE; vertex_count];
        let mut n = 0u32;
        for &w in &em.slot_wedge {
            let v = cl.vertex[w as usize];
            if v != NONE && assigned[v as usize] == NONE {
                assigned[v as usize] = n;
                n += 1;
            }
        }
        for a in assigned.iter_mut() {
            if *a == NONE {
                *a = n;
                n += 1;
            }
        }
        new_index = assigned;
    }
    // fallback faces, input order
    let mut prev: i64 = 0;
    for (f, corners) in c.faces().enumerate() {
        if manifold[f] {
            continue;
        }
        m.size.put(&mut enc, (corners.len() - 3) as u64);
        for &v in corners {
            let i = i64::from(new_index[v as usize]);
            m.index.put(&mut enc, zigzag(i - prev));
            prev = i;
        }
    }
    let section_a = enc.finish();

    // order section
    let mut enc = RangeEncoder::new();
    let mut o = OrderModels::new();
    let mut canonical = true;
    let mut prev: i64 = -1;
    for &w in &em.slot_wedge {
        let v = cl.vertex[w as usize];
        if v == NONE {
            continue;
        }
        let i = i64::from(new_index[v as usize]);
        canonical &= i == prev + 1;
        o.vertex.put(&mut enc, zigzag(i - (prev + 1)));
        prev = i;
    }
    // positions: the input's, or manifold faces first in decoding order
    let positions: Vec<i64> = if faces_canonical {
        (0..cycles.face_count() as i64).collect()
    } else {
        group_face.iter().map(|&f| i64::from(f)).collect()
    };
    let mut prev: i64 = -1;
    for &p in positions.iter().filter(|_| !faces_canonical) {
        canonical &= p == prev + 1;
        o.position.put(&mut enc, zigzag(p - (prev + 1)));
        prev = p;
    }
    for (cycle, &f) in cycles.faces().zip(&group_face) {
        let n = cycle.len();
        let rot = if faces_canonical {
            0
        } else {
            let face = c.face(f as usize);
            let first = face[0];
            (0..n).find(|&r| cl.vertex[em.slot_wedge[cycle[r] as usize] as usize] == first)?
        };
        canonical &= rot == 0;
        if faces_canonical {
            continue;
        }
        if n == 3 {
            let v = [0, 1, 2]
                .map(|i| new_index[cl.vertex[em.slot_wedge[cycle[i] as usize] as usize] as usize]);
            enc.encode_symbol(&mut o.rotation3[rotation_context(v)], rot);
        } else {
            o.rotation.put(&mut enc, rot as u64);
        }
    }
    let section_b = if canonical { Vec::new() } else { enc.finish() };

    let mut w = ByteWriter::default();
    let mut flags = if polygons { FLAG_POLYGONS } else { 0 };
    if canonical {
        flags |= FLAG_CANONICAL;
    } else if faces_canonical {
        flags |= FLAG_VERTEX_ORDER;
    }
    w.varint(flags);
    w.varint(dummy.len() as u64);
    w.varint(nt as u64);
    w.varint(components);
    w.varint(section_a.len() as u64);
    w.bytes.extend_from_slice(&section_a);
    w.bytes.extend_from_slice(&section_b);
    let payload = w.bytes;

    // the decoder must give exactly the intended connectivity
    let back = read(&payload, 0, face_count, corner_count, vcount).ok()?;
    let expect = if faces_canonical {
        let mut e = Connectivity::with_capacity(c.face_count(), c.corner_count());
        let mut order: Vec<usize> = group_face.iter().map(|&f| f as usize).collect();
        order.extend((0..c.face_count()).filter(|&f| !manifold[f]));
        // manifold faces in decoding order, rotated canonically; fallback faces after
        for (i, &f) in order.iter().enumerate() {
            if i < cycles.face_count() {
                let face: Vec<u32> = cycles
                    .face(i)
                    .iter()
                    .map(|&s| new_index[cl.vertex[em.slot_wedge[s as usize] as usize] as usize])
                    .collect();
                e.push_face(&face);
            } else {
                let face: Vec<u32> = c.face(f).iter().map(|&v| new_index[v as usize]).collect();
                e.push_face(&face);
            }
        }
        e
    } else {
        c.clone()
    };
    if back != expect {
        return None;
    }
    Some(Encoded {
        stats: ConnStats {
            order_bytes: section_b.len(),
            fallback_faces: manifold.iter().filter(|&&m| !m).count(),
            dummies: dummy.iter().filter(|&&d| d).count(),
            components: components as usize,
        },
        payload,
        connectivity: back,
        new_index,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cycles as vectors, for comparing.
    fn cycles(c: &Connectivity) -> Vec<Vec<u32>> {
        c.faces().map(<[u32]>::to_vec).collect()
    }

    #[test]
    fn reciprocals_divide_exactly() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for d in (2..70_000u64).chain([(1 << 23) - 1, 1 << 23, (1 << 24) - 1]) {
            let r = Reciprocal::new(d);
            for x in [0, 1, d - 1, d, d + 1, (1 << 36) - 1, (1 << 36) / d * d] {
                assert_eq!(r.div(x), x / d, "{x} / {d}");
            }
            for _ in 0..8 {
                let x = next() >> 28;
                assert_eq!(r.div(x), x / d, "{x} / {d}");
            }
        }
    }

    #[test]
    fn mixed_counts_are_the_models() {
        // the decoder's counts equal the encoder's model over many adaptive states
        let mut mix = Mix::new(4, 2);
        let mut x = 12345u32;
        for i in 0..200_000usize {
            x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let (f, k) = ((x >> 8) as usize % 4, (x >> 12) as usize % 2);
            let (counts, total) = mix.counts(f, k);
            let model = mix.model(f, k);
            assert_eq!(&counts[..], model.counts(), "step {i}");
            assert_eq!(total, model.total());
            // skewed symbols, so that counts reach their limits
            let sym = if x >> 28 < 12 {
                (x >> 20) as usize % 2
            } else {
                (x >> 20) as usize % SYMBOLS
            };
            mix.update(f, k, sym);
        }
    }

    #[test]
    fn lone_triangles_are_faces_in_triangle_order_and_dummies_are_left_out() {
        let tris = [[0, 1, 2], [2, 1, 3], [3, 1, 4]];
        let got = faces_of_groups(&tris, &[true, false, true], &[]).unwrap();
        assert_eq!(cycles(&got), vec![vec![0, 1, 2], vec![3, 1, 4]]);
    }

    #[test]
    fn joined_triangles_become_one_cycle_from_the_first_triangles_first_corner() {
        // a fan of three triangles around corner 0 makes the pentagon 0 1 2 3 4; a lone
        // triangle before and after keeps its place
        let tris = [[9, 8, 7], [0, 1, 2], [0, 2, 3], [0, 3, 4], [5, 6, 7]];
        let real = [true; 5];
        // side 2 of triangle 1 is (2, 0), whose reverse is side 0 of triangle 2, and so on
        let joined = [(3 + 2, 2), (6 + 2, 3)];
        let got = faces_of_groups(&tris, &real, &joined).unwrap();
        assert_eq!(
            cycles(&got),
            vec![vec![9, 8, 7], vec![0, 1, 2, 3, 4], vec![5, 6, 7]]
        );
        // the same group named by its later triangle first
        let got = faces_of_groups(&tris, &real, &[(6 + 2, 3), (3 + 2, 2)]).unwrap();
        assert_eq!(got.face(1), &[0, 1, 2, 3, 4]);
    }

    #[test]
    fn groups_that_are_not_polygons_with_distinct_corners_are_refused() {
        // a closed fan (a disc whose boundary is not one cycle of the right length):
        // four triangles around corner 0 closing on themselves have no boundary at 0
        let fan = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]];
        let joined = [(2, 1), (3 + 2, 2), (6 + 2, 3)];
        assert!(faces_of_groups(&fan, &[true; 4], &joined).is_none());
        // the same directed side twice in one group
        let twice = [[0, 1, 2], [0, 1, 3]];
        assert!(faces_of_groups(&twice, &[true; 2], &[(0, 1)]).is_none());
        // three triangles around an inner corner 2: their boundary 0 1 3 has fewer
        // sides than a polygon of three triangles
        let inner = [[0, 1, 2], [2, 1, 3], [2, 3, 0]];
        assert!(faces_of_groups(&inner, &[true; 3], &[(1, 1), (3 + 2, 2)]).is_none());
        // a fan of four triangles is a hexagon; joined to a fifth triangle that repeats
        // the fan's side 4 0, it is not a polygon
        let fan = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5], [5, 4, 0]];
        let joined = [(2, 1), (3 + 2, 2), (6 + 2, 3)];
        assert_eq!(
            cycles(&faces_of_groups(&fan, &[true; 5], &joined).unwrap()),
            vec![vec![0, 1, 2, 3, 4, 5], vec![5, 4, 0]]
        );
        let joined = [(2, 1), (3 + 2, 2), (6 + 2, 3), (9 + 1, 4)];
        assert!(faces_of_groups(&fan, &[true; 5], &joined).is_none());
    }
}
