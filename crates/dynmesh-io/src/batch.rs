//! What counts as an input when a whole folder tree is compressed (`dynmesh encode
//! SRC... -o OUTDIR/`, `dynmesh.batch` in Python), and where each output goes.
//!
//! # Inputs
//! [`find_inputs`] takes roots (files or folders). A file root is one input, whatever
//! its extension (the reader says what is wrong with it). A folder root is walked,
//! subfolders included (hidden entries, starting with `.`, and symbolic links to
//! folders are skipped); in each folder:
//! - every `.pc2` and `.mdd` point cache is an input; the `NAME.obj` beside a cache
//!   `NAME.pc2` is its mesh, not an input;
//! - every `.gltf` and `.glb` is an input;
//! - every Alembic (`.abc`) and USD (`.usd`, `.usda`, `.usdc`, `.usdz`) cache is an
//!   input (the Python package reads them; the command-line tool reports them as
//!   failed with a pointer to it);
//! - a folder holding OBJ, OFF or PLY files (other than the caches' meshes) and no
//!   point cache is one input, a frames directory ([`crate::frames_dir`] chooses which
//!   of its files are frames); in a folder holding point caches the other mesh files
//!   are left alone;
//! - anything else (`.dmc` streams, `.bin` buffers, textures, notes) is not an input.
//!
//! # Outputs
//! Each input's output is its path relative to the roots' common folder (a folder
//! root that is walked counts as its own common folder when it is the only root), with
//! the extension replaced by `.dmc` (a frames directory `walk/` gives `walk.dmc`). When
//! two inputs would share an output (`walk.pc2` and `walk.glb`), those keep their whole
//! name: `walk.pc2.dmc`, `walk.glb.dmc`. An input found under two roots is listed once.

use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

use crate::error::IoError;
use crate::frames_dir::{file_name, list_files, FrameFormat};

/// One input found by [`find_inputs`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BatchInput {
    /// The file or frames directory to read (a root joined with the path within it).
    pub input: PathBuf,
    /// Where its stream goes, relative to the output folder (ends in `.dmc`).
    pub output: PathBuf,
    /// The bytes of the files the input is read from (a cache with its mesh, the frame
    /// files of a directory).
    pub bytes: u64,
}

fn ext_lower(p: &Path) -> String {
    p.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

fn is_cache(p: &Path) -> bool {
    matches!(ext_lower(p).as_str(), "pc2" | "mdd")
}

fn is_single_file_input(p: &Path) -> bool {
    matches!(
        ext_lower(p).as_str(),
        "gltf" | "glb" | "abc" | "usd" | "usda" | "usdc" | "usdz"
    )
}

fn hidden(p: &Path) -> bool {
    p.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.'))
}

fn size(p: &Path) -> u64 {
    std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

/// The bytes of a file input: a point cache with the `NAME.obj` beside it.
fn file_bytes(p: &Path) -> u64 {
    let mesh = p.with_extension("obj");
    size(p)
        + if is_cache(p) && mesh.is_file() {
            size(&mesh)
        } else {
            0
        }
}

/// An input found in a walk: its path, its path relative to the walk's root, whether it
/// is a directory, its bytes.
struct Found {
    input: PathBuf,
    rel: PathBuf,
    dir: bool,
    bytes: u64,
}

fn walk(
    dir: &Path,
    rel: &Path,
    exclude: Option<&Path>,
    out: &mut Vec<Found>,
) -> Result<(), IoError> {
    if exclude.is_some_and(|x| std::fs::canonicalize(dir).is_ok_and(|d| d == x)) {
        return Ok(());
    }
    let files: Vec<PathBuf> = list_files(dir)?
        .into_iter()
        .filter(|f| !hidden(f))
        .collect();
    let caches: Vec<&PathBuf> = files.iter().filter(|f| is_cache(f)).collect();
    for f in caches
        .iter()
        .copied()
        .chain(files.iter().filter(|f| is_single_file_input(f)))
    {
        out.push(Found {
            input: f.clone(),
            rel: rel.join(file_name(f)),
            dir: false,
            bytes: file_bytes(f),
        });
    }
    if caches.is_empty() {
        let frames: Vec<&PathBuf> = files
            .iter()
            .filter(|f| FrameFormat::from_path(f).is_some())
            .collect();
        if !frames.is_empty() {
            out.push(Found {
                input: dir.to_path_buf(),
                rel: rel.to_path_buf(),
                dir: true,
                bytes: frames.iter().map(|f| size(f)).sum(),
            });
        }
    }
    let rd = std::fs::read_dir(dir).map_err(|e| IoError::io(dir, "cannot list directory", e))?;
    let mut subdirs = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| IoError::io(dir, "cannot list directory", e))?;
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if is_dir && !hidden(&entry.path()) {
            subdirs.push(entry.path());
        }
    }
    subdirs.sort_by(|a, b| crate::natural_cmp(&file_name(a), &file_name(b)));
    for s in subdirs {
        let name = file_name(&s);
        walk(&s, &rel.join(name), exclude, out)?;
    }
    Ok(())
}

