//! `dynmesh-bench`: the speed benchmark of issue 9. It prints figures; nothing here is
//! asserted on time.
//!
//! ```sh
//! cargo run --release -p dynmesh-bench                 # every section
//! cargo run --release -p dynmesh-bench -- --only decode --reps 9
//! ```
//!
//! Sections (`--only NAME`, repeatable):
//! - `decode`: in-memory decoding of the chicken (and the other per-frame shared
//!   sequences with `--all`) with the default, fast and paper profiles, side by side
//!   with meshoptimizer + zstd on the same quantisation grid (ship-grade, as gltfpack
//!   codes meshes, and the earlier int32-delta configuration; `peer.rs`); medians of
//!   `--reps` runs.
//! - `encode`: encoding with one fixed predictor and with `auto`, and with `mvavg` and
//!   the encoder's searches off (the fastest settings).
//! - `scaling`: decode and encode throughput of synthetic grids from 1 thousand to 1
//!   million vertices per frame (traversal and connectivity decoding included).
//! - `memory`: peak resident memory of the streaming decoder fed from a file, in a child
//!   process, on the chicken and on the largest shared sequence.
//!
//! `--cpu-time` times the decode table's one-thread columns on the thread's CPU clock
//! (Unix), which other work on a shared machine disturbs far less than the wall clock.
//!
//! `dynmesh-bench --decode FILE.dmc` decodes one file nine times and prints the median.
//!
//! Throughput is in vertex-frames per second (vertices × frames / seconds), one thread.

mod memory;
mod peer;
mod synthetic;

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

use dynmesh::{
    DecodeOptions, Decoder, EncodeOptions, Encoder, Predictor, PredictorChoice, Profile, Sequence,
};

struct Args {
    data: PathBuf,
    reps: usize,
    /// One-thread timings of the decode table on the thread's CPU clock.
    cpu_time: bool,
    only: Vec<String>,
    all: bool,
    max_vertices: usize,
}

const SECTIONS: [&str; 5] = ["decode", "encode", "threads", "scaling", "memory"];

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        data: PathBuf::from("../shared/datasets"),
        reps: 7,
        cpu_time: false,
        only: Vec::new(),
        all: false,
        max_vertices: 1 << 20,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--data" => a.data = PathBuf::from(value("--data")?),
            "--reps" => {
                a.reps = value("--reps")?
                    .parse()
                    .map_err(|_| "--reps needs a positive integer")?;
                if a.reps == 0 {
                    return Err("--reps needs a positive integer".into());
                }
            }
            "--only" => {
                let s = value("--only")?;
                if !SECTIONS.contains(&s.as_str()) {
                    return Err(format!("unknown section {s}; one of {SECTIONS:?}"));
                }
                a.only.push(s);
            }
            "--all" => a.all = true,
            "--cpu-time" => a.cpu_time = true,
            "--max-vertices" => {
                a.max_vertices = value("--max-vertices")?
                    .parse()
                    .map_err(|_| "--max-vertices needs an integer")?
            }
            "--child-stream-decode" => {
                // internal: the memory section's child process
                let path = value("--child-stream-decode")?;
                memory::child_stream_decode(Path::new(&path))?;
                std::process::exit(0);
            }
            "--decode" => {
                // decode one file and say how fast
                let path = PathBuf::from(value("--decode")?);
                let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
                let dec =
                    Decoder::new(&bytes, &DecodeOptions::default()).map_err(|e| e.to_string())?;
                let vf =
                    (dec.header().vertex_count as usize * dec.header().frame_count as usize) as f64;
                let reps = 9;
                let t = median_secs(reps, || {
                    black_box(decode_all(&bytes).ok());
                });
                println!(
                    "{}: {:.1} M vertex-frames/s (median of {reps})",
                    path.display(),
                    mvf(vf, t)
                );
                std::process::exit(0);
            }
            "--child-baseline" => {
                memory::child_baseline()?;
                std::process::exit(0);
            }
            "-h" | "--help" => {
                println!(
                    "dynmesh-bench [--data DIR] [--reps N] [--only {}]... [--all] [--cpu-time] [--max-vertices N]",
                    SECTIONS.join("|")
                );
                std::process::exit(0);
            }
            _ => return Err(format!("unknown argument {arg}; see --help")),
        }
    }
    Ok(a)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("dynmesh-bench: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let args = parse_args()?;
    let on = |s: &str| args.only.is_empty() || args.only.iter().any(|o| o == s);
    if (on("decode") || on("encode") || on("threads") || on("memory")) && !args.data.is_dir() {
        return Err(format!(
            "{} is not a directory: pass --data DIR (the shared datasets) or --only scaling",
            args.data.display()
        ));
    }
    println!(
        "# dynmesh-bench: one thread, medians of {} runs (encode: of {})",
        args.reps,
        encode_reps(args.reps)
    );
    if on("decode") {
        decode_section(&args)?;
    }
    if on("encode") {
        encode_section(&args)?;
    }
    if on("threads") {
        threads_section(&args)?;
    }
    if on("scaling") {
        scaling_section(&args)?;
    }
    if on("memory") {
        memory::section(&args.data)?;
    }
    Ok(())
}

