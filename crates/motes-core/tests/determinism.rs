//! Bitwise determinism: the same inputs give the same bits whatever the
//! thread count, whether the fused kernel runs or not, and however the steps
//! are split into calls.

use motes_core::prelude::*;
use motes_core::set_num_threads;

/// A counter-based uniform in [0, 1): the same numbers on every machine.
fn uniform(i: u64) -> f64 {
    let mut z = i.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

fn rain(n: usize, dim: usize) -> World<f64> {
    let x: Vec<f64> = (0..n * dim).map(|i| uniform(i as u64)).collect();
    let v: Vec<f64> = (0..n * dim)
        .map(|i| 0.2 * uniform(1 << 40 | i as u64) - 0.1)
        .collect();
    let m: Vec<f64> = (0..n).map(|i| 0.5 + uniform(1 << 41 | i as u64)).collect();
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(&x, Some(&v), Masses::PerParticle(&m))
        .unwrap();
    ps.pin(&[3, 17]).unwrap();
    let mut w = World::new(ps);
    let mut g = vec![0.0; dim];
    g[1] = -9.81;
    let mut up = vec![0.0; dim];
    up[1] = 1.0;
    let mut c = vec![0.5; dim];
    c[1] = 0.2;
    w.add_force(Box::new(Gravity::new(&g).unwrap())).unwrap();
    w.add_force(Box::new(Drag::new(0.1).unwrap())).unwrap();
    w.add_force(Box::new(Attractor::new(&c, 0.3, 2.0, 0.05).unwrap()))
        .unwrap();
    let axis = (dim == 3).then_some(&up[..]);
    w.add_force(Box::new(Vortex::new(&c, axis, 0.2, 1.0, 0.05).unwrap()))
        .unwrap();
    w.add_collider(Box::new(
        PlaneCollider::new(&vec![0.0; dim], &up, 0.5, 0.1).unwrap(),
    ))
    .unwrap();
    let mut tilted = up.clone();
    tilted[0] = -1.0;
    let wall = PlaneCollider::new(
        &{
            let mut p = vec![0.0; dim];
            p[0] = 1.0;
            p
        },
        &tilted,
        0.8,
        0.0,
    )
    .unwrap();
    w.add_collider(Box::new(wall)).unwrap();
    w
}

fn bits(w: &World<f64>) -> Vec<u64> {
    let p = w.particles();
    p.positions()
        .iter()
        .chain(p.velocities())
        .map(|x| x.to_bits())
        .chain([p.time().to_bits()])
        .collect()
}

#[test]
fn rain_is_bitwise_identical_across_threads_fusion_and_call_splits() {
    for dim in [2, 3] {
        let n = 40_000; // above the parallel threshold
        let run = |threads: usize, fused: bool, calls: u64| {
            set_num_threads(threads).unwrap();
            let mut w = rain(n, dim);
            w.set_fused(fused);
            for _ in 0..calls {
                w.step(2e-3, IntegratorKind::SymplecticEuler, 120 / calls)
                    .unwrap();
            }
            bits(&w)
        };
        let reference = run(1, false, 120);
        assert_eq!(run(2, false, 120), reference, "{dim}-D plain, 2 threads");
        assert_eq!(
            run(1, true, 1),
            reference,
            "{dim}-D fused, 1 thread, one call"
        );
        assert_eq!(
            run(2, true, 1),
            reference,
            "{dim}-D fused, 2 threads, one call"
        );
        assert_eq!(
            run(2, true, 120),
            reference,
            "{dim}-D fused, 2 threads, step by step"
        );
        assert_eq!(
            run(3, true, 4),
            reference,
            "{dim}-D fused, 3 threads, four calls"
        );
    }
}

#[test]
fn every_integrator_is_bitwise_identical_across_thread_counts() {
    for kind in IntegratorKind::ALL {
        let run = |threads: usize| {
            set_num_threads(threads).unwrap();
            let mut w = rain(20_000, 3);
            let pairs: Vec<[i64; 2]> = (0..19_999).map(|i| [i, i + 1]).collect();
            w.add_force(Box::new(
                DampedSprings::new(&pairs, &[20.0], &[0.01], None).unwrap(),
            ))
            .unwrap();
            w.step(1e-3, kind, 5).unwrap();
            bits(&w)
        };
        assert_eq!(run(1), run(2), "{kind}");
    }
}

#[test]
fn fused_and_plain_agree_on_signed_zeros() {
    // a first force of −0 (gravity with −0 components, drag on −0 velocities)
    // must give 0 + (−0) = +0 in both paths
    let run = |fused: bool, drag_first: bool| {
        let n = 3000;
        let x: Vec<f64> = (0..n * 3).map(|i| uniform(i as u64)).collect();
        let v: Vec<f64> = (0..n * 3)
            .map(|i| {
                if i % 3 == 0 {
                    -0.0
                } else {
                    0.1 * uniform(9 << 40 | i as u64)
                }
            })
            .collect();
        let mut ps = ParticleSystem::new(3).unwrap();
        ps.add_particles(&x, Some(&v), Masses::Uniform(1.0))
            .unwrap();
        let mut w = World::new(ps);
        w.set_fused(fused);
        let gravity = Box::new(Gravity::new(&[-0.0, -9.81, -0.0]).unwrap());
        let drag = Box::new(Drag::new(0.5).unwrap());
        if drag_first {
            w.add_force(drag).unwrap();
            w.add_force(gravity).unwrap();
        } else {
            w.add_force(gravity).unwrap();
            w.add_force(drag).unwrap();
        }
        w.step(1e-3, IntegratorKind::SymplecticEuler, 3).unwrap();
        bits(&w)
    };
    for drag_first in [false, true] {
        assert_eq!(
            run(true, drag_first),
            run(false, drag_first),
            "drag first: {drag_first}"
        );
    }
}

/// A cloth on the run kernel (springs sorted into runs at several offsets,
/// some crossing blocks of particles): the same bits for 1, 2 and 3 threads.
#[test]
fn cloth_on_the_run_kernel_is_bitwise_identical_across_thread_counts() {
    let g = 110usize; // 12,100 particles: three blocks
    let mut x = Vec::new();
    for i in 0..g {
        for j in 0..g {
            x.extend([
                i as f64 * 0.01,
                1e-3 * uniform((i * g + j) as u64),
                j as f64 * 0.01,
            ]);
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
                pairs.push([id(i, j + 1), id(i, j)]);
            }
            if i + 1 < g && j + 1 < g {
                pairs.push([id(i, j), id(i + 1, j + 1)]);
            }
        }
    }
    let run = |threads: usize| {
        set_num_threads(threads).unwrap();
        let mut ps = ParticleSystem::new(3).unwrap();
        ps.add_particles(&x, None, Masses::Uniform(1e-3)).unwrap();
        ps.pin(&[0, (g - 1) as i64]).unwrap();
        let mut w = World::new(ps);
        w.add_force(Box::new(
            DampedSprings::new(&pairs, &[200.0], &[0.01], None).unwrap(),
        ))
        .unwrap();
        w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
            .unwrap();
        w.step(2.5e-4, IntegratorKind::SymplecticEuler, 40).unwrap();
        w.step(2.5e-4, IntegratorKind::Verlet, 10).unwrap();
        bits(&w)
    };
    let reference = run(1);
    assert_eq!(run(2), reference);
    assert_eq!(run(3), reference);
}

