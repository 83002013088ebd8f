//! Loading a `.gltf` / `.glb`: the document (parsed and validated by the `gltf` crate),
//! its buffers (GLB binary chunk, base64 `data:` URIs, files beside it), and accessor
//! reading with every bound checked, so a broken file gives an error naming the
//! accessor, never a panic.

use std::path::{Path, PathBuf};

use gltf::accessor::{DataType, Dimensions};
use gltf::Accessor;

use crate::error::{read_file, ErrorKind, IoError};

/// A loaded glTF file: the document, its resolved buffers and its raw JSON (kept to copy
/// materials, textures and extensions to the output verbatim).
pub struct GltfFile {
    /// The file it was read from (named in every error).
    pub path: PathBuf,
    /// The glTF document.
    pub document: gltf::Document,
    /// The data of every buffer, in buffer order.
    pub buffers: Vec<Vec<u8>>,
    /// The JSON of the file, as parsed by `serde_json`.
    pub json: serde_json::Value,
}

impl GltfFile {
    /// Reads and parses `path` (`.gltf` with embedded or external buffers, or `.glb`).
    pub fn open(path: &Path) -> Result<GltfFile, IoError> {
        let bytes = read_file(path)?;
        GltfFile::from_bytes(&bytes, path)
    }

    /// Parses the bytes of a `.gltf` or `.glb` file; `path` names it in errors and
    /// locates external buffers.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<GltfFile, IoError> {
        let syntax = |m: String| IoError::new(ErrorKind::Syntax, path, m);
        let (json_bytes, blob): (Vec<u8>, Option<Vec<u8>>) = if bytes.starts_with(b"glTF") {
            let (json, bin) =
                split_glb(bytes).map_err(|e| syntax(format!("not a valid GLB container: {e}")))?;
            (json.to_vec(), bin.map(<[u8]>::to_vec))
        } else {
            (bytes.to_vec(), None)
        };
        let json: serde_json::Value = serde_json::from_slice(&json_bytes)
            .map_err(|e| syntax(format!("the glTF JSON does not parse: {e}")))?;
        let root: gltf::json::Root = serde_json::from_slice(&json_bytes)
            .map_err(|e| syntax(format!("not a glTF 2.0 document: {e}")))?;
        // the gltf crate indexes (and unwraps) some references without checking them
        // (gltf-json 1.4 mesh.rs validates POSITION through a raw index; gltf 1.4
        // unwraps a channel's target node): check every reference first
        check_references(&root)
            .map_err(|m| IoError::new(ErrorKind::BadHeader, path, format!("invalid glTF: {m}")))?;
        let document = gltf::Document::from_json(root).map_err(|e| {
            let msg = match e {
                gltf::Error::Validation(list) => list
                    .iter()
                    .take(3)
                    .map(|(p, err)| format!("{p}: {err}"))
                    .collect::<Vec<_>>()
                    .join("; "),
                other => other.to_string(),
            };
            IoError::new(ErrorKind::BadHeader, path, format!("invalid glTF: {msg}"))
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut buffers = Vec::new();
        for b in document.buffers() {
            let data = match b.source() {
                gltf::buffer::Source::Bin => blob.clone().ok_or_else(|| {
                    IoError::new(
                        ErrorKind::Truncated,
                        path,
                        format!(
                            "buffer {} refers to the GLB binary chunk, which is absent",
                            b.index()
                        ),
                    )
                })?,
                gltf::buffer::Source::Uri(uri) => load_uri(uri, base, path).map_err(|m| {
                    IoError::new(
                        ErrorKind::Syntax,
                        path,
                        format!("buffer {}: {m}", b.index()),
                    )
                })?,
            };
            if data.len() < b.length() {
                return Err(IoError::new(
                    ErrorKind::Truncated,
                    path,
                    format!(
                        "buffer {} holds {} bytes but declares byteLength {}",
                        b.index(),
                        data.len(),
                        b.length()
                    ),
                ));
            }
            buffers.push(data);
        }
        Ok(GltfFile {
            path: path.to_path_buf(),
            document,
            buffers,
            json,
        })
    }

    /// An error about this file.
    pub(crate) fn err(&self, kind: ErrorKind, msg: impl Into<String>) -> IoError {
        IoError::new(kind, &self.path, msg)
    }

    /// The bytes of a buffer view (bounds checked).
    pub(crate) fn view_bytes(&self, view: &gltf::buffer::View) -> Result<&[u8], String> {
        let buf = self
            .buffers
            .get(view.buffer().index())
            .ok_or_else(|| format!("bufferView {} refers to a missing buffer", view.index()))?;
        let end = view.offset().checked_add(view.length());
        match end {
            Some(end) if end <= buf.len() => Ok(&buf[view.offset()..end]),
            _ => Err(format!(
                "bufferView {} (offset {}, length {}) runs past the end of buffer {} ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index(),
                buf.len()
            )),
        }
    }

    /// Reads an accessor as `count * components` doubles (normalized integers mapped to
    /// `[0, 1]` / `[-1, 1]` as the specification says; sparse substitution applied).
    /// `what` describes the accessor's use for the error message.
    pub fn read_f64(&self, acc: &Accessor, what: &str) -> Result<Vec<f64>, IoError> {
        self.read_impl(acc).map_err(|m| {
            self.err(
                ErrorKind::BadHeader,
                format!("accessor {} ({what}): {m}", acc.index()),
            )
        })
    }

    /// Reads an integer accessor (indices, joints) as `u32`s.
    pub fn read_u32(&self, acc: &Accessor, what: &str) -> Result<Vec<u32>, IoError> {
        let bad = |m: String| {
            self.err(
                ErrorKind::BadHeader,
                format!("accessor {} ({what}): {m}", acc.index()),
            )
        };
        if acc.data_type() == DataType::F32 || acc.normalized() {
            return Err(bad(
                "expected unsigned integers, found floats or normalized integers".into(),
            ));
        }
        let v = self.read_impl(acc).map_err(bad)?;
        v.iter()
            .map(|&x| {
                if x >= 0.0 && x <= f64::from(u32::MAX) {
                    Ok(x as u32)
                } else {
                    Err(bad(format!("negative index {x}")))
                }
            })
            .collect()
    }

    fn read_impl(&self, acc: &Accessor) -> Result<Vec<f64>, String> {
        let n = components(acc.dimensions());
        let csize = acc.data_type().size();
        if matches!(acc.dimensions(), Dimensions::Mat2 | Dimensions::Mat3) && csize < 4 {
            return Err("matrices of 8- or 16-bit components are not supported".into());
        }
        let count = acc.count();
        let total = count
            .checked_mul(n)
            .filter(|&t| t <= 1 << 31)
            .ok_or("count too large")?;
        let mut out = vec![0.0f64; total];
        let elem = n * csize;
        if let Some(view) = acc.view() {
            let bytes = self.view_bytes(&view)?;
            let stride = view.stride().unwrap_or(elem);
            if stride < elem {
                return Err(format!(
                    "byteStride {stride} is smaller than an element ({elem} bytes)"
                ));
            }
            if count > 0 {
                let need = acc
                    .offset()
                    .checked_add(stride.checked_mul(count - 1).ok_or("too large")?)
                    .and_then(|x| x.checked_add(elem))
                    .ok_or("too large")?;
                if need > bytes.len() {
                    return Err(format!(
                        "{count} elements of {elem} bytes (stride {stride}, offset {}) need {need} bytes, but bufferView {} has {}",
                        acc.offset(),
                        view.index(),
                        bytes.len()
                    ));
                }
            }
            for i in 0..count {
                let at = acc.offset() + i * stride;
                for k in 0..n {
                    out[i * n + k] =
                        component(&bytes[at + k * csize..], acc.data_type(), acc.normalized());
                }
            }
        }
        if let Some(sparse) = acc.sparse() {
            let m = sparse.count();
            let iv = sparse.indices();
            let ibytes = self.view_bytes(&iv.view())?;
            let itype = match iv.index_type() {
                gltf::accessor::sparse::IndexType::U8 => DataType::U8,
                gltf::accessor::sparse::IndexType::U16 => DataType::U16,
                gltf::accessor::sparse::IndexType::U32 => DataType::U32,
            };
            let isize = itype.size();
            let vv = sparse.values();
            let vbytes = self.view_bytes(&vv.view())?;
            if iv.offset() + m * isize > ibytes.len() || vv.offset() + m * elem > vbytes.len() {
                return Err(format!(
                    "sparse part of {m} elements runs past its bufferView"
                ));
            }
            for j in 0..m {
                let idx = component(&ibytes[iv.offset() + j * isize..], itype, false) as usize;
                if idx >= count {
                    return Err(format!("sparse index {idx} is not below count {count}"));
                }
                for k in 0..n {
                    out[idx * n + k] = component(
                        &vbytes[vv.offset() + j * elem + k * csize..],
                        acc.data_type(),
                        acc.normalized(),
                    );
                }
            }
        }
        if let Some(i) = out.iter().position(|x| !x.is_finite()) {
            return Err(format!("element {} is not finite", i / n));
        }
        Ok(out)
    }
}

/// Number of components of an accessor type.
pub(crate) fn components(d: Dimensions) -> usize {
    match d {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 | Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    }
}

/// One little-endian component (the slice is long enough: checked by the caller).
fn component(b: &[u8], t: DataType, normalized: bool) -> f64 {
    match t {
        DataType::I8 => {
            let c = f64::from(b[0] as i8);
            if normalized {
                (c / 127.0).max(-1.0)
            } else {
                c
            }
        }
        DataType::U8 => {
            let c = f64::from(b[0]);
            if normalized {
                c / 255.0
            } else {
                c
            }
        }
        DataType::I16 => {
            let c = f64::from(i16::from_le_bytes([b[0], b[1]]));
            if normalized {
                (c / 32767.0).max(-1.0)
            } else {
                c
            }
        }
        DataType::U16 => {
            let c = f64::from(u16::from_le_bytes([b[0], b[1]]));
            if normalized {
                c / 65535.0
            } else {
                c
            }
        }
        DataType::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        DataType::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
    }
}

/// The bytes of a buffer URI: `data:...;base64,...` or a file relative to `base`.
fn load_uri(uri: &str, base: &Path, file: &Path) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, data) = rest
            .split_once(";base64,")
            .ok_or("a data: URI that is not base64")?;
        return base64_decode(data).ok_or_else(|| "bad base64 in a data: URI".to_string());
    }
    if uri.contains("://") {
        return Err(format!("URI scheme of '{uri}' is not supported"));
    }
    let rel = percent_decode(uri);
    let p = base.join(&rel);
    std::fs::read(&p).map_err(|e| {
        format!(
            "cannot read {} (referenced by {}): {e}",
            p.display(),
            file.display()
        )
    })
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            let hex = std::str::from_utf8(&b[i + 1..i + 3]).unwrap_or("");
            if let Ok(v) = u8::from_str_radix(hex, 16) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Standard base64 (padding optional, whitespace not allowed).
