"""The bake format: its layout, its manifest and the checksums of its files.

Layout of a bake folder (``format_version`` 4)::

    manifest.json              the scene as given, versions, sets, frames, checksums,
                               the drawing ramps (``ramps``, only when the scene has them)
                               the colliders' geometry (``colliders``)
    static/springs.npy         (m, 2) uint64 the springs' ends, as particle ids
    static/collider.K.vertices.npy   (m, 3) float64 collider K's vertices (m), a triangle mesh's
    static/collider.K.triangles.npy  (t, 3) int64 its triangles (vertex indices)
    frames/000000/positions.npy    (n, dim) positions in m, the system's dtype
    frames/000000/velocities.npy   (n, dim) velocities in m/s (particle systems)
    frames/000000/ids.npy          (n,) uint64 each particle's id, ascending
    frames/000000/masses.npy       (n,) float64 masses in kg (pinned: inf; particle systems)
    frames/000000/attribute.NAME.npy  (n,) or (n, k) one per attribute, the system's dtype
    frames/000000/carry.npy        (c,) float64 state carried between steps, if any
    frames/000000/colliders.npy    (k, 7) float64 each collider's pose: position (m), then
                                   rotation (w, x, y, z), when the scene has colliders
    frames/000000/frame.json       index, time, particles (n), next_id, sha256 of each
                                   file, solver state, sha256 of the record itself
    frames/000001/...

n is the frame's own: particles are born and die between frames, and each
frame lists the ids of those alive in it (the manifest's ``particles`` is
n at frame 0). A spring whose ends are not both alive in a frame is not in
that frame.

Every ``.npy`` is a plain numpy array file (``numpy.load`` reads it, memory
mapped if asked). Each frame folder is written under a temporary name and
renamed when complete, so a run killed at any moment leaves only whole frames.
A frame holds the whole state (positions, velocities, ids, the next id,
masses, attributes, the clock, the rk45 step size and any carried state):
it is a checkpoint, and ``motes run --resume`` continues from the last one,
giving frames bitwise identical to a run never interrupted.

The colliders' records and poses are described in
:mod:`motes.bakes.colliders`: a bake holds its colliders' shapes (a triangle
mesh's arrays included, so that no mesh file is needed to read, export or
resume it) and where each one is at every frame, as the engine placed it.

Bakes of ``format_version`` 3 (the same without the colliders: no
``colliders`` key, no mesh arrays, no ``colliders.npy``) are read and
resumed (the frames written by the resumed run are version 3's too, so the
bake stays of one version; their colliders come from the scene, whose mesh
files must be where the scene was). Bakes of ``format_version`` 2 (a fixed n: frames of positions and
velocities, ``static/masses.npy``, springs as index pairs) and 1 (version 2
without its checksums: no ``header_sha256``, no ``sha256`` in frame records)
are read too, each checked against its own schema (see
:mod:`motes.bakes.schema`); they are not resumed
(:func:`motes.bakes.writer.check_resumable`).
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np

from motes import _motes
from motes._errors import BakeError
from motes.bakes import schema
from motes.bakes.files import read_array, read_json

if TYPE_CHECKING:
    from motes.scene import Scene

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "FRAME_DIGITS",
    "FRAME_JSON_LIMIT",
    "MANIFEST",
    "frame_dir",
    "new_manifest",
    "read_manifest",
    "save_array",
    "seal_header",
    "verify_file",
    "write_json",
    "write_json_atomic",
]

FORMAT = "motes-bake"
FORMAT_VERSION = 4
MANIFEST = "manifest.json"
MANIFEST_LIMIT = 1 << 30
"""The largest manifest read (bytes): about two million frame records."""
FRAME_JSON_LIMIT = 1 << 20
"""The largest frame.json read (bytes)."""
FRAME_DIGITS = 6


def frame_dir(index: int) -> str:
    """The folder of frame ``index``, relative to the bake's."""
    return f"frames/{index:0{FRAME_DIGITS}d}"


class _HashingFile:
    """A write-only file that hashes what passes through it."""

    def __init__(self, f: BinaryIO) -> None:
        self.f, self.sha = f, hashlib.sha256()

    def write(self, data: bytes | memoryview) -> int:
        self.sha.update(data)
        return self.f.write(data)


