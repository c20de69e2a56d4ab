//! Turbulence from curl noise (Bridson, Hourihan and Nordenstam 2007,
//! "Curl-noise for procedural fluid flow"): air moving at a velocity field
//! `u(x, t) = ∇ × ψ(x, t)` that is divergence-free by construction — so it
//! swirls particles about without sources or sinks where they would clump
//! or thin out — drags each particle toward it, `f = k (u(x, t) − v)`.
//!
//! **The potential.** `ψ = (A L / C) N(x / L, t / τ)`: three (3-D) or one
//! (2-D) seeded simplex-noise fields `N` over space and time (4-D noise in
//! 3-D, 3-D noise in 2-D, so the field evolves in time rather than
//! translating), with analytic gradients, so
//!
//! - 3-D: `u = ∇ × ψ = (A / C) (∂₁N₂ − ∂₂N₁, ∂₂N₀ − ∂₀N₂, ∂₀N₁ − ∂₁N₀)`,
//! - 2-D: `u = (∂ψ/∂y, −∂ψ/∂x) = (A / C) (∂₁N, −∂₀N)`,
//!
//! the derivatives taken in the scaled coordinates `ξ = x / L`. `A` is the
//! amplitude (m/s): `C` is the root-mean-square of one component of
//! `∇ × N` (measured once over 10⁶ points; the constants below), so each
//! component of `u` has an RMS of about `A` over space and time. `L` (m) is
//! the size of the eddies: the field at `x` with length scale `L` is the
//! field of length scale 1 at `x / L`. `τ` (s) is how long the field takes
//! to change: the field at `t` with time scale `τ` is that of time scale
//! 1 at `t / τ`.
//!
//! **The noise.** Simplex noise (Perlin 2001, in the form of Gustavson
//! 2005) in `n = dim + 1` dimensions: skew the point onto the simplex
//! lattice, find its simplex by ranking the offsets, and sum over its
//! `n + 1` corners the kernel `(½ − r²)⁴ (g · r)` (`r` the offset from the
//! corner, `g` the corner's gradient). The radius `½` is the height of the
//! lattice's simplices, so a corner's kernel vanishes, with three
//! derivatives, before the simplices that share it end: the noise is C³,
//! the velocity C². A corner's gradient is one of a fixed set (3-D noise:
//! the 12 cube edges; 4-D: the 32 vectors with one zero and three ±1),
//! chosen by 16 bits of the corner's hash `mix(key + Σ cₖ Pₖ)` (SplitMix64's
//! finaliser of the lattice coordinates `cₖ` times odd constants, the key
//! made from the seed), the same on every machine; the three 3-D fields
//! take different bits of the same hash. Only the derivatives the curl
//! needs are summed ([`curl_3d`], [`curl_2d`]; the tests check them
//! against the full gradients of [`simplex`]).
//!
//! **Many particles at once.** [`Turbulence::velocity`] walks one point's
//! corners as written above ([`corners`]); the force evaluates its
//! particles [`LANES`] at a time ([`curl_3d_lanes`], [`curl_2d_lanes`]):
//! the same operations in the same order for each particle, so the same
//! bits, but with no branch that depends on the point — the simplex's
//! corner order comes from each axis's rank among the offsets (a count of
//! comparisons), a step along an axis is a select of `Pₖ` and of the
//! offset's change, and a gradient is assembled from bit masks of its
//! table ([`GradientBits`]) — so that the compiler runs the lanes side by
//! side in SIMD registers (u64 lanes for the hash). The tests check the
//! two walks against each other bit for bit.
//!
//! **Why a drag toward the field and not an acceleration.** It is how air
//! moves particles (as [`Wind`](crate::Wind)): light particles
//! (`k/m` large) follow the flow as tracers, heavy ones lag and smooth it,
//! and the drag alone never speeds a particle beyond the fastest air it
//! has met, however long it stays in an eddy — a direct acceleration
//! `a = u` would pump energy in without bound. `k` (kg/s) is the drag
//! coefficient; `f` is in N.

use motes_ode::Real;

use crate::force::{BlockForce, LocalForce, local_force, local_kernels};
use crate::kinds::{Category, Declared, Param, ParamDefault, ParamKind, Params, Spec};
use crate::math::check_at_least;
use crate::{Force, MotesError, ParticleView};

/// The RMS of one component of `∇ × N` in 3-D (4-D noise, three fields),
/// measured over 10⁶ points uniform in a cube of side 1000 in space and
/// time, seed 0 (the three components agreed to 0.1 %).
const RMS_3D: f64 = 0.02484;
/// The RMS of one component of `(∂₁N, −∂₀N)` in 2-D (3-D noise).
const RMS_2D: f64 = 0.02285;

/// The largest seed: seeds are whole numbers that an `f64` holds exactly.
const MAX_SEED: f64 = 9_007_199_254_740_991.0; // 2⁵³ − 1

/// SplitMix64's finaliser: a bijection of `u64` with full avalanche.
#[inline(always)]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The golden-ratio increment of SplitMix64.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// Odd multipliers of the lattice coordinates in a corner's hash
/// `mix(key + Σ cₖ Pₖ)` (from xxHash and SplitMix); a step along axis `k`
/// adds `Pₖ`.
const P: [u64; 4] = [
    0x9E37_79B9_7F4A_7C15,
    0xC2B2_AE3D_27D4_EB4F,
    0x1656_67B1_9E37_79F9,
    0xD6E8_FEB8_6659_FD93,
];

/// The corner gradients of 3-D noise: the 12 edge midpoints of the cube.
const GRAD3: [[f64; 3]; 12] = [
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
    [1.0, -1.0, 0.0],
    [-1.0, -1.0, 0.0],
    [1.0, 0.0, 1.0],
    [-1.0, 0.0, 1.0],
    [1.0, 0.0, -1.0],
    [-1.0, 0.0, -1.0],
    [0.0, 1.0, 1.0],
    [0.0, -1.0, 1.0],
    [0.0, 1.0, -1.0],
    [0.0, -1.0, -1.0],
];

/// The corner gradients of 4-D noise: the 32 vectors with one zero and
/// three components ±1.
const GRAD4: [[f64; 4]; 32] = {
    let mut g = [[0.0; 4]; 32];
    let mut i = 0;
    while i < 32 {
        let zero = i / 8;
        let mut k = 0;
        let mut bit = 0;
        while k < 4 {
            if k != zero {
                g[i][k] = if (i >> bit) & 1 == 0 { 1.0 } else { -1.0 };
                bit += 1;
            }
            k += 1;
        }
        i += 1;
    }
    g
};

