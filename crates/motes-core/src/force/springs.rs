//! Damped springs between particle pairs (the lecture's n-ary force).

use motes_ode::Real;

use crate::force::Scratch;
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};

use crate::math::{dot, norm};
use crate::simd::{Kernel, dispatch};
use crate::{Force, MotesError, ParticleId, ParticleView};

/// Damped springs between pairs of particles. For a spring joining `a` and
/// `b` with `Δx = x_a − x_b`, `Δv = v_a − v_b`, rest length `r`, stiffness
/// `k_s` and damping `k_d` (Witkin's formula):
///
/// `f_a = −[k_s (|Δx| − r) + k_d (Δv·Δx)/|Δx|] Δx/|Δx|`, `f_b = −f_a`.
///
/// A spring whose ends coincide (`|Δx| = 0`) has no direction and adds
/// nothing. Forces come in equal and opposite pairs, so springs conserve
/// momentum.
///
/// The pairs are given as particle indices; once bound, each spring knows
/// its ends by [`ParticleId`], so particles can be added and removed: the
/// springs follow their particles, and a spring whose end was removed is
/// dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct DampedSprings<T> {
    pairs: Vec<[usize; 2]>,
    /// The ends by id, once bound.
    ends: Vec<[ParticleId; 2]>,
    /// Stiffness `k_s` (N/m) per spring.
    stiffness: Vec<T>,
    /// Damping `k_d` (N·s/m) per spring.
    damping: Vec<T>,
    /// Rest length `r` (m) per spring; filled from the positions on
    /// [`bind`](Force::bind) when not given.
    rest_lengths: Option<Vec<T>>,
    /// The pairs by index: as given, then as the particles are now (checked
    /// on bind).
    raw_pairs: Vec<[i64; 2]>,
    /// For parallel evaluation: the springs touching each chunk of
    /// [`CHUNK`](crate::parallel::CHUNK) particles are
    /// `chunk_springs[chunk_starts[k]..chunk_starts[k + 1]]`, in spring order.
    chunk_starts: Vec<usize>,
    chunk_springs: Vec<u32>,
    /// Particle count the springs were bound to (their indices are below it).
    bound_n: usize,
    /// Runs of springs whose ends both advance by one particle from spring
    /// to spring (a grid row, a chain): `(first spring, count, a₀, b₀)`.
    /// Their positions are read as contiguous slices instead of gathered.
    runs: Vec<[usize; 4]>,
    /// The run kernel's tables (when most springs lie in long runs, as in a
    /// cloth): see [`Blocked`].
    blocked: Option<Blocked<T>>,
}

/// The springs' scratch, kept in the world's workspace.
#[derive(Debug, Default)]
struct SpringScratch<T> {
    /// Per-spring force on the first particle (N), `m × dim`: the first pass
    /// writes it, the second adds it to the particles.
    per_spring: Vec<T>,
    /// The run kernel's blocked structure-of-arrays positions, velocities
    /// and accumulators (see [`Blocked`]), one after the other in one
    /// allocation, each [`STAGGER`] values after a whole number of pages
    /// from the last: the three streams the kernel walks together then never
    /// fall on the same cache sets.
    blocked: Vec<T>,
}

/// Values between the blocked arrays of [`SpringScratch`].
const STAGGER: usize = 16;
/// Block size of the structure-of-arrays scratch of the run kernel: arrays
/// are stored block by block of `B` entries, component after component
/// within a block (`[block][component][entry]`), so that a chunk of
/// particles or springs owns one contiguous piece.
const B: usize = crate::parallel::CHUNK;

/// Index of component `c` of entry `i` in a blocked array of dimension `d`.
#[inline(always)]
fn blk(i: usize, c: usize, d: usize) -> usize {
    (i / B) * (B * d) + c * B + (i % B)
}

/// Scratch and tables of the run kernel. Springs come in runs (spring
/// `s0 + j` joins particles `a0 + j` and `b0 + j`): positions and
/// velocities are copied once per evaluation into blocked
/// structure-of-arrays form, so that a run reads them as contiguous
/// vectors instead of gathering them; forces go to a blocked per-spring
/// buffer, and are then added to a blocked accumulator run by run (each run:
/// its first ends, then its second ends), which is finally added to the
/// particles' forces. Every particle receives its spring forces in that
/// order for any thread count.
#[derive(Debug, Clone, PartialEq)]
struct Blocked<T> {
    /// Length of each blocked array: the particles rounded up to whole blocks, times dim.
    len: usize,
    /// The springs sorted by (second end − first end, first end), which
    /// gathers them into runs: `(first sorted spring, count, a₀, b₀)`.
    runs: Vec<[usize; 4]>,
    /// Stiffness and damping when all springs share them.
    uniform: Option<(T, T)>,
    /// Otherwise, stiffness and damping in sorted order.
    ks: Vec<T>,
    kd: Vec<T>,
    /// Rest lengths in sorted order.
    rest: Vec<T>,
    /// For each block of particles, the runs that touch it, in run order:
    /// `block_runs[block_starts[k]..block_starts[k + 1]]`.
    block_starts: Vec<usize>,
    block_runs: Vec<u32>,
}

