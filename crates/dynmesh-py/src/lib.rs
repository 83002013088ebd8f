//! `dynmesh._native`: the Python bindings of the dynmesh codec (PyO3 + rust-numpy).
//!
//! The public API is the Python package `dynmesh` (`python/dynmesh/__init__.py`), which
//! re-exports everything defined here and adds the pure-Python helpers `sweep` and
//! `plot_rd`. Encoding, decoding and file I/O run with the GIL released; every Rust
//! error becomes a Python exception carrying its message, and a panic (a bug: the codec
//! promises none) becomes a `DynmeshError` instead of crossing into Python.

mod convert;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

use dynmesh::{
    Coding, DecodeOptions, EncodeOptions, Predictor, PredictorChoice, Quantisation, ResidualCoding,
    Sequence, TopologyReport,
};
use dynmesh_io::{OutputFormat, ReadOptions};
use numpy::{PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyDict, PyMemoryView};

use convert::{faces_from, faces_to_py, sequence_from, sequence_to_py};

/// The exception classes (their `__module__` is `dynmesh`).
mod errors {
    use pyo3::create_exception;
    use pyo3::exceptions::PyException;

    create_exception!(
        dynmesh,
        DynmeshError,
        PyException,
        "Base class of the errors dynmesh raises (besides ValueError and TypeError for bad arguments)."
    );
    create_exception!(
        dynmesh,
        DecodeError,
        DynmeshError,
        "A stream could not be decoded: not a dynmesh stream, truncated, corrupt (CRC), malformed, over the decode limits."
    );
    create_exception!(
        dynmesh,
        EncodeError,
        DynmeshError,
        "A valid sequence could not be encoded with these options (step too small or too coarse, sequence too large)."
    );
    create_exception!(
        dynmesh,
        FormatError,
        DynmeshError,
        "A file could not be read or written: missing, unreadable, malformed, unknown format (the message names the file and the line, frame or byte)."
    );
}

/// Runs `f`, turning a panic into a `DynmeshError` (the codec promises never to panic;
/// this keeps a bug from reaching Python as a `PanicException`).
fn guard<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        format!("internal error (a bug in dynmesh, please report it): {msg}")
    })
}

fn internal(msg: String) -> PyErr {
    errors::DynmeshError::new_err(msg)
}

fn decode_error(e: dynmesh::DecodeError) -> PyErr {
    errors::DecodeError::new_err(e.to_string())
}

/// Option and input mistakes are `ValueError`s; what the options cannot do with this
/// (valid) sequence is an `EncodeError`.
fn encode_error(e: dynmesh::EncodeError) -> PyErr {
    use dynmesh::EncodeError as E;
    match e {
        E::Sequence(_) | E::InvalidStep(_) | E::InvalidOption(_) => {
            PyValueError::new_err(e.to_string())
        }
        _ => errors::EncodeError::new_err(e.to_string()),
    }
}

fn io_error(e: dynmesh_io::IoError) -> PyErr {
    errors::FormatError::new_err(e.to_string())
}

fn predictor_named(name: &str, what: &str) -> PyResult<Predictor> {
    Predictor::from_name(name.trim()).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown {what} '{name}': expected one of {}",
            Predictor::ALL.map(Predictor::name).join(", ")
        ))
    })
}

