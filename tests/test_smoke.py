"""First gate: the package imports and its public surface is there."""

import numpy as np
import pytest

import motes

# the whole file is in the smoke subset run against the installed wheel
pytestmark = pytest.mark.smoke


def test_public_names_exist():
    for name in motes.__all__:
        assert hasattr(motes, name), name


def test_version_is_a_version():
    parts = motes.__version__.split(".")
    assert len(parts) == 3 and all(p.isdigit() for p in parts)


def test_integrators_are_listed():
    assert motes.INTEGRATORS == ["euler", "midpoint", "rk4", "rk45", "symplectic_euler", "verlet"]


def test_the_contract_example_runs():
    positions = np.array([[0.0, 1.0, 0.0], [0.5, 1.0, 0.0]])
    ps = motes.ParticleSystem(dim=3)
    idx = ps.add_particles(positions, velocities=None, masses=1.0)
    assert list(idx) == [0, 1]
    ps.pin([0])
    ps.add_force(motes.Gravity(g=(0, -9.81, 0)))
    ps.add_force(motes.Drag(k=0.1))
    ps.add_force(
        motes.Springs(pairs=np.array([[0, 1]]), stiffness=100.0, damping=1.0, rest_lengths=None)
    )
    ps.add_force(motes.ForceField(lambda x, v, t: -x))
    ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=0.5, friction=0.0))
    ps.step(1e-3, integrator="rk4", steps=100)
    stats = ps.advance(2.0, integrator="rk45", rtol=1e-8, atol=1e-10)
    assert stats.steps_accepted > 0 and stats.steps_rejected >= 0
    assert ps.positions.shape == (2, 3)
    assert ps.velocities.shape == (2, 3)
    assert ps.masses.shape == (2,)
    assert abs(ps.time - 2.1) < 1e-12
    assert np.all(ps.positions[0] == positions[0])
    assert isinstance(ps.kinetic_energy(), float)
    assert ps.momentum().shape == (3,)
