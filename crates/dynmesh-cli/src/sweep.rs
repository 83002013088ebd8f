//! `dynmesh sweep`: rate-distortion curves over a grid of predictors and precisions.
//!
//! For every (predictor, bits) pair the input is encoded and decoded in memory; the
//! size, the errors and the times go into one row. Rows can be written as CSV, printed
//! as JSON, and drawn as an SVG plot (bpvf against KG error, log scale, one curve per
//! predictor), drawn here by hand so that the tool needs no plotting library.
//!
//! **Quantisation-noise analysis** (the paper's section 4). For each row of a single
//! predictor the sweep also measures how much the quantisation noise of the decoded
//! positions inflates the prediction error: it predicts every gate vertex of frames
//! 1.. once from the *original* positions (E^p, the mean squared prediction error per
//! coordinate) and once from the *decoded* positions (E, what the encoder really
//! quantised, up to the f32 rounding of the output), and reports
//! `E^q / e_q^2 = (E - E^p) / e_q^2` with `e_q^2` the measured mean squared
//! reconstruction error per coordinate (and also against `Δ²/12`). For the linear
//! predictors the paper's model says this gain is `Σ c²` over the predictor's
//! coefficients; the mean of that over the gate vertices is reported beside it.
//!
//! The predictor formulas below are a re-implementation of `spec/README.md` section 6
//! for analysis only (the codec's own predictors are private to the library); they use
//! the public [`Traversal`] for the order, stencils and coded neighbours. Only gate
//! stencils are analysed (the seed vertices of each region use fallbacks).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use dynmesh::traversal::Stencil;
use dynmesh::Traversal;
use dynmesh::{DecodeOptions, EncodeOptions, Predictor, PredictorChoice, Quantisation, Sequence};
use serde_json::{json, Value};

use crate::input;
use crate::InputArgs;

/// The options of `dynmesh sweep`.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub input: InputArgs,
    /// Precisions: a range `6..16` (inclusive) or a list `6,8,10` (or both: `6..9,12`).
    #[arg(long, default_value = "6..16")]
    pub bits: String,
    /// Predictors to sweep: any of parallelogram, average, elp, mvavg, angle, auto.
    #[arg(
        long,
        default_value = "parallelogram,average,elp,mvavg,angle,auto",
        value_delimiter = ','
    )]
    pub predictors: Vec<String>,
    /// The set `auto` chooses from per frame (default: the profile's; the paper's is
    /// angle,mvavg).
    #[arg(long, value_delimiter = ',')]
    pub auto_set: Option<Vec<String>>,
    /// Write the rows as CSV (with a header row) to this file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Draw the rate-distortion curves as SVG into this file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The error on the plot's x axis: kg (per-frame centroid) or kg_temporal.
    #[arg(long, default_value = "kg")]
    pub kg: String,
    /// The rate on the plot's y axis: geometry (frames only) or total.
    #[arg(long, default_value = "geometry")]
    pub rate: String,
    /// The sequence name in the plot title and the CSV (default: from the input path).
    #[arg(long)]
    pub name: Option<String>,
    /// Worker threads over the grid.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Skip the quantisation-noise analysis (faster).
    #[arg(long)]
    pub no_noise: bool,
    /// Print the rows as JSON (an array) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// The coding tools of every grid point (as for `encode`).
    #[command(flatten)]
    pub tools: crate::ToolArgs,
}

/// One (predictor, bits) measurement.
#[derive(Clone, Debug)]
struct Row {
    predictor: String,
    bits: u32,
    step: f64,
    bytes: usize,
    bytes_connectivity: usize,
    bytes_frames: usize,
    bpvf: f64,
    bpvf_geometry: f64,
    kg: f64,
    kg_temporal: f64,
    max_error: f64,
    max_error_rel: f64,
    rmse_rel: f64,
    error_bound: f64,
    encode_seconds: f64,
    decode_seconds: f64,
    predictor_counts: Vec<(Predictor, usize)>,
    noise: Option<Noise>,
}