/// The encoder options the keyword arguments ask for (exactly one of bits, step,
/// lossless; bits=12 when none is given).
#[allow(clippy::too_many_arguments)]
fn encode_options(
    bits: Option<i64>,
    step: Option<f64>,
    lossless: bool,
    predictor: &str,
    predictors: Option<Vec<String>>,
    spatial: &str,
    rdo: bool,
    reference_window: usize,
    residual_coding: &str,
    lookahead: bool,
    frame_groups: bool,
) -> PyResult<EncodeOptions> {
    let given = usize::from(bits.is_some()) + usize::from(step.is_some()) + usize::from(lossless);
    if given > 1 {
        return Err(PyValueError::new_err(
            "give at most one of bits, step and lossless",
        ));
    }
    let quantisation = if lossless {
        Quantisation::Lossless
    } else if let Some(s) = step {
        Quantisation::Step(s)
    } else {
        let b = bits.unwrap_or(12);
        let b = u32::try_from(b)
            .map_err(|_| PyValueError::new_err(format!("bits must be 1 to 30, not {b}")))?;
        Quantisation::Bits(b)
    };
    let predictor = if predictor.trim().eq_ignore_ascii_case("auto") {
        // (the encoder's default set: mvavg, mvavg2, mvrot-fast)
        let names = predictors.unwrap_or_else(|| match EncodeOptions::default().predictor {
            PredictorChoice::Auto(set) => set.iter().map(|p| p.name().to_string()).collect(),
            PredictorChoice::Fixed(p) => vec![p.name().to_string()],
        });
        let set = names
            .iter()
            .map(|n| predictor_named(n, "predictor"))
            .collect::<PyResult<Vec<_>>>()?;
        if set.is_empty() {
            return Err(PyValueError::new_err(
                "predictor='auto' needs at least one name in predictors",
            ));
        }
        PredictorChoice::Auto(set)
    } else {
        PredictorChoice::Fixed(predictor_named(predictor, "predictor (or 'auto')")?)
    };
    let spatial_predictor = predictor_named(spatial, "spatial predictor")?;
    if !spatial_predictor.is_spatial() {
        return Err(PyValueError::new_err(format!(
            "spatial must be multi-parallelogram, parallelogram or average, not {spatial}"
        )));
    }
    let residual_coding = ResidualCoding::from_name(residual_coding.trim()).ok_or_else(|| {
        // (the default first)
        let mut names = ResidualCoding::ALL.map(ResidualCoding::name);
        names.reverse();
        PyValueError::new_err(format!(
            "residual_coding must be {} or {}, not '{residual_coding}'",
            names[..names.len() - 1].join(", "),
            names[names.len() - 1]
        ))
    })?;
    Ok(EncodeOptions {
        quantisation,
        predictor,
        spatial_predictor,
        rdo,
        reference_window,
        residual_coding,
        lookahead,
        frame_groups,
        ..EncodeOptions::default()
    })
}

/// The stream bytes of `data` (bytes taken as they are, bytearray and memoryview
/// copied into a bytes object).
fn stream_bytes<'py>(data: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyBytes>> {
    if let Ok(b) = data.cast::<PyBytes>() {
        return Ok(b.clone());
    }
    if data.is_instance_of::<PyByteArray>() || data.is_instance_of::<PyMemoryView>() {
        return Ok(data
            .py()
            .get_type::<PyBytes>()
            .call1((data,))?
            .cast_into::<PyBytes>()?);
    }
    Err(PyTypeError::new_err(format!(
        "data must be bytes, bytearray or memoryview, not {}",
        data.get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default()
    )))
}

