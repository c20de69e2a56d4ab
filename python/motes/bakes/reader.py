"""Reading bakes: :func:`open_bake` checks a bake folder and gives a
:class:`Bake`, whose :class:`Frame` objects read their arrays when asked,
memory mapped."""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motes._errors import BakeError
from motes.bakes.colliders import (
    ColliderGeometry,
    ColliderPoses,
    geometry_of_scene,
    poses_of_scene,
    static_key,
)
from motes.bakes.files import read_array, read_json
from motes.bakes.format import FRAME_JSON_LIMIT, frame_dir, read_manifest, verify_file
from motes.bakes.schema import attribute_name, check_arrays, check_frame_record
from motes.ramps import Ramps
from motes.scene import Scene

__all__ = ["NO_SCENE", "Bake", "Frame", "open_bake"]

NO_SCENE = "<ParticleSystem built in Python>"
"""The manifest's ``scene.source`` of a bake of a system built in code
(``motes.bake(ps, ...)``), which has no scene."""


@dataclass(frozen=True)
class Frame:
    """One frame of a bake. Arrays are read when first asked for, memory mapped.

    In a bake of format version 3 each frame has its own n (particles are
    born and die between frames) and its own ids; in versions 1 and 2 every
    frame has the manifest's n and the ids 0..n-1, and no attributes.
    """

    bake: Bake
    index: int
    time: float
    """Simulated time (s)."""
    record: dict[str, Any]

    @property
    def _where(self) -> str:
        return f"{self.bake.path}: frame {self.index} ({frame_dir(self.index)})"

    def _array(self, name: str) -> np.ndarray | None:
        info = self.record["files"].get(name)
        if info is None:
            return None
        where = self._where
        try:
            return read_array(
                self.bake.path,
                f"{frame_dir(self.index)}/{info['file']}",
                tuple(info["shape"]),
                info["dtype"],
                mmap=True,
                label=f"{where}: {info['file']}",
            )
        except FileNotFoundError:
            raise BakeError(f"{where}: {info['file']} is missing") from None

    @property
    def n(self) -> int:
        """Number of particles alive in this frame."""
        return int(self.record.get("particles", self.bake.n))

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

    @property
    def ids(self) -> np.ndarray:
        """(n,) uint64 the particles' ids, ascending: a particle keeps its id
        from birth to death, and no id is given twice. Versions 1 and 2:
        0..n-1. ``BakeError`` if the file's ids are not ascending and unique."""
        ids = self._array("ids")
        if ids is None:
            return np.arange(self.n, dtype=np.uint64)
        check_arrays(self._where, self.record, {"ids": ids})
        return ids

    @property
    def next_id(self) -> int:
        """The id the next particle born gets (above every id so far)."""
        return int(self.record.get("next_id", self.n))

    @property
    def masses(self) -> np.ndarray | None:
        """(n,) float64 masses (kg), inf for pinned particles; None for flow
        systems. Versions 1 and 2: the bake's ``static/masses.npy``."""
        if self.bake.manifest["system"] != "particles":
            return None
        if self.bake.version < 3:
            return self.bake._static("masses")
        masses = self._array("masses")
        check_arrays(self._where, self.record, {"masses": masses})  # type: ignore[dict-item]
        return masses

    @property
    def attributes(self) -> dict[str, np.ndarray]:
        """Each attribute's values in this frame, by name: (n,), or (n, k)
        for an attribute of k components; memory mapped. Empty for versions
        1 and 2, which store none."""
        out = {}
        for key in self.record["files"]:
            name = attribute_name(key)
            if name is not None:
                a = self._array(key)
                assert a is not None
                out[name] = a
        return out

    @property
    def ages(self) -> np.ndarray | None:
        """(n,) each particle's age (s): the attribute ``age``; None without it."""
        return self.attributes.get("age")

    @property
    def carry(self) -> np.ndarray | None:
        """(c,) float64 what the system carries from step to step besides
        its particles (emitters' fractional births), or None."""
        return self._array("carry")

    @property
    def collider_poses(self) -> ColliderPoses:
        """Where each collider is at this frame's time (see
        :meth:`Bake.collider_poses`)."""
        return self.bake.collider_poses(self.index)

    @property
    def springs(self) -> np.ndarray:
        """(m, 2) int64 index pairs into this frame's arrays: the bake's
        springs whose ends are both alive in this frame, in the bake's order."""
        pairs = self.bake.spring_ids
        ids = self.ids
        if not len(pairs):
            return np.zeros((0, 2), dtype=np.int64)
        at = np.searchsorted(ids, pairs).clip(0, max(len(ids) - 1, 0))
        alive = (ids[at] == pairs).all(axis=1) if len(ids) else np.zeros(len(pairs), bool)
        out: np.ndarray = at[alive].astype(np.int64)
        return out

    def __repr__(self) -> str:
        return f"Frame({self.index}, time={self.time:g}, n={self.n})"

    def _repr_png_(self) -> bytes | None:
        """A notebook's picture of the frame: a static scatter drawn by
        matplotlib as ``motes render`` draws it (None without matplotlib)."""
        from motes._draw import frame_png

        return frame_png(self)


