//! Emitters: where, when and how particles are born.
//!
//! An emitter is declared once, here (`Declared`): its parameters make the
//! Python class `motes.Emitter`, the scene table `[[emitters]]` and their
//! docs. When it emits is a function of the clock only:
//!
//! * **Rate.** The `j`-th particle of a rate `r` (1/s) is born at
//!   `t_j = start + j/r` (`j = 1, 2, …`, while `t_j ≤ stop`), so that by
//!   time `t` exactly `⌊r (min(t, stop) − start)⌋` have been born: the
//!   count never drifts, whatever the step.
//! * **Bursts.** `burst_counts[k]` particles at `start + burst_times[k]`,
//!   repeated every `burst_period` (0: once), up to `stop`.
//!
//! A world keeps, per emitter, how many rate births and bursts it has
//! made ([`Progress`], part of the [`State`](crate::State)); a step ending
//! at `t1` makes the births due by `t1` that it has not made yet.
//!
//! **Sub-step birth.** A particle born at `t_b` inside a step that ends at
//! `t1` is placed at `x_b + (t1 − t_b) v_b` with velocity `v_b` and age
//! `t1 − t_b`, where `x_b` is drawn from the source (moved to where the
//! emitter is at `t_b`) and `v_b` from the launch: a ballistic drift over
//! the rest of the step (the forces act on it from the next step on), so
//! that a fast jet leaves evenly spaced particles, not clumps at step
//! boundaries.
//!
//! **Emission on death.** An emitter with `per_death > 0` makes that many
//! particles where each particle of its [`DeathSource`] died, at the end of
//! the step of the death: the source is sampled about the dead particle's
//! position, and the launch inherits `inherit` × its velocity.
//!
//! Every random number of a birth comes from the particle's own
//! [`Draws`], keyed by (seed, emitter index, particle id): the same bits
//! for any thread count, order of births, or resume.

#![allow(clippy::needless_range_loop)] // vector formulas read by component

use crate::emit::rng::Draws;
use crate::emit::sample::{Distribution, Launch, Source, Spread};
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};
use crate::particles::{AGE, BUILT_IN, COLOR, EMITTER, LIFETIME, RADIUS, check_attribute_name};
use crate::{MotesError, ParticleId, ParticleSystem, Real};

/// An emitter kind: its declaration and its constructor (emitters are
/// `f64`: their numbers are converted where particles are written).
pub struct EmitterKind {
    /// The declaration.
    pub spec: &'static Spec,
    /// Makes an instance for a system of a dimension.
    pub make: fn(&Params, usize) -> Result<Emitter, MotesError>,
}

/// Every emitter kind (one).
pub static EMITTERS: &[EmitterKind] = &[EmitterKind {
    spec: &Emitter::SPEC,
    make: Emitter::from_params,
}];

/// Whose deaths an emitter with `per_death > 0` answers.
#[derive(Debug, Clone, PartialEq)]
pub enum DeathSource {
    /// Every particle that dies, but the emitter's own.
    Any,
    /// The particles born of the emitter with this index.
    Emitter(usize),
    /// The particles with these ids (ascending; a scene's particle set).
    Ids(Vec<ParticleId>),
}

impl DeathSource {
    /// Whether a particle with `id`, born of emitter tag `tag` (index + 1,
    /// 0: none), is one of the source's.
    fn holds(&self, id: ParticleId, tag: f64) -> bool {
        match self {
            Self::Any => true,
            Self::Emitter(k) => tag == (*k + 1) as f64,
            Self::Ids(ids) => ids.binary_search(&id).is_ok(),
        }
    }
}

/// How far an emitter has got: the rate births and the bursts it has made.
/// Part of a world's [`State`](crate::State).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Progress {
    /// Rate births made (the `j` of the last one).
    pub born: u64,
    /// Burst events made.
    pub bursts: u64,
}

/// One particle about to be born: where, how fast, how old, how long it lives.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Birth {
    pub x: [f64; 3],
    pub v: [f64; 3],
    /// Age at the end of the step (s).
    pub age: f64,
    /// Lifetime (s; `inf`: immortal).
    pub lifetime: f64,
}