def save_array(path: Path, array: np.ndarray) -> dict[str, Any]:
    """Writes ``array`` as a .npy file (numpy's own header writer, then the
    data without a copy) and returns its record with the file's sha256.
    Not ``fsync``-ed: see ``docs/security.md`` (what a bake survives)."""
    array = np.ascontiguousarray(array)
    with open(path, "wb") as f:
        h = _HashingFile(f)
        header = np.lib.format.header_data_from_array_1_0(array)
        np.lib.format.write_array_header_1_0(h, header)
        h.write(array.reshape(-1).data.cast("B") if array.size else b"")
    return {
        "file": path.name,
        "sha256": h.sha.hexdigest(),
        "shape": list(array.shape),
        "dtype": array.dtype.str,
    }


def write_json(path: Path, data: Any) -> None:
    """Writes ``data`` as JSON to ``path``."""
    with open(path, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")


def write_json_atomic(path: Path, data: Any) -> None:
    """Writes ``data`` as JSON to ``path`` through a temporary file and a
    rename: a reader sees the old file or the new one, never a part.
    If the write fails (a full disk), the temporary file is removed and the
    old file stays."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write_json(tmp, data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def seal_header(manifest: dict[str, Any]) -> None:
    """Records the checksum of the manifest's header (``header_sha256``)."""
    manifest["header_sha256"] = schema.header_sha256(manifest)


def read_manifest(path: Path) -> dict[str, Any]:
    """The manifest of the bake folder ``path`` (format version 1 to 4),
    checked against the schema of its version and, from version 2, its
    checksum; ``BakeError`` naming the key when it is none."""
    if not path.exists():
        raise BakeError(f"{path}: no such bake folder")
    if not path.is_dir():
        raise BakeError(f"{path}: not a folder (a bake is a folder with a {MANIFEST})")
    try:
        manifest = read_json(path, MANIFEST, MANIFEST_LIMIT, label=str(path / MANIFEST))
    except FileNotFoundError:
        raise BakeError(f"{path}: not a bake (no {MANIFEST})") from None
    if not isinstance(manifest, dict):
        raise BakeError(f"{path / MANIFEST}: not a motes bake manifest (not a JSON object)")
    if manifest.get("format") != FORMAT:
        raise BakeError(
            f"{path / MANIFEST}: not a motes bake manifest (format: {manifest.get('format')!r}, "
            f"not {FORMAT!r})"
        )
    version = manifest.get("format_version")
    if type(version) is not int or version not in schema.VERSIONS:
        raise BakeError(
            f"{path / MANIFEST}: format_version: {version!r}; this motes reads bake format "
            f"versions {', '.join(map(str, schema.VERSIONS))}"
        )
    schema.check_manifest(str(path / MANIFEST), manifest)
    return manifest


def verify_file(root: Path, folder: str, info: dict[str, Any], what: str) -> None:
    """Checks the .npy file of record ``info`` in ``root/folder`` (no part of
    ``folder`` may be a link): a regular file,
    of the size its header gives, of the record's shape and dtype, and of the
    record's sha256; ``BakeError`` naming ``what`` when it is missing or differs."""
    try:
        read_array(
            root,
            f"{folder}/{info['file']}",
            tuple(info["shape"]),
            info["dtype"],
            mmap=True,
            sha256=info["sha256"],
            label=f"{what}: {info['file']}",
        )
    except FileNotFoundError:
        raise BakeError(f"{what}: {info['file']} is missing") from None


def new_manifest(scene: Scene, system: Any = None) -> dict[str, Any]:
    """The manifest of a new bake of ``scene``, before any frame; the
    colliders' origins come from ``system`` (the system built from the
    scene; one holding the scene's colliders alone when not given)."""
    from motes.bakes import colliders

    sim = scene.simulation
    manifest: dict[str, Any] = {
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
    ramps = scene.ramps.to_json()
    if ramps:  # only then: a bake without ramps keeps the keys it always had
        manifest["ramps"] = ramps
    manifest["colliders"] = colliders.records(colliders.geometry_of_scene(scene, system))
    seal_header(manifest)
    return manifest