/// Compresses an animated mesh into a dynmesh stream (bytes).
///
/// positions: ndarray (frames, vertices, 3) of float32 or float64 (float64 is
///     converted to float32, the codec's precision).
/// faces: ndarray (faces, 3) of integers (or (faces, k) for k-gons), or a list of
///     polygons, each a list or 1-D array of vertex indices. Kept exactly as given.
/// bits / step / lossless: at most one. ``bits=N`` sets the quantisation step to the
///     bounding-box diagonal / 2^N (1..30; 12 when nothing is given); ``step`` sets it
///     directly; ``lossless=True`` stores raw float32. By default every decoded
///     coordinate is within one step of the input; with ``rdo=False`` within step/2
///     (plus float32 rounding in both cases).
/// predictor: "auto" (per frame, the cheapest of ``predictors``) or one of
///     "mvrot-fast", "mvrot", "mvavg", "mvavg2", "angle", "elp", "parallelogram", "average", "blend".
/// predictors: the candidates of "auto" (default ["mvavg", "mvavg2", "mvrot-fast"]; the
///     paper's combined predictor is ["angle", "mvavg"]).
/// spatial: first-frame predictor, "multi-parallelogram" (the default: the mean of all
///     the vertex's parallelograms, bitstream version 9), "parallelogram" or "average".
/// rdo: rate-distortion optimised quantisation (the default): the encoder may take a
///     residual's index one step towards zero where that saves more bits than it
///     costs in squared error. The stream format and decoders are the same.
///     ``rdo=False`` rounds every residual to the nearest index.
/// reference_window: long-term references (bitstream version 5): 0 (the default) lets
///     the encoder find frames that an earlier frame than the previous one predicts
///     better (the cycles of a looping clip; up to 64 frames back), 1 predicts from the
///     previous frame only, 2..256 looks that far back.
/// residual_coding: "rans-temporal" (the default: each residual less a per-frame share
///     of the same vertex's residual in the previous frame, then less a share of its
///     coded neighbours' mean residual, context-modelled rANS; bitstream version 10),
///     "rans-neighbour" (the neighbour share only, version 4: what versions 4 to 9
///     wrote by default), "rans" (version 3), "context" (version 2) or "v1" (the
///     paper's order-0 coding; it always rounds to the nearest index).
/// lookahead: on frames of fewer than 2048 vertices whose two smallest "auto" trials
///     are within 5%, code the next frame after each and keep the smaller pair (the
///     default; the same stream format; never with "v1"). ``False`` chooses each frame
///     by its own size, encoding small meshes up to twice as fast.
/// frame_groups: the frames travel in FGRP chunks of up to 16 KiB (the default;
///     bitstream version 11: 1-8% smaller at low rates on small meshes, the same frames
///     decoded); ``False`` writes one FRAM chunk per frame, the layout of version 10
///     and earlier. The paper's "v1" and lossless streams always write one per frame.
///
/// Raises ValueError for invalid input (shape, out-of-range index, NaN) or options,
/// TypeError for wrong types, EncodeError when the options cannot code this sequence.
/// The GIL is released while encoding.
#[pyfunction]
#[pyo3(signature = (positions, faces, *, bits=None, step=None, lossless=false, predictor="auto", predictors=None, spatial="multi-parallelogram", rdo=true, reference_window=0, residual_coding="rans-temporal", lookahead=true, frame_groups=true))]
#[allow(clippy::too_many_arguments)]
fn encode<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    bits: Option<i64>,
    step: Option<f64>,
    lossless: bool,
    predictor: &str,
    predictors: Option<Vec<String>>,
    spatial: &str,
    rdo: bool,
    reference_window: usize,
    residual_coding: &str,
    lookahead: bool,
    frame_groups: bool,
) -> PyResult<Bound<'py, PyBytes>> {
    let options = encode_options(
        bits,
        step,
        lossless,
        predictor,
        predictors,
        spatial,
        rdo,
        reference_window,
        residual_coding,
        lookahead,
        frame_groups,
    )?;
    let seq = sequence_from(py, positions, faces)?;
    let bytes = py
        .detach(|| guard(|| dynmesh::encode(&seq, &options)))
        .map_err(internal)?
        .map_err(encode_error)?;
    Ok(PyBytes::new(py, &bytes))
}

/// Decodes a whole dynmesh stream.
///
/// Returns ``(positions, faces)``: positions an ndarray (frames, vertices, 3) of
/// float32 (owning the decoder's buffer, no copy); faces an ndarray (faces, 3) of
/// uint32 when every face is a triangle, else a list of 1-D uint32 arrays (one per
/// polygon, in stream order).
///
/// Raises DecodeError (with the decoder's message: truncated, corrupt, not a dynmesh
/// stream, over the default limits) and TypeError when data is not bytes-like.
/// The GIL is released while decoding.
#[pyfunction]
fn decode<'py>(py: Python<'py>, data: &Bound<'py, PyAny>) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    let data = stream_bytes(data)?;
    let bytes = data.as_bytes();
    let seq = py
        .detach(|| guard(|| dynmesh::decode(bytes, &DecodeOptions::default())))
        .map_err(internal)?
        .map_err(decode_error)?;
    sequence_to_py(py, seq)
}

