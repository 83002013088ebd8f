//! The encoder's predictor trials may run on several threads (`EncodeOptions::threads`),
//! and the fast profile's payloads on a thread of their own: the stream must not depend
//! on how many.

mod common;

use common::{animate, grid, Motion, Rng};
use dynmesh::{
    encode, EncodeOptions, KeyframeInterval, Predictor, PredictorChoice, ResidualCoding,
};

#[test]
fn thread_count_does_not_change_the_stream() {
    // 48 x 48 vertices: above the encoder's threshold for using threads
    let mesh = grid(48, 48, 0.05, &mut Rng::new(7));
    for motion in [Motion::Rigid, Motion::Wobble] {
        let seq = animate(&mesh, motion, 5, 3);
        for coding in ResidualCoding::ALL {
            let set = vec![
                Predictor::Angle,
                Predictor::Mvavg,
                Predictor::Elp,
                Predictor::MvrotFast,
            ];
            let with = |threads| EncodeOptions {
                predictor: PredictorChoice::Auto(set.clone()),
                residual_coding: coding,
                threads,
                ..EncodeOptions::default()
            };
            let one = encode(&seq, &with(1)).unwrap();
            for threads in [0, 2, 3, 8] {
                let other = encode(&seq, &with(threads)).unwrap();
                assert_eq!(one, other, "{motion:?}, {coding:?}, {threads} threads");
            }
        }
    }
}

/// The fast profile's encoder writes each frame's payload on a second thread where it
/// has one to spare for every segment (one segment on two threads, two on four): the
/// same stream as on one thread, with one segment and with several, with and without
/// the rate-distortion choice.
#[test]
fn the_fast_profiles_pipelined_encoder_writes_the_same_stream() {
    let mesh = grid(24, 20, 0.05, &mut Rng::new(11));
    for motion in [Motion::Rigid, Motion::Wobble] {
        let seq = animate(&mesh, motion, 23, 5);
        for (interval, rdo) in [
            (KeyframeInterval::None, true),
            (KeyframeInterval::None, false),
            (KeyframeInterval::Frames(8), true),
        ] {
            let with = |threads| EncodeOptions {
                keyframe_interval: interval,
                rdo,
                threads,
                ..EncodeOptions::fast()
            };
            let one = encode(&seq, &with(1)).unwrap();
            for threads in [2, 3, 4, 7] {
                let other = encode(&seq, &with(threads)).unwrap();
                assert_eq!(
                    one, other,
                    "{motion:?}, {interval:?}, rdo {rdo}, {threads} threads"
                );
            }
            let back = dynmesh::decode(&one, &dynmesh::DecodeOptions::default()).unwrap();
            assert_eq!(back.frame_count(), seq.frame_count());
        }
    }
}
