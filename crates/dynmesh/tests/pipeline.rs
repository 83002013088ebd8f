//! `decode` may pipeline the entropy stage and the reconstruction on two threads
//! (`DecodeOptions::threads`), in the default and the fast profile alike: the frames,
//! and the errors on damaged streams, must be exactly those of the single-threaded
//! decoder.

mod common;

use common::{animate, awkward_meshes, grid, Motion, Rng};
use dynmesh::{
    decode, DecodeOptions, EncodeOptions, KeyframeInterval, Predictor, PredictorChoice,
    ResidualCoding,
};

/// What a decode gives, comparable: the faces and every coordinate's bits, or the
/// error.
#[derive(Debug, PartialEq)]
enum Outcome {
    Frames(Vec<Vec<u32>>, Vec<u32>),
    Error(String),
}

/// What `decode` on `threads` gives.
fn run(bytes: &[u8], threads: usize) -> Outcome {
    match decode(
        bytes,
        &DecodeOptions {
            threads,
            ..DecodeOptions::default()
        },
    ) {
        Ok(s) => Outcome::Frames(
            s.connectivity().faces().map(|f| f.to_vec()).collect(),
            s.positions().iter().map(|x| x.to_bits()).collect(),
        ),
        Err(e) => Outcome::Error(format!("{e:?}")),
    }
}

fn both(bytes: &[u8]) -> (Outcome, Outcome) {
    (run(bytes, 1), run(bytes, 2))
}

fn streams() -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let big = grid(40, 40, 0.05, &mut Rng::new(3));
    let mut meshes = awkward_meshes();
    meshes.push(big);
    for (m, mesh) in meshes.iter().enumerate() {
        let seq = animate(mesh, Motion::Wobble, 6, m as u64);
        for coding in ResidualCoding::ALL {
            for predictor in [
                PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
                PredictorChoice::Fixed(Predictor::MvrotFast),
            ] {
                let opts = EncodeOptions {
                    residual_coding: coding,
                    predictor: predictor.clone(),
                    ..EncodeOptions::default()
                };
                let bytes = dynmesh::encode(&seq, &opts).unwrap();
                out.push((format!("mesh {m}, {coding:?}, {predictor:?}"), bytes));
            }
        }
        // the fast profile's grid coding, in one segment and across a key frame (6
        // frames in segments of 5 and 1 pipeline rather than decode in parallel)
        for interval in [None, Some(5)] {
            let mut opts = EncodeOptions::fast();
            if let Some(k) = interval {
                opts.keyframe_interval = KeyframeInterval::Frames(k);
            }
            let bytes = dynmesh::encode(&seq, &opts).unwrap();
            out.push((format!("mesh {m}, fast, key frames {interval:?}"), bytes));
        }
    }
    out
}

#[test]
fn pipelined_decoding_equals_sequential() {
    for (what, bytes) in streams() {
        let (one, two) = both(&bytes);
        assert!(matches!(one, Outcome::Frames(..)), "{what}: {one:?}");
        assert_eq!(one, two, "{what}");
    }
}

#[test]
fn pipelined_decoding_fails_like_sequential() {
    let mut rng = Rng::new(11);
    for (what, bytes) in streams().into_iter().step_by(5) {
        // cuts, single-bit flips (some keep a valid checksum only by luck: then both
        // decoders decode the same), and a byte appended
        let mut cases: Vec<Vec<u8>> = (0..bytes.len())
            .step_by((bytes.len() / 24).max(1))
            .map(|c| bytes[..c].to_vec())
            .collect();
        for _ in 0..16 {
            let mut b = bytes.clone();
            let i = (rng.range(0.0, 1.0) * b.len() as f64) as usize % b.len();
            b[i] ^= 1 << (i % 8);
            cases.push(b);
        }
        let mut extra = bytes.clone();
        extra.push(0);
        cases.push(extra);
        for (k, b) in cases.iter().enumerate() {
            let (one, two) = both(b);
            assert_eq!(one, two, "{what}, case {k}");
        }
    }
}

/// Streams of three segments with a seek index, on two and three threads: a grid
/// stream starts its segments' entropy stage before the connectivity is decoded, and a
/// predictive one pipelines its third segment on two workers first. Damage to the
/// connectivity, to any segment or to the index fails as on one thread.
#[test]
fn segments_on_threads_fail_like_sequential() {
    let mut rng = Rng::new(17);
    let mesh = grid(12, 9, 0.05, &mut Rng::new(4));
    let seq = animate(&mesh, Motion::Wobble, 9, 2);
    for profile in [EncodeOptions::fast(), EncodeOptions::default()] {
        let opts = EncodeOptions {
            keyframe_interval: KeyframeInterval::Frames(3),
            ..profile
        };
        let bytes = dynmesh::encode(&seq, &opts).unwrap();
        let (_, chunks) = dynmesh::inspect(&bytes).unwrap();
        assert!(chunks.iter().any(|c| c.kind == "SIDX"));
        assert!(matches!(run(&bytes, 2), Outcome::Frames(..)));
        assert_eq!(run(&bytes, 1), run(&bytes, 2));
        // bit flips in every chunk, the connectivity's above all
        for c in &chunks {
            let flips = if c.kind == "CONN" { 24 } else { 4 };
            for _ in 0..flips {
                let mut b = bytes.clone();
                let i = c.offset + (rng.range(0.0, 1.0) * c.bytes as f64) as usize % c.bytes;
                b[i] ^= 1 << (i % 8);
                let one = run(&b, 1);
                for threads in [2, 3] {
                    assert_eq!(
                        one,
                        run(&b, threads),
                        "{} at byte {i}, {threads} threads",
                        c.kind
                    );
                }
            }
        }
    }
}

#[test]
fn decoding_into_a_buffer_gives_the_frames_of_decode() {
    // one buffer for every stream, on one and two threads, whatever it held before
    // (shorter, longer, the same length with other values)
    let mut out = vec![f32::NAN; 7];
    for (what, bytes) in streams() {
        let want = decode(&bytes, &DecodeOptions::default()).unwrap();
        for threads in [1, 2] {
            let options = DecodeOptions {
                threads,
                ..DecodeOptions::default()
            };
            out.iter_mut().for_each(|x| *x = f32::NAN);
            let header = dynmesh::decode_into(&bytes, &options, &mut out).unwrap();
            let bits = |p: &[f32]| p.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
            assert_eq!(
                bits(&out),
                bits(want.positions()),
                "{what}, {threads} threads"
            );
            assert_eq!(header.frame_count as usize, want.frame_count(), "{what}");
            assert_eq!(header.vertex_count as usize, want.vertex_count(), "{what}");
        }
    }
    // and a damaged stream is the error decode gives
    let (_, bytes) = streams().swap_remove(0);
    let cut = &bytes[..bytes.len() - 3];
    let err = dynmesh::decode_into(cut, &DecodeOptions::default(), &mut out).unwrap_err();
    assert_eq!(
        format!("{err:?}"),
        format!("{:?}", decode(cut, &DecodeOptions::default()).unwrap_err())
    );
}
