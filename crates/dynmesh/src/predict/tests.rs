use super::*;

fn rotate(p: [f64; 3], axis: [f64; 3], angle: f64, t: [f64; 3]) -> [f64; 3] {
    // Rodrigues' formula about a unit axis
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let k = [axis[0] / n, axis[1] / n, axis[2] / n];
    let (s, c) = angle.sin_cos();
    let kxp = [
        k[1] * p[2] - k[2] * p[1],
        k[2] * p[0] - k[0] * p[2],
        k[0] * p[1] - k[1] * p[0],
    ];
    let kdp = k[0] * p[0] + k[1] * p[1] + k[2] * p[2];
    let mut out = [0.0; 3];
    for i in 0..3 {
        out[i] = p[i] * c + kxp[i] * s + k[i] * kdp * (1.0 - c) + t[i];
    }
    out
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
}

#[test]
fn angle_is_exact_under_rigid_motion() {
    let quads = [
        [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.3, 0.8, 0.1],
            [0.6, -0.7, 0.4],
        ],
        [
            [2.0, 1.0, -1.0],
            [2.5, 3.0, -0.5],
            [0.1, 2.0, 0.0],
            [3.0, 2.0, 1.0],
        ],
    ];
    let motions = [
        ([0.0, 0.0, 1.0], 0.7, [1.0, -2.0, 0.5]),
        ([1.0, 2.0, -0.5], 2.9, [-10.0, 0.1, 3.0]),
        ([0.3, -1.0, 0.2], -1.3, [0.0, 0.0, 0.0]),
    ];
    for q in quads {
        for (axis, ang, t) in motions {
            let moved: Vec<[f64; 3]> = q.iter().map(|&p| rotate(p, axis, ang, t)).collect();
            let pred = angle::predict(q, [moved[0], moved[1], moved[2]]);
            assert!(close(pred, moved[3], 1e-12), "{pred:?} vs {:?}", moved[3]);
        }
    }
}

#[test]
fn angle_falls_back_on_degenerate_triangles() {
    // collinear supporting triangle: falls back to elp, which is exact for translation
    let prev = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.5, 1.0, 0.0],
    ];
    let t = [0.25, -0.5, 2.0];
    let cur = [add(prev[0], t), add(prev[1], t), add(prev[2], t)];
    let p = angle::predict(prev, cur);
    assert!(close(p, add(prev[3], t), 1e-15));
    // zero-length gate edge in the new frame
    let cur = [[0.0; 3], [0.0; 3], [1.0, 1.0, 1.0]];
    assert!(angle::predict(prev, cur).iter().all(|c| c.is_finite()));
}

/// A planar grid under an affine map, as a flat f64 frame, `n x n` vertices.
fn affine_grid(n: u32, m: [[f64; 3]; 3], t: [f64; 3]) -> Vec<f64> {
    let mut out = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let (u, v) = (x as f64 * 0.5, y as f64 * 0.25);
            for r in 0..3 {
                out.push(m[r][0] * u + m[r][1] * v + m[r][2] + t[r]);
            }
        }
    }
    out
}

#[test]
fn parallelogram_and_elp_are_exact_on_affine_grids() {
    let n = 4;
    let f0 = affine_grid(
        n,
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        [0.0; 3],
    );
    let f1 = affine_grid(
        n,
        [[1.5, 0.25, 0.0], [0.5, 1.0, 0.0], [0.125, -0.5, 1.0]],
        [2.0, 1.0, -3.0],
    );
    // vertex 5 = (1,1) through gate (1,0)-(0,1)... use the cell: c = 0 (0,0), a = 1 (1,0), b = 4 (0,1), v = 5 (1,1)
    let s = Support {
        vertex: 5,
        stencil: Stencil::Gate { a: 1, b: 4, c: 0 },
        neighbours: &[1, 4],
        parallelograms: &[],
    };
    let expect = at(&f1, 5);
    let p = predict_spatial(Predictor::Parallelogram, &s, &f1, [0.0; 3]);
    assert!(close(p, expect, 1e-12));
    // without parallelograms multi-parallelogram is the gate's, bit for bit; with two
    // (the gate's and the one across the opposite cell) their mean, exact on an
    // affine grid too
    let gate = predict_spatial(Predictor::MultiParallelogram, &s, &f1, [0.0; 3]);
    assert_eq!(gate.map(f64::to_bits), p.map(f64::to_bits));
    let two = Support {
        parallelograms: &[[1, 4, 0], [6, 9, 10]],
        ..s
    };
    let m = predict_spatial(Predictor::MultiParallelogram, &two, &f1, [0.0; 3]);
    assert!(close(m, expect, 1e-12));
    let pg = |[x, y, z]: [u32; 3]| {
        let (x, y, z) = (at(&f1, x), at(&f1, y), at(&f1, z));
        [0, 1, 2].map(|k| (x[k] + y[k]) - z[k])
    };
    let (a, b) = (pg([1, 4, 0]), pg([6, 9, 10]));
    let mean = [0, 1, 2].map(|k| ((0.0 + a[k]) + b[k]) / 2.0);
    assert_eq!(m.map(f64::to_bits), mean.map(f64::to_bits));
    let p = predict_temporal(Predictor::Elp, &s, &f0, &f1);
    assert!(close(p, expect, 1e-12));
}

