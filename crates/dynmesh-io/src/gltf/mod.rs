//! glTF 2.0 (`.gltf`, `.glb`): baking skinned and morph-target animation clips into a
//! [`Sequence`], and writing sequences back as glTF that plays in any viewer.
//!
//! # Reading: [`bake()`]
//! [`GltfFile::open`] parses the file (the `gltf` crate validates the document; buffers
//! come from the GLB binary chunk, base64 `data:` URIs or files beside it). [`bake()`]
//! samples one animation clip ([`BakeOptions::clip`], default 0) at
//! [`BakeOptions::fps`] (default: the clip's key rate, i.e. the distinct key times when
//! they are uniform, else 30 fps) or at the key times, and computes world-space
//! positions of one mesh ([`BakeOptions::mesh`]) or of every primitive of every mesh
//! node of the default scene, merged in scene order (see [`bake()`](mod@bake) for the exact
//! rules: TRS with LINEAR/STEP/CUBICSPLINE, skinning over every `JOINTS_n`/`WEIGHTS_n`,
//! morph targets, sparse and normalized accessors).
//!
//! The result is a [`BakedClip`]: the [`Sequence`] holds the **welded** vertices
//! (vertices bit-identical in every baked frame, as exporters produce along UV and
//! normal seams, are one vertex for coding), and [`BakedClip::split_map`] maps every
//! original vertex (primitives concatenated) to its welded vertex, so output can split
//! them again and nothing moves. The fox (non-indexed, 1728 vertices) welds to 290.
//!
//! # Writing: [`write_gltf`]
//! The base mesh is frame 0; every later frame is one morph target holding the
//! displacement from frame 0; a weights animation with `STEP` interpolation makes target
//! `f - 1` weigh 1 at frame `f`'s time (three.js, Blender and other viewers play it).
//! With the [`BakedClip`] of a glTF source, the output keeps the source's primitives
//! (faces, split vertices), `TEXCOORD_n` and `COLOR_n` attributes, materials, textures,
//! samplers and images (embedded images are copied; external image URIs are kept as
//! they are), and `asset.copyright`. Not kept: normals and tangents (no `NORMAL` is
//! written, so viewers compute flat normals from the animated positions, as the
//! specification requires), skins, joints, the node hierarchy and the source's morph
//! targets (all baked into the frames), cameras, lights and other extensions. Without a
//! clip (a PC2, a frame directory or a `.dmc`, which carries no UVs) only positions and
//! triangulated faces are written, at 30 frames per second.
//!
//! # Compressed glTF: [`compressed`]
//! Instead of morph targets, each primitive can carry its frames as a dynmesh stream under
//! the extension `DYNMESH_vertex_animation` ([`compressed::compress_clip`]); [`bake()`]
//! decodes such a file instead of baking it.
//!
//! Errors name the file and, for data errors, the accessor and what it is used for.

pub mod bake;
pub mod compressed;
pub mod load;
pub mod weld;
pub mod write;

use std::path::{Path, PathBuf};

use dynmesh::{Connectivity, Sequence};

pub use bake::{BakeOptions, BakedPrimitive, VertexAttribute};
pub use load::GltfFile;
pub use write::{gltf_bytes, write_gltf, SourceMaterials};

use crate::error::{ErrorKind, IoError};

/// One baked clip: the welded sequence and what output needs to split it again.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedClip {
    /// The file baked.
    pub source: PathBuf,
    /// The animation index and name.
    pub clip_index: usize,
    /// The animation name (empty when it has none).
    pub clip_name: String,
    /// The frame times in seconds.
    pub times: Vec<f64>,
    /// The welded sequence (world-space positions, triangles of all primitives).
    pub sequence: Sequence,
    /// Original vertex (primitives concatenated in [`BakedClip::primitives`] order) →
    /// welded vertex of [`BakedClip::sequence`].
    pub split_map: Vec<u32>,
    /// The primitives baked, with their attributes kept for output.
    pub primitives: Vec<BakedPrimitive>,
    /// The source's materials and textures.
    pub materials: Option<SourceMaterials>,
}

