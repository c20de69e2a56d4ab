"""``motes bench``: the standard scenes in motes and its peers, side by side.

Peers (numpy, NVIDIA Warp on its CPU device, Taichi on ``ti.cpu``) come
from the optional ``bench`` extra (``pip install .[bench]``); a missing
peer is skipped with a note. For each scene every available implementation
is built and warmed up first, each in a process of its own (compilation and
JIT time are reported apart), then all run in turn, repeat after repeat, so
that they see the same machine conditions; the figure is the median. Every
scene then checks that all implementations ended in the same state.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from motes.bench import (
    fountain,
    peer_motes,
    peer_numpy,
    peer_taichi,
    peer_warp,
    scenes,
    shapes,
    shapes_peers,
    statue,
)
from motes.bench.scenes import Case

if TYPE_CHECKING:
    from motes._motes import ParticleSystem

Log = Callable[[str], None]

PEERS: dict[str, ModuleType] = {m.name: m for m in (peer_motes, peer_numpy, peer_warp, peer_taichi)}
SCENES = (
    "rain",
    "cloth",
    "chain_rk4",
    "nbody",
    "fountain",
    "shapes",
    "statue",
    "nbody_bh",
    "rk45_vs_scipy",
    "scaling",
)
#: The fountain's variants of each implementation (each measured; the best
#: of a peer is its figure).
FOUNTAIN: dict[str, tuple[Any, ...]] = {
    "motes": fountain.MOTES_VARIANTS,
    "numpy": fountain.NUMPY_VARIANTS,
    "warp": fountain.WARP_VARIANTS,
    "taichi": fountain.TAICHI_VARIANTS,
}
#: The scenes measured as variants of each implementation, and those variants.
VARIANTS: dict[str, dict[str, tuple[Any, ...]]] = {
    "fountain": FOUNTAIN,
    "shapes": {
        "motes": shapes.MOTES_VARIANTS,
        "warp": shapes_peers.WARP_VARIANTS,
        "taichi": shapes_peers.TAICHI_VARIANTS,
    },
    "statue": {
        "motes": statue.MOTES_VARIANTS,
        "warp": statue.WARP_VARIANTS,
        "taichi": statue.TAICHI_VARIANTS,
    },
}


def peer_of(key: str) -> str:
    """The implementation of a result key ("warp ring" -> "warp")."""
    return key.split(" ", 1)[0]


@dataclass
class Row:
    """One scene × precision: throughput per implementation."""

    scene: str
    precision: str
    unit: str
    results: dict[str, dict[str, Any]] = field(
        default_factory=dict
    )  # peer -> {median, runs, warmup_s}
    notes: list[str] = field(default_factory=list)
    check: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def ratio(self) -> float | None:
        """motes / best peer, or None."""
        mine = self.results.get("motes", {}).get("median")
        others = [
            r["median"] for k, r in self.results.items() if peer_of(k) != "motes" and "median" in r
        ]
        if mine is None or not others:
            return None
        return float(mine / max(others))

    def best(self, peer: str) -> tuple[str, float] | None:
        """The fastest variant of ``peer`` and its median, or None."""
        mine = [
            (k, r["median"])
            for k, r in self.results.items()
            if peer_of(k) == peer and "median" in r and not (peer == "motes" and k != "motes")
        ]
        return max(mine, key=lambda kv: kv[1]) if mine else None


def cases(scene: str, quick: bool) -> list[Case]:
    """The cases of a scene; ``quick`` shrinks them for tests."""
    if scene == "rain":
        n, steps = (20_000, 20) if quick else (1_000_000, 200)
        return [scenes.rain(d, n, steps) for d in ("float32", "float64")]
    if scene == "cloth":
        side, steps = (32, 20) if quick else (256, 200)
        return [scenes.cloth(d, side, steps) for d in ("float32", "float64")]
    if scene == "chain_rk4":
        return [scenes.chain(64, 500 if quick else 20_000)]
    if scene == "nbody":
        n, steps = (512, 2) if quick else (8192, 5)
        return [scenes.nbody(d, n, steps) for d in ("float32", "float64")]
    if scene == "fountain":
        if quick:  # about 3,000 live particles
            return [fountain.fountain(d, rate=2_000.0, steps=20) for d in ("float32", "float64")]
        return [fountain.fountain(d) for d in ("float32", "float64")]
    if scene == "shapes":
        n, steps = (20_000, 10) if quick else (1_000_000, 20)
        return [shapes.shapes(d, n, steps) for d in ("float32", "float64")]
    if scene == "statue":
        n, steps, k = (
            (20_000, 10, statue.SIZES["1e3"]) if quick else (1_000_000, 20, statue.SIZES["1e5"])
        )
        return [statue.statue(d, n, steps, k) for d in ("float32", "float64")]
    return []


def compare(case: Case, final: dict[str, np.ndarray]) -> str:
    """Checks that every implementation ended where motes did."""
    ref = final.get("motes")
    if ref is None:
        return "no reference"
    if case.scene == "fountain":
        return fountain.check(case, final)
    if case.scene == "shapes":
        return shapes.check(case, final)
    if case.scene == "statue":
        return statue.check(case, final)
    bad = []
    for name, x in final.items():
        if name == "motes":
            continue
        err = np.linalg.norm(x - ref, axis=1)
        # threshold decisions (rest or bounce, one step earlier) may go the
        # other way for a handful of particles in float arithmetic
        if np.quantile(err, 0.999) > case.tolerance or not np.all(np.isfinite(x)):
            bad.append(f"{name} differs by {np.quantile(err, 0.999):.2e} m")
    return "same state" if not bad else "; ".join(bad)


def _worker(peer_name: str, variant: str, case: Case, conn: Connection) -> None:
    """One implementation in a process of its own: builds, then runs on demand.

    Each peer gets its own process so that none inherits another's heap,
    JIT or worker threads (Taichi, for one, leaves the process measurably
    slower for whatever runs next); the parent still interleaves the runs.
    """
    import contextlib as _cl

    try:
        with _cl.redirect_stdout(sys.stderr):
            mod = PEERS[peer_name]
            if case.threads is not None and peer_name == "motes":
                import motes

                motes.set_num_threads(case.threads)
            start = time.perf_counter()
            if case.scene in VARIANTS:
                runner = {v.variant: v for v in VARIANTS[case.scene][peer_name]}[variant](case)
            else:
                runner = mod.Runner(case)
            conn.send(("ready", time.perf_counter() - start))
        while True:
            cmd = conn.recv()
            if cmd == "run":
                runner.reset()
                with _cl.redirect_stdout(sys.stderr):
                    start = time.perf_counter()
                    runner.run()
                    elapsed = time.perf_counter() - start
                # an implementation that does more work than the scene needs
                # says so (motes' Verlet evaluates twice a step)
                conn.send(("time", elapsed, getattr(runner, "work", case.work)))
            elif cmd == "positions":
                conn.send(("positions", runner.positions()))
            else:
                return
    except Exception as e:  # reported by the parent, not fatal to the bench
        conn.send(("error", f"{type(e).__name__}: {e}"))


def bench_case(case: Case, peers: list[str], repeats: int, log: Log) -> Row:
    import multiprocessing as mp

    row = Row(case.scene, "f32" if case.dtype == "float32" else "f64", case.unit)
    ctx = mp.get_context("spawn")
    workers = {}
    for name in peers:
        mod = PEERS[name]
        ok, note = mod.available()
        if not ok:
            row.notes.append(f"{name}: {note}")
            continue
        if case.scene == "fountain" and name == "numpy" and case.params["rate"] > 1e5:
            row.notes.append("numpy: not at this size (about 1e5 particle-steps/s: hours)")
            continue
        if case.scene in VARIANTS:
            if name not in VARIANTS[case.scene]:
                row.notes.append(f"{name}: not written for this scene yet")
                continue
            variants = [v.variant for v in VARIANTS[case.scene][name]]
        elif mod.supports(case):
            variants = [""]
        else:
            continue
        for variant in variants:
            key = f"{name} {variant}" if variant else name
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(name, variant, case, child), daemon=True)
            proc.start()
            child.close()  # so that a worker that dies reads as EOF here
            try:
                kind, value = parent.recv()
            except EOFError:
                proc.join(5)
                kind, value = "error", f"the process ended with exit code {proc.exitcode}"
            if kind == "error":
                row.notes.append(f"{key}: failed to set up ({value})")
                proc.join(timeout=10)
                continue
            workers[key] = (proc, parent)
            row.results[key] = {"warmup_s": value, "runs": []}
            log(f"  {case.label}: {key} ready ({value:.1f} s)")
    try:
        for r in range(repeats):
            for name, (_proc, conn) in list(workers.items()):
                conn.send("run")
                try:
                    kind, value, *work = conn.recv()
                except EOFError:
                    kind, value = "error", "the process ended"
                if kind == "error":
                    row.notes.append(f"{name}: failed ({value})")
                    del workers[name], row.results[name]
                    continue
                row.results[name]["runs"].append(work[0] / value)
            log(f"  {case.label}: repeat {r + 1}/{repeats}")
        final = {}
        for name, (_proc, conn) in workers.items():
            conn.send("positions")
            final[name] = conn.recv()[1]
    finally:
        for proc, conn in workers.values():
            with contextlib.suppress(OSError, BrokenPipeError):
                conn.send("stop")
            proc.join(timeout=30)
    for res in row.results.values():
        res["median"] = statistics.median(res["runs"])
    row.check = compare(case, final)
    if case.scene in VARIANTS:
        for peer in PEERS:
            best = row.best(peer)
            if best is not None and peer != "motes":
                row.extra[f"best {peer}"] = f"{best[0]} ({fmt(best[1])})"
    if case.scene == "fountain":
        static = row.results.get("motes static", {}).get("runs")
        living = row.results.get("motes", {}).get("runs")
        if static and living and len(static) == len(living):
            # the same particles stepped without births and deaths, timed
            # in the same round: the share of each round, then their median
            # (a round's pair shares the machine's state of the moment)
            shares = [1.0 - a / b for a, b in zip(living, static, strict=True)]
            row.extra["bookkeeping share of motes' step"] = statistics.median(shares)
            row.extra["bookkeeping share, each round"] = ", ".join(
                f"{100 * s:.1f}%" for s in shares
            )
        row.extra["live particles (motes, end)"] = len(final.get("motes", ()))
    discrete = row.results.get("motes discrete", {}).get("runs")
    continuous = row.results.get("motes", {}).get("runs")
    if (
        case.scene in ("shapes", "statue")
        and discrete
        and continuous
        and len(discrete) == len(continuous)
    ):
        # time of continuous over discrete, paired by round
        costs = [d / c for c, d in zip(continuous, discrete, strict=True)]
        row.extra["continuous / discrete (time, median of rounds)"] = statistics.median(costs)
        row.extra["continuous / discrete, each round"] = ", ".join(f"{c:.2f}" for c in costs)
    if case.scene == "cloth" and "motes" in row.results:
        m = len(case.arrays["pairs"])
        row.extra["spring evaluations/s (motes)"] = row.results["motes"]["median"] * m
    return row


def rk45_vs_scipy(quick: bool, log: Log) -> Row:
    """motes' rk45 against scipy.integrate.solve_ivp(RK45) at equal final error."""
    row = Row("rk45_vs_scipy", "f64", "s (wall) at equal error")
    try:
        import scipy
        from scipy.integrate import solve_ivp
    except ImportError:
        row.notes.append("scipy: not installed (pip install .[bench])")
        return row
    import motes

    case = scenes.chain(64, 1)
    p, a = case.params, case.arrays
    t_end = 0.2 if quick else 2.0
    n = case.n

    def build() -> ParticleSystem:
        ps = motes.ParticleSystem(dim=3)
        ps.add_particles(a["x"], a["v"], masses=p["mass"])
        ps.pin(a["pinned"])
        ps.add_force(
            motes.Springs(a["pairs"], stiffness=p["ks"], damping=p["kd"], rest_lengths=p["rest"])
        )
        ps.add_force(motes.Gravity(g=p["g"]))
        return ps

    ref = build()
    ref.step(t_end / 40_000, integrator="rk4", steps=40_000)
    x_ref = ref.positions

    w = np.full((n, 1), 1.0 / p["mass"])
    w[a["pinned"]] = 0
    rest = np.full(len(a["pairs"]), p["rest"])
    g = np.asarray(p["g"])

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x, v = y[: 3 * n].reshape(n, 3), y[3 * n :].reshape(n, 3)
        f = peer_numpy.spring_forces(x, v, a["pairs"], rest, p["ks"], p["kd"], n) + p["mass"] * g
        return np.concatenate([v.ravel(), (f * w).ravel()])

    y0 = np.concatenate([a["x"].ravel(), a["v"].ravel()])
    runs = []
    for rtol in (1e-4, 1e-6, 1e-8):
        ps = build()
        start = time.perf_counter()
        stats = ps.advance(t_end, integrator="rk45", rtol=rtol, atol=rtol * 1e-3)
        t_motes = time.perf_counter() - start
        e_motes = float(np.abs(ps.positions - x_ref).max())
        start = time.perf_counter()
        sol = solve_ivp(rhs, (0, t_end), y0, method="RK45", rtol=rtol, atol=rtol * 1e-3)
        t_scipy = time.perf_counter() - start
        e_scipy = float(np.abs(sol.y[: 3 * n, -1].reshape(n, 3) - x_ref).max())
        runs.append(
            dict(
                rtol=rtol,
                motes_s=t_motes,
                motes_error=e_motes,
                motes_steps=stats.steps_accepted,
                scipy_s=t_scipy,
                scipy_error=e_scipy,
                scipy_steps=int(sol.t.size - 1),
            )
        )
        log(f"  rk45 vs scipy: rtol {rtol:g}")
    # equal error: for each motes run, the cheapest scipy run at least as accurate
    ratios = []
    for m in runs:
        ok = [s for s in runs if s["scipy_error"] <= m["motes_error"] * 1.5]
        if ok:
            ratios.append(min(s["scipy_s"] for s in ok) / m["motes_s"])
    row.extra["runs"] = runs
    row.extra["scipy_version"] = scipy.__version__
    if ratios:
        row.extra["speedup at equal error (median)"] = statistics.median(ratios)
    row.check = "errors against an rk4 reference with dt = t/40000"
    return row


