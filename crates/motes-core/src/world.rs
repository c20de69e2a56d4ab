//! The world: a [`Model`] (force objects, colliders, settings), a [`State`]
//! (the particles and the solver's carry) and a [`Workspace`] (all
//! scratch), advanced by a [`Plan`] of [`Stage`]s.

use motes_ode::{
    AdaptiveStats, DenseStep, DerivativeError, DormandPrince45, IntegratorKind, OdeError,
    OdeSystem, Real, SecondOrderSystem, Stepper, symplectic_euler_update,
};

use crate::collide::{Contact, ContactBlock, HitRecord, resolve_all};
use crate::emit::emitter::{Emitter, Progress};
use crate::force::Scratch;
use crate::life::{CallBirths, KillRule, Life, LifeScratch};
use crate::math::{check_duration, fixed_steps};
use crate::particles::{
    AGE, HIT_NORMAL, HIT_POSITION, HIT_TIME, HITS, HitColumns, LIFETIME, RADIUS,
};
use crate::{Collider, Force, MotesError, ParticleSystem};

/// Fused calls of fewer particle-steps than this (2²⁰: about 3 ms at the
/// rain's few ns a particle-step, under 0.1 s even with the turbulence of
/// the fountain, some 75 ns) run without a Ctrl-C check; longer ones are
/// watched (`World::step_fused_watched`).
const WATCHED_MIN: u64 = 1 << 20;

/// The step (as a fraction of the step rk45 truncated at an impact) the
/// colliders are told after it: see `Dynamics::after_step`.
const EVENT_CONTACT_DT: f64 = 1.0 / (1u64 << 20) as f64;

/// The stages of a step, in the order they run (as Box2D's solver stages).
/// A [`Plan`] lists the ones that have work; the others cost nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// Neighbour grids are rebuilt (none yet).
    Neighbours,
    /// The force objects are summed into the accumulators: derivEval's
    /// clear and sum. Planned on its own where the integrator needs the
    /// forces once, before its update (symplectic Euler); other
    /// integrators evaluate the forces inside [`Stage::Integrate`], as
    /// often as their method needs.
    Forces,
    /// Constraints are projected (none yet).
    Constraints,
    /// The integrator advances `[x, v]` by `dt`.
    Integrate,
    /// Colliders resolve contacts: velocity jumps, projection, friction.
    Collide,
    /// Positions and velocities are checked to be finite.
    Check,
    /// Ages advance by `dt`; particles past their lifetime, killed by a
    /// collider or named by a kill rule are removed (compacted in place);
    /// emitters that answer their deaths emit.
    Retire,
    /// Emitters add the particles born during the step (each advanced by
    /// the rest of the step from its birth time).
    Emit,
}

impl Stage {
    /// Every stage, in the order a step runs them.
    pub const ALL: [Stage; 8] = [
        Stage::Neighbours,
        Stage::Forces,
        Stage::Constraints,
        Stage::Integrate,
        Stage::Collide,
        Stage::Check,
        Stage::Retire,
        Stage::Emit,
    ];
}

/// Which kernels carry a plan's stages out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// Symplectic Euler with local forces only: each cache block of
    /// particles runs every stage of every step of a call while it is in
    /// L1 (the `fused` module).
    Fused,
    /// Symplectic Euler on a large system: the Forces stage over all
    /// particles, then the update and the colliders in parallel chunks.
    Split,
    /// Any fixed-step integrator through the solver interface: it
    /// evaluates the forces itself, as often as its method needs.
    Solver,
    /// rk45: the stages after Integrate run after each of its internal
    /// steps, from its after-step hook.
    Adaptive,
}

/// What a step does: the integrator, the route, and the stages with work,
/// in order. Made by [`World::plan`] when the forces, colliders, integrator
/// or particle count change, and kept until then.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// The integrator.
    pub integrator: IntegratorKind,
    /// The kernels.
    pub route: Route,
    stages: [Stage; 8],
    len: usize,
    /// The system was large enough to be split over threads.
    large: bool,
    /// Retire (and Emit) are planned: the population may change.
    living: bool,
}

impl Plan {
    /// The stages that run, in order.
    pub fn stages(&self) -> &[Stage] {
        &self.stages[..self.len]
    }

    /// The stages after Integrate (what rk45's after-step hook runs).
    fn after_integrate(&self) -> &[Stage] {
        let s = self.stages();
        match s.iter().position(|&x| x == Stage::Integrate) {
            Some(i) => &s[i + 1..],
            None => &[],
        }
    }
}

/// The parts of a world that do not change while it steps: the force
/// objects, the colliders, and the settings.
pub struct Model<T: Real> {
    forces: Vec<Box<dyn Force<T>>>,
    colliders: Vec<Box<dyn Collider<T>>>,
    /// Relative and absolute tolerance of rk45 (m and m/s).
    tolerances: (T, T),
    /// Whether symplectic Euler may take the fused route.
    fused: bool,
    /// Asked between blocks of steps of long calls (see [`crate::interrupt`]).
    interrupt: Option<crate::Interrupt>,
    /// The emitters, in the order they were added.
    emitters: Vec<Emitter>,
    /// The kill rules.
    kills: Vec<KillRule>,
    /// The seed of every random draw of the emitters.
    seed: u64,
    /// Emitters stop emitting (with a count of the refused births) at this
    /// many particles.
    max_particles: usize,
}

impl<T: Real> Model<T> {
    /// What the Retire and Emit stages read of the model.
    fn life(&self) -> Life<'_> {
        Life {
            emitters: &self.emitters,
            kills: &self.kills,
            seed: self.seed,
            max_particles: self.max_particles,
        }
    }
}

/// Everything that evolves: the particles (positions, velocities, masses,
/// ids, attributes, time) and the solver's carry. A complete checkpoint:
/// [`World::set_state`] with a state from [`World::state`] continues bitwise
/// as if never stopped.
#[derive(Debug, Clone)]
pub struct State<T: Real> {
    /// The particle store.
    pub particles: ParticleSystem<T>,
    /// The step size (s) rk45 tries first on its next step, once it has
    /// taken one.
    pub rk45_next_step: Option<T>,
    /// How far each emitter has got (rate births and bursts made), one per
    /// emitter; empty when there are none. A state whose list is empty
    /// while the world has emitters takes every birth due before its time
    /// as made ([`Emitter::progress_at`]).
    pub emitters: Vec<Progress>,
}

/// All scratch: the integrators' buffers, the forces' [`Scratch`], the
/// plan, and counters. Nothing in it is needed to continue a run.
pub struct Workspace<T: Real> {
    stepper: Stepper<T>,
    scratch: Vec<Scratch>,
    plan: Option<Plan>,
    /// The particle store's epoch the forces were bound at.
    bound_epoch: Option<u64>,
    /// Positions at the start of the step, for colliders that ask.
    x_prev: Vec<T>,
    /// The positions and velocities a watched fused call writes while the
    /// state's are only read (see `World::step_fused_watched`); after the
    /// call, the buffers of the state before it.
    spare: (Vec<T>, Vec<T>),
    evaluations: u64,
    /// Impacts rk45 stopped its steps at, so far, and the time (s) of the
    /// last (see [`World::events`]).
    events: (u64, Option<T>),
    /// Steps per block between interrupt checks, as the last call left it,
    /// with the particle count and integrator it was learned for.
    block: (u64, usize, IntegratorKind),
    /// The Retire and Emit stages' scratch.
    life: LifeScratch,
    /// The births and deaths of a living fused call.
    call: CallBirths,
    /// The ages and impact counts a living fused call reads while the
    /// state's are written (as `spare` for positions and velocities).
    spare_life: (Vec<T>, Vec<T>),
}

/// A particle system with its force objects and colliders: what a scene
/// builds and what [`World::step`] advances.
pub struct World<T: Real> {
    model: Model<T>,
    state: State<T>,
    work: Workspace<T>,
}

/// The particle system seen through the solver interface: state
/// `y = [x, v]` (positions of all particles, then velocities), derivative
/// `[v, f/m]`; and the stages after Integrate, for rk45's hook.
struct Dynamics<'a, T: Real> {
    p: &'a mut ParticleSystem<T>,
    forces: &'a mut [Box<dyn Force<T>>],
    scratch: &'a mut [Scratch],
    colliders: &'a [Box<dyn Collider<T>>],
    evaluations: &'a mut u64,
    /// The Retire and Emit stages' parts, for rk45's hook.
    living: Option<Living<'a>>,
}

