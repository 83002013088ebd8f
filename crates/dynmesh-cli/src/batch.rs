//! `dynmesh encode` of many inputs: folder trees, a list file or several paths into a
//! folder of streams, files compressed in parallel, a table and a JSON summary.
//!
//! What counts as an input and where its stream goes: [`dynmesh_io::batch`].

use std::io::{BufRead, IsTerminal};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use clap::Args;
use dynmesh_io::batch::{find_inputs, BatchInput};
use serde_json::{json, Value};

use crate::commands::{decoded_distortion, raw_bytes};
use crate::input::{self, encode_options};
use crate::{CodecArgs, GltfArgs, InputArgs};

/// The inputs and outputs of `encode`.
#[derive(Args, Debug)]
pub struct Job {
    /// The input: a directory of OBJ/OFF/PLY frames, a folder holding NAME.pc2 +
    /// NAME.obj, a .pc2, an .mdd, a .gltf/.glb, a single mesh file, or a .dmc stream.
    /// With -o OUTDIR/: folder trees and files, every input in them compressed
    /// (docs/cli.md says what counts as an input).
    #[arg(required_unless_present = "list", value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Many inputs: a file of paths (files or folder trees), one per line, relative
    /// to the current directory; `-` reads them from standard input. Needs -o OUTDIR.
    #[arg(long, value_name = "FILE")]
    pub list: Option<PathBuf>,
    /// The mesh giving the faces of a .pc2 or .mdd point cache (default: NAME.obj beside it);
    /// for glTF the mesh to bake, NAME|INDEX[:PRIMITIVE] (default: all meshes of the scene).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    #[command(flatten)]
    pub gltf: GltfArgs,
    /// The .dmc file to write, or a .glb/.gltf: the glTF with each primitive's frames
    /// as a stream (extension DYNMESH_vertex_animation) instead of morph targets.
    /// A folder (an existing one, or a path ending in /) compresses many inputs: the
    /// streams mirror the inputs' paths under it.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Many inputs: how many files are compressed at once (default: one per core,
    /// or cores / --threads); each file's encoder gets cores / jobs threads.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Many inputs: where the JSON summary goes (default OUTDIR/dynmesh-batch.json).
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Many inputs: print each input, its output and its bytes, and compress nothing.
    #[arg(long)]
    pub dry_run: bool,
}

/// True when `-o` names a folder: an existing one, or a path ending in a separator.
fn is_folder(p: &Path) -> bool {
    let s = p.as_os_str().to_string_lossy();
    p.is_dir() || s.ends_with('/') || s.ends_with(std::path::MAIN_SEPARATOR)
}

