//! The subcommands.

use std::path::Path;
use std::time::Instant;

use dynmesh::{Coding, DecodeOptions, Decoder, Sequence, TopologyReport};
use serde_json::{json, Map, Value};

use crate::input::{self, decode_bytes, encode_options, is_dmc, read_file};
use crate::{CodecArgs, FormatArgs, InputArgs};

/// `dynmesh info`.
pub fn info(args: &InputArgs, as_json: bool) -> Result<(), String> {
    let mut out = Map::new();
    out.insert("input".into(), json!(args.input.display().to_string()));
    let seq = if is_dmc(&args.input) {
        let bytes = read_file(&args.input)?;
        out.insert("dmc".into(), dmc_sections(&bytes, &args.input)?);
        decode_bytes(&bytes, &args.input)?
    } else if dynmesh_io::gltf::is_gltf_path(&args.input) {
        let file = dynmesh_io::gltf::GltfFile::open(&args.input).map_err(|e| e.to_string())?;
        out.insert("gltf".into(), gltf_summary(&file)?);
        let clip =
            dynmesh_io::gltf::bake(&file, &input::bake_options(args)).map_err(|e| e.to_string())?;
        out.insert(
            "baked".into(),
            json!({"clip": clip.clip_index, "clip_name": clip.clip_name,
                   "unwelded_vertices": clip.unwelded_vertex_count(),
                   "seconds": clip.times.last().unwrap_or(&0.0) - clip.times[0]}),
        );
        clip.sequence
    } else {
        input::load(args)?
    };
    let topo = TopologyReport::compute(seq.connectivity(), seq.vertex_count());
    let (lo, hi) = seq.bounding_box();
    let diag = (0..3)
        .map(|k| (f64::from(hi[k]) - f64::from(lo[k])).powi(2))
        .sum::<f64>()
        .sqrt();
    let fields = [
        ("vertices", topo.vertices),
        ("frames", seq.frame_count()),
        ("faces", topo.faces),
        ("triangles", topo.triangles),
        ("polygons", topo.polygons),
        ("edges", topo.edges),
        ("boundary_edges", topo.boundary_edges),
        ("non_manifold_edges", topo.non_manifold_edges),
        ("components", topo.components),
        ("unreferenced_vertices", topo.unreferenced_vertices),
        ("degenerate_faces", topo.degenerate_faces),
        ("duplicate_faces", topo.duplicate_faces),
    ];
    for (k, v) in fields {
        out.insert(k.into(), json!(v));
    }
    out.insert("bbox_min".into(), json!(lo));
    out.insert("bbox_max".into(), json!(hi));
    out.insert("bbox_diagonal".into(), json!(diag));
    if let Some(t) = seq.timing() {
        out.insert("timing".into(), json!({"start": t.start, "step": t.step}));
    }
    if as_json {
        outln!("{}", Value::Object(out));
        return Ok(());
    }
    outln!("{}", args.input.display());
    for (k, v) in fields {
        outln!("  {:<22} {v}", k.replace('_', " "));
    }
    outln!("  {:<22} {:?}", "bbox min", lo);
    outln!("  {:<22} {:?}", "bbox max", hi);
    outln!("  {:<22} {diag}", "bbox diagonal");
    if let Some(t) = seq.timing() {
        outln!("  {:<22} start {} step {}", "timing", t.start, t.step);
    }
    if let Some(g) = out.get("gltf") {
        print_gltf(g, &out["baked"]);
    }
    if let Some(Value::Object(d)) = out.get("dmc") {
        outln!("  stream:");
        for (k, v) in d {
            outln!("    {k:<20} {v}");
        }
    }
    Ok(())
}

