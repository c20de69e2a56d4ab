//! Colliders: act between steps, where a velocity jump belongs.
//!
//! Collision handling stays outside the ODE, as in Witkin's notes: after an
//! integrator step, each collider finds the particles that are within ε of
//! it *and* heading in, and changes their velocity (and projects their
//! position back to the surface when they went through it).
//!
//! A collider is a [`Shape`] — geometry only: a signed distance, an
//! outward normal and a sweep (the first time a moving point reaches the
//! surface) — and a [`Response`], Witkin's response written once for every
//! shape: [`ShapeCollider`]. A new shape is a new [`Shape`]; the response,
//! resting contact, friction and continuous detection come with it.
//!
//! Detection is `discrete` (the lecture's test at the end of the step) or
//! `continuous`: each particle's motion over the step, from its position at
//! the start (`x_prev`) to the end, is swept against the shape; at the first
//! time of impact the particle is moved to the surface, responds, and
//! finishes the rest of the step with its new velocity, up to
//! [`MAX_HITS`] impacts per collider and step (see [`Response::resolve`]).
//!
//! A collider may move: a [`Motion`] gives
//! its pose as a function of time; the shape is then evaluated in its rest
//! frame and the response uses the velocity relative to its surface. A
//! collider without one takes the path of a shape at rest unchanged.
//! With rk45, whose internal steps keep no start positions, the integrator
//! stops at the impacts instead: [`Collider::time_of_impact_along`] finds
//! a particle's first impact on the step's continuous extension.

mod broad;
mod mesh;
mod moving;
mod shapes;

pub use broad::SweptBoxes;
pub use mesh::{TriangleMesh, TriangleMeshCollider};
pub use moving::{Key, Motion, Pose};

pub use shapes::{
    BoxCollider, Capsule, CapsuleCollider, Cylinder, CylinderCollider, OrientedBox, Sphere,
    SphereCollider,
};

use motes_ode::Real;

use broad::{GROUP, MASKS, near_bounds, reach_of, rows_of};

use crate::MotesError;
use crate::kinds::{
    Category, ColliderKind, Declared, Param, ParamDefault, ParamKind, Params, Spec, kinds,
};
use crate::simd::{Kernel, dispatch};

use crate::math::{check_at_least, check_dim, check_vector, dot, norm};

/// Every collider kind (see [`kinds`](crate::kinds)).
pub static COLLIDERS: &[ColliderKind] = kinds!(
    ColliderKind;
    PlaneCollider,
    SphereCollider,
    BoxCollider,
    CapsuleCollider,
    CylinderCollider,
    TriangleMeshCollider,
);

/// The most impacts with one collider a particle meets within one step
/// when detection is continuous: after the last, the rest of the step is
/// taken as the discrete test finds it (projected out if inside).
pub const MAX_HITS: usize = 4;

/// What a collider is told about the step it acts after.
#[derive(Clone, Copy, Debug)]
pub struct Contact<'a, T> {
    /// Time at the end of the step (s).
    pub t: T,
    /// Length of the step (s).
    pub dt: T,
    /// Index in the whole system of the first particle of the block the
    /// collider is given.
    pub first: usize,
    /// Positions at the start of the step (m) of the block's particles
    /// (row `i` is the block's particle `i`; it may hold more rows), `k ×
    /// dim`: present when a collider asked for them
    /// ([`Collider::needs_previous_positions`]), to catch particles that
    /// passed through a thin shape within one step.
    pub x_prev: Option<&'a [T]>,
    /// Particle radii (m) of the whole system, `n`, when the particles have
    /// a [`RADIUS`](crate::RADIUS) attribute; points otherwise.
    pub radius: Option<&'a [T]>,
}

/// A block of particles, as colliders see it.
#[derive(Debug)]
pub struct ContactBlock<'a, T> {
    /// Spatial dimension, 2 or 3.
    pub dim: usize,
    /// Positions (m), `k × dim`, writable.
    pub x: &'a mut [T],
    /// Velocities (m/s), `k × dim`, writable.
    pub v: &'a mut [T],
    /// Inverse masses (1/kg), `k`; 0 = pinned, left alone.
    pub w: &'a [T],
    /// The forces of the last evaluation (N), `k × dim`, which tell pressing
    /// contact from impact.
    pub f: &'a [T],
    /// Impact counts (the [`HITS`](crate::HITS) attribute), `k`, writable,
    /// when the system keeps them: a collider adds one per impact, and sets
    /// `inf` on a particle it kills (the Retire stage removes it).
    pub hits: Option<&'a mut [T]>,
    /// Where a collider that records hits writes each particle's last one
    /// (the block's rows of the hit attributes), when the system keeps
    /// them; `None` on the fused route, which no recording collider takes.
    pub record: Option<HitRecord<'a, T>>,
    /// The block's particles' boxes over the step (see [`SweptBoxes`]),
    /// when the route fills them: the broad phase of every shape with
    /// bounds then tests those (and a collider that moves a particle
    /// extends its box); without them, each shape tests the rows.
    pub boxes: Option<SweptBoxes<'a, T>>,
}

/// The rows of a block of the hit attributes ([`HIT_TIME`](crate::HIT_TIME),
/// [`HIT_POSITION`](crate::HIT_POSITION), [`HIT_NORMAL`](crate::HIT_NORMAL)),
/// which a collider with `record_hits` writes at every hit: an impact
/// (heading in faster than resting contact) of any response, or a kill.
#[derive(Debug)]
pub struct HitRecord<'a, T> {
    /// Time of the last hit (s), `k`: the time of impact within the step
    /// (continuous detection) or the end of the step (discrete); `-inf`
    /// before any hit.
    pub time: &'a mut [T],
    /// The particle's position at the last hit (m), `k × dim`: on the
    /// surface grown by its radius.
    pub position: &'a mut [T],
    /// The shape's outward unit normal at the last hit, `k × dim`.
    pub normal: &'a mut [T],
}

impl<T: Real> ContactBlock<'_, T> {
    /// The same block, borrowed again (for the next collider).
    pub fn reborrow(&mut self) -> ContactBlock<'_, T> {
        ContactBlock {
            dim: self.dim,
            x: &mut *self.x,
            v: &mut *self.v,
            w: self.w,
            f: self.f,
            hits: self.hits.as_deref_mut(),
            record: self.record.as_mut().map(|r| HitRecord {
                time: &mut *r.time,
                position: &mut *r.position,
                normal: &mut *r.normal,
            }),
            boxes: self.boxes.as_mut().map(|b| b.reborrow()),
        }
    }
}

/// Every collider of `colliders` on `block`, in the order they were added
/// (each sees where the ones before it left the particles); returns the
/// sum of what their [`Collider::resolve`] returned. The one loop of every
/// route.
pub(crate) fn resolve_all<T: Real>(
    colliders: &[Box<dyn Collider<T>>],
    mut block: ContactBlock<'_, T>,
    contact: &Contact<'_, T>,
) -> usize {
    colliders
        .iter()
        .map(|c| c.resolve(block.reborrow(), contact))
        .sum()
}

impl<T: Copy> HitRecord<'_, T> {
    /// Records that particle `i` of the block hit at time `t` (s), at `x`
    /// (m), where the outward normal is `n`.
    #[inline]
    fn write<const D: usize>(&mut self, i: usize, t: T, x: &[T; D], n: &[T; D]) {
        self.time[i] = t;
        self.position[i * D..(i + 1) * D].copy_from_slice(x);
        self.normal[i * D..(i + 1) * D].copy_from_slice(n);
    }
}

