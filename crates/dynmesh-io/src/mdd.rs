//! LightWave MDD point cache (`.mdd`).
//!
//! Layout (big-endian): `i32` frames, `i32` points, frames x `f32` times, then frames x
//! points x `x, y, z` as `f32`. Faces come from a mesh file (see
//! [`crate::read_sequence`]); [`write_mdd`] also writes `NAME.obj` beside the cache.
//!
//! Timing: when the times are uniform (`t[i] = t[0] + i * step`, within a relative
//! 1e-5 of the span) the sequence gets [`Timing`] `{ start: t[0], step }` (one frame:
//! `step` 1/30); otherwise it has no timing (the times are not kept). As the times are
//! rounded to `f32`, several steps can reproduce them exactly; the reader prefers
//! `1/fps` for an integer fps, then a step of six significant digits, so timings
//! written by this crate with such steps read back identical. Writing puts
//! `t[i] = start + i * step`, or `i / 30` when the sequence has no timing.
//!
//! The header is checked against the file length before anything is allocated; a file
//! shorter or longer than its header claims is refused (note that Blender's exporter
//! writes one extra rest-pose frame, which is refused as trailing data).

use std::path::{Path, PathBuf};

use dynmesh::{Sequence, Timing};

use crate::error::{ErrorKind, IoError};
use crate::floats::Opened;
use crate::pc2::PointCache;

/// Frames per second assumed when writing a sequence without timing.
pub const DEFAULT_FPS: f32 = 30.0;