/// Clips, meshes, skins and morph targets of a glTF file, for `info`.
fn gltf_summary(file: &dynmesh_io::gltf::GltfFile) -> Result<Value, String> {
    let s = dynmesh_io::gltf::summary(file).map_err(|e| e.to_string())?;
    let clips: Vec<Value> = s
        .clips
        .iter()
        .map(|c| {
            json!({"name": c.name, "duration": c.duration, "keys": c.keys,
                   "channels": c.channels, "interpolations": c.interpolations})
        })
        .collect();
    let meshes: Vec<Value> = s
        .meshes
        .iter()
        .map(|m| {
            let prims: Vec<Value> = m
                .primitives
                .iter()
                .map(|&(v, t, mt)| json!({"vertices": v, "triangles": t, "morph_targets": mt}))
                .collect();
            json!({"name": m.name, "primitives": prims})
        })
        .collect();
    let skins: Vec<Value> = s
        .skins
        .iter()
        .map(|(n, j)| json!({"name": n, "joints": j}))
        .collect();
    let streams: Vec<Value> = s
        .streams
        .iter()
        .map(|t| {
            json!({"mesh": t.mesh, "primitive": t.primitive, "bufferView": t.buffer_view,
                   "bytes": t.bytes, "vertexMap": t.vertex_map, "frameCount": t.frame_count,
                   "frameRate": t.frame_rate})
        })
        .collect();
    Ok(json!({"clips": clips, "meshes": meshes, "skins": skins, "streams": streams}))
}

fn print_gltf(g: &Value, baked: &Value) {
    let name = |v: &Value| v.as_str().unwrap_or("").to_string();
    outln!("  glTF clips:");
    for (i, c) in g["clips"].as_array().into_iter().flatten().enumerate() {
        outln!(
            "    {i:>3} {:<24} {:>8.3} s {:>6} keys {:>4} channels {}",
            name(&c["name"]),
            c["duration"].as_f64().unwrap_or(0.0),
            c["keys"],
            c["channels"],
            c["interpolations"]
        );
    }
    outln!("  glTF meshes:");
    for (i, m) in g["meshes"].as_array().into_iter().flatten().enumerate() {
        for (p, pr) in m["primitives"].as_array().into_iter().flatten().enumerate() {
            outln!(
                "    {i:>3}:{p:<3} {:<20} {:>7} vertices {:>7} triangles {:>3} morph targets",
                name(&m["name"]),
                pr["vertices"],
                pr["triangles"],
                pr["morph_targets"]
            );
        }
    }
    for (i, s) in g["skins"].as_array().into_iter().flatten().enumerate() {
        outln!(
            "  glTF skin {i}: {} joints {}",
            s["joints"],
            name(&s["name"])
        );
    }
    for t in g["streams"].as_array().into_iter().flatten() {
        outln!(
            "  {} {}:{}: {} bytes in bufferView {}, {} frames at {} fps, vertexMap accessor {}",
            dynmesh_io::gltf::compressed::EXTENSION,
            t["mesh"],
            t["primitive"],
            t["bytes"],
            t["bufferView"],
            t["frameCount"],
            t["frameRate"],
            t["vertexMap"]
        );
    }
    outln!(
        "  baked clip {} '{}': {} vertices before welding, {:.3} s",
        baked["clip"],
        name(&baked["clip_name"]),
        baked["unwelded_vertices"],
        baked["seconds"].as_f64().unwrap_or(0.0)
    );
}

/// How many chunks of `kind` a stream has.
fn size_count(chunks: &[dynmesh::ChunkInfo], kind: &str) -> usize {
    chunks.iter().filter(|c| c.kind == kind).count()
}

