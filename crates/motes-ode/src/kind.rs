//! Integrators by name, as users spell them.

use std::fmt;
use std::str::FromStr;

/// Which integrator to use; parsed from the names users type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum IntegratorKind {
    /// Explicit (forward) Euler, order 1.
    Euler,
    /// Explicit midpoint, order 2.
    Midpoint,
    /// Classical Runge–Kutta, order 4.
    Rk4,
    /// Adaptive Dormand–Prince 5(4).
    Rk45,
    /// Symplectic (semi-implicit) Euler: `v` first, then `x` with the new `v`.
    SymplecticEuler,
    /// Velocity Verlet, order 2, symplectic.
    Verlet,
}

impl IntegratorKind {
    /// Every integrator, in the order documentation lists them.
    pub const ALL: [IntegratorKind; 6] = [
        Self::Euler,
        Self::Midpoint,
        Self::Rk4,
        Self::Rk45,
        Self::SymplecticEuler,
        Self::Verlet,
    ];

    /// The name users type (`"rk4"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Euler => "euler",
            Self::Midpoint => "midpoint",
            Self::Rk4 => "rk4",
            Self::Rk45 => "rk45",
            Self::SymplecticEuler => "symplectic_euler",
            Self::Verlet => "verlet",
        }
    }

    /// Whether the integrator needs a [`SecondOrderSystem`](crate::SecondOrderSystem).
    pub fn needs_second_order(self) -> bool {
        matches!(self, Self::SymplecticEuler | Self::Verlet)
    }

    /// Derivative evaluations one step takes; `None` for rk45, whose count
    /// depends on how many steps it rejects.
    pub fn evaluations_per_step(self) -> Option<u64> {
        match self {
            Self::Euler | Self::SymplecticEuler => Some(1),
            Self::Midpoint | Self::Verlet => Some(2),
            Self::Rk4 => Some(4),
            Self::Rk45 => None,
        }
    }

    /// Whether the integrator picks its own step size.
    pub fn is_adaptive(self) -> bool {
        matches!(self, Self::Rk45)
    }

    /// The valid names, comma-separated, for error messages.
    pub fn valid_names() -> String {
        Self::ALL.map(Self::name).join(", ")
    }
}

impl fmt::Display for IntegratorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An integrator name that is not one of [`IntegratorKind::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown integrator '{name}'; valid integrators are: {valid}")]
pub struct UnknownIntegrator {
    /// What was asked for.
    pub name: String,
    /// The valid names, comma-separated.
    pub valid: String,
}

impl FromStr for IntegratorKind {
    type Err = UnknownIntegrator;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownIntegrator {
                name: s.to_owned(),
                valid: Self::valid_names(),
            })
    }
}
