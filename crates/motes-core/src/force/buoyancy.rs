//! Buoyancy: a force along an axis proportional to how far a particle
//! attribute (temperature) is above an ambient value, `f = b (a − a₀) ê` —
//! what lifts hot smoke and fire.

use motes_ode::Real;

use crate::force::{BlockForce, LocalForce, local_force, local_kernels};
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec, Value};
use crate::math::{check_dim, check_vector, norm};
use crate::{Force, MotesError, ParticleView};

/// `f = b (a − a₀) ê` on every particle with the attribute `a` (a scalar
/// attribute, such as `temperature`); particles of a system without it
/// feel nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Buoyancy<T> {
    /// The unit direction `ê` (default +y).
    direction: Option<Vec<T>>,
    /// Strength `b` (N per unit of the attribute).
    strength: T,
    /// Ambient value `a₀` of the attribute.
    ambient: T,
    /// The attribute's name.
    attribute: String,
}

impl<T: Real> Buoyancy<T> {
    /// Buoyancy along `direction` (normalised; `None`: +y) of `strength` (N
    /// per unit of `attribute` above `ambient`).
    pub fn new(
        direction: Option<&[T]>,
        strength: T,
        ambient: T,
        attribute: &str,
    ) -> Result<Self, MotesError> {
        crate::particles::check_attribute_name(attribute)?;
        let direction = match direction {
            None => None,
            Some(d) => {
                check_vector("Buoyancy direction", d)?;
                let len = norm(d);
                if !(len > T::zero()) {
                    return Err(MotesError::parameter(
                        "Buoyancy direction",
                        "must have non-zero length",
                        format!("{d:?}"),
                    ));
                }
                Some(d.iter().map(|&c| c / len).collect())
            }
        };
        for (what, x) in [("strength", strength), ("ambient", ambient)] {
            if !x.is_finite() {
                return Err(MotesError::parameter(
                    format!("Buoyancy {what}"),
                    "must be finite",
                    x,
                ));
            }
        }
        Ok(Self {
            direction,
            strength,
            ambient,
            attribute: attribute.to_owned(),
        })
    }

    /// The same force in another float type.
    pub fn cast<U: Real>(&self) -> Result<Buoyancy<U>, MotesError> {
        use crate::math::{cast, cast_all};
        let d: Option<Vec<U>> = self.direction.as_deref().map(cast_all);
        Buoyancy::new(
            d.as_deref(),
            cast(self.strength),
            cast(self.ambient),
            &self.attribute,
        )
    }
}

impl<T: Real> Force<T> for Buoyancy<T> {
    fn name(&self) -> String {
        "Buoyancy".into()
    }

    fn depends_on_velocity(&self) -> bool {
        false
    }

    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        match &self.direction {
            Some(d) => check_dim("Buoyancy direction", d.len(), p.dim),
            None => {
                let mut up = vec![T::zero(); p.dim];
                up[1] = T::one();
                self.direction = Some(up);
                Ok(())
            }
        }
    }

    local_force!();
}

impl<T: Real> BlockForce<T> for Buoyancy<T> {
    #[inline(always)]
    fn add_block(&self, p: &ParticleView<'_, T>, _t: T, f: &mut [T]) {
        let (Some(a), Some(e)) = (p.attribute(&self.attribute), self.direction.as_deref()) else {
            return;
        };
        if p.attributes.width(&self.attribute) != Some(1) {
            return;
        }
        let d = p.dim;
        for (f, &a) in f.chunks_exact_mut(d).zip(a) {
            let s = self.strength * (a - self.ambient);
            for (f, &e) in f.iter_mut().zip(e) {
                *f += s * e;
            }
        }
    }
}

impl<T: Real> LocalForce<T> for Buoyancy<T> {
    local_kernels!();
}

impl<T: Real> Declared for Buoyancy<T> {
    const SPEC: Spec = Spec {
        name: "Buoyancy",
        scene_type: "buoyancy",
        category: Category::Force,
        in_scenes: true,
        doc: "Buoyancy: f = strength (a − ambient) ê along direction ê, a the particle's attribute (temperature); particles without it feel nothing.",
        params: &[
            Param::new(
                "strength",
                ParamKind::Number,
                "N",
                "force per unit of the attribute above ambient",
            )
            .default(ParamDefault::Number(1.0))
            .tunable(),
            Param::new(
                "ambient",
                ParamKind::Number,
                "",
                "the attribute's ambient value",
            )
            .default(ParamDefault::Number(0.0))
            .tunable(),
            Param::new(
                "attribute",
                ParamKind::Name,
                "",
                "the scalar attribute it reads",
            )
            .default(ParamDefault::Choice("temperature")),
            Param::new(
                "direction",
                ParamKind::Vector,
                "",
                "the direction of the force",
            )
            .default(ParamDefault::Derived("+y")),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let d = p.numbers::<T>("direction");
        let name = match p.get("attribute") {
            Value::Name(n) | Value::Choice(n) => n.clone(),
            _ => "temperature".into(),
        };
        Self::new(
            d.as_deref(),
            p.number("strength"),
            p.number("ambient"),
            &name,
        )
    }
}
