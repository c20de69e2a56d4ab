//! The SIMD level of the hot kernels, chosen at run time.
//!
//! The engine is built for a portable baseline (x86-64-v2 on x86-64: SSE4.2
//! and POPCNT; the architecture's own baseline elsewhere, NEON on aarch64).
//! Its hot kernels — the fused block steps, every local force, every
//! collider, the springs and n-body sums — are compiled once per level
//! ([`SimdLevel`]) and one copy runs, picked once per process: the widest
//! the CPU has, or the one the `MOTES_SIMD` environment variable (or
//! [`set_simd_level`]) names.
//!
//! How: each kernel is a `Kernel` (crate-private) whose `run` is
//! `#[inline(always)]`, as is everything heavy it calls; `dispatch` calls
//! it through a small function compiled with `#[target_feature(enable =
//! …)]`, so the whole inner loop is inlined into that function and
//! compiled for the level's instructions. Kernels that reach a trait
//! object (a force or collider of the world) dispatch again behind it.
//!
//! Every level gives bitwise the same results: the levels differ only in
//! the width of the registers and the instructions that do the same IEEE
//! operations. Rust never contracts a multiply and an add into a fused
//! multiply-add on its own (the engine calls no `mul_add`), nor reorders
//! floating-point arithmetic, so the FMA and wider vectors of the higher
//! levels change speed, not values.

use std::sync::atomic::{AtomicU8, Ordering};

use crate::MotesError;

/// A set of instructions the hot kernels may be compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SimdLevel {
    /// What the build targets (x86-64-v2 by default on x86-64, or what
    /// `RUSTFLAGS` asked for): no run-time choice.
    Baseline,
    /// x86-64-v3: AVX2, FMA, BMI1/2, F16C, LZCNT, MOVBE (256-bit vectors).
    Avx2,
    /// x86-64-v4: x86-64-v3 and AVX-512 F, BW, CD, DQ, VL (512-bit vectors).
    Avx512,
}

impl SimdLevel {
    /// Every level, narrowest first.
    pub const ALL: [SimdLevel; 3] = [SimdLevel::Baseline, SimdLevel::Avx2, SimdLevel::Avx512];

    /// The level's name, as `MOTES_SIMD` spells it (`"avx2"`).
    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Baseline => "baseline",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }

    /// The level named `name` (`"baseline"`, `"avx2"`, `"avx512"`), or the
    /// widest this CPU has for `"auto"`; any other name, or a level the CPU
    /// lacks, is an error naming what this CPU has.
    pub fn from_name(name: &str) -> Result<Self, MotesError> {
        let name = name.trim();
        if name.eq_ignore_ascii_case("auto") {
            return Ok(Self::best());
        }
        let choices = || {
            let mut all: Vec<&str> = vec!["auto"];
            all.extend(Self::ALL.iter().map(|l| l.name()));
            all.join(", ")
        };
        let Some(level) = Self::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(name))
        else {
            return Err(MotesError::parameter(
                "SIMD level",
                format!("must be one of {}", choices()),
                format!("{name:?}"),
            ));
        };
        if !level.is_supported() {
            return Err(MotesError::parameter(
                "SIMD level",
                format!(
                    "is not available on this CPU (it has: {})",
                    supported_levels()
                        .iter()
                        .map(|l| l.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                format!("{name:?}"),
            ));
        }
        Ok(level)
    }

    /// Whether this CPU (and this build's architecture) can run the level.
    pub fn is_supported(self) -> bool {
        match self {
            SimdLevel::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => x86::has_v3(),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => x86::has_v3() && x86::has_v4(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest level this CPU has.
    pub fn best() -> Self {
        Self::ALL
            .into_iter()
            .rev()
            .find(|l| l.is_supported())
            .unwrap_or(SimdLevel::Baseline)
    }

    fn code(self) -> u8 {
        self as u8 + 1
    }

    fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|l| l.code() == code)
    }
}

impl std::fmt::Display for SimdLevel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Every level this CPU can run, narrowest first.
pub fn supported_levels() -> Vec<SimdLevel> {
    SimdLevel::ALL
        .into_iter()
        .filter(|l| l.is_supported())
        .collect()
}

/// The level the `MOTES_SIMD` environment variable asks for: a level's
/// name or `auto` (the default when it is unset or empty: the widest this
/// CPU has). An unknown name or a level this CPU lacks is an error here
/// ([`simd_level`] then falls back to `auto`).
pub fn simd_level_from_env() -> Result<SimdLevel, MotesError> {
    match std::env::var("MOTES_SIMD") {
        Ok(s) if !s.trim().is_empty() => SimdLevel::from_name(&s).map_err(|e| match e {
            MotesError::Parameter { message, value, .. } => MotesError::Parameter {
                what: "MOTES_SIMD".into(),
                message,
                value,
            },
            e => e,
        }),
        _ => Ok(SimdLevel::best()),
    }
}

/// The level in use; 0 until the first [`simd_level`].
static LEVEL: AtomicU8 = AtomicU8::new(0);

/// The level the kernels run at: [`set_simd_level`]'s, else the one
/// `MOTES_SIMD` names (read once, on first use; the widest this CPU has if
/// it is unset or invalid).
#[inline]
pub fn simd_level() -> SimdLevel {
    match SimdLevel::from_code(LEVEL.load(Ordering::Relaxed)) {
        Some(level) => level,
        None => {
            let level = simd_level_from_env().unwrap_or_else(|_| SimdLevel::best());
            // a racing first use reads the same variable: either store wins
            LEVEL.store(level.code(), Ordering::Relaxed);
            level
        }
    }
}

/// Makes the kernels run at `level` from now on (for every thread); a
/// level this CPU lacks is refused. Results do not depend on it.
pub fn set_simd_level(level: SimdLevel) -> Result<(), MotesError> {
    if !level.is_supported() {
        return SimdLevel::from_name(level.name()).map(|_| ());
    }
    LEVEL.store(level.code(), Ordering::Relaxed);
    Ok(())
}

/// A hot kernel: its arguments, and the work in [`run`](Kernel::run), which
/// must be `#[inline(always)]` (and so must the heavy functions it calls),
/// so that [`dispatch`] compiles all of it once per level.
pub(crate) trait Kernel {
    /// What the kernel returns.
    type Output;
    /// The widest level worth running it at: a kernel that wider
    /// registers do not speed up (one bound by division and square root,
    /// whose throughput per element is the same at 256 and 512 bits) says
    /// so here, and runs at this level when a wider one is chosen.
    const WIDEST: SimdLevel = SimdLevel::Avx512;
    /// Does the work (`#[inline(always)]` in every implementation), in the
    /// copy for level `L` (0 baseline, 1 avx2, 2 avx512). A kernel whose
    /// body passes closures down passes `L` on to the function that makes
    /// them: each level's copy then has closures of its own, each with one
    /// caller, which the compiler inlines (shared by three copies, a large
    /// one stays out of line, compiled for the baseline).
    fn run<const L: u8>(self) -> Self::Output;
}

/// Runs `kernel` compiled for the current [`simd_level`]: one relaxed load
/// and a branch, then a call of the level's copy.
#[inline]
pub(crate) fn dispatch<K: Kernel>(kernel: K) -> K::Output {
    match simd_level().min(K::WIDEST) {
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 => x86::avx512(kernel),
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 => x86::avx2(kernel),
        _ => baseline(kernel),
    }
}

/// `kernel` compiled for the build's own target; out of line as the other
/// levels' copies are, so that a kernel's code is never inlined into its
/// caller (where it would change the caller's inlining).
#[inline(never)]
fn baseline<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<0>()
}

