//! Round trips over awkward meshes, motions, predictors and quantisations: faces come
//! back exactly, coordinates within half a step, lossless bit-exactly; the encoder is
//! deterministic; the streaming decoder agrees with the one-shot one; the statistics add
//! up. Plus the predictors' expected strengths and the encoder's input validation.

mod common;

use common::{animate, awkward_meshes, extent, predictor_choices, Mesh, Motion, Rng, MOTIONS};
use dynmesh::{
    decode, distortion, encode, inspect, Connectivity, DecodeOptions, Decoder, EncodeError,
    EncodeOptions, Encoder, Predictor, PredictorChoice, Quantisation, Sequence, Timing,
};

fn options(q: Quantisation, p: PredictorChoice) -> EncodeOptions {
    EncodeOptions {
        quantisation: q,
        predictor: p,
        ..EncodeOptions::default()
    }
}

/// Streams `bytes` through [`Decoder::next_frame_into`], returning every frame.
fn stream_frames(bytes: &[u8]) -> Vec<Vec<f32>> {
    let mut dec = Decoder::new(bytes, &DecodeOptions::default()).expect("streaming header");
    let mut frames = Vec::new();
    let mut buf = vec![0.0f32; dec.frame_len()];
    while dec.next_frame_into(&mut buf).expect("streaming frame") {
        frames.push(buf.clone());
    }
    assert_eq!(dec.frames_decoded(), frames.len());
    // a finished decoder stays finished
    assert!(!dec.next_frame_into(&mut buf).unwrap());
    frames
}

/// Checks everything a round trip must satisfy; returns the stream length.
fn check_roundtrip(seq: &Sequence, opts: &EncodeOptions, what: &str) -> usize {
    let (bytes, stats) = Encoder::new(opts)
        .encode(seq)
        .unwrap_or_else(|e| panic!("{what}: encode failed: {e}"));
    let again = encode(seq, opts).unwrap();
    assert!(bytes == again, "{what}: encoding twice differs");

    assert_eq!(stats.bytes, bytes.len(), "{what}: stats.bytes");
    assert_eq!(
        stats.bytes_header + stats.bytes_connectivity + stats.bytes_frames + stats.bytes_index,
        bytes.len(),
        "{what}: byte counts do not add up: {stats:?}"
    );

    let back = decode(&bytes, &DecodeOptions::default())
        .unwrap_or_else(|e| panic!("{what}: decode failed: {e}"));
    assert_eq!(back.vertex_count(), seq.vertex_count(), "{what}: vertices");
    assert_eq!(back.frame_count(), seq.frame_count(), "{what}: frames");
    assert_eq!(back.connectivity(), seq.connectivity(), "{what}: faces");
    assert_eq!(back.timing(), seq.timing(), "{what}: timing");

    match opts.quantisation {
        Quantisation::Lossless => {
            assert_eq!(stats.step, 0.0);
            for (i, (a, b)) in seq.positions().iter().zip(back.positions()).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "{what}: lossless coordinate {i}");
            }
        }
        q => {
            if let Quantisation::Step(s) = q {
                assert_eq!(stats.step, s, "{what}: stats.step");
            }
            let step = stats.step;
            assert!(step > 0.0, "{what}: step {step}");
            for (i, (&a, &b)) in seq.positions().iter().zip(back.positions()).enumerate() {
                let tol = stats.error_bound + 2.0 * f64::from(f32::EPSILON) * f64::from(a).abs();
                let err = (f64::from(a) - f64::from(b)).abs();
                assert!(
                    err <= tol,
                    "{what}: coordinate {i} (frame {}, vertex {}) is {b}, original {a}: error {err} > {tol}",
                    i / (3 * seq.vertex_count()),
                    (i / 3) % seq.vertex_count()
                );
            }
            let total: usize = stats.predictor_counts.iter().map(|c| c.1).sum();
            assert_eq!(total, seq.frame_count(), "{what}: predictor counts");
        }
    }

    let streamed = stream_frames(&bytes);
    assert_eq!(
        streamed.len(),
        back.frame_count(),
        "{what}: streamed frames"
    );
    for (f, fr) in streamed.iter().enumerate() {
        let same = fr
            .iter()
            .zip(back.frame(f))
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{what}: streamed frame {f} differs from decode()");
    }

    let (version, chunks) = inspect(&bytes).unwrap();
    // every stream is format 1.0
    assert_eq!(version, 0x0100, "{what}: version");
    if stats.reference_window > 1 {
        assert!(
            opts.quantisation != Quantisation::Lossless
                && (opts.reference_window >= 2
                    || (opts.reference_window == 0
                        && opts.residual_coding != dynmesh::ResidualCoding::V1)),
            "{what}: references not asked for"
        );
        assert!(stats.long_term_frames > 0, "{what}: an unused window");
    }
    let kinds: Vec<&str> = chunks.iter().map(|c| c.kind.as_str()).collect();
    // the frames: FGRP groups holding all of them, each group within the bound unless
    // it holds one frame, then the index (when asked for) and DEND
    let groups = kinds.iter().filter(|&&k| k == "FGRP").count();
    assert!(
        groups >= stats.key_frames,
        "{what}: fewer groups than segments"
    );
    let mut expected = vec!["HEAD", "CONN"];
    expected.extend(std::iter::repeat_n("FGRP", groups.max(1)));
    // (the index only where there are several segments)
    if opts.index && stats.key_frames > 1 {
        expected.push("SIDX");
    }
    expected.push("DEND");
    assert_eq!(kinds, expected, "{what}: chunk list");
    let frames: usize = chunks.iter().map(|c| c.frame_bytes.len()).sum();
    assert_eq!(frames, seq.frame_count(), "{what}: frames in the chunks");
    for c in chunks
        .iter()
        .filter(|c| c.kind == "FGRP" && c.frame_bytes.len() > 1)
    {
        assert!(
            c.bytes <= 12 + (1 << 16),
            "{what}: a group of {} bytes",
            c.bytes
        );
    }
    assert_eq!(
        10 + chunks.iter().map(|c| c.bytes).sum::<usize>(),
        bytes.len(),
        "{what}: chunk sizes"
    );
    bytes.len()
}

