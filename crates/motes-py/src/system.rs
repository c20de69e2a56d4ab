//! `motes.ParticleSystem`: the engine's `World` seen from Python.

use motes_core::{Force, IntegratorKind, Masses, ParticleSystem, World};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::convert::{rows, scalar_or_vec, to_rows, to_vec, type_name};
use crate::errors::{IntoPy, guard, to_py};
use crate::forces::{
    CallableForce, PyAttractor, PyDrag, PyForceField, PyGravity, PyPlane, PySprings, PyVortex,
    callable_name,
};

/// Counts of an `advance` or `integrate` call.
#[pyclass(name = "Stats", module = "motes", frozen, get_all)]
#[derive(Clone, Copy)]
pub struct PyStats {
    /// Steps taken (for rk45: accepted steps).
    pub steps_accepted: u64,
    /// Steps rejected by rk45's error control (0 for fixed-step integrators).
    pub steps_rejected: u64,
    /// Derivative evaluations (each sums every force once).
    pub evaluations: u64,
}

#[pymethods]
impl PyStats {
    fn __repr__(&self) -> String {
        format!(
            "Stats(steps_accepted={}, steps_rejected={}, evaluations={})",
            self.steps_accepted, self.steps_rejected, self.evaluations
        )
    }
}

impl From<motes_core::AdaptiveStats> for PyStats {
    fn from(s: motes_core::AdaptiveStats) -> Self {
        Self {
            steps_accepted: s.steps_accepted,
            steps_rejected: s.steps_rejected,
            evaluations: s.evaluations,
        }
    }
}

/// The rk45 tolerances asked for, with the defaults (1e-6, 1e-9) filled in
/// for the one not given; `None` when neither was given.
pub fn tolerances(rtol: Option<f64>, atol: Option<f64>) -> Option<(f64, f64)> {
    (rtol.is_some() || atol.is_some()).then(|| (rtol.unwrap_or(1e-6), atol.unwrap_or(1e-9)))
}

/// Checks a step count.
pub fn step_count(py: Python<'_>, steps: i64) -> PyResult<u64> {
    u64::try_from(steps).map_err(|_| {
        crate::errors::raise(py, "InputError", format!("steps must be >= 0, got {steps}"))
    })
}

/// Parses an integrator name (the engine's error lists the valid ones).
pub fn kind(py: Python<'_>, name: &str) -> PyResult<IntegratorKind> {
    name.parse::<IntegratorKind>()
        .map_err(|e| to_py(py, e.into()))
}

/// A particle system with its forces and colliders.
#[pyclass(name = "ParticleSystem", module = "motes")]
pub struct PyParticleSystem {
    world: World<f64>,
    /// Whether a Python callback is among the forces: then steps keep the GIL.
    has_callbacks: bool,
    springs: u64,
}

impl PyParticleSystem {
    fn dim(&self) -> usize {
        self.world.particles.dim()
    }

    /// Runs `f` on the world with panics turned into exceptions, releasing
    /// the GIL for the duration unless a Python force needs it or the work
    /// (`particle_steps`, an estimate) is too small to be worth the hand-off.
    fn run<T: Send>(
        &mut self,
        py: Python<'_>,
        particle_steps: u64,
        f: impl FnOnce(&mut World<f64>) -> Result<T, motes_core::MotesError> + Send,
    ) -> PyResult<T> {
        // releasing and re-taking the GIL costs about as much as stepping a
        // few thousand particles once
        const WORTH_RELEASING: u64 = 4096;
        let world = &mut self.world;
        let result = guard(py, || {
            if self.has_callbacks || particle_steps < WORTH_RELEASING {
                Ok(f(world))
            } else {
                Ok(py.detach(|| f(world)))
            }
        })?;
        result.py_err(py)
    }
}

#[pymethods]
impl PyParticleSystem {
    #[new]
    #[pyo3(signature = (dim=3))]
    fn new(py: Python<'_>, dim: i64) -> PyResult<Self> {
        let dim = usize::try_from(dim).unwrap_or(usize::MAX);
        Ok(Self {
            world: World::new(ParticleSystem::new(dim).py_err(py)?),
            has_callbacks: false,
            springs: 0,
        })
    }