/// An interrupt check that never stops: only splits the steps into blocks.
fn never() -> bool {
    false
}

#[test]
fn steps_in_interruptible_blocks_give_the_same_bits_as_one_call() {
    for dim in [2, 3] {
        let mut plain = rain(20_000, dim);
        let mut blocked = rain(20_000, dim);
        blocked.set_interrupt(Some(never));
        plain
            .step(1e-3, IntegratorKind::SymplecticEuler, 400)
            .unwrap();
        blocked
            .step(1e-3, IntegratorKind::SymplecticEuler, 400)
            .unwrap();
        assert_eq!(
            plain.state().particles.positions(),
            blocked.state().particles.positions()
        );
        assert_eq!(
            plain.particles().time().to_bits(),
            blocked.particles().time().to_bits()
        );
    }
}

use std::sync::atomic::{AtomicUsize, Ordering};

static ASKED_FUSED: AtomicUsize = AtomicUsize::new(0);
static ASKED_SPLIT: AtomicUsize = AtomicUsize::new(0);

/// Stops at the third time it is asked (one counter per test: tests run
/// on threads of their own).
fn third_fused() -> bool {
    ASKED_FUSED.fetch_add(1, Ordering::SeqCst) >= 2
}

fn third_split() -> bool {
    ASKED_SPLIT.fetch_add(1, Ordering::SeqCst) >= 2
}

