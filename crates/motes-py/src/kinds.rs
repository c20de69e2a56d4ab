//! The declared kinds (`motes_core::kinds`) as Python sees them: the table
//! `_motes.KINDS` that the Python classes, stubs, scene format and viewer
//! are made from, and `_motes.Kind`, the base class of every force and
//! collider class, which holds a kind's parameters and hands the engine a
//! new instance when it is added to a system.

use motes_core::kinds::{
    COLLIDERS, Category, EMITTERS, FORCES, KILLS, Keyframe, ParamDefault, ParamKind, Params, Spec,
    Value, all_specs,
};
use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{floats, pairs, points, triangles, type_name};
use crate::errors::IntoPy;

/// Every declared kind, forces first, then colliders, emitters and kill
/// rules: `[{"name", "scene_type", "category",
/// "in_scenes", "doc", "params": [{"name", "kind", "choices", "required",
/// "default", "derived", "min", "max", "unit", "doc", "tunable"}]}]`.
pub fn table(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for spec in all_specs() {
        let d = PyDict::new(py);
        d.set_item("name", spec.name)?;
        d.set_item("scene_type", spec.scene_type)?;
        d.set_item(
            "category",
            match spec.category {
                Category::Force => "force",
                Category::Collider => "collider",
                Category::Emitter => "emitter",
                Category::Kill => "kill",
            },
        )?;
        d.set_item("in_scenes", spec.in_scenes)?;
        d.set_item("doc", spec.doc)?;
        let params = PyList::empty(py);
        for p in spec.params {
            let q = PyDict::new(py);
            q.set_item("name", p.name)?;
            q.set_item("kind", p.kind.name())?;
            match p.kind {
                ParamKind::Choice(c) => q.set_item("choices", c.to_vec())?,
                _ => q.set_item("choices", py.None())?,
            }
            q.set_item("required", p.default == ParamDefault::Required)?;
            match p.default {
                ParamDefault::Number(x) => q.set_item("default", x)?,
                ParamDefault::Choice(c) => q.set_item("default", c)?,
                ParamDefault::Flag(b) => q.set_item("default", b)?,
                _ => q.set_item("default", py.None())?,
            }
            match p.default {
                ParamDefault::Derived(how) => q.set_item("derived", how)?,
                _ => q.set_item("derived", py.None())?,
            }
            q.set_item("min", p.min)?;
            q.set_item("max", p.max)?;
            q.set_item("unit", p.unit)?;
            q.set_item("doc", p.doc)?;
            q.set_item("tunable", p.tunable)?;
            params.append(q)?;
        }
        d.set_item("params", params)?;
        out.append(d)?;
    }
    Ok(out)
}

fn spec_named(name: &str) -> Option<&'static Spec> {
    all_specs().find(|s| s.name == name)
}

/// A Python value as the parameter's kind wants it.
fn value(spec: &Spec, kind: ParamKind, name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    let what = format!("{} {name}", spec.name);
    if obj.is_none() {
        return Ok(Value::Unset);
    }
    Ok(match kind {
        ParamKind::Number => Value::Number(obj.extract::<f64>().map_err(|_| {
            crate::convert::type_error(format!("{what} must be a number, got {}", type_name(obj)))
        })?),
        ParamKind::Vector | ParamKind::Quaternion | ParamKind::Triple => {
            Value::Numbers(crate::convert::vector(obj, &what)?)
        }
        ParamKind::Flag => Value::Flag(obj.extract::<bool>().map_err(|_| {
            crate::convert::type_error(format!(
                "{what} must be True or False, got {}",
                type_name(obj)
            ))
        })?),
        ParamKind::PerItem => {
            let (data, shape) = floats(obj, &what)?;
            match shape[..] {
                [] => Value::Number(data[0]),
                [_] => Value::Numbers(data),
                _ => {
                    return Err(crate::convert::input_error(format!(
                        "{what} must have shape (m,) or a scalar, got {}",
                        crate::convert::shape_str(&shape)
                    )));
                }
            }
        }
        ParamKind::Pairs => Value::Pairs(pairs(obj, &what)?),
        ParamKind::Points => Value::Points(points(obj, &what)?),
        ParamKind::Triangles => Value::Triangles(triangles(obj, &what)?),
        ParamKind::Keys => Value::Keys(keys(obj, &what)?),
        ParamKind::Index => Value::Index(obj.extract::<i64>().map_err(|_| {
            crate::convert::type_error(format!("{what} must be an integer, got {}", type_name(obj)))
        })?),
        ParamKind::Choice(_) => Value::Choice(obj.extract::<String>().map_err(|_| {
            crate::convert::type_error(format!("{what} must be a string, got {}", type_name(obj)))
        })?),
        ParamKind::Name => {
            let name = obj.extract::<String>().map_err(|_| {
                crate::convert::type_error(format!(
                    "{what} must be a string, got {}",
                    type_name(obj)
                ))
            })?;
            motes_core::check_attribute_name(&name)
                .map_err(|e| crate::convert::input_error(format!("{what}: {e}")))?;
            Value::Name(name)
        }
    })
}

