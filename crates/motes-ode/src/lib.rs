//! Witkin's solver interface and the integrators that work on it.
//!
//! This crate knows nothing of particles. A system is anything that can say
//! how long its state vector is, copy that state out and in, tell its clock,
//! and evaluate the derivative `dy/dt = f(y, t)` at its current state
//! ([`OdeSystem`]). Every integrator here advances any such system:
//!
//! | name               | type                | order | evaluations / step |
//! |--------------------|---------------------|-------|--------------------|
//! | `euler`            | [`ExplicitEuler`]   | 1     | 1                  |
//! | `midpoint`         | [`Midpoint`]        | 2     | 2                  |
//! | `rk4`              | [`Rk4`]             | 4     | 4                  |
//! | `rk45`             | [`DormandPrince45`] | 5(4)  | 6 (FSAL) + retries |
//! | `symplectic_euler` | [`SymplecticEuler`] | 1     | 1                  |
//! | `verlet`           | [`VelocityVerlet`]  | 2     | 2                  |
//!
//! The last two need the split of a second-order system into `q` and `q̇`
//! ([`SecondOrderSystem`]); they are symplectic, so their energy error stays
//! bounded on conservative problems instead of drifting.
//!
//! Every integrator owns its scratch buffers, sized to `dim()` on first use:
//! after the first step nothing is allocated. When a step fails (the system's
//! derivative returns an error) the system is put back at the state and time
//! it had before that step.
//!
//! # Example
//! ```
//! use motes_ode::{DerivativeError, Integrator, OdeSystem, Rk4};
//!
//! /// Exponential decay y' = -y.
//! struct Decay { y: f64, t: f64 }
//! impl OdeSystem<f64> for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn get_state(&self, y: &mut [f64]) { y[0] = self.y }
//!     fn set_state(&mut self, y: &[f64]) { self.y = y[0] }
//!     fn derivative(&mut self, dydt: &mut [f64]) -> Result<(), DerivativeError> {
//!         dydt[0] = -self.y;
//!         Ok(())
//!     }
//!     fn time(&self) -> f64 { self.t }
//!     fn set_time(&mut self, t: f64) { self.t = t }
//! }
//!
//! let mut sys = Decay { y: 1.0, t: 0.0 };
//! let mut rk4 = Rk4::default();
//! for _ in 0..100 { rk4.step(&mut sys, 0.01).unwrap(); }
//! assert!((sys.y - (-1.0f64).exp()).abs() < 1e-9);
//! ```

mod adaptive;
mod error;
mod explicit;
mod kind;
mod real;
mod second_order;
mod stepper;
mod system;

pub use adaptive::{AdaptiveStats, DenseStep, DormandPrince45};
pub use error::{DerivativeError, OdeError};
pub use explicit::{ExplicitEuler, Midpoint, Rk4};
pub use kind::{IntegratorKind, UnknownIntegrator};
pub use real::Real;
pub use second_order::{
    SecondOrderIntegrator, SymplecticEuler, VelocityVerlet, symplectic_euler_update,
};
pub use stepper::Stepper;
pub use system::{Integrator, OdeSystem, SecondOrderSystem};

/// Resizes a scratch buffer to `n` values; allocates only when `n` changes.
/// A size the allocator cannot give is an [`OdeError::OutOfMemory`], never
/// an abort.
pub(crate) fn ensure_len<T: Real>(buf: &mut Vec<T>, n: usize) -> Result<(), OdeError> {
    if buf.len() != n {
        buf.clear();
        try_grow(buf, n, "integrator scratch buffers")?;
        buf.resize(n, T::zero());
    }
    Ok(())
}

/// Makes room in `buf` for `additional` more values, failing with
/// [`OdeError::OutOfMemory`] (naming `what` and the bytes asked for)
/// instead of aborting the process when the allocator says no.
pub fn try_grow<T>(
    buf: &mut Vec<T>,
    additional: usize,
    what: &'static str,
) -> Result<(), OdeError> {
    buf.try_reserve_exact(additional)
        .map_err(|_| OdeError::OutOfMemory {
            what,
            bytes: (buf.len() as u128 + additional as u128) * std::mem::size_of::<T>() as u128,
        })
}

/// Checks that a step size is positive and finite.
pub(crate) fn check_dt<T: Real>(dt: T) -> Result<(), OdeError> {
    if dt > T::zero() && dt.is_finite() {
        Ok(())
    } else {
        Err(OdeError::InvalidStepSize {
            dt: dt.to_f64_lossy(),
        })
    }
}

#[cfg(test)]
mod tests;
