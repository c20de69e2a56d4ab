//! The broad phase: which particles of a block come near a shape's
//! bounding box this step, 64 at a time as bit sets, without branches, so
//! that only those are swept and tested against the shape itself.
//!
//! Two ways to the same bits (a conservative filter: the narrow phase
//! decides every contact): [`near_bounds`] from the particles' rows, for
//! one shape at a time; and [`SweptBoxes`], each particle's box over the
//! step laid out by component, filled once a step for a block and shared
//! by all of its colliders, whose test is a few comparisons a particle.

use motes_ode::Real;

/// The broad phase: the bit set of the particles of a group (`x`, `k × D`,
/// `k ≤ 64`; with `prev`, the segments from there to `x`) whose position or
/// segment, grown by its radius, meets the box `(lo, hi)` grown by `reach`
/// (m). A particle outside it is farther than `reach` from the solid the
/// box holds, so neither its sweep nor its end-of-step test can find
/// contact. Branch-free, one loop for each case, so that the compiler
/// takes several rows at a time.
#[inline(always)]
pub(super) fn near_bounds<T: Real, const D: usize>(
    bounds: &([T; 3], [T; 3]),
    reach: T,
    x: &[T],
    prev: Option<&[T]>,
    radius: Option<&[T]>,
) -> u64 {
    #[inline(always)]
    fn each<T: Real, const D: usize>(
        (lo, hi): &([T; 3], [T; 3]),
        x: &[T],
        prev: &[T],
        r: impl Fn(usize) -> T,
    ) -> u64 {
        let mut near = 0u64;
        for (k, (xi, pi)) in x.chunks_exact(D).zip(prev.chunks_exact(D)).enumerate() {
            let r = r(k);
            let mut meets = true;
            for c in 0..D {
                let (a, b) = (pi[c].min(xi[c]), pi[c].max(xi[c]));
                meets &= (a - r <= hi[c]) & (b + r >= lo[c]);
            }
            near |= (meets as u64) << k;
        }
        near
    }
    // a point is the segment from itself
    let prev = prev.unwrap_or(x);
    match radius {
        None => each::<T, D>(bounds, x, prev, |_| reach),
        Some(radius) => each::<T, D>(bounds, x, prev, |k| radius[k] + reach),
    }
}

/// The particles of a group a bit set holds (its bit `k`: particle `k`).
pub(super) const GROUP: usize = 64;

/// The bits of the first `rows` (≤ [`GROUP`]) particles of a group.
#[inline(always)]
pub(super) fn rows_of(rows: usize) -> u64 {
    if rows >= GROUP {
        u64::MAX
    } else {
        (1u64 << rows) - 1
    }
}

/// Groups of 64 particles whose broad-phase masks the sweep hands on to
/// the end-of-step test (the parallel routes' chunks of 4096 fit).
pub(super) const MASKS: usize = 64;

/// How far past a shape's [`bounds`](Shape::bounds) the broad phase still
/// looks (m): the contact distance `epsilon`, and a margin of 1e-4 of the
/// box's size and place, far above the rounding of any distance computed
/// there, so that it lets through every particle the tests would find.
pub(super) fn reach_of<T: Real>((lo, hi): &([T; 3], [T; 3]), epsilon: T) -> T {
    let mut size = T::one();
    for c in 0..3 {
        size = size.max(lo[c].abs()).max(hi[c].abs()).max(hi[c] - lo[c]);
    }
    epsilon + T::lit(1e-4) * size
}

/// Each particle's box over the step, for the particles of a block, laid
/// out by component (component `c` of particle `k` at `c × len + k`): the
/// box of its segment from its position at the start of the step to the
/// end (or of its end position alone), grown by its radius (m).
///
/// Filled once a step, before the block's colliders, and shared by them:
/// the test against a shape's bounds is then six comparisons a particle,
/// many particles at a time. A collider that moves a particle extends the
/// particle's box to its new position (`SweptBoxes::extend`), so that
/// the box still holds the segment the next collider sweeps (from the
/// start of the step to where the particle is now).
#[derive(Debug)]
pub struct SweptBoxes<'a, T> {
    lo: &'a mut [T],
    hi: &'a mut [T],
    len: usize,
}

impl<'a, T: Real> SweptBoxes<'a, T> {
    /// The boxes of `len` particles of dimension `D` from `lo` and `hi`
    /// (each at least `D × len` long), from the start positions `x_prev`
    /// (m, `len × D`, or none: the end positions alone) to the end
    /// positions `x` (m, `len × D`), grown by the `radius` (m, `len`).
    pub fn fill<const D: usize>(
        lo: &'a mut [T],
        hi: &'a mut [T],
        x_prev: Option<&[T]>,
        x: &[T],
        radius: Option<&[T]>,
    ) -> Self {
        let len = x.len() / D;
        let prev = x_prev.unwrap_or(x);
        for c in 0..D {
            let (lo, hi) = (
                &mut lo[c * len..(c + 1) * len],
                &mut hi[c * len..(c + 1) * len],
            );
            for (k, (lo, hi)) in lo.iter_mut().zip(hi.iter_mut()).enumerate() {
                let (a, b) = (prev[k * D + c], x[k * D + c]);
                let r = radius.map_or(T::zero(), |r| r[k]);
                *lo = a.min(b) - r;
                *hi = a.max(b) + r;
            }
        }
        Self { lo, hi, len }
    }

    /// The same boxes, borrowed again (for the next collider of the block).
    pub fn reborrow(&mut self) -> SweptBoxes<'_, T> {
        SweptBoxes {
            lo: &mut *self.lo,
            hi: &mut *self.hi,
            len: self.len,
        }
    }

    /// How many particles' boxes it holds.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The bit set of the particles `first..first + 64` (fewer at the end)
    /// whose box meets the box `(lo, hi)` grown by `reach` (m).
    #[inline(always)]
    pub(super) fn near<const D: usize>(
        &self,
        (lo, hi): &([T; 3], [T; 3]),
        reach: T,
        first: usize,
    ) -> u64 {
        let n = self.len.saturating_sub(first).min(64);
        let grown_lo: [T; D] = std::array::from_fn(|c| lo[c] - reach);
        let grown_hi: [T; D] = std::array::from_fn(|c| hi[c] + reach);
        let mut meets = [true; 64];
        for c in 0..D {
            let at = c * self.len + first;
            let (blo, bhi) = (&self.lo[at..at + n], &self.hi[at..at + n]);
            for ((m, &a), &b) in meets.iter_mut().zip(blo).zip(bhi) {
                *m &= (a <= grown_hi[c]) & (b >= grown_lo[c]);
            }
        }
        let mut near = 0u64;
        for (k, &m) in meets[..n].iter().enumerate() {
            near |= (m as u64) << k;
        }
        near
    }

    /// Grows particle `k`'s box to hold `x` (m) and its radius `r` (m).
    #[inline]
    pub(super) fn extend<const D: usize>(&mut self, k: usize, x: &[T], r: T) {
        for (c, &xc) in x.iter().enumerate().take(D) {
            let i = c * self.len + k;
            self.lo[i] = self.lo[i].min(xc - r);
            self.hi[i] = self.hi[i].max(xc + r);
        }
    }

    /// Grows every particle's box to hold its row of `x` (m, `len × D`)
    /// and its radius (m, `len`, or none).
    pub(super) fn extend_all<const D: usize>(&mut self, x: &[T], radius: Option<&[T]>) {
        for k in 0..self.len.min(x.len() / D) {
            let r = radius.map_or(T::zero(), |r| r[k]);
            self.extend::<D>(k, &x[k * D..(k + 1) * D], r);
        }
    }
}
