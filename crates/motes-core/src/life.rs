//! How the population changes during a step: the Retire stage (ages, kill
//! rules, particles colliders killed, emission on death) and the Emit stage
//! (rate and burst births), and the kill rules, declared once here.
//!
//! Both stages run on the whole system between steps of the kernels (after
//! Check: Retire, then Emit), so the kernels themselves never see the count
//! change within a step. Removal compacts every column in place, keeping
//! the survivors' order; births append. The scratch they use lives in the
//! world's workspace and only grows, so a steady population allocates
//! nothing per step.

use motes_ode::Real;

use crate::emit::emitter::{Birth, Emitter, Progress};
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec, Value};
use crate::math::check_dim;
use crate::particles::{EMITTER, LIFETIME};
use crate::{MotesError, ParticleId, ParticleSystem};

/// A kill-rule kind: its declaration and its constructor.
pub struct KillKind {
    /// The declaration.
    pub spec: &'static Spec,
    /// Makes an instance for a system of a dimension.
    pub make: fn(&Params, usize) -> Result<KillRule, MotesError>,
}

/// Every kill-rule kind (one, with its regions).
pub static KILLS: &[KillKind] = &[KillKind {
    spec: &KillRule::SPEC,
    make: KillRule::from_params,
}];

/// Where a kill rule kills.
#[derive(Debug, Clone, PartialEq)]
pub enum Region {
    /// Inside the box from `lo` to `hi` (m).
    InsideBox([f64; 3], [f64; 3]),
    /// Outside it.
    OutsideBox([f64; 3], [f64; 3]),
    /// Inside the sphere of centre and radius (m).
    InsideSphere([f64; 3], f64),
    /// Outside it.
    OutsideSphere([f64; 3], f64),
    /// Behind the plane through a point with a unit normal: `(x − p)·n < 0`.
    BelowPlane([f64; 3], [f64; 3]),
    /// Slower than a speed (m/s).
    SlowerThan(f64),
}

/// A rule that kills the particles it names at the end of every step.
#[derive(Debug, Clone, PartialEq)]
pub struct KillRule {
    dim: usize,
    region: Region,
}

const REGIONS: [&str; 6] = [
    "inside_box",
    "outside_box",
    "inside_sphere",
    "outside_sphere",
    "below_plane",
    "slower_than",
];

impl KillRule {
    /// The rule.
    pub fn new(dim: usize, region: Region) -> Self {
        Self { dim, region }
    }
    /// Its dimension (2 or 3).
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Where it kills.
    pub fn region(&self) -> &Region {
        &self.region
    }

    /// Whether a particle at `x` (m) moving at `v` (m/s) dies.
    pub fn kills(&self, x: &[f64], v: &[f64]) -> bool {
        let d = self.dim;
        let inside_box =
            |lo: &[f64; 3], hi: &[f64; 3]| (0..d).all(|c| x[c] >= lo[c] && x[c] <= hi[c]);
        let dist2 = |c0: &[f64; 3]| (0..d).map(|c| (x[c] - c0[c]) * (x[c] - c0[c])).sum::<f64>();
        match &self.region {
            Region::InsideBox(lo, hi) => inside_box(lo, hi),
            Region::OutsideBox(lo, hi) => !inside_box(lo, hi),
            Region::InsideSphere(c, r) => dist2(c) < r * r,
            Region::OutsideSphere(c, r) => dist2(c) > r * r,
            Region::BelowPlane(p, n) => (0..d).map(|c| (x[c] - p[c]) * n[c]).sum::<f64>() < 0.0,
            Region::SlowerThan(s) => v[..d].iter().map(|c| c * c).sum::<f64>() < s * s,
        }
    }
}

