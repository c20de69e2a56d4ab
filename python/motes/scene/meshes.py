"""The triangle meshes of a scene: ``[[colliders]] type = "triangle_mesh"``
with ``vertices`` and ``triangles`` written in the scene, or a ``path`` to
a mesh file (OBJ, PLY or STL) read here, before the scene's other checks.

The rule for paths: a mesh file is named relative to the folder of the
scene file, and must be in that folder or below it once links are
followed — an absolute path, or one that climbs out with ``..`` or through
a link, is refused. A scene given as text (``Scene.from_toml``) reads a
file only when it is given a ``folder``; a bake's scene is read with the
folder its source scene was in. So a scene, wherever it comes from, can
make motes read only mesh files that sit beside it (and only as meshes:
a file that is not one is refused, naming it).

A bake holds the arrays its scene's mesh files gave (format version 4):
its scene is read with them (``stored``), reading no file, and the path
must still be one the rule allows (relative, no ``..``), so a bake's
scene names only what a scene file could.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from motes import _kinds, _motes, meshes
from motes.scene.problems import Problems


def inside(folder: Path, name: str) -> Path | None:
    """``folder / name`` when it stays in ``folder`` (links followed), else None."""
    base = folder.resolve()
    target = (base / name).resolve()
    try:
        target.relative_to(base)
    except ValueError:
        return None
    return target


def _lexically_inside(name: str) -> bool:
    """Whether the path ``name`` is relative and never climbs with ``..``."""
    from pathlib import PurePath, PurePosixPath, PureWindowsPath

    parts = PurePath(name).parts
    return not (
        PurePosixPath(name).is_absolute()
        or PureWindowsPath(name).is_absolute()
        or PureWindowsPath(name).drive
        or ".." in parts
        or ".." in PureWindowsPath(name).parts
    )


def resolve(
    colliders: list[Any],
    problems: Problems,
    folder: Path | None,
    stored: dict[int, tuple[np.ndarray, np.ndarray]] | None = None,
) -> list[Any]:
    """``colliders`` with each triangle mesh's file read into its
    ``vertices`` and ``triangles`` (its ``path`` then None); problems go to
    ``problems`` at the part's key path (the file's, for what is wrong in
    the file). Parts that are None (invalid) stay None. ``stored``: the
    arrays (vertices, triangles) of collider i's file as a bake holds them,
    taken instead of reading it."""
    out = []
    for i, c in enumerate(colliders):
        if c is None or getattr(c, "type", None) != "triangle_mesh":
            out.append(c)
            continue
        where = ("colliders", i)
        given = c.vertices is not None or c.triangles is not None
        if c.path is not None and given:
            problems.add(
                (*where, "path"), "give either `path` or `vertices` and `triangles`, not both"
            )
            out.append(c)
            continue
        if c.path is None:
            if c.vertices is None or c.triangles is None:
                problems.add(
                    where,
                    "a triangle mesh needs `path` (a mesh file) or `vertices` and `triangles`",
                )
            else:
                for j, tri in enumerate(c.triangles):
                    for k, v in enumerate(tri):
                        if v >= len(c.vertices):
                            problems.add(
                                (*where, "triangles", j, k),
                                f"vertex {v} is out of range for {len(c.vertices)} vertices",
                            )
            out.append(c)
            continue
        if stored is not None and i in stored:
            if not _lexically_inside(c.path):
                problems.add(
                    (*where, "path"),
                    f"`{c.path}` is outside the scene's folder: a mesh file must be in the "
                    "scene's folder or below it (relative, no `..` out, no link out)",
                )
                out.append(c)
                continue
            vertices, triangles = stored[i]
            try:
                make_mesh: Any = _kinds.CLASSES["TriangleMesh"]
                make_mesh(vertices, triangles)
            except _motes.InputError as e:
                problems.add((*where, "path"), f"{c.path} (as the bake holds it): {e}")
                out.append(c)
                continue
            out.append(
                c.model_copy(
                    update={
                        "path": None,
                        "vertices": np.asarray(vertices, dtype=np.float64).tolist(),
                        "triangles": np.asarray(triangles, dtype=np.int64).tolist(),
                    }
                )
            )
            continue
        if folder is None:
            problems.add(
                (*where, "path"),
                f"`{c.path}`: a scene given as text has no folder to read mesh files from "
                "(load it from its file, or give `folder`)",
            )
            out.append(c)
            continue
        target = inside(folder, c.path)
        if target is None:
            problems.add(
                (*where, "path"),
                f"`{c.path}` is outside the scene's folder: a mesh file must be in the "
                "scene's folder or below it (relative, no `..` out, no link out)",
            )
            out.append(c)
            continue
        try:
            vertices, triangles = meshes.read(target)
            # the engine's checks, here so that they name the file
            make: Any = _kinds.CLASSES["TriangleMesh"]
            make(vertices, triangles)
        except _motes.InputError as e:
            message = str(e).replace(str(target), c.path)
            if not message.startswith(c.path):
                message = f"{c.path}: {message}"
            problems.add((*where, "path"), message)
            out.append(c)
            continue
        out.append(
            c.model_copy(
                update={
                    "path": None,
                    "vertices": np.asarray(vertices, dtype=np.float64).tolist(),
                    "triangles": np.asarray(triangles, dtype=np.int64).tolist(),
                }
            )
        )
    return out
