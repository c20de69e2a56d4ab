//! Hit attributes: colliders with `record_hits` write each particle's last
//! hit (time, position, outward normal) and count its hits. Checked against
//! closed forms of straight-line motion, the bounce count of a particle
//! between two walls, runs without recording (the same motion, bit for
//! bit), and runs on one and two threads.

use motes_core::prelude::*;
use motes_core::{
    Detection, HIT_NORMAL, HIT_POSITION, HIT_TIME, HITS, Reaction, Response, Route, Shape,
    SphereCollider, set_num_threads,
};

const SE: IntegratorKind = IntegratorKind::SymplecticEuler;

fn world(dim: usize, x: &[f64], v: &[f64]) -> World<f64> {
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(x, Some(v), Masses::Uniform(1.0)).unwrap();
    World::new(ps)
}

fn response(restitution: f64) -> Response<f64> {
    Response::new("test", restitution, 0.0).unwrap()
}

fn plane(point: &[f64], normal: &[f64], detection: Detection, record: bool) -> PlaneCollider<f64> {
    PlaneCollider::new(point, normal, 1.0, 0.0)
        .unwrap()
        .with_detection(detection)
        .with_record_hits(record)
}

fn sphere(c: &[f64], r: f64, record: bool) -> SphereCollider<f64> {
    let s = motes_core::Sphere::new(c, r, false).unwrap();
    SphereCollider::with_response(s, response(1.0))
        .with_detection(Detection::Continuous)
        .with_record_hits(record)
}

/// `(hit_time, hit_position, hit_normal, hits)` of particle `i`.
fn record(w: &World<f64>, i: usize) -> (f64, Vec<f64>, Vec<f64>, f64) {
    let p = w.particles();
    let d = p.dim();
    (
        p.attribute(HIT_TIME).unwrap()[i],
        p.attribute(HIT_POSITION).unwrap()[i * d..(i + 1) * d].to_vec(),
        p.attribute(HIT_NORMAL).unwrap()[i * d..(i + 1) * d].to_vec(),
        p.attribute(HITS).unwrap()[i],
    )
}

#[test]
fn a_recording_collider_adds_the_hit_attributes_with_their_defaults() {
    for dim in [2, 3] {
        let mut w = world(dim, &vec![0.0; 2 * dim], &vec![0.0; 2 * dim]);
        let (point, normal) = (vec![0.0; dim], {
            let mut n = vec![0.0; dim];
            n[1] = 1.0;
            n
        });
        w.add_collider(Box::new(plane(&point, &normal, Detection::Discrete, false)))
            .unwrap();
        assert!(w.particles().attribute(HIT_TIME).is_none(), "not recording");
        assert_eq!(w.plan(SE).route, Route::Fused, "not recording: fused");
        w.add_collider(Box::new(plane(&point, &normal, Detection::Discrete, true)))
            .unwrap();
        let p = w.particles();
        assert_eq!(p.attribute(HIT_TIME).unwrap(), &[f64::NEG_INFINITY; 2]);
        assert_eq!(p.attribute_width(HIT_POSITION), Some(dim));
        assert_eq!(p.attribute_width(HIT_NORMAL), Some(dim));
        assert!(p.attribute(HIT_POSITION).unwrap().iter().all(|&x| x == 0.0));
        assert!(p.attribute(HIT_NORMAL).unwrap().iter().all(|&x| x == 0.0));
        assert_eq!(p.attribute(HITS).unwrap(), &[0.0; 2], "recording counts");
        assert_ne!(w.plan(SE).route, Route::Fused, "recording is not fused");
    }
}

