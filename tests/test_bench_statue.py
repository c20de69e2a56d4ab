"""The statue scene of motes bench: its mesh, its inside test and its
variants (motes' two detections; Warp and Taichi, skipped when absent).

No test here asserts a time; the figures live in docs/performance.md.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from motes.bench import statue


def winding_number(v: np.ndarray, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The generalised winding number of points ``x`` (Van Oosterom and
    Strackee's solid angle, summed over the triangles): 1 inside a closed
    outward mesh, 0 outside."""
    p = v[t]
    w = np.zeros(len(x))
    for s in range(0, len(t), 256):
        a, b, c = (p[None, s : s + 256, j] - x[:, None] for j in range(3))
        la, lb, lc = (np.linalg.norm(q, axis=2) for q in (a, b, c))
        det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
        dot = np.einsum("ijk,ijk->ij", a, b) * lc
        dot += np.einsum("ijk,ijk->ij", b, c) * la + np.einsum("ijk,ijk->ij", c, a) * lb
        w += 2 * np.arctan2(det, la * lb * lc + dot).sum(axis=1)
    return w / (4 * np.pi)


@pytest.mark.parametrize("size", ["1e3", "1e4"])
def test_the_statue_is_closed_and_its_inside_test_agrees_with_winding_numbers(size):
    import trimesh

    k = statue.SIZES[size]
    v, t = statue.statue_mesh(k)
    assert len(t) == 12 * k * k + 12
    mesh = trimesh.Trimesh(v, t, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    rng = np.random.default_rng(3)
    x = np.c_[
        rng.uniform(-0.9, 0.9, 4000), rng.uniform(0.02, 2.3, 4000), rng.uniform(-0.9, 0.9, 4000)
    ]
    inside = statue.depth(x, k) > 0
    assert 500 < inside.sum() < 3500
    assert np.array_equal(inside, winding_number(v, t, x) > 0.5)


def test_the_depth_is_the_distance_behind_the_surface_on_the_plinth_and_the_ground():
    k = statue.SIZES["1e3"]
    x = np.array([[0.3, 0.69, 0.1], [0.0, -0.002, 2.0], [0.3, 0.71, 0.1]])
    assert np.allclose(statue.depth(x, k), [0.01, 0.002, -0.01])


def test_the_scene_starts_outside_and_the_same_every_time():
    a = statue.statue("float64", n=5000, steps=1, k=statue.SIZES["1e3"])
    b = statue.statue("float64", n=5000, steps=1, k=statue.SIZES["1e3"])
    assert np.array_equal(a.arrays["x"], b.arrays["x"])
    assert np.array_equal(a.arrays["vertices"], b.arrays["vertices"])
    assert (statue.depth(a.arrays["x"], a.params["k"]) < 0).all()


def test_continuous_detection_leaves_none_inside_and_is_the_same_on_one_and_two_threads():
    import motes

    case = statue.statue("float64", n=30_000, steps=30, k=statue.SIZES["1e4"])
    ends, states = [], []
    before = motes.get_num_threads()
    try:
        for threads in (1, 2):
            motes.set_num_threads(threads)
            runner = statue.MotesStatue(case)
            runner.run()
            ends.append(runner.positions())
            states.append(runner.ps.positions.tobytes() + runner.ps.velocities.tobytes())
    finally:
        motes.set_num_threads(before)
    assert states[0] == states[1]
    assert statue.inside(case, ends[0]) == 0
    # the rain reached the statue: some particles moved off their free fall
    free = case.arrays["x"] + case.steps * case.dt * case.arrays["v"]
    assert (np.linalg.norm(ends[0] - free, axis=1) > 1e-3).sum() > 100


def test_every_variant_ends_where_motes_discrete_does():
    """The bench's check on the quick case: Warp's and Taichi's variants
    (when installed) against motes' discrete one, and none inside for
    motes' continuous one."""
    peers = ["motes"] + [p for p in ("warp", "taichi") if _installed(p)]
    r = subprocess.run(
        [sys.executable, "-m", "motes", "bench", "--quick", "--repeats", "1", "--json"]
        + ["--scenes", "statue", "--peers", ",".join(peers)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    rows = json.loads(r.stdout)["rows"]
    assert {row["precision"] for row in rows} == {"f32", "f64"}
    want = {"motes", "motes discrete"}
    if "warp" in peers:
        want |= {"warp", "warp one-kernel"}
    if "taichi" in peers:
        want |= {"taichi grid", "taichi grid-fast"}
    for row in rows:
        assert set(row["results"]) == want, row["notes"]
        assert row["check"].startswith("none inside"), row["check"]


def _installed(name: str) -> bool:
    try:
        __import__(name)
    except ImportError:
        return False
    return True
