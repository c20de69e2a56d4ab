"""Baking a system built in Python: ``motes.bake(ps, out, duration, fps)``.

A ``ParticleSystem`` (or ``FlowSystem``) made in code is baked with the
same frame writer as a scene (:mod:`motes.bakes.writer`), frame by frame
through the same :class:`~motes.runner.Runner`, so its bake reads, views
and exports like any other. What it cannot have is a scene: its forces,
colliders and emitters are Python objects, so the manifest's ``scene``
record says where it came from (``source`` is :data:`SOURCE`) and holds no
scene; such a bake is not resumed (its frames are whole checkpoints, so
``ps.set_state`` from a frame continues it in Python). Its colliders are
stored as a scene's are (:mod:`motes.bakes.colliders`): the geometry of
each object the system holds (``ParticleSystem.colliders``), a triangle
mesh's arrays, and every frame each collider's pose from the engine, so
that renders, exports and the viewer draw them where they were.

:func:`bake` is ``motes.bake``: it takes a scene (or a scene file) as
:func:`motes.bakes.writer.bake` does, or a system with its duration and
frame rate.
"""

from __future__ import annotations

import datetime
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from motes import _motes
from motes._errors import BakeWriteError, InputError
from motes._motes import FlowSystem, ParticleSystem
from motes.bakes import writer
from motes.bakes.colliders import ColliderGeometry, geometry_of_system, mesh_arrays, records
from motes.bakes.format import FORMAT, FORMAT_VERSION, MANIFEST, save_array, seal_header
from motes.bakes.lock import BakeLock
from motes.bakes.reader import NO_SCENE, Bake, open_bake
from motes.runner import Progress, frame_count, frames
from motes.scene import Scene

__all__ = ["SOURCE", "bake", "bake_system"]

SOURCE = NO_SCENE
"""The manifest's ``scene.source`` of a bake of a system built in code."""


def _scene_text(title: str) -> str:
    return (
        f"# {title}: baked by motes.bake from a system built in Python. Its forces,\n"
        "# colliders and emitters were code, so this bake has no scene: it is read,\n"
        "# viewed and exported like any other, and not resumed (ParticleSystem.set_state\n"
        "# from its last frame continues it in Python).\n"
    )


def _manifest(
    system: ParticleSystem | FlowSystem,
    title: str,
    fps: float,
    planned: int,
    geometry: list[ColliderGeometry],
) -> dict[str, Any]:
    """The manifest of a new bake of ``system`` (the keys of a scene's bake)."""
    particles = isinstance(system, ParticleSystem)
    manifest: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "motes_version": _motes.__version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "scene": {"format": "toml", "source": SOURCE, "text": _scene_text(title)},
        "system": "particles" if particles else "flow",
        "dim": system.dim,
        "dtype": str(system.dtype) if particles else "float64",  # type: ignore[union-attr]
        "particles": system.n,
        "sets": [{"name": "particles", "start": 0, "count": system.n, "particle_radius": None}],
        "fps": fps,
        "frames_planned": planned,
        "static": {},
        "status": "running",
        "frames": [],
        # the objects given to add_collider, described as a scene's colliders
        "colliders": records(geometry),
    }
    seal_header(manifest)
    return manifest


def bake_system(
    system: ParticleSystem | FlowSystem,
    out: str | os.PathLike[str],
    duration: float,
    fps: float = 60.0,
    *,
    integrator: str = "rk45",
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    force: bool = False,
    progress: Callable[[Progress], None] | None = None,
    title: str = "motes",
) -> Bake:
    """Advances ``system`` for ``duration`` (s) and writes a frame every
    ``1/fps`` s into the bake folder ``out``, frame 0 the state it starts
    from; the system is left at the last frame. The steps are those of
    ``system.run(duration, fps, ...)``: rk45 by default, or a fixed-step
    integrator with steps of at most ``dt`` (s). ``out`` must not exist yet
    (or be empty); ``force=True`` replaces a bake there. ``progress`` is
    called after each frame. Returns the bake, opened for reading."""
    if not isinstance(system, (ParticleSystem, FlowSystem)):
        raise InputError(
            f"bake_system takes a ParticleSystem or FlowSystem, got {type(system).__name__}"
        )
    out = Path(out)
    # checked before anything is written
    steps = frames(system, duration, fps, integrator=integrator, dt=dt, rtol=rtol, atol=atol)
    planned = frame_count(duration, fps)
    with BakeLock(out):
        writer._prepare_folder(out, force)
        geometry = geometry_of_system(system) if isinstance(system, ParticleSystem) else []
        manifest = _manifest(system, title, float(fps), planned, geometry)
        current = out / MANIFEST
        try:
            for sub in ("static", "frames"):
                (out / sub).mkdir(exist_ok=True)
            if isinstance(system, ParticleSystem):
                pairs = np.asarray(system.springs, dtype=np.int64).reshape(-1, 2)
                springs = np.asarray(system.ids, dtype=np.uint64)[pairs].reshape(-1, 2)
            else:
                springs = np.zeros((0, 2), dtype=np.uint64)
            static = {}
            for name, array in (("springs", springs), *mesh_arrays(geometry)):
                current = out / "static" / f"{name}.npy"
                static[name] = save_array(current, array)
            manifest["static"] = static
        except OSError as e:
            raise writer._write_error(out, "the static files", current, e) from None
        writer._save_manifest(out, manifest)
        _write_frames(out, manifest, system, steps, planned, progress, bool(geometry))
    return open_bake(out, verify=False)


