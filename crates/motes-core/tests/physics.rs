//! The engine against closed forms and conservation laws.

use motes_core::prelude::*;

const G: f64 = 9.81;

fn world(dim: usize, x: &[f64], v: &[f64], m: f64) -> World<f64> {
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(x, Some(v), Masses::Uniform(m)).unwrap();
    World::new(ps)
}

fn ground(restitution: f64, friction: f64) -> Box<PlaneCollider<f64>> {
    Box::new(PlaneCollider::new(&[0.0, 0.0, 0.0], &[0.0, 1.0, 0.0], restitution, friction).unwrap())
}

fn gravity() -> Box<Gravity<f64>> {
    Box::new(Gravity::new(&[0.0, -G, 0.0]).unwrap())
}

#[test]
fn projectile_with_linear_drag_follows_the_closed_form() {
    // m x'' = m g − k x'  ⇒  v(t) = v∞ + (v0 − v∞) e^{−t/τ}, τ = m/k, v∞ = g τ
    let (m, k) = (2.0, 0.5);
    let tau = m / k;
    let v0 = [3.0, 4.0, -1.0];
    let mut w = world(3, &[0.0; 3], &v0, m);
    w.add_force(gravity()).unwrap();
    w.add_force(Box::new(Drag::new(k).unwrap())).unwrap();
    let t = 2.0;
    w.step(1e-3, IntegratorKind::Rk4, 2000).unwrap();
    let g = [0.0, -G, 0.0];
    for c in 0..3 {
        let vinf = g[c] * tau;
        let e = (-t / tau).exp();
        let x = vinf * t + (v0[c] - vinf) * tau * (1.0 - e);
        let v = vinf + (v0[c] - vinf) * e;
        assert!((w.particles().positions()[c] - x).abs() < 1e-10, "x[{c}]");
        assert!((w.particles().velocities()[c] - v).abs() < 1e-10, "v[{c}]");
    }
    assert!((w.particles().time() - t).abs() < 1e-12);
}

#[test]
fn spring_oscillator_has_frequency_sqrt_k_over_m() {
    // anchor pinned at the origin, bob at rest length + 0.1 along x
    let (k, m, r): (f64, f64, f64) = (40.0, 0.25, 1.0);
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&[0.0, 0.0, 0.0, r, 0.0, 0.0], None, Masses::Uniform(m))
        .unwrap();
    ps.pin(&[0]).unwrap();
    let mut w = World::new(ps);
    let springs = DampedSprings::new(&[[0, 1]], &[k], &[0.0], None).unwrap();
    w.add_force(Box::new(springs)).unwrap();
    let mut x = w.particles().positions().to_vec();
    x[3] = r + 0.1;
    w.particles_mut().set_positions(&x).unwrap();
    let omega = (k / m).sqrt();
    w.step(1e-4, IntegratorKind::Rk4, 10_000).unwrap();
    let expected = r + 0.1 * (omega * 1.0).cos();
    assert!((w.particles().positions()[3] - expected).abs() < 1e-9);
    assert_eq!(
        &w.particles().positions()[..3],
        &[0.0, 0.0, 0.0],
        "pinned anchor never moves"
    );
}

#[test]
fn springs_conserve_momentum_and_damping_dissipates_energy() {
    // a free triangle of springs, kicked: no external force
    let x = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.3, 0.9, 0.1, 0.5, 0.4, 0.8];
    let v = [1.0, 0.0, 0.0, 0.0, -2.0, 0.5, 0.0, 0.0, 3.0, -1.0, 1.0, 1.0];
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&x, Some(&v), Masses::PerParticle(&[1.0, 2.0, 0.5, 1.5]))
        .unwrap();
    let mut w = World::new(ps);
    let pairs = [[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3]];
    w.add_force(Box::new(
        DampedSprings::new(&pairs, &[50.0], &[0.2], Some(&[0.8])).unwrap(),
    ))
    .unwrap();
    let p0: Vec<f64> = w.momentum();
    let mut e_prev = w.kinetic_energy() + w.potential_energy().unwrap();
    for _ in 0..200 {
        w.step(1e-3, IntegratorKind::Rk4, 10).unwrap();
        let e = w.kinetic_energy() + w.potential_energy().unwrap();
        assert!(e <= e_prev + 1e-9, "damped springs never gain energy");
        e_prev = e;
    }
    let p1 = w.momentum();
    for c in 0..3 {
        assert!(
            (p1[c] - p0[c]).abs() < 1e-12,
            "momentum[{c}]: {} vs {}",
            p1[c],
            p0[c]
        );
    }
}

