//! Moving colliders against closed forms and Galilean invariance, in both
//! float types and both dimensions.

use motes_core::prelude::*;
use motes_core::{
    BoxCollider, Detection, Motion, OrientedBox, Response, SphereCollider, set_num_threads,
};

const SE: IntegratorKind = IntegratorKind::SymplecticEuler;

fn world<T: motes_core::Real>(dim: usize, x: &[T], v: &[T]) -> World<T> {
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(x, Some(v), Masses::Uniform(T::one()))
        .unwrap();
    World::new(ps)
}

#[test]
fn a_paddle_at_speed_u_throws_a_resting_particle_at_one_plus_e_times_u() {
    for dim in [2, 3] {
        for e in [0.0, 0.3, 1.0] {
            for detection in [Detection::Continuous, Detection::Discrete] {
                let u = 3.0;
                let mut x = vec![0.0; dim];
                x[0] = 0.5;
                let mut w = world::<f64>(dim, &x, &vec![0.0; dim]);
                let c = vec![0.0; dim];
                let h: Vec<f64> = (0..dim).map(|i| if i == 0 { 0.05 } else { 1.0 }).collect();
                let mut vel = vec![0.0; dim];
                vel[0] = u;
                let shape = OrientedBox::new(&c, &h, None).unwrap();
                let motion = Motion::velocity("Box", dim, [0.0; 3], &vel, &[0.0; 3]).unwrap();
                let b = BoxCollider::with_response(shape, Response::new("Box", e, 0.0).unwrap())
                    .with_detection(detection)
                    .with_motion(Some(motion));
                w.add_collider(Box::new(b)).unwrap();
                w.step(1e-3, SE, 500).unwrap();
                let v = w.particles().velocities();
                assert!(
                    (v[0] - (1.0 + e) * u).abs() < 1e-12,
                    "dim {dim}, e = {e}, {detection:?}: {v:?}"
                );
            }
        }
    }
}

/// The sphere moving up at 2 m/s into a particle above it, against the
/// particle moving down at 2 m/s onto the sphere at rest (gravity,
/// restitution and friction in both): `(time, x − u t, v − u)` of the
/// first and `(time, x, v)` of the second.
#[allow(clippy::type_complexity)]
fn galilean<T: motes_core::Real>() -> ((T, Vec<T>, Vec<T>), (T, Vec<T>, Vec<T>)) {
    let u = [T::zero(), T::lit(2.0), T::zero()];
    let x0 = [T::lit(0.2), T::lit(1.5), T::lit(0.1)];
    let run = |moving: bool| {
        let v0 = if moving {
            [T::zero(); 3]
        } else {
            u.map(|c| -c)
        };
        let mut w = world::<T>(3, &x0, &v0);
        w.add_force(Box::new(
            Gravity::new(&[T::zero(), T::lit(-9.81), T::zero()]).unwrap(),
        ))
        .unwrap();
        let shape = motes_core::Sphere::new(&[T::zero(); 3], T::lit(0.4), false).unwrap();
        let response = Response::new("Sphere", T::lit(0.8), T::lit(0.2)).unwrap();
        let mut c =
            SphereCollider::with_response(shape, response).with_detection(Detection::Continuous);
        if moving {
            c = c.with_motion(Some(
                Motion::velocity("Sphere", 3, [0.0; 3], &[0.0, 2.0, 0.0], &[0.0; 3]).unwrap(),
            ));
        }
        w.add_collider(Box::new(c)).unwrap();
        w.step(T::lit(1e-3), SE, 800).unwrap();
        let t = w.particles().time();
        let mut x = w.particles().positions().to_vec();
        let mut v = w.particles().velocities().to_vec();
        if moving {
            for c in 0..3 {
                x[c] -= u[c] * t;
                v[c] -= u[c];
            }
        }
        (t, x, v)
    };
    (run(true), run(false))
}