impl BakedClip {
    /// Number of vertices before welding.
    pub fn unwelded_vertex_count(&self) -> usize {
        self.split_map.len()
    }

    /// A clip of a sequence from elsewhere (a point cache, frames, a `.dmc`): one
    /// primitive of its faces (triangulated), no attributes or materials, at its frame
    /// rate (30 frames per second when it has none).
    pub fn from_sequence(seq: &Sequence, source: &Path) -> BakedClip {
        let rate = seq
            .frame_rate()
            .filter(|r| r.is_finite() && *r > 0.0)
            .unwrap_or(30.0);
        let n = seq.vertex_count() as u32;
        BakedClip {
            source: source.to_path_buf(),
            clip_index: 0,
            clip_name: String::new(),
            times: (0..seq.frame_count())
                .map(|f| f as f64 / f64::from(rate))
                .collect(),
            sequence: seq.clone().with_frame_rate(Some(rate)),
            split_map: (0..n).collect(),
            primitives: vec![BakedPrimitive {
                node: 0,
                mesh: 0,
                mesh_name: None,
                primitive: 0,
                first_vertex: 0,
                vertex_count: n,
                triangles: seq.connectivity().triangles(),
                material: None,
                attributes: Vec::new(),
                morph_targets: 0,
            }],
            materials: None,
        }
    }

    /// The positions of the original (unwelded) vertices of every frame of `seq` (a
    /// sequence over the welded vertices, e.g. [`BakedClip::sequence`] or its decoding).
    pub fn split_positions(&self, seq: &Sequence) -> Vec<f32> {
        weld::split_positions(seq.positions(), &self.split_map)
    }
}

/// Frames per second of frames at `times` (seconds), when they are evenly spaced (to
/// a thousandth of the mean step); `None` for fewer than two frames or uneven times.
fn frame_rate(times: &[f64]) -> Option<f32> {
    let (first, last) = (*times.first()?, *times.last()?);
    let n = times.len().checked_sub(1).filter(|&n| n > 0)? as f64;
    let step = (last - first) / n;
    let even = step > 0.0
        && times
            .windows(2)
            .all(|w| ((w[1] - w[0]) - step).abs() <= step * 1e-3);
    even.then(|| (1.0 / step) as f32)
}

/// Bakes one clip of a loaded file (see the module docs). A compressed glTF (a
/// primitive with `DYNMESH_vertex_animation`) is decoded instead
/// ([`compressed::read_compressed`]); it holds one clip, so `opts` must not choose a
/// clip, mesh or rate.
pub fn bake(file: &GltfFile, opts: &BakeOptions) -> Result<BakedClip, IoError> {
    if let Some(clip) = compressed::read_compressed(file)? {
        if opts.clip.is_some() || opts.mesh.is_some() || opts.fps.is_some() || opts.at_keys {
            return Err(file.err(
                ErrorKind::Unsupported,
                "a compressed glTF (DYNMESH_vertex_animation) holds one decoded clip: --clip, --mesh, --fps and --at-keys do not apply",
            ));
        }
        return Ok(clip);
    }
    let b = bake::bake_positions(file, opts)?;
    let w = weld::weld(&b.positions, b.vertex_count);
    let positions = weld::welded_positions(&b.positions, b.vertex_count, &w);
    // each triangle over the welded vertices, leaving out those welding made
    // degenerate (the rule of DYNMESH_vertex_animation's faces)
    let tris: Vec<[u32; 3]> = b
        .primitives
        .iter()
        .flat_map(|p| compressed::stream_faces(&p.triangles, &w.split_map))
        .collect();
    let seq = Sequence::new(
        w.representatives.len(),
        Connectivity::from_triangles(&tris),
        positions,
    )
    .map_err(|e| IoError::sequence(&file.path, e))?;
    // the playback rate, where the frames are evenly spaced in time
    let seq = seq.with_frame_rate(frame_rate(&b.times));
    Ok(BakedClip {
        source: file.path.clone(),
        clip_index: b.clip_index,
        clip_name: b.clip_name,
        times: b.times,
        sequence: seq,
        split_map: w.split_map,
        primitives: b.primitives,
        materials: Some(SourceMaterials::from_file(file)?),
    })
}

