//! Golden streams: small `.dmc` files in `testdata/golden/<version>/` (one folder per
//! format version: 1.0 and 1.1) whose decoded output is pinned forever by the folder's
//! `manifest.json`. A decoder change that alters what an existing file decodes to breaks
//! these tests: that is a format change and needs a new format version (a new folder),
//! not new hashes. The pre-1.0 streams (versions 0.1 to 0.11) are refused by a 1.0
//! decoder; their golden files are gone.
//!
//! # The hash
//!
//! 64-bit FNV-1a (offset basis `0xcbf29ce484222325`, prime `0x100000001b3`, each byte
//! XORed in, then multiplied, wrapping) over this byte string, every integer a `u32`
//! little-endian:
//!
//! 1. `vertex_count`, `frame_count`, `face_count`;
//! 2. for every face in order: its size, then its vertex indices in order;
//! 3. every decoded coordinate as the little-endian bytes of its `f32` bit pattern,
//!    frame after frame, vertex after vertex, `x y z`.
//!
//! It is written in the manifest as 16 lowercase hex digits.
//!
//! # External connectivity (format 1.1)
//!
//! A stream of external connectivity holds no faces: it decodes only with the faces it
//! was encoded with. Each such golden file `<name>.dmc` has a sidecar `<name>.faces`
//! holding them as part 2 of the hash's byte string does (for every face its size, then
//! its vertex indices, each a `u32` little-endian), and its hash is over those faces.
//!
//! # The manifest
//!
//! A flat JSON file: `{"files": [{"name": ..., "hash": ..., "comment": ...}, ...]}`,
//! parsed here by hand (strings, arrays and objects; no escapes other than `\"` and
//! `\\`).
//!
//! # Adding a golden file
//!
//! Add a case to the cases of its folder ([`cases_1_0`], [`cases_1_1`]) with a new
//! name, then run
//! `cargo test -p dynmesh --test golden -- --ignored golden_generate_missing_files`. The
//! generator writes only files that do not exist yet (in every folder) and appends their
//! manifest entries; it never rewrites an existing file or entry. Commit both. See
//! `testdata/README.md`.

use std::fs;
use std::path::PathBuf;

use dynmesh::{
    decode, decode_with_connectivity, encode, Coding, Connectivity, ConnectivityCoding,
    DecodeError, DecodeOptions, Decoder, EncodeOptions, FrameCoding, KeyframeInterval, Poll,
    Predictor, PredictorChoice, Quantisation, ResidualCoding, Sequence, StreamDecoder, Timing,
};

/// A folder of golden files: one format version.
struct Folder {
    /// The version, as the folder names it.
    version: &'static str,
    /// The version field its files carry.
    code: u16,
    cases: fn() -> Vec<Case>,
    /// How many files the manifest lists (a sanity bound).
    files: std::ops::RangeInclusive<usize>,
    /// Files that today's encoder no longer reproduces byte for byte, with why (the
    /// encoder improved; the files still decode to their pinned hashes, which
    /// `golden_streams_decode_to_pinned_hashes` checks). Exactly these: a listed file
    /// that re-encodes byte for byte again fails the test too.
    reencoded_differently: &'static [(&'static str, &'static str)],
}

const FOLDERS: [Folder; 2] = [
    Folder {
        version: "1.0",
        code: 0x0100,
        cases: cases_1_0,
        files: 16..=40,
        reencoded_differently: &[],
    },
    Folder {
        version: "1.1",
        code: 0x0101,
        cases: cases_1_1,
        files: 16..=40,
        reencoded_differently: &[],
    },
];

impl Folder {
    fn dir(&self) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../testdata/golden/{}", self.version))
    }
}

// ---------------------------------------------------------------------------------
// the hash

struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
}

fn hash_parts(vertices: usize, faces: &Connectivity, frames: &[&[f32]]) -> String {
    let mut h = Fnv1a::new();
    h.u32(vertices as u32);
    h.u32(frames.len() as u32);
    h.u32(faces.face_count() as u32);
    for f in faces.faces() {
        h.u32(f.len() as u32);
        for &i in f {
            h.u32(i);
        }
    }
    for fr in frames {
        for &c in *fr {
            h.u32(c.to_bits());
        }
    }
    format!("{:016x}", h.0)
}

fn hash_sequence(s: &Sequence) -> String {
    let frames: Vec<&[f32]> = s.frames().collect();
    hash_parts(s.vertex_count(), s.connectivity(), &frames)
}

#[test]
fn fnv1a_matches_reference_vectors() {
    let mut h = Fnv1a::new();
    assert_eq!(h.0, 0xcbf2_9ce4_8422_2325);
    h.bytes(b"a");
    assert_eq!(h.0, 0xaf63_dc4c_8601_ec8c);
    let mut h = Fnv1a::new();
    h.bytes(b"foobar");
    assert_eq!(h.0, 0x8594_4171_f739_67e8);
}

// ---------------------------------------------------------------------------------
// input helpers: self-contained (no shared fixtures) and computed with + - * / only, so
// that they are the same on every platform and forever

/// xorshift64, giving coordinates on a 1/1024 grid in [-1, 1).
struct Rng(u64);

impl Rng {
    fn coord(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 40) % 2048) as f32 / 1024.0 - 1.0
    }
}

/// Rotation by the 3-4-5 angle (cos 0.8, sin 0.6) `k` times about z, then x.
fn rotate(p: [f32; 3], k: usize) -> [f32; 3] {
    let mut q = p.map(f64::from);
    for _ in 0..k {
        q = [0.8 * q[0] - 0.6 * q[1], 0.6 * q[0] + 0.8 * q[1], q[2]];
        q = [q[0], 0.8 * q[1] - 0.6 * q[2], 0.6 * q[1] + 0.8 * q[2]];
    }
    q.map(|c| c as f32)
}

/// A `w x h` vertex grid's triangles, two a cell, the diagonal from the cell's low
/// corner.
fn grid_triangles(w: u32, h: u32) -> Vec<[u32; 3]> {
    let mut tris = Vec::new();
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let v = y * w + x;
            tris.push([v, v + 1, v + w + 1]);
            tris.push([v, v + w + 1, v + w]);
        }
    }
    tris
}

/// A `w x h` vertex grid of spacing 1/8 in x and y, bumped in z by `rng`'s
/// coordinates divided by `bump` (one draw per vertex, in vertex order).
fn bumpy_grid(w: u32, h: u32, rng: &mut Rng, bump: f32) -> Vec<f32> {
    (0..w * h)
        .flat_map(|v| {
            let (x, y) = ((v % w) as f32 / 8.0, (v / w) as f32 / 8.0);
            [x, y, rng.coord() / bump]
        })
        .collect()
}

fn frames_of(
    rest: &[f32],
    count: usize,
    f: impl Fn(usize, usize, [f32; 3]) -> [f32; 3],
) -> Vec<Vec<f32>> {
    (0..count)
        .map(|t| {
            rest.chunks_exact(3)
                .enumerate()
                .flat_map(|(v, p)| f(t, v, [p[0], p[1], p[2]]))
                .collect()
        })
        .collect()
}

// ---------------------------------------------------------------------------------
// the inputs

/// Tetrahedron, 2 frames of rigid motion.
fn tetra_input() -> Sequence {
    let tetra = Connectivity::from_triangles(&[[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]]);
    let rest = [
        0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0,
    ];
    let frames = frames_of(&rest, 2, |t, _, p| {
        let r = rotate(p, t);
        [r[0] + 0.25 * t as f32, r[1], r[2] - 0.125 * t as f32]
    });
    Sequence::from_frames(tetra, &frames).unwrap()
}

/// 6x5 grid with bumps, 5 frames: frames 1-2 rotate (angle wins), frames 3-4 only
/// jitter (mvavg wins).
fn grid_input() -> Sequence {
    let (w, h) = (6u32, 5u32);
    let tris = grid_triangles(w, h);
    let mut rng = Rng(0x1234_5678_9ABC_DEF1);
    let mut rest = Vec::new();
    for y in 0..h {
        for x in 0..w {
            rest.extend([x as f32 / 5.0, y as f32 / 4.0, rng.coord() / 8.0]);
        }
    }
    let noise: Vec<f32> = (0..rest.len() * 5).map(|_| rng.coord() / 32.0).collect();
    let frames = frames_of(&rest, 5, |t, v, p| {
        let r = rotate(p, t.min(2));
        let n = &noise[(t * rest.len() + v * 3)..];
        [r[0] + n[0], r[1] + n[1], r[2] + n[2]]
    });
    Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap()
}

