//! Point Cache 2 (`.pc2`), as written by 3ds Max, Blender and Maya.
//!
//! Layout (little-endian): 12-byte magic `POINTCACHE2\0`, `i32` version (1), `i32`
//! points, `f32` start frame, `f32` sample rate, `i32` samples, then samples x points x
//! `x, y, z` as `f32`. The start frame and sample rate are kept as
//! [`Timing`] `{ start, step }`.
//!
//! A PC2 file holds no faces: they come from a mesh file, by default `NAME.obj` beside
//! `NAME.pc2` (see [`crate::read_sequence`]). [`write_pc2`] also writes that OBJ
//! (frame 0 positions and the faces) so the pair reads back.
//!
//! The header is checked against the file length before anything is allocated; a file
//! shorter or longer than its header claims is refused.

use std::path::{Path, PathBuf};

use dynmesh::{Connectivity, Sequence, Timing};

use crate::error::{ErrorKind, IoError};
use crate::floats::Opened;

/// The 12-byte magic at the start of a PC2 file.
pub const MAGIC: &[u8; 12] = b"POINTCACHE2\0";
/// Size of the PC2 header in bytes.
pub const HEADER_LEN: usize = 32;

/// The positions of a point cache, without faces.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCache {
    /// Points per frame.
    pub points: usize,
    /// Number of frames (samples).
    pub frames: usize,
    /// Timing stored in the file.
    pub timing: Timing,
    /// `frames * points * 3` floats.
    pub positions: Vec<f32>,
}

