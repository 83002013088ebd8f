//! Reading inputs (any format, or a .dmc stream) and writing outputs, with progress.

use std::path::Path;

use dynmesh::{
    DecodeOptions, Decoder, EncodeOptions, Predictor, PredictorChoice, Profile, Quantisation,
    Sequence,
};
use dynmesh_io::gltf::{is_gltf_path, BakeOptions, BakedClip};
use dynmesh_io::{OutputFormat, ReadOptions};

use crate::progress::Progress;
use crate::{CodecArgs, FormatArgs, InputArgs, ToolArgs};

/// True when `path` names a .dmc stream.
pub fn is_dmc(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("dmc"))
}

/// Reads the input, decoding it when it is a .dmc stream.
pub fn load(input: &InputArgs) -> Result<Sequence, String> {
    load_full(input).map(|(s, _)| s)
}

/// The bake options the flags ask for.
pub fn bake_options(input: &InputArgs) -> BakeOptions {
    BakeOptions {
        clip: input.gltf.clip.clone(),
        mesh: input
            .mesh
            .as_ref()
            .map(|m| m.to_string_lossy().into_owned()),
        fps: input.gltf.fps,
        at_keys: input.gltf.at_keys,
        ..BakeOptions::default()
    }
}

/// Reads the input; for a glTF also returns the baked clip (to write glTF with the
/// source's attributes).
pub fn load_full(input: &InputArgs) -> Result<(Sequence, Option<BakedClip>), String> {
    if is_gltf_path(&input.input) {
        let clip = dynmesh_io::gltf::read_gltf_clip(&input.input, &bake_options(input))
            .map_err(|e| e.to_string())?;
        return Ok((clip.sequence.clone(), Some(clip)));
    }
    let g = &input.gltf;
    if g.clip.is_some() || g.fps.is_some() || g.at_keys {
        return Err(format!(
            "{}: --clip, --fps and --at-keys apply to .gltf/.glb inputs only",
            input.input.display()
        ));
    }
    load_plain(input).map(|s| (s, None))
}

fn load_plain(input: &InputArgs) -> Result<Sequence, String> {
    if is_dmc(&input.input) {
        let bytes = read_file(&input.input)?;
        return decode_bytes(&bytes, &input.input);
    }
    let opts = ReadOptions {
        mesh: input.mesh.clone(),
        ..ReadOptions::default()
    };
    dynmesh_io::read_sequence(&input.input, &opts).map_err(|e| e.to_string())
}