/// Drops a ball from `h` and returns the apex heights of the first bounces.
fn apexes(restitution: f64, h: f64, dt: f64, kind: IntegratorKind) -> Vec<f64> {
    let mut w = world(3, &[0.0, h, 0.0], &[0.0; 3], 1.0);
    w.add_force(gravity()).unwrap();
    w.add_collider(ground(restitution, 0.0)).unwrap();
    let mut apexes = Vec::new();
    let mut prev_vy = 0.0;
    let mut steps = 0;
    while apexes.len() < 3 && steps < 2_000_000 {
        w.step(dt, kind, 1).unwrap();
        let vy = w.particles().velocities()[1];
        if prev_vy > 0.0 && vy <= 0.0 {
            apexes.push(w.particles().positions()[1]);
        }
        prev_vy = vy;
        steps += 1;
    }
    apexes
}

#[test]
fn bounce_heights_scale_with_restitution_squared() {
    // a bounce at speed u leaves at k_r u: apex k_r² of the drop height
    for kind in [
        IntegratorKind::SymplecticEuler,
        IntegratorKind::Rk4,
        IntegratorKind::Verlet,
    ] {
        for kr in [0.3, 0.5, 0.9] {
            let a = apexes(kr, 1.0, 1e-5, kind);
            assert_eq!(a.len(), 3);
            for (i, &apex) in a.iter().enumerate() {
                let expected = kr.powi(2 * (i as i32 + 1));
                assert!(
                    (apex - expected).abs() < 1e-3,
                    "{kind} k_r={kr} bounce {i}: {apex} vs {expected}"
                );
            }
        }
    }
}

#[test]
fn rk45_bounces_too() {
    let mut w = world(3, &[0.0, 1.0, 0.0], &[0.0; 3], 1.0);
    w.add_force(gravity()).unwrap();
    w.add_collider(ground(0.5, 0.0)).unwrap();
    w.set_tolerances(1e-9, 1e-12).unwrap();
    let mut top: f64 = 0.0;
    let mut bounced = false;
    for _ in 0..1000 {
        w.step(1e-3, IntegratorKind::Rk45, 1).unwrap();
        let (y, vy) = (w.particles().positions()[1], w.particles().velocities()[1]);
        assert!(y >= -1e-9);
        if vy > 0.0 {
            bounced = true;
        }
        if bounced {
            top = top.max(y);
        }
    }
    // the impact is detected only at the end of an adaptive step: a looser
    // bound than for fixed small steps
    assert!(bounced);
    assert!((top - 0.25).abs() < 0.02, "apex {top}");
}

#[test]
fn resting_contact_neither_jitters_nor_sinks() {
    use IntegratorKind::*;
    let cases = [
        (SymplecticEuler, 0.5),
        (Euler, 0.5),
        (Rk4, 0.5),
        (Verlet, 0.5),
        (Midpoint, 0.5),
        (SymplecticEuler, 0.9),
        (Rk4, 0.9),
        (Rk45, 0.5),
    ];
    for (kind, kr) in cases {
        let mut w = world(3, &[0.0, 0.5, 0.0], &[0.0; 3], 1.0);
        w.add_force(gravity()).unwrap();
        w.add_collider(ground(kr, 0.0)).unwrap();
        w.step(1e-3, kind, 20_000).unwrap(); // settles
        for _ in 0..2000 {
            w.step(1e-3, kind, 1).unwrap();
            let y = w.particles().positions()[1];
            let vy = w.particles().velocities()[1];
            assert!(y.abs() < 1e-12, "{kind}: resting particle at y = {y}");
            assert!(vy.abs() < 1e-12, "{kind}: resting particle moving at {vy}");
        }
    }
}