type StreamDecoder<'a> = dynmesh::Decoder<'a>;

self_cell::self_cell!(
    /// A streaming decoder together with the bytes object it reads.
    struct DecoderCell {
        owner: Py<PyBytes>,
        #[not_covariant]
        dependent: StreamDecoder,
    }
);

/// A streaming decoder: iterating yields one ndarray (vertices, 3) of float32 per
/// frame, decoded on demand (the decoder holds two frames of state, not the whole
/// sequence). ``len()`` is the frame count; the object is its own iterator, so it can
/// be iterated once. The header and faces are read at construction (DecodeError when
/// they are bad); a stream cut inside its frames yields every complete frame, then
/// raises DecodeError. The GIL is released while each frame decodes.
#[pyclass(module = "dynmesh", name = "Decoder")]
struct PyDecoder {
    cell: DecoderCell,
    vertex_count: usize,
    frame_count: usize,
    faces: Py<PyAny>,
}

#[pymethods]
impl PyDecoder {
    #[new]
    fn new(py: Python<'_>, data: &Bound<'_, PyAny>) -> PyResult<Self> {
        let owner = stream_bytes(data)?.unbind();
        let options = DecodeOptions::default();
        let cell =
            guard(|| DecoderCell::try_new(owner, |b| StreamDecoder::new(b.as_bytes(py), &options)))
                .map_err(internal)?
                .map_err(decode_error)?;
        let (vertex_count, frame_count, faces) = cell.with_dependent(|_, d| {
            let h = d.header();
            (
                h.vertex_count as usize,
                h.frame_count as usize,
                faces_to_py(py, d.connectivity()),
            )
        });
        Ok(PyDecoder {
            cell,
            vertex_count,
            frame_count,
            faces: faces?,
        })
    }

    /// Vertices per frame.
    #[getter]
    fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Frames in the stream (from its header).
    #[getter]
    fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// Frames decoded so far.
    #[getter]
    fn frames_decoded(&self) -> usize {
        self.cell.with_dependent(|_, d| d.frames_decoded())
    }

    /// The faces: an ndarray (faces, 3) of uint32 when all are triangles, else a list
    /// of 1-D uint32 arrays (as ``decode`` returns them).
    #[getter]
    fn faces(&self, py: Python<'_>) -> Py<PyAny> {
        self.faces.clone_ref(py)
    }

    /// The quantisation step (0.0 for a lossless stream).
    #[getter]
    fn step(&self) -> f64 {
        self.cell.with_dependent(|_, d| match d.header().coding {
            Coding::Raw => 0.0,
            Coding::Predictive => d.header().step,
        })
    }

    /// True when the stream stores raw float32 (encoded with ``lossless=True``).
    #[getter]
    fn lossless(&self) -> bool {
        self.cell
            .with_dependent(|_, d| d.header().coding == Coding::Raw)
    }

    /// Frame timing ``(start, step)`` when the source had one (point caches), else None.
    #[getter]
    fn timing(&self) -> Option<(f32, f32)> {
        self.cell
            .with_dependent(|_, d| d.header().timing.map(|t| (t.start, t.step)))
    }

