"""One run of a sweep, as a Dask worker runs it.

A task carries the run's index and scene document (JSON text, its values
applied and validated on the client) and the key of the sweep's
:class:`Common` part (the scene's source and folder, its mesh arrays, the
metric functions, where bakes go, the threads per run), which every worker
holds in :data:`COMMONS` (:mod:`motes.sweeps.cluster` puts it there);
never a live engine object. The worker builds the
system from the text, runs it frame by frame as ``motes run`` does (each
frame one ``advance``, then on to ``duration`` where it falls between
frames; with ``bake`` the frames are written as ``motes run --out``
writes them), and computes the metrics of the final system.

A scene that cannot go on (a ``SolverError``: a state that became
non-finite) or a metric that raises makes a failed run, returned with its
error; the sweep goes on.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motes import _motes

__all__ = ["BUILTIN", "Common", "Result", "builtin_metrics", "need", "run_one", "run_scene"]

OK = 1
FAILED = 2

# name: (unit, description, per axis)
BUILTIN: dict[str, tuple[str, str, bool]] = {
    "energy": ("J", "total energy at the end (kinetic + potential)", False),
    "momentum": ("kg m/s", "total momentum at the end (free particles)", True),
    "center_of_mass": ("m", "centre of mass at the end (free particles)", True),
    "bbox_min": ("m", "the particles' bounding box at the end, low corner", True),
    "bbox_max": ("m", "the particles' bounding box at the end, high corner", True),
    "particles": ("", "particles alive at the end", False),
    "steps": ("", "integration steps taken, rk45's rejected ones included (-1 with bakes)", False),
    "wall_time": ("s", "wall-clock time of the run (build, run and metrics)", False),
}


@dataclass(frozen=True)
class Common:
    """What every run of a sweep shares (sent to the workers once)."""

    source: str
    folder: str | None
    meshes: dict[int, tuple[np.ndarray, np.ndarray]] | None = None
    metrics: Mapping[str, Callable[..., Any]] = field(default_factory=dict)
    bakes: str | None = None
    """The folder the runs' bakes go in (one ``run-NNNNN`` each), or None."""
    threads: int | None = None
    """motes threads per run (``motes.set_num_threads``), or the worker's own."""


@dataclass
class Result:
    """What a run gives back to the client."""

    index: int
    status: int
    error: str
    values: dict[str, Any]


NEEDS = ("dask", "distributed", "xarray", "zarr")
INSTALL = 'pip install "motes[sweep]"'


def need() -> None:
    """``MotesError`` naming the pip command if the sweep extra is missing."""
    import importlib.util

    from motes._errors import MotesError

    missing = [m for m in NEEDS if importlib.util.find_spec(m) is None]
    if missing:
        raise MotesError(
            f"motes sweep needs {', '.join(missing)} (the sweep extra): {INSTALL} "
            "(or pip install dask distributed xarray zarr)"
        )


def bake_name(index: int) -> str:
    return f"run-{index:05d}"


def takes_bake(function: Callable[..., Any]) -> bool:
    """Whether a metric function wants the run's bake (a parameter ``bake``)."""
    try:
        return "bake" in inspect.signature(function).parameters
    except (TypeError, ValueError):
        return False


def builtin_metrics(system: Any) -> dict[str, Any]:
    """The built-in metrics of ``system`` at its present time (all but
    ``steps`` and ``wall_time``)."""
    x = np.asarray(system.positions, dtype=np.float64)
    dim = x.shape[1] if x.ndim == 2 else system.dim
    nan = np.full(dim, math.nan)
    out: dict[str, Any] = {"particles": int(system.n)}
    if len(x):
        out["bbox_min"], out["bbox_max"] = x.min(axis=0), x.max(axis=0)
    else:
        out["bbox_min"], out["bbox_max"] = nan, nan
    if isinstance(system, _motes.ParticleSystem):
        out["energy"] = float(system.energy())
        free = ~np.asarray(system.pinned, dtype=bool)
        m = np.asarray(system.masses, dtype=np.float64)[free]
        v = np.asarray(system.velocities, dtype=np.float64)[free]
        out["momentum"] = (m[:, None] * v).sum(axis=0) if len(m) else np.zeros(dim)
        total = m.sum()
        out["center_of_mass"] = (m[:, None] * x[free]).sum(axis=0) / total if total > 0 else nan
    else:  # a flow's particles have no mass
        out["energy"] = math.nan
        out["momentum"] = nan
        out["center_of_mass"] = x.mean(axis=0) if len(x) else nan
    return out


def run_scene(scene: Any, bake_to: Path | None = None) -> tuple[Any, int, Any]:
    """Runs ``scene`` (a ``motes.Scene``) to its end as ``motes run`` does;
    with ``bake_to``, bakes it there (replacing what a killed try left) and
    continues the system restored from the bake's last frame. Returns the
    final system, the steps taken (-1 with a bake, which does not count
    them) and the bake (or None)."""
    from motes.runner import Runner

    sim = scene.simulation
    if bake_to is None:
        system = scene.build()
        runner = Runner.for_simulation(system, sim)
        for k in range(1, sim.frames):
            runner.to_frame(k)
        runner.advance_to(sim.duration)
        return system, runner.steps, None
    from motes import bakes
    from motes.bakes.writer import _restore

    baked = bakes.bake(scene, bake_to, force=True)
    system = scene.build()
    _restore(system, baked[len(baked) - 1])
    runner = Runner.for_simulation(system, sim, frame=len(baked) - 1)
    runner.advance_to(sim.duration)
    return system, -1, baked  # a bake does not count its steps


def _error(e: BaseException) -> str:
    return f"{type(e).__name__}: {e}"


COMMONS: dict[str, Common] = {}
"""The common parts of the sweeps this worker runs, by key (set by
:class:`motes.sweeps.cluster.Shared`)."""


def run_one(index: int, text: str, common: Common | str) -> Result:
    """Runs run ``index`` of a sweep (its scene JSON ``text``) and returns
    its metrics; ``common`` is the sweep's common part or its key in
    :data:`COMMONS`."""
    from motes.scene import Scene

    start = time.perf_counter()
    if isinstance(common, str):
        common = COMMONS[common]
    if common.threads is not None and _motes.get_num_threads() != common.threads:
        _motes.set_num_threads(common.threads)
    try:
        scene = Scene.from_json(text, common.source, common.folder, meshes=common.meshes)
        bake_to = None if common.bakes is None else Path(common.bakes) / bake_name(index)
        system, steps, baked = run_scene(scene, bake_to)
        values = builtin_metrics(system)
        values["steps"] = steps
        for name, function in common.metrics.items():
            try:
                got = function(system, bake=baked) if takes_bake(function) else function(system)
                values[name] = np.asarray(got)
            except Exception as e:
                return Result(index, FAILED, f"metric {name!r}: {_error(e)}", {})
    except Exception as e:  # a scene that blew up (SolverError) is a failed run
        return Result(index, FAILED, _error(e), {"wall_time": time.perf_counter() - start})
    values["wall_time"] = time.perf_counter() - start
    return Result(index, OK, "", values)
