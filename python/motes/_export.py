"""Exports of a bake to the formats other tools read.

Each frame is written with its own particles (in a bake of format version
3 they are born and die from frame to frame): their ids, and every
attribute the frame holds.

- ``vtk``: a VTK XML PolyData file (``.vtp``) per frame and a ``.pvd``
  collection with the frame times, for ParaView; particles are vertices,
  springs are lines, cloth's triangles polygons; point data ``velocity``, ``speed``, ``id`` (UInt64)
  and one array per attribute (k components for an (n, k) one).
- ``ply``: a binary PLY file per frame (Blender, MeshLab): ``vertex`` with
  x, y, z, vx, vy, vz, id and a property per attribute component
  (``NAME``, or ``NAME[j]``), ``edge`` (vertex1, vertex2) for the springs,
  and, for cloth, ``face`` (vertex_indices) for its triangles.
- ``csv``: one file, a row per particle and frame:
  ``frame,time,id,x,y,z,vx,vy,vz`` and a column per attribute component
  (full precision; empty in a frame without that attribute).
- ``usd``: one stage with a ``UsdGeomPoints`` prim whose points and
  velocities are time-sampled (one time code per frame), ids (time-sampled
  when the particles change), widths from the ``radius`` attribute or the
  sets' radius, a primvar per attribute (``color`` also as
  ``displayColor``), springs as linear ``BasisCurves``, and each sheet of
  cloth as a ``Mesh`` under ``/motes/cloth`` (its points time-sampled);
  written by
  Pixar's ``usd-core`` (the ``usd`` extra).

The colliders of a 3-D bake (its scene's, or those a system built in
Python held: ``motes.bake(ps, ...)``) are exported beside the particles as
surfaces (``motes._surfaces``): ``colliders.vtp`` in the VTK folder (a
triangle mesh, cell data ``collider``: the collider's index in the scene;
listed in the ``.pvd`` as part 1 of every time step), ``colliders.ply``
in the PLY folder (``vertex`` x, y, z and ``face`` vertex_indices and
``collider``), and USD's own shapes under ``/motes/colliders`` (``Sphere``,
``Cube``, ``Capsule``, ``Cylinder``, ``Plane``, each named after its
collider and placed by translate, orient and scale operations; a triangle
mesh is a ``Mesh`` of its own points). A plane is
a square centred below the middle of every frame's particles, of half side
their largest extent (at least 1 m). CSV holds particles only.

Points are 3-D in every format: 2-D bakes get z = 0. An attribute whose
name is one of a format's own columns (``id``, ``x``, ...) is written there
as ``attribute.NAME``.

Every export is marked as such: a folder export holds ``.motes-export.json``
(its format and the files it writes), a file export has
``.NAME.motes-export.json`` beside it (its format and sha256). ``force``
replaces only a marked export of the same format whose files are all its
own (a folder holding anything else, a file changed since, a bake, any
other folder or file is refused); the source bake, a folder inside it or a
folder holding it is never an output.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from motes import _motes
from motes._errors import BakeError, InputError, SceneError
from motes._faces import frame_faces, sheets
from motes._surfaces import Surface, surfaces
from motes.bakes.reader import Bake, open_bake

__all__ = ["FORMATS", "export"]

FORMATS = ("vtk", "ply", "csv", "usd")


def _xyz(a: np.ndarray | None, n: int) -> np.ndarray:
    """(n, 3) copies of (n, dim) arrays: 2-D gets z = 0; missing arrays are zero."""
    if a is None:
        return np.zeros((n, 3))
    a = np.asarray(a)
    if a.shape[1] == 3:
        return np.array(a)
    return np.concatenate([a, np.zeros((n, 1), dtype=a.dtype)], axis=1)


MARKER = ".motes-export.json"
"""The marker file of a folder export; a file export's is ``.NAME`` + this, beside it."""


def _marker(out: Path, folder: bool) -> Path:
    return out / MARKER if folder else out.with_name(f".{out.name}{MARKER}")


def _read_marker(path: Path) -> dict[str, Any] | None:
    """The marker at ``path`` if it is a regular file of JSON we wrote, else None."""
    try:
        if not path.is_file() or path.is_symlink() or path.stat().st_size > 1 << 24:
            return None
        data = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError):
        return None
    return data if isinstance(data, dict) and data.get("motes_export") == 1 else None


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 22):
            h.update(chunk)
    return h.hexdigest()


def _write_marker(out: Path, fmt: str, folder: bool, source: Path, **fields: Any) -> None:
    data = {"motes_export": 1, "format": fmt, "motes_version": _motes.__version__}
    data.update(bake=str(source), **fields)
    _marker(out, folder).write_text(json.dumps(data, indent=1) + "\n")


