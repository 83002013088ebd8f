//! Prints how long reading (and writing) sequences takes.
//!
//! ```text
//! cargo run --release -p dynmesh-io --example load_speed [PATH ...]
//! ```
//! Without arguments it times the chicken PC2 pair and the horse OBJ directory of the
//! shared data sets (`../shared/datasets` beside the workspace).

use std::path::{Path, PathBuf};
use std::time::Instant;

use dynmesh_io::{read_sequence, write_sequence, OutputFormat, ReadOptions};

fn main() {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let paths = if args.is_empty() {
        let ds = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/datasets");
        vec![
            ds.join("chicken_crossing"),
            ds.join("horse_gallop_sumner/original"),
        ]
    } else {
        args
    };
    for p in paths {
        let t = Instant::now();
        match read_sequence(&p, &ReadOptions::default()) {
            Ok(s) => {
                let read = t.elapsed();
                println!(
                    "{}: {} vertices, {} frames, {} faces: read in {:.3} s",
                    p.display(),
                    s.vertex_count(),
                    s.frame_count(),
                    s.connectivity().face_count(),
                    read.as_secs_f64()
                );
                let out =
                    std::env::temp_dir().join(format!("dynmesh-load-speed-{}", std::process::id()));
                for (name, f) in [
                    ("pc2", OutputFormat::Pc2),
                    ("obj", OutputFormat::ObjDir),
                    ("ply", OutputFormat::PlyDir { binary: true }),
                ] {
                    let target = if f.is_directory() {
                        out.join(name)
                    } else {
                        let _ = std::fs::create_dir_all(&out);
                        out.join("seq.pc2")
                    };
                    let t = Instant::now();
                    if let Err(e) = write_sequence(&target, &s, f) {
                        println!("  write {name}: {e}");
                        continue;
                    }
                    let w = t.elapsed();
                    let t = Instant::now();
                    let ok = read_sequence(&target, &ReadOptions::default()).map(|b| {
                        b.connectivity() == s.connectivity() && b.positions() == s.positions()
                    });
                    println!(
                        "  {name}: write {:.3} s, read back {:.3} s, identical faces and positions: {:?}",
                        w.as_secs_f64(),
                        t.elapsed().as_secs_f64(),
                        ok.map_err(|e| e.to_string())
                    );
                }
                let _ = std::fs::remove_dir_all(&out);
            }
            Err(e) => println!("{}: {e}", p.display()),
        }
    }
}
