//! Python classes for the force objects and the plane collider. Each holds
//! the engine's own object, built (and so validated) when the Python object
//! is made; `ParticleSystem.add_force` hands a copy to the engine.

use motes_core::{
    Attractor, Collider, DampedSprings, Drag, Force, Gravity, MotesError, MouseSpring,
    NBodyGravity, NBodyMethod, ParticleView, PlaneCollider, Scratch, Vortex,
};
use numpy::PyArrayMethods;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::convert::{Float, floats_as, scalar_or_vec, shape_str, to_rows, type_name, vector};
use crate::errors::IntoPy;

/// Uniform gravity `f = m g` (g in m/s²; default 9.80665 m/s² along −y).
#[pyclass(name = "Gravity", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyGravity {
    /// `None` until added: then standard gravity of the system's dimension.
    pub inner: Option<Gravity<f64>>,
}

#[pymethods]
impl PyGravity {
    #[new]
    #[pyo3(signature = (g=None))]
    fn new(py: Python<'_>, g: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let inner = match g {
            None => None,
            Some(g) => Some(Gravity::new(&vector(g, "Gravity g")?).py_err(py)?),
        };
        Ok(Self { inner })
    }

    /// Acceleration of gravity (m/s²), or None for standard gravity along −y.
    #[getter]
    fn g(&self) -> Option<Vec<f64>> {
        self.inner.as_ref().map(|g| g.g.clone())
    }

    fn __repr__(&self) -> String {
        match &self.inner {
            None => "Gravity()".into(),
            Some(g) => format!("Gravity(g={:?})", g.g),
        }
    }
}

/// Viscous drag `f = −k v` (k in kg/s).
#[pyclass(name = "Drag", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyDrag {
    pub inner: Drag<f64>,
}

#[pymethods]
impl PyDrag {
    #[new]
    #[pyo3(signature = (k=0.1))]
    fn new(py: Python<'_>, k: f64) -> PyResult<Self> {
        Ok(Self {
            inner: Drag::new(k).py_err(py)?,
        })
    }

    /// Drag coefficient (kg/s).
    #[getter]
    fn k(&self) -> f64 {
        self.inner.k
    }

    fn __repr__(&self) -> String {
        format!("Drag(k={})", self.inner.k)
    }
}

/// The mouse spring: `f = −k_s (x − p) − k_d v` on one particle, toward a
/// point p (m) the user drags.
#[pyclass(name = "MouseSpring", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyMouseSpring {
    pub inner: MouseSpring<f64>,
}

#[pymethods]
impl PyMouseSpring {
    #[new]
    #[pyo3(signature = (particle, point, stiffness=10.0, damping=0.1))]
    fn new(
        py: Python<'_>,
        particle: usize,
        point: &Bound<'_, PyAny>,
        stiffness: f64,
        damping: f64,
    ) -> PyResult<Self> {
        let p = vector(point, "MouseSpring point")?;
        Ok(Self {
            inner: MouseSpring::new(particle, &p, stiffness, damping).py_err(py)?,
        })
    }

    /// The particle pulled.
    #[getter]
    fn particle(&self) -> usize {
        self.inner.particle
    }

    /// The point it is pulled toward (m).
    #[getter]
    fn point(&self) -> Vec<f64> {
        self.inner.point.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "MouseSpring(particle={}, point={:?}, stiffness={}, damping={})",
            self.inner.particle, self.inner.point, self.inner.stiffness, self.inner.damping
        )
    }
}

/// Damped springs between particle pairs (Witkin's formula).
#[pyclass(name = "Springs", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PySprings {
    pub inner: DampedSprings<f64>,
}

#[pymethods]
impl PySprings {
    #[new]
    #[pyo3(signature = (pairs, stiffness=None, damping=None, rest_lengths=None))]
    fn new(
        py: Python<'_>,
        pairs: &Bound<'_, PyAny>,
        stiffness: Option<&Bound<'_, PyAny>>,
        damping: Option<&Bound<'_, PyAny>>,
        rest_lengths: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let pairs = crate::convert::pairs(pairs, "Springs pairs")?;
        let m = pairs.len();
        // defaults: 100 N/m, undamped
        let ks = match stiffness {
            Some(s) => scalar_or_vec(s, "Springs stiffness", m)?,
            None => vec![100.0],
        };
        let kd = match damping {
            Some(d) => scalar_or_vec(d, "Springs damping", m)?,
            None => vec![0.0],
        };
        let rest = rest_lengths
            .map(|r| scalar_or_vec(r, "Springs rest_lengths", m))
            .transpose()?;
        Ok(Self {
            inner: DampedSprings::new(&pairs, &ks, &kd, rest.as_deref()).py_err(py)?,
        })
    }

