//! A core shaped for change: particles added and removed while forces name
//! them by id, checkpoints, the stage plan, new collider shapes.
//!
//! Each test compares against a second, independent run (a system built
//! without the change) or a closed form.

#![allow(clippy::needless_range_loop)] // vector formulas read by component

use motes_core::prelude::*;
use motes_core::{ParticleId, Plan, RADIUS, Route, Shape, ShapeCollider, Stage};

const G: f64 = 9.81;

fn gravity() -> Box<Gravity<f64>> {
    Box::new(Gravity::new(&[0.0, -G, 0.0]).unwrap())
}

fn springs(pairs: &[[i64; 2]]) -> Box<DampedSprings<f64>> {
    Box::new(DampedSprings::new(pairs, &[50.0], &[0.3], None).unwrap())
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Three particles in a row along x, 0.5 m apart, the first pinned.
fn chain_positions() -> Vec<f64> {
    vec![0.0, 1.0, 0.0, 0.5, 1.0, 0.0, 1.0, 1.0, 0.0]
}

#[test]
fn particles_added_after_springs_leave_the_springs_working() {
    // reference: the chain alone
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&chain_positions(), None, Masses::Uniform(0.1))
        .unwrap();
    ps.pin(&[0]).unwrap();
    let mut alone = World::new(ps.clone());
    alone.add_force(springs(&[[0, 1], [1, 2]])).unwrap();
    alone.add_force(gravity()).unwrap();
    // the same chain, and two free particles added after the springs
    let mut grown = World::new(ps);
    grown.add_force(springs(&[[0, 1], [1, 2]])).unwrap();
    grown.add_force(gravity()).unwrap();
    alone
        .step(1e-3, IntegratorKind::SymplecticEuler, 50)
        .unwrap();
    grown
        .step(1e-3, IntegratorKind::SymplecticEuler, 50)
        .unwrap();
    let added = grown
        .particles_mut()
        .add_particles(&[5.0, 2.0, 0.0, 6.0, 2.0, 0.0], None, Masses::Uniform(1.0))
        .unwrap();
    assert_eq!(added, 3..5);
    for kind in [IntegratorKind::SymplecticEuler, IntegratorKind::Rk4] {
        alone.step(1e-3, kind, 200).unwrap();
        grown.step(1e-3, kind, 200).unwrap();
    }
    // the chain moves bit for bit as without the newcomers
    assert_eq!(
        bits(&grown.particles().positions()[..9]),
        bits(alone.particles().positions())
    );
    // the newcomers fall freely: y = 2 − g t²/2 for t = 0.4 s (RK4 is
    // exact on a parabola; symplectic Euler's 200 steps are off by g t dt/2)
    let y = grown.particles().positions()[3 * 3 + 1];
    let t: f64 = 0.4;
    assert!((y - (2.0 - 0.5 * G * t * t)).abs() < 0.5 * G * 0.2 * 1e-3 + 1e-9);
}

#[test]
fn removed_particles_take_their_springs_with_them_and_the_rest_keep_theirs() {
    // four particles, springs 0-1, 1-2, 2-3; remove particle 1
    let x = [0.0, 1.0, 0.0, 0.5, 1.0, 0.0, 1.0, 1.0, 0.0, 1.5, 1.0, 0.0];
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&x, None, Masses::Uniform(0.1)).unwrap();
    let mut w = World::new(ps);
    w.add_force(springs(&[[0, 1], [1, 2], [2, 3]])).unwrap();
    w.add_force(gravity()).unwrap();
    w.step(1e-3, IntegratorKind::Rk4, 30).unwrap();
    let before = w.particles().positions().to_vec();
    let before_v = w.particles().velocities().to_vec();
    let remap = w.remove_particles(&[1]).unwrap();
    assert_eq!(
        (0..4).map(|i| remap.new_index(i)).collect::<Vec<_>>(),
        [Some(0), None, Some(1), Some(2)]
    );
    assert_eq!(w.forces()[0].particle_pairs(), &[[1, 2]]);
    assert_eq!(
        w.particles().ids(),
        &[ParticleId(0), ParticleId(2), ParticleId(3)]
    );

    // reference: the survivors built afresh with the one spring left, with
    // the rest length it had
    let keep = |a: &[f64], rows: &[usize]| -> Vec<f64> {
        rows.iter()
            .flat_map(|&i| a[3 * i..3 * i + 3].to_vec())
            .collect()
    };
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(
        &keep(&before, &[0, 2, 3]),
        Some(&keep(&before_v, &[0, 2, 3])),
        Masses::Uniform(0.1),
    )
    .unwrap();
    ps.set_time(w.particles().time());
    let mut fresh = World::new(ps);
    fresh
        .add_force(Box::new(
            DampedSprings::new(&[[1, 2]], &[50.0], &[0.3], Some(&[0.5])).unwrap(),
        ))
        .unwrap();
    fresh.add_force(gravity()).unwrap();
    for kind in [IntegratorKind::Rk4, IntegratorKind::SymplecticEuler] {
        w.step(1e-3, kind, 100).unwrap();
        fresh.step(1e-3, kind, 100).unwrap();
    }
    assert_eq!(
        bits(w.particles().positions()),
        bits(fresh.particles().positions())
    );
    // particle 0 lost its only spring: free fall from where it was
    assert_eq!(
        fresh.particles().positions()[0],
        w.particles().positions()[0]
    );

    // removing every particle leaves an empty system that still steps
    w.remove_particles(&[0, 1, 2]).unwrap();
    assert!(w.forces()[0].particle_pairs().is_empty());
    w.step(1e-3, IntegratorKind::Rk4, 3).unwrap();
    assert!(w.remove_particles(&[0]).is_err());
}

