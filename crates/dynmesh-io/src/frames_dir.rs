//! Directories of per-frame mesh files (OBJ, OFF or PLY; one file per frame).
//!
//! # Which files are frames
//! The frame format is chosen by the extension (case-insensitive) of the files the
//! directory holds: `.obj`, `.off` or `.ply`. Files with other extensions (`.mtl`,
//! `.txt`, `.wrl`, ...) and subdirectories are ignored; files of two frame formats are an
//! error ([`ErrorKind::Ambiguous`]), and no frame file at all is
//! [`ErrorKind::NoFrames`].
//!
//! Among the files of that format, names are grouped by their pattern with every run of
//! digits replaced (`frame_0001.obj` and `frame_0002.obj` share `frame_#.obj`). When
//! some names hold digits, the largest such group is the sequence and the other files
//! are ignored (so a reference mesh `horse-gallop.obj` beside `0001.obj ... 0048.obj` is
//! not taken for a frame); two largest groups of equal size are an error. When no name
//! holds a digit, all files of the format are frames.
//!
//! Frames are ordered by [`natural_cmp`] (`2.obj` before `10.obj`).
//!
//! # Consistency
//! Every frame must have the vertex count and the face list of the first frame; the
//! error names the first file that differs, what differs, and the first file.
//!
//! # Writing
//! [`write_frames_dir`] creates the directory and writes `frame_0001.EXT`, ... (at
//! least four digits, more when there are more frames, so plain and natural sorting
//! agree). It refuses to write into a directory that already holds other files of the
//! same extension that it would not overwrite ([`ErrorKind::StaleFrames`]), since those
//! would be read back as extra frames.

use std::cmp::Ordering;
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use dynmesh::{Connectivity, Sequence};

use crate::error::{read_file, write_file, ErrorKind, IoError};
use crate::{obj, off, parallel_map, ply, thread_count, MeshFrame};

/// The format of the files of a frame directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrameFormat {
    /// Wavefront OBJ (see [`crate::obj`]).
    Obj,
    /// OFF (see [`crate::off`]).
    Off,
    /// PLY (see [`crate::ply`]).
    Ply,
}

impl FrameFormat {
    /// All frame formats.
    pub const ALL: [FrameFormat; 3] = [FrameFormat::Obj, FrameFormat::Off, FrameFormat::Ply];

    /// The file extension, without dot, lower case.
    pub fn extension(self) -> &'static str {
        match self {
            FrameFormat::Obj => "obj",
            FrameFormat::Off => "off",
            FrameFormat::Ply => "ply",
        }
    }

    /// The format with extension `ext` (case-insensitive, without dot).
    pub fn from_extension(ext: &str) -> Option<FrameFormat> {
        FrameFormat::ALL
            .into_iter()
            .find(|f| ext.eq_ignore_ascii_case(f.extension()))
    }

    /// The format of the file `path`, from its extension.
    pub fn from_path(path: &Path) -> Option<FrameFormat> {
        FrameFormat::from_extension(path.extension()?.to_str()?)
    }

    /// Parses the bytes of one file of this format; errors name `path`.
    pub fn parse(self, bytes: &[u8], path: &Path) -> Result<MeshFrame, IoError> {
        match self {
            FrameFormat::Obj => obj::parse_obj(bytes, path),
            FrameFormat::Off => off::parse_off(bytes, path),
            FrameFormat::Ply => ply::parse_ply(bytes, path),
        }
    }

    /// Reads one file of this format.
    pub fn read(self, path: &Path) -> Result<MeshFrame, IoError> {
        self.parse(&read_file(path)?, path)
    }

    /// The bytes of one file of this format (`ply_binary` selects binary
    /// little-endian PLY; ignored for OBJ and OFF).
    pub fn to_bytes(self, positions: &[f32], conn: &Connectivity, ply_binary: bool) -> Vec<u8> {
        let mut s = String::new();
        match self {
            FrameFormat::Obj => obj::format_obj(&mut s, positions, conn),
            FrameFormat::Off => off::format_off(&mut s, positions, conn),
            FrameFormat::Ply => return ply::ply_bytes(positions, conn, ply_binary),
        }
        s.into_bytes()
    }
}

