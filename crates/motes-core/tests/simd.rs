//! Bitwise the same results at every SIMD level this CPU has: each kernel
//! is compiled once per level ([`motes_core::simd`]) and the copies must
//! agree to the last bit with the baseline copy. One test, so that no
//! other test of this process changes the level while it runs. Only an
//! optimised build vectorises (`cargo test --release -p motes-core --test
//! simd`); `tests/test_simd.py` checks the release extension's levels on
//! the bench scenes and the example bakes.

use motes_core::prelude::*;
use motes_core::{
    BoxCollider, Detection, NBodyGravity, NBodyMethod, OrientedBox, Response, SimdLevel, Sphere,
    SphereCollider, Turbulence, set_simd_level, supported_levels,
};

/// A counter-based uniform in [0, 1): the same numbers on every machine.
fn uniform(i: u64) -> f64 {
    let mut z = i.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

fn particles<T: Real>(n: usize, dim: usize, seed: u64) -> ParticleSystem<T> {
    let x: Vec<T> = (0..n * dim)
        .map(|i| T::lit(uniform(seed << 40 | i as u64)))
        .collect();
    let v: Vec<T> = (0..n * dim)
        .map(|i| T::lit(0.4 * uniform(seed << 40 | 1 << 39 | i as u64) - 0.2))
        .collect();
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(&x, Some(&v), Masses::Uniform(T::lit(0.01)))
        .unwrap();
    ps
}

/// The fused route: local forces (gravity, drag, fields, turbulence) and
/// shape colliders (continuous sphere and box, plane), `dim` 2 or 3.
fn fused<T: Real>(dim: usize) -> Vec<T> {
    let mut w = World::new(particles::<T>(3000, dim, 1));
    let mut g = vec![T::zero(); dim];
    g[1] = T::lit(-9.81);
    let c = vec![T::lit(0.5); dim];
    w.add_force(Box::new(Gravity::new(&g).unwrap())).unwrap();
    w.add_force(Box::new(Drag::new(T::lit(0.05)).unwrap()))
        .unwrap();
    w.add_force(Box::new(
        Attractor::new(&c, T::lit(0.3), T::lit(2.0), T::lit(0.05)).unwrap(),
    ))
    .unwrap();
    w.add_force(Box::new(
        Turbulence::new(T::lit(1.0), T::lit(0.3), T::lit(0.5), T::lit(0.02), 7.0).unwrap(),
    ))
    .unwrap();
    let response = || Response::new("test", T::lit(0.5), T::lit(0.2)).unwrap();
    let mut up = vec![T::zero(); dim];
    up[1] = T::one();
    w.add_collider(Box::new(
        PlaneCollider::new(&vec![T::zero(); dim], &up, T::lit(0.5), T::lit(0.1)).unwrap(),
    ))
    .unwrap();
    let mut sc = vec![T::lit(0.3); dim];
    sc[1] = T::lit(0.2);
    let s = Sphere::new(&sc, T::lit(0.15), false).unwrap();
    w.add_collider(Box::new(
        SphereCollider::with_response(s, response()).with_detection(Detection::Continuous),
    ))
    .unwrap();
    if dim == 3 {
        let b = OrientedBox::new(
            &[T::lit(0.7), T::lit(0.1), T::lit(0.6)],
            &[T::lit(0.2), T::lit(0.1), T::lit(0.15)],
            None,
        )
        .unwrap();
        w.add_collider(Box::new(
            BoxCollider::with_response(b, response()).with_detection(Detection::Continuous),
        ))
        .unwrap();
    }
    w.step(T::lit(1e-3), IntegratorKind::SymplecticEuler, 300)
        .unwrap();
    state(&w)
}

/// The step-at-a-time route: springs (a chain) and n-body gravity, both
/// methods.
fn plain<T: Real>(method: NBodyMethod<T>) -> Vec<T> {
    let n = 600;
    let mut w = World::new(particles::<T>(n, 3, 2));
    let pairs: Vec<[i64; 2]> = (0..n as i64 - 1).map(|i| [i, i + 1]).collect();
    w.add_force(Box::new(
        DampedSprings::new(&pairs, &[T::lit(50.0)], &[T::lit(0.1)], None).unwrap(),
    ))
    .unwrap();
    w.add_force(Box::new(
        NBodyGravity::new(T::lit(1e-3), T::lit(1e-2), method).unwrap(),
    ))
    .unwrap();
    w.step(T::lit(1e-3), IntegratorKind::SymplecticEuler, 20)
        .unwrap();
    state(&w)
}

fn state<T: Real>(w: &World<T>) -> Vec<T> {
    let p = w.particles();
    p.positions()
        .iter()
        .chain(p.velocities())
        .copied()
        .collect()
}

fn bits<T: Real>(v: &[T]) -> Vec<u64> {
    v.iter().map(|x| x.to_f64_lossy().to_bits()).collect()
}

fn all_runs() -> Vec<(String, Vec<u64>)> {
    let mut out = Vec::new();
    for dim in [2, 3] {
        out.push((format!("fused f64 {dim}-D"), bits(&fused::<f64>(dim))));
        out.push((format!("fused f32 {dim}-D"), bits(&fused::<f32>(dim))));
    }
    out.push((
        "plain f64 all pairs".into(),
        bits(&plain::<f64>(NBodyMethod::AllPairs)),
    ));
    out.push((
        "plain f32 all pairs".into(),
        bits(&plain::<f32>(NBodyMethod::AllPairs)),
    ));
    out.push((
        "plain f64 Barnes-Hut".into(),
        bits(&plain::<f64>(NBodyMethod::BarnesHut { theta: 0.5 })),
    ));
    out.push((
        "plain f32 Barnes-Hut".into(),
        bits(&plain(NBodyMethod::BarnesHut { theta: 0.5f32 })),
    ));
    out
}

#[test]
fn every_simd_level_gives_the_bits_of_the_baseline() {
    let levels = supported_levels();
    assert_eq!(levels[0], SimdLevel::Baseline);
    set_simd_level(SimdLevel::Baseline).unwrap();
    assert_eq!(motes_core::simd_level(), SimdLevel::Baseline);
    let reference = all_runs();
    for (name, b) in &reference {
        // every value finite: the runs did not blow up
        assert!(b.iter().all(|&x| f64::from_bits(x).is_finite()), "{name}");
    }
    for &level in &levels[1..] {
        set_simd_level(level).unwrap();
        assert_eq!(motes_core::simd_level(), level);
        for ((name, want), (_, got)) in reference.iter().zip(all_runs()) {
            let first = want.iter().zip(&got).position(|(a, b)| a != b);
            assert_eq!(
                first, None,
                "{level}: {name} differs first at value {first:?}"
            );
        }
    }
}
