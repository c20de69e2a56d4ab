//! Emission: emitters (what is born, where, when and how fast), and the
//! random numbers and sampling they use.

pub mod emitter;
mod stand_in;

pub use emitter::{DeathSource, EMITTERS, Emitter, EmitterKind, Progress};
pub use stand_in::{rng, sample};