/// `[lo, hi)` ∩ `[a, a + count)`, as offsets `j` into the run.
#[inline(always)]
fn clip(a: usize, count: usize, lo: usize, hi: usize) -> (usize, usize) {
    let j0 = lo.saturating_sub(a).min(count);
    let j1 = hi.saturating_sub(a).min(count);
    (j0, j1.max(j0))
}

/// Witkin's damped spring: the force on the first particle (N) into `out`,
/// from `Δx` (m), `Δv` (m/s), stiffness, damping and rest length. A spring
/// whose ends coincide has no direction: `1/|Δx|` is taken as 0, which makes
/// its force zero (branch-free, so the loops around it vectorise).
#[inline(always)]
fn witkin<T: Real, const D: usize>(dx: &[T; D], dv: &[T; D], ks: T, kd: T, r: T, out: &mut [T]) {
    let len = norm(dx);
    let inv = if len > T::zero() {
        T::one() / len
    } else {
        T::zero()
    };
    let scale = (ks * (len - r) + kd * dot(dv, dx) * inv) * inv;
    for c in 0..D {
        out[c] = -scale * dx[c];
    }
}

/// One value per spring, or one for all.
fn per_spring<T: Real>(what: &str, values: &[T], m: usize, min: f64) -> Result<Vec<T>, MotesError> {
    let out = match values.len() {
        1 => vec![values[0]; m],
        n if n == m => values.to_vec(),
        n => {
            return Err(MotesError::Shape {
                what: format!("Springs {what}"),
                expected: format!("({m},) or a scalar"),
                got: format!("({n},)"),
            });
        }
    };
    if let Some(i) = out
        .iter()
        .position(|x| !(x.is_finite() && x.to_f64_lossy() >= min))
    {
        return Err(MotesError::parameter(
            format!("Springs {what}[{i}]"),
            format!("must be finite and >= {min}"),
            out[i],
        ));
    }
    Ok(out)
}

impl<T: Real> DampedSprings<T> {
    /// Springs joining `pairs` of particle indices, with stiffness (N/m) and
    /// damping (N·s/m) given per spring or as one value for all (a slice of
    /// length 1), and optional rest lengths (m; default: the distance at the
    /// moment the springs are added to a system).
    pub fn new(
        pairs: &[[i64; 2]],
        stiffness: &[T],
        damping: &[T],
        rest_lengths: Option<&[T]>,
    ) -> Result<Self, MotesError> {
        let m = pairs.len();
        for (s, &[a, b]) in pairs.iter().enumerate() {
            if a < 0 || b < 0 {
                return Err(MotesError::IndexOutOfRange {
                    what: format!("spring {s}"),
                    index: a.min(b),
                    len: 0,
                });
            }
            if a == b {
                return Err(MotesError::parameter(
                    format!("spring {s}"),
                    "must join two different particles",
                    format!("[{a}, {b}]"),
                ));
            }
        }
        Ok(Self {
            pairs: Vec::new(),
            ends: Vec::new(),
            stiffness: per_spring("stiffness", stiffness, m, 0.0)?,
            damping: per_spring("damping", damping, m, 0.0)?,
            rest_lengths: rest_lengths
                .map(|r| per_spring("rest_lengths", r, m, 0.0))
                .transpose()?,
            raw_pairs: pairs.to_vec(),
            chunk_starts: Vec::new(),
            chunk_springs: Vec::new(),
            bound_n: 0,
            runs: Vec::new(),
            blocked: None,
        })
    }

    /// The same springs in another float type (checked again there; not
    /// yet bound to a system).
    pub fn cast<U: Real>(&self) -> Result<DampedSprings<U>, MotesError> {
        use crate::math::cast_all;
        let rest = self.rest_lengths.as_deref().map(cast_all::<T, U>);
        DampedSprings::new(
            &self.raw_pairs,
            &cast_all(&self.stiffness),
            &cast_all(&self.damping),
            rest.as_deref(),
        )
    }