/// The header and section sizes of a stream, for `info`.
fn dmc_sections(bytes: &[u8], path: &Path) -> Result<Value, String> {
    let named = |e: dynmesh::DecodeError| format!("{}: {e}", path.display());
    let (version, chunks) = dynmesh::inspect(bytes).map_err(named)?;
    let dec = Decoder::new(bytes, &DecodeOptions::default()).map_err(named)?;
    let h = dec.header();
    let mut frame_sizes: Vec<usize> = chunks
        .iter()
        .flat_map(|c| c.frame_bytes.iter().copied())
        .collect();
    // (with frame groups, their framing too)
    let frames_total: usize = chunks
        .iter()
        .filter(|c| c.kind == "FGRP")
        .map(|c| c.bytes)
        .sum();
    frame_sizes.sort_unstable();
    let size_of = |kind: &str| {
        chunks
            .iter()
            .filter(|c| c.kind == kind)
            .map(|c| c.bytes)
            .sum::<usize>()
    };
    let mut m = Map::new();
    m.insert("bitstream_version".into(), json!(version));
    m.insert("bytes".into(), json!(bytes.len()));
    m.insert(
        "coding".into(),
        json!(match h.coding {
            Coding::Raw => "raw",
            Coding::Predictive => "predictive",
            Coding::Grid => "grid",
        }),
    );
    if h.coding == Coding::Grid {
        m.insert("step".into(), json!(h.step));
        m.insert("reference_window".into(), json!(h.reference_window));
        m.insert("frame_groups".into(), json!(size_count(&chunks, "FGRP")));
    }
    if h.coding == Coding::Predictive {
        m.insert("step".into(), json!(h.step));
        m.insert(
            "spatial_predictor".into(),
            json!(h.spatial_predictor.name()),
        );
        let set: Vec<&str> = h.predictor_set.iter().map(|p| p.name()).collect();
        m.insert("predictor_set".into(), json!(set));
        // long-term references: how many earlier frames a decoder keeps
        m.insert("reference_window".into(), json!(h.reference_window));
        // how many FGRP chunks carry the frames
        m.insert("frame_groups".into(), json!(size_count(&chunks, "FGRP")));
    }
    m.insert(
        "bytes_signature_and_head".into(),
        json!(10 + size_of("HEAD")),
    );
    m.insert("bytes_connectivity".into(), json!(size_of("CONN")));
    m.insert("bytes_frames".into(), json!(frames_total));
    m.insert("bytes_end".into(), json!(size_of("DEND")));
    if let (Some(min), Some(max)) = (frame_sizes.first(), frame_sizes.last()) {
        m.insert(
            "frame_bytes_min_median_max".into(),
            json!([min, frame_sizes[frame_sizes.len() / 2], max]),
        );
    }
    Ok(Value::Object(m))
}

/// Says on stderr what was written where.
fn report_written(output: &Path, seq: &Sequence) {
    eprintln!(
        "wrote {} ({} frames of {} vertices)",
        output.display(),
        seq.frame_count(),
        seq.vertex_count()
    );
}

/// `dynmesh convert`.
pub fn convert(args: &InputArgs, output: &Path, format: &FormatArgs) -> Result<(), String> {
    let (seq, clip) = input::load_full(args)?;
    input::write_output_with(&seq, clip.as_ref(), output, format)?;
    report_written(output, &seq);
    Ok(())
}

/// `dynmesh encode`.
pub fn encode(args: &InputArgs, output: &Path, codec: &CodecArgs) -> Result<(), String> {
    let mut options = encode_options(codec)?;
    if dynmesh_io::gltf::is_gltf_path(output) {
        return encode_gltf(args, output, codec, &options);
    }
    if let Some(order) = input::input_order(args, &codec.tools) {
        options.order = order;
    }
    let seq = input::load(args)?;
    let (bytes, stats) = crate::ratecontrol::encode(&seq, &options, codec)?;
    std::fs::write(output, &bytes).map_err(|e| format!("{}: {e}", output.display()))?;
    let bpvf = dynmesh::bpvf(bytes.len(), seq.vertex_count(), seq.frame_count());
    eprintln!(
        "wrote {}: {} bytes ({:.3} bpvf, {:.1}x smaller than float32), step {}",
        output.display(),
        bytes.len(),
        bpvf,
        raw_bytes(&seq) as f64 / bytes.len() as f64,
        stats.step
    );
    if !stats.vertex_map.is_empty() {
        eprintln!(
            "--order none: the vertex order and face order of the decoded file differ from the input's"
        );
    } else if options.order == dynmesh::Order::Vertices {
        eprintln!(
            "the vertex order is kept, the faces come in the codec's order (--order full keeps theirs too)"
        );
    }
    Ok(())
}