/// Walks the `N + 1` corners of the simplex of the `N`-D simplex lattice
/// that holds `p`, calling `visit(w, r, bits)` for each: `r` the offset of
/// `p` from the corner, `w = max(½ − |r|², 0)` its kernel's base, `bits`
/// the corner's 64-bit hash under `key`.
#[inline(always)]
fn corners<const N: usize>(key: u64, p: &[f64; N], mut visit: impl FnMut(f64, &[f64; N], u64)) {
    let n = N as f64;
    // skew (F) and unskew (G) factors of the n-simplex lattice
    let skew = ((n + 1.0).sqrt() - 1.0) / n;
    let unskew = (1.0 - 1.0 / (n + 1.0).sqrt()) / n;

    // the cell: the lattice point below p in skewed coordinates, and the
    // hash of its corner
    let s = p.iter().sum::<f64>() * skew;
    let mut cell = [0.0; N];
    let mut h = key;
    for k in 0..N {
        cell[k] = (p[k] + s).floor();
        h = h.wrapping_add((cell[k] as i64 as u64).wrapping_mul(P[k]));
    }
    let t = cell.iter().sum::<f64>() * unskew;
    let mut r = [0.0; N];
    for k in 0..N {
        r[k] = p[k] - (cell[k] - t);
    }

    // the simplex: step along the axes in decreasing order of the offset
    // (ties by axis, which is continuous: the tied simplices share that
    // face)
    let mut order = [0usize; N];
    for k in 0..N {
        let mut rank = 0;
        for j in 0..N {
            rank += usize::from(r[j] > r[k] || (r[j] == r[k] && j < k));
        }
        order[rank] = k;
    }

    for step in 0..=N {
        if step > 0 {
            // r = x0 − (offset) + step · G
            let axis = order[step - 1];
            h = h.wrapping_add(P[axis]);
            for (k, r) in r.iter_mut().enumerate() {
                *r += unskew - if k == axis { 1.0 } else { 0.0 };
            }
        }
        let r2: f64 = r.iter().map(|r| r * r).sum();
        visit((0.5 - r2).max(0.0), &r, mix(h));
    }
}

/// Field `f`'s gradient at a corner of hash `bits`: its own 16 bits,
/// reduced to an index into `grads` by multiply-shift.
#[inline(always)]
fn gradient<const N: usize>(grads: &[[f64; N]], bits: u64, f: usize) -> &[f64; N] {
    &grads[((((bits >> (16 * f)) & 0xFFFF) * grads.len() as u64) >> 16) as usize]
}

/// A table of corner gradients whose components are 0 or ±1, as bit
/// masks over the table's rows (at most 32): per component `k`, bit
/// `63 − i` of `rows[k]` is set where row `i`'s component is −1, bit
/// `31 − i` where it is not 0, so that `rows[k] << i` holds row `i`'s sign
/// in the sign bit and whether it is not 0 in bit 31. Picks a gradient's
/// components by shifts and masks rather than a memory lookup, the same
/// values as [`gradient`] (`0.0`, `1.0`, `−1.0`).
struct GradientBits<const N: usize> {
    /// The number of rows of the table.
    len: u64,
    /// Per component, the signs and the rows where it is not 0.
    rows: [u64; N],
}

impl<const N: usize> GradientBits<N> {
    /// The masks of `grads` (at most 32 rows, components in {0, ±1}).
    const fn of(grads: &[[f64; N]]) -> Self {
        assert!(grads.len() <= 32);
        let mut rows = [0; N];
        let mut i = 0;
        while i < grads.len() {
            let mut k = 0;
            while k < N {
                let g = grads[i][k];
                assert!(g == 0.0 || g == 1.0 || g == -1.0);
                if g != 0.0 {
                    rows[k] |= 1 << (31 - i);
                }
                if g < 0.0 {
                    rows[k] |= 1 << (63 - i);
                }
                k += 1;
            }
            i += 1;
        }
        Self {
            len: grads.len() as u64,
            rows,
        }
    }

    /// Field `f`'s gradient at a corner of hash `bits`: the row
    /// [`gradient`] picks, its components built from their bits (`1.0` is
    /// `0x3FF0…`, the sign bit 63).
    #[inline(always)]
    fn gradient(&self, bits: u64, f: usize) -> [f64; N] {
        let i = (((bits >> (16 * f)) & 0xFFFF) * self.len) >> 16;
        let mut g = [0.0; N];
        for (g, rows) in g.iter_mut().zip(self.rows) {
            let row = rows << i;
            let one = if row & (1 << 31) != 0 {
                0x3FF0_0000_0000_0000
            } else {
                0
            };
            *g = f64::from_bits(one | (row & (1 << 63)));
        }
        g
    }
}

/// [`GRAD3`] as bit masks.
const GRAD3_BITS: GradientBits<3> = GradientBits::of(&GRAD3);
/// [`GRAD4`] as bit masks.
const GRAD4_BITS: GradientBits<4> = GradientBits::of(&GRAD4);

/// `x as i64` for a whole number `x` (or ±∞ or NaN: saturated, NaN to
/// 0, as `as` does) by operations that run in SIMD lanes (`as` itself
/// does not, on x86): `x = hi · 2³² + lo` exactly, with `hi = ⌊x / 2³²⌋`
/// and `0 ≤ lo < 2³²`, each read off the low bits of `1.5 · 2⁵²` plus
/// itself (exact for magnitudes below 2⁵¹).
#[inline(always)]
fn whole_to_i64(x: f64) -> i64 {
    const TWO_32: f64 = 4_294_967_296.0;
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
    const TWO_63: f64 = 9_223_372_036_854_775_808.0;
    let hi = (x * (1.0 / TWO_32)).floor();
    let lo = x - hi * TWO_32;
    let int = |y: f64| (y + MAGIC).to_bits().wrapping_sub(MAGIC.to_bits());
    let i = (int(hi) << 32).wrapping_add(int(lo)) as i64;
    let i = if x >= TWO_63 { i64::MAX } else { i };
    let i = if x < -TWO_63 { i64::MIN } else { i };
    if x.is_nan() { 0 } else { i }
}

