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
    m.add_function(wrap_pyfunction!(simd_level, m)?)?;
    m.add_function(wrap_pyfunction!(simd_levels, m)?)?;
    m.add_function(wrap_pyfunction!(set_simd_level, m)?)?;
    m.add_function(wrap_pyfunction!(simd_level_from_env, m)?)?;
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

/// The SIMD level motes' kernels run at (`"baseline"`, `"avx2"` or
/// `"avx512"`): `set_simd_level`'s, else the `MOTES_SIMD` environment
/// variable's, else the widest this CPU has.
#[pyfunction]
fn simd_level() -> &'static str {
    motes_core::simd_level().name()
}

/// The SIMD levels this CPU can run, narrowest first.
#[pyfunction]
fn simd_levels() -> Vec<&'static str> {
    motes_core::supported_levels()
        .into_iter()
        .map(|l| l.name())
        .collect()
}

/// Makes motes' kernels run at the SIMD level `level` (a name of
/// `simd_levels()`, or `"auto"`: the widest); results are bitwise the same
/// at every level. An unknown name or a level this CPU lacks raises
/// `motes.MotesError`.
#[pyfunction]
fn set_simd_level(py: Python<'_>, level: &str) -> PyResult<()> {
    motes_core::SimdLevel::from_name(level)
        .and_then(motes_core::set_simd_level)
        .map_err(|e| errors::to_py(py, e))
}

/// The level `MOTES_SIMD` asks for; raises `motes.MotesError` (naming the
/// variable) for an unknown name or a level this CPU lacks.
#[pyfunction]
fn simd_level_from_env(py: Python<'_>) -> PyResult<&'static str> {
    motes_core::simd_level_from_env()
        .map(|l| l.name())
        .map_err(|e| errors::to_py(py, e))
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
