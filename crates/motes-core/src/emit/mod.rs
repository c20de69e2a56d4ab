//! Emission: the random numbers and the sampling of birth positions,
//! velocities and values that emitters use.

pub mod rng;
pub mod sample;
