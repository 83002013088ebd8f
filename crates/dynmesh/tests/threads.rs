//! The encoder's predictor trials may run on several threads (`EncodeOptions::threads`):
//! the stream must not depend on how many.

mod common;

use common::{animate, grid, Motion, Rng};
use dynmesh::{encode, EncodeOptions, Predictor, PredictorChoice, ResidualCoding};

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
