"""``motes sweep``: a scene run over a design of parameter values, on Dask.

SCENE is a scene file, or a sweep file: a TOML file with the scene's path
(``scene``, relative to the sweep file), the keys set in every run
(``[set]``, as ``--set``) and the swept keys (``[param]``, KEY = SPEC as
``--param``, or an array of values); ``--param`` and ``--set`` on the
command line add to it (a key given again replaces the file's)::

    scene = "../spray.toml"
    [set]
    "simulation.duration" = 2.0
    [param]
    "colliders.ground.restitution" = "0.2:0.9:8"
    "simulation.seed" = 3

This module only declares the command; Dask and the rest are imported
when it runs (``motes --help`` stays quick).
"""

from __future__ import annotations

import argparse
import shlex
import time
from collections.abc import Callable
from typing import Any

__all__ = ["add_parser", "command"]


def add_parser(
    sub: Any,
    output: argparse.ArgumentParser,
    set_option: Callable[[argparse.ArgumentParser], None],
    func: Callable[[argparse.Namespace], int],
) -> None:
    """Registers ``motes sweep`` in the ``motes`` command's subparsers
    (``output``: --quiet and --json, ``set_option`` adds --set, ``func``
    runs it: ``motes.cli`` calls :func:`command` with its console)."""
    s = sub.add_parser(
        "sweep",
        parents=[output],
        help="run a scene over many parameter values (a sweep, an ensemble) on Dask",
        description=(
            "Run SCENE once per combination of the --param values on a Dask cluster (a "
            "LocalCluster of this machine, or --scheduler), and write each run's metrics "
            "to DIR/results.zarr (open it with motes.open_sweep(DIR)). Every run's scene "
            "is validated before any starts. Needs the sweep extra: "
            'pip install "motes[sweep]". See docs/sweeps.md.'
        ),
    )
    s.add_argument("scene", nargs="?", help="the scene file (not with --resume)")
    s.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        help=(
            "a swept key and its values: a list 0.2,0.5,0.8; a range LOW:HIGH:COUNT "
            "(add :log for equal ratios); for a key named seed, a count (simulation.seed=30 "
            "is seeds 0 to 29); may be repeated"
        ),
    )
    s.add_argument("--out", metavar="DIR", help="the sweep's folder (results, bakes, plots)")
    how = s.add_mutually_exclusive_group()
    how.add_argument(
        "--zip", action="store_true", help="the i-th run takes the i-th value of each --param"
    )
    how.add_argument(
        "--samples",
        type=int,
        metavar="N",
        help="N runs of a Latin hypercube over the --param ranges (LOW:HIGH[:log])",
    )
    s.add_argument(
        "--sample-seed", type=int, default=0, help="seed of the Latin hypercube's draws (0)"
    )
    set_option(s)
    s.add_argument("--bake", action="store_true", help="bake each run, under DIR/bakes/")
    s.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a Dask scheduler's address (tcp://HOST:8786); default: a LocalCluster here",
    )
    s.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        help="seconds to wait for the --scheduler before giving up (10)",
    )
    s.add_argument(
        "--workers",
        type=int,
        help="worker processes of the LocalCluster (default: cores / --threads)",
    )
    s.add_argument(
        "--threads",
        type=int,
        help="motes threads per run (motes.set_num_threads; default 1 on a LocalCluster, "
        "the workers' own with --scheduler)",
    )
    s.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the sweep in DIR: run only the runs it does not hold yet",
    )
    s.add_argument("--force", action="store_true", help="replace the sweep in --out")
    s.add_argument(
        "--plot",
        action="append",
        default=[],
        metavar="METRIC",
        help="draw METRIC (energy, center_of_mass.y, ...) against the swept keys into "
        "DIR/plot-METRIC.png; may be repeated",
    )
    s.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    s.set_defaults(func=func)


SWEEP_FILE_KEYS = ("scene", "set", "param", "title", "description")


