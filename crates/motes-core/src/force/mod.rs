//! Force objects: black boxes that add their part into the accumulators.
//!
//! Each force sees whole arrays ([`ParticleView`]) and adds into `f`
//! (N, `n × dim`); it never sees one particle at a time. Unary forces
//! (gravity, drag, fields) touch each particle once; n-ary ones (springs)
//! touch the particles they join.

mod drag;
mod fields;
mod gravity;
mod springs;

pub use drag::Drag;
pub use fields::{Attractor, Vortex};
pub use gravity::Gravity;
pub use springs::DampedSprings;

use motes_ode::Real;

use crate::{MotesError, ParticleView};

/// A force object (Witkin's "black box").
pub trait Force<T: Real>: Send + Sync {
    /// A short name for messages, as the user would spell the force
    /// (`"Springs"`).
    fn name(&self) -> String;

    /// Checks the force against the system it is added to and completes
    /// what depends on the state (such as default rest lengths). Called once,
    /// by [`World::add_force`](crate::World::add_force).
    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        let _ = p;
        Ok(())
    }

    /// Adds this force at time `t` (s) into the accumulators `f` (N).
    fn apply(&mut self, p: &ParticleView<'_, T>, t: T, f: &mut [T]) -> Result<(), MotesError>;

    /// Potential energy (J) of the conservative part of the force; 0 for
    /// forces without one (drag, fields, user callbacks).
    fn potential_energy(&self, p: &ParticleView<'_, T>) -> T {
        let _ = p;
        T::zero()
    }
}