/// Something particles bounce off.
pub trait Collider<T: Real>: Send + Sync {
    /// A short name for messages (`"Plane"`).
    fn name(&self) -> String;

    /// Checks the collider against the dimension of the system it is added to.
    fn bind(&mut self, dim: usize) -> Result<(), MotesError>;

    /// Resolves contacts of one block of particles after a step. Returns how
    /// many particles it changed.
    ///
    /// Must act on each particle independently of the others: the engine
    /// calls it on blocks of particles, from several threads.
    fn resolve(&self, block: ContactBlock<'_, T>, contact: &Contact<'_, T>) -> usize;

    /// Whether [`Contact::x_prev`] is needed (the world then keeps the
    /// positions of the start of each step).
    fn needs_previous_positions(&self) -> bool {
        false
    }

    /// Whether the collider's broad phase tests [`ContactBlock::boxes`]
    /// (the fused routes then fill them once a step, for all colliders).
    /// A collider given the boxes must extend those of the particles it
    /// moves. Default: no.
    fn uses_boxes(&self) -> bool {
        false
    }

    /// Whether the collider counts impacts or kills particles (the world
    /// then keeps the [`HITS`](crate::HITS) attribute and retires the
    /// particles marked dead).
    fn counts_hits(&self) -> bool {
        false
    }

    /// Whether the collider records each particle's last hit in
    /// [`ContactBlock::record`] (the world then keeps the hit attributes,
    /// [`HIT_TIME`](crate::HIT_TIME), [`HIT_POSITION`](crate::HIT_POSITION)
    /// and [`HIT_NORMAL`](crate::HIT_NORMAL), and does not fuse the step).
    /// A collider that records counts its hits too.
    fn records_hits(&self) -> bool {
        false
    }
    /// Whether [`time_of_impact_along`](Self::time_of_impact_along)
    /// answers: an integrator with a continuous extension (rk45) then stops
    /// its steps at the impacts it finds (see `World::step`). Default: no.
    fn locates_events(&self) -> bool {
        false
    }

    /// The first impact within a step of one particle (radius `r`, m) on
    /// the curved path `path(θ, x)`, which writes its position (m, `dim`
    /// values) at the fraction `θ ∈ [0, 1]` of the step: the smallest `θ`,
    /// to the last bit, at which its signed distance less `r` goes from
    /// `≥ 0` to `< 0` (the first `θ` where it is below), once the path has
    /// been farther than the contact distance ε (a particle resting in
    /// contact has no impact); only impacts before `before` are looked
    /// for. `None` when there is none, and always for colliders that do not
    /// [locate events](Self::locates_events).
    fn time_of_impact_along(
        &self,
        _dim: usize,
        _r: T,
        _path: &dyn Fn(T, &mut [T]),
        _before: T,
    ) -> Option<T> {
        None
    }

    /// Where the collider is at time `t` (s), as its contacts see it (see
    /// [`Placement`]). Default: at rest, placed about the origin.
    fn placement(&self, _t: f64) -> Placement {
        Placement::AT_REST
    }
}

/// Where a collider is at one time: the point `y` of the shape as it is
/// given is at `position + R (y − origin)`, where `R` is the rotation
/// matrix of `rotation`. For a collider at rest `position` is `origin` and
/// `rotation` is (1, 0, 0, 0) at every time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The point its motion places and turns the shape about, as the shape
    /// is given (m): the shape's [`reference_point`](Shape::reference_point).
    pub origin: [f64; 3],
    /// Where that point is (m).
    pub position: [f64; 3],
    /// The rotation from the shape as given, a unit quaternion (w, x, y, z).
    pub rotation: [f64; 4],
}

impl Placement {
    /// A collider at rest about the origin.
    pub const AT_REST: Self = Self {
        origin: [0.0; 3],
        position: [0.0; 3],
        rotation: [1.0, 0.0, 0.0, 0.0],
    };
}

/// Samples of the path a step that [`Collider::time_of_impact_along`]
/// brackets an impact on (the chord between two samples is swept too, so
/// a shape thinner than the gap between samples is not passed over).
pub const PATH_SAMPLES: usize = 16;

/// [`Collider::time_of_impact_along`] for `shape`: the path sampled at
/// `PATH_SAMPLES + 1` evenly spaced `θ` (and, where the chord between two
/// samples passes through the shape while neither is inside, the middle of
/// the chord's part inside, then `PATH_SAMPLES − 1` points between them);
/// the first bracket `d(θ_lo) ≥ 0 > d(θ_hi)` after the path has
/// left the contact band is refined by bisection to adjacent floats.
fn time_of_impact_along<T: Real, S: Shape<T>, const D: usize>(
    shape: &S,
    epsilon: T,
    r: T,
    path: &dyn Fn(T, &mut [T]),
    before: T,
) -> Option<T> {
    let at = |theta: T| {
        let mut x = [T::zero(); D];
        path(theta, &mut x);
        let d = shape.signed_distance(&x) - r;
        (x, d)
    };
    let (mut a, d0) = at(T::zero());
    // the contact band: ε, or a few roundings of the coordinates
    let scale = a.iter().fold(T::one() + r.abs(), |m, c| m.max(c.abs()));
    let band = epsilon.max(T::lit(64.0) * T::epsilon() * scale);
    let mut armed = d0 > band;
    let refine = |mut lo: T, mut hi: T| {
        loop {
            let mid = T::lit(0.5) * (lo + hi);
            if mid <= lo || mid >= hi {
                return hi;
            }
            if at(mid).1 < T::zero() {
                hi = mid;
            } else {
                lo = mid;
            }
        }
    };
    let n = T::lit(PATH_SAMPLES as f64);
    let mut lo = T::zero();
    for j in 1..=PATH_SAMPLES {
        if lo >= before {
            return None;
        }
        let hi = T::lit(j as f64) / n;
        let (b, d) = at(hi);
        if armed {
            if d < T::zero() {
                return Some(refine(lo, hi));
            }
            // both ends outside: the chord may still cross a thin part,
            // between where it enters (s_in along it) and leaves (s_out
            // back from its end); the path is looked at half-way, and, if
            // not inside there, at PATH_SAMPLES − 1 points between
            if let Some((s_in, _)) = shape.sweep(&a, &b, r) {
                let f = match shape.sweep(&b, &a, r) {
                    Some((s_out, _)) => T::lit(0.5) * (s_in + T::one() - s_out),
                    None => s_in,
                };
                let th = lo + (hi - lo) * f;
                if th > lo && at(th).1 < T::zero() {
                    return Some(refine(lo, th));
                }
                let m = T::lit(PATH_SAMPLES as f64);
                let mut sub_lo = lo;
                for q in 1..PATH_SAMPLES {
                    let th = lo + (hi - lo) * T::lit(q as f64) / m;
                    if at(th).1 < T::zero() {
                        return Some(refine(sub_lo, th));
                    }
                    sub_lo = th;
                }
            }
        } else if d > band {
            armed = true;
        }
        a = b;
        lo = hi;
    }
    None
}

/// The geometry of a collider: where its surface is.
///
/// The distance must be computed the same way for every particle (the
/// response computes it for whole groups at once, where the compiler
/// vectorises it) and must not depend on other particles.
pub trait Shape<T: Real>: Send + Sync {
    /// The shape's name, as users spell it (`"Plane"`).
    const NAME: &'static str;

    /// Number of coordinates of the shape's points (2 or 3).
    fn dim(&self) -> usize;

