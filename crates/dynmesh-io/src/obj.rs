//! Wavefront OBJ: `v x y z` and `f` lines.
//!
//! Reading keeps only vertex positions (`v`, extra components such as `w` or colours
//! are ignored) and faces (`f`, polygons kept as polygons; corners may be `v`, `v/vt`,
//! `v//vn` or `v/vt/vn`; negative indices count back from the last vertex defined so
//! far). `vt`, `vn`, `vp`, `o`, `g`, `s`, `usemtl`, `mtllib`, `l`, `p`, comments and any
//! other statement are ignored. Line continuations (`\` at the end of a line) are not
//! supported.
//!
//! The parser is hand-written (see the crate docs): it keeps face order and winding
//! exactly and reports `file:line` in every error.

use std::path::Path;

use dynmesh::Connectivity;

use crate::error::{read_file, write_file, ErrorKind, IoError};
use crate::scan::lines;
use crate::text::{append, push_f32, push_u64};
use crate::{parse_i64, push_face_checked, tokens, MeshFrame};

/// Reads one OBJ file.
pub fn read_obj(path: &Path) -> Result<MeshFrame, IoError> {
    let bytes = read_file(path)?;
    parse_obj(&bytes, path)
}

/// Parses the bytes of an OBJ file; errors name `path`.
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<MeshFrame, IoError> {
    let mut positions: Vec<f32> = Vec::new();
    let mut conn = Connectivity::new();
    let mut face: Vec<u32> = Vec::with_capacity(8);
    // The largest positive (1-based) index seen and its line: positive indices may refer
    // forward, so they are checked at the end.
    let mut max_ref: Option<(i64, usize)> = None;
    let err = |kind, line: usize, msg: String| IoError::new(kind, path, msg).at_line(line);

    for (i, line) in lines(bytes).enumerate() {
        let line_no = i + 1;
        let mut toks = tokens(line);
        let Some(kw) = toks.next() else { continue };
        match kw {
            b"v" => {
                for axis in ["x", "y", "z"] {
                    let x = match toks.next_f32() {
                        Some(Ok(x)) => x,
                        Some(Err(t)) => {
                            return Err(err(
                                ErrorKind::Syntax,
                                line_no,
                                format!(
                                    "{axis} coordinate {:?} is not a number",
                                    String::from_utf8_lossy(t)
                                ),
                            ))
                        }
                        None => {
                            return Err(err(
                                ErrorKind::Syntax,
                                line_no,
                                format!("vertex has no {axis} coordinate"),
                            ))
                        }
                    };
                    if !x.is_finite() {
                        return Err(err(
                            ErrorKind::NonFinite,
                            line_no,
                            "coordinate is not a finite number".to_string(),
                        ));
                    }
                    positions.push(x);
                }
            }
            b"f" => {
                face.clear();
                let defined = (positions.len() / 3) as i64;
                for t in toks {
                    let vtok = t.split(|&b| b == b'/').next().unwrap_or(t);
                    let idx = parse_i64(vtok).ok_or_else(|| {
                        err(
                            ErrorKind::Syntax,
                            line_no,
                            format!("bad face corner {:?}", String::from_utf8_lossy(t)),
                        )
                    })?;
                    let zero_based = if idx > 0 {
                        if max_ref.is_none_or(|(m, _)| idx > m) {
                            max_ref = Some((idx, line_no));
                        }
                        idx - 1
                    } else if idx < 0 {
                        let r = defined + idx;
                        if r < 0 {
                            return Err(err(
                                ErrorKind::IndexOutOfRange,
                                line_no,
                                format!(
                                    "face index {idx} out of range ({defined} vertices defined so far)"
                                ),
                            ));
                        }
                        r
                    } else {
                        return Err(err(
                            ErrorKind::IndexOutOfRange,
                            line_no,
                            "face index 0 (OBJ indices start at 1)".to_string(),
                        ));
                    };
                    let z = u32::try_from(zero_based).map_err(|_| {
                        err(
                            ErrorKind::IndexOutOfRange,
                            line_no,
                            format!("face index {idx} out of range"),
                        )
                    })?;
                    face.push(z);
                }
                if face.len() < 3 {
                    return Err(err(
                        ErrorKind::Syntax,
                        line_no,
                        format!("face has {} corners; a face needs at least 3", face.len()),
                    ));
                }
                push_face_checked(&mut conn, &face)
                    .map_err(|m| err(ErrorKind::BadHeader, line_no, m))?;
            }
            _ => {}
        }
    }
    let vertices = positions.len() / 3;
    if let Some((m, line)) = max_ref {
        if m as u64 > vertices as u64 {
            return Err(err(
                ErrorKind::IndexOutOfRange,
                line,
                format!("face index {m} out of range ({vertices} vertices)"),
            ));
        }
    }
    Ok(MeshFrame {
        positions,
        connectivity: conn,
    })
}