#[test]
fn friction_stops_a_slider_at_the_coulomb_distance_without_reversing() {
    // sliding on the ground at u with friction μ: decelerates at μ g,
    // stops after u² / (2 μ g)
    let (u, mu) = (2.0, 0.4);
    let mut w = world(3, &[0.0, 0.0, 0.0], &[u, 0.0, 0.0], 1.0);
    w.add_force(gravity()).unwrap();
    w.add_collider(ground(0.0, mu)).unwrap();
    let dt = 1e-4;
    let mut prev = u;
    for _ in 0..20_000 {
        w.step(dt, IntegratorKind::SymplecticEuler, 1).unwrap();
        let vx = w.particles().velocities()[0];
        assert!(vx >= 0.0, "friction reversed the slider: {vx}");
        assert!(vx <= prev, "friction sped the slider up");
        prev = vx;
    }
    assert_eq!(w.particles().velocities()[0], 0.0);
    let stop = u * u / (2.0 * mu * G);
    let x = w.particles().positions()[0];
    assert!(
        (x - stop).abs() < 2e-3,
        "stopped at {x}, closed form {stop}"
    );
}

#[test]
fn no_particle_ends_a_step_behind_a_plane() {
    // a dense spray at a tilted plane, stepped coarsely
    let n = 500;
    let mut x = Vec::new();
    let mut v = Vec::new();
    let mut s: u64 = 12345;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..n {
        x.extend([rnd() - 0.5, rnd() + 0.1, rnd() - 0.5]);
        v.extend([4.0 * rnd() - 2.0, -10.0 * rnd(), 4.0 * rnd() - 2.0]);
    }
    let mut w = world(3, &x, &v, 1.0);
    w.add_force(gravity()).unwrap();
    let normal = [0.2, 1.0, -0.1];
    let plane = PlaneCollider::new(&[0.0, 0.0, 0.0], &normal, 0.7, 0.3).unwrap();
    let probe = plane.clone();
    w.add_collider(Box::new(plane)).unwrap();
    for _ in 0..300 {
        w.step(5e-3, IntegratorKind::SymplecticEuler, 1).unwrap();
        for p in w.particles().positions().chunks_exact(3) {
            assert!(probe.distance(p) >= -probe.epsilon());
        }
    }
}

#[test]
fn fields_push_as_their_formulas_say() {
    // attractor with softened inverse square at distance 2 along x
    let mut w = world(3, &[2.0, 0.0, 0.0, 0.0, 0.0, 3.0], &[0.0; 6], 1.0);
    w.add_force(Box::new(Attractor::new(&[0.0; 3], 5.0, 2.0, 1.0).unwrap()))
        .unwrap();
    // vortex about y through the origin, constant magnitude
    w.add_force(Box::new(
        Vortex::new(&[0.0; 3], Some(&[0.0, 2.0, 0.0]), 1.5, 0.0, 0.0).unwrap(),
    ))
    .unwrap();
    let f = w.compute_forces().unwrap();
    // |f| = 5 d / (d² + 1)^(3/2), toward the centre; vortex 1.5 about ŷ
    // particle 0 at (2,0,0): attraction −(10/5^1.5) x̂; vortex ŷ × x̂ = −ẑ
    let want0 = [-10.0 / 5f64.powf(1.5), 0.0, -1.5];
    // particle 1 at (0,0,3): attraction −(15/10^1.5) ẑ; vortex ŷ × ẑ = +x̂
    let want1 = [1.5, 0.0, -15.0 / 10f64.powf(1.5)];
    for c in 0..3 {
        assert!((f[c] - want0[c]).abs() < 1e-14, "f0[{c}] = {}", f[c]);
        assert!(
            (f[3 + c] - want1[c]).abs() < 1e-14,
            "f1[{c}] = {}",
            f[3 + c]
        );
    }
}