/// `dynmesh encode`: one input to one file, or many into a folder.
pub fn encode(job: &Job, codec: &CodecArgs) -> Result<(), String> {
    let many = job.inputs.len() > 1 || job.list.is_some();
    if !many && !is_folder(&job.output) {
        let args = InputArgs {
            input: job.inputs[0].clone(),
            mesh: job.mesh.clone(),
            gltf: job.gltf.clone(),
        };
        return crate::commands::encode(&args, &job.output, codec).map_err(|e| {
            if args.input.is_dir() && job.output.extension().is_none() {
                format!(
                    "{e} (to compress every input under a folder, end -o with /: -o {}/)",
                    job.output.display()
                )
            } else {
                e
            }
        });
    }
    if many && job.output.is_file() {
        return Err(format!(
            "-o {}: several inputs need an output folder, not a file",
            job.output.display()
        ));
    }
    let mut roots = job.inputs.clone();
    if let Some(list) = &job.list {
        roots.extend(read_list(list)?);
    }
    let plan = find_inputs(&roots, Some(&job.output)).map_err(|e| e.to_string())?;
    if plan.is_empty() {
        return Err(format!(
            "no inputs under {} (docs/cli.md: what counts as an input)",
            roots
                .iter()
                .map(|r| r.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if job.dry_run {
        for p in &plan {
            let out = job.output.join(&p.output);
            outln!("{}\t{}\t{}", p.input.display(), out.display(), p.bytes);
        }
        return Ok(());
    }
    std::fs::create_dir_all(&job.output)
        .map_err(|e| format!("{}: cannot create the folder: {e}", job.output.display()))?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (jobs, threads) = split_cores(cores, plan.len(), job.jobs, codec.tools.threads);
    let mut options = encode_options(codec)?;
    options.threads = threads;
    crate::progress::quiet();

    let start = Instant::now();
    let total_bytes: u64 = plan.iter().map(|p| p.bytes).sum();
    // largest first, so that the last files to finish are small ones
    let mut order: Vec<usize> = (0..plan.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(plan[i].bytes));
    let next = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<Value>>> = Mutex::new(vec![None; plan.len()]);
    let progress = Mutex::new((0usize, 0u64));
    eprintln!(
        "compressing {} inputs ({}) into {}: {jobs} at once, {threads} encoder thread{} each",
        plan.len(),
        human(total_bytes),
        job.output.display(),
        if threads == 1 { "" } else { "s" }
    );
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = order.get(k) else { break };
                let item = &plan[i];
                let row = encode_one(item, job, codec, &options, threads);
                let line = progress_line(&row, item, &progress, plan.len(), total_bytes, start);
                eprintln!("{line}");
                if let Ok(mut r) = rows.lock() {
                    r[i] = Some(row);
                }
            });
        }
    });
    let rows: Vec<Value> = rows
        .into_inner()
        .map_err(|_| "a worker thread failed".to_string())?
        .into_iter()
        .flatten()
        .collect();
    let summary = summarise(&rows, start.elapsed().as_secs_f64(), jobs, threads);
    print_table(&rows, &summary["totals"]);
    let path = job
        .summary
        .clone()
        .unwrap_or_else(|| job.output.join("dynmesh-batch.json"));
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    std::fs::write(&path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))?;
    let failed = summary["totals"]["failed"].as_u64().unwrap_or(0);
    eprintln!("summary written to {}", path.display());
    if failed > 0 {
        return Err(format!(
            "{failed} of {} inputs failed (their errors are in the table and {})",
            rows.len(),
            path.display()
        ));
    }
    Ok(())
}

/// Files at once and encoder threads per file on `cores` cores for `files` files:
/// `files x threads` about `cores`, an explicit `--jobs` or `--threads` kept.
fn split_cores(cores: usize, files: usize, jobs: Option<usize>, threads: usize) -> (usize, usize) {
    let jobs = match (jobs, threads) {
        (Some(j), _) => j.max(1),
        (None, 0) => cores.min(files),
        (None, t) => (cores / t).max(1).min(files),
    };
    let threads = if threads > 0 {
        threads
    } else {
        (cores / jobs).max(1)
    };
    (jobs.max(1), threads)
}

/// The paths of a list file (or standard input for `-`): one per line, blank lines and
/// lines starting with `#` skipped.
fn read_list(list: &Path) -> Result<Vec<PathBuf>, String> {
    let named = |e: std::io::Error| format!("{}: {e}", list.display());
    let lines: Vec<String> = if list.as_os_str() == "-" {
        let stdin = std::io::stdin();
        if stdin.is_terminal() {
            return Err("--list -: standard input is a terminal, not a list of paths".into());
        }
        stdin
            .lock()
            .lines()
            .collect::<Result<_, _>>()
            .map_err(named)?
    } else {
        std::fs::read_to_string(list)
            .map_err(named)?
            .lines()
            .map(str::to_string)
            .collect()
    };
    Ok(lines
        .iter()
        .map(|l| l.trim())
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(PathBuf::from)
        .collect())
}