fn be_i32(b: &[u8], o: usize) -> i32 {
    i32::from_be_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

/// The timing implied by MDD frame times, if they are uniform.
pub fn timing_from_times(times: &[f32]) -> Option<Timing> {
    let (&t0, &tl) = (times.first()?, times.last()?);
    let n = times.len();
    if n == 1 {
        return Some(Timing {
            start: t0,
            step: 1.0 / DEFAULT_FPS,
        });
    }
    let gen = |step: f32, i: usize| (f64::from(t0) + i as f64 * f64::from(step)) as f32;
    // Exact candidates first (times this crate wrote), then a tolerance.
    let mean = (f64::from(tl) - f64::from(t0)) / (n - 1) as f64;
    // Several steps may reproduce the rounded times; prefer "nice" ones: 1/fps for an
    // integer fps, then six significant digits, then the estimates themselves.
    let fps = (1.0 / mean).round();
    let short = format!("{:.5e}", mean).parse::<f64>().unwrap_or(mean);
    let candidates = [(1.0 / fps) as f32, short as f32, mean as f32, times[1] - t0];
    // The stored times are rounded to f32, so the step that generated them may be a
    // few units in the last place away from the estimates: try the neighbours too.
    for c in candidates {
        if !c.is_finite() {
            continue;
        }
        for d in [0i32, 1, -1, 2, -2, 3, -3, 4, -4] {
            let step = f32::from_bits(c.to_bits().wrapping_add_signed(d));
            if step.is_finite() && times.iter().enumerate().all(|(i, &t)| gen(step, i) == t) {
                return Some(Timing { start: t0, step });
            }
        }
    }
    let step = mean as f32;
    let span = (f64::from(tl) - f64::from(t0)).abs().max(f64::MIN_POSITIVE);
    let uniform = times.iter().enumerate().all(|(i, &t)| {
        (f64::from(t) - (f64::from(t0) + i as f64 * f64::from(step))).abs() <= 1e-5 * span
    });
    (uniform && step.is_finite() && step != 0.0).then_some(Timing { start: t0, step })
}

/// Parses the bytes of an MDD file; errors name `path`. The returned timing is that of
/// [`timing_from_times`] (`{0, 1}` when the times are not uniform; see also
/// [`parse_mdd_times`]).
pub fn parse_mdd(bytes: &[u8], path: &Path) -> Result<(PointCache, Option<Timing>), IoError> {
    let (frames, points) = parse_header(bytes, bytes.len() as u64, path)?;
    let times = crate::floats::f32s_be(&bytes[8..8 + frames * 4]);
    let positions = crate::floats::f32s_be(&bytes[8 + frames * 4..]);
    point_cache((frames, points), &times, positions, path)
}

/// The header's frame and point counts, checked against a file of `len` bytes whose
/// first bytes are `head` (all of them, or the first 8).
fn parse_header(head: &[u8], len: u64, path: &Path) -> Result<(usize, usize), IoError> {
    let err = |kind, msg: String| IoError::new(kind, path, msg);
    if len < 8 || head.len() < 8 {
        return Err(err(
            ErrorKind::Truncated,
            format!("truncated: {len} bytes, shorter than the 8-byte MDD header"),
        ));
    }
    let frames = be_i32(head, 0);
    let points = be_i32(head, 4);
    if frames < 0 {
        return Err(err(
            ErrorKind::BadHeader,
            format!("negative frame count {frames}"),
        )
        .at_byte(0));
    }
    if points < 0 {
        return Err(err(
            ErrorKind::BadHeader,
            format!("negative point count {points}"),
        )
        .at_byte(4));
    }
    let (frames, points) = (frames as usize, points as usize);
    // u128: 2^31 frames x 2^31 points x 12 overflows u64.
    let need = 8 + frames as u128 * 4 + frames as u128 * points as u128 * 12;
    let have = u128::from(len);
    if need > have {
        return Err(err(
            ErrorKind::Truncated,
            format!(
                "truncated: header claims {frames} frames of {points} points ({need} bytes) but the file has {have} bytes"
            ),
        ));
    }
    if need < have {
        return Err(err(
            ErrorKind::TrailingData,
            format!(
                "header claims {frames} frames of {points} points ({need} bytes) but the file has {have} bytes ({} extra)",
                have - need
            ),
        ));
    }
    Ok((frames, points))
}

/// The point cache of `positions` (checked finite, errors naming the frame and byte)
/// and the timing of `times`.
fn point_cache(
    (frames, points): (usize, usize),
    times: &[f32],
    positions: Vec<f32>,
    path: &Path,
) -> Result<(PointCache, Option<Timing>), IoError> {
    if let Some(i) = crate::floats::first_non_finite(&positions) {
        return Err(IoError::new(
            ErrorKind::NonFinite,
            path,
            format!(
                "vertex {}: coordinate is not a finite number (byte {})",
                (i / 3) % points.max(1),
                8 + frames * 4 + i * 4
            ),
        )
        .at_frame(i / (points * 3).max(1)));
    }
    let timing = timing_from_times(times);
    Ok((
        PointCache {
            points,
            frames,
            timing: timing.unwrap_or(Timing {
                start: 0.0,
                step: 1.0,
            }),
            positions,
        },
        timing,
    ))
}

/// Reads an MDD file: the header first, checked against the file's length, then the
/// body straight into the positions (a cache of N bytes takes N of memory, not 2N).
fn read_mdd_positions(path: &Path) -> Result<(PointCache, Option<Timing>), IoError> {
    let mut file = match crate::floats::BodyReader::open(path)? {
        Opened::Pieces(file) => file,
        Opened::Whole(bytes) => return parse_mdd(&bytes, path),
    };
    let head = file.head(8)?;
    let (frames, points) = parse_header(&head, file.len(), path)?;
    let times = crate::floats::f32s_be(&file.head(4 * frames)?);
    let positions = file.f32s(frames * points * 3, f32::from_be_bytes)?;
    point_cache((frames, points), &times, positions, path)
}

/// The frame times stored in an MDD file (without checking the rest of it).
pub fn parse_mdd_times(bytes: &[u8]) -> Option<Vec<f32>> {
    let frames = usize::try_from(i32::from_be_bytes(bytes.get(0..4)?.try_into().ok()?)).ok()?;
    let b = bytes.get(8..8 + frames.checked_mul(4)?)?;
    Some(crate::floats::f32s_be(b))
}

/// Reads `path` with faces from the mesh file `mesh` (OBJ, OFF or PLY), or from
/// `NAME.obj` beside it when `mesh` is `None`.
pub fn read_mdd(path: &Path, mesh: Option<&Path>) -> Result<Sequence, IoError> {
    let mesh_path: PathBuf = match mesh {
        Some(m) => m.to_path_buf(),
        None => crate::detect::mesh_beside(path)?,
    };
    let m = crate::detect::read_mesh(&mesh_path)?;
    let (pc, timing) = read_mdd_positions(path)?;
    let v = m.vertex_count();
    crate::pc2::combine(
        path,
        pc.points,
        pc.positions,
        timing,
        &mesh_path,
        v,
        m.connectivity,
    )
}

/// The bytes of an MDD file for `seq`.
pub fn mdd_bytes(seq: &Sequence) -> Result<Vec<u8>, String> {
    let mut out = mdd_head(seq)?;
    out.reserve(seq.positions().len() * 4);
    crate::floats::extend_be(&mut out, seq.positions());
    Ok(out)
}

/// The header and frame times of an MDD file for `seq`.
fn mdd_head(seq: &Sequence) -> Result<Vec<u8>, String> {
    let points = i32::try_from(seq.vertex_count()).map_err(|_| "too many vertices for MDD")?;
    let frames = i32::try_from(seq.frame_count()).map_err(|_| "too many frames for MDD")?;
    let t = seq.timing().unwrap_or(Timing {
        start: 0.0,
        step: 1.0 / DEFAULT_FPS,
    });
    let mut out = Vec::with_capacity(8 + seq.frame_count() * 4);
    out.extend_from_slice(&frames.to_be_bytes());
    out.extend_from_slice(&points.to_be_bytes());
    for i in 0..seq.frame_count() {
        let ti = (f64::from(t.start) + i as f64 * f64::from(t.step)) as f32;
        out.extend_from_slice(&ti.to_be_bytes());
    }
    Ok(out)
}

/// Writes `seq` to `path` as MDD (the positions piece by piece, not copied whole), and
/// `NAME.obj` beside it (frame 0 and the faces).
pub fn write_mdd(path: &Path, seq: &Sequence) -> Result<(), IoError> {
    let head = mdd_head(seq).map_err(|m| IoError::new(ErrorKind::BadHeader, path, m))?;
    crate::floats::write_body(path, &head, seq.positions(), f32::to_be_bytes)?;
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
    fn a_file_read_in_pieces_gives_what_its_bytes_parse_to() {
        let d = temp_dir("mdd-pieces");
        let p = d.join("big.mdd");
        // 3 frames of 30,000 points: 270,000 words, five pieces
        let (frames, points) = (3i32, 30_000i32);
        let mut good = frames.to_be_bytes().to_vec();
        good.extend_from_slice(&points.to_be_bytes());
        for f in 0..frames {
            good.extend_from_slice(&(f as f32 / 24.0).to_be_bytes());
        }
        for i in 0..frames * points * 3 {
            good.extend_from_slice(&(i as f32 * 0.5 - 3.0).to_be_bytes());
        }
        std::fs::write(&p, &good).unwrap();
        let read = read_mdd_positions(&p).unwrap();
        assert_eq!(read, parse_mdd(&good, &p).unwrap());
        assert_eq!(read.0.positions[269_999], 269_999.0 * 0.5 - 3.0);
        // and written in pieces, the same bytes back
        let seq = Sequence::new(30_000, tricky_connectivity(), read.0.positions.clone())
            .unwrap()
            .with_timing(read.1);
        write_mdd(&p, &seq).unwrap();
        assert!(std::fs::read(&p).unwrap() == good);
        let mut nan = good.clone();
        let o = 8 + 12 + 4 * 123_456;
        nan[o..o + 4].copy_from_slice(&f32::NAN.to_be_bytes());
        let mut long = good.clone();
        long.push(1);
        for bytes in [
            good[..good.len() - 3].to_vec(),
            long,
            good[..6].to_vec(),
            nan,
        ] {
            std::fs::write(&p, &bytes).unwrap();
            let e = read_mdd_positions(&p).unwrap_err();
            assert_eq!(
                e.to_string(),
                parse_mdd(&bytes, &p).unwrap_err().to_string()
            );
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn round_trip_with_timing() {
        let s = tricky_sequence();
        let d = temp_dir("mdd");
        let p = d.join("a.mdd");
        write_mdd(&p, &s).unwrap();
        let back = read_mdd(&p, None).unwrap();
        assert_same(&s, &back);
        assert_eq!(back.timing(), s.timing());
        let odd = s.clone().with_timing(Some(Timing {
            start: 0.1,
            step: 1.0 / 24.0,
        }));
        write_mdd(&p, &odd).unwrap();
        let back = read_mdd(&p, Some(&d.join("a.obj"))).unwrap();
        assert_eq!(back.timing(), odd.timing());
        // No timing: written at 30 fps.
        write_mdd(&p, &s.clone().with_timing(None)).unwrap();
        let back = read_mdd(&p, None).unwrap();
        assert_eq!(
            back.timing(),
            Some(Timing {
                start: 0.0,
                step: 1.0 / 30.0
            })
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn times_to_timing() {
        assert_eq!(timing_from_times(&[]), None);
        assert_eq!(
            timing_from_times(&[0.0, 0.5, 1.0]),
            Some(Timing {
                start: 0.0,
                step: 0.5
            })
        );
        assert_eq!(timing_from_times(&[0.0, 0.5, 3.0]), None);
        assert_eq!(
            timing_from_times(&[1.0, 1.0, 1.0]),
            Some(Timing {
                start: 1.0,
                step: 0.0
            })
        );
    }

    #[test]
    fn truncated_and_absurd_are_refused() {
        let s = tricky_sequence();
        let good = mdd_bytes(&s).unwrap();
        let p = Path::new("x.mdd");
        let e = parse_mdd(&good[..good.len() - 1], p).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Truncated);
        assert_eq!(
            e.to_string(),
            format!(
                "x.mdd: truncated: header claims 3 frames of 8 points ({} bytes) but the file has {} bytes",
                good.len(),
                good.len() - 1
            )
        );
        assert_eq!(
            parse_mdd(&good[..5], p).unwrap_err().kind(),
            ErrorKind::Truncated
        );
        let mut huge = good.clone();
        huge[4..8].copy_from_slice(&i32::MAX.to_be_bytes());
        assert_eq!(
            parse_mdd(&huge, p).unwrap_err().kind(),
            ErrorKind::Truncated
        );
        let mut neg = good.clone();
        neg[0..4].copy_from_slice(&(-1i32).to_be_bytes());
        assert_eq!(parse_mdd(&neg, p).unwrap_err().kind(), ErrorKind::BadHeader);
        assert_eq!(parse_mdd_times(&good).map(|t| t.len()), Some(3));
        // a coordinate that is not finite names its frame, vertex and byte: frame 1,
        // vertex 5, z, after the 8-byte header and 3 frame times
        let mut nan = good.clone();
        let o = 8 + 3 * 4 + ((8 + 5) * 3 + 2) * 4;
        nan[o..o + 4].copy_from_slice(&f32::INFINITY.to_be_bytes());
        let e = parse_mdd(&nan, p).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NonFinite);
        assert_eq!(
            e.to_string(),
            "x.mdd: frame 1: vertex 5: coordinate is not a finite number (byte 184)"
        );
    }
}
