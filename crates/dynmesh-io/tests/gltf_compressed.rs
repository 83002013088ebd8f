//! The compressed glTF (`DYNMESH_vertex_animation`): a generated two-primitive file and
//! the Fox round trip (positions within the stream's error bound, attributes and
//! materials kept, the extension's JSON against its schema), malformed extensions give
//! errors, and every shared glTF clip (release builds only).

use std::path::{Path, PathBuf};

use dynmesh::{EncodeOptions, Quantisation};
use dynmesh_io::gltf::{self, compressed, BakeOptions, BakedClip, GltfFile};
use serde_json::{json, Value};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fox() -> PathBuf {
    root().join("assets/fox/Fox.glb")
}

fn bits(b: u32) -> EncodeOptions {
    EncodeOptions {
        quantisation: Quantisation::Bits(b),
        ..EncodeOptions::default()
    }
}

/// A GLB of `json` and `bin`.
fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut js = serde_json::to_vec(json).unwrap();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + js.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend((js.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&js);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

/// A small glTF made here: mesh 0, a 4 x 2 grid bent by an animated morph target, with
/// vertex 1 copied along a UV seam (vertex 8) and one triangle that welding makes
/// degenerate; mesh 1, one triangle on a node whose translation is animated. Two
/// materials, UVs on both; 11 keys over one second (10 fps).
fn tiny_gltf() -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut add = |data: Vec<u8>, acc: Value| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": data.len()}));
        bin.extend(data);
        let mut a = acc;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let bounds = |v: &[f32], n: usize| {
        let lo: Vec<f32> = (0..n)
            .map(|k| {
                v.iter()
                    .skip(k)
                    .step_by(n)
                    .copied()
                    .fold(f32::INFINITY, f32::min)
            })
            .collect();
        let hi: Vec<f32> = (0..n)
            .map(|k| {
                v.iter()
                    .skip(k)
                    .step_by(n)
                    .copied()
                    .fold(f32::NEG_INFINITY, f32::max)
            })
            .collect();
        (lo, hi)
    };
    let mut pos = Vec::new();
    let mut uv = Vec::new();
    for y in 0..2 {
        for x in 0..4 {
            pos.extend([x as f32, y as f32, 0.0]);
            uv.extend([x as f32 / 3.0, y as f32]);
        }
    }
    pos.extend([1.0, 0.0, 0.0]); // vertex 8: a seam copy of vertex 1
    uv.extend([0.9, 0.1]);
    let (lo, hi) = bounds(&pos, 3);
    add(
        f32s(&pos),
        json!({"componentType": 5126, "count": 9, "type": "VEC3", "min": lo, "max": hi}),
    );
    add(
        f32s(&uv),
        json!({"componentType": 5126, "count": 9, "type": "VEC2"}),
    );
    let idx: Vec<u32> = vec![
        0, 1, 5, 0, 5, 4, // quad 0
        8, 2, 6, 8, 6, 5, // quad 1, through the seam copy
        2, 3, 7, 2, 7, 6, // quad 2
        1, 8, 5, // degenerate once 1 and 8 are welded
    ];
    let n_idx = idx.len();
    add(
        idx.iter().flat_map(|i| i.to_le_bytes()).collect(),
        json!({"componentType": 5125, "count": n_idx, "type": "SCALAR"}),
    );
    let target: Vec<f32> = (0..9)
        .flat_map(|v| {
            let x = pos[v * 3];
            [0.1 * x, 0.0, (x * 1.3).sin()]
        })
        .collect();
    let (lo, hi) = bounds(&target, 3);
    add(
        f32s(&target),
        json!({"componentType": 5126, "count": 9, "type": "VEC3", "min": lo, "max": hi}),
    );
    let times: Vec<f32> = (0..11).map(|k| k as f32 / 10.0).collect();
    add(
        f32s(&times),
        json!({"componentType": 5126, "count": 11, "type": "SCALAR", "min": [0.0], "max": [1.0]}),
    );
    let weights: Vec<f32> = times.iter().map(|t| (t * 3.0).sin()).collect();
    add(
        f32s(&weights),
        json!({"componentType": 5126, "count": 11, "type": "SCALAR"}),
    );
    let pos1 = [0.0f32, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0];
    let (lo, hi) = bounds(&pos1, 3);
    add(
        f32s(&pos1),
        json!({"componentType": 5126, "count": 3, "type": "VEC3", "min": lo, "max": hi}),
    );
    add(
        f32s(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]),
        json!({"componentType": 5126, "count": 3, "type": "VEC2"}),
    );
    let tr: Vec<f32> = times
        .iter()
        .flat_map(|t| [0.0, 0.5 * t * t, 0.2 * t])
        .collect();
    add(
        f32s(&tr),
        json!({"componentType": 5126, "count": 11, "type": "VEC3"}),
    );
    let doc = json!({
        "asset": {"version": "2.0", "copyright": "made by the test"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0, "name": "grid"}, {"mesh": 1, "name": "tri"}],
        "meshes": [
            {"name": "grid", "weights": [0.0], "primitives": [{
                "attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0,
                "targets": [{"POSITION": 3}]}]},
            {"name": "tri", "primitives": [{
                "attributes": {"POSITION": 6, "TEXCOORD_0": 7}, "material": 1}]}
        ],
        "materials": [
            {"name": "red", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.0, 0.0, 1.0]}},
            {"name": "blue", "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 1.0, 1.0]}}
        ],
        "animations": [{"name": "wave", "samplers": [
            {"input": 4, "output": 5, "interpolation": "LINEAR"},
            {"input": 4, "output": 8, "interpolation": "LINEAR"}],
            "channels": [
                {"sampler": 0, "target": {"node": 0, "path": "weights"}},
                {"sampler": 1, "target": {"node": 1, "path": "translation"}}]}],
        "buffers": [{"byteLength": bin.len().div_ceil(4) * 4}],
        "bufferViews": views,
        "accessors": accessors,
    });
    glb(&doc, &bin)
}

