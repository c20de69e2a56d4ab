//! Where particles are born, how fast they leave, and the values they are
//! born with: sources, distributions and launches, sampled from a
//! particle's [`Draws`].
//!
//! Everything here is `f64` and of run-time dimension (`dim` = 2 or 3);
//! the emitter converts to the system's float type. Each sample takes a
//! fixed number of draws for a given source or launch (a redrawn
//! non-positive value apart), so the draws of a particle do not depend on
//! the others'.

use std::f64::consts::{PI, TAU};

use crate::MotesError;
use crate::emit::rng::Draws;

/// Where particles are born.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// At one point.
    Point {
        /// The point (m).
        at: [f64; 3],
        /// 2 or 3.
        dim: usize,
    },
    /// In a ball (3-D) or disk (2-D), or on its surface (sphere, circle),
    /// uniformly.
    Sphere {
        /// The centre (m).
        center: [f64; 3],
        /// The radius (m), ≥ 0.
        radius: f64,
        /// On the surface (`true`) or in the volume.
        surface: bool,
        /// 2 or 3.
        dim: usize,
    },
    /// In an axis-aligned box (a rectangle in 2-D), uniformly.
    Box {
        /// The centre (m).
        center: [f64; 3],
        /// Half the side lengths (m), each ≥ 0.
        half_extents: [f64; 3],
        /// 2 or 3.
        dim: usize,
    },
    /// In a flat disc across a normal, uniformly; in 2-D a segment across
    /// the normal, of half-length `radius`.
    Disc {
        /// The centre (m).
        center: [f64; 3],
        /// The unit normal.
        normal: [f64; 3],
        /// Two unit vectors spanning the disc (2-D: the first only).
        span: [[f64; 3]; 2],
        /// The radius (m), ≥ 0.
        radius: f64,
        /// 2 or 3.
        dim: usize,
    },
    /// On a line segment, uniformly.
    Segment {
        /// One end (m).
        a: [f64; 3],
        /// The other end (m).
        b: [f64; 3],
        /// 2 or 3.
        dim: usize,
    },
    /// At one of a set of points, each equally likely.
    Points {
        /// The points (m), `(k, dim)` row by row.
        x: Vec<f64>,
        /// 2 or 3.
        dim: usize,
    },
    /// On the triangles of a 3-D mesh, uniformly by area.
    Triangles {
        /// The corners of each triangle (m), 9 numbers per triangle.
        corners: Vec<[f64; 9]>,
        /// Each triangle's unit normal by its winding (`(b − a) × (c − a)`);
        /// zero for a triangle of no area, which is never chosen.
        normals: Vec<[f64; 3]>,
        /// `cumulative[i]`: the area (m²) of triangles `0..=i`.
        cumulative: Vec<f64>,
    },
}

/// Checks a position or direction: 2 or 3 finite components, copied into
/// a 3-array (a zero third component in 2-D).
fn vector(what: &str, a: &[f64]) -> Result<[f64; 3], MotesError> {
    crate::math::check_vector(what, a)?;
    let mut v = [0.0; 3];
    v[..a.len()].copy_from_slice(a);
    Ok(v)
}

/// Checks that `a` has the dimension `dim` of the first vector given.
fn same_dim(what: &str, a: &[f64], dim: usize) -> Result<[f64; 3], MotesError> {
    let v = vector(what, a)?;
    crate::math::check_dim(what, a.len(), dim)?;
    Ok(v)
}

/// Checks a length (m): finite and ≥ 0.
fn length(what: &str, r: f64) -> Result<f64, MotesError> {
    if !(r >= 0.0 && r.is_finite()) {
        return Err(MotesError::parameter(what, "must be finite and >= 0", r));
    }
    Ok(r)
}

/// Checks that a shape of extent `reach` (m, per axis) about `center`
/// stays within the finite numbers, so no birth can overflow.
fn within(what: &str, center: &[f64], reach: &[f64]) -> Result<(), MotesError> {
    for (c, r) in center.iter().zip(reach) {
        if !((c + r).is_finite() && (c - r).is_finite()) {
            return Err(MotesError::parameter(
                what,
                "must stay within the finite numbers (center ± size overflows)",
                format!("center {center:?}, size {r}"),
            ));
        }
    }
    Ok(())
}

