//! Particles in a flow field: the first-order system `x' = g(x, t)`.
//!
//! The lecture's first example: velocity is dictated by a driving function,
//! and each particle traces an integral curve of the field. Same integrators
//! as everything else, through the same solver interface; the symplectic
//! ones need a velocity state and are refused.

use motes_ode::{
    AdaptiveStats, DerivativeError, IntegratorKind, OdeError, OdeSystem, Real, Stepper,
};

use crate::MotesError;
use crate::math::{check_dim, check_duration, check_finite, check_vector, fixed_steps};

/// A velocity field `g(x, t)` (m/s) evaluated over whole arrays.
pub trait FlowField<T: Real>: Send + Sync {
    /// A short name for messages.
    fn name(&self) -> String;
    /// Checks the field against the dimension of the system.
    fn bind(&mut self, dim: usize) -> Result<(), MotesError>;
    /// Writes `g(x, t)` for every row of `x` (m, `n × dim`) into `g` (m/s).
    fn velocity(&mut self, x: &[T], dim: usize, t: T, g: &mut [T]) -> Result<(), MotesError>;
}

/// The same velocity `u` (m/s) everywhere: integral curves are straight lines.
#[derive(Debug, Clone, PartialEq)]
pub struct UniformFlow<T> {
    u: Vec<T>,
}

impl<T: Real> UniformFlow<T> {
    /// A uniform flow of velocity `u` (m/s).
    pub fn new(u: &[T]) -> Result<Self, MotesError> {
        check_vector("UniformFlow velocity", u)?;
        Ok(Self { u: u.to_vec() })
    }
}

impl<T: Real> FlowField<T> for UniformFlow<T> {
    fn name(&self) -> String {
        "UniformFlow".into()
    }
    fn bind(&mut self, dim: usize) -> Result<(), MotesError> {
        check_dim("UniformFlow velocity", self.u.len(), dim)
    }
    fn velocity(&mut self, _x: &[T], dim: usize, _t: T, g: &mut [T]) -> Result<(), MotesError> {
        for g in g.chunks_exact_mut(dim) {
            g.copy_from_slice(&self.u);
        }
        Ok(())
    }
}

/// Rigid rotation `g = ω × (x − c)`: integral curves are circles about `c`.
/// In 2-D `ω` is one number (rad/s, counter-clockwise positive); in 3-D a
/// vector (rad/s) along the axis.
#[derive(Debug, Clone, PartialEq)]
pub struct RotationFlow<T> {
    center: Vec<T>,
    omega: Vec<T>,
}

impl<T: Real> RotationFlow<T> {
    /// A rotation about `center` (m) with angular velocity `omega` (rad/s):
    /// one value in 2-D, three in 3-D.
    pub fn new(center: &[T], omega: &[T]) -> Result<Self, MotesError> {
        check_vector("RotationFlow center", center)?;
        let want = if center.len() == 2 { 1 } else { 3 };
        if omega.len() != want || omega.iter().any(|w| !w.is_finite()) {
            return Err(MotesError::Shape {
                what: "RotationFlow angular_velocity".into(),
                expected: format!("{want} finite value(s) for a {}-D center", center.len()),
                got: format!("{omega:?}"),
            });
        }
        Ok(Self {
            center: center.to_vec(),
            omega: omega.to_vec(),
        })
    }
}

impl<T: Real> FlowField<T> for RotationFlow<T> {
    fn name(&self) -> String {
        "RotationFlow".into()
    }
    fn bind(&mut self, dim: usize) -> Result<(), MotesError> {
        check_dim("RotationFlow center", self.center.len(), dim)
    }
    fn velocity(&mut self, x: &[T], dim: usize, _t: T, g: &mut [T]) -> Result<(), MotesError> {
        let c = &self.center;
        let w = &self.omega;
        for (x, g) in x.chunks_exact(dim).zip(g.chunks_exact_mut(dim)) {
            if dim == 2 {
                let (rx, ry) = (x[0] - c[0], x[1] - c[1]);
                g[0] = -w[0] * ry;
                g[1] = w[0] * rx;
            } else {
                let r = [x[0] - c[0], x[1] - c[1], x[2] - c[2]];
                g[0] = w[1] * r[2] - w[2] * r[1];
                g[1] = w[2] * r[0] - w[0] * r[2];
                g[2] = w[0] * r[1] - w[1] * r[0];
            }
        }
        Ok(())
    }
}