/// A source of particles (see the module's documentation).
#[derive(Debug, Clone)]
pub struct Emitter {
    dim: usize,
    rate: f64,
    start: f64,
    stop: f64,
    /// (time after start (s), count), in time order.
    bursts: Vec<(f64, u64)>,
    period: f64,
    source: Source,
    launch: Launch,
    /// The emitter's own velocity (m/s): the source moves with it from `start`.
    velocity: [f64; 3],
    mass: f64,
    radius: Option<f64>,
    lifetime: Option<Distribution>,
    color: Option<[f64; 3]>,
    per_death: u64,
    death: Option<DeathSource>,
    attributes: Vec<(String, Vec<f64>)>,
    /// The mesh a `points` or `triangles` source still needs.
    needs_mesh: Option<&'static str>,
    /// Keyframes of the source's displacement: (time (s), offset (m)),
    /// times ascending.
    keyframes: Vec<(f64, [f64; 3])>,
}

fn whole(what: &str, x: f64) -> Result<u64, MotesError> {
    if x >= 0.0 && x.fract() == 0.0 && x < 2f64.powi(48) {
        Ok(x as u64)
    } else {
        Err(MotesError::parameter(
            what,
            "must be a whole number from 0 to 2^48",
            x,
        ))
    }
}

fn spread(name: &str) -> Result<Spread, MotesError> {
    Ok(match name {
        "constant" => Spread::Constant,
        "uniform" => Spread::Uniform,
        "normal" => Spread::Normal,
        other => {
            return Err(MotesError::parameter(
                "distribution",
                "must be 'constant', 'uniform' or 'normal'",
                format!("{other:?}"),
            ));
        }
    })
}

const SPREADS: [&str; 3] = ["constant", "uniform", "normal"];

impl Emitter {
    /// The system's dimension the emitter was made for.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Whether it emits on deaths (`per_death > 0`) rather than by rate and bursts.
    pub fn emits_on_death(&self) -> bool {
        self.per_death > 0
    }
    /// Its death source, if it emits on death.
    pub fn death_source(&self) -> Option<&DeathSource> {
        self.death.as_ref()
    }
    /// The initial attribute values it gives (name, values).
    pub fn attributes(&self) -> &[(String, Vec<f64>)] {
        &self.attributes
    }
    /// Whether it gives its particles a radius.
    pub fn sets_radius(&self) -> bool {
        self.radius.is_some()
    }
    /// Whether it gives its particles a colour.
    pub fn sets_color(&self) -> bool {
        self.color.is_some()
    }

    /// The same emitter, giving its particles these initial attribute
    /// values (`name`, one value or `width` values). Built-in attributes
    /// (age, lifetime, radius, colour, hits, emitter, the hit record) are
    /// refused: the emitter's own parameters or the engine set them.
    pub fn with_attributes(
        mut self,
        attributes: Vec<(String, Vec<f64>)>,
    ) -> Result<Self, MotesError> {
        for (name, values) in &attributes {
            check_attribute_name(name)?;
            if BUILT_IN.iter().any(|(b, _)| b == name) {
                return Err(MotesError::parameter(
                    format!("Emitter attribute {name:?}"),
                    "clashes with a built-in attribute (the emitter's own parameters set age, lifetime, radius and color; hits, emitter, hit_time, hit_position and hit_normal are the engine's)",
                    format!("{name:?}"),
                ));
            }
            if values.is_empty() || values.len() > crate::particles::MAX_ATTRIBUTE_WIDTH {
                return Err(MotesError::parameter(
                    format!("Emitter attribute {name:?}"),
                    "must have 1 to 64 values",
                    values.len(),
                ));
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(MotesError::NonFinite {
                    what: format!("Emitter attribute {name:?}"),
                    index: i,
                    value: values[i],
                });
            }
        }
        if let Some(i) =
            (1..attributes.len()).find(|&i| attributes[..i].iter().any(|a| a.0 == attributes[i].0))
        {
            return Err(MotesError::parameter(
                format!("Emitter attribute {:?}", attributes[i].0),
                "is given twice",
                "twice",
            ));
        }
        self.attributes = attributes;
        Ok(self)
    }