#[test]
fn ids_are_kept_across_removal_and_never_reused() {
    let mut ps = ParticleSystem::<f64>::new(2).unwrap();
    ps.add_particles(&[0.0; 8], None, Masses::Uniform(1.0))
        .unwrap();
    let epoch = ps.epoch();
    ps.remove_particles(&[0, 2, 2]).unwrap();
    assert!(ps.epoch() > epoch);
    assert_eq!(ps.ids(), &[ParticleId(1), ParticleId(3)]);
    ps.add_particles(&[1.0; 4], None, Masses::Uniform(1.0))
        .unwrap();
    assert_eq!(
        ps.ids(),
        &[ParticleId(1), ParticleId(3), ParticleId(4), ParticleId(5)]
    );
    assert_eq!(ps.index_of(ParticleId(4)), Some(2));
    assert_eq!(ps.index_of(ParticleId(2)), None);
    // nothing is removed when one index is bad
    assert!(ps.remove_particles(&[0, 9]).is_err());
    assert_eq!(ps.len(), 4);
}

#[test]
fn attributes_follow_their_particles() {
    let mut ps = ParticleSystem::<f64>::new(3).unwrap();
    ps.add_particles(&[0.0; 9], None, Masses::Uniform(1.0))
        .unwrap();
    ps.add_attribute("age", 0.0).unwrap();
    ps.attribute_mut("age")
        .unwrap()
        .copy_from_slice(&[1.0, 2.0, 3.0]);
    ps.remove_particles(&[1]).unwrap();
    ps.add_particles(&[0.0; 3], None, Masses::Uniform(1.0))
        .unwrap();
    assert_eq!(ps.attribute("age").unwrap(), &[1.0, 3.0, 0.0]);
    assert_eq!(ps.attribute_names().collect::<Vec<_>>(), ["age"]);
}

#[test]
fn the_mouse_spring_follows_its_particle_by_id() {
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&[0.0; 9], None, Masses::Uniform(1.0))
        .unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(
        MouseSpring::new(2, &[1.0, 0.0, 0.0], 10.0, 0.0).unwrap(),
    ))
    .unwrap();
    w.remove_particles(&[0]).unwrap();
    // still pulling the particle that was 2, now 1: f = k (p − x)
    assert_eq!(
        w.compute_forces().unwrap(),
        &[0.0, 0.0, 0.0, 10.0, 0.0, 0.0]
    );
    w.remove_particles(&[1]).unwrap();
    assert_eq!(w.compute_forces().unwrap(), &[0.0, 0.0, 0.0]);
}

