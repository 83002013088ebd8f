//! Compression regression guard: the default and the paper profile must not code any of
//! these inputs more than 2% larger than the pinned sizes. Small synthetic sequences run
//! in every build (no data needed); the shared sequences run in release builds (`cargo
//! test --release`) when `../shared/datasets` is there. A size more than 2% below its pin
//! is reported, not failed: lower the pin in the same commit as the improvement.
//!
//! Print the current sizes: `cargo test --release -p dynmesh-cli --test size_regression
//! -- --nocapture`.

mod common;

use dynmesh::{Connectivity, EncodeOptions, Encoder, Quantisation, Sequence};
use dynmesh_io::{read_sequence, ReadOptions};

/// How much larger than its pin a stream may be.
const TOLERANCE: f64 = 1.02;

/// Checks `bytes` against `pin`; returns a message for a regression.
fn check(what: &str, bytes: usize, pin: usize) -> Option<String> {
    let ratio = bytes as f64 / pin as f64;
    println!("{what}: {bytes} bytes (pinned {pin}, ratio {ratio:.4})");
    if ratio < 1.0 / TOLERANCE {
        println!(
            "  {what} is {:.1}% below its pin: lower the pin",
            (1.0 - ratio) * 100.0
        );
    }
    (ratio > TOLERANCE).then(|| format!("{what}: {bytes} bytes, {ratio:.4} of the pinned {pin}"))
}

/// A `w x h` grid of triangles.
fn grid(w: u32, h: u32) -> Connectivity {
    let mut tris = Vec::new();
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let v = y * w + x;
            tris.push([v, v + 1, v + w + 1]);
            tris.push([v, v + w + 1, v + w]);
        }
    }
    Connectivity::from_triangles(&tris)
}

/// Synthetic motions on a 24 x 24 grid, 90 frames: a travelling wave, a turning sheet,
/// and a loop of 30 frames (long-term references).
fn synthetic() -> Vec<(&'static str, Sequence)> {
    let (w, h, frames) = (24u32, 24u32, 90usize);
    let make = |f: &dyn Fn(usize, f64, f64) -> [f64; 3]| {
        let mut pos = Vec::new();
        for t in 0..frames {
            for v in 0..w * h {
                let (x, y) = (f64::from(v % w) / 8.0, f64::from(v / w) / 8.0);
                pos.extend(f(t, x, y).map(|c| c as f32));
            }
        }
        Sequence::new((w * h) as usize, grid(w, h), pos).unwrap()
    };
    let wave = make(&|t, x, y| {
        let p = t as f64 * 0.1;
        [x, y, 0.3 * (3.0 * x + p).sin() * (2.0 * y - p).cos()]
    });
    let turn = make(&|t, x, y| {
        let a = t as f64 * 0.03;
        let z = 0.1 * (5.0 * x * y).sin();
        [x * a.cos() - z * a.sin(), y, x * a.sin() + z * a.cos()]
    });
    let looping = make(&|t, x, y| {
        let p = (t % 30) as f64 * std::f64::consts::TAU / 30.0;
        [
            x + 0.05 * p.sin(),
            y,
            0.2 * (4.0 * x + p).sin() + 0.1 * (3.0 * y).cos(),
        ]
    });
    vec![("wave", wave), ("turn", turn), ("loop", looping)]
}

/// Pinned sizes of the synthetic inputs at 12 bits: (input, default, paper profile).
const SYNTHETIC: &[(&str, usize, usize)] = &[
    ("wave", 12_626, 27_019),
    ("turn", 9_225, 32_892),
    ("loop", 7_671, 35_600),
];

#[test]
fn synthetic_sizes_stay_within_two_percent_of_their_pins() {
    let mut failures = Vec::new();
    for (name, seq) in synthetic() {
        let &(_, default_pin, paper_pin) = SYNTHETIC.iter().find(|p| p.0 == name).unwrap();
        for (profile, options, pin) in [
            ("default", EncodeOptions::default(), default_pin),
            ("paper", EncodeOptions::paper(), paper_pin),
        ] {
            let (bytes, _) = Encoder::new(&options).encode(&seq).unwrap();
            failures.extend(check(&format!("{name} ({profile})"), bytes.len(), pin));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Pinned sizes of the shared sequences with the default encoder (its key frames
/// included) at 8, 12 and 16 bits, format 1.0 (session 16).
const SHARED: &[(&str, [usize; 3])] = &[
    ("chicken_crossing", [94_459, 276_773, 537_722]),
    ("cow_elastic_cowheavy", [108_499, 384_301, 1_016_101]),
    ("dance_briceno", [150_549, 391_257, 1_226_400]),
    ("dembones_bone_alembic", [33_071, 111_237, 263_803]),
    ("houdini_vellum_ssdr", [26_711, 75_728, 174_148]),
    ("horse_gallop_sumner", [60_822, 137_939, 305_180]),
    ("gall_dance", [9_658, 21_938, 45_528]),
    ("gall_dog", [18_761, 47_405, 89_605]),
    ("gall_handstand", [15_168, 35_766, 74_940]),
    ("lowpoly_cat_run", [7_394, 17_627, 34_029]),
    ("walking_cat_depraz", [14_125, 36_850, 79_000]),
];

#[test]
fn shared_sequence_sizes_stay_within_two_percent_of_their_pins() {
    if !common::heavy_tests_enabled("shared_sequence_sizes_stay_within_two_percent_of_their_pins") {
        return;
    }
    let mut failures = Vec::new();
    for &(name, rel) in common::SEQUENCES {
        let Some(path) = common::dataset(rel) else {
            continue;
        };
        let seq = read_sequence(&path, &ReadOptions::default()).unwrap();
        let pins = SHARED.iter().find(|p| p.0 == name).map(|p| p.1).unwrap();
        for (bits, pin) in [8, 12, 16].into_iter().zip(pins) {
            let options = EncodeOptions {
                quantisation: Quantisation::Bits(bits),
                ..EncodeOptions::default()
            };
            let (bytes, _) = Encoder::new(&options).encode(&seq).unwrap();
            failures.extend(check(&format!("{name} at {bits} bits"), bytes.len(), pin));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
