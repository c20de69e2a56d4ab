//! The analytic shapes beside the plane: sphere, oriented box, capsule and
//! capped cylinder — each a signed distance, an outward normal and a
//! closed-form sweep (the first time a point moving on a segment reaches
//! the surface grown by the particle's radius).
//!
//! In 2-D the same formulas give the plane figures: a circle, a rectangle
//! (rotated about z), a stadium and a rectangle again (a capped cylinder's
//! section through its axis: length |b − a|, width 2R).

// the formulas read by component, over rows of a constant dimension
#![allow(clippy::needless_range_loop)]

use motes_ode::Real;

use super::{CastShape, Shape, ShapeCollider, shared_params};
use crate::MotesError;
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};
use crate::math::{cast, cast_all, check_vector};

// ---------------------------------------------------------------------------
// small helpers over fixed-size rows

#[inline(always)]
fn dot<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> T {
    let mut s = T::zero();
    for c in 0..D {
        s += a[c] * b[c];
    }
    s
}

#[inline(always)]
fn sub<T: Real, const D: usize>(a: &[T; D], b: &[T]) -> [T; D] {
    std::array::from_fn(|c| a[c] - b[c])
}

/// `x / |x|`, or `fallback` when `x` is zero.
#[inline(always)]
fn unit_or<T: Real, const D: usize>(x: &[T; D], fallback: [T; D]) -> [T; D] {
    let len = dot(x, x).sqrt();
    if len > T::zero() {
        std::array::from_fn(|c| x[c] / len)
    } else {
        fallback
    }
}

/// The unit vector along +y (the normal a shape gives where its own
/// formula has no direction: at a sphere's centre, on a capsule's axis).
#[inline(always)]
fn up<T: Real, const D: usize>() -> [T; D] {
    std::array::from_fn(|c| if c == 1 { T::one() } else { T::zero() })
}

/// A unit vector perpendicular to the unit vector `u`.
#[inline(always)]
fn perpendicular<T: Real, const D: usize>(u: &[T; D]) -> [T; D] {
    // the axis least along u, less its part along u
    let mut k = 0;
    for c in 1..D {
        if u[c].abs() < u[k].abs() {
            k = c;
        }
    }
    let e: [T; D] = std::array::from_fn(|c| if c == k { T::one() } else { T::zero() });
    let along = dot(&e, u);
    let p: [T; D] = std::array::from_fn(|c| e[c] - along * u[c]);
    unit_or(&p, up())
}

/// The roots `s1 ≤ s2` of `A s² + 2 B s + C = 0` (`A > 0`), computed without
/// cancellation; `None` when there are no two distinct real ones.
#[inline(always)]
fn roots<T: Real>(a: T, b: T, c: T) -> Option<(T, T)> {
    let disc = b * b - a * c;
    if !(disc > T::zero()) {
        return None;
    }
    // q = −(B + sign(B) √disc); the roots are q / A and C / q
    let q = if b >= T::zero() {
        -(b + disc.sqrt())
    } else {
        -b + disc.sqrt()
    };
    let (r1, r2) = (q / a, c / q);
    Some(if r1 <= r2 { (r1, r2) } else { (r2, r1) })
}

/// The fraction `s ∈ [0, 1]` at which the segment `a + s u` enters the ball
/// of centre `c` and radius `radius` (m); `None` when it starts inside (or
/// on the surface heading out), moves away or misses. The closed form of
/// `|a + s u − c|² = R²`, its smaller root as `C / (−B + √(B² − A C))`.
#[inline(always)]
pub(super) fn ball_entry<T: Real, const D: usize>(
    a: &[T; D],
    u: &[T; D],
    c: &[T],
    radius: T,
) -> Option<T> {
    let m = sub(a, c);
    let aa = dot(u, u);
    let bb = dot(&m, u);
    let cc = dot(&m, &m) - radius * radius;
    if cc < T::zero() || !(bb < T::zero()) || !(aa > T::zero()) {
        return None;
    }
    let disc = bb * bb - aa * cc;
    if disc < T::zero() {
        return None;
    }
    let s = cc / (-bb + disc.sqrt());
    (s <= T::one()).then_some(s)
}

/// A point `s` of the way from `a` to `b`.
#[inline(always)]
fn lerp<T: Real, const D: usize>(a: &[T; D], b: &[T; D], s: T) -> [T; D] {
    std::array::from_fn(|c| a[c] + s * (b[c] - a[c]))
}

/// Checks a radius (m): finite and > 0.
fn check_radius<T: Real>(what: &str, radius: T) -> Result<(), MotesError> {
    if radius > T::zero() && radius.is_finite() {
        Ok(())
    } else {
        Err(MotesError::parameter(
            what,
            "must be finite and > 0",
            radius,
        ))
    }
}

/// Two points of the same dimension, finite, apart: a capsule's or a
/// cylinder's ends.
fn check_ends<T: Real>(what: &str, a: &[T], b: &[T]) -> Result<(), MotesError> {
    check_vector(&format!("{what} a"), a)?;
    check_vector(&format!("{what} b"), b)?;
    if a.len() != b.len() {
        return Err(MotesError::Shape {
            what: format!("{what} b"),
            expected: format!("({},) like a", a.len()),
            got: format!("({},)", b.len()),
        });
    }
    if a == b {
        return Err(MotesError::parameter(
            format!("{what} b"),
            "must differ from a (the axis has no direction)",
            format!("{b:?}"),
        ));
    }
    Ok(())
}

