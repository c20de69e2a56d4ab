"""The ``motes`` command-line tool."""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import shlex
import sys
import time
import weakref
from collections.abc import Callable
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from motes import _motes, demo
from motes._errors import InputError, MotesError, SceneError

if TYPE_CHECKING:
    from motes.bakes.reader import Bake
    from motes.runner import Progress, Runner
    from motes.scene import Scene
    from motes.scene.overrides import Override

EXIT_OK = 0
EXIT_FAILED = 1  # the simulation could not go on
EXIT_USAGE = 2  # bad arguments or bad input
EXIT_INTERRUPTED = 130


def _output_options() -> argparse.ArgumentParser:
    """--quiet and --json, shared by run, validate and export."""
    common = argparse.ArgumentParser(add_help=False)
    group = common.add_mutually_exclusive_group()
    group.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="print nothing but errors (on stderr); the exit status says how it went",
    )
    group.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object on stdout (the summary, or the error), for programs",
    )
    return common


def _set_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=(
            "replace a key of the scene, validated with the file: simulation.duration=2, "
            "forces[0].strength=5, particles.spray.count=500 (a TOML value; text that is "
            "not one is a string); may be repeated"
        ),
    )


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="motes",
        description="motes: a physically based particle-system engine (Witkin's model).",
    )
    simd = f"SIMD {_motes.simd_level()} (this CPU: {', '.join(_motes.simd_levels())})"
    parser.add_argument(
        "--version", action="version", version=f"motes {_motes.__version__}, {simd}"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    output = _output_options()

    run = sub.add_parser(
        "run",
        parents=[output],
        help="run a scene file, and bake it to disk with --out (no scene: the default scene)",
        description=(
            "Run a scene file (TOML or JSON; see docs/scenes.md) and print a summary; with "
            "--out, write one frame per output time into a bake folder. With no scene, the "
            "built-in default scene: a spray of particles under gravity and drag bouncing on "
            "a ground plane, beside a spring chain hanging from a pinned particle. Ctrl-C "
            "keeps the frames baked so far and prints the command that continues the bake."
        ),
    )
    run.add_argument("scene", nargs="?", help="the scene file (.toml or .json)")
    run.add_argument("--out", metavar="DIR", help="bake the frames into this folder")
    run.add_argument("--force", action="store_true", help="replace the bake folder if it exists")
    run.add_argument(
        "--resume", metavar="DIR", help="continue an interrupted bake from its last frame"
    )
    _set_option(run)
    # the default scene's own settings, read from its file (no pydantic needed)
    default = _motes._parse_toml(demo.text())[0]["simulation"]
    run.add_argument(
        "--duration",
        type=float,
        default=None,
        help=f"simulated time in s (--set simulation.duration; default scene: {default['duration']:g})",
    )
    run.add_argument(
        "--dt",
        type=float,
        default=None,
        help=f"time step in s (--set simulation.dt; default scene: {default['dt']:g})",
    )
    run.add_argument(
        "--integrator",
        default=None,
        help=(
            f"one of {', '.join(_motes.INTEGRATORS)} (--set simulation.integrator; default "
            f"scene: {default['integrator']})"
        ),
    )
    run.add_argument(
        "--seed",
        type=int,
        default=None,
        help=f"random seed (--set simulation.seed; default scene: {default['seed']})",
    )
    run.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (there is one only when stderr is a terminal)",
    )
    run.set_defaults(func=_run)

    val = sub.add_parser(
        "validate",
        parents=[output],
        help="check scene files and report every problem with its line and column",
        description="Check scene files; exit 0 when all are valid, 2 when one is not.",
    )
    val.add_argument("files", nargs="+", metavar="FILE")
    _set_option(val)
    val.set_defaults(func=_validate)

    ex = sub.add_parser(
        "export",
        parents=[output],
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
    _set_option(vw)  # a live scene's keys (a bake is played as it was baked)
    vw.set_defaults(func=_view)

    from motes import render  # motes render: its own module

    render.add_parser(sub)
    from motes.sweeps import command as sweep  # motes sweep: Dask imported when it runs

    sweep.add_parser(sub, output, _set_option, _sweep)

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


# -- output ------------------------------------------------------------------

_closed: weakref.WeakSet[IO[str]] = weakref.WeakSet()
"""The streams whose reader went away: what is written to them is dropped."""


def _write(stream: IO[str], text: str) -> None:
    """Writes a line to ``stream``; if its reader has closed the pipe
    (``motes ... | head``), the stream is pointed at the null device and the
    command goes on without a word: a closed pipe is not an error."""
    if stream in _closed:
        return
    try:
        stream.write(text + "\n")
        stream.flush()
    except BrokenPipeError:
        _close(stream)


def _close(stream: IO[str]) -> None:
    _closed.add(stream)
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, stream.fileno())  # so that the flush at exit fails no more
        finally:
            os.close(null)
    except (OSError, ValueError, io.UnsupportedOperation):
        pass


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BrokenPipeError:
            _close(stream)
        except (OSError, ValueError):
            pass


