//! Shared fixtures of the integration tests: a deterministic xorshift generator, the
//! awkward meshes, the motions, and small helpers. Every test crate uses a different
//! part of it, hence the `dead_code` allowance.
#![allow(dead_code)]

use dynmesh::{Connectivity, Predictor, PredictorChoice, Sequence};

/// xorshift64* (Vigna): deterministic, no dependency.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        // never zero
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15 | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in `0..n`.
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

/// A mesh: vertex count, faces, rest positions (`3 * vertex_count` floats).
#[derive(Clone, Debug)]
pub struct Mesh {
    pub name: &'static str,
    pub vertices: usize,
    pub faces: Connectivity,
    pub rest: Vec<f32>,
}

/// Random faces of 3 to 6 corners over `3 + below(extra)` vertices, `below(faces)` of
/// them: non-manifold edges, duplicates, degenerate faces, touching components and
/// unreferenced vertices, all at once. Returns the vertex count and the faces.
pub fn random_soup(rng: &mut Rng, extra: u64, faces: u64) -> (usize, Vec<Vec<u32>>) {
    let n = 3 + rng.below(extra) as usize;
    let faces = (0..rng.below(faces))
        .map(|_| {
            let size = 3 + rng.below(4) as usize;
            (0..size).map(|_| rng.below(n as u64) as u32).collect()
        })
        .collect();
    (n, faces)
}

fn random_points(n: usize, rng: &mut Rng) -> Vec<f32> {
    (0..n * 3).map(|_| rng.range(-1.0, 1.0) as f32).collect()
}

/// A `w x h` vertex grid in the z = 0 plane, spacing 1/(w-1), two triangles a cell
/// (diagonal from the cell's low corner), optionally with random heights.
pub fn grid(w: u32, h: u32, bump: f64, rng: &mut Rng) -> Mesh {
    let mut tris = Vec::new();
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let v = y * w + x;
            tris.push([v, v + 1, v + w + 1]);
            tris.push([v, v + w + 1, v + w]);
        }
    }
    let mut rest = Vec::new();
    for y in 0..h {
        for x in 0..w {
            rest.push(x as f32 / (w - 1) as f32);
            rest.push(y as f32 / (h - 1) as f32);
            rest.push((bump * rng.range(-1.0, 1.0)) as f32);
        }
    }
    Mesh {
        name: "grid",
        vertices: (w * h) as usize,
        faces: Connectivity::from_triangles(&tris),
        rest,
    }
}

pub fn tetrahedron() -> Mesh {
    Mesh {
        name: "tetrahedron",
        vertices: 4,
        faces: Connectivity::from_triangles(&[[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]]),
        rest: vec![0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1.],
    }
}

pub fn octahedron() -> Mesh {
    // 0 +x, 1 -x, 2 +y, 3 -y, 4 +z, 5 -z
    let faces = Connectivity::from_triangles(&[
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ]);
    Mesh {
        name: "octahedron",
        vertices: 6,
        faces,
        rest: vec![
            1., 0., 0., -1., 0., 0., 0., 1., 0., 0., -1., 0., 0., 0., 1., 0., 0., -1.,
        ],
    }
}

/// Four triangles on the edge (0, 1), plus one more triangle on a fin side.
pub fn fin(rng: &mut Rng) -> Mesh {
    Mesh {
        name: "fin",
        vertices: 7,
        faces: Connectivity::from_triangles(&[
            [0, 1, 2],
            [1, 0, 3],
            [0, 1, 4],
            [1, 0, 5],
            [2, 1, 6],
        ]),
        rest: random_points(7, rng),
    }
}

/// Two fans that share only vertex 2.
pub fn bowtie(rng: &mut Rng) -> Mesh {
    Mesh {
        name: "bowtie",
        vertices: 7,
        faces: Connectivity::from_triangles(&[[0, 1, 2], [0, 2, 3], [2, 4, 5], [2, 5, 6]]),
        rest: random_points(7, rng),
    }
}

/// 25 separate triangles, listed in shuffled order, some sharing nothing.
pub fn many_components(rng: &mut Rng) -> Mesh {
    let n = 25u32;
    let mut order: Vec<u32> = (0..n).collect();
    for i in (1..order.len()).rev() {
        let j = rng.below(i as u64 + 1) as usize;
        order.swap(i, j);
    }
    let tris: Vec<[u32; 3]> = order
        .iter()
        .map(|&k| [3 * k, 3 * k + 1, 3 * k + 2])
        .collect();
    Mesh {
        name: "many_components",
        vertices: 3 * n as usize,
        faces: Connectivity::from_triangles(&tris),
        rest: random_points(3 * n as usize, rng),
    }
}