    /// Signed distance (m) of `x` from the surface: positive outside,
    /// negative inside (behind a plane).
    fn signed_distance<const D: usize>(&self, x: &[T; D]) -> T;

    /// The outward unit normal of the surface at its point nearest `x`.
    fn normal<const D: usize>(&self, x: &[T; D]) -> [T; D];

    /// [`signed_distance`](Shape::signed_distance) and
    /// [`normal`](Shape::normal) as the functions the response calls for
    /// whole blocks of particles. A shape may return ones that hold what
    /// they read (a plane's point and normal) by value, so that it stays in
    /// registers through the loops; they must give the same values.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn kernels<const D: usize>(
        &self,
    ) -> (impl Fn(&[T; D]) -> T + '_, impl Fn(&[T; D]) -> [T; D] + '_) {
        (
            move |x: &[T; D]| self.signed_distance(x),
            move |x: &[T; D]| self.normal(x),
        )
    }

    /// [`normal`](Shape::normal) at a point `x` whose signed distance
    /// `d` (m, as [`distances_below`](Shape::distances_below) gave it, up to
    /// a rounding) is known: the same normal, which a shape may find faster
    /// from `d` (a mesh starts its descent with that radius). Default: the
    /// normal of [`kernels`](Shape::kernels).
    #[inline(always)]
    fn normal_near<const D: usize>(&self) -> impl Fn(&[T; D], T) -> [T; D] + '_ {
        let (_, normal) = self.kernels::<D>();
        move |x: &[T; D], _d: T| normal(x)
    }

    /// The end-of-step test's distances (m, less the radii) of the
    /// `candidates` of a group of particles (bit `k`: row `k` of `x`, `k ×
    /// D`; radii `radius`) into `dist`: the signed distance wherever it is
    /// below `epsilon`, and elsewhere any value of at least `epsilon` — a
    /// lower bound, which a shape may find faster than the distance (a
    /// mesh, from a grid of clearances), since the test asks only which
    /// particles are within ε. Returns the bit set of the candidates
    /// within `epsilon`. Default: the distances of
    /// [`kernels`](Shape::kernels), one by one for a few candidates and the
    /// whole group at once (vectorised) for many, the same bits either way.
    #[inline(always)]
    fn distances_below<const D: usize>(
        &self,
        x: &[T],
        radius: Option<&[T]>,
        epsilon: T,
        candidates: u64,
        dist: &mut [T],
    ) -> u64 {
        let (distance, _) = self.kernels::<D>();
        if candidates.count_ones() <= SPARSE {
            sparse_distances::<T, D>(&distance, x, radius, epsilon, candidates, dist)
        } else {
            candidates
                & match radius {
                    // one loop for points, one for particles with radii
                    None => distances::<T, D>(&distance, x, None, epsilon, dist),
                    Some(r) => distances::<T, D>(&distance, x, Some(r), epsilon, dist),
                }
        }
    }

    /// The `candidates` of a group of particles (bit `k`: row `k` of `a`
    /// and `b`, `k × D`; radii `radius`) whose motion over the step, from
    /// `a` to `b` (m), is proven by a cheap bound to stay farther than
    /// their radius and `epsilon` from the surface: the sweep finds no
    /// impact for them and the end-of-step test finds them beyond ε, so a
    /// continuous collider skips both. Default: none is known.
    #[inline(always)]
    fn stay_clear<const D: usize>(
        &self,
        _a: &[T],
        _b: &[T],
        _radius: Option<&[T]>,
        _epsilon: T,
        _candidates: u64,
    ) -> u64 {
        0
    }

    /// Builds what the shape's queries need ahead of the first step (a
    /// mesh's clearance grid), when it is added to a system rather than
    /// when it is made, so that a shape only declared or checked never
    /// pays for it. Default: nothing.
    fn prepare(&self) {}

    /// An axis-aligned box (lower and upper corner, m; the axes past the
    /// shape's dimension 0) holding every point of the solid, so that a
    /// point outside it grown by `g` is farther than `g` from the surface;
    /// `None` when there is none (a plane, a container). The colliders
    /// test only the particles whose step comes near it (a broad phase).
    fn bounds(&self) -> Option<([T; 3], [T; 3])> {
        None
    }

    /// The point (m) a moving collider's motion places and turns the shape
    /// about (a sphere's centre, the middle of a capsule's axis); the
    /// origin when the shape names none.
    fn reference_point(&self) -> [T; 3] {
        [T::zero(); 3]
    }

    /// The first impact of a point moving on the segment from `a` to `b`
    /// (m) with the surface grown by `r` (m, the particle's radius): the
    /// fraction `s ∈ [0, 1]` of the segment at which it reaches signed
    /// distance `r` heading in, and the outward normal there. `None` when
    /// it does not, or when `a` is already closer than `r` (the discrete
    /// test handles a particle that starts inside). Closed forms per shape
    /// (ray–sphere, the slab test, ...).
    /// A shape without a sweep is detected discretely whatever the
    /// collider's detection.
    fn sweep<const D: usize>(&self, _a: &[T; D], _b: &[T; D], _r: T) -> Option<(T, [T; D])> {
        None
    }
}

/// A shape that can be made again in another float type (the declared
/// kinds are made in `f64` and cast).
pub trait CastShape<T: Real>: Shape<T> {
    /// The same shape in another float type.
    type Cast<U: Real>: Shape<U>;

    /// The same shape in float type `U`, checked again there.
    fn cast<U: Real>(&self) -> Result<Self::Cast<U>, MotesError>;
}

/// Witkin's collision response, the same for every shape: a particle with
/// `d < ε` (`d` the signed distance minus its radius) and `N·v < 0`
/// responds with `v' = v_T − k_r v_N`. Three refinements make it behave:
///
/// * **No tunnelling**: a particle found inside is projected back onto the
///   surface, so no particle ends a step on the wrong side. The speed it
///   gained from the pressing forces while inside is taken back with it
///   (`|v_N|² − 2 a p` at depth `p`), so the bounce starts from the speed
///   the particle had when it crossed the surface.
/// * **Resting contact**: when the approach speed is no more than what the
///   applied forces pressing the particle in give in three steps
///   (`−v_N ≤ 3 dt · max(0, −(f·N)/m)`), the particle is in contact, not
///   bouncing: `v_N` is set to zero instead of reflected. A particle resting
///   on a surface therefore stays exactly on it, without jitter and without
///   sinking.
/// * **Friction** (Coulomb, as an impulse): the normal velocity change
///   `Δv_N` buys a tangential slow-down of at most `μ Δv_N`, never past zero,
///   so friction slows a sliding particle but never reverses it. Under
///   gravity `g` in resting contact this is the deceleration `μ g`.
///
/// The [`Reaction`] chooses between this bounce, sliding (the same with
/// no rebound), sticking and killing; a bounce may kill on the particle's
/// `kill_on_hit`-th impact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response<T> {
    /// Restitution `k_r ∈ [0, 1]`.
    pub restitution: T,
    /// Coulomb friction coefficient `μ ≥ 0`.
    pub friction: T,
    /// Contact distance ε (m, ≥ 0).
    pub epsilon: T,
    /// What a particle in contact does.
    pub reaction: Reaction,
    /// The impact (counted over every collider, in the [`HITS`](crate::HITS)
    /// attribute) on which a bouncing particle dies: 3 kills it on its
    /// third bounce; 0 never.
    pub kill_on_hit: u32,
}