/// The JSON chunk of a GLB.
fn json_of(bytes: &[u8]) -> Value {
    let jl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + jl]).unwrap()
}

/// Checks `value` against the extension's JSON schema (the subset it uses: type,
/// required, additionalProperties, minimum, exclusiveMinimum).
fn check_schema(value: &Value) {
    let path = root().join(
        "spec/extensions/DYNMESH_vertex_animation/primitive.DYNMESH_vertex_animation.schema.json",
    );
    let schema: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let obj = value.as_object().expect("the extension is an object");
    for r in schema["required"].as_array().unwrap() {
        assert!(
            obj.contains_key(r.as_str().unwrap()),
            "{r} missing: {value}"
        );
    }
    let props = schema["properties"].as_object().unwrap();
    for (k, v) in obj {
        let Some(p) = props.get(k) else {
            assert!(
                k == "extensions" || k == "extras",
                "{k} is not a property of the schema"
            );
            continue;
        };
        match p["type"].as_str() {
            Some("integer") => assert!(v.is_u64(), "{k} = {v} is not an integer"),
            Some("number") => assert!(v.is_number(), "{k} = {v} is not a number"),
            _ => {}
        }
        if let Some(m) = p["minimum"].as_f64() {
            assert!(v.as_f64().unwrap() >= m, "{k} = {v} below {m}");
        }
        if let Some(m) = p["exclusiveMinimum"].as_f64() {
            assert!(v.as_f64().unwrap() > m, "{k} = {v} not above {m}");
        }
    }
}

