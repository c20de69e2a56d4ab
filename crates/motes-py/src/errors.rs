//! One mapping from engine errors to the Python exception tree, and the
//! tree itself: the exception classes are made here, when the compiled
//! module loads, and `motes` re-exports them.
//!
//! | engine error                                   | Python exception                |
//! |------------------------------------------------|---------------------------------|
//! | bad dimension, shape, mass, value, name, dt    | `InputError` (a `ValueError`)   |
//! | index out of range                             | `ParticleIndexError` (an `IndexError`) |
//! | a force or field failed                        | `ForceError`, cause attached    |
//! | non-finite state, step size underflow, limits  | `SolverError`                   |
//! | an argument of the wrong type or dtype         | `InputTypeError` (an `InputError` and a `TypeError`) |
//! | a size the allocator cannot give               | `OutOfMemoryError` (a `MemoryError`) |
//! | an interrupt (Ctrl-C) during a long call       | the signal handler's exception (`KeyboardInterrupt`) |
//! | a Rust panic (a bug)                           | `MotesError`                    |

use std::panic::{AssertUnwindSafe, catch_unwind};

use motes_core::MotesError;
use motes_ode::OdeError;
use pyo3::exceptions::{
    PyException, PyIndexError, PyKeyboardInterrupt, PyMemoryError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// The classes of the tree, as (name, bases by name — `""` a built-in —,
/// docstring).
const TREE: [(&str, [&str; 2], &str); 7] = [
    (
        "MotesError",
        ["", ""],
        "Base class of every error motes raises on purpose.",
    ),
    (
        "InputError",
        ["MotesError", "ValueError"],
        "An argument with a wrong shape, range or value.",
    ),
    (
        "InputTypeError",
        ["InputError", "TypeError"],
        "An argument of the wrong type or dtype (also a TypeError).",
    ),
    (
        "OutOfMemoryError",
        ["MotesError", "MemoryError"],
        "A size asked for (particles, a buffer) that memory cannot hold; nothing was changed.",
    ),
    (
        "ParticleIndexError",
        ["MotesError", "IndexError"],
        "An index that names no particle.",
    ),
    (
        "ForceError",
        ["MotesError", ""],
        "A force object or user callback failed during a step.",
    ),
    (
        "SolverError",
        ["MotesError", ""],
        "The integration could not go on (non-finite state, step underflow).",
    ),
];

static CLASSES: PyOnceLock<Vec<Py<PyType>>> = PyOnceLock::new();

fn make(py: Python<'_>) -> PyResult<Vec<Py<PyType>>> {
    let type_ = py.import("builtins")?.getattr("type")?;
    let mut made: Vec<Py<PyType>> = Vec::new();
    for (name, bases, doc) in TREE {
        let mut b: Vec<Bound<'_, PyType>> = Vec::new();
        for base in bases {
            match base {
                "" => {}
                "ValueError" => b.push(py.get_type::<PyValueError>()),
                "IndexError" => b.push(py.get_type::<PyIndexError>()),
                "TypeError" => b.push(py.get_type::<PyTypeError>()),
                "MemoryError" => b.push(py.get_type::<PyMemoryError>()),
                own => {
                    let i = TREE
                        .iter()
                        .position(|t| t.0 == own)
                        .expect("declared above");
                    b.push(made[i].bind(py).clone());
                }
            }
        }
        if b.is_empty() {
            b.push(py.get_type::<PyException>());
        }
        let attrs = PyDict::new(py);
        attrs.set_item("__module__", "motes")?;
        attrs.set_item("__doc__", doc)?;
        let class = type_.call1((name, PyTuple::new(py, b)?, attrs))?;
        made.push(class.cast_into::<PyType>()?.unbind());
    }
    Ok(made)
}

/// Adds the exception classes to the compiled module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let classes = CLASSES.get_or_try_init(py, || make(py))?;
    for ((name, _, _), class) in TREE.iter().zip(classes) {
        m.add(*name, class.bind(py))?;
    }
    Ok(())
}

/// The exception class `name` of the tree (`MotesError` for a name not in it).
pub fn class<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyType>> {
    let classes = CLASSES.get_or_try_init(py, || make(py))?;
    let i = TREE.iter().position(|t| t.0 == name).unwrap_or(0);
    Ok(classes[i].bind(py).clone())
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
            // a Python callback's own exception becomes the cause; one that
            // is not an Exception (KeyboardInterrupt, SystemExit) stays itself
            let mut inner: Option<PyErr> = None;
            if let Ok(pyerr) = source.downcast::<PyErr>() {
                if !pyerr.is_instance_of::<PyException>(py) {
                    return *pyerr;
                }
                inner = Some(*pyerr);
            }
            let err = raise(py, "ForceError", message);
            err.set_cause(py, inner);
            err
        }
        MotesError::OutOfMemory { .. } => raise(py, "OutOfMemoryError", message),
        MotesError::Interrupted { .. } => interrupted(py),
        MotesError::NonFiniteState { .. } => raise(py, "SolverError", message),
        MotesError::Ode(ref ode) => match ode {
            OdeError::StepSizeUnderflow { .. } | OdeError::TooManySteps { .. } => {
                raise(py, "SolverError", message)
            }
            OdeError::Derivative { .. } => raise(py, "ForceError", message),
            OdeError::OutOfMemory { .. } => raise(py, "OutOfMemoryError", message),
            _ => raise(py, "InputError", message),
        },
        _ => raise(py, "InputError", message),
    }
}

/// The interrupt check installed in every world: runs Python's pending
/// signal handlers (on the main thread; elsewhere there are none). When a
/// handler raises (Ctrl-C: `KeyboardInterrupt`), its exception is left
/// pending for [`interrupted`] and the call stops.
pub fn check_signals() -> bool {
    Python::attach(|py| match py.check_signals() {
        Ok(()) => false,
        Err(e) => {
            e.restore(py);
            true
        }
    })
}

/// The exception a signal handler raised during [`check_signals`].
fn interrupted(py: Python<'_>) -> PyErr {
    PyErr::take(py).unwrap_or_else(|| PyKeyboardInterrupt::new_err("interrupted"))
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