/// Reads a whole file, naming it in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Decodes a stream frame by frame, with a progress bar.
pub fn decode_bytes(bytes: &[u8], path: &Path) -> Result<Sequence, String> {
    let named = |e: dynmesh::DecodeError| format!("{}: {e}", path.display());
    let mut dec = Decoder::new(bytes, &DecodeOptions::default()).map_err(named)?;
    let header = dec.header().clone();
    let n = dec.frame_len();
    let frames = header.frame_count as usize;
    let total = (n as u64).saturating_mul(frames as u64).saturating_mul(4);
    let limit = DecodeOptions::default().limits.max_output_bytes;
    if total > limit {
        return Err(format!(
            "{}: decoded positions would take {total} bytes, over the limit of {limit}",
            path.display()
        ));
    }
    let mut positions = vec![0.0f32; n * frames];
    let mut progress = Progress::new("decoding frames", frames as u64);
    for (i, frame) in positions.chunks_exact_mut(n).enumerate() {
        dec.next_frame_into(frame).map_err(named)?;
        progress.set(i as u64 + 1);
    }
    let mut end = vec![0.0f32; n];
    if dec.next_frame_into(&mut end).map_err(named)? {
        return Err(format!(
            "{}: more frames than the header says",
            path.display()
        ));
    }
    let conn = dec.connectivity().clone();
    Sequence::new(header.vertex_count as usize, conn, positions)
        .map(|s| {
            s.with_timing(header.timing)
                .with_frame_rate(header.frame_rate)
        })
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// `A..B`, `A..` or `..B` (frames `A` to `B - 1`) of a stream of `frames` frames.
pub fn parse_range(text: &str, frames: usize) -> Result<std::ops::Range<usize>, String> {
    let bad = || format!("--frames {text:?} is not A..B, A.. or ..B (frames from 0)");
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let num = |s: &str, default: usize| match s.trim() {
        "" => Ok(default),
        s => s.parse::<usize>().map_err(|_| bad()),
    };
    let (a, b) = (num(a, 0)?, num(b, frames)?);
    if a >= b || b > frames {
        return Err(format!(
            "--frames {text}: the stream has frames 0..{frames}; the range must be within it and not empty"
        ));
    }
    Ok(a..b)
}

/// Decodes the frames `range` (as [`parse_range`] reads it) of the stream in `bytes`,
/// seeking to the key frame at or before its start.
pub fn decode_range(bytes: &[u8], path: &Path, range: &str) -> Result<Sequence, String> {
    let named = |e: dynmesh::DecodeError| format!("{}: {e}", path.display());
    let mut dec = Decoder::new(bytes, &DecodeOptions::default()).map_err(named)?;
    let header = dec.header().clone();
    let r = parse_range(range, header.frame_count as usize)?;
    let n = dec.frame_len();
    let mut positions = vec![0.0f32; n * r.len()];
    dec.seek(r.start).map_err(named)?;
    let mut progress = Progress::new("decoding frames", r.len() as u64);
    for (i, frame) in positions.chunks_exact_mut(n).enumerate() {
        if !dec.next_frame_into(frame).map_err(named)? {
            return Err(format!("{}: the stream ended early", path.display()));
        }
        progress.set(i as u64 + 1);
    }
    let timing = header.timing.map(|t| dynmesh::Timing {
        start: t.start + t.step * r.start as f32,
        step: t.step,
    });
    Sequence::new(
        header.vertex_count as usize,
        dec.connectivity().clone(),
        positions,
    )
    .map(|s| s.with_timing(timing).with_frame_rate(header.frame_rate))
    .map_err(|e| format!("{}: {e}", path.display()))
}

/// The names of the predictors `keep` accepts, comma-separated.
pub(crate) fn predictor_names(keep: impl Fn(Predictor) -> bool) -> String {
    Predictor::ALL
        .into_iter()
        .filter(|&p| keep(p))
        .map(Predictor::name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The encoder options the flags ask for: the profile's, with what the flags override.
pub fn encode_options(c: &CodecArgs) -> Result<EncodeOptions, String> {
    let quantisation = if c.lossless {
        Quantisation::Lossless
    } else if let Some(s) = c.step {
        Quantisation::Step(s)
    } else {
        Quantisation::Bits(c.bits.unwrap_or(12))
    };
    let parse = |name: &str| name.trim().parse::<Predictor>();
    let predictor = if c.predictor == "auto" {
        match &c.predictors {
            Some(names) => Some(PredictorChoice::Auto(
                names
                    .iter()
                    .map(|p| parse(p))
                    .collect::<Result<Vec<_>, _>>()?,
            )),
            None => None,
        }
    } else {
        Some(PredictorChoice::Fixed(
            parse(&c.predictor).map_err(|e| e.replace("one of", "auto or one of"))?,
        ))
    };
    tool_options(&c.tools, quantisation, predictor)
}

/// The order `encode` and `eval` keep when `--order` is not given: the vertex order
/// only for point caches (PC2, MDD: applied to the user's own mesh, they need only the
/// vertices in order) and glTF (whose primitives hold the faces), 48-75% of the
/// connectivity saved on the shared sequences (`docs/results/order.md`); everything
/// for the other inputs (frame files, single meshes, `.dmc`), whose faces are part of
/// what a user gets back.
pub fn input_order(input: &InputArgs, tools: &ToolArgs) -> Option<dynmesh::Order> {
    if tools.order.is_some() || tools.reorder {
        return None;
    }
    if is_gltf_path(&input.input) {
        return Some(dynmesh::Order::Vertices);
    }
    let opts = ReadOptions {
        mesh: input.mesh.clone(),
        ..ReadOptions::default()
    };
    match dynmesh_io::detect_input(&input.input, &opts) {
        Ok(dynmesh_io::InputKind::Pc2 { .. } | dynmesh_io::InputKind::Mdd { .. }) => {
            Some(dynmesh::Order::Vertices)
        }
        _ => None,
    }
}

/// The options of the `tools` flags (`encode`, `eval`, `sweep`) with this quantisation
/// and predictor choice (`None`: the profile's).
pub fn tool_options(
    t: &ToolArgs,
    quantisation: Quantisation,
    predictor: Option<PredictorChoice>,
) -> Result<EncodeOptions, String> {
    let base = EncodeOptions::from_profile(t.profile.parse::<Profile>()?);
    let spatial_predictor = match &t.spatial {
        None => base.spatial_predictor,
        Some(name) => {
            let p = name.trim().parse::<Predictor>()?;
            if !p.is_spatial() {
                return Err(format!(
                    "--spatial must be one of {}, not {name}",
                    predictor_names(Predictor::is_spatial),
                ));
            }
            p
        }
    };
    let residual_coding = match t.residual_coding.as_deref() {
        None => base.residual_coding,
        Some(name) => name.parse::<dynmesh::ResidualCoding>()?,
    };
    let keyframe_interval = match t.keyframe_interval.as_deref() {
        None => base.keyframe_interval,
        Some(text) => text.parse::<dynmesh::KeyframeInterval>()?,
    };
    Ok(EncodeOptions {
        quantisation,
        predictor: predictor.unwrap_or(base.predictor),
        spatial_predictor,
        order: match (&t.order, t.reorder) {
            (Some(name), _) => name.parse::<dynmesh::Order>()?,
            (None, true) => dynmesh::Order::Free,
            (None, false) => base.order,
        },
        residual_coding,
        threads: t.threads,
        rdo: base.rdo && !t.no_rdo,
        reference_window: t.reference_window.unwrap_or(base.reference_window),
        lookahead: base.lookahead && !t.no_lookahead,
        keyframe_interval,
        index: base.index && !t.no_index,
        external_connectivity: base.external_connectivity,
        frame_coding: base.frame_coding,
    })
}

/// Encodes with a progress bar.
pub fn encode_sequence(
    seq: &Sequence,
    options: &EncodeOptions,
) -> Result<(Vec<u8>, dynmesh::EncodeStats), String> {
    let mut progress = Progress::new("encoding frames", seq.frame_count() as u64);
    dynmesh::Encoder::new(options)
        .with_progress(&mut |done| progress.set(done as u64))
        .encode(seq)
        .map_err(|e| e.to_string())
}

/// Writes a sequence to `output`: a .dmc (lossless) or any format of `dynmesh-io`.
pub fn write_output(seq: &Sequence, output: &Path, format: &FormatArgs) -> Result<(), String> {
    write_output_with(seq, None, output, format)
}

/// [`write_output`]; glTF output keeps the attributes and materials of `clip`, the glTF
/// bake `seq` comes from (or is a decoding of).
pub fn write_output_with(
    seq: &Sequence,
    clip: Option<&BakedClip>,
    output: &Path,
    format: &FormatArgs,
) -> Result<(), String> {
    let explicit = match format.format.as_deref() {
        Some("dmc") => None,
        Some(name) => Some(OutputFormat::parse(name).ok_or_else(|| {
            format!("unknown output format '{name}': expected obj, off, ply, ply-ascii, pc2, mdd, glb, gltf or dmc")
        })?),
        None => None,
    };
    if explicit.is_none() && (format.format.as_deref() == Some("dmc") || is_dmc(output)) {
        let opts = EncodeOptions {
            quantisation: Quantisation::Lossless,
            ..EncodeOptions::default()
        };
        let (bytes, _) = encode_sequence(seq, &opts)?;
        return std::fs::write(output, bytes).map_err(|e| format!("{}: {e}", output.display()));
    }
    let format = match explicit {
        Some(f) => f,
        None => OutputFormat::from_path(output).ok_or_else(|| {
            format!(
                "cannot tell the output format from {}: give a .pc2, .mdd, .glb, .gltf or .dmc file, a directory, or --format",
                output.display()
            )
        })?,
    };
    if let (OutputFormat::Gltf { binary }, Some(clip)) = (format, clip) {
        let bytes = dynmesh_io::gltf::gltf_bytes(seq, Some(clip), binary, output)
            .map_err(|e| e.to_string())?;
        return std::fs::write(output, bytes).map_err(|e| format!("{}: {e}", output.display()));
    }
    dynmesh_io::write_sequence(output, seq, format).map_err(|e| e.to_string())
}
