//! The living fused route — a call's births known ahead, every block
//! stepped over many steps with the Retire stage's work inside it —
//! against two other implementations: the step-at-a-time fused route
//! (the Retire and Emit stages on the whole system after each one-step
//! fused call, which an emitter answering deaths forces) and the solver
//! route (fusion off). Every value, id, attribute, the clock and the
//! evaluation count must agree bit for bit.

#![allow(clippy::needless_range_loop)] // vector formulas read by component

use std::sync::Mutex;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use motes_core::kinds::{EMITTERS, KILLS, Params, Value, collider_kind};
use motes_core::prelude::*;
use motes_core::{DeathSource, Emitter, KillRule, LIFETIME, ParticleId};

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

/// `v` cut to the first `dim` components.
fn dims(dim: usize, v: [f64; 3]) -> Value {
    vec(&v[..dim])
}

/// How a world takes its living steps.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Way {
    /// The fused route as a scene gets it: births known ahead.
    Living,
    /// The fused route held to one step at a time, by an emitter that
    /// answers deaths (of a particle that never exists, so it never emits).
    StepAtATime,
    /// Fusion off: the solver route.
    Solver,
}

/// A fountain: a jet by rate and a burst emitter with a period, varying
/// lifetimes, gravity and drag, a ground plane that kills on the third
/// impact, a kill rule outside a box of half width `bound` (m) across the
/// jet; `rate` particles/s.
fn fountain(dim: usize, rate: f64, bound: f64, way: Way) -> World<f64> {
    let mut w = World::new(ParticleSystem::new(dim).unwrap());
    w.set_seed(11);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0][..dim]).unwrap()))
        .unwrap();
    w.add_force(Box::new(Drag::new(0.05).unwrap())).unwrap();
    let k = collider_kind("plane").unwrap();
    let plane = params(
        k.spec,
        &[
            ("point", dims(dim, [0.0; 3])),
            ("normal", dims(dim, [0.0, 1.0, 0.0])),
            ("restitution", num(0.7)),
            ("response", choice("bounce")),
            ("kill_on_hit", num(3.0)),
        ],
    );
    w.add_collider((k.f64)(&plane, dim).unwrap()).unwrap();
    w.add_kill_rule(kill(
        dim,
        &[
            ("region", choice("outside_box")),
            ("min", dims(dim, [-bound, -1.0, -bound])),
            ("max", dims(dim, [bound, 5.0, bound])),
        ],
    ))
    .unwrap();
    w.add_emitter(emitter(
        dim,
        &[
            ("rate", num(rate)),
            ("source", choice("sphere")),
            ("size", num(0.05)),
            ("position", dims(dim, [0.0, 0.1, 0.0])),
            ("direction", dims(dim, [0.0, 1.0, 0.0])),
            ("speed", num(3.0)),
            ("speed_spread", num(1.0)),
            ("cone", num(0.35)),
            ("lifetime", num(0.2)),
            ("lifetime_spread", num(0.1)),
            ("lifetime_distribution", choice("uniform")),
        ],
    ))
    .unwrap();
    w.add_emitter(emitter(
        dim,
        &[
            ("burst_times", vec(&[0.0105, 0.03])),
            ("burst_counts", vec(&[rate / 50.0, rate / 20.0])),
            ("burst_period", num(0.05)),
            ("source", choice("box")),
            ("half_extents", dims(dim, [0.1, 0.01, 0.1])),
            ("position", dims(dim, [0.0, 0.03, 0.0])),
            ("direction", dims(dim, [0.0, -1.0, 0.0])),
            ("cone", num(0.2)),
            ("speed", num(1.0)),
            ("lifetime", num(0.3)),
            ("lifetime_spread", num(0.05)),
            ("lifetime_distribution", choice("normal")),
        ],
    ))
    .unwrap();
    match way {
        Way::Living => {}
        Way::StepAtATime => {
            let never = emitter(dim, &[("per_death", num(1.0))])
                .on_death_of(DeathSource::Ids(vec![ParticleId(u64::MAX - 1)]))
                .unwrap();
            w.add_emitter(never).unwrap();
        }
        Way::Solver => w.set_fused(false),
    }
    w
}

/// Every bit a run leaves: motion, masses, ids, the next id, the clock,
/// every attribute, the births refused.
fn state_bits(w: &World<f64>) -> Vec<u64> {
    let p = w.particles();
    let mut out: Vec<u64> = p
        .positions()
        .iter()
        .chain(p.velocities())
        .chain(p.masses())
        .map(|v| v.to_bits())
        .collect();
    out.extend(p.ids().iter().map(|i| i.0));
    out.push(p.next_id().0);
    out.push(p.time().to_bits());
    out.push(w.dropped());
    for name in p.attribute_names() {
        out.extend(p.attribute(name).unwrap().iter().map(|v| v.to_bits()));
    }
    out
}

/// Asserts that two worlds hold the same bits (without printing them all).
fn assert_same(a: &World<f64>, b: &World<f64>, what: &str) {
    let (a, b) = (state_bits(a), state_bits(b));
    let first = a.iter().zip(&b).position(|(x, y)| x != y);
    assert!(
        a.len() == b.len() && first.is_none(),
        "{what}: {} against {} values, first difference at {first:?}",
        a.len(),
        b.len()
    );
}

