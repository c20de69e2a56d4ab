//! The fused symplectic Euler kernel for systems whose forces are all
//! local (gravity, drag, fields) and whose colliders act per particle.
//!
//! Instead of one pass over all particles for each force, one for the
//! update and one per collider, each cache-sized block of particles goes
//! through all of them while it is in L1: its positions and velocities are
//! copied into a cache-line-aligned scratch on the stack beside its force
//! accumulators, stepped there, and copied back, so the speed does not
//! depend on where the allocator put the columns. When several steps are
//! asked for at once, a block runs all of them before the next block is
//! touched, so a large system streams through
//! memory once per call instead of once per step.
//!
//! Each block runs the stages of the world's plan ([`Stage`]) in the plan's
//! order. Every particle sees exactly the operations of the plain path, in
//! the same order — forces in the order they were added, `a = f w`, then
//! [`symplectic_euler_update`] (`v += dt a`, `x += dt v`), then each
//! collider — so the result is bitwise
//! the same as [`World::step`](crate::World::step) would give without
//! fusion, for any block size and thread count.

use std::sync::atomic::{AtomicBool, Ordering};

use motes_ode::{Real, symplectic_euler_update};

use crate::collide::{Contact, ContactBlock};
use crate::parallel::{BLOCK, FUSED_CHUNK as CHUNK, Rows};
use crate::particles::{Attributes, Columns};
use crate::{Collider, Force, ParticleView, Stage};

/// The first non-finite particle found: `(step within the call, index)`.
pub(crate) type Bad = Option<(u64, usize)>;

fn earliest(a: Bad, b: Bad) -> Bad {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, None) => a,
        (None, b) => b,
    }
}

/// What every block runs: `steps` steps of `dt` (s) from time `t0` (s),
/// each the `stages` in order, with these forces (all local) and colliders.
pub(crate) struct Job<'a, T: Real> {
    pub t0: T,
    pub dt: T,
    pub steps: u64,
    pub stages: &'a [Stage],
    pub forces: &'a [Box<dyn Force<T>>],
    pub colliders: &'a [Box<dyn Collider<T>>],
    /// Set by the caller to stop the job early (Ctrl-C): blocks look at it
    /// every [`STOP_EVERY`] steps and leave their particles where they
    /// are, so a stopped job's state is mixed and must be discarded.
    pub stop: Option<&'a AtomicBool>,
}

/// Steps between two looks of a block at [`Job::stop`] (a relaxed load
/// every 64 steps of 256 particles: nothing measurable).
pub(crate) const STOP_EVERY: u64 = 64;

impl<T: Real> Job<'_, T> {
    fn stopped(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }
}

/// Runs the job on all particles: in place, or, with `from`, out of place
/// — each block starts from its rows of `from`'s positions and velocities
/// (m, m/s; the same lengths as the columns') and is written to the
/// columns, `from` only read.
pub(crate) fn run<T: Real>(
    job: &Job<'_, T>,
    cols: Columns<'_, T>,
    from: Option<(&[T], &[T])>,
) -> Bad {
    let Columns {
        dim,
        x,
        v,
        m,
        w,
        ids,
        radius,
        hits,
        attributes,
        ..
    } = cols;
    let n = w.len();
    crate::parallel::run_above(2 * CHUNK, n, |split| {
        let chunk =
            |k: usize, x: &mut [T], v: &mut [T], hits: Option<&mut [T]>, m: &[T], w: &[T]| {
                let first = k * CHUNK;
                let from = from.map(|(fx, fv)| {
                    let rows = first * dim..first * dim + x.len();
                    (&fx[rows.clone()], &fv[rows])
                });
                let rows = BlockRows {
                    first,
                    from,
                    x,
                    v,
                    m,
                    w,
                    ids: &ids[first..first + w.len()],
                    radius,
                    hits,
                    attributes,
                };
                match dim {
                    2 => run_chunk::<T, 2>(job, rows),
                    _ => run_chunk::<T, 3>(job, rows),
                }
            };
        let rows = Rows {
            dim,
            x,
            v,
            c: hits,
            a: (m, 1),
            b: (w, 1),
        };
        crate::parallel::particle_chunks(split, CHUNK, rows, chunk, (None, earliest))
    })
}

/// The particles of one chunk, and where they start in the system.
struct BlockRows<'a, T> {
    first: usize,
    /// Where the chunk's positions and velocities start from, when not
    /// from `x` and `v` themselves.
    from: Option<(&'a [T], &'a [T])>,
    x: &'a mut [T],
    v: &'a mut [T],
    m: &'a [T],
    w: &'a [T],
    ids: &'a [crate::ParticleId],
    radius: Option<&'a [T]>,
    hits: Option<&'a mut [T]>,
    attributes: Attributes<'a, T>,
}

/// One block's positions, velocities, force accumulators and inverse masses
/// spread over the components, side by side on the stack: the block's steps
/// work here, whatever the alignment of the system's columns (two columns
/// that start at the same offset in a page would share the L1 cache's sets
/// and evict each other), and its rows are read once and written once.
/// Aligned to a cache line, so that no vector load of it straddles two.
#[repr(C, align(64))]
struct Scratch<T> {
    x: [T; BLOCK * 3],
    v: [T; BLOCK * 3],
    f: [T; BLOCK * 3],
    wx: [T; BLOCK * 3],
}

