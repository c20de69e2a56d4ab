"""The triangle mesh collider from Python and scenes: particles thrown at
random closed meshes never end a step inside (an independent half-space
test), a flat mesh reflects as the equivalent Plane and Box do, the same
mesh read from OBJ, PLY and STL collides bitwise alike, 1 and 2 threads
agree bitwise, and bad input is named by its place."""

from __future__ import annotations

import importlib.util
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
import trimesh.creation

import motes

ROOT = Path(__file__).resolve().parent.parent
G = 9.81


def bowl_script():
    spec = importlib.util.spec_from_file_location("bowl_mesh", ROOT / "scripts" / "bowl_mesh.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ---------------------------------------------------------------------------
# meshes of our own, with what they are independently of the engine


def convex_sphere(rng, center, radius, bands, sectors):
    """A UV sphere (outward) with its vertices jittered along their rays (a
    convex polyhedron still), float32-exact."""
    v = [(0.0, 1.0, 0.0)]
    for i in range(1, bands):
        th = math.pi * i / bands
        for j in range(sectors):
            ph = 2 * math.pi * j / sectors
            v.append((math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph)))
    v.append((0.0, -1.0, 0.0))
    v = np.asarray(v) * radius + np.asarray(center)
    v = v.astype(np.float32).astype(np.float64)

    def ring(i, j):
        return 1 + (i - 1) * sectors + j % sectors

    last = len(v) - 1
    t = []
    for j in range(sectors):
        t.append((0, ring(1, j + 1), ring(1, j)))
        t.append((last, ring(bands - 1, j), ring(bands - 1, j + 1)))
    for i in range(1, bands - 1):
        for j in range(sectors):
            t.append((ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)))
            t.append((ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)))
    return v, np.asarray(t, dtype=np.int64)


