//! `motes.ParticleSystem`: the engine's `World` seen from Python.

use motes_core::{
    DeathSource, IntegratorKind, Masses, MotesError, ParticleId, ParticleSystem, Progress, Real,
    State, World,
};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{AnyInt, Float, read_only, rows_as, scalar_or_vec_as, to_rows, to_vec};
use crate::errors::{IntoPy, guard, raise, to_py};
use crate::forces::{build_collider, build_force};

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
    /// Impacts rk45 stopped its steps at (colliders with continuous
    /// detection); 0 for the fixed-step integrators.
    pub events: u64,
}

#[pymethods]
impl PyStats {
    fn __repr__(&self) -> String {
        format!(
            "Stats(steps_accepted={}, steps_rejected={}, evaluations={}, events={})",
            self.steps_accepted, self.steps_rejected, self.evaluations, self.events
        )
    }
}

impl From<motes_core::AdaptiveStats> for PyStats {
    fn from(s: motes_core::AdaptiveStats) -> Self {
        Self {
            steps_accepted: s.steps_accepted,
            steps_rejected: s.steps_rejected,
            evaluations: s.evaluations,
            events: s.events,
        }
    }
}

/// The rk45 tolerances asked for, with the engine's defaults filled in
/// for the one not given; `None` when neither was given.
pub fn tolerances(rtol: Option<f64>, atol: Option<f64>) -> Option<(f64, f64)> {
    use motes_ode::DormandPrince45;
    (rtol.is_some() || atol.is_some()).then(|| {
        (
            rtol.unwrap_or(DormandPrince45::<f64>::DEFAULT_RTOL),
            atol.unwrap_or(DormandPrince45::<f64>::DEFAULT_ATOL),
        )
    })
}

/// Checks a step count: from 0 to [`motes_core::MAX_STEPS`].
pub fn step_count(steps: AnyInt) -> PyResult<u64> {
    let too_many = |n: f64| {
        motes_core::check_steps(n, "steps")
            .map_err(|e| Python::attach(|py| to_py(py, e)))
            .map(|_| 0)
    };
    match steps {
        // at least 2^(bits-1)
        AnyInt::Huge {
            negative: false,
            bits,
        } => too_many(2f64.powi(bits.min(1024) as i32 - 1)),
        AnyInt::Fits(v) if v > motes_core::MAX_STEPS as i64 => too_many(v as f64),
        _ => steps.within("steps", 0, i64::MAX).map(|s| s as u64),
    }
}

/// Checks an index into a list of `len` things (forces, colliders).
fn list_index(index: AnyInt, what: &str, len: usize) -> PyResult<usize> {
    let max = len as i64 - 1;
    if max < 0 {
        let got = match index {
            AnyInt::Fits(i) => i.to_string(),
            AnyInt::Huge { .. } => "a huge integer".into(),
        };
        return Err(crate::convert::input_error(format!(
            "{what} {got} names nothing: the list is empty"
        )));
    }
    index.within(what, 0, max).map(|i| i as usize)
}

/// Parses an integrator name (the engine's error lists the valid ones).
pub fn kind(py: Python<'_>, name: &str) -> PyResult<IntegratorKind> {
    name.parse::<IntegratorKind>()
        .map_err(|e| to_py(py, e.into()))
}

/// The engine's world in the float type the user chose.
enum AnyWorld {
    F64(World<f64>),
    F32(World<f32>),
}

/// Runs `$body` with `$w` bound to the world, whatever its float type.
macro_rules! with_world {
    ($self:expr, $w:ident => $body:expr) => {
        match &$self.world {
            AnyWorld::F64($w) => $body,
            AnyWorld::F32($w) => $body,
        }
    };
    (mut $self:expr, $w:ident => $body:expr) => {
        match &mut $self.world {
            AnyWorld::F64($w) => $body,
            AnyWorld::F32($w) => $body,
        }
    };
}

/// A particle system with its forces and colliders.
#[pyclass(name = "ParticleSystem", module = "motes")]
pub struct PyParticleSystem {
    world: AnyWorld,
    /// Whether a Python callback is among the forces: then steps keep the GIL.
    has_callbacks: bool,
    /// Per force: whether it calls back into Python.
    kinds: Vec<bool>,
    /// What `__reduce__` (pickle, `copy.deepcopy`) needs to make it again.
    recipe: Recipe,
}

/// An emitter of a [`Recipe`]: the object, the keyword arguments of
/// `add_emitter`, the particles it was bound to if that matters.
type EmitterEntry = (Py<PyAny>, Py<PyDict>, Option<Py<PyState>>);

/// The objects a system was given, as it holds them now (a replaced force
/// replaces its entry, a removed one is gone), each with the particles it
/// was bound to when its binding depends on them (springs' ends and rest
/// lengths, the ids an emitter answers the deaths of). Replayed in order on
/// a new system, then the state restored, they give the same system: the
/// engine's objects are made from these the same way both times.
#[derive(Default)]
struct Recipe {
    /// Force objects (kinds, `ForceField`s, callables), each with the
    /// particles it was bound to if that matters.
    forces: Vec<(Py<PyAny>, Option<Py<PyState>>)>,
    colliders: Vec<Py<PyAny>>,
    /// Emitters with the keyword arguments of `add_emitter`.
    emitters: Vec<EmitterEntry>,
    kills: Vec<Py<PyAny>>,
    /// `add_attribute` calls: name, default (None: 0).
    attributes: Vec<(String, Option<Py<PyAny>>)>,
    /// The last snapshot taken, reused while the particles are unchanged.
    last: Option<Py<PyState>>,
}

/// `copy.deepcopy(obj)`, for what the recipe keeps of the caller's objects.
fn deep_copy(obj: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    Ok(obj
        .py()
        .import("copy")?
        .getattr("deepcopy")?
        .call1((obj,))?
        .unbind())
}

/// Whether a force object's binding depends on the particles present when
/// it is added: a declared kind that names particles (pairs, an index) or
/// derives a default when bound (springs' rest lengths).
fn binds_to_particles(force: &Bound<'_, PyAny>) -> bool {
    use motes_core::kinds::{ParamDefault, ParamKind};
    force.cast::<crate::kinds::PyKind>().is_ok_and(|k| {
        k.get().params.spec().params.iter().any(|p| {
            matches!(p.kind, ParamKind::Pairs | ParamKind::Index)
                || matches!(p.default, ParamDefault::Derived(_))
        })
    })
}

/// Whether two particle stores hold the same particles, bit for bit.
fn same_particles<T: Float>(a: &ParticleSystem<T>, b: &ParticleSystem<T>) -> bool {
    let bits = |x: &[T], y: &[T]| {
        x.len() == y.len()
            && x.iter()
                .zip(y)
                .all(|(p, q)| p.to_f64_lossy().to_bits() == q.to_f64_lossy().to_bits())
    };
    a.len() == b.len()
        && a.time().to_f64_lossy().to_bits() == b.time().to_f64_lossy().to_bits()
        && a.next_id() == b.next_id()
        && a.ids() == b.ids()
        && bits(a.positions(), b.positions())
        && bits(a.velocities(), b.velocities())
        && bits(a.masses(), b.masses())
        && (0..a.len()).all(|i| a.is_pinned(i) == b.is_pinned(i))
        && a.attribute_names().eq(b.attribute_names())
        && a.attribute_names()
            .all(|n| match (a.attribute(n), b.attribute(n)) {
                (Some(x), Some(y)) => bits(x, y),
                _ => false,
            })
}

impl PyParticleSystem {
    fn recount(&mut self) {
        self.has_callbacks = self.kinds.iter().any(|&k| k);
    }

    /// The particles now (without the emitters' progress), for the recipe:
    /// the last snapshot again while they are unchanged.
    fn snapshot(&mut self, py: Python<'_>) -> PyResult<Py<PyState>> {
        if let Some(last) = &self.recipe.last {
            let same = match (&self.world, &last.get().state) {
                (AnyWorld::F64(w), AnyState::F64(s)) => same_particles(w.particles(), &s.particles),
                (AnyWorld::F32(w), AnyState::F32(s)) => same_particles(w.particles(), &s.particles),
                _ => false,
            };
            if same {
                return Ok(last.clone_ref(py));
            }
        }
        let state = match &self.world {
            AnyWorld::F64(w) => AnyState::F64(State {
                particles: w.particles().clone(),
                rk45_next_step: None,
                emitters: Vec::new(),
            }),
            AnyWorld::F32(w) => AnyState::F32(State {
                particles: w.particles().clone(),
                rk45_next_step: None,
                emitters: Vec::new(),
            }),
        };
        let snap = Py::new(py, PyState { state })?;
        self.recipe.last = Some(snap.clone_ref(py));
        Ok(snap)
    }