    /// Number of springs.
    pub fn len(&self) -> usize {
        self.raw_pairs.len()
    }
    /// Whether there are no springs.
    pub fn is_empty(&self) -> bool {
        self.raw_pairs.is_empty()
    }
    /// The particle pairs, as given.
    pub fn pairs(&self) -> &[[i64; 2]] {
        &self.raw_pairs
    }
    /// Stiffness per spring (N/m).
    pub fn stiffness(&self) -> &[T] {
        &self.stiffness
    }
    /// Damping per spring (N·s/m).
    pub fn damping(&self) -> &[T] {
        &self.damping
    }
    /// Rest lengths (m), once known.
    pub fn rest_lengths(&self) -> Option<&[T]> {
        self.rest_lengths.as_deref()
    }
}

impl<T: Real> Force<T> for DampedSprings<T> {
    fn name(&self) -> String {
        "Springs".into()
    }

    fn depends_on_velocity(&self) -> bool {
        self.damping.iter().any(|&kd| kd != T::zero())
    }

    fn particle_pairs(&self) -> &[[usize; 2]] {
        &self.pairs
    }

    fn prepare(&self, _p: &ParticleView<'_, T>, scratch: &mut Scratch) {
        if let Some(bl) = &self.blocked {
            let scratch = scratch.get::<SpringScratch<T>>();
            let want = 3 * (bl.len + STAGGER);
            if scratch.blocked.len() != want {
                scratch.blocked = vec![T::zero(); want];
            }
        }
    }

    fn bind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        let n = p.len();
        let mut pairs = Vec::with_capacity(self.raw_pairs.len());
        for (s, &[a, b]) in self.raw_pairs.iter().enumerate() {
            for i in [a, b] {
                if i as u64 >= n as u64 {
                    return Err(MotesError::IndexOutOfRange {
                        what: format!("spring {s} [{a}, {b}]"),
                        index: i,
                        len: n,
                    });
                }
            }
            pairs.push([a as usize, b as usize]);
        }
        if self.rest_lengths.is_none() {
            self.rest_lengths = Some(pairs.iter().map(|&[a, b]| distance(p, a, b)).collect());
        }
        self.ends = pairs.iter().map(|&[a, b]| [p.ids[a], p.ids[b]]).collect();
        self.pairs = pairs;
        self.build_tables(n, p.dim);
        Ok(())
    }

    fn rebind(&mut self, p: &ParticleView<'_, T>) -> Result<(), MotesError> {
        if self.ends.len() != self.raw_pairs.len() {
            return self.bind(p);
        }
        // find both ends by id; drop the springs that lost one
        let found: Vec<Option<[usize; 2]>> = self
            .ends
            .iter()
            .map(|&[a, b]| Some([p.index_of(a)?, p.index_of(b)?]))
            .collect();
        let keep = |values: &mut Vec<T>| {
            let mut it = found.iter();
            values.retain(|_| it.next().is_some_and(Option::is_some));
        };
        keep(&mut self.stiffness);
        keep(&mut self.damping);
        if let Some(rest) = self.rest_lengths.as_mut() {
            keep(rest);
        }
        let mut it = found.iter();
        self.ends.retain(|_| it.next().is_some_and(Option::is_some));
        self.pairs = found.into_iter().flatten().collect();
        self.raw_pairs = self
            .pairs
            .iter()
            .map(|&[a, b]| [a as i64, b as i64])
            .collect();
        self.build_tables(p.len(), p.dim);
        Ok(())
    }

    fn apply(
        &self,
        p: &ParticleView<'_, T>,
        _t: T,
        f: &mut [T],
        scratch: &mut Scratch,
    ) -> Result<(), MotesError> {
        // the indices were checked against this many particles on bind; the
        // unchecked reads below rely on it
        if p.len() != self.bound_n || p.x.len() != p.len() * p.dim || p.v.len() != p.x.len() {
            return Err(MotesError::parameter(
                "Springs",
                format!("were added to a system of {} particles", self.bound_n),
                format!("a system of {}", p.len()),
            ));
        }
        let scratch = scratch.get::<SpringScratch<T>>();
        match p.dim {
            2 => self.apply_dim::<2>(p, f, scratch),
            _ => self.apply_dim::<3>(p, f, scratch),
        }
        Ok(())
    }

    fn has_potential(&self) -> bool {
        true
    }

    /// `U = Σ ½ k_s (|Δx| − r)²` (J).
    fn potential_energy(&self, p: &ParticleView<'_, T>) -> T {
        let Some(rest) = &self.rest_lengths else {
            return T::zero();
        };
        let half = T::lit(0.5);
        self.pairs
            .iter()
            .zip(&self.stiffness)
            .zip(rest)
            .map(|((&[a, b], &ks), &r)| {
                let stretch = distance(p, a, b) - r;
                half * ks * stretch * stretch
            })
            .sum()
    }
}

