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
//!
//! [`run_living`] is the same kernel for a population that changes during
//! the call, when its births are known ahead: the births of every step are
//! appended before it runs, each row is stepped only from the step after
//! its birth, and the Retire stage's per-particle work (ages, the lifetime
//! test, impacts that kill, kill rules) runs in the blocks after Check,
//! marking the dead for one removal after the call.

use std::sync::atomic::{AtomicBool, Ordering};

use motes_ode::{Real, symplectic_euler_update};

use crate::collide::{Contact, ContactBlock, SweptBoxes, resolve_all};
use crate::parallel::{BLOCK, FUSED_CHUNK as CHUNK, Rows};
use crate::particles::{Attributes, Columns};
use crate::simd::{Kernel, dispatch};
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
    /// Whether a collider asks for the positions at the start of each step
    /// ([`Collider::needs_previous_positions`]): each block then keeps its
    /// own in its scratch.
    pub prev: bool,
    /// Whether a collider tests the particles' boxes over the step
    /// ([`Collider::uses_boxes`]): each block then fills them once a step,
    /// before its colliders ([`SweptBoxes`]).
    pub boxes: bool,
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
                    2 => dispatch(ChunkKernel::<T, 2> { job, rows }),
                    _ => dispatch(ChunkKernel::<T, 3> { job, rows }),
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
    /// The positions at the start of the step, for continuous colliders
    /// (untouched otherwise).
    xp: [T; BLOCK * 3],
    /// The particles' boxes over the step, by component (see
    /// [`SweptBoxes`]; untouched unless [`Job::boxes`]).
    lo: [T; BLOCK * 3],
    hi: [T; BLOCK * 3],
}

impl<T: Real> Scratch<T> {
    fn new() -> Self {
        Self {
            x: [T::zero(); BLOCK * 3],
            v: [T::zero(); BLOCK * 3],
            f: [T::zero(); BLOCK * 3],
            wx: [T::zero(); BLOCK * 3],
            xp: [T::zero(); BLOCK * 3],
            lo: [T::zero(); BLOCK * 3],
            hi: [T::zero(); BLOCK * 3],
        }
    }
}

/// [`run_chunk`] as a [`Kernel`]: compiled once per SIMD level.
struct ChunkKernel<'a, 'r, T: Real, const D: usize> {
    job: &'a Job<'a, T>,
    rows: BlockRows<'r, T>,
}

impl<T: Real, const D: usize> Kernel for ChunkKernel<'_, '_, T, D> {
    type Output = Bad;
    #[inline(always)]
    fn run<const L: u8>(self) -> Bad {
        run_chunk::<T, D>(self.job, self.rows)
    }
}

/// One chunk: block by block, every step of a block before the next block.
#[inline(always)]
fn run_chunk<T: Real, const D: usize>(job: &Job<'_, T>, rows: BlockRows<'_, T>) -> Bad {
    let mut scratch = Scratch::new();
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
            xp,
            lo,
            hi,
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
            xp: &mut xp[..w.len() * D],
            boxes: (&mut lo[..w.len() * D], &mut hi[..w.len() * D]),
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
    /// The positions at the start of the step (see [`Job::prev`]).
    xp: &'a mut [T],
    /// Room for the particles' boxes over the step (see [`Job::boxes`]).
    boxes: (&'a mut [T], &'a mut [T]),
}

