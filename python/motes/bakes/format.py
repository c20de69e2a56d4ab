"""The bake format: its layout, its manifest and the checksums of its files.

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
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np

from motes import _motes
from motes._errors import BakeError

if TYPE_CHECKING:
    from motes.scene import Scene

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "FRAME_DIGITS",
    "MANIFEST",
    "frame_dir",
    "new_manifest",
    "read_manifest",
    "save_array",
    "sha256_file",
    "verify_file",
    "write_json_atomic",
]

FORMAT = "motes-bake"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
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
    data without a copy) and returns its record with the file's sha256."""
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


def sha256_file(path: Path) -> str:
    """The sha256 of a file, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 22):
            h.update(chunk)
    return h.hexdigest()


def write_json_atomic(path: Path, data: Any) -> None:
    """Writes ``data`` as JSON to ``path`` through a temporary file and a rename:
    a reader sees the old file or the new one, never a part."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


def read_manifest(path: Path) -> dict[str, Any]:
    """The manifest of the bake folder ``path``; ``BakeError`` when it is none."""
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


def verify_file(folder: Path, info: dict[str, Any], what: str) -> None:
    """Checks the file of record ``info`` in ``folder`` against its sha256;
    ``BakeError`` naming ``what`` when it is missing or differs."""
    f = folder / info["file"]
    if not f.exists():
        raise BakeError(f"{what}: {f.name} is missing")
    if sha256_file(f) != info["sha256"]:
        raise BakeError(f"{what}: {f.name} is corrupted (its sha256 does not match the record)")


def new_manifest(scene: Scene) -> dict[str, Any]:
    """The manifest of a new bake of ``scene``, before any frame."""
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
