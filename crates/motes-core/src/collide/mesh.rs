//! A triangle mesh collider: a terrain, a bowl, a statue — any surface given
//! as vertices and triangles, queried through a bounding-volume hierarchy.
//!
//! * **Closed or open.** A mesh whose every edge is shared by exactly two
//!   triangles, once in each direction, is *closed*: a solid, outside being
//!   where the triangles' normals (right-handed, `(v1 − v0) × (v2 − v0)`)
//!   point. Its signed distance takes its sign from the angle-weighted
//!   pseudo-normal of the nearest feature (face, edge or vertex; Bærentzen
//!   and Aanæs 2005), which gives the right side for every point of a
//!   closed, consistently oriented mesh. A closed mesh whose normals point
//!   in is a container (its inside is the free space). Any other mesh is
//!   *open* — a sheet with no inside: its distance is unsigned and its
//!   normal points from the nearest point to the particle, so particles are
//!   kept on the side they come from.
//! * **Continuous detection** (the default): each step's segment is swept
//!   against the triangles grown by the particle's radius — the face
//!   offset along its normal, the edges grown to cylinders, the corners to
//!   balls — through the hierarchy (a slab test per node), and the particle
//!   is stopped at the first time of impact. The sweep stops a particle a
//!   skin of a few hundred ulps of the mesh's size outside the grown
//!   surface, and a segment that starts within the skin and crosses the
//!   surface is stopped where it starts, so rounding never lets a particle
//!   through an edge between two triangles.
//! * **Discrete** contact and resting use the signed distance and normal:
//!   the nearest point by a best-first descent of the hierarchy.
//!
//! The hierarchy is built here (not taken from a crate): the core is
//! generic over `f32`/`f64` [`Real`], which the maintained crates (parry's
//! `Qbvh`, `bvh`) are not, and the queries the response needs — nearest
//! feature with its pseudo-normal, a grown-triangle sweep — are written over
//! it in a few hundred lines. It is built by median splits along the longest
//! axis of the triangles' centroids, ties broken by triangle index, so the
//! same mesh always gives the same tree. The mesh is stored in a canonical
//! order (vertices sorted and exact duplicates welded, each triangle turned
//! to start at its smallest vertex, triangles sorted), so the same triangles
//! given in any order — or read from OBJ, PLY or STL, which order and share
//! vertices differently — collide bitwise alike.

// the formulas read by component, over rows of three
#![allow(clippy::needless_range_loop)]

use motes_ode::Real;
use std::sync::OnceLock;

use super::broad::rows_of;
use super::shapes::ball_entry;
use super::{CastShape, Shape, ShapeCollider, shared_params};
use crate::MotesError;
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};
use crate::math::cast;
use crate::simd::{Kernel, dispatch};

type V3<T> = [T; 3];

#[inline(always)]
fn dot<T: Real>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn sub<T: Real>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn add_scaled<T: Real>(a: &V3<T>, s: T, b: &V3<T>) -> V3<T> {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

#[inline(always)]
fn cross<T: Real>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn unit<T: Real>(a: &V3<T>) -> V3<T> {
    let l = dot(a, a).sqrt();
    if l > T::zero() {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        [T::zero(), T::one(), T::zero()]
    }
}

#[inline(always)]
fn point3<T: Real, const D: usize>(x: &[T; D]) -> V3<T> {
    std::array::from_fn(|c| if c < D { x[c] } else { T::zero() })
}

#[inline(always)]
fn out_d<T: Real, const D: usize>(n: &V3<T>) -> [T; D] {
    std::array::from_fn(|c| n[c])
}

/// The most triangles in a leaf of the hierarchy.
const LEAF: usize = 4;

/// A node of the hierarchy: a box (m) and either two children (`count` =
/// 0: `first` is the right child, the left one follows the node) or the
/// leaf's triangles `first .. first + count`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node<T> {
    lo: V3<T>,
    hi: V3<T>,
    first: u32,
    count: u32,
}

/// The nearest feature of a triangle to a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Feature {
    Face,
    /// Edge `i`: from corner `i` to corner `(i + 1) % 3`.
    Edge(usize),
    /// Corner `i`.
    Vertex(usize),
}

/// A triangle as the queries read it, in the hierarchy's order: what
/// every query reads (its pseudo-normals, read only for the feature a
/// query ends on, are kept apart in [`Pseudo`], so that a descent reads
/// 4 rows a triangle, not 10).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tri<T> {
    v: [V3<T>; 3],
    /// The unit normal.
    n: V3<T>,
}

/// The angle-weighted pseudo-normals (unit) of a triangle's edges and
/// corners (closed meshes; the face normal for open ones).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pseudo<T> {
    edge_n: [V3<T>; 3],
    vert_n: [V3<T>; 3],
}

/// A triangle mesh: its vertices (m) and triangles (three vertex indices
/// each), with the hierarchy its queries go through. Closed and open
/// meshes, the inside test and the sweep are described in
/// `docs/architecture.md` (Collisions).
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleMesh<T> {
    /// Canonical vertices and triangles (see the module docs).
    vertices: Vec<V3<T>>,
    triangles: Vec<[u32; 3]>,
    closed: bool,
    /// The triangles in the hierarchy's leaf order, and their
    /// pseudo-normals.
    tris: Vec<Tri<T>>,
    pseudo: Vec<Pseudo<T>>,
    nodes: Vec<Node<T>>,
    /// The sweep's skin (m): how far outside the grown surface it stops a
    /// particle.
    skin: T,
    /// Lower bounds on the distance to the surface over a grid, built when
    /// the mesh is added to a system ([`Shape::prepare`]) or at the first
    /// query that reads it, so that a mesh only declared or checked never
    /// pays for it.
    clearance: Lazy,
    /// A closed mesh whose normals point in (its inside is the free space).
    container: bool,
}

/// The most cells of a mesh's [`Clearance`] grid (about; 1 byte each).
const CELLS: usize = 1 << 20;
/// The largest gap (cells) a [`Clearance`] grid records.
const CAP: u8 = 32;
/// The subcells along each edge of a band cell of a [`Clearance`] grid.
const SUB: usize = 2;

/// A mesh's [`Clearance`] grid, built once on first use. Equal whether
/// built or not (it is a function of the mesh).
#[derive(Debug, Clone, Default)]
struct Lazy(OnceLock<Clearance>);

