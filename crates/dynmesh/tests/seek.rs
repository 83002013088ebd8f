//! Key frames, the seek index and [`Decoder::seek`] (spec `spec/README.md` sections 7.5
//! and 7.6): seeking to any frame, in any order, gives the bits of front-to-back
//! decoding; `decode` gives the same sequence whatever its number of threads; a stream
//! cut short decodes up to the cut; a damaged index is refused or ignored, never
//! believed; key frames cost bytes.

mod common;

use common::{grid, Mesh, Rng};
use dynmesh::{
    decode, encode, inspect, DecodeError, DecodeOptions, Decoder, EncodeOptions, Encoder,
    KeyframeInterval, Quantisation, Sequence,
};

/// A grid moving for `frames` frames: a wave running across it while it drifts and
/// turns a little each frame.
fn moving_grid(mesh: &Mesh, frames: usize, speed: f64) -> Sequence {
    let out: Vec<Vec<f32>> = (0..frames)
        .map(|f| {
            let t = f as f64 * speed;
            let (c, s) = ((0.01 * t).cos(), (0.01 * t).sin());
            mesh.rest
                .chunks_exact(3)
                .flat_map(|p| {
                    let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
                    let z = z + 0.1 * (3.0 * x - 0.2 * t).sin() * (2.0 * y).cos();
                    [
                        (c * x - s * y + 0.01 * t) as f32,
                        (s * x + c * y) as f32,
                        z as f32,
                    ]
                })
                .collect()
        })
        .collect();
    Sequence::from_frames(mesh.faces.clone(), &out).unwrap()
}

/// The test sequences: (name, sequence).
fn sequences() -> Vec<(&'static str, Sequence)> {
    let mut rng = Rng::new(5);
    vec![
        (
            "grid 8x6, 60 frames",
            moving_grid(&grid(8, 6, 0.05, &mut rng), 60, 1.0),
        ),
        (
            "grid 12x10, 97 frames",
            moving_grid(&grid(12, 10, 0.1, &mut rng), 97, 0.7),
        ),
        (
            "grid 5x5, 200 frames",
            moving_grid(&grid(5, 5, 0.02, &mut rng), 200, 1.3),
        ),
    ]
}

fn intervals() -> [KeyframeInterval; 4] {
    [
        KeyframeInterval::None,
        KeyframeInterval::Frames(1),
        KeyframeInterval::Frames(7),
        KeyframeInterval::Frames(30),
    ]
}

fn options(k: KeyframeInterval, index: bool) -> EncodeOptions {
    EncodeOptions {
        keyframe_interval: k,
        index,
        ..EncodeOptions::default()
    }
}

fn bits(frame: &[f32]) -> Vec<u32> {
    frame.iter().map(|x| x.to_bits()).collect()
}

/// Every frame front to back, as bits.
fn front_to_back(bytes: &[u8]) -> Vec<Vec<u32>> {
    let mut dec = Decoder::new(bytes, &DecodeOptions::default()).unwrap();
    let mut buf = vec![0.0f32; dec.frame_len()];
    let mut out = Vec::new();
    while dec.next_frame_into(&mut buf).unwrap() {
        out.push(bits(&buf));
    }
    out
}

/// The frames front to back up to the first error: (frames, the error).
fn front_to_back_until_error(bytes: &[u8]) -> (Vec<Vec<u32>>, Option<DecodeError>) {
    let mut dec = match Decoder::new(bytes, &DecodeOptions::default()) {
        Ok(d) => d,
        Err(e) => return (Vec::new(), Some(e)),
    };
    let mut buf = vec![0.0f32; dec.frame_len()];
    let mut out = Vec::new();
    loop {
        match dec.next_frame_into(&mut buf) {
            Ok(true) => out.push(bits(&buf)),
            Ok(false) => return (out, None),
            Err(e) => return (out, Some(e)),
        }
    }
}

fn decoded_bits(bytes: &[u8], threads: usize) -> Result<Vec<u32>, DecodeError> {
    let options = DecodeOptions {
        threads,
        ..DecodeOptions::default()
    };
    decode(bytes, &options).map(|s| bits(s.positions()))
}