/// A 4x4 grid with degenerate faces added: repeated indices in triangles and polygons,
/// and a face whose corners are all the same vertex.
pub fn degenerate(rng: &mut Rng) -> Mesh {
    let g = grid(4, 4, 0.2, rng);
    let mut faces: Vec<Vec<u32>> = g.faces.faces().map(<[u32]>::to_vec).collect();
    faces.insert(0, vec![5, 5, 6]);
    faces.push(vec![1, 2, 1]);
    faces.push(vec![3, 3, 3]);
    faces.push(vec![8, 9, 9, 10]);
    faces.push(vec![12, 13, 12, 13, 14]);
    Mesh {
        name: "degenerate",
        vertices: g.vertices,
        faces: Connectivity::from_polygons(&faces),
        rest: g.rest,
    }
}

/// A tetrahedron whose faces appear several times, in both windings.
pub fn duplicates() -> Mesh {
    let mut m = tetrahedron();
    m.name = "duplicates";
    m.faces = Connectivity::from_triangles(&[
        [0, 1, 2],
        [0, 1, 2],
        [0, 3, 1],
        [2, 1, 0],
        [1, 3, 2],
        [1, 2, 0],
        [2, 3, 0],
        [0, 3, 1],
    ]);
    m
}

/// Quads, a pentagon and a hexagon, sharing edges, plus a lone quad.
pub fn polygons(rng: &mut Rng) -> Mesh {
    let faces: Vec<Vec<u32>> = vec![
        vec![0, 1, 2, 3],
        vec![1, 4, 5, 6, 2],
        vec![2, 6, 7, 8, 9, 3],
        vec![4, 10, 11, 5],
        vec![12, 13, 14, 15],
    ];
    Mesh {
        name: "polygons",
        vertices: 16,
        faces: Connectivity::from_polygons(&faces),
        rest: random_points(16, rng),
    }
}

/// Two triangles over vertices 2..6; vertices 0, 1, 6, 7 and 8 are in no face.
pub fn unreferenced(rng: &mut Rng) -> Mesh {
    Mesh {
        name: "unreferenced",
        vertices: 9,
        faces: Connectivity::from_triangles(&[[2, 3, 4], [3, 5, 4]]),
        rest: random_points(9, rng),
    }
}

pub fn single_triangle() -> Mesh {
    Mesh {
        name: "single_triangle",
        vertices: 3,
        faces: Connectivity::from_triangles(&[[0, 1, 2]]),
        rest: vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    }
}

/// Vertices and no face at all.
pub fn point_cloud(rng: &mut Rng) -> Mesh {
    Mesh {
        name: "point_cloud",
        vertices: 6,
        faces: Connectivity::new(),
        rest: random_points(6, rng),
    }
}

/// One vertex, no face.
pub fn single_vertex() -> Mesh {
    Mesh {
        name: "single_vertex",
        vertices: 1,
        faces: Connectivity::new(),
        rest: vec![0.25, -0.5, 0.75],
    }
}

/// Everything awkward at once: a fin, a bowtie touch, a degenerate, a duplicate, a
/// polygon, unreferenced vertices, all in one face list.
pub fn kitchen_sink(rng: &mut Rng) -> Mesh {
    let faces: Vec<Vec<u32>> = vec![
        vec![0, 1, 2],
        vec![1, 0, 3],
        vec![0, 1, 4],
        vec![2, 5, 6],
        vec![7, 7, 8],
        vec![0, 1, 2],
        vec![6, 5, 9, 10],
        vec![10, 9, 14, 15, 16],
        vec![17, 18, 19],
    ];
    Mesh {
        name: "kitchen_sink",
        vertices: 22,
        faces: Connectivity::from_polygons(&faces),
        rest: random_points(22, rng),
    }
}

/// Every awkward mesh, deterministic.
pub fn awkward_meshes() -> Vec<Mesh> {
    let mut rng = Rng::new(0xD15C);
    let mut g = grid(6, 5, 0.1, &mut rng);
    g.name = "grid_6x5";
    vec![
        g,
        tetrahedron(),
        octahedron(),
        fin(&mut rng),
        bowtie(&mut rng),
        many_components(&mut rng),
        degenerate(&mut rng),
        duplicates(),
        polygons(&mut rng),
        unreferenced(&mut rng),
        single_triangle(),
        point_cloud(&mut rng),
        single_vertex(),
        kitchen_sink(&mut rng),
    ]
}

/// How the rest positions move over the frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Rotation about a tilted axis plus a translation.
    Rigid,
    /// Independent random displacement of every coordinate in every frame.
    Wobble,
    /// Every frame equals the first.
    Still,
    /// Wobble, scaled by 10 and offset by 1e6.
    Huge,
    /// Wobble, scaled by 1e-6.
    Tiny,
    /// A single frame.
    OneFrame,
}

pub const MOTIONS: [Motion; 6] = [
    Motion::Rigid,
    Motion::Wobble,
    Motion::Still,
    Motion::Huge,
    Motion::Tiny,
    Motion::OneFrame,
];

