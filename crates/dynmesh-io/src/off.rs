//! Object File Format (OFF), ASCII.
//!
//! Layout: an `OFF` keyword line (the variants `COFF`, `NOFF`, `CNOFF`, `STOFF`, ... are
//! accepted: only the first three numbers of a vertex line are used; the keyword may also
//! be missing), `nv nf ne` (on the keyword line or the next one), then `nv` vertex lines
//! and `nf` face lines `n i0 i1 ... i(n-1)`. Trailing values on a face line (colours) are
//! ignored: only the first `n + 1` numbers are used. `#` starts a comment anywhere; blank
//! lines are skipped. Each vertex and each face must be on one line. Binary OFF and
//! `nOFF` (other dimensions) are refused as unsupported.
//!
//! The parser is hand-written (see the crate docs) and reports `file:line`.

use std::fmt::Write as _;
use std::path::Path;

use dynmesh::Connectivity;

use crate::error::{read_file, write_file, ErrorKind, IoError};
use crate::scan::lines;
use crate::text::{append, push_rows};
use crate::{parse_f32, parse_i64, push_face_checked, tokens, MeshFrame};

/// Reads one OFF file.
pub fn read_off(path: &Path) -> Result<MeshFrame, IoError> {
    let bytes = read_file(path)?;
    parse_off(&bytes, path)
}

enum State {
    Keyword,
    Counts,
    Vertices,
    Faces,
    Done,
}

/// Parses the bytes of an OFF file; errors name `path`.
pub fn parse_off(bytes: &[u8], path: &Path) -> Result<MeshFrame, IoError> {
    let err = |kind, line: usize, msg: String| IoError::new(kind, path, msg).at_line(line);
    let mut state = State::Keyword;
    let (mut nv, mut nf) = (0usize, 0usize);
    let mut positions: Vec<f32> = Vec::new();
    let mut conn = Connectivity::new();
    let mut toks: Vec<&[u8]> = Vec::with_capacity(16);
    let mut face: Vec<u32> = Vec::with_capacity(8);
    let mut last_line = 0;

    for (i, raw) in lines(bytes).enumerate() {
        let line_no = i + 1;
        let line = match raw.iter().position(|&b| b == b'#') {
            Some(p) => &raw[..p],
            None => raw,
        };
        toks.clear();
        toks.extend(tokens(line));
        if toks.is_empty() {
            continue;
        }
        last_line = line_no;
        let mut rest: &[&[u8]] = &toks;
        if let State::Keyword = state {
            let kw = rest[0];
            if kw.ends_with(b"OFF") {
                let prefix = &kw[..kw.len() - 3];
                if !prefix
                    .iter()
                    .all(|b| matches!(b, b'C' | b'N' | b'S' | b'T'))
                {
                    return Err(err(
                        ErrorKind::Unsupported,
                        line_no,
                        format!("unsupported OFF variant {:?}", String::from_utf8_lossy(kw)),
                    ));
                }
                rest = &rest[1..];
                if rest.first() == Some(&&b"BINARY"[..]) {
                    return Err(err(
                        ErrorKind::Unsupported,
                        line_no,
                        "binary OFF is not supported".to_string(),
                    ));
                }
            } else if parse_i64(kw).is_none() {
                return Err(err(
                    ErrorKind::Syntax,
                    line_no,
                    format!(
                        "expected the OFF keyword, found {:?}",
                        String::from_utf8_lossy(kw)
                    ),
                ));
            }
            state = State::Counts;
            if rest.is_empty() {
                continue;
            }
        }
        match state {
            State::Keyword => {}
            State::Counts => {
                if rest.len() < 2 {
                    return Err(err(
                        ErrorKind::Syntax,
                        line_no,
                        "expected vertex and face counts \"nv nf ne\"".to_string(),
                    ));
                }
                let count = |t: &[u8], what: &str| {
                    parse_i64(t)
                        .and_then(|v| usize::try_from(v).ok())
                        .ok_or_else(|| {
                            err(
                                ErrorKind::BadHeader,
                                line_no,
                                format!("bad {what} count {:?}", String::from_utf8_lossy(t)),
                            )
                        })
                };
                nv = count(rest[0], "vertex")?;
                nf = count(rest[1], "face")?;
                // Every vertex line and face line takes at least 6 bytes.
                if nv.saturating_add(nf) > bytes.len() / 6 + 1 {
                    return Err(err(
                        ErrorKind::Truncated,
                        line_no,
                        format!(
                            "truncated: header claims {nv} vertices and {nf} faces but the file has only {} bytes",
                            bytes.len()
                        ),
                    ));
                }
                positions.reserve_exact(nv * 3);
                conn = Connectivity::with_capacity(nf, nf * 3);
                state = if nv > 0 {
                    State::Vertices
                } else if nf > 0 {
                    State::Faces
                } else {
                    State::Done
                };
            }
            State::Vertices => {
                if rest.len() < 3 {
                    return Err(err(
                        ErrorKind::Syntax,
                        line_no,
                        format!("vertex line has {} numbers; expected x y z", rest.len()),
                    ));
                }
                for t in &rest[..3] {
                    let x = parse_f32(t).ok_or_else(|| {
                        err(
                            ErrorKind::Syntax,
                            line_no,
                            format!(
                                "coordinate {:?} is not a number",
                                String::from_utf8_lossy(t)
                            ),
                        )
                    })?;
                    if !x.is_finite() {
                        return Err(err(
                            ErrorKind::NonFinite,
                            line_no,
                            "coordinate is not a finite number".to_string(),
                        ));
                    }
                    positions.push(x);
                }
                if positions.len() == nv * 3 {
                    state = if nf > 0 { State::Faces } else { State::Done };
                }
            }
            State::Faces => {
                let n = parse_i64(rest[0])
                    .and_then(|v| usize::try_from(v).ok())
                    .ok_or_else(|| {
                        err(
                            ErrorKind::Syntax,
                            line_no,
                            format!(
                                "bad face corner count {:?}",
                                String::from_utf8_lossy(rest[0])
                            ),
                        )
                    })?;
                if n < 3 {
                    return Err(err(
                        ErrorKind::Syntax,
                        line_no,
                        format!("face has {n} corners; a face needs at least 3"),
                    ));
                }
                if rest.len() < n + 1 {
                    return Err(err(
                        ErrorKind::Syntax,
                        line_no,
                        format!(
                            "face claims {n} corners but the line has {} indices",
                            rest.len() - 1
                        ),
                    ));
                }
                face.clear();
                for t in &rest[1..=n] {
                    let idx = parse_i64(t).ok_or_else(|| {
                        err(
                            ErrorKind::Syntax,
                            line_no,
                            format!("bad vertex index {:?}", String::from_utf8_lossy(t)),
                        )
                    })?;
                    if idx < 0 || idx as u64 >= nv as u64 {
                        return Err(err(
                            ErrorKind::IndexOutOfRange,
                            line_no,
                            format!("face index {idx} out of range ({nv} vertices)"),
                        ));
                    }
                    face.push(idx as u32);
                }
                push_face_checked(&mut conn, &face)
                    .map_err(|m| err(ErrorKind::BadHeader, line_no, m))?;
                if conn.face_count() == nf {
                    state = State::Done;
                }
            }
            State::Done => break,
        }
    }
    match state {
        State::Done => Ok(MeshFrame {
            positions,
            connectivity: conn,
        }),
        State::Keyword | State::Counts => Err(err(
            ErrorKind::Truncated,
            last_line.max(1),
            "truncated: no \"nv nf ne\" counts line".to_string(),
        )),
        State::Vertices | State::Faces => Err(err(
            ErrorKind::Truncated,
            last_line.max(1),
            format!(
                "truncated: header claims {nv} vertices and {nf} faces, but the file ends after {} vertices and {} faces",
                positions.len() / 3,
                conn.face_count()
            ),
        )),
    }
}