#[test]
fn an_interrupt_stops_a_long_fused_call_and_leaves_the_state_as_before_it() {
    let dt = 1e-3;
    let mut w = rain(100, 3);
    let before = (
        w.particles().positions().to_vec(),
        w.particles().velocities().to_vec(),
    );
    w.set_interrupt(Some(third_fused));
    let err = w
        .step(dt, IntegratorKind::SymplecticEuler, 1 << 40)
        .unwrap_err();
    assert!(
        matches!(err, MotesError::Interrupted { t } if t == 0.0),
        "{err}"
    );
    assert!(ASKED_FUSED.load(Ordering::SeqCst) >= 3);
    assert_eq!(w.particles().positions(), &before.0[..]);
    assert_eq!(w.particles().velocities(), &before.1[..]);
    assert_eq!(w.particles().time(), 0.0);
    // and the world goes on as if the call had never been made
    w.set_interrupt(None);
    let mut fresh = rain(100, 3);
    w.step(dt, IntegratorKind::SymplecticEuler, 50).unwrap();
    fresh.step(dt, IntegratorKind::SymplecticEuler, 50).unwrap();
    assert_eq!(w.particles().positions(), fresh.particles().positions());
}

#[test]
fn an_interrupt_stops_a_long_unfused_call_between_steps_and_too_many_steps_are_refused() {
    // a spring is not a local force: the call runs stage by stage
    let mut w = rain(100, 3);
    w.add_force(Box::new(
        DampedSprings::new(&[[0, 1]], &[10.0], &[0.0], None).unwrap(),
    ))
    .unwrap();
    w.set_interrupt(Some(third_split));
    let dt = 1e-3;
    let err = w
        .step(dt, IntegratorKind::SymplecticEuler, 1 << 40)
        .unwrap_err();
    assert!(matches!(err, MotesError::Interrupted { .. }), "{err}");
    // three blocks ran (of 1, 2 and 4 steps when each is shorter than the
    // poll interval, fewer on a stalled machine): the clock is a whole
    // number of steps, 3 to 7
    let t = w.particles().time();
    let mut clock = 0.0;
    let whole = (1..=7).any(|k| {
        clock += dt;
        k >= 3 && clock == t
    });
    assert!(whole, "t = {t}");
    let err = w
        .step(
            dt,
            IntegratorKind::SymplecticEuler,
            motes_core::MAX_STEPS + 1,
        )
        .unwrap_err();
    assert!(err.to_string().contains("2^48"), "{err}");
}

static ASKED_AFTER: AtomicUsize = AtomicUsize::new(0);

/// Never stops for the first two calls' checks, then stops.
fn stop_when_armed() -> bool {
    ASKED_AFTER.load(Ordering::SeqCst) > 0
}

#[test]
fn watched_fused_calls_out_of_place_give_the_bits_of_plain_calls_and_a_stop_restores_the_last_call()
{
    // watched calls (at least 2^20 particle-steps) run out of place and swap
    // buffers with the workspace; a stop after completed calls must give
    // back the state those calls left, not the spare's older one
    for threads in [1, 2] {
        set_num_threads(threads).unwrap();
        let dt = 1e-3;
        let mut plain = rain(20_000, 3);
        let mut watched = rain(20_000, 3);
        watched.set_interrupt(Some(stop_when_armed));
        for grow in [false, true, false] {
            if grow {
                // a new length: the spare buffers are made again
                let x = [0.25, 0.5, 0.75];
                for w in [&mut plain, &mut watched] {
                    w.particles_mut()
                        .add_particles(&x, None, Masses::Uniform(1.0))
                        .unwrap();
                }
            }
            plain
                .step(dt, IntegratorKind::SymplecticEuler, 300)
                .unwrap();
            watched
                .step(dt, IntegratorKind::SymplecticEuler, 300)
                .unwrap();
            same_motion(&plain, &watched);
        }
        ASKED_AFTER.store(1, Ordering::SeqCst);
        let err = watched
            .step(dt, IntegratorKind::SymplecticEuler, 1 << 40)
            .unwrap_err();
        ASKED_AFTER.store(0, Ordering::SeqCst);
        assert!(matches!(err, MotesError::Interrupted { .. }), "{err}");
        same_motion(&plain, &watched);
    }
}

/// Asserts that two worlds have bitwise the same positions, velocities and
/// clock.
fn same_motion(a: &World<f64>, b: &World<f64>) {
    assert_eq!(a.particles().positions(), b.particles().positions());
    assert_eq!(a.particles().velocities(), b.particles().velocities());
    assert_eq!(
        a.particles().time().to_bits(),
        b.particles().time().to_bits()
    );
}
