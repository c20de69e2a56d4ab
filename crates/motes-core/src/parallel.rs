//! The engine's threads: one rayon pool, sized by [`set_num_threads`] or the
//! `MOTES_NUM_THREADS` environment variable (default: every core).
//!
//! Determinism does not depend on the pool: work is split into chunks of a
//! fixed number of particles (or springs), never by thread count, and every
//! value is computed by exactly one thread in a fixed order. Sums over
//! particles, such as spring forces meeting at one particle, are gathered
//! per particle in a fixed order, never with floating-point atomics. So any
//! thread count gives bitwise the same state.

use std::sync::{Arc, RwLock};

use rayon::{ThreadPool, ThreadPoolBuilder};

use crate::MotesError;

/// Particles (or springs) per chunk of parallel work.
pub(crate) const CHUNK: usize = 4096;
/// Particles per chunk of the fused kernel (a multiple of [`BLOCK`]): its
/// chunks run many steps each, so smaller ones balance better.
pub(crate) const FUSED_CHUNK: usize = 1024;
/// Particles per cache block of the fused kernels.
pub(crate) const BLOCK: usize = 256;
/// Fewer particles than this run serially: waking the pool costs more.
pub(crate) const PARALLEL_MIN: usize = 2 * CHUNK;

struct Pool {
    threads: usize,
    pool: Option<Arc<ThreadPool>>,
}

static POOL: RwLock<Option<Pool>> = RwLock::new(None);

/// The thread count from `MOTES_NUM_THREADS`, or every core when it is
/// unset; an invalid value is an error here (callers that cannot fail fall
/// back to one thread).
pub fn threads_from_env() -> Result<usize, MotesError> {
    match std::env::var("MOTES_NUM_THREADS") {
        Ok(s) => match s.trim().parse::<usize>() {
            Ok(n) if n >= 1 && n <= max_threads() => Ok(n),
            _ => Err(MotesError::parameter(
                "MOTES_NUM_THREADS",
                format!("must be a whole number from 1 to {}", max_threads()),
                format!("{s:?}"),
            )),
        },
        Err(_) => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

fn build(threads: usize) -> Result<Pool, MotesError> {
    let pool = if threads > 1 {
        let p = ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("motes-{i}"))
            .build()
            .map_err(|e| {
                MotesError::parameter("threads", format!("could not be started ({e})"), threads)
            })?;
        Some(Arc::new(p))
    } else {
        None
    };
    Ok(Pool { threads, pool })
}

/// The most threads [`set_num_threads`] accepts: 4 per core the system
/// reports (more only adds switching; results do not depend on the count),
/// and never more than [`MAX_THREADS_CAP`].
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores.saturating_mul(4).clamp(4, MAX_THREADS_CAP)
}

/// The hard upper bound on the thread count, whatever the core count.
pub const MAX_THREADS_CAP: usize = 1024;

/// Sets how many threads the engine uses (≥ 1, ≤ [`max_threads`]); a count
/// out of range is refused before any thread starts. Results do not depend
/// on it.
pub fn set_num_threads(threads: usize) -> Result<(), MotesError> {
    if threads == 0 {
        return Err(MotesError::parameter("threads", "must be >= 1", threads));
    }
    let max = max_threads();
    if threads > max {
        return Err(MotesError::parameter(
            "threads",
            format!("must be at most {max} (4 per core of this machine)"),
            threads,
        ));
    }
    let pool = build(threads)?;
    *POOL.write().unwrap_or_else(|e| e.into_inner()) = Some(pool);
    Ok(())
}

/// How many threads the engine uses.
pub fn num_threads() -> usize {
    current().0
}

/// The thread count and pool (none for one thread), made on first use from
/// `MOTES_NUM_THREADS` (one thread if that is invalid or the pool cannot
/// start).
fn current() -> (usize, Option<Arc<ThreadPool>>) {
    if let Some(p) = POOL.read().unwrap_or_else(|e| e.into_inner()).as_ref() {
        return (p.threads, p.pool.clone());
    }
    let mut guard = POOL.write().unwrap_or_else(|e| e.into_inner());
    if guard.is_none() {
        let threads = threads_from_env().unwrap_or(1);
        *guard = Some(build(threads).unwrap_or(Pool {
            threads: 1,
            pool: None,
        }));
    }
    let p = guard.as_ref().expect("just set");
    (p.threads, p.pool.clone())
}

/// Runs `f` inside the engine's pool when `items` is large enough to be
/// worth it and more than one thread is allowed; otherwise serially on the
/// caller's thread. `f` gets whether it may split its work.
pub(crate) fn run<R: Send>(items: usize, f: impl FnOnce(bool) -> R + Send) -> R {
    run_above(PARALLEL_MIN, items, f)
}

/// [`run`] with its own threshold: `f` may split when `items >= min`.
pub(crate) fn run_above<R: Send>(min: usize, items: usize, f: impl FnOnce(bool) -> R + Send) -> R {
    if items < min {
        return f(false);
    }
    match current() {
        (_, Some(pool)) => pool.install(|| f(true)),
        _ => f(false),
    }
}