#[test]
fn mvavg_is_exact_under_translation() {
    let f0: Vec<f64> = (0..30).map(|i| ((i * 7919) % 31) as f64 * 0.1).collect();
    let t = [0.5, -1.25, 3.0];
    let f1: Vec<f64> = f0.iter().enumerate().map(|(i, x)| x + t[i % 3]).collect();
    let s = Support {
        vertex: 9,
        stencil: Stencil::Gate { a: 1, b: 2, c: 3 },
        neighbours: &[1, 2, 5, 7],
        parallelograms: &[],
    };
    let p = predict_temporal(Predictor::Mvavg, &s, &f0, &f1);
    assert!(close(p, at(&f1, 9), 1e-12));
    for stencil in [
        Stencil::Start,
        Stencil::Edge { a: 4 },
        Stencil::Pair { a: 4, b: 6 },
    ] {
        let s = Support { stencil, ..s };
        for pr in [Predictor::Mvavg, Predictor::Elp, Predictor::Angle] {
            assert!(close(
                predict_temporal(pr, &s, &f0, &f1),
                if stencil == Stencil::Start {
                    at(&f0, 9)
                } else {
                    at(&f1, 9)
                },
                1e-12
            ));
        }
    }
}

#[test]
fn names_and_ids_round_trip() {
    for p in Predictor::ALL {
        assert_eq!(Predictor::from_id(p.id()), Some(p));
        assert_eq!(Predictor::from_name(p.name()), Some(p));
    }
    assert_eq!(Predictor::from_id(0), None);
}

/// Positions of a small bumpy patch, and the same patch turned about `axis` and moved.
fn patch_and_turned(axis: [f64; 3], angle: f64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let patch: Vec<[f64; 3]> = (0..9)
        .map(|k| {
            let (x, y) = ((k % 3) as f64, (k / 3) as f64);
            [
                x * 0.5 + 3.0,
                y * 0.5 - 1.0,
                0.1 * ((x * y) % 2.0) + 0.05 * x,
            ]
        })
        .collect();
    let turned = patch
        .iter()
        .map(|&p| rotate(p, axis, angle, [0.25, -1.0, 2.0]))
        .collect();
    (patch, turned)
}

/// Four points on the x axis, and the same turned about z.
fn turned_line() -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let line: Vec<[f64; 3]> = (0..4).map(|k| [k as f64, 0.0, 0.0]).collect();
    let moved = line
        .iter()
        .map(|&q| rotate(q, [0.0, 0.0, 1.0], 0.5, [0.0; 3]))
        .collect();
    (line, moved)
}

/// A gate's support, its coded neighbours' means now and before, and the vertex.
type Gate = ([u32; 3], ([f64; 3], [f64; 3]), [f64; 3]);

/// A gate over three points that all sit at one place (no spread).
fn flat_gate() -> Gate {
    (
        [0, 1, 2],
        ([1.5, 2.0, 3.0], [1.0, 2.0, 3.0]),
        [1.0, 2.5, 3.0],
    )
}

/// `mvrot-fast` for vertex `v` at `p[v]`, every vertex's moments taken about `origins`.
fn fast(
    p: &[[f64; 3]],
    c: &[[f64; 3]],
    support: &[u32],
    (now, before): ([f64; 3], [f64; 3]),
    v: [f64; 3],
    origins: ([f64; 3], [f64; 3]),
) -> [f64; 3] {
    let moments: Vec<_> = p
        .iter()
        .zip(c)
        .map(|(&a, &b)| rotation::moments(a, b, origins))
        .collect();
    rotation::predict_fast(&moments, support, now, before, v)
}