    /// A snapshot if `force` binds to the particles present.
    fn snapshot_for(
        &mut self,
        py: Python<'_>,
        force: &Bound<'_, PyAny>,
    ) -> PyResult<Option<Py<PyState>>> {
        if binds_to_particles(force) {
            self.snapshot(py).map(Some)
        } else {
            Ok(None)
        }
    }
}

/// Runs `f` on `world` with panics turned into exceptions, releasing the GIL
/// unless a Python force needs it or the work (`particle_steps`, an
/// estimate) is too small to be worth the hand-off.
fn run<W: Send, R: Send>(
    py: Python<'_>,
    world: &mut W,
    keep_gil: bool,
    particle_steps: u64,
    f: impl FnOnce(&mut W) -> Result<R, MotesError> + Send,
) -> PyResult<R> {
    // releasing and re-taking the GIL costs about as much as stepping a few
    // thousand particles once
    const WORTH_RELEASING: u64 = 4096;
    let result = guard(py, || {
        if keep_gil || particle_steps < WORTH_RELEASING {
            Ok(f(world))
        } else {
            Ok(py.detach(|| f(world)))
        }
    })?;
    result.py_err(py)
}

/// A world whose long calls stop on Ctrl-C (see `errors::check_signals`).
fn interruptible<T: Real>(particles: ParticleSystem<T>) -> World<T> {
    let mut w = World::new(particles);
    w.set_interrupt(Some(crate::errors::check_signals));
    w
}

/// Adds particles to a world of float type `T`; returns the range added.
fn add_particles<T: Float>(
    py: Python<'_>,
    w: &mut World<T>,
    positions: &Bound<'_, PyAny>,
    velocities: Option<&Bound<'_, PyAny>>,
    masses: Option<&Bound<'_, PyAny>>,
) -> PyResult<std::ops::Range<usize>> {
    let d = w.particles().dim();
    let (x, n) = rows_as::<T>(positions, "positions", d, None)?;
    let v = velocities
        .map(|v| rows_as::<T>(v, "velocities", d, Some(n)))
        .transpose()?;
    let m = match masses {
        None => vec![T::one()],
        Some(m) => scalar_or_vec_as::<T>(m, "masses", n)?,
    };
    // a scalar gives one value; (n,) gives n (the same thing when n = 1)
    let masses = if m.len() == n {
        Masses::PerParticle(&m)
    } else {
        Masses::Uniform(m[0])
    };
    w.particles_mut()
        .add_particles(&x, v.as_ref().map(|(v, _)| v.as_slice()), masses)
        .py_err(py)
}

/// `k` rows of `dim` values for an indexed setter: (k, dim), or one
/// (dim,) row for all `k`.
fn rows_at<T: Float>(obj: &Bound<'_, PyAny>, what: &str, dim: usize, k: usize) -> PyResult<Vec<T>> {
    let (data, shape) = crate::convert::floats_as::<T>(obj, what)?;
    match shape[..] {
        [d] if d == dim => Ok((0..k).flat_map(|_| data.iter().copied()).collect()),
        [rows, d] if d == dim && rows == k => Ok(data),
        _ => Err(crate::convert::input_error(format!(
            "{what} must have shape ({k}, {dim}) or ({dim},), got {}",
            crate::convert::shape_str(&shape)
        ))),
    }
}