#[test]
fn the_hit_time_of_straight_line_motion_is_the_closed_form() {
    // no forces: symplectic Euler moves each particle on the straight line
    // x0 + v t, so the impact is where that line meets the surface
    let dt = 7e-4; // no step ends at an impact
    let x0 = [0.3, 1.2345, -0.2];
    let v = [0.1, -2.5, 0.05];
    let at = |t: f64| -> [f64; 3] { std::array::from_fn(|c| x0[c] + v[c] * t) };
    // the plane y = 0.1
    let t_plane = (x0[1] - 0.1) / -v[1];
    // the ball of radius R about c: |x0 + v t − c| = R, the earlier root
    let (c, r) = ([0.25, -0.5, -0.1], 0.9);
    let m: [f64; 3] = std::array::from_fn(|k| x0[k] - c[k]);
    let (a, b, q) = (
        v.iter().map(|x| x * x).sum::<f64>(),
        m.iter().zip(&v).map(|(m, v)| m * v).sum::<f64>(),
        m.iter().map(|x| x * x).sum::<f64>() - r * r,
    );
    let t_sphere = (-b - (b * b - a * q).sqrt()) / a;
    for (name, collider, t_star, normal) in [
        (
            "plane",
            Box::new(plane(
                &[0.0, 0.1, 0.0],
                &[0.0, 1.0, 0.0],
                Detection::Continuous,
                true,
            )) as Box<dyn Collider<f64>>,
            t_plane,
            [0.0, 1.0, 0.0],
        ),
        ("sphere", Box::new(sphere(&c, r, true)), t_sphere, {
            let p = at(t_sphere);
            std::array::from_fn(|k| (p[k] - c[k]) / r)
        }),
    ] {
        let mut w = world(3, &x0, &v);
        w.add_collider(collider).unwrap();
        let steps = (t_star / dt).ceil() as u64 + 3;
        w.step(dt, SE, steps).unwrap();
        let (t, x, n, hits) = record(&w, 0);
        assert!(
            (t - t_star).abs() < 1e-12,
            "{name}: hit at {t} s, closed form {t_star} s"
        );
        let want = at(t_star);
        for k in 0..3 {
            assert!(
                (x[k] - want[k]).abs() < 1e-12,
                "{name}: hit at {x:?}, {want:?}"
            );
            assert!(
                (n[k] - normal[k]).abs() < 1e-12,
                "{name}: normal {n:?}, {normal:?}"
            );
        }
        let surface = if name == "plane" {
            x[1] - 0.1
        } else {
            x.iter()
                .zip(&c)
                .map(|(x, c)| (x - c) * (x - c))
                .sum::<f64>()
                .sqrt()
                - r
        };
        assert!(surface.abs() < 1e-12, "{name}: {surface} m off the surface");
        assert_eq!(hits, 1.0, "{name}: one bounce");
    }
}

#[test]
fn discrete_detection_records_the_end_of_the_step_on_the_surface() {
    let dt = 1e-3;
    let (h, u) = (0.1234, 3.0);
    let mut w = world(2, &[0.5, h], &[1.0, -u]);
    w.add_collider(Box::new(plane(
        &[0.0, 0.0],
        &[0.0, 1.0],
        Detection::Discrete,
        true,
    )))
    .unwrap();
    w.step(dt, SE, 100).unwrap();
    // the first step that ends at or below the plane: y0 − u dt k ≤ 0
    let k = (h / (u * dt)).ceil();
    let (t, x, n, hits) = record(&w, 0);
    assert!((t - k * dt).abs() < 1e-12, "hit at {t} s, end of step {k}");
    // projected onto the plane, where the step left it along x
    assert!(
        x[1].abs() < 1e-15 && (x[0] - (0.5 + k * dt)).abs() < 1e-12,
        "{x:?}"
    );
    assert_eq!(n, [0.0, 1.0]);
    assert_eq!(hits, 1.0);
}

#[test]
fn the_count_and_the_last_hit_of_a_particle_between_two_walls() {
    // a particle bouncing (restitution 1) between y = 0 and y = L at speed
    // u meets a wall at t1 = y0/u, then every L/u: by time T it has hit
    // ⌊(T − t1) u / L⌋ + 1 times, the last at t1 + (count − 1) L/u
    let (l, u, y0, dt, steps) = (0.37, 5.0, 0.21, 1e-3, 1000u64);
    let mut w = world(3, &[0.0, y0, 0.0], &[0.0, -u, 0.0]);
    for (p, n) in [
        ([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, l, 0.0], [0.0, -1.0, 0.0]),
    ] {
        w.add_collider(Box::new(plane(&p, &n, Detection::Continuous, true)))
            .unwrap();
    }
    w.step(dt, SE, steps).unwrap();
    let t_end = dt * steps as f64;
    let t1 = y0 / u;
    let count = ((t_end - t1) * u / l).floor() + 1.0;
    let last = t1 + (count - 1.0) * l / u;
    let (t, x, n, hits) = record(&w, 0);
    assert_eq!(hits, count, "bounces");
    assert!(
        (t - last).abs() < 1e-11,
        "last hit at {t} s, closed form {last} s"
    );
    // odd hits on the floor, even on the ceiling
    let (y, ny) = if count % 2.0 == 1.0 {
        (0.0, 1.0)
    } else {
        (l, -1.0)
    };
    assert!(
        (x[1] - y).abs() < 1e-12 && n == [0.0, ny, 0.0],
        "{x:?} {n:?}"
    );
}

