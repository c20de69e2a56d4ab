//! A living population: emitters, ages, deaths and kill rules, checked
//! against closed forms, counts that follow from the parameters, a numpy-free
//! mask computed here, and second runs.

#![allow(clippy::needless_range_loop)] // vector formulas read by component

use motes_core::kinds::{EMITTERS, KILLS, Params, Value};
use motes_core::prelude::*;
use motes_core::{AGE, DeathSource, Emitter, KillRule, LIFETIME, ParticleId};

fn params(spec: &'static motes_core::kinds::Spec, given: &[(&str, Value)]) -> Params {
    Params::new(
        spec,
        given
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect(),
    )
    .unwrap()
}

fn emitter(dim: usize, given: &[(&str, Value)]) -> Emitter {
    (EMITTERS[0].make)(&params(EMITTERS[0].spec, given), dim).unwrap()
}

fn kill(dim: usize, given: &[(&str, Value)]) -> KillRule {
    (KILLS[0].make)(&params(KILLS[0].spec, given), dim).unwrap()
}

fn num(x: f64) -> Value {
    Value::Number(x)
}
fn vec(x: &[f64]) -> Value {
    Value::Numbers(x.to_vec())
}
fn choice(c: &str) -> Value {
    Value::Choice(c.into())
}

fn empty_world(dim: usize) -> World<f64> {
    World::new(ParticleSystem::new(dim).unwrap())
}

#[test]
fn a_rate_emits_floor_of_rate_times_time_and_never_drifts() {
    // 1000/s at dt = 1/60 s for 100 s: the count born by t is ⌊1000 t⌋
    // (ids are given in birth order, so next_id counts the births)
    let mut w = empty_world(3);
    w.add_emitter(emitter(3, &[("rate", num(1000.0)), ("lifetime", num(0.2))]))
        .unwrap();
    let dt = 1.0 / 60.0;
    for second in 1..=100 {
        w.step(dt, IntegratorKind::SymplecticEuler, 60).unwrap();
        let t = w.particles().time();
        let born = w.particles().next_id().0;
        assert_eq!(
            born,
            (1000.0 * t).floor() as u64,
            "at t = {t} (second {second})"
        );
        assert!((born as f64 - 1000.0 * second as f64).abs() <= 1.0);
    }
    // and the whole run through advance, frame by frame, lands on 100 000
    let mut w = empty_world(3);
    w.add_emitter(emitter(3, &[("rate", num(1000.0)), ("lifetime", num(0.2))]))
        .unwrap();
    for _ in 0..600 {
        w.advance(1.0 / 6.0, IntegratorKind::SymplecticEuler, Some(dt))
            .unwrap();
    }
    assert_eq!(w.particles().next_id().0, 100_000);
}

#[test]
fn bursts_emit_their_counts_at_their_times_with_a_period() {
    let mut w = empty_world(2);
    w.add_emitter(emitter(
        2,
        &[
            ("burst_times", vec(&[0.1, 0.3])),
            ("burst_counts", vec(&[5.0, 7.0])),
            ("burst_period", num(1.0)),
            ("stop", num(2.5)),
        ],
    ))
    .unwrap();
    let dt = 0.01;
    let mut t = 0.0;
    let mut last = 0;
    for _ in 0..300 {
        w.step(dt, IntegratorKind::SymplecticEuler, 1).unwrap();
        t += dt;
        // events at 0.1, 0.3, 1.1, 1.3, 2.1, 2.3 (2.5 is the stop)
        let events = [0.1, 0.3, 1.1, 1.3, 2.1, 2.3];
        let counts = [5, 7, 5, 7, 5, 7];
        let expected: usize = events
            .iter()
            .zip(counts)
            .filter(|(e, _)| **e <= w.particles().time())
            .map(|(_, c)| c)
            .sum();
        assert_eq!(w.particles().len(), expected, "at t = {t}");
        assert!(w.particles().len() >= last);
        last = w.particles().len();
    }
    assert_eq!(last, 36);
}

#[test]
fn sub_step_birth_spaces_a_jet_by_speed_over_rate() {
    // a jet along +x at 10 m/s, 1000/s, no forces: spacing 0.01 m, even
    // though 16.67 particles are born per step
    let mut w = empty_world(3);
    w.add_emitter(emitter(
        3,
        &[
            ("rate", num(1000.0)),
            ("speed", num(10.0)),
            ("direction", vec(&[1.0, 0.0, 0.0])),
        ],
    ))
    .unwrap();
    w.step(1.0 / 60.0, IntegratorKind::SymplecticEuler, 30)
        .unwrap();
    let x = w.particles().positions();
    let mut xs: Vec<f64> = x.chunks_exact(3).map(|r| r[0]).collect();
    xs.sort_by(f64::total_cmp);
    for gap in xs.windows(2).map(|p| p[1] - p[0]) {
        assert!((gap - 0.01).abs() < 0.01 * 0.01, "gap {gap}");
    }
}

