//! Baking one animation clip of a glTF file into world-space positions per frame, as
//! the glTF 2.0 specification defines them:
//!
//! - node TRS animation: `LINEAR` (vectors lerped, rotations slerped as the
//!   specification's interpolation appendix writes it, then normalised), `STEP`, and
//!   `CUBICSPLINE` (Hermite with in/out tangents scaled by the key interval; rotations
//!   normalised). Before the first key a sampler holds its first value, after the last
//!   key its last value. A node with a `matrix` is decomposed only if it is animated.
//! - morph targets: `POSITION` displacements weighted by the animated weights of the
//!   node, else by `node.weights`, else `mesh.weights`, else zero.
//! - skinning: `sum_i w_i * jointMatrix_i * p` over every `JOINTS_n` / `WEIGHTS_n`
//!   set, `jointMatrix = inverse(global(meshNode)) * global(joint) * inverseBindMatrix`,
//!   followed by the mesh node's global transform; the two mesh-node factors cancel, so
//!   the world position is `sum_i w_i * global(joint_i) * IBM_i * p` (computed so,
//!   without inverting a matrix). Weights are used as stored (not renormalised).
//! - unskinned meshes: `global(meshNode) * p`.
//!
//! Everything is computed in `f64` and rounded to `f32` at the end.

use std::collections::BTreeSet;

use gltf::animation::{Interpolation, Property};
use gltf::mesh::{Mode, Semantic};

use super::load::{components, GltfFile};
use crate::error::{ErrorKind, IoError};

/// Options of [`super::bake()`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BakeOptions {
    /// The animation: its index or its name; `None` is animation 0.
    pub clip: Option<String>,
    /// The mesh: its index or name, optionally `:P` for one primitive of it (`fox1:0`);
    /// `None` merges every primitive of every mesh node of the default scene.
    pub mesh: Option<String>,
    /// Frames per second. `None`: the clip's key rate (the distinct key times of all
    /// its channels, when they are uniformly spaced), else 30.
    pub fps: Option<f64>,
    /// One frame at every distinct key time of the clip (overrides `fps`).
    pub at_keys: bool,
    /// Threads (0: as many as the machine has, at most 8).
    pub threads: usize,
    /// Explicit frame times in seconds (overrides `fps` and `at_keys`).
    pub times: Option<Vec<f64>>,
}

/// One primitive of the baked output, in the order merged.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedPrimitive {
    /// The node instancing the mesh.
    pub node: usize,
    /// The mesh index and name.
    pub mesh: usize,
    /// The mesh name, if any.
    pub mesh_name: Option<String>,
    /// The primitive index within the mesh.
    pub primitive: usize,
    /// Its first vertex in the unwelded vertex list.
    pub first_vertex: u32,
    /// Its number of vertices.
    pub vertex_count: u32,
    /// Its triangles, over the unwelded vertex list (strips and fans triangulated).
    pub triangles: Vec<[u32; 3]>,
    /// Its material index in the source file.
    pub material: Option<usize>,
    /// The attributes kept for output (`TEXCOORD_n`, `COLOR_n`), one value per vertex.
    pub attributes: Vec<VertexAttribute>,
    /// Number of morph targets in the source.
    pub morph_targets: usize,
}

/// A per-vertex attribute kept for output, as `f32`.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexAttribute {
    /// The glTF semantic (`TEXCOORD_0`, `COLOR_0`, ...).
    pub semantic: String,
    /// Components per vertex (2 for UVs, 3 or 4 for colours).
    pub components: usize,
    /// `vertex_count * components` values.
    pub data: Vec<f32>,
}

/// What [`bake_positions`] computes.
pub(crate) struct Baked {
    pub clip_index: usize,
    pub clip_name: String,
    pub times: Vec<f64>,
    pub vertex_count: usize,
    /// `times.len() * vertex_count * 3`.
    pub positions: Vec<f32>,
    pub primitives: Vec<BakedPrimitive>,
}

/// One animation channel, read.
struct Track {
    node: usize,
    property: Property,
    interpolation: Interpolation,
    times: Vec<f64>,
    values: Vec<f64>,
    /// Components per key (3, 4, or the number of morph targets).
    n: usize,
}

