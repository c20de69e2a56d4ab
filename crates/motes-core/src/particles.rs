//! The particle store: structure-of-arrays columns (positions, velocities,
//! masses, inverse masses, named attributes), a stable id per particle, and
//! insertion and removal that keep the survivors' order.

use std::fmt;
use std::ops::Range;

use motes_ode::Real;

use crate::MotesError;
use crate::math::check_finite;

/// Masses for [`ParticleSystem::add_particles`]: one for all, or one each.
#[derive(Clone, Copy, Debug)]
pub enum Masses<'a, T> {
    /// The same mass (kg) for every new particle.
    Uniform(T),
    /// One mass (kg) per new particle.
    PerParticle(&'a [T]),
}

/// A particle's stable name: given when it is added, never reused, kept
/// while other particles come and go (its *index*, the row it occupies,
/// changes when particles before it are removed).
///
/// Ids grow in the order particles are added, and removal keeps the
/// survivors' order, so the ids of a system are always sorted: finding a
/// particle by id is a binary search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ParticleId(pub u64);

impl fmt::Display for ParticleId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{}", self.0)
    }
}

/// Where each particle went when particles were removed: `new_index(i)` is
/// the index that the particle at index `i` before the removal has after
/// it, or `None` if it was removed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    new: Vec<u32>,
}

impl Remap {
    const GONE: u32 = u32::MAX;

    /// The index after the change of the particle at `old` before it.
    pub fn new_index(&self, old: usize) -> Option<usize> {
        match self.new.get(old) {
            Some(&i) if i != Self::GONE => Some(i as usize),
            _ => None,
        }
    }
    /// How many particles there were before the change.
    pub fn old_len(&self) -> usize {
        self.new.len()
    }
    /// How many particles were removed.
    pub fn removed(&self) -> usize {
        self.new.iter().filter(|&&i| i == Self::GONE).count()
    }
}

/// A named per-particle column of `width` values a particle (age,
/// lifetime, radius, colour, …), in the units its name documents.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Attribute<T> {
    name: String,
    /// Values per particle (1 for a scalar, 3 for a colour).
    width: usize,
    /// `n × width`, row-major.
    values: Vec<T>,
    /// The values new particles get, `width`.
    default: Vec<T>,
}

/// The attributes of some particles, read-only: what forces see
/// ([`ParticleView::attributes`]). The attribute [`HITS`], which colliders
/// write during a step, is not among them.
#[derive(Debug, Clone, Copy)]
pub struct Attributes<'a, T> {
    /// The columns, in up to three runs (the store's list less [`HITS`],
    /// and less [`AGE`] where a kernel keeps the ages itself).
    runs: [&'a [Attribute<T>]; 3],
    /// The first particle of the view and how many it holds.
    start: usize,
    len: usize,
    /// The ages of the view's particles (s), `len`, where the living fused
    /// kernel holds them in its block scratch (see [`Self::with_age`]).
    age: Option<&'a [T]>,
}

impl<'a, T> Attributes<'a, T> {
    /// No attributes at all (a view made by hand).
    pub fn none() -> Self {
        Self {
            runs: [&[], &[], &[]],
            start: 0,
            len: 0,
            age: None,
        }
    }

    fn find(&self, name: &str) -> Option<&'a Attribute<T>> {
        self.runs
            .iter()
            .flat_map(|r| r.iter())
            .find(|a| a.name == name)
    }

    /// The values of attribute `name` of the view's particles, `len × width`.
    pub fn get(&self, name: &str) -> Option<&'a [T]> {
        if let (Some(age), AGE) = (self.age, name) {
            return Some(age);
        }
        self.find(name).map(|a| {
            let w = a.width;
            &a.values[self.start * w..(self.start + self.len) * w]
        })
    }

    /// The number of values a particle of attribute `name` has.
    pub fn width(&self, name: &str) -> Option<usize> {
        if self.age.is_some() && name == AGE {
            return Some(1);
        }
        self.find(name).map(|a| a.width)
    }

    pub(crate) fn slice(&self, start: usize, end: usize) -> Self {
        Self {
            runs: self.runs,
            start: self.start + start,
            len: end - start,
            age: self.age.map(|a| &a[start..end]),
        }
    }

    /// The view with the ages (s, one per particle of the view) read from
    /// `age` instead of the store: the living fused kernel advances them
    /// in its block scratch, step by step.
    pub(crate) fn with_age<'b>(&self, age: Option<&'b [T]>) -> Attributes<'b, T>
    where
        'a: 'b,
    {
        debug_assert!(age.is_none_or(|a| a.len() == self.len));
        Attributes {
            runs: self.runs,
            start: self.start,
            len: self.len,
            age: age.or(self.age),
        }
    }
}

/// `n` point masses in 2-D or 3-D, stored as whole arrays (structure of
/// arrays). Vector quantities are `n × dim` row-major: particle `i` owns
/// `[i*dim, (i+1)*dim)`.
///
/// A pinned particle has inverse mass `w = 0`: no force moves it, and its
/// velocity is held at zero.
///
/// Every particle has a [`ParticleId`]; [`add_particles`](Self::add_particles)
/// and [`remove_particles`](Self::remove_particles) bump the
/// [`epoch`](Self::epoch), which tells the force objects that name particles
/// (springs, the mouse spring) to find theirs again by id.
#[derive(Debug, Clone)]
pub struct ParticleSystem<T: Real> {
    dim: usize,
    /// Positions `x` (m), `n × dim`.
    x: Vec<T>,
    /// Velocities `v` (m/s), `n × dim`.
    v: Vec<T>,
    /// Force accumulators `f` (N), `n × dim`; hold the forces of the last
    /// derivative evaluation. Allocated on first use: the fused kernel keeps
    /// its accumulators on the stack and never needs them.
    f: Vec<T>,
    /// Masses `m` (kg), `n`.
    m: Vec<T>,
    /// Inverse masses `w = 1/m` (1/kg), `n`; 0 for pinned particles.
    w: Vec<T>,
    /// Simulation time `t` (s).
    t: T,
    /// The particles' ids, ascending.
    ids: Vec<ParticleId>,
    /// The id the next particle added gets.
    next_id: u64,
    /// Bumped by every insertion or removal.
    epoch: u64,
    /// Named per-particle columns, in the order they were added.
    attributes: Vec<Attribute<T>>,
}

