//! Emission: emitters (what is born, where, when and how fast), and the
//! random numbers and sampling they use.

pub mod emitter;
pub mod rng;
pub mod sample;

pub use emitter::{DeathSource, EMITTERS, Emitter, EmitterKind, Progress};
