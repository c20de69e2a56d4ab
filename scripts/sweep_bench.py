"""Benchmarks of motes sweep (docs/performance.md, "Sweeps"): run on a quiet machine.

1. overhead per run: a sweep of N small runs on a LocalCluster of one
   worker (started before the clock) against the same runs in a plain loop
   in this process (each scene loaded with its keys set, built, run frame
   by frame, its metrics taken): (sweep - loop) / N;
2. scaling: runs of about a second each on 1 and on 2 workers;
3. memory: the client's resident set while a sweep of 1,000 small runs
   goes, sampled every 100 runs.

Each figure is the median of --repeats tries; every try is printed as a
JSON line, the summary last.

    python scripts/sweep_bench.py --repeats 3 > results/vm/sweep/run.jsonl
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import motes
from motes.runner import Runner
from motes.sweeps.task import builtin_metrics

SMALL = """
title = "small spray"
[simulation]
dim = 3
integrator = "symplectic_euler"
dt = 2e-3
duration = 0.2
fps = 20
seed = 7
[[particles]]
name = "spray"
shape = "sphere"
center = [0.0, 0.08, 0.0]
radius = 0.03
count = 50
mass = 0.01
velocity = [1.0, -1.0, 0.0]
velocity_spread = 0.3
[[forces]]
type = "gravity"
g = [0.0, -9.81, 0.0]
[[forces]]
type = "drag"
k = 0.002
[[colliders]]
name = "ground"
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
restitution = 0.6
friction = 0.3
"""


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def plain_loop(scene_file: Path, values: list[float]) -> float:
    start = time.perf_counter()
    for r in values:
        scene = motes.Scene.load(scene_file, overrides={"colliders[0].restitution": r})
        ps = scene.build()
        sim = scene.simulation
        runner = Runner.for_simulation(ps, sim)
        for k in range(1, sim.frames):
            runner.to_frame(k)
        runner.advance_to(sim.duration)
        builtin_metrics(ps)
    return time.perf_counter() - start


def cluster(workers: int):  # type: ignore[no-untyped-def]
    from distributed import Client, LocalCluster

    c = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    )
    return c, Client(c)


def emit(record: dict) -> None:  # type: ignore[type-arg]
    print(json.dumps(record), flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--runs", type=int, default=200, help="small runs of the overhead test")
    ap.add_argument("--memory-runs", type=int, default=1000)
    ap.add_argument("--long-runs", type=int, default=8, help="runs of the scaling test")
    ap.add_argument(
        "--long-duration", type=float, default=6.0, help="simulated seconds of a scaling run"
    )
    args = ap.parse_args()
    motes.set_num_threads(1)
    tmp = Path(tempfile.mkdtemp(prefix="motes-sweep-bench-"))
    small = tmp / "small.toml"
    small.write_text(SMALL)
    # about a second a run on one thread (10,000 particles, 12,000 steps)
    long = tmp / "long.toml"
    long.write_text(
        SMALL.replace("count = 50", "count = 10000")
        .replace("duration = 0.2", f"duration = {args.long_duration}")
        .replace("dt = 2e-3", "dt = 5e-4")
    )
    emit(
        {
            "what": "machine",
            "cores": len(os.sched_getaffinity(0)),
            "motes": motes.__version__,
            "python": sys.version.split()[0],
        }
    )

    # 1. overhead per run, one worker against a plain loop
    values = np.linspace(0.1, 0.9, args.runs).tolist()
    c, client = cluster(1)
    overheads = []
    try:
        for i in range(args.repeats):
            loop = plain_loop(small, values)
            start = time.perf_counter()
            motes.sweep(small, {"colliders.ground.restitution": values}, client=client, threads=1)
            swept = time.perf_counter() - start
            per_run = (swept - loop) / args.runs
            overheads.append(per_run)
            emit(
                {
                    "what": "overhead",
                    "try": i,
                    "runs": args.runs,
                    "loop_s": loop,
                    "sweep_1_worker_s": swept,
                    "overhead_per_run_ms": per_run * 1e3,
                }
            )
    finally:
        client.close()
        c.close()

    # 2. scaling from 1 to 2 workers, runs of about a second
    one = plain_loop(long, [0.5])
    emit({"what": "long_run", "seconds": one})
    long_values = np.linspace(0.1, 0.9, args.long_runs).tolist()
    times: dict[int, list[float]] = {1: [], 2: []}
    for workers in (1, 2):
        c, client = cluster(workers)
        try:
            for i in range(args.repeats):
                start = time.perf_counter()
                motes.sweep(
                    long, {"colliders.ground.restitution": long_values}, client=client, threads=1
                )
                t = time.perf_counter() - start
                times[workers].append(t)
                emit({"what": "scaling", "workers": workers, "try": i, "seconds": t})
        finally:
            client.close()
            c.close()

    # 3. the client's memory over 1,000 small runs
    c, client = cluster(2)
    samples: list[tuple[int, float]] = []

    def progress(done: int, total: int, result: object) -> None:
        if done % 100 == 0:
            samples.append((done, rss_mb()))

    try:
        many = np.linspace(0.1, 0.9, args.memory_runs).tolist()
        start = time.perf_counter()
        motes.sweep(
            small,
            {"colliders.ground.restitution": many},
            client=client,
            out=tmp / "many",
            threads=1,
            progress=progress,
        )
        emit(
            {
                "what": "memory",
                "runs": args.memory_runs,
                "seconds": time.perf_counter() - start,
                "client_rss_mb": samples,
            }
        )
    finally:
        client.close()
        c.close()

    t1, t2 = statistics.median(times[1]), statistics.median(times[2])
    emit(
        {
            "what": "summary",
            "overhead_per_run_ms_median": statistics.median(overheads) * 1e3,
            "long_run_s": one,
            "scaling_1_to_2_workers": t1 / t2,
            "client_rss_mb_first_last": [samples[0][1], samples[-1][1]] if samples else None,
        }
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
