"""Hit attributes (Houdini's hittime, hitpos, hitnml, hitnum): colliders with
``record_hits=True`` write each particle's last hit into ``hit_time``,
``hit_position`` and ``hit_normal`` and count hits in ``hits``. Checked
against closed forms of straight-line motion, the bounces of a particle
between two walls, runs on one and two threads, births and deaths, bakes,
exports and scene files."""

from __future__ import annotations

import csv
import json
import math
import shutil

import numpy as np
import pytest

import motes

SHAPES = {
    "plane": (lambda **k: motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), **k), (0.2, 0.1)),
    "sphere": (lambda **k: motes.Sphere(center=(0, -1, 0), radius=1.0, **k), (0.0, 0.0)),
    "box": (lambda **k: motes.Box(center=(0, -1, 0), half_extents=(1, 1, 1), **k), (0.2, 0.1)),
    "capsule": (
        lambda **k: motes.Capsule(a=(-1, -1, 0), b=(1, -1, 0), radius=1.0, **k),
        (0.2, 0.0),
    ),
    "cylinder": (
        lambda **k: motes.Cylinder(a=(0, -2, 0), b=(0, 0, 0), radius=1.0, **k),
        (0.2, 0.1),
    ),
}
"""Each shape with its top at y = 0, and the sideways velocity (x, z; m/s)
with which a particle falling from above the origin still meets it there,
where the outward normal is +y (a flat top, the capsule's top line, the
sphere's top point)."""


def system(x, v, dim=3):
    ps = motes.ParticleSystem(dim=dim)
    x = np.asarray(x, dtype=np.float64).reshape(-1, dim)
    ps.add_particles(x, np.asarray(v, dtype=np.float64).reshape(-1, dim), masses=np.ones(len(x)))
    return ps


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_every_shape_records_the_closed_form_hit_of_a_straight_fall(shape):
    # no forces: the particle moves on x0 + v t and meets y = 0 at h / u
    h, u, dt = 0.8123, 3.1, 7e-4
    make, (vx, vz) = SHAPES[shape]
    x0, v = np.array([0.0, h, 0.0]), np.array([vx, -u, vz])
    ps = system(x0, v)
    ps.add_collider(make(record_hits=True, restitution=1.0, detection="continuous"))
    assert ps.attributes["hit_time"].tolist() == [-math.inf], "never hit yet"
    ps.step(dt, steps=int(h / u / dt) + 5)
    a = ps.attributes
    t_star = h / u
    assert abs(a["hit_time"][0] - t_star) < 1e-12, (a["hit_time"][0], t_star)
    np.testing.assert_allclose(a["hit_position"][0], x0 + v * t_star, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a["hit_normal"][0], [0, 1, 0], rtol=0, atol=1e-12)
    assert a["hits"][0] == 1