/// `a` scaled to unit length; refused when zero.
fn unit(what: &str, a: &[f64]) -> Result<[f64; 3], MotesError> {
    let mut v = vector(what, a)?;
    let n = crate::math::norm(&v);
    // a length that overflows (components near f64::MAX) or vanishes
    if !(n > 0.0 && n.is_finite()) {
        return Err(MotesError::parameter(
            what,
            "must be a nonzero direction of finite length",
            format!("{a:?}"),
        ));
    }
    v.iter_mut().for_each(|c| *c /= n);
    Ok(v)
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Two unit vectors that make a right-handed orthonormal basis with the
/// unit vector `n` (Duff et al. 2017, "Building an orthonormal basis,
/// revisited": continuous except where `n_z` changes sign).
fn basis(n: &[f64; 3]) -> [[f64; 3]; 2] {
    let s = 1f64.copysign(n[2]);
    let a = -1.0 / (s + n[2]);
    let b = n[0] * n[1] * a;
    [
        [1.0 + s * n[0] * n[0] * a, s * b, -s * n[0]],
        [b, s + n[1] * n[1] * a, -n[1]],
    ]
}

/// A direction uniform on the unit sphere (3-D) or circle (2-D), from two
/// (3-D) or one (2-D) uniform draws.
fn direction(draws: &mut Draws, dim: usize) -> [f64; 3] {
    if dim == 2 {
        let phi = TAU * draws.uniform();
        return [phi.cos(), phi.sin(), 0.0];
    }
    // z uniform in [−1, 1] (Archimedes' hat-box theorem), azimuth uniform
    let z = 1.0 - 2.0 * draws.uniform();
    let phi = TAU * draws.uniform();
    let s = (1.0 - z * z).max(0.0).sqrt();
    [s * phi.cos(), s * phi.sin(), z]
}

impl Source {
    /// A point source at `at` (m).
    pub fn point(at: &[f64]) -> Result<Self, MotesError> {
        Ok(Self::Point {
            at: vector("point source position", at)?,
            dim: at.len(),
        })
    }

    /// A ball (disk in 2-D) of `radius` (m) about `center` (m), or with
    /// `surface`, its sphere (circle).
    pub fn sphere(center: &[f64], radius: f64, surface: bool) -> Result<Self, MotesError> {
        let c = vector("sphere source center", center)?;
        let r = length("sphere source radius", radius)?;
        within("sphere source", center, &[r; 3])?;
        Ok(Self::Sphere {
            center: c,
            radius: r,
            surface,
            dim: center.len(),
        })
    }

    /// An axis-aligned box about `center` (m) with half side lengths
    /// `half_extents` (m).
    pub fn cuboid(center: &[f64], half_extents: &[f64]) -> Result<Self, MotesError> {
        let c = vector("box source center", center)?;
        let h = same_dim("box source half_extents", half_extents, center.len())?;
        for (i, &x) in half_extents.iter().enumerate() {
            length(&format!("box source half_extents[{i}]"), x)?;
        }
        within("box source", center, half_extents)?;
        Ok(Self::Box {
            center: c,
            half_extents: h,
            dim: center.len(),
        })
    }

    /// A disc of `radius` (m) about `center` (m) across `normal` (any
    /// length but zero); in 2-D the segment across `normal` of half-length
    /// `radius`.
    pub fn disc(center: &[f64], normal: &[f64], radius: f64) -> Result<Self, MotesError> {
        let dim = center.len();
        let c = vector("disc source center", center)?;
        same_dim("disc source normal", normal, dim)?;
        let n = unit("disc source normal", normal)?;
        let span = if dim == 2 {
            [[-n[1], n[0], 0.0], [0.0; 3]]
        } else {
            basis(&n)
        };
        let r = length("disc source radius", radius)?;
        within("disc source", center, &[r; 3])?;
        Ok(Self::Disc {
            center: c,
            normal: n,
            span,
            radius: r,
            dim,
        })
    }

    /// The segment from `a` to `b` (m).
    pub fn segment(a: &[f64], b: &[f64]) -> Result<Self, MotesError> {
        let (pa, pb) = (
            vector("segment source a", a)?,
            same_dim("segment source b", b, a.len())?,
        );
        if pa.iter().zip(&pb).any(|(a, b)| !(b - a).is_finite()) {
            return Err(MotesError::parameter(
                "segment source",
                "must stay within the finite numbers (b − a overflows)",
                format!("a {a:?}, b {b:?}"),
            ));
        }
        Ok(Self::Segment {
            a: pa,
            b: pb,
            dim: a.len(),
        })
    }

    /// The points `x` (m), `(k, dim)` row by row, `k ≥ 1`: each birth at
    /// one of them, each equally likely.
    pub fn points(x: &[f64], dim: usize) -> Result<Self, MotesError> {
        if !(dim == 2 || dim == 3) {
            return Err(MotesError::InvalidDimension { dim });
        }
        if x.is_empty() || !x.len().is_multiple_of(dim) {
            return Err(MotesError::Shape {
                what: "points source positions".into(),
                expected: format!("(k, {dim}) with k >= 1"),
                got: format!("{} numbers", x.len()),
            });
        }
        crate::math::check_finite("points source positions", x, dim)?;
        let mut v = Vec::new();
        v.try_reserve_exact(x.len())
            .map_err(|_| MotesError::out_of_memory::<f64>("points source", x.len() as u128))?;
        v.extend_from_slice(x);
        Ok(Self::Points { x: v, dim })
    }

    /// The surface of a triangle mesh: `vertices` (m), `(k, 3)` row by row,
    /// and `triangles`, `(m, 3)` indices into them (counter-clockwise seen
    /// from the side the normal points to). Births are uniform over the
    /// area. 3-D only; triangles of zero area are allowed (never chosen),
    /// a mesh of zero area is not.
    pub fn triangles(vertices: &[f64], triangles: &[i64], dim: usize) -> Result<Self, MotesError> {
        if dim != 3 {
            return Err(MotesError::parameter(
                "mesh source",
                "is 3-D only (in 2-D use a segment or points source)",
                format!("dim = {dim}"),
            ));
        }
        if vertices.is_empty() || !vertices.len().is_multiple_of(3) {
            return Err(MotesError::Shape {
                what: "mesh source vertices".into(),
                expected: "(k, 3) with k >= 1".into(),
                got: format!("{} numbers", vertices.len()),
            });
        }
        if triangles.is_empty() || !triangles.len().is_multiple_of(3) {
            return Err(MotesError::Shape {
                what: "mesh source triangles".into(),
                expected: "(m, 3) with m >= 1".into(),
                got: format!("{} numbers", triangles.len()),
            });
        }
        crate::math::check_finite("mesh source vertices", vertices, 3)?;
        let k = vertices.len() / 3;
        if let Some(i) = triangles.iter().position(|&j| !(0..k as i64).contains(&j)) {
            return Err(MotesError::parameter(
                format!("mesh source triangles[{}, {}]", i / 3, i % 3),
                format!("must index one of the {k} vertices (0 to {})", k - 1),
                triangles[i],
            ));
        }
        let m = triangles.len() / 3;
        let oom = |_| MotesError::out_of_memory::<[f64; 13]>("mesh source", m as u128);
        let (mut corners, mut normals, mut cumulative) = (Vec::new(), Vec::new(), Vec::new());
        corners.try_reserve_exact(m).map_err(oom)?;
        normals.try_reserve_exact(m).map_err(oom)?;
        cumulative.try_reserve_exact(m).map_err(oom)?;
        let mut total = 0.0;
        for (i, t) in triangles.chunks_exact(3).enumerate() {
            let p = |j: i64| {
                let j = j as usize * 3;
                [vertices[j], vertices[j + 1], vertices[j + 2]]
            };
            let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
            let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let ac = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = cross(&ab, &ac);
            let twice_area = crate::math::norm(&n);
            if !twice_area.is_finite() {
                return Err(MotesError::parameter(
                    format!("mesh source triangles[{i}]"),
                    "must have a finite area (its corners are too far apart)",
                    format!("{t:?}"),
                ));
            }
            let area = 0.5 * twice_area;
            let normal = if twice_area > 0.0 {
                [n[0] / twice_area, n[1] / twice_area, n[2] / twice_area]
            } else {
                [0.0; 3]
            };
            total += if normal == [0.0; 3] { 0.0 } else { area };
            corners.push([a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]]);
            normals.push(normal);
            cumulative.push(total);
        }
        if !(total > 0.0 && total.is_finite()) {
            return Err(MotesError::parameter(
                "mesh source triangles",
                "must have a finite, nonzero total area",
                total,
            ));
        }
        Ok(Self::Triangles {
            corners,
            normals,
            cumulative,
        })
    }

    /// The dimension of the positions it gives: 2 or 3.
    pub fn dim(&self) -> usize {
        match self {
            Self::Point { dim, .. }
            | Self::Sphere { dim, .. }
            | Self::Box { dim, .. }
            | Self::Disc { dim, .. }
            | Self::Segment { dim, .. }
            | Self::Points { dim, .. } => *dim,
            Self::Triangles { .. } => 3,
        }
    }

    /// A birth position `x` (m) relative to the world origin, and the unit
    /// outward normal there: sphere (volume or surface): the radial
    /// direction from the centre; disc: its normal; triangles: the face
    /// normal by winding; box, point, segment and points: a zero vector.
    ///
    /// Draws: point 0, sphere 2 (2-D) or 3 (3-D), box `dim`, disc 2 (1 in
    /// 2-D), segment 1, points 1, triangles 3.
    ///
    /// # Panics
    /// If `x` or `normal` is shorter than [`dim`](Source::dim).
    pub fn sample(&self, draws: &mut Draws, x: &mut [f64], normal: &mut [f64]) {
        let d = self.dim();
        let (x, normal) = (&mut x[..d], &mut normal[..d]);
        normal.fill(0.0);
        match self {
            Self::Point { at, .. } => x.copy_from_slice(&at[..d]),
            Self::Sphere {
                center,
                radius,
                surface,
                ..
            } => {
                let u = direction(draws, d);
                // the radius whose CDF is the volume fraction, (r/R)^d
                let r = if *surface {
                    *radius
                } else {
                    radius * draws.uniform().powf(1.0 / d as f64)
                };
                for c in 0..d {
                    x[c] = center[c] + r * u[c];
                    normal[c] = u[c];
                }
            }
            Self::Box {
                center,
                half_extents,
                ..
            } => {
                for c in 0..d {
                    x[c] = center[c] + half_extents[c] * (2.0 * draws.uniform() - 1.0);
                }
            }
            Self::Disc {
                center,
                normal: n,
                span,
                radius,
                ..
            } => {
                if d == 2 {
                    let s = radius * (2.0 * draws.uniform() - 1.0);
                    for c in 0..2 {
                        x[c] = center[c] + s * span[0][c];
                    }
                } else {
                    let r = radius * draws.uniform().sqrt();
                    let phi = TAU * draws.uniform();
                    let (a, b) = (r * phi.cos(), r * phi.sin());
                    for c in 0..3 {
                        x[c] = center[c] + a * span[0][c] + b * span[1][c];
                    }
                }
                normal.copy_from_slice(&n[..d]);
            }
            Self::Segment { a, b, .. } => {
                let s = draws.uniform();
                for c in 0..d {
                    x[c] = a[c] + s * (b[c] - a[c]);
                }
            }
            Self::Points { x: points, .. } => {
                let k = points.len() / d;
                let i = ((draws.uniform() * k as f64) as usize).min(k - 1);
                x.copy_from_slice(&points[i * d..(i + 1) * d]);
            }
            Self::Triangles {
                corners,
                normals,
                cumulative,
            } => {
                // the first triangle whose cumulative area exceeds a
                // uniform fraction of the total: chosen with probability
                // its area / the total (zero-area ones never)
                let total = cumulative[cumulative.len() - 1];
                let target = draws.uniform() * total;
                let i = cumulative
                    .partition_point(|&a| a <= target)
                    .min(cumulative.len() - 1);
                // uniform in the triangle: barycentric (1 − √r₁, √r₁(1 − r₂), √r₁ r₂)
                let s = draws.uniform().sqrt();
                let r2 = draws.uniform();
                let (wa, wb, wc) = (1.0 - s, s * (1.0 - r2), s * r2);
                let p = &corners[i];
                for c in 0..3 {
                    x[c] = wa * p[c] + wb * p[3 + c] + wc * p[6 + c];
                }
                normal.copy_from_slice(&normals[i]);
            }
        }
    }
}

