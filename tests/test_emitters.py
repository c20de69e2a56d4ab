"""A living population from Python: emitters, ages, deaths, kill rules,
attributes and checkpoints.

Each test checks against something the code does not compute itself: a
count that follows from the parameters, a closed form, a numpy mask, the
Kolmogorov distribution, or a second run (other thread count, resumed).
"""

import math
import warnings

import numpy as np
import pytest

import motes

G = 9.81


def ks_pvalue(samples, cdf):
    """Kolmogorov–Smirnov: the statistic's p-value (asymptotic Kolmogorov
    distribution) of ``samples`` against the CDF ``cdf``."""
    x = np.sort(np.asarray(samples))
    n = len(x)
    f = cdf(x)
    d = max(np.max(np.arange(1, n + 1) / n - f), np.max(f - np.arange(n) / n))
    t = (math.sqrt(n) + 0.12 + 0.11 / math.sqrt(n)) * d
    return 2 * sum((-1) ** (k - 1) * math.exp(-2 * k * k * t * t) for k in range(1, 101))


def normal_cdf(x, mean, sd):
    from math import erf

    return np.array([0.5 * (1 + erf((v - mean) / (sd * math.sqrt(2)))) for v in x])


def test_a_rate_gives_rate_times_time_over_a_long_run():
    # 1000/s for 60 simulated seconds at dt = 1/60 s, frame by frame
    ps = motes.ParticleSystem(dim=3)
    ps.add_emitter(motes.Emitter(rate=1000.0, lifetime=0.1))
    for _ in range(600):
        ps.advance(0.1, "symplectic_euler", dt=1 / 60)
    assert int(ps.state().carry[0]) == 60_000
    assert int(ps.state().next_id) == 60_000


def test_bursts_give_their_counts_with_a_start_and_a_period():
    ps = motes.ParticleSystem(dim=2)
    ps.add_emitter(
        motes.Emitter(start=0.5, burst_times=[0.0, 0.2], burst_counts=[10, 3], burst_period=1.0)
    )
    counts = []
    for _ in range(30):
        ps.advance(0.1, "symplectic_euler", dt=0.01)
        counts.append(ps.n)
    t = 0.1 * np.arange(1, 31)
    # events at 0.5, 0.7, 1.5, 1.7, 2.5, 2.7 (s); a frame at t holds those <= t
    events = np.array([0.5, 0.7, 1.5, 1.7, 2.5, 2.7])
    sizes = np.array([10, 3, 10, 3, 10, 3])
    expected = [int(sizes[events <= tt + 1e-9].sum()) for tt in t]
    assert counts == expected


def test_lifetimes_follow_the_requested_distribution():
    ps = motes.ParticleSystem(dim=3)
    ps.seed = 11
    ps.add_emitter(
        motes.Emitter(
            burst_times=[0.0],
            burst_counts=[4000],
            lifetime=2.0,
            lifetime_spread=0.4,
            lifetime_distribution="normal",
        )
    )
    ps.add_emitter(
        motes.Emitter(
            burst_times=[0.0],
            burst_counts=[4000],
            lifetime=3.0,
            lifetime_spread=1.0,
            lifetime_distribution="uniform",
        )
    )
    ps.step(1e-3)
    life = ps.lifetimes
    tag = ps.attributes["emitter"]
    normal, uniform = life[tag == 1], life[tag == 2]
    assert len(normal) == len(uniform) == 4000
    assert ks_pvalue(normal, lambda x: normal_cdf(x, 2.0, 0.4)) > 0.01
    assert ks_pvalue(uniform, lambda x: np.clip((x - 2.0) / 2.0, 0, 1)) > 0.01
    # and they are not what another distribution gives
    assert ks_pvalue(normal, lambda x: normal_cdf(x, 2.0, 0.5)) < 0.01


