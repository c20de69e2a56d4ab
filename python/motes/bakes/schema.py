"""The schema of a bake's manifest and frame records, their checksums, and
the checks of the arrays they describe.

The schema is written with pydantic (already a dependency of motes, for
scenes) in strict mode: no key missing, none extra, no type coerced (a
string is not a number, ``true`` is not ``1``). A problem raises
``BakeError`` naming the key, e.g. ``manifest.json: frames[3].time: Input
should be a valid number``.

Checksums: ``header_sha256`` in the manifest covers every key the bake is
made from (the scene text, versions, system, dim, dtype, sets, fps, frames
planned), recorded when the bake is created; ``sha256`` in each frame record
covers that record (index, time, the files' records with their sha256, the
solver state). Both are the sha256 of the canonical JSON (sorted keys, no
spaces) of what they cover. Outside them: ``status``; the manifest's copy of
the frame list (each record of which carries its own checksum and must equal
the frame's ``frame.json``); and ``static``, whose records are checked
against the files they describe (sha256, shape, dtype) and which resume
does not read (it rebuilds masses and springs from the scene).

Format version 3 (frames of changing n) adds to each frame record
``particles`` (the frame's n) and ``next_id`` (the id the next particle
born gets), and to each frame the files ``ids.npy`` (uint64, ascending),
``masses.npy`` (float64, inf for pinned particles), one
``attribute.NAME.npy`` per attribute ((n,) or (n, k), k >= 2, in the bake's
dtype) and ``carry.npy`` (float64, 1-D) when the system carries state
between steps; ``static/`` holds only ``springs.npy``, whose ends are ids
(uint64). What an array holds is checked too (:func:`check_arrays`): the
ids ascending, unique and below ``next_id``, the masses positive.

Format version 4 adds the colliders (see :mod:`motes.bakes.colliders`):
the manifest's ``colliders`` (a record per collider: ``name``, ``type``,
``origin``, ``shape``; covered by ``header_sha256``), ``static/`` the
arrays of each triangle mesh (``collider.K.vertices``, (m, 3) float64, and
``collider.K.triangles``, (t, 3) int64) and, in a bake with colliders,
each frame ``colliders.npy`` ((k, 7) float64, a pose per collider).

Format version 2 is version 3 without those keys and files (its frames
hold positions and velocities only, of a fixed n; ``static/`` holds the
masses and the springs as index pairs). Format version 1 (the bakes of an
earlier release, before these checksums) has neither ``header_sha256`` nor
the frame records' ``sha256``; its schema is otherwise version 2's, and is
checked as strictly: a key missing, extra or of another type is refused,
and a manifest holding a key of a later version is refused too. What
version 1 still checks is the sha256 of each array file (in its frame
record) and of the static files (in the manifest).
"""

from __future__ import annotations

import hashlib
import json
import re
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
)

from motes._errors import BakeError
from motes.ramps import row_problems

__all__ = [
    "ATTRIBUTE_NAME",
    "STATUSES",
    "VERSIONS",
    "array_dtype",
    "check_arrays",
    "check_frame_record",
    "check_manifest",
    "header_sha256",
    "record_sha256",
]

STATUSES = ("starting", "running", "complete", "interrupted", "failed")
VERSIONS = (1, 2, 3, 4)
"""The format versions this motes reads (it writes the last)."""
ATTRIBUTE_NAME = re.compile(r"[a-z][a-z0-9_]{0,63}")
"""The names an attribute may have (a frame's file ``attribute.NAME.npy``)."""
ATTRIBUTE_PREFIX = "attribute."

_STRICT = ConfigDict(strict=True, extra="forbid")
_Hex = Annotated[StrictStr, Field(pattern=r"^[0-9a-f]{64}$")]
_Count = Annotated[StrictInt, Field(ge=0)]
_Finite = Annotated[StrictFloat | StrictInt, Field(allow_inf_nan=False)]


class _ArrayRecord(BaseModel):
    model_config = _STRICT
    file: Annotated[StrictStr, Field(pattern=r"^[a-z_]+\.npy$")]
    sha256: _Hex
    shape: list[_Count]
    dtype: StrictStr


class _ArrayRecordV3(_ArrayRecord):
    file: Annotated[StrictStr, Field(pattern=r"^(?:[a-z_]+|attribute\.[a-z][a-z0-9_]{0,63})\.npy$")]


class _StaticRecordV4(_ArrayRecord):
    file: Annotated[
        StrictStr, Field(pattern=r"^(?:[a-z_]+|collider\.[0-9]{1,9}\.(?:vertices|triangles))\.npy$")
    ]