/// Polygons, degenerate and duplicate faces, non-manifold faces, unreferenced vertices
/// (17-19), 3 frames.
fn polygons_input() -> Sequence {
    let faces: Vec<Vec<u32>> = vec![
        vec![0, 1, 2, 3],
        vec![1, 4, 5, 6, 2],
        vec![2, 6, 7, 8, 9, 3],
        vec![0, 1, 2, 3],
        vec![4, 4, 5],
        vec![10, 10, 10],
        vec![7, 8, 7, 11],
        vec![12, 13, 14],
        vec![13, 12, 15],
        vec![12, 13, 16],
    ];
    let mut rng = Rng(0xFEED_F00D_1234_5679);
    let rest: Vec<f32> = (0..20 * 3).map(|_| rng.coord()).collect();
    let frames = frames_of(&rest, 3, |t, v, p| {
        let s = (t * (v % 3)) as f32 / 16.0;
        [p[0] + s, p[1] - s / 2.0, p[2] + t as f32 / 8.0]
    });
    Sequence::from_frames(Connectivity::from_polygons(&faces), &frames).unwrap()
}

/// Octahedron, 3 frames, timing start 24 step 0.5.
fn octa_input() -> Sequence {
    let octa = Connectivity::from_triangles(&[
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ]);
    let rest = [
        1.0f32, 0., 0., -1., 0., 0., 0., 1., 0., 0., -1., 0., 0., 0., 1., 0., 0., -1.,
    ];
    let frames = frames_of(&rest, 3, |t, _, p| {
        let r = rotate(p, t);
        [r[0] * 1.1, r[1] / 3.0, r[2] + 1.0e-7 * t as f32]
    });
    Sequence::from_frames(octa, &frames)
        .unwrap()
        .with_timing(Some(Timing {
            start: 24.0,
            step: 0.5,
        }))
}

/// A fin (four triangles on one edge) and a vertex-touching fan, 3 frames.
fn fin_input() -> Sequence {
    let fin = Connectivity::from_triangles(&[
        [0, 1, 2],
        [1, 0, 3],
        [0, 1, 4],
        [1, 0, 5],
        [2, 6, 7],
        [2, 7, 8],
    ]);
    let mut rng = Rng(0x0DDB_A11C_AFE5_0001);
    let rest: Vec<f32> = (0..9 * 3).map(|_| rng.coord()).collect();
    let frames = frames_of(&rest, 3, |t, v, p| {
        let d = ((v * 7 + t * 3) % 5) as f32 / 64.0;
        [p[0] + d, p[1], p[2] - d]
    });
    Sequence::from_frames(fin, &frames).unwrap()
}