fn row3<T: Real>(x: &[T]) -> [T; 3] {
    std::array::from_fn(|c| x.get(c).copied().unwrap_or(T::zero()))
}

// ---------------------------------------------------------------------------
// Sphere

/// The ball of `center` C and `radius` R; with `inside`, its inside is the
/// free space and the particles are kept in (a spherical container).
/// Signed distance `|x − C| − R` (outside), `R − |x − C|` (inside).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere<T> {
    dim: usize,
    center: [T; 3],
    radius: T,
    inside: bool,
}

impl<T: Real> Sphere<T> {
    /// The sphere of `center` (m) and `radius` (m, > 0); `inside` keeps
    /// particles in.
    pub fn new(center: &[T], radius: T, inside: bool) -> Result<Self, MotesError> {
        check_vector("Sphere center", center)?;
        check_radius("Sphere radius", radius)?;
        Ok(Self {
            dim: center.len(),
            center: row3(center),
            radius,
            inside,
        })
    }
    /// The centre (m).
    pub fn center(&self) -> &[T] {
        &self.center[..self.dim]
    }
    /// The radius (m).
    pub fn radius(&self) -> T {
        self.radius
    }
    /// Whether the particles are kept inside.
    pub fn inside(&self) -> bool {
        self.inside
    }
}

impl<T: Real> Shape<T> for Sphere<T> {
    const NAME: &'static str = "Sphere";

    fn dim(&self) -> usize {
        self.dim
    }

    fn bounds(&self) -> Option<([T; 3], [T; 3])> {
        // a sphere that keeps particles in is near them everywhere outside
        (!self.inside).then(|| grown(&self.center, &self.center, self.radius, self.dim))
    }

    fn reference_point(&self) -> [T; 3] {
        self.center
    }

    #[inline(always)]
    fn signed_distance<const D: usize>(&self, x: &[T; D]) -> T {
        let m = sub(x, &self.center);
        let l = dot(&m, &m).sqrt();
        if self.inside {
            self.radius - l
        } else {
            l - self.radius
        }
    }

    #[inline(always)]
    fn normal<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        let n = unit_or(&sub(x, &self.center), up());
        if self.inside { n.map(|c| -c) } else { n }
    }

    #[inline(always)]
    fn sweep<const D: usize>(&self, a: &[T; D], b: &[T; D], r: T) -> Option<(T, [T; D])> {
        let u: [T; D] = std::array::from_fn(|c| b[c] - a[c]);
        if !self.inside {
            let s = ball_entry(a, &u, &self.center, self.radius + r)?;
            let p = lerp(a, b, s);
            return Some((s, self.normal(&p)));
        }
        // inside: where the segment leaves the ball of radius R − r, from a
        // start in it (the larger root)
        let big = self.radius - r;
        if !(big > T::zero()) {
            return None;
        }
        let m = sub(a, &self.center);
        let aa = dot(&u, &u);
        let bb = dot(&m, &u);
        let cc = dot(&m, &m) - big * big;
        if cc > T::zero() || !(aa > T::zero()) {
            return None;
        }
        let root = (bb * bb - aa * cc).max(T::zero()).sqrt();
        let s = if bb > T::zero() {
            -cc / (bb + root)
        } else {
            (-bb + root) / aa
        };
        if !(s <= T::one()) {
            return None;
        }
        let p = lerp(a, b, s);
        Some((s, self.normal(&p)))
    }
}

impl<T: Real> CastShape<T> for Sphere<T> {
    type Cast<U: Real> = Sphere<U>;

    fn cast<U: Real>(&self) -> Result<Sphere<U>, MotesError> {
        Sphere::new(&cast_all(self.center()), cast(self.radius), self.inside)
    }
}

/// A sphere with Witkin's response: see [`Response`](super::Response) and [`Sphere`].
pub type SphereCollider<T> = ShapeCollider<Sphere<T>, T>;

impl<T: Real> Declared for SphereCollider<T> {
    const SPEC: Spec = Spec {
        name: "Sphere",
        scene_type: "sphere",
        category: Category::Collider,
        in_scenes: true,
        doc: "A sphere (a circle in 2-D) of a centre and a radius; particles stay outside it, or inside it with inside = true. The plane's responses; continuous detection by default (the segment of each step against the ball grown by the particle's radius: ray-sphere).",
        params: shared_params![
            "continuous";
            Param::new("center", ParamKind::Vector, "m", "the centre"),
            Param::new("radius", ParamKind::Number, "m", "the radius (> 0)").min(0.0),
            Param::new(
                "inside",
                ParamKind::Flag,
                "",
                "keep the particles inside the sphere (a container) instead of outside",
            )
            .default(ParamDefault::Flag(false)),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let center = p.numbers::<T>("center").unwrap_or_default();
        let sphere = Sphere::new(&center, p.number("radius"), p.flag("inside"))?;
        Self::from_shared_params(sphere, p)
    }
}

// ---------------------------------------------------------------------------
// Box

/// The box of `center` C, half sides `half_extents` h along its own axes,
/// turned by the unit quaternion `rotation` (w, x, y, z): its axes are the
/// columns of the quaternion's rotation matrix. In 2-D it is a rectangle,
/// and the rotation must be about z (x = y = 0). Signed distance: in the
/// box's frame `q = |p| − h` per axis, `|max(q, 0)| + min(max_i q_i, 0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox<T> {
    dim: usize,
    center: [T; 3],
    half: [T; 3],
    /// The rotation as given, normalised (w, x, y, z).
    rotation: [T; 4],
    /// The box's axes in the world frame (unit, orthogonal): `axes[i]` is
    /// the rotation's column i.
    axes: [[T; 3]; 3],
}

