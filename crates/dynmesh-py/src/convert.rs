//! Conversions between numpy arrays / Python sequences and the codec's types.
//!
//! Positions go into a [`Sequence`], which owns its `Vec<f32>`: a C-contiguous float32
//! array is copied once with `memcpy` (no intermediate), a float64 or strided array is
//! converted element by element into that same single buffer. Going out, decoded
//! positions are handed to numpy without a copy (the array takes ownership of the
//! decoder's `Vec<f32>`).

use dynmesh::{Connectivity, Sequence};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

/// `obj` as a numpy array, or `None` when it is not one.
fn as_array<'a, 'py>(obj: &'a Bound<'py, PyAny>) -> Option<&'a Bound<'py, PyUntypedArray>> {
    obj.cast::<PyUntypedArray>().ok()
}

fn dtype_name(a: &Bound<'_, PyUntypedArray>) -> String {
    a.dtype()
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into())
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Positions `(F, V, 3)` of float32 or float64 as `(frames, vertices, flat f32 buffer)`.
/// Anything that is not an ndarray goes through `numpy.asarray` first.
pub fn positions_from(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
) -> PyResult<(usize, usize, Vec<f32>)> {
    let converted: Bound<'_, PyAny>;
    let arr = match as_array(obj) {
        Some(a) => a,
        None => {
            converted = py
                .import("numpy")?
                .call_method1("asarray", (obj,))
                .map_err(|e| {
                    PyTypeError::new_err(format!(
                        "positions must be a numpy array of shape (frames, vertices, 3): {e}"
                    ))
                })?;
            as_array(&converted)
                .ok_or_else(|| PyTypeError::new_err("positions must be a numpy array"))?
        }
    };
    let shape = arr.shape().to_vec();
    if shape.len() != 3 || shape[2] != 3 {
        return Err(PyValueError::new_err(format!(
            "positions must have shape (frames, vertices, 3), got {} (use positions[None] for a single frame)",
            shape_text(&shape)
        )));
    }
    let (frames, vertices) = (shape[0], shape[1]);
    if let Ok(a) = arr.cast::<PyArray3<f32>>() {
        let r = a
            .try_readonly()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        // as_slice also accepts Fortran order, whose memory order is not the logical one
        let flat = match r.as_slice() {
            Ok(s) if a.is_c_contiguous() => s.to_vec(),
            _ => r.as_array().iter().copied().collect(),
        };
        return Ok((frames, vertices, flat));
    }
    if let Ok(a) = arr.cast::<PyArray3<f64>>() {
        let r = a
            .try_readonly()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let flat: Vec<f32> = match r.as_slice() {
            Ok(s) if a.is_c_contiguous() => s.iter().map(|&x| x as f32).collect(),
            _ => r.as_array().iter().map(|&x| x as f32).collect(),
        };
        return Ok((frames, vertices, flat));
    }
    Err(PyTypeError::new_err(format!(
        "positions must be float32 or float64, not {}",
        dtype_name(arr)
    )))
}

/// One index as `u32`, or a `ValueError` naming the face.
fn index(face: usize, value: i64) -> PyResult<u32> {
    u32::try_from(value).map_err(|_| {
        PyValueError::new_err(format!(
            "face {face}: vertex index {value} is not in 0..2^32"
        ))
    })
}

fn push(c: &mut Connectivity, face: usize, corners: &[u32]) -> PyResult<()> {
    if c.corner_count() as u64 + corners.len() as u64 > u64::from(u32::MAX) {
        return Err(PyValueError::new_err(format!(
            "face {face}: more than 2^32-1 face corners in all"
        )));
    }
    c.push_face(corners);
    Ok(())
}

/// An integer ndarray as `int64` (or itself when it already is), for reading indices.
fn integer_array<'py>(arr: &Bound<'py, PyUntypedArray>, what: &str) -> PyResult<Bound<'py, PyAny>> {
    let kind = arr.dtype().kind();
    if kind != b'i' && kind != b'u' {
        return Err(PyTypeError::new_err(format!(
            "{what} must hold integers, not {}",
            dtype_name(arr)
        )));
    }
    arr.call_method1("astype", ("int64",))
}

