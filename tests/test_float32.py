"""The float32 path: the same API and the same physics, to float32 tolerances."""

import math

import numpy as np
import pytest

import motes

G = 9.81


def oscillator(dtype, k=40.0, m=0.25, amplitude=0.1):
    ps = motes.ParticleSystem(dim=3, dtype=dtype)
    ps.add_particles([[0, 0, 0], [1.0 + amplitude, 0, 0]], masses=m)
    ps.pin(0)
    ps.add_force(motes.Springs([[0, 1]], stiffness=k, rest_lengths=1.0))
    return ps, math.sqrt(k / m)


def test_dtype_and_arrays():
    ps = motes.ParticleSystem(dim=2, dtype="float32")
    assert ps.dtype == np.float32
    ps.add_particles(np.zeros((3, 2)), masses=[1, 2, 3])
    for arr in (ps.positions, ps.velocities, ps.masses, ps.momentum(), ps.compute_forces()):
        assert arr.dtype == np.float32
    assert motes.ParticleSystem().dtype == np.float64
    assert motes.ParticleSystem(dtype=np.float32).dtype == np.float32
    assert "float32" in repr(ps)
    with pytest.raises(motes.InputError, match="dtype must be float32 or float64"):
        motes.ParticleSystem(dtype="int8")
    with pytest.raises(motes.InputError, match="dtype must be float32 or float64"):
        motes.ParticleSystem(dtype="no such type")


@pytest.mark.parametrize(
    "integrator, order", [("euler", 1), ("symplectic_euler", 1), ("midpoint", 2), ("verlet", 2)]
)
def test_convergence_order_in_float32(integrator, order):
    def error(steps, t_end=1.1):
        ps, omega = oscillator("float32")
        ps.step(t_end / steps, integrator=integrator, steps=steps)
        x, v = ps.positions[1, 0] - 1.0, ps.velocities[1, 0]
        return math.hypot(
            x - 0.1 * math.cos(omega * t_end), (v + 0.1 * omega * math.sin(omega * t_end)) / omega
        )

    # first-order errors need more steps to be asymptotic; second-order ones
    # must stay well above float32's rounding
    steps = (400, 800, 1600) if order == 1 else (100, 200, 400)
    errors = [error(n) for n in steps]
    for a, b in zip(errors, errors[1:], strict=False):
        assert abs(math.log2(a / b) - order) < 0.2, (integrator, errors)


def test_projectile_with_drag_in_float32():
    m, k, t = 0.5, 0.2, 1.0
    v0 = np.array([2.0, 5.0, -1.0])
    ps = motes.ParticleSystem(dim=3, dtype="float32")
    ps.add_particles(np.zeros((1, 3)), v0[None, :], masses=m)
    ps.add_force(motes.Gravity(g=(0, -G, 0)))
    ps.add_force(motes.Drag(k=k))
    ps.step(1e-3, integrator="rk4", steps=1000)
    tau = m / k
    vinf = np.array([0.0, -G, 0.0]) * tau
    x = vinf * t + (v0 - vinf) * tau * (1 - math.exp(-t / tau))
    np.testing.assert_allclose(ps.positions[0], x, atol=2e-5)


def test_bounce_and_rest_in_float32():
    ps = motes.ParticleSystem(dim=2, dtype="float32")
    ps.add_particles([[0.0, 1.0]])
    ps.add_force(motes.Gravity(g=(0, -G)))
    ps.add_collider(motes.Plane(point=(0, 0), normal=(0, 1), restitution=0.5))
    prev, apex = 0.0, None
    while apex is None:
        ps.step(1e-4, steps=10)
        vy = float(ps.velocities[0, 1])
        if prev > 0 >= vy:
            apex = float(ps.positions[0, 1])
        prev = vy
    assert apex == pytest.approx(0.25, abs=5e-3)
    ps.step(1e-3, steps=5000)
    ys = []
    for _ in range(200):
        ps.step(1e-3)
        ys.append(float(ps.positions[0, 1]))
    assert max(abs(y) for y in ys) < 1e-6


def test_springs_conserve_momentum_in_float32():
    rng = np.random.default_rng(1)
    n = 20
    ps = motes.ParticleSystem(dim=3, dtype="float32")
    ps.add_particles(rng.uniform(0, 1, (n, 3)), rng.normal(0, 1, (n, 3)))
    ps.add_force(motes.Springs(np.c_[np.arange(n - 1), np.arange(1, n)], stiffness=30.0))
    p0 = ps.momentum().astype(np.float64)
    ps.step(1e-3, integrator="verlet", steps=1000)
    np.testing.assert_allclose(ps.momentum(), p0, atol=1e-4)


def test_python_force_gets_float32_arrays():
    seen = []

    def force(x, v, t):
        seen.append((x.dtype, v.dtype))
        return -x

    ps = motes.ParticleSystem(dim=2, dtype="float32")
    ps.add_particles([[1.0, 0.0]])
    ps.add_force(force)
    ps.step(1e-3, integrator="rk4", steps=1000)
    assert seen[0] == (np.float32, np.float32)
    assert float(ps.positions[0, 0]) == pytest.approx(math.cos(1.0), abs=1e-5)


def test_float32_tracks_float64():
    def run(dtype):
        ps = motes.ParticleSystem(dim=3, dtype=dtype)
        rng = np.random.default_rng(4)
        ps.add_particles(rng.uniform(0, 1, (500, 3)), rng.normal(0, 0.1, (500, 3)))
        ps.add_force(motes.Gravity())
        ps.add_force(motes.Drag(0.1))
        ps.add_collider(motes.Plane((0, 0, 0), (0, 1, 0), restitution=0.5))
        ps.step(1e-3, steps=200)
        return ps.positions.astype(np.float64)

    diff = np.abs(run("float32") - run("float64"))
    # threshold decisions (a bounce one step earlier) may differ for a few
    assert np.quantile(diff, 0.99) < 1e-5