impl<T: Real> OrientedBox<T> {
    /// How far from 1 the length of a rotation quaternion may be (a
    /// quaternion written with 7 digits is unit to this).
    pub const UNIT_TOLERANCE: f64 = 1e-6;

    /// The box of `center` (m), `half_extents` (m, each > 0) and `rotation`
    /// (a unit quaternion (w, x, y, z); `None`: axis-aligned).
    pub fn new(
        center: &[T],
        half_extents: &[T],
        rotation: Option<&[T]>,
    ) -> Result<Self, MotesError> {
        check_vector("Box center", center)?;
        check_vector("Box half_extents", half_extents)?;
        let dim = center.len();
        if half_extents.len() != dim {
            return Err(MotesError::Shape {
                what: "Box half_extents".into(),
                expected: format!("({dim},) like the center"),
                got: format!("({},)", half_extents.len()),
            });
        }
        if let Some(h) = half_extents.iter().find(|h| !(**h > T::zero())) {
            return Err(MotesError::parameter(
                "Box half_extents",
                "must all be > 0 (a box has volume)",
                format!("{h:?} in {half_extents:?}"),
            ));
        }
        let q = match rotation {
            None => [T::one(), T::zero(), T::zero(), T::zero()],
            Some(q) => {
                if q.len() != 4 {
                    return Err(MotesError::Shape {
                        what: "Box rotation".into(),
                        expected: "(4,): a quaternion (w, x, y, z)".into(),
                        got: format!("({},)", q.len()),
                    });
                }
                let len = q.iter().fold(T::zero(), |s, &c| s + c * c).sqrt();
                if !(len.is_finite() && (len - T::one()).abs() <= T::lit(Self::UNIT_TOLERANCE)) {
                    return Err(MotesError::parameter(
                        "Box rotation",
                        format!(
                            "must be a unit quaternion (w, x, y, z), length 1 within {}",
                            Self::UNIT_TOLERANCE
                        ),
                        format!("{q:?} of length {len}"),
                    ));
                }
                if dim == 2 && (q[1] != T::zero() || q[2] != T::zero()) {
                    return Err(MotesError::parameter(
                        "Box rotation",
                        "must turn about z in 2-D (x = y = 0)",
                        format!("{q:?}"),
                    ));
                }
                [q[0] / len, q[1] / len, q[2] / len, q[3] / len]
            }
        };
        let [w, x, y, z] = q;
        let two = T::lit(2.0);
        let one = T::one();
        // the columns of the rotation matrix of q
        let axes = [
            [
                one - two * (y * y + z * z),
                two * (x * y + w * z),
                two * (x * z - w * y),
            ],
            [
                two * (x * y - w * z),
                one - two * (x * x + z * z),
                two * (y * z + w * x),
            ],
            [
                two * (x * z + w * y),
                two * (y * z - w * x),
                one - two * (x * x + y * y),
            ],
        ];
        Ok(Self {
            dim,
            center: row3(center),
            half: row3(half_extents),
            rotation: q,
            axes,
        })
    }
    /// The centre (m).
    pub fn center(&self) -> &[T] {
        &self.center[..self.dim]
    }
    /// Half the sides (m), along the box's axes.
    pub fn half_extents(&self) -> &[T] {
        &self.half[..self.dim]
    }
    /// The rotation, a unit quaternion (w, x, y, z).
    pub fn rotation(&self) -> &[T; 4] {
        &self.rotation
    }

    /// `x` in the box's frame: its components along the box's axes.
    #[inline(always)]
    fn local<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        std::array::from_fn(|i| {
            let mut s = T::zero();
            for c in 0..D {
                s += self.axes[i][c] * x[c];
            }
            s
        })
    }

    /// A vector of the box's frame in the world frame.
    #[inline(always)]
    fn world<const D: usize>(&self, n: &[T; D]) -> [T; D] {
        std::array::from_fn(|c| {
            let mut s = T::zero();
            for i in 0..D {
                s += self.axes[i][c] * n[i];
            }
            s
        })
    }
}

impl<T: Real> Shape<T> for OrientedBox<T> {
    const NAME: &'static str = "Box";

    fn dim(&self) -> usize {
        self.dim
    }

    fn bounds(&self) -> Option<([T; 3], [T; 3])> {
        // along each world axis, the half sides' reach through the axes
        let mut lo = self.center;
        let mut hi = self.center;
        for c in 0..self.dim {
            let mut e = T::zero();
            for i in 0..self.dim {
                e += self.axes[i][c].abs() * self.half[i];
            }
            lo[c] -= e;
            hi[c] += e;
        }
        Some((lo, hi))
    }

    fn reference_point(&self) -> [T; 3] {
        self.center
    }

    #[inline(always)]
    fn signed_distance<const D: usize>(&self, x: &[T; D]) -> T {
        let p = self.local(&sub(x, &self.center));
        let mut out = T::zero();
        let mut most = T::neg_infinity();
        for i in 0..D {
            let q = p[i].abs() - self.half[i];
            let o = q.max(T::zero());
            out += o * o;
            most = most.max(q);
        }
        out.sqrt() + most.min(T::zero())
    }