/// `total` steps of `dt` in calls of `call` steps (the last one shorter).
fn run_in_calls(w: &mut World<f64>, dt: f64, total: u64, call: u64) -> Result<(), MotesError> {
    let mut done = 0;
    while done < total {
        let k = call.min(total - done);
        w.step(dt, IntegratorKind::SymplecticEuler, k)?;
        done += k;
    }
    Ok(())
}

const DT: f64 = 1e-3;

#[test]
fn living_calls_of_1_7_and_100_steps_equal_step_at_a_time_and_the_solver_route_in_2d_and_3d() {
    for dim in [2, 3] {
        let total = 400;
        let mut reference = fountain(dim, 4000.0, 0.35, Way::StepAtATime);
        run_in_calls(&mut reference, DT, total, 1).unwrap();
        let mut solver = fountain(dim, 4000.0, 0.35, Way::Solver);
        run_in_calls(&mut solver, DT, total, 1).unwrap();
        assert_same(&solver, &reference, &format!("{dim}-D: the two references"));
        // a population that is born, bounces and dies during the run
        let n = reference.particles().len();
        let born = reference.particles().next_id().0 as usize;
        assert!(n > 200 && 2 * born > 3 * n, "{dim}-D: {n} alive of {born}");
        for call in [1, 7, 100] {
            let mut w = fountain(dim, 4000.0, 0.35, Way::Living);
            run_in_calls(&mut w, DT, total, call).unwrap();
            assert_same(&w, &reference, &format!("{dim}-D, calls of {call} steps"));
            assert_eq!(
                w.evaluations(),
                reference.evaluations(),
                "{dim}-D, calls of {call}"
            );
        }
    }
}

#[test]
fn a_large_living_pass_gives_the_same_bits_on_one_and_two_threads_as_step_at_a_time() {
    // above the size the kernels split over threads (2 × 4096 rows)
    let (warm, call) = (60, 40);
    let mut reference = fountain(3, 150_000.0, 0.35, Way::StepAtATime);
    run_in_calls(&mut reference, DT, warm + call, 1).unwrap();
    assert!(reference.particles().len() > 9000);
    for threads in [1, 2] {
        motes_core::set_num_threads(threads).unwrap();
        let mut w = fountain(3, 150_000.0, 0.35, Way::Living);
        w.step(DT, IntegratorKind::SymplecticEuler, warm).unwrap();
        w.step(DT, IntegratorKind::SymplecticEuler, call).unwrap();
        assert_same(&w, &reference, &format!("{threads} threads"));
        assert_eq!(w.evaluations(), reference.evaluations());
    }
}

#[test]
fn a_checkpoint_inside_a_living_run_resumes_bit_for_bit() {
    let mut whole = fountain(3, 4000.0, 0.35, Way::Living);
    whole
        .step(DT, IntegratorKind::SymplecticEuler, 170)
        .unwrap();
    let mut first = fountain(3, 4000.0, 0.35, Way::Living);
    first.step(DT, IntegratorKind::SymplecticEuler, 61).unwrap();
    let mut resumed = fountain(3, 4000.0, 0.35, Way::Living);
    resumed.set_state(first.state()).unwrap();
    resumed
        .step(DT, IntegratorKind::SymplecticEuler, 109)
        .unwrap();
    assert_same(&resumed, &whole, "resumed");
}

#[test]
fn emission_on_death_keeps_the_step_at_a_time_route_and_matches_the_solver_route() {
    // every death of the jet's particles answered with two sparks
    let with_sparks = |way: Way| {
        let mut w = fountain(3, 3000.0, 0.35, way);
        let sparks = emitter(
            3,
            &[
                ("per_death", num(2.0)),
                ("speed", num(0.5)),
                ("lifetime", num(0.05)),
            ],
        )
        .on_death_of(DeathSource::Emitter(0))
        .unwrap();
        w.add_emitter(sparks).unwrap();
        w
    };
    let mut fused = with_sparks(Way::Living);
    run_in_calls(&mut fused, DT, 260, 100).unwrap();
    let mut solver = with_sparks(Way::Solver);
    run_in_calls(&mut solver, DT, 260, 1).unwrap();
    let tags = fused.particles().attribute("emitter").unwrap();
    assert!(tags.contains(&3.0), "sparks were born");
    assert_same(&fused, &solver, "fused and solver");
}

#[test]
fn a_particle_limit_within_reach_refuses_the_same_births_as_the_solver_route() {
    // the limit is met within the run: passes stop short of it, the steps
    // that could meet it go one at a time and refuse what does not fit
    let capped = |way: Way| {
        let mut w = fountain(2, 6000.0, 0.35, way);
        w.set_max_particles(700);
        w
    };
    let mut fused = capped(Way::Living);
    run_in_calls(&mut fused, DT, 200, 100).unwrap();
    let mut solver = capped(Way::Solver);
    run_in_calls(&mut solver, DT, 200, 1).unwrap();
    assert!(solver.dropped() > 0, "the limit was met");
    assert_same(&fused, &solver, "fused and solver");
}

