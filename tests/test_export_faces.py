"""Cloth exported as surfaces: the triangles of a grid sheet written as PLY
faces, VTK polygons and a USD Mesh, read back with plyfile, VTK and pxr and
checked against the grid's closed forms (count, area, normals) and against
the springs (every edge of a face is a structural or shear spring)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import plyfile
import pytest
from pxr import Usd, UsdGeom
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkFiltersCore import vtkMassProperties, vtkTriangleFilter
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

import motes
from motes._faces import grid_triangles

ROOT = Path(__file__).resolve().parents[1]
NX, NZ, SPACING = 7, 5, 0.02  # the sheet below: counts [NX, 1, NZ], 2 cm apart
CELLS = (NX - 1) * (NZ - 1)
RADIUS = 0.004  # m, the sheet's particle_radius


@pytest.fixture(scope="module")
def cloth(tmp_path_factory):
    text = (ROOT / "scenes" / "cloth.toml").read_text()
    text = text.replace("counts = [48, 1, 48]", f"counts = [{NX}, 1, {NZ}]").replace(
        "indices = [0, 47]", f"indices = [0, {NX - 1}]"
    )
    text = text.replace("duration = 3.0", "duration = 0.1")
    text = text.replace("spacing = 0.02 ", f"particle_radius = {RADIUS}\nspacing = 0.02 ")
    out = tmp_path_factory.mktemp("cloth") / "cloth.bake"
    return motes.bake(motes.Scene.from_toml(text), out)


def _areas(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Each triangle's normal times twice its area."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    return np.cross(b - a, c - a)


def _edges_are_springs(faces: np.ndarray, springs: np.ndarray) -> bool:
    pairs = {tuple(sorted(p)) for p in springs.tolist()}
    edges = {
        tuple(sorted(e)) for f in faces.tolist() for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))
    }
    return edges <= pairs


def _check_rest_sheet(x: np.ndarray, faces: np.ndarray) -> None:
    """Frame 0: the flat grid, each face half a cell, normals along +y."""
    assert faces.shape == (2 * CELLS, 3)
    n = _areas(x, faces)
    assert np.allclose(np.linalg.norm(n, axis=1) / 2, SPACING**2 / 2)
    assert (n[:, 1] > 0).all() and np.allclose(n[:, [0, 2]], 0)
    assert len({tuple(sorted(f)) for f in faces.tolist()}) == len(faces)  # no face twice


def test_ply_faces(cloth, tmp_path):
    out = motes.export(cloth, "ply", tmp_path / "ply")
    for frame in cloth:
        ply = plyfile.PlyData.read(out / f"frame_{frame.index:06d}.ply")
        faces = np.stack(ply["face"]["vertex_indices"]).astype(np.int64)
        v = ply["vertex"]
        x = np.stack([v["x"], v["y"], v["z"]], axis=1)
        assert faces.shape == (2 * CELLS, 3)
        assert _edges_are_springs(faces, frame.springs)
        if frame.index == 0:
            _check_rest_sheet(x, faces)


def test_vtk_polygons(cloth, tmp_path):
    pvd = motes.export(cloth, "vtk", tmp_path / "vtk")
    entries = [e for e in ET.parse(pvd).getroot().iter("DataSet") if e.get("part") == "0"]
    assert len(entries) == len(cloth)
    for e, frame in zip(entries, cloth, strict=True):
        r = vtkXMLPolyDataReader()
        r.SetFileName(str(pvd.parent / e.get("file", "")))
        r.Update()
        poly = r.GetOutput()
        polys = poly.GetPolys()
        assert polys.GetNumberOfCells() == 2 * CELLS
        faces = vtk_to_numpy(polys.GetConnectivityArray()).reshape(-1, 3)
        assert np.array_equal(np.diff(vtk_to_numpy(polys.GetOffsetsArray())), np.full(2 * CELLS, 3))
        assert _edges_are_springs(faces, frame.springs)
        if frame.index == 0:
            _check_rest_sheet(vtk_to_numpy(poly.GetPoints().GetData()), faces)
            # VTK's own area of the surface (its triangles only): the sheet's
            surface = vtkTriangleFilter()
            surface.SetInputData(poly)
            surface.PassVertsOff()
            surface.PassLinesOff()
            mass = vtkMassProperties()
            mass.SetInputConnection(surface.GetOutputPort())
            mass.Update()
            assert mass.GetSurfaceArea() == pytest.approx(CELLS * SPACING**2, rel=1e-5)


def test_usd_mesh_with_time_samples(cloth, tmp_path):
    out = motes.export(cloth, "usd", tmp_path / "cloth.usda")
    stage = Usd.Stage.Open(str(out))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/motes/cloth/cloth"))
    assert mesh
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get())
    faces = np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    assert counts.tolist() == [3] * (2 * CELLS)
    points = mesh.GetPointsAttr()
    assert points.GetTimeSamples() == [float(f.index) for f in cloth]
    for frame in cloth:
        x = np.array(points.Get(frame.index))
        # the mesh's points are the sheet's particles (all of them here), in order
        assert np.allclose(x, frame.positions, atol=1e-6)
        if frame.index == 0:
            _check_rest_sheet(x, faces)
    # the particles' widths: twice the set's particle_radius
    assert cloth.sets[0]["particle_radius"] == RADIUS
    widths = UsdGeom.Points(stage.GetPrimAtPath("/motes/particles")).GetWidthsAttr()
    assert np.allclose(np.array(widths.Get(0)), 2 * RADIUS)


def test_no_faces_without_a_sheet(tmp_path):
    text = (ROOT / "scenes" / "chain.toml").read_text().replace("duration = 6.0", "duration = 0.05")
    bake = motes.bake(motes.Scene.from_toml(text), tmp_path / "chain.bake")
    out = motes.export(bake, "ply", tmp_path / "ply")
    ply = plyfile.PlyData.read(out / "frame_000000.ply")
    assert [e.name for e in ply.elements] == ["vertex", "edge"]
    stage = Usd.Stage.Open(str(motes.export(bake, "usd", tmp_path / "chain.usda")))
    assert not stage.GetPrimAtPath("/motes/cloth")


def test_grid_triangles_closed_forms():
    # a 3 x 3 sheet flat in y: 8 triangles, each cell's two halves, +y normals
    tri = grid_triangles([3, 1, 3])
    assert len(tri) == 8
    ijk = np.stack(np.unravel_index(np.arange(9), (3, 1, 3), order="F"), axis=1).astype(float)
    assert (_areas(ijk, tri)[:, 1] > 0).all()
    # flat in z, a 2-D grid: +z normals
    for counts in ([4, 3, 1], [4, 3]):
        tri = grid_triangles(counts)
        shape = tuple(counts) + (1,) * (3 - len(counts))
        ijk = np.stack(np.unravel_index(np.arange(12), shape, order="F"), axis=1).astype(float)
        assert len(tri) == 2 * 3 * 2 and (_areas(ijk, tri)[:, 2] > 0).all()
    # a line, and a volume: no faces
    assert len(grid_triangles([5, 1, 1])) == 0 and len(grid_triangles([3, 3, 3])) == 0