    #[inline(always)]
    fn normal<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        let p = self.local(&sub(x, &self.center));
        let sign = |v: T| if v < T::zero() { -T::one() } else { T::one() };
        let q: [T; D] = std::array::from_fn(|i| p[i].abs() - self.half[i]);
        let mut j = 0;
        for i in 1..D {
            if q[i] > q[j] {
                j = i;
            }
        }
        let n: [T; D] = if q[j] > T::zero() {
            // outside: towards the nearest point of the box
            let o: [T; D] = std::array::from_fn(|i| q[i].max(T::zero()) * sign(p[i]));
            unit_or(&o, up())
        } else {
            // inside: out through the nearest face
            std::array::from_fn(|i| if i == j { sign(p[i]) } else { T::zero() })
        };
        self.world(&n)
    }

    /// The slab test in the box's frame, the box grown by `r` on every face
    /// (at edges and corners the grown box is square where the exact one,
    /// a rounded box, is round: a particle with a radius meets an edge up to
    /// `r (√2 − 1)` early).
    #[inline(always)]
    fn sweep<const D: usize>(&self, a: &[T; D], b: &[T; D], r: T) -> Option<(T, [T; D])> {
        let pa = self.local(&sub(a, &self.center));
        let u = self.local(&std::array::from_fn::<T, D, _>(|c| b[c] - a[c]));
        let mut enter = T::neg_infinity();
        let mut exit = T::infinity();
        let mut axis = 0;
        let mut side = T::one();
        let mut inside = true;
        for i in 0..D {
            let h = self.half[i] + r;
            inside &= pa[i].abs() < h;
            if u[i] == T::zero() {
                if !(pa[i].abs() < h) {
                    return None;
                }
                continue;
            }
            let t1 = (-h - pa[i]) / u[i];
            let t2 = (h - pa[i]) / u[i];
            let (near, far, s) = if u[i] > T::zero() {
                (t1, t2, -T::one())
            } else {
                (t2, t1, T::one())
            };
            if near > enter {
                enter = near;
                axis = i;
                side = s;
            }
            exit = exit.min(far);
        }
        if inside || !(enter <= exit && enter >= T::zero() && enter <= T::one()) {
            return None;
        }
        let n: [T; D] = std::array::from_fn(|i| if i == axis { side } else { T::zero() });
        Some((enter, self.world(&n)))
    }
}

impl<T: Real> CastShape<T> for OrientedBox<T> {
    type Cast<U: Real> = OrientedBox<U>;

    fn cast<U: Real>(&self) -> Result<OrientedBox<U>, MotesError> {
        OrientedBox::new(
            &cast_all(self.center()),
            &cast_all(self.half_extents()),
            Some(&cast_all(&self.rotation)),
        )
    }
}

/// A box with Witkin's response: see [`Response`](super::Response) and [`OrientedBox`].
pub type BoxCollider<T> = ShapeCollider<OrientedBox<T>, T>;

impl<T: Real> Declared for BoxCollider<T> {
    const SPEC: Spec = Spec {
        name: "Box",
        scene_type: "box",
        category: Category::Collider,
        in_scenes: true,
        doc: "A box (a rectangle in 2-D) of a centre and half sides along its own axes, turned by a unit quaternion (w, x, y, z); particles stay outside it. The plane's responses; continuous detection by default (the slab test in the box's frame, the box grown by the particle's radius).",
        params: shared_params![
            "continuous";
            Param::new("center", ParamKind::Vector, "m", "the centre"),
            Param::new(
                "half_extents",
                ParamKind::Vector,
                "m",
                "half the sides, along the box's axes (each > 0)",
            ),
            Param::new(
                "rotation",
                ParamKind::Quaternion,
                "",
                "the box's orientation: a unit quaternion (w, x, y, z), rotating the box's axes from the world's; in 2-D about z only",
            )
            .default(ParamDefault::Derived("(1, 0, 0, 0): axis-aligned")),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let center = p.numbers::<T>("center").unwrap_or_default();
        let half = p.numbers::<T>("half_extents").unwrap_or_default();
        let rotation = p.numbers::<T>("rotation");
        let shape = OrientedBox::new(&center, &half, rotation.as_deref())?;
        Self::from_shared_params(shape, p)
    }
}

// ---------------------------------------------------------------------------
// Capsule

/// The points within `radius` R of the segment from `a` to `b` (a stadium
/// in 2-D). Signed distance `|x − p(x)| − R`, `p(x)` the point of the
/// segment nearest `x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule<T> {
    dim: usize,
    a: [T; 3],
    b: [T; 3],
    radius: T,
    /// `b − a` and its squared length.
    ab: [T; 3],
    ab2: T,
}

impl<T: Real> Capsule<T> {
    /// The capsule around the segment from `a` to `b` (m, apart) of
    /// `radius` (m, > 0).
    pub fn new(a: &[T], b: &[T], radius: T) -> Result<Self, MotesError> {
        check_ends("Capsule", a, b)?;
        check_radius("Capsule radius", radius)?;
        let ab: [T; 3] = std::array::from_fn(|c| b.get(c).map_or(T::zero(), |&bc| bc - a[c]));
        Ok(Self {
            dim: a.len(),
            a: row3(a),
            b: row3(b),
            radius,
            ab,
            ab2: ab.iter().fold(T::zero(), |s, &c| s + c * c),
        })
    }
    /// The segment's first end (m).
    pub fn a(&self) -> &[T] {
        &self.a[..self.dim]
    }
    /// The segment's second end (m).
    pub fn b(&self) -> &[T] {
        &self.b[..self.dim]
    }
    /// The radius (m).
    pub fn radius(&self) -> T {
        self.radius
    }