impl PartialEq for Lazy {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Where a point is in a [`Clearance`] grid.
#[derive(Debug, Clone, Copy, Default)]
struct Cell {
    /// The cell's index; 0 outside the grid.
    a: usize,
    /// Whether the point is in the grid (and not NaN).
    inside: bool,
    nan: bool,
    /// How far outside the grid (cells, squared; 0 in it).
    out2: f64,
}

/// A grid over a mesh's box grown by a cell: for each cell, a lower bound
/// on the distance from any point of it to the surface, where that
/// distance is positive (outside a closed mesh; anywhere for an open one).
/// A cell is *marked* when it meets the box of a triangle (grown by a
/// margin); a cell `g` cells (Chebyshev) from the nearest marked one is at
/// least `(g − 1) h` from the surface. Marked cells, their neighbours and
/// the cells inside a closed mesh record 0, so the exact queries run there
/// only: the end-of-step test and the sweep of a particle far from the
/// surface (most of a rain) read one byte instead of descending the
/// hierarchy. For the marked cells and their neighbours (the *band*), the
/// signed distance `d_c` of the cell's centre `c` is kept too: the signed
/// distance is 1-Lipschitz, so a point `x` of the cell is at least
/// `d_c − |x − c|` (signed) and at most `|d_c| + |x − c|` (unsigned) from
/// the surface. The first bound lets most of the band skip the exact
/// queries as well; the second starts the nearest-point descents of the
/// rest with a radius, which prunes the hierarchy from the first node and
/// finds the same point (see `TriangleMesh::nearest_within`). Built once
/// from the canonical mesh, so it depends only on the triangles.
#[derive(Debug, Clone)]
struct Clearance {
    /// The lower corner (m) and the side (m) of the cells.
    origin: [f64; 3],
    h: f64,
    /// `1 / h` (1/m): a point's cell, to within a rounding (which the
    /// margin covers).
    inv_h: f64,
    dims: [usize; 3],
    /// `g − 1` per cell (x slowest, z fastest), at most `CAP − 1`.
    gap: Vec<u8>,
    /// Taken off every bound (m): far above the rounding of a distance.
    margin: f64,
    /// Whether the distance is positive outside the grid (not a container).
    outside: bool,
    /// Per cell of the band, where its subcells' distances start in
    /// `sub`; `u32::MAX` elsewhere (nothing known there).
    band: Vec<u32>,
    /// The signed distances (m) of the centres of the band's subcells
    /// (`SUB³` a cell, `x` slowest), rounded down to `f32`; NaN where
    /// none was found.
    sub: Vec<f32>,
    /// Bit `a % 64` of word `a / 64`: whether cell `a` has a gap (is at
    /// least `h` less the margin from the surface) — the gaps' first look,
    /// 64 times smaller, which stays in the cache.
    far: Vec<u64>,
}

impl PartialEq for Clearance {
    /// The same grid, to the bit (the centre distances' NaNs included).
    fn eq(&self, o: &Self) -> bool {
        let bits = |v: &[f32]| v.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        self.origin == o.origin
            && self.h == o.h
            && self.inv_h == o.inv_h
            && self.dims == o.dims
            && self.gap == o.gap
            && self.margin == o.margin
            && self.outside == o.outside
            && self.band == o.band
            && bits(&self.sub) == bits(&o.sub)
    }
}

impl Clearance {
    /// The grid of `mesh` (its hierarchy built).
    fn new<T: Real>(mesh: &TriangleMesh<T>) -> Self {
        let f = |v: T| v.to_f64().unwrap_or(f64::NAN);
        let root = &mesh.nodes[0];
        let (lo, hi) = (root.lo.map(f), root.hi.map(f));
        let mut size = 1e-300f64;
        for c in 0..3 {
            size = size.max(lo[c].abs()).max(hi[c].abs()).max(hi[c] - lo[c]);
        }
        // cells about a triangle's size, within the budget
        let mut mean = 0.0;
        for t in &mesh.tris {
            let mut e = 0.0f64;
            for c in 0..3 {
                let vs = t.v.map(|v| f(v[c]));
                e = e.max(vs[0].max(vs[1]).max(vs[2]) - vs[0].min(vs[1]).min(vs[2]));
            }
            mean += e / mesh.tris.len() as f64;
        }
        let mut h = mean.max(size * 1e-6);
        let dims_of = |h: f64| -> [usize; 3] {
            std::array::from_fn(|c| ((hi[c] - lo[c]) / h).floor() as usize + 3)
        };
        while dims_of(h).iter().product::<usize>() > CELLS {
            h *= 1.1;
        }
        let dims = dims_of(h);
        let origin: [f64; 3] = std::array::from_fn(|c| lo[c] - h);
        let eps = f(T::epsilon());
        let margin = 1e-3 * h + 1024.0 * eps * size;
        let at = |i: usize, j: usize, k: usize| (i * dims[1] + j) * dims[2] + k;
        let cell = |x: f64, c: usize| -> usize {
            (((x - origin[c]) / h).floor().max(0.0) as usize).min(dims[c] - 1)
        };
        // 0: marked (the surface may pass); 255: not reached yet
        let mut gap = vec![u8::MAX; dims.iter().product()];
        let mut queue: Vec<u32> = Vec::new();
        for t in &mesh.tris {
            let r: [[usize; 2]; 3] = std::array::from_fn(|c| {
                let vs = t.v.map(|v| f(v[c]));
                [
                    cell(vs[0].min(vs[1]).min(vs[2]) - margin, c),
                    cell(vs[0].max(vs[1]).max(vs[2]) + margin, c),
                ]
            });
            for i in r[0][0]..=r[0][1] {
                for j in r[1][0]..=r[1][1] {
                    for k in r[2][0]..=r[2][1] {
                        let a = at(i, j, k);
                        if gap[a] != 0 {
                            gap[a] = 0;
                            queue.push(a as u32);
                        }
                    }
                }
            }
        }
        // Chebyshev gaps: a breadth-first search from the marked cells over
        // the 26 neighbours, up to CAP
        let mut level = 0u8;
        while !queue.is_empty() && level + 1 < CAP {
            level += 1;
            let mut next = Vec::new();
            for &a in &queue {
                let a = a as usize;
                let (i, j, k) = (
                    a / (dims[1] * dims[2]),
                    (a / dims[2]) % dims[1],
                    a % dims[2],
                );
                for di in i.saturating_sub(1)..=(i + 1).min(dims[0] - 1) {
                    for dj in j.saturating_sub(1)..=(j + 1).min(dims[1] - 1) {
                        for dk in k.saturating_sub(1)..=(k + 1).min(dims[2] - 1) {
                            let b = at(di, dj, dk);
                            if gap[b] == u8::MAX {
                                gap[b] = level;
                                next.push(b as u32);
                            }
                        }
                    }
                }
            }
            queue = next;
        }
        // cell gap g ≥ 1 bounds the distance by (g − 1) h; unreached: CAP
        for g in &mut gap {
            *g = if *g == u8::MAX {
                CAP - 1
            } else {
                g.saturating_sub(1)
            };
        }
        // the distances of the band's subcell centres (rounded down to f32,
        // so that they stay below the distance); each descent starts from
        // the bound the previous subcell gives (the distance is
        // 1-Lipschitz), which finds the same point (`nearest_within`) at a
        // fraction of the cost
        let slab = dims[1] * dims[2];
        let fill = |i: usize| -> Vec<f32> {
            let mut out = Vec::new();
            let mut previous: Option<(V3<f64>, f64)> = None;
            for b in 0..slab {
                if gap[i * slab + b] != 0 {
                    continue;
                }
                let ijk = [i, b / dims[2], b % dims[2]];
                for s in 0..SUB * SUB * SUB {
                    let sijk = [s / (SUB * SUB), (s / SUB) % SUB, s % SUB];
                    let c: V3<f64> = std::array::from_fn(|c| {
                        origin[c] + (ijk[c] as f64 + (sijk[c] as f64 + 0.5) / SUB as f64) * h
                    });
                    let p: V3<T> = c.map(T::lit);
                    let near = previous
                        .and_then(|(q, d)| {
                            let step = sub(&c, &q);
                            let u = (d + dot(&step, &step).sqrt()) * (1.0 + 1e-3) + margin;
                            let u = T::lit(u);
                            mesh.nearest_within(&p, u * u)
                        })
                        .or_else(|| mesh.nearest_within(&p, T::infinity()));
                    let Some((q, d2, pn)) = near else {
                        out.push(f32::NAN);
                        continue;
                    };
                    let mut d = f(d2.sqrt());
                    if mesh.closed && dot(&sub(&p, &q), &pn) < T::zero() {
                        d = -d;
                    }
                    previous = Some((c, d.abs()));
                    let down = d as f32;
                    out.push(if down as f64 > d {
                        down.next_down()
                    } else {
                        down
                    });
                }
            }
            out
        };
        // each slab on its own: the same values on any number of threads
        let slabs: Vec<Vec<f32>> = crate::parallel::run(mesh.tris.len(), |split| {
            if split {
                use rayon::prelude::*;
                (0..dims[0]).into_par_iter().map(fill).collect()
            } else {
                (0..dims[0]).map(fill).collect()
            }
        });
        let subs: Vec<f32> = slabs.concat();
        let mut band = vec![u32::MAX; gap.len()];
        let mut next = 0u32;
        for (a, g) in gap.iter().enumerate() {
            if *g == 0 {
                band[a] = next;
                next += (SUB * SUB * SUB) as u32;
            }
        }
        if mesh.closed {
            // the cells off the surface, in connected pieces (6
            // neighbours): each is wholly inside or outside; a piece
            // inside knows nothing
            let mut piece = vec![u32::MAX; gap.len()];
            let mut stack = Vec::new();
            let mut inside = Vec::new();
            for start in 0..gap.len() {
                if gap[start] == 0 || piece[start] != u32::MAX {
                    continue;
                }
                let id = inside.len() as u32;
                let (i, j, k) = (
                    start / (dims[1] * dims[2]),
                    (start / dims[2]) % dims[1],
                    start % dims[2],
                );
                let p: V3<T> =
                    std::array::from_fn(|c| T::lit(origin[c] + ([i, j, k][c] as f64 + 0.5) * h));
                inside.push(mesh.signed_distance(&p) < T::zero());
                piece[start] = id;
                stack.push(start);
                while let Some(a) = stack.pop() {
                    let (i, j, k) = (
                        a / (dims[1] * dims[2]),
                        (a / dims[2]) % dims[1],
                        a % dims[2],
                    );
                    let mut visit = |b: usize| {
                        if gap[b] != 0 && piece[b] == u32::MAX {
                            piece[b] = id;
                            stack.push(b);
                        }
                    };
                    if i > 0 {
                        visit(at(i - 1, j, k));
                    }
                    if i + 1 < dims[0] {
                        visit(at(i + 1, j, k));
                    }
                    if j > 0 {
                        visit(at(i, j - 1, k));
                    }
                    if j + 1 < dims[1] {
                        visit(at(i, j + 1, k));
                    }
                    if k > 0 {
                        visit(at(i, j, k - 1));
                    }
                    if k + 1 < dims[2] {
                        visit(at(i, j, k + 1));
                    }
                }
            }
            for (g, p) in gap.iter_mut().zip(&piece) {
                if *p != u32::MAX && inside[*p as usize] {
                    *g = 0;
                }
            }
        }
        let mut far = vec![0u64; gap.len().div_ceil(64)];
        for (a, &g) in gap.iter().enumerate() {
            far[a / 64] |= ((g >= 1) as u64) << (a % 64);
        }
        Self {
            origin,
            h,
            inv_h: 1.0 / h,
            dims,
            gap,
            margin,
            outside: !mesh.container,
            band,
            sub: subs,
            far,
        }
    }