/// A 3x3 patch and four lone triangles (five components), 4 frames: frames 1-2 move
/// affinely (elp wins), frame 3 is unrelated to frame 2 (average wins).
fn components_input() -> Sequence {
    let mut tris = vec![[0u32, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
    tris.extend([[3, 4, 7], [3, 7, 6], [4, 5, 8], [4, 8, 7]]);
    for k in 0..4u32 {
        tris.push([9 + 3 * k, 10 + 3 * k, 11 + 3 * k]);
    }
    let mut rng = Rng(0xABCD_EF01_2345_6789);
    let rest: Vec<f32> = (0..21 * 3).map(|_| rng.coord()).collect();
    let fresh: Vec<f32> = (0..21 * 3).map(|_| rng.coord()).collect();
    let frames = frames_of(&rest, 4, |t, v, p| {
        if t == 3 {
            return [fresh[3 * v], fresh[3 * v + 1], fresh[3 * v + 2]];
        }
        let a = t as f32 / 4.0;
        [
            p[0] * (1.0 + a),
            p[1] + a * p[0],
            p[2] + ((v % 4) as f32) * a / 16.0,
        ]
    });
    Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap()
}

/// An 8x7 bumpy grid, 13 frames bending with period 4 while drifting: frames predict
/// best from four frames back (long-term references).
fn loop_input() -> Sequence {
    let (w, h) = (8u32, 7u32);
    let tris = grid_triangles(w, h);
    let rest = bumpy_grid(w, h, &mut Rng(0x05EE_D0F1_00F5_u64), 16.0);
    let bend = [0.0f32, 0.25, 0.5, 0.25];
    let frames = frames_of(&rest, 13, |t, _, p| {
        let b = bend[t % 4];
        // a bend that repeats every 4 frames, a drift that does not
        [p[0] + 0.0625 * t as f32, p[1], p[2] + b * p[0] * p[0]]
    });
    Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap()
}

/// A 9x6 bumpy grid bending quadratically in time while drifting, 10 frames (a smooth
/// deformation that second-order prediction follows).
fn bending_input() -> Sequence {
    let (w, h) = (9u32, 6u32);
    let tris = grid_triangles(w, h);
    let rest = bumpy_grid(w, h, &mut Rng(0x0D0E_0F10_1112_1314), 32.0);
    let frames = frames_of(&rest, 10, |t, _, p| {
        let b = 0.01 * (t * t) as f32;
        [
            p[0] + 0.03125 * t as f32,
            p[1] + b * p[0] * p[1],
            p[2] + b * p[0] * p[0],
        ]
    });
    Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap()
}

/// A 10 x 9 bumped grid drifting for 8 frames, each vertex at its own (spatially
/// incoherent) velocity: motion-vector averaging then leaves each vertex nearly the
/// same residual frame after frame, which the rANS coding's temporal shares remove.
fn drift_input() -> Sequence {
    let (w, h) = (10u32, 9u32);
    let mut rng = Rng(0x1010_1010_d71f_0001);
    let rest = bumpy_grid(w, h, &mut rng, 32.0);
    let velocity: Vec<[f32; 3]> = (0..w * h)
        .map(|_| [rng.coord() / 64.0, rng.coord() / 64.0, rng.coord() / 64.0])
        .collect();
    let frames = frames_of(&rest, 8, |t, v, p| {
        let d = velocity[v];
        let t = t as f32;
        [
            p[0] + t * d[0] + 0.03125 * t,
            p[1] + t * d[1],
            p[2] + t * d[2],
        ]
    });
    Sequence::from_frames(Connectivity::from_triangles(&grid_triangles(w, h)), &frames).unwrap()
}

/// A 9x8 bumpy grid whose patches turn about y by an angle growing along x and in time
/// (10 frames, where the rotation-compensated predictor wins), and the same followed by
/// its first 5 frames again.
fn rotation_inputs() -> (Sequence, Sequence) {
    let (w, h) = (9u32, 8u32);
    let tris = grid_triangles(w, h);
    let rest = bumpy_grid(w, h, &mut Rng(0x0707_0707_1234_5678), 32.0);
    let frames = frames_of(&rest, 10, |t, _, p| {
        // turn about y by an angle growing along x (a bend that rotates each patch);
        // cos and sin from the rational half-angle form, so that the input is the same
        // on every platform
        let u = 0.04 * t as f64 * f64::from(p[0]);
        let (c, s) = ((1.0 - u * u) / (1.0 + u * u), 2.0 * u / (1.0 + u * u));
        let (x, z) = (f64::from(p[0]), f64::from(p[2]));
        [
            (c * x + s * z) as f32 + 0.015625 * t as f32,
            p[1],
            (c * z - s * x) as f32,
        ]
    });
    let seq = Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap();
    let mut looped = frames.clone();
    looped.extend(frames[..5].iter().cloned());
    let looped = Sequence::from_frames(Connectivity::from_triangles(&tris), &looped).unwrap();
    (seq, looped)
}

/// A 12 x 10 grid, 30 frames of a travelling wave (written with + - * / only) while it
/// drifts: long enough for several key frames.
fn wave_input() -> Sequence {
    let (w, h) = (12u32, 10u32);
    let rest = bumpy_grid(w, h, &mut Rng(0x1000_0000_3a7e_0001), 64.0);
    let frames = frames_of(&rest, 30, |t, _, p| {
        // a parabola-shaped bump moving along x, period 24 frames
        let phase = (t % 24) as f32 / 16.0;
        let d = p[0] - phase;
        let bump = if d.abs() < 0.5 {
            (0.25 - d * d) / 2.0
        } else {
            0.0
        };
        [p[0] + 0.0078125 * t as f32, p[1], p[2] + bump]
    });
    Sequence::from_frames(Connectivity::from_triangles(&grid_triangles(w, h)), &frames).unwrap()
}

/// A 7 x 6 grid 100 apart, bumped by up to 8, flying 50 along x a frame with jitter of
/// up to 4 per coordinate, 8 frames: 958 wide, which at a step of 2^-16 is 93% of the
/// grid coding's 2^26 steps, with residuals of up to 2^18 steps.
fn wide_range_input() -> Sequence {
    let (w, h) = (7u32, 6u32);
    let mut rng = Rng(0x7717_de00_2a26_0001);
    let rest: Vec<f32> = (0..w * h)
        .flat_map(|v| {
            let (x, y) = ((v % w) as f32 * 100.0, (v / w) as f32 * 100.0);
            [x, y, rng.coord() * 8.0]
        })
        .collect();
    let jitter: Vec<f32> = (0..rest.len() * 8).map(|_| rng.coord() * 4.0).collect();
    let frames = frames_of(&rest, 8, |t, v, p| {
        let j = &jitter[(t * rest.len() + v * 3)..];
        [p[0] + 50.0 * t as f32 + j[0], p[1] + j[1], p[2] + j[2]]
    });
    Sequence::from_frames(Connectivity::from_triangles(&grid_triangles(w, h)), &frames).unwrap()
}

/// The step of [`wide_range_input`]'s golden file.
const WIDE_STEP: f64 = 1.0 / 65536.0;
// ---------------------------------------------------------------------------------
// the cases

/// What a grid-coded (fast profile) file must hold somewhere (read from each frame
/// payload's first byte, the mode: bits 0-1 the prediction, 0 spatial, 1 temporal with
/// a distance (a varint after the byte), 2 second order; bit 2 the frame sends its
/// tables).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GridUse {
    /// A spatial frame that is not its segment's first (which always is).
    SpatialLater,
    /// A temporal frame from the previous frame.
    Temporal,
    /// A temporal frame from an older one.
    Older,
    /// A second-order frame.
    SecondOrder,
    /// A frame after its segment's first that sends its tables (the first always does).
    SentLater,
    /// A frame that derives its tables from the previous frame's.
    Derived,
}

struct Case {
    name: &'static str,
    comment: &'static str,
    seq: Sequence,
    options: EncodeOptions,
    /// Predictors that must code at least one frame of the file (what the case is for).
    uses: &'static [Predictor],
    /// For a grid-coded file: what it must hold.
    grid: &'static [GridUse],
}

impl Case {
    fn is_grid(&self) -> bool {
        self.options.frame_coding == FrameCoding::Grid
            && self.options.quantisation != Quantisation::Lossless
    }
    /// The faces a decoder needs from outside (external connectivity), else `None`.
    fn external_faces(&self) -> Option<&Connectivity> {
        self.options
            .external_connectivity
            .then(|| self.seq.connectivity())
    }
}

fn case(
    name: &'static str,
    comment: &'static str,
    seq: Sequence,
    options: EncodeOptions,
    uses: &'static [Predictor],
) -> Case {
    Case {
        name,
        comment,
        seq,
        options,
        uses,
        grid: &[],
    }
}

fn grid_case(
    name: &'static str,
    comment: &'static str,
    seq: Sequence,
    options: EncodeOptions,
    grid: &'static [GridUse],
) -> Case {
    assert_eq!(options.frame_coding, FrameCoding::Grid, "{name}");
    Case {
        name,
        comment,
        seq,
        options,
        uses: &[],
        grid,
    }
}

fn fixed(q: Quantisation, p: Predictor) -> EncodeOptions {
    EncodeOptions {
        quantisation: q,
        predictor: PredictorChoice::Fixed(p),
        ..EncodeOptions::default()
    }
}

/// The 1.0 cases.
fn cases_1_0() -> Vec<Case> {
    use Predictor::*;
    let d = EncodeOptions::default;
    let (turning, turning_loop) = rotation_inputs();
    vec![
        // the default encoder
        case("default_grid.dmc", "6x5 bumpy grid, 2 frames rotating and 2 jittering, the default encoder of 1.0", grid_input(), d(), &[MultiParallelogram]),
        case("default_polygons.dmc", "quad/pentagon/hexagon, duplicate, degenerate and non-manifold faces, vertices 17-19 unreferenced, 3 frames, the default encoder", polygons_input(), d(), &[]),
        case("default_components.dmc", "3x3 patch and four lone triangles (five components), 3 frames of affine motion and one unrelated frame, the default encoder", components_input(), d(), &[]),
        case("default_loop.dmc", "8x7 bumpy grid, 13 frames bending with period 4 while drifting, the default encoder (long-term references)", loop_input(), d(), &[]),
        case("default_bending.dmc", "9x6 bumpy grid bending quadratically in time while drifting, 10 frames, the default encoder (mvavg2 wins)", bending_input(), d(), &[Mvavg2]),
        case("default_turning.dmc", "9x8 bumpy grid turning about y by an angle growing along x and in time, 10 frames, the default encoder (mvrot-fast wins)", turning.clone(), d(), &[MvrotFast]),
        case("default_drift.dmc", "10x9 bumped grid drifting at per-vertex velocities, 8 frames, the default encoder (temporal shares)", drift_input(), d(), &[]),
        // the paper's setup
        case("paper_grid.dmc", "default_grid.dmc's input, EncodeOptions::paper() (auto over angle and mvavg, parallelogram, residual coding v1, nearest-index rounding)", grid_input(), EncodeOptions::paper(), &[Parallelogram, Angle, Mvavg]),
        case("paper_polygons.dmc", "default_polygons.dmc's input, EncodeOptions::paper()", polygons_input(), EncodeOptions::paper(), &[Parallelogram]),
        // lossless, reorder
        case("lossless_octa.dmc", "octahedron, 3 frames, Lossless, timing start 24 step 0.5", octa_input(), EncodeOptions { quantisation: Quantisation::Lossless, ..d() }, &[]),
        case("reorder_components.dmc", "default_components.dmc's input, the default encoder with reorder", components_input(), EncodeOptions { order: dynmesh::Order::Free, ..d() }, &[]),
        case("order_vertices_components.dmc", "default_components.dmc's input, the default encoder with Order::Vertices (the vertex map only)", components_input(), EncodeOptions { order: dynmesh::Order::Vertices, ..d() }, &[]),
        case("order_vertices_polygons.dmc", "default_polygons.dmc's input, the default encoder with Order::Vertices", polygons_input(), EncodeOptions { order: dynmesh::Order::Vertices, ..d() }, &[]),
        // each fixed predictor
        case("fixed_parallelogram_fin.dmc", "default_fin.dmc's input, Fixed(Parallelogram), Bits(8)", fin_input(), fixed(Quantisation::Bits(8), Parallelogram), &[Parallelogram]),
        case("fixed_average_components.dmc", "default_components.dmc's input, Fixed(Average), Step(0.0005)", components_input(), fixed(Quantisation::Step(0.0005), Average), &[Average]),
        case("fixed_multi_parallelogram_grid.dmc", "default_grid.dmc's input, Fixed(MultiParallelogram), Bits(12)", grid_input(), fixed(Quantisation::Bits(12), MultiParallelogram), &[MultiParallelogram]),
        case("fixed_elp_components.dmc", "default_components.dmc's input, Fixed(Elp) with spatial_predictor Average, Step(0.0005), residual coding v1", components_input(), EncodeOptions { spatial_predictor: Average, residual_coding: ResidualCoding::V1, ..fixed(Quantisation::Step(0.0005), Elp) }, &[Average, Elp]),
        case("fixed_mvavg_polygons.dmc", "default_polygons.dmc's input, Fixed(Mvavg), Step(0.001)", polygons_input(), fixed(Quantisation::Step(0.001), Mvavg), &[Mvavg]),
        case("fixed_angle_tetra.dmc", "tetrahedron, 2 frames of rigid motion, Fixed(Angle), Bits(10), spatial_predictor Parallelogram", tetra_input(), EncodeOptions { spatial_predictor: Parallelogram, ..fixed(Quantisation::Bits(10), Angle) }, &[Parallelogram, Angle]),
        case("fixed_mvavg2_bending.dmc", "default_bending.dmc's input, Fixed(Mvavg2) (frame 1 mvavg), Bits(14)", bending_input(), fixed(Quantisation::Bits(14), Mvavg2), &[Mvavg, Mvavg2]),
        case("fixed_mvrot_fast_turning.dmc", "default_turning.dmc's input, Fixed(MvrotFast), Bits(14), residual coding v1, reference window 1", turning, EncodeOptions { residual_coding: ResidualCoding::V1, reference_window: 1, ..fixed(Quantisation::Bits(14), MvrotFast) }, &[MvrotFast]),
        // key frames
        case("keyframes_4_turning_loop.dmc", "the turning grid then its first 5 frames again (15 frames), the default encoder with a key frame every 4 frames and the seek index", turning_loop.clone(), EncodeOptions { keyframe_interval: KeyframeInterval::Frames(4), ..d() }, &[]),
        case("keyframes_4_turning_loop_no_index.dmc", "keyframes_4_turning_loop.dmc's input and options without the seek index", turning_loop, EncodeOptions { keyframe_interval: KeyframeInterval::Frames(4), index: false, ..d() }, &[]),
        case("keyframes_3_loop_paper.dmc", "default_loop.dmc's input, EncodeOptions::paper() with a key frame every 3 frames", loop_input(), EncodeOptions { keyframe_interval: KeyframeInterval::Frames(3), ..EncodeOptions::paper() }, &[]),
        case("keyframes_every_frame_drift.dmc", "default_drift.dmc's input, the default encoder with every frame a key frame", drift_input(), EncodeOptions { keyframe_interval: KeyframeInterval::Frames(1), ..d() }, &[MultiParallelogram]),
        // timing and frame rate
        case("timing_24fps_wave.dmc", "12x10 grid, a travelling bump over 30 frames, timing start 1 step 1/24, frame rate 24, the default encoder with key frames every 0.25 s (6 frames)", wave_input().with_timing(Some(Timing { start: 1.0, step: 1.0 / 24.0 })).with_frame_rate(Some(24.0)), EncodeOptions { keyframe_interval: KeyframeInterval::Seconds(0.25), ..d() }, &[]),
    ]
}

/// The 1.1 cases: external connectivity, and the fast profile (the grid coding).
fn cases_1_1() -> Vec<Case> {
    use GridUse::*;
    let d = EncodeOptions::default;
    // the grid files were made before the fast profile had its rate-distortion choice
    // and kept the vertex order only: the nearest residuals (`rdo: false`) and the
    // whole order (`Order::Full`); fast_rdo_drift.dmc has the choice, and
    // fast_vertices_drift.dmc is the fast profile as it is now
    let fast = || EncodeOptions {
        rdo: false,
        order: dynmesh::Order::Full,
        ..EncodeOptions::fast()
    };
    let external = |o: EncodeOptions| EncodeOptions {
        external_connectivity: true,
        ..o
    };
    let (turning, turning_loop) = rotation_inputs();
    vec![
        // external connectivity: the faces in the sidecar <name>.faces
        case("external_grid.dmc", "default_grid.dmc's input (triangles), the default encoder with external connectivity", grid_input(), external(d()), &[]),
        case("external_polygons.dmc", "default_polygons.dmc's input (polygons, duplicate, degenerate and non-manifold faces, unreferenced vertices), the default encoder with external connectivity", polygons_input(), external(d()), &[]),
        case("external_components.dmc", "default_components.dmc's input (five components), the default encoder with external connectivity and reorder (which it ignores: the input's vertex order)", components_input(), external(EncodeOptions { order: dynmesh::Order::Free, ..d() }), &[]),
        case("external_lossless_octa.dmc", "lossless_octa.dmc's input, Lossless with external connectivity", octa_input(), external(EncodeOptions { quantisation: Quantisation::Lossless, ..d() }), &[]),
        // the fast profile
        grid_case("fast_grid.dmc", "default_grid.dmc's input, the fast profile (EncodeOptions::fast(): grid coding, 12 bits)", grid_input(), fast(), &[Temporal, SecondOrder, Derived]),
        grid_case("fast_components.dmc", "default_components.dmc's input, the fast profile (lone triangles: positions without coded neighbours; frame 3, unrelated to frame 2, spatial)", components_input(), fast(), &[SpatialLater, SecondOrder, SentLater]),
        grid_case("fast_loop.dmc", "default_loop.dmc's input, the fast profile (frames from two frames back, alternating with second order)", loop_input(), fast(), &[Older, SecondOrder]),
        grid_case("fast_turning.dmc", "default_turning.dmc's input, the fast profile (second order)", turning, fast(), &[SecondOrder, SentLater]),
        grid_case("fast_bending.dmc", "default_bending.dmc's input, the fast profile (second order)", bending_input(), fast(), &[SecondOrder, Derived]),
        grid_case("fast_drift.dmc", "default_drift.dmc's input, the fast profile", drift_input(), fast(), &[SecondOrder, Derived]),
        grid_case("fast_polygons.dmc", "default_polygons.dmc's input, the fast profile", polygons_input(), fast(), &[Temporal, SecondOrder]),
        grid_case("fast_keyframes_4_turning_loop.dmc", "keyframes_4_turning_loop.dmc's input, the fast profile with a key frame every 4 frames and the seek index", turning_loop.clone(), EncodeOptions { keyframe_interval: KeyframeInterval::Frames(4), ..fast() }, &[Older, SentLater]),
        grid_case("fast_keyframes_4_turning_loop_no_index.dmc", "fast_keyframes_4_turning_loop.dmc's input and options without the seek index", turning_loop, EncodeOptions { keyframe_interval: KeyframeInterval::Frames(4), index: false, ..fast() }, &[Older, SentLater]),
        grid_case("fast_timing_24fps_wave.dmc", "timing_24fps_wave.dmc's input (timing start 1 step 1/24, frame rate 24), the fast profile with key frames every 0.25 s (6 frames)", wave_input().with_timing(Some(Timing { start: 1.0, step: 1.0 / 24.0 })).with_frame_rate(Some(24.0)), EncodeOptions { keyframe_interval: KeyframeInterval::Seconds(0.25), ..fast() }, &[SecondOrder, SentLater, Derived]),
        grid_case("fast_bits_8_drift.dmc", "default_drift.dmc's input, the fast profile at 8 bits", drift_input(), EncodeOptions { quantisation: Quantisation::Bits(8), ..fast() }, &[SentLater, Derived]),
        grid_case("fast_bits_16_bending.dmc", "default_bending.dmc's input, the fast profile at 16 bits", bending_input(), EncodeOptions { quantisation: Quantisation::Bits(16), ..fast() }, &[Derived]),
        grid_case("fast_wide_range.dmc", "7x6 grid 958 wide at step 2^-16 (93% of the grid coding's 2^26 steps), jumping 50 a frame with jitter of up to 4 (residuals of up to 2^18 steps: raw bits), the fast profile", wide_range_input(), EncodeOptions { quantisation: Quantisation::Step(WIDE_STEP), ..fast() }, &[Temporal, Derived]),
        grid_case("fast_external_drift.dmc", "default_drift.dmc's input, the fast profile with external connectivity", drift_input(), external(fast()), &[SecondOrder]),
        grid_case("fast_rdo_drift.dmc", "default_drift.dmc's input, the fast profile with its rate-distortion choice (EncodeOptions::fast() since the encoder has it: residuals within one step)", drift_input(), EncodeOptions { order: dynmesh::Order::Full, ..EncodeOptions::fast() }, &[SecondOrder, Derived]),
        grid_case("fast_vertices_drift.dmc", "default_drift.dmc's input, EncodeOptions::fast() with the vertex order only (its default since session 19: the faces in the coder's order) and the rate-distortion choice", drift_input(), EncodeOptions::fast(), &[SecondOrder, Derived]),
    ]
}

// ---------------------------------------------------------------------------------
// the manifest: a tiny JSON reader (objects, arrays, strings; numbers, true, false and
// null are skipped as opaque tokens)

#[derive(Debug, Clone, PartialEq)]
enum Json {
    Str(String),
    Arr(Vec<Json>),
    Obj(Vec<(String, Json)>),
    Other(String),
}

impl Json {
    fn get(&self, key: &str) -> Option<&Json> {
        match self {
            Json::Obj(fields) => fields.iter().find(|f| f.0 == key).map(|f| &f.1),
            _ => None,
        }
    }
    fn str(&self) -> Option<&str> {
        match self {
            Json::Str(s) => Some(s),
            _ => None,
        }
    }
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> Result<(), String> {
        self.ws();
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            Ok(())
        } else {
            Err(format!("expected '{}' at byte {}", c as char, self.i))
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.i).copied()
    }
    fn string(&mut self) -> Result<String, String> {
        self.eat(b'"')?;
        let mut out = Vec::new();
        loop {
            match self.s.get(self.i) {
                None => return Err("unterminated string".into()),
                Some(b'"') => {
                    self.i += 1;
                    return String::from_utf8(out).map_err(|e| e.to_string());
                }
                Some(b'\\') => {
                    match self.s.get(self.i + 1) {
                        Some(&c @ (b'"' | b'\\')) => out.push(c),
                        _ => return Err(format!("unsupported escape at byte {}", self.i)),
                    }
                    self.i += 2;
                }
                Some(&c) => {
                    out.push(c);
                    self.i += 1;
                }
            }
        }
    }
    fn value(&mut self) -> Result<Json, String> {
        match self.peek() {
            Some(b'"') => self.string().map(Json::Str),
            Some(b'[') => {
                self.i += 1;
                let mut items = Vec::new();
                if self.peek() == Some(b']') {
                    self.i += 1;
                    return Ok(Json::Arr(items));
                }
                loop {
                    items.push(self.value()?);
                    if self.peek() == Some(b',') {
                        self.i += 1;
                    } else {
                        self.eat(b']')?;
                        return Ok(Json::Arr(items));
                    }
                }
            }
            Some(b'{') => {
                self.i += 1;
                let mut fields = Vec::new();
                if self.peek() == Some(b'}') {
                    self.i += 1;
                    return Ok(Json::Obj(fields));
                }
                loop {
                    let k = self.string()?;
                    self.eat(b':')?;
                    fields.push((k, self.value()?));
                    if self.peek() == Some(b',') {
                        self.i += 1;
                    } else {
                        self.eat(b'}')?;
                        return Ok(Json::Obj(fields));
                    }
                }
            }
            Some(_) => {
                let start = self.i;
                while self.i < self.s.len() && !b",]} \t\r\n".contains(&self.s[self.i]) {
                    self.i += 1;
                }
                if start == self.i {
                    return Err(format!(
                        "unexpected '{}' at byte {start}",
                        self.s[start] as char
                    ));
                }
                Ok(Json::Other(
                    String::from_utf8_lossy(&self.s[start..self.i]).into_owned(),
                ))
            }
            None => Err("unexpected end".into()),
        }
    }
}

