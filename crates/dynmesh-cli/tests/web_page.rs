//! The player page `dynmesh demo` embeds (web/dist/dynmesh-player.html, committed so that
//! the CLI builds without a wasm toolchain or npm) is as new as its sources.
//!
//! Stale means: some file web/SOURCES names (the page, the JavaScript, the lock file
//! pinning three.js and esbuild, the build script, the wasm crate and the codec crate's
//! sources) differs from what the page was built from. The build stamps the page with a
//! hash of each of those files (64-bit FNV-1a, CRLF read as LF); this test hashes them
//! again. Content hashes, not times: a clone gives every file the same modification time,
//! and rebuilding the page here to compare it would need the wasm toolchain and npm, and
//! the same esbuild and rustc output bit for bit.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fnv(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\r' && bytes.get(i + 1) == Some(&b'\n') {
            continue;
        }
        h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn walk(root: &Path, p: &Path, out: &mut BTreeMap<String, String>) {
    if p.is_dir() {
        for e in std::fs::read_dir(p).unwrap() {
            walk(root, &e.unwrap().path(), out);
        }
    } else {
        let rel = p
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        out.insert(rel, fnv(&std::fs::read(p).unwrap()));
    }
}

#[test]
fn the_player_page_is_built_from_the_sources_of_today() {
    let root = root().canonicalize().unwrap();
    let list = std::fs::read_to_string(root.join("web/SOURCES")).unwrap();
    let mut now = BTreeMap::new();
    for line in list.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let p = root.join(line);
        assert!(p.exists(), "web/SOURCES names {line}, which does not exist");
        walk(&root, &p, &mut now);
    }
    let page = std::fs::read_to_string(root.join("web/dist/dynmesh-player.html"))
        .expect("web/dist/dynmesh-player.html is missing: run scripts/build-web.sh");
    let stamp = page
        .split_once("<!-- dynmesh-web-sources")
        .and_then(|(_, rest)| rest.split_once("-->"))
        .map(|(s, _)| s)
        .expect("web/dist/dynmesh-player.html has no sources stamp: run scripts/build-web.sh");
    let built: BTreeMap<String, String> = stamp
        .lines()
        .skip(1)
        .filter_map(|l| l.split_once(' '))
        .map(|(h, p)| (p.to_string(), h.to_string()))
        .collect();
    let mut changed = Vec::new();
    for (p, h) in &now {
        match built.get(p) {
            None => changed.push(format!("{p} (new)")),
            Some(b) if b != h => changed.push(format!("{p} (changed)")),
            _ => {}
        }
    }
    for p in built.keys().filter(|p| !now.contains_key(*p)) {
        changed.push(format!("{p} (gone)"));
    }
    assert!(
        changed.is_empty(),
        "web/dist/dynmesh-player.html is older than its sources: run scripts/build-web.sh and commit the page ({})",
        changed.join(", ")
    );
}
