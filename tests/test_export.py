"""Exports read back with independent readers: vtk, plyfile, pxr, csv."""

from __future__ import annotations

import csv
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import plyfile
import pytest
from pxr import Usd, UsdGeom
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

import motes

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cloth(tmp_path_factory):
    text = (ROOT / "scenes" / "cloth.toml").read_text()
    text = text.replace("counts = [48, 1, 48]", "counts = [12, 1, 10]").replace(
        "indices = [0, 47]", "indices = [0, 11]"
    )
    text = text.replace("duration = 3.0", "duration = 0.2")
    out = tmp_path_factory.mktemp("cloth") / "cloth.bake"
    return motes.bake(motes.Scene.from_toml(text), out)


@pytest.fixture(scope="module")
def flow2d(tmp_path_factory):
    text = (ROOT / "scenes" / "flow.toml").read_text()
    text = text.replace("duration = 12.566370614359172", "duration = 0.2").replace(
        "count = 2000", "count = 50"
    )
    out = tmp_path_factory.mktemp("flow") / "flow.bake"
    return motes.bake(motes.Scene.from_toml(text), out)


def test_vtk_series_reads_back_with_vtk(cloth, tmp_path):
    pvd = motes.export(cloth, "vtk", tmp_path / "vtk")
    collection = ET.parse(pvd).getroot().find("Collection")
    assert collection is not None
    entries = [e for e in collection if e.get("part") == "0"]  # part 1: the ground plane
    times = [float(e.get("timestep", "nan")) for e in entries]
    assert times == cloth.times.tolist()
    for e, frame in zip(entries, cloth, strict=True):
        r = vtkXMLPolyDataReader()
        r.SetFileName(str(pvd.parent / e.get("file", "")))
        r.Update()
        poly = r.GetOutput()
        assert np.array_equal(vtk_to_numpy(poly.GetPoints().GetData()), frame.positions)
        v = vtk_to_numpy(poly.GetPointData().GetArray("velocity"))
        assert np.array_equal(v, frame.velocities)
        speed = vtk_to_numpy(poly.GetPointData().GetArray("speed"))
        assert np.allclose(speed, np.linalg.norm(frame.velocities, axis=1))
        lines = vtk_to_numpy(poly.GetLines().GetConnectivityArray()).reshape(-1, 2)
        assert np.array_equal(lines, cloth.springs)
        assert poly.GetNumberOfVerts() == cloth.n


def test_vtk_of_a_2d_bake_gets_z_zero(flow2d, tmp_path):
    pvd = motes.export(flow2d, "vtk", tmp_path / "vtk")
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(pvd.parent / "frame_000003.vtp"))
    r.Update()
    x = vtk_to_numpy(r.GetOutput().GetPoints().GetData())
    assert np.array_equal(x[:, :2], flow2d[3].positions) and not x[:, 2].any()


def test_ply_reads_back_with_plyfile(cloth, tmp_path):
    folder = motes.export(cloth, "ply", tmp_path / "ply")
    for frame in cloth:
        ply = plyfile.PlyData.read(folder / f"frame_{frame.index:06d}.ply")
        v = ply["vertex"]
        assert np.array_equal(np.stack([v["x"], v["y"], v["z"]], axis=1), frame.positions)
        assert np.array_equal(np.stack([v["vx"], v["vy"], v["vz"]], axis=1), frame.velocities)
        assert np.array_equal(v["id"], np.arange(cloth.n))
        e = ply["edge"]
        assert np.array_equal(np.stack([e["vertex1"], e["vertex2"]], axis=1), cloth.springs)