def test_particles_die_when_their_age_reaches_their_lifetime():
    ps = motes.ParticleSystem(dim=3)
    ps.add_emitter(motes.Emitter(rate=100.0, lifetime=0.5))
    ps.advance(2.0, "symplectic_euler", dt=1e-3)
    # those alive were born in the last 0.5 s: ages below 0.5, evenly spaced
    # by 1/rate (the one born exactly 0.5 s ago lives or not by the rounding
    # of its summed age)
    ages = np.sort(ps.ages)
    assert (ages < ps.lifetimes).all() and ages.max() < 0.5 and ps.n in (50, 51)
    assert int(ps.state().carry[0]) == 200
    np.testing.assert_allclose(np.diff(ages), 0.01, atol=1e-9)


def test_kill_rules_remove_exactly_the_particles_a_numpy_mask_names():
    rng = np.random.default_rng(3)
    x = rng.uniform(-3, 3, size=(4000, 3))
    v = rng.normal(size=(4000, 3))
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(x, v)
    ps.add_kill_rule(motes.Kill(region="outside_box", min=[-2.5, -2.5, -2.5], max=[2.5, 2.5, 2.5]))
    ps.add_kill_rule(motes.Kill(region="inside_sphere", center=[1.0, 0.0, 0.0], radius=1.2))
    ps.add_kill_rule(
        motes.Kill(region="below_plane", point=[0.0, -1.0, 0.0], normal=[0.0, 1.0, 0.0])
    )
    ps.add_kill_rule(motes.Kill(region="slower_than", speed=0.5))
    dt = 1e-3
    ps.step(dt)
    y = x + dt * v
    dead = (
        (np.abs(y) > 2.5).any(axis=1)
        | (np.sum((y - [1.0, 0.0, 0.0]) ** 2, axis=1) < 1.2**2)
        | (y[:, 1] < -1.0)
        | (np.linalg.norm(v, axis=1) < 0.5)
    )
    np.testing.assert_array_equal(ps.ids, np.flatnonzero(~dead).astype(np.uint64))
    np.testing.assert_array_equal(ps.positions, y[~dead])


def test_emission_on_death_inherits_the_position_and_velocity():
    # a shell set (two particles, lifetime 0.3 s) bursting into 5 sparks each
    ps = motes.ParticleSystem(dim=3)
    ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
    ps.add_particles(
        np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), np.array([[1.0, 20, 0], [0, 15, 1]])
    )
    ps.add_attribute("age", 0.0)
    ps.add_attribute("lifetime", 0.3)
    shells = ps.ids
    ps.add_emitter(motes.Emitter(per_death=5, inherit=1.0), on_death_of=shells)
    dt = 1e-3
    ps.step(dt, steps=299)
    assert ps.n == 2
    x, v = ps.positions, ps.velocities
    # their last step, by hand: symplectic Euler under gravity
    v_end = v + dt * np.array([0.0, -G, 0.0])
    x_end = x + dt * v_end
    ps.step(dt)
    assert ps.n == 10
    np.testing.assert_array_equal(ps.positions, np.repeat(x_end, 5, axis=0))
    np.testing.assert_array_equal(ps.velocities, np.repeat(v_end, 5, axis=0))
    np.testing.assert_array_equal(ps.ages, 0.0)


def fountain(seed=5):
    ps = motes.ParticleSystem(dim=3)
    ps.seed = seed
    ps.add_force(motes.Gravity())
    ps.add_force(motes.Drag(k=0.02))
    ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), kill_on_hit=3))
    ps.add_emitter(
        motes.Emitter(
            rate=30_000.0,
            source="sphere",
            size=0.05,
            position=[0.0, 0.1, 0.0],
            speed=6.0,
            speed_spread=1.0,
            cone=0.3,
            lifetime=1.5,
            lifetime_spread=0.5,
            lifetime_distribution="uniform",
            color=[0.2, 0.4, 1.0],
        ),
        attributes={"temperature": 350.0},
    )
    ps.add_emitter(
        motes.Emitter(
            burst_times=[0.05], burst_counts=[20_000], burst_period=0.1, speed=3.0, cone=3.0
        )
    )
    return ps


def frame(ps):
    return (
        ps.positions.tobytes(),
        ps.velocities.tobytes(),
        ps.ids.tobytes(),
        {k: v.tobytes() for k, v in ps.attributes.items()},
    )