/// Rotates `p` about the unit `axis` by `angle` (Rodrigues), then adds `t`.
pub fn rigid(p: [f64; 3], axis: [f64; 3], angle: f64, t: [f64; 3]) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    let [x, y, z] = axis;
    let dot = x * p[0] + y * p[1] + z * p[2];
    let cross = [
        y * p[2] - z * p[1],
        z * p[0] - x * p[2],
        x * p[1] - y * p[0],
    ];
    let mut out = [0.0; 3];
    for k in 0..3 {
        out[k] = p[k] * c + cross[k] * s + axis[k] * dot * (1.0 - c) + t[k];
    }
    out
}

/// `frames` frames of `mesh` under `motion` (a single frame for [`Motion::OneFrame`]).
pub fn animate(mesh: &Mesh, motion: Motion, frames: usize, seed: u64) -> Sequence {
    let mut rng = Rng::new(seed);
    let frames = if motion == Motion::OneFrame {
        1
    } else {
        frames
    };
    let norm = (1.0f64 + 4.0 + 9.0).sqrt();
    let axis = [1.0 / norm, 2.0 / norm, 3.0 / norm];
    let mut out: Vec<Vec<f32>> = Vec::with_capacity(frames);
    for f in 0..frames {
        let frame: Vec<f32> = match motion {
            Motion::Rigid => mesh
                .rest
                .chunks_exact(3)
                .flat_map(|p| {
                    let p = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
                    let t = f as f64;
                    rigid(p, axis, 0.15 * t, [0.1 * t, -0.05 * t, 0.02 * t]).map(|c| c as f32)
                })
                .collect(),
            Motion::Wobble | Motion::Huge | Motion::Tiny | Motion::OneFrame => {
                let (scale, offset) = match motion {
                    Motion::Huge => (10.0, 1.0e6),
                    Motion::Tiny => (1.0e-6, 0.0),
                    _ => (1.0, 0.0),
                };
                mesh.rest
                    .iter()
                    .map(|&c| {
                        let w = if f == 0 { 0.0 } else { rng.range(-0.05, 0.05) };
                        ((f64::from(c) + w) * scale + offset) as f32
                    })
                    .collect()
            }
            Motion::Still => mesh.rest.clone(),
        };
        out.push(frame);
    }
    Sequence::from_frames(mesh.faces.clone(), &out).expect("fixture sequence is valid")
}

/// Every predictor choice the tests sweep: each of the five fixed, and two auto sets.
pub fn predictor_choices() -> Vec<PredictorChoice> {
    let mut v: Vec<PredictorChoice> = Predictor::ALL
        .iter()
        .map(|&p| PredictorChoice::Fixed(p))
        .collect();
    v.push(PredictorChoice::Auto(vec![
        Predictor::Angle,
        Predictor::Mvavg,
    ]));
    v.push(PredictorChoice::Auto(Predictor::ALL.to_vec()));
    v
}

/// The largest extent of the sequence's bounding box (1 when it is a point).
pub fn extent(seq: &Sequence) -> f64 {
    let (lo, hi) = seq.bounding_box();
    let e = (0..3)
        .map(|k| f64::from(hi[k]) - f64::from(lo[k]))
        .fold(0.0, f64::max);
    if e > 0.0 {
        e
    } else {
        1.0
    }
}

/// Edge-connected components of the non-degenerate triangles of the fan
/// triangulation, computed independently of the library's traversal (union-find over
/// triangles that share an undirected edge).
pub fn edge_components(c: &Connectivity) -> usize {
    let tris: Vec<[u32; 3]> = fan(c)
        .into_iter()
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    let mut parent: Vec<usize> = (0..tris.len()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut first_on_edge = std::collections::HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            match first_on_edge.get(&key) {
                None => {
                    first_on_edge.insert(key, i);
                }
                Some(&j) => {
                    let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                    parent[ri] = rj;
                }
            }
        }
    }
    (0..tris.len())
        .filter(|&i| find(&mut parent, i) == i)
        .count()
}

/// The fan triangulation, written out here rather than taken from the library.
pub fn fan(c: &Connectivity) -> Vec<[u32; 3]> {
    let mut out = Vec::new();
    for f in c.faces() {
        for i in 1..f.len() - 1 {
            out.push([f[0], f[i], f[i + 1]]);
        }
    }
    out
}

/// The frames of `bytes` as [`dynmesh::decode`] gives them with two threads (entropy
/// decoding on one, reconstruction on the other).
pub fn pipelined_frames(bytes: &[u8]) -> Vec<Vec<f32>> {
    let options = dynmesh::DecodeOptions {
        threads: 2,
        ..dynmesh::DecodeOptions::default()
    };
    let seq = dynmesh::decode(bytes, &options).expect("the pipelined decoder decodes it");
    seq.frames().map(<[f32]>::to_vec).collect()
}