def test_csv_reads_back_with_the_csv_module(cloth, tmp_path):
    path = motes.export(cloth, "csv", tmp_path / "cloth.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(cloth) * cloth.n
    assert list(rows[0]) == ["frame", "time", "id", "x", "y", "z", "vx", "vy", "vz"]
    for frame in (cloth[0], cloth[-1]):
        mine = [r for r in rows if int(r["frame"]) == frame.index]
        x = np.array([[float(r[c]) for c in "xyz"] for r in mine])
        v = np.array([[float(r["v" + c]) for c in "xyz"] for r in mine])
        assert np.array_equal(x, frame.positions), "17 digits round-trip float64"
        assert np.array_equal(v, frame.velocities)
        assert float(mine[0]["time"]) == frame.time


def test_usd_reads_back_with_pxr(cloth, tmp_path):
    path = motes.export(cloth, "usd", tmp_path / "cloth.usdc")
    stage = Usd.Stage.Open(str(path))
    assert stage.GetTimeCodesPerSecond() == cloth.manifest["fps"]
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    points = UsdGeom.Points(stage.GetPrimAtPath("/motes/particles"))
    assert np.array_equal(np.array(points.GetIdsAttr().Get()), np.arange(cloth.n))
    samples = points.GetPointsAttr().GetTimeSamples()
    assert samples == list(range(len(cloth)))
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/motes/springs"))
    assert len(curves.GetCurveVertexCountsAttr().Get()) == len(cloth.springs)
    for frame in cloth:
        x = np.array(points.GetPointsAttr().Get(frame.index))
        v = np.array(points.GetVelocitiesAttr().Get(frame.index))
        assert np.allclose(x, frame.positions, rtol=1e-6, atol=1e-7), "float32 in USD"
        assert np.allclose(v, frame.velocities, rtol=1e-6, atol=1e-6)
        ends = np.array(curves.GetPointsAttr().Get(frame.index)).reshape(-1, 2, 3)
        assert np.allclose(ends[:, 0], frame.positions[cloth.springs[:, 0]], atol=1e-6)
        t = points.GetPrim().GetAttribute("motes:time").Get(frame.index)
        assert t == frame.time


def test_export_cli_refuses_existing_output_and_bad_formats(cloth, tmp_path):
    out = tmp_path / "c.csv"
    out.write_text("mine")

    def run(*args):
        return subprocess.run(
            [sys.executable, "-m", "motes", "export", str(cloth.path), *args],
            capture_output=True,
            text=True,
        )

    r = run("--format", "csv", "--out", str(out))
    assert r.returncode == 2 and "exists already" in r.stderr and out.read_text() == "mine"
    r = run("--format", "csv", "--out", str(out), "--force")  # not an export: kept
    assert r.returncode == 2 and "not an earlier csv export" in r.stderr
    assert out.read_text() == "mine"
    ours = tmp_path / "ours.csv"
    assert run("--format", "csv", "--out", str(ours)).returncode == 0
    r = run("--format", "csv", "--out", str(ours), "--force")  # an earlier export: replaced
    assert r.returncode == 0, r.stderr
    r = run("--format", "obj", "--out", str(out))
    assert r.returncode == 2 and "invalid choice" in r.stderr
    r = run("--format", "usd", "--out", str(tmp_path / "c.abc"))
    assert r.returncode == 2 and ".usd, .usda or .usdc" in r.stderr


def test_csv_of_a_2d_flow_bake_has_positions_only(flow2d, tmp_path):
    path = motes.export(flow2d, "csv", tmp_path / "flow.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["frame", "time", "id", "x", "y"]
    last = [r for r in rows if int(r["frame"]) == flow2d[-1].index]
    x = np.array([[float(r["x"]), float(r["y"])] for r in last])
    assert np.array_equal(x, flow2d[-1].positions)


# -- the colliders beside the particles ------------------------------------------

SHAPES_SCENE = """
title = "shapes"
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
duration = 0.05
fps = 40
[[particles]]
name = "grid"
shape = "grid"
origin = [-1.0, 2.0, -1.0]
counts = [3, 1, 3]
spacing = 1.0
mass = 0.1
[[colliders]]
name = "ball"
type = "sphere"
center = [-0.8, 0.4, 0.2]
radius = 0.5
[[colliders]]
name = "plinth"
type = "box"
center = [0.8, 0.3, 0.0]
half_extents = [0.4, 0.3, 0.5]
rotation = [0.9238795325112867, 0.0, 0.3826834323650898, 0.0]
[[colliders]]
name = "rail"
type = "capsule"
a = [-0.8, 0.2, 1.0]
b = [0.8, 0.9, 1.0]
radius = 0.2
[[colliders]]
name = "post"
type = "cylinder"
a = [0.0, 0.0, -1.0]
b = [0.3, 1.2, -1.0]
radius = 0.25
[[colliders]]
name = "ground"
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
"""


def _rotation(q):
    w, a, b, c = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (b * b + c * c), 2 * (a * b - w * c), 2 * (a * c + w * b)],
            [2 * (a * b + w * c), 1 - 2 * (a * a + c * c), 2 * (b * c - w * a)],
            [2 * (a * c - w * b), 2 * (b * c + w * a), 1 - 2 * (a * a + b * b)],
        ]
    )


