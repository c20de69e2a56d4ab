//! Long calls that can be stopped, and step counts that could never finish.
//!
//! A caller (the Python binding: Ctrl-C) installs an [`Interrupt`] check;
//! stepping loops run their steps in blocks and ask it between blocks, so
//! that a block takes from one to two [`POLL_INTERVAL`]s: one clock read
//! and one check per block, nothing per step. The block doubles (from one
//! step, or from the size the last call of the same world ended with)
//! while it takes less than the interval and halves when it takes more
//! than twice it, so the check is asked within about `2 × POLL_INTERVAL`
//! of a request (or one step, if a single step takes longer). Stopping
//! happens between steps: the state is that of the last completed step,
//! with its time.
//!
//! The fused kernel is not cut into blocks (it would stream a large system
//! through memory once per block instead of once per call): `World::step`
//! watches a long fused call from the calling thread instead, and puts the
//! state back as it was before the call when it is stopped.

use std::time::{Duration, Instant};

use crate::MotesError;

/// A check asked between blocks of steps: `true` stops the call with
/// [`MotesError::Interrupted`]. A plain function, so worlds stay `Send`.
pub type Interrupt = fn() -> bool;

/// How long a block of steps runs at least between two checks, at most
/// about twice this (40 ms: Ctrl-C is obeyed within about 80 ms, inside
/// the 100 ms asked for, and the fused kernel keeps streaming many steps
/// per pass over memory).
pub const POLL_INTERVAL: Duration = Duration::from_millis(40);

/// The most steps one call may ask for: 2⁴⁸ ≈ 2.8 × 10¹⁴. The cheapest step
/// motes has (one particle, no force) takes about 1 ns, so a call beyond
/// this would run for more than three days even at that rate, and a real
/// system takes orders of magnitude longer; such a count is a mistake (a
/// `dt` of 1e-300, a duration of 1e300) and is refused up front.
pub const MAX_STEPS: u64 = 1 << 48;

/// Refuses a step count above [`MAX_STEPS`], saying what was asked.
pub fn check_steps(steps: f64, what: &str) -> Result<(), MotesError> {
    if steps <= MAX_STEPS as f64 {
        Ok(())
    } else {
        Err(MotesError::parameter(
            what,
            format!(
                "must be at most 2^48 = {MAX_STEPS} steps (more than three days even at \
                 1 ns a step; use a larger dt or a shorter duration)"
            ),
            format!("{steps:e} steps"),
        ))
    }
}

/// Runs `steps` steps as `run(k)` calls on blocks of `k` steps, asking
/// `check` between blocks; `time` gives the time reached, for the error.
/// `block` is the block size to start with (at least 1), and is left at
/// the size reached, for the next call. Without a check, or for one step,
/// it is one call with every step.
pub(crate) fn in_blocks(
    steps: u64,
    check: Option<Interrupt>,
    block: &mut u64,
    mut run: impl FnMut(u64) -> Result<(), MotesError>,
    time: impl Fn() -> f64,
) -> Result<(), MotesError> {
    let Some(check) = check.filter(|_| steps > 1) else {
        return run(steps);
    };
    let mut done = 0u64;
    let block = {
        *block = (*block).max(1);
        block
    };
    while done < steps {
        let k = (*block).min(steps - done);
        let start = Instant::now();
        run(k)?;
        done += k;
        if done < steps && check() {
            return Err(MotesError::Interrupted { t: time() });
        }
        let took = start.elapsed();
        // only a full block says how long one takes
        if k == *block {
            if took < POLL_INTERVAL {
                *block = block.saturating_mul(2);
            } else if took > 2 * POLL_INTERVAL {
                *block = (*block / 2).max(1);
            }
        }
    }
    Ok(())
}

/// Asks `check` at most once per [`POLL_INTERVAL`], for loops whose steps
/// are not counted ahead (rk45 towards an end time).
pub(crate) struct Poller {
    check: Option<Interrupt>,
    last: Instant,
}

impl Poller {
    pub(crate) fn new(check: Option<Interrupt>) -> Self {
        Self {
            check,
            last: Instant::now(),
        }
    }

    /// Whether the call should stop now.
    pub(crate) fn stop(&mut self) -> bool {
        let Some(check) = self.check else {
            return false;
        };
        if self.last.elapsed() < POLL_INTERVAL {
            return false;
        }
        self.last = Instant::now();
        check()
    }
}