    /// A lower bound (m, ≥ 0) on the distance of `x` from the surface
    /// where that distance is positive; 0 when none is known.
    #[inline(always)]
    fn at<T: Real>(&self, x: &V3<T>) -> T {
        let cell = self.locate(x);
        let (g, first) = self.look(&cell);
        T::lit(self.settle(x, &cell, g, first))
    }

    /// [`at`](Self::at) for the `candidates` of a group (bit `k`: row `k`
    /// of `x`, `D` columns) into `out`, where only whether it exceeds
    /// `need[k]` (m) matters: `out[k]` is `at(x_k)`, or a lower bound of
    /// it above `need[k]`. In passes over the group, each without a
    /// branch that depends on what it reads, so that the group's look-ups
    /// overlap in memory: every candidate's cell and its far bit (a table
    /// that stays in the cache; a far cell gives `h` less the margin,
    /// which is all most steps need); then the gap and the band entry of
    /// the rest; then their bounds, from the band's distances.
    #[inline(always)]
    fn at_group<T: Real, const D: usize>(
        &self,
        x: &[T],
        candidates: u64,
        need: &[T; 64],
        out: &mut [T; 64],
    ) {
        let row = |k: usize| point3::<T, D>(x[k * D..(k + 1) * D].try_into().expect("rows of D"));
        let cheap = T::lit((self.h - self.margin).max(0.0));
        let mut cells = [Cell::default(); 64];
        let mut slow = 0u64;
        let mut left = candidates;
        while left != 0 {
            let k = left.trailing_zeros() as usize;
            left &= left - 1;
            let cell = self.locate(&row(k));
            let a = cell.a;
            let far = cell.inside && self.far.get(a / 64).is_some_and(|w| w >> (a % 64) & 1 == 1);
            out[k] = cheap;
            slow |= (!(far && cheap > need[k]) as u64) << k;
            cells[k] = cell;
        }
        let mut looked = [(0u8, u32::MAX); 64];
        let mut left = slow;
        while left != 0 {
            let k = left.trailing_zeros() as usize;
            left &= left - 1;
            looked[k] = self.look(&cells[k]);
        }
        while slow != 0 {
            let k = slow.trailing_zeros() as usize;
            slow &= slow - 1;
            let (g, first) = looked[k];
            out[k] = T::lit(self.settle(&row(k), &cells[k], g, first));
        }
    }

    /// The cell of `x`: its index (0 outside the grid), whether it is in
    /// the grid, and how far outside (in cells, squared).
    #[inline(always)]
    fn locate<T: Real>(&self, x: &V3<T>) -> Cell {
        let mut a = 0usize;
        let mut out2 = 0.0;
        let mut inside = true;
        let mut nan = false;
        for c in 0..3 {
            let u = (x[c].to_f64().unwrap_or(f64::NAN) - self.origin[c]) * self.inv_h;
            nan |= u.is_nan();
            let within = u >= 0.0 && u < self.dims[c] as f64;
            inside &= within;
            // outside the grid: a cell's width from the surface, at least
            let below = -u.min(0.0);
            let above = (u - self.dims[c] as f64).max(0.0);
            out2 += (below + above) * (below + above);
            a = a * self.dims[c] + if within { u as i64 as usize } else { 0 };
        }
        Cell {
            a: if inside { a } else { 0 },
            inside: inside && !nan,
            nan,
            out2,
        }
    }

    /// The gap and the band entry of a cell in the grid (`(0,
    /// u32::MAX)` outside it).
    #[inline(always)]
    fn look(&self, cell: &Cell) -> (u8, u32) {
        if cell.inside {
            (self.gap[cell.a], self.band[cell.a])
        } else {
            (0, u32::MAX)
        }
    }

    /// The bound of [`at`](Self::at) (m) at `x` in `cell`, of gap `g` and
    /// band entry `first`.
    #[inline(always)]
    fn settle<T: Real>(&self, x: &V3<T>, cell: &Cell, g: u8, first: u32) -> f64 {
        if cell.nan {
            0.0
        } else if !cell.inside {
            let far = (cell.out2.sqrt() + 1.0) * self.h - self.margin;
            if self.outside && far > 0.0 { far } else { 0.0 }
        } else if g != 0 {
            (g as f64 * self.h - self.margin).max(0.0)
        } else {
            match self.centre_of(x, cell.a, first) {
                Some((dc, off)) => (dc - off - self.margin).max(0.0),
                None => 0.0,
            }
        }
    }

    /// An upper bound (m) on the distance of `x` from the surface, where
    /// the grid knows one (in the band).
    #[inline(always)]
    fn reach<T: Real>(&self, x: &V3<T>) -> Option<T> {
        let cell = self.locate(x);
        let (g, first) = self.look(&cell);
        if !cell.inside || g != 0 {
            return None;
        }
        self.centre_of(x, cell.a, first)
            .map(|(dc, off)| T::lit(dc.abs() + off + self.margin))
    }

    /// The distance (m) of the centre of the subcell of cell `a` (in the
    /// band, its subcells from `first` in `sub`) that holds `x`, and the
    /// distance (m) from that centre to `x`; `None` where it is not known.
    #[inline(always)]
    fn centre_of<T: Real>(&self, x: &V3<T>, a: usize, first: u32) -> Option<(f64, f64)> {
        if first == u32::MAX {
            return None;
        }
        let ijk = [
            a / (self.dims[1] * self.dims[2]),
            (a / self.dims[2]) % self.dims[1],
            a % self.dims[2],
        ];
        let x: V3<f64> = x.map(|c| c.to_f64().unwrap_or(f64::NAN));
        // the subcell: any would give a bound, the one holding x the best
        let mut s = 0;
        let mut centre = [0.0; 3];
        for c in 0..3 {
            let u = ((x[c] - self.origin[c]) * self.inv_h - ijk[c] as f64) * SUB as f64;
            let k = (u.max(0.0) as usize).min(SUB - 1);
            s = s * SUB + k;
            centre[c] = self.origin[c] + (ijk[c] as f64 + (k as f64 + 0.5) / SUB as f64) * self.h;
        }
        let dc = self.sub[first as usize + s];
        if dc.is_nan() {
            return None;
        }
        let e = sub(&x, &centre);
        Some((dc as f64, dot(&e, &e).sqrt()))
    }
}

impl<T: Real> TriangleMesh<T> {
    /// The mesh of `vertices` (m, `(n, 3)`) and `triangles` (`(m, 3)`
    /// indices into `vertices`). Refuses non-finite vertices, indices out
    /// of range, degenerate triangles (a repeated corner, or three corners
    /// on a line), a mesh without triangles, and a watertight mesh whose
    /// triangles are not consistently oriented.
    pub fn new(vertices: &[V3<T>], triangles: &[[i64; 3]]) -> Result<Self, MotesError> {
        if triangles.is_empty() {
            return Err(MotesError::parameter(
                "TriangleMesh triangles",
                "must hold at least one triangle",
                "none",
            ));
        }
        if vertices.len() > u32::MAX as usize || triangles.len() > u32::MAX as usize {
            return Err(MotesError::parameter(
                "TriangleMesh",
                "must have fewer than 2^32 vertices and triangles",
                format!("{} and {}", vertices.len(), triangles.len()),
            ));
        }
        for (i, v) in vertices.iter().enumerate() {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(MotesError::parameter(
                    format!("TriangleMesh vertices[{i}]"),
                    "must be finite",
                    format!("{v:?}"),
                ));
            }
        }
        let n = vertices.len() as i64;
        for (k, t) in triangles.iter().enumerate() {
            if let Some(&i) = t.iter().find(|&&i| !(0..n).contains(&i)) {
                return Err(MotesError::parameter(
                    format!("TriangleMesh triangles[{k}]"),
                    format!("must index the {n} vertices (0 to {})", n - 1),
                    format!("{t:?} (index {i})"),
                ));
            }
        }
        // weld exact duplicates, in sorted order
        let mut order: Vec<u32> = (0..vertices.len() as u32).collect();
        // −0 as +0, so that the order of the input does not pick between them
        let key = |i: u32| vertices[i as usize].map(|c| c + T::zero());
        order.sort_by(|&a, &b| {
            let (p, q) = (key(a), key(b));
            p[0].partial_cmp(&q[0])
                .unwrap()
                .then(p[1].partial_cmp(&q[1]).unwrap())
                .then(p[2].partial_cmp(&q[2]).unwrap())
                .then(a.cmp(&b))
        });
        let mut remap = vec![0u32; vertices.len()];
        let mut canon: Vec<V3<T>> = Vec::new();
        for &i in &order {
            let v = key(i);
            if canon.last() != Some(&v) {
                canon.push(v);
            }
            remap[i as usize] = canon.len() as u32 - 1;
        }
        let mut tris: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
        for (k, t) in triangles.iter().enumerate() {
            let c = t.map(|i| remap[i as usize]);
            let [a, b, d] = c.map(|i| canon[i as usize]);
            let e1 = sub(&b, &a);
            let e2 = sub(&d, &a);
            let e3 = sub(&d, &b);
            let area2 = dot(&cross(&e1, &e2), &cross(&e1, &e2));
            let longest = dot(&e1, &e1).max(dot(&e2, &e2)).max(dot(&e3, &e3));
            // |e1 × e2| ≥ 64 ε |e|²: the normal is a direction, not rounding
            let tiny = T::lit(64.0) * T::epsilon() * longest;
            if c[0] == c[1] || c[1] == c[2] || c[0] == c[2] || !(area2 > tiny * tiny) {
                return Err(MotesError::parameter(
                    format!("TriangleMesh triangles[{k}]"),
                    "must not be degenerate (its corners must be three distinct points off one line)",
                    format!("{t:?}"),
                ));
            }
            // start at the smallest index, keeping the orientation
            let m = (0..3).min_by_key(|&j| c[j]).unwrap();
            tris.push([c[m], c[(m + 1) % 3], c[(m + 2) % 3]]);
        }
        tris.sort_unstable();
        tris.dedup();
        // keep only the vertices the triangles use
        let mut used = vec![u32::MAX; canon.len()];
        let mut verts = Vec::new();
        for t in &tris {
            for &i in t {
                used[i as usize] = 0;
            }
        }
        for (i, u) in used.iter_mut().enumerate() {
            if *u == 0 {
                *u = verts.len() as u32;
                verts.push(canon[i]);
            }
        }
        for t in &mut tris {
            *t = t.map(|i| used[i as usize]);
        }
        Self::build(verts, tris)
    }