/// `|x_a − x_b|` (m).
fn distance<T: Real>(p: &ParticleView<'_, T>, a: usize, b: usize) -> T {
    let d = p.dim;
    let (xa, xb) = (&p.x[a * d..a * d + d], &p.x[b * d..b * d + d]);
    xa.iter()
        .zip(xb)
        .fold(T::zero(), |s, (&a, &b)| s + (a - b) * (a - b))
        .sqrt()
}

impl<T: Real> DampedSprings<T> {
    /// The tables of the kernels, from the pairs by index: springs by chunk
    /// of particles, runs, and the run kernel's tables when it pays.
    fn build_tables(&mut self, n: usize, dim: usize) {
        // springs by chunk of particles, in spring order (a counting sort); a
        // spring whose ends lie in two chunks is listed in both
        let ch = crate::parallel::CHUNK;
        let chunks = n.div_ceil(ch);
        let mut starts = vec![0usize; chunks + 1];
        for &[a, b] in &self.pairs {
            starts[a / ch + 1] += 1;
            if b / ch != a / ch {
                starts[b / ch + 1] += 1;
            }
        }
        for k in 0..chunks {
            starts[k + 1] += starts[k];
        }
        let mut fill = starts.clone();
        let mut list = vec![0u32; starts[chunks]];
        for (s, &[a, b]) in self.pairs.iter().enumerate() {
            list[fill[a / ch]] = s as u32;
            fill[a / ch] += 1;
            if b / ch != a / ch {
                list[fill[b / ch]] = s as u32;
                fill[b / ch] += 1;
            }
        }
        self.chunk_starts = starts;
        self.chunk_springs = list;
        self.bound_n = n;
        // runs: spring s + 1 continues spring s's run when both ends advance by one
        let mut runs: Vec<[usize; 4]> = Vec::new();
        for (s, &[a, b]) in self.pairs.iter().enumerate() {
            match runs.last_mut() {
                Some(r) if r[0] + r[1] == s && r[2] + r[1] == a && r[3] + r[1] == b => r[1] += 1,
                _ => runs.push([s, 1, a, b]),
            }
        }
        self.runs = runs;
        self.blocked = self.blocked_tables(n, dim);
    }

    /// Two passes. First every spring's `f_a` goes into a buffer, in chunks
    /// of springs that the compiler vectorises (a spring reads only its two
    /// particles). Then each spring adds `f_a` to its first particle and
    /// subtracts it from its second, in spring order; in parallel, each chunk
    /// of particles takes the springs that touch it, in spring order, and
    /// adds only to its own particles. Every particle receives the same
    /// values in the same order either way, so the same bits, with no
    /// atomics and no shared writes.
    fn apply_dim<const D: usize>(
        &self,
        p: &ParticleView<'_, T>,
        f: &mut [T],
        scratch: &mut SpringScratch<T>,
    ) {
        use rayon::prelude::*;
        if let Some(bl) = &self.blocked {
            self.apply_runs::<D>(bl, p, f, scratch);
            return;
        }
        let m = self.pairs.len();
        let buffer = &mut scratch.per_spring;
        if buffer.len() != m * D {
            buffer.clear();
            buffer.resize(m * D, T::zero());
        }
        let this = self;
        crate::parallel::run(m, |split| {
            let ch = crate::parallel::CHUNK;
            if split {
                buffer
                    .par_chunks_mut(ch * D)
                    .enumerate()
                    .for_each(|(k, out)| {
                        dispatch(SpringKernel::<T, D> {
                            this,
                            p,
                            first: k * ch,
                            out,
                        })
                    });
            } else {
                dispatch(SpringKernel::<T, D> {
                    this,
                    p,
                    first: 0,
                    out: buffer,
                });
            }
            let buffer = &*buffer;
            if !split {
                this.scatter::<D>(buffer, 0..m, f, 0);
                return;
            }
            f.par_chunks_mut(ch * D).enumerate().for_each(|(k, fc)| {
                let list = &this.chunk_springs[this.chunk_starts[k]..this.chunk_starts[k + 1]];
                this.scatter::<D>(buffer, list.iter().map(|&s| s as usize), fc, k * ch);
            });
        });
    }

