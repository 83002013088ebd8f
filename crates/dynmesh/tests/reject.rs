//! Malformed and hostile streams: every one gives an `Err`, none panics, none decodes to
//! different data. Fields are rewritten with valid CRC-32s (computed here, IEEE:
//! polynomial 0xEDB88320 reflected, initial value and final XOR 0xFFFFFFFF) so that the
//! checks behind the checksum are reached.
//!
//! Stream layout (format 1.0): 8-byte signature, `u16` version (`00 01`), then chunks
//! `type[4] | len u32 | payload | crc32 u32` (the CRC covers type and payload): `HEAD`
//! (64 bytes), `CONN`, one or more `FGRP` (`first:varint count:varint (len payload)*`),
//! optionally `SIDX`, `DEND` (empty, or the index's offset). Most fixtures here have no
//! index and no key frame after frame 0, and [`split`] shows each frame of a group as a
//! chunk of its own ([`FRAME`]) that [`join`] writes back as a one-frame `FGRP`.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};

use common::{animate, Motion, Rng};
use dynmesh::{
    decode, encode, inspect, Connectivity, DecodeError, DecodeOptions, Decoder, EncodeOptions,
    KeyframeInterval, Limits, Predictor, PredictorChoice, Quantisation, Sequence,
};

// ---------------------------------------------------------------------------------
// the largest allocation a thread makes (for the hostile headers: a bound on what the
// decoder allocates, where a bound on time would depend on the machine's load)

struct Counting;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|l| l.set(l.get().max(layout.size())));
        // SAFETY: the caller's contract is the system allocator's
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = LARGEST.try_with(|l| l.set(l.get().max(new_size)));
        // SAFETY: as above
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Runs `f` and returns its result and the largest single allocation it made on this
/// thread.
fn largest_allocation<T>(f: impl FnOnce() -> T) -> (T, usize) {
    LARGEST.with(|l| l.set(0));
    let r = f();
    (r, LARGEST.with(Cell::get))
}

// ---------------------------------------------------------------------------------
// stream surgery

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

#[test]
fn test_crc32_is_the_ieee_one() {
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

const PREFIX: usize = 10;

/// Not a chunk type of the format: how [`split`] shows one frame of a group.
const FRAME: [u8; 4] = *b"(fr)";

#[derive(Clone, Debug)]
struct Chunk {
    kind: [u8; 4],
    payload: Vec<u8>,
}

/// The indexes of the frames among `chunks` (as [`split`] gives them), in order.
fn frame_chunks(chunks: &[Chunk]) -> Vec<usize> {
    (0..chunks.len())
        .filter(|&i| chunks[i].kind == FRAME)
        .collect()
}

fn read_varint(p: &[u8], r: &mut usize) -> usize {
    let (mut v, mut shift) = (0usize, 0);
    loop {
        let b = p[*r];
        *r += 1;
        v |= usize::from(b & 0x7f) << shift;
        shift += 7;
        if b & 0x80 == 0 {
            return v;
        }
    }
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    loop {
        let b = (v & 0x7F) as u8;
        v >>= 7;
        if v == 0 {
            out.push(b);
            return;
        }
        out.push(b | 0x80);
    }
}

/// Splits a well-formed stream into its prefix (signature and version) and chunks as
/// they are.
fn split_raw(bytes: &[u8]) -> (Vec<u8>, Vec<Chunk>) {
    let mut chunks = Vec::new();
    let mut at = PREFIX;
    while at < bytes.len() {
        let kind: [u8; 4] = bytes[at..at + 4].try_into().unwrap();
        let len = u32::from_le_bytes(bytes[at + 4..at + 8].try_into().unwrap()) as usize;
        let payload = bytes[at + 8..at + 8 + len].to_vec();
        let crc = u32::from_le_bytes(bytes[at + 8 + len..at + 12 + len].try_into().unwrap());
        assert_eq!(crc, crc32(&[&kind[..], &payload].concat()), "fixture CRC");
        chunks.push(Chunk { kind, payload });
        at += 12 + len;
    }
    (bytes[..PREFIX].to_vec(), chunks)
}

/// [`split_raw`], with every `FGRP` chunk replaced by one [`FRAME`] per frame it holds
/// (its payload the frame's payload).
fn split(bytes: &[u8]) -> (Vec<u8>, Vec<Chunk>) {
    let (prefix, raw) = split_raw(bytes);
    let mut chunks = Vec::new();
    for c in raw {
        if &c.kind != b"FGRP" {
            chunks.push(c);
            continue;
        }
        let (_, _, frames) = group_frames(&c.payload);
        chunks.extend(frames.into_iter().map(|payload| Chunk {
            kind: FRAME,
            payload,
        }));
    }
    (prefix, chunks)
}

fn chunk_bytes(kind: [u8; 4], payload: &[u8]) -> Vec<u8> {
    let mut out = kind.to_vec();
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&crc32(&[&kind[..], payload].concat()).to_le_bytes());
    out
}

/// Reassembles a stream, with freshly computed CRCs; every [`FRAME`] becomes a
/// one-frame `FGRP` whose first frame is the number of frames before it.
fn join(prefix: &[u8], chunks: &[Chunk]) -> Vec<u8> {
    let mut out = prefix.to_vec();
    let mut frames = 0;
    for c in chunks {
        if c.kind == FRAME {
            let group = group_payload(frames, 1, std::slice::from_ref(&c.payload));
            out.extend_from_slice(&chunk_bytes(*b"FGRP", &group));
            frames += 1;
        } else {
            if &c.kind == b"FGRP" {
                let mut r = 0;
                let _ = read_varint(&c.payload, &mut r);
                frames += read_varint(&c.payload, &mut r);
            }
            out.extend_from_slice(&chunk_bytes(c.kind, &c.payload));
        }
    }
    out
}

/// `bytes` with the payload of chunk `index` (as [`split`] counts) changed by `f` (CRC
/// recomputed).
fn rewrite(bytes: &[u8], index: usize, f: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let (prefix, mut chunks) = split(bytes);
    f(&mut chunks[index].payload);
    join(&prefix, &chunks)
}

/// `bytes` with the payload of chunk `index` (as [`split_raw`] counts) changed by `f`
/// (CRC recomputed).
fn rewrite_raw(bytes: &[u8], index: usize, f: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let (prefix, mut chunks) = split_raw(bytes);
    f(&mut chunks[index].payload);
    join(&prefix, &chunks)
}

/// The payload of an `FGRP` chunk as (first frame, count, frame payloads).
fn group_frames(payload: &[u8]) -> (usize, usize, Vec<Vec<u8>>) {
    let mut r = 0;
    let first = read_varint(payload, &mut r);
    let count = read_varint(payload, &mut r);
    let mut frames = Vec::new();
    for _ in 0..count {
        let len = read_varint(payload, &mut r);
        frames.push(payload[r..r + len].to_vec());
        r += len;
    }
    assert_eq!(r, payload.len());
    (first, count, frames)
}

/// An `FGRP` payload holding `frames` from frame `first`, with `count` as its count.
fn group_payload(first: usize, count: usize, frames: &[Vec<u8>]) -> Vec<u8> {
    let mut out = Vec::new();
    varint(&mut out, first as u64);
    varint(&mut out, count as u64);
    for f in frames {
        varint(&mut out, f.len() as u64);
        out.extend_from_slice(f);
    }
    out
}

/// A named change to a chunk payload.
type Edit = Box<dyn Fn(&mut Vec<u8>)>;

const HEAD: usize = 0;
const CONN: usize = 1;

// HEAD offsets (spec section 3)
const H_CODING: usize = 16;
const H_FLAGS: usize = 17;
const H_CONN: usize = 18;
const H_RESIDUAL: usize = 19;
const H_SPATIAL: usize = 20;
const H_SET: usize = 22;
const H_WINDOW: usize = 24;
const H_KEYFRAMES: usize = 28;
const H_TIMING: usize = 32;
const H_FPS: usize = 40;
const H_STEP: usize = 44;
const H_ORIGIN: usize = 52;

/// `bytes` with its `CONN` chunk in the simple coding (`conn_coding = 0`, spec section
/// 4.1: what the encoder writes only where the compressed coder cannot), the same faces
/// in the same order: the same stream otherwise.
fn simple(bytes: &[u8]) -> Vec<u8> {
    let faces = decode(bytes, &DecodeOptions::default())
        .unwrap()
        .connectivity()
        .clone();
    let (prefix, mut chunks) = split_raw(bytes);
    chunks[HEAD].payload[H_CONN] = 0;
    chunks[CONN].payload = dynmesh::internals::simple::write(&faces);
    let out = join(&prefix, &chunks);
    assert_eq!(
        decode(&out, &DecodeOptions::default()).unwrap(),
        decode(bytes, &DecodeOptions::default()).unwrap()
    );
    out
}

// ---------------------------------------------------------------------------------
// fixtures

fn tetra_seq(frames: usize) -> Sequence {
    animate(&common::tetrahedron(), Motion::Rigid, frames, 3)
}

fn opts(q: Quantisation, p: PredictorChoice) -> EncodeOptions {
    EncodeOptions {
        quantisation: q,
        predictor: p,
        // these tests take streams apart at the byte level: the paper's residual
        // coding, the previous frame only, no key frame after frame 0, no index
        residual_coding: dynmesh::ResidualCoding::V1,
        reference_window: 1,
        spatial_predictor: Predictor::Parallelogram,
        keyframe_interval: KeyframeInterval::None,
        index: false,
        ..EncodeOptions::default()
    }
}

