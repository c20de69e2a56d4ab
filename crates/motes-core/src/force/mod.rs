//! Force objects: black boxes that add their part into the accumulators.
//!
//! Each force sees whole arrays ([`ParticleView`]) and adds into `f`
//! (N, `n × dim`); it never sees one particle at a time. Unary forces
//! (gravity, drag, fields) touch each particle once; n-ary ones (springs)
//! touch the particles they join.

mod buoyancy;
mod drag;
mod fields;
mod gravity;
mod mouse;
mod nbody;
mod springs;
mod turbulence;

pub use buoyancy::Buoyancy;
pub use drag::Drag;
pub use fields::{Attractor, Vortex, Wind};
pub use gravity::Gravity;
pub use mouse::MouseSpring;
pub use nbody::{NBodyGravity, NBodyMethod};
pub use springs::DampedSprings;
pub use turbulence::Turbulence;

use std::any::Any;

use motes_ode::Real;

use crate::kinds::{Declared, ForceKind, kinds};
use crate::{MotesError, ParticleView};

/// Every force kind, in the order documentation lists them: the one list
/// the binding, the scene format and the viewer are made from (see
/// [`kinds`](crate::kinds)).
pub static FORCES: &[ForceKind] = kinds!(
    ForceKind;
    Gravity,
    Drag,
    DampedSprings,
    Attractor,
    Vortex,
    NBodyGravity,
    MouseSpring,
    Wind,
    Turbulence,
    Buoyancy,
);

/// The scratch space of one force object: buffers and trees it reuses from
/// one evaluation to the next. The world keeps one per force in its
/// workspace, so that a force's [`apply`](Force::apply) needs only `&self`
/// and the model (the force objects) stays constant while the world steps.
#[derive(Default)]
pub struct Scratch(Option<Box<dyn Any + Send + Sync>>);

impl Scratch {
    /// The scratch as an `S`, made with `S::default()` on first use (or when
    /// it held another type).
    pub fn get<S: Default + Send + Sync + 'static>(&mut self) -> &mut S {
        if !self.0.as_ref().is_some_and(|b| b.is::<S>()) {
            self.0 = Some(Box::new(S::default()));
        }
        self.0
            .as_mut()
            .and_then(|b| b.downcast_mut::<S>())
            .expect("just made")
    }
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Scratch(..)"
        } else {
            "Scratch(empty)"
        })
    }
}

/// A force object (Witkin's "black box").
pub trait Force<T: Real>: Send + Sync {
    /// A short name for messages, as the user would spell the force
    /// (`"Springs"`).
    fn name(&self) -> String;

    /// Checks the force against the system it is added to and completes
    /// what depends on the state (such as default rest lengths). Called once,
    /// by [`World::add_force`](crate::World::add_force). A force that names
    /// particles by index resolves them to [`ParticleId`](crate::ParticleId)s
    /// here.
    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        let _ = p;
        Ok(())
    }

    /// Called before the next evaluation when particles were added or
    /// removed since [`bind`](Force::bind) (the store's
    /// [`epoch`](crate::ParticleSystem::epoch) changed): a force that names
    /// particles finds them again by id, and drops what joined a particle
    /// that is gone. Forces that name no particle need nothing.
    fn rebind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        let _ = p;
        Ok(())
    }

    /// Makes the scratch the force will need, once it is bound (or rebound)
    /// to `p`, so that the first evaluation allocates nothing. Optional: an
    /// evaluation makes what it finds missing.
    fn prepare(&self, p: &ParticleView<'_, T>, scratch: &mut Scratch) {
        let _ = (p, scratch);
    }

    /// Adds this force at time `t` (s) into the accumulators `f` (N).
    /// `scratch` is this force's own, kept by the world between calls.
    fn apply(
        &self,
        p: &ParticleView<'_, T>,
        t: T,
        f: &mut [T],
        scratch: &mut Scratch,
    ) -> Result<(), MotesError>;

    /// The particle pairs this force joins (springs), by their current
    /// index; none for the others.
    fn particle_pairs(&self) -> &[[usize; 2]] {
        &[]
    }

    /// Potential energy (J) of the conservative part of the force; 0 for
    /// forces without one (see [`has_potential`](Force::has_potential)).
    fn potential_energy(&self, p: &ParticleView<'_, T>) -> T {
        let _ = p;
        T::zero()
    }

    /// Whether [`potential_energy`](Force::potential_energy) is this
    /// force's potential `U` (`f = −∇U` for its part that depends on
    /// positions only), so that kinetic plus potential energy holds its
    /// work. `false` (the default) for forces that have none: those that
    /// depend on velocity (drag, wind), fields whose curl is not zero (a
    /// vortex: its work around the axis is not zero, so no potential
    /// exists), time-dependent ones, user callbacks.
    fn has_potential(&self) -> bool {
        false
    }

    /// Whether the force may depend on velocities (drag, damping, user
    /// callbacks: yes). Conservative default: `true`.
    fn depends_on_velocity(&self) -> bool {
        true
    }

    /// The force as a [`LocalForce`], when its value at a particle depends
    /// only on that particle's own state (gravity, drag, fields). The engine
    /// then evaluates it block by block, fused with the integrator update
    /// and the colliders, and in parallel.
    fn as_local(&self) -> Option<&dyn LocalForce<T>> {
        None
    }
}

