//! TOML documents with the place of every key and value, so that the scene
//! validator (in `python/motes/scene/`) can point at a line and column.
//! Parsing and placing is done in [`places`] (pure Rust); this module
//! only converts its tree to Python objects. Nothing here knows what a scene is.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

#[path = "places.rs"]
mod places;

use places::{Key, Node, Value};

struct Convert<'py> {
    py: Python<'py>,
    values: Bound<'py, PyDict>,
    keys: Bound<'py, PyDict>,
}

impl<'py> Convert<'py> {
    fn record(
        &self,
        into: &Bound<'py, PyDict>,
        path: &[Bound<'py, PyAny>],
        at: places::Place,
    ) -> PyResult<()> {
        into.set_item(PyTuple::new(self.py, path)?, at)
    }

    fn table(
        &self,
        table: &[(Key, Node)],
        path: &mut Vec<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let out = PyDict::new(self.py);
        for (key, value) in table {
            let name = PyString::new(self.py, &key.name);
            path.push(name.clone().into_any());
            self.record(&self.keys, path, key.at)?;
            let v = self.value(value, path)?;
            path.pop();
            out.set_item(name, v)?;
        }
        Ok(out.into_any())
    }

    fn value(&self, node: &Node, path: &mut Vec<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
        self.record(&self.values, path, node.at)?;
        Ok(match &node.value {
            Value::String(s) => PyString::new(self.py, s).into_any(),
            Value::Integer(i) => i.into_pyobject(self.py)?.into_any(),
            Value::Float(x) => x.into_pyobject(self.py)?.into_any(),
            Value::Boolean(b) => b.into_pyobject(self.py)?.to_owned().into_any(),
            // no scene key takes a date: pass it on as text, so that the
            // validator reports the key with its expected type
            Value::Datetime(d) => PyString::new(self.py, d).into_any(),
            Value::Array(items) => {
                let out = PyList::empty(self.py);
                for (i, item) in items.iter().enumerate() {
                    path.push(i.into_pyobject(self.py)?.into_any());
                    out.append(self.value(item, path)?)?;
                    path.pop();
                }
                out.into_any()
            }
            Value::Table(t) => self.table(t, path)?,
        })
    }
}

/// Parses a TOML document. Returns `(document, value_places, key_places)`:
/// the document as dicts, lists, str, int, float and bool, and for the path
/// of every value (a tuple of keys and indices) its `(line, column)`, and
/// the same for every key. A syntax error (or an integer or float out of
/// range, or nesting deeper than the parser's limit) raises
/// `ValueError(message, line, column)`.
#[pyfunction]
#[pyo3(name = "_parse_toml")]
pub fn parse_toml<'py>(
    py: Python<'py>,
    text: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let root =
        places::parse(text).map_err(|p| PyValueError::new_err((p.message, p.at.0, p.at.1)))?;
    let convert = Convert {
        py,
        values: PyDict::new(py),
        keys: PyDict::new(py),
    };
    let doc = convert.table(&root, &mut Vec::new())?;
    Ok((doc, convert.values, convert.keys))
}