/// What a particle within ε of a collider does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reaction {
    /// Witkin's response: `v' = v_T − k_r v_N`, resting contact, friction.
    Bounce,
    /// Stops dead (`v = 0`) on the surface.
    Stick,
    /// Dies at the end of the step (its hits are set to `inf`).
    Kill,
    /// Keeps only its tangential velocity (`v_N` removed: no rebound),
    /// slowed by Coulomb friction as a bounce is.
    Slide,
}

impl Reaction {
    /// The names users give, in the order of the variants.
    pub const NAMES: [&'static str; 4] = ["bounce", "stick", "kill", "slide"];

    /// The reaction named `name`.
    pub fn from_name(name: &str) -> Result<Self, MotesError> {
        match name {
            "bounce" => Ok(Self::Bounce),
            "stick" => Ok(Self::Stick),
            "kill" => Ok(Self::Kill),
            "slide" => Ok(Self::Slide),
            other => Err(MotesError::parameter(
                "response",
                "must be 'bounce', 'stick', 'kill' or 'slide'",
                format!("{other:?}"),
            )),
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// How a collider finds the particles that meet it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Detection {
    /// Witkin's test at the end of each step: within ε and heading in. A
    /// particle that crosses a thin shape within one step is not seen.
    Discrete,
    /// Each particle's motion over the step is swept against the shape and
    /// stopped at the first time of impact; needs the positions of the
    /// start of the step (the fused kernel keeps each block's in its
    /// scratch, the other routes a copy of the system's).
    Continuous,
}

impl Detection {
    /// The names users give, in the order of the variants.
    pub const NAMES: [&'static str; 2] = ["discrete", "continuous"];

    /// The detection named `name`.
    pub fn from_name(name: &str) -> Result<Self, MotesError> {
        match name {
            "discrete" => Ok(Self::Discrete),
            "continuous" => Ok(Self::Continuous),
            other => Err(MotesError::parameter(
                "detection",
                "must be 'discrete' or 'continuous'",
                format!("{other:?}"),
            )),
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

impl<T: Real> Response<T> {
    /// Default contact distance ε (m).
    pub const DEFAULT_EPSILON: f64 = 1e-9;

    /// A response with restitution `k_r ∈ [0, 1]`, friction `μ ≥ 0` and the
    /// default ε; `what` names the collider in messages.
    pub fn new(what: &str, restitution: T, friction: T) -> Result<Self, MotesError> {
        if !(restitution >= T::zero() && restitution <= T::one()) {
            return Err(MotesError::parameter(
                format!("{what} restitution"),
                "must be in [0, 1]",
                restitution,
            ));
        }
        check_at_least(&format!("{what} friction"), friction, 0.0)?;
        Ok(Self {
            restitution,
            friction,
            epsilon: T::lit(Self::DEFAULT_EPSILON),
            reaction: Reaction::Bounce,
            kill_on_hit: 0,
        })
    }

    /// The same response with `reaction`, killing a bouncing particle on
    /// its `kill_on_hit`-th impact (0: never).
    pub fn with_reaction(mut self, reaction: Reaction, kill_on_hit: u32) -> Self {
        self.reaction = reaction;
        self.kill_on_hit = kill_on_hit;
        self
    }

    /// Whether it counts impacts or kills.
    pub fn counts_hits(&self) -> bool {
        self.reaction == Reaction::Kill || self.kill_on_hit > 0
    }

    /// The same response in float type `U` (checked again there).
    pub fn cast<U: Real>(&self, what: &str) -> Result<Response<U>, MotesError> {
        use crate::math::cast;
        let mut r = Response::new(what, cast(self.restitution), cast(self.friction))?;
        check_at_least(&format!("{what} epsilon"), cast::<T, U>(self.epsilon), 0.0)?;
        r.epsilon = cast(self.epsilon);
        Ok(r.with_reaction(self.reaction, self.kill_on_hit))
    }

    /// The velocity change of a particle heading in (`vn = N·v < 0`, `vi`
    /// its velocity, `n` the outward normal) that crossed the surface at
    /// `approach` (m/s, ≥ 0) while the applied forces pressed it in: a
    /// bounce with restitution, or none in resting contact (and always none
    /// for a slide), with Coulomb friction on the tangential part; an impact
    /// counts in `hit` (and kills on the `kill_on_hit`-th).
    #[inline(always)]
    fn respond<const D: usize>(
        &self,
        vi: &mut [T],
        n: &[T; D],
        vn: T,
        approach: T,
        resting: bool,
        hit: Option<&mut T>,
    ) {
        // an impact counts; the kill_on_hit-th kills
        if let (false, Some(h)) = (resting, hit) {
            *h += T::one();
            if self.kill_on_hit > 0 && *h >= T::lit(self.kill_on_hit as f64) {
                *h = T::infinity();
            }
        }
        let vn_new = if resting || self.reaction == Reaction::Slide {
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
    }

    /// Continuous detection of the particles of `block` against `shape`:
    /// each particle's motion over the step is the segment from its
    /// position at the start (`x_prev`) to its position now, travelled at
    /// its velocity now (exactly so for symplectic Euler, which moves each
    /// particle by `v(t + dt) dt`). At the first impact on the segment the
    /// particle is put on the surface and responds; a bounce or slide then
    /// travels the rest of the step with its new velocity and is swept
    /// again, up to [`MAX_HITS`] impacts; a stuck or killed particle stays
    /// where it met the surface. Returns how many particles it changed.
    #[inline(always)]
    fn sweep_block<S: Shape<T>, const D: usize>(
        &self,
        shape: &S,
        block: &mut ContactBlock<'_, T>,
        contact: &Contact<'_, T>,
        x_prev: &[T],
        masks: &mut [u64; MASKS],
        given: bool,
    ) -> usize {
        let rest_dt = T::lit(3.0) * contact.dt;
        let k = block.w.len();
        let mut touched = 0;
        let bounds = shape.bounds().map(|b| (b, reach_of(&b, self.epsilon)));
        // the particles of each group of 64 that come near (the broad
        // phase: `masks` when `given`, else from the rows), then those one
        // by one
        let next = |x: &[T], i: usize, masks: &[u64; MASKS]| {
            let j = k.min(i + 64);
            let g0 = contact.first + i;
            match &bounds {
                Some(_) if given => masks[i / 64],
                Some((b, reach)) => near_bounds::<T, D>(
                    b,
                    *reach,
                    &x[i * D..j * D],
                    Some(&x_prev[i * D..j * D]),
                    contact.radius.map(|r| &r[g0..g0 + j - i]),
                ),
                None => rows_of(j - i),
            }
        };
        // the near ones of the group at `i`, less those proven to stay
        // clear over the step: the end-of-step test (which reads `masks`)
        // would find those beyond ε as well, so it leaves them out too
        let near_of = |x: &[T], i: usize, masks: &mut [u64; MASKS]| {
            let j = k.min(i + 64);
            let g0 = contact.first + i;
            let near = next(x, i, masks);
            let clear = shape.stay_clear::<D>(
                &x_prev[i * D..j * D],
                &x[i * D..j * D],
                contact.radius.map(|r| &r[g0..g0 + j - i]),
                self.epsilon,
                near,
            );
            if let Some(m) = masks.get_mut(i / 64) {
                *m = near & !clear;
            }
            near & !clear
        };
        let mut group = 0;
        let mut near = if k > 0 { near_of(block.x, 0, masks) } else { 0 };
        loop {
            if near == 0 {
                group += 64;
                if group >= k {
                    break;
                }
                near = near_of(block.x, group, masks);
                continue;
            }
            let i = group + near.trailing_zeros() as usize;
            near &= near - 1;
            let wi = block.w[i];
            if wi == T::zero() {
                continue;
            }
            let g = contact.first + i;
            let r = contact.radius.map_or(T::zero(), |r| r[g]);
            let mut a: [T; D] = std::array::from_fn(|c| x_prev[i * D + c]);
            let row = i * D..(i + 1) * D;
            let mut b: [T; D] = block.x[row.clone()].try_into().expect("a row");
            // the time left in the step (s), travelled from a to b
            let mut left = contact.dt;
            let mut hit_any = false;
            for _ in 0..MAX_HITS {
                let Some((s, n)) = shape.sweep(&a, &b, r) else {
                    break;
                };
                hit_any = true;
                let p: [T; D] = std::array::from_fn(|c| a[c] + s * (b[c] - a[c]));
                left *= T::one() - s;
                let vi = &mut block.v[row.clone()];
                let fi = &block.f[row.clone()];
                let hit = block.hits.as_deref_mut().map(|h| &mut h[i]);
                let record = block.record.as_mut();
                // the time of impact (s): what is left of the step before the end
                let when = || contact.t - left;
                match self.reaction {
                    Reaction::Kill => {
                        if let Some(h) = hit {
                            *h = T::infinity();
                        }
                        if let Some(rec) = record {
                            rec.write(i, when(), &p, &n);
                        }
                        b = p;
                        break;
                    }
                    Reaction::Stick => {
                        if let Some(rec) = record {
                            let vn = dot(vi, &n);
                            let press = (-wi * dot(fi, &n)).max(T::zero());
                            if vn < T::zero() && -vn > rest_dt * press {
                                rec.write(i, when(), &p, &n);
                                if let Some(h) = hit {
                                    *h += T::one();
                                }
                            }
                        }
                        vi.fill(T::zero());
                        b = p;
                        break;
                    }
                    Reaction::Bounce | Reaction::Slide => {}
                }
                let vn = dot(vi, &n);
                if vn < T::zero() {
                    let press = (-wi * dot(fi, &n)).max(T::zero());
                    let approach = -vn;
                    let resting = approach <= rest_dt * press;
                    if let (false, Some(rec)) = (resting, record) {
                        rec.write(i, when(), &p, &n);
                    }
                    self.respond::<D>(vi, &n, vn, approach, resting, hit);
                }
                // the rest of the step, from the surface
                a = p;
                b = std::array::from_fn(|c| p[c] + vi[c] * left);
            }
            if hit_any {
                block.x[row].copy_from_slice(&b);
                if let Some(boxes) = block.boxes.as_mut() {
                    boxes.extend::<D>(i, &b, r);
                }
                touched += 1;
            }
        }
        touched
    }

    /// The response to `shape` of the particles of `block`: the continuous
    /// sweep first when `continuous` and the start positions are given,
    /// then the discrete test at the end of the step (which also catches
    /// particles that started inside, and settles resting contact).
    #[inline(always)]
    fn resolve<S: Shape<T>, const D: usize>(
        &self,
        shape: &S,
        mut block: ContactBlock<'_, T>,
        contact: &Contact<'_, T>,
        continuous: bool,
    ) -> usize {
        let mut swept = 0;
        // the sweep's broad phase, reused by the end-of-step test (a
        // particle whose step does not come near cannot end near), for
        // blocks of up to 64 × MASKS particles
        let mut masks = [0u64; MASKS];
        let bounds = shape.bounds().map(|b| (b, reach_of(&b, self.epsilon)));
        // with the block's swept boxes, every group's mask at once
        let given = match (&bounds, &block.boxes) {
            (Some((b, reach)), Some(boxes)) if boxes.len() == block.w.len() => {
                for (g, m) in masks.iter_mut().enumerate().take(boxes.len().div_ceil(64)) {
                    *m = boxes.near::<D>(b, *reach, g * 64);
                }
                boxes.len() <= 64 * MASKS
            }
            _ => false,
        };
        let mut swept_masks = given;
        if continuous && let Some(x_prev) = contact.x_prev {
            swept = self.sweep_block::<S, D>(shape, &mut block, contact, x_prev, &mut masks, given);
            swept_masks = bounds.is_some() && block.w.len() <= 64 * MASKS;
        }
        let ContactBlock {
            x,
            v,
            w,
            f,
            mut hits,
            mut record,
            mut boxes,
            ..
        } = block;
        let radius = contact
            .radius
            .map(|r| &r[contact.first..contact.first + w.len()]);
        // three steps' worth of pressing acceleration: explicit Euler's bounce
        // sequence settles at an impact speed of 2 g dt for k_r = 1/2
        let rest_dt = T::lit(3.0) * contact.dt;
        let normal = shape.normal_near::<D>();
        let mut touched = 0;
        // detect in groups: first every distance of the group, without a
        // branch (the compiler vectorises this), then the rare contacts
        let mut dist = [T::zero(); GROUP];
        for (g, (((xg, vg), fg), wg)) in x
            .chunks_mut(GROUP * D)
            .zip(v.chunks_mut(GROUP * D))
            .zip(f.chunks(GROUP * D))
            .zip(w.chunks(GROUP))
            .enumerate()
        {
            let rg = radius.map(|r| &r[g * GROUP..g * GROUP + wg.len()]);
            // the broad phase: a group none of which comes near is done
            let candidates = match &bounds {
                Some(_) if swept_masks => masks[g],
                Some((b, reach)) => near_bounds::<T, D>(b, *reach, xg, None, rg),
                None => u64::MAX,
            };
            if candidates == 0 {
                continue;
            }
            // bit k: particle k of the group is within ε
            let mut near = shape.distances_below::<D>(xg, rg, self.epsilon, candidates, &mut dist);
            // those the loop below may move, whose boxes then grow
            let moved = near;
            while near != 0 {
                let k = near.trailing_zeros() as usize;
                near &= near - 1;
                let (d, wi) = (dist[k], wg[k]);
                if wi == T::zero() {
                    continue;
                }
                // the centre's distance, for the normal
                let r_k = rg.map_or(T::zero(), |r| r[k]);
                let r = k * D..(k + 1) * D;
                let (xi, vi, fi) = (&mut xg[r.clone()], &mut vg[r.clone()], &fg[r]);
                let i = g * GROUP + k;
                let hit = hits.as_deref_mut().map(|h| &mut h[i]);
                let record = record.as_mut();
                // where it meets the surface: projected out if inside
                let on_surface = |xi: &[T], n: &[T; D]| -> [T; D] {
                    std::array::from_fn(|c| xi[c] - d.min(T::zero()) * n[c])
                };
                match self.reaction {
                    Reaction::Kill => {
                        // dies where it is, at the end of the step (the
                        // record of a kill already made, by the sweep at
                        // its time of impact, stays)
                        let dead = hit.as_deref().is_some_and(|h| *h == T::infinity());
                        if let Some(h) = hit {
                            *h = T::infinity();
                        }
                        if let (false, Some(rec)) = (dead, record) {
                            let n = normal(xi.as_ref().try_into().expect("a row"), d + r_k);
                            rec.write(i, contact.t, &on_surface(xi, &n), &n);
                        }
                        touched += 1;
                        continue;
                    }
                    Reaction::Stick => {
                        let n = normal(xi.as_ref().try_into().expect("a row"), d + r_k);
                        if let Some(rec) = record {
                            let vn = dot(vi, &n);
                            if vn < T::zero() {
                                let press = (-wi * dot(fi, &n)).max(T::zero());
                                let depth = (-d).max(T::zero());
                                let approach = (vn * vn - T::lit(2.0) * press * depth)
                                    .max(T::zero())
                                    .sqrt();
                                if approach > rest_dt * press {
                                    rec.write(i, contact.t, &on_surface(xi, &n), &n);
                                    if let Some(h) = hit {
                                        *h += T::one();
                                    }
                                }
                            }
                        }
                        vi.fill(T::zero());
                        if d < T::zero() {
                            for c in 0..D {
                                xi[c] -= d * n[c];
                            }
                        }
                        touched += 1;
                        continue;
                    }
                    Reaction::Bounce | Reaction::Slide => {}
                }
                let n = normal(xi.as_ref().try_into().expect("a row"), d + r_k);
                let mut changed = false;

                // respond: heading in
                let vn = dot(vi, &n);
                if vn < T::zero() {
                    // normal acceleration pressing in (≥ 0), from the applied forces
                    let press = (-wi * dot(fi, &n)).max(T::zero());
                    // approach speed where the particle crossed the surface: a
                    // particle found at depth p = −d has gained √(2·press·p)
                    // since, which the projection below takes back
                    let depth = (-d).max(T::zero());
                    let approach = (vn * vn - T::lit(2.0) * press * depth)
                        .max(T::zero())
                        .sqrt();
                    let resting = approach <= rest_dt * press;
                    if let (false, Some(rec)) = (resting, record) {
                        rec.write(i, contact.t, &on_surface(xi, &n), &n);
                    }
                    self.respond::<D>(vi, &n, vn, approach, resting, hit);
                    changed = true;
                }

                // never end a step inside
                if d < T::zero() {
                    for c in 0..D {
                        xi[c] -= d * n[c];
                    }
                    changed = true;
                }
                touched += changed as usize;
            }
            if let Some(boxes) = boxes.as_mut() {
                let mut moved = moved;
                while moved != 0 {
                    let k = moved.trailing_zeros() as usize;
                    moved &= moved - 1;
                    let r = rg.map_or(T::zero(), |r| r[k]);
                    boxes.extend::<D>(g * GROUP + k, &xg[k * D..(k + 1) * D], r);
                }
            }
        }
        touched.max(swept)
    }
}

/// The signed distances (m) of a group of particles (`x`, `k × D`) from a
/// shape (`distance`), less their radii, into `dist`; returns the bit set
/// of those within `epsilon`. Branch-free, so the compiler vectorises it
/// (once for points, once for particles with radii).
#[inline(always)]
fn distances<T: Real, const D: usize>(
    distance: &impl Fn(&[T; D]) -> T,
    x: &[T],
    radius: Option<&[T]>,
    epsilon: T,
    dist: &mut [T],
) -> u64 {
    let mut near = 0u64;
    for (k, (d, xi)) in dist.iter_mut().zip(x.chunks_exact(D)).enumerate() {
        let xi = xi.try_into().expect("rows of D");
        let s = match radius {
            Some(r) => distance(xi) - r[k],
            None => distance(xi),
        };
        *d = s;
        near |= ((s < epsilon) as u64) << k;
    }
    near
}

/// Up to this many candidates of a group of 64 get their distances one by
/// one ([`sparse_distances`]); more, the whole group's at once
/// ([`distances`]). The same function gives the same bits either way.
const SPARSE: u32 = 12;

/// The signed distances (m) of the `candidates` (a bit set) of a group of
/// particles, one by one, as [`distances`] computes them; returns the bit
/// set of the candidates within `epsilon`.
#[inline(always)]
fn sparse_distances<T: Real, const D: usize>(
    distance: &impl Fn(&[T; D]) -> T,
    x: &[T],
    radius: Option<&[T]>,
    epsilon: T,
    mut candidates: u64,
    dist: &mut [T],
) -> u64 {
    let mut near = 0u64;
    while candidates != 0 {
        let k = candidates.trailing_zeros() as usize;
        candidates &= candidates - 1;
        let xi = x[k * D..(k + 1) * D].try_into().expect("rows of D");
        let s = match radius {
            Some(r) => distance(xi) - r[k],
            None => distance(xi),
        };
        dist[k] = s;
        near |= ((s < epsilon) as u64) << k;
    }
    near
}

/// A shape with Witkin's response: the collider of every shape.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeCollider<S, T> {
    shape: S,
    response: Response<T>,
    detection: Detection,
    /// Whether it records each particle's last hit (see [`HitRecord`]).
    record_hits: bool,
    /// How it moves; `None`: at rest (the path of a shape at rest).
    motion: Option<Motion>,
}

impl<T: Real, S: Shape<T>> ShapeCollider<S, T> {
    /// `shape` with `response`, detected at the end of each step.
    pub fn with_response(shape: S, response: Response<T>) -> Self {
        Self {
            shape,
            response,
            detection: Detection::Discrete,
            record_hits: false,
            motion: None,
        }
    }
    /// The same collider moved by `motion` (`None`: at rest). The motion's
    /// reference point should be the shape's
    /// [`reference_point`](Shape::reference_point).
    pub fn with_motion(mut self, motion: Option<Motion>) -> Self {
        self.motion = motion;
        self
    }
    /// How it moves (`None`: at rest).
    pub fn motion(&self) -> Option<&Motion> {
        self.motion.as_ref()
    }
    /// The same collider with `detection`.
    pub fn with_detection(mut self, detection: Detection) -> Self {
        self.detection = detection;
        self
    }
    /// The same collider, recording each particle's last hit (time,
    /// position, normal, in the hit attributes; see [`HitRecord`]) and
    /// counting its hits, when `record_hits`.
    pub fn with_record_hits(mut self, record_hits: bool) -> Self {
        self.record_hits = record_hits;
        self
    }
    /// Whether it records hits.
    pub fn record_hits(&self) -> bool {
        self.record_hits
    }
    /// The geometry.
    pub fn shape(&self) -> &S {
        &self.shape
    }
    /// The response.
    pub fn response(&self) -> &Response<T> {
        &self.response
    }
    /// How it finds contacts.
    pub fn detection(&self) -> Detection {
        self.detection
    }
    /// Restitution `k_r`.
    pub fn restitution(&self) -> T {
        self.response.restitution
    }
    /// Friction coefficient `μ`.
    pub fn friction(&self) -> T {
        self.response.friction
    }
    /// Contact distance ε (m).
    pub fn epsilon(&self) -> T {
        self.response.epsilon
    }
    /// Sets the contact distance ε (m, ≥ 0).
    pub fn with_epsilon(mut self, epsilon: T) -> Result<Self, MotesError> {
        check_at_least(&format!("{} epsilon", S::NAME), epsilon, 0.0)?;
        self.response.epsilon = epsilon;
        Ok(self)
    }
    /// The same collider in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<ShapeCollider<S::Cast<U>, U>, MotesError>
    where
        S: CastShape<T>,
    {
        Ok(ShapeCollider {
            shape: self.shape.cast::<U>()?,
            response: self.response.cast::<U>(S::NAME)?,
            detection: self.detection,
            record_hits: self.record_hits,
            motion: self.motion.clone(),
        })
    }
    /// `shape` with the response and detection declared in `p` (the
    /// parameters every collider kind shares: restitution, friction,
    /// epsilon, response, kill_on_hit, detection, record_hits, and the
    /// motion: velocity, angular_velocity, keys).
    pub(crate) fn from_shared_params(shape: S, p: &Params) -> Result<Self, MotesError> {
        let origin = shape.reference_point().map(crate::math::cast::<T, f64>);
        let motion = Motion::from_params(S::NAME, shape.dim(), origin, p)?;
        let kill_on_hit: f64 = p.number("kill_on_hit");
        if kill_on_hit.fract() != 0.0 {
            return Err(MotesError::parameter(
                format!("{} kill_on_hit", S::NAME),
                "must be a whole number",
                kill_on_hit,
            ));
        }
        let reaction = Reaction::from_name(p.choice("response"))?;
        let detection = Detection::from_name(p.choice("detection"))?;
        let response = Response::new(S::NAME, p.number("restitution"), p.number("friction"))?
            .with_reaction(reaction, kill_on_hit as u32);
        Ok(Self::with_response(shape, response)
            .with_epsilon(p.number("epsilon"))?
            .with_detection(detection)
            .with_record_hits(p.flag("record_hits"))
            .with_motion(motion))
    }
}

/// [`Response::resolve`] on one block as a [`Kernel`]: compiled once per
/// SIMD level, the shape's distances and sweeps inlined into each copy.
struct RestKernel<'a, 'b, S, T: Real, const D: usize> {
    response: &'a Response<T>,
    shape: &'a S,
    block: ContactBlock<'b, T>,
    contact: &'a Contact<'a, T>,
    continuous: bool,
}

impl<S: Shape<T>, T: Real, const D: usize> Kernel for RestKernel<'_, '_, S, T, D> {
    type Output = usize;
    #[inline(always)]
    fn run<const L: u8>(self) -> usize {
        self.response
            .resolve::<S, D>(self.shape, self.block, self.contact, self.continuous)
    }
}

/// [`Response::resolve_moving`] on one block as a [`Kernel`] (its own
/// copies, apart from those of a shape at rest: see there).
struct MovingKernel<'a, 'b, S, T: Real, const D: usize> {
    response: &'a Response<T>,
    shape: &'a S,
    motion: &'a Motion,
    block: ContactBlock<'b, T>,
    contact: &'a Contact<'a, T>,
    continuous: bool,
}

impl<S: Shape<T>, T: Real, const D: usize> Kernel for MovingKernel<'_, '_, S, T, D> {
    type Output = usize;
    #[inline(always)]
    fn run<const L: u8>(self) -> usize {
        self.response.resolve_moving::<S, D>(
            self.shape,
            self.motion,
            self.block,
            self.contact,
            self.continuous,
        )
    }
}

impl<T: Real, S: Shape<T>> Collider<T> for ShapeCollider<S, T> {
    fn name(&self) -> String {
        S::NAME.into()
    }

    /// The motion's pose at `t` ([`Motion::state_at`], the one the
    /// contacts use); at rest, the shape's reference point, not turned.
    fn placement(&self, t: f64) -> Placement {
        let origin = self
            .shape
            .reference_point()
            .map(crate::math::cast::<T, f64>);
        match &self.motion {
            Some(motion) => {
                let (position, rotation, _, _) = motion.state_at(t);
                Placement {
                    origin: motion.origin(),
                    position,
                    rotation,
                }
            }
            None => Placement {
                origin,
                position: origin,
                rotation: [1.0, 0.0, 0.0, 0.0],
            },
        }
    }

    fn bind(&mut self, dim: usize) -> Result<(), MotesError> {
        check_dim(&format!("{} point", S::NAME), self.shape.dim(), dim)?;
        self.shape.prepare();
        Ok(())
    }

    fn resolve(&self, mut block: ContactBlock<'_, T>, contact: &Contact<'_, T>) -> usize {
        let continuous = self.detection == Detection::Continuous;
        if !self.record_hits {
            block.record = None;
        }
        if let Some(motion) = &self.motion {
            // a moving shape has no box in the world's frame (its own
            // broad phase runs in its frame), and the boxes of all grow to
            // where it leaves them
            let ContactBlock {
                dim,
                x,
                v,
                w,
                f,
                hits,
                record,
                boxes,
            } = block;
            let block = ContactBlock {
                dim,
                x: &mut *x,
                v,
                w,
                f,
                hits,
                record,
                boxes: None,
            };
            let (response, shape) = (&self.response, &self.shape);
            let moved = match dim {
                2 => dispatch(MovingKernel::<S, T, 2> {
                    response,
                    shape,
                    motion,
                    block,
                    contact,
                    continuous,
                }),
                _ => dispatch(MovingKernel::<S, T, 3> {
                    response,
                    shape,
                    motion,
                    block,
                    contact,
                    continuous,
                }),
            };
            if let Some(mut boxes) = boxes {
                let radius = contact
                    .radius
                    .map(|r| &r[contact.first..contact.first + w.len()]);
                match dim {
                    2 => boxes.extend_all::<2>(x, radius),
                    _ => boxes.extend_all::<3>(x, radius),
                }
            }
            return moved;
        }
        let (response, shape) = (&self.response, &self.shape);
        match block.dim {
            2 => dispatch(RestKernel::<S, T, 2> {
                response,
                shape,
                block,
                contact,
                continuous,
            }),
            _ => dispatch(RestKernel::<S, T, 3> {
                response,
                shape,
                block,
                contact,
                continuous,
            }),
        }
    }

    fn needs_previous_positions(&self) -> bool {
        self.detection == Detection::Continuous
    }

    fn uses_boxes(&self) -> bool {
        self.shape.bounds().is_some() && self.motion.is_none()
    }

    fn counts_hits(&self) -> bool {
        self.record_hits || self.response.counts_hits()
    }

    fn records_hits(&self) -> bool {
        self.record_hits
    }

    fn locates_events(&self) -> bool {
        // a moving collider's impacts are not located (its pose would have
        // to follow the path): rk45 tests it at the end of its steps
        self.detection == Detection::Continuous && self.motion.is_none()
    }

    fn time_of_impact_along(
        &self,
        dim: usize,
        r: T,
        path: &dyn Fn(T, &mut [T]),
        before: T,
    ) -> Option<T> {
        if !self.locates_events() {
            return None;
        }
        let eps = self.response.epsilon;
        match dim {
            2 => time_of_impact_along::<T, S, 2>(&self.shape, eps, r, path, before),
            _ => time_of_impact_along::<T, S, 3>(&self.shape, eps, r, path, before),
        }
    }
}

/// The parameters every collider kind shares, after its geometry: the
/// response (restitution, friction, epsilon, response, kill_on_hit), the
/// detection, whose default is `detection`, and record_hits.
macro_rules! shared_params {
    ($detection:literal; $($geometry:expr),* $(,)?) => {
        &[
            $($geometry,)*
            Param::new(
                "restitution",
                ParamKind::Number,
                "",
                "coefficient of restitution k_r",
            )
            .default(ParamDefault::Number(0.5))
            .min(0.0)
            .max(1.0)
            .tunable(),
            Param::new(
                "friction",
                ParamKind::Number,
                "",
                "Coulomb friction coefficient μ",
            )
            .default(ParamDefault::Number(0.0))
            .min(0.0)
            .tunable(),
            Param::new("epsilon", ParamKind::Number, "m", "contact distance")
                .default(ParamDefault::Number($crate::collide::Response::<f64>::DEFAULT_EPSILON))
                .min(0.0),
            Param::new(
                "response",
                ParamKind::Choice(&$crate::collide::Reaction::NAMES),
                "",
                "what a particle in contact does: bounce, stick (stop on the surface), kill (die at the end of the step) or slide (lose the normal velocity, keep the tangential one less friction)",
            )
            .default(ParamDefault::Choice("bounce")),
            Param::new(
                "kill_on_hit",
                ParamKind::Number,
                "",
                "the impact (bounce, counted over every collider) on which a particle dies: 3 = on its third bounce; 0 = never",
            )
            .default(ParamDefault::Number(0.0))
            .min(0.0)
            .max(1e9),
            Param::new(
                "detection",
                ParamKind::Choice(&$crate::collide::Detection::NAMES),
                "",
                "discrete (within ε at the end of each step) or continuous (each particle's motion over the step swept against the shape, so that nothing passes through; with rk45, the impacts located on the step's continuous extension)",
            )
            .default(ParamDefault::Choice($detection)),
            Param::new(
                "record_hits",
                ParamKind::Flag,
                "",
                "record each particle's last hit in the attributes hit_time (s: the time of impact within the step for continuous detection, the end of the step for discrete; -inf before any hit), hit_position (m) and hit_normal (the shape's outward unit normal), and count the hits in hits (Houdini's hittime, hitpos, hitnml, hitnum); the step is then not fused",
            )
            .default(ParamDefault::Flag(false)),
            Param::new(
                "velocity",
                ParamKind::Vector,
                "m/s",
                "the collider's linear velocity: from where it is given at t = 0 it moves at this velocity (the response then uses the velocity relative to its surface)",
            )
            .default(ParamDefault::Derived("at rest")),
            Param::new(
                "angular_velocity",
                ParamKind::Triple,
                "rad/s",
                "the collider's angular velocity (wx, wy, wz) about its reference point (a sphere's or box's centre, the middle of a capsule's or cylinder's axis, a plane's point), three numbers whatever the dimension; in 2-D (0, 0, wz)",
            )
            .default(ParamDefault::Derived("none")),
            Param::new(
                "keys",
                ParamKind::Keys,
                "s, m",
                "keyframed motion instead of velocities: a list of keys {t, center, rotation}, times strictly ascending; center (default: as given) is where the reference point is at t, rotation (default: none) a unit quaternion (w, x, y, z) turning the collider about it from where it is given; positions linear between keys, rotations slerped, held before the first key and after the last",
            )
            .default(ParamDefault::Derived("none")),
        ]
    };
}
pub(crate) use shared_params;

/// The plane through `point` P with unit normal N; the side N points to is
/// outside. Signed distance `(x − P)·N`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane<T> {
    dim: usize,
    point: [T; 3],
    normal: [T; 3],
}

impl<T: Real> Plane<T> {
    /// The plane through `point` (m) with `normal` (normalised here).
    pub fn new(point: &[T], normal: &[T]) -> Result<Self, MotesError> {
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
        let mut p = [T::zero(); 3];
        let mut n = [T::zero(); 3];
        for c in 0..point.len() {
            p[c] = point[c];
            n[c] = normal[c] / len;
        }
        Ok(Self {
            dim: point.len(),
            point: p,
            normal: n,
        })
    }
    /// A point on the plane (m).
    pub fn point(&self) -> &[T] {
        &self.point[..self.dim]
    }
    /// The unit normal.
    pub fn normal(&self) -> &[T] {
        &self.normal[..self.dim]
    }
}

impl<T: Real> Shape<T> for Plane<T> {
    const NAME: &'static str = "Plane";

    fn dim(&self) -> usize {
        self.dim
    }

    #[inline(always)]
    fn signed_distance<const D: usize>(&self, x: &[T; D]) -> T {
        let mut s = T::zero();
        #[allow(clippy::needless_range_loop)] // the formula reads by component
        for c in 0..D {
            s += (x[c] - self.point[c]) * self.normal[c];
        }
        s
    }

    #[inline(always)]
    fn normal<const D: usize>(&self, _x: &[T; D]) -> [T; D] {
        std::array::from_fn(|c| self.normal[c])
    }

    fn reference_point(&self) -> [T; 3] {
        self.point
    }

    /// Where the signed distance less `r`, linear along the segment,
    /// crosses zero from above: `s = d(a) / (d(a) − d(b))`.
    #[inline(always)]
    fn sweep<const D: usize>(&self, a: &[T; D], b: &[T; D], r: T) -> Option<(T, [T; D])> {
        let da = self.signed_distance(a) - r;
        let db = self.signed_distance(b) - r;
        if !(da >= T::zero() && db < T::zero()) {
            return None;
        }
        Some((da / (da - db), Shape::normal(self, a)))
    }

    /// The same sum and normal as [`signed_distance`](Shape::signed_distance)
    /// and [`normal`](Shape::normal), with the point and normal held by value.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn kernels<const D: usize>(
        &self,
    ) -> (impl Fn(&[T; D]) -> T + '_, impl Fn(&[T; D]) -> [T; D] + '_) {
        let p: [T; D] = std::array::from_fn(|c| self.point[c]);
        let n: [T; D] = std::array::from_fn(|c| self.normal[c]);
        (
            move |x: &[T; D]| {
                let mut s = T::zero();
                for c in 0..D {
                    s += (x[c] - p[c]) * n[c];
                }
                s
            },
            move |_: &[T; D]| n,
        )
    }
}

impl<T: Real> CastShape<T> for Plane<T> {
    type Cast<U: Real> = Plane<U>;

    fn cast<U: Real>(&self) -> Result<Plane<U>, MotesError> {
        use crate::math::cast_all;
        Plane::new(&cast_all(self.point()), &cast_all(self.normal()))
    }
}

/// A plane with Witkin's response: see [`Response`] and [`Plane`].
pub type PlaneCollider<T> = ShapeCollider<Plane<T>, T>;

impl<T: Real> ShapeCollider<Plane<T>, T> {
    /// Default contact distance ε (m).
    pub const DEFAULT_EPSILON: f64 = Response::<T>::DEFAULT_EPSILON;

    /// A plane through `point` (m) with `normal` (normalised here),
    /// restitution `k_r ∈ [0, 1]` and friction coefficient `μ ≥ 0`.
    pub fn new(point: &[T], normal: &[T], restitution: T, friction: T) -> Result<Self, MotesError> {
        let plane = Plane::new(point, normal)?;
        Ok(Self::with_response(
            plane,
            Response::new("Plane", restitution, friction)?,
        ))
    }

    /// A point on the plane (m).
    pub fn point(&self) -> &[T] {
        self.shape.point()
    }
    /// The unit normal.
    pub fn normal(&self) -> &[T] {
        self.shape.normal()
    }
    /// Signed distance (m) of `x` from the plane; negative behind it.
    pub fn distance(&self, x: &[T]) -> T {
        x.iter()
            .zip(self.point())
            .zip(self.normal())
            .fold(T::zero(), |s, ((&x, &p), &n)| s + (x - p) * n)
    }
}

impl<T: Real> Declared for PlaneCollider<T> {
    const SPEC: Spec = Spec {
        name: "Plane",
        scene_type: "plane",
        category: Category::Collider,
        in_scenes: true,
        doc: "A collision plane through a point with a normal; outside is where the normal points. Witkin's response with resting contact and Coulomb friction; or particles stick to it, or die on it, or die on their kill_on_hit-th bounce.",
        params: shared_params![
            "discrete";
            Param::new("point", ParamKind::Vector, "m", "a point on the plane"),
            Param::new(
                "normal",
                ParamKind::Vector,
                "",
                "the normal (normalised; not zero)",
            ),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let point = p.numbers::<T>("point").unwrap_or_default();
        let normal = p.numbers::<T>("normal").unwrap_or_default();
        Self::from_shared_params(Plane::new(&point, &normal)?, p)
    }
}