#[test]
fn a_moving_sphere_meets_a_particle_as_a_particle_meets_a_sphere_at_rest() {
    let ((_, xm, vm), (_, xs, vs)) = galilean::<f64>();
    for c in 0..3 {
        assert!((xm[c] - xs[c]).abs() < 1e-11, "{xm:?} {xs:?}");
        assert!((vm[c] - vs[c]).abs() < 1e-11, "{vm:?} {vs:?}");
    }
    // it bounced off to the side (the normal was oblique); falling alone it
    // would move straight down
    assert!(vs[0] > 0.5, "{vs:?}");
    // in f32, to its rounding over the run
    let ((_, xm, vm), (_, xs, vs)) = galilean::<f32>();
    for c in 0..3 {
        assert!((xm[c] - xs[c]).abs() < 1e-4, "{xm:?} {xs:?}");
        assert!((vm[c] - vs[c]).abs() < 1e-4, "{vm:?} {vs:?}");
    }
}

#[test]
fn a_spinning_collider_gives_the_same_bits_on_one_and_two_threads() {
    let n = 4_000;
    let mut x = Vec::with_capacity(3 * n);
    for i in 0..n {
        let f = i as f64 / n as f64;
        x.extend([
            1.6 * ((f * 7919.0).fract() - 0.5),
            0.5 + (f * 104729.0).fract(),
            0.4 * ((f * 1299709.0).fract() - 0.5),
        ]);
    }
    let run = |threads: usize| {
        set_num_threads(threads).unwrap();
        let mut w = world::<f64>(3, &x, &vec![0.0; 3 * n]);
        w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
            .unwrap();
        let shape = OrientedBox::new(&[0.0, 1.0, 0.0], &[0.7, 0.03, 0.25], None).unwrap();
        let c = BoxCollider::with_response(shape, Response::new("Box", 0.4, 0.2).unwrap())
            .with_detection(Detection::Continuous)
            .with_motion(Some(
                Motion::velocity("Box", 3, [0.0, 1.0, 0.0], &[0.0; 3], &[0.0, 0.0, -5.0]).unwrap(),
            ));
        w.add_collider(Box::new(c)).unwrap();
        w.step(1e-3, SE, 200).unwrap();
        (
            w.particles().positions().to_vec(),
            w.particles().velocities().to_vec(),
        )
    };
    let one = run(1);
    let two = run(2);
    assert!(one == two);
}

/// `Collider::placement`, which bakes store per frame, is the motion's
/// pose: a box turning at ω about z through its centre and drifting at u
/// is at c₀ + u t, turned by (cos(ωt/2), 0, 0, sin(ωt/2)) (closed form);
/// one at rest is at its centre, not turned.
#[test]
fn placement_is_the_closed_form_pose_of_the_motion() {
    let center = [0.5, 1.0, -0.25];
    let shape = OrientedBox::new(&center, &[0.7, 0.03, 0.2], None).unwrap();
    let response = Response::new("Box", 0.5, 0.0).unwrap();
    let still = BoxCollider::with_response(shape, response);
    let (u, w) = ([0.3, 0.0, -0.1], -4.0);
    let moving = BoxCollider::with_response(shape, response).with_motion(Some(
        Motion::velocity("Box", 3, center, &u, &[0.0, 0.0, w]).unwrap(),
    ));
    for t in [0.0, 0.1, 0.37, 2.5] {
        let p = Collider::<f64>::placement(&moving, t);
        assert_eq!(p.origin, center);
        for c in 0..3 {
            assert!((p.position[c] - (center[c] + u[c] * t)).abs() < 1e-15);
        }
        let half = 0.5 * w * t;
        let q = [half.cos(), 0.0, 0.0, half.sin()];
        for (got, want) in p.rotation.iter().zip(q) {
            assert!((got - want).abs() < 1e-15, "{t}: {:?}", p.rotation);
        }
        let r = Collider::<f64>::placement(&still, t);
        assert_eq!(
            (r.origin, r.position, r.rotation),
            (center, center, [1.0, 0.0, 0.0, 0.0])
        );
    }
}
