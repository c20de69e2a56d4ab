"""Moving colliders (linear and angular velocity, keys) from Python and
scenes, against closed forms, Galilean invariance, continuous detection in
the relative motion, and the same bits for 1 and 2 threads and a resume."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motes

ROOT = Path(__file__).resolve().parent.parent
G = 9.81


def system(x, v, dim=3):
    ps = motes.ParticleSystem(dim=dim)
    x = np.asarray(x, dtype=np.float64).reshape(-1, dim)
    ps.add_particles(x, np.asarray(v, dtype=np.float64).reshape(-1, dim), masses=np.ones(len(x)))
    return ps


@pytest.mark.parametrize("detection", ["continuous", "discrete"])
@pytest.mark.parametrize("e", [0.0, 0.5, 1.0])
def test_a_moving_paddle_throws_a_resting_particle_at_one_plus_e_times_its_speed(e, detection):
    # the check: a box moving at u meets a particle at rest, which
    # leaves at (1 + e) u (no friction, no gravity)
    u = 2.0
    ps = system([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    ps.add_collider(
        motes.Box(
            center=(0.0, 0.0, 0.0),
            half_extents=(0.1, 0.5, 0.5),
            velocity=(u, 0.0, 0.0),
            restitution=e,
            detection=detection,
        )
    )
    ps.step(1e-3, steps=1000)
    v = ps.velocities[0]
    assert v[0] == pytest.approx((1 + e) * u, rel=1e-12, abs=1e-12)
    assert v[1] == 0.0 and v[2] == 0.0
    # never behind the paddle's front face (at 0.1 + u t)
    assert ps.positions[0, 0] >= 0.1 + u * ps.time - 1e-9


@pytest.mark.parametrize("shape", ["box", "cylinder", "rectangle"])
@pytest.mark.parametrize("e", [0.5, 1.0])
def test_a_turning_blade_flings_a_particle_at_its_speed_where_it_meets_it(shape, e):
    # a blade of half thickness h along x, turning about z at ω, meets a
    # particle at rest at distance ρ, polar angle φ0: where the blade's face
    # touches it (ρ sin(φ0 − θ) = h), the face moves along its normal
    # n = (−sin θ, cos θ) at ω √(ρ² − h²); the particle leaves at (1 + e)
    # times that, along n (no friction). With e > 0 it leaves the face at
    # once (with e = 0 it would ride on, pushed faster step by step)
    omega, h, rho, phi0 = 3.0, 0.05, 0.6, 0.5
    x0 = [rho * math.cos(phi0), rho * math.sin(phi0), 0.0]
    spin = (0.0, 0.0, omega)
    ps = system(x0, [0.0, 0.0, 0.0])
    if shape == "rectangle":  # the same in 2-D
        ps = system(x0[:2], [0.0, 0.0], dim=2)
        blade = motes.Box(
            center=(0.0, 0.0), half_extents=(1.0, h), angular_velocity=spin, restitution=e
        )
    elif shape == "box":
        blade = motes.Box(
            center=(0.0, 0.0, 0.0),
            half_extents=(1.0, h, 0.5),
            angular_velocity=spin,
            restitution=e,
        )
    else:
        blade = motes.Cylinder(
            a=(-1.0, 0.0, 0.0), b=(1.0, 0.0, 0.0), radius=h, angular_velocity=spin, restitution=e
        )
    ps.add_collider(blade)
    dt = 1e-4
    for _ in range(4000):
        ps.step(dt)
        if np.any(ps.velocities[0] != 0.0):
            break
    else:
        raise AssertionError("the blade never met the particle")
    theta = phi0 - math.asin(h / rho)
    want = (1 + e) * omega * math.sqrt(rho * rho - h * h)
    v = ps.velocities[0]
    assert np.linalg.norm(v) == pytest.approx(want, rel=1e-6)
    n = [-math.sin(theta), math.cos(theta), 0.0][: len(v)]
    np.testing.assert_allclose(v / np.linalg.norm(v), n, atol=1e-6)


@pytest.mark.parametrize("detection", ["continuous", "discrete"])
def test_a_moving_sphere_is_a_particle_moving_the_other_way(detection):
    # Galilean invariance: a sphere moving at u toward a particle, under
    # gravity with restitution and friction, against the particle moving at
    # −u toward the sphere at rest: x' = x − u t and v' = v − u throughout
    u = np.array([1.5, 0.2, 0.0])
    x0 = [2.0, 0.3, 0.1]
    dt, steps = 1e-3, 1500

    def run(moving):
        ps = system(x0, [0.0, 0.0, 0.0] if moving else -u)
        ps.add_force(motes.Gravity(g=(0.0, -0.5, 0.0)))
        ps.add_collider(
            motes.Sphere(
                center=(0.0, 0.0, 0.0),
                radius=0.5,
                restitution=0.7,
                friction=0.3,
                detection=detection,
                velocity=tuple(u) if moving else None,
            )
        )
        ps.step(dt, steps=steps)
        return ps

    moving, still = run(True), run(False)
    t = moving.time
    np.testing.assert_allclose(moving.positions[0] - u * t, still.positions[0], atol=1e-9)
    np.testing.assert_allclose(moving.velocities[0] - u, still.velocities[0], atol=1e-9)
    # they met: the free fall would be elsewhere
    free = np.asarray(x0) - u * t + np.array([0.0, -0.25 * t * t, 0.0])
    assert np.linalg.norm(still.positions[0] - free) > 0.5


@pytest.mark.parametrize("dt", [1e-4, 1e-3, 1e-2, 0.03])
def test_a_fast_thin_paddle_never_passes_through_a_particle(dt):
    # a plate 4 mm thick at 50 m/s moves 1.5 m in a step of 0.03 s
    u, h, e = 50.0, 0.002, 0.5

    def run(detection):
        ps = system([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        ps.add_collider(
            motes.Box(
                center=(-1.0, 0.0, 0.0),
                half_extents=(h, 1.0, 1.0),
                velocity=(u, 0.0, 0.0),
                restitution=e,
                detection=detection,
            )
        )
        ahead = True
        for _ in range(round(0.12 / dt)):
            ps.step(dt)
            face = -1.0 + u * ps.time + h
            ahead &= bool(ps.positions[0, 0] >= face - 1e-9)
        return ps, ahead

    ps, ahead = run("continuous")
    assert ahead
    assert ps.velocities[0, 0] == pytest.approx((1 + e) * u, rel=1e-12)
    if dt >= 0.03:
        # the discrete test at the end of each step does not see it
        _, ahead = run("discrete")
        assert not ahead


def test_a_keyed_plane_lifts_a_resting_particle_through_the_mean_of_its_keys():
    # a floor keyed from y = 0 at t = 0 to y = 2 at t = 2: a particle resting
    # on it rides along (its relative normal velocity is zeroed), at y = 1
    # at t = 1 (the mean of the keys) moving at 1 m/s; held after the last
    # key, the floor lets the particle fly up at 1 m/s and land on it again
    ps = system([0.3, 0.0, -0.2], [0.0, 0.0, 0.0])
    ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
    floor = motes.Plane(
        point=(0.0, 0.0, 0.0),
        normal=(0.0, 1.0, 0.0),
        restitution=0.0,
        keys=[{"t": 0.0, "center": (0.0, 0.0, 0.0)}, {"t": 2.0, "center": (0.0, 2.0, 0.0)}],
    )
    ps.add_collider(floor)
    assert [k["t"] for k in floor.keys] == [0.0, 2.0]
    ps.step(1e-3, steps=1000)
    assert ps.positions[0, 1] == pytest.approx(1.0, abs=1e-9)
    assert ps.velocities[0, 1] == pytest.approx(1.0, abs=1e-9)
    assert ps.positions[0, 0] == 0.3 and ps.positions[0, 2] == -0.2
    ps.step(1e-3, steps=1000)
    # thrown up at 1 m/s at t = 2: the top of its flight 1/(2g) above 2 m
    top = 0.0
    for _ in range(400):
        ps.step(1e-3)
        top = max(top, ps.positions[0, 1])
    assert top == pytest.approx(2.0 + 1.0 / (2 * G), abs=2e-3)
    assert ps.positions[0, 1] == pytest.approx(2.0, abs=1e-9)  # back on the held floor


def _cube_mesh(half):
    """The box [-half, half]³ as 12 outward triangles."""
    v = np.array([[(i & 1), (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=float)
    v = (2 * v - 1) * half
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    t = [[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads]
    return v, np.array(t)


@pytest.mark.parametrize("detection", ["continuous", "discrete"])
def test_a_turning_mesh_keeps_a_rain_out_as_the_turning_box_of_its_shape_does(detection):
    # the end-of-step test of a moving collider runs in groups in its own
    # frame, with its box and its mesh's clearance grid skipping the far
    # particles: the rain must still end outside the turning cube (a test
    # of its own: the point turned back into the cube's frame), and meet
    # it as the analytic box does
    rng = np.random.default_rng(11)
    n, half, w, dt, steps = 3000, 0.5, 2.0, 2e-3, 150
    x = np.c_[rng.uniform(-1.5, 1.5, n), rng.uniform(0.7, 2.0, n), rng.uniform(-1.5, 1.5, n)]
    v = rng.normal(0.0, 0.3, (n, 3)) + [0.0, -2.0, 0.0]
    v_mesh, t_mesh = _cube_mesh(half)
    finals = []
    for collider in (
        motes.TriangleMesh(
            vertices=v_mesh,
            triangles=t_mesh,
            restitution=0.5,
            angular_velocity=(0.0, w, 0.0),
            detection=detection,
        ),
        motes.Box(
            center=(0.0, 0.0, 0.0),
            half_extents=(half, half, half),
            restitution=0.5,
            angular_velocity=(0.0, w, 0.0),
            detection=detection,
        ),
    ):
        ps = system(x, v)
        ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
        ps.add_collider(collider)
        ps.step(dt, steps=steps)
        y = ps.positions
        # into the cube's frame: turned back by w t about y
        a = -w * steps * dt
        c, s_ = math.cos(a), math.sin(a)
        local = np.c_[c * y[:, 0] + s_ * y[:, 2], y[:, 1], -s_ * y[:, 0] + c * y[:, 2]]
        inside = np.all(np.abs(local) < half - 1e-9, axis=1)
        assert not inside.any(), f"{inside.sum()} inside"
        finals.append(y)
    # many met the cube; the mesh and the box agree on all but a few
    moved = np.linalg.norm(finals[0] - finals[1], axis=1)
    assert np.quantile(moved, 0.99) < 1e-6, np.quantile(moved, 0.99)
    hit = finals[0][:, 1] > 0.4
    assert hit.sum() > 100, hit.sum()


def test_stick_carries_the_particle_with_the_collider():
    ps = system([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    ps.add_collider(
        motes.Sphere(center=(0.0, 0.0, 0.0), radius=0.5, velocity=(1.0, 0.0, 0.0), response="stick")
    )
    ps.step(1e-3, steps=1000)
    np.testing.assert_allclose(ps.velocities[0], [1.0, 0.0, 0.0], atol=1e-12)
    # on the sphere's surface, whose centre is now at x = 1
    assert ps.positions[0, 0] == pytest.approx(1.5, abs=1e-9)


def paddle_run(threads=None, cut=None, steps=400):
    prev = motes.get_num_threads()
    if threads is not None:
        motes.set_num_threads(threads)
    try:
        rng = np.random.default_rng(4)
        n = 4000
        x = np.column_stack(
            [rng.uniform(-0.6, 0.6, n), rng.uniform(0.4, 1.6, n), rng.uniform(-0.2, 0.2, n)]
        )
        ps = system(x, np.zeros_like(x))

        def colliders(ps):
            ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
            ps.add_collider(
                motes.Box(
                    center=(0.0, 1.0, 0.0),
                    half_extents=(0.7, 0.03, 0.25),
                    angular_velocity=(0.0, 0.0, -5.0),
                    velocity=(0.0, 0.1, 0.0),
                    restitution=0.4,
                    friction=0.2,
                )
            )
            ps.add_collider(
                motes.Cylinder(
                    a=(0.0, 0.2, -0.3),
                    b=(0.0, 0.2, 0.3),
                    radius=0.1,
                    keys=[
                        {"t": 0.0, "center": (-0.5, 0.2, 0.0)},
                        {"t": 0.2, "center": (0.5, 0.3, 0.0), "rotation": (0.8, 0.0, 0.6, 0.0)},
                    ],
                    response="slide",
                    friction=0.3,
                )
            )

        colliders(ps)
        if cut is None:
            ps.step(1e-3, steps=steps)
            return ps
        ps.step(1e-3, steps=cut)
        state = ps.state()
        again = system(x, np.zeros_like(x))
        colliders(again)
        again.set_state(state)
        again.step(1e-3, steps=steps - cut)
        return again
    finally:
        motes.set_num_threads(prev)


def test_moving_colliders_give_the_same_bits_for_1_and_2_threads_and_after_a_resume():
    one = paddle_run(threads=1)
    two = paddle_run(threads=2)
    resumed = paddle_run(cut=170)
    for other in (two, resumed):
        assert other.time == one.time
        assert np.array_equal(one.positions, other.positions)
        assert np.array_equal(one.velocities, other.velocities)
    # the colliders acted
    assert np.count_nonzero(np.abs(one.velocities[:, 0]) > 0.5) > 100


@pytest.mark.parametrize(
    "make, text",
    [
        (
            lambda: motes.Box(
                center=(0, 0, 0),
                half_extents=(1, 1, 1),
                keys=[{"t": 0.0}, {"t": 0.0}],
            ),
            "Box keys[1] t",
        ),
        (
            lambda: motes.Box(
                center=(0, 0, 0),
                half_extents=(1, 1, 1),
                keys=[{"t": 0.0, "rotation": (1.0, 1.0, 0.0, 0.0)}],
            ),
            "Box keys[0] rotation",
        ),
        (
            lambda: motes.Sphere(
                center=(0, 0, 0), radius=1.0, keys=[{"t": 0.0, "center": (0.0, 0.0)}]
            ),
            "Sphere keys[0] center",
        ),
        (
            lambda: motes.Sphere(
                center=(0, 0, 0), radius=1.0, velocity=(1, 0, 0), keys=[{"t": 0.0}]
            ),
            "Sphere keys",
        ),
        (lambda: motes.Sphere(center=(0, 0, 0), radius=1.0, keys=[]), "Sphere keys"),
        (lambda: motes.Sphere(center=(0, 0, 0), radius=1.0, keys=[{"center": (0, 0, 0)}]), "t"),
        (
            lambda: motes.Sphere(center=(0, 0, 0), radius=1.0, keys=[{"t": 0.0, "when": 1}]),
            "unknown key",
        ),
        (
            lambda: motes.Sphere(center=(0, 0), radius=1.0, angular_velocity=(1.0, 0.0, 0.0)),
            "about z",
        ),
        (
            lambda: motes.Sphere(center=(0, 0, 0), radius=1.0, angular_velocity=(1.0, 0.0)),
            "angular_velocity",
        ),
        (
            lambda: motes.Sphere(center=(0, 0, 0), radius=1.0, velocity=(math.inf, 0.0, 0.0)),
            "velocity",
        ),
    ],
)
def test_bad_motions_raise_input_errors_naming_the_parameter(make, text):
    with pytest.raises(motes.InputError, match=text.replace("[", r"\[").replace("]", r"\]")):
        make()


SCENE = """
[simulation]
dim = 3
duration = 0.05

