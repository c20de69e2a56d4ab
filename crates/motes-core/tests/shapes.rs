//! The analytic colliders (sphere, box, capsule, cylinder) and continuous
//! detection against closed forms, conservation laws and the discrete test.

use motes_core::prelude::*;
use motes_core::{
    BoxCollider, CapsuleCollider, CylinderCollider, Detection, HITS, OrientedBox, Reaction,
    Response, Shape, SphereCollider, set_num_threads,
};

const G: f64 = 9.81;

fn world(dim: usize, x: &[f64], v: &[f64]) -> World<f64> {
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(x, Some(v), Masses::Uniform(1.0)).unwrap();
    World::new(ps)
}

fn gravity() -> Box<Gravity<f64>> {
    Box::new(Gravity::new(&[0.0, -G, 0.0]).unwrap())
}

fn response(restitution: f64, friction: f64) -> Response<f64> {
    Response::new("test", restitution, friction).unwrap()
}

fn sphere(c: &[f64], r: f64, inside: bool, e: f64, mu: f64) -> SphereCollider<f64> {
    let s = motes_core::Sphere::new(c, r, inside).unwrap();
    SphereCollider::with_response(s, response(e, mu)).with_detection(Detection::Continuous)
}

fn cuboid(c: &[f64], h: &[f64], q: Option<&[f64]>, e: f64, mu: f64) -> BoxCollider<f64> {
    let b = OrientedBox::new(c, h, q).unwrap();
    BoxCollider::with_response(b, response(e, mu)).with_detection(Detection::Continuous)
}

const SE: IntegratorKind = IntegratorKind::SymplecticEuler;

