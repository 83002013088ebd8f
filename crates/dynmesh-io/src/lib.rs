//! Readers and writers of animated-mesh files for [`dynmesh`].
//!
//! An animated mesh is a [`Sequence`]: one connectivity (polygon faces kept exactly as
//! given, including degenerate and duplicate faces and unreferenced vertices) and F
//! frames of V positions. This crate moves sequences to and from:
//!
//! | format | read | write | module |
//! |---|---|---|---|
//! | directory of per-frame OBJ files | yes | yes ([`OutputFormat::ObjDir`]) | [`obj`], [`frames_dir`] |
//! | directory of per-frame OFF files | yes | yes ([`OutputFormat::OffDir`]) | [`off`], [`frames_dir`] |
//! | directory of per-frame PLY files (ascii, binary LE/BE) | yes | yes, ascii or binary LE ([`OutputFormat::PlyDir`]) | [`ply`], [`frames_dir`] |
//! | Point Cache 2 `.pc2` + mesh (`NAME.obj` beside it) | yes | yes, writes the OBJ too ([`OutputFormat::Pc2`]) | [`pc2`] |
//! | LightWave MDD `.mdd` + mesh | yes | yes, writes the OBJ too ([`OutputFormat::Mdd`]) | [`mdd`] |
//! | a single `.obj`/`.off`/`.ply` (one frame) | yes | no | [`obj`], [`off`], [`ply`] |
//! | glTF 2.0 `.gltf` / `.glb` (skinned, morph-target and node animation) | yes, one clip baked ([`gltf::bake()`]) | yes, frames as morph targets ([`OutputFormat::Gltf`], [`gltf::write_gltf`]) | [`mod@gltf`] |
//! | compressed glTF (`DYNMESH_vertex_animation`) | yes, the streams decoded ([`gltf::bake()`]) | yes ([`gltf::compressed::compress_clip`]) | [`gltf::compressed`] |
//!
//! [`read_sequence`] detects the input kind (see [`detect`]); [`write_sequence`] writes
//! one of the [`OutputFormat`]s. Every failure is an [`IoError`] naming the file and the
//! line, frame or byte offset; no input makes a reader panic, and sizes claimed by
//! headers are checked against the file length before anything is allocated.
//!
//! Floats are written with Rust's shortest round-trip formatting (`{}` of `f32`), so
//! every text format reads back bit-identical positions.
//!
//! # Parsers
//! glTF documents are parsed by the `gltf` crate (JSON, validation, GLB container);
//! buffers and accessors are read by [`mod@gltf`] itself with every bound checked. The other
//! parsers are hand-written over byte slices (no parser crate): `tobj` reshapes the
//! data (it can triangulate, merges index streams) and drops line numbers from its
//! errors, and `ply-rs` builds a dynamic property map per element, which is slow and
//! would hide byte offsets. The hand-written parsers keep face order, winding and
//! polygon sizes exactly, report `file:line` (text) or byte offsets (binary), and load
//! the test data sets in a fraction of a second (frames of a directory are parsed on
//! several threads with [`std::thread::scope`]). Their tokens and numbers come from
//! `scan`: lines found with `memchr`, plain decimal coordinates converted in the pass
//! that finds their end, giving exactly what `f32::from_str` gives (which reads every
//! other form).
#![forbid(unsafe_code)]
// no input may make the library panic: no unwrap, expect, panic or unreachable outside
// tests (the fuzz targets check the rest)
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented
    )
)]
#![deny(missing_docs)]

pub mod batch;
pub mod detect;
pub mod error;
mod floats;
pub mod frames_dir;
pub mod gltf;
pub mod mdd;
pub mod obj;
pub mod off;
pub mod pc2;
pub mod ply;
mod scan;
mod text;

pub use detect::{
    detect_input, read_mesh, read_sequence, write_sequence, InputKind, OutputFormat, ReadOptions,
};
pub use dynmesh::{Connectivity, Sequence, SequenceError, Timing};
pub use error::{ErrorKind, IoError, Location};
pub use frames_dir::{natural_cmp, FrameFormat};

pub(crate) use scan::{parse_f32, parse_i64, tokens};

use std::path::Path;

/// One static mesh as read from a single OBJ, OFF or PLY file: `x, y, z` per vertex
/// and the faces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshFrame {
    /// Positions, three floats per vertex.
    pub positions: Vec<f32>,
    /// The faces, as given in the file.
    pub connectivity: Connectivity,
}

impl MeshFrame {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len() / 3
    }

    /// Makes a one-frame [`Sequence`]; errors name `path`.
    pub fn into_sequence(self, path: &Path) -> Result<Sequence, IoError> {
        let v = self.vertex_count();
        Sequence::new(v, self.connectivity, self.positions).map_err(|e| IoError::sequence(path, e))
    }
}

/// Appends a face unless the total number of corners would exceed `u32::MAX` (which
/// would make [`Connectivity::push_face`] panic).
pub(crate) fn push_face_checked(c: &mut Connectivity, face: &[u32]) -> Result<(), String> {
    if c.corner_count() as u64 + face.len() as u64 > u64::from(u32::MAX) {
        return Err("more than 2^32-1 face corners".to_string());
    }
    c.push_face(face);
    Ok(())
}

