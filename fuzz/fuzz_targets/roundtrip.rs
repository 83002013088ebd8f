//! Arbitrary small meshes and motions encode, and decode within the encoder's error
//! bound (or are refused with an error, never a panic); both residual codings,
//! long-term reference windows, key frames with and without the seek index, the fast
//! profile's grid coding and external connectivity (format 1.1), and a seek to an
//! arbitrary frame giving the frame that front-to-back decoding gives.
#![no_main]

use arbitrary::Arbitrary;
use dynmesh::{
    decode_with_connectivity, Encoder, Connectivity, DecodeOptions, Decoder, EncodeOptions,
    FrameCoding, KeyframeInterval, Predictor, PredictorChoice, Quantisation, ResidualCoding,
    Sequence,
};
use libfuzzer_sys::fuzz_target;

#[derive(Arbitrary, Debug)]
struct Input {
    vertices: u8,
    faces: Vec<Vec<u8>>,
    coords: Vec<f32>,
    frames: u8,
    bits: u8,
    predictor: u8,
    coding: bool,
    no_rdo: bool,
    window: u8,
    keyframes: u8,
    no_index: bool,
    seek: u8,
    grid: bool,
    external: bool,
}

fuzz_target!(|input: Input| {
    let v = usize::from(input.vertices % 64) + 1;
    let frames = usize::from(input.frames % 10) + 1;
    let faces: Vec<Vec<u32>> = input
        .faces
        .iter()
        .take(100)
        .filter(|f| f.len() >= 3)
        .map(|f| f.iter().take(8).map(|&i| u32::from(i) % v as u32).collect())
        .collect();
    let coords: Vec<f32> = input
        .coords
        .iter()
        .copied()
        .filter(|c| c.is_finite())
        .collect();
    if coords.is_empty() {
        return;
    }
    let positions: Vec<f32> = (0..v * 3 * frames)
        .map(|i| coords[i % coords.len()])
        .collect();
    let Ok(seq) = Sequence::new(v, Connectivity::from_polygons(&faces), positions) else {
        return;
    };
    let predictor = match input.predictor % 12 {
        6 => PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        7 => PredictorChoice::Fixed(Predictor::Mvavg2),
        8 => PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg, Predictor::Mvavg2]),
        9 => PredictorChoice::Fixed(Predictor::MvrotFast),
        10 => PredictorChoice::Auto(vec![
            Predictor::Mvavg,
            Predictor::Mvavg2,
            Predictor::MvrotFast,
        ]),
        11 => PredictorChoice::Fixed(Predictor::MultiParallelogram),
        p => PredictorChoice::Fixed(Predictor::ALL[usize::from(p) % 5]),
    };
    let options = EncodeOptions {
        quantisation: Quantisation::Bits(u32::from(input.bits % 30) + 1),
        predictor,
        residual_coding: if input.coding {
            ResidualCoding::V1
        } else {
            ResidualCoding::RansTemporal
        },
        rdo: !input.no_rdo,
        // long-term references: the encoder's choice, none, or explicit windows
        reference_window: match input.window % 4 {
            0 => 0,
            1 => 1,
            2 => 2,
            _ => 256,
        },
        keyframe_interval: match input.keyframes % 4 {
            0 => KeyframeInterval::None,
            k => KeyframeInterval::Frames(u32::from(k)),
        },
        index: !input.no_index,
        frame_coding: if input.grid {
            FrameCoding::Grid
        } else {
            FrameCoding::Predictive
        },
        external_connectivity: input.external,
        ..EncodeOptions::default()
    };
    let Ok((bytes, stats)) = Encoder::new(&options).encode(&seq) else {
        return;
    };
    // (a stream that holds its faces ignores the ones given)
    let faces = seq.connectivity().clone();
    let back = decode_with_connectivity(&bytes, &DecodeOptions::default(), faces.clone())
        .expect("the encoder's own stream decodes");
    assert_eq!(back.connectivity(), seq.connectivity());
    for (&a, &b) in seq.positions().iter().zip(back.positions()) {
        // the encoder's bound (step/2, or one step with the rate-distortion
        // optimisation), plus the rounding to f32: relative for normal values, one
        // subnormal spacing (2^-149) near zero
        let bound = stats.error_bound
            + f64::from(b.abs()) * f64::from(f32::EPSILON) * 2.0
            + f64::from(f32::from_bits(1));
        assert!(
            (f64::from(a) - f64::from(b)).abs() <= bound,
            "{a} vs {b}, step {}",
            stats.step
        );
    }
    // a seek gives the frame front-to-back decoding gives
    let f = usize::from(input.seek) % frames;
    let mut dec = Decoder::with_connectivity(&bytes, &DecodeOptions::default(), faces).expect("header");
    dec.seek(f).expect("a seek in the encoder's own stream");
    let mut frame = vec![0.0f32; dec.frame_len()];
    assert!(dec.next_frame_into(&mut frame).expect("the frame sought"));
    assert!(frame
        .iter()
        .zip(back.frame(f))
        .all(|(a, b)| a.to_bits() == b.to_bits()));
});
