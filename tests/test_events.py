"""rk45 stops its steps at the impacts with continuous colliders: the event
time against the closed form, the bounce after it, no tunnelling, the
events counted, and the same bits on one and two threads."""

from __future__ import annotations

import math

import numpy as np
import pytest

import motes

G = 9.81


def system(x, v):
    ps = motes.ParticleSystem(dim=3)
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    ps.add_particles(x, np.asarray(v, dtype=np.float64).reshape(-1, 3), masses=np.ones(len(x)))
    return ps


@pytest.mark.parametrize(
    ("collider", "top"),
    [
        (
            motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=1, detection="continuous"),
            0.0,
        ),
        (motes.Sphere(center=(0, 0, 0), radius=1, restitution=1), 1.0),
        (motes.Box(center=(0, 0, 0), half_extents=(1, 0.25, 1), restitution=1), 0.25),
    ],
)
def test_the_event_time_is_the_closed_form_and_the_bounce_returns_to_its_height(collider, top):
    h, v0 = 0.7371, 2.0
    t_star = (v0 + math.sqrt(v0 * v0 + 2 * G * h)) / G
    ps = system([0, top + h, 0], [0, v0, 0])
    ps.add_force(motes.Gravity((0, -G, 0)))
    ps.add_collider(collider)
    ps.step(1e-2, "rk45", math.floor(t_star / 1e-2) + 1)
    assert ps.events == 1
    assert ps.last_event_time == pytest.approx(t_star, abs=1e-12)
    # restitution 1: back at its start height with speed v0 (down) at 2t*
    stats = ps.advance(2 * t_star - ps.time, "rk45")
    assert stats.events == 0
    assert ps.positions[0, 1] == pytest.approx(top + h, abs=1e-10)
    assert ps.velocities[0, 1] == pytest.approx(-v0, abs=1e-10)


def test_events_are_counted_one_a_bounce():
    h = 0.5
    t_star = math.sqrt(2 * h / G)
    ps = system([0, h, 0], [0, 0, 0])
    ps.add_force(motes.Gravity((0, -G, 0)))
    ps.add_collider(
        motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=1, detection="continuous")
    )
    # bounces at t*, 3t*, 5t*, 7t*: four before 8t*
    stats = ps.advance(8 * t_star, "rk45")
    assert stats.events == 4
    assert ps.events == 4
    assert ps.last_event_time == pytest.approx(7 * t_star, abs=1e-11)
    assert "events=4" in repr(stats)
    # fixed-step integrators make none
    assert ps.advance(0.1, "symplectic_euler", dt=1e-3).events == 0


def test_no_particle_tunnels_through_a_thin_plate_with_rk45():
    # a 1 mm plate crossed at 100 m/s: a hundredth of a step
    n = 20
    x = np.column_stack([np.zeros(n), 0.5 + np.arange(n) / n, np.zeros(n)])
    v = np.tile([0.0, -100.0, 0.0], (n, 1))
    below = {}
    for detection in ("continuous", "discrete"):
        ps = system(x, v)
        ps.add_collider(
            motes.Box(center=(0, 0, 0), half_extents=(1, 0.5e-3, 1), detection=detection)
        )
        ps.step(1e-2, "rk45", 5)
        below[detection] = int(np.sum(ps.positions[:, 1] < 0))
        if detection == "continuous":
            assert ps.events == n
    assert below["continuous"] == 0
    assert below["discrete"] > 0, below


def test_events_are_bitwise_identical_on_one_and_two_threads():
    rng = np.random.default_rng(5)
    n = 5000
    x = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(1.1, 2.1, n), rng.uniform(-1, 1, n)])
    v = np.column_stack(
        [rng.uniform(-0.5, 0.5, n), rng.uniform(-10, 0, n), rng.uniform(-0.5, 0.5, n)]
    )

    def run(threads):
        motes.set_num_threads(threads)
        ps = system(x, v)
        ps.add_force(motes.Gravity((0, -G, 0)))
        ps.add_collider(motes.Sphere(center=(0, 0, 0), radius=1, restitution=0.6))
        ps.step(1e-2, "rk45", 2)
        return ps.positions.tobytes(), ps.velocities.tobytes(), ps.events, ps.last_event_time

    before = motes.get_num_threads()
    try:
        one = run(1)
        assert one[2] > 0
        assert run(2) == one
    finally:
        motes.set_num_threads(before)


def test_rk45_tests_a_moving_collider_at_the_ends_of_its_steps_and_locates_nothing():
    # a floor rising at 1 m/s under a falling particle: no event is located
    # on a moving collider, and the end-of-step test still keeps it above
    ps = system([0, 1.0, 0], [0, 0, 0])
    ps.add_force(motes.Gravity((0, -G, 0)))
    floor = motes.Box(
        center=(0, -0.5, 0), half_extents=(2, 0.5, 2), velocity=(0, 1.0, 0), restitution=0.5
    )
    ps.add_collider(floor)
    ps.step(1e-2, "rk45", 60)
    assert ps.events == 0
    top = ps.time * 1.0  # the floor's top face, at y = t
    assert ps.positions[0, 1] >= top - 1e-9
    assert ps.positions[0, 1] < 1.0
