//! `dynmesh sweep` on the demo's animation: the CSV has a header and one row per
//! (predictor, bits), the JSON and the SVG agree with it, and bad options fail.

use std::path::PathBuf;

use assert_cmd::Command;

fn dynmesh() -> Command {
    Command::cargo_bin("dynmesh").unwrap()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dynmesh-sweep-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn sweep_writes_csv_json_and_svg() {
    let dir = temp_dir("grid");
    let pc2 = dir.join("tube.pc2");
    dynmesh()
        .args(["demo", "--write"])
        .arg(&pc2)
        .assert()
        .success();
    let (csv, svg) = (dir.join("rd.csv"), dir.join("rd.svg"));
    let out = dynmesh()
        .arg("sweep")
        .arg(&pc2)
        .args([
            "--bits",
            "6..7,9",
            "--predictors",
            "elp,mvavg,auto",
            "--json",
        ])
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&svg)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();

    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    for col in [
        "sequence",
        "predictor",
        "bits",
        "step",
        "bytes",
        "bpvf",
        "bpvf_geometry",
        "kg",
        "kg_temporal",
        "max_error",
        "rmse_rel",
        "predictor_counts",
        "encode_seconds",
        "decode_seconds",
        "noise_gain",
    ] {
        assert!(header.contains(&col), "no column {col} in {header:?}");
    }
    assert_eq!(lines.len(), 1 + 3 * 3, "{text}");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut seen = Vec::new();
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), header.len(), "{l}");
        assert_eq!(f[col("sequence")], "tube");
        let bits: u32 = f[col("bits")].parse().unwrap();
        let step: f64 = f[col("step")].parse().unwrap();
        let max_error: f64 = f[col("max_error")].parse().unwrap();
        let bound: f64 = f[col("error_bound")].parse().unwrap();
        assert!(bound > 0.0 && bound <= step * 1.0001, "{l}");
        assert!(max_error <= bound * 1.0001 + 1e-6, "{l}");
        let noise = f[col("noise_gain")];
        // the noise analysis is made for single predictors only
        assert_eq!(noise.is_empty(), f[col("predictor")] == "auto", "{l}");
        seen.push((f[col("predictor")].to_string(), bits));
    }
    for p in ["elp", "mvavg", "auto"] {
        for b in [6, 7, 9] {
            assert!(seen.contains(&(p.to_string(), b)), "missing {p} at {b}");
        }
    }

    let json: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 9);
    assert!(json[0]["kg"].as_f64().unwrap() > 0.0);

    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.starts_with("<svg"));
    assert_eq!(svg.matches("<polyline").count(), 3);
    assert!(svg.contains("auto (per frame)") && svg.contains("KG error"));
}

#[test]
fn sweep_rejects_bad_options() {
    let dir = temp_dir("bad");
    let pc2 = dir.join("tube.pc2");
    dynmesh()
        .args(["demo", "--write"])
        .arg(&pc2)
        .assert()
        .success();
    for args in [
        ["--bits", "9..6"],
        ["--predictors", "nope"],
        ["--kg", "famc"],
    ] {
        dynmesh()
            .arg("sweep")
            .arg(&pc2)
            .args(args)
            .assert()
            .failure();
    }
}