def _check_not_the_bake(out: Path, source: Path) -> None:
    real_out = Path(os.path.realpath(out))
    real_src = Path(os.path.realpath(source))
    if real_out == real_src:
        raise InputError(f"{out}: is the bake being exported; choose another --out")
    if real_src in real_out.parents:
        raise InputError(
            f"{out}: is inside the bake being exported ({source}); choose another --out"
        )
    if real_out in real_src.parents:
        raise InputError(f"{out}: holds the bake being exported ({source}); choose another --out")


def _replace(out: Path, fmt: str, folder: bool) -> None:
    """Removes the earlier export ``out`` of format ``fmt``, or raises
    ``InputError`` if it is not one (then nothing is removed)."""
    what = "folder" if folder else "file"
    refusal = (
        f"{out}: exists and is not an earlier {fmt} export {what} of motes; --force replaces "
        "only those, so it is left alone"
    )
    if out.is_symlink():
        raise InputError(f"{out}: is a symbolic link; --force does not replace links")
    if folder and out.is_dir():
        entries = set(os.listdir(out))
        if not entries:
            out.rmdir()
            return
        marker = _read_marker(out / MARKER)
        if (
            marker is None
            or marker.get("format") != fmt
            or not isinstance(marker.get("files"), list)
        ):
            raise InputError(f"{refusal} (it has no {MARKER} marking a {fmt} export)")
        others = sorted(entries - set(map(str, marker["files"])) - {MARKER})
        if others:
            raise InputError(
                f"{out}: holds files the {fmt} export did not write ({', '.join(others[:5])}"
                f"{', ...' if len(others) > 5 else ''}); --force leaves it alone"
            )
        for name in sorted(entries - {MARKER}):
            p = out / name
            if p.is_symlink() or not p.is_file():
                raise InputError(f"{p}: is not a file the export wrote; --force leaves {out} alone")
        for name in sorted(entries - {MARKER}):
            (out / name).unlink()
        (out / MARKER).unlink()
        out.rmdir()
        return
    if not folder and out.is_file():
        marker = _read_marker(_marker(out, folder))
        if marker is None or marker.get("format") != fmt:
            raise InputError(f"{refusal} (no {_marker(out, folder).name} beside it)")
        if marker.get("sha256") is not None and marker.get("sha256") != _sha256(out):
            raise InputError(f"{out}: has changed since motes exported it; --force leaves it alone")
        out.unlink()
        _marker(out, folder).unlink()
        return
    raise InputError(refusal)


def _prepare(
    out: Path, fmt: str, force: bool, folder: bool, source: Path, files: list[str]
) -> None:
    _check_not_the_bake(out, source)
    if os.path.lexists(out):
        if not force:
            raise InputError(f"{out}: exists already; pass --force to replace an earlier export")
        _replace(out, fmt, folder)
    if folder:
        out.mkdir(parents=True)
        _write_marker(out, fmt, folder, source, files=files)
    else:
        out.parent.mkdir(parents=True, exist_ok=True)
        _write_marker(out, fmt, folder, source, sha256=None)


# -- what every format writes of a frame ----------------------------------------

RESERVED = {
    "vtk": {"velocity", "speed", "id"},
    "ply": {"x", "y", "z", "vx", "vy", "vz", "id"},
    "csv": {"frame", "time", "id", "x", "y", "z", "vx", "vy", "vz"},
    "usd": set(),
}
"""The names each format gives its own columns; an attribute of one of
these names is written as ``attribute.NAME`` (an attribute's own name has
no dot, so this never clashes)."""


def _column(fmt: str, name: str) -> str:
    return f"attribute.{name}" if name in RESERVED[fmt] else name


def _attribute_widths(bake: Bake) -> dict[str, int]:
    """Every attribute of the bake's frames, in the order they first appear,
    with its number of components (1 for (n,)); ``BakeError`` if one has
    different widths in two frames."""
    widths: dict[str, int] = {}
    for f in bake:
        for key, info in f.record["files"].items():
            if not key.startswith("attribute."):
                continue
            name = key[len("attribute.") :]
            k = 1 if len(info["shape"]) == 1 else int(info["shape"][1])
            if widths.setdefault(name, k) != k:
                raise BakeError(
                    f"{bake.path}: frame {f.index}: attribute {name!r} has {k} components, "
                    f"{widths[name]} in an earlier frame"
                )
    return widths


class _Colliders:
    """The colliders' surfaces as given (``shapes``), and where each frame
    puts them (``at``): the bake's stored poses (format version 4), or the
    engine's poses of the scene's motions (earlier versions)."""

    def __init__(self, shapes: list[Surface], origins: list[np.ndarray], poses: list[Any]):
        self.shapes, self.origins, self.poses = shapes, origins, poses
        rows = [p.rows() for p in poses]
        self.moving = bool(shapes) and not _same_over_frames(rows)
        """Whether any collider moves over the frames (then each frame has its own surfaces)."""

    def __bool__(self) -> bool:
        return bool(self.shapes)

    def at(self, position: int) -> list[Surface]:
        """The surfaces at the frame in ``position`` of the bake's frames."""
        pose = self.poses[position]
        return [
            s.posed(self.origins[s.index], pose.positions[s.index], pose.rotations[s.index])
            for s in self.shapes
        ]