/// A force whose value at each particle depends only on that particle's
/// position, velocity, mass and the time.
///
/// [`apply_local`](LocalForce::apply_local) may be called on any contiguous
/// block of particles, from any thread; for the same particle it must add
/// exactly what [`Force::apply`] adds, so that fused, blocked and parallel
/// evaluation give bitwise the same result as the plain one.
pub trait LocalForce<T: Real>: Sync {
    /// Adds the force on the particles of `p` (a block) into `f` (N).
    fn apply_local(&self, p: &ParticleView<'_, T>, t: T, f: &mut [T]);

    /// Writes `0 + force` into `f`: what clearing `f` and then
    /// [`apply_local`](LocalForce::apply_local) give, bit for bit (`0 + x`
    /// differs from `x` for `x = −0`), without the separate clearing pass.
    fn assign_local(&self, p: &ParticleView<'_, T>, t: T, f: &mut [T]) {
        f.fill(T::zero());
        self.apply_local(p, t, f);
    }
}

/// The block evaluation of a built-in local force, compiled once per SIMD
/// level: [`local_kernels`] writes the force's [`LocalForce`] methods as
/// [`dispatch`](crate::simd::dispatch)es of these (both
/// `#[inline(always)]` in every implementation, so that the whole loop is
/// compiled for each level).
pub(crate) trait BlockForce<T: Real>: Sync {
    /// What [`LocalForce::apply_local`] does.
    fn add_block(&self, p: &ParticleView<'_, T>, t: T, f: &mut [T]);

    /// What [`LocalForce::assign_local`] does.
    #[inline(always)]
    fn assign_block(&self, p: &ParticleView<'_, T>, t: T, f: &mut [T]) {
        f.fill(T::zero());
        self.add_block(p, t, f);
    }
}

/// One call of a [`BlockForce`] as a [`Kernel`](crate::simd::Kernel).
pub(crate) struct BlockKernel<'a, 'v, F: ?Sized, T> {
    /// The force.
    pub force: &'a F,
    /// The block of particles.
    pub p: &'a ParticleView<'v, T>,
    /// The time (s).
    pub t: T,
    /// The block's accumulators (N).
    pub f: &'a mut [T],
    /// Whether to write `0 + force` ([`BlockForce::assign_block`]) rather
    /// than add.
    pub assign: bool,
}

impl<T: Real, F: BlockForce<T> + ?Sized> crate::simd::Kernel for BlockKernel<'_, '_, F, T> {
    type Output = ();
    #[inline(always)]
    fn run<const L: u8>(self) {
        if self.assign {
            self.force.assign_block(self.p, self.t, self.f);
        } else {
            self.force.add_block(self.p, self.t, self.f);
        }
    }
}

/// Implements [`LocalForce`] of a force in terms of its [`BlockForce`],
/// dispatched to the SIMD level in use.
macro_rules! local_kernels {
    () => {
        fn apply_local(&self, p: &ParticleView<'_, T>, t: T, f: &mut [T]) {
            crate::simd::dispatch(crate::force::BlockKernel {
                force: self,
                p,
                t,
                f,
                assign: false,
            });
        }
        fn assign_local(&self, p: &ParticleView<'_, T>, t: T, f: &mut [T]) {
            crate::simd::dispatch(crate::force::BlockKernel {
                force: self,
                p,
                t,
                f,
                assign: true,
            });
        }
    };
}
pub(crate) use local_kernels;

/// Implements [`Force::apply`] and [`Force::as_local`] of a local force in
/// terms of its [`LocalForce::apply_local`].
macro_rules! local_force {
    () => {
        fn apply(
            &self,
            p: &ParticleView<'_, T>,
            t: T,
            f: &mut [T],
            _scratch: &mut crate::force::Scratch,
        ) -> Result<(), MotesError> {
            crate::force::apply_local_parallel(self, p, t, f);
            Ok(())
        }
        fn as_local(&self) -> Option<&dyn crate::force::LocalForce<T>> {
            Some(self)
        }
    };
}
pub(crate) use local_force;

/// Applies a local force over all particles, in parallel chunks when large.
pub(crate) fn apply_local_parallel<T: Real, F: LocalForce<T> + ?Sized>(
    force: &F,
    p: &ParticleView<'_, T>,
    t: T,
    f: &mut [T],
) {
    use rayon::prelude::*;
    let d = p.dim;
    crate::parallel::run(p.len(), |split| {
        if split {
            let ch = crate::parallel::CHUNK;
            f.par_chunks_mut(ch * d).enumerate().for_each(|(k, f)| {
                force.apply_local(&p.slice(k * ch, k * ch + f.len() / d), t, f);
            });
        } else {
            force.apply_local(p, t, f);
        }
    });
}
