//! The adaptive Dormand–Prince 5(4) pair with error control.
//!
//! Tableau from Dormand & Prince (1980), as in Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, §II.5. The fifth-order solution is propagated (local
//! extrapolation); the embedded fourth-order one only estimates the error.
//! The last stage is evaluated at the new state, so it is the first stage
//! of the next step ("first same as last") unless the caller changed the
//! state between steps and said so with [`DormandPrince45::invalidate`].
//!
//! After an accepted step the step's *continuous extension* (dense output)
//! is available, [`DenseStep`]: the fourth-order interpolant of Dormand and
//! Prince's pair that Shampine gave ("Some practical Runge–Kutta formulas",
//! *Math. Comp.* 46, 1986), with the coefficients of Hairer's `dopri5`
//! (`CONTD5`; Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.6). It costs
//! no extra evaluation: it is made of the step's seven stages.
//! [`DormandPrince45::advance_with_events`] uses it to stop a step at an
//! event the caller finds on it (a root of some function along the
//! interpolant): the step is truncated there and the next starts from it.
//!
//! Error norm (Hairer's): `err = sqrt(mean((eᵢ / (atol + rtol·max(|y₀ᵢ|, |y₁ᵢ|)))²))`;
//! a step is accepted when `err ≤ 1`. The next step is
//! `h · clamp(0.9 · err^(-1/5), 0.2, 5)`, never growing right after a
//! rejection.

use crate::explicit::axpy;
use crate::{Integrator, OdeError, OdeSystem, Real, check_dt, ensure_len};

// Nodes c, coupling a, fifth-order weights b (= row 7 of a), and
// e = b − b* (fifth minus fourth order) for the error estimate.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

// Shampine's dense-output weights of Dormand–Prince, as `d1 … d7` in
// Hairer's `dopri5` (`d2` is zero).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Counters of an adaptive integration.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct AdaptiveStats {
    /// Steps whose error estimate met the tolerance.
    pub steps_accepted: u64,
    /// Steps tried and thrown away because the error was too large.
    pub steps_rejected: u64,
    /// Derivative evaluations, including the start-up ones.
    pub evaluations: u64,
    /// Accepted steps truncated at an event the caller located on them
    /// ([`DormandPrince45::advance_with_events`]); 0 for runs without.
    pub events: u64,
}

/// The step just accepted, with its continuous extension: the state at any
/// `t0 + θ h`, `θ ∈ [0, 1]`, by Shampine's fourth-order interpolant of the
/// Dormand–Prince pair (Hairer's `dopri5` `CONTD5`):
///
/// `y(θ) = y0 + θ (Δ + (1 − θ) (b + θ (Δ − h k7 − b + (1 − θ) h Σ dⱼ kⱼ)))`
///
/// with `Δ = y1 − y0` and `b = h k1 − Δ`. It equals `y0` at `θ = 0` and
/// `y1` at `θ = 1` (to rounding), has slopes `f(y0)` and `f(y1)` there, and
/// is of order 4 in between (error `O(h⁵)`).
#[derive(Debug, Clone, Copy)]
pub struct DenseStep<'a, T> {
    t0: T,
    h: T,
    y0: &'a [T],
    y1: &'a [T],
    /// f at the stages, in the tableau's order (`k[0]` = f(y0), `k[6]` = f(y1)).
    k: [&'a [T]; 7],
}

