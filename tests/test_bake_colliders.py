"""Bakes hold their colliders (format version 4): each collider's geometry
(a triangle mesh's arrays too, so a bake needs no mesh file) and where each
is at every frame, as the engine placed it. The poses are checked against
closed forms of the scenes' motions (a paddle turning at a constant
angular velocity, a sphere following keys), the meshes against the file
read by trimesh; exports are read back with vtk, plyfile and pxr and the
paddle must be where the closed form puts it; a bake whose scene named a
mesh file resumes, after kill -9 too, with the file gone and the same bits.

``tests/data/v3_bake/`` is a real bake of format version 3 (made by the
release that wrote version 3, before the colliders were stored) of
``tests/data/v3_paddle.toml`` (``scenes/paddle.toml`` cut to 0.2 s)::

    cd tests/data && motes run v3_paddle.toml --out v3_bake

It still opens, exports (its poses computed from its scene, by the
engine) and resumes.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import plyfile
import pytest
import trimesh
from killing import kill_at_frames
from pxr import Gf, Usd, UsdGeom
from test_bake import same_frames
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

import motes
from motes.bakes import schema

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
DATA = TESTS / "data"
V3 = DATA / "v3_bake"
PADDLE = ROOT / "scenes" / "paddle.toml"
OMEGA = -4.0
"""The paddle's angular velocity about z (rad/s), as scenes/paddle.toml gives it."""
AXIS = np.array([0.0, 1.0, 0.0])
"""The point it turns about (its centre, m)."""
HALF = np.array([0.7, 0.03, 0.2])
"""Its half sides (m)."""


