"""Writing bakes: :func:`bake` runs a scene and writes a frame per output
time; :func:`resume` continues an interrupted bake from its last frame.

Frames are written by a thread of their own behind a short queue, each under
a temporary name renamed when whole; the manifest is replaced atomically and
kept fresh (at most once a second), so a run killed at any moment leaves a
bake that :func:`resume` finishes with the same bits.
"""

from __future__ import annotations

import os
import queue
import shutil
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motes import _motes
from motes._errors import BakeError, BakeWriteError, InputError, SceneError
from motes._motes import FlowSystem, ParticleSystem
from motes._sizes import human_bytes
from motes.bakes.colliders import geometry_of_scene, mesh_arrays, poses_of_system, records
from motes.bakes.files import read_json
from motes.bakes.format import (
    FORMAT,
    FORMAT_VERSION,
    MANIFEST,
    MANIFEST_LIMIT,
    frame_dir,
    new_manifest,
    read_manifest,
    save_array,
    write_json,
    write_json_atomic,
)
from motes.bakes.lock import BakeLock
from motes.bakes.reader import Bake, Frame, frame_records, open_bake
from motes.bakes.schema import ATTRIBUTE_NAME, record_sha256
from motes.runner import Progress, Runner
from motes.scene import Scene

__all__ = ["Progress", "bake", "check_out", "check_resumable", "resume"]


def _write_error(out: Path, what: str, path: Path, e: OSError) -> BakeWriteError:
    """The error of a write that failed (a full disk, a file size limit)."""
    return BakeWriteError(
        f"{path}: could not write {what} ({e.strerror or e}); the frames written before are "
        f"kept: `motes run --resume {out}` continues the bake once there is room"
    )


def _save_manifest(out: Path, manifest: dict[str, Any]) -> None:
    try:
        write_json_atomic(out / MANIFEST, manifest)
    except OSError as e:
        raise _write_error(out, "the manifest", out / MANIFEST, e) from None


class _Writer:
    """Writes frames on a thread of its own, so that the simulation goes on
    while a frame is hashed and written; at most ``depth`` frames wait."""

    def __init__(self, path: Path, depth: int = 3) -> None:
        self.path = path
        self.queue: queue.Queue[Any] = queue.Queue(maxsize=depth)
        self.error: BaseException | None = None
        self.records: list[dict[str, Any]] = []
        self.on_written: Callable[[dict[str, Any]], None] | None = None
        self.thread = threading.Thread(target=self._run, name="motes-bake-writer", daemon=True)
        self.thread.start()

    def put(self, index: int, t: float, snapshot: _Snapshot) -> None:
        if self.error is not None:
            raise self.error
        self.queue.put((index, t, snapshot))

    def _run(self) -> None:
        while True:
            item = self.queue.get()
            if item is None:
                return
            if self.error is not None:
                continue
            try:
                self.records.append(self._write(*item))
                if self.on_written:
                    self.on_written(self.records[-1])
            except BaseException as e:  # reported on the next put or at close
                self.error = e

    def _write(self, index: int, t: float, snapshot: _Snapshot) -> dict[str, Any]:
        final = self.path / frame_dir(index)
        tmp = final.with_name(f".{final.name}.partial")
        current = tmp
        try:
            if tmp.exists():
                shutil.rmtree(tmp)
            tmp.mkdir(parents=True)
            files = {}
            for name, a in snapshot.arrays.items():
                current = tmp / f"{name}.npy"
                files[name] = save_array(current, a)
            record: dict[str, Any] = {
                "index": index,
                "time": t,
                "particles": snapshot.particles,
                "next_id": snapshot.next_id,
                "files": files,
                "solver": snapshot.solver,
            }
            record["sha256"] = record_sha256(record)
            current = tmp / "frame.json"
            write_json(current, record)
            current = final
            os.rename(tmp, final)
        except OSError as e:
            raise _write_error(self.path, f"frame {index}", current, e) from None
        return record

    def close(self) -> None:
        self.queue.put(None)
        self.thread.join()
        if self.error is not None:
            raise self.error


@dataclass
class _Snapshot:
    """What a frame stores: its arrays by file key, n, the next id, the solver's carry."""

    arrays: dict[str, np.ndarray]
    particles: int
    next_id: int
    solver: dict[str, Any]


def _attribute_names(system: ParticleSystem) -> list[str]:
    names = system.attribute_names
    return list(names() if callable(names) else names)


