//! Writing an animated mesh as glTF 2.0 (`.glb`, or `.gltf` with the buffer embedded
//! as a base64 `data:` URI): the base mesh is frame 0, every later frame is one morph
//! target (its displacement from frame 0), and one animation drives the target weights
//! with `STEP` interpolation, one-hot per frame, so any viewer plays the frames as
//! baked. See [`super`] for what is kept from a glTF source.

use std::path::Path;

use dynmesh::Sequence;
use serde_json::{json, Value};

use super::load::{base64_encode, GltfFile};
use super::BakedClip;
use crate::error::{write_file, ErrorKind, IoError};

/// Materials, textures, samplers and images of a glTF source, to copy to the output.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceMaterials {
    /// The source's `materials`, `textures`, `samplers` and `images` arrays (JSON).
    pub json: serde_json::Map<String, Value>,
    /// For each image held in a buffer view of the source: its bytes (the image's
    /// `bufferView` is rewritten to a view of the output buffer).
    pub image_data: Vec<Option<Vec<u8>>>,
    /// The material and texture extensions the source uses (`KHR_materials_*`,
    /// `KHR_texture_*`, `EXT_texture_*`), and those it requires.
    pub extensions_used: Vec<String>,
    /// See `extensions_used`.
    pub extensions_required: Vec<String>,
    /// `asset.copyright` of the source (kept: licences such as CC-BY ask for it).
    pub copyright: Option<String>,
}

