//! The cloth scene in Rust, for profiling (`cargo run --release --example cloth`).
use motes_core::prelude::*;
fn main() {
    let g = 256usize;
    let h = 0.01;
    let mut x = Vec::new();
    for i in 0..g {
        for j in 0..g {
            x.extend([i as f64 * h, 0.0, j as f64 * h]);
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
                pairs.push([id(i, j), id(i, j + 1)]);
            }
            if i + 1 < g && j + 1 < g {
                pairs.push([id(i, j), id(i + 1, j + 1)]);
                pairs.push([id(i + 1, j), id(i, j + 1)]);
            }
            if i + 2 < g {
                pairs.push([id(i, j), id(i + 2, j)]);
            }
            if j + 2 < g {
                pairs.push([id(i, j), id(i, j + 2)]);
            }
        }
    }
    println!("{} springs", pairs.len());
    for threads in [2] {
        motes_core::set_num_threads(threads).unwrap();
        let mut ps = ParticleSystem::new(3).unwrap();
        ps.add_particles(&x, None, Masses::Uniform(1e-3)).unwrap();
        ps.pin(&[id(0, 0), id(0, g - 1)]).unwrap();
        let mut w = World::new(ps);
        w.add_force(Box::new(
            DampedSprings::new(&pairs, &[200.0], &[0.01], None).unwrap(),
        ))
        .unwrap();
        w.add_force(Box::new(Gravity::new(&[0.0, -9.81, 0.0]).unwrap()))
            .unwrap();
        w.add_force(Box::new(Drag::new(0.01).unwrap())).unwrap();
        w.step(2.5e-4, IntegratorKind::SymplecticEuler, 1).unwrap();
        let t = std::time::Instant::now();
        let skip = std::env::var("SKIP_FORCES").is_ok();
        for _ in 0..if skip { 0 } else { 200 } {
            w.compute_forces().unwrap();
        }
        println!(
            "threads={threads}: compute_forces {:.3} ms",
            t.elapsed().as_secs_f64() / 200.0 * 1e3
        );
        let t = std::time::Instant::now();
        for _ in 0..if skip { 5 } else { 1 } {
            w.step(2.5e-4, IntegratorKind::SymplecticEuler, 200)
                .unwrap();
        }
        let el = t.elapsed().as_secs_f64();
        println!(
            "threads={threads}: {:.1} steps/s, {:.3e} spring evals/s",
            200.0 / el,
            200.0 * pairs.len() as f64 / el
        );
    }
}
