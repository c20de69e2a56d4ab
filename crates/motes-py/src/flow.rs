//! `motes.FlowSystem`: massless particles carried by a velocity field.

use motes_core::{FlowField, FlowSystem, MotesError, RotationFlow, UniformFlow};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{floats, rows, shape_str, to_rows, type_name, vector};
use crate::errors::{IntoPy, guard};
use crate::forces::callable_name;
use crate::system::{PyStats, RunnerSteps, kind, step_count, through_runner, tolerances};

/// A uniform flow of velocity `velocity` (m/s).
#[pyclass(name = "UniformFlow", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyUniformFlow {
    inner: UniformFlow<f64>,
    /// The velocity given (m/s), for pickle and copy.
    velocity: Vec<f64>,
}

#[pymethods]
impl PyUniformFlow {
    #[new]
    fn new(py: Python<'_>, velocity: &Bound<'_, PyAny>) -> PyResult<Self> {
        let velocity = vector(velocity, "UniformFlow velocity")?;
        Ok(Self {
            inner: UniformFlow::new(&velocity).py_err(py)?,
            velocity,
        })
    }

    /// The velocity (m/s), a new list.
    #[getter]
    fn velocity(&self) -> Vec<f64> {
        self.velocity.clone()
    }

    /// Pickles (and copies) as the velocity it was given.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let velocity = slf.get().velocity.clone();
        (slf.get_type(), (velocity,))
            .into_pyobject(py)
            .map(Bound::into_any)
    }

    fn __repr__(&self) -> String {
        format!("UniformFlow(velocity={:?})", self.velocity)
    }
}

/// Rigid rotation about `center` with `angular_velocity` (rad/s: a number
/// in 2-D, a 3-vector in 3-D).
#[pyclass(name = "RotationFlow", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyRotationFlow {
    inner: RotationFlow<f64>,
    /// The centre (m) and angular velocity (rad/s) given, for pickle and copy.
    center: Vec<f64>,
    angular_velocity: Vec<f64>,
}

#[pymethods]
impl PyRotationFlow {
    #[new]
    #[pyo3(signature = (center, angular_velocity=None))]
    fn new(
        py: Python<'_>,
        center: &Bound<'_, PyAny>,
        angular_velocity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let c = vector(center, "RotationFlow center")?;
        // default: 1 rad/s, counter-clockwise in 2-D, about +y in 3-D
        let w = match angular_velocity {
            Some(w) => floats(w, "RotationFlow angular_velocity")?.0,
            None if c.len() == 2 => vec![1.0],
            None => vec![0.0, 1.0, 0.0],
        };
        Ok(Self {
            inner: RotationFlow::new(&c, &w).py_err(py)?,
            center: c,
            angular_velocity: w,
        })
    }

    /// The centre (m), a new list.
    #[getter]
    fn center(&self) -> Vec<f64> {
        self.center.clone()
    }

    /// The angular velocity (rad/s): one number in 2-D, three in 3-D, a new list.
    #[getter]
    fn angular_velocity(&self) -> Vec<f64> {
        self.angular_velocity.clone()
    }

    /// Pickles (and copies) as the centre and angular velocity it was given.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let this = slf.get();
        (
            slf.get_type(),
            (this.center.clone(), this.angular_velocity.clone()),
        )
            .into_pyobject(py)
            .map(Bound::into_any)
    }

    fn __repr__(&self) -> String {
        format!(
            "RotationFlow(center={:?}, angular_velocity={:?})",
            self.center, self.angular_velocity
        )
    }
}

/// The engine's side of a Python velocity field `fn(positions, t) -> velocities`.
struct CallableFlow {
    func: Py<PyAny>,
    name: String,
}

impl FlowField<f64> for CallableFlow {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn bind(&mut self, _dim: usize) -> Result<(), MotesError> {
        Ok(())
    }
    fn velocity(&mut self, x: &[f64], dim: usize, t: f64, g: &mut [f64]) -> Result<(), MotesError> {
        Python::attach(|py| {
            let wrap = |e: PyErr| MotesError::Force {
                force: self.name.clone(),
                t,
                source: Box::new(e),
            };
            let arr = to_rows(py, x, dim).map_err(wrap)?;
            let out = self.func.bind(py).call1((arr, t)).map_err(wrap)?;
            let (v, shape) = floats(&out, &format!("the result of {}", self.name)).map_err(wrap)?;
            let n = x.len() / dim;
            if shape != [n, dim] {
                return Err(MotesError::Force {
                    force: self.name.clone(),
                    t,
                    source: format!(
                        "it returned shape {}, expected ({n}, {dim}) (one velocity per particle)",
                        shape_str(&shape)
                    )
                    .into(),
                });
            }
            g.copy_from_slice(&v);
            Ok(())
        })
    }
}