    /// The mesh of canonical vertices and triangles.
    fn build(vertices: Vec<V3<T>>, triangles: Vec<[u32; 3]>) -> Result<Self, MotesError> {
        let normals: Vec<V3<T>> = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                unit(&cross(&sub(&b, &a), &sub(&c, &a)))
            })
            .collect();
        // edges: (low, high, triangle, corner, forward)
        let mut edges: Vec<(u32, u32, u32, u8, bool)> = Vec::with_capacity(3 * triangles.len());
        for (k, t) in triangles.iter().enumerate() {
            for j in 0..3 {
                let (p, q) = (t[j], t[(j + 1) % 3]);
                edges.push((p.min(q), p.max(q), k as u32, j as u8, p < q));
            }
        }
        edges.sort_unstable();
        let mut closed = true;
        let mut bad_orientation = None;
        let mut i = 0;
        // the other triangle across each edge (closed meshes)
        let mut across = vec![[u32::MAX; 3]; triangles.len()];
        while i < edges.len() {
            let mut j = i;
            while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
                j += 1;
            }
            if j - i == 2 {
                let (e, f) = (edges[i], edges[i + 1]);
                if e.4 == f.4 {
                    bad_orientation.get_or_insert((e.0, e.1));
                }
                across[e.2 as usize][e.3 as usize] = f.2;
                across[f.2 as usize][f.3 as usize] = e.2;
            } else {
                closed = false;
            }
            i = j;
        }
        if closed && let Some((p, q)) = bad_orientation {
            return Err(MotesError::parameter(
                "TriangleMesh triangles",
                "of a watertight mesh must be consistently oriented (each edge once in each direction: the triangles' corners all counter-clockwise seen from outside)",
                format!(
                    "the edge between vertices {:?} and {:?} twice in the same direction",
                    vertices[p as usize], vertices[q as usize]
                ),
            ));
        }
        // angle-weighted pseudo-normals
        let mut vert_sum = vec![[T::zero(); 3]; vertices.len()];
        for (k, t) in triangles.iter().enumerate() {
            for j in 0..3 {
                let p = vertices[t[j] as usize];
                let a = unit(&sub(&vertices[t[(j + 1) % 3] as usize], &p));
                let b = unit(&sub(&vertices[t[(j + 2) % 3] as usize], &p));
                let angle = dot(&a, &b).max(-T::one()).min(T::one()).acos();
                vert_sum[t[j] as usize] = add_scaled(&vert_sum[t[j] as usize], angle, &normals[k]);
            }
        }
        let per_tri: Vec<(Tri<T>, Pseudo<T>)> = triangles
            .iter()
            .enumerate()
            .map(|(k, t)| {
                let n = normals[k];
                let edge_n = std::array::from_fn(|j| {
                    if closed {
                        let o = normals[across[k][j] as usize];
                        unit(&[n[0] + o[0], n[1] + o[1], n[2] + o[2]])
                    } else {
                        n
                    }
                });
                let vert_n = std::array::from_fn(|j| {
                    if closed {
                        unit(&vert_sum[t[j] as usize])
                    } else {
                        n
                    }
                });
                (
                    Tri {
                        v: t.map(|i| vertices[i as usize]),
                        n,
                    },
                    Pseudo { edge_n, vert_n },
                )
            })
            .collect();
        let (per_tri, per_pseudo): (Vec<Tri<T>>, Vec<Pseudo<T>>) = per_tri.into_iter().unzip();
        // the hierarchy
        let centroids: Vec<V3<T>> = per_tri
            .iter()
            .map(|t| std::array::from_fn(|c| (t.v[0][c] + t.v[1][c] + t.v[2][c]) / T::lit(3.0)))
            .collect();
        let mut index: Vec<u32> = (0..per_tri.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * per_tri.len() / LEAF + 1);
        split(&per_tri, &centroids, &mut index, 0, &mut nodes);
        let tris: Vec<Tri<T>> = index.iter().map(|&i| per_tri[i as usize]).collect();
        let pseudo: Vec<Pseudo<T>> = index.iter().map(|&i| per_pseudo[i as usize]).collect();
        let mut size = T::zero();
        for v in &vertices {
            for c in v {
                size = size.max(c.abs());
            }
        }
        let skin = T::lit(256.0) * T::epsilon() * size.max(T::min_positive_value());
        let mut mesh = Self {
            vertices,
            triangles,
            closed,
            tris,
            pseudo,
            nodes,
            skin,
            clearance: Lazy::default(),
            container: false,
        };
        if closed {
            // inside out when a point far outside its box is behind it
            let (lo, hi) = (mesh.nodes[0].lo, mesh.nodes[0].hi);
            let far: [T; 3] = std::array::from_fn(|c| hi[c] + (hi[c] - lo[c]) + T::one());
            mesh.container = !(mesh.signed_distance(&far) > T::zero());
        }
        Ok(mesh)
    }

    /// The vertices (m), in the mesh's canonical order (sorted, exact
    /// duplicates welded, unused ones dropped).
    pub fn vertices(&self) -> &[[T; 3]] {
        &self.vertices
    }
    /// The triangles (indices into [`vertices`](Self::vertices)), canonical.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
    /// Whether the mesh is closed (a solid with an inside).
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// The clearance grid, built on the first call.
    #[inline(always)]
    fn grid(&self) -> &Clearance {
        self.clearance.0.get_or_init(|| Clearance::new(self))
    }

    /// The nearest point of the mesh to `x`, the squared distance (m²) and
    /// the pseudo-normal of the feature it is on: a best-first descent of
    /// the hierarchy (nearer child first; a node farther than the best so
    /// far is skipped).
    fn nearest(&self, x: &V3<T>) -> (V3<T>, T, V3<T>) {
        // the grid where it is built (never building it: its own build
        // asks for distances)
        if let Some(u) = self.clearance.0.get().and_then(|g| g.reach(x))
            && let Some(near) = self.nearest_within(x, u * u)
        {
            return near;
        }
        self.nearest_within(x, T::infinity()).unwrap_or((
            self.tris[0].v[0],
            T::infinity(),
            self.pseudo[0].vert_n[0],
        ))
    }

    /// [`nearest`](Self::nearest) among the points closer than `√below`
    /// (m); `None` when there is none. The same descent with `below` as its
    /// best distance so far: the triangles it visits keep their order, so
    /// when the nearest point is closer than `√below` it is the one the
    /// unbounded descent finds, to the bit.
    fn nearest_within(&self, x: &V3<T>, below: T) -> Option<(V3<T>, T, V3<T>)> {
        // compiled for the chosen SIMD level (called out of line from the
        // shape's closures, it would otherwise run as the baseline's code)
        dispatch(Descent {
            mesh: self,
            x,
            below,
        })
    }

    /// [`nearest_within`](Self::nearest_within)'s descent.
    #[inline(always)]
    fn descend(&self, x: &V3<T>, below: T) -> Option<(V3<T>, T, V3<T>)> {
        let mut best = below;
        let mut point = self.tris[0].v[0];
        let mut found = None;
        let mut stack = [0u32; 64];
        let mut top = 1;
        stack[0] = 0;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if box_distance2(node, x) >= best {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for (k, t) in self.tris[first..first + node.count as usize]
                    .iter()
                    .enumerate()
                {
                    let (p, f) = closest_on_triangle(t, x);
                    let d = sub(x, &p);
                    let d2 = dot(&d, &d);
                    if d2 < best {
                        best = d2;
                        point = p;
                        found = Some((first + k, f));
                    }
                }
                continue;
            }
            let i = stack[top] + 1;
            let (l, r) = (i, node.first);
            let (dl, dr) = (
                box_distance2(&self.nodes[l as usize], x),
                box_distance2(&self.nodes[r as usize], x),
            );
            // the nearer child on top
            let (far, near) = if dl <= dr { (r, l) } else { (l, r) };
            stack[top] = far;
            stack[top + 1] = near;
            top += 2;
        }
        let (k, f) = found?;
        let pn = match f {
            Feature::Face => self.tris[k].n,
            Feature::Edge(j) => self.pseudo[k].edge_n[j],
            Feature::Vertex(j) => self.pseudo[k].vert_n[j],
        };
        Some((point, best, pn))
    }

    /// The normal at `x` from its nearest point, squared distance and
    /// pseudo-normal ([`nearest`](Self::nearest)): from the nearest point
    /// towards `x` (away from it inside a closed mesh); on the surface, the
    /// pseudo-normal.
    #[inline(always)]
    fn normal_from(&self, x: &V3<T>, (p, d2, pn): (V3<T>, T, V3<T>)) -> V3<T> {
        if !(d2 > T::zero()) {
            return pn;
        }
        let n = unit(&sub(x, &p));
        if self.closed && dot(&n, &pn) < T::zero() {
            n.map(|c| -c)
        } else {
            n
        }
    }

    /// The first impact of the segment `a` → `b` with the triangles grown
    /// by `r`: through the hierarchy, each node's box grown by `r` and the
    /// skin, nodes the segment meets after the best impact so far skipped.
    fn first_impact(&self, a: &V3<T>, b: &V3<T>, r: T) -> Option<(T, V3<T>)> {
        // compiled for the chosen SIMD level, as `nearest_within`
        dispatch(Impact {
            mesh: self,
            a,
            b,
            r,
        })
    }

    /// [`first_impact`](Self::first_impact)'s descent.
    #[inline(always)]
    fn impact(&self, a: &V3<T>, b: &V3<T>, r: T) -> Option<(T, V3<T>)> {
        let grow = r + self.skin;
        let w = sub(b, a);
        let inv: V3<T> = w.map(|c| T::one() / c);
        let mut best: Option<(T, V3<T>)> = None;
        let mut stack = [0u32; 64];
        let mut top = 1;
        stack[0] = 0;
        while top > 0 {
            top -= 1;
            let at = stack[top];
            let node = &self.nodes[at as usize];
            let limit = best.map_or(T::one(), |(s, _)| s);
            if !segment_meets_box(node, a, &inv, grow, limit) {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                let leaf = first..first + node.count as usize;
                for (t, ps) in self.tris[leaf.clone()].iter().zip(&self.pseudo[leaf]) {
                    if let Some((s, n)) = sweep_triangle(t, ps, a, &w, grow, self.closed)
                        && best.is_none_or(|(s0, _)| s < s0)
                    {
                        best = Some((s, n));
                    }
                }
                continue;
            }
            stack[top] = node.first;
            stack[top + 1] = at + 1;
            top += 2;
        }
        best
    }
}

