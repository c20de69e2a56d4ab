//! Force fields of position: a radial attractor and a vortex.
//!
//! Both have the same magnitude law in the distance `d` from their centre
//! (or axis), Plummer-softened:
//!
//! `|f| = strength · d / (d² + s²)^((p+1)/2)`
//!
//! with falloff exponent `p ≥ 0` and softening length `s ≥ 0` (m). Far from
//! the centre (`d ≫ s`) this is `strength · d^(−p)`: `p = 0` a constant
//! magnitude, `p = 2` an inverse square. Near it the force goes smoothly to
//! zero, linearly in `d`, so a particle can pass through the centre without
//! the direction flipping discontinuously (which would force adaptive
//! integrators into tiny steps). With `s = 0` the law is exact `d^(−p)` and a
//! particle exactly at the centre (or on the axis) feels nothing.
//!
//! **Energy.** The attractor is conservative: `f = −∇U` with
//! `U(d) = strength · (d² + s²)^((1−p)/2) / (1 − p)` per particle (`p ≠ 1`;
//! `p = 1`: `strength · ½ ln(d² + s²)`), zero at infinity for `p > 1`. The
//! vortex has no potential: its field circles the axis, so its work around a
//! circle of radius `d` is `2π d |f|(d)`, not zero; the energy of a system
//! with one is not conserved, and `potential_energy` leaves the vortex out.

use motes_ode::Real;

use crate::force::{BlockForce, LocalForce, local_force, local_kernels};
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};
use crate::math::{check_at_least, check_dim, check_vector, dot, norm};
use crate::{Force, MotesError, ParticleView};

/// Common magnitude law of the fields.
#[derive(Debug, Clone, PartialEq)]
struct Falloff<T> {
    strength: T,
    falloff: T,
    softening: T,
}

impl<T: Real> Falloff<T> {
    fn new(kind: &str, strength: T, falloff: T, softening: T) -> Result<Self, MotesError> {
        if !strength.is_finite() {
            return Err(MotesError::parameter(
                format!("{kind} strength"),
                "must be finite",
                strength,
            ));
        }
        check_at_least(&format!("{kind} falloff"), falloff, 0.0)?;
        check_at_least(&format!("{kind} softening"), softening, 0.0)?;
        Ok(Self {
            strength,
            falloff,
            softening,
        })
    }

    /// The potential `U(d)` (J) whose gradient is the radial force
    /// `|f|(d)`: `strength · (d² + s²)^((1−p)/2) / (1 − p)`, or
    /// `strength · ½ ln(d² + s²)` for `p = 1`.
    fn potential(&self, d: T) -> T {
        let r2 = d * d + self.softening * self.softening;
        let one = T::one();
        if self.falloff == one {
            self.strength * T::lit(0.5) * r2.ln()
        } else {
            let e = (one - self.falloff) * T::lit(0.5);
            self.strength * r2.powf(e) / (one - self.falloff)
        }
    }

    /// `|f| / d = strength · (d² + s²)^(−(p+1)/2)`: the factor that turns
    /// the offset vector (of length `d`) into the force.
    #[inline]
    fn per_distance(&self, d: T) -> T {
        let r2 = d * d + self.softening * self.softening;
        self.strength * r2.powf(-T::lit(0.5) * (self.falloff + T::one()))
    }
}

/// A radial field: pulls particles toward `center` (strength > 0) or pushes
/// them away (strength < 0), `f = |f|(d) · (c − x)/d`.
#[derive(Debug, Clone, PartialEq)]
pub struct Attractor<T> {
    center: Vec<T>,
    law: Falloff<T>,
}

impl<T: Real> Attractor<T> {
    /// An attractor at `center` (m) of `strength` (N at unit distance when
    /// `s = 0`), falloff exponent `falloff` and softening length `softening` (m).
    pub fn new(center: &[T], strength: T, falloff: T, softening: T) -> Result<Self, MotesError> {
        check_vector("Attractor center", center)?;
        Ok(Self {
            center: center.to_vec(),
            law: Falloff::new("Attractor", strength, falloff, softening)?,
        })
    }
}

impl<T: Real> Attractor<T> {
    /// The centre (m).
    pub fn center(&self) -> &[T] {
        &self.center
    }
    /// Strength (N), falloff exponent, softening length (m).
    pub fn law(&self) -> (T, T, T) {
        (self.law.strength, self.law.falloff, self.law.softening)
    }
    /// The same field in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<Attractor<U>, MotesError> {
        use crate::math::{cast, cast_all};
        let (s, p, e) = self.law();
        Attractor::new(&cast_all(&self.center), cast(s), cast(p), cast(e))
    }
}

