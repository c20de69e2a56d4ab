//! Mutual gravity between all particles: all-pairs and Barnes–Hut.
//!
//! The force on particle `i` is `f_i = Σ_j G m_i m_j (x_j − x_i) / (|x_j − x_i|² + ε²)^{3/2}`
//! with gravitational constant `G` and softening length `ε` (m).
//!
//! **All pairs** sums every source for every target, in source order, 32
//! targets at a time so that the compiler vectorises over targets (a sum
//! over sources would need reassociation, which changes bits). Cost `n²`.
//!
//! **Barnes–Hut** sorts the particles into a tree of cells (quadtree in 2-D,
//! octree in 3-D), each holding its mass and centre of mass, and replaces a
//! far cell — one whose size `s` and distance `d` from the target satisfy
//! `s < θ d` — by a point mass at its centre. Cost `n log n`; `θ = 0` opens
//! every cell and gives the exact sum. The tree is built in particle order
//! and traversed in child order, so the result does not depend on threads.
//! After the build the particles are copied out in tree order (leaf by
//! leaf), and the targets are walked in that order too: neighbours in space
//! are neighbours in memory, which keeps the walk in cache.
//!
//! Both parallelise over targets: each target's force is one thread's sum in
//! a fixed order, so any thread count gives the same bits.

// index loops over the D components read as the formulas do
#![allow(clippy::needless_range_loop)]

use motes_ode::Real;
use rayon::prelude::*;

use crate::force::Scratch;
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};

use crate::math::check_at_least;
use crate::simd::{Kernel, SimdLevel, dispatch};
use crate::{Force, MotesError, ParticleView};

/// How the n-body sum is computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NBodyMethod<T> {
    /// Every pair, exactly.
    AllPairs,
    /// Barnes–Hut with opening angle `theta` (≥ 0; 0.5 is usual).
    BarnesHut {
        /// Opening angle θ: a cell of size s at distance d is used whole when s < θ d.
        theta: T,
    },
}

/// One cell of the Barnes–Hut tree.
#[derive(Debug, Clone, Copy)]
struct Cell<T> {
    /// Centre of mass (m) and total mass (kg).
    com: [T; 3],
    mass: T,
    /// Geometric centre (m) and half the side length (m).
    center: [T; 3],
    half: T,
    /// First child cell, or 0 for a leaf; children are `first..first + 2^D`.
    first: u32,
    /// Leaf: while building, the first particle of its list (u32::MAX if
    /// empty); once built, where its particles start in tree order.
    head: u32,
    /// Leaf, once built: how many particles it holds.
    count: u32,
}

impl<T: Real> Cell<T> {
    /// An empty leaf centred at `center` (m) with half side `half` (m).
    fn empty(center: [T; 3], half: T) -> Self {
        Self {
            com: [T::zero(); 3],
            mass: T::zero(),
            center,
            half,
            first: 0,
            head: NONE,
            count: 0,
        }
    }
}

/// Mutual gravity between all particles of the system.
#[derive(Debug, Clone)]
pub struct NBodyGravity<T> {
    g: T,
    softening: T,
    method: NBodyMethod<T>,
}

/// The Barnes–Hut tree, rebuilt at every evaluation in storage reused from
/// the last: the force's [`Scratch`].
#[derive(Debug, Clone, Default)]
struct Tree<T> {
    cells: Vec<Cell<T>>,
    /// Leaf particle lists: `next[i]` follows particle `i`.
    next: Vec<u32>,
    /// The particles in tree order (leaf by leaf, in child order), their
    /// positions and masses in that order, and each particle's place in it:
    /// the traversal reads neighbours from contiguous memory.
    order: Vec<u32>,
    rank: Vec<u32>,
    sorted_x: Vec<T>,
    sorted_m: Vec<T>,
    /// Accelerations per unit mass, in tree order.
    sorted_a: Vec<T>,
    /// Scratch stack of the depth-first walk.
    walk: Vec<u32>,
}

const MAX_DEPTH: usize = 40;
const NONE: u32 = u32::MAX;

impl<T: Real> NBodyGravity<T> {
    /// Gravity with constant `g` (m³/(kg·s²), ≥ 0), softening length
    /// `softening` (m, ≥ 0), summed by `method`.
    pub fn new(g: T, softening: T, method: NBodyMethod<T>) -> Result<Self, MotesError> {
        check_at_least("NBodyGravity G", g, 0.0)?;
        check_at_least("NBodyGravity softening", softening, 0.0)?;
        if let NBodyMethod::BarnesHut { theta } = method {
            check_at_least("NBodyGravity theta", theta, 0.0)?;
        }
        Ok(Self {
            g,
            softening,
            method,
        })
    }

