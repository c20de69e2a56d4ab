//! Barnes–Hut timing and a checksum of its forces (`cargo run --release --example bh`).
use motes_core::prelude::*;
use motes_core::{NBodyGravity, NBodyMethod};
fn main() {
    for n in [10_000usize, 100_000, 1_000_000] {
        let mut s: u64 = 7;
        let mut x = Vec::with_capacity(n * 3);
        while x.len() < n * 3 {
            let mut p = [0.0; 3];
            for c in &mut p {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *c = 2.0 * ((s >> 11) as f64 / (1u64 << 53) as f64) - 1.0;
            }
            if p.iter().map(|c| c * c).sum::<f64>() <= 1.0 {
                x.extend(p);
            }
        }
        let mut ps = ParticleSystem::new(3).unwrap();
        ps.add_particles(&x, None, Masses::Uniform(1.0 / n as f64))
            .unwrap();
        let mut w = World::new(ps);
        w.add_force(Box::new(
            NBodyGravity::new(1.0, 1e-2, NBodyMethod::BarnesHut { theta: 0.5 }).unwrap(),
        ))
        .unwrap();
        let t = std::time::Instant::now();
        let f = w.compute_forces().unwrap();
        let el = t.elapsed().as_secs_f64();
        let sum: u64 = f.iter().fold(0u64, |h, v| h.rotate_left(5) ^ v.to_bits());
        println!("n={n}: {el:.3} s, checksum {sum:016x}");
    }
}