    /// `x` less the point of the segment nearest it.
    #[inline(always)]
    fn offset<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        let m = sub(x, &self.a);
        let ab: [T; D] = std::array::from_fn(|c| self.ab[c]);
        let t = (dot(&m, &ab) / self.ab2).max(T::zero()).min(T::one());
        std::array::from_fn(|c| m[c] - t * ab[c])
    }
}

impl<T: Real> Shape<T> for Capsule<T> {
    const NAME: &'static str = "Capsule";

    fn dim(&self) -> usize {
        self.dim
    }

    fn bounds(&self) -> Option<([T; 3], [T; 3])> {
        Some(grown(&self.a, &self.b, self.radius, self.dim))
    }

    fn reference_point(&self) -> [T; 3] {
        let half = T::lit(0.5);
        std::array::from_fn(|c| half * (self.a[c] + self.b[c]))
    }

    #[inline(always)]
    fn signed_distance<const D: usize>(&self, x: &[T; D]) -> T {
        let o = self.offset(x);
        dot(&o, &o).sqrt() - self.radius
    }

    #[inline(always)]
    fn normal<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        let ab: [T; D] = std::array::from_fn(|c| self.ab[c] / self.ab2.sqrt());
        unit_or(&self.offset(x), perpendicular(&ab))
    }

    /// The first entry into any of the capsule's three convex pieces (the
    /// balls at its ends and the cylinder between them), grown by `r`: their
    /// union's first entry, from a start outside all of them.
    #[inline(always)]
    fn sweep<const D: usize>(&self, a: &[T; D], b: &[T; D], r: T) -> Option<(T, [T; D])> {
        let big = self.radius + r;
        let o = self.offset(a);
        if dot(&o, &o) < big * big {
            return None;
        }
        let u: [T; D] = std::array::from_fn(|c| b[c] - a[c]);
        let mut best = ball_entry(a, &u, &self.a, big);
        if let Some(s) = ball_entry(a, &u, &self.b, big) {
            best = Some(best.map_or(s, |t| t.min(s)));
        }
        // the body: |(m + s u) × ab|² = R² |ab|², for 0 < (m + s u)·ab < |ab|²
        let ab: [T; D] = std::array::from_fn(|c| self.ab[c]);
        let m = sub(a, &self.a);
        let (baba, bard, baoa) = (self.ab2, dot(&ab, &u), dot(&ab, &m));
        let qa = baba * dot(&u, &u) - bard * bard;
        let qb = baba * dot(&u, &m) - baoa * bard;
        let qc = baba * dot(&m, &m) - baoa * baoa - big * big * baba;
        if qa > T::zero() && qc >= T::zero() && qb < T::zero() {
            let disc = qb * qb - qa * qc;
            if disc >= T::zero() {
                let s = qc / (-qb + disc.sqrt());
                let y = baoa + s * bard;
                if s <= T::one() && y > T::zero() && y < baba {
                    best = Some(best.map_or(s, |t| t.min(s)));
                }
            }
        }
        let s = best?;
        let p = lerp(a, b, s);
        Some((s, self.normal(&p)))
    }
}

impl<T: Real> CastShape<T> for Capsule<T> {
    type Cast<U: Real> = Capsule<U>;

    fn cast<U: Real>(&self) -> Result<Capsule<U>, MotesError> {
        Capsule::new(&cast_all(self.a()), &cast_all(self.b()), cast(self.radius))
    }
}

/// A capsule with Witkin's response: see [`Response`](super::Response) and [`Capsule`].
pub type CapsuleCollider<T> = ShapeCollider<Capsule<T>, T>;

impl<T: Real> Declared for CapsuleCollider<T> {
    const SPEC: Spec = Spec {
        name: "Capsule",
        scene_type: "capsule",
        category: Category::Collider,
        in_scenes: true,
        doc: "A capsule (a stadium in 2-D): the points within a radius of the segment from a to b; particles stay outside it. The plane's responses; continuous detection by default (the segment of each step against the capsule grown by the particle's radius: two ray-sphere tests and a ray-cylinder one).",
        params: shared_params![
            "continuous";
            Param::new("a", ParamKind::Vector, "m", "one end of the axis"),
            Param::new("b", ParamKind::Vector, "m", "the other end of the axis (not a)"),
            Param::new("radius", ParamKind::Number, "m", "the radius (> 0)").min(0.0),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let a = p.numbers::<T>("a").unwrap_or_default();
        let b = p.numbers::<T>("b").unwrap_or_default();
        Self::from_shared_params(Capsule::new(&a, &b, p.number("radius"))?, p)
    }
}

// ---------------------------------------------------------------------------
// Cylinder

/// The capped cylinder of axis from `a` to `b` and `radius` R (in 2-D, the
/// rectangle of length |b − a| and width 2R along the axis). In the frame
/// of its axis, `y` along it from the middle and `ρ` the distance from it:
/// `q = (ρ − R, |y| − L/2)`, signed distance `|max(q, 0)| + min(max(q), 0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder<T> {
    dim: usize,
    a: [T; 3],
    b: [T; 3],
    radius: T,
    /// The middle of the axis, its unit direction and half its length (m).
    mid: [T; 3],
    axis: [T; 3],
    half: T,
}

