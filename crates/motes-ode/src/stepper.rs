//! Every integrator behind one name-driven entry point.

use crate::{
    DormandPrince45, ExplicitEuler, Integrator, IntegratorKind, Midpoint, OdeError, OdeSystem,
    Real, Rk4, SecondOrderIntegrator, SecondOrderSystem, SymplecticEuler, VelocityVerlet,
};

/// One instance of each integrator, so a caller can switch by
/// [`IntegratorKind`] from step to step; each keeps its scratch buffers, so
/// switching allocates only the first time a kind is used.
#[derive(Debug, Clone)]
pub struct Stepper<T: Real> {
    euler: ExplicitEuler<T>,
    midpoint: Midpoint<T>,
    rk4: Rk4<T>,
    /// The adaptive integrator, with its tolerances, step-size memory and counters.
    pub rk45: DormandPrince45<T>,
    symplectic_euler: SymplecticEuler<T>,
    verlet: VelocityVerlet<T>,
}

impl<T: Real> Default for Stepper<T> {
    /// rk45 with its default tolerances ([`DormandPrince45::DEFAULT_RTOL`],
    /// [`DormandPrince45::DEFAULT_ATOL`]).
    fn default() -> Self {
        Self {
            euler: Default::default(),
            midpoint: Default::default(),
            rk4: Default::default(),
            rk45: DormandPrince45::new(
                T::lit(DormandPrince45::<T>::DEFAULT_RTOL),
                T::lit(DormandPrince45::<T>::DEFAULT_ATOL),
            )
            .expect("default tolerances are valid"),
            symplectic_euler: Default::default(),
            verlet: Default::default(),
        }
    }
}

impl<T: Real> Stepper<T> {
    /// Tells the integrators that carry a derivative from step to step
    /// (rk45, velocity Verlet) that the state was changed from outside.
    pub fn invalidate(&mut self) {
        self.rk45.invalidate();
        self.verlet.invalidate();
    }

    /// One step of `dt` (s) on a first-order system. rk45 covers `dt` with as
    /// many internal steps as its tolerance needs. The symplectic kinds
    /// refuse with [`OdeError::NeedsSecondOrder`].
    pub fn step(
        &mut self,
        kind: IntegratorKind,
        sys: &mut dyn OdeSystem<T>,
        dt: T,
    ) -> Result<(), OdeError> {
        match kind {
            IntegratorKind::Euler => self.euler.step(sys, dt),
            IntegratorKind::Midpoint => self.midpoint.step(sys, dt),
            IntegratorKind::Rk4 => self.rk4.step(sys, dt),
            IntegratorKind::Rk45 => self.rk45.step(sys, dt),
            IntegratorKind::SymplecticEuler | IntegratorKind::Verlet => {
                Err(OdeError::NeedsSecondOrder { name: kind.name() })
            }
        }
    }

    /// One step of `dt` (s) on a second-order system; every kind works.
    pub fn step_second_order(
        &mut self,
        kind: IntegratorKind,
        sys: &mut dyn SecondOrderSystem<T>,
        dt: T,
    ) -> Result<(), OdeError> {
        match kind {
            IntegratorKind::SymplecticEuler => self.symplectic_euler.step(sys, dt),
            IntegratorKind::Verlet => self.verlet.step(sys, dt),
            _ => self.step(kind, sys, dt),
        }
    }
}