/// `dynmesh encode ... -o out.glb`: a compressed glTF, one stream per primitive
/// under `DYNMESH_vertex_animation`, the rest of a glTF source kept.
fn encode_gltf(
    args: &InputArgs,
    output: &Path,
    codec: &CodecArgs,
    options: &dynmesh::EncodeOptions,
) -> Result<(), String> {
    use dynmesh_io::gltf::{compressed, BakedClip};
    let (seq, clip) = input::load_full(args)?;
    let clip = clip.unwrap_or_else(|| BakedClip::from_sequence(&seq, &args.input));
    let streams =
        compressed::primitive_streams(&clip, &clip.sequence, output).map_err(|e| e.to_string())?;
    let opts = compressed::stream_options(options, &clip.sequence);
    let mut encoded = Vec::with_capacity(streams.len());
    let mut step = 0.0f64;
    for s in &streams {
        let (bytes, stats) = crate::ratecontrol::encode(&s.sequence, &opts, codec)?;
        step = step.max(stats.step);
        encoded.push(bytes);
    }
    let binary = output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let bytes = compressed::compressed_gltf_bytes(&clip, &streams, &encoded, binary, output)
        .map_err(|e| e.to_string())?;
    std::fs::write(output, &bytes).map_err(|e| format!("{}: {e}", output.display()))?;
    let stream_bytes: usize = encoded.iter().map(Vec::len).sum();
    eprintln!(
        "wrote {}: {} bytes, of which {} in {} {} stream{} ({:.3} bpvf over {} vertices, {} frames), step {}",
        output.display(),
        bytes.len(),
        stream_bytes,
        streams.len(),
        compressed::EXTENSION,
        if streams.len() == 1 { "" } else { "s" },
        dynmesh::bpvf(stream_bytes, seq.vertex_count(), seq.frame_count()),
        seq.vertex_count(),
        seq.frame_count(),
        step
    );
    Ok(())
}

pub fn raw_bytes(seq: &Sequence) -> usize {
    seq.vertex_count() * seq.frame_count() * 12
}

/// `dynmesh decode`.
pub fn decode(
    input: &Path,
    output: &Path,
    format: &FormatArgs,
    frames: Option<&str>,
    threads: usize,
) -> Result<(), String> {
    if dynmesh_io::gltf::is_gltf_path(input) {
        return decode_gltf(input, output, format, frames);
    }
    let bytes = read_file(input)?;
    let seq = match frames {
        None => {
            let options = DecodeOptions {
                threads,
                ..DecodeOptions::default()
            };
            dynmesh::decode(&bytes, &options).map_err(|e| format!("{}: {e}", input.display()))?
        }
        Some(range) => input::decode_range(&bytes, input, range)?,
    };
    input::write_output(&seq, output, format)?;
    report_written(output, &seq);
    Ok(())
}

/// `dynmesh decode in.glb`: the streams of a compressed glTF, decoded with their
/// primitives' faces; glTF output keeps the source's attributes (as morph targets).
fn decode_gltf(
    input: &Path,
    output: &Path,
    format: &FormatArgs,
    frames: Option<&str>,
) -> Result<(), String> {
    let file = dynmesh_io::gltf::GltfFile::open(input).map_err(|e| e.to_string())?;
    let Some(clip) =
        dynmesh_io::gltf::compressed::read_compressed(&file).map_err(|e| e.to_string())?
    else {
        return Err(format!(
            "{}: no primitive carries {} (a plain glTF: use `dynmesh convert`)",
            input.display(),
            dynmesh_io::gltf::compressed::EXTENSION
        ));
    };
    let mut seq = clip.sequence.clone();
    if let Some(range) = frames {
        let r = input::parse_range(range, seq.frame_count())?;
        let n = seq.vertex_count() * 3;
        let positions = seq.positions()[r.start * n..r.end * n].to_vec();
        seq = Sequence::new(seq.vertex_count(), seq.connectivity().clone(), positions)
            .map_err(|e| format!("{}: {e}", input.display()))?
            .with_frame_rate(seq.frame_rate());
        // the glTF output's times start at the range's first frame
        let mut c = clip.clone();
        c.times = clip.times[r].to_vec();
        c.sequence = seq.clone();
        input::write_output_with(&seq, Some(&c), output, format)?;
    } else {
        input::write_output_with(&seq, Some(&clip), output, format)?;
    }
    report_written(output, &seq);
    Ok(())
}

