//! From Python force and collider objects to the engine's: the declared
//! kinds (`_motes.Kind` instances, see `kinds.rs`) through their registry,
//! and Python callables as `ForceField`s.

use motes_core::kinds::{COLLIDERS, FORCES};
use motes_core::{Collider, Force, MotesError, ParticleView, Scratch};
use pyo3::prelude::*;

use crate::convert::{Float, floats_as, shape_str, to_rows, type_name};
use crate::errors::IntoPy;
use crate::kinds::PyKind;

/// A force field given by a Python callable `fn(positions, velocities, t) -> forces`.
#[pyclass(name = "ForceField", module = "motes", frozen)]
pub struct PyForceField {
    pub func: Py<PyAny>,
    pub name: String,
}

/// The name of a callable, for messages: `ForceField(wind)`.
pub fn callable_name(kind: &str, f: &Bound<'_, PyAny>) -> String {
    let name = f
        .getattr("__name__")
        .and_then(|n| n.extract::<String>())
        .unwrap_or_else(|_| type_name(f));
    format!("{kind}({name})")
}

#[pymethods]
impl PyForceField {
    #[new]
    fn new(func: &Bound<'_, PyAny>) -> PyResult<Self> {
        if !func.is_callable() {
            return Err(crate::convert::type_error(format!(
                "ForceField needs a callable fn(positions, velocities, t) -> forces, got {}",
                type_name(func)
            )));
        }
        Ok(Self {
            name: callable_name("ForceField", func),
            func: func.clone().unbind(),
        })
    }

    /// The callable.
    #[getter]
    fn func(&self, py: Python<'_>) -> Py<PyAny> {
        self.func.clone_ref(py)
    }

    fn __repr__(&self) -> String {
        self.name.clone()
    }

    /// Pickles as its callable (which must be picklable itself: a
    /// module-level function, not a lambda).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        (slf.get_type(), (slf.get().func.clone_ref(py),))
            .into_pyobject(py)
            .map(Bound::into_any)
    }
}

/// The engine's side of a Python force: calls the function on fresh numpy
/// copies of the state (arrays of the system's float type) and adds what it
/// returns.
pub struct CallableForce {
    pub func: Py<PyAny>,
    pub name: String,
}

impl<T: Float> Force<T> for CallableForce {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn apply(
        &self,
        p: &ParticleView<'_, T>,
        t: T,
        f: &mut [T],
        _scratch: &mut Scratch,
    ) -> Result<(), MotesError> {
        let t64 = t.to_f64_lossy();
        Python::attach(|py| {
            let wrap = |e: PyErr| MotesError::Force {
                force: self.name.clone(),
                t: t64,
                source: Box::new(e),
            };
            let x = to_rows(py, p.x, p.dim).map_err(wrap)?;
            let v = to_rows(py, p.v, p.dim).map_err(wrap)?;
            let out = self.func.bind(py).call1((x, v, t64)).map_err(wrap)?;
            let (forces, shape) =
                floats_as::<T>(&out, &format!("the result of {}", self.name)).map_err(wrap)?;
            if shape != [p.len(), p.dim] {
                return Err(MotesError::Force {
                    force: self.name.clone(),
                    t: t64,
                    source: format!(
                        "it returned shape {}, expected ({}, {}) (one force per particle)",
                        shape_str(&shape),
                        p.len(),
                        p.dim
                    )
                    .into(),
                });
            }
            if let Some(i) = forces.iter().position(|c| !c.is_finite()) {
                return Err(MotesError::Force {
                    force: self.name.clone(),
                    t: t64,
                    source: format!("it returned a non-finite force for particle {}", i / p.dim)
                        .into(),
                });
            }
            for (f, &g) in f.iter_mut().zip(&forces) {
                *f += g;
            }
            Ok(())
        })
    }
}

/// A force object ready for a system of float type `T`.
pub struct Built<T: Float> {
    pub force: Box<dyn Force<T>>,
    /// Whether it calls back into Python.
    pub callback: bool,
}

/// The kinds' class names joined for a message: `"A, B or C"`.
fn names(specs: impl Iterator<Item = &'static str>) -> String {
    let v: Vec<&str> = specs.collect();
    match v.split_last() {
        None => String::new(),
        Some((last, [])) => (*last).to_owned(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// Turns a Python force object (or a bare callable) into the engine's, in
/// float type `T` for a `dim`-dimensional system.
pub fn build_force<T: Float>(
    py: Python<'_>,
    force: &Bound<'_, PyAny>,
    dim: usize,
) -> PyResult<Built<T>> {
    if let Ok(k) = force.cast::<PyKind>() {
        let params = &k.get().params;
        if let Some(kind) = FORCES.iter().find(|f| std::ptr::eq(f.spec, params.spec())) {
            return Ok(Built {
                force: T::force(kind, params, dim).py_err(py)?,
                callback: false,
            });
        }
    }
    let callback = |func: Py<PyAny>, name: String| Built {
        force: Box::new(CallableForce { func, name }),
        callback: true,
    };
    if let Ok(f) = force.cast::<PyForceField>() {
        let f = f.get();
        Ok(callback(f.func.clone_ref(py), f.name.clone()))
    } else if force.is_callable() {
        Ok(callback(
            force.clone().unbind(),
            callable_name("ForceField", force),
        ))
    } else {
        let kinds = names(
            FORCES
                .iter()
                .map(|k| k.spec.name)
                .chain(["ForceField", "a callable"]),
        );
        Err(crate::convert::type_error(format!(
            "add_force takes {kinds}, got {}",
            type_name(force)
        )))
    }
}

/// Turns a Python collider into the engine's, in float type `T`.
pub fn build_collider<T: Float>(
    py: Python<'_>,
    collider: &Bound<'_, PyAny>,
    dim: usize,
) -> PyResult<Box<dyn Collider<T>>> {
    if let Ok(k) = collider.cast::<PyKind>() {
        let params = &k.get().params;
        if let Some(kind) = COLLIDERS
            .iter()
            .find(|c| std::ptr::eq(c.spec, params.spec()))
        {
            return T::collider(kind, params, dim).py_err(py);
        }
    }
    let kinds = names(COLLIDERS.iter().map(|k| k.spec.name));
    Err(crate::convert::type_error(format!(
        "add_collider takes a {kinds}, got {}",
        type_name(collider)
    )))
}