impl Track {
    /// Samples at `t` into `out` (length `n`).
    fn sample(&self, t: f64, out: &mut [f64]) {
        let n = self.n;
        let k = self.times.len();
        let cubic = self.interpolation == Interpolation::CubicSpline;
        let value = |i: usize| -> &[f64] {
            let at = if cubic { (3 * i + 1) * n } else { i * n };
            &self.values[at..at + n]
        };
        if k == 1 || t <= self.times[0] {
            out.copy_from_slice(value(0));
            return;
        }
        if t >= self.times[k - 1] {
            out.copy_from_slice(value(k - 1));
            return;
        }
        let i = self.times.partition_point(|&x| x <= t) - 1;
        let td = self.times[i + 1] - self.times[i];
        let s = (t - self.times[i]) / td;
        let rotation = self.property == Property::Rotation;
        match self.interpolation {
            Interpolation::Step => out.copy_from_slice(value(i)),
            Interpolation::Linear => {
                if rotation {
                    let q = slerp(value(i), value(i + 1), s);
                    out.copy_from_slice(&q);
                } else {
                    for (c, o) in out.iter_mut().enumerate() {
                        *o = value(i)[c] * (1.0 - s) + value(i + 1)[c] * s;
                    }
                }
            }
            Interpolation::CubicSpline => {
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = s3 - s2;
                let b = &self.values[(3 * i + 2) * n..(3 * i + 3) * n]; // out-tangent of i
                let a = &self.values[(3 * (i + 1)) * n..(3 * (i + 1) + 1) * n]; // in-tangent of i+1
                for (c, o) in out.iter_mut().enumerate() {
                    *o = h00 * value(i)[c]
                        + h10 * td * b[c]
                        + h01 * value(i + 1)[c]
                        + h11 * td * a[c];
                }
                if rotation {
                    normalise(out);
                }
            }
        }
    }
}

fn normalise(q: &mut [f64]) {
    let l = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if l > 0.0 {
        q.iter_mut().for_each(|x| *x /= l);
    }
}

/// Quaternion slerp as the glTF specification writes it:
/// `a = acos(|d|)`, `s = sign(d)`,
/// `q = sin(a (1 - t)) / sin(a) * q0 + s * sin(a t) / sin(a) * q1`, normalised; when
/// `a` is tiny, the same with linear weights.
fn slerp(q0: &[f64], q1: &[f64], t: f64) -> [f64; 4] {
    let d: f64 = (0..4).map(|c| q0[c] * q1[c]).sum();
    let s = if d < 0.0 { -1.0 } else { 1.0 };
    let a = d.abs().min(1.0).acos();
    let (w0, w1) = if a < 1e-6 {
        (1.0 - t, s * t)
    } else {
        let sa = a.sin();
        ((a * (1.0 - t)).sin() / sa, s * (a * t).sin() / sa)
    };
    let mut q = [0.0; 4];
    for c in 0..4 {
        q[c] = w0 * q0[c] + w1 * q1[c];
    }
    normalise(&mut q);
    q
}

/// A column-major 4x4 matrix.
type Mat = [f64; 16];

const IDENTITY: Mat = [
    1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
];

fn mul(a: &Mat, b: &Mat) -> Mat {
    let mut m = [0.0; 16];
    for c in 0..4 {
        for r in 0..4 {
            m[c * 4 + r] = (0..4).map(|k| a[k * 4 + r] * b[c * 4 + k]).sum();
        }
    }
    m
}

/// `T * R * S`.
fn trs(t: &[f64], q: &[f64], s: &[f64]) -> Mat {
    let (x, y, z, w) = (q[0], q[1], q[2], q[3]);
    let r = [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + z * w),
        2.0 * (x * z - y * w),
        2.0 * (x * y - z * w),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z + x * w),
        2.0 * (x * z + y * w),
        2.0 * (y * z - x * w),
        1.0 - 2.0 * (x * x + y * y),
    ];
    let mut m = IDENTITY;
    for c in 0..3 {
        for row in 0..3 {
            m[c * 4 + row] = r[c * 3 + row] * s[c];
        }
    }
    m[12] = t[0];
    m[13] = t[1];
    m[14] = t[2];
    m
}

/// A node's rest transform.
#[derive(Clone)]
struct Rest {
    matrix: Option<Mat>,
    t: [f64; 3],
    r: [f64; 4],
    s: [f64; 3],
}

/// Per vertex `starts[v]..starts[v + 1]` indexes the `(joint slot, weight)` list.
type Influences = (Vec<u32>, Vec<(u32, f64)>);

/// A primitive ready to bake.
struct Prim {
    node: usize,
    base: Vec<f64>,
    targets: Vec<Vec<f64>>,
    /// `(starts, (joint slot, weight))` per vertex, when skinned.
    influences: Option<Influences>,
    skin: Option<usize>,
}

