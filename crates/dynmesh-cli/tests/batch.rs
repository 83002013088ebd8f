//! `dynmesh encode` of many inputs: a tree of PC2, OBJ frames and glTF with one broken
//! file, compressed into a mirrored folder with a table and a JSON summary.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use serde_json::Value;

fn dynmesh() -> Command {
    Command::cargo_bin("dynmesh").unwrap()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dynmesh-batch-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A waving grid of `n x n` vertices over `frames` frames, as OBJ frame files in `dir`.
fn write_obj_frames(dir: &Path, n: usize, frames: usize, phase: f32) {
    std::fs::create_dir_all(dir).unwrap();
    for f in 0..frames {
        let mut s = String::new();
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (i as f32, j as f32);
                let z = (0.4 * x + 0.3 * y + 0.2 * f as f32 + phase).sin();
                s += &format!("v {x} {y} {z}\n");
            }
        }
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = j * n + i + 1;
                s += &format!(
                    "f {} {} {}\nf {} {} {}\n",
                    a,
                    a + 1,
                    a + n,
                    a + 1,
                    a + n + 1,
                    a + n
                );
            }
        }
        std::fs::write(dir.join(format!("frame_{:04}.obj", f + 1)), s).unwrap();
    }
}

/// src/ with: chars/walk.pc2 (+ walk.obj), chars/wave/ (OBJ frames), props/flag.glb,
/// props/broken.pc2 (+ broken.obj: a cache of the wrong size), notes.txt (not an input).
fn make_tree(root: &Path) -> PathBuf {
    let src = root.join("src");
    let scratch = root.join("scratch");
    write_obj_frames(&scratch.join("a"), 5, 6, 0.0);
    write_obj_frames(&src.join("chars/wave"), 6, 5, 1.0);
    std::fs::create_dir_all(src.join("props")).unwrap();
    for out in ["chars/walk.pc2", "props/flag.glb"] {
        dynmesh()
            .arg("convert")
            .arg(scratch.join("a"))
            .arg(src.join(out))
            .assert()
            .success();
    }
    // a point cache whose mesh has other vertex counts than it
    std::fs::copy(src.join("chars/walk.pc2"), src.join("props/broken.pc2")).unwrap();
    std::fs::write(
        src.join("props/broken.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(src.join("notes.txt"), "not a mesh\n").unwrap();
    src
}

fn row<'a>(summary: &'a Value, input_end: &str) -> &'a Value {
    summary["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["input"].as_str().unwrap().ends_with(input_end))
        .unwrap_or_else(|| panic!("no row for {input_end}: {summary}"))
}

#[test]
fn a_tree_compresses_into_a_mirrored_folder_and_reports_the_broken_file() {
    let root = temp_dir("tree");
    let src = make_tree(&root);
    let out = root.join("out");
    let run = dynmesh()
        .arg("encode")
        .arg(&src)
        .arg("-o")
        .arg(format!("{}/", out.display()))
        .args(["--bits", "10", "--jobs", "2"])
        .assert()
        .failure();
    let stdout = String::from_utf8_lossy(&run.get_output().stdout).to_string();
    let stderr = String::from_utf8_lossy(&run.get_output().stderr).to_string();

    // the outputs mirror the tree; the broken file has none
    for f in ["chars/walk.dmc", "chars/wave.dmc", "props/flag.dmc"] {
        assert!(out.join(f).is_file(), "{f}: {stderr}");
    }
    assert!(!out.join("props/broken.dmc").exists());
    // progress: one line per file, the count of files and the bytes
    assert_eq!(stderr.matches("/4] ").count(), 4, "{stderr}");
    assert!(stderr.contains("[4/4] 100% of "), "{stderr}");
    assert!(stderr.contains("1 of 4 inputs failed"), "{stderr}");

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("dynmesh-batch.json")).unwrap())
            .unwrap();
    let totals = &summary["totals"];
    assert_eq!(
        (totals["inputs"].as_u64(), totals["ok"].as_u64()),
        (Some(4), Some(3))
    );
    assert_eq!(totals["failed"], 1);

    let broken = row(&summary, "broken.pc2");
    assert_eq!(broken["status"], "failed");
    let err = broken["error"].as_str().unwrap();
    assert!(err.contains("broken.pc2"), "{err}");
    assert!(stdout.contains("failed: "), "{stdout}");

    let mut dmc_total = 0;
    for (input, output, v, f) in [
        ("walk.pc2", "chars/walk.dmc", 25, 6),
        ("wave", "chars/wave.dmc", 36, 5),
        ("flag.glb", "props/flag.dmc", 25, 6),
    ] {
        let r = row(&summary, input);
        assert_eq!(r["status"], "ok", "{r}");
        assert_eq!(
            (r["vertices"].as_u64(), r["frames"].as_u64()),
            (Some(v), Some(f))
        );
        let dmc = std::fs::metadata(out.join(output)).unwrap().len();
        assert_eq!(r["dmc_bytes"].as_u64(), Some(dmc), "{r}");
        dmc_total += dmc;
        assert_eq!(r["raw_bytes"].as_u64(), Some(v * f * 12));
        let ratio = r["ratio"].as_f64().unwrap();
        assert!((ratio - (v * f * 12) as f64 / dmc as f64).abs() < 1e-9);
        // the measured error is within the stream's bound
        let (e, bound) = (
            r["max_error"].as_f64().unwrap(),
            r["error_bound"].as_f64().unwrap(),
        );
        assert!(e > 0.0 && e <= bound * 1.0001, "{r}");
        assert!(r["input_bytes"].as_u64().unwrap() > 0);
        assert!(
            stdout
                .lines()
                .any(|l| l.contains(input) && l.ends_with(" ok")),
            "{stdout}"
        );
        // and the stream decodes to the input's counts
        let info = dynmesh()
            .arg("info")
            .arg(out.join(output))
            .arg("--json")
            .assert()
            .success();
        let i: Value = serde_json::from_slice(&info.get_output().stdout).unwrap();
        assert_eq!(
            (i["vertices"].as_u64(), i["frames"].as_u64()),
            (Some(v), Some(f))
        );
    }
    assert_eq!(totals["dmc_bytes"].as_u64(), Some(dmc_total));
    assert!(
        stdout.lines().last().unwrap().contains("3 ok, 1 failed"),
        "{stdout}"
    );
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_list_and_several_paths_give_the_same_streams_as_single_encodes() {
    let root = temp_dir("list");
    let src = make_tree(&root);
    // the list: two inputs, a comment and a blank line; outputs relative to their common folder
    let list = root.join("list.txt");
    std::fs::write(
        &list,
        format!(
            "# two of them\n{}\n\n{}\n",
            src.join("chars/wave").display(),
            src.join("props/flag.glb").display()
        ),
    )
    .unwrap();
    let out = root.join("out");
    dynmesh()
        .arg("encode")
        .arg("--list")
        .arg(&list)
        .arg("-o")
        .arg(&out)
        .args(["--bits", "11", "--summary"])
        .arg(root.join("s.json"))
        .assert()
        .success();
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("s.json")).unwrap()).unwrap();
    assert_eq!(summary["totals"]["ok"], 2);
    for (input, output) in [
        ("chars/wave", "chars/wave.dmc"),
        ("props/flag.glb", "props/flag.dmc"),
    ] {
        let single = root.join("single.dmc");
        dynmesh()
            .arg("encode")
            .arg(src.join(input))
            .arg("-o")
            .arg(&single)
            .args(["--bits", "11"])
            .assert()
            .success();
        assert_eq!(
            std::fs::read(out.join(output)).unwrap(),
            std::fs::read(&single).unwrap(),
            "{input}: the batch and a single encode differ"
        );
    }
    // several paths on the command line, into a folder that does not exist yet
    let out2 = root.join("out2");
    dynmesh()
        .arg("encode")
        .arg(src.join("chars/walk.pc2"))
        .arg(src.join("chars/wave"))
        .arg("-o")
        .arg(&out2)
        .assert()
        .success();
    assert!(out2.join("walk.dmc").is_file() && out2.join("wave.dmc").is_file());
    // several inputs into a file is refused
    std::fs::write(root.join("x.dmc"), b"").unwrap();
    let e = dynmesh()
        .arg("encode")
        .arg(src.join("chars/walk.pc2"))
        .arg(src.join("chars/wave"))
        .arg("-o")
        .arg(root.join("x.dmc"))
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&e.get_output().stderr).to_string();
    assert!(err.contains("need an output folder"), "{err}");
    // a tree with -o of no extension and no slash is a single input: the error says how to ask for many
    let e = dynmesh()
        .arg("encode")
        .arg(&src)
        .arg("-o")
        .arg(root.join("o4"))
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&e.get_output().stderr).to_string();
    assert!(err.contains("end -o with /"), "{err}");
    // --dry-run lists the plan and writes nothing
    let plan = dynmesh()
        .arg("encode")
        .arg(&src)
        .arg("-o")
        .arg(root.join("o5"))
        .arg("--list")
        .arg(&list)
        .arg("--dry-run")
        .assert()
        .success();
    let text = String::from_utf8_lossy(&plan.get_output().stdout).to_string();
    // the tree's four inputs (the list's two are among them), relative to their common folder
    assert_eq!(text.lines().count(), 4, "{text}");
    assert!(
        text.contains(&format!("{}\t", src.join("chars/walk.pc2").display())),
        "{text}"
    );
    assert!(
        text.contains(&root.join("o5/src/chars/walk.dmc").display().to_string()),
        "{text}"
    );
    assert!(!root.join("o5").exists());
    // a folder with no input in it
    std::fs::create_dir_all(root.join("empty")).unwrap();
    let e = dynmesh()
        .arg("encode")
        .arg(root.join("empty"))
        .arg("-o")
        .arg(format!("{}/", root.join("o3").display()))
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&e.get_output().stderr).to_string();
    assert!(err.contains("no inputs under"), "{err}");
    std::fs::remove_dir_all(&root).unwrap();
}