/// [`corners`] at [`LANES`] points `p[..][l]` at once, without a branch
/// that depends on a point, calling `visit(l, w, r, bits)` for each
/// corner of each lane `l`: the same operations in the same order, so the
/// same `w`, `r` and `bits` at every corner of every point whose offsets
/// are not NaN (a NaN coordinate makes the velocity NaN in both). Axis
/// `k`'s rank among the offsets is a count of comparisons; step `s` goes
/// along the axis of rank `s − 1`, so it adds `Pₖ` to the hash and
/// `G − 1` to `rₖ` where the rank is `s − 1`, and `G` (`G − 0`)
/// elsewhere. Each pass over the lanes is a loop the compiler runs in
/// SIMD registers (the hash and the ranks in u64 lanes).
#[inline(always)]
fn corners_lanes<const N: usize>(
    key: u64,
    p: &Lanes<N>,
    mut visit: impl FnMut(usize, f64, &[f64; N], u64),
) {
    let n = N as f64;
    let skew = ((n + 1.0).sqrt() - 1.0) / n;
    let unskew = (1.0 - 1.0 / (n + 1.0).sqrt()) / n;

    let mut r = [[0.0; LANES]; N];
    let mut h = [0; LANES];
    // the rank of axis k: how many axes come before it in decreasing
    // order of the offset, ties by axis
    let mut rank = [[0u64; LANES]; N];
    for l in 0..LANES {
        let p: [f64; N] = std::array::from_fn(|k| p[k][l]);
        let s = p.iter().sum::<f64>() * skew;
        let mut cell = [0.0; N];
        let mut hl = key;
        for k in 0..N {
            cell[k] = (p[k] + s).floor();
            hl = hl.wrapping_add((whole_to_i64(cell[k]) as u64).wrapping_mul(P[k]));
        }
        h[l] = hl;
        let t = cell.iter().sum::<f64>() * unskew;
        let mut rl = [0.0; N];
        for k in 0..N {
            rl[k] = p[k] - (cell[k] - t);
            r[k][l] = rl[k];
        }
        for k in 0..N {
            for j in 0..N {
                rank[k][l] += u64::from((rl[j] > rl[k]) | ((rl[j] == rl[k]) & (j < k)));
            }
        }
        // the cell's own corner
        let r2: f64 = rl.iter().map(|r| r * r).sum();
        visit(l, (0.5 - r2).max(0.0), &rl, mix(h[l]));
    }

    // the corners one step after another (each lane's corners in the
    // order of `corners`: the order of the lanes does not matter)
    for along in 0..N as u64 {
        for l in 0..LANES {
            let mut rl: [f64; N] = std::array::from_fn(|k| r[k][l]);
            let mut hl = h[l];
            for k in 0..N {
                let here = rank[k][l] == along;
                hl = hl.wrapping_add(if here { P[k] } else { 0 });
                rl[k] += unskew - if here { 1.0 } else { 0.0 };
                r[k][l] = rl[k];
            }
            h[l] = hl;
            let r2: f64 = rl.iter().map(|r| r * r).sum();
            visit(l, (0.5 - r2).max(0.0), &rl, mix(hl));
        }
    }
}

/// `F ≤ 4` seeded simplex-noise fields in `N` dimensions at the point `p`,
/// with their gradients: `(values, gradients)`, each field the sum over
/// the corners of `w⁴ (g · r)`. The fields share the lattice geometry and
/// differ in their corner gradients. The general form, of which
/// [`curl_3d`] and [`curl_2d`] keep only the derivatives they need.
#[cfg_attr(not(test), allow(dead_code))]
fn simplex<const N: usize, const F: usize>(
    key: u64,
    grads: &[[f64; N]],
    p: &[f64; N],
) -> ([f64; F], [[f64; N]; F]) {
    let mut value = [0.0; F];
    let mut grad = [[0.0; N]; F];
    corners(key, p, |w, r, bits| {
        let (w3, w4) = (w * w * w, w * w * w * w);
        for f in 0..F {
            let g = gradient(grads, bits, f);
            let dot: f64 = (0..N).map(|k| g[k] * r[k]).sum();
            // n = w⁴ (g·r): ∇n = w⁴ g − 8 w³ (g·r) r
            value[f] += w4 * dot;
            for k in 0..N {
                grad[f][k] += w4 * g[k] - 8.0 * w3 * dot * r[k];
            }
        }
    });
    (value, grad)
}

/// One corner's term of the 3-D curl: `∂ₖNf = w⁴ gₖ − 8 w³ (g·r) rₖ`
/// with `g[f]` field `f`'s gradient, added into `c`.
#[inline(always)]
fn curl_3d_corner(c: &mut [f64; 3], w: f64, r: &[f64; 4], g: &[[f64; 4]; 3]) {
    let (w3, w4) = (w * w * w, w * w * w * w);
    let d = g.map(|g| g[0] * r[0] + g[1] * r[1] + g[2] * r[2] + g[3] * r[3]);
    let e = 8.0 * w3;
    c[0] += w4 * (g[2][1] - g[1][2]) - e * (d[2] * r[1] - d[1] * r[2]);
    c[1] += w4 * (g[0][2] - g[2][0]) - e * (d[0] * r[2] - d[2] * r[0]);
    c[2] += w4 * (g[1][0] - g[0][1]) - e * (d[1] * r[0] - d[0] * r[1]);
}

/// One corner's term of the 2-D curl `(∂₁N, −∂₀N)`, `g` the gradient,
/// added into `c`.
#[inline(always)]
fn curl_2d_corner(c: &mut [f64; 2], w: f64, r: &[f64; 3], g: &[f64; 3]) {
    let (w3, w4) = (w * w * w, w * w * w * w);
    let e = 8.0 * w3 * (g[0] * r[0] + g[1] * r[1] + g[2] * r[2]);
    c[0] += w4 * g[1] - e * r[1];
    c[1] -= w4 * g[0] - e * r[0];
}

/// The curl in space of three 4-D noise fields `N₀, N₁, N₂` at `p`
/// (`p[3]` is time): `(∂₁N₂ − ∂₂N₁, ∂₂N₀ − ∂₀N₂, ∂₀N₁ − ∂₁N₀)`, summed
/// corner by corner from `∂ₖNf = w⁴ gₖ − 8 w³ (g·r) rₖ`.
#[inline]
fn curl_3d(key: u64, p: &[f64; 4]) -> [f64; 3] {
    let mut c = [0.0; 3];
    corners(key, p, |w, r, bits| {
        let g = [0, 1, 2].map(|f| *gradient(&GRAD4, bits, f));
        curl_3d_corner(&mut c, w, r, &g);
    });
    c
}

/// The 2-D curl `(∂₁N, −∂₀N)` of one 3-D noise field at `p` (`p[2]` is
/// time).
#[inline]
fn curl_2d(key: u64, p: &[f64; 3]) -> [f64; 2] {
    let mut c = [0.0; 2];
    corners(key, p, |w, r, bits| {
        curl_2d_corner(&mut c, w, r, gradient(&GRAD3, bits, 0));
    });
    c
}

/// How many points [`curl_3d_lanes`] and [`curl_2d_lanes`] evaluate
/// together: two AVX-512 registers of `f64`, four of AVX2.
const LANES: usize = 16;

