//! Arbitrary bytes, then seeks to arbitrary frames: every seek either fails with an
//! error or gives exactly the frame that front-to-back decoding gives, with or without
//! a (possibly corrupted) seek index; never a panic, a hang or an unbounded allocation.
//! The input is the stream itself (so that the golden streams seed it), the frames
//! sought are drawn from its hash.
#![no_main]

use dynmesh::{DecodeOptions, Decoder, Limits};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let options = DecodeOptions {
        limits: Limits {
            max_vertices: 1 << 12,
            max_frames: 1 << 10,
            max_faces: 1 << 14,
            max_corners: 1 << 16,
            max_output_bytes: 1 << 24,
            max_reference_bytes: 1 << 24,
        },
        threads: 1,
    };
    let Ok(mut dec) = Decoder::new(data, &options) else {
        return;
    };
    let n = dec.frame_len();
    let count = dec.header().frame_count as usize;
    // front to back, as far as the stream decodes
    let mut front = dec.clone();
    let mut frames: Vec<Vec<f32>> = Vec::new();
    let mut frame = vec![0.0f32; n];
    while frames.len() < count.min(64) {
        match front.next_frame_into(&mut frame) {
            Ok(true) => frames.push(frame.clone()),
            _ => break,
        }
    }
    // FNV-1a of the stream, then xorshift: eight frames to seek to, in any order
    let mut x = data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    }) | 1;
    for _ in 0..8 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let f = (x % (count as u64 + 1)) as usize;
        if dec.seek(f).is_err() {
            continue;
        }
        if let Ok(true) = dec.next_frame_into(&mut frame) {
            if let Some(want) = frames.get(f) {
                assert!(
                    frame.iter().zip(want).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "frame {f} differs after a seek"
                );
            }
        }
    }
});