impl<T: Real> DenseStep<'_, T> {
    /// Time at the start of the step (s).
    pub fn t0(&self) -> T {
        self.t0
    }
    /// Length of the step (s).
    pub fn h(&self) -> T {
        self.h
    }
    /// Length of the state vector.
    pub fn dim(&self) -> usize {
        self.y0.len()
    }
    /// The state at the start of the step.
    pub fn start(&self) -> &[T] {
        self.y0
    }
    /// The state at the end of the step (the fifth-order solution).
    pub fn end(&self) -> &[T] {
        self.y1
    }

    /// Component `i` of the state at `t0 + θ h` (`θ ∈ [0, 1]`).
    #[inline]
    pub fn component(&self, theta: T, i: usize) -> T {
        let h = self.h;
        let (y0, y1) = (self.y0[i], self.y1[i]);
        let k = |j: usize| self.k[j][i];
        let diff = y1 - y0;
        let b = h * k(0) - diff;
        let c4 = diff - h * k(6) - b;
        let mut s = T::zero();
        for (j, &d) in D.iter().enumerate() {
            if d != 0.0 {
                s += T::lit(d) * k(j);
            }
        }
        let c5 = h * s;
        let u = T::one() - theta;
        y0 + theta * (diff + u * (b + theta * (c4 + u * c5)))
    }

    /// Components `first .. first + out.len()` of the state at `t0 + θ h`
    /// into `out` (`θ ∈ [0, 1]`).
    pub fn dense_range(&self, theta: T, first: usize, out: &mut [T]) {
        for (c, o) in out.iter_mut().enumerate() {
            *o = self.component(theta, first + c);
        }
    }

    /// The whole state at `t0 + θ h` into `out` (length [`dim`](Self::dim)).
    pub fn dense(&self, theta: T, out: &mut [T]) {
        self.dense_range(theta, 0, out);
    }
}

/// Adaptive Dormand–Prince 5(4) integrator with relative and absolute
/// tolerances. Counts accepted and rejected steps in [`AdaptiveStats`].
#[derive(Debug, Clone)]
pub struct DormandPrince45<T: Real> {
    rtol: T,
    atol: T,
    /// Most steps one [`advance`](Self::advance) may take.
    pub max_steps: u64,
    k: [Vec<T>; 7],
    y0: Vec<T>,
    y1: Vec<T>,
    /// `k[0]` holds f(y, t) at the system's current state.
    fsal: bool,
    /// Step size to try next (s), from the last accepted step.
    h_next: Option<T>,
    /// The last accepted step: its start time and length (s), while its
    /// stages are still in the buffers (`k` after the first-same-as-last
    /// swap: `k[0]` = f(y1), `k[6]` = f(y0)).
    last: Option<(T, T)>,
    /// Most events one [`advance_with_events`](Self::advance_with_events)
    /// call stops at (see there).
    pub max_events: u64,
    stats: AdaptiveStats,
}

impl<T: Real> DormandPrince45<T> {
    /// The default relative tolerance.
    pub const DEFAULT_RTOL: f64 = 1e-6;
    /// The default absolute tolerance (in the units of each state component).
    pub const DEFAULT_ATOL: f64 = 1e-9;
    /// The default of [`max_events`](Self::max_events): events one call of
    /// [`advance_with_events`](Self::advance_with_events) stops at.
    pub const DEFAULT_MAX_EVENTS: u64 = 128;

    /// Makes an integrator with relative tolerance `rtol` and absolute
    /// tolerance `atol` (in the units of each state component).
    pub fn new(rtol: T, atol: T) -> Result<Self, OdeError> {
        let ok = |x: T| x.is_finite() && x >= T::zero();
        // an rtol of 1 or more asks for no correct digit at all
        if !ok(rtol) || !ok(atol) || rtol >= T::one() || (rtol == T::zero() && atol == T::zero()) {
            return Err(OdeError::InvalidTolerance {
                rtol: rtol.to_f64_lossy(),
                atol: atol.to_f64_lossy(),
            });
        }
        Ok(Self {
            rtol,
            atol,
            max_steps: 10_000_000,
            k: Default::default(),
            y0: Vec::new(),
            y1: Vec::new(),
            fsal: false,
            h_next: None,
            last: None,
            max_events: Self::DEFAULT_MAX_EVENTS,
            stats: AdaptiveStats::default(),
        })
    }

    /// Relative and absolute tolerance.
    pub fn tolerances(&self) -> (T, T) {
        (self.rtol, self.atol)
    }

