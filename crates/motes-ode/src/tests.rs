//! Integrators against closed forms: orders of convergence, tolerance,
//! energy behaviour, and recovery from a failing derivative.

use super::*;

/// Harmonic oscillator q̈ = −ω² q, state [q, q̇]; exact solution
/// q = cos ωt, q̇ = −ω sin ωt from q(0) = 1, q̇(0) = 0.
struct Oscillator {
    q: f64,
    p: f64,
    t: f64,
    omega: f64,
    fail_at_eval: Option<usize>,
    evals: usize,
}

impl Oscillator {
    fn new(omega: f64) -> Self {
        Self {
            q: 1.0,
            p: 0.0,
            t: 0.0,
            omega,
            fail_at_eval: None,
            evals: 0,
        }
    }
    fn exact(&self, t: f64) -> (f64, f64) {
        ((self.omega * t).cos(), -self.omega * (self.omega * t).sin())
    }
    fn energy(&self) -> f64 {
        0.5 * self.p * self.p + 0.5 * self.omega * self.omega * self.q * self.q
    }
    fn tick(&mut self) -> Result<(), DerivativeError> {
        self.evals += 1;
        if Some(self.evals) == self.fail_at_eval {
            return Err("boom".into());
        }
        Ok(())
    }
}

impl OdeSystem<f64> for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn get_state(&self, y: &mut [f64]) {
        y[0] = self.q;
        y[1] = self.p;
    }
    fn set_state(&mut self, y: &[f64]) {
        self.q = y[0];
        self.p = y[1];
    }
    fn derivative(&mut self, dydt: &mut [f64]) -> Result<(), DerivativeError> {
        self.tick()?;
        dydt[0] = self.p;
        dydt[1] = -self.omega * self.omega * self.q;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn set_time(&mut self, t: f64) {
        self.t = t;
    }
}

impl SecondOrderSystem<f64> for Oscillator {
    fn split_state_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (
            std::slice::from_mut(&mut self.q),
            std::slice::from_mut(&mut self.p),
        )
    }
    fn acceleration(&mut self, a: &mut [f64]) -> Result<(), DerivativeError> {
        self.tick()?;
        a[0] = -self.omega * self.omega * self.q;
        Ok(())
    }
}

/// Global error at t = 1 after integrating with `steps` steps.
fn global_error(kind: IntegratorKind, steps: usize) -> f64 {
    let mut sys = Oscillator::new(2.0);
    let dt = 1.0 / steps as f64;
    let mut euler = ExplicitEuler::default();
    let mut mid = Midpoint::default();
    let mut rk4 = Rk4::default();
    let mut se = SymplecticEuler::default();
    let mut vv = VelocityVerlet::default();
    for _ in 0..steps {
        match kind {
            IntegratorKind::Euler => euler.step(&mut sys, dt).unwrap(),
            IntegratorKind::Midpoint => mid.step(&mut sys, dt).unwrap(),
            IntegratorKind::Rk4 => rk4.step(&mut sys, dt).unwrap(),
            IntegratorKind::SymplecticEuler => se.step(&mut sys, dt).unwrap(),
            IntegratorKind::Verlet => vv.step(&mut sys, dt).unwrap(),
            IntegratorKind::Rk45 => unreachable!(),
        }
    }
    assert!((sys.t - 1.0).abs() < 1e-12);
    let (q, p) = sys.exact(1.0);
    ((sys.q - q).powi(2) + (sys.p - p).powi(2)).sqrt()
}

#[test]
fn measured_order_of_every_fixed_step_integrator() {
    let expected = [
        (IntegratorKind::Euler, 1.0),
        (IntegratorKind::Midpoint, 2.0),
        (IntegratorKind::Rk4, 4.0),
        (IntegratorKind::SymplecticEuler, 1.0),
        (IntegratorKind::Verlet, 2.0),
    ];
    for (kind, order) in expected {
        // halve dt twice; the order is log2 of the error ratio
        let e1 = global_error(kind, 200);
        let e2 = global_error(kind, 400);
        let e3 = global_error(kind, 800);
        let p1 = (e1 / e2).log2();
        let p2 = (e2 / e3).log2();
        assert!(
            (p1 - order).abs() < 0.1,
            "{kind}: order {p1}, expected {order}"
        );
        assert!(
            (p2 - order).abs() < 0.1,
            "{kind}: order {p2}, expected {order}"
        );
    }
}

