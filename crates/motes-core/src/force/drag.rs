//! Viscous drag, `f = −k v`.

use motes_ode::Real;

use crate::force::{BlockForce, LocalForce, local_force, local_kernels};
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};

use crate::math::check_at_least;
use crate::{Force, MotesError, ParticleView};

/// Viscous drag: `f = −k v` on every particle (the lecture's `p->f -= F->k * p->v`).
#[derive(Debug, Clone, PartialEq)]
pub struct Drag<T> {
    /// Drag coefficient `k` (kg/s), `k ≥ 0`.
    pub k: T,
}

impl<T: Real> Drag<T> {
    /// Drag with coefficient `k` (kg/s).
    pub fn new(k: T) -> Result<Self, MotesError> {
        check_at_least("Drag k", k, 0.0)?;
        Ok(Self { k })
    }

    /// The same force in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<Drag<U>, MotesError> {
        Drag::new(crate::math::cast(self.k))
    }
}

impl<T: Real> Force<T> for Drag<T> {
    fn name(&self) -> String {
        "Drag".into()
    }

    local_force!();
}

impl<T: Real> BlockForce<T> for Drag<T> {
    #[inline(always)]
    fn add_block(&self, p: &ParticleView<'_, T>, _t: T, f: &mut [T]) {
        let k = self.k;
        for (f, &v) in f.iter_mut().zip(p.v) {
            *f -= k * v;
        }
    }

    #[inline(always)]
    fn assign_block(&self, p: &ParticleView<'_, T>, _t: T, f: &mut [T]) {
        let k = self.k;
        for (f, &v) in f.iter_mut().zip(p.v) {
            *f = T::zero() - k * v;
        }
    }
}

impl<T: Real> LocalForce<T> for Drag<T> {
    local_kernels!();
}

impl<T: Real> Declared for Drag<T> {
    const SPEC: Spec = Spec {
        name: "Drag",
        scene_type: "drag",
        category: Category::Force,
        in_scenes: true,
        doc: "Viscous drag: `f = −k v` on every particle.",
        params: &[
            Param::new("k", ParamKind::Number, "kg/s", "drag coefficient")
                .default(ParamDefault::Number(0.1))
                .min(0.0)
                .tunable(),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        Self::new(p.number("k"))
    }
}