/// Natural ("human") order of file names: runs of digits compare by their numeric
/// value (`frame_2` < `frame_10`, `2.obj` < `10.obj`), other text compares
/// case-insensitively; ties are broken by fewer leading zeros and then by plain byte
/// order, so the order is total and deterministic.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (ab, bb) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    let mut tie = Ordering::Equal;
    while i < ab.len() && j < bb.len() {
        if ab[i].is_ascii_digit() && bb[j].is_ascii_digit() {
            let si = i;
            while i < ab.len() && ab[i].is_ascii_digit() {
                i += 1;
            }
            let sj = j;
            while j < bb.len() && bb[j].is_ascii_digit() {
                j += 1;
            }
            let (da, db) = (&ab[si..i], &bb[sj..j]);
            let za = da.iter().take_while(|&&c| c == b'0').count();
            let zb = db.iter().take_while(|&&c| c == b'0').count();
            let (na, nb) = (&da[za..], &db[zb..]);
            let ord = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
            if ord != Ordering::Equal {
                return ord;
            }
            if tie == Ordering::Equal {
                tie = za.cmp(&zb);
            }
        } else {
            let (ca, cb) = (ab[i].to_ascii_lowercase(), bb[j].to_ascii_lowercase());
            if ca != cb {
                return ca.cmp(&cb);
            }
            if tie == Ordering::Equal {
                tie = ab[i].cmp(&bb[j]);
            }
            i += 1;
            j += 1;
        }
    }
    (ab.len() - i)
        .cmp(&(bb.len() - j))
        .then(tie)
        .then_with(|| a.cmp(b))
}

pub(crate) fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// The name pattern of a file: digit runs replaced by `#`.
fn pattern(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut in_digits = false;
    for c in name.chars() {
        if c.is_ascii_digit() {
            if !in_digits {
                out.push('#');
            }
            in_digits = true;
        } else {
            out.push(c);
            in_digits = false;
        }
    }
    out
}

/// Lists the files of `dir` (not subdirectories), sorted naturally.
pub(crate) fn list_files(dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let rd = std::fs::read_dir(dir).map_err(|e| IoError::io(dir, "cannot list directory", e))?;
    let mut files = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| IoError::io(dir, "cannot list directory", e))?;
        let p = entry.path();
        if p.is_file() {
            files.push(p);
        }
    }
    files.sort_by(|a, b| natural_cmp(&file_name(a), &file_name(b)));
    Ok(files)
}

/// Finds the frame files of `dir` (see the module docs for the rules): their format and
/// their paths in natural order.
pub fn list_frame_files(dir: &Path) -> Result<(FrameFormat, Vec<PathBuf>), IoError> {
    let files = list_files(dir)?;
    let mut by_format: BTreeMap<&'static str, (FrameFormat, Vec<PathBuf>)> = BTreeMap::new();
    for f in files {
        if let Some(fmt) = FrameFormat::from_path(&f) {
            by_format
                .entry(fmt.extension())
                .or_insert_with(|| (fmt, Vec::new()))
                .1
                .push(f);
        }
    }
    if by_format.len() > 1 {
        let kinds: Vec<String> = by_format
            .values()
            .map(|(f, v)| format!("{} .{}", v.len(), f.extension()))
            .collect();
        return Err(IoError::new(
            ErrorKind::Ambiguous,
            dir,
            format!(
                "directory mixes frame formats ({}); keep one format per directory",
                kinds.join(", ")
            ),
        ));
    }
    let Some((format, files)) = by_format.into_values().next() else {
        return Err(IoError::new(
            ErrorKind::NoFrames,
            dir,
            "no frame files (.obj, .off or .ply) in the directory",
        ));
    };
    let mut groups: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    for f in &files {
        let pat = pattern(&file_name(f));
        if pat.contains('#') {
            groups.entry(pat).or_default().push(f.clone());
        }
    }
    if groups.is_empty() {
        return Ok((format, files));
    }
    let best = groups.values().map(Vec::len).max().unwrap_or(0);
    let mut largest = groups.iter().filter(|(_, v)| v.len() == best);
    let Some((pat, chosen)) = largest.next() else {
        return Ok((format, files));
    };
    if let Some((other, _)) = largest.next() {
        return Err(IoError::new(
            ErrorKind::Ambiguous,
            dir,
            format!(
                "two families of {best} frame files each ({pat:?} and {other:?}); keep one sequence per directory"
            ),
        ));
    }
    Ok((format, chosen.clone()))
}

/// Reads a directory of per-frame files (format and frames found by
/// [`list_frame_files`]) on up to `threads` threads (0: as many as the machine has,
/// at most 8).
pub fn read_frames_dir(dir: &Path, threads: usize) -> Result<Sequence, IoError> {
    let (format, files) = list_frame_files(dir)?;
    read_frame_files(&files, format, threads, dir)
}