    /// The same emitter born from the points `x` (m, `k × dim`, one chosen
    /// uniformly per birth) of a mesh: for `source = "points"`.
    pub fn with_points(mut self, x: &[f64]) -> Result<Self, MotesError> {
        if self.needs_mesh != Some("points") {
            return Err(MotesError::parameter(
                "Emitter mesh points",
                "need source = 'points'",
                "given",
            ));
        }
        self.source = Source::points(x, self.dim)?;
        self.needs_mesh = None;
        Ok(self)
    }

    /// The same emitter born on the triangles `triangles` (vertex indices,
    /// `m × 3`) of the mesh with `vertices` (m, `k × 3`), area-weighted:
    /// for `source = "triangles"` (3-D).
    pub fn with_triangles(
        mut self,
        vertices: &[f64],
        triangles: &[i64],
    ) -> Result<Self, MotesError> {
        if self.needs_mesh != Some("triangles") {
            return Err(MotesError::parameter(
                "Emitter mesh triangles",
                "need source = 'triangles'",
                "given",
            ));
        }
        self.source = Source::triangles(vertices, triangles, self.dim)?;
        self.needs_mesh = None;
        Ok(self)
    }

    /// The same emitter with its source displaced by keyframes: at `times`
    /// (s, ascending) the offsets `positions` (m, `k × dim`), linear between
    /// them and held before the first and after the last (added to the
    /// motion of `velocity`); its velocity, which launches inherit, gains
    /// the slope of the segment it is in.
    pub fn with_keyframes(mut self, times: &[f64], positions: &[f64]) -> Result<Self, MotesError> {
        let d = self.dim;
        if times.is_empty() || positions.len() != times.len() * d {
            return Err(MotesError::Shape {
                what: "Emitter keyframe_positions".into(),
                expected: format!("({}, {d}) like keyframe_times", times.len()),
                got: format!("{} values", positions.len()),
            });
        }
        if let Some(i) = (0..positions.len()).find(|&i| !positions[i].is_finite()) {
            return Err(MotesError::NonFinite {
                what: "Emitter keyframe_positions".into(),
                index: i / d,
                value: positions[i],
            });
        }
        if let Some(k) =
            (0..times.len()).find(|&k| !times[k].is_finite() || (k > 0 && times[k] <= times[k - 1]))
        {
            return Err(MotesError::parameter(
                format!("Emitter keyframe_times[{k}]"),
                "must be finite and above the time before it (times ascend)",
                times[k],
            ));
        }
        self.keyframes = times
            .iter()
            .zip(positions.chunks_exact(d))
            .map(|(&t, p)| {
                let mut x = [0.0; 3];
                x[..d].copy_from_slice(p);
                (t, x)
            })
            .collect();
        Ok(self)
    }

    /// The keyframed offset (m) at `t` (s) and its rate (m/s).
    fn keyframed(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let k = &self.keyframes;
        match k.iter().position(|(tk, _)| *tk > t) {
            None => (k.last().map_or([0.0; 3], |l| l.1), [0.0; 3]),
            Some(0) => (k[0].1, [0.0; 3]),
            Some(i) => {
                let ((t0, a), (t1, b)) = (k[i - 1], k[i]);
                let s = (t - t0) / (t1 - t0);
                let mut x = [0.0; 3];
                let mut v = [0.0; 3];
                for c in 0..3 {
                    x[c] = a[c] + s * (b[c] - a[c]);
                    v[c] = (b[c] - a[c]) / (t1 - t0);
                }
                (x, v)
            }
        }
    }