def test_a_sphere_hit_off_its_axis_records_the_radial_normal():
    b, r, y0, u, dt = 0.37, 0.9, 2.0, 4.0, 1e-3
    ps = system([b, y0, 0.0], [0.0, -u, 0.0])
    ps.add_collider(motes.Sphere(center=(0, 0, 0), radius=r, record_hits=True))
    ps.step(dt, steps=400)
    y = math.sqrt(r * r - b * b)  # where the line x = b meets the sphere
    a = ps.attributes
    assert abs(a["hit_time"][0] - (y0 - y) / u) < 1e-12
    np.testing.assert_allclose(a["hit_position"][0], [b, y, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a["hit_normal"][0], [b / r, y / r, 0], rtol=0, atol=1e-12)
    assert abs(np.linalg.norm(a["hit_position"][0]) - r) < 1e-12, "on the surface"


def test_discrete_detection_records_the_end_of_the_step_in_2d():
    h, u, dt = 0.1234, 3.0, 1e-3
    ps = system([0.5, h], [0.0, -u], dim=2)
    ps.add_collider(motes.Plane(point=(0, 0), normal=(0, 1), record_hits=True))
    assert ps.attributes["hit_position"].shape == (1, 2)
    ps.step(dt, steps=100)
    k = math.ceil(h / (u * dt))  # the first step that ends at or below the plane
    a = ps.attributes
    assert abs(a["hit_time"][0] - k * dt) < 1e-12
    np.testing.assert_allclose(a["hit_position"][0], [0.5, 0.0], rtol=0, atol=1e-15)
    assert a["hit_normal"][0].tolist() == [0.0, 1.0]


def test_the_count_is_the_bounces_between_two_walls_and_the_last_is_recorded():
    # restitution 1 between y = 0 and y = L: hits at y0/u, then every L/u
    ell, u, y0, dt, steps = 0.37, 5.0, 0.21, 1e-3, 1000
    ps = system([0.0, y0, 0.0], [0.0, -u, 0.0])
    for p, n in (((0, 0, 0), (0, 1, 0)), ((0, ell, 0), (0, -1, 0))):
        ps.add_collider(
            motes.Plane(
                point=p, normal=n, restitution=1.0, detection="continuous", record_hits=True
            )
        )
    ps.step(dt, steps=steps)
    t_end, t1 = dt * steps, y0 / u
    count = math.floor((t_end - t1) * u / ell) + 1
    a = ps.attributes
    assert a["hits"][0] == count
    assert abs(a["hit_time"][0] - (t1 + (count - 1) * ell / u)) < 1e-11


def spray(n=10_000, seed=4):
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(0.5, 1.5, n), rng.uniform(-2, 2, n)])
    v = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-8, 0, n), rng.uniform(-1, 1, n)])
    return x, v


def rain(record: bool):
    ps = system(*spray())
    ps.add_force(motes.Gravity())
    ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), record_hits=record))
    ps.add_collider(
        motes.Sphere(center=(0.5, 0.2, 0), radius=0.6, restitution=0.4, record_hits=record)
    )
    return ps


def test_bitwise_the_same_on_one_and_two_threads_and_the_motion_as_without_recording():
    def run(threads, record):
        motes.set_num_threads(threads)
        ps = rain(record)
        ps.step(2e-3, steps=150)
        return ps

    try:
        plain, one, two = run(1, False), run(1, True), run(2, True)
    finally:
        motes.set_num_threads(1)
    for a, b in ((one, plain), (two, one)):
        assert a.positions.tobytes() == b.positions.tobytes()
        assert a.velocities.tobytes() == b.velocities.tobytes()
    for name in ("hit_time", "hit_position", "hit_normal", "hits"):
        assert one.attributes[name].tobytes() == two.attributes[name].tobytes(), name
    hit = np.isfinite(one.attributes["hit_time"])
    assert hit.sum() > 1000
    # each recorded hit lies on the surface its normal belongs to
    x, nm = one.attributes["hit_position"][hit], one.attributes["hit_normal"][hit]
    floor = np.all(nm == [0, 1, 0], axis=1)
    assert np.abs(x[floor, 1]).max() < 1e-12
    ball = ~floor
    assert ball.sum() > 100
    d = np.linalg.norm(x[ball] - [0.5, 0.2, 0], axis=1) - 0.6
    assert np.abs(d).max() < 1e-12
    np.testing.assert_allclose(nm[ball], (x[ball] - [0.5, 0.2, 0]) / 0.6, rtol=0, atol=1e-12)


