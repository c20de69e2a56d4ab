//! n-body gravity against a direct sum, a closed-form orbit, Barnes–Hut
//! against all pairs, and thread-count determinism.

use motes_core::prelude::*;
use motes_core::{NBodyGravity, NBodyMethod, set_num_threads};

fn uniform(i: u64) -> f64 {
    let mut z = i.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// `n` particles in the unit ball, masses 1/n.
fn ball(n: usize, dim: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = Vec::with_capacity(n * dim);
    let mut k = 0u64;
    while x.len() < n * dim {
        let p: Vec<f64> = (0..dim)
            .map(|_| {
                k += 1;
                2.0 * uniform(k) - 1.0
            })
            .collect();
        if p.iter().map(|c| c * c).sum::<f64>() <= 1.0 {
            x.extend(p);
        }
    }
    (x, vec![1.0 / n as f64; n])
}

fn forces(x: &[f64], m: &[f64], dim: usize, method: NBodyMethod<f64>, eps: f64) -> Vec<f64> {
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(x, None, Masses::PerParticle(m)).unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(NBodyGravity::new(1.0, eps, method).unwrap()))
        .unwrap();
    w.compute_forces().unwrap().to_vec()
}

fn direct(x: &[f64], m: &[f64], dim: usize, eps: f64) -> Vec<f64> {
    let n = m.len();
    let mut f = vec![0.0; n * dim];
    for i in 0..n {
        for j in 0..n {
            if i == j {
                continue;
            }
            let d: Vec<f64> = (0..dim).map(|c| x[j * dim + c] - x[i * dim + c]).collect();
            let r2: f64 = d.iter().map(|c| c * c).sum::<f64>() + eps * eps;
            for c in 0..dim {
                f[i * dim + c] += m[i] * m[j] * d[c] / r2.powf(1.5);
            }
        }
    }
    f
}

fn relative_errors(a: &[f64], b: &[f64], dim: usize) -> Vec<f64> {
    let mut e: Vec<f64> = a
        .chunks(dim)
        .zip(b.chunks(dim))
        .map(|(a, b)| {
            let d: f64 = a
                .iter()
                .zip(b)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            let s: f64 = b.iter().map(|b| b * b).sum::<f64>().sqrt();
            d / s
        })
        .collect();
    e.sort_by(|a, b| a.partial_cmp(b).unwrap());
    e
}

#[test]
fn all_pairs_matches_a_direct_sum() {
    for dim in [2, 3] {
        let (x, mut m) = ball(300, dim);
        m.iter_mut()
            .enumerate()
            .for_each(|(i, m)| *m *= 1.0 + uniform(1 << 50 | i as u64));
        let got = forces(&x, &m, dim, NBodyMethod::AllPairs, 1e-2);
        let want = direct(&x, &m, dim, 1e-2);
        let worst = relative_errors(&got, &want, dim).last().copied().unwrap();
        assert!(worst < 1e-12, "{dim}-D: {worst}");
    }
}

#[test]
fn a_circular_two_body_orbit_closes_after_one_period() {
    // two unit masses 1 m apart: each circles the centre at v = √(G M / d)/2
    let (d, g, mass) = (1.0f64, 1.0f64, 1.0f64);
    let v = (g * 2.0 * mass / d).sqrt() / 2.0;
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(
        &[-0.5, 0.0, 0.0, 0.5, 0.0, 0.0],
        Some(&[0.0, -v, 0.0, 0.0, v, 0.0]),
        Masses::Uniform(mass),
    )
    .unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(
        NBodyGravity::new(g, 0.0, NBodyMethod::AllPairs).unwrap(),
    ))
    .unwrap();
    let period = 2.0 * std::f64::consts::PI * (d.powi(3) / (g * 2.0 * mass)).sqrt();
    w.set_tolerances(1e-11, 1e-13).unwrap();
    w.advance(period, IntegratorKind::Rk45, None).unwrap();
    let x = w.particles().positions();
    assert!((x[0] + 0.5).abs() < 1e-8 && x[1].abs() < 1e-8, "{x:?}");
    let e = w.kinetic_energy() + w.potential_energy().unwrap();
    assert!((e - (2.0 * 0.5 * v * v - g / d)).abs() < 1e-9);
}