#[test]
fn the_attractor_potential_is_minus_the_integral_of_its_force() {
    // −∂U/∂x by central differences against the force, for several falloffs
    // (p = 1 is the logarithm); the vortex declares no potential
    let x0 = [0.7, -0.4, 1.1, -1.3, 0.2, 0.5];
    for p in [0.0, 0.5, 1.0, 2.0, 3.0] {
        let mut w = world(3, &x0, &[0.0; 6], 1.0);
        w.add_force(Box::new(
            Attractor::new(&[0.1, 0.2, -0.3], 0.8, p, 0.25).unwrap(),
        ))
        .unwrap();
        assert!(w.forces_without_potential().is_empty());
        let f = w.compute_forces().unwrap().to_vec();
        let h = 1e-6;
        for k in 0..6 {
            let mut up = x0;
            up[k] += h;
            w.particles_mut().set_positions(&up).unwrap();
            let e_up = w.potential_energy().unwrap();
            let mut down = x0;
            down[k] -= h;
            w.particles_mut().set_positions(&down).unwrap();
            let e_down = w.potential_energy().unwrap();
            let grad = -(e_up - e_down) / (2.0 * h);
            assert!(
                (grad - f[k]).abs() < 1e-7,
                "p = {p}, component {k}: {grad} vs {}",
                f[k]
            );
        }
    }
    let mut w = world(3, &x0, &[0.0; 6], 1.0);
    w.add_force(Box::new(
        Vortex::new(&[0.0; 3], None, 1.0, 1.0, 0.1).unwrap(),
    ))
    .unwrap();
    w.add_force(gravity()).unwrap();
    assert_eq!(
        w.forces_without_potential(),
        vec![(0, "Vortex".to_string())]
    );
}

#[test]
fn the_indexed_setters_change_those_rows_or_nothing() {
    let mut ps = ParticleSystem::<f64>::new(2).unwrap();
    ps.add_particles(&[0.0; 8], None, Masses::Uniform(1.0))
        .unwrap();
    ps.pin(&[1]).unwrap();
    ps.set_positions_at(&[2, 0, 2], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        .unwrap();
    assert_eq!(ps.positions(), &[3.0, 4.0, 0.0, 0.0, 5.0, 6.0, 0.0, 0.0]);
    ps.set_velocities_at(&[1, 3], &[1.0, 1.0, 2.0, 2.0])
        .unwrap();
    assert_eq!(ps.velocities(), &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 2.0]);
    ps.set_masses_at(&[3], &[4.0]).unwrap();
    assert_eq!(ps.masses(), &[1.0, 1.0, 1.0, 4.0]);
    let before = ps.positions().to_vec();
    assert!(ps.set_positions_at(&[0, 4], &[0.0; 4]).is_err());
    assert!(ps.set_positions_at(&[0], &[f64::NAN, 0.0]).is_err());
    assert!(ps.set_positions_at(&[0], &[0.0; 3]).is_err());
    assert!(ps.set_masses_at(&[0, 1], &[1.0, 0.0]).is_err());
    assert_eq!(ps.positions(), &before[..]);
    assert_eq!(ps.masses(), &[1.0, 1.0, 1.0, 4.0]);
}

#[test]
fn flow_particles_trace_their_integral_curves() {
    // rotation about the origin at ω: circles, x(t) = R(ωt) x0
    let omega: f64 = 1.3;
    let field = RotationFlow::new(&[0.0, 0.0], &[omega]).unwrap();
    let mut fs = FlowSystem::new(2, &[1.0, 0.0, 0.0, 2.0], Box::new(field)).unwrap();
    fs.step(1e-3, IntegratorKind::Rk4, 5000).unwrap();
    let th = omega * 5.0;
    let want = [th.cos(), th.sin(), -2.0 * th.sin(), 2.0 * th.cos()];
    for (a, b) in fs.positions().iter().zip(want) {
        assert!((a - b).abs() < 1e-10);
    }
    assert!(fs.step(1e-3, IntegratorKind::SymplecticEuler, 1).is_err());
}

#[test]
fn the_same_run_twice_is_bitwise_identical() {
    let run = || {
        let mut ps = ParticleSystem::new(3).unwrap();
        let x: Vec<f64> = (0..300)
            .map(|i| ((i * 7919) % 1000) as f64 / 1000.0 + 0.1)
            .collect();
        let v: Vec<f64> = (0..300)
            .map(|i| ((i * 104729) % 997) as f64 / 997.0 - 0.5)
            .collect();
        ps.add_particles(&x, Some(&v), Masses::Uniform(0.1))
            .unwrap();
        let mut w = World::new(ps);
        w.add_force(gravity()).unwrap();
        w.add_force(Box::new(Drag::new(0.05).unwrap())).unwrap();
        let pairs: Vec<[i64; 2]> = (0..99).map(|i| [i, i + 1]).collect();
        w.add_force(Box::new(
            DampedSprings::new(&pairs, &[30.0], &[0.1], None).unwrap(),
        ))
        .unwrap();
        w.add_collider(ground(0.5, 0.2)).unwrap();
        w.step(1e-3, IntegratorKind::SymplecticEuler, 500).unwrap();
        w.step(1e-3, IntegratorKind::Rk45, 100).unwrap();
        let bits: Vec<u64> = w
            .particles()
            .positions()
            .iter()
            .chain(w.particles().velocities())
            .map(|x| x.to_bits())
            .collect();
        bits
    };
    assert_eq!(run(), run());
}