/// Every step of the job on one block; returns the step and particle (in
/// the block) of the first non-finite value.
#[inline(always)]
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
        xp,
        boxes: (lo, hi),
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
                    forces_block(job, &view, t, f);
                }
                Stage::Integrate => {
                    if job.prev {
                        xp.copy_from_slice(x);
                    }
                    integrate_block(job.dt, x, v, f, wx)
                }
                Stage::Collide => {
                    let contact = Contact {
                        t: t + job.dt,
                        dt: job.dt,
                        first,
                        x_prev: job.prev.then_some(&*xp),
                        radius,
                    };
                    let boxes = job.boxes.then(|| {
                        let r = radius.map(|r| &r[first..first + w.len()]);
                        SweptBoxes::fill::<D>(&mut *lo, &mut *hi, contact.x_prev, x, r)
                    });
                    let hits = hits.as_deref_mut();
                    collide_block::<T, D>(job, &contact, (x, v, w, f), hits, boxes);
                }
                Stage::Check => {
                    if let Some(i) = first_non_finite::<T, D>(x, v) {
                        return Some((s, i));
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

/// derivEval on a block: clear and sum every force (the first one writes
/// `0 + f` instead of adding to a cleared block: the same bits, one pass
/// less) into `f` (N).
#[inline(always)]
fn forces_block<T: Real>(job: &Job<'_, T>, view: &ParticleView<'_, T>, t: T, f: &mut [T]) {
    let mut local = job.forces.iter().filter_map(|force| force.as_local());
    match local.next() {
        Some(head) => head.assign_local(view, t, f),
        None => f.fill(T::zero()),
    }
    for force in local {
        force.apply_local(view, t, f);
    }
}

/// Symplectic Euler on a block: `a = f w`, then `v += dt a`; `x += dt v`,
/// with `wx` the inverse masses (1/kg) spread over the components.
#[inline(always)]
fn integrate_block<T: Real>(dt: T, x: &mut [T], v: &mut [T], f: &[T], wx: &[T]) {
    for (((x, v), &f), &w) in x.iter_mut().zip(v.iter_mut()).zip(f).zip(wx) {
        symplectic_euler_update(dt, x, v, f * w);
    }
}

/// Every collider on a block, in the order they were added.
#[inline(always)]
fn collide_block<T: Real, const D: usize>(
    job: &Job<'_, T>,
    contact: &Contact<'_, T>,
    (x, v, w, f): (&mut [T], &mut [T], &[T], &mut [T]),
    hits: Option<&mut [T]>,
    boxes: Option<SweptBoxes<'_, T>>,
) {
    let block = ContactBlock {
        dim: D,
        x,
        v,
        w,
        f,
        hits,
        // no collider that records hits is fused
        record: None,
        boxes,
    };
    resolve_all(job.colliders, block, contact);
}

/// The first particle of a block with a non-finite position or velocity:
/// a branch-free pass, and a search only when one is bad.
#[inline(always)]
fn first_non_finite<T: Real, const D: usize>(x: &[T], v: &[T]) -> Option<usize> {
    let finite = |a: &[T]| a.iter().fold(true, |ok, c| ok & c.is_finite());
    if finite(x) && finite(v) {
        return None;
    }
    x.chunks_exact(D)
        .zip(v.chunks_exact(D))
        .position(|(x, v)| x.iter().chain(v).any(|c| !c.is_finite()))
}

/// What the living fused kernel adds to a [`Job`]: the Retire stage's
/// per-particle work inside each block, and the rows born during the call.
///
/// The rows of the call are the `n0` particles alive at its start, then
/// every birth of the call, in birth order, already appended with their
/// state at the end of the step they are born in: birth `j` (row `n0 + j`)
/// is born at the end of step `born[j]` and stepped from step
/// `born[j] + 1` on. Births are appended in step order, so in each block
/// the rows that are stepped form a prefix that grows.
pub(crate) struct LivingJob<'a> {
    /// Rows alive when the call starts.
    pub n0: usize,
    /// The step (of the call, from 0) at whose end each birth is born.
    pub born: &'a [u32],
    /// The kill rules, evaluated in `f64` after each step on the particles
    /// not dead yet.
    pub kills: &'a [crate::life::KillRule],
}

impl LivingJob<'_> {
    /// The first step in which row `i` is stepped.
    #[inline]
    fn first_step(&self, i: usize) -> u64 {
        match i.checked_sub(self.n0) {
            None => 0,
            Some(j) => u64::from(self.born[j]) + 1,
        }
    }
}

/// Where a living call's blocks start from: the positions, velocities
/// (m, m/s), ages (s) and impact counts at the start of the call (births
/// at their birth), of every row; only read.
pub(crate) struct LivingFrom<'a, T> {
    pub x: &'a [T],
    pub v: &'a [T],
    pub age: Option<&'a [T]>,
    pub hits: Option<&'a [T]>,
}

/// The rows of part of a living call: what is written (the columns, and
/// `dead`: 1 for each row that died during the call, 0 otherwise) and what
/// is read, cut alike.
struct LivingRows<'a, T> {
    first: usize,
    x: &'a mut [T],
    v: &'a mut [T],
    age: Option<&'a mut [T]>,
    hits: Option<&'a mut [T]>,
    dead: &'a mut [u8],
    from_x: &'a [T],
    from_v: &'a [T],
    from_age: Option<&'a [T]>,
    from_hits: Option<&'a [T]>,
    m: &'a [T],
    w: &'a [T],
    ids: &'a [crate::ParticleId],
    lifetime: Option<&'a [T]>,
}