/// Everything the contract says of a compressed file `bytes` made from `clip`, with
/// positions within `bound` of the clip's.
fn check_compressed(bytes: &[u8], clip: &BakedClip, bound: f64) -> BakedClip {
    let v = json_of(bytes);
    let g = ::gltf::Gltf::from_slice(bytes).expect("the gltf crate accepts the output");
    assert!(v["extensionsUsed"]
        .as_array()
        .unwrap()
        .contains(&json!(compressed::EXTENSION)));
    assert!(v
        .get("extensionsRequired")
        .and_then(Value::as_array)
        .is_none_or(|r| !r.contains(&json!(compressed::EXTENSION))));
    assert!(v.get("animations").is_none(), "no animation is written");
    let file = GltfFile::from_bytes(bytes, Path::new("out.glb")).unwrap();
    let prims: Vec<_> = g.document.meshes().flat_map(|m| m.primitives()).collect();
    assert_eq!(prims.len(), clip.primitives.len());
    for (p, src) in prims.iter().zip(&clip.primitives) {
        assert_eq!(p.mode(), ::gltf::mesh::Mode::Triangles);
        assert_eq!(p.morph_targets().len(), 0, "no morph targets");
        let pj = &v["meshes"][0]["primitives"][p.index()];
        let ext = &pj["extensions"][compressed::EXTENSION];
        check_schema(ext);
        // vertexMap: SCALAR UNSIGNED_INT, one per POSITION, every stream vertex named
        let vm = &v["accessors"][ext["vertexMap"].as_u64().unwrap() as usize];
        assert_eq!(
            (vm["type"].as_str(), vm["componentType"].as_u64()),
            (Some("SCALAR"), Some(5125))
        );
        let pos = p.get(&::gltf::Semantic::Positions).unwrap();
        assert_eq!(vm["count"].as_u64().unwrap() as usize, pos.count());
        assert_eq!(pos.count() as u32, src.vertex_count);
        let map = file
            .read_u32(
                &g.document
                    .accessors()
                    .nth(ext["vertexMap"].as_u64().unwrap() as usize)
                    .unwrap(),
                "vertexMap",
            )
            .unwrap();
        let n = *map.iter().max().unwrap() as usize + 1;
        let mut seen = vec![false; n];
        map.iter().for_each(|&m| seen[m as usize] = true);
        assert!(seen.iter().all(|&s| s), "every stream vertex appears");
        // the stream decodes with the primitive's faces, and POSITION is its frame 0
        let view = g
            .document
            .views()
            .nth(ext["bufferView"].as_u64().unwrap() as usize)
            .unwrap();
        let stream = &file.buffers[0][view.offset()..view.offset() + view.length()];
        let idx = file.read_u32(&p.indices().unwrap(), "indices").unwrap();
        let tris: Vec<[u32; 3]> = idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let faces = dynmesh::Connectivity::from_triangles(&compressed::stream_faces(&tris, &map));
        let seq = compressed::decode_stream(stream, &faces, &Default::default()).unwrap();
        // format 1.1 with external connectivity: the faces are not stored again
        assert_eq!(dynmesh::inspect(stream).unwrap().0, 0x0101);
        let dec = dynmesh::Decoder::with_connectivity(stream, &Default::default(), faces.clone())
            .unwrap();
        assert_eq!(
            dec.header().connectivity,
            dynmesh::ConnectivityCoding::External
        );
        assert!(dynmesh::decode(stream, &Default::default()).is_err());
        assert_eq!(seq.vertex_count(), n);
        assert_eq!(
            seq.frame_count() as u64,
            ext["frameCount"].as_u64().unwrap()
        );
        let p0 = file.read_f64(&pos, "POSITION").unwrap();
        for (i, &m) in map.iter().enumerate() {
            for k in 0..3 {
                assert_eq!(p0[i * 3 + k] as f32, seq.frame(0)[m as usize * 3 + k]);
            }
        }
        // the attributes and the material are the source's
        for a in &src.attributes {
            let acc = p
                .attributes()
                .find(|(s, _)| s.to_string() == a.semantic)
                .unwrap()
                .1;
            let got = file.read_f64(&acc, "attribute").unwrap();
            assert!(
                got.iter().zip(&a.data).all(|(x, y)| *x as f32 == *y),
                "{}",
                a.semantic
            );
        }
        assert_eq!(p.material().index(), src.material);
    }
    // read back: the same frames within the bound, on the unwelded vertices
    let back = gltf::bake(&file, &BakeOptions::default()).unwrap();
    assert_eq!(back.unwelded_vertex_count(), clip.unwelded_vertex_count());
    assert_eq!(back.times.len(), clip.times.len());
    let a = clip.split_positions(&clip.sequence);
    let b = back.split_positions(&back.sequence);
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| f64::from((x - y).abs()))
        .fold(0.0, f64::max);
    assert!(
        worst <= bound * 1.0001,
        "worst error {worst} above the bound {bound}"
    );
    // the same materials and image bytes (images' buffer views are renumbered)
    let (ma, mb) = (
        back.materials.as_ref().unwrap(),
        clip.materials.as_ref().unwrap(),
    );
    assert_eq!(ma.json.get("materials"), mb.json.get("materials"));
    assert_eq!(ma.json.get("textures"), mb.json.get("textures"));
    assert_eq!(ma.image_data, mb.image_data);
    assert_eq!(ma.copyright, mb.copyright);
    back
}