/// A small predictive stream: a tetrahedron, 3 frames, `Fixed(Angle)`, the simple
/// connectivity coding.
fn small_stream() -> Vec<u8> {
    simple(
        &encode(
            &tetra_seq(3),
            &opts(
                Quantisation::Bits(8),
                PredictorChoice::Fixed(Predictor::Angle),
            ),
        )
        .unwrap(),
    )
}

/// A small raw (lossless) stream.
fn small_raw_stream() -> Vec<u8> {
    simple(
        &encode(
            &tetra_seq(3),
            &opts(
                Quantisation::Lossless,
                PredictorChoice::Fixed(Predictor::Angle),
            ),
        )
        .unwrap(),
    )
}

/// A larger stream: a bumpy grid with awkward extra faces, 6 frames, auto.
fn larger_stream() -> Vec<u8> {
    let mut rng = Rng::new(77);
    let mut mesh = common::grid(8, 8, 0.1, &mut rng);
    let mut faces: Vec<Vec<u32>> = mesh.faces.faces().map(<[u32]>::to_vec).collect();
    faces.push(vec![0, 1, 9, 8]);
    faces.push(vec![3, 3, 4]);
    mesh.faces = Connectivity::from_polygons(&faces);
    let seq = animate(&mesh, Motion::Wobble, 6, 4);
    simple(
        &encode(
            &seq,
            &opts(
                Quantisation::Bits(12),
                PredictorChoice::Auto(Predictor::ALL.to_vec()),
            ),
        )
        .unwrap(),
    )
}

fn dopts() -> DecodeOptions {
    DecodeOptions::default()
}

/// Decodes without letting a panic escape; a panic fails the test with `what`.
fn try_decode(bytes: &[u8], what: &str) -> Result<Sequence, DecodeError> {
    match catch_unwind(|| decode(bytes, &dopts())) {
        Ok(r) => r,
        Err(_) => panic!("decode panicked: {what}"),
    }
}

/// Asserts that decoding `bytes` fails with a format error whose text holds `needle`.
fn expect_format_error(bytes: &[u8], what: &str, needle: &str) {
    match try_decode(bytes, what) {
        Err(DecodeError::Format { what: w, .. }) => assert!(w.contains(needle), "{what}: {w}"),
        other => panic!("{what}: {other:?}"),
    }
}

/// A 7 × 7 grid wobbling for 4 frames (from `seed`) coded at 12 bits with a fixed
/// `p`: the grid, its frames and the stream.
fn wobbling_grid_stream(seed: u64, p: Predictor) -> (common::Mesh, Sequence, Vec<u8>) {
    let mut rng = Rng::new(seed);
    let mesh = common::grid(7, 7, 0.05, &mut rng);
    let seq = animate(&mesh, Motion::Wobble, 4, 2);
    let stream = encode(
        &seq,
        &opts(Quantisation::Bits(12), PredictorChoice::Fixed(p)),
    )
    .unwrap();
    (mesh, seq, stream)
}

/// Streams every frame it can: the frames before the first error, and the error.
fn try_stream(bytes: &[u8], what: &str) -> (Vec<Vec<f32>>, Option<DecodeError>) {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let mut frames = Vec::new();
        let mut dec = match Decoder::new(bytes, &dopts()) {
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
    }));
    r.unwrap_or_else(|_| panic!("streaming decoder panicked: {what}"))
}

