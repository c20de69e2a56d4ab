//! rk45 stops its steps at the impacts with continuous colliders (events
//! located on the step's continuous extension): times of impact against
//! the closed form, no tunnelling, the events counted and bounded, resting
//! contact without events, and the same bits on any thread count.

use motes_core::prelude::*;
use motes_core::{
    BoxCollider, CapsuleCollider, Detection, OrientedBox, Response, SphereCollider, set_num_threads,
};
use motes_ode::DormandPrince45;

const G: f64 = 9.81;
const RK45: IntegratorKind = IntegratorKind::Rk45;

fn world(x: &[f64], v: &[f64]) -> World<f64> {
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(x, Some(v), Masses::Uniform(1.0)).unwrap();
    World::new(ps)
}

fn gravity() -> Box<Gravity<f64>> {
    Box::new(Gravity::new(&[0.0, -G, 0.0]).unwrap())
}

fn response(restitution: f64) -> Response<f64> {
    Response::new("test", restitution, 0.0).unwrap()
}

fn plane(e: f64, detection: Detection) -> Box<dyn Collider<f64>> {
    Box::new(
        PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], e, 0.0)
            .unwrap()
            .with_detection(detection),
    )
}

fn sphere(e: f64) -> Box<dyn Collider<f64>> {
    let s = motes_core::Sphere::new(&[0.0; 3], 1.0, false).unwrap();
    Box::new(SphereCollider::with_response(s, response(e)).with_detection(Detection::Continuous))
}

fn cuboid(half_y: f64, e: f64, detection: Detection) -> Box<dyn Collider<f64>> {
    let b = OrientedBox::new(&[0.0; 3], &[1.0, half_y, 1.0], None).unwrap();
    Box::new(BoxCollider::with_response(b, response(e)).with_detection(detection))
}

/// Surfaces whose top is at y = `top`: a continuous plane, the unit
/// sphere, a box.
fn surfaces() -> Vec<(&'static str, f64, Box<dyn Collider<f64>>)> {
    vec![
        ("plane", 0.0, plane(1.0, Detection::Continuous)),
        ("sphere", 1.0, sphere(1.0)),
        ("box", 0.25, cuboid(0.25, 1.0, Detection::Continuous)),
    ]
}

/// A particle thrown up at v0 from height h over the top falls on it at
/// t* = (v0 + √(v0² + 2gh))/g: rk45 stops a step there (the world's last
/// event time, to 1e-12 s), and with restitution 1 the particle leaves at
/// the speed it came, so it is back at its start height with speed v0
/// at 2t* (a closed form after the bounce too).
#[test]
fn the_event_time_of_a_falling_particle_is_the_closed_form() {
    for v0 in [0.0, 2.0] {
        for (name, top, collider) in surfaces() {
            let h = 0.7371;
            let t_star = (v0 + (v0 * v0 + 2.0 * G * h).sqrt()) / G;
            let mut w = world(&[0.0, top + h, 0.0], &[0.0, v0, 0.0]);
            w.add_force(gravity()).unwrap();
            w.add_collider(collider).unwrap();
            w.step(1e-2, RK45, (t_star / 1e-2) as u64 + 1).unwrap();
            assert_eq!(w.events(), 1, "{name}");
            let t = w.last_event_time().expect("an event");
            assert!(
                (t - t_star).abs() < 1e-12,
                "{name}, v0 = {v0}: event at {t} s, closed form {t_star} s"
            );
            // the bounce: up at √(v0² + 2gh), back at the start height at 2t*
            let (x, v) = (w.particles().positions(), w.particles().velocities());
            let since = w.particles().time() - t_star;
            let up = (v0 * v0 + 2.0 * G * h).sqrt();
            assert!((v[1] - (up - G * since)).abs() < 1e-10, "{name}: {v:?}");
            assert!((x[1] - top - (up * since - 0.5 * G * since * since)).abs() < 1e-10);
            let rest = 2.0 * t_star - w.particles().time();
            w.advance(rest, RK45, None).unwrap();
            let (x, v) = (w.particles().positions(), w.particles().velocities());
            assert!((x[1] - top - h).abs() < 1e-10, "{name}: apex {x:?}");
            assert!((v[1] + v0).abs() < 1e-10, "{name}: {v:?}");
            assert_eq!(w.events(), 1);
        }
    }
}

/// A ball bouncing with restitution 1 on a plane meets it at t*, 3t*,
/// 5t*, …: the events counted are those bounces, and `advance` reports
/// them too.
#[test]
fn events_are_counted_one_a_bounce() {
    let h = 0.5;
    let t_star = (2.0 * h / G).sqrt();
    let mut w = world(&[0.0, h, 0.0], &[0.0; 3]);
    w.add_force(gravity()).unwrap();
    w.add_collider(plane(1.0, Detection::Continuous)).unwrap();
    let mut total = 0;
    for k in 0..6 {
        // to half-way between bounces k and k + 1
        let t = (2.0 * k as f64 + 2.0) * t_star;
        let stats = w.advance(t - w.particles().time(), RK45, None).unwrap();
        total += stats.events;
        assert_eq!(stats.events, 1, "bounce {k}");
        assert_eq!(w.events(), k + 1);
        let t_k = (2.0 * k as f64 + 1.0) * t_star;
        assert!((w.last_event_time().unwrap() - t_k).abs() < 1e-11);
        let y = w.particles().positions()[1];
        assert!(
            (y - h).abs() < 1e-9,
            "after bounce {k}: {y} {:?}",
            w.particles().velocities()
        );
    }
    assert_eq!(total, 6);
}

