//! Moving colliders: a pose over time around any [`Shape`].
//!
//! A [`Motion`] places the shape, as it is given, at each time `t`: a
//! rotation `R(t)` about the shape's reference point `c₀` (a sphere's or a
//! box's centre, the middle of a capsule's or a cylinder's axis, a plane's
//! point) and a position `c(t)` of that point, so that the shape's point
//! `y` is at `x = c(t) + R(t) (y − c₀)`. The pose is a pure function of
//! time — constant linear and angular velocities from `t = 0`, or keys
//! interpolated between — so a resumed run finds the collider where an
//! unbroken one has it.
//!
//! The shape is evaluated in its rest frame: a particle's position `x` at
//! time `t` is taken there, `y = c₀ + R(t)ᵀ (x − c(t))`, and the shape's
//! own distance, normal and sweep apply unchanged. Continuous detection
//! sweeps the segment from the particle's start position in the frame of
//! the step's start to its end position in the frame of the step's end:
//! the relative motion, taken as straight over the step (for a turning
//! collider the chord of the arc, an error of order `ρ (ω dt)² / 8` at a
//! distance `ρ` from the axis). The response acts on the velocity relative
//! to the surface at the contact point, `v − (u + ω × (x − c))`, so a
//! moving paddle throws the particles it meets and a turning one flings
//! them; resting contact sets the relative normal velocity to zero (the
//! particle rides on the surface), friction slows the relative tangential
//! one, and `stick` gives the particle the surface's velocity.

// the formulas read by component, over rows of a constant dimension
#![allow(clippy::needless_range_loop)]

use motes_ode::Real;

use super::broad::{GROUP, near_bounds, reach_of, rows_of};
use super::{Contact, ContactBlock, MAX_HITS, Reaction, Response, Shape};
use crate::MotesError;
use crate::kinds::{Keyframe, Params};
use crate::math::cast;

/// One key of a keyed motion: at time `t` (s) the reference point is at
/// `center` (m) and the shape is turned by the unit quaternion `rotation`
/// (w, x, y, z) from where it is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// Its time (s).
    pub t: f64,
    /// The reference point's position (m).
    pub center: [f64; 3],
    /// The rotation, a unit quaternion (w, x, y, z).
    pub rotation: [f64; 4],
}

#[derive(Debug, Clone, PartialEq)]
enum Path {
    /// Constant linear (m/s) and angular (rad/s) velocity from `t = 0`.
    Velocity {
        velocity: [f64; 3],
        angular: [f64; 3],
    },
    /// Keys, times strictly ascending: positions linear between them,
    /// rotations slerped; held at the first before it and the last after.
    Keys(Vec<Key>),
}

/// How a collider moves: its pose as a function of time.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The reference point as the shape is given (m).
    origin: [f64; 3],
    path: Path,
}

/// Where a moving collider is at one time, and how it moves then.
#[derive(Debug, Clone, Copy)]
pub struct Pose<T> {
    /// The reference point's position (m).
    center: [T; 3],
    /// The reference point as the shape is given (m).
    origin: [T; 3],
    /// The rotation matrix (row-major): world = R · rest.
    rot: [[T; 3]; 3],
    /// Linear velocity of the reference point (m/s).
    velocity: [T; 3],
    /// Angular velocity (rad/s, world frame).
    angular: [T; 3],
}

fn check_finite(what: &str, x: &[f64]) -> Result<(), MotesError> {
    if let Some(c) = x.iter().find(|c| !c.is_finite()) {
        return Err(MotesError::parameter(
            what,
            "must be finite",
            format!("{c:?} in {x:?}"),
        ));
    }
    Ok(())
}

fn check_len(what: &str, x: &[f64], dim: usize) -> Result<[f64; 3], MotesError> {
    if x.len() != dim {
        return Err(MotesError::Shape {
            what: what.into(),
            expected: format!("({dim},) like the collider's points"),
            got: format!("({},)", x.len()),
        });
    }
    check_finite(what, x)?;
    Ok(std::array::from_fn(|c| x.get(c).copied().unwrap_or(0.0)))
}

