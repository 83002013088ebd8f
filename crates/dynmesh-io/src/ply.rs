//! PLY (Stanford polygon file), ascii, binary little-endian and binary big-endian.
//!
//! Reading: the `vertex` element must have scalar properties `x`, `y`, `z` (any scalar
//! type: `char`/`int8`, `uchar`/`uint8`, `short`/`int16`, `ushort`/`uint16`, `int`/`int32`,
//! `uint`/`uint32`, `float`/`float32`, `double`/`float64`); the optional `face` element
//! must have a list property `vertex_indices` or `vertex_index` (any count and index
//! types). All other elements and properties are skipped (their bytes are read and
//! discarded in binary files). Doubles are rounded to the nearest `f32`.
//!
//! Writing: `float` x, y, z and `list uchar int vertex_indices` (`uint` when a face has
//! more than 255 corners or indices do not fit `int`), ascii or binary little-endian.
//!
//! The parser is hand-written (see the crate docs): errors give `file:line` (ascii) or
//! the byte offset (binary), and claimed element counts are checked against the bytes
//! left before anything is allocated.

use std::fmt::Write as _;
use std::path::Path;

use dynmesh::Connectivity;

use crate::error::{read_file, write_file, ErrorKind, IoError, Location};
use crate::{parse_i64, push_face_checked, MeshFrame};

/// Reads one PLY file.
pub fn read_ply(path: &Path) -> Result<MeshFrame, IoError> {
    let bytes = read_file(path)?;
    parse_ply(&bytes, path)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    /// Byte offset of the body.
    body: usize,
    /// Number of lines of the header (the body starts on the next line in ascii files).
    lines: usize,
}

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header, IoError> {
    let err = |kind, line: usize, msg: String| IoError::new(kind, path, msg).at_line(line);
    let mut pos = 0;
    let mut line_no = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= bytes.len() {
            return Err(err(
                ErrorKind::Truncated,
                line_no.max(1),
                "truncated: no end_header line".to_string(),
            ));
        }
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| pos + p);
        let raw = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        line_no += 1;
        let line = String::from_utf8_lossy(raw);
        let mut t = line.split_ascii_whitespace();
        let kw = t.next().unwrap_or("");
        if line_no == 1 {
            if kw != "ply" {
                return Err(err(
                    ErrorKind::Syntax,
                    1,
                    "not a PLY file (first line is not \"ply\")".to_string(),
                ));
            }
            continue;
        }
        match kw {
            "" | "comment" | "obj_info" => {}
            "format" => {
                encoding = Some(match t.next() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::BinaryLe,
                    Some("binary_big_endian") => Encoding::BinaryBe,
                    other => {
                        return Err(err(
                            ErrorKind::Unsupported,
                            line_no,
                            format!("unknown PLY format {:?}", other.unwrap_or("")),
                        ))
                    }
                });
            }
            "element" => {
                let name = t.next().unwrap_or("").to_string();
                let count = t
                    .next()
                    .and_then(|c| c.parse::<u64>().ok())
                    .ok_or_else(|| {
                        err(
                            ErrorKind::BadHeader,
                            line_no,
                            format!("element {name:?} has no valid count"),
                        )
                    })?;
                elements.push(Element {
                    name,
                    count,
                    props: Vec::new(),
                });
            }
            "property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(err(
                        ErrorKind::Syntax,
                        line_no,
                        "property before any element".to_string(),
                    ));
                };
                let words: Vec<&str> = t.collect();
                let bad = || {
                    err(
                        ErrorKind::Syntax,
                        line_no,
                        format!("bad property line {:?}", line.trim()),
                    )
                };
                let prop = if words.first() == Some(&"list") {
                    if words.len() != 4 {
                        return Err(bad());
                    }
                    let count = Scalar::parse(words[1]).ok_or_else(bad)?;
                    let item = Scalar::parse(words[2]).ok_or_else(bad)?;
                    if matches!(count, Scalar::F32 | Scalar::F64) {
                        return Err(bad());
                    }
                    Property {
                        name: words[3].to_string(),
                        kind: Kind::List { count, item },
                    }
                } else {
                    if words.len() != 2 {
                        return Err(bad());
                    }
                    Property {
                        name: words[1].to_string(),
                        kind: Kind::Scalar(Scalar::parse(words[0]).ok_or_else(bad)?),
                    }
                };
                el.props.push(prop);
            }
            "end_header" => break,
            other => {
                return Err(err(
                    ErrorKind::Syntax,
                    line_no,
                    format!("unknown header keyword {other:?}"),
                ))
            }
        }
    }
    let encoding = encoding.ok_or_else(|| {
        err(
            ErrorKind::Syntax,
            line_no,
            "no format line in the header".to_string(),
        )
    })?;
    Ok(Header {
        encoding,
        elements,
        body: pos,
        lines: line_no,
    })
}

