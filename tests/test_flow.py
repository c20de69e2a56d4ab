"""Particles in a flow field trace the integral curves of x' = g(x, t)."""

import math

import numpy as np
import pytest

import motes


def test_rotation_flow_traces_circles_2d():
    x0 = np.array([[1.0, 0.0], [0.0, 2.0], [-0.5, -0.5]])
    omega = 0.7
    fs = motes.FlowSystem(x0, field=motes.RotationFlow(center=(0, 0), angular_velocity=omega))
    fs.step(1e-2, integrator="rk4", steps=500)
    th = omega * 5.0
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    np.testing.assert_allclose(fs.positions, x0 @ rot.T, atol=1e-9)
    assert fs.time == pytest.approx(5.0)


def test_rotation_flow_about_an_axis_3d():
    x0 = np.array([[1.0, 0.3, 0.0]])
    fs = motes.FlowSystem(
        x0, field=motes.RotationFlow(center=(0, 0, 0), angular_velocity=(0, 2, 0))
    )
    fs.advance(math.pi / 4, integrator="rk45", rtol=1e-10, atol=1e-12)  # ω t = π/2
    # a quarter turn about +y carries +x to −z; the y component is untouched
    np.testing.assert_allclose(fs.positions, [[0.0, 0.3, -1.0]], atol=1e-8)


def test_uniform_flow_is_a_straight_line():
    fs = motes.FlowSystem(np.zeros((2, 3)), field=motes.UniformFlow(velocity=(1, -2, 0.5)))
    fs.step(0.1, integrator="euler", steps=10)
    np.testing.assert_allclose(fs.positions, [[1, -2, 0.5]] * 2, atol=1e-14)


def test_python_field_of_time_matches_its_integral_curve():
    # x' = (cos t, −x_y): x = sin t + x0, y = y0 e^{−t}
    def field(x, t):
        return np.stack([np.full(len(x), np.cos(t)), -x[:, 1]], axis=1)

    x0 = np.array([[0.0, 1.0], [2.0, -3.0]])
    fs = motes.FlowSystem(x0, field=field)
    fs.step(1e-3, integrator="rk4", steps=2000)
    want = np.stack([x0[:, 0] + math.sin(2.0), x0[:, 1] * math.exp(-2.0)], axis=1)
    np.testing.assert_allclose(fs.positions, want, atol=1e-11)


def test_convergence_order_on_a_flow():
    def error(integrator, n):
        fs = motes.FlowSystem([[1.0, 0.0]], field=motes.RotationFlow(center=(0, 0)))
        fs.step(1.0 / n, integrator=integrator, steps=n)
        return np.hypot(*(fs.positions[0] - [math.cos(1), math.sin(1)]))

    for integrator, order in (("euler", 1), ("midpoint", 2), ("rk4", 4)):
        p = math.log2(error(integrator, 100) / error(integrator, 200))
        assert abs(p - order) < 0.1, (integrator, p)


def test_flow_errors():
    with pytest.raises(ValueError, match=r"positions must have shape \(n, 2\) or \(n, 3\)"):
        motes.FlowSystem(np.zeros((3, 4)), field=motes.UniformFlow((0, 0, 0)))
    with pytest.raises(motes.InputError, match="needs a second-order"):
        fs = motes.FlowSystem(np.zeros((1, 2)), field=motes.UniformFlow((1, 0)))
        fs.step(1e-3, integrator="symplectic_euler")
    with pytest.raises(ValueError, match="UniformFlow velocity must have shape"):
        motes.FlowSystem(np.zeros((1, 2)), field=motes.UniformFlow((1, 0, 0)))
    with pytest.raises(TypeError, match="field must be UniformFlow, RotationFlow or a callable"):
        motes.FlowSystem(np.zeros((1, 2)), field=3)
    fs = motes.FlowSystem(np.zeros((2, 2)), field=lambda x, t: x[:1])
    with pytest.raises(motes.ForceError, match=r"returned shape \(1, 2\), expected \(2, 2\)"):
        fs.step(1e-3)