/// Keys of a motion: a list (or tuple) of dicts `{"t": s, "center": (m),
/// "rotation": (w, x, y, z)}`, `t` required; the kind checks the values.
fn keys(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Keyframe>> {
    use pyo3::types::{PyDictMethods, PyTuple};
    if !(obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>()) {
        return Err(crate::convert::type_error(format!(
            "{what} must be a list of dicts {{t, center, rotation}}, got {}",
            type_name(obj)
        )));
    }
    let mut out = Vec::new();
    for (j, item) in obj.try_iter()?.enumerate() {
        let item = item?;
        let here = format!("{what}[{j}]");
        let d = item.cast::<PyDict>().map_err(|_| {
            crate::convert::type_error(format!(
                "{here} must be a dict {{t, center, rotation}}, got {}",
                type_name(&item)
            ))
        })?;
        let mut key = Keyframe {
            t: f64::NAN,
            center: None,
            rotation: None,
        };
        let mut has_t = false;
        for (name, v) in d.iter() {
            let name: String = name
                .extract()
                .map_err(|_| crate::convert::type_error(format!("{here} keys must be strings")))?;
            match name.as_str() {
                "t" => {
                    key.t = v.extract::<f64>().map_err(|_| {
                        crate::convert::type_error(format!(
                            "{here} t must be a number, got {}",
                            type_name(&v)
                        ))
                    })?;
                    has_t = true;
                }
                "center" if !v.is_none() => {
                    key.center = Some(crate::convert::vector(&v, &format!("{here} center"))?)
                }
                "rotation" if !v.is_none() => {
                    key.rotation = Some(crate::convert::vector(&v, &format!("{here} rotation"))?)
                }
                "center" | "rotation" => {}
                other => {
                    return Err(crate::convert::type_error(format!(
                        "{here} has an unknown key {other:?} (valid: t, center, rotation)"
                    )));
                }
            }
        }
        if !has_t {
            return Err(crate::convert::input_error(format!(
                "{here} needs a time t (s)"
            )));
        }
        out.push(key);
    }
    Ok(out)
}

/// A parameter's value as Python sees it: vectors as lists, per-item
/// values as arrays (one value: a number), pairs as an `(m, 2)` array,
/// points and triangles as `(n, 3)` arrays.
fn to_py<'py>(py: Python<'py>, kind: ParamKind, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Unset => py.None().into_bound(py),
        Value::Numbers(x)
            if matches!(
                kind,
                ParamKind::Vector | ParamKind::Quaternion | ParamKind::Triple
            ) =>
        {
            x.clone().into_pyobject(py)?.into_any()
        }
        Value::Flag(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(x) => x.into_pyobject(py)?.into_any(),
        Value::Numbers(x) if x.len() == 1 => x[0].into_pyobject(py)?.into_any(),
        Value::Numbers(x) => crate::convert::to_vec(py, x).into_any(),
        Value::Pairs(p) => {
            use numpy::PyArrayMethods;
            let flat: Vec<i64> = p.iter().flatten().copied().collect();
            numpy::PyArray1::from_vec(py, flat)
                .reshape([p.len(), 2])?
                .into_any()
        }
        Value::Points(p) => {
            use numpy::PyArrayMethods;
            let flat: Vec<f64> = p.iter().flatten().copied().collect();
            numpy::PyArray1::from_vec(py, flat)
                .reshape([p.len(), 3])?
                .into_any()
        }
        Value::Triangles(t) => {
            use numpy::PyArrayMethods;
            let flat: Vec<i64> = t.iter().flatten().copied().collect();
            numpy::PyArray1::from_vec(py, flat)
                .reshape([t.len(), 3])?
                .into_any()
        }
        Value::Index(i) => i.into_pyobject(py)?.into_any(),
        Value::Keys(k) => {
            let out = PyList::empty(py);
            for key in k {
                let d = PyDict::new(py);
                d.set_item("t", key.t)?;
                if let Some(c) = &key.center {
                    d.set_item("center", c.clone())?;
                }
                if let Some(q) = &key.rotation {
                    d.set_item("rotation", q.clone())?;
                }
                out.append(d)?;
            }
            out.into_any()
        }
        Value::Choice(c) | Value::Name(c) => c.into_pyobject(py)?.into_any(),
    })
}

