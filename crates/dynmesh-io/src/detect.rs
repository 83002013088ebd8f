//! Input auto-detection ([`read_sequence`]) and output selection ([`write_sequence`]).
//!
//! # Inputs
//! [`read_sequence`] accepts, in this order of checks:
//! - a directory holding exactly one point cache (`NAME.pc2` or `NAME.mdd`) with its
//!   mesh (`NAME.obj` beside it, or [`ReadOptions::mesh`]); several caches are an
//!   [`ErrorKind::Ambiguous`] error;
//! - any other directory: per-frame OBJ, OFF or PLY files (see [`crate::frames_dir`]);
//! - a `.pc2` or `.mdd` file: faces from [`ReadOptions::mesh`] (OBJ, OFF or PLY) or
//!   else from `NAME.obj` beside it ([`ErrorKind::MissingMesh`] when there is neither);
//! - a single `.obj`, `.off` or `.ply` file: a one-frame sequence;
//! - a `.gltf` or `.glb` file: animation clip 0 baked at its key rate, all meshes of the
//!   default scene merged, vertices welded ([`crate::gltf::bake()`] with default
//!   [`crate::gltf::BakeOptions`]; call it directly for other clips, meshes or rates, and
//!   to keep what is needed to write glTF with the source's UVs and materials).
//!
//! Anything else (for example the `.dmc` container, which the command-line tool reads
//! itself) is [`ErrorKind::UnknownFormat`], so a caller can branch on it; for Alembic
//! (`.abc`) and USD (`.usd*`) caches its message points to the Python package, which
//! reads them (docs/pipelines.md).
//!
//! # Outputs
//! [`OutputFormat::from_path`] guesses from the path: `.pc2` and `.mdd` are point
//! caches (the OBJ with the faces is written beside them); `.glb` and `.gltf` are glTF
//! (geometry only, see [`crate::gltf::write_gltf`] to keep a glTF source's attributes); a path ending in `/`, an
//! existing directory, or a path without extension is a directory of OBJ frames by
//! default. The command-line tool lets the user choose the frame format with a flag
//! such as `--format obj|off|ply|ply-ascii`, turned into an [`OutputFormat`] with
//! [`OutputFormat::parse`].

use std::path::{Path, PathBuf};

use dynmesh::Sequence;

use crate::error::{ErrorKind, IoError};
use crate::frames_dir::{self, FrameFormat};
use crate::{mdd, pc2, MeshFrame};

/// Options of [`read_sequence`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// The mesh (OBJ, OFF or PLY) that gives the faces of a point cache (`.pc2`,
    /// `.mdd`); when `None`, `NAME.obj` beside the cache is used.
    pub mesh: Option<PathBuf>,
    /// Threads for reading a directory of frames; 0 means as many as the machine has
    /// (at most 8).
    pub threads: usize,
}

/// What [`detect_input`] found at a path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// A directory of per-frame files of this format.
    FrameDir(FrameFormat),
    /// A Point Cache 2 file and the mesh giving its faces.
    Pc2 {
        /// The `.pc2` file.
        cache: PathBuf,
        /// The mesh file.
        mesh: PathBuf,
    },
    /// An MDD file and the mesh giving its faces.
    Mdd {
        /// The `.mdd` file.
        cache: PathBuf,
        /// The mesh file.
        mesh: PathBuf,
    },
    /// A single mesh file: a one-frame sequence.
    SingleFile(FrameFormat),
    /// A glTF 2.0 file (`.gltf` or `.glb`).
    Gltf,
}

fn ext_lower(p: &Path) -> Option<String> {
    Some(p.extension()?.to_str()?.to_ascii_lowercase())
}

/// `NAME.obj` beside the cache `NAME.pc2` / `NAME.mdd`, if it exists.
pub(crate) fn mesh_beside(cache: &Path) -> Result<PathBuf, IoError> {
    let m = cache.with_extension("obj");
    if m.is_file() {
        Ok(m)
    } else {
        Err(IoError::new(
            ErrorKind::MissingMesh,
            cache,
            format!(
                "a point cache holds no faces, and there is no {} beside it: give the mesh file explicitly (--mesh FILE)",
                m.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
            ),
        ))
    }
}

