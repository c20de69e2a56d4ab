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
