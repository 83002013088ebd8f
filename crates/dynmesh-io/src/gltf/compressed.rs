//! The compressed glTF: each animated primitive carries a dynmesh stream under the
//! extension `DYNMESH_vertex_animation` (spec:
//! `spec/extensions/DYNMESH_vertex_animation/README.md`).
//!
//! ```json
//! "extensions": { "DYNMESH_vertex_animation":
//!     { "bufferView": 7, "vertexMap": 9, "frameCount": 31, "frameRate": 30.0 } }
//! ```
//!
//! - `bufferView` holds the whole stream;
//! - `vertexMap` (accessor, `SCALAR`, `UNSIGNED_INT`, one per `POSITION`) gives each
//!   primitive vertex its stream vertex (seam copies share one);
//! - the stream's faces are the primitive's triangles mapped through `vertexMap`,
//!   keeping those whose three mapped corners differ ([`stream_faces`]); the stream does
//!   not store them (external connectivity), a reader passes them to the decoder;
//! - `POSITION` is the decoded frame 0, so a viewer without the extension shows the
//!   mesh at rest.
//!
//! Writing ([`compressed_gltf_bytes`]): one stream per primitive of the bake (every
//! primitive of a clip moves with it; one that does not costs a few bytes per frame).
//! Its vertices are the welded vertices the primitive uses, numbered in order of first
//! use, so a one-primitive source codes exactly [`super::BakedClip::sequence`].
//! Reading ([`read_compressed`], called by [`super::bake()`]): every primitive with the
//! extension is decoded with its faces; the decoded clip's sequence is the streams'
//! vertices one after the other, its split map the vertex maps.

use std::path::Path;

use dynmesh::{Connectivity, DecodeOptions, EncodeOptions, Quantisation, Sequence};
use serde_json::Value;

use super::bake::{kept_attributes, BakedPrimitive};
use super::load::GltfFile;
use super::{BakedClip, SourceMaterials};
use crate::error::{ErrorKind, IoError};

/// The extension's name.
pub const EXTENSION: &str = "DYNMESH_vertex_animation";

/// The stream's faces: `triangles` (over primitive vertices) with each corner mapped
/// through `vertex_map`, in order, keeping only triangles whose three mapped corners
/// are distinct. Indices must be below `vertex_map.len()` (checked by the callers).
pub fn stream_faces(triangles: &[[u32; 3]], vertex_map: &[u32]) -> Vec<[u32; 3]> {
    triangles
        .iter()
        .map(|t| t.map(|i| vertex_map[i as usize]))
        .filter(|[a, b, c]| a != b && b != c && a != c)
        .collect()
}

/// The encoder options of the streams of `clip`: `base` with external connectivity
/// (the primitive holds the faces and the vertex order: the stream stores neither).
/// A precision in bits becomes the step of the whole clip's bounding box, so every
/// primitive's stream has the same step (as the bake's one sequence would).
pub fn stream_options(base: &EncodeOptions, clip: &Sequence) -> EncodeOptions {
    let quantisation = match base.quantisation {
        Quantisation::Bits(b) if (1..=30).contains(&b) => {
            let (lo, hi) = clip.bounding_box();
            let d = (0..3)
                .map(|k| (f64::from(hi[k]) - f64::from(lo[k])).powi(2))
                .sum::<f64>()
                .sqrt();
            let d = if d > 0.0 { d } else { 1.0 };
            Quantisation::Step(d / f64::from(b).exp2())
        }
        q => q,
    };
    EncodeOptions {
        external_connectivity: true,
        quantisation,
        ..base.clone()
    }
}

/// Decodes an embedded stream whose faces are `faces` (the contract's rule applied to
/// the primitive). Errors are plain messages; the caller names the file and primitive.
pub fn decode_stream(
    bytes: &[u8],
    faces: &Connectivity,
    options: &DecodeOptions,
) -> Result<Sequence, String> {
    let seq = dynmesh::decode_with_connectivity(bytes, options, faces.clone())
        .map_err(|e| e.to_string())?;
    check_faces(seq.connectivity(), faces)?;
    Ok(seq)
}