fn cache_kind(cache: &Path, opts: &ReadOptions) -> Result<Option<InputKind>, IoError> {
    let ext = ext_lower(cache);
    let is_pc2 = ext.as_deref() == Some("pc2");
    if !is_pc2 && ext.as_deref() != Some("mdd") {
        return Ok(None);
    }
    let mesh = match &opts.mesh {
        Some(m) => m.clone(),
        None => mesh_beside(cache)?,
    };
    let cache = cache.to_path_buf();
    Ok(Some(if is_pc2 {
        InputKind::Pc2 { cache, mesh }
    } else {
        InputKind::Mdd { cache, mesh }
    }))
}

/// Decides what `path` holds (see the module docs), without parsing the data.
pub fn detect_input(path: &Path, opts: &ReadOptions) -> Result<InputKind, IoError> {
    if path.is_dir() {
        let files = frames_dir::list_files(path)?;
        let caches: Vec<&PathBuf> = files
            .iter()
            .filter(|f| matches!(ext_lower(f).as_deref(), Some("pc2" | "mdd")))
            .collect();
        match caches.as_slice() {
            [] => {
                let (format, _) = frames_dir::list_frame_files(path)?;
                Ok(InputKind::FrameDir(format))
            }
            [one] => Ok(cache_kind(one, opts)?.unwrap_or(InputKind::FrameDir(FrameFormat::Obj))),
            many => Err(IoError::new(
                ErrorKind::Ambiguous,
                path,
                format!(
                    "the directory holds {} point caches; name the one to read",
                    many.len()
                ),
            )),
        }
    } else if crate::gltf::is_gltf_path(path) {
        Ok(InputKind::Gltf)
    } else if let Some(k) = cache_kind(path, opts)? {
        Ok(k)
    } else if let Some(f) = FrameFormat::from_path(path) {
        Ok(InputKind::SingleFile(f))
    } else if matches!(
        ext_lower(path).as_deref(),
        Some("abc" | "usd" | "usda" | "usdc" | "usdz")
    ) {
        Err(IoError::new(
            ErrorKind::UnknownFormat,
            path,
            "Alembic and USD caches are read by the Python package: python -m dynmesh encode FILE -o OUT.dmc (docs/pipelines.md)",
        ))
    } else {
        Err(IoError::new(
            ErrorKind::UnknownFormat,
            path,
            "unknown input format: expected a directory of .obj/.off/.ply frames, a .pc2 or .mdd point cache, a .gltf/.glb, or a single .obj/.off/.ply file",
        ))
    }
}

/// Reads an animated mesh from `path`, detecting its kind (see the module docs).
pub fn read_sequence(path: &Path, opts: &ReadOptions) -> Result<Sequence, IoError> {
    match detect_input(path, opts)? {
        InputKind::FrameDir(_) => frames_dir::read_frames_dir(path, opts.threads),
        InputKind::Pc2 { cache, mesh } => pc2::read_pc2(&cache, Some(&mesh)),
        InputKind::Mdd { cache, mesh } => mdd::read_mdd(&cache, Some(&mesh)),
        InputKind::SingleFile(f) => f.read(path)?.into_sequence(path),
        InputKind::Gltf => {
            let bake = crate::gltf::BakeOptions {
                threads: opts.threads,
                ..Default::default()
            };
            Ok(crate::gltf::read_gltf_clip(path, &bake)?.sequence)
        }
    }
}

/// Reads one static mesh (OBJ, OFF or PLY, by extension), e.g. the faces of a cache.
pub fn read_mesh(path: &Path) -> Result<MeshFrame, IoError> {
    match FrameFormat::from_path(path) {
        Some(f) => f.read(path),
        None => Err(IoError::new(
            ErrorKind::UnknownFormat,
            path,
            "unknown mesh format: expected .obj, .off or .ply",
        )),
    }
}