/// What the Retire and Emit stages change besides the particles.
struct Living<'a> {
    life: Life<'a>,
    progress: &'a mut [Progress],
    scratch: &'a mut LifeScratch,
    bound_epoch: &'a mut Option<u64>,
}

/// Rebinds `forces` to the particles (by id) after the population changed.
fn rebind<T: Real>(
    p: &ParticleSystem<T>,
    forces: &mut [Box<dyn Force<T>>],
    scratch: &mut [Scratch],
    bound_epoch: &mut Option<u64>,
) -> Result<(), MotesError> {
    let view = p.view();
    for (force, scratch) in forces.iter_mut().zip(scratch.iter_mut()) {
        force.rebind(&view)?;
        force.prepare(&view, scratch);
    }
    *bound_epoch = Some(p.epoch());
    Ok(())
}

impl<T: Real> Dynamics<'_, T> {
    /// derivEval steps 1 and 2: clear the accumulators, sum every force.
    fn accumulate(&mut self) -> Result<(), DerivativeError> {
        *self.evaluations += 1;
        let t = self.p.time();
        let (view, f) = self.p.view_and_forces();
        f.fill(T::zero());
        for (force, scratch) in self.forces.iter().zip(self.scratch.iter_mut()) {
            if let Err(e) = force.apply(&view, t, f, scratch) {
                let e = match e {
                    e @ MotesError::Force { .. } => e,
                    other => MotesError::Force {
                        force: force.name(),
                        t: t.to_f64_lossy(),
                        source: Box::new(other),
                    },
                };
                return Err(Box::new(e));
            }
        }
        Ok(())
    }

    /// Runs `stages` (those after Integrate) after a step of `dt` (s);
    /// returns whether they changed the state. After a step that rk45
    /// stopped at an impact (`at_event`) the colliders are told a step of
    /// `dt / 2²⁰`: the resting-contact threshold (three steps' pressing
    /// speed) must not turn the located impact into a rest however long
    /// rk45's step was, while particles resting in contact elsewhere (whose
    /// approach speed is rounding's, some 1e-8 of a step's pressing speed)
    /// stay at rest and count no impact.
    fn after_step(
        &mut self,
        stages: &[Stage],
        dt: T,
        x_prev: Option<&[T]>,
        at_event: bool,
    ) -> Result<bool, MotesError> {
        let mut changed = false;
        let epoch = self.p.epoch();
        let contact_dt = if at_event {
            dt * T::lit(EVENT_CONTACT_DT)
        } else {
            dt
        };
        for stage in stages {
            match stage {
                Stage::Collide => {
                    changed |= collide(self.p, self.colliders, contact_dt, x_prev) > 0
                }
                Stage::Check => check(self.p)?,
                Stage::Retire => {
                    if let Some(l) = &mut self.living {
                        crate::life::retire(self.p, dt, &l.life, l.scratch, false)?;
                    }
                }
                Stage::Emit => {
                    if let Some(l) = &mut self.living {
                        crate::life::emit(self.p, &l.life, l.progress, l.scratch)?;
                    }
                }
                _ => {}
            }
        }
        if self.p.epoch() != epoch {
            changed = true;
            if let Some(l) = &mut self.living {
                rebind(self.p, self.forces, self.scratch, l.bound_epoch)?;
            }
        }
        Ok(changed)
    }
}

impl<T: Real> Dynamics<'_, T> {
    /// The earliest impact on rk45's accepted `step` of any particle with
    /// any collider that [locates events](Collider::locates_events), as the
    /// fraction of the step; particles are searched in parallel chunks
    /// (the earliest of the chunks' earliest: the same for any split).
    fn first_event(&self, step: &DenseStep<'_, T>) -> Option<T> {
        let p = &*self.p;
        let d = p.dim();
        let n = p.len();
        let radius = p.attribute(RADIUS);
        let w = p.inv_masses();
        let colliders = self.colliders;
        let earliest = |a: Option<T>, b: Option<T>| match (a, b) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, None) => a,
            (None, b) => b,
        };
        let chunk = |range: std::ops::Range<usize>| {
            let mut best: Option<T> = None;
            for i in range {
                if w[i] == T::zero() {
                    continue; // pinned: does not move
                }
                let r = radius.map_or(T::zero(), |r| r[i]);
                let path = |theta: T, x: &mut [T]| step.dense_range(theta, i * d, x);
                for c in colliders.iter().filter(|c| c.locates_events()) {
                    let before = best.unwrap_or(T::one());
                    best = earliest(best, c.time_of_impact_along(d, r, &path, before));
                }
            }
            best
        };
        const CHUNK: usize = 1024;
        crate::parallel::run_above(4 * CHUNK, n, |split| {
            if split {
                use rayon::prelude::*;
                (0..n.div_ceil(CHUNK))
                    .into_par_iter()
                    .map(|k| chunk(k * CHUNK..((k + 1) * CHUNK).min(n)))
                    .reduce(|| None, earliest)
            } else {
                chunk(0..n)
            }
        })
    }
}

impl<T: Real> OdeSystem<T> for Dynamics<'_, T> {
    fn dim(&self) -> usize {
        2 * self.p.positions().len()
    }
    fn get_state(&self, y: &mut [T]) {
        let (yx, yv) = y.split_at_mut(self.p.positions().len());
        yx.copy_from_slice(self.p.positions());
        yv.copy_from_slice(self.p.velocities());
    }
    fn set_state(&mut self, y: &[T]) {
        let c = self.p.columns_mut(false);
        let (yx, yv) = y.split_at(c.x.len());
        c.x.copy_from_slice(yx);
        c.v.copy_from_slice(yv);
    }
    fn derivative(&mut self, dydt: &mut [T]) -> Result<(), DerivativeError> {
        self.accumulate()?;
        // derivEval step 3: gather [v, f/m]
        let d = self.p.dim();
        let (dx, dv) = dydt.split_at_mut(self.p.positions().len());
        dx.copy_from_slice(self.p.velocities());
        let (f, w) = (self.p.forces(), self.p.inv_masses());
        for ((a, f), &w) in dv.chunks_exact_mut(d).zip(f.chunks_exact(d)).zip(w) {
            for (a, &f) in a.iter_mut().zip(f) {
                *a = f * w;
            }
        }
        Ok(())
    }
    fn time(&self) -> T {
        self.p.time()
    }
    fn set_time(&mut self, t: T) {
        self.p.set_time(t);
    }
}

impl<T: Real> SecondOrderSystem<T> for Dynamics<'_, T> {
    fn acceleration_depends_on_velocity(&self) -> bool {
        self.forces.iter().any(|f| f.depends_on_velocity())
    }

    fn split_state_mut(&mut self) -> (&mut [T], &mut [T]) {
        let c = self.p.columns_mut(false);
        (c.x, c.v)
    }
    fn acceleration(&mut self, a: &mut [T]) -> Result<(), DerivativeError> {
        self.accumulate()?;
        let d = self.p.dim();
        let (f, w) = (self.p.forces(), self.p.inv_masses());
        for ((a, f), &w) in a.chunks_exact_mut(d).zip(f.chunks_exact(d)).zip(w) {
            for (a, &f) in a.iter_mut().zip(f) {
                *a = f * w;
            }
        }
        Ok(())
    }
}

/// The world seen through the solver interface: its particles, the model's
/// forces and colliders, the forces' scratch and the evaluation counter.
fn dynamics<'a, T: Real>(
    p: &'a mut ParticleSystem<T>,
    model: &'a mut Model<T>,
    scratch: &'a mut [Scratch],
    evaluations: &'a mut u64,
) -> Dynamics<'a, T> {
    Dynamics {
        p,
        forces: &mut model.forces,
        scratch,
        colliders: &model.colliders,
        evaluations,
        living: None,
    }
}

