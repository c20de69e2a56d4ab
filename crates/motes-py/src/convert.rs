//! numpy in and out: array-likes to contiguous `f64`/`i64` buffers with
//! shape messages that name the argument, and engine buffers to new arrays.

use motes_core::kinds::{ColliderKind, ForceKind, Params};
use motes_core::{Collider, Force, MotesError};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyDict;

static NUMPY: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

/// The float types the binding offers: the engine's [`motes_core::Real`]
/// that numpy also knows.
pub trait Float: motes_core::Real + numpy::Element {
    /// numpy's name for it.
    const DTYPE: &'static str;
    /// A force of `kind` in this float type.
    fn force(kind: &ForceKind, p: &Params, dim: usize) -> Result<Box<dyn Force<Self>>, MotesError>;
    /// A collider of `kind` in this float type.
    fn collider(
        kind: &ColliderKind,
        p: &Params,
        dim: usize,
    ) -> Result<Box<dyn Collider<Self>>, MotesError>;
}

impl Float for f64 {
    const DTYPE: &'static str = "float64";
    fn force(kind: &ForceKind, p: &Params, dim: usize) -> Result<Box<dyn Force<f64>>, MotesError> {
        (kind.f64)(p, dim)
    }
    fn collider(
        kind: &ColliderKind,
        p: &Params,
        dim: usize,
    ) -> Result<Box<dyn Collider<f64>>, MotesError> {
        (kind.f64)(p, dim)
    }
}

impl Float for f32 {
    const DTYPE: &'static str = "float32";
    fn force(kind: &ForceKind, p: &Params, dim: usize) -> Result<Box<dyn Force<f32>>, MotesError> {
        (kind.f32)(p, dim)
    }
    fn collider(
        kind: &ColliderKind,
        p: &Params,
        dim: usize,
    ) -> Result<Box<dyn Collider<f32>>, MotesError> {
        (kind.f32)(p, dim)
    }
}

pub fn numpy(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    Ok(NUMPY
        .get_or_try_init(py, || PyModule::import(py, "numpy").map(Bound::unbind))?
        .bind(py))
}

/// A C-contiguous float64 copy of `obj`, with its shape.
pub fn floats(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    floats_as::<f64>(obj, what)
}

/// `motes.InputError(message)` (also a `ValueError`): a value of the right
/// type that is wrong.
pub fn input_error(message: impl Into<String>) -> PyErr {
    Python::attach(|py| crate::errors::raise(py, "InputError", message))
}

/// `motes.InputTypeError(message)` (also a `TypeError`): a wrong type or dtype.
pub fn type_error(message: impl Into<String>) -> PyErr {
    Python::attach(|py| crate::errors::raise(py, "InputTypeError", message))
}

/// A C-contiguous copy of `obj` as `T`, with its shape. Refuses what is
/// not an array of real numbers rather than converting it: bool, string,
/// complex, object, date arrays, and numpy masked arrays (whose hidden
/// values would be used).
pub fn floats_as<T: Float>(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<T>, Vec<usize>)> {
    let py = obj.py();
    if obj.is_none() {
        return Err(type_error(format!(
            "{what} must be an array of real numbers, got None"
        )));
    }
    let np = numpy(py)?;
    if obj.is_instance(&np.getattr("ma")?.getattr("MaskedArray")?)? {
        return Err(type_error(format!(
            "{what} must be an array of real numbers, got a masked array (fill it first: a.filled(value))"
        )));
    }
    let plain = np.call_method1("asarray", (obj,)).map_err(|e| {
        type_error(format!(
            "{what} must be an array of real numbers, got {}: {e}",
            type_name(obj)
        ))
    })?;
    let dtype = plain.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(type_error(format!(
            "{what} must be an array of real numbers, got an array of {}",
            dtype.str()?
        )));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", T::DTYPE)?;
    kwargs.set_item("order", "C")?;
    let arr = np
        .call_method("asarray", (plain,), Some(&kwargs))
        .map_err(|e| type_error(format!("{what} must be an array of real numbers: {e}")))?;
    let arr = arr
        .cast_into::<PyArrayDyn<T>>()
        .map_err(|_| type_error(format!("{what} must be an array of real numbers")))?;
    let shape = arr.shape().to_vec();
    let ro = arr.readonly();
    let data = copy(
        ro.as_slice()
            .map_err(|e| input_error(format!("{what}: {e}")))?,
        what,
    )?;
    Ok((data, shape))
}