/// Per-particle arrays cut into chunks by [`particle_chunks`]: two to write
/// (`dim` values a particle), an optional third (one value a particle) and
/// two to read (`a.1` and `b.1` values a particle).
pub(crate) struct Rows<'a, T> {
    /// Values a particle of `x` and `v`.
    pub dim: usize,
    /// First array to write (positions).
    pub x: &'a mut [T],
    /// Second array to write (velocities).
    pub v: &'a mut [T],
    /// An optional third array to write, one value a particle (impact counts).
    pub c: Option<&'a mut [T]>,
    /// First array to read, and its values per particle.
    pub a: (&'a [T], usize),
    /// Second array to read, and its values per particle.
    pub b: (&'a [T], usize),
}

/// `rows` cut into chunks of `chunk` particles; `op(k, x, v, c, a, b)`
/// runs on chunk `k`, in parallel when `split` (else in chunk order on
/// this thread), and the results are combined with `reduce` from
/// `identity`. Every particle sees the same operations either way.
pub(crate) fn particle_chunks<T: Send + Sync, R: Copy + Send + Sync>(
    split: bool,
    chunk: usize,
    rows: Rows<'_, T>,
    op: impl Fn(usize, &mut [T], &mut [T], Option<&mut [T]>, &[T], &[T]) -> R + Sync + Send,
    (identity, reduce): (R, impl Fn(R, R) -> R + Sync + Send),
) -> R {
    use rayon::prelude::*;
    let Rows {
        dim: d,
        x,
        v,
        c,
        a: (a, da),
        b: (b, db),
    } = rows;
    if let Some(c) = c {
        // the same, with the third array cut alongside
        return if split {
            x.par_chunks_mut(chunk * d)
                .zip(v.par_chunks_mut(chunk * d))
                .zip(c.par_chunks_mut(chunk))
                .zip(a.par_chunks(chunk * da))
                .zip(b.par_chunks(chunk * db))
                .enumerate()
                .map(|(k, ((((x, v), c), a), b))| op(k, x, v, Some(c), a, b))
                .reduce(|| identity, &reduce)
        } else {
            x.chunks_mut(chunk * d)
                .zip(v.chunks_mut(chunk * d))
                .zip(c.chunks_mut(chunk))
                .zip(a.chunks(chunk * da))
                .zip(b.chunks(chunk * db))
                .enumerate()
                .map(|(k, ((((x, v), c), a), b))| op(k, x, v, Some(c), a, b))
                .fold(identity, &reduce)
        };
    }
    if split {
        x.par_chunks_mut(chunk * d)
            .zip(v.par_chunks_mut(chunk * d))
            .zip(a.par_chunks(chunk * da))
            .zip(b.par_chunks(chunk * db))
            .enumerate()
            .map(|(k, (((x, v), a), b))| op(k, x, v, None, a, b))
            .reduce(|| identity, &reduce)
    } else {
        x.chunks_mut(chunk * d)
            .zip(v.chunks_mut(chunk * d))
            .zip(a.chunks(chunk * da))
            .zip(b.chunks(chunk * db))
            .enumerate()
            .map(|(k, (((x, v), a), b))| op(k, x, v, None, a, b))
            .fold(identity, &reduce)
    }
}

/// Measures the memory bandwidth (bytes/s) with the STREAM triad
/// `a = b + 3 c` over three arrays of `n` f64 on the engine's threads, the
/// best of `repeats` runs; counts 24 bytes per element, as STREAM does.
/// Arrays the allocator cannot give are an [`MotesError::OutOfMemory`].
pub fn triad_bandwidth(n: usize, repeats: usize) -> Result<f64, MotesError> {
    use rayon::prelude::*;
    let n = n.max(1);
    let array = |value: f64| -> Result<Vec<f64>, MotesError> {
        let mut a = Vec::new();
        a.try_reserve_exact(n).map_err(|_| {
            MotesError::out_of_memory::<f64>(
                format!("memory_bandwidth with n = {n} (three arrays)"),
                3 * n as u128,
            )
        })?;
        a.resize(n, value);
        Ok(a)
    };
    let mut a = array(0.0)?;
    let b = array(1.0)?;
    let c = array(2.0)?;
    let triad = |a: &mut [f64], b: &[f64], c: &[f64]| {
        for ((a, &b), &c) in a.iter_mut().zip(b).zip(c) {
            *a = b + 3.0 * c;
        }
    };
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let start = std::time::Instant::now();
        run(n, |split| {
            if split {
                let ch = 1 << 16;
                a.par_chunks_mut(ch)
                    .zip(b.par_chunks(ch))
                    .zip(c.par_chunks(ch))
                    .for_each(|((a, b), c)| triad(a, b, c));
            } else {
                triad(&mut a, &b, &c);
            }
        });
        best = best.min(start.elapsed().as_secs_f64());
        std::hint::black_box(&a);
    }
    Ok(24.0 * n as f64 / best)
}