def test_the_same_fountain_with_one_and_two_threads_and_after_a_resume_mid_burst():
    try:
        motes.set_num_threads(1)
        one = fountain()
        one.advance(0.25, "symplectic_euler", dt=1e-3)
        one.advance(0.25, "symplectic_euler", dt=1e-3)
        motes.set_num_threads(2)
        two = fountain()
        two.advance(0.25, "symplectic_euler", dt=1e-3)
        # a checkpoint in the middle of a burst period, through its arrays
        s = two.state()
        restored = motes.State.from_arrays(
            s.positions,
            s.velocities,
            s.masses,
            pinned=s.pinned,
            ids=s.ids,
            next_id=s.next_id,
            time=s.time,
            attributes=s.attributes,
            carry=s.carry,
        )
        resumed = fountain()
        resumed.set_state(restored)
        two.advance(0.25, "symplectic_euler", dt=1e-3)
        resumed.advance(0.25, "symplectic_euler", dt=1e-3)
    finally:
        motes.set_num_threads(motes.get_num_threads())
    assert one.n > 20_000
    assert frame(one) == frame(two) == frame(resumed)
    other = fountain(seed=6)
    other.advance(0.5, "symplectic_euler", dt=1e-3)
    assert frame(other) != frame(one)


def test_attributes_of_every_width_are_carried_through_removals():
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles(np.arange(20.0).reshape(10, 2))
    ps.add_attribute("color", [1.0, 1.0, 1.0])
    ps.add_attribute("temperature", 300.0)
    c = np.linspace(0, 1, 30).reshape(10, 3)
    ps.attributes["color"] = c
    ps.attributes["temperature"] = np.arange(10.0)
    assert ps.attributes["color"].shape == (10, 3)
    ps.remove_particles([1, 4, 5])
    keep = [0, 2, 3, 6, 7, 8, 9]
    np.testing.assert_array_equal(ps.attributes["color"], c[keep])
    np.testing.assert_array_equal(ps.attribute("temperature"), np.arange(10.0)[keep])
    ps.add_particles(np.zeros((2, 2)))
    np.testing.assert_array_equal(ps.attributes["color"][-2:], 1.0)
    assert list(ps.attributes) == ["color", "temperature"] == ps.attribute_names


def test_buoyancy_lifts_by_temperature_above_ambient():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((3, 3)), masses=2.0)
    ps.add_attribute("temperature", 0.0)
    ps.attributes["temperature"] = [290.0, 300.0, 320.0]
    ps.add_force(motes.Buoyancy(strength=0.1, ambient=300.0))
    f = ps.compute_forces()
    np.testing.assert_allclose(f[:, 1], [-1.0, 0.0, 2.0])
    assert not f[:, [0, 2]].any()


def test_the_particle_limit_stops_emission_with_a_warning():
    ps = motes.ParticleSystem(dim=3)
    ps.max_particles = 100
    ps.add_emitter(motes.Emitter(rate=1000.0))
    with pytest.warns(RuntimeWarning, match="max_particles"):
        ps.advance(1.0, "symplectic_euler", dt=0.01)
    assert ps.n == 100 and ps.dropped == 900
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ps.max_particles = 10_000
        ps.advance(0.1, "symplectic_euler", dt=0.01)
    assert ps.n == 200


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: motes.Emitter(rate=-1.0), "Emitter rate must be finite and >= 0"),
        (
            lambda: motes.Emitter(
                lifetime=1.0, lifetime_spread=2.0, lifetime_distribution="normal"
            ),
            "lifetime spread",
        ),
        (lambda: motes.Emitter(lifetime=1.0, lifetime_spread=0.5), "lifetime_distribution"),
        (lambda: motes.Emitter(burst_times=[0.0, 1.0], burst_counts=[1, 2, 3]), "burst_counts"),
        (lambda: motes.Emitter(color=[1.0, 0.0]), "Emitter color"),
        (lambda: motes.Emitter(rate=10.0, per_death=2), "per_death"),
        (lambda: motes.Kill(region="inside_box", min=[0, 0, 0]), "Kill max is required"),
    ],
)
def test_bad_emitters_and_rules_are_input_errors_naming_the_parameter(make, message):
    with pytest.raises(motes.InputError, match=message):
        make()


