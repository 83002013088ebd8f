//! Property tests: random awkward meshes and motions round-trip within `step/2`; bad
//! encoder inputs are refused with errors. Failures are persisted by proptest under
//! `tests/properties.proptest-regressions`.

use dynmesh::{
    decode, encode, Connectivity, DecodeOptions, EncodeError, EncodeOptions, Encoder, Predictor,
    PredictorChoice, Quantisation, Sequence,
};
use proptest::prelude::*;

/// A random face list over `v` vertices: polygons of 3 to 6 corners, sometimes with a
/// repeated index (degenerate), sometimes repeating an earlier face; some vertices stay
/// unreferenced.
fn faces(v: u32) -> impl Strategy<Value = Vec<Vec<u32>>> {
    let face = prop::collection::vec(0..v, 3..=6);
    prop::collection::vec((face, 0u8..10), 0..40).prop_map(|fs| {
        let mut out: Vec<Vec<u32>> = Vec::new();
        for (f, roll) in fs {
            match roll {
                0 if !out.is_empty() => out.push(out[out.len() / 2].clone()),
                _ => out.push(f),
            }
        }
        out
    })
}

#[derive(Clone, Debug)]
enum Motion {
    Still,
    Wobble(f32),
    Rigid,
}

fn motion() -> impl Strategy<Value = Motion> {
    prop_oneof![
        Just(Motion::Still),
        (0.0f32..0.5).prop_map(Motion::Wobble),
        Just(Motion::Rigid),
    ]
}

/// A sequence at a random scale and offset (tiny, unit or huge coordinates).
fn sequence() -> impl Strategy<Value = Sequence> {
    (
        3u32..40,
        1usize..5,
        motion(),
        prop::sample::select(vec![1e-6f32, 1.0, 1e3, 1e6]),
        any::<u64>(),
    )
        .prop_flat_map(|(v, frames, motion, scale, seed)| {
            (faces(v), Just((v, frames, motion, scale, seed)))
        })
        .prop_map(|(fs, (v, frames, motion, scale, seed))| {
            let mut s = seed | 1;
            let mut next = move || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f32 / (1u64 << 53) as f32
            };
            let base: Vec<f32> = (0..v * 3).map(|_| next() * 2.0 - 1.0).collect();
            let mut positions = Vec::new();
            for f in 0..frames {
                let a = f as f32 * 0.3;
                for p in base.chunks_exact(3) {
                    let q = match motion {
                        Motion::Still => [p[0], p[1], p[2]],
                        Motion::Wobble(w) => [
                            p[0] + w * (next() - 0.5),
                            p[1] + w * (next() - 0.5),
                            p[2] + w * (next() - 0.5),
                        ],
                        Motion::Rigid => [
                            p[0] * a.cos() - p[1] * a.sin() + 0.1 * f as f32,
                            p[0] * a.sin() + p[1] * a.cos(),
                            p[2] - 0.2 * f as f32,
                        ],
                    };
                    positions.extend(q.iter().map(|c| c * scale + 3.0 * scale));
                }
            }
            Sequence::new(v as usize, Connectivity::from_polygons(&fs), positions).unwrap()
        })
}

fn predictor() -> impl Strategy<Value = PredictorChoice> {
    prop_oneof![
        prop::sample::select(Predictor::ALL.to_vec()).prop_map(PredictorChoice::Fixed),
        Just(PredictorChoice::Auto(vec![
            Predictor::Angle,
            Predictor::Mvavg
        ])),
        Just(PredictorChoice::Auto(Predictor::ALL.to_vec())),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_sequences_round_trip_within_the_error_bound(
        seq in sequence(),
        predictor in predictor(),
        bits in 2u32..20,
        coding in 0usize..2,
        rdo in any::<bool>(),
    ) {
        let options = EncodeOptions {
            quantisation: Quantisation::Bits(bits),
            predictor,
            residual_coding: dynmesh::ResidualCoding::ALL[coding],
            rdo,
            ..EncodeOptions::default()
        };
        let (bytes, stats) = Encoder::new(&options).encode(&seq).unwrap();
        prop_assert_eq!(bytes.len(), stats.bytes);
        // half a step rounding to the nearest index, one step with the optimisation
        let optimised = rdo && coding != 0;
        prop_assert_eq!(stats.error_bound, if optimised { stats.step } else { stats.step / 2.0 });
        let back = decode(&bytes, &DecodeOptions::default()).unwrap();
        prop_assert_eq!(back.connectivity(), seq.connectivity());
        for (&a, &b) in seq.positions().iter().zip(back.positions()) {
            let bound = stats.error_bound + f64::from(b.abs()) * f64::from(f32::EPSILON);
            prop_assert!((f64::from(a) - f64::from(b)).abs() <= bound, "{} vs {} (step {})", a, b, stats.step);
        }
        // deterministic
        prop_assert_eq!(encode(&seq, &options).unwrap(), bytes);
    }

    #[test]
    fn lossless_is_bit_exact(seq in sequence()) {
        let options = EncodeOptions { quantisation: Quantisation::Lossless, ..EncodeOptions::default() };
        let back = decode(&encode(&seq, &options).unwrap(), &DecodeOptions::default()).unwrap();
        prop_assert_eq!(back, seq);
    }

    #[test]
    fn bad_steps_are_refused(seq in sequence(), step in prop_oneof![Just(0.0), Just(-1.0), Just(f64::NAN), Just(f64::INFINITY), -1e9f64..=0.0]) {
        let options = EncodeOptions { quantisation: Quantisation::Step(step), ..EncodeOptions::default() };
        prop_assert!(matches!(encode(&seq, &options), Err(EncodeError::InvalidStep(_))));
    }
}

#[test]
fn non_finite_and_inconsistent_input_is_refused() {
    let c = Connectivity::from_triangles(&[[0, 1, 2]]);
    let mut p = vec![0.0f32; 9];
    p[4] = f32::NAN;
    assert!(Sequence::new(3, c.clone(), p).is_err());
    assert!(Sequence::from_frames(c.clone(), &[vec![0.0f32; 9], vec![0.0; 6]]).is_err());
    let seq = Sequence::new(3, c, vec![0.0; 9]).unwrap();
    for bits in [0, 31, 1000] {
        let options = EncodeOptions {
            quantisation: Quantisation::Bits(bits),
            ..EncodeOptions::default()
        };
        assert!(matches!(
            encode(&seq, &options),
            Err(EncodeError::InvalidOption(_))
        ));
    }
    let options = EncodeOptions {
        predictor: PredictorChoice::Auto(vec![]),
        ..EncodeOptions::default()
    };
    assert!(matches!(
        encode(&seq, &options),
        Err(EncodeError::InvalidOption(_))
    ));
}