/// The (rtol, atol) to set, if any were given.
fn set_tolerances<T: Float>(
    py: Python<'_>,
    w: &mut World<T>,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> PyResult<()> {
    if let Some((r, a)) = tolerances(rtol, atol) {
        w.set_tolerances(T::lit(r), T::lit(a)).py_err(py)?;
    }
    Ok(())
}

impl PyParticleSystem {
    fn dim(&self) -> usize {
        with_world!(self, w => w.particles().dim())
    }

    /// A RuntimeWarning when births were refused since `before`.
    fn warn_dropped(&self, py: Python<'_>, before: u64) -> PyResult<()> {
        let now = self.dropped();
        if now > before {
            let category = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
            let message = std::ffi::CString::new(format!(
                "max_particles ({}) reached: {} births refused (emitters go on when particles die)",
                self.max_particles(),
                now - before
            ))
            .unwrap_or_default();
            PyErr::warn(py, &category, &message, 1)?;
        }
        Ok(())
    }

    fn len(&self) -> usize {
        with_world!(self, w => w.particles().len())
    }
}

#[pymethods]
impl PyParticleSystem {
    #[new]
    #[pyo3(signature = (dim=AnyInt::Fits(3), dtype=None), text_signature = "(dim=3, dtype=None)")]
    fn new(py: Python<'_>, dim: AnyInt, dtype: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        // any value outside [0, 2^63) is refused below as "dim must be 2 or 3"
        let dim = match dim {
            AnyInt::Fits(d) => usize::try_from(d).unwrap_or(usize::MAX),
            AnyInt::Huge { .. } => usize::MAX,
        };
        let name = match dtype {
            None => "float64".to_owned(),
            Some(d) => crate::convert::numpy(py)?
                .getattr("dtype")?
                .call1((d,))
                .and_then(|d| d.getattr("name")?.extract::<String>())
                .map_err(|_| {
                    raise(
                        py,
                        "InputError",
                        format!("dtype must be float32 or float64, got {d}"),
                    )
                })?,
        };
        let world = match name.as_str() {
            "float64" => AnyWorld::F64(interruptible(ParticleSystem::new(dim).py_err(py)?)),
            "float32" => AnyWorld::F32(interruptible(ParticleSystem::new(dim).py_err(py)?)),
            other => {
                return Err(raise(
                    py,
                    "InputError",
                    format!("dtype must be float32 or float64, got {other}"),
                ));
            }
        };
        Ok(Self {
            world,
            has_callbacks: false,
            kinds: Vec::new(),
            recipe: Recipe::default(),
        })
    }

    /// What pickle and `copy.deepcopy` use: the objects given to the system
    /// (forces, colliders, emitters, kill rules, attributes, each force or
    /// emitter that binds to particles with the particles it was bound to),
    /// its settings and `state()`. Made again from them, the copy continues
    /// bitwise like the original. The counters `events`, `dropped` and
    /// `last_event_time` start again from zero in the copy. A force
    /// callback must itself be picklable (a module-level function, not a
    /// lambda) for pickle; `copy.deepcopy` shares it.
    fn __reduce__<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = PyDict::new(py);
        d.set_item("dim", self.dim())?;
        let dtype = match self.world {
            AnyWorld::F64(_) => f64::DTYPE,
            AnyWorld::F32(_) => f32::DTYPE,
        };
        d.set_item("dtype", dtype)?;
        let r = &self.recipe;
        let opt = |s: &Option<Py<PyState>>| s.as_ref().map(|s| s.clone_ref(py));
        let forces: Vec<(Py<PyAny>, Option<Py<PyState>>)> = r
            .forces
            .iter()
            .map(|(f, s)| (f.clone_ref(py), opt(s)))
            .collect();
        d.set_item("forces", forces)?;
        let colliders: Vec<Py<PyAny>> = r.colliders.iter().map(|c| c.clone_ref(py)).collect();
        d.set_item("colliders", colliders)?;
        let emitters: Vec<EmitterEntry> = r
            .emitters
            .iter()
            .map(|(e, k, s)| (e.clone_ref(py), k.clone_ref(py), opt(s)))
            .collect();
        d.set_item("emitters", emitters)?;
        let kills: Vec<Py<PyAny>> = r.kills.iter().map(|k| k.clone_ref(py)).collect();
        d.set_item("kills", kills)?;
        let attributes: Vec<(String, Option<Py<PyAny>>)> = r
            .attributes
            .iter()
            .map(|(n, v)| (n.clone(), v.as_ref().map(|v| v.clone_ref(py))))
            .collect();
        d.set_item("attributes", attributes)?;
        d.set_item("seed", self.seed())?;
        d.set_item("max_particles", self.max_particles())?;
        d.set_item("tolerances", self.tolerances())?;
        d.set_item("state", Py::new(py, self.state())?)?;
        let rebuild = py.import("motes._pickling")?.getattr("rebuild_system")?;
        (rebuild, (d,)).into_pyobject(py).map(Bound::into_any)
    }

    /// The tolerances of rk45 (relative, absolute in m and m/s) that the
    /// next step uses (the `rtol` and `atol` last given, else 1e-6 and 1e-9).
    #[getter]
    fn tolerances(&self) -> (f64, f64) {
        with_world!(self, w => {
            let (r, a) = w.tolerances();
            (r.to_f64_lossy(), a.to_f64_lossy())
        })
    }

    #[setter(tolerances)]
    fn assign_tolerances(&mut self, py: Python<'_>, value: (f64, f64)) -> PyResult<()> {
        with_world!(mut self, w => set_tolerances(py, w, Some(value.0), Some(value.1)))
    }

    /// Spatial dimension, 2 or 3.
    #[getter(dim)]
    fn py_dim(&self) -> usize {
        self.dim()
    }

    /// The float type of the state: a numpy dtype, float64 or float32.
    #[getter]
    fn dtype<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let name = match self.world {
            AnyWorld::F64(_) => f64::DTYPE,
            AnyWorld::F32(_) => f32::DTYPE,
        };
        crate::convert::numpy(py)?.getattr("dtype")?.call1((name,))
    }

    /// Number of particles.
    #[getter]
    fn n(&self) -> usize {
        self.len()
    }

    fn __len__(&self) -> usize {
        self.len()
    }

    /// Number of springs (those to removed particles are gone).
    #[getter]
    fn n_springs(&self) -> usize {
        with_world!(self, w => w.forces().iter().map(|f| f.particle_pairs().len()).sum())
    }

    /// The springs now, a new (m, 2) int64 array of particle index pairs:
    /// every spring force's, in the order of the forces (those to removed
    /// particles are gone).
    #[getter]
    fn springs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<i64> = with_world!(self, w => w
            .forces()
            .iter()
            .flat_map(|f| f.particle_pairs().iter())
            .flat_map(|&[a, b]| [a as i64, b as i64])
            .collect());
        let m = flat.len() / 2;
        read_only(numpy::PyArrayMethods::reshape(&PyArray1::from_vec(py, flat), [m, 2])?.into_any())
    }

    /// The particles' ids, a read-only (n,) uint64 array: each particle's
    /// own, kept while others are added and removed, never reused.
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let ids = with_world!(self, w => w.particles().ids().iter().map(|i| i.0).collect());
        read_only(PyArray1::from_vec(py, ids).into_any())
    }

    /// Adds a named per-particle column (present and future particles;
    /// new ones get `default`): one float a particle for a scalar
    /// `default`, or `len(default)` floats (`color`: 3). Names match
    /// `[a-z][a-z0-9_]{0,63}`; the built-in ones (`age`, `lifetime`,
    /// `radius`, `color`, `hits`, `emitter`, `hit_time`, `hit_position`,
    /// `hit_normal`; the last two of width dim) must keep their widths.
    /// `"radius"` (m) keeps particles that far from collider surfaces. An
    /// existing column of the same width keeps its values.
    #[pyo3(signature = (name, default=None))]
    fn add_attribute(
        &mut self,
        py: Python<'_>,
        name: &str,
        default: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let values = match default {
            None => vec![0.0],
            Some(d) => attribute_values(d, &format!("attribute {name:?} default"))?,
        };
        // lifetime may be inf (immortal), hit_time -inf (never hit)
        let inf_ok = |v: f64| match name {
            motes_core::LIFETIME => v == f64::INFINITY,
            motes_core::HIT_TIME => v == f64::NEG_INFINITY,
            _ => false,
        };
        if let Some(bad) = values
            .iter()
            .find(|v| v.is_nan() || (!v.is_finite() && !inf_ok(**v)))
        {
            return Err(raise(
                py,
                "InputError",
                format!("attribute {name:?} default must be finite, got {bad}"),
            ));
        }
        with_world!(mut self, w => {
            let d: Vec<_> = values.iter().map(|&v| Real::lit(v)).collect();
            w.particles_mut().add_attribute_wide(name, &d).py_err(py)
        })?;
        // a copy: the caller may change its list later
        let default = default.map(|d| deep_copy(d)).transpose()?;
        self.recipe.attributes.push((name.to_owned(), default));
        Ok(())
    }

    /// The attributes, a mapping name -> a new array ((n,) or (n, width));
    /// assigning an item writes the attribute.
    #[getter]
    fn attributes(slf: Bound<'_, Self>) -> PyAttributes {
        PyAttributes {
            system: slf.unbind(),
        }
    }

    /// Each particle's age (s), a read-only (n,) array (zeros when nothing
    /// ages).
    #[getter]
    fn ages<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        read_only(with_world!(self, w => column_or(py, w.particles(), motes_core::AGE, 0.0)))
    }

    /// Each particle's lifetime (s; inf: immortal), a read-only (n,) array.
    #[getter]
    fn lifetimes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        read_only(
            with_world!(self, w => column_or(py, w.particles(), motes_core::LIFETIME, f64::INFINITY)),
        )
    }

    /// Adds an emitter (`motes.Emitter`); returns its index. `attributes`
    /// gives its particles initial values of other attributes (name ->
    /// value or values; made with zeros for the other particles when
    /// missing). `on_death_of` makes an emitter with `per_death > 0` answer
    /// the deaths of the particles of an emitter (its index) or of the
    /// particles with the given ids (alive now); by default every death.
    /// `mesh_points` ((k, dim), m) are the points of a `points` source;
    /// `mesh_vertices` ((k, 3), m) and `mesh_triangles` ((m, 3) vertex
    /// indices) the mesh of a `triangles` source. `keyframe_times` ((k,),
    /// s) and `keyframe_positions` ((k, dim), m) move the source: its
    /// offset, linear between keyframes.
    #[pyo3(signature = (emitter, *, attributes=None, on_death_of=None, mesh_points=None, mesh_vertices=None, mesh_triangles=None, keyframe_times=None, keyframe_positions=None))]
    #[allow(clippy::too_many_arguments)]
    fn add_emitter(
        &mut self,
        py: Python<'_>,
        emitter: &Bound<'_, PyAny>,
        attributes: Option<&Bound<'_, PyDict>>,
        on_death_of: Option<&Bound<'_, PyAny>>,
        mesh_points: Option<&Bound<'_, PyAny>>,
        mesh_vertices: Option<&Bound<'_, PyAny>>,
        mesh_triangles: Option<&Bound<'_, PyAny>>,
        keyframe_times: Option<&Bound<'_, PyAny>>,
        keyframe_positions: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<usize> {
        let d = self.dim();
        let mut e = build_emitter(py, emitter, d)?;
        match (keyframe_times, keyframe_positions) {
            (None, None) => {}
            (Some(t), Some(x)) => {
                let (t, shape) = crate::convert::floats(t, "keyframe_times")?;
                if shape.len() != 1 {
                    return Err(crate::convert::input_error(format!(
                        "keyframe_times must have shape (k,), got {}",
                        crate::convert::shape_str(&shape)
                    )));
                }
                let (x, _) = crate::convert::rows(x, "keyframe_positions", d, Some(t.len()))?;
                e = e.with_keyframes(&t, &x).py_err(py)?;
            }
            _ => {
                return Err(crate::convert::input_error(
                    "add_emitter needs keyframe_times and keyframe_positions together",
                ));
            }
        }
        if let Some(x) = mesh_points {
            let (x, _) = crate::convert::rows(x, "mesh_points", d, None)?;
            e = e.with_points(&x).py_err(py)?;
        }
        match (mesh_vertices, mesh_triangles) {
            (None, None) => {}
            (Some(v), Some(t)) => {
                let (v, _) = crate::convert::rows(v, "mesh_vertices", 3, None)?;
                let tri = crate::convert::numpy(py)?.call_method1("asarray", (t,))?;
                let shape: Vec<usize> = tri.getattr("shape")?.extract()?;
                if !matches!(shape[..], [_, 3]) {
                    return Err(crate::convert::input_error(format!(
                        "mesh_triangles must have shape (m, 3), got {}",
                        crate::convert::shape_str(&shape)
                    )));
                }
                let t = crate::convert::indices(&tri, "mesh_triangles")?;
                e = e.with_triangles(&v, &t).py_err(py)?;
            }
            _ => {
                return Err(crate::convert::input_error(
                    "add_emitter needs mesh_vertices and mesh_triangles together",
                ));
            }
        }
        if let Some(attrs) = attributes {
            let mut list = Vec::new();
            for (k, v) in attrs.iter() {
                let name: String = k.extract().map_err(|_| {
                    crate::convert::type_error("add_emitter attributes: names must be strings")
                })?;
                let values = attribute_values(&v, &format!("Emitter attribute {name:?}"))?;
                list.push((name, values));
            }
            e = e.with_attributes(list).py_err(py)?;
        }
        if let Some(src) = on_death_of {
            let source = if let Ok(i) = src.extract::<AnyInt>() {
                let n = with_world!(self, w => w.emitters().len());
                DeathSource::Emitter(i.within("add_emitter on_death_of", 0, n as i64)? as usize)
            } else {
                let ids = state_ids(src).map_err(|_| {
                    crate::convert::type_error(
                        "add_emitter on_death_of must be an emitter index or a sequence of particle ids",
                    )
                })?;
                let mut ids: Vec<ParticleId> = ids.into_iter().map(ParticleId).collect();
                ids.sort_unstable();
                ids.dedup();
                let unknown = with_world!(self, w => ids.iter().find(|i| w.particles().index_of(**i).is_none()).copied());
                if let Some(u) = unknown {
                    return Err(raise(
                        py,
                        "InputError",
                        format!(
                            "add_emitter on_death_of: id {} is not a particle of the system",
                            u.0
                        ),
                    ));
                }
                DeathSource::Ids(ids)
            };
            e = e.on_death_of(source).py_err(py)?;
        }
        let kwargs = PyDict::new(py);
        for (key, value) in [
            ("attributes", attributes.map(|a| a.as_any())),
            ("on_death_of", on_death_of),
            ("mesh_points", mesh_points),
            ("mesh_vertices", mesh_vertices),
            ("mesh_triangles", mesh_triangles),
            ("keyframe_times", keyframe_times),
            ("keyframe_positions", keyframe_positions),
        ] {
            if let Some(v) = value {
                kwargs.set_item(key, v)?;
            }
        }
        // the ids an emitter answers must be there when it is made again
        let snap = on_death_of.map(|_| self.snapshot(py)).transpose()?;
        let index = with_world!(mut self, w => w.add_emitter(e).py_err(py))?;
        // a copy: the caller may change its arrays and dicts later
        let kwargs = deep_copy(kwargs.as_any())?
            .into_bound(py)
            .cast_into::<PyDict>()?;
        self.recipe
            .emitters
            .push((emitter.clone().unbind(), kwargs.unbind(), snap));
        Ok(index)
    }

    /// Number of emitters.
    #[getter]
    fn n_emitters(&self) -> usize {
        with_world!(self, w => w.emitters().len())
    }

    /// Adds a kill rule (`motes.Kill`); returns its index.
    fn add_kill_rule(&mut self, py: Python<'_>, rule: &Bound<'_, PyAny>) -> PyResult<usize> {
        let d = self.dim();
        let r = build_kill(py, rule, d)?;
        let index = with_world!(mut self, w => w.add_kill_rule(r).py_err(py))?;
        self.recipe.kills.push(rule.clone().unbind());
        Ok(index)
    }

    /// Number of kill rules.
    #[getter]
    fn n_kill_rules(&self) -> usize {
        with_world!(self, w => w.kill_rules().len())
    }

    /// The seed of the emitters' random draws (a draw is keyed by seed,
    /// emitter index, particle id and draw number).
    #[getter]
    fn seed(&self) -> u64 {
        with_world!(self, w => w.seed())
    }

    #[setter]
    fn set_seed(&mut self, seed: AnyInt) -> PyResult<()> {
        let seed = seed.within("seed", 0, i64::MAX)? as u64;
        with_world!(mut self, w => w.set_seed(seed));
        Ok(())
    }

    /// The particle count at which emitters stop emitting (with a
    /// RuntimeWarning); by default from the machine's memory.
    #[getter]
    fn max_particles(&self) -> usize {
        with_world!(self, w => w.max_particles())
    }

    #[setter]
    fn set_max_particles(&mut self, max: AnyInt) -> PyResult<()> {
        let max = max.within("max_particles", 0, i64::MAX)? as usize;
        with_world!(mut self, w => w.set_max_particles(max));
        Ok(())
    }

    /// Births refused because the system was at max_particles, so far.
    #[getter]
    fn dropped(&self) -> u64 {
        with_world!(self, w => w.dropped())
    }

    /// Impacts rk45 has stopped its steps at so far (colliders with
    /// continuous detection).
    #[getter]
    fn events(&self) -> u64 {
        with_world!(self, w => w.events())
    }

    /// The time (s) of the last impact rk45 stopped a step at (where the
    /// particle met the collider), or None.
    #[getter]
    fn last_event_time(&self) -> Option<f64> {
        with_world!(self, w => w.last_event_time().map(|t| t.to_f64_lossy()))
    }

    /// The names of the per-particle attributes, in the order they were added.
    #[getter]
    fn attribute_names(&self) -> Vec<String> {
        with_world!(self, w => w.particles().attribute_names().map(str::to_owned).collect())
    }

    /// The values of attribute `name`, a new (n,) array ((n, width) for a
    /// wider one).
    fn attribute<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        with_world!(self, w => attribute_array(py, w.particles(), name))
    }

    /// Replaces the values of attribute `name` (a scalar, one row of
    /// `width` values for all, or (n,) / (n, width) finite values); with
    /// `indices` (an int or (k,) ints), only those particles' ((k,) or
    /// (k, width) values, or one for all of them).
    #[pyo3(signature = (name, values, indices=None))]
    fn set_attribute(
        &mut self,
        py: Python<'_>,
        name: &str,
        values: &Bound<'_, PyAny>,
        indices: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let idx = indices
            .map(|i| crate::convert::indices(i, "set_attribute indices"))
            .transpose()?;
        with_world!(mut self, w => set_attribute(py, w, name, values, idx.as_deref()))
    }

    /// Removes the particles at `indices`; the others keep their order and
    /// ids, springs to removed particles are dropped. Returns, for each
    /// particle before the call, its index after it (-1: removed).
    fn remove_particles<'py>(
        &mut self,
        py: Python<'py>,
        indices: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let idx = crate::convert::indices(indices, "remove_particles indices")?;
        let remap = with_world!(mut self, w => w.remove_particles(&idx).py_err(py))?;
        let new = (0..remap.old_len())
            .map(|i| remap.new_index(i).map_or(-1, |j| j as i64))
            .collect();
        Ok(PyArray1::from_vec(py, new))
    }

    /// A complete checkpoint of the evolving state (positions, velocities,
    /// masses, pins, ids, next id, attributes, time, rk45's next step size,
    /// the emitters' progress): `set_state` with it continues bitwise as if
    /// never stopped.
    fn state(&self) -> PyState {
        PyState {
            state: match &self.world {
                AnyWorld::F64(w) => AnyState::F64(w.state()),
                AnyWorld::F32(w) => AnyState::F32(w.state()),
            },
        }
    }

    /// Restores a checkpoint made by `state` (or `State.from_arrays`); the
    /// forces find their particles again by id. The system keeps the
    /// defaults of its attributes (what `add_attribute` gave new
    /// particles) for those the checkpoint holds with the same width.
    fn set_state(&mut self, py: Python<'_>, state: &PyState) -> PyResult<()> {
        match (&mut self.world, &state.state) {
            (AnyWorld::F64(w), AnyState::F64(s)) => {
                let mut s = s.clone();
                s.particles.keep_defaults_of(w.particles());
                w.set_state(s).py_err(py)
            }
            (AnyWorld::F32(w), AnyState::F32(s)) => {
                let mut s = s.clone();
                s.particles.keep_defaults_of(w.particles());
                w.set_state(s).py_err(py)
            }
            _ => Err(raise(
                py,
                "InputError",
                "set_state: the state's dtype differs from the system's",
            )),
        }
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
        let range = guard(
            py,
            || with_world!(mut self, w => add_particles(py, w, positions, velocities, masses)),
        )?;
        Ok(PyArray1::from_vec(py, range.map(|i| i as i64).collect()))
    }

    /// Pins particles: they never move (infinite mass, zero velocity).
    fn pin(&mut self, py: Python<'_>, indices: &Bound<'_, PyAny>) -> PyResult<()> {
        let idx = crate::convert::indices(indices, "pin indices")?;
        with_world!(mut self, w => w.particles_mut().pin(&idx).py_err(py))
    }

    /// Unpins particles: they get their mass back.
    fn unpin(&mut self, py: Python<'_>, indices: &Bound<'_, PyAny>) -> PyResult<()> {
        let idx = crate::convert::indices(indices, "unpin indices")?;
        with_world!(mut self, w => w.particles_mut().unpin(&idx).py_err(py))
    }

    /// Positions (m), a read-only (n, dim) copy (a write to it raises;
    /// assign `ps.positions = x` or call `set_positions(indices, rows)`).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_world!(self, w => read_only(to_rows(py, w.particles().positions(), w.particles().dim())?.into_any()))
    }

    #[setter(positions)]
    fn assign_positions(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let (d, n) = (self.dim(), self.len());
        with_world!(mut self, w => {
            let (x, _) = rows_as(value, "positions", d, Some(n))?;
            w.particles_mut().set_positions(&x).py_err(py)
        })
    }

    /// Velocities (m/s), a read-only (n, dim) copy (assign
    /// `ps.velocities = v` or call `set_velocities(indices, rows)`).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_world!(self, w => read_only(to_rows(py, w.particles().velocities(), w.particles().dim())?.into_any()))
    }

    #[setter(velocities)]
    fn assign_velocities(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let (d, n) = (self.dim(), self.len());
        with_world!(mut self, w => {
            let (v, _) = rows_as(value, "velocities", d, Some(n))?;
            w.particles_mut().set_velocities(&v).py_err(py)
        })
    }

    /// Masses (kg), a read-only (n,) copy (assign `ps.masses = m` or call
    /// `set_masses(indices, values)`).
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_world!(self, w => read_only(to_vec(py, w.particles().masses()).into_any()))
    }

    #[setter(masses)]
    fn assign_masses(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.len();
        with_world!(mut self, w => {
            let mut m = scalar_or_vec_as(value, "masses", n)?;
            if m.len() == 1 && n != 1 {
                m = vec![m[0]; n];
            }
            w.particles_mut().set_masses(&m).py_err(py)
        })
    }

    /// Which particles are pinned, a read-only (n,) bool array (`pin` and
    /// `unpin` change it).
    #[getter]
    fn pinned<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flags = with_world!(self, w => (0..w.particles().len()).map(|i| w.particles().is_pinned(i)).collect());
        read_only(PyArray1::from_vec(py, flags).into_any())
    }

    /// Replaces the positions (m) of the particles at `indices` (an int or
    /// (k,) ints) with `values` ((k, dim), or one (dim,) row for all of
    /// them); an index given twice takes its last row. Nothing changes when
    /// anything is invalid (`ParticleIndexError`, `InputError`).
    fn set_positions(
        &mut self,
        py: Python<'_>,
        indices: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let idx = crate::convert::indices(indices, "set_positions indices")?;
        let d = self.dim();
        with_world!(mut self, w => {
            let x = rows_at(values, "set_positions values", d, idx.len())?;
            w.particles_mut().set_positions_at(&idx, &x).py_err(py)
        })
    }

    /// Replaces the velocities (m/s) of the particles at `indices`, as
    /// `set_positions`; pinned particles keep zero.
    fn set_velocities(
        &mut self,
        py: Python<'_>,
        indices: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let idx = crate::convert::indices(indices, "set_velocities indices")?;
        let d = self.dim();
        with_world!(mut self, w => {
            let v = rows_at(values, "set_velocities values", d, idx.len())?;
            w.particles_mut().set_velocities_at(&idx, &v).py_err(py)
        })
    }

    /// Replaces the masses (kg, > 0) of the particles at `indices` with
    /// `values` ((k,), or one number for all of them).
    fn set_masses(
        &mut self,
        py: Python<'_>,
        indices: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let idx = crate::convert::indices(indices, "set_masses indices")?;
        with_world!(mut self, w => {
            let mut m = scalar_or_vec_as(values, "set_masses values", idx.len())?;
            if m.len() == 1 && idx.len() != 1 {
                m = vec![m[0]; idx.len()];
            }
            w.particles_mut().set_masses_at(&idx, &m).py_err(py)
        })
    }

    /// Simulation time (s).
    #[getter]
    fn time(&self) -> f64 {
        with_world!(self, w => w.particles().time().to_f64_lossy())
    }

    #[setter]
    fn set_time(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        if !t.is_finite() {
            return Err(raise(
                py,
                "InputError",
                format!("time must be finite, got {t}"),
            ));
        }
        with_world!(mut self, w => w.particles_mut().set_time(Real::lit(t)));
        Ok(())
    }

    /// The step size (s) rk45 tries first on its next step (None until it
    /// has taken one). Save it with the state to resume a run exactly.
    #[getter]
    fn rk45_step(&self) -> Option<f64> {
        with_world!(self, w => w.rk45_next_step().map(|h| h.to_f64_lossy()))
    }

    #[setter]
    fn set_rk45_step(&mut self, py: Python<'_>, h: Option<f64>) -> PyResult<()> {
        with_world!(mut self, w => w.set_rk45_next_step(h.map(Real::lit)).py_err(py))
    }

    /// Adds a force object (Gravity, Drag, Springs, ForceField, Attractor,
    /// Vortex, or a callable fn(positions, velocities, t) -> forces).
    /// Returns its index.
    fn add_force(&mut self, py: Python<'_>, force: &Bound<'_, PyAny>) -> PyResult<usize> {
        let d = self.dim();
        let snap = self.snapshot_for(py, force)?;
        let (index, callback) = with_world!(mut self, w => {
            let built = build_force(py, force, d)?;
            (w.add_force(built.force).py_err(py)?, built.callback)
        });
        self.kinds.push(callback);
        self.recount();
        self.recipe.forces.push((force.clone().unbind(), snap));
        Ok(index)
    }

    /// Replaces the force at `index` with another (any force object), for
    /// parameters changed while the simulation runs.
    fn set_force(
        &mut self,
        py: Python<'_>,
        index: AnyInt,
        force: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let index = list_index(index, "set_force index", self.kinds.len())?;
        let d = self.dim();
        let snap = self.snapshot_for(py, force)?;
        let callback = with_world!(mut self, w => {
            let built = build_force(py, force, d)?;
            w.set_force(index, built.force).py_err(py)?;
            built.callback
        });
        self.kinds[index] = callback;
        self.recount();
        self.recipe.forces[index] = (force.clone().unbind(), snap);
        Ok(())
    }

    /// Removes the force at `index`; the forces after it move down one.
    fn remove_force(&mut self, py: Python<'_>, index: AnyInt) -> PyResult<()> {
        let index = list_index(index, "remove_force index", self.kinds.len())?;
        with_world!(mut self, w => w.remove_force(index).py_err(py).map(drop))?;
        self.kinds.remove(index);
        self.recipe.forces.remove(index);
        self.recount();
        Ok(())
    }

    /// Number of force objects.
    #[getter]
    fn n_forces(&self) -> usize {
        self.kinds.len()
    }

    /// Replaces the collider at `index` with another.
    fn set_collider(
        &mut self,
        py: Python<'_>,
        index: AnyInt,
        collider: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let n = with_world!(self, w => w.colliders().len());
        let index = list_index(index, "set_collider index", n)?;
        let d = self.dim();
        with_world!(mut self, w => {
            let c = build_collider(py, collider, d)?;
            w.set_collider(index, c).py_err(py)
        })?;
        self.recipe.colliders[index] = collider.clone().unbind();
        Ok(())
    }

    /// The collider objects given to the system (`add_collider`, as
    /// replaced by `set_collider`), in the order they act: a new list of
    /// the same objects (what `motes.view(ps)` draws).
    #[getter]
    fn colliders<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyList>> {
        pyo3::types::PyList::new(py, self.recipe.colliders.iter().map(|c| c.clone_ref(py)))
    }

    /// Adds a collider (Plane). Returns its index.
    fn add_collider(&mut self, py: Python<'_>, collider: &Bound<'_, PyAny>) -> PyResult<usize> {
        let d = self.dim();
        let index = with_world!(mut self, w => {
            let c = build_collider(py, collider, d)?;
            w.add_collider(c).py_err(py)
        })?;
        self.recipe.colliders.push(collider.clone().unbind());
        Ok(index)
    }

    /// Where each collider is at time `time` (s; default: the system's
    /// time), as the engine's contacts place it: three new float64 arrays,
    /// one row a collider in the order they were added. `origins` (k, 3):
    /// the point its motion places and turns the shape about, as the shape
    /// is given (m); `positions` (k, 3): where that point is (m);
    /// `rotations` (k, 4): the rotation from the shape as given, a unit
    /// quaternion (w, x, y, z). The shape's point y is at
    /// `position + R (y − origin)`; a collider at rest has `position =
    /// origin` and rotation (1, 0, 0, 0).
    #[pyo3(signature = (time=None))]
    #[allow(clippy::type_complexity)]
    fn collider_poses<'py>(
        &self,
        py: Python<'py>,
        time: Option<f64>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let t = time.unwrap_or_else(|| self.time());
        if !t.is_finite() {
            return Err(raise(
                py,
                "InputError",
                format!("collider_poses time must be finite, got {t}"),
            ));
        }
        let placements: Vec<motes_core::Placement> =
            with_world!(self, w => w.colliders().iter().map(|c| c.placement(t)).collect());
        let k = placements.len();
        let rows = |f: &dyn Fn(&motes_core::Placement) -> Vec<f64>, width: usize| {
            let flat: Vec<f64> = placements.iter().flat_map(f).collect();
            numpy::PyArrayMethods::reshape(&PyArray1::from_vec(py, flat), [k, width])
                .map(|a| a.into_any())
        };
        Ok((
            rows(&|p| p.origin.to_vec(), 3)?,
            rows(&|p| p.position.to_vec(), 3)?,
            rows(&|p| p.rotation.to_vec(), 4)?,
        ))
    }

    /// Advances by `steps` steps of `dt` (s) with the named integrator;
    /// rk45 covers each `dt` with the steps its tolerances need. The
    /// default follows motes' one rule: a call given a step `dt` uses the
    /// system's fixed-step default (a particle system: symplectic_euler, as
    /// scenes; first-order systems: rk4), a call given a duration rk45.
    #[pyo3(
        signature = (dt, integrator="symplectic_euler", steps=AnyInt::Fits(1), *, rtol=None, atol=None),
        text_signature = "($self, dt, integrator='symplectic_euler', steps=1, *, rtol=None, atol=None)"
    )]
    fn step(
        &mut self,
        py: Python<'_>,
        dt: f64,
        integrator: &str,
        steps: AnyInt,
        rtol: Option<f64>,
        atol: Option<f64>,
    ) -> PyResult<()> {
        let kind = kind(py, integrator)?;
        let steps = step_count(steps)?;
        let work = (self.len() as u64).saturating_mul(steps);
        let keep = self.has_callbacks;
        let dropped = self.dropped();
        let result = with_world!(mut self, w => {
            set_tolerances(py, w, rtol, atol)?;
            run(py, w, keep, work, |w| w.step(Real::lit(dt), kind, steps))
        });
        self.warn_dropped(py, dropped)?;
        result
    }

    /// Advances by `duration` (s); rk45 (the default of every call given
    /// a duration) picks its own steps, fixed-step integrators need `dt`.
    /// Returns the step counts.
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
        let keep = self.has_callbacks;
        let dropped = self.dropped();
        let result = with_world!(mut self, w => {
            set_tolerances(py, w, rtol, atol)?;
            run(py, w, keep, u64::MAX, |w| w.advance(Real::lit(duration), kind, dt.map(Real::lit)))
                .map(PyStats::from)
        });
        self.warn_dropped(py, dropped)?;
        result
    }

    /// Advances `duration` (s) frame by frame, `fps` frames per second,
    /// calling `callback(system, frame)` at each frame (frame 0, the state
    /// now, first; `frame` has `index`, `time` and `steps`), so that the
    /// callback can record, plot or steer; returns what it returned, one
    /// item per frame. Each frame is one `advance` call, the steps a bake
    /// takes: rk45 by default (within `rtol`, `atol`), or a fixed-step
    /// integrator with steps of at most `dt` (s). See `frames` for a loop.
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

    /// Sum of all forces (N) at the current state, a new (n, dim) array.
    fn compute_forces<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (keep, n) = (self.has_callbacks, self.len() as u64);
        with_world!(mut self, w => {
            let f = run(py, w, keep, n, |w| w.compute_forces().map(|f| f.to_vec()))?;
            Ok(to_rows(py, &f, w.particles().dim())?.into_any())
        })
    }

    /// Kinetic energy Σ ½ m |v|² (J).
    fn kinetic_energy(&self) -> f64 {
        with_world!(self, w => w.kinetic_energy().to_f64_lossy())
    }

    /// Potential energy (J) of the forces that have one: gravity, springs,
    /// attractors, n-body gravity, the mouse spring. The others (drag,
    /// wind, vortices, turbulence, buoyancy, callbacks: see
    /// `forces_without_potential`) have none and add nothing; with
    /// `strict=True` any of them raises `InputError` naming them, since the
    /// energy is then not defined as a function of the state alone.
    #[pyo3(signature = (*, strict=false))]
    fn potential_energy(&mut self, py: Python<'_>, strict: bool) -> PyResult<f64> {
        if strict {
            let without = self.forces_without_potential();
            if !without.is_empty() {
                return Err(raise(
                    py,
                    "InputError",
                    format!(
                        "potential energy is not defined: {} {} no potential (a force that depends \
                         on velocity or time, or a field with a curl such as a vortex, whose work \
                         around a closed path is not zero)",
                        without.join(", "),
                        if without.len() == 1 { "has" } else { "have" }
                    ),
                ));
            }
        }
        with_world!(mut self, w => w.potential_energy().map(|e| e.to_f64_lossy()).py_err(py))
    }

    /// The forces without a potential, as `"Name (force i)"`: their work is
    /// not in `potential_energy()`, so `energy()` is not conserved while
    /// they act (drag takes energy away; a vortex adds or takes it).
    #[getter]
    fn forces_without_potential(&self) -> Vec<String> {
        with_world!(self, w => w
            .forces_without_potential()
            .into_iter()
            .map(|(i, name)| format!("{name} (force {i})"))
            .collect())
    }

    /// Kinetic plus potential energy (J), `potential_energy(strict=strict)`.
    #[pyo3(signature = (*, strict=false))]
    fn energy(&mut self, py: Python<'_>, strict: bool) -> PyResult<f64> {
        Ok(self.kinetic_energy() + self.potential_energy(py, strict)?)
    }

    /// Total momentum Σ m v (kg·m/s), a new (dim,) array.
    fn momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        with_world!(self, w => to_vec(py, &w.momentum()).into_any())
    }

    fn __repr__(&self) -> String {
        let (forces, colliders) = with_world!(self, w => (w.forces().len(), w.colliders().len()));
        let dtype = match self.world {
            AnyWorld::F64(_) => "",
            AnyWorld::F32(_) => ", dtype=float32",
        };
        format!(
            "ParticleSystem(dim={}{dtype}, n={}, forces={forces}, colliders={colliders}, time={})",
            self.dim(),
            self.len(),
            self.time()
        )
    }
}