def test_bad_calls_are_input_errors():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((2, 3)))
    with pytest.raises(motes.InputError, match="clashes with a built-in"):
        ps.add_emitter(motes.Emitter(rate=1.0), attributes={"age": 1.0})
    with pytest.raises(motes.InputError, match="built in with width 3"):
        ps.add_attribute("color", 1.0)
    with pytest.raises(motes.InputError, match=r"\[a-z\]"):
        ps.add_attribute("Temperature", 1.0)
    with pytest.raises(motes.InputError, match="id 7 is not a particle"):
        ps.add_emitter(motes.Emitter(per_death=1), on_death_of=[0, 7])
    with pytest.raises(motes.InputError, match="on_death_of"):
        ps.add_emitter(motes.Emitter(per_death=1), on_death_of=3)
    with pytest.raises(motes.InputError, match="per_death > 0"):
        ps.add_emitter(motes.Emitter(rate=1.0), on_death_of=[0])
    with pytest.raises(motes.InputError, match="carry"):
        motes.State.from_arrays(np.zeros((1, 3)), np.zeros((1, 3)), 1.0, carry=[1.5])
    with pytest.raises(motes.InputError, match="attribute"):
        motes.State.from_arrays(
            np.zeros((2, 3)), np.zeros((2, 3)), 1.0, attributes={"age": np.zeros(3)}
        )


def test_a_mesh_of_the_wrong_shape_or_a_missing_one_is_an_input_error():
    ps = motes.ParticleSystem(dim=3)
    with pytest.raises(motes.InputError, match="needs a mesh"):
        ps.add_emitter(motes.Emitter(rate=1.0, source="points"))
    with pytest.raises(motes.InputError, match=r"mesh_points must have shape \(n, 3\)"):
        ps.add_emitter(motes.Emitter(rate=1.0, source="points"), mesh_points=np.zeros((4, 2)))
    with pytest.raises(motes.InputError, match=r"mesh_triangles must have shape \(m, 3\)"):
        ps.add_emitter(
            motes.Emitter(rate=1.0, source="triangles"),
            mesh_vertices=np.zeros((3, 3)),
            mesh_triangles=np.zeros((2, 2), dtype=np.int64),
        )
    with pytest.raises(motes.InputError, match="together"):
        ps.add_emitter(motes.Emitter(rate=1.0, source="triangles"), mesh_vertices=np.zeros((3, 3)))
    with pytest.raises(motes.InputError, match="source = 'points'"):
        ps.add_emitter(motes.Emitter(rate=1.0), mesh_points=np.zeros((4, 3)))
    assert ps.n_emitters == 0


def test_mesh_sources_give_births_at_the_points_and_area_weighted_on_triangles():
    ps = motes.ParticleSystem(dim=3)
    pts = np.array([[0.0, 1.0, 0.0], [2.0, 0.5, 1.0], [-1.0, 3.0, 2.0]])
    ps.add_emitter(
        motes.Emitter(burst_times=[0.0], burst_counts=[300], source="points"), mesh_points=pts
    )
    # two triangles in the plane y = 0: areas 1/2 (x in [0, 1]) and 3/2 (x in [1, 4])
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 0], [4, 0, 0], [1, 0, 1]], dtype=float)
    t = np.array([[0, 1, 2], [3, 4, 5]])
    ps.add_emitter(
        motes.Emitter(burst_times=[0.0], burst_counts=[4000], source="triangles"),
        mesh_vertices=v,
        mesh_triangles=t,
    )
    ps.step(1e-3)
    tag = ps.attributes["emitter"]
    at_points = ps.positions[tag == 1]
    assert all(np.any(np.all(p == pts, axis=1)) for p in at_points)
    assert len({tuple(p) for p in at_points}) == 3
    on = ps.positions[tag == 2]
    assert (on[:, 1] == 0.0).all()
    share = np.mean(on[:, 0] > 1.0)
    # binomial: 3/4 of the births on the larger triangle, within 4 standard deviations
    assert abs(share - 0.75) < 4 * np.sqrt(0.75 * 0.25 / 4000)