/// Particles in a flow field: x' = g(x, t).
#[pyclass(name = "FlowSystem", module = "motes")]
pub struct PyFlowSystem {
    inner: FlowSystem<f64>,
    has_callback: bool,
    /// The field given (a `UniformFlow`, a `RotationFlow` or a callable),
    /// for pickle and `copy.deepcopy`.
    field: Py<PyAny>,
    /// The tolerances of rk45 (relative, absolute in m) the steps use.
    tolerances: (f64, f64),
}

impl PyFlowSystem {
    /// Sets rk45's tolerances (when given), remembering them for pickle.
    fn use_tolerances(&mut self, py: Python<'_>, given: Option<(f64, f64)>) -> PyResult<()> {
        if let Some((rtol, atol)) = given {
            self.inner.set_tolerances(rtol, atol).py_err(py)?;
            self.tolerances = (rtol, atol);
        }
        Ok(())
    }

    fn call<T: Send>(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(&mut FlowSystem<f64>) -> Result<T, MotesError> + Send,
    ) -> PyResult<T> {
        let inner = &mut self.inner;
        let r = guard(py, || {
            if self.has_callback {
                Ok(f(inner))
            } else {
                Ok(py.detach(|| f(inner)))
            }
        })?;
        r.py_err(py)
    }
}

#[pymethods]
impl PyFlowSystem {
    #[new]
    #[pyo3(signature = (positions, field, *, time=0.0))]
    fn new(
        py: Python<'_>,
        positions: &Bound<'_, PyAny>,
        field: &Bound<'_, PyAny>,
        time: f64,
    ) -> PyResult<Self> {
        let (_, shape) = floats(positions, "positions")?;
        let dim = match shape[..] {
            [_, d] if d == 2 || d == 3 => d,
            _ => {
                return Err(crate::convert::input_error(format!(
                    "positions must have shape (n, 2) or (n, 3), got {}",
                    shape_str(&shape)
                )));
            }
        };
        let (x, _) = rows(positions, "positions", dim, None)?;
        let mut has_callback = false;
        let boxed: Box<dyn FlowField<f64>> = if let Ok(u) = field.extract::<PyUniformFlow>() {
            Box::new(u.inner)
        } else if let Ok(r) = field.extract::<PyRotationFlow>() {
            Box::new(r.inner)
        } else if field.is_callable() {
            has_callback = true;
            Box::new(CallableFlow {
                func: field.clone().unbind(),
                name: callable_name("flow field", field),
            })
        } else {
            return Err(crate::convert::type_error(format!(
                "field must be UniformFlow, RotationFlow or a callable fn(positions, t) -> velocities, got {}",
                type_name(field)
            )));
        };
        if !time.is_finite() {
            return Err(crate::errors::raise(
                py,
                "InputError",
                format!("time must be finite, got {time}"),
            ));
        }
        let mut inner = FlowSystem::new(dim, &x, boxed).py_err(py)?;
        inner.set_interrupt(Some(crate::errors::check_signals));
        inner.set_time(time);
        Ok(Self {
            inner,
            has_callback,
            field: field.clone().unbind(),
            tolerances: (
                motes_ode::DormandPrince45::<f64>::DEFAULT_RTOL,
                motes_ode::DormandPrince45::<f64>::DEFAULT_ATOL,
            ),
        })
    }

    /// The velocity field it was given: a `UniformFlow`, a `RotationFlow`
    /// or the callable.
    #[getter]
    fn field(&self, py: Python<'_>) -> Py<PyAny> {
        self.field.clone_ref(py)
    }

    /// The tolerances of rk45 (relative, absolute in m) that the next step
    /// uses (the `rtol` and `atol` last given, else 1e-6 and 1e-9).
    #[getter]
    fn tolerances(&self) -> (f64, f64) {
        self.tolerances
    }

    #[setter(tolerances)]
    fn assign_tolerances(&mut self, py: Python<'_>, value: (f64, f64)) -> PyResult<()> {
        self.use_tolerances(py, Some(value))
    }