    /// `f_a` of springs `first..first + out.len()/D` into `out` (N), Witkin's
    /// formula. A spring whose ends coincide has no direction: `1/|Δx|` is
    /// taken as 0, which makes its force zero (branch-free, so the loop
    /// vectorises).
    #[inline(always)]
    fn spring_forces<const D: usize>(&self, p: &ParticleView<'_, T>, first: usize, out: &mut [T]) {
        // Measured: for small systems (a chain, a rope) the run kernel is
        // faster; for large ones the gathering kernel vectorises better over
        // its long spans. Both compute the same values.
        const SMALL: usize = 4096;
        if self.pairs.len() >= SMALL {
            self.gathered_forces::<D>(p, first, out);
            return;
        }
        let end = first + out.len() / D;
        let mut r = self.runs.partition_point(|r| r[0] + r[1] <= first);
        let mut s = first;
        while s < end {
            let [start, count, a0, b0] = self.runs[r];
            let hi = (start + count).min(end);
            let out = &mut out[(s - first) * D..(hi - first) * D];
            if count >= 8 {
                self.run_forces::<D>(p, s, a0 + (s - start), b0 + (s - start), out);
            } else {
                self.gathered_forces::<D>(p, s, out);
            }
            s = hi;
            r += 1;
        }
    }

    /// [`spring_forces`](Self::spring_forces) of a run: springs
    /// `first + j` join particles `a + j` and `b + j`.
    #[inline(always)]
    fn run_forces<const D: usize>(
        &self,
        p: &ParticleView<'_, T>,
        first: usize,
        a: usize,
        b: usize,
        out: &mut [T],
    ) {
        let rest = self.rest_lengths.as_deref().unwrap_or(&[]);
        let count = out.len() / D;
        let (xa, xb) = (&p.x[a * D..(a + count) * D], &p.x[b * D..(b + count) * D]);
        let (va, vb) = (&p.v[a * D..(a + count) * D], &p.v[b * D..(b + count) * D]);
        let (ks, kd, r) = (
            &self.stiffness[first..first + count],
            &self.damping[first..first + count],
            &rest[first..first + count],
        );
        let ends = xa
            .chunks_exact(D)
            .zip(xb.chunks_exact(D))
            .zip(va.chunks_exact(D).zip(vb.chunks_exact(D)));
        let params = ks.iter().zip(kd).zip(r);
        for ((((xa, xb), (va, vb)), ((&ks, &kd), &r)), out) in
            ends.zip(params).zip(out.chunks_exact_mut(D))
        {
            let mut dx = [T::zero(); D];
            let mut dv = [T::zero(); D];
            for c in 0..D {
                dx[c] = xa[c] - xb[c];
                dv[c] = va[c] - vb[c];
            }
            witkin(&dx, &dv, ks, kd, r, out);
        }
    }

    /// [`spring_forces`](Self::spring_forces) of springs anywhere, their
    /// particles gathered by index.
    #[allow(unsafe_code)]
    #[inline(always)]
    fn gathered_forces<const D: usize>(
        &self,
        p: &ParticleView<'_, T>,
        first: usize,
        out: &mut [T],
    ) {
        let rest = self.rest_lengths.as_deref().unwrap_or(&[]);
        let count = out.len() / D;
        let pairs = &self.pairs[first..first + count];
        let (ks, kd, r) = (
            &self.stiffness[first..first + count],
            &self.damping[first..first + count],
            &rest[first..first + count],
        );
        for ((((&[a, b], &ks), &kd), &r), out) in pairs
            .iter()
            .zip(ks)
            .zip(kd)
            .zip(r)
            .zip(out.chunks_exact_mut(D))
        {
            let mut dx = [T::zero(); D];
            let mut dv = [T::zero(); D];
            for c in 0..D {
                // SAFETY: `bind` checked a, b < bound_n, and `apply` checked
                // that x and v hold bound_n × D values.
                unsafe {
                    dx[c] = *p.x.get_unchecked(a * D + c) - *p.x.get_unchecked(b * D + c);
                    dv[c] = *p.v.get_unchecked(a * D + c) - *p.v.get_unchecked(b * D + c);
                }
            }
            witkin(&dx, &dv, ks, kd, r, out);
        }
    }

    /// Adds the buffered forces of `springs` (in that order) to the
    /// particles that `f` holds, particles `first..first + f.len()/D`; ends
    /// outside are skipped.
    #[inline(always)]
    fn scatter<const D: usize>(
        &self,
        buffer: &[T],
        springs: impl Iterator<Item = usize>,
        f: &mut [T],
        first: usize,
    ) {
        let end = first + f.len() / D;
        for s in springs {
            let fa = &buffer[s * D..s * D + D];
            let [a, b] = self.pairs[s];
            if (first..end).contains(&a) {
                for c in 0..D {
                    f[(a - first) * D + c] += fa[c];
                }
            }
            if (first..end).contains(&b) {
                for c in 0..D {
                    f[(b - first) * D + c] -= fa[c];
                }
            }
        }
    }

