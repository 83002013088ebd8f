//! Reads every per-frame / point-cache sequence of the shared data sets
//! (`../shared/datasets` beside the workspace root), checks its counts against
//! `meta.json`, converts it to the output formats and reads it back identical.
//!
//! These tests are heavy: in debug builds they are skipped with a note unless
//! `DYNMESH_DATASET_TESTS_DEBUG=1`; run them with `cargo test --release -p dynmesh-io
//! --test datasets`. A missing data set is skipped with a note, except when `CI=true`,
//! where it fails the test.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use dynmesh_io::{read_sequence, write_sequence, OutputFormat, ReadOptions, Sequence};

fn workspace_root() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    for dir in manifest.ancestors() {
        let toml = dir.join("Cargo.toml");
        if std::fs::read_to_string(&toml).is_ok_and(|t| t.contains("[workspace]")) {
            return dir.to_path_buf();
        }
    }
    manifest.join("../..")
}

fn datasets_dir() -> PathBuf {
    workspace_root().join("../shared/datasets")
}

fn heavy_tests_enabled() -> bool {
    if cfg!(debug_assertions) && std::env::var("DYNMESH_DATASET_TESTS_DEBUG").as_deref() != Ok("1")
    {
        eprintln!(
            "note: dataset tests skipped in a debug build; run `cargo test --release` (or set DYNMESH_DATASET_TESTS_DEBUG=1)"
        );
        return false;
    }
    true
}

/// The data set folder, or `None` (with a note) when it is absent; absent is a failure
/// under `CI=true`.
fn dataset(name: &str) -> Option<PathBuf> {
    let d = datasets_dir().join(name);
    if d.is_dir() {
        return Some(d);
    }
    let msg = format!("dataset {name} not found at {}", d.display());
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("{msg} (CI=true: missing datasets are failures)");
    }
    eprintln!("note: {msg}; skipping");
    None
}

struct Meta {
    vertices: usize,
    frames: usize,
    faces: usize,
    triangles: usize,
    polygon_sizes: BTreeMap<usize, usize>,
}

/// A number after `key` in `text` (the first occurrence).
fn number_after(text: &str, key: &str) -> Option<usize> {
    let rest = &text[text.find(key)? + key.len()..];
    let rest = rest.trim_start_matches([' ', ':']);
    let end = rest
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}

/// The counts of a `meta.json` (pretty-printed with one space per level; top-level
/// keys sit at the start of a line after one space). Parsed by hand to keep the
/// workspace lock file free of test-only crates.
fn meta(dir: &Path) -> Meta {
    let text = std::fs::read_to_string(dir.join("meta.json")).expect("meta.json");
    let num = |k: &str| {
        number_after(&text, &format!("\n \"{k}\":"))
            .unwrap_or_else(|| panic!("{}: meta.json has no number {k}", dir.display()))
    };
    let mut polygon_sizes = BTreeMap::new();
    if let Some(start) = text.find("\"polygon_sizes\": {") {
        let body = &text[start + 18..];
        let body = &body[..body.find('}').unwrap_or(body.len())];
        for pair in body.split(',') {
            if let Some((k, v)) = pair.split_once(':') {
                let k = k.trim().trim_matches('"').parse::<usize>();
                let v = v.trim().parse::<usize>();
                if let (Ok(k), Ok(v)) = (k, v) {
                    polygon_sizes.insert(k, v);
                }
            }
        }
    }
    Meta {
        vertices: num("vertices"),
        frames: num("frames"),
        faces: num("faces"),
        triangles: num("triangles"),
        polygon_sizes,
    }
}

fn scratch(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "dynmesh-io-datasets-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn assert_identical(name: &str, what: &str, a: &Sequence, b: &Sequence) {
    assert_eq!(a.vertex_count(), b.vertex_count(), "{name} via {what}");
    assert_eq!(a.frame_count(), b.frame_count(), "{name} via {what}");
    assert!(
        a.connectivity() == b.connectivity(),
        "{name} via {what}: faces differ"
    );
    let same = a
        .positions()
        .iter()
        .zip(b.positions())
        .all(|(x, y)| x.to_bits() == y.to_bits());
    assert!(same, "{name} via {what}: positions differ");
}

const ALL_FORMATS: &[OutputFormat] = &[
    OutputFormat::ObjDir,
    OutputFormat::OffDir,
    OutputFormat::PlyDir { binary: true },
    OutputFormat::PlyDir { binary: false },
    OutputFormat::Pc2,
    OutputFormat::Mdd,
];

