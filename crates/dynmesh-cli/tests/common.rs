//! Locating the shared data sets beside the repository.

use std::path::PathBuf;

/// `../shared/datasets` relative to the workspace root.
pub fn datasets_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/datasets")
}

/// The embedded demo's Fox, in the repository.
#[allow(dead_code)] // used by cli.rs, not by codec_datasets.rs
pub fn fox() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/fox/Fox.glb")
}

/// The per-frame sequences of the shared data: (name, path below `datasets/`).
#[allow(dead_code)] // used by codec_datasets.rs, not by cli.rs
pub const SEQUENCES: &[(&str, &str)] = &[
    ("chicken_crossing", "chicken_crossing"),
    ("cow_elastic_cowheavy", "cow_elastic_cowheavy"),
    ("dance_briceno", "dance_briceno"),
    ("dembones_bone_alembic", "dembones_bone_alembic"),
    ("houdini_vellum_ssdr", "houdini_vellum_ssdr"),
    ("horse_gallop_sumner", "horse_gallop_sumner/original"),
    ("gall_dance", "gall_dance/original"),
    ("gall_dog", "gall_dog/original"),
    ("gall_handstand", "gall_handstand/original"),
    ("lowpoly_cat_run", "lowpoly_cat_run/original/animation"),
    ("walking_cat_depraz", "walking_cat_depraz/original/OBJ"),
];

/// The path of a data set, or `None` (with a note) when it is absent; under `CI=true`
/// an absent data set is a failure.
pub fn dataset(rel: &str) -> Option<PathBuf> {
    let p = datasets_dir().join(rel);
    if p.exists() {
        return Some(p);
    }
    let msg = format!("dataset {} is absent: skipping", p.display());
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("{msg} (CI=true: missing datasets are failures)");
    }
    eprintln!("{msg}");
    None
}

/// True when heavy dataset tests should run: release builds, or when asked for.
pub fn heavy_tests_enabled(test: &str) -> bool {
    if cfg!(debug_assertions) && std::env::var("DYNMESH_DATASET_TESTS_DEBUG").is_err() {
        eprintln!(
            "{test}: dataset test skipped in a debug build (it runs in `cargo test --release`)"
        );
        return false;
    }
    true
}
