"""Bakes: a simulation written to disk frame by frame, readable without motes.

Layout of a bake folder (``format_version`` 1)::

    manifest.json              the scene as given, versions, sets, frames, checksums
    static/masses.npy          (n,) masses in kg (pinned particles: inf)
    static/springs.npy         (m, 2) int64 particle index pairs
    frames/000000/positions.npy    (n, dim) positions in m, the system's dtype
    frames/000000/velocities.npy   (n, dim) velocities in m/s (particle systems)
    frames/000000/frame.json       index, time, sha256 of each file, solver state
    frames/000001/...

Every ``.npy`` is a plain numpy array file (``numpy.load`` reads it, memory
mapped if asked). Each frame folder is written under a temporary name and
renamed when complete, so a run killed at any moment leaves only whole frames.
A frame holds the whole state (positions, velocities, clock and the rk45
step size): it is a checkpoint, and ``motes run --resume`` continues from
the last one, giving frames bitwise identical to a run never interrupted.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
import os
import queue
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motes import _motes
from motes._errors import BakeError
from motes.scene import Scene

__all__ = ["Bake", "Frame", "bake", "open_bake", "resume"]

FORMAT = "motes-bake"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
FRAME_DIGITS = 6


def _frame_dir(index: int) -> str:
    return f"frames/{index:0{FRAME_DIGITS}d}"


class _HashingFile:
    """A write-only file that hashes what passes through it."""

    def __init__(self, f: Any) -> None:
        self.f, self.sha = f, hashlib.sha256()

    def write(self, data: Any) -> int:
        self.sha.update(data)
        return self.f.write(data)


def _save(path: Path, array: np.ndarray) -> dict[str, Any]:
    """Writes ``array`` as a .npy file (numpy's own header writer, then the
    data without a copy) and returns its record with the file's sha256."""
    array = np.ascontiguousarray(array)
    with open(path, "wb") as f:
        h = _HashingFile(f)
        header = np.lib.format.header_data_from_array_1_0(array)
        np.lib.format.write_array_header_1_0(h, header)
        h.write(memoryview(array.reshape(-1)).cast("B") if array.size else b"")
    return {
        "file": path.name,
        "sha256": h.sha.hexdigest(),
        "shape": list(array.shape),
        "dtype": array.dtype.str,
    }


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 22):
            h.update(chunk)
    return h.hexdigest()


def _write_json_atomic(path: Path, data: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


# ---------------------------------------------------------------------------
# reading


@dataclass(frozen=True)
class Frame:
    """One frame of a bake. Arrays are read when first asked for, memory mapped."""

    bake: Bake
    index: int
    time: float
    """Simulated time (s)."""
    record: dict[str, Any]

    def _array(self, name: str) -> np.ndarray | None:
        info = self.record["files"].get(name)
        if info is None:
            return None
        return np.load(self.bake.path / _frame_dir(self.index) / info["file"], mmap_mode="r")

    @property
    def positions(self) -> np.ndarray:
        """(n, dim) positions (m), read-only and memory mapped."""
        a = self._array("positions")
        assert a is not None
        return a

    @property
    def velocities(self) -> np.ndarray | None:
        """(n, dim) velocities (m/s); None for flow systems, which have none."""
        return self._array("velocities")

    def __repr__(self) -> str:
        return f"Frame({self.index}, time={self.time:g})"


class Bake:
    """A bake folder opened for reading (see :func:`open_bake`)."""

    def __init__(self, path: Path, manifest: dict[str, Any], records: list[dict[str, Any]]) -> None:
        self.path = path
        self.manifest = manifest
        self._records = records

    def __len__(self) -> int:
        return len(self._records)

    def __getitem__(self, i: int) -> Frame:
        if not isinstance(i, (int, np.integer)) or isinstance(i, bool):
            raise TypeError(f"frame indices are integers, got {type(i).__name__}")
        n = len(self._records)
        if not -n <= i < n:
            raise IndexError(f"frame {i} is out of range: the bake has {n} frames")
        r = self._records[int(i) % n]
        return Frame(self, r["index"], r["time"], r)

    def __iter__(self) -> Iterator[Frame]:
        return (self[i] for i in range(len(self)))

    @property
    def times(self) -> np.ndarray:
        """(frames,) simulated time of each frame (s)."""
        return np.array([r["time"] for r in self._records], dtype=np.float64)

    @property
    def complete(self) -> bool:
        """Whether the run ended with every planned frame written."""
        return (
            self.manifest.get("status") == "complete"
            and len(self) == self.manifest["frames_planned"]
        )

    @property
    def dim(self) -> int:
        return int(self.manifest["dim"])

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.manifest["particles"])

    @property
    def sets(self) -> list[dict[str, Any]]:
        """The particle sets: name, start, count, particle_radius."""
        return list(self.manifest["sets"])

    @property
    def springs(self) -> np.ndarray:
        """(m, 2) particle index pairs of the springs."""
        return np.load(self.path / "static" / "springs.npy")

    @property
    def masses(self) -> np.ndarray:
        """(n,) masses (kg); pinned particles have inf."""
        return np.load(self.path / "static" / "masses.npy")

    @property
    def scene(self) -> Scene:
        """The scene the bake was made from."""
        s = self.manifest["scene"]
        parse = Scene.from_json if s["format"] == "json" else Scene.from_toml
        return parse(s["text"], source=s.get("source", "<bake>"))

    def __repr__(self) -> str:
        state = "complete" if self.complete else f"{self.manifest.get('status')}"
        return f"Bake({str(self.path)!r}, frames={len(self)}, particles={self.n}, {state})"