/// Appends an OFF file for `positions` and `conn` to `out`.
pub fn format_off(out: &mut String, positions: &[f32], conn: &Connectivity) {
    let _ = writeln!(out, "OFF\n{} {} 0", positions.len() / 3, conn.face_count());
    let mut text = Vec::with_capacity(positions.len() * 12 + conn.corner_count() * 7);
    push_rows(&mut text, positions, conn);
    append(out, text);
}

/// Writes one OFF file.
pub fn write_off(path: &Path, positions: &[f32], conn: &Connectivity) -> Result<(), IoError> {
    let mut s = String::new();
    format_off(&mut s, positions, conn);
    write_file(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::*;

    fn parse(s: &str) -> Result<MeshFrame, IoError> {
        parse_off(s.as_bytes(), Path::new("m.off"))
    }

    #[test]
    fn comments_colours_and_polygons() {
        let m = parse(
            "OFF # a cube corner\n# comment\n\n5 3 0\n0 0 0\n1 0 0\n1 1 0 0.5 0.5 0.5\n0 1 0\n0 0 1\n4 0 1 2 3 255 0 0\n3 0 1 4\n5 4 3 2 1 0\n",
        )
        .unwrap();
        assert_eq!(m.vertex_count(), 5);
        let faces: Vec<Vec<u32>> = m.connectivity.faces().map(|f| f.to_vec()).collect();
        assert_eq!(
            faces,
            vec![vec![0, 1, 2, 3], vec![0, 1, 4], vec![4, 3, 2, 1, 0]]
        );
        let m2 = parse("OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").unwrap();
        assert_eq!(m2.connectivity.face_count(), 1);
        let m3 =
            parse("COFF\n3 1 3\n0 0 0 1 1 1 1\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n3 0 1 2\n").unwrap();
        assert_eq!(m3.positions[3], 1.0);
    }

    #[test]
    fn too_few_lines_is_truncated() {
        let e = parse("OFF\n4 2 0\n0 0 0\n1 0 0\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        assert!(e.to_string().starts_with("m.off:"), "{e}");
        assert!(
            e.to_string()
                .contains("truncated: header claims 4 vertices and 2 faces"),
            "{e}"
        );
        let e = parse("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        assert!(
            e.to_string().contains("after 3 vertices and 1 faces"),
            "{e}"
        );
        let e = parse("OFF\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        let e = parse("").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
    }

    #[test]
    fn bad_inputs_are_named_errors() {
        let e = parse("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::IndexOutOfRange);
        assert_eq!(
            e.to_string(),
            "m.off:6: face index 3 out of range (3 vertices)"
        );
        let e = parse("OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NonFinite);
        assert_eq!(e.to_string(), "m.off:4: coordinate is not a finite number");
        let e = parse("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Syntax);
        let e = parse("OFF\n99999999999 1 0\n0 0 0\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        let e = parse("OFF\n-3 1 0\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::BadHeader);
        let e = parse("OFF BINARY\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Unsupported);
        let e = parse("PLY\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Syntax);
    }

    #[test]
    fn round_trip_is_exact() {
        let s = tricky_sequence();
        let mut text = String::new();
        format_off(&mut text, s.frame(2), s.connectivity());
        let m = parse(&text).unwrap();
        assert_eq!(&m.connectivity, s.connectivity());
        let a: Vec<u32> = m.positions.iter().map(|x| x.to_bits()).collect();
        let b: Vec<u32> = s.frame(2).iter().map(|x| x.to_bits()).collect();
        assert_eq!(a, b);
    }
}