impl<'a, T> LivingRows<'a, T> {
    fn len(&self) -> usize {
        self.w.len()
    }

    /// The first `k` rows, and the rest.
    fn split_at(self, k: usize, dim: usize) -> (Self, Self) {
        fn cut_opt<T>(s: Option<&mut [T]>, k: usize) -> (Option<&mut [T]>, Option<&mut [T]>) {
            s.map(|s| s.split_at_mut(k)).unzip()
        }
        let read = |s: Option<&'a [T]>| s.map(|s| s.split_at(k)).unzip();
        let (x0, x1) = self.x.split_at_mut(k * dim);
        let (v0, v1) = self.v.split_at_mut(k * dim);
        let (age0, age1) = cut_opt(self.age, k);
        let (hits0, hits1) = cut_opt(self.hits, k);
        let (dead0, dead1) = self.dead.split_at_mut(k);
        let (fx0, fx1) = self.from_x.split_at(k * dim);
        let (fv0, fv1) = self.from_v.split_at(k * dim);
        let (fa0, fa1) = read(self.from_age);
        let (fh0, fh1) = read(self.from_hits);
        let (m0, m1) = self.m.split_at(k);
        let (w0, w1) = self.w.split_at(k);
        let (i0, i1) = self.ids.split_at(k);
        let (l0, l1) = read(self.lifetime);
        (
            Self {
                first: self.first,
                x: x0,
                v: v0,
                age: age0,
                hits: hits0,
                dead: dead0,
                from_x: fx0,
                from_v: fv0,
                from_age: fa0,
                from_hits: fh0,
                m: m0,
                w: w0,
                ids: i0,
                lifetime: l0,
            },
            Self {
                first: self.first + k,
                x: x1,
                v: v1,
                age: age1,
                hits: hits1,
                dead: dead1,
                from_x: fx1,
                from_v: fv1,
                from_age: fa1,
                from_hits: fh1,
                m: m1,
                w: w1,
                ids: i1,
                lifetime: l1,
            },
        )
    }
}

/// Runs a living job on all rows, out of place: each block starts from
/// its rows of `from` and is written to the columns, and `dead` (one a
/// row) says which rows died. Every step of a block runs before the next
/// block, each row only from the step after its birth; the Retire stage's
/// per-particle work (ages, the lifetime test, impacts that kill, kill
/// rules) runs in the block after Check, and a row that dies is marked
/// and takes part in no later Retire (it is still stepped with its block,
/// as the deferred removal of the step-at-a-time route steps it, and
/// removed by the caller after the call). Returns the first non-finite
/// `(step, row)`; the caller then discards what the job wrote.
pub(crate) fn run_living<T: Real>(
    job: &Job<'_, T>,
    life: &LivingJob<'_>,
    cols: crate::particles::LivingColumns<'_, T>,
    from: LivingFrom<'_, T>,
    dead: &mut [u8],
) -> Bad {
    let crate::particles::LivingColumns {
        dim,
        x,
        v,
        m,
        w,
        ids,
        radius,
        lifetime,
        age,
        hits,
        attributes,
    } = cols;
    let n = w.len();
    let rows = LivingRows {
        first: 0,
        x,
        v,
        age,
        hits,
        dead,
        from_x: from.x,
        from_v: from.v,
        from_age: from.age,
        from_hits: from.hits,
        m,
        w,
        ids,
        lifetime,
    };
    let shared = Shared {
        job,
        life,
        radius,
        attributes,
    };
    crate::parallel::run_above(2 * CHUNK, n, |split| match dim {
        2 => living_rows::<T, 2>(&shared, rows, split),
        _ => living_rows::<T, 3>(&shared, rows, split),
    })
}

/// What every block of a living job reads whole.
struct Shared<'a, T: Real> {
    job: &'a Job<'a, T>,
    life: &'a LivingJob<'a>,
    radius: Option<&'a [T]>,
    attributes: Attributes<'a, T>,
}

