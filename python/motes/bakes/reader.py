"""Reading bakes: :func:`open_bake` checks a bake folder and gives a
:class:`Bake`, whose :class:`Frame` objects read their arrays when asked,
memory mapped."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from motes._errors import BakeError
from motes.bakes.format import frame_dir, read_manifest, verify_file
from motes.scene import Scene

__all__ = ["Bake", "Frame", "open_bake"]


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
        array: np.ndarray = np.load(
            self.bake.path / frame_dir(self.index) / info["file"], mmap_mode="r"
        )
        return array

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
        springs: np.ndarray = np.load(self.path / "static" / "springs.npy")
        return springs

    @property
    def masses(self) -> np.ndarray:
        """(n,) masses (kg); pinned particles have inf."""
        masses: np.ndarray = np.load(self.path / "static" / "masses.npy")
        return masses

    @property
    def scene(self) -> Scene:
        """The scene the bake was made from."""
        s = self.manifest["scene"]
        parse = Scene.from_json if s["format"] == "json" else Scene.from_toml
        return parse(s["text"], source=s.get("source", "<bake>"))

    def __repr__(self) -> str:
        state = "complete" if self.complete else f"{self.manifest.get('status')}"
        return f"Bake({str(self.path)!r}, frames={len(self)}, particles={self.n}, {state})"


def frame_records(path: Path, manifest: dict[str, Any], verify: bool) -> list[dict[str, Any]]:
    """The complete frames 0..k, read from their frame.json (checked against
    the manifest's copy where it has one)."""
    known = {r["index"]: r for r in manifest.get("frames", [])}
    records = []
    index = 0
    while True:
        folder = path / frame_dir(index)
        if not folder.is_dir():
            if index in known:
                raise BakeError(f"{path}: frame {index} is missing ({frame_dir(index)})")
            break
        what = f"{path}: frame {index} ({frame_dir(index)})"
        try:
            record = json.loads((folder / "frame.json").read_text())
        except (OSError, ValueError):
            raise BakeError(f"{what}: frame.json is missing or corrupted") from None
        if record.get("index") != index or (index in known and known[index] != record):
            raise BakeError(f"{what}: frame.json does not match the manifest")
        if verify:
            for info in record["files"].values():
                verify_file(folder, info, what)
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
    manifest = read_manifest(p)
    if verify:
        for name, info in manifest["static"].items():
            verify_file(p / "static", info, f"{p}: static/{name}")
    return Bake(p, manifest, frame_records(p, manifest, verify))