/// The Collide stage after a step of `dt` (s); returns how many particles
/// the colliders changed. Colliders act per particle, so large systems
/// resolve in parallel chunks.
fn collide<T: Real>(
    p: &mut ParticleSystem<T>,
    colliders: &[Box<dyn Collider<T>>],
    dt: T,
    x_prev: Option<&[T]>,
) -> usize {
    if colliders.is_empty() {
        return 0;
    }
    if colliders.iter().any(|c| c.records_hits())
        && let Some(mut record) = p.take_hit_columns()
    {
        let changed = collide_recording(p, colliders, dt, x_prev, &mut record);
        p.put_hit_columns(record);
        if let Some(changed) = changed {
            return changed;
        }
    }
    let t = p.time();
    let n = p.len();
    let c = p.columns_mut(true);
    let (d, radius) = (c.dim, c.radius);
    let ch = crate::parallel::CHUNK;
    let resolve =
        |k: usize, x: &mut [T], v: &mut [T], hits: Option<&mut [T]>, w: &[T], f: &[T]| -> usize {
            let contact = Contact {
                t,
                dt,
                first: k * ch,
                x_prev: x_prev.map(|xp| &xp[k * ch * d..]),
                radius,
            };
            let block = ContactBlock {
                dim: d,
                x,
                v,
                w,
                f,
                hits,
                record: None,
                boxes: None,
            };
            resolve_all(colliders, block, &contact)
        };
    let rows = c.rows();
    crate::parallel::run(n, |split| {
        crate::parallel::particle_chunks(split, ch, rows, resolve, (0, |a, b| a + b))
    })
}

/// The Collide stage of [`collide`] with the hit record's columns
/// (`record`, taken out of the store) cut into the same chunks as the
/// others, for colliders that record hits; `None` (nothing done) when the
/// system keeps no impact counts.
fn collide_recording<T: Real>(
    p: &mut ParticleSystem<T>,
    colliders: &[Box<dyn Collider<T>>],
    dt: T,
    x_prev: Option<&[T]>,
    record: &mut HitColumns<T>,
) -> Option<usize> {
    let t = p.time();
    let n = p.len();
    let c = p.columns_mut(true);
    let (d, radius) = (c.dim, c.radius);
    let (x, v, w, f, hits) = (c.x, c.v, c.w, c.f, c.hits?);
    let HitColumns {
        time,
        position,
        normal,
    } = record;
    let ch = crate::parallel::CHUNK;
    let resolve = |k: usize,
                   x: &mut [T],
                   v: &mut [T],
                   hits: &mut [T],
                   time: &mut [T],
                   position: &mut [T],
                   normal: &mut [T],
                   w: &[T],
                   f: &[T]|
     -> usize {
        let contact = Contact {
            t,
            dt,
            first: k * ch,
            x_prev: x_prev.map(|xp| &xp[k * ch * d..]),
            radius,
        };
        let block = ContactBlock {
            dim: d,
            x,
            v,
            w,
            f,
            hits: Some(hits),
            record: Some(HitRecord {
                time,
                position,
                normal,
            }),
            boxes: None,
        };
        resolve_all(colliders, block, &contact)
    };
    // every column cut into chunks of `ch` particles, with `$mut` and `$ref`
    // (serial or parallel chunks)
    macro_rules! chunked {
        ($mut:ident, $ref:ident) => {
            x.$mut(ch * d)
                .zip(v.$mut(ch * d))
                .zip(hits.$mut(ch))
                .zip(time.$mut(ch))
                .zip(position.$mut(ch * d))
                .zip(normal.$mut(ch * d))
                .zip(w.$ref(ch))
                .zip(f.$ref(ch * d))
                .enumerate()
                .map(|(k, (((((((x, v), h), tm), ps), nm), w), f))| {
                    resolve(k, x, v, h, tm, ps, nm, w, f)
                })
                .sum::<usize>()
        };
    }
    Some(crate::parallel::run(n, |split| {
        if split {
            use rayon::prelude::*;
            chunked!(par_chunks_mut, par_chunks)
        } else {
            chunked!(chunks_mut, chunks)
        }
    }))
}

/// Gives the particles the attributes `collider` writes: the impact
/// counts ([`HITS`]) when it counts, and the hit record ([`HIT_TIME`],
/// `-inf` before any hit; [`HIT_POSITION`] and [`HIT_NORMAL`], zeros) when
/// it records.
fn prepare_collider<T: Real>(
    p: &mut ParticleSystem<T>,
    collider: &dyn Collider<T>,
) -> Result<(), MotesError> {
    if collider.counts_hits() {
        p.add_attribute(HITS, T::zero())?;
    }
    if collider.records_hits() {
        let zeros = [T::zero(); 3];
        p.add_attribute(HIT_TIME, T::neg_infinity())?;
        p.add_attribute_wide(HIT_POSITION, &zeros[..p.dim()])?;
        p.add_attribute_wide(HIT_NORMAL, &zeros[..p.dim()])?;
    }
    Ok(())
}

/// The Check stage.
fn check<T: Real>(p: &ParticleSystem<T>) -> Result<(), MotesError> {
    match p.first_non_finite() {
        None => Ok(()),
        Some(particle) => Err(MotesError::NonFiniteState {
            particle,
            t: p.time().to_f64_lossy(),
        }),
    }
}

impl<T: Real> World<T> {
    /// A world with the given particles and no forces or colliders.
    pub fn new(particles: ParticleSystem<T>) -> Self {
        Self {
            model: Model {
                forces: Vec::new(),
                colliders: Vec::new(),
                tolerances: (
                    T::lit(DormandPrince45::<T>::DEFAULT_RTOL),
                    T::lit(DormandPrince45::<T>::DEFAULT_ATOL),
                ),
                fused: true,
                interrupt: None,
                emitters: Vec::new(),
                kills: Vec::new(),
                seed: 0,
                max_particles: crate::life::default_max_particles(),
            },
            state: State {
                particles,
                rk45_next_step: None,
                emitters: Vec::new(),
            },
            work: Workspace {
                stepper: Stepper::default(),
                scratch: Vec::new(),
                plan: None,
                bound_epoch: None,
                x_prev: Vec::new(),
                spare: (Vec::new(), Vec::new()),
                evaluations: 0,
                events: (0, None),
                block: (1, 0, IntegratorKind::SymplecticEuler),
                life: LifeScratch::default(),
                call: CallBirths::default(),
                spare_life: (Vec::new(), Vec::new()),
            },
        }
    }

    /// The particle store.
    pub fn particles(&self) -> &ParticleSystem<T> {
        &self.state.particles
    }

    /// The particle store, writable. Particles added or removed here are
    /// found again by the forces that name them (by id) before the next
    /// evaluation.
    pub fn particles_mut(&mut self) -> &mut ParticleSystem<T> {
        &mut self.state.particles
    }

    /// A complete checkpoint: the particles and the solver's carry.
    pub fn state(&self) -> State<T> {
        self.state.clone()
    }

    /// Restores a checkpoint from [`state`](Self::state) (of this world or
    /// one built the same way); the forces find their particles again by id.
    /// A state with no emitter progress takes every birth due before its
    /// time as made; one with progress must have one per emitter.
    pub fn set_state(&mut self, mut state: State<T>) -> Result<(), MotesError> {
        let dim = self.state.particles.dim();
        if state.particles.dim() != dim {
            return Err(MotesError::Shape {
                what: "state".into(),
                expected: format!("a {dim}-D state"),
                got: format!("a {}-D one", state.particles.dim()),
            });
        }
        if let Some(h) = state.rk45_next_step
            && !(h > T::zero() && h.is_finite())
        {
            return Err(MotesError::Ode(OdeError::InvalidStepSize {
                dt: h.to_f64_lossy(),
            }));
        }
        let emitters = &self.model.emitters;
        if state.emitters.is_empty() {
            let t = state.particles.time().to_f64_lossy();
            state.emitters = emitters.iter().map(|e| e.progress_at(t)).collect();
        } else if state.emitters.len() != emitters.len() {
            return Err(MotesError::Shape {
                what: "state emitter progress".into(),
                expected: format!("({},) (one per emitter) or none", emitters.len()),
                got: format!("({},)", state.emitters.len()),
            });
        }
        // what the model's emitters and colliders write must be there
        for e in emitters {
            e.prepare(&mut state.particles)?;
        }
        for c in &self.model.colliders {
            prepare_collider(&mut state.particles, c.as_ref())?;
        }
        // the columns copied into the buffers the system has (their room
        // kept: see `assign_from`), the rest of the state taken whole
        let State {
            particles,
            rk45_next_step,
            emitters,
        } = state;
        self.state.particles.assign_from(particles);
        self.state.rk45_next_step = rk45_next_step;
        self.state.emitters = emitters;
        self.work.bound_epoch = None;
        self.work.plan = None;
        self.work.stepper.invalidate();
        // the forces find their particles now (not at the next step), so
        // that what they report (the springs) is already the state's
        self.sync()
    }