    /// Spatial dimension.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// Number of particles.
    #[getter]
    fn n(&self) -> usize {
        self.inner.len()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Positions (m), a read-only (n, dim) copy (assign `flow.positions = x`
    /// to change them).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::read_only(to_rows(py, self.inner.positions(), self.inner.dim())?.into_any())
    }

    #[setter]
    fn set_positions(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let (x, _) = rows(value, "positions", self.inner.dim(), Some(self.inner.len()))?;
        self.inner.set_positions(&x).py_err(py)
    }

    /// Time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    #[setter]
    fn set_time(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        if !t.is_finite() {
            return Err(crate::errors::raise(
                py,
                "InputError",
                format!("time must be finite, got {t}"),
            ));
        }
        self.inner.set_time(t);
        Ok(())
    }

    /// The step size (s) rk45 tries first on its next step (None until it
    /// has taken one). Save it with the state to resume a run exactly.
    #[getter]
    fn rk45_step(&self) -> Option<f64> {
        self.inner.rk45_next_step()
    }

    #[setter]
    fn set_rk45_step(&mut self, py: Python<'_>, h: Option<f64>) -> PyResult<()> {
        self.inner.set_rk45_next_step(h).py_err(py)
    }

    /// Advances by `steps` steps of `dt` (s). The default, rk4, follows
    /// motes' one rule: a call given a step `dt` uses the system's
    /// fixed-step default (first-order systems: rk4; particle systems:
    /// symplectic_euler), a call given a duration rk45.
    #[pyo3(
        signature = (dt, integrator="rk4", steps=crate::convert::AnyInt::Fits(1), *, rtol=None, atol=None),
        text_signature = "($self, dt, integrator='rk4', steps=1, *, rtol=None, atol=None)"
    )]
    fn step(
        &mut self,
        py: Python<'_>,
        dt: f64,
        integrator: &str,
        steps: crate::convert::AnyInt,
        rtol: Option<f64>,
        atol: Option<f64>,
    ) -> PyResult<()> {
        let kind = kind(py, integrator)?;
        let steps = step_count(steps)?;
        self.use_tolerances(py, tolerances(rtol, atol))?;
        self.call(py, |f| f.step(dt, kind, steps))
    }

    /// Advances by `duration` (s); rk45 (the default of every call given
    /// a duration) picks its own steps, fixed-step integrators need `dt`.
    #[pyo3(signature = (duration, integrator="rk45", *, dt=None, rtol=None, atol=None))]
    fn advance(
        &mut self,
        py: Python<'_>,
        duration: f64,
        integrator: &str,
        dt: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
    ) -> PyResult<PyStats> {
        let kind = kind(py, integrator)?;
        self.use_tolerances(py, tolerances(rtol, atol))?;
        self.call(py, |f| f.advance(duration, kind, dt))
            .map(PyStats::from)
    }

    /// Advances `duration` (s) frame by frame, `fps` frames per second,
    /// calling `callback(system, frame)` at each frame (frame 0, the state
    /// now, first; `frame` has `index`, `time` and `steps`); returns what
    /// it returned, one item per frame. Each frame is one `advance` call,
    /// the steps a bake takes: rk45 by default (within `rtol`, `atol`), or
    /// a fixed-step integrator (euler, midpoint, rk4) with steps of at
    /// most `dt` (s). See `frames` for a loop. As `ParticleSystem.run`.
    #[pyo3(signature = (duration, fps=60.0, *, callback=None, integrator="rk45", dt=None, rtol=None, atol=None))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        slf: &Bound<'py, Self>,
        duration: f64,
        fps: f64,
        callback: Option<&Bound<'py, PyAny>>,
        integrator: &str,
        dt: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let steps = RunnerSteps {
            integrator,
            dt,
            rtol,
            atol,
        };
        through_runner(slf.as_any(), "run", duration, fps, callback, steps)
    }

    /// An iterator of the frames of a run of `duration` (s) at `fps`:
    /// yields each frame (`index`, `time`, `steps`) with the system at its
    /// time, frame 0 (the state now) first; the loop may change the system
    /// between frames, and stopping it stops the run. Steps as `run`.
    #[pyo3(signature = (duration, fps=60.0, *, integrator="rk45", dt=None, rtol=None, atol=None))]
    fn frames<'py>(
        slf: &Bound<'py, Self>,
        duration: f64,
        fps: f64,
        integrator: &str,
        dt: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let steps = RunnerSteps {
            integrator,
            dt,
            rtol,
            atol,
        };
        through_runner(slf.as_any(), "frames", duration, fps, None, steps)
    }

    /// What pickle and `copy.deepcopy` use: the field it was given, its
    /// positions, time, rk45's next step and tolerances. Made again from
    /// them, the copy continues bitwise like the original. A callable
    /// field must itself be picklable (a module-level function, not a
    /// lambda) for pickle; `copy.deepcopy` shares it.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = PyDict::new(py);
        d.set_item("positions", self.positions(py)?)?;
        d.set_item("field", self.field.clone_ref(py))?;
        d.set_item("time", self.inner.time())?;
        d.set_item("rk45_step", self.inner.rk45_next_step())?;
        d.set_item("tolerances", self.tolerances)?;
        let rebuild = py.import("motes._pickling")?.getattr("rebuild_flow")?;
        (rebuild, (d,)).into_pyobject(py).map(Bound::into_any)
    }

    fn __repr__(&self) -> String {
        format!(
            "FlowSystem(dim={}, n={}, time={})",
            self.inner.dim(),
            self.inner.len(),
            self.inner.time()
        )
    }
}