/// State of a flow system, seen through the solver interface (`y = x`).
struct FlowState<T: Real> {
    dim: usize,
    x: Vec<T>,
    t: T,
    field: Box<dyn FlowField<T>>,
}

impl<T: Real> OdeSystem<T> for FlowState<T> {
    fn dim(&self) -> usize {
        self.x.len()
    }
    fn get_state(&self, y: &mut [T]) {
        y.copy_from_slice(&self.x);
    }
    fn set_state(&mut self, y: &[T]) {
        self.x.copy_from_slice(y);
    }
    fn derivative(&mut self, dydt: &mut [T]) -> Result<(), DerivativeError> {
        let t = self.t;
        self.field
            .velocity(&self.x, self.dim, t, dydt)
            .map_err(|e| -> DerivativeError {
                Box::new(match e {
                    e @ MotesError::Force { .. } => e,
                    other => MotesError::Force {
                        force: self.field.name(),
                        t: t.to_f64_lossy(),
                        source: Box::new(other),
                    },
                })
            })
    }
    fn time(&self) -> T {
        self.t
    }
    fn set_time(&mut self, t: T) {
        self.t = t;
    }
}

/// Massless particles carried by a flow field, `x' = g(x, t)`.
pub struct FlowSystem<T: Real> {
    state: FlowState<T>,
    stepper: Stepper<T>,
    /// Asked between blocks of steps of long calls (see [`crate::interrupt`]).
    interrupt: Option<crate::Interrupt>,
}

impl<T: Real> FlowSystem<T> {
    /// Particles at `x` (m, `n × dim`, dim 2 or 3) in the field `field`.
    pub fn new(dim: usize, x: &[T], mut field: Box<dyn FlowField<T>>) -> Result<Self, MotesError> {
        if dim != 2 && dim != 3 {
            return Err(MotesError::InvalidDimension { dim });
        }
        if !x.len().is_multiple_of(dim) {
            return Err(MotesError::Shape {
                what: "positions".into(),
                expected: format!("(n, {dim})"),
                got: format!("{} values", x.len()),
            });
        }
        check_finite("positions", x, dim)?;
        field.bind(dim)?;
        Ok(Self {
            state: FlowState {
                dim,
                x: x.to_vec(),
                t: T::zero(),
                field,
            },
            stepper: Stepper::default(),
            interrupt: None,
        })
    }

