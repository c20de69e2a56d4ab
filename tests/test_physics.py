"""The engine from Python, against closed forms and conservation laws."""

import math

import numpy as np
import pytest

import motes

G = 9.81


def oscillator_error(make, integrator, steps, t_end=1.1):
    # t_end away from a multiple of π/ω, where symplectic Euler's bounded
    # first-order term happens to vanish
    ps, omega = make()
    ps.step(t_end / steps, integrator=integrator, steps=steps)
    x = ps.positions[1, 0] - 1.0
    v = ps.velocities[1, 0]
    return math.hypot(
        x - 0.1 * math.cos(omega * t_end), (v + 0.1 * omega * math.sin(omega * t_end)) / omega
    )


@pytest.mark.parametrize(
    "integrator, order",
    [("euler", 1), ("midpoint", 2), ("rk4", 4), ("symplectic_euler", 1), ("verlet", 2)],
)
def test_measured_convergence_order_on_a_spring_oscillator(oscillator, integrator, order):
    errors = [oscillator_error(oscillator, integrator, n) for n in (400, 800, 1600)]
    measured = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    for p in measured:
        assert abs(p - order) < 0.15, (integrator, measured)


def test_rk45_meets_its_tolerance_and_counts_its_steps(oscillator):
    previous = math.inf
    for rtol in (1e-5, 1e-7, 1e-9):
        ps, omega = oscillator()
        stats = ps.advance(3.0, integrator="rk45", rtol=rtol, atol=rtol * 1e-3)
        assert ps.time == 3.0
        err = math.hypot(
            ps.positions[1, 0] - 1.0 - 0.1 * math.cos(omega * 3.0),
            (ps.velocities[1, 0] + 0.1 * omega * math.sin(omega * 3.0)) / omega,
        )
        # the state is of order 1 (x ≈ 1 m): global error of order rtol
        assert err < 20 * rtol, (rtol, err)
        assert err < previous
        previous = err
        assert stats.steps_accepted > 10
        assert stats.evaluations >= 6 * stats.steps_accepted


@pytest.mark.smoke
def test_projectile_with_linear_drag():
    m, k, t = 0.5, 0.2, 1.5
    v0 = np.array([2.0, 5.0, -1.0])
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((1, 3)), v0[None, :], masses=m)
    ps.add_force(motes.Gravity(g=(0, -G, 0)))
    ps.add_force(motes.Drag(k=k))
    ps.step(1e-3, integrator="rk4", steps=1500)
    tau = m / k
    vinf = np.array([0.0, -G, 0.0]) * tau
    decay = math.exp(-t / tau)
    x = vinf * t + (v0 - vinf) * tau * (1 - decay)
    v = vinf + (v0 - vinf) * decay
    np.testing.assert_allclose(ps.positions[0], x, atol=1e-10)
    np.testing.assert_allclose(ps.velocities[0], v, atol=1e-10)


def test_explicit_euler_gains_energy_while_symplectic_schemes_keep_it(oscillator):
    drift = {}
    for integrator in ("euler", "symplectic_euler", "verlet", "rk4"):
        ps, omega = oscillator()
        e0 = ps.energy()
        worst = 0.0
        for _ in range(200):
            ps.step(1e-3, integrator=integrator, steps=25)  # 5 s, 10 periods
            worst = max(worst, abs(ps.energy() / e0 - 1))
        drift[integrator] = (ps.energy() / e0 - 1, worst)
    # explicit Euler multiplies the energy by (1 + (ω dt)²) per step
    omega_dt = math.sqrt(40.0 / 0.25) * 1e-3
    expected = (1 + omega_dt**2) ** 5000 - 1
    assert drift["euler"][0] == pytest.approx(expected, rel=1e-3)
    assert drift["symplectic_euler"][1] < omega_dt  # bounded, O(ω dt)
    assert drift["verlet"][1] < omega_dt**2  # bounded, O((ω dt)²)


def drop(restitution, integrator="symplectic_euler", dt=1e-5, h=1.0, bounces=2):
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[0.0, h]])
    ps.add_force(motes.Gravity(g=(0, -G)))
    ps.add_collider(motes.Plane(point=(0, 0), normal=(0, 1), restitution=restitution))
    apexes, prev = [], 0.0
    while len(apexes) < bounces:
        ps.step(dt, integrator=integrator, steps=100)
        vy = ps.velocities[0, 1]
        if prev > 0 >= vy:
            apexes.append(ps.positions[0, 1])
        prev = vy
    return apexes


@pytest.mark.parametrize("restitution", [0.25, 0.5, 0.8])
@pytest.mark.smoke
def test_bounce_heights_for_a_given_restitution(restitution):
    # each bounce leaves at k_r times the impact speed: apex k_r² of the last
    for i, apex in enumerate(drop(restitution)):
        assert apex == pytest.approx(restitution ** (2 * (i + 1)), abs=2e-3)


def test_resting_contact_comes_to_rest_without_jitter_or_sinking():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles([[0.0, 0.3, 0.0], [1.0, 0.8, 0.0]])
    ps.add_force(motes.Gravity(g=(0, -G, 0)))
    ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=0.7))
    ps.step(1e-3, steps=10_000)
    heights = []
    for _ in range(500):
        ps.step(1e-3)
        heights.append(ps.positions[:, 1].copy())
    heights = np.array(heights)
    assert np.all(heights >= 0.0)
    assert np.max(np.abs(heights)) < 1e-12
    assert np.max(np.abs(ps.velocities)) < 1e-12