class Bake:
    """A bake folder opened for reading (see :func:`open_bake`)."""

    def __init__(self, path: Path, manifest: dict[str, Any], records: list[dict[str, Any]]) -> None:
        self.path = path
        self.manifest = manifest
        self._records = records
        self._scene_poses: list[ColliderPoses] | None = None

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
    def records(self) -> list[dict[str, Any]]:
        """The ``frame.json`` record of each frame (index, time, files, solver state)."""
        return list(self._records)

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
    def version(self) -> int:
        """The bake's ``format_version``: 1 to 4."""
        return int(self.manifest["format_version"])

    @property
    def n(self) -> int:
        """Number of particles at frame 0 (each frame's is ``frame.n``:
        in a bake of format version 3 particles are born and die)."""
        return int(self.manifest["particles"])

    @property
    def sets(self) -> list[dict[str, Any]]:
        """The particle sets: name, start, count, particle_radius."""
        return list(self.manifest["sets"])

    def _static(self, name: str) -> np.ndarray:
        info = self.manifest["static"].get(name)
        if info is None:
            raise BakeError(f"{self.path}: has no static files yet (killed as it started)")
        try:
            return read_array(
                self.path,
                f"static/{info['file']}",
                tuple(info["shape"]),
                info["dtype"],
                label=f"{self.path}: static/{info['file']}",
            )
        except FileNotFoundError:
            raise BakeError(f"{self.path}: static/{info['file']} is missing") from None

    @property
    def spring_ids(self) -> np.ndarray:
        """(m, 2) uint64 the springs' ends as particle ids (versions 1 and 2
        store index pairs, which are the ids there)."""
        pairs = self._static("springs")
        return pairs if self.version >= 3 else pairs.astype(np.uint64)

    @property
    def springs(self) -> np.ndarray:
        """(m, 2) int64 particle index pairs of the springs at frame 0 (each
        frame's are ``frame.springs``)."""
        if self.version < 3:
            return self._static("springs")
        if len(self):
            return self[0].springs
        return self.spring_ids.astype(np.int64)  # frame 0's ids are 0..n-1

    @property
    def masses(self) -> np.ndarray:
        """(n,) masses (kg) at frame 0; pinned particles have inf (each
        frame's are ``frame.masses``). Flow bakes: zeros."""
        if self.version < 3:
            return self._static("masses")
        if self.manifest["system"] != "particles" or not len(self):
            return np.zeros(self.n)
        masses = self[0].masses
        assert masses is not None
        return masses

    @property
    def ramps(self) -> Ramps:
        """The ramps the bake is drawn with (colour and size over normalised
        age; empty for a bake without, and for versions 1 and 2)."""
        return Ramps.from_json(self.manifest.get("ramps"))

    def _stored_meshes(self) -> dict[int, tuple[np.ndarray, np.ndarray]] | None:
        """Version 4: the arrays of each triangle mesh collider, by index
        (None when the static files are not written yet, or before version 4)."""
        colliders = self.manifest.get("colliders")
        if colliders is None:
            return None
        static = self.manifest["static"]
        out = {}
        for i, c in enumerate(colliders):
            if c["type"] != "triangle_mesh":
                continue
            keys = static_key(i, "vertices"), static_key(i, "triangles")
            if not all(k in static for k in keys):
                return None  # killed before its static files: read the files again
            out[i] = (self._static(keys[0]), self._static(keys[1]))
        return out

    @property
    def has_scene(self) -> bool:
        """Whether the bake was made from a scene (not from a system built
        in Python, ``motes.bake(ps, ...)``)."""
        s = self.manifest.get("scene")
        return isinstance(s, dict) and bool(s) and s.get("source") != NO_SCENE

    @property
    def scene(self) -> Scene:
        """The scene the bake was made from. Its mesh files are the bake's
        own copies (format version 4); before, they are read beside the
        scene the bake was made from. ``BakeError`` for a bake of a system
        built in Python (``motes.bake(ps, ...)``), which has none."""
        s = self.manifest["scene"]
        if not self.has_scene:
            raise BakeError(
                f"{self.path}: was baked from a system built in Python (motes.bake(ps, ...)): "
                "it has no scene"
            )
        parse = Scene.from_json if s["format"] == "json" else Scene.from_toml
        source = s.get("source", "<bake>")
        if not isinstance(source, str):
            source = "<bake>"
        folder = None if source.startswith("<") else Path(source).parent
        stored = self._stored_meshes()
        if stored is not None:
            folder = None  # every mesh is in the bake: no file is read
        return parse(s["text"], source=source, folder=folder, meshes=stored)

    @property
    def colliders(self) -> list[ColliderGeometry]:
        """Every collider of the bake's scene, in its order, as it is given
        (see :mod:`motes.bakes.colliders`): type, name, the shape's keys, a
        triangle mesh's vertices and triangles, and the origin its motion
        turns it about. Version 4 stores them (a bake of a system built in
        Python, those the system held); before, they come from the scene
        (``SceneError`` if a mesh file it names is gone). Flow bakes have
        none."""
        records = self.manifest.get("colliders")
        if records is None:
            if self.manifest["system"] != "particles" or not self.has_scene:
                return []  # before version 4, a system built in code stored none
            return geometry_of_scene(self.scene)
        stored = self._stored_meshes() or {}
        out = []
        for i, c in enumerate(records):
            vertices, triangles = stored.get(i, (None, None))
            out.append(
                ColliderGeometry(
                    i,
                    c["name"],
                    c["type"],
                    np.asarray(c["origin"], dtype=np.float64),
                    dict(c["shape"]),
                    None if vertices is None else np.asarray(vertices),
                    None if triangles is None else np.asarray(triangles),
                )
            )
        return out

    def collider_poses(self, frame: int) -> ColliderPoses:
        """Where each collider is at frame ``frame``'s time: ``positions``
        (k, 3, m) of their origins and ``rotations`` (k, 4, unit quaternions
        w, x, y, z) from the shape as given; a point y of collider i as
        given is at ``positions[i] + R(rotations[i]) (y − origin)``
        (:meth:`ColliderPoses.place`). Version 4 stores them, as the engine
        placed the colliders while it ran; before, the engine computes them
        from the scene's motions, the same function of time."""
        f = self[frame]
        rows = f._array("colliders")
        if rows is not None:
            return ColliderPoses.from_rows(rows)
        if (
            self.manifest.get("colliders") is not None
            or self.manifest["system"] != "particles"
            or not self.has_scene
        ):
            return ColliderPoses(np.zeros((0, 3)), np.zeros((0, 4)))  # a bake without colliders
        if self._scene_poses is None:
            self._scene_poses = poses_of_scene(self.scene, self.times)
        return self._scene_poses[int(frame) % len(self)]

    def __repr__(self) -> str:
        state = "complete" if self.complete else f"{self.manifest.get('status')}"
        return f"Bake({str(self.path)!r}, frames={len(self)}, particles={self.n}, {state})"