/// Points in structure-of-arrays form: `p[k][l]`, coordinate `k` of lane
/// `l`.
type Lanes<const N: usize> = [[f64; LANES]; N];

/// [`curl_3d`] at [`LANES`] points `p[..][l]` at once, into `c[..][l]`,
/// bitwise the same; compiled once per SIMD level (kept out of line: the
/// drag loop around it is small).
#[inline(never)]
fn curl_3d_lanes(key: u64, p: &Lanes<4>, c: &mut Lanes<3>) {
    crate::simd::dispatch(Curl3d { key, p, c });
}

/// One call of [`curl_3d_walk`] as a [`Kernel`](crate::simd::Kernel).
struct Curl3d<'a> {
    key: u64,
    p: &'a Lanes<4>,
    c: &'a mut Lanes<3>,
}

impl crate::simd::Kernel for Curl3d<'_> {
    type Output = ();
    #[inline(always)]
    fn run<const L: u8>(self) {
        curl_3d_walk::<L>(self.key, self.p, self.c);
    }
}

/// One call of [`curl_2d_walk`] as a [`Kernel`](crate::simd::Kernel).
struct Curl2d<'a> {
    key: u64,
    p: &'a Lanes<3>,
    c: &'a mut Lanes<2>,
}

impl crate::simd::Kernel for Curl2d<'_> {
    type Output = ();
    #[inline(always)]
    fn run<const L: u8>(self) {
        curl_2d_walk::<L>(self.key, self.p, self.c);
    }
}

/// The body of [`curl_3d_lanes`], in the copy for SIMD level `L` (see
/// [`Kernel::run`](crate::simd::Kernel::run)).
#[inline(always)]
fn curl_3d_walk<const L: u8>(key: u64, p: &Lanes<4>, c: &mut Lanes<3>) {
    *c = [[0.0; LANES]; 3];
    corners_lanes(key, p, |l, w, r, bits| {
        let g = [0, 1, 2].map(|f| GRAD4_BITS.gradient(bits, f));
        let mut u = [c[0][l], c[1][l], c[2][l]];
        curl_3d_corner(&mut u, w, r, &g);
        for (c, u) in c.iter_mut().zip(u) {
            c[l] = u;
        }
    });
}

/// [`curl_2d`] at [`LANES`] points `p[..][l]` at once, into `c[..][l]`,
/// bitwise the same; compiled once per SIMD level.
#[inline(never)]
fn curl_2d_lanes(key: u64, p: &Lanes<3>, c: &mut Lanes<2>) {
    crate::simd::dispatch(Curl2d { key, p, c });
}

/// The body of [`curl_2d_lanes`], in the copy for SIMD level `L`.
#[inline(always)]
fn curl_2d_walk<const L: u8>(key: u64, p: &Lanes<3>, c: &mut Lanes<2>) {
    *c = [[0.0; LANES]; 2];
    corners_lanes(key, p, |l, w, r, bits| {
        let mut u = [c[0][l], c[1][l]];
        curl_2d_corner(&mut u, w, r, &GRAD3_BITS.gradient(bits, 0));
        for (c, u) in c.iter_mut().zip(u) {
            c[l] = u;
        }
    });
}

/// Turbulence: air moving at a divergence-free curl-noise velocity field
/// `u(x, t)` drags every particle toward it, `f = k (u(x, t) − v)`. See
/// the module documentation for the field.
#[derive(Debug, Clone, PartialEq)]
pub struct Turbulence<T> {
    /// Amplitude `A` (m/s), ≥ 0: each component's RMS over space and time.
    pub amplitude: T,
    /// Length scale `L` (m), > 0: the size of the eddies.
    pub length_scale: T,
    /// Time scale `τ` (s), > 0: how long the field takes to change.
    pub time_scale: T,
    /// Drag coefficient `k` (kg/s), ≥ 0.
    pub k: T,
    /// The seed: a whole number in `[0, 2⁵³ − 1]`.
    seed: u64,
    /// The noise's key, from the seed.
    key: u64,
}

impl<T: Real> Turbulence<T> {
    /// Turbulence of `amplitude` (m/s), `length_scale` (m) and `time_scale`
    /// (s), dragging with coefficient `k` (kg/s), with noise seeded by
    /// `seed` (a whole number in `[0, 2⁵³ − 1]`, a float so that scene files
    /// and Python give it as a number).
    pub fn new(
        amplitude: T,
        length_scale: T,
        time_scale: T,
        k: T,
        seed: f64,
    ) -> Result<Self, MotesError> {
        check_at_least("Turbulence amplitude", amplitude, 0.0)?;
        for (what, x) in [
            ("Turbulence length_scale", length_scale),
            ("Turbulence time_scale", time_scale),
        ] {
            if !(x > T::zero() && x.is_finite()) {
                return Err(MotesError::parameter(what, "must be finite and > 0", x));
            }
        }
        check_at_least("Turbulence k", k, 0.0)?;
        if !((0.0..=MAX_SEED).contains(&seed) && seed.fract() == 0.0) {
            return Err(MotesError::parameter(
                "Turbulence seed",
                "must be a whole number in [0, 2^53 - 1]",
                seed,
            ));
        }
        let seed = seed as u64;
        let key = mix(mix(seed.wrapping_add(GOLDEN)) ^ 0x7475_7262_756c_656e); // "turbulen"
        Ok(Self {
            amplitude,
            length_scale,
            time_scale,
            k,
            seed,
            key,
        })
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The same force in another float type (checked again there).
    pub fn cast<U: Real>(&self) -> Result<Turbulence<U>, MotesError> {
        use crate::math::cast;
        Turbulence::new(
            cast(self.amplitude),
            cast(self.length_scale),
            cast(self.time_scale),
            cast(self.k),
            self.seed as f64,
        )
    }

    /// The air's velocity `u` (m/s) at position `x` (m; 2 or 3 components)
    /// and time `t` (s), into `u[..x.len()]`. Computed in `f64` whatever
    /// `T` is.
    pub fn velocity(&self, x: &[f64], t: f64, u: &mut [f64]) {
        let inv_l = 1.0 / self.length_scale.to_f64_lossy();
        let s = t / self.time_scale.to_f64_lossy();
        let a = self.amplitude.to_f64_lossy();
        if x.len() == 2 {
            let c = curl_2d(self.key, &[x[0] * inv_l, x[1] * inv_l, s]);
            let scale = a / RMS_2D;
            u[0] = scale * c[0];
            u[1] = scale * c[1];
        } else {
            let c = curl_3d(self.key, &[x[0] * inv_l, x[1] * inv_l, x[2] * inv_l, s]);
            let scale = a / RMS_3D;
            for (u, c) in u.iter_mut().zip(c) {
                *u = scale * c;
            }
        }
    }
}

impl<T: Real> Force<T> for Turbulence<T> {
    fn name(&self) -> String {
        "Turbulence".into()
    }