/// The section-4 measurement of one row (per coordinate, gate vertices of frames 1..).
#[derive(Clone, Copy, Debug)]
struct Noise {
    /// Mean squared prediction error from original positions (E^p).
    mse_original: f64,
    /// Mean squared prediction error from decoded positions (E).
    mse_decoded: f64,
    /// Mean squared reconstruction error per coordinate (e_q^2, measured).
    eq2: f64,
    /// Mean of the sum of squared coefficients (linear predictors), else NaN.
    theory: f64,
}

impl Noise {
    fn gain(&self) -> f64 {
        (self.mse_decoded - self.mse_original) / self.eq2
    }
}

const COLUMNS: &[&str] = &[
    "sequence",
    "predictor",
    "bits",
    "step",
    "bytes",
    "bytes_connectivity",
    "bytes_frames",
    "bpvf",
    "bpvf_geometry",
    "kg",
    "kg_temporal",
    "max_error",
    "max_error_rel",
    "rmse_rel",
    "encode_seconds",
    "decode_seconds",
    "predictor_counts",
    "noise_mse_original",
    "noise_mse_decoded",
    "noise_eq2",
    "noise_eq2_over_uniform",
    "noise_gain",
    "noise_gain_theory",
    "error_bound",
];

/// Parses `6..16`, `6,8,10` or a mix; ranges are inclusive.
pub fn parse_bits(s: &str) -> Result<Vec<u32>, String> {
    let bad = |p: &str| format!("bad --bits '{p}': expected N, A..B or a comma-separated list");
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        if let Some((a, b)) = part.split_once("..") {
            let b = b.strip_prefix('=').unwrap_or(b);
            let a: u32 = a.trim().parse().map_err(|_| bad(part))?;
            let b: u32 = b.trim().parse().map_err(|_| bad(part))?;
            if a > b {
                return Err(bad(part));
            }
            out.extend(a..=b);
        } else {
            out.push(part.parse().map_err(|_| bad(part))?);
        }
    }
    if out.is_empty() {
        return Err(bad(s));
    }
    if let Some(b) = out.iter().find(|b| !(1..=30).contains(*b)) {
        return Err(format!("--bits {b}: bits must be 1 to 30"));
    }
    Ok(out)
}

fn parse_predictor(name: &str) -> Result<Predictor, String> {
    Predictor::from_name(name.trim()).ok_or_else(|| {
        format!(
            "unknown predictor '{name}': expected {} or auto",
            crate::input::predictor_names(|_| true)
        )
    })
}

fn sequence_name(args: &SweepArgs) -> String {
    if let Some(n) = &args.name {
        return n.clone();
    }
    let p = &args.input.input;
    let stem = |p: &Path| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let s = stem(p);
    // `.../horse_gallop_sumner/original` reads better as its parent's name
    match (s.as_str(), p.parent()) {
        ("original" | "frames" | "OBJ" | "animation", Some(parent)) => stem(parent),
        _ => s,
    }
}

