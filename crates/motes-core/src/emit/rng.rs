//! Counter-based random numbers: the draws of one particle at its birth.
//!
//! Every random number an emitter uses is a function of *where* it is, not
//! of what was drawn before it anywhere else: the key of the generator is
//! (scene seed, emitter index), its stream is the particle's id, and the
//! draws of that particle are the words of that stream in order. So the
//! same (seed, emitter, id) gives the same draws on any thread, in any
//! order of births, and after a resume from any frame — there is no shared
//! stateful generator to advance.
//!
//! The generator is ChaCha with 8 rounds (`rand_chacha::ChaCha8Rng`): a
//! keyed permutation of a 64-bit stream number and a 64-bit block counter,
//! which passes the usual batteries of statistical tests (TestU01's
//! BigCrush, PractRand) and is fast enough to make a fresh one per particle
//! (setting it up copies the key; the first draw computes four 64-byte
//! blocks).

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

use crate::ParticleId;

/// Domain tag: the last 16 bytes of the key, so that other users of
/// ChaCha keyed by the same seed (none yet) cannot meet these streams.
const TAG: &[u8; 16] = b"motes/emit/draws";

/// `2⁻⁵³`: the spacing of the uniform draws.
const EPS53: f64 = 1.0 / (1u64 << 53) as f64;

/// The random draws of one particle: a ChaCha8 stream keyed by
/// (`seed`, `emitter`), stream number the particle's id. Each
/// [`uniform`](Draws::uniform) takes the next 64-bit word of the stream;
/// each [`normal`](Draws::normal) takes two.
#[derive(Debug, Clone)]
pub struct Draws {
    rng: ChaCha8Rng,
}

impl Draws {
    /// The draws of particle `id` born from emitter `emitter` (its index in
    /// the scene) of a run with scene seed `seed`, from the first.
    pub fn new(seed: u64, emitter: u64, id: ParticleId) -> Self {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..16].copy_from_slice(&emitter.to_le_bytes());
        key[16..].copy_from_slice(TAG);
        let mut rng = ChaCha8Rng::from_seed(key);
        rng.set_stream(id.0);
        Self { rng }
    }

    /// The number of 64-bit words drawn so far.
    pub fn drawn(&self) -> u64 {
        (self.rng.get_word_pos() / 2) as u64
    }

    /// A number uniform in `[0, 1)`: the top 53 bits of the next word,
    /// times `2⁻⁵³` (every multiple of `2⁻⁵³` in the interval equally
    /// likely).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * EPS53
    }

    /// A standard normal number, N(0, 1), by the Box–Muller transform of
    /// two uniforms: `√(−2 ln u₁) cos(2π u₂)` with `u₁ ∈ (0, 1]` (the sine
    /// half is not kept, so that every normal takes exactly two words).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Statistical checks shared by the sampling tests: the Kolmogorov–Smirnov
/// and chi-squared tests at a fixed significance.
#[cfg(test)]
pub(crate) mod stats {
    /// The standard normal CDF, `Φ(x) = (1 + erf(x/√2))/2` (`erf` from
    /// `libm`, independent of the code under test).
    pub fn normal_cdf(x: f64) -> f64 {
        0.5 * (1.0 + libm::erf(x / std::f64::consts::SQRT_2))
    }

    /// The Kolmogorov–Smirnov statistic `D = sup |F_n − F|` of `sample`
    /// against the CDF `cdf`.
    pub fn ks_statistic(sample: &mut [f64], cdf: impl Fn(f64) -> f64) -> f64 {
        sample.sort_by(f64::total_cmp);
        let n = sample.len() as f64;
        let mut d: f64 = 0.0;
        for (i, &x) in sample.iter().enumerate() {
            let f = cdf(x);
            d = d.max(f - i as f64 / n).max((i + 1) as f64 / n - f);
        }
        d
    }

    /// Asserts that `sample` is drawn from `cdf`: the KS statistic is below
    /// its critical value at significance 10⁻³, `√(ln(2/α)/2) / √n`
    /// (asymptotic, good for n ≳ 100).
    pub fn assert_ks(what: &str, sample: &mut [f64], cdf: impl Fn(f64) -> f64) {
        let n = sample.len() as f64;
        let d = ks_statistic(sample, cdf);
        let critical = (0.5 * (2.0f64 / 1e-3).ln()).sqrt() / n.sqrt();
        assert!(d < critical, "{what}: KS D = {d} ≥ {critical} (n = {n})");
    }

    /// The chi-squared statistic of `observed` counts against `expected`.
    pub fn chi_squared(observed: &[u64], expected: &[f64]) -> f64 {
        observed
            .iter()
            .zip(expected)
            .map(|(&o, &e)| (o as f64 - e) * (o as f64 - e) / e)
            .sum()
    }

    /// The chi-squared distribution's quantile 1 − 10⁻³ with `df` degrees
    /// of freedom, by the Wilson–Hilferty approximation (`z = 3.0902`).
    pub fn chi_squared_critical(df: f64) -> f64 {
        let a = 2.0 / (9.0 * df);
        df * (1.0 - a + 3.0902 * a.sqrt()).powi(3)
    }

    /// Asserts that `observed` fits `expected` at significance 10⁻³.
    pub fn assert_chi_squared(what: &str, observed: &[u64], expected: &[f64]) {
        let chi2 = chi_squared(observed, expected);
        let critical = chi_squared_critical((observed.len() - 1) as f64);
        assert!(chi2 < critical, "{what}: χ² = {chi2} ≥ {critical}");
    }

    /// Pearson's correlation coefficient of two equally long samples.
    pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (&x, &y) in a.iter().zip(b) {
            sab += (x - ma) * (y - mb);
            saa += (x - ma) * (x - ma);
            sbb += (y - mb) * (y - mb);
        }
        sab / (saa * sbb).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::stats::*;
    use super::*;
    use rayon::prelude::*;