/// Encodes one input of the plan; the row of the summary, with the error when it failed.
fn encode_one(
    item: &BatchInput,
    job: &Job,
    codec: &CodecArgs,
    options: &dynmesh::EncodeOptions,
    threads: usize,
) -> Value {
    let t = Instant::now();
    let output = job.output.join(&item.output);
    let mut row = json!({
        "input": item.input.display().to_string(),
        "output": output.display().to_string(),
        "input_bytes": item.bytes,
    });
    let work = || -> Result<(), String> {
        let args = InputArgs {
            input: item.input.clone(),
            mesh: job.mesh.clone(),
            gltf: job.gltf.clone(),
        };
        let mut options = options.clone();
        if let Some(order) = input::input_order(&args, &codec.tools) {
            options.order = order;
        }
        let (seq, _) = input::load_full_threads(&args, threads)?;
        let (v, f) = (seq.vertex_count(), seq.frame_count());
        let raw = raw_bytes(&seq);
        let (bytes, stats) = crate::ratecontrol::encode(&seq, &options, codec)?;
        let (_, d) = decoded_distortion(seq, &bytes, &stats, threads)?;
        if let Some(dir) = output.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        std::fs::write(&output, &bytes).map_err(|e| format!("{}: {e}", output.display()))?;
        let n = bytes.len();
        let fields = json!({
            "vertices": v,
            "frames": f,
            "raw_bytes": raw,
            "dmc_bytes": n,
            "ratio": raw as f64 / n as f64,
            "input_ratio": item.bytes as f64 / n as f64,
            "bpvf": dynmesh::bpvf(n, v, f),
            "max_error": d.max_error,
            "error_bound": stats.error_bound,
            "step": stats.step,
        });
        if let (Value::Object(r), Value::Object(m)) = (&mut row, fields) {
            r.extend(m);
        }
        Ok(())
    };
    // a panic (none should be reachable) fails this input, not the others
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work))
        .unwrap_or_else(|_| Err("internal error (please report)".into()));
    row["seconds"] = json!(t.elapsed().as_secs_f64());
    match result {
        Ok(()) => row["status"] = json!("ok"),
        Err(e) => {
            let mut e = e.replace('\n', " ");
            if is_python_only(&item.input) {
                e += "; a folder of them: python -m dynmesh batch SRC -o OUTDIR";
            }
            // the message names the input already when a reader gave it
            let named = e.contains(&*item.input.to_string_lossy());
            row["status"] = json!("failed");
            row["error"] = json!(if named {
                e
            } else {
                format!("{}: {e}", item.input.display())
            });
        }
    }
    row
}

/// Alembic and USD caches, which only the Python package reads.
fn is_python_only(p: &Path) -> bool {
    let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
    ["abc", "usd", "usda", "usdc", "usdz"]
        .iter()
        .any(|x| ext.eq_ignore_ascii_case(x))
}

/// `[ 3/12] 40% of 1.2 MiB, 0:04 left: INPUT -> OUTPUT 14.2x` (or its error).
fn progress_line(
    row: &Value,
    item: &BatchInput,
    progress: &Mutex<(usize, u64)>,
    files: usize,
    total: u64,
    start: Instant,
) -> String {
    let (done, bytes) = match progress.lock() {
        Ok(mut p) => {
            p.0 += 1;
            p.1 += item.bytes;
            *p
        }
        Err(_) => (0, 0),
    };
    let frac = if total > 0 {
        bytes as f64 / total as f64
    } else {
        done as f64 / files as f64
    };
    let elapsed = start.elapsed().as_secs_f64();
    let left = if frac > 0.0 {
        elapsed * (1.0 - frac) / frac
    } else {
        0.0
    };
    let what = match row["status"].as_str() {
        Some("ok") => format!(
            "{} -> {} {:.1}x",
            item.input.display(),
            row["output"].as_str().unwrap_or(""),
            row["ratio"].as_f64().unwrap_or(0.0)
        ),
        _ => format!("FAILED {}", row["error"].as_str().unwrap_or("")),
    };
    let w = files.to_string().len();
    format!(
        "[{done:>w$}/{files}] {:>3.0}% of {}, {} left: {what}",
        frac * 100.0,
        human(total),
        clock(left)
    )
}

fn clock(seconds: f64) -> String {
    let s = seconds.round() as u64;
    if s >= 3600 {
        format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
    } else {
        format!("{}:{:02}", s / 60, s % 60)
    }
}

/// Bytes as B, KiB, MiB or GiB.
fn human(bytes: u64) -> String {
    let b = bytes as f64;
    if b < 1024.0 {
        format!("{bytes} B")
    } else if b < 1024.0 * 1024.0 {
        format!("{:.1} KiB", b / 1024.0)
    } else if b < 1024.0 * 1024.0 * 1024.0 {
        format!("{:.1} MiB", b / (1024.0 * 1024.0))
    } else {
        format!("{:.2} GiB", b / (1024.0 * 1024.0 * 1024.0))
    }
}