#[test]
fn rk45_meets_its_tolerance_and_error_scales_with_it() {
    let mut last = f64::INFINITY;
    for &tol in &[1e-4, 1e-6, 1e-8, 1e-10] {
        let mut sys = Oscillator::new(2.0);
        let mut dp = DormandPrince45::new(tol, tol * 1e-2).unwrap();
        let stats = dp.advance(&mut sys, 5.0).unwrap();
        assert_eq!(sys.t, 5.0, "lands on t_end exactly");
        let (q, p) = sys.exact(5.0);
        let err = ((sys.q - q).powi(2) + (sys.p - p).powi(2)).sqrt();
        // five radians-periods of global error stay within a small multiple
        // of the local tolerance on this problem (|y| ~ 2)
        assert!(err < 20.0 * tol, "tol {tol}: error {err}");
        assert!(err < last, "error shrinks with tolerance");
        last = err;
        assert!(stats.steps_accepted > 0);
        assert_eq!(
            stats.steps_accepted + stats.steps_rejected,
            dp.stats().steps_accepted + dp.stats().steps_rejected
        );
    }
}

/// y' = −k(t) y with k jumping from 1 to 200 at t = 1: the step that was
/// right before the jump is far too large after it.
struct Switch {
    y: f64,
    t: f64,
}

impl OdeSystem<f64> for Switch {
    fn dim(&self) -> usize {
        1
    }
    fn get_state(&self, y: &mut [f64]) {
        y[0] = self.y;
    }
    fn set_state(&mut self, y: &[f64]) {
        self.y = y[0];
    }
    fn derivative(&mut self, d: &mut [f64]) -> Result<(), DerivativeError> {
        let k = if self.t < 1.0 { 1.0 } else { 200.0 };
        d[0] = -k * self.y;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn set_time(&mut self, t: f64) {
        self.t = t;
    }
}

#[test]
fn rk45_rejects_steps_across_a_sudden_change_and_still_meets_tolerance() {
    let mut sys = Switch { y: 1.0, t: 0.0 };
    let mut dp = DormandPrince45::new(1e-8, 1e-12).unwrap();
    let smooth = dp.advance(&mut sys, 0.9).unwrap();
    let after = dp.advance(&mut sys, 1.02).unwrap();
    assert!(after.steps_rejected > 0, "{after:?}");
    assert!(smooth.steps_accepted > 0);
    let exact = (-1.0f64 - 200.0 * 0.02).exp();
    assert!(
        (sys.y - exact).abs() < 1e-8 * 10.0 + 1e-12 * 10.0,
        "{} vs {exact}",
        sys.y
    );
    let total = dp.stats();
    assert_eq!(
        total.steps_accepted,
        smooth.steps_accepted + after.steps_accepted
    );
    assert_eq!(
        total.steps_rejected,
        smooth.steps_rejected + after.steps_rejected
    );
}

#[test]
fn symplectic_energy_stays_bounded_while_explicit_euler_grows() {
    let omega = 2.0;
    let dt = 0.01;
    let steps = 100_000; // about 318 periods
    let e0 = Oscillator::new(omega).energy();

    let mut sys = Oscillator::new(omega);
    let mut euler = ExplicitEuler::default();
    for _ in 0..steps {
        euler.step(&mut sys, dt).unwrap();
    }
    // explicit Euler multiplies the energy by (1 + ω²dt²) every step
    let growth = (1.0 + omega * omega * dt * dt).powi(steps);
    assert!((sys.energy() / e0 / growth - 1.0).abs() < 1e-6);

    for kind in [IntegratorKind::SymplecticEuler, IntegratorKind::Verlet] {
        let mut sys = Oscillator::new(omega);
        let mut se = SymplecticEuler::default();
        let mut vv = VelocityVerlet::default();
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            if kind == IntegratorKind::Verlet {
                vv.step(&mut sys, dt).unwrap();
            } else {
                se.step(&mut sys, dt).unwrap();
            }
            worst = worst.max((sys.energy() / e0 - 1.0).abs());
        }
        // bounded by O(ω dt) for symplectic Euler, O((ω dt)²) for Verlet
        let bound = if kind == IntegratorKind::Verlet {
            (omega * dt).powi(2)
        } else {
            omega * dt
        };
        assert!(worst < bound, "{kind}: worst relative energy error {worst}");
    }
}

