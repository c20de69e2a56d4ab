"""The colliders of a scene as surfaces, for exports: triangle meshes (VTK,
PLY) made with trimesh's primitives, and the pose and size of each shape
for USD's own gprims (``Sphere``, ``Cube``, ``Capsule``, ``Cylinder``,
``Plane``); a triangle mesh is its own vertices and triangles.

Only 3-D scenes have surfaces; a plane, which has no edge, is drawn as a
square centred where the particles are (``extent``: the square's half
side, m). Units are the scene's: metres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

__all__ = ["Surface", "surfaces"]


@dataclass
class Surface:
    """One collider's surface.

    ``vertices`` (k, 3) and ``triangles`` (m, 3) are the triangle mesh;
    ``center`` (m), ``rotation`` (a unit quaternion (w, x, y, z) turning the
    shape's own axes into the scene's) and ``size`` give its pose and
    dimensions for a format with shapes of its own: a sphere's radius, a
    box's half sides, a capsule's or cylinder's radius and length along its
    own y axis (between the centres of its ends), a plane's half side."""

    name: str
    type: str
    vertices: np.ndarray
    triangles: np.ndarray
    center: np.ndarray
    rotation: np.ndarray
    size: tuple[float, ...]
    index: int = -1
    """The collider's index in the scene."""

    def posed(self, origin: np.ndarray, position: np.ndarray, rotation: np.ndarray) -> Surface:
        """This surface where a pose puts it: the collider's point ``y`` as
        given goes to ``position + R(rotation) (y − origin)`` (m; rotation
        a unit quaternion w, x, y, z)."""
        if np.array_equal(position, origin) and np.array_equal(rotation, [1.0, 0.0, 0.0, 0.0]):
            return self  # at rest where it is given: the same numbers
        m = _matrix(rotation)
        return replace(
            self,
            vertices=(self.vertices - origin) @ m.T + position,
            center=m @ (self.center - origin) + position,
            rotation=_product(rotation, self.rotation),
        )


def _product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product ``a b`` of quaternions (w, x, y, z): ``b``, then ``a``."""
    w1, x1, y1, z1 = np.asarray(a, dtype=np.float64)
    w2, x2, y2, z2 = np.asarray(b, dtype=np.float64)
    q = np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )
    out: np.ndarray = q / np.linalg.norm(q)
    return out


def _quaternion_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation (w, x, y, z) taking unit vector a to unit vector b."""
    c = float(np.dot(a, b))
    if c < -1.0 + 1e-12:  # opposite: half a turn about any axis normal to a
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return np.array([0.0, *axis])
    q: np.ndarray = np.array([1.0 + c, *np.cross(a, b)])
    unit: np.ndarray = q / np.linalg.norm(q)
    return unit


def _matrix(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of the unit quaternion (w, x, y, z)."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _placed(mesh: Any, center: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(mesh.vertices, dtype=np.float64) @ _matrix(q).T + center
    return v, np.asarray(mesh.faces, dtype=np.int64)


def surfaces(colliders: list[Any], dim: int, middle: np.ndarray, extent: float) -> list[Surface]:
    """The surfaces of ``colliders`` (a scene model's), in their order, of
    those that have one: none in 2-D, and none of a type this module does
    not know. ``middle`` (m, 3) and ``extent`` (m) place and size the
    planes."""
    import trimesh

    if dim != 3:
        return []
    out: list[Surface] = []
    y = np.array([0.0, 1.0, 0.0])
    for i, c in enumerate(colliders):
        name = getattr(c, "name", None) or f"{c.type}_{i}"
        made = len(out)
        if c.type == "sphere":
            center = np.asarray(c.center, dtype=np.float64)
            q = np.array([1.0, 0.0, 0.0, 0.0])
            mesh = trimesh.creation.icosphere(subdivisions=3, radius=c.radius)
            out.append(Surface(name, c.type, *_placed(mesh, center, q), center, q, (c.radius,)))
        elif c.type == "box":
            center = np.asarray(c.center, dtype=np.float64)
            q = np.asarray(
                c.rotation if c.rotation is not None else [1.0, 0.0, 0.0, 0.0], dtype=np.float64
            )
            q = q / np.linalg.norm(q)
            half = np.asarray(c.half_extents, dtype=np.float64)
            mesh = trimesh.creation.box(extents=2 * half)
            out.append(
                Surface(name, c.type, *_placed(mesh, center, q), center, q, tuple(half.tolist()))
            )
        elif c.type in ("capsule", "cylinder"):
            a, b = np.asarray(c.a, dtype=np.float64), np.asarray(c.b, dtype=np.float64)
            length = float(np.linalg.norm(b - a))
            center = (a + b) / 2
            q = _quaternion_between(y, (b - a) / length)
            if c.type == "capsule":
                mesh = trimesh.creation.capsule(height=length, radius=c.radius, count=[24, 24])
            else:
                mesh = trimesh.creation.cylinder(radius=c.radius, height=length, sections=48)
            # trimesh builds both along z (centred, or from z = 0 in some
            # versions): centred on its bounds, turned onto y, motes' own axis
            along_y = _quaternion_between(np.array([0.0, 0.0, 1.0]), y)
            v = np.asarray(mesh.vertices, dtype=np.float64)
            mesh.vertices = (v - (v.min(axis=0) + v.max(axis=0)) / 2) @ _matrix(along_y).T
            out.append(
                Surface(name, c.type, *_placed(mesh, center, q), center, q, (c.radius, length))
            )
        elif c.type == "triangle_mesh":
            v = np.asarray(c.vertices, dtype=np.float64).reshape(-1, 3)
            tri = np.asarray(c.triangles, dtype=np.int64).reshape(-1, 3)
            q = np.array([1.0, 0.0, 0.0, 0.0])
            out.append(Surface(name, c.type, v, tri, np.zeros(3), q, ()))
        elif c.type == "plane":
            n = np.asarray(c.normal, dtype=np.float64)
            n = n / np.linalg.norm(n)
            p = np.asarray(c.point, dtype=np.float64)
            center = middle - np.dot(middle - p, n) * n  # the foot of the particles' middle
            q = _quaternion_between(y, n)  # the square lies in the shape's own x-z plane
            e = extent
            corners = np.array([[-e, 0, -e], [e, 0, -e], [e, 0, e], [-e, 0, e]], dtype=np.float64)
            v = corners @ _matrix(q).T + center
            tri = np.array([[0, 2, 1], [0, 3, 2]], dtype=np.int64)
            out.append(Surface(name, c.type, v, tri, center, q, (e,)))
        if len(out) > made:
            out[-1].index = i
    return out