    /// Number of springs.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The particle pairs, shape (m, 2).
    #[getter]
    fn pairs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<i64> = self.inner.pairs().iter().flatten().copied().collect();
        Ok(numpy::PyArray1::from_vec(py, flat)
            .reshape([self.inner.len(), 2])?
            .into_any())
    }

    /// Stiffness per spring (N/m).
    #[getter]
    fn stiffness<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        crate::convert::to_vec(py, self.inner.stiffness())
    }

    /// Damping per spring (N·s/m).
    #[getter]
    fn damping<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        crate::convert::to_vec(py, self.inner.damping())
    }

    /// Rest lengths (m), or None until the springs are added to a system.
    #[getter]
    fn rest_lengths<'py>(&self, py: Python<'py>) -> Option<Bound<'py, numpy::PyArray1<f64>>> {
        self.inner
            .rest_lengths()
            .map(|r| crate::convert::to_vec(py, r))
    }

    fn __repr__(&self) -> String {
        format!("Springs(<{} springs>)", self.inner.len())
    }
}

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
            return Err(PyTypeError::new_err(format!(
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

/// Turns a Python force object (or a bare callable) into the engine's,
/// converted to `T`.
pub fn build_force<T: Float>(
    py: Python<'_>,
    force: &Bound<'_, PyAny>,
    dim: usize,
) -> PyResult<Built<T>> {
    let plain = |force: Box<dyn Force<T>>| Built {
        force,
        callback: false,
    };
    Ok(if let Ok(g) = force.extract::<PyGravity>() {
        plain(Box::new(match g.inner {
            Some(g) => g.cast::<T>().py_err(py)?,
            None => Gravity::<T>::earth(dim).py_err(py)?,
        }))
    } else if let Ok(d) = force.extract::<PyDrag>() {
        plain(Box::new(d.inner.cast::<T>().py_err(py)?))
    } else if let Ok(s) = force.extract::<PySprings>() {
        plain(Box::new(s.inner.cast::<T>().py_err(py)?))
    } else if let Ok(a) = force.extract::<PyAttractor>() {
        plain(Box::new(a.inner.cast::<T>().py_err(py)?))
    } else if let Ok(v) = force.extract::<PyVortex>() {
        plain(Box::new(v.inner.cast::<T>().py_err(py)?))
    } else if let Ok(nb) = force.extract::<PyNBodyGravity>() {
        plain(Box::new(nb.inner.cast::<T>().py_err(py)?))
    } else if let Ok(m) = force.extract::<PyMouseSpring>() {
        plain(Box::new(m.inner.cast::<T>().py_err(py)?))
    } else if let Ok(f) = force.cast::<PyForceField>() {
        let f = f.get();
        Built {
            callback: true,
            ..plain(Box::new(CallableForce {
                func: f.func.clone_ref(py),
                name: f.name.clone(),
            }))
        }
    } else if force.is_callable() {
        Built {
            callback: true,
            ..plain(Box::new(CallableForce {
                func: force.clone().unbind(),
                name: callable_name("ForceField", force),
            }))
        }
    } else {
        return Err(PyTypeError::new_err(format!(
            "add_force takes Gravity, Drag, Springs, ForceField, Attractor, Vortex, NBodyGravity, MouseSpring or a callable, got {}",
            type_name(force)
        )));
    })
}

/// Turns a Python collider into the engine's, converted to `T`.
pub fn build_collider<T: Float>(
    py: Python<'_>,
    collider: &Bound<'_, PyAny>,
) -> PyResult<Box<dyn Collider<T>>> {
    let plane = collider.extract::<PyPlane>().map_err(|_| {
        PyTypeError::new_err(format!(
            "add_collider takes a Plane, got {}",
            type_name(collider)
        ))
    })?;
    Ok(Box::new(plane.inner.cast::<T>().py_err(py)?))
}

/// A radial attractor (strength > 0) or repulsor (strength < 0).
#[pyclass(name = "Attractor", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyAttractor {
    pub inner: Attractor<f64>,
}

#[pymethods]
impl PyAttractor {
    #[new]
    #[pyo3(signature = (center, strength=1.0, falloff=2.0, softening=0.01))]
    fn new(
        py: Python<'_>,
        center: &Bound<'_, PyAny>,
        strength: f64,
        falloff: f64,
        softening: f64,
    ) -> PyResult<Self> {
        let c = vector(center, "Attractor center")?;
        Ok(Self {
            inner: Attractor::new(&c, strength, falloff, softening).py_err(py)?,
        })
    }
}

/// A vortex turning particles about an axis.
#[pyclass(name = "Vortex", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyVortex {
    pub inner: Vortex<f64>,
}

#[pymethods]
impl PyVortex {
    #[new]
    #[pyo3(signature = (center, axis=None, strength=1.0, falloff=1.0, softening=0.01))]
    fn new(
        py: Python<'_>,
        center: &Bound<'_, PyAny>,
        axis: Option<&Bound<'_, PyAny>>,
        strength: f64,
        falloff: f64,
        softening: f64,
    ) -> PyResult<Self> {
        let c = vector(center, "Vortex center")?;
        let a = axis.map(|a| vector(a, "Vortex axis")).transpose()?;
        Ok(Self {
            inner: Vortex::new(&c, a.as_deref(), strength, falloff, softening).py_err(py)?,
        })
    }
}

/// Mutual gravity between all particles, all-pairs or Barnes–Hut.
#[pyclass(name = "NBodyGravity", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyNBodyGravity {
    pub inner: NBodyGravity<f64>,
}