#[test]
fn failed_derivative_leaves_the_state_as_it_was() {
    for fail_at in 1..=4 {
        let mut sys = Oscillator::new(1.0);
        let mut rk4 = Rk4::default();
        rk4.step(&mut sys, 0.1).unwrap();
        let before = (sys.q, sys.p, sys.t);
        sys.fail_at_eval = Some(sys.evals + fail_at);
        let err = rk4.step(&mut sys, 0.1).unwrap_err();
        assert!(matches!(err, OdeError::Derivative { .. }));
        assert_eq!((sys.q, sys.p, sys.t), before, "rk4 stage {fail_at}");
    }
    for fail_at in 1..=2 {
        let mut sys = Oscillator::new(1.0);
        let mut vv = VelocityVerlet::default();
        vv.step(&mut sys, 0.1).unwrap();
        let before = (sys.q, sys.p, sys.t);
        sys.fail_at_eval = Some(sys.evals + fail_at);
        assert!(vv.step(&mut sys, 0.1).is_err());
        assert_eq!((sys.q, sys.p, sys.t), before, "verlet stage {fail_at}");
    }
    for fail_at in 1..=6 {
        let mut sys = Oscillator::new(1.0);
        let mut dp = DormandPrince45::new(1e-6, 1e-9).unwrap();
        dp.advance(&mut sys, 0.1).unwrap();
        let before = (sys.q, sys.p, sys.t);
        sys.fail_at_eval = Some(sys.evals + fail_at);
        assert!(dp.advance(&mut sys, 0.2).is_err());
        assert_eq!((sys.q, sys.p, sys.t), before, "rk45 stage {fail_at}");
    }
}

#[test]
fn bad_step_sizes_and_tolerances_are_refused() {
    let mut sys = Oscillator::new(1.0);
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Rk4::default().step(&mut sys, dt),
            Err(OdeError::InvalidStepSize { .. })
        ));
        assert!(matches!(
            SymplecticEuler::default().step(&mut sys, dt),
            Err(OdeError::InvalidStepSize { .. })
        ));
    }
    assert!(DormandPrince45::<f64>::new(-1.0, 1e-9).is_err());
    assert!(DormandPrince45::<f64>::new(0.0, 0.0).is_err());
    assert!(DormandPrince45::<f64>::new(f64::NAN, 1e-9).is_err());
}

#[test]
fn integrator_names_round_trip_and_unknown_names_list_the_valid_ones() {
    for kind in IntegratorKind::ALL {
        assert_eq!(kind.name().parse::<IntegratorKind>().unwrap(), kind);
    }
    let err = "rk5".parse::<IntegratorKind>().unwrap_err().to_string();
    for kind in IntegratorKind::ALL {
        assert!(err.contains(kind.name()), "{err}");
    }
}

#[test]
fn f32_path_converges_too() {
    struct Decay32 {
        y: f32,
        t: f32,
    }
    impl OdeSystem<f32> for Decay32 {
        fn dim(&self) -> usize {
            1
        }
        fn get_state(&self, y: &mut [f32]) {
            y[0] = self.y;
        }
        fn set_state(&mut self, y: &[f32]) {
            self.y = y[0];
        }
        fn derivative(&mut self, d: &mut [f32]) -> Result<(), DerivativeError> {
            d[0] = -self.y;
            Ok(())
        }
        fn time(&self) -> f32 {
            self.t
        }
        fn set_time(&mut self, t: f32) {
            self.t = t;
        }
    }
    let mut s = Decay32 { y: 1.0, t: 0.0 };
    let mut rk4 = Rk4::default();
    for _ in 0..10 {
        rk4.step(&mut s, 0.1).unwrap();
    }
    assert!((s.y - (-1.0f32).exp()).abs() < 1e-6);
}