/// A nearest-point descent as a [`Kernel`].
struct Descent<'a, T> {
    mesh: &'a TriangleMesh<T>,
    x: &'a V3<T>,
    below: T,
}

impl<T: Real> Kernel for Descent<'_, T> {
    type Output = Option<(V3<T>, T, V3<T>)>;
    #[inline(always)]
    fn run<const L: u8>(self) -> Self::Output {
        self.mesh.descend(self.x, self.below)
    }
}

/// A sweep through the hierarchy as a [`Kernel`].
struct Impact<'a, T> {
    mesh: &'a TriangleMesh<T>,
    a: &'a V3<T>,
    b: &'a V3<T>,
    r: T,
}

impl<T: Real> Kernel for Impact<'_, T> {
    type Output = Option<(T, V3<T>)>;
    #[inline(always)]
    fn run<const L: u8>(self) -> Self::Output {
        self.mesh.impact(self.a, self.b, self.r)
    }
}

/// Builds the subtree of `index[..]` (triangles) at the end of `nodes`.
fn split<T: Real>(
    tris: &[Tri<T>],
    centroids: &[V3<T>],
    index: &mut [u32],
    offset: usize,
    nodes: &mut Vec<Node<T>>,
) {
    let mut lo = [T::infinity(); 3];
    let mut hi = [T::neg_infinity(); 3];
    let mut clo = [T::infinity(); 3];
    let mut chi = [T::neg_infinity(); 3];
    for &i in index.iter() {
        for v in &tris[i as usize].v {
            for c in 0..3 {
                lo[c] = lo[c].min(v[c]);
                hi[c] = hi[c].max(v[c]);
            }
        }
        let m = centroids[i as usize];
        for c in 0..3 {
            clo[c] = clo[c].min(m[c]);
            chi[c] = chi[c].max(m[c]);
        }
    }
    let at = nodes.len();
    nodes.push(Node {
        lo,
        hi,
        first: offset as u32,
        count: index.len() as u32,
    });
    if index.len() <= LEAF {
        return;
    }
    let mut axis = 0;
    for c in 1..3 {
        if chi[c] - clo[c] > chi[axis] - clo[axis] {
            axis = c;
        }
    }
    index.sort_unstable_by(|&p, &q| {
        centroids[p as usize][axis]
            .partial_cmp(&centroids[q as usize][axis])
            .unwrap()
            .then(p.cmp(&q))
    });
    let half = index.len() / 2;
    let (left, right) = index.split_at_mut(half);
    split(tris, centroids, left, offset, nodes);
    let r = nodes.len();
    split(tris, centroids, right, offset + half, nodes);
    nodes[at].first = r as u32;
    nodes[at].count = 0;
}

/// The squared distance (m²) from `x` to a node's box (0 inside).
#[inline(always)]
fn box_distance2<T: Real>(node: &Node<T>, x: &V3<T>) -> T {
    let mut s = T::zero();
    for c in 0..3 {
        let d = (node.lo[c] - x[c]).max(x[c] - node.hi[c]).max(T::zero());
        s += d * d;
    }
    s
}