    /// The predictor of the frame decoded last (None before the first frame and for
    /// lossless streams).
    #[getter]
    fn last_predictor(&self) -> Option<&'static str> {
        self.cell
            .with_dependent(|_, d| d.last_predictor().map(Predictor::name))
    }

    fn __len__(&self) -> usize {
        self.frame_count
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(
        mut slf: PyRefMut<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArray2<f32>>>> {
        let frame = PyArray2::<f32>::zeros(py, [slf.vertex_count, 3], false);
        let more = {
            let mut rw = frame.readwrite();
            let out = rw
                .as_slice_mut()
                .map_err(|e| internal(format!("internal error: {e}")))?;
            slf.cell
                .with_dependent_mut(|_, d| py.detach(|| guard(|| d.next_frame_into(out))))
                .map_err(internal)?
                .map_err(decode_error)?
        };
        Ok(more.then_some(frame))
    }

    fn __repr__(&self) -> String {
        format!(
            "<dynmesh.Decoder: {} frames of {} vertices, {} decoded>",
            self.frame_count,
            self.vertex_count,
            self.frames_decoded()
        )
    }
}

/// What `evaluate` measures, computed without the GIL.
struct Evaluation {
    stats: dynmesh::EncodeStats,
    distortion: dynmesh::Distortion,
    encode_seconds: f64,
    decode_seconds: f64,
}

fn run_evaluation(seq: &Sequence, options: &EncodeOptions) -> PyResult<Evaluation> {
    let t = Instant::now();
    let (bytes, stats) = dynmesh::encode_with_stats(seq, options).map_err(encode_error)?;
    let encode_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let decoded = dynmesh::decode(&bytes, &DecodeOptions::default()).map_err(decode_error)?;
    let decode_seconds = t.elapsed().as_secs_f64();
    let distortion = dynmesh::distortion(seq, &decoded)
        .ok_or_else(|| internal("decoded sequence has other counts".into()))?;
    Ok(Evaluation {
        stats,
        distortion,
        encode_seconds,
        decode_seconds,
    })
}

/// Encodes and decodes in memory and measures size, error and speed, like
/// ``dynmesh eval --json``; the dict has the CLI's keys: vertices, frames, triangles,
/// bytes, bytes_connectivity, bytes_frames, bpvf, bpvf_geometry, kg, kg_temporal,
/// max_error, max_error_rel, rmse_rel, step, error_bound (every coordinate decodes
/// within this of its input, before float32 rounding: step with rdo, step/2 without,
/// 0 for lossless), encode_seconds, decode_seconds, encode_vertex_frames_per_second,
/// decode_vertex_frames_per_second, predictor_counts (a dict: predictor name ->
/// frames), residual_bits, residual_entropy_bits, coder_overhead, reference_window,
/// long_term_frames (frames predicted from an older frame than the previous one) and
/// quantised_trials (whole-frame predictor trials the encoder ran: one a frame with a
/// fixed predictor, more with auto).
/// Arguments and errors
/// as for ``encode``.
#[pyfunction]
#[pyo3(signature = (positions, faces, *, bits=None, step=None, lossless=false, predictor="auto", predictors=None, spatial="multi-parallelogram", rdo=true, reference_window=0, residual_coding="rans-temporal", lookahead=true, frame_groups=true))]
#[allow(clippy::too_many_arguments)]
fn evaluate<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    bits: Option<i64>,
    step: Option<f64>,
    lossless: bool,
    predictor: &str,
    predictors: Option<Vec<String>>,
    spatial: &str,
    rdo: bool,
    reference_window: usize,
    residual_coding: &str,
    lookahead: bool,
    frame_groups: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let options = encode_options(
        bits,
        step,
        lossless,
        predictor,
        predictors,
        spatial,
        rdo,
        reference_window,
        residual_coding,
        lookahead,
        frame_groups,
    )?;
    let seq = sequence_from(py, positions, faces)?;
    let ev = py
        .detach(|| guard(|| run_evaluation(&seq, &options)))
        .map_err(internal)??;
    let (v, f) = (seq.vertex_count(), seq.frame_count());
    let vf = (v * f) as f64;
    let s = &ev.stats;
    let d = &ev.distortion;
    let counts = PyDict::new(py);
    for (p, n) in &s.predictor_counts {
        counts.set_item(p.name(), n)?;
    }
    let overhead = if s.residual_entropy_bits > 0.0 {
        s.residual_bits as f64 / s.residual_entropy_bits - 1.0
    } else {
        0.0
    };
    let out = PyDict::new(py);
    out.set_item("vertices", v)?;
    out.set_item("frames", f)?;
    out.set_item("triangles", seq.connectivity().triangle_count())?;
    out.set_item("bytes", s.bytes)?;
    out.set_item("bytes_connectivity", s.bytes_connectivity)?;
    out.set_item("bytes_frames", s.bytes_frames)?;
    out.set_item("bpvf", dynmesh::bpvf(s.bytes, v, f))?;
    out.set_item("bpvf_geometry", dynmesh::bpvf(s.bytes_frames, v, f))?;
    out.set_item("kg", d.kg)?;
    out.set_item("kg_temporal", d.kg_temporal)?;
    out.set_item("max_error", d.max_error)?;
    out.set_item("max_error_rel", d.max_error_rel)?;
    out.set_item("rmse_rel", d.rmse_rel)?;
    out.set_item("step", s.step)?;
    out.set_item("error_bound", s.error_bound)?;
    out.set_item("reference_window", s.reference_window)?;
    out.set_item("long_term_frames", s.long_term_frames)?;
    out.set_item("quantised_trials", s.quantised_trials)?;
    out.set_item("encode_seconds", ev.encode_seconds)?;
    out.set_item("decode_seconds", ev.decode_seconds)?;
    out.set_item(
        "encode_vertex_frames_per_second",
        vf / ev.encode_seconds.max(1e-12),
    )?;
    out.set_item(
        "decode_vertex_frames_per_second",
        vf / ev.decode_seconds.max(1e-12),
    )?;
    out.set_item("predictor_counts", counts)?;
    out.set_item("residual_bits", s.residual_bits)?;
    out.set_item("residual_entropy_bits", s.residual_entropy_bits)?;
    out.set_item("coder_overhead", overhead)?;
    Ok(out)
}