/// `motes.OutOfMemoryError` for a copy of `what` of `bytes` bytes.
fn out_of_memory(what: &str, bytes: u128) -> PyErr {
    Python::attach(|py| {
        crate::errors::to_py(
            py,
            motes_core::MotesError::OutOfMemory {
                what: format!("a copy of {what}"),
                bytes,
            },
        )
    })
}

/// A copy of `data`, or `motes.OutOfMemoryError` when memory cannot hold it.
fn copy<T: Copy>(data: &[T], what: &str) -> PyResult<Vec<T>> {
    let mut out = Vec::new();
    out.try_reserve_exact(data.len())
        .map_err(|_| out_of_memory(what, std::mem::size_of_val(data) as u128))?;
    out.extend_from_slice(data);
    Ok(out)
}

/// The Python type name of `obj`, for messages.
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "object".into())
}

/// Shape as Python prints it: `(4, 2)`, `(3,)`, `()`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn shape_error(what: &str, expected: &str, got: &[usize]) -> PyErr {
    input_error(format!(
        "{what} must have shape {expected}, got {}",
        shape_str(got)
    ))
}

/// An `(n, dim)` float array, as a flat row-major buffer and `n`.
pub fn rows(
    obj: &Bound<'_, PyAny>,
    what: &str,
    dim: usize,
    n: Option<usize>,
) -> PyResult<(Vec<f64>, usize)> {
    rows_as::<f64>(obj, what, dim, n)
}

/// An `(n, dim)` array as `T`, as a flat row-major buffer and `n`.
pub fn rows_as<T: Float>(
    obj: &Bound<'_, PyAny>,
    what: &str,
    dim: usize,
    n: Option<usize>,
) -> PyResult<(Vec<T>, usize)> {
    let (data, shape) = floats_as::<T>(obj, what)?;
    let expected = match n {
        Some(n) => format!("({n}, {dim})"),
        None => format!("(n, {dim})"),
    };
    match shape[..] {
        [rows, d] if d == dim && n.is_none_or(|n| n == rows) => Ok((data, rows)),
        _ => Err(shape_error(what, &expected, &shape)),
    }
}

/// A vector of 2 or 3 components (the engine checks which fits).
pub fn vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let (data, shape) = floats(obj, what)?;
    match shape[..] {
        [_] => Ok(data),
        _ => Err(shape_error(what, "(2,) or (3,)", &shape)),
    }
}

/// A scalar, or one value per item (`n` of them), as `T`: returns the
/// values, of length 1 for a scalar.
pub fn scalar_or_vec_as<T: Float>(
    obj: &Bound<'_, PyAny>,
    what: &str,
    n: usize,
) -> PyResult<Vec<T>> {
    let (data, shape) = floats_as::<T>(obj, what)?;
    match shape[..] {
        [] => Ok(data),
        [k] if k == n => Ok(data),
        _ => Err(shape_error(what, &format!("({n},) or a scalar"), &shape)),
    }
}