#[test]
fn a_value_turning_non_finite_in_a_living_pass_is_reported_as_step_at_a_time_reports_it() {
    // a particle racing towards the largest f64: its position overflows
    // after about 60 steps of a 100-step call
    let racer = |way: Way| {
        let mut w = fountain(3, 2000.0, f64::MAX, way);
        w.step(DT, IntegratorKind::SymplecticEuler, 30).unwrap();
        let x = [1.797e308 - 6.0e305, 1.0, 0.0];
        w.particles_mut()
            .add_particles(&x, Some(&[1.0e307, 0.0, 0.0]), Masses::Uniform(1.0))
            .unwrap();
        w
    };
    let mut fused = racer(Way::Living);
    let got = fused.step(DT, IntegratorKind::SymplecticEuler, 100);
    // what the step-at-a-time route reports for the same call
    let mut reference = racer(Way::StepAtATime);
    let want = reference.step(DT, IntegratorKind::SymplecticEuler, 100);
    assert!(
        matches!(want, Err(MotesError::NonFiniteState { .. })),
        "{want:?}"
    );
    assert_eq!(format!("{got:?}"), format!("{want:?}"));
    assert_same(&fused, &reference, "after the error");
}

/// Calls of the interrupt check so far, and when it first said stop.
static CHECKS: AtomicU32 = AtomicU32::new(0);
static STOPPED_AT: Mutex<Option<Instant>> = Mutex::new(None);

/// Says stop from its 20th call on (after about 20 × 40 ms of a long call).
fn stop_after_twenty_polls() -> bool {
    if CHECKS.fetch_add(1, Ordering::Relaxed) < 19 {
        return false;
    }
    let mut at = STOPPED_AT.lock().unwrap();
    at.get_or_insert_with(Instant::now);
    true
}

#[test]
fn a_stopped_living_call_returns_soon_with_the_state_of_a_completed_step() {
    // 40 000 particles that age and die besides the fountain's births, so
    // every pass is long enough to be watched from this thread
    let many = |way: Way| {
        let mut w = fountain(3, 20_000.0, 0.35, way);
        let n = 40_000;
        let x: Vec<f64> = (0..n)
            .flat_map(|i| [(i % 200) as f64 * 1e-3, 1.0 + (i / 200) as f64 * 1e-2, 0.0])
            .collect();
        let p = w.particles_mut();
        p.add_particles(&x, None, Masses::Uniform(1.0)).unwrap();
        for (i, l) in p.attribute_mut(LIFETIME).unwrap().iter_mut().enumerate() {
            *l = 0.05 + (i % 97) as f64 * 2e-3;
        }
        w
    };
    let mut w = many(Way::Living);
    w.set_interrupt(Some(stop_after_twenty_polls));
    let got = w.step(DT, IntegratorKind::SymplecticEuler, 100_000);
    let returned = Instant::now();
    let Err(MotesError::Interrupted { t }) = got else {
        panic!("{got:?}")
    };
    let stopped = STOPPED_AT.lock().unwrap().expect("the check said stop");
    let late = returned - stopped;
    // the kernel looks every 64 steps of a block: well within a poll in an
    // optimised build; generous for a debug build on a busy machine
    assert!(
        late < Duration::from_secs(2),
        "returned {late:?} after the stop"
    );
    assert_eq!(t, w.particles().time());
    // the same world stepped one step at a time reaches this very state
    let mut reference = many(Way::StepAtATime);
    let mut steps = 0;
    while reference.particles().time() < t {
        reference
            .step(DT, IntegratorKind::SymplecticEuler, 1)
            .unwrap();
        steps += 1;
    }
    assert!(steps < 100_000);
    assert_eq!(reference.particles().time(), t);
    assert_same(&w, &reference, &format!("after {steps} steps"));
}

static LOOKS: AtomicU32 = AtomicU32::new(0);

/// Says stop from its third call on.
fn stop_on_the_third_look() -> bool {
    LOOKS.fetch_add(1, Ordering::Relaxed) >= 2
}

#[test]
fn a_living_call_stopped_between_passes_keeps_every_step_it_completed() {
    // passes too short to be watched: the check is asked between them
    // (not before the first), so the call stops after a few passes
    let mut w = fountain(3, 4000.0, 0.35, Way::Living);
    w.set_interrupt(Some(stop_on_the_third_look));
    let got = w.step(DT, IntegratorKind::SymplecticEuler, 1000);
    let Err(MotesError::Interrupted { t }) = got else {
        panic!("{got:?}")
    };
    assert_eq!(t, w.particles().time());
    let mut reference = fountain(3, 4000.0, 0.35, Way::StepAtATime);
    let mut steps = 0;
    while reference.particles().time() < t {
        reference
            .step(DT, IntegratorKind::SymplecticEuler, 1)
            .unwrap();
        steps += 1;
    }
    assert!(steps >= 256, "two passes completed: {steps} steps");
    assert_eq!(reference.particles().time(), t);
    assert_same(&w, &reference, "stopped between passes");
    assert_eq!(w.evaluations(), steps);
}