def test_births_get_the_defaults_and_deaths_keep_each_row_with_its_particle():
    ps = motes.ParticleSystem(dim=3)
    ps.add_emitter(
        motes.Emitter(
            rate=2000.0,
            position=(0, 1, 0),
            direction=(0, -1, 0),
            speed=4.0,
            lifetime=0.3,
            source="sphere",
            size=0.2,
        )
    )
    ps.add_collider(
        motes.Plane(
            point=(0, 0, 0), normal=(0, 1, 0), restitution=1.0, detection="continuous",
            record_hits=True,
        )
    )  # fmt: skip
    ps.add_force(motes.Gravity())
    for _ in range(20):
        ps.advance(0.05, "symplectic_euler", dt=1e-3)
        a = ps.attributes
        t, x, nm = a["hit_time"], a["hit_position"], a["hit_normal"]
        never = ~np.isfinite(t)
        # the unhit keep the defaults; the hit ones were hit within their life
        assert (t[never] == -math.inf).all()
        assert (x[never] == 0).all() and (nm[never] == 0).all()
        assert (a["hits"][never] == 0).all()
        born = ps.time - a["age"]
        assert (t[~never] >= born[~never] - 1e-9).all()
        assert (t[~never] <= ps.time).all()
        assert np.abs(x[~never, 1]).max(initial=0) < 1e-12
        assert (nm[~never] == [0, 1, 0]).all()
        assert (a["hits"][~never] >= 1).all()
    assert ps.n > 100 and (~never).sum() > 50 and never.sum() > 50


SCENE = """
[simulation]
dim = 3
dt = 1e-3
duration = 0.6
fps = 10

[[particles]]
name = "drops"
shape = "points"
positions = [[0.0, 0.5, 0.0], [0.3, 5.0, 0.0]]

[[forces]]
type = "gravity"

[[colliders]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
restitution = 0.5
{extra}
"""


def test_a_scene_records_hits_into_its_bake_and_exports(tmp_path):
    scene = motes.Scene.from_toml(SCENE.format(extra="record_hits = true"), source="hits.toml")
    out = tmp_path / "hits.bake"
    motes.bake(scene, out)
    bake = motes.open_bake(out)
    first, last = bake[0], bake[len(bake) - 1]
    assert first.attributes["hit_time"].tolist() == [-math.inf, -math.inf]
    assert last.attributes["hit_position"].shape == (2, 3)
    # the drop from 0.5 m hits at about √(2h/g); the one from 5 m never does
    t = last.attributes["hit_time"]
    assert abs(t[0] - math.sqrt(2 * 0.5 / 9.81)) < 0.01 and t[1] == -math.inf
    assert last.attributes["hits"][0] >= 1
    # the same as the system built in code, bit for bit
    ps = scene.build()
    for k in range(1, 7):  # frame by frame, as a bake runs
        ps.advance(k / 10 - ps.time, "symplectic_euler", dt=1e-3)
    for name in ("hit_time", "hit_position", "hit_normal", "hits"):
        assert ps.attributes[name].tobytes() == last.attributes[name].tobytes(), name
    # exports carry them like any other attribute
    path = motes.export(bake, "csv", tmp_path / "hits.csv")
    with open(path, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if int(r["frame"]) == last.index]
    assert float(rows[0]["hit_time"]) == t[0] and float(rows[1]["hit_time"]) == -math.inf
    assert [float(rows[0][f"hit_normal[{j}]"]) for j in range(3)] == [0.0, 1.0, 0.0]


def test_vtk_and_ply_exports_carry_never_hit_as_minus_inf(tmp_path):
    import plyfile
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    scene = motes.Scene.from_toml(SCENE.format(extra="record_hits = true"), source="hits.toml")
    bake = motes.bake(scene, tmp_path / "hits.bake")
    want = bake[len(bake) - 1].attributes
    motes.export(bake, "vtk", tmp_path / "vtk")
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(str(sorted((tmp_path / "vtk").glob("*.vtp"))[-1]))
    reader.Update()
    data = reader.GetOutput().GetPointData()
    assert vtk_to_numpy(data.GetArray("hit_time")).tolist() == want["hit_time"].tolist()
    np.testing.assert_array_equal(vtk_to_numpy(data.GetArray("hit_normal")), want["hit_normal"])
    motes.export(bake, "ply", tmp_path / "ply")
    vertex = plyfile.PlyData.read(sorted((tmp_path / "ply").glob("*.ply"))[-1])["vertex"]
    assert vertex["hit_time"].tolist() == want["hit_time"].tolist()
    assert [vertex[f"hit_position[{j}]"][0] for j in range(3)] == want["hit_position"][0].tolist()