impl<T: Real> Cylinder<T> {
    /// The cylinder of axis from `a` to `b` (m, apart) and `radius` (m, > 0).
    pub fn new(a: &[T], b: &[T], radius: T) -> Result<Self, MotesError> {
        check_ends("Cylinder", a, b)?;
        check_radius("Cylinder radius", radius)?;
        let (a3, b3) = (row3(a), row3(b));
        let ab: [T; 3] = std::array::from_fn(|c| b3[c] - a3[c]);
        let len = ab.iter().fold(T::zero(), |s, &c| s + c * c).sqrt();
        let half = T::lit(0.5);
        Ok(Self {
            dim: a.len(),
            a: a3,
            b: b3,
            radius,
            mid: std::array::from_fn(|c| half * (a3[c] + b3[c])),
            axis: ab.map(|c| c / len),
            half: half * len,
        })
    }
    /// The axis's first end (m).
    pub fn a(&self) -> &[T] {
        &self.a[..self.dim]
    }
    /// The axis's second end (m).
    pub fn b(&self) -> &[T] {
        &self.b[..self.dim]
    }
    /// The radius (m).
    pub fn radius(&self) -> T {
        self.radius
    }

    /// `x` in the axis's frame: the coordinate along the axis from the
    /// middle, and the part across it.
    #[inline(always)]
    fn split<const D: usize>(&self, x: &[T; D]) -> (T, [T; D]) {
        let m = sub(x, &self.mid);
        let u: [T; D] = std::array::from_fn(|c| self.axis[c]);
        let y = dot(&m, &u);
        (y, std::array::from_fn(|c| m[c] - y * u[c]))
    }
}

impl<T: Real> Shape<T> for Cylinder<T> {
    const NAME: &'static str = "Cylinder";

    fn dim(&self) -> usize {
        self.dim
    }

    fn bounds(&self) -> Option<([T; 3], [T; 3])> {
        // the caps' discs reach at most `radius` past their centres
        Some(grown(&self.a, &self.b, self.radius, self.dim))
    }

    fn reference_point(&self) -> [T; 3] {
        self.mid
    }

    #[inline(always)]
    fn signed_distance<const D: usize>(&self, x: &[T; D]) -> T {
        let (y, rho) = self.split(x);
        let q0 = dot(&rho, &rho).sqrt() - self.radius;
        let q1 = y.abs() - self.half;
        let (o0, o1) = (q0.max(T::zero()), q1.max(T::zero()));
        (o0 * o0 + o1 * o1).sqrt() + q0.max(q1).min(T::zero())
    }

    #[inline(always)]
    fn normal<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        let (y, rho) = self.split(x);
        let u: [T; D] = std::array::from_fn(|c| self.axis[c]);
        let radial = unit_or(&rho, perpendicular(&u));
        let q0 = dot(&rho, &rho).sqrt() - self.radius;
        let q1 = y.abs() - self.half;
        let sy = if y < T::zero() { -T::one() } else { T::one() };
        if q0 > T::zero() || q1 > T::zero() {
            let (o0, o1) = (q0.max(T::zero()), q1.max(T::zero()));
            let n: [T; D] = std::array::from_fn(|c| o0 * radial[c] + o1 * sy * u[c]);
            unit_or(&n, radial)
        } else if q0 > q1 {
            radial
        } else {
            u.map(|c| sy * c)
        }
    }

    /// The entry into the infinite cylinder of radius R + r intersected
    /// with the slab |y| ≤ L/2 + r: the later of the two entries, if before
    /// both exits (at the rims the grown cylinder is square where the exact
    /// one is round, as for a box).
    #[inline(always)]
    fn sweep<const D: usize>(&self, a: &[T; D], b: &[T; D], r: T) -> Option<(T, [T; D])> {
        let big = self.radius + r;
        let h = self.half + r;
        let u: [T; D] = std::array::from_fn(|c| self.axis[c]);
        let w: [T; D] = std::array::from_fn(|c| b[c] - a[c]);
        let (y0, rho0) = self.split(a);
        let yd = dot(&w, &u);
        let rhod: [T; D] = std::array::from_fn(|c| w[c] - yd * u[c]);
        let cc = dot(&rho0, &rho0) - big * big;
        if cc < T::zero() && y0.abs() < h {
            return None;
        }
        // across the axis
        let aa = dot(&rhod, &rhod);
        let (r1, r2) = if aa > T::zero() {
            roots(aa, dot(&rho0, &rhod), cc)?
        } else if cc < T::zero() {
            (T::neg_infinity(), T::infinity())
        } else {
            return None;
        };
        // along the axis
        let (n1, n2) = if yd != T::zero() {
            let t1 = (-h - y0) / yd;
            let t2 = (h - y0) / yd;
            if t1 <= t2 { (t1, t2) } else { (t2, t1) }
        } else if y0.abs() < h {
            (T::neg_infinity(), T::infinity())
        } else {
            return None;
        };
        let enter = r1.max(n1);
        let exit = r2.min(n2);
        if !(enter <= exit && enter >= T::zero() && enter <= T::one()) {
            return None;
        }
        let n = if n1 >= r1 {
            // through a cap
            let sy = if yd > T::zero() { -T::one() } else { T::one() };
            u.map(|c| sy * c)
        } else {
            let (_, rho) = self.split(&lerp(a, b, enter));
            unit_or(&rho, perpendicular(&u))
        };
        Some((enter, n))
    }
}

impl<T: Real> CastShape<T> for Cylinder<T> {
    type Cast<U: Real> = Cylinder<U>;

    fn cast<U: Real>(&self) -> Result<Cylinder<U>, MotesError> {
        Cylinder::new(&cast_all(self.a()), &cast_all(self.b()), cast(self.radius))
    }
}

