//! Fixed-step explicit Runge–Kutta methods: Euler, midpoint, RK4.

use crate::{Integrator, OdeError, OdeSystem, Real, check_dt, ensure_len};

/// Puts `sys` back at `(y0, t0)` and wraps the derivative's error.
fn restore<T: Real>(
    sys: &mut dyn OdeSystem<T>,
    y0: &[T],
    t0: T,
    source: crate::DerivativeError,
) -> OdeError {
    sys.set_state(y0);
    sys.set_time(t0);
    OdeError::Derivative {
        t: t0.to_f64_lossy(),
        source,
    }
}

/// `out = y + h * k`, element by element.
#[inline]
pub(crate) fn axpy<T: Real>(out: &mut [T], y: &[T], h: T, k: &[T]) {
    for ((o, &y), &k) in out.iter_mut().zip(y).zip(k) {
        *o = y + h * k;
    }
}

/// Explicit (forward) Euler: `y₁ = y₀ + dt f(y₀, t₀)`. Order 1; one
/// derivative evaluation per step.
#[derive(Debug, Default, Clone)]
pub struct ExplicitEuler<T: Real> {
    y: Vec<T>,
    k: Vec<T>,
}

impl<T: Real> Integrator<T> for ExplicitEuler<T> {
    fn step(&mut self, sys: &mut dyn OdeSystem<T>, dt: T) -> Result<(), OdeError> {
        check_dt(dt)?;
        let n = sys.dim();
        ensure_len(&mut self.y, n)?;
        ensure_len(&mut self.k, n)?;
        let t0 = sys.time();
        sys.get_state(&mut self.y);
        sys.derivative(&mut self.k)
            .map_err(|e| restore(sys, &self.y, t0, e))?;
        for (y, &k) in self.y.iter_mut().zip(&self.k) {
            *y += dt * k;
        }
        sys.set_state(&self.y);
        sys.set_time(t0 + dt);
        Ok(())
    }
}

/// Explicit midpoint: a half Euler step to the midpoint, then the whole step
/// with the midpoint's derivative. Order 2; two evaluations per step.
#[derive(Debug, Default, Clone)]
pub struct Midpoint<T: Real> {
    y0: Vec<T>,
    y: Vec<T>,
    k: Vec<T>,
}

impl<T: Real> Integrator<T> for Midpoint<T> {
    fn step(&mut self, sys: &mut dyn OdeSystem<T>, dt: T) -> Result<(), OdeError> {
        check_dt(dt)?;
        let n = sys.dim();
        ensure_len(&mut self.y0, n)?;
        ensure_len(&mut self.y, n)?;
        ensure_len(&mut self.k, n)?;
        let t0 = sys.time();
        let half = T::lit(0.5) * dt;
        sys.get_state(&mut self.y0);

        // k1 = f(y0, t0); go to the midpoint y0 + dt/2 k1
        sys.derivative(&mut self.k)
            .map_err(|e| restore(sys, &self.y0, t0, e))?;
        axpy(&mut self.y, &self.y0, half, &self.k);
        sys.set_state(&self.y);
        sys.set_time(t0 + half);

        // k2 = f(midpoint); y1 = y0 + dt k2
        sys.derivative(&mut self.k)
            .map_err(|e| restore(sys, &self.y0, t0, e))?;
        axpy(&mut self.y, &self.y0, dt, &self.k);
        sys.set_state(&self.y);
        sys.set_time(t0 + dt);
        Ok(())
    }
}

/// The classical fourth-order Runge–Kutta method. Order 4; four evaluations
/// per step.
#[derive(Debug, Default, Clone)]
pub struct Rk4<T: Real> {
    y0: Vec<T>,
    y: Vec<T>,
    k: Vec<T>,
    sum: Vec<T>,
}

impl<T: Real> Integrator<T> for Rk4<T> {
    fn step(&mut self, sys: &mut dyn OdeSystem<T>, dt: T) -> Result<(), OdeError> {
        check_dt(dt)?;
        let n = sys.dim();
        for buf in [&mut self.y0, &mut self.y, &mut self.k, &mut self.sum] {
            ensure_len(buf, n)?;
        }
        let t0 = sys.time();
        let half = T::lit(0.5) * dt;
        let two = T::lit(2.0);
        sys.get_state(&mut self.y0);

        // k1 at (y0, t0); sum accumulates k1 + 2 k2 + 2 k3 + k4
        sys.derivative(&mut self.k)
            .map_err(|e| restore(sys, &self.y0, t0, e))?;
        self.sum.copy_from_slice(&self.k);

        // k2 at (y0 + dt/2 k1, t0 + dt/2), k3 at (y0 + dt/2 k2, t0 + dt/2)
        for _ in 0..2 {
            axpy(&mut self.y, &self.y0, half, &self.k);
            sys.set_state(&self.y);
            sys.set_time(t0 + half);
            sys.derivative(&mut self.k)
                .map_err(|e| restore(sys, &self.y0, t0, e))?;
            for (s, &k) in self.sum.iter_mut().zip(&self.k) {
                *s += two * k;
            }
        }

        // k4 at (y0 + dt k3, t0 + dt)
        axpy(&mut self.y, &self.y0, dt, &self.k);
        sys.set_state(&self.y);
        sys.set_time(t0 + dt);
        sys.derivative(&mut self.k)
            .map_err(|e| restore(sys, &self.y0, t0, e))?;

        // y1 = y0 + dt/6 (k1 + 2 k2 + 2 k3 + k4)
        let sixth = dt / T::lit(6.0);
        for (((y, &y0), &s), &k4) in self.y.iter_mut().zip(&self.y0).zip(&self.sum).zip(&self.k) {
            *y = y0 + sixth * (s + k4);
        }
        sys.set_state(&self.y);
        sys.set_time(t0 + dt);
        Ok(())
    }
}
