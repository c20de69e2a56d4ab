//! Colliders: act between steps, where a velocity jump belongs.
//!
//! Collision handling stays outside the ODE, as in Witkin's notes: after an
//! integrator step, each collider finds the particles that are within ε of
//! it *and* heading in, and changes their velocity (and projects their
//! position back to the surface when they went through it).

use motes_ode::Real;

use crate::MotesError;
use crate::math::{check_at_least, check_dim, check_vector, dot, norm};

/// Something particles bounce off.
pub trait Collider<T: Real>: Send + Sync {
    /// A short name for messages (`"Plane"`).
    fn name(&self) -> String;

    /// Checks the collider against the dimension of the system it is added to.
    fn bind(&mut self, dim: usize) -> Result<(), MotesError>;

    /// Resolves contacts after a step of `dt` (s). `x` (m) and `v` (m/s) are
    /// `n × dim`; `w` (1/kg) the inverse masses (0 = pinned, left alone); `f`
    /// (N) the forces of the last evaluation, which tell pressing contact
    /// from impact. Returns how many particles it changed.
    ///
    /// Must act on each particle independently of the others: the engine
    /// calls it on blocks of particles, from several threads.
    fn resolve(&self, x: &mut [T], v: &mut [T], w: &[T], f: &[T], dim: usize, dt: T) -> usize;
}

/// A plane through `point` P with unit `normal` N; the side N points to is
/// outside.
///
/// After every step, a particle with `(x − P)·N < ε` and `N·v < 0` responds
/// with `v' = v_T − k_r v_N` (Witkin). Three refinements make it behave:
///
/// * **No tunnelling**: a particle found behind the plane is projected back
///   onto it, so no particle ends a step on the wrong side. The speed it
///   gained from the pressing forces while behind the plane is taken back
///   with it (`|v_N|² − 2 a p` at depth `p`), so the bounce starts from the
///   speed the particle had when it crossed the plane.
/// * **Resting contact**: when the approach speed is no more than what the
///   applied forces pressing the particle into the plane give in three steps
///   (`−v_N ≤ 2 dt · max(0, −(f·N)/m)`), the particle is in contact, not
///   bouncing: `v_N` is set to zero instead of reflected. A particle resting
///   on the plane therefore stays exactly on it, without jitter and without
///   sinking.
/// * **Friction** (Coulomb, as an impulse): the normal velocity change
///   `Δv_N` buys a tangential slow-down of at most `μ Δv_N`, never past zero,
///   so friction slows a sliding particle but never reverses it. Under
///   gravity `g` in resting contact this is the deceleration `μ g`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneCollider<T> {
    point: Vec<T>,
    normal: Vec<T>,
    restitution: T,
    friction: T,
    epsilon: T,
}

impl<T: Real> PlaneCollider<T> {
    /// Default contact distance ε (m).
    pub const DEFAULT_EPSILON: f64 = 1e-9;

    /// A plane through `point` (m) with `normal` (normalised here),
    /// restitution `k_r ∈ [0, 1]` and friction coefficient `μ ≥ 0`.
    pub fn new(point: &[T], normal: &[T], restitution: T, friction: T) -> Result<Self, MotesError> {
        check_vector("Plane point", point)?;
        check_vector("Plane normal", normal)?;
        if point.len() != normal.len() {
            return Err(MotesError::Shape {
                what: "Plane normal".into(),
                expected: format!("({},) like the point", point.len()),
                got: format!("({},)", normal.len()),
            });
        }
        let len = norm(normal);
        if !(len > T::zero()) {
            return Err(MotesError::parameter(
                "Plane normal",
                "must have non-zero length",
                format!("{normal:?}"),
            ));
        }
        if !(restitution >= T::zero() && restitution <= T::one()) {
            return Err(MotesError::parameter(
                "Plane restitution",
                "must be in [0, 1]",
                restitution,
            ));
        }
        check_at_least("Plane friction", friction, 0.0)?;
        Ok(Self {
            point: point.to_vec(),
            normal: normal.iter().map(|&c| c / len).collect(),
            restitution,
            friction,
            epsilon: T::lit(Self::DEFAULT_EPSILON),
        })
    }

    /// Sets the contact distance ε (m, ≥ 0).
    pub fn with_epsilon(mut self, epsilon: T) -> Result<Self, MotesError> {
        check_at_least("Plane epsilon", epsilon, 0.0)?;
        self.epsilon = epsilon;
        Ok(self)
    }

