"""The colliders of a bake: their geometry (in the manifest, and a triangle
mesh's arrays in ``static/``) and where each is at every frame (a frame's
``colliders.npy``), from format version 4 on.

The manifest's ``colliders`` lists every collider of the scene, in its
order (the engine's collider indices)::

    {"name": "paddle" or null, "type": "box", "origin": [0.0, 1.0, 0.0],
     "shape": {"center": [0.0, 1.0, 0.0], "half_extents": [...], ...}}

``shape`` holds the shape's own keys as the scene gives them (``point``,
``normal``, ``center``, ``radius``, ``inside``, ``half_extents``,
``rotation``, ``a``, ``b``: those the scene's model has), none of its
response or motion; a triangle mesh's vertices and triangles are
``static/collider.K.vertices.npy`` ((m, 3) float64, m) and
``static/collider.K.triangles.npy`` ((t, 3) int64, vertex indices), K its
index, as the scene's mesh file was read (or its inline arrays), so a
bake holds its meshes and needs no file beside it. ``origin`` (m) is the
point the collider's motion places and turns the shape about, as the
shape is given: the engine's reference point (a sphere's or box's centre,
the middle of a capsule's or cylinder's axis, a plane's point, the origin
for a mesh).

Each frame of a bake with colliders holds ``colliders.npy``, (k, 7)
float64, a row per collider: its pose at the frame's time, ``position``
(x, y, z, m: where ``origin`` is) then ``rotation`` (w, x, y, z, a unit
quaternion from the shape as given), as the engine's contacts place it
(``ParticleSystem.collider_poses``, which evaluates the collider's own
motion: velocities or keys). A point ``y`` of the shape as given is at
``position + R(rotation) (y − origin)``. 2-D bakes have z = 0 and
rotations about z.

A bake of a system built in Python (``motes.bake(ps, ...)``) stores the
same of the colliders the system holds (``ParticleSystem.colliders``, the
objects given to ``add_collider``; :func:`geometry_of_system`): their
names are null.

Bakes of earlier versions store none of this; :func:`geometry_of_scene`
and :func:`poses_of_scene` give the same from their scene (its mesh files
must still be where the scene was), through the same engine code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from motes import _motes
from motes._errors import InputError

if TYPE_CHECKING:
    from motes.scene import Scene

__all__ = [
    "SHAPE_KEYS",
    "ColliderGeometry",
    "ColliderPoses",
    "geometry_of_scene",
    "geometry_of_system",
    "mesh_arrays",
    "poses_of_scene",
    "records",
    "static_key",
]

SHAPE_KEYS = ("point", "normal", "center", "radius", "inside", "half_extents", "rotation", "a", "b")
"""The keys of a collider's scene part that are its geometry (its ``shape``)."""
POSE_WIDTH = 7
"""A pose's numbers: the position (3), then the rotation quaternion (4)."""


def static_key(index: int, array: str) -> str:
    """The static record of collider ``index``'s mesh ``array`` (``vertices``
    or ``triangles``): ``collider.K.vertices``, file ``collider.K.vertices.npy``."""
    return f"collider.{index}.{array}"


@dataclass(frozen=True)
class ColliderGeometry:
    """One collider of a bake, as it is given (before any motion).

    ``shape`` holds its geometry keys (metres; see :data:`SHAPE_KEYS`);
    ``vertices`` (m, 3, m) and ``triangles`` (t, 3, vertex indices) are a
    triangle mesh's arrays (None for the other shapes); ``origin`` (m) is
    the point its motion places and turns it about."""

    index: int
    name: str | None
    type: str
    origin: np.ndarray
    shape: dict[str, Any] = field(default_factory=dict)
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None

    def part(self) -> Any:
        """An object with the attributes of the scene's collider part (its
        type, name and geometry), for code that draws scene parts."""
        from types import SimpleNamespace

        given = {k: self.shape.get(k) for k in SHAPE_KEYS}
        return SimpleNamespace(
            type=self.type,
            name=self.name,
            **given,
            vertices=self.vertices,
            triangles=self.triangles,
        )


@dataclass(frozen=True)
class ColliderPoses:
    """Where each collider of a bake is at one frame: ``positions`` (k, 3)
    where each one's origin is (m), ``rotations`` (k, 4) unit quaternions
    (w, x, y, z) from the shape as given."""

    positions: np.ndarray
    rotations: np.ndarray

    def __len__(self) -> int:
        return len(self.positions)

    def matrix(self, i: int) -> np.ndarray:
        """The rotation matrix (3, 3) of collider ``i``."""
        return _matrix(self.rotations[i])

    def place(self, i: int, points: np.ndarray, origin: np.ndarray) -> np.ndarray:
        """``points`` (p, 3) of collider ``i`` as given (its origin
        ``origin``) where the pose puts them: ``position + R (y − origin)``."""
        y = np.asarray(points, dtype=np.float64).reshape(-1, 3) - origin
        out: np.ndarray = y @ self.matrix(i).T + self.positions[i]
        return out

    @classmethod
    def from_rows(cls, rows: np.ndarray) -> ColliderPoses:
        """From a frame's ``colliders.npy`` (k, 7)."""
        rows = np.asarray(rows, dtype=np.float64).reshape(-1, POSE_WIDTH)
        return cls(rows[:, :3].copy(), rows[:, 3:].copy())

    def rows(self) -> np.ndarray:
        """As a frame stores them: (k, 7) float64."""
        return np.concatenate([self.positions, self.rotations], axis=1).astype(np.float64)


