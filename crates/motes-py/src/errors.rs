//! One mapping from engine errors to the Python exception tree of
//! `motes._errors`:
//!
//! | engine error                                   | Python exception                |
//! |------------------------------------------------|---------------------------------|
//! | bad dimension, shape, mass, value, name, dt    | `InputError` (a `ValueError`)   |
//! | index out of range                             | `ParticleIndexError` (an `IndexError`) |
//! | a force or field failed                        | `ForceError`, cause attached    |
//! | non-finite state, step size underflow, limits  | `SolverError`                   |

use std::panic::{AssertUnwindSafe, catch_unwind};

use motes_core::MotesError;
use motes_ode::OdeError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

static ERRORS: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

/// The exception class `name` of `motes._errors`.
pub fn class<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyType>> {
    let module = ERRORS.get_or_try_init(py, || {
        PyModule::import(py, "motes._errors").map(Bound::unbind)
    })?;
    Ok(module.bind(py).getattr(name)?.cast_into::<PyType>()?)
}

/// Raises `motes.<name>(message)`.
pub fn raise(py: Python<'_>, name: &str, message: impl Into<String>) -> PyErr {
    match class(py, name) {
        Ok(cls) => PyErr::from_type(cls, message.into()),
        Err(e) => e,
    }
}

/// Converts an engine error into the matching Python exception.
pub fn to_py(py: Python<'_>, e: MotesError) -> PyErr {
    let message = e.to_string();
    match e {
        MotesError::IndexOutOfRange { .. } => raise(py, "ParticleIndexError", message),
        MotesError::Force { source, .. } => {
            let err = raise(py, "ForceError", message);
            // a Python callback's own exception becomes the cause
            let mut inner: Option<PyErr> = None;
            if let Ok(pyerr) = source.downcast::<PyErr>() {
                inner = Some(*pyerr);
            }
            err.set_cause(py, inner);
            err
        }
        MotesError::NonFiniteState { .. } => raise(py, "SolverError", message),
        MotesError::Ode(ref ode) => match ode {
            OdeError::StepSizeUnderflow { .. } | OdeError::TooManySteps { .. } => {
                raise(py, "SolverError", message)
            }
            OdeError::Derivative { .. } => raise(py, "ForceError", message),
            _ => raise(py, "InputError", message),
        },
        _ => raise(py, "InputError", message),
    }
}

/// Extension to turn engine results into Python results.
pub trait IntoPy<T> {
    /// Maps the error with [`to_py`].
    fn py_err(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, MotesError> {
    fn py_err(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py(py, e))
    }
}

/// Runs `f`, turning a Rust panic (a bug: inputs are validated before they
/// reach the engine) into `motes.MotesError` instead of letting it reach
/// Python as a `PanicException`.
pub fn guard<T>(py: Python<'_>, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            Err(raise(
                py,
                "MotesError",
                format!(
                    "internal error in motes ({what}); the state may be inconsistent, please report this"
                ),
            ))
        }
    }
}
