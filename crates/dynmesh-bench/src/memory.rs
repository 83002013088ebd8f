//! Peak memory of the streaming decoder. Each measurement runs in a child process (this
//! binary again, with an internal flag) that reads a `.dmc` file in 64 KiB pieces,
//! pushes them into a [`StreamDecoder`] and drops every frame once it is out; the child
//! reports its peak resident set (`VmHWM`, Linux) and the same figure for a child that
//! only starts and exits is subtracted.

use std::io::Read;
use std::path::Path;
use std::process::Command;

use dynmesh::{DecodeOptions, EncodeOptions, Poll, StreamDecoder};

/// The sequences measured: the paper's, and the largest shared one (by vertex-frames).
const SEQUENCES: [&str; 2] = ["chicken_crossing", "gltf_brainstem/original/BrainStem.glb"];

fn peak_kib() -> Result<u64, String> {
    let status = std::fs::read_to_string("/proc/self/status")
        .map_err(|e| format!("/proc/self/status: {e} (the memory section needs Linux)"))?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .ok_or_else(|| "no VmHWM in /proc/self/status".to_string())
}

/// The child: stream-decodes `path`, prints `frames peak_kib`.
pub fn child_stream_decode(path: &Path) -> Result<(), String> {
    let mut file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut dec = StreamDecoder::new(&DecodeOptions::default());
    let mut piece = vec![0u8; 64 * 1024];
    let mut frames = 0usize;
    loop {
        let n = file
            .read(&mut piece)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        if n == 0 {
            dec.finish_input();
        } else {
            dec.push(&piece[..n]);
        }
        loop {
            match dec.poll().map_err(|e| e.to_string())? {
                Poll::Frame(f) => {
                    std::hint::black_box(f);
                    frames += 1;
                }
                Poll::NeedMoreData => break,
                Poll::End => {
                    println!("{frames} {}", peak_kib()?);
                    return Ok(());
                }
            }
        }
        if n == 0 {
            return Err("the stream ended without its end chunk".into());
        }
    }
}

/// The baseline child: prints `0 peak_kib`.
pub fn child_baseline() -> Result<(), String> {
    println!("0 {}", peak_kib()?);
    Ok(())
}

fn run_child(args: &[&std::ffi::OsStr]) -> Result<(usize, u64), String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let out = Command::new(exe)
        .args(args)
        .output()
        .map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(format!(
            "memory child failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let mut it = text.split_whitespace().map(|w| w.parse::<u64>());
    match (it.next(), it.next()) {
        (Some(Ok(f)), Some(Ok(k))) => Ok((f as usize, k)),
        _ => Err(format!("memory child printed {text:?}")),
    }
}

pub fn section(data: &Path) -> Result<(), String> {
    println!("\n## memory: streaming decoder fed from a file (peak resident set)\n");
    println!("| sequence | V × F | file bytes | peak above a bare process | per vertex | two f64 frames + one f32 frame |");
    println!("|---|---|---|---|---|---|");
    let (_, base) = run_child(&["--child-baseline".as_ref()])?;
    for name in SEQUENCES {
        let seq = crate::load(data, name)?;
        let (v, f) = (seq.vertex_count(), seq.frame_count());
        let bytes = dynmesh::encode(&seq, &EncodeOptions::default()).map_err(|e| e.to_string())?;
        drop(seq);
        let path = std::env::temp_dir().join(format!("dynmesh-bench-{}.dmc", std::process::id()));
        std::fs::write(&path, &bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        let result = run_child(&["--child-stream-decode".as_ref(), path.as_os_str()]);
        let _ = std::fs::remove_file(&path);
        let (frames, peak) = result?;
        if frames != f {
            return Err(format!("{name}: the child decoded {frames} of {f} frames"));
        }
        let above = peak.saturating_sub(base) * 1024;
        println!(
            "| {name} | {v} × {f} | {} | {:.2} MiB | {:.0} B | {:.2} MiB |",
            bytes.len(),
            above as f64 / (1 << 20) as f64,
            above as f64 / v as f64,
            (v * 3 * (8 + 8 + 4)) as f64 / (1 << 20) as f64,
        );
    }
    Ok(())
}