_SCALING = """
import os, resource, statistics, sys, time
import numpy as np, motes
from motes.bench import scenes
n, steps, repeats = map(int, sys.argv[1:4])

def rss():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

before = rss()
ps = motes.ParticleSystem(dim=3)
rng = np.random.default_rng(scenes.SEED)
for k in range(0, n, 100_000):  # small input chunks: what remains is motes' own
    m = min(100_000, n - k)
    ps.add_particles(rng.uniform(0, 1, (m, 3)), rng.normal(0, 0.1, (m, 3)))
ps.add_force(motes.Gravity(g=(0, -9.81, 0)))
ps.add_force(motes.Drag(k=0.1))
ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=0.5))
held = rss() - before
x0, v0 = ps.positions, ps.velocities  # every run starts from the same state
rates = []
for r in range(repeats + 1):  # the first run warms threads, caches and pages
    ps.positions, ps.velocities, ps.time = x0, v0, 0.0
    t = time.perf_counter()
    ps.step(1e-3, steps=steps)
    if r:
        rates.append(n * steps / (time.perf_counter() - t))
print(statistics.median(rates), held)
"""


def scaling(quick: bool, repeats: int, log: Log) -> Row:
    """rain from 1e4 to 1e7 particles in motes: throughput and memory held."""
    import subprocess

    row = Row("scaling", "f64", "particle-steps/s")
    sizes = (10_000, 100_000) if quick else (10_000, 100_000, 1_000_000, 10_000_000)
    for n in sizes:
        steps = 20 if quick else 200
        out = subprocess.run(
            [sys.executable, "-c", _SCALING, str(n), str(steps), str(repeats)],
            capture_output=True,
            text=True,
            check=False,
        )
        if out.returncode != 0:
            row.notes.append(f"n={n}: failed: {out.stderr.strip().splitlines()[-1:]}")
            continue
        rate, held = map(float, out.stdout.split())
        row.results[f"n={n:.0e}"] = {"median": rate, "bytes_per_particle": held / n}
        log(f"  scaling: n = {n:.0e}")
    row.check = "memory: resident bytes motes holds per particle; the state x, v is 48"
    return row