#[test]
fn barnes_hut_approaches_all_pairs_as_theta_shrinks() {
    let (x, m) = ball(3000, 3);
    let exact = forces(&x, &m, 3, NBodyMethod::AllPairs, 1e-2);
    let at = |theta: f64| {
        relative_errors(
            &forces(&x, &m, 3, NBodyMethod::BarnesHut { theta }, 1e-2),
            &exact,
            3,
        )
    };
    let e0 = at(0.0);
    assert!(
        e0.last().unwrap() < &1e-10,
        "theta = 0 opens every cell: {:?}",
        e0.last()
    );
    let mut previous = f64::INFINITY;
    for theta in [1.0, 0.7, 0.5, 0.3] {
        let e = at(theta);
        let (median, p99) = (e[e.len() / 2], e[e.len() * 99 / 100]);
        assert!(
            median < previous,
            "theta {theta}: median error {median} did not shrink"
        );
        previous = median;
        if theta <= 0.5 {
            assert!(
                median < 1e-2 && p99 < 5e-2,
                "theta {theta}: median {median}, p99 {p99}"
            );
        }
    }
}

#[test]
fn nbody_is_bitwise_identical_for_one_and_two_threads() {
    let (x, m) = ball(10_000, 3);
    for method in [NBodyMethod::AllPairs, NBodyMethod::BarnesHut { theta: 0.6 }] {
        set_num_threads(1).unwrap();
        let one = forces(&x, &m, 3, method, 1e-2);
        set_num_threads(2).unwrap();
        let two = forces(&x, &m, 3, method, 1e-2);
        assert!(
            one.iter()
                .zip(&two)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{method:?}"
        );
    }
}

#[test]
fn all_pairs_conserves_momentum() {
    let (x, m) = ball(200, 3);
    let v: Vec<f64> = (0..600)
        .map(|i| 0.1 * (uniform(7 << 40 | i as u64) - 0.5))
        .collect();
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&x, Some(&v), Masses::PerParticle(&m))
        .unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(
        NBodyGravity::new(1.0, 1e-2, NBodyMethod::AllPairs).unwrap(),
    ))
    .unwrap();
    let p0 = w.momentum();
    w.step(1e-3, IntegratorKind::Verlet, 200).unwrap();
    let p1 = w.momentum();
    for c in 0..3 {
        assert!((p1[c] - p0[c]).abs() < 1e-14, "{p0:?} -> {p1:?}");
    }
}

#[test]
fn verlet_carries_the_acceleration_when_it_ignores_velocity() {
    // leapfrog: one evaluation a step; a zero drag (velocity-dependent, adds
    // nothing) forces two, and the bits must not change
    let (x, m) = ball(500, 3);
    let run = |with_drag: bool| {
        let mut ps = ParticleSystem::new(3).unwrap();
        ps.add_particles(&x, None, Masses::PerParticle(&m)).unwrap();
        let mut w = World::new(ps);
        w.add_force(Box::new(
            NBodyGravity::new(1.0, 1e-2, NBodyMethod::AllPairs).unwrap(),
        ))
        .unwrap();
        if with_drag {
            w.add_force(Box::new(Drag::new(0.0).unwrap())).unwrap();
        }
        w.step(1e-3, IntegratorKind::Verlet, 10).unwrap();
        w.step(1e-3, IntegratorKind::Verlet, 10).unwrap();
        let bits: Vec<u64> = w
            .particles()
            .positions()
            .iter()
            .chain(w.particles().velocities())
            .map(|v| v.to_bits())
            .collect();
        (bits, w.evaluations())
    };
    let (carried, evals) = run(false);
    let (plain, evals_plain) = run(true);
    assert_eq!(carried, plain);
    assert_eq!(evals_plain, 40);
    assert_eq!(
        evals, 22,
        "one per step, plus one at the start of each call"
    );
}
