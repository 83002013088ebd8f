//! Golden streams: small `.dmc` files in `testdata/golden/v<N>/` (bitstream versions 1
//! to 10) whose decoded output is pinned forever by `testdata/golden/v<N>/manifest.json`. A decoder change that alters
//! what an existing file decodes to breaks these tests: that is a bitstream change and
//! needs a new bitstream version, not new hashes.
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
//! # The manifest
//!
//! A flat JSON file: `{"files": [{"name": ..., "hash": ..., "comment": ...}, ...]}`,
//! parsed here by hand (strings, arrays and objects; no escapes other than `\"` and
//! `\\`).
//!
//! # Adding a golden file
//!
//! Add a case to [`cases`] with a new name, then run
//! `cargo test -p dynmesh --test golden -- --ignored golden_generate_missing_files`. The
//! generator writes only files that do not exist yet and appends their manifest
//! entries; it never rewrites an existing file or entry. Commit both. See
//! `testdata/README.md`.

use std::fs;
use std::path::PathBuf;

use dynmesh::{
    decode, encode, Connectivity, ConnectivityCoding, DecodeOptions, Decoder, EncodeOptions,
    Predictor, PredictorChoice, Quantisation, Sequence, Timing, TraversalKind,
};

/// The bitstream versions with golden files.
const VERSIONS: [u16; 11] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];

fn golden_dir(v: u16) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../testdata/golden/v{v}"))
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
// the inputs: self-contained (no shared fixtures) and computed with + - * / only, so
// that they are the same on every platform and forever

struct Case {
    name: &'static str,
    comment: &'static str,
    seq: Sequence,
    options: EncodeOptions,
}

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

fn opts(q: Quantisation, p: PredictorChoice) -> EncodeOptions {
    EncodeOptions {
        quantisation: q,
        predictor: p,
        // the golden cases predate the context coder: they pin the version 1 residuals
        residual_coding: dynmesh::ResidualCoding::V1,
        traversal: TraversalKind::RegionGrowing,
        // and predate the rate-distortion optimisation: they round to the nearest index
        rdo: false,
        ..EncodeOptions::default()
    }
}

/// The cases of bitstream version `v`: version 1 files use the simple connectivity
/// coding, version 2 files the same inputs with the compressed one (two with
/// `reorder`), version 3 files (prefixed `conn2_`) the same as version 2 with
/// `conn_coding = 2`, and (prefixed `rans_`) the predictive inputs with the compressed
/// connectivity and the rANS residual coding.
fn cases(v: u16) -> Vec<Case> {
    if v == 11 {
        return group_cases();
    }
    let mut out = cases_before_groups(v);
    // these versions predate frame groups: their encoder wrote one FRAM chunk per frame
    for c in &mut out {
        c.options.frame_groups = false;
    }
    out
}