def test_a_resumed_bake_keeps_the_records(tmp_path):
    scene = motes.Scene.from_toml(SCENE.format(extra="record_hits = true"), source="hits.toml")
    full, cut = tmp_path / "full.bake", tmp_path / "cut.bake"
    motes.bake(scene, full)
    shutil.copytree(full, cut)
    # as if killed after frame 2 (the drop's bounce, at 0.32 s, still ahead)
    for folder in sorted((cut / "frames").iterdir())[3:]:
        shutil.rmtree(folder)
    manifest = json.loads((cut / "manifest.json").read_text())
    manifest["frames"] = manifest["frames"][:3]
    manifest["status"] = "running"
    (cut / "manifest.json").write_text(json.dumps(manifest))
    motes.resume(cut)
    a, b = motes.open_bake(full), motes.open_bake(cut)
    assert len(a) == len(b) == 7
    for fa, fb in zip(a, b, strict=True):
        for name in ("hit_time", "hit_position", "hit_normal", "hits"):
            assert fa.attributes[name].tobytes() == fb.attributes[name].tobytes(), name


@pytest.mark.parametrize("bad", ["3", '"yes"', "1.0"])
def test_a_bad_record_hits_in_a_scene_is_named_by_its_place(bad):
    with pytest.raises(motes.SceneError) as e:
        motes.Scene.from_toml(SCENE.format(extra=f"record_hits = {bad}"), source="bad.toml")
    assert [p.path for p in e.value.problems] == ["colliders[0].record_hits"], e.value
    assert e.value.problems[0].line == 21


def test_record_hits_from_python_is_a_flag_and_the_names_are_the_engines():
    with pytest.raises(motes.InputError, match="record_hits"):
        motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), record_hits=3)
    ps = system([0, 1, 0], [0, 0, 0])
    ps.add_collider(motes.Sphere(center=(0, 0, 0), radius=0.5))
    assert "hit_time" not in ps.attributes, "only a recording collider adds them"
    with pytest.raises(motes.InputError, match="clashes with a built-in"):
        ps.add_emitter(motes.Emitter(rate=1.0), attributes={"hit_time": 0.0})
    with pytest.raises(motes.InputError, match="width 3"):
        ps.add_attribute("hit_normal", (0.0, 1.0))
    ps.add_collider(motes.Sphere(center=(0, 0, 0), radius=0.5, record_hits=True))
    with pytest.raises(motes.InputError, match="hit_time"):
        ps.attributes["hit_time"] = math.inf
    ps.attributes["hit_time"] = -math.inf  # never hit


@pytest.mark.parametrize("detection", ["continuous", "discrete"])
def test_a_moving_collider_records_its_hits_where_and_when_they_are(detection):
    # a floor rising at u meets a particle at rest h above it at t = h / u,
    # at the particle's place; the hit is counted once
    h, u, dt = 0.37, 2.3, 1e-3
    ps = system([0.0, h, 0.0], [0.0, 0.0, 0.0])
    floor = motes.Box(
        center=(0.0, -0.5, 0.0),
        half_extents=(2.0, 0.5, 2.0),
        velocity=(0.0, u, 0.0),
        restitution=0.0,
        record_hits=True,
        detection=detection,
    )
    ps.add_collider(floor)
    ps.step(dt, steps=int(h / u / dt) + 3)
    a = ps.attributes
    t_star = h / u
    if detection == "continuous":
        assert abs(a["hit_time"][0] - t_star) < 1e-12, (a["hit_time"][0], t_star)
        np.testing.assert_allclose(a["hit_position"][0], [0.0, h, 0.0], rtol=0, atol=1e-12)
    else:  # found at the end of the step in which it happened
        step_end = math.ceil(t_star / dt) * dt
        assert abs(a["hit_time"][0] - step_end) < 1e-9, (a["hit_time"][0], step_end)
    np.testing.assert_allclose(a["hit_normal"][0], [0, 1, 0], rtol=0, atol=1e-12)
    assert a["hits"][0] == 1
    # with no rebound it rides on the floor, at its speed
    assert ps.velocities[0, 1] == pytest.approx(u, abs=1e-9)
