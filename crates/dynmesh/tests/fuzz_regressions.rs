//! Inputs the fuzzers found, kept as tests (ruzstd's `fuzz_regressions.rs`).

use dynmesh::{
    decode, Connectivity, DecodeOptions, EncodeOptions, Encoder, Predictor, PredictorChoice,
    Quantisation, Sequence,
};

/// `roundtrip` found: subnormal coordinates (1.2e-41) at 1 bit. Not a codec bug: the
/// error is step/2 plus the f32 rounding of a subnormal, which is absolute (2^-149), not
/// relative; the fuzz target's bound now says so. Kept to pin the behaviour.
#[test]
fn subnormal_coordinates_round_trip_within_half_a_step() {
    let faces = Connectivity::from_polygons(&[vec![128u32 % 7, 255 % 7, 0]]);
    let coords = [1.184e-41f32, 0.0];
    let positions: Vec<f32> = (0..7 * 3).map(|i| coords[i % 2]).collect();
    let seq = Sequence::new(7, faces, positions).unwrap();
    let options = EncodeOptions {
        quantisation: Quantisation::Bits(1),
        predictor: PredictorChoice::Fixed(Predictor::Parallelogram),
        ..EncodeOptions::default()
    };
    let (bytes, stats) = Encoder::new(&options).encode(&seq).unwrap();
    let back = decode(&bytes, &DecodeOptions::default()).unwrap();
    for (&a, &b) in seq.positions().iter().zip(back.positions()) {
        let err = (f64::from(a) - f64::from(b)).abs();
        assert!(
            err <= stats.step / 2.0 + f64::from(f32::from_bits(1)),
            "{a} vs {b}"
        );
    }
}
