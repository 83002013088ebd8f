//! The encoder's predictor trials may run on several threads (`EncodeOptions::threads`):
//! the stream must not depend on how many.

use dynmesh::{
    encode, Connectivity, EncodeOptions, Predictor, PredictorChoice, ResidualCoding, Sequence,
};

/// A 48 × 48 grid (above the encoder's threshold for threads) with a travelling wave.
fn wave(frames: usize) -> Sequence {
    let n = 48u32;
    let mut tris = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = j * n + i;
            tris.push([a, a + 1, a + n + 1]);
            tris.push([a, a + n + 1, a + n]);
        }
    }
    let mut pos = Vec::new();
    for f in 0..frames {
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (i as f32 / 47.0, j as f32 / 47.0);
                let t = f as f32 * 0.2;
                pos.extend_from_slice(&[x, y, 0.1 * (6.0 * x - t).sin() * (4.0 * y + t).cos()]);
            }
        }
    }
    Sequence::new((n * n) as usize, Connectivity::from_triangles(&tris), pos).unwrap()
}

#[test]
fn thread_count_does_not_change_the_stream() {
    let seq = wave(5);
    for coding in [
        ResidualCoding::V1,
        ResidualCoding::Context,
        ResidualCoding::Rans,
    ] {
        let set = vec![
            Predictor::Angle,
            Predictor::Mvavg,
            Predictor::Elp,
            Predictor::Blend,
        ];
        let with = |threads| EncodeOptions {
            predictor: PredictorChoice::Auto(set.clone()),
            residual_coding: coding,
            threads,
            ..EncodeOptions::default()
        };
        let one = encode(&seq, &with(1)).unwrap();
        for threads in [0, 2, 3, 8] {
            assert_eq!(
                one,
                encode(&seq, &with(threads)).unwrap(),
                "{coding:?}, {threads} threads"
            );
        }
    }
}