class _Solver(BaseModel):
    model_config = _STRICT
    rk45_step: Annotated[_Finite, Field(gt=0)] | None


class _FrameRecordV1(BaseModel):
    model_config = _STRICT
    index: _Count
    time: _Finite
    files: dict[StrictStr, _ArrayRecord]
    solver: _Solver


class _FrameRecord(_FrameRecordV1):
    sha256: _Hex


class _FrameRecordV3(_FrameRecord):
    particles: _Count
    next_id: _Count
    files: dict[StrictStr, _ArrayRecordV3]  # type: ignore[assignment]


class _SceneRecord(BaseModel):
    model_config = _STRICT
    format: Literal["toml", "json"]
    source: StrictStr
    text: StrictStr


class _SetRecord(BaseModel):
    model_config = _STRICT
    name: StrictStr
    start: _Count
    count: _Count
    particle_radius: Annotated[_Finite, Field(ge=0)] | None


class _ManifestV1(BaseModel):
    model_config = _STRICT
    format: Literal["motes-bake"]
    format_version: Literal[1]
    motes_version: StrictStr
    created: StrictStr
    scene: _SceneRecord
    system: Literal["particles", "flow"]
    dim: Annotated[StrictInt, Field(ge=2, le=3)]
    dtype: Literal["float32", "float64"]
    particles: _Count
    sets: list[_SetRecord]
    fps: Annotated[_Finite, Field(gt=0)]
    frames_planned: Annotated[StrictInt, Field(ge=1)]
    static: dict[StrictStr, _ArrayRecord]
    status: Literal[STATUSES]  # type: ignore[valid-type]
    frames: list[_FrameRecordV1]


class _Manifest(_ManifestV1):
    format_version: Literal[2]  # type: ignore[assignment]
    frames: list[_FrameRecord]  # type: ignore[assignment]
    header_sha256: _Hex


class _RampsRecord(BaseModel):
    model_config = _STRICT
    color: list[list[_Finite]] | None = None
    color_blend: Literal["replace", "multiply"] | None = None
    size: list[list[_Finite]] | None = None


class _ManifestV3(_Manifest):
    format_version: Literal[3]  # type: ignore[assignment]
    frames: list[_FrameRecordV3]  # type: ignore[assignment]
    ramps: _RampsRecord | None = None
    """Written only when the scene has ``[ramps]``: a bake without them has
    the keys of the bakes before ramps existed."""


_Point = Annotated[list[_Finite], Field(min_length=3, max_length=3)]
_ShapeValue = list[_Finite] | _Finite | StrictBool


class _ColliderRecord(BaseModel):
    model_config = _STRICT
    name: StrictStr | None
    type: StrictStr
    origin: _Point
    shape: dict[StrictStr, _ShapeValue]


class _ManifestV4(_ManifestV3):
    format_version: Literal[4]  # type: ignore[assignment]
    static: dict[StrictStr, _StaticRecordV4]  # type: ignore[assignment]
    colliders: list[_ColliderRecord]
    """Every collider of the scene: its geometry (see :mod:`motes.bakes.colliders`)."""


_MANIFESTS: dict[int, type[_ManifestV1]] = {
    1: _ManifestV1,
    2: _Manifest,
    3: _ManifestV3,
    4: _ManifestV4,
}
_FRAME_RECORDS: dict[int, type[_FrameRecordV1]] = {
    1: _FrameRecordV1,
    2: _FrameRecord,
    3: _FrameRecordV3,
    4: _FrameRecordV3,
}


def _canonical_sha256(data: dict[str, Any], leave_out: tuple[str, ...]) -> str:
    body = {k: v for k, v in data.items() if k not in leave_out}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def header_sha256(manifest: dict[str, Any]) -> str:
    """The checksum of a manifest's header: every key but ``status``,
    ``frames``, ``static`` and ``header_sha256`` itself."""
    return _canonical_sha256(manifest, ("status", "frames", "static", "header_sha256"))


def record_sha256(record: dict[str, Any]) -> str:
    """The checksum of a frame record: every key but ``sha256`` itself."""
    return _canonical_sha256(record, ("sha256",))


