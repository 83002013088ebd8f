//! Long-term references: frames that predict from an older frame than the previous one
//! round-trip within the encoder's error bound with every residual coding and
//! predictor; the one-shot, pipelined, frame-by-frame and push decoders agree; the
//! encoder only uses them where they pay; and its window stays within what was asked.

mod common;

use common::Rng;
use dynmesh::{
    decode, encode, Connectivity, DecodeOptions, Decoder, EncodeError, EncodeOptions, Encoder,
    Poll, Predictor, PredictorChoice, Quantisation, ResidualCoding, Sequence, StreamDecoder,
};

/// A bumpy grid whose bending repeats every `period` frames while the grid drifts
/// (what `mvavg` and `angle` follow): a looping clip.
fn looping(period: usize, frames: usize, seed: u64) -> Sequence {
    looping_grid(9, 8, period, frames, seed)
}

/// [`looping`] on a `w` × `h` grid.
fn looping_grid(w: u32, h: u32, period: usize, frames: usize, seed: u64) -> Sequence {
    let mut rng = Rng::new(seed);
    let mesh = common::grid(w, h, 0.05, &mut rng);
    let out: Vec<Vec<f32>> = (0..frames)
        .map(|f| {
            let phase = (f % period) as f64 / period as f64;
            let bend = (std::f64::consts::TAU * phase).sin();
            mesh.rest
                .chunks_exact(3)
                .flat_map(|p| {
                    let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
                    [
                        (x + 0.03 * f as f64) as f32,
                        (y + 0.2 * bend * x * x) as f32,
                        (z + 0.3 * bend * x * y) as f32,
                    ]
                })
                .collect()
        })
        .collect();
    Sequence::from_frames(mesh.faces.clone(), &out).unwrap()
}

fn max_error(a: &Sequence, b: &Sequence) -> f64 {
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).abs())
        .fold(0.0, f64::max)
}

fn frames_of(bytes: &[u8]) -> Vec<Vec<f32>> {
    let mut dec = Decoder::new(bytes, &DecodeOptions::default()).unwrap();
    let mut buf = vec![0.0f32; dec.frame_len()];
    let mut out = Vec::new();
    while dec.next_frame_into(&mut buf).unwrap() {
        out.push(buf.clone());
    }
    out
}

fn pushed(bytes: &[u8], piece: usize) -> Vec<Vec<f32>> {
    let mut dec = StreamDecoder::new(&DecodeOptions::default());
    let mut out = Vec::new();
    let mut pos = 0;
    loop {
        match dec.poll().unwrap() {
            Poll::Frame(f) => out.push(f.to_vec()),
            Poll::End => return out,
            Poll::NeedMoreData if pos < bytes.len() => {
                let n = piece.min(bytes.len() - pos);
                dec.push(&bytes[pos..pos + n]);
                pos += n;
            }
            Poll::NeedMoreData => dec.finish_input(),
        }
    }
}

#[test]
fn looping_clips_use_older_frames_and_round_trip_with_every_coding() {
    let seq = looping(5, 17, 11);
    let codings = ResidualCoding::ALL;
    let choices = [
        PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        PredictorChoice::Fixed(Predictor::Mvavg),
        PredictorChoice::Fixed(Predictor::Angle),
        PredictorChoice::Fixed(Predictor::Elp),
        PredictorChoice::Fixed(Predictor::MvrotFast),
    ];
    for coding in codings {
        for choice in &choices {
            let what = format!("{coding:?} {choice:?}");
            let options = EncodeOptions {
                predictor: choice.clone(),
                residual_coding: coding,
                quantisation: Quantisation::Bits(12),
                // automatic (0) leaves the paper's v1 setup without references
                reference_window: if coding == ResidualCoding::V1 { 64 } else { 0 },
                spatial_predictor: dynmesh::Predictor::Parallelogram,
                ..EncodeOptions::default()
            };
            let (bytes, stats) = Encoder::new(&options).encode(&seq).unwrap();
            assert!(stats.reference_window >= 5, "{what}: {stats:?}");
            assert!(stats.long_term_frames > 0, "{what}: {stats:?}");
            let decoded = decode(&bytes, &DecodeOptions::default()).unwrap();
            let err = max_error(&seq, &decoded);
            assert!(
                err <= stats.error_bound * (1.0 + 1e-6) + 1e-6,
                "{what}: {err} > {}",
                stats.error_bound
            );
            // the frames each decoder gives are the same, bit for bit
            let frames = frames_of(&bytes);
            let whole: Vec<Vec<f32>> = decoded.frames().map(<[f32]>::to_vec).collect();
            let piped = common::pipelined_frames(&bytes);
            let bits = |f: &Vec<Vec<f32>>| -> Vec<u32> {
                f.iter().flatten().map(|x| x.to_bits()).collect()
            };
            assert_eq!(bits(&frames), bits(&whole), "{what}: frame by frame");
            assert_eq!(bits(&piped), bits(&whole), "{what}: pipelined");
            assert_eq!(bits(&pushed(&bytes, 37)), bits(&whole), "{what}: pushed");
            // and the previous-frame-only stream is larger
            let plain = encode(
                &seq,
                &EncodeOptions {
                    reference_window: 1,
                    ..options.clone()
                },
            )
            .unwrap();
            assert!(
                bytes.len() < plain.len(),
                "{what}: {} >= {}",
                bytes.len(),
                plain.len()
            );
        }
    }
}