/// Replaces the values of attribute `name` of a world of float type `T`
/// (of the particles at `indices` only, if given).
fn set_attribute<T: Float>(
    py: Python<'_>,
    w: &mut World<T>,
    name: &str,
    values: &Bound<'_, PyAny>,
    indices: Option<&[i64]>,
) -> PyResult<()> {
    let len = w.particles().len();
    let names: Vec<String> = w.particles().attribute_names().map(str::to_owned).collect();
    let Some(width) = w.particles().attribute_width(name) else {
        return Err(no_attribute(py, name, names.iter().map(String::as_str)));
    };
    if let Some(&bad) = indices
        .unwrap_or_default()
        .iter()
        .find(|&&i| !(0..len as i64).contains(&i))
    {
        return Err(to_py(
            py,
            MotesError::IndexOutOfRange {
                what: "set_attribute".into(),
                index: bad,
                len,
            },
        ));
    }
    // the rows the values are for: the indices', else every particle's
    let n = indices.map_or(len, <[i64]>::len);
    let what = format!("attribute {name:?}");
    let (data, shape) = crate::convert::floats_as::<T>(values, &what)?;
    let v: Vec<T> = match (width, &shape[..]) {
        (_, []) => vec![data[0]; n * width],
        (1, [k]) if *k == n => data,
        (w, [k]) if *k == w => (0..n).flat_map(|_| data.iter().copied()).collect(),
        (w, [k, j]) if *k == n && *j == w => data,
        _ => {
            let expected = if width == 1 {
                format!("({n},) or a scalar")
            } else {
                format!("({n}, {width}), ({width},) or a scalar")
            };
            return Err(crate::convert::input_error(format!(
                "{what} must have shape {expected}, got {}",
                crate::convert::shape_str(&shape)
            )));
        }
    };
    let v = match indices {
        None => v,
        Some(idx) => {
            let mut all = w.particles().attribute(name).unwrap_or_default().to_vec();
            for (&i, row) in idx.iter().zip(v.chunks_exact(width)) {
                let i = i as usize;
                all[i * width..(i + 1) * width].copy_from_slice(row);
            }
            all
        }
    };
    let inf_ok = name == motes_core::LIFETIME || name == motes_core::HITS;
    let never_hit = name == motes_core::HIT_TIME;
    // lifetime and hits may be +inf (immortal, killed), never -inf (the
    // engine's mark of the dead awaiting removal); hit_time -inf (never
    // hit), never +inf
    if let Some(i) = v.iter().position(|x| {
        x.is_nan()
            || (!inf_ok && !never_hit && !x.is_finite())
            || (inf_ok && *x == T::neg_infinity())
            || (never_hit && *x == T::infinity())
    }) {
        return Err(raise(
            py,
            "InputError",
            format!("attribute {name:?}[{}] is not finite", i / width),
        ));
    }
    match w.particles_mut().attribute_mut(name) {
        Some(a) => {
            a.copy_from_slice(&v);
            Ok(())
        }
        None => Err(no_attribute(py, name, names.iter().map(String::as_str))),
    }
}

