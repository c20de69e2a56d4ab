//! Nothing on the hot path allocates: after a warm-up step, stepping with
//! every integrator and every built-in force and collider makes no heap
//! allocation (checked with a counting global allocator).

#![allow(unsafe_code)] // the GlobalAlloc impl below; it only forwards to System

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use motes_core::prelude::*;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    static BYTES: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        BYTES.with(|b| b.set(b.get() + layout.size() as u64));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        BYTES.with(|b| b.set(b.get() + new_size as u64));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|a| a.get())
}

/// Bytes asked of the allocator on this thread so far (allocations and
/// the new sizes of reallocations).
fn bytes_allocated() -> u64 {
    BYTES.with(|b| b.get())
}

fn busy_world(dim: usize) -> World<f64> {
    let n = 64;
    let x: Vec<f64> = (0..n * dim).map(|i| (i % 7) as f64 * 0.1 + 0.05).collect();
    let v: Vec<f64> = (0..n * dim).map(|i| ((i % 5) as f64 - 2.0) * 0.3).collect();
    let mut ps = ParticleSystem::new(dim).unwrap();
    ps.add_particles(&x, Some(&v), Masses::Uniform(0.1))
        .unwrap();
    ps.pin(&[0]).unwrap();
    let mut w = World::new(ps);
    let zero = vec![0.0; dim];
    let mut g = zero.clone();
    g[1] = -9.81;
    let mut up = zero.clone();
    up[1] = 1.0;
    let pairs: Vec<[i64; 2]> = (0..n as i64 - 1).map(|i| [i, i + 1]).collect();
    w.add_force(Box::new(Gravity::new(&g).unwrap())).unwrap();
    w.add_force(Box::new(Drag::new(0.01).unwrap())).unwrap();
    w.add_force(Box::new(
        DampedSprings::new(&pairs, &[50.0], &[0.1], None).unwrap(),
    ))
    .unwrap();
    w.add_force(Box::new(Attractor::new(&zero, 0.5, 2.0, 0.1).unwrap()))
        .unwrap();
    let axis = if dim == 3 { Some(&up[..]) } else { None };
    w.add_force(Box::new(Vortex::new(&zero, axis, 0.3, 1.0, 0.1).unwrap()))
        .unwrap();
    w.add_force(Box::new(
        motes_core::Turbulence::new(0.5, 1.0, 1.0, 0.05, 1.0).unwrap(),
    ))
    .unwrap();
    w.add_collider(Box::new(PlaneCollider::new(&zero, &up, 0.5, 0.2).unwrap()))
        .unwrap();
    w
}

#[test]
fn stepping_allocates_nothing_after_warm_up() {
    for dim in [2, 3] {
        for kind in IntegratorKind::ALL {
            let mut w = busy_world(dim);
            w.step(1e-3, kind, 2).unwrap(); // warm-up: scratch buffers sized here
            let before = allocations();
            w.step(1e-3, kind, 200).unwrap();
            let made = allocations() - before;
            assert_eq!(
                made, 0,
                "{kind} in {dim}-D allocated {made} times in 200 steps"
            );
        }
    }
}

#[test]
fn nbody_stepping_allocates_nothing_after_warm_up() {
    use motes_core::{NBodyGravity, NBodyMethod};
    for method in [NBodyMethod::AllPairs, NBodyMethod::BarnesHut { theta: 0.5 }] {
        let mut w = busy_world(3);
        w.add_force(Box::new(NBodyGravity::new(1.0, 1e-2, method).unwrap()))
            .unwrap();
        w.step(1e-3, IntegratorKind::Verlet, 2).unwrap();
        let before = allocations();
        w.step(1e-3, IntegratorKind::Verlet, 50).unwrap();
        assert_eq!(allocations() - before, 0, "{method:?}");
    }
}

#[test]
fn flow_stepping_allocates_nothing_after_warm_up() {
    let field = RotationFlow::new(&[0.0, 0.0], &[1.0]).unwrap();
    let mut fs = FlowSystem::new(2, &[1.0, 0.0, 0.0, 2.0], Box::new(field)).unwrap();
    for kind in [
        IntegratorKind::Euler,
        IntegratorKind::Midpoint,
        IntegratorKind::Rk4,
        IntegratorKind::Rk45,
    ] {
        fs.step(1e-3, kind, 2).unwrap();
        let before = allocations();
        fs.step(1e-3, kind, 200).unwrap();
        assert_eq!(allocations() - before, 0, "{kind}");
    }
}

/// A fountain in steady state (rate × lifetime particles) with a collider
/// that kills on the third bounce and a kill rule: births, deaths and
/// compaction every step.
fn living_world(fused: bool) -> World<f64> {
    use motes_core::kinds::{EMITTERS, KILLS, Params, Value};
    let given = |spec, kv: &[(&str, Value)]| {
        Params::new(
            spec,
            kv.iter().map(|(k, v)| (k.to_string(), v.clone())).collect(),
        )
        .unwrap()
    };
    let e = given(
        EMITTERS[0].spec,
        &[
            // 1000 alive: below the size where the pool (whose job queue
            // allocates now and then) takes the work
            ("rate", Value::Number(10_000.0)),
            ("speed", Value::Number(3.0)),
            ("cone", Value::Number(0.5)),
            ("lifetime", Value::Number(0.1)),
            ("position", Value::Numbers(vec![0.0, 0.1, 0.0])),
        ],
    );
    let k = given(
        KILLS[0].spec,
        &[
            ("region", Value::Choice("slower_than".into())),
            ("speed", Value::Number(0.01)),
        ],
    );
    let mut w = World::new(ParticleSystem::new(3).unwrap());
    w.set_fused(fused);
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    w.add_collider(Box::new(
        PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], 0.5, 0.0).unwrap(),
    ))
    .unwrap();
    w.add_emitter((EMITTERS[0].make)(&e, 3).unwrap()).unwrap();
    w.add_kill_rule((KILLS[0].make)(&k, 3).unwrap()).unwrap();
    w
}

