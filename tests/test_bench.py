"""motes bench: the scenes run, every implementation agrees, the output parses.

No test here asserts a time: these machines are shared and noisy; the
figures live in docs/performance.md.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

import motes
from motes.bench import cases, peer_motes, peer_numpy, scenes


def test_quick_bench_json_with_numpy():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "motes",
            "bench",
            "--quick",
            "--repeats",
            "1",
            "--json",
            "--peers",
            "numpy",
            "--scenes",
            "rain,cloth,chain_rk4",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["machine"]["triad bandwidth GB/s"] > 0
    rows = {(row["scene"], row["precision"]): row for row in out["rows"]}
    assert set(rows) == {
        ("rain", "f32"),
        ("rain", "f64"),
        ("cloth", "f32"),
        ("cloth", "f64"),
        ("chain_rk4", "f64"),
    }
    for row in rows.values():
        assert row["check"] == "same state", row
        assert set(row["results"]) == {"motes", "numpy"}
        assert row["ratio"] > 0


def test_bench_rejects_unknown_names():
    r = subprocess.run(
        [sys.executable, "-m", "motes", "bench", "--scenes", "snow"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "unknown scene or peer snow" in r.stderr
    assert "Traceback" not in r.stderr


def test_cloth_topology_has_the_documented_spring_count():
    assert len(scenes.cloth_topology(256)) == 390_658


def test_numpy_reference_springs_match_motes():
    case = scenes.cloth("float64", side=8, steps=1)
    a, p = case.arrays, case.params
    rng = np.random.default_rng(0)
    x = a["x"] + rng.normal(0, 1e-3, a["x"].shape)
    v = rng.normal(0, 0.1, x.shape)
    ps = motes.ParticleSystem()
    ps.add_particles(x, v, masses=1.0)
    ps.add_force(
        motes.Springs(a["pairs"], stiffness=p["ks"], damping=p["kd"], rest_lengths=a["rest"])
    )
    ref = peer_numpy.spring_forces(x, v, a["pairs"], a["rest"], p["ks"], p["kd"], case.n)
    np.testing.assert_allclose(ps.compute_forces(), ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("scene", ["rain", "cloth", "chain_rk4", "nbody"])
def test_every_scene_is_bitwise_identical_for_one_and_two_threads(scene):
    """Big enough to take the parallel paths, short enough for a test."""
    small = {
        "rain": lambda: scenes.rain("float64", n=60_000, steps=30),
        "cloth": lambda: scenes.cloth("float32", side=128, steps=20),
        "chain_rk4": lambda: scenes.chain(64, 200),
        "nbody": lambda: scenes.nbody("float64", n=3000, steps=2),
    }[scene]
    before = motes.get_num_threads()
    try:
        out = []
        for threads in (1, 2):
            motes.set_num_threads(threads)
            runner = peer_motes.Runner(small())
            runner.run()
            out.append(runner.ps.positions.tobytes() + runner.ps.velocities.tobytes())
        assert out[0] == out[1]
    finally:
        motes.set_num_threads(before)


def test_quick_cases_are_small():
    for scene in ("rain", "cloth", "chain_rk4", "nbody"):
        for case in cases(scene, quick=True):
            assert case.n * case.steps <= 2_000_000


def test_the_shapes_bench_runs_both_detections_and_finds_none_inside():
    r = subprocess.run(
        [sys.executable, "-m", "motes", "bench", "--quick", "--json", "--repeats", "2"]
        + ["--peers", "motes", "--scenes", "shapes"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    rows = json.loads(r.stdout)["rows"]
    assert {row["precision"] for row in rows} == {"f32", "f64"}
    for row in rows:
        assert set(row["results"]) == {"motes", "motes discrete"}
        assert row["check"].startswith("none inside"), row["check"]
        runs = row["results"]["motes"]["runs"], row["results"]["motes discrete"]["runs"]
        costs = [d / c for c, d in zip(*runs, strict=True)]
        key = "continuous / discrete (time, median of rounds)"
        assert row["extra"][key] == pytest.approx(float(np.median(costs)))


def test_the_shapes_check_counts_what_lies_inside_a_shape():
    from motes.bench import shapes

    case = shapes.shapes("float64", n=10, steps=1)
    sphere = next(c for c in case.params["colliders"] if c["type"] == "sphere")
    box = next(c for c in case.params["colliders"] if c["type"] == "box")
    centre = np.array([sphere["center"], box["center"]])
    assert shapes.inside(case, centre) == 2
    # just outside the sphere, along x; and far above everything
    edge = np.array(sphere["center"]) + [sphere["radius"] + 1e-3, 0, 0]
    assert shapes.inside(case, np.array([edge, [0.0, 10.0, 0.0]])) == 0
    # a box corner's inside, by the box's own axes (the quaternion's matrix columns)
    w, a, b, c = np.asarray(box["rotation"])
    axis0 = np.array([1 - 2 * (b * b + c * c), 2 * (a * b + w * c), 2 * (a * c - w * b)])
    inner = np.array(box["center"]) + 0.9 * box["half_extents"][0] * axis0
    outer = np.array(box["center"]) + 1.1 * box["half_extents"][0] * axis0
    assert shapes.inside(case, np.array([inner])) == 1
    assert shapes.inside(case, np.array([outer])) == 0


def test_the_shapes_scene_is_bitwise_identical_for_one_and_two_threads():
    from motes.bench import shapes

    before = motes.get_num_threads()
    try:
        out = []
        for threads in (1, 2):
            motes.set_num_threads(threads)
            runner = shapes.MotesShapes(shapes.shapes("float64", n=40_000, steps=10))
            runner.run()
            out.append(runner.ps.positions.tobytes() + runner.ps.velocities.tobytes())
        assert out[0] == out[1]
    finally:
        motes.set_num_threads(before)
