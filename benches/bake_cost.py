"""The cost of baking: 100k particles at 60 frames/s, against no output.

    .venv/bin/python benches/bake_cost.py [--repeats 5] [--dir /tmp]

Runs the same scene (rain-like: gravity, drag, a ground plane; symplectic
Euler, dt = 1 ms, 2 s, 60 frames/s, float64) with and without a bake,
interleaved, and prints the medians. The bake writes positions and
velocities (4.8 MB per frame) with sha256 checksums on a thread of its own.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import motes

SCENE = """
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
duration = 2.0
fps = 60
seed = 1

[[particles]]
name = "rain"
shape = "box"
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]
count = 100000
velocity_spread = 0.1

[[forces]]
type = "gravity"

[[forces]]
type = "drag"
k = 0.1

[[colliders]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
restitution = 0.5
"""


def no_output(scene: motes.Scene) -> float:
    sim = scene.simulation
    start = time.perf_counter()
    ps = scene.build()
    for k in range(1, sim.frames):
        ps.advance(k / sim.fps - ps.time, sim.integrator, dt=sim.dt)
        _ = (ps.positions, ps.velocities)  # the copies a frame needs, to be fair
    return time.perf_counter() - start


def baked(scene: motes.Scene, folder: Path) -> float:
    out = folder / "cost.bake"
    start = time.perf_counter()
    motes.bake(scene, out, force=True)
    wall = time.perf_counter() - start
    shutil.rmtree(out)
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--dir", default=None, help="where to write the bake (a temporary folder)")
    args = parser.parse_args()
    scene = motes.Scene.from_toml(SCENE)
    frames = scene.simulation.frames
    with tempfile.TemporaryDirectory(dir=args.dir) as d:
        folder = Path(d)
        no_output(scene)  # warm-up
        plain, bake = [], []
        for _ in range(args.repeats):
            plain.append(no_output(scene))
            bake.append(baked(scene, folder))
    a, b = statistics.median(plain), statistics.median(bake)
    print(f"{scene.n_particles} particles, {frames} frames, threads {motes.get_num_threads()}")
    print(f"no output : {a:.3f} s  ({frames / a:.0f} frames/s)")
    print(f"baked     : {b:.3f} s  ({frames / b:.0f} frames/s)")
    print(f"cost of baking: {100 * (b / a - 1):+.0f}% ({(b - a) / frames * 1e3:.2f} ms per frame)")
    print(f"runs: no output {[round(x, 3) for x in plain]}, baked {[round(x, 3) for x in bake]}")


if __name__ == "__main__":
    main()
