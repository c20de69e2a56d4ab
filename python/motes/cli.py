"""The ``motes`` command-line tool."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from motes import _motes, demo
from motes._errors import InputError, MotesError, SceneError

if TYPE_CHECKING:
    from motes.bakes.reader import Bake
    from motes.runner import Progress, Runner
    from motes.scene import Scene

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
        help="run a scene file, and bake it to disk with --out (no scene: the default scene)",
        description=(
            "Run a scene file (TOML or JSON; see docs/scenes.md); with --out, write one frame "
            "per output time into a bake folder. With no scene, run the built-in default scene: "
            "a spray of particles under gravity and drag bouncing on a ground plane, beside a "
            "spring chain hanging from a pinned particle."
        ),
    )
    run.add_argument("scene", nargs="?", help="the scene file (.toml or .json)")
    run.add_argument("--out", metavar="DIR", help="bake the frames into this folder")
    run.add_argument("--force", action="store_true", help="replace the bake folder if it exists")
    run.add_argument(
        "--resume", metavar="DIR", help="continue an interrupted bake from its last frame"
    )
    # the default scene's own settings, read from its file (no pydantic needed)
    default = _motes._parse_toml(demo.text())[0]["simulation"]
    run.add_argument(
        "--duration",
        type=float,
        default=None,
        help=f"default scene: simulated time in s ({default['duration']:g})",
    )
    run.add_argument(
        "--dt", type=float, default=None, help=f"default scene: time step in s ({default['dt']:g})"
    )
    run.add_argument(
        "--integrator",
        default=None,
        help=f"default scene: one of {', '.join(_motes.INTEGRATORS)} ({default['integrator']})",
    )
    run.add_argument(
        "--seed", type=int, default=None, help=f"default scene: random seed ({default['seed']})"
    )
    run.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    run.set_defaults(func=_run)

    val = sub.add_parser(
        "validate",
        help="check scene files and report every problem with its line and column",
        description="Check scene files; exit 0 when all are valid, 2 when one is not.",
    )
    val.add_argument("files", nargs="+", metavar="FILE")
    val.set_defaults(func=_validate)

    ex = sub.add_parser(
        "export",
        help="export a bake to VTK (ParaView), PLY (Blender, MeshLab), CSV or USD",
        description=(
            "Export a bake: vtk writes a .vtp per frame and a .pvd series with times into the "
            "folder PATH; ply a .ply per frame into the folder PATH; csv one file PATH with a row "
            "per particle and frame; usd one stage PATH (.usda/.usdc/.usd) with time samples "
            "(needs the usd extra: pip install 'motes[usd]')."
        ),
    )
    ex.add_argument("bake", metavar="BAKE", help="the bake folder")
    ex.add_argument("--format", required=True, choices=["vtk", "ply", "csv", "usd"])
    ex.add_argument("--out", required=True, metavar="PATH")
    ex.add_argument("--force", action="store_true", help="replace PATH if it exists")
    ex.set_defaults(func=_export)

    vw = sub.add_parser(
        "view",
        help="watch a bake in the browser, or a live scene you can poke (--live)",
        description=(
            "Serve the browser viewer on this machine (127.0.0.1, a free port) and open it. "
            "motes view BAKE plays a bake; motes view SCENE --live runs the scene and lets you "
            "pause, step, reset, change its parameters and drag particles with the mouse spring. "
            "The printed URL holds the session's random token, which every request needs: "
            "whoever has it can watch and drive the session. Ctrl-C stops the server."
        ),
    )
    vw.add_argument(
        "target", metavar="BAKE_OR_SCENE", help="a bake folder, or a scene file with --live"
    )
    vw.add_argument("--live", action="store_true", help="run the scene on the server and stream it")
    vw.add_argument(
        "--host",
        default="127.0.0.1",
        help=(
            "address to listen on (127.0.0.1: this machine only; 0.0.0.0: every interface, "
            "where the token is the only lock and the traffic is not encrypted)"
        ),
    )
    vw.add_argument("--port", type=int, default=0, help="port (0: a free one)")
    vw.add_argument(
        "--no-browser", action="store_true", help="print the URL, do not open a browser"
    )
    vw.set_defaults(func=_view)

    from motes import render  # motes render: its own module

    render.add_parser(sub)

    sch = sub.add_parser(
        "schema",
        help="print the JSON Schema of the scene format (for editors)",
        description="Print the JSON Schema of the scene format, or its key reference as Markdown.",
    )
    sch.add_argument("--markdown", action="store_true", help="the key reference of docs/scenes.md")
    sch.set_defaults(func=_schema)

    # motes.bench is loaded by `motes bench` only: its own parser takes the
    # arguments (see motes.bench.main), so that the other commands start quickly
    b = sub.add_parser(
        "bench",
        help="benchmark the standard scenes against numpy, Warp and Taichi",
        add_help=False,
    )
    b.set_defaults(func=_bench)
    return parser


def _bench(args: argparse.Namespace) -> int:
    from motes import bench

    return bench.main(args.bench_args)


def _validate(args: argparse.Namespace) -> int:
    from motes._errors import SceneError
    from motes.scene import Scene

    status = EXIT_OK
    for name in args.files:
        try:
            scene = Scene.load(name)
        except SceneError as e:
            print(str(e), file=sys.stderr)
            n = len(e.problems)
            print(f"{name}: {n} problem{'s' if n != 1 else ''}", file=sys.stderr)
            status = EXIT_USAGE
            continue
        sim = scene.simulation
        springs = len(scene.springs()) if sim.system == "particles" else 0
        print(
            f"{name}: valid ({scene.n_particles} particles, {springs} springs, {sim.frames} frames "
            f"of {sim.integrator} over {sim.duration:g} s)"
        )
    return status


def _view(args: argparse.Namespace) -> int:
    from pathlib import Path

    from motes.viewer import server

    if not 0 <= args.port <= 65535:
        raise InputError(f"--port must be in [0, 65535], got {args.port}")
    target = Path(args.target)
    if args.live:
        if target.is_dir():
            raise InputError(f"{target} is a bake; --live runs a scene file (motes view {target})")
        server.serve_scene(str(target), args.host, args.port, not args.no_browser)
    else:
        if target.is_file():
            raise InputError(
                f"{target} is a scene: watch it live with `motes view {target} --live`, "
                f"or bake it first with `motes run {target} --out DIR`"
            )
        server.serve_bake(str(target), args.host, args.port, not args.no_browser)
    return EXIT_OK


def _schema(args: argparse.Namespace) -> int:
    import json

    from motes import scene

    if args.markdown:
        print(scene.reference_markdown())
    else:
        print(json.dumps(scene.json_schema(), indent=2))
    return EXIT_OK


def _export(args: argparse.Namespace) -> int:
    from motes import _export as export

    written = export.export(args.bake, args.format, args.out, force=args.force)
    print(f"motes export: wrote {written}")
    return EXIT_OK


def _progress_bar(
    disable: bool, total: int, initial: int = 0
) -> tuple[Any, Callable[[Progress], None]]:
    """A tqdm bar of frames on stderr, and the function that reports to it."""
    from tqdm import tqdm

    bar = tqdm(
        total=total,
        initial=initial,
        unit="frame",
        disable=disable,
        leave=False,
        dynamic_ncols=True,
        file=sys.stderr,
    )

    def report(p: Progress) -> None:
        rate = p.particle_steps / p.wall if p.wall > 0 else 0.0
        first = bar.n == initial  # shown at once; later ones as often as tqdm draws
        bar.set_postfix_str(f"t={p.time:.3f} s, {rate:.3g} particle-steps/s", refresh=first)
        bar.update(p.frame + 1 - bar.n)

    return bar, report


def _simulate(scene: Scene, runner: Runner, report: Callable[[Progress], None]) -> None:
    """Advances ``runner`` through every frame of ``scene`` and on to its
    ``duration`` (where that falls between frames); nothing is written."""
    from motes.runner import Progress

    sim = scene.simulation
    n = scene.n_particles
    start = time.perf_counter()
    for k in range(runner.frame + 1, sim.frames):
        runner.to_frame(k)
        wall = time.perf_counter() - start
        report(Progress(k, sim.frames, runner.system.time, runner.steps * n, wall))
    runner.advance_to(sim.duration)


def _run_scene(args: argparse.Namespace) -> int:
    from motes import bakes
    from motes.runner import Runner
    from motes.scene import Scene

    if args.resume:
        if args.scene or args.out:
            raise InputError("--resume DIR takes no scene and no --out: the bake holds its scene")
        from pathlib import Path

        from motes.bakes.lock import BakeLock

        BakeLock(Path(args.resume)).probe()  # refused at once while another writes it
        existing = bakes.open_bake(args.resume, verify=False)
        bakes.check_resumable(args.resume, existing.manifest)
        total = existing.manifest["frames_planned"]
        print(f"motes run: resuming {args.resume} at frame {len(existing)} of {total}")
        bar, report = _progress_bar(args.no_progress, total, len(existing))
        start = time.perf_counter()
        with bar:
            result = bakes.resume(args.resume, progress=report)
        _summary(result, time.perf_counter() - start)
        return EXIT_OK
    for name in ("duration", "dt", "integrator", "seed"):
        if getattr(args, name) is not None:
            raise InputError(f"--{name} applies to the default scene; set it in the scene file")
    scene = Scene.load(args.scene)
    sim = scene.simulation
    title = scene.model.title or args.scene
    if args.out is None:
        print(f"motes run: {title} ({scene.n_particles} particles, no --out: nothing is written)")
        runner = Runner.for_simulation(scene.build(), sim)
        bar, report = _progress_bar(args.no_progress, sim.frames)
        start = time.perf_counter()
        with bar:
            _simulate(scene, runner, report)
        print(
            f"  simulated {runner.system.time:.3f} s in {time.perf_counter() - start:.3f} s "
            f"({runner.steps} steps)"
        )
        return EXIT_OK
    bakes.check_out(args.out, scene, force=args.force)
    print(f"motes run: {title} -> {args.out} ({sim.frames} frames, {scene.n_particles} particles)")
    bar, report = _progress_bar(args.no_progress, sim.frames)
    start = time.perf_counter()
    with bar:
        result = bakes.bake(scene, args.out, force=args.force, progress=report)
    _summary(result, time.perf_counter() - start)
    return EXIT_OK


def _summary(result: Bake, wall: float) -> None:
    print(
        f"  wrote {len(result)} frames to {result.path} (t = {result.times[-1]:.3f} s) "
        f"in {wall:.2f} s; open it with motes.open_bake({str(result.path)!r})"
    )


def _run(args: argparse.Namespace) -> int:
    if args.scene or args.resume or args.out:
        if args.out and not args.scene:
            raise InputError("--out needs a scene file: motes run SCENE --out DIR")
        return _run_scene(args)
    return _run_default(args)


def _run_default(args: argparse.Namespace) -> int:
    """``motes run`` without a scene: the default scene (``motes.demo``), its
    settings replaced by --duration, --dt, --integrator and --seed, and a summary."""
    from motes.runner import Runner

    for name in ("duration", "dt"):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InputError(f"--{name} must be a positive number of seconds, got {value}")
    if args.integrator is not None and args.integrator not in _motes.INTEGRATORS:
        raise InputError(
            f"unknown integrator {args.integrator!r}; valid integrators are: "
            + ", ".join(_motes.INTEGRATORS)
        )
    settings = {k: getattr(args, k) for k in ("duration", "dt", "integrator", "seed")}
    try:
        scene = demo.load(**settings)
    except SceneError as e:
        # a setting of the command line that the scene format refuses: name the option
        raise InputError(
            "; ".join(
                f"--{p.path.removeprefix('simulation.')} {p.message}"
                if settings.get(p.path.removeprefix("simulation.")) is not None
                else str(p)
                for p in e.problems
            )
        ) from None
    sim = scene.simulation
    ps = scene.build()
    assert isinstance(ps, _motes.ParticleSystem)
    runner = Runner.for_simulation(ps, sim)
    e0 = ps.energy()
    pinned = int(ps.pinned.sum())

    print(
        "motes run: default scene — a spray bouncing on a ground plane beside a "
        "hanging spring chain"
    )
    start = time.perf_counter()
    interrupted = False
    bar, report = _progress_bar(args.no_progress, sim.frames)
    with bar:
        try:
            _simulate(scene, runner, report)
        except KeyboardInterrupt:
            interrupted = True
    wall = time.perf_counter() - start
    e1 = ps.energy()

    if sim.integrator == "rk45":
        solver = f"rk45, rtol = {sim.rtol:g}, atol = {sim.atol:g}"
    else:
        solver = f"{sim.integrator}, dt = {sim.dt:g} s"
    done = runner.steps
    rows = [
        ("particles", f"{ps.n} ({pinned} pinned)"),
        ("springs", f"{ps.n_springs}"),
        ("integrator", solver),
        ("steps", f"{done}" + (" (interrupted)" if interrupted else "")),
        ("simulated time", f"{ps.time:.3f} s"),
        ("wall time", f"{wall:.3f} s ({done / wall if wall > 0 else float('inf'):.3g} steps/s)"),
        ("energy", f"{e0:.6g} J at start, {e1:.6g} J at end (kinetic + gravity + springs)"),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")
    return EXIT_INTERRUPTED if interrupted else EXIT_OK


def _ignore_sigxfsz() -> None:
    """Past a file size limit (``ulimit -f``) a write fails with EFBIG, which
    motes reports naming the file, instead of the process being killed by
    SIGXFSZ with no word."""
    import signal

    if hasattr(signal, "SIGXFSZ"):
        try:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        except ValueError:  # not the main thread (main() called by a program)
            pass


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``motes`` command; returns the exit code."""
    parser = _parser()
    args, rest = parser.parse_known_args(argv)
    if args.command == "bench":
        args.bench_args = rest  # parsed by motes.bench.main
    elif rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    _ignore_sigxfsz()
    try:
        func: Callable[[argparse.Namespace], int] = args.func
        return func(args)
    except InputError as e:
        print(f"motes: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except MotesError as e:
        print(f"motes: error: {e}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("motes: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as e:
        print(f"motes: error: {e}", file=sys.stderr)
        return EXIT_FAILED
    except Exception as e:  # a bug: say so in one line (MOTES_DEBUG=1 shows the traceback)
        import os

        if os.environ.get("MOTES_DEBUG"):
            raise
        print(
            f"motes: internal error ({type(e).__name__}: {e}); this is a bug in motes, "
            "please report it (MOTES_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