    /// Gravitational constant, softening length, method.
    pub fn parameters(&self) -> (T, T, NBodyMethod<T>) {
        (self.g, self.softening, self.method)
    }

    /// The same force in another float type.
    pub fn cast<U: Real>(&self) -> Result<NBodyGravity<U>, MotesError> {
        use crate::math::cast;
        let method = match self.method {
            NBodyMethod::AllPairs => NBodyMethod::AllPairs,
            NBodyMethod::BarnesHut { theta } => NBodyMethod::BarnesHut { theta: cast(theta) },
        };
        NBodyGravity::new(cast(self.g), cast(self.softening), method)
    }

    /// `G m_s (x_s − x) / (r² + ε²)^{3/2}` added into `acc` (no `m_i` yet);
    /// zero for coincident points without softening.
    #[inline(always)]
    fn pull<const D: usize>(&self, x: &[T; D], xs: &[T; D], ms: T, acc: &mut [T; D]) {
        let mut d = [T::zero(); D];
        let mut r2 = self.softening * self.softening;
        for c in 0..D {
            d[c] = xs[c] - x[c];
            r2 += d[c] * d[c];
        }
        let inv = if r2 > T::zero() {
            T::one() / (r2 * r2.sqrt())
        } else {
            T::zero()
        };
        let s = self.g * ms * inv;
        for c in 0..D {
            acc[c] += s * d[c];
        }
    }

    /// The all-pairs sum on the targets `first..first + f.len()/D`, added
    /// into their rows `f` (N), 32 targets at a time against every source.
    /// The targets' positions and sums are held by component
    /// (`[component][target]`), so the loop over targets is one vector
    /// operation per component at any register width, without shuffles;
    /// each pair is [`pull`](Self::pull)'s operations in its order.
    #[inline(always)]
    fn pairs_targets<const D: usize>(&self, x: &[T], m: &[T], first: usize, f: &mut [T]) {
        const LANES: usize = 32;
        let n = m.len();
        let soft2 = self.softening * self.softening;
        for (g, fg) in f.chunks_mut(LANES * D).enumerate() {
            let t0 = first + g * LANES;
            let count = fg.len() / D;
            let mut xt = [[T::zero(); LANES]; D];
            for k in 0..count {
                for (c, xt) in xt.iter_mut().enumerate() {
                    xt[k] = x[(t0 + k) * D + c];
                }
            }
            let mut acc = [[T::zero(); LANES]; D];
            for j in 0..n {
                let xs: [T; D] = std::array::from_fn(|c| x[j * D + c]);
                let gm = self.g * m[j];
                for k in 0..LANES {
                    let d: [T; D] = std::array::from_fn(|c| xs[c] - xt[c][k]);
                    let mut r2 = soft2;
                    for dc in &d {
                        r2 += *dc * *dc;
                    }
                    let inv = if r2 > T::zero() {
                        T::one() / (r2 * r2.sqrt())
                    } else {
                        T::zero()
                    };
                    let s = gm * inv;
                    for c in 0..D {
                        acc[c][k] += s * d[c];
                    }
                }
            }
            for k in 0..count {
                let mi = m[t0 + k];
                for c in 0..D {
                    fg[k * D + c] += mi * acc[c][k];
                }
            }
        }
    }

    /// The Barnes–Hut walk for the targets at tree positions `first..`,
    /// one row of `out` each: their accelerations per unit mass.
    #[inline(always)]
    fn walk_targets<const D: usize>(&self, tr: &Tree<T>, theta2: T, first: usize, out: &mut [T]) {
        for (j, a) in out.chunks_exact_mut(D).enumerate() {
            self.walk::<D>(tr, theta2, first + j, a);
        }
    }

    fn all_pairs<const D: usize>(&self, p: &ParticleView<'_, T>, f: &mut [T]) {
        let n = p.len();
        let (x, m) = (p.x, p.m);
        let targets = |first: usize, f: &mut [T]| {
            dispatch(PairsKernel::<T, D> {
                this: self,
                x,
                m,
                first,
                f,
            })
        };
        // each target costs n pairs: worth splitting from a few hundred
        crate::parallel::run_above(512, n, |split| {
            if split {
                let ch = 256; // targets per task
                f.par_chunks_mut(ch * D)
                    .enumerate()
                    .for_each(|(k, fc)| targets(k * ch, fc));
            } else {
                targets(0, f);
            }
        });
    }