#[test]
fn mvrot_fast_is_exact_under_rigid_motion() {
    for (axis, angle) in [
        ([0.0, 0.0, 1.0], 0.3),
        ([1.0, 2.0, -0.5], 1.1),
        ([0.3, -0.2, 0.9], 2.9),
        ([0.0, 1.0, 0.0], std::f64::consts::PI),
        ([1.0, 0.0, 0.0], 0.0),
    ] {
        let (p, c) = patch_and_turned(axis, angle);
        let support = [0u32, 1, 2, 3, 5, 6, 7, 8];
        let nb = [1u32, 3, 5];
        let before = linear::average_of(&p, &nb);
        let now = linear::average_of(&c, &nb);
        // the origins (the first coded vertex) do not change the fit
        for origins in [
            (p[0], c[0]),
            ([0.0; 3], [0.0; 3]),
            (p[8], [100.0, -50.0, 7.0]),
        ] {
            let pred = fast(&p, &c, &support, (now, before), p[4], origins);
            assert!(
                close(pred, c[4], 1e-9),
                "{axis:?} {angle}: {pred:?} {:?}",
                c[4]
            );
        }
    }
}

#[test]
fn mvrot_fast_turns_with_deformed_patches() {
    // a turned patch with a deformation of about a tenth of its spacing: the fit is no
    // longer exact, but it still follows the turn
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut noise = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for (axis, angle) in [([0.0, 0.0, 1.0], 0.4), ([1.0, 2.0, -0.5], 1.3)] {
        let (p, mut c) = patch_and_turned(axis, angle);
        for q in c.iter_mut() {
            for x in q.iter_mut() {
                *x += 0.05 * noise();
            }
        }
        let support = [0u32, 1, 2, 3, 5, 6, 7, 8];
        let nb = [1u32, 3, 5];
        let before = linear::average_of(&p, &nb);
        let now = linear::average_of(&c, &nb);
        let quick = fast(&p, &c, &support, (now, before), p[4], (p[0], c[0]));
        // far better than mvavg's, which misses the turn
        let mv = motion(now, before, p[4]);
        let err = |x: [f64; 3]| (0..3).map(|k| (x[k] - c[4][k]).abs()).fold(0.0, f64::max);
        assert!(err(quick) < 0.5 * err(mv), "{} {}", err(quick), err(mv));
    }
}

#[test]
fn mvrot_fast_falls_back_to_mvavg_where_the_fit_is_degenerate() {
    let (p, c) = (vec![[1.0, 2.0, 3.0]; 4], vec![[1.5, 2.0, 3.0]; 4]);
    let (support, (now, before), v) = flat_gate();
    let origins = (p[0], c[0]);
    // no spread, and no support
    assert_eq!(
        fast(&p, &c, &support, (now, before), v, origins),
        motion(now, before, v)
    );
    assert_eq!(
        fast(&p, &c, &[], (now, before), v, origins),
        motion(now, before, v)
    );
    // a support vertex without moments
    assert_eq!(
        fast(&p, &c, &[0, 9], (now, before), v, origins),
        motion(now, before, v)
    );
    // non-finite values and coordinates whose squares overflow
    for bad in [f64::NAN, f64::INFINITY, 1e200] {
        let mut q = p.clone();
        q[1] = [bad, 0.0, 1.0];
        let pred = fast(&q, &c, &support, (now, before), v, origins);
        assert_eq!(pred, motion(now, before, v), "{bad}");
    }
    // collinear points: Horn's largest eigenvalue is double, the adjugate vanishes, and
    // the prediction is mvavg's
    let (line, moved) = turned_line();
    let nb = [0u32, 1, 2];
    let b = linear::average_of(&line, &nb);
    let n = linear::average_of(&moved, &nb);
    let pred = fast(&line, &moved, &nb, (n, b), line[3], (line[0], moved[0]));
    assert_eq!(pred, motion(n, b, line[3]));
    // a nearly collinear strip still turns
    let strip: Vec<[f64; 3]> = (0..6)
        .map(|k| [(k / 2) as f64, 0.01 * (k % 2) as f64, 0.0])
        .collect();
    let turned: Vec<[f64; 3]> = strip
        .iter()
        .map(|&q| rotate(q, [0.0, 0.0, 1.0], 0.5, [1.0, 2.0, 3.0]))
        .collect();
    let nb = [0u32, 1, 2, 3];
    let b = linear::average_of(&strip, &nb);
    let n = linear::average_of(&turned, &nb);
    let pred = fast(
        &strip,
        &turned,
        &[0, 1, 2, 3, 4],
        (n, b),
        strip[5],
        (strip[0], turned[0]),
    );
    assert!(close(pred, turned[5], 1e-9), "{pred:?} {:?}", turned[5]);
}