/// Splits the rows in halves on chunk boundaries, over the pool when
/// `split`, down to chunks of [`CHUNK`] rows.
fn living_rows<T: Real, const D: usize>(
    s: &Shared<'_, T>,
    rows: LivingRows<'_, T>,
    split: bool,
) -> Bad {
    let n = rows.len();
    if split && n > CHUNK {
        // halves on chunk boundaries: the same blocks whatever the threads
        let k = n.div_ceil(CHUNK) / 2 * CHUNK;
        let (a, b) = rows.split_at(k, D);
        let (ra, rb) = rayon::join(
            || living_rows::<T, D>(s, a, split),
            || living_rows::<T, D>(s, b, split),
        );
        return earliest(ra, rb);
    }
    dispatch(LivingKernel::<T, D> { s, rows })
}

/// [`living_chunk`] as a [`Kernel`]: compiled once per SIMD level.
struct LivingKernel<'a, 'r, T: Real, const D: usize> {
    s: &'a Shared<'a, T>,
    rows: LivingRows<'r, T>,
}

impl<T: Real, const D: usize> Kernel for LivingKernel<'_, '_, T, D> {
    type Output = Bad;
    #[inline(always)]
    fn run<const L: u8>(self) -> Bad {
        living_chunk::<T, D>(self.s, self.rows)
    }
}

/// One block's ages, impact counts and death marks beside [`Scratch`].
struct BlockLife<T> {
    age: [T; BLOCK],
    hits: [T; BLOCK],
    dead: [u8; BLOCK],
}

/// Rows of a living job on this thread, block by block.
#[inline(always)]
fn living_chunk<T: Real, const D: usize>(s: &Shared<'_, T>, mut rows: LivingRows<'_, T>) -> Bad {
    let mut scratch = Scratch::new();
    let mut life = BlockLife {
        age: [T::zero(); BLOCK],
        hits: [T::zero(); BLOCK],
        dead: [0; BLOCK],
    };
    let mut bad: Bad = None;
    while rows.len() > 0 {
        let k = rows.len().min(BLOCK);
        let (block, rest) = rows.split_at(k, D);
        rows = rest;
        if let Some(b) = living_block::<T, D>(s, block, &mut scratch, &mut life) {
            bad = earliest(bad, Some(b));
        }
    }
    bad
}

