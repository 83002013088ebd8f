//! The push decoder (`StreamDecoder`) gives exactly what the slice decoder (`Decoder`)
//! gives, however the bytes are split: the same frames, and the same error at the same
//! place (image-png's `buf_independent` property).

mod common;

use common::{animate, awkward_meshes, Motion, Rng};
use dynmesh::{
    encode, DecodeError, DecodeOptions, Decoder, EncodeOptions, Poll, Predictor, PredictorChoice,
    Quantisation, StreamDecoder,
};

/// Frames and final error of the slice decoder.
fn whole(bytes: &[u8]) -> (Vec<Vec<f32>>, Option<DecodeError>) {
    let mut frames = Vec::new();
    let mut dec = match Decoder::new(bytes, &DecodeOptions::default()) {
        Ok(d) => d,
        Err(e) => return (frames, Some(e)),
    };
    let mut buf = vec![0.0f32; dec.frame_len()];
    loop {
        match dec.next_frame_into(&mut buf) {
            Ok(true) => frames.push(buf.clone()),
            Ok(false) => return (frames, None),
            Err(e) => return (frames, Some(e)),
        }
    }
}

/// Frames and final error of the push decoder fed `bytes` in pieces of the sizes
/// `split` gives.
fn pushed(bytes: &[u8], mut split: impl FnMut() -> usize) -> (Vec<Vec<f32>>, Option<DecodeError>) {
    let mut frames = Vec::new();
    let mut dec = StreamDecoder::new(&DecodeOptions::default());
    let mut pos = 0;
    loop {
        loop {
            match dec.poll() {
                Ok(Poll::Frame(f)) => frames.push(f.to_vec()),
                Ok(Poll::NeedMoreData) => break,
                Ok(Poll::End) => {
                    if pos < bytes.len() {
                        // bytes after the end: push them so the decoder can object
                        dec.push(&bytes[pos..]);
                        pos = bytes.len();
                        continue;
                    }
                    return (frames, None);
                }
                Err(e) => return (frames, Some(e)),
            }
        }
        if pos == bytes.len() {
            dec.finish_input();
            continue;
        }
        let n = split().clamp(1, bytes.len() - pos);
        dec.push(&bytes[pos..pos + n]);
        pos += n;
    }
}

fn streams() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (i, mesh) in awkward_meshes().iter().enumerate().take(6) {
        let seq = animate(mesh, Motion::Wobble, 4, i as u64);
        for q in [Quantisation::Bits(10), Quantisation::Lossless] {
            let o = EncodeOptions {
                quantisation: q,
                predictor: PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
                ..EncodeOptions::default()
            };
            out.push(encode(&seq, &o).unwrap());
        }
    }
    out
}

#[test]
fn push_decoder_matches_whole_decode_for_every_split() {
    let mut rng = Rng::new(11);
    for bytes in streams() {
        let expect = whole(&bytes);
        assert!(expect.1.is_none());
        assert_eq!(pushed(&bytes, || 1), expect, "one byte at a time");
        assert_eq!(pushed(&bytes, || bytes.len()), expect, "all at once");
        for _ in 0..20 {
            let got = pushed(&bytes, || 1 + rng.below(40) as usize);
            assert_eq!(got, expect, "random split");
        }
    }
}

#[test]
fn push_decoder_matches_whole_decode_on_cut_and_corrupt_streams() {
    let mut rng = Rng::new(12);
    let bytes = streams().swap_remove(0);
    for cut in 0..bytes.len() {
        let part = &bytes[..cut];
        let expect = whole(part);
        assert!(expect.1.is_some(), "cut at {cut} decoded cleanly");
        assert_eq!(
            pushed(part, || 1),
            expect,
            "cut at {cut}, one byte at a time"
        );
        assert_eq!(
            pushed(part, || 1 + rng.below(30) as usize),
            expect,
            "cut at {cut}"
        );
    }
    for _ in 0..300 {
        let mut b = bytes.clone();
        let bit = rng.below(b.len() as u64 * 8) as usize;
        b[bit / 8] ^= 1 << (bit % 8);
        let expect = whole(&b);
        assert_eq!(
            pushed(&b, || 1 + rng.below(30) as usize),
            expect,
            "bit {bit}"
        );
    }
    let mut b = bytes.clone();
    b.extend_from_slice(b"junk");
    let expect = whole(&b);
    assert!(expect.1.is_some());
    assert_eq!(pushed(&b, || 3), expect, "trailing bytes");
}

#[test]
fn push_decoder_refuses_a_huge_chunk_claim_without_buffering_it() {
    let bytes = streams().swap_remove(0);
    // the CONN chunk starts after signature (8), version (2) and HEAD (12 + 64)
    let conn = 8 + 2 + 12 + 64;
    assert_eq!(&bytes[conn..conn + 4], b"CONN");
    let mut b = bytes[..conn + 8].to_vec();
    b[conn + 4..conn + 8].copy_from_slice(&u32::MAX.to_le_bytes());
    let mut dec = StreamDecoder::new(&DecodeOptions::default());
    dec.push(&b);
    assert!(matches!(dec.poll(), Err(DecodeError::Format { .. })));
    // and it keeps saying so
    assert!(dec.poll().is_err());
}

#[test]
fn streams_of_several_frame_groups_decode_alike_pushed_piped_or_whole() {
    // frames of a few KB each: several FGRP chunks of up to 16 KiB
    let mut rng = Rng::new(13);
    let mesh = common::grid(30, 30, 0.05, &mut rng);
    let seq = animate(&mesh, Motion::Wobble, 16, 5);
    let o = EncodeOptions {
        quantisation: Quantisation::Bits(18),
        ..EncodeOptions::default()
    };
    let bytes = encode(&seq, &o).unwrap();
    let (version, chunks) = dynmesh::inspect(&bytes).unwrap();
    assert_eq!(version, 0x0100);
    let groups: Vec<usize> = chunks
        .iter()
        .filter(|c| c.kind == "FGRP")
        .map(|c| c.frame_bytes.len())
        .collect();
    assert!(groups.len() >= 3, "{groups:?}");
    assert_eq!(groups.iter().sum::<usize>(), 16);
    let expect = whole(&bytes);
    assert!(expect.1.is_none());
    assert_eq!(pushed(&bytes, || bytes.len()), expect, "all at once");
    for _ in 0..5 {
        let got = pushed(&bytes, || 1 + rng.below(3000) as usize);
        assert_eq!(got, expect, "random split");
    }
    assert_eq!(common::pipelined_frames(&bytes), expect.0);
    // and the same frames with a key frame every 5 frames: groups close at key frames
    let keyed = encode(
        &seq,
        &EncodeOptions {
            keyframe_interval: dynmesh::KeyframeInterval::Frames(5),
            ..o
        },
    )
    .unwrap();
    let (_, chunks) = dynmesh::inspect(&keyed).unwrap();
    let mut first = 0;
    let mut starts = Vec::new();
    for c in chunks.iter().filter(|c| c.kind == "FGRP") {
        starts.push(first);
        first += c.frame_bytes.len();
    }
    assert_eq!(first, 16);
    for key in [0, 5, 10, 15] {
        assert!(starts.contains(&key), "{key}: {starts:?}");
    }
    let k = whole(&keyed);
    assert!(k.1.is_none());
    assert_eq!(pushed(&keyed, || 1 + rng.below(3000) as usize), k);
    assert_eq!(common::pipelined_frames(&keyed), k.0);
}