/// Opens `path` and bakes one clip.
pub fn read_gltf_clip(path: &Path, opts: &BakeOptions) -> Result<BakedClip, IoError> {
    bake(&GltfFile::open(path)?, opts)
}

/// True when `path` ends in `.gltf` or `.glb`.
pub fn is_gltf_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// What `dynmesh info` lists about a glTF file.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Per animation: name, duration in seconds (last key minus first), distinct key
    /// times, channels, and the interpolations used.
    pub clips: Vec<ClipInfo>,
    /// Per mesh: name and per primitive its vertex count, triangle count and morph
    /// target count.
    pub meshes: Vec<MeshInfo>,
    /// Per skin: name and joint count.
    pub skins: Vec<(Option<String>, usize)>,
    /// The primitives carrying a `DYNMESH_vertex_animation` stream.
    pub streams: Vec<compressed::StreamInfo>,
}

/// See [`Summary`].
#[derive(Clone, Debug, PartialEq)]
pub struct ClipInfo {
    /// The animation name.
    pub name: Option<String>,
    /// Last key time minus first, seconds.
    pub duration: f64,
    /// Distinct key times over all channels.
    pub keys: usize,
    /// Number of channels.
    pub channels: usize,
    /// Interpolations used (`LINEAR`, `STEP`, `CUBICSPLINE`).
    pub interpolations: Vec<String>,
}

/// See [`Summary`].
#[derive(Clone, Debug, PartialEq)]
pub struct MeshInfo {
    /// The mesh name.
    pub name: Option<String>,
    /// Per primitive: (vertices, indices / 3 or vertices / 3, morph targets).
    pub primitives: Vec<(usize, usize, usize)>,
}

/// Lists clips, meshes, skins and morph targets (reads only the key times).
pub fn summary(file: &GltfFile) -> Result<Summary, IoError> {
    let doc = &file.document;
    let mut clips = Vec::new();
    for a in doc.animations() {
        let mut keys = Vec::new();
        let mut interp = std::collections::BTreeSet::new();
        for ch in a.channels() {
            let s = ch.sampler();
            keys.extend(
                file.read_f64(
                    &s.input(),
                    &format!("input of animation {} sampler {}", a.index(), s.index()),
                )?
                .into_iter()
                .map(f64::to_bits),
            );
            interp.insert(
                match s.interpolation() {
                    gltf::animation::Interpolation::Linear => "LINEAR",
                    gltf::animation::Interpolation::Step => "STEP",
                    gltf::animation::Interpolation::CubicSpline => "CUBICSPLINE",
                }
                .to_string(),
            );
        }
        keys.sort_unstable();
        keys.dedup();
        let times: Vec<f64> = keys.iter().map(|&k| f64::from_bits(k)).collect();
        let lo = times.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        clips.push(ClipInfo {
            name: a.name().map(str::to_string),
            duration: if times.is_empty() { 0.0 } else { hi - lo },
            keys: times.len(),
            channels: a.channels().count(),
            interpolations: interp.into_iter().collect(),
        });
    }
    let meshes = doc
        .meshes()
        .map(|m| MeshInfo {
            name: m.name().map(str::to_string),
            primitives: m
                .primitives()
                .map(|p| {
                    let v = p.get(&gltf::Semantic::Positions).map_or(0, |a| a.count());
                    let i = p.indices().map_or(v, |a| a.count());
                    (v, i / 3, p.morph_targets().len())
                })
                .collect(),
        })
        .collect();
    let skins = doc
        .skins()
        .map(|s| (s.name().map(str::to_string), s.joints().len()))
        .collect();
    Ok(Summary {
        clips,
        meshes,
        skins,
        streams: compressed::streams(file)?,
    })
}
