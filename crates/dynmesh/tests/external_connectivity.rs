//! External connectivity (format 1.1, spec section 4.3): a stream without its faces,
//! decoded with the faces its container keeps.

use dynmesh::{
    decode, decode_with_connectivity, encode, Connectivity, DecodeError, DecodeOptions, Decoder,
    EncodeOptions, KeyframeInterval, Poll, Sequence, StreamDecoder,
};

mod common;

/// A `w x h` grid wobbling over `frames` frames.
fn wave(w: u32, h: u32, frames: usize) -> Sequence {
    let mut rng = common::Rng::new(u64::from(w * h));
    common::animate(
        &common::grid(w, h, 0.1, &mut rng),
        common::Motion::Wobble,
        frames,
        7,
    )
}

fn external() -> EncodeOptions {
    EncodeOptions {
        external_connectivity: true,
        keyframe_interval: KeyframeInterval::Frames(8),
        ..EncodeOptions::default()
    }
}

#[test]
fn decodes_with_the_containers_faces_within_the_bound() {
    let seq = wave(9, 7, 20);
    let bytes = encode(&seq, &external()).unwrap();
    // format 1.1 (bytes 01 01 after the signature)
    assert_eq!(&bytes[8..10], &[0x01, 0x01]);
    let own = encode(
        &seq,
        &EncodeOptions {
            external_connectivity: false,
            ..external()
        },
    )
    .unwrap();
    assert_eq!(
        &own[8..10],
        &[0x00, 0x01],
        "a stream with its faces stays 1.0"
    );
    assert!(bytes.len() < own.len(), "{} vs {}", bytes.len(), own.len());

    let faces = seq.connectivity().clone();
    let out = decode_with_connectivity(&bytes, &DecodeOptions::default(), faces).unwrap();
    assert_eq!(out.connectivity(), seq.connectivity());
    let bound = {
        let (lo, hi) = seq.bounding_box();
        let d = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f32>().sqrt();
        d / 4096.0 * 1.01
    };
    for (a, b) in out.positions().iter().zip(seq.positions()) {
        assert!((a - b).abs() <= bound, "{a} vs {b} (bound {bound})");
    }
    // the same floats on threads, frame by frame and pushed piece by piece
    for threads in [1, 2, 3] {
        let o = DecodeOptions {
            threads,
            ..DecodeOptions::default()
        };
        let t = decode_with_connectivity(&bytes, &o, seq.connectivity().clone()).unwrap();
        assert_eq!(t.positions(), out.positions(), "threads {threads}");
    }
    let mut s = StreamDecoder::with_connectivity(&DecodeOptions::default(), faces_of(&seq));
    let mut frames = Vec::new();
    for piece in bytes.chunks(5) {
        s.push(piece);
        while let Poll::Frame(f) = s.poll().unwrap() {
            frames.extend_from_slice(f);
        }
    }
    s.finish_input();
    loop {
        match s.poll().unwrap() {
            Poll::Frame(f) => frames.extend_from_slice(f),
            Poll::End => break,
            Poll::NeedMoreData => panic!("a complete stream needs no more data"),
        }
    }
    assert_eq!(frames, out.positions());
    // seeking
    let mut d =
        Decoder::with_connectivity(&bytes, &DecodeOptions::default(), faces_of(&seq)).unwrap();
    let n = seq.vertex_count() * 3;
    let mut frame = vec![0.0; n];
    for f in [13, 2, 19, 8, 0] {
        d.seek(f).unwrap();
        assert!(d.next_frame_into(&mut frame).unwrap());
        assert_eq!(frame, out.positions()[f * n..(f + 1) * n], "frame {f}");
    }
}

fn faces_of(seq: &Sequence) -> Connectivity {
    seq.connectivity().clone()
}

fn usage(e: DecodeError) -> String {
    match e {
        DecodeError::Usage(m) => m,
        other => panic!("expected a usage error, got {other:?}"),
    }
}

#[test]
fn refuses_to_decode_without_the_faces_or_with_others() {
    let seq = wave(6, 5, 4);
    let bytes = encode(&seq, &external()).unwrap();
    let o = DecodeOptions::default();
    let m = usage(decode(&bytes, &o).unwrap_err());
    assert!(m.contains("external connectivity"), "{m}");

    // another face order: same counts, another checksum
    let mut tris = seq.connectivity().triangles();
    tris.swap(0, 1);
    let m = usage(
        decode_with_connectivity(&bytes, &o, Connectivity::from_triangles(&tris)).unwrap_err(),
    );
    assert!(m.contains("checksum"), "{m}");
    // a corner rotated
    let mut tris = seq.connectivity().triangles();
    tris[3].rotate_left(1);
    let m = usage(
        decode_with_connectivity(&bytes, &o, Connectivity::from_triangles(&tris)).unwrap_err(),
    );
    assert!(m.contains("checksum"), "{m}");
    // a face fewer
    let tris = &seq.connectivity().triangles()[1..];
    let m = usage(
        decode_with_connectivity(&bytes, &o, Connectivity::from_triangles(tris)).unwrap_err(),
    );
    assert!(m.contains("faces"), "{m}");
    // a vertex the stream does not have
    let mut tris = seq.connectivity().triangles();
    tris[0][0] = 30;
    let m = usage(
        decode_with_connectivity(&bytes, &o, Connectivity::from_triangles(&tris)).unwrap_err(),
    );
    assert!(m.contains("vertex 30"), "{m}");
}

#[test]
fn a_stream_that_says_1_0_cannot_use_external_connectivity() {
    let seq = wave(5, 4, 3);
    let mut bytes = encode(&seq, &external()).unwrap();
    bytes[8] = 0x00;
    let e = decode_with_connectivity(&bytes, &DecodeOptions::default(), faces_of(&seq));
    match e {
        Err(DecodeError::Format { what, .. }) => {
            assert!(what.contains("needs format 1.1"), "{what}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn every_awkward_mesh_round_trips_with_external_faces() {
    for mesh in common::awkward_meshes() {
        let seq = common::animate(&mesh, common::Motion::Wobble, 5, 3);
        let bytes = encode(&seq, &external()).unwrap();
        let own = decode(&bytes, &DecodeOptions::default());
        assert!(own.is_err(), "{}: decoded without its faces", mesh.name);
        let out = decode_with_connectivity(&bytes, &DecodeOptions::default(), faces_of(&seq))
            .unwrap_or_else(|e| panic!("{}: {e}", mesh.name));
        assert_eq!(out.connectivity(), seq.connectivity(), "{}", mesh.name);
        assert_eq!(out.frame_count(), seq.frame_count(), "{}", mesh.name);
    }
}

#[test]
fn a_stream_with_its_own_faces_ignores_the_given_ones() {
    let seq = wave(5, 4, 3);
    let bytes = encode(&seq, &EncodeOptions::default()).unwrap();
    let given = Connectivity::from_triangles(&[[0, 1, 2]]);
    let a = decode_with_connectivity(&bytes, &DecodeOptions::default(), given).unwrap();
    let b = decode(&bytes, &DecodeOptions::default()).unwrap();
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.connectivity(), b.connectivity());
}