/// Encodes `clip` stream by stream and returns the file and the largest error bound.
fn compress(clip: &BakedClip, b: u32) -> (Vec<u8>, f64) {
    let streams =
        compressed::primitive_streams(clip, &clip.sequence, Path::new("out.glb")).unwrap();
    let opts = compressed::stream_options(&bits(b), &clip.sequence);
    let mut bound = 0.0f64;
    let encoded: Vec<Vec<u8>> = streams
        .iter()
        .map(|s| {
            let (bytes, stats) = dynmesh::Encoder::new(&opts).encode(&s.sequence).unwrap();
            bound = bound.max(stats.error_bound);
            bytes
        })
        .collect();
    let bytes =
        compressed::compressed_gltf_bytes(clip, &streams, &encoded, true, Path::new("out.glb"))
            .unwrap();
    (bytes, bound)
}

#[test]
fn a_generated_gltf_round_trips_compressed() {
    let src = tiny_gltf();
    let file = GltfFile::from_bytes(&src, Path::new("tiny.glb")).unwrap();
    let clip = gltf::bake(&file, &BakeOptions::default()).unwrap();
    assert_eq!(clip.sequence.frame_count(), 11);
    assert_eq!(clip.sequence.frame_rate(), Some(10.0));
    // 9 + 3 vertices, the seam copy welded: 11; the degenerate triangle left out
    assert_eq!(clip.sequence.vertex_count(), 11);
    assert_eq!(clip.sequence.connectivity().face_count(), 6 + 1);
    let streams = compressed::primitive_streams(&clip, &clip.sequence, Path::new("x")).unwrap();
    assert_eq!(streams.len(), 2);
    assert_eq!(streams[0].vertex_map, vec![0, 1, 2, 3, 4, 5, 6, 7, 1]);
    assert_eq!(streams[0].sequence.connectivity().face_count(), 6);
    assert_eq!(streams[1].vertex_map, vec![0, 1, 2]);
    for b in [8, 12, 16] {
        let (bytes, bound) = compress(&clip, b);
        let back = check_compressed(&bytes, &clip, bound);
        assert_eq!(back.sequence.frame_rate(), Some(10.0));
        // and again: a compressed file re-encodes, and decodes to a morph-target glTF
        let again =
            compressed::compress_clip(&back, &bits(b), false, Path::new("again.gltf")).unwrap();
        let f2 = GltfFile::from_bytes(&again, Path::new("again.gltf")).unwrap();
        assert_eq!(
            gltf::bake(&f2, &BakeOptions::default())
                .unwrap()
                .sequence
                .frame_count(),
            11
        );
        let morph =
            gltf::gltf_bytes(&back.sequence, Some(&back), true, Path::new("m.glb")).unwrap();
        let m = gltf::bake(
            &GltfFile::from_bytes(&morph, Path::new("m.glb")).unwrap(),
            &BakeOptions::default(),
        )
        .unwrap();
        assert_eq!(m.sequence.frame_count(), 11);
        assert_eq!(
            json_of(&morph)["meshes"][0]["primitives"][0]["targets"]
                .as_array()
                .unwrap()
                .len(),
            10
        );
    }
    // the clip is chosen when baking, not again when reading
    let (bytes, _) = compress(&clip, 12);
    let f = GltfFile::from_bytes(&bytes, Path::new("c.glb")).unwrap();
    let e = gltf::bake(
        &f,
        &BakeOptions {
            clip: Some("1".into()),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("holds one decoded clip"), "{e}");
}

#[test]
fn the_fox_compressed_is_a_tenth_of_its_morph_targets() {
    let file = GltfFile::open(&fox()).unwrap();
    for c in 0..3 {
        let clip = gltf::bake(
            &file,
            &BakeOptions {
                clip: Some(c.to_string()),
                ..Default::default()
            },
        )
        .unwrap();
        let streams = compressed::primitive_streams(&clip, &clip.sequence, Path::new("x")).unwrap();
        // one primitive: the stream is the bake's sequence itself, faces and all
        assert_eq!(streams.len(), 1);
        assert_eq!(streams[0].sequence, clip.sequence);
        assert_eq!(streams[0].vertex_map, clip.split_map);
        let (bytes, bound) = compress(&clip, 12);
        let back = check_compressed(&bytes, &clip, bound);
        let morph =
            gltf::gltf_bytes(&back.sequence, Some(&back), true, Path::new("m.glb")).unwrap();
        // both files hold the same texture and the 1728 split vertices' positions, UVs
        // and indices; the shortest clip (Walk, 18 frames) is under a fifth
        let image: usize = clip
            .materials
            .as_ref()
            .unwrap()
            .image_data
            .iter()
            .flatten()
            .map(Vec::len)
            .sum();
        eprintln!(
            "Fox clip {c} '{}': compressed {} bytes, morph targets {}, the texture {image}",
            clip.clip_name,
            bytes.len(),
            morph.len()
        );
        assert!(
            bytes.len() * 5 <= morph.len(),
            "clip {c}: {} against {}",
            bytes.len(),
            morph.len()
        );
        if c == 0 {
            // the default clip, Survey: the whole file too
            assert!(
                bytes.len() * 10 <= morph.len(),
                "{} against {}",
                bytes.len(),
                morph.len()
            );
        }
    }
}

/// An edit of a file's JSON.
type Edit = dyn FnOnce(&mut Value);

fn ext(v: &mut Value) -> &mut Value {
    &mut v["meshes"][0]["primitives"][0]["extensions"][compressed::EXTENSION]
}

/// The tiny file compressed, with one edit to its JSON.
fn edited(edit: impl FnOnce(&mut Value)) -> Result<BakedClip, String> {
    let file = GltfFile::from_bytes(&tiny_gltf(), Path::new("tiny.glb")).unwrap();
    let clip = gltf::bake(&file, &BakeOptions::default()).unwrap();
    let (bytes, _) = compress(&clip, 12);
    let mut v = json_of(&bytes);
    let jl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let bin = &bytes[20 + jl + 8..];
    edit(&mut v);
    let f =
        GltfFile::from_bytes(&glb(&v, bin), Path::new("broken.glb")).map_err(|e| e.to_string())?;
    gltf::bake(&f, &BakeOptions::default()).map_err(|e| e.to_string())
}

#[test]
fn malformed_extensions_give_clear_errors() {
    assert!(edited(|_| {}).is_ok());
    let cases: Vec<(Box<Edit>, &str)> = vec![
        (
            Box::new(|v| ext(v)["bufferView"] = json!(999)),
            "'bufferView' refers to bufferView 999",
        ),
        (
            Box::new(|v| ext(v)["bufferView"] = json!("a")),
            "not an index",
        ),
        (
            Box::new(|v| {
                ext(v).as_object_mut().unwrap().remove("vertexMap");
            }),
            "'vertexMap' is missing",
        ),
        (Box::new(|v| ext(v)["frameRate"] = json!(0)), "frameRate"),
        (
            Box::new(|v| ext(v)["frameCount"] = json!(12)),
            "frameCount is 12",
        ),
        // the index accessor (UNSIGNED_SHORT)
        (
            Box::new(|v| {
                let i = v["meshes"][0]["primitives"][0]["indices"].clone();
                ext(v)["vertexMap"] = i;
            }),
            "must be SCALAR UNSIGNED_INT",
        ),
        (
            Box::new(|v| {
                let m = ext(v)["vertexMap"].as_u64().unwrap() as usize;
                v["accessors"][m]["count"] = json!(8);
            }),
            "8 entries, but POSITION has 9",
        ),
        (
            Box::new(|v| {
                let m = ext(v)["vertexMap"].as_u64().unwrap() as usize;
                v["accessors"][m]["componentType"] = json!(5126);
            }),
            "SCALAR UNSIGNED_INT",
        ),
        // vertexMap read from the stream's bytes: huge stream vertex numbers
        (
            Box::new(|v| {
                let m = ext(v)["vertexMap"].as_u64().unwrap() as usize;
                let b = ext(v)["bufferView"].clone();
                v["accessors"][m]["bufferView"] = b;
            }),
            "but 9 vertices name at most 9 stream vertices",
        ),
        // other faces: the triangles read without indices (0 1 2, 3 4 5, 6 7 8)
        (
            Box::new(|v| {
                v["meshes"][0]["primitives"][0]
                    .as_object_mut()
                    .unwrap()
                    .remove("indices");
            }),
            "faces",
        ),
        // as many faces, other ones: the indices read one later (18 of them)
        (
            Box::new(|v| {
                let i = v["meshes"][0]["primitives"][0]["indices"].as_u64().unwrap() as usize;
                v["accessors"][i]["byteOffset"] = json!(2);
                v["accessors"][i]["count"] = json!(18);
            }),
            "checksum",
        ),
        // the other primitive's stream
        (
            Box::new(|v| {
                let b = v["meshes"][0]["primitives"][1]["extensions"][compressed::EXTENSION]
                    ["bufferView"]
                    .clone();
                ext(v)["bufferView"] = b;
            }),
            "bufferView",
        ),
        // not a stream at all: the POSITION view
        (
            Box::new(|v| ext(v)["bufferView"] = json!(0)),
            "the stream in bufferView 0",
        ),
        (
            Box::new(|v| v["meshes"][0]["primitives"][0]["mode"] = json!(1)),
            "needs TRIANGLES",
        ),
    ];
    for (edit, want) in cases {
        let e = edited(edit).expect_err(want);
        assert!(
            e.contains("broken.glb") && e.contains(want),
            "want '{want}': {e}"
        );
    }
}

#[test]
fn damaged_compressed_files_never_panic() {
    let file = GltfFile::open(&fox()).unwrap();
    let clip = gltf::bake(
        &file,
        &BakeOptions {
            clip: Some("Walk".into()),
            ..Default::default()
        },
    )
    .unwrap();
    let (bytes, _) = compress(&clip, 10);
    let jl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut rng = 0x9e37_79b9_7f4a_7c15u64;
    let mut failed = 0;
    for round in 0..200 {
        let mut b = bytes.clone();
        for _ in 0..3 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            // half the rounds hit the JSON, half the binary chunk
            let (lo, len) = if round % 2 == 0 {
                (20, jl)
            } else {
                (20 + jl + 8, b.len() - 20 - jl - 8)
            };
            let i = lo + (rng % len as u64) as usize;
            b[i] = (rng >> 40) as u8;
        }
        if let Ok(f) = GltfFile::from_bytes(&b, Path::new("m.glb")) {
            failed += usize::from(gltf::bake(&f, &BakeOptions::default()).is_err());
        } else {
            failed += 1;
        }
    }
    assert!(failed > 0);
}

