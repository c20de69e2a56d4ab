"""Exports of a bake to the formats other tools read.

- ``vtk``: a VTK XML PolyData file (``.vtp``) per frame and a ``.pvd``
  collection with the frame times, for ParaView; particles are vertices,
  springs are lines; point data ``velocity``, ``speed`` and ``id``.
- ``ply``: a binary PLY file per frame (Blender, MeshLab): ``vertex`` with
  x, y, z, vx, vy, vz, id, and ``edge`` (vertex1, vertex2) for the springs.
- ``csv``: one file, a row per particle and frame:
  ``frame,time,id,x,y,z,vx,vy,vz`` (full precision).
- ``usd``: one stage with a ``UsdGeomPoints`` prim whose points and
  velocities are time-sampled (one time code per frame), ids, widths where
  the sets have a radius, and springs as linear ``BasisCurves``; written by
  Pixar's ``usd-core`` (the ``usd`` extra).

Points are 3-D in every format: 2-D bakes get z = 0.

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
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from motes import _motes
from motes._errors import InputError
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


# -- VTK -----------------------------------------------------------------

_VTK_TYPES = {"<f8": "Float64", "<f4": "Float32", "<i8": "Int64"}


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


def _vtp(x: np.ndarray, v: np.ndarray, springs: np.ndarray) -> str:
    n, m = len(x), len(springs)
    ids = np.arange(n, dtype=np.int64)
    speed = np.sqrt(np.einsum("ij,ij->i", v, v))
    return "\n".join(
        [
            '<?xml version="1.0"?>',
            '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
            "<PolyData>",
            f'<Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="{m}" '
            'NumberOfStrips="0" NumberOfPolys="0">',
            '<PointData Scalars="speed" Vectors="velocity">',
            _vtk_array(v, "velocity", 3),
            _vtk_array(speed, "speed"),
            _vtk_array(ids, "id"),
            "</PointData>",
            "<Points>",
            _vtk_array(x, "Points", 3),
            "</Points>",
            "<Verts>",
            _vtk_array(ids, "connectivity"),
            _vtk_array(ids + 1, "offsets"),
            "</Verts>",
            "<Lines>",
            _vtk_array(springs.astype(np.int64).ravel(), "connectivity"),
            _vtk_array(np.arange(1, m + 1, dtype=np.int64) * 2, "offsets"),
            "</Lines>",
            "</Piece>",
            "</PolyData>",
            "</VTKFile>",
            "",
        ]
    )


def _export_vtk(bake: Bake, out: Path) -> Path:
    springs = bake.springs
    entries = []
    for f in bake:
        name = f"frame_{f.index:06d}.vtp"
        x = _xyz(f.positions, bake.n)
        v = _xyz(f.velocities, bake.n).astype(x.dtype)
        (out / name).write_text(_vtp(x, v, springs))
        entries.append(f'<DataSet timestep="{f.time!r}" part="0" file="{name}"/>')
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


def _export_ply(bake: Bake, out: Path) -> Path:
    springs = bake.springs.astype("<i4")
    for f in bake:
        x = _xyz(f.positions, bake.n)
        v = _xyz(f.velocities, bake.n).astype(x.dtype)
        kind = "double" if x.dtype == np.float64 else "float"
        t = "<f8" if x.dtype == np.float64 else "<f4"
        vertex = np.empty(
            bake.n,
            dtype=[(c, t) for c in ("x", "y", "z", "vx", "vy", "vz")] + [("id", "<i4")],
        )
        for i, c in enumerate("xyz"):
            vertex[c] = x[:, i]
            vertex["v" + c] = v[:, i]
        vertex["id"] = np.arange(bake.n)
        edge = np.empty(len(springs), dtype=[("vertex1", "<i4"), ("vertex2", "<i4")])
        edge["vertex1"], edge["vertex2"] = springs[:, 0], springs[:, 1]
        header = "\n".join(
            [
                "ply",
                "format binary_little_endian 1.0",
                f"comment motes bake frame {f.index} time {f.time!r}",
                f"element vertex {bake.n}",
                *(f"property {kind} {c}" for c in ("x", "y", "z", "vx", "vy", "vz")),
                "property int id",
                f"element edge {len(springs)}",
                "property int vertex1",
                "property int vertex2",
                "end_header",
                "",
            ]
        )
        with open(out / f"frame_{f.index:06d}.ply", "wb") as fh:
            fh.write(header.encode("ascii"))
            fh.write(vertex.tobytes())
            fh.write(edge.tobytes())
    return out


# -- CSV -----------------------------------------------------------------


def _export_csv(bake: Bake, out: Path) -> Path:
    axes = "xyz"[: bake.dim]
    has_v = bake.manifest["system"] == "particles"
    cols = ["frame", "time", "id", *axes] + ([f"v{a}" for a in axes] if has_v else [])
    ids = np.arange(bake.n)
    digits = 9 if bake.manifest["dtype"] == "float32" else 17
    with open(out, "w") as fh:
        fh.write(",".join(cols) + "\n")
        for f in bake:
            parts = [np.full(bake.n, f.index), np.full(bake.n, f.time), ids]
            data = np.column_stack(
                [np.asarray(f.positions, dtype=np.float64)]
                + ([np.asarray(f.velocities, dtype=np.float64)] if has_v else [])
            )
            fmt = ["%d", "%.17g", "%d"] + [f"%.{digits}g"] * data.shape[1]
            np.savetxt(fh, np.column_stack(parts + [data]), fmt=fmt, delimiter=",")
    return out


# -- USD -----------------------------------------------------------------


def _export_usd(bake: Bake, out: Path) -> Path:
    try:
        from pxr import Gf, Sdf, Usd, UsdGeom, Vt
    except ImportError:
        raise InputError(
            "USD export needs Pixar's usd-core: pip install 'motes[usd]' (or pip install usd-core)"
        ) from None
    del Gf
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
    points.CreateIdsAttr(Vt.Int64Array.FromNumpy(np.arange(bake.n, dtype=np.int64)))
    radius = np.zeros(bake.n)
    has_radius = False
    for s in bake.sets:
        if s["particle_radius"] is not None:
            radius[s["start"] : s["start"] + s["count"]] = s["particle_radius"]
            has_radius = True
    if has_radius:
        points.CreateWidthsAttr(Vt.FloatArray.FromNumpy((2 * radius).astype(np.float32)))
    springs = bake.springs
    curves = None
    if len(springs):
        curves = UsdGeom.BasisCurves.Define(stage, "/motes/springs")
        curves.CreateTypeAttr(UsdGeom.Tokens.linear)
        curves.CreateCurveVertexCountsAttr(
            Vt.IntArray.FromNumpy(np.full(len(springs), 2, dtype=np.int32))
        )
    p_attr = points.CreatePointsAttr()
    v_attr = points.CreateVelocitiesAttr()
    prim = points.GetPrim()
    t_attr = prim.CreateAttribute("motes:time", Sdf.ValueTypeNames.Double)
    for f in bake:
        x = _xyz(f.positions, bake.n).astype(np.float32)
        p_attr.Set(Vt.Vec3fArray.FromNumpy(x), f.index)
        if f.velocities is not None:
            v_attr.Set(
                Vt.Vec3fArray.FromNumpy(_xyz(f.velocities, bake.n).astype(np.float32)), f.index
            )
        t_attr.Set(float(f.time), f.index)
        if curves is not None:
            curves.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(x[springs.ravel()]), f.index)
    stage.GetRootLayer().Save()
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
    _prepare(path, fmt, force, folder, b.path, files if folder else [])
    writers: dict[str, Callable[[Bake, Path], Path]] = {
        "vtk": _export_vtk,
        "ply": _export_ply,
        "csv": _export_csv,
        "usd": _export_usd,
    }
    written = writers[fmt](b, path)
    if not folder:  # the marker records what was written, for a later --force
        _write_marker(path, fmt, folder, b.path, sha256=_sha256(path))
    return written