fn select_clip(file: &GltfFile, clip: Option<&str>) -> Result<(usize, String), IoError> {
    let anims: Vec<_> = file.document.animations().collect();
    if anims.is_empty() {
        return Err(file.err(
            ErrorKind::NoAnimation,
            "the file has no animation: nothing to bake (a glTF input needs at least one animation clip)",
        ));
    }
    let name_of = |a: &gltf::Animation| a.name().unwrap_or("").to_string();
    let found = match clip {
        None => Some(&anims[0]),
        Some(c) => anims
            .iter()
            .find(|a| a.name() == Some(c))
            .or_else(|| c.parse::<usize>().ok().and_then(|i| anims.get(i))),
    };
    match found {
        Some(a) => Ok((a.index(), name_of(a))),
        None => {
            let list: Vec<String> = anims
                .iter()
                .map(|a| format!("{} '{}'", a.index(), name_of(a)))
                .collect();
            Err(file.err(
                ErrorKind::NoAnimation,
                format!(
                    "no animation clip '{}': the clips are {}",
                    clip.unwrap_or(""),
                    list.join(", ")
                ),
            ))
        }
    }
}

fn read_tracks(file: &GltfFile, anim: usize) -> Result<Vec<Track>, IoError> {
    let Some(anim) = file.document.animations().nth(anim) else {
        return Err(IoError::new(
            ErrorKind::NoAnimation,
            &file.path,
            format!("no animation clip {anim}"),
        ));
    };
    let mut tracks = Vec::new();
    for ch in anim.channels() {
        let sampler = ch.sampler();
        let what_in = format!(
            "input of animation {} sampler {}",
            anim.index(),
            sampler.index()
        );
        let what_out = format!(
            "output of animation {} sampler {}",
            anim.index(),
            sampler.index()
        );
        let times = file.read_f64(&sampler.input(), &what_in)?;
        let bad = |m: String| {
            file.err(
                ErrorKind::BadHeader,
                format!("accessor {} ({what_in}): {m}", sampler.input().index()),
            )
        };
        if times.is_empty() {
            return Err(bad("no key times".into()));
        }
        if times.windows(2).any(|w| w[1] < w[0]) {
            return Err(bad("key times are not in increasing order".into()));
        }
        let values = file.read_f64(&sampler.output(), &what_out)?;
        let per_key = if sampler.interpolation() == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let property = ch.target().property();
        let n = match property {
            Property::Translation | Property::Scale => 3,
            Property::Rotation => 4,
            Property::MorphTargetWeights => values.len() / (times.len() * per_key),
        };
        if n == 0 || values.len() != times.len() * per_key * n {
            return Err(file.err(
                ErrorKind::BadHeader,
                format!(
                    "accessor {} ({what_out}): {} values do not fit {} keys of {} components{}",
                    sampler.output().index(),
                    values.len(),
                    times.len(),
                    n,
                    if per_key == 3 {
                        " (x3 for CUBICSPLINE)"
                    } else {
                        ""
                    }
                ),
            ));
        }
        tracks.push(Track {
            node: ch.target().node().index(),
            property,
            interpolation: sampler.interpolation(),
            times,
            values,
            n,
        });
    }
    Ok(tracks)
}

/// The most frames a clip may bake to (a day at 48 fps): a hostile file's key times
/// cannot make the baker allocate without bound.
pub const MAX_BAKED_FRAMES: usize = 1 << 22;

/// The frame times: at the keys, on an `fps` grid, or (default) at the keys when they
/// are uniform, else on a 30 fps grid. `None` when the grid would exceed
/// [`MAX_BAKED_FRAMES`] or is not finite.
pub(crate) fn frame_times(keys: &[f64], fps: Option<f64>, at_keys: bool) -> Option<Vec<f64>> {
    let (t0, t1) = (*keys.first()?, *keys.last()?);
    if at_keys || keys.len() == 1 {
        return (keys.len() <= MAX_BAKED_FRAMES).then(|| keys.to_vec());
    }
    let fps = match fps {
        Some(f) => f,
        None => {
            let dt = (t1 - t0) / (keys.len() - 1) as f64;
            let uniform = keys
                .windows(2)
                .all(|w| ((w[1] - w[0]) - dt).abs() <= 1e-3 * dt + 1e-7);
            if uniform {
                return (keys.len() <= MAX_BAKED_FRAMES).then(|| keys.to_vec());
            }
            30.0
        }
    };
    let span = ((t1 - t0) * fps + 1e-6).floor();
    if !(span.is_finite() && span >= 0.0 && span < MAX_BAKED_FRAMES as f64) {
        return None;
    }
    let n = span as usize + 1;
    Some((0..n).map(|i| t0 + i as f64 / fps).collect())
}