/// An output format of [`write_sequence`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OutputFormat {
    /// A directory of `frame_0001.obj`, ...
    ObjDir,
    /// A directory of `frame_0001.off`, ...
    OffDir,
    /// A directory of `frame_0001.ply`, ...; binary little-endian when `binary`, else
    /// ascii.
    PlyDir {
        /// Binary little-endian (the default) rather than ascii.
        binary: bool,
    },
    /// `NAME.pc2` plus `NAME.obj` (frame 0 and the faces) beside it.
    Pc2,
    /// `NAME.mdd` plus `NAME.obj` (frame 0 and the faces) beside it.
    Mdd,
    /// glTF 2.0: frame 0 as the mesh, later frames as morph targets stepped by a weights
    /// animation; GLB when `binary`, else `.gltf` JSON with the buffer embedded.
    Gltf {
        /// GLB rather than JSON.
        binary: bool,
    },
}

impl OutputFormat {
    /// Guesses the format from the output path: `.pc2` → [`OutputFormat::Pc2`], `.mdd` →
    /// [`OutputFormat::Mdd`]; a path ending in `/`, an existing directory or a path
    /// without extension → a directory of frames, OBJ by default (the caller picks
    /// another frame format with [`OutputFormat::parse`], e.g. from a `--format` flag).
    /// Other extensions (including a single `.obj`, which cannot hold several frames)
    /// give `None`.
    pub fn from_path(path: &Path) -> Option<OutputFormat> {
        let s = path.as_os_str().to_string_lossy();
        if s.ends_with('/') || s.ends_with(std::path::MAIN_SEPARATOR) || path.is_dir() {
            return Some(OutputFormat::ObjDir);
        }
        match ext_lower(path).as_deref() {
            Some("pc2") => Some(OutputFormat::Pc2),
            Some("mdd") => Some(OutputFormat::Mdd),
            Some("glb") => Some(OutputFormat::Gltf { binary: true }),
            Some("gltf") => Some(OutputFormat::Gltf { binary: false }),
            None if path.extension().is_none() => Some(OutputFormat::ObjDir),
            _ => None,
        }
    }

    /// Parses a format name (case-insensitive): `obj`, `off`, `ply` (binary
    /// little-endian), `ply-binary`, `ply-ascii`, `pc2`, `mdd`, `glb`, `gltf`.
    pub fn parse(name: &str) -> Option<OutputFormat> {
        Some(match name.to_ascii_lowercase().as_str() {
            "obj" => OutputFormat::ObjDir,
            "off" => OutputFormat::OffDir,
            "ply" | "ply-binary" => OutputFormat::PlyDir { binary: true },
            "ply-ascii" => OutputFormat::PlyDir { binary: false },
            "pc2" => OutputFormat::Pc2,
            "mdd" => OutputFormat::Mdd,
            "glb" => OutputFormat::Gltf { binary: true },
            "gltf" => OutputFormat::Gltf { binary: false },
            _ => return None,
        })
    }

    /// True for the directory formats.
    pub fn is_directory(self) -> bool {
        !matches!(
            self,
            OutputFormat::Pc2 | OutputFormat::Mdd | OutputFormat::Gltf { .. }
        )
    }
}