/// The name of the attribute that holds each particle's radius (m), which
/// colliders keep off their surfaces; without it particles are points.
pub const RADIUS: &str = "radius";
/// The attribute of each particle's age (s): advanced by `dt` every step
/// of a world that retires particles.
pub const AGE: &str = "age";
/// The attribute of each particle's lifetime (s; `inf`: immortal): it dies
/// at the end of the step in which its age reaches it.
pub const LIFETIME: &str = "lifetime";
/// The attribute of each particle's colour (RGB in [0, 1], width 3).
pub const COLOR: &str = "color";
/// The attribute counting each particle's impacts on colliders (bounces;
/// resting contact is no impact); `inf` marks a particle a collider killed.
pub const HITS: &str = "hits";
/// The attribute naming the emitter that made each particle: its index
/// plus one (0: not born of an emitter).
pub const EMITTER: &str = "emitter";
/// The attribute of the time (s) of each particle's last hit on a
/// collider that records hits (`record_hits`): the time of impact within
/// the step for continuous detection, the end of the step for discrete;
/// `-inf` before any hit.
pub const HIT_TIME: &str = "hit_time";
/// The attribute of each particle's position (m, width `dim`) at its last
/// recorded hit: its centre on the surface grown by its radius; zeros
/// before any hit.
pub const HIT_POSITION: &str = "hit_position";
/// The attribute of the shape's outward unit normal (width `dim`) at each
/// particle's last recorded hit; zeros before any hit.
pub const HIT_NORMAL: &str = "hit_normal";

/// The width [`BUILT_IN`] gives an attribute that has as many values as
/// the system has dimensions (2 or 3).
pub const DIM_WIDE: usize = 0;

/// The built-in attributes and their widths ([`DIM_WIDE`]: the system's
/// dimension): a user attribute of one of these names must have that width.
pub const BUILT_IN: &[(&str, usize)] = &[
    (AGE, 1),
    (LIFETIME, 1),
    (RADIUS, 1),
    (COLOR, 3),
    (HITS, 1),
    (EMITTER, 1),
    (HIT_TIME, 1),
    (HIT_POSITION, DIM_WIDE),
    (HIT_NORMAL, DIM_WIDE),
];

/// The width a built-in attribute `name` has in a `dim`-dimensional
/// system, if it is one.
pub fn built_in_width(name: &str, dim: usize) -> Option<usize> {
    BUILT_IN
        .iter()
        .find(|(b, _)| *b == name)
        .map(|&(_, w)| if w == DIM_WIDE { dim } else { w })
}

/// The most values a particle an attribute may have.
pub const MAX_ATTRIBUTE_WIDTH: usize = 64;

/// Checks an attribute name: `[a-z][a-z0-9_]{0,63}`.
pub fn check_attribute_name(name: &str) -> Result<(), MotesError> {
    let mut chars = name.chars();
    let ok = name.len() <= 64
        && chars.next().is_some_and(|c| c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(MotesError::parameter(
            "attribute name",
            "must match [a-z][a-z0-9_]{0,63}",
            format!("{name:?}"),
        ))
    }
}

/// Every column of the store, positions and velocities writable: what
/// integrators and colliders work on.
pub(crate) struct Columns<'a, T> {
    /// Spatial dimension, 2 or 3.
    pub dim: usize,
    /// Positions (m), `n × dim`.
    pub x: &'a mut [T],
    /// Velocities (m/s), `n × dim`.
    pub v: &'a mut [T],
    /// Force accumulators of the last evaluation (N), `n × dim`.
    pub f: &'a [T],
    /// Masses (kg), `n`.
    pub m: &'a [T],
    /// Inverse masses (1/kg), `n`.
    pub w: &'a [T],
    /// Ids, `n`.
    pub ids: &'a [ParticleId],
    /// Radii (m), `n`, when the store has a [`RADIUS`] attribute.
    pub radius: Option<&'a [T]>,
    /// Impact counts, `n`, writable, when the store has a [`HITS`] attribute.
    pub hits: Option<&'a mut [T]>,
    /// Every other attribute, read-only.
    pub attributes: Attributes<'a, T>,
}

impl<'a, T> Columns<'a, T> {
    /// Positions, velocities and impact counts to write, inverse masses
    /// and forces to read, for
    /// [`particle_chunks`](crate::parallel::particle_chunks).
    pub fn rows(self) -> crate::parallel::Rows<'a, T> {
        crate::parallel::Rows {
            dim: self.dim,
            x: self.x,
            v: self.v,
            c: self.hits,
            a: (self.w, 1),
            b: (self.f, self.dim),
        }
    }
}

/// The columns of the hit record, out of the store while the Collide stage
/// writes them ([`ParticleSystem::take_hit_columns`]).
pub(crate) struct HitColumns<T> {
    /// Times of the last hit (s), `n`.
    pub time: Vec<T>,
    /// Positions at the last hit (m), `n × dim`.
    pub position: Vec<T>,
    /// Outward unit normals at the last hit, `n × dim`.
    pub normal: Vec<T>,
}

/// The columns the living fused kernel works on: positions, velocities,
/// ages and impact counts writable (the ages and counts apart from the
/// other attributes, which forces read), everything else read-only.
pub(crate) struct LivingColumns<'a, T> {
    /// Spatial dimension, 2 or 3.
    pub dim: usize,
    /// Positions (m), `n × dim`.
    pub x: &'a mut [T],
    /// Velocities (m/s), `n × dim`.
    pub v: &'a mut [T],
    /// Masses (kg), `n`.
    pub m: &'a [T],
    /// Inverse masses (1/kg), `n`.
    pub w: &'a [T],
    /// Ids, `n`.
    pub ids: &'a [ParticleId],
    /// Radii (m), `n`, when the store has a [`RADIUS`] attribute.
    pub radius: Option<&'a [T]>,
    /// Lifetimes (s), `n`, when the store has a [`LIFETIME`] attribute.
    pub lifetime: Option<&'a [T]>,
    /// Ages (s), `n`, writable, when the store has an [`AGE`] attribute.
    pub age: Option<&'a mut [T]>,
    /// Impact counts, `n`, writable, when the store has a [`HITS`] attribute.
    pub hits: Option<&'a mut [T]>,
    /// Every other attribute, read-only (the ages are given to forces from
    /// the kernel's scratch, [`Attributes::with_age`]).
    pub attributes: Attributes<'a, T>,
}