/// A source of property values: ascii tokens or binary bytes.
trait Body {
    fn value(&mut self, s: Scalar) -> Result<f64, IoError>;
    /// Where the next value is, as an error location.
    fn here(&self, e: IoError) -> IoError;
    /// Where the next value is.
    fn loc(&self) -> Location;
    fn remaining(&self) -> usize;
    fn end_record(&mut self) {}
}

struct Binary<'a> {
    bytes: &'a [u8],
    pos: usize,
    le: bool,
    path: &'a Path,
}

impl Body for Binary<'_> {
    fn value(&mut self, s: Scalar) -> Result<f64, IoError> {
        let n = s.size();
        let Some(b) = self.bytes.get(self.pos..self.pos + n) else {
            return Err(IoError::new(
                ErrorKind::Truncated,
                self.path,
                "truncated: the file ends inside an element",
            )
            .at_byte(self.pos as u64));
        };
        self.pos += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.le {
            a[..n].reverse();
        }
        // `a[..n]` is now big-endian.
        Ok(match s {
            Scalar::I8 => f64::from(a[0] as i8),
            Scalar::U8 => f64::from(a[0]),
            Scalar::I16 => f64::from(i16::from_be_bytes([a[0], a[1]])),
            Scalar::U16 => f64::from(u16::from_be_bytes([a[0], a[1]])),
            Scalar::I32 => f64::from(i32::from_be_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::U32 => f64::from(u32::from_be_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::F32 => f64::from(f32::from_be_bytes([a[0], a[1], a[2], a[3]])),
            Scalar::F64 => f64::from_be_bytes(a),
        })
    }

    fn here(&self, e: IoError) -> IoError {
        e.at_byte(self.pos as u64)
    }

    fn loc(&self) -> Location {
        Location::Byte(self.pos as u64)
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }
}

struct Ascii<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
    path: &'a Path,
}

impl<'a> Ascii<'a> {
    fn token(&mut self) -> Option<&'a [u8]> {
        let b: &'a [u8] = self.bytes;
        while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
            if b[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos >= b.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        Some(&b[start..self.pos])
    }
}

impl Body for Ascii<'_> {
    fn value(&mut self, s: Scalar) -> Result<f64, IoError> {
        let path = self.path;
        let Some(t) = self.token() else {
            return Err(IoError::new(
                ErrorKind::Truncated,
                path,
                "truncated: the file ends inside an element",
            )
            .at_line(self.line));
        };
        let v = match s {
            // Parse floats directly as f32 (no double rounding through f64).
            Scalar::F32 => crate::parse_f32(t).map(f64::from),
            Scalar::F64 => std::str::from_utf8(t)
                .ok()
                .and_then(|x| x.parse::<f64>().ok()),
            _ => parse_i64(t).map(|i| i as f64),
        };
        v.ok_or_else(|| {
            IoError::new(
                ErrorKind::Syntax,
                path,
                format!("{:?} is not a number", String::from_utf8_lossy(t)),
            )
            .at_line(self.line)
        })
    }

    fn here(&self, e: IoError) -> IoError {
        e.at_line(self.line)
    }

    fn loc(&self) -> Location {
        Location::Line(self.line)
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }
}