    /// Removes the particles at `indices`; springs to them are dropped, and
    /// every other force keeps its particles (by id).
    pub fn remove_particles(
        &mut self,
        indices: &[i64],
    ) -> Result<crate::particles::Remap, MotesError> {
        let remap = self.state.particles.remove_particles(indices)?;
        self.sync()?;
        Ok(remap)
    }

    /// Rebinds the forces when particles were added or removed since they
    /// were bound (they find their particles by id).
    fn sync(&mut self) -> Result<(), MotesError> {
        let epoch = self.state.particles.epoch();
        if self.work.bound_epoch == Some(epoch) {
            return Ok(());
        }
        let view = self.state.particles.view();
        for (force, scratch) in self.model.forces.iter_mut().zip(&mut self.work.scratch) {
            force.rebind(&view)?;
            force.prepare(&view, scratch);
        }
        self.work.bound_epoch = Some(epoch);
        self.work.plan = None;
        self.work.stepper.invalidate();
        Ok(())
    }

    /// Adds a force object after checking it against the particles (and
    /// completing what it takes from the current state, such as spring rest
    /// lengths). Returns its index.
    pub fn add_force(&mut self, mut force: Box<dyn Force<T>>) -> Result<usize, MotesError> {
        self.sync()?;
        let view = self.state.particles.view();
        force.bind(&view)?;
        let mut scratch = Scratch::default();
        force.prepare(&view, &mut scratch);
        self.model.forces.push(force);
        self.work.scratch.push(scratch);
        self.work.plan = None;
        Ok(self.model.forces.len() - 1)
    }

    /// Replaces the force at `index` with another (checked like a new one),
    /// for parameters changed while a simulation runs. Returns the old one.
    pub fn set_force(
        &mut self,
        index: usize,
        mut force: Box<dyn Force<T>>,
    ) -> Result<Box<dyn Force<T>>, MotesError> {
        check_index("force index", index, self.model.forces.len(), "forces")?;
        self.sync()?;
        let view = self.state.particles.view();
        force.bind(&view)?;
        let mut scratch = Scratch::default();
        force.prepare(&view, &mut scratch);
        self.work.stepper.invalidate();
        self.work.scratch[index] = scratch;
        self.work.plan = None;
        Ok(std::mem::replace(&mut self.model.forces[index], force))
    }

    /// Removes and returns the force at `index`; later forces move down one.
    pub fn remove_force(&mut self, index: usize) -> Result<Box<dyn Force<T>>, MotesError> {
        check_index("force index", index, self.model.forces.len(), "forces")?;
        self.work.stepper.invalidate();
        self.work.scratch.remove(index);
        self.work.plan = None;
        Ok(self.model.forces.remove(index))
    }

    /// Replaces the collider at `index` (checked like a new one).
    pub fn set_collider(
        &mut self,
        index: usize,
        mut collider: Box<dyn Collider<T>>,
    ) -> Result<(), MotesError> {
        check_index(
            "collider index",
            index,
            self.model.colliders.len(),
            "colliders",
        )?;
        collider.bind(self.state.particles.dim())?;
        prepare_collider(&mut self.state.particles, collider.as_ref())?;
        self.model.colliders[index] = collider;
        self.work.plan = None;
        Ok(())
    }

    /// Adds a collider after checking its dimension. Returns its index. A
    /// collider that counts impacts or kills gives the particles the
    /// [`HITS`] attribute (and the world retires the particles it kills);
    /// one that records hits, the hit attributes too ([`HIT_TIME`],
    /// [`HIT_POSITION`], [`HIT_NORMAL`]).
    pub fn add_collider(
        &mut self,
        mut collider: Box<dyn Collider<T>>,
    ) -> Result<usize, MotesError> {
        collider.bind(self.state.particles.dim())?;
        prepare_collider(&mut self.state.particles, collider.as_ref())?;
        self.model.colliders.push(collider);
        self.work.plan = None;
        Ok(self.model.colliders.len() - 1)
    }

    /// Adds an emitter (made for this world's dimension); returns its
    /// index. The particles get the attributes it writes (age, lifetime,
    /// emitter, and radius, colour and its own ones when it sets them), and
    /// it starts with every birth due before the current time made.
    pub fn add_emitter(&mut self, emitter: Emitter) -> Result<usize, MotesError> {
        let dim = self.state.particles.dim();
        crate::math::check_dim("Emitter position", emitter.dim(), dim)?;
        if let Some(mesh) = emitter.needs_mesh() {
            return Err(MotesError::parameter(
                "Emitter source",
                format!(
                    "'{mesh}' needs a mesh (add_emitter(..., mesh_points=...) or mesh_vertices= and mesh_triangles=)"
                ),
                mesh,
            ));
        }
        if let Some(crate::DeathSource::Emitter(k)) = emitter.death_source()
            && *k > self.model.emitters.len()
        {
            return Err(MotesError::parameter(
                "Emitter on_death_of",
                format!(
                    "names emitter {k}, but there are {} (an emitter may answer its own deaths)",
                    self.model.emitters.len()
                ),
                *k,
            ));
        }
        emitter.prepare(&mut self.state.particles)?;
        let t = self.state.particles.time().to_f64_lossy();
        if self.state.emitters.len() != self.model.emitters.len() {
            self.state.emitters = self
                .model
                .emitters
                .iter()
                .map(|e| e.progress_at(t))
                .collect();
        }
        self.state.emitters.push(emitter.progress_at(t));
        self.model.emitters.push(emitter);
        self.work.plan = None;
        Ok(self.model.emitters.len() - 1)
    }

    /// The emitters, in the order they were added.
    pub fn emitters(&self) -> &[Emitter] {
        &self.model.emitters
    }

    /// Adds a kill rule (of this world's dimension); returns its index.
    pub fn add_kill_rule(&mut self, rule: KillRule) -> Result<usize, MotesError> {
        crate::math::check_dim("Kill", rule.dim(), self.state.particles.dim())?;
        self.model.kills.push(rule);
        self.work.plan = None;
        Ok(self.model.kills.len() - 1)
    }

    /// The kill rules, in the order they were added.
    pub fn kill_rules(&self) -> &[KillRule] {
        &self.model.kills
    }

    /// Sets the seed of the emitters' random draws.
    pub fn set_seed(&mut self, seed: u64) {
        self.model.seed = seed;
    }
    /// The seed of the emitters' random draws.
    pub fn seed(&self) -> u64 {
        self.model.seed
    }

    /// Sets the particle count at which emitters stop emitting (the births
    /// past it are refused and counted by [`dropped`](Self::dropped)).
    pub fn set_max_particles(&mut self, max: usize) {
        self.model.max_particles = max;
    }
    /// The particle count at which emitters stop emitting (default
    /// [`default_max_particles`](crate::default_max_particles)).
    pub fn max_particles(&self) -> usize {
        self.model.max_particles
    }
    /// Births refused because the system was at
    /// [`max_particles`](Self::max_particles), since the world was made.
    pub fn dropped(&self) -> u64 {
        self.work.life.dropped
    }

    /// The force objects, in the order they were added.
    pub fn forces(&self) -> &[Box<dyn Force<T>>] {
        &self.model.forces
    }

    /// The colliders, in the order they were added.
    pub fn colliders(&self) -> &[Box<dyn Collider<T>>] {
        &self.model.colliders
    }

    /// Derivative evaluations so far (each sums every force once).
    pub fn evaluations(&self) -> u64 {
        self.work.evaluations
    }

    /// Impacts rk45 has stopped its internal steps at so far (with
    /// colliders whose detection is continuous: see [`step`](Self::step)).
    pub fn events(&self) -> u64 {
        self.work.events.0
    }

    /// The time (s) of the last impact rk45 stopped a step at: the clock of
    /// the truncated step, where the particle met the collider.
    pub fn last_event_time(&self) -> Option<T> {
        self.work.events.1
    }