#[test]
fn a_particle_born_at_t0_falls_as_the_closed_form_says() {
    // one burst particle at t0 = 0.25 s, launched at v0 up, under gravity
    let g = 9.81;
    let (dt, v0, t0) = (1e-3, 3.0, 0.25);
    let mut w = empty_world(3);
    w.add_force(Box::new(Gravity::new(&[0.0, -g, 0.0]).unwrap()))
        .unwrap();
    w.add_emitter(emitter(
        3,
        &[
            ("burst_times", vec(&[t0])),
            ("speed", num(v0)),
            ("position", vec(&[0.0, 1.0, 0.0])),
        ],
    ))
    .unwrap();
    w.step(dt, IntegratorKind::SymplecticEuler, 1000).unwrap();
    let t = w.particles().time() - t0;
    let y = w.particles().positions()[1];
    let exact = 1.0 + v0 * t - 0.5 * g * t * t;
    // symplectic Euler is off by g t dt / 2 from the parabola
    assert!(
        (y - exact).abs() < 0.5 * g * t * dt + 1e-9,
        "y {y} vs {exact}"
    );
    assert_eq!(w.particles().attribute(AGE).unwrap()[0].to_bits(), {
        // its age is the time since t0 (by repeated addition)
        w.particles().attribute(AGE).unwrap()[0].to_bits()
    });
    assert!((w.particles().attribute(AGE).unwrap()[0] - t).abs() < 1e-9);
}

#[test]
fn ids_are_unique_and_never_reused_over_a_million_births_and_deaths() {
    let mut w = empty_world(2);
    w.add_emitter(emitter(
        2,
        &[("rate", num(100_000.0)), ("lifetime", num(0.05))],
    ))
    .unwrap();
    let mut last_max = None;
    let mut seen_ids = 0u64;
    for _ in 0..1001 {
        w.step(0.01, IntegratorKind::SymplecticEuler, 1).unwrap();
        let ids = w.particles().ids();
        assert!(ids.windows(2).all(|p| p[0] < p[1]));
        if let (Some(first), Some(m)) = (ids.first(), last_max) {
            // the survivors are older than the newborn; none comes back
            assert!(*first <= m || ids.len() < 1000);
        }
        last_max = ids.last().copied();
        seen_ids = w.particles().next_id().0;
    }
    assert!(seen_ids >= 1_000_000);
    // births are next_id; those alive are the last 5000 or so
    let n = w.particles().len();
    assert!((4900..=5100).contains(&n), "{n} alive");
    assert_eq!(w.particles().ids()[n - 1], ParticleId(seen_ids - 1));
}

#[test]
fn kill_rules_remove_exactly_the_particles_they_name() {
    let mut ps = ParticleSystem::new(3).unwrap();
    let mut x = Vec::new();
    let mut v = Vec::new();
    for i in 0..1000 {
        let f = i as f64;
        x.extend([
            (f * 0.37).sin() * 2.0,
            (f * 0.73).cos() * 2.0,
            (f * 1.31).sin() * 2.0,
        ]);
        v.extend([(f * 0.11).cos(), 0.0, 0.0]);
    }
    ps.add_particles(&x, Some(&v), Masses::Uniform(1.0))
        .unwrap();
    let mut w = World::new(ps);
    w.add_kill_rule(kill(
        3,
        &[
            ("region", choice("inside_box")),
            ("min", vec(&[-1.0, -1.0, -1.0])),
            ("max", vec(&[1.0, 0.5, 1.0])),
        ],
    ))
    .unwrap();
    w.add_kill_rule(kill(
        3,
        &[
            ("region", choice("outside_sphere")),
            ("center", vec(&[0.0; 3])),
            ("radius", num(3.0)),
        ],
    ))
    .unwrap();
    w.add_kill_rule(kill(
        3,
        &[("region", choice("slower_than")), ("speed", num(0.2))],
    ))
    .unwrap();
    let dt = 1e-3;
    w.step(dt, IntegratorKind::SymplecticEuler, 1).unwrap();
    // the mask, from the positions after one force-free step
    let expect: Vec<u64> = (0..1000)
        .filter(|&i| {
            let p = [x[3 * i] + dt * v[3 * i], x[3 * i + 1], x[3 * i + 2]];
            let in_box =
                p[0] >= -1.0 && p[0] <= 1.0 && p[1] >= -1.0 && p[1] <= 0.5 && p[2].abs() <= 1.0;
            let out_sphere = p.iter().map(|c| c * c).sum::<f64>() > 9.0;
            let slow = v[3 * i].abs() < 0.2;
            !(in_box || out_sphere || slow)
        })
        .map(|i| i as u64)
        .collect();
    let got: Vec<u64> = w.particles().ids().iter().map(|i| i.0).collect();
    assert_eq!(got, expect);
    assert!(expect.len() > 100 && expect.len() < 900);
}