/// A read-only view of the particle state that force objects see.
#[derive(Debug, Clone, Copy)]
pub struct ParticleView<'a, T> {
    /// Spatial dimension, 2 or 3.
    pub dim: usize,
    /// Positions (m), `n × dim`.
    pub x: &'a [T],
    /// Velocities (m/s), `n × dim`.
    pub v: &'a [T],
    /// Masses (kg), `n`.
    pub m: &'a [T],
    /// Inverse masses (1/kg), `n`; 0 for pinned particles.
    pub w: &'a [T],
    /// The particles' ids, ascending, `n`.
    pub ids: &'a [ParticleId],
    /// The particles' attributes (by name; [`HITS`] is not among them).
    pub attributes: Attributes<'a, T>,
}

impl<'a, T> ParticleView<'a, T> {
    /// The particles `start..end` as a view of their own.
    pub fn slice(&self, start: usize, end: usize) -> ParticleView<'a, T> {
        let d = self.dim;
        ParticleView {
            dim: d,
            x: &self.x[start * d..end * d],
            v: &self.v[start * d..end * d],
            m: &self.m[start..end],
            w: &self.w[start..end],
            ids: &self.ids[start..end],
            attributes: self.attributes.slice(start, end),
        }
    }

    /// The values of attribute `name` of the view's particles (`n × width`).
    pub fn attribute(&self, name: &str) -> Option<&'a [T]> {
        self.attributes.get(name)
    }

    /// The index of the particle with id `id`, if it is in the view.
    pub fn index_of(&self, id: ParticleId) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.m.len()
    }
    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }
}

impl<T: Real> ParticleSystem<T> {
    /// An empty system in `dim` = 2 or 3 dimensions, at t = 0.
    pub fn new(dim: usize) -> Result<Self, MotesError> {
        if dim != 2 && dim != 3 {
            return Err(MotesError::InvalidDimension { dim });
        }
        Ok(Self {
            dim,
            x: Vec::new(),
            v: Vec::new(),
            f: Vec::new(),
            m: Vec::new(),
            w: Vec::new(),
            t: T::zero(),
            ids: Vec::new(),
            next_id: 0,
            epoch: 0,
            attributes: Vec::new(),
        })
    }