/// Seeks to each frame of `order` in turn and checks the frame that follows.
fn check_seeks(bytes: &[u8], frames: &[Vec<u32>], order: &[usize], what: &str) {
    let mut dec = Decoder::new(bytes, &DecodeOptions::default()).unwrap();
    let mut buf = vec![0.0f32; dec.frame_len()];
    for &f in order {
        dec.seek(f)
            .unwrap_or_else(|e| panic!("{what}: seek to {f}: {e}"));
        assert!(dec.next_frame_into(&mut buf).unwrap(), "{what}: frame {f}");
        assert!(
            bits(&buf) == frames[f],
            "{what}: frame {f} after a seek differs"
        );
        assert_eq!(dec.frames_decoded(), f + 1, "{what}: frame {f}");
    }
}

#[test]
fn seeking_to_any_frame_in_any_order_gives_the_front_to_back_frames() {
    for (name, seq) in sequences() {
        let n = seq.frame_count();
        let mut rng = Rng::new(n as u64);
        for k in intervals() {
            for index in [true, false] {
                let what = format!("{name}, key frames {k}, index {index}");
                let bytes = encode(&seq, &options(k, index)).unwrap();
                let frames = front_to_back(&bytes);
                assert_eq!(frames.len(), n, "{what}");
                // every frame forwards, then backwards
                let forwards: Vec<usize> = (0..n).collect();
                check_seeks(&bytes, &frames, &forwards, &what);
                let backwards: Vec<usize> = (0..n).rev().collect();
                check_seeks(&bytes, &frames, &backwards, &what);
                // random frames, each sought twice in a row
                let random: Vec<usize> = (0..40)
                    .map(|_| rng.below(n as u64) as usize)
                    .flat_map(|f| [f, f])
                    .collect();
                check_seeks(&bytes, &frames, &random, &what);
                // a seek, then reading on to the end
                let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
                let mut buf = vec![0.0f32; dec.frame_len()];
                let from = n / 3;
                dec.seek(from).unwrap();
                for (f, frame) in frames.iter().enumerate().skip(from) {
                    assert!(dec.next_frame_into(&mut buf).unwrap(), "{what}: {f}");
                    assert!(bits(&buf) == *frame, "{what}: frame {f} reading on");
                }
                assert!(!dec.next_frame_into(&mut buf).unwrap(), "{what}: the end");
                // and after the end, back to the start
                dec.seek(0).unwrap();
                assert!(dec.next_frame_into(&mut buf).unwrap());
                assert!(bits(&buf) == frames[0], "{what}: frame 0 after the end");
            }
        }
    }
}

#[test]
fn decode_gives_the_same_bits_on_any_number_of_threads() {
    for (name, seq) in sequences() {
        for k in intervals() {
            for index in [true, false] {
                let what = format!("{name}, key frames {k}, index {index}");
                let bytes = encode(&seq, &options(k, index)).unwrap();
                let expect: Vec<u32> = front_to_back(&bytes).concat();
                for threads in [1, 2, 3, 8] {
                    let got = decoded_bits(&bytes, threads).unwrap();
                    assert!(got == expect, "{what}: {threads} threads");
                }
            }
        }
    }
    // and lossless streams, whose frames are independent anyway
    let (_, seq) = sequences().swap_remove(0);
    let lossless = EncodeOptions {
        quantisation: Quantisation::Lossless,
        ..options(KeyframeInterval::Frames(7), true)
    };
    let bytes = encode(&seq, &lossless).unwrap();
    for threads in [1, 2, 3, 8] {
        assert_eq!(
            decoded_bits(&bytes, threads).unwrap(),
            bits(seq.positions())
        );
    }
    check_seeks(
        &bytes,
        &front_to_back(&bytes),
        &[59, 3, 40, 0, 7, 6],
        "lossless",
    );
}

