//! The fused symplectic Euler kernel for systems whose forces are all
//! local (gravity, drag, fields) and whose colliders act per particle.
//!
//! Instead of one pass over all particles for each force, one for the
//! update and one per collider, each cache-sized block of particles goes
//! through all of them while it is in L1, with the force accumulators on
//! the stack. When several steps are asked for at once, a block runs all of
//! them before the next block is touched, so a large system streams through
//! memory once per call instead of once per step.
//!
//! Every particle sees exactly the operations of the plain path, in the
//! same order — forces in the order they were added, `a = f w`,
//! `v += dt a`, `x += dt v`, then each collider — so the result is bitwise
//! the same as [`World::step`](crate::World::step) would give without
//! fusion, for any block size and thread count.

use motes_ode::Real;

use crate::parallel::{BLOCK, FUSED_CHUNK as CHUNK};
use crate::{Collider, Force, ParticleView};

/// The first non-finite particle found: `(step within the call, index)`.
pub(crate) type Bad = Option<(u64, usize)>;

fn earliest(a: Bad, b: Bad) -> Bad {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, None) => a,
        (None, b) => b,
    }
}

/// Runs `steps` fused steps of `dt` from time `t0` on all particles.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<T: Real>(
    dim: usize,
    x: &mut [T],
    v: &mut [T],
    m: &[T],
    w: &[T],
    t0: T,
    dt: T,
    steps: u64,
    forces: &[Box<dyn Force<T>>],
    colliders: &[Box<dyn Collider<T>>],
) -> Bad {
    let n = w.len();
    crate::parallel::run_above(2 * CHUNK, n, |split| {
        let chunk = |k: usize, x: &mut [T], v: &mut [T], m: &[T], w: &[T]| match dim {
            2 => run_chunk::<T, 2>(k * CHUNK, x, v, m, w, t0, dt, steps, forces, colliders),
            _ => run_chunk::<T, 3>(k * CHUNK, x, v, m, w, t0, dt, steps, forces, colliders),
        };
        crate::parallel::particle_chunks(
            split,
            CHUNK,
            dim,
            x,
            v,
            (m, 1),
            (w, 1),
            chunk,
            None,
            earliest,
        )
    })
}

/// One chunk: block by block, every step of a block before the next block.
#[allow(clippy::too_many_arguments)]
fn run_chunk<T: Real, const D: usize>(
    first: usize,
    x: &mut [T],
    v: &mut [T],
    m: &[T],
    w: &[T],
    t0: T,
    dt: T,
    steps: u64,
    forces: &[Box<dyn Force<T>>],
    colliders: &[Box<dyn Collider<T>>],
) -> Bad {
    let mut f = [T::zero(); BLOCK * 3];
    let mut wx = [T::zero(); BLOCK * 3];
    let mut bad: Bad = None;
    for (b, (((x, v), m), w)) in x
        .chunks_mut(BLOCK * D)
        .zip(v.chunks_mut(BLOCK * D))
        .zip(m.chunks(BLOCK))
        .zip(w.chunks(BLOCK))
        .enumerate()
    {
        let f = &mut f[..w.len() * D];
        // inverse masses spread over the components, for a flat update loop
        let wx = &mut wx[..w.len() * D];
        for (wx, &w) in wx.chunks_exact_mut(D).zip(w) {
            wx.fill(w);
        }
        // the clock advances by repeated addition, as the plain path's does
        let mut t = t0;
        for s in 0..steps {
            if let Some(i) = step_block::<T, D>(x, v, m, w, wx, t, dt, forces, colliders, f) {
                bad = earliest(bad, Some((s, first + b * BLOCK + i)));
                break;
            }
            t += dt;
        }
    }
    bad
}

/// One symplectic Euler step and the colliders on one block; returns the
/// first particle of the block left non-finite.
#[allow(clippy::too_many_arguments)]
#[inline]
fn step_block<T: Real, const D: usize>(
    x: &mut [T],
    v: &mut [T],
    m: &[T],
    w: &[T],
    wx: &[T],
    t: T,
    dt: T,
    forces: &[Box<dyn Force<T>>],
    colliders: &[Box<dyn Collider<T>>],
    f: &mut [T],
) -> Option<usize> {
    // derivEval: clear and sum every force (the first one writes `0 + f`
    // instead of adding to a cleared block: the same bits, one pass less)
    let view = ParticleView { dim: D, x, v, m, w };
    let mut local = forces.iter().filter_map(|force| force.as_local());
    match local.next() {
        Some(first) => first.assign_local(&view, t, f),
        None => f.fill(T::zero()),
    }
    for force in local {
        force.apply_local(&view, t, f);
    }
    // symplectic Euler: a = f w; v += dt a; x += dt v
    for (((x, v), &f), &w) in x.iter_mut().zip(v.iter_mut()).zip(f.iter()).zip(wx) {
        let a = f * w;
        *v += dt * a;
        *x += dt * *v;
    }
    // Collide
    for collider in colliders {
        collider.resolve(x, v, w, f, D, dt);
    }
    // Check: a branch-free pass; find the particle only when one is bad
    let finite = |a: &[T]| a.iter().fold(true, |ok, c| ok & c.is_finite());
    if finite(x) && finite(v) {
        return None;
    }
    x.chunks_exact(D)
        .zip(v.chunks_exact(D))
        .position(|(x, v)| x.iter().chain(v).any(|c| !c.is_finite()))
}
