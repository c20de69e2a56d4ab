//! The turbulence field's cost per particle, one particle at a time (the
//! way `Turbulence::apply_local` evaluated it before it went by lanes,
//! through the public `Turbulence::velocity`) against the force's own
//! block evaluation, on blocks of 256 particles as the fused kernel calls
//! it (`cargo run --release -p motes-core --example turbulence`). The two
//! are timed in turn, round after round, and the medians and ranges of
//! the rounds printed; the forces are checked to be the same bits.
use std::time::Instant;

use motes_core::prelude::*;
use motes_core::{LocalForce, ParticleView, Turbulence};

/// Particles in a block of the fused kernel.
const BLOCK: usize = 256;

/// One particle at a time: the per-particle loop `apply_local` ran before.
fn one_by_one<T: Real>(w: &Turbulence<T>, p: &ParticleView<'_, T>, t: T, f: &mut [T]) {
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

/// Nanoseconds per particle of one pass of `eval` over `p` in blocks.
fn time<T: Real>(
    p: &ParticleView<'_, T>,
    f: &mut [T],
    mut eval: impl FnMut(&ParticleView<'_, T>, &mut [T]),
) -> f64 {
    let (n, d) = (p.len(), p.dim);
    f.fill(T::zero());
    let start = Instant::now();
    for (b, f) in f.chunks_mut(BLOCK * d).enumerate() {
        eval(&p.slice(b * BLOCK, (b * BLOCK + BLOCK).min(n)), f);
    }
    start.elapsed().as_secs_f64() * 1e9 / n as f64
}

fn median_and_range(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn run<T: Real>(name: &str, dim: usize, rounds: usize) {
    let n = 1 << 16;
    let mut s: u64 = 7;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    // a fountain's worth of space: 2 m across, eddies of 0.5 m
    let x: Vec<T> = (0..n * dim).map(|_| T::lit(2.0 * rnd() - 1.0)).collect();
    let v: Vec<T> = (0..n * dim).map(|_| T::lit(rnd() - 0.5)).collect();
    let mut ps = ParticleSystem::<T>::new(dim).unwrap();
    ps.add_particles(&x, Some(&v), Masses::Uniform(T::lit(1.0)))
        .unwrap();
    let w = Turbulence::<T>::new(T::lit(1.0), T::lit(0.5), T::lit(1.0), T::lit(0.05), 7.0).unwrap();
    let p = ps.view();
    let t = T::lit(1.25);
    let (mut fa, mut fb) = (vec![T::zero(); n * dim], vec![T::zero(); n * dim]);
    let (mut before, mut after) = (vec![], vec![]);
    for _ in 0..rounds {
        before.push(time(&p, &mut fa, |p, f| one_by_one(&w, p, t, f)));
        after.push(time(&p, &mut fb, |p, f| w.apply_local(p, t, f)));
        let same = fa
            .iter()
            .zip(&fb)
            .all(|(a, b)| a.to_f64_lossy().to_bits() == b.to_f64_lossy().to_bits());
        assert!(same, "the two evaluations differ");
    }
    let ratios = before.iter().zip(&after).map(|(b, a)| b / a).collect();
    let (b, b0, b1) = median_and_range(before);
    let (a, a0, a1) = median_and_range(after);
    let (r, r0, r1) = median_and_range(ratios);
    println!(
        "{name} {dim}-D: one by one {b:.1} ns/particle ({b0:.1}-{b1:.1}), \
         in lanes {a:.1} ({a0:.1}-{a1:.1}); speed-up {r:.2}x ({r0:.2}-{r1:.2}), \
         medians of {rounds} interleaved rounds"
    );
}

fn main() {
    let rounds = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(9);
    run::<f64>("f64", 3, rounds);
    run::<f32>("f32", 3, rounds);
    run::<f64>("f64", 2, rounds);
}