fn quantisations(seq: &Sequence) -> Vec<Quantisation> {
    let e = extent(seq);
    vec![
        Quantisation::Step(e * 1e-2),
        Quantisation::Step(e * 3e-5),
        Quantisation::Bits(4),
        Quantisation::Bits(8),
        Quantisation::Bits(12),
        Quantisation::Bits(16),
        Quantisation::Lossless,
    ]
}

fn sweep(meshes: &[Mesh], motions: &[Motion]) -> usize {
    let mut cases = 0;
    for (mi, mesh) in meshes.iter().enumerate() {
        for &motion in motions {
            let seq = animate(mesh, motion, 4, 1000 + mi as u64);
            for q in quantisations(&seq) {
                for p in predictor_choices() {
                    let what = format!("{} / {motion:?} / {q:?} / {p:?}", mesh.name);
                    check_roundtrip(&seq, &options(q, p), &what);
                    cases += 1;
                }
            }
        }
    }
    cases
}

#[test]
fn roundtrip_awkward_meshes_rigid_and_still() {
    let n = sweep(&awkward_meshes(), &[Motion::Rigid, Motion::Still]);
    assert!(n > 100);
}

#[test]
fn roundtrip_awkward_meshes_wobble_and_one_frame() {
    let n = sweep(&awkward_meshes(), &[Motion::Wobble, Motion::OneFrame]);
    assert!(n > 100);
}

#[test]
fn roundtrip_awkward_meshes_huge_and_tiny_coordinates() {
    let n = sweep(&awkward_meshes(), &[Motion::Huge, Motion::Tiny]);
    assert!(n > 100);
    assert_eq!(
        MOTIONS.len(),
        6,
        "every motion is swept by one of the tests"
    );
}

