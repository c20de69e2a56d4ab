"""Opening a bake of format version 3 (frames of changing n) for the viewer.

Until :func:`motes.bakes.reader.open_bake` reads version 3, this module reads
what the viewer needs of one, in the layout of ``docs/bakes.md``: the
manifest (``particles`` is the count at frame 0; ``static/springs.npy``
holds the springs' ends as uint64 ids; no ``static/masses.npy``) and each
frame's ``frame.json`` (which gains ``particles``, its n, and lists every
file: ``positions.npy``, ``velocities.npy``, ``ids.npy``, ``masses.npy``,
``attribute.NAME.npy``). The frame files themselves are read, checked
against their records, by :class:`motes.viewer.verified.VerifiedArrays`,
as those of every version are. Every file is opened through
:func:`motes.bakes.files.open_in` (no link, no special file).

:func:`open_for_view` opens versions 1 and 2 with ``open_bake`` and version
3 here; :class:`LivingBake` has the members of ``Bake`` that
:class:`~motes.viewer.session.BakeSession` uses, so that once ``open_bake``
reads version 3 this module goes away.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
)

from motes._errors import BakeError
from motes.bakes.files import read_array, read_json
from motes.bakes.format import FORMAT, FRAME_JSON_LIMIT, MANIFEST, MANIFEST_LIMIT, frame_dir
from motes.bakes.reader import Bake, open_bake
from motes.bakes.schema import header_sha256, record_sha256
from motes.scene import Scene

__all__ = ["LivingBake", "open_for_view"]

_LOOSE = ConfigDict(strict=True, extra="allow")  # the keys read here, of these types
_Count = Annotated[StrictInt, Field(ge=0)]
_Finite = Annotated[StrictFloat | StrictInt, Field(allow_inf_nan=False)]


class _File(BaseModel):
    model_config = _LOOSE
    file: Annotated[StrictStr, Field(pattern=r"^[a-z][a-z0-9_.]{0,80}\.npy$")]
    sha256: Annotated[StrictStr, Field(pattern=r"^[0-9a-f]{64}$")]
    shape: list[_Count]
    dtype: StrictStr


class _Record(BaseModel):
    model_config = _LOOSE
    index: _Count
    time: _Finite
    particles: _Count
    files: dict[StrictStr, _File]


class _Set(BaseModel):
    model_config = _LOOSE
    name: StrictStr
    start: _Count
    count: _Count
    particle_radius: Annotated[_Finite, Field(ge=0)] | None


class _Scene(BaseModel):
    model_config = _LOOSE
    format: Literal["toml", "json"]
    text: StrictStr


class _Manifest(BaseModel):
    model_config = _LOOSE
    format: Literal["motes-bake"]
    format_version: Literal[3]
    system: Literal["particles", "flow"]
    dim: Annotated[StrictInt, Field(ge=2, le=3)]
    dtype: Literal["float32", "float64"]
    particles: _Count
    sets: list[_Set]
    fps: Annotated[_Finite, Field(gt=0)]
    frames_planned: Annotated[StrictInt, Field(ge=1)]
    scene: _Scene
    static: dict[StrictStr, _File]
    frames: list[_Record]


def _checked(model: type[BaseModel], data: Any, where: str) -> None:
    try:
        model.model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        key = ".".join(str(p) for p in err["loc"]) or "(top level)"
        raise BakeError(f"{where}: {key}: {err['msg']}") from None


@dataclass(frozen=True)
class LivingFrame:
    """One frame of a version-3 bake: its place, time (s) and record."""

    index: int
    time: float
    record: dict[str, Any]


class LivingBake:
    """A bake of format version 3, opened for the viewer (see the module's text)."""

    def __init__(self, path: Path, manifest: dict[str, Any], records: list[dict[str, Any]]):
        self.path = path
        self.manifest = manifest
        self.records = records

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, i: int) -> LivingFrame:
        r = self.records[i]
        return LivingFrame(r["index"], r["time"], r)

    @property
    def times(self) -> np.ndarray:
        """(frames,) simulated time of each frame (s)."""
        return np.array([r["time"] for r in self.records], dtype=np.float64)

    @property
    def dim(self) -> int:
        return int(self.manifest["dim"])

    @property
    def n(self) -> int:
        """Particles at frame 0."""
        return int(self.manifest["particles"])

    @property
    def sets(self) -> list[dict[str, Any]]:
        return list(self.manifest["sets"])

    @property
    def springs(self) -> np.ndarray:
        """(m, 2) uint64: the ids of each spring's ends."""
        where = f"{self.path}: static"
        found = [i for i in self.manifest["static"].values() if i["file"] == "springs.npy"]
        info = found[0] if found else None
        if info is None:
            return np.zeros((0, 2), dtype=np.uint64)
        if info["dtype"] != "<u8" or len(info["shape"]) != 2 or info["shape"][1] != 2:
            raise BakeError(f"{where}.springs: {info['dtype']} {info['shape']}, not uint64 (m, 2)")
        try:
            return read_array(
                self.path,
                f"static/{info['file']}",
                tuple(info["shape"]),
                info["dtype"],
                sha256=info["sha256"],
                label=f"{where}/{info['file']}",
            )
        except FileNotFoundError:
            raise BakeError(f"{where}/{info['file']} is missing") from None

    @property
    def scene(self) -> Scene:
        s = self.manifest["scene"]
        parse = Scene.from_json if s["format"] == "json" else Scene.from_toml
        return parse(s["text"], source=s.get("source", "<bake>"))


def _records(path: Path, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    """The frame records of consecutive frame folders from 0, each equal to
    the manifest's copy where it has one and to its own sha256 if it has one."""
    known = manifest["frames"]
    records: list[dict[str, Any]] = []
    while len(records) < manifest["frames_planned"]:
        index = len(records)
        where = f"{path}: frame {index} ({frame_dir(index)}): frame.json"
        try:
            record = read_json(path, f"{frame_dir(index)}/frame.json", FRAME_JSON_LIMIT, where)
        except FileNotFoundError:
            if index < len(known):
                raise BakeError(f"{where} is missing") from None
            break
        _checked(_Record, record, where)
        if record["index"] != index:
            raise BakeError(f"{where}: index: {record['index']}, but it is frame {index}")
        if "sha256" in record and record["sha256"] != record_sha256(record):
            raise BakeError(f"{where}: the record does not match its sha256 (it was changed)")
        if index < len(known) and known[index] != record:
            raise BakeError(f"{where}: does not match the manifest")
        records.append(record)
    return records


def open_for_view(path: str | os.PathLike[str]) -> Bake | LivingBake:
    """The bake folder ``path`` opened for the viewer: versions 1 and 2 by
    ``open_bake`` (every file checked), version 3 by this module."""
    p = Path(path)
    try:
        manifest = read_json(p, MANIFEST, MANIFEST_LIMIT, label=str(p / MANIFEST))
    except (FileNotFoundError, NotADirectoryError, BakeError):
        return open_bake(p)  # its own message for what is not a bake
    if not isinstance(manifest, dict) or manifest.get("format_version") != 3:
        return open_bake(p)
    where = str(p / MANIFEST)
    if manifest.get("format") != FORMAT:
        raise BakeError(f"{where}: not a motes bake manifest")
    _checked(_Manifest, manifest, where)
    if "header_sha256" in manifest and manifest["header_sha256"] != header_sha256(manifest):
        raise BakeError(f"{where}: header_sha256: does not match the manifest's header")
    return LivingBake(p, manifest, _records(p, manifest))
