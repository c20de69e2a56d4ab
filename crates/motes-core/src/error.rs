//! The one error type of the engine.

use motes_ode::{DerivativeError, OdeError, UnknownIntegrator};
use thiserror::Error;

/// Everything that can go wrong building or running a particle system. Each
/// variant says what was wrong and where (which parameter, which particle).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MotesError {
    /// Only 2-D and 3-D systems exist.
    #[error("dim must be 2 or 3, got {dim}")]
    InvalidDimension {
        /// What was asked for.
        dim: usize,
    },
    /// An array whose length does not fit the system.
    #[error("{what} must have shape {expected}, got {got}")]
    Shape {
        /// Which array (`"positions"`).
        what: String,
        /// The shape expected, as text (`"(n, 3)"`).
        expected: String,
        /// The shape given, as text.
        got: String,
    },
    /// A mass that is zero, negative, not finite, or subnormal (below the
    /// float type's smallest normal number, where `1/m` overflows or loses
    /// precision).
    #[error(
        "masses[{index}] must be positive and finite and not subnormal, got {} (pin a particle to make it immovable)",
        short(*.value)
    )]
    NonPositiveMass {
        /// Index within the array given.
        index: usize,
        /// The value given (kg).
        value: f64,
    },
    /// A NaN or infinity in input data.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which array (`"velocities"`).
        what: String,
        /// Row index (particle within the array given).
        index: usize,
        /// The value found.
        value: f64,
    },
    /// An index that names no particle.
    #[error("{what}: index {index} is out of range for {len} particles")]
    IndexOutOfRange {
        /// Where the index was (`"spring 3"`).
        what: String,
        /// The index given.
        index: i64,
        /// Number of particles in the system.
        len: usize,
    },
    /// A parameter outside its physical range.
    #[error("{what} {message}, got {value}")]
    Parameter {
        /// Which parameter (`"Plane restitution"`).
        what: String,
        /// The rule it broke (`"must be in [0, 1]"`).
        message: String,
        /// The value given, as text.
        value: String,
    },
    /// An integrator name that does not exist.
    #[error(transparent)]
    UnknownIntegrator(#[from] UnknownIntegrator),
    /// The integrator could not take the step (bad dt, stiff problem, …).
    #[error(transparent)]
    Ode(OdeError),
    /// A force object failed while the forces were summed.
    #[error("force {force} failed at t = {t} s: {source}")]
    Force {
        /// The force's name, as its constructor spells it.
        force: String,
        /// Time of the evaluation (s).
        t: f64,
        /// What it reported.
        source: DerivativeError,
    },
    /// A buffer sized by the input that the allocator could not give (or
    /// larger than the address space). Nothing was changed.
    #[error("{what} needs {bytes} bytes of memory, which could not be allocated")]
    OutOfMemory {
        /// What the memory was for (`"adding 1000000 particles"`).
        what: String,
        /// The size asked for (bytes); may exceed the address space.
        bytes: u128,
    },
    /// A long call stopped because its interrupt check (see
    /// [`World::set_interrupt`](crate::World::set_interrupt)) asked it to;
    /// the state is that after the last completed step.
    #[error("interrupted at t = {t} s")]
    Interrupted {
        /// Time reached (s).
        t: f64,
    },
    /// A particle left the finite numbers during a step.
    #[error(
        "particle {particle} has a non-finite position or velocity after the step to t = {t} s; \
         the time step is likely too large for the stiffest force (try a smaller dt or another integrator)"
    )]
    NonFiniteState {
        /// The first bad particle.
        particle: usize,
        /// Time reached (s).
        t: f64,
    },
}

/// A number as text, in exponent form when plain digits would be long.
fn short(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e16).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

impl MotesError {
    /// Shorthand for [`MotesError::OutOfMemory`] for `count` values of `T`.
    pub fn out_of_memory<T>(what: impl Into<String>, count: u128) -> Self {
        Self::OutOfMemory {
            what: what.into(),
            bytes: count.saturating_mul(std::mem::size_of::<T>() as u128),
        }
    }

    /// Shorthand for [`MotesError::Parameter`].
    pub fn parameter(
        what: impl Into<String>,
        message: impl Into<String>,
        value: impl std::fmt::Display,
    ) -> Self {
        Self::Parameter {
            what: what.into(),
            message: message.into(),
            value: value.to_string(),
        }
    }
}

impl From<OdeError> for MotesError {
    /// Unwraps errors that a force raised inside a derivative evaluation, so
    /// the caller sees the force's own error.
    fn from(e: OdeError) -> Self {
        match e {
            OdeError::Derivative { source, .. } => match source.downcast::<MotesError>() {
                Ok(inner) => *inner,
                Err(other) => MotesError::Ode(OdeError::Derivative {
                    t: f64::NAN,
                    source: other,
                }),
            },
            OdeError::OutOfMemory { what, bytes } => MotesError::OutOfMemory {
                what: what.to_owned(),
                bytes,
            },
            other => MotesError::Ode(other),
        }
    }
}
