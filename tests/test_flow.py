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


# -- pickle, copy.deepcopy, run and frames (as ParticleSystem has them) ---------------


def _swirl(x, t):
    """A module-level field (pickle stores it by name): a turn about the
    origin that speeds up with time."""
    return (1.0 + t) * np.stack([-x[:, 1], x[:, 0]], axis=1)


def _flows():
    rng = np.random.default_rng(3)
    return [
        motes.FlowSystem(rng.normal(size=(7, 3)), motes.UniformFlow((0.5, -1.0, 2.0)), time=0.25),
        motes.FlowSystem(
            rng.normal(size=(7, 3)),
            motes.RotationFlow(center=(0.1, 0, -0.2), angular_velocity=(0, 2, 1)),
        ),
        motes.FlowSystem(
            rng.normal(size=(5, 2)), motes.RotationFlow(center=(1, 0), angular_velocity=-0.5)
        ),
        motes.FlowSystem(rng.normal(size=(6, 2)), _swirl),
    ]


def _same(a, b):
    return (
        a.positions.tobytes() == b.positions.tobytes()
        and a.time == b.time
        and a.rk45_step == b.rk45_step
        and a.tolerances == b.tolerances
    )


@pytest.mark.parametrize("copier", ["pickle", "deepcopy"])
@pytest.mark.parametrize("which", range(4))
def test_a_copied_flow_continues_bitwise_like_the_original(copier, which):
    import copy
    import pickle

    flow = _flows()[which]
    # rk45 with tolerances of its own, so that its step memory and tolerances matter
    flow.advance(0.3, rtol=1e-9, atol=1e-11)
    assert flow.rk45_step is not None and flow.tolerances == (1e-9, 1e-11)
    twin = pickle.loads(pickle.dumps(flow)) if copier == "pickle" else copy.deepcopy(flow)
    assert twin is not flow and _same(flow, twin)
    for system in (flow, twin):
        system.advance(0.7)  # the tolerances given before
        system.step(1e-2, "rk4", steps=13)
    assert _same(flow, twin)
    # the copy is its own: stepping it leaves the original where it was
    before = flow.positions.copy()
    twin.step(1e-2, steps=3)
    assert np.array_equal(flow.positions, before)


def test_the_flows_fields_pickle_as_they_were_given():
    import pickle

    u = pickle.loads(pickle.dumps(motes.UniformFlow((1.0, 2.0, 3.0))))
    assert u.velocity == [1.0, 2.0, 3.0]
    r = pickle.loads(pickle.dumps(motes.RotationFlow((1.0, 2.0), angular_velocity=0.5)))
    assert r.center == [1.0, 2.0] and r.angular_velocity == [0.5]
    flow = motes.FlowSystem([[0.0, 1.0]], _swirl)
    assert flow.field is _swirl
    lam = motes.FlowSystem([[0.0, 1.0]], lambda x, t: -x)
    with pytest.raises((pickle.PicklingError, AttributeError)):
        pickle.dumps(lam)


def test_run_and_frames_follow_the_closed_form_and_advance_frame_by_frame():
    # a rigid turn at ω about the origin: each frame on the circle at angle ω t
    omega, x0 = 0.8, np.array([[1.0, 0.0], [0.0, 2.0]])
    flow = motes.FlowSystem(x0, motes.RotationFlow(center=(0, 0), angular_velocity=omega))
    seen = flow.run(1.0, 10, callback=lambda s, f: (f.index, f.time, s.positions.copy()))
    assert [k for k, _, _ in seen] == list(range(11))
    for _, t, x in seen:
        c, s = math.cos(omega * t), math.sin(omega * t)
        np.testing.assert_allclose(x, x0 @ np.array([[c, -s], [s, c]]).T, atol=1e-8)
    assert flow.time == pytest.approx(1.0)
    # frames: the same steps as run's frame loop, one advance a frame
    twin = motes.FlowSystem(x0, motes.RotationFlow(center=(0, 0), angular_velocity=omega))
    for frame, (_, t, x) in zip(twin.frames(1.0, 10), seen, strict=True):
        assert frame.time == t and np.array_equal(twin.positions, x)
    # a fixed-step integrator takes steps of at most dt; stopping the loop stops the run
    fixed = motes.FlowSystem(x0, motes.UniformFlow((1.0, 0.0)))
    for frame in fixed.frames(2.0, 20, integrator="rk4", dt=1e-2):
        assert frame.steps == (0 if frame.index == 0 else 5)
        if frame.index == 3:
            break
    assert fixed.time == pytest.approx(3 / 20)
    np.testing.assert_allclose(fixed.positions, x0 + [3 / 20, 0.0], atol=1e-14)
    with pytest.raises(motes.InputError, match="fps"):
        fixed.frames(1.0, -1.0)
    with pytest.raises(motes.MotesError):
        fixed.run(0.1, 10, integrator="verlet", dt=1e-2)  # second order only