    /// The acceleration per unit mass (m/s², less `m_i`) of the particle
    /// at tree position `k`, into `acc_out`: the Barnes–Hut walk.
    #[inline(always)]
    fn walk<const D: usize>(&self, tr: &Tree<T>, theta2: T, k: usize, acc_out: &mut [T]) {
        let i = tr.order[k];
        let xi: [T; D] = std::array::from_fn(|c| tr.sorted_x[k * D + c]);
        let mut acc = [T::zero(); D];
        let mut stack = [0u32; 8 * MAX_DEPTH + 8];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let cell = &tr.cells[stack[top] as usize];
            if cell.mass == T::zero() {
                continue;
            }
            if cell.first == 0 {
                let (start, end) = (cell.head as usize, (cell.head + cell.count) as usize);
                for q in start..end {
                    if tr.order[q] != i {
                        let xj: [T; D] = std::array::from_fn(|c| tr.sorted_x[q * D + c]);
                        self.pull::<D>(&xi, &xj, tr.sorted_m[q], &mut acc);
                    }
                }
                continue;
            }
            let com: [T; D] = std::array::from_fn(|c| cell.com[c]);
            let mut r2 = T::zero();
            for c in 0..D {
                r2 += (com[c] - xi[c]) * (com[c] - xi[c]);
            }
            let size = T::lit(2.0) * cell.half;
            if size * size < theta2 * r2 {
                self.pull::<D>(&xi, &com, cell.mass, &mut acc);
            } else {
                // children pushed last-first, so they are visited in order
                for ch in (cell.first..cell.first + (1 << D)).rev() {
                    stack[top] = ch;
                    top += 1;
                }
            }
        }
        acc_out.copy_from_slice(&acc);
    }

    fn barnes_hut<const D: usize>(
        &self,
        tree: &mut Tree<T>,
        p: &ParticleView<'_, T>,
        f: &mut [T],
        theta: T,
    ) {
        tree.build::<D>(p);
        let n = p.len();
        let mut sorted_a = std::mem::take(&mut tree.sorted_a);
        sorted_a.clear();
        sorted_a.resize(n * D, T::zero());
        let this = self;
        let tr = &*tree;
        let theta2 = theta * theta;
        crate::parallel::run_above(1024, n, |split| {
            let ch = 512;
            if split {
                sorted_a
                    .par_chunks_mut(ch * D)
                    .enumerate()
                    .for_each(|(k, out)| {
                        dispatch(WalkKernel::<T, D> {
                            this,
                            tr,
                            theta2,
                            first: k * ch,
                            out,
                        })
                    });
                f.par_chunks_mut(ch * D).enumerate().for_each(|(k, fc)| {
                    for (j, fi) in fc.chunks_exact_mut(D).enumerate() {
                        let i = k * ch + j;
                        let a = &sorted_a[tr.rank[i] as usize * D..][..D];
                        for c in 0..D {
                            fi[c] += p.m[i] * a[c];
                        }
                    }
                });
            } else {
                dispatch(WalkKernel::<T, D> {
                    this,
                    tr,
                    theta2,
                    first: 0,
                    out: &mut sorted_a,
                });
                for (i, fi) in f.chunks_exact_mut(D).enumerate() {
                    let a = &sorted_a[tr.rank[i] as usize * D..][..D];
                    for c in 0..D {
                        fi[c] += p.m[i] * a[c];
                    }
                }
            }
        });
        tree.sorted_a = sorted_a;
    }
}

/// [`NBodyGravity::pairs_targets`] as a [`Kernel`]: compiled once per SIMD
/// level.
struct PairsKernel<'a, T: Real, const D: usize> {
    this: &'a NBodyGravity<T>,
    x: &'a [T],
    m: &'a [T],
    first: usize,
    f: &'a mut [T],
}

impl<T: Real, const D: usize> Kernel for PairsKernel<'_, T, D> {
    type Output = ();
    // one division and one square root a pair: 512-bit registers ran it
    // 5–7% slower than 256-bit ones (the bench's nbody scene, f32 and f64)
    const WIDEST: SimdLevel = SimdLevel::Avx2;
    #[inline(always)]
    fn run<const L: u8>(self) {
        self.this
            .pairs_targets::<D>(self.x, self.m, self.first, self.f);
    }
}