fn is_dmc(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("dmc"))
}

/// A failed file operation as a `FormatError` naming the file.
fn file_error(path: &Path, e: std::io::Error) -> PyErr {
    errors::FormatError::new_err(format!("{}: {e}", path.display()))
}

/// Reads an animated mesh, detecting the input as the command-line tool does: a
/// directory of per-frame .obj/.off/.ply files (natural order), a folder holding
/// NAME.pc2 or NAME.mdd with NAME.obj, a .pc2 or .mdd file (faces from ``mesh``, else
/// NAME.obj beside it), a single .obj/.off/.ply (one frame), or a .dmc stream (decoded).
///
/// Returns ``(positions, faces)`` as ``decode`` does. Raises FormatError (naming the
/// file and the line, frame or byte) and, for a .dmc, DecodeError. The GIL is released
/// while reading.
#[pyfunction]
#[pyo3(signature = (path, mesh=None))]
fn read(py: Python<'_>, path: PathBuf, mesh: Option<PathBuf>) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    let seq = py
        .detach(|| {
            guard(|| -> PyResult<Sequence> {
                if is_dmc(&path) {
                    let bytes = std::fs::read(&path).map_err(|e| file_error(&path, e))?;
                    return dynmesh::decode(&bytes, &DecodeOptions::default()).map_err(|e| {
                        errors::DecodeError::new_err(format!("{}: {e}", path.display()))
                    });
                }
                let opts = ReadOptions { mesh, threads: 0 };
                dynmesh_io::read_sequence(&path, &opts).map_err(io_error)
            })
        })
        .map_err(internal)??;
    sequence_to_py(py, seq)
}

