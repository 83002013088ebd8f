//! Arbitrary bytes into the one-shot decoder: an error or a valid sequence, never a
//! panic, a hang or an unbounded allocation.
#![no_main]

use dynmesh::{decode, DecodeOptions, Limits};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // small caps keep each execution fast; the checks are the same at any size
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
    let one = decode(data, &options);
    if let Ok(seq) = &one {
        assert!(seq.positions().iter().all(|c| c.is_finite()));
    }
    // the pipelined decoder gives the same frames, or the same error
    let two = decode(
        data,
        &DecodeOptions {
            threads: 2,
            ..options
        },
    );
    match (&one, &two) {
        (Ok(a), Ok(b)) => {
            assert_eq!(a.connectivity(), b.connectivity());
            assert!(a
                .positions()
                .iter()
                .zip(b.positions())
                .all(|(x, y)| x.to_bits() == y.to_bits()));
        }
        (Err(a), Err(b)) => assert_eq!(format!("{a:?}"), format!("{b:?}")),
        _ => panic!("one thread: {one:?}; two: {two:?}"),
    }
});
