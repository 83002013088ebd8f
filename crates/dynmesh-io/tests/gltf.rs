//! glTF baking against independently computed positions, output round trips, errors,
//! and every shared glTF data set.
//!
//! The references in `testdata/gltf/*.ref.json` come from
//! `tests/gltf_reference/make_reference.py` (numpy, run by hand; these tests need no
//! Python). Files of `../shared/datasets` are skipped with a note when absent (a failure
//! under `CI=true`); the sweep over every data set runs in release builds only.

use std::path::{Path, PathBuf};
use std::time::Instant;

use dynmesh_io::gltf::{self, BakeOptions, GltfFile};
use dynmesh_io::{read_sequence, ErrorKind, ReadOptions};
use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn datasets_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/datasets")
}

fn dataset_file(rel: &str) -> Option<PathBuf> {
    let p = datasets_dir().join(rel);
    if p.is_file() {
        return Some(p);
    }
    let msg = format!("dataset file {} is absent", p.display());
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("{msg} (CI=true: missing datasets are failures)");
    }
    eprintln!("note: {msg}; skipping");
    None
}

fn fox() -> PathBuf {
    root().join("assets/fox/Fox.glb")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dynmesh-io-gltf-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bake_matches_the_numpy_reference() {
    let dir = root().join("testdata/gltf");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".ref.json"))
        .collect();
    names.sort();
    assert!(names.len() >= 7, "references missing in {}", dir.display());
    for refp in names {
        let r: Value = serde_json::from_slice(&std::fs::read(&refp).unwrap()).unwrap();
        let rel = r["file"].as_str().unwrap();
        let path = if r["in_datasets"].as_bool().unwrap() {
            match dataset_file(rel) {
                Some(p) => p,
                None => continue,
            }
        } else {
            root().join(rel)
        };
        let times: Vec<f64> = r["times"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_f64().unwrap())
            .collect();
        let opts = BakeOptions {
            clip: Some(r["clip"].to_string()),
            times: Some(times.clone()),
            ..Default::default()
        };
        let clip = gltf::read_gltf_clip(&path, &opts).unwrap();
        let n = clip.unwelded_vertex_count();
        assert_eq!(n as u64, r["vertex_count"].as_u64().unwrap(), "{rel}");
        let split = clip.split_positions(&clip.sequence);
        let verts: Vec<usize> = r["vertices"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let frames = r["positions"].as_array().unwrap();
        // tolerance: 1e-4 of the bounding-box diagonal of the reference
        let all: Vec<f64> = frames
            .iter()
            .flat_map(|f| f.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect();
        let diag = (0..3)
            .map(|k| {
                let c = all.iter().skip(k).step_by(3);
                let lo = c.clone().copied().fold(f64::INFINITY, f64::min);
                let hi = c.copied().fold(f64::NEG_INFINITY, f64::max);
                (hi - lo).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        let tol = 1e-4 * diag.max(1e-9);
        let mut worst = 0.0f64;
        for (fi, f) in frames.iter().enumerate() {
            let f = f.as_array().unwrap();
            for (j, &v) in verts.iter().enumerate() {
                for k in 0..3 {
                    let want = f[j * 3 + k].as_f64().unwrap();
                    let got = f64::from(split[fi * n * 3 + v * 3 + k]);
                    worst = worst.max((want - got).abs());
                    assert!(
                        (want - got).abs() <= tol,
                        "{}: t = {} vertex {v} coord {k}: baked {got}, reference {want} (tolerance {tol})",
                        refp.display(),
                        times[fi]
                    );
                }
            }
        }
        eprintln!(
            "{}: {} times, {} vertices checked, worst error {worst:.3e} (diagonal {diag:.3})",
            refp.file_name().unwrap().to_string_lossy(),
            times.len(),
            verts.len()
        );
    }
}

#[test]
fn fox_welds_1728_vertices_to_290_for_every_clip() {
    let file = GltfFile::open(&fox()).unwrap();
    let s = gltf::summary(&file).unwrap();
    let names: Vec<&str> = s.clips.iter().map(|c| c.name.as_deref().unwrap()).collect();
    assert_eq!(names, ["Survey", "Walk", "Run"]);
    assert_eq!(
        s.clips.iter().map(|c| c.keys).collect::<Vec<_>>(),
        [83, 18, 25]
    );
    assert_eq!(s.meshes[0].primitives, vec![(1728, 576, 0)]);
    assert_eq!(s.skins, vec![(None, 24)]);
    // Survey and Walk are keyed uniformly at 24 Hz (one frame per key); the 25 keys of
    // Run are not uniform, so it is sampled at 30 fps (1.158 s: 35 frames)
    for (i, frames) in [(0, 83), (1, 18), (2, 35)] {
        let c = gltf::bake(
            &file,
            &BakeOptions {
                clip: Some(i.to_string()),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(c.unwelded_vertex_count(), 1728);
        assert_eq!(c.sequence.vertex_count(), 290, "clip {i}");
        assert_eq!(c.sequence.frame_count(), frames);
        assert_eq!(c.sequence.connectivity().face_count(), 576);
        // every welded vertex is used, and the UV seams are still in the output data
        let mut used = vec![false; 290];
        c.split_map.iter().for_each(|&w| used[w as usize] = true);
        assert!(used.iter().all(|&u| u));
        assert_eq!(c.primitives[0].attributes[0].semantic, "TEXCOORD_0");
    }
    // by name, too
    let walk = gltf::bake(
        &file,
        &BakeOptions {
            clip: Some("Walk".into()),
            fps: Some(48.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(walk.clip_name, "Walk");
    assert_eq!(walk.sequence.frame_count(), 35); // 0.7083 s at 48 fps
}

/// Checks a written glTF structurally and returns its JSON.
fn check_structure(bytes: &[u8]) -> Value {
    let (json, bin): (Vec<u8>, Option<Vec<u8>>) = if bytes.starts_with(b"glTF") {
        let total = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
        assert_eq!(total, bytes.len(), "GLB length field");
        let jl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        assert_eq!(&bytes[16..20], b"JSON");
        assert_eq!(jl % 4, 0, "JSON chunk padded");
        let b0 = 20 + jl;
        let bl = u32::from_le_bytes(bytes[b0..b0 + 4].try_into().unwrap()) as usize;
        assert_eq!(&bytes[b0 + 4..b0 + 8], b"BIN\0");
        assert_eq!(bl % 4, 0);
        assert_eq!(b0 + 8 + bl, bytes.len());
        (bytes[20..b0].to_vec(), Some(bytes[b0 + 8..].to_vec()))
    } else {
        (bytes.to_vec(), None)
    };
    // the gltf crate reads and validates it
    let g = ::gltf::Gltf::from_slice(bytes).expect("the gltf crate accepts the output");
    let v: Value = serde_json::from_slice(&json).unwrap();
    let blen = v["buffers"][0]["byteLength"].as_u64().unwrap() as usize;
    if let Some(bin) = &bin {
        assert_eq!(bin.len(), blen);
    }
    for view in v["bufferViews"].as_array().unwrap() {
        let off = view["byteOffset"].as_u64().unwrap() as usize;
        assert_eq!(off % 4, 0, "aligned view");
        assert!(off + view["byteLength"].as_u64().unwrap() as usize <= blen);
    }
    // POSITION min/max are exact
    let file = GltfFile::from_bytes(bytes, Path::new("out")).unwrap();
    for mesh in g.document.meshes() {
        for p in mesh.primitives() {
            let mut accs = vec![p.get(&::gltf::Semantic::Positions).unwrap()];
            accs.extend(p.morph_targets().map(|t| t.positions().unwrap()));
            for a in accs {
                let data = file.read_f64(&a, "test").unwrap();
                let j = &v["accessors"][a.index()];
                for k in 0..3 {
                    let lo = data
                        .iter()
                        .skip(k)
                        .step_by(3)
                        .copied()
                        .fold(f64::INFINITY, f64::min);
                    let hi = data
                        .iter()
                        .skip(k)
                        .step_by(3)
                        .copied()
                        .fold(f64::NEG_INFINITY, f64::max);
                    // written as f32: compare as f32
                    assert_eq!(j["min"][k].as_f64().unwrap() as f32, lo as f32);
                    assert_eq!(j["max"][k].as_f64().unwrap() as f32, hi as f32);
                }
            }
        }
    }
    v
}

#[test]
fn gltf_output_keeps_attributes_and_plays_the_frames() {
    let dir = temp_dir("out");
    let clip = gltf::read_gltf_clip(&fox(), &BakeOptions::default()).unwrap();
    for name in ["fox.glb", "fox.gltf"] {
        let out = dir.join(name);
        gltf::write_gltf(&out, &clip.sequence, Some(&clip)).unwrap();
        let v = check_structure(&std::fs::read(&out).unwrap());
        let prim = &v["meshes"][0]["primitives"][0];
        assert!(prim["attributes"]["TEXCOORD_0"].is_u64());
        assert!(prim["attributes"].get("NORMAL").is_none());
        assert_eq!(prim["material"], 0);
        assert_eq!(v["materials"].as_array().unwrap().len(), 1);
        assert_eq!(prim["targets"].as_array().unwrap().len(), 82);
        assert_eq!(v["animations"][0]["samplers"][0]["interpolation"], "STEP");
        assert!(v["asset"]["copyright"]
            .as_str()
            .unwrap()
            .contains("PixelMannen"));
        // images embedded in the source are carried over
        if let Some(imgs) = v["images"].as_array() {
            for i in imgs {
                assert!(i.get("bufferView").is_some() || i.get("uri").is_some());
            }
        }
        // baking the output again gives the same frames
        let back = gltf::read_gltf_clip(&out, &BakeOptions::default()).unwrap();
        assert_eq!(back.unwelded_vertex_count(), 1728);
        assert_eq!(back.sequence.vertex_count(), 290);
        assert_eq!(back.sequence.frame_count(), 83);
        let a = clip.split_positions(&clip.sequence);
        let b = back.split_positions(&back.sequence);
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "{name}: re-baked frames differ by {worst}");
        assert_eq!(back.times, clip.times);
    }
    // geometry only, through write_sequence (any source)
    let out = dir.join("plain.glb");
    dynmesh_io::write_sequence(
        &out,
        &clip.sequence,
        dynmesh_io::OutputFormat::Gltf { binary: true },
    )
    .unwrap();
    let v = check_structure(&std::fs::read(&out).unwrap());
    assert!(v.get("materials").is_none());
    let back = read_sequence(&out, &ReadOptions::default()).unwrap();
    assert_eq!(back.vertex_count(), 290);
    assert_eq!(back.frame_count(), 83);
    assert_eq!(back.connectivity(), clip.sequence.connectivity());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The synthetic file with one part of its JSON changed.
fn broken(edit: impl FnOnce(&mut Value)) -> (PathBuf, PathBuf) {
    let src = root().join("testdata/gltf/interp.gltf");
    let mut v: Value = serde_json::from_slice(&std::fs::read(src).unwrap()).unwrap();
    edit(&mut v);
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let d = temp_dir(&format!(
        "err{}",
        N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let p = d.join("broken.gltf");
    std::fs::write(&p, serde_json::to_vec(&v).unwrap()).unwrap();
    (p, d)
}

#[test]
fn broken_files_give_clear_errors() {
    let bake = |p: &Path| gltf::read_gltf_clip(p, &BakeOptions::default()).unwrap_err();
    // no animation
    let (p, d) = broken(|v| {
        v.as_object_mut().unwrap().remove("animations");
    });
    let e = bake(&p);
    assert_eq!(e.kind(), ErrorKind::NoAnimation);
    assert!(
        e.to_string().contains("broken.gltf") && e.to_string().contains("no animation"),
        "{e}"
    );
    std::fs::remove_dir_all(d).unwrap();
    // no mesh in the scene
    let (p, d) = broken(|v| {
        v["scenes"][0]["nodes"] = serde_json::json!([0]);
    });
    let e = bake(&p);
    assert_eq!(e.kind(), ErrorKind::NoMesh, "{e}");
    assert!(e.to_string().contains("no mesh"), "{e}");
    std::fs::remove_dir_all(d).unwrap();
    // an accessor running past its buffer view
    let (p, d) = broken(|v| {
        v["accessors"][0]["count"] = serde_json::json!(800);
    });
    let e = bake(&p);
    assert!(
        e.to_string().contains("broken.gltf") && e.to_string().contains("accessor 0 (POSITION"),
        "{e}"
    );
    std::fs::remove_dir_all(d).unwrap();
    // a buffer shorter than declared
    let (p, d) = broken(|v| {
        v["buffers"][0]["byteLength"] = serde_json::json!(100000);
    });
    assert_eq!(bake(&p).kind(), ErrorKind::Truncated);
    std::fs::remove_dir_all(d).unwrap();
    // an index out of range, a joint out of range
    let (p, d) = broken(|v| {
        v["skins"][0]["joints"] = serde_json::json!([1]);
        v["skins"][0]
            .as_object_mut()
            .unwrap()
            .remove("inverseBindMatrices");
    });
    let e = bake(&p);
    assert!(e.to_string().contains("joint 1"), "{e}");
    std::fs::remove_dir_all(d).unwrap();
    // an unknown clip and mesh
    let p = root().join("testdata/gltf/interp.gltf");
    let e = gltf::read_gltf_clip(
        &p,
        &BakeOptions {
            clip: Some("nope".into()),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("'mixed'"), "{e}");
    let e = gltf::read_gltf_clip(
        &p,
        &BakeOptions {
            mesh: Some("nope".into()),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("'skinned'"), "{e}");
    // one mesh, one primitive
    let c = gltf::read_gltf_clip(
        &p,
        &BakeOptions {
            mesh: Some("static:0".into()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(c.unwelded_vertex_count(), 8);
    // truncated and garbage files never panic
    let bytes = std::fs::read(fox()).unwrap();
    let d = temp_dir("trunc");
    for cut in [0, 11, 12, 20, 100, 1000, bytes.len() / 2, bytes.len() - 1] {
        let p = d.join("cut.glb");
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let e = gltf::read_gltf_clip(&p, &BakeOptions::default()).unwrap_err();
        assert!(e.to_string().contains("cut.glb"), "{e}");
    }
    let mut rng = 0x1234_5678_9abc_def0u64;
    for _ in 0..300 {
        let mut b = bytes.clone();
        for _ in 0..4 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            let i = (rng % b.len() as u64) as usize;
            b[i] = (rng >> 32) as u8;
        }
        if let Ok(f) = GltfFile::from_bytes(&b, Path::new("m.glb")) {
            let _ = gltf::bake(
                &f,
                &BakeOptions {
                    fps: Some(4.0),
                    ..Default::default()
                },
            );
        }
    }
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn every_shared_gltf_bakes_to_sane_motion() {
    if cfg!(debug_assertions) && std::env::var("DYNMESH_DATASET_TESTS_DEBUG").as_deref() != Ok("1")
    {
        eprintln!("note: glTF dataset sweep skipped in a debug build; run `cargo test --release`");
        return;
    }
    let files = [
        ("gltf_fox/original/Fox.glb", 1728),
        ("gltf_cesiumman/original/CesiumMan.glb", 3273),
        ("gltf_morphstresstest/original/MorphStressTest.gltf", 1528),
        ("gltf_simpleskin/original/SimpleSkin.gltf", 10),
        ("gltf_riggedsimple/original/RiggedSimple.glb", 160),
        ("gltf_horse_rome_blender/original/Horse.glb", 2952),
        ("gltf_flamingo_rome/original/Flamingo.glb", 337),
        ("gltf_parrot_rome/original/Parrot.glb", 497),
        ("gltf_stork_rome/original/Stork.glb", 358),
        ("gltf_brainstem/original/BrainStem.glb", 34159),
        ("gltf_wolf_unknown/original/wolf.glb", 1952),
        ("gltf_robot_expressive/original/RobotExpressive.glb", 7214),
    ];
    for (rel, vertices) in files {
        let Some(p) = dataset_file(rel) else { continue };
        let file = GltfFile::open(&p).unwrap();
        let clips = gltf::summary(&file).unwrap().clips.len();
        for c in 0..clips {
            let t = Instant::now();
            let clip = gltf::bake(
                &file,
                &BakeOptions {
                    clip: Some(c.to_string()),
                    ..Default::default()
                },
            )
            .unwrap_or_else(|e| panic!("{e}"));
            let secs = t.elapsed().as_secs_f64();
            let s = &clip.sequence;
            assert_eq!(clip.unwelded_vertex_count(), vertices, "{rel}");
            assert!(s.vertex_count() <= vertices && s.vertex_count() > 0);
            assert!(s.frame_count() > 1, "{rel} clip {c}");
            let (lo, hi) = s.bounding_box();
            let diag = (0..3)
                .map(|k| f64::from(hi[k] - lo[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(diag > 0.0 && diag.is_finite());
            let f0 = s.frame(0);
            let motion = (1..s.frame_count())
                .map(|f| {
                    s.frame(f)
                        .iter()
                        .zip(f0)
                        .map(|(a, b)| f64::from((a - b).abs()))
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max);
            assert!(motion > 1e-3 * diag, "{rel} clip {c}: no motion ({motion})");
            eprintln!(
                "{rel} clip {c} '{}': {} -> {} vertices, {} frames, bake {:.3} s, motion {:.3} of diagonal {:.3}",
                clip.clip_name,
                vertices,
                s.vertex_count(),
                s.frame_count(),
                secs,
                motion,
                diag
            );
        }
    }
}