[[particles]]
name = "p"
shape = "points"
positions = [[0.0, 2.0, 0.0]]

[[colliders]]
type = "box"
center = [0.0, 0.0, 0.0]
half_extents = [1.0, 0.1, 1.0]
{motion}
"""


@pytest.mark.parametrize(
    "motion, path",
    [
        (
            "keys = [{t = 0.0, center = [0.0, 0.0, 0.0]}, {t = 0.0, center = [1.0, 0.0, 0.0]}]",
            "colliders[0].keys[1].t",
        ),
        (
            "keys = [{t = 0.0, center = [0.0, 0.0]}]",
            "colliders[0].keys[0].center",
        ),
        (
            "keys = [{t = 0.0, rotation = [1.0, 0.5, 0.0, 0.0]}]",
            "colliders[0].keys[0].rotation",
        ),
        ("keys = [{t = 0.0, spin = 1.0}]", "colliders[0].keys[0].spin"),
        ("keys = [{t = 0.0}]\nvelocity = [1.0, 0.0, 0.0]", "colliders[0].keys"),
        ("angular_velocity = [1.0, 0.0]", "colliders[0].angular_velocity"),
        ("velocity = [1.0, 0.0]", "colliders[0].velocity"),
    ],
)
def test_bad_motions_in_scenes_are_named_by_key_path(motion, path):
    with pytest.raises(motes.SceneError) as e:
        motes.Scene.from_toml(SCENE.format(motion=motion), source="bad.toml")
    assert [p.path for p in e.value.problems] == [path], e.value
    assert e.value.problems[0].line >= 15


def test_a_bad_key_exits_2_with_its_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(
        SCENE.format(
            motion="keys = [\n  {t = 0.0},\n  {t = 1.0, rotation = [2.0, 0.0, 0.0, 0.0]},\n]"
        )
    )
    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(f)], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert f"{f}:17:" in r.stderr and "colliders[0].keys[1].rotation" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and "panicked" not in r.stderr


def test_keyed_motion_in_a_scene_is_the_same_as_from_python():
    scene = motes.Scene.from_toml(
        SCENE.format(
            motion="keys = [{t = 0.0}, {t = 0.05, center = [0.0, 2.0, 0.0], "
            "rotation = [0.9950041652780258, 0.0, 0.0, 0.09983341664682815]}]"
        )
    )
    ps = scene.build()
    ref = system([0.0, 2.0, 0.0], [0.0, 0.0, 0.0])
    ref.add_collider(
        motes.Box(
            center=(0.0, 0.0, 0.0),
            half_extents=(1.0, 0.1, 1.0),
            keys=[
                {"t": 0.0},
                {
                    "t": 0.05,
                    "center": (0.0, 2.0, 0.0),
                    "rotation": (0.9950041652780258, 0.0, 0.0, 0.09983341664682815),
                },
            ],
        )
    )
    dt = scene.simulation.dt
    ps.step(dt, steps=50)
    ref.step(dt, steps=50)
    assert np.array_equal(ps.positions, ref.positions)
    assert np.array_equal(ps.velocities, ref.velocities)
    # the box came up to meet it
    assert ps.velocities[0, 1] > 0.0


def test_the_paddle_runs_live_with_its_moving_paddle_tunable():
    from motes.viewer.session import live_session_for_scene

    session = live_session_for_scene(motes.Scene.load(ROOT / "scenes" / "paddle.toml"))
    assert {"colliders.0.restitution", "colliders.0.friction"} <= set(session.params)


def test_the_paddle_scene_flings_sparks(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "motes",
            "run",
            str(ROOT / "scenes" / "paddle.toml"),
            "--out",
            str(tmp_path / "paddle.bake"),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    bake = motes.open_bake(tmp_path / "paddle.bake")
    frames = list(bake)
    last = frames[len(frames) // 2]
    v = np.asarray(last.velocities)
    # flung sideways: far faster across than the hopper's cone gives
    assert np.count_nonzero(np.abs(v[:, 0]) > 1.0) > 50