/// A small cloth: springs, gravity, drag and a plane it falls onto.
fn cloth_world(kind: IntegratorKind) -> World<f64> {
    let n = 6;
    let mut x = Vec::new();
    for i in 0..n {
        for j in 0..n {
            x.extend([i as f64 * 0.1, 0.5, j as f64 * 0.1]);
        }
    }
    let mut pairs = Vec::new();
    for i in 0..n * n {
        if i % n + 1 < n {
            pairs.push([i as i64, i as i64 + 1]);
        }
        if i + n < n * n {
            pairs.push([i as i64, (i + n) as i64]);
        }
    }
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&x, None, Masses::Uniform(0.01)).unwrap();
    ps.pin(&[0]).unwrap();
    let mut w = World::new(ps);
    w.add_force(springs(&pairs)).unwrap();
    w.add_force(gravity()).unwrap();
    w.add_force(Box::new(Drag::new(0.01).unwrap())).unwrap();
    w.add_collider(Box::new(
        PlaneCollider::new(&[0.0, 0.2, 0.0], &[0.0, 1.0, 0.0], 0.4, 0.2).unwrap(),
    ))
    .unwrap();
    let _ = kind;
    w
}

#[test]
fn a_state_checkpoint_continues_bitwise_for_every_integrator() {
    for kind in IntegratorKind::ALL {
        let advance = |w: &mut World<f64>| {
            if kind == IntegratorKind::Rk45 {
                w.advance(0.05, kind, None).unwrap();
            } else {
                w.step(1e-3, kind, 50).unwrap();
            }
        };
        let mut whole = cloth_world(kind);
        advance(&mut whole);
        let checkpoint = whole.state();
        advance(&mut whole);

        // a world built the same way, given the checkpoint
        let mut resumed = cloth_world(kind);
        resumed.set_state(checkpoint.clone()).unwrap();
        advance(&mut resumed);
        assert_eq!(
            bits(whole.particles().positions()),
            bits(resumed.particles().positions()),
            "{kind}"
        );
        assert_eq!(
            bits(whole.particles().velocities()),
            bits(resumed.particles().velocities()),
            "{kind}"
        );
        assert_eq!(whole.rk45_next_step(), resumed.rk45_next_step());
        if kind == IntegratorKind::Rk45 {
            assert!(checkpoint.rk45_next_step.is_some());
        }
    }
}

#[test]
fn a_state_of_another_dimension_is_refused() {
    let mut w = cloth_world(IntegratorKind::Rk4);
    let flat = World::new(ParticleSystem::<f64>::new(2).unwrap());
    assert!(w.set_state(flat.state()).is_err());
}

#[test]
fn rk45_keeps_its_step_size_when_particles_are_born() {
    let mut w = cloth_world(IntegratorKind::Rk45);
    w.advance(0.05, IntegratorKind::Rk45, None).unwrap();
    let h = w.rk45_next_step().unwrap();
    w.particles_mut()
        .add_particles(&[3.0, 3.0, 3.0], None, Masses::Uniform(1.0))
        .unwrap();
    assert_eq!(w.rk45_next_step(), Some(h));
    // the first step after the birth tries the carried size: a step of
    // h/2 is taken in one accepted step (no start-up, no rejection)
    let stats = w.advance(h / 2.0, IntegratorKind::Rk45, None).unwrap();
    assert_eq!((stats.steps_accepted, stats.steps_rejected), (1, 0));
}

#[test]
fn the_plan_lists_the_stages_with_work_in_pipeline_order() {
    let mut w = cloth_world(IntegratorKind::SymplecticEuler);
    let plan: Plan = w.plan(IntegratorKind::SymplecticEuler);
    // springs are not local, and the system is small: the integrator
    // evaluates the forces itself
    assert_eq!(plan.route, Route::Solver);
    assert_eq!(
        plan.stages(),
        &[Stage::Integrate, Stage::Collide, Stage::Check]
    );
    let plan = w.plan(IntegratorKind::Rk45);
    assert_eq!(plan.route, Route::Adaptive);
    assert_eq!(
        plan.stages(),
        &[Stage::Integrate, Stage::Collide, Stage::Check]
    );

    // local forces only: fused; without colliders there is no Collide stage
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&[0.0; 3], None, Masses::Uniform(1.0))
        .unwrap();
    let mut rain = World::new(ps);
    rain.add_force(gravity()).unwrap();
    let plan = rain.plan(IntegratorKind::SymplecticEuler);
    assert_eq!(plan.route, Route::Fused);
    assert_eq!(
        plan.stages(),
        &[Stage::Forces, Stage::Integrate, Stage::Check]
    );
    // every planned list is in the order of Stage::ALL
    for kind in IntegratorKind::ALL {
        let s = w.plan(kind).stages().to_vec();
        assert!(s.windows(2).all(|p| p[0] < p[1]), "{kind}: {s:?}");
    }
    // a large system with springs splits the forces from the update
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&vec![0.0; 3 * 10_000], None, Masses::Uniform(1.0))
        .unwrap();
    let mut big = World::new(ps);
    big.add_force(springs(&[[0, 1]])).unwrap();
    let plan = big.plan(IntegratorKind::SymplecticEuler);
    assert_eq!(plan.route, Route::Split);
    assert_eq!(
        plan.stages(),
        &[Stage::Forces, Stage::Integrate, Stage::Check]
    );
}