/// A unit quaternion from `q` (checked: four finite numbers of length 1
/// within [`Motion::UNIT_TOLERANCE`], about z in 2-D), normalised.
fn unit_quaternion(what: &str, q: &[f64], dim: usize) -> Result<[f64; 4], MotesError> {
    if q.len() != 4 {
        return Err(MotesError::Shape {
            what: what.into(),
            expected: "(4,): a quaternion (w, x, y, z)".into(),
            got: format!("({},)", q.len()),
        });
    }
    let len = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    let tolerance = Motion::UNIT_TOLERANCE;
    if !(len.is_finite() && (len - 1.0).abs() <= tolerance) {
        return Err(MotesError::parameter(
            what,
            format!("must be a unit quaternion (w, x, y, z), length 1 within {tolerance}"),
            format!("{q:?} of length {len}"),
        ));
    }
    if dim == 2 && (q[1] != 0.0 || q[2] != 0.0) {
        return Err(MotesError::parameter(
            what,
            "must turn about z in 2-D (x = y = 0)",
            format!("{q:?}"),
        ));
    }
    Ok([q[0] / len, q[1] / len, q[2] / len, q[3] / len])
}

impl Motion {
    /// How far from 1 the length of a key's rotation quaternion may be (as
    /// for a box's rotation); within it the quaternion is normalised.
    pub const UNIT_TOLERANCE: f64 = 1e-6;

    /// Constant `velocity` (m/s) and `angular` velocity (rad/s, about the
    /// reference point `origin`, m), from where the shape is given at `t =
    /// 0`; `dim` is the shape's dimension (in 2-D the angular velocity must
    /// be about z: (0, 0, ω)). `what` names the collider in messages.
    pub fn velocity(
        what: &str,
        dim: usize,
        origin: [f64; 3],
        velocity: &[f64],
        angular: &[f64],
    ) -> Result<Self, MotesError> {
        let velocity = check_len(&format!("{what} velocity"), velocity, dim)?;
        let w = format!("{what} angular_velocity");
        if angular.len() != 3 {
            return Err(MotesError::Shape {
                what: w,
                expected: "(3,): (wx, wy, wz), in 2-D (0, 0, wz)".into(),
                got: format!("({},)", angular.len()),
            });
        }
        check_finite(&w, angular)?;
        if dim == 2 && (angular[0] != 0.0 || angular[1] != 0.0) {
            return Err(MotesError::parameter(
                w,
                "must be about z in 2-D: (0, 0, wz)",
                format!("{angular:?}"),
            ));
        }
        Ok(Self {
            origin,
            path: Path::Velocity {
                velocity,
                angular: [angular[0], angular[1], angular[2]],
            },
        })
    }

    /// Keyed motion from `keys` (at least one; times finite and strictly
    /// ascending; a key without a centre keeps `origin`, one without a
    /// rotation is not turned; rotations unit quaternions within
    /// [`UNIT_TOLERANCE`](Self::UNIT_TOLERANCE), normalised, about z in 2-D).
    pub fn keys(
        what: &str,
        dim: usize,
        origin: [f64; 3],
        keys: &[Keyframe],
    ) -> Result<Self, MotesError> {
        if keys.is_empty() {
            return Err(MotesError::parameter(
                format!("{what} keys"),
                "must hold at least one key",
                "an empty list",
            ));
        }
        let mut out: Vec<Key> = Vec::with_capacity(keys.len());
        for (j, k) in keys.iter().enumerate() {
            let here = format!("{what} keys[{j}]");
            if !k.t.is_finite() {
                return Err(MotesError::parameter(
                    format!("{here} t"),
                    "must be finite",
                    k.t,
                ));
            }
            if let Some(prev) = out.last()
                && !(k.t > prev.t)
            {
                return Err(MotesError::parameter(
                    format!("{here} t"),
                    format!("must be after the previous key's ({})", prev.t),
                    k.t,
                ));
            }
            let center = match &k.center {
                Some(c) => check_len(&format!("{here} center"), c, dim)?,
                None => origin,
            };
            let rotation = match &k.rotation {
                Some(q) => unit_quaternion(&format!("{here} rotation"), q, dim)?,
                None => [1.0, 0.0, 0.0, 0.0],
            };
            out.push(Key {
                t: k.t,
                center,
                rotation,
            });
        }
        Ok(Self {
            origin,
            path: Path::Keys(out),
        })
    }