/// `dynmesh sweep`.
pub fn run(args: &SweepArgs) -> Result<(), String> {
    let bits = parse_bits(&args.bits)?;
    let auto_set = match &args.auto_set {
        Some(names) => Some(
            names
                .iter()
                .map(|p| parse_predictor(p))
                .collect::<Result<Vec<_>, _>>()?,
        ),
        None => None,
    };
    let mut grid: Vec<(String, EncodeOptions)> = Vec::new();
    for name in &args.predictors {
        let name = name.trim();
        let choice = match (name, &auto_set) {
            ("auto", Some(set)) => Some(PredictorChoice::Auto(set.clone())),
            ("auto", None) => None,
            (name, _) => Some(PredictorChoice::Fixed(parse_predictor(name)?)),
        };
        for &b in &bits {
            let options =
                crate::input::tool_options(&args.tools, Quantisation::Bits(b), choice.clone())?;
            grid.push((name.to_string(), options));
        }
    }
    if !matches!(args.kg.as_str(), "kg" | "kg_temporal") {
        return Err(format!("--kg must be kg or kg_temporal, not {}", args.kg));
    }
    if !matches!(args.rate.as_str(), "geometry" | "total") {
        return Err(format!(
            "--rate must be geometry or total, not {}",
            args.rate
        ));
    }
    let seq = input::load(&args.input)?;
    let name = sequence_name(args);
    let traversal = if args.no_noise {
        None
    } else {
        Some(Traversal::new(seq.connectivity(), seq.vertex_count()))
    };

    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Row, String>>>> = Mutex::new(vec![None; grid.len()]);
    let jobs = args.jobs.clamp(1, grid.len().max(1));
    let started = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((pname, options)) = grid.get(i) else {
                    break;
                };
                let r = measure(&seq, pname, options, traversal.as_ref());
                if let Ok(row) = &r {
                    eprintln!(
                        "  {:<13} {:>2} bits: {:>7.3} bpvf, kg {:.4} ({:.1} s)",
                        row.predictor,
                        row.bits,
                        row.bpvf,
                        row.kg,
                        started.elapsed().as_secs_f64()
                    );
                }
                results.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(r);
            });
        }
    });
    let rows = results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err("a job did not run".into())))
        .collect::<Result<Vec<Row>, String>>()?;

    if let Some(path) = &args.csv {
        std::fs::write(path, csv(&name, &rows)).map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        let svg = plot_svg(&name, &seq, &rows, &args.kg, &args.rate);
        std::fs::write(path, svg).map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    if args.json {
        let v: Vec<Value> = rows.iter().map(|r| row_json(&name, r)).collect();
        outln!("{}", Value::Array(v));
    } else {
        outln!(
            "{:<13} {:>4} {:>10} {:>8} {:>8} {:>9} {:>11} {:>8}",
            "predictor",
            "bits",
            "step",
            "bpvf",
            "geom",
            "kg",
            "kg_temporal",
            "E^q/e_q²"
        );
        for r in &rows {
            outln!(
                "{:<13} {:>4} {:>10.3e} {:>8.3} {:>8.3} {:>9.4} {:>11.5} {:>8}",
                r.predictor,
                r.bits,
                r.step,
                r.bpvf,
                r.bpvf_geometry,
                r.kg,
                r.kg_temporal,
                r.noise.map_or("-".into(), |n| format!("{:.2}", n.gain()))
            );
        }
    }
    Ok(())
}

fn measure(
    seq: &Sequence,
    pname: &str,
    options: &EncodeOptions,
    traversal: Option<&Traversal>,
) -> Result<Row, String> {
    let Quantisation::Bits(bits) = options.quantisation else {
        return Err("sweep runs over bits".into());
    };
    let t = Instant::now();
    let (bytes, stats) = dynmesh::Encoder::new(options)
        .encode(seq)
        .map_err(|e| format!("{pname} at {bits} bits: {e}"))?;
    let encode_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let decoded = dynmesh::decode(&bytes, &DecodeOptions::default())
        .map_err(|e| format!("{pname} at {bits} bits: decode: {e}"))?;
    let decode_seconds = t.elapsed().as_secs_f64();
    let d = dynmesh::distortion(seq, &decoded).ok_or("decoded sequence has other counts")?;
    let (v, f) = (seq.vertex_count(), seq.frame_count());
    let noise = match (&options.predictor, traversal) {
        (PredictorChoice::Fixed(p), Some(t)) if f > 1 => noise(seq, &decoded, t, *p),
        _ => None,
    };
    Ok(Row {
        predictor: pname.to_string(),
        bits,
        step: stats.step,
        bytes: stats.bytes,
        bytes_connectivity: stats.bytes_connectivity,
        bytes_frames: stats.bytes_frames,
        bpvf: dynmesh::bpvf(stats.bytes, v, f),
        bpvf_geometry: dynmesh::bpvf(stats.bytes_frames, v, f),
        kg: d.kg,
        kg_temporal: d.kg_temporal,
        max_error: d.max_error,
        max_error_rel: d.max_error_rel,
        rmse_rel: d.rmse_rel,
        error_bound: stats.error_bound,
        encode_seconds,
        decode_seconds,
        predictor_counts: stats.predictor_counts,
        noise,
    })
}

// ---- the section-4 analysis -------------------------------------------------------

