"""Parameter sweeps and ensembles on Dask distributed (``motes sweep``,
:func:`sweep`, :func:`open_sweep`, :func:`plot_sweep`; docs/sweeps.md).

A sweep runs one scene many times, each run with some of its keys set to
other values (the overrides of ``motes run --set``), on a Dask cluster: a
``LocalCluster`` sized to this machine by default (one worker process per
core, one motes thread each), or the cluster of a scheduler address or a
``dask.distributed.Client``. Every run's scene is validated on the client
before any starts; each task carries its scene as text and gives back
its metrics, which the client writes, one region per run, into a Zarr
store that xarray opens with one dimension per swept key.

Dask, distributed, xarray and Zarr are the ``sweep`` extra
(``pip install "motes[sweep]"``), imported only when a sweep starts.

Example::

    ds = motes.sweep(
        "scenes/spray.toml",
        {"colliders.ground.restitution": "0.2:0.8:4", "forces.1.k": [0.001, 0.01]},
        out="spray-sweep",
    )
    ds.energy.sel({"forces.1.k": 0.01})
"""

from __future__ import annotations

import os
import shutil
import tempfile
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from motes import _motes
from motes._errors import InputError, SceneError
from motes.sweeps.task import BUILTIN, FAILED, OK, Common, Result, need, run_one, takes_bake

if TYPE_CHECKING:  # the designs import the scene's models (pydantic): loaded when used
    from motes.scene import Scene
    from motes.scene.problems import Problem
    from motes.sweeps.design import Design, Param

__all__ = ["Plan", "open_sweep", "plan", "plot_sweep", "sweep"]


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


# -- the plan: every run's scene, validated -------------------------------------


@dataclass
class Plan:
    """A sweep made ready: its design, each run's scene text, its record."""

    design: Design
    texts: list[str]
    common: Common
    record: dict[str, Any]
    dim: int

    @property
    def size(self) -> int:
        return self.design.size


def _base(
    scene: Scene | str | os.PathLike[str], folder: Path | None = None
) -> tuple[str, str, str, Path | None]:
    """The text, format, source and folder (absolute) of the scene a sweep
    starts from."""
    from motes.scene import Scene

    if isinstance(scene, Scene):
        p = Path(scene.source)
        if folder is None and p.is_file():
            folder = p.parent
        return scene.text, scene.format, scene.source, None if folder is None else folder.resolve()
    loaded = Scene.load(scene)  # its problems, reported as motes run reports them
    p = Path(scene)
    return loaded.text, loaded.format, str(p), p.parent.resolve()


def _params(params: Mapping[str, Any] | Sequence[Param | str]) -> tuple[Param, ...]:
    from motes.sweeps.design import Param, param, parse_param

    if isinstance(params, Mapping):
        return tuple(param(str(k), v) for k, v in params.items())
    return tuple(p if isinstance(p, Param) else parse_param(p) for p in params)


def _metrics(metrics: Mapping[str, Callable[..., Any]] | None, bake: bool) -> dict[str, Any]:
    out = dict(metrics or {})
    for name, function in out.items():
        if name in BUILTIN or name in ("status", "error", "axis", "run"):
            raise InputError(f"metric {name!r}: the name of a built-in result; name it otherwise")
        if not (name.isidentifier()):
            raise InputError(f"metric {name!r}: a metric's name must be an identifier")
        if not callable(function):
            raise InputError(f"metric {name!r}: a function of the final system, got {function!r}")
        if takes_bake(function) and not bake:
            raise InputError(f"metric {name!r} takes the run's bake: give bake=True (--bake)")
    return out


def _invalid(design: Design, failures: list[tuple[int, list[Problem]]]) -> SceneError:
    """The runs whose scenes are not valid, each with its problems (one
    shared by every run said once)."""
    from motes.scene.problems import Problem
    from motes.sweeps.design import label

    texts = [{str(p) for p in problems} for _, problems in failures]
    shared = set.intersection(*texts) if len(failures) == design.size else set()
    items = [
        Problem(
            "sweep",
            None,
            None,
            "",
            f"{len(failures)} of {design.size} runs are not valid scenes"
            + (":" if not shared else "; in every run:"),
        )
    ]
    done: set[str] = set()
    for _, problems in failures:
        for p in problems:
            if str(p) in shared and str(p) not in done:
                done.add(str(p))
                items.append(Problem(f"every run: {p.source}", p.line, p.column, p.path, p.message))
    for index, problems in failures:
        values = label(design.values_of(index))
        for p in problems:
            if str(p) not in shared:
                where = f"run {index} [{values}]: {p.source}"
                items.append(Problem(where, p.line, p.column, p.path, p.message))
    return SceneError(items)