def box_mesh(center, half, rotation=None):
    """A box's 12 outward triangles (the rotation a 3×3 matrix)."""
    v = np.array(
        [[(i & 1) * 2 - 1, ((i >> 1) & 1) * 2 - 1, ((i >> 2) & 1) * 2 - 1] for i in range(8)]
    )
    v = v * np.asarray(half, dtype=np.float64)
    if rotation is not None:
        v = v @ np.asarray(rotation).T
    v = v + np.asarray(center)
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    t = []
    for q in quads:
        t += [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
    return v, np.asarray(t, dtype=np.int64)


def depth_inside(x, vertices, triangles):
    """How deep (m, > 0) each point is inside the convex polyhedron, from its
    face planes alone (≤ 0: outside or on it)."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    plane = np.einsum("ij,kj->ik", x, n) - np.einsum("kj,kj->k", a, n)
    return -plane.max(axis=1)


def random_rotation(rng):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def system(x, v, radius=None, dtype="float64"):
    ps = motes.ParticleSystem(dim=3, dtype=dtype)
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    if radius is not None:
        ps.add_attribute("radius", radius)
    ps.add_particles(x, np.asarray(v, dtype=np.float64).reshape(-1, 3), masses=np.ones(len(x)))
    return ps


def thrown_at(rng, n, center, reach):
    """``n`` particles on a shell around ``center``, thrown at it (m/s)."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    x = np.asarray(center) + d * reach * rng.uniform(1.05, 1.6, size=(n, 1))
    aim = np.asarray(center) + rng.normal(scale=0.3 * reach, size=(n, 3))
    v = (aim - x) * rng.uniform(2.0, 40.0, size=(n, 1))
    return x, v


# ---------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_particles_thrown_at_random_closed_meshes_never_end_a_step_inside(seed):
    rng = np.random.default_rng(seed)
    center = rng.uniform(-1, 1, size=3)
    if seed % 2:
        v, t = box_mesh(center, rng.uniform(0.2, 0.6, size=3), random_rotation(rng))
        reach = 1.2
    else:
        r = rng.uniform(0.3, 0.8)
        v, t = convex_sphere(rng, center, r, int(rng.integers(4, 12)), int(rng.integers(5, 16)))
        reach = r
    # continuous, the default; and discrete, which projects out what it finds inside
    detection = "discrete" if seed in (2, 5) else "continuous"
    mesh = motes.TriangleMesh(
        v, t, restitution=float(rng.uniform(0, 1)), friction=0.2, detection=detection
    )
    x, vel = thrown_at(rng, 400, center, reach)
    radius = None if seed < 3 else 0.02
    ps = system(x, vel, radius)
    ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
    ps.add_collider(mesh)
    scale = np.abs(v).max()
    for _ in range(150):
        ps.step(2e-3)
        depth = depth_inside(ps.positions, v, t)
        assert depth.max() <= 1e-12 * scale, (seed, depth.max())
        if radius is not None:
            # the grown surface: the centres keep their radius from every triangle
            assert distance_to_triangles(ps.positions, v, t).min() >= radius - 1e-9, seed


def distance_to_triangles(x, vertices, triangles):
    """The distance (m) of each point to the nearest triangle, by brute
    force: the face plane where the point projects into the triangle, else
    the nearest of the three edges as segments."""
    a, b, c = (vertices[triangles[:, k]][None] for k in range(3))
    p = x[:, None, :]
    n = np.cross(b - a, c - a)
    n = n / np.linalg.norm(n, axis=2, keepdims=True)
    h = np.einsum("ijk,ijk->ij", p - a, np.broadcast_to(n, (len(x), *n.shape[1:])))
    q = p - h[..., None] * n
    inside = np.ones(h.shape, dtype=bool)
    for u, w in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ijk,ijk->ij", np.cross(w - u, q - u), np.broadcast_to(n, q.shape)) >= 0
    best = np.where(inside, np.abs(h), np.inf)
    for u, w in ((a, b), (b, c), (c, a)):
        e = w - u
        s = np.clip(
            np.einsum("ijk,ijk->ij", p - u, np.broadcast_to(e, q.shape)) / (e * e).sum(2), 0, 1
        )
        best = np.minimum(best, np.linalg.norm(p - (u + s[..., None] * e), axis=2))
    return best.min(axis=1)


def test_grains_thrown_at_trimesh_primitives_keep_their_radius_from_them():
    # meshes from another generator (trimesh's), in its own triangle order
    rng = np.random.default_rng(9)
    for m in (
        trimesh.creation.icosphere(subdivisions=2, radius=0.5),
        trimesh.creation.box((0.8, 0.5, 0.6)),
    ):
        v = np.asarray(m.vertices, dtype=np.float64)
        t = np.asarray(m.faces, dtype=np.int64)
        x, vel = thrown_at(rng, 300, (0, 0, 0), 0.6)
        ps = system(x, vel, radius=0.03)
        ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
        ps.add_collider(motes.TriangleMesh(v, t, restitution=0.5))
        for _ in range(60):
            ps.step(2e-3)
            p = ps.positions
            assert depth_inside(p, v, t).max() < 0
            assert distance_to_triangles(p, v, t).min() >= 0.03 - 1e-9


def test_a_flat_mesh_reflects_as_the_plane_and_the_box_do():
    rng = np.random.default_rng(4)
    n = 200
    x = np.column_stack(
        [rng.uniform(-0.8, 0.8, n), rng.uniform(0.05, 1.0, n), rng.uniform(-0.8, 0.8, n)]
    )
    vel = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-8, -1, n), rng.uniform(-1, 1, n)])
    params = {"restitution": 0.6, "friction": 0.3, "detection": "continuous"}
    # the open square [-2, 2]² at y = 0 (a sheet), and the box below it as a closed mesh
    sheet = (
        np.array([[-2.0, 0.0, -2.0], [2.0, 0.0, -2.0], [2.0, 0.0, 2.0], [-2.0, 0.0, 2.0]]),
        np.array([[0, 2, 1], [0, 3, 2]]),
    )
    bv, bt = box_mesh((0.0, -1.0, 0.0), (2.0, 1.0, 2.0))
    colliders = {
        "plane": motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), **params),
        "box": motes.Box(center=(0, -1, 0), half_extents=(2, 1, 2), **params),
        "sheet": motes.TriangleMesh(*sheet, **params),
        "box mesh": motes.TriangleMesh(bv, bt, **params),
    }
    out = {}
    for name, c in colliders.items():
        ps = system(x, vel)
        ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
        ps.add_collider(c)
        ps.step(1e-3, steps=300)
        out[name] = (ps.positions, ps.velocities)
    for name in ("sheet", "box mesh"):
        for ref in ("plane", "box"):
            np.testing.assert_allclose(
                out[name][0], out[ref][0], atol=1e-9, err_msg=f"{name}/{ref}"
            )
            np.testing.assert_allclose(
                out[name][1], out[ref][1], atol=1e-7, err_msg=f"{name}/{ref}"
            )
    # and they did bounce: some are up again, none below the surface
    assert (out["sheet"][1][:, 1] > 0).any()
    assert out["sheet"][0][:, 1].min() >= 0.0