#[test]
fn a_blowing_up_step_is_reported_with_the_particle() {
    // a very stiff spring with a huge step diverges under explicit Euler
    let mut ps = ParticleSystem::new(2).unwrap();
    ps.add_particles(&[0.0, 0.0, 1.1, 0.0], None, Masses::Uniform(1e-3))
        .unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(
        DampedSprings::new(&[[0, 1]], &[1e9], &[0.0], Some(&[1.0])).unwrap(),
    ))
    .unwrap();
    let err = w.step(0.1, IntegratorKind::Euler, 10_000).unwrap_err();
    assert!(matches!(err, MotesError::NonFiniteState { .. }), "{err}");
    assert!(err.to_string().contains("particle"));
}

#[test]
fn bad_input_is_refused_with_the_place_named() {
    assert!(matches!(
        ParticleSystem::<f64>::new(4),
        Err(MotesError::InvalidDimension { dim: 4 })
    ));
    let mut ps = ParticleSystem::<f64>::new(3).unwrap();
    let e = ps
        .add_particles(&[0.0; 4], None, Masses::Uniform(1.0))
        .unwrap_err();
    assert!(e.to_string().contains("positions"), "{e}");
    let e = ps
        .add_particles(&[0.0; 6], None, Masses::PerParticle(&[1.0, -2.0]))
        .unwrap_err();
    assert!(e.to_string().contains("masses[1]"), "{e}");
    let e = ps
        .add_particles(&[0.0, f64::NAN, 0.0], None, Masses::Uniform(1.0))
        .unwrap_err();
    assert!(e.to_string().contains("positions[0]"), "{e}");
    assert_eq!(ps.len(), 0, "nothing added on error");
    ps.add_particles(&[0.0; 6], None, Masses::Uniform(1.0))
        .unwrap();
    let mut w = World::new(ps);
    let e = w
        .add_force(Box::new(
            DampedSprings::new(&[[0, 1], [1, 2]], &[1.0], &[0.0], None).unwrap(),
        ))
        .unwrap_err();
    assert!(e.to_string().contains("spring 1"), "{e}");
    assert!(PlaneCollider::new(&[0.0; 3], &[0.0; 3], 0.5, 0.0).is_err());
    assert!(PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], 1.5, 0.0).is_err());
    assert!(PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], 0.5, -1.0).is_err());
    let e = w
        .add_collider(Box::new(
            PlaneCollider::new(&[0.0; 2], &[0.0, 1.0], 0.5, 0.0).unwrap(),
        ))
        .unwrap_err();
    assert!(e.to_string().contains("3-D"), "{e}");
    assert!(w.step(0.0, IntegratorKind::Rk4, 1).is_err());
    assert!(w.step(-1.0, IntegratorKind::Rk4, 1).is_err());
    assert!(Drag::new(-0.1).is_err());
    assert!(Gravity::new(&[0.0, f64::INFINITY]).is_err());
}

#[test]
fn mouse_spring_is_a_harmonic_oscillator_about_its_point_and_can_move() {
    // m x'' = −k (x − p): x(t) = p + (x0 − p) cos ωt, ω = √(k/m)
    let (m, k) = (0.5_f64, 8.0_f64);
    let omega = (k / m).sqrt();
    let mut w = world(2, &[1.0, 0.0, 5.0, 5.0], &[0.0; 4], m);
    let spring = MouseSpring::new(0, &[0.0, 2.0], k, 0.0).unwrap();
    let index = w.add_force(Box::new(spring)).unwrap();
    w.step(1e-4, IntegratorKind::Rk4, 10_000).unwrap();
    let c = (omega * 1.0).cos();
    let x = w.particles().positions();
    assert!((x[0] - c).abs() < 1e-9 && (x[1] - (2.0 - 2.0 * c)).abs() < 1e-9);
    assert_eq!(&x[2..], &[5.0, 5.0], "the other particle feels nothing");

    // drag the point: replace the force; then release it
    let moved = MouseSpring::new(0, &[10.0, 0.0], k, 1.0).unwrap();
    w.set_force(index, Box::new(moved)).unwrap();
    w.step(1e-3, IntegratorKind::Rk4, 20_000).unwrap();
    let x = w.particles().positions();
    assert!(
        (x[0] - 10.0).abs() < 1e-3 && x[1].abs() < 1e-3,
        "damped onto the point"
    );
    w.remove_force(index).unwrap();
    assert!(w.forces().is_empty());
    assert!(
        w.remove_force(0).is_err() && w.set_force(3, Box::new(Drag::new(0.1).unwrap())).is_err()
    );
    let bad = MouseSpring::new(7, &[0.0, 0.0], k, 0.0).unwrap();
    assert!(w.add_force(Box::new(bad)).is_err(), "no particle 7");
}