/// The error for an attribute that does not exist, listing those that do.
fn no_attribute<'a>(py: Python<'_>, name: &str, names: impl Iterator<Item = &'a str>) -> PyErr {
    let names: Vec<&str> = names.collect();
    let have = if names.is_empty() {
        "none (add_attribute makes one)".to_owned()
    } else {
        names.join(", ")
    };
    raise(
        py,
        "InputError",
        format!("no attribute {name:?}; the attributes are: {have}"),
    )
}

/// A checkpoint in the float type of its system.
#[derive(Clone)]
enum AnyState {
    F64(State<f64>),
    F32(State<f32>),
}

/// Runs `$body` with `$s` bound to the state, whatever its float type.
macro_rules! with_state {
    ($self:expr, $s:ident => $body:expr) => {
        match &$self.state {
            AnyState::F64($s) => $body,
            AnyState::F32($s) => $body,
        }
    };
}

/// A complete checkpoint of a `ParticleSystem`'s evolving state, from
/// `ParticleSystem.state()`; `ParticleSystem.set_state(state)` restores it.
#[pyclass(name = "State", module = "motes", frozen)]
pub struct PyState {
    state: AnyState,
}

/// Builds the particle store of a checkpoint from its arrays.
#[allow(clippy::too_many_arguments)]
fn state_from<T: Float>(
    py: Python<'_>,
    positions: &Bound<'_, PyAny>,
    velocities: &Bound<'_, PyAny>,
    masses: &Bound<'_, PyAny>,
    pinned: Option<&Bound<'_, PyAny>>,
    ids: Option<Vec<u64>>,
    next_id: Option<u64>,
    time: f64,
    rk45_step: Option<f64>,
    attributes: Option<&Bound<'_, PyDict>>,
    carry: Option<&Bound<'_, PyAny>>,
) -> PyResult<State<T>> {
    let shape: Vec<usize> = positions.getattr("shape")?.extract().unwrap_or_default();
    let dim = match shape.as_slice() {
        [_, d] => *d,
        _ => {
            return Err(raise(
                py,
                "InputError",
                "State positions must have shape (n, dim)",
            ));
        }
    };
    let mut p = ParticleSystem::<T>::new(dim).py_err(py)?;
    let (x, n) = rows_as::<T>(positions, "positions", dim, None)?;
    let (v, _) = rows_as::<T>(velocities, "velocities", dim, Some(n))?;
    let m = scalar_or_vec_as::<T>(masses, "masses", n)?;
    let masses = if m.len() == n {
        Masses::PerParticle(&m)
    } else {
        Masses::Uniform(m[0])
    };
    p.add_particles(&x, Some(&v), masses).py_err(py)?;
    if let Some(pinned) = pinned {
        let flags: Vec<bool> = crate::convert::numpy(py)?
            .call_method1("asarray", (pinned, "bool"))?
            .call_method0("ravel")?
            .call_method0("tolist")?
            .extract()?;
        if flags.len() != n {
            return Err(raise(
                py,
                "InputError",
                format!(
                    "State pinned must have shape ({n},), got ({},)",
                    flags.len()
                ),
            ));
        }
        let idx: Vec<i64> = (0..n as i64).filter(|&i| flags[i as usize]).collect();
        p.pin(&idx).py_err(py)?;
        // pinned particles rest; the given velocities of the others stay
    }
    if let Some(ids) = ids {
        let ids: Vec<ParticleId> = ids.into_iter().map(ParticleId).collect();
        let next = next_id.unwrap_or_else(|| ids.last().map_or(0, |i| i.0 + 1));
        p.set_ids(&ids, ParticleId(next)).py_err(py)?;
    }
    if !time.is_finite() {
        return Err(raise(
            py,
            "InputError",
            format!("State time must be finite, got {time}"),
        ));
    }
    p.set_time(T::lit(time));
    if let Some(attrs) = attributes {
        let mut columns = Vec::new();
        for (k, v) in attrs.iter() {
            let name: String = k.extract().map_err(|_| {
                crate::convert::type_error("State attributes: names must be strings")
            })?;
            let what = format!("State attribute {name:?}");
            let (data, shape) = crate::convert::floats_as::<T>(&v, &what)?;
            let width = match shape[..] {
                [k] if k == n => 1,
                [k, w] if k == n && w >= 1 => w,
                _ => {
                    return Err(crate::convert::input_error(format!(
                        "{what} must have shape ({n},) or ({n}, width), got {}",
                        crate::convert::shape_str(&shape)
                    )));
                }
            };
            columns.push((name, width, data));
        }
        p.set_attributes(columns).py_err(py)?;
    }
    let emitters = match carry {
        None => Vec::new(),
        Some(c) => {
            let (data, shape) = crate::convert::floats(c, "State carry")?;
            let ok = matches!(shape[..], [k] if k % 2 == 0)
                && data
                    .iter()
                    .all(|&x| x >= 0.0 && x.fract() == 0.0 && x < 2f64.powi(53));
            if !ok {
                return Err(crate::convert::input_error(format!(
                    "State carry must be a 1-D array of whole numbers >= 0, two per emitter (rate births, bursts made), got shape {}",
                    crate::convert::shape_str(&shape)
                )));
            }
            data.chunks_exact(2)
                .map(|p| Progress {
                    born: p[0] as u64,
                    bursts: p[1] as u64,
                })
                .collect()
        }
    };
    Ok(State {
        particles: p,
        rk45_next_step: rk45_step.map(T::lit),
        emitters,
    })
}