def test_one_reflection_is_the_closed_form():
    # a drop onto the sheet at 45°: v' = (vx, -k_r vy) at the moment of impact
    sheet = (
        np.array([[-1.0, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]),
        np.array([[0, 2, 1], [0, 3, 2]]),
    )
    ps = system([[0.0, 0.1, 0.0]], [[1.0, -1.0, 0.0]])
    ps.add_collider(motes.TriangleMesh(*sheet, restitution=0.5))
    ps.step(0.15)
    # meets y = 0 at t = 0.1, then 0.05 s at (1, 0.5)
    np.testing.assert_allclose(ps.velocities[0], [1.0, 0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(ps.positions[0], [0.15, 0.025, 0.0], atol=1e-12)


def write_all(v, t, folder: Path) -> dict[str, Path]:
    """The mesh as OBJ (our own writer, exact), PLY and STL (trimesh's)."""
    files = {"obj": folder / "m.obj", "ply": folder / "m.ply", "stl": folder / "m.stl"}
    files["obj"].write_text(bowl_script().obj_text(v, t, "test mesh"))
    m = trimesh.Trimesh(vertices=v, faces=t, process=False)
    m.export(files["ply"])
    m.export(files["stl"])
    return files


def test_the_same_mesh_from_obj_ply_and_stl_collides_bitwise_alike(tmp_path):
    rng = np.random.default_rng(2)
    v, t = convex_sphere(rng, (0.1, 0.2, -0.1), 0.5, 7, 11)
    files = write_all(v, t, tmp_path)
    x, vel = thrown_at(rng, 300, (0.1, 0.2, -0.1), 0.5)
    runs = {}
    for fmt, f in [("arrays", None), *files.items()]:
        mesh = motes.TriangleMesh(v, t) if f is None else motes.TriangleMesh.from_file(f)
        ps = system(x, vel, radius=0.01)
        ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
        ps.add_collider(mesh)
        ps.step(2e-3, steps=100)
        runs[fmt] = np.concatenate([ps.positions, ps.velocities])
    for fmt in files:
        assert np.array_equal(runs[fmt], runs["arrays"]), fmt
    # the STL file repeats each corner per triangle: welded to the same mesh
    assert len(trimesh.load_mesh(files["stl"], process=False).vertices) == 3 * len(t)


def test_one_and_two_threads_collide_bitwise_alike():
    rng = np.random.default_rng(6)
    v, t = bowl_script().bowl()
    n = 20_000
    x = np.column_stack(
        [rng.uniform(-0.3, 0.3, n), rng.uniform(0.7, 1.2, n), rng.uniform(-0.3, 0.3, n)]
    )
    vel = rng.normal(scale=0.5, size=(n, 3))
    out = []
    before = motes.get_num_threads()
    try:
        for threads in (1, 2):
            motes.set_num_threads(threads)
            for dtype in ("float64", "float32"):
                ps = system(x, vel, radius=0.01, dtype=dtype)
                ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
                ps.add_collider(motes.TriangleMesh(v, t, restitution=0.3, friction=0.3))
                ps.step(2e-3, steps=120)
                out.append((threads, dtype, ps.positions.copy(), ps.velocities.copy()))
    finally:
        motes.set_num_threads(before)
    for a, b in [(0, 2), (1, 3)]:
        assert out[a][1] == out[b][1]
        assert np.array_equal(out[a][2], out[b][2]) and np.array_equal(out[a][3], out[b][3])
    # the grains are in the bowl: inside the sphere of the bowl, above its bottom
    for _, dtype, p, _ in out[:2]:
        tol = 1e-9 if dtype == "float64" else 1e-5
        held = np.linalg.norm(p - [0.0, 0.6, 0.0], axis=1) <= 0.5 - 0.01 + tol
        assert held.mean() > 0.5, dtype
        assert p[:, 1].min() >= 0.1 + 0.01 - tol, dtype


def test_an_open_sheet_keeps_grains_on_their_side_of_it():
    # grains below and above a sheet, thrown at it: each stays on its side
    rng = np.random.default_rng(8)
    v = np.array([[-1.0, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1], [0, 0.2, 0]])
    t = np.array([[0, 4, 1], [1, 4, 2], [2, 4, 3], [3, 4, 0]])  # a low tent, open
    n = 500
    x = np.column_stack(
        [rng.uniform(-0.9, 0.9, n), rng.choice([-0.5, 0.8], n), rng.uniform(-0.9, 0.9, n)]
    )
    vel = np.column_stack(
        [rng.normal(size=n), -np.sign(x[:, 1]) * rng.uniform(1, 30, n), rng.normal(size=n)]
    )
    ps = system(x, vel)
    ps.add_collider(motes.TriangleMesh(v, t, restitution=0.9))
    above = x[:, 1] > 0
    for _ in range(100):
        ps.step(1e-3)
        p = ps.positions
        over = (np.abs(p[:, 0]) < 1) & (np.abs(p[:, 2]) < 1)
        # the tent's height over each point: a pyramid of height 0.2
        h = 0.2 * (1 - np.maximum(np.abs(p[:, 0]), np.abs(p[:, 2])))
        side = p[:, 1] - h
        assert (side[over & above] >= 0).all()
        assert (side[over & ~above] <= 0).all()


def test_from_file_and_the_class_refuse_bad_input(tmp_path):
    v, t = box_mesh((0, 0, 0), (1, 1, 1))
    cases = [
        (lambda: motes.TriangleMesh(v[:, :2], t), r"\(n, 3\)"),
        (lambda: motes.TriangleMesh(v, t[:, :2]), r"\(m, 3\)"),
        (lambda: motes.TriangleMesh(v, t + 1), r"triangles\[2\] must index"),
        (lambda: motes.TriangleMesh(v, -t), r"triangles\[0\] must index"),
        (lambda: motes.TriangleMesh(v, t.astype(float)), "integers"),
        (lambda: motes.TriangleMesh(np.where(v > 0, np.nan, v), t), r"vertices\["),
        (lambda: motes.TriangleMesh(v, np.zeros((0, 3), dtype=int)), "at least one triangle"),
        (lambda: motes.TriangleMesh(v, [[0, 1, 1]]), "degenerate"),
        (
            lambda: motes.TriangleMesh(v, t[:, ::-1][:11].tolist() + [t[11].tolist()]),
            "consistently oriented",
        ),
        (lambda: motes.TriangleMesh(v, t, restitution=2.0), "restitution"),
        (
            lambda: motes.TriangleMesh.from_file(tmp_path / "missing.obj"),
            "missing.obj: no such mesh file",
        ),
        (lambda: motes.TriangleMesh.from_file(tmp_path), "a mesh file must be"),
        (lambda: motes.TriangleMesh.from_file(tmp_path / "m.off"), "a mesh file must be"),
    ]
    (tmp_path / "empty.obj").write_text("# nothing\n")
    cases.append((lambda: motes.TriangleMesh.from_file(tmp_path / "empty.obj"), "empty.obj"))
    (tmp_path / "junk.stl").write_bytes(b"\x00\x01garbage" * 3)
    cases.append((lambda: motes.TriangleMesh.from_file(tmp_path / "junk.stl"), "junk.stl"))
    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    cases.append(
        (lambda: motes.TriangleMesh.from_file(tmp_path / "flat.obj"), "flat.obj: .*degenerate")
    )
    for make, text in cases:
        with pytest.raises(motes.InputError, match=text):
            make()
    # a 2-D system cannot take it
    ps = motes.ParticleSystem(dim=2)
    with pytest.raises(motes.InputError, match="TriangleMesh"):
        ps.add_collider(motes.TriangleMesh(v, t))


SCENE = """
[simulation]
dim = 3
duration = 0.05

[[particles]]
name = "p"
shape = "points"
positions = [[0.0, 2.0, 0.0]]

[[colliders]]
type = "triangle_mesh"
{collider}
"""

TRI = "vertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]\n"


@pytest.mark.parametrize(
    "collider, path, text",
    [
        ('path = "missing.obj"', "colliders[0].path", "missing.obj: no such mesh file"),
        ('path = "../outside.obj"', "colliders[0].path", "outside the scene's folder"),
        ('path = "/etc/hostname.obj"', "colliders[0].path", "outside the scene's folder"),
        ('path = "link.obj"', "colliders[0].path", "outside the scene's folder"),
        ('path = "junk.ply"', "colliders[0].path", "junk.ply: not a readable PLY"),
        ('path = "flat.obj"', "colliders[0].path", "flat.obj: .*degenerate"),
        ('path = "sub"', "colliders[0].path", "a mesh file must be"),
        (TRI + "triangles = [[0, 1, 3]]", "colliders[0].triangles[0][2]", "out of range"),
        (TRI + "triangles = [[0, 1, 1]]", "colliders[0].triangles", "degenerate"),
        (TRI + "triangles = [[0, 1]]", "colliders[0].triangles[0]", "at least 3"),
        (TRI + "triangles = [[0, 1, -2]]", "colliders[0].triangles[0][2]", ">= 0"),
        (
            "vertices = [[0.0, 0.0], [1.0, 0.0, 0.0]]\ntriangles = [[0, 1, 2]]",
            "colliders[0].vertices[0]",
            "at least 3",
        ),
        (
            "vertices = [[0.0, 0.0, nan]]\ntriangles = [[0, 0, 0]]",
            "colliders[0].vertices[0][2]",
            "finite",
        ),
        (TRI, "colliders[0]", "needs `path`"),
        ('path = "ok.obj"\n' + TRI + "triangles = [[0, 1, 2]]", "colliders[0].path", "not both"),
        (TRI + "triangles = [[0, 1, 2]]\nfriction = -1.0", "colliders[0].friction", ">= 0"),
    ],
)
def test_bad_meshes_in_scenes_are_named_by_key_path(tmp_path, collider, path, text):
    (tmp_path / "junk.ply").write_bytes(b"ply\nformat nonsense\n")
    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    (tmp_path / "ok.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "sub").mkdir()
    outside = tmp_path.parent / f"{tmp_path.name}-outside.obj"
    outside.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    os.symlink(outside, tmp_path / "link.obj")
    f = tmp_path / "bad.toml"
    f.write_text(SCENE.format(collider=collider))
    with pytest.raises(motes.SceneError) as e:
        motes.Scene.load(f)
    assert [p.path for p in e.value.problems] == [path], e.value
    assert e.value.problems[0].line >= 11
    assert any(re.search(text, p.message) for p in e.value.problems), e.value
    # the command line: exit 2, the file and line, no traceback
    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(f)], capture_output=True, text=True
    )
    assert r.returncode == 2, r
    assert f"{f}:{e.value.problems[0].line}:" in r.stderr and path in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and "panicked" not in r.stderr


def test_a_scene_given_as_text_reads_mesh_files_only_with_a_folder(tmp_path):
    (tmp_path / "ok.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    text = SCENE.format(collider='path = "ok.obj"')
    with pytest.raises(motes.SceneError, match="no folder"):
        motes.Scene.from_toml(text)
    scene = motes.Scene.from_toml(text, folder=tmp_path)
    scene.build().step(1e-3, steps=3)


def test_the_bowl_scene_runs_and_its_bake_resumes(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "motes", "run", str(ROOT / "scenes" / "bowl.toml")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    # the committed mesh is the script's
    v, t = bowl_script().bowl()
    m = trimesh.load_mesh(ROOT / "scenes" / "bowl.obj", process=False)
    assert np.array_equal(m.vertices, v) and np.array_equal(m.faces, t)
    # grains end in the bowl, none through its wall
    scene = motes.Scene.load(ROOT / "scenes" / "bowl.toml")
    bake = motes.bake(scene, tmp_path / "out")
    p = bake[-1].positions
    assert len(p) > 1000
    d = np.linalg.norm(p - [0.0, 0.6, 0.0], axis=1)
    below_rim = p[:, 1] < 0.6
    assert (d[below_rim] <= 0.5 - 0.01 + 1e-9).all()


@pytest.mark.parametrize("detection", ["continuous", "discrete"])
def test_a_closed_mesh_turned_inside_out_keeps_its_particles_in(detection):
    import trimesh

    box = trimesh.creation.box(extents=[2.0, 1.0, 1.5])
    # the triangles' corners in the other order: the normals point in
    inward = np.asarray(box.faces)[:, ::-1]
    rng = np.random.default_rng(5)
    x = rng.uniform(-0.4, 0.4, (300, 3))
    v = rng.normal(0.0, 30.0, (300, 3))  # metres a step at dt = 0.01
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(x, v, masses=np.ones(len(x)))
    ps.add_force(motes.Gravity(g=(0.0, -9.81, 0.0)))
    ps.add_collider(
        motes.TriangleMesh(
            vertices=np.asarray(box.vertices),
            triangles=inward,
            restitution=0.9,
            detection=detection,
        )
    )
    half = np.array([1.0, 0.5, 0.75]) + 1e-9
    for _ in range(100):
        ps.step(1e-2)
        assert np.all(np.abs(ps.positions) <= half), "a particle left the container"