def _problem(where: str, e: ValidationError, prefix: str = "") -> BakeError:
    lines = []
    for err in e.errors()[:5]:
        key = prefix
        for part in err["loc"]:
            key += f"[{part}]" if isinstance(part, int) else (f".{part}" if key else str(part))
        lines.append(f"{where}: {key or '(top level)'}: {err['msg']}")
    more = len(e.errors()) - 5
    return BakeError("\n".join(lines) + (f"\n{where}: and {more} more" if more > 0 else ""))


def array_dtype(manifest: dict[str, Any]) -> str:
    """The ``dtype.str`` of the frame arrays of a bake (``"<f8"``, ``"<f4"``)."""
    dtype: str = np.dtype(manifest["dtype"]).newbyteorder("<").str
    return dtype


def _check_files(where: str, key: str, files: dict[str, Any], manifest: dict[str, Any]) -> None:
    """Versions 1 and 2: positions (and velocities) of shape (particles, dim)."""
    names = {"positions", "velocities"} if manifest["system"] == "particles" else {"positions"}
    if set(files) != names:
        raise BakeError(
            f"{where}: {key}: holds {sorted(files)}; a {manifest['system']} bake's frames hold "
            f"{sorted(names)}"
        )
    shape = [manifest["particles"], manifest["dim"]]
    dtype = array_dtype(manifest)
    for name, info in files.items():
        if info["file"] != f"{name}.npy":
            raise BakeError(f"{where}: {key}.{name}.file: {info['file']!r}, not {name}.npy")
        if info["shape"] != shape:
            raise BakeError(
                f"{where}: {key}.{name}.shape: {info['shape']}, but particles and dim give {shape}"
            )
        if info["dtype"] != dtype:
            raise BakeError(
                f"{where}: {key}.{name}.dtype: {info['dtype']!r}, but dtype gives {dtype!r}"
            )


def attribute_name(key: str) -> str | None:
    """The attribute a frame's file key ``attribute.NAME`` holds; None for other keys."""
    return key[len(ATTRIBUTE_PREFIX) :] if key.startswith(ATTRIBUTE_PREFIX) else None


def _check_files_v3(where: str, record: dict[str, Any], manifest: dict[str, Any]) -> None:
    """Version 3: every file of the frame against the frame's n (``particles``)."""
    files = record["files"]
    n, dim, dtype = record["particles"], manifest["dim"], array_dtype(manifest)
    particles = manifest["system"] == "particles"
    need = {"positions", "velocities", "ids", "masses"} if particles else {"positions", "ids"}
    colliders = len(manifest.get("colliders", []))
    if colliders:  # format version 4: where each collider is
        need.add("colliders")
    missing = need - set(files)
    if missing:
        raise BakeError(
            f"{where}: files: lacks {sorted(missing)}; a {manifest['system']} bake's frames hold "
            f"{sorted(need)}"
            + (", an attribute.NAME per attribute and carry if any" if particles else "")
        )
    for name, info in files.items():
        shown = name if name.isascii() and name.isprintable() else repr(name)
        what = f"{where}: files.{shown} ({info['file']})"
        attribute = attribute_name(name)
        if attribute is not None:
            if not particles:
                raise BakeError(f"{what}: a flow bake's frames hold no attributes")
            if not ATTRIBUTE_NAME.fullmatch(attribute):
                raise BakeError(
                    f"{what}: {attribute!r} is not an attribute name (a lowercase letter, then "
                    "up to 63 lowercase letters, digits or _)"
                )
            shapes = "[n] or [n, k] with k >= 2"
            ok = info["shape"][:1] == [n] and (
                len(info["shape"]) == 1 or (len(info["shape"]) == 2 and info["shape"][1] >= 2)
            )
            want = dtype
        elif name in ("positions", "velocities") and name in need:
            shapes, ok, want = f"[{n}, {dim}]", info["shape"] == [n, dim], dtype
        elif name == "ids":
            shapes, ok, want = f"[{n}]", info["shape"] == [n], "<u8"
        elif name == "masses" and particles:
            shapes, ok, want = f"[{n}]", info["shape"] == [n], "<f8"
        elif name == "carry" and particles:
            shapes, ok, want = "[c]", len(info["shape"]) == 1, "<f8"
        elif name == "colliders" and colliders:
            shapes = f"[{colliders}, 7] (a pose per collider of the manifest)"
            ok, want = info["shape"] == [colliders, 7], "<f8"
        else:
            raise BakeError(
                f"{what}: not a file of a {manifest['system']} bake's frame (they hold "
                f"{', '.join(sorted(need))}" + (", attribute.NAME and carry)" if particles else ")")
            )
        if info["file"] != f"{name}.npy":
            raise BakeError(f"{what}: file {info['file']!r}, not {name}.npy")
        if not ok:
            raise BakeError(
                f"{what}: shape {info['shape']}, but the frame's particles and dim give {shapes}"
            )
        if info["dtype"] != want:
            raise BakeError(f"{what}: dtype {info['dtype']!r}, not {want!r}")


