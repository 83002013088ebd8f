//! The `dynmesh` binary, driven as a user would.

mod common;

use std::path::PathBuf;

use assert_cmd::Command;

fn dynmesh() -> Command {
    Command::cargo_bin("dynmesh").unwrap()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dynmesh-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json_of(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).expect("valid JSON")
}

#[test]
fn demo_runs_and_prints_a_table() {
    let dir = temp_dir("demo");
    let glb = dir.join("fox.glb");
    let out = dynmesh()
        .args(["demo", "--write"])
        .arg(&glb)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    // the player page beside the glTF, the Survey clip's stream inlined
    let page = std::fs::read_to_string(dir.join("fox.html")).unwrap();
    assert!(page.contains("<title>dynmesh player</title>"));
    assert!(
        page.contains(r#"data-name="Fox, clip Survey (12 bits).glb">Z2xURg"#),
        "the inlined compressed glTF (base64 of a .glb signature)"
    );
    assert!(text.contains("fox.html"), "{text}");
    for col in [
        "clip",
        "frames",
        "vertices",
        "raw bytes",
        "ratio",
        "bpvf",
        "kg",
        "max error",
    ] {
        assert!(text.contains(col), "{col}: {text}");
    }
    // one row per clip and precision: Survey (83 frames), Walk (18), Run (35), 290 vertices
    for (clip, frames) in [("Survey", "83"), ("Walk", "18"), ("Run", "35")] {
        for bits in ["8", "10", "12", "14"] {
            let rows = text
                .lines()
                .filter(|l| {
                    let t: Vec<&str> = l.split_whitespace().collect();
                    t.len() >= 4 && t[0] == clip && t[1] == bits && t[2] == frames && t[3] == "290"
                })
                .count();
            assert_eq!(rows, 1, "{clip} {bits}: {text}");
        }
    }
    assert!(
        text.contains(&glb.display().to_string()),
        "prints the path: {text}"
    );
    // what it wrote is a glTF that bakes back to the same counts
    let info = dynmesh()
        .arg("info")
        .arg(&glb)
        .arg("--json")
        .assert()
        .success();
    let v = json_of(&info.get_output().stdout);
    assert_eq!(v["vertices"], 290);
    assert_eq!(v["frames"], 83);
    assert_eq!(v["baked"]["unwelded_vertices"], 1728);
    assert_eq!(v["gltf"]["meshes"][0]["primitives"][0]["morph_targets"], 82);
}

#[test]
fn gltf_info_convert_encode_decode() {
    let dir = temp_dir("gltf");
    let fox = common::fox();
    let out = dynmesh().arg("info").arg(&fox).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for s in [
        "Survey",
        "Walk",
        "Run",
        "fox1",
        "1728 vertices",
        "24 joints",
    ] {
        assert!(text.contains(s), "{s}: {text}");
    }
    let v = json_of(
        &dynmesh()
            .arg("info")
            .arg(&fox)
            .args(["--clip", "Walk", "--fps", "48", "--json"])
            .output()
            .unwrap()
            .stdout,
    );
    assert_eq!(v["frames"], 35);
    assert_eq!(v["baked"]["clip_name"], "Walk");
    let v = json_of(
        &dynmesh()
            .arg("info")
            .arg(&fox)
            .args(["--clip", "2", "--at-keys", "--mesh", "fox1", "--json"])
            .output()
            .unwrap()
            .stdout,
    );
    assert_eq!(v["frames"], 25);
    // convert to glTF keeps the split vertices; to PC2 writes the welded mesh
    let walk = dir.join("walk.gltf");
    dynmesh()
        .arg("convert")
        .arg(&fox)
        .arg(&walk)
        .args(["--clip", "Walk"])
        .assert()
        .success();
    let v = json_of(
        &dynmesh()
            .arg("info")
            .arg(&walk)
            .arg("--json")
            .output()
            .unwrap()
            .stdout,
    );
    assert_eq!(
        (v["vertices"].as_u64(), v["frames"].as_u64()),
        (Some(290), Some(18))
    );
    assert_eq!(v["baked"]["unwelded_vertices"], 1728);
    dynmesh()
        .arg("convert")
        .arg(&fox)
        .arg(dir.join("fox.pc2"))
        .assert()
        .success();
    // encode a glTF, decode the stream to glTF (geometry only)
    let dmc = dir.join("fox.dmc");
    dynmesh()
        .arg("encode")
        .arg(&fox)
        .arg("-o")
        .arg(&dmc)
        .assert()
        .success();
    let back = dir.join("back.glb");
    dynmesh()
        .arg("decode")
        .arg(&dmc)
        .arg("-o")
        .arg(&back)
        .assert()
        .success();
    let v = json_of(
        &dynmesh()
            .arg("info")
            .arg(&back)
            .arg("--json")
            .output()
            .unwrap()
            .stdout,
    );
    assert_eq!(
        (v["vertices"].as_u64(), v["frames"].as_u64()),
        (Some(290), Some(83))
    );
    let r = json_of(
        &dynmesh()
            .arg("eval")
            .arg(&fox)
            .args(["--clip", "Run", "--json"])
            .output()
            .unwrap()
            .stdout,
    );
    assert_eq!(r["frames"], 35);
    // errors name the file
    let bad = dir.join("static.gltf");
    std::fs::write(
        &bad,
        r#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[]}]}"#,
    )
    .unwrap();
    let out = dynmesh().arg("info").arg(&bad).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("static.gltf") && err.contains("no animation"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1);
    let out = dynmesh()
        .arg("info")
        .arg(&fox)
        .args(["--clip", "Jump"])
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("'Survey'"), "lists the clips: {err}");
    let out = dynmesh()
        .arg("info")
        .arg(dir.join("fox.pc2"))
        .args(["--clip", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}

#[test]
fn convert_encode_decode_round_trip_through_every_format() {
    let dir = temp_dir("formats");
    let pc2 = dir.join("fox.pc2");
    dynmesh()
        .args(["demo", "--write"])
        .arg(&pc2)
        .assert()
        .success();
    let info0 = json_of(
        &dynmesh()
            .arg("info")
            .arg(&pc2)
            .arg("--json")
            .output()
            .unwrap()
            .stdout,
    );
    for (out, format) in [
        ("obj_frames", Some("obj")),
        ("off_frames", Some("off")),
        ("ply_frames", Some("ply")),
        ("copy.mdd", None),
        ("copy.dmc", None),
    ] {
        let target = dir.join(out);
        let mut cmd = dynmesh();
        cmd.arg("convert").arg(&pc2).arg(&target);
        if let Some(f) = format {
            cmd.args(["--format", f]);
        }
        cmd.assert().success();
        let mut info = dynmesh();
        info.arg("info").arg(&target).arg("--json");
        if out.ends_with(".mdd") {
            info.arg("--mesh").arg(dir.join("copy.obj"));
        }
        let v = json_of(&info.output().unwrap().stdout);
        for k in [
            "vertices", "frames", "faces", "edges", "bbox_min", "bbox_max",
        ] {
            assert_eq!(v[k], info0[k], "{out}: {k}");
        }
    }
    // lossy encode, then decode to frames
    let dmc = dir.join("lossy.dmc");
    dynmesh()
        .args(["encode"])
        .arg(&pc2)
        .arg("-o")
        .arg(&dmc)
        .args(["--bits", "10", "--predictor", "mvavg"])
        .assert()
        .success();
    let info = json_of(
        &dynmesh()
            .arg("info")
            .arg(&dmc)
            .arg("--json")
            .output()
            .unwrap()
            .stdout,
    );
    assert_eq!(info["dmc"]["coding"], "predictive");
    assert_eq!(info["dmc"]["predictor_set"][0], "mvavg");
    assert!(info["dmc"]["reference_window"]
        .as_u64()
        .is_some_and(|w| w >= 1));
    // a window the format cannot name is refused with the reason
    let out = dynmesh()
        .args(["encode"])
        .arg(&pc2)
        .arg("-o")
        .arg(dir.join("bad_window.dmc"))
        .args(["--reference-window", "300"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("at most 256"), "{err}");
    dynmesh()
        .arg("decode")
        .arg(&dmc)
        .arg("-o")
        .arg(dir.join("decoded"))
        .assert()
        .success();
    assert_eq!(std::fs::read_dir(dir.join("decoded")).unwrap().count(), 83);
}

#[test]
fn bad_input_gives_one_line_errors() {
    let dir = temp_dir("errors");
    let bad = dir.join("bad.dmc");
    std::fs::write(&bad, b"\x89DMC\r\n\x1a\n\x01\x00HEAD").unwrap();
    let obj = dir.join("broken.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let cases: Vec<Vec<String>> = vec![
        vec!["info".into(), bad.display().to_string()],
        vec!["info".into(), obj.display().to_string()],
        vec!["info".into(), dir.join("missing.pc2").display().to_string()],
        vec![
            "decode".into(),
            bad.display().to_string(),
            "-o".into(),
            dir.join("x").display().to_string(),
        ],
        vec![
            "eval".into(),
            obj.display().to_string(),
            "--predictor".into(),
            "bogus".into(),
        ],
        vec![
            "eval".into(),
            obj.display().to_string(),
            "--step".into(),
            "0".into(),
        ],
    ];
    for args in cases {
        let out = dynmesh().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("dynmesh: error: "), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let out = dynmesh().arg("info").arg(&obj).output().unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("broken.obj:4"), "names file and line: {err}");
}

#[test]
fn chicken_info_and_eval_with_every_predictor() {
    let Some(chicken) = common::dataset("chicken_crossing") else {
        return;
    };
    let v = json_of(
        &dynmesh()
            .arg("info")
            .arg(&chicken)
            .arg("--json")
            .output()
            .unwrap()
            .stdout,
    );
    assert_eq!(v["vertices"], 3030);
    assert_eq!(v["frames"], 400);
    assert_eq!(v["triangles"], 5664);
    assert_eq!(v["components"], 41);
    if !common::heavy_tests_enabled("chicken eval") {
        return;
    }
    for p in ["auto", "angle", "mvavg", "elp", "parallelogram", "average"] {
        let out = dynmesh()
            .arg("eval")
            .arg(&chicken)
            .args(["--bits", "12", "--json", "--predictor", p])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{p}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r = json_of(&out.stdout);
        for k in [
            "vertices",
            "frames",
            "triangles",
            "bytes",
            "bytes_connectivity",
            "bpvf",
            "bpvf_geometry",
            "kg",
            "kg_temporal",
            "max_error",
            "max_error_rel",
            "rmse_rel",
            "step",
            "encode_seconds",
            "decode_seconds",
            "predictor_counts",
        ] {
            assert!(!r[k].is_null(), "{p}: field {k} missing");
        }
        let step = r["step"].as_f64().unwrap();
        let bound = r["error_bound"].as_f64().unwrap();
        // one step with the rate-distortion optimisation (the default), half with v1
        assert!(bound == step || bound == step / 2.0, "{p}: bound {bound}");
        assert!(r["max_error"].as_f64().unwrap() <= bound * 1.0001, "{p}");
        let counts: u64 = r["predictor_counts"]
            .as_object()
            .unwrap()
            .values()
            .map(|c| c.as_u64().unwrap())
            .sum();
        assert_eq!(counts, 400, "{p}: every frame counted once");
    }
}

/// `dynmesh info x.dmc | head`: a closed standard output ends the program quietly with
/// success, as `cat` does, never with a panic message.
#[test]
fn a_closed_stdout_ends_quietly() {
    let dir = temp_dir("pipe");
    let dmc = dir.join("fox.dmc");
    dynmesh()
        .arg("encode")
        .arg(common::fox())
        .arg("-o")
        .arg(&dmc)
        .args(["--bits", "8"])
        .assert()
        .success();
    for args in [vec!["info"], vec!["info", "--json"]] {
        // a pipe whose reader is gone before the program starts: its first write fails
        // with a broken pipe, every time
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("dynmesh"))
            .args(&args)
            .arg(&dmc)
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {:?} {err}", out.status);
        assert!(!err.contains("internal error"), "{args:?}: {err}");
    }
}

/// `decode --frames A..B` gives exactly those frames of the full decode, and bad ranges
/// are one-line errors.
#[test]
fn decode_a_range_of_frames() {
    let dir = temp_dir("range");
    let dmc = dir.join("fox.dmc");
    dynmesh()
        .arg("encode")
        .arg(common::fox())
        .arg("-o")
        .arg(&dmc)
        .args(["--keyframe-interval", "7"])
        .assert()
        .success();
    let (full, part) = (dir.join("full.pc2"), dir.join("part.pc2"));
    dynmesh()
        .arg("decode")
        .arg(&dmc)
        .arg("-o")
        .arg(&full)
        .assert()
        .success();
    dynmesh()
        .arg("decode")
        .arg(&dmc)
        .args(["--frames", "9..20", "--threads", "1", "-o"])
        .arg(&part)
        .assert()
        .success();
    let (a, b) = (std::fs::read(&full).unwrap(), std::fs::read(&part).unwrap());
    // PC2: a 32-byte header, then frames of 12 bytes a vertex
    let v = u32::from_le_bytes(a[16..20].try_into().unwrap()) as usize;
    let frame = 12 * v;
    assert_eq!(b.len(), 32 + 11 * frame);
    assert_eq!(&a[32 + 9 * frame..32 + 20 * frame], &b[32..]);
    for bad in ["20..9", "5..5", "0..100000", "x..3", "7"] {
        let out = dynmesh()
            .arg("decode")
            .arg(&dmc)
            .args(["--frames", bad, "-o"])
            .arg(dir.join("bad.pc2"))
            .assert()
            .failure()
            .get_output()
            .stderr
            .clone();
        let err = String::from_utf8(out).unwrap();
        assert!(
            err.contains("--frames") && err.lines().count() == 1,
            "{bad}: {err}"
        );
    }
}

/// A point cache keeps its vertex order by default (`--order vertices`): decoded
/// losslessly, the PC2 is the input's bit for bit and the faces are the input's, in
/// another order; `--order full` keeps the faces' order too.
#[test]
fn point_caches_keep_their_vertex_order_by_default() {
    let dir = temp_dir("order");
    let fixtures = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../testdata/fixtures");
    let pc2 = fixtures.join("quad_and_triangle.pc2");
    // each face's vertex indices (an OBJ may write v/vt/vn)
    let faces = |obj: &PathBuf| {
        let text = std::fs::read_to_string(obj).unwrap();
        text.lines()
            .filter(|l| l.starts_with("f "))
            .map(|l| {
                l.split_whitespace()
                    .skip(1)
                    .map(|t| t.split('/').next().unwrap().parse::<u32>().unwrap())
                    .collect::<Vec<u32>>()
            })
            .collect::<Vec<_>>()
    };
    let input_faces = faces(&fixtures.join("quad_and_triangle.obj"));
    for (order, same_face_order) in [(None, false), (Some("full"), true)] {
        let dmc = dir.join("c.dmc");
        let mut cmd = dynmesh();
        cmd.arg("encode")
            .arg(&pc2)
            .arg("-o")
            .arg(&dmc)
            .arg("--lossless");
        if let Some(o) = order {
            cmd.args(["--order", o]);
        }
        cmd.assert().success();
        let out = dir.join("back.pc2");
        dynmesh()
            .arg("decode")
            .arg(&dmc)
            .arg("-o")
            .arg(&out)
            .assert()
            .success();
        let (a, b) = (std::fs::read(&pc2).unwrap(), std::fs::read(&out).unwrap());
        // the header's sample times may be written differently: compare the frames
        assert_eq!(a[32..], b[32..], "{order:?}: positions");
        let mut got = faces(&dir.join("back.obj"));
        let mut want = input_faces.clone();
        if same_face_order {
            assert_eq!(got, want);
        } else {
            // the same faces as sets of corners
            let norm = |f: &mut Vec<Vec<u32>>| {
                for c in f.iter_mut() {
                    c.sort();
                }
                f.sort();
            };
            norm(&mut got);
            norm(&mut want);
            assert_eq!(got, want);
        }
    }
}

#[test]
fn compressed_gltf_encode_info_decode_eval() {
    let dir = temp_dir("compressed-gltf");
    let fox = common::fox();
    let glb = dir.join("fox.glb");
    let out = dynmesh()
        .arg("encode")
        .arg(&fox)
        .arg("-o")
        .arg(&glb)
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("DYNMESH_vertex_animation stream"), "{err}");
    let info = |p: &std::path::Path| {
        json_of(
            &dynmesh()
                .arg("info")
                .arg(p)
                .arg("--json")
                .output()
                .unwrap()
                .stdout,
        )
    };
    let v = info(&glb);
    assert_eq!(
        (v["vertices"].as_u64(), v["frames"].as_u64()),
        (Some(290), Some(83))
    );
    let s = &v["gltf"]["streams"][0];
    assert_eq!(
        (s["frameCount"].as_u64(), s["frameRate"].as_f64()),
        (Some(83), Some(24.0))
    );
    assert!(s["bytes"].as_u64().unwrap() > 1000);
    assert_eq!(v["baked"]["unwelded_vertices"], 1728);
    // decode to a point cache (the welded vertices) and to a morph-target glTF
    let pc2 = dir.join("fox.pc2");
    dynmesh()
        .arg("decode")
        .arg(&glb)
        .arg("-o")
        .arg(&pc2)
        .assert()
        .success();
    let v = info(&pc2);
    assert_eq!(
        (v["vertices"].as_u64(), v["frames"].as_u64()),
        (Some(290), Some(83))
    );
    let morph = dir.join("morph.glb");
    dynmesh()
        .arg("decode")
        .arg(&glb)
        .arg("-o")
        .arg(&morph)
        .assert()
        .success();
    let v = info(&morph);
    assert_eq!(v["gltf"]["meshes"][0]["primitives"][0]["morph_targets"], 82);
    assert!(std::fs::metadata(&morph).unwrap().len() > 10 * std::fs::metadata(&glb).unwrap().len());
    // a range of frames
    let part = dir.join("part.pc2");
    dynmesh()
        .arg("decode")
        .arg(&glb)
        .args(["-o"])
        .arg(&part)
        .args(["--frames", "10..20"])
        .assert()
        .success();
    assert_eq!(info(&part)["frames"], 10);
    // eval reads the decoded clip; .gltf output, and a point cache as the source
    let r = json_of(
        &dynmesh()
            .arg("eval")
            .arg(&glb)
            .arg("--json")
            .output()
            .unwrap()
            .stdout,
    );
    assert_eq!(r["frames"], 83);
    let gltf = dir.join("fox.gltf");
    dynmesh()
        .arg("encode")
        .arg(&pc2)
        .arg("-o")
        .arg(&gltf)
        .args(["--bits", "10"])
        .assert()
        .success();
    let v = info(&gltf);
    assert_eq!(
        (v["vertices"].as_u64(), v["frames"].as_u64()),
        (Some(290), Some(83))
    );
    // a plain glTF is not a compressed one
    let out = dynmesh()
        .arg("decode")
        .arg(&morph)
        .arg("-o")
        .arg(dir.join("x.pc2"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("morph.glb") && err.contains("dynmesh convert"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