#[test]
fn where_an_older_frame_repeats_the_previous_frames_trials_rest() {
    // 48 x 48 vertices (above the size where auto estimates and rests its losers): three
    // cycles of 8 frames; the last two repeat the first, where predicting from the
    // previous frame costs hundreds of times more than from the frame 8 back
    let (period, frames) = (8, 24);
    let seq = looping_grid(48, 48, period, frames, 5);
    let (bytes, stats) = Encoder::new(&EncodeOptions::default())
        .encode(&seq)
        .unwrap();
    let back = decode(&bytes, &DecodeOptions::default()).unwrap();
    assert!(max_error(&seq, &back) <= stats.error_bound * (1.0 + 1e-6) + 1e-6);
    let later = frames - period;
    assert!(stats.long_term_frames >= later - 1, "{stats:?}");
    // the first cycle tries up to three candidates a frame; each later frame the older
    // reference's two (mvavg and mvrot-fast), and the three that predict from the
    // previous frame only every few frames, resting in between: about one more trial a
    // frame (68 in all; trying them every frame came to 106)
    let most = 1 + (period - 1) * 3 + later * 3;
    assert!(
        stats.quantised_trials <= most,
        "{} trials, at most {most} expected: {stats:?}",
        stats.quantised_trials
    );
    // a fixed predictor: a trial a frame, and one more where the plan names an older
    // reference
    let fixed = EncodeOptions {
        predictor: PredictorChoice::Fixed(Predictor::Mvavg),
        ..EncodeOptions::default()
    };
    let (_, stats) = Encoder::new(&fixed).encode(&seq).unwrap();
    assert!(stats.quantised_trials >= frames, "{stats:?}");
    assert!(stats.quantised_trials <= 2 * frames, "{stats:?}");
}

#[test]
fn the_decoder_reports_each_frames_reference() {
    let seq = looping(4, 12, 5);
    let (bytes, stats) = Encoder::new(&EncodeOptions::default())
        .encode(&seq)
        .unwrap();
    let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
    assert_eq!(
        usize::from(dec.header().reference_window),
        stats.reference_window
    );
    assert_eq!(dec.last_reference(), None);
    let mut buf = vec![0.0f32; dec.frame_len()];
    let mut refs = Vec::new();
    while dec.next_frame_into(&mut buf).unwrap() {
        refs.push(dec.last_reference().unwrap());
    }
    assert_eq!(refs.len(), 12);
    assert_eq!(refs[0], 1);
    assert_eq!(
        refs.iter().filter(|&&d| d > 1).count(),
        stats.long_term_frames
    );
    // a frame can reach at most as far back as there are frames
    for (f, &d) in refs.iter().enumerate() {
        assert!(d <= f.max(1), "frame {f}: {d}");
    }
}