/// A capped cylinder with Witkin's response: see [`Response`](super::Response) and
/// [`Cylinder`].
pub type CylinderCollider<T> = ShapeCollider<Cylinder<T>, T>;

impl<T: Real> Declared for CylinderCollider<T> {
    const SPEC: Spec = Spec {
        name: "Cylinder",
        scene_type: "cylinder",
        category: Category::Collider,
        in_scenes: true,
        doc: "A capped cylinder of axis from a to b and a radius (in 2-D, the rectangle of length |b - a| and width 2 radius along the axis); particles stay outside it. The plane's responses; continuous detection by default (ray-cylinder and the slab of the caps, grown by the particle's radius).",
        params: shared_params![
            "continuous";
            Param::new("a", ParamKind::Vector, "m", "the centre of one cap"),
            Param::new("b", ParamKind::Vector, "m", "the centre of the other cap (not a)"),
            Param::new("radius", ParamKind::Number, "m", "the radius (> 0)").min(0.0),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let a = p.numbers::<T>("a").unwrap_or_default();
        let b = p.numbers::<T>("b").unwrap_or_default();
        Self::from_shared_params(Cylinder::new(&a, &b, p.number("radius"))?, p)
    }
}

/// The box from `a` and `b` (m) grown by `r` (m) on the first `dim`
/// axes (the others 0): a bound of the points within `r` of the segment.
fn grown<T: Real>(a: &[T; 3], b: &[T; 3], r: T, dim: usize) -> ([T; 3], [T; 3]) {
    let mut lo = [T::zero(); 3];
    let mut hi = [T::zero(); 3];
    for c in 0..dim {
        lo[c] = a[c].min(b[c]) - r;
        hi[c] = a[c].max(b[c]) + r;
    }
    (lo, hi)
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A fixed-seed generator of numbers in [0, 1) (the mesh's tests use it too).
    pub(in crate::collide) fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The first crossing of the signed distance (less `r`) below zero
    /// along the segment, by dense sampling and bisection: a reference that
    /// knows nothing of the closed forms. `None` when the segment stays
    /// outside (or starts inside).
    fn reference<S: Shape<f64>>(shape: &S, a: &[f64; 3], b: &[f64; 3], r: f64) -> Option<f64> {
        let d = |s: f64| shape.signed_distance(&lerp(a, b, s)) - r;
        if d(0.0) < 0.0 {
            return None;
        }
        const K: usize = 1000;
        let mut lo = 0.0;
        for i in 1..=K {
            let s = i as f64 / K as f64;
            if d(s) < 0.0 {
                let mut hi = s;
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if d(mid) < 0.0 { hi = mid } else { lo = mid }
                }
                return Some(hi);
            }
            lo = s;
        }
        None
    }

    /// The sweep of `shape` against the reference on random segments; the
    /// normal returned is the shape's outward normal at the impact.
    fn check_sweeps<S: Shape<f64>>(name: &str, shape: &S, r: f64, exact_corners: bool) {
        let mut rnd = lcg(7 + name.len() as u64);
        let (mut met, mut agreed) = (0, 0);
        for _ in 0..1500 {
            let a = [4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0];
            let b = [4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0];
            let want = reference(shape, &a, &b, r);
            let got = shape.sweep(&a, &b, r);
            match (want, got) {
                (Some(s0), Some((s, n))) => {
                    met += 1;
                    if (s - s0).abs() < 1e-9 {
                        agreed += 1;
                        let p = lerp(&a, &b, s);
                        let n0 = shape.normal(&p);
                        let along = dot(&n, &n0);
                        assert!(
                            along > 1.0 - 1e-6 || !exact_corners,
                            "{name}: normal {n:?} vs {n0:?}"
                        );
                    } else {
                        assert!(
                            !exact_corners,
                            "{name}: {a:?} → {b:?}: sweep {s}, reference {s0}"
                        );
                        // a grown box meets its square corners early
                        assert!(s < s0, "{name}: late: sweep {s}, reference {s0}");
                    }
                }
                (Some(s0), None) => {
                    // only a graze the sampling caught
                    let depth = (0..=100)
                        .map(|i| shape.signed_distance(&lerp(&a, &b, i as f64 / 100.0)) - r)
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        depth > -1e-6,
                        "{name}: missed {a:?} → {b:?} (at {s0}, depth {depth})"
                    );
                }
                (None, Some((s, _))) => {
                    // a corner of the grown box (radius > 0), or a start on the surface
                    let p = lerp(&a, &b, s);
                    let d = shape.signed_distance(&p) - r;
                    assert!(
                        !exact_corners || d.abs() < 1e-9,
                        "{name}: phantom hit at {s} (d = {d})"
                    );
                }
                (None, None) => {}
            }
        }
        assert!(met > 150, "{name}: only {met} segments met the shape");
        assert!(
            exact_corners || agreed * 2 > met,
            "{name}: {agreed} of {met}"
        );
    }

