//! The chain_rk4 scene in Rust, for profiling (`cargo run --release --example chain`).
use motes_core::prelude::*;
fn main() {
    let n = 64;
    let x: Vec<f64> = (0..n).flat_map(|i| [i as f64 * 0.05, 0.0, 0.0]).collect();
    let mut ps = ParticleSystem::new(3).unwrap();
    ps.add_particles(&x, None, Masses::Uniform(0.01)).unwrap();
    ps.pin(&[0]).unwrap();
    let mut w = World::new(ps);
    let pairs: Vec<[i64; 2]> = (0..n as i64 - 1).map(|i| [i, i + 1]).collect();
    w.add_force(Box::new(
        DampedSprings::new(&pairs, &[2000.0], &[0.05], Some(&[0.05])).unwrap(),
    ))
    .unwrap();
    w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
        .unwrap();
    for _ in 0..3 {
        let t = std::time::Instant::now();
        w.step(1e-3, IntegratorKind::Rk4, 200_000).unwrap();
        println!("{:.0} steps/s", 200_000.0 / t.elapsed().as_secs_f64());
    }
}
