//! The world: a particle system, its force objects and colliders, stepped
//! through named stages.

use motes_ode::{
    AdaptiveStats, DerivativeError, IntegratorKind, OdeError, OdeSystem, Real, SecondOrderSystem,
    Stepper,
};

use crate::math::{check_duration, fixed_steps};
use crate::{Collider, Force, MotesError, ParticleSystem};

/// The stages of [`World::step`], in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The integrator advances `[x, v]` by `dt`; every derivative evaluation
    /// clears the force accumulators, sums every force object, and gathers
    /// `[v, f/m]`.
    Integrate,
    /// Colliders resolve contacts: velocity jumps, projection, friction.
    Collide,
    /// Positions and velocities are checked to be finite.
    Check,
}

/// A particle system with its force objects and colliders: what a scene
/// builds and what [`World::step`] advances.
pub struct World<T: Real> {
    /// The particle state.
    pub particles: ParticleSystem<T>,
    forces: Vec<Box<dyn Force<T>>>,
    colliders: Vec<Box<dyn Collider<T>>>,
    stepper: Stepper<T>,
    evaluations: u64,
    fused: bool,
}

/// The particle system seen through the solver interface: state
/// `y = [x, v]` (positions of all particles, then velocities), derivative
/// `[v, f/m]`.
struct Dynamics<'a, T: Real> {
    p: &'a mut ParticleSystem<T>,
    forces: &'a mut [Box<dyn Force<T>>],
    evaluations: &'a mut u64,
}

