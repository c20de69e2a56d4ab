"""Fingerprints of motes' results: sha256 of final states and bake frames.

Records, or checks against ``tests/data/fingerprints.json``, the sha256 of

* the final state (positions, velocities, time) of every scene of
  ``motes bench`` — rain, cloth and nbody in float32 and float64,
  chain_rk4, the rk45 runs of rk45_vs_scipy, the Barnes–Hut and all-pairs
  forces of nbody_bh, the scaling runs — at the bench's quick sizes and,
  with ``--full``, at its full sizes;
* every frame (positions, velocities, time) of a bake of every example
  scene in ``scenes/``, and of the same bake cut short and resumed.

The redesign of the core must leave every one of them unchanged (except
where a fixed defect is explained in CHANGELOG.md). Only the public API is
used, so the script runs against any build::

    python scripts/fingerprints.py --record [--full]   # write the file
    python scripts/fingerprints.py --check [--full]    # exit 1 on a difference

tests/test_fingerprints.py runs the check of the quick entries.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

import motes
import motes.bench
from motes.bench import scenes
from motes.bench.peer_motes import Runner

ROOT = Path(__file__).resolve().parent.parent
FILE = ROOT / "tests" / "data" / "fingerprints.json"


def digest(*arrays: np.ndarray | float) -> str:
    """sha256 over each array's dtype, shape and bytes (C order), in order."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def state_digest(ps) -> str:
    return digest(ps.positions, ps.velocities, np.float64(ps.time))


def bench_cases(quick: bool) -> dict[str, str]:
    out: dict[str, str] = {}
    size = "quick" if quick else "full"
    for scene in ("rain", "cloth", "chain_rk4", "nbody"):
        for case in motes.bench.cases(scene, quick):
            r = Runner(case)  # builds, warms up with one step, rebuilds
            r.run()
            out[f"bench/{size}/{case.label}"] = state_digest(r.ps)
    # rk45_vs_scipy: the chain advanced by rk45 at three tolerances
    case = scenes.chain(64, 1)
    p, a = case.params, case.arrays
    for rtol in (1e-4, 1e-6, 1e-8):
        ps = motes.ParticleSystem(dim=3)
        ps.add_particles(a["x"], a["v"], masses=p["mass"])
        ps.pin(a["pinned"])
        ps.add_force(
            motes.Springs(a["pairs"], stiffness=p["ks"], damping=p["kd"], rest_lengths=p["rest"])
        )
        ps.add_force(motes.Gravity(g=p["g"]))
        stats = ps.advance(0.2 if quick else 2.0, integrator="rk45", rtol=rtol, atol=rtol * 1e-3)
        out[f"bench/{size}/rk45 rtol={rtol:g}"] = digest(
            ps.positions,
            ps.velocities,
            np.float64(ps.time),
            np.array([stats.steps_accepted, stats.steps_rejected, stats.evaluations]),
        )
    # nbody_bh: the forces of one evaluation, both methods
    rng = np.random.default_rng(scenes.SEED)
    for n in (1_000, 4_000) if quick else (10_000, 30_000):
        x = scenes.unit_ball(n, rng)
        for method in ("barnes_hut", "all_pairs"):
            ps = motes.ParticleSystem(dim=3)
            ps.add_particles(x, masses=1.0 / n)
            ps.add_force(motes.NBodyGravity(G=1.0, softening=1e-2, method=method, theta=0.5))
            out[f"bench/{size}/nbody_bh n={n} {method}"] = digest(ps.compute_forces())
    # scaling: rain through Gravity, Drag and a Plane, as the bench builds it
    for n in (10_000, 100_000):
        ps = motes.ParticleSystem(dim=3)
        rng = np.random.default_rng(scenes.SEED)
        ps.add_particles(rng.uniform(0, 1, (n, 3)), rng.normal(0, 0.1, (n, 3)))
        ps.add_force(motes.Gravity(g=(0, -9.81, 0)))
        ps.add_force(motes.Drag(k=0.1))
        ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=0.5))
        ps.step(1e-3, steps=20 if quick else 200)
        out[f"bench/{size}/scaling n={n}"] = state_digest(ps)
    return out


def frame_digests(path: Path) -> list[str]:
    bake = motes.open_bake(path)
    return [
        digest(
            np.asarray(f.positions),
            np.asarray(f.velocities) if f.velocities is not None else np.zeros(0),
            np.float64(f.time),
        )
        for f in bake
    ]


def cut(full: Path, to: Path, keep: int) -> None:
    """A copy of the bake ``full`` as if killed after frame ``keep - 1``."""
    shutil.copytree(full, to)
    for folder in sorted((to / "frames").iterdir())[keep:]:
        shutil.rmtree(folder)
    manifest = json.loads((to / "manifest.json").read_text())
    manifest["frames"] = manifest["frames"][:keep]
    manifest["status"] = "running"
    (to / "manifest.json").write_text(json.dumps(manifest))


def bakes() -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for scene in sorted((ROOT / "scenes").glob("*.toml")):
            full = Path(tmp) / scene.stem
            motes.bake(scene, full)
            frames = frame_digests(full)
            out[f"bake/{scene.stem}"] = frames
            resumed = Path(tmp) / f"{scene.stem}-resumed"
            cut(full, resumed, len(frames) // 2)
            motes.resume(resumed)
            out[f"bake/{scene.stem} resumed at {len(frames) // 2}"] = frame_digests(resumed)
    return out


def compute(full: bool) -> dict[str, object]:
    entries: dict[str, object] = {}
    entries.update(bench_cases(quick=True))
    if full:
        entries.update(bench_cases(quick=False))
    entries.update(bakes())
    return entries


def compare(recorded: dict[str, object], now: dict[str, object]) -> list[str]:
    """The keys of ``now`` whose value differs from the recorded one."""
    problems = []
    for key, value in now.items():
        if key not in recorded:
            problems.append(f"{key}: not recorded")
        elif recorded[key] != value:
            if isinstance(value, list):
                bad = [
                    i for i, (a, b) in enumerate(zip(recorded[key], value, strict=False)) if a != b
                ]
                if len(recorded[key]) != len(value):
                    bad.append(f"count {len(recorded[key])} -> {len(value)}")
                problems.append(f"{key}: frames differ: {bad[:10]}")
            else:
                problems.append(f"{key}: differs")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--record", action="store_true", help="write tests/data/fingerprints.json")
    what.add_argument("--check", action="store_true", help="compare with the recorded file")
    parser.add_argument("--full", action="store_true", help="also the bench's full sizes")
    args = parser.parse_args(argv)
    motes.set_num_threads(2)
    now = compute(args.full)
    if args.record:
        old = json.loads(FILE.read_text())["entries"] if FILE.exists() else {}
        old.update(now)
        FILE.parent.mkdir(parents=True, exist_ok=True)
        doc = {
            "about": "sha256 of final states and bake frames; see scripts/fingerprints.py",
            "recorded_with": f"motes {motes.__version__}",
            "entries": dict(sorted(old.items())),
        }
        FILE.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"{len(now)} entries written to {FILE.relative_to(ROOT)}")
        return 0
    problems = compare(json.loads(FILE.read_text())["entries"], now)
    for p in problems:
        print(p)
    print(f"{len(now) - len(problems)} of {len(now)} fingerprints the same")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