pub(crate) fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for &c in s.trim_end_matches('=').as_bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// Standard base64 with padding.
pub(crate) fn base64_encode(b: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(b.len().div_ceil(3) * 4);
    for c in b.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        s.push(T[(n >> 18) as usize & 63] as char);
        s.push(T[(n >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            T[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            T[n as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

/// Checks that every index the baker and the gltf crate follow names an existing item.
fn check_references(root: &gltf::json::Root) -> Result<(), String> {
    let (nodes, accessors, meshes, skins, views, buffers) = (
        root.nodes.len(),
        root.accessors.len(),
        root.meshes.len(),
        root.skins.len(),
        root.buffer_views.len(),
        root.buffers.len(),
    );
    let check = |what: String, index: usize, count: usize| {
        if index < count {
            Ok(())
        } else {
            Err(format!(
                "{what} refers to item {index}, but there are {count}"
            ))
        }
    };
    use gltf::json::validation::Checked;
    let valid = |what: String, ok: bool| {
        if ok {
            Ok(())
        } else {
            Err(format!("{what} has a value glTF 2.0 does not define"))
        }
    };
    for (i, a) in root.animations.iter().enumerate() {
        for (j, c) in a.channels.iter().enumerate() {
            valid(
                format!("animation {i} channel {j} target path"),
                matches!(c.target.path, Checked::Valid(_)),
            )?;
            check(
                format!("animation {i} channel {j} target"),
                c.target.node.value(),
                nodes,
            )?;
            check(
                format!("animation {i} channel {j} sampler"),
                c.sampler.value(),
                a.samplers.len(),
            )?;
        }
        for (j, s) in a.samplers.iter().enumerate() {
            check(
                format!("animation {i} sampler {j} input"),
                s.input.value(),
                accessors,
            )?;
            check(
                format!("animation {i} sampler {j} output"),
                s.output.value(),
                accessors,
            )?;
        }
    }
    for (i, n) in root.nodes.iter().enumerate() {
        for c in n.children.iter().flatten() {
            check(format!("node {i} child"), c.value(), nodes)?;
        }
        if let Some(m) = &n.mesh {
            check(format!("node {i} mesh"), m.value(), meshes)?;
        }
        if let Some(s) = &n.skin {
            check(format!("node {i} skin"), s.value(), skins)?;
        }
    }
    for (i, s) in root.skins.iter().enumerate() {
        for j in &s.joints {
            check(format!("skin {i} joint"), j.value(), nodes)?;
        }
        if let Some(m) = &s.inverse_bind_matrices {
            check(
                format!("skin {i} inverseBindMatrices"),
                m.value(),
                accessors,
            )?;
        }
        if let Some(k) = &s.skeleton {
            check(format!("skin {i} skeleton"), k.value(), nodes)?;
        }
    }
    for (i, sc) in root.scenes.iter().enumerate() {
        for n in &sc.nodes {
            check(format!("scene {i} node"), n.value(), nodes)?;
        }
    }
    if let Some(sc) = &root.scene {
        check("the default scene".into(), sc.value(), root.scenes.len())?;
    }
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let at = || format!("mesh {m} primitive {p}");
            valid(
                format!("{} mode", at()),
                matches!(prim.mode, Checked::Valid(_)),
            )?;
            for index in prim.attributes.values() {
                check(format!("{} attribute", at()), index.value(), accessors)?;
            }
            if let Some(i) = &prim.indices {
                check(format!("{} indices", at()), i.value(), accessors)?;
            }
            if let Some(mat) = &prim.material {
                check(
                    format!("{} material", at()),
                    mat.value(),
                    root.materials.len(),
                )?;
            }
            for t in prim.targets.iter().flatten() {
                for a in [&t.positions, &t.normals, &t.tangents]
                    .into_iter()
                    .flatten()
                {
                    check(format!("{} morph target", at()), a.value(), accessors)?;
                }
            }
        }
    }
    for (i, a) in root.accessors.iter().enumerate() {
        valid(
            format!("accessor {i} componentType"),
            matches!(a.component_type, Checked::Valid(_)),
        )?;
        valid(
            format!("accessor {i} type"),
            matches!(a.type_, Checked::Valid(_)),
        )?;
        if let Some(sp) = &a.sparse {
            valid(
                format!("accessor {i} sparse indices componentType"),
                matches!(sp.indices.component_type, Checked::Valid(_)),
            )?;
        }
        if let Some(v) = &a.buffer_view {
            check(format!("accessor {i} bufferView"), v.value(), views)?;
        }
        if let Some(sp) = &a.sparse {
            check(
                format!("accessor {i} sparse indices"),
                sp.indices.buffer_view.value(),
                views,
            )?;
            check(
                format!("accessor {i} sparse values"),
                sp.values.buffer_view.value(),
                views,
            )?;
        }
    }
    for (i, v) in root.buffer_views.iter().enumerate() {
        check(format!("bufferView {i} buffer"), v.buffer.value(), buffers)?;
    }
    Ok(())
}

/// Splits a GLB container into its JSON chunk and optional BIN chunk, checking every
/// length against the bytes (written here rather than taken from the `gltf` crate,
/// whose `Glb::from_slice` subtracts before it checks).
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    let u32_at = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let version = u32_at(4).ok_or("the 12-byte header is cut short")?;
    if version != 2 {
        return Err(format!("version {version}; only glTF 2 is supported"));
    }
    let length = u32_at(8).ok_or("the 12-byte header is cut short")? as usize;
    if length > bytes.len() {
        return Err(format!(
            "the header says {length} bytes, but the file has {}",
            bytes.len()
        ));
    }
    let data = &bytes[..length];
    // (type, body, offset of the next chunk)
    type Chunk<'a> = Option<(&'a [u8; 4], &'a [u8], usize)>;
    let chunk = |at: usize| -> Result<Chunk<'_>, String> {
        if at >= data.len() {
            return Ok(None);
        }
        let len = u32_at(at)
            .filter(|_| at + 8 <= data.len())
            .ok_or("a chunk header is cut short")? as usize;
        let kind: &[u8; 4] = data
            .get(at + 4..at + 8)
            .and_then(|k| k.try_into().ok())
            .ok_or("a chunk header is cut short")?;
        let body = data
            .get(at + 8..(at + 8).saturating_add(len))
            .ok_or_else(|| format!("a chunk of {len} bytes runs past the end"))?;
        Ok(Some((kind, body, at + 8 + len)))
    };
    let Some((kind, json, next)) = chunk(12)? else {
        return Err("no JSON chunk".into());
    };
    if kind != b"JSON" {
        return Err("the first chunk is not JSON".into());
    }
    let bin = match chunk(next)? {
        Some((b"BIN\0", body, _)) => Some(body),
        _ => None,
    };
    Ok((json, bin))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip() {
        for n in 0..20u8 {
            let data: Vec<u8> = (0..n).map(|i| i.wrapping_mul(37).wrapping_add(n)).collect();
            assert_eq!(base64_decode(&base64_encode(&data)).unwrap(), data);
        }
        assert_eq!(base64_encode(b"Man"), "TWFu");
        assert_eq!(base64_decode("TWE=").unwrap(), b"Ma");
        assert!(base64_decode("a b").is_none());
        assert_eq!(percent_decode("a%20b.bin"), "a b.bin");
    }
}