/// The base class of every force and collider class: a declared kind and
/// its parameters, checked when it is made.
#[pyclass(name = "Kind", module = "motes", subclass, frozen)]
pub struct PyKind {
    pub params: Params,
}

#[pymethods]
impl PyKind {
    /// An instance of the kind `kind` (its class name) with `params` (name
    /// to value; the others take their defaults). Checked now, by making the
    /// engine's object once.
    #[new]
    fn new(py: Python<'_>, kind: &str, params: &Bound<'_, PyDict>) -> PyResult<Self> {
        let spec = spec_named(kind).ok_or_else(|| {
            crate::convert::type_error(format!("no force, collider, emitter or kill kind {kind:?}"))
        })?;
        let mut given = Vec::new();
        for (name, obj) in params.iter() {
            let name: String = name.extract()?;
            let Some(p) = spec.param(&name) else {
                let valid: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
                return Err(crate::convert::type_error(format!(
                    "{} got an unexpected parameter {name:?} (valid: {})",
                    spec.name,
                    valid.join(", ")
                )));
            };
            if obj.is_none() && !matches!(p.default, ParamDefault::Derived(_)) {
                continue; // None: the default
            }
            given.push((name.clone(), value(spec, p.kind, &name, &obj)?));
        }
        let params = Params::new(spec, given).py_err(py)?;
        // the dimension the vectors given imply (3 when none is given)
        let dim = params
            .iter()
            .find_map(|(p, v)| match (p.kind, v) {
                (ParamKind::Vector, Value::Numbers(x)) => Some(x.len()),
                _ => None,
            })
            .unwrap_or(3);
        match spec.category {
            Category::Force => {
                let kind = FORCES.iter().find(|k| std::ptr::eq(k.spec, spec));
                kind.map(|k| (k.f64)(&params, dim).map(drop))
            }
            Category::Collider => {
                let kind = COLLIDERS.iter().find(|k| std::ptr::eq(k.spec, spec));
                kind.map(|k| (k.f64)(&params, dim).map(drop))
            }
            Category::Emitter => {
                let kind = EMITTERS.iter().find(|k| std::ptr::eq(k.spec, spec));
                kind.map(|k| (k.make)(&params, dim).map(drop))
            }
            Category::Kill => {
                let kind = KILLS.iter().find(|k| std::ptr::eq(k.spec, spec));
                kind.map(|k| (k.make)(&params, dim).map(drop))
            }
        }
        .transpose()
        .py_err(py)?;
        Ok(Self { params })
    }

    /// The kind's class name (`"Plane"`).
    #[getter]
    fn kind(&self) -> &'static str {
        self.params.spec().name
    }

    /// Every parameter, with its value (None: derived when added).
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (p, v) in self.params.iter() {
            d.set_item(p.name, to_py(py, p.kind, v)?)?;
        }
        Ok(d)
    }

    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        match self.params.spec().param(name) {
            Some(p) => to_py(py, p.kind, self.params.get(name)),
            None => Err(PyAttributeError::new_err(format!(
                "'{}' object has no attribute '{name}'",
                self.params.spec().name
            ))),
        }
    }

    /// Number of items (springs) of a kind that has them.
    fn __len__(&self) -> PyResult<usize> {
        self.params
            .iter()
            .find_map(|(_, v)| match v {
                Value::Pairs(p) => Some(p.len()),
                _ => None,
            })
            .ok_or_else(|| {
                crate::convert::type_error(format!(
                    "object of type '{}' has no len()",
                    self.params.spec().name
                ))
            })
    }

    /// Pickles as its class name and parameters, which make it again
    /// (`motes._kinds.rebuild`).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rebuild = py.import("motes._kinds")?.getattr("rebuild")?;
        (rebuild, (self.params.spec().name, self.parameters(py)?))
            .into_pyobject(py)
            .map(Bound::into_any)
    }

    /// A kind never changes: a copy is itself.
    fn __copy__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    fn __deepcopy__(slf: Py<Self>, _memo: &Bound<'_, PyAny>) -> Py<Self> {
        slf
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mut parts = Vec::new();
        for (p, v) in self.params.iter() {
            let text = match v {
                Value::Unset => continue,
                Value::Pairs(p) => format!("<{} pairs>", p.len()),
                Value::Points(p) => format!("<{} points>", p.len()),
                Value::Triangles(t) => format!("<{} triangles>", t.len()),
                Value::Keys(k) => format!("<{} keys>", k.len()),
                v => to_py(py, p.kind, v)?.repr()?.to_string(),
            };
            parts.push(format!("{}={text}", p.name));
        }
        Ok(format!("{}({})", self.params.spec().name, parts.join(", ")))
    }
}