fn same_sequence(a: &Sequence, b: &Sequence) -> bool {
    a.vertex_count() == b.vertex_count()
        && a.connectivity() == b.connectivity()
        && a.timing() == b.timing()
        && a.positions().len() == b.positions().len()
        && a.positions()
            .iter()
            .zip(b.positions())
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

fn same_frame(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn assert_format_error(bytes: &[u8], what: &str) {
    match try_decode(bytes, what) {
        Err(DecodeError::Format { .. }) => {}
        other => panic!("{what}: expected a Format error, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------------
// signature and version

#[test]
fn decode_rejects_empty_input() {
    assert!(matches!(
        try_decode(&[], "empty"),
        Err(DecodeError::Truncated { .. })
    ));
    assert!(Decoder::new(&[], &dopts()).is_err());
    assert!(inspect(&[]).is_err());
}

#[test]
fn decode_rejects_bad_magic() {
    let good = small_stream();
    for i in 0..8 {
        let mut b = good.clone();
        b[i] ^= 0x20;
        assert_eq!(
            try_decode(&b, "magic").unwrap_err(),
            DecodeError::NotDynmesh
        );
        assert_eq!(inspect(&b).unwrap_err(), DecodeError::NotDynmesh);
    }
    assert_eq!(
        try_decode(b"PK\x03\x04 not a mesh at all", "zip").unwrap_err(),
        DecodeError::NotDynmesh
    );
    // a CR LF -> LF mangled transfer
    let mut mangled = good[..4].to_vec();
    mangled.extend_from_slice(&good[5..]);
    assert_eq!(
        try_decode(&mangled, "crlf").unwrap_err(),
        DecodeError::NotDynmesh
    );
}

#[test]
fn decode_rejects_truncated_signature() {
    let good = small_stream();
    for n in 1..8 {
        assert!(
            matches!(
                try_decode(&good[..n], "sig"),
                Err(DecodeError::Truncated { .. })
            ),
            "{n} bytes"
        );
    }
    // signature only, and signature plus half a version
    for n in [8, 9] {
        assert!(matches!(
            try_decode(&good[..n], "version"),
            Err(DecodeError::Truncated { .. })
        ));
    }
}

#[test]
fn decode_rejects_unsupported_versions() {
    let good = small_stream();
    assert_eq!(&good[8..10], &[0x00, 0x01]);
    // the pre-1.0 versions (0.1 to 0.11 and beyond), a later minor, other majors
    for v in [0u16, 1, 5, 11, 12, 0x0102, 0x01ff, 0x0200, 0x0201, u16::MAX] {
        let mut b = good.clone();
        b[8..10].copy_from_slice(&v.to_le_bytes());
        assert_eq!(
            try_decode(&b, "version").unwrap_err(),
            DecodeError::UnsupportedVersion {
                found: v,
                max: 0x0101
            },
            "version {v}"
        );
        assert!(Decoder::new(&b, &dopts()).is_err());
        // (inspect lists the chunks of any version, and says which it found)
        assert_eq!(inspect(&b).map(|r| r.0), Ok(v), "version {v}: inspect");
    }
}

// ---------------------------------------------------------------------------------
// truncation, bit flips, trailing data

/// Offset just past the end of each chunk.
fn chunk_ends(bytes: &[u8]) -> Vec<(String, usize)> {
    inspect(bytes)
        .unwrap()
        .1
        .into_iter()
        .map(|c| (c.kind, c.offset + c.bytes))
        .collect()
}

fn check_every_truncation(good: &[u8]) {
    let full = decode(good, &dopts()).unwrap();
    for cut in 0..good.len() {
        let bytes = &good[..cut];
        assert!(
            try_decode(bytes, &format!("cut {cut}")).is_err(),
            "cut {cut}"
        );
        let (frames, err) = try_stream(bytes, &format!("cut {cut}"));
        assert!(
            err.is_some(),
            "cut {cut}: streaming decoder did not report an error"
        );
        assert!(frames.len() <= full.frame_count());
        for (f, fr) in frames.iter().enumerate() {
            assert!(
                same_frame(fr, full.frame(f)),
                "cut {cut}: frame {f} differs"
            );
        }
    }
}

#[test]
fn decode_rejects_truncation_at_every_offset() {
    check_every_truncation(&small_stream());
    check_every_truncation(&small_raw_stream());
}

fn check_streaming_yields_complete_frames(good: &[u8]) {
    let chunks = inspect(good).unwrap().1;
    let conn_end = chunks[1].offset + chunks[1].bytes;
    for cut in conn_end..good.len() {
        // a group's frames come once the whole group is there
        let complete: usize = chunks
            .iter()
            .filter(|c| c.kind == "FGRP" && c.offset + c.bytes <= cut)
            .map(|c| c.frame_bytes.len())
            .sum();
        let (frames, err) = try_stream(&good[..cut], &format!("cut {cut}"));
        assert!(err.is_some(), "cut {cut}");
        assert_eq!(
            frames.len(),
            complete,
            "cut at byte {cut} of {}: {complete} frames are complete before it, the streaming decoder yielded {} and then {:?}",
            good.len(),
            frames.len(),
            err
        );
    }
}

#[test]
fn streaming_decoder_yields_complete_frames_before_a_cut() {
    check_streaming_yields_complete_frames(&small_raw_stream());
    check_streaming_yields_complete_frames(&small_stream());
    check_streaming_yields_complete_frames(&larger_stream());
    // and the same streams one frame a group
    for good in [small_raw_stream(), small_stream()] {
        let (prefix, chunks) = split(&good);
        check_streaming_yields_complete_frames(&join(&prefix, &chunks));
    }
}

fn check_flip(good: &[u8], original: &Sequence, bytes: &[u8], what: &str) {
    if let Ok(s) = try_decode(bytes, what) {
        assert!(
            same_sequence(&s, original),
            "{what}: decoded to different data"
        );
    }
    let (frames, _) = try_stream(bytes, what);
    for (f, fr) in frames.iter().enumerate() {
        assert!(f < original.frame_count(), "{what}: extra frame");
        assert!(
            same_frame(fr, original.frame(f)),
            "{what}: streamed frame {f} differs"
        );
    }
    let _ = good;
}

#[test]
fn decode_never_returns_different_data_after_any_single_bit_flip() {
    for good in [small_stream(), small_raw_stream()] {
        let original = decode(&good, &dopts()).unwrap();
        for byte in 0..good.len() {
            for bit in 0..8 {
                let mut b = good.clone();
                b[byte] ^= 1 << bit;
                let what = format!("flip byte {byte} bit {bit}");
                check_flip(&good, &original, &b, &what);
                // the version field has no checksum: a 1.0 stream that says 1.1 is a
                // valid 1.1 stream (check_flip saw the same data); every other flip
                // must be refused
                let says_1_1 = u16::from_le_bytes([b[8], b[9]]) == 0x0101;
                assert!(
                    says_1_1 || try_decode(&b, &what).is_err(),
                    "{what}: accepted"
                );
            }
        }
    }
}

#[test]
fn decode_survives_random_bit_flips_of_a_larger_stream() {
    let good = larger_stream();
    let original = decode(&good, &dopts()).unwrap();
    let mut rng = Rng::new(2024);
    for trial in 0..2000 {
        let mut b = good.clone();
        let flips = 1 + rng.below(4);
        let mut at = Vec::new();
        for _ in 0..flips {
            let i = rng.below(b.len() as u64 * 8);
            b[(i / 8) as usize] ^= 1 << (i % 8);
            at.push(i);
        }
        check_flip(&good, &original, &b, &format!("trial {trial}: bits {at:?}"));
    }
}

/// Issue 6's checksum test: 10,000 random single-bit flips of a large stream (about
/// 15 KB), each either an error or output identical to the original. Release builds
/// only (seconds there; minutes in debug).
#[test]
fn decode_detects_10000_random_single_bit_flips_of_a_large_stream() {
    if cfg!(debug_assertions) {
        eprintln!("skipped in a debug build: runs in `cargo test --release`");
        return;
    }
    let mut rng = Rng::new(10_000);
    let seq = animate(&common::grid(25, 25, 0.2, &mut rng), Motion::Wobble, 24, 9);
    let good = encode(
        &seq,
        &opts(
            Quantisation::Bits(12),
            PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        ),
    )
    .unwrap();
    assert!(good.len() > 10_000, "{} bytes", good.len());
    for trial in 0..10_000 {
        let mut b = good.clone();
        let i = rng.below(b.len() as u64 * 8);
        b[(i / 8) as usize] ^= 1 << (i % 8);
        // stronger than "an error or identical output": every byte is covered by a
        // checksum, the signature or the version, so every flip is an error
        let what = format!("trial {trial}: bit {i}");
        assert!(try_decode(&b, &what).is_err(), "{what}: accepted");
    }
}

#[test]
fn decode_rejects_trailing_bytes_after_dend() {
    let good = small_stream();
    for extra in [&[0u8][..], b"\n", &[0xFF; 16], &chunk_bytes(*b"DEND", &[])] {
        let mut b = good.clone();
        b.extend_from_slice(extra);
        assert_format_error(&b, "trailing bytes");
        let (frames, err) = try_stream(&b, "trailing");
        assert_eq!(frames.len(), 3);
        assert!(matches!(err, Some(DecodeError::Format { .. })), "{err:?}");
    }
}

#[test]
fn decode_rejects_dend_with_payload_and_missing_dend() {
    let good = small_stream();
    let (prefix, mut chunks) = split(&good);
    let n = chunks.len();
    chunks[n - 1].payload = vec![0];
    assert_format_error(&join(&prefix, &chunks), "DEND payload");
    chunks.pop();
    assert!(matches!(
        try_decode(&join(&prefix, &chunks), "no DEND"),
        Err(DecodeError::Truncated { .. })
    ));
}

#[test]
fn decode_rejects_chunks_out_of_order_or_unknown() {
    let good = small_stream();
    let (prefix, chunks) = split(&good);
    // swap HEAD and CONN
    let mut c = chunks.clone();
    c.swap(0, 1);
    assert!(try_decode(&join(&prefix, &c), "swap").is_err());
    // an unknown chunk between frames
    let mut c = chunks.clone();
    c.insert(
        3,
        Chunk {
            kind: *b"XTRA",
            payload: vec![1, 2, 3],
        },
    );
    assert_format_error(&join(&prefix, &c), "unknown chunk");
    // an ancillary chunk (lowercase first letter) anywhere after HEAD is skipped
    let original = try_decode(&good, "good").unwrap();
    for at in [1, 2, 3, chunks.len() - 1] {
        let mut c = chunks.clone();
        c.insert(
            at,
            Chunk {
                kind: *b"xtRA",
                payload: vec![1, 2, 3],
            },
        );
        let b = join(&prefix, &c);
        assert!(
            same_sequence(&try_decode(&b, "ancillary").unwrap(), &original),
            "ancillary chunk at {at}"
        );
        let (frames, err) = try_stream(&b, "ancillary");
        assert!(err.is_none() && frames.len() == 3, "{err:?}");
    }
    // (but not a big one: at most 2^20 bytes)
    let mut c = chunks.clone();
    c.insert(
        2,
        Chunk {
            kind: *b"xtRA",
            payload: vec![0; (1 << 20) + 1],
        },
    );
    assert!(try_decode(&join(&prefix, &c), "big ancillary").is_err());
    // nor before HEAD
    let mut c = chunks.clone();
    c.insert(
        0,
        Chunk {
            kind: *b"xtRA",
            payload: vec![1],
        },
    );
    assert!(try_decode(&join(&prefix, &c), "ancillary first").is_err());
    // a frame missing (frame_count says 3)
    let mut c = chunks.clone();
    c.remove(3);
    assert_format_error(&join(&prefix, &c), "missing frame");
    // a frame too many
    let mut c = chunks;
    c.insert(3, c[3].clone());
    assert_format_error(&join(&prefix, &c), "extra frame");
}

#[test]
fn decode_rejects_chunk_length_beyond_the_stream() {
    let mut b = small_stream();
    // HEAD's length field
    b[14..18].copy_from_slice(&u32::MAX.to_le_bytes());
    // refused from the length field alone: more than a HEAD can be, or than is left
    assert!(matches!(
        try_decode(&b, "len"),
        Err(DecodeError::Truncated { .. } | DecodeError::Format { .. })
    ));
    assert!(inspect(&b).is_err());
}

// ---------------------------------------------------------------------------------
// hostile headers

fn set_u32(p: &mut [u8], at: usize, v: u32) {
    p[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// A hand-made predictive stream whose HEAD claims `vertices` vertices and one frame,
/// with no faces: an empty CONN (simple coding), one FGRP holding one frame of four
/// bytes (predictor id and three Rice parameters, no range-coded data) and DEND; 129
/// bytes.
fn tiny_stream_claiming(vertices: u32) -> Vec<u8> {
    let mut head = vec![0u8; 64];
    set_u32(&mut head, 0, vertices);
    set_u32(&mut head, 4, 1);
    head[H_CODING] = 1; // predictive
    head[H_CONN] = 0; // simple
    head[H_RESIDUAL] = 0; // the paper's order-0 coding
    head[H_SPATIAL] = Predictor::Parallelogram.id();
    head[H_SET..H_SET + 2].copy_from_slice(&(1u16 << Predictor::Mvavg.id()).to_le_bytes());
    head[H_WINDOW..H_WINDOW + 2].copy_from_slice(&1u16.to_le_bytes());
    head[H_STEP..H_STEP + 8].copy_from_slice(&0.01f64.to_le_bytes());
    let mut out = encode_prefix();
    out.extend_from_slice(&chunk_bytes(*b"HEAD", &head));
    out.extend_from_slice(&chunk_bytes(*b"CONN", &[]));
    let frame = vec![Predictor::Parallelogram.id(), 0, 0, 0];
    out.extend_from_slice(&chunk_bytes(
        *b"FGRP",
        &group_payload(0, 1, std::slice::from_ref(&frame)),
    ));
    out.extend_from_slice(&chunk_bytes(*b"DEND", &[]));
    assert_eq!(out.len(), 129);
    out
}

fn encode_prefix() -> Vec<u8> {
    small_stream()[..PREFIX].to_vec()
}

#[test]
fn decode_refuses_huge_vertex_count_quickly() {
    // signature, version, HEAD, an empty CONN and the first bytes of an FGRP
    let mut b = tiny_stream_claiming(u32::MAX);
    b.truncate(100);
    let ((r, streaming), largest) = largest_allocation(|| {
        (
            try_decode(&b, "2^32-1 vertices"),
            Decoder::new(&b, &dopts()).map(|_| ()),
        )
    });
    assert!(
        matches!(
            r,
            Err(DecodeError::LimitExceeded {
                what: "vertex_count",
                ..
            })
        ),
        "{r:?}"
    );
    assert!(matches!(streaming, Err(DecodeError::LimitExceeded { .. })));
    // nothing of that size was allocated (a frame would be 48 GiB): the largest
    // allocation is bounded by the bytes given, not by the header's counts
    assert!(largest < 1 << 16, "an allocation of {largest} bytes");
    // and the same with the whole stream and a vertex count within the limits
    let b = tiny_stream_claiming(1 << 24);
    let (r, largest) = largest_allocation(|| try_decode(&b, "2^24 vertices"));
    assert!(r.is_err());
    assert!(largest < 1 << 16, "an allocation of {largest} bytes");
}

#[test]
fn decode_of_a_tiny_stream_claiming_many_vertices_fails_cleanly() {
    // 2^16 vertices and one 16-byte frame: within the limits, but the residual data
    // runs out; must be an error, not a panic or a success
    let b = tiny_stream_claiming(1 << 16);
    assert!(try_decode(&b, "2^16 vertices").is_err());
    let (frames, err) = try_stream(&b, "2^16 vertices");
    assert!(frames.is_empty() && err.is_some());
}

#[test]
fn decode_rejects_frame_count_beyond_what_the_bytes_hold() {
    let good = small_stream();
    for frames in [4u32, 1000, 1 << 20, u32::MAX] {
        let b = rewrite(&good, HEAD, |p| set_u32(p, 4, frames));
        let r = try_decode(&b, "frame_count");
        assert!(r.is_err(), "frame_count {frames}: {r:?}");
        if frames >= 1000 {
            // refused before the output is allocated
            assert!(
                matches!(
                    r,
                    Err(DecodeError::Truncated { .. } | DecodeError::LimitExceeded { .. })
                ),
                "frame_count {frames}: {r:?}"
            );
        }
    }
    // fewer frames than stored: a group of 3 frames where 2 remain, or a group where
    // DEND belongs
    let b = rewrite(&good, HEAD, |p| set_u32(p, 4, 2));
    assert_format_error(&b, "frame_count 2");
    let b = rewrite_raw(&good, HEAD, |p| set_u32(p, 4, 2));
    expect_format_error(&b, "frame_count 2, one group", "where 2 remain");
}

#[test]
fn decode_rejects_head_fields_with_valid_crc() {
    let good = small_stream();
    assert!(try_decode(&good, "fixture").is_ok());
    let cases: Vec<(&str, Edit)> = vec![
        ("vertex_count 0", Box::new(|p| set_u32(p, 0, 0))),
        ("frame_count 0", Box::new(|p| set_u32(p, 4, 0))),
        ("coding 2", Box::new(|p| p[H_CODING] = 2)),
        ("coding 255", Box::new(|p| p[H_CODING] = 255)),
        ("unknown flag", Box::new(|p| p[H_FLAGS] = 2)),
        ("flag bit 7", Box::new(|p| p[H_FLAGS] = 0x80)),
        ("conn_coding 2", Box::new(|p| p[H_CONN] = 2)),
        ("conn_coding 255", Box::new(|p| p[H_CONN] = 255)),
        ("residual_coding 2", Box::new(|p| p[H_RESIDUAL] = 2)),
        ("residual_coding 4", Box::new(|p| p[H_RESIDUAL] = 4)),
        ("spatial predictor 0", Box::new(|p| p[H_SPATIAL] = 0)),
        ("spatial predictor elp", Box::new(|p| p[H_SPATIAL] = 3)),
        ("spatial predictor 9", Box::new(|p| p[H_SPATIAL] = 9)),
        ("spatial predictor 11", Box::new(|p| p[H_SPATIAL] = 11)),
        ("reserved byte 21", Box::new(|p| p[21] = 1)),
        (
            "predictor set 0",
            Box::new(|p| p[H_SET..H_SET + 2].copy_from_slice(&[0, 0])),
        ),
        ("predictor set bit 0", Box::new(|p| p[H_SET] |= 1)),
        (
            "predictor set bit 6 (blend)",
            Box::new(|p| p[H_SET] |= 1 << 6),
        ),
        (
            "predictor set bit 8 (mvrot)",
            Box::new(|p| p[H_SET + 1] |= 1),
        ),
        ("predictor set bit 11", Box::new(|p| p[H_SET + 1] |= 1 << 3)),
        ("predictor set bit 15", Box::new(|p| p[H_SET + 1] |= 0x80)),
        (
            "reference window 0",
            Box::new(|p| p[H_WINDOW..H_WINDOW + 2].copy_from_slice(&0u16.to_le_bytes())),
        ),
        (
            "reference window 257",
            Box::new(|p| p[H_WINDOW..H_WINDOW + 2].copy_from_slice(&257u16.to_le_bytes())),
        ),
        ("reserved byte 26", Box::new(|p| p[26] = 1)),
        ("reserved byte 27", Box::new(|p| p[27] = 0x80)),
        (
            "step NaN",
            Box::new(|p| p[H_STEP..H_STEP + 8].copy_from_slice(&f64::NAN.to_le_bytes())),
        ),
        (
            "step 0",
            Box::new(|p| p[H_STEP..H_STEP + 8].copy_from_slice(&0.0f64.to_le_bytes())),
        ),
        (
            "step negative",
            Box::new(|p| p[H_STEP..H_STEP + 8].copy_from_slice(&(-0.01f64).to_le_bytes())),
        ),
        (
            "step infinite",
            Box::new(|p| p[H_STEP..H_STEP + 8].copy_from_slice(&f64::INFINITY.to_le_bytes())),
        ),
        (
            "origin NaN",
            Box::new(|p| p[H_ORIGIN + 4..H_ORIGIN + 8].copy_from_slice(&f32::NAN.to_le_bytes())),
        ),
        (
            "timing NaN",
            Box::new(|p| {
                p[H_FLAGS] = 1;
                p[H_TIMING..H_TIMING + 4].copy_from_slice(&f32::NAN.to_le_bytes());
            }),
        ),
        (
            "frame rate negative",
            Box::new(|p| p[H_FPS..H_FPS + 4].copy_from_slice(&(-24.0f32).to_le_bytes())),
        ),
        (
            "frame rate NaN",
            Box::new(|p| p[H_FPS..H_FPS + 4].copy_from_slice(&f32::NAN.to_le_bytes())),
        ),
        (
            "frame rate infinite",
            Box::new(|p| p[H_FPS..H_FPS + 4].copy_from_slice(&f32::INFINITY.to_le_bytes())),
        ),
        ("HEAD one byte short", Box::new(|p| p.truncate(63))),
        ("HEAD one byte long", Box::new(|p| p.push(0))),
        ("HEAD of 52 bytes (pre-1.0)", Box::new(|p| p.truncate(52))),
        ("HEAD empty", Box::new(|p| p.clear())),
    ];
    for (what, f) in &cases {
        let b = rewrite(&good, HEAD, f);
        assert_format_error(&b, what);
        assert!(Decoder::new(&b, &dopts()).is_err(), "{what}");
    }
    // a key-frame interval that makes frame 1 (an angle frame, inside the group) a key
    // frame, and one beyond the frames
    let b = rewrite_raw(&good, HEAD, |p| set_u32(p, H_KEYFRAMES, 1));
    assert_format_error(&b, "keyframe_interval 1");
    let b = rewrite_raw(&good, HEAD, |p| set_u32(p, H_KEYFRAMES, 1000));
    assert!(same_sequence(
        &try_decode(&b, "keyframe_interval 1000").unwrap(),
        &try_decode(&good, "good").unwrap()
    ));
    // a known frame rate decodes, and comes out
    let b = rewrite(&good, HEAD, |p| {
        p[H_FPS..H_FPS + 4].copy_from_slice(&24.0f32.to_le_bytes())
    });
    assert_eq!(try_decode(&b, "24 fps").unwrap().frame_rate(), Some(24.0));
}

#[test]
fn decode_rejects_prediction_fields_in_a_raw_header() {
    let good = small_raw_stream();
    assert!(try_decode(&good, "fixture").is_ok());
    let cases: Vec<(&str, Edit)> = vec![
        ("spatial id", Box::new(|p| p[H_SPATIAL] = 1)),
        ("predictor set", Box::new(|p| p[H_SET] = 1 << 5)),
        ("residual coding 1", Box::new(|p| p[H_RESIDUAL] = 1)),
        ("window 2", Box::new(|p| p[H_WINDOW] = 2)),
        ("window 0", Box::new(|p| p[H_WINDOW] = 0)),
        (
            "step",
            Box::new(|p| p[H_STEP..H_STEP + 8].copy_from_slice(&0.5f64.to_le_bytes())),
        ),
    ];
    for (what, f) in &cases {
        assert_format_error(&rewrite(&good, HEAD, f), what);
    }
}

#[test]
fn decode_rejects_non_finite_raw_coordinates() {
    let good = small_raw_stream();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let b = rewrite(&good, 3, |p| p[4..8].copy_from_slice(&bad.to_le_bytes()));
        assert_format_error(&b, "raw NaN");
        let (frames, err) = try_stream(&b, "raw NaN");
        assert_eq!(frames.len(), 1, "frame 0 is fine");
        assert!(err.is_some());
    }
    // a raw frame of the wrong size
    for (what, b) in [
        ("raw short", rewrite(&good, 2, |p| p.truncate(p.len() - 1))),
        ("raw long", rewrite(&good, 2, |p| p.extend([0; 4]))),
    ] {
        let r = try_decode(&b, what);
        assert!(
            matches!(
                r,
                Err(DecodeError::Format { .. } | DecodeError::Truncated { .. })
            ),
            "{what}: {r:?}"
        );
    }
}

#[test]
fn decode_rejects_a_step_that_overflows_to_infinity() {
    // a valid CRC over a step of f64::MAX: the first non-zero residual overflows
    let good = small_stream();
    let b = rewrite(&good, HEAD, |p| {
        p[H_STEP..H_STEP + 8].copy_from_slice(&f64::MAX.to_le_bytes())
    });
    assert!(try_decode(&b, "huge step").is_err());
    let b = rewrite(&good, HEAD, |p| {
        p[H_ORIGIN..H_ORIGIN + 4].copy_from_slice(&f32::MAX.to_le_bytes())
    });
    // an origin at f32::MAX plus residuals is beyond f32 (or decodes: no panic)
    let _ = try_decode(&b, "origin max");
}

// ---------------------------------------------------------------------------------
// CONN and frames with valid CRCs

/// The CONN payload of `faces`: `varint(size - 3)` per face, then every corner as
/// `varint(zigzag(index - previous))`, previous starting at 0. Indices are `i64` so
/// that negative ones can be written.
fn conn_payload(faces: &[Vec<i64>]) -> Vec<u8> {
    let mut out = Vec::new();
    for f in faces {
        varint(&mut out, f.len() as u64 - 3);
    }
    let mut prev = 0i64;
    for f in faces {
        for &i in f {
            let d = i - prev;
            varint(&mut out, ((d << 1) ^ (d >> 63)) as u64);
            prev = i;
        }
    }
    out
}

#[test]
fn test_conn_writer_matches_the_encoder() {
    let good = small_stream();
    let (_, chunks) = split(&good);
    let faces: Vec<Vec<i64>> = common::tetrahedron()
        .faces
        .faces()
        .map(|f| f.iter().map(|&i| i64::from(i)).collect())
        .collect();
    assert_eq!(chunks[CONN].payload, conn_payload(&faces));
}

#[test]
fn decode_rejects_conn_with_out_of_range_indices() {
    let good = small_stream();
    for (what, faces) in [
        (
            "index = vertex_count",
            vec![
                vec![0i64, 1, 2],
                vec![0, 3, 1],
                vec![1, 3, 2],
                vec![2, 4, 0],
            ],
        ),
        (
            "index u32::MAX",
            vec![
                vec![0, 1, 2],
                vec![0, 3, 1],
                vec![1, 3, 2],
                vec![2, 3, 0xFFFF_FFFF],
            ],
        ),
        (
            "negative index",
            vec![vec![0, 1, 2], vec![0, 3, 1], vec![1, 3, 2], vec![2, -1, 0]],
        ),
    ] {
        let b = rewrite(&good, CONN, |p| *p = conn_payload(&faces));
        assert_format_error(&b, what);
    }
}

#[test]
fn decode_rejects_conn_inconsistent_with_head() {
    let good = small_stream();
    let tetra = vec![
        vec![0i64, 1, 2],
        vec![0, 3, 1],
        vec![1, 3, 2],
        vec![2, 3, 0],
    ];
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("trailing byte", {
            let mut p = conn_payload(&tetra);
            p.push(0);
            p
        }),
        ("a quad: too many corners", {
            let mut f = tetra.clone();
            f[3].push(1);
            conn_payload(&f)
        }),
        ("three faces", conn_payload(&tetra[..3])),
        ("empty", vec![]),
        ("overlong varint", {
            let mut p = conn_payload(&tetra);
            p[0] = 0x80;
            p.splice(1..1, [0x80u8; 10]);
            p
        }),
        ("face size varint 2^64-1", {
            let mut p = vec![0xFF; 9];
            p.push(0x01);
            p.extend_from_slice(&conn_payload(&tetra)[1..]);
            p
        }),
    ];
    for (what, payload) in cases {
        let b = rewrite(&good, CONN, |p| *p = payload);
        let r = try_decode(&b, what);
        assert!(
            matches!(
                r,
                Err(DecodeError::Format { .. } | DecodeError::Truncated { .. })
            ),
            "{what}: {r:?}"
        );
    }
}

#[test]
fn decode_rejects_frame_naming_a_predictor_outside_the_header_set() {
    let good = small_stream(); // set {angle}, spatial parallelogram
    for (frame, id) in [
        (1usize, Predictor::Mvavg.id()),
        (1, Predictor::Elp.id()),
        (1, Predictor::Average.id()),
        (1, 0),
        (1, 6),
        (1, 8),
        (1, 11),
        (1, 255),
        (0, Predictor::Angle.id()),
        (0, Predictor::Average.id()),
        (0, 0),
        (2, Predictor::Parallelogram.id()),
    ] {
        let b = rewrite(&good, 2 + frame, |p| p[0] = id);
        let what = format!("frame {frame} predictor id {id}");
        assert_format_error(&b, &what);
        let (frames, err) = try_stream(&b, &what);
        assert_eq!(frames.len(), frame, "{what}");
        assert!(matches!(err, Some(DecodeError::Format { .. })), "{what}");
    }
}

#[test]
fn decode_rejects_bad_frame_payloads() {
    let good = small_stream();
    let cases: Vec<(&str, Edit)> = vec![
        ("empty", Box::new(|p| p.clear())),
        ("id only", Box::new(|p| p.truncate(1))),
        ("no range data", Box::new(|p| p.truncate(4))),
        ("rice parameter 200", Box::new(|p| p[1] = 200)),
        ("trailing garbage", Box::new(|p| p.extend([0x55; 8]))),
    ];
    for (what, f) in &cases {
        let b = rewrite(&good, 3, f);
        let r = try_decode(&b, what);
        assert!(r.is_err(), "{what}: {r:?}");
        let (frames, err) = try_stream(&b, what);
        assert_eq!(frames.len(), 1, "{what}: frame 0 is intact");
        assert!(err.is_some(), "{what}");
    }
}

#[test]
fn decode_survives_random_payloads_with_valid_crcs() {
    // what the checksum cannot catch: random CONN and FRAM payloads, correctly framed
    let good = larger_stream();
    let (prefix, chunks) = split(&good);
    let mut rng = Rng::new(31337);
    for trial in 0..600 {
        let mut c = chunks.clone();
        let target = 1 + rng.below(c.len() as u64 - 2) as usize;
        let len = match rng.below(3) {
            0 => c[target].payload.len(),
            1 => rng.below(16) as usize,
            _ => rng.below(2 * c[target].payload.len() as u64 + 1) as usize,
        };
        let keep = rng.below(len as u64 + 1) as usize;
        let mut p: Vec<u8> = c[target].payload.iter().copied().take(keep).collect();
        while p.len() < len {
            p.push(rng.next_u64() as u8);
        }
        c[target].payload = p;
        let b = join(&prefix, &c);
        let what = format!("trial {trial}: chunk {target}");
        // anything may come out, but no panic and the streaming decoder agrees
        let one = try_decode(&b, &what);
        let (frames, err) = try_stream(&b, &what);
        match one {
            Ok(s) => {
                assert!(err.is_none(), "{what}: decode ok, streaming {err:?}");
                assert_eq!(frames.len(), s.frame_count());
                for (f, fr) in frames.iter().enumerate() {
                    assert!(same_frame(fr, s.frame(f)), "{what}");
                }
            }
            Err(_) => assert!(err.is_some(), "{what}: decode failed, streaming succeeded"),
        }
    }
}

#[test]
fn decode_rejects_random_garbage_after_a_valid_head() {
    let good = small_stream();
    let head_end = chunk_ends(&good)[0].1;
    let mut rng = Rng::new(99);
    for trial in 0..500 {
        let mut b = good[..head_end].to_vec();
        let n = rng.below(300) as usize;
        b.extend((0..n).map(|_| rng.next_u64() as u8));
        assert!(
            try_decode(&b, &format!("garbage {trial}")).is_err(),
            "garbage trial {trial} decoded"
        );
        let _ = try_stream(&b, &format!("garbage {trial}"));
        let _ = catch_unwind(|| inspect(&b)).expect("inspect panicked");
    }
}

// ---------------------------------------------------------------------------------
// limits and API misuse

#[test]
fn decode_refuses_streams_over_the_limits() {
    let good = larger_stream();
    let h = Decoder::new(&good, &dopts()).unwrap().header().clone();
    let base = Limits::default();
    let cases = [
        (
            "vertex_count",
            Limits {
                max_vertices: u64::from(h.vertex_count) - 1,
                ..base
            },
        ),
        (
            "frame_count",
            Limits {
                max_frames: u64::from(h.frame_count) - 1,
                ..base
            },
        ),
        (
            "face_count",
            Limits {
                max_faces: u64::from(h.face_count) - 1,
                ..base
            },
        ),
        (
            "corner_count",
            Limits {
                max_corners: u64::from(h.corner_count) - 1,
                ..base
            },
        ),
        (
            "decoded bytes",
            Limits {
                max_output_bytes: u64::from(h.vertex_count) * u64::from(h.frame_count) * 12 - 1,
                ..base
            },
        ),
    ];
    for (what, limits) in cases {
        let o = DecodeOptions {
            limits,
            ..DecodeOptions::default()
        };
        match decode(&good, &o) {
            Err(DecodeError::LimitExceeded { what: w, .. }) => assert_eq!(w, what),
            other => panic!("{what}: {other:?}"),
        }
    }
    // exactly at the limits is fine
    let exact = Limits {
        max_vertices: h.vertex_count.into(),
        max_frames: h.frame_count.into(),
        max_faces: h.face_count.into(),
        max_corners: h.corner_count.into(),
        max_output_bytes: u64::from(h.vertex_count) * u64::from(h.frame_count) * 12,
        max_reference_bytes: 0,
    };
    assert!(decode(
        &good,
        &DecodeOptions {
            limits: exact,
            ..DecodeOptions::default()
        }
    )
    .is_ok());
    // and a small-mesh server setting refuses it in the streaming decoder too
    let small = DecodeOptions {
        limits: Limits {
            max_vertices: 16,
            ..base
        },
        ..DecodeOptions::default()
    };
    assert!(matches!(
        Decoder::new(&good, &small),
        Err(DecodeError::LimitExceeded { .. })
    ));
}

#[test]
fn next_frame_into_rejects_a_wrong_buffer_size() {
    let good = small_stream();
    let mut dec = Decoder::new(&good, &dopts()).unwrap();
    for n in [0usize, dec.frame_len() - 1, dec.frame_len() + 1] {
        let mut buf = vec![0.0f32; n];
        assert!(matches!(
            dec.next_frame_into(&mut buf),
            Err(DecodeError::Usage(_))
        ));
    }
    // and the decoder still works afterwards
    let mut buf = vec![0.0f32; dec.frame_len()];
    assert!(dec.next_frame_into(&mut buf).unwrap());
}

/// A rANS-coded stream (`residual_coding` 1, spec/residuals.md section 2) like
/// [`larger_stream`].
fn rans_stream() -> Vec<u8> {
    let mut rng = Rng::new(78);
    let mesh = common::grid(8, 8, 0.1, &mut rng);
    let seq = animate(&mesh, Motion::Wobble, 6, 4);
    let options = EncodeOptions {
        quantisation: Quantisation::Bits(12),
        residual_coding: dynmesh::ResidualCoding::RansTemporal,
        // frame 0 has no wobble, so the others are nearer to it than to each other: the
        // default would reach back to it
        reference_window: 1,
        predictor: PredictorChoice::Auto(vec![Predictor::Angle, Predictor::Mvavg]),
        spatial_predictor: Predictor::Parallelogram,
        keyframe_interval: KeyframeInterval::None,
        index: false,
        ..EncodeOptions::default()
    };
    encode(&seq, &options).unwrap()
}

#[test]
fn decode_rejects_corrupt_rans_frames_with_valid_crcs() {
    // the checksum cannot catch these. Every length change is refused (the rANS reads
    // past the end or leaves words unread); flipped bits only partly: a change in the
    // low bits of a word stays an additive change of the state's low bits and is
    // absorbed by the next raw sign bits (about half the flips, measured), so those
    // decode to other signs. What must hold: no panic, and the streaming decoder agrees.
    let good = rans_stream();
    assert_eq!(u16::from_le_bytes([good[8], good[9]]), 0x0100);
    let original = decode(&good, &dopts()).unwrap();
    let (prefix, chunks) = split(&good);
    let frames = frame_chunks(&chunks);
    let mut rng = Rng::new(4242);
    let (mut refused, mut flips, mut flips_refused) = (0, 0, 0);
    let trials = 1500;
    for trial in 0..trials {
        let mut c = chunks.clone();
        let target = frames[rng.below(frames.len() as u64) as usize];
        let p = &mut c[target].payload;
        let flip = rng.below(2) == 0;
        match rng.below(2) {
            // one flipped bit past the predictor id
            _ if flip => {
                let i = 8 + rng.below((p.len() as u64 - 1) * 8);
                p[(i / 8) as usize] ^= 1 << (i % 8);
            }
            // shortened, or lengthened by one word or one byte
            0 => {
                let keep = rng.below(p.len() as u64) as usize;
                p.truncate(keep);
            }
            _ => p.extend_from_slice(if rng.below(2) == 0 { &[0, 0] } else { &[7] }),
        }
        let b = join(&prefix, &c);
        let what = format!("trial {trial}: chunk {target}");
        let one = try_decode(&b, &what);
        flips += usize::from(flip);
        match &one {
            Err(_) => {
                refused += 1;
                flips_refused += usize::from(flip);
            }
            Ok(_) => assert!(flip, "{what}: a length change was accepted"),
        }
        let (streamed, err) = try_stream(&b, &what);
        assert_eq!(err.is_some(), one.is_err(), "{what}: streaming disagrees");
        if let Ok(s) = one {
            assert_eq!(streamed.len(), s.frame_count(), "{what}");
        }
    }
    let _ = original;
    eprintln!("{refused} of {trials} refused; {flips_refused} of {flips} bit flips");
    // measured: 394 of 732
    assert!(
        flips_refused * 10 >= flips * 4,
        "{flips_refused} of {flips} flips refused"
    );
}

// ---------------------------------------------------------------------------------
// long-term references

/// A grid bending with period 3 while it drifts, 10 frames, `Fixed(Mvavg)`: frames 3..
/// predict from three frames back.
fn reference_stream() -> Vec<u8> {
    let mut rng = Rng::new(81);
    let mesh = common::grid(8, 8, 0.05, &mut rng);
    let frames: Vec<Vec<f32>> = (0..10)
        .map(|f| {
            let bend = [0.0f32, 0.3, -0.2][f % 3];
            mesh.rest
                .chunks_exact(3)
                .flat_map(|p| [p[0] + 0.05 * f as f32, p[1], p[2] + bend * p[0] * p[1]])
                .collect()
        })
        .collect();
    let seq = Sequence::from_frames(mesh.faces.clone(), &frames).unwrap();
    let options = EncodeOptions {
        predictor: PredictorChoice::Fixed(Predictor::Mvavg),
        spatial_predictor: Predictor::Parallelogram,
        keyframe_interval: KeyframeInterval::None,
        index: false,
        ..EncodeOptions::default()
    };
    encode(&seq, &options).unwrap()
}

#[test]
fn decode_rejects_bad_long_term_references() {
    let good = reference_stream();
    let original = decode(&good, &dopts()).unwrap();
    let (prefix, chunks) = split(&good);
    // HEAD: the window at offset 24
    let head = &chunks[HEAD].payload;
    assert_eq!(head.len(), 64);
    let window = u16::from_le_bytes([head[H_WINDOW], head[H_WINDOW + 1]]);
    assert!(window >= 3, "window {window}");
    let frames = frame_chunks(&chunks);
    let long: Vec<usize> = frames
        .iter()
        .copied()
        .filter(|&i| chunks[i].payload[0] & 0x80 != 0)
        .collect();
    assert!(!long.is_empty(), "no frame uses an older reference");
    let refused = |b: &[u8], what: &str, needle: &str| {
        match try_decode(b, what) {
            Err(DecodeError::Format { what: w, .. }) => {
                assert!(w.contains(needle), "{what}: {w}")
            }
            other => panic!("{what}: {other:?}"),
        }
        let (_, streamed) = try_stream(b, what);
        assert!(
            streamed.is_some(),
            "{what}: the streaming decoder accepted it"
        );
    };
    for (k, &i) in frames.iter().enumerate() {
        let reach = k.min(usize::from(window));
        // a reference beyond the frames decoded or the window
        for distance in [reach + 1, usize::from(window) + 1, 257] {
            if distance < 2 {
                continue;
            }
            let mut c = chunks.clone();
            let p = &mut c[i].payload;
            if p[0] & 0x80 == 0 {
                p[0] |= 0x80;
                p.insert(1, (distance - 2) as u8);
            } else {
                p[1] = (distance - 2) as u8;
            }
            refused(
                &join(&prefix, &c),
                &format!("frame {k} distance {distance}"),
                "frames back",
            );
        }
        // cut right after the id of a frame that names a reference
        if long.contains(&i) {
            let mut c = chunks.clone();
            c[i].payload.truncate(1);
            assert!(
                matches!(
                    try_decode(&join(&prefix, &c), "cut"),
                    Err(DecodeError::Truncated { .. })
                ),
                "frame {k} cut after its id"
            );
            // another valid reference decodes (to other positions) or is refused
            let mut c = chunks.clone();
            c[i].payload[1] = (c[i].payload[1] + 1) % (reach as u8 - 1);
            let b = join(&prefix, &c);
            let one = try_decode(&b, "other reference");
            let (_, err) = try_stream(&b, "other reference");
            assert_eq!(err.is_some(), one.is_err(), "streaming disagrees");
        }
    }
    // window 0 and 257 are not windows
    for w in [0u16, 257, u16::MAX] {
        let b = rewrite(&good, HEAD, |p| {
            p[H_WINDOW..H_WINDOW + 2].copy_from_slice(&w.to_le_bytes())
        });
        refused(&b, &format!("window {w}"), "reference_window");
    }
    // with window 1, a reference frame's id (bit 7 set) names no predictor
    let b = rewrite(&good, HEAD, |p| {
        p[H_WINDOW..H_WINDOW + 2].copy_from_slice(&1u16.to_le_bytes())
    });
    refused(&b, "window 1", "predictor");
    // a reference may not reach back past the segment's key frame: key frames every 4
    // frames make frames 4 and 8 key frames, and frame 5 may look back only 1 frame
    let b = rewrite(&good, HEAD, |p| set_u32(p, H_KEYFRAMES, 4));
    assert!(try_decode(&b, "key frames every 4").is_err());
    // the kept frames count against the limit
    let h = Decoder::new(&good, &dopts()).unwrap().header().clone();
    let kept = (u64::from(h.reference_window) - 1) * u64::from(h.vertex_count) * 24;
    let limited = |max: u64| DecodeOptions {
        limits: Limits {
            max_reference_bytes: max,
            ..Limits::default()
        },
        ..DecodeOptions::default()
    };
    match decode(&good, &limited(kept - 1)) {
        Err(DecodeError::LimitExceeded { what, .. }) => {
            assert_eq!(what, "bytes of kept reference frames")
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        Decoder::new(&good, &limited(kept - 1)),
        Err(DecodeError::LimitExceeded { .. })
    ));
    assert_eq!(decode(&good, &limited(kept)).unwrap(), original);
    assert_eq!(decode(&good, &dopts()).unwrap(), original);
}

// ---------------------------------------------------------------------------------
// predictor ids: the removed 6 (blend) and 8 (mvrot), mvrot-fast, multi-parallelogram,
// mvavg2

#[test]
fn decode_rejects_removed_and_misplaced_rotation_predictors() {
    let (_, _, good) = wobbling_grid_stream(85, Predictor::MvrotFast);
    let original = decode(&good, &dopts()).unwrap();
    let (prefix, chunks) = split(&good);
    // predictor_set: bit 9 only
    let head = &chunks[HEAD].payload;
    assert_eq!(
        u16::from_le_bytes([head[H_SET], head[H_SET + 1]]),
        1 << 9,
        "mvrot-fast alone"
    );
    let frames = frame_chunks(&chunks);
    let ids: Vec<u8> = frames.iter().map(|&i| chunks[i].payload[0]).collect();
    assert_eq!(ids, [1, 9, 9, 9], "parallelogram, then mvrot-fast");
    // a frame naming the removed mvrot or blend, or mvavg outside the set
    for id in [8u8, 6, 4] {
        let mut c = chunks.clone();
        c[frames[1]].payload[0] = id;
        expect_format_error(
            &join(&prefix, &c),
            &format!("id {id}"),
            "which the header does not allow",
        );
    }
    // the removed ids in the set
    for bit in [6u16, 8] {
        let b = rewrite(&good, HEAD, |p| {
            let set = (1u16 << 9) | (1 << bit);
            p[H_SET..H_SET + 2].copy_from_slice(&set.to_le_bytes());
        });
        expect_format_error(&b, &format!("set bit {bit}"), "predictor_set");
    }
    assert_eq!(decode(&good, &dopts()).unwrap(), original);
}

#[test]
fn decode_rejects_multi_parallelogram_where_the_header_does_not_allow_it() {
    let mut rng = Rng::new(91);
    let mesh = common::grid(7, 7, 0.05, &mut rng);
    let seq = animate(&mesh, Motion::Rigid, 3, 2);
    let good = encode(
        &seq,
        &EncodeOptions {
            spatial_predictor: Predictor::MultiParallelogram,
            ..opts(
                Quantisation::Bits(12),
                PredictorChoice::Fixed(Predictor::Mvavg),
            )
        },
    )
    .unwrap();
    let original = decode(&good, &dopts()).unwrap();
    let (prefix, chunks) = split(&good);
    assert_eq!(chunks[HEAD].payload[H_SPATIAL], 10);
    let frames = frame_chunks(&chunks);
    let ids: Vec<u8> = frames.iter().map(|&i| chunks[i].payload[0]).collect();
    assert_eq!(ids, [10, 4, 4], "multi-parallelogram, then mvavg");
    // in the predictor set
    let in_set = encode(
        &seq,
        &opts(
            Quantisation::Bits(12),
            PredictorChoice::Auto(vec![Predictor::MultiParallelogram, Predictor::Mvavg]),
        ),
    )
    .unwrap();
    let (_, ic) = split(&in_set);
    assert_eq!(ic[HEAD].payload[H_SET + 1] & 4, 4, "predictor_set bit 10");
    assert_eq!(decode(&in_set, &dopts()).unwrap().frame_count(), 3);
    // frame 0 naming another predictor than the header's spatial one
    let mut c = chunks.clone();
    c[frames[0]].payload[0] = 1;
    assert_format_error(&join(&prefix, &c), "frame 0 parallelogram");
    // a later frame naming it where the set does not
    let mut c = chunks.clone();
    c[frames[1]].payload[0] = 10;
    assert_format_error(&join(&prefix, &c), "multi-parallelogram not in the set");
    assert_eq!(decode(&good, &dopts()).unwrap(), original);
}

#[test]
fn decode_rejects_mvavg2_where_it_cannot_predict() {
    // the paper's residual coding: a frame is id, k[3], data
    let mut rng = Rng::new(83);
    let mesh = common::grid(7, 7, 0.05, &mut rng);
    let seq = animate(&mesh, Motion::Rigid, 5, 2);
    let good = encode(
        &seq,
        &opts(
            Quantisation::Bits(12),
            PredictorChoice::Fixed(Predictor::Mvavg2),
        ),
    )
    .unwrap();
    let original = decode(&good, &dopts()).unwrap();
    let (prefix, chunks) = split(&good);
    let frames = frame_chunks(&chunks);
    let ids: Vec<u8> = frames.iter().map(|&i| chunks[i].payload[0]).collect();
    assert_eq!(ids, [1, 4, 7, 7, 7], "parallelogram, mvavg, then mvavg2");
    // frame 1 has no frame before its previous one
    let mut c = chunks.clone();
    c[frames[1]].payload[0] = 7;
    match try_decode(&join(&prefix, &c), "frame 1") {
        Err(DecodeError::Format { what, .. }) => assert!(what.contains("mvavg2"), "{what}"),
        other => panic!("{other:?}"),
    }
    let (_, err) = try_stream(&join(&prefix, &c), "frame 1");
    assert!(err.is_some());
    // nor the frame after a key frame: key frames every 3 frames, 0 and 3
    let keyed = encode(
        &seq,
        &EncodeOptions {
            keyframe_interval: KeyframeInterval::Frames(3),
            ..opts(
                Quantisation::Bits(12),
                PredictorChoice::Fixed(Predictor::Mvavg2),
            )
        },
    )
    .unwrap();
    let (kp, kc) = split(&keyed);
    let kf = frame_chunks(&kc);
    let ids: Vec<u8> = kf.iter().map(|&i| kc[i].payload[0]).collect();
    assert_eq!(ids, [1, 4, 7, 1, 4], "two segments");
    let mut c = kc.clone();
    c[kf[4]].payload[0] = 7;
    match try_decode(&join(&kp, &c), "frame 4, after key frame 3") {
        Err(DecodeError::Format { what, .. }) => assert!(what.contains("mvavg2"), "{what}"),
        other => panic!("{other:?}"),
    }
    // and the key frame itself must be spatial
    let mut c = kc.clone();
    c[kf[3]].payload[0] = 4;
    assert_format_error(&join(&kp, &c), "key frame 3 with mvavg");
    // nor from an older reference: a looping clip with references and mvavg2
    let frames_of_loop: Vec<Vec<f32>> = (0..12).map(|f| seq.frame(f % 4).to_vec()).collect();
    let looped = Sequence::from_frames(mesh.faces.clone(), &frames_of_loop).unwrap();
    let refs = encode(
        &looped,
        &EncodeOptions {
            predictor: PredictorChoice::Auto(vec![Predictor::Mvavg, Predictor::Mvavg2]),
            reference_window: 8,
            ..opts(
                Quantisation::Bits(12),
                PredictorChoice::Fixed(Predictor::Mvavg),
            )
        },
    )
    .unwrap();
    let (rp, rc) = split(&refs);
    let long = (0..rc.len())
        .find(|&i| rc[i].kind == FRAME && rc[i].payload[0] & 0x80 != 0)
        .expect("a frame from an older reference");
    let mut c = rc.clone();
    c[long].payload[0] = 0x80 | 7;
    match try_decode(&join(&rp, &c), "long reference") {
        Err(DecodeError::Format { what, .. }) => assert!(what.contains("mvavg2"), "{what}"),
        other => panic!("{other:?}"),
    }
    assert_eq!(decode(&good, &dopts()).unwrap(), original);
}

// ---------------------------------------------------------------------------------
// the rANS coding's shares

/// A 10 × 10 grid drifting for 6 frames, each vertex at its own velocity, coded with
/// residual coding 4 and a fixed `mvavg` at 14 bits: mvavg leaves each vertex about the
/// same residual frame after frame, so frames after the first use a temporal share.
fn temporal_stream() -> Vec<u8> {
    let mut rng = Rng::new(101);
    let mesh = common::grid(10, 10, 0.1, &mut rng);
    let velocity: Vec<f32> = (0..mesh.rest.len())
        .map(|_| rng.range(-0.01, 0.01) as f32)
        .collect();
    let frames: Vec<Vec<f32>> = (0..6)
        .map(|f| {
            mesh.rest
                .iter()
                .zip(&velocity)
                .map(|(&p, &d)| p + f as f32 * d)
                .collect()
        })
        .collect();
    let seq = Sequence::from_frames(mesh.faces.clone(), &frames).unwrap();
    let options = EncodeOptions {
        quantisation: Quantisation::Bits(14),
        predictor: PredictorChoice::Fixed(Predictor::Mvavg),
        residual_coding: dynmesh::ResidualCoding::RansTemporal,
        reference_window: 1,
        keyframe_interval: KeyframeInterval::None,
        index: false,
        ..EncodeOptions::default()
    };
    encode(&seq, &options).unwrap()
}

#[test]
fn decode_rejects_bad_temporal_and_neighbour_shares() {
    let good = temporal_stream();
    let original = decode(&good, &dopts()).unwrap();
    let (prefix, chunks) = split(&good);
    // HEAD offset 19: residual_coding 1
    assert_eq!(chunks[HEAD].payload[H_RESIDUAL], 1);
    let frames = frame_chunks(&chunks);
    // frame payload: predictor id, shares (9 x temporal + neighbour), rANS state, words
    let temporal: Vec<u8> = frames.iter().map(|&i| chunks[i].payload[1] / 9).collect();
    assert_eq!(temporal[0], 0);
    assert!(
        temporal[1..].iter().any(|&s| s > 0),
        "no frame uses a temporal share: {temporal:?}"
    );
    // the same bytes read with the paper's residual coding are no valid stream
    let b = rewrite(&good, HEAD, |p| p[H_RESIDUAL] = 0);
    assert!(try_decode(&b, "residual_coding 0").is_err());
    for &f in &frames {
        for bad in [153u8, 200, 255] {
            let mut c = chunks.clone();
            c[f].payload[1] = bad;
            let b = join(&prefix, &c);
            expect_format_error(&b, "shares", "shares byte");
            let (_, streamed) = try_stream(&b, "shares");
            assert!(streamed.is_some(), "streaming accepted shares {bad}");
        }
        // a frame cut after its predictor id, or after its shares
        for keep in [1, 2] {
            let mut c = chunks.clone();
            c[f].payload.truncate(keep);
            let b = join(&prefix, &c);
            assert!(
                matches!(try_decode(&b, "cut"), Err(DecodeError::Truncated { .. })),
                "cut to {keep}"
            );
        }
        // other valid shares decode (to other positions) or are refused, never panic
        for other in [0u8, 9, 152, chunks[f].payload[1] ^ 1] {
            let mut c = chunks.clone();
            c[f].payload[1] = other.min(152);
            let b = join(&prefix, &c);
            let one = try_decode(&b, "other shares");
            let (_, err) = try_stream(&b, "other shares");
            assert_eq!(err.is_some(), one.is_err(), "streaming disagrees");
        }
    }
    assert_eq!(decode(&good, &dopts()).unwrap(), original);
}

// ---------------------------------------------------------------------------------
// frame groups and key frames

/// A 7 × 7 grid wobbling for 6 frames, coded by the default encoder without the index
/// (one `FGRP` chunk holds every frame), and with key frames every `k` frames.
fn grouped_stream(k: u32) -> (Sequence, Vec<u8>) {
    let mut rng = Rng::new(0x11);
    let mesh = common::grid(7, 7, 0.05, &mut rng);
    let seq = animate(&mesh, Motion::Wobble, 6, 3);
    let options = EncodeOptions {
        index: false,
        keyframe_interval: KeyframeInterval::Frames(k),
        ..EncodeOptions::default()
    };
    let grouped = encode(&seq, &options).unwrap();
    (seq, grouped)
}

#[test]
fn a_stream_holds_its_frames_in_groups() {
    let (_, grouped) = grouped_stream(0);
    assert_eq!(u16::from_le_bytes([grouped[8], grouped[9]]), 0x0100);
    let (_, gc) = split_raw(&grouped);
    let kinds: Vec<[u8; 4]> = gc.iter().map(|c| c.kind).collect();
    assert_eq!(kinds, [*b"HEAD", *b"CONN", *b"FGRP", *b"DEND"]);
    let (first, count, frames) = group_frames(&gc[2].payload);
    assert_eq!((first, count, frames.len()), (0, 6, 6));
    // with key frames every 2 frames: a group for each segment at least
    let (_, keyed) = grouped_stream(2);
    let (_, kc) = split_raw(&keyed);
    let firsts: Vec<usize> = kc
        .iter()
        .filter(|c| &c.kind == b"FGRP")
        .map(|c| group_frames(&c.payload).0)
        .collect();
    assert_eq!(firsts, [0, 2, 4]);
}

#[test]
fn streams_decode_the_same_however_the_frames_are_grouped() {
    let (seq, good) = grouped_stream(0);
    let want = try_decode(&good, "good").unwrap();
    let (prefix, chunks) = split_raw(&good);
    let (_, _, frames) = group_frames(&chunks[2].payload);
    // any grouping is valid: one frame each, or 2 + 4
    for sizes in [vec![1; 6], vec![2, 4], vec![5, 1]] {
        let mut c = chunks[..2].to_vec();
        let mut at = 0;
        for n in &sizes {
            c.push(Chunk {
                kind: *b"FGRP",
                payload: group_payload(at, *n, &frames[at..at + n]),
            });
            at += n;
        }
        c.push(chunks[3].clone());
        let b = join(&prefix, &c);
        assert_eq!(try_decode(&b, "regrouped").unwrap(), want, "{sizes:?}");
    }
    assert_eq!(want.frame_count(), seq.frame_count());
}

#[test]
fn a_key_frame_must_open_its_group() {
    let (_, good) = grouped_stream(3);
    let want = try_decode(&good, "good").unwrap();
    let (prefix, chunks) = split(&good);
    let frames: Vec<Vec<u8>> = frame_chunks(&chunks)
        .into_iter()
        .map(|i| chunks[i].payload.clone())
        .collect();
    let with_groups = |sizes: &[usize]| {
        let mut c = chunks[..2].to_vec();
        let mut at = 0;
        for &n in sizes {
            c.push(Chunk {
                kind: *b"FGRP",
                payload: group_payload(at, n, &frames[at..at + n]),
            });
            at += n;
        }
        c.push(chunks.last().unwrap().clone());
        join(&prefix, &c)
    };
    for sizes in [[3usize, 3].as_slice(), &[1, 2, 1, 2], &[1; 6]] {
        assert_eq!(
            try_decode(&with_groups(sizes), "ok").unwrap(),
            want,
            "{sizes:?}"
        );
    }
    // a group that reaches past key frame 3
    for sizes in [[6usize].as_slice(), &[2, 4], &[4, 2]] {
        expect_format_error(
            &with_groups(sizes),
            &format!("{sizes:?}"),
            "before the next key frame",
        );
    }
}

#[test]
fn streams_refuse_bad_groups() {
    let (_, good) = grouped_stream(0);
    let (prefix, chunks) = split_raw(&good);
    let (_, _, frames) = group_frames(&chunks[2].payload);
    let with_group = |payload: Vec<u8>, kind: [u8; 4]| {
        let mut c = chunks.clone();
        c[2] = Chunk { kind, payload };
        join(&prefix, &c)
    };
    let fgrp = *b"FGRP";
    expect_format_error(
        &with_group(group_payload(0, 0, &frames), fgrp),
        "count 0",
        "0 frames",
    );
    expect_format_error(
        &with_group(group_payload(0, 7, &frames), fgrp),
        "count 7",
        "7 frames where 6 remain",
    );
    // a group that does not start at the next frame
    expect_format_error(
        &with_group(group_payload(1, 6, &frames), fgrp),
        "first 1",
        "starts at frame 1; frame 0 expected",
    );
    // fewer frames than the group holds: bytes left after its last frame
    expect_format_error(
        &with_group(group_payload(0, 5, &frames), fgrp),
        "count 5",
        "after the frame group's last frame",
    );
    let mut trailing = group_payload(0, 6, &frames);
    trailing.push(0);
    expect_format_error(
        &with_group(trailing, fgrp),
        "a trailing byte",
        "after the frame group's last frame",
    );
    // a frame claiming more bytes than the group holds
    let mut long = group_payload(0, 6, &frames);
    long[2] = 0xff;
    long.insert(3, 0x7f);
    expect_format_error(&with_group(long, fgrp), "a long frame", "claims");
    // a group of several frames above 64 KiB
    let mut big = group_payload(0, 2, &frames[..2]);
    big.resize(70_000, 0);
    expect_format_error(&with_group(big, fgrp), "a big group", "at most 65536");
    // the pre-1.0 FRAM chunk is an unknown critical chunk
    expect_format_error(
        &with_group(frames[0].clone(), *b"FRAM"),
        "a FRAM chunk",
        "expected chunk FGRP",
    );
    check_every_truncation(&good);
}

#[test]
fn a_groups_frames_come_once_the_group_is_complete() {
    let (_, good) = grouped_stream(0);
    let ends = chunk_ends(&good);
    let (conn_end, group_end) = (ends[1].1, ends[2].1);
    for cut in conn_end..good.len() {
        let (frames, err) = try_stream(&good[..cut], &format!("cut {cut}"));
        assert!(err.is_some(), "cut {cut}");
        assert_eq!(
            frames.len(),
            if cut >= group_end { 6 } else { 0 },
            "cut {cut}"
        );
    }
}

#[test]
fn a_bad_frame_in_a_group_stops_the_decoder_there_however_often_it_is_asked() {
    let (_, good) = grouped_stream(0);
    let (prefix, mut chunks) = split_raw(&good);
    let (_, _, mut frames) = group_frames(&chunks[2].payload);
    // frame 3 names a predictor that does not exist
    frames[3][0] = 0x7f;
    chunks[2].payload = group_payload(0, 6, &frames);
    let bad = join(&prefix, &chunks);
    let mut dec = Decoder::new(&bad, &dopts()).unwrap();
    let mut buf = vec![0.0f32; dec.frame_len()];
    for _ in 0..3 {
        assert!(dec.next_frame_into(&mut buf).unwrap());
    }
    let first = dec.next_frame_into(&mut buf).unwrap_err();
    for _ in 0..3 {
        assert_eq!(dec.next_frame_into(&mut buf).unwrap_err(), first);
    }
    assert_eq!(dec.frames_decoded(), 3);
    // a byte after the group's last frame: the framing error comes with that frame, as
    // often as asked
    let (_, _, frames) = group_frames(&split_raw(&good).1[2].payload);
    let mut trailing = group_payload(0, 6, &frames);
    trailing.push(0);
    chunks[2].payload = trailing;
    let bad = join(&prefix, &chunks);
    let mut dec = Decoder::new(&bad, &dopts()).unwrap();
    for _ in 0..5 {
        assert!(dec.next_frame_into(&mut buf).unwrap());
    }
    let first = dec.next_frame_into(&mut buf).unwrap_err();
    assert!(matches!(first, DecodeError::Format { .. }), "{first:?}");
    for _ in 0..3 {
        assert_eq!(dec.next_frame_into(&mut buf).unwrap_err(), first);
    }
}