def read_sweep_file(path: str) -> tuple[str, dict[str, Any], dict[str, Any]] | None:
    """(the scene's path, the keys set, the swept keys) of the sweep file
    ``path``; None if ``path`` is a scene file (it has no ``scene`` key)."""
    from pathlib import Path

    from motes._errors import InputError, SceneError
    from motes.scene import document
    from motes.scene.problems import Problem

    p = Path(path)
    if p.suffix.lower() != ".toml" or not p.is_file():
        return None
    try:
        doc = document.parse(p.read_bytes(), str(p), "toml")
    except document.SyntaxProblem as e:
        raise SceneError([Problem(str(p), e.line, e.column, "", e.message)]) from None
    except OSError:
        return None  # Scene.load says why
    data = doc.data
    if not isinstance(data, dict) or "scene" not in data:
        return None
    for key in data:
        if key not in SWEEP_FILE_KEYS:
            raise InputError(
                f"{p}: unknown key `{key}` in a sweep file (it takes {', '.join(SWEEP_FILE_KEYS)})"
            )
    scene = data["scene"]
    if not isinstance(scene, str):
        raise InputError(f"{p}: scene: the path of the scene file (text), got {scene!r}")
    tables = {}
    for name in ("set", "param"):
        table = data.get(name, {})
        if not isinstance(table, dict):
            raise InputError(f"{p}: [{name}] must be a table of KEY = VALUE")
        tables[name] = table
    fixed = {k: data[k] for k in ("title", "description") if k in data}  # the scene's own keys
    return str(p.parent / scene), {**fixed, **tables["set"]}, tables["param"]


def _check_plots(plots: list[str], names: list[str], dim: int) -> None:
    from motes._errors import InputError
    from motes.sweeps.store import AXES
    from motes.sweeps.task import BUILTIN

    for metric in plots:
        name, _, part = metric.partition(".")
        if name not in names:
            raise InputError(f"--plot {metric}: no metric {name!r}; one of {', '.join(names)}")
        vector = name in BUILTIN and BUILTIN[name][2]
        if vector and part not in AXES[:dim]:
            raise InputError(
                f"--plot {metric}: {name} is a vector; name a component, as in {name}.y"
            )
        if not vector and part:
            raise InputError(f"--plot {metric}: {name} is a number, it has no component {part!r}")


