//! Symplectic integrators for second-order systems `q̈ = a(q, q̇, t)`.
//!
//! Both update the two halves of the state in place through
//! [`SecondOrderSystem::split_state_mut`], so a step copies nothing beyond
//! the backup needed to undo a failed step.

use crate::{DerivativeError, OdeError, Real, SecondOrderSystem, check_dt, ensure_len};

/// An integrator that needs the `q`/`q̇` split.
pub trait SecondOrderIntegrator<T: Real> {
    /// Advances `sys` by one step of `dt` (s). On error the system is left at
    /// the state and time it had before the call.
    fn step(&mut self, sys: &mut dyn SecondOrderSystem<T>, dt: T) -> Result<(), OdeError>;
}

fn wrap<T: Real>(t0: T, source: DerivativeError) -> OdeError {
    OdeError::Derivative {
        t: t0.to_f64_lossy(),
        source,
    }
}

/// Symplectic Euler's update of one coordinate whose acceleration `a` is
/// known: `v += dt a`, then `x += dt v` (with the new `v`).
///
/// The one place the formula is written: [`SymplecticEuler`] and the
/// particle engine's fused and parallel kernels all call it, so every route
/// performs the same operations in the same order and gives the same bits.
#[inline(always)]
pub fn symplectic_euler_update<T: Real>(dt: T, x: &mut T, v: &mut T, a: T) {
    *v += dt * a;
    *x += dt * *v;
}

/// Symplectic (semi-implicit) Euler:
/// `v₁ = v₀ + dt a(x₀, v₀, t₀)`, then `x₁ = x₀ + dt v₁`.
/// Order 1, one evaluation per step, symplectic: on a conservative system
/// the energy error oscillates but does not drift.
#[derive(Debug, Default, Clone)]
pub struct SymplecticEuler<T: Real> {
    a: Vec<T>,
}

impl<T: Real> SecondOrderIntegrator<T> for SymplecticEuler<T> {
    fn step(&mut self, sys: &mut dyn SecondOrderSystem<T>, dt: T) -> Result<(), OdeError> {
        check_dt(dt)?;
        ensure_len(&mut self.a, sys.dim() / 2)?;
        let t0 = sys.time();
        // nothing has moved yet when the evaluation fails
        sys.acceleration(&mut self.a).map_err(|e| wrap(t0, e))?;
        let (x, v) = sys.split_state_mut();
        for ((x, v), &a) in x.iter_mut().zip(v.iter_mut()).zip(&self.a) {
            symplectic_euler_update(dt, x, v, a);
        }
        sys.set_time(t0 + dt);
        Ok(())
    }
}

/// Velocity Verlet (kick–drift–kick):
/// `v½ = v₀ + dt/2 a(x₀, v₀)`, `x₁ = x₀ + dt v½`, `v₁ = v½ + dt/2 a(x₁, v½)`.
/// Order 2, symplectic for velocity-independent forces. Velocity-dependent
/// forces (drag, spring damping) see `v½` in the second kick.
///
/// Two evaluations a step; one when the system's acceleration does not
/// depend on velocity ([`SecondOrderSystem::acceleration_depends_on_velocity`]):
/// then `a(x₁)` ends one step and starts the next (the leapfrog), unless the
/// caller changed the state in between and said so with
/// [`invalidate`](VelocityVerlet::invalidate).
#[derive(Debug, Default, Clone)]
pub struct VelocityVerlet<T: Real> {
    a: Vec<T>,
    x0: Vec<T>,
    v0: Vec<T>,
    /// `a` holds the acceleration at the system's current positions.
    carried: bool,
}

impl<T: Real> VelocityVerlet<T> {
    /// Forgets the carried acceleration (the state was changed from outside).
    pub fn invalidate(&mut self) {
        self.carried = false;
    }
}

impl<T: Real> SecondOrderIntegrator<T> for VelocityVerlet<T> {
    fn step(&mut self, sys: &mut dyn SecondOrderSystem<T>, dt: T) -> Result<(), OdeError> {
        check_dt(dt)?;
        let h = sys.dim() / 2;
        if self.a.len() != h {
            self.carried = false;
        }
        for buf in [&mut self.a, &mut self.x0, &mut self.v0] {
            ensure_len(buf, h)?;
        }
        let t0 = sys.time();
        let half = T::lit(0.5) * dt;

        // first kick and drift, keeping a backup to undo a failed second kick
        if !self.carried || sys.acceleration_depends_on_velocity() {
            sys.acceleration(&mut self.a).map_err(|e| wrap(t0, e))?;
        }
        self.carried = false;
        {
            let (x, v) = sys.split_state_mut();
            self.x0.copy_from_slice(x);
            self.v0.copy_from_slice(v);
            for ((x, v), &a) in x.iter_mut().zip(v.iter_mut()).zip(&self.a) {
                *v += half * a;
                *x += dt * *v;
            }
        }
        sys.set_time(t0 + dt);

        // second kick with the acceleration at the new positions
        if let Err(e) = sys.acceleration(&mut self.a) {
            let (x, v) = sys.split_state_mut();
            x.copy_from_slice(&self.x0);
            v.copy_from_slice(&self.v0);
            sys.set_time(t0);
            return Err(wrap(t0, e));
        }
        let (_, v) = sys.split_state_mut();
        for (v, &a) in v.iter_mut().zip(&self.a) {
            *v += half * a;
        }
        self.carried = true;
        Ok(())
    }
}