def _matrix(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of the unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q, dtype=np.float64)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def poses_of_system(system: Any, time: float | None = None) -> ColliderPoses:
    """The poses of the colliders of ``system`` (a ``ParticleSystem``) at
    ``time`` (s; default: its own), from the engine."""
    _, positions, rotations = system.collider_poses(time)
    return ColliderPoses(np.asarray(positions), np.asarray(rotations))


def _colliders_only(scene: Scene) -> Any:
    """A system holding only the colliders of ``scene``, as its build adds them."""
    from motes.scene import compile

    ps = _motes.ParticleSystem(dim=scene.dim, dtype=scene.simulation.dtype)
    for c in scene.model.colliders:
        ps.add_collider(compile.collider(c))
    return ps


def geometry_of_scene(scene: Scene, system: Any = None) -> list[ColliderGeometry]:
    """The geometry of the colliders of ``scene``, their origins from the
    engine (``system``, a ``ParticleSystem`` built from the scene; one of
    its colliders alone when not given)."""
    colliders = list(scene.model.colliders) if scene.simulation.system == "particles" else []
    if not colliders:
        return []
    system = system if system is not None else _colliders_only(scene)
    origins, _, _ = system.collider_poses(0.0)
    out = []
    for i, c in enumerate(colliders):
        given = c.model_dump(mode="json")
        shape = {k: given[k] for k in SHAPE_KEYS if given.get(k) is not None}
        vertices = triangles = None
        if c.type == "triangle_mesh":
            vertices = np.asarray(c.vertices, dtype=np.float64).reshape(-1, 3)
            triangles = np.asarray(c.triangles, dtype=np.int64).reshape(-1, 3)
        origin = np.asarray(origins[i], dtype=np.float64)
        out.append(ColliderGeometry(i, c.name, c.type, origin, shape, vertices, triangles))
    return out


def _plain(value: Any) -> Any:
    """A shape value as JSON holds it: numbers, booleans and lists of numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [float(x) for x in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    return float(value)


def geometry_of_system(system: Any) -> list[ColliderGeometry]:
    """The geometry of the colliders of ``system`` (a ``ParticleSystem``
    built in code), in its order: each one's scene type and shape keys as
    the object given to ``add_collider`` holds them (its ``parameters()``),
    a triangle mesh's arrays, and the origins from the engine. Names are
    None (the objects have none)."""
    from motes import _kinds

    kinds = list(getattr(system, "colliders", None) or [])
    if not kinds:
        return []
    types = {spec["name"]: t for t, spec in _kinds.by_scene_type("collider").items()}
    origins, _, _ = system.collider_poses(0.0)
    out = []
    for i, k in enumerate(kinds):
        kind = getattr(k, "kind", None)
        if kind not in types:
            raise InputError(
                f"collider {i}: {type(k).__name__} is not a collider a bake can describe "
                f"(one of {', '.join(sorted(types.values()))})"
            )
        given = k.parameters()
        shape = {key: _plain(given[key]) for key in SHAPE_KEYS if given.get(key) is not None}
        vertices = triangles = None
        if types[kind] == "triangle_mesh":
            vertices = np.asarray(given["vertices"], dtype=np.float64).reshape(-1, 3)
            triangles = np.asarray(given["triangles"], dtype=np.int64).reshape(-1, 3)
        origin = np.asarray(origins[i], dtype=np.float64)
        out.append(ColliderGeometry(i, None, types[kind], origin, shape, vertices, triangles))
    return out


def poses_of_scene(scene: Scene, times: np.ndarray) -> list[ColliderPoses]:
    """The poses of the colliders of ``scene`` at each of ``times`` (s),
    from the engine (for bakes that do not store them)."""
    if scene.simulation.system != "particles" or not scene.model.colliders:
        return [ColliderPoses(np.zeros((0, 3)), np.zeros((0, 4))) for _ in times]
    ps = _colliders_only(scene)
    return [poses_of_system(ps, float(t)) for t in times]


def records(geometry: list[ColliderGeometry]) -> list[dict[str, Any]]:
    """The manifest's ``colliders``."""
    return [
        {
            "name": g.name,
            "type": g.type,
            "origin": [float(x) for x in g.origin],
            "shape": g.shape,
        }
        for g in geometry
    ]


def mesh_arrays(geometry: list[ColliderGeometry]) -> list[tuple[str, np.ndarray]]:
    """The static arrays of the triangle meshes: (record key, array)."""
    out = []
    for g in geometry:
        if g.vertices is not None and g.triangles is not None:
            out.append((static_key(g.index, "vertices"), g.vertices))
            out.append((static_key(g.index, "triangles"), g.triangles))
    return out
