"""The sphere, box, capsule and cylinder colliders from Python and scenes:
closed forms, a numpy reference of each shape's distance, continuous
detection against a thin plate, and bad input named by its place."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import motes

G = 9.81


def system(x, v, dim=3):
    ps = motes.ParticleSystem(dim=dim)
    x = np.asarray(x, dtype=np.float64).reshape(-1, dim)
    ps.add_particles(x, np.asarray(v, dtype=np.float64).reshape(-1, dim), masses=np.ones(len(x)))
    return ps


# a numpy reference of each shape's signed distance (m), written from the
# shapes' definitions, not from the engine's code


def sphere_distance(x, center, radius):
    return np.linalg.norm(x - np.asarray(center), axis=1) - radius


def box_distance(x, center, half, q):
    w, a, b, c = q
    # the rotation matrix of the quaternion (its columns: the box's axes)
    r = np.array(
        [
            [1 - 2 * (b * b + c * c), 2 * (a * b - w * c), 2 * (a * c + w * b)],
            [2 * (a * b + w * c), 1 - 2 * (a * a + c * c), 2 * (b * c - w * a)],
            [2 * (a * c - w * b), 2 * (b * c + w * a), 1 - 2 * (a * a + b * b)],
        ]
    )
    p = (x - np.asarray(center)) @ r  # components along the box's axes
    q_ = np.abs(p) - np.asarray(half)
    return np.linalg.norm(np.maximum(q_, 0), axis=1) + np.minimum(q_.max(axis=1), 0)


def capsule_distance(x, a, b, radius):
    a, b = np.asarray(a), np.asarray(b)
    t = np.clip((x - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    return np.linalg.norm(x - (a + t[:, None] * (b - a)), axis=1) - radius


def cylinder_distance(x, a, b, radius):
    a, b = np.asarray(a), np.asarray(b)
    u = (b - a) / np.linalg.norm(b - a)
    m = x - (a + b) / 2
    y = m @ u
    rho = np.linalg.norm(m - y[:, None] * u, axis=1)
    q = np.stack([rho - radius, np.abs(y) - np.linalg.norm(b - a) / 2], axis=1)
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


Q45 = (math.cos(math.pi / 8), 0.0, math.sin(math.pi / 8), 0.0)  # 45° about y
SHAPES = [
    (motes.Sphere(center=(0.0, 0.0, 0.0), radius=0.6), sphere_distance, ((0, 0, 0), 0.6)),
    (
        motes.Box(center=(0.1, 0.0, 0.0), half_extents=(0.5, 0.3, 0.4), rotation=Q45),
        box_distance,
        ((0.1, 0, 0), (0.5, 0.3, 0.4), Q45),
    ),
    (
        motes.Capsule(a=(-0.6, 0.0, 0.0), b=(0.6, 0.2, 0.1), radius=0.3),
        capsule_distance,
        ((-0.6, 0, 0), (0.6, 0.2, 0.1), 0.3),
    ),
    (
        motes.Cylinder(a=(0.0, -0.4, 0.0), b=(0.1, 0.4, 0.0), radius=0.5),
        cylinder_distance,
        ((0, -0.4, 0), (0.1, 0.4, 0), 0.5),
    ),
]


def test_shape_classes_come_from_the_declarations():
    for name in ("Sphere", "Box", "Capsule", "Cylinder"):
        cls = getattr(motes, name)
        assert issubclass(cls, motes._motes.Kind)
        assert cls.__doc__ and "detection" in cls.__doc__
    s = motes.Sphere(center=(0, 1, 0), radius=2.0, inside=True)
    assert (s.center, s.radius, s.inside, s.detection) == ([0, 1, 0], 2.0, True, "continuous")
    assert motes.Plane(point=(0, 0, 0), normal=(0, 1, 0)).detection == "discrete"
    assert motes.Box(center=(0, 0, 0), half_extents=(1, 1, 1)).rotation is None


@pytest.mark.parametrize("shape, distance, args", SHAPES, ids=lambda s: type(s).__name__)
def test_a_spray_never_ends_a_step_inside_a_shape(shape, distance, args):
    # a fixed-seed spray at the shape, fast enough to cross it within a step
    rng = np.random.default_rng(5)
    n = 400
    x = rng.uniform(-1.5, 1.5, (n, 3)) + np.array([0.0, 2.5, 0.0])
    v = rng.uniform(-5, 5, (n, 3)) + np.array([0.0, -40.0, 0.0])
    ps = system(x, v)
    ps.add_force(motes.Gravity())
    ps.add_collider(shape)
    outside = distance(x, *args) > 0
    for _ in range(60):
        ps.step(0.005, steps=1)
        d = distance(ps.positions, *args)
        assert np.all(d[outside] > -1e-9), d.min()


def test_reflection_off_a_sphere_is_the_law_of_reflection_with_restitution():
    e, b = 0.6, 0.5
    ps = system([-2.0, b, 0.0], [1.0, 0.0, 0.0])
    ps.add_collider(motes.Sphere(center=(0, 0, 0), radius=1.0, restitution=e))
    ps.step(0.01, steps=300)
    n = np.array([-math.sqrt(1 - b * b), b, 0.0])  # the normal where it meets x = −√(1 − b²)
    v0 = np.array([1.0, 0.0, 0.0])
    want = v0 - (1 + e) * (v0 @ n) * n
    np.testing.assert_allclose(ps.velocities[0], want, atol=1e-12)


def test_continuous_detection_stops_what_discrete_lets_through():
    # a 1 mm plate, particles at 100 times the speed that crosses it in a step
    dt = 1e-3
    x = np.column_stack([np.zeros(20), 0.5 + 0.1 * np.arange(20) / 20, np.zeros(20)])
    v = np.tile([0.0, -100 * 1e-3 / dt, 0.0], (20, 1))
    below = {}
    for detection in ("continuous", "discrete"):
        ps = system(x, v)
        ps.add_collider(
            motes.Box(center=(0, 0, 0), half_extents=(1, 0.5e-3, 1), detection=detection)
        )
        ps.step(dt, steps=20)
        below[detection] = int(np.sum(ps.positions[:, 1] < 0))
    assert below["continuous"] == 0
    # a particle whose step happens to end inside the plate is caught
    assert below["discrete"] >= 15, below


def test_inside_sphere_keeps_particles_in_and_slide_has_no_rebound():
    rng = np.random.default_rng(2)
    x = rng.uniform(-0.3, 0.3, (200, 3))
    ps = system(x, rng.normal(0, 20, (200, 3)))
    ps.add_force(motes.Gravity())
    ps.add_collider(motes.Sphere(center=(0, 0, 0), radius=1.0, inside=True, restitution=0.9))
    ps.step(0.002, steps=500)
    assert np.linalg.norm(ps.positions, axis=1).max() <= 1.0 + 1e-12
    # a slide onto a plane keeps only the tangential part, less μ |v_N|
    ps = system([0.0, 0.01, 0.0], [2.0, -3.0, 0.0])
    ps.add_collider(
        motes.Plane(
            point=(0, 0, 0),
            normal=(0, 1, 0),
            response="slide",
            friction=0.1,
            detection="continuous",
        )
    )
    ps.step(0.01, steps=1)
    np.testing.assert_allclose(ps.velocities[0], [2.0 - 0.1 * 3.0, 0.0, 0.0], atol=1e-12)


def test_two_dimensional_shapes_are_circle_and_rectangle():
    ps = system([0.0, 1.0, 3.0, 1.0], [0.0, 0.0, 0.0, 0.0], dim=2)
    ps.add_force(motes.Gravity())
    ps.add_collider(motes.Sphere(center=(0.0, 0.0), radius=0.5, restitution=0.2))
    rot = (math.cos(0.2), 0.0, 0.0, math.sin(0.2))
    ps.add_collider(motes.Box(center=(3.0, -0.3), half_extents=(1.0, 0.5), rotation=rot))
    ps.step(0.001, steps=600)  # long enough to land
    assert ps.positions[0, 1] >= 0.5 - 1e-12
    assert ps.positions[0, 1] < 0.6
    with pytest.raises(motes.InputError, match="about z"):
        motes.Box(center=(0.0, 0.0), half_extents=(1.0, 1.0), rotation=(0.0, 1.0, 0.0, 0.0))


@pytest.mark.parametrize(
    "make, text",
    [
        (lambda: motes.Sphere(center=(0, 0, 0), radius=-1.0), "radius"),
        (lambda: motes.Sphere(center=(0, 0, 0), radius=0.0), "Sphere radius"),
        (lambda: motes.Box(center=(0, 0, 0), half_extents=(1, 0, 1)), "Box half_extents"),
        (
            lambda: motes.Box(center=(0, 0, 0), half_extents=(1, 1, 1), rotation=(0, 0, 0, 0)),
            "Box rotation",
        ),
        (
            lambda: motes.Box(center=(0, 0, 0), half_extents=(1, 1, 1), rotation=(1, 1, 0, 0)),
            "unit quaternion",
        ),
        (lambda: motes.Capsule(a=(1, 2, 3), b=(1, 2, 3), radius=0.5), "Capsule b"),
        (lambda: motes.Cylinder(a=(0, 0, 0), b=(0, 0, 0), radius=0.5), "Cylinder b"),
        (
            lambda: motes.Sphere(center=(0, 0, 0), radius=1.0, response="melt"),
            "Sphere response",
        ),
        (
            lambda: motes.Sphere(center=(0, 0, 0), radius=1.0, detection="swept"),
            "Sphere detection",
        ),
    ],
)
def test_bad_shapes_raise_input_errors_naming_the_parameter(make, text):
    with pytest.raises(motes.InputError, match=text):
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
{collider}
"""