    /// The step size (s) rk45 will try first on its next step, once it has
    /// taken one. Part of the [`State`].
    pub fn rk45_next_step(&self) -> Option<T> {
        self.state.rk45_next_step
    }

    /// Restores the step size rk45 tries next (s), from a checkpoint.
    pub fn set_rk45_next_step(&mut self, h: Option<T>) -> Result<(), MotesError> {
        if let Some(h) = h
            && !(h > T::zero() && h.is_finite())
        {
            return Err(MotesError::Ode(OdeError::InvalidStepSize {
                dt: h.to_f64_lossy(),
            }));
        }
        self.state.rk45_next_step = h;
        Ok(())
    }

    /// Sets the tolerances of rk45 (relative, and absolute in m and m/s).
    pub fn set_tolerances(&mut self, rtol: T, atol: T) -> Result<(), MotesError> {
        DormandPrince45::new(rtol, atol).map_err(MotesError::Ode)?;
        self.model.tolerances = (rtol, atol);
        Ok(())
    }

    /// The tolerances of rk45 (relative, absolute).
    pub fn tolerances(&self) -> (T, T) {
        self.model.tolerances
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> T {
        self.state.particles.kinetic_energy()
    }

    /// The forces without a potential ([`Force::has_potential`]): their
    /// index and name. Their work is not in
    /// [`potential_energy`](World::potential_energy), so kinetic plus
    /// potential energy is not conserved while they act.
    pub fn forces_without_potential(&self) -> Vec<(usize, String)> {
        self.model
            .forces
            .iter()
            .enumerate()
            .filter(|(_, f)| !f.has_potential())
            .map(|(i, f)| (i, f.name()))
            .collect()
    }

    /// Potential energy (J) of the forces that have one (gravity, springs,
    /// attractors, n-body gravity, the mouse spring); the others
    /// ([`forces_without_potential`](World::forces_without_potential)) add
    /// nothing.
    pub fn potential_energy(&mut self) -> Result<T, MotesError> {
        self.sync()?;
        let view = self.state.particles.view();
        Ok(self
            .model
            .forces
            .iter()
            .map(|f| f.potential_energy(&view))
            .sum())
    }

    /// Total momentum (kg·m/s).
    pub fn momentum(&self) -> Vec<T> {
        self.state.particles.momentum()
    }

    /// Sums every force at the current state and time, without stepping:
    /// the total force (N) on each particle, `n × dim`. (What a step leaves
    /// in the accumulators depends on its route: the fused kernel keeps
    /// them on the stack, a multi-stage integrator's last evaluation is not
    /// at the new state; so they are read through this only.)
    pub fn compute_forces(&mut self) -> Result<&[T], MotesError> {
        self.sync()?;
        self.dynamics()
            .accumulate()
            .map_err(|e| MotesError::from(OdeError::Derivative { t: 0.0, source: e }))?;
        Ok(self.state.particles.forces())
    }

    fn dynamics(&mut self) -> Dynamics<'_, T> {
        dynamics(
            &mut self.state.particles,
            &mut self.model,
            &mut self.work.scratch,
            &mut self.work.evaluations,
        )
    }

    /// Installs (or removes) the check that long calls ask between blocks
    /// of steps, about every [`POLL_INTERVAL`](crate::POLL_INTERVAL); when
    /// it returns `true` they stop with [`MotesError::Interrupted`], the
    /// state that of the last completed step.
    pub fn set_interrupt(&mut self, check: Option<crate::Interrupt>) {
        self.model.interrupt = check;
    }

    /// Turns the fused kernel on (the default) or off. Both give bitwise the
    /// same result; off is for testing and profiling.
    pub fn set_fused(&mut self, on: bool) {
        self.model.fused = on;
        self.work.plan = None;
    }

    /// The plan of a step with `kind` for the current forces, colliders and
    /// particle count: made when one of them changed, kept otherwise.
    pub fn plan(&mut self, kind: IntegratorKind) -> Plan {
        let large = self.state.particles.len() >= crate::parallel::PARALLEL_MIN;
        let living = self.living();
        if let Some(p) = self.work.plan
            && p.integrator == kind
            && p.large == large
            && p.living == living
        {
            return p;
        }
        let m = &self.model;
        let symplectic = kind == IntegratorKind::SymplecticEuler;
        // the fused kernel's blocks keep their start positions (for
        // continuous colliders), but carry no hit records
        let records = m.colliders.iter().any(|c| c.records_hits());
        let route = if kind == IntegratorKind::Rk45 {
            Route::Adaptive
        } else if symplectic
            && m.fused
            && !records
            && m.forces.iter().all(|f| f.as_local().is_some())
        {
            Route::Fused
        } else if symplectic && large {
            Route::Split
        } else {
            Route::Solver
        };
        let mut stages = [Stage::Check; 8];
        let mut len = 0;
        for stage in Stage::ALL {
            let planned = match stage {
                // nothing meets neighbours or constrains yet
                Stage::Neighbours | Stage::Constraints => false,
                Stage::Retire => living,
                Stage::Emit => m.emitters.iter().any(|e| !e.emits_on_death()),
                Stage::Forces => matches!(route, Route::Fused | Route::Split),
                Stage::Integrate | Stage::Check => true,
                Stage::Collide => !m.colliders.is_empty(),
            };
            if planned {
                stages[len] = stage;
                len += 1;
            }
        }
        let plan = Plan {
            integrator: kind,
            route,
            stages,
            len,
            large,
            living,
        };
        self.work.plan = Some(plan);
        plan
    }

    /// Whether the population may change in a step: emitters, kill rules,
    /// colliders that kill, or particles that age.
    fn living(&self) -> bool {
        let m = &self.model;
        let p = &self.state.particles;
        !m.emitters.is_empty()
            || !m.kills.is_empty()
            || p.attribute(AGE).is_some()
            || p.attribute(LIFETIME).is_some()
            || p.attribute(HITS).is_some()
    }

    /// Advances the world by `steps` steps of `dt` (s) with `kind`, each
    /// the stages of [`plan`](Self::plan) in order (rk45 covers `dt` with as
    /// many internal steps as its tolerance needs, and runs the stages
    /// after Integrate after each of them). On an error the step in flight
    /// is undone where the integrator can (a failing force), or the state is
    /// left as the failing step made it (non-finite values, reported with
    /// the particle).
    ///
    /// More than [`MAX_STEPS`](crate::MAX_STEPS) steps are refused up
    /// front; long calls ask the [interrupt check](Self::set_interrupt)
    /// between blocks of steps (the same bits as one call).
    pub fn step(&mut self, dt: T, kind: IntegratorKind, steps: u64) -> Result<(), MotesError> {
        if !(dt > T::zero() && dt.is_finite()) {
            return Err(MotesError::Ode(OdeError::InvalidStepSize {
                dt: dt.to_f64_lossy(),
            }));
        }
        crate::interrupt::check_steps(steps as f64, "steps")?;
        self.sync()?;
        // the state may have been edited since the last call
        self.work.stepper.invalidate();
        let plan = self.plan(kind);
        let check = self.model.interrupt;
        let n = self.state.particles.len();
        if plan.route == Route::Fused && !plan.living {
            // one pass over memory per call, as without a check: a long
            // call is watched from this thread instead of cut into blocks
            return match check {
                Some(check) if steps > 1 && (n as u64).saturating_mul(steps) >= WATCHED_MIN => {
                    self.step_fused_watched(&plan, dt, steps, check)
                }
                _ => self.step_fused(&plan, dt, steps, None, None),
            };
        }
        if plan.route == Route::Fused && self.model.emitters.iter().all(|e| !e.emits_on_death()) {
            // births known ahead: many steps in one pass over memory
            return self.step_living(&plan, dt, steps, check);
        }
        let mut block = match self.work.block {
            (b, m, k) if m == n && k == kind => b,
            _ => 1,
        };
        let this = std::cell::RefCell::new(&mut *self);
        let mut result = crate::interrupt::in_blocks(
            steps,
            check,
            &mut block,
            |k| {
                let mut w = this.borrow_mut();
                for _ in 0..k {
                    w.run_stages(&plan, dt, None)?;
                }
                Ok(())
            },
            || this.borrow().state.particles.time().to_f64_lossy(),
        );
        self.work.block = (block, n, kind);
        if let Err(e) = self.flush_dead()
            && result.is_ok()
        {
            result = Err(e);
        }
        result
    }

