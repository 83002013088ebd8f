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
    Coding, DecodeOptions, EncodeOptions, KeyframeInterval, Predictor, PredictorChoice,
    Quantisation, ResidualCoding, Sequence, Timing, TopologyReport,
};
use dynmesh_io::{OutputFormat, ReadOptions};
use numpy::{PyArray2, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyIndexError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{
    PyBool, PyByteArray, PyBytes, PyDict, PyInt, PyMemoryView, PySlice, PySliceMethods, PyString,
};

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
    name.trim().parse::<Predictor>().map_err(|_| {
        PyValueError::new_err(format!(
            "unknown {what} '{name}': expected one of {}",
            Predictor::names()
        ))
    })
}

/// The key-frame interval a Python value asks for: None (the profile's), "none", an
/// int number of frames (0: none) or a string such as "48", "2s" or "0.5s".
fn keyframe_interval_from(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<KeyframeInterval>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let bad = || {
        PyTypeError::new_err(format!(
            "keyframe_interval must be None, \"none\", an int (frames) or a string such as \"2s\", not {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    };
    if obj.is_instance_of::<PyBool>() {
        return Err(bad());
    }
    if let Ok(text) = obj.cast::<PyString>() {
        let text = text.to_cow()?;
        return text
            .trim()
            .parse::<KeyframeInterval>()
            .map(Some)
            .map_err(PyValueError::new_err);
    }
    if obj.is_instance_of::<PyInt>() {
        let n: i64 = obj.extract()?;
        let n = u32::try_from(n).map_err(|_| {
            PyValueError::new_err(format!(
                "keyframe_interval must be 0 (none) to 2^32 - 1 frames, not {n}"
            ))
        })?;
        return Ok(Some(match n {
            0 => KeyframeInterval::None,
            n => KeyframeInterval::Frames(n),
        }));
    }
    Err(bad())
}

/// The keyword arguments of `encode` and `evaluate` that make the encoder options.
struct OptionArgs<'a, 'py> {
    bits: Option<i64>,
    step: Option<f64>,
    lossless: bool,
    profile: &'a str,
    predictor: &'a str,
    predictors: Option<Vec<String>>,
    spatial: Option<&'a str>,
    rdo: Option<bool>,
    reference_window: Option<usize>,
    residual_coding: Option<&'a str>,
    lookahead: Option<bool>,
    keyframe_interval: Option<&'a Bound<'py, PyAny>>,
    index: bool,
    order: &'a str,
}

/// The encoder options the keyword arguments ask for: the profile's, each option
/// given (not None) overriding it; exactly one of bits, step, lossless (bits=12 when
/// none is given).
fn encode_options(a: OptionArgs<'_, '_>) -> PyResult<EncodeOptions> {
    let profile = a.profile.trim().parse::<dynmesh::Profile>().map_err(|_| {
        PyValueError::new_err(format!(
            "profile must be 'default', 'paper' or 'fast', not '{}'",
            a.profile
        ))
    })?;
    let base = EncodeOptions::from_profile(profile);
    let given =
        usize::from(a.bits.is_some()) + usize::from(a.step.is_some()) + usize::from(a.lossless);
    if given > 1 {
        return Err(PyValueError::new_err(
            "give at most one of bits, step and lossless",
        ));
    }
    let quantisation = if a.lossless {
        Quantisation::Lossless
    } else if let Some(s) = a.step {
        Quantisation::Step(s)
    } else {
        let b = a.bits.unwrap_or(12);
        let b = u32::try_from(b)
            .map_err(|_| PyValueError::new_err(format!("bits must be 1 to 30, not {b}")))?;
        Quantisation::Bits(b)
    };
    let predictor = if a.predictor.trim().eq_ignore_ascii_case("auto") {
        match a.predictors {
            // (the profile's set: mvavg, mvavg2, mvrot-fast; the paper's angle, mvavg)
            None => base.predictor.clone(),
            Some(names) => {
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
            }
        }
    } else {
        PredictorChoice::Fixed(predictor_named(a.predictor, "predictor (or 'auto')")?)
    };
    let spatial_predictor = match a.spatial {
        None => base.spatial_predictor,
        Some(spatial) => {
            let p = predictor_named(spatial, "spatial predictor")?;
            if !p.is_spatial() {
                return Err(PyValueError::new_err(format!(
                    "spatial must be multi-parallelogram, parallelogram or average, not {spatial}"
                )));
            }
            p
        }
    };
    let residual_coding = match a.residual_coding {
        None => base.residual_coding,
        Some(name) => name.trim().parse::<ResidualCoding>().map_err(|_| {
            PyValueError::new_err(format!(
                "residual_coding must be rans-temporal or v1, not '{name}'"
            ))
        })?,
    };
    let keyframe_interval =
        keyframe_interval_from(a.keyframe_interval)?.unwrap_or(base.keyframe_interval);
    Ok(EncodeOptions {
        quantisation,
        predictor,
        spatial_predictor,
        rdo: a.rdo.unwrap_or(base.rdo),
        reference_window: a.reference_window.unwrap_or(base.reference_window),
        residual_coding,
        lookahead: a.lookahead.unwrap_or(base.lookahead),
        keyframe_interval,
        index: a.index,
        order: a.order.trim().parse::<dynmesh::Order>().map_err(|_| {
            PyValueError::new_err(format!(
                "order must be 'full', 'vertices' or 'none', not '{}'",
                a.order
            ))
        })?,
        ..base
    })
}

/// The `timing=(start, step)` argument of `encode` and `evaluate` (a ValueError unless
/// both are finite and step is positive).
fn timing_from(timing: Option<(f64, f64)>) -> PyResult<Option<Timing>> {
    let Some((start, step)) = timing else {
        return Ok(None);
    };
    let ok = |x: f64| x.is_finite() && (x as f32).is_finite();
    if !(ok(start) && ok(step) && step > 0.0) {
        return Err(PyValueError::new_err(format!(
            "timing must be (start, step) with both finite and step positive, not ({start}, {step})"
        )));
    }
    Ok(Some(Timing {
        start: start as f32,
        step: step as f32,
    }))
}

/// A sequence from positions and faces, with the frame rate attached (a ValueError
/// when it is not positive and finite).
fn sequence_with_rate(
    py: Python<'_>,
    positions: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    frame_rate: Option<f64>,
) -> PyResult<Sequence> {
    if let Some(fps) = frame_rate {
        if !(fps.is_finite() && fps > 0.0 && (fps as f32).is_finite() && fps as f32 > 0.0) {
            return Err(PyValueError::new_err(format!(
                "frame_rate must be positive and finite (frames per second), not {fps}"
            )));
        }
    }
    Ok(sequence_from(py, positions, faces)?.with_frame_rate(frame_rate.map(|f| f as f32)))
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

/// Compresses an animated mesh into a dynmesh stream (bytes, format 1.0).
///
/// positions: ndarray (frames, vertices, 3) of float32 or float64 (float64 is
///     converted to float32, the codec's precision).
/// faces: ndarray (faces, 3) of integers (or (faces, k) for k-gons), or a list of
///     polygons, each a list or 1-D array of vertex indices. Kept exactly as given.
/// bits / step / lossless: at most one. ``bits=N`` sets the quantisation step to the
///     bounding-box diagonal / 2^N (1..30; 12 when nothing is given); ``step`` sets it
///     directly; ``lossless=True`` stores raw float32. With the default profile every
///     decoded coordinate is within one step of the input; with ``rdo=False`` (and the
///     paper's profile) within step/2 (plus float32 rounding in both cases).
/// profile: "default" (auto over mvavg, mvavg2 and mvrot-fast, multi-parallelogram
///     key frames, rANS residuals with temporal and neighbour shifts, rate-distortion
///     optimised quantisation, long-term references, look-ahead) or "paper" (the
///     paper's setup: auto over angle and mvavg, parallelogram key frames, the order-0
///     "v1" residual coding, rounding to the nearest index, the previous frame only)
///     or "fast" (decoding first: format 1.1's grid coding, with the default's
///     quantisation and rate-distortion optimisation; predictor, spatial and residual
///     options do not apply to it).
///     The options below that default to None take the profile's value; any other
///     value overrides it.
/// predictor: "auto" (per frame, the cheapest of ``predictors``) or one of
///     "mvrot-fast", "mvavg", "mvavg2", "angle", "elp", "parallelogram",
///     "multi-parallelogram", "average".
/// predictors: the candidates of "auto" (None: the profile's, ["mvavg", "mvavg2",
///     "mvrot-fast"] or the paper's ["mvavg", "angle"]).
/// spatial: key-frame predictor, "multi-parallelogram" (the default profile's: the
///     mean of all the vertex's parallelograms), "parallelogram" (the paper's) or
///     "average".
/// rdo: rate-distortion optimised quantisation (on in the default profile): the
///     encoder may take a residual's index one step towards zero where that saves more
///     bits than it costs in squared error. The stream format and decoders are the
///     same. ``rdo=False`` rounds every residual to the nearest index (always so with
///     "v1").
/// reference_window: long-term references: 0 (the default profile's) lets the encoder
///     find frames that an earlier frame than the previous one predicts better (the
///     cycles of a looping clip; up to 64 frames back), 1 (the paper's) predicts from
///     the previous frame only, 2..256 looks that far back.
/// residual_coding: "rans-temporal" (the default profile's: each residual less a
///     per-frame share of the same vertex's residual in the previous frame, then less
///     a share of its coded neighbours' mean residual, context-modelled rANS) or "v1"
///     (the paper's order-0 coding; it always rounds to the nearest index).
/// lookahead: on frames of fewer than 2048 vertices whose two smallest "auto" trials
///     are within 5%, code the next frame after each and keep the smaller pair (on in
///     the default profile; the same stream format; never with "v1"). ``False``
///     chooses each frame by its own size, encoding small meshes up to twice as fast.
/// keyframe_interval: where key frames go (each starts a segment that ``Decoder.seek``
///     and indexing jump to, decoded independently): None (the default:
///     ``dynmesh.DEFAULT_KEYFRAME_INTERVAL``, a number of seconds such as "5s"), "none"
///     (frame 0 only), an int number of frames (0: none) or a string "N" (frames) or
///     "Ns" / "0.5s" (seconds at ``frame_rate``; ``dynmesh.DEFAULT_FRAME_RATE``, 30
///     fps, when None).
/// index: write the seek index (SIDX, the default; only when there are several key
///     frames), so that a reader finds every key frame without reading the frames
///     before it; ``False`` leaves it out (seeking then skips from chunk to chunk).
/// frame_rate: the playback rate in frames per second, stored in the stream
///     (``Decoder.frame_rate``); None leaves it unknown.
/// order: how much of the input's order the stream restores: "full" (the default:
///     vertex order, face order, each face's first corner), "vertices" (the vertex
///     order; the faces come in the codec's order: enough for a point cache applied to
///     the user's own mesh, 48-75% of the connectivity saved) or "none" (the codec's
///     own order; the decoded vertices are renumbered).
/// timing: ``(start, step)``, the time of frame 0 and the time between frames in
///     frames of the host application (as PC2 caches carry it; ``Decoder.timing``
///     gives it back); None stores none.
///
/// Raises ValueError for invalid input (shape, out-of-range index, NaN) or options,
/// TypeError for wrong types, EncodeError when the options cannot code this sequence.
/// The GIL is released while encoding.
#[pyfunction]
#[pyo3(signature = (positions, faces, *, bits=None, step=None, lossless=false, profile="default", predictor="auto", predictors=None, spatial=None, rdo=None, reference_window=None, residual_coding=None, lookahead=None, keyframe_interval=None, index=true, frame_rate=None, order="full", timing=None, threads=0))]
#[allow(clippy::too_many_arguments)]
fn encode<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    bits: Option<i64>,
    step: Option<f64>,
    lossless: bool,
    profile: &str,
    predictor: &str,
    predictors: Option<Vec<String>>,
    spatial: Option<&str>,
    rdo: Option<bool>,
    reference_window: Option<usize>,
    residual_coding: Option<&str>,
    lookahead: Option<bool>,
    keyframe_interval: Option<Bound<'py, PyAny>>,
    index: bool,
    frame_rate: Option<f64>,
    order: &str,
    timing: Option<(f64, f64)>,
    threads: usize,
) -> PyResult<Bound<'py, PyBytes>> {
    let options = encode_options(OptionArgs {
        bits,
        step,
        lossless,
        profile,
        predictor,
        predictors,
        spatial,
        rdo,
        reference_window,
        residual_coding,
        lookahead,
        keyframe_interval: keyframe_interval.as_ref(),
        index,
        order,
    })?;
    let options = EncodeOptions { threads, ..options };
    let seq =
        sequence_with_rate(py, positions, faces, frame_rate)?.with_timing(timing_from(timing)?);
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
/// frame, decoded on demand (the decoder holds the frames prediction needs, not the
/// whole sequence). ``len()`` is the frame count; the object is its own iterator.
/// ``seek(i)`` makes the next iteration yield frame i, and ``decoder[i]`` returns frame
/// i (a slice gives an ndarray (n, vertices, 3)); both decode from the key frame at or
/// before i and give the same bits as iterating from the start. The header and faces
/// are read at construction (DecodeError when they are bad); a stream cut inside its
/// frames yields every complete frame group, then raises DecodeError. The GIL is
/// released while frames decode.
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
            Coding::Predictive | Coding::Grid => d.header().step,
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

    /// The playback rate in frames per second stored in the stream, or None.
    #[getter]
    fn frame_rate(&self) -> Option<f64> {
        self.cell
            .with_dependent(|_, d| d.header().frame_rate.map(f64::from))
    }

    /// Frames from one key frame to the next (0: frame 0 is the only key frame).
    #[getter]
    fn keyframe_interval(&self) -> u32 {
        self.cell
            .with_dependent(|_, d| d.header().keyframe_interval)
    }

    /// Goes to frame ``i``: the next iteration yields it (a negative ``i`` counts from
    /// the end). Decodes from the key frame at or before it; a seek forward within the
    /// segment being decoded decodes on. Raises IndexError when out of range,
    /// DecodeError when the stream cannot be decoded up to the frame.
    fn seek(&mut self, py: Python<'_>, i: isize) -> PyResult<()> {
        let frame = self.frame_index(i)?;
        self.seek_to(py, frame)
    }

    /// Frame ``i`` as an ndarray (vertices, 3) of float32 (negative ``i`` counts from
    /// the end; IndexError when out of range), or for a slice the frames it selects as
    /// an ndarray (n, vertices, 3). Seeks: iterating afterwards yields the frame after
    /// the last one returned.
    fn __getitem__<'py>(
        &mut self,
        py: Python<'py>,
        key: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Ok(slice) = key.cast::<PySlice>() {
            let ind = slice.indices(self.frame_count as isize)?;
            let n = ind.slicelength;
            let frames: Vec<usize> = (0..n)
                .map(|k| (ind.start + k as isize * ind.step) as usize)
                .collect();
            let out = PyArray3::<f32>::zeros(py, [n, self.vertex_count, 3], false);
            {
                let mut rw = out.readwrite();
                let flat = rw
                    .as_slice_mut()
                    .map_err(|e| internal(format!("internal error: {e}")))?;
                let len = self.vertex_count * 3;
                let cell = &mut self.cell;
                py.detach(|| {
                    guard(|| {
                        cell.with_dependent_mut(|_, d| -> Result<(), dynmesh::DecodeError> {
                            for (k, &f) in frames.iter().enumerate() {
                                d.seek(f)?;
                                read_frame(d, &mut flat[k * len..(k + 1) * len])?;
                            }
                            Ok(())
                        })
                    })
                })
                .map_err(internal)?
                .map_err(decode_error)?;
            }
            return Ok(out.into_any());
        }
        let i: isize = if key.is_instance_of::<PyInt>() || key.hasattr("__index__")? {
            key.extract()?
        } else {
            return Err(PyTypeError::new_err(format!(
                "Decoder indices must be integers or slices, not {}",
                key.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            )));
        };
        let frame = self.frame_index(i)?;
        self.seek_to(py, frame)?;
        let out = PyArray2::<f32>::zeros(py, [self.vertex_count, 3], false);
        {
            let mut rw = out.readwrite();
            let flat = rw
                .as_slice_mut()
                .map_err(|e| internal(format!("internal error: {e}")))?;
            self.cell
                .with_dependent_mut(|_, d| py.detach(|| guard(|| read_frame(d, flat))))
                .map_err(internal)?
                .map_err(decode_error)?;
        }
        Ok(out.into_any())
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

impl PyDecoder {
    /// `i` as a frame number (negative counts from the end), or an IndexError.
    fn frame_index(&self, i: isize) -> PyResult<usize> {
        let n = self.frame_count as isize;
        let f = if i < 0 { i + n } else { i };
        if (0..n).contains(&f) {
            Ok(f as usize)
        } else {
            Err(PyIndexError::new_err(format!(
                "frame {i} out of range: the stream has {n} frames"
            )))
        }
    }

    fn seek_to(&mut self, py: Python<'_>, frame: usize) -> PyResult<()> {
        self.cell
            .with_dependent_mut(|_, d| py.detach(|| guard(|| d.seek(frame))))
            .map_err(internal)?
            .map_err(decode_error)
    }
}

/// Decodes the next frame into `out`; the stream ending before it is an error.
fn read_frame(d: &mut StreamDecoder<'_>, out: &mut [f32]) -> Result<(), dynmesh::DecodeError> {
    if d.next_frame_into(out)? {
        Ok(())
    } else {
        Err(dynmesh::DecodeError::Usage(
            "the stream ended before the frame".into(),
        ))
    }
}

/// What `evaluate` measures, computed without the GIL.
struct Evaluation {
    stream: Vec<u8>,
    stats: dynmesh::EncodeStats,
    distortion: dynmesh::Distortion,
    encode_seconds: f64,
    decode_seconds: f64,
}

fn run_evaluation(seq: &Sequence, options: &EncodeOptions) -> PyResult<Evaluation> {
    let t = Instant::now();
    let (bytes, stats) = dynmesh::Encoder::new(options)
        .encode(seq)
        .map_err(encode_error)?;
    let encode_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let decode_options = DecodeOptions {
        threads: options.threads,
        ..DecodeOptions::default()
    };
    let decoded = dynmesh::decode(&bytes, &decode_options).map_err(decode_error)?;
    let decode_seconds = t.elapsed().as_secs_f64();
    // with order="none" the decoded vertices are renumbered: compare with the input
    // renumbered the same way
    let renumbered;
    let input = if stats.vertex_map.is_empty() {
        seq
    } else {
        renumbered =
            dynmesh::reorder_vertices(seq, &stats.vertex_map, decoded.connectivity().clone())
                .map_err(|e| internal(e.to_string()))?;
        &renumbered
    };
    let distortion = dynmesh::distortion(input, &decoded)
        .ok_or_else(|| internal("decoded sequence has other counts".into()))?;
    Ok(Evaluation {
        stream: bytes,
        stats,
        distortion,
        encode_seconds,
        decode_seconds,
    })
}

/// Encodes and decodes in memory and measures size, error and speed, like
/// ``dynmesh eval --json``; the dict has the CLI's keys: vertices, frames, triangles,
/// bytes, bytes_connectivity, bytes_frames, bytes_index (the seek index, 0 without
/// one: ``index=False`` or a single key frame), key_frames (frame 0 included), keyframe_interval (in frames, 0
/// for frame 0 only), bpvf, bpvf_geometry, kg, kg_temporal, max_error, max_error_rel,
/// rmse_rel, step, error_bound (every coordinate decodes within this of its input,
/// before float32 rounding: step with rdo, step/2 without, 0 for lossless),
/// encode_seconds, decode_seconds, encode_vertex_frames_per_second,
/// decode_vertex_frames_per_second, predictor_counts (a dict: predictor name ->
/// frames), residual_bits, residual_entropy_bits, coder_overhead, reference_window,
/// long_term_frames (frames predicted from an older frame than the previous one) and
/// quantised_trials (whole-frame predictor trials the encoder ran: one a frame with a
/// fixed predictor, more with auto); with ``stream=True`` also stream (the encoded
/// bytes, the same as ``encode`` gives).
/// Arguments and errors as for ``encode``.
#[pyfunction]
#[pyo3(signature = (positions, faces, *, bits=None, step=None, lossless=false, profile="default", predictor="auto", predictors=None, spatial=None, rdo=None, reference_window=None, residual_coding=None, lookahead=None, keyframe_interval=None, index=true, frame_rate=None, order="full", timing=None, threads=0, stream=false))]
#[allow(clippy::too_many_arguments)]
fn evaluate<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    bits: Option<i64>,
    step: Option<f64>,
    lossless: bool,
    profile: &str,
    predictor: &str,
    predictors: Option<Vec<String>>,
    spatial: Option<&str>,
    rdo: Option<bool>,
    reference_window: Option<usize>,
    residual_coding: Option<&str>,
    lookahead: Option<bool>,
    keyframe_interval: Option<Bound<'py, PyAny>>,
    index: bool,
    frame_rate: Option<f64>,
    order: &str,
    timing: Option<(f64, f64)>,
    threads: usize,
    stream: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let options = encode_options(OptionArgs {
        bits,
        step,
        lossless,
        profile,
        predictor,
        predictors,
        spatial,
        rdo,
        reference_window,
        residual_coding,
        lookahead,
        keyframe_interval: keyframe_interval.as_ref(),
        index,
        order,
    })?;
    let options = EncodeOptions { threads, ..options };
    let seq =
        sequence_with_rate(py, positions, faces, frame_rate)?.with_timing(timing_from(timing)?);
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
    out.set_item("bytes_index", s.bytes_index)?;
    out.set_item("key_frames", s.key_frames)?;
    out.set_item("keyframe_interval", s.keyframe_interval)?;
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
    if stream {
        out.set_item("stream", PyBytes::new(py, &ev.stream))?;
    }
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
/// Returns ``(positions, faces)`` as ``decode`` does; with ``with_timing=True``
/// ``(positions, faces, frame_rate, timing)``, the frame rate (fps) and timing
/// ``(start, step)`` the input carries (a PC2's timing, a glTF clip's rate) or None.
/// ``threads`` reads frame files and bakes glTF in parallel (0: every core, at most 8).
/// Raises FormatError (naming the file and the line, frame or byte) and, for a .dmc,
/// DecodeError. The GIL is released while reading.
#[pyfunction]
#[pyo3(signature = (path, mesh=None, threads=0, with_timing=false))]
fn read(
    py: Python<'_>,
    path: PathBuf,
    mesh: Option<PathBuf>,
    threads: usize,
    with_timing: bool,
) -> PyResult<Py<PyAny>> {
    let seq = py
        .detach(|| {
            guard(|| -> PyResult<Sequence> {
                if is_dmc(&path) {
                    let bytes = std::fs::read(&path).map_err(|e| file_error(&path, e))?;
                    return dynmesh::decode(&bytes, &DecodeOptions::default()).map_err(|e| {
                        errors::DecodeError::new_err(format!("{}: {e}", path.display()))
                    });
                }
                let opts = ReadOptions { mesh, threads };
                dynmesh_io::read_sequence(&path, &opts).map_err(io_error)
            })
        })
        .map_err(internal)??;
    let rate = seq.frame_rate().map(f64::from);
    let timing = seq.timing().map(|t| (t.start, t.step));
    let (positions, faces) = sequence_to_py(py, seq)?;
    let out = if with_timing {
        (positions, faces, rate, timing)
            .into_pyobject(py)?
            .into_any()
    } else {
        (positions, faces).into_pyobject(py)?.into_any()
    };
    Ok(out.unbind())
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

/// The inputs under ``roots`` (files or folder trees) as ``dynmesh encode SRC -o
/// OUTDIR/`` finds them (docs/cli.md, "Many inputs"): a list of ``(input, output,
/// input_bytes)``, ``output`` the stream's path relative to the output folder. The
/// folder ``exclude`` is not walked. Raises FormatError when a folder cannot be listed
/// or two inputs would share an output.
#[pyfunction]
#[pyo3(signature = (roots, exclude=None))]
fn find_inputs(
    roots: Vec<PathBuf>,
    exclude: Option<PathBuf>,
) -> PyResult<Vec<(String, String, u64)>> {
    let plan = dynmesh_io::batch::find_inputs(&roots, exclude.as_deref()).map_err(io_error)?;
    Ok(plan
        .into_iter()
        .map(|b| {
            let s = |p: &Path| p.to_string_lossy().into_owned();
            (s(&b.input), s(&b.output), b.bytes)
        })
        .collect())
}

/// The native part of the ``dynmesh`` package; import ``dynmesh`` instead.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "DEFAULT_KEYFRAME_INTERVAL",
        dynmesh::encoder::DEFAULT_KEYFRAME_INTERVAL.to_string(),
    )?;
    m.add(
        "DEFAULT_FRAME_RATE",
        f64::from(dynmesh::encoder::DEFAULT_FRAME_RATE),
    )?;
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
    m.add_function(wrap_pyfunction!(find_inputs, m)?)?;
    Ok(())
}