/// Decodes the first frame only (what `POSITION` holds).
fn decode_first_frame(bytes: &[u8], faces: &Connectivity) -> Result<Vec<f32>, String> {
    let mut dec =
        dynmesh::Decoder::with_connectivity(bytes, &DecodeOptions::default(), faces.clone())
            .map_err(|e| e.to_string())?;
    check_faces(dec.connectivity(), faces)?;
    let mut frame = vec![0.0f32; dec.frame_len()];
    if !dec.next_frame_into(&mut frame).map_err(|e| e.to_string())? {
        return Err("the stream has no frame".into());
    }
    Ok(frame)
}

/// The decoder checks external faces against the stream's checksum; a stream that
/// stores its own faces (which the extension does not ask for) must hold the
/// primitive's, in any order and from any first corner.
fn check_faces(stored: &Connectivity, expected: &Connectivity) -> Result<(), String> {
    let canon = |c: &Connectivity| {
        let mut t: Vec<[u32; 3]> = c
            .triangles()
            .into_iter()
            .map(|t| {
                let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
                [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
            })
            .collect();
        t.sort_unstable();
        t
    };
    if stored != expected && canon(stored) != canon(expected) {
        return Err(format!(
            "the stream's {} faces are not the {} triangles of the primitive mapped through vertexMap",
            stored.face_count(),
            expected.face_count()
        ));
    }
    Ok(())
}

/// One primitive's stream, before encoding.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveStream {
    /// Index into [`BakedClip::primitives`].
    pub primitive: usize,
    /// Primitive vertex → stream vertex (the `vertexMap` accessor).
    pub vertex_map: Vec<u32>,
    /// The stream's sequence: positions of its vertices, faces by [`stream_faces`], the
    /// clip's frame rate.
    pub sequence: Sequence,
}

/// Splits `seq` (over the welded vertices of `clip`: its sequence, or a decoding of
/// it) into one stream per primitive.
pub fn primitive_streams(
    clip: &BakedClip,
    seq: &Sequence,
    path: &Path,
) -> Result<Vec<PrimitiveStream>, IoError> {
    let nv = seq.vertex_count();
    if clip.sequence.vertex_count() != nv {
        return Err(IoError::new(
            ErrorKind::Inconsistent,
            path,
            format!(
                "the sequence has {nv} vertices, but the glTF bake it should come from has {} (welded)",
                clip.sequence.vertex_count()
            ),
        ));
    }
    let mut out = Vec::with_capacity(clip.primitives.len());
    for (pi, p) in clip.primitives.iter().enumerate() {
        let first = p.first_vertex as usize;
        let welded = &clip.split_map[first..first + p.vertex_count as usize];
        // welded vertex -> stream vertex, in order of first use
        let mut local = std::collections::HashMap::new();
        let mut members: Vec<u32> = Vec::new();
        let vertex_map: Vec<u32> = welded
            .iter()
            .map(|&w| {
                *local.entry(w).or_insert_with(|| {
                    members.push(w);
                    members.len() as u32 - 1
                })
            })
            .collect();
        let tris: Vec<[u32; 3]> = p
            .triangles
            .iter()
            .map(|t| t.map(|i| i - p.first_vertex))
            .collect();
        let faces = stream_faces(&tris, &vertex_map);
        let mut positions = Vec::with_capacity(members.len() * 3 * seq.frame_count());
        for f in seq.frames() {
            for &w in &members {
                positions.extend_from_slice(&f[w as usize * 3..w as usize * 3 + 3]);
            }
        }
        let sequence = Sequence::new(
            members.len(),
            Connectivity::from_triangles(&faces),
            positions,
        )
        .map_err(|e| IoError::sequence(path, e))?
        .with_frame_rate(seq.frame_rate().or(clip.sequence.frame_rate()));
        out.push(PrimitiveStream {
            primitive: pi,
            vertex_map,
            sequence,
        });
    }
    Ok(out)
}

/// The frame rate the extension records: the clip's, or 30 frames per second for a
/// single frame. Frames unevenly spaced in time cannot be described.
pub fn clip_frame_rate(clip: &BakedClip, path: &Path) -> Result<f32, IoError> {
    match clip.sequence.frame_rate() {
        Some(r) if r.is_finite() && r > 0.0 => Ok(r),
        _ if clip.times.len() <= 1 => Ok(30.0),
        _ => Err(IoError::new(
            ErrorKind::Unsupported,
            path,
            "the clip's frames are not evenly spaced in time, which DYNMESH_vertex_animation needs (bake at a fixed --fps instead of --at-keys)",
        )),
    }
}