    /// The particles' ids, ascending, `n`.
    pub fn ids(&self) -> &[ParticleId] {
        &self.ids
    }
    /// The index of the particle with id `id`, if it is still here.
    pub fn index_of(&self, id: ParticleId) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }
    /// The id the next particle added will get.
    pub fn next_id(&self) -> ParticleId {
        ParticleId(self.next_id)
    }
    /// Counts insertions and removals: anything bound to particle indices
    /// must find its particles again by id when this changed.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// Spatial dimension, 2 or 3.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.m.len()
    }
    /// Whether the system has no particles.
    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }
    /// Simulation time (s).
    pub fn time(&self) -> T {
        self.t
    }
    /// Sets the simulation time (s).
    pub fn set_time(&mut self, t: T) {
        self.t = t;
    }
    /// Positions (m), `n × dim`.
    pub fn positions(&self) -> &[T] {
        &self.x
    }
    /// Velocities (m/s), `n × dim`.
    pub fn velocities(&self) -> &[T] {
        &self.v
    }
    /// Force accumulators (N) of the last derivative evaluation, `n × dim`
    /// (empty before the first one); [`World::compute_forces`](crate::World::compute_forces)
    /// is how users read forces.
    pub(crate) fn forces(&self) -> &[T] {
        &self.f
    }
    /// Masses (kg), `n`.
    pub fn masses(&self) -> &[T] {
        &self.m
    }
    /// Inverse masses (1/kg), `n`; 0 for pinned particles.
    pub fn inv_masses(&self) -> &[T] {
        &self.w
    }
    /// Whether particle `i` is pinned.
    pub fn is_pinned(&self, i: usize) -> bool {
        self.w[i] == T::zero()
    }

    /// The read-only view force objects see.
    pub fn view(&self) -> ParticleView<'_, T> {
        ParticleView {
            dim: self.dim,
            x: &self.x,
            v: &self.v,
            m: &self.m,
            w: &self.w,
            ids: &self.ids,
            attributes: attributes_view(&self.attributes, self.m.len()),
        }
    }

    /// Sizes the force accumulators to the particles (allocates only when
    /// the count changed since the last evaluation).
    fn ensure_forces(&mut self) {
        if self.f.len() != self.x.len() {
            self.f.clear();
            self.f.resize(self.x.len(), T::zero());
        }
    }

    /// The view plus the force accumulators, for summing forces.
    pub(crate) fn view_and_forces(&mut self) -> (ParticleView<'_, T>, &mut [T]) {
        self.ensure_forces();
        (
            ParticleView {
                dim: self.dim,
                x: &self.x,
                v: &self.v,
                m: &self.m,
                w: &self.w,
                ids: &self.ids,
                attributes: attributes_view(&self.attributes, self.m.len()),
            },
            &mut self.f,
        )
    }

    /// Every column at once, positions and velocities writable, for
    /// integrators and colliders. The force accumulators are sized to the
    /// particles when `with_forces` (the fused kernel keeps its own on the
    /// stack and leaves them unallocated: 24 bytes a particle in 3-D f64).
    pub(crate) fn columns_mut(&mut self, with_forces: bool) -> Columns<'_, T> {
        if with_forces {
            self.ensure_forces();
        }
        let n = self.m.len();
        // the hits column is written by colliders; the others are read
        let (before, hits, after) = match self.attributes.iter().position(|a| a.name == HITS) {
            Some(h) => {
                let (before, rest) = self.attributes.split_at_mut(h);
                let (hits, after) = rest.split_first_mut().expect("at h");
                (&*before, Some(&mut hits.values[..]), &*after)
            }
            None => (&self.attributes[..], None, &[][..]),
        };
        let attributes = Attributes {
            runs: [before, after, &[]],
            start: 0,
            len: n,
            age: None,
        };
        let radius = attributes.get(RADIUS);
        Columns {
            dim: self.dim,
            x: &mut self.x,
            v: &mut self.v,
            f: &self.f,
            m: &self.m,
            w: &self.w,
            ids: &self.ids,
            radius,
            hits,
            attributes,
        }
    }

    /// The columns of the living fused kernel ([`LivingColumns`]).
    pub(crate) fn living_columns_mut(&mut self) -> LivingColumns<'_, T> {
        let n = self.m.len();
        // cut the attribute list around the ages and the impact counts
        let mut cuts: [Option<usize>; 2] = [
            self.attributes.iter().position(|a| a.name == AGE),
            self.attributes.iter().position(|a| a.name == HITS),
        ];
        cuts.sort_unstable_by_key(|c| c.unwrap_or(usize::MAX));
        let mut rest = &mut self.attributes[..];
        let mut runs: [&[Attribute<T>]; 3] = [&[], &[], &[]];
        let (mut age, mut hits) = (None, None);
        let mut taken = 0;
        for (k, cut) in cuts.iter().enumerate() {
            let Some(c) = *cut else { break };
            let (before, after) = std::mem::take(&mut rest).split_at_mut(c - taken);
            let (column, after) = after.split_first_mut().expect("at the cut");
            runs[k] = before;
            taken = c + 1;
            rest = after;
            match column.name.as_str() {
                AGE => age = Some(&mut column.values[..]),
                _ => hits = Some(&mut column.values[..]),
            }
        }
        let last = cuts.iter().filter(|c| c.is_some()).count();
        runs[last] = rest;
        let attributes = Attributes {
            runs,
            start: 0,
            len: n,
            age: None,
        };
        LivingColumns {
            dim: self.dim,
            x: &mut self.x,
            v: &mut self.v,
            m: &self.m,
            w: &self.w,
            ids: &self.ids,
            radius: attributes.get(RADIUS),
            lifetime: attributes.get(LIFETIME),
            age,
            hits,
            attributes,
        }
    }

    /// Swaps the values of attribute `name` (when the store has it) with
    /// `values`, which must have their length.
    pub(crate) fn swap_attribute(&mut self, name: &str, values: &mut Vec<T>) {
        if let Some(a) = self.attributes.iter_mut().find(|a| a.name == name) {
            assert!(values.len() == a.values.len());
            std::mem::swap(&mut a.values, values);
        }
    }

    /// Moves the columns of the hit record ([`HIT_TIME`], [`HIT_POSITION`],
    /// [`HIT_NORMAL`]) out of the store, when it has all three, so that the
    /// Collide stage writes them beside the columns of
    /// [`columns_mut`](Self::columns_mut); [`put_hit_columns`](Self::put_hit_columns)
    /// puts them back. Nothing is allocated or copied.
    pub(crate) fn take_hit_columns(&mut self) -> Option<HitColumns<T>> {
        let at = |name: &str| self.attributes.iter().position(|a| a.name == name);
        let (t, p, n) = (at(HIT_TIME)?, at(HIT_POSITION)?, at(HIT_NORMAL)?);
        let mut take = |i: usize| std::mem::take(&mut self.attributes[i].values);
        Some(HitColumns {
            time: take(t),
            position: take(p),
            normal: take(n),
        })
    }

    /// Puts back the columns [`take_hit_columns`](Self::take_hit_columns)
    /// took.
    pub(crate) fn put_hit_columns(&mut self, columns: HitColumns<T>) {
        let HitColumns {
            time,
            position,
            normal,
        } = columns;
        let mut columns = [Some(time), Some(position), Some(normal)];
        for a in &mut self.attributes {
            let k = match a.name.as_str() {
                HIT_TIME => 0,
                HIT_POSITION => 1,
                HIT_NORMAL => 2,
                _ => continue,
            };
            if let Some(values) = columns[k].take() {
                a.values = values;
            }
        }
    }

    /// Drops every particle from index `n` on and gives the next particle
    /// added the id `next_id` again: undoes an append of rows (a living
    /// fused call that was stopped). Nothing is freed.
    pub(crate) fn truncate_rows(&mut self, n: usize, next_id: ParticleId) {
        let d = self.dim;
        self.x.truncate(n * d);
        self.v.truncate(n * d);
        self.f.truncate(n * d);
        self.m.truncate(n);
        self.w.truncate(n);
        self.ids.truncate(n);
        for a in &mut self.attributes {
            a.values.truncate(n * a.width);
        }
        self.next_id = next_id.0;
        self.epoch += 1;
    }

    /// Swaps the positions and velocities with `x` and `v`, which must
    /// have their lengths (`n × dim` each).
    pub(crate) fn swap_motion(&mut self, x: &mut Vec<T>, v: &mut Vec<T>) {
        assert!(x.len() == self.x.len() && v.len() == self.v.len());
        std::mem::swap(&mut self.x, x);
        std::mem::swap(&mut self.v, v);
    }

    fn check_rows(&self, what: &str, a: &[T], rows: Option<usize>) -> Result<usize, MotesError> {
        let d = self.dim;
        let ok = a.len().is_multiple_of(d) && rows.is_none_or(|r| a.len() == r * d);
        if !ok {
            let expected = match rows {
                Some(r) => format!("({r}, {d})"),
                None => format!("(n, {d})"),
            };
            return Err(MotesError::Shape {
                what: what.to_owned(),
                expected,
                got: format!("{} values", a.len()),
            });
        }
        check_finite(what, a, d)?;
        Ok(a.len() / d)
    }

    /// Adds particles at positions `x` (m, `k × dim`) with velocities `v`
    /// (m/s, `k × dim`, zero when `None`) and masses (kg). Returns the new
    /// particles' indices. Nothing is added when anything is invalid.
    pub fn add_particles(
        &mut self,
        x: &[T],
        v: Option<&[T]>,
        masses: Masses<'_, T>,
    ) -> Result<Range<usize>, MotesError> {
        let k = self.check_rows("positions", x, None)?;
        if let Some(v) = v {
            self.check_rows("velocities", v, Some(k))?;
        }
        let bad_mass = |i: usize, m: T| MotesError::NonPositiveMass {
            index: i,
            value: m.to_f64_lossy(),
        };
        match masses {
            Masses::Uniform(m) => {
                if !valid_mass(m) {
                    return Err(bad_mass(0, m));
                }
            }
            Masses::PerParticle(ms) => {
                if ms.len() != k {
                    return Err(MotesError::Shape {
                        what: "masses".into(),
                        expected: format!("({k},) or a scalar"),
                        got: format!("({},)", ms.len()),
                    });
                }
                if let Some(i) = ms.iter().position(|&m| !valid_mass(m)) {
                    return Err(bad_mass(i, ms[i]));
                }
            }
        }
        // all checked: make room (failing cleanly, nothing changed), then append
        let start = self.len();
        self.reserve(k)?;
        self.x.extend_from_slice(x);
        match v {
            Some(v) => self.v.extend_from_slice(v),
            None => self.v.resize(self.x.len(), T::zero()),
        }
        match masses {
            Masses::Uniform(m) => self.m.resize(start + k, m),
            Masses::PerParticle(ms) => self.m.extend_from_slice(ms),
        }
        self.w.extend(self.m[start..].iter().map(|&m| T::one() / m));
        Ok(self.give_ids_and_defaults(start, k))
    }

    /// The last of an insertion of `k` rows from `start`, whose motion and
    /// masses are written: their ids, their attributes at the defaults, and
    /// a new epoch.
    fn give_ids_and_defaults(&mut self, start: usize, k: usize) -> Range<usize> {
        self.ids
            .extend((self.next_id..self.next_id + k as u64).map(ParticleId));
        self.next_id += k as u64;
        for a in &mut self.attributes {
            if a.width == 1 {
                a.values.resize(start + k, a.default[0]);
            } else {
                for _ in 0..k {
                    a.values.extend_from_slice(&a.default);
                }
            }
        }
        self.epoch += 1;
        start..start + k
    }

    /// Appends `k` particles of mass `mass` (kg), positions and velocities
    /// written by `fill(j, x, v)` for the `j`-th, attributes at their
    /// defaults: what emitters call (no per-call allocation once the
    /// columns have grown). Refused, nothing added, when a value is not
    /// finite.
    pub(crate) fn append_rows(
        &mut self,
        k: usize,
        mass: T,
        mut fill: impl FnMut(usize, &mut [T], &mut [T]),
    ) -> Result<Range<usize>, MotesError> {
        if !valid_mass(mass) {
            return Err(MotesError::NonPositiveMass {
                index: 0,
                value: mass.to_f64_lossy(),
            });
        }
        let start = self.len();
        self.reserve(k)?;
        let d = self.dim;
        self.x.resize((start + k) * d, T::zero());
        self.v.resize((start + k) * d, T::zero());
        for j in 0..k {
            let r = (start + j) * d..(start + j + 1) * d;
            fill(j, &mut self.x[r.clone()], &mut self.v[r]);
        }
        if let Err(e) = check_finite("born positions", &self.x[start * d..], d)
            .and_then(|_| check_finite("born velocities", &self.v[start * d..], d))
        {
            self.x.truncate(start * d);
            self.v.truncate(start * d);
            return Err(e);
        }
        self.m.resize(start + k, mass);
        self.w.resize(start + k, T::one() / mass);
        Ok(self.give_ids_and_defaults(start, k))
    }

    /// Becomes `src`, keeping this store's buffers wherever they can hold
    /// `src`'s columns (copied in) and taking `src`'s where they cannot
    /// (moved, no copy): restoring a saved state therefore keeps the room a
    /// living population grew, so the births after it append in place
    /// instead of moving every column to a larger buffer. Allocates
    /// nothing.
    pub(crate) fn assign_from(&mut self, mut src: Self) {
        fn column<T: Copy>(dst: &mut Vec<T>, src: &mut Vec<T>) {
            if dst.capacity() >= src.len() {
                dst.clear();
                dst.extend_from_slice(src);
            } else {
                std::mem::swap(dst, src);
            }
        }
        column(&mut self.x, &mut src.x);
        column(&mut self.v, &mut src.v);
        column(&mut self.f, &mut src.f);
        column(&mut self.m, &mut src.m);
        column(&mut self.w, &mut src.w);
        column(&mut self.ids, &mut src.ids);
        let same_columns = self.attributes.len() == src.attributes.len()
            && self
                .attributes
                .iter()
                .zip(&src.attributes)
                .all(|(a, b)| a.name == b.name && a.width == b.width);
        if same_columns {
            for (a, b) in self.attributes.iter_mut().zip(&mut src.attributes) {
                column(&mut a.values, &mut b.values);
                std::mem::swap(&mut a.default, &mut b.default);
            }
        } else {
            std::mem::swap(&mut self.attributes, &mut src.attributes);
        }
        self.dim = src.dim;
        self.t = src.t;
        self.next_id = src.next_id;
        self.epoch = src.epoch;
    }

    /// Makes room for `k` more particles in every per-particle column, or
    /// fails with [`MotesError::OutOfMemory`] leaving the store as it was.
    fn reserve(&mut self, k: usize) -> Result<(), MotesError> {
        let d = self.dim;
        let len = self.len();
        let fail = |what: &str| {
            let values = (len as u128 + k as u128) * d as u128;
            MotesError::out_of_memory::<T>(format!("adding {k} particles ({what})"), values)
        };
        let vals = k.checked_mul(d).ok_or_else(|| fail("positions"))?;
        self.x.try_reserve(vals).map_err(|_| fail("positions"))?;
        self.v.try_reserve(vals).map_err(|_| fail("velocities"))?;
        // the force accumulators are made on the first step; room now
        let f_more = (self.x.len() + vals).saturating_sub(self.f.len());
        self.f.try_reserve(f_more).map_err(|_| fail("forces"))?;
        self.m.try_reserve(k).map_err(|_| fail("masses"))?;
        self.w.try_reserve(k).map_err(|_| fail("inverse masses"))?;
        self.ids.try_reserve(k).map_err(|_| fail("ids"))?;
        for a in &mut self.attributes {
            a.values.try_reserve(k * a.width).map_err(|_| {
                MotesError::out_of_memory::<T>(
                    format!("adding {k} particles (attribute {:?})", a.name),
                    (len as u128 + k as u128) * a.width as u128,
                )
            })?;
        }
        Ok(())
    }

    /// Removes the particles at `indices` (any order; repeats allowed); the
    /// others keep their order and their ids. Returns where every particle
    /// went. Nothing is removed when an index is out of range.
    pub fn remove_particles(&mut self, indices: &[i64]) -> Result<Remap, MotesError> {
        let n = self.len();
        let mut keep = vec![true; n];
        for &i in indices {
            keep[self.check_index("remove_particles", i)?] = false;
        }
        let mut new = vec![Remap::GONE; n];
        let mut next = 0u32;
        for (i, &k) in keep.iter().enumerate() {
            if k {
                new[i] = next;
                next += 1;
            }
        }
        let d = self.dim;
        let rows = |a: &mut Vec<T>, width: usize| {
            let mut j = 0;
            for (i, &k) in keep.iter().enumerate() {
                if k {
                    a.copy_within(i * width..(i + 1) * width, j * width);
                    j += 1;
                }
            }
            a.truncate(j * width);
        };
        rows(&mut self.x, d);
        rows(&mut self.v, d);
        rows(&mut self.m, 1);
        rows(&mut self.w, 1);
        for a in &mut self.attributes {
            rows(&mut a.values, a.width);
        }
        let mut it = keep.iter();
        self.ids
            .retain(|_| *it.next().expect("one flag per particle"));
        // the accumulators hold the forces of an evaluation that no longer fits
        self.f.clear();
        self.epoch += 1;
        Ok(Remap { new })
    }

    /// Removes the particles at `dead` (ascending, each once, in range),
    /// compacting every column in place: the survivors keep their order,
    /// and nothing is allocated. What the Retire stage calls.
    pub(crate) fn remove_sorted(&mut self, dead: &[usize]) {
        if dead.is_empty() {
            return;
        }
        debug_assert!(dead.windows(2).all(|p| p[0] < p[1]));
        debug_assert!(dead.last().is_some_and(|&i| i < self.len()));
        let n = self.len();
        let d = self.dim;
        compact(&mut self.x, d, dead, n);
        compact(&mut self.v, d, dead, n);
        compact(&mut self.m, 1, dead, n);
        compact(&mut self.w, 1, dead, n);
        compact(&mut self.ids, 1, dead, n);
        for a in &mut self.attributes {
            compact(&mut a.values, a.width, dead, n);
        }
        self.f.truncate(self.x.len());
        self.epoch += 1;
    }

    /// Gives the particles the ids `ids` (ascending, one per particle) and
    /// sets the id the next particle added gets (above every id): restores
    /// the ids of a checkpoint onto particles added again from its arrays.
    pub fn set_ids(&mut self, ids: &[ParticleId], next_id: ParticleId) -> Result<(), MotesError> {
        if ids.len() != self.len() {
            return Err(MotesError::Shape {
                what: "ids".into(),
                expected: format!("({},)", self.len()),
                got: format!("({},)", ids.len()),
            });
        }
        if let Some(i) = ids.windows(2).position(|p| p[0] >= p[1]) {
            return Err(MotesError::parameter(
                format!("ids[{}]", i + 1),
                "must be above the id before it (ids ascend)",
                ids[i + 1].0,
            ));
        }
        if let Some(last) = ids.last()
            && next_id <= *last
        {
            return Err(MotesError::parameter(
                "next id",
                format!("must be above the last id ({})", last.0),
                next_id.0,
            ));
        }
        self.ids.copy_from_slice(ids);
        self.next_id = next_id.0;
        self.epoch += 1;
        Ok(())
    }

    /// Adds a named per-particle column whose value is `default` for every
    /// particle, present and future. An existing column keeps its values.
    pub fn add_attribute(&mut self, name: &str, default: T) -> Result<(), MotesError> {
        self.add_attribute_wide(name, &[default])
    }

    /// Adds a named per-particle column of `default.len()` values a
    /// particle (1 to [`MAX_ATTRIBUTE_WIDTH`]), `default` for every
    /// particle, present and future. An existing column of that width
    /// keeps its values; another width is refused, as is a built-in name
    /// ([`BUILT_IN`]) with the wrong width.
    pub fn add_attribute_wide(&mut self, name: &str, default: &[T]) -> Result<(), MotesError> {
        check_attribute_name(name)?;
        let width = default.len();
        if !(1..=MAX_ATTRIBUTE_WIDTH).contains(&width) {
            return Err(MotesError::parameter(
                format!("attribute {name:?} width"),
                format!("must be from 1 to {MAX_ATTRIBUTE_WIDTH}"),
                width,
            ));
        }
        if let Some(w) = built_in_width(name, self.dim)
            && w != width
        {
            return Err(MotesError::parameter(
                format!("attribute {name:?}"),
                format!("is built in with width {w} (a different attribute needs another name)"),
                format!("width {width}"),
            ));
        }
        check_finite_or_inf(name, default, width)?;
        if let Some(a) = self.attributes.iter().find(|a| a.name == name) {
            if a.width == width {
                return Ok(());
            }
            return Err(MotesError::parameter(
                format!("attribute {name:?}"),
                format!("exists with width {}", a.width),
                format!("width {width}"),
            ));
        }
        let count = self.len().saturating_mul(width);
        let mut values = Vec::new();
        values.try_reserve_exact(count).map_err(|_| {
            MotesError::out_of_memory::<T>(format!("attribute {name:?}"), count as u128)
        })?;
        for _ in 0..self.len() {
            values.extend_from_slice(default);
        }
        self.attributes.push(Attribute {
            name: name.to_owned(),
            width,
            values,
            default: default.to_vec(),
        });
        Ok(())
    }
    /// The values of attribute `name`, `n × width` (row-major).
    pub fn attribute(&self, name: &str) -> Option<&[T]> {
        self.attributes
            .iter()
            .find(|a| a.name == name)
            .map(|a| &a.values[..])
    }
    /// The values of attribute `name`, writable.
    pub fn attribute_mut(&mut self, name: &str) -> Option<&mut [T]> {
        self.attributes
            .iter_mut()
            .find(|a| a.name == name)
            .map(|a| &mut a.values[..])
    }
    /// The values (`width` of them) attribute `name` gives a particle
    /// added without one.
    pub fn attribute_default(&self, name: &str) -> Option<&[T]> {
        self.attributes
            .iter()
            .find(|a| a.name == name)
            .map(|a| &a.default[..])
    }
    /// Takes, for each attribute that `other` has with the same name and
    /// width, `other`'s default: a checkpoint carries the particles'
    /// values, and the system it is restored into keeps what it gives new
    /// particles (`add_attribute`'s default), which a checkpoint made from
    /// arrays does not know.
    pub fn keep_defaults_of(&mut self, other: &ParticleSystem<T>) {
        for a in &mut self.attributes {
            if let Some(b) = other
                .attributes
                .iter()
                .find(|b| b.name == a.name && b.width == a.width)
            {
                a.default.clone_from(&b.default);
            }
        }
    }
    /// The number of values a particle of attribute `name` has.
    pub fn attribute_width(&self, name: &str) -> Option<usize> {
        self.attributes
            .iter()
            .find(|a| a.name == name)
            .map(|a| a.width)
    }
    /// The `age` column writable with the `lifetime` and `hits` columns,
    /// for the Retire stage's one pass.
    #[allow(clippy::type_complexity)]
    pub(crate) fn life_columns(&mut self) -> (Option<&mut [T]>, Option<&[T]>, Option<&[T]>) {
        let (mut age, mut lifetime, mut hits) = (None, None, None);
        for a in self.attributes.iter_mut() {
            match a.name.as_str() {
                AGE => age = Some(&mut a.values[..]),
                LIFETIME => lifetime = Some(&a.values[..]),
                HITS => hits = Some(&a.values[..]),
                _ => {}
            }
        }
        (age, lifetime, hits)
    }

    /// The attributes' names, in the order they were added.
    pub fn attribute_names(&self) -> impl Iterator<Item = &str> {
        self.attributes.iter().map(|a| a.name.as_str())
    }

    /// Replaces the attributes by `columns` (name, width, values `n ×
    /// width`; a checkpoint's), in that order; checked first, nothing
    /// changes on an error. The defaults of existing columns are kept.
    pub fn set_attributes(
        &mut self,
        columns: Vec<(String, usize, Vec<T>)>,
    ) -> Result<(), MotesError> {
        let n = self.len();
        let mut new = Vec::new();
        new.try_reserve_exact(columns.len())
            .map_err(|_| MotesError::out_of_memory::<T>("attributes", columns.len() as u128))?;
        for (name, width, values) in columns {
            check_attribute_name(&name)?;
            if new.iter().any(|a: &Attribute<T>| a.name == name) {
                return Err(MotesError::parameter(
                    format!("attribute {name:?}"),
                    "is given twice",
                    "twice",
                ));
            }
            if let Some(w) = built_in_width(&name, self.dim)
                && w != width
            {
                return Err(MotesError::parameter(
                    format!("attribute {name:?}"),
                    format!("is built in with width {w}"),
                    format!("width {width}"),
                ));
            }
            if !(1..=MAX_ATTRIBUTE_WIDTH).contains(&width) || values.len() != n * width {
                return Err(MotesError::Shape {
                    what: format!("attribute {name:?}"),
                    expected: if width == 1 {
                        format!("({n},)")
                    } else {
                        format!("({n}, {width})")
                    },
                    got: format!("{} values", values.len()),
                });
            }
            check_finite_or_inf(&name, &values, width)?;
            let default = self
                .attributes
                .iter()
                .find(|a| a.name == name && a.width == width)
                .map(|a| a.default.clone())
                .unwrap_or_else(|| built_in_default(&name, width));
            new.push(Attribute {
                name,
                width,
                values,
                default,
            });
        }
        self.attributes = new;
        Ok(())
    }

    fn check_index(&self, what: &str, i: i64) -> Result<usize, MotesError> {
        if i >= 0 && (i as u64) < self.len() as u64 {
            Ok(i as usize)
        } else {
            Err(MotesError::IndexOutOfRange {
                what: what.to_owned(),
                index: i,
                len: self.len(),
            })
        }
    }

    /// Pins particles: infinite mass, zero velocity, never moved by any force.
    pub fn pin(&mut self, indices: &[i64]) -> Result<(), MotesError> {
        let idx = indices
            .iter()
            .map(|&i| self.check_index("pin", i))
            .collect::<Result<Vec<_>, _>>()?;
        let d = self.dim;
        for i in idx {
            self.w[i] = T::zero();
            self.v[i * d..(i + 1) * d].fill(T::zero());
        }
        Ok(())
    }

    /// Unpins particles: they get their mass back.
    pub fn unpin(&mut self, indices: &[i64]) -> Result<(), MotesError> {
        let idx = indices
            .iter()
            .map(|&i| self.check_index("unpin", i))
            .collect::<Result<Vec<_>, _>>()?;
        for i in idx {
            self.w[i] = T::one() / self.m[i];
        }
        Ok(())
    }

    /// Replaces all positions (m, `n × dim`).
    pub fn set_positions(&mut self, x: &[T]) -> Result<(), MotesError> {
        self.check_rows("positions", x, Some(self.len()))?;
        self.x.copy_from_slice(x);
        Ok(())
    }

    /// Replaces all velocities (m/s, `n × dim`); pinned particles keep zero.
    pub fn set_velocities(&mut self, v: &[T]) -> Result<(), MotesError> {
        self.check_rows("velocities", v, Some(self.len()))?;
        self.v.copy_from_slice(v);
        self.zero_pinned_velocities();
        Ok(())
    }

    fn zero_pinned_velocities(&mut self) {
        let d = self.dim;
        for (v, &w) in self.v.chunks_exact_mut(d).zip(&self.w) {
            if w == T::zero() {
                v.fill(T::zero());
            }
        }
    }

    /// Replaces all masses (kg, `n`); pinned particles stay pinned.
    pub fn set_masses(&mut self, m: &[T]) -> Result<(), MotesError> {
        if m.len() != self.len() {
            return Err(MotesError::Shape {
                what: "masses".into(),
                expected: format!("({},)", self.len()),
                got: format!("({},)", m.len()),
            });
        }
        if let Some(i) = m.iter().position(|&m| !valid_mass(m)) {
            return Err(MotesError::NonPositiveMass {
                index: i,
                value: m[i].to_f64_lossy(),
            });
        }
        for ((dst, w), &m) in self.m.iter_mut().zip(self.w.iter_mut()).zip(m) {
            *dst = m;
            if *w != T::zero() {
                *w = T::one() / m;
            }
        }
        Ok(())
    }

    /// The rows of `indices` (checked, in the order given), for the indexed
    /// setters: `values` must hold `width` numbers per index.
    fn rows_at(
        &self,
        what: &str,
        indices: &[i64],
        values: &[T],
        width: usize,
    ) -> Result<Vec<usize>, MotesError> {
        let idx = indices
            .iter()
            .map(|&i| self.check_index(what, i))
            .collect::<Result<Vec<_>, _>>()?;
        if values.len() != idx.len() * width {
            let expected = if width == 1 {
                format!("({},)", idx.len())
            } else {
                format!("({}, {width})", idx.len())
            };
            return Err(MotesError::Shape {
                what: what.to_owned(),
                expected,
                got: format!("{} values", values.len()),
            });
        }
        check_finite(what, values, width)?;
        Ok(idx)
    }

    /// Replaces the positions (m) of the particles at `indices` with the
    /// rows of `x` (`len(indices) × dim`, one row per index, in order; an
    /// index given twice takes its last row). Nothing changes when
    /// anything is invalid.
    pub fn set_positions_at(&mut self, indices: &[i64], x: &[T]) -> Result<(), MotesError> {
        let d = self.dim;
        let idx = self.rows_at("set_positions", indices, x, d)?;
        for (&i, row) in idx.iter().zip(x.chunks_exact(d)) {
            self.x[i * d..(i + 1) * d].copy_from_slice(row);
        }
        Ok(())
    }

    /// Replaces the velocities (m/s) of the particles at `indices` with the
    /// rows of `v`, as [`set_positions_at`](Self::set_positions_at);
    /// pinned particles keep zero.
    pub fn set_velocities_at(&mut self, indices: &[i64], v: &[T]) -> Result<(), MotesError> {
        let d = self.dim;
        let idx = self.rows_at("set_velocities", indices, v, d)?;
        for (&i, row) in idx.iter().zip(v.chunks_exact(d)) {
            if self.w[i] != T::zero() {
                self.v[i * d..(i + 1) * d].copy_from_slice(row);
            }
        }
        Ok(())
    }

    /// Replaces the masses (kg, > 0 and finite) of the particles at
    /// `indices`; pinned particles stay pinned (and get the mass back when
    /// unpinned).
    pub fn set_masses_at(&mut self, indices: &[i64], m: &[T]) -> Result<(), MotesError> {
        let idx = self.rows_at("set_masses", indices, m, 1)?;
        if let Some(k) = m.iter().position(|&m| !valid_mass(m)) {
            return Err(MotesError::NonPositiveMass {
                index: idx[k],
                value: m[k].to_f64_lossy(),
            });
        }
        for (&i, &m) in idx.iter().zip(m) {
            self.m[i] = m;
            if self.w[i] != T::zero() {
                self.w[i] = T::one() / m;
            }
        }
        Ok(())
    }

    /// Kinetic energy `Σ ½ m |v|²` (J).
    pub fn kinetic_energy(&self) -> T {
        let d = self.dim;
        let half = T::lit(0.5);
        self.v
            .chunks_exact(d)
            .zip(&self.m)
            .map(|(v, &m)| half * m * crate::math::dot(v, v))
            .sum()
    }

    /// Total momentum `Σ m v` (kg·m/s), `dim` components.
    pub fn momentum(&self) -> Vec<T> {
        let d = self.dim;
        let mut p = vec![T::zero(); d];
        for (v, &m) in self.v.chunks_exact(d).zip(&self.m) {
            for (p, &v) in p.iter_mut().zip(v) {
                *p += m * v;
            }
        }
        p
    }

    /// The first particle whose position or velocity is not finite.
    #[allow(clippy::eq_op)] // c - c on purpose: 0 when finite, NaN when not
    pub(crate) fn first_non_finite(&self) -> Option<usize> {
        // fast path: c − c is 0 for every finite c and NaN otherwise; eight
        // independent lanes let the compiler vectorise the sum
        let mut lanes = [T::zero(); 8];
        for a in [&self.x, &self.v] {
            let chunks = a.chunks_exact(8);
            for (k, &c) in chunks.remainder().iter().enumerate() {
                lanes[k] += c - c;
            }
            for ch in chunks {
                for k in 0..8 {
                    lanes[k] += ch[k] - ch[k];
                }
            }
        }
        if lanes.iter().all(|&l| l == T::zero()) {
            return None;
        }
        let d = self.dim;
        self.x
            .chunks_exact(d)
            .zip(self.v.chunks_exact(d))
            .position(|(x, v)| x.iter().chain(v).any(|c| !c.is_finite()))
    }
}

