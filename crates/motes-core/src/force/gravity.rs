//! Uniform gravity, `f = m g`.

use motes_ode::Real;

use crate::force::{BlockForce, LocalForce, local_force, local_kernels};
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};

use crate::math::{check_dim, check_vector, dot};
use crate::{Force, MotesError, ParticleView};

/// Uniform gravity: every particle feels `f = m g`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gravity<T> {
    /// Acceleration of gravity `g` (m/s²), 2 or 3 components.
    pub g: Vec<T>,
}

impl<T: Real> Gravity<T> {
    /// Gravity of acceleration `g` (m/s²), e.g. `[0, -9.81, 0]`.
    pub fn new(g: &[T]) -> Result<Self, MotesError> {
        check_vector("Gravity g", g)?;
        Ok(Self { g: g.to_vec() })
    }

    /// The same force in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<Gravity<U>, MotesError> {
        Gravity::new(&crate::math::cast_all(&self.g))
    }

    /// Standard gravity (m/s²), the conventional value of ISO 80000-3.
    pub const STANDARD: f64 = 9.80665;

    /// Standard gravity along −y, in `dim` = 2 or 3 dimensions.
    pub fn earth(dim: usize) -> Result<Self, MotesError> {
        let g = T::lit(-Self::STANDARD);
        match dim {
            2 => Self::new(&[T::zero(), g]),
            3 => Self::new(&[T::zero(), g, T::zero()]),
            _ => Err(MotesError::InvalidDimension { dim }),
        }
    }
}

impl<T: Real> Force<T> for Gravity<T> {
    fn depends_on_velocity(&self) -> bool {
        false
    }

    fn name(&self) -> String {
        "Gravity".into()
    }

    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        check_dim("Gravity g", self.g.len(), p.dim)
    }

    local_force!();

    fn has_potential(&self) -> bool {
        true
    }

    /// `U = −Σ m g·x` (J), zero at the origin. Pinned particles count too,
    /// though they never move.
    fn potential_energy(&self, p: &ParticleView<'_, T>) -> T {
        p.x.chunks_exact(p.dim)
            .zip(p.m)
            .map(|(x, &m)| -m * dot(&self.g, x))
            .sum()
    }
}

impl<T: Real> BlockForce<T> for Gravity<T> {
    #[inline(always)]
    fn add_block(&self, p: &ParticleView<'_, T>, _t: T, f: &mut [T]) {
        #[inline(always)]
        fn kernel<T: Real, const D: usize>(g: &[T], m: &[T], f: &mut [T]) {
            let g: [T; D] = std::array::from_fn(|c| g[c]);
            for (f, &m) in f.chunks_exact_mut(D).zip(m) {
                for c in 0..D {
                    f[c] += m * g[c];
                }
            }
        }
        match p.dim {
            2 => kernel::<T, 2>(&self.g, p.m, f),
            _ => kernel::<T, 3>(&self.g, p.m, f),
        }
    }

    #[inline(always)]
    fn assign_block(&self, p: &ParticleView<'_, T>, _t: T, f: &mut [T]) {
        #[inline(always)]
        fn kernel<T: Real, const D: usize>(g: &[T], m: &[T], f: &mut [T]) {
            let g: [T; D] = std::array::from_fn(|c| g[c]);
            for (f, &m) in f.chunks_exact_mut(D).zip(m) {
                for c in 0..D {
                    f[c] = T::zero() + m * g[c];
                }
            }
        }
        match p.dim {
            2 => kernel::<T, 2>(&self.g, p.m, f),
            _ => kernel::<T, 3>(&self.g, p.m, f),
        }
    }
}

impl<T: Real> LocalForce<T> for Gravity<T> {
    local_kernels!();
}

impl<T: Real> Declared for Gravity<T> {
    const SPEC: Spec = Spec {
        name: "Gravity",
        scene_type: "gravity",
        category: Category::Force,
        in_scenes: true,
        doc: "Uniform gravity: every particle feels `f = m g`.",
        params: &[
            Param::new("g", ParamKind::Vector, "m/s²", "acceleration of gravity")
                .default(ParamDefault::Derived(
                    "standard gravity, 9.80665 m/s² along −y",
                ))
                .tunable(),
        ],
    };

    fn from_params(p: &Params, dim: usize) -> Result<Self, MotesError> {
        match p.numbers::<T>("g") {
            Some(g) => Self::new(&g),
            None => Self::earth(dim),
        }
    }
}