    /// Spatial dimension.
    pub fn dim(&self) -> usize {
        self.state.dim
    }
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.state.x.len() / self.state.dim
    }
    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.state.x.is_empty()
    }
    /// Positions (m), `n × dim`.
    pub fn positions(&self) -> &[T] {
        &self.state.x
    }
    /// Replaces the positions (m), same shape.
    pub fn set_positions(&mut self, x: &[T]) -> Result<(), MotesError> {
        if x.len() != self.state.x.len() {
            return Err(MotesError::Shape {
                what: "positions".into(),
                expected: format!("({}, {})", self.len(), self.dim()),
                got: format!("{} values", x.len()),
            });
        }
        check_finite("positions", x, self.dim())?;
        self.state.x.copy_from_slice(x);
        Ok(())
    }
    /// Time (s).
    pub fn time(&self) -> T {
        self.state.t
    }
    /// Sets the time (s).
    pub fn set_time(&mut self, t: T) {
        self.state.t = t;
    }
    /// The step size (s) rk45 will try first on its next step, once it has
    /// taken one. Saved with the state in a checkpoint.
    pub fn rk45_next_step(&self) -> Option<T> {
        self.stepper.rk45.next_step_size()
    }

    /// Restores the step size rk45 tries next (s), from a checkpoint.
    pub fn set_rk45_next_step(&mut self, h: Option<T>) -> Result<(), MotesError> {
        self.stepper
            .rk45
            .set_next_step_size(h)
            .map_err(MotesError::Ode)
    }

    /// Sets the tolerances of rk45.
    pub fn set_tolerances(&mut self, rtol: T, atol: T) -> Result<(), MotesError> {
        self.stepper
            .rk45
            .set_tolerances(rtol, atol)
            .map_err(MotesError::Ode)
    }

    /// Advances by `duration` (s): rk45 picks its steps; fixed-step kinds
    /// take `⌈duration/dt⌉` equal steps of at most `dt`. Returns the counts.
    pub fn advance(
        &mut self,
        duration: T,
        kind: IntegratorKind,
        dt: Option<T>,
    ) -> Result<AdaptiveStats, MotesError> {
        if kind.needs_second_order() {
            return Err(MotesError::Ode(OdeError::NeedsSecondOrder {
                name: kind.name(),
            }));
        }
        let t_end = self.state.t + duration;
        if kind == IntegratorKind::Rk45 {
            check_duration(duration)?;
            self.stepper.rk45.invalidate();
            let mut poll = crate::interrupt::Poller::new(self.interrupt);
            let stats = self
                .stepper
                .rk45
                .advance_with(&mut self.state, t_end, |s, _| {
                    if poll.stop() {
                        return Err(MotesError::Interrupted {
                            t: s.t.to_f64_lossy(),
                        });
                    }
                    Ok(false)
                })?;
            self.check()?;
            return Ok(stats);
        }
        let (n, h) = fixed_steps(duration, kind, dt)?;
        if n > 0 {
            self.step(h, kind, n)?;
            self.state.t = t_end;
        }
        Ok(AdaptiveStats {
            steps_accepted: n,
            steps_rejected: 0,
            evaluations: n * kind.evaluations_per_step().unwrap_or(0),
            events: 0,
        })
    }

    fn check(&self) -> Result<(), MotesError> {
        match self.state.x.iter().position(|c| !c.is_finite()) {
            None => Ok(()),
            Some(i) => Err(MotesError::NonFiniteState {
                particle: i / self.state.dim,
                t: self.state.t.to_f64_lossy(),
            }),
        }
    }

    /// Advances by `steps` steps of `dt` (s).
    pub fn step(&mut self, dt: T, kind: IntegratorKind, steps: u64) -> Result<(), MotesError> {
        if !(dt > T::zero() && dt.is_finite()) {
            return Err(MotesError::Ode(OdeError::InvalidStepSize {
                dt: dt.to_f64_lossy(),
            }));
        }
        if kind.needs_second_order() {
            return Err(MotesError::Ode(OdeError::NeedsSecondOrder {
                name: kind.name(),
            }));
        }
        crate::interrupt::check_steps(steps as f64, "steps")?;
        self.stepper.rk45.invalidate();
        let check = self.interrupt;
        let mut block = 1;
        let this = std::cell::RefCell::new(self);
        crate::interrupt::in_blocks(
            steps,
            check,
            &mut block,
            |k| {
                let mut f = this.borrow_mut();
                for _ in 0..k {
                    let FlowSystem { state, stepper, .. } = &mut *f;
                    stepper.step(kind, state, dt)?;
                    f.check()?;
                }
                Ok(())
            },
            || this.borrow().state.t.to_f64_lossy(),
        )
    }

    /// Installs (or removes) the check that long calls ask between blocks
    /// of steps (see [`World::set_interrupt`](crate::World::set_interrupt)).
    pub fn set_interrupt(&mut self, check: Option<crate::Interrupt>) {
        self.interrupt = check;
    }
}