/// The threads to use for `jobs` independent jobs.
pub(crate) fn thread_count(requested: usize, jobs: usize) -> usize {
    let auto = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let n = if requested == 0 {
        auto.min(8)
    } else {
        requested
    };
    n.clamp(1, jobs.max(1))
}

/// Maps `f` over `items` on up to `threads` threads, keeping the order.
pub(crate) fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let threads = threads.clamp(1, items.len().max(1));
    if threads == 1 {
        return items.iter().map(&f).collect();
    }
    let chunk = items.len().div_ceil(threads);
    let f = &f;
    std::thread::scope(|s| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|c| s.spawn(move || c.iter().map(f).collect::<Vec<R>>()))
            .collect();
        let mut out = Vec::with_capacity(items.len());
        for h in handles {
            match h.join() {
                Ok(v) => out.extend(v),
                Err(p) => std::panic::resume_unwind(p),
            }
        }
        out
    })
}

#[cfg(test)]
pub(crate) mod test_util {
    //! Fixtures shared by the unit tests.
    use super::*;
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A small deterministic generator (xorshift64): `next` steps the state and
    /// returns it.
    pub struct Rng(pub u64);

    impl Rng {
        pub fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
    }

    /// A fresh, empty directory under the system temp dir.
    pub fn temp_dir(tag: &str) -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let d = std::env::temp_dir().join(format!(
            "dynmesh-io-{tag}-{}-{n}-{nanos}",
            std::process::id()
        ));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Faces with a triangle, a quad, a pentagon, a degenerate face and a duplicate
    /// face; vertex 7 is referenced by no face.
    pub fn tricky_connectivity() -> Connectivity {
        Connectivity::from_polygons(&[
            vec![0u32, 1, 2],
            vec![0, 2, 3, 4],
            vec![1, 2, 3, 4, 5],
            vec![5, 5, 6],
            vec![0, 1, 2],
            vec![6, 4, 3],
        ])
    }

    /// A 3-frame, 8-vertex sequence with awkward floats.
    pub fn tricky_sequence() -> Sequence {
        let mut p = Vec::new();
        let specials = [
            0.1f32,
            -0.0,
            1e-30,
            1.9e38,
            -f32::MIN_POSITIVE,
            1.0 / 3.0,
            16777217.0,
            std::f32::consts::PI,
            1e-45,
        ];
        for f in 0..3 {
            for v in 0..8 {
                for k in 0..3 {
                    let i = f * 24 + v * 3 + k;
                    let x = specials[i % specials.len()] * (1.0 + f as f32 * 0.37) - k as f32;
                    p.push(x);
                }
            }
        }
        Sequence::new(8, tricky_connectivity(), p)
            .unwrap()
            .with_timing(Some(Timing {
                start: 1.0,
                step: 0.5,
            }))
    }

    /// Asserts bit-identical positions and identical faces.
    pub fn assert_same(a: &Sequence, b: &Sequence) {
        assert_eq!(a.vertex_count(), b.vertex_count());
        assert_eq!(a.frame_count(), b.frame_count());
        assert_eq!(a.connectivity(), b.connectivity());
        let ba: Vec<u32> = a.positions().iter().map(|x| x.to_bits()).collect();
        let bb: Vec<u32> = b.positions().iter().map(|x| x.to_bits()).collect();
        assert_eq!(ba, bb);
    }
}

#[cfg(test)]
mod robustness {
    //! Mutated and truncated files of every format: errors, never panics.
    use super::*;
    use crate::test_util::{tricky_sequence, Rng};

    #[test]
    fn mutated_inputs_never_panic() {
        let s = tricky_sequence();
        let (f, c) = (s.frame(0), s.connectivity());
        let p = Path::new("fuzz");
        let mut obj_text = String::new();
        obj::format_obj(&mut obj_text, f, c);
        let mut off_text = String::new();
        off::format_off(&mut off_text, f, c);
        type Parser = fn(&[u8], &Path) -> Result<(), IoError>;
        let cases: Vec<(Vec<u8>, Parser)> = vec![
            (obj_text.into_bytes(), |b, p| obj::parse_obj(b, p).map(drop)),
            (off_text.into_bytes(), |b, p| off::parse_off(b, p).map(drop)),
            (ply::ply_bytes(f, c, true), |b, p| {
                ply::parse_ply(b, p).map(drop)
            }),
            (ply::ply_bytes(f, c, false), |b, p| {
                ply::parse_ply(b, p).map(drop)
            }),
            (pc2::pc2_bytes(&s).unwrap(), |b, p| {
                pc2::parse_pc2(b, p).map(drop)
            }),
            (mdd::mdd_bytes(&s).unwrap(), |b, p| {
                mdd::parse_mdd(b, p).map(drop)
            }),
        ];
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        for (good, parse) in &cases {
            assert!(parse(good, p).is_ok());
            for cut in 0..good.len() {
                let _ = parse(&good[..cut], p);
            }
            for _ in 0..2000 {
                let mut b = good.clone();
                for _ in 0..1 + rng.next() % 4 {
                    let i = (rng.next() % b.len() as u64) as usize;
                    b[i] = match rng.next() % 4 {
                        0 => rng.next() as u8,
                        1 => b'9',
                        2 => 0xff,
                        _ => b' ',
                    };
                }
                let _ = parse(&b, p);
            }
        }
    }
}