#[test]
fn reflection_off_a_sphere_obeys_the_law_of_reflection_and_restitution() {
    // a particle on the line y = b, heading +x at 1 m/s, meets the unit
    // sphere at x = −√(1 − b²), where the normal is (−√(1 − b²), b, 0)
    for e in [1.0, 0.6, 0.0] {
        for b in [0.0, 0.3, 0.7, 0.95] {
            let mut w = world(3, &[-2.0, b, 0.0], &[1.0, 0.0, 0.0]);
            w.add_collider(Box::new(sphere(&[0.0; 3], 1.0, false, e, 0.0)))
                .unwrap();
            w.step(0.01, SE, 200).unwrap();
            let n = [-(1.0f64 - b * b).sqrt(), b, 0.0];
            let v = w.particles().velocities();
            // v' = v − (1 + e)(v·N)N
            let vn = n[0];
            let want = [1.0 - (1.0 + e) * vn * n[0], -(1.0 + e) * vn * n[1], 0.0];
            for c in 0..3 {
                assert!(
                    (v[c] - want[c]).abs() < 1e-12,
                    "e = {e}, b = {b}: v = {v:?}, closed form {want:?}"
                );
            }
            // outgoing normal speed = e × incoming; tangential speed kept
            let out_n = v[0] * n[0] + v[1] * n[1];
            assert!((out_n - e * (-vn)).abs() < 1e-12, "e = {e}, b = {b}");
            if e == 1.0 {
                // the law of reflection: the same angle with the normal
                let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
                assert!((speed - 1.0).abs() < 1e-12);
                assert!(((out_n / speed).acos() - (-vn).acos()).abs() < 1e-9);
            }
            // never inside
            let x = w.particles().positions();
            assert!((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() >= 1.0 - 1e-12);
        }
    }
}

#[test]
fn sliding_down_an_inclined_box_face_accelerates_at_g_sin_minus_mu_cos() {
    for (theta_deg, mu) in [(20.0f64, 0.2), (35.0, 0.5), (30.0, 0.0)] {
        let theta = theta_deg.to_radians();
        // a box turned by θ about z, its top face through the origin
        let q = [(theta / 2.0).cos(), 0.0, 0.0, (theta / 2.0).sin()];
        let n = [-theta.sin(), theta.cos(), 0.0];
        let h = 0.5;
        let c = [-h * n[0], -h * n[1], 0.0];
        let mut w = world(3, &[0.0; 3], &[0.0; 3]);
        w.add_force(gravity()).unwrap();
        let b = cuboid(&c, &[50.0, h, 50.0], Some(&q), 0.5, mu);
        let shape = *b.shape();
        w.add_collider(Box::new(b)).unwrap();
        let (dt, steps) = (1e-3, 1000);
        w.step(dt, SE, steps).unwrap();
        let a = G * (theta.sin() - mu * theta.cos());
        let v = w.particles().velocities();
        // downhill: −(cos θ, sin θ, 0)
        let along = -(v[0] * theta.cos() + v[1] * theta.sin());
        let want = a * dt * steps as f64;
        assert!(
            (along - want).abs() <= 1e-9 * want,
            "θ = {theta_deg}°, μ = {mu}: {along} m/s, closed form {want}"
        );
        let across = v[0] * n[0] + v[1] * n[1];
        assert!(across.abs() < 1e-12, "it left the face at {across} m/s");
        let x: [f64; 3] = w.particles().positions().try_into().unwrap();
        assert!(shape.signed_distance(&x).abs() < 1e-9);
        // the distance of uniform acceleration, to first order in dt
        let s = -(x[0] * theta.cos() + x[1] * theta.sin());
        let t = dt * steps as f64;
        assert!((s - 0.5 * a * t * t).abs() < 2.0 * a * t * dt, "{s}");
    }
}

#[test]
fn restitution_one_conserves_energy_over_ten_thousand_bounces_inside_a_sphere() {
    let v0 = [613.0, -291.0, 377.0];
    let mut w = world(3, &[0.1, 0.2, -0.05], &v0);
    let c = sphere(&[0.0; 3], 1.0, true, 1.0, 0.0);
    let mut r = *c.response();
    r = r.with_reaction(Reaction::Bounce, 1_000_000_000); // counts the bounces
    let s = motes_core::Sphere::new(&[0.0; 3], 1.0, true).unwrap();
    w.add_collider(Box::new(
        SphereCollider::with_response(s, r).with_detection(Detection::Continuous),
    ))
    .unwrap();
    let e0 = w.kinetic_energy();
    let mut max_r: f64 = 0.0;
    for _ in 0..300 {
        w.step(1e-3, SE, 100).unwrap();
        let x = w.particles().positions();
        max_r = max_r.max((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt());
    }
    let hits = w.particles().attribute(HITS).unwrap()[0];
    assert!(hits >= 1e4, "only {hits} bounces");
    let e1 = w.kinetic_energy();
    assert!(
        ((e1 - e0) / e0).abs() < 1e-9,
        "energy {e0} → {e1} over {hits} bounces"
    );
    assert!(max_r <= 1.0 + 1e-12, "left the sphere: r = {max_r}");
}

#[test]
fn a_particle_resting_on_a_spheres_top_stays() {
    for detection in [Detection::Continuous, Detection::Discrete] {
        let mut w = world(3, &[0.0, 1.0, 0.0], &[0.0; 3]);
        w.add_force(gravity()).unwrap();
        let s = motes_core::Sphere::new(&[0.0; 3], 1.0, false).unwrap();
        let c = SphereCollider::with_response(s, response(0.5, 0.3)).with_detection(detection);
        w.add_collider(Box::new(c)).unwrap();
        w.step(1e-3, SE, 2000).unwrap();
        let x = w.particles().positions();
        let v = w.particles().velocities();
        assert!(
            (x[1] - 1.0).abs() < 1e-12 && x[0] == 0.0 && x[2] == 0.0,
            "{detection:?}: moved to {x:?}"
        );
        assert!(v.iter().all(|v| v.abs() < 1e-12), "{detection:?}: {v:?}");
    }
}

#[test]
fn a_fast_particle_never_passes_a_thin_box_plate() {
    // a 1 mm plate; discrete detection misses a particle moving more than
    // its thickness in a step: 1e-3 / dt m/s
    let half = 0.5e-3;
    for dt in [1e-2, 1e-3, 1.7e-4, 3.3e-5] {
        let speed = 100.0 * 1e-3 / dt;
        let k = 40;
        let mut x = Vec::new();
        let mut v = Vec::new();
        for i in 0..k {
            // starting phases spread over a step's travel
            let y = 0.6 + speed * dt * i as f64 / k as f64;
            x.extend([0.01 * i as f64 - 0.2, y, 0.1]);
            v.extend([0.3, -speed, -0.2]);
        }
        let steps = (3.0 / (speed * dt)).ceil() as u64 + 2;
        for detection in [Detection::Continuous, Detection::Discrete] {
            let mut w = world(3, &x, &v);
            let b = cuboid(&[0.0; 3], &[1.0, half, 1.0], None, 0.8, 0.1).with_detection(detection);
            w.add_collider(Box::new(b)).unwrap();
            let mut passed = false;
            for _ in 0..steps {
                w.step(dt, SE, 1).unwrap();
                for p in w.particles().positions().chunks(3) {
                    passed |= p[1] < half - 1e-12;
                }
            }
            match detection {
                Detection::Continuous => assert!(!passed, "dt = {dt}: a particle passed"),
                // the test can fail: discrete detection lets them through
                Detection::Discrete => assert!(passed, "dt = {dt}: discrete stopped them all"),
            }
        }
    }
}

#[test]
fn the_time_of_impact_of_a_falling_particle_is_the_closed_form() {
    // symplectic Euler from rest at height y0 (above the surface) moves on
    // the polyline y_k = y0 − g dt² k (k + 1) / 2; the impact is where the
    // segment of step k crosses the surface. With restitution 1 the
    // particle leaves with speed |v_{k+1}| and is at (t_{k+1} − t*) |v| at
    // the end of the step: the time of impact t* read back from it.
    let dt = 1e-3;
    for (name, top, collider) in [
        (
            "sphere",
            1.0,
            Box::new(sphere(&[0.0; 3], 1.0, false, 1.0, 0.0)) as Box<dyn Collider<f64>>,
        ),
        (
            "box",
            0.25,
            Box::new(cuboid(&[0.0; 3], &[1.0, 0.25, 1.0], None, 1.0, 0.0)),
        ),
    ] {
        let y0 = top + 0.7371;
        let h = y0 - top;
        let y = |k: f64| h - G * dt * dt * k * (k + 1.0) / 2.0;
        // the first step that ends below the surface (k from the quadratic)
        let mut k = ((-1.0 + (1.0 + 8.0 * h / (G * dt * dt)).sqrt()) / 2.0).floor() - 1.0;
        while y(k + 1.0) > 0.0 {
            k += 1.0;
        }
        let t_star = dt * (k + y(k) / (y(k) - y(k + 1.0)));
        let mut w = world(3, &[0.0, y0, 0.0], &[0.0; 3]);
        w.add_force(gravity()).unwrap();
        w.add_collider(collider).unwrap();
        w.step(dt, SE, k as u64 + 1).unwrap();
        let vy = w.particles().velocities()[1];
        let above = w.particles().positions()[1] - top;
        assert!((vy - G * dt * (k + 1.0)).abs() < 1e-12, "{name}: {vy}");
        let t_hit = dt * (k + 1.0) - above / vy;
        assert!(
            (t_hit - t_star).abs() < 1e-12,
            "{name}: impact at {t_hit} s, closed form {t_star} s"
        );
    }
}

/// A spray over a sphere, a box, a capsule and a cylinder, enough particles
/// for the parallel path.
fn rain(n: usize) -> World<f64> {
    let mut x = Vec::with_capacity(3 * n);
    let mut v = Vec::with_capacity(3 * n);
    let mut s: u64 = 99;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..n {
        x.extend([4.0 * rnd() - 2.0, 1.5 + rnd(), 4.0 * rnd() - 2.0]);
        v.extend([rnd() - 0.5, -20.0 * rnd(), rnd() - 0.5]);
    }
    let mut w = world(3, &x, &v);
    w.add_force(gravity()).unwrap();
    w.add_collider(Box::new(sphere(&[-1.0, 0.0, 0.0], 0.8, false, 0.6, 0.2)))
        .unwrap();
    let q = [0.9238795325112867, 0.0, 0.3826834323650898, 0.0];
    w.add_collider(Box::new(cuboid(
        &[1.0, 0.0, 0.0],
        &[0.5, 0.3, 0.7],
        Some(&q),
        0.4,
        0.5,
    )))
    .unwrap();
    let cap = motes_core::Capsule::new(&[-2.0, 0.2, 1.0], &[2.0, 0.4, 1.2], 0.2).unwrap();
    w.add_collider(Box::new(
        CapsuleCollider::with_response(cap, response(0.5, 0.1))
            .with_detection(Detection::Continuous),
    ))
    .unwrap();
    let cyl = motes_core::Cylinder::new(&[0.0, -0.5, -1.2], &[0.0, 0.6, -1.2], 0.4).unwrap();
    w.add_collider(Box::new(
        CylinderCollider::with_response(cyl, response(0.7, 0.0).with_reaction(Reaction::Slide, 0))
            .with_detection(Detection::Continuous),
    ))
    .unwrap();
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
fn shapes_are_bitwise_identical_across_threads_and_after_a_resume() {
    let n = 10_000; // above the parallel threshold
    let run = |threads: usize| {
        set_num_threads(threads).unwrap();
        let mut w = rain(n);
        w.step(2e-3, SE, 100).unwrap();
        bits(&w)
    };
    let one = run(1);
    assert_eq!(run(2), one, "1 and 2 threads differ");
    // a resume: the state after 40 steps into a fresh world, then 60 more
    set_num_threads(2).unwrap();
    let mut a = rain(n);
    a.step(2e-3, SE, 40).unwrap();
    let state = a.state();
    let mut b = rain(n);
    b.set_state(state).unwrap();
    b.step(2e-3, SE, 60).unwrap();
    assert_eq!(bits(&b), one, "a resumed run differs");
    set_num_threads(1).unwrap();
}

#[test]
fn continuous_colliders_fuse_with_the_bits_of_the_unfused_routes() {
    // the fused kernel keeps each block's start positions in its scratch
    let mut w = rain(10);
    assert_eq!(w.plan(SE).route, motes_core::Route::Fused);
    for n in [300, 10_000] {
        let run = |fused: bool| {
            let mut w = rain(n);
            w.set_fused(fused);
            assert_eq!(w.plan(SE).route == motes_core::Route::Fused, fused);
            w.step(2e-3, SE, 100).unwrap();
            bits(&w)
        };
        assert_eq!(run(true), run(false), "{n} particles");
    }
    let mut w = world(3, &[0.0; 3], &[0.0; 3]);
    let s = motes_core::Sphere::new(&[0.0, -2.0, 0.0], 1.0, false).unwrap();
    w.add_collider(Box::new(SphereCollider::with_response(
        s,
        response(0.5, 0.0),
    )))
    .unwrap();
    assert_eq!(w.plan(SE).route, motes_core::Route::Fused, "discrete fuses");
}

#[test]
fn a_shared_broad_phase_sees_where_an_earlier_collider_sent_a_particle() {
    // particles at x = 0 heading +x at 10 m/s, one step of 0.1 s: the
    // wall (a box whose face is x = 0.1 − r) sends each back after a
    // tenth of the step, so it ends near x = −0.8, far from the segment
    // it started the step on; the box behind it (x ∈ [−0.9, −0.5]),
    // later in the list and discrete, must still find it there and put
    // it on its nearer face, x = −0.9 − r. The fused kernel's broad phase
    // tests boxes filled once a step for all colliders, which the wall
    // must grow to where it left each particle; the unfused routes test
    // the rows themselves.
    let pad = |a: [f64; 3], dim: usize| a[..dim].to_vec();
    for dim in [2usize, 3] {
        let n = 300;
        let mut x = Vec::new();
        let mut v = Vec::new();
        for i in 0..n {
            x.extend(pad([0.0, -0.5 + i as f64 / n as f64, 0.0], dim));
            v.extend(pad([10.0, 0.0, 0.0], dim));
        }
        for r in [0.0, 0.01] {
            let run = |fused: bool| {
                let mut ps = ParticleSystem::new(dim).unwrap();
                ps.add_particles(&x, Some(&v), Masses::Uniform(1.0))
                    .unwrap();
                if r > 0.0 {
                    ps.add_attribute(motes_core::RADIUS, r).unwrap();
                }
                let mut w = World::new(ps);
                let wall = cuboid(
                    &pad([0.6, 0.0, 0.0], dim),
                    &pad([0.5, 1.0, 1.0], dim),
                    None,
                    1.0,
                    0.0,
                );
                w.add_collider(Box::new(wall)).unwrap();
                let behind = OrientedBox::new(
                    &pad([-0.7, 0.0, 0.0], dim),
                    &pad([0.2, 1.0, 1.0], dim),
                    None,
                )
                .unwrap();
                w.add_collider(Box::new(BoxCollider::with_response(
                    behind,
                    response(0.0, 0.0),
                )))
                .unwrap();
                w.set_fused(fused);
                assert_eq!(w.plan(SE).route == motes_core::Route::Fused, fused);
                w.step(0.1, SE, 1).unwrap();
                (bits(&w), w.particles().positions().to_vec())
            };
            let (fused, xf) = run(true);
            assert_eq!(fused, run(false).0, "{dim}-D, r = {r}: the routes differ");
            for row in xf.chunks(dim) {
                assert!(
                    (row[0] - (-0.9 - r)).abs() < 1e-9,
                    "{dim}-D, r = {r}: ends at {row:?}"
                );
            }
        }
    }
}

#[test]
fn slide_removes_the_normal_velocity_and_keeps_friction() {
    // onto the top of a box at (2, −3, 0) m/s: v_N = 3 removed, the
    // tangential 2 m/s slowed by μ Δv_N
    let mu = 0.1;
    let mut w = world(3, &[0.0, 0.0105, 0.0], &[2.0, -3.0, 0.0]);
    let b = cuboid(&[0.0, -1.0, 0.0], &[5.0, 1.0, 5.0], None, 0.9, mu);
    let b = BoxCollider::with_response(*b.shape(), b.response().with_reaction(Reaction::Slide, 0))
        .with_detection(Detection::Continuous);
    w.add_collider(Box::new(b)).unwrap();
    w.step(1e-2, SE, 1).unwrap();
    let v = w.particles().velocities();
    assert!((v[0] - (2.0 - mu * 3.0)).abs() < 1e-12, "{v:?}");
    assert_eq!(v[1], 0.0);
    assert!(w.particles().positions()[1].abs() < 1e-12);
}

#[test]
fn two_dimensional_shapes_are_circle_rectangle_stadium_and_rectangle() {
    // a particle dropped on each comes to rest on its top, at the height
    // the 2-D figure has there
    let q = [(0.25f64).cos(), 0.0, 0.0, (0.25f64).sin()]; // 0.5 rad about z
    let cases: Vec<(Box<dyn Collider<f64>>, f64)> = vec![
        (Box::new(sphere(&[0.0, 0.0], 0.5, false, 0.3, 0.0)), 0.5),
        (
            Box::new(cuboid(&[0.0, 0.0], &[0.5, 0.2], None, 0.3, 0.0)),
            0.2,
        ),
        (
            Box::new(
                CapsuleCollider::with_response(
                    motes_core::Capsule::new(&[-1.0, 0.0], &[1.0, 0.0], 0.25).unwrap(),
                    response(0.3, 0.0),
                )
                .with_detection(Detection::Continuous),
            ),
            0.25,
        ),
        (
            Box::new(
                CylinderCollider::with_response(
                    motes_core::Cylinder::new(&[0.0, -0.3], &[0.0, 0.3], 0.4).unwrap(),
                    response(0.3, 0.0),
                )
                .with_detection(Detection::Continuous),
            ),
            0.3,
        ),
    ];
    for (i, (c, top)) in cases.into_iter().enumerate() {
        let mut w = world(2, &[0.0, 1.0], &[0.0, 0.0]);
        w.add_force(Box::new(Gravity::new(&[0.0, -G]).unwrap()))
            .unwrap();
        w.add_collider(c).unwrap();
        w.step(1e-3, SE, 4000).unwrap();
        let y = w.particles().positions()[1];
        assert!((y - top).abs() < 1e-9, "shape {i}: rests at {y}, top {top}");
    }
    // a rectangle turned about z is fine; about another axis is refused
    assert!(OrientedBox::new(&[0.0, 0.0], &[1.0, 1.0], Some(&q)).is_ok());
    let e = OrientedBox::new(&[0.0, 0.0], &[1.0, 1.0], Some(&[0.0, 1.0, 0.0, 0.0])).unwrap_err();
    assert!(e.to_string().contains("Box rotation"), "{e}");
}

#[test]
fn bad_shapes_are_refused_with_the_parameter_named() {
    use motes_core::{Capsule, Cylinder, Sphere};
    let cases: Vec<(Result<(), MotesError>, &str)> = vec![
        (
            Sphere::new(&[0.0; 3], -1.0, false).map(drop),
            "Sphere radius",
        ),
        (
            Sphere::new(&[0.0; 3], 0.0, false).map(drop),
            "Sphere radius",
        ),
        (
            Sphere::new(&[0.0; 3], f64::NAN, false).map(drop),
            "Sphere radius",
        ),
        (
            OrientedBox::new(&[0.0; 3], &[1.0, 0.0, 1.0], None).map(drop),
            "Box half_extents",
        ),
        (
            OrientedBox::new(&[0.0; 3], &[1.0, 1.0], None).map(drop),
            "Box half_extents",
        ),
        (
            OrientedBox::new(&[0.0; 3], &[1.0; 3], Some(&[0.0; 4])).map(drop),
            "Box rotation",
        ),
        (
            OrientedBox::new(&[0.0; 3], &[1.0; 3], Some(&[1.0, 0.1, 0.0, 0.0])).map(drop),
            "Box rotation",
        ),
        (
            OrientedBox::new(&[0.0; 3], &[1.0; 3], Some(&[1.0, 0.0, 0.0])).map(drop),
            "Box rotation",
        ),
        (
            Capsule::new(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0], 0.5).map(drop),
            "Capsule b",
        ),
        (
            Capsule::new(&[0.0; 3], &[1.0, 0.0, 0.0], -0.5).map(drop),
            "Capsule radius",
        ),
        (
            Cylinder::new(&[0.0; 3], &[0.0; 3], 0.5).map(drop),
            "Cylinder b",
        ),
        (
            Reaction::from_name("bounc").map(drop),
            "must be 'bounce', 'stick', 'kill' or 'slide'",
        ),
        (Detection::from_name("swept").map(drop), "detection"),
    ];
    for (i, (r, what)) in cases.into_iter().enumerate() {
        let e = r.expect_err(&format!("case {i} ({what}) was accepted"));
        assert!(e.to_string().contains(what), "case {i}: {e}");
    }
    // through the declarations, as scenes and Python make them
    let kind = motes_core::kinds::collider_kind("sphere").unwrap();
    use motes_core::kinds::{Params, Value};
    let p = Params::new(
        kind.spec,
        vec![
            ("center".into(), Value::Numbers(vec![0.0; 3])),
            ("radius".into(), Value::Number(1.0)),
            ("response".into(), Value::Choice("melt".into())),
        ],
    );
    assert!(p.unwrap_err().to_string().contains("response"));
}