/// A sphere of radius `r` about `c`: a shape written outside the engine,
/// as a user would add one.
struct Sphere {
    c: [f64; 3],
    r: f64,
}

impl Shape<f64> for Sphere {
    const NAME: &'static str = "Sphere";
    fn dim(&self) -> usize {
        3
    }
    fn signed_distance<const D: usize>(&self, x: &[f64; D]) -> f64 {
        let mut s = 0.0;
        for c in 0..D {
            s += (x[c] - self.c[c]) * (x[c] - self.c[c]);
        }
        s.sqrt() - self.r
    }
    fn normal<const D: usize>(&self, x: &[f64; D]) -> [f64; D] {
        let mut n = [0.0; D];
        let mut len = 0.0;
        for c in 0..D {
            n[c] = x[c] - self.c[c];
            len += n[c] * n[c];
        }
        let len = f64::sqrt(len);
        n.map(|v| v / len)
    }
}

#[test]
fn a_new_shape_gets_witkins_response() {
    // dropped from 1 m above the top of a unit sphere: with restitution 1/2
    // it comes back to a quarter of the height (energy ∝ k_r²), as off a plane
    let sphere = Sphere {
        c: [0.0, -1.0, 0.0],
        r: 1.0,
    };
    let response = motes_core::Response::new("Sphere", 0.5, 0.0).unwrap();
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&[0.0, 1.0, 0.0], None, Masses::Uniform(1.0))
        .unwrap();
    let mut w = World::new(ps);
    w.add_force(gravity()).unwrap();
    w.add_collider(Box::new(ShapeCollider::with_response(sphere, response)))
        .unwrap();
    let mut apex: f64 = 0.0;
    let mut rising = false;
    let mut last = 1.0;
    // falls for 0.45 s, rises for 0.23 s
    for _ in 0..8000 {
        w.step(1e-4, IntegratorKind::SymplecticEuler, 1).unwrap();
        let y = w.particles().positions()[1];
        assert!(y > -1e-9, "inside the sphere: {y}");
        if y > last {
            rising = true;
            apex = apex.max(y);
        }
        last = y;
    }
    assert!(rising);
    assert!((apex - 0.25).abs() < 0.01, "apex {apex}");
}

#[test]
fn a_particle_with_a_radius_rests_its_radius_above_the_plane() {
    let r = 0.05;
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&[0.0, 0.5, 0.0, 1.0, 0.5, 0.0], None, Masses::Uniform(1.0))
        .unwrap();
    ps.add_attribute(RADIUS, 0.0).unwrap();
    ps.attribute_mut(RADIUS).unwrap()[0] = r;
    let mut w = World::new(ps);
    w.add_force(gravity()).unwrap();
    w.add_collider(Box::new(
        PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], 0.0, 0.0).unwrap(),
    ))
    .unwrap();
    w.step(1e-3, IntegratorKind::SymplecticEuler, 3000).unwrap();
    let y = w.particles().positions();
    assert!((y[1] - r).abs() < 1e-12, "{}", y[1]);
    assert!(y[4].abs() < 1e-12, "{}", y[4]);
}

#[test]
fn the_vortex_turns_about_up_by_default() {
    let v = Vortex::<f64>::new(&[0.0; 3], None, 1.0, 1.0, 0.0).unwrap();
    assert_eq!(v.axis(), Vortex::<f64>::DEFAULT_AXIS_3D);
    assert_eq!(v.axis(), [0.0, 1.0, 0.0]);
    let flat = Vortex::<f64>::new(&[0.0; 2], None, 1.0, 1.0, 0.0).unwrap();
    assert_eq!(flat.axis(), [0.0, 0.0, 1.0]);
}