fn triangulate(mode: Mode, idx: &[u32]) -> Option<Vec<[u32; 3]>> {
    let n = idx.len();
    Some(match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i], idx[i + 1], idx[i + 2]]
                } else {
                    [idx[i], idx[i + 2], idx[i + 1]]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..n.saturating_sub(1))
            .map(|i| [idx[i], idx[i + 1], idx[0]])
            .collect(),
        _ => return None,
    })
}

/// Parses `--mesh NAME|INDEX[:PRIMITIVE]` against the document.
fn select_mesh(file: &GltfFile, sel: &str) -> Result<(usize, Option<usize>), IoError> {
    let doc = &file.document;
    let find = |s: &str| {
        doc.meshes()
            .find(|m| m.name() == Some(s))
            .map(|m| m.index())
            .or_else(|| s.parse::<usize>().ok().filter(|&i| i < doc.meshes().len()))
    };
    if let Some(m) = find(sel) {
        return Ok((m, None));
    }
    if let Some((a, b)) = sel.rsplit_once(':') {
        if let (Some(m), Ok(p)) = (find(a), b.parse::<usize>()) {
            let count = doc.meshes().nth(m).map_or(0, |x| x.primitives().len());
            if p < count {
                return Ok((m, Some(p)));
            }
            return Err(file.err(
                ErrorKind::NoMesh,
                format!("mesh '{a}' has {count} primitives, not a primitive {p}"),
            ));
        }
    }
    let list: Vec<String> = doc
        .meshes()
        .map(|m| format!("{} '{}'", m.index(), m.name().unwrap_or("")))
        .collect();
    Err(file.err(
        ErrorKind::NoMesh,
        format!("no mesh '{sel}': the meshes are {}", list.join(", ")),
    ))
}

/// The attributes of `prim` kept for output (`TEXCOORD_n`, `COLOR_n`, sorted by
/// semantic), each checked to have `nv` elements; `what` names them in errors.
pub(crate) fn kept_attributes(
    file: &GltfFile,
    prim: &gltf::Primitive,
    nv: usize,
    what: &dyn Fn(&str) -> String,
) -> Result<Vec<VertexAttribute>, IoError> {
    let mut attributes = Vec::new();
    for (sem, acc) in prim.attributes() {
        let name = match sem {
            Semantic::TexCoords(i) => format!("TEXCOORD_{i}"),
            Semantic::Colors(i) => format!("COLOR_{i}"),
            _ => continue,
        };
        let data = file.read_f64(&acc, &what(&name))?;
        let c = components(acc.dimensions());
        if data.len() != nv * c {
            return Err(file.err(
                ErrorKind::BadHeader,
                format!(
                    "accessor {} ({}): {} elements, but POSITION has {nv}",
                    acc.index(),
                    what(&name),
                    data.len() / c
                ),
            ));
        }
        attributes.push(VertexAttribute {
            semantic: name,
            components: c,
            data: data.iter().map(|&x| x as f32).collect(),
        });
    }
    attributes.sort_by(|a, b| a.semantic.cmp(&b.semantic));
    Ok(attributes)
}

/// Nodes of the default scene (or scene 0, or every root node) in depth-first order.
fn scene_nodes(file: &GltfFile, parent: &[Option<usize>]) -> Vec<usize> {
    let doc = &file.document;
    let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().map(|n| n.index()).collect(),
        None => (0..parent.len()).filter(|&i| parent[i].is_none()).collect(),
    };
    let children: Vec<Vec<usize>> = doc
        .nodes()
        .map(|n| n.children().map(|c| c.index()).collect())
        .collect();
    let mut out = Vec::new();
    let mut seen = vec![false; parent.len()];
    let mut stack: Vec<usize> = roots.into_iter().rev().collect();
    while let Some(n) = stack.pop() {
        if std::mem::replace(&mut seen[n], true) {
            continue;
        }
        out.push(n);
        stack.extend(children[n].iter().rev());
    }
    out
}