/// One chunk: block by block, every step of a block before the next block.
fn run_chunk<T: Real, const D: usize>(job: &Job<'_, T>, rows: BlockRows<'_, T>) -> Bad {
    let mut scratch = Scratch {
        x: [T::zero(); BLOCK * 3],
        v: [T::zero(); BLOCK * 3],
        f: [T::zero(); BLOCK * 3],
        wx: [T::zero(); BLOCK * 3],
    };
    let mut bad: Bad = None;
    let mut hits = rows.hits.map(|h| h.chunks_mut(BLOCK));
    let mut from = rows
        .from
        .map(|(x, v)| (x.chunks(BLOCK * D), v.chunks(BLOCK * D)));
    for (b, ((((x, v), m), w), ids)) in rows
        .x
        .chunks_mut(BLOCK * D)
        .zip(rows.v.chunks_mut(BLOCK * D))
        .zip(rows.m.chunks(BLOCK))
        .zip(rows.w.chunks(BLOCK))
        .zip(rows.ids.chunks(BLOCK))
        .enumerate()
    {
        let Scratch {
            x: xb,
            v: vb,
            f,
            wx,
        } = &mut scratch;
        let (xb, vb) = (&mut xb[..x.len()], &mut vb[..v.len()]);
        // the block's start: its own rows, or (out of place) `from`'s
        match &mut from {
            Some((fx, fv)) => {
                xb.copy_from_slice(fx.next().unwrap_or_default());
                vb.copy_from_slice(fv.next().unwrap_or_default());
            }
            None => {
                xb.copy_from_slice(x);
                vb.copy_from_slice(v);
            }
        }
        let f = &mut f[..w.len() * D];
        // inverse masses spread over the components, for a flat update loop
        let wx = &mut wx[..w.len() * D];
        for (wx, &w) in wx.chunks_exact_mut(D).zip(w) {
            wx.fill(w);
        }
        let first = rows.first + b * BLOCK;
        let block = Block {
            first,
            x: xb,
            v: vb,
            m,
            w,
            wx,
            ids,
            radius: rows.radius,
            hits: hits.as_mut().and_then(|h| h.next()),
            attributes: rows.attributes.slice(first, first + w.len()),
            f,
        };
        if let Some((s, i)) = steps_block::<T, D>(job, block) {
            bad = earliest(bad, Some((s, first + i)));
        }
        x.copy_from_slice(xb);
        v.copy_from_slice(vb);
    }
    bad
}

/// One cache block: its particles, their accumulators and inverse masses
/// spread over the components.
struct Block<'a, T> {
    first: usize,
    x: &'a mut [T],
    v: &'a mut [T],
    m: &'a [T],
    w: &'a [T],
    wx: &'a [T],
    ids: &'a [crate::ParticleId],
    radius: Option<&'a [T]>,
    hits: Option<&'a mut [T]>,
    attributes: Attributes<'a, T>,
    f: &'a mut [T],
}

/// Every step of the job on one block; returns the step and particle (in
/// the block) of the first non-finite value.
#[inline]
fn steps_block<T: Real, const D: usize>(job: &Job<'_, T>, b: Block<'_, T>) -> Bad {
    let Block {
        first,
        x,
        v,
        m,
        w,
        wx,
        ids,
        radius,
        mut hits,
        attributes,
        f,
    } = b;
    // the clock advances by repeated addition, as the plain path's does
    let mut t = job.t0;
    for s in 0..job.steps {
        if s % STOP_EVERY == 0 && job.stopped() {
            return None;
        }
        for stage in job.stages {
            match stage {
                Stage::Forces => {
                    // derivEval: clear and sum every force (the first one
                    // writes `0 + f` instead of adding to a cleared block:
                    // the same bits, one pass less)
                    let view = ParticleView {
                        dim: D,
                        x,
                        v,
                        m,
                        w,
                        ids,
                        attributes,
                    };
                    let mut local = job.forces.iter().filter_map(|force| force.as_local());
                    match local.next() {
                        Some(head) => head.assign_local(&view, t, f),
                        None => f.fill(T::zero()),
                    }
                    for force in local {
                        force.apply_local(&view, t, f);
                    }
                }
                Stage::Integrate => {
                    // symplectic Euler: a = f w, then v += dt a; x += dt v
                    for (((x, v), &f), &w) in x.iter_mut().zip(v.iter_mut()).zip(f.iter()).zip(wx) {
                        symplectic_euler_update(job.dt, x, v, f * w);
                    }
                }
                Stage::Collide => {
                    let contact = Contact {
                        t: t + job.dt,
                        dt: job.dt,
                        first,
                        x_prev: None,
                        radius,
                    };
                    for collider in job.colliders {
                        let block = ContactBlock {
                            dim: D,
                            x,
                            v,
                            w,
                            f,
                            hits: hits.as_deref_mut(),
                        };
                        collider.resolve(block, &contact);
                    }
                }
                Stage::Check => {
                    // a branch-free pass; find the particle only when one is bad
                    let finite = |a: &[T]| a.iter().fold(true, |ok, c| ok & c.is_finite());
                    if !(finite(x) && finite(v)) {
                        let i = x
                            .chunks_exact(D)
                            .zip(v.chunks_exact(D))
                            .position(|(x, v)| x.iter().chain(v).any(|c| !c.is_finite()));
                        return i.map(|i| (s, i));
                    }
                }
                // stages with nothing to do are not planned
                Stage::Emit | Stage::Neighbours | Stage::Constraints | Stage::Retire => {}
            }
        }
        t += job.dt;
    }
    None
}