/// Parses the bytes of a PLY file; errors name `path`.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<MeshFrame, IoError> {
    let h = parse_header(bytes, path)?;
    let body = bytes.get(h.body..).unwrap_or(&[]);
    match h.encoding {
        Encoding::Ascii => {
            let mut r = Ascii {
                bytes: body,
                pos: 0,
                line: h.lines + 1,
                path,
            };
            read_body(&h, &mut r, path, false)
        }
        Encoding::BinaryLe | Encoding::BinaryBe => {
            let mut r = Binary {
                bytes,
                pos: h.body,
                le: h.encoding == Encoding::BinaryLe,
                path,
            };
            read_body(&h, &mut r, path, true)
        }
    }
}

fn read_body<R: Body>(
    h: &Header,
    r: &mut R,
    path: &Path,
    binary: bool,
) -> Result<MeshFrame, IoError> {
    let mut positions: Vec<f32> = Vec::new();
    let mut conn = Connectivity::new();
    let mut have_vertices = false;
    let mut vertex_count: u64 = 0;
    // Largest index seen and the error location where it was read.
    let mut max_ref: Option<(f64, Location)> = None;
    let mut face: Vec<u32> = Vec::with_capacity(8);

    for el in &h.elements {
        if el.props.is_empty() || el.count == 0 {
            continue;
        }
        // Smallest possible size of one record: bytes (binary) or tokens of 2 bytes (ascii).
        let min_record: u64 = if binary {
            el.props
                .iter()
                .map(|p| match p.kind {
                    Kind::Scalar(s) => s.size() as u64,
                    Kind::List { count, .. } => count.size() as u64,
                })
                .sum()
        } else {
            el.props.len() as u64 * 2
        };
        if el.count.saturating_mul(min_record) > r.remaining() as u64 + 1 {
            return Err(r.here(IoError::new(
                ErrorKind::Truncated,
                path,
                format!(
                    "truncated: header claims {} {:?} elements (at least {} bytes) but only {} bytes are left",
                    el.count,
                    el.name,
                    el.count.saturating_mul(min_record),
                    r.remaining()
                ),
            )));
        }
        let is_vertex = el.name == "vertex";
        let is_face = el.name == "face";
        let find = |n: &str| el.props.iter().position(|p| p.name == n);
        let xyz = if is_vertex {
            let mut idx = [0usize; 3];
            for (k, n) in ["x", "y", "z"].iter().enumerate() {
                match find(n).map(|i| (i, el.props[i].kind)) {
                    Some((i, Kind::Scalar(_))) => idx[k] = i,
                    _ => {
                        return Err(IoError::new(
                            ErrorKind::Syntax,
                            path,
                            format!("vertex element has no scalar property {n:?}"),
                        ))
                    }
                }
            }
            vertex_count = el.count;
            have_vertices = true;
            positions.reserve_exact(el.count as usize * 3);
            Some(idx)
        } else {
            None
        };
        let indices_prop = if is_face {
            let p = find("vertex_indices").or_else(|| find("vertex_index"));
            match p.map(|i| (i, el.props[i].kind)) {
                Some((i, Kind::List { .. })) => Some(i),
                _ => {
                    return Err(IoError::new(
                        ErrorKind::Syntax,
                        path,
                        "face element has no list property vertex_indices",
                    ))
                }
            }
        } else {
            None
        };
        if is_face {
            conn = Connectivity::with_capacity(el.count as usize, el.count as usize * 3);
        }
        // role[pi]: which coordinate property pi is, if any.
        let mut role: Vec<Option<usize>> = vec![None; el.props.len()];
        if let Some(idx) = xyz {
            for (k, &i) in idx.iter().enumerate() {
                role[i] = Some(k);
            }
        }
        let mut v3 = [0f32; 3];
        for _ in 0..el.count {
            for (pi, p) in el.props.iter().enumerate() {
                match p.kind {
                    Kind::Scalar(s) => {
                        let v = r.value(s)?;
                        if xyz.is_some() {
                            if let Some(k) = role[pi] {
                                let x = v as f32;
                                if !x.is_finite() {
                                    return Err(r.here(IoError::new(
                                        ErrorKind::NonFinite,
                                        path,
                                        "coordinate is not a finite number",
                                    )));
                                }
                                v3[k] = x;
                            }
                        }
                    }
                    Kind::List { count, item } => {
                        let n = r.value(count)?;
                        if !(0.0..=u32::MAX as f64).contains(&n) || n.fract() != 0.0 {
                            return Err(r.here(IoError::new(
                                ErrorKind::Syntax,
                                path,
                                format!("bad list length {n}"),
                            )));
                        }
                        let n = n as usize;
                        let min = if binary { n * item.size() } else { n * 2 };
                        if min > r.remaining() + 1 {
                            return Err(r.here(IoError::new(
                                ErrorKind::Truncated,
                                path,
                                format!(
                                    "truncated: list of {n} values runs past the end of the file"
                                ),
                            )));
                        }
                        if Some(pi) == indices_prop {
                            face.clear();
                            for _ in 0..n {
                                let v = r.value(item)?;
                                if v < 0.0 || v.fract() != 0.0 || v > u32::MAX as f64 {
                                    return Err(r.here(IoError::new(
                                        ErrorKind::IndexOutOfRange,
                                        path,
                                        format!("bad vertex index {v}"),
                                    )));
                                }
                                if max_ref.is_none_or(|(m, _)| v > m) {
                                    max_ref = Some((v, r.loc()));
                                }
                                face.push(v as u32);
                            }
                            if face.len() < 3 {
                                return Err(r.here(IoError::new(
                                    ErrorKind::Syntax,
                                    path,
                                    format!(
                                        "face has {} corners; a face needs at least 3",
                                        face.len()
                                    ),
                                )));
                            }
                            push_face_checked(&mut conn, &face)
                                .map_err(|m| r.here(IoError::new(ErrorKind::BadHeader, path, m)))?;
                        } else {
                            for _ in 0..n {
                                r.value(item)?;
                            }
                        }
                    }
                }
            }
            if xyz.is_some() {
                positions.extend_from_slice(&v3);
            }
            r.end_record();
        }
    }
    if !have_vertices {
        return Err(IoError::new(ErrorKind::Syntax, path, "no vertex element"));
    }
    if let Some((m, loc)) = max_ref {
        if m >= vertex_count as f64 {
            let e = IoError::new(
                ErrorKind::IndexOutOfRange,
                path,
                format!("face index {m} out of range ({vertex_count} vertices)"),
            );
            return Err(match loc {
                Location::Line(l) => e.at_line(l),
                Location::Byte(b) => e.at_byte(b),
                _ => e,
            });
        }
    }
    Ok(MeshFrame {
        positions,
        connectivity: conn,
    })
}