def _write_frames(
    out: Path,
    manifest: dict[str, Any],
    system: ParticleSystem | FlowSystem,
    steps: Any,
    planned: int,
    progress: Callable[[Progress], None] | None,
    colliders: bool = False,
) -> None:
    """Writes each frame of ``steps`` (a :func:`motes.runner.frames`) as
    the writer of scenes does (with each collider's pose when ``colliders``),
    then the manifest with how it ended."""
    frame_writer = writer._Writer(out)
    start = time.perf_counter()
    status, error = "failed", None
    particle_steps = 0
    try:
        for frame in steps:
            particle_steps += frame.steps * system.n
            frame_writer.put(frame.index, frame.time, writer._state(system, colliders))
            if progress:
                progress(
                    Progress(
                        frame.index,
                        planned,
                        frame.time,
                        particle_steps,
                        time.perf_counter() - start,
                    )
                )
        status = "complete"
    except BaseException as e:
        status = "interrupted" if isinstance(e, KeyboardInterrupt) else "failed"
        error = e
    try:
        frame_writer.close()
    except BaseException as e:
        status = "failed" if status == "complete" else status
        error = error or e
    manifest["status"] = status
    manifest["frames"] = frame_writer.records
    try:
        writer._save_manifest(out, manifest)
    except BakeWriteError as e:
        error = error or e
    if error is not None:
        raise error


def bake(
    source: Scene | ParticleSystem | FlowSystem | str | os.PathLike[str],
    out: str | os.PathLike[str],
    duration: float | None = None,
    fps: float | None = None,
    *,
    force: bool = False,
    progress: Callable[[Progress], None] | None = None,
    integrator: str | None = None,
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    title: str | None = None,
    **scene_options: Any,
) -> Bake:
    """Bakes a scene or a system into the folder ``out``; returns the bake.

    - ``bake(scene, out)`` (a ``motes.Scene`` or a scene file): the scene's
      ``[simulation]`` gives the duration, frame rate and integrator (see
      :func:`motes.bakes.writer.bake`); an interrupted bake is resumed by
      :func:`motes.resume`.
    - ``bake(ps, out, duration, fps=60)`` (a ``ParticleSystem`` or
      ``FlowSystem`` built in Python): advances it ``duration`` (s) from its
      present time and writes a frame every ``1/fps`` s, with rk45 by
      default or ``integrator`` with steps of at most ``dt`` (s); see
      :func:`bake_system`.

    ``force=True`` replaces an existing bake; ``progress`` is called after
    each frame.
    """
    if isinstance(source, (ParticleSystem, FlowSystem)):
        if duration is None:
            raise InputError("bake(system, out, duration, fps): give the duration (s) to bake")
        if scene_options:
            raise InputError(
                f"bake(system, ...) got unexpected keyword arguments: {', '.join(scene_options)}"
            )
        return bake_system(
            source,
            out,
            duration,
            60.0 if fps is None else fps,
            integrator=integrator or "rk45",
            dt=dt,
            rtol=rtol,
            atol=atol,
            force=force,
            progress=progress,
            title=title or "motes",
        )
    given = {
        k: v
        for k, v in {
            "duration": duration,
            "fps": fps,
            "integrator": integrator,
            "dt": dt,
            "rtol": rtol,
            "atol": atol,
            "title": title,
        }.items()
        if v is not None
    }
    if given:
        raise InputError(
            f"bake(scene, out): {', '.join(given)} come from the scene's [simulation] "
            "(set them there, or build the system and bake it: bake(scene.build(), out, duration, fps))"
        )
    return writer.bake(source, out, force=force, progress=progress, **scene_options)
