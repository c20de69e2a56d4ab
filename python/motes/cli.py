"""The ``motes`` command-line tool."""

from __future__ import annotations

import argparse
import math
import sys
import time

from motes import _motes
from motes._errors import InputError, MotesError

EXIT_OK = 0
EXIT_FAILED = 1  # the simulation could not go on
EXIT_USAGE = 2  # bad arguments or bad input
EXIT_INTERRUPTED = 130


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="motes",
        description="motes: a physically based particle-system engine (Witkin's model).",
    )
    parser.add_argument("--version", action="version", version=f"motes {_motes.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser(
        "run",
        help="run a simulation (with no scene: the built-in default scene)",
        description=(
            "Run the built-in default scene: a spray of particles under gravity and drag "
            "bouncing on a ground plane, beside a spring chain hanging from a pinned particle."
        ),
    )
    run.add_argument("--duration", type=float, default=None, help="simulated time in s (4)")
    run.add_argument("--dt", type=float, default=None, help="time step in s (0.001)")
    run.add_argument(
        "--integrator",
        default=None,
        help=f"one of {', '.join(_motes.INTEGRATORS)} (symplectic_euler)",
    )
    run.add_argument("--seed", type=int, default=0, help="random seed of the spray (0)")
    run.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    run.set_defaults(func=_run)

    from motes import bench

    b = sub.add_parser(
        "bench",
        help="benchmark the standard scenes against numpy, Warp and Taichi",
        description=bench.__doc__.split("\n\n")[0].replace("``", "`"),
    )
    b.add_argument(
        "--scenes",
        default=",".join(bench.SCENES),
        help=f"comma-separated: {', '.join(bench.SCENES)}",
    )
    b.add_argument(
        "--peers", default=",".join(bench.PEERS), help=f"comma-separated: {', '.join(bench.PEERS)}"
    )
    b.add_argument("--repeats", type=int, default=5, help="timed runs per implementation (5)")
    b.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    b.add_argument("--json", action="store_true", help="print JSON instead of the table")
    b.set_defaults(func=_bench)
    return parser


def _bench(args: argparse.Namespace) -> int:
    from motes import bench

    return bench.run(
        [s for s in args.scenes.split(",") if s],
        [p for p in args.peers.split(",") if p],
        args.repeats,
        args.quick,
        args.json,
    )


def _run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tqdm import tqdm

    from motes import demo

    scene = demo.DefaultScene()
    overrides = {k: getattr(args, k) for k in ("duration", "dt", "integrator")}
    scene = replace(scene, **{k: v for k, v in overrides.items() if v is not None})
    for name in ("duration", "dt"):
        value = getattr(scene, name)
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"--{name} must be a positive number of seconds, got {value}")
    if scene.integrator not in _motes.INTEGRATORS:
        raise InputError(
            f"unknown integrator {scene.integrator!r}; valid integrators are: "
            + ", ".join(_motes.INTEGRATORS)
        )

    ps = demo.build(scene, seed=args.seed)
    steps = max(1, round(scene.duration / scene.dt))
    chunk = max(1, steps // 200)
    e0 = ps.energy()
    pinned = int(ps.pinned.sum())

    print(
        "motes run: default scene — a spray bouncing on a ground plane beside a "
        "hanging spring chain"
    )
    start = time.perf_counter()
    done = 0
    interrupted = False
    with tqdm(
        total=steps,
        unit="step",
        disable=args.no_progress,
        leave=False,
        dynamic_ncols=True,
        file=sys.stderr,
    ) as bar:
        try:
            while done < steps:
                k = min(chunk, steps - done)
                ps.step(scene.dt, integrator=scene.integrator, steps=k)
                done += k
                bar.update(k)
                bar.set_postfix_str(f"t={ps.time:.3f} s", refresh=False)
        except KeyboardInterrupt:
            interrupted = True
    wall = time.perf_counter() - start
    e1 = ps.energy()

    rows = [
        ("particles", f"{ps.n} ({pinned} pinned)"),
        ("springs", f"{ps.n_springs}"),
        ("integrator", f"{scene.integrator}, dt = {scene.dt:g} s"),
        ("steps", f"{done}" + (" (interrupted)" if interrupted else "")),
        ("simulated time", f"{ps.time:.3f} s"),
        ("wall time", f"{wall:.3f} s ({done / wall if wall > 0 else float('inf'):.3g} steps/s)"),
        ("energy", f"{e0:.6g} J at start, {e1:.6g} J at end (kinetic + gravity + springs)"),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")
    return EXIT_INTERRUPTED if interrupted else EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``motes`` command; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return args.func(args)
    except InputError as e:
        print(f"motes: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except MotesError as e:
        print(f"motes: error: {e}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("motes: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
