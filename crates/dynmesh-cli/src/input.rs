//! Reading inputs (any format, or a .dmc stream) and writing outputs, with progress.

use std::path::Path;

use dynmesh::{
    DecodeOptions, Decoder, EncodeOptions, Predictor, PredictorChoice, Quantisation, Sequence,
};
use dynmesh_io::gltf::{is_gltf_path, BakeOptions, BakedClip};
use dynmesh_io::{OutputFormat, ReadOptions};

use crate::progress::Progress;
use crate::{CodecArgs, FormatArgs, InputArgs};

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
        .map(|s| s.with_timing(header.timing))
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

/// The encoder options the flags ask for.
pub fn encode_options(c: &CodecArgs) -> Result<EncodeOptions, String> {
    let quantisation = if c.lossless {
        Quantisation::Lossless
    } else if let Some(s) = c.step {
        Quantisation::Step(s)
    } else {
        Quantisation::Bits(c.bits.unwrap_or(12))
    };
    let parse = |name: &str| {
        Predictor::from_name(name.trim()).ok_or_else(|| {
            format!(
                "unknown predictor '{name}': expected one of {}",
                predictor_names(|_| true)
            )
        })
    };
    let predictor = if c.predictor == "auto" {
        let set = c
            .predictors
            .iter()
            .map(|p| parse(p))
            .collect::<Result<Vec<_>, _>>()?;
        PredictorChoice::Auto(set)
    } else {
        PredictorChoice::Fixed(
            parse(&c.predictor).map_err(|e| e.replace("expected", "expected auto or"))?,
        )
    };
    let spatial_predictor = parse(&c.spatial)?;
    if !spatial_predictor.is_spatial() {
        return Err(format!(
            "--spatial must be one of {}, not {}",
            predictor_names(Predictor::is_spatial),
            c.spatial
        ));
    }
    let connectivity = match c.connectivity.as_str() {
        "degree" => dynmesh::ConnectivityCoding::Degree,
        "compressed" => dynmesh::ConnectivityCoding::Compressed,
        "simple" => dynmesh::ConnectivityCoding::Simple,
        other => {
            return Err(format!(
                "unknown --connectivity '{other}': expected degree, compressed or simple"
            ))
        }
    };
    let residual_coding = residual_coding(c.residual_coding.as_deref(), &EncodeOptions::default())?;
    let traversal = match c.traversal.as_deref() {
        None => EncodeOptions::default().traversal,
        Some(name) => dynmesh::TraversalKind::from_name(name).ok_or_else(|| {
            format!("unknown --traversal '{name}': expected region-growing or decoding-order")
        })?,
    };
    Ok(EncodeOptions {
        quantisation,
        predictor,
        spatial_predictor,
        connectivity,
        reorder: c.reorder,
        residual_coding,
        traversal,
        threads: c.threads,
        rdo: !c.no_rdo,
        reference_window: c.reference_window,
        lookahead: !c.no_lookahead,
        frame_groups: !c.no_frame_groups,
    })
}

/// Encodes with a progress bar.
pub fn encode_sequence(
    seq: &Sequence,
    options: &EncodeOptions,
) -> Result<(Vec<u8>, dynmesh::EncodeStats), String> {
    encode_sequence_with(seq, options, options.residual_coding())
}

/// The residual coding `--residual-coding` asks for (default: the options').
pub fn residual_coding(
    flag: Option<&str>,
    options: &EncodeOptions,
) -> Result<dynmesh::ResidualCoding, String> {
    flag.map_or(Ok(options.residual_coding()), parse_residual_coding)
}

/// The residual coding named `name` on the command line.
pub fn parse_residual_coding(name: &str) -> Result<dynmesh::ResidualCoding, String> {
    dynmesh::ResidualCoding::from_name(name).ok_or_else(|| {
        format!(
            "--residual-coding must be {}, not {name}",
            or_list(dynmesh::ResidualCoding::ALL.map(dynmesh::ResidualCoding::name))
        )
    })
}

/// `a, b or c`.
fn or_list<const N: usize>(names: [&str; N]) -> String {
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.join(""),
    }
}

/// [`encode_sequence`] with an explicit residual coding.
pub fn encode_sequence_with(
    seq: &Sequence,
    options: &EncodeOptions,
    coding: dynmesh::ResidualCoding,
) -> Result<(Vec<u8>, dynmesh::EncodeStats), String> {
    let mut progress = Progress::new("encoding frames", seq.frame_count() as u64);
    dynmesh::encode_with_coding(seq, options, coding, &mut |done| progress.set(done as u64))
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