impl Declared for KillRule {
    const SPEC: Spec = Spec {
        name: "Kill",
        scene_type: "kill",
        category: Category::Kill,
        in_scenes: true,
        doc: "A kill rule: at the end of every step, the particles inside or outside a box (min, max) or a sphere (center, radius), behind a plane (point, normal), or slower than speed die.",
        params: &[
            Param::new(
                "region",
                ParamKind::Choice(&REGIONS),
                "",
                "which particles die",
            ),
            Param::new("min", ParamKind::Vector, "m", "the box's lowest corner")
                .default(ParamDefault::Derived("required for a box")),
            Param::new("max", ParamKind::Vector, "m", "the box's highest corner")
                .default(ParamDefault::Derived("required for a box")),
            Param::new("center", ParamKind::Vector, "m", "the sphere's centre")
                .default(ParamDefault::Derived("required for a sphere")),
            Param::new("radius", ParamKind::Number, "m", "the sphere's radius")
                .default(ParamDefault::Derived("required for a sphere"))
                .min(0.0),
            Param::new("point", ParamKind::Vector, "m", "a point on the plane")
                .default(ParamDefault::Derived("required for a plane")),
            Param::new(
                "normal",
                ParamKind::Vector,
                "",
                "the plane's normal, pointing to where particles live",
            )
            .default(ParamDefault::Derived("required for a plane")),
            Param::new(
                "speed",
                ParamKind::Number,
                "m/s",
                "particles slower than this die",
            )
            .default(ParamDefault::Derived("required for slower_than"))
            .min(0.0),
        ],
    };

    fn from_params(p: &Params, dim: usize) -> Result<Self, MotesError> {
        let region = p.choice("region").to_owned();
        let need = |name: &str| -> Result<[f64; 3], MotesError> {
            let v = p.numbers::<f64>(name).ok_or_else(|| {
                MotesError::parameter(
                    format!("Kill {name}"),
                    format!("is required for region '{region}'"),
                    "nothing",
                )
            })?;
            check_dim(&format!("Kill {name}"), v.len(), dim)?;
            let mut out = [0.0; 3];
            out[..dim].copy_from_slice(&v);
            Ok(out)
        };
        let number = |name: &str| -> Result<f64, MotesError> {
            match p.get(name) {
                Value::Number(x) => Ok(*x),
                _ => Err(MotesError::parameter(
                    format!("Kill {name}"),
                    format!("is required for region '{region}'"),
                    "nothing",
                )),
            }
        };
        let corners = || -> Result<([f64; 3], [f64; 3]), MotesError> {
            let (lo, hi) = (need("min")?, need("max")?);
            if let Some(c) = (0..dim).find(|&c| lo[c] > hi[c]) {
                return Err(MotesError::parameter(
                    format!("Kill max[{c}]"),
                    format!("must not be below min[{c}] ({})", lo[c]),
                    hi[c],
                ));
            }
            Ok((lo, hi))
        };
        let region = match region.as_str() {
            "inside_box" => {
                let (lo, hi) = corners()?;
                Region::InsideBox(lo, hi)
            }
            "outside_box" => {
                let (lo, hi) = corners()?;
                Region::OutsideBox(lo, hi)
            }
            "inside_sphere" => Region::InsideSphere(need("center")?, number("radius")?),
            "outside_sphere" => Region::OutsideSphere(need("center")?, number("radius")?),
            "below_plane" => {
                let (pt, n) = (need("point")?, need("normal")?);
                let len = n.iter().map(|c| c * c).sum::<f64>().sqrt();
                if !(len > 0.0) {
                    return Err(MotesError::parameter(
                        "Kill normal",
                        "must have non-zero length",
                        "0",
                    ));
                }
                Region::BelowPlane(pt, n.map(|c| c / len))
            }
            _ => Region::SlowerThan(number("speed")?),
        };
        Ok(Self { dim, region })
    }
}

/// The scratch of the Retire and Emit stages (grown, never shrunk).
#[derive(Debug, Default)]
pub(crate) struct LifeScratch {
    /// Indices of the particles that die this step, ascending.
    dead: Vec<usize>,
    /// The dead that emitters answer: positions, velocities (`dim` each),
    /// ids and emitter tags.
    dead_x: Vec<f64>,
    dead_v: Vec<f64>,
    dead_id: Vec<ParticleId>,
    dead_tag: Vec<f64>,
    /// Birth times of one emitter in one step.
    times: Vec<f64>,
    births: Vec<Birth>,
    /// Births refused by the particle limit, since the world was made.
    pub dropped: u64,
    /// Dead particles not removed yet (deferred removal, see [`retire`]),
    /// marked by a lifetime of `−inf`.
    pending: Vec<usize>,
}