#[test]
fn roundtrip_larger_bumpy_grid_many_frames() {
    let mut rng = Rng::new(7);
    let mesh = common::grid(17, 13, 0.05, &mut rng);
    for motion in [Motion::Rigid, Motion::Wobble] {
        let seq = animate(&mesh, motion, 12, 99);
        for p in predictor_choices() {
            for q in [Quantisation::Bits(12), Quantisation::Step(1e-4)] {
                check_roundtrip(&seq, &options(q, p.clone()), &format!("{motion:?} {p:?}"));
            }
        }
    }
}

#[test]
fn roundtrip_random_polygon_soups() {
    // random faces over few vertices: non-manifold edges, duplicates, degenerate
    // faces, touching components and unreferenced vertices, all at once
    let mut rng = Rng::new(0x50);
    for round in 0..60 {
        let (n, faces) = common::random_soup(&mut rng, 20, 25);
        let mesh = Mesh {
            name: "soup",
            vertices: n,
            faces: Connectivity::from_polygons(&faces),
            rest: (0..n * 3).map(|_| rng.range(-1.0, 1.0) as f32).collect(),
        };
        let motion = MOTIONS[round % MOTIONS.len()];
        let seq = animate(&mesh, motion, 3, round as u64);
        for p in predictor_choices() {
            for q in [
                Quantisation::Bits(10),
                Quantisation::Step(1e-6 * extent(&seq)),
            ] {
                let what = format!("soup {round} {faces:?} / {motion:?} / {q:?} / {p:?}");
                check_roundtrip(&seq, &options(q, p.clone()), &what);
            }
        }
    }
}

#[test]
fn roundtrip_keeps_timing() {
    let mesh = common::tetrahedron();
    let seq = animate(&mesh, Motion::Rigid, 3, 1).with_timing(Some(Timing {
        start: 12.5,
        step: 0.25,
    }));
    for q in [Quantisation::Bits(10), Quantisation::Lossless] {
        check_roundtrip(
            &seq,
            &options(q, PredictorChoice::Fixed(Predictor::Angle)),
            "timing",
        );
    }
}

#[test]
fn roundtrip_with_average_first_frame_predictor() {
    let mut rng = Rng::new(3);
    for mesh in [
        common::kitchen_sink(&mut rng),
        common::grid(5, 5, 0.3, &mut rng),
    ] {
        let seq = animate(&mesh, Motion::Wobble, 3, 5);
        for p in predictor_choices() {
            let opts = EncodeOptions {
                quantisation: Quantisation::Bits(10),
                predictor: p.clone(),
                spatial_predictor: Predictor::Average,
                ..EncodeOptions::default()
            };
            check_roundtrip(&seq, &opts, &format!("{} average-first {p:?}", mesh.name));
        }
    }
}

#[test]
fn roundtrip_lossless_keeps_negative_zero_and_extremes() {
    let faces = Connectivity::from_triangles(&[[0, 1, 2]]);
    let frame = vec![
        -0.0f32,
        0.0,
        f32::MIN_POSITIVE,
        f32::MAX,
        f32::MIN,
        1.0e-45, // subnormal
        -1.0e-40,
        std::f32::consts::PI,
        -7.0,
    ];
    let seq = Sequence::from_frames(faces, &[frame.clone(), frame]).unwrap();
    check_roundtrip(
        &seq,
        &options(
            Quantisation::Lossless,
            PredictorChoice::Fixed(Predictor::Elp),
        ),
        "lossless extremes",
    );
}

#[test]
fn auto_set_order_and_repeats_do_not_change_the_stream() {
    let mut rng = Rng::new(11);
    let seq = animate(&common::grid(6, 6, 0.2, &mut rng), Motion::Rigid, 4, 2);
    let a = encode(
        &seq,
        &options(
            Quantisation::Bits(12),
            PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        ),
    )
    .unwrap();
    let b = encode(
        &seq,
        &options(
            Quantisation::Bits(12),
            PredictorChoice::Auto(vec![Predictor::Mvavg, Predictor::Angle, Predictor::Mvavg]),
        ),
    )
    .unwrap();
    assert!(a == b);
}