/// Reads the given frame files, in the order given, as one sequence; `dir` names the
/// sequence in errors that concern it as a whole.
pub fn read_frame_files(
    files: &[PathBuf],
    format: FrameFormat,
    threads: usize,
    dir: &Path,
) -> Result<Sequence, IoError> {
    if files.is_empty() {
        return Err(IoError::new(ErrorKind::NoFrames, dir, "no frame files"));
    }
    let threads = thread_count(threads, files.len());
    let frames = parallel_map(files, threads, |p| format.read(p));
    let mut it = frames.into_iter().zip(files);
    let (first, first_path) = match it.next() {
        Some((r, p)) => (r?, p),
        None => return Err(IoError::new(ErrorKind::NoFrames, dir, "no frame files")),
    };
    let first_name = file_name(first_path);
    let v = first.vertex_count();
    if v == 0 {
        return Err(IoError::new(
            ErrorKind::InvalidSequence,
            first_path,
            "the frame has no vertices",
        ));
    }
    let mut positions = Vec::with_capacity(first.positions.len() * files.len());
    positions.extend_from_slice(&first.positions);
    let conn = first.connectivity;
    for (r, p) in it {
        let m = r?;
        if m.vertex_count() != v {
            return Err(IoError::new(
                ErrorKind::Inconsistent,
                p,
                format!(
                    "has {} vertices, but {first_name} has {v}",
                    m.vertex_count()
                ),
            ));
        }
        if m.connectivity != conn {
            return Err(IoError::new(
                ErrorKind::Inconsistent,
                p,
                face_difference(&m.connectivity, &conn, &first_name),
            ));
        }
        positions.extend_from_slice(&m.positions);
    }
    Sequence::new(v, conn, positions).map_err(|e| IoError::sequence(dir, e))
}

fn face_difference(c: &Connectivity, first: &Connectivity, first_name: &str) -> String {
    match c.faces().zip(first.faces()).position(|(a, b)| a != b) {
        Some(i) => format!("face list differs from {first_name} (face {i})"),
        None => format!(
            "face list differs from {first_name} ({} faces, {first_name} has {})",
            c.face_count(),
            first.face_count()
        ),
    }
}

/// The name of frame `i` (from 0) of `count` frames: `frame_0001.EXT`, ...
pub fn frame_file_name(i: usize, count: usize, format: FrameFormat) -> String {
    let width = count.to_string().len().max(4);
    format!("frame_{:0width$}.{}", i + 1, format.extension())
}