fn parse_json(text: &str) -> Result<Json, String> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    let v = p.value()?;
    p.ws();
    if p.i != p.s.len() {
        return Err(format!("trailing data at byte {}", p.i));
    }
    Ok(v)
}

#[derive(Debug, Clone, PartialEq)]
struct Entry {
    name: String,
    hash: String,
    comment: String,
}

fn read_manifest(folder: &Folder) -> Vec<Entry> {
    let path = folder.dir().join("manifest.json");
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let json = parse_json(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let Some(Json::Arr(files)) = json.get("files") else {
        panic!("{} has no \"files\" array", path.display());
    };
    files
        .iter()
        .map(|f| {
            let field = |k: &str| {
                f.get(k)
                    .and_then(Json::str)
                    .unwrap_or_else(|| panic!("manifest entry {f:?} lacks string \"{k}\""))
                    .to_string()
            };
            Entry {
                name: field("name"),
                hash: field("hash"),
                comment: field("comment"),
            }
        })
        .collect()
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

fn write_manifest(entries: &[Entry]) -> String {
    let mut out = String::from("{\n  \"files\": [\n");
    for (i, e) in entries.iter().enumerate() {
        out.push_str(&format!(
            "    {{ \"name\": \"{}\", \"hash\": \"{}\", \"comment\": \"{}\" }}{}\n",
            escape(&e.name),
            escape(&e.hash),
            escape(&e.comment),
            if i + 1 < entries.len() { "," } else { "" }
        ));
    }
    out.push_str("  ]\n}\n");
    out
}

#[test]
fn manifest_parser_reads_what_the_generator_writes() {
    let entries = vec![
        Entry {
            name: "a.dmc".into(),
            hash: "0123456789abcdef".into(),
            comment: "with \"quotes\" and \\ backslash".into(),
        },
        Entry {
            name: "b.dmc".into(),
            hash: "fedcba9876543210".into(),
            comment: String::new(),
        },
    ];
    let text = write_manifest(&entries);
    let json = parse_json(&text).unwrap();
    let Some(Json::Arr(files)) = json.get("files") else {
        panic!()
    };
    assert_eq!(files.len(), 2);
    assert_eq!(
        files[0].get("comment").and_then(Json::str),
        Some(entries[0].comment.as_str())
    );
    assert!(parse_json("{\"files\": [1, 2,]}").is_err());
    assert!(parse_json("{\"x\": \"\\n\"}").is_err());
}

// ---------------------------------------------------------------------------------
// reading the files

/// The sidecar of a golden file of external connectivity: `<name>.faces`.
fn sidecar_name(name: &str) -> String {
    format!("{}.faces", name.strip_suffix(".dmc").unwrap_or(name))
}

/// Faces as a sidecar holds them: for every face its size, then its vertex indices,
/// each a `u32` little-endian (part 2 of the hash's byte string).
fn faces_bytes(c: &Connectivity) -> Vec<u8> {
    let mut out = Vec::new();
    for f in c.faces() {
        out.extend((f.len() as u32).to_le_bytes());
        for &i in f {
            out.extend(i.to_le_bytes());
        }
    }
    out
}

fn parse_faces(bytes: &[u8]) -> Result<Connectivity, String> {
    if !bytes.len().is_multiple_of(4) {
        return Err(format!(
            "{} bytes is not a whole number of u32s",
            bytes.len()
        ));
    }
    let words: Vec<u32> = bytes
        .chunks_exact(4)
        .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        .collect();
    let (mut faces, mut at) = (Vec::new(), 0);
    while at < words.len() {
        let size = words[at] as usize;
        if size == 0 || at + 1 + size > words.len() {
            return Err(format!("face {} of size {size} at word {at}", faces.len()));
        }
        faces.push(words[at + 1..at + 1 + size].to_vec());
        at += 1 + size;
    }
    Ok(Connectivity::from_polygons(&faces))
}

/// A listed golden file: its bytes, pinned hash, and the faces of its sidecar if it has
/// one.
struct Golden {
    /// `<version>/<name>`, for messages.
    path: String,
    name: String,
    hash: String,
    comment: String,
    bytes: Vec<u8>,
    faces: Option<Connectivity>,
}

fn goldens(folder: &Folder) -> Vec<Golden> {
    read_manifest(folder)
        .into_iter()
        .map(|e| {
            let dir = folder.dir();
            let path = format!("{}/{}", folder.version, e.name);
            let bytes = fs::read(dir.join(&e.name)).unwrap_or_else(|err| panic!("{path}: {err}"));
            let sidecar = dir.join(sidecar_name(&e.name));
            let faces = sidecar.exists().then(|| {
                let b = fs::read(&sidecar).unwrap();
                parse_faces(&b).unwrap_or_else(|err| panic!("{}: {err}", sidecar.display()))
            });
            Golden {
                path,
                name: e.name,
                hash: e.hash,
                comment: e.comment,
                bytes,
                faces,
            }
        })
        .collect()
}

/// The golden file of `case` in `folder`, if it has been made.
fn golden_of(folder: &Folder, case: &Case) -> Option<Golden> {
    goldens(folder).into_iter().find(|g| g.name == case.name)
}

fn open<'a>(
    bytes: &'a [u8],
    faces: Option<&Connectivity>,
    options: &DecodeOptions,
) -> Result<Decoder<'a>, DecodeError> {
    match faces {
        Some(f) => Decoder::with_connectivity(bytes, options, f.clone()),
        None => Decoder::new(bytes, options),
    }
}

