//! Inputs the `read_gltf` fuzz target found (rebuilt here as small hand-written files):
//! each must give an error naming the problem, never a panic or a huge allocation.

use std::path::Path;

use dynmesh_io::gltf::{bake, BakeOptions, GltfFile};

/// A triangle with one animated node; `patch` edits the JSON text.
fn gltf(patch: impl Fn(String) -> String) -> Vec<u8> {
    // 3 positions (36 bytes) then 2 key times (8 bytes) then 2 translations (24 bytes)
    let mut bin: Vec<u8> = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    for v in [0.0f32, 1.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    for v in [0.0f32, 0.0, 0.0, 1.0, 2.0, 3.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    let b64 = base64(&bin);
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"accessors":[
 {{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
 {{"bufferView":1,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]}},
 {{"bufferView":2,"componentType":5126,"count":2,"type":"VEC3"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":8}},{{"buffer":0,"byteOffset":44,"byteLength":24}}],
"buffers":[{{"byteLength":68,"uri":"data:application/octet-stream;base64,{b64}"}}],
"animations":[{{"channels":[{{"sampler":0,"target":{{"node":0,"path":"translation"}}}}],
 "samplers":[{{"input":1,"output":2}}]}}]}}"#
    );
    patch(json).into_bytes()
}

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn bake_bytes(bytes: &[u8]) -> Result<usize, String> {
    let file = GltfFile::from_bytes(bytes, Path::new("case.gltf")).map_err(|e| e.to_string())?;
    let clip = bake(&file, &BakeOptions::default()).map_err(|e| e.to_string())?;
    Ok(clip.sequence.frame_count())
}

#[test]
fn the_fixture_itself_bakes() {
    assert_eq!(bake_bytes(&gltf(|j| j)), Ok(2));
}

#[test]
fn position_accessor_out_of_range_is_an_error() {
    let r = bake_bytes(&gltf(|j| j.replace(r#""POSITION":0"#, r#""POSITION":7"#)));
    let e = r.unwrap_err();
    assert!(
        e.contains("case.gltf") && e.contains("attribute refers to item 7"),
        "{e}"
    );
}

#[test]
fn channel_target_node_out_of_range_is_an_error() {
    let r = bake_bytes(&gltf(|j| {
        j.replace(r#""node":0,"path""#, r#""node":5,"path""#)
    }));
    assert!(r.unwrap_err().contains("target"));
}

#[test]
fn unknown_target_path_is_an_error() {
    let r = bake_bytes(&gltf(|j| {
        j.replace(r#""path":"translation""#, r#""path":"wobble""#)
    }));
    assert!(r.is_err());
}

#[test]
fn key_times_spanning_ages_are_refused_before_allocating() {
    // the second key time patched to 1e30 seconds
    let mut bytes = gltf(|j| j);
    let text = String::from_utf8(bytes.clone()).unwrap();
    let start = text.find("base64,").unwrap() + 7;
    let end = text[start..].find('"').unwrap() + start;
    let mut bin = Vec::new();
    for v in [
        0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1e30, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0,
    ] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    bytes = format!("{}{}{}", &text[..start], base64(&bin), &text[end..]).into_bytes();
    let file = GltfFile::from_bytes(&bytes, Path::new("case.gltf")).unwrap();
    let opts = BakeOptions {
        fps: Some(30.0),
        ..BakeOptions::default()
    };
    let e = bake(&file, &opts).unwrap_err().to_string();
    assert!(e.contains("frames"), "{e}");
}

#[test]
fn glb_headers_with_impossible_lengths_are_errors() {
    let json = gltf(|j| j);
    for declared in [0u32, 5, 11, u32::MAX] {
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&declared.to_le_bytes());
        glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
        glb.extend_from_slice(b"JSON");
        glb.extend_from_slice(&json);
        assert!(
            GltfFile::from_bytes(&glb, Path::new("case.glb")).is_err(),
            "{declared}"
        );
    }
    assert!(GltfFile::from_bytes(b"glTF\x02\x00", Path::new("short.glb")).is_err());
}