    fn words(seed: u64, emitter: u64, id: u64, k: usize) -> Vec<u64> {
        let mut d = Draws::new(seed, emitter, ParticleId(id));
        (0..k)
            .map(|i| {
                if i % 2 == 0 {
                    d.uniform().to_bits()
                } else {
                    d.normal().to_bits()
                }
            })
            .collect()
    }

    #[test]
    fn draws_do_not_depend_on_the_order_or_thread_particles_are_sampled_in() {
        let ids: Vec<u64> = (0..2000).map(|i| i * 7 + 3).collect();
        let forward: Vec<Vec<u64>> = ids.iter().map(|&i| words(42, 3, i, 9)).collect();
        let mut backward: Vec<Vec<u64>> = ids.iter().rev().map(|&i| words(42, 3, i, 9)).collect();
        backward.reverse();
        let parallel: Vec<Vec<u64>> = ids.par_iter().map(|&i| words(42, 3, i, 9)).collect();
        assert_eq!(forward, backward);
        assert_eq!(forward, parallel);
        // interleaving two particles' draws changes neither
        let (mut a, mut b) = (
            Draws::new(42, 3, ParticleId(ids[0])),
            Draws::new(42, 3, ParticleId(ids[1])),
        );
        let mut ab = (vec![], vec![]);
        for i in 0..9 {
            let (x, y) = if i % 2 == 0 {
                (a.uniform(), b.uniform())
            } else {
                (a.normal(), b.normal())
            };
            ab.0.push(x.to_bits());
            ab.1.push(y.to_bits());
        }
        assert_eq!(ab.0, forward[0]);
        assert_eq!(ab.1, forward[1]);
    }

    #[test]
    fn draws_are_counted_by_position() {
        let mut d = Draws::new(1, 2, ParticleId(3));
        assert_eq!(d.drawn(), 0);
        d.uniform();
        d.normal();
        assert_eq!(d.drawn(), 3);
    }

    /// The first `k` uniforms of each of `n` streams.
    fn uniforms(key: impl Fn(u64) -> (u64, u64, u64), n: u64, k: usize) -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| {
                let (s, e, id) = key(i);
                let mut d = Draws::new(s, e, ParticleId(id));
                (0..k).map(|_| d.uniform()).collect()
            })
            .collect()
    }

    /// Streams that differ in one part of the key are uncorrelated: the
    /// correlation of draw j of stream A with draw j of stream B is within
    /// 4 standard errors (`1/√n`) of 0, and the pairs fill a 10 × 10 grid
    /// of the unit square uniformly (χ²).
    fn assert_independent(what: &str, a: &[Vec<f64>], b: &[Vec<f64>]) {
        let n = a.len();
        for j in 0..a[0].len() {
            let xa: Vec<f64> = a.iter().map(|d| d[j]).collect();
            let xb: Vec<f64> = b.iter().map(|d| d[j]).collect();
            let r = correlation(&xa, &xb);
            assert!(
                r.abs() < 4.0 / (n as f64).sqrt(),
                "{what}: draw {j} correlation {r}"
            );
            let mut counts = vec![0u64; 100];
            for (&x, &y) in xa.iter().zip(&xb) {
                counts[(x * 10.0) as usize * 10 + (y * 10.0) as usize] += 1;
            }
            assert_chi_squared(what, &counts, &vec![n as f64 / 100.0; 100]);
        }
    }

    #[test]
    fn streams_of_neighbouring_ids_emitters_and_seeds_are_uncorrelated() {
        let n = 20_000;
        let base = uniforms(|i| (7, 0, i), n, 4);
        let next_id = uniforms(|i| (7, 0, i + 1), n, 4);
        let next_emitter = uniforms(|i| (7, 1, i), n, 4);
        let next_seed = uniforms(|i| (8, 0, i), n, 4);
        assert_independent("ids i, i+1", &base, &next_id);
        assert_independent("emitters 0, 1", &base, &next_emitter);
        assert_independent("seeds 7, 8", &base, &next_seed);
        // and successive draws within one stream
        let first: Vec<Vec<f64>> = base.iter().map(|d| vec![d[0]]).collect();
        let second: Vec<Vec<f64>> = base.iter().map(|d| vec![d[1]]).collect();
        assert_independent("draws 0, 1", &first, &second);
    }

    #[test]
    fn uniforms_are_uniform_in_the_unit_interval() {
        let mut d = Draws::new(2026, 0, ParticleId(0));
        let mut x: Vec<f64> = (0..50_000).map(|_| d.uniform()).collect();
        assert!(x.iter().all(|&u| (0.0..1.0).contains(&u)));
        assert_ks("uniform", &mut x, |u| u.clamp(0.0, 1.0));
        // across streams too: the first draw of many particles
        let mut first: Vec<f64> = (0..20_000)
            .map(|i| Draws::new(2026, 5, ParticleId(i)).uniform())
            .collect();
        assert_ks("first uniforms", &mut first, |u| u.clamp(0.0, 1.0));
    }

    #[test]
    fn normals_follow_the_standard_normal_distribution() {
        let mut d = Draws::new(99, 4, ParticleId(12));
        let mut z: Vec<f64> = (0..50_000).map(|_| d.normal()).collect();
        assert!(z.iter().all(|z| z.is_finite()));
        assert_ks("normal", &mut z, normal_cdf);
        // and the KS check is able to fail: a shifted CDF is refused
        let d = ks_statistic(&mut z, |x| normal_cdf(x - 0.05));
        assert!(d > 0.015, "{d}");
    }
}