/// The JSON summary: settings, a row per input (in walk order), totals.
fn summarise(rows: &[Value], seconds: f64, jobs: usize, threads: usize) -> Value {
    let sum = |k: &str| -> u64 {
        rows.iter()
            .filter(|r| r["status"] == "ok")
            .map(|r| r[k].as_u64().unwrap_or(0))
            .sum()
    };
    let ok = rows.iter().filter(|r| r["status"] == "ok").count();
    let (input, raw, dmc) = (sum("input_bytes"), sum("raw_bytes"), sum("dmc_bytes"));
    let ratio = |a: u64| if dmc > 0 { a as f64 / dmc as f64 } else { 0.0 };
    json!({
        "jobs": jobs,
        "threads_per_job": threads,
        "files": rows,
        "totals": {
            "inputs": rows.len(),
            "ok": ok,
            "failed": rows.len() - ok,
            "input_bytes": input,
            "raw_bytes": raw,
            "dmc_bytes": dmc,
            "ratio": ratio(raw),
            "input_ratio": ratio(input),
            "seconds": seconds,
        },
    })
}

/// `text`, or its last `width - 1` characters after an ellipsis when it is longer.
fn fit(text: &str, width: usize) -> String {
    let n = text.chars().count();
    if n <= width {
        return text.to_string();
    }
    let tail: String = text.chars().skip(n + 1 - width).collect();
    format!("…{tail}")
}

fn print_table(rows: &[Value], totals: &Value) {
    let width = rows
        .iter()
        .map(|r| r["input"].as_str().map_or(0, |s| s.chars().count()))
        .max()
        .unwrap_or(5)
        .clamp(5, 60);
    outln!(
        "{:<width$} {:>7} {:>8} {:>10} {:>10} {:>10} {:>7} {:>7} {:>10} {:>10} {:>7}  status",
        "input",
        "frames",
        "vertices",
        "input",
        "raw",
        "dmc",
        "ratio",
        "bpvf",
        "max error",
        "bound",
        "seconds"
    );
    for r in rows {
        let input = fit(r["input"].as_str().unwrap_or(""), width);
        let secs = r["seconds"].as_f64().unwrap_or(0.0);
        if r["status"] == "ok" {
            let g = |k: &str| r[k].as_f64().unwrap_or(0.0);
            let b = |k: &str| human(r[k].as_u64().unwrap_or(0));
            outln!(
                "{input:<width$} {:>7} {:>8} {:>10} {:>10} {:>10} {:>6.1}x {:>7.3} {:>10.3e} {:>10.3e} {secs:>7.2}  ok",
                r["frames"].as_u64().unwrap_or(0),
                r["vertices"].as_u64().unwrap_or(0),
                b("input_bytes"),
                b("raw_bytes"),
                b("dmc_bytes"),
                g("ratio"),
                g("bpvf"),
                g("max_error"),
                g("error_bound"),
            );
        } else {
            outln!(
                "{input:<width$} {:>87} {secs:>7.2}  failed: {}",
                "",
                r["error"].as_str().unwrap_or("")
            );
        }
    }
    let b = |k: &str| human(totals[k].as_u64().unwrap_or(0));
    outln!(
        "{:<width$} {:>7} {:>8} {:>10} {:>10} {:>10} {:>6.1}x {:>7} {:>10} {:>10} {:>7.2}  {} ok, {} failed",
        "total",
        "",
        "",
        b("input_bytes"),
        b("raw_bytes"),
        b("dmc_bytes"),
        totals["ratio"].as_f64().unwrap_or(0.0),
        "",
        "",
        "",
        totals["seconds"].as_f64().unwrap_or(0.0),
        totals["ok"],
        totals["failed"]
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_times_threads_is_about_the_cores() {
        assert_eq!(split_cores(8, 100, None, 0), (8, 1));
        assert_eq!(split_cores(8, 2, None, 0), (2, 4));
        assert_eq!(split_cores(8, 100, None, 2), (4, 2));
        assert_eq!(split_cores(8, 100, Some(3), 0), (3, 2));
        assert_eq!(split_cores(2, 1, None, 0), (1, 2));
        assert_eq!(split_cores(1, 5, None, 4), (1, 4));
    }

    #[test]
    fn sizes_and_clock() {
        assert_eq!(human(512), "512 B");
        assert_eq!(human(1536), "1.5 KiB");
        assert_eq!(clock(75.4), "1:15");
        assert_eq!(clock(3725.0), "1:02:05");
        assert_eq!(fit("abc", 5), "abc");
        assert_eq!(fit("/data/shots/walk.pc2", 10), "…/walk.pc2");
    }
}
