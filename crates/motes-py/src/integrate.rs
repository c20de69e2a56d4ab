//! `motes.integrate`: the engine's integrators on any Python object that
//! speaks Witkin's solver interface.

use std::cell::RefCell;

use motes_ode::{DerivativeError, OdeError, OdeSystem, Stepper};
use pyo3::prelude::*;

use crate::convert::{floats, shape_str, type_name};
use crate::errors::{guard, to_py};
use crate::system::{PyStats, kind, step_count};

/// A Python object with `dim()`, `get_state()`, `set_state(y)`,
/// `derivative()` and a `time` attribute, seen as an [`OdeSystem`].
/// `get_state`/`set_state` cannot fail in the trait, so their Python
/// errors wait in `pending` and end the step.
struct PySystem<'py> {
    obj: Bound<'py, PyAny>,
    dim: usize,
    pending: RefCell<Option<PyErr>>,
}

impl PySystem<'_> {
    fn fail(&self, e: PyErr) {
        let mut p = self.pending.borrow_mut();
        if p.is_none() {
            *p = Some(e);
        }
    }

    fn vector(&self, obj: PyResult<Bound<'_, PyAny>>, what: &str) -> PyResult<Vec<f64>> {
        let (y, shape) = floats(&obj?, what)?;
        if shape != [self.dim] {
            return Err(crate::convert::input_error(format!(
                "{what} must have shape ({},) to match dim(), got {}",
                self.dim,
                shape_str(&shape)
            )));
        }
        Ok(y)
    }
}

impl OdeSystem<f64> for PySystem<'_> {
    fn dim(&self) -> usize {
        self.dim
    }
    fn get_state(&self, y: &mut [f64]) {
        match self.vector(self.obj.call_method0("get_state"), "get_state()") {
            Ok(v) => y.copy_from_slice(&v),
            Err(e) => self.fail(e),
        }
    }
    fn set_state(&mut self, y: &[f64]) {
        let arr = crate::convert::to_vec(self.obj.py(), y);
        if let Err(e) = self.obj.call_method1("set_state", (arr,)) {
            self.fail(e);
        }
    }
    fn derivative(&mut self, dydt: &mut [f64]) -> Result<(), DerivativeError> {
        if let Some(e) = self.pending.borrow_mut().take() {
            return Err(Box::new(e));
        }
        let v = self.vector(self.obj.call_method0("derivative"), "derivative()")?;
        dydt.copy_from_slice(&v);
        Ok(())
    }
    fn time(&self) -> f64 {
        match self.obj.getattr("time").and_then(|t| t.extract::<f64>()) {
            Ok(t) => t,
            Err(e) => {
                self.fail(e);
                f64::NAN
            }
        }
    }
    fn set_time(&mut self, t: f64) {
        if let Err(e) = self.obj.setattr("time", t) {
            self.fail(e);
        }
    }
}

/// Advances any Python object that follows the solver interface by
/// `steps` steps of `dt`. The default, rk4, follows motes' one rule: a call
/// given a step `dt` uses the system's fixed-step default (first-order
/// systems, as these objects are: rk4), a call given a duration rk45
/// (`motes.solve_ivp` takes scipy's convention).
#[pyfunction]
#[pyo3(
    signature = (system, dt, steps=crate::convert::AnyInt::Fits(1), integrator="rk4", *, rtol=1e-6, atol=1e-9),
    text_signature = "(system, dt, steps=1, integrator='rk4', *, rtol=1e-06, atol=1e-09)"
)]
pub fn integrate(
    py: Python<'_>,
    system: &Bound<'_, PyAny>,
    dt: f64,
    steps: crate::convert::AnyInt,
    integrator: &str,
    rtol: f64,
    atol: f64,
) -> PyResult<PyStats> {
    let kind = kind(py, integrator)?;
    let missing: Vec<&str> = ["dim", "get_state", "set_state", "derivative", "time"]
        .into_iter()
        .filter(|m| !system.hasattr(*m).unwrap_or(false))
        .collect();
    if !missing.is_empty() {
        return Err(crate::convert::type_error(format!(
            "integrate() needs an object with dim(), get_state(), set_state(y), derivative() and a time attribute; {} lacks {}",
            type_name(system),
            missing.join(", ")
        )));
    }
    let steps = step_count(steps)?;
    let dim: crate::convert::AnyInt = system
        .call_method0("dim")?
        .extract()
        .map_err(|_| crate::convert::type_error("dim() must return an integer"))?;
    let dim = dim.within("dim()", 0, i64::MAX)?;
    let mut stepper = Stepper::<f64>::default();
    stepper
        .rk45
        .set_tolerances(rtol, atol)
        .map_err(|e| to_py(py, e.into()))?;
    let mut sys = PySystem {
        obj: system.clone(),
        dim: dim as usize,
        pending: RefCell::new(None),
    };
    guard(py, || {
        let mut evaluations = 0;
        for _ in 0..steps {
            // Ctrl-C: the GIL is held here, so ask Python between steps
            py.check_signals()?;
            let before = stepper.rk45.stats().evaluations;
            let result = stepper.step(kind, &mut sys, dt);
            if let Some(e) = sys.pending.borrow_mut().take() {
                return Err(e);
            }
            match result {
                Ok(()) => {}
                Err(OdeError::Derivative { source, .. }) => {
                    return Err(match source.downcast::<PyErr>() {
                        Ok(e) => *e,
                        Err(other) => crate::convert::input_error(other.to_string()),
                    });
                }
                Err(e) => return Err(to_py(py, e.into())),
            }
            evaluations += match kind {
                motes_ode::IntegratorKind::Rk45 => stepper.rk45.stats().evaluations - before,
                motes_ode::IntegratorKind::Euler => 1,
                motes_ode::IntegratorKind::Midpoint => 2,
                _ => 4,
            };
        }
        let s = stepper.rk45.stats();
        Ok(PyStats {
            steps_accepted: if kind.is_adaptive() {
                s.steps_accepted
            } else {
                steps
            },
            steps_rejected: s.steps_rejected,
            evaluations,
            events: 0,
        })
    })
}
