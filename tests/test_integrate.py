"""The generic solver interface: any Python object, any first-order integrator."""

import math

import numpy as np
import pytest

import motes


class Oscillator:
    """A user ODE in Witkin's interface: y = [q, p], q' = p, p' = −ω² q."""

    def __init__(self, omega=2.0):
        self.omega = omega
        self.y = np.array([1.0, 0.0])
        self.time = 0.0

    def dim(self):
        return 2

    def get_state(self):
        return self.y.copy()

    def set_state(self, y):
        self.y = np.array(y)

    def derivative(self):
        return np.array([self.y[1], -(self.omega**2) * self.y[0]])


class Clock:
    """y' = t: checks that integrators set the clock at their stages."""

    def __init__(self):
        self.y = np.zeros(1)
        self.time = 0.0

    def dim(self):
        return 1

    def get_state(self):
        return self.y

    def set_state(self, y):
        self.y = y

    def derivative(self):
        return np.array([self.time])


@pytest.mark.parametrize("integrator, order", [("euler", 1), ("midpoint", 2), ("rk4", 4)])
def test_user_ode_converges_at_the_integrators_order(integrator, order):
    def error(n):
        sys = Oscillator()
        motes.integrate(sys, 1.0 / n, steps=n, integrator=integrator)
        return math.hypot(sys.y[0] - math.cos(2.0), sys.y[1] + 2.0 * math.sin(2.0))

    p = math.log2(error(200) / error(400))
    assert abs(p - order) < 0.1


def test_rk45_on_a_user_ode():
    sys = Oscillator()
    stats = motes.integrate(sys, 1.0, steps=3, integrator="rk45", rtol=1e-10, atol=1e-12)
    assert sys.time == pytest.approx(3.0)
    assert sys.y[0] == pytest.approx(math.cos(6.0), abs=1e-8)
    assert stats.steps_accepted > 3 and stats.evaluations > 6 * 3


def test_stage_times_are_set():
    # y = t²/2; midpoint and rk4 integrate a linear-in-t derivative exactly
    for integrator in ("midpoint", "rk4"):
        sys = Clock()
        motes.integrate(sys, 0.1, steps=10, integrator=integrator)
        assert sys.y[0] == pytest.approx(0.5, abs=1e-14)
        assert sys.time == pytest.approx(1.0)


def test_bad_user_systems():
    with pytest.raises(TypeError, match="lacks derivative, time"):

        class Half:
            def dim(self):
                return 1

            def get_state(self):
                return [0.0]

            def set_state(self, y):
                pass

        motes.integrate(Half(), 0.1)

    class WrongLength(Oscillator):
        def derivative(self):
            return np.zeros(3)

    with pytest.raises(
        ValueError, match=r"derivative\(\) must have shape \(2,\) to match dim\(\), got \(3,\)"
    ):
        motes.integrate(WrongLength(), 0.1)

    class Raises(Oscillator):
        def derivative(self):
            raise ZeroDivisionError("oops")

    sys = Raises()
    with pytest.raises(ZeroDivisionError):
        motes.integrate(sys, 0.1, integrator="rk4")
    assert sys.time == 0.0 and sys.y[0] == 1.0, "the failed step is undone"

    with pytest.raises(motes.InputError, match="needs a second-order"):
        motes.integrate(Oscillator(), 0.1, integrator="verlet")
    with pytest.raises(motes.InputError, match="unknown integrator 'rk3'"):
        motes.integrate(Oscillator(), 0.1, integrator="rk3")
    with pytest.raises(motes.InputError, match="dt must be positive"):
        motes.integrate(Oscillator(), -0.1)
