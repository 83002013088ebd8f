//! `dynmesh`: inspect, convert, compress and evaluate animated meshes.
//!
//! Every failure ends with a one-line error on stderr and a non-zero exit code.

/// `println!` that ends the program quietly when standard output is closed (as `cat`
/// does: `dynmesh info x.dmc | head`), and with an error for any other write failure.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::write_stdout(format_args!($($arg)*))
    };
}

mod batch;
mod commands;
mod demo;
mod input;
mod progress;
mod ratecontrol;
mod sweep;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

/// Compression of animated triangle meshes (connectivity-guided predictive coding).
#[derive(Parser, Debug)]
#[command(name = "dynmesh", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Counts, bounding box and topology of an input; for a .dmc file also its sections.
    Info {
        #[command(flatten)]
        input: InputArgs,
        /// Print machine-readable JSON.
        #[arg(long)]
        json: bool,
    },
    /// Convert between formats (OBJ/OFF/PLY frame directories, PC2, MDD, glTF, .dmc lossless).
    Convert {
        #[command(flatten)]
        input: InputArgs,
        /// The output path: a .pc2, .mdd, .glb, .gltf or .dmc file, or a directory for frames.
        output: PathBuf,
        #[command(flatten)]
        format: FormatArgs,
    },
    /// Compress an input into a .dmc stream, or into a compressed glTF (.glb, .gltf);
    /// or many inputs (folder trees, a list, several paths) into a folder of streams.
    Encode {
        #[command(flatten)]
        job: batch::Job,
        #[command(flatten)]
        codec: CodecArgs,
    },
    /// Decompress a .dmc stream, or the streams of a compressed glTF, into frames.
    Decode {
        /// The .dmc file, or a compressed .glb/.gltf.
        input: PathBuf,
        /// Where to write: a .pc2, .mdd, .glb or .gltf file (geometry only), or a directory for frames.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        format: FormatArgs,
        /// Decode only these frames: A..B (frames A to B-1, from 0), A.. or ..B; the
        /// decoder seeks to the key frame at or before A.
        #[arg(long)]
        frames: Option<String>,
        /// Threads: segments (between key frames) decode in parallel; 0 (the default)
        /// uses every core. The output is the same bit for bit whatever the number.
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Encode and decode in memory and report size, error and speed.
    Eval {
        #[command(flatten)]
        input: InputArgs,
        #[command(flatten)]
        codec: CodecArgs,
        /// Print machine-readable JSON.
        #[arg(long)]
        json: bool,
    },
    /// Rate-distortion sweep over predictors and precisions: CSV, JSON and an SVG plot.
    Sweep(sweep::SweepArgs),
    /// Compress the clips of the embedded glTF Fox at a few precisions and print a table.
    Demo {
        /// Where to write the decoded Survey clip (12 bits): .glb/.gltf (with UVs and
        /// material), or any output format. Default: dynmesh-demo-fox.glb in the temp dir.
        #[arg(long)]
        write: Option<PathBuf>,
    },
}

/// Where the animated mesh comes from.
#[derive(Args, Clone, Debug)]
pub struct InputArgs {
    /// A directory of OBJ/OFF/PLY frames, a folder holding NAME.pc2 + NAME.obj, a .pc2,
    /// an .mdd, a .gltf/.glb, a single mesh file, or a .dmc stream.
    pub input: PathBuf,
    /// The mesh giving the faces of a .pc2 or .mdd point cache (default: NAME.obj beside it);
    /// for glTF the mesh to bake, NAME|INDEX[:PRIMITIVE] (default: all meshes of the scene).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    #[command(flatten)]
    pub gltf: GltfArgs,
}

/// How a glTF input is baked.
#[derive(Args, Clone, Debug)]
pub struct GltfArgs {
    /// glTF: the animation clip to bake, NAME or INDEX (default 0).
    #[arg(long)]
    pub clip: Option<String>,
    /// glTF: frames per second (default: the clip's key rate when its keys are uniform, else 30).
    #[arg(long, conflicts_with = "at_keys")]
    pub fps: Option<f64>,
    /// glTF: one frame at every key time of the clip.
    #[arg(long)]
    pub at_keys: bool,
}

/// The frame format of a directory output.
#[derive(Args, Debug)]
pub struct FormatArgs {
    /// Output format: obj, off, ply (binary little-endian), ply-ascii, pc2, mdd, glb, gltf.
    /// Default: from the output path (.pc2, .mdd, .glb, .gltf, .dmc; otherwise a directory of OBJ frames).
    #[arg(long)]
    pub format: Option<String>,
}