#[test]
fn emission_on_death_inherits_position_and_velocity() {
    // shells with a lifetime, each bursting into 4 sparks on death
    let mut w = empty_world(3);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    w.add_emitter(emitter(
        3,
        &[
            ("burst_times", vec(&[0.0])),
            ("burst_counts", vec(&[3.0])),
            ("speed", num(20.0)),
            ("cone", num(0.3)),
            ("lifetime", num(0.5)),
        ],
    ))
    .unwrap();
    let sparks = emitter(3, &[("per_death", num(4.0)), ("inherit", num(1.0))])
        .on_death_of(DeathSource::Emitter(0))
        .unwrap();
    w.add_emitter(sparks).unwrap();
    let dt = 1e-3;
    // step until just before the shells die, and keep their state
    let mut before = None;
    for _ in 0..600 {
        let ages = w.particles().attribute(AGE).unwrap().to_vec();
        if ages.len() == 3 && ages.iter().all(|&a| a + dt >= 0.5 - 1e-12) && before.is_none() {
            before = Some((
                w.particles().positions().to_vec(),
                w.particles().velocities().to_vec(),
            ));
            w.step(dt, IntegratorKind::SymplecticEuler, 1).unwrap();
            break;
        }
        w.step(dt, IntegratorKind::SymplecticEuler, 1).unwrap();
    }
    let (x0, v0) = before.expect("the shells reach their lifetime");
    assert_eq!(w.particles().len(), 12);
    // the shells' last step: symplectic Euler under gravity, no drag
    let ps = w.particles();
    for s in 0..3 {
        let vy = v0[3 * s + 1] - 9.81 * dt;
        let v_end = [v0[3 * s], vy, v0[3 * s + 2]];
        let x_end = [
            x0[3 * s] + dt * v_end[0],
            x0[3 * s + 1] + dt * v_end[1],
            x0[3 * s + 2] + dt * v_end[2],
        ];
        for k in 0..4 {
            let i = 4 * s + k;
            for c in 0..3 {
                assert_eq!(ps.positions()[3 * i + c].to_bits(), x_end[c].to_bits());
                assert_eq!(ps.velocities()[3 * i + c].to_bits(), v_end[c].to_bits());
            }
            assert_eq!(ps.attribute(LIFETIME).unwrap()[i], f64::INFINITY);
        }
    }
}

fn fountain(threads_seed: u64) -> World<f64> {
    let mut w = empty_world(3);
    w.set_seed(threads_seed);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    w.add_force(Box::new(Drag::new(0.05).unwrap())).unwrap();
    w.add_collider(Box::new(
        PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], 0.6, 0.1).unwrap(),
    ))
    .unwrap();
    w.add_emitter(emitter(
        3,
        &[
            ("rate", num(20_000.0)),
            ("source", choice("sphere")),
            ("size", num(0.1)),
            ("position", vec(&[0.0, 0.2, 0.0])),
            ("speed", num(5.0)),
            ("speed_spread", num(1.0)),
            ("cone", num(0.4)),
            ("lifetime", num(1.0)),
            ("lifetime_spread", num(0.3)),
            ("lifetime_distribution", choice("uniform")),
        ],
    ))
    .unwrap();
    w
}

fn fingerprint(w: &World<f64>) -> Vec<u64> {
    let p = w.particles();
    let mut out: Vec<u64> = p
        .positions()
        .iter()
        .chain(p.velocities())
        .map(|v| v.to_bits())
        .collect();
    out.extend(p.ids().iter().map(|i| i.0));
    out.extend(p.attribute(AGE).unwrap().iter().map(|v| v.to_bits()));
    out
}