/// Appends `v` lines for `positions` and `f` lines (1-based) for `conn` to `out`.
pub fn format_obj(out: &mut String, positions: &[f32], conn: &Connectivity) {
    let mut text = Vec::with_capacity(positions.len() * 12 + conn.corner_count() * 7);
    for p in positions.chunks_exact(3) {
        text.push(b'v');
        for &x in p {
            text.push(b' ');
            push_f32(&mut text, x);
        }
        text.push(b'\n');
    }
    for f in conn.faces() {
        text.push(b'f');
        for &i in f {
            text.push(b' ');
            push_u64(&mut text, u64::from(i) + 1);
        }
        text.push(b'\n');
    }
    append(out, text);
}

/// Writes one OBJ file (`v` and `f` lines only).
pub fn write_obj(path: &Path, positions: &[f32], conn: &Connectivity) -> Result<(), IoError> {
    let mut s = String::new();
    format_obj(&mut s, positions, conn);
    write_file(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::*;

    fn parse(s: &str) -> Result<MeshFrame, IoError> {
        parse_obj(s.as_bytes(), Path::new("x.obj"))
    }

    #[test]
    fn corner_forms_and_negative_indices() {
        let m = parse(
            "# comment\nmtllib a.mtl\no thing\nv 0 0 0\nv 1 0 0\nvt 0 0\nvn 0 0 1\nv 1 1 0 1.0\nv 0 1 0\ng grp\nusemtl m\ns off\nf 1/1/1 2/1/1 3/1/1 4/1/1\r\nf 1//1 2//1 3//1\nf -4 -3 -1\nf 1/1 3/1 4/1\n",
        )
        .unwrap();
        assert_eq!(m.vertex_count(), 4);
        let faces: Vec<Vec<u32>> = m.connectivity.faces().map(|f| f.to_vec()).collect();
        assert_eq!(
            faces,
            vec![
                vec![0, 1, 2, 3],
                vec![0, 1, 2],
                vec![0, 1, 3],
                vec![0, 2, 3]
            ]
        );
        assert_eq!(m.positions[6..9], [1.0, 1.0, 0.0]);
    }

    #[test]
    fn index_out_of_range_names_line() {
        let e = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 3\nf 1 2 9000\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::IndexOutOfRange);
        assert_eq!(
            e.to_string(),
            "x.obj:6: face index 9000 out of range (3 vertices)"
        );
        let e = parse("v 0 0 0\nf -1 -2 -3\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::IndexOutOfRange);
        assert!(e.to_string().starts_with("x.obj:2: "), "{e}");
        let e = parse("v 0 0 0\nf 0 1 1\n").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::IndexOutOfRange);
    }

    #[test]
    fn nan_coordinate_names_line() {
        for bad in ["nan", "NaN", "inf", "-infinity", "1e999"] {
            let src = format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n# x\nv 0 {bad} 0\nf 1 2 3\n");
            let e = parse(&src).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::NonFinite, "{bad}");
            assert_eq!(e.to_string(), "x.obj:5: coordinate is not a finite number");
        }
    }

    #[test]
    fn syntax_errors_do_not_panic() {
        for src in [
            "v 0 0\n",
            "v a b c\n",
            "v 0 0 0\nf 1 2\n",
            "v 0 0 0\nf 1 x 1\n",
            "v 0 0 0\nf 1/ /2 1\n",
            "f\n",
            "v 0 0 0\nf 99999999999999999999 1 1\n",
            "v 0 0 0\nf -99999999999 1 1\n",
        ] {
            assert!(parse(src).is_err(), "{src:?}");
        }
        // Binary junk: either an error or a mesh, never a panic.
        let junk: Vec<u8> = (0..5000u32).map(|i| (i * 7919 % 251) as u8).collect();
        let _ = parse_obj(&junk, Path::new("junk.obj"));
    }

    #[test]
    fn round_trip_is_exact() {
        let s = tricky_sequence();
        let mut text = String::new();
        format_obj(&mut text, s.frame(1), s.connectivity());
        let m = parse(&text).unwrap();
        assert_eq!(&m.connectivity, s.connectivity());
        let a: Vec<u32> = m.positions.iter().map(|x| x.to_bits()).collect();
        let b: Vec<u32> = s.frame(1).iter().map(|x| x.to_bits()).collect();
        assert_eq!(a, b);
    }
}