/// Codec settings.
#[derive(Args, Debug)]
pub struct CodecArgs {
    /// Quantisation: step = bounding-box diagonal / 2^N (default 12).
    #[arg(long, conflicts_with_all = ["step", "lossless"])]
    pub bits: Option<u32>,
    /// Quantisation: an absolute step; every coordinate is decoded within one step
    /// (within step/2 with --no-rdo or --residual-coding v1).
    #[arg(long, conflicts_with = "lossless")]
    pub step: Option<f64>,
    /// Store frames losslessly (raw float32).
    #[arg(long)]
    pub lossless: bool,
    /// Predictor: auto (the default: each frame tries --predictors and keeps the
    /// smallest), or one of mvrot-fast, mvavg, mvavg2, angle, elp, parallelogram,
    /// multi-parallelogram, average for every frame.
    #[arg(long, default_value = "auto")]
    pub predictor: String,
    /// The set auto chooses from per frame (comma-separated). Default: mvavg, mvavg2,
    /// mvrot-fast (the paper profile: angle, mvavg).
    #[arg(long, value_delimiter = ',')]
    pub predictors: Option<Vec<String>>,
    #[command(flatten)]
    pub tools: ToolArgs,
    /// Rate control: the smallest stream whose KG (per-frame centroid) is at most this.
    #[arg(long, conflicts_with_all = ["bits", "step", "lossless", "max_error"])]
    pub target_kg: Option<f64>,
    /// Rate control: the smallest stream decoding every coordinate within this error.
    #[arg(long, conflicts_with_all = ["bits", "step", "lossless"])]
    pub max_error: Option<f64>,
}

/// The coding tools and their settings, shared by `encode`, `eval` and `sweep`.
#[derive(Args, Debug)]
pub struct ToolArgs {
    /// Profile: default (the smallest files), paper (Stefanoski and Ostermann's own
    /// setup: auto over angle and mvavg, parallelogram key frames, order-0 residual
    /// coding, nearest-index rounding, previous frame only) or fast (decoding first: the
    /// grid coding of format 1.1, about five times the default's decoding speed in
    /// files about twice as large). The flags below override it.
    #[arg(long, default_value = "default")]
    pub profile: String,
    /// Spatial predictor of key frames: multi-parallelogram (the default), parallelogram
    /// (the paper's) or average.
    #[arg(long)]
    pub spatial: Option<String>,
    /// How much of the input's order the stream restores: full (the default for frame
    /// files and single meshes in the default and paper profiles: vertex order, face
    /// order and each face's first corner), vertices (the default for point caches,
    /// glTF and the fast profile: the vertex order
    /// only: the faces come in the codec's order; enough for a point cache applied to
    /// your own mesh) or none (the codec's own order: the decoded vertices are
    /// renumbered; not for data that relies on vertex indices).
    #[arg(long)]
    pub order: Option<String>,
    /// The same as --order none.
    #[arg(long, conflicts_with = "order")]
    pub reorder: bool,
    /// Residual coding: rans-temporal (the default: context-modelled rANS with temporal
    /// and neighbour shares) or v1 (the paper's order-0 models).
    #[arg(long)]
    pub residual_coding: Option<String>,
    /// Threads: 0 (the default) uses every core; 1 runs on one thread. Segments (between
    /// key frames) are coded in parallel, else the predictor trials of auto. The output
    /// is the same whatever the number.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Round every residual to the nearest step, so every coordinate decodes within
    /// step/2. By default the encoder weighs bits against error residual by residual
    /// (rate-distortion optimised quantisation: 0-20% smaller at equal KG error, every
    /// coordinate within one step); v1 residuals always round.
    #[arg(long)]
    pub no_rdo: bool,
    /// Long-term references: how many previous frames (of its segment) a frame may
    /// predict from. 0 (the default) lets the encoder look up to 64 frames back (at most
    /// 64 MiB of kept frames for a decoder) for repeats such as the cycles of a looping
    /// clip; 1 predicts from the previous frame only (the paper profile); 2 to 256
    /// looks that far back.
    #[arg(long)]
    pub reference_window: Option<usize>,
    /// Choose each frame's predictor by that frame's size alone. By default, on frames
    /// of fewer than 2048 vertices where auto's two smallest trials are within 5%, the
    /// encoder also codes the next frame after each and keeps the smaller pair.
    #[arg(long)]
    pub no_lookahead: bool,
    /// Key frames, where a player can start decoding (seeking, and segments decoded in
    /// parallel): every N frames, at most Ns seconds apart (at the clip's frame rate, 30
    /// fps when it has none; spread evenly over the clip), or none. Default: 5s.
    #[arg(long)]
    pub keyframe_interval: Option<String>,
    /// Leave out the seek index (SIDX): a reader then finds key frames by skipping from
    /// chunk to chunk.
    #[arg(long)]
    pub no_index: bool,
}

/// Writes one line to standard output (see [`outln`]).
pub(crate) fn write_stdout(line: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(line).and_then(|()| out.write_all(b"\n")) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("dynmesh: error: standard output: {e}");
        std::process::exit(1);
    }
}

fn main() -> ExitCode {
    // no panic is reachable from input; should one happen anyway, say it on one line
    std::panic::set_hook(Box::new(|info| {
        eprintln!("dynmesh: internal error (please report): {info}");
    }));
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info { input, json } => commands::info(&input, json),
        Command::Convert {
            input,
            output,
            format,
        } => commands::convert(&input, &output, &format),
        Command::Encode { job, codec } => batch::encode(&job, &codec),
        Command::Decode {
            input,
            output,
            format,
            frames,
            threads,
        } => commands::decode(&input, &output, &format, frames.as_deref(), threads),
        Command::Eval { input, codec, json } => commands::eval(&input, &codec, json),
        Command::Sweep(args) => sweep::run(&args),
        Command::Demo { write } => demo::run(write.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let msg = e.replace('\n', " ");
            eprintln!("dynmesh: error: {msg}");
            ExitCode::FAILURE
        }
    }
}