    /// Changes the tolerances; keeps the step size and counters.
    pub fn set_tolerances(&mut self, rtol: T, atol: T) -> Result<(), OdeError> {
        let fresh = Self::new(rtol, atol)?;
        self.rtol = fresh.rtol;
        self.atol = fresh.atol;
        Ok(())
    }

    /// Counters since creation (or the last [`reset_stats`](Self::reset_stats)).
    pub fn stats(&self) -> AdaptiveStats {
        self.stats
    }

    /// Zeroes the counters.
    pub fn reset_stats(&mut self) {
        self.stats = AdaptiveStats::default();
    }

    /// The step size the next step will try first (s), if known.
    pub fn next_step_size(&self) -> Option<T> {
        self.h_next
    }

    /// Sets the step size the next step will try first (s); `None` lets it
    /// choose one as for a new problem. With the state, this is all an
    /// interrupted run needs to go on exactly as if it never stopped.
    pub fn set_next_step_size(&mut self, h: Option<T>) -> Result<(), OdeError> {
        if let Some(h) = h {
            check_dt(h)?;
        }
        self.h_next = h;
        Ok(())
    }

    /// Tells the integrator that the system's state was changed from outside
    /// (a collision, a user edit) so that the cached derivative is stale.
    pub fn invalidate(&mut self) {
        self.fsal = false;
        self.last = None;
    }