/// A cloth large enough for the run kernel (springs sorted into runs,
/// blocked structure-of-arrays), jittered and moving, with springs listed
/// particle by particle: its forces agree with Witkin's formula summed
/// directly, for uniform and for per-spring stiffness and damping.
#[test]
fn run_kernel_forces_match_a_direct_sum() {
    let g = 80usize;
    let h = 0.01;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut x = Vec::new();
    let mut v = Vec::new();
    for i in 0..g {
        for j in 0..g {
            x.extend([
                i as f64 * h + 1e-3 * rnd(),
                1e-3 * rnd(),
                j as f64 * h + 1e-3 * rnd(),
            ]);
            v.extend([rnd(), rnd(), rnd()]);
        }
    }
    let id = |i: usize, j: usize| (i * g + j) as i64;
    let mut pairs = Vec::new();
    for i in 0..g {
        for j in 0..g {
            if i + 1 < g {
                pairs.push([id(i, j), id(i + 1, j)]);
            }
            if j + 1 < g {
                pairs.push([id(i, j), id(i, j + 1)]);
            }
            if i + 1 < g && j + 1 < g {
                pairs.push([id(i, j), id(i + 1, j + 1)]);
                pairs.push([id(i + 1, j), id(i, j + 1)]);
            }
            if i + 2 < g {
                pairs.push([id(i + 2, j), id(i, j)]); // second end first: a negative offset
            }
        }
    }
    let m = pairs.len();
    let rest: Vec<f64> = (0..m).map(|s| 0.01 + 1e-4 * (s % 7) as f64).collect();
    let per: Vec<f64> = (0..m).map(|s| 100.0 + (s % 13) as f64).collect();
    let damp: Vec<f64> = (0..m).map(|s| 0.01 * (s % 5) as f64).collect();
    for (ks, kd) in [(vec![200.0], vec![0.05]), (per, damp)] {
        let mut ps = ParticleSystem::new(3).unwrap();
        ps.add_particles(&x, Some(&v), Masses::Uniform(1e-3))
            .unwrap();
        let mut w = World::new(ps);
        w.add_force(Box::new(
            DampedSprings::new(&pairs, &ks, &kd, Some(&rest)).unwrap(),
        ))
        .unwrap();
        let f = w.compute_forces().unwrap().to_vec();
        let mut expect = vec![0.0; x.len()];
        for (s, &[a, b]) in pairs.iter().enumerate() {
            let (a, b) = (a as usize, b as usize);
            let dx: Vec<f64> = (0..3).map(|c| x[3 * a + c] - x[3 * b + c]).collect();
            let dv: Vec<f64> = (0..3).map(|c| v[3 * a + c] - v[3 * b + c]).collect();
            let len = dx.iter().map(|d| d * d).sum::<f64>().sqrt();
            let k_s = ks[s % ks.len()];
            let k_d = kd[s % kd.len()];
            let along = dx.iter().zip(&dv).map(|(p, q)| p * q).sum::<f64>() / len;
            let scale = (k_s * (len - rest[s]) + k_d * along) / len;
            for c in 0..3 {
                expect[3 * a + c] -= scale * dx[c];
                expect[3 * b + c] += scale * dx[c];
            }
        }
        let big = expect.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        let worst = f
            .iter()
            .zip(&expect)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(worst <= 1e-12 * big, "worst {worst:e} of {big:e}");
    }
}