/// The births of a living fused call of many steps, known before it runs
/// (every emitter emits by rate, bursts and keyframes only), and the marks
/// of the rows that die in it. Grown, never shrunk.
#[derive(Debug, Default)]
pub(crate) struct CallBirths {
    /// Birth times (s), in birth order: step, then emitter, then draw.
    times: Vec<f64>,
    /// Per step and emitter with births: (emitter, end of its births in
    /// `times`, the step's end time (s)).
    groups: Vec<(usize, usize, f64)>,
    /// The step of the call at whose end each birth is born.
    pub born: Vec<u32>,
    /// The births, drawn.
    births: Vec<Birth>,
    /// Each emitter's progress when the call started, and before the step
    /// being planned.
    pub before: Vec<Progress>,
    step_before: Vec<Progress>,
    /// 1 for each row of the call that died in it.
    pub dead: Vec<u8>,
}

/// The most steps one pass of a living fused call covers: the dead stay
/// in the arrays (stepped, not aged) until the pass ends.
pub(crate) const MAX_PASS: u64 = 128;

/// Plans one pass of a living fused call of at most `steps` steps of `dt`
/// (s) from `t0` (s) on `alive` particles: schedules each step's births,
/// advancing `progress`, as long as they cannot meet the particle limit
/// (so none is refused) and, after the first step, stay within a quarter
/// of the system (or 4096). Returns the steps planned; 0 when the first
/// step's births could meet the limit (the call then takes the
/// step-at-a-time route, which refuses and counts them), `progress`
/// unchanged.
pub(crate) fn plan_pass<T: Real>(
    life: &Life<'_>,
    progress: &mut [Progress],
    (t0, dt, steps): (T, T, u64),
    alive: usize,
    c: &mut CallBirths,
) -> u64 {
    c.times.clear();
    c.groups.clear();
    c.born.clear();
    c.before.clear();
    c.before.extend_from_slice(progress);
    let limit = (alive / 4).max(4096);
    let room = life.max_particles.saturating_sub(alive);
    // the clock of each step's end, by repeated addition as the kernel's
    let mut t = t0;
    let mut done = 0;
    while done < steps.min(MAX_PASS) {
        t += dt;
        let t1 = t.to_f64_lossy();
        c.step_before.clear();
        c.step_before.extend_from_slice(progress);
        let (times, groups) = (c.times.len(), c.groups.len());
        for (index, (e, progress)) in life.emitters.iter().zip(progress.iter_mut()).enumerate() {
            let start = c.times.len();
            e.schedule(progress, t1, &mut c.times);
            if c.times.len() > start {
                c.groups.push((index, c.times.len(), t1));
            }
        }
        let total = c.times.len();
        if total > room || (done > 0 && total > limit) {
            progress.copy_from_slice(&c.step_before);
            c.times.truncate(times);
            c.groups.truncate(groups);
            break;
        }
        c.born.resize(total, done as u32);
        done += 1;
    }
    done
}

/// Draws the births [`plan_pass`] scheduled, the first getting id
/// `first` (the others the ids after it, in order), in parallel chunks
/// of 1024 where they are many: each birth's draws are keyed by its id,
/// so the chunks give the same bits on any thread.
pub(crate) fn draw_pass(life: &Life<'_>, first: u64, c: &mut CallBirths) {
    const DRAWS: usize = 1024;
    let CallBirths {
        times,
        groups,
        births,
        ..
    } = c;
    births.clear();
    births.resize(times.len(), Birth::default());
    let draw = |k: usize, out: &mut [Birth]| {
        let j0 = k * DRAWS;
        let mut g = groups.partition_point(|&(_, end, _)| end <= j0);
        for (r, b) in out.iter_mut().enumerate() {
            let j = j0 + r;
            while groups[g].1 <= j {
                g += 1;
            }
            let (index, _, t1) = groups[g];
            let id = ParticleId(first + j as u64);
            *b = life.emitters[index].draw(life.seed, index, id, times[j], t1, None);
        }
    };
    crate::parallel::run_above(4 * DRAWS, births.len(), |split| {
        use rayon::prelude::*;
        if split {
            births
                .par_chunks_mut(DRAWS)
                .enumerate()
                .for_each(|(k, out)| draw(k, out));
        } else {
            births
                .chunks_mut(DRAWS)
                .enumerate()
                .for_each(|(k, out)| draw(k, out));
        }
    });
}

/// Appends the births drawn by [`draw_pass`], emitter group by group in
/// birth order (none refused: [`plan_pass`] kept them under the limit).
pub(crate) fn append_pass<T: Real>(
    p: &mut ParticleSystem<T>,
    life: &Life<'_>,
    c: &CallBirths,
) -> Result<(), MotesError> {
    let mut start = 0;
    for &(index, end, _) in &c.groups {
        life.emitters[index].add(p, index, &c.births[start..end], usize::MAX)?;
        start = end;
    }
    Ok(())
}