    /// Removes the dead whose removal the fused route deferred (at the end
    /// of every call: what callers see never holds them).
    fn flush_dead(&mut self) -> Result<(), MotesError> {
        if crate::life::flush(&mut self.state.particles, &mut self.work.life) {
            self.work.stepper.invalidate();
            self.sync()?;
        }
        Ok(())
    }

    /// A long fused call that stops on `check`: the kernel runs on a
    /// thread of its own, in one pass over memory as without a check,
    /// while this thread (the caller's: Python's signal handlers run only
    /// there) asks `check` every [`POLL_INTERVAL`](crate::POLL_INTERVAL).
    ///
    /// The kernel runs out of place: it reads the positions and velocities
    /// of the state and writes the workspace's spare buffers, which then
    /// become the state's (the old ones become the spare: nothing is
    /// copied, and a world stepped again allocates nothing). On a stop the
    /// kernel's blocks stop within [`STOP_EVERY`](crate::fused::STOP_EVERY)
    /// steps and what they wrote is dropped: the state is as before the
    /// call.
    fn step_fused_watched(
        &mut self,
        plan: &Plan,
        dt: T,
        steps: u64,
        check: crate::Interrupt,
    ) -> Result<(), MotesError> {
        use std::sync::atomic::{AtomicBool, Ordering};
        let t0 = self.state.particles.time();
        let evaluations = self.work.evaluations;
        let len = self.state.particles.positions().len();
        let mut spare = std::mem::take(&mut self.work.spare);
        for buffer in [&mut spare.0, &mut spare.1] {
            if buffer.len() != len {
                *buffer = zeroed::<T>(len)?;
            }
        }
        // the spare becomes the state's; the kernel starts from the old one
        self.state.particles.swap_motion(&mut spare.0, &mut spare.1);
        let stop = AtomicBool::new(false);
        let this = &mut *self;
        let from = (&spare.0[..], &spare.1[..]);
        let result = watched(check, &stop, || {
            this.step_fused(plan, dt, steps, Some(&stop), Some(from))
        });
        let result = if stop.load(Ordering::Relaxed) {
            // the state before the call is the spare's: swap it back
            self.state.particles.swap_motion(&mut spare.0, &mut spare.1);
            self.state.particles.set_time(t0);
            self.work.evaluations = evaluations;
            Err(MotesError::Interrupted {
                t: t0.to_f64_lossy(),
            })
        } else {
            result
        };
        self.work.spare = spare;
        result
    }

    /// A living call on the fused route whose births are known ahead
    /// (no emitter answers deaths): passes of many steps each
    /// (`World::living_pass`), the interrupt check asked between them
    /// and, in long passes, during them.
    fn step_living(
        &mut self,
        plan: &Plan,
        dt: T,
        steps: u64,
        check: Option<crate::Interrupt>,
    ) -> Result<(), MotesError> {
        if self.state.emitters.len() != self.model.emitters.len() {
            let t = self.state.particles.time().to_f64_lossy();
            self.state.emitters = self
                .model
                .emitters
                .iter()
                .map(|e| e.progress_at(t))
                .collect();
        }
        let mut done = 0;
        while done < steps {
            if done > 0 && check.is_some_and(|c| c()) {
                return Err(MotesError::Interrupted {
                    t: self.state.particles.time().to_f64_lossy(),
                });
            }
            done += self.living_pass(plan, dt, steps - done, check)?;
        }
        Ok(())
    }

    /// One pass of a living fused call: up to `steps` steps of `dt` (s)
    /// with every block running all of them while it is in L1. Returns the
    /// steps taken.
    ///
    /// The pass's births are scheduled and drawn first (`life::plan_pass`,
    /// none of them refused by the particle limit; where that cannot be
    /// promised, one step of the step-at-a-time route instead) and
    /// appended with their state at the end of their step; each row is
    /// then stepped from the step after its birth, and the Retire stage's
    /// per-particle work runs in the blocks, marking the dead, which are
    /// removed once after the pass. Births append and removal keeps order,
    /// so the layout, ids and every value are those of the step-at-a-time
    /// route: the survivors in order, then the surviving births in order.
    ///
    /// The kernel runs out of place (positions, velocities, ages and
    /// impact counts read from the workspace's spares, swapped with the
    /// state's), so a pass can be undone: when it is stopped (the check
    /// asked every [`POLL_INTERVAL`](crate::POLL_INTERVAL) from this thread
    /// while the kernel runs on another, in passes of at least
    /// `WATCHED_MIN` particle-steps) the state is left as at the pass's
    /// start, a completed step of the call; when a value turns non-finite
    /// the pass is undone and run step at a time, which reports it as that
    /// route does.
    fn living_pass(
        &mut self,
        plan: &Plan,
        dt: T,
        steps: u64,
        check: Option<crate::Interrupt>,
    ) -> Result<u64, MotesError> {
        use std::sync::atomic::{AtomicBool, Ordering};
        let p = &mut self.state.particles;
        let (n0, next0, t0) = (p.len(), p.next_id(), p.time());
        let m = &self.model;
        let life = m.life();
        let call = &mut self.work.call;
        let k = crate::life::plan_pass(&life, &mut self.state.emitters, (t0, dt, steps), n0, call);
        if k == 0 {
            return self.step_at_a_time(plan, dt, 1);
        }
        crate::life::draw_pass(&life, next0.0, call);
        if crate::life::append_pass(p, &life, call).is_err() {
            // a birth that cannot be made: step at a time, which says when
            p.truncate_rows(n0, next0);
            self.state.emitters.copy_from_slice(&self.work.call.before);
            return self.step_at_a_time(plan, dt, k);
        }
        // out of place: the spares become the state's columns
        let rows = p.len();
        let mut spare = std::mem::take(&mut self.work.spare);
        let mut spare_life = std::mem::take(&mut self.work.spare_life);
        let (has_age, has_hits) = (p.attribute(AGE).is_some(), p.attribute(HITS).is_some());
        let sized = (|| {
            fit(&mut spare.0, p.positions().len())?;
            fit(&mut spare.1, p.positions().len())?;
            if has_age {
                fit(&mut spare_life.0, rows)?;
            }
            if has_hits {
                fit(&mut spare_life.1, rows)?;
            }
            call.dead
                .try_reserve(rows.saturating_sub(call.dead.len()))
                .map_err(|_| {
                    MotesError::out_of_memory::<u8>(
                        "the death marks of a living call",
                        rows as u128,
                    )
                })?;
            call.dead.resize(rows, 0);
            Ok::<(), MotesError>(())
        })();
        if let Err(e) = sized {
            p.truncate_rows(n0, next0);
            self.state.emitters.copy_from_slice(&call.before);
            self.work.spare = spare;
            self.work.spare_life = spare_life;
            return Err(e);
        }
        let swap = |p: &mut ParticleSystem<T>,
                    spare: &mut (Vec<T>, Vec<T>),
                    life: &mut (Vec<T>, Vec<T>)| {
            p.swap_motion(&mut spare.0, &mut spare.1);
            p.swap_attribute(AGE, &mut life.0);
            p.swap_attribute(HITS, &mut life.1);
        };
        swap(p, &mut spare, &mut spare_life);
        let stop = AtomicBool::new(false);
        let bad = {
            let job = crate::fused::Job {
                t0,
                dt,
                steps: k,
                stages: plan.stages(),
                forces: &m.forces,
                colliders: &m.colliders,
                prev: m.colliders.iter().any(|c| c.needs_previous_positions()),
                boxes: m.colliders.iter().any(|c| c.uses_boxes()),
                stop: Some(&stop),
            };
            let lj = crate::fused::LivingJob {
                n0,
                born: &call.born,
                kills: &m.kills,
            };
            let from = crate::fused::LivingFrom {
                x: &spare.0,
                v: &spare.1,
                age: has_age.then_some(&spare_life.0[..]),
                hits: has_hits.then_some(&spare_life.1[..]),
            };
            let dead = &mut call.dead[..];
            let run = || crate::fused::run_living(&job, &lj, p.living_columns_mut(), from, dead);
            match check {
                Some(check) if (rows as u64).saturating_mul(k) >= WATCHED_MIN => {
                    watched(check, &stop, run)
                }
                _ => run(),
            }
        };
        let stopped = stop.load(Ordering::Relaxed);
        if stopped || bad.is_some() {
            // undo the pass: the spares hold its start
            swap(p, &mut spare, &mut spare_life);
            p.truncate_rows(n0, next0);
            self.state.emitters.copy_from_slice(&call.before);
        }
        self.work.spare = spare;
        self.work.spare_life = spare_life;
        if stopped {
            self.sync()?;
            return Err(MotesError::Interrupted {
                t: t0.to_f64_lossy(),
            });
        }
        if bad.is_some() {
            return self.step_at_a_time(plan, dt, k);
        }
        let mut t = t0;
        for _ in 0..k {
            t += dt;
        }
        let p = &mut self.state.particles;
        p.set_time(t);
        self.work.evaluations += k;
        crate::life::remove_marked(p, &self.work.call.dead, &mut self.work.life);
        self.work.stepper.invalidate();
        self.sync()?;
        Ok(k)
    }