#[test]
fn auto_is_never_larger_than_its_best_member_by_more_than_header_bits() {
    // Auto picks, per frame, the smallest payload; its frames cost at most the best
    // fixed predictor's frames plus per-frame model drift. Check the weak, robust form:
    // Auto over all five is no larger than 1.05x the smallest Fixed over the same set.
    let mut rng = Rng::new(12);
    let mesh = common::grid(12, 12, 0.1, &mut rng);
    for motion in [Motion::Rigid, Motion::Wobble] {
        let seq = animate(&mesh, motion, 6, 3);
        let q = Quantisation::Step(1e-4);
        let best_fixed = Predictor::ALL
            .iter()
            .map(|&p| {
                encode(&seq, &options(q, PredictorChoice::Fixed(p)))
                    .unwrap()
                    .len()
            })
            .min()
            .unwrap();
        let auto = encode(
            &seq,
            &options(q, PredictorChoice::Auto(Predictor::ALL.to_vec())),
        )
        .unwrap()
        .len();
        assert!(
            auto as f64 <= best_fixed as f64 * 1.05,
            "{motion:?}: auto {auto} bytes, best fixed {best_fixed}"
        );
    }
}

#[test]
fn auto_retries_a_resting_candidate_within_a_few_frames() {
    // a 48 x 48 grid (above the size where auto estimates and rests its losers): 30
    // frames of a bumpy surface translating (mvavg exact, parallelogram far worse, so
    // it rests, longer and longer), then 14 frames of the flat grid under a new shear
    // every frame (parallelogram exact on any affine image of the plane, mvavg not)
    let mut rng = Rng::new(31);
    let mesh = common::grid(48, 48, 0.05, &mut rng);
    let frames: Vec<Vec<f32>> = (0..44)
        .map(|f| {
            let (a, b) = (rng.range(0.8, 1.2) as f32, rng.range(-0.3, 0.3) as f32);
            mesh.rest
                .chunks_exact(3)
                .flat_map(|p| {
                    if f < 30 {
                        [p[0] + 0.01 * f as f32, p[1], p[2]]
                    } else {
                        [a * p[0] + b * p[1], p[1], 0.0]
                    }
                })
                .collect()
        })
        .collect();
    let seq = Sequence::from_frames(mesh.faces.clone(), &frames).unwrap();
    let auto = PredictorChoice::Auto(vec![Predictor::Mvavg, Predictor::Parallelogram]);
    let (_, stats) = dynmesh::Encoder::new(&options(Quantisation::Bits(12), auto))
        .encode(&seq)
        .unwrap();
    let count = |p: Predictor| {
        stats
            .predictor_counts
            .iter()
            .find(|c| c.0 == p)
            .map_or(0, |c| c.1)
    };
    // frame 0 is parallelogram anyway; of the 14 sheared frames at most the first 4
    // pass while it rests (a far loser rests at most 4 frames; parallelogram, stale
    // by then, could rest 16, but the first sheared frame codes much larger than the
    // last translated one, which wakes every resting candidate)
    assert!(
        count(Predictor::Mvavg) >= 29,
        "{:?}",
        stats.predictor_counts
    );
    assert!(
        count(Predictor::Parallelogram) >= 11,
        "{:?}",
        stats.predictor_counts
    );
}

// ---------------------------------------------------------------------------------
// the predictors' strengths

#[test]
fn angle_beats_elp_under_rigid_motion() {
    let mut rng = Rng::new(21);
    // bumpy, so that the parallelogram rule is far from exact and ELP's error
    // (R - I)(para - p) is large; the angle predictor is exact under rigid motion
    let mesh = common::grid(16, 16, 0.2, &mut rng);
    let seq = animate(&mesh, Motion::Rigid, 8, 0);
    let q = Quantisation::Step(1e-5);
    let angle = encode(&seq, &options(q, PredictorChoice::Fixed(Predictor::Angle)))
        .unwrap()
        .len();
    let elp = encode(&seq, &options(q, PredictorChoice::Fixed(Predictor::Elp)))
        .unwrap()
        .len();
    assert!(
        (angle as f64) < 0.6 * elp as f64,
        "angle {angle} bytes vs elp {elp} bytes"
    );
}