/// One and two threads side by side (the default encoder and its key frames; each
/// repetition runs one thread, then two): `decode` (whole sequence in memory) and
/// `encode`, in M vertex-frames/s, and the ratio. The outputs are checked to be the same
/// bit for bit.
fn threads_section(args: &Args) -> Result<(), String> {
    println!();
    println!("## threads: the default and fast profiles (key frames at most 5 s apart, spread evenly), medians of {} runs, 1 and 2 threads interleaved", args.reps);
    println!();
    println!(
        "M vertex-frames/s, wall clock. decode: `decode_into` one reused buffer (as the one-thread \
         decode table and the peers decode); capacity: two one-thread such decodes at once \
         against one alone (what the machine gives two threads at that time: 2 on two idle \
         cores); of capacity: the 2-thread ratio over it; busy: the process's CPU time in the \
         2-thread decode over twice its wall clock (1: neither thread ever waits for the \
         other; the scheduling's share of the ratio, steadier than the ratio on a shared \
         host); work: that CPU time over the 1-thread decode's (above 1: what the second \
         thread costs in work, contention for the core included); `decode()`: a new \
         `Sequence` each time (its fresh pages first written by the decoding threads); \
         encode: the whole `encode` in memory, its capacity two one-thread encodes at once \
         against one alone.\n"
    );
    println!("| sequence | profile | V | F | segments | decode 1 | decode 2 | ratio | capacity | of capacity | busy | work | `decode()` 1 | `decode()` 2 | ratio | encode 1 | encode 2 | ratio | encode capacity | of capacity |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let sequences = [
        "chicken_crossing",
        "cow_elastic_cowheavy",
        "dance_briceno",
        "dembones_bone_alembic",
    ];
    for (name, profile) in sequences
        .iter()
        .flat_map(|n| [(*n, Profile::Default), (*n, Profile::Fast)])
    {
        let seq = load(&args.data, name)?;
        let vf = (seq.vertex_count() * seq.frame_count()) as f64;
        let with = |threads| EncodeOptions {
            threads,
            ..EncodeOptions::from_profile(profile)
        };
        let (bytes, stats) = dynmesh::Encoder::new(&with(1))
            .encode(&seq)
            .map_err(|e| e.to_string())?;
        let two = dynmesh::encode(&seq, &with(2)).map_err(|e| e.to_string())?;
        if two != bytes {
            return Err(format!("{name}: two encoder threads wrote another stream"));
        }
        let dec = |threads| DecodeOptions {
            threads,
            ..DecodeOptions::default()
        };
        let a = dynmesh::decode(&bytes, &dec(1)).map_err(|e| e.to_string())?;
        let b = dynmesh::decode(&bytes, &dec(2)).map_err(|e| e.to_string())?;
        if a != b {
            return Err(format!("{name}: two decoder threads decoded other frames"));
        }
        let (mut d, mut w, mut e) = (
            [Vec::new(), Vec::new()],
            [Vec::new(), Vec::new()],
            [Vec::new(), Vec::new()],
        );
        let mut pair = Vec::new();
        // the reused buffers: one per thread count, and one per decode of the pair
        let mut out: [Vec<f32>; 2] = Default::default();
        let mut outs: [Vec<f32>; 2] = Default::default();
        for o in out.iter_mut().chain(outs.iter_mut()) {
            dynmesh::decode_into(&bytes, &dec(1), o).map_err(|e| e.to_string())?;
        }
        // the process's CPU time of each decode, for the busy and work columns
        let mut cpu: [Vec<f64>; 2] = Default::default();
        for _ in 0..args.reps {
            for (t, threads) in [1, 2].into_iter().enumerate() {
                let c = process_cpu_secs();
                d[t].push(median_secs(1, || {
                    black_box(dynmesh::decode_into(&bytes, &dec(threads), &mut out[t]).ok());
                }));
                cpu[t].push(process_cpu_secs() - c);
            }
            // two independent one-thread decodes at once
            pair.push(median_secs(1, || {
                std::thread::scope(|s| {
                    for o in outs.iter_mut() {
                        s.spawn(|| black_box(dynmesh::decode_into(&bytes, &dec(1), o).ok()));
                    }
                });
            }));
            for (t, threads) in [1, 2].into_iter().enumerate() {
                w[t].push(median_secs(1, || {
                    black_box(dynmesh::decode(&bytes, &dec(threads)).ok());
                }));
            }
        }
        let mut encode_pair = Vec::new();
        for _ in 0..encode_reps(args.reps) {
            for (t, threads) in [1, 2].into_iter().enumerate() {
                e[t].push(median_secs(1, || {
                    black_box(dynmesh::encode(&seq, &with(threads)).ok());
                }));
            }
            // two independent one-thread encodes at once
            encode_pair.push(median_secs(1, || {
                std::thread::scope(|s| {
                    for _ in 0..2 {
                        s.spawn(|| black_box(dynmesh::encode(&seq, &with(1)).ok()));
                    }
                });
            }));
        }
        let med = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        // busy: the two threads' CPU time over twice the wall clock (1: neither ever
        // waits); work: the CPU time of two threads over one's
        let busy = med(d[1]
            .iter()
            .zip(&cpu[1])
            .map(|(w, c)| c / (2.0 * w))
            .collect());
        let work = med(cpu[1].iter().zip(&cpu[0]).map(|(b, a)| b / a).collect());
        let [d1, d2] = d.map(med);
        let [w1, w2] = w.map(med);
        let [e1, e2] = e.map(med);
        let capacity = 2.0 * d1 / med(pair);
        let encode_capacity = 2.0 * e1 / med(encode_pair);
        // the segments' lengths
        let (f, k) = (seq.frame_count(), stats.keyframe_interval as usize);
        let lengths: Vec<String> = match k {
            0 => vec![f.to_string()],
            k => (0..f)
                .step_by(k)
                .map(|s| (f - s).min(k).to_string())
                .collect(),
        };
        println!(
            "| {name} | {profile} | {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            seq.vertex_count(),
            f,
            lengths.join(" + "),
            mvf(vf, d1),
            mvf(vf, d2),
            d1 / d2,
            capacity,
            d1 / d2 / capacity,
            busy,
            work,
            mvf(vf, w1),
            mvf(vf, w2),
            w1 / w2,
            mvf(vf, e1),
            mvf(vf, e2),
            e1 / e2,
            encode_capacity,
            e1 / e2 / encode_capacity
        );
    }
    Ok(())
}