def plan(
    scene: Scene | str | os.PathLike[str],
    params: Mapping[str, Any] | Sequence[Param | str],
    *,
    metrics: Mapping[str, Callable[..., Any]] | None = None,
    design: str = "product",
    samples: int | None = None,
    sample_seed: int = 0,
    bake: bool = False,
    folder: Path | None = None,
) -> Plan:
    """Every run of a sweep, validated (see :func:`sweep`); a ``SceneError``
    lists each run that is not a valid scene with its problems, before
    anything runs. ``folder``: where the scene's mesh files are (default:
    the scene file's folder)."""
    from motes.scene import Scene
    from motes.scene.overrides import Override
    from motes.sweeps.design import Design
    from motes.sweeps.store import FORMAT, identity

    text, fmt, source, folder = _base(scene, folder)
    kind = "samples" if samples is not None else design
    the_design = Design(_params(params), kind, samples, sample_seed)
    functions = _metrics(metrics, bake)
    parse = Scene.from_json if fmt == "json" else Scene.from_toml
    first = parse(text, source, folder)
    meshes = {
        i: (np.asarray(c.vertices, dtype=np.float64), np.asarray(c.triangles, dtype=np.int64))
        for i, c in enumerate(first.model.colliders)
        if getattr(c, "type", None) == "triangle_mesh" and c.vertices is not None
    }
    texts: list[str] = []
    failures: list[tuple[int, list[Problem]]] = []
    for index, values in the_design.runs():
        changes = [Override(p.path, values[p.key], p.origin) for p in the_design.params]
        try:
            run = parse(text, source, folder, meshes=meshes or None, overrides=changes)
        except SceneError as e:
            failures.append((index, list(e.problems)))
            texts.append("")
            continue
        texts.append(run.text)
    if failures:
        raise _invalid(the_design, failures)
    record: dict[str, Any] = {
        "format": FORMAT,
        "source": source,
        "title": first.model.title,
        "folder": None if folder is None else str(folder),
        "scene": {"text": text, "format": fmt},
        "design": the_design.record(),
        "metrics": [*BUILTIN, *functions],
        "bake": bake,
        "motes_version": _motes.__version__,
    }
    record["id"] = identity(
        {k: record[k] for k in ("scene", "design", "metrics", "bake", "motes_version")}
    )
    common = Common(source, None if folder is None else str(folder), meshes or None, functions)
    return Plan(the_design, texts, common, record, first.dim)


# -- the cluster ------------------------------------------------------------------


def _connect(
    client: Any, scheduler: str | None, workers: int | None, threads: int | None, timeout: float
) -> tuple[Any, list[Any], int | None]:
    """The client to submit to, what to close after, and motes threads per run."""
    import logging

    from distributed import Client, LocalCluster

    if client is not None:
        return client, [], threads
    if scheduler is not None:
        try:
            made = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as e:
            raise InputError(
                f"--scheduler {scheduler}: cannot reach the Dask scheduler within {timeout:g} s "
                f"({type(e).__name__}: {e}); start one with `dask scheduler` and give its "
                "address (tcp://HOST:8786)"
            ) from None
        return made, [made], threads
    per_run = threads or 1
    if per_run < 1 or (workers is not None and workers < 1):
        raise InputError("--workers and --threads must be whole numbers >= 1")
    n = workers or max(1, _cores() // per_run)
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",  # a free port (on host)
        silence_logs=logging.ERROR,
    )
    made = Client(cluster)
    return made, [made, cluster], per_run


def dashboard_of(client: Any) -> str | None:
    """The address of the cluster's dashboard, None if it serves none."""
    try:
        services = client.scheduler_info().get("services", {})
    except Exception:
        return None
    if "dashboard" not in services:
        return None
    link: str = client.dashboard_link
    return link


# -- running ----------------------------------------------------------------------