#[test]
fn stick_and_kill_record_their_hit_and_resting_contact_records_none() {
    let dt = 1e-3;
    // stick under gravity: one hit, then resting on the plane, no more
    let mut w = world(3, &[0.0, 0.05, 0.0], &[0.0, -1.0, 0.0]);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    let r = response(0.5).with_reaction(Reaction::Stick, 0);
    let p = motes_core::Plane::new(&[0.0; 3], &[0.0, 1.0, 0.0]).unwrap();
    w.add_collider(Box::new(
        PlaneCollider::with_response(p, r)
            .with_detection(Detection::Continuous)
            .with_record_hits(true),
    ))
    .unwrap();
    w.step(dt, SE, 200).unwrap();
    let (t, x, n, hits) = record(&w, 0);
    assert_eq!(hits, 1.0, "one impact, then resting contact");
    assert!(t > 0.0 && t < 0.06, "{t}");
    assert!(x[1].abs() < 1e-12 && n == [0.0, 1.0, 0.0]);
    assert!(
        (w.particles().positions()[1] - x[1]).abs() < 1e-12,
        "it stayed where it stuck"
    );
    // a particle resting on a bouncing plane from the start is never hit
    let mut w = world(3, &[0.0; 3], &[0.0; 3]);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    w.add_collider(Box::new(plane(
        &[0.0; 3],
        &[0.0, 1.0, 0.0],
        Detection::Discrete,
        true,
    )))
    .unwrap();
    w.step(dt, SE, 100).unwrap();
    assert_eq!(record(&w, 0).0, f64::NEG_INFINITY);
    assert_eq!(record(&w, 0).3, 0.0);
    // kill: the particle is gone
    let mut w = world(
        3,
        &[0.0, 0.05, 0.0, 0.0, 5.0, 0.0],
        &[0.0, -1.0, 0.0, 0.0, 0.0, 0.0],
    );
    let r = response(0.5).with_reaction(Reaction::Kill, 0);
    let p = motes_core::Plane::new(&[0.0; 3], &[0.0, 1.0, 0.0]).unwrap();
    w.add_collider(Box::new(
        PlaneCollider::with_response(p, r)
            .with_detection(Detection::Continuous)
            .with_record_hits(true),
    ))
    .unwrap();
    w.step(dt, SE, 100).unwrap();
    assert_eq!(w.particles().len(), 1, "the one that hit died");
    assert_eq!(
        record(&w, 0).0,
        f64::NEG_INFINITY,
        "the survivor kept its row"
    );
}

/// A spray of `n` particles onto a plane, a sphere and a box.
fn rain(n: usize, record: bool, detection: Detection) -> World<f64> {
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
        x.extend([4.0 * rnd() - 2.0, 1.0 + rnd(), 4.0 * rnd() - 2.0]);
        v.extend([rnd() - 0.5, -10.0 * rnd(), rnd() - 0.5]);
    }
    let mut w = world(3, &x, &v);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    w.add_collider(Box::new(
        plane(&[0.0; 3], &[0.0, 1.0, 0.0], detection, record)
            .with_epsilon(1e-9)
            .unwrap(),
    ))
    .unwrap();
    let s = motes_core::Sphere::new(&[-0.5, 0.3, 0.0], 0.5, false).unwrap();
    w.add_collider(Box::new(
        SphereCollider::with_response(s, response(0.5))
            .with_detection(detection)
            .with_record_hits(record),
    ))
    .unwrap();
    let b = motes_core::OrientedBox::new(&[1.0, 0.2, 0.0], &[0.4, 0.2, 0.6], None).unwrap();
    w.add_collider(Box::new(
        motes_core::BoxCollider::with_response(b, response(0.3))
            .with_detection(detection)
            .with_record_hits(record),
    ))
    .unwrap();
    w
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|x| x.to_bits()).collect()
}

fn motion(w: &World<f64>) -> Vec<u64> {
    let p = w.particles();
    bits(&[p.positions(), p.velocities()].concat())
}

fn hit_bits(w: &World<f64>) -> Vec<u64> {
    let p = w.particles();
    [HIT_TIME, HIT_POSITION, HIT_NORMAL, HITS]
        .iter()
        .flat_map(|a| bits(p.attribute(a).unwrap()))
        .collect()
}