def _attributes(system: ParticleSystem, state: Any) -> dict[str, np.ndarray]:
    """Every attribute of ``system`` by name: (n,) or (n, k) arrays, from the
    checkpoint where it has them (``State.attributes``), else from the system."""
    found = getattr(state, "attributes", None)
    if found is None:
        found = getattr(system, "attributes", None)
    if found is None:
        found = {name: system.attribute(name) for name in _attribute_names(system)}
    return dict(found)


def _state(system: ParticleSystem | FlowSystem, colliders: bool = False) -> _Snapshot:
    """What a frame stores of the system's checkpoint (``ParticleSystem.state()``):
    positions, velocities, ids, the next id, masses (inf: pinned), every
    attribute, the carried state if any, and rk45's next step; with
    ``colliders`` (format version 4, a scene with colliders), each
    collider's pose at the system's time, from the engine."""
    if isinstance(system, _motes.ParticleSystem):
        state = system.state()
        dtype = system.dtype
        arrays = {
            "positions": state.positions,
            "velocities": state.velocities,
            "ids": np.asarray(state.ids, dtype=np.uint64),
            "masses": np.where(state.pinned, np.inf, state.masses).astype(np.float64),
        }
        for name, values in _attributes(system, state).items():
            if not ATTRIBUTE_NAME.fullmatch(name):
                raise BakeError(
                    f"attribute {name!r}: a bake stores attributes named by a lowercase letter, "
                    "then up to 63 lowercase letters, digits or _; rename it"
                )
            arrays[f"attribute.{name}"] = np.asarray(values, dtype=dtype)
        carry = getattr(state, "carry", None)
        if carry is not None:
            arrays["carry"] = np.asarray(carry, dtype=np.float64).reshape(-1)
        if colliders:
            arrays["colliders"] = poses_of_system(system).rows()
        return _Snapshot(arrays, state.n, int(state.next_id), {"rk45_step": state.rk45_step})
    n = system.n
    arrays = {"positions": system.positions, "ids": np.arange(n, dtype=np.uint64)}
    return _Snapshot(arrays, n, n, {"rk45_step": system.rk45_step})


def _accepts(function: Any, keyword: str) -> bool:
    """Whether the built-in ``function`` takes the keyword argument ``keyword``."""
    return keyword in (getattr(function, "__text_signature__", None) or "")


def _restore(system: ParticleSystem | FlowSystem, frame: Frame) -> None:
    """Puts ``system`` (built from the bake's scene) in the state of ``frame``
    (a frame of format version 3): every particle alive in it with its id,
    mass, pin and attributes, the next id, the clock, rk45's step and the
    carried state. ``BakeError`` naming the frame if its arrays cannot be
    a state."""
    rk45_step = frame.record["solver"].get("rk45_step")
    if not isinstance(system, _motes.ParticleSystem):
        system.positions = np.array(frame.positions)
        system.time = frame.time
        system.rk45_step = rk45_step
        return
    ids = np.array(frame.ids)
    masses = frame.masses
    assert masses is not None and frame.velocities is not None
    pinned = np.isinf(masses)
    # a pinned particle's own mass (given back if it is unpinned) is not in
    # the frame: the scene's for the particles it made, else 1 kg
    scene_ids = system.ids
    at = np.searchsorted(scene_ids, ids).clip(0, max(len(scene_ids) - 1, 0))
    known = scene_ids[at] == ids if len(scene_ids) else np.zeros(len(ids), bool)
    masses = np.array(masses)
    masses[pinned] = np.where(known, system.masses[at] if len(scene_ids) else 1.0, 1.0)[pinned]
    attributes = {name: np.array(a) for name, a in frame.attributes.items()}
    carry = frame.carry
    kwargs: dict[str, Any] = {}
    if _accepts(_motes.State.from_arrays, "attributes"):
        kwargs["attributes"] = attributes
    if carry is not None:
        if not _accepts(_motes.State.from_arrays, "carry"):
            raise BakeError(f"{frame._where}: carry.npy: this motes has no carried state")
        kwargs["carry"] = np.array(carry)
    try:
        state = _motes.State.from_arrays(
            np.array(frame.positions),
            np.array(frame.velocities),
            masses,
            pinned=pinned,
            ids=ids.tolist(),
            next_id=frame.next_id,
            time=frame.time,
            rk45_step=rk45_step,
            dtype=str(system.dtype),
            **kwargs,
        )
        defaults = {} if "attributes" in kwargs else _defaults(system)
        system.set_state(state)
        if "attributes" not in kwargs:
            for name, values in attributes.items():
                if name not in _attribute_names(system):
                    system.add_attribute(name, defaults.get(name, 0.0))
                system.set_attribute(name, values)
    except InputError as e:
        raise BakeError(f"{frame._where}: its arrays are not a state to resume from: {e}") from None