def execute(
    the_plan: Plan,
    out: str | os.PathLike[str],
    *,
    client: Any = None,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    timeout: float = 10.0,
    force: bool = False,
    progress: Callable[[int, int, Result], None] | None = None,
    started: Callable[[Any, int, int], None] | None = None,
) -> tuple[int, int]:
    """Runs the plan's missing runs into ``out``; returns (runs done now,
    runs failed now). ``started(client, done_before, total)`` is called
    once the cluster is there; ``progress(done, total, result)`` after
    each run is written."""
    from distributed import as_completed

    from motes.sweeps.store import BAKES, RESULTS, Store

    folder = Path(out)
    # refused before a cluster starts: another sweep in the folder, another motes
    held = Store.check(folder, the_plan.record, force=force)
    if held is not None and (folder / RESULTS).is_dir():
        there = Store(folder, the_plan.record, the_plan.design, the_plan.dim)
        if not (there.status() == 0).any():
            return 0, 0  # every run recorded: no cluster needed
    dask_client, close, per_run = _connect(client, scheduler, workers, threads, timeout)
    pending: dict[Any, int] = {}
    registered: str | None = None
    try:
        store = Store.prepare(folder, the_plan.record, the_plan.design, the_plan.dim, force=force)
        status = store.status()
        missing = [int(i) for i in np.flatnonzero(status == 0)]
        total = the_plan.size
        done = total - len(missing)
        if started is not None:
            started(dask_client, done, total)
        if not missing:
            return 0, 0
        bakes = str((folder / BAKES).resolve()) if the_plan.record["bake"] else None
        if bakes is not None:
            Path(bakes).mkdir(exist_ok=True)
        common = Common(
            the_plan.common.source,
            the_plan.common.folder,
            the_plan.common.meshes,
            the_plan.common.metrics,
            bakes,
            per_run,
        )
        from motes.sweeps.cluster import Shared

        prefix = f"motes-sweep-{the_plan.record['id'][:12]}"
        # the common part goes to every worker once, a worker that joins later too
        plugin = f"{prefix}-common-{uuid.uuid4().hex[:8]}"
        dask_client.register_plugin(Shared(plugin, common), name=plugin)
        registered = plugin
        futures = dask_client.map(
            run_one,
            missing,
            [the_plan.texts[i] for i in missing],
            [plugin] * len(missing),
            key=[f"{prefix}-{i}" for i in missing],
            pure=False,
        )
        pending = dict(zip(futures, missing, strict=True))
        ran = failed = 0
        # the results that came back since the last write are written together
        finished = as_completed(futures, with_results=True, raise_errors=False)
        for batch in finished.batches():
            results = []
            for future, got in batch:
                index = pending.pop(future)
                if not isinstance(got, Result):  # no result: the task raised (KilledWorker)
                    got = Result(index, FAILED, f"{type(got).__name__}: {got}", {})
                results.append(got)
                future.release()
            for result in store.write(results):
                ran += 1
                failed += result.status != OK
                done += 1
                if progress is not None:
                    progress(done, total, result)
        return ran, failed
    finally:
        for future in pending:
            future.cancel()
        if registered is not None:  # the cluster may outlive the sweep
            try:
                dask_client.unregister_worker_plugin(registered)
            except Exception:  # the cluster went away: nothing to tidy
                pass
        for thing in close:
            thing.close()