    /// `steps` steps of the step-at-a-time route (the Retire and Emit
    /// stages on the whole system after each fused step), the deferred
    /// dead removed at the end. Returns the steps taken.
    fn step_at_a_time(&mut self, plan: &Plan, dt: T, steps: u64) -> Result<u64, MotesError> {
        let mut result = Ok(steps);
        for _ in 0..steps {
            if let Err(e) = self.run_stages(plan, dt, None) {
                result = Err(e);
                break;
            }
        }
        if let Err(e) = self.flush_dead()
            && result.is_ok()
        {
            result = Err(e);
        }
        result
    }

    fn step_fused(
        &mut self,
        plan: &Plan,
        dt: T,
        steps: u64,
        stop: Option<&std::sync::atomic::AtomicBool>,
        from: Option<(&[T], &[T])>,
    ) -> Result<(), MotesError> {
        let t0 = self.state.particles.time();
        let job = crate::fused::Job {
            t0,
            dt,
            steps,
            stages: plan.stages(),
            forces: &self.model.forces,
            colliders: &self.model.colliders,
            prev: self
                .model
                .colliders
                .iter()
                .any(|c| c.needs_previous_positions()),
            boxes: self.model.colliders.iter().any(|c| c.uses_boxes()),
            stop,
        };
        let bad = crate::fused::run(&job, self.state.particles.columns_mut(false), from);
        if stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed)) {
            // a stopped job's state is discarded by the caller
            return Ok(());
        }
        self.work.evaluations += steps;
        // the clock of the last completed step, by repeated addition
        let done = bad.map_or(steps, |(s, _)| s + 1);
        let mut t = t0;
        for _ in 0..done {
            t += dt;
        }
        self.state.particles.set_time(t);
        match bad {
            None => Ok(()),
            Some((_, particle)) => Err(MotesError::NonFiniteState {
                particle,
                t: t.to_f64_lossy(),
            }),
        }
    }

    /// One step of `dt`: the plan's stages in order; the clock is set to
    /// `end` (s) before Retire and Emit when given (the last step of an
    /// `advance`).
    fn run_stages(&mut self, plan: &Plan, dt: T, end: Option<T>) -> Result<(), MotesError> {
        if plan.route == Route::Fused {
            // the population may change: one fused step, then the stages
            // after Check on the whole system
            self.step_fused(plan, dt, 1, None, None)?;
            if let Some(t) = end {
                self.state.particles.set_time(t);
            }
            return self.live(plan, dt);
        }
        let keep_prev = self
            .model
            .colliders
            .iter()
            .any(|c| c.needs_previous_positions());
        if keep_prev {
            self.work.x_prev.clear();
            self.work
                .x_prev
                .extend_from_slice(self.state.particles.positions());
        }
        let x_prev = keep_prev.then_some(&self.work.x_prev[..]);
        for &stage in plan.stages() {
            match stage {
                Stage::Forces => {
                    let t0 = self.state.particles.time();
                    let mut sys = dynamics(
                        &mut self.state.particles,
                        &mut self.model,
                        &mut self.work.scratch,
                        &mut self.work.evaluations,
                    );
                    // nothing has moved yet when the evaluation fails
                    sys.accumulate().map_err(|e| {
                        MotesError::from(OdeError::Derivative {
                            t: t0.to_f64_lossy(),
                            source: e,
                        })
                    })?;
                }
                Stage::Integrate => match plan.route {
                    Route::Split | Route::Fused => {
                        symplectic_euler_parallel(&mut self.state.particles, dt)
                    }
                    Route::Solver => {
                        let mut sys = dynamics(
                            &mut self.state.particles,
                            &mut self.model,
                            &mut self.work.scratch,
                            &mut self.work.evaluations,
                        );
                        self.work
                            .stepper
                            .step_second_order(plan.integrator, &mut sys, dt)?;
                    }
                    Route::Adaptive => {
                        let t_end = self.state.particles.time() + dt;
                        self.adaptive_to(plan, t_end)?;
                        // the stages after Integrate ran after each internal step
                        return Ok(());
                    }
                },
                Stage::Collide => {
                    let p = &mut self.state.particles;
                    if collide(p, &self.model.colliders, dt, x_prev) > 0 {
                        self.work.stepper.invalidate();
                    }
                }
                Stage::Check => check(&self.state.particles)?,
                Stage::Neighbours | Stage::Constraints | Stage::Retire | Stage::Emit => {}
            }
        }
        if plan.living {
            if let Some(t) = end {
                self.state.particles.set_time(t);
            }
            self.live(plan, dt)?;
        }
        Ok(())
    }

    /// The Retire and Emit stages after a step of `dt` (s), when planned;
    /// the forces are rebound when the population changed.
    fn live(&mut self, plan: &Plan, dt: T) -> Result<(), MotesError> {
        let epoch = self.state.particles.epoch();
        let m = &self.model;
        let life = m.life();
        let p = &mut self.state.particles;
        if self.state.emitters.len() != m.emitters.len() {
            let t = p.time().to_f64_lossy();
            self.state.emitters = m.emitters.iter().map(|e| e.progress_at(t)).collect();
        }
        for &stage in plan.stages() {
            match stage {
                Stage::Retire => {
                    // the fused route's forces are all local: removal may wait
                    let defer = plan.route == Route::Fused;
                    crate::life::retire(p, dt, &life, &mut self.work.life, defer)?;
                }
                Stage::Emit => {
                    crate::life::emit(p, &life, &mut self.state.emitters, &mut self.work.life)?;
                }
                _ => {}
            }
        }
        if self.state.particles.epoch() != epoch {
            self.work.stepper.invalidate();
            self.sync()?;
        }
        Ok(())
    }

    /// Adaptive rk45 steps up to `t_end`, the plan's stages after Integrate
    /// after each.
    fn adaptive_to(&mut self, plan: &Plan, t_end: T) -> Result<(), MotesError> {
        let rk45 = &mut self.work.stepper.rk45;
        let events_before = rk45.stats().events;
        let (rtol, atol) = self.model.tolerances;
        rk45.set_tolerances(rtol, atol).map_err(MotesError::Ode)?;
        rk45.set_next_step_size(self.state.rk45_next_step)
            .map_err(MotesError::Ode)?;
        let after = plan.after_integrate();
        let mut poll = crate::interrupt::Poller::new(self.model.interrupt);
        let t = self.state.particles.time().to_f64_lossy();
        if self.state.emitters.len() != self.model.emitters.len() {
            self.state.emitters = self
                .model
                .emitters
                .iter()
                .map(|e| e.progress_at(t))
                .collect();
        }
        let Model {
            forces,
            colliders,
            emitters,
            kills,
            seed,
            max_particles,
            ..
        } = &mut self.model;
        let living = plan.living.then(|| Living {
            life: Life {
                emitters,
                kills,
                seed: *seed,
                max_particles: *max_particles,
            },
            progress: &mut self.state.emitters,
            scratch: &mut self.work.life,
            bound_epoch: &mut self.work.bound_epoch,
        });
        let mut sys = Dynamics {
            p: &mut self.state.particles,
            forces,
            scratch: &mut self.work.scratch,
            colliders,
            evaluations: &mut self.work.evaluations,
            living,
        };
        // rk45's internal steps keep no start-of-step positions: colliders
        // that locate events stop the steps at the impacts instead, where
        // the hook's Collide stage answers them
        let mut hook = |sys: &mut Dynamics<'_, T>, h: T, at_event: bool| {
            let changed = sys.after_step(after, h, None, at_event)?;
            if poll.stop() {
                return Err(MotesError::Interrupted {
                    t: sys.time().to_f64_lossy(),
                });
            }
            Ok(changed)
        };
        let locate = sys.colliders.iter().any(|c| c.locates_events());
        let last_event = &mut self.work.events.1;
        let result = if locate {
            rk45.advance_with_events(
                &mut sys,
                t_end,
                |sys, step| {
                    let theta = sys.first_event(step)?;
                    // the clock the step is truncated to, as rk45 sets it
                    *last_event = Some(step.t0() + theta * step.h());
                    Some(theta)
                },
                hook,
            )
        } else {
            rk45.advance_with(&mut sys, t_end, |sys, h| hook(sys, h, false))
        };
        self.state.rk45_next_step = rk45.next_step_size();
        // counted also when the call stopped on an error
        self.work.events.0 += rk45.stats().events - events_before;
        result.map(|_| ())
    }

    /// Advances the world by `duration` (s). rk45 chooses its own steps
    /// (`dt` is ignored); fixed-step kinds take `⌈duration/dt⌉` equal steps
    /// of at most `dt`, landing on the end time exactly. Returns the counts.
    pub fn advance(
        &mut self,
        duration: T,
        kind: IntegratorKind,
        dt: Option<T>,
    ) -> Result<AdaptiveStats, MotesError> {
        let evaluations = self.work.evaluations;
        let t_end = self.state.particles.time() + duration;
        if kind == IntegratorKind::Rk45 {
            check_duration(duration)?;
            self.sync()?;
            let before = self.work.stepper.rk45.stats();
            self.work.stepper.rk45.invalidate();
            let plan = self.plan(kind);
            self.adaptive_to(&plan, t_end)?;
            let now = self.work.stepper.rk45.stats();
            return Ok(AdaptiveStats {
                steps_accepted: now.steps_accepted - before.steps_accepted,
                steps_rejected: now.steps_rejected - before.steps_rejected,
                evaluations: self.work.evaluations - evaluations,
                events: now.events - before.events,
            });
        }
        let (n, h) = fixed_steps(duration, kind, dt)?;
        if n > 0 && self.living() {
            // the last step ends on t_end exactly before Retire and Emit
            // run, so that what is due at t_end is born in this call
            self.step(h, kind, n - 1)?;
            self.sync()?;
            self.work.stepper.invalidate();
            let plan = self.plan(kind);
            let result = self.run_stages(&plan, h, Some(t_end));
            self.flush_dead()?;
            result?;
            self.state.particles.set_time(t_end);
        } else if n > 0 {
            self.step(h, kind, n)?;
            self.state.particles.set_time(t_end);
        }
        Ok(AdaptiveStats {
            steps_accepted: n,
            steps_rejected: 0,
            evaluations: self.work.evaluations - evaluations,
            events: 0,
        })
    }
}