def _read_manifest(path: Path) -> dict[str, Any]:
    if not path.exists():
        raise BakeError(f"{path}: no such bake folder")
    if not path.is_dir():
        raise BakeError(f"{path}: not a folder (a bake is a folder with a {MANIFEST})")
    try:
        manifest = json.loads((path / MANIFEST).read_text())
    except FileNotFoundError:
        raise BakeError(f"{path}: not a bake (no {MANIFEST})") from None
    except (OSError, ValueError) as e:
        raise BakeError(f"{path / MANIFEST}: unreadable or corrupted ({e})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise BakeError(f"{path / MANIFEST}: not a motes bake manifest")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise BakeError(
            f"{path}: bake format version {manifest.get('format_version')}; this motes reads "
            f"version {FORMAT_VERSION}"
        )
    return manifest


def _verify_file(folder: Path, info: dict[str, Any], what: str) -> None:
    f = folder / info["file"]
    if not f.exists():
        raise BakeError(f"{what}: {f.name} is missing")
    if _sha256(f) != info["sha256"]:
        raise BakeError(f"{what}: {f.name} is corrupted (its sha256 does not match the record)")


def _frame_records(path: Path, manifest: dict[str, Any], verify: bool) -> list[dict[str, Any]]:
    """The complete frames 0..k, read from their frame.json (checked against
    the manifest's copy where it has one)."""
    known = {r["index"]: r for r in manifest.get("frames", [])}
    records = []
    index = 0
    while True:
        folder = path / _frame_dir(index)
        if not folder.is_dir():
            if index in known:
                raise BakeError(f"{path}: frame {index} is missing ({_frame_dir(index)})")
            break
        what = f"{path}: frame {index} ({_frame_dir(index)})"
        try:
            record = json.loads((folder / "frame.json").read_text())
        except (OSError, ValueError):
            raise BakeError(f"{what}: frame.json is missing or corrupted") from None
        if record.get("index") != index or (index in known and known[index] != record):
            raise BakeError(f"{what}: frame.json does not match the manifest")
        if verify:
            for info in record["files"].values():
                _verify_file(folder, info, what)
        records.append(record)
        index += 1
    return records


def open_bake(path: str | os.PathLike[str], *, verify: bool = True) -> Bake:
    """Opens a bake folder for reading.

    With ``verify`` (the default) every file's sha256 is checked against its
    record first, and a corrupted or truncated frame raises ``BakeError``
    naming it. Frames written by a run that was killed are all readable.
    """
    p = Path(path)
    manifest = _read_manifest(p)
    if verify:
        for name, info in manifest["static"].items():
            _verify_file(p / "static", info, f"{p}: static/{name}")
    return Bake(p, manifest, _frame_records(p, manifest, verify))