_NO_COLLIDERS = _Colliders([], [], [])


def _surfaces_of(bake: Bake) -> _Colliders:
    """The surfaces of the colliders of the bake (3-D only), the planes
    placed and sized by every frame's particles, and their poses."""
    if bake.dim != 3 or not len(bake):
        return _NO_COLLIDERS
    try:
        geometry = bake.colliders
        poses = [bake.collider_poses(i) for i in range(len(bake))]
    except SceneError as e:  # a mesh file the scene names is no longer where it was
        warnings.warn(f"{bake.path}: the colliders are left out of the export: {e}", stacklevel=3)
        return _NO_COLLIDERS
    if not geometry:
        return _NO_COLLIDERS
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for f in bake:
        if f.n:
            x = np.asarray(f.positions, dtype=np.float64)
            lo, hi = np.minimum(lo, x.min(axis=0)), np.maximum(hi, x.max(axis=0))
    if not np.all(np.isfinite(lo)):
        lo = hi = np.zeros(3)
    extent = max(float(np.max(hi - lo)), 1.0)
    shapes = surfaces([g.part() for g in geometry], 3, (lo + hi) / 2, extent)
    return _Colliders(shapes, [g.origin for g in geometry], poses)


def _colliders_file(kind: str, moving: bool, index: int) -> str:
    """The file of the colliders' surfaces at frame ``index``: one for
    every frame when none moves."""
    return f"colliders_{index:06d}.{kind}" if moving else f"colliders.{kind}"


def _components(a: np.ndarray) -> np.ndarray:
    """(n, k) view of an (n,) or (n, k) attribute (n may be 0)."""
    return a.reshape(a.shape[0], int(np.prod(a.shape[1:], dtype=np.int64)))


# -- VTK -----------------------------------------------------------------

_VTK_TYPES = {"<f8": "Float64", "<f4": "Float32", "<i8": "Int64", "<u8": "UInt64"}


def _vtk_array(a: np.ndarray, name: str | None, components: int = 1) -> str:
    a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
    raw = a.tobytes()
    payload = np.uint64(len(raw)).tobytes() + raw  # header_type="UInt64"
    attrs = f' Name="{name}"' if name else ""
    if components > 1:
        attrs += f' NumberOfComponents="{components}"'
    return (
        f'<DataArray type="{_VTK_TYPES[a.dtype.str]}"{attrs} format="binary">'
        f"{base64.b64encode(payload).decode('ascii')}</DataArray>"
    )


def _vtp(
    x: np.ndarray,
    v: np.ndarray,
    ids: np.ndarray,
    springs: np.ndarray,
    attributes: dict[str, np.ndarray],
    faces: np.ndarray | None = None,
) -> str:
    n, m = len(x), len(springs)
    faces = np.zeros((0, 3), dtype=np.int64) if faces is None else faces
    cells = np.arange(n, dtype=np.int64)
    speed = np.sqrt(np.einsum("ij,ij->i", v, v))
    point_data = [
        _vtk_array(v, "velocity", 3),
        _vtk_array(speed, "speed"),
        _vtk_array(np.asarray(ids, dtype=np.uint64), "id"),
    ]
    for name, a in attributes.items():
        c = _components(np.asarray(a))
        point_data.append(_vtk_array(c, _column("vtk", name), c.shape[1]))
    return "\n".join(
        [
            '<?xml version="1.0"?>',
            '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
            "<PolyData>",
            f'<Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="{m}" '
            f'NumberOfStrips="0" NumberOfPolys="{len(faces)}">',
            '<PointData Scalars="speed" Vectors="velocity">',
            *point_data,
            "</PointData>",
            "<Points>",
            _vtk_array(x, "Points", 3),
            "</Points>",
            "<Verts>",
            _vtk_array(cells, "connectivity"),
            _vtk_array(cells + 1, "offsets"),
            "</Verts>",
            "<Lines>",
            _vtk_array(springs.astype(np.int64).ravel(), "connectivity"),
            _vtk_array(np.arange(1, m + 1, dtype=np.int64) * 2, "offsets"),
            "</Lines>",
            *(
                [
                    "<Polys>",  # cloth: the triangles of its sheets (motes._faces)
                    _vtk_array(faces.astype(np.int64).ravel(), "connectivity"),
                    _vtk_array(np.arange(1, len(faces) + 1, dtype=np.int64) * 3, "offsets"),
                    "</Polys>",
                ]
                if len(faces)
                else []
            ),
            "</Piece>",
            "</PolyData>",
            "</VTKFile>",
            "",
        ]
    )