/// Every step of a living job on one block of at most [`BLOCK`] rows;
/// returns the step and row of the first non-finite value.
#[inline(always)]
fn living_block<T: Real, const D: usize>(
    s: &Shared<'_, T>,
    rows: LivingRows<'_, T>,
    scratch: &mut Scratch<T>,
    life: &mut BlockLife<T>,
) -> Bad {
    let (job, lj) = (s.job, s.life);
    let len = rows.len();
    let first = rows.first;
    let Scratch {
        x: xb,
        v: vb,
        f,
        wx,
        xp,
        lo,
        hi,
    } = scratch;
    let (xb, vb) = (&mut xb[..len * D], &mut vb[..len * D]);
    xb.copy_from_slice(rows.from_x);
    vb.copy_from_slice(rows.from_v);
    let ageb = &mut life.age[..len];
    if let Some(a) = rows.from_age {
        ageb.copy_from_slice(a);
    }
    let hitsb = &mut life.hits[..len];
    if let Some(h) = rows.from_hits {
        hitsb.copy_from_slice(h);
    }
    let deadb = &mut life.dead[..len];
    deadb.fill(0);
    for (wx, &w) in wx[..len * D].chunks_exact_mut(D).zip(rows.w) {
        wx.fill(w);
    }
    let (has_age, has_hits) = (rows.from_age.is_some(), rows.from_hits.is_some());
    let lifetime = rows.lifetime;
    let gone = T::neg_infinity();
    // the rows stepped so far: a prefix that grows as births come due
    let mut live = 0;
    let mut t = job.t0;
    let mut bad: Bad = None;
    'steps: for step in 0..job.steps {
        if step % STOP_EVERY == 0 && job.stopped() {
            break;
        }
        while live < len && lj.first_step(first + live) <= step {
            live += 1;
        }
        if live == 0 {
            t += job.dt;
            continue;
        }
        let l = live;
        let (x, v) = (&mut xb[..l * D], &mut vb[..l * D]);
        let (f, wx) = (&mut f[..l * D], &wx[..l * D]);
        let (m, w, ids) = (&rows.m[..l], &rows.w[..l], &rows.ids[..l]);
        for stage in job.stages {
            match stage {
                Stage::Forces => {
                    let age = has_age.then_some(&ageb[..l]);
                    let view = ParticleView {
                        dim: D,
                        x,
                        v,
                        m,
                        w,
                        ids,
                        attributes: s.attributes.slice(first, first + l).with_age(age),
                    };
                    forces_block(job, &view, t, f);
                }
                Stage::Integrate => {
                    if job.prev {
                        xp[..l * D].copy_from_slice(x);
                    }
                    integrate_block(job.dt, x, v, f, wx)
                }
                Stage::Collide => {
                    let contact = Contact {
                        t: t + job.dt,
                        dt: job.dt,
                        first,
                        x_prev: job.prev.then_some(&xp[..l * D]),
                        radius: s.radius,
                    };
                    let boxes = job.boxes.then(|| {
                        let r = s.radius.map(|r| &r[first..first + l]);
                        SweptBoxes::fill::<D>(
                            &mut lo[..l * D],
                            &mut hi[..l * D],
                            contact.x_prev,
                            x,
                            r,
                        )
                    });
                    let hits = has_hits.then_some(&mut hitsb[..l]);
                    collide_block::<T, D>(job, &contact, (x, v, w, f), hits, boxes);
                }
                Stage::Check => {
                    if let Some(i) = first_non_finite::<T, D>(x, v) {
                        bad = Some((step, first + i));
                        break 'steps;
                    }
                }
                Stage::Retire => {
                    // the Retire stage's work, as `life::retire` does it:
                    // every age advances, the rows not dead yet are tested
                    if has_age {
                        for a in &mut ageb[..l] {
                            *a += job.dt;
                        }
                    }
                    let deadb = &mut deadb[..l];
                    let lifetime = lifetime.map(|lt| &lt[..l]);
                    mark_dead(
                        deadb,
                        has_age.then_some(&ageb[..l]),
                        lifetime,
                        has_hits.then_some(&hitsb[..l]),
                    );
                    if !lj.kills.is_empty() {
                        for i in 0..l {
                            let marked = lifetime.is_some_and(|lt| lt[i] == gone);
                            if deadb[i] != 0 || marked {
                                continue;
                            }
                            let mut xi = [0.0; 3];
                            let mut vi = [0.0; 3];
                            for c in 0..D {
                                xi[c] = x[i * D + c].to_f64_lossy();
                                vi[c] = v[i * D + c].to_f64_lossy();
                            }
                            let dies = lj.kills.iter().any(|k| k.kills(&xi[..D], &vi[..D]));
                            deadb[i] = u8::from(dies);
                        }
                    }
                }
                Stage::Emit | Stage::Neighbours | Stage::Constraints => {}
            }
        }
        t += job.dt;
    }
    let mut rows = rows;
    rows.x.copy_from_slice(xb);
    rows.v.copy_from_slice(vb);
    if let Some(a) = rows.age.as_deref_mut() {
        a.copy_from_slice(ageb);
    }
    if let Some(h) = rows.hits.as_deref_mut() {
        h.copy_from_slice(hitsb);
    }
    rows.dead.copy_from_slice(deadb);
    bad
}

/// Marks (1 in `dead`) the rows not marked yet that die of the Retire
/// stage's own tests: age (s) reached the lifetime (s), or a collider
/// killed them (impact count `inf`); a row whose lifetime is `−inf` died
/// before this call and is left as it is. Written without branches, one
/// loop for each set of columns present, so that the compiler can take
/// several rows at a time: it runs on every row of a block at every step.
#[inline(always)]
fn mark_dead<T: Real>(
    dead: &mut [u8],
    age: Option<&[T]>,
    lifetime: Option<&[T]>,
    hits: Option<&[T]>,
) {
    let (inf, gone) = (T::infinity(), T::neg_infinity());
    match (age, lifetime, hits) {
        (Some(age), Some(lt), Some(hits)) => {
            for (((d, &a), &lt), &h) in dead.iter_mut().zip(age).zip(lt).zip(hits) {
                *d |= u8::from(((a >= lt) | (h == inf)) & (lt != gone));
            }
        }
        (Some(age), Some(lt), None) => {
            for ((d, &a), &lt) in dead.iter_mut().zip(age).zip(lt) {
                *d |= u8::from((a >= lt) & (lt != gone));
            }
        }
        (None, Some(lt), Some(hits)) => {
            for ((d, &lt), &h) in dead.iter_mut().zip(lt).zip(hits) {
                *d |= u8::from((h == inf) & (lt != gone));
            }
        }
        (_, None, Some(hits)) => {
            for (d, &h) in dead.iter_mut().zip(hits) {
                *d |= u8::from(h == inf);
            }
        }
        (_, _, None) => {}
    }
}