/// The shape of a [`Distribution`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spread {
    /// Always the mean.
    Constant,
    /// Uniform in `[mean − spread, mean + spread)`.
    Uniform,
    /// Normal with the mean and standard deviation `spread`.
    Normal,
}

/// A distribution of a number (a lifetime, a speed, a mass, a radius).
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    mean: f64,
    spread: f64,
    kind: Spread,
    positive: bool,
}

/// How many times a non-positive draw of a positive distribution is drawn
/// again before giving the mean (at most a 16 % chance each, so the mean
/// is given with probability below 10⁻⁵⁰).
const REDRAWS: usize = 64;

impl Distribution {
    /// A distribution of `what` (named in errors: `"lifetime"`) with mean
    /// `mean` and `spread` (≥ 0): Uniform is mean ± spread, Normal has
    /// standard deviation spread; Constant ignores the spread.
    ///
    /// With `positive`, the value must be positive: the mean must be > 0, a
    /// spread above the mean is refused, and a draw ≤ 0 is drawn again
    /// (the normal is then truncated to `(0, ∞)`; a uniform can reach 0
    /// only when `spread = mean`, with probability `2⁻⁵³`). A constant
    /// positive value may be `+∞` (an immortal lifetime); everything else
    /// must be finite.
    pub fn new(
        what: &str,
        mean: f64,
        spread: f64,
        kind: Spread,
        positive: bool,
    ) -> Result<Self, MotesError> {
        let infinite_ok = kind == Spread::Constant && positive && mean == f64::INFINITY;
        if !(mean.is_finite() || infinite_ok) {
            return Err(MotesError::parameter(
                format!("{what} mean"),
                if positive {
                    "must be finite (or +inf with a constant distribution)"
                } else {
                    "must be finite"
                },
                mean,
            ));
        }
        if !(spread >= 0.0 && spread.is_finite()) {
            return Err(MotesError::parameter(
                format!("{what} spread"),
                "must be finite and >= 0",
                spread,
            ));
        }
        if positive && !(mean > 0.0) {
            return Err(MotesError::parameter(
                format!("{what} mean"),
                "must be > 0",
                mean,
            ));
        }
        if positive && kind != Spread::Constant && spread > mean {
            return Err(MotesError::parameter(
                format!("{what} spread"),
                format!("must not exceed the mean ({mean}), since {what} must be positive"),
                spread,
            ));
        }
        Ok(Self {
            mean,
            spread,
            kind,
            positive,
        })
    }