    local_force!();
}

impl<T: Real> Turbulence<T> {
    /// Adds the drag toward the field, `k (u − v)`, on the particles of
    /// `p` (`D` = `p.dim`, `N = D + 1` the noise's dimension), [`LANES`]
    /// of them at a time through `curl` ([`curl_3d_lanes`] or
    /// [`curl_2d_lanes`]); a last, shorter group fills its other lanes
    /// with the origin and ignores them. `rms` is [`RMS_3D`] or
    /// [`RMS_2D`]. The same operations, per particle, as
    /// [`Turbulence::velocity`] and the drag law.
    #[inline(always)]
    fn drag_lanes<const D: usize, const N: usize>(
        &self,
        p: &ParticleView<'_, T>,
        t: T,
        f: &mut [T],
        rms: f64,
        curl: impl Fn(u64, &Lanes<N>, &mut Lanes<D>),
    ) {
        let k = self.k;
        let inv_l = 1.0 / self.length_scale.to_f64_lossy();
        let s = t.to_f64_lossy() / self.time_scale.to_f64_lossy();
        let scale = self.amplitude.to_f64_lossy() / rms;
        let mut q = [[0.0; LANES]; N];
        q[D] = [s; LANES];
        let mut c = [[0.0; LANES]; D];
        for ((f, x), v) in f
            .chunks_mut(LANES * D)
            .zip(p.x.chunks(LANES * D))
            .zip(p.v.chunks(LANES * D))
        {
            let n = x.len() / D;
            for (l, x) in x.chunks_exact(D).enumerate() {
                for (q, x) in q.iter_mut().zip(x) {
                    q[l] = x.to_f64_lossy() * inv_l;
                }
            }
            for q in &mut q[..D] {
                q[n..].fill(0.0);
            }
            curl(self.key, &q, &mut c);
            for (l, (f, v)) in f.chunks_exact_mut(D).zip(v.chunks_exact(D)).enumerate() {
                for ((f, v), c) in f.iter_mut().zip(v).zip(&c) {
                    *f += k * (T::lit(scale * c[l]) - *v);
                }
            }
        }
    }
}

impl<T: Real> BlockForce<T> for Turbulence<T> {
    #[inline(always)]
    fn add_block(&self, p: &ParticleView<'_, T>, t: T, f: &mut [T]) {
        if p.dim == 2 {
            self.drag_lanes::<2, 3>(p, t, f, RMS_2D, curl_2d_lanes);
        } else {
            self.drag_lanes::<3, 4>(p, t, f, RMS_3D, curl_3d_lanes);
        }
    }
}

impl<T: Real> LocalForce<T> for Turbulence<T> {
    local_kernels!();
}

impl<T: Real> Declared for Turbulence<T> {
    const SPEC: Spec = Spec {
        name: "Turbulence",
        scene_type: "turbulence",
        category: Category::Force,
        in_scenes: true,
        doc: "Turbulence: drag toward a divergence-free curl-noise flow, `f = k (u(x, t) − v)`, `u = ∇ × ψ` with `ψ` seeded simplex noise of length scale `length_scale` and time scale `time_scale`, each component of `u` of RMS `amplitude` (Bridson et al. 2007).",
        params: &[
            Param::new(
                "amplitude",
                ParamKind::Number,
                "m/s",
                "RMS of each component of the flow velocity",
            )
            .default(ParamDefault::Number(1.0))
            .min(0.0)
            .tunable(),
            Param::new("length_scale", ParamKind::Number, "m", "size of the eddies")
                .default(ParamDefault::Number(1.0))
                .min(1e-9),
            Param::new(
                "time_scale",
                ParamKind::Number,
                "s",
                "how long the flow takes to change",
            )
            .default(ParamDefault::Number(1.0))
            .min(1e-9),
            Param::new("k", ParamKind::Number, "kg/s", "drag coefficient")
                .default(ParamDefault::Number(0.1))
                .min(0.0)
                .tunable(),
            Param::new(
                "seed",
                ParamKind::Number,
                "",
                "noise seed, a whole number in [0, 2^53 - 1]",
            )
            .default(ParamDefault::Number(0.0))
            .min(0.0)
            .max(MAX_SEED),
        ],
    };

