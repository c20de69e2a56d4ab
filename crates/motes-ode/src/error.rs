//! Errors of the ODE layer.

use thiserror::Error;

/// What a system's `derivative` returns when it cannot evaluate itself
/// (for example a user callback that raised). Boxed so that the happy path
/// carries no cost; the integrator wraps it in [`OdeError::Derivative`].
pub type DerivativeError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why an integrator could not advance a system.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OdeError {
    /// The step size was zero, negative, or not finite.
    #[error("the time step dt must be positive and finite, got {dt}")]
    InvalidStepSize {
        /// The offending step size (s).
        dt: f64,
    },
    /// The system's derivative failed; the system is back where the step began.
    #[error("{source}")]
    Derivative {
        /// The time at which the step began (s).
        t: f64,
        /// What the system reported.
        source: DerivativeError,
    },
    /// Adaptive tolerances that are negative, not finite, or both zero, or
    /// a relative tolerance of 1 or more (which asks for no accuracy).
    #[error(
        "tolerances must be finite and non-negative and not both zero, and rtol below 1, got rtol={rtol}, atol={atol}"
    )]
    InvalidTolerance {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance (in the units of the state).
        atol: f64,
    },
    /// The adaptive step size shrank below what the clock can resolve.
    #[error(
        "the adaptive step size fell to {h:e} s at t = {t} s; the problem is too stiff or the state is not finite"
    )]
    StepSizeUnderflow {
        /// Time reached (s).
        t: f64,
        /// Step size tried last (s).
        h: f64,
    },
    /// The adaptive integrator needed more steps than allowed.
    #[error(
        "rk45 needed more than {max_steps} steps to reach t = {t_end} s (stopped at t = {t} s); loosen rtol/atol or raise max_steps"
    )]
    TooManySteps {
        /// The limit.
        max_steps: u64,
        /// Time reached (s).
        t: f64,
        /// Time asked for (s).
        t_end: f64,
    },
    /// A symplectic integrator was asked to advance a system without an x/v split.
    #[error(
        "integrator `{name}` needs a second-order (x, v) system; use one of euler, midpoint, rk4, rk45"
    )]
    NeedsSecondOrder {
        /// The integrator's name.
        name: &'static str,
    },
    /// A buffer of a size that cannot be allocated (more than the address
    /// space, or more than the allocator could give).
    #[error("{what} needs {bytes} bytes of memory, which could not be allocated")]
    OutOfMemory {
        /// What the buffer was for (`"rk45 stages"`).
        what: &'static str,
        /// The size asked for (bytes); may exceed the address space.
        bytes: u128,
    },
    /// A state vector whose length is not the system's dimension.
    #[error("state vector has length {got}, the system's dimension is {expected}")]
    StateLength {
        /// `dim()` of the system.
        expected: usize,
        /// Length supplied.
        got: usize,
    },
}