    /// The motion declared in `p` (the shared parameters `velocity`,
    /// `angular_velocity` and `keys`) of a shape of dimension `dim` and
    /// reference point `origin`; `None` when none is given (the collider
    /// stands still).
    pub(crate) fn from_params(
        what: &str,
        dim: usize,
        origin: [f64; 3],
        p: &Params,
    ) -> Result<Option<Self>, MotesError> {
        let velocity = p.numbers::<f64>("velocity");
        let angular = p.numbers::<f64>("angular_velocity");
        let keys = p.keys("keys");
        match (velocity, angular, keys) {
            (None, None, None) => Ok(None),
            (v, w, None) => {
                let v = v.unwrap_or_else(|| vec![0.0; dim]);
                let w = w.unwrap_or_else(|| vec![0.0; 3]);
                Self::velocity(what, dim, origin, &v, &w).map(Some)
            }
            (None, None, Some(k)) => Self::keys(what, dim, origin, k).map(Some),
            _ => Err(MotesError::parameter(
                format!("{what} keys"),
                "cannot be given with velocity or angular_velocity (one motion or the other)",
                "both",
            )),
        }
    }

    /// The keys of a keyed motion (checked, normalised); `None` for a
    /// motion by velocities.
    pub fn key_list(&self) -> Option<&[Key]> {
        match &self.path {
            Path::Keys(k) => Some(k),
            Path::Velocity { .. } => None,
        }
    }

    /// The reference point as the shape is given (m).
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// The pose at time `t` (s): reference point position (m), rotation
    /// (unit quaternion), linear (m/s) and angular (rad/s) velocity.
    pub fn state_at(&self, t: f64) -> ([f64; 3], [f64; 4], [f64; 3], [f64; 3]) {
        match &self.path {
            Path::Velocity { velocity, angular } => {
                let center = std::array::from_fn(|c| self.origin[c] + velocity[c] * t);
                let speed =
                    (angular[0] * angular[0] + angular[1] * angular[1] + angular[2] * angular[2])
                        .sqrt();
                let q = if speed > 0.0 {
                    let half = 0.5 * speed * t;
                    let s = half.sin() / speed;
                    [half.cos(), angular[0] * s, angular[1] * s, angular[2] * s]
                } else {
                    [1.0, 0.0, 0.0, 0.0]
                };
                (center, q, *velocity, *angular)
            }
            Path::Keys(keys) => {
                let first = &keys[0];
                let last = &keys[keys.len() - 1];
                if !(t > first.t) {
                    return (first.center, first.rotation, [0.0; 3], [0.0; 3]);
                }
                if t >= last.t {
                    return (last.center, last.rotation, [0.0; 3], [0.0; 3]);
                }
                // the key at or before t, and the one after
                let i = keys.partition_point(|k| k.t <= t) - 1;
                let (k0, k1) = (&keys[i], &keys[i + 1]);
                let span = k1.t - k0.t;
                let s = (t - k0.t) / span;
                let center =
                    std::array::from_fn(|c| k0.center[c] + s * (k1.center[c] - k0.center[c]));
                let velocity = std::array::from_fn(|c| (k1.center[c] - k0.center[c]) / span);
                // the shorter way round
                let mut q1 = k1.rotation;
                let d: f64 = (0..4).map(|c| k0.rotation[c] * q1[c]).sum();
                if d < 0.0 {
                    q1 = q1.map(|c| -c);
                }
                let q = slerp(&k0.rotation, &q1, s);
                // the turn from k0 to k1 in the world frame, q1 q0*, over the span
                let rel = mul(&q1, &conj(&k0.rotation));
                let vlen = (rel[1] * rel[1] + rel[2] * rel[2] + rel[3] * rel[3]).sqrt();
                let angular = if vlen > 0.0 {
                    let angle = 2.0 * vlen.atan2(rel[0].max(0.0));
                    std::array::from_fn(|c| rel[c + 1] / vlen * angle / span)
                } else {
                    [0.0; 3]
                };
                (center, q, velocity, angular)
            }
        }
    }