/// Writes `seq` to `path` in `format`. Directory formats create the directory (see
/// [`frames_dir::write_frames_dir`]); point caches also write `NAME.obj` beside them.
pub fn write_sequence(path: &Path, seq: &Sequence, format: OutputFormat) -> Result<(), IoError> {
    match format {
        OutputFormat::ObjDir => frames_dir::write_frames_dir(path, seq, FrameFormat::Obj, false),
        OutputFormat::OffDir => frames_dir::write_frames_dir(path, seq, FrameFormat::Off, false),
        OutputFormat::PlyDir { binary } => {
            frames_dir::write_frames_dir(path, seq, FrameFormat::Ply, binary)
        }
        OutputFormat::Pc2 => pc2::write_pc2(path, seq),
        OutputFormat::Mdd => mdd::write_mdd(path, seq),
        OutputFormat::Gltf { binary } => {
            let bytes = crate::gltf::gltf_bytes(seq, None, binary, path)?;
            crate::error::write_file(path, &bytes)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::*;

    #[test]
    fn output_format_guessing() {
        assert_eq!(
            OutputFormat::from_path(Path::new("a.pc2")),
            Some(OutputFormat::Pc2)
        );
        assert_eq!(
            OutputFormat::from_path(Path::new("a.MDD")),
            Some(OutputFormat::Mdd)
        );
        assert_eq!(
            OutputFormat::from_path(Path::new("out")),
            Some(OutputFormat::ObjDir)
        );
        assert_eq!(
            OutputFormat::from_path(Path::new("out.v1/")),
            Some(OutputFormat::ObjDir)
        );
        assert_eq!(OutputFormat::from_path(Path::new("a.dmc")), None);
        assert_eq!(OutputFormat::from_path(Path::new("a.obj")), None);
        assert_eq!(
            OutputFormat::parse("PLY"),
            Some(OutputFormat::PlyDir { binary: true })
        );
        assert_eq!(
            OutputFormat::parse("ply-ascii"),
            Some(OutputFormat::PlyDir { binary: false })
        );
        assert_eq!(OutputFormat::parse("off"), Some(OutputFormat::OffDir));
        assert_eq!(
            OutputFormat::parse("gltf"),
            Some(OutputFormat::Gltf { binary: false })
        );
        assert_eq!(
            OutputFormat::from_path(Path::new("a.GLB")),
            Some(OutputFormat::Gltf { binary: true })
        );
        assert_eq!(OutputFormat::parse("fbx"), None);
        assert!(OutputFormat::ObjDir.is_directory());
        assert!(!OutputFormat::Pc2.is_directory());
    }

    #[test]
    fn every_output_reads_back_through_detection() {
        let s = tricky_sequence();
        let formats = [
            OutputFormat::ObjDir,
            OutputFormat::OffDir,
            OutputFormat::PlyDir { binary: true },
            OutputFormat::PlyDir { binary: false },
            OutputFormat::Pc2,
            OutputFormat::Mdd,
        ];
        for f in formats {
            let d = temp_dir("detect");
            let target = if f.is_directory() {
                d.join("frames")
            } else if f == OutputFormat::Pc2 {
                d.join("x.pc2")
            } else {
                d.join("x.mdd")
            };
            write_sequence(&target, &s, f).unwrap();
            let back = read_sequence(&target, &ReadOptions::default()).unwrap();
            assert_same(&s, &back);
            if !f.is_directory() {
                assert_eq!(back.timing(), s.timing(), "{f:?}");
                // The folder holding the pair reads too.
                let back = read_sequence(&d, &ReadOptions::default()).unwrap();
                assert_same(&s, &back);
            }
            std::fs::remove_dir_all(&d).unwrap();
        }
    }

    #[test]
    fn single_files_caches_and_unknown_inputs() {
        let d = temp_dir("detect-misc");
        let one = d.join("one.off");
        std::fs::write(&one, "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n9 9 9\n3 0 1 2\n").unwrap();
        let s = read_sequence(&one, &ReadOptions::default()).unwrap();
        assert_eq!((s.vertex_count(), s.frame_count()), (4, 1));

        let e = read_sequence(&d.join("x.dmc"), &ReadOptions::default()).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::UnknownFormat);
        for cache in ["x.abc", "x.USDC", "x.usdz"] {
            let e = read_sequence(&d.join(cache), &ReadOptions::default()).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::UnknownFormat);
            assert!(e.to_string().contains("python -m dynmesh encode"), "{e}");
        }
        let e = read_sequence(&d.join("missing.obj"), &ReadOptions::default()).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Io);

        // An MDD with an explicit OFF mesh.
        let seq = Sequence::new(4, s.connectivity().clone(), vec![0.5; 24]).unwrap();
        let cache = d.join("anim.mdd");
        std::fs::write(&cache, mdd::mdd_bytes(&seq).unwrap()).unwrap();
        let e = read_sequence(&cache, &ReadOptions::default()).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::MissingMesh);
        let opts = ReadOptions {
            mesh: Some(one.clone()),
            threads: 1,
        };
        let back = read_sequence(&cache, &opts).unwrap();
        assert_eq!(back.frame_count(), 2);
        // Two caches in one folder are ambiguous.
        std::fs::write(d.join("b.pc2"), pc2::pc2_bytes(&seq).unwrap()).unwrap();
        let e = read_sequence(&d, &opts).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Ambiguous);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