    /// The mesh a `points` or `triangles` source still needs (`"points"`,
    /// `"triangles"`), if any.
    pub fn needs_mesh(&self) -> Option<&'static str> {
        self.needs_mesh
    }

    /// The same emitter, answering the deaths of `source` (only for an
    /// emitter with `per_death > 0`).
    pub fn on_death_of(mut self, source: DeathSource) -> Result<Self, MotesError> {
        if !self.emits_on_death() {
            return Err(MotesError::parameter(
                "Emitter on_death_of",
                "needs per_death > 0 (the particles born at each death)",
                "per_death = 0",
            ));
        }
        if let DeathSource::Ids(ids) = &source
            && let Some(i) = ids.windows(2).position(|p| p[0] >= p[1])
        {
            return Err(MotesError::parameter(
                format!("Emitter on_death_of ids[{}]", i + 1),
                "must be above the id before it (ids ascend)",
                ids[i + 1].0,
            ));
        }
        self.death = Some(source);
        Ok(self)
    }

    /// Rate births due by time `t` (s): `⌊r (min(t, stop) − start)⌋`.
    fn rate_due(&self, t: f64) -> u64 {
        if self.rate == 0.0 || self.per_death > 0 {
            return 0;
        }
        let span = t.min(self.stop) - self.start;
        if span > 0.0 {
            (self.rate * span).floor() as u64
        } else {
            0
        }
    }

    /// Burst event `e` (in time order): its time (s) and count, if it comes
    /// before `stop`.
    fn burst(&self, e: u64) -> Option<(f64, u64)> {
        let k = self.bursts.len() as u64;
        if k == 0 || (self.period == 0.0 && e >= k) {
            return None;
        }
        let (dt, count) = self.bursts[(e % k) as usize];
        let t = self.start + dt + (e / k) as f64 * self.period;
        (t <= self.stop).then_some((t, count))
    }

    /// The progress of an emitter that has made every birth due before `t`
    /// (s): rate births with `t_j ≤ t`, bursts strictly before `t`. What a
    /// world assumes for an emitter added at `t`, or a checkpoint without
    /// the emitters' progress.
    pub fn progress_at(&self, t: f64) -> Progress {
        let mut bursts = 0;
        while let Some((tb, _)) = self.burst(bursts) {
            if tb >= t {
                break;
            }
            bursts += 1;
        }
        Progress {
            born: self.rate_due(t),
            bursts,
        }
    }

    /// The birth times (s) due by `t1` (s) that `progress` has not made,
    /// rate births first, then bursts, appended to `times`; advances
    /// `progress`.
    pub(crate) fn schedule(&self, progress: &mut Progress, t1: f64, times: &mut Vec<f64>) {
        let due = self.rate_due(t1);
        for j in progress.born + 1..=due {
            times.push(self.start + j as f64 / self.rate);
        }
        progress.born = progress.born.max(due);
        while let Some((tb, count)) = self.burst(progress.bursts) {
            if tb > t1 {
                break;
            }
            times.extend(std::iter::repeat_n(tb, count as usize));
            progress.bursts += 1;
        }
    }

    /// Draws the birth of particle `id` (of emitter `index`, run `seed`)
    /// born at `t_b` (s) in a step ending at `t1` (s): from the source (moved
    /// with the emitter), or about `dead` (the position and velocity of a
    /// particle that died) for emission on death.
    pub(crate) fn draw(
        &self,
        seed: u64,
        index: usize,
        id: ParticleId,
        t_b: f64,
        t1: f64,
        dead: Option<(&[f64], &[f64])>,
    ) -> Birth {
        let d = self.dim;
        let mut draws = Draws::new(seed, index as u64, id);
        let mut b = Birth::default();
        let mut normal = [0.0; 3];
        self.source
            .sample(&mut draws, &mut b.x[..d], &mut normal[..d]);
        let mut moving = [0.0; 3];
        let base = match dead {
            Some((x, v)) => {
                for c in 0..d {
                    b.x[c] += x[c];
                }
                v
            }
            None => {
                let moved = t_b - self.start;
                let (offset, rate) = self.keyframed(t_b);
                for c in 0..d {
                    b.x[c] += self.velocity[c] * moved + offset[c];
                    moving[c] = self.velocity[c] + rate[c];
                }
                &moving[..d]
            }
        };
        self.launch
            .sample(&mut draws, &normal[..d], base, &mut b.v[..d]);
        b.lifetime = match &self.lifetime {
            Some(l) => l.sample(&mut draws),
            None => f64::INFINITY,
        };
        // the rest of the step, ballistically
        let rest = (t1 - t_b).max(0.0);
        if rest > 0.0 {
            for c in 0..d {
                b.x[c] += rest * b.v[c];
            }
        }
        b.age = rest;
        b
    }

    /// Makes sure `p` has the attributes this emitter writes.
    pub(crate) fn prepare<T: Real>(&self, p: &mut ParticleSystem<T>) -> Result<(), MotesError> {
        p.add_attribute(AGE, T::zero())?;
        p.add_attribute(LIFETIME, T::infinity())?;
        p.add_attribute(EMITTER, T::zero())?;
        if self.radius.is_some() {
            p.add_attribute(RADIUS, T::zero())?;
        }
        if self.color.is_some() {
            p.add_attribute_wide(COLOR, &[T::one(); 3])?;
        }
        for (name, values) in &self.attributes {
            let zeros = vec![T::zero(); values.len()];
            p.add_attribute_wide(name, &zeros)?;
        }
        Ok(())
    }

    /// Adds the particles of `births` to `p` as particles of emitter
    /// `index`, at most `room` of them; returns how many were added.
    pub(crate) fn add<T: Real>(
        &self,
        p: &mut ParticleSystem<T>,
        index: usize,
        births: &[Birth],
        room: usize,
    ) -> Result<usize, MotesError> {
        let k = births.len().min(room);
        if k == 0 {
            return Ok(0);
        }
        let d = self.dim;
        let range = p.append_rows(k, T::lit(self.mass), |j, x, v| {
            for c in 0..d {
                x[c] = T::lit(births[j].x[c]);
                v[c] = T::lit(births[j].v[c]);
            }
        })?;
        let fill = |p: &mut ParticleSystem<T>, name: &str, f: &dyn Fn(usize) -> f64| {
            if let Some(a) = p.attribute_mut(name) {
                for (j, a) in a[range.clone()].iter_mut().enumerate() {
                    *a = T::lit(f(j));
                }
            }
        };
        fill(p, AGE, &|j| births[j].age);
        fill(p, LIFETIME, &|j| births[j].lifetime);
        fill(p, EMITTER, &|_| (index + 1) as f64);
        if let Some(r) = self.radius {
            fill(p, RADIUS, &|_| r);
        }
        let mut wide = |name: &str, values: &[f64]| {
            let w = values.len();
            if let Some(a) = p.attribute_mut(name) {
                for row in a[range.start * w..range.end * w].chunks_exact_mut(w) {
                    for (a, &v) in row.iter_mut().zip(values) {
                        *a = T::lit(v);
                    }
                }
            }
        };
        if let Some(c) = self.color {
            wide(COLOR, &c);
        }
        for (name, values) in &self.attributes {
            wide(name, values);
        }
        Ok(k)
    }

    /// Whether a particle that died (`id`, emitter tag `tag`) makes this
    /// emitter (of index `index`) emit. With no source given it answers
    /// every death but those of its own particles (which would feed on
    /// themselves); naming itself makes it answer those too.
    pub(crate) fn answers(&self, index: usize, id: ParticleId, tag: f64) -> bool {
        match &self.death {
            _ if self.per_death == 0 => false,
            None | Some(DeathSource::Any) => tag != (index + 1) as f64,
            Some(source) => source.holds(id, tag),
        }
    }

    /// Particles born at each death it answers.
    pub(crate) fn per_death(&self) -> u64 {
        self.per_death
    }
}