/// Writes `seq` as a directory of per-frame files (see the module docs), creating the
/// directory; `ply_binary` selects binary little-endian PLY (ignored for OBJ and OFF).
/// Timing is not stored by these formats.
pub fn write_frames_dir(
    dir: &Path,
    seq: &Sequence,
    format: FrameFormat,
    ply_binary: bool,
) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::io(dir, "cannot create directory", e))?;
    let n = seq.frame_count();
    let names: Vec<String> = (0..n).map(|i| frame_file_name(i, n, format)).collect();
    let ours: HashSet<&str> = names.iter().map(String::as_str).collect();
    for f in list_files(dir)? {
        let name = file_name(&f);
        if FrameFormat::from_path(&f) == Some(format) && !ours.contains(name.as_str()) {
            return Err(IoError::new(
                ErrorKind::StaleFrames,
                dir,
                format!(
                    "the directory already holds {name}, which this write would not replace and which would be read back as a frame; remove it or write to an empty directory"
                ),
            ));
        }
    }
    let idx: Vec<usize> = (0..n).collect();
    let threads = thread_count(0, n);
    let conn = seq.connectivity();
    let results = parallel_map(&idx, threads, |&i| {
        let bytes = format.to_bytes(seq.frame(i), conn, ply_binary);
        write_file(&dir.join(&names[i]), &bytes)
    });
    results.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::*;

    #[test]
    fn natural_order() {
        let mut v = vec![
            "frame_10.obj",
            "frame_2.obj",
            "10.obj",
            "2.obj",
            "1.obj",
            "frame_1.obj",
            "Frame_3.obj",
            "a.obj",
            "frame_002.obj",
            "mesh.10.obj",
            "mesh.9.obj",
        ];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            v,
            vec![
                "1.obj",
                "2.obj",
                "10.obj",
                "a.obj",
                "frame_1.obj",
                "frame_2.obj",
                "frame_002.obj",
                "Frame_3.obj",
                "frame_10.obj",
                "mesh.9.obj",
                "mesh.10.obj",
            ]
        );
        assert_eq!(natural_cmp("x", "x"), Ordering::Equal);
        assert_eq!(natural_cmp("frame_2", "frame_10"), Ordering::Less);
        assert_eq!(natural_cmp("a2b", "a2"), Ordering::Greater);
        // Huge numbers do not overflow.
        assert_eq!(
            natural_cmp("f99999999999999999999999", "f100000000000000000000000"),
            Ordering::Less
        );
        // Zero-padded names from the writer sort the same both ways.
        let mut names: Vec<String> = (0..12000)
            .map(|i| frame_file_name(i, 12000, FrameFormat::Obj))
            .collect();
        let plain = names.clone();
        names.sort_by(|a, b| natural_cmp(a, b));
        let mut sorted_plain = plain.clone();
        sorted_plain.sort();
        assert_eq!(names, plain);
        assert_eq!(sorted_plain, plain);
        assert_eq!(frame_file_name(0, 5, FrameFormat::Ply), "frame_0001.ply");
    }

    #[test]
    fn every_frame_format_round_trips() {
        let s = tricky_sequence();
        for (format, binary) in [
            (FrameFormat::Obj, false),
            (FrameFormat::Off, false),
            (FrameFormat::Ply, false),
            (FrameFormat::Ply, true),
        ] {
            let d = temp_dir("fd-rt");
            write_frames_dir(&d, &s, format, binary).unwrap();
            let back = read_frames_dir(&d, 0).unwrap();
            assert_same(&s, &back);
            // Rewriting into the same directory is allowed.
            write_frames_dir(&d, &s, format, binary).unwrap();
            std::fs::remove_dir_all(&d).unwrap();
        }
    }

    #[test]
    fn frame_selection_rules() {
        let d = temp_dir("fd-sel");
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        for n in [
            "2.obj",
            "10.obj",
            "1.obj",
            "reference.obj",
            "notes.txt",
            "x.mtl",
        ] {
            std::fs::write(d.join(n), tri).unwrap();
        }
        std::fs::write(d.join("1.obj"), "v 1 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        std::fs::write(d.join("10.obj"), "v 10 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let (fmt, files) = list_frame_files(&d).unwrap();
        assert_eq!(fmt, FrameFormat::Obj);
        let names: Vec<String> = files.iter().map(|p| file_name(p)).collect();
        assert_eq!(names, vec!["1.obj", "2.obj", "10.obj"]);
        let s = read_frames_dir(&d, 2).unwrap();
        assert_eq!(s.frame_count(), 3);
        assert_eq!(s.frame(0)[0], 1.0);
        assert_eq!(s.frame(2)[0], 10.0);

        std::fs::write(
            d.join("3.off"),
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
        )
        .unwrap();
        let e = read_frames_dir(&d, 0).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Ambiguous);

        let empty = temp_dir("fd-empty");
        std::fs::write(empty.join("readme.txt"), "hi").unwrap();
        let e = read_frames_dir(&empty, 0).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NoFrames);
        assert!(e.to_string().contains("no frame files"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
        std::fs::remove_dir_all(&empty).unwrap();
    }

    #[test]
    fn inconsistent_frames_name_the_file() {
        let s = tricky_sequence();
        let d = temp_dir("fd-bad");
        write_frames_dir(&d, &s, FrameFormat::Obj, false).unwrap();
        // Frame 3 gets a different fifth face.
        let p3 = d.join("frame_0003.obj");
        let text = std::fs::read_to_string(&p3).unwrap();
        let text = text.replace("f 1 2 3\n", "f 1 3 2\n");
        std::fs::write(&p3, text).unwrap();
        let e = read_frames_dir(&d, 0).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Inconsistent);
        assert_eq!(
            e.to_string(),
            format!(
                "{}: face list differs from frame_0001.obj (face 0)",
                p3.display()
            )
        );
        // A missing face.
        let p2 = d.join("frame_0002.obj");
        let text = std::fs::read_to_string(&p2).unwrap();
        std::fs::write(&p2, text.trim_end().rsplit_once('\n').unwrap().0).unwrap();
        let e = read_frames_dir(&d, 0).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}: face list differs from frame_0001.obj (5 faces, frame_0001.obj has 6)",
                p2.display()
            )
        );
        // A missing vertex.
        std::fs::write(&p2, "v 0 0 0\nf 1 1 1\n").unwrap();
        let e = read_frames_dir(&d, 0).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{}: has 1 vertices, but frame_0001.obj has 8", p2.display())
        );
        // Stale frames are refused by the writer.
        std::fs::write(d.join("frame_0009.obj"), "").unwrap();
        let e = write_frames_dir(&d, &s, FrameFormat::Obj, false).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::StaleFrames);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