    /// A distribution that is always `value`.
    pub fn constant(what: &str, value: f64, positive: bool) -> Result<Self, MotesError> {
        Self::new(what, value, 0.0, Spread::Constant, positive)
    }

    /// The mean.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// The spread (half-width or standard deviation).
    pub fn spread(&self) -> f64 {
        self.spread
    }

    /// The shape.
    pub fn kind(&self) -> Spread {
        self.kind
    }

    /// One value. Draws: constant 0, uniform 1, normal 2 (more when a
    /// non-positive value is drawn again).
    pub fn sample(&self, draws: &mut Draws) -> f64 {
        let once = |draws: &mut Draws| match self.kind {
            Spread::Constant => self.mean,
            Spread::Uniform => self.mean + self.spread * (2.0 * draws.uniform() - 1.0),
            Spread::Normal => self.mean + self.spread * draws.normal(),
        };
        if !self.positive || self.kind == Spread::Constant {
            return once(draws);
        }
        for _ in 0..REDRAWS {
            let x = once(draws);
            if x > 0.0 {
                return x;
            }
        }
        self.mean
    }
}

/// How particles leave the source: a direction within a cone, a speed,
/// and a fraction of the emitter's own velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct Launch {
    direction: [f64; 3],
    /// `direction`'s orthonormal complement (3-D).
    span: [[f64; 3]; 2],
    cone: f64,
    /// `1 − cos cone`: the cap's height on the unit sphere.
    cap: f64,
    speed: Distribution,
    along_normal: bool,
    inherit: f64,
    dim: usize,
}

impl Launch {
    /// Particles leave along `direction` (any length but zero; 2 or 3
    /// components) — or, with `along_normal`, along the source's normal
    /// where it has one — in a direction uniform within the cone of
    /// half-angle `cone` (rad, in `[0, π]`: 0 exactly along it, π any
    /// direction), at a speed (m/s) drawn from `speed` (a negative speed
    /// leaves backwards), plus `inherit` (finite; 1: all) times the
    /// emitter's velocity.
    pub fn new(
        direction: &[f64],
        cone: f64,
        speed: Distribution,
        along_normal: bool,
        inherit: f64,
    ) -> Result<Self, MotesError> {
        let dir = unit("launch direction", direction)?;
        if !(0.0..=PI).contains(&cone) {
            return Err(MotesError::parameter(
                "launch cone",
                "must be an angle in [0, pi] (radians)",
                cone,
            ));
        }
        if !inherit.is_finite() {
            return Err(MotesError::parameter(
                "launch inherit",
                "must be finite",
                inherit,
            ));
        }
        Ok(Self {
            direction: dir,
            span: basis(&dir),
            cone,
            cap: 1.0 - cone.cos(),
            speed,
            along_normal,
            inherit,
            dim: direction.len(),
        })
    }