    fn from_params(p: &Params, _dim: usize) -> Result<Self, MotesError> {
        Self::new(
            p.number("amplitude"),
            p.number("length_scale"),
            p.number("time_scale"),
            p.number("k"),
            p.number::<f64>("seed"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A counter-based uniform in [0, 1) for test points (SplitMix64).
    fn uniform(i: u64) -> f64 {
        (mix(i.wrapping_mul(GOLDEN).wrapping_add(GOLDEN)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn points(n: usize, dim: usize, span: f64, salt: u64) -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| {
                (0..=dim)
                    .map(|c| span * (uniform(salt << 40 | (i * 4 + c) as u64) - 0.5))
                    .collect()
            })
            .collect()
    }

    /// Points in the noise's coordinates (time last) where a walk of the
    /// corners could go astray: random, at and near 0 (both signs of
    /// zero), far out (±2000 is ±1000 m at a length scale of 0.5 m, and
    /// beyond), on the lattice (vertices and the planes between cells,
    /// skewed coordinates whole or half), on the faces between simplices
    /// (tied offsets: equal coordinates, or coordinates a whole number
    /// apart) and at negative times.
    fn hard_points<const N: usize>(salt: u64) -> Vec<[f64; N]> {
        let mut i = 0;
        let mut next = || {
            i += 1;
            uniform(salt << 40 | i)
        };
        let mut out: Vec<[f64; N]> = vec![];
        for _ in 0..300 {
            out.push(std::array::from_fn(|_| 20.0 * (next() - 0.5)));
        }
        for scale in [0.0, 1e-300, 1e-12, 1e-3, 4e3, 2e6, 2f64.powi(40)] {
            for _ in 0..24 {
                out.push(std::array::from_fn(|_| scale * (next() - 0.5)));
            }
        }
        out.push([0.0; N]);
        out.push([-0.0; N]);
        let unskew = (1.0 - 1.0 / (N as f64 + 1.0).sqrt()) / N as f64;
        for _ in 0..300 {
            // a lattice vertex c, or a point between, unskewed
            let step = [1.0, 0.5, 0.25][(next() * 3.0) as usize];
            let c: [f64; N] = std::array::from_fn(|_| step * ((next() * 24.0).floor() - 12.0));
            let sum: f64 = c.iter().sum();
            out.push(c.map(|c| c - sum * unskew));
            // whole coordinates summing to 0: skewing leaves them whole
            let mut w: [f64; N] = std::array::from_fn(|_| (next() * 10.0).floor() - 5.0);
            w[N - 1] = -w[..N - 1].iter().sum::<f64>();
            out.push(w);
        }
        for _ in 0..300 {
            let mut p: [f64; N] = std::array::from_fn(|_| 8.0 * (next() - 0.5));
            let (a, b) = ((next() * N as f64) as usize, (next() * N as f64) as usize);
            let shift = [0.0, 1.0, -2.0][(next() * 3.0) as usize];
            p[a] = p[b] + shift;
            if next() < 0.3 {
                p = [p[0]; N];
            }
            out.push(p);
        }
        for _ in 0..100 {
            let mut p: [f64; N] = std::array::from_fn(|_| 8.0 * (next() - 0.5));
            p[N - 1] = -1e3 * next();
            out.push(p);
        }
        out
    }

    /// What a walk of the corners visits: `w`, `r` and the hash, as bits.
    fn walk<const N: usize>(
        p: &[f64; N],
        f: impl Fn(u64, &[f64; N], &mut dyn FnMut(f64, &[f64; N], u64)),
    ) -> Vec<(u64, [u64; N], u64)> {
        let mut seen = vec![];
        f(99, p, &mut |w, r, bits| {
            seen.push((w.to_bits(), r.map(f64::to_bits), bits))
        });
        seen
    }

    #[test]
    fn the_corner_walk_in_lanes_visits_what_the_scalar_walk_visits() {
        // the corners' kernels, offsets and hashes, bit for bit, against the
        // walk that sorts the axes with branches
        fn check<const N: usize>(salt: u64) {
            for p in hard_points::<N>(salt) {
                let want = walk(&p, |key, p, v| corners(key, p, v));
                let got = walk(&p, |key, p, v| {
                    // the point in one lane, other points in the others
                    let mut q = [[0.5; LANES]; N];
                    for k in 0..N {
                        q[k][LANES / 2] = p[k];
                    }
                    corners_lanes(key, &q, |l, w, r, bits| {
                        if l == LANES / 2 {
                            v(w, r, bits);
                        }
                    });
                });
                assert_eq!(want, got, "{p:?}");
            }
        }
        check::<3>(20);
        check::<4>(21);
    }

    #[test]
    fn the_lanes_conversion_of_whole_numbers_is_as_i64() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -1e300,
        ];
        for e in 0..64 {
            let b = 2f64.powi(e);
            for x in [b - 1.0, b, b + 1.0, b + 2.0, 3.0 * b] {
                xs.extend([x, -x, (x / 3.0).floor(), -(x / 3.0).floor()]);
            }
        }
        for i in 0..20_000 {
            // whole numbers of every size
            let e = (uniform(i) * 70.0) as i32;
            xs.push(((uniform((1 << 32) | i) - 0.5) * 2f64.powi(e)).floor());
        }
        for x in xs {
            assert_eq!(whole_to_i64(x), x as i64, "{x:e}");
        }
    }

    #[test]
    fn the_gradient_bits_pick_the_table_gradients() {
        for v in 0..1u64 << 16 {
            // other fields' bits set to something else
            let noise = mix(v) & !0xFFFF;
            for f in 0..3 {
                let bits = noise.rotate_left(16 * f as u32) & !(0xFFFF << (16 * f)) | v << (16 * f);
                let want = gradient(&GRAD4, bits, f).map(f64::to_bits);
                assert_eq!(GRAD4_BITS.gradient(bits, f).map(f64::to_bits), want);
            }
            let bits = noise | v;
            let want = gradient(&GRAD3, bits, 0).map(f64::to_bits);
            assert_eq!(GRAD3_BITS.gradient(bits, 0).map(f64::to_bits), want);
        }
    }

    #[test]
    fn the_curl_in_lanes_is_bitwise_the_scalar_curl() {
        let key = 0x5eed;
        let pts = hard_points::<4>(22);
        for (g, group) in pts.chunks(LANES).enumerate() {
            // a group in its lanes, rotated so that a point meets several
            let mut q = [[0.0; LANES]; 4];
            for (l, p) in group.iter().enumerate() {
                for k in 0..4 {
                    q[k][(l + g) % LANES] = p[k];
                }
            }
            let mut c = [[0.0; LANES]; 3];
            curl_3d_lanes(key, &q, &mut c);
            for (l, p) in group.iter().enumerate() {
                let got = [0, 1, 2].map(|k| c[k][(l + g) % LANES].to_bits());
                assert_eq!(got, curl_3d(key, p).map(f64::to_bits), "{p:?}");
            }
        }
        let pts = hard_points::<3>(23);
        for group in pts.chunks(LANES) {
            let mut q = [[0.0; LANES]; 3];
            for (l, p) in group.iter().enumerate() {
                for k in 0..3 {
                    q[k][l] = p[k];
                }
            }
            let mut c = [[0.0; LANES]; 2];
            curl_2d_lanes(key, &q, &mut c);
            for (l, p) in group.iter().enumerate() {
                let got = [0, 1].map(|k| c[k][l].to_bits());
                assert_eq!(got, curl_2d(key, p).map(f64::to_bits), "{p:?}");
            }
        }
        // a NaN coordinate makes the curl NaN in both, and leaves the
        // other lanes alone
        let mut q = [[0.25; LANES]; 4];
        q[1][3] = f64::NAN;
        let mut c = [[0.0; LANES]; 3];
        curl_3d_lanes(key, &q, &mut c);
        let p = [0.25; 4];
        let mut bad = p;
        bad[1] = f64::NAN;
        assert!(curl_3d(key, &bad).iter().all(|c| c.is_nan()));
        for l in 0..LANES {
            let got = [0, 1, 2].map(|k| c[k][l]);
            if l == 3 {
                assert!(got.iter().all(|c| c.is_nan()), "{got:?}");
            } else {
                assert_eq!(got.map(f64::to_bits), curl_3d(key, &p).map(f64::to_bits));
            }
        }
    }

    /// The force the turbulence added before it went by lanes: one
    /// particle at a time through [`Turbulence::velocity`].
    fn force_one_by_one<T: Real>(w: &Turbulence<T>, p: &ParticleView<'_, T>, t: T, f: &mut [T]) {
        let (k, d, t) = (w.k, p.dim, t.to_f64_lossy());
        let (mut x, mut u) = ([0.0; 3], [0.0; 3]);
        for ((f, xp), v) in f
            .chunks_exact_mut(d)
            .zip(p.x.chunks_exact(d))
            .zip(p.v.chunks_exact(d))
        {
            for c in 0..d {
                x[c] = xp[c].to_f64_lossy();
            }
            w.velocity(&x[..d], t, &mut u);
            for c in 0..d {
                f[c] += k * (T::lit(u[c]) - v[c]);
            }
        }
    }

    #[test]
    fn the_force_on_a_block_is_bitwise_one_particle_at_a_time() {
        // blocks of 1 to 257 particles (whole groups of lanes and
        // remainders) at hard points in metres, f32 and f64, 2-D and 3-D,
        // at times of either sign
        fn check<T: Real, const N: usize>(salt: u64) {
            let d = N - 1;
            for (l, tau) in [(0.5, 1.0), (0.37, 0.3)] {
                let w =
                    Turbulence::<T>::new(T::lit(1.3), T::lit(l), T::lit(tau), T::lit(0.7), 42.0)
                        .unwrap();
                let pts = hard_points::<N>(salt);
                let x: Vec<T> = pts
                    .iter()
                    .flat_map(|p| p[..d].iter().map(|x| T::lit(x * l)))
                    .collect();
                let v: Vec<T> = (0..x.len())
                    .map(|i| T::lit(uniform(i as u64) - 0.5))
                    .collect();
                let mut ps = crate::ParticleSystem::<T>::new(d).unwrap();
                ps.add_particles(&x, Some(&v), crate::Masses::Uniform(T::lit(1.0)))
                    .unwrap();
                let all = ps.view();
                let f0: Vec<T> = (0..x.len())
                    .map(|i| T::lit(uniform(1 << 50 | i as u64)))
                    .collect();
                let times = [0.0, -3.75, 2.5e5, 0.1234];
                for n in 1..=257 {
                    let first = (n * 37) % (all.len() - n);
                    let p = all.slice(first, first + n);
                    let t = T::lit(times[n % 4]);
                    let mut want = f0[..n * d].to_vec();
                    force_one_by_one(&w, &p, t, &mut want);
                    let mut got = f0[..n * d].to_vec();
                    w.apply_local(&p, t, &mut got);
                    let bits = |f: &[T]| {
                        f.iter()
                            .map(|f| f.to_f64_lossy().to_bits())
                            .collect::<Vec<_>>()
                    };
                    assert_eq!(bits(&got), bits(&want), "{d}-D, {n} from {first}");
                }
            }
        }
        check::<f64, 4>(24);
        check::<f32, 4>(25);
        check::<f64, 3>(26);
        check::<f32, 3>(27);
    }

    #[test]
    fn the_noise_gradient_is_the_derivative_of_the_noise() {
        // the analytic gradient against central differences of the value
        let key = 11;
        let h = 1e-6;
        for p in points(2000, 3, 20.0, 1) {
            let p: [f64; 4] = [p[0], p[1], p[2], p[3]];
            let (_, g) = simplex::<4, 3>(key, &GRAD4, &p);
            for k in 0..4 {
                let (mut a, mut b) = (p, p);
                a[k] += h;
                b[k] -= h;
                let (va, vb) = (
                    simplex::<4, 3>(key, &GRAD4, &a).0,
                    simplex::<4, 3>(key, &GRAD4, &b).0,
                );
                for f in 0..3 {
                    let num = (va[f] - vb[f]) / (2.0 * h);
                    assert!(
                        (num - g[f][k]).abs() < 1e-6,
                        "{p:?} {k} {f}: {num} vs {}",
                        g[f][k]
                    );
                }
            }
        }
        for p in points(2000, 2, 20.0, 2) {
            let p: [f64; 3] = [p[0], p[1], p[2]];
            let (_, g) = simplex::<3, 1>(5, &GRAD3, &p);
            for k in 0..3 {
                let (mut a, mut b) = (p, p);
                a[k] += h;
                b[k] -= h;
                let num = (simplex::<3, 1>(5, &GRAD3, &a).0[0]
                    - simplex::<3, 1>(5, &GRAD3, &b).0[0])
                    / (2.0 * h);
                assert!((num - g[0][k]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn the_curls_are_those_of_the_general_noise_gradients() {
        // a second form of the same sums: the curl of the full gradients
        for p in points(2000, 3, 20.0, 9) {
            let q = [p[0], p[1], p[2], p[3]];
            let (_, g) = simplex::<4, 3>(77, &GRAD4, &q);
            let want = [g[2][1] - g[1][2], g[0][2] - g[2][0], g[1][0] - g[0][1]];
            let got = curl_3d(77, &q);
            for c in 0..3 {
                assert!((got[c] - want[c]).abs() < 1e-15, "{got:?} vs {want:?}");
            }
            let q = [p[0], p[1], p[2]];
            let (_, g) = simplex::<3, 1>(78, &GRAD3, &q);
            let got = curl_2d(78, &q);
            assert!((got[0] - g[0][1]).abs() < 1e-15 && (got[1] + g[0][0]).abs() < 1e-15);
        }
    }

    /// The numerical divergence `Σ ∂uᵢ/∂xᵢ` by central differences, and the
    /// size of the velocity gradient `|∇u|` (Frobenius), at `x`.
    fn divergence(w: &Turbulence<f64>, x: &[f64], t: f64, h: f64) -> (f64, f64) {
        let d = x.len();
        let (mut div, mut norm2) = (0.0, 0.0);
        for j in 0..d {
            let (mut a, mut b) = (x.to_vec(), x.to_vec());
            a[j] += h;
            b[j] -= h;
            let (mut ua, mut ub) = ([0.0; 3], [0.0; 3]);
            w.velocity(&a, t, &mut ua);
            w.velocity(&b, t, &mut ub);
            for i in 0..d {
                let dij = (ua[i] - ub[i]) / (2.0 * h);
                norm2 += dij * dij;
                if i == j {
                    div += dij;
                }
            }
        }
        (div, norm2.sqrt())
    }

    #[test]
    fn the_flow_is_divergence_free() {
        for dim in [2, 3] {
            let w = Turbulence::new(2.0, 0.7, 0.5, 1.0, 3.0).unwrap();
            let mut worst: f64 = 0.0;
            let mut typical = 0.0;
            let pts = points(3000, dim, 10.0, 3);
            for p in &pts {
                let (div, grad) = divergence(&w, &p[..dim], p[dim], 1e-5);
                worst = worst.max(div.abs() / grad.max(1e-300));
                typical += grad / pts.len() as f64;
            }
            // central differences of a C² field: error O(h²) plus rounding
            // (~1e-11 relative); a field with a divergent part would give
            // O(1) (checked below)
            assert!(worst < 1e-6, "{dim}-D: |div u| / |∇u| up to {worst}");
            assert!(typical > 0.5, "{dim}-D: |∇u| {typical}");
        }
        // the check can fail: the gradient of the same noise (∇N, not its
        // curl) has a divergence of the order of its gradient
        let key = 1;
        let mut big = 0;
        for p in points(200, 3, 10.0, 4) {
            let h = 1e-5;
            let mut div = 0.0;
            for j in 0..3 {
                let (mut a, mut b) = ([p[0], p[1], p[2], p[3]], [p[0], p[1], p[2], p[3]]);
                a[j] += h;
                b[j] -= h;
                div += (simplex::<4, 3>(key, &GRAD4, &a).1[0][j]
                    - simplex::<4, 3>(key, &GRAD4, &b).1[0][j])
                    / (2.0 * h);
            }
            big += usize::from(div.abs() > 0.1);
        }
        assert!(big > 100, "{big}");
    }

    fn field(w: &Turbulence<f64>, pts: &[Vec<f64>], dim: usize) -> Vec<u64> {
        pts.iter()
            .flat_map(|p| {
                let mut u = [0.0; 3];
                w.velocity(&p[..dim], p[dim], &mut u);
                u[..dim].iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            })
            .collect()
    }

    #[test]
    fn the_same_seed_gives_the_same_field_and_another_seed_another() {
        for dim in [2, 3] {
            let pts = points(500, dim, 8.0, 5);
            let a = Turbulence::new(1.0, 1.0, 1.0, 0.1, 7.0).unwrap();
            let b = Turbulence::new(1.0, 1.0, 1.0, 0.1, 7.0).unwrap();
            let c = Turbulence::new(1.0, 1.0, 1.0, 0.1, 8.0).unwrap();
            assert_eq!(field(&a, &pts, dim), field(&b, &pts, dim));
            let (fa, fc) = (field(&a, &pts, dim), field(&c, &pts, dim));
            // (a point whose few nearby corners drew the same gradients by
            // chance — about (1/12)² of them in 2-D — has the same value)
            let same = fa.iter().zip(&fc).filter(|(x, y)| x == y).count();
            assert!(
                same < fa.len() / 20,
                "{dim}-D: {same} of {} equal",
                fa.len()
            );
            // and uncorrelated
            let x: Vec<f64> = fa.iter().map(|&b| f64::from_bits(b)).collect();
            let y: Vec<f64> = fc.iter().map(|&b| f64::from_bits(b)).collect();
            let r = crate::emit::rng::stats::correlation(&x, &y);
            assert!(r.abs() < 0.15, "{dim}-D: correlation {r}");
        }
    }

    /// The RMS of each component of `u` over `n` points spread over many
    /// eddies and times.
    fn rms(w: &Turbulence<f64>, dim: usize, span: f64, salt: u64) -> Vec<f64> {
        let n = 20_000;
        let mut s = vec![0.0; dim];
        for p in points(n, dim, span, salt) {
            let mut u = [0.0; 3];
            w.velocity(&p[..dim], p[dim] * 10.0, &mut u);
            for c in 0..dim {
                s[c] += u[c] * u[c];
            }
        }
        s.iter().map(|s| (s / n as f64).sqrt()).collect()
    }

    #[test]
    fn amplitude_and_scales_scale_the_field_as_documented() {
        for dim in [2, 3] {
            // each component's RMS is about the amplitude (other points and
            // seed than the constants were measured with)
            let w = Turbulence::new(2.5, 1.0, 1.0, 0.1, 1234.0).unwrap();
            for (c, r) in rms(&w, dim, 200.0, 6).iter().enumerate() {
                assert!(
                    (r / 2.5 - 1.0).abs() < 0.05,
                    "{dim}-D component {c}: RMS {r}"
                );
            }
            // u is linear in A; with L and τ it is u₁(x / L, t / τ) (powers
            // of two: the scaled arguments are exact)
            let one = Turbulence::new(1.0, 1.0, 1.0, 0.1, 9.0).unwrap();
            let scaled = Turbulence::new(3.0, 4.0, 0.5, 0.1, 9.0).unwrap();
            for p in points(300, dim, 10.0, 7) {
                let (mut u1, mut u2) = ([0.0; 3], [0.0; 3]);
                one.velocity(&p[..dim], p[dim], &mut u1);
                let x: Vec<f64> = p[..dim].iter().map(|x| 4.0 * x).collect();
                scaled.velocity(&x, 0.5 * p[dim], &mut u2);
                for c in 0..dim {
                    assert!(
                        (u2[c] - 3.0 * u1[c]).abs() <= 1e-14 * u1[c].abs().max(1.0),
                        "{u1:?} {u2:?}"
                    );
                }
            }
            // the field changes over the time scale: correlation of u at
            // times far apart is small, at close times near 1
            let w = Turbulence::new(1.0, 1.0, 0.5, 0.1, 2.0).unwrap();
            let corr_at = |dt: f64| {
                let (mut a, mut b) = (vec![], vec![]);
                for p in points(4000, dim, 50.0, 8) {
                    let (mut u, mut v) = ([0.0; 3], [0.0; 3]);
                    w.velocity(&p[..dim], 0.0, &mut u);
                    w.velocity(&p[..dim], dt, &mut v);
                    a.push(u[0]);
                    b.push(v[0]);
                }
                crate::emit::rng::stats::correlation(&a, &b)
            };
            assert!(corr_at(0.01) > 0.99);
            assert!(corr_at(5.0).abs() < 0.1);
        }
    }

    #[test]
    fn bad_parameters_are_refused_with_the_parameter_named() {
        let msg = |a: f64, l: f64, t: f64, k: f64, s: f64| {
            Turbulence::<f64>::new(a, l, t, k, s)
                .unwrap_err()
                .to_string()
        };
        assert!(msg(-1.0, 1.0, 1.0, 0.1, 0.0).contains("amplitude"));
        assert!(msg(1.0, 0.0, 1.0, 0.1, 0.0).contains("length_scale"));
        assert!(msg(1.0, f64::INFINITY, 1.0, 0.1, 0.0).contains("length_scale"));
        assert!(msg(1.0, 1.0, -2.0, 0.1, 0.0).contains("time_scale"));
        assert!(msg(1.0, 1.0, 1.0, f64::NAN, 0.0).contains("Turbulence k"));
        assert!(msg(1.0, 1.0, 1.0, 0.1, 1.5).contains("seed"));
        assert!(msg(1.0, 1.0, 1.0, 0.1, -1.0).contains("seed"));
        assert!(msg(1.0, 1.0, 1.0, 0.1, 1e17).contains("seed"));
    }
}