#[test]
fn mvavg_frames_cost_almost_nothing_under_pure_translation() {
    // Coordinates on a 1/64 grid, translations by multiples of 1/64 and a step of 1/64:
    // every reconstruction is exact, every residual after frame 0 except the first
    // vertex's is zero.
    let w = 12u32;
    let mut rng = Rng::new(5);
    let mut mesh = common::grid(w, w, 0.0, &mut rng);
    for (i, c) in mesh.rest.iter_mut().enumerate() {
        if i % 3 == 2 {
            *c = (rng.below(16) as f32) / 64.0;
        } else {
            *c = (*c * (w - 1) as f32 * 8.0).round() / 64.0;
        }
    }
    let frames: Vec<Vec<f32>> = (0..10)
        .map(|f| {
            let t = [f as f32 * 5.0 / 64.0, -(f as f32) * 3.0 / 64.0, 1.0 / 64.0];
            mesh.rest
                .chunks_exact(3)
                .flat_map(|p| [p[0] + t[0], p[1] + t[1], p[2] + t[2] * f as f32])
                .collect()
        })
        .collect();
    let seq = Sequence::from_frames(mesh.faces.clone(), &frames).unwrap();
    let (bytes, _) = Encoder::new(&EncodeOptions {
        // the gate's parallelogram is exact on the grid (the mean of several
        // divides by their count)
        spatial_predictor: Predictor::Parallelogram,
        // rounding to the nearest index: exact residuals stay exact (the
        // optimisation may move an index by one step wherever its models say so)
        rdo: false,
        ..options(
            Quantisation::Step(1.0 / 64.0),
            PredictorChoice::Fixed(Predictor::Mvavg),
        )
    })
    .encode(&seq)
    .unwrap();
    let (_, chunks) = inspect(&bytes).unwrap();
    let frame_chunks: Vec<usize> = chunks
        .iter()
        .flat_map(|c| c.frame_bytes.iter().copied())
        .collect();
    assert_eq!(frame_chunks.len(), 10);
    let later = &frame_chunks[1..];
    let per_frame = later.iter().sum::<usize>() as f64 / later.len() as f64;
    // 144 vertices: frame 0 needs well over 100 bytes; a translated frame ~ framing +
    // predictor id + Rice parameters + a few bytes of range coder.
    assert!(
        frame_chunks[0] > 60,
        "frame 0 is {} bytes; the test is not testing what it should",
        frame_chunks[0]
    );
    assert!(
        per_frame <= 30.0,
        "translated frames cost {per_frame} bytes each ({later:?})"
    );
    // once the models have adapted, a frame is its fixed fields (with the default rANS
    // coding: 12 bytes of chunk framing, the predictor id and the 4-byte rANS state) and
    // a few bytes
    assert!(
        later[1..].iter().all(|&b| b <= 26),
        "frames after the second: {later:?}"
    );
    let back = decode(&bytes, &DecodeOptions::default()).unwrap();
    // exact up to f64 rounding of the averages (a zero may come back as 1e-17)
    let worst = seq
        .positions()
        .iter()
        .zip(back.positions())
        .map(|(a, b)| (f64::from(*a) - f64::from(*b)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "not exact on the 1/64 grid: error {worst}");
}

#[test]
fn elp_beats_mvavg_on_affine_moving_planar_grid() {
    let mut rng = Rng::new(8);
    let mesh = common::grid(14, 14, 0.0, &mut rng);
    let frames: Vec<Vec<f32>> = (0..8)
        .map(|f| {
            let s = f as f64 * 0.1;
            // shear, anisotropic scale, rotation-ish and translation: affine
            let m = [
                [1.0 + s, 0.3 * s, 0.0],
                [-0.2 * s, 1.0 - 0.4 * s, 0.0],
                [0.5 * s, 0.1 * s, 1.0],
            ];
            let t = [0.2 * s, -0.1 * s, 0.05 * s];
            mesh.rest
                .chunks_exact(3)
                .flat_map(|p| {
                    let p = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
                    (0..3).map(move |k| {
                        (m[k][0] * p[0] + m[k][1] * p[1] + m[k][2] * p[2] + t[k]) as f32
                    })
                })
                .collect()
        })
        .collect();
    let seq = Sequence::from_frames(mesh.faces.clone(), &frames).unwrap();
    let q = Quantisation::Step(1e-5);
    let frames_bytes = |p: Predictor| {
        let opts = EncodeOptions {
            // the predictors alone: the rANS coding's temporal shares take most of
            // mvavg's error under affine motion (it repeats from frame to frame)
            residual_coding: dynmesh::ResidualCoding::V1,
            ..options(q, PredictorChoice::Fixed(p))
        };
        let (_, stats) = Encoder::new(&opts).encode(&seq).unwrap();
        stats.bytes_frames
    };
    let elp = frames_bytes(Predictor::Elp);
    let mvavg = frames_bytes(Predictor::Mvavg);
    let near_zero = 8 * 40 + 196; // framing plus ~1 bit a vertex a frame
    assert!(
        (elp as f64) < 0.5 * mvavg as f64 || elp < near_zero,
        "elp frames {elp} bytes vs mvavg {mvavg}"
    );
}

// ---------------------------------------------------------------------------------
// encoder input validation

fn small_seq() -> Sequence {
    animate(&common::tetrahedron(), Motion::Wobble, 2, 4)
}

#[test]
fn encode_rejects_invalid_steps() {
    let seq = small_seq();
    for s in [0.0, -0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let r = encode(
            &seq,
            &options(
                Quantisation::Step(s),
                PredictorChoice::Fixed(Predictor::Angle),
            ),
        );
        match r {
            Err(EncodeError::InvalidStep(x)) => assert!(x.to_bits() == s.to_bits()),
            other => panic!("step {s}: {other:?}"),
        }
    }
}

#[test]
fn encode_rejects_bits_out_of_range() {
    let seq = small_seq();
    for b in [0u32, 31, 32, 64, u32::MAX] {
        let r = encode(
            &seq,
            &options(
                Quantisation::Bits(b),
                PredictorChoice::Fixed(Predictor::Angle),
            ),
        );
        assert!(
            matches!(r, Err(EncodeError::InvalidOption(_))),
            "bits {b}: {r:?}"
        );
    }
    for b in [1u32, 30] {
        let r = encode(
            &seq,
            &options(
                Quantisation::Bits(b),
                PredictorChoice::Fixed(Predictor::Angle),
            ),
        );
        assert!(r.is_ok(), "bits {b}: {r:?}");
    }
}

#[test]
fn encode_rejects_empty_auto_set() {
    let r = encode(
        &small_seq(),
        &options(Quantisation::Bits(8), PredictorChoice::Auto(vec![])),
    );
    assert!(matches!(r, Err(EncodeError::InvalidOption(_))), "{r:?}");
}

#[test]
fn encode_rejects_temporal_first_frame_predictor() {
    for p in [Predictor::Elp, Predictor::Mvavg, Predictor::Angle] {
        let opts = EncodeOptions {
            spatial_predictor: p,
            ..EncodeOptions::default()
        };
        let r = encode(&small_seq(), &opts);
        assert!(
            matches!(r, Err(EncodeError::InvalidOption(_))),
            "{p:?}: {r:?}"
        );
    }
}

#[test]
fn encode_rejects_step_too_small_for_residual_range() {
    let faces = Connectivity::from_triangles(&[[0, 1, 2]]);
    let frame = vec![0.0f32, 0.0, 0.0, 1.0e6, 0.0, 0.0, 0.0, 1.0e6, 0.0];
    let seq = Sequence::from_frames(faces, &[frame.clone(), frame]).unwrap();
    for p in common::predictor_choices() {
        let r = encode(&seq, &options(Quantisation::Step(1e-9), p.clone()));
        assert!(
            matches!(r, Err(EncodeError::StepTooSmall { frame: 0, .. })),
            "{p:?}: {r:?}"
        );
    }
    // a temporal residual out of range in a later frame is caught too
    let f0 = vec![0.0f32; 9];
    let f1 = vec![0.0f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0e6];
    let seq = Sequence::from_frames(Connectivity::from_triangles(&[[0, 1, 2]]), &[f0, f1]).unwrap();
    let r = encode(
        &seq,
        &options(
            Quantisation::Step(1e-9),
            PredictorChoice::Fixed(Predictor::Mvavg),
        ),
    );
    assert!(
        matches!(
            r,
            Err(EncodeError::StepTooSmall {
                frame: 1,
                vertex: 2,
                ..
            })
        ),
        "{r:?}"
    );
}

#[test]
fn encode_accepts_a_still_single_point_with_bits() {
    // zero bounding box: Bits needs some step; everything must still be exact
    let seq = Sequence::new(1, Connectivity::new(), vec![3.5, -2.0, 1.0, 3.5, -2.0, 1.0]).unwrap();
    for b in [1u32, 12, 30] {
        let bytes = encode(
            &seq,
            &options(
                Quantisation::Bits(b),
                PredictorChoice::Fixed(Predictor::Mvavg),
            ),
        )
        .unwrap();
        let back = decode(&bytes, &DecodeOptions::default()).unwrap();
        assert_eq!(back.positions(), seq.positions());
    }
}

#[test]
fn encode_never_writes_a_stream_it_cannot_decode() {
    let faces = Connectivity::from_triangles(&[[0, 1, 2]]);
    let frame = vec![
        f32::MAX,
        0.0,
        -f32::MAX,
        -f32::MAX,
        f32::MAX,
        1.0,
        0.0,
        0.0,
        f32::MAX,
    ];
    let seq = Sequence::from_frames(faces, &[frame.clone(), frame]).unwrap();
    for q in [
        Quantisation::Bits(4),
        Quantisation::Bits(12),
        Quantisation::Step(1e37),
        Quantisation::Step(3e38),
    ] {
        for p in predictor_choices() {
            // refusing is fine; writing an undecodable stream is not
            if encode(&seq, &options(q, p.clone())).is_ok() {
                check_roundtrip(&seq, &options(q, p.clone()), &format!("{q:?} {p:?}"));
            }
        }
    }
}

#[test]
fn encode_with_30_bits_round_trips_or_says_step_too_small() {
    let mut rng = Rng::new(30);
    let meshes = [
        common::grid(5, 5, 0.3, &mut rng),
        common::point_cloud(&mut rng),
        common::kitchen_sink(&mut rng),
    ];
    let mut ok = 0;
    for mesh in &meshes {
        for motion in [Motion::Rigid, Motion::Wobble] {
            let seq = animate(mesh, motion, 3, 8);
            for p in predictor_choices() {
                let o = options(Quantisation::Bits(30), p.clone());
                match encode(&seq, &o) {
                    Ok(_) => {
                        check_roundtrip(&seq, &o, &format!("{} {motion:?} {p:?}", mesh.name));
                        ok += 1;
                    }
                    Err(EncodeError::StepTooSmall { .. }) => {}
                    Err(e) => panic!("{} {motion:?} {p:?}: {e}", mesh.name),
                }
            }
        }
    }
    assert!(ok > 0, "30 bits never worked");
}

#[test]
fn distortion_of_a_round_trip_is_within_the_error_bound() {
    let mut rng = Rng::new(40);
    let seq = animate(&common::grid(9, 9, 0.2, &mut rng), Motion::Wobble, 5, 1);
    let step = 1e-3;
    let (bytes, stats) = Encoder::new(&options(
        Quantisation::Step(step),
        PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
    ))
    .encode(&seq)
    .unwrap();
    assert_eq!(stats.error_bound, step);
    let back = decode(&bytes, &DecodeOptions::default()).unwrap();
    let d = distortion(&seq, &back).unwrap();
    assert!(d.max_error <= step + 1e-6, "{d:?}");
    assert!(d.kg > 0.0 && d.kg < 1.0, "{d:?}");
    let (lo, hi) = seq.bounding_box();
    let diag = (0..3)
        .map(|k| (f64::from(hi[k]) - f64::from(lo[k])).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(d.max_error_rel <= (3.0f64).sqrt() * (step + 1e-6) / diag);
    assert!(d.rmse_rel <= d.max_error_rel);
    assert_eq!(distortion(&seq, &seq).unwrap().max_error, 0.0);
    let one = animate(&common::grid(9, 9, 0.2, &mut rng), Motion::OneFrame, 1, 1);
    assert!(distortion(&seq, &one).is_none(), "frame counts differ");
}

#[test]
fn roundtrip_with_every_residual_coding_and_key_frames() {
    // both residual codings, with key frames every other frame and none, with and
    // without the index, over the awkward meshes
    use dynmesh::{KeyframeInterval, ResidualCoding};
    for mesh in awkward_meshes() {
        for (k, motion) in [Motion::Rigid, Motion::Wobble].into_iter().enumerate() {
            let seq = animate(&mesh, motion, 5, 40 + k as u64);
            for residual_coding in ResidualCoding::ALL {
                for (keyframe_interval, index) in [
                    (KeyframeInterval::None, true),
                    (KeyframeInterval::Frames(2), true),
                    (KeyframeInterval::Frames(2), false),
                ] {
                    for p in [
                        PredictorChoice::Fixed(Predictor::Parallelogram),
                        PredictorChoice::Auto(Predictor::ALL.to_vec()),
                    ] {
                        let opts = EncodeOptions {
                            quantisation: Quantisation::Bits(11),
                            predictor: p.clone(),
                            residual_coding,
                            keyframe_interval,
                            index,
                            ..EncodeOptions::default()
                        };
                        let what = format!(
                            "{} {motion:?} {residual_coding:?} {keyframe_interval:?} index {index} {p:?}",
                            mesh.name
                        );
                        check_roundtrip(&seq, &opts, &what);
                        let (bytes, stats) = Encoder::new(&opts).encode(&seq).unwrap();
                        let dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
                        let expect = keyframe_interval.frames(None);
                        assert_eq!(dec.header().keyframe_interval, expect, "{what}");
                        assert_eq!(stats.keyframe_interval, expect, "{what}");
                        let keys = if expect == 0 {
                            1
                        } else {
                            5usize.div_ceil(expect as usize)
                        };
                        assert_eq!(stats.key_frames, keys, "{what}");
                        assert_eq!(stats.bytes_index > 0, index && keys > 1, "{what}");
                    }
                }
            }
        }
    }
}

#[test]
fn roundtrip_with_reorder_on_awkward_meshes() {
    use dynmesh::reorder_vertices;
    for mesh in awkward_meshes() {
        let seq = animate(&mesh, Motion::Wobble, 3, 9);
        let opts = EncodeOptions {
            quantisation: Quantisation::Bits(12),
            order: dynmesh::Order::Free,
            ..EncodeOptions::default()
        };
        let (bytes, stats) = Encoder::new(&opts).encode(&seq).unwrap();
        let back = decode(&bytes, &DecodeOptions::default()).unwrap();
        let expect =
            reorder_vertices(&seq, &stats.vertex_map, back.connectivity().clone()).unwrap();
        for (i, (&a, &b)) in expect.positions().iter().zip(back.positions()).enumerate() {
            let tol = stats.error_bound + 2.0 * f64::from(f32::EPSILON) * f64::from(a).abs();
            assert!(
                (f64::from(a) - f64::from(b)).abs() <= tol,
                "{}: coordinate {i}",
                mesh.name
            );
        }
    }
}