def sweep(
    scene: Scene | str | os.PathLike[str],
    params: Mapping[str, Any] | Sequence[Param | str],
    *,
    metrics: Mapping[str, Callable[..., Any]] | None = None,
    client: Any = None,
    out: str | os.PathLike[str] | None = None,
    design: str = "product",
    samples: int | None = None,
    sample_seed: int = 0,
    bake: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    timeout: float = 10.0,
    force: bool = False,
    progress: Callable[[int, int, Result], None] | None = None,
) -> Any:
    """Runs ``scene`` (a ``motes.Scene`` or a scene file) once per
    combination of ``params`` on Dask; returns the results, an
    ``xarray.Dataset`` with one dimension per swept key.

    - ``params``: key path -> values, each a SPEC string (``"0.2,0.5,0.8"``,
      ``"0.1:1.0:10"``, ``"0.001:0.1:5:log"``), a count of seeds for a key
      named ``seed``, or a sequence of values (see :mod:`motes.sweeps.design`);
    - ``design``: ``"product"`` (default) or ``"zip"``; ``samples=N``: a Latin
      hypercube of N runs (from ``sample_seed``);
    - ``metrics``: name -> function of the final system (or of the system and
      ``bake=``, the run's bake, with ``bake=True``) returning a number or a
      fixed-shape array, computed on the worker, besides the built-in ones
      (energy, momentum, center_of_mass, bbox_min, bbox_max, particles,
      steps, wall_time);
    - ``client``: a ``dask.distributed.Client`` to submit to; or
      ``scheduler``, its address; else a ``LocalCluster`` of ``workers``
      processes (default: cores / ``threads``), each run on ``threads``
      motes threads (default 1);
    - ``out``: the folder of the results (Zarr) and bakes; a folder holding
      this sweep is continued (only its missing runs run), one holding
      another is refused (``force=True`` replaces it). Without ``out`` the
      results are kept in memory only.

    Every run's scene is validated first: a ``SceneError`` lists each
    invalid run. A run that fails (a ``SolverError``) is recorded with its
    error (``status`` 2, ``error``); the sweep goes on.
    """
    need()
    the_plan = plan(
        scene,
        params,
        metrics=metrics,
        design=design,
        samples=samples,
        sample_seed=sample_seed,
        bake=bake,
    )
    if out is None:
        if bake:
            raise InputError("bake=True needs out=, the folder the bakes go in")
        tmp = Path(tempfile.mkdtemp(prefix="motes-sweep-"))
        try:
            execute(
                the_plan,
                tmp / "sweep",
                client=client,
                scheduler=scheduler,
                workers=workers,
                threads=threads,
                timeout=timeout,
                progress=progress,
            )
            return open_sweep(tmp / "sweep").load()
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    execute(
        the_plan,
        out,
        client=client,
        scheduler=scheduler,
        workers=workers,
        threads=threads,
        timeout=timeout,
        force=force,
        progress=progress,
    )
    return open_sweep(out)


def open_sweep(folder: str | os.PathLike[str]) -> Any:
    """The results of the sweep in ``folder``: an ``xarray.Dataset`` (read
    lazily) with one variable per metric, ``status`` (0 not run, 1 done, 2
    failed) and ``error``, over one dimension per swept key (or ``run``)."""
    from motes.sweeps.store import open_results

    return open_results(folder)


def plot_sweep(source: Any, metric: str, **kwargs: Any) -> Any:
    """Draws ``metric`` of a sweep (a Dataset or its folder); see
    :func:`motes.sweeps.plot.plot_sweep`."""
    from motes.sweeps.plot import plot_sweep as plot

    return plot(source, metric, **kwargs)


def resume_plan(out: str | os.PathLike[str]) -> Plan:
    """The plan of the sweep in ``out``, from its record alone (``--resume``)."""
    from motes.scene import Scene
    from motes.sweeps.store import read_record

    folder = Path(out)
    record = read_record(folder) if folder.is_dir() else None
    if record is None:
        raise InputError(f"--resume {folder}: holds no sweep (no sweep.json)")
    made = [m for m in record["metrics"] if m not in BUILTIN]
    if made:
        raise InputError(
            f"--resume {folder}: the sweep has metrics made in Python ({', '.join(made)}); "
            "continue it with motes.sweep(..., out=...) and the same metrics"
        )
    scene_folder = None if record.get("folder") is None else Path(record["folder"])
    text, fmt = record["scene"]["text"], record["scene"]["format"]
    parse = Scene.from_json if fmt == "json" else Scene.from_toml
    scene = parse(text, record["source"], scene_folder)
    d = design_of(record)
    return plan(
        scene,
        d.params,
        design=d.kind,
        samples=d.samples,
        sample_seed=d.sample_seed,
        bake=bool(record["bake"]),
        folder=scene_folder,
    )


def design_of(record: dict[str, Any]) -> Design:
    """The design a sweep's record holds."""
    from motes.scene.overrides import parse_key
    from motes.sweeps.design import Design, Param

    d = record["design"]
    params = tuple(
        Param(
            p["key"],
            parse_key(p["key"]),
            tuple(p["values"]),
            p["spec"],
            p.get("low"),
            p.get("high"),
            bool(p.get("log")),
        )
        for p in d["params"]
    )
    return Design(params, d["kind"], d.get("samples"), d.get("sample_seed", 0))