def _defaults(system: ParticleSystem) -> dict[str, float]:
    """The value each attribute of ``system`` gives a particle added without
    one (read off a particle added and removed again; the state restored
    next replaces everything else)."""
    names = _attribute_names(system)
    if not names:
        return {}
    index = system.n
    system.add_particles(np.zeros((1, system.dim)))
    defaults = {}
    for name in names:
        value = np.asarray(system.attribute(name))[index]
        if value.ndim == 0:  # add_attribute takes one number
            defaults[name] = float(value)
    system.remove_particles([index])
    return defaults


def check_out(out: str | os.PathLike[str], scene: Scene, *, force: bool = False) -> None:
    """Raises ``BakeError`` if ``out`` cannot take a new bake of ``scene``:
    it exists (and ``force`` is not given, or it is not a bake), it cannot be
    written, its disk lacks the room, or another process is writing it."""
    out = Path(out)
    lock = BakeLock(out)
    lock.probe()
    try:
        _prepare_folder(out, force, dry=True)
        probe = out if out.exists() else next(p for p in out.absolute().parents if p.exists())
        _check_space(probe, scene, scene.simulation.frames)
    except (BakeError, OSError):
        # a writer that began meanwhile changes the folder under our feet: say
        # that it is there, rather than what it was in the middle of doing
        lock.probe()
        raise


def _is_bake(out: Path) -> bool:
    """Whether the folder ``out`` is a bake, as far as ``--force`` needs to
    know: its manifest is a regular file of JSON saying ``motes-bake`` (even
    if the bake is corrupted or of another format version)."""
    try:
        manifest = read_json(out, MANIFEST, MANIFEST_LIMIT)
    except (OSError, BakeError):
        return False
    return isinstance(manifest, dict) and manifest.get("format") == FORMAT


def _prepare_folder(out: Path, force: bool, dry: bool = False) -> None:
    if out.exists():
        if not out.is_dir():
            raise BakeError(f"{out}: exists and is not a folder")
        entries = [e for e in out.iterdir() if not e.name.startswith(".probe-")]
        if entries:
            if not force:
                raise BakeError(
                    f"{out}: the bake folder exists already; pass --force to replace it or "
                    "--resume to continue it"
                )
            if not _is_bake(out):
                raise BakeError(
                    f"{out}: exists and is not a bake; refusing to replace it (--force only "
                    "replaces bakes)"
                ) from None
            if not dry:
                shutil.rmtree(out)
    if dry:
        parent = next(p for p in out.absolute().parents if p.exists())
        if not parent.is_dir():
            raise BakeError(f"{out}: cannot be written ({parent} is not a folder)")
        if not os.access(out if out.exists() else parent, os.W_OK | os.X_OK):
            raise BakeError(f"{out}: cannot be written (permission denied)")
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise BakeError(f"{out}: cannot be written ({e.strerror})") from None


def _bytes_per_frame(scene: Scene) -> int:
    """The size of a frame of the scene's particles at the start (ids and
    masses included; attributes and births are not foreseen)."""
    width = 4 if scene.simulation.dtype == "float32" else 8
    arrays = 1 if scene.simulation.system == "flow" else 2
    ids_and_masses = 8 if scene.simulation.system == "flow" else 16
    per_particle = scene.dim * width * arrays + ids_and_masses
    return scene.n_particles * per_particle + 4096


def _check_space(out: Path, scene: Scene, frames: int) -> None:
    need = _bytes_per_frame(scene) * frames
    free = shutil.disk_usage(out).free
    if need > free:
        raise BakeError(
            f"{out}: the bake needs about {human_bytes(need)} ({frames} frames of "
            f"{human_bytes(_bytes_per_frame(scene))}); the disk has {human_bytes(free)} free"
        )