    /// The run kernel's tables, when it pays: many springs that sort into
    /// long runs (a cloth, a lattice, chains). Otherwise `None` and the
    /// gathering kernel runs.
    fn blocked_tables(&self, n: usize, d: usize) -> Option<Blocked<T>> {
        let m = self.pairs.len();
        const MIN_SPRINGS: usize = 4096;
        const MIN_MEAN_RUN: usize = 16;
        if m < MIN_SPRINGS {
            return None;
        }
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by_key(|&s| {
            let [a, b] = self.pairs[s];
            (b as i64 - a as i64, a)
        });
        let mut runs: Vec<[usize; 4]> = Vec::new();
        for (t, &s) in order.iter().enumerate() {
            let [a, b] = self.pairs[s];
            match runs.last_mut() {
                Some(r) if r[0] + r[1] == t && r[2] + r[1] == a && r[3] + r[1] == b => r[1] += 1,
                _ => runs.push([t, 1, a, b]),
            }
        }
        if runs.len() * MIN_MEAN_RUN > m {
            return None;
        }
        let rest = self.rest_lengths.as_deref()?;
        let blocks = |len: usize| len.div_ceil(B) * B;
        let rb: Vec<T> = order.iter().map(|&s| rest[s]).collect();
        let (ks, kd) = (self.stiffness[0], self.damping[0]);
        let same = self.stiffness.iter().all(|&k| k == ks) && self.damping.iter().all(|&k| k == kd);
        let uniform = same.then_some((ks, kd));
        let (kss, kds) = if same {
            (Vec::new(), Vec::new())
        } else {
            (
                order.iter().map(|&s| self.stiffness[s]).collect(),
                order.iter().map(|&s| self.damping[s]).collect(),
            )
        };
        // runs by block of particles they touch (first or second ends)
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); n.div_ceil(B)];
        for (r, &[_, count, a0, b0]) in runs.iter().enumerate() {
            let mut touched: Vec<usize> = (a0 / B..=(a0 + count - 1) / B)
                .chain(b0 / B..=(b0 + count - 1) / B)
                .collect();
            touched.sort_unstable();
            touched.dedup();
            for k in touched {
                lists[k].push(r as u32);
            }
        }
        let mut block_starts = vec![0];
        let mut block_runs = Vec::new();
        for l in lists {
            block_runs.extend(l);
            block_starts.push(block_runs.len());
        }
        Some(Blocked {
            len: blocks(n) * d,
            runs,
            uniform,
            ks: kss,
            kd: kds,
            rest: rb,
            block_starts,
            block_runs,
        })
    }

    /// The run kernel (see [`Blocked`]): positions and velocities into
    /// blocked SoA form, then for each block of particles, the runs that
    /// touch it in run order — first the springs whose first end is in the
    /// block (+f), then those whose second end is (−f) — computed and added
    /// into the block's accumulator, which is then added to the particles.
    /// A spring with its ends in two blocks is computed in both. Parallel
    /// over blocks for large systems, the same bits for any thread count.
    fn apply_runs<const D: usize>(
        &self,
        bl: &Blocked<T>,
        p: &ParticleView<'_, T>,
        f: &mut [T],
        scratch: &mut SpringScratch<T>,
    ) {
        use rayon::prelude::*;
        let stride = bl.len + STAGGER;
        if scratch.blocked.len() != 3 * stride {
            scratch.blocked = vec![T::zero(); 3 * stride];
        }
        let (bx, rest) = scratch.blocked.split_at_mut(stride);
        let (bv, acc) = rest.split_at_mut(stride);
        let (bx, bv, acc) = (&mut bx[..bl.len], &mut bv[..bl.len], &mut acc[..bl.len]);
        let n = p.len();
        let m = self.pairs.len();
        crate::parallel::run(m, |split| {
            let to_soa = |k: usize, xs: &mut [T], vs: &mut [T]| {
                let lo = k * B;
                let hi = (lo + B).min(n);
                for i in lo..hi {
                    for c in 0..D {
                        xs[c * B + i - lo] = p.x[i * D + c];
                        vs[c * B + i - lo] = p.v[i * D + c];
                    }
                }
            };
            if split {
                bx.par_chunks_mut(B * D)
                    .zip(bv.par_chunks_mut(B * D))
                    .enumerate()
                    .for_each(|(k, (xs, vs))| to_soa(k, xs, vs));
            } else {
                for (k, (xs, vs)) in bx.chunks_mut(B * D).zip(bv.chunks_mut(B * D)).enumerate() {
                    to_soa(k, xs, vs);
                }
            }
            let (bx, bv) = (&*bx, &*bv);
            let block = |k: usize, acc: &mut [T], fc: &mut [T]| {
                accumulate_block::<T, D>(bl, bx, bv, k, acc, fc);
            };
            if split {
                acc.par_chunks_mut(B * D)
                    .zip(f.par_chunks_mut(B * D))
                    .enumerate()
                    .for_each(|(k, (acc, fc))| block(k, acc, fc));
            } else {
                for (k, (acc, fc)) in acc.chunks_mut(B * D).zip(f.chunks_mut(B * D)).enumerate() {
                    block(k, acc, fc);
                }
            }
        });
    }
}