fn decode_any(
    bytes: &[u8],
    faces: Option<&Connectivity>,
    options: &DecodeOptions,
) -> Result<Sequence, DecodeError> {
    match faces {
        Some(f) => decode_with_connectivity(bytes, options, f.clone()),
        None => decode(bytes, options),
    }
}

impl Golden {
    fn decoder(&self) -> Decoder<'_> {
        open(&self.bytes, self.faces.as_ref(), &DecodeOptions::default())
            .unwrap_or_else(|err| panic!("{}: {err}", self.path))
    }

    fn decode(&self, options: &DecodeOptions) -> Sequence {
        decode_any(&self.bytes, self.faces.as_ref(), options)
            .unwrap_or_else(|err| panic!("{}: no longer decodes: {err}", self.path))
    }

    /// Every frame, front to back, through [`Decoder::next_frame_into`], with each
    /// frame's predictor and reference distance.
    fn frames_front_to_back(&self) -> (Vec<Vec<f32>>, Vec<Option<Predictor>>, Vec<usize>) {
        let mut dec = self.decoder();
        let mut buf = vec![0.0f32; dec.frame_len()];
        let (mut frames, mut predictors, mut references) = (Vec::new(), Vec::new(), Vec::new());
        while dec.next_frame_into(&mut buf).unwrap() {
            frames.push(buf.clone());
            predictors.push(dec.last_predictor());
            references.push(dec.last_reference().unwrap_or(1));
        }
        (frames, predictors, references)
    }

    /// The push decoder fed the file in pieces of `piece` bytes: the frames, then the
    /// end.
    fn pushed(&self, piece: usize) -> Vec<Vec<f32>> {
        let options = DecodeOptions::default();
        let mut dec = match &self.faces {
            Some(f) => StreamDecoder::with_connectivity(&options, f.clone()),
            None => StreamDecoder::new(&options),
        };
        let bytes = &self.bytes;
        let mut out = Vec::new();
        let mut pos = 0;
        loop {
            match dec.poll().unwrap() {
                Poll::Frame(f) => out.push(f.to_vec()),
                Poll::End => return out,
                Poll::NeedMoreData if pos < bytes.len() => {
                    let n = piece.min(bytes.len() - pos);
                    dec.push(&bytes[pos..pos + n]);
                    pos += n;
                }
                Poll::NeedMoreData => dec.finish_input(),
            }
        }
    }
}