impl<T: Real> Dynamics<'_, T> {
    /// derivEval steps 1 and 2: clear the accumulators, sum every force.
    fn accumulate(&mut self) -> Result<(), DerivativeError> {
        *self.evaluations += 1;
        let t = self.p.time();
        let (view, f) = self.p.view_and_forces();
        f.fill(T::zero());
        for force in self.forces.iter_mut() {
            if let Err(e) = force.apply(&view, t, f) {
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
        let (x, v, _, _) = self.p.state_mut();
        let (yx, yv) = y.split_at(x.len());
        x.copy_from_slice(yx);
        v.copy_from_slice(yv);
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
        let (x, v, _, _) = self.p.state_mut();
        (x, v)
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

impl<T: Real> World<T> {
    /// A world with the given particles and no forces or colliders.
    pub fn new(particles: ParticleSystem<T>) -> Self {
        Self {
            particles,
            forces: Vec::new(),
            colliders: Vec::new(),
            stepper: Stepper::default(),
            evaluations: 0,
            fused: true,
        }
    }

    /// Adds a force object after checking it against the particles (and
    /// completing what it takes from the current state, such as spring rest
    /// lengths). Returns its index.
    pub fn add_force(&mut self, mut force: Box<dyn Force<T>>) -> Result<usize, MotesError> {
        force.bind(&self.particles.view())?;
        self.forces.push(force);
        Ok(self.forces.len() - 1)
    }

    /// Replaces the force at `index` with another (checked like a new one),
    /// for parameters changed while a simulation runs. Returns the old one.
    pub fn set_force(
        &mut self,
        index: usize,
        mut force: Box<dyn Force<T>>,
    ) -> Result<Box<dyn Force<T>>, MotesError> {
        check_index("force index", index, self.forces.len(), "forces")?;
        force.bind(&self.particles.view())?;
        self.stepper.invalidate();
        Ok(std::mem::replace(&mut self.forces[index], force))
    }

    /// Removes and returns the force at `index`; later forces move down one.
    pub fn remove_force(&mut self, index: usize) -> Result<Box<dyn Force<T>>, MotesError> {
        check_index("force index", index, self.forces.len(), "forces")?;
        self.stepper.invalidate();
        Ok(self.forces.remove(index))
    }

    /// Replaces the collider at `index` (checked like a new one).
    pub fn set_collider(
        &mut self,
        index: usize,
        mut collider: Box<dyn Collider<T>>,
    ) -> Result<(), MotesError> {
        check_index("collider index", index, self.colliders.len(), "colliders")?;
        collider.bind(self.particles.dim())?;
        self.colliders[index] = collider;
        Ok(())
    }

    /// Adds a collider after checking its dimension. Returns its index.
    pub fn add_collider(
        &mut self,
        mut collider: Box<dyn Collider<T>>,
    ) -> Result<usize, MotesError> {
        collider.bind(self.particles.dim())?;
        self.colliders.push(collider);
        Ok(self.colliders.len() - 1)
    }

    /// The force objects, in the order they were added.
    pub fn forces(&self) -> &[Box<dyn Force<T>>] {
        &self.forces
    }

    /// The colliders, in the order they were added.
    pub fn colliders(&self) -> &[Box<dyn Collider<T>>] {
        &self.colliders
    }

    /// Derivative evaluations so far (each sums every force once).
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// The step size (s) rk45 will try first on its next step, once it has
    /// taken one. Saved with the state in a checkpoint.
    pub fn rk45_next_step(&self) -> Option<T> {
        self.stepper.rk45.next_step_size()
    }

    /// Restores the step size rk45 tries next (s), from a checkpoint.
    pub fn set_rk45_next_step(&mut self, h: Option<T>) -> Result<(), MotesError> {
        self.stepper
            .rk45
            .set_next_step_size(h)
            .map_err(MotesError::Ode)
    }

    /// Sets the tolerances of rk45 (relative, and absolute in m and m/s).
    pub fn set_tolerances(&mut self, rtol: T, atol: T) -> Result<(), MotesError> {
        self.stepper
            .rk45
            .set_tolerances(rtol, atol)
            .map_err(MotesError::Ode)
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> T {
        self.particles.kinetic_energy()
    }

    /// Potential energy (J) of the conservative forces (gravity, springs).
    pub fn potential_energy(&self) -> T {
        let view = self.particles.view();
        self.forces.iter().map(|f| f.potential_energy(&view)).sum()
    }

    /// Total momentum (kg·m/s).
    pub fn momentum(&self) -> Vec<T> {
        self.particles.momentum()
    }

    /// Sums the forces at the current state into the accumulators, without
    /// stepping (the forces of [`ParticleSystem::forces`]).
    pub fn compute_forces(&mut self) -> Result<(), MotesError> {
        self.dynamics()
            .accumulate()
            .map_err(|e| MotesError::from(OdeError::Derivative { t: 0.0, source: e }))
    }

    fn dynamics(&mut self) -> Dynamics<'_, T> {
        Dynamics {
            p: &mut self.particles,
            forces: &mut self.forces,
            evaluations: &mut self.evaluations,
        }
    }

    /// Advances the world by `steps` steps of `dt` (s) with `kind`.
    ///
    /// Each step runs the [`Stage`]s in order: **Integrate** (rk45 covers
    /// `dt` with as many internal steps as its tolerance needs, and colliders
    /// act after each of them), **Collide**, **Check**. On an error the step
    /// in flight is undone where the integrator can (a failing force), or
    /// the state is left as the failing step made it (non-finite values,
    /// reported with the particle).
    pub fn step(&mut self, dt: T, kind: IntegratorKind, steps: u64) -> Result<(), MotesError> {
        if !(dt > T::zero() && dt.is_finite()) {
            return Err(MotesError::Ode(OdeError::InvalidStepSize {
                dt: dt.to_f64_lossy(),
            }));
        }
        // the state may have been edited since the last call
        self.stepper.invalidate();
        if kind == IntegratorKind::SymplecticEuler && self.fusable() {
            return self.step_fused(dt, steps);
        }
        for _ in 0..steps {
            self.step_once(dt, kind)?;
        }
        Ok(())
    }

    /// Whether every force is local, so that symplectic Euler steps can run
    /// fused (see the `fused` module).
    fn fusable(&self) -> bool {
        self.fused && self.forces.iter().all(|f| f.as_local().is_some())
    }

    /// Turns the fused kernel on (the default) or off. Both give bitwise the
    /// same result; off is for testing and profiling.
    pub fn set_fused(&mut self, on: bool) {
        self.fused = on;
    }

    fn step_fused(&mut self, dt: T, steps: u64) -> Result<(), MotesError> {
        let d = self.particles.dim();
        let t0 = self.particles.time();
        let (x, v, m, w) = self.particles.arrays_mut();
        let bad = crate::fused::run(d, x, v, m, w, t0, dt, steps, &self.forces, &self.colliders);
        self.evaluations += steps;
        // the clock of the last completed step, by repeated addition
        let done = bad.map_or(steps, |(s, _)| s + 1);
        let mut t = t0;
        for _ in 0..done {
            t += dt;
        }
        self.particles.set_time(t);
        match bad {
            None => Ok(()),
            Some((_, particle)) => Err(MotesError::NonFiniteState {
                particle,
                t: t.to_f64_lossy(),
            }),
        }
    }

    fn step_once(&mut self, dt: T, kind: IntegratorKind) -> Result<(), MotesError> {
        // Integrate and Collide
        if kind == IntegratorKind::Rk45 {
            let t_end = self.particles.time() + dt;
            self.adaptive_to(t_end)?;
        } else if kind == IntegratorKind::SymplecticEuler
            && self.particles.len() >= crate::parallel::PARALLEL_MIN
        {
            self.symplectic_euler_parallel(dt)?;
            if self.collide(dt) > 0 {
                self.stepper.invalidate();
            }
        } else {
            let mut sys = Dynamics {
                p: &mut self.particles,
                forces: &mut self.forces,
                evaluations: &mut self.evaluations,
            };
            self.stepper.step_second_order(kind, &mut sys, dt)?;
            if self.collide(dt) > 0 {
                self.stepper.invalidate();
            }
        }
        // Check
        self.check()
    }

    /// Symplectic Euler for a large system whose forces are not all local:
    /// the forces as usual, then the update `a = f w; v += dt a; x += dt v`
    /// in parallel chunks — the operations of
    /// [`SymplecticEuler`](motes_ode::SymplecticEuler), in the same order,
    /// so the same bits.
    fn symplectic_euler_parallel(&mut self, dt: T) -> Result<(), MotesError> {
        let t0 = self.particles.time();
        let mut sys = Dynamics {
            p: &mut self.particles,
            forces: &mut self.forces,
            evaluations: &mut self.evaluations,
        };
        // nothing has moved yet when the evaluation fails
        sys.accumulate().map_err(|e| {
            MotesError::from(OdeError::Derivative {
                t: t0.to_f64_lossy(),
                source: e,
            })
        })?;
        let d = self.particles.dim();
        let n = self.particles.len();
        let (x, v, w, f) = self.particles.state_mut();
        let update = |x: &mut [T], v: &mut [T], w: &[T], f: &[T]| match d {
            2 => symplectic_update::<T, 2>(dt, x, v, w, f),
            _ => symplectic_update::<T, 3>(dt, x, v, w, f),
        };
        crate::parallel::run(n, |split| {
            let ch = crate::parallel::CHUNK;
            let op = |_, x: &mut [T], v: &mut [T], w: &[T], f: &[T]| update(x, v, w, f);
            crate::parallel::particle_chunks(split, ch, d, x, v, (w, 1), (f, d), op, (), |_, _| ())
        });
        self.particles.set_time(t0 + dt);
        Ok(())
    }

    /// Adaptive rk45 steps up to `t_end`, colliders after each.
    fn adaptive_to(&mut self, t_end: T) -> Result<(), MotesError> {
        let mut taken = 0u64;
        loop {
            let t = self.particles.time();
            let left = t_end - t;
            if !(left > T::zero()) || t + left == t {
                return Ok(());
            }
            if taken >= self.stepper.rk45.max_steps {
                return Err(MotesError::Ode(OdeError::TooManySteps {
                    max_steps: self.stepper.rk45.max_steps,
                    t: t.to_f64_lossy(),
                    t_end: t_end.to_f64_lossy(),
                }));
            }
            let mut sys = Dynamics {
                p: &mut self.particles,
                forces: &mut self.forces,
                evaluations: &mut self.evaluations,
            };
            let h = self.stepper.rk45.try_step(&mut sys, left)?;
            if h == left {
                self.particles.set_time(t_end);
            }
            taken += 1;
            if self.collide(h) > 0 {
                self.stepper.rk45.invalidate();
            }
            self.check()?;
        }
    }

    /// The Collide stage; returns how many particles the colliders changed.
    /// Colliders act per particle, so large systems resolve in parallel
    /// chunks.
    fn collide(&mut self, dt: T) -> usize {
        if self.colliders.is_empty() {
            return 0;
        }
        let d = self.particles.dim();
        let n = self.particles.len();
        let colliders = &self.colliders;
        let (x, v, w, f) = self.particles.state_mut();
        let resolve = |x: &mut [T], v: &mut [T], w: &[T], f: &[T]| -> usize {
            colliders.iter().map(|c| c.resolve(x, v, w, f, d, dt)).sum()
        };
        crate::parallel::run(n, |split| {
            let ch = crate::parallel::CHUNK;
            let op = |_, x: &mut [T], v: &mut [T], w: &[T], f: &[T]| resolve(x, v, w, f);
            crate::parallel::particle_chunks(split, ch, d, x, v, (w, 1), (f, d), op, 0, |a, b| {
                a + b
            })
        })
    }

    /// The Check stage.
    fn check(&self) -> Result<(), MotesError> {
        match self.particles.first_non_finite() {
            None => Ok(()),
            Some(particle) => Err(MotesError::NonFiniteState {
                particle,
                t: self.particles.time().to_f64_lossy(),
            }),
        }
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
        let (before, evaluations) = (self.stepper.rk45.stats(), self.evaluations);
        let t_end = self.particles.time() + duration;
        if kind == IntegratorKind::Rk45 {
            check_duration(duration)?;
            self.stepper.rk45.invalidate();
            self.adaptive_to(t_end)?;
            let now = self.stepper.rk45.stats();
            return Ok(AdaptiveStats {
                steps_accepted: now.steps_accepted - before.steps_accepted,
                steps_rejected: now.steps_rejected - before.steps_rejected,
                evaluations: self.evaluations - evaluations,
            });
        }
        let (n, h) = fixed_steps(duration, kind, dt)?;
        if n > 0 {
            self.step(h, kind, n)?;
            self.particles.set_time(t_end);
        }
        Ok(AdaptiveStats {
            steps_accepted: n,
            steps_rejected: 0,
            evaluations: self.evaluations - evaluations,
        })
    }
}

/// Symplectic Euler's update of particles whose forces are known:
/// `v += dt f w`, then `x += dt v` (the dimension a constant, so that the
/// compiler vectorises it).
#[inline(always)]
fn symplectic_update<T: Real, const D: usize>(dt: T, x: &mut [T], v: &mut [T], w: &[T], f: &[T]) {
    for (((x, v), f), &w) in x
        .chunks_exact_mut(D)
        .zip(v.chunks_exact_mut(D))
        .zip(f.chunks_exact(D))
        .zip(w)
    {
        for c in 0..D {
            let a = f[c] * w;
            v[c] += dt * a;
            x[c] += dt * v[c];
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