/// Runs `work` on a thread of its own while this thread (the caller's:
/// Python's signal handlers run only there) asks `check` every
/// [`POLL_INTERVAL`](crate::POLL_INTERVAL) and sets `stop` when it says so.
fn watched<R: Send>(
    check: crate::Interrupt,
    stop: &std::sync::atomic::AtomicBool,
    work: impl FnOnce() -> R + Send,
) -> R {
    use std::sync::atomic::Ordering;
    use std::sync::mpsc::RecvTimeoutError;
    let (done_tx, done_rx) = std::sync::mpsc::sync_channel::<()>(1);
    std::thread::scope(|scope| {
        let kernel = scope.spawn(move || {
            let result = work();
            let _ = done_tx.send(());
            result
        });
        while let Err(RecvTimeoutError::Timeout) = done_rx.recv_timeout(crate::POLL_INTERVAL) {
            if !stop.load(Ordering::Relaxed) && check() {
                stop.store(true, Ordering::Relaxed);
            }
        }
        kernel
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

/// Sizes a spare buffer to `len` values, keeping its allocation (its
/// values are overwritten before they are read).
fn fit<T: Real>(buffer: &mut Vec<T>, len: usize) -> Result<(), MotesError> {
    buffer.truncate(len);
    buffer.try_reserve(len - buffer.len()).map_err(|_| {
        MotesError::out_of_memory::<T>("a living call's spare columns", len as u128)
    })?;
    buffer.resize(len, T::zero());
    Ok(())
}

/// Symplectic Euler's update once the Forces stage has run:
/// `a = f w`, then [`symplectic_euler_update`], in parallel chunks for
/// large systems — the operations of
/// [`SymplecticEuler`](motes_ode::SymplecticEuler), in the same order,
/// so the same bits.
fn symplectic_euler_parallel<T: Real>(p: &mut ParticleSystem<T>, dt: T) {
    let t0 = p.time();
    let n = p.len();
    let c = p.columns_mut(true);
    let d = c.dim;
    let update = |x: &mut [T], v: &mut [T], w: &[T], f: &[T]| match d {
        2 => crate::simd::dispatch(UpdateKernel::<T, 2> { dt, x, v, w, f }),
        _ => crate::simd::dispatch(UpdateKernel::<T, 3> { dt, x, v, w, f }),
    };
    let rows = c.rows();
    crate::parallel::run(n, |split| {
        let ch = crate::parallel::CHUNK;
        let op =
            |_, x: &mut [T], v: &mut [T], _: Option<&mut [T]>, w: &[T], f: &[T]| update(x, v, w, f);
        crate::parallel::particle_chunks(split, ch, rows, op, ((), |_, _| ()))
    });
    p.set_time(t0 + dt);
}

/// [`update_rows`] as a [`Kernel`](crate::simd::Kernel): compiled once per
/// SIMD level.
struct UpdateKernel<'a, T, const D: usize> {
    dt: T,
    x: &'a mut [T],
    v: &'a mut [T],
    w: &'a [T],
    f: &'a [T],
}

impl<T: Real, const D: usize> crate::simd::Kernel for UpdateKernel<'_, T, D> {
    type Output = ();
    #[inline(always)]
    fn run<const L: u8>(self) {
        update_rows::<T, D>(self.dt, self.x, self.v, self.w, self.f);
    }
}

/// Symplectic Euler's update of particles whose forces are known:
/// `a = f w`, then [`symplectic_euler_update`] (the dimension a constant,
/// so that the compiler vectorises it).
#[inline(always)]
fn update_rows<T: Real, const D: usize>(dt: T, x: &mut [T], v: &mut [T], w: &[T], f: &[T]) {
    for (((x, v), f), &w) in x
        .chunks_exact_mut(D)
        .zip(v.chunks_exact_mut(D))
        .zip(f.chunks_exact(D))
        .zip(w)
    {
        for c in 0..D {
            symplectic_euler_update(dt, &mut x[c], &mut v[c], f[c] * w);
        }
    }
}

/// An index into the world's forces or colliders.
fn check_index(what: &str, index: usize, n: usize, of: &str) -> Result<(), MotesError> {
    if index < n {
        Ok(())
    } else {
        Err(MotesError::parameter(
            what,
            format!("must be below the number of {of} ({n})"),
            index,
        ))
    }
}

/// `len` zeros from the allocator's zeroed memory (for large sizes, pages
/// the kernel maps on first write: no pass to clear them), or an
/// [`MotesError::OutOfMemory`].
#[allow(unsafe_code)] // a fallible zeroed allocation, which safe Rust lacks
fn zeroed<T: Real>(len: usize) -> Result<Vec<T>, MotesError> {
    let oom = || {
        MotesError::out_of_memory::<T>(
            "the positions and velocities a long step writes",
            len as u128,
        )
    };
    if len == 0 {
        return Ok(Vec::new());
    }
    let layout = std::alloc::Layout::array::<T>(len).map_err(|_| oom())?;
    // SAFETY: the layout is non-zero in size; all-zero bits are 0.0 for
    // f32 and f64, the only `Real`s; the Vec gets the allocation with the
    // layout it was made with (length = capacity = len).
    unsafe {
        let p = std::alloc::alloc_zeroed(layout).cast::<T>();
        if p.is_null() {
            return Err(oom());
        }
        Ok(Vec::from_raw_parts(p, len, len))
    }
}
