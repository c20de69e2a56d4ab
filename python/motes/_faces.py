"""The faces of cloth: the triangles of a grid set with grid springs.

A grid set (``shape = "grid"``) joined by ``kind = "grid"`` springs is a
cloth when it is a sheet, two of its counts above 1 (``counts = [48, 1,
48]``, or a 2-D grid): each cell of the sheet is two triangles, ``(a, b,
d)`` and ``(a, d, c)`` for its corners a = (i, j), b = (i + 1, j), c = (i,
j + 1), d = (i + 1, j + 1) along the sheet's two axes u, v, taken in the
order that makes ``u x v`` point along +the flat axis (x: y, z; y: z, x;
z: x, y; a 2-D grid: x, y): at rest each triangle's normal (counter-
clockwise) points along +that axis. A 3-D lattice (no count of 1) has no
faces (its springs fill a volume).

The triangles are named by particle ids (the set's first id plus the index
in the set, x fastest); a frame's faces are those whose three corners are
alive in it, as indices into the frame's arrays (:func:`frame_faces`).
Exports write them (``motes._export``): PLY ``face`` elements, VTK polygons,
USD ``Mesh`` prims.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from motes._errors import MotesError

if TYPE_CHECKING:
    from motes.bakes.reader import Bake

__all__ = ["frame_faces", "grid_triangles", "sheets"]

# the sheet's axes (u, v) by its flat axis, with u x v along +that axis
_AXES = {0: (1, 2), 1: (2, 0), 2: (0, 1)}


def grid_triangles(counts: list[int]) -> np.ndarray:
    """(2 cells, 3) int64 the triangles of a sheet of ``counts`` (two above 1),
    as indices in the set (x fastest); (0, 3) for anything else."""
    big = [a for a, c in enumerate(counts) if c > 1]
    if len(big) != 2:
        return np.zeros((0, 3), dtype=np.int64)
    if len(counts) == 2:
        u, v = 0, 1
    else:
        flat = next(a for a, c in enumerate(counts) if c == 1)
        u, v = _AXES[flat]
    strides = [1] * len(counts)
    for a in range(1, len(counts)):
        strides[a] = strides[a - 1] * counts[a - 1]
    i, j = np.meshgrid(np.arange(counts[u] - 1), np.arange(counts[v] - 1), indexing="ij")
    ca = (i * strides[u] + j * strides[v]).ravel()
    cb, cc = ca + strides[u], ca + strides[v]
    cd = cb + strides[v]
    out: np.ndarray = np.concatenate([np.stack([ca, cb, cd], 1), np.stack([ca, cd, cc], 1)])
    return out.astype(np.int64)


def sheets(bake: Bake) -> list[tuple[str, np.ndarray]]:
    """(set name, (t, 3) uint64 particle ids) of each cloth of ``bake``'s
    scene: a grid set that grid springs join and that is a sheet. Empty when
    there is none, or when the bake's scene cannot be read."""
    try:
        model: Any = bake.scene.model
    except MotesError:
        return []
    grids = {s.name: s for s in model.particles if getattr(s, "shape", None) == "grid"}
    starts = {s["name"]: int(s["start"]) for s in bake.sets}
    out = []
    done = set()
    for springs in model.springs:
        name = springs.set
        if springs.kind != "grid" or name in done or name not in grids or name not in starts:
            continue
        done.add(name)
        tri = grid_triangles(list(grids[name].counts))
        if len(tri):
            out.append((name, (tri + starts[name]).astype(np.uint64)))
    return out


def frame_faces(triangles: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """(t', 3) int64 the ``triangles`` (by particle id) whose three corners
    are among ``ids`` (a frame's, ascending), as indices into ``ids``."""
    if not len(triangles) or not len(ids):
        return np.zeros((0, 3), dtype=np.int64)
    at = np.searchsorted(ids, triangles).clip(0, len(ids) - 1)
    alive = (ids[at] == triangles).all(axis=1)
    out: np.ndarray = at[alive].astype(np.int64)
    return out