#[test]
fn the_header_and_stats_count_the_segments() {
    for (name, seq) in sequences() {
        let n = seq.frame_count();
        for k in intervals() {
            let (bytes, stats) = Encoder::new(&options(k, true)).encode(&seq).unwrap();
            let h = Decoder::new(&bytes, &DecodeOptions::default())
                .unwrap()
                .header()
                .clone();
            let frames = k.frames(None);
            assert_eq!(h.keyframe_interval, frames, "{name} {k}");
            let segments = if frames == 0 {
                1
            } else {
                n.div_ceil(frames as usize)
            };
            assert_eq!(h.segment_count() as usize, segments, "{name} {k}");
            assert_eq!(stats.key_frames, segments, "{name} {k}");
            // the index lists one FGRP chunk per segment
            let chunks = inspect(&bytes).unwrap().1;
            let groups = chunks.iter().filter(|c| c.kind == "FGRP").count();
            assert!(groups >= segments, "{name} {k}");
            // (and there is one only where there are several segments)
            assert_eq!(
                chunks[chunks.len() - 2].kind == "SIDX",
                segments > 1,
                "{name} {k}"
            );
        }
    }
}

#[test]
fn the_default_interval_is_in_seconds_at_the_sequences_frame_rate() {
    let (_, seq) = sequences().swap_remove(2); // 200 frames
    let at = |fps: Option<f32>| {
        let bytes = encode(&seq.clone().with_frame_rate(fps), &EncodeOptions::default()).unwrap();
        Decoder::new(&bytes, &DecodeOptions::default())
            .unwrap()
            .header()
            .keyframe_interval
    };
    let KeyframeInterval::Seconds(s) = dynmesh::encoder::DEFAULT_KEYFRAME_INTERVAL else {
        panic!("the default interval is not in seconds")
    };
    // at most 5 s (30 fps where the sequence has no frame rate), spread evenly: the 200
    // frames in two segments of 100 at 30 and 24 fps (at most 150 and 120), one at 50
    assert_eq!(s, 5.0);
    assert_eq!(at(None), 100);
    assert_eq!(at(Some(24.0)), 100);
    assert_eq!(at(Some(50.0)), 250);
    assert_eq!(dynmesh::encoder::DEFAULT_FRAME_RATE, 30.0);
    let five = KeyframeInterval::Seconds(5.0);
    for (frames, k) in [
        (400, 134),
        (204, 102),
        (201, 101),
        (300, 150),
        (301, 101),
        (151, 76),
        (150, 150),
        (48, 150),
    ] {
        assert_eq!(five.for_sequence(None, frames), k, "{frames} frames");
    }
    // frames and none are taken as they are
    assert_eq!(KeyframeInterval::Frames(150).for_sequence(None, 400), 150);
    assert_eq!(KeyframeInterval::Frames(0).for_sequence(None, 400), 0);
    assert_eq!(KeyframeInterval::None.for_sequence(None, 400), 0);
    assert_eq!(KeyframeInterval::Seconds(0.5).frames(Some(25.0)), 13);
    assert_eq!(KeyframeInterval::Seconds(0.001).frames(Some(25.0)), 1);
    assert_eq!(
        "none".parse::<KeyframeInterval>(),
        Ok(KeyframeInterval::None)
    );
    assert_eq!(
        "12".parse::<KeyframeInterval>(),
        Ok(KeyframeInterval::Frames(12))
    );
    assert_eq!(
        "1.5s".parse::<KeyframeInterval>(),
        Ok(KeyframeInterval::Seconds(1.5))
    );
    assert!("-1s".parse::<KeyframeInterval>().is_err());
    // and the frame rate comes back
    let bytes = encode(
        &seq.clone().with_frame_rate(Some(24.0)),
        &EncodeOptions::default(),
    )
    .unwrap();
    let back = decode(&bytes, &DecodeOptions::default()).unwrap();
    assert_eq!(back.frame_rate(), Some(24.0));
}

