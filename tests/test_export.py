"""Exports read back with independent readers: vtk, plyfile, pxr, csv."""

from __future__ import annotations

import csv
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import plyfile
import pytest
from pxr import Usd, UsdGeom
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

import motes

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cloth(tmp_path_factory):
    text = (ROOT / "scenes" / "cloth.toml").read_text()
    text = text.replace("counts = [48, 1, 48]", "counts = [12, 1, 10]").replace(
        "indices = [0, 47]", "indices = [0, 11]"
    )
    text = text.replace("duration = 3.0", "duration = 0.2")
    out = tmp_path_factory.mktemp("cloth") / "cloth.bake"
    return motes.bake(motes.Scene.from_toml(text), out)


@pytest.fixture(scope="module")
def flow2d(tmp_path_factory):
    text = (ROOT / "scenes" / "flow.toml").read_text()
    text = text.replace("duration = 12.566370614359172", "duration = 0.2").replace(
        "count = 2000", "count = 50"
    )
    out = tmp_path_factory.mktemp("flow") / "flow.bake"
    return motes.bake(motes.Scene.from_toml(text), out)


def test_vtk_series_reads_back_with_vtk(cloth, tmp_path):
    pvd = motes.export(cloth, "vtk", tmp_path / "vtk")
    entries = ET.parse(pvd).getroot().find("Collection")
    assert entries is not None
    times = [float(e.get("timestep", "nan")) for e in entries]
    assert times == cloth.times.tolist()
    for e, frame in zip(entries, cloth, strict=True):
        r = vtkXMLPolyDataReader()
        r.SetFileName(str(pvd.parent / e.get("file", "")))
        r.Update()
        poly = r.GetOutput()
        assert np.array_equal(vtk_to_numpy(poly.GetPoints().GetData()), frame.positions)
        v = vtk_to_numpy(poly.GetPointData().GetArray("velocity"))
        assert np.array_equal(v, frame.velocities)
        speed = vtk_to_numpy(poly.GetPointData().GetArray("speed"))
        assert np.allclose(speed, np.linalg.norm(frame.velocities, axis=1))
        lines = vtk_to_numpy(poly.GetLines().GetConnectivityArray()).reshape(-1, 2)
        assert np.array_equal(lines, cloth.springs)
        assert poly.GetNumberOfVerts() == cloth.n


def test_vtk_of_a_2d_bake_gets_z_zero(flow2d, tmp_path):
    pvd = motes.export(flow2d, "vtk", tmp_path / "vtk")
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(pvd.parent / "frame_000003.vtp"))
    r.Update()
    x = vtk_to_numpy(r.GetOutput().GetPoints().GetData())
    assert np.array_equal(x[:, :2], flow2d[3].positions) and not x[:, 2].any()


def test_ply_reads_back_with_plyfile(cloth, tmp_path):
    folder = motes.export(cloth, "ply", tmp_path / "ply")
    for frame in cloth:
        ply = plyfile.PlyData.read(folder / f"frame_{frame.index:06d}.ply")
        v = ply["vertex"]
        assert np.array_equal(np.stack([v["x"], v["y"], v["z"]], axis=1), frame.positions)
        assert np.array_equal(np.stack([v["vx"], v["vy"], v["vz"]], axis=1), frame.velocities)
        assert np.array_equal(v["id"], np.arange(cloth.n))
        e = ply["edge"]
        assert np.array_equal(np.stack([e["vertex1"], e["vertex2"]], axis=1), cloth.springs)


def test_csv_reads_back_with_the_csv_module(cloth, tmp_path):
    path = motes.export(cloth, "csv", tmp_path / "cloth.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(cloth) * cloth.n
    assert list(rows[0]) == ["frame", "time", "id", "x", "y", "z", "vx", "vy", "vz"]
    for frame in (cloth[0], cloth[-1]):
        mine = [r for r in rows if int(r["frame"]) == frame.index]
        x = np.array([[float(r[c]) for c in "xyz"] for r in mine])
        v = np.array([[float(r["v" + c]) for c in "xyz"] for r in mine])
        assert np.array_equal(x, frame.positions), "17 digits round-trip float64"
        assert np.array_equal(v, frame.velocities)
        assert float(mine[0]["time"]) == frame.time


def test_usd_reads_back_with_pxr(cloth, tmp_path):
    path = motes.export(cloth, "usd", tmp_path / "cloth.usdc")
    stage = Usd.Stage.Open(str(path))
    assert stage.GetTimeCodesPerSecond() == cloth.manifest["fps"]
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    points = UsdGeom.Points(stage.GetPrimAtPath("/motes/particles"))
    assert np.array_equal(np.array(points.GetIdsAttr().Get()), np.arange(cloth.n))
    samples = points.GetPointsAttr().GetTimeSamples()
    assert samples == list(range(len(cloth)))
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/motes/springs"))
    assert len(curves.GetCurveVertexCountsAttr().Get()) == len(cloth.springs)
    for frame in cloth:
        x = np.array(points.GetPointsAttr().Get(frame.index))
        v = np.array(points.GetVelocitiesAttr().Get(frame.index))
        assert np.allclose(x, frame.positions, rtol=1e-6, atol=1e-7), "float32 in USD"
        assert np.allclose(v, frame.velocities, rtol=1e-6, atol=1e-6)
        ends = np.array(curves.GetPointsAttr().Get(frame.index)).reshape(-1, 2, 3)
        assert np.allclose(ends[:, 0], frame.positions[cloth.springs[:, 0]], atol=1e-6)
        t = points.GetPrim().GetAttribute("motes:time").Get(frame.index)
        assert t == frame.time


def test_export_cli_refuses_existing_output_and_bad_formats(cloth, tmp_path):
    out = tmp_path / "c.csv"
    out.write_text("mine")

    def run(*args):
        return subprocess.run(
            [sys.executable, "-m", "motes", "export", str(cloth.path), *args],
            capture_output=True,
            text=True,
        )

    r = run("--format", "csv", "--out", str(out))
    assert r.returncode == 2 and "exists already" in r.stderr and out.read_text() == "mine"
    r = run("--format", "csv", "--out", str(out), "--force")  # not an export: kept
    assert r.returncode == 2 and "not an earlier csv export" in r.stderr
    assert out.read_text() == "mine"
    ours = tmp_path / "ours.csv"
    assert run("--format", "csv", "--out", str(ours)).returncode == 0
    r = run("--format", "csv", "--out", str(ours), "--force")  # an earlier export: replaced
    assert r.returncode == 0, r.stderr
    r = run("--format", "obj", "--out", str(out))
    assert r.returncode == 2 and "invalid choice" in r.stderr
    r = run("--format", "usd", "--out", str(tmp_path / "c.abc"))
    assert r.returncode == 2 and ".usd, .usda or .usdc" in r.stderr


def test_csv_of_a_2d_flow_bake_has_positions_only(flow2d, tmp_path):
    path = motes.export(flow2d, "csv", tmp_path / "flow.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["frame", "time", "id", "x", "y"]
    last = [r for r in rows if int(r["frame"]) == flow2d[-1].index]
    x = np.array([[float(r["x"]), float(r["y"])] for r in last])
    assert np.array_equal(x, flow2d[-1].positions)
