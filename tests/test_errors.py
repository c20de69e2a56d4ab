"""Every bad input gets a clear exception, raised as early as possible."""

import re

import numpy as np
import pytest

import motes


@pytest.fixture
def ps():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((4, 3)) + np.arange(4)[:, None])
    return ps


@pytest.mark.parametrize("dim", [0, 1, 4, -3])
def test_dimension_other_than_2_or_3(dim):
    with pytest.raises(motes.InputError, match="dim must be 2 or 3"):
        motes.ParticleSystem(dim=dim)


@pytest.mark.parametrize(
    "positions, message",
    [
        (np.zeros((4, 2)), r"positions must have shape \(n, 3\), got \(4, 2\)"),
        (np.zeros(3), r"positions must have shape \(n, 3\), got \(3,\)"),
        (np.zeros((2, 3, 1)), r"got \(2, 3, 1\)"),
    ],
)
def test_positions_of_the_wrong_shape(ps, positions, message):
    with pytest.raises(ValueError, match=message):
        ps.add_particles(positions)
    assert ps.n == 4


def test_velocities_and_masses_of_the_wrong_shape(ps):
    with pytest.raises(ValueError, match=r"velocities must have shape \(2, 3\), got \(3, 3\)"):
        ps.add_particles(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"masses must have shape \(2,\) or a scalar, got \(3,\)"):
        ps.add_particles(np.zeros((2, 3)), masses=[1, 2, 3])
    with pytest.raises(ValueError, match=r"velocities must have shape \(4, 3\)"):
        ps.velocities = np.zeros((5, 3))


@pytest.mark.parametrize("masses", [0.0, -1.0, float("nan"), float("inf"), [1.0, -2.0]])
def test_non_positive_masses(ps, masses):
    with pytest.raises(motes.InputError, match=r"masses\[\d\] must be positive and finite"):
        ps.add_particles(np.zeros((2, 3)), masses=masses)
    assert ps.n == 4, "nothing is added when anything is invalid"


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_positions_and_velocities(ps, bad):
    x = np.zeros((3, 3))
    x[2, 1] = bad
    with pytest.raises(motes.InputError, match=r"positions\[2\] is not finite"):
        ps.add_particles(x)
    with pytest.raises(motes.InputError, match=r"velocities\[2\] is not finite"):
        ps.add_particles(np.zeros((3, 3)), x)
    y = ps.positions.copy()
    y[1, 0] = bad
    with pytest.raises(motes.InputError, match=r"positions\[1\] is not finite"):
        ps.positions = y


def test_non_numeric_arrays_are_type_errors(ps):
    with pytest.raises(TypeError, match="positions must be an array of real numbers"):
        ps.add_particles([["a", "b", "c"]])
    with pytest.raises(TypeError, match="got None"):
        ps.positions = None


def test_spring_indices_out_of_range_when_added(ps):
    springs = motes.Springs([[0, 1], [2, 9]], stiffness=1.0)  # fine until added
    with pytest.raises(
        motes.ParticleIndexError, match=r"spring 1 \[2, 9\]: index 9 is out of range for 4"
    ):
        ps.add_force(springs)
    with pytest.raises(IndexError):
        ps.add_force(springs)
    with pytest.raises(motes.ParticleIndexError, match="spring 0"):
        motes.Springs([[-1, 0]])


def test_bad_spring_parameters_when_made():
    with pytest.raises(motes.InputError, match="must join two different particles"):
        motes.Springs([[1, 1]])
    with pytest.raises(motes.InputError, match=r"Springs stiffness\[1\] must be finite and >= 0"):
        motes.Springs([[0, 1], [1, 2]], stiffness=[1.0, -1.0])
    with pytest.raises(ValueError, match=r"Springs damping must have shape \(2,\) or a scalar"):
        motes.Springs([[0, 1], [1, 2]], damping=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"Springs pairs must have shape \(m, 2\), got \(3,\)"):
        motes.Springs([0, 1, 2])
    with pytest.raises(TypeError, match="Springs pairs must be integers"):
        motes.Springs([[0.0, 1.5]])


def test_pin_indices_out_of_range(ps):
    with pytest.raises(
        motes.ParticleIndexError, match="pin: index 4 is out of range for 4 particles"
    ):
        ps.pin([1, 4])
    assert not ps.pinned.any(), "nothing pinned when any index is bad"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(normal=(0, 0, 0)), "Plane normal must have non-zero length"),
        (dict(restitution=1.5), r"Plane restitution must be in \[0, 1\], got 1.5"),
        (dict(restitution=-0.1), r"Plane restitution must be in \[0, 1\]"),
        (dict(friction=-1.0), "Plane friction must be finite and >= 0"),
        (dict(normal=(0, 1)), r"Plane normal must have shape \(3,\) like the point"),
        (dict(point=(0, 0, 0, 0)), r"Plane point must have shape \(2,\) or \(3,\), got \(4,\)"),
    ],
)
def test_bad_planes_when_made(kwargs, message):
    args = dict(point=(0, 0, 0), normal=(0, 1, 0)) | kwargs
    with pytest.raises(motes.InputError, match=message):
        motes.Plane(**args)