    /// The pose at time `t` (s), in float type `T`.
    pub fn pose<T: Real>(&self, t: f64) -> Pose<T> {
        let (center, q, velocity, angular) = self.state_at(t);
        let m = matrix(&q);
        Pose {
            center: center.map(T::lit),
            origin: self.origin.map(T::lit),
            rot: m.map(|row| row.map(T::lit)),
            velocity: velocity.map(T::lit),
            angular: angular.map(T::lit),
        }
    }
}

fn conj(q: &[f64; 4]) -> [f64; 4] {
    [q[0], -q[1], -q[2], -q[3]]
}

/// The Hamilton product `a b`.
fn mul(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Spherical linear interpolation from `a` to `b` (unit, `a·b ≥ 0`) at `s`.
fn slerp(a: &[f64; 4], b: &[f64; 4], s: f64) -> [f64; 4] {
    let d: f64 = (0..4).map(|c| a[c] * b[c]).sum::<f64>().min(1.0);
    let (wa, wb) = if d > 1.0 - 1e-12 {
        (1.0 - s, s)
    } else {
        let theta = d.acos();
        let sin = theta.sin();
        (((1.0 - s) * theta).sin() / sin, (s * theta).sin() / sin)
    };
    let q: [f64; 4] = std::array::from_fn(|c| wa * a[c] + wb * b[c]);
    let len = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    q.map(|c| c / len)
}

/// The rotation matrix (row-major) of the unit quaternion `q` (w, x, y, z).
fn matrix(q: &[f64; 4]) -> [[f64; 3]; 3] {
    let [w, x, y, z] = *q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

impl<T: Real> Pose<T> {
    /// The world point `x` (m) in the shape's rest frame.
    #[inline(always)]
    pub fn to_rest<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        std::array::from_fn(|i| {
            let mut s = self.origin[i];
            for c in 0..D {
                s += self.rot[c][i] * (x[c] - self.center[c]);
            }
            s
        })
    }

    /// The rest-frame point `y` (m) in the world.
    #[inline(always)]
    pub fn to_world<const D: usize>(&self, y: &[T; D]) -> [T; D] {
        std::array::from_fn(|i| {
            let mut s = self.center[i];
            for c in 0..D {
                s += self.rot[i][c] * (y[c] - self.origin[c]);
            }
            s
        })
    }

    /// A rest-frame direction in the world.
    #[inline(always)]
    pub fn turn<const D: usize>(&self, n: &[T; D]) -> [T; D] {
        std::array::from_fn(|i| {
            let mut s = T::zero();
            for c in 0..D {
                s += self.rot[i][c] * n[c];
            }
            s
        })
    }

    /// The velocity (m/s) of the collider's point at the world point `x`:
    /// `u + ω × (x − c)`.
    #[inline(always)]
    pub fn point_velocity<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        let r: [T; 3] = std::array::from_fn(|c| {
            if c < D {
                x[c] - self.center[c]
            } else {
                T::zero()
            }
        });
        let w = &self.angular;
        let cross = [
            w[1] * r[2] - w[2] * r[1],
            w[2] * r[0] - w[0] * r[2],
            w[0] * r[1] - w[1] * r[0],
        ];
        std::array::from_fn(|c| self.velocity[c] + cross[c])
    }
}

#[inline(always)]
fn dot<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> T {
    let mut s = T::zero();
    for c in 0..D {
        s += a[c] * b[c];
    }
    s
}