/// Faces from an `(T, k)` integer ndarray (k >= 3: triangles, quads, ...) or from a
/// sequence of polygons, each a list, tuple or 1-D integer array.
pub fn faces_from(obj: &Bound<'_, PyAny>) -> PyResult<Connectivity> {
    if let Some(arr) = as_array(obj) {
        let shape = arr.shape().to_vec();
        if shape.len() == 1 && shape[0] == 0 {
            return Ok(Connectivity::new());
        }
        if shape.len() != 2 {
            return Err(PyValueError::new_err(format!(
                "faces must be an integer array of shape (faces, 3) or a list of polygons, got shape {}",
                shape_text(&shape)
            )));
        }
        let (t, k) = (shape[0], shape[1]);
        let mut c = Connectivity::with_capacity(t, t * k);
        if let Ok(a) = arr.cast::<PyArray2<u32>>() {
            let r = a
                .try_readonly()
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            let view = r.as_array();
            let mut row = Vec::with_capacity(k);
            for (i, face) in view.outer_iter().enumerate() {
                row.clear();
                row.extend(face.iter().copied());
                push(&mut c, i, &row)?;
            }
            return Ok(c);
        }
        let ints = integer_array(arr, "faces")?;
        let a = ints.cast::<PyArray2<i64>>()?;
        let r = a
            .try_readonly()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let view = r.as_array();
        let mut row = Vec::with_capacity(k);
        for (i, face) in view.outer_iter().enumerate() {
            row.clear();
            for &x in face.iter() {
                row.push(index(i, x)?);
            }
            push(&mut c, i, &row)?;
        }
        return Ok(c);
    }
    if obj.is_instance_of::<pyo3::types::PyString>() || obj.is_instance_of::<pyo3::types::PyBytes>()
    {
        return Err(PyTypeError::new_err(
            "faces must be an integer array of shape (faces, 3) or a list of polygons",
        ));
    }
    let iter = obj.try_iter().map_err(|_| {
        PyTypeError::new_err(format!(
            "faces must be an integer array of shape (faces, 3) or a list of polygons, not {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })?;
    let mut c = Connectivity::new();
    let mut row = Vec::new();
    for (i, item) in iter.enumerate() {
        let item = item?;
        row.clear();
        if let Some(arr) = as_array(&item) {
            if arr.ndim() != 1 {
                return Err(PyValueError::new_err(format!(
                    "face {i}: a polygon must be a 1-D array, got shape {}",
                    shape_text(arr.shape())
                )));
            }
            let ints = integer_array(arr, &format!("face {i}"))?;
            let a = ints.cast::<PyArray1<i64>>()?;
            let r = a
                .try_readonly()
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            for &x in r.as_array().iter() {
                row.push(index(i, x)?);
            }
        } else {
            let values: Vec<i64> = item.extract().map_err(|e: PyErr| {
                PyTypeError::new_err(format!(
                    "face {i}: a polygon must be a sequence of integers: {}",
                    e.value(item.py())
                ))
            })?;
            for x in values {
                row.push(index(i, x)?);
            }
        }
        push(&mut c, i, &row)?;
    }
    Ok(c)
}

/// Builds a sequence; an invalid one (bad index, non-finite coordinate, no frames) is a
/// `ValueError` carrying the codec's message.
pub fn sequence_from(
    py: Python<'_>,
    positions: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
) -> PyResult<Sequence> {
    let (frames, vertices, flat) = positions_from(py, positions)?;
    if frames == 0 {
        return Err(PyValueError::new_err(
            "invalid sequence: positions hold no frame",
        ));
    }
    let connectivity = faces_from(faces)?;
    Sequence::new(vertices, connectivity, flat)
        .map_err(|e| PyValueError::new_err(format!("invalid sequence: {e}")))
}

/// Faces for Python: an `(T, 3)` uint32 array when every face is a triangle (an empty
/// face list too), else a list of 1-D uint32 arrays, one per polygon.
pub fn faces_to_py(py: Python<'_>, c: &Connectivity) -> PyResult<Py<PyAny>> {
    if c.is_triangle_mesh() {
        let flat = c.corners().to_vec().into_pyarray(py);
        return Ok(flat.reshape([c.face_count(), 3])?.into_any().unbind());
    }
    let list = PyList::empty(py);
    for f in c.faces() {
        list.append(PyArray1::from_slice(py, f))?;
    }
    Ok(list.into_any().unbind())
}

/// Positions and faces of a sequence for Python: `(F, V, 3)` float32 (no copy) and
/// [`faces_to_py`].
pub fn sequence_to_py(py: Python<'_>, seq: Sequence) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    let faces = faces_to_py(py, seq.connectivity())?;
    let (frames, vertices) = (seq.frame_count(), seq.vertex_count());
    let (_, _, positions) = seq.into_parts();
    let arr = positions.into_pyarray(py).reshape([frames, vertices, 3])?;
    Ok((arr.into_any().unbind(), faces))
}
