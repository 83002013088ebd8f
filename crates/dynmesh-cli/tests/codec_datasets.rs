//! The codec on every per-frame shared sequence: every predictor round-trips within
//! `step/2`, faces come back identical, and the traversal visits every vertex once.
//! Heavy: runs in release builds (`cargo test --release`).

mod common;

use dynmesh::{
    decode, distortion, DecodeOptions, EncodeOptions, Encoder, Predictor, PredictorChoice,
    Quantisation, Sequence, TopologyReport, Traversal,
};
use dynmesh_io::{read_sequence, ReadOptions};

fn choices() -> Vec<PredictorChoice> {
    let mut c: Vec<PredictorChoice> = Predictor::ALL
        .iter()
        .map(|&p| PredictorChoice::Fixed(p))
        .collect();
    c.push(PredictorChoice::Auto(vec![
        Predictor::Angle,
        Predictor::Mvavg,
    ]));
    c
}

fn load(rel: &str) -> Option<Sequence> {
    let path = common::dataset(rel)?;
    Some(read_sequence(&path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}")))
}

/// Asserts the error bound coordinate by coordinate: the encoder's bound (`step/2`, or
/// one step with the rate-distortion optimisation) plus the rounding of the output to
/// f32 (half an ulp of the value) plus f64 slack.
fn assert_within_bound(name: &str, what: &str, orig: &Sequence, dec: &Sequence, limit: f64) {
    assert_eq!(
        orig.connectivity(),
        dec.connectivity(),
        "{name} {what}: faces differ"
    );
    assert_eq!(orig.frame_count(), dec.frame_count());
    for (i, (&a, &b)) in orig.positions().iter().zip(dec.positions()).enumerate() {
        let err = (f64::from(a) - f64::from(b)).abs();
        let bound = limit + f64::from(b.abs()) * f64::from(f32::EPSILON) + 1e-12;
        assert!(
            err <= bound,
            "{name} {what}: coordinate {i} off by {err} > {bound} (bound {limit})"
        );
    }
}

#[test]
fn every_predictor_round_trips_within_its_error_bound() {
    if !common::heavy_tests_enabled("every_predictor_round_trips_within_its_error_bound") {
        return;
    }
    for &(name, rel) in common::SEQUENCES {
        let Some(seq) = load(rel) else { continue };
        for quantisation in [Quantisation::Bits(8), Quantisation::Bits(14)] {
            for predictor in choices() {
                let what = format!("{quantisation:?} {predictor:?}");
                let options = EncodeOptions {
                    quantisation,
                    predictor: predictor.clone(),
                    ..EncodeOptions::default()
                };
                let (bytes, stats) = Encoder::new(&options).encode(&seq).unwrap();
                assert_eq!(bytes.len(), stats.bytes);
                let back = decode(&bytes, &DecodeOptions::default()).unwrap();
                // the default optimises rate against distortion: within one step
                assert_eq!(stats.error_bound, stats.step, "{name} {what}");
                assert_within_bound(name, &what, &seq, &back, stats.error_bound);
                let d = distortion(&seq, &back).unwrap();
                assert!(
                    d.max_error <= stats.error_bound * 1.001 + 1e-6,
                    "{name} {what}"
                );
            }
        }
        // an absolute step, rounding to the nearest index: within half a step
        let options = EncodeOptions {
            quantisation: Quantisation::Step(1e-3),
            rdo: false,
            ..EncodeOptions::default()
        };
        let (bytes, stats) = Encoder::new(&options).encode(&seq).unwrap();
        let back = decode(&bytes, &DecodeOptions::default()).unwrap();
        assert_eq!(stats.error_bound, stats.step / 2.0);
        assert_within_bound(name, "step 1e-3", &seq, &back, stats.error_bound);
        eprintln!(
            "{name}: ok ({} vertices, {} frames)",
            seq.vertex_count(),
            seq.frame_count()
        );
    }
}

#[test]
fn lossless_is_bit_exact_on_every_sequence() {
    if !common::heavy_tests_enabled("lossless_is_bit_exact_on_every_sequence") {
        return;
    }
    for &(_, rel) in common::SEQUENCES {
        let Some(seq) = load(rel) else { continue };
        let options = EncodeOptions {
            quantisation: Quantisation::Lossless,
            ..EncodeOptions::default()
        };
        let bytes = dynmesh::encode(&seq, &options).unwrap();
        let back = decode(&bytes, &DecodeOptions::default()).unwrap();
        assert_eq!(seq.connectivity(), back.connectivity());
        let same = seq
            .positions()
            .iter()
            .zip(back.positions())
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{rel}: lossless round trip changed a coordinate");
    }
}

#[test]
fn traversal_visits_every_vertex_once_on_awkward_meshes() {
    for (rel, regions) in [
        ("chicken_crossing", Some(41)),
        ("gall_handstand/original", None),
        ("lowpoly_cat_run/original/animation", None),
        ("walking_cat_depraz/original/OBJ", None),
    ] {
        let Some(seq) = load(rel) else { continue };
        let t = Traversal::new(seq.connectivity(), seq.vertex_count());
        let mut seen = vec![0u32; seq.vertex_count()];
        for &v in t.order() {
            seen[v as usize] += 1;
        }
        assert!(
            seen.iter().all(|&n| n == 1),
            "{rel}: a vertex is not visited exactly once"
        );
        let topo = TopologyReport::compute(seq.connectivity(), seq.vertex_count());
        if let Some(r) = regions {
            assert_eq!(t.regions(), r, "{rel}");
            assert_eq!(topo.components, r, "{rel}");
        }
        if rel.starts_with("gall_handstand") {
            assert_eq!(topo.non_manifold_edges, 1);
        }
    }
}

#[test]
fn auto_is_no_worse_than_its_members_on_the_chicken() {
    if !common::heavy_tests_enabled("auto_is_no_worse_than_its_members_on_the_chicken") {
        return;
    }
    let Some(seq) = load("chicken_crossing") else {
        return;
    };
    // the paper's setting: its predictors with its (v1) residual coding
    let size = |predictor| {
        let options = EncodeOptions {
            quantisation: Quantisation::Bits(12),
            predictor,
            residual_coding: dynmesh::ResidualCoding::V1,
            ..EncodeOptions::default()
        };
        Encoder::new(&options).encode(&seq).unwrap().1
    };
    let auto = size(PredictorChoice::Auto(vec![
        Predictor::Angle,
        Predictor::Mvavg,
    ]));
    let angle = size(PredictorChoice::Fixed(Predictor::Angle));
    let mvavg = size(PredictorChoice::Fixed(Predictor::Mvavg));
    let elp = size(PredictorChoice::Fixed(Predictor::Elp));
    let para = size(PredictorChoice::Fixed(Predictor::Parallelogram));
    // auto picks the smaller frame each time, so it can only lose by model drift
    assert!(auto.bytes as f64 <= 1.01 * angle.bytes.min(mvavg.bytes) as f64);
    // temporal prediction is far better than spatial on this sequence
    assert!(elp.bytes * 2 < para.bytes);
    // the coder stays within 1% of the order-0 entropy of what it codes
    let overhead = auto.residual_bits as f64 / auto.residual_entropy_bits - 1.0;
    assert!(overhead < 0.01, "coder overhead {overhead}");
}

/// The default encoder against the paper profile on the chicken, frame bytes at equal
/// bits (no key frames in either): a guard against size regressions of the default.
#[test]
fn default_beats_the_papers_auto_on_the_chicken() {
    if !common::heavy_tests_enabled("default_beats_the_papers_auto_on_the_chicken") {
        return;
    }
    let Some(seq) = load("chicken_crossing") else {
        return;
    };
    for (bits, limit, predictor) in [
        (12, 0.55, None),
        (16, 0.60, None),
        (12, 0.60, Some(Predictor::MvrotFast)),
    ] {
        let paper = EncodeOptions {
            quantisation: Quantisation::Bits(bits),
            keyframe_interval: dynmesh::KeyframeInterval::None,
            ..EncodeOptions::paper()
        };
        let mut new = EncodeOptions {
            quantisation: Quantisation::Bits(bits),
            keyframe_interval: dynmesh::KeyframeInterval::None,
            ..EncodeOptions::default()
        };
        if let Some(p) = predictor {
            new.predictor = PredictorChoice::Fixed(p);
        }
        let (_, a) = Encoder::new(&paper).encode(&seq).unwrap();
        let (_, b) = Encoder::new(&new).encode(&seq).unwrap();
        let ratio = b.bytes_frames as f64 / a.bytes_frames as f64;
        assert!(
            ratio <= limit,
            "{bits} bits, {predictor:?}: ratio {ratio:.3} above {limit}"
        );
    }
}