/// Decodes `bytes` (the stream of `seq` with these `stats`) on `threads` threads and
/// measures its error; returns the input in the stream's vertex order (renumbered as
/// the decoded vertices are with `--order none`) and the distortion.
pub fn decoded_distortion(
    seq: Sequence,
    bytes: &[u8],
    stats: &dynmesh::EncodeStats,
    threads: usize,
) -> Result<(Sequence, dynmesh::Distortion), String> {
    let options = DecodeOptions {
        threads,
        ..DecodeOptions::default()
    };
    let decoded = dynmesh::decode(bytes, &options).map_err(|e| format!("decode: {e}"))?;
    let seq = if stats.vertex_map.is_empty() {
        seq
    } else {
        dynmesh::reorder_vertices(&seq, &stats.vertex_map, decoded.connectivity().clone())
            .map_err(|e| e.to_string())?
    };
    let d = dynmesh::distortion(&seq, &decoded).ok_or("decoded sequence has other counts")?;
    Ok((seq, d))
}

/// `dynmesh eval`.
pub fn eval(args: &InputArgs, codec: &CodecArgs, as_json: bool) -> Result<(), String> {
    let mut options = encode_options(codec)?;
    if let Some(order) = input::input_order(args, &codec.tools) {
        options.order = order;
    }
    let seq = input::load(args)?;
    let t = Instant::now();
    let (bytes, stats) = crate::ratecontrol::encode(&seq, &options, codec)?;
    let encode_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (seq, d) = decoded_distortion(seq, &bytes, &stats, 0)?;
    let decode_seconds = t.elapsed().as_secs_f64();
    let (v, f) = (seq.vertex_count(), seq.frame_count());
    let vf = (v * f) as f64;
    let mut counts = Map::new();
    for (p, n) in &stats.predictor_counts {
        counts.insert(p.name().into(), json!(n));
    }
    let overhead = if stats.residual_entropy_bits > 0.0 {
        stats.residual_bits as f64 / stats.residual_entropy_bits - 1.0
    } else {
        0.0
    };
    let report = json!({
        "vertices": v,
        "frames": f,
        "triangles": seq.connectivity().triangle_count(),
        "bytes": stats.bytes,
        "bytes_connectivity": stats.bytes_connectivity,
        "bytes_frames": stats.bytes_frames,
        "bpvf": dynmesh::bpvf(stats.bytes, v, f),
        "bpvf_geometry": dynmesh::bpvf(stats.bytes_frames, v, f),
        "kg": d.kg,
        "kg_temporal": d.kg_temporal,
        "max_error": d.max_error,
        "max_error_rel": d.max_error_rel,
        "rmse_rel": d.rmse_rel,
        "step": stats.step,
        "error_bound": stats.error_bound,
        "reference_window": stats.reference_window,
        "long_term_frames": stats.long_term_frames,
        "quantised_trials": stats.quantised_trials,
        "encode_seconds": encode_seconds,
        "decode_seconds": decode_seconds,
        "encode_vertex_frames_per_second": vf / encode_seconds.max(1e-12),
        "decode_vertex_frames_per_second": vf / decode_seconds.max(1e-12),
        "predictor_counts": Value::Object(counts),
        "residual_bits": stats.residual_bits,
        "residual_entropy_bits": stats.residual_entropy_bits,
        "coder_overhead": overhead,
    });
    if as_json {
        outln!("{report}");
        return Ok(());
    }
    if let Value::Object(m) = report {
        for (k, v) in m {
            outln!("{k:<32} {v}");
        }
    }
    Ok(())
}