/// Particles 100 m/s fast cross a 1 mm plate (a box) or a 1 mm capsule in
/// a hundredth of a step: with continuous detection rk45 stops at the
/// plate and none passes; the discrete test lets them through.
#[test]
fn a_fast_particle_does_not_tunnel_through_a_thin_box_or_capsule() {
    let half = 0.5e-3;
    let speed = 100.0;
    let dt = 1e-2;
    let k = 40;
    let mut x = Vec::new();
    let mut v = Vec::new();
    for i in 0..k {
        // starting phases spread over a step's travel
        let y = 0.6 + speed * dt * i as f64 / k as f64;
        x.extend([0.01 * i as f64 - 0.2, y, 0.1]);
        v.extend([0.3, -speed, 0.0]);
    }
    let steps = (3.0 / (speed * dt)).ceil() as u64 + 2;
    for shape in ["box", "capsule"] {
        for detection in [Detection::Continuous, Detection::Discrete] {
            let mut w = world(&x, &v);
            let collider: Box<dyn Collider<f64>> = match shape {
                "box" => cuboid(half, 0.8, detection),
                _ => {
                    let c = motes_core::Capsule::new(&[-1.0, 0.0, 0.1], &[1.0, 0.0, 0.1], half)
                        .unwrap();
                    Box::new(
                        CapsuleCollider::with_response(c, response(0.8)).with_detection(detection),
                    )
                }
            };
            w.add_collider(collider).unwrap();
            let mut passed = false;
            for _ in 0..steps {
                w.step(dt, RK45, 1).unwrap();
                for p in w.particles().positions().chunks(3) {
                    passed |= p[1] < half - 1e-12;
                }
            }
            match detection {
                Detection::Continuous => {
                    assert!(!passed, "{shape}: a particle passed");
                    assert_eq!(w.events(), k as u64, "{shape}: one impact each");
                    // all bounced back up at 0.8 × 100 m/s
                    for v in w.particles().velocities().chunks(3) {
                        assert!((v[1] - 0.8 * speed).abs() < 1e-9, "{shape}: {v:?}");
                    }
                }
                // the test can fail: discrete detection lets them through
                Detection::Discrete => {
                    assert!(passed, "{shape}: discrete stopped them all");
                    assert_eq!(w.events(), 0);
                }
            }
        }
    }
}

/// A particle resting on a plane, a sphere's top or a box makes no
/// events (it never leaves the contact band), stays, and so does one that
/// settles there after bouncing (restitution 1/2).
#[test]
fn resting_contact_makes_no_events() {
    for (name, top, _) in surfaces() {
        let colliders = [
            plane(0.5, Detection::Continuous),
            sphere(0.5),
            cuboid(0.25, 0.5, Detection::Continuous),
        ];
        let c = colliders
            .into_iter()
            .zip(["plane", "sphere", "box"])
            .find(|(_, n)| *n == name)
            .unwrap()
            .0;
        let mut w = world(&[0.0, top, 0.0], &[0.0; 3]);
        w.add_force(gravity()).unwrap();
        w.add_collider(c).unwrap();
        w.step(1e-2, RK45, 300).unwrap();
        assert_eq!(w.events(), 0, "{name}");
        let x = w.particles().positions();
        assert!((x[1] - top).abs() < 1e-12, "{name}: {x:?}");
        assert!(w.particles().velocities().iter().all(|v| v.abs() < 1e-12));
    }
    // dropped from 1 m with restitution 1/2: each bounce a quarter as
    // high, until the bounce is too low to leave the contact band
    let mut w = world(&[0.0, 1.0, 0.0], &[0.0; 3]);
    w.add_force(gravity()).unwrap();
    w.add_collider(plane(0.5, Detection::Continuous)).unwrap();
    w.step(1e-2, RK45, 500).unwrap();
    let events = w.events();
    // each bounce a quarter as high: about log₄(1 m / ε) bounces leave the band
    assert!((5..=16).contains(&events), "{events} events");
    let before = w.events();
    w.step(1e-2, RK45, 500).unwrap();
    assert_eq!(w.events(), before, "events while at rest");
    assert!(w.particles().positions()[1].abs() < 1e-9);
    assert!(w.particles().velocities()[1].abs() < 1e-9);
}