    #[test]
    fn sweeps_find_the_first_impact_of_a_dense_reference() {
        let sphere = Sphere::new(&[0.1, -0.2, 0.3], 0.9, false).unwrap();
        check_sweeps("sphere", &sphere, 0.0, true);
        check_sweeps("sphere grown", &sphere, 0.1, true);
        let q = [0.8, 0.2, -0.4, 0.4];
        let n = q.iter().map(|c: &f64| c * c).sum::<f64>().sqrt();
        let q = q.map(|c| c / n);
        let cuboid = OrientedBox::new(&[0.2, 0.0, -0.1], &[0.7, 0.4, 0.9], Some(&q)).unwrap();
        check_sweeps("box", &cuboid, 0.0, true);
        check_sweeps("box grown", &cuboid, 0.05, false);
        let capsule = Capsule::new(&[-0.8, -0.3, 0.2], &[0.6, 0.5, -0.4], 0.35).unwrap();
        check_sweeps("capsule", &capsule, 0.0, true);
        check_sweeps("capsule grown", &capsule, 0.1, true);
        let cylinder = Cylinder::new(&[-0.5, -0.6, 0.1], &[0.4, 0.7, -0.2], 0.5).unwrap();
        check_sweeps("cylinder", &cylinder, 0.0, true);
        check_sweeps("cylinder grown", &cylinder, 0.05, false);
    }

    #[test]
    fn an_inside_sphere_is_left_where_the_segment_reaches_its_wall() {
        let s = Sphere::<f64>::new(&[0.0; 3], 1.0, true).unwrap();
        // from the centre along +x by 3: the wall at s = 1/3
        let (t, n) = s.sweep(&[0.0; 3], &[3.0, 0.0, 0.0], 0.0).unwrap();
        assert!((t - 1.0 / 3.0).abs() < 1e-15);
        assert_eq!(n, [-1.0, 0.0, 0.0]);
        // a particle of radius 0.5 meets it at x = 0.5
        let (t, _) = s.sweep(&[0.0; 3], &[3.0, 0.0, 0.0], 0.5).unwrap();
        assert!((t - 1.0 / 6.0).abs() < 1e-15);
        assert!(s.sweep(&[0.0; 3], &[0.5, 0.0, 0.0], 0.0).is_none());
    }

    #[test]
    fn signed_distances_are_the_closed_forms() {
        let b = OrientedBox::<f64>::new(&[0.0; 3], &[1.0, 2.0, 3.0], None).unwrap();
        assert_eq!(b.signed_distance(&[0.0, 0.0, 0.0]), -1.0);
        assert_eq!(b.signed_distance(&[4.0, 0.0, 0.0]), 3.0);
        assert!((b.signed_distance(&[4.0, 6.0, 0.0]) - 5.0).abs() < 1e-15);
        assert_eq!(b.normal(&[0.5, 1.9, 0.0]), [0.0, 1.0, 0.0]);
        let c = Cylinder::<f64>::new(&[0.0, -1.0, 0.0], &[0.0, 1.0, 0.0], 0.5).unwrap();
        assert_eq!(c.signed_distance(&[0.0, 3.0, 0.0]), 2.0);
        assert_eq!(c.signed_distance(&[2.5, 0.0, 0.0]), 2.0);
        assert!((c.signed_distance(&[3.5, 5.0, 0.0]) - 5.0).abs() < 1e-15);
        let k = Capsule::<f64>::new(&[0.0, -1.0, 0.0], &[0.0, 1.0, 0.0], 0.5).unwrap();
        assert_eq!(k.signed_distance(&[0.0, 3.0, 0.0]), 1.5);
        assert_eq!(k.signed_distance(&[2.5, 0.5, 0.0]), 2.0);
    }

    #[test]
    fn points_outside_a_shapes_bounds_grown_by_g_are_farther_than_g() {
        // the broad phase's promise: what it leaves out cannot be near
        let mut rnd = lcg(7);
        let q = [0.9238795325112867, 0.1, 0.3826834323650898, 0.2];
        let n = (q.iter().map(|c| c * c).sum::<f64>()).sqrt();
        let q = q.map(|c| c / n);
        let sphere = Sphere::<f64>::new(&[0.3, -0.2, 0.5], 0.7, false).unwrap();
        let cuboid =
            OrientedBox::<f64>::new(&[0.1, 0.4, -0.3], &[0.5, 0.2, 0.9], Some(&q)).unwrap();
        let capsule = Capsule::<f64>::new(&[-0.5, 0.0, 0.2], &[0.6, 0.8, -0.4], 0.3).unwrap();
        let cylinder = Cylinder::<f64>::new(&[-0.5, 0.0, 0.2], &[0.6, 0.8, -0.4], 0.3).unwrap();
        fn check<S: Shape<f64>>(shape: &S, rnd: &mut impl FnMut() -> f64) {
            let (lo, hi) = shape.bounds().expect("a solid has bounds");
            let mut outside = 0;
            for _ in 0..20_000 {
                let g = 0.2 * rnd();
                let x: [f64; 3] = std::array::from_fn(|_| 6.0 * rnd() - 3.0);
                let out = (0..3).any(|c| x[c] < lo[c] - g || x[c] > hi[c] + g);
                if out {
                    outside += 1;
                    assert!(
                        shape.signed_distance(&x) > g,
                        "{x:?} within {g} of {}",
                        S::NAME
                    );
                }
                // and no point of the solid is outside the box
                if shape.signed_distance(&x) < 0.0 {
                    assert!((0..3).all(|c| x[c] >= lo[c] && x[c] <= hi[c]), "{x:?}");
                }
            }
            assert!(outside > 1000);
        }
        check(&sphere, &mut rnd);
        check(&cuboid, &mut rnd);
        check(&capsule, &mut rnd);
        check(&cylinder, &mut rnd);
        // a sphere that keeps particles in is near everything outside it
        assert!(
            Sphere::<f64>::new(&[0.0; 3], 1.0, true)
                .unwrap()
                .bounds()
                .is_none()
        );
    }
}