/// Bakes the clip (see the module docs).
pub(crate) fn bake_positions(file: &GltfFile, opts: &BakeOptions) -> Result<Baked, IoError> {
    let doc = &file.document;
    let (clip_index, clip_name) = select_clip(file, opts.clip.as_deref())?;
    let tracks = read_tracks(file, clip_index)?;
    let keys: Vec<f64> = {
        let set: BTreeSet<u64> = tracks
            .iter()
            .flat_map(|t| t.times.iter().map(|x| x.to_bits()))
            .collect();
        let mut k: Vec<f64> = set.into_iter().map(f64::from_bits).collect();
        k.sort_by(|a, b| a.total_cmp(b));
        k.dedup();
        k
    };
    if keys.is_empty() {
        return Err(file.err(
            ErrorKind::NoAnimation,
            format!("animation {clip_index} '{clip_name}' has no channels"),
        ));
    }
    if let Some(f) = opts.fps {
        if !(f.is_finite() && f > 0.0 && f <= 10000.0) {
            return Err(file.err(
                ErrorKind::BadHeader,
                format!("--fps {f} is not a rate in (0, 10000]"),
            ));
        }
    }
    let times = match &opts.times {
        Some(t) if !t.is_empty() && t.iter().all(|x| x.is_finite()) => t.clone(),
        Some(_) => {
            return Err(file.err(
                ErrorKind::BadHeader,
                "explicit frame times must be finite and not empty",
            ))
        }
        None => frame_times(&keys, opts.fps, opts.at_keys).ok_or_else(|| {
            file.err(
                ErrorKind::BadHeader,
                format!(
                    "the clip's key times span more than {MAX_BAKED_FRAMES} frames (or are not finite)"
                ),
            )
        })?,
    };

    // hierarchy
    let nn = doc.nodes().len();
    let mut parent = vec![None; nn];
    for n in doc.nodes() {
        for c in n.children() {
            parent[c.index()] = Some(n.index());
        }
    }
    let rest: Vec<Rest> = doc
        .nodes()
        .map(|n| match n.transform() {
            gltf::scene::Transform::Matrix { matrix } => {
                let mut m = [0.0; 16];
                for c in 0..4 {
                    for r in 0..4 {
                        m[c * 4 + r] = f64::from(matrix[c][r]);
                    }
                }
                let (t, r, s) = n.transform().decomposed();
                Rest {
                    matrix: Some(m),
                    t: t.map(f64::from),
                    r: r.map(f64::from),
                    s: s.map(f64::from),
                }
            }
            gltf::scene::Transform::Decomposed {
                translation,
                rotation,
                scale,
            } => Rest {
                matrix: None,
                t: translation.map(f64::from),
                r: rotation.map(f64::from),
                s: scale.map(f64::from),
            },
        })
        .collect();
    // topological order over all nodes (parents first), guarding against cycles
    let mut order = Vec::with_capacity(nn);
    let mut done = vec![false; nn];
    for start in 0..nn {
        let mut chain = Vec::new();
        let mut x = Some(start);
        while let Some(n) = x {
            if done[n] {
                break;
            }
            chain.push(n);
            if chain.len() > nn {
                return Err(file.err(
                    ErrorKind::BadHeader,
                    format!("node {n} is its own ancestor"),
                ));
            }
            x = parent[n];
        }
        for &n in chain.iter().rev() {
            done[n] = true;
            order.push(n);
        }
    }

    // instances and primitives
    let selected = match &opts.mesh {
        Some(s) => Some(select_mesh(file, s)?),
        None => None,
    };
    let mut prims = Vec::new();
    let mut baked_prims = Vec::new();
    let mut vertex_count = 0usize;
    for n in scene_nodes(file, &parent) {
        let Some(node) = doc.nodes().nth(n) else {
            continue;
        };
        let Some(mesh) = node.mesh() else { continue };
        if let Some((m, _)) = selected {
            if m != mesh.index() {
                continue;
            }
        }
        for prim in mesh.primitives() {
            if let Some((_, Some(p))) = selected {
                if p != prim.index() {
                    continue;
                }
            }
            let what = |s: &str| {
                format!(
                    "{s} of mesh {} '{}' primitive {}",
                    mesh.index(),
                    mesh.name().unwrap_or(""),
                    prim.index()
                )
            };
            let pos_acc = prim.get(&Semantic::Positions).ok_or_else(|| {
                file.err(
                    ErrorKind::BadHeader,
                    format!("{} is missing", what("POSITION")),
                )
            })?;
            if components(pos_acc.dimensions()) != 3 {
                return Err(file.err(
                    ErrorKind::BadHeader,
                    format!(
                        "accessor {} ({}): not VEC3",
                        pos_acc.index(),
                        what("POSITION")
                    ),
                ));
            }
            let base = file.read_f64(&pos_acc, &what("POSITION"))?;
            let nv = pos_acc.count();
            let indices = match prim.indices() {
                Some(a) => file.read_u32(&a, &what("indices"))?,
                None => (0..nv as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= nv) {
                return Err(file.err(
                    ErrorKind::IndexOutOfRange,
                    format!(
                        "{}: index {bad} is not below the {nv} vertices",
                        what("indices")
                    ),
                ));
            }
            let tris = triangulate(prim.mode(), &indices).ok_or_else(|| {
                file.err(
                    ErrorKind::Unsupported,
                    format!(
                        "{} has mode {:?}: only triangles, strips and fans are baked",
                        what("primitive"),
                        prim.mode()
                    ),
                )
            })?;
            let mut targets = Vec::new();
            for (k, t) in prim.morph_targets().enumerate() {
                match t.positions() {
                    Some(a) => {
                        let d = file.read_f64(&a, &what(&format!("morph target {k} POSITION")))?;
                        if d.len() != nv * 3 {
                            return Err(file.err(
                                ErrorKind::BadHeader,
                                format!(
                                    "accessor {} ({}): {} elements, but POSITION has {nv}",
                                    a.index(),
                                    what(&format!("morph target {k} POSITION")),
                                    d.len() / 3
                                ),
                            ));
                        }
                        targets.push(d);
                    }
                    None => targets.push(Vec::new()),
                }
            }
            // skinning
            let mut influences = None;
            let skin = node.skin();
            if let Some(skin) = &skin {
                let joints = skin.joints().len();
                let mut lists: Vec<Vec<(u32, f64)>> = vec![Vec::new(); nv];
                let mut set = 0;
                while let Some(ja) = prim.get(&Semantic::Joints(set)) {
                    let wa = prim.get(&Semantic::Weights(set)).ok_or_else(|| {
                        file.err(
                            ErrorKind::BadHeader,
                            format!("{} has no WEIGHTS_{set}", what(&format!("JOINTS_{set}"))),
                        )
                    })?;
                    let j = file.read_u32(&ja, &what(&format!("JOINTS_{set}")))?;
                    let w = file.read_f64(&wa, &what(&format!("WEIGHTS_{set}")))?;
                    if j.len() != nv * 4 || w.len() != nv * 4 {
                        return Err(file.err(
                            ErrorKind::BadHeader,
                            format!("{} / WEIGHTS_{set} (accessors {} and {}) must be VEC4 with {nv} elements", what(&format!("JOINTS_{set}")), ja.index(), wa.index()),
                        ));
                    }
                    for v in 0..nv {
                        for c in 0..4 {
                            let (jj, ww) = (j[v * 4 + c], w[v * 4 + c]);
                            if ww != 0.0 {
                                if jj as usize >= joints {
                                    return Err(file.err(
                                        ErrorKind::IndexOutOfRange,
                                        format!("accessor {} ({}): vertex {v} uses joint {jj}, but skin {} has {joints} joints", ja.index(), what(&format!("JOINTS_{set}")), skin.index()),
                                    ));
                                }
                                lists[v].push((jj, ww));
                            }
                        }
                    }
                    set += 1;
                }
                if set == 0 {
                    return Err(file.err(
                        ErrorKind::BadHeader,
                        format!("{} is skinned but has no JOINTS_0", what("primitive")),
                    ));
                }
                let mut starts = Vec::with_capacity(nv + 1);
                let mut flat = Vec::new();
                starts.push(0u32);
                for l in lists {
                    flat.extend(l);
                    starts.push(flat.len() as u32);
                }
                influences = Some((starts, flat));
            }
            // attributes kept for output
            let attributes = kept_attributes(file, &prim, nv, &what)?;
            let first = vertex_count as u32;
            baked_prims.push(BakedPrimitive {
                node: n,
                mesh: mesh.index(),
                mesh_name: mesh.name().map(str::to_string),
                primitive: prim.index(),
                first_vertex: first,
                vertex_count: nv as u32,
                triangles: tris.iter().map(|t| t.map(|i| i + first)).collect(),
                material: prim.material().index(),
                attributes,
                morph_targets: targets.len(),
            });
            vertex_count += nv;
            if vertex_count > u32::MAX as usize / 2 {
                return Err(file.err(ErrorKind::BadHeader, "too many vertices"));
            }
            prims.push(Prim {
                node: n,
                base,
                targets,
                influences,
                skin: skin.map(|s| s.index()),
            });
        }
    }
    if prims.is_empty() {
        return Err(file.err(
            ErrorKind::NoMesh,
            match &opts.mesh {
                Some(m) => format!("mesh '{m}' is not used by any node of the scene"),
                None => "the scene holds no mesh: nothing to bake".to_string(),
            },
        ));
    }
    vertex_count
        .checked_mul(times.len())
        .and_then(|x| x.checked_mul(12))
        .filter(|&b| b <= 8 << 30)
        .ok_or_else(|| {
            file.err(
                ErrorKind::BadHeader,
                format!(
                    "{} frames of {vertex_count} vertices would take more than 8 GiB; lower --fps",
                    times.len()
                ),
            )
        })?;

    // skins: joints and inverse bind matrices
    let mut skins: Vec<(Vec<usize>, Vec<Mat>)> = Vec::new();
    for s in doc.skins() {
        let joints: Vec<usize> = s.joints().map(|j| j.index()).collect();
        let ibm = match s.inverse_bind_matrices() {
            Some(a) => {
                let m = file.read_f64(&a, &format!("inverseBindMatrices of skin {}", s.index()))?;
                if m.len() < joints.len() * 16 {
                    return Err(file.err(
                        ErrorKind::BadHeader,
                        format!("accessor {} (inverseBindMatrices of skin {}): {} matrices for {} joints", a.index(), s.index(), m.len() / 16, joints.len()),
                    ));
                }
                m.chunks_exact(16)
                    .take(joints.len())
                    .map(|c| {
                        let mut x = [0.0; 16];
                        x.copy_from_slice(c);
                        x
                    })
                    .collect()
            }
            None => vec![IDENTITY; joints.len()],
        };
        skins.push((joints, ibm));
    }
    // default morph weights per node
    let default_weights: Vec<Vec<f64>> = doc
        .nodes()
        .map(|n| {
            let w = n
                .weights()
                .or_else(|| n.mesh().and_then(|m| m.weights()))
                .map(|w| w.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>());
            let count = n.mesh().map_or(0, |m| {
                m.primitives()
                    .map(|p| p.morph_targets().len())
                    .max()
                    .unwrap_or(0)
            });
            let mut w = w.unwrap_or_default();
            w.resize(count.max(w.len()), 0.0);
            w
        })
        .collect();
    for t in &tracks {
        if t.property == Property::MorphTargetWeights && t.n != default_weights[t.node].len() {
            return Err(file.err(
                ErrorKind::BadHeader,
                format!(
                    "a weights channel of animation {clip_index} gives {} weights to node {}, whose mesh has {} morph targets",
                    t.n,
                    t.node,
                    default_weights[t.node].len()
                ),
            ));
        }
    }

    let frame_of = |t: f64| -> Vec<f32> {
        // local transforms
        let mut tt: Vec<[f64; 3]> = rest.iter().map(|r| r.t).collect();
        let mut rr: Vec<[f64; 4]> = rest.iter().map(|r| r.r).collect();
        let mut ss: Vec<[f64; 3]> = rest.iter().map(|r| r.s).collect();
        let mut animated = vec![false; nn];
        let mut weights = default_weights.clone();
        let mut buf = vec![0.0; tracks.iter().map(|t| t.n).max().unwrap_or(4)];
        for tr in &tracks {
            let out = &mut buf[..tr.n];
            tr.sample(t, out);
            match tr.property {
                Property::Translation => tt[tr.node].copy_from_slice(out),
                Property::Rotation => rr[tr.node].copy_from_slice(out),
                Property::Scale => ss[tr.node].copy_from_slice(out),
                Property::MorphTargetWeights => weights[tr.node].copy_from_slice(out),
            }
            if tr.property != Property::MorphTargetWeights {
                animated[tr.node] = true;
            }
        }
        let mut global = vec![IDENTITY; nn];
        for &n in &order {
            let local = match rest[n].matrix {
                Some(m) if !animated[n] => m,
                _ => trs(&tt[n], &rr[n], &ss[n]),
            };
            global[n] = match parent[n] {
                Some(p) => mul(&global[p], &local),
                None => local,
            };
        }
        let joint_mats: Vec<Vec<Mat>> = skins
            .iter()
            .map(|(j, ibm)| {
                j.iter()
                    .zip(ibm)
                    .map(|(&j, b)| mul(&global[j], b))
                    .collect()
            })
            .collect();
        let mut out = Vec::with_capacity(vertex_count * 3);
        for p in &prims {
            let w = &weights[p.node];
            let nv = p.base.len() / 3;
            for v in 0..nv {
                let mut x = [p.base[v * 3], p.base[v * 3 + 1], p.base[v * 3 + 2]];
                for (k, d) in p.targets.iter().enumerate() {
                    let wk = w.get(k).copied().unwrap_or(0.0);
                    if wk != 0.0 && !d.is_empty() {
                        for c in 0..3 {
                            x[c] += wk * d[v * 3 + c];
                        }
                    }
                }
                let m = match (&p.influences, p.skin) {
                    (Some((starts, flat)), Some(s)) => {
                        let mut m = [0.0; 16];
                        for &(j, wj) in &flat[starts[v] as usize..starts[v + 1] as usize] {
                            let jm = &joint_mats[s][j as usize];
                            for c in 0..16 {
                                m[c] += wj * jm[c];
                            }
                        }
                        m
                    }
                    _ => global[p.node],
                };
                for r in 0..3 {
                    let y = m[r] * x[0] + m[4 + r] * x[1] + m[8 + r] * x[2] + m[12 + r];
                    out.push(y as f32);
                }
            }
        }
        out
    };
    let threads = crate::thread_count(opts.threads, times.len());
    let frames = crate::parallel_map(&times, threads, |&t| frame_of(t));
    let mut positions = Vec::with_capacity(vertex_count * 3 * times.len());
    for f in frames {
        positions.extend(f);
    }
    Ok(Baked {
        clip_index,
        clip_name,
        times,
        vertex_count,
        positions,
        primitives: baked_prims,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(
        interp: Interpolation,
        prop: Property,
        times: &[f64],
        values: &[f64],
        n: usize,
    ) -> Track {
        Track {
            node: 0,
            property: prop,
            interpolation: interp,
            times: times.to_vec(),
            values: values.to_vec(),
            n,
        }
    }

    #[test]
    fn samplers_follow_the_specification() {
        let mut o = [0.0; 3];
        let t = track(
            Interpolation::Linear,
            Property::Translation,
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 2.0, 4.0, 6.0],
            3,
        );
        t.sample(0.25, &mut o);
        assert_eq!(o, [0.5, 1.0, 1.5]);
        t.sample(-1.0, &mut o);
        assert_eq!(o, [0.0; 3]);
        t.sample(5.0, &mut o);
        assert_eq!(o, [2.0, 4.0, 6.0]);
        let t = track(
            Interpolation::Step,
            Property::Translation,
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 2.0, 4.0, 6.0],
            3,
        );
        t.sample(0.999, &mut o);
        assert_eq!(o, [0.0; 3]);
        t.sample(1.0, &mut o);
        assert_eq!(o, [2.0, 4.0, 6.0]);
        // cubic: a(0) v(0) b(0) a(1) v(1) b(1), scalar; with zero tangents a smoothstep
        let mut s = [0.0];
        let t = track(
            Interpolation::CubicSpline,
            Property::MorphTargetWeights,
            &[0.0, 2.0],
            &[9.0, 0.0, 0.0, 0.0, 1.0, 9.0],
            1,
        );
        t.sample(1.0, &mut s);
        assert!((s[0] - 0.5).abs() < 1e-12);
        // tangents are scaled by the key interval (2): out-tangent 1 of key 0
        let t = track(
            Interpolation::CubicSpline,
            Property::MorphTargetWeights,
            &[0.0, 2.0],
            &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            1,
        );
        t.sample(1.0, &mut s);
        assert!((s[0] - 2.0 * 0.125).abs() < 1e-12, "{}", s[0]);
    }

    #[test]
    fn slerp_takes_the_short_way_and_normalises() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = slerp(&[0.0, 0.0, 0.0, 1.0], &[0.0, 0.0, h, h], 0.5);
        let a = std::f64::consts::PI / 8.0;
        assert!((q[2] - a.sin()).abs() < 1e-12 && (q[3] - a.cos()).abs() < 1e-12);
        let q = slerp(&[0.0, 0.0, 0.0, 1.0], &[0.0, 0.0, -h, -h], 0.5);
        assert!((q[2] - a.sin()).abs() < 1e-12 && (q[3] - a.cos()).abs() < 1e-12);
        let q = slerp(&[0.0, 0.0, 0.0, 1.0], &[0.0, 0.0, 0.0, 1.0], 0.3);
        assert_eq!(q, [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn frame_times_default_to_uniform_keys() {
        let keys: Vec<f64> = (0..5).map(|i| f64::from(i as f32 / 24.0)).collect();
        assert_eq!(frame_times(&keys, None, false).unwrap(), keys);
        let t = frame_times(&keys, Some(48.0), false).unwrap();
        assert_eq!(t.len(), 9);
        let uneven = [0.0, 0.1, 1.0];
        assert_eq!(frame_times(&uneven, None, false).unwrap().len(), 31);
        assert_eq!(frame_times(&uneven, None, true).unwrap(), uneven.to_vec());
        assert_eq!(frame_times(&[0.0, 1e30], Some(30.0), false), None);
    }
}