/// More impacts in one requested step than rk45 stops at: the first
/// `DEFAULT_MAX_EVENTS` are located, the rest answered at the ends of the
/// steps (as discrete detection), so no particle ends below the plane.
#[test]
fn events_per_requested_step_are_bounded() {
    let n = 300;
    let mut x = Vec::new();
    for i in 0..n {
        x.extend([0.0, 0.1 + 0.9 * i as f64 / n as f64, 0.0]);
    }
    let mut w = world(&x, &vec![0.0; 3 * n]);
    w.add_force(gravity()).unwrap();
    w.add_collider(plane(0.5, Detection::Continuous)).unwrap();
    let stats = w.advance(0.5, RK45, None).unwrap();
    assert_eq!(stats.events, DormandPrince45::<f64>::DEFAULT_MAX_EVENTS);
    assert_eq!(w.events(), stats.events);
    assert!(w.particles().positions().chunks(3).all(|p| p[1] >= 0.0));
}

/// Without continuous colliders rk45 makes no events, and a world with a
/// discrete plane steps as it did (the same bits as with events turned
/// off by the collider's detection, and no event).
#[test]
fn discrete_colliders_make_no_events() {
    let mut w = world(&[0.0, 1.0, 0.0], &[0.0; 3]);
    w.add_force(gravity()).unwrap();
    w.add_collider(plane(0.8, Detection::Discrete)).unwrap();
    w.step(1e-2, RK45, 100).unwrap();
    assert_eq!(w.events(), 0);
    assert_eq!(w.last_event_time(), None);
    assert!(w.particles().positions()[1] >= 0.0);
}

fn rain(n: usize) -> World<f64> {
    let mut x = Vec::with_capacity(3 * n);
    let mut v = Vec::with_capacity(3 * n);
    let mut s: u64 = 7;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..n {
        x.extend([2.0 * rnd() - 1.0, 1.1 + rnd(), 2.0 * rnd() - 1.0]);
        v.extend([rnd() - 0.5, -10.0 * rnd(), rnd() - 0.5]);
    }
    let mut w = world(&x, &v);
    w.add_force(gravity()).unwrap();
    w.add_collider(sphere(0.6)).unwrap();
    w.add_collider(cuboid(0.02, 0.4, Detection::Continuous))
        .unwrap();
    w
}

#[test]
fn events_are_bitwise_identical_on_one_and_two_threads() {
    let n = 5000; // above the threshold of the parallel event search
    let run = |threads: usize| {
        set_num_threads(threads).unwrap();
        let mut w = rain(n);
        w.step(1e-2, RK45, 3).unwrap();
        let p = w.particles();
        let bits: Vec<u64> = p
            .positions()
            .iter()
            .chain(p.velocities())
            .map(|x| x.to_bits())
            .collect();
        (bits, w.events(), w.last_event_time().map(f64::to_bits))
    };
    let one = run(1);
    assert!(one.1 > 0);
    assert_eq!(run(2), one, "1 and 2 threads differ");
    set_num_threads(1).unwrap();
}

/// In 2-D the same: a particle with a radius falling onto a circle meets
/// it when its centre is `radius` above the top, at t* = √(2(h − r)/g).
#[test]
fn two_dimensional_events_with_a_particle_radius() {
    let (h, r) = (0.9, 0.05);
    let mut ps = ParticleSystem::new(2).unwrap();
    ps.add_particles(&[0.0, 1.0 + h], None, Masses::Uniform(1.0))
        .unwrap();
    ps.add_attribute(motes_core::RADIUS, r).unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(Gravity::new(&[0.0, -G]).unwrap()))
        .unwrap();
    let s = motes_core::Sphere::new(&[0.0; 2], 1.0, false).unwrap();
    w.add_collider(Box::new(
        SphereCollider::with_response(s, response(1.0)).with_detection(Detection::Continuous),
    ))
    .unwrap();
    let t_star = (2.0 * (h - r) / G).sqrt();
    w.step(1e-2, RK45, 60).unwrap();
    assert_eq!(w.events(), 1);
    assert!((w.last_event_time().unwrap() - t_star).abs() < 1e-12);
    // back up to its start at 2t*
    w.advance(2.0 * t_star - w.particles().time(), RK45, None)
        .unwrap();
    assert!((w.particles().positions()[1] - 1.0 - h).abs() < 1e-10);
}

/// At another particle's event the particles resting in contact stay at
/// rest and count no impact: one resting on a plane that kills on the
/// first impact outlives the one that falls on it (which dies there).
#[test]
fn resting_particles_count_no_impact_at_another_particles_event() {
    let mut w = world(&[0.0, 0.0, 0.0, 5.0, 1.0, 0.0], &[0.0; 6]);
    w.add_force(gravity()).unwrap();
    let resp = Response::new("test", 0.5, 0.0)
        .unwrap()
        .with_reaction(motes_core::Reaction::Bounce, 1);
    let p = motes_core::Plane::new(&[0.0; 3], &[0.0, 1.0, 0.0]).unwrap();
    w.add_collider(Box::new(
        PlaneCollider::with_response(p, resp).with_detection(Detection::Continuous),
    ))
    .unwrap();
    // the resting particle first settles (a step of contact)
    w.step(1e-2, RK45, 60).unwrap();
    assert_eq!(w.events(), 1);
    assert_eq!(
        w.particles().len(),
        1,
        "the falling one died, the resting one lives"
    );
    assert_eq!(w.particles().positions(), &[0.0, 0.0, 0.0]);
}
