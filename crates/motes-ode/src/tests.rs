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