def _to_segment(x, a, b):
    a, b = np.asarray(a), np.asarray(b)
    s = np.clip((x - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(x - (a + s[:, None] * (b - a)), axis=1)


def _on_surface(c, x):
    """How far points ``x`` are from collider ``c``'s surface (m), written
    from the shapes' definitions."""
    if c["type"] == "sphere":
        return np.abs(np.linalg.norm(x - c["center"], axis=1) - c["radius"])
    if c["type"] == "box":
        local = (x - c["center"]) @ _rotation(c["rotation"])  # into the box's axes
        return np.abs(np.max(np.abs(local) / c["half_extents"], axis=1) - 1.0)
    if c["type"] == "capsule":
        return np.abs(_to_segment(x, c["a"], c["b"]) - c["radius"])
    if c["type"] == "cylinder":
        a, b = np.asarray(c["a"]), np.asarray(c["b"])
        axis = (b - a) / np.linalg.norm(b - a)
        s = (x - a) @ axis
        radial = np.linalg.norm((x - a) - s[:, None] * axis, axis=1)
        side = np.abs(radial - c["radius"])
        caps = np.minimum(np.abs(s), np.abs(s - np.linalg.norm(b - a)))
        return np.where(radial <= c["radius"] + 1e-9, np.minimum(side, caps), np.inf)
    if c["type"] == "plane":
        return np.abs((x - c["point"]) @ np.asarray(c["normal"]))
    raise AssertionError(c["type"])


@pytest.fixture(scope="module")
def shapes_bake(tmp_path_factory):
    out = tmp_path_factory.mktemp("shapes") / "shapes.bake"
    return motes.bake(motes.Scene.from_toml(SHAPES_SCENE), out)


def _scene_colliders():
    import tomllib

    return tomllib.loads(SHAPES_SCENE)["colliders"]


def test_vtk_export_holds_each_collider_s_surface_where_the_scene_puts_it(shapes_bake, tmp_path):
    pvd = motes.export(shapes_bake, "vtk", tmp_path / "vtk")
    collection = ET.parse(pvd).getroot().find("Collection")
    assert collection is not None
    parts = [(e.get("part"), e.get("file")) for e in collection]
    assert parts.count(("1", "colliders.vtp")) == len(shapes_bake)
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(pvd.parent / "colliders.vtp"))
    r.Update()
    poly = r.GetOutput()
    x = vtk_to_numpy(poly.GetPoints().GetData())
    tri = vtk_to_numpy(poly.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    which = vtk_to_numpy(poly.GetCellData().GetArray("collider"))
    given = _scene_colliders()
    assert sorted(set(which.tolist())) == list(range(len(given)))
    for i, c in enumerate(given):
        corners = x[tri[which == i].ravel()]
        assert len(corners) >= 6, c["name"]
        # the mesh's vertices lie on the shape (a tessellation's vertices do)
        assert _on_surface(c, corners).max() < 1e-9, c["name"]
    # the ground's square lies under the particles' middle
    ground = x[tri[which == 4].ravel()]
    middle = np.mean([f.positions.mean(axis=0) for f in shapes_bake], axis=0)
    assert ground[:, 0].min() < middle[0] < ground[:, 0].max()


def test_ply_export_holds_the_same_collider_meshes_read_with_plyfile(shapes_bake, tmp_path):
    motes.export(shapes_bake, "ply", tmp_path / "ply")
    ply = plyfile.PlyData.read(str(tmp_path / "ply" / "colliders.ply"))
    x = np.stack([ply["vertex"][k] for k in "xyz"], axis=1)
    faces = np.stack(ply["face"]["vertex_indices"])
    which = np.asarray(ply["face"]["collider"])
    for i, c in enumerate(_scene_colliders()):
        assert _on_surface(c, x[faces[which == i].ravel()]).max() < 1e-9, c["name"]


def test_usd_export_holds_usd_shapes_placed_and_sized_as_the_scene_says(shapes_bake, tmp_path):
    from pxr import Gf

    stage = Usd.Stage.Open(str(motes.export(shapes_bake, "usd", tmp_path / "s.usda")))
    kinds = {"sphere": "Sphere", "box": "Cube", "capsule": "Capsule", "cylinder": "Cylinder"}
    kinds["plane"] = "Plane"
    for c in _scene_colliders():
        prim = stage.GetPrimAtPath(f"/motes/colliders/{c['name']}")
        assert prim.IsValid() and prim.GetTypeName() == kinds[c["type"]], c["name"]
        world = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
        # the shape's own points, through USD's transform, land on the scene's shape
        if c["type"] == "sphere":
            r = prim.GetAttribute("radius").Get()
            own = np.array([[r, 0, 0], [0, -r, 0], [0, 0, r]])
        elif c["type"] == "box":
            own = np.array([[1, 0.3, -1], [-1, 1, 0.5], [0.2, -1, 1]])  # size 2: faces at ±1
        elif c["type"] in ("capsule", "cylinder"):
            r, h = prim.GetAttribute("radius").Get(), prim.GetAttribute("height").Get()
            assert prim.GetAttribute("axis").Get() == "Y"
            own = np.array([[r, 0.0, 0], [0, h / 2 + (r if c["type"] == "capsule" else 0), 0]])
        else:
            assert prim.GetAttribute("axis").Get() == "Y"
            own = np.array([[0.5, 0, -0.5], [-2, 0, 1]])
        placed = np.array([world.Transform(Gf.Vec3d(*p)) for p in own])
        assert _on_surface(c, placed).max() < 1e-9, c["name"]


def test_a_triangle_mesh_collider_is_exported_as_its_own_triangles(tmp_path):
    import trimesh
    from pxr import Gf  # noqa: F401

    source = ROOT / "scenes" / "bowl.toml"
    scene = source.read_text().replace("duration = ", "duration = 0.05 #")
    scene = motes.Scene.from_toml(scene, source=str(source), folder=source.parent)
    bake = motes.bake(scene, tmp_path / "b.bake")
    bowl = trimesh.load(ROOT / "scenes" / "bowl.obj", process=False)
    pvd = motes.export(bake, "vtk", tmp_path / "vtk")
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(pvd.parent / "colliders.vtp"))
    r.Update()
    poly = r.GetOutput()
    x = vtk_to_numpy(poly.GetPoints().GetData())
    tri = vtk_to_numpy(poly.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    which = vtk_to_numpy(poly.GetCellData().GetArray("collider"))
    mesh = next(i for i, c in enumerate(bake.scene.model.colliders) if c.type == "triangle_mesh")
    # the same triangles as the file's, read by trimesh (as sets of corners)
    ours = {tuple(sorted(map(tuple, np.round(x[t], 6)))) for t in tri[which == mesh]}
    theirs = {tuple(sorted(map(tuple, np.round(bowl.vertices[t], 6)))) for t in bowl.faces}
    assert ours == theirs
    stage = Usd.Stage.Open(str(motes.export(bake, "usd", tmp_path / "b.usda")))
    prims = [p for p in stage.Traverse() if p.GetTypeName() == "Mesh"]
    assert len(prims) == 1
    counts = UsdGeom.Mesh(prims[0]).GetFaceVertexCountsAttr().Get()
    assert len(counts) == len(bowl.faces) and set(counts) == {3}


def test_an_export_whose_mesh_file_is_gone_holds_the_bake_s_own_copy(tmp_path):
    folder = tmp_path / "scene"
    folder.mkdir()
    (folder / "bowl.obj").write_bytes((ROOT / "scenes" / "bowl.obj").read_bytes())
    source = folder / "bowl.toml"
    text = (ROOT / "scenes" / "bowl.toml").read_text().replace("duration = ", "duration = 0.05 #")
    source.write_text(text)
    bake = motes.bake(source, tmp_path / "b.bake")
    (folder / "bowl.obj").unlink()
    # a bake holds its meshes (format version 4): the file is not needed
    pvd = motes.export(motes.open_bake(bake.path), "vtk", tmp_path / "vtk")
    assert (pvd.parent / "colliders.vtp").exists()
    assert len(list(pvd.parent.glob("frame_*.vtp"))) == len(bake)


def test_an_export_of_an_old_bake_whose_mesh_file_is_gone_keeps_the_particles_and_says_so(
    tmp_path,
):
    import json

    from motes.bakes import schema

    folder = tmp_path / "scene"
    folder.mkdir()
    (folder / "bowl.obj").write_bytes((ROOT / "scenes" / "bowl.obj").read_bytes())
    source = folder / "bowl.toml"
    text = (ROOT / "scenes" / "bowl.toml").read_text().replace("duration = ", "duration = 0.05 #")
    source.write_text(text)
    bake = motes.bake(source, tmp_path / "b.bake")
    # as a bake of format version 3 has it: no colliders stored
    manifest = json.loads((bake.path / "manifest.json").read_text())
    manifest["format_version"] = 3
    del manifest["colliders"]
    manifest["static"] = {"springs": manifest["static"]["springs"]}
    for record in manifest["frames"]:
        del record["files"]["colliders"]
        record["sha256"] = schema.record_sha256(record)
        frame = bake.path / "frames" / f"{record['index']:06d}"
        (frame / "frame.json").write_text(json.dumps(record))
        (frame / "colliders.npy").unlink()
    manifest["header_sha256"] = schema.header_sha256(manifest)
    (bake.path / "manifest.json").write_text(json.dumps(manifest))
    (folder / "bowl.obj").unlink()
    with pytest.warns(UserWarning, match="colliders are left out"):
        pvd = motes.export(motes.open_bake(bake.path), "vtk", tmp_path / "vtk")
    assert not (pvd.parent / "colliders.vtp").exists()
    assert len(list(pvd.parent.glob("frame_*.vtp"))) == len(bake)


def test_a_frame_without_particles_exports_in_every_format(tmp_path):
    # the bowl's first frame is before its first grain is born
    source = ROOT / "scenes" / "bowl.toml"
    text = source.read_text().replace("duration = ", "duration = 0.05 #")
    scene = motes.Scene.from_toml(text, source=str(source), folder=source.parent)
    bake = motes.bake(scene, tmp_path / "b.bake")
    assert bake[0].n == 0 and bake[0].attributes and bake[len(bake) - 1].n > 0
    for fmt, out in (("vtk", "vtk"), ("ply", "ply"), ("csv", "b.csv"), ("usd", "b.usda")):
        motes.export(bake, fmt, tmp_path / out)
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(tmp_path / "vtk" / "frame_000000.vtp"))
    r.Update()
    assert r.GetOutput().GetNumberOfPoints() == 0
    assert plyfile.PlyData.read(str(tmp_path / "ply" / "frame_000000.ply"))["vertex"].count == 0