fn bits(frame: &[f32]) -> Vec<u32> {
    frame.iter().map(|x| x.to_bits()).collect()
}

fn varint(p: &[u8], at: &mut usize) -> usize {
    let (mut v, mut shift) = (0usize, 0);
    loop {
        let b = p[*at];
        *at += 1;
        v |= usize::from(b & 0x7f) << shift;
        shift += 7;
        if b & 0x80 == 0 {
            return v;
        }
    }
}

/// The chunks of a stream: (type, payload).
fn chunks(bytes: &[u8]) -> Vec<([u8; 4], &[u8])> {
    let mut at = 10;
    let mut out = Vec::new();
    while at + 12 <= bytes.len() {
        let kind: [u8; 4] = bytes[at..at + 4].try_into().unwrap();
        let len = u32::from_le_bytes(bytes[at + 4..at + 8].try_into().unwrap()) as usize;
        out.push((kind, &bytes[at + 8..at + 8 + len]));
        at += 12 + len;
    }
    assert_eq!(at, bytes.len());
    out
}

/// The frame groups of a stream: (first frame, frame payloads).
fn groups(bytes: &[u8]) -> Vec<(usize, Vec<&[u8]>)> {
    chunks(bytes)
        .into_iter()
        .filter(|c| &c.0 == b"FGRP")
        .map(|(_, p)| {
            let mut at = 0;
            let first = varint(p, &mut at);
            let count = varint(p, &mut at);
            let frames = (0..count)
                .map(|_| {
                    let len = varint(p, &mut at);
                    at += len;
                    &p[at - len..at]
                })
                .collect();
            assert_eq!(at, p.len());
            (first, frames)
        })
        .collect()
}

// ---------------------------------------------------------------------------------
// the tests

#[test]
fn golden_streams_decode_to_pinned_hashes() {
    for folder in &FOLDERS {
        let files = goldens(folder);
        assert!(
            folder.files.contains(&files.len()),
            "{}: the manifest lists {} files",
            folder.version,
            files.len()
        );
        for g in &files {
            assert_eq!(g.hash.len(), 16, "{}: hash {:?}", g.path, g.hash);
            assert!(!g.comment.is_empty(), "{}: empty comment", g.path);
            for threads in [1, 2, 4] {
                let seq = g.decode(&DecodeOptions {
                    threads,
                    ..DecodeOptions::default()
                });
                assert_eq!(
                    hash_sequence(&seq),
                    g.hash,
                    "{} ({threads} threads): decodes to different data than when it was \
                     pinned: a decoder change broke format compatibility (do NOT update the \
                     hash; fix the decoder, or make it a new format version)",
                    g.path
                );
            }

            // the frame-by-frame decoder agrees
            let dec = g.decoder();
            let (frames, _, _) = g.frames_front_to_back();
            let refs: Vec<&[f32]> = frames.iter().map(Vec::as_slice).collect();
            let streamed = hash_parts(
                dec.header().vertex_count as usize,
                dec.connectivity(),
                &refs,
            );
            assert_eq!(streamed, g.hash, "{}: frame-by-frame decoder", g.path);
            // and so does the push decoder, whatever the pieces
            for piece in [1, 7, 100, g.bytes.len()] {
                let got = g.pushed(piece);
                assert_eq!(got, frames, "{}: pushed in pieces of {piece}", g.path);
            }
        }
    }
}

#[test]
fn golden_directories_hold_only_listed_files() {
    for folder in &FOLDERS {
        let listed: Vec<String> = read_manifest(folder).into_iter().map(|e| e.name).collect();
        let mut seen = std::collections::HashSet::new();
        for n in &listed {
            assert!(
                seen.insert(n.clone()),
                "{}/{n} listed twice",
                folder.version
            );
            assert!(n.ends_with(".dmc"), "{}/{n}", folder.version);
        }
        let sidecars: Vec<String> = listed.iter().map(|n| sidecar_name(n)).collect();
        for entry in fs::read_dir(folder.dir()).unwrap() {
            let name = entry.unwrap().file_name().into_string().unwrap();
            assert!(
                name == "manifest.json" || listed.contains(&name) || sidecars.contains(&name),
                "{}/{name} is neither in manifest.json nor the faces of a file there",
                folder.version
            );
        }
        // the sidecars are exactly those of the files of external connectivity, and hold
        // the faces the file was made with
        for case in (folder.cases)() {
            let sidecar = folder.dir().join(sidecar_name(case.name));
            match case.external_faces() {
                Some(faces) if folder.dir().join(case.name).exists() => {
                    let stored =
                        fs::read(&sidecar).unwrap_or_else(|e| panic!("{}: {e}", sidecar.display()));
                    assert!(stored == faces_bytes(faces), "{}", sidecar.display());
                }
                Some(_) => {}
                None => assert!(!sidecar.exists(), "{}", sidecar.display()),
            }
        }
    }
}

#[test]
fn golden_streams_match_their_generated_inputs() {
    // what the files decode to is close to what they were made from: checks the pinned
    // data is right, not only unchanged (independent of the encoder version)
    for folder in &FOLDERS {
        for case in (folder.cases)() {
            let Some(g) = golden_of(folder, &case) else {
                continue;
            };
            let back = g.decode(&DecodeOptions::default());
            let external = case.options.external_connectivity;
            // with reorder the decoded vertices are renumbered: compare with the input
            // renumbered the way the encoder reports (external connectivity keeps the
            // input's order)
            let input = if case.options.order == dynmesh::Order::Free && !external {
                let (_, stats) = dynmesh::Encoder::new(&case.options)
                    .encode(&case.seq)
                    .unwrap();
                dynmesh::reorder_vertices(&case.seq, &stats.vertex_map, back.connectivity().clone())
                    .unwrap()
            } else {
                case.seq.clone()
            };
            if case.options.order == dynmesh::Order::Vertices && !external {
                // the same faces, in the coder's order and each from its first slot
                let sorted = |c: &Connectivity| {
                    let mut f: Vec<Vec<u32>> = c
                        .faces()
                        .map(|f| {
                            let r = (0..f.len()).min_by_key(|&i| f[i]).unwrap_or(0);
                            f[r..].iter().chain(&f[..r]).copied().collect()
                        })
                        .collect();
                    f.sort();
                    f
                };
                assert_eq!(
                    sorted(back.connectivity()),
                    sorted(input.connectivity()),
                    "{}",
                    g.path
                );
            } else {
                assert_eq!(back.connectivity(), input.connectivity(), "{}", g.path);
            }
            assert_eq!(back.frame_count(), input.frame_count(), "{}", g.path);
            assert_eq!(back.timing(), case.seq.timing(), "{}", g.path);
            assert_eq!(back.frame_rate(), case.seq.frame_rate(), "{}", g.path);
            let step = g.decoder().header().step;
            // half a step, or one with the rate-distortion optimisation (which the
            // predictive frames' v1 residual coding does not have)
            let bound = if case.options.rdo
                && (case.options.residual_coding != ResidualCoding::V1 || case.is_grid())
            {
                step
            } else {
                step / 2.0
            };
            for (&a, &b) in input.positions().iter().zip(back.positions()) {
                // (the output's rounding to f32 is relative to the decoded value)
                let tol = bound + 2.0 * f64::from(f32::EPSILON) * f64::from(a.abs().max(b.abs()));
                assert!(
                    (f64::from(a) - f64::from(b)).abs() <= tol,
                    "{}: {b} vs {a}",
                    g.path
                );
            }
        }
    }
}

#[test]
fn golden_every_case_has_a_file() {
    for folder in &FOLDERS {
        let listed: Vec<String> = read_manifest(folder).into_iter().map(|e| e.name).collect();
        let mut names = std::collections::HashSet::new();
        for case in (folder.cases)() {
            assert!(names.insert(case.name), "{}: two cases named so", case.name);
            assert!(
                listed.iter().any(|n| n == case.name),
                "golden case {}/{} has no file yet: run `cargo test -p dynmesh --test golden \
                 -- --ignored golden_generate_missing_files` and commit the result",
                folder.version,
                case.name
            );
        }
    }
}