def nbody_bh(quick: bool, log: Log) -> Row:
    """Barnes–Hut (θ = 0.5) against all pairs in motes: time per force
    evaluation as n grows."""
    import motes

    row = Row("nbody_bh", "f64", "s per evaluation")
    sizes = (1_000, 4_000) if quick else (10_000, 30_000, 100_000, 300_000, 1_000_000)
    rng = np.random.default_rng(scenes.SEED)
    for n in sizes:
        x = scenes.unit_ball(n, rng)
        timings = {}
        for method in ("barnes_hut", "all_pairs"):
            if method == "all_pairs" and n > 100_000:
                continue  # n² is hours there; the table extrapolates
            ps = motes.ParticleSystem(dim=3)
            ps.add_particles(x, masses=1.0 / n)
            ps.add_force(motes.NBodyGravity(G=1.0, softening=1e-2, method=method, theta=0.5))
            best = np.inf
            for _ in range(3 if n <= 100_000 else 1):
                start = time.perf_counter()
                ps.compute_forces()
                best = min(best, time.perf_counter() - start)
            timings[method] = best
        row.results[f"n={n:.0e}"] = {"median": timings["barnes_hut"], **timings}
        log(f"  nbody_bh: n = {n:.0e}")
    row.check = "best of 3 (1 at n > 1e5)"
    return row