/// [`NBodyGravity::walk_targets`] as a [`Kernel`].
struct WalkKernel<'a, T: Real, const D: usize> {
    this: &'a NBodyGravity<T>,
    tr: &'a Tree<T>,
    theta2: T,
    first: usize,
    out: &'a mut [T],
}

impl<T: Real, const D: usize> Kernel for WalkKernel<'_, T, D> {
    type Output = ();
    #[inline(always)]
    fn run<const L: u8>(self) {
        self.this
            .walk_targets::<D>(self.tr, self.theta2, self.first, self.out);
    }
}

impl<T: Real> Tree<T> {
    /// Builds the tree of the current positions (reusing its storage).
    fn build<const D: usize>(&mut self, p: &ParticleView<'_, T>) {
        let n = p.len();
        self.cells.clear();
        self.next.clear();
        self.next.resize(n, NONE);
        if n == 0 {
            return;
        }
        // the bounding cube
        let mut lo = [T::infinity(); 3];
        let mut hi = [T::neg_infinity(); 3];
        for xi in p.x.chunks_exact(D) {
            for c in 0..D {
                lo[c] = lo[c].min(xi[c]);
                hi[c] = hi[c].max(xi[c]);
            }
        }
        let mut center = [T::zero(); 3];
        let mut half = T::zero();
        for c in 0..D {
            center[c] = T::lit(0.5) * (lo[c] + hi[c]);
            half = half.max(T::lit(0.5) * (hi[c] - lo[c]));
        }
        let half = half * T::lit(1.0001) + T::lit(1e-12);
        self.cells.push(Cell::empty(center, half));
        // insert in particle order
        for i in 0..n {
            let xi: [T; D] = std::array::from_fn(|c| p.x[i * D + c]);
            let mut cell = 0usize;
            let mut depth = 0;
            loop {
                if self.cells[cell].first != 0 {
                    cell = self.child_of::<D>(cell, &xi);
                    depth += 1;
                    continue;
                }
                let head = self.cells[cell].head;
                if head == NONE || depth >= MAX_DEPTH {
                    // empty leaf, or as deep as it goes: join its list
                    self.next[i] = head;
                    self.cells[cell].head = i as u32;
                    break;
                }
                // split the leaf and push its particles one level down
                self.split::<D>(cell);
                let mut j = head;
                while j != NONE {
                    let after = self.next[j as usize];
                    let xj: [T; D] = std::array::from_fn(|c| p.x[j as usize * D + c]);
                    let child = self.child_of::<D>(cell, &xj);
                    self.next[j as usize] = self.cells[child].head;
                    self.cells[child].head = j;
                    j = after;
                }
                self.cells[cell].head = NONE;
            }
        }
        // masses and centres of mass, children before parents
        for c in (0..self.cells.len()).rev() {
            let cell = self.cells[c];
            let mut mass = T::zero();
            let mut moment = [T::zero(); 3];
            if cell.first == 0 {
                let mut j = cell.head;
                while j != NONE {
                    let mj = p.m[j as usize];
                    mass += mj;
                    for k in 0..D {
                        moment[k] += mj * p.x[j as usize * D + k];
                    }
                    j = self.next[j as usize];
                }
            } else {
                for ch in cell.first as usize..cell.first as usize + (1 << D) {
                    let child = &self.cells[ch];
                    mass += child.mass;
                    for k in 0..D {
                        moment[k] += child.mass * child.com[k];
                    }
                }
            }
            let cell = &mut self.cells[c];
            cell.mass = mass;
            if mass > T::zero() {
                for k in 0..D {
                    cell.com[k] = moment[k] / mass;
                }
            }
        }
        self.sort_leaves::<D>(p);
    }

    /// Lays the particles out in tree order: a depth-first walk in child
    /// order, each leaf's list in list order (the order the sums use).
    fn sort_leaves<const D: usize>(&mut self, p: &ParticleView<'_, T>) {
        let n = p.len();
        self.order.clear();
        self.rank.clear();
        self.rank.resize(n, 0);
        let mut stack = std::mem::take(&mut self.walk);
        stack.clear();
        stack.push(0);
        while let Some(c) = stack.pop() {
            let cell = self.cells[c as usize];
            if cell.first != 0 {
                for ch in (cell.first..cell.first + (1 << D)).rev() {
                    stack.push(ch);
                }
                continue;
            }
            let start = self.order.len() as u32;
            let mut j = cell.head;
            while j != NONE {
                self.rank[j as usize] = self.order.len() as u32;
                self.order.push(j);
                j = self.next[j as usize];
            }
            let leaf = &mut self.cells[c as usize];
            leaf.head = start;
            leaf.count = self.order.len() as u32 - start;
        }
        self.walk = stack;
        self.sorted_x.clear();
        self.sorted_m.clear();
        for &j in &self.order {
            let j = j as usize;
            self.sorted_x.extend_from_slice(&p.x[j * D..j * D + D]);
            self.sorted_m.push(p.m[j]);
        }
    }