#[test]
fn golden_reencoding_is_byte_identical() {
    let mut changed = Vec::new();
    for folder in &FOLDERS {
        for case in (folder.cases)() {
            let excused = folder
                .reencoded_differently
                .iter()
                .any(|&(name, _)| name == case.name);
            let Ok(stored) = fs::read(folder.dir().join(case.name)) else {
                continue;
            };
            let now = encode(&case.seq, &case.options).unwrap();
            if now != stored && !excused {
                changed.push(format!(
                    "{}/{} ({} bytes stored, {} bytes now)",
                    folder.version,
                    case.name,
                    stored.len(),
                    now.len()
                ));
            }
            // the list stays exact: a listed file must really have changed
            assert!(
                now != stored || !excused,
                "{}/{} re-encodes byte for byte: remove it from reencoded_differently",
                folder.version,
                case.name
            );
            // and the encoder's threads do not change the stream
            let one = encode(
                &case.seq,
                &EncodeOptions {
                    threads: 1,
                    ..case.options.clone()
                },
            )
            .unwrap();
            assert_eq!(one, now, "{}/{}: one thread", folder.version, case.name);
        }
    }
    assert!(
        changed.is_empty(),
        "the encoder no longer reproduces these golden files byte for byte: {changed:?}.\n\
         This is allowed (the encoder may change; only what existing files DECODE to is \
         pinned), but it means the encoder changed. Do not regenerate or edit the existing \
         files or their hashes. If the new output should be pinned as well, add new cases \
         under NEW names in tests/golden.rs and run the generator \
         (`cargo test -p dynmesh --test golden -- --ignored golden_generate_missing_files`); \
         then list the old names in the folder's reencoded_differently, with why."
    );
}

/// Writes golden files that do not exist yet, in every folder, and appends their
/// manifest entries (and the faces sidecars of files of external connectivity). Never
/// rewrites an existing file or entry.
#[test]
#[ignore = "generator: run by hand to add new golden files"]
fn golden_generate_missing_files() {
    for folder in &FOLDERS {
        let dir = folder.dir();
        fs::create_dir_all(&dir).unwrap();
        let manifest = dir.join("manifest.json");
        let mut entries = if manifest.exists() {
            read_manifest(folder)
        } else {
            Vec::new()
        };
        let before = entries.len();
        for case in (folder.cases)() {
            let path = dir.join(case.name);
            let sidecar = dir.join(sidecar_name(case.name));
            let listed = entries.iter().any(|e| e.name == case.name);
            match (path.exists(), listed) {
                (true, true) => continue,
                (true, false) | (false, true) => panic!(
                    "{}/{}: file and manifest disagree (one exists without the other); fix \
                     by hand",
                    folder.version, case.name
                ),
                (false, false) => {}
            }
            assert!(
                !sidecar.exists(),
                "{}: a sidecar without its file; fix by hand",
                sidecar.display()
            );
            let bytes = encode(&case.seq, &case.options).unwrap();
            let faces = case.external_faces();
            let back = decode_any(&bytes, faces, &DecodeOptions::default()).unwrap();
            fs::write(&path, &bytes).unwrap();
            if let Some(f) = faces {
                fs::write(&sidecar, faces_bytes(f)).unwrap();
                println!("wrote {}", sidecar.display());
            }
            entries.push(Entry {
                name: case.name.to_string(),
                hash: hash_sequence(&back),
                comment: case.comment.to_string(),
            });
            println!("wrote {} ({} bytes)", path.display(), bytes.len());
        }
        if entries.len() > before || !manifest.exists() {
            fs::write(&manifest, write_manifest(&entries)).unwrap();
        }
    }
}

#[test]
fn golden_files_carry_their_folders_version() {
    for folder in &FOLDERS {
        for g in goldens(folder) {
            assert_eq!(&g.bytes[8..10], &folder.code.to_le_bytes(), "{}", g.path);
            let (version, _) = dynmesh::inspect(&g.bytes).unwrap();
            assert_eq!(version, folder.code, "{}", g.path);
        }
    }
}

#[test]
fn golden_streams_use_the_codings_and_predictors_they_claim() {
    for folder in &FOLDERS {
        for case in (folder.cases)() {
            let Some(g) = golden_of(folder, &case) else {
                continue;
            };
            let dec = g.decoder();
            let h = dec.header().clone();
            let coding = match (case.options.quantisation, case.options.frame_coding) {
                (Quantisation::Lossless, _) => Coding::Raw,
                (_, FrameCoding::Grid) => Coding::Grid,
                (_, FrameCoding::Predictive) => Coding::Predictive,
            };
            assert_eq!(h.coding, coding, "{}", g.path);
            assert_eq!(
                h.connectivity == ConnectivityCoding::External,
                case.options.external_connectivity,
                "{}",
                g.path
            );
            assert_eq!(h.version(), folder.code, "{}", g.path);
            let (_, predictors, _) = g.frames_front_to_back();
            if coding == Coding::Raw {
                assert!(predictors.iter().all(Option::is_none), "{}", g.path);
            }
            // (the grid coding's modes: golden_grid_files_use_the_modes_they_claim)
            if coding != Coding::Predictive {
                continue;
            }
            let used: Vec<Predictor> = predictors.iter().map(|p| p.unwrap()).collect();
            for (f, &p) in used.iter().enumerate() {
                let key = h.is_key_frame(f as u32);
                let after_key = f > 0 && h.is_key_frame(f as u32 - 1);
                let ok = match &case.options.predictor {
                    // a spatial predictor codes every frame
                    PredictorChoice::Fixed(q) if q.is_spatial() => p == *q,
                    _ if key => p == case.options.spatial_predictor,
                    // a second-order predictor needs two frames of the segment: mvavg first
                    PredictorChoice::Fixed(q) if q.is_second_order() && after_key => {
                        p == Predictor::Mvavg
                    }
                    PredictorChoice::Fixed(q) => p == *q,
                    PredictorChoice::Auto(set) => {
                        set.contains(&p) && !(after_key && p.is_second_order())
                    }
                };
                assert!(ok, "{}: frame {f} coded with {p:?}: {used:?}", g.path);
                assert!(h.predictor_set.contains(&p) || key, "{}: frame {f}", g.path);
            }
            for p in case.uses {
                assert!(
                    used.contains(p),
                    "{}: no frame uses {p:?}: {used:?}",
                    g.path
                );
            }
        }
    }
}

/// A grid frame's mode, read from its payload: (prediction, distance, tables sent).
/// The prediction is 0 spatial, 1 temporal, 2 second order; the distance the frames
/// back it reads (the temporal's varint, 2 for second order, 0 for spatial).
fn grid_mode(payload: &[u8]) -> (u8, usize, bool) {
    let m = payload[0];
    assert_eq!(m & !7, 0, "mode byte 0x{m:02x}");
    let distance = match m & 3 {
        0 => 0,
        1 => varint(payload, &mut 1),
        2 => 2,
        _ => panic!("mode byte 0x{m:02x}"),
    };
    (m & 3, distance, m & 4 != 0)
}

#[test]
fn golden_grid_files_use_the_modes_they_claim() {
    let mut everywhere = Vec::new();
    let mut grid_files = 0;
    for folder in &FOLDERS {
        for case in (folder.cases)().into_iter().filter(Case::is_grid) {
            let Some(g) = golden_of(folder, &case) else {
                continue;
            };
            grid_files += 1;
            let h = g.decoder().header().clone();
            let (_, _, references) = g.frames_front_to_back();
            let mut uses = Vec::new();
            let mut f = 0;
            for (first, payloads) in groups(&g.bytes) {
                for (k, p) in payloads.iter().enumerate() {
                    let (mode, distance, sent) = grid_mode(p);
                    let key = k == 0 && h.is_key_frame(first as u32);
                    if key {
                        // a segment's first frame is spatial and sends its tables
                        assert!(
                            mode == 0 && sent,
                            "{}: key frame {f}: {mode} {sent}",
                            g.path
                        );
                    }
                    // the decoder reports the distance the payload names
                    assert_eq!(references[f], distance.max(1), "{}: frame {f}", g.path);
                    assert!(
                        distance <= usize::from(h.reference_window),
                        "{}: frame {f}",
                        g.path
                    );
                    let found: &[GridUse] = match (mode, distance) {
                        (0, _) if !key => &[GridUse::SpatialLater],
                        (1, 1) => &[GridUse::Temporal],
                        (1, _) => &[GridUse::Older],
                        (2, _) => &[GridUse::SecondOrder],
                        _ => &[],
                    };
                    uses.extend_from_slice(found);
                    if !key {
                        uses.push(if sent {
                            GridUse::SentLater
                        } else {
                            GridUse::Derived
                        });
                    }
                    f += 1;
                }
            }
            assert_eq!(f, case.seq.frame_count(), "{}", g.path);
            for u in case.grid {
                assert!(
                    uses.contains(u),
                    "{}: no frame shows {u:?}: {uses:?}",
                    g.path
                );
            }
            everywhere.extend(uses);
        }
    }
    assert!(grid_files >= 12, "{grid_files} grid files");
    use GridUse::*;
    for u in [
        SpatialLater,
        Temporal,
        Older,
        SecondOrder,
        SentLater,
        Derived,
    ] {
        assert!(everywhere.contains(&u), "no grid golden file shows {u:?}");
    }
}