def _run(
    scene: Scene,
    out: Path,
    manifest: dict[str, Any],
    system: ParticleSystem | FlowSystem,
    first: int,
    records: list[dict[str, Any]],
    progress: Callable[[Progress], None] | None,
) -> None:
    sim = scene.simulation
    frames = sim.frames
    writer = _Writer(out)
    writer.records = list(records)
    last_manifest = [time.perf_counter()]

    def save_manifest(status: str) -> None:
        manifest["status"] = status
        manifest["frames"] = writer.records
        _save_manifest(out, manifest)

    def written(record: dict[str, Any]) -> None:
        # keep the manifest's list fresh, at most once a second
        now = time.perf_counter()
        if now - last_manifest[0] > 1.0:
            last_manifest[0] = now
            save_manifest("running")

    writer.on_written = written
    # a bake of format version 4 stores where its colliders are (one of
    # version 3, resumed, goes on without)
    with_colliders = bool(manifest.get("colliders"))
    runner = Runner.for_simulation(system, sim, frame=max(first - 1, 0))
    start = time.perf_counter()
    status = "failed"
    error: BaseException | None = None
    particle_steps = 0
    try:
        if first == 0:
            writer.put(0, system.time, _state(system, with_colliders))
            first = 1
            if progress:
                progress(Progress(0, frames, system.time, 0, time.perf_counter() - start))
        for k in range(first, frames):
            # the count at the frame's end stands for the whole frame's (it changes within)
            particle_steps += runner.to_frame(k) * system.n
            writer.put(k, system.time, _state(system, with_colliders))
            if progress:
                progress(
                    Progress(k, frames, system.time, particle_steps, time.perf_counter() - start)
                )
        status = "complete"
    except BaseException as e:
        status = "interrupted" if isinstance(e, KeyboardInterrupt) else "failed"
        error = e
    # the frames in the queue are written, then the manifest says how it ended;
    # the first error is the one raised (a full disk fails the manifest too)
    try:
        writer.close()
    except BaseException as e:
        status = "failed" if status == "complete" else status
        error = error or e
    try:
        save_manifest(status)
    except BakeWriteError as e:
        error = error or e
    if error is not None:
        raise error


def bake(
    scene: Scene | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    progress: Callable[[Progress], None] | None = None,
) -> Bake:
    """Runs ``scene`` and writes one frame per output time into the folder ``out``.

    ``out`` must not exist yet (or be empty); ``force=True`` replaces an
    existing bake. ``progress`` is called after each frame. Returns the
    bake, opened for reading. If the run is interrupted, the frames written
    so far stay readable and :func:`resume` continues it.
    """
    if not isinstance(scene, Scene):
        scene = Scene.load(scene)
    out = Path(out)
    with BakeLock(out):
        _prepare_folder(out, force)
        _check_space(out, scene, scene.simulation.frames)
        system = scene.build()
        manifest = new_manifest(scene, system)
        # the manifest comes first: a folder killed from here on is a bake, which
        # --resume finishes (or --force replaces)
        manifest["status"] = "starting"
        try:
            write_json_atomic(out / MANIFEST, manifest)
        except OSError as e:
            try:  # leave no folder that is not a bake: it was empty before us
                out.rmdir()
            except OSError:
                pass
            raise BakeWriteError(
                f"{out / MANIFEST}: could not write the manifest ({e.strerror or e}); nothing "
                "was written"
            ) from None
        _start(scene, out, manifest, system, progress)
    return open_bake(out, verify=False)


def _start(
    scene: Scene,
    out: Path,
    manifest: dict[str, Any],
    system: ParticleSystem | FlowSystem,
    progress: Callable[[Progress], None] | None,
) -> None:
    """Writes the static files and every frame, from frame 0."""
    if isinstance(system, _motes.ParticleSystem):
        # the scene's springs join particles by index; the bake names them by id
        springs = np.asarray(system.ids, dtype=np.uint64)[np.asarray(scene.springs())]
    else:
        springs = np.zeros((0, 2), dtype=np.uint64)
    current = out / "static"
    try:
        for sub in ("static", "frames"):
            (out / sub).mkdir(exist_ok=True)
        static = {}
        # a version-4 bake holds its triangle meshes' arrays (version 3, resumed, does not)
        meshes = mesh_arrays(geometry_of_scene(scene, system)) if "colliders" in manifest else []
        for name, array in (("springs", springs.reshape(-1, 2)), *meshes):
            current = out / "static" / f"{name}.npy"
            static[name] = save_array(current, array)
    except OSError as e:
        raise _write_error(out, "the static files", current, e) from None
    manifest["static"] = static
    manifest["status"] = "running"
    _save_manifest(out, manifest)
    _run(scene, out, manifest, system, 0, [], progress)


def _check_scene(out: Path, scene: Scene, manifest: dict[str, Any]) -> None:
    """The scene stored in the manifest must give the manifest's sizes."""
    sim = scene.simulation
    given: dict[str, Any] = {
        "system": sim.system,
        "dim": sim.dim,
        "dtype": sim.dtype if sim.system == "particles" else "float64",
        "particles": scene.n_particles,
        "fps": sim.fps,
        "frames_planned": sim.frames,
    }
    ramps = scene.ramps.to_json()
    if ramps or "ramps" in manifest:
        given["ramps"] = ramps
    if "colliders" in manifest:  # format version 4
        given["colliders"] = records(geometry_of_scene(scene))
    for key, value in given.items():
        if manifest.get(key) != value:
            raise BakeError(
                f"{out / MANIFEST}: {key}: {manifest.get(key)!r}, but the bake's scene gives "
                f"{value!r}"
            )