/// Writes an animated mesh. ``format`` is one of "obj", "off", "ply" (binary
/// little-endian; also "ply-binary"), "ply-ascii" (directories of per-frame files),
/// "pc2", "mdd" (the point cache, plus NAME.obj with frame 0 and the faces beside it)
/// or "dmc" (a lossless dynmesh stream; use ``encode`` for lossy). When None it is
/// guessed from the path: .pc2, .mdd, .dmc, or a directory of OBJ frames for a path
/// without extension, ending in "/" or naming an existing directory.
///
/// Raises ValueError for an unknown format or invalid positions/faces, FormatError when
/// the files cannot be written. The GIL is released while writing.
#[pyfunction]
#[pyo3(signature = (path, positions, faces, format=None))]
fn write(
    py: Python<'_>,
    path: PathBuf,
    positions: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    format: Option<&str>,
) -> PyResult<()> {
    let dmc = match format {
        Some(f) => f.eq_ignore_ascii_case("dmc"),
        None => is_dmc(&path),
    };
    let output = if dmc {
        None
    } else {
        Some(match format {
            Some(name) => OutputFormat::parse(name).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "unknown output format '{name}': expected obj, off, ply, ply-ascii, pc2, mdd or dmc"
                ))
            })?,
            None => OutputFormat::from_path(&path).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "cannot tell the output format from {}: give a .pc2, .mdd or .dmc file, a directory, or format=",
                    path.display()
                ))
            })?,
        })
    };
    let seq = sequence_from(py, positions, faces)?;
    py.detach(|| {
        guard(|| -> PyResult<()> {
            match output {
                Some(f) => dynmesh_io::write_sequence(&path, &seq, f).map_err(io_error),
                None => {
                    let opts = EncodeOptions {
                        quantisation: Quantisation::Lossless,
                        ..EncodeOptions::default()
                    };
                    let bytes = dynmesh::encode(&seq, &opts).map_err(encode_error)?;
                    std::fs::write(&path, bytes).map_err(|e| file_error(&path, e))
                }
            }
        })
    })
    .map_err(internal)?
}

/// Counts of the connectivity, as ``dynmesh info`` reports them: a dict with vertices,
/// faces, triangles (of the fan triangulation), polygons (faces that are not
/// triangles), edges, boundary_edges, non_manifold_edges, components,
/// unreferenced_vertices, degenerate_faces (a repeated index), duplicate_faces.
///
/// Raises ValueError when a face refers to a vertex >= vertex_count.
#[pyfunction]
fn topology<'py>(
    py: Python<'py>,
    faces: &Bound<'py, PyAny>,
    vertex_count: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let c = faces_from(faces)?;
    if vertex_count > u32::MAX as usize {
        return Err(PyValueError::new_err(format!(
            "vertex_count {vertex_count} exceeds 2^32 - 1"
        )));
    }
    for (i, f) in c.faces().enumerate() {
        if let Some(&bad) = f.iter().find(|&&x| x as usize >= vertex_count) {
            return Err(PyValueError::new_err(format!(
                "face {i} refers to vertex {bad}, but there are {vertex_count} vertices"
            )));
        }
    }
    let r = py
        .detach(|| guard(|| TopologyReport::compute(&c, vertex_count)))
        .map_err(internal)?;
    let out = PyDict::new(py);
    for (k, v) in [
        ("vertices", r.vertices),
        ("faces", r.faces),
        ("triangles", r.triangles),
        ("polygons", r.polygons),
        ("edges", r.edges),
        ("boundary_edges", r.boundary_edges),
        ("non_manifold_edges", r.non_manifold_edges),
        ("components", r.components),
        ("unreferenced_vertices", r.unreferenced_vertices),
        ("degenerate_faces", r.degenerate_faces),
        ("duplicate_faces", r.duplicate_faces),
    ] {
        out.set_item(k, v)?;
    }
    Ok(out)
}

/// The native part of the ``dynmesh`` package; import ``dynmesh`` instead.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DynmeshError", py.get_type::<errors::DynmeshError>())?;
    m.add("DecodeError", py.get_type::<errors::DecodeError>())?;
    m.add("EncodeError", py.get_type::<errors::EncodeError>())?;
    m.add("FormatError", py.get_type::<errors::FormatError>())?;
    m.add_class::<PyDecoder>()?;
    m.add_function(wrap_pyfunction!(encode, m)?)?;
    m.add_function(wrap_pyfunction!(decode, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(write, m)?)?;
    m.add_function(wrap_pyfunction!(topology, m)?)?;
    Ok(())
}