@pytest.mark.parametrize(
    "collider, path",
    [
        ('type = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = -1.0', "colliders[0].radius"),
        ('type = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.0', "colliders[0].radius"),
        (
            'type = "box"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 0.0, 1.0]',
            "colliders[0].half_extents",
        ),
        (
            'type = "box"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 1.0, 1.0]\n'
            "rotation = [2.0, 0.0, 0.0, 0.0]",
            "colliders[0].rotation",
        ),
        (
            'type = "box"\ncenter = [0.0, 0.0, 0.0]\nhalf_extents = [1.0, 1.0, 1.0]\n'
            "rotation = [1.0, 0.0, 0.0]",
            "colliders[0].rotation",
        ),
        (
            'type = "capsule"\na = [0.0, 1.0, 0.0]\nb = [0.0, 1.0, 0.0]\nradius = 0.2',
            "colliders[0].b",
        ),
        (
            'type = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nresponse = "melt"',
            "colliders[0].response",
        ),
        (
            'type = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\ninside = "yes"',
            "colliders[0].inside",
        ),
    ],
)
def test_bad_shapes_in_scenes_are_named_by_key_path(collider, path):
    with pytest.raises(motes.SceneError) as e:
        motes.Scene.from_toml(SCENE.format(collider=collider), source="bad.toml")
    assert [p.path for p in e.value.problems] == [path], e.value
    assert e.value.problems[0].line >= 12