# ---------------------------------------------------------------------------
# writing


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

    def put(
        self, index: int, t: float, arrays: dict[str, np.ndarray], solver: dict[str, Any]
    ) -> None:
        if self.error is not None:
            raise self.error
        self.queue.put((index, t, arrays, solver))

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

    def _write(
        self, index: int, t: float, arrays: dict[str, np.ndarray], solver: dict[str, Any]
    ) -> dict[str, Any]:
        final = self.path / _frame_dir(index)
        tmp = final.with_name(f".{final.name}.partial")
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        files = {name: _save(tmp / f"{name}.npy", a) for name, a in arrays.items()}
        record = {"index": index, "time": t, "files": files, "solver": solver}
        with open(tmp / "frame.json", "w") as f:
            json.dump(record, f, indent=1)
        os.rename(tmp, final)
        return record

    def close(self) -> None:
        self.queue.put(None)
        self.thread.join()
        if self.error is not None:
            raise self.error


def _state(system: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    arrays = {"positions": system.positions}
    if isinstance(system, _motes.ParticleSystem):
        arrays["velocities"] = system.velocities
    return arrays, {"rk45_step": system.rk45_step}


def check_out(out: str | os.PathLike[str], scene: Scene, *, force: bool = False) -> None:
    """Raises ``BakeError`` if ``out`` cannot take a new bake of ``scene``:
    it exists (and ``force`` is not given, or it is not a bake), it cannot be
    written, or its disk lacks the room."""
    out = Path(out)
    _prepare_folder(out, force, dry=True)
    probe = out if out.exists() else next(p for p in out.absolute().parents if p.exists())
    _check_space(probe, scene, scene.simulation.frames)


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
            try:
                _read_manifest(out)
            except BakeError:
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
    width = 4 if scene.simulation.dtype == "float32" else 8
    arrays = 1 if scene.simulation.system == "flow" else 2
    return scene.n_particles * scene.dim * width * arrays + 2048


def _check_space(out: Path, scene: Scene, frames: int) -> None:
    need = _bytes_per_frame(scene) * frames
    free = shutil.disk_usage(out).free
    if need > free:
        from motes._sizes import human_bytes as _bytes

        raise BakeError(
            f"{out}: the bake needs about {_bytes(need)} ({frames} frames of "
            f"{_bytes(_bytes_per_frame(scene))}); the disk has {_bytes(free)} free"
        )


@dataclass
class Progress:
    """What a bake reports after each frame (to a progress bar)."""

    frame: int
    frames: int
    time: float
    particle_steps: int
    wall: float


def _run(
    scene: Scene,
    out: Path,
    manifest: dict[str, Any],
    system: Any,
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
        _write_json_atomic(out / MANIFEST, manifest)

    def written(record: dict[str, Any]) -> None:
        # keep the manifest's list fresh, at most once a second
        now = time.perf_counter()
        if now - last_manifest[0] > 1.0:
            last_manifest[0] = now
            save_manifest("running")

    writer.on_written = written
    n = scene.n_particles
    start = time.perf_counter()
    steps_done = 0
    status = "failed"
    try:
        if first == 0:
            arrays, solver = _state(system)
            writer.put(0, system.time, arrays, solver)
            first = 1
            if progress:
                progress(Progress(0, frames, system.time, 0, time.perf_counter() - start))
        for k in range(first, frames):
            target = k / sim.fps
            duration = target - system.time
            if duration > 0:
                if sim.integrator == "rk45":
                    stats = system.advance(duration, "rk45", rtol=sim.rtol, atol=sim.atol)
                    steps = stats.steps_accepted + stats.steps_rejected
                else:
                    system.advance(duration, sim.integrator, dt=sim.dt)
                    steps = max(1, math.ceil(duration / sim.dt - 1e-9))
                steps_done += steps
            arrays, solver = _state(system)
            writer.put(k, system.time, arrays, solver)
            if progress:
                progress(
                    Progress(k, frames, system.time, steps_done * n, time.perf_counter() - start)
                )
        status = "complete"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        try:
            writer.close()
        finally:
            save_manifest(status)


def _new_manifest(scene: Scene, system: Any) -> dict[str, Any]:
    sim = scene.simulation
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "motes_version": _motes.__version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "scene": {"format": scene.format, "source": scene.source, "text": scene.text},
        "system": sim.system,
        "dim": sim.dim,
        "dtype": sim.dtype if sim.system == "particles" else "float64",
        "particles": scene.n_particles,
        "sets": [
            {
                "name": s.name,
                "start": s.start,
                "count": s.count,
                "particle_radius": s.particle_radius,
            }
            for s in scene.layout()
        ],
        "fps": sim.fps,
        "frames_planned": sim.frames,
        "static": {},
        "status": "running",
        "frames": [],
    }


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
    _prepare_folder(out, force)
    _check_space(out, scene, scene.simulation.frames)
    system = scene.build()
    manifest = _new_manifest(scene, system)
    # the manifest comes first: a folder killed from here on is a bake, which
    # --resume finishes (or --force replaces)
    manifest["status"] = "starting"
    _write_json_atomic(out / MANIFEST, manifest)
    _start(scene, out, manifest, system, progress)
    return open_bake(out, verify=False)


def _start(
    scene: Scene,
    out: Path,
    manifest: dict[str, Any],
    system: Any,
    progress: Callable[[Progress], None] | None,
) -> None:
    """Writes the static files and every frame, from frame 0."""
    for sub in ("static", "frames"):
        (out / sub).mkdir(exist_ok=True)
    if isinstance(system, _motes.ParticleSystem):
        masses = np.where(system.pinned, np.inf, system.masses)
    else:
        masses = np.zeros(scene.n_particles)
    manifest["static"] = {
        "masses": _save(out / "static" / "masses.npy", masses),
        "springs": _save(out / "static" / "springs.npy", scene.springs()),
    }
    manifest["status"] = "running"
    _write_json_atomic(out / MANIFEST, manifest)
    _run(scene, out, manifest, system, 0, [], progress)


def resume(
    out: str | os.PathLike[str], *, progress: Callable[[Progress], None] | None = None
) -> Bake:
    """Continues an interrupted bake from its last complete frame.

    Every file is verified first; a corrupted one raises ``BakeError``
    naming its frame. The frames that follow are bitwise the same as those
    of a run that was never interrupted.
    """
    out = Path(out)
    manifest = _read_manifest(out)
    if manifest.get("status") == "starting" or not (out / _frame_dir(0)).is_dir():
        # killed before its first frame: start it over from its own scene
        if manifest.get("motes_version") != _motes.__version__:
            raise BakeError(
                f"{out}: made by motes {manifest.get('motes_version')}, this is {_motes.__version__}"
            )
        for leftover in (out / "frames").glob(".*.partial") if (out / "frames").is_dir() else ():
            shutil.rmtree(leftover)
        scene = Bake(out, manifest, []).scene
        _start(scene, out, manifest, scene.build(), progress)
        return open_bake(out, verify=False)
    existing = open_bake(out, verify=True)
    scene = existing.scene
    records = existing._records
    if manifest.get("motes_version") != _motes.__version__:
        raise BakeError(
            f"{out}: made by motes {manifest.get('motes_version')}, this is {_motes.__version__}; "
            "resuming across versions would not give the same bits"
        )
    for leftover in (out / "frames").glob(".*.partial"):
        shutil.rmtree(leftover)
    system = scene.build()
    if records:  # else killed before frame 0: start from the scene
        last = existing[len(records) - 1]
        system.positions = np.array(last.positions)
        if last.velocities is not None:
            system.velocities = np.array(last.velocities)
        system.time = last.time
        system.rk45_step = last.record["solver"].get("rk45_step")
    if len(records) < scene.simulation.frames:
        _run(scene, out, manifest, system, len(records), records, progress)
    elif manifest.get("status") != "complete":
        manifest["status"] = "complete"
        manifest["frames"] = records
        _write_json_atomic(out / MANIFEST, manifest)
    return open_bake(out, verify=False)