/// Version 11's cases (frame groups): the inputs of version 10's cases with the default
/// encoder, whose frames now travel in `FGRP` chunks; [`GROUP_TWINS`] names the version
/// 10 file each must decode like.
fn group_cases() -> Vec<Case> {
    let base = base_cases();
    let input = |name: &str| base_input(&base, name);
    vec![
        Case {
            name: "grp_drift_auto.dmc",
            comment: "tmp_drift_auto.dmc's input, the default encoder of version 11 (frame groups)",
            seq: drift_input(),
            options: EncodeOptions::default(),
        },
        Case {
            name: "grp_drift_mvavg_14.dmc",
            comment: "tmp_drift_mvavg_14.dmc's input and options, in frame groups",
            seq: drift_input(),
            options: EncodeOptions {
                quantisation: Quantisation::Bits(14),
                predictor: PredictorChoice::Fixed(Predictor::Mvavg),
                rdo: false,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "grp_grid_turning_loop.dmc",
            comment: "tmp_grid_turning_loop_lookahead.dmc's input (15 frames), the default encoder of version 11 (frame groups)",
            seq: rotation_inputs().1,
            options: EncodeOptions::default(),
        },
        Case {
            name: "grp_components_decoding_order.dmc",
            comment: "tmp_components_decoding_order.dmc's input and options, in frame groups",
            seq: input("components_elp_average.dmc"),
            options: EncodeOptions {
                traversal: TraversalKind::DecodingOrder,
                ..EncodeOptions::default()
            },
        },
    ]
}

/// Version 11 files and the version 10 file whose frames they carry (the same frame
/// payloads in groups: they decode to the same hash).
const GROUP_TWINS: &[(&str, &str)] = &[
    ("grp_drift_auto.dmc", "tmp_drift_auto.dmc"),
    ("grp_drift_mvavg_14.dmc", "tmp_drift_mvavg_14.dmc"),
    (
        "grp_grid_turning_loop.dmc",
        "tmp_grid_turning_loop_lookahead.dmc",
    ),
    (
        "grp_components_decoding_order.dmc",
        "tmp_components_decoding_order.dmc",
    ),
];

#[test]
fn golden_version_11_files_decode_like_their_version_10_twins() {
    let (v11, v10) = (read_manifest(11), read_manifest(10));
    for &(grouped, single) in GROUP_TWINS {
        let hash = |m: &[Entry], n: &str| m.iter().find(|e| e.name == n).map(|e| e.hash.clone());
        let (a, b) = (hash(&v11, grouped), hash(&v10, single));
        assert!(a.is_some() && a == b, "{grouped} {a:?} vs {single} {b:?}");
        // and the grouped file is the smaller: 12 bytes of framing a frame less, a length
        // of one or two bytes a frame and one group's framing and count more
        let (ga, sb) = (
            fs::read(golden_dir(11).join(grouped)).unwrap(),
            fs::read(golden_dir(10).join(single)).unwrap(),
        );
        let frames = decode(&ga, &DecodeOptions::default())
            .unwrap()
            .frame_count();
        assert!(
            ga.len() + 10 * frames <= sb.len() + 13,
            "{grouped}: {} bytes, {single}: {}",
            ga.len(),
            sb.len()
        );
    }
}

fn cases_before_groups(v: u16) -> Vec<Case> {
    if v == 10 {
        return temporal_cases();
    }
    let mut out = cases_before_temporal(v);
    // these versions predate residual coding 4: their encoder's default residual
    // coding was 3 (neighbour shifts)
    for c in &mut out {
        if c.options.residual_coding == EncodeOptions::default().residual_coding {
            c.options.residual_coding = dynmesh::ResidualCoding::RansNeighbour;
        }
    }
    out
}

fn cases_before_temporal(v: u16) -> Vec<Case> {
    if v == 9 {
        return multi_parallelogram_cases();
    }
    let mut out = cases_before_multi_parallelogram(v);
    // these versions predate multi-parallelogram: their encoder's default spatial
    // predictor was the parallelogram of the gate
    for c in &mut out {
        if c.options.spatial_predictor == EncodeOptions::default().spatial_predictor {
            c.options.spatial_predictor = Predictor::Parallelogram;
        }
    }
    out
}

fn cases_before_multi_parallelogram(v: u16) -> Vec<Case> {
    if v == 8 {
        return fast_rotation_cases();
    }
    let mut out = match v {
        7 => rotation_cases(),
        6 => second_order_cases(),
        5 => ref_cases(),
        _ => cases_before_references(v),
    };
    // these versions predate mvrot-fast (and those before 7 mvrot, before 6 mvavg2):
    // their encoder's default auto set was mvavg, mvavg2 and mvrot (version 7), angle,
    // mvavg and mvavg2 (version 6), angle and mvavg (before)
    let auto = match v {
        7 => vec![Predictor::Mvavg, Predictor::Mvavg2, Predictor::Mvrot],
        6 => vec![Predictor::Angle, Predictor::Mvavg, Predictor::Mvavg2],
        _ => vec![Predictor::Angle, Predictor::Mvavg],
    };
    for c in &mut out {
        if c.options.predictor == EncodeOptions::default().predictor {
            c.options.predictor = PredictorChoice::Auto(auto.clone());
        }
    }
    if v < 5 {
        // and long-term references: every frame predicts from the previous one
        for c in &mut out {
            c.options.reference_window = 1;
        }
    }
    out
}

fn cases_before_references(v: u16) -> Vec<Case> {
    if v == 4 {
        return nbr_cases();
    }
    let mut out = base_cases();
    for c in &mut out {
        c.options.connectivity = match v {
            1 => ConnectivityCoding::Simple,
            2 => ConnectivityCoding::Compressed,
            _ => ConnectivityCoding::Degree,
        };
    }
    if v >= 2 {
        let mut extra = Vec::new();
        for c in &out {
            if c.name == "polygons_mvavg.dmc" || c.name == "grid_auto.dmc" {
                let mut options = c.options.clone();
                options.reorder = true;
                extra.push(Case {
                    name: if c.name == "grid_auto.dmc" {
                        "grid_auto_reorder.dmc"
                    } else {
                        "polygons_mvavg_reorder.dmc"
                    },
                    comment: if c.name == "grid_auto.dmc" {
                        "grid_auto.dmc's input with reorder: vertices and faces in the codec's order"
                    } else {
                        "polygons_mvavg.dmc's input with reorder: vertices and faces in the codec's order"
                    },
                    seq: c.seq.clone(),
                    options,
                });
            }
        }
        out.extend(extra);
    }
    if v == 3 {
        for c in &mut out {
            c.name = match c.name {
                "tetra_angle.dmc" => "conn2_tetra_angle.dmc",
                "grid_auto.dmc" => "conn2_grid_auto.dmc",
                "polygons_mvavg.dmc" => "conn2_polygons_mvavg.dmc",
                "octa_lossless.dmc" => "conn2_octa_lossless.dmc",
                "fin_parallelogram.dmc" => "conn2_fin_parallelogram.dmc",
                "components_elp_average.dmc" => "conn2_components_elp_average.dmc",
                "grid_auto_reorder.dmc" => "conn2_grid_auto_reorder.dmc",
                "polygons_mvavg_reorder.dmc" => "conn2_polygons_mvavg_reorder.dmc",
                other => other,
            };
        }
        out.extend(rans_cases());
        out.extend(trav1_cases());
    }
    out
}

/// Version 3 files with `traversal = 1` (the connectivity decoder's order, spec 5.1):
/// the predictive base inputs with the rANS residuals and `conn_coding = 2`, two with
/// `reorder`, and one with the simple connectivity coding (stored face order).
fn trav1_cases() -> Vec<Case> {
    let mut out = Vec::new();
    for mut c in base_cases() {
        let name = match c.name {
            "tetra_angle.dmc" => "trav1_tetra_angle.dmc",
            "grid_auto.dmc" => "trav1_grid_auto.dmc",
            "polygons_mvavg.dmc" => "trav1_polygons_mvavg.dmc",
            "fin_parallelogram.dmc" => "trav1_fin_parallelogram.dmc",
            "components_elp_average.dmc" => "trav1_components_elp_average.dmc",
            _ => continue, // the lossless case has no traversal
        };
        c.name = name;
        c.comment = match name {
            "trav1_tetra_angle.dmc" => "tetra_angle.dmc's input with traversal 1 and rANS",
            "trav1_grid_auto.dmc" => "grid_auto.dmc's input with traversal 1 and rANS",
            "trav1_polygons_mvavg.dmc" => "polygons_mvavg.dmc's input with traversal 1 and rANS",
            "trav1_fin_parallelogram.dmc" => {
                "fin_parallelogram.dmc's input with traversal 1 and rANS"
            }
            _ => "components_elp_average.dmc's input with traversal 1 and rANS",
        };
        c.options.connectivity = ConnectivityCoding::Degree;
        c.options.residual_coding = dynmesh::ResidualCoding::Rans;
        c.options.traversal = TraversalKind::DecodingOrder;
        let extra: Option<(&'static str, &'static str, bool)> = match name {
            "trav1_grid_auto.dmc" => Some((
                "trav1_grid_auto_reorder.dmc",
                "trav1_grid_auto.dmc with reorder: vertices predicted in index order",
                true,
            )),
            "trav1_polygons_mvavg.dmc" => Some((
                "trav1_polygons_mvavg_reorder.dmc",
                "trav1_polygons_mvavg.dmc with reorder",
                true,
            )),
            "trav1_components_elp_average.dmc" => Some((
                "trav1_simple_components_elp_average.dmc",
                "trav1_components_elp_average.dmc with conn_coding 0: the stored face order",
                false,
            )),
            _ => None,
        };
        if let Some((name, comment, reorder)) = extra {
            let mut options = c.options.clone();
            if reorder {
                options.reorder = true;
            } else {
                options.connectivity = ConnectivityCoding::Simple;
            }
            out.push(Case {
                name,
                comment,
                seq: c.seq.clone(),
                options,
            });
        }
        out.push(c);
    }
    out
}

/// Version 4 files (prefixed `nbr_`): the predictive base inputs with the default
/// encoder of bitstream version 4 (residual coding 3, the neighbour shifts, with the
/// rate-distortion optimisation and `conn_coding = 2`), and a rigid rotation coded with
/// `mvavg`, whose frames use non-zero shares.
fn nbr_cases() -> Vec<Case> {
    let mut out = Vec::new();
    for mut c in base_cases() {
        let name = match c.name {
            "tetra_angle.dmc" => "nbr_tetra_angle.dmc",
            "grid_auto.dmc" => "nbr_grid_auto.dmc",
            "polygons_mvavg.dmc" => "nbr_polygons_mvavg.dmc",
            "fin_parallelogram.dmc" => "nbr_fin_parallelogram.dmc",
            "components_elp_average.dmc" => "nbr_components_elp_average.dmc",
            _ => continue, // the lossless case has no residuals
        };
        c.name = name;
        c.comment = match name {
            "nbr_tetra_angle.dmc" => "tetra_angle.dmc's input with residual_coding 3 (neighbour shifts) and rate-distortion optimisation",
            "nbr_grid_auto.dmc" => "grid_auto.dmc's input with residual_coding 3 (neighbour shifts) and rate-distortion optimisation",
            "nbr_polygons_mvavg.dmc" => "polygons_mvavg.dmc's input with residual_coding 3 (neighbour shifts) and rate-distortion optimisation",
            "nbr_fin_parallelogram.dmc" => "fin_parallelogram.dmc's input with residual_coding 3 (neighbour shifts) and rate-distortion optimisation",
            _ => "components_elp_average.dmc's input with residual_coding 3 (neighbour shifts) and rate-distortion optimisation",
        };
        c.options.connectivity = ConnectivityCoding::Degree;
        c.options.residual_coding = dynmesh::ResidualCoding::RansNeighbour;
        c.options.rdo = true;
        out.push(c);
    }
    // a 10 x 10 grid turning rigidly: neighbouring mvavg residuals agree, shares > 0
    let n = 10u32;
    let mut tris = Vec::new();
    for y in 0..n - 1 {
        for x in 0..n - 1 {
            let i = y * n + x;
            tris.push([i, i + 1, i + n]);
            tris.push([i + 1, i + n + 1, i + n]);
        }
    }
    // a rotation by (399/401, 40/401) (about 0.1 rad) per frame: + - * / only
    let (c, sn) = (399.0f32 / 401.0, 40.0f32 / 401.0);
    let mut frame: Vec<f32> = (0..n * n)
        .flat_map(|i| {
            let (x, y) = ((i % n) as f32 * 0.1, (i / n) as f32 * 0.1);
            [x, y, 0.5 * x * (0.9 - x) * y]
        })
        .collect();
    let mut frames = Vec::new();
    for _ in 0..8 {
        frames.push(frame.clone());
        for p in frame.chunks_exact_mut(3) {
            let (x, z) = (p[0], p[2]);
            p[0] = x * c - z * sn;
            p[2] = x * sn + z * c;
        }
    }
    out.push(Case {
        name: "nbr_grid_turning_mvavg.dmc",
        comment: "10x10 curved grid turning rigidly (about 0.1 rad per frame), 8 frames, Fixed(Mvavg), Bits(14), residual_coding 3: frames with non-zero neighbour shares",
        seq: Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap(),
        options: EncodeOptions {
            quantisation: Quantisation::Bits(14),
            predictor: PredictorChoice::Fixed(Predictor::Mvavg),
            residual_coding: dynmesh::ResidualCoding::RansNeighbour,
            connectivity: ConnectivityCoding::Degree,
            traversal: TraversalKind::RegionGrowing,
            ..EncodeOptions::default()
        },
    });
    out
}

/// Version 5 files (prefixed `ref_`): a bumpy grid whose motion repeats every four
/// frames while the whole grid drifts, coded by the default encoder (long-term
/// references chosen automatically), with a fixed `angle` and an explicit window, and
/// rounding to the nearest index with the version 2 residual coding.
fn ref_cases() -> Vec<Case> {
    let (w, h) = (8u32, 7u32);
    let tris = grid_triangles(w, h);
    let rest = bumpy_grid(w, h, &mut Rng(0x05EE_D0F1_00F5_u64), 16.0);
    let bend = [0.0f32, 0.25, 0.5, 0.25];
    let frames = frames_of(&rest, 13, |t, _, p| {
        let b = bend[t % 4];
        // a bend that repeats every 4 frames, a drift that does not
        [p[0] + 0.0625 * t as f32, p[1], p[2] + b * p[0] * p[0]]
    });
    let seq = Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap();
    vec![
        Case {
            name: "ref_grid_loop_auto.dmc",
            comment: "8x7 bumpy grid, 13 frames bending with period 4 while drifting, the default encoder of version 5 (auto, long-term references chosen by the encoder)",
            seq: seq.clone(),
            options: EncodeOptions::default(),
        },
        Case {
            name: "ref_grid_loop_angle.dmc",
            comment: "ref_grid_loop_auto.dmc's input, Fixed(Angle), Bits(14), reference_window 8",
            seq: seq.clone(),
            options: EncodeOptions {
                quantisation: Quantisation::Bits(14),
                predictor: PredictorChoice::Fixed(Predictor::Angle),
                reference_window: 8,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "ref_grid_loop_blend.dmc",
            comment: "ref_grid_loop_auto.dmc's input, Fixed(Blend), Bits(12), reference_window 4",
            seq: seq.clone(),
            options: EncodeOptions {
                predictor: PredictorChoice::Fixed(Predictor::Blend),
                reference_window: 4,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "ref_grid_loop_mvavg_context.dmc",
            comment: "ref_grid_loop_auto.dmc's input, Fixed(Mvavg), Bits(12), residual_coding 1 (context), conn_coding 1, rounding to the nearest index, reference_window 4",
            seq,
            options: EncodeOptions {
                predictor: PredictorChoice::Fixed(Predictor::Mvavg),
                residual_coding: dynmesh::ResidualCoding::Context,
                connectivity: ConnectivityCoding::Compressed,
                rdo: false,
                reference_window: 4,
                ..EncodeOptions::default()
            },
        },
    ]
}

/// Version 6 files (prefixed `o2_`): a grid bending ever faster (a smooth deformation
/// that second-order prediction follows), coded with a fixed `mvavg2` (frame 1 with
/// `mvavg`), with the default encoder (auto over angle, mvavg and mvavg2), and with
/// `mvavg2`, long-term references and the version 2 residual coding together.
fn second_order_cases() -> Vec<Case> {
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
    let seq = Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap();
    // the same input coming back to its first frames: references and mvavg2 together
    let mut looped = frames.clone();
    looped.extend(frames[..6].iter().cloned());
    let looped = Sequence::from_frames(Connectivity::from_triangles(&tris), &looped).unwrap();
    vec![
        Case {
            name: "o2_grid_bending_mvavg2.dmc",
            comment: "9x6 bumpy grid bending quadratically in time while drifting, 10 frames, Fixed(Mvavg2) (frame 1 mvavg), Bits(14)",
            seq: seq.clone(),
            options: EncodeOptions {
                quantisation: Quantisation::Bits(14),
                predictor: PredictorChoice::Fixed(Predictor::Mvavg2),
                reference_window: 1,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "o2_grid_bending_auto.dmc",
            comment: "o2_grid_bending_mvavg2.dmc's input, the default encoder of version 6 (auto over angle, mvavg, mvavg2)",
            seq,
            options: EncodeOptions::default(),
        },
        Case {
            name: "o2_grid_loop_mvavg2_context.dmc",
            comment: "o2_grid_bending_mvavg2.dmc's 10 frames then its first 6 again, Auto([Mvavg, Mvavg2]), residual_coding 1 (context), reference_window 16, rounding to the nearest index",
            seq: looped.clone(),
            options: EncodeOptions {
                predictor: PredictorChoice::Auto(vec![Predictor::Mvavg, Predictor::Mvavg2]),
                residual_coding: dynmesh::ResidualCoding::Context,
                reference_window: 16,
                rdo: false,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "o2_grid_loop_mvavg2_v1.dmc",
            comment: "o2_grid_loop_mvavg2_context.dmc's input, Fixed(Mvavg2), residual_coding 0 (v1), conn_coding 0, Step(0.001)",
            seq: looped,
            options: EncodeOptions {
                quantisation: Quantisation::Step(0.001),
                predictor: PredictorChoice::Fixed(Predictor::Mvavg2),
                residual_coding: dynmesh::ResidualCoding::V1,
                connectivity: ConnectivityCoding::Simple,
                ..EncodeOptions::default()
            },
        },
    ]
}

/// Version 7 files (prefixed `rot_`): a bumpy grid whose halves turn about different
/// axes while it bends, so that each neighbourhood rotates (where `mvrot` wins), coded
/// with a fixed `mvrot`, by the default encoder, and, coming back to its first frames,
/// with long-term references and the version 2 residual coding.
fn rotation_cases() -> Vec<Case> {
    let (seq, looped) = rotation_inputs();
    let seq_v1 = seq.clone();
    vec![
        Case {
            name: "rot_grid_turning_mvrot.dmc",
            comment: "9x8 bumpy grid turning about y by an angle growing along x and in time, 10 frames, Fixed(Mvrot), Bits(14)",
            seq: seq.clone(),
            options: EncodeOptions {
                quantisation: Quantisation::Bits(14),
                predictor: PredictorChoice::Fixed(Predictor::Mvrot),
                reference_window: 1,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "rot_grid_turning_auto.dmc",
            comment: "rot_grid_turning_mvrot.dmc's input, the default encoder of version 7 (auto over mvavg, mvavg2, mvrot)",
            seq,
            options: EncodeOptions::default(),
        },
        Case {
            name: "rot_grid_loop_mvrot_context.dmc",
            comment: "rot_grid_turning_mvrot.dmc's 10 frames then its first 5 again, Auto([Mvavg, Mvrot]), residual_coding 1 (context), reference_window 16, rounding to the nearest index",
            seq: looped,
            options: EncodeOptions {
                predictor: PredictorChoice::Auto(vec![Predictor::Mvavg, Predictor::Mvrot]),
                residual_coding: dynmesh::ResidualCoding::Context,
                reference_window: 16,
                rdo: false,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "rot_grid_turning_mvrot_v1.dmc",
            comment: "rot_grid_turning_mvrot.dmc's input, Fixed(Mvrot), residual_coding 0 (v1), conn_coding 0, Step(0.001)",
            seq: seq_v1,
            options: EncodeOptions {
                quantisation: Quantisation::Step(0.001),
                predictor: PredictorChoice::Fixed(Predictor::Mvrot),
                residual_coding: dynmesh::ResidualCoding::V1,
                connectivity: ConnectivityCoding::Simple,
                reference_window: 1,
                ..EncodeOptions::default()
            },
        },
    ]
}

/// Version 8 files (prefixed `fast_`): the inputs of the version 7 files coded with
/// `mvrot-fast`, fixed, by the default encoder, coming back to the first frames with
/// long-term references and the version 2 residual coding, and with the paper's
/// residual and connectivity coding.
fn fast_rotation_cases() -> Vec<Case> {
    let (seq, looped) = rotation_inputs();
    let seq_v1 = seq.clone();
    vec![
        Case {
            name: "fast_grid_turning_mvrot_fast.dmc",
            comment: "rot_grid_turning_mvrot.dmc's input, Fixed(MvrotFast), Bits(14)",
            seq: seq.clone(),
            options: EncodeOptions {
                quantisation: Quantisation::Bits(14),
                predictor: PredictorChoice::Fixed(Predictor::MvrotFast),
                reference_window: 1,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "fast_grid_turning_auto.dmc",
            comment: "rot_grid_turning_mvrot.dmc's input, the default encoder of version 8 (auto over mvavg, mvavg2, mvrot-fast)",
            seq,
            options: EncodeOptions::default(),
        },
        Case {
            name: "fast_grid_loop_context.dmc",
            comment: "rot_grid_loop_mvrot_context.dmc's input, Auto([Mvavg, MvrotFast]), residual_coding 1 (context), reference_window 16, rounding to the nearest index",
            seq: looped,
            options: EncodeOptions {
                predictor: PredictorChoice::Auto(vec![Predictor::Mvavg, Predictor::MvrotFast]),
                residual_coding: dynmesh::ResidualCoding::Context,
                reference_window: 16,
                rdo: false,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "fast_grid_turning_mvrot_fast_v1.dmc",
            comment: "rot_grid_turning_mvrot.dmc's input, Fixed(MvrotFast), residual_coding 0 (v1), conn_coding 0, Step(0.001)",
            seq: seq_v1,
            options: EncodeOptions {
                quantisation: Quantisation::Step(0.001),
                predictor: PredictorChoice::Fixed(Predictor::MvrotFast),
                residual_coding: dynmesh::ResidualCoding::V1,
                connectivity: ConnectivityCoding::Simple,
                reference_window: 1,
                ..EncodeOptions::default()
            },
        },
    ]
}

/// The input of the base case `name`.
fn base_input(base: &[Case], name: &str) -> Sequence {
    base.iter()
        .find(|c| c.name == name)
        .map(|c| c.seq.clone())
        .unwrap_or_else(|| panic!("no base case {name}"))
}

/// Version 9: `multi-parallelogram`, the default's spatial predictor. Inputs of earlier
/// cases (a noisy grid, a non-manifold fin, components with holes, polygons, the
/// turning grid) and a new one-frame grid, coded with the default encoder of version 9
/// and with the predictor named in other ways.
fn multi_parallelogram_cases() -> Vec<Case> {
    let base = base_cases();
    let input = |name: &str| base_input(&base, name);
    let (w, h) = (12u32, 10u32);
    let grid = bumpy_grid(w, h, &mut Rng(0x0909_0909_5eed_0001), 16.0);
    let grid = Sequence::from_frames(
        Connectivity::from_triangles(&grid_triangles(w, h)),
        std::slice::from_ref(&grid),
    )
    .unwrap();
    let (turning, _) = rotation_inputs();
    vec![
        Case {
            name: "mpg_grid_static.dmc",
            comment: "a 12 x 10 bumped grid, one frame, the default encoder of version 9 (spatial multi-parallelogram)",
            seq: grid,
            options: EncodeOptions::default(),
        },
        Case {
            name: "mpg_grid_auto.dmc",
            comment: "grid_auto.dmc's input, the default encoder of version 9",
            seq: input("grid_auto.dmc"),
            options: EncodeOptions::default(),
        },
        Case {
            name: "mpg_grid_turning_auto.dmc",
            comment: "rot_grid_turning_mvrot.dmc's input, the default encoder of version 9",
            seq: turning,
            options: EncodeOptions::default(),
        },
        Case {
            name: "mpg_fin_fixed.dmc",
            comment: "fin_parallelogram.dmc's input (a non-manifold fin), Fixed(MultiParallelogram) for every frame, Bits(12)",
            seq: input("fin_parallelogram.dmc"),
            options: EncodeOptions {
                quantisation: Quantisation::Bits(12),
                predictor: PredictorChoice::Fixed(Predictor::MultiParallelogram),
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "mpg_components_decoding_order.dmc",
            comment: "components_elp_average.dmc's input, Auto([MultiParallelogram, Mvavg]), traversal 1 (decoding order)",
            seq: input("components_elp_average.dmc"),
            options: EncodeOptions {
                predictor: PredictorChoice::Auto(vec![
                    Predictor::MultiParallelogram,
                    Predictor::Mvavg,
                ]),
                traversal: TraversalKind::DecodingOrder,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "mpg_polygons_v1.dmc",
            comment: "polygons_mvavg.dmc's input, the default of version 9 with residual_coding 0 (v1), conn_coding 0, rounding to the nearest index",
            seq: input("polygons_mvavg.dmc"),
            options: EncodeOptions {
                residual_coding: dynmesh::ResidualCoding::V1,
                connectivity: ConnectivityCoding::Simple,
                rdo: false,
                ..EncodeOptions::default()
            },
        },
    ]
}

/// A 10 x 9 bumped grid drifting for 8 frames, each vertex at its own (spatially
/// incoherent) velocity: motion-vector averaging then leaves each vertex nearly the
/// same residual frame after frame, which residual coding 4's temporal shares remove.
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

/// Version 10: residual coding 4 (temporal shifts), the default. The drifting grid
/// coded in several ways, and inputs of earlier cases with the default encoder.
fn temporal_cases() -> Vec<Case> {
    let base = base_cases();
    let input = |name: &str| base_input(&base, name);
    let (turning, _) = rotation_inputs();
    vec![
        Case {
            name: "tmp_drift_auto.dmc",
            comment: "a 10 x 9 bumped grid drifting at per-vertex velocities, 8 frames, the default encoder of version 10 (residual_coding 4)",
            seq: drift_input(),
            options: EncodeOptions::default(),
        },
        Case {
            name: "tmp_drift_mvavg_14.dmc",
            comment: "tmp_drift_auto.dmc's input, Fixed(Mvavg), Bits(14), rounding to the nearest index, residual_coding 4",
            seq: drift_input(),
            options: EncodeOptions {
                quantisation: Quantisation::Bits(14),
                predictor: PredictorChoice::Fixed(Predictor::Mvavg),
                rdo: false,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "tmp_drift_mvrot_fast_window.dmc",
            comment: "tmp_drift_auto.dmc's input, Fixed(MvrotFast), reference window 3, residual_coding 4",
            seq: drift_input(),
            options: EncodeOptions {
                predictor: PredictorChoice::Fixed(Predictor::MvrotFast),
                reference_window: 3,
                ..EncodeOptions::default()
            },
        },
        Case {
            name: "tmp_grid_auto.dmc",
            comment: "grid_auto.dmc's input, the default encoder of version 10",
            seq: input("grid_auto.dmc"),
            options: EncodeOptions::default(),
        },
        Case {
            name: "tmp_grid_turning_auto.dmc",
            comment: "rot_grid_turning_mvrot.dmc's input, the default encoder of version 10",
            seq: turning,
            options: EncodeOptions::default(),
        },
        Case {
            name: "tmp_grid_turning_walked.dmc",
            comment: "tmp_grid_turning_auto.dmc's input, the default encoder once it walks the neighbour share to the cheapest estimate (1056 bytes; the encoder of tmp_grid_turning_auto.dmc wrote 1070)",
            seq: rotation_inputs().0,
            options: EncodeOptions::default(),
        },
        Case {
            name: "tmp_grid_turning_loop_lookahead.dmc",
            comment: "rot_grid_loop_mvrot_context.dmc's input (the turning grid, then its first 5 frames again), the default encoder once it looks a frame ahead on small meshes (1215 bytes; 1217 without)",
            seq: rotation_inputs().1,
            options: EncodeOptions::default(),
        },
        Case {
            name: "tmp_components_decoding_order.dmc",
            comment: "components_elp_average.dmc's input, the default encoder of version 10 with traversal 1 (decoding order)",
            seq: input("components_elp_average.dmc"),
            options: EncodeOptions {
                traversal: TraversalKind::DecodingOrder,
                ..EncodeOptions::default()
            },
        },
    ]
}

/// The grid of the rotation cases turning for 10 frames, and the same followed by its
/// first 5 frames again.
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

fn rans_cases() -> Vec<Case> {
    let names: [(&str, &str); 5] = [
        ("tetra_angle.dmc", "rans_tetra_angle.dmc"),
        ("grid_auto.dmc", "rans_grid_auto.dmc"),
        ("polygons_mvavg.dmc", "rans_polygons_mvavg.dmc"),
        ("fin_parallelogram.dmc", "rans_fin_parallelogram.dmc"),
        (
            "components_elp_average.dmc",
            "rans_components_elp_average.dmc",
        ),
    ];
    let mut out = Vec::new();
    for mut c in base_cases() {
        let Some(&(_, name)) = names.iter().find(|n| n.0 == c.name) else {
            continue; // the lossless case has no residuals
        };
        c.name = name;
        c.comment = match name {
            "rans_tetra_angle.dmc" => "tetra_angle.dmc's input with residual_coding 2 (rANS)",
            "rans_grid_auto.dmc" => "grid_auto.dmc's input with residual_coding 2 (rANS)",
            "rans_polygons_mvavg.dmc" => "polygons_mvavg.dmc's input with residual_coding 2 (rANS)",
            "rans_fin_parallelogram.dmc" => {
                "fin_parallelogram.dmc's input with residual_coding 2 (rANS)"
            }
            _ => "components_elp_average.dmc's input with residual_coding 2 (rANS)",
        };
        c.options.connectivity = ConnectivityCoding::Compressed;
        c.options.residual_coding = dynmesh::ResidualCoding::Rans;
        out.push(c);
    }
    // large residuals: escapes with long raw parts, 12 frames (short clips matter)
    let mut tris = Vec::new();
    for y in 0..5u32 {
        for x in 0..5u32 {
            let i = y * 6 + x;
            tris.push([i, i + 1, i + 6]);
            tris.push([i + 1, i + 7, i + 6]);
        }
    }
    let mut rng = Rng(0x0123_4567_89AB_CDEF);
    let rest: Vec<f32> = (0..36)
        .flat_map(|v| [(v % 6) as f32 / 8.0, (v / 6) as f32 / 8.0, 0.0])
        .collect();
    let jitter: Vec<f32> = (0..36 * 3 * 12).map(|_| rng.coord()).collect();
    let frames = frames_of(&rest, 12, |t, v, p| {
        let j = &jitter[(t * 36 + v) * 3..];
        let s = if t % 4 == 3 { 1.0 } else { 1.0 / 256.0 };
        [p[0] + j[0] * s, p[1] + j[1] * s, p[2] + j[2] * s]
    });
    out.push(Case {
        name: "rans_grid_escapes.dmc",
        comment: "6x6 grid, 12 frames of small jitter with every fourth frame jumping by up to 1, Auto([Angle, Mvavg]), Bits(20): rANS escapes with long raw parts",
        seq: Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap(),
        options: EncodeOptions {
            quantisation: Quantisation::Bits(20),
            residual_coding: dynmesh::ResidualCoding::Rans,
            connectivity: ConnectivityCoding::Compressed,
            traversal: TraversalKind::RegionGrowing,
            rdo: false,
            ..EncodeOptions::default()
        },
    });
    out
}

fn base_cases() -> Vec<Case> {
    let mut out = Vec::new();

    // 1. tetrahedron, 2 frames, rigid motion, angle
    let tetra = Connectivity::from_triangles(&[[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]]);
    let rest = [
        0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0,
    ];
    let frames = frames_of(&rest, 2, |t, _, p| {
        let r = rotate(p, t);
        [r[0] + 0.25 * t as f32, r[1], r[2] - 0.125 * t as f32]
    });
    out.push(Case {
        name: "tetra_angle.dmc",
        comment: "tetrahedron, 2 frames of rigid motion, Fixed(Angle), Bits(10)",
        seq: Sequence::from_frames(tetra, &frames).unwrap(),
        options: opts(
            Quantisation::Bits(10),
            PredictorChoice::Fixed(Predictor::Angle),
        ),
    });

    // 2. 6x5 grid with bumps, 5 frames of wobble, auto over angle and mvavg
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
    // frames 1-2 rotate (angle wins), frames 3-4 only jitter (mvavg wins)
    let frames = frames_of(&rest, 5, |t, v, p| {
        let r = rotate(p, t.min(2));
        let n = &noise[(t * rest.len() + v * 3)..];
        [r[0] + n[0], r[1] + n[1], r[2] + n[2]]
    });
    out.push(Case {
        name: "grid_auto.dmc",
        comment:
            "6x5 bumpy grid, 2 frames rotating and 2 jittering, Auto([Angle, Mvavg]), Bits(12)",
        seq: Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap(),
        options: opts(
            Quantisation::Bits(12),
            PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        ),
    });

    // 3. polygons, degenerate and duplicate faces, unreferenced vertices, mvavg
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
    out.push(Case {
        name: "polygons_mvavg.dmc",
        comment: "quad/pentagon/hexagon, duplicate, degenerate and non-manifold faces, \
                  vertices 17-19 unreferenced, 3 frames, Fixed(Mvavg), Step(0.001)",
        seq: Sequence::from_frames(Connectivity::from_polygons(&faces), &frames).unwrap(),
        options: opts(
            Quantisation::Step(0.001),
            PredictorChoice::Fixed(Predictor::Mvavg),
        ),
    });

    // 4. lossless octahedron with timing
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
    out.push(Case {
        name: "octa_lossless.dmc",
        comment: "octahedron, 3 frames, Lossless, timing start 24 step 0.5",
        seq: Sequence::from_frames(octa, &frames)
            .unwrap()
            .with_timing(Some(Timing {
                start: 24.0,
                step: 0.5,
            })),
        options: opts(
            Quantisation::Lossless,
            PredictorChoice::Fixed(Predictor::Angle),
        ),
    });

    // 5. a fin (four triangles on one edge) and a bowtie touch, parallelogram throughout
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
    out.push(Case {
        name: "fin_parallelogram.dmc",
        comment:
            "non-manifold fin plus a vertex-touching fan, 3 frames, Fixed(Parallelogram), Bits(8)",
        seq: Sequence::from_frames(fin, &frames).unwrap(),
        options: opts(
            Quantisation::Bits(8),
            PredictorChoice::Fixed(Predictor::Parallelogram),
        ),
    });

    // 6. many small components and a 3x3 patch, ELP with the averaging first frame;
    //    one frame is coded with Average too (auto set {average, elp})
    let mut tris = vec![[0u32, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
    tris.extend([[3, 4, 7], [3, 7, 6], [4, 5, 8], [4, 8, 7]]);
    for k in 0..4u32 {
        tris.push([9 + 3 * k, 10 + 3 * k, 11 + 3 * k]);
    }
    let mut rng = Rng(0xABCD_EF01_2345_6789);
    let rest: Vec<f32> = (0..21 * 3).map(|_| rng.coord()).collect();
    let fresh: Vec<f32> = (0..21 * 3).map(|_| rng.coord()).collect();
    // frames 1-2 move affinely (elp wins), frame 3 is unrelated to frame 2 (average wins)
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
    out.push(Case {
        name: "components_elp_average.dmc",
        comment:
            "3x3 patch and four lone triangles, 3 frames of affine motion and one unrelated frame, \
                  Auto([Average, Elp]) with spatial_predictor Average, Step(0.0005)",
        seq: Sequence::from_frames(Connectivity::from_triangles(&tris), &frames).unwrap(),
        options: EncodeOptions {
            quantisation: Quantisation::Step(0.0005),
            predictor: PredictorChoice::Auto(vec![Predictor::Average, Predictor::Elp]),
            spatial_predictor: Predictor::Average,
            residual_coding: dynmesh::ResidualCoding::V1,
            traversal: TraversalKind::RegionGrowing,
            rdo: false,
            ..EncodeOptions::default()
        },
    });
    out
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

fn read_manifest(v: u16) -> Vec<Entry> {
    let path = golden_dir(v).join("manifest.json");
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let json = parse_json(&text).unwrap_or_else(|e| panic!("manifest.json: {e}"));
    let Some(Json::Arr(files)) = json.get("files") else {
        panic!("manifest.json has no \"files\" array");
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
// the tests

#[test]
fn golden_streams_decode_to_pinned_hashes() {
    for v in VERSIONS {
        let entries = read_manifest(v);
        assert!(
            entries.len() >= 4,
            "the manifest lists {} files",
            entries.len()
        );
        for e in &entries {
            assert_eq!(e.hash.len(), 16, "{}: hash {:?}", e.name, e.hash);
            assert!(!e.comment.is_empty(), "{}: empty comment", e.name);
            let bytes = fs::read(golden_dir(v).join(&e.name))
                .unwrap_or_else(|err| panic!("{}: {err}", e.name));
            let seq = decode(&bytes, &DecodeOptions::default())
                .unwrap_or_else(|err| panic!("{}: no longer decodes: {err}", e.name));
            let got = hash_sequence(&seq);
            assert_eq!(
                got, e.hash,
                "{}: decodes to different data than when it was pinned: a decoder change broke \
             bitstream compatibility (do NOT update the hash; fix the decoder, or bump the \
             bitstream version)",
                e.name
            );

            // the streaming decoder agrees
            let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
            let mut frames = Vec::new();
            let mut buf = vec![0.0f32; dec.frame_len()];
            while dec.next_frame_into(&mut buf).unwrap() {
                frames.push(buf.clone());
            }
            let refs: Vec<&[f32]> = frames.iter().map(Vec::as_slice).collect();
            let streamed = hash_parts(
                dec.header().vertex_count as usize,
                dec.connectivity(),
                &refs,
            );
            assert_eq!(streamed, e.hash, "{}: streaming decoder", e.name);
        }
    }
}

#[test]
fn golden_directory_holds_only_listed_files() {
    for v in VERSIONS {
        let listed: Vec<String> = read_manifest(v).into_iter().map(|e| e.name).collect();
        let mut seen = std::collections::HashSet::new();
        for n in &listed {
            assert!(seen.insert(n.clone()), "{n} listed twice");
        }
        for entry in fs::read_dir(golden_dir(v)).unwrap() {
            let name = entry.unwrap().file_name().into_string().unwrap();
            if name.ends_with(".dmc") {
                assert!(listed.contains(&name), "{name} is not in manifest.json");
            }
        }
    }
}

#[test]
fn golden_streams_match_their_generated_inputs() {
    for v in VERSIONS {
        // what the files decode to is close to what they were made from: checks the pinned
        // data is right, not only unchanged (independent of the encoder version)
        let entries = read_manifest(v);
        for case in cases(v) {
            let Some(e) = entries.iter().find(|e| e.name == case.name) else {
                continue;
            };
            let bytes = fs::read(golden_dir(v).join(&e.name)).unwrap();
            let back = decode(&bytes, &DecodeOptions::default()).unwrap();
            // with reorder the decoded vertices are renumbered: compare with the input
            // renumbered the way the encoder reports
            let renumbered;
            let input = if case.options.reorder {
                let (_, stats) = dynmesh::encode_with_stats(&case.seq, &case.options).unwrap();
                renumbered = dynmesh::reorder_vertices(
                    &case.seq,
                    &stats.vertex_map,
                    back.connectivity().clone(),
                )
                .unwrap();
                &renumbered
            } else {
                &case.seq
            };
            let case = Case {
                name: case.name,
                comment: case.comment,
                seq: input.clone(),
                options: case.options.clone(),
            };
            assert_eq!(back.connectivity(), case.seq.connectivity(), "{}", e.name);
            assert_eq!(back.frame_count(), case.seq.frame_count(), "{}", e.name);
            assert_eq!(back.timing(), case.seq.timing(), "{}", e.name);
            let step = Decoder::new(&bytes, &DecodeOptions::default())
                .unwrap()
                .header()
                .step;
            // half a step, or one with the rate-distortion optimisation
            let bound = if case.options.rdo
                && case.options.residual_coding != dynmesh::ResidualCoding::V1
            {
                step
            } else {
                step / 2.0
            };
            for (&a, &b) in case.seq.positions().iter().zip(back.positions()) {
                // (the output's rounding to f32 is relative to the decoded value)
                let tol = bound + 2.0 * f64::from(f32::EPSILON) * f64::from(a.abs().max(b.abs()));
                assert!(
                    (f64::from(a) - f64::from(b)).abs() <= tol,
                    "{}: {b} vs {a}",
                    e.name
                );
            }
        }
    }
}

#[test]
fn golden_every_case_has_a_file() {
    for v in VERSIONS {
        let listed: Vec<String> = read_manifest(v).into_iter().map(|e| e.name).collect();
        for case in cases(v) {
            assert!(
                listed.iter().any(|n| n == case.name),
                "golden case {} has no file yet: run `cargo test -p dynmesh --test golden -- \
             --ignored golden_generate_missing_files` and commit the result",
                case.name
            );
        }
    }
}

/// Golden files that today's encoder no longer reproduces byte for byte, with why
/// (the encoder improved; the files still decode to their pinned hashes, which
/// `golden_streams_decode_to_pinned_hashes` checks). Exactly these: a listed file that
/// re-encodes byte for byte again fails the test too.
const REENCODED_DIFFERENTLY: &[(u16, &str, &str)] = &[
    (5, "ref_grid_loop_auto.dmc", WALKED_SHARE),
    (6, "o2_grid_bending_mvavg2.dmc", WALKED_SHARE),
    (6, "o2_grid_bending_auto.dmc", WALKED_SHARE),
    (7, "rot_grid_turning_mvrot.dmc", WALKED_SHARE),
    (7, "rot_grid_turning_auto.dmc", WALKED_SHARE),
    (8, "fast_grid_turning_mvrot_fast.dmc", WALKED_SHARE),
    (8, "fast_grid_turning_auto.dmc", WALKED_SHARE),
    (9, "mpg_grid_turning_auto.dmc", WALKED_SHARE),
    (10, "tmp_grid_turning_auto.dmc", WALKED_SHARE),
    (3, "rans_grid_escapes.dmc", LOOKAHEAD),
    (6, "o2_grid_loop_mvavg2_context.dmc", LOOKAHEAD),
];

/// Why the files of [`REENCODED_DIFFERENTLY`] re-encode differently.
const LOOKAHEAD: &str =
    "the encoder looks a frame ahead where two trials of a small frame come close (session 10)";

/// Why the files of [`REENCODED_DIFFERENTLY`] re-encode differently.
const WALKED_SHARE: &str =
    "the encoder walks residual coding 3's neighbour share to the cheapest estimate (session 10)";

#[test]
fn golden_reencoding_is_byte_identical() {
    let mut changed = Vec::new();
    for v in VERSIONS {
        for case in cases(v) {
            let excused = REENCODED_DIFFERENTLY
                .iter()
                .any(|&(rv, name, _)| rv == v && name == case.name);
            let path = golden_dir(v).join(case.name);
            let Ok(stored) = fs::read(&path) else {
                continue;
            };
            let now = encode(&case.seq, &case.options).unwrap();
            if now != stored && !excused {
                changed.push(format!(
                    "v{v}/{} ({} bytes stored, {} bytes now)",
                    case.name,
                    stored.len(),
                    now.len()
                ));
            }
            // the list stays exact: a listed file must really have changed
            assert!(
                now != stored || !excused,
                "v{v}/{} re-encodes byte for byte: remove it from REENCODED_DIFFERENTLY",
                case.name
            );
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
         then list the old names in REENCODED_DIFFERENTLY, with why."
    );
}

/// Writes golden files that do not exist yet and appends their manifest entries. Never
/// rewrites an existing file or entry.
#[test]
#[ignore = "generator: run by hand to add new golden files"]
fn golden_generate_missing_files() {
    for v in VERSIONS {
        let dir = golden_dir(v);
        fs::create_dir_all(&dir).unwrap();
        let manifest = dir.join("manifest.json");
        let mut entries = if manifest.exists() {
            read_manifest(v)
        } else {
            Vec::new()
        };
        for case in cases(v) {
            let path = dir.join(case.name);
            let listed = entries.iter().any(|e| e.name == case.name);
            match (path.exists(), listed) {
                (true, true) => continue,
                (true, false) | (false, true) => panic!(
                    "{}: file and manifest disagree (one exists without the other); fix by hand",
                    case.name
                ),
                (false, false) => {}
            }
            let bytes = encode(&case.seq, &case.options).unwrap();
            let back = decode(&bytes, &DecodeOptions::default()).unwrap();
            fs::write(&path, &bytes).unwrap();
            entries.push(Entry {
                name: case.name.to_string(),
                hash: hash_sequence(&back),
                comment: case.comment.to_string(),
            });
            println!("wrote {} ({} bytes)", path.display(), bytes.len());
        }
        fs::write(&manifest, write_manifest(&entries)).unwrap();
    }
}
#[test]
fn golden_streams_use_the_predictors_they_claim() {
    let v = 1;
    // per-frame predictors as stored in the files (pinned with them)
    use Predictor::{Angle, Average, Elp, Mvavg, Parallelogram};
    let expect: [(&str, &[Predictor]); 5] = [
        ("tetra_angle.dmc", &[Parallelogram, Angle]),
        (
            "grid_auto.dmc",
            &[Parallelogram, Angle, Angle, Mvavg, Mvavg],
        ),
        ("polygons_mvavg.dmc", &[Parallelogram, Mvavg, Mvavg]),
        ("fin_parallelogram.dmc", &[Parallelogram; 3]),
        ("components_elp_average.dmc", &[Average, Elp, Elp, Average]),
    ];
    for (name, predictors) in expect {
        let bytes = fs::read(golden_dir(v).join(name)).unwrap();
        let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
        let mut buf = vec![0.0f32; dec.frame_len()];
        let mut got = Vec::new();
        while dec.next_frame_into(&mut buf).unwrap() {
            got.push(dec.last_predictor().unwrap());
        }
        assert_eq!(got, predictors, "{name}");
    }
    let bytes = fs::read(golden_dir(v).join("octa_lossless.dmc")).unwrap();
    let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
    let mut buf = vec![0.0f32; dec.frame_len()];
    while dec.next_frame_into(&mut buf).unwrap() {
        assert_eq!(dec.last_predictor(), None);
    }
}

#[test]
fn golden_files_carry_their_directory_version() {
    for v in VERSIONS {
        for e in read_manifest(v) {
            let bytes = fs::read(golden_dir(v).join(&e.name)).unwrap();
            let version = u16::from_le_bytes([bytes[8], bytes[9]]);
            assert_eq!(version, v, "{}: version {version} in v{v}/", e.name);
        }
    }
}

#[test]
fn golden_version_5_files_predict_from_older_frames() {
    for e in read_manifest(5) {
        let bytes = fs::read(golden_dir(5).join(&e.name)).unwrap();
        let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
        assert!(dec.header().reference_window > 1, "{}", e.name);
        let mut buf = vec![0.0f32; dec.frame_len()];
        let mut references = Vec::new();
        while dec.next_frame_into(&mut buf).unwrap() {
            references.push(dec.last_reference().unwrap());
        }
        assert_eq!(references[0], 1, "{}", e.name);
        assert!(
            references.iter().any(|&d| d > 1),
            "{}: {references:?}",
            e.name
        );
        assert!(
            references
                .iter()
                .all(|&d| d <= usize::from(dec.header().reference_window)),
            "{}",
            e.name
        );
    }
}

/// Every golden file of version `v` names `p` in its predictor set and codes frames
/// with it.
fn assert_version_files_use(v: u16, p: Predictor) {
    for e in read_manifest(v) {
        let bytes = fs::read(golden_dir(v).join(&e.name)).unwrap();
        let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
        assert!(dec.header().predictor_set.contains(&p), "{}", e.name);
        let mut buf = vec![0.0f32; dec.frame_len()];
        let mut used = Vec::new();
        while dec.next_frame_into(&mut buf).unwrap() {
            used.push(dec.last_predictor().unwrap());
        }
        assert!(used.contains(&p), "{}: {used:?}", e.name);
    }
}

#[test]
fn golden_version_7_files_use_mvrot() {
    assert_version_files_use(7, Predictor::Mvrot);
}

#[test]
fn golden_version_8_files_use_mvrot_fast() {
    assert_version_files_use(8, Predictor::MvrotFast);
}

#[test]
fn golden_version_6_files_use_mvavg2() {
    for e in read_manifest(6) {
        let bytes = fs::read(golden_dir(6).join(&e.name)).unwrap();
        let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
        let mut buf = vec![0.0f32; dec.frame_len()];
        let mut used = Vec::new();
        while dec.next_frame_into(&mut buf).unwrap() {
            used.push(dec.last_predictor().unwrap());
        }
        assert!(used.contains(&Predictor::Mvavg2), "{}: {used:?}", e.name);
        // never before frame 2
        assert!(!used[..2].contains(&Predictor::Mvavg2), "{}", e.name);
    }
}

/// The temporal share (`shares / 9`) of every predictive frame of a version 10 stream
/// with residual coding 4, read from its `FRAM` chunks: after the predictor byte (and
/// the reference byte when its bit 7 is set) comes the shares byte.
fn temporal_shares(bytes: &[u8]) -> Vec<u8> {
    let mut at = 10;
    let mut shares = Vec::new();
    while at + 8 <= bytes.len() {
        let kind = &bytes[at..at + 4];
        let len = u32::from_le_bytes(bytes[at + 4..at + 8].try_into().unwrap()) as usize;
        let payload = &bytes[at + 8..at + 8 + len];
        if kind == b"FRAM" {
            let skip = if payload[0] & 0x80 != 0 { 2 } else { 1 };
            shares.push(payload[skip] / 9);
        }
        at += 12 + len;
    }
    shares
}

#[test]
fn golden_version_10_lookahead_file_needs_the_lookahead() {
    // the encoder without its look ahead chooses otherwise on this input
    let case = cases(10)
        .into_iter()
        .find(|c| c.name == "tmp_grid_turning_loop_lookahead.dmc")
        .unwrap();
    let stored = fs::read(golden_dir(10).join(case.name)).unwrap();
    let greedy = EncodeOptions {
        lookahead: false,
        ..case.options.clone()
    };
    let without = encode(&case.seq, &greedy).unwrap();
    assert_ne!(without, stored);
    assert!(
        stored.len() < without.len(),
        "{} bytes with the look ahead, {} without",
        stored.len(),
        without.len()
    );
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
        predictor: PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        residual_coding: dynmesh::ResidualCoding::V1,
        spatial_predictor: Predictor::Parallelogram,
        ..default.clone()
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

#[test]
fn golden_version_10_drift_files_use_temporal_shares() {
    for e in read_manifest(10) {
        let bytes = fs::read(golden_dir(10).join(&e.name)).unwrap();
        let dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
        assert_eq!(
            dec.header().residual_coding,
            dynmesh::ResidualCoding::RansTemporal,
            "{}",
            e.name
        );
        let shares = temporal_shares(&bytes);
        assert_eq!(
            shares.len(),
            dec.header().frame_count as usize,
            "{}",
            e.name
        );
        if e.name.starts_with("tmp_drift_") {
            // frame 0 has no previous residuals; the drift leaves each vertex its own
            assert_eq!(shares[0], 0, "{}", e.name);
            assert!(shares.iter().any(|&s| s > 0), "{}: {shares:?}", e.name);
        }
    }
}
