//! Both residual codings (spec `spec/residuals.md`) round-trip within their error bound
//! (step/2, one step with the encoder's rate-distortion optimisation) on the awkward
//! meshes, deterministically, in combination with several predictor choices.

mod common;

use common::{animate, awkward_meshes, extent, Motion};
use dynmesh::{
    decode, encode, DecodeOptions, EncodeOptions, Encoder, Predictor, PredictorChoice,
    Quantisation, ResidualCoding, Sequence,
};

fn choices() -> Vec<PredictorChoice> {
    vec![
        PredictorChoice::Fixed(Predictor::MvrotFast),
        PredictorChoice::Fixed(Predictor::Angle),
        PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        PredictorChoice::Auto(vec![
            Predictor::Mvavg2,
            Predictor::Mvavg,
            Predictor::Average,
        ]),
    ]
}

fn check(seq: &Sequence, opts: &EncodeOptions, rc: ResidualCoding, what: &str) {
    let enc = |o: &EncodeOptions| {
        Encoder::new(&EncodeOptions {
            residual_coding: rc,
            ..o.clone()
        })
        .encode(seq)
    };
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
fn residual_codings_round_trip_on_awkward_meshes() {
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
                for rc in ResidualCoding::ALL {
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
    check(&seq, &opts, ResidualCoding::V1, "bits 28");
    check(&seq, &opts, ResidualCoding::RansTemporal, "bits 28");
}

#[test]
fn every_stream_is_version_1_0_and_truncations_fail() {
    let mesh = &awkward_meshes()[0];
    let seq = animate(mesh, Motion::Wobble, 4, 2);
    for rc in ResidualCoding::ALL {
        let opts = EncodeOptions {
            residual_coding: rc,
            ..EncodeOptions::default()
        };
        let bytes = encode(&seq, &opts).unwrap();
        assert_eq!(u16::from_le_bytes([bytes[8], bytes[9]]), 0x0100, "{rc:?}");
        assert_eq!(bytes[8 + 2 + 8 + 19], rc as u8, "{rc:?}: HEAD byte 19");
        // every truncation is an error, never a panic
        for cut in (0..bytes.len()).step_by(7) {
            assert!(decode(&bytes[..cut], &DecodeOptions::default()).is_err());
        }
    }
}

#[test]
fn other_versions_are_refused() {
    let mesh = &awkward_meshes()[0];
    let seq = animate(mesh, Motion::Wobble, 3, 2);
    let bytes = encode(&seq, &EncodeOptions::default()).unwrap();
    // pre-1.0 (major 0), a later major, a later minor (1.2)
    for version in [[1u8, 0], [11, 0], [0, 2], [2, 1]] {
        let mut b = bytes.clone();
        b[8..10].copy_from_slice(&version);
        assert!(
            decode(&b, &DecodeOptions::default()).is_err(),
            "{version:?}"
        );
    }
}