    fn child_of<const D: usize>(&self, cell: usize, x: &[T; D]) -> usize {
        let c = &self.cells[cell];
        let mut octant = 0;
        for k in 0..D {
            if x[k] >= c.center[k] {
                octant |= 1 << k;
            }
        }
        c.first as usize + octant
    }

    fn split<const D: usize>(&mut self, cell: usize) {
        let parent = self.cells[cell];
        let first = self.cells.len() as u32;
        let half = T::lit(0.5) * parent.half;
        for octant in 0..(1 << D) {
            let mut center = parent.center;
            for (k, ck) in center.iter_mut().enumerate().take(D) {
                *ck = if octant & (1 << k) != 0 {
                    *ck + half
                } else {
                    *ck - half
                };
            }
            self.cells.push(Cell::empty(center, half));
        }
        self.cells[cell].first = first;
    }
}

impl<T: Real> Force<T> for NBodyGravity<T> {
    fn depends_on_velocity(&self) -> bool {
        false
    }

    fn name(&self) -> String {
        "NBodyGravity".into()
    }

    fn apply(
        &self,
        p: &ParticleView<'_, T>,
        _t: T,
        f: &mut [T],
        scratch: &mut Scratch,
    ) -> Result<(), MotesError> {
        match (self.method, p.dim) {
            (NBodyMethod::AllPairs, 2) => self.all_pairs::<2>(p, f),
            (NBodyMethod::AllPairs, _) => self.all_pairs::<3>(p, f),
            (NBodyMethod::BarnesHut { theta }, 2) => {
                self.barnes_hut::<2>(scratch.get::<Tree<T>>(), p, f, theta)
            }
            (NBodyMethod::BarnesHut { theta }, _) => {
                self.barnes_hut::<3>(scratch.get::<Tree<T>>(), p, f, theta)
            }
        }
        Ok(())
    }

    fn has_potential(&self) -> bool {
        true
    }

    /// `U = −Σ_{i<j} G m_i m_j / √(r² + ε²)` (J), summed exactly (n²).
    fn potential_energy(&self, p: &ParticleView<'_, T>) -> T {
        let d = p.dim;
        let mut u = T::zero();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let mut r2 = self.softening * self.softening;
                for c in 0..d {
                    let dx = p.x[j * d + c] - p.x[i * d + c];
                    r2 += dx * dx;
                }
                if r2 > T::zero() {
                    u -= self.g * p.m[i] * p.m[j] / r2.sqrt();
                }
            }
        }
        u
    }
}

impl<T: Real> Declared for NBodyGravity<T> {
    const SPEC: Spec = Spec {
        name: "NBodyGravity",
        scene_type: "nbody",
        category: Category::Force,
        in_scenes: true,
        doc: "Mutual gravity: `f_i = Σ_j G m_i m_j (x_j − x_i) / (|x_j − x_i|² + ε²)^{3/2}`.",
        params: &[
            Param::new(
                "G",
                ParamKind::Number,
                "m³/(kg·s²)",
                "gravitational constant",
            )
            .default(ParamDefault::Number(1.0))
            .min(0.0),
            Param::new("softening", ParamKind::Number, "m", "softening length ε")
                .default(ParamDefault::Number(0.01))
                .min(0.0),
            Param::new(
                "method",
                ParamKind::Choice(&["all_pairs", "barnes_hut"]),
                "",
                "exact sum, or a tree (n log n)",
            )
            .default(ParamDefault::Choice("all_pairs")),
            Param::new("theta", ParamKind::Number, "", "Barnes–Hut opening angle")
                .default(ParamDefault::Number(0.5))
                .min(0.0),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let method = match p.choice("method") {
            "barnes_hut" => NBodyMethod::BarnesHut {
                theta: p.number("theta"),
            },
            _ => NBodyMethod::AllPairs,
        };
        Self::new(p.number("G"), p.number("softening"), method)
    }
}