    /// The dimension of the velocities it gives: 2 or 3.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The birth velocity `v` (m/s): speed × (a direction uniform in the
    /// cone about `direction`, or about `normal` when along_normal and the
    /// normal is nonzero) + inherit × `emitter_velocity` (m/s). In 2-D
    /// the angle to the axis is uniform in `[−cone, cone]`; in 3-D the
    /// direction is uniform over the spherical cap (`cos θ` uniform in
    /// `[cos cone, 1]`).
    ///
    /// Draws: the cone 2 (1 in 2-D), then the speed's.
    ///
    /// # Panics
    /// If `normal`, `emitter_velocity` or `v` is shorter than
    /// [`dim`](Launch::dim).
    pub fn sample(
        &self,
        draws: &mut Draws,
        normal: &[f64],
        emitter_velocity: &[f64],
        v: &mut [f64],
    ) {
        let d = self.dim;
        let mut axis = self.direction;
        let mut span = self.span;
        if self.along_normal {
            let mut n = [0.0; 3];
            n[..d].copy_from_slice(&normal[..d]);
            let len = crate::math::norm(&n);
            if len > 0.0 && len.is_finite() {
                n.iter_mut().for_each(|c| *c /= len);
                axis = n;
                span = basis(&n);
            }
        }
        let mut dir = [0.0; 3];
        if d == 2 {
            let theta = self.cone * (2.0 * draws.uniform() - 1.0);
            let (s, c) = theta.sin_cos();
            dir[0] = c * axis[0] - s * axis[1];
            dir[1] = s * axis[0] + c * axis[1];
        } else {
            // the cap's area above θ grows as 1 − cos θ: cos θ uniform
            let cos_theta = 1.0 - draws.uniform() * self.cap;
            let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
            let (sin_phi, cos_phi) = (TAU * draws.uniform()).sin_cos();
            let (a, b) = (sin_theta * cos_phi, sin_theta * sin_phi);
            for c in 0..3 {
                dir[c] = cos_theta * axis[c] + a * span[0][c] + b * span[1][c];
            }
        }
        let speed = self.speed.sample(draws);
        for c in 0..d {
            v[c] = speed * dir[c] + self.inherit * emitter_velocity[c];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ParticleId;
    use crate::emit::rng::stats::*;

    const N: u64 = 20_000;

    /// `N` samples of `source`, one particle each: (positions, normals).
    fn births(source: &Source, seed: u64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        (0..N)
            .map(|i| {
                let mut d = Draws::new(seed, 0, ParticleId(i));
                let (mut x, mut n) = ([0.0; 3], [0.0; 3]);
                source.sample(&mut d, &mut x, &mut n);
                (x, n)
            })
            .unzip()
    }

    fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    #[test]
    fn ball_and_disk_births_are_inside_with_radial_cdf_r_to_the_dim() {
        for (dim, c) in [(3, [1.0, -2.0, 0.5]), (2, [0.25, 4.0, 0.0])] {
            let radius = 1.5;
            let s = Source::sphere(&c[..dim], radius, false).unwrap();
            let (x, n) = births(&s, 11);
            let mut r: Vec<f64> = x.iter().map(|x| dist(x, &c)).collect();
            assert!(r.iter().all(|&r| r <= radius * (1.0 + 1e-15)));
            // the normal is the radial direction
            for (x, n) in x.iter().zip(&n) {
                let rr = dist(x, &c);
                if rr > 1e-6 {
                    for k in 0..dim {
                        assert!((n[k] - (x[k] - c[k]) / rr).abs() < 1e-9);
                    }
                }
            }
            assert_ks(&format!("{dim}-D ball radius"), &mut r, |r| {
                (r / radius).clamp(0.0, 1.0).powi(dim as i32)
            });
            // and uniform in angle: the azimuth about the centre
            let mut phi: Vec<f64> = x.iter().map(|x| (x[1] - c[1]).atan2(x[0] - c[0])).collect();
            assert_ks("azimuth", &mut phi, |p| ((p + PI) / TAU).clamp(0.0, 1.0));
            if dim == 3 {
                // Archimedes: the height is uniform on the sphere of directions
                let mut z: Vec<f64> = x.iter().map(|x| (x[2] - c[2]) / dist(x, &c)).collect();
                assert_ks("cos polar", &mut z, |z| ((z + 1.0) / 2.0).clamp(0.0, 1.0));
            }
        }
    }

    #[test]
    fn sphere_and_circle_surface_births_are_on_the_surface_uniformly() {
        for dim in [3, 2] {
            let c = [0.5, 0.5, if dim == 3 { -1.0 } else { 0.0 }];
            let s = Source::sphere(&c[..dim], 2.0, true).unwrap();
            let (x, _) = births(&s, 12);
            for x in &x {
                assert!((dist(x, &c) - 2.0).abs() < 1e-12, "{x:?}");
            }
            // uniform on the surface: the fraction with x₀ − c₀ below a
            // level follows the zone's area (3-D: linear, Archimedes; 2-D:
            // the arc, acos)
            let mut h: Vec<f64> = x.iter().map(|x| (x[0] - c[0]) / 2.0).collect();
            if dim == 3 {
                assert_ks("sphere zone", &mut h, |h| ((h + 1.0) / 2.0).clamp(0.0, 1.0));
            } else {
                assert_ks("circle arc", &mut h, |h| {
                    1.0 - h.clamp(-1.0, 1.0).acos() / PI
                });
            }
        }
    }

    #[test]
    fn box_births_are_inside_and_uniform_along_each_axis() {
        let s = Source::cuboid(&[1.0, 2.0, 3.0], &[0.5, 2.0, 0.0]).unwrap();
        let (x, n) = births(&s, 13);
        assert!(n.iter().all(|n| *n == [0.0; 3]));
        assert!(x.iter().all(|x| x[2] == 3.0));
        for (axis, c, h) in [(0, 1.0, 0.5), (1, 2.0, 2.0)] {
            let mut u: Vec<f64> = x.iter().map(|x| x[axis]).collect();
            assert!(u.iter().all(|&u| (c - h..=c + h).contains(&u)));
            assert_ks("box axis", &mut u, |u| {
                ((u - (c - h)) / (2.0 * h)).clamp(0.0, 1.0)
            });
        }
        // independence of the axes: quadrant counts
        let mut counts = [0u64; 4];
        for x in &x {
            counts[usize::from(x[0] > 1.0) * 2 + usize::from(x[1] > 2.0)] += 1;
        }
        assert_chi_squared("box quadrants", &counts, &[N as f64 / 4.0; 4]);
    }

    #[test]
    fn disc_births_are_in_the_plane_within_the_radius_with_cdf_r_squared() {
        let c = [0.0, 1.0, -1.0];
        let s = Source::disc(&c, &[1.0, 1.0, 1.0], 3.0).unwrap();
        let (x, n) = births(&s, 14);
        let k = 1.0 / 3f64.sqrt();
        let mut r = vec![];
        for (x, n) in x.iter().zip(&n) {
            let off = [x[0] - c[0], x[1] - c[1], x[2] - c[2]];
            assert!((off[0] + off[1] + off[2]).abs() * k < 1e-12, "{off:?}");
            assert!((n[0] - k).abs() < 1e-15 && (n[2] - k).abs() < 1e-15);
            r.push(dist(x, &c));
        }
        assert!(r.iter().all(|&r| r <= 3.0 * (1.0 + 1e-15)));
        assert_ks("disc radius", &mut r, |r| (r / 3.0).clamp(0.0, 1.0).powi(2));
        // 2-D: a segment across the normal
        let s = Source::disc(&[1.0, 0.0], &[0.0, 2.0], 0.5).unwrap();
        let (x, n) = births(&s, 15);
        assert!(x.iter().all(|x| x[1] == 0.0 && (0.5..=1.5).contains(&x[0])));
        assert!(n.iter().all(|n| *n == [0.0, 1.0, 0.0]));
        let mut u: Vec<f64> = x.iter().map(|x| x[0]).collect();
        assert_ks("2-D disc", &mut u, |u| (u - 0.5).clamp(0.0, 1.0));
    }

    #[test]
    fn segment_births_are_on_the_segment_uniformly() {
        let (a, b) = ([0.0, 1.0, 2.0], [4.0, -1.0, 2.0]);
        let s = Source::segment(&a, &b).unwrap();
        let (x, _) = births(&s, 16);
        let len = dist(&a, &b);
        let mut t = vec![];
        for x in &x {
            // on the line: distances to the ends add up to the length
            assert!((dist(x, &a) + dist(x, &b) - len).abs() < 1e-12);
            t.push(dist(x, &a) / len);
        }
        assert_ks("segment", &mut t, |t| t.clamp(0.0, 1.0));
    }

    #[test]
    fn points_births_choose_each_point_equally_often() {
        let p = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 2.0];
        let s = Source::points(&p, 2).unwrap();
        let (x, _) = births(&s, 17);
        let mut counts = [0u64; 5];
        for x in &x {
            let i = (0..5)
                .position(|i| p[2 * i] == x[0] && p[2 * i + 1] == x[1])
                .expect("one of the points");
            counts[i] += 1;
        }
        assert_chi_squared("points", &counts, &[N as f64 / 5.0; 5]);
    }

    /// A mesh of four triangles of areas 0.5, 2, 4.5 and 0 (degenerate),
    /// the last wound the other way.
    fn mesh() -> (Vec<f64>, Vec<i64>) {
        let v = vec![
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, // z = 0, area 0.5
            0.0, 0.0, 1.0, 2.0, 0.0, 1.0, 0.0, 0.0, 3.0, // y = 0, area 2
            5.0, 0.0, 0.0, 5.0, 3.0, 0.0, 5.0, 0.0, 3.0, // x = 5, area 4.5
        ];
        let t = vec![0, 1, 2, 3, 5, 4, 6, 7, 8, 0, 1, 1];
        (v, t)
    }

    #[test]
    fn mesh_births_hit_triangles_in_proportion_to_area_and_lie_on_them() {
        let (v, t) = mesh();
        let s = Source::triangles(&v, &t, 3).unwrap();
        let (x, n) = births(&s, 18);
        let mut counts = [0u64; 3];
        let mut inside = vec![];
        for (x, n) in x.iter().zip(&n) {
            // which plane it is on tells the triangle; its normal by winding
            let i = if x[2] == 0.0 && x[0] < 5.0 {
                assert_eq!(*n, [0.0, 0.0, 1.0]);
                assert!(x[0] >= 0.0 && x[1] >= 0.0 && x[0] + x[1] <= 1.0 + 1e-15);
                inside.push((x[0], x[1]));
                0
            } else if x[1] == 0.0 && x[0] < 5.0 {
                // (3, 5, 4): (0,0,1) → (0,0,3) → (2,0,1): normal +y
                assert_eq!(*n, [0.0, 1.0, 0.0]);
                assert!(x[0] >= 0.0 && x[2] >= 1.0 && x[0] + (x[2] - 1.0) <= 2.0 + 1e-14);
                1
            } else {
                assert!((x[0] - 5.0).abs() < 1e-14, "{x:?}");
                assert_eq!(*n, [1.0, 0.0, 0.0]);
                assert!(x[1] >= 0.0 && x[2] >= 0.0 && x[1] + x[2] <= 3.0 + 1e-14);
                2
            };
            counts[i] += 1;
        }
        let total = 7.0;
        let expected: Vec<f64> = [0.5, 2.0, 4.5]
            .iter()
            .map(|a| a / total * N as f64)
            .collect();
        assert_chi_squared("triangle areas", &counts, &expected);
        // uniform within a triangle: x + y has the CDF s² on the unit
        // right triangle (the area below the line x + y = s)
        let mut s: Vec<f64> = inside.iter().map(|(x, y)| x + y).collect();
        assert_ks("in-triangle", &mut s, |s| s.clamp(0.0, 1.0).powi(2));
    }

    #[test]
    fn bad_sources_are_refused_with_the_parameter_named() {
        let msg = |r: Result<Source, MotesError>| r.unwrap_err().to_string();
        let (v, t) = mesh();
        assert!(msg(Source::triangles(&v[..8], &t, 3)).contains("mesh source vertices"));
        assert!(msg(Source::triangles(&v, &t[..4], 3)).contains("mesh source triangles"));
        let mut bad = t.clone();
        bad[7] = 9;
        let m = msg(Source::triangles(&v, &bad, 3));
        assert!(m.contains("triangles[2, 1]") && m.contains('9'), "{m}");
        bad[7] = -1;
        assert!(msg(Source::triangles(&v, &bad, 3)).contains("triangles[2, 1]"));
        assert!(msg(Source::triangles(&v, &[0, 1, 1, 2, 2, 2], 3)).contains("area"));
        assert!(msg(Source::triangles(&v, &t, 2)).contains("3-D only"));
        let mut nan = v.clone();
        nan[4] = f64::NAN;
        assert!(msg(Source::triangles(&nan, &t, 3)).contains("mesh source vertices[1]"));
        let mut far = v.clone();
        far[3] = 1e300;
        far[7] = 1e300;
        assert!(msg(Source::triangles(&far, &t, 3)).contains("mesh source triangles[0]"));
        assert!(msg(Source::sphere(&[0.0; 3], -1.0, false)).contains("sphere source radius"));
        assert!(msg(Source::sphere(&[0.0; 3], f64::INFINITY, true)).contains("radius"));
        assert!(msg(Source::sphere(&[0.0; 4], 1.0, true)).contains("center"));
        assert!(msg(Source::disc(&[0.0; 3], &[0.0; 3], 1.0)).contains("disc source normal"));
        assert!(msg(Source::disc(&[0.0; 3], &[0.0, 1.0], 1.0)).contains("disc source normal"));
        assert!(
            msg(Source::disc(&[0.0; 3], &[0.0, 1.0, 0.0], -0.1)).contains("disc source radius")
        );
        assert!(msg(Source::cuboid(&[0.0; 3], &[1.0, -1.0, 1.0])).contains("half_extents[1]"));
        assert!(msg(Source::point(&[0.0, f64::NAN])).contains("point source position"));
        assert!(msg(Source::segment(&[0.0; 2], &[1.0; 3])).contains("segment source b"));
        assert!(msg(Source::points(&[0.0; 5], 2)).contains("points source positions"));
        // finite parameters whose births would overflow
        assert!(msg(Source::sphere(&[1e308, 0.0], 1e308, false)).contains("sphere source"));
        assert!(msg(Source::cuboid(&[0.0, -1e308], &[1.0, 1e308])).contains("box source"));
        assert!(msg(Source::disc(&[0.0, 1e308], &[1.0, 0.0], 1e308)).contains("disc source"));
        assert!(msg(Source::segment(&[-1e308, 0.0], &[1e308, 0.0])).contains("segment source"));
        assert!(msg(Source::points(&[], 3)).contains("points source positions"));
        assert!(msg(Source::points(&[0.0, f64::INFINITY], 2)).contains("positions[0]"));
    }

    /// `N` samples of `dist`, one particle each.
    fn values(dist: &Distribution, seed: u64) -> Vec<f64> {
        (0..N)
            .map(|i| dist.sample(&mut Draws::new(seed, 1, ParticleId(i))))
            .collect()
    }

    #[test]
    fn lifetimes_follow_the_requested_distribution() {
        let u = Distribution::new("lifetime", 2.0, 0.5, Spread::Uniform, true).unwrap();
        let mut x = values(&u, 21);
        assert!(x.iter().all(|&x| (1.5..2.5).contains(&x)));
        assert_ks("uniform lifetime", &mut x, |x| {
            ((x - 1.5) / 1.0).clamp(0.0, 1.0)
        });
        let nd = Distribution::new("lifetime", 3.0, 0.4, Spread::Normal, true).unwrap();
        let mut x = values(&nd, 22);
        assert_ks("normal lifetime", &mut x, |x| normal_cdf((x - 3.0) / 0.4));
        let c = Distribution::new("lifetime", 1.25, 7.0, Spread::Constant, true).unwrap();
        assert!(values(&c, 23).iter().all(|&x| x == 1.25));
        let inf = Distribution::constant("lifetime", f64::INFINITY, true).unwrap();
        assert_eq!(
            inf.sample(&mut Draws::new(0, 0, ParticleId(0))),
            f64::INFINITY
        );
        // not required positive: a normal of any mean
        let free = Distribution::new("temperature", -1.0, 2.0, Spread::Normal, false).unwrap();
        let mut x = values(&free, 24);
        assert_ks("free normal", &mut x, |x| normal_cdf((x + 1.0) / 2.0));
    }

    #[test]
    fn a_positive_normal_is_truncated_to_positive_values() {
        // spread = mean: a sixth of the raw draws would be negative
        let d = Distribution::new("mass", 1.0, 1.0, Spread::Normal, true).unwrap();
        let mut x = values(&d, 25);
        assert!(x.iter().all(|&x| x > 0.0));
        let below0 = normal_cdf(-1.0);
        assert_ks("truncated normal", &mut x, |x| {
            ((normal_cdf(x - 1.0) - below0) / (1.0 - below0)).max(0.0)
        });
    }

    #[test]
    fn bad_distributions_are_refused_with_the_parameter_named() {
        let msg = |m: f64, s: f64, k: Spread, p: bool| {
            Distribution::new("lifetime", m, s, k, p)
                .unwrap_err()
                .to_string()
        };
        assert!(msg(1.0, 1.5, Spread::Normal, true).contains("lifetime spread"));
        assert!(msg(1.0, 1.5, Spread::Uniform, true).contains("lifetime spread"));
        assert!(msg(0.0, 0.0, Spread::Constant, true).contains("lifetime mean"));
        assert!(msg(-1.0, 0.0, Spread::Uniform, true).contains("lifetime mean"));
        assert!(msg(1.0, -0.1, Spread::Uniform, false).contains("lifetime spread"));
        assert!(msg(f64::NAN, 0.0, Spread::Uniform, false).contains("lifetime mean"));
        assert!(msg(f64::INFINITY, 0.0, Spread::Normal, true).contains("lifetime mean"));
        assert!(msg(f64::INFINITY, 0.0, Spread::Constant, false).contains("lifetime mean"));
        assert!(msg(1.0, f64::INFINITY, Spread::Uniform, false).contains("lifetime spread"));
        // the spread of a normal may exceed the mean when negatives are fine
        assert!(Distribution::new("x", 1.0, 5.0, Spread::Normal, false).is_ok());
    }

    fn speed(v: f64) -> Distribution {
        Distribution::constant("speed", v, false).unwrap()
    }

    /// `N` launch velocities.
    fn launches(l: &Launch, normal: &[f64], ev: &[f64], seed: u64) -> Vec<[f64; 3]> {
        (0..N)
            .map(|i| {
                let mut d = Draws::new(seed, 2, ParticleId(i));
                let mut v = [0.0; 3];
                l.sample(&mut d, normal, ev, &mut v);
                v
            })
            .collect()
    }

    #[test]
    fn the_angle_to_the_cone_axis_has_the_spherical_caps_cdf() {
        for (cone, axis) in [
            (0.4, [0.0, 1.0, 0.0]),
            (2.5, [-1.0, 2.0, 0.5]),
            (PI, [0.0, 0.0, -1.0]),
        ] {
            let l = Launch::new(&axis, cone, speed(2.0), false, 0.0).unwrap();
            let v = launches(&l, &[0.0; 3], &[0.0; 3], 31);
            let a = {
                let n = dist(&axis, &[0.0; 3]);
                [axis[0] / n, axis[1] / n, axis[2] / n]
            };
            let mut theta = vec![];
            for v in &v {
                assert!((dist(v, &[0.0; 3]) - 2.0).abs() < 1e-12);
                let c = (v[0] * a[0] + v[1] * a[1] + v[2] * a[2]) / 2.0;
                theta.push(c.clamp(-1.0, 1.0).acos());
            }
            let norm = 1.0 - cone.cos();
            assert_ks(&format!("cone {cone}"), &mut theta, |t| {
                ((1.0 - t.min(cone).cos()) / norm).clamp(0.0, 1.0)
            });
            // and uniform in azimuth about the axis: project on the basis
            let [e1, e2] = basis(&a);
            let mut phi: Vec<f64> = v
                .iter()
                .map(|v| {
                    let x = v[0] * e1[0] + v[1] * e1[1] + v[2] * e1[2];
                    let y = v[0] * e2[0] + v[1] * e2[1] + v[2] * e2[2];
                    y.atan2(x)
                })
                .collect();
            assert_ks("cone azimuth", &mut phi, |p| {
                ((p + PI) / TAU).clamp(0.0, 1.0)
            });
        }
        // no cone: exactly along the axis
        let l = Launch::new(&[3.0, 4.0, 0.0], 0.0, speed(5.0), false, 0.0).unwrap();
        for v in launches(&l, &[0.0; 3], &[0.0; 3], 32).iter().take(100) {
            assert!(dist(v, &[3.0, 4.0, 0.0]) < 1e-14, "{v:?}");
        }
    }

    #[test]
    fn a_2d_cone_spreads_the_angle_uniformly() {
        let l = Launch::new(&[0.0, 1.0], 0.6, speed(1.0), false, 0.0).unwrap();
        let v = launches(&l, &[0.0; 2], &[0.0; 2], 33);
        let mut theta: Vec<f64> = v.iter().map(|v| v[0].atan2(v[1])).collect();
        assert!(v.iter().all(|v| v[2] == 0.0));
        assert_ks("2-D cone", &mut theta, |t| {
            ((t + 0.6) / 1.2).clamp(0.0, 1.0)
        });
    }

    #[test]
    fn launches_along_the_normal_use_it_and_fall_back_to_the_direction() {
        let l = Launch::new(&[1.0, 0.0, 0.0], 0.3, speed(1.0), true, 0.0).unwrap();
        let n = [0.0, 0.0, 1.0];
        let v = launches(&l, &n, &[0.0; 3], 34);
        let mut theta: Vec<f64> = v.iter().map(|v| v[2].clamp(-1.0, 1.0).acos()).collect();
        assert_ks("normal cone", &mut theta, |t| {
            ((1.0 - t.min(0.3).cos()) / (1.0 - 0.3f64.cos())).clamp(0.0, 1.0)
        });
        // a zero normal (box, point sources): the direction
        let v = launches(&l, &[0.0; 3], &[0.0; 3], 34);
        assert!(v.iter().all(|v| v[0] >= 0.3f64.cos() - 1e-12));
    }

    #[test]
    fn inherit_adds_exactly_that_fraction_of_the_emitter_velocity() {
        let sp = Distribution::new("speed", 3.0, 1.0, Spread::Uniform, true).unwrap();
        let still = Launch::new(&[0.0, 1.0, 0.0], 0.7, sp.clone(), false, 0.0).unwrap();
        let moving = Launch::new(&[0.0, 1.0, 0.0], 0.7, sp, false, 0.25).unwrap();
        let ev = [4.0, -8.0, 2.0];
        let a = launches(&still, &[0.0; 3], &ev, 35);
        let b = launches(&moving, &[0.0; 3], &ev, 35);
        for (a, b) in a.iter().zip(&b) {
            for c in 0..3 {
                // the same draws, plus 0.25 × ev (exact: ev/4 is exact)
                assert_eq!(b[c], a[c] + 0.25 * ev[c]);
            }
        }
        // the speed follows its distribution
        let mut s: Vec<f64> = a.iter().map(|v| dist(v, &[0.0; 3])).collect();
        assert_ks("launch speed", &mut s, |s| {
            ((s - 2.0) / 2.0).clamp(0.0, 1.0)
        });
    }

    #[test]
    fn bad_launches_are_refused_with_the_parameter_named() {
        let msg = |d: &[f64], cone: f64, inherit: f64| {
            Launch::new(d, cone, speed(1.0), false, inherit)
                .unwrap_err()
                .to_string()
        };
        assert!(msg(&[0.0; 3], 0.1, 0.0).contains("launch direction"));
        assert!(msg(&[1.0], 0.1, 0.0).contains("launch direction"));
        assert!(msg(&[f64::NAN, 1.0], 0.1, 0.0).contains("launch direction"));
        assert!(msg(&[1e308, 1e308, 0.0], 0.1, 0.0).contains("launch direction"));
        assert!(msg(&[1.0, 0.0], -0.1, 0.0).contains("launch cone"));
        assert!(msg(&[1.0, 0.0], 3.2, 0.0).contains("launch cone"));
        assert!(msg(&[1.0, 0.0], f64::NAN, 0.0).contains("launch cone"));
        assert!(msg(&[1.0, 0.0], 0.1, f64::INFINITY).contains("launch inherit"));
    }

    #[test]
    fn a_sample_depends_only_on_its_particle_key() {
        let (v, t) = mesh();
        let s = Source::triangles(&v, &t, 3).unwrap();
        let l = Launch::new(&[0.0, 1.0, 0.0], 1.0, speed(1.0), true, 0.5).unwrap();
        let one = |id: u64| {
            let mut d = Draws::new(5, 6, ParticleId(id));
            let (mut x, mut n, mut vel) = ([0.0; 3], [0.0; 3], [0.0; 3]);
            s.sample(&mut d, &mut x, &mut n);
            l.sample(&mut d, &n, &[1.0, 2.0, 3.0], &mut vel);
            [x, vel]
                .concat()
                .iter()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        };
        let forward: Vec<_> = (0..500).map(one).collect();
        let backward: Vec<_> = (0..500).rev().map(one).collect();
        assert!(forward.iter().eq(backward.iter().rev()));
    }
}