/// Encodes every stream of `clip` with `options` (see [`stream_options`]) and returns
/// the bytes of the compressed glTF (`binary`: GLB, else `.gltf` with the buffer
/// embedded); `path` names the output in errors.
pub fn compress_clip(
    clip: &BakedClip,
    options: &EncodeOptions,
    binary: bool,
    path: &Path,
) -> Result<Vec<u8>, IoError> {
    let streams = primitive_streams(clip, &clip.sequence, path)?;
    let opts = stream_options(options, &clip.sequence);
    let mut encoded = Vec::with_capacity(streams.len());
    for s in &streams {
        let (bytes, _) = dynmesh::Encoder::new(&opts)
            .encode(&s.sequence)
            .map_err(|e| IoError::new(ErrorKind::InvalidSequence, path, e.to_string()))?;
        encoded.push(bytes);
    }
    compressed_gltf_bytes(clip, &streams, &encoded, binary, path)
}

/// The bytes of a compressed glTF: `clip`'s primitives (attributes, materials) with
/// `streams[i]` (from [`primitive_streams`]) encoded as `encoded[i]`. `POSITION` is
/// each stream's decoded frame 0.
pub fn compressed_gltf_bytes(
    clip: &BakedClip,
    streams: &[PrimitiveStream],
    encoded: &[Vec<u8>],
    binary: bool,
    path: &Path,
) -> Result<Vec<u8>, IoError> {
    let frame_rate = clip_frame_rate(clip, path)?;
    let mut parts = Vec::with_capacity(streams.len());
    for (s, bytes) in streams.iter().zip(encoded) {
        let p = &clip.primitives[s.primitive];
        let frame0 = decode_first_frame(bytes, s.sequence.connectivity()).map_err(|m| {
            IoError::new(
                ErrorKind::InvalidSequence,
                path,
                format!("the stream of primitive {}: {m}", s.primitive),
            )
        })?;
        let position: Vec<f32> = s
            .vertex_map
            .iter()
            .flat_map(|&v| frame0[v as usize * 3..v as usize * 3 + 3].iter().copied())
            .collect();
        parts.push(super::write::StreamPrimitive {
            primitive: p,
            position,
            vertex_map: &s.vertex_map,
            stream: bytes,
            frame_count: s.sequence.frame_count(),
        });
    }
    super::write::stream_gltf_bytes(clip, &parts, frame_rate, binary, path)
}

/// The extension of one primitive, as read.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamInfo {
    /// The mesh and primitive index.
    pub mesh: usize,
    /// See `mesh`.
    pub primitive: usize,
    /// The buffer view and its length in bytes.
    pub buffer_view: usize,
    /// See `buffer_view`.
    pub bytes: usize,
    /// The `vertexMap` accessor.
    pub vertex_map: usize,
    /// `frameCount`.
    pub frame_count: usize,
    /// `frameRate`.
    pub frame_rate: f64,
}