    /// Spatial dimension, 2 or 3.
    #[getter(dim)]
    fn py_dim(&self) -> usize {
        self.dim()
    }

    /// Number of particles.
    #[getter]
    fn n(&self) -> usize {
        self.world.particles.len()
    }

    fn __len__(&self) -> usize {
        self.world.particles.len()
    }

    /// Number of springs added.
    #[getter]
    fn n_springs(&self) -> u64 {
        self.springs
    }

    /// Adds particles; returns their indices.
    #[pyo3(signature = (positions, velocities=None, masses=None))]
    fn add_particles<'py>(
        &mut self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        velocities: Option<&Bound<'py, PyAny>>,
        masses: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let d = self.dim();
        let (x, n) = rows(positions, "positions", d, None)?;
        let v = velocities
            .map(|v| rows(v, "velocities", d, Some(n)))
            .transpose()?;
        let m = match masses {
            None => vec![1.0],
            Some(m) => scalar_or_vec(m, "masses", n)?,
        };
        // a scalar gives one value; (n,) gives n (the same thing when n = 1)
        let masses = if m.len() == n {
            Masses::PerParticle(&m)
        } else {
            Masses::Uniform(m[0])
        };
        let range = self
            .world
            .particles
            .add_particles(&x, v.as_ref().map(|(v, _)| v.as_slice()), masses)
            .py_err(py)?;
        Ok(PyArray1::from_vec(py, range.map(|i| i as i64).collect()))
    }

    /// Pins particles: they never move (infinite mass, zero velocity).
    fn pin(&mut self, py: Python<'_>, indices: &Bound<'_, PyAny>) -> PyResult<()> {
        let idx = crate::convert::indices(indices, "pin indices")?;
        self.world.particles.pin(&idx).py_err(py)
    }

    /// Unpins particles: they get their mass back.
    fn unpin(&mut self, py: Python<'_>, indices: &Bound<'_, PyAny>) -> PyResult<()> {
        let idx = crate::convert::indices(indices, "unpin indices")?;
        self.world.particles.unpin(&idx).py_err(py)
    }

    /// Positions (m), a new (n, dim) array.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_rows(py, self.world.particles.positions(), self.dim())
    }

    #[setter]
    fn set_positions(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let (x, _) = rows(value, "positions", self.dim(), Some(self.n()))?;
        self.world.particles.set_positions(&x).py_err(py)
    }

    /// Velocities (m/s), a new (n, dim) array.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_rows(py, self.world.particles.velocities(), self.dim())
    }

    #[setter]
    fn set_velocities(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let (v, _) = rows(value, "velocities", self.dim(), Some(self.n()))?;
        self.world.particles.set_velocities(&v).py_err(py)
    }

    /// Masses (kg), a new (n,) array.
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vec(py, self.world.particles.masses())
    }

    #[setter]
    fn set_masses(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.n();
        let mut m = scalar_or_vec(value, "masses", n)?;
        if m.len() == 1 && n != 1 {
            m = vec![m[0]; n];
        }
        self.world.particles.set_masses(&m).py_err(py)
    }

    /// Which particles are pinned, a new (n,) bool array.
    #[getter]
    fn pinned<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let p = &self.world.particles;
        PyArray1::from_vec(py, (0..p.len()).map(|i| p.is_pinned(i)).collect())
    }

    /// Simulation time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.world.particles.time()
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
        self.world.particles.set_time(t);
        Ok(())
    }

    /// Adds a force object (Gravity, Drag, Springs, ForceField, Attractor,
    /// Vortex, or a callable fn(positions, velocities, t) -> forces).
    /// Returns its index.
    fn add_force(&mut self, py: Python<'_>, force: &Bound<'_, PyAny>) -> PyResult<usize> {
        let d = self.dim();
        let mut springs = 0;
        let mut callback = false;
        let boxed: Box<dyn Force<f64>> = if let Ok(g) = force.extract::<PyGravity>() {
            match g.inner {
                Some(g) => Box::new(g),
                None => Box::new(motes_core::Gravity::earth(d).py_err(py)?),
            }
        } else if let Ok(f) = force.extract::<PyDrag>() {
            Box::new(f.inner)
        } else if let Ok(s) = force.extract::<PySprings>() {
            springs = s.inner.len() as u64;
            Box::new(s.inner)
        } else if let Ok(a) = force.extract::<PyAttractor>() {
            Box::new(a.inner)
        } else if let Ok(v) = force.extract::<PyVortex>() {
            Box::new(v.inner)
        } else if let Ok(f) = force.cast::<PyForceField>() {
            callback = true;
            let f = f.get();
            Box::new(CallableForce {
                func: f.func.clone_ref(py),
                name: f.name.clone(),
            })
        } else if force.is_callable() {
            callback = true;
            Box::new(CallableForce {
                func: force.clone().unbind(),
                name: callable_name("ForceField", force),
            })
        } else {
            return Err(PyTypeError::new_err(format!(
                "add_force takes Gravity, Drag, Springs, ForceField, Attractor, Vortex or a callable, got {}",
                type_name(force)
            )));
        };
        let index = self.world.add_force(boxed).py_err(py)?;
        self.springs += springs;
        self.has_callbacks |= callback;
        Ok(index)
    }

    /// Adds a collider (Plane). Returns its index.
    fn add_collider(&mut self, py: Python<'_>, collider: &Bound<'_, PyAny>) -> PyResult<usize> {
        let plane = collider.extract::<PyPlane>().map_err(|_| {
            PyTypeError::new_err(format!(
                "add_collider takes a Plane, got {}",
                type_name(collider)
            ))
        })?;
        self.world.add_collider(Box::new(plane.inner)).py_err(py)
    }

    /// Advances by `steps` steps of `dt` (s) with the named integrator.
    #[pyo3(signature = (dt, integrator="symplectic_euler", steps=1, *, rtol=None, atol=None))]
    fn step(
        &mut self,
        py: Python<'_>,
        dt: f64,
        integrator: &str,
        steps: i64,
        rtol: Option<f64>,
        atol: Option<f64>,
    ) -> PyResult<()> {
        let kind = kind(py, integrator)?;
        let steps = step_count(py, steps)?;
        if let Some((rtol, atol)) = tolerances(rtol, atol) {
            self.world.set_tolerances(rtol, atol).py_err(py)?;
        }
        let work = (self.n() as u64).saturating_mul(steps);
        self.run(py, work, |w| w.step(dt, kind, steps))
    }

    /// Advances by `duration` (s); rk45 picks its own steps, fixed-step
    /// integrators need `dt`. Returns the step counts.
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
        if let Some((rtol, atol)) = tolerances(rtol, atol) {
            self.world.set_tolerances(rtol, atol).py_err(py)?;
        }
        self.run(py, u64::MAX, |w| w.advance(duration, kind, dt))
            .map(PyStats::from)
    }

    /// Sum of all forces (N) at the current state, a new (n, dim) array.
    fn compute_forces<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.run(py, self.n() as u64, |w| w.compute_forces())?;
        to_rows(py, self.world.particles.forces(), self.dim())
    }

    /// Kinetic energy Σ ½ m |v|² (J).
    fn kinetic_energy(&self) -> f64 {
        self.world.kinetic_energy()
    }

    /// Potential energy (J) of gravity and springs (other forces have none).
    fn potential_energy(&self) -> f64 {
        self.world.potential_energy()
    }

    /// Kinetic plus potential energy (J).
    fn energy(&self) -> f64 {
        self.world.kinetic_energy() + self.world.potential_energy()
    }

    /// Total momentum Σ m v (kg·m/s), a new (dim,) array.
    fn momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vec(py, &self.world.momentum())
    }

    fn __repr__(&self) -> String {
        format!(
            "ParticleSystem(dim={}, n={}, forces={}, colliders={}, time={})",
            self.dim(),
            self.n(),
            self.world.forces().len(),
            self.world.colliders().len(),
            self.time()
        )
    }
}