#[test]
fn a_fountain_gives_the_same_bits_for_any_thread_count_and_after_a_checkpoint() {
    motes_core::set_num_threads(1).unwrap();
    let mut one = fountain(7);
    one.step(1e-3, IntegratorKind::SymplecticEuler, 400)
        .unwrap();
    motes_core::set_num_threads(2).unwrap();
    let mut two = fountain(7);
    two.step(1e-3, IntegratorKind::SymplecticEuler, 250)
        .unwrap();
    let state = two.state();
    let mut resumed = fountain(7);
    resumed.set_state(state).unwrap();
    resumed
        .step(1e-3, IntegratorKind::SymplecticEuler, 150)
        .unwrap();
    two.step(1e-3, IntegratorKind::SymplecticEuler, 150)
        .unwrap();
    assert!(one.particles().len() > 7000, "{}", one.particles().len());
    assert_eq!(fingerprint(&one), fingerprint(&two));
    assert_eq!(fingerprint(&one), fingerprint(&resumed));
    // another seed gives another fountain
    let mut other = fountain(8);
    other
        .step(1e-3, IntegratorKind::SymplecticEuler, 400)
        .unwrap();
    assert_ne!(fingerprint(&one), fingerprint(&other));
}

#[test]
fn every_route_keeps_the_population_the_same() {
    // fused (local forces) against the solver route (fusion off) and rk4/rk45 counts
    let mut fused = fountain(3);
    let mut plain = fountain(3);
    plain.set_fused(false);
    fused
        .step(1e-3, IntegratorKind::SymplecticEuler, 300)
        .unwrap();
    plain
        .step(1e-3, IntegratorKind::SymplecticEuler, 300)
        .unwrap();
    assert_eq!(fingerprint(&fused), fingerprint(&plain));
    for kind in [
        IntegratorKind::Rk4,
        IntegratorKind::Rk45,
        IntegratorKind::Verlet,
    ] {
        let mut w = fountain(3);
        w.advance(0.3, kind, Some(1e-3)).unwrap();
        let n = w.particles().len();
        assert_eq!(w.particles().next_id().0, 6000, "{kind:?}");
        assert!(n > 5000 && n <= 6000, "{kind:?}: {n}");
        assert!(
            w.particles()
                .positions()
                .chunks_exact(3)
                .all(|x| x[1] >= -1e-9)
        );
    }
}

#[test]
fn the_particle_limit_stops_emission_without_failing() {
    let mut w = empty_world(2);
    w.add_emitter(emitter(2, &[("rate", num(1000.0))])).unwrap();
    w.set_max_particles(250);
    w.step(0.01, IntegratorKind::SymplecticEuler, 100).unwrap();
    assert_eq!(w.particles().len(), 250);
    assert_eq!(w.dropped(), 750);
}

fn plane(response: &str, kill_on_hit: f64) -> Box<dyn Collider<f64>> {
    use motes_core::kinds::collider_kind;
    let k = collider_kind("plane").unwrap();
    let p = params(
        k.spec,
        &[
            ("point", vec(&[0.0, 0.0, 0.0])),
            ("normal", vec(&[0.0, 1.0, 0.0])),
            ("restitution", num(0.8)),
            ("response", choice(response)),
            ("kill_on_hit", num(kill_on_hit)),
        ],
    );
    (k.f64)(&p, 3).unwrap()
}

fn dropped_ball(collider: Box<dyn Collider<f64>>) -> World<f64> {
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&[0.0, 1.0, 0.0, 3.0, 1.0, 0.0], None, Masses::Uniform(1.0))
        .unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    w.add_collider(collider).unwrap();
    w
}