def test_plane_of_another_dimension_when_added(ps):
    with pytest.raises(motes.InputError, match="3-D system"):
        ps.add_collider(motes.Plane(point=(0, 0), normal=(0, 1)))
    with pytest.raises(TypeError, match="add_collider takes a Plane"):
        ps.add_collider("floor")


def test_unknown_integrator_lists_the_valid_ones(ps):
    with pytest.raises(motes.InputError) as info:
        ps.step(1e-3, integrator="rk5")
    for name in motes.INTEGRATORS:
        assert name in str(info.value)
    with pytest.raises(ValueError, match="unknown integrator 'leapfrog'"):
        ps.advance(1.0, integrator="leapfrog")
    with pytest.raises(ValueError, match="unknown integrator"):
        ps.step(1e-3, integrator="nope", steps=0)


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf")])
def test_non_positive_dt(ps, dt):
    with pytest.raises(motes.InputError, match="dt must be positive and finite"):
        ps.step(dt)


def test_other_bad_step_arguments(ps):
    with pytest.raises(motes.InputError, match="steps must be >= 0"):
        ps.step(1e-3, steps=-1)
    with pytest.raises(motes.InputError, match="dt .*is needed by the fixed-step integrator rk4"):
        ps.advance(1.0, integrator="rk4")
    with pytest.raises(motes.InputError, match="tolerances must be finite"):
        ps.advance(1.0, rtol=-1.0)
    with pytest.raises(motes.InputError, match="duration must be finite and >= 0"):
        ps.advance(-1.0)


def test_bad_force_parameters():
    with pytest.raises(motes.InputError, match="Drag k must be finite and >= 0"):
        motes.Drag(k=-0.5)
    with pytest.raises(motes.InputError, match="Gravity g must be finite"):
        motes.Gravity(g=(0, np.nan, 0))
    with pytest.raises(
        ValueError, match=r"Gravity g must have shape \(3,\) to match the 3-D system"
    ):
        ps = motes.ParticleSystem(dim=3)
        ps.add_force(motes.Gravity(g=(0, -9.81)))
    with pytest.raises(motes.InputError, match="Attractor falloff must be finite and >= 0"):
        motes.Attractor(center=(0, 0, 0), falloff=-1)
    with pytest.raises(motes.InputError, match="Vortex axis must have non-zero length"):
        motes.Vortex(center=(0, 0, 0), axis=(0, 0, 0))
    with pytest.raises(TypeError, match="ForceField needs a callable"):
        motes.ForceField(42)
    with pytest.raises(TypeError, match="add_force takes Gravity, Drag"):
        motes.ParticleSystem().add_force("gravity")


def test_a_python_force_that_returns_the_wrong_shape(ps):
    ps.add_force(motes.ForceField(lambda x, v, t: x[:2]))
    before = ps.positions
    with pytest.raises(
        motes.ForceError, match=re.escape("it returned shape (2, 3), expected (4, 3)")
    ):
        ps.step(1e-3, integrator="rk4")
    np.testing.assert_array_equal(ps.positions, before)
    assert ps.time == 0.0, "the failed step is undone"


def test_a_python_force_that_raises_keeps_its_exception_as_the_cause(ps):
    calls = []

    def flaky(x, v, t):
        calls.append(t)
        if len(calls) == 3:
            raise RuntimeError("sensor offline")
        return np.zeros_like(x)

    ps.add_force(flaky)
    # rk4's third evaluation is at the midpoint of the step
    with pytest.raises(
        motes.ForceError, match=re.escape("force ForceField(flaky) failed at t = 0.0005 s")
    ) as info:
        ps.step(1e-3, integrator="rk4")
    assert isinstance(info.value.__cause__, RuntimeError)
    assert "sensor offline" in str(info.value.__cause__)
    assert ps.time == 0.0
    ps.step(1e-3, integrator="rk4")  # the system is usable afterwards
    assert ps.time == pytest.approx(1e-3)


def test_a_python_force_returning_nan(ps):
    ps.add_force(lambda x, v, t: np.full_like(x, np.nan))
    with pytest.raises(motes.ForceError, match="non-finite force for particle 0"):
        ps.step(1e-3)


def test_a_blow_up_is_reported_with_the_particle():
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[0.0, 0.0], [1.1, 0.0]], masses=1e-3)
    ps.add_force(motes.Springs([[0, 1]], stiffness=1e9, rest_lengths=1.0))
    with pytest.raises(motes.SolverError, match="particle [01] has a non-finite position"):
        ps.step(0.1, integrator="euler", steps=10_000)


def test_errors_are_motes_errors():
    for cls in (motes.InputError, motes.ParticleIndexError, motes.ForceError, motes.SolverError):
        assert issubclass(cls, motes.MotesError)
    assert issubclass(motes.InputError, ValueError)
    assert issubclass(motes.ParticleIndexError, IndexError)
