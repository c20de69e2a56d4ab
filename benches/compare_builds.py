"""Two builds of motes side by side: every bench scene, interleaved.

Runs each scene of ``motes bench`` (rain, cloth and nbody in float32 and
float64, chain_rk4, the rk45 chain, Barnes–Hut, and a small system stepped
one step per call) in two Python environments — typically this checkout's
``.venv`` and one with an earlier build installed — alternating between
them round after round, each round in a fresh process, and prints the
median time of each and their ratio. Both builds must give the same final
state; the script says so for every scene.

    python benches/compare_builds.py --baseline /path/to/old/venv/bin/python \\
        [--current .venv/bin/python] [--rounds 7] [--quick] [--best] \\
        [--threads 1] [--scenes "rain f32;step1"]

A ratio above 1 means the current build is faster. Only timings measured in
one run of this script, on one machine, are comparable.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import sys
from pathlib import Path

# Runs in the environment under test: builds one case, warms it up, times
# `repeats` runs from the same initial state, prints JSON.
_CHILD = r"""
import hashlib, json, sys, time
import numpy as np
import motes
from motes.bench import cases, scenes
from motes.bench.peer_motes import Runner

scene, label, quick, repeats = sys.argv[1], sys.argv[2], sys.argv[3] == "1", int(sys.argv[4])
motes.set_num_threads(int(sys.argv[5]))


def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


times = []
if scene in ("rain", "cloth", "chain_rk4", "nbody"):
    case = next(c for c in cases(scene, quick) if c.label == label)
    r = Runner(case)
    for _ in range(repeats):
        r.reset()
        t = time.perf_counter()
        r.run()
        times.append(time.perf_counter() - t)
    final = digest(r.ps.positions, r.ps.velocities)
elif scene == "rk45":
    case = scenes.chain(64, 1)
    p, a = case.params, case.arrays
    for _ in range(repeats):
        ps = motes.ParticleSystem(dim=3)
        ps.add_particles(a["x"], a["v"], masses=p["mass"])
        ps.pin(a["pinned"])
        ps.add_force(motes.Springs(a["pairs"], stiffness=p["ks"], damping=p["kd"], rest_lengths=p["rest"]))
        ps.add_force(motes.Gravity(g=p["g"]))
        t = time.perf_counter()
        ps.advance(0.2 if quick else 2.0, integrator="rk45", rtol=1e-6, atol=1e-9)
        times.append(time.perf_counter() - t)
    final = digest(ps.positions, ps.velocities)
elif scene == "nbody_bh":
    n = 4_000 if quick else 100_000
    x = scenes.unit_ball(n, np.random.default_rng(scenes.SEED))
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(x, masses=1.0 / n)
    ps.add_force(motes.NBodyGravity(G=1.0, softening=1e-2, method="barnes_hut", theta=0.5))
    ps.compute_forces()
    for _ in range(repeats):
        t = time.perf_counter()
        f = ps.compute_forces()
        times.append(time.perf_counter() - t)
    final = digest(f)
elif scene == "step1":
    # the cost of one call on a small system: 64 particles, gravity, a plane
    ps = motes.ParticleSystem(dim=3)
    rng = np.random.default_rng(scenes.SEED)
    ps.add_particles(rng.uniform(0, 1, (64, 3)))
    ps.add_force(motes.Gravity(g=(0, -9.81, 0)))
    ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=0.5))
    calls = 20_000
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            ps.step(1e-3)
        times.append((time.perf_counter() - t) / calls)
    final = digest(ps.positions)
print(json.dumps({"times": times, "final": final}))
"""

SCENES = [
    ("rain", "rain f32"),
    ("rain", "rain f64"),
    ("cloth", "cloth f32"),
    ("cloth", "cloth f64"),
    ("chain_rk4", "chain_rk4 f64"),
    ("nbody", "nbody f32"),
    ("nbody", "nbody f64"),
    ("rk45", "rk45 chain"),
    ("nbody_bh", "nbody_bh"),
    ("step1", "step(1), 64 particles"),
]


def run(python: str, scene: str, label: str, quick: bool, repeats: int, threads: int) -> dict:
    out = subprocess.run(
        [python, "-c", _CHILD, scene, label, "1" if quick else "0", str(repeats), str(threads)],
        capture_output=True,
        text=True,
        check=False,
        cwd="/",  # import the installed motes, not a checkout's sources
    )
    if out.returncode != 0:
        raise SystemExit(f"{python} {label}: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="python of the earlier build")
    parser.add_argument("--current", default=str(Path(".venv/bin/python").absolute()))
    parser.add_argument("--rounds", type=int, default=7, help="processes per build and scene")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per process")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    parser.add_argument(
        "--scenes", default="", help="labels separated by ';' or ',' (default: all)"
    )
    parser.add_argument(
        "--best",
        action="store_true",
        help="keep the fastest of each process's repeats, then the median over"
        " rounds (less sensitive to other work on a shared machine)",
    )
    parser.add_argument("--json", help="also write the results here")
    args = parser.parse_args(argv)
    asked = [a.strip() for a in args.scenes.replace(";", ",").split(",") if a.strip()]
    wanted = [s for s in SCENES if not asked or s[1] in asked or s[0] in asked]
    builds = {"baseline": args.baseline, "current": args.current}
    results = []
    print(f"{'scene':24} {'baseline (s)':>13} {'current (s)':>13} {'ratio':>7}  same state")
    for scene, label in wanted:
        times: dict[str, list[float]] = {b: [] for b in builds}
        finals: dict[str, set[str]] = {b: set() for b in builds}
        for r in range(args.rounds):
            # alternate which build goes first, so neither always runs warm
            order = list(builds) if r % 2 == 0 else list(reversed(builds))
            for b in order:
                got = run(builds[b], scene, label, args.quick, args.repeats, args.threads)
                if args.best:
                    times[b].append(min(got["times"]))
                else:
                    times[b].extend(got["times"])
                finals[b].add(got["final"])
        med = {b: statistics.median(t) for b, t in times.items()}
        ratio = med["baseline"] / med["current"]
        same = finals["baseline"] == finals["current"] and len(finals["current"]) == 1
        print(f"{label:24} {med['baseline']:13.6g} {med['current']:13.6g} {ratio:7.3f}  {same}")
        results.append(
            {"scene": label, "median_s": med, "ratio": ratio, "same_state": same, "runs": times}
        )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    digest = hashlib.sha256(json.dumps(results).encode()).hexdigest()[:8]
    print(
        f"({args.rounds} rounds x {args.repeats} repeats per build, {args.threads} threads"
        f"{', fastest repeat per process' if args.best else ''}; {digest})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