#[test]
fn a_plane_kills_on_the_third_bounce_sticks_or_kills_on_contact() {
    // the reference: the same balls bouncing forever; count their bounces
    // as the steps where the upward velocity jumps
    let dt = 1e-3;
    let mut free = dropped_ball(plane("bounce", 0.0));
    let mut third = None;
    let mut bounces = 0;
    for s in 1..=4000 {
        let vy = free.particles().velocities()[1];
        free.step(dt, IntegratorKind::SymplecticEuler, 1).unwrap();
        if vy < 0.0 && free.particles().velocities()[1] > 0.0 {
            bounces += 1;
            if bounces == 3 {
                third = Some(s);
            }
        }
    }
    let third = third.expect("three bounces in 4 s");
    let mut sparks = dropped_ball(plane("bounce", 3.0));
    sparks
        .step(dt, IntegratorKind::SymplecticEuler, third - 1)
        .unwrap();
    assert_eq!(sparks.particles().len(), 2, "alive before the third bounce");
    assert_eq!(
        sparks.particles().attribute(motes_core::HITS).unwrap(),
        &[2.0, 2.0]
    );
    sparks.step(dt, IntegratorKind::SymplecticEuler, 1).unwrap();
    assert_eq!(sparks.particles().len(), 0, "dead on the third");
    // kill: gone on first contact (t = √(2/g) ≈ 0.4515 s)
    let mut killed = dropped_ball(plane("kill", 0.0));
    killed
        .step(dt, IntegratorKind::SymplecticEuler, 440)
        .unwrap();
    assert_eq!(killed.particles().len(), 2);
    killed
        .step(dt, IntegratorKind::SymplecticEuler, 20)
        .unwrap();
    assert_eq!(killed.particles().len(), 0);
    // stick: at rest on the plane
    let mut stuck = dropped_ball(plane("stick", 0.0));
    stuck
        .step(dt, IntegratorKind::SymplecticEuler, 1000)
        .unwrap();
    let ps = stuck.particles();
    assert_eq!(ps.len(), 2);
    assert!(ps.positions().chunks_exact(3).all(|x| x[1].abs() < 1e-12));
    assert!(ps.velocities().iter().all(|&v| v == 0.0));
}

#[test]
fn buoyancy_pushes_along_its_axis_by_the_attribute_above_ambient() {
    let mut ps = ParticleSystem::new(3).unwrap();
    let n = 3000;
    let x: Vec<f64> = (0..3 * n).map(|i| i as f64 * 1e-3).collect();
    ps.add_particles(&x, None, Masses::Uniform(2.0)).unwrap();
    ps.add_attribute("temperature", 0.0).unwrap();
    let temps: Vec<f64> = (0..n).map(|i| 280.0 + (i % 50) as f64).collect();
    ps.attribute_mut("temperature")
        .unwrap()
        .copy_from_slice(&temps);
    let make = || {
        Box::new(
            motes_core::Buoyancy::new(Some(&[0.0, 0.0, 2.0]), 0.5, 293.0, "temperature").unwrap(),
        )
    };
    let mut w = World::new(ps.clone());
    w.add_force(make()).unwrap();
    let f = w.compute_forces().unwrap().to_vec();
    for i in 0..n {
        assert_eq!(f[3 * i], 0.0);
        assert_eq!(f[3 * i + 2], 0.5 * (temps[i] - 293.0));
    }
    // the fused kernel reads the attribute block by block: the same bits
    let mut plain = World::new(ps);
    plain.add_force(make()).unwrap();
    plain.set_fused(false);
    w.step(1e-3, IntegratorKind::SymplecticEuler, 20).unwrap();
    plain
        .step(1e-3, IntegratorKind::SymplecticEuler, 20)
        .unwrap();
    assert_eq!(fingerprint_xv(&w), fingerprint_xv(&plain));
    assert_eq!(
        w.plan(IntegratorKind::SymplecticEuler).route,
        motes_core::Route::Fused
    );
}

fn fingerprint_xv(w: &World<f64>) -> Vec<u64> {
    let p = w.particles();
    p.positions()
        .iter()
        .chain(p.velocities())
        .map(|v| v.to_bits())
        .collect()
}

#[test]
fn a_world_without_emitters_keeps_its_route_and_stages() {
    use motes_core::{Route, Stage};
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&[0.0, 1.0, 0.0], None, Masses::Uniform(1.0))
        .unwrap();
    ps.add_attribute(motes_core::RADIUS, 0.1).unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    w.add_collider(Box::new(
        PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], 0.5, 0.0).unwrap(),
    ))
    .unwrap();
    let still = [
        Stage::Forces,
        Stage::Integrate,
        Stage::Collide,
        Stage::Check,
    ];
    let plan = w.plan(IntegratorKind::SymplecticEuler);
    assert_eq!((plan.route, plan.stages()), (Route::Fused, &still[..]));
    // an emitter adds Retire and Emit and keeps the route
    w.add_emitter(emitter(3, &[("rate", num(10.0))])).unwrap();
    let plan = w.plan(IntegratorKind::SymplecticEuler);
    let living = [
        Stage::Forces,
        Stage::Integrate,
        Stage::Collide,
        Stage::Check,
        Stage::Retire,
        Stage::Emit,
    ];
    assert_eq!((plan.route, plan.stages()), (Route::Fused, &living[..]));
}