#[test]
fn recording_changes_no_bit_of_the_motion_and_is_the_same_on_two_threads() {
    let n = 10_000; // above the parallel threshold
    for detection in [Detection::Discrete, Detection::Continuous] {
        let run = |threads: usize, record: bool| {
            set_num_threads(threads).unwrap();
            let mut w = rain(n, record, detection);
            w.step(2e-3, SE, 150).unwrap();
            w
        };
        let plain = run(1, false);
        let one = run(1, true);
        let two = run(2, true);
        assert_eq!(
            motion(&one),
            motion(&plain),
            "{detection:?}: recording moved something"
        );
        assert_eq!(
            motion(&two),
            motion(&one),
            "{detection:?}: 1 and 2 threads differ"
        );
        assert_eq!(
            hit_bits(&two),
            hit_bits(&one),
            "{detection:?}: records differ"
        );
        let hit = one.particles().attribute(HIT_TIME).unwrap();
        let count = hit.iter().filter(|t| t.is_finite()).count();
        assert!(count > n / 10, "{detection:?}: only {count} hit");
        // every recorded hit is on the surface of the collider whose normal
        // it names, at a time within the run
        let p = one.particles();
        let (x, nm) = (
            p.attribute(HIT_POSITION).unwrap(),
            p.attribute(HIT_NORMAL).unwrap(),
        );
        let plane = motes_core::Plane::new(&[0.0; 3], &[0.0, 1.0, 0.0]).unwrap();
        let ball = motes_core::Sphere::new(&[-0.5, 0.3, 0.0], 0.5, false).unwrap();
        let cuboid =
            motes_core::OrientedBox::new(&[1.0, 0.2, 0.0], &[0.4, 0.2, 0.6], None).unwrap();
        for i in (0..n).filter(|&i| hit[i].is_finite()) {
            assert!(hit[i] > 0.0 && hit[i] <= 0.3 + 1e-12);
            let xi: [f64; 3] = x[3 * i..3 * i + 3].try_into().unwrap();
            let ni: [f64; 3] = nm[3 * i..3 * i + 3].try_into().unwrap();
            let len = ni.iter().map(|c| c * c).sum::<f64>().sqrt();
            assert!((len - 1.0).abs() < 1e-12, "particle {i}: |n| = {len}");
            // on the surface of a shape whose normal there is the one recorded
            let on = [
                (plane.signed_distance(&xi), Shape::normal(&plane, &xi)),
                (ball.signed_distance(&xi), Shape::normal(&ball, &xi)),
                (cuboid.signed_distance(&xi), Shape::normal(&cuboid, &xi)),
            ]
            .iter()
            .any(|(d, m)| d.abs() < 1e-9 && (0..3).all(|c| (m[c] - ni[c]).abs() < 1e-6));
            assert!(
                on,
                "particle {i}: hit at {xi:?} with normal {ni:?} is on no surface"
            );
        }
        // a resume from the middle of the run gives the same records
        set_num_threads(2).unwrap();
        let mut a = rain(n, true, detection);
        a.step(2e-3, SE, 70).unwrap();
        let mut b = rain(n, true, detection);
        b.set_state(a.state()).unwrap();
        b.step(2e-3, SE, 80).unwrap();
        assert_eq!(
            hit_bits(&b),
            hit_bits(&one),
            "{detection:?}: a resumed run differs"
        );
        set_num_threads(1).unwrap();
    }
}

#[test]
fn a_small_recording_system_on_the_solver_route_moves_as_the_fused_kernel() {
    // below the parallel threshold the recording system takes the Solver
    // route, the one without recording the fused kernel
    for detection in [Detection::Discrete, Detection::Continuous] {
        let run = |record: bool| {
            let mut w = rain(500, record, detection);
            let route = w.plan(SE).route;
            w.step(2e-3, SE, 150).unwrap();
            (route, motion(&w))
        };
        let (plain_route, plain) = run(false);
        let (route, recorded) = run(true);
        assert_eq!(route, Route::Solver);
        if detection == Detection::Discrete {
            assert_eq!(plain_route, Route::Fused);
        }
        assert_eq!(recorded, plain, "{detection:?}: recording moved something");
    }
}

#[test]
fn a_checkpoint_of_arrays_keeps_never_hit_and_refuses_nan() {
    let mut w = world(3, &[0.0, 1.0, 0.0], &[0.0; 3]);
    w.add_collider(Box::new(plane(
        &[0.0; 3],
        &[0.0, 1.0, 0.0],
        Detection::Discrete,
        true,
    )))
    .unwrap();
    let mut p = w.particles().clone();
    let columns = |t: f64| {
        vec![
            (HIT_TIME.to_owned(), 1, vec![t]),
            (HIT_POSITION.to_owned(), 3, vec![0.0; 3]),
            (HIT_NORMAL.to_owned(), 3, vec![0.0; 3]),
        ]
    };
    p.set_attributes(columns(f64::NEG_INFINITY)).unwrap();
    assert_eq!(p.attribute_default(HIT_TIME).unwrap(), &[f64::NEG_INFINITY]);
    assert!(p.set_attributes(columns(f64::NAN)).is_err());
    assert!(p.set_attributes(columns(f64::INFINITY)).is_err());
    let mut wide = columns(0.0);
    wide[1] = (HIT_POSITION.to_owned(), 2, vec![0.0; 2]);
    let e = p.set_attributes(wide).unwrap_err().to_string();
    assert!(e.contains("hit_position") && e.contains("width 3"), "{e}");
}