def command(args: argparse.Namespace, console: Any, overrides: list[Any], no_bar: bool) -> int:
    """Runs ``motes sweep``; ``console`` says and emits (motes.cli's),
    ``overrides`` are the --set ones, ``no_bar`` hides the progress bar."""
    from motes._errors import InputError
    from motes.sweeps import execute, plan, resume_plan
    from motes.sweeps.task import need

    need()
    if args.resume:
        if args.scene or args.param or args.set or args.out or args.zip or args.samples:
            raise InputError(
                "--resume DIR takes no scene, --param, --set, --out, --zip or --samples: the "
                "sweep's folder holds them"
            )
        out = args.resume
        the_plan = resume_plan(out)
    else:
        if args.scene is None:
            raise InputError("motes sweep SCENE --param KEY=SPEC ... --out DIR: give the scene")
        if args.out is None:
            raise InputError("motes sweep: give --out DIR, the folder of the results")
        out = args.out
        from motes.scene import Scene
        from motes.scene.overrides import Override, parse_key
        from motes.sweeps.design import param, parse_param

        scene_path = args.scene
        params = [parse_param(text) for text in args.param]
        sweep_file = read_sweep_file(args.scene)
        if sweep_file is not None:
            scene_path, fixed, swept = sweep_file
            given = {p.key: p for p in params}  # in the file's order, the command line's first
            from_file = [
                given.pop(str(k)) if str(k) in given else param(str(k), v) for k, v in swept.items()
            ]
            params = from_file + list(given.values())
            overrides = [
                Override(parse_key(str(k), f"{args.scene}: set.{k}"), v, f"{args.scene}: set.{k}")
                for k, v in fixed.items()
            ] + list(overrides)
        scene = Scene.load(scene_path, overrides=overrides) if overrides else scene_path
        the_plan = plan(
            scene,
            params,
            design="zip" if args.zip else "product",
            samples=args.samples,
            sample_seed=args.sample_seed,
            bake=args.bake,
        )
    _check_plots(args.plot, the_plan.record["metrics"], the_plan.dim)
    design = the_plan.design
    shape = " × ".join(str(n) for n in design.shape)
    dims = " × ".join(design.dims()) if not design.along_runs else design.kind
    title = the_plan.record.get("title") or the_plan.record["source"]
    console.say(f"motes sweep: {title}: {design.size} runs ({shape}: {dims}) -> {out}")
    summary: dict[str, Any] = {"command": "sweep", "out": out, "runs": design.size}
    bar: Any = None

    def started(client: Any, done: int, total: int) -> None:
        nonlocal bar
        from motes._bar import stderr_bar
        from motes.sweeps import dashboard_of

        workers = len(client.scheduler_info().get("workers", {}))
        where = args.scheduler or "a LocalCluster on this machine"
        console.say(f"  cluster: {where}, {workers} worker{'s' if workers != 1 else ''}")
        import importlib.util

        link = dashboard_of(client)
        if link is None:
            console.say("  dashboard: none (the scheduler serves none)")
        elif importlib.util.find_spec("bokeh") is None:
            console.say(f"  dashboard: {link} (its pages need bokeh: pip install bokeh)")
        else:
            console.say(f"  dashboard: {link}")
        summary["dashboard"] = link
        if done:
            console.say(
                f"  {done} of {total} runs recorded already; running the other {total - done}"
            )
        summary["recorded_before"] = done
        bar = stderr_bar(total, "run", no_bar, done)

    def progress(done: int, total: int, result: Any) -> None:
        if bar is not None:
            bar.update(1)

    start = time.perf_counter()
    try:
        try:
            ran, failed = execute(
                the_plan,
                out,
                scheduler=args.scheduler,
                workers=args.workers,
                threads=args.threads,
                timeout=args.timeout,
                force=args.force,
                progress=progress,
                started=started,
            )
        finally:
            if bar is not None:
                bar.close()
        _report(
            console, the_plan, out, ran, failed, time.perf_counter() - start, summary, args.plot
        )
    except KeyboardInterrupt:
        console.warn(
            f"motes sweep: interrupted; the runs recorded stay in {out}; continue with: "
            f"motes sweep --resume {shlex.quote(str(out))}"
        )
        raise
    return 0


def _report(
    console: Any,
    the_plan: Any,
    out: str,
    ran: int,
    failed: int,
    wall: float,
    summary: dict[str, Any],
    plot: list[str],
) -> None:
    """The summary of a sweep that ended: runs, failures, plots."""
    from motes.sweeps import open_sweep
    from motes.sweeps.design import label

    design = the_plan.design
    ds = open_sweep(out)
    status = ds["status"].values.reshape(-1)
    errors = ds["error"].values.reshape(-1)
    failures: list[dict[str, Any]] = [
        {"run": int(i), "values": design.values_of(int(i)), "error": str(errors[i])}
        for i in range(design.size)
        if status[i] == 2
    ]
    console.say(
        f"  ran {ran} run{'s' if ran != 1 else ''} in {wall:.2f} s ({failed} failed); "
        f"{int((status == 1).sum())} of {design.size} done in all"
    )
    for f in failures:
        console.say(f"  run {f['run']} [{label(f['values'])}] failed: {f['error']}")
    plots = []
    for metric in plot:
        from motes.sweeps.plot import plot_sweep

        path = f"{out}/plot-{metric}.png"
        plot_sweep(ds, metric, out=path)
        plots.append(path)
        console.say(f"  wrote {path}")
    console.say(f"  open the results with motes.open_sweep({str(out)!r})")
    summary.setdefault("recorded_before", int((status > 0).sum()) - ran)
    summary.update(
        ran=ran,
        failed=failures,
        done=int((status == 1).sum()),
        wall_time=wall,
        plots=plots,
    )
    console.emit(summary)