/// Particle ids for a `State`: whole numbers from 0 to 2^63 - 1; a negative
/// or huge one is an `InputError` naming it, never an `OverflowError`.
fn state_ids(obj: &Bound<'_, PyAny>) -> PyResult<Vec<u64>> {
    if let Ok(ids) = obj.extract::<Vec<u64>>()
        && ids.iter().all(|&i| i <= i64::MAX as u64)
    {
        return Ok(ids);
    }
    let each: Vec<AnyInt> = obj.extract().map_err(|_| {
        crate::convert::type_error(format!(
            "State ids must be a sequence of integers, got {}",
            crate::convert::type_name(obj)
        ))
    })?;
    each.into_iter()
        .enumerate()
        .map(|(k, i)| {
            i.within(&format!("State ids[{k}]"), 0, i64::MAX)
                .map(|i| i as u64)
        })
        .collect()
}

#[pymethods]
impl PyState {
    /// A checkpoint from its arrays (what `state()` holds, e.g. read back
    /// from a bake): positions (m, (n, dim)), velocities (m/s), masses (kg,
    /// scalar or (n,)), which are pinned, ids (ascending; default 0..n), the
    /// id the next particle gets, the time (s) and rk45's next step (s).
    /// `attributes` (name -> (n,) or (n, width) array) replaces the
    /// particles' attributes; `carry` (float64, two whole numbers per
    /// emitter: rate births and bursts made) is the emitters' progress
    /// (None: every birth due before `time` counts as made).
    #[staticmethod]
    #[pyo3(signature = (positions, velocities, masses, *, pinned=None, ids=None, next_id=None, time=0.0, rk45_step=None, dtype="float64", attributes=None, carry=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        py: Python<'_>,
        positions: &Bound<'_, PyAny>,
        velocities: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        pinned: Option<&Bound<'_, PyAny>>,
        ids: Option<&Bound<'_, PyAny>>,
        next_id: Option<AnyInt>,
        time: f64,
        rk45_step: Option<f64>,
        dtype: &str,
        attributes: Option<&Bound<'_, PyDict>>,
        carry: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let ids = ids.map(state_ids).transpose()?;
        let next_id = next_id
            .map(|i| i.within("State next_id", 0, i64::MAX))
            .transpose()?
            .map(|i| i as u64);
        let state = match dtype {
            "float64" => AnyState::F64(state_from(
                py, positions, velocities, masses, pinned, ids, next_id, time, rk45_step,
                attributes, carry,
            )?),
            "float32" => AnyState::F32(state_from(
                py, positions, velocities, masses, pinned, ids, next_id, time, rk45_step,
                attributes, carry,
            )?),
            other => {
                return Err(raise(
                    py,
                    "InputError",
                    format!("dtype must be float32 or float64, got {other}"),
                ));
            }
        };
        Ok(Self { state })
    }

    /// Number of particles.
    #[getter]
    fn n(&self) -> usize {
        with_state!(self, s => s.particles.len())
    }

    fn __len__(&self) -> usize {
        self.n()
    }

    /// Positions (m), a read-only (n, dim) array.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_state!(self, s => read_only(to_rows(py, s.particles.positions(), s.particles.dim())?.into_any()))
    }

    /// Velocities (m/s), a read-only (n, dim) array.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_state!(self, s => read_only(to_rows(py, s.particles.velocities(), s.particles.dim())?.into_any()))
    }

    /// Masses (kg), a read-only (n,) array.
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        with_state!(self, s => read_only(to_vec(py, s.particles.masses()).into_any()))
    }

    /// Which particles are pinned, a read-only (n,) bool array.
    #[getter]
    fn pinned<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flags = with_state!(self, s => (0..s.particles.len()).map(|i| s.particles.is_pinned(i)).collect());
        read_only(PyArray1::from_vec(py, flags).into_any())
    }

    /// The particles' ids, a read-only (n,) uint64 array.
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let ids = with_state!(self, s => s.particles.ids().iter().map(|i| i.0).collect());
        read_only(PyArray1::from_vec(py, ids).into_any())
    }

    /// The id the next particle added gets.
    #[getter]
    fn next_id(&self) -> u64 {
        with_state!(self, s => s.particles.next_id().0)
    }

    /// Simulation time (s).
    #[getter]
    fn time(&self) -> f64 {
        with_state!(self, s => s.particles.time().to_f64_lossy())
    }

    /// The step size (s) rk45 tries first on its next step, if known.
    #[getter]
    fn rk45_step(&self) -> Option<f64> {
        with_state!(self, s => s.rk45_next_step.map(|h| h.to_f64_lossy()))
    }

    /// The attributes, a new dict name -> array ((n,) or (n, width)).
    #[getter]
    fn attributes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        with_state!(self, s => attribute_dict(py, &s.particles))
    }

    /// The emitters' progress: a float64 array of two whole numbers per
    /// emitter (rate births made, bursts made), or None without emitters.
    #[getter]
    fn carry<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        with_state!(self, s => (!s.emitters.is_empty()).then(|| {
            let flat: Vec<f64> = s.emitters.iter().flat_map(|p| [p.born as f64, p.bursts as f64]).collect();
            PyArray1::from_vec(py, flat)
        }))
    }

    fn __repr__(&self) -> String {
        let (n, t) = with_state!(self, s => (s.particles.len(), s.particles.time().to_f64_lossy()));
        format!("State(n={n}, time={t})")
    }

    /// Pickles as the arguments of `State.from_arrays`, which give it back
    /// bit for bit.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = PyDict::new(py);
        d.set_item("positions", self.positions(py)?)?;
        d.set_item("velocities", self.velocities(py)?)?;
        d.set_item("masses", self.masses(py)?)?;
        d.set_item("pinned", self.pinned(py)?)?;
        let ids: Vec<u64> = with_state!(self, s => s.particles.ids().iter().map(|i| i.0).collect());
        d.set_item("ids", ids)?;
        d.set_item("next_id", self.next_id())?;
        d.set_item("time", self.time())?;
        d.set_item("rk45_step", self.rk45_step())?;
        let dtype = match self.state {
            AnyState::F64(_) => f64::DTYPE,
            AnyState::F32(_) => f32::DTYPE,
        };
        d.set_item("dtype", dtype)?;
        d.set_item("attributes", self.attributes(py)?)?;
        d.set_item("carry", self.carry(py))?;
        let rebuild = py.import("motes._pickling")?.getattr("rebuild_state")?;
        (rebuild, (d,)).into_pyobject(py).map(Bound::into_any)
    }

    /// A State never changes: a copy is itself.
    fn __copy__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    fn __deepcopy__(slf: Py<Self>, _memo: &Bound<'_, PyAny>) -> Py<Self> {
        slf
    }
}