def _vtp_surfaces(shapes: list[Surface]) -> str:
    """The colliders' triangle meshes as one PolyData, cell data ``collider``."""
    offsets = np.cumsum([0] + [len(s.vertices) for s in shapes])
    x = np.concatenate([s.vertices for s in shapes]).astype(np.float64)
    tri = np.concatenate([s.triangles + o for s, o in zip(shapes, offsets, strict=False)])
    which = np.concatenate(
        [np.full(len(s.triangles), i, dtype=np.int64) for i, s in enumerate(shapes)]
    )
    m = len(tri)
    return "\n".join(
        [
            '<?xml version="1.0"?>',
            '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
            "<PolyData>",
            f'<Piece NumberOfPoints="{len(x)}" NumberOfVerts="0" NumberOfLines="0" '
            f'NumberOfStrips="0" NumberOfPolys="{m}">',
            '<CellData Scalars="collider">',
            _vtk_array(which, "collider"),
            "</CellData>",
            "<Points>",
            _vtk_array(x, "Points", 3),
            "</Points>",
            "<Polys>",
            _vtk_array(tri.astype(np.int64).ravel(), "connectivity"),
            _vtk_array(np.arange(1, m + 1, dtype=np.int64) * 3, "offsets"),
            "</Polys>",
            "</Piece>",
            "</PolyData>",
            "</VTKFile>",
            "",
        ]
    )


def _faces_of(cloth: list[tuple[str, np.ndarray]], ids: np.ndarray) -> np.ndarray:
    """The triangles of every sheet of cloth alive in a frame of ``ids``."""
    parts = [frame_faces(t, np.asarray(ids)) for _, t in cloth]
    return np.concatenate(parts) if parts else np.zeros((0, 3), dtype=np.int64)


def _export_vtk(bake: Bake, out: Path, shapes: _Colliders) -> Path:
    _attribute_widths(bake)
    cloth = sheets(bake)
    if shapes and not shapes.moving:
        (out / "colliders.vtp").write_text(_vtp_surfaces(shapes.at(0)))
    entries = []
    for k, f in enumerate(bake):
        name = f"frame_{f.index:06d}.vtp"
        x = _xyz(f.positions, f.n)
        v = _xyz(f.velocities, f.n).astype(x.dtype)
        faces = _faces_of(cloth, f.ids)
        (out / name).write_text(_vtp(x, v, f.ids, f.springs, f.attributes, faces))
        entries.append(f'<DataSet timestep="{f.time!r}" part="0" file="{name}"/>')
        if shapes:
            surfaces_file = _colliders_file("vtp", shapes.moving, f.index)
            if shapes.moving:
                (out / surfaces_file).write_text(_vtp_surfaces(shapes.at(k)))
            entries.append(f'<DataSet timestep="{f.time!r}" part="1" file="{surfaces_file}"/>')
    pvd = "\n".join(
        [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian">',
            "<Collection>",
            *entries,
            "</Collection>",
            "</VTKFile>",
            "",
        ]
    )
    (out / "series.pvd").write_text(pvd)
    return out / "series.pvd"


# -- PLY -----------------------------------------------------------------

_PLY_TYPES = {"<f8": "double", "<f4": "float", "<i4": "int"}


def _ply_id_type(bake: Bake) -> str:
    """``<i4`` (PLY ``int``) when every id fits, else ``<f8`` (PLY ``double``,
    exact below 2**53): PLY has no 64-bit integers."""
    top = max((int(f.ids[-1]) for f in bake if f.n), default=0)
    return "<i4" if top < 2**31 else "<f8"