fn encode_reps(reps: usize) -> usize {
    reps.div_ceil(2).max(1)
}

/// The median wall-clock seconds of `reps` calls of `f`.
pub fn median_secs(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// The CPU time of the whole process so far, every thread's (Unix only; 0 elsewhere).
fn process_cpu_secs() -> f64 {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid timespec to write; the clock id is a constant.
        unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    }
    #[cfg(not(unix))]
    0.0
}

/// Seconds of one call of `f`: on the calling thread's CPU clock when `cpu` (time the
/// thread spent running, not waiting for a core other work holds; Unix only, wall
/// clock elsewhere), else on the wall clock.
fn secs(cpu: bool, f: impl FnOnce()) -> f64 {
    #[cfg(unix)]
    if cpu {
        let clock = || {
            let mut ts = libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            };
            // SAFETY: `ts` is a valid timespec to write; the clock id is a constant.
            unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
            ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
        };
        let s = clock();
        f();
        return clock() - s;
    }
    let _ = cpu;
    let s = Instant::now();
    f();
    s.elapsed().as_secs_f64()
}

/// Reads a shared sequence: `DIR/NAME` (a PC2 with its mesh, a glTF file or a frame
/// directory), or its frames in `DIR/NAME/original/`.
pub fn load(data: &Path, name: &str) -> Result<Sequence, String> {
    let mut path = data.join(name);
    let original = path.join("original");
    if path.is_dir() && original.is_dir() && !path.join(format!("{name}.pc2")).exists() {
        path = original;
    }
    dynmesh_io::read_sequence(&path, &dynmesh_io::ReadOptions::default())
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Decodes every frame of `bytes` into one reused buffer; returns the frame count.
pub fn decode_all(bytes: &[u8]) -> Result<usize, String> {
    let mut dec = Decoder::new(bytes, &DecodeOptions::default()).map_err(|e| e.to_string())?;
    let mut frame = vec![0.0f32; dec.frame_len()];
    let mut n = 0;
    while dec.next_frame_into(&mut frame).map_err(|e| e.to_string())? {
        black_box(&frame);
        n += 1;
    }
    Ok(n)
}

/// The decode table's "paper setting": the paper profile (its residual coding,
/// first-frame predictor and auto candidates, nearest-index rounding).
fn paper_options() -> EncodeOptions {
    EncodeOptions::paper()
}

fn mvf(vf: f64, secs: f64) -> f64 {
    vf / secs / 1e6
}

const DECODE_SEQUENCES: [&str; 6] = [
    "chicken_crossing",
    "cow_elastic_cowheavy",
    "dance_briceno",
    "horse_gallop_sumner",
    "houdini_vellum_ssdr",
    "dembones_bone_alembic",
];

fn decode_section(args: &Args) -> Result<(), String> {
    println!(
        "\n## decode (M vertex-frames/s{}; bytes of the frames, connectivity excluded)\n",
        if args.cpu_time {
            ", one thread's CPU time except the 2-thread column"
        } else {
            ""
        }
    );
    println!(
        "meshopt+zstd ship-grade: vertex-cache and fetch order, 16-bit positions in 8 bytes, \
         16-bit frame deltas, vertex codec v1, zstd -19 (index buffer decoded too); \
         16-bit output: the same without the conversion to `f32` (what a \
         `KHR_mesh_quantization` renderer uploads); int32 deltas: the earlier peer. All on \
         the default's grid; the others output `f32` frames. Fast setup: its `Decoder::new` \
         (connectivity and traversal) alone; frames alone: the whole decode less that.\n"
    );
    println!("| sequence | V × F | dynmesh default | dynmesh fast | meshopt+zstd ship-grade | default / ship-grade | fast / ship-grade | fast setup, ms | fast frames alone / ship-grade | ship-grade, 16-bit output | meshopt+zstd (int32 deltas) | dynmesh paper setting | default, `decode()` on 2 threads | default bpvf | fast bpvf | ship-grade bpvf | int32 deltas bpvf | paper setting bpvf |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let names: &[&str] = if args.all {
        &DECODE_SEQUENCES
    } else {
        &DECODE_SEQUENCES[..1]
    };
    for name in names {
        let seq = load(&args.data, name)?;
        let vf = (seq.vertex_count() * seq.frame_count()) as f64;
        let (default_bytes, stats) = Encoder::new(&EncodeOptions::default())
            .encode(&seq)
            .map_err(|e| e.to_string())?;
        let (paper_bytes, paper_stats) = Encoder::new(&paper_options())
            .encode(&seq)
            .map_err(|e| e.to_string())?;
        let (lo, _) = seq.bounding_box();
        let ship = peer::MeshoptShip::encode(&seq, lo.map(f64::from), stats.step)
            .map_err(|e| format!("{name}: {e}"))?;
        let peer = peer::MeshoptZstd::encode(&seq, lo.map(f64::from), stats.step)?;
        let (fast_bytes, fast_stats) = Encoder::new(&EncodeOptions::fast())
            .encode(&seq)
            .map_err(|e| e.to_string())?;
        let mut out = Vec::new();
        // interleave the codecs run by run, so that machine load hits them alike
        let mut times: [Vec<f64>; 8] = Default::default();
        let pipelined = DecodeOptions {
            threads: 2,
            ..DecodeOptions::default()
        };
        for _ in 0..args.reps {
            times[0].push(secs(args.cpu_time, || {
                black_box(decode_all(&default_bytes).ok());
            }));
            times[1].push(secs(args.cpu_time, || {
                black_box(ship.decode(&mut out, |i, f| {
                    black_box((i, f));
                }))
                .ok();
            }));
            times[6].push(secs(args.cpu_time, || {
                black_box(ship.decode_quantised(|i, f| {
                    black_box((i, f));
                }))
                .ok();
            }));
            times[2].push(secs(args.cpu_time, || {
                black_box(peer.decode(&mut out, |f| {
                    black_box(f);
                }))
                .ok();
            }));
            times[3].push(secs(args.cpu_time, || {
                black_box(decode_all(&paper_bytes).ok());
            }));
            // two threads: on the wall clock whatever the option
            times[4].push(median_secs(1, || {
                black_box(dynmesh::decode(&default_bytes, &pipelined).ok());
            }));
            times[5].push(secs(args.cpu_time, || {
                black_box(decode_all(&fast_bytes).ok());
            }));
            // the fast decode's setup alone (connectivity and traversal)
            times[7].push(secs(args.cpu_time, || {
                black_box(Decoder::new(&fast_bytes, &DecodeOptions::default()).ok());
            }));
        }
        let med = |t: &mut Vec<f64>| {
            t.sort_by(f64::total_cmp);
            t[t.len() / 2]
        };
        let [d, s, m, p, t2, f, sq, setup] = times.each_mut().map(med);
        let bpvf = |bytes: usize| bytes as f64 * 8.0 / vf;
        println!(
            "| {name} | {} × {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
            seq.vertex_count(),
            seq.frame_count(),
            mvf(vf, d),
            mvf(vf, f),
            mvf(vf, s),
            s / d,
            s / f,
            setup * 1e3,
            s / (f - setup),
            mvf(vf, sq),
            mvf(vf, m),
            mvf(vf, p),
            mvf(vf, t2),
            bpvf(stats.bytes_frames),
            bpvf(fast_stats.bytes_frames),
            bpvf(ship.len()),
            bpvf(peer.len()),
            bpvf(paper_stats.bytes_frames),
        );
    }
    Ok(())
}

fn encode_section(args: &Args) -> Result<(), String> {
    let reps = encode_reps(args.reps);
    println!("\n## encode (M vertex-frames/s)\n");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "| sequence | mvavg | angle | elp | auto (the default: mvavg, mvavg2, mvrot-fast), 1 thread | auto, {} threads | mvavg, fastest (`--no-rdo --residual-coding rans --reference-window 1`) |",
        cores.min(2)
    );
    println!("|---|---|---|---|---|---|---|");
    let seq = load(&args.data, "chicken_crossing")?;
    let vf = (seq.vertex_count() * seq.frame_count()) as f64;
    let mut cells = Vec::new();
    // the last: the encoder's searches off (no rate-distortion optimisation, no
    // long-term references)
    let fastest = EncodeOptions {
        rdo: false,
        reference_window: 1,
        ..EncodeOptions::default()
    };
    let auto = EncodeOptions::default().predictor;
    let mvavg = PredictorChoice::Fixed(Predictor::Mvavg);
    for (choice, threads, searches) in [
        (mvavg.clone(), 1, true),
        (PredictorChoice::Fixed(Predictor::Angle), 1, true),
        (PredictorChoice::Fixed(Predictor::Elp), 1, true),
        (auto.clone(), 1, true),
        (auto, 0, true),
        (mvavg, 1, false),
    ] {
        let base = if searches {
            EncodeOptions::default()
        } else {
            fastest.clone()
        };
        let opts = EncodeOptions {
            predictor: choice,
            threads,
            ..base
        };
        let t = median_secs(reps, || {
            black_box(dynmesh::encode(&seq, &opts).ok());
        });
        cells.push(format!("{:.1}", mvf(vf, t)));
    }
    println!("| chicken_crossing | {} |", cells.join(" | "));
    Ok(())
}