fn header(out: &mut Vec<u8>, format: &str, v: usize, conn: &Connectivity) -> (bool, bool) {
    let big_faces = conn.face_sizes().any(|s| s > 255);
    let big_index = v > i32::MAX as usize;
    let mut s = String::new();
    let _ = write!(
        s,
        "ply\nformat {format} 1.0\ncomment written by dynmesh-io\nelement vertex {v}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list {} {} vertex_indices\nend_header\n",
        conn.face_count(),
        if big_faces { "uint" } else { "uchar" },
        if big_index { "uint" } else { "int" },
    );
    out.extend_from_slice(s.as_bytes());
    (big_faces, big_index)
}

/// Returns a PLY file for `positions` and `conn`: binary little-endian when `binary`,
/// else ascii.
pub fn ply_bytes(positions: &[f32], conn: &Connectivity, binary: bool) -> Vec<u8> {
    let v = positions.len() / 3;
    let mut out = Vec::new();
    if binary {
        out.reserve(200 + positions.len() * 4 + conn.face_count() + conn.corner_count() * 4);
        let (big_faces, _) = header(&mut out, "binary_little_endian", v, conn);
        crate::floats::extend_le(&mut out, positions);
        for f in conn.faces() {
            if big_faces {
                out.extend_from_slice(&(f.len() as u32).to_le_bytes());
            } else {
                out.push(f.len() as u8);
            }
            for &i in f {
                out.extend_from_slice(&i.to_le_bytes());
            }
        }
    } else {
        header(&mut out, "ascii", v, conn);
        crate::text::push_rows(&mut out, positions, conn);
    }
    out
}