#[test]
fn a_stream_cut_after_some_segments_decodes_up_to_the_cut() {
    let (name, seq) = sequences().swap_remove(1); // 97 frames
    for index in [true, false] {
        let bytes = encode(&seq, &options(KeyframeInterval::Frames(7), index)).unwrap();
        let frames = front_to_back(&bytes);
        let chunks = inspect(&bytes).unwrap().1;
        // cut right before the group that starts segment 5 (frame 35), and in its middle
        let mut first = 0;
        let mut start = None;
        for c in &chunks {
            if c.kind == "FGRP" {
                if first == 35 {
                    start = Some(c);
                }
                first += c.frame_bytes.len();
            }
        }
        let group = start.expect("a group starts at key frame 35");
        for cut in [group.offset, group.offset + group.bytes / 2] {
            let what = format!("{name}, index {index}, cut at {cut}");
            let short = &bytes[..cut];
            let (got, err) = front_to_back_until_error(short);
            assert!(err.is_some(), "{what}: no error");
            assert_eq!(got.len(), 35, "{what}");
            assert!(got[..] == frames[..35], "{what}: frames before the cut");
            for threads in [1, 2, 3, 8] {
                assert!(decoded_bits(short, threads).is_err(), "{what}: {threads}");
            }
            // the frames before the cut can be sought (without the index, which is
            // gone); those after cannot
            let mut dec = Decoder::new(short, &DecodeOptions::default()).unwrap();
            let mut buf = vec![0.0f32; dec.frame_len()];
            for f in [34, 0, 20, 7, 13] {
                dec.seek(f)
                    .unwrap_or_else(|e| panic!("{what}: seek {f}: {e}"));
                assert!(dec.next_frame_into(&mut buf).unwrap());
                assert!(bits(&buf) == frames[f], "{what}: frame {f}");
            }
            for f in [35, 40, 96] {
                assert!(dec.seek(f).is_err(), "{what}: seek {f}");
            }
        }
    }
}

#[test]
fn seeking_past_the_end_is_an_error() {
    let (_, seq) = sequences().swap_remove(0);
    for k in intervals() {
        let bytes = encode(&seq, &options(k, true)).unwrap();
        let mut dec = Decoder::new(&bytes, &DecodeOptions::default()).unwrap();
        for f in [60, 61, 1000, usize::MAX] {
            assert!(
                matches!(dec.seek(f), Err(DecodeError::Usage(_))),
                "{k}: seek {f}"
            );
        }
        // and the decoder still works
        let mut buf = vec![0.0f32; dec.frame_len()];
        dec.seek(59).unwrap();
        assert!(dec.next_frame_into(&mut buf).unwrap());
        assert!(!dec.next_frame_into(&mut buf).unwrap());
    }
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    c ^ 0xFFFF_FFFF
}

