//! Bitstream version 2 features (spec `spec/prediction-v2.md`): the `blend` predictor
//! and context-adaptive residual coding round-trip within their error bound (step/2, one step with the
//! encoder's rate-distortion optimisation) on the awkward meshes,
//! deterministically, in every combination with the paper's predictors and v1 coding.

mod common;

use common::{animate, awkward_meshes, extent, Motion};
use dynmesh::{
    decode, encode, encode_with_coding, ConnectivityCoding, DecodeOptions, EncodeOptions,
    Predictor, PredictorChoice, Quantisation, ResidualCoding, Sequence,
};

fn choices() -> Vec<PredictorChoice> {
    vec![
        PredictorChoice::Fixed(Predictor::Blend),
        PredictorChoice::Fixed(Predictor::Angle),
        PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        PredictorChoice::Auto(vec![Predictor::Blend, Predictor::Mvavg, Predictor::Average]),
    ]
}

fn check(seq: &Sequence, opts: &EncodeOptions, rc: ResidualCoding, what: &str) {
    let enc = |o: &EncodeOptions| encode_with_coding(seq, o, rc, &mut |_| {});
    let (bytes, stats) = match enc(opts) {
        Ok(b) => b,
        // a step too fine for the residual range is a legitimate refusal
        Err(dynmesh::EncodeError::StepTooSmall { .. }) => return,
        Err(e) => panic!("{what}: encode: {e}"),
    };
    assert_eq!(enc(opts).unwrap().0, bytes, "{what}: not deterministic");
    let dec = decode(&bytes, &DecodeOptions::default()).unwrap_or_else(|e| panic!("{what}: {e}"));
    let step = dynmesh::Decoder::new(&bytes, &DecodeOptions::default())
        .map(|d| d.header().step)
        .unwrap_or(0.0);
    for (a, b) in seq.positions().iter().zip(dec.positions()) {
        let d = (f64::from(*a) - f64::from(*b)).abs();
        // step/2 (one step with the rate-distortion optimisation) plus the f32
        // rounding of the output
        let bound = if opts.rdo && rc != ResidualCoding::V1 {
            step
        } else {
            step * 0.5
        };
        assert_eq!(stats.error_bound, bound, "{what}");
        let tol = bound + f64::from(a.abs()) * 1.2e-7;
        assert!(d <= tol, "{what}: error {d} above {tol}");
    }
}

#[test]
fn v2_features_round_trip_on_awkward_meshes() {
    for (mi, mesh) in awkward_meshes().iter().enumerate() {
        for motion in [
            Motion::Rigid,
            Motion::Wobble,
            Motion::Still,
            Motion::Huge,
            Motion::Tiny,
        ] {
            let seq = animate(mesh, motion, 5, 7000 + mi as u64);
            let e = extent(&seq);
            for q in [
                Quantisation::Bits(4),
                Quantisation::Bits(12),
                Quantisation::Bits(20),
                Quantisation::Step(e * 3e-5),
            ] {
                for rc in [
                    ResidualCoding::V1,
                    ResidualCoding::Context,
                    ResidualCoding::Rans,
                    ResidualCoding::RansNeighbour,
                    ResidualCoding::RansTemporal,
                ] {
                    for p in choices() {
                        let opts = EncodeOptions {
                            quantisation: q,
                            predictor: p.clone(),
                            ..EncodeOptions::default()
                        };
                        check(
                            &seq,
                            &opts,
                            rc,
                            &format!("{} {motion:?} {q:?} {rc:?} {p:?}", mesh.name),
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn huge_residuals_use_the_exp_golomb_escape() {
    // a first frame predicted from the origin far away: residuals near the range limit
    let mesh = &awkward_meshes()[0];
    let seq = animate(mesh, Motion::Huge, 3, 1);
    let opts = EncodeOptions {
        quantisation: Quantisation::Bits(28),
        ..EncodeOptions::default()
    };
    check(&seq, &opts, ResidualCoding::Context, "bits 28");
    check(&seq, &opts, ResidualCoding::Rans, "bits 28");
}

#[test]
fn rans_streams_are_version_3_4_or_10_and_need_it() {
    let mesh = &awkward_meshes()[0];
    let seq = animate(mesh, Motion::Wobble, 4, 2);
    for rc in [
        ResidualCoding::V1,
        ResidualCoding::Context,
        ResidualCoding::Rans,
        ResidualCoding::RansNeighbour,
        ResidualCoding::RansTemporal,
    ] {
        // the version 2 connectivity coding and traversal, so that only the residual
        // coding decides
        let opts = EncodeOptions {
            residual_coding: rc,
            connectivity: ConnectivityCoding::Compressed,
            traversal: dynmesh::TraversalKind::RegionGrowing,
            // (the unwobbled frame 0 is nearer to later frames than they are to each
            // other: the default would use long-term references, version 5; and its
            // mvavg2 is version 6)
            reference_window: 1,
            predictor: PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
            // (and the default spatial predictor is version 9's, frame groups version 11's)
            spatial_predictor: Predictor::Parallelogram,
            frame_groups: false,
            ..EncodeOptions::default()
        };
        let bytes = encode(&seq, &opts).unwrap();
        let version = u16::from_le_bytes([bytes[8], bytes[9]]);
        let expected = match rc {
            ResidualCoding::Rans => 3,
            ResidualCoding::RansNeighbour => 4,
            ResidualCoding::RansTemporal => 10,
            _ => 2,
        };
        assert_eq!(version, expected, "{rc:?}");
        if expected > 2 {
            // residual_coding 2 is not defined in version 2, nor 3 in version 3, nor 4
            // in version 9
            let mut old = bytes.clone();
            old[8] = (expected - 1) as u8;
            assert!(decode(&old, &DecodeOptions::default()).is_err());
            // every truncation is an error, never a panic
            for cut in (0..bytes.len()).step_by(7) {
                assert!(decode(&bytes[..cut], &DecodeOptions::default()).is_err());
            }
        }
    }
}

#[test]
fn version_1_streams_may_not_use_version_2_features() {
    let mesh = &awkward_meshes()[0];
    let seq = animate(mesh, Motion::Wobble, 3, 2);
    let mut bytes = encode(&seq, &EncodeOptions::default()).unwrap();
    bytes[8] = 1; // the version field
    assert!(decode(&bytes, &DecodeOptions::default()).is_err());
}
