"""Triangle meshes from files: OBJ, PLY and STL, for ``motes.TriangleMesh``.

The files are read by `trimesh <https://trimesh.org>`_ (MIT), a maintained
reader of the three formats that needs only numpy, with its processing off
(``process=False``): the vertices and faces come as the file holds them —
nothing merged, removed or reordered behind the engine's back. The engine
checks them (finite vertices, indices in range, no degenerate triangle) and
stores the mesh in a canonical order with exact duplicate vertices welded,
so an STL file (which repeats each corner per triangle) gives the same mesh
as an OBJ or PLY file of the same triangles.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import numpy as np

from motes._errors import InputError

SUFFIXES = (".obj", ".ply", ".stl")
"""The file suffixes read (any case)."""

MAX_BYTES = 512 * 2**20
"""The largest mesh file read (bytes): a bigger one is refused before it is read."""


def read(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """The vertices ((n, 3) float64, m) and triangles ((m, 3) int64) of the
    mesh file ``path`` (``.obj``, ``.ply`` or ``.stl``). Polygons of more than
    three corners are split into triangles by the reader. Raises
    ``InputError`` naming the file when it is missing, not a regular file,
    too big, of another format, or not a readable mesh."""
    p = Path(path)
    if p.suffix.lower() not in SUFFIXES:
        raise InputError(
            f"{p}: a mesh file must be .obj, .ply or .stl, got {p.suffix or 'no suffix'!r}"
        )
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"{p}: no such mesh file") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read the mesh file: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{p}: is not a regular file (a folder, a device or a FIFO)")
    if st.st_size > MAX_BYTES:
        raise InputError(f"{p}: {st.st_size:,} bytes is more than a mesh file may have")
    try:
        import trimesh
    except ImportError:  # pragma: no cover - a dependency of motes
        raise InputError(f"{p}: reading mesh files needs trimesh (pip install trimesh)") from None
    try:
        with open(p, "rb") as f:
            mesh: Any = trimesh.load_mesh(
                f, file_type=p.suffix.lower()[1:], process=False, validate=False
            )
    except OSError as e:
        raise InputError(f"{p}: cannot read the mesh file: {e.strerror}") from None
    except Exception as e:  # the reader's own errors: a malformed file
        raise InputError(f"{p}: not a readable {p.suffix[1:].upper()} mesh: {e}") from None
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))))
    if faces.size == 0 or faces.ndim != 2 or faces.shape[1] != 3:
        raise InputError(f"{p}: holds no triangles")
    return vertices.reshape(-1, 3), faces.astype(np.int64)