def machine() -> dict[str, Any]:
    import motes

    info = {
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "motes threads": motes.get_num_threads(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "motes": motes.__version__,
        "triad bandwidth GB/s": motes.memory_bandwidth() / 1e9,
    }
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    for name, mod in PEERS.items():
        if name != "motes" and mod.available()[0]:
            info[name] = mod.version()
    return info


def fmt(x: float) -> str:
    return f"{x:.3g}" if x < 1e4 else f"{x:.2e}"


def table(rows: list[Row], info: dict[str, Any]) -> str:
    peers = [p for p in PEERS if any(r.best(p) for r in rows)]
    lines = [
        "machine: "
        + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in info.items())
    ]
    head = (
        f"{'scene':<14}{'prec':<6}{'unit':<19}"
        + "".join(f"{p:>11}" for p in peers)
        + f"{'motes/best':>12}  check"
    )
    lines += [head, "-" * len(head)]
    for r in rows:
        if r.scene in ("rk45_vs_scipy", "scaling", "nbody_bh"):
            continue
        cells = ""
        for p in peers:
            best = r.best(p)
            cells += f"{fmt(best[1]) if best else '-':>11}"
        ratio = r.ratio()
        lines.append(
            f"{r.scene:<14}{r.precision:<6}{r.unit:<19}{cells}{(f'{ratio:.2f}x' if ratio else '-'):>12}  {r.check}"
        )
    for r in rows:
        warm = {k: v.get("warmup_s") for k, v in r.results.items() if "warmup_s" in v}
        if warm:
            lines.append(
                f"  warm-up/JIT {r.scene} {r.precision}: "
                + ", ".join(f"{k} {v:.2f} s" for k, v in warm.items())
            )
        if r.scene in VARIANTS:
            lines.append(
                f"  {r.scene} {r.precision}: every variant: "
                + ", ".join(
                    f"{k} {fmt(v['median'])}" for k, v in r.results.items() if "median" in v
                )
            )
        for k, v in r.extra.items():
            if k != "runs":
                lines.append(
                    f"  {r.scene} {r.precision}: {k}: {fmt(v) if isinstance(v, float) else v}"
                )
        for note in r.notes:
            lines.append(f"  {r.scene} {r.precision}: skipped {note}")
        if r.scene == "rk45_vs_scipy":
            for run in r.extra.get("runs", []):
                lines.append(
                    "  rk45 rtol {rtol:g}: motes {motes_s:.4f} s (error {motes_error:.1e} m, {motes_steps} steps), "
                    "scipy {scipy_s:.3f} s (error {scipy_error:.1e} m, {scipy_steps} steps)".format(
                        **run
                    )
                )
        if r.scene == "nbody_bh":
            for k, v in r.results.items():
                ap = f", all pairs {v['all_pairs']:.3g} s" if "all_pairs" in v else ""
                lines.append(
                    f"  nbody_bh {k}: Barnes-Hut {v['barnes_hut']:.3g} s per evaluation{ap}"
                )
        if r.scene == "scaling":
            for k, v in r.results.items():
                lines.append(
                    f"  scaling {k}: {fmt(v['median'])} particle-steps/s, {v['bytes_per_particle']:.0f} bytes/particle held"
                )
    if "rain" in {r.scene for r in rows}:
        bw = info["triad bandwidth GB/s"] * 1e9
        lines.append(
            f"  rain ceiling (one pass, unblocked): f64 {fmt(bw / 48)}, f32 {fmt(bw / 24)} particle-steps/s"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``motes bench [--scenes ...] [--peers ...] [--repeats N] [--quick] [--json]``."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="motes bench",
        description=(__doc__ or "").split("\n\n")[0].replace("``", "`"),
    )
    parser.add_argument(
        "--scenes", default=",".join(SCENES), help=f"comma-separated: {', '.join(SCENES)}"
    )
    parser.add_argument(
        "--peers", default=",".join(PEERS), help=f"comma-separated: {', '.join(PEERS)}"
    )
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per implementation (5)")
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="worker threads of motes and Taichi (Warp's CPU device and numpy use one); default: all",
    )
    args = parser.parse_args(argv)
    return run(
        [s for s in args.scenes.split(",") if s],
        [p for p in args.peers.split(",") if p],
        args.repeats,
        args.quick,
        args.json,
        args.threads,
    )