/// The view of the attributes of all `n` particles.
fn attributes_view<T>(columns: &[Attribute<T>], n: usize) -> Attributes<'_, T> {
    Attributes {
        runs: [columns, &[], &[]],
        start: 0,
        len: n,
        age: None,
    }
}

/// Removes the rows `dead` (ascending) of `a` (`n` rows of `width`),
/// moving each run of survivors down once.
fn compact<T: Copy>(a: &mut Vec<T>, width: usize, dead: &[usize], n: usize) {
    let mut to = dead[0];
    for (k, &d) in dead.iter().enumerate() {
        let next = dead.get(k + 1).copied().unwrap_or(n);
        a.copy_within((d + 1) * width..next * width, to * width);
        to += next - d - 1;
    }
    a.truncate(to * width);
}

/// The default of a built-in attribute restored from a checkpoint: what
/// the engine gives new particles (immortal; white; no hits, never hit).
fn built_in_default<T: Real>(name: &str, width: usize) -> Vec<T> {
    match name {
        LIFETIME => vec![T::infinity()],
        HIT_TIME => vec![T::neg_infinity()],
        COLOR => vec![T::one(); 3],
        _ => vec![T::zero(); width],
    }
}

/// Attribute values are finite, except that `lifetime` may be `inf`,
/// `hits` `inf` (killed) and `hit_time` `-inf` (never hit); NaN never.
fn check_finite_or_inf<T: Real>(name: &str, values: &[T], width: usize) -> Result<(), MotesError> {
    let inf_ok = name == LIFETIME || name == HITS;
    let never_hit = name == HIT_TIME;
    match values.iter().position(|v| {
        v.is_nan()
            || (!inf_ok && !never_hit && !v.is_finite())
            || (inf_ok && *v == T::neg_infinity())
            || (never_hit && *v == T::infinity())
    }) {
        None => Ok(()),
        Some(i) => Err(MotesError::NonFinite {
            what: format!("attribute {name:?}"),
            index: i / width,
            value: values[i].to_f64_lossy(),
        }),
    }
}

/// Whether `m` (kg) may be a particle's mass: positive, finite and normal
/// (a subnormal mass has an inverse that overflows or has lost digits).
fn valid_mass<T: Real>(m: T) -> bool {
    m >= T::min_positive_value() && m.is_finite()
}