/// A run cut in two — state, clock and next step size carried to a fresh
/// integrator — ends with the same bits as a run never cut.
#[test]
fn rk45_resumed_from_state_and_step_size_gives_the_same_bits() {
    let mut whole = Oscillator::new(3.0);
    let mut dp = DormandPrince45::new(1e-8, 1e-10).unwrap();
    for k in 1..=10 {
        dp.invalidate();
        dp.advance(&mut whole, f64::from(k) * 0.25).unwrap();
    }

    let mut first = Oscillator::new(3.0);
    let mut dp1 = DormandPrince45::new(1e-8, 1e-10).unwrap();
    for k in 1..=4 {
        dp1.invalidate();
        dp1.advance(&mut first, f64::from(k) * 0.25).unwrap();
    }
    let (q, p, t, h) = (first.q, first.p, first.t, dp1.next_step_size());
    assert!(h.is_some());
    let mut second = Oscillator::new(3.0);
    (second.q, second.p, second.t) = (q, p, t);
    let mut dp2 = DormandPrince45::new(1e-8, 1e-10).unwrap();
    dp2.set_next_step_size(h).unwrap();
    for k in 5..=10 {
        dp2.invalidate();
        dp2.advance(&mut second, f64::from(k) * 0.25).unwrap();
    }
    assert_eq!(
        (second.q.to_bits(), second.p.to_bits()),
        (whole.q.to_bits(), whole.p.to_bits())
    );
    assert!(dp2.set_next_step_size(Some(-1.0)).is_err());
    assert!(dp2.set_next_step_size(Some(f64::NAN)).is_err());
}

/// One accepted step of exactly `h` (s) of rk45 on `sys`, tolerances loose
/// enough that the first try is accepted.
fn one_step(sys: &mut dyn OdeSystem<f64>, h: f64) -> DormandPrince45<f64> {
    let mut dp = DormandPrince45::new(0.5, 1.0).unwrap();
    dp.set_next_step_size(Some(h)).unwrap();
    assert_eq!(dp.try_step(sys, h).unwrap(), h);
    assert_eq!(dp.stats().steps_rejected, 0);
    dp
}

/// The continuous extension of a step of the oscillator against cos and
/// sin: the state at the step's ends (exactly at θ = 0, to rounding at
/// θ = 1), and an error at mid-step that falls as h⁵ (local error of a
/// fourth-order interpolant).
#[test]
fn dense_output_is_exact_at_the_ends_and_fourth_order_between() {
    let mut errors = Vec::new();
    for h in [0.4, 0.2, 0.1, 0.05] {
        let mut sys = Oscillator::new(1.0);
        let dp = one_step(&mut sys, h);
        let step = dp.dense_step().expect("a step was accepted");
        assert_eq!((step.t0(), step.h(), step.dim()), (0.0, h, 2));
        let mut y = [0.0; 2];
        step.dense(0.0, &mut y);
        assert_eq!(y, [1.0, 0.0]);
        step.dense(1.0, &mut y);
        for (a, b) in y.iter().zip([sys.q, sys.p]) {
            assert!((a - b).abs() <= 4.0 * f64::EPSILON, "{a} vs {b}");
        }
        step.dense(0.5, &mut y);
        let (q, p) = sys.exact(0.5 * h);
        errors.push((y[0] - q).abs().max((y[1] - p).abs()));
        // one component alone is the same number
        assert_eq!(step.component(0.5, 1), y[1]);
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order > 4.6, "mid-step error ratio 2^{order}: {errors:?}");
    }
}

/// y' = 4t³ (state [y, t] so that the clock is a component): y = t⁴, a
/// polynomial of the interpolant's order, which it reproduces to rounding.
struct Quartic {
    y: [f64; 2],
    t: f64,
}