fn at(x: &[f64], v: u32) -> [f64; 3] {
    let i = v as usize * 3;
    [x[i], x[i + 1], x[i + 2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn para(x: &[f64], a: u32, b: u32, c: u32) -> [f64; 3] {
    sub(add(at(x, a), at(x, b)), at(x, c))
}

fn avg(x: &[f64], l: &[u32]) -> [f64; 3] {
    let mut s = [0.0; 3];
    for &n in l {
        s = add(s, at(x, n));
    }
    scale(s, 1.0 / l.len().max(1) as f64)
}

/// `(m, x, y, z)` of spec section 6.3, or `None` when degenerate.
fn local_frame(x: &[f64], a: u32, b: u32, c: u32) -> Option<[[f64; 3]; 4]> {
    let (pa, pb) = (at(x, a), at(x, b));
    let m = scale(add(pa, pb), 0.5);
    let e = sub(pb, pa);
    let le = dot(e, e).sqrt();
    if le == 0.0 {
        return None;
    }
    let y = scale(e, 1.0 / le);
    let w = sub(at(x, c), m);
    let r = sub(w, scale(y, dot(w, y)));
    let lx = dot(r, r).sqrt();
    if lx.is_nan() || lx <= 1e-9 * le {
        return None;
    }
    let xa = scale(r, 1.0 / lx);
    let z = [
        xa[1] * y[2] - xa[2] * y[1],
        xa[2] * y[0] - xa[0] * y[2],
        xa[0] * y[1] - xa[1] * y[0],
    ];
    Some([m, xa, y, z])
}

/// The gate prediction of `v` from frames `prev` and `cur` (spec section 6).
fn predict_gate(
    p: Predictor,
    v: u32,
    (a, b, c): (u32, u32, u32),
    nb: &[u32],
    prev: &[f64],
    cur: &[f64],
) -> [f64; 3] {
    let elp = || add(sub(para(cur, a, b, c), para(prev, a, b, c)), at(prev, v));
    match p {
        Predictor::Parallelogram => para(cur, a, b, c),
        Predictor::Average => avg(cur, nb),
        Predictor::Elp => elp(),
        Predictor::Mvavg => add(sub(avg(cur, nb), avg(prev, nb)), at(prev, v)),
        Predictor::Angle => match (local_frame(prev, a, b, c), local_frame(cur, a, b, c)) {
            (Some(o), Some(n)) => {
                let d = sub(at(prev, v), o[0]);
                let (ax, ay, az) = (dot(d, o[1]), dot(d, o[2]), dot(d, o[3]));
                add(
                    n[0],
                    add(add(scale(n[1], ax), scale(n[2], ay)), scale(n[3], az)),
                )
            }
            _ => elp(),
        },
        // state-dependent, reading two frames back or a wider support: not analysed
        // (noise() skips them)
        Predictor::Mvavg2 | Predictor::MvrotFast | Predictor::MultiParallelogram => [f64::NAN; 3],
    }
}

/// The sum of squared coefficients of a linear gate predictor (NaN for angle).
fn coefficient_energy(p: Predictor, nb: usize) -> f64 {
    let n = nb.max(1) as f64;
    match p {
        Predictor::Parallelogram => 3.0,
        Predictor::Average => 1.0 / n,
        Predictor::Elp => 7.0,
        // cur neighbours 1/n, prev neighbours -1/n, prev v 1 (a vertex in both sets
        // does not occur: the lists hold other vertices than v)
        Predictor::Mvavg => 1.0 + 2.0 / n,
        Predictor::Angle
        | Predictor::Mvavg2
        | Predictor::MvrotFast
        | Predictor::MultiParallelogram => f64::NAN,
    }
}

fn noise(original: &Sequence, decoded: &Sequence, t: &Traversal, p: Predictor) -> Option<Noise> {
    if matches!(
        p,
        Predictor::Mvavg2 | Predictor::MvrotFast | Predictor::MultiParallelogram
    ) {
        return None;
    }
    let to64 = |f: &[f32]| f.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
    let (mut se_o, mut se_d, mut theory, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    let mut eq2 = 0.0f64;
    for (a, b) in original.positions().iter().zip(decoded.positions()) {
        let d = f64::from(*a) - f64::from(*b);
        eq2 += d * d;
    }
    let eq2 = eq2 / original.positions().len() as f64;
    let mut o_prev = to64(original.frame(0));
    let mut d_prev = to64(decoded.frame(0));
    for f in 1..original.frame_count() {
        let o_cur = to64(original.frame(f));
        let d_cur = to64(decoded.frame(f));
        for (i, (&v, s)) in t.order().iter().zip(t.stencils()).enumerate() {
            let Stencil::Gate { a, b, c } = *s else {
                continue;
            };
            let nb = t.coded_neighbours(i);
            let truth = at(&o_cur, v);
            let po = predict_gate(p, v, (a, b, c), nb, &o_prev, &o_cur);
            let pd = predict_gate(p, v, (a, b, c), nb, &d_prev, &d_cur);
            for k in 0..3 {
                se_o += (truth[k] - po[k]).powi(2);
                se_d += (truth[k] - pd[k]).powi(2);
            }
            theory += coefficient_energy(p, nb.len());
            n += 1;
        }
        o_prev = o_cur;
        d_prev = d_cur;
    }
    if n == 0 || eq2 <= 0.0 {
        return None;
    }
    Some(Noise {
        mse_original: se_o / (3 * n) as f64,
        mse_decoded: se_d / (3 * n) as f64,
        eq2,
        theory: theory / n as f64,
    })
}

// ---- output -----------------------------------------------------------------------

fn counts_text(c: &[(Predictor, usize)]) -> String {
    c.iter()
        .map(|(p, n)| format!("{}:{n}", p.name()))
        .collect::<Vec<_>>()
        .join(";")
}

fn fmt_opt(x: Option<f64>) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{x:.6e}"),
        _ => String::new(),
    }
}

fn csv(name: &str, rows: &[Row]) -> String {
    let mut s = COLUMNS.join(",");
    s.push('\n');
    for r in rows {
        let n = r.noise;
        let fields = [
            name.replace(',', "_"),
            r.predictor.clone(),
            r.bits.to_string(),
            format!("{:.6e}", r.step),
            r.bytes.to_string(),
            r.bytes_connectivity.to_string(),
            r.bytes_frames.to_string(),
            format!("{:.5}", r.bpvf),
            format!("{:.5}", r.bpvf_geometry),
            format!("{:.6e}", r.kg),
            format!("{:.6e}", r.kg_temporal),
            format!("{:.6e}", r.max_error),
            format!("{:.6e}", r.max_error_rel),
            format!("{:.6e}", r.rmse_rel),
            format!("{:.4}", r.encode_seconds),
            format!("{:.4}", r.decode_seconds),
            counts_text(&r.predictor_counts),
            fmt_opt(n.map(|n| n.mse_original)),
            fmt_opt(n.map(|n| n.mse_decoded)),
            fmt_opt(n.map(|n| n.eq2)),
            fmt_opt(n.map(|n| n.eq2 / (r.step * r.step / 12.0))),
            fmt_opt(n.map(|n| n.gain())),
            fmt_opt(n.map(|n| n.theory)),
            format!("{:.6e}", r.error_bound),
        ];
        s.push_str(&fields.join(","));
        s.push('\n');
    }
    s
}

fn row_json(name: &str, r: &Row) -> Value {
    let counts: serde_json::Map<String, Value> = r
        .predictor_counts
        .iter()
        .map(|(p, n)| (p.name().to_string(), json!(n)))
        .collect();
    let finite = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
    json!({
        "sequence": name,
        "predictor": r.predictor,
        "bits": r.bits,
        "step": r.step,
        "bytes": r.bytes,
        "bytes_connectivity": r.bytes_connectivity,
        "bytes_frames": r.bytes_frames,
        "bpvf": r.bpvf,
        "bpvf_geometry": r.bpvf_geometry,
        "kg": r.kg,
        "kg_temporal": r.kg_temporal,
        "max_error": r.max_error,
        "max_error_rel": r.max_error_rel,
        "rmse_rel": r.rmse_rel,
        "error_bound": r.error_bound,
        "encode_seconds": r.encode_seconds,
        "decode_seconds": r.decode_seconds,
        "predictor_counts": Value::Object(counts),
        "noise": r.noise.map(|n| json!({
            "mse_original": n.mse_original,
            "mse_decoded": n.mse_decoded,
            "eq2": n.eq2,
            "eq2_over_uniform": n.eq2 / (r.step * r.step / 12.0),
            "gain": finite(n.gain()),
            "gain_theory": finite(n.theory),
        })),
    })
}

/// Colour and marker per curve, in a fixed order.
fn style(i: usize) -> (&'static str, usize) {
    const COLOURS: [&str; 8] = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    ];
    (COLOURS[i % COLOURS.len()], i % 6)
}

fn marker(out: &mut String, kind: usize, x: f64, y: f64, colour: &str) {
    let r = 4.0;
    let _ = match kind {
        0 => writeln!(
            out,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r}" fill="{colour}"/>"#
        ),
        1 => writeln!(
            out,
            r#"<rect x="{:.1}" y="{:.1}" width="{}" height="{}" fill="{colour}"/>"#,
            x - r,
            y - r,
            2.0 * r,
            2.0 * r
        ),
        2 => writeln!(
            out,
            r#"<path d="M{x:.1},{:.1} L{:.1},{:.1} L{:.1},{:.1} Z" fill="{colour}"/>"#,
            y - r * 1.2,
            x + r * 1.1,
            y + r * 0.8,
            x - r * 1.1,
            y + r * 0.8
        ),
        3 => writeln!(
            out,
            r#"<path d="M{x:.1},{:.1} L{:.1},{y:.1} L{x:.1},{:.1} L{:.1},{y:.1} Z" fill="{colour}"/>"#,
            y - r * 1.3,
            x + r * 1.3,
            y + r * 1.3,
            x - r * 1.3
        ),
        4 => writeln!(
            out,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="{r}" fill="white" stroke="{colour}" stroke-width="2"/>"#
        ),
        _ => writeln!(
            out,
            r#"<path d="M{:.1},{:.1} L{:.1},{:.1} M{:.1},{:.1} L{:.1},{:.1}" stroke="{colour}" stroke-width="2.5"/>"#,
            x - r,
            y - r,
            x + r,
            y + r,
            x - r,
            y + r,
            x + r,
            y - r
        ),
    };
}