_FRAME_NAME = re.compile(r"[0-9]{6}")


def _frame_folders(path: Path) -> list[int]:
    """The indices of the frame folders in ``path/frames`` (their names are
    six digits); ``BakeError`` if one is a link or not a folder."""
    frames = path / "frames"
    try:
        st = os.lstat(frames)
    except FileNotFoundError:
        return []
    if not stat.S_ISDIR(st.st_mode):
        raise BakeError(f"{frames}: is not a folder (a link or a file)")
    indices = []
    with os.scandir(frames) as entries:
        for e in entries:
            if not _FRAME_NAME.fullmatch(e.name):
                continue  # the .NNNNNN.partial of a frame in flight, or not ours
            if not e.is_dir(follow_symlinks=False):
                raise BakeError(
                    f"{path}: {frame_dir(int(e.name))} is not a folder (a link or a file)"
                )
            indices.append(int(e.name))
    return sorted(indices)


def frame_records(path: Path, manifest: dict[str, Any], verify: bool) -> list[dict[str, Any]]:
    """The complete frames 0..k, read from their frame.json, each checked
    against the schema, its own checksum and the manifest's copy where it
    has one. Frames must be consecutive from 0 and no more than planned."""
    known = manifest["frames"]
    on_disk = _frame_folders(path)
    for index in range(len(known)):
        if index >= len(on_disk) or on_disk[index] != index:
            raise BakeError(f"{path}: frame {index} is missing ({frame_dir(index)})")
    for k, index in enumerate(on_disk):
        if index != k:
            raise BakeError(
                f"{path}: frame {k} is missing ({frame_dir(k)}) but frame {index} is there: "
                "the frames are not consecutive"
            )
    if len(on_disk) > manifest["frames_planned"]:
        raise BakeError(
            f"{path}: {frame_dir(len(on_disk) - 1)}: {len(on_disk)} frames, more than "
            f"frames_planned ({manifest['frames_planned']})"
        )
    records = []
    for index in on_disk:
        what = f"{path}: frame {index} ({frame_dir(index)})"
        try:
            record = read_json(
                path,
                f"{frame_dir(index)}/frame.json",
                FRAME_JSON_LIMIT,
                label=f"{what}: frame.json",
            )
        except FileNotFoundError:
            raise BakeError(f"{what}: frame.json is missing") from None
        check_frame_record(f"{what}: frame.json", record, index, manifest)
        if index < len(known) and known[index] != record:
            raise BakeError(f"{what}: frame.json does not match the manifest")
        if verify:
            for info in record["files"].values():
                verify_file(path, frame_dir(index), info, what)
            if manifest["format_version"] >= 3:
                frame = Frame(Bake(path, manifest, []), index, record["time"], record)
                _ = frame.ids, frame.masses  # what they hold is checked as they are read
        records.append(record)
    return records


def open_bake(path: str | os.PathLike[str], *, verify: bool = True) -> Bake:
    """Opens a bake folder for reading.

    With ``verify`` (the default) every file's sha256 is checked against its
    record first, and a corrupted or truncated frame raises ``BakeError``
    naming it, and so do ids that are not ascending and unique, or masses
    that are not positive. Frames written by a run that was killed are all
    readable. Bakes of format versions 1 and 2 open too (version 1 with
    every check but the checksums of the header and the frame records,
    which it lacks).
    """
    p = Path(path)
    manifest = read_manifest(p)
    if verify:
        for info in manifest["static"].values():
            verify_file(p, "static", info, f"{p}: static")
    return Bake(p, manifest, frame_records(p, manifest, verify))