/// The extensions of every primitive of `file` that has one, checked for the fields
/// and indices the contract requires (not decoded).
pub fn streams(file: &GltfFile) -> Result<Vec<StreamInfo>, IoError> {
    let mut out = Vec::new();
    let meshes = file.json.get("meshes").and_then(Value::as_array);
    for (m, mesh) in meshes.into_iter().flatten().enumerate() {
        let prims = mesh.get("primitives").and_then(Value::as_array);
        for (p, prim) in prims.into_iter().flatten().enumerate() {
            let Some(ext) = prim.get("extensions").and_then(|e| e.get(EXTENSION)) else {
                continue;
            };
            let bad = |msg: String| {
                file.err(
                    ErrorKind::BadHeader,
                    format!("mesh {m} primitive {p}: {EXTENSION}: {msg}"),
                )
            };
            let index = |key: &str, count: usize, what: &str| -> Result<usize, IoError> {
                let v = ext
                    .get(key)
                    .ok_or_else(|| bad(format!("'{key}' is missing")))?;
                let i = v
                    .as_u64()
                    .ok_or_else(|| bad(format!("'{key}' is {v}, not an index")))?;
                if i as usize >= count {
                    return Err(bad(format!(
                        "'{key}' refers to {what} {i}, but there are {count}"
                    )));
                }
                Ok(i as usize)
            };
            let buffer_view = index("bufferView", file.document.views().len(), "bufferView")?;
            let vertex_map = index("vertexMap", file.document.accessors().len(), "accessor")?;
            let frame_count = index("frameCount", u32::MAX as usize, "frame count")?;
            if frame_count == 0 {
                return Err(bad("'frameCount' is 0".into()));
            }
            let frame_rate = ext
                .get("frameRate")
                .and_then(Value::as_f64)
                .filter(|r| r.is_finite() && *r > 0.0)
                .ok_or_else(|| bad("'frameRate' is missing or not a positive number".into()))?;
            let bytes = file
                .document
                .views()
                .nth(buffer_view)
                .map_or(0, |v| v.length());
            out.push(StreamInfo {
                mesh: m,
                primitive: p,
                buffer_view,
                bytes,
                vertex_map,
                frame_count,
                frame_rate,
            });
        }
    }
    Ok(out)
}