impl<T: Real> Force<T> for Attractor<T> {
    fn name(&self) -> String {
        "Attractor".into()
    }

    fn depends_on_velocity(&self) -> bool {
        false
    }

    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        check_dim("Attractor center", self.center.len(), p.dim)
    }

    fn has_potential(&self) -> bool {
        true
    }

    /// `U = Σ strength · (d² + s²)^((1−p)/2) / (1 − p)` (J; `p = 1`:
    /// `Σ strength · ½ ln(d² + s²)`), `d` each particle's distance from
    /// the centre; zero at infinity for `p > 1`. Pinned particles count
    /// too, though they never move.
    fn potential_energy(&self, p: &ParticleView<'_, T>) -> T {
        let d = p.dim;
        let mut r = [T::zero(); 3];
        p.x.chunks_exact(d)
            .map(|x| {
                for c in 0..d {
                    r[c] = self.center[c] - x[c];
                }
                self.law.potential(norm(&r[..d]))
            })
            .sum()
    }

    local_force!();
}

impl<T: Real> BlockForce<T> for Attractor<T> {
    #[inline(always)]
    fn add_block(&self, p: &ParticleView<'_, T>, _t: T, f: &mut [T]) {
        let d = p.dim;
        let mut r = [T::zero(); 3];
        for (x, f) in p.x.chunks_exact(d).zip(f.chunks_exact_mut(d)) {
            for c in 0..d {
                r[c] = self.center[c] - x[c];
            }
            let dist = norm(&r[..d]);
            if dist == T::zero() {
                continue;
            }
            let s = self.law.per_distance(dist);
            for c in 0..d {
                f[c] += s * r[c];
            }
        }
    }
}

impl<T: Real> LocalForce<T> for Attractor<T> {
    local_kernels!();
}

/// A vortex: pushes particles around an axis through `center`, tangentially,
/// right-handed about `axis` for strength > 0. In 2-D the axis is the
/// out-of-plane z axis (counter-clockwise for strength > 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Vortex<T> {
    center: Vec<T>,
    /// Unit axis direction (3-D only).
    axis: [T; 3],
    law: Falloff<T>,
}

impl<T: Real> Vortex<T> {
    /// The axis of a 3-D vortex made without one: +y, the up direction
    /// (gravity's default points along −y).
    pub const DEFAULT_AXIS_3D: [f64; 3] = [0.0, 1.0, 0.0];

    /// A vortex about the line through `center` (m) along `axis` (normalised
    /// here; default [`DEFAULT_AXIS_3D`](Self::DEFAULT_AXIS_3D); a 2-D
    /// vortex turns about z and takes `None`), of `strength` (N), falloff
    /// exponent and softening length (m).
    pub fn new(
        center: &[T],
        axis: Option<&[T]>,
        strength: T,
        falloff: T,
        softening: T,
    ) -> Result<Self, MotesError> {
        check_vector("Vortex center", center)?;
        let axis = match axis {
            None if center.len() == 3 => Self::DEFAULT_AXIS_3D.map(T::lit),
            None => [T::zero(), T::zero(), T::one()],
            Some(a) => {
                check_vector("Vortex axis", a)?;
                if a.len() != 3 {
                    return Err(MotesError::Shape {
                        what: "Vortex axis".into(),
                        expected: "(3,) (a 2-D vortex turns about z and takes no axis)".into(),
                        got: format!("({},)", a.len()),
                    });
                }
                let len = norm(a);
                if !(len > T::zero()) {
                    return Err(MotesError::parameter(
                        "Vortex axis",
                        "must have non-zero length",
                        format!("{a:?}"),
                    ));
                }
                [a[0] / len, a[1] / len, a[2] / len]
            }
        };
        Ok(Self {
            center: center.to_vec(),
            axis,
            law: Falloff::new("Vortex", strength, falloff, softening)?,
        })
    }
}

impl<T: Real> Vortex<T> {
    /// A point on the axis (m).
    pub fn center(&self) -> &[T] {
        &self.center
    }
    /// The unit axis (z in 2-D).
    pub fn axis(&self) -> [T; 3] {
        self.axis
    }
    /// Strength (N), falloff exponent, softening length (m).
    pub fn law(&self) -> (T, T, T) {
        (self.law.strength, self.law.falloff, self.law.softening)
    }
    /// The same field in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<Vortex<U>, MotesError> {
        use crate::math::{cast, cast_all};
        let (s, p, e) = self.law();
        let axis: Vec<U> = cast_all(&self.axis);
        let axis = (self.center.len() == 3).then_some(&axis[..]);
        Vortex::new(&cast_all(&self.center), axis, cast(s), cast(p), cast(e))
    }
}