impl Declared for Emitter {
    const SPEC: Spec = Spec {
        name: "Emitter",
        scene_type: "emitter",
        category: Category::Emitter,
        in_scenes: true,
        doc: "A source of particles: a rate (the j-th born at start + j/rate, never drifting) and bursts, from a point, sphere, box, disc or segment that may move, launched in a cone at a speed; with a mass, radius, lifetime, colour and attributes. With per_death > 0 it emits where the particles it answers die, inheriting their velocity.",
        params: &[
            Param::new("rate", ParamKind::Number, "1/s", "particles born per second")
                .default(ParamDefault::Number(0.0))
                .min(0.0),
            Param::new("start", ParamKind::Number, "s", "when emission starts")
                .default(ParamDefault::Number(0.0)),
            Param::new("stop", ParamKind::Number, "s", "when emission stops")
                .default(ParamDefault::Derived("never")),
            Param::new(
                "burst_times",
                ParamKind::PerItem,
                "s",
                "times of bursts after start, ascending, within one period",
            )
            .default(ParamDefault::Derived("no bursts"))
            .min(0.0),
            Param::new(
                "burst_counts",
                ParamKind::PerItem,
                "",
                "particles of each burst (one for all, or one per time)",
            )
            .default(ParamDefault::Number(1.0))
            .min(0.0),
            Param::new(
                "burst_period",
                ParamKind::Number,
                "s",
                "bursts repeat with this period (0: once)",
            )
            .default(ParamDefault::Number(0.0))
            .min(0.0),
            Param::new(
                "source",
                ParamKind::Choice(&[
                    "point",
                    "sphere",
                    "box",
                    "disc",
                    "segment",
                    "points",
                    "triangles",
                ]),
                "",
                "where particles are born: at position, in (or on) a sphere or disc of radius size, in a box of half_extents, on the segment from position to end, at a mesh's points or on its triangles (area-weighted; the mesh is given to add_emitter, or as mesh_points / mesh_vertices and mesh_triangles in scenes)",
            )
            .default(ParamDefault::Choice("point")),
            Param::new(
                "position",
                ParamKind::Vector,
                "m",
                "the point, the centre of the sphere, box or disc, or the segment's start (for emission on death: the offset from the dead particle)",
            )
            .default(ParamDefault::Derived("the origin")),
            Param::new("end", ParamKind::Vector, "m", "the segment's end")
                .default(ParamDefault::Derived("required for a segment")),
            Param::new("size", ParamKind::Number, "m", "radius of the sphere or disc")
                .default(ParamDefault::Number(0.0))
                .min(0.0),
            Param::new("half_extents", ParamKind::Vector, "m", "half the box's sides")
                .default(ParamDefault::Derived("required for a box")),
            Param::new(
                "surface",
                ParamKind::Choice(&["volume", "surface"]),
                "",
                "a sphere's volume or surface",
            )
            .default(ParamDefault::Choice("volume")),
            Param::new("normal", ParamKind::Vector, "", "the disc's normal")
                .default(ParamDefault::Derived("+y")),
            Param::new("direction", ParamKind::Vector, "", "the launch direction")
                .default(ParamDefault::Derived("+y")),
            Param::new(
                "cone",
                ParamKind::Number,
                "rad",
                "half-angle of the cone of launch directions (π: every direction)",
            )
            .default(ParamDefault::Number(0.0))
            .min(0.0)
            .max(std::f64::consts::PI),
            Param::new("speed", ParamKind::Number, "m/s", "mean launch speed")
                .default(ParamDefault::Number(0.0))
                .min(0.0),
            Param::new("speed_spread", ParamKind::Number, "m/s", "spread of the launch speed")
                .default(ParamDefault::Number(0.0))
                .min(0.0),
            Param::new(
                "speed_distribution",
                ParamKind::Choice(&SPREADS),
                "",
                "of the speed: constant, uniform (mean ± spread) or normal (standard deviation spread)",
            )
            .default(ParamDefault::Choice("uniform")),
            Param::new(
                "launch",
                ParamKind::Choice(&["direction", "normal"]),
                "",
                "launch about direction, or about the source's surface normal",
            )
            .default(ParamDefault::Choice("direction")),
            Param::new(
                "inherit",
                ParamKind::Number,
                "",
                "fraction of the emitter's velocity (or the dead particle's) added to the launch",
            )
            .default(ParamDefault::Number(0.0)),
            Param::new(
                "velocity",
                ParamKind::Vector,
                "m/s",
                "the emitter's own velocity: the source moves with it from start",
            )
            .default(ParamDefault::Derived("at rest")),
            Param::new("mass", ParamKind::Number, "kg", "mass of each particle")
                .default(ParamDefault::Number(1.0))
                .min(0.0),
            Param::new("particle_radius", ParamKind::Number, "m", "radius of each particle")
                .default(ParamDefault::Derived("none"))
                .min(0.0),
            Param::new("lifetime", ParamKind::Number, "s", "mean lifetime")
                .default(ParamDefault::Derived("immortal"))
                .min(0.0),
            Param::new("lifetime_spread", ParamKind::Number, "s", "spread of the lifetime")
                .default(ParamDefault::Number(0.0))
                .min(0.0),
            Param::new(
                "lifetime_distribution",
                ParamKind::Choice(&SPREADS),
                "",
                "of the lifetime: constant, uniform (mean ± spread) or normal (standard deviation spread, at most the mean)",
            )
            .default(ParamDefault::Choice("constant")),
            Param::new("color", ParamKind::PerItem, "", "RGB colour of each particle, in [0, 1]")
                .default(ParamDefault::Derived("none"))
                .min(0.0)
                .max(1.0),
            Param::new(
                "per_death",
                ParamKind::Number,
                "",
                "particles born where each particle it answers dies (0: emits by rate and bursts)",
            )
            .default(ParamDefault::Number(0.0))
            .min(0.0),
        ],
    };