def _rz(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _on_paddle(x: np.ndarray, t: float) -> float:
    """How far the points ``x`` are from the paddle's surface at time ``t``
    (s), by the closed form: a box turned by ω t about z through its centre."""
    local = (np.asarray(x, dtype=np.float64) - AXIS) @ _rz(OMEGA * t)  # R^T (x - c), row-wise
    return float(np.abs(np.max(np.abs(local) / HALF, axis=1) - 1.0).max())


def _paddle_text(duration: float, rate: float = 200.0) -> str:
    text = PADDLE.read_text()
    text = text.replace("duration = 3.0 ", f"duration = {duration} ")
    return text.replace("rate = 800.0 ", f"rate = {rate} ")


@pytest.fixture(scope="module")
def paddle(tmp_path_factory) -> motes.Bake:
    """The paddle scene cut to 0.5 s (16 frames at 30 fps)."""
    out = tmp_path_factory.mktemp("paddle") / "paddle.bake"
    return motes.bake(motes.Scene.from_toml(_paddle_text(0.5), source="paddle.toml"), out)


# -- what a bake stores ------------------------------------------------------------


def test_the_paddle_s_stored_pose_at_every_frame_is_the_closed_form_turn(paddle):
    assert paddle.version == 4
    for f in paddle:
        poses = paddle.collider_poses(f.index)
        assert len(poses) == 2
        half = OMEGA * f.time / 2  # about z: (cos θ/2, 0, 0, sin θ/2), θ = ω t
        np.testing.assert_allclose(
            poses.rotations[0], [np.cos(half), 0, 0, np.sin(half)], rtol=0, atol=1e-14
        )
        np.testing.assert_array_equal(poses.positions[0], AXIS)  # it turns in place
        # the floor does not move
        np.testing.assert_array_equal(poses.positions[1], [0.0, 0.0, 0.0])
        np.testing.assert_array_equal(poses.rotations[1], [1.0, 0.0, 0.0, 0.0])
        assert f.collider_poses.rows().tobytes() == poses.rows().tobytes()
        # a corner of the paddle, placed by the pose, is on the closed form's box
        corner = poses.place(0, AXIS + HALF, paddle.colliders[0].origin)
        assert _on_paddle(corner, f.time) < 1e-12
        np.testing.assert_allclose(corner[0], AXIS + _rz(OMEGA * f.time) @ HALF, atol=1e-14)


def test_the_stored_geometry_is_the_scene_s(paddle):
    given = motes.Scene.load(PADDLE).model.colliders
    stored = paddle.colliders
    assert [(g.name, g.type) for g in stored] == [("paddle", "box"), ("floor", "plane")]
    for g, c in zip(stored, given, strict=True):
        for key, value in g.shape.items():
            assert getattr(c, key) == value, (c.name, key)
        assert g.vertices is None and g.triangles is None
    np.testing.assert_array_equal(stored[0].origin, AXIS)
    np.testing.assert_array_equal(stored[1].origin, [0.0, 0.0, 0.0])
    manifest = json.loads((paddle.path / "manifest.json").read_text())
    assert manifest["colliders"][0]["shape"] == {
        "center": [0.0, 1.0, 0.0],
        "half_extents": [0.7, 0.03, 0.2],
    }
    # the header's checksum covers them
    manifest["colliders"][0]["shape"]["half_extents"][0] = 0.8
    assert schema.header_sha256(manifest) != manifest["header_sha256"]


def test_keyed_motion_is_stored_as_the_keys_interpolate_it(tmp_path):
    # a sphere keyed from the origin to (2, 0, 0) and a quarter turn about y
    # over 1 s, held after: positions linear, the turn's angle linear (slerp)
    scene = motes.Scene.from_toml(
        """
[simulation]
integrator = "symplectic_euler"
dt = 1e-2
duration = 1.5
fps = 10
[[particles]]
name = "p"
shape = "points"
positions = [[0.0, 5.0, 0.0]]
[[colliders]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.5
keys = [
  { t = 0.0, center = [0.0, 0.0, 0.0] },
  { t = 1.0, center = [2.0, 0.0, 0.0], rotation = [0.7071067811865476, 0.0, 0.7071067811865476, 0.0] },
]
"""
    )
    bake = motes.bake(scene, tmp_path / "keys.bake")
    assert len(bake) == 16
    for f in bake:
        s = min(f.time, 1.0)
        poses = f.collider_poses
        np.testing.assert_allclose(poses.positions[0], [2 * s, 0, 0], atol=1e-14)
        angle = np.pi / 2 * s
        np.testing.assert_allclose(
            poses.rotations[0], [np.cos(angle / 2), 0, np.sin(angle / 2), 0], atol=1e-14
        )


def test_a_frame_s_poses_that_do_not_fit_the_manifest_are_refused(paddle, tmp_path):
    bake = Path(shutil.copytree(paddle.path, tmp_path / "b"))
    record = json.loads((bake / "frames" / "000002" / "frame.json").read_text())
    del record["files"]["colliders"]
    record["sha256"] = schema.record_sha256(record)
    (bake / "frames" / "000002" / "frame.json").write_text(json.dumps(record))
    manifest = json.loads((bake / "manifest.json").read_text())
    manifest["frames"] = manifest["frames"][:2]
    (bake / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(motes.BakeError, match=r"frame 2 .*lacks \['colliders'\]"):
        motes.open_bake(bake)
    record["files"]["colliders"] = dict(paddle[2].record["files"]["colliders"], shape=[3, 7])
    record["sha256"] = schema.record_sha256(record)
    (bake / "frames" / "000002" / "frame.json").write_text(json.dumps(record))
    with pytest.raises(motes.BakeError, match=r"colliders\.npy\): shape \[3, 7\]"):
        motes.open_bake(bake)


# -- meshes: a bake holds them -----------------------------------------------------

MESHED = """
[[colliders]]
name = "bowl"
type = "triangle_mesh"
path = "meshes/bowl.obj"
restitution = 0.3
"""


def _meshed_scene(folder: Path, duration: float, rate: float) -> Path:
    """The paddle scene with the bowl's mesh file under it, in ``folder``."""
    (folder / "meshes").mkdir(parents=True)
    shutil.copy(ROOT / "scenes" / "bowl.obj", folder / "meshes" / "bowl.obj")
    source = folder / "paddle.toml"
    source.write_text(_paddle_text(duration, rate) + MESHED)
    return source


def test_a_bake_holds_its_mesh_file_s_arrays_and_opens_without_the_file(tmp_path):
    source = _meshed_scene(tmp_path / "scene", 0.2, 400.0)
    bake = motes.bake(source, tmp_path / "m.bake")
    bowl = trimesh.load(ROOT / "scenes" / "bowl.obj", process=False)
    shutil.rmtree(tmp_path / "scene")  # no scene folder any more
    again = motes.open_bake(bake.path)
    mesh = again.colliders[2]
    assert mesh.type == "triangle_mesh" and mesh.name == "bowl"
    assert mesh.vertices is not None and mesh.triangles is not None
    np.testing.assert_array_equal(mesh.vertices, np.asarray(bowl.vertices, dtype=np.float64))
    np.testing.assert_array_equal(mesh.triangles, np.asarray(bowl.faces))
    assert (again.path / "static" / "collider.2.vertices.npy").is_file()
    # its scene reads the bake's copy: the engine gets the same mesh
    model = again.scene.model.colliders[2]
    np.testing.assert_array_equal(np.asarray(model.vertices), mesh.vertices)
    # and it exports with the mesh where the bake put it (at rest: as given)
    pvd = motes.export(again, "vtk", tmp_path / "vtk")
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(pvd.parent / "colliders_000003.vtp"))
    r.Update()
    poly = r.GetOutput()
    x = vtk_to_numpy(poly.GetPoints().GetData())
    tri = vtk_to_numpy(poly.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    which = vtk_to_numpy(poly.GetCellData().GetArray("collider"))
    ours = {tuple(sorted(map(tuple, np.round(x[t], 9)))) for t in tri[which == 2]}
    theirs = {tuple(sorted(map(tuple, np.round(bowl.vertices[t], 9)))) for t in bowl.faces}
    assert ours == theirs


def test_a_bake_s_scene_naming_a_path_out_of_its_folder_is_refused(tmp_path):
    source = _meshed_scene(tmp_path / "scene", 0.1, 100.0)
    bake = motes.bake(source, tmp_path / "m.bake")
    manifest = json.loads((bake.path / "manifest.json").read_text())
    for bad in ("../meshes/bowl.obj", "/etc/bowl.obj"):
        changed = json.loads(json.dumps(manifest))
        changed["scene"]["text"] = manifest["scene"]["text"].replace("meshes/bowl.obj", bad)
        changed["header_sha256"] = schema.header_sha256(changed)
        (bake.path / "manifest.json").write_text(json.dumps(changed))
        with pytest.raises(motes.SceneError, match="outside the scene's folder"):
            _ = motes.open_bake(bake.path).scene


def test_a_meshed_bake_cut_short_resumes_without_its_scene_folder_to_the_same_bits(tmp_path):
    source = _meshed_scene(tmp_path / "scene", 0.3, 400.0)
    whole = motes.bake(source, tmp_path / "whole")
    cut = Path(shutil.copytree(whole.path, tmp_path / "cut"))
    for folder in sorted((cut / "frames").iterdir())[4:]:
        shutil.rmtree(folder)
    manifest = json.loads((cut / "manifest.json").read_text())
    manifest["frames"], manifest["status"] = manifest["frames"][:4], "running"
    (cut / "manifest.json").write_text(json.dumps(manifest))
    shutil.rmtree(tmp_path / "scene")
    done = motes.resume(cut)
    assert done.complete
    same_frames(whole.path, cut)


def _motes(*args: object) -> list[str]:
    return [sys.executable, "-m", "motes", *map(str, args)]


def test_kill_9_in_a_meshed_moving_bake_then_resume_without_the_scene_folder(tmp_path):
    """Kills a real ``motes run`` of the paddle with a mesh file beside its
    scene with SIGKILL; the scene's folder is then removed, the bake resumed
    (again killed, resumed) and compared file by file with a run never
    interrupted."""
    source = _meshed_scene(tmp_path / "scene", 1.0, 30000.0)
    whole = tmp_path / "whole"
    r = subprocess.run(_motes("run", source, "--out", whole), capture_output=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "killed"
    start = ["run", source, "--out", out]
    resume = ["run", "--resume", out]
    kills = kill_at_frames(_motes, start, resume, out, [4])
    shutil.rmtree(tmp_path / "scene")
    kills += kill_at_frames(_motes, start, resume, out, [12])
    assert kills == 2, "the run ended before it could be killed"
    r = subprocess.run(_motes(*resume), capture_output=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert motes.open_bake(out).complete
    same_frames(whole, out)
    for k in (0, 7, 29):
        t = motes.open_bake(out)[k].time
        pose = motes.open_bake(out).collider_poses(k)
        assert abs(pose.rotations[0][3] - np.sin(OMEGA * t / 2)) < 1e-14


# -- exports: the colliders where each frame has them ----------------------------------


def _paddle_cells(x: np.ndarray, tri: np.ndarray, which: np.ndarray) -> np.ndarray:
    return x[tri[which == 0].ravel()]


def test_vtk_export_places_the_paddle_at_each_frame_where_the_closed_form_has_it(paddle, tmp_path):
    import xml.etree.ElementTree as ET

    pvd = motes.export(paddle, "vtk", tmp_path / "vtk")
    entries = ET.parse(pvd).getroot().find("Collection")
    assert entries is not None
    parts = {
        (float(e.get("timestep", "nan")), e.get("file")) for e in entries if e.get("part") == "1"
    }
    assert parts == {(f.time, f"colliders_{f.index:06d}.vtp") for f in paddle}
    for f in (paddle[0], paddle[5], paddle[-1]):
        r = vtkXMLPolyDataReader()
        r.SetFileName(str(pvd.parent / f"colliders_{f.index:06d}.vtp"))
        r.Update()
        poly = r.GetOutput()
        x = vtk_to_numpy(poly.GetPoints().GetData())
        tri = vtk_to_numpy(poly.GetPolys().GetConnectivityArray()).reshape(-1, 3)
        which = vtk_to_numpy(poly.GetCellData().GetArray("collider"))
        corners = _paddle_cells(x, tri, which)
        assert len(corners) >= 8
        assert _on_paddle(corners, f.time) < 1e-9
        # and not where it started (it has turned by then)
        if f.time > 0.1:
            assert _on_paddle(corners, 0.0) > 0.1
        floor = x[tri[which == 1].ravel()]
        assert np.abs(floor[:, 1]).max() == 0.0


def test_ply_export_places_the_paddle_at_each_frame_read_with_plyfile(paddle, tmp_path):
    motes.export(paddle, "ply", tmp_path / "ply")
    for f in (paddle[0], paddle[7], paddle[-1]):
        ply = plyfile.PlyData.read(str(tmp_path / "ply" / f"colliders_{f.index:06d}.ply"))
        x = np.stack([ply["vertex"][k] for k in "xyz"], axis=1)
        faces = np.stack(ply["face"]["vertex_indices"])
        which = np.asarray(ply["face"]["collider"])
        assert _on_paddle(x[faces[which == 0].ravel()], f.time) < 1e-9


def test_usd_export_time_samples_the_paddle_s_transform_read_with_pxr(paddle, tmp_path):
    stage = Usd.Stage.Open(str(motes.export(paddle, "usd", tmp_path / "p.usda")))
    prim = stage.GetPrimAtPath("/motes/colliders/paddle")
    assert prim.GetTypeName() == "Cube"
    orient = prim.GetAttribute("xformOp:orient")
    assert orient.GetNumTimeSamples() == len(paddle)
    floor = stage.GetPrimAtPath("/motes/colliders/floor")
    assert floor.GetAttribute("xformOp:orient").GetNumTimeSamples() == 0  # it stays put
    cube = np.array([[1, 1, 1], [-1, 1, -1], [1, -1, -1], [-1, -1, 1], [1, 0.3, -1]])
    for f in (paddle[0], paddle[4], paddle[-1]):
        world = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode(f.index))
        placed = np.array([world.Transform(Gf.Vec3d(*p)) for p in cube.astype(float)])
        assert _on_paddle(placed, f.time) < 1e-9
        np.testing.assert_allclose(placed[0], AXIS + _rz(OMEGA * f.time) @ HALF, atol=1e-12)


def test_usd_export_places_a_mesh_by_its_points_as_given_and_its_pose(tmp_path):
    # a mesh that turns with the paddle: its points are the file's, its
    # xformOps the pose (y -> p + R (y - origin); a mesh's origin is 0)
    source = _meshed_scene(tmp_path / "scene", 0.2, 100.0)
    text = source.read_text().replace(
        'path = "meshes/bowl.obj"', 'path = "meshes/bowl.obj"\nangular_velocity = [0.0, 0.0, -4.0]'
    )
    source.write_text(text)
    bake = motes.bake(source, tmp_path / "m.bake")
    bowl = trimesh.load(ROOT / "scenes" / "bowl.obj", process=False)
    stage = Usd.Stage.Open(str(motes.export(bake, "usd", tmp_path / "m.usda")))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/motes/colliders/bowl"))
    points = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
    np.testing.assert_allclose(points, bowl.vertices, atol=1e-6)
    for f in (bake[0], bake[-1]):
        world = UsdGeom.Xformable(mesh.GetPrim()).ComputeLocalToWorldTransform(
            Usd.TimeCode(f.index)
        )
        placed = np.array([world.Transform(Gf.Vec3d(*p)) for p in bowl.vertices[:20]])
        np.testing.assert_allclose(placed, bowl.vertices[:20] @ _rz(OMEGA * f.time).T, atol=1e-6)


# -- the version-3 bake: it opens, exports and resumes ---------------------------------


def test_the_committed_version_3_bake_is_of_format_version_3():
    manifest = json.loads((V3 / "manifest.json").read_text())
    assert manifest["format_version"] == 3 and "colliders" not in manifest
    assert not (V3 / "frames" / "000003" / "colliders.npy").exists()


def test_a_version_3_bake_opens_with_its_frames_equal_to_a_bake_made_now(tmp_path):
    old = motes.open_bake(V3)
    now = motes.bake(DATA / "v3_paddle.toml", tmp_path / "now.bake")
    assert old.version == 3 and now.version == 4 and len(old) == len(now) == 7
    for a, b in zip(old, now, strict=True):
        for name in ("positions", "velocities", "ids", "masses"):
            assert np.asarray(getattr(a, name)).tobytes() == np.asarray(getattr(b, name)).tobytes()
        # its poses, computed from its scene by the engine, are the ones a bake stores now
        assert a.collider_poses.rows().tobytes() == b.collider_poses.rows().tobytes()
    assert [(g.name, g.type) for g in old.colliders] == [(g.name, g.type) for g in now.colliders]
    for g, h in zip(old.colliders, now.colliders, strict=True):
        np.testing.assert_array_equal(g.origin, h.origin)
        assert g.shape == h.shape


def test_a_version_3_bake_exports_its_moving_paddle(tmp_path):
    old = motes.open_bake(V3)
    motes.export(old, "ply", tmp_path / "ply")
    for f in old:
        ply = plyfile.PlyData.read(str(tmp_path / "ply" / f"colliders_{f.index:06d}.ply"))
        x = np.stack([ply["vertex"][k] for k in "xyz"], axis=1)
        faces = np.stack(ply["face"]["vertex_indices"])
        which = np.asarray(ply["face"]["collider"])
        assert _on_paddle(x[faces[which == 0].ravel()], f.time) < 1e-9


def test_a_version_3_bake_cut_short_resumes_as_version_3_to_the_same_bits(tmp_path):
    cut = Path(shutil.copytree(V3, tmp_path / "cut"))
    for folder in sorted((cut / "frames").iterdir())[3:]:
        shutil.rmtree(folder)
    manifest = json.loads((cut / "manifest.json").read_text())
    manifest["frames"], manifest["status"] = manifest["frames"][:3], "running"
    (cut / "manifest.json").write_text(json.dumps(manifest))
    done = motes.resume(cut)
    assert done.complete and done.version == 3
    same_frames(V3, cut)


# -- the viewer: the page's poses are the bake's ------------------------------------


def test_the_viewer_s_pose_fixture_is_what_a_bake_stores_now():
    # web/tests/poses.test.ts checks the page's poseAt against this file
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import viewer_poses
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    committed = json.loads((ROOT / "web" / "tests" / "poses.json").read_text())
    assert committed == viewer_poses.fixture(), "run python scripts/viewer_poses.py"


# -- a system built in code: motes.bake(ps, ...) stores its colliders ---------------

SPHERE_C = np.array([0.0, 1.0, 0.0])
BOX_C = np.array([1.0, 0.5, 0.0])
BOX_HALF = [0.1, 0.2, 0.3]
BOX_Q = [0.8, 0.0, 0.6, 0.0]  # a turn of 2 acos(0.8) about y
BOX_U = np.array([0.0, 0.0, 1.0])
"""The box's velocity (m/s)."""
TRI_V = np.array([[-2.0, 0.0, -2.0], [2.0, 0.0, -2.0], [0.0, 0.0, 2.0]])


@pytest.fixture(scope="module")
def code_built(tmp_path_factory) -> motes.Bake:
    """A system built in Python with a sphere, a moving turned box and a
    one-triangle mesh, baked 0.5 s at 10 fps."""
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.array([[0.0, 2.0, 0.0], [1.0, 2.0, 0.0]]))
    ps.add_force(motes.Gravity())
    ps.add_collider(motes.Sphere(center=SPHERE_C.tolist(), radius=0.5))
    ps.add_collider(
        motes.Box(center=BOX_C.tolist(), half_extents=BOX_HALF, rotation=BOX_Q, velocity=BOX_U)
    )
    ps.add_collider(motes.TriangleMesh(vertices=TRI_V, triangles=[[0, 1, 2]]))
    out = tmp_path_factory.mktemp("code") / "b"
    motes.bake(ps, out, 0.5, 10, integrator="symplectic_euler", dt=1e-3)
    return motes.open_bake(out)  # read back (and checked) from the files


def test_a_bake_of_a_system_built_in_code_stores_the_colliders_it_was_given(code_built):
    assert not code_built.has_scene and code_built.version == 4
    stored = code_built.colliders
    assert [g.type for g in stored] == ["sphere", "box", "triangle_mesh"]
    assert stored[0].shape == {"center": [0.0, 1.0, 0.0], "radius": 0.5, "inside": False}
    assert stored[1].shape == {
        "center": BOX_C.tolist(),
        "half_extents": BOX_HALF,
        "rotation": BOX_Q,
    }
    assert stored[2].shape == {}
    assert np.array_equal(stored[2].vertices, TRI_V)
    assert np.array_equal(stored[2].triangles, [[0, 1, 2]])
    np.testing.assert_array_equal(stored[0].origin, SPHERE_C)
    np.testing.assert_array_equal(stored[1].origin, BOX_C)
    np.testing.assert_array_equal(stored[2].origin, [0.0, 0.0, 0.0])
    # the manifest passes the format's schema, and the mesh is in static/
    manifest = json.loads((code_built.path / "manifest.json").read_text())
    schema.check_manifest("manifest.json", manifest)
    assert (code_built.path / "static" / "collider.2.vertices.npy").is_file()


def test_a_bake_of_a_system_built_in_code_stores_where_its_box_moved(code_built):
    assert len(code_built) == 6
    for f in code_built:
        poses = f.collider_poses
        assert len(poses) == 3
        np.testing.assert_allclose(poses.positions[1], BOX_C + BOX_U * f.time, rtol=0, atol=1e-14)
        np.testing.assert_array_equal(poses.positions[0], SPHERE_C)
        for i in range(3):
            np.testing.assert_array_equal(poses.rotations[i], [1.0, 0.0, 0.0, 0.0])


def test_a_bake_of_a_system_built_in_code_exports_and_views_its_colliders(code_built, tmp_path):
    from motes.viewer.session import BakeSession

    motes.export(code_built, "ply", tmp_path / "ply")
    last = code_built[-1]
    ply = plyfile.PlyData.read(str(tmp_path / "ply" / f"colliders_{last.index:06d}.ply"))
    x = np.stack([ply["vertex"][k] for k in "xyz"], axis=1)
    faces = np.stack(ply["face"]["vertex_indices"])
    which = np.asarray(ply["face"]["collider"])
    assert sorted(set(which.tolist())) == [0, 1, 2]
    # the sphere's surface is at its radius from its centre (a polyhedron
    # inscribed in it: within 1%), the box's corners where the box has moved
    r = np.linalg.norm(x[faces[which == 0].ravel()] - SPHERE_C, axis=1)
    assert np.all(r <= 0.5 + 1e-12) and np.all(r > 0.495)
    w, qx, qy, qz = BOX_Q
    turn = np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)],
            [2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)],
            [2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )
    local = (x[faces[which == 1].ravel()] - (BOX_C + BOX_U * last.time)) @ turn
    np.testing.assert_allclose(np.abs(local), np.broadcast_to(BOX_HALF, local.shape), atol=1e-12)
    # the viewer draws them, the box moving by its stored poses (the page's keys)
    info = BakeSession(code_built).info["colliders"]
    assert [c["type"] for c in info] == ["sphere", "box", "triangle_mesh"]
    assert "keys" not in info[0] and "keys" not in info[2]
    keys = info[1]["keys"]
    assert [k["t"] for k in keys] == code_built.times.tolist()
    np.testing.assert_allclose(
        [k["center"] for k in keys], BOX_C + np.outer(code_built.times, BOX_U), atol=1e-14
    )
    assert info[2]["vertices"] == TRI_V.tolist()