#[test]
fn a_steady_living_population_allocates_nothing_per_step() {
    for fused in [true, false] {
        let mut w = living_world(fused);
        // warm-up: the population and every buffer reach their steady size
        // (a few lifetimes: the largest count they ever hold)
        w.step(1e-3, IntegratorKind::SymplecticEuler, 1000).unwrap();
        let n = w.particles().len();
        assert!((900..=1100).contains(&n), "{n} alive");
        let before = allocations();
        w.step(1e-3, IntegratorKind::SymplecticEuler, 200).unwrap();
        let made = allocations() - before;
        assert_eq!(
            made, 0,
            "fused {fused}: {made} allocations in 200 living steps"
        );
    }
}

#[test]
fn restoring_a_state_keeps_the_room_a_living_population_grew() {
    // a saved state's columns are exactly as long as its population; the
    // world keeps its own, grown ones, so the births after a restore
    // append in place instead of moving every column to a larger buffer
    for fused in [true, false] {
        let mut w = living_world(fused);
        w.step(1e-3, IntegratorKind::SymplecticEuler, 1000).unwrap();
        let saved = w.state();
        let positions = std::mem::size_of_val(saved.particles.positions()) as u64;
        w.step(1e-3, IntegratorKind::SymplecticEuler, 200).unwrap();
        let restored = saved.clone();
        let before = bytes_allocated();
        w.set_state(restored).unwrap();
        // births every step: any column that grew would ask for at least
        // the positions' size; re-planning after the restore asks far less
        w.step(1e-3, IntegratorKind::SymplecticEuler, 200).unwrap();
        let asked = bytes_allocated() - before;
        assert!(
            asked < positions / 4,
            "fused {fused}: {asked} bytes allocated after the restore (positions: {positions})"
        );
        // and the run goes on as it did from the saved state the first time
        let mut again = living_world(fused);
        again.set_state(saved).unwrap();
        again
            .step(1e-3, IntegratorKind::SymplecticEuler, 200)
            .unwrap();
        assert_eq!(again.particles().positions(), w.particles().positions());
        assert_eq!(again.particles().ids(), w.particles().ids());
    }
}

#[test]
fn continuous_colliders_allocate_nothing_after_warm_up() {
    use motes_core::kinds::{COLLIDERS, Params, Value};
    // and recording each particle's last hit
    for (dim, record) in [(2, false), (3, false), (2, true), (3, true)] {
        let mut w = busy_world(dim);
        let c = |x: f64| {
            let mut v = vec![0.0; dim];
            v[0] = x;
            Value::Numbers(v)
        };
        // every shape, swept (the plane too), near the particles
        for kind in COLLIDERS {
            if kind.spec.scene_type == "triangle_mesh" && dim == 2 {
                continue; // 3-D only
            }
            let mut given = vec![
                ("detection".to_owned(), Value::Choice("continuous".into())),
                ("record_hits".to_owned(), Value::Flag(record)),
            ];
            given.extend(
                match kind.spec.scene_type {
                    "plane" => vec![("point", c(0.0)), ("normal", c(1.0))],
                    "sphere" => vec![("center", c(0.3)), ("radius", Value::Number(0.2))],
                    "box" => vec![
                        ("center", c(-0.3)),
                        ("half_extents", Value::Numbers(vec![0.1; dim])),
                    ],
                    // a closed tetrahedron among the particles
                    "triangle_mesh" => vec![
                        (
                            "vertices",
                            Value::Points(vec![
                                [0.0, 0.0, 0.0],
                                [0.3, 0.0, 0.0],
                                [0.0, 0.3, 0.0],
                                [0.0, 0.0, 0.3],
                            ]),
                        ),
                        (
                            "triangles",
                            Value::Triangles(vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]),
                        ),
                    ],
                    _ => vec![("a", c(0.1)), ("b", c(0.5)), ("radius", Value::Number(0.1))],
                }
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v)),
            );
            let p = Params::new(kind.spec, given).unwrap();
            w.add_collider((kind.f64)(&p, dim).unwrap()).unwrap();
        }
        // rk45 stops its steps at the impacts (events) with them
        for kind in [
            IntegratorKind::SymplecticEuler,
            IntegratorKind::Rk4,
            IntegratorKind::Rk45,
        ] {
            w.step(1e-3, kind, 2).unwrap();
            let before = allocations();
            w.step(1e-3, kind, 200).unwrap();
            let made = allocations() - before;
            assert_eq!(
                made, 0,
                "{kind} in {dim}-D (recording {record}) allocated {made} times"
            );
        }
    }
}