def check_arrays(where: str, record: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Checks what the arrays of a version-3 frame hold (their shapes and
    dtypes are the record's, checked on reading): ``ids`` strictly
    ascending (so unique) and below the record's ``next_id``; ``masses``
    positive (inf: pinned), not NaN. ``where`` names the frame; the
    message names the file. Arrays not given are not checked."""
    ids = arrays.get("ids")
    if ids is not None and len(ids):
        steps = np.diff(ids)
        if np.any(ids[1:] <= ids[:-1]):
            i = int(np.argmax(ids[1:] <= ids[:-1]))
            kind = "a duplicate" if steps[i] == 0 else "not ascending"
            raise BakeError(
                f"{where}: ids.npy: ids[{i + 1}] = {int(ids[i + 1])} after {int(ids[i])}: "
                f"{kind} (a frame's ids are ascending and unique)"
            )
        if int(ids[-1]) >= record["next_id"]:
            raise BakeError(
                f"{where}: ids.npy: id {int(ids[-1])} is not below the record's next_id "
                f"({record['next_id']})"
            )
    masses = arrays.get("masses")
    if masses is not None and len(masses):
        bad = ~(masses > 0)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise BakeError(
                f"{where}: masses.npy: masses[{i}] = {float(masses[i])!r}; masses are positive "
                "(inf for a pinned particle)"
            )


def check_frame_record(where: str, record: Any, index: int, manifest: dict[str, Any]) -> None:
    """Checks a frame record (from ``frame.json`` or the manifest's list)
    against the schema of the manifest's format version, its checksum
    (versions 2 and 3; version 1 has none), its place ``index`` and the
    manifest's particles, dim, dtype and system (version 3: every file
    against the frame's own ``particles``); ``BakeError`` naming the key."""
    version = manifest["format_version"]
    try:
        _FRAME_RECORDS[version].model_validate(record)
    except ValidationError as e:
        raise _problem(where, e) from None
    if version >= 2 and record["sha256"] != record_sha256(record):
        raise BakeError(f"{where}: the record does not match its sha256 (it was changed)")
    if record["index"] != index:
        raise BakeError(f"{where}: index: {record['index']}, but it is frame {index}")
    if index >= manifest["frames_planned"]:
        raise BakeError(
            f"{where}: frame {index} is beyond the {manifest['frames_planned']} frames planned "
            "(frames_planned)"
        )
    if version < 3:
        _check_files(where, "files", record["files"], manifest)
        return
    if (index == 0 or manifest["system"] == "flow") and record["particles"] != manifest[
        "particles"
    ]:
        raise BakeError(
            f"{where}: particles: {record['particles']}, but the manifest's particles (the count "
            f"{'at frame 0' if index == 0 else 'of a flow bake'}) is {manifest['particles']}"
        )
    _check_files_v3(where, record, manifest)


def _check_ramps(where: str, ramps: Any) -> None:
    """The manifest's ``ramps`` must be ramps (positions strictly
    increasing in [0, 1], values in range, rows of the kind's width)."""
    if ramps is None:
        raise BakeError(f"{where}: ramps: null; a bake without ramps has no `ramps` key")
    for kind, rows in ramps.items():
        if rows is None or kind == "color_blend":
            continue
        for path, message in row_problems(rows, kind):
            key = "".join(f"[{p}]" for p in path)
            raise BakeError(f"{where}: ramps.{kind}{key}: {message}")


COLLIDER_TYPES = ("plane", "sphere", "box", "capsule", "cylinder", "triangle_mesh")
"""The collider types a bake's ``colliders`` may name."""


def _check_colliders(where: str, manifest: dict[str, Any]) -> set[str]:
    """Version 4: the manifest's ``colliders`` (types known, a 3-D bake's
    or a 2-D one's, none in a flow bake); returns the static keys of
    their meshes' arrays."""
    colliders = manifest["colliders"]
    if colliders and manifest["system"] != "particles":
        raise BakeError(f"{where}: colliders: a flow bake has none")
    meshes = set()
    for i, c in enumerate(colliders):
        if c["type"] not in COLLIDER_TYPES:
            raise BakeError(
                f"{where}: colliders[{i}].type: {c['type']!r}, not one of {', '.join(COLLIDER_TYPES)}"
            )
        if c["type"] == "triangle_mesh":
            meshes |= {f"collider.{i}.vertices", f"collider.{i}.triangles"}
    return meshes


def _check_mesh_record(where: str, key: str, info: dict[str, Any]) -> None:
    array = key.rsplit(".", 1)[1]
    if info["file"] != f"{key}.npy":
        raise BakeError(f"{where}: static.{key}.file: {info['file']!r}, not {key}.npy")
    want = "<f8" if array == "vertices" else "<i8"
    if len(info["shape"]) != 2 or info["shape"][1] != 3:
        raise BakeError(f"{where}: static.{key}.shape: {info['shape']}, not [m, 3]")
    if info["dtype"] != want:
        raise BakeError(f"{where}: static.{key}.dtype: {info['dtype']!r}, not {want!r}")


def check_manifest(where: str, manifest: Any) -> None:
    """Checks a manifest against the schema of its format version, its
    header checksum (version 2; version 1 has none) and itself (sets against
    particles, static records, the frame list); ``BakeError`` naming the key."""
    version = manifest.get("format_version") if isinstance(manifest, dict) else None
    if type(version) is not int or version not in _MANIFESTS:
        raise BakeError(
            f"{where}: format_version: {version!r}; this motes reads versions "
            f"{', '.join(map(str, VERSIONS))}"
        )
    try:
        _MANIFESTS[version].model_validate(manifest)
    except ValidationError as e:
        raise _problem(where, e) from None
    if version >= 2 and manifest["header_sha256"] != header_sha256(manifest):
        raise BakeError(
            f"{where}: header_sha256: does not match the manifest's header (the scene, versions, "
            "sizes or static records were changed)"
        )
    if "ramps" in manifest:
        _check_ramps(where, manifest["ramps"])
    start = 0
    for i, s in enumerate(manifest["sets"]):
        if s["start"] != start:
            raise BakeError(f"{where}: sets[{i}].start: {s['start']}, expected {start}")
        start += s["count"]
    if start != manifest["particles"]:
        raise BakeError(f"{where}: particles: {manifest['particles']}, but the sets hold {start}")
    static = manifest["static"]
    meshes: set[str] = set()
    if version >= 4:
        meshes = _check_colliders(where, manifest)
    if version >= 3 and (manifest["status"] != "starting" or static):
        if set(static) != {"springs"} | meshes:
            want = "springs alone" if not meshes else f"springs and {', '.join(sorted(meshes))}"
            raise BakeError(f"{where}: static: holds {sorted(static)}, not {want}")
        for key in sorted(meshes):
            _check_mesh_record(where, key, static[key])
        springs = static["springs"]
        if springs["file"] != "springs.npy":
            raise BakeError(f"{where}: static.springs.file: {springs['file']!r}, not springs.npy")
        if len(springs["shape"]) != 2 or springs["shape"][1] != 2:
            raise BakeError(f"{where}: static.springs.shape: {springs['shape']}, not [m, 2]")
        if springs["dtype"] != "<u8":
            raise BakeError(
                f"{where}: static.springs.dtype: {springs['dtype']!r}, not '<u8' (particle ids)"
            )
    elif manifest["status"] != "starting" or static:
        if set(static) != {"masses", "springs"}:
            raise BakeError(f"{where}: static: holds {sorted(static)}, not masses and springs")
        n = manifest["particles"]
        masses = static["masses"]
        if masses["shape"] != [n]:
            raise BakeError(f"{where}: static.masses.shape: {masses['shape']}, not [{n}]")
        if masses["dtype"] not in ("<f8", "<f4"):
            raise BakeError(f"{where}: static.masses.dtype: {masses['dtype']!r}, not a float")
        springs = static["springs"]
        if len(springs["shape"]) != 2 or springs["shape"][1] != 2:
            raise BakeError(f"{where}: static.springs.shape: {springs['shape']}, not [m, 2]")
        if springs["dtype"] != "<i8":
            raise BakeError(f"{where}: static.springs.dtype: {springs['dtype']!r}, not '<i8'")
    if len(manifest["frames"]) > manifest["frames_planned"]:
        raise BakeError(
            f"{where}: frames: {len(manifest['frames'])} frames, more than frames_planned "
            f"({manifest['frames_planned']})"
        )
    for i, record in enumerate(manifest["frames"]):
        check_frame_record(f"{where}: frames[{i}]", record, i, manifest)