fn i32_at(b: &[u8], o: usize) -> i32 {
    i32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

fn f32_at(b: &[u8], o: usize) -> f32 {
    f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

/// The header's fields (points, frames, timing), checked against a file of `len` bytes
/// whose first bytes are `head` (all of them, or the first [`HEADER_LEN`]).
fn parse_header(head: &[u8], len: u64, path: &Path) -> Result<(usize, usize, Timing), IoError> {
    let err = |kind, msg: String| IoError::new(kind, path, msg);
    if len < HEADER_LEN as u64 || head.len() < HEADER_LEN {
        return Err(err(
            ErrorKind::Truncated,
            format!("truncated: {len} bytes, shorter than the {HEADER_LEN}-byte PC2 header"),
        ));
    }
    if &head[..12] != MAGIC {
        return Err(err(
            ErrorKind::Syntax,
            "not a PC2 file (no POINTCACHE2 magic)".to_string(),
        )
        .at_byte(0));
    }
    let version = i32_at(head, 12);
    if version != 1 {
        return Err(err(
            ErrorKind::Unsupported,
            format!("PC2 version {version}; only version 1 is known"),
        )
        .at_byte(12));
    }
    let points = i32_at(head, 16);
    let start = f32_at(head, 20);
    let rate = f32_at(head, 24);
    let samples = i32_at(head, 28);
    if points < 0 {
        return Err(err(
            ErrorKind::BadHeader,
            format!("negative point count {points}"),
        )
        .at_byte(16));
    }
    if samples < 0 {
        return Err(err(
            ErrorKind::BadHeader,
            format!("negative sample count {samples}"),
        )
        .at_byte(28));
    }
    let (points, frames) = (points as usize, samples as usize);
    // u128: 2^31 points x 2^31 samples x 12 overflows u64.
    let data = (points as u128) * (frames as u128) * 12;
    let have = u128::from(len) - HEADER_LEN as u128;
    if data > have {
        return Err(err(
            ErrorKind::Truncated,
            format!(
                "truncated: header claims {frames} frames of {points} points ({data} bytes of data) but the file has {have}"
            ),
        ));
    }
    if data < have {
        return Err(err(
            ErrorKind::TrailingData,
            format!(
                "header claims {frames} frames of {points} points ({data} bytes of data) but the file has {have} bytes of data ({} extra)",
                have - data
            ),
        ));
    }
    Ok((points, frames, Timing { start, step: rate }))
}

/// The point cache of `positions` (checked finite, errors naming the frame and byte).
fn point_cache(
    (points, frames, timing): (usize, usize, Timing),
    positions: Vec<f32>,
    path: &Path,
) -> Result<PointCache, IoError> {
    if let Some(i) = crate::floats::first_non_finite(&positions) {
        let frame = i / (points * 3).max(1);
        return Err(IoError::new(
            ErrorKind::NonFinite,
            path,
            format!(
                "vertex {}: coordinate is not a finite number (byte {})",
                (i / 3) % points.max(1),
                HEADER_LEN + i * 4
            ),
        )
        .at_frame(frame));
    }
    Ok(PointCache {
        points,
        frames,
        timing,
        positions,
    })
}

/// Parses the bytes of a PC2 file; errors name `path`.
pub fn parse_pc2(bytes: &[u8], path: &Path) -> Result<PointCache, IoError> {
    let header = parse_header(bytes, bytes.len() as u64, path)?;
    let positions = crate::floats::f32s_le(&bytes[HEADER_LEN..]);
    point_cache(header, positions, path)
}

/// Reads the positions of a PC2 file: the header first, checked against the file's
/// length, then the body straight into the positions (the file's bytes are never all
/// in memory at once, so a cache of N bytes takes N, not 2N).
pub fn read_pc2_positions(path: &Path) -> Result<PointCache, IoError> {
    let mut file = match crate::floats::BodyReader::open(path)? {
        Opened::Pieces(file) => file,
        Opened::Whole(bytes) => return parse_pc2(&bytes, path),
    };
    let head = file.head(HEADER_LEN)?;
    let header = parse_header(&head, file.len(), path)?;
    let positions = file.f32s(header.0 * header.1 * 3, f32::from_le_bytes)?;
    point_cache(header, positions, path)
}

/// Combines a point cache read from `cache_path` with faces from a mesh of
/// `mesh_vertices` vertices read from `mesh_path`.
pub(crate) fn combine(
    cache_path: &Path,
    points: usize,
    positions: Vec<f32>,
    timing: Option<Timing>,
    mesh_path: &Path,
    mesh_vertices: usize,
    conn: Connectivity,
) -> Result<Sequence, IoError> {
    if mesh_vertices != points {
        return Err(IoError::new(
            ErrorKind::Inconsistent,
            cache_path,
            format!(
                "the cache has {points} points but the mesh {} has {mesh_vertices} vertices",
                mesh_path.display()
            ),
        ));
    }
    Sequence::new(points, conn, positions)
        .map(|s| s.with_timing(timing))
        .map_err(|e| IoError::sequence(cache_path, e))
}

/// Reads `path` with faces from the mesh file `mesh` (OBJ, OFF or PLY), or from
/// `NAME.obj` beside it when `mesh` is `None`.
pub fn read_pc2(path: &Path, mesh: Option<&Path>) -> Result<Sequence, IoError> {
    let mesh_path: PathBuf = match mesh {
        Some(m) => m.to_path_buf(),
        None => crate::detect::mesh_beside(path)?,
    };
    let m = crate::detect::read_mesh(&mesh_path)?;
    let pc = read_pc2_positions(path)?;
    let v = m.vertex_count();
    combine(
        path,
        pc.points,
        pc.positions,
        Some(pc.timing),
        &mesh_path,
        v,
        m.connectivity,
    )
}

/// The bytes of a PC2 file for `seq` (timing `{start: 0, step: 1}` when it has none).
pub fn pc2_bytes(seq: &Sequence) -> Result<Vec<u8>, String> {
    let mut out = pc2_head(seq)?;
    out.reserve(seq.positions().len() * 4);
    crate::floats::extend_le(&mut out, seq.positions());
    Ok(out)
}

/// The header of a PC2 file for `seq`.
fn pc2_head(seq: &Sequence) -> Result<Vec<u8>, String> {
    let points = i32::try_from(seq.vertex_count()).map_err(|_| "too many vertices for PC2")?;
    let samples = i32::try_from(seq.frame_count()).map_err(|_| "too many frames for PC2")?;
    let t = seq.timing().unwrap_or(Timing {
        start: 0.0,
        step: 1.0,
    });
    let mut out = Vec::with_capacity(HEADER_LEN);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&1i32.to_le_bytes());
    out.extend_from_slice(&points.to_le_bytes());
    out.extend_from_slice(&t.start.to_le_bytes());
    out.extend_from_slice(&t.step.to_le_bytes());
    out.extend_from_slice(&samples.to_le_bytes());
    Ok(out)
}

/// Writes `seq` to `path` as PC2 (the positions piece by piece, not copied whole), and
/// `NAME.obj` beside it (frame 0 and the faces).
pub fn write_pc2(path: &Path, seq: &Sequence) -> Result<(), IoError> {
    let head = pc2_head(seq).map_err(|m| IoError::new(ErrorKind::BadHeader, path, m))?;
    crate::floats::write_body(path, &head, seq.positions(), f32::to_le_bytes)?;
    crate::obj::write_obj(
        &path.with_extension("obj"),
        seq.frame(0),
        seq.connectivity(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::*;

    #[test]
    fn round_trip_with_obj_beside() {
        let s = tricky_sequence();
        let d = temp_dir("pc2");
        let p = d.join("thing.pc2");
        write_pc2(&p, &s).unwrap();
        assert!(d.join("thing.obj").is_file());
        let back = read_pc2(&p, None).unwrap();
        assert_same(&s, &back);
        assert_eq!(back.timing(), s.timing());
        // No timing: start 0, step 1.
        let plain = s.clone().with_timing(None);
        write_pc2(&p, &plain).unwrap();
        let back = read_pc2(&p, Some(&d.join("thing.obj"))).unwrap();
        assert_eq!(
            back.timing(),
            Some(Timing {
                start: 0.0,
                step: 1.0
            })
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// The bytes of a PC2 file of `frames` frames of `points` points, every coordinate
    /// different.
    fn pc2_of(points: i32, frames: i32) -> Vec<u8> {
        let mut b = MAGIC.to_vec();
        for w in [1i32.to_le_bytes(), points.to_le_bytes()] {
            b.extend_from_slice(&w);
        }
        b.extend_from_slice(&2.0f32.to_le_bytes());
        b.extend_from_slice(&0.5f32.to_le_bytes());
        b.extend_from_slice(&frames.to_le_bytes());
        for i in 0..points * frames * 3 {
            b.extend_from_slice(&(i as f32 * 0.25 - 7.0).to_le_bytes());
        }
        b
    }

    #[test]
    fn a_file_read_in_pieces_gives_what_its_bytes_parse_to() {
        let d = temp_dir("pc2-pieces");
        let p = d.join("big.pc2");
        // 270,000 words: five pieces, the last one partly filled
        let good = pc2_of(30_000, 3);
        std::fs::write(&p, &good).unwrap();
        let read = read_pc2_positions(&p).unwrap();
        assert_eq!(read, parse_pc2(&good, &p).unwrap());
        assert_eq!(read.positions.len(), 270_000);
        assert_eq!(read.positions[269_999], 269_999.0 * 0.25 - 7.0);
        // and written in pieces, the same bytes back
        let seq = Sequence::new(30_000, tricky_connectivity(), read.positions.clone())
            .unwrap()
            .with_timing(Some(read.timing));
        write_pc2(&p, &seq).unwrap();
        assert!(std::fs::read(&p).unwrap() == good);
        // a file of the wrong length, or damaged, fails as its bytes do
        let mut nan = good.clone();
        let o = HEADER_LEN + 4 * 200_001;
        nan[o..o + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
        let mut long = good.clone();
        long.extend_from_slice(&[0; 4]);
        let cases = [
            good[..good.len() - 1].to_vec(),
            long,
            good[..20].to_vec(),
            nan,
            Vec::new(),
        ];
        for bytes in cases {
            std::fs::write(&p, &bytes).unwrap();
            let e = read_pc2_positions(&p).unwrap_err();
            assert_eq!(
                e.to_string(),
                parse_pc2(&bytes, &p).unwrap_err().to_string()
            );
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn malformed_headers_are_refused() {
        let s = tricky_sequence();
        let good = pc2_bytes(&s).unwrap();
        let p = Path::new("chicken.pc2");
        // Truncated.
        let e = parse_pc2(&good[..good.len() - 5], p).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        assert_eq!(
            e.to_string(),
            "chicken.pc2: truncated: header claims 3 frames of 8 points (288 bytes of data) but the file has 283"
        );
        let e = parse_pc2(&good[..20], p).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        // Absurd point count: refused, not allocated.
        let mut huge = good.clone();
        huge[16..20].copy_from_slice(&i32::MAX.to_le_bytes());
        huge[28..32].copy_from_slice(&i32::MAX.to_le_bytes());
        let e = parse_pc2(&huge, p).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        let mut neg = good.clone();
        neg[16..20].copy_from_slice(&(-5i32).to_le_bytes());
        assert_eq!(parse_pc2(&neg, p).unwrap_err().kind(), ErrorKind::BadHeader);
        // Extra bytes.
        let mut long = good.clone();
        long.push(0);
        assert_eq!(
            parse_pc2(&long, p).unwrap_err().kind(),
            ErrorKind::TrailingData
        );
        // Bad magic and version.
        let mut bad = good.clone();
        bad[0] = b'X';
        assert_eq!(parse_pc2(&bad, p).unwrap_err().kind(), ErrorKind::Syntax);
        let mut v2 = good.clone();
        v2[12] = 2;
        assert_eq!(
            parse_pc2(&v2, p).unwrap_err().kind(),
            ErrorKind::Unsupported
        );
        // NaN coordinate names the frame.
        let mut nan = good.clone();
        let o = HEADER_LEN + (8 * 3 * 2 + 4) * 4;
        nan[o..o + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = parse_pc2(&nan, p).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NonFinite);
        assert!(
            e.to_string().starts_with("chicken.pc2: frame 2: vertex 1:"),
            "{e}"
        );
    }

    #[test]
    fn mesh_with_other_vertex_count_is_refused() {
        let s = tricky_sequence();
        let d = temp_dir("pc2-mesh");
        let p = d.join("a.pc2");
        write_pc2(&p, &s).unwrap();
        std::fs::write(d.join("a.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let e = read_pc2(&p, None).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Inconsistent);
        std::fs::remove_file(d.join("a.obj")).unwrap();
        let e = read_pc2(&p, None).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::MissingMesh);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