/// Decodes a compressed glTF: `None` when no primitive has the extension. Every
/// primitive with it becomes one [`BakedPrimitive`] of the clip (its attributes and
/// material kept), its stream decoded with its faces; primitives without it are left
/// out. Positions are the primitives' own (node transforms are not applied: the files
/// dynmesh writes have none).
pub fn read_compressed(file: &GltfFile) -> Result<Option<BakedClip>, IoError> {
    let infos = streams(file)?;
    if infos.is_empty() {
        return Ok(None);
    }
    let (frames, rate) = (infos[0].frame_count, infos[0].frame_rate);
    let mut primitives = Vec::new();
    let mut split_map = Vec::new();
    let mut decoded: Vec<Sequence> = Vec::new();
    let mut stream_faces_all: Vec<Connectivity> = Vec::new();
    let mut welded = 0u32;
    for s in &infos {
        let what = |x: &str| format!("{x} of mesh {} primitive {}", s.mesh, s.primitive);
        let bad = |kind: ErrorKind, msg: String| {
            file.err(
                kind,
                format!(
                    "mesh {} primitive {}: {EXTENSION}: {msg}",
                    s.mesh, s.primitive
                ),
            )
        };
        if (s.frame_count, s.frame_rate) != (frames, rate) {
            return Err(bad(
                ErrorKind::Inconsistent,
                format!(
                    "{} frames at {} fps, but mesh {} primitive {} has {frames} at {rate}",
                    s.frame_count, s.frame_rate, infos[0].mesh, infos[0].primitive
                ),
            ));
        }
        let prim = file
            .document
            .meshes()
            .nth(s.mesh)
            .and_then(|m| m.primitives().nth(s.primitive))
            .ok_or_else(|| bad(ErrorKind::BadHeader, "no such primitive".into()))?;
        if prim.mode() != gltf::mesh::Mode::Triangles {
            return Err(bad(
                ErrorKind::Unsupported,
                format!(
                    "the primitive has mode {:?}; the extension needs TRIANGLES",
                    prim.mode()
                ),
            ));
        }
        let pos = prim
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| bad(ErrorKind::BadHeader, "the primitive has no POSITION".into()))?;
        let nv = pos.count();
        let map_acc = file
            .document
            .accessors()
            .nth(s.vertex_map)
            .ok_or_else(|| bad(ErrorKind::BadHeader, "no vertexMap accessor".into()))?;
        if map_acc.data_type() != gltf::accessor::DataType::U32
            || map_acc.dimensions() != gltf::accessor::Dimensions::Scalar
        {
            return Err(bad(
                ErrorKind::BadHeader,
                format!(
                    "vertexMap (accessor {}) must be SCALAR UNSIGNED_INT",
                    s.vertex_map
                ),
            ));
        }
        let vertex_map = file.read_u32(&map_acc, &what("vertexMap"))?;
        if vertex_map.len() != nv {
            return Err(bad(
                ErrorKind::Inconsistent,
                format!(
                    "vertexMap (accessor {}) has {} entries, but POSITION has {nv}",
                    s.vertex_map,
                    vertex_map.len()
                ),
            ));
        }
        let stream_vertices = vertex_map
            .iter()
            .map(|&v| v as usize + 1)
            .max()
            .unwrap_or(0);
        if stream_vertices > nv {
            return Err(bad(
                ErrorKind::IndexOutOfRange,
                format!(
                    "vertexMap names stream vertex {}, but {nv} vertices name at most {nv} stream vertices",
                    stream_vertices - 1
                ),
            ));
        }
        let mut used = vec![false; stream_vertices];
        vertex_map.iter().for_each(|&v| used[v as usize] = true);
        if let Some(v) = used.iter().position(|&u| !u) {
            return Err(bad(
                ErrorKind::Inconsistent,
                format!(
                    "vertexMap never names stream vertex {v} (below its maximum {})",
                    stream_vertices - 1
                ),
            ));
        }
        let indices = match prim.indices() {
            Some(a) => file.read_u32(&a, &what("indices"))?,
            None => (0..nv as u32).collect(),
        };
        if let Some(&i) = indices.iter().find(|&&i| i as usize >= nv) {
            return Err(file.err(
                ErrorKind::IndexOutOfRange,
                format!(
                    "{}: index {i} is not below the {nv} vertices",
                    what("indices")
                ),
            ));
        }
        let tris: Vec<[u32; 3]> = indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let faces = Connectivity::from_triangles(&stream_faces(&tris, &vertex_map));
        let view = file
            .document
            .views()
            .nth(s.buffer_view)
            .ok_or_else(|| bad(ErrorKind::BadHeader, "no such bufferView".into()))?;
        let bytes = file
            .view_bytes(&view)
            .map_err(|m| bad(ErrorKind::Truncated, m))?;
        let seq = decode_stream(bytes, &faces, &DecodeOptions::default()).map_err(|m| {
            bad(
                ErrorKind::InvalidSequence,
                format!("the stream in bufferView {}: {m}", s.buffer_view),
            )
        })?;
        if seq.vertex_count() != stream_vertices || seq.frame_count() != frames {
            return Err(bad(
                ErrorKind::Inconsistent,
                format!(
                    "the stream has {} vertices and {} frames, but vertexMap names {stream_vertices} and frameCount is {frames}",
                    seq.vertex_count(),
                    seq.frame_count()
                ),
            ));
        }
        let first = split_map.len() as u32;
        split_map.extend(vertex_map.iter().map(|&v| v + welded));
        welded += stream_vertices as u32;
        stream_faces_all.push(faces);
        primitives.push(BakedPrimitive {
            node: 0,
            mesh: s.mesh,
            mesh_name: file
                .document
                .meshes()
                .nth(s.mesh)
                .and_then(|m| m.name().map(str::to_string)),
            primitive: s.primitive,
            first_vertex: first,
            vertex_count: nv as u32,
            triangles: tris.iter().map(|t| t.map(|i| i + first)).collect(),
            material: prim.material().index(),
            attributes: kept_attributes(file, &prim, nv, &what)?,
            morph_targets: 0,
        });
        decoded.push(seq);
    }
    // the streams' vertices one after the other
    let total = welded as usize;
    let mut positions = Vec::with_capacity(total * 3 * frames);
    for f in 0..frames {
        for s in &decoded {
            positions.extend_from_slice(s.frame(f));
        }
    }
    let mut tris = Vec::new();
    let mut offset = 0u32;
    for (s, faces) in decoded.iter().zip(&stream_faces_all) {
        tris.extend(faces.triangles().into_iter().map(|t| t.map(|i| i + offset)));
        offset += s.vertex_count() as u32;
    }
    let sequence = Sequence::new(total, Connectivity::from_triangles(&tris), positions)
        .map_err(|e| IoError::sequence(&file.path, e))?
        .with_frame_rate(Some(rate as f32));
    Ok(Some(BakedClip {
        source: file.path.clone(),
        clip_index: 0,
        clip_name: String::new(),
        times: (0..frames).map(|f| f as f64 / rate).collect(),
        sequence,
        split_map,
        primitives,
        materials: Some(SourceMaterials::from_file(file)?),
    }))
}