#[test]
fn without_repeats_the_stream_is_the_previous_frame_only_one() {
    // rigid motion never repeats: the automatic choice finds nothing and writes the
    // previous-frame-only stream byte for byte
    let mut rng = Rng::new(3);
    let mesh = common::grid(7, 7, 0.1, &mut rng);
    let seq = common::animate(&mesh, common::Motion::Rigid, 9, 1);
    let v4 = EncodeOptions {
        predictor: PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        spatial_predictor: dynmesh::Predictor::Parallelogram,
        ..EncodeOptions::default()
    };
    let auto = Encoder::new(&v4).encode(&seq).unwrap();
    let off = encode(
        &seq,
        &EncodeOptions {
            reference_window: 1,
            ..v4.clone()
        },
    )
    .unwrap();
    assert_eq!(auto.1.reference_window, 1);
    assert_eq!(auto.1.long_term_frames, 0);
    assert_eq!(auto.0, off);
}

#[test]
fn the_window_stays_within_the_option() {
    let seq = looping(6, 20, 8);
    for window in [2, 3, 5, 6, 7, 40] {
        let (bytes, stats) = Encoder::new(&EncodeOptions {
            reference_window: window,
            ..EncodeOptions::default()
        })
        .encode(&seq)
        .unwrap();
        assert!(stats.reference_window <= window, "{window}: {stats:?}");
        if window >= 6 {
            assert!(stats.long_term_frames > 0, "{window}: {stats:?}");
        }
        let decoded = decode(&bytes, &DecodeOptions::default()).unwrap();
        assert!(max_error(&seq, &decoded) <= stats.error_bound * (1.0 + 1e-6) + 1e-6);
    }
    // lossless streams have no references
    let (bytes, stats) = Encoder::new(&EncodeOptions {
        quantisation: Quantisation::Lossless,
        ..EncodeOptions::default()
    })
    .encode(&seq)
    .unwrap();
    // (the stats say 0 here, the header 1: see
    // `lossless_stats_report_a_reference_window_of_1`)
    assert_eq!(stats.reference_window, 1, "{stats:?}");
    let dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
    assert_eq!(dec.header().reference_window, 1);
    assert_eq!(decode(&bytes, &DecodeOptions::default()).unwrap(), seq);
    // beyond what the format can name
    match encode(
        &seq,
        &EncodeOptions {
            reference_window: 257,
            ..EncodeOptions::default()
        },
    ) {
        Err(EncodeError::InvalidOption(m)) => assert!(m.contains("256"), "{m}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_mesh_without_edges_plans_no_references() {
    // points only: nothing has coded neighbours, so the plan has nothing to compare
    let c = Connectivity::from_polygons::<Vec<u32>>(&[]);
    let frames: Vec<Vec<f32>> = (0..8)
        .map(|f| (0..12).map(|i| ((i + f % 2) as f32) / 8.0).collect())
        .collect();
    let seq = Sequence::from_frames(c, &frames).unwrap();
    let (bytes, stats) = Encoder::new(&EncodeOptions::default())
        .encode(&seq)
        .unwrap();
    assert_eq!(stats.reference_window, 1);
    let decoded = decode(&bytes, &DecodeOptions::default()).unwrap();
    assert!(max_error(&seq, &decoded) <= stats.error_bound * (1.0 + 1e-6) + 1e-6);
}

#[test]
fn the_papers_setup_has_no_automatic_references() {
    let seq = looping(4, 12, 2);
    let (bytes, stats) = Encoder::new(&EncodeOptions::paper()).encode(&seq).unwrap();
    assert_eq!(stats.reference_window, 1);
    assert_eq!(stats.long_term_frames, 0);
    // HEAD's reference_window (bytes 24-25)
    assert_eq!(u16::from_le_bytes([bytes[18 + 24], bytes[18 + 25]]), 1);
    // and the same with V1 and the automatic window under the default's other options
    let v1 = EncodeOptions {
        residual_coding: ResidualCoding::V1,
        ..EncodeOptions::default()
    };
    assert_eq!(
        Encoder::new(&v1).encode(&seq).unwrap().1.reference_window,
        1
    );
}

/// A lossless stream's statistics report the window its HEAD carries: 1.
#[test]
fn lossless_stats_report_a_reference_window_of_1() {
    let seq = looping(6, 20, 8);
    let (_, stats) = Encoder::new(&EncodeOptions {
        quantisation: Quantisation::Lossless,
        ..EncodeOptions::default()
    })
    .encode(&seq)
    .unwrap();
    assert_eq!(stats.reference_window, 1);
}
