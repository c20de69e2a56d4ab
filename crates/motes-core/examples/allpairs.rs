//! All-pairs n-body timing (`cargo run --release --example allpairs`).
use motes_core::prelude::*;
use motes_core::{NBodyGravity, NBodyMethod, Real};
fn run<T: Real>(n: usize) -> f64 {
    let mut s: u64 = 7;
    let x: Vec<T> = (0..n * 3)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            T::lit((s >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect();
    let mut ps = ParticleSystem::<T>::new(3).unwrap();
    ps.add_particles(&x, None, Masses::Uniform(T::lit(1.0 / n as f64)))
        .unwrap();
    let mut w = World::new(ps);
    w.add_force(Box::new(
        NBodyGravity::new(T::one(), T::lit(1e-2), NBodyMethod::AllPairs).unwrap(),
    ))
    .unwrap();
    w.compute_forces().unwrap();
    let t = std::time::Instant::now();
    for _ in 0..3 {
        w.compute_forces().unwrap();
    }
    3.0 * (n * n) as f64 / t.elapsed().as_secs_f64()
}
fn main() {
    println!("f32 {:.3e} interactions/s", run::<f32>(8192));
    println!("f64 {:.3e} interactions/s", run::<f64>(8192));
}