const LARGE_FORMATS: &[OutputFormat] = &[
    OutputFormat::Pc2,
    OutputFormat::ObjDir,
    OutputFormat::PlyDir { binary: true },
];

/// Reads data set `name` (at `sub` inside its folder), checks counts, round-trips.
fn check(name: &str, sub: &str, formats: &[OutputFormat]) {
    if !heavy_tests_enabled() {
        return;
    }
    let Some(dir) = dataset(name) else { return };
    let m = meta(&dir);
    let input = if sub.is_empty() {
        dir.clone()
    } else {
        dir.join(sub)
    };
    let t = Instant::now();
    let seq =
        read_sequence(&input, &ReadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
    eprintln!("{name}: read in {:.3} s", t.elapsed().as_secs_f64());
    assert_eq!(seq.vertex_count(), m.vertices, "{name} vertices");
    assert_eq!(seq.frame_count(), m.frames, "{name} frames");
    // The OBJ of a `NAME.pc2` + `NAME.obj` pair holds the fan-triangulated faces (its
    // meta.json says so for dembones, whose original is a quad mesh); the `original/`
    // frame files hold the polygons as published.
    let (faces, polygon_sizes) = if sub.is_empty() {
        (m.triangles, BTreeMap::from([(3, m.triangles)]))
    } else {
        (m.faces, m.polygon_sizes)
    };
    assert_eq!(seq.connectivity().face_count(), faces, "{name} faces");
    assert!(!polygon_sizes.is_empty(), "{name}: meta.json polygon_sizes");
    {
        let mut sizes = BTreeMap::new();
        for s in seq.connectivity().face_sizes() {
            *sizes.entry(s).or_insert(0usize) += 1;
        }
        assert_eq!(sizes, polygon_sizes, "{name} polygon sizes");
    }
    let out = scratch(name);
    for &f in formats {
        let target = match f {
            OutputFormat::Pc2 => out.join("pc2").join(format!("{name}.pc2")),
            OutputFormat::Mdd => out.join("mdd").join(format!("{name}.mdd")),
            _ => out.join(format!("{f:?}").replace([' ', '{', '}', ':'], "")),
        };
        if let Some(p) = target.parent() {
            std::fs::create_dir_all(p).unwrap();
        }
        let t = Instant::now();
        write_sequence(&target, &seq, f).unwrap_or_else(|e| panic!("{name}: {e}"));
        let back = read_sequence(&target, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{name} via {f:?}: {e}"));
        eprintln!(
            "{name}: {f:?} write + read {:.3} s",
            t.elapsed().as_secs_f64()
        );
        assert_identical(name, &format!("{f:?}"), &seq, &back);
        if f == OutputFormat::Pc2 && seq.timing().is_some() {
            assert_eq!(back.timing(), seq.timing(), "{name}: PC2 keeps timing");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn chicken_crossing_counts() {
    if !heavy_tests_enabled() {
        return;
    }
    let Some(dir) = dataset("chicken_crossing") else {
        return;
    };
    let seq = read_sequence(&dir, &ReadOptions::default()).unwrap();
    assert_eq!(seq.vertex_count(), 3030);
    assert_eq!(seq.frame_count(), 400);
    assert_eq!(seq.connectivity().face_count(), 5664);
    assert!(seq.timing().is_some());
}

#[test]
fn chicken_crossing() {
    check("chicken_crossing", "", LARGE_FORMATS);
}

#[test]
fn cow_elastic_cowheavy() {
    check("cow_elastic_cowheavy", "", LARGE_FORMATS);
}

#[test]
fn dance_briceno() {
    check("dance_briceno", "", LARGE_FORMATS);
}

#[test]
fn dembones_bone_alembic() {
    check("dembones_bone_alembic", "", ALL_FORMATS);
}

#[test]
fn houdini_vellum_ssdr() {
    check("houdini_vellum_ssdr", "", ALL_FORMATS);
}

#[test]
fn horse_gallop_sumner() {
    check("horse_gallop_sumner", "original", ALL_FORMATS);
}

#[test]
fn gall_dance() {
    check("gall_dance", "original", ALL_FORMATS);
}

#[test]
fn gall_dog() {
    check("gall_dog", "original", ALL_FORMATS);
}

#[test]
fn gall_handstand() {
    check("gall_handstand", "original", ALL_FORMATS);
}

#[test]
fn lowpoly_cat_run() {
    check("lowpoly_cat_run", "original/animation", ALL_FORMATS);
}

#[test]
fn walking_cat_depraz() {
    check("walking_cat_depraz", "original/OBJ", ALL_FORMATS);
}