def test_a_bad_shape_scene_exits_2_with_its_place(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(
        SCENE.format(
            collider='type = "capsule"\na = [0.0, 1.0, 0.0]\nb = [0.0, 1.0, 0.0]\nradius = 0.2'
        )
    )
    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(f)], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert f"{f}:14:" in r.stderr and "colliders[0].b" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and "panicked" not in r.stderr


def test_the_statue_runs_live_with_its_shapes_in_the_panel():
    from pathlib import Path

    from motes.viewer.session import live_session_for_scene

    path = Path(__file__).resolve().parents[1] / "scenes" / "statue.toml"
    session = live_session_for_scene(motes.Scene.load(path))
    # every shape is drawn; the shapes' response constants are tunable
    assert [c["type"] for c in session.info["colliders"]] == ["sphere", "box", "plane"]
    assert {"colliders.0.restitution", "colliders.1.friction"} <= set(session.params)


def test_the_bullet_scene_s_stream_never_passes_its_1_mm_plate():
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scenes" / "bullet.toml"
    scene = motes.Scene.load(path)
    plate = next(c for c in scene.model.colliders if c.name == "plate")
    front = plate.center[0] + plate.half_extents[0]
    for detection, passes in (("continuous", False), ("discrete", True)):
        ps = scene.with_model(
            scene.model.model_copy(
                update={
                    "colliders": [
                        c.model_copy(update={"detection": detection}) if c.name == "plate" else c
                        for c in scene.model.colliders
                    ]
                }
            )
        ).build()
        beyond = 0
        for _ in range(40):  # 40 ms: the first pellets reach the plate after 10
            ps.step(scene.simulation.dt)
            x = ps.positions
            beyond += int((x[:, 0] > front).sum())
        assert len(ps.positions) > 50
        # at 300 m/s a pellet moves 0.3 m a step: the discrete test misses the plate
        assert (beyond > 0) is passes, (detection, beyond)