fn scaling_section(args: &Args) -> Result<(), String> {
    println!("\n## scaling: synthetic wave grids (M vertex-frames/s)\n");
    println!(
        "Default settings, then a fixed `mvavg` on one thread (the default's frames are \
         auto's choice: `mvrot-fast` frames decode about half as fast as `mvavg` ones).\n"
    );
    println!("| V | F | decode, whole | decode, frames only | Decoder::new (ms) | of which the traversal (ms) | encode | frames by `mvrot-fast` | `mvavg`: decode, frames only | `mvavg`: encode, 1 thread |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    // grids of 32², 45², 64², 91², ...: a factor of 2 in vertices per step, with points
    // on both sides of the encoder's small-frame threshold (2048 vertices)
    for k in 0.. {
        let n = (32.0 * 2f64.powf(f64::from(k) / 2.0)).round() as usize;
        if n * n > args.max_vertices.max(1024) {
            break;
        }
        let v = n * n;
        // about 2 million vertex-frames per point, at least 8 frames
        let frames = (2_000_000 / v).clamp(8, 400);
        let seq = synthetic::wave_grid(n, frames)?;
        let vf = (v * frames) as f64;
        let mut row = Vec::new();
        for (opts, whole) in [
            (EncodeOptions::default(), true),
            (
                EncodeOptions {
                    predictor: PredictorChoice::Fixed(Predictor::Mvavg),
                    threads: 1,
                    ..EncodeOptions::default()
                },
                false,
            ),
        ] {
            let mut coded = None;
            let te = median_secs(encode_reps(args.reps).min(3), || {
                coded = dynmesh::Encoder::new(&opts).encode(&seq).ok();
            });
            let Some((bytes, stats)) = coded else {
                return Err(format!("encoding the {n} × {n} grid failed"));
            };
            let td = median_secs(args.reps, || {
                black_box(decode_all(&bytes).ok());
            });
            let tn = median_secs(args.reps, || {
                black_box(Decoder::new(&bytes, &DecodeOptions::default()).ok());
            });
            if whole {
                let tt = median_secs(args.reps, || {
                    black_box(dynmesh::Traversal::new(seq.connectivity(), v));
                });
                let rot = stats
                    .predictor_counts
                    .iter()
                    .filter(|(p, _)| *p == Predictor::MvrotFast)
                    .map(|c| c.1)
                    .sum::<usize>();
                row.extend([
                    format!("{:.1}", mvf(vf, td)),
                    format!("{:.1}", mvf(vf, td - tn)),
                    format!("{:.2}", tn * 1e3),
                    format!("{:.2}", tt * 1e3),
                    format!("{:.1}", mvf(vf, te)),
                    format!("{rot}"),
                ]);
            } else {
                row.extend([
                    format!("{:.1}", mvf(vf, td - tn)),
                    format!("{:.1}", mvf(vf, te)),
                ]);
            }
        }
        println!("| {v} | {frames} | {} |", row.join(" | "));
    }
    Ok(())
}
