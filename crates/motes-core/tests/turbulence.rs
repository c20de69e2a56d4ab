//! Curl-noise turbulence through the world: the drag law, determinism
//! across threads and routes, and its place in the list of kinds.

use motes_core::prelude::*;
use motes_core::{Turbulence, kinds, set_num_threads};

/// A counter-based uniform in [0, 1) (SplitMix64).
fn uniform(i: u64) -> f64 {
    let mut z = i.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

fn cloud(n: usize, dim: usize, force: Turbulence<f64>) -> World<f64> {
    let x: Vec<f64> = (0..n * dim).map(|i| 4.0 * uniform(i as u64)).collect();
    let v: Vec<f64> = (0..n * dim)
        .map(|i| uniform(1 << 40 | i as u64) - 0.5)
        .collect();
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(&x, Some(&v), Masses::Uniform(0.5))
        .unwrap();
    let mut w = World::new(ps);
    let mut g = vec![0.0; dim];
    g[1] = -9.81;
    w.add_force(Box::new(Gravity::new(&g).unwrap())).unwrap();
    w.add_force(Box::new(force)).unwrap();
    w
}

fn bits(w: &World<f64>) -> Vec<u64> {
    let p = w.particles();
    p.positions()
        .iter()
        .chain(p.velocities())
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn turbulence_is_bitwise_the_same_with_one_and_two_threads_fused_or_not() {
    for dim in [2, 3] {
        let n = 9_000; // above the parallel threshold (8192)
        let run = |threads: usize, fused: bool, kind: IntegratorKind| {
            set_num_threads(threads).unwrap();
            let t = Turbulence::new(1.5, 0.8, 0.3, 0.4, 17.0).unwrap();
            let mut w = cloud(n, dim, t);
            w.set_fused(fused);
            w.step(1e-3, kind, 8).unwrap();
            bits(&w)
        };
        for kind in [IntegratorKind::SymplecticEuler, IntegratorKind::Rk4] {
            let one = run(1, true, kind);
            assert_eq!(one, run(2, true, kind), "{dim}-D {kind:?}: 1 vs 2 threads");
            assert_eq!(one, run(2, false, kind), "{dim}-D {kind:?}: fused vs not");
        }
    }
}

#[test]
fn without_amplitude_turbulence_is_drag() {
    // u = 0: f = k (0 − v) = −k v, the same bits as Drag
    let a = cloud(300, 3, Turbulence::new(0.0, 1.0, 1.0, 0.7, 3.0).unwrap());
    let mut b = cloud(300, 3, Turbulence::new(0.0, 1.0, 1.0, 0.0, 3.0).unwrap());
    b.add_force(Box::new(Drag::new(0.7).unwrap())).unwrap();
    let (mut a, mut b) = (a, b);
    a.step(1e-3, IntegratorKind::Rk4, 100).unwrap();
    b.step(1e-3, IntegratorKind::Rk4, 100).unwrap();
    assert_eq!(bits(&a), bits(&b));
}

#[test]
fn a_light_particle_follows_the_flow() {
    // k/m = 10⁴ /s: the velocity relaxes to u(x, t) within ~0.1 ms and
    // then lags it by about (m/k) du/dt (du/dt ~ 50 m/s² here), small
    // against the amplitude
    for dim in [2, 3] {
        let t = Turbulence::new(2.0, 1.0, 1.0, 1.0, 5.0).unwrap();
        let probe = t.clone();
        let mut ps = ParticleSystem::new(dim).unwrap();
        ps.add_particles(&[0.3, -1.2, 2.5][..dim], None, Masses::Uniform(1e-4))
            .unwrap();
        let mut w = World::new(ps);
        w.add_force(Box::new(t)).unwrap();
        for _ in 0..5 {
            w.step(2e-5, IntegratorKind::Rk4, 2000).unwrap();
            let p = w.particles();
            let mut u = [0.0; 3];
            probe.velocity(p.positions(), p.time(), &mut u);
            let speed = u[..dim].iter().map(|u| u * u).sum::<f64>().sqrt();
            for (&v, &u) in p.velocities().iter().zip(&u) {
                assert!(
                    (v - u).abs() < 0.01 * 2.0,
                    "{dim}-D: v {v} vs u {u} (|u| {speed})"
                );
            }
        }
    }
}

#[test]
fn turbulence_runs_in_f32_with_the_same_field() {
    let t64 = Turbulence::<f64>::new(1.0, 0.5, 1.0, 0.2, 1.0).unwrap();
    let t32: Turbulence<f32> = t64.cast().unwrap();
    let mut ps = ParticleSystem::<f32>::new(3).unwrap();
    ps.add_particles(&[0.1, 0.2, 0.3], None, Masses::Uniform(1.0))
        .unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(t32)).unwrap();
    w.step(1e-3, IntegratorKind::SymplecticEuler, 1).unwrap();
    // one step from rest: v = dt k u(x, 0) / m
    let mut u = [0.0; 3];
    t64.velocity(&[0.1f32 as f64, 0.2f32 as f64, 0.3f32 as f64], 0.0, &mut u);
    for (&v, &u) in w.particles().velocities().iter().zip(&u) {
        let v = v as f64;
        assert!(
            (v - 1e-3 * 0.2 * u).abs() < 1e-7 * (1.0 + u.abs()),
            "{v} vs {u}"
        );
    }
}

#[test]
fn turbulence_is_a_declared_kind() {
    let kind = kinds::force_kind("turbulence").expect("registered");
    assert_eq!(kind.spec.name, "Turbulence");
    let p = kinds::Params::new(
        kind.spec,
        vec![
            ("amplitude".into(), kinds::Value::Number(2.0)),
            ("seed".into(), kinds::Value::Number(4.0)),
        ],
    )
    .unwrap();
    assert!((kind.f64)(&p, 3).is_ok());
    assert!((kind.f32)(&p, 2).is_ok());
    let bad =
        kinds::Params::new(kind.spec, vec![("seed".into(), kinds::Value::Number(0.5))]).unwrap();
    let e = (kind.f64)(&bad, 3).err().expect("refused").to_string();
    assert!(e.contains("Turbulence seed"), "{e}");
    assert!(
        kinds::Params::new(
            kind.spec,
            vec![("length_scale".into(), kinds::Value::Number(0.0))]
        )
        .is_err()
    );
}