/// The x86-64 levels: detection, and the copies of each kernel.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Kernel;

    /// Whether the CPU has x86-64-v3 (what the `avx2` level is built for).
    pub(super) fn has_v3() -> bool {
        std::arch::is_x86_feature_detected!("avx")
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("bmi1")
            && std::arch::is_x86_feature_detected!("bmi2")
            && std::arch::is_x86_feature_detected!("f16c")
            && std::arch::is_x86_feature_detected!("lzcnt")
            && std::arch::is_x86_feature_detected!("movbe")
    }

    /// Whether the CPU has the AVX-512 part of x86-64-v4.
    pub(super) fn has_v4() -> bool {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512cd")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl")
    }

    #[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,f16c,lzcnt,movbe")]
    fn run_v3<K: Kernel>(kernel: K) -> K::Output {
        kernel.run::<1>()
    }

    #[target_feature(
        enable = "avx,avx2,fma,bmi1,bmi2,f16c,lzcnt,movbe,avx512f,avx512bw,avx512cd,avx512dq,avx512vl"
    )]
    fn run_v4<K: Kernel>(kernel: K) -> K::Output {
        kernel.run::<2>()
    }

    /// `kernel` compiled for x86-64-v3.
    #[inline]
    pub(super) fn avx2<K: Kernel>(kernel: K) -> K::Output {
        // only reached at the avx2 level, which `set_simd_level` and the
        // variable grant only when `has_v3` found the features
        debug_assert!(has_v3());
        #[allow(unsafe_code)]
        // SAFETY: the CPU has every feature `run_v3` is compiled for (the
        // level is chosen only after detecting them).
        unsafe {
            run_v3(kernel)
        }
    }

    /// `kernel` compiled for x86-64-v4.
    #[inline]
    pub(super) fn avx512<K: Kernel>(kernel: K) -> K::Output {
        debug_assert!(has_v3() && has_v4());
        #[allow(unsafe_code)]
        // SAFETY: the CPU has every feature `run_v4` is compiled for (the
        // level is chosen only after detecting them).
        unsafe {
            run_v4(kernel)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_refused() {
        for level in supported_levels() {
            assert_eq!(SimdLevel::from_name(level.name()).unwrap(), level);
            assert_eq!(
                SimdLevel::from_name(&level.name().to_uppercase()).unwrap(),
                level
            );
        }
        assert_eq!(SimdLevel::from_name("auto").unwrap(), SimdLevel::best());
        let e = SimdLevel::from_name("sse9").unwrap_err().to_string();
        assert!(e.contains("auto, baseline, avx2, avx512"), "{e}");
        assert!(e.contains("\"sse9\""), "{e}");
    }

    #[test]
    fn a_level_the_cpu_lacks_is_refused() {
        assert!(supported_levels().contains(&SimdLevel::Baseline));
        for level in SimdLevel::ALL {
            if !level.is_supported() {
                let e = SimdLevel::from_name(level.name()).unwrap_err().to_string();
                assert!(e.contains("not available on this CPU"), "{e}");
                assert!(set_simd_level(level).is_err());
            }
        }
    }

    #[test]
    fn the_best_level_is_the_widest_supported() {
        let best = SimdLevel::best();
        assert!(best.is_supported());
        assert!(supported_levels().iter().all(|&l| l <= best));
    }
}
