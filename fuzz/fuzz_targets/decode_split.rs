//! The push decoder fed the same bytes in arbitrary pieces gives exactly what the slice
//! decoder gives: the same frames and the same error. The input is the stream; the piece
//! sizes come from its hash (see `pieces`).
#![no_main]

use dynmesh::{DecodeError, DecodeOptions, Decoder, Limits, Poll, StreamDecoder};
use libfuzzer_sys::fuzz_target;

fn options() -> DecodeOptions {
    DecodeOptions {
        limits: Limits {
            max_vertices: 1 << 12,
            max_frames: 1 << 10,
            max_faces: 1 << 14,
            max_corners: 1 << 16,
            max_output_bytes: 1 << 24,
            max_reference_bytes: 1 << 24,
        },
        ..DecodeOptions::default()
    }
}

fn whole(bytes: &[u8]) -> (Vec<Vec<f32>>, Option<DecodeError>) {
    let mut frames = Vec::new();
    let mut dec = match Decoder::new(bytes, &options()) {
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

fn pushed(bytes: &[u8], mut piece: impl FnMut() -> usize) -> (Vec<Vec<f32>>, Option<DecodeError>) {
    let mut frames = Vec::new();
    let mut dec = StreamDecoder::new(&options());
    let mut pos = 0;
    loop {
        loop {
            match dec.poll() {
                Ok(Poll::Frame(f)) => frames.push(f.to_vec()),
                Ok(Poll::NeedMoreData) => break,
                Ok(Poll::End) => {
                    if pos < bytes.len() {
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
        let n = piece().min(bytes.len() - pos);
        dec.push(&bytes[pos..pos + n]);
        pos += n;
    }
}

/// Piece sizes of 1 to 64 bytes (now and then the whole rest) from xorshift64 seeded by
/// the input's FNV-1a hash: the input is the stream itself, so that the seeds (whole
/// streams: the golden files) reach the frames, and the splits still vary with it.
fn pieces(bytes: &[u8]) -> impl FnMut() -> usize {
    let mut x = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    }) | 1;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        if x % 16 == 0 {
            usize::MAX
        } else {
            (x >> 8) as usize % 64 + 1
        }
    }
}

fuzz_target!(|bytes: &[u8]| {
    let expect = whole(bytes);
    let got = pushed(bytes, pieces(bytes));
    // compare bit patterns: NaN never appears, but be exact anyway
    let bits = |r: &(Vec<Vec<f32>>, Option<DecodeError>)| {
        (
            r.0.iter()
                .map(|f| f.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>(),
            r.1.clone(),
        )
    };
    assert_eq!(bits(&got), bits(&expect));
});