def _ply_surfaces(shapes: list[Surface], path: Path, comment: str = "") -> None:
    """The colliders' triangle meshes as one binary PLY mesh."""
    offsets = np.cumsum([0] + [len(s.vertices) for s in shapes])
    x = np.concatenate([s.vertices for s in shapes]).astype("<f8")
    tri = np.concatenate([s.triangles + o for s, o in zip(shapes, offsets, strict=False)])
    vertex = np.empty(len(x), dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8")])
    vertex["x"], vertex["y"], vertex["z"] = x[:, 0], x[:, 1], x[:, 2]
    face = np.empty(
        len(tri), dtype=[("count", "u1"), ("vertex_indices", "<i4", (3,)), ("collider", "<i4")]
    )
    face["count"] = 3
    face["vertex_indices"] = tri
    face["collider"] = np.concatenate(
        [np.full(len(s.triangles), i, dtype=np.int32) for i, s in enumerate(shapes)]
    )
    header = "\n".join(
        [
            "ply",
            "format binary_little_endian 1.0",
            "comment motes colliders: " + ", ".join(f"{i} {s.name}" for i, s in enumerate(shapes)),
            *([comment] if comment else []),
            f"element vertex {len(x)}",
            "property double x",
            "property double y",
            "property double z",
            f"element face {len(tri)}",
            "property list uchar int vertex_indices",
            "property int collider",
            "end_header",
            "",
        ]
    )
    with open(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(vertex.tobytes())
        fh.write(face.tobytes())


def _export_ply(bake: Bake, out: Path, shapes: _Colliders) -> Path:
    id_type = _ply_id_type(bake)
    _attribute_widths(bake)
    cloth = sheets(bake)
    if shapes and not shapes.moving:
        _ply_surfaces(shapes.at(0), out / "colliders.ply")
    for k, f in enumerate(bake):
        if shapes.moving:
            _ply_surfaces(
                shapes.at(k),
                out / _colliders_file("ply", True, f.index),
                f"comment motes bake frame {f.index} time {f.time!r}",
            )
        n = f.n
        x = _xyz(f.positions, n)
        v = _xyz(f.velocities, n).astype(x.dtype)
        t = "<f8" if x.dtype == np.float64 else "<f4"
        fields: list[tuple[str, str, np.ndarray]] = []
        for i, c in enumerate("xyz"):
            fields.append((c, t, x[:, i]))
        for i, c in enumerate("xyz"):
            fields.append(("v" + c, t, v[:, i]))
        fields.append(("id", id_type, np.asarray(f.ids)))
        for name, a in f.attributes.items():
            parts = _components(np.asarray(a))
            column = _column("ply", name)
            for j in range(parts.shape[1]):
                label = column if parts.shape[1] == 1 else f"{column}[{j}]"
                fields.append((label, parts.dtype.newbyteorder("<").str, parts[:, j]))
        vertex = np.empty(n, dtype=[(label, kind) for label, kind, _ in fields])
        for label, _, values in fields:
            vertex[label] = values
        springs = f.springs.astype("<i4")
        edge = np.empty(len(springs), dtype=[("vertex1", "<i4"), ("vertex2", "<i4")])
        edge["vertex1"], edge["vertex2"] = springs[:, 0], springs[:, 1]
        faces = _faces_of(cloth, f.ids)
        face = np.empty(len(faces), dtype=[("k", "u1"), ("v", "<i4", (3,))])
        face["k"], face["v"] = 3, faces
        header = "\n".join(
            [
                "ply",
                "format binary_little_endian 1.0",
                f"comment motes bake frame {f.index} time {f.time!r}",
                f"element vertex {n}",
                *(f"property {_PLY_TYPES[kind]} {label}" for label, kind, _ in fields),
                f"element edge {len(springs)}",
                "property int vertex1",
                "property int vertex2",
                *(
                    [f"element face {len(faces)}", "property list uchar int vertex_indices"]
                    if cloth
                    else []
                ),
                "end_header",
                "",
            ]
        )
        with open(out / f"frame_{f.index:06d}.ply", "wb") as fh:
            fh.write(header.encode("ascii"))
            fh.write(vertex.tobytes())
            fh.write(edge.tobytes())
            if cloth:
                fh.write(face.tobytes())
    return out


# -- CSV -----------------------------------------------------------------


def _export_csv(bake: Bake, out: Path, shapes: _Colliders) -> Path:
    del shapes  # particles only
    axes = "xyz"[: bake.dim]
    has_v = bake.manifest["system"] == "particles"
    widths = _attribute_widths(bake)
    extra = []
    for name, k in widths.items():
        column = _column("csv", name)
        extra += [column] if k == 1 else [f"{column}[{j}]" for j in range(k)]
    cols = ["frame", "time", "id", *axes] + ([f"v{a}" for a in axes] if has_v else []) + extra
    number = f"%.{9 if bake.manifest['dtype'] == 'float32' else 17}g"
    with open(out, "w") as fh:
        fh.write(",".join(cols) + "\n")
        for f in bake:
            n = f.n
            attributes = f.attributes
            columns = [np.asarray(f.positions, dtype=np.float64).reshape(n, bake.dim)]
            if has_v:
                columns.append(np.asarray(f.velocities, dtype=np.float64).reshape(n, bake.dim))
            cells = [number] * (len(axes) * (2 if has_v else 1))
            for name, k in widths.items():
                if name in attributes:  # a frame without it leaves its cells empty
                    columns.append(_components(np.asarray(attributes[name], dtype=np.float64)))
                    cells += [number] * k
                else:
                    cells += [""] * k
            data = np.concatenate(columns, axis=1)
            row = f"{f.index},{f.time:.17g},%d," + ",".join(cells) + "\n"
            ids = np.asarray(f.ids).tolist()  # Python ints: every digit of a uint64
            for i in range(n):
                fh.write(row % (ids[i], *data[i]))
    return out


# -- USD -----------------------------------------------------------------


def _same_over_frames(arrays: list[np.ndarray]) -> bool:
    return all(np.array_equal(a, arrays[0]) for a in arrays[1:])


def _widths_of_sets(bake: Bake, ids: np.ndarray) -> np.ndarray | None:
    """2 × each particle's ``particle_radius`` (m) from its set (the particles
    the scene made: ids below the count at frame 0; others 0), or None if no
    set has one."""
    radius = np.zeros(bake.n)
    has_radius = False
    for s in bake.sets:
        if s["particle_radius"] is not None:
            radius[s["start"] : s["start"] + s["count"]] = s["particle_radius"]
            has_radius = True
    if not has_radius:
        return None
    inside = ids < bake.n
    out = np.zeros(len(ids))
    out[inside] = radius[ids[inside].astype(np.int64)]
    return 2 * out


_USD_TYPES = {1: ("FloatArray", "FloatArray"), 2: ("Float2Array", "Vec2fArray")}
_USD_TYPES |= {3: ("Float3Array", "Vec3fArray"), 4: ("Float4Array", "Vec4fArray")}
"""Components -> (the Sdf value type name, the Vt array type) of a primvar."""


def _export_usd(bake: Bake, out: Path, shapes: _Colliders) -> Path:
    try:
        from pxr import Sdf, Usd, UsdGeom, Vt
    except ImportError:
        raise InputError(
            "USD export needs Pixar's usd-core: pip install 'motes[usd]' (or pip install usd-core)"
        ) from None
    widths_of = _attribute_widths(bake)
    stage = Usd.Stage.CreateNew(str(out))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    fps = float(bake.manifest["fps"])
    stage.SetTimeCodesPerSecond(fps)
    stage.SetFramesPerSecond(fps)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(max(len(bake) - 1, 0))
    root = UsdGeom.Xform.Define(stage, "/motes")
    stage.SetDefaultPrim(root.GetPrim())
    points = UsdGeom.Points.Define(stage, "/motes/particles")
    frames = list(bake)
    ids = [np.asarray(f.ids) for f in frames]
    springs = [f.springs for f in frames]
    # the same particles in every frame: ids, widths and spring counts written once,
    # as before populations changed; else one time sample per frame
    constant = _same_over_frames(ids)
    sampled_widths = not constant or "radius" in widths_of
    ids_attr = points.CreateIdsAttr()
    widths_attr = None
    curves = counts_attr = None
    if any(len(s) for s in springs):
        curves = UsdGeom.BasisCurves.Define(stage, "/motes/springs")
        curves.CreateTypeAttr(UsdGeom.Tokens.linear)
        counts_attr = curves.CreateCurveVertexCountsAttr()
    p_attr = points.CreatePointsAttr()
    v_attr = points.CreateVelocitiesAttr()
    prim = points.GetPrim()
    t_attr = prim.CreateAttribute("motes:time", Sdf.ValueTypeNames.Double)
    primvars = UsdGeom.PrimvarsAPI(prim)
    made: dict[str, Any] = {}
    for name, k in widths_of.items():
        if k in _USD_TYPES:  # USD has no float arrays of more components (docs/bakes.md)
            kind = getattr(Sdf.ValueTypeNames, _USD_TYPES[k][0])
            made[name] = primvars.CreatePrimvar(name, kind, UsdGeom.Tokens.vertex)
    display = None
    if widths_of.get("color") == 3:
        display = points.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
    default = Usd.TimeCode.Default()
    for i, f in enumerate(frames):
        once = default if constant else f.index
        n = f.n
        x = _xyz(f.positions, n).astype(np.float32)
        p_attr.Set(Vt.Vec3fArray.FromNumpy(x), f.index)
        if f.velocities is not None:
            v_attr.Set(Vt.Vec3fArray.FromNumpy(_xyz(f.velocities, n).astype(np.float32)), f.index)
        t_attr.Set(float(f.time), f.index)
        if not constant or i == 0:
            ids_attr.Set(Vt.Int64Array.FromNumpy(ids[i].astype(np.int64)), once)
        attributes = f.attributes
        if sampled_widths or i == 0:
            radius = attributes.get("radius")
            w = (
                2 * np.asarray(radius, dtype=np.float64)
                if radius is not None
                else _widths_of_sets(bake, ids[i])
            )
            if w is not None:
                widths_attr = widths_attr or points.CreateWidthsAttr()
                at = f.index if sampled_widths else default
                widths_attr.Set(Vt.FloatArray.FromNumpy(w.astype(np.float32)), at)
        for name, primvar in made.items():
            if name in attributes:
                a = np.asarray(attributes[name], dtype=np.float32)
                primvar.Set(getattr(Vt, _USD_TYPES[widths_of[name]][1]).FromNumpy(a), f.index)
        if display is not None and "color" in attributes:
            color = np.asarray(attributes["color"], dtype=np.float32)
            display.Set(Vt.Vec3fArray.FromNumpy(color), f.index)
        if curves is not None and counts_attr is not None:
            pairs = springs[i]
            if not constant or i == 0:
                counts = np.full(len(pairs), 2, dtype=np.int32)
                counts_attr.Set(Vt.IntArray.FromNumpy(counts), once)
            curves.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(x[pairs.ravel()]), f.index)
    _usd_cloth(stage, bake, frames, ids, constant)
    _usd_surfaces(stage, shapes, [f.index for f in frames])
    stage.GetRootLayer().Save()
    return out


def _usd_cloth(
    stage: Any, bake: Bake, frames: list[Any], ids: list[np.ndarray], constant: bool
) -> None:
    """Each sheet of cloth as a ``Mesh`` under ``/motes/cloth``, named after
    its set: its own points (the corners of its faces, in the frame's order)
    time-sampled, its triangles written once (or per frame when the
    particles change), double-sided, not subdivided."""
    import re

    from pxr import Usd, UsdGeom, Vt

    for name, triangles in sheets(bake):
        safe = re.sub(r"[^A-Za-z0-9_]", "_", name)
        mesh = UsdGeom.Mesh.Define(stage, f"/motes/cloth/{'_' if safe[:1].isdigit() else ''}{safe}")
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreateDoubleSidedAttr(True)
        counts_attr = mesh.CreateFaceVertexCountsAttr()
        indices_attr = mesh.CreateFaceVertexIndicesAttr()
        points_attr = mesh.CreatePointsAttr()
        for i, f in enumerate(frames):
            faces = frame_faces(triangles, ids[i])
            used, local = np.unique(faces, return_inverse=True)
            x = _xyz(f.positions, f.n)[used].astype(np.float32)
            points_attr.Set(Vt.Vec3fArray.FromNumpy(x), f.index)
            if not constant or i == 0:
                at = Usd.TimeCode.Default() if constant else f.index
                counts = np.full(len(faces), 3, dtype=np.int32)
                counts_attr.Set(Vt.IntArray.FromNumpy(counts), at)
                corners = local.reshape(-1).astype(np.int32)
                indices_attr.Set(Vt.IntArray.FromNumpy(corners), at)


def _usd_surfaces(stage: Any, colliders: _Colliders, codes: list[int]) -> None:
    """The colliders as USD's own shapes under ``/motes/colliders``, placed
    by translate and orient operations, time-sampled (a sample per frame,
    at the frame's time code ``codes``) when any collider moves."""
    import re

    from pxr import Gf, Usd, UsdGeom, Vt

    if not colliders:
        return
    shapes = colliders.shapes
    frames = [colliders.at(k) for k in range(len(codes))] if colliders.moving else []
    UsdGeom.Scope.Define(stage, "/motes/colliders")
    used: set[str] = set()
    for j, s in enumerate(colliders.at(0)):
        name = re.sub(r"[^A-Za-z0-9_]", "_", s.name)
        name = name if name[:1].isalpha() or name[:1] == "_" else f"_{name}"
        base, k = name, 1
        while name in used:
            name, k = f"{base}_{k}", k + 1
        used.add(name)
        path = f"/motes/colliders/{name}"
        if s.type == "sphere":
            prim: Any = UsdGeom.Sphere.Define(stage, path)
            prim.CreateRadiusAttr(s.size[0])
        elif s.type == "box":
            prim = UsdGeom.Cube.Define(stage, path)
            prim.CreateSizeAttr(2.0)
        elif s.type == "capsule":
            prim = UsdGeom.Capsule.Define(stage, path)
            prim.CreateRadiusAttr(s.size[0])
            prim.CreateHeightAttr(s.size[1])
            prim.CreateAxisAttr(UsdGeom.Tokens.y)
        elif s.type == "cylinder":
            prim = UsdGeom.Cylinder.Define(stage, path)
            prim.CreateRadiusAttr(s.size[0])
            prim.CreateHeightAttr(s.size[1])
            prim.CreateAxisAttr(UsdGeom.Tokens.y)
        elif s.type == "plane":
            prim = UsdGeom.Plane.Define(stage, path)
            prim.CreateWidthAttr(2 * s.size[0])
            prim.CreateLengthAttr(2 * s.size[0])
            prim.CreateAxisAttr(UsdGeom.Tokens.y)
            prim.CreateDoubleSidedAttr(True)
        elif s.type == "triangle_mesh":
            mesh = UsdGeom.Mesh.Define(stage, path)
            given = shapes[j]  # its own points as given; the pose by its xformOps
            mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(given.vertices.astype(np.float32)))
            mesh.CreateFaceVertexCountsAttr(
                Vt.IntArray.FromNumpy(np.full(len(s.triangles), 3, np.int32))
            )
            mesh.CreateFaceVertexIndicesAttr(
                Vt.IntArray.FromNumpy(s.triangles.astype(np.int32).ravel())
            )
            mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
            mesh.CreateDoubleSidedAttr(True)
            mesh.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(0.44, 0.66, 0.86)]))
            mesh.CreateDisplayOpacityAttr(Vt.FloatArray([0.3]))
            if not colliders.moving and np.array_equal(s.vertices, given.vertices):
                continue  # at rest where it is given: its points say where
            prim = mesh
        else:
            continue
        translate = prim.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble)
        orient = prim.AddOrientOp(UsdGeom.XformOp.PrecisionDouble)
        # a mesh's points are as given: its pose takes them from there (y -> p + R y)
        own = shapes[j] if s.type == "triangle_mesh" else None
        samples = (
            [(None, s)] if not frames else list(zip(codes, (f[j] for f in frames), strict=True))
        )
        if all(
            np.array_equal(p.center, s.center) and np.array_equal(p.rotation, s.rotation)
            for _, p in samples
        ):
            samples = [(None, s)]  # this one stays where it is: no time samples
        for code, placed in samples:
            at = Usd.TimeCode.Default() if code is None else code
            q = placed.rotation if own is None else _quaternion_over(placed.rotation, own.rotation)
            center = placed.center if own is None else _mesh_translation(own, placed)
            translate.Set(Gf.Vec3d(*center.tolist()), at)
            w, x, y, z = q.tolist()
            orient.Set(Gf.Quatd(w, Gf.Vec3d(x, y, z)), at)
        if s.type == "triangle_mesh":
            continue
        if s.type == "box":
            prim.AddScaleOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*s.size))
        prim.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(0.44, 0.66, 0.86)]))
        prim.CreateDisplayOpacityAttr(Vt.FloatArray([0.3]))


