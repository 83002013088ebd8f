//! The push decoder fed the same bytes in arbitrary pieces gives exactly what the slice
//! decoder gives: the same frames and the same error.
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

fn pushed(bytes: &[u8], splits: &[u8]) -> (Vec<Vec<f32>>, Option<DecodeError>) {
    let mut frames = Vec::new();
    let mut dec = StreamDecoder::new(&options());
    let mut pos = 0;
    let mut k = 0;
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
        let n = splits.get(k).map_or(bytes.len(), |&s| usize::from(s) + 1);
        k += 1;
        let n = n.min(bytes.len() - pos);
        dec.push(&bytes[pos..pos + n]);
        pos += n;
    }
}

fuzz_target!(|input: (Vec<u8>, Vec<u8>)| {
    let (bytes, splits) = input;
    let expect = whole(&bytes);
    let got = pushed(&bytes, &splits);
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