#[test]
fn every_shared_gltf_clip_compresses() {
    if cfg!(debug_assertions) && std::env::var("DYNMESH_DATASET_TESTS_DEBUG").as_deref() != Ok("1")
    {
        eprintln!("note: compressed glTF dataset sweep skipped in a debug build; run `cargo test --release`");
        return;
    }
    let dir = root().join("../shared/datasets");
    let files = [
        "gltf_fox/original/Fox.glb",
        "gltf_cesiumman/original/CesiumMan.glb",
        "gltf_morphstresstest/original/MorphStressTest.gltf",
        "gltf_simpleskin/original/SimpleSkin.gltf",
        "gltf_riggedsimple/original/RiggedSimple.glb",
        "gltf_horse_rome_blender/original/Horse.glb",
        "gltf_flamingo_rome/original/Flamingo.glb",
        "gltf_parrot_rome/original/Parrot.glb",
        "gltf_stork_rome/original/Stork.glb",
        "gltf_brainstem/original/BrainStem.glb",
        "gltf_wolf_unknown/original/wolf.glb",
        "gltf_robot_expressive/original/RobotExpressive.glb",
    ];
    for rel in files {
        let p = dir.join(rel);
        if !p.is_file() {
            let msg = format!("dataset file {} is absent", p.display());
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "{msg} (CI=true)"
            );
            eprintln!("note: {msg}; skipping");
            continue;
        }
        let file = GltfFile::open(&p).unwrap();
        let clips = gltf::summary(&file).unwrap().clips.len();
        for c in 0..clips {
            let clip = gltf::bake(
                &file,
                &BakeOptions {
                    clip: Some(c.to_string()),
                    ..Default::default()
                },
            )
            .unwrap_or_else(|e| panic!("{e}"));
            let (bytes, bound) = compress(&clip, 12);
            let back = check_compressed(&bytes, &clip, bound);
            // (the morph-target file of BrainStem's clip is 452 MB: not built)
            let n = clip.unwelded_vertex_count() * clip.sequence.frame_count();
            let morph = (n <= 4_000_000).then(|| {
                gltf::gltf_bytes(&back.sequence, Some(&back), true, Path::new("m.glb"))
                    .unwrap()
                    .len()
            });
            if let Some(m) = morph {
                assert!(
                    bytes.len() < m,
                    "{rel} clip {c}: {} against {m}",
                    bytes.len()
                );
            }
            eprintln!(
                "{rel} clip {c} '{}': {} primitives, {} frames, compressed {} bytes, morph targets {morph:?}",
                clip.clip_name,
                clip.primitives.len(),
                clip.sequence.frame_count(),
                bytes.len(),
            );
        }
    }
}