#[test]
fn golden_wide_range_file_is_near_the_grid_codings_limit() {
    let folder = &FOLDERS[1];
    let case = (folder.cases)()
        .into_iter()
        .find(|c| c.name == "fast_wide_range.dmc")
        .unwrap();
    let Some(g) = golden_of(folder, &case) else {
        return;
    };
    let h = g.decoder().header().clone();
    assert_eq!(h.step, WIDE_STEP);
    let (lo, hi) = case.seq.bounding_box();
    let widest = (0..3)
        .map(|k| f64::from(hi[k]) - f64::from(lo[k]))
        .fold(0.0, f64::max);
    let limit = (1u64 << 26) as f64;
    assert!(
        (0.9 * limit..=limit).contains(&(widest / h.step)),
        "{widest} / {}",
        h.step
    );
    // residuals beyond the tables' tokens: raw bits after the rANS words (read where the
    // frame derives its tables: mode, distance, three states, the words, the raw bits)
    let raw: Vec<usize> = groups(&g.bytes)
        .iter()
        .flat_map(|g| g.1.iter())
        .filter(|p| p[0] & 4 == 0)
        .map(|p| {
            let mut at = 1;
            if p[0] & 3 == 1 {
                varint(p, &mut at);
            }
            at += 12;
            let words = varint(p, &mut at);
            p.len() - at - 2 * words
        })
        .collect();
    assert!(raw.iter().any(|&n| n > 0), "{raw:?}");
    // half the step would span more than the grid coding allows
    let finer = EncodeOptions {
        quantisation: Quantisation::Step(WIDE_STEP / 2.0),
        ..case.options.clone()
    };
    let err = encode(&case.seq, &finer).unwrap_err().to_string();
    assert!(err.contains("2^26"), "{err}");
}

#[test]
fn golden_external_files_need_their_faces() {
    let mut external = 0;
    for folder in &FOLDERS {
        for g in goldens(folder) {
            let Some(faces) = &g.faces else {
                continue;
            };
            external += 1;
            let options = DecodeOptions::default();
            // without them: an error that says what is needed
            let err = decode(&g.bytes, &options).unwrap_err().to_string();
            assert!(err.contains("with_connectivity"), "{}: {err}", g.path);
            assert!(Decoder::new(&g.bytes, &options).is_err(), "{}", g.path);
            // other faces: refused by the stream's checksum
            let mut other: Vec<Vec<u32>> = faces.faces().map(<[u32]>::to_vec).collect();
            other[0].rotate_left(1);
            let other = Connectivity::from_polygons(&other);
            let err = decode_any(&g.bytes, Some(&other), &options)
                .unwrap_err()
                .to_string();
            assert!(err.contains("checksum"), "{}: {err}", g.path);
        }
    }
    assert!(external >= 4, "{external} files of external connectivity");
}

#[test]
fn golden_seeking_to_every_frame_gives_the_front_to_back_frames() {
    for folder in &FOLDERS {
        for g in goldens(folder) {
            let (frames, _, _) = g.frames_front_to_back();
            let mut dec = g.decoder();
            let mut buf = vec![0.0f32; dec.frame_len()];
            let n = frames.len();
            // forwards, backwards, and in a scrambled order
            let order: Vec<usize> = (0..n)
                .chain((0..n).rev())
                .chain((0..n).map(|i| (i * 7 + 3) % n))
                .collect();
            for f in order {
                dec.seek(f)
                    .unwrap_or_else(|err| panic!("{}: seek {f}: {err}", g.path));
                assert!(
                    dec.next_frame_into(&mut buf).unwrap(),
                    "{}: frame {f}",
                    g.path
                );
                assert_eq!(bits(&buf), bits(&frames[f]), "{}: frame {f}", g.path);
            }
            assert!(dec.seek(n).is_err(), "{}: seek past the end", g.path);
        }
    }
}

#[test]
fn golden_key_frames_open_groups_and_the_index_is_where_asked() {
    for folder in &FOLDERS {
        let cases = (folder.cases)();
        for case in &cases {
            let Some(g) = golden_of(folder, case) else {
                continue;
            };
            let bytes = &g.bytes;
            let h = g.decoder().header().clone();
            let k = case
                .options
                .keyframe_interval
                .for_sequence(case.seq.frame_rate(), case.seq.frame_count());
            assert_eq!(h.keyframe_interval, k, "{}", g.path);
            // the index where asked for and there is more than one segment
            let indexed = case.options.index && h.segment_count() > 1;
            let kinds: Vec<[u8; 4]> = chunks(bytes).iter().map(|c| c.0).collect();
            assert_eq!(kinds.contains(b"SIDX"), indexed, "{}: {kinds:?}", g.path);
            let dend = chunks(bytes).last().unwrap().1.len();
            assert_eq!(dend, if indexed { 8 } else { 0 }, "{}", g.path);
            // every key frame is the first frame of a group, and the groups follow on
            let gs = groups(bytes);
            let mut next = 0;
            for (first, frames) in &gs {
                assert_eq!(*first, next, "{}", g.path);
                next += frames.len();
            }
            assert_eq!(next, case.seq.frame_count(), "{}", g.path);
            for f in (0..h.frame_count).filter(|&f| h.is_key_frame(f)) {
                assert!(
                    gs.iter().any(|g| g.0 == f as usize),
                    "{}: key frame {f} starts no group",
                    g.path
                );
            }
        }
        // the cases cover several segments, in frames and in seconds
        let keyed = cases
            .iter()
            .filter(|c| {
                c.options.keyframe_interval.frames(c.seq.frame_rate()) < c.seq.frame_count() as u32
            })
            .count();
        let least = if folder.version == "1.0" { 4 } else { 3 };
        assert!(
            keyed >= least,
            "{}: {keyed} cases with key frames after frame 0",
            folder.version
        );
    }
}

/// The 1.0 file of `name`.
fn golden_1_0(name: &str) -> Golden {
    goldens(&FOLDERS[0])
        .into_iter()
        .find(|g| g.name == name)
        .unwrap()
}

#[test]
fn golden_loop_file_predicts_from_older_frames() {
    let g = golden_1_0("default_loop.dmc");
    let window = usize::from(g.decoder().header().reference_window);
    assert!(window > 1);
    let (_, _, references) = g.frames_front_to_back();
    assert_eq!(references[0], 1);
    assert!(references.iter().any(|&d| d > 1), "{references:?}");
    assert!(references.iter().all(|&d| d <= window));
}

#[test]
fn golden_drift_file_uses_temporal_shares() {
    let g = golden_1_0("default_drift.dmc");
    assert_eq!(
        g.decoder().header().residual_coding,
        ResidualCoding::RansTemporal
    );
    // after the predictor byte (and the reference byte when its bit 7 is set) comes the
    // shares byte: 9 x temporal + neighbour
    let shares: Vec<u8> = groups(&g.bytes)
        .iter()
        .flat_map(|g| g.1.iter())
        .map(|p| p[if p[0] & 0x80 != 0 { 2 } else { 1 }] / 9)
        .collect();
    assert_eq!(shares.len(), 8);
    // frame 0 has no previous residuals; the drift leaves each vertex its own
    assert_eq!(shares[0], 0);
    assert!(shares.iter().any(|&s| s > 0), "{shares:?}");
}

#[test]
fn the_papers_setup_never_looks_ahead() {
    // on the turning grid at 10 bits the look ahead changes the default's choices, and
    // would change the paper's setup's too: that one must choose frame by frame
    let (turning, _) = rotation_inputs();
    let default = EncodeOptions {
        quantisation: Quantisation::Bits(10),
        ..EncodeOptions::default()
    };
    let paper = EncodeOptions {
        quantisation: Quantisation::Bits(10),
        lookahead: true,
        ..EncodeOptions::paper()
    };
    for (options, looks) in [(default, true), (paper, false)] {
        let greedy = EncodeOptions {
            lookahead: false,
            ..options.clone()
        };
        let (with, without) = (
            encode(&turning, &options).unwrap(),
            encode(&turning, &greedy).unwrap(),
        );
        assert_eq!(with != without, looks, "{options:?}");
    }
}