/// Removes the rows `dead` marks (one a row), keeping the others' order.
pub(crate) fn remove_marked<T: Real>(p: &mut ParticleSystem<T>, dead: &[u8], s: &mut LifeScratch) {
    s.pending.clear();
    s.pending.extend(
        dead.iter()
            .enumerate()
            .filter(|&(_, &d)| d != 0)
            .map(|(i, _)| i),
    );
    flush(p, s);
}

/// Removes the dead particles whose removal was deferred; returns whether
/// there were any.
pub(crate) fn flush<T: Real>(p: &mut ParticleSystem<T>, s: &mut LifeScratch) -> bool {
    if s.pending.is_empty() {
        return false;
    }
    s.pending.sort_unstable();
    p.remove_sorted(&s.pending);
    s.pending.clear();
    true
}

/// What the two stages read from the model.
pub(crate) struct Life<'a> {
    pub emitters: &'a [Emitter],
    pub kills: &'a [KillRule],
    pub seed: u64,
    pub max_particles: usize,
}

/// The Retire stage after a step of `dt` (s): ages advance by `dt`; the
/// particles whose age reached their lifetime, that a collider killed
/// (hits = `inf`) or that a kill rule names die; emitters that answer their
/// deaths emit. Returns whether the population changed.
///
/// With `defer` (the fused route, where every force is local, so a dead
/// particle left in the arrays changes nobody else's motion) the dead are
/// only marked (lifetime `−inf`) and removed together once they are a
/// sixteenth of the system, or at the end of the call ([`flush`]): the
/// columns are then compacted once per many steps instead of every step.
/// What the caller sees is the same, bit for bit: removal keeps order,
/// births append, and the marked are skipped by every later test and
/// count for nothing against `max_particles`.
pub(crate) fn retire<T: Real>(
    p: &mut ParticleSystem<T>,
    dt: T,
    life: &Life<'_>,
    s: &mut LifeScratch,
    defer: bool,
) -> Result<bool, MotesError> {
    let defer = defer && p.attribute(LIFETIME).is_some();
    // ages advance, and who dies (the marked died before), in one pass
    s.dead.clear();
    let d = p.dim();
    {
        let (inf, gone) = (T::infinity(), T::neg_infinity());
        match p.life_columns() {
            (Some(a), Some(l), Some(h)) => {
                for (i, ((a, &l), &h)) in a.iter_mut().zip(l).zip(h).enumerate() {
                    *a += dt;
                    if ((*a >= l) | (h == inf)) & (l != gone) {
                        s.dead.push(i);
                    }
                }
            }
            (Some(a), Some(l), None) => {
                for (i, (a, &l)) in a.iter_mut().zip(l).enumerate() {
                    *a += dt;
                    if (*a >= l) & (l != gone) {
                        s.dead.push(i);
                    }
                }
            }
            (a, l, h) => {
                if let Some(a) = a {
                    for a in a {
                        *a += dt;
                    }
                }
                if let Some(h) = h {
                    for (i, &h) in h.iter().enumerate() {
                        if h == inf && l.is_none_or(|l| l[i] != gone) {
                            s.dead.push(i);
                        }
                    }
                }
            }
        }
        let lifetime = p.attribute(LIFETIME);
        if !life.kills.is_empty() {
            // the kill rules, on the others
            let (x, v) = (p.positions(), p.velocities());
            let mut xi = [0.0; 3];
            let mut vi = [0.0; 3];
            let found = s.dead.len();
            let mut next = 0;
            for i in 0..p.len() {
                if next < found && s.dead[next] == i {
                    next += 1;
                    continue;
                }
                if lifetime.is_some_and(|l| l[i] == gone) {
                    continue;
                }
                for c in 0..d {
                    xi[c] = x[i * d + c].to_f64_lossy();
                    vi[c] = v[i * d + c].to_f64_lossy();
                }
                if life.kills.iter().any(|k| k.kills(&xi[..d], &vi[..d])) {
                    s.dead.push(i);
                }
            }
            s.dead.sort_unstable();
        }
    }
    if s.dead.is_empty() {
        return Ok(false);
    }
    // the dead that emitters answer, before they go
    let on_death = life.emitters.iter().any(Emitter::emits_on_death);
    s.dead_x.clear();
    s.dead_v.clear();
    s.dead_id.clear();
    s.dead_tag.clear();
    if on_death {
        let tags = p.attribute(EMITTER);
        for &i in &s.dead {
            let (id, tag) = (p.ids()[i], tags.map_or(0.0, |t| t[i].to_f64_lossy()));
            let answered = life.emitters.iter().enumerate();
            if answered.clone().any(|(k, e)| e.answers(k, id, tag)) {
                s.dead_x.extend(
                    p.positions()[i * d..(i + 1) * d]
                        .iter()
                        .map(|c| c.to_f64_lossy()),
                );
                s.dead_v.extend(
                    p.velocities()[i * d..(i + 1) * d]
                        .iter()
                        .map(|c| c.to_f64_lossy()),
                );
                s.dead_id.push(id);
                s.dead_tag.push(tag);
            }
        }
    }
    if defer {
        let l = p.attribute_mut(LIFETIME).expect("checked above");
        for &i in &s.dead {
            l[i] = T::neg_infinity();
        }
        s.pending.extend_from_slice(&s.dead);
        if s.pending.len() * 16 > p.len() {
            flush(p, s);
        }
    } else {
        p.remove_sorted(&s.dead);
    }
    // emission on death, at the end of the step
    if !s.dead_id.is_empty() {
        let t1 = p.time().to_f64_lossy();
        for (index, e) in life.emitters.iter().enumerate() {
            if !e.emits_on_death() {
                continue;
            }
            s.births.clear();
            let first = p.next_id().0;
            for (r, (&id, &tag)) in s.dead_id.iter().zip(&s.dead_tag).enumerate() {
                if !e.answers(index, id, tag) {
                    continue;
                }
                let (x, v) = (&s.dead_x[r * d..(r + 1) * d], &s.dead_v[r * d..(r + 1) * d]);
                for _ in 0..e.per_death() {
                    let id = ParticleId(first + s.births.len() as u64);
                    s.births
                        .push(e.draw(life.seed, index, id, t1, t1, Some((x, v))));
                }
            }
            add(p, e, index, life.max_particles, s)?;
        }
    }
    Ok(true)
}

