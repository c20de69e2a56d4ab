//! Wind against the closed form of a particle dragged by moving air.

use motes_core::prelude::*;
use motes_core::{Wind, kinds};

/// `m v' = k (w₀ (1 + a sin ωt) − v)`, `v(0) = 0`: with `τ = m/k`,
/// `v = w₀ + C sin ωt + D cos ωt + E e^{−t/τ}`, `C = a w₀/(1 + ω²τ²)`,
/// `D = −ωτ C`, `E = −w₀ − D`.
fn closed_form(w0: f64, a: f64, omega: f64, tau: f64, t: f64) -> f64 {
    let c = a * w0 / (1.0 + omega * omega * tau * tau);
    let d = -omega * tau * c;
    let e = -w0 - d;
    w0 + c * (omega * t).sin() + d * (omega * t).cos() + e * (-t / tau).exp()
}

fn run(gust: f64, period: f64, kind: IntegratorKind) -> Vec<f64> {
    let (m, k) = (2.0, 0.5);
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&[0.0; 3], None, Masses::Uniform(m))
        .unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(
        Wind::new(&[3.0, 0.0, -1.0], k, gust, period).unwrap(),
    ))
    .unwrap();
    w.step(1e-3, kind, 2000).unwrap();
    w.particles().velocities().to_vec()
}

#[test]
fn a_particle_in_steady_wind_reaches_the_wind_speed_exponentially() {
    let v = run(0.0, 1.0, IntegratorKind::Rk4);
    for (c, w0) in [3.0, 0.0, -1.0].into_iter().enumerate() {
        let expected = closed_form(w0, 0.0, 0.0, 4.0, 2.0);
        assert!(
            (v[c] - expected).abs() < 1e-12,
            "{c}: {} vs {expected}",
            v[c]
        );
    }
}

#[test]
fn a_gusting_wind_drives_the_particle_as_the_closed_form_says() {
    let period = 0.7;
    let omega = std::f64::consts::TAU / period;
    let v = run(0.4, period, IntegratorKind::Rk4);
    for (c, w0) in [3.0, 0.0, -1.0].into_iter().enumerate() {
        let expected = closed_form(w0, 0.4, omega, 4.0, 2.0);
        assert!(
            (v[c] - expected).abs() < 1e-10,
            "{c}: {} vs {expected}",
            v[c]
        );
    }
    // the fused route (symplectic Euler, local forces only) agrees with
    // the plain one bit for bit
    let mut a = World::new(ParticleSystem::new(2).unwrap());
    let mut b = World::new(ParticleSystem::new(2).unwrap());
    for w in [&mut a, &mut b] {
        w.particles_mut()
            .add_particles(
                &[0.0, 0.0, 1.0, 1.0],
                Some(&[0.5, 0.0, 0.0, -0.5]),
                Masses::Uniform(1.0),
            )
            .unwrap();
        w.add_force(Box::new(Wind::new(&[1.0, 2.0], 0.3, 0.5, 0.25).unwrap()))
            .unwrap();
    }
    b.set_fused(false);
    a.step(1e-3, IntegratorKind::SymplecticEuler, 500).unwrap();
    b.step(1e-3, IntegratorKind::SymplecticEuler, 500).unwrap();
    assert_eq!(a.particles().positions(), b.particles().positions());
}

#[test]
fn wind_is_a_declared_kind_with_its_checks() {
    assert!(kinds::force_kind("wind").is_some());
    assert!(Wind::new(&[1.0, 0.0, 0.0], 0.1, 0.0, 0.0).is_err());
    assert!(Wind::new(&[1.0, 0.0, 0.0], -0.1, 0.0, 1.0).is_err());
    let mut w = World::new(ParticleSystem::<f64>::new(2).unwrap());
    assert!(
        w.add_force(Box::new(
            Wind::new(&[1.0, 0.0, 0.0], 0.1, 0.0, 1.0).unwrap()
        ))
        .is_err()
    );
}