    /// The same plane in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<PlaneCollider<U>, MotesError> {
        use crate::math::{cast, cast_all};
        PlaneCollider::new(
            &cast_all(&self.point),
            &cast_all(&self.normal),
            cast(self.restitution),
            cast(self.friction),
        )?
        .with_epsilon(cast(self.epsilon))
    }

    /// A point on the plane (m).
    pub fn point(&self) -> &[T] {
        &self.point
    }
    /// The unit normal.
    pub fn normal(&self) -> &[T] {
        &self.normal
    }
    /// Restitution `k_r`.
    pub fn restitution(&self) -> T {
        self.restitution
    }
    /// Friction coefficient `μ`.
    pub fn friction(&self) -> T {
        self.friction
    }
    /// Contact distance ε (m).
    pub fn epsilon(&self) -> T {
        self.epsilon
    }

    /// Signed distance (m) of `x` from the plane; negative behind it.
    pub fn distance(&self, x: &[T]) -> T {
        x.iter()
            .zip(&self.point)
            .zip(&self.normal)
            .fold(T::zero(), |s, ((&x, &p), &n)| s + (x - p) * n)
    }
}

impl<T: Real> Collider<T> for PlaneCollider<T> {
    fn name(&self) -> String {
        "Plane".into()
    }

    fn bind(&mut self, dim: usize) -> Result<(), MotesError> {
        check_dim("Plane point", self.point.len(), dim)
    }

    fn resolve(&self, x: &mut [T], v: &mut [T], w: &[T], f: &[T], dim: usize, dt: T) -> usize {
        match dim {
            2 => self.resolve_dim::<2>(x, v, w, f, dt),
            _ => self.resolve_dim::<3>(x, v, w, f, dt),
        }
    }
}

impl<T: Real> PlaneCollider<T> {
    fn resolve_dim<const D: usize>(
        &self,
        x: &mut [T],
        v: &mut [T],
        w: &[T],
        f: &[T],
        dt: T,
    ) -> usize {
        let n: [T; D] = std::array::from_fn(|c| self.normal[c]);
        let p: [T; D] = std::array::from_fn(|c| self.point[c]);
        // three steps' worth of pressing acceleration: explicit Euler's bounce
        // sequence settles at an impact speed of 2 g dt for k_r = 1/2
        let rest_dt = T::lit(3.0) * dt;
        let mut touched = 0;
        // detect in groups: first every distance of the group, without a
        // branch (the compiler vectorises this), then the rare contacts
        const GROUP: usize = 64;
        let mut dist = [T::zero(); GROUP];
        for (((xg, vg), fg), wg) in x
            .chunks_mut(GROUP * D)
            .zip(v.chunks_mut(GROUP * D))
            .zip(f.chunks(GROUP * D))
            .zip(w.chunks(GROUP))
        {
            let mut near = 0u64; // bit k: particle k of the group is within ε
            for (k, (d, xi)) in dist.iter_mut().zip(xg.chunks_exact(D)).enumerate() {
                // the same sum as `distance`
                let mut s = T::zero();
                for c in 0..D {
                    s += (xi[c] - p[c]) * n[c];
                }
                *d = s;
                near |= ((s < self.epsilon) as u64) << k;
            }
            while near != 0 {
                let k = near.trailing_zeros() as usize;
                near &= near - 1;
                let (d, wi) = (dist[k], wg[k]);
                if wi == T::zero() {
                    continue;
                }
                let r = k * D..(k + 1) * D;
                let (xi, vi, fi) = (&mut xg[r.clone()], &mut vg[r.clone()], &fg[r]);
                let mut changed = false;

                // respond: heading in
                let vn = dot(vi, &n);
                if vn < T::zero() {
                    // normal acceleration pressing in (≥ 0), from the applied forces
                    let press = (-wi * dot(fi, &n)).max(T::zero());
                    // approach speed where the particle crossed the plane: a
                    // particle found at depth p = −d has gained √(2·press·p)
                    // since, which the projection below takes back
                    let depth = (-d).max(T::zero());
                    let approach = (vn * vn - T::lit(2.0) * press * depth)
                        .max(T::zero())
                        .sqrt();
                    let resting = approach <= rest_dt * press;
                    let vn_new = if resting {
                        T::zero()
                    } else {
                        self.restitution * approach
                    };
                    let dvn = vn_new - vn;
                    // tangential part, slowed by Coulomb friction, never reversed
                    let mut vt_len2 = T::zero();
                    for c in 0..D {
                        let vt = vi[c] - vn * n[c];
                        vt_len2 += vt * vt;
                    }
                    let vt_len = vt_len2.sqrt();
                    let keep = if vt_len > T::zero() {
                        (T::one() - self.friction * dvn / vt_len).max(T::zero())
                    } else {
                        T::zero()
                    };
                    for c in 0..D {
                        let vt = vi[c] - vn * n[c];
                        vi[c] = keep * vt + vn_new * n[c];
                    }
                    changed = true;
                }

                // never end a step behind the plane
                if d < T::zero() {
                    for c in 0..D {
                        xi[c] -= d * n[c];
                    }
                    changed = true;
                }
                touched += changed as usize;
            }
        }
        touched
    }
}