impl OdeSystem<f64> for Quartic {
    fn dim(&self) -> usize {
        2
    }
    fn get_state(&self, y: &mut [f64]) {
        y.copy_from_slice(&self.y);
    }
    fn set_state(&mut self, y: &[f64]) {
        self.y.copy_from_slice(y);
    }
    fn derivative(&mut self, d: &mut [f64]) -> Result<(), DerivativeError> {
        d[0] = 4.0 * self.y[1].powi(3);
        d[1] = 1.0;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn set_time(&mut self, t: f64) {
        self.t = t;
    }
}

#[test]
fn dense_output_reproduces_a_quartic() {
    let mut sys = Quartic {
        y: [1.0, 1.0],
        t: 1.0,
    };
    let dp = one_step(&mut sys, 0.5);
    let step = dp.dense_step().unwrap();
    for theta in [0.1, 0.3, 0.5, 0.77, 0.9] {
        let t = 1.0 + theta * 0.5;
        let (y, tt) = (step.component(theta, 0), step.component(theta, 1));
        assert!((tt - t).abs() < 1e-15);
        assert!(
            (y - t.powi(4)).abs() < 1e-14,
            "θ={theta}: {y} vs {}",
            t.powi(4)
        );
    }
}

/// A body falling from height 1 m under g = 9.81 m/s², state [x, v].
struct Fall {
    y: [f64; 2],
    t: f64,
}

impl OdeSystem<f64> for Fall {
    fn dim(&self) -> usize {
        2
    }
    fn get_state(&self, y: &mut [f64]) {
        y.copy_from_slice(&self.y);
    }
    fn set_state(&mut self, y: &[f64]) {
        self.y.copy_from_slice(y);
    }
    fn derivative(&mut self, d: &mut [f64]) -> Result<(), DerivativeError> {
        d[0] = self.y[1];
        d[1] = -9.81;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn set_time(&mut self, t: f64) {
        self.t = t;
    }
}

/// The first θ at which component 0 crosses 0 from above on the step,
/// by bisection to the last bit (the upper end, where it is below).
fn crossing(step: &DenseStep<'_, f64>) -> Option<f64> {
    if !(step.start()[0] > 0.0 && step.end()[0] < 0.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return Some(hi);
        }
        if step.component(mid, 0) < 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
}

/// The step that crosses the ground is truncated at the crossing: the
/// hook sees the clock at t* = √(2h/g) to 1e-12 s and the body on the
/// ground; the bounce it makes there (v → −v) brings the body back to
/// its height at 2t*, and the run lands on its end time.
#[test]
fn an_event_truncates_the_step_at_the_closed_form_root() {
    let (h0, g) = (1.0f64, 9.81f64);
    let t_star = (2.0 * h0 / g).sqrt();
    let mut sys = Fall {
        y: [h0, 0.0],
        t: 0.0,
    };
    let mut dp = DormandPrince45::new(1e-9, 1e-12).unwrap();
    let mut seen = Vec::new();
    let stats = dp
        .advance_with_events(
            &mut sys,
            2.0 * t_star,
            |_, step| crossing(step),
            |sys, _, at_event| {
                assert_eq!(at_event, sys.y[0] <= 0.0);
                if sys.y[0] <= 0.0 {
                    seen.push((sys.t, sys.y[0]));
                    sys.y[1] = -sys.y[1];
                    return Ok::<bool, OdeError>(true);
                }
                Ok(false)
            },
        )
        .unwrap();
    assert_eq!(stats.events, 1);
    assert_eq!(seen.len(), 1);
    let (t, x) = seen[0];
    assert!((t - t_star).abs() < 1e-12, "{t} vs {t_star}");
    assert!(x.abs() < 1e-12);
    assert_eq!(sys.t, 2.0 * t_star);
    assert!((sys.y[0] - h0).abs() < 1e-9, "{}", sys.y[0]);
    assert!(sys.y[1].abs() < 1e-9);
}

/// Past `max_events` a call stops asking: an event fn that always answers
/// mid-step stops it exactly that often, and the run still reaches its end.
#[test]
fn events_per_call_are_bounded() {
    let mut sys = Fall {
        y: [1.0, 0.0],
        t: 0.0,
    };
    let mut dp = DormandPrince45::new(1e-9, 1e-12).unwrap();
    dp.max_events = 7;
    let stats = dp
        .advance_with_events(
            &mut sys,
            0.3,
            |_, _| Some(0.5),
            |_, _, _| Ok::<bool, OdeError>(false),
        )
        .unwrap();
    assert_eq!(stats.events, 7);
    assert_eq!(sys.t, 0.3);
    assert!((sys.y[0] - (1.0 - 0.5 * 9.81 * 0.09)).abs() < 1e-12);
    // answers outside (0, 1] are no events
    for bad in [0.0, -1.0, 1.5, f64::NAN] {
        let t_end = sys.t + 0.1;
        let stats = dp
            .advance_with_events(
                &mut sys,
                t_end,
                |_, _| Some(bad),
                |_, _, _| Ok::<bool, OdeError>(false),
            )
            .unwrap();
        assert_eq!(stats.events, 0);
    }
}
