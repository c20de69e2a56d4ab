//! The rain scene in Rust, for profiling (`cargo run --release --example rain`).
use motes_core::prelude::*;
fn main() {
    let n = 1_000_000;
    let mut s: u64 = 1;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let x: Vec<f64> = (0..n * 3).map(|_| rnd()).collect();
    let v: Vec<f64> = (0..n * 3).map(|_| 0.1 * (rnd() - 0.5)).collect();
    for threads in [1, 2] {
        for fused in [false, true] {
            motes_core::set_num_threads(threads).unwrap();
            let mut ps = ParticleSystem::new(3).unwrap();
            ps.add_particles(&x, Some(&v), Masses::Uniform(1.0))
                .unwrap();
            let mut w = World::new(ps);
            w.set_fused(fused);
            w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
                .unwrap();
            w.add_force(Box::new(Drag::new(0.1).unwrap())).unwrap();
            w.add_collider(Box::new(
                PlaneCollider::new(&[0.0; 3], &[0.0, 1.0, 0.0], 0.5, 0.0).unwrap(),
            ))
            .unwrap();
            w.step(1e-3, IntegratorKind::SymplecticEuler, 1).unwrap();
            let t = std::time::Instant::now();
            w.step(1e-3, IntegratorKind::SymplecticEuler, 200).unwrap();
            let el = t.elapsed().as_secs_f64();
            println!(
                "threads={threads} fused={fused}: {:.3e} particle-steps/s",
                n as f64 * 200.0 / el
            );
        }
    }
}