impl<T: Real> Force<T> for Vortex<T> {
    fn name(&self) -> String {
        "Vortex".into()
    }

    fn depends_on_velocity(&self) -> bool {
        false
    }

    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        check_dim("Vortex center", self.center.len(), p.dim)
    }

    local_force!();
}

impl<T: Real> BlockForce<T> for Vortex<T> {
    #[inline(always)]
    fn add_block(&self, p: &ParticleView<'_, T>, _t: T, f: &mut [T]) {
        let d = p.dim;
        let a = self.axis;
        for (x, f) in p.x.chunks_exact(d).zip(f.chunks_exact_mut(d)) {
            // r⊥ = r − (r·a) a; tangent = a × r⊥ (2-D: a = z, so (−r_y, r_x))
            let t = if d == 2 {
                [-(x[1] - self.center[1]), x[0] - self.center[0], T::zero()]
            } else {
                let r = [
                    x[0] - self.center[0],
                    x[1] - self.center[1],
                    x[2] - self.center[2],
                ];
                let ra = dot(&r, &a);
                let rp = [r[0] - ra * a[0], r[1] - ra * a[1], r[2] - ra * a[2]];
                [
                    a[1] * rp[2] - a[2] * rp[1],
                    a[2] * rp[0] - a[0] * rp[2],
                    a[0] * rp[1] - a[1] * rp[0],
                ]
            };
            // |a × r⊥| = |r⊥| = the distance from the axis
            let dist = norm(&t[..d]);
            if dist == T::zero() {
                continue;
            }
            let s = self.law.per_distance(dist);
            for c in 0..d {
                f[c] += s * t[c];
            }
        }
    }
}

impl<T: Real> LocalForce<T> for Vortex<T> {
    local_kernels!();
}

/// The parameters of the falloff law, shared by the fields.
const fn law(falloff: f64, falloff_doc: &'static str, strength_doc: &'static str) -> [Param; 3] {
    [
        Param::new("strength", ParamKind::Number, "N", strength_doc)
            .default(ParamDefault::Number(1.0))
            .tunable(),
        Param::new("falloff", ParamKind::Number, "", falloff_doc)
            .default(ParamDefault::Number(falloff))
            .min(0.0),
        Param::new("softening", ParamKind::Number, "m", "softening length s")
            .default(ParamDefault::Number(0.01))
            .min(0.0),
    ]
}

const ATTRACTOR_LAW: [Param; 3] = law(
    2.0,
    "exponent p (2: inverse square)",
    "force at unit distance (negative repels)",
);
const VORTEX_LAW: [Param; 3] = law(1.0, "exponent p", "tangential force at unit distance");

