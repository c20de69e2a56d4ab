"""The scripts in examples/ run as a user runs them, and print what is true:
each result is checked here against a closed form or read back from disk
without motes."""

from __future__ import annotations

import ast
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def run(name: str, *args: str) -> str:
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    return r.stdout


def test_every_example_is_tested():
    tested = {"numpy_system.py", "bake_scene.py", "python_force.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_numpy_system_follows_the_parabolas():
    out = run("numpy_system.py")
    t = float(re.search(r"t = ([0-9.e+-]+) s", out).group(1))
    g = np.array([0.0, -9.81, 0.0])
    balls = re.findall(r"x0 = (\[.*?\]) m, v0 = (\[.*?\]) m/s -> x = (\[.*?\]) m", out)
    assert len(balls) == 5
    for x0, v0, x in balls:
        x0, v0, x = (np.array(ast.literal_eval(a)) for a in (x0, v0, x))
        np.testing.assert_allclose(x, x0 + v0 * t + 0.5 * g * t * t, rtol=0, atol=1e-12)


def test_bake_scene_writes_a_bake_that_numpy_reads(tmp_path):
    scene = ROOT / "scenes" / "chain.toml"
    out = tmp_path / "chain.bake"
    text = run("bake_scene.py", str(scene), str(out))
    manifest = json.loads((out / "manifest.json").read_text())
    frames = sorted((out / "frames").iterdir())
    assert manifest["status"] == "complete" and len(frames) == manifest["frames_planned"]
    assert f"baked {len(frames)} frames" in text
    first = np.load(frames[0] / "positions.npy")
    last = np.load(frames[-1] / "positions.npy")
    # the chain starts on the line from start to end given in the scene
    np.testing.assert_allclose(first[:, 0], np.linspace(0.0, 1.0, 21), atol=1e-15)
    assert np.all(first[:, 1] == 2.0)
    # the pinned end stays put; the free end has swung down on links that held
    assert np.array_equal(last[0], first[0])
    assert last[-1, 1] < 1.5
    links = np.linalg.norm(np.diff(last, axis=0), axis=1)
    assert np.all(links > 0.04) and links.sum() < 2.0
    last_time = json.loads((frames[-1] / "frame.json").read_text())["time"]
    assert f"the last at t = {last_time:.3f} s" in text


def test_python_force_oscillates_as_the_closed_form():
    out = run("python_force.py")
    values = dict(re.findall(r"(\w+) = ([0-9.e+-]+)", out))
    k, m, a, t, x = (float(values[key]) for key in ("k", "m", "amplitude", "t", "x"))
    assert math.isclose(x, a * math.cos(math.sqrt(k / m) * t), rel_tol=0, abs_tol=1e-5)
    e0, e1 = map(float, re.search(r"energy ([0-9.]+) J -> ([0-9.]+) J", out).groups())
    assert math.isclose(e0, 0.5 * k * a * a) and abs(e1 - e0) < 1e-6 * e0