/// Integer indices: a scalar or a 1-D array of integers.
pub fn indices(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<i64>> {
    let arr = numpy(obj.py())?.call_method1("asarray", (obj,))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if kind != "i" && kind != "u" {
        return Err(type_error(format!(
            "{what} must be integers, got an array of {}",
            arr.getattr("dtype")?.str()?
        )));
    }
    let kwargs = PyDict::new(obj.py());
    kwargs.set_item("dtype", "int64")?;
    kwargs.set_item("order", "C")?;
    let arr = numpy(obj.py())?
        .call_method("asarray", (arr,), Some(&kwargs))?
        .call_method0("ravel")?
        .cast_into::<PyArray1<i64>>()
        .map_err(|_| type_error(format!("{what} must be integers")))?;
    copy(
        arr.readonly()
            .as_slice()
            .map_err(|e| input_error(e.to_string()))?,
        what,
    )
}

/// Integer pairs, shape `(m, 2)`.
pub fn pairs(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[i64; 2]>> {
    let arr = numpy(obj.py())?.call_method1("asarray", (obj,))?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    let ok = matches!(shape[..], [_, 2]) || matches!(shape[..], [0]);
    if !ok {
        return Err(shape_error(what, "(m, 2)", &shape));
    }
    let flat = indices(&arr, what)?;
    let mut out = Vec::new();
    out.try_reserve_exact(flat.len() / 2)
        .map_err(|_| out_of_memory(what, flat.len() as u128 * 8))?;
    out.extend(flat.chunks_exact(2).map(|p| [p[0], p[1]]));
    Ok(out)
}

/// Points, shape `(n, 3)`, finite or not (the engine checks).
pub fn points(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; 3]>> {
    let (data, shape) = floats(obj, what)?;
    let ok = matches!(shape[..], [_, 3]) || matches!(shape[..], [0]);
    if !ok {
        return Err(shape_error(what, "(n, 3)", &shape));
    }
    let mut out = Vec::new();
    out.try_reserve_exact(data.len() / 3)
        .map_err(|_| out_of_memory(what, data.len() as u128 * 8))?;
    out.extend(data.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
    Ok(out)
}

/// Integer triples, shape `(m, 3)`: triangles.
pub fn triangles(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[i64; 3]>> {
    let arr = numpy(obj.py())?.call_method1("asarray", (obj,))?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    let ok = matches!(shape[..], [_, 3]) || matches!(shape[..], [0]);
    if !ok {
        return Err(shape_error(what, "(m, 3)", &shape));
    }
    let flat = indices(&arr, what)?;
    let mut out = Vec::new();
    out.try_reserve_exact(flat.len() / 3)
        .map_err(|_| out_of_memory(what, flat.len() as u128 * 8))?;
    out.extend(flat.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
    Ok(out)
}

/// A new `(n, dim)` array holding a copy of `data`.
pub fn to_rows<'py, T: Float>(
    py: Python<'py>,
    data: &[T],
    dim: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    PyArray1::from_slice(py, data).reshape([data.len() / dim.max(1), dim])
}

/// A new 1-D array holding a copy of `data`.
pub fn to_vec<'py, T: Float>(py: Python<'py>, data: &[T]) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_slice(py, data)
}

/// A Python integer of any size, as given (an int, or anything with
/// `__index__` such as numpy's): arguments that are counts or indices take
/// this, so that a negative or huge value is refused by [`AnyInt::within`]
/// as an `InputError` naming the argument, never an `OverflowError`.
#[derive(Clone, Copy, Debug)]
pub enum AnyInt {
    /// A value that fits in 64 bits.
    Fits(i64),
    /// A value that does not: its sign and size in bits.
    Huge {
        /// Whether it is below zero.
        negative: bool,
        /// `abs(value).bit_length()`.
        bits: u64,
    },
}

impl<'a, 'py> FromPyObject<'a, 'py> for AnyInt {
    type Error = PyErr;

    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if let Ok(v) = obj.extract::<i64>() {
            return Ok(Self::Fits(v));
        }
        match obj.call_method0("__index__") {
            Ok(i) => Ok(Self::Huge {
                negative: i.lt(0)?,
                bits: i.call_method0("bit_length")?.extract()?,
            }),
            Err(_) => Err(type_error(format!(
                "must be an integer, got {}",
                type_name(&obj.to_owned())
            ))),
        }
    }
}

impl AnyInt {
    /// The value, if it is in `[min, max]`; else an `InputError` naming
    /// `what` (a huge value described by its size: printing it could fail).
    pub fn within(self, what: &str, min: i64, max: i64) -> PyResult<i64> {
        let (low, got) = match self {
            Self::Fits(v) if (min..=max).contains(&v) => return Ok(v),
            Self::Fits(v) => (v < min, v.to_string()),
            Self::Huge { negative, bits } => (
                negative,
                format!(
                    "an integer of {}{bits} bits",
                    if negative { "-" } else { "" }
                ),
            ),
        };
        let rule = if low {
            format!(">= {min}")
        } else {
            format!("<= {max}")
        };
        Err(input_error(format!("{what} must be {rule}, got {got}")))
    }
}

/// `a`, marked read-only: the arrays the getters return are copies of the
/// engine's state, so a write to one would change nothing; numpy refuses it
/// instead (`ValueError: assignment destination is read-only`).
pub fn read_only<'py>(a: Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let kwargs = PyDict::new(a.py());
    kwargs.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kwargs))?;
    Ok(a)
}
