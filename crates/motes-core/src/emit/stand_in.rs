//! Stand-ins for the sampling library (`rng` and `sample`) with its
//! signatures, until it lands: a counter-based hash for the draws and the
//! simplest sources and launches. The emitter is written against these
//! signatures only.

/// Counter-based draws: a SplitMix64 hash of (seed, emitter, id, draw).
pub mod rng {
    use crate::ParticleId;

    /// The draws of one particle at its birth.
    #[derive(Debug, Clone)]
    pub struct Draws {
        key: u64,
        counter: u64,
    }

    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    impl Draws {
        /// The draws of particle `id` of emitter `emitter` with seed `seed`.
        pub fn new(seed: u64, emitter: u64, id: ParticleId) -> Self {
            Self {
                key: mix(mix(mix(seed) ^ emitter) ^ id.0),
                counter: 0,
            }
        }
        /// Uniform in [0, 1).
        pub fn uniform(&mut self) -> f64 {
            self.counter += 1;
            (mix(self.key ^ self.counter) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        }
        /// Standard normal (Box–Muller).
        pub fn normal(&mut self) -> f64 {
            let u = 1.0 - self.uniform();
            let v = self.uniform();
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }
}

/// Sources, distributions and launches.
pub mod sample {
    use super::rng::Draws;
    use crate::MotesError;

    fn vector(what: &str, a: &[f64]) -> Result<[f64; 3], MotesError> {
        if a.len() != 2 && a.len() != 3 {
            return Err(MotesError::Shape {
                what: what.into(),
                expected: "(2,) or (3,)".into(),
                got: format!("({},)", a.len()),
            });
        }
        if let Some(i) = a.iter().position(|c| !c.is_finite()) {
            return Err(MotesError::NonFinite {
                what: what.into(),
                index: i,
                value: a[i],
            });
        }
        let mut out = [0.0; 3];
        out[..a.len()].copy_from_slice(a);
        Ok(out)
    }

    /// Where particles are born.
    #[derive(Debug, Clone, PartialEq)]
    pub enum Source {
        /// At a point.
        Point {
            /// The point (m).
            at: [f64; 3],
            /// 2 or 3.
            dim: usize,
        },
        /// In or on a ball.
        Sphere {
            /// Centre (m).
            center: [f64; 3],
            /// Radius (m).
            radius: f64,
            /// On the surface.
            surface: bool,
            /// 2 or 3.
            dim: usize,
        },
        /// In a box.
        Box {
            /// Centre (m).
            center: [f64; 3],
            /// Half side lengths (m).
            half_extents: [f64; 3],
            /// 2 or 3.
            dim: usize,
        },
        /// On a segment.
        Segment {
            /// One end (m).
            a: [f64; 3],
            /// The other end (m).
            b: [f64; 3],
            /// 2 or 3.
            dim: usize,
        },
    }

    impl Source {
        /// At `at` (m).
        pub fn point(at: &[f64]) -> Result<Self, MotesError> {
            Ok(Self::Point {
                at: vector("point", at)?,
                dim: at.len(),
            })
        }
        /// In (or on) the ball of `radius` (m) about `center` (m).
        pub fn sphere(center: &[f64], radius: f64, surface: bool) -> Result<Self, MotesError> {
            if !(radius >= 0.0 && radius.is_finite()) {
                return Err(MotesError::parameter(
                    "sphere radius",
                    "must be finite and >= 0",
                    radius,
                ));
            }
            Ok(Self::Sphere {
                center: vector("sphere center", center)?,
                radius,
                surface,
                dim: center.len(),
            })
        }
        /// In the box of `half_extents` (m) about `center` (m).
        pub fn cuboid(center: &[f64], half_extents: &[f64]) -> Result<Self, MotesError> {
            Ok(Self::Box {
                center: vector("box center", center)?,
                half_extents: vector("box half_extents", half_extents)?,
                dim: center.len(),
            })
        }
        /// Not in the stand-in.
        pub fn disc(_center: &[f64], _normal: &[f64], _radius: f64) -> Result<Self, MotesError> {
            Err(MotesError::parameter(
                "source",
                "is not available yet",
                "disc",
            ))
        }
        /// On the segment from `a` to `b` (m).
        pub fn segment(a: &[f64], b: &[f64]) -> Result<Self, MotesError> {
            Ok(Self::Segment {
                a: vector("segment a", a)?,
                b: vector("segment b", b)?,
                dim: a.len(),
            })
        }
        /// Not in the stand-in.
        pub fn points(_x: &[f64], _dim: usize) -> Result<Self, MotesError> {
            Err(MotesError::parameter(
                "source",
                "is not available yet",
                "points",
            ))
        }
        /// Not in the stand-in.
        pub fn triangles(_v: &[f64], _t: &[i64], _dim: usize) -> Result<Self, MotesError> {
            Err(MotesError::parameter(
                "source",
                "is not available yet",
                "triangles",
            ))
        }
        /// 2 or 3.
        pub fn dim(&self) -> usize {
            match self {
                Self::Point { dim, .. }
                | Self::Sphere { dim, .. }
                | Self::Box { dim, .. }
                | Self::Segment { dim, .. } => *dim,
            }
        }
        /// A birth position `x` (m) and the outward normal there.
        pub fn sample(&self, draws: &mut Draws, x: &mut [f64], normal: &mut [f64]) {
            normal.fill(0.0);
            let d = self.dim();
            match self {
                Self::Point { at, .. } => x.copy_from_slice(&at[..d]),
                Self::Sphere {
                    center,
                    radius,
                    surface,
                    ..
                } => {
                    let mut u = [0.0; 3];
                    let mut len2 = 0.0;
                    while len2 < 1e-12 {
                        for c in u.iter_mut().take(d) {
                            *c = draws.normal();
                        }
                        len2 = u[..d].iter().map(|c| c * c).sum::<f64>();
                    }
                    let len = len2.sqrt();
                    let r = if *surface {
                        *radius
                    } else {
                        radius * draws.uniform().powf(1.0 / d as f64)
                    };
                    for c in 0..d {
                        x[c] = center[c] + r * u[c] / len;
                        if *surface {
                            normal[c] = u[c] / len;
                        }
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
                Self::Segment { a, b, .. } => {
                    let s = draws.uniform();
                    for c in 0..d {
                        x[c] = a[c] + s * (b[c] - a[c]);
                    }
                }
            }
        }
    }

    /// The shape of a distribution.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Spread {
        /// Always the mean.
        Constant,
        /// Uniform in mean ± spread.
        Uniform,
        /// Normal with standard deviation spread.
        Normal,
    }

    /// A distribution of a value.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Distribution {
        mean: f64,
        spread: f64,
        kind: Spread,
    }

    impl Distribution {
        /// `mean` and `spread` of `kind`; `positive` refuses a spread that
        /// reaches below zero.
        pub fn new(
            what: &str,
            mean: f64,
            spread: f64,
            kind: Spread,
            positive: bool,
        ) -> Result<Self, MotesError> {
            if !mean.is_finite() {
                return Err(MotesError::parameter(what, "must be finite", mean));
            }
            if !(spread >= 0.0 && spread.is_finite()) {
                return Err(MotesError::parameter(
                    format!("{what} spread"),
                    "must be finite and >= 0",
                    spread,
                ));
            }
            if positive && kind != Spread::Constant && spread > mean {
                return Err(MotesError::parameter(
                    format!("{what} spread"),
                    format!("must not exceed the mean ({mean})"),
                    spread,
                ));
            }
            Ok(Self { mean, spread, kind })
        }
        /// A value.
        pub fn sample(&self, draws: &mut Draws) -> f64 {
            match self.kind {
                Spread::Constant => self.mean,
                Spread::Uniform => self.mean + self.spread * (2.0 * draws.uniform() - 1.0),
                Spread::Normal => self.mean + self.spread * draws.normal(),
            }
        }
    }

    /// How particles leave.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Launch {
        direction: [f64; 3],
        dim: usize,
        cone: f64,
        speed: Distribution,
        along_normal: bool,
        inherit: f64,
    }

    impl Launch {
        /// Along `direction` within `cone` (rad), at `speed` (m/s), plus
        /// `inherit` × the emitter's velocity.
        pub fn new(
            direction: &[f64],
            cone: f64,
            speed: Distribution,
            along_normal: bool,
            inherit: f64,
        ) -> Result<Self, MotesError> {
            let dir = vector("launch direction", direction)?;
            let len = dir.iter().map(|c| c * c).sum::<f64>().sqrt();
            if !(len > 0.0) {
                return Err(MotesError::parameter(
                    "launch direction",
                    "must not be zero",
                    "0",
                ));
            }
            if !(0.0..=std::f64::consts::PI).contains(&cone) {
                return Err(MotesError::parameter(
                    "launch cone",
                    "must be in [0, π]",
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
                direction: dir.map(|c| c / len),
                dim: direction.len(),
                cone,
                speed,
                along_normal,
                inherit,
            })
        }
        /// A birth velocity `v` (m/s).
        pub fn sample(
            &self,
            draws: &mut Draws,
            normal: &[f64],
            emitter_velocity: &[f64],
            v: &mut [f64],
        ) {
            let d = self.dim;
            let mut axis = self.direction;
            if self.along_normal && normal.iter().any(|&c| c != 0.0) {
                axis[..d].copy_from_slice(&normal[..d]);
            }
            let speed = self.speed.sample(draws);
            let mut dir = [0.0; 3];
            if d == 2 {
                let a = self.cone * (2.0 * draws.uniform() - 1.0);
                let (s, c) = a.sin_cos();
                dir[0] = c * axis[0] - s * axis[1];
                dir[1] = s * axis[0] + c * axis[1];
            } else {
                let cz = 1.0 - draws.uniform() * (1.0 - self.cone.cos());
                let sz = (1.0 - cz * cz).max(0.0).sqrt();
                let phi = std::f64::consts::TAU * draws.uniform();
                let helper = if axis[0].abs() < 0.9 {
                    [1.0, 0.0, 0.0]
                } else {
                    [0.0, 0.0, 1.0]
                };
                let mut e1 = [
                    axis[1] * helper[2] - axis[2] * helper[1],
                    axis[2] * helper[0] - axis[0] * helper[2],
                    axis[0] * helper[1] - axis[1] * helper[0],
                ];
                let l = e1.iter().map(|c| c * c).sum::<f64>().sqrt();
                e1 = e1.map(|c| c / l);
                let e2 = [
                    axis[1] * e1[2] - axis[2] * e1[1],
                    axis[2] * e1[0] - axis[0] * e1[2],
                    axis[0] * e1[1] - axis[1] * e1[0],
                ];
                for c in 0..3 {
                    dir[c] = cz * axis[c] + sz * (phi.cos() * e1[c] + phi.sin() * e2[c]);
                }
            }
            for c in 0..d {
                v[c] =
                    speed * dir[c] + self.inherit * emitter_velocity.get(c).copied().unwrap_or(0.0);
            }
        }
    }
}