/// [`DampedSprings::spring_forces`] as a [`Kernel`]: compiled once per SIMD
/// level.
struct SpringKernel<'a, 'v, T: Real, const D: usize> {
    this: &'a DampedSprings<T>,
    p: &'a ParticleView<'v, T>,
    first: usize,
    out: &'a mut [T],
}

impl<T: Real, const D: usize> Kernel for SpringKernel<'_, '_, T, D> {
    type Output = ();
    #[inline(always)]
    fn run<const L: u8>(self) {
        self.this.spring_forces::<D>(self.p, self.first, self.out);
    }
}

/// [`accumulate_block_at`] as a [`Kernel`].
struct AccumulateKernel<'a, T, const D: usize> {
    bl: &'a Blocked<T>,
    bx: &'a [T],
    bv: &'a [T],
    k: usize,
    acc: &'a mut [T],
    fc: &'a mut [T],
}

impl<T: Real, const D: usize> Kernel for AccumulateKernel<'_, T, D> {
    type Output = ();
    #[inline(always)]
    fn run<const L: u8>(self) {
        accumulate_block_at::<T, D>(self.bl, self.bx, self.bv, self.k, self.acc);
        for (i, fi) in self.fc.chunks_exact_mut(D).enumerate() {
            for (c, fi) in fi.iter_mut().enumerate() {
                *fi += self.acc[c * B + i];
            }
        }
    }
}

/// The spring forces on the particles of block `k` into its accumulator
/// `acc` (`[component][particle in block]`), run by run; see
/// [`DampedSprings::apply_runs`]; then adds it to the block's rows `fc`
/// of the particles' forces (N). Compiled once per SIMD level.
fn accumulate_block<T: Real, const D: usize>(
    bl: &Blocked<T>,
    bx: &[T],
    bv: &[T],
    k: usize,
    acc: &mut [T],
    fc: &mut [T],
) {
    dispatch(AccumulateKernel::<T, D> {
        bl,
        bx,
        bv,
        k,
        acc,
        fc,
    });
}

/// The body of [`accumulate_block`].
#[inline(always)]
fn accumulate_block_at<T: Real, const D: usize>(
    bl: &Blocked<T>,
    bx: &[T],
    bv: &[T],
    k: usize,
    acc: &mut [T],
) {
    acc.fill(T::zero());
    let (lo, hi) = (k * B, (k + 1) * B);
    for &r in &bl.block_runs[bl.block_starts[k]..bl.block_starts[k + 1]] {
        let [s0, count, a0, b0] = bl.runs[r as usize];
        for first_end in [true, false] {
            let (own, other) = if first_end { (a0, b0) } else { (b0, a0) };
            let (j0, j1) = clip(own, count, lo, hi);
            let mut j = j0;
            while j < j1 {
                // a segment: the other ends stay within one block too
                let len = (j1 - j).min(B - (other + j) % B);
                let (a, b) = (a0 + j, b0 + j);
                let seg = |i: usize, c: usize| blk(i, c, D)..blk(i, c, D) + len;
                let ends = Ends::<T, D> {
                    xa: std::array::from_fn(|c| &bx[seg(a, c)]),
                    xb: std::array::from_fn(|c| &bx[seg(b, c)]),
                    va: std::array::from_fn(|c| &bv[seg(a, c)]),
                    vb: std::array::from_fn(|c| &bv[seg(b, c)]),
                    rest: &bl.rest[s0 + j..s0 + j + len],
                };
                let at = own + j - lo;
                let out: [&mut [T]; D] = split_components(acc, at, len);
                match (bl.uniform, first_end) {
                    (Some((ks, kd)), true) => ends.add::<true>(|_| ks, |_| kd, out),
                    (Some((ks, kd)), false) => ends.add::<false>(|_| ks, |_| kd, out),
                    (None, first) => {
                        let (kss, kds) =
                            (&bl.ks[s0 + j..s0 + j + len], &bl.kd[s0 + j..s0 + j + len]);
                        if first {
                            ends.add::<true>(|t| kss[t], |t| kds[t], out)
                        } else {
                            ends.add::<false>(|t| kss[t], |t| kds[t], out)
                        }
                    }
                }
                j += len;
            }
        }
    }
}