/// An attribute's values as Python sees them: a scalar or a 1-D array.
fn attribute_values(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let (data, shape) = crate::convert::floats(obj, what)?;
    match shape[..] {
        [] | [_] if !data.is_empty() => Ok(data),
        _ => Err(crate::convert::input_error(format!(
            "{what} must be a number or a 1-D sequence of numbers, got shape {}",
            crate::convert::shape_str(&shape)
        ))),
    }
}

/// Attribute `name` of `p` as a new (n,) or (n, width) array.
fn attribute_array<'py, T: Float>(
    py: Python<'py>,
    p: &ParticleSystem<T>,
    name: &str,
) -> PyResult<Bound<'py, PyAny>> {
    match (p.attribute(name), p.attribute_width(name)) {
        (Some(a), Some(1)) => read_only(to_vec(py, a).into_any()),
        (Some(a), Some(w)) => read_only(to_rows(py, a, w)?.into_any()),
        _ => Err(no_attribute(py, name, p.attribute_names())),
    }
}

/// Every attribute of `p`, name -> a new array.
fn attribute_dict<'py, T: Float>(
    py: Python<'py>,
    p: &ParticleSystem<T>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for name in p.attribute_names() {
        d.set_item(name, attribute_array(py, p, name)?)?;
    }
    Ok(d)
}

