"""Exports of a bake whose particles are born and die: each frame written
with its own count, ids and attributes, read back with readers that are not
motes' (vtk, plyfile, Python's csv module, pxr) and compared with the
bake's frames read through ``numpy.load`` of its files."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import living
import numpy as np
import plyfile
import pytest
from pxr import Usd, UsdGeom
from test_bake import small
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

import motes
from motes.bakes import writer


def _colors(ids: np.ndarray) -> np.ndarray:
    """(n, 3) a colour per particle, a function of its id."""
    i = ids.astype(np.float64)
    return np.stack([(i % 7) / 7, (i % 11) / 11, (i % 13) / 13], axis=1)


@pytest.fixture(scope="module")
def bake(tmp_path_factory) -> motes.Bake:
    """A living bake of 11 frames; frames 1.. also get a ``color`` of width 3
    (an attribute of several components, as emitters will give)."""
    out = tmp_path_factory.mktemp("living") / "living.bake"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(writer, "Runner", living.LivingRunner)
        motes.bake(small(duration=0.2), out)
    for k in range(1, 11):
        ids = np.load(out / "frames" / f"{k:06d}" / "ids.npy")
        living.rewrite_frame(out, k, {"attribute.color": _colors(ids)})
    b = motes.open_bake(out)
    assert len({f.n for f in b}) > 5, "the count changes from frame to frame"
    return b


def _np(bake: motes.Bake, k: int, key: str) -> np.ndarray:
    return np.load(bake.path / "frames" / f"{k:06d}" / f"{key}.npy")


def test_vtk_carries_each_frames_ids_and_attributes(bake, tmp_path):
    pvd = motes.export(bake, "vtk", tmp_path / "vtk")
    for f in bake:
        r = vtkXMLPolyDataReader()
        r.SetFileName(str(pvd.parent / f"frame_{f.index:06d}.vtp"))
        r.Update()
        poly = r.GetOutput()
        data = poly.GetPointData()
        assert poly.GetNumberOfPoints() == len(_np(bake, f.index, "ids"))
        assert np.array_equal(
            vtk_to_numpy(poly.GetPoints().GetData()), _np(bake, f.index, "positions")
        )
        ids = vtk_to_numpy(data.GetArray("id"))
        assert ids.dtype == np.uint64 and np.array_equal(ids, _np(bake, f.index, "ids"))
        names = {data.GetArrayName(i) for i in range(data.GetNumberOfArrays())}
        if f.index == 0:
            assert names == {"velocity", "speed", "id"}
            continue
        assert names == {"velocity", "speed", "id", "age", "temperature", "radius", "color"}
        for name in ("age", "temperature", "radius", "color"):
            assert np.array_equal(
                vtk_to_numpy(data.GetArray(name)), _np(bake, f.index, f"attribute.{name}")
            ), name
        assert data.GetArray("color").GetNumberOfComponents() == 3
        lines = vtk_to_numpy(poly.GetLines().GetConnectivityArray()).reshape(-1, 2)
        assert np.array_equal(lines, f.springs)


def test_ply_carries_each_frames_ids_and_attributes(bake, tmp_path):
    folder = motes.export(bake, "ply", tmp_path / "ply")
    for f in bake:
        v = plyfile.PlyData.read(folder / f"frame_{f.index:06d}.ply")["vertex"]
        ids = _np(bake, f.index, "ids")
        assert v.count == len(ids)
        assert np.array_equal(v["id"], ids)
        x = np.stack([v["x"], v["y"], v["z"]], axis=1)
        assert np.array_equal(x, _np(bake, f.index, "positions"))
        if f.index == 0:
            assert [p.name for p in v.properties] == ["x", "y", "z", "vx", "vy", "vz", "id"]
            continue
        assert np.array_equal(v["temperature"], _np(bake, f.index, "attribute.temperature"))
        color = np.stack([v[f"color[{j}]"] for j in range(3)], axis=1)
        assert np.array_equal(color, _colors(ids))


def test_csv_carries_each_frames_ids_and_attributes(bake, tmp_path):
    path = motes.export(bake, "csv", tmp_path / "living.csv")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == [
        "frame", "time", "id", "x", "y", "z", "vx", "vy", "vz",
        "age", "temperature", "radius", "color[0]", "color[1]", "color[2]",
    ]  # fmt: skip
    assert len(rows) == sum(len(_np(bake, f.index, "ids")) for f in bake)
    for f in bake:
        mine = [r for r in rows if int(r["frame"]) == f.index]
        ids = _np(bake, f.index, "ids")
        assert [int(r["id"]) for r in mine] == ids.tolist()
        x = np.array([[float(r[c]) for c in "xyz"] for r in mine])
        assert np.array_equal(x, _np(bake, f.index, "positions"))
        if f.index == 0:  # no attributes yet: empty cells
            assert {r["temperature"] for r in mine} == {""}
            continue
        t = np.array([float(r["temperature"]) for r in mine])
        assert np.array_equal(t, _np(bake, f.index, "attribute.temperature"))
        c = np.array([[float(r[f"color[{j}]"]) for j in range(3)] for r in mine])
        assert np.array_equal(c, _colors(ids))


def test_usd_points_carry_time_sampled_ids_widths_and_primvars(bake, tmp_path):
    path = motes.export(bake, "usd", tmp_path / "living.usda")
    stage = Usd.Stage.Open(str(path))
    points = UsdGeom.Points(stage.GetPrimAtPath("/motes/particles"))
    primvars = UsdGeom.PrimvarsAPI(points.GetPrim())
    assert points.GetIdsAttr().GetTimeSamples() == list(range(len(bake)))
    for f in bake:
        ids = _np(bake, f.index, "ids")
        got = np.array(points.GetIdsAttr().Get(f.index))
        assert np.array_equal(got, ids.astype(np.int64))
        x = np.array(points.GetPointsAttr().Get(f.index))
        assert x.shape == (len(ids), 3)
        assert np.allclose(x, _np(bake, f.index, "positions"), rtol=1e-6, atol=1e-7)
        if f.index == 0:
            continue
        radius = _np(bake, f.index, "attribute.radius")
        widths = np.array(points.GetWidthsAttr().Get(f.index))
        assert np.array_equal(widths, (2 * radius).astype(np.float32))
        t = np.array(primvars.GetPrimvar("temperature").Get(f.index))
        assert np.array_equal(t, _np(bake, f.index, "attribute.temperature").astype(np.float32))
        color = np.array(points.GetDisplayColorPrimvar().Get(f.index))
        assert np.array_equal(color, _colors(ids).astype(np.float32))
        assert np.array_equal(np.array(primvars.GetPrimvar("color").Get(f.index)), color)
        assert primvars.GetPrimvar("color").GetInterpolation() == UsdGeom.Tokens.vertex


def test_an_attribute_named_like_a_column_of_the_format_is_written_under_another_name(
    bake, tmp_path
):
    b = Path(shutil.copytree(bake.path, tmp_path / "b"))
    ids = np.load(b / "frames" / "000003" / "ids.npy")
    x = np.arange(len(ids), dtype=np.float64)
    living.rewrite_frame(b, 3, {"attribute.x": x, "attribute.id": -x})
    path = motes.export(b, "csv", tmp_path / "c.csv")
    with open(path, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["frame"] == "3"]
    assert [float(r["attribute.x"]) for r in rows] == x.tolist()
    assert [float(r["attribute.id"]) for r in rows] == (-x).tolist()
    assert [int(r["id"]) for r in rows] == ids.tolist()
    v = plyfile.PlyData.read(motes.export(b, "ply", tmp_path / "ply") / "frame_000003.ply")
    assert np.array_equal(v["vertex"]["attribute.x"], x)
    assert np.array_equal(v["vertex"]["id"], ids)
