//! Python bindings of motes: conversions between numpy and the engine, and
//! one exception tree. No physics lives here: every rule about what is
//! valid and every formula is in `motes-core` and `motes-ode`.

mod convert;
mod document;
mod errors;
mod flow;
mod forces;
mod integrate;
mod kinds;
mod system;

use pyo3::prelude::*;

/// The compiled core of the `motes` package (private: import `motes`).
#[pymodule]
fn _motes(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add(
        "INTEGRATORS",
        motes_core::IntegratorKind::ALL.map(|k| k.name()).to_vec(),
    )?;
    m.add(
        "FIRST_ORDER_INTEGRATORS",
        motes_core::IntegratorKind::ALL
            .into_iter()
            .filter(|k| !k.needs_second_order())
            .map(|k| k.name())
            .collect::<Vec<_>>(),
    )?;
    m.add_class::<system::PyParticleSystem>()?;
    m.add_class::<system::PyStats>()?;
    m.add_class::<system::PyState>()?;
    m.add_class::<system::PyAttributes>()?;
    m.add_class::<kinds::PyKind>()?;
    m.add("KINDS", kinds::table(m.py())?)?;
    m.add("STANDARD_GRAVITY", motes_core::Gravity::<f64>::STANDARD)?;
    m.add_class::<forces::PyForceField>()?;
    m.add_class::<flow::PyFlowSystem>()?;
    m.add_class::<flow::PyUniformFlow>()?;
    m.add_class::<flow::PyRotationFlow>()?;
    m.add_function(wrap_pyfunction!(integrate::integrate, m)?)?;
    m.add_function(wrap_pyfunction!(set_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(get_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(memory_bandwidth, m)?)?;
    m.add_function(wrap_pyfunction!(document::parse_toml, m)?)?;
    Ok(())
}

/// Sets how many threads motes uses (from 1 to `motes_core::max_threads()`,
/// 4 per core; a count out of range is refused before any thread starts).
/// Results are bitwise the same for any count; large systems run faster on
/// more.
#[pyfunction]
fn set_num_threads(py: Python<'_>, threads: convert::AnyInt) -> PyResult<()> {
    let max = motes_core::max_threads();
    let threads = threads.within("threads", 1, max as i64)?;
    errors::guard(py, || {
        motes_core::set_num_threads(threads as usize).map_err(|e| errors::to_py(py, e))
    })
}

/// How many threads motes uses: `set_num_threads`, else the
/// `MOTES_NUM_THREADS` environment variable, else every core.
#[pyfunction]
fn get_num_threads() -> usize {
    motes_core::num_threads()
}

/// The most repeats `memory_bandwidth` takes (each one pass over the arrays).
const MAX_REPEATS: i64 = 1000;

/// Measured memory bandwidth (bytes/s): the STREAM triad over three arrays
/// of `n` float64 on motes' threads, best of `repeats` (1 to 1000). Arrays
/// that memory cannot hold raise `motes.OutOfMemoryError`.
#[pyfunction]
#[pyo3(
    signature = (n=convert::AnyInt::Fits(20_000_000), repeats=convert::AnyInt::Fits(5)),
    text_signature = "(n=20000000, repeats=5)"
)]
fn memory_bandwidth(py: Python<'_>, n: convert::AnyInt, repeats: convert::AnyInt) -> PyResult<f64> {
    let n = n.within("n", 0, i64::MAX)? as usize;
    let repeats = repeats.within("repeats", 1, MAX_REPEATS)? as usize;
    let r = errors::guard(py, || {
        Ok(py.detach(|| motes_core::triad_bandwidth(n, repeats)))
    })?;
    r.map_err(|e| errors::to_py(py, e))
}