def test_friction_slows_a_slider_and_never_reverses_it():
    u, mu, dt = 1.5, 0.3, 1e-4
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[0.0, 0.0]], [[u, 0.0]])
    ps.add_force(motes.Gravity(g=(0, -G)))
    ps.add_collider(motes.Plane(point=(0, 0), normal=(0, 1), restitution=0.0, friction=mu))
    speeds = []
    for _ in range(800):
        ps.step(dt, steps=10)
        speeds.append(ps.velocities[0, 0])
    speeds = np.array(speeds)
    assert np.all(speeds >= 0) and np.all(np.diff(speeds) <= 0)
    # Coulomb: decelerates at μ g and stops after u² / (2 μ g)
    assert speeds[99] == pytest.approx(u - mu * G * 0.1, abs=1e-3)
    assert ps.positions[0, 0] == pytest.approx(u**2 / (2 * mu * G), abs=2e-3)


def test_no_particle_ends_a_step_behind_a_plane():
    rng = np.random.default_rng(3)
    n = 400
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(rng.uniform(0.05, 1, (n, 3)), rng.normal(0, 3, (n, 3)))
    ps.add_force(motes.Gravity())
    planes = [
        motes.Plane(point=(0, 0, 0), normal=(0.1, 1, 0), restitution=0.9, friction=0.1),
        motes.Plane(point=(0, 0, 0), normal=(1, 0, 0), restitution=0.5),
    ]
    for plane in planes:
        ps.add_collider(plane)
    for _ in range(200):
        ps.step(4e-3, integrator="verlet")
        for plane in planes:
            assert plane.distance(ps.positions).min() >= -plane.epsilon


@pytest.mark.smoke
def test_springs_conserve_momentum():
    rng = np.random.default_rng(7)
    n = 30
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(rng.uniform(0, 1, (n, 3)), rng.normal(0, 1, (n, 3)), rng.uniform(0.5, 2, n))
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n) if (i * 7 + j) % 5 == 0])
    ps.add_force(motes.Springs(pairs, stiffness=rng.uniform(10, 50, len(pairs)), damping=0.3))
    p0 = ps.momentum()
    ps.step(1e-3, integrator="rk4", steps=2000)
    np.testing.assert_allclose(ps.momentum(), p0, atol=1e-12)
    assert ps.kinetic_energy() > 0


def test_rest_length_defaults_to_the_distance_when_added():
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[0.0, 0.0], [3.0, 4.0]])
    springs = motes.Springs([[0, 1]], stiffness=10.0)
    assert springs.rest_lengths is None
    ps.add_force(springs)
    np.testing.assert_allclose(ps.compute_forces(), 0.0, atol=1e-15)
    ps.step(1e-3, steps=100)
    np.testing.assert_array_equal(ps.positions, [[0.0, 0.0], [3.0, 4.0]])


def test_pinned_particles_never_move():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles([[0, 1, 0], [0, 2, 0]], [[1, 0, 0], [0, 0, 1]])
    ps.pin([1])
    np.testing.assert_array_equal(ps.velocities[1], 0.0)
    ps.add_force(motes.Gravity())
    ps.add_force(motes.Springs([[0, 1]], stiffness=50.0))
    for integrator in motes.INTEGRATORS:
        ps.step(1e-3, integrator=integrator, steps=50)
        np.testing.assert_array_equal(ps.positions[1], [0, 2, 0])
    assert list(ps.pinned) == [False, True]


def test_python_force_field_matches_a_closed_form():
    # f = −k x on a unit mass: harmonic motion x = cos(√k t)
    k = 9.0
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[1.0, 0.0]])
    seen = []

    def spring_to_origin(x, v, t):
        seen.append((x.shape, v.shape, type(t)))
        return -k * x

    ps.add_force(spring_to_origin)
    ps.step(1e-3, integrator="rk4", steps=1000)
    assert ps.positions[0, 0] == pytest.approx(math.cos(3.0), abs=1e-10)
    assert seen[0] == ((1, 2), (1, 2), float)
    assert len(seen) == 4000  # rk4: four evaluations per step


def test_attractor_and_vortex_point_where_they_should():
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[2.0, 0.0]])
    ps.add_force(motes.Attractor(center=(0, 0), strength=3.0, falloff=0.0, softening=0.0))
    np.testing.assert_allclose(ps.compute_forces(), [[-3.0, 0.0]])
    ps2 = motes.ParticleSystem(dim=2)
    ps2.add_particles([[2.0, 0.0]])
    ps2.add_force(motes.Vortex(center=(0, 0), strength=2.0, falloff=1.0, softening=0.0))
    # counter-clockwise, magnitude strength / distance
    np.testing.assert_allclose(ps2.compute_forces(), [[0.0, 1.0]], atol=1e-15)


def test_the_same_run_twice_is_bitwise_identical():
    def run():
        from motes import demo

        ps = demo.build(seed=5)
        ps.step(1e-3, steps=500)
        ps.step(1e-3, integrator="rk45", steps=20)
        return ps.positions.tobytes() + ps.velocities.tobytes()

    assert run() == run()