/// Recomputes the CRC of the chunk starting at `at`.
fn fix_crc(bytes: &mut [u8], at: usize) {
    let len = u32::from_le_bytes(bytes[at + 4..at + 8].try_into().unwrap()) as usize;
    // (the CRC covers the type and the payload, not the length)
    let crc = crc32(&[&bytes[at..at + 4], &bytes[at + 8..at + 8 + len]].concat());
    bytes[at + 8 + len..at + 12 + len].copy_from_slice(&crc.to_le_bytes());
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push(v as u8 | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// `bytes` with its SIDX payload replaced (CRC recomputed, DEND updated).
fn with_index(bytes: &[u8], sidx_at: usize, payload: &[u8]) -> Vec<u8> {
    let mut out = bytes[..sidx_at].to_vec();
    out.extend_from_slice(b"SIDX");
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&[0; 4]);
    fix_crc(&mut out, sidx_at);
    let dend = out.len();
    out.extend_from_slice(b"DEND");
    out.extend_from_slice(&8u32.to_le_bytes());
    out.extend_from_slice(&(sidx_at as u64).to_le_bytes());
    out.extend_from_slice(&[0; 4]);
    fix_crc(&mut out, dend);
    out
}

/// The outcome a damaged stream must have: refused, or the original frames. Checks
/// `decode` on several threads, front-to-back decoding and seeking to every frame.
fn refused_or_ignored(bytes: &[u8], frames: &[Vec<u32>], what: &str) {
    let expect: Vec<u32> = frames.concat();
    for threads in [1, 2, 3, 8] {
        if let Ok(got) = decoded_bits(bytes, threads) {
            assert!(
                got == expect,
                "{what}: {threads} threads decode other floats"
            );
        }
    }
    let (got, _) = front_to_back_until_error(bytes);
    assert!(got.len() <= frames.len(), "{what}");
    assert!(
        got[..] == frames[..got.len()],
        "{what}: other frames front to back"
    );
    let Ok(mut dec) = Decoder::new(bytes, &DecodeOptions::default()) else {
        return;
    };
    let mut buf = vec![0.0f32; dec.frame_len()];
    let n = frames.len();
    for f in (0..n).rev().chain(0..n) {
        if dec.seek(f).is_ok() {
            if let Ok(true) = dec.next_frame_into(&mut buf) {
                assert!(
                    bits(&buf) == frames[f],
                    "{what}: frame {f} after a seek differs"
                );
            }
        }
    }
}

#[test]
fn a_damaged_index_is_refused_or_ignored_never_believed() {
    let (name, seq) = sequences().swap_remove(0); // 60 frames
    let bytes = encode(&seq, &options(KeyframeInterval::Frames(7), true)).unwrap();
    let frames = front_to_back(&bytes);
    let chunks = inspect(&bytes).unwrap().1;
    let sidx = chunks.iter().find(|c| c.kind == "SIDX").unwrap();
    let (sidx_at, dend_at) = (sidx.offset, sidx.offset + sidx.bytes);
    let groups: Vec<u64> = {
        let mut first = 0usize;
        let mut out = Vec::new();
        for c in chunks.iter().filter(|c| c.kind == "FGRP") {
            if first.is_multiple_of(7) {
                out.push(c.offset as u64);
            }
            first += c.frame_bytes.len();
        }
        out
    };
    assert_eq!(groups.len(), 9);
    let index_of = |offsets: &[u64], count: u64| {
        let mut p = Vec::new();
        varint(&mut p, count);
        let mut prev = 0;
        for &o in offsets {
            varint(&mut p, o.wrapping_sub(prev));
            prev = o;
        }
        p
    };
    // the index rebuilt as the encoder wrote it is the same stream
    assert!(with_index(&bytes, sidx_at, &index_of(&groups, 9)) == bytes);
    let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
    // every byte of SIDX flipped, with and without a fresh CRC
    for at in sidx_at..dend_at {
        for fix in [false, true] {
            let mut b = bytes.clone();
            b[at] ^= 0x5a;
            // (a fresh CRC where the length still holds)
            if fix && !(sidx_at + 4..sidx_at + 8).contains(&at) {
                fix_crc(&mut b, sidx_at);
            }
            cases.push((format!("SIDX byte {at} flipped, CRC fixed {fix}"), b));
        }
    }
    // valid CRCs over wrong offsets
    let mut wrong: Vec<(String, Vec<u64>)> = Vec::new();
    let mut swapped = groups.clone();
    swapped.swap(2, 3);
    wrong.push(("two segments swapped".into(), swapped));
    let mut later = groups.clone();
    later[4] = groups[5];
    wrong.push(("segment 4 at segment 5's group".into(), later));
    let mut off = groups.clone();
    off[3] += 1;
    wrong.push(("segment 3 one byte on".into(), off));
    let mut head = groups.clone();
    head[0] = 10;
    wrong.push(("segment 0 at HEAD".into(), head));
    let all_first = vec![groups[0]; 9];
    wrong.push(("every segment at the first group".into(), all_first));
    // a group inside a segment (not its first) where the encoder split one
    let inner: Vec<u64> = chunks
        .iter()
        .filter(|c| c.kind == "FGRP")
        .map(|c| c.offset as u64)
        .filter(|o| !groups.contains(o))
        .collect();
    if let Some(&o) = inner.first() {
        let mut g = groups.clone();
        let i = g.iter().rposition(|&s| s < o).unwrap();
        g[i] = o;
        wrong.push(("a segment at a later group of its own".into(), g));
    }
    for (what, offsets) in wrong {
        cases.push((
            what.clone(),
            with_index(&bytes, sidx_at, &index_of(&offsets, 9)),
        ));
    }
    for count in [0, 8, 10, 1000] {
        let n = (count as usize).min(9);
        cases.push((
            format!("count {count}"),
            with_index(&bytes, sidx_at, &index_of(&groups[..n], count)),
        ));
    }
    // DEND naming another offset (fresh CRC), or an empty DEND after the index
    for to in [
        0u64,
        10,
        groups[1],
        sidx_at as u64 + 1,
        dend_at as u64,
        u64::MAX,
    ] {
        let mut b = bytes.clone();
        b[dend_at + 8..dend_at + 16].copy_from_slice(&to.to_le_bytes());
        fix_crc(&mut b, dend_at);
        cases.push((format!("DEND names {to}"), b));
    }
    let mut b = bytes[..dend_at].to_vec();
    b.extend_from_slice(b"DEND\0\0\0\0");
    b.extend_from_slice(&crc32(b"DEND").to_le_bytes());
    cases.push(("an empty DEND after the index".into(), b));
    // an index in a stream without key frames after frame 0... of this one's groups
    for (what, b) in &cases {
        refused_or_ignored(b, &frames, &format!("{name}: {what}"));
    }
    // and a front-to-back decoder refuses an index that disagrees with the stream
    for (what, b) in &cases[cases.len() - 12..] {
        if b != &bytes {
            let (_, err) = front_to_back_until_error(b);
            assert!(err.is_some(), "{what}: accepted front to back");
        }
    }
}

/// A stream that ends with an empty `DEND` followed by 8 more bytes (a 12-byte empty
/// `DEND` chunk at `len - 20`, which a reader of the last 20 bytes could take for an
/// index) is an error for every decoder, never a panic.
#[test]
fn trailing_bytes_after_an_empty_dend_do_not_panic() {
    let (_, seq) = sequences().swap_remove(0);
    let bytes = encode(&seq, &options(KeyframeInterval::Frames(7), false)).unwrap();
    let mut b = bytes.clone();
    b.extend_from_slice(&[0; 8]);
    let decoded = std::panic::catch_unwind(|| decoded_bits(&b, 2));
    let sought = std::panic::catch_unwind(|| {
        let mut dec = Decoder::new(&b, &DecodeOptions::default()).unwrap();
        dec.seek(30).map(|_| ())
    });
    assert!(
        matches!(decoded, Ok(Err(_))) && sought.is_ok(),
        "decode with 2 threads: {decoded:?}; seek: {sought:?}"
    );
}

#[test]
fn key_frames_cost_bytes() {
    for (name, seq) in sequences() {
        let size = |k| encode(&seq, &options(k, false)).unwrap().len();
        let (none, thirty, seven, every) = (
            size(KeyframeInterval::None),
            size(KeyframeInterval::Frames(30)),
            size(KeyframeInterval::Frames(7)),
            size(KeyframeInterval::Frames(1)),
        );
        assert!(
            none < every,
            "{name}: {none} without key frames, {every} with every frame"
        );
        assert!(
            seven < every,
            "{name}: every 7 {seven}, every frame {every}"
        );
        assert!(none <= thirty, "{name}: {none} vs {thirty}");
        // the index costs a few bytes a segment
        let indexed = encode(&seq, &options(KeyframeInterval::Frames(7), true))
            .unwrap()
            .len();
        let segments = seq.frame_count().div_ceil(7);
        assert!(indexed > seven, "{name}");
        assert!(
            indexed <= seven + 12 + 8 + 2 + 4 * segments,
            "{name}: {indexed} vs {seven}"
        );
    }
}

#[test]
fn a_pre_1_0_stream_is_refused_naming_both_versions() {
    let (_, seq) = sequences().swap_remove(0);
    let mut bytes = encode(&seq, &EncodeOptions::default()).unwrap();
    // the signature, then version 11 (0.11) as the last pre-1.0 encoder wrote it
    bytes[8..10].copy_from_slice(&[0x0b, 0x00]);
    for err in [
        decode(&bytes, &DecodeOptions::default()).unwrap_err(),
        Decoder::new(&bytes, &DecodeOptions::default()).unwrap_err(),
    ] {
        assert_eq!(
            err,
            DecodeError::UnsupportedVersion {
                found: 11,
                max: 0x0101
            }
        );
        let text = err.to_string();
        assert!(text.contains("0.11") && text.contains("1.0"), "{text}");
    }
    // a bare pre-1.0 preamble too
    let mut head = bytes[..8].to_vec();
    head.extend_from_slice(&[0x0b, 0x00]);
    let text = decode(&head, &DecodeOptions::default())
        .unwrap_err()
        .to_string();
    assert!(text.contains("0.11") && text.contains("1.0"), "{text}");
    // and a later minor names both too
    bytes[8..10].copy_from_slice(&[0x02, 0x01]);
    let text = decode(&bytes, &DecodeOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("1.2") && text.contains("1.0 to 1.1"),
        "{text}"
    );
}