    /// The continuous extension of the step just accepted by
    /// [`try_step`](Self::try_step), while nothing has changed the state
    /// since (`None` otherwise).
    pub fn dense_step(&self) -> Option<DenseStep<'_, T>> {
        let (t0, h) = self.last?;
        let k = &self.k;
        Some(DenseStep {
            t0,
            h,
            y0: &self.y0,
            y1: &self.y1,
            // undo the first-same-as-last swap: stage 1 is in k[6], stage 7 in k[0]
            k: [&k[6], &k[1], &k[2], &k[3], &k[4], &k[5], &k[0]],
        })
    }

    /// Forgets the step size too, as for a new problem.
    pub fn reset(&mut self) {
        self.fsal = false;
        self.last = None;
        self.h_next = None;
    }

    /// The RMS of the error estimate `h Σ E_j k_j` over the scale
    /// `atol + rtol max(|y0|, |y1|)`, summed in eight lanes so that the loop
    /// vectorises (E₁ is zero and skipped).
    fn error_norm(&self, h: T, n: usize) -> T {
        let e: [T; 6] = [E[0], E[2], E[3], E[4], E[5], E[6]].map(T::lit);
        let k = [0, 2, 3, 4, 5, 6].map(|j| &self.k[j][..n]);
        let (y0, y1) = (&self.y0[..n], &self.y1[..n]);
        let (atol, rtol) = (self.atol, self.rtol);
        let term = |i: usize| {
            let mut sum = T::zero();
            for (ej, kj) in e.iter().zip(&k) {
                sum += *ej * kj[i];
            }
            let r = h * sum / (atol + rtol * y0[i].abs().max(y1[i].abs()));
            r * r
        };
        let mut lanes = [T::zero(); 8];
        let whole = n - n % 8;
        for base in (0..whole).step_by(8) {
            for (l, lane) in lanes.iter_mut().enumerate() {
                *lane += term(base + l);
            }
        }
        for (l, i) in (whole..n).enumerate() {
            lanes[l] += term(i);
        }
        let sum = ((lanes[0] + lanes[4]) + (lanes[1] + lanes[5]))
            + ((lanes[2] + lanes[6]) + (lanes[3] + lanes[7]));
        (sum / T::lit(n.max(1) as f64)).sqrt()
    }

    fn ensure_buffers(&mut self, n: usize) -> Result<(), OdeError> {
        if self.y0.len() != n {
            // the system grew or shrank (particles born or retired): the
            // cached derivative is stale, the step size still fits the
            // dynamics
            self.fsal = false;
        }
        for k in &mut self.k {
            ensure_len(k, n)?;
        }
        ensure_len(&mut self.y0, n)?;
        ensure_len(&mut self.y1, n)?;
        Ok(())
    }

    fn eval<S: OdeSystem<T> + ?Sized>(
        &mut self,
        sys: &mut S,
        stage: usize,
    ) -> Result<(), crate::DerivativeError> {
        self.stats.evaluations += 1;
        sys.derivative(&mut self.k[stage])
    }

    /// Hairer's starting step: an explicit Euler step of size h₀ with
    /// ‖h₀ f‖ ≈ 0.01 ‖y‖, corrected by the second derivative it reveals.
    fn initial_step<S: OdeSystem<T> + ?Sized>(
        &mut self,
        sys: &mut S,
        h_max: T,
    ) -> Result<T, crate::DerivativeError> {
        let t0 = sys.time();
        let (k0, rest) = self.k.split_at_mut(1);
        let f0 = &k0[0];
        let y0 = &self.y0;
        // borrow-friendly copies of the norms
        let scale = |i: usize| self.atol + self.rtol * y0[i].abs();
        let n = T::lit(y0.len().max(1) as f64);
        let mut d0 = T::zero();
        let mut d1 = T::zero();
        for i in 0..y0.len() {
            let s = scale(i);
            d0 += (y0[i] / s) * (y0[i] / s);
            d1 += (f0[i] / s) * (f0[i] / s);
        }
        let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
        let tiny = T::lit(1e-5);
        let mut h0 = if d0 < tiny || d1 < tiny {
            T::lit(1e-6)
        } else {
            T::lit(0.01) * d0 / d1
        };
        h0 = h0.min(h_max);
        // one Euler step and the derivative there
        axpy(&mut self.y1, y0, h0, f0);
        sys.set_state(&self.y1);
        sys.set_time(t0 + h0);
        self.stats.evaluations += 1;
        let res = sys.derivative(&mut rest[0]);
        sys.set_state(&self.y0);
        sys.set_time(t0);
        res?;
        let f1 = &rest[0];
        let mut d2 = T::zero();
        for i in 0..y0.len() {
            let r = (f1[i] - f0[i]) / scale(i);
            d2 += r * r;
        }
        let d2 = (d2 / n).sqrt() / h0;
        let h1 = if d1.max(d2) <= T::lit(1e-15) {
            (h0 * T::lit(1e-3)).max(T::lit(1e-6))
        } else {
            (T::lit(0.01) / d1.max(d2)).powf(T::lit(0.2))
        };
        Ok((T::lit(100.0) * h0).min(h1).min(h_max))
    }

    /// Takes one accepted step of at most `h_max` (s), retrying smaller steps
    /// as needed. Returns the size of the step taken. On error the system is
    /// left at the state and time it had before the call.
    pub fn try_step<S: OdeSystem<T> + ?Sized>(
        &mut self,
        sys: &mut S,
        h_max: T,
    ) -> Result<T, OdeError> {
        check_dt(h_max)?;
        self.last = None;
        let n = sys.dim();
        self.ensure_buffers(n)?;
        let t0 = sys.time();
        sys.get_state(&mut self.y0);
        let fail = |sys: &mut S, y0: &[T], e| {
            sys.set_state(y0);
            sys.set_time(t0);
            OdeError::Derivative {
                t: t0.to_f64_lossy(),
                source: e,
            }
        };

        // first stage, unless carried over from the last step
        if !self.fsal {
            if let Err(e) = self.eval(sys, 0) {
                return Err(fail(sys, &self.y0, e));
            }
            self.fsal = true;
        }
        let mut h = match self.h_next {
            Some(h) => h.min(h_max),
            None => match self.initial_step(sys, h_max) {
                Ok(h) => h,
                Err(e) => return Err(fail(sys, &self.y0, e)),
            },
        };
        let mut rejected_before = false;
        loop {
            // the clock cannot resolve a step this small
            if !(h > T::zero()) || t0 + h == t0 || !h.is_finite() {
                sys.set_state(&self.y0);
                sys.set_time(t0);
                self.fsal = false;
                return Err(OdeError::StepSizeUnderflow {
                    t: t0.to_f64_lossy(),
                    h: h.to_f64_lossy(),
                });
            }

            // stages 2..7
            for s in 1..7 {
                self.y1.copy_from_slice(&self.y0);
                for (j, &a) in A[s].iter().enumerate().take(s) {
                    if a != 0.0 {
                        let ha = h * T::lit(a);
                        for (y, &k) in self.y1.iter_mut().zip(&self.k[j]) {
                            *y += ha * k;
                        }
                    }
                }
                sys.set_state(&self.y1);
                sys.set_time(if s == 6 {
                    t0 + h
                } else {
                    t0 + h * T::lit(C[s])
                });
                if let Err(e) = self.eval(sys, s) {
                    self.fsal = true; // k[0] still belongs to y0
                    return Err(fail(sys, &self.y0, e));
                }
            }
            // y1 (stage 7's input) is the fifth-order solution; error estimate
            // into y0's scale, computed without another buffer
            let err = self.error_norm(h, n);

            if err <= T::one() {
                // accept: stage 7 is f at the new state
                self.stats.steps_accepted += 1;
                self.k.swap(0, 6);
                let grow = if err == T::zero() {
                    T::lit(5.0)
                } else {
                    (T::lit(0.9) * err.powf(T::lit(-0.2))).min(T::lit(5.0))
                };
                let grow = if rejected_before {
                    grow.min(T::one())
                } else {
                    grow
                };
                let grow = grow.max(T::lit(0.2));
                // keep the unclamped suggestion when the step was cut to h_max
                self.h_next = Some(match self.h_next {
                    Some(prev) if h == h_max && prev > h => prev.max(h * grow),
                    _ => h * grow,
                });
                sys.set_time(t0 + h);
                self.last = Some((t0, h));
                return Ok(h);
            }
            // reject: shrink and retry from y0
            self.stats.steps_rejected += 1;
            rejected_before = true;
            let shrink = if err.is_finite() {
                (T::lit(0.9) * err.powf(T::lit(-0.2))).max(T::lit(0.2))
            } else {
                T::lit(0.1)
            };
            h *= shrink.min(T::lit(0.9));
        }
    }

    /// Advances `sys` to time `t_end` (s) with as many accepted steps as the
    /// tolerance needs, landing on `t_end` exactly.
    pub fn advance(
        &mut self,
        sys: &mut dyn OdeSystem<T>,
        t_end: T,
    ) -> Result<AdaptiveStats, OdeError> {
        self.advance_with(sys, t_end, |_, _| Ok::<bool, OdeError>(false))
    }

    /// Like [`advance`](Self::advance), calling `after_step(sys, h)` after
    /// every accepted step of size `h` (s). The hook returns whether it
    /// changed the state (which invalidates the cached derivative), or an
    /// error that stops the run there (the state stays as the hook left it).
    pub fn advance_with<S, E>(
        &mut self,
        sys: &mut S,
        t_end: T,
        after_step: impl FnMut(&mut S, T) -> Result<bool, E>,
    ) -> Result<AdaptiveStats, E>
    where
        S: OdeSystem<T> + ?Sized,
        E: From<OdeError>,
    {
        let mut after_step = after_step;
        self.advance_with_events(sys, t_end, |_, _| None, |sys, h, _| after_step(sys, h))
    }

    /// Like [`advance_with`](Self::advance_with), with events: after every
    /// accepted step `event(sys, step)` is asked for the earliest event on
    /// it — the fraction `θ* ∈ (0, 1]` of the step ([`DenseStep`], the
    /// step's continuous extension, gives the state anywhere on it) at
    /// which something happens that the hook must answer, or `None`. The
    /// step is then *truncated at the event*: the state becomes the
    /// interpolant at `θ*`, the clock `t0 + θ* h`, the cached derivative is
    /// dropped (the next step starts from the event, with the step size the
    /// error control proposed), and `after_step(sys, θ* h, true)` responds
    /// (the hook's third argument: the step ended at an event). An event at
    /// `θ* = 1` keeps the step whole. Events are counted in
    /// [`AdaptiveStats::events`].
    ///
    /// At most [`max_events`](Self::max_events) events stop one call: past
    /// them `event` is not asked again in that call, and the steps are
    /// taken whole (the hook answers what it finds at their ends). A `θ*`
    /// that is not in `(0, 1]` (or NaN) is no event.
    pub fn advance_with_events<S, E>(
        &mut self,
        sys: &mut S,
        t_end: T,
        mut event: impl FnMut(&S, &DenseStep<'_, T>) -> Option<T>,
        mut after_step: impl FnMut(&mut S, T, bool) -> Result<bool, E>,
    ) -> Result<AdaptiveStats, E>
    where
        S: OdeSystem<T> + ?Sized,
        E: From<OdeError>,
    {
        let before = self.stats;
        let mut taken = 0u64;
        let mut events = 0u64;
        loop {
            let t = sys.time();
            let left = t_end - t;
            if !(left > T::zero()) || t + left == t {
                break;
            }
            if taken >= self.max_steps {
                return Err(OdeError::TooManySteps {
                    max_steps: self.max_steps,
                    t: t.to_f64_lossy(),
                    t_end: t_end.to_f64_lossy(),
                }
                .into());
            }
            let mut h = self.try_step(sys, left)?;
            let mut at_end = h == left;
            let mut at_event = false;
            if events < self.max_events
                && let Some(step) = self.dense_step()
                && let Some(theta) = event(sys, &step)
                && theta > T::zero()
                && theta <= T::one()
            {
                events += 1;
                self.stats.events += 1;
                at_event = true;
                if theta < T::one() {
                    self.truncate(sys, theta);
                    h = theta * h;
                    at_end = false;
                }
            }
            if at_end {
                sys.set_time(t_end);
            }
            taken += 1;
            if after_step(sys, h, at_event)? {
                self.invalidate();
            }
        }
        let now = self.stats;
        Ok(AdaptiveStats {
            steps_accepted: now.steps_accepted - before.steps_accepted,
            steps_rejected: now.steps_rejected - before.steps_rejected,
            evaluations: now.evaluations - before.evaluations,
            events: now.events - before.events,
        })
    }

    /// Puts `sys` at the interpolant of the step just accepted at
    /// `θ ∈ (0, 1)`, at time `t0 + θ h`, and drops the cached derivative.
    /// The interpolated state is written over `y1` component by component
    /// (each reads only its own component of the stages), so nothing is
    /// allocated; the next step overwrites the buffers anyway.
    fn truncate<S: OdeSystem<T> + ?Sized>(&mut self, sys: &mut S, theta: T) {
        let Some((t0, h)) = self.last else { return };
        for i in 0..self.y1.len() {
            let y = self.dense_step().expect("a step was just accepted");
            let value = y.component(theta, i);
            self.y1[i] = value;
        }
        sys.set_state(&self.y1);
        sys.set_time(t0 + theta * h);
        self.invalidate();
    }
}

impl<T: Real> Integrator<T> for DormandPrince45<T> {
    /// Advances by exactly `dt` (s), with as many internal steps as the
    /// tolerance needs.
    fn step(&mut self, sys: &mut dyn OdeSystem<T>, dt: T) -> Result<(), OdeError> {
        check_dt(dt)?;
        let t_end = sys.time() + dt;
        self.advance(sys, t_end).map(|_| ())
    }
}