def _quaternion_over(q: np.ndarray, given: np.ndarray) -> np.ndarray:
    """The rotation that takes ``given`` to ``q`` (both unit, w x y z): q given*."""
    conj = np.array([given[0], -given[1], -given[2], -given[3]])
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = conj
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _mesh_translation(given: Surface, placed: Surface) -> np.ndarray:
    """The translation t of a mesh's pose: its given points y land at
    ``t + R y`` (R from the placed centre and rotation: its given centre,
    the origin, goes to ``placed.center``)."""
    out: np.ndarray = np.asarray(placed.center, dtype=np.float64) - np.asarray(given.center)
    return out


def export(
    bake: str | os.PathLike[str] | Bake,
    fmt: str,
    out: str | os.PathLike[str],
    *,
    force: bool = False,
) -> Path:
    """Exports every frame of ``bake`` as ``fmt`` (vtk, ply, csv or usd) to ``out``.

    vtk and ply write a folder of files, csv and usd one file. The bake is
    verified (checksums) before anything is written. ``out`` must not exist,
    or with ``force`` be an earlier export of the same format (marked by
    motes, see the module's text); it is never the bake, inside it or above
    it. Returns what was written (for vtk, the ``.pvd`` collection).
    """
    if fmt not in FORMATS:
        raise InputError(f"unknown export format {fmt!r}; valid formats are: {', '.join(FORMATS)}")
    b = bake if isinstance(bake, Bake) else open_bake(bake)
    path = Path(out)
    if fmt == "usd" and path.suffix not in (".usd", ".usda", ".usdc"):
        raise InputError(f"{path}: a USD file ends in .usd, .usda or .usdc")
    if fmt == "usd":
        try:
            import pxr  # noqa: F401
        except ImportError:
            raise InputError(
                "USD export needs Pixar's usd-core: pip install 'motes[usd]' (or pip install usd-core)"
            ) from None
    folder = fmt in ("vtk", "ply")
    files = [f"frame_{f.index:06d}.{'vtp' if fmt == 'vtk' else 'ply'}" for f in b]
    files += ["series.pvd"] if fmt == "vtk" else []
    shapes = _surfaces_of(b) if fmt != "csv" else _NO_COLLIDERS
    if folder and shapes:
        kind = "vtp" if fmt == "vtk" else "ply"
        files += sorted({_colliders_file(kind, shapes.moving, f.index) for f in b})
    _prepare(path, fmt, force, folder, b.path, files if folder else [])
    writers: dict[str, Callable[[Bake, Path, _Colliders], Path]] = {
        "vtk": _export_vtk,
        "ply": _export_ply,
        "csv": _export_csv,
        "usd": _export_usd,
    }
    written = writers[fmt](b, path, shapes)
    if not folder:  # the marker records what was written, for a later --force
        _write_marker(path, fmt, folder, b.path, sha256=_sha256(path))
    return written