def test_a_scene_s_bake_and_a_bake_of_the_system_it_builds_store_the_same_colliders(tmp_path):
    """Two routes to the stored colliders: a scene's models (``motes.bake(scene)``)
    and the objects its build gave the system (``motes.bake(scene.build(), ...)``)."""
    from test_viewer import SHAPE_COLLIDERS, SHAPES

    from motes.viewer.session import _colliders_of

    moving = SHAPE_COLLIDERS.replace(
        "radius = 0.5\n", "radius = 0.5\nvelocity = [0.5, 0.0, 0.0]\n", 1
    )
    assert moving != SHAPE_COLLIDERS
    scene = motes.Scene.from_toml(SHAPES + moving)
    by_scene = motes.bake(scene, tmp_path / "scene.bake")
    by_code = motes.bake(scene.build(), tmp_path / "code.bake", 1.0, 30, integrator="rk4", dt=1e-3)
    assert by_code.has_scene is False and len(by_code) == len(by_scene) == 31
    for a, b in zip(by_scene.colliders, by_code.colliders, strict=True):
        assert (a.index, a.name, a.type, a.shape) == (b.index, b.name, b.type, b.shape)
        assert np.array_equal(a.origin, b.origin)
        for x, y in ((a.vertices, b.vertices), (a.triangles, b.triangles)):
            assert (x is None and y is None) or np.array_equal(x, y)
    for k in range(len(by_scene)):
        assert by_scene.times[k] == by_code.times[k]
        assert np.array_equal(by_scene.collider_poses(k).rows(), by_code.collider_poses(k).rows())
    # the page draws the same shapes (the scene's sphere moves by its velocity,
    # the code's by the stored poses)
    drawn = _drawn(by_code)
    for a, b in zip(_colliders_of(scene), drawn, strict=True):
        a = {k: v for k, v in a.items() if k not in ("velocity", "keys")}
        b = {k: v for k, v in b.items() if k != "keys"}
        assert a == b
    assert "keys" in drawn[0] and all("keys" not in c for c in drawn[1:])


def _drawn(bake):
    """The colliders the viewer page is sent for ``bake``."""
    from motes.viewer.session import BakeSession

    return BakeSession(bake).info["colliders"]
