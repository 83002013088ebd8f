//! `dynmesh`: inspect, convert, compress and evaluate animated meshes.
//!
//! Every failure ends with a one-line error on stderr and a non-zero exit code.

mod commands;
mod demo;
mod input;
mod progress;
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
    /// Convert between formats (OBJ/OFF/PLY frame directories, PC2, MDD, .dmc lossless).
    Convert {
        #[command(flatten)]
        input: InputArgs,
        /// The output path: a .pc2, .mdd or .dmc file, or a directory for frames.
        output: PathBuf,
        #[command(flatten)]
        format: FormatArgs,
    },
    /// Compress an input into a .dmc stream.
    Encode {
        #[command(flatten)]
        input: InputArgs,
        /// The .dmc file to write.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        codec: CodecArgs,
    },
    /// Decompress a .dmc stream into frames.
    Decode {
        /// The .dmc file.
        input: PathBuf,
        /// Where to write: a .pc2 or .mdd file, or a directory for frames.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        format: FormatArgs,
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
    /// Compress a small animation generated in code at a few precisions and print a table.
    Demo {
        /// Also write the decoded animation (12 bits) as PC2 + OBJ to this path.
        #[arg(long)]
        write: Option<PathBuf>,
    },
}

/// Where the animated mesh comes from.
#[derive(Args, Debug)]
pub struct InputArgs {
    /// A directory of OBJ/OFF/PLY frames, a folder holding NAME.pc2 + NAME.obj, a .pc2,
    /// an .mdd, a single mesh file, or a .dmc stream.
    pub input: PathBuf,
    /// The mesh giving the faces of a .pc2 or .mdd point cache (default: NAME.obj beside it).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
}

/// The frame format of a directory output.
#[derive(Args, Debug)]
pub struct FormatArgs {
    /// Output format: obj, off, ply (binary little-endian), ply-ascii, pc2, mdd.
    /// Default: from the output path (.pc2, .mdd, .dmc; otherwise a directory of OBJ frames).
    #[arg(long)]
    pub format: Option<String>,
}

/// Codec settings.
#[derive(Args, Debug)]
pub struct CodecArgs {
    /// Quantisation: step = bounding-box diagonal / 2^N (default 12).
    #[arg(long, conflicts_with_all = ["step", "lossless"])]
    pub bits: Option<u32>,
    /// Quantisation: an absolute step; every coordinate is decoded within step/2.
    #[arg(long, conflicts_with = "lossless")]
    pub step: Option<f64>,
    /// Store frames losslessly (raw float32).
    #[arg(long)]
    pub lossless: bool,
    /// Predictor: auto, angle, mvavg, elp, parallelogram or average.
    #[arg(long, default_value = "auto")]
    pub predictor: String,
    /// The set auto chooses from per frame (comma-separated).
    #[arg(long, default_value = "angle,mvavg", value_delimiter = ',')]
    pub predictors: Vec<String>,
    /// Spatial predictor of the first frame: parallelogram or average.
    #[arg(long, default_value = "parallelogram")]
    pub spatial: String,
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
        Command::Encode {
            input,
            output,
            codec,
        } => commands::encode(&input, &output, &codec),
        Command::Decode {
            input,
            output,
            format,
        } => commands::decode(&input, &output, &format),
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