/// The Emit stage at the end of a step: each emitter's rate and burst
/// births due by now that it has not made (`progress`, one per emitter).
/// Returns whether particles were born.
pub(crate) fn emit<T: Real>(
    p: &mut ParticleSystem<T>,
    life: &Life<'_>,
    progress: &mut [Progress],
    s: &mut LifeScratch,
) -> Result<bool, MotesError> {
    let t1 = p.time().to_f64_lossy();
    let before = p.next_id();
    for (index, (e, progress)) in life.emitters.iter().zip(progress.iter_mut()).enumerate() {
        if e.emits_on_death() {
            continue;
        }
        s.times.clear();
        e.schedule(progress, t1, &mut s.times);
        if s.times.is_empty() {
            continue;
        }
        s.births.clear();
        let first = p.next_id().0;
        for (j, &tb) in s.times.iter().enumerate() {
            let id = ParticleId(first + j as u64);
            s.births.push(e.draw(life.seed, index, id, tb, t1, None));
        }
        add(p, e, index, life.max_particles, s)?;
    }
    Ok(p.next_id() != before)
}

/// Adds the births in `s.births` of emitter `index`, as many as the
/// particle limit leaves room for; counts the others as dropped.
fn add<T: Real>(
    p: &mut ParticleSystem<T>,
    e: &Emitter,
    index: usize,
    max: usize,
    s: &mut LifeScratch,
) -> Result<(), MotesError> {
    // the marked dead take no room
    let room = max.saturating_sub(p.len() - s.pending.len());
    let added = e.add(p, index, &s.births, room)?;
    s.dropped += (s.births.len() - added) as u64;
    Ok(())
}

/// The default particle limit: as many particles of 128 bytes as fit in
/// half the machine's memory (`/proc/meminfo`), or 2^27 where that is not
/// known.
pub fn default_max_particles() -> usize {
    let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find(|l| l.starts_with("MemTotal:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
    });
    match total {
        Some(kib) => ((kib.saturating_mul(1024) / 2) / 128).max(1024) as usize,
        None => 1 << 27,
    }
}