/// The absolute form of `p` without `.` and `..` (through the file system when it
/// exists, else lexically from the current directory).
fn absolute(p: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let base = std::env::current_dir().unwrap_or_default();
    let mut out = PathBuf::new();
    for c in base.join(p).components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

fn common_prefix(a: &Path, b: &Path) -> PathBuf {
    a.components()
        .zip(b.components())
        .take_while(|(x, y)| x == y)
        .map(|(x, _)| x)
        .collect()
}

/// The inputs under `roots` (see the module docs) in walk order, each with its output
/// path. `exclude` (the output folder, say) is not walked. Fails when a folder cannot
/// be listed or when two inputs would still share an output.
pub fn find_inputs(roots: &[PathBuf], exclude: Option<&Path>) -> Result<Vec<BatchInput>, IoError> {
    let exclude = exclude.and_then(|x| std::fs::canonicalize(x).ok());
    // per root: its inputs, and the folder its outputs are relative to
    let mut found: Vec<(PathBuf, Vec<Found>)> = Vec::new();
    for root in roots {
        let abs = absolute(root);
        let mut items = Vec::new();
        if root.is_dir() {
            walk(root, Path::new(""), exclude.as_deref(), &mut items)?;
        } else {
            items.push(Found {
                input: root.clone(),
                rel: PathBuf::new(),
                dir: false,
                bytes: file_bytes(root),
            });
        }
        found.push((abs, items));
    }
    // the common folder: a walked folder is its own unless it is an input itself
    // (a frames directory given as a root) or there are other roots
    let anchor = |(abs, items): &(PathBuf, Vec<Found>)| {
        let own =
            roots.len() == 1 && abs.is_dir() && !items.iter().any(|f| f.rel.as_os_str().is_empty());
        if own {
            abs.clone()
        } else {
            abs.parent()
                .map(Path::to_path_buf)
                .unwrap_or_else(|| abs.clone())
        }
    };
    let mut base: Option<PathBuf> = None;
    for r in &found {
        let a = anchor(r);
        base = Some(match base {
            None => a,
            Some(b) => common_prefix(&b, &a),
        });
    }
    let base = base.unwrap_or_default();
    let mut plan = Vec::new();
    let mut inputs = std::collections::HashSet::new();
    for (abs, items) in found {
        let root_rel = abs.strip_prefix(&base).unwrap_or(&abs).to_path_buf();
        for f in items {
            // an input under two roots is compressed once
            if !inputs.insert(absolute(&f.input)) {
                continue;
            }
            let rel = if f.rel.as_os_str().is_empty() {
                root_rel.clone()
            } else {
                root_rel.join(&f.rel)
            };
            plan.push((f, rel));
        }
    }
    // outputs: the extension replaced by .dmc, whole names where two would collide
    let stem_output = |rel: &Path, dir: bool| {
        if dir {
            let mut s = rel.as_os_str().to_owned();
            s.push(".dmc");
            PathBuf::from(s)
        } else {
            rel.with_extension("dmc")
        }
    };
    let mut uses: HashMap<PathBuf, usize> = HashMap::new();
    for (f, rel) in &plan {
        *uses.entry(stem_output(rel, f.dir)).or_default() += 1;
    }
    let mut out = Vec::with_capacity(plan.len());
    let mut seen: HashMap<PathBuf, PathBuf> = HashMap::new();
    for (f, rel) in plan {
        let short = stem_output(&rel, f.dir);
        let output = if uses[&short] > 1 && !f.dir {
            stem_output(&rel, true)
        } else {
            short
        };
        if let Some(other) = seen.insert(output.clone(), f.input.clone()) {
            return Err(IoError::new(
                crate::ErrorKind::Ambiguous,
                &f.input,
                format!(
                    "its output {} is also that of {}: rename one, or compress them separately",
                    output.display(),
                    other.display()
                ),
            ));
        }
        out.push(BatchInput {
            input: f.input,
            output,
            bytes: f.bytes,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::temp_dir;

    fn touch(p: &Path) {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"x").unwrap();
    }

    #[test]
    fn a_tree_gives_caches_files_and_frame_directories() {
        let d = temp_dir("batch-plan");
        for f in [
            "a/walk.pc2",
            "a/walk.obj",
            "a/walk.glb",
            "a/notes.txt",
            "b/frames/f_0001.obj",
            "b/frames/f_0002.obj",
            "b/frames/sub/x.usdc",
            "b/run.mdd",
            "b/ref.obj",
            "c/fox.gltf",
            "c/fox.bin",
            "c/old.dmc",
            ".hidden/x.pc2",
        ] {
            touch(&d.join(f));
        }
        let plan = find_inputs(std::slice::from_ref(&d), None).unwrap();
        let got: Vec<(String, String, u64)> = plan
            .iter()
            .map(|p| {
                let i = p.input.strip_prefix(&d).unwrap().display().to_string();
                (i, p.output.display().to_string(), p.bytes)
            })
            .collect();
        let want = [
            ("a/walk.pc2", "a/walk.pc2.dmc", 2),
            ("a/walk.glb", "a/walk.glb.dmc", 1),
            ("b/run.mdd", "b/run.dmc", 1),
            ("b/frames", "b/frames.dmc", 2),
            ("b/frames/sub/x.usdc", "b/frames/sub/x.dmc", 1),
            ("c/fox.gltf", "c/fox.dmc", 1),
        ];
        let want: Vec<(String, String, u64)> = want
            .iter()
            .map(|(a, b, n)| (a.to_string(), b.to_string(), *n))
            .collect();
        assert_eq!(got, want);

        // a frames directory given as the root is one input named after it
        let frames = d.join("b/frames");
        let plan = find_inputs(std::slice::from_ref(&frames), None).unwrap();
        assert_eq!(plan[0].input, frames);
        assert_eq!(plan[0].output, PathBuf::from("frames.dmc"));
        assert_eq!(plan[1].output, PathBuf::from("frames/sub/x.dmc"));

        // several roots: outputs relative to their common folder; the output folder is skipped
        let roots = [d.join("a/walk.pc2"), d.join("c"), d.join("a/./walk.pc2")];
        let plan = find_inputs(&roots, Some(&d.join("c"))).unwrap();
        let outs: Vec<PathBuf> = plan.iter().map(|p| p.output.clone()).collect();
        assert_eq!(outs, [PathBuf::from("a/walk.dmc")]);
        assert_eq!(
            plan[0].bytes, 2,
            "a cache given by name counts its mesh too"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }
}
