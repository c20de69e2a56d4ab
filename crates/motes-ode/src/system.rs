//! The solver interface (Witkin, "Particle System Dynamics", §3).

use crate::{DerivativeError, OdeError, Real};

/// A first-order system `dy/dt = f(y, t)`, seen through Witkin's solver
/// interface. Method names follow the lecture on purpose.
///
/// Invariants: `get_state`, `set_state` and `derivative` take slices of
/// exactly `dim()` values; integrators never call them otherwise.
pub trait OdeSystem<T: Real> {
    /// Length of the state vector `y` (for `n` particles in 3-D: `6n`).
    fn dim(&self) -> usize;
    /// Copies the state out into `y`.
    fn get_state(&self, y: &mut [T]);
    /// Copies `y` in as the new state.
    fn set_state(&mut self, y: &[T]);
    /// Evaluates `dy/dt = f(y, t)` at the current state and time into `dydt`.
    fn derivative(&mut self, dydt: &mut [T]) -> Result<(), DerivativeError>;
    /// The system's clock (s).
    fn time(&self) -> T;
    /// Sets the system's clock (s).
    fn set_time(&mut self, t: T);
}

/// A second-order system `q̈ = a(q, q̇, t)` with state `y = [q, q̇]`.
///
/// The split lets symplectic integrators update `q̇` and `q` separately. The
/// state layout is fixed: the first `dim()/2` values of `y` are `q`, the rest
/// `q̇`, and `derivative` returns `[q̇, a]`.
pub trait SecondOrderSystem<T: Real>: OdeSystem<T> {
    /// The coordinates `q` and their rates `q̇`, both of length `dim()/2`.
    fn split_state_mut(&mut self) -> (&mut [T], &mut [T]);
    /// Evaluates the acceleration `a = q̈` at the current state into `a`
    /// (length `dim()/2`).
    fn acceleration(&mut self, a: &mut [T]) -> Result<(), DerivativeError>;

    /// Whether the acceleration may depend on `q̇`. When it does not,
    /// velocity Verlet reuses the acceleration that ended one step as the
    /// one that starts the next (one evaluation a step instead of two, same
    /// bits). Conservative default: `true`.
    fn acceleration_depends_on_velocity(&self) -> bool {
        true
    }
}

/// An integrator for any first-order system.
pub trait Integrator<T: Real> {
    /// Advances `sys` by one step of `dt` (s). On error the system is left at
    /// the state and time it had before the call.
    fn step(&mut self, sys: &mut dyn OdeSystem<T>, dt: T) -> Result<(), OdeError>;
}