    fn from_params(p: &Params, dim: usize) -> Result<Self, MotesError> {
        use crate::math::check_dim;
        let vector = |name: &str, default: &[f64]| -> Result<Vec<f64>, MotesError> {
            match p.numbers::<f64>(name) {
                Some(v) => {
                    check_dim(&format!("Emitter {name}"), v.len(), dim)?;
                    Ok(v)
                }
                None => Ok(default[..dim].to_vec()),
            }
        };
        let up = [0.0, 1.0, 0.0];
        let zero = [0.0; 3];
        let rate: f64 = p.number("rate");
        let start: f64 = p.number("start");
        let stop = p.get("stop");
        let stop = match stop {
            crate::kinds::Value::Number(s) => *s,
            _ => f64::INFINITY,
        };
        if stop < start {
            return Err(MotesError::parameter(
                "Emitter stop",
                format!("must not be before start ({start})"),
                stop,
            ));
        }
        // bursts
        let times = p.numbers::<f64>("burst_times").unwrap_or_default();
        let counts = p.numbers::<f64>("burst_counts").unwrap_or_default();
        if counts.len() != 1 && counts.len() != times.len() {
            return Err(MotesError::Shape {
                what: "Emitter burst_counts".into(),
                expected: format!("one value or ({},) like burst_times", times.len()),
                got: format!("({},)", counts.len()),
            });
        }
        let mut bursts = Vec::new();
        for (k, &t) in times.iter().enumerate() {
            let c = whole(
                &format!("Emitter burst_counts[{k}]"),
                counts[if counts.len() == 1 { 0 } else { k }],
            )?;
            if k > 0 && t < times[k - 1] {
                return Err(MotesError::parameter(
                    format!("Emitter burst_times[{k}]"),
                    "must not be before the time before it (times ascend)",
                    t,
                ));
            }
            bursts.push((t, c));
        }
        let period: f64 = p.number("burst_period");
        if period > 0.0
            && let (Some(first), Some(last)) = (times.first(), times.last())
            && last - first >= period
        {
            return Err(MotesError::parameter(
                "Emitter burst_period",
                format!("must exceed the span of burst_times ({})", last - first),
                period,
            ));
        }
        // where
        let position = vector("position", &zero)?;
        let size: f64 = p.number("size");
        let needs_mesh = match p.choice("source") {
            "points" => Some("points"),
            "triangles" => Some("triangles"),
            _ => None,
        };
        let source = match p.choice("source") {
            // the mesh comes later (with_points, with_triangles)
            "points" | "triangles" => Source::point(&position)?,
            "point" => Source::point(&position)?,
            "sphere" => Source::sphere(&position, size, p.choice("surface") == "surface")?,
            "box" => {
                let h = p.numbers::<f64>("half_extents").ok_or_else(|| {
                    MotesError::parameter(
                        "Emitter half_extents",
                        "is required for a box source",
                        "nothing",
                    )
                })?;
                check_dim("Emitter half_extents", h.len(), dim)?;
                Source::cuboid(&position, &h)?
            }
            "disc" => Source::disc(&position, &vector("normal", &up)?, size)?,
            _ => {
                let end = p.numbers::<f64>("end").ok_or_else(|| {
                    MotesError::parameter(
                        "Emitter end",
                        "is required for a segment source",
                        "nothing",
                    )
                })?;
                check_dim("Emitter end", end.len(), dim)?;
                Source::segment(&position, &end)?
            }
        };
        // how fast
        let speed = Distribution::new(
            "Emitter speed",
            p.number("speed"),
            p.number("speed_spread"),
            spread(p.choice("speed_distribution"))?,
            false,
        )?;
        let launch = Launch::new(
            &vector("direction", &up)?,
            p.number("cone"),
            speed,
            p.choice("launch") == "normal",
            p.number("inherit"),
        )?;
        let mut velocity = [0.0; 3];
        velocity[..dim].copy_from_slice(&vector("velocity", &zero)?);
        // what
        let mass: f64 = p.number("mass");
        if !(mass >= f64::MIN_POSITIVE && mass.is_finite()) {
            return Err(MotesError::parameter(
                "Emitter mass",
                "must be positive",
                mass,
            ));
        }
        let radius = match p.get("particle_radius") {
            crate::kinds::Value::Number(r) => Some(*r),
            _ => None,
        };
        let lifetime_spread: f64 = p.number("lifetime_spread");
        let kind = spread(p.choice("lifetime_distribution"))?;
        let lifetime = match p.get("lifetime") {
            crate::kinds::Value::Number(l) => {
                if !(*l > 0.0) {
                    return Err(MotesError::parameter(
                        "Emitter lifetime",
                        "must be positive",
                        *l,
                    ));
                }
                if kind == Spread::Constant && lifetime_spread > 0.0 {
                    return Err(MotesError::parameter(
                        "Emitter lifetime_spread",
                        "needs lifetime_distribution 'uniform' or 'normal'",
                        lifetime_spread,
                    ));
                }
                Some(Distribution::new(
                    "Emitter lifetime",
                    *l,
                    lifetime_spread,
                    kind,
                    true,
                )?)
            }
            _ => None,
        };
        let color = match p.numbers::<f64>("color") {
            None => None,
            Some(c) if c.len() == 3 => Some([c[0], c[1], c[2]]),
            Some(c) => {
                return Err(MotesError::Shape {
                    what: "Emitter color".into(),
                    expected: "(3,) (red, green, blue)".into(),
                    got: format!("({},)", c.len()),
                });
            }
        };
        let per_death = whole("Emitter per_death", p.number("per_death"))?;
        if per_death > 0 && (rate > 0.0 || !bursts.is_empty()) {
            return Err(MotesError::parameter(
                "Emitter per_death",
                "emits on death: give it no rate and no bursts",
                per_death,
            ));
        }
        Ok(Self {
            dim,
            rate,
            start,
            stop,
            bursts,
            period,
            source,
            launch,
            velocity,
            mass,
            radius,
            lifetime,
            color,
            per_death,
            death: None,
            attributes: Vec::new(),
            needs_mesh,
            keyframes: Vec::new(),
        })
    }
}