#[pymethods]
impl PyNBodyGravity {
    #[new]
    #[pyo3(signature = (G=1.0, softening=0.01, method="all_pairs", theta=0.5))]
    #[allow(non_snake_case)]
    fn new(py: Python<'_>, G: f64, softening: f64, method: &str, theta: f64) -> PyResult<Self> {
        let method = match method {
            "all_pairs" => NBodyMethod::AllPairs,
            "barnes_hut" => NBodyMethod::BarnesHut { theta },
            other => {
                return Err(crate::errors::raise(
                    py,
                    "InputError",
                    format!(
                        "NBodyGravity method must be 'all_pairs' or 'barnes_hut', got {other:?}"
                    ),
                ));
            }
        };
        Ok(Self {
            inner: NBodyGravity::new(G, softening, method).py_err(py)?,
        })
    }

    fn __repr__(&self) -> String {
        let (g, eps, method) = self.inner.parameters();
        match method {
            NBodyMethod::AllPairs => {
                format!("NBodyGravity(G={g}, softening={eps}, method='all_pairs')")
            }
            NBodyMethod::BarnesHut { theta } => {
                format!("NBodyGravity(G={g}, softening={eps}, method='barnes_hut', theta={theta})")
            }
        }
    }
}

/// A collision plane through `point` with `normal`.
#[pyclass(name = "Plane", module = "motes", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyPlane {
    pub inner: PlaneCollider<f64>,
}

#[pymethods]
impl PyPlane {
    #[new]
    // epsilon: PlaneCollider::DEFAULT_EPSILON, written out so Python shows it
    #[pyo3(signature = (point, normal, restitution=0.5, friction=0.0, epsilon=1e-9))]
    fn new(
        py: Python<'_>,
        point: &Bound<'_, PyAny>,
        normal: &Bound<'_, PyAny>,
        restitution: f64,
        friction: f64,
        epsilon: f64,
    ) -> PyResult<Self> {
        let p = vector(point, "Plane point")?;
        let n = vector(normal, "Plane normal")?;
        let inner = PlaneCollider::new(&p, &n, restitution, friction)
            .and_then(|c| c.with_epsilon(epsilon))
            .py_err(py)?;
        Ok(Self { inner })
    }

    /// A point on the plane (m).
    #[getter]
    fn point(&self) -> Vec<f64> {
        self.inner.point().to_vec()
    }
    /// The unit normal.
    #[getter]
    fn normal(&self) -> Vec<f64> {
        self.inner.normal().to_vec()
    }
    /// Restitution k_r in [0, 1].
    #[getter]
    fn restitution(&self) -> f64 {
        self.inner.restitution()
    }
    /// Coulomb friction coefficient.
    #[getter]
    fn friction(&self) -> f64 {
        self.inner.friction()
    }
    /// Contact distance ε (m).
    #[getter]
    fn epsilon(&self) -> f64 {
        self.inner.epsilon()
    }

    /// Signed distance (m) of points from the plane, shape (n,).
    fn distance<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let d = self.inner.point().len();
        let (x, _) = crate::convert::rows(points, "points", d, None)?;
        let out: Vec<f64> = x.chunks_exact(d).map(|p| self.inner.distance(p)).collect();
        Ok(crate::convert::to_vec(py, &out))
    }

    fn __repr__(&self) -> String {
        format!(
            "Plane(point={:?}, normal={:?}, restitution={}, friction={})",
            self.inner.point(),
            self.inner.normal(),
            self.inner.restitution(),
            self.inner.friction()
        )
    }
}