/// The engine's emitter for a `motes.Emitter`.
fn build_emitter(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    dim: usize,
) -> PyResult<motes_core::Emitter> {
    use motes_core::kinds::EMITTERS;
    if let Ok(k) = obj.cast::<crate::kinds::PyKind>() {
        let params = &k.get().params;
        if let Some(kind) = EMITTERS
            .iter()
            .find(|e| std::ptr::eq(e.spec, params.spec()))
        {
            return (kind.make)(params, dim).py_err(py);
        }
    }
    Err(crate::convert::type_error(format!(
        "add_emitter takes an Emitter, got {}",
        crate::convert::type_name(obj)
    )))
}

/// The engine's kill rule for a `motes.Kill`.
fn build_kill(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    dim: usize,
) -> PyResult<motes_core::KillRule> {
    use motes_core::kinds::KILLS;
    if let Ok(k) = obj.cast::<crate::kinds::PyKind>() {
        let params = &k.get().params;
        if let Some(kind) = KILLS.iter().find(|e| std::ptr::eq(e.spec, params.spec())) {
            return (kind.make)(params, dim).py_err(py);
        }
    }
    Err(crate::convert::type_error(format!(
        "add_kill_rule takes a Kill, got {}",
        crate::convert::type_name(obj)
    )))
}

/// `ParticleSystem.attributes`: the attributes as a mapping, name -> a new
/// array; setting an item writes the attribute (it must exist).
#[pyclass(name = "Attributes", module = "motes")]
pub struct PyAttributes {
    system: Py<PyParticleSystem>,
}

#[pymethods]
impl PyAttributes {
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let s = self.system.bind(py).try_borrow()?;
        with_world!(s, w => match w.particles().attribute(name) {
            Some(_) => attribute_array(py, w.particles(), name),
            None => Err(pyo3::exceptions::PyKeyError::new_err(name.to_owned())),
        })
    }

    fn __setitem__(&self, py: Python<'_>, name: &str, values: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut s = self.system.bind(py).try_borrow_mut()?;
        with_world!(mut s, w => set_attribute(py, w, name, values, None))
    }

    fn __contains__(&self, py: Python<'_>, name: &str) -> PyResult<bool> {
        let s = self.system.bind(py).try_borrow()?;
        Ok(with_world!(s, w => w.particles().attribute(name).is_some()))
    }

    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.keys(py)?.len())
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.keys(py)?
            .into_pyobject(py)?
            .into_any()
            .try_iter()
            .map(Bound::into_any)
    }

    /// The names, in the order the attributes were added.
    fn keys(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let s = self.system.bind(py).try_borrow()?;
        Ok(with_world!(s, w => w.particles().attribute_names().map(str::to_owned).collect()))
    }

    /// (name, values) pairs.
    fn items<'py>(&self, py: Python<'py>) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
        self.keys(py)?
            .into_iter()
            .map(|k| {
                let v = self.__getitem__(py, &k)?;
                Ok((k, v))
            })
            .collect()
    }

    /// The arrays.
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        Ok(self.items(py)?.into_iter().map(|(_, v)| v).collect())
    }

    /// The values of `name`, or `default`.
    #[pyo3(signature = (name, default=None))]
    fn get<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        default: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if self.__contains__(py, name)? {
            self.__getitem__(py, name)
        } else {
            Ok(default.unwrap_or_else(|| py.None().into_bound(py)))
        }
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!("Attributes({})", self.keys(py)?.join(", ")))
    }
}

/// A scalar attribute of `p` as a new (n,) array, or `fill` everywhere.
fn column_or<'py, T: Float>(
    py: Python<'py>,
    p: &ParticleSystem<T>,
    name: &str,
    fill: f64,
) -> Bound<'py, PyAny> {
    match p.attribute(name) {
        Some(a) => to_vec(py, a).into_any(),
        None => to_vec(py, &vec![T::lit(fill); p.len()]).into_any(),
    }
}

/// How `run` and `frames` step: the integrator's name, its step (s) and
/// rk45's tolerances, as given.
pub(crate) struct RunnerSteps<'a> {
    pub integrator: &'a str,
    pub dt: Option<f64>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
}

/// `motes.runner.run` or `motes.runner.frames` (`which`) on `system` (a
/// `ParticleSystem` or a `FlowSystem`): the frame loop is written once,
/// in Python.
pub(crate) fn through_runner<'py>(
    system: &Bound<'py, PyAny>,
    which: &str,
    duration: f64,
    fps: f64,
    callback: Option<&Bound<'py, PyAny>>,
    steps: RunnerSteps<'_>,
) -> PyResult<Bound<'py, PyAny>> {
    let py = system.py();
    let kwargs = PyDict::new(py);
    if which == "run" {
        kwargs.set_item("callback", callback)?;
    }
    kwargs.set_item("integrator", steps.integrator)?;
    kwargs.set_item("dt", steps.dt)?;
    kwargs.set_item("rtol", steps.rtol)?;
    kwargs.set_item("atol", steps.atol)?;
    py.import("motes.runner")?
        .getattr(which)?
        .call((system, duration, fps), Some(&kwargs))
}