impl SourceMaterials {
    /// Collects them from a loaded file.
    pub fn from_file(file: &GltfFile) -> Result<SourceMaterials, IoError> {
        let mut json = serde_json::Map::new();
        for k in ["materials", "textures", "samplers", "images"] {
            if let Some(v) = file.json.get(k) {
                json.insert(k.to_string(), v.clone());
            }
        }
        let mut image_data = Vec::new();
        for img in file.document.images() {
            image_data.push(match img.source() {
                gltf::image::Source::View { view, .. } => Some(
                    file.view_bytes(&view)
                        .map_err(|m| {
                            file.err(ErrorKind::BadHeader, format!("image {}: {m}", img.index()))
                        })?
                        .to_vec(),
                ),
                gltf::image::Source::Uri { .. } => None,
            });
        }
        let keep = |e: &&str| {
            e.starts_with("KHR_materials_")
                || e.starts_with("KHR_texture_")
                || e.starts_with("EXT_texture_")
        };
        Ok(SourceMaterials {
            json,
            image_data,
            extensions_used: file
                .document
                .extensions_used()
                .filter(keep)
                .map(str::to_string)
                .collect(),
            extensions_required: file
                .document
                .extensions_required()
                .filter(keep)
                .map(str::to_string)
                .collect(),
            copyright: file
                .json
                .get("asset")
                .and_then(|a| a.get("copyright"))
                .and_then(|c| c.as_str())
                .map(str::to_string),
        })
    }
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    /// A float accessor of `type_` (`SCALAR`, `VEC2`, ...); min/max when `bounds`.
    fn floats(
        &mut self,
        data: &[f32],
        type_: &str,
        n: usize,
        bounds: bool,
        target: Option<u32>,
    ) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let mut a = json!({
            "bufferView": view,
            "componentType": 5126,
            "count": data.len() / n,
            "type": type_,
        });
        if bounds && !data.is_empty() {
            let mut lo = vec![f32::INFINITY; n];
            let mut hi = vec![f32::NEG_INFINITY; n];
            for c in data.chunks_exact(n) {
                for k in 0..n {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn indices(&mut self, idx: &[u32]) -> usize {
        let max = idx.iter().copied().max().unwrap_or(0);
        let (bytes, ct): (Vec<u8>, u32) = if max < 65535 {
            (
                idx.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(),
                5123,
            )
        } else {
            (idx.iter().flat_map(|&i| i.to_le_bytes()).collect(), 5125)
        };
        let view = self.view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
        self.accessors.push(json!({
            "bufferView": view, "componentType": ct, "count": idx.len(), "type": "SCALAR",
            "min": [idx.iter().copied().min().unwrap_or(0)], "max": [max],
        }));
        self.accessors.len() - 1
    }
}

/// One output primitive: vertex positions per frame come from `vertex(i)` of the
/// sequence.
struct OutPrim<'a> {
    /// Sequence vertex of each output vertex.
    vertices: Vec<u32>,
    triangles: Vec<[u32; 3]>,
    material: Option<usize>,
    attributes: &'a [super::VertexAttribute],
}

/// The bytes of a glTF file holding `seq`; with `clip` (the bake `seq` was made from,
/// welded), vertices are split again and the source's primitives, UVs, colours and
/// materials are kept. `binary` writes GLB, else JSON with an embedded buffer.
pub fn gltf_bytes(
    seq: &Sequence,
    clip: Option<&BakedClip>,
    binary: bool,
    path: &Path,
) -> Result<Vec<u8>, IoError> {
    let f = seq.frame_count();
    let nv = seq.vertex_count();
    let mut prims = Vec::new();
    let empty: &[super::VertexAttribute] = &[];
    let times: Vec<f64> = match clip {
        Some(c) => {
            if c.sequence.vertex_count() != nv {
                return Err(IoError::new(
                    ErrorKind::Inconsistent,
                    path,
                    format!(
                        "the sequence has {nv} vertices, but the glTF bake it should come from has {} (welded)",
                        c.sequence.vertex_count()
                    ),
                ));
            }
            for p in &c.primitives {
                let first = p.first_vertex as usize;
                let range = first..first + p.vertex_count as usize;
                prims.push(OutPrim {
                    vertices: c.split_map[range].to_vec(),
                    triangles: p
                        .triangles
                        .iter()
                        .map(|t| t.map(|i| i - p.first_vertex))
                        .collect(),
                    material: p.material,
                    attributes: &p.attributes,
                });
            }
            if c.times.len() == f {
                c.times.clone()
            } else {
                (0..f).map(|i| i as f64 / 30.0).collect()
            }
        }
        None => {
            prims.push(OutPrim {
                vertices: (0..nv as u32).collect(),
                triangles: seq.connectivity().triangles(),
                material: None,
                attributes: empty,
            });
            (0..f).map(|i| i as f64 / 30.0).collect()
        }
    };
    let materials = clip.and_then(|c| c.materials.as_ref());
    let mut b = Builder::default();
    let mut prim_json = Vec::new();
    let base = seq.frame(0);
    for p in &prims {
        let pos0: Vec<f32> = p
            .vertices
            .iter()
            .flat_map(|&v| base[v as usize * 3..v as usize * 3 + 3].iter().copied())
            .collect();
        let mut pj = b.primitive(&pos0, p.attributes, &p.triangles, p.material, materials);
        let mut targets = Vec::new();
        for fr in 1..f {
            let cur = seq.frame(fr);
            let d: Vec<f32> = p
                .vertices
                .iter()
                .flat_map(|&v| {
                    let i = v as usize * 3;
                    (0..3).map(move |k| (f64::from(cur[i + k]) - f64::from(base[i + k])) as f32)
                })
                .collect();
            targets.push(json!({"POSITION": b.floats(&d, "VEC3", 3, true, Some(ARRAY_BUFFER))}));
        }
        if !targets.is_empty() {
            pj["targets"] = json!(targets);
        }
        prim_json.push(pj);
    }
    let nt = f.saturating_sub(1);
    let mut mesh = json!({"name": "dynmesh", "primitives": prim_json});
    let mut animations = None;
    if nt > 0 {
        mesh["weights"] = json!(vec![0.0f32; nt]);
        let names: Vec<String> = (1..f).map(|i| format!("frame {i}")).collect();
        mesh["extras"] = json!({"targetNames": names});
        let t32: Vec<f32> = times.iter().map(|&t| t as f32).collect();
        let input = b.floats(&t32, "SCALAR", 1, true, None);
        let mut w = vec![0.0f32; f * nt];
        for fr in 1..f {
            w[fr * nt + fr - 1] = 1.0;
        }
        let output = b.floats(&w, "SCALAR", 1, false, None);
        animations = Some(json!([{
            "name": clip.map_or("dynmesh", |c| c.clip_name.as_str()),
            "samplers": [{"input": input, "output": output, "interpolation": "STEP"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}],
        }]));
    }
    b.finish(mesh, animations, materials, &[], binary, path)
}

/// One primitive of a compressed glTF (see [`super::compressed`]).
pub(crate) struct StreamPrimitive<'a> {
    /// The primitive baked (attributes, triangles, material).
    pub primitive: &'a super::BakedPrimitive,
    /// `POSITION`: the stream's decoded frame 0 per primitive vertex.
    pub position: Vec<f32>,
    /// Primitive vertex → stream vertex.
    pub vertex_map: &'a [u32],
    /// The encoded stream.
    pub stream: &'a [u8],
    /// Its frame count.
    pub frame_count: usize,
}

/// The bytes of a glTF whose primitives carry their streams under
/// `DYNMESH_vertex_animation` (no morph targets, no animation).
pub(crate) fn stream_gltf_bytes(
    clip: &BakedClip,
    prims: &[StreamPrimitive<'_>],
    frame_rate: f32,
    binary: bool,
    path: &Path,
) -> Result<Vec<u8>, IoError> {
    let materials = clip.materials.as_ref();
    let mut b = Builder::default();
    let mut prim_json = Vec::new();
    for s in prims {
        let p = s.primitive;
        let triangles: Vec<[u32; 3]> = p
            .triangles
            .iter()
            .map(|t| t.map(|i| i - p.first_vertex))
            .collect();
        let mut pj = b.primitive(
            &s.position,
            &p.attributes,
            &triangles,
            p.material,
            materials,
        );
        let view = b.view(s.stream, None);
        let bytes: Vec<u8> = s.vertex_map.iter().flat_map(|i| i.to_le_bytes()).collect();
        let map_view = b.view(&bytes, None);
        b.accessors.push(json!({
            "bufferView": map_view, "componentType": 5125, "count": s.vertex_map.len(), "type": "SCALAR",
        }));
        let map = b.accessors.len() - 1;
        pj["extensions"] = json!({ super::compressed::EXTENSION: {
            "bufferView": view,
            "vertexMap": map,
            "frameCount": s.frame_count,
            "frameRate": frame_rate,
        }});
        prim_json.push(pj);
    }
    let mesh = json!({"name": "dynmesh", "primitives": prim_json});
    b.finish(
        mesh,
        None,
        materials,
        &[super::compressed::EXTENSION],
        binary,
        path,
    )
}

impl Builder {
    /// A primitive's JSON: `POSITION` from `position`, the kept attributes, indices
    /// (`triangles` over its own vertices) and material.
    fn primitive(
        &mut self,
        position: &[f32],
        attributes: &[super::VertexAttribute],
        triangles: &[[u32; 3]],
        material: Option<usize>,
        materials: Option<&SourceMaterials>,
    ) -> Value {
        let mut attrs = serde_json::Map::new();
        attrs.insert(
            "POSITION".into(),
            json!(self.floats(position, "VEC3", 3, true, Some(ARRAY_BUFFER))),
        );
        for a in attributes {
            let t = ["", "SCALAR", "VEC2", "VEC3", "VEC4"][a.components.min(4)];
            attrs.insert(
                a.semantic.clone(),
                json!(self.floats(&a.data, t, a.components, false, Some(ARRAY_BUFFER))),
            );
        }
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let mut pj = json!({"attributes": Value::Object(attrs), "mode": 4});
        if !flat.is_empty() {
            pj["indices"] = json!(self.indices(&flat));
        }
        if let (Some(m), Some(_)) = (material, materials) {
            pj["material"] = json!(m);
        }
        pj
    }

    /// The file: one node holding `mesh`, the animations, the source's materials and
    /// extensions (with `extra_used` in `extensionsUsed`), as GLB or `.gltf`.
    fn finish(
        mut self,
        mesh: Value,
        animations: Option<Value>,
        materials: Option<&SourceMaterials>,
        extra_used: &[&str],
        binary: bool,
        path: &Path,
    ) -> Result<Vec<u8>, IoError> {
        let mut root = json!({
            "asset": {"version": "2.0", "generator": concat!("dynmesh ", env!("CARGO_PKG_VERSION"))},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0, "name": "dynmesh"}],
        });
        if let Some(c) = materials.and_then(|m| m.copyright.as_ref()) {
            root["asset"]["copyright"] = json!(c);
        }
        if let Some(a) = animations {
            root["animations"] = a;
        }
        root["meshes"] = json!([mesh]);
        let mut used: Vec<String> = extra_used.iter().map(|s| s.to_string()).collect();
        if let Some(m) = materials {
            for (k, v) in &m.json {
                root[k.as_str()] = v.clone();
            }
            if let Some(Value::Array(images)) = root.get_mut("images") {
                for (i, img) in images.iter_mut().enumerate() {
                    if let Some(Some(data)) = m.image_data.get(i) {
                        let view = self.view(data, None);
                        img["bufferView"] = json!(view);
                    }
                }
            }
            used.extend(m.extensions_used.iter().cloned());
            if !m.extensions_required.is_empty() {
                root["extensionsRequired"] = json!(m.extensions_required);
            }
        }
        if !used.is_empty() {
            root["extensionsUsed"] = json!(used);
        }
        let mut bin = self.bin;
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let mut buffer = json!({"byteLength": bin.len()});
        if !binary {
            buffer["uri"] = json!(format!(
                "data:application/octet-stream;base64,{}",
                base64_encode(&bin)
            ));
        }
        root["buffers"] = json!([buffer]);
        root["bufferViews"] = json!(self.views);
        root["accessors"] = json!(self.accessors);
        let text = serde_json::to_vec(&root)
            .map_err(|e| IoError::new(ErrorKind::Io, path, e.to_string()))?;
        if !binary {
            return Ok(text);
        }
        let mut js = text;
        while !js.len().is_multiple_of(4) {
            js.push(b' ');
        }
        let total = 12 + 8 + js.len() + 8 + bin.len();
        let total32 = u32::try_from(total)
            .map_err(|_| IoError::new(ErrorKind::BadHeader, path, format!("{total} bytes do not fit a GLB (4 GiB at most); write .gltf frames or lower the frame rate")))?;
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&total32.to_le_bytes());
        out.extend_from_slice(&(js.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&js);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        Ok(out)
    }
}

/// Writes `seq` as glTF to `path` (GLB for `.glb`, else JSON with an embedded buffer);
/// see [`gltf_bytes`].
pub fn write_gltf(path: &Path, seq: &Sequence, clip: Option<&BakedClip>) -> Result<(), IoError> {
    let binary = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let bytes = gltf_bytes(seq, clip, binary, path)?;
    write_file(path, &bytes)
}