fn nice_step(range: f64) -> f64 {
    let raw = range / 8.0;
    let mag = 10f64.powf(raw.log10().floor());
    let n = raw / mag;
    mag * if n <= 1.0 {
        1.0
    } else if n <= 2.0 {
        2.0
    } else if n <= 5.0 {
        5.0
    } else {
        10.0
    }
}

fn plot_svg(name: &str, seq: &Sequence, rows: &[Row], kg: &str, rate: &str) -> String {
    let xval = |r: &Row| if kg == "kg" { r.kg } else { r.kg_temporal };
    let yval = |r: &Row| {
        if rate == "total" {
            r.bpvf
        } else {
            r.bpvf_geometry
        }
    };
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (xval(r), yval(r)))
        .filter(|(x, y)| *x > 0.0 && x.is_finite() && y.is_finite())
        .collect();
    let (w, h) = (860.0, 560.0);
    let (left, right, top, bottom) = (78.0, 190.0, 52.0, 62.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let xmin = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let xmax = pts.iter().map(|p| p.0).fold(0.0, f64::max);
    let ymax = pts.iter().map(|p| p.1).fold(0.0, f64::max);
    let (lx0, lx1) = if pts.is_empty() {
        (-3.0, 0.0)
    } else {
        (
            xmin.log10().floor(),
            xmax.log10().ceil().max(xmin.log10().floor() + 1.0),
        )
    };
    let ystep = nice_step(ymax.max(1.0));
    let ytop = (ymax / ystep).ceil().max(1.0) * ystep;
    let sx = |x: f64| left + (x.log10() - lx0) / (lx1 - lx0) * pw;
    let sy = |y: f64| top + ph - y / ytop * ph;

    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="Helvetica, Arial, sans-serif" font-size="13">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let kg_label = if kg == "kg" {
        "KG error (per-frame centroid), % — log scale"
    } else {
        "KG error (per-vertex temporal mean, as FAMC), % — log scale"
    };
    let rate_label = if rate == "total" {
        "rate, total bpvf (bits per vertex per frame)"
    } else {
        "rate, geometry bpvf (bits per vertex per frame, connectivity excluded)"
    };
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="28" text-anchor="middle" font-size="16" font-weight="bold">Rate–distortion, {} ({} vertices, {} frames)</text>"#,
        left + pw / 2.0,
        xml(name),
        seq.vertex_count(),
        seq.frame_count()
    );
    // grid and x ticks (decades, with 2..9 minor ticks)
    for dec in (lx0 as i32)..=(lx1 as i32) {
        for m in 1..10 {
            let x = 10f64.powi(dec) * f64::from(m);
            if x.log10() > lx1 + 1e-9 {
                break;
            }
            let px = sx(x);
            let major = m == 1;
            let _ = writeln!(
                s,
                r##"<line x1="{px:.1}" y1="{top}" x2="{px:.1}" y2="{:.1}" stroke="{}" stroke-width="1"/>"##,
                top + ph,
                if major { "#c8c8c8" } else { "#eeeeee" }
            );
            if major || m == 2 || m == 5 {
                let label = if dec >= 0 {
                    format!("{}", x)
                } else {
                    format!("{:.*}", (-dec) as usize, x)
                };
                let _ = writeln!(
                    s,
                    r#"<text x="{px:.1}" y="{:.1}" text-anchor="middle" font-size="{}">{label}</text>"#,
                    top + ph + 18.0,
                    if major { 13 } else { 10 }
                );
            }
        }
    }
    let mut y = 0.0;
    while y <= ytop + 1e-9 {
        let py = sy(y);
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#dddddd"/>"##,
            left + pw
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 6.0,
            py + 4.0,
            trim_float(y)
        );
        y += ystep;
    }
    let _ = writeln!(
        s,
        r#"<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{kg_label}</text>"#,
        left + pw / 2.0,
        h - 18.0
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(22,{:.1}) rotate(-90)" text-anchor="middle">{rate_label}</text>"#,
        top + ph / 2.0
    );
    // curves, in the order predictors first appear
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.predictor.as_str()) {
            names.push(&r.predictor);
        }
    }
    for (i, n) in names.iter().enumerate() {
        let (colour, kind) = style(i);
        let mut curve: Vec<&Row> = rows
            .iter()
            .filter(|r| r.predictor == *n && xval(r) > 0.0)
            .collect();
        curve.sort_by_key(|r| r.bits);
        let path: Vec<String> = curve
            .iter()
            .map(|r| format!("{:.1},{:.1}", sx(xval(r)), sy(yval(r))))
            .collect();
        if path.len() > 1 {
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"/>"#,
                path.join(" ")
            );
        }
        for r in &curve {
            marker(&mut s, kind, sx(xval(r)), sy(yval(r)), colour);
        }
        // legend
        let ly = top + 14.0 + i as f64 * 24.0;
        let lx = left + pw + 20.0;
        let _ = writeln!(
            s,
            r#"<line x1="{lx}" y1="{ly}" x2="{:.1}" y2="{ly}" stroke="{colour}" stroke-width="2"/>"#,
            lx + 30.0
        );
        marker(&mut s, kind, lx + 15.0, ly, colour);
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
            lx + 38.0,
            ly + 4.0,
            xml(&legend_name(n))
        );
    }
    if let (Some(lo), Some(hi)) = (
        rows.iter().map(|r| r.bits).min(),
        rows.iter().map(|r| r.bits).max(),
    ) {
        let ly = top + 14.0 + names.len() as f64 * 24.0 + 10.0;
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{ly:.1}" font-size="11" fill="#555">points: --bits {lo}..{hi}</text>"##,
            left + pw + 20.0
        );
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{:.1}" font-size="11" fill="#555">(step = diagonal / 2^bits)</text>"##,
            left + pw + 20.0,
            ly + 15.0
        );
    }
    s.push_str("</svg>\n");
    s
}

fn legend_name(n: &str) -> String {
    if n == "auto" {
        "auto (per frame)".into()
    } else {
        n.into()
    }
}

fn trim_float(y: f64) -> String {
    let t = format!("{y:.3}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_ranges_and_lists() {
        assert_eq!(parse_bits("6..9").unwrap(), vec![6, 7, 8, 9]);
        assert_eq!(parse_bits("6,8,10").unwrap(), vec![6, 8, 10]);
        assert_eq!(parse_bits("4..5,12").unwrap(), vec![4, 5, 12]);
        assert!(parse_bits("9..6").is_err());
        assert!(parse_bits("0").is_err());
        assert!(parse_bits("x").is_err());
    }
}