def _scene_of(out: Path, manifest: dict[str, Any]) -> Scene:
    try:
        scene = Bake(out, manifest, []).scene
    except SceneError as e:
        raise BakeError(
            f"{out / MANIFEST}: scene.text: the stored scene is not valid:\n{e}"
        ) from None
    _check_scene(out, scene, manifest)
    return scene


def _clean_leftovers(out: Path) -> None:
    """Removes what a killed or failed run leaves: a frame in flight, a
    temporary manifest."""
    if (out / "frames").is_dir() and not (out / "frames").is_symlink():
        for leftover in (out / "frames").glob(".*.partial"):
            shutil.rmtree(leftover)
    for tmp in out.glob(f".{MANIFEST}.tmp-*"):
        tmp.unlink(missing_ok=True)


def check_resumable(out: str | os.PathLike[str], manifest: dict[str, Any]) -> None:
    """Raises ``BakeError`` if the bake ``out`` of ``manifest`` is of a format
    that cannot be resumed: version 1, whose scene text and frame records
    (time, solver state) are covered by no checksum, so that a damaged one
    would be continued without a word (its arrays' sha256 are checked when
    it is read); version 2, whose frames lack the ids, masses and attributes
    that version 3 frames hold, so that its frames and the new ones would
    not be one format. Baking its scene again with ``--force`` gives a bake
    of the version this motes writes. A bake of version 3 is resumed as it
    is: the frames added are of version 3 too (without the colliders' poses
    that version 4 adds)."""
    version = manifest["format_version"]
    if version == 3:
        return  # resumed as it is: its new frames are of version 3 too
    if version == 2:
        raise BakeError(
            f"{out}: cannot be resumed: it is a bake of format version 2, whose frames hold no "
            f"ids, masses or attributes; this motes writes version {FORMAT_VERSION} and does not "
            "mix versions in one bake. Its frames still read and export. To finish it, bake its "
            f"scene again with `motes run SCENE --out {out} --force` (the scene is its "
            "manifest's scene.text)"
        )
    if version < 3:
        raise BakeError(
            f"{out}: cannot be resumed: it is a bake of format version {version}, whose scene "
            "text and frame records are not covered by checksums (a damaged one would go "
            "unnoticed). Its frames still read and export. To finish it, bake its scene again "
            f"with `motes run SCENE --out {out} --force` (the scene is its manifest's scene.text)"
        )


def resume(
    out: str | os.PathLike[str], *, progress: Callable[[Progress], None] | None = None
) -> Bake:
    """Continues an interrupted bake from its last complete frame.

    Every file is verified first; a corrupted one raises ``BakeError``
    naming its frame. The frames that follow are bitwise the same as those
    of a run that was never interrupted. Another process writing the same
    bake makes it raise ``BakeError`` at once, and so does a bake of format
    version 1 (see :func:`check_resumable`).
    """
    out = Path(out)
    # a clear error for what is not a bake or cannot be resumed, before any lock file
    check_resumable(out, read_manifest(out))
    with BakeLock(out):
        _resume(out, progress)
    return open_bake(out, verify=False)


def _resume(out: Path, progress: Callable[[Progress], None] | None) -> None:
    manifest = read_manifest(out)
    check_resumable(out, manifest)
    if manifest.get("status") == "starting" or not (out / frame_dir(0)).is_dir():
        # killed before its first frame: start it over from its own scene
        if manifest.get("motes_version") != _motes.__version__:
            raise BakeError(
                f"{out}: made by motes {manifest.get('motes_version')}, this is {_motes.__version__}"
            )
        frame_records(out, manifest, verify=False)  # no frame 1 without a frame 0
        scene = _scene_of(out, manifest)
        _clean_leftovers(out)
        _start(scene, out, manifest, scene.build(), progress)
        return
    existing = open_bake(out, verify=True)
    records = existing.records
    if manifest.get("motes_version") != _motes.__version__:
        raise BakeError(
            f"{out}: made by motes {manifest.get('motes_version')}, this is {_motes.__version__}; "
            "resuming across versions would not give the same bits"
        )
    scene = _scene_of(out, manifest)
    _clean_leftovers(out)
    system = scene.build()
    if records:  # else killed before frame 0: start from the scene
        _restore(system, existing[len(records) - 1])
    if len(records) < scene.simulation.frames:
        _run(scene, out, manifest, system, len(records), records, progress)
    elif manifest.get("status") != "complete":
        manifest["status"] = "complete"
        manifest["frames"] = records
        _save_manifest(out, manifest)
