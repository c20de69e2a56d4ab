//! The motes engine: Witkin's particle system, its force objects and its
//! colliders, advanced by any integrator of [`motes_ode`].
//!
//! The layers, as data flows through one [`World::step`]:
//!
//! 1. **Integrate.** The [`World`] hands the integrator a view of its
//!    [`ParticleSystem`] and force objects as an [`motes_ode::OdeSystem`]
//!    (state `[x, v]`) or [`motes_ode::SecondOrderSystem`]. Each derivative
//!    evaluation is the lecture's derivEval loop: clear the force
//!    accumulators, let every [`Force`] add its part over whole arrays,
//!    gather `[v, f/m]`.
//! 2. **Collide.** Between steps, where a velocity jump belongs, every
//!    [`Collider`] detects particles within ε of it and heading in — or,
//!    with [`Detection::Continuous`], sweeps each particle's motion over the
//!    step to its first time of impact (with rk45: the integrator stops
//!    its step at the impact, located on the step's continuous extension,
//!    [`Collider::time_of_impact_along`]) — and responds (`v' = v_T − k_r
//!    v_N`, resting contact, friction; or slide, stick, kill).
//! 3. **Check.** A non-finite position or velocity stops the run with an
//!    error that names the particle.
//!
//! Everything is generic over [`Real`] (`f64` by default, `f32` for large
//! runs).
//!
//! # Example
//! ```
//! use motes_core::prelude::*;
//!
//! // a ball dropped from 1 m onto a ground plane
//! let mut ps = ParticleSystem::<f64>::new(3).unwrap();
//! ps.add_particles(&[0.0, 1.0, 0.0], None, Masses::Uniform(1.0)).unwrap();
//! let mut world = World::new(ps);
//! world.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap())).unwrap();
//! world
//!     .add_collider(Box::new(PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], 0.5, 0.0).unwrap()))
//!     .unwrap();
//! world.step(1e-3, IntegratorKind::SymplecticEuler, 2000).unwrap();
//! assert!(world.particles().positions()[1] >= -1e-12);
//! ```

mod collide;
pub mod emit;
mod error;
mod flow;
mod force;
mod fused;
pub mod interrupt;
pub mod kinds;
mod life;
mod math;
mod parallel;
mod particles;
pub mod simd;
mod world;

pub use collide::{
    BoxCollider, Capsule, CapsuleCollider, CastShape, Collider, Contact, ContactBlock, Cylinder,
    CylinderCollider, Detection, HitRecord, Key, MAX_HITS, Motion, OrientedBox, PATH_SAMPLES,
    Placement, Plane, PlaneCollider, Pose, Reaction, Response, Shape, ShapeCollider, Sphere,
    SphereCollider, SweptBoxes, TriangleMesh, TriangleMeshCollider,
};
pub use emit::emitter::{DeathSource, Emitter, Progress};
pub use error::MotesError;
pub use flow::{FlowField, FlowSystem, RotationFlow, UniformFlow};
pub use force::*;
pub use interrupt::{Interrupt, MAX_STEPS, POLL_INTERVAL, check_steps};
pub use life::{KillRule, Region, default_max_particles};
pub use motes_ode::{AdaptiveStats, IntegratorKind, Real};
pub use parallel::{
    MAX_THREADS_CAP, max_threads, num_threads, set_num_threads, threads_from_env, triad_bandwidth,
};
pub use particles::{
    AGE, Attributes, BUILT_IN, COLOR, DIM_WIDE, EMITTER, HIT_NORMAL, HIT_POSITION, HIT_TIME, HITS,
    LIFETIME, MAX_ATTRIBUTE_WIDTH, Masses, ParticleId, ParticleSystem, ParticleView, RADIUS, Remap,
    built_in_width, check_attribute_name,
};
pub use simd::{SimdLevel, set_simd_level, simd_level, simd_level_from_env, supported_levels};
pub use world::{Model, Plan, Route, Stage, State, Workspace, World};

/// The names most programs need.
pub mod prelude {
    pub use crate::{
        Attractor, Collider, DampedSprings, Drag, FlowField, FlowSystem, Force, Gravity,
        IntegratorKind, Masses, MotesError, MouseSpring, ParticleSystem, PlaneCollider, Real,
        RotationFlow, UniformFlow, Vortex, World,
    };
}