def run(
    scene_names: list[str],
    peer_names: list[str],
    repeats: int,
    quick: bool,
    as_json: bool,
    threads: int | None = None,
) -> int:
    """Runs the scenes ``scene_names`` in motes and ``peer_names``; prints the
    table (or JSON); 1 when an implementation ended elsewhere than motes."""
    from motes._errors import InputError

    unknown = [s for s in scene_names if s not in SCENES] + [
        p for p in peer_names if p not in PEERS
    ]
    if unknown:
        raise InputError(
            f"unknown scene or peer {', '.join(unknown)}; scenes: {', '.join(SCENES)}; peers: {', '.join(PEERS)}"
        )
    if repeats < 1:
        raise InputError(f"--repeats must be >= 1, got {repeats}")
    if threads is not None and threads < 1:
        raise InputError(f"--threads must be >= 1, got {threads}")
    if "motes" not in peer_names:
        peer_names = ["motes", *peer_names]

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    with contextlib.redirect_stdout(sys.stderr):  # taichi prints a banner on import
        info = machine()
    if threads is not None:
        info["motes threads"] = threads
    rows = []
    for scene in scene_names:
        if scene == "rk45_vs_scipy":
            rows.append(rk45_vs_scipy(quick, log))
        elif scene == "nbody_bh":
            rows.append(nbody_bh(quick, log))
        elif scene == "scaling":
            rows.append(scaling(quick, repeats, log))
        else:
            for case in cases(scene, quick):
                case.threads = threads
                rows.append(bench_case(case, peer_names, repeats, log))
    if as_json:
        out = {"machine": info, "rows": [r.__dict__ | {"ratio": r.ratio()} for r in rows]}
        print(json.dumps(out, indent=2))
    else:
        print(table(rows, info))
    failed = [r for r in rows if r.check and ("differs" in r.check)]
    return 1 if failed else 0