/// Writes one PLY file (binary little-endian when `binary`, else ascii).
pub fn write_ply(
    path: &Path,
    positions: &[f32],
    conn: &Connectivity,
    binary: bool,
) -> Result<(), IoError> {
    write_file(path, &ply_bytes(positions, conn, binary))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::*;

    fn parse(b: &[u8]) -> Result<MeshFrame, IoError> {
        parse_ply(b, Path::new("m.ply"))
    }

    #[test]
    fn round_trip_ascii_and_binary() {
        let s = tricky_sequence();
        for binary in [false, true] {
            let b = ply_bytes(s.frame(1), s.connectivity(), binary);
            let m = parse(&b).unwrap();
            assert_eq!(&m.connectivity, s.connectivity());
            let a: Vec<u32> = m.positions.iter().map(|x| x.to_bits()).collect();
            let e: Vec<u32> = s.frame(1).iter().map(|x| x.to_bits()).collect();
            assert_eq!(a, e, "binary={binary}");
        }
    }

    #[test]
    fn other_types_and_skipped_properties() {
        // Big-endian, double coordinates, extra vertex and face properties, an extra
        // element, a ushort list count and uint16 indices, and vertex_index naming.
        let mut b = b"ply\nformat binary_big_endian 1.0\ncomment x\nelement vertex 3\nproperty uchar red\nproperty double x\nproperty double y\nproperty double z\nproperty list uchar float junk\nelement edge 1\nproperty int a\nproperty int b\nelement face 1\nproperty short flags\nproperty list ushort uint16 vertex_index\nproperty float q\nend_header\n".to_vec();
        for (i, p) in [[0.5f64, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 8.25]]
            .iter()
            .enumerate()
        {
            b.push(i as u8);
            for x in p {
                b.extend_from_slice(&x.to_be_bytes());
            }
            b.push(2);
            b.extend_from_slice(&1.0f32.to_be_bytes());
            b.extend_from_slice(&2.0f32.to_be_bytes());
        }
        b.extend_from_slice(&7i32.to_be_bytes());
        b.extend_from_slice(&8i32.to_be_bytes());
        b.extend_from_slice(&(-1i16).to_be_bytes());
        b.extend_from_slice(&3u16.to_be_bytes());
        for i in [2u16, 1, 0] {
            b.extend_from_slice(&i.to_be_bytes());
        }
        b.extend_from_slice(&9.0f32.to_be_bytes());
        let m = parse(&b).unwrap();
        assert_eq!(
            m.positions,
            vec![0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.25]
        );
        assert_eq!(m.connectivity.face(0), &[2, 1, 0]);

        let a = b"ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty int x\r\nproperty short y\r\nproperty float z\r\nproperty uchar alpha\r\nelement face 1\r\nproperty list uint int vertex_indices\r\nproperty uchar r\r\nend_header\r\n1 2 3.5 255\r\n4 5 6 0\r\n7 8 9 1\r\n3 0 1 2 17\r\n";
        let m = parse(a).unwrap();
        assert_eq!(m.positions[..3], [1.0, 2.0, 3.5]);
        assert_eq!(m.connectivity.face(0), &[0, 1, 2]);
    }

    #[test]
    fn malformed_inputs_are_named_errors() {
        let s = tricky_sequence();
        let full = ply_bytes(s.frame(0), s.connectivity(), true);
        for cut in [0, 3, 50, full.len() - 200, full.len() - 1] {
            let e = parse(&full[..cut]).unwrap_err();
            assert!(
                matches!(e.kind(), ErrorKind::Truncated | ErrorKind::Syntax),
                "{cut}: {e}"
            );
        }
        let e = parse(b"ply\nformat binary_little_endian 1.0\nelement vertex 4294967296\nproperty float x\nproperty float y\nproperty float z\nend_header\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        let e = parse(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::IndexOutOfRange);
        assert_eq!(
            e.to_string(),
            "m.ply:13: face index 7 out of range (3 vertices)"
        );
        let e = parse(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 nan 0\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NonFinite);
        let e = parse(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Syntax);
        let e = parse(b"plx\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Syntax);
        let junk: Vec<u8> = b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\nproperty float z\nelement face 10\nproperty list uint uint vertex_indices\nend_header\n"
            .iter()
            .copied()
            .chain((0..300u32).map(|i| (i * 7919 % 251) as u8))
            .collect();
        assert!(parse(&junk).is_err());
    }
}