/// Whether the segment `a + s w`, `s ∈ [0, limit]`, meets the node's box
/// grown by `grow` (`inv` = 1 / w per component): the slab test.
#[inline(always)]
fn segment_meets_box<T: Real>(node: &Node<T>, a: &V3<T>, inv: &V3<T>, grow: T, limit: T) -> bool {
    let (mut t0, mut t1) = (T::zero(), limit);
    for c in 0..3 {
        let lo = node.lo[c] - grow;
        let hi = node.hi[c] + grow;
        if inv[c].is_infinite() {
            // parallel to the slab
            if a[c] < lo || a[c] > hi {
                return false;
            }
            continue;
        }
        let (p, q) = ((lo - a[c]) * inv[c], (hi - a[c]) * inv[c]);
        let (p, q) = if p <= q { (p, q) } else { (q, p) };
        t0 = t0.max(p);
        t1 = t1.min(q);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// The point of triangle `t` nearest `x`, and the feature it is on
/// (Ericson, *Real-Time Collision Detection*, 5.1.5: by the Voronoi regions
/// of the corners, edges and face).
#[inline(always)]
fn closest_on_triangle<T: Real>(t: &Tri<T>, x: &V3<T>) -> (V3<T>, Feature) {
    let [a, b, c] = t.v;
    let ab = sub(&b, &a);
    let ac = sub(&c, &a);
    let ap = sub(x, &a);
    let d1 = dot(&ab, &ap);
    let d2 = dot(&ac, &ap);
    if d1 <= T::zero() && d2 <= T::zero() {
        return (a, Feature::Vertex(0));
    }
    let bp = sub(x, &b);
    let d3 = dot(&ab, &bp);
    let d4 = dot(&ac, &bp);
    if d3 >= T::zero() && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= T::zero() && d1 >= T::zero() && d3 <= T::zero() {
        let v = d1 / (d1 - d3);
        return (add_scaled(&a, v, &ab), Feature::Edge(0));
    }
    let cp = sub(x, &c);
    let d5 = dot(&ab, &cp);
    let d6 = dot(&ac, &cp);
    if d6 >= T::zero() && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= T::zero() && d2 >= T::zero() && d6 <= T::zero() {
        let w = d2 / (d2 - d6);
        return (add_scaled(&a, w, &ac), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= T::zero() && (d4 - d3) >= T::zero() && (d5 - d6) >= T::zero() {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (add_scaled(&b, w, &sub(&c, &b)), Feature::Edge(1));
    }
    let denom = T::one() / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    let p = add_scaled(&add_scaled(&a, v, &ab), w, &ac);
    (p, Feature::Face)
}

/// Whether `p`, a point of the plane of `t`, lies in `t`, with a margin of
/// a few ulps (so that a segment through an edge meets one of the two
/// triangles beside it, whatever the rounding).
#[inline(always)]
fn in_triangle<T: Real>(t: &Tri<T>, p: &V3<T>) -> bool {
    let tol = -T::lit(64.0) * T::epsilon();
    for j in 0..3 {
        let e = sub(&t.v[(j + 1) % 3], &t.v[j]);
        let q = sub(p, &t.v[j]);
        // the side of p relative to edge j, against the edge's size
        let s = dot(&cross(&e, &q), &t.n);
        if s < tol * dot(&e, &e) {
            return false;
        }
    }
    true
}

/// The fraction at which `a + s w` enters the cylinder of radius `r` about
/// the edge from `p` to `q`, between its ends, and the outward normal there.
#[inline(always)]
fn edge_entry<T: Real>(a: &V3<T>, w: &V3<T>, p: &V3<T>, q: &V3<T>, r: T) -> Option<(T, V3<T>)> {
    let e = sub(q, p);
    let ee = dot(&e, &e);
    let m = sub(a, p);
    // the parts across the edge
    let me = dot(&m, &e) / ee;
    let we = dot(w, &e) / ee;
    let m_ = add_scaled(&m, -me, &e);
    let w_ = add_scaled(w, -we, &e);
    let aa = dot(&w_, &w_);
    let bb = dot(&m_, &w_);
    let cc = dot(&m_, &m_) - r * r;
    if cc < T::zero() || !(bb < T::zero()) || !(aa > T::zero()) {
        return None;
    }
    let disc = bb * bb - aa * cc;
    if disc < T::zero() {
        return None;
    }
    let s = cc / (-bb + disc.sqrt());
    if !(s <= T::one()) {
        return None;
    }
    let along = me + s * we;
    if !(along >= T::zero() && along <= T::one()) {
        return None;
    }
    Some((s, unit(&add_scaled(&m_, s, &w_))))
}

/// The first impact of `a + s w` with triangle `t` grown by `grow` (the
/// particle's radius and the skin): the face offset to the side `a` is on
/// (a closed mesh: its outside only), the edges' cylinders, the corners'
/// balls. A segment that starts within the grown face and heads into the
/// plane, or crosses the triangle itself, meets it at `s = 0`. On a closed
/// mesh, an edge or corner met from inside (its pseudo-normal against the
/// normal of the impact) does not count.
#[inline(always)]
fn sweep_triangle<T: Real>(
    t: &Tri<T>,
    ps: &Pseudo<T>,
    a: &V3<T>,
    w: &V3<T>,
    grow: T,
    closed: bool,
) -> Option<(T, V3<T>)> {
    let n = t.n;
    let da = dot(&sub(a, &t.v[0]), &n);
    let dw = dot(w, &n);
    // the grown triangle lies within `grow` of its plane: a segment that
    // stays on one side, twice as far (far above the roundings), meets none
    // of it
    let (db, far) = (da + dw, grow + grow);
    if (da > far && db > far) || (da < -far && db < -far) {
        return None;
    }
    let sigma = if closed || da >= T::zero() {
        T::one()
    } else {
        -T::one()
    };
    let (sda, sdw) = (sigma * da, sigma * dw);
    let side = n.map(|c| sigma * c);
    let mut best: Option<(T, V3<T>)> = None;
    if sda >= T::zero() && sdw < T::zero() {
        if sda >= grow {
            // the grown face
            let s = (sda - grow) / -sdw;
            if s <= T::one() {
                let p = add_scaled(&add_scaled(a, s, w), -grow, &side);
                if in_triangle(t, &p) {
                    return Some((s, side));
                }
            }
        } else {
            // within the grown face, heading in: met where it starts
            let p = add_scaled(a, -sda, &side);
            if in_triangle(t, &p) {
                return Some((T::zero(), side));
            }
            // through the triangle itself
            let s = sda / -sdw;
            if s <= T::one() {
                let p = add_scaled(a, s, w);
                if in_triangle(t, &p) {
                    return Some((T::zero(), side));
                }
            }
        }
    }
    let mut keep = |s: T, normal: V3<T>, pseudo: &V3<T>| {
        if closed && dot(&normal, pseudo) < T::zero() {
            return;
        }
        if best.is_none_or(|(s0, _)| s < s0) {
            best = Some((s, normal));
        }
    };
    for j in 0..3 {
        let (p, q) = (&t.v[j], &t.v[(j + 1) % 3]);
        if let Some((s, normal)) = edge_entry(a, w, p, q, grow) {
            keep(s, normal, &ps.edge_n[j]);
        }
        if let Some(s) = ball_entry(a, w, p, grow) {
            let normal = unit(&sub(&add_scaled(a, s, w), p));
            keep(s, normal, &ps.vert_n[j]);
        }
    }
    best
}

impl<T: Real> Shape<T> for TriangleMesh<T> {
    const NAME: &'static str = "TriangleMesh";

    fn dim(&self) -> usize {
        3
    }

    /// The distance to the nearest point; on a closed mesh negative inside
    /// (the side of the nearest feature's pseudo-normal), on an open one
    /// never negative.
    fn signed_distance<const D: usize>(&self, x: &[T; D]) -> T {
        let x = point3(x);
        let (p, d2, pn) = self.nearest(&x);
        let d = d2.sqrt();
        if self.closed && dot(&sub(&x, &p), &pn) < T::zero() {
            -d
        } else {
            d
        }
    }

    /// From the nearest point towards `x` (away from it inside a closed
    /// mesh); on the surface, the nearest feature's pseudo-normal.
    fn normal<const D: usize>(&self, x: &[T; D]) -> [T; D] {
        let x = point3(x);
        out_d(&self.normal_from(&x, self.nearest(&x)))
    }

    /// The descent bounded by the distance already known (the same
    /// nearest point: see `TriangleMesh::nearest_within`).
    #[inline(always)]
    fn normal_near<const D: usize>(&self) -> impl Fn(&[T; D], T) -> [T; D] + '_ {
        move |x: &[T; D], d: T| {
            let x = point3(x);
            let u = d.abs() * (T::one() + T::lit(64.0) * T::epsilon()) + self.skin;
            let near = self
                .nearest_within(&x, u * u)
                .unwrap_or_else(|| self.nearest(&x));
            out_d(&self.normal_from(&x, near))
        }
    }

    /// Far from the surface (outside), the grid's clearance when that is
    /// at least ε and the radius, without a query; the exact distance of
    /// the rest.
    #[inline(always)]
    fn distances_below<const D: usize>(
        &self,
        x: &[T],
        radius: Option<&[T]>,
        epsilon: T,
        candidates: u64,
        dist: &mut [T],
    ) -> u64 {
        // a shape without bounds is given every bit of the group
        let candidates = candidates & rows_of(x.len() / D);
        let mut need = [epsilon; 64];
        if let Some(r) = radius {
            for (n, r) in need.iter_mut().zip(r) {
                *n = epsilon + *r;
            }
        }
        let mut bound = [T::zero(); 64];
        self.grid()
            .at_group::<T, D>(x, candidates, &need, &mut bound);
        let mut near = 0u64;
        let mut left = candidates;
        while left != 0 {
            let k = left.trailing_zeros() as usize;
            left &= left - 1;
            let r = radius.map_or(T::zero(), |r| r[k]);
            let b = bound[k];
            let d = if b >= epsilon + r && b > T::zero() {
                b
            } else {
                self.signed_distance::<D>(x[k * D..(k + 1) * D].try_into().expect("rows of D"))
            };
            let s = if radius.is_some() { d - r } else { d };
            dist[k] = s;
            near |= ((s < epsilon) as u64) << k;
        }
        near
    }

    /// From the grid: the clearance where a particle's segment starts
    /// exceeds its length, the radius and ε (the distance is 1-Lipschitz,
    /// and the clearance's margin covers the roundings of the sweep's and
    /// the test's distances).
    #[inline(always)]
    fn stay_clear<const D: usize>(
        &self,
        a: &[T],
        b: &[T],
        radius: Option<&[T]>,
        epsilon: T,
        candidates: u64,
    ) -> u64 {
        let candidates = candidates & rows_of(a.len() / D);
        let limit = epsilon.max(self.skin);
        // what the clearance at the start must exceed: the step's length,
        // the radius and ε
        let mut need = [T::zero(); 64];
        for (k, (n, (a, b))) in need
            .iter_mut()
            .zip(a.chunks_exact(D).zip(b.chunks_exact(D)))
            .enumerate()
        {
            let mut w2 = T::zero();
            for c in 0..D {
                let w = b[c] - a[c];
                w2 += w * w;
            }
            *n = w2.sqrt() + radius.map_or(T::zero(), |r| r[k]) + limit;
        }
        let mut bound = [T::zero(); 64];
        self.grid()
            .at_group::<T, D>(a, candidates, &need, &mut bound);
        let mut clear = 0u64;
        let mut left = candidates;
        while left != 0 {
            let k = left.trailing_zeros() as usize;
            left &= left - 1;
            clear |= ((bound[k] > need[k]) as u64) << k;
        }
        clear
    }

    /// The clearance grid.
    fn prepare(&self) {
        self.grid();
    }

    fn bounds(&self) -> Option<([T; 3], [T; 3])> {
        // a container is near every particle outside its box
        (!self.container).then_some((self.nodes[0].lo, self.nodes[0].hi))
    }

    #[inline(always)]
    fn sweep<const D: usize>(&self, a: &[T; D], b: &[T; D], r: T) -> Option<(T, [T; D])> {
        let (a, b) = (point3(a), point3(b));
        if a == b {
            return None;
        }
        // a segment shorter than the clearance where it starts, grown by
        // the radius and the skin, meets nothing
        let w = sub(&b, &a);
        let reach = dot(&w, &w).sqrt() + r + self.skin;
        if self.grid().at(&a) > reach {
            return None;
        }
        self.first_impact(&a, &b, r).map(|(s, n)| (s, out_d(&n)))
    }
}

impl<T: Real> CastShape<T> for TriangleMesh<T> {
    type Cast<U: Real> = TriangleMesh<U>;

    fn cast<U: Real>(&self) -> Result<TriangleMesh<U>, MotesError> {
        // to its own type: the same mesh, without building it again
        if let Some(same) = (self as &dyn std::any::Any).downcast_ref::<TriangleMesh<U>>() {
            return Ok(same.clone());
        }
        let v: Vec<[U; 3]> = self.vertices.iter().map(|v| v.map(cast)).collect();
        let t: Vec<[i64; 3]> = self.triangles.iter().map(|t| t.map(i64::from)).collect();
        TriangleMesh::new(&v, &t)
    }
}

/// A triangle mesh with Witkin's response: see [`Response`](super::Response) and
/// [`TriangleMesh`].
pub type TriangleMeshCollider<T> = ShapeCollider<TriangleMesh<T>, T>;

impl<T: Real> Declared for TriangleMeshCollider<T> {
    const SPEC: Spec = Spec {
        name: "TriangleMesh",
        scene_type: "triangle_mesh",
        category: Category::Collider,
        in_scenes: true,
        doc: "A triangle mesh (3-D): vertices and triangles of three vertex indices each. A watertight, consistently oriented mesh is a solid (outside where the normals (v1 - v0) x (v2 - v0) point; inside by the angle-weighted pseudo-normal of the nearest feature); any other is an open sheet that keeps particles on the side they come from. The plane's responses; continuous detection by default (the segment of each step swept against the triangles grown by the particle's radius, through a bounding-volume hierarchy).",
        params: shared_params![
            "continuous";
            Param::new(
                "vertices",
                ParamKind::Points,
                "m",
                "the vertices, (n, 3), finite",
            ),
            Param::new(
                "triangles",
                ParamKind::Triangles,
                "",
                "the triangles, (m, 3): indices into the vertices, corners counter-clockwise seen from outside; none degenerate",
            ),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        let vertices: Vec<[T; 3]> = p.points("vertices").iter().map(|v| v.map(T::lit)).collect();
        let mesh = TriangleMesh::new(&vertices, p.triangles("triangles"))?;
        Self::from_shared_params(mesh, p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collide::shapes::tests::lcg;

    /// The unit cube [0, 1]³ as 12 outward triangles.
    fn cube() -> (Vec<[f64; 3]>, Vec<[i64; 3]>) {
        let v: Vec<[f64; 3]> = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let quads = [
            [0, 2, 3, 1], // z = 0, normal −z
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        (v, t)
    }

    /// A UV sphere of `n` bands about `c` with radius `r`, outward.
    fn uv_sphere(c: [f64; 3], r: f64, n: usize) -> (Vec<[f64; 3]>, Vec<[i64; 3]>) {
        let mut v = vec![[c[0], c[1] + r, c[2]]];
        for i in 1..n {
            let th = std::f64::consts::PI * i as f64 / n as f64;
            for j in 0..2 * n {
                let ph = std::f64::consts::PI * j as f64 / n as f64;
                v.push([
                    c[0] + r * th.sin() * ph.cos(),
                    c[1] + r * th.cos(),
                    c[2] + r * th.sin() * ph.sin(),
                ]);
            }
        }
        v.push([c[0], c[1] - r, c[2]]);
        let m = 2 * n as i64;
        let ring = |i: i64, j: i64| 1 + (i - 1) * m + j.rem_euclid(m);
        let last = v.len() as i64 - 1;
        let mut t = Vec::new();
        for j in 0..m {
            t.push([0, ring(1, j + 1), ring(1, j)]);
            t.push([last, ring(n as i64 - 1, j), ring(n as i64 - 1, j + 1)]);
        }
        for i in 1..n as i64 - 1 {
            for j in 0..m {
                t.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
                t.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
            }
        }
        (v, t)
    }

    #[test]
    fn a_cube_is_closed_and_its_signed_distance_is_the_boxs() {
        let (v, t) = cube();
        let m = TriangleMesh::<f64>::new(&v, &t).unwrap();
        assert!(m.is_closed());
        let b = super::super::OrientedBox::<f64>::new(&[0.5; 3], &[0.5; 3], None).unwrap();
        let mut rnd = lcg(3);
        for _ in 0..3000 {
            let x = [3.0 * rnd() - 1.0, 3.0 * rnd() - 1.0, 3.0 * rnd() - 1.0];
            let (d, d0) = (m.signed_distance(&x), b.signed_distance(&x));
            assert!((d - d0).abs() < 1e-12, "{x:?}: {d} vs {d0}");
            if d0.abs() > 1e-9 {
                let (n, n0) = (Shape::normal(&m, &x), Shape::normal(&b, &x));
                if d0 > 0.0 {
                    // outside: from the nearest point, the box's too
                    let along: f64 = (0..3).map(|c| n[c] * n0[c]).sum();
                    assert!(along > 1.0 - 1e-9, "{x:?}: {n:?} vs {n0:?}");
                } else {
                    // inside: projecting along it lands on the surface
                    let y: [f64; 3] = std::array::from_fn(|c| x[c] - d * n[c]);
                    assert!(b.signed_distance(&y).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn an_open_mesh_is_unsigned_and_its_sweep_stops_on_the_side_it_comes_from() {
        // the square [0, 1]² at z = 0, two triangles
        let v = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let m = TriangleMesh::<f64>::new(&v, &[[0, 1, 2], [0, 2, 3]]).unwrap();
        assert!(!m.is_closed());
        assert_eq!(m.signed_distance(&[0.3, 0.3, -0.5]), 0.5);
        assert_eq!(Shape::normal(&m, &[0.3, 0.3, -0.5]), [0.0, 0.0, -1.0]);
        for (a, b, n) in [
            ([0.5, 0.5, 1.0], [0.5, 0.5, -1.0], 1.0),
            ([0.5, 0.5, -1.0], [0.5, 0.5, 1.0], -1.0),
            // through the diagonal edge shared by the two triangles
            ([0.5, 0.5, 1.0], [0.5, 0.5, -1.0], 1.0),
            ([0.25, 0.25, 1.0], [0.75, 0.75, -1.0], 1.0),
        ] {
            let (s, normal) = m.sweep(&a, &b, 0.1).unwrap();
            assert!((normal[2] - n).abs() < 1e-15, "{normal:?}");
            let z = a[2] + s * (b[2] - a[2]);
            assert!((z - n * 0.1).abs() < 1e-12, "z = {z}");
        }
        // beside it: no impact
        assert!(m.sweep(&[2.0, 0.5, 1.0], &[2.0, 0.5, -1.0], 0.1).is_none());
        // past its edge, within the radius: the edge's cylinder
        let (s, normal) = m.sweep(&[1.05, 0.5, 1.0], &[1.05, 0.5, -1.0], 0.1).unwrap();
        let z = 1.0 - 2.0 * s;
        assert!((z - (0.01f64 - 0.0025).sqrt()).abs() < 1e-9, "z = {z}");
        assert!(normal[0] > 0.0 && normal[2] > 0.0);
    }

    #[test]
    fn segments_through_a_closed_sphere_never_pass_and_meet_it_where_the_reference_does() {
        let (v, t) = uv_sphere([0.1, -0.2, 0.3], 0.8, 12);
        let m = TriangleMesh::<f64>::new(&v, &t).unwrap();
        assert!(m.is_closed());
        let mut rnd = lcg(11);
        let mut met = 0;
        for _ in 0..2000 {
            let a = [4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0];
            let b = [4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0];
            if m.signed_distance(&a) <= 0.0 {
                continue;
            }
            // the reference: the first sign change of the signed distance, densely sampled
            let d =
                |s: f64| m.signed_distance::<3>(&std::array::from_fn(|c| a[c] + s * (b[c] - a[c])));
            let first = (1..=2000).map(|i| i as f64 / 2000.0).find(|&s| d(s) < 0.0);
            match (first, m.sweep(&a, &b, 0.0)) {
                (Some(s0), Some((s, _))) => {
                    met += 1;
                    assert!(s <= s0 && s >= s0 - 1e-3, "{s} vs {s0}");
                }
                (Some(s0), None) => panic!("{a:?} → {b:?} passed through (inside at {s0})"),
                _ => {}
            }
        }
        assert!(met > 200, "{met}");
    }

    #[test]
    fn the_same_triangles_in_any_order_make_the_same_mesh() {
        let (v, t) = uv_sphere([0.0; 3], 1.0, 8);
        let a = TriangleMesh::<f64>::new(&v, &t).unwrap();
        // vertices shuffled and duplicated, triangles rotated and reversed in order
        let n = v.len();
        let perm: Vec<usize> = (0..n).map(|i| (i * 7 + 3) % n).collect();
        let mut v2 = vec![[0.0; 3]; n];
        for (i, &p) in perm.iter().enumerate() {
            v2[p] = v[i];
        }
        v2.extend_from_slice(&v2.clone());
        let t2: Vec<[i64; 3]> = t
            .iter()
            .rev()
            .enumerate()
            .map(|(k, tr)| {
                let m = tr.map(|i| perm[i as usize] as i64 + if k % 2 == 0 { n as i64 } else { 0 });
                [m[1], m[2], m[0]]
            })
            .collect();
        let b = TriangleMesh::<f64>::new(&v2, &t2).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn bad_meshes_are_refused_naming_the_culprit() {
        let (v, t) = cube();
        let e = |v: &[[f64; 3]], t: &[[i64; 3]]| TriangleMesh::new(v, t).unwrap_err().to_string();
        assert!(e(&v, &[]).contains("at least one triangle"));
        assert!(e(&v, &[[0, 1, 8]]).contains("triangles[0]"));
        assert!(e(&v, &[[0, 1, -1]]).contains("triangles[0]"));
        assert!(e(&v, &[[0, 1, 2], [0, 1, 1]]).contains("triangles[1]"));
        // three corners on a line
        let line = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        assert!(e(&line, &[[0, 1, 2]]).contains("degenerate"));
        let mut bad = v.clone();
        bad[3][1] = f64::NAN;
        assert!(e(&bad, &t).contains("vertices[3]"));
        // one triangle flipped in a watertight mesh
        let mut flipped = t.clone();
        flipped[4] = [t[4][0], t[4][2], t[4][1]];
        assert!(e(&v, &flipped).contains("consistently oriented"));
    }

    #[test]
    fn the_clearance_bounds_the_distance_and_its_shortcuts_change_nothing() {
        let (v, t) = uv_sphere([0.1, -0.2, 0.3], 0.8, 24);
        // closed, a container (turned inside out), and open (a cap removed)
        let inverted: Vec<[i64; 3]> = t.iter().map(|t| [t[0], t[2], t[1]]).collect();
        for (tris, closed) in [
            (t.clone(), true),
            (inverted, true),
            (t[40..].to_vec(), false),
        ] {
            let m = TriangleMesh::<f64>::new(&v, &tris).unwrap();
            assert_eq!(m.is_closed(), closed);
            let below = |x: &[f64; 3], limit: f64| {
                let mut dist = [0.0; 1];
                Shape::distances_below::<3>(&m, x, None, limit, 1, &mut dist);
                dist[0]
            };
            let mut rnd = lcg(17);
            let mut known = 0;
            let (mut starts, mut ends) = (Vec::new(), Vec::new());
            for _ in 0..4000 {
                // the sphere's box grown by 0.3 m
                let x = [2.2 * rnd() - 1.0, 2.2 * rnd() - 1.3, 2.2 * rnd() - 0.8];
                let d = m.signed_distance(&x);
                let bound = m.grid().at(&x);
                if bound > 0.0 {
                    known += 1;
                    assert!(d >= bound, "{x:?}: distance {d} < clearance {bound}");
                }
                for limit in [1e-9, 0.02, 0.3] {
                    let e = below(&x, limit);
                    assert!(
                        e == d || (e >= limit && d >= limit),
                        "{x:?} {limit}: {e} vs {d}"
                    );
                }
                // the sweep's shortcut: the same impact as the descent
                let y: [f64; 3] = std::array::from_fn(|c| x[c] + 0.4 * rnd() - 0.2);
                for r in [0.0, 0.05] {
                    let full = m.first_impact(&x, &y, r);
                    assert_eq!(m.sweep(&x, &y, r), full, "{x:?} -> {y:?}");
                }
                // a step of a few cm
                starts.extend(x);
                ends.extend(std::array::from_fn::<f64, 3, _>(|c| {
                    x[c] + 0.06 * rnd() - 0.03
                }));
            }
            // in groups of 64, some of each left out: the group's bounds
            // are the point's, and a step proven clear meets nothing and
            // ends beyond ε and its radius
            let (mut clear, mut shown) = (0, 0);
            for (g, (a, b)) in starts.chunks(3 * 64).zip(ends.chunks(3 * 64)).enumerate() {
                let rows = a.len() / 3;
                let candidates = (0x5f3a_9c61_d2e4_b7a8u64 >> (g % 7)) & rows_of(rows);
                let mut bound = [0.0; 64];
                let need: [f64; 64] = std::array::from_fn(|k| [0.0, 0.01, 0.05, 0.2][k % 4]);
                m.grid()
                    .at_group::<f64, 3>(a, candidates, &need, &mut bound);
                let radius = vec![0.05; rows];
                // every bit, as a shape without bounds is given: only the rows
                let mut dist = [0.0; 64];
                let all = Shape::distances_below::<3>(&m, a, None, 0.3, u64::MAX, &mut dist);
                assert_eq!(all & !rows_of(rows), 0);
                for (r, eps) in [(None, 1e-9), (Some(&radius[..]), 0.02)] {
                    let stay = Shape::stay_clear::<3>(&m, a, b, r, eps, candidates);
                    assert_eq!(stay & !candidates, 0);
                    for k in (0..rows).filter(|k| candidates >> k & 1 == 1) {
                        let (x, y): ([f64; 3], [f64; 3]) = (
                            a[3 * k..3 * k + 3].try_into().unwrap(),
                            b[3 * k..3 * k + 3].try_into().unwrap(),
                        );
                        // the bound, or a lower one above what is needed
                        let full = m.grid().at(&x);
                        assert!(
                            bound[k].to_bits() == full.to_bits()
                                || (bound[k] > need[k] && bound[k] <= full),
                            "{x:?}: {} vs {full} (need {})",
                            bound[k],
                            need[k]
                        );
                        if stay >> k & 1 == 1 {
                            let rk = r.map_or(0.0, |r| r[k]);
                            clear += 1;
                            assert_eq!(m.first_impact(&x, &y, rk), None, "{x:?} -> {y:?}");
                            for i in 0..=16 {
                                let s = i as f64 / 16.0;
                                let p: [f64; 3] = std::array::from_fn(|c| x[c] + s * (y[c] - x[c]));
                                assert!(m.signed_distance(&p) - rk >= eps, "{p:?}");
                            }
                        } else {
                            shown += 1;
                        }
                    }
                }
            }
            assert!(clear > 100 && shown > 100, "{clear} {shown}");
            // most of the box around the mesh (the inside of a container)
            // is known to be far
            assert!(
                known > if m.bounds().is_some() { 500 } else { 100 },
                "{known}"
            );
        }
    }

    #[test]
    fn the_bands_centre_distances_bound_the_distance_and_start_the_same_descent() {
        let (v, t) = uv_sphere([0.1, -0.2, 0.3], 0.8, 32);
        let open: Vec<[i64; 3]> = t[60..].to_vec();
        for tris in [t.clone(), open] {
            let m = TriangleMesh::<f64>::new(&v, &tris).unwrap();
            let h = m.grid().h;
            let mut rnd = lcg(23);
            let (mut shortcut, mut bounded) = (0, 0);
            for _ in 0..20_000 {
                // within three cells of the sphere's surface
                let dir = unit(&[rnd() - 0.5, rnd() - 0.5, rnd() - 0.5]);
                let rad = 0.8 + 3.0 * h * (2.0 * rnd() - 1.0);
                let x = [0.1 + rad * dir[0], -0.2 + rad * dir[1], 0.3 + rad * dir[2]];
                let full = m.nearest_within(&x, f64::INFINITY).unwrap();
                let d = m.signed_distance(&x);
                let lower = m.grid().at(&x);
                assert!(
                    lower == 0.0 || d >= lower,
                    "{x:?}: distance {d} < bound {lower}"
                );
                // in the band, yet known to be away from the surface
                if lower > 0.0 && m.grid().reach(&x).is_some() {
                    shortcut += 1;
                }
                if let Some(u) = m.grid().reach(&x) {
                    bounded += 1;
                    assert!(d.abs() < u, "{x:?}: distance {d} ≥ reach {u}");
                    let near = m.nearest_within(&x, u * u).unwrap();
                    assert_eq!(near, full, "{x:?}");
                }
                assert_eq!(m.nearest(&x), full, "{x:?}");
                // the response's normal, its descent bounded by the distance
                let near = Shape::normal_near::<3>(&m);
                assert_eq!(near(&x, d), m.normal(&x), "{x:?}");
            }
            // the band is where these points are: most have both bounds
            assert!(bounded > 10_000, "{bounded}");
            assert!(shortcut > 2_000, "{shortcut}");
        }
    }

    #[test]
    fn the_hierarchy_finds_what_a_scan_of_every_triangle_finds() {
        let (v, t) = uv_sphere([0.0; 3], 1.0, 16);
        let m = TriangleMesh::<f64>::new(&v, &t).unwrap();
        let mut rnd = lcg(5);
        for _ in 0..500 {
            let x = [3.0 * rnd() - 1.5, 3.0 * rnd() - 1.5, 3.0 * rnd() - 1.5];
            let scan = m
                .tris
                .iter()
                .map(|t| {
                    let (p, _) = closest_on_triangle(t, &x);
                    dot(&sub(&x, &p), &sub(&x, &p))
                })
                .fold(f64::INFINITY, f64::min);
            assert_eq!(m.nearest(&x).1, scan);
        }
    }
}