def test_a_spring_to_a_particle_that_dies_goes_with_it():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.array([[0.0, 1.0, 0.0], [0.5, 1.0, 0.0], [1.0, 1.0, 0.0], [1.5, 1.0, 0]]))
    ps.add_force(motes.Springs([[0, 1], [1, 2], [2, 3]], stiffness=50.0))
    ps.add_force(motes.Gravity())
    ps.add_attribute("age", 0.0)
    ps.add_attribute("lifetime", np.inf)
    ps.attributes["lifetime"] = [np.inf, 0.0105, np.inf, np.inf]
    ps.step(1e-3, steps=10)
    assert ps.n == 4 and ps.n_springs == 3
    ps.step(1e-3, steps=1)
    assert ps.n == 3 and ps.n_springs == 1
    np.testing.assert_array_equal(ps.ids, [0, 2, 3])
    with pytest.raises(motes.InputError, match="not finite"):
        ps.attributes["lifetime"] = -np.inf


def test_a_keyframed_emitter_leaves_its_particles_along_its_path():
    # a point source moved by keyframes, particles launched at rest and no
    # forces: each stays where the source was at its birth
    times = np.array([0.0, 1.0, 2.0])
    path = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0], [1.0, 2.0, -3.0]])
    ps = motes.ParticleSystem(dim=3)
    ps.add_emitter(
        motes.Emitter(rate=50.0, stop=2.5), keyframe_times=times, keyframe_positions=path
    )
    ps.advance(2.5, "symplectic_euler", dt=1e-3)
    born = np.arange(1, ps.n + 1) / 50.0
    expected = np.stack([np.interp(born, times, path[:, c]) for c in range(3)], axis=1)
    np.testing.assert_allclose(ps.positions, expected, atol=1e-12)
    # launched inheriting the path's velocity: the slope of its segment
    ps = motes.ParticleSystem(dim=3)
    ps.add_emitter(
        motes.Emitter(burst_times=[0.5, 1.5], burst_counts=[1, 1], inherit=1.0),
        keyframe_times=times,
        keyframe_positions=path,
    )
    ps.advance(2.0, "symplectic_euler", dt=1e-3)
    np.testing.assert_allclose(ps.velocities, [[1.0, 2.0, 0.0], [0.0, 0.0, -3.0]])
    with pytest.raises(motes.InputError, match="keyframe_times"):
        ps.add_emitter(
            motes.Emitter(rate=1.0), keyframe_times=[1.0, 0.5], keyframe_positions=np.zeros((2, 3))
        )


def test_a_float32_fountain_is_the_same_with_one_and_two_threads():
    def run(threads):
        motes.set_num_threads(threads)
        ps = motes.ParticleSystem(dim=3, dtype="float32")
        ps.add_force(motes.Gravity())
        ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), response="stick"))
        ps.add_emitter(
            motes.Emitter(rate=40_000.0, speed=4.0, cone=0.5, lifetime=0.5, color=[1, 0, 0])
        )
        ps.advance(0.4, "symplectic_euler", dt=1e-3)
        return ps

    threads = motes.get_num_threads()
    try:
        a, b = run(1), run(2)
    finally:
        motes.set_num_threads(threads)
    assert a.dtype == np.float32 and a.attributes["color"].dtype == np.float32
    assert a.n == 16_000 and frame(a) == frame(b)


def test_an_emitter_answering_every_death_does_not_feed_on_its_own_particles():
    # sparks born below a kill plane die at once; without a source the
    # emitter answers every death but its own particles', so no chain
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles(np.array([[0.0, 0.5], [1.0, 0.5]]))
    ps.add_force(motes.Gravity())
    ps.add_collider(motes.Plane(point=(0, 0), normal=(0, 1), response="kill"))
    ps.add_emitter(motes.Emitter(per_death=5))
    ps.advance(1.0, "symplectic_euler", dt=1e-3)
    assert int(ps.state().next_id) == 2 + 2 * 5 and ps.n == 0