/// `len` entries from `at` of each component of a block accumulator.
fn split_components<T, const D: usize>(acc: &mut [T], at: usize, len: usize) -> [&mut [T]; D] {
    let mut rest = acc;
    let mut out: [&mut [T]; D] = std::array::from_fn(|_| Default::default());
    for o in out.iter_mut() {
        let (this, next) = rest.split_at_mut(B);
        *o = &mut this[at..at + len];
        rest = next;
    }
    out
}

/// The two ends of a segment of springs, as contiguous slices.
struct Ends<'a, T, const D: usize> {
    xa: [&'a [T]; D],
    xb: [&'a [T]; D],
    va: [&'a [T]; D],
    vb: [&'a [T]; D],
    rest: &'a [T],
}

impl<T: Real, const D: usize> Ends<'_, T, D> {
    /// Adds Witkin's force on the first ends (`FIRST`), or subtracts it for
    /// the second ends, into `out`. Branch-free, so it vectorises.
    #[inline(always)]
    fn add<const FIRST: bool>(
        &self,
        ks: impl Fn(usize) -> T,
        kd: impl Fn(usize) -> T,
        out: [&mut [T]; D],
    ) {
        let len = self.rest.len();
        #[allow(clippy::needless_range_loop)] // t indexes a dozen slices at once
        for t in 0..len {
            let mut dx = [T::zero(); D];
            let mut dv = [T::zero(); D];
            for c in 0..D {
                dx[c] = self.xa[c][t] - self.xb[c][t];
                dv[c] = self.va[c][t] - self.vb[c][t];
            }
            let mut fa = [T::zero(); D];
            witkin(&dx, &dv, ks(t), kd(t), self.rest[t], &mut fa);
            for c in 0..D {
                if FIRST {
                    out[c][t] += fa[c];
                } else {
                    out[c][t] -= fa[c];
                }
            }
        }
    }
}

impl<T: Real> Declared for DampedSprings<T> {
    const SPEC: Spec = Spec {
        name: "Springs",
        scene_type: "springs",
        category: Category::Force,
        in_scenes: false,
        doc: "Damped springs between particle pairs (Witkin's formula): `f_a = −[k_s (|Δx| − r) + k_d (Δv·Δx)/|Δx|] Δx/|Δx|`, `f_b = −f_a`.",
        params: &[
            Param::new(
                "pairs",
                ParamKind::Pairs,
                "",
                "the particle index pairs, (m, 2)",
            ),
            Param::new(
                "stiffness",
                ParamKind::PerItem,
                "N/m",
                "stiffness k_s, one or one per spring",
            )
            .default(ParamDefault::Number(100.0))
            .min(0.0)
            .tunable(),
            Param::new(
                "damping",
                ParamKind::PerItem,
                "N·s/m",
                "damping k_d, one or one per spring",
            )
            .default(ParamDefault::Number(0.0))
            .min(0.0)
            .tunable(),
            Param::new(
                "rest_lengths",
                ParamKind::PerItem,
                "m",
                "rest length r, one or one per spring",
            )
            .default(ParamDefault::Derived(
                "the distance when the springs are added",
            ))
            .min(0.0),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let m = p.pairs("pairs").len();
        let per = |name: &str| -> Result<Option<Vec<T>>, MotesError> {
            let Some(v) = p.numbers::<T>(name) else {
                return Ok(None);
            };
            if v.len() != 1 && v.len() != m {
                return Err(MotesError::Shape {
                    what: format!("Springs {name}"),
                    expected: format!("({m},) or a scalar"),
                    got: format!("({},)", v.len()),
                });
            }
            Ok(Some(v))
        };
        let ks = per("stiffness")?.unwrap_or_default();
        let kd = per("damping")?.unwrap_or_default();
        let rest = per("rest_lengths")?;
        Self::new(p.pairs("pairs"), &ks, &kd, rest.as_deref())
    }
}