def _is_terminal(stream: IO[str]) -> bool:
    try:
        return stream.isatty()
    except (ValueError, AttributeError):  # closed, or not a file
        return False


class _Console:
    """Where a command's words go. stdout: the results (a summary, one line per
    file), nothing with ``--quiet``, one JSON object with ``--json``; stderr:
    errors and what went wrong (an interruption), in every mode."""

    def __init__(self, quiet: bool = False, as_json: bool = False) -> None:
        self.quiet = quiet
        self.json = as_json

    def say(self, text: str) -> None:
        """A line of the human summary."""
        if not (self.quiet or self.json):
            _write(sys.stdout, text)

    def warn(self, text: str) -> None:
        """A line on stderr, whatever the mode."""
        _write(sys.stderr, text)

    def emit(self, document: dict[str, Any]) -> None:
        """The JSON object of ``--json``."""
        if self.json:
            _write(sys.stdout, json.dumps(document, allow_nan=False, default=_jsonable))


def _jsonable(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return value.tolist()
    raise TypeError(f"not JSON: {type(value).__name__}")


def _finite(x: float) -> float | None:
    """``x``, or None (JSON's null) where it is not finite."""
    return x if math.isfinite(x) else None


def _console(args: argparse.Namespace) -> _Console:
    console = getattr(args, "console", None)
    return console if isinstance(console, _Console) else _Console()


# -- commands ----------------------------------------------------------------


def _bench(args: argparse.Namespace) -> int:
    from motes import bench

    return bench.main(args.bench_args)


def _sweep(args: argparse.Namespace) -> int:
    from motes.sweeps import command

    overrides = _overrides(args, shorthands=False)
    return command.command(args, _console(args), overrides, _no_bar(args))


def _overrides(args: argparse.Namespace, *, shorthands: bool) -> list[Override]:
    """The scene keys that the command line replaces: the shorthand options
    (--duration, --dt, --integrator, --seed), then each --set in order (the
    last one of a key wins)."""
    from motes.scene.overrides import Override, parse_assignment

    out = []
    if shorthands:
        for name in ("duration", "dt"):
            value = getattr(args, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise InputError(f"--{name} must be a positive number of seconds, got {value}")
        if args.integrator is not None and args.integrator not in _motes.INTEGRATORS:
            raise InputError(
                f"unknown integrator {args.integrator!r}; valid integrators are: "
                + ", ".join(_motes.INTEGRATORS)
            )
        for name in _SHORTHANDS:
            value = getattr(args, name)
            if value is not None:
                out.append(Override(("simulation", name), value, f"--{name}"))
    out += [parse_assignment(a) for a in args.set]
    return out


_SHORTHANDS = ("duration", "dt", "integrator", "seed")


def _problem_lines(e: SceneError) -> str:
    """A scene's problems, one a line; a problem of a shorthand option reads
    as the option's (``--seed must be >= 0, got -1``)."""
    options = {f"--{name}" for name in _SHORTHANDS}
    return "\n".join(
        f"{p.source} {p.message}" if p.source in options else str(p) for p in e.problems
    )


def _problem_json(p: Any) -> dict[str, Any]:
    return {
        "source": p.source,
        "line": p.line,
        "column": p.column,
        "path": p.path,
        "message": p.message,
    }


def _validate(args: argparse.Namespace) -> int:
    from motes.scene import Scene

    console = _console(args)
    overrides = _overrides(args, shorthands=False)
    status = EXIT_OK
    files = []
    for name in args.files:
        try:
            scene = Scene.load(name, overrides=overrides)
        except SceneError as e:
            console.warn(_problem_lines(e))
            n = len(e.problems)
            console.warn(f"{name}: {n} problem{'s' if n != 1 else ''}")
            files.append(
                {"file": name, "valid": False, "problems": [_problem_json(p) for p in e.problems]}
            )
            status = EXIT_USAGE
            continue
        except InputError as e:  # a --set whose key this file cannot take
            console.warn(f"{name}: {e}")
            problem = {"source": name, "line": None, "column": None, "path": "", "message": str(e)}
            files.append({"file": name, "valid": False, "problems": [problem]})
            status = EXIT_USAGE
            continue
        sim = scene.simulation
        springs = len(scene.springs()) if sim.system == "particles" else 0
        console.say(
            f"{name}: valid ({scene.n_particles} particles, {springs} springs, {sim.frames} frames "
            f"of {sim.integrator} over {sim.duration:g} s)"
        )
        files.append(
            {
                "file": name,
                "valid": True,
                "system": sim.system,
                "particles": scene.n_particles,
                "springs": springs,
                "frames": sim.frames,
                "integrator": sim.integrator,
                "duration": sim.duration,
            }
        )
    console.emit({"command": "validate", "valid": status == EXIT_OK, "files": files})
    return status


def _view(args: argparse.Namespace) -> int:
    from motes.viewer import server

    if not 0 <= args.port <= 65535:
        raise InputError(f"--port must be in [0, 65535], got {args.port}")
    target = Path(args.target)
    if args.live:
        if target.is_dir():
            raise InputError(f"{target} is a bake; --live runs a scene file (motes view {target})")
        _serve_live(args, target)
    else:
        if args.set:
            raise InputError(
                f"--set changes a scene's keys: it applies to a live scene (motes view SCENE "
                f"--live --set KEY=VALUE); {target} is played as it was baked"
            )
        if target.is_file():
            raise InputError(
                f"{target} is a scene: watch it live with `motes view {target} --live`, "
                f"or bake it first with `motes run {target} --out DIR`"
            )
        server.serve_bake(str(target), args.host, args.port, not args.no_browser)
    return EXIT_OK


def _serve_live(args: argparse.Namespace, target: Path) -> None:
    """``motes view SCENE --live``: the scene with the command line's
    ``--set`` keys (validated as the file's own), run live on the server."""
    from motes.viewer import server

    server.serve_scene(
        str(target),
        args.host,
        args.port,
        not args.no_browser,
        overrides=_overrides(args, shorthands=False),
    )


def _schema(args: argparse.Namespace) -> int:
    from motes import scene

    if args.markdown:
        _write(sys.stdout, scene.reference_markdown())
    else:
        _write(sys.stdout, json.dumps(scene.json_schema(), indent=2))
    return EXIT_OK


def _export(args: argparse.Namespace) -> int:
    from motes import _export as export
    from motes.bakes import open_bake

    console = _console(args)
    written = export.export(args.bake, args.format, args.out, force=args.force)
    console.say(f"motes export: wrote {written}")
    if console.json:
        frames = len(open_bake(args.bake, verify=False))
        console.emit(
            {
                "command": "export",
                "bake": args.bake,
                "format": args.format,
                "written": str(written),
                "frames": frames,
            }
        )
    return EXIT_OK


def _progress_bar(
    disable: bool, total: int, initial: int = 0
) -> tuple[Any, Callable[[Progress], None]]:
    """A tqdm bar of frames on stderr, and the function that reports to it."""
    from motes._bar import stderr_bar

    bar = stderr_bar(total, "frame", disable, initial)

    def report(p: Progress) -> None:
        rate = p.particle_steps / p.wall if p.wall > 0 else 0.0
        first = bar.n == initial  # shown at once; later ones as often as tqdm draws
        bar.set_postfix_str(f"t={p.time:.3f} s, {rate:.3g} particle-steps/s", refresh=first)
        bar.update(p.frame + 1 - bar.n)

    return bar, report


def _no_bar(args: argparse.Namespace) -> bool:
    """Whether the progress bar stays hidden: asked to, or stderr is not a
    terminal (a log file, a pipe, CI), where its redraws would be noise."""
    return bool(args.no_progress or _console(args).quiet or not _is_terminal(sys.stderr))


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


def _load_for_run(args: argparse.Namespace) -> Scene:
    """The scene of ``motes run``: the file, or the default scene, with the
    command line's overrides."""
    from motes.scene import Scene

    overrides = _overrides(args, shorthands=True)
    if args.scene is None:
        return Scene.from_toml(demo.text(), source=demo.SOURCE, overrides=overrides)
    return Scene.load(args.scene, overrides=overrides)


def _header(args: argparse.Namespace, scene: Scene) -> str:
    if args.scene is None:
        return "default scene — a spray bouncing on a ground plane beside a hanging spring chain"
    return scene.model.title or args.scene


def _run(args: argparse.Namespace) -> int:
    if args.resume:
        return _resume(args)
    scene = _load_for_run(args)
    if args.out is None:
        return _run_only(args, scene)
    return _bake(args, scene)


def _run_only(args: argparse.Namespace, scene: Scene) -> int:
    """A run that writes nothing, frame by frame as a bake would, and its
    summary: the same for the default scene and a scene file."""
    from motes.runner import Runner

    console = _console(args)
    sim = scene.simulation
    system = scene.build()
    runner = Runner.for_simulation(system, sim)
    n0 = system.n
    e0 = system.energy() if isinstance(system, _motes.ParticleSystem) else math.nan

    console.say(f"motes run: {_header(args, scene)} (no --out: nothing is written)")
    start = time.perf_counter()
    interrupted = False
    bar, report = _progress_bar(_no_bar(args), sim.frames)
    with bar:
        try:
            _simulate(scene, runner, report)
        except KeyboardInterrupt:
            interrupted = True
    wall = time.perf_counter() - start

    if sim.integrator == "rk45":
        solver = f"rk45, rtol = {sim.rtol:g}, atol = {sim.atol:g}"
    else:
        solver = f"{sim.integrator}, dt = {sim.dt:g} s"
    done = runner.steps
    n1 = system.n
    counts = f"{n1}" if n1 == n0 else f"{n0} at start, {n1} at end"
    summary: dict[str, Any] = {
        "command": "run",
        "scene": scene.source,
        "title": scene.model.title,
        "out": None,
        "system": sim.system,
        "particles": n1,
        "particles_at_start": n0,
        "integrator": sim.integrator,
        "dt": sim.dt if sim.integrator != "rk45" else None,
        "steps": done,
        "frames": runner.frame + 1,
        "frames_planned": sim.frames,
        "simulated_time": system.time,
        "wall_time": wall,
        "interrupted": interrupted,
    }
    rows = []
    if isinstance(system, _motes.ParticleSystem):
        pinned = int(system.pinned.sum())
        e1 = system.energy()
        rows += [
            ("particles", f"{counts} ({pinned} pinned)"),
            ("springs", f"{system.n_springs}"),
        ]
        energy = f"{e0:.6g} J at start, {e1:.6g} J at end (kinetic + potential)"
        summary.update(
            pinned=pinned,
            springs=system.n_springs,
            energy_start=_finite(e0),
            energy_end=_finite(e1),
        )
    else:
        rows.append(("particles", f"{counts} (carried by the flow field)"))
    rows += [
        ("integrator", solver),
        ("steps", f"{done}" + (" (interrupted)" if interrupted else "")),
        ("simulated time", f"{system.time:.3f} s"),
        ("wall time", f"{wall:.3f} s ({done / wall if wall > 0 else float('inf'):.3g} steps/s)"),
    ]
    if isinstance(system, _motes.ParticleSystem):
        rows.append(("energy", energy))
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        console.say(f"  {key:<{width}}  {value}")
    console.emit(summary)
    return EXIT_INTERRUPTED if interrupted else EXIT_OK


def _interrupted(console: _Console, out: str, total: int, summary: dict[str, Any]) -> int:
    """After Ctrl-C in a bake: how many frames were kept, and the command
    that continues it."""
    from motes.bakes import open_bake

    try:
        kept: int | None = len(open_bake(out, verify=False))
    except (MotesError, OSError):
        kept = None  # no bake yet: interrupted before its manifest
    if kept is None:
        console.warn(f"motes run: interrupted before the bake began; nothing was written to {out}")
        resume = None
    else:
        resume = f"motes run --resume {shlex.quote(str(out))}"
        console.warn(
            f"motes run: interrupted; {kept} of {total} frames kept in {out}; "
            f"continue the bake with: {resume}"
        )
    summary.update(interrupted=True, frames=kept or 0, frames_planned=total, resume=resume)
    console.emit(summary)
    return EXIT_INTERRUPTED


def _bake(args: argparse.Namespace, scene: Scene) -> int:
    from motes import bakes

    console = _console(args)
    sim = scene.simulation
    bakes.check_out(args.out, scene, force=args.force)
    console.say(
        f"motes run: {_header(args, scene)} -> {args.out} ({sim.frames} frames, "
        f"{scene.n_particles} particles)"
    )
    summary: dict[str, Any] = {
        "command": "run",
        "scene": scene.source,
        "title": scene.model.title,
        "out": args.out,
    }
    bar, report = _progress_bar(_no_bar(args), sim.frames)
    start = time.perf_counter()
    try:
        with bar:
            result = bakes.bake(scene, args.out, force=args.force, progress=report)
    except KeyboardInterrupt:
        return _interrupted(console, args.out, sim.frames, summary)
    _summary(console, result, time.perf_counter() - start, summary)
    return EXIT_OK


def _resume(args: argparse.Namespace) -> int:
    from motes import bakes
    from motes.bakes.lock import BakeLock

    console = _console(args)
    given = [f"--{n}" for n in _SHORTHANDS if getattr(args, n) is not None]
    if args.scene or args.out or args.set or given:
        raise InputError(
            "--resume DIR takes no scene, --out, --set or scene settings: the bake holds its "
            "scene and continues it unchanged"
        )
    BakeLock(Path(args.resume)).probe()  # refused at once while another writes it
    existing = bakes.open_bake(args.resume, verify=False)
    bakes.check_resumable(args.resume, existing.manifest)
    total = existing.manifest["frames_planned"]
    have = len(existing)
    summary: dict[str, Any] = {
        "command": "run",
        "resume": args.resume,
        "out": args.resume,
        "frames_before": have,
    }
    if existing.complete and have >= total:
        # a damaged frame is reported as --resume of an unfinished bake would (exit 2)
        bakes.open_bake(args.resume, verify=True)
        console.say(
            f"motes run: {args.resume} is complete ({have} of {total} frames, checksums "
            "verified); nothing to resume"
        )
        summary.update(complete=True, frames=have, frames_planned=total, written=0)
        console.emit(summary)
        return EXIT_OK
    console.say(f"motes run: resuming {args.resume} at frame {have} of {total}")
    bar, report = _progress_bar(_no_bar(args), total, have)
    start = time.perf_counter()
    try:
        with bar:
            result = bakes.resume(args.resume, progress=report)
    except KeyboardInterrupt:
        summary.pop("resume")
        return _interrupted(console, args.resume, total, summary)
    _summary(console, result, time.perf_counter() - start, summary)
    return EXIT_OK


def _summary(console: _Console, result: Bake, wall: float, summary: dict[str, Any]) -> None:
    console.say(
        f"  wrote {len(result)} frames to {result.path} (t = {result.times[-1]:.3f} s) "
        f"in {wall:.2f} s; open it with motes.open_bake({str(result.path)!r})"
    )
    summary.update(
        complete=result.complete,
        frames=len(result),
        frames_planned=result.manifest["frames_planned"],
        simulated_time=float(result.times[-1]),
        wall_time=wall,
        interrupted=False,
    )
    console.emit(summary)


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
    try:
        return _main(argv)
    except SystemExit as e:  # argparse: --help, --version, a usage error
        return e.code if isinstance(e.code, int) else EXIT_USAGE
    except BrokenPipeError:  # argparse's help, printed to a reader that went away
        _close(sys.stdout)
        return EXIT_OK
    finally:
        _flush()  # a reader that went away (| head) costs no traceback at exit


def _fail(args: argparse.Namespace, e: BaseException, code: int, text: str) -> int:
    console = _console(args)
    console.warn(text)
    error: dict[str, Any] = {"type": type(e).__name__, "message": str(e), "exit_code": code}
    if isinstance(e, SceneError):
        error["problems"] = [_problem_json(p) for p in e.problems]
    console.emit({"command": args.command, "error": error})
    return code


def _main(argv: list[str] | None) -> int:
    parser = _parser()
    args, rest = parser.parse_known_args(argv)
    if args.command == "bench":
        args.bench_args = rest  # parsed by motes.bench.main
    elif rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    args.console = _Console(getattr(args, "quiet", False), getattr(args, "json", False))
    _ignore_sigxfsz()
    try:
        func: Callable[[argparse.Namespace], int] = args.func
        return func(args)
    except SceneError as e:
        return _fail(args, e, EXIT_USAGE, f"motes: error: {_problem_lines(e)}")
    except InputError as e:
        return _fail(args, e, EXIT_USAGE, f"motes: error: {e}")
    except MotesError as e:
        return _fail(args, e, EXIT_FAILED, f"motes: error: {e}")
    except KeyboardInterrupt as e:
        return _fail(args, e, EXIT_INTERRUPTED, "motes: interrupted")
    except OSError as e:
        return _fail(args, e, EXIT_FAILED, f"motes: error: {e}")
    except Exception as e:  # a bug: say so in one line (MOTES_DEBUG=1 shows the traceback)
        if os.environ.get("MOTES_DEBUG"):
            raise
        return _fail(
            args,
            e,
            EXIT_FAILED,
            f"motes: internal error ({type(e).__name__}: {e}); this is a bug in motes, "
            "please report it (MOTES_DEBUG=1 shows the traceback)",
        )


if __name__ == "__main__":
    sys.exit(main())
