//! TOML documents with the place of every key and value, so that the scene
//! validator (in `python/motes/scene.py`) can point at a line and column.
//! Parsing is done by the `toml` crate; this module only converts its
//! spanned tree to Python objects. Nothing here knows what a scene is.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// Byte offsets of the line starts of a text, to turn a byte offset into a
/// 1-based line and a 1-based column counted in characters.
struct Lines<'a> {
    text: &'a str,
    starts: Vec<usize>,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Self { text, starts }
    }

    fn place(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let start = self.starts[line];
        // the offset may fall inside a multi-byte character
        let mut end = offset;
        while !self.text.is_char_boundary(end) {
            end -= 1;
        }
        (line + 1, self.text[start..end].chars().count() + 1)
    }
}

struct Walk<'py, 'a> {
    py: Python<'py>,
    lines: Lines<'a>,
    values: Bound<'py, PyDict>,
    keys: Bound<'py, PyDict>,
}

impl<'py> Walk<'py, '_> {
    fn record(
        &self,
        into: &Bound<'py, PyDict>,
        path: &[Bound<'py, PyAny>],
        offset: usize,
    ) -> PyResult<()> {
        into.set_item(PyTuple::new(self.py, path)?, self.lines.place(offset))
    }

    fn table(
        &self,
        table: &DeTable<'_>,
        path: &mut Vec<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let out = PyDict::new(self.py);
        for (key, value) in table.iter() {
            let name = PyString::new(self.py, key.get_ref());
            path.push(name.clone().into_any());
            self.record(&self.keys, path, key.span().start)?;
            let v = self.value(value, path)?;
            path.pop();
            out.set_item(name, v)?;
        }
        Ok(out.into_any())
    }

    fn value(
        &self,
        value: &Spanned<DeValue<'_>>,
        path: &mut Vec<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let at = value.span().start;
        self.record(&self.values, path, at)?;
        let bad = |what: &str| {
            let (line, col) = self.lines.place(at);
            Err(PyValueError::new_err((
                format!("{what} out of range"),
                line,
                col,
            )))
        };
        Ok(match value.get_ref() {
            DeValue::String(s) => PyString::new(self.py, s).into_any(),
            DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
                Ok(i) => i.into_pyobject(self.py)?.into_any(),
                Err(_) => return bad("integer"),
            },
            DeValue::Float(f) => match f.as_str().parse::<f64>() {
                Ok(x) if x.is_finite() || !f.as_str().chars().any(|c| c.is_ascii_digit()) => {
                    x.into_pyobject(self.py)?.into_any()
                }
                _ => return bad("floating-point number"),
            },
            DeValue::Boolean(b) => b.into_pyobject(self.py)?.to_owned().into_any(),
            // no scene key takes a date: pass it on as text, so that the
            // validator reports the key with its expected type
            DeValue::Datetime(d) => PyString::new(self.py, &d.to_string()).into_any(),
            DeValue::Array(items) => {
                let out = PyList::empty(self.py);
                for (i, item) in items.iter().enumerate() {
                    path.push(i.into_pyobject(self.py)?.into_any());
                    out.append(self.value(item, path)?)?;
                    path.pop();
                }
                out.into_any()
            }
            DeValue::Table(t) => self.table(t, path)?,
        })
    }
}

/// Parses a TOML document. Returns `(document, value_places, key_places)`:
/// the document as dicts, lists, str, int, float and bool, and for the path
/// of every value (a tuple of keys and indices) its `(line, column)`, and
/// the same for every key. A syntax error raises `ValueError(message, line,
/// column)`.
#[pyfunction]
#[pyo3(name = "_parse_toml")]
pub fn parse_toml<'py>(
    py: Python<'py>,
    text: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let lines = Lines::new(text);
    let root = match DeTable::parse(text) {
        Ok(root) => root,
        Err(e) => {
            let (line, col) = lines.place(e.span().map_or(0, |s| s.start));
            return Err(PyValueError::new_err((e.message().to_string(), line, col)));
        }
    };
    let walk = Walk {
        py,
        lines,
        values: PyDict::new(py),
        keys: PyDict::new(py),
    };
    let doc = walk.table(root.get_ref(), &mut Vec::new())?;
    Ok((doc, walk.values, walk.keys))
}