/// `testdata/gltf/interp_compressed.gltf` was written by `dynmesh encode
/// testdata/gltf/interp.gltf -o interp_compressed.gltf --bits 10` (two meshes, two
/// streams): it keeps decoding to interp.gltf's frames within the stream's step.
#[test]
fn a_committed_compressed_file_still_decodes() {
    let dir = root().join("testdata/gltf");
    let clip = gltf::read_gltf_clip(&dir.join("interp.gltf"), &BakeOptions::default()).unwrap();
    let file = GltfFile::open(&dir.join("interp_compressed.gltf")).unwrap();
    let s = gltf::summary(&file).unwrap();
    assert_eq!(s.streams.len(), 2);
    assert!(s.clips.is_empty());
    let back = gltf::bake(&file, &BakeOptions::default()).unwrap();
    let a = clip.split_positions(&clip.sequence);
    let b = back.split_positions(&back.sequence);
    assert_eq!(a.len(), b.len());
    let (lo, hi) = clip.sequence.bounding_box();
    let diag = (0..3)
        .map(|k| f64::from(hi[k] - lo[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    let step = diag / 1024.0;
    for (x, y) in a.iter().zip(&b) {
        assert!(f64::from((x - y).abs()) <= step * 1.0001, "{x} against {y}");
    }
}
