//! The lecture's mouse spring: a damped spring from one particle to a point
//! that the user drags.

use motes_ode::Real;

use crate::force::Scratch;
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};

use crate::math::{check_at_least, check_vector};
use crate::{Force, MotesError, ParticleId, ParticleView};

/// A zero-length damped spring pulling one particle toward a point:
/// `f = −k_s (x − p) − k_d v` on that particle alone (N), nothing on the
/// others. The interaction of Witkin's notes: grab a particle, drag the
/// point, release. Changing the point means replacing the force
/// ([`World::set_force`](crate::World::set_force)); it is cheap.
///
/// The particle is named by index when the force is made and followed by
/// id once it is bound: when particles before it are removed, it keeps
/// pulling the same particle; when that particle is removed, it pulls
/// nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct MouseSpring<T> {
    /// The particle pulled (its index; kept current as particles come and go).
    pub particle: usize,
    /// The particle's id, once bound; `None` also after it was removed.
    id: Option<ParticleId>,
    /// Whether the particle was removed.
    gone: bool,
    /// The point it is pulled toward (m).
    pub point: Vec<T>,
    /// Stiffness `k_s` (N/m), ≥ 0.
    pub stiffness: T,
    /// Damping `k_d` (N·s/m), ≥ 0, against the particle's own velocity.
    pub damping: T,
}

impl<T: Real> MouseSpring<T> {
    /// A mouse spring on `particle` toward `point` (m).
    pub fn new(particle: usize, point: &[T], stiffness: T, damping: T) -> Result<Self, MotesError> {
        check_vector("MouseSpring point", point)?;
        check_at_least("MouseSpring stiffness", stiffness, 0.0)?;
        check_at_least("MouseSpring damping", damping, 0.0)?;
        Ok(Self {
            particle,
            id: None,
            gone: false,
            point: point.to_vec(),
            stiffness,
            damping,
        })
    }

    /// The same force in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<MouseSpring<U>, MotesError> {
        MouseSpring::new(
            self.particle,
            &crate::math::cast_all(&self.point),
            crate::math::cast(self.stiffness),
            crate::math::cast(self.damping),
        )
    }
}

impl<T: Real> Force<T> for MouseSpring<T> {
    fn name(&self) -> String {
        "MouseSpring".into()
    }

    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        crate::math::check_dim("MouseSpring point", self.point.len(), p.dim)?;
        if self.particle >= p.len() {
            return Err(MotesError::IndexOutOfRange {
                what: "MouseSpring particle".into(),
                index: self.particle as i64,
                len: p.len(),
            });
        }
        self.id = p.ids.get(self.particle).copied();
        self.gone = false;
        Ok(())
    }

    fn rebind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        match self.id.and_then(|id| p.index_of(id)) {
            Some(i) => self.particle = i,
            None => self.gone = true,
        }
        Ok(())
    }

    fn apply(
        &self,
        p: &ParticleView<'_, T>,
        _t: T,
        f: &mut [T],
        _scratch: &mut Scratch,
    ) -> Result<(), MotesError> {
        if self.gone {
            return Ok(());
        }
        let d = p.dim;
        let i = self.particle;
        for k in 0..d {
            let x = p.x[i * d + k];
            let v = p.v[i * d + k];
            f[i * d + k] -= self.stiffness * (x - self.point[k]) + self.damping * v;
        }
        Ok(())
    }

    fn has_potential(&self) -> bool {
        true
    }

    fn potential_energy(&self, p: &ParticleView<'_, T>) -> T {
        if self.gone {
            return T::zero();
        }
        let d = p.dim;
        let mut e = T::zero();
        for k in 0..d {
            let dx = p.x[self.particle * d + k] - self.point[k];
            e += dx * dx;
        }
        T::lit(0.5) * self.stiffness * e
    }
}

impl<T: Real> Declared for MouseSpring<T> {
    const SPEC: Spec = Spec {
        name: "MouseSpring",
        scene_type: "mouse_spring",
        category: Category::Force,
        in_scenes: false,
        doc: "The mouse spring: `f = −k_s (x − p) − k_d v` on one particle, toward a point p the user drags.",
        params: &[
            Param::new("particle", ParamKind::Index, "", "the particle pulled"),
            Param::new(
                "point",
                ParamKind::Vector,
                "m",
                "the point it is pulled toward",
            ),
            Param::new(
                "stiffness",
                ParamKind::Number,
                "N/m",
                "spring stiffness k_s",
            )
            .default(ParamDefault::Number(10.0))
            .min(0.0)
            .tunable(),
            Param::new(
                "damping",
                ParamKind::Number,
                "N·s/m",
                "damping k_d against the particle's velocity",
            )
            .default(ParamDefault::Number(0.1))
            .min(0.0)
            .tunable(),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let i = p.index("particle");
        let particle = usize::try_from(i).map_err(|_| MotesError::IndexOutOfRange {
            what: "MouseSpring particle".into(),
            index: i,
            len: 0,
        })?;
        let point = p.numbers::<T>("point").unwrap_or_default();
        Self::new(particle, &point, p.number("stiffness"), p.number("damping"))
    }
}