impl<T: Real> Declared for Attractor<T> {
    const SPEC: Spec = Spec {
        name: "Attractor",
        scene_type: "attractor",
        category: Category::Force,
        in_scenes: true,
        doc: "A radial field toward a centre: `|f| = strength · d / (d² + s²)^((falloff+1)/2)`.",
        params: &[
            Param::new("center", ParamKind::Vector, "m", "centre"),
            ATTRACTOR_LAW[0],
            ATTRACTOR_LAW[1],
            ATTRACTOR_LAW[2],
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let c = p.numbers::<T>("center").unwrap_or_default();
        Self::new(
            &c,
            p.number("strength"),
            p.number("falloff"),
            p.number("softening"),
        )
    }
}

impl<T: Real> Declared for Vortex<T> {
    const SPEC: Spec = Spec {
        name: "Vortex",
        scene_type: "vortex",
        category: Category::Force,
        in_scenes: true,
        doc: "A swirl about an axis: tangential `|f| = strength · d / (d² + s²)^((falloff+1)/2)`, `d` the distance from the axis; right-handed for strength > 0 (counter-clockwise in 2-D).",
        params: &[
            Param::new("center", ParamKind::Vector, "m", "a point on the axis"),
            Param::new(
                "axis",
                ParamKind::Vector,
                "",
                "the axis direction (3-D only)",
            )
            .default(ParamDefault::Derived("+y, the up direction; z in 2-D")),
            VORTEX_LAW[0],
            VORTEX_LAW[1],
            VORTEX_LAW[2],
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let c = p.numbers::<T>("center").unwrap_or_default();
        let axis = p.numbers::<T>("axis");
        Self::new(
            &c,
            axis.as_deref(),
            p.number("strength"),
            p.number("falloff"),
            p.number("softening"),
        )
    }
}

/// Wind: air moving at `w(t)` drags every particle toward its velocity,
/// `f = k (w(t) − v)`, with an optional gust
/// `w(t) = w₀ (1 + a sin(2π t / T))` of relative amplitude `a` and period
/// `T` (s). Without a gust (`a = 0`) it is [`Drag`](crate::Drag) in air
/// that moves at `w₀`: a particle at rest reaches `w₀` as `1 − e^{−k t/m}`.
#[derive(Debug, Clone, PartialEq)]
pub struct Wind<T> {
    /// Wind velocity `w₀` (m/s), 2 or 3 components.
    pub velocity: Vec<T>,
    /// Drag coefficient `k` (kg/s), ≥ 0.
    pub k: T,
    /// Relative gust amplitude `a`, ≥ 0.
    pub gust: T,
    /// Gust period `T` (s), > 0.
    pub period: T,
}

impl<T: Real> Wind<T> {
    /// Wind of velocity `velocity` (m/s) and drag coefficient `k` (kg/s),
    /// gusting by `gust` (relative) every `period` (s).
    pub fn new(velocity: &[T], k: T, gust: T, period: T) -> Result<Self, MotesError> {
        check_vector("Wind velocity", velocity)?;
        check_at_least("Wind k", k, 0.0)?;
        check_at_least("Wind gust", gust, 0.0)?;
        if !(period > T::zero() && period.is_finite()) {
            return Err(MotesError::parameter(
                "Wind period",
                "must be finite and > 0",
                period,
            ));
        }
        Ok(Self {
            velocity: velocity.to_vec(),
            k,
            gust,
            period,
        })
    }

    /// The same force in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<Wind<U>, MotesError> {
        use crate::math::{cast, cast_all};
        Wind::new(
            &cast_all(&self.velocity),
            cast(self.k),
            cast(self.gust),
            cast(self.period),
        )
    }

    /// The wind velocity (m/s) at time `t` (s), component `c`.
    fn at(&self, t: T) -> [T; 3] {
        let tau = T::lit(std::f64::consts::TAU);
        let scale = if self.gust == T::zero() {
            T::one()
        } else {
            T::one() + self.gust * (tau * t / self.period).sin()
        };
        let mut w = [T::zero(); 3];
        for (w, &v) in w.iter_mut().zip(&self.velocity) {
            *w = scale * v;
        }
        w
    }
}

impl<T: Real> Force<T> for Wind<T> {
    fn name(&self) -> String {
        "Wind".into()
    }

    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        check_dim("Wind velocity", self.velocity.len(), p.dim)
    }

    local_force!();
}

impl<T: Real> BlockForce<T> for Wind<T> {
    #[inline(always)]
    fn add_block(&self, p: &ParticleView<'_, T>, t: T, f: &mut [T]) {
        let (w, k, d) = (self.at(t), self.k, p.dim);
        for (f, v) in f.chunks_exact_mut(d).zip(p.v.chunks_exact(d)) {
            for c in 0..d {
                f[c] += k * (w[c] - v[c]);
            }
        }
    }
}

impl<T: Real> LocalForce<T> for Wind<T> {
    local_kernels!();
}

impl<T: Real> Declared for Wind<T> {
    const SPEC: Spec = Spec {
        name: "Wind",
        scene_type: "wind",
        category: Category::Force,
        in_scenes: true,
        doc: "Wind: drag toward moving air, `f = k (w(t) − v)` with `w(t) = w₀ (1 + gust · sin(2π t / period))`.",
        params: &[
            Param::new("velocity", ParamKind::Vector, "m/s", "wind velocity w₀").tunable(),
            Param::new("k", ParamKind::Number, "kg/s", "drag coefficient")
                .default(ParamDefault::Number(0.1))
                .min(0.0)
                .tunable(),
            Param::new(
                "gust",
                ParamKind::Number,
                "",
                "relative gust amplitude (0: steady)",
            )
            .default(ParamDefault::Number(0.0))
            .min(0.0)
            .tunable(),
            Param::new("period", ParamKind::Number, "s", "gust period")
                .default(ParamDefault::Number(1.0))
                .min(1e-9),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let w = p.numbers::<T>("velocity").unwrap_or_default();
        Self::new(&w, p.number("k"), p.number("gust"), p.number("period"))
    }
}