impl<T: Real> Response<T> {
    /// The response of the particles of `block` to `shape` moved by
    /// `motion`: as [`resolve`](Response::resolve) for a shape at rest, with
    /// every position taken in the shape's rest frame at its time and every
    /// velocity relative to the surface (see the [module](self)).
    // inlined only into its own kernel's copies (`MovingKernel`, one per
    // SIMD level), apart from those of a collider at rest, so that the
    // path at rest keeps its inlining (the shapes' sweeps are
    // `inline(always)` for the same reason: with a second caller here,
    // the compiler once stopped inlining them there, and a still sphere's
    // continuous detection ran 1.45× slower)
    #[inline(always)]
    pub(super) fn resolve_moving<S: Shape<T>, const D: usize>(
        &self,
        shape: &S,
        motion: &Motion,
        mut block: ContactBlock<'_, T>,
        contact: &Contact<'_, T>,
        continuous: bool,
    ) -> usize {
        let t1: f64 = cast(contact.t);
        let dt: f64 = cast(contact.dt);
        let pose1: Pose<T> = motion.pose(t1);
        let rest_dt = T::lit(3.0) * contact.dt;
        let k = block.w.len();
        let mut swept = 0;
        if continuous && let Some(x_prev) = contact.x_prev {
            let t0 = t1 - dt;
            let pose0: Pose<T> = motion.pose(t0);
            for i in 0..k {
                let wi = block.w[i];
                if wi == T::zero() {
                    continue;
                }
                let g = contact.first + i;
                let r = contact.radius.map_or(T::zero(), |r| r[g]);
                let row = i * D..(i + 1) * D;
                let start: [T; D] = std::array::from_fn(|c| x_prev[i * D + c]);
                let mut end: [T; D] = block.x[row.clone()].try_into().expect("a row");
                let mut a = pose0.to_rest(&start);
                let mut b = pose1.to_rest(&end);
                // the time at a (s), and the time left from it
                let mut ta = t0;
                let mut left = contact.dt;
                let mut hit_any = false;
                for _ in 0..MAX_HITS {
                    let Some((s, n_rest)) = shape.sweep(&a, &b, r) else {
                        break;
                    };
                    hit_any = true;
                    let p_rest: [T; D] = std::array::from_fn(|c| a[c] + s * (b[c] - a[c]));
                    let th = ta + cast::<T, f64>(s) * (t1 - ta);
                    let pose: Pose<T> = motion.pose(th);
                    let p = pose.to_world(&p_rest);
                    let n = pose.turn(&n_rest);
                    let surface = pose.point_velocity(&p);
                    left *= T::one() - s;
                    let vi = &mut block.v[row.clone()];
                    let fi = &block.f[row.clone()];
                    let hit = block.hits.as_deref_mut().map(|h| &mut h[i]);
                    let record = block.record.as_mut();
                    // the time of impact (s)
                    let when: T = cast(th);
                    match self.reaction {
                        Reaction::Kill => {
                            if let Some(h) = hit {
                                *h = T::infinity();
                            }
                            if let Some(rec) = record {
                                rec.write(i, when, &p, &n);
                            }
                            end = p;
                            break;
                        }
                        Reaction::Stick => {
                            if let Some(rec) = record {
                                let rel: [T; D] = std::array::from_fn(|c| vi[c] - surface[c]);
                                let vn = dot(&rel, &n);
                                let fi: &[T; D] = fi.try_into().expect("a row");
                                let press = (-wi * dot(fi, &n)).max(T::zero());
                                if vn < T::zero() && -vn > rest_dt * press {
                                    rec.write(i, when, &p, &n);
                                    if let Some(h) = hit {
                                        *h += T::one();
                                    }
                                }
                            }
                            // carried with the surface to the end of the step
                            vi.copy_from_slice(&pose1.point_velocity(&pose1.to_world(&p_rest)));
                            end = pose1.to_world(&p_rest);
                            break;
                        }
                        Reaction::Bounce | Reaction::Slide => {}
                    }
                    let mut rel: [T; D] = std::array::from_fn(|c| vi[c] - surface[c]);
                    let vn = dot(&rel, &n);
                    if vn < T::zero() {
                        let press = (-wi * dot(fi.try_into().expect("a row"), &n)).max(T::zero());
                        let approach = -vn;
                        let resting = approach <= rest_dt * press;
                        if let (false, Some(rec)) = (resting, record) {
                            rec.write(i, when, &p, &n);
                        }
                        self.respond::<D>(&mut rel, &n, vn, approach, resting, hit);
                        for c in 0..D {
                            vi[c] = rel[c] + surface[c];
                        }
                    }
                    // the rest of the step, from the surface
                    end = std::array::from_fn(|c| p[c] + vi[c] * left);
                    a = p_rest;
                    b = pose1.to_rest(&end);
                    ta = th;
                }
                if hit_any {
                    block.x[row].copy_from_slice(&end);
                    swept += 1;
                }
            }
        }

        // the discrete test at the end of the step, in the frame of then:
        // a group's positions there, the shape's broad phase and its
        // end-of-step distances (a mesh's clearance grid) on them, then
        // the few within ε one by one
        let mut touched = 0;
        let bounds = shape.bounds().map(|b| (b, reach_of(&b, self.epsilon)));
        let mut rest = [T::zero(); GROUP * 3];
        let mut dist = [T::zero(); GROUP];
        for g0 in (0..k).step_by(GROUP) {
            let n_g = GROUP.min(k - g0);
            for j in 0..n_g {
                let x: [T; D] = block.x[(g0 + j) * D..(g0 + j + 1) * D]
                    .try_into()
                    .expect("a row");
                rest[j * D..(j + 1) * D].copy_from_slice(&pose1.to_rest(&x));
            }
            let yg = &rest[..n_g * D];
            let rg = contact
                .radius
                .map(|r| &r[contact.first + g0..contact.first + g0 + n_g]);
            let candidates = match &bounds {
                Some((b, reach)) => near_bounds::<T, D>(b, *reach, yg, None, rg),
                None => rows_of(n_g),
            };
            let mut near = shape.distances_below::<D>(yg, rg, self.epsilon, candidates, &mut dist);
            while near != 0 {
                let j = near.trailing_zeros() as usize;
                near &= near - 1;
                let i = g0 + j;
                let wi = block.w[i];
                if wi == T::zero() {
                    continue;
                }
                let row = i * D..(i + 1) * D;
                let xi = &mut block.x[row.clone()];
                let x: [T; D] = (&*xi).try_into().expect("a row");
                let y: [T; D] = rest[j * D..(j + 1) * D].try_into().expect("a row");
                let d = dist[j];
                let vi = &mut block.v[row.clone()];
                let fi: &[T; D] = (&block.f[row]).try_into().expect("a row");
                let hit = block.hits.as_deref_mut().map(|h| &mut h[i]);
                let record = block.record.as_mut();
                let n = pose1.turn(&shape.normal(&y));
                // where it meets the surface: projected out if inside
                let on_surface: [T; D] = std::array::from_fn(|c| x[c] - d.min(T::zero()) * n[c]);
                let surface = pose1.point_velocity(&x);
                // the approach speed relative to the surface where it crossed it
                let approach_of = |vi: &[T]| {
                    let rel: [T; D] = std::array::from_fn(|c| vi[c] - surface[c]);
                    let vn = dot(&rel, &n);
                    let press = (-wi * dot(fi, &n)).max(T::zero());
                    let depth = (-d).max(T::zero());
                    let approach = (vn * vn - T::lit(2.0) * press * depth)
                        .max(T::zero())
                        .sqrt();
                    (vn, approach, approach <= rest_dt * press)
                };
                match self.reaction {
                    Reaction::Kill => {
                        // the record of a kill already made, by the sweep at its
                        // time of impact, stays
                        let dead = hit.as_deref().is_some_and(|h| *h == T::infinity());
                        if let Some(h) = hit {
                            *h = T::infinity();
                        }
                        if let (false, Some(rec)) = (dead, record) {
                            rec.write(i, contact.t, &on_surface, &n);
                        }
                        touched += 1;
                        continue;
                    }
                    Reaction::Stick => {
                        if let Some(rec) = record {
                            let (vn, _, resting) = approach_of(vi);
                            if vn < T::zero() && !resting {
                                rec.write(i, contact.t, &on_surface, &n);
                                if let Some(h) = hit {
                                    *h += T::one();
                                }
                            }
                        }
                        if d < T::zero() {
                            for c in 0..D {
                                xi[c] -= d * n[c];
                            }
                        }
                        let on: [T; D] = (&*xi).try_into().expect("a row");
                        vi.copy_from_slice(&pose1.point_velocity(&on));
                        touched += 1;
                        continue;
                    }
                    Reaction::Bounce | Reaction::Slide => {}
                }
                let mut changed = false;
                let mut rel: [T; D] = std::array::from_fn(|c| vi[c] - surface[c]);
                let (vn, approach, resting) = approach_of(vi);
                if vn < T::zero() {
                    if let (false, Some(rec)) = (resting, record) {
                        rec.write(i, contact.t, &on_surface, &n);
                    }
                    self.respond::<D>(&mut rel, &n, vn, approach, resting, hit);
                    for c in 0..D {
                        vi[c] = rel[c] + surface[c];
                    }
                    changed = true;
                }
                if d < T::zero() {
                    for c in 0..D {
                        xi[c] -= d * n[c];
                    }
                    changed = true;
                }
                touched += changed as usize;
            }
        }
        touched.max(swept)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(t: f64, center: [f64; 3], rotation: Option<[f64; 4]>) -> Keyframe {
        Keyframe {
            t,
            center: Some(center.to_vec()),
            rotation: rotation.map(|q| q.to_vec()),
        }
    }

    #[test]
    fn keys_interpolate_positions_linearly_and_hold_outside() {
        let m = Motion::keys(
            "Box",
            3,
            [0.0; 3],
            &[
                key(1.0, [1.0, 2.0, 3.0], None),
                key(3.0, [5.0, -2.0, 0.0], None),
            ],
        )
        .unwrap();
        let (c, _, u, _) = m.state_at(2.0);
        assert_eq!(c, [3.0, 0.0, 1.5]); // the mean of the two keys
        assert_eq!(u, [2.0, -2.0, -1.5]);
        assert_eq!(m.state_at(0.0).0, [1.0, 2.0, 3.0]);
        assert_eq!(m.state_at(0.0).2, [0.0; 3]);
        assert_eq!(m.state_at(9.0).0, [5.0, -2.0, 0.0]);
    }

    #[test]
    fn keyed_rotations_slerp_at_a_constant_rate() {
        // a quarter turn about z over 2 s: at 1 s, an eighth
        let h = std::f64::consts::FRAC_PI_4;
        let m = Motion::keys(
            "Box",
            3,
            [0.0; 3],
            &[
                key(0.0, [0.0; 3], Some([1.0, 0.0, 0.0, 0.0])),
                key(2.0, [0.0; 3], Some([h.cos(), 0.0, 0.0, h.sin()])),
            ],
        )
        .unwrap();
        let (_, q, _, w) = m.state_at(1.0);
        let e = std::f64::consts::FRAC_PI_8;
        assert!((q[0] - e.cos()).abs() < 1e-15 && (q[3] - e.sin()).abs() < 1e-15);
        assert!((w[2] - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        // the point velocity is ω × r
        let p: Pose<f64> = m.pose(1.0);
        let v = p.point_velocity(&[2.0, 0.0, 0.0]);
        assert!((v[1] - 2.0 * std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    }

    #[test]
    fn a_constant_spin_turns_by_its_rate_times_the_time() {
        let m = Motion::velocity("Box", 3, [1.0, 0.0, 0.0], &[0.0; 3], &[0.0, 0.0, 2.0]).unwrap();
        let p: Pose<f64> = m.pose(0.25); // half a radian
        let x = p.to_world(&[2.0, 0.0, 0.0]);
        assert!((x[0] - (1.0 + 0.5f64.cos())).abs() < 1e-15);
        assert!((x[1] - 0.5f64.sin()).abs() < 1e-15);
        let back = p.to_rest(&x);
        assert!((back[0] - 2.0).abs() < 1e-15 && back[1].abs() < 1e-15);
    }

    #[test]
    fn bad_keys_are_refused_naming_the_key() {
        let e = Motion::keys(
            "Box",
            3,
            [0.0; 3],
            &[key(1.0, [0.0; 3], None), key(1.0, [0.0; 3], None)],
        )
        .unwrap_err();
        assert!(e.to_string().contains("Box keys[1] t"), "{e}");
        let e = Motion::keys(
            "Box",
            3,
            [0.0; 3],
            &[key(0.0, [0.0; 3], Some([1.0, 1.0, 0.0, 0.0]))],
        )
        .unwrap_err();
        assert!(e.to_string().contains("keys[0] rotation"), "{e}");
        let e = Motion::velocity("Box", 2, [0.0; 3], &[0.0; 2], &[1.0, 0.0, 0.0]).unwrap_err();
        assert!(e.to_string().contains("about z"), "{e}");
    }
}
