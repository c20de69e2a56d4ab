"""Drawing a bake's frames with matplotlib (for ``motes render`` and the
picture of a frame in a notebook): the viewer's colours, sizes and camera,
and the bake's colliders where each frame has them. See :mod:`motes.render`.
Reads frames through their own attributes only (no import of
:mod:`motes.bakes`, so a bake's ``Frame`` may draw itself).

The colliders are drawn as the viewer draws them, in its colour
(:data:`COLLIDER_COLOR`): in 3-D a translucent, shaded surface of each (the
triangles of :mod:`motes._surfaces`, as the exports write them: an
icosphere, a box, a capsule, a cylinder, a mesh's own triangles; a plane
the polygon where it cuts the cube the view frames), in 2-D
the outline of each (a circle, a rectangle, a stadium, a plane's line
across the view) over a faint fill of its solid side. Each is placed at
every frame by the bake's poses (``Bake.collider_poses``): a point ``y`` of
the shape as given at ``position + R (y - origin)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from motes._errors import InputError, MotesError

if TYPE_CHECKING:
    from motes.bakes.reader import Bake, Frame

__all__ = [
    "COLLIDER_COLOR",
    "COLOR_MODES",
    "Camera",
    "Painter",
    "RenderError",
    "bounds",
    "categorical",
    "colors",
    "diameters",
    "frame_png",
    "outline_2d",
    "plane_in_box",
    "value_range",
    "viridis",
]

# viridis at 11 evenly spaced points (matplotlib's values): the viewer's
# samples (web/src/colormap.ts), linear between them, so that a rendered
# frame has the colours the page draws
VIRIDIS = np.array(
    [
        [0.267004, 0.004874, 0.329415],
        [0.282623, 0.140926, 0.457517],
        [0.253935, 0.265254, 0.529983],
        [0.206756, 0.371758, 0.553117],
        [0.163625, 0.471133, 0.558148],
        [0.127568, 0.566949, 0.550556],
        [0.134692, 0.658636, 0.517649],
        [0.266941, 0.748751, 0.440573],
        [0.477504, 0.821444, 0.318195],
        [0.741388, 0.873449, 0.149561],
        [0.993248, 0.906157, 0.143936],
    ]
)
# Tableau 10: the viewer's colours of particle sets
PALETTE = np.array(
    [
        [0.122, 0.467, 0.706],
        [1.0, 0.498, 0.055],
        [0.173, 0.627, 0.173],
        [0.839, 0.153, 0.157],
        [0.58, 0.404, 0.741],
        [0.549, 0.337, 0.294],
        [0.89, 0.467, 0.761],
        [0.498, 0.498, 0.498],
        [0.737, 0.741, 0.133],
        [0.09, 0.745, 0.812],
    ]
)
COLLIDER_COLOR = (0x6F / 255, 0xA8 / 255, 0xDC / 255)
"""The colliders' colour (the viewer's, web/src/shapes.ts)."""
LIGHT = np.array([0.3, 0.8, 0.52]) / np.linalg.norm([0.3, 0.8, 0.52])
"""The direction (scene axes, y up) the colliders' surfaces are lit from."""
CONSTANT = (0.8, 0.8, 0.8)
"""The colour of the ``constant`` mode (the viewer's)."""
BORN_LATER = (0.95, 0.95, 0.95)
"""The colour, by set, of particles born after the sets were laid out."""
COLOR_MODES = ("auto", "speed", "set", "age", "ramp", "constant", "x", "y", "z")
"""The ``--color`` modes besides ``attribute:NAME`` (and ``attribute:NAME:K``,
one component; ``:-1`` the magnitude). ``auto``: the colour ramp over life
where the bake has one, else speed where frames have velocities, else the set."""


class RenderError(InputError):
    """``motes render`` cannot do what it was asked (a bad option, a missing
    optional library, an output it cannot write)."""


def viridis(t: Any) -> np.ndarray:
    """(..., 3) RGB in [0, 1] of ``t`` in [0, 1] (clamped; NaN is 0): the
    viewer's viridis, linear between its 11 samples."""
    x = np.asarray(t, dtype=np.float64)
    x = np.where(np.isnan(x), 0.0, np.clip(x, 0.0, 1.0))
    grid = np.linspace(0.0, 1.0, len(VIRIDIS))
    return np.stack([np.interp(x, grid, VIRIDIS[:, c]) for c in range(3)], axis=-1)


def categorical(k: Any) -> np.ndarray:
    """(..., 3) the viewer's colour of particle set ``k`` (Tableau 10, cycling)."""
    out: np.ndarray = PALETTE[np.asarray(k, dtype=np.int64) % len(PALETTE)]
    return out


# ---------------------------------------------------------------------------
# colours and sizes


def _set_of(frame: Frame) -> np.ndarray:
    """Each particle's set (index into the bake's sets) by its id; -1: born later."""
    ids = frame.ids.astype(np.int64)
    out = np.full(len(ids), -1, dtype=np.int64)
    for k, s in enumerate(frame.bake.sets):
        inside = (ids >= s["start"]) & (ids < s["start"] + s["count"]) & (out < 0)
        out[inside] = k
    return out


def _mode(bake: Bake, mode: str) -> str:
    if mode != "auto":
        return mode
    if bake.ramps.color is not None:
        return "ramp"
    if bake.manifest.get("system") == "particles":
        return "speed"
    return "set"


def _check_mode(bake: Bake, mode: str) -> None:
    if mode in COLOR_MODES:
        if mode in ("x", "y", "z") and "xyz".index(mode) >= bake.dim:
            raise RenderError(f"--color {mode}: the bake is {bake.dim}-dimensional")
        return
    parts = mode.split(":")
    if parts[0] == "attribute" and len(parts) in (2, 3) and parts[1]:
        if len(parts) == 3:
            try:
                k = int(parts[2])
            except ValueError:
                k = -2
            if k < -1:
                raise RenderError(f"--color {mode}: the component is an integer >= -1")
        return
    raise RenderError(
        f"--color {mode!r}: one of {', '.join(COLOR_MODES)}, attribute:NAME or attribute:NAME:K"
    )


def _values(frame: Frame, mode: str) -> np.ndarray | None:
    """The quantity ``mode`` maps through viridis, per particle; None for
    the modes that are not a quantity (set, constant, ramp)."""
    if mode == "speed":
        v = frame.velocities
        if v is None:
            raise RenderError("--color speed: the bake's frames have no velocities")
        out: np.ndarray = np.linalg.norm(np.asarray(v, dtype=np.float64), axis=1)
        return out
    if mode in ("x", "y", "z"):
        return np.asarray(frame.positions[:, "xyz".index(mode)], dtype=np.float64)
    if mode == "age":
        from motes.ramps import normalised_age

        a = frame.attributes
        if "age" not in a or "lifetime" not in a:
            raise RenderError("--color age: the bake's frames have no age and lifetime attributes")
        return normalised_age(a["age"], a["lifetime"])
    if mode.startswith("attribute:"):
        parts = mode.split(":")
        name = parts[1]
        values = frame.attributes.get(name)
        if values is None:
            raise RenderError(f"--color {mode}: frame {frame.index} has no attribute {name!r}")
        v = np.asarray(values, dtype=np.float64).reshape(frame.n, -1)
        k = int(parts[2]) if len(parts) == 3 else 0
        if k >= v.shape[1]:
            raise RenderError(f"--color {mode}: {name} has {v.shape[1]} components")
        return np.linalg.norm(v, axis=1) if k < 0 else v[:, k]
    return None


def value_range(bake: Bake, mode: str, frames: Sequence[int]) -> tuple[float, float]:
    """The range [lo, hi] of ``mode``'s quantity over ``frames`` (speed from 0;
    age / lifetime [0, 1]), so that the colours hold still through a video;
    a flat range widens to [lo, lo + 1] (the viewer's rule)."""
    mode = _mode(bake, mode)
    if mode == "age":
        return 0.0, 1.0
    lo, hi = math.inf, -math.inf
    for i in frames:
        v = _values(bake[i], mode)
        if v is None:
            return 0.0, 1.0
        v = v[np.isfinite(v)]
        if len(v):
            lo, hi = min(lo, float(v.min())), max(hi, float(v.max()))
    if mode == "speed":
        lo = 0.0
    if lo == math.inf:
        return 0.0, 1.0
    if hi - lo < 1e-12 * max(1.0, abs(lo)):
        hi = lo + 1.0
    return lo, hi


def colors(frame: Frame, mode: str = "auto", span: tuple[float, float] | None = None) -> np.ndarray:
    """(n, 3) RGB in [0, 1] of the particles of ``frame`` by ``mode`` (see
    :data:`COLOR_MODES`), as the viewer colours them; a quantity is mapped
    through viridis over ``span`` (default: this frame's range)."""
    bake = frame.bake
    _check_mode(bake, mode)
    mode = _mode(bake, mode)
    n = frame.n
    if mode == "constant":
        return np.tile(CONSTANT, (n, 1))
    if mode == "set":
        k = _set_of(frame)
        out = np.tile(BORN_LATER, (n, 1))
        out[k >= 0] = categorical(k[k >= 0])
        return out
    if mode == "ramp":
        ramps = bake.ramps
        if ramps.color is None:
            raise RenderError("--color ramp: the bake has no colour ramp")
        a = frame.attributes
        if "age" in a and "lifetime" in a:
            own = a.get("color")
            rgb: np.ndarray = ramps.color_of(a["age"], a["lifetime"], own)
            return rgb
        return np.tile(ramps.color.at(0.0), (n, 1))  # no ages: the value at 0
    v = _values(frame, mode)
    assert v is not None
    lo, hi = span if span is not None else value_range(bake, mode, [frame.index])
    return viridis((v - lo) / (hi - lo) if hi > lo else np.zeros_like(v))


def diameters(frame: Frame) -> np.ndarray:
    """(n,) each particle's drawn diameter (m): twice its ``radius``
    attribute where positive and finite, else twice its set's
    ``particle_radius``, else NaN (the caller's fallback); times the size
    ramp at its normalised age where the bake has one (the viewer's rule)."""
    n = frame.n
    r = np.full(n, np.nan)
    radius = frame.attributes.get("radius")
    if radius is not None and np.ndim(radius) == 1:
        r = np.asarray(radius, dtype=np.float64).copy()
    bad = ~((r > 0) & np.isfinite(r))
    sets = frame.bake.sets
    if bad.any() and any(s.get("particle_radius") for s in sets):
        k = _set_of(frame)
        by_set = np.array([s.get("particle_radius") or np.nan for s in sets] + [np.nan])
        r = np.where(bad, by_set[k], r)  # k = -1: the last, NaN
    d = np.where((r > 0) & np.isfinite(r), 2.0 * r, np.nan)
    size = frame.bake.ramps.size
    if size is not None:
        from motes.ramps import normalised_age

        a = frame.attributes
        ages = (
            normalised_age(a["age"], a["lifetime"])
            if "age" in a and "lifetime" in a
            else np.zeros(n)
        )
        d = d * size.at(ages)
    return d


# ---------------------------------------------------------------------------
# the camera


@dataclass(frozen=True)
class Camera:
    """Where the pictures are seen from.

    ``azimuth`` (degrees) turns the camera about the up axis (y): 0 looks
    from +z toward -z (as the viewer opens), 90 from +x. ``elevation``
    (degrees) lifts it above the ground plane. ``distance`` (m) from the
    ``target`` (m, the point looked at): the view's half-width at the
    target is ``distance * tan(fov / 2)``, ``fov`` (degrees) the field of
    view. Unset ``target`` and ``distance`` frame all: the centre and
    extent of the particles over every rendered frame (the viewer's "frame
    all"). 2-D bakes use only ``target`` and ``distance``."""

    azimuth: float = 30.0
    elevation: float = 20.0
    distance: float | None = None
    target: tuple[float, ...] | None = None
    fov: float = 40.0

    def __post_init__(self) -> None:
        for name in ("azimuth", "elevation", "fov"):
            if not math.isfinite(getattr(self, name)):
                raise RenderError(f"camera {name} must be a finite number of degrees")
        if not 0 < self.fov < 180:
            raise RenderError(f"camera fov must be in (0, 180) degrees, got {self.fov:g}")
        if self.distance is not None and not (self.distance > 0 and math.isfinite(self.distance)):
            raise RenderError(
                f"camera distance must be a positive number of m, got {self.distance}"
            )
        if self.target is not None and not all(math.isfinite(x) for x in self.target):
            raise RenderError("camera target must be finite numbers (m)")

    def framed(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float]:
        """The target and the view's half-width (m) for particles within [lo, hi]."""
        target = (
            np.asarray(self.target, dtype=np.float64) if self.target is not None else (lo + hi) / 2
        )
        if self.distance is not None:
            half = self.distance * math.tan(math.radians(self.fov) / 2)
        else:
            extent = np.maximum(np.abs(hi - target), np.abs(lo - target))
            half = 1.1 * float(np.max(extent)) if len(extent) else 1.0
            if not half > 0:
                half = 1.0
        return target, half


def bounds(bake: Bake, frames: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """The box (lo, hi) holding every particle of ``frames`` (m)."""
    lo = np.full(bake.dim, math.inf)
    hi = np.full(bake.dim, -math.inf)
    for i in frames:
        p = np.asarray(bake[i].positions, dtype=np.float64)
        p = p[np.isfinite(p).all(axis=1)]
        if len(p):
            lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
    if not np.isfinite(lo).all():
        return np.zeros(bake.dim), np.zeros(bake.dim)
    return lo, hi


# ---------------------------------------------------------------------------
# the colliders


def _rotation(q: Any) -> np.ndarray:
    """The rotation matrix of the quaternion (w, x, y, z), normalised."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def outline_2d(part: Any, segments: int = 64) -> np.ndarray:
    """(k, 2) the closed outline (m) of a 2-D collider as given (its scene
    part's attributes: ``type``, ``center``, ``radius``, ...), as the
    viewer draws it (web/src/shapes.ts ``outline2d``): a circle, a turned
    rectangle, a stadium, a cylinder's rectangle; empty for a plane (a
    line, drawn across the view) and a type without an outline."""

    def arc(c: np.ndarray, r: float, start: float, stop: float, k: int) -> np.ndarray:
        t = np.linspace(start, stop, k + 1)
        return np.stack([c[0] + r * np.cos(t), c[1] + r * np.sin(t)], axis=1)

    if part.type == "sphere":
        return arc(np.asarray(part.center, dtype=np.float64), part.radius, 0, 2 * math.pi, segments)
    if part.type == "box":
        hx, hy = np.asarray(part.half_extents, dtype=np.float64)[:2]
        corners = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0], [-hx, -hy, 0]])
        m = _rotation(part.rotation if part.rotation is not None else [1.0, 0.0, 0.0, 0.0])
        out: np.ndarray = (corners @ m.T)[:, :2] + np.asarray(part.center, dtype=np.float64)[:2]
        return out
    if part.type in ("capsule", "cylinder"):
        a = np.asarray(part.a, dtype=np.float64)[:2]
        b = np.asarray(part.b, dtype=np.float64)[:2]
        if not np.linalg.norm(b - a) > 0:
            return np.zeros((0, 2))
        th = math.atan2(b[1] - a[1], b[0] - a[0])
        r = float(part.radius)
        n = np.array([-math.sin(th), math.cos(th)]) * r
        if part.type == "cylinder":
            return np.array([a - n, b - n, b + n, a + n, a - n])
        half = max(2, round(segments / 2))
        around = np.concatenate(
            [
                arc(b, r, th - math.pi / 2, th + math.pi / 2, half),
                arc(a, r, th + math.pi / 2, th + 3 * math.pi / 2, half),
            ]
        )
        return np.concatenate([around, around[:1]])
    return np.zeros((0, 2))


def plane_in_box(
    point: np.ndarray, normal: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """(k, 3) the corners, in order around it, of the polygon where the
    plane through ``point`` of ``normal`` cuts the box [lo, hi] (m); empty
    when it misses the box."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    side = (corners - point) @ n
    found = []
    for i in range(8):
        for j in range(i + 1, 8):
            if bin(i ^ j).count("1") != 1:  # the 12 edges join corners one bit apart
                continue
            a, b = side[i], side[j]
            if (a < 0 < b) or (b < 0 < a):
                found.append(corners[i] + a / (a - b) * (corners[j] - corners[i]))
        if side[i] == 0:
            found.append(corners[i])
    if len(found) < 3:
        return np.zeros((0, 3))
    ring = np.unique(np.round(np.asarray(found), 12), axis=0)
    if len(ring) < 3:
        return np.zeros((0, 3))
    middle = ring.mean(axis=0)
    u = ring[0] - middle
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 0 else np.cross(n, [1.0, 0.0, 0.0])
    v = np.cross(n, u)
    angles = np.arctan2((ring - middle) @ v, (ring - middle) @ u)
    out: np.ndarray = ring[np.argsort(angles)]
    return out


class _Colliders:
    """The colliders of a bake as the painter draws them: their shapes as
    given, and where each frame puts them (the bake's poses)."""

    def __init__(self, bake: Bake, dim: int, target: np.ndarray, half: float) -> None:
        import warnings

        self.bake, self.dim, self.half = bake, dim, half
        self.target = np.zeros(3)
        self.target[:dim] = target[:dim]
        try:
            self.geometry = list(getattr(bake, "colliders", None) or [])
        except MotesError as e:  # a mesh file the scene of an old bake names is gone
            warnings.warn(f"{bake.path}: the colliders are not drawn: {e}", stacklevel=4)
            self.geometry = []
        self.parts = [g.part() for g in self.geometry]
        self.surfaces: list[Any] = []
        if dim == 3 and self.parts:
            from motes._surfaces import surfaces

            # the shapes' triangles as the exports make them (a plane's square
            # is not drawn: triangles() cuts the plane to the view's cube)
            self.surfaces = surfaces(self.parts, 3, self.target, half)
        self.outlines = [outline_2d(p) if dim == 2 else np.zeros((0, 2)) for p in self.parts]

    def __bool__(self) -> bool:
        return bool(self.geometry)

    def poses(self, i: int) -> Any:
        return self.bake.collider_poses(i)

    def triangles(self, i: int) -> list[tuple[int, str, np.ndarray]]:
        """3-D: (collider index, type, (m, 3, 3) triangles' corners, m) at frame ``i``."""
        poses = self.poses(i)
        out = []
        for s in self.surfaces:
            if s.index >= len(poses):
                continue
            if s.type == "plane":
                part, k = self.parts[s.index], s.index
                m = poses.matrix(k)
                point = m @ (np.asarray(part.point, dtype=np.float64) - self.geometry[k].origin)
                normal = m @ np.asarray(part.normal, dtype=np.float64)
                polygon = plane_in_box(
                    point + poses.positions[k],
                    normal,
                    self.target - self.half,
                    self.target + self.half,
                )
                if len(polygon) >= 3:  # a fan of triangles from the first corner
                    fan = [
                        [polygon[0], polygon[j], polygon[j + 1]] for j in range(1, len(polygon) - 1)
                    ]
                    out.append((k, "plane", np.asarray(fan)))
                continue
            placed = s.posed(
                self.geometry[s.index].origin,
                poses.positions[s.index],
                poses.rotations[s.index],
            )
            out.append((s.index, s.type, placed.vertices[placed.triangles]))
        return out

    def shapes_2d(self, i: int) -> list[tuple[int, str, np.ndarray]]:
        """2-D: (collider index, type, (k, 2) points, m) at frame ``i``: a
        closed outline, or a plane's two ends of its line across the view
        then the two far corners of its solid side."""
        poses = self.poses(i)
        out = []
        for k, (g, part) in enumerate(zip(self.geometry, self.parts, strict=True)):
            if k >= len(poses):
                continue
            m = poses.matrix(k)[:2, :2]
            position, origin = poses.positions[k][:2], g.origin[:2]
            if part.type == "plane":
                point = np.asarray(part.point, dtype=np.float64)[:2]
                normal = np.asarray(part.normal, dtype=np.float64)[:2]
                normal = normal / np.linalg.norm(normal)
                point = m @ (point - origin) + position
                normal = m @ normal
                along = np.array([-normal[1], normal[0]])
                # the foot of the view's target on the line, and a reach past the view
                foot = point + np.dot(self.target[:2] - point, along) * along
                reach = 4.0 * self.half
                ends = np.array([foot - reach * along, foot + reach * along])
                solid = ends[::-1] - reach * normal
                out.append((k, "plane", np.concatenate([ends, solid])))
            elif len(self.outlines[k]):
                out.append((k, part.type, (self.outlines[k] - origin) @ m.T + position))
        return out


# ---------------------------------------------------------------------------
# drawing


def _matplotlib() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise RenderError(
            'drawing frames needs matplotlib: pip install "motes[render]" (or matplotlib)'
        ) from None
    return matplotlib  # a Figure of its own draws with Agg, whatever pyplot's backend


class Painter:
    """Draws frames of one bake into RGB arrays with one figure, reused."""

    def __init__(
        self,
        bake: Bake,
        camera: Camera,
        frames: Sequence[int],
        *,
        color: str = "auto",
        width: int = 800,
        height: int = 600,
        dpi: int = 100,
        springs: bool = True,
        axes: bool = True,
        colliders: bool = True,
    ) -> None:
        _matplotlib()
        from matplotlib.figure import Figure

        _check_mode(bake, color)
        self.bake = bake
        self.color = color
        self.span = value_range(bake, color, frames)
        self.springs = springs
        self.dim = bake.dim
        if self.dim not in (2, 3):
            raise RenderError(f"a {self.dim}-dimensional bake cannot be drawn (2 or 3)")
        self.target, self.half = camera.framed(*bounds(bake, frames))
        self.width, self.height, self.dpi = width, height, dpi
        self.figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor="white")
        self.ax: Any  # Axes3D or Axes
        if self.dim == 3:
            self.ax = self.figure.add_axes((0.0, 0.0, 1.0, 1.0), projection="3d")
            # scene (x, y, z), y up -> matplotlib (x, -z, y), z up (both right-handed)
            self.ax.view_init(elev=camera.elevation, azim=camera.azimuth - 90.0)
            self.ax.set_proj_type("persp", focal_length=1 / math.tan(math.radians(camera.fov) / 2))
            self.ax.set_box_aspect((1.0, 1.0, 1.0))
            t, h = self.target, self.half
            self.ax.set_xlim(t[0] - h, t[0] + h)
            self.ax.set_ylim(-t[2] - h, -t[2] + h)
            self.ax.set_zlim(t[1] - h, t[1] + h)
            self.ax.set_xlabel("x (m)")
            self.ax.set_ylabel("z (m)")
            self.ax.set_zlabel("y (m)")
            self.ax.invert_yaxis()  # label the axis with z, which is -Y
        else:
            self.ax = self.figure.add_axes((0.1, 0.1, 0.87, 0.83))
            aspect = (0.87 * width) / (0.83 * height)  # the axes' own, so metres are square
            t, h = self.target, self.half
            self.ax.set_xlim(t[0] - h * max(aspect, 1), t[0] + h * max(aspect, 1))
            self.ax.set_ylim(t[1] - h / min(aspect, 1), t[1] + h / min(aspect, 1))
            self.ax.set_xlabel("x (m)")
            self.ax.set_ylabel("y (m)")
        if not axes:
            self.ax.set_axis_off()
        self.title = self.figure.text(0.02, 0.97, "", va="top", fontsize=10)
        self.artists: list[Any] = []
        self.colliders = _Colliders(bake, self.dim, self.target, self.half) if colliders else None
        # points per metre, roughly: the view's width (2 half) across the axes
        self.points_per_m = 0.75 * width / dpi * 72 / (2 * self.half)

    def _xyz(self, p: np.ndarray) -> tuple[np.ndarray, ...]:
        if self.dim == 3:
            return p[:, 0], -p[:, 2], p[:, 1]
        return p[:, 0], p[:, 1]

    def _draw_colliders(self, i: int) -> None:
        """The colliders where frame ``i`` has them (see the module's text)."""
        assert self.colliders is not None
        if self.dim == 3:
            from mpl_toolkits.mplot3d.art3d import Poly3DCollection

            for k, kind, corners in self.colliders.triangles(i):
                inside = kind == "sphere" and bool(self.colliders.parts[k].inside)
                polygons = corners[..., [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
                # shaded by a light from above and in front (both sides lit alike)
                normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
                length = np.linalg.norm(normals, axis=1)
                lit = np.abs(normals @ LIGHT) / np.where(length > 0, length, 1.0)
                rgba = np.empty((len(corners), 4))
                rgba[:, :3] = np.asarray(COLLIDER_COLOR) * (0.65 + 0.35 * lit)[:, None]
                rgba[:, 3] = 0.08 if inside else 0.22
                surface = Poly3DCollection(
                    polygons, facecolors=rgba, edgecolors="none", linewidths=0
                )
                self.ax.add_collection3d(surface)
                self.artists.append(surface)
            return
        from matplotlib.patches import Polygon

        for _, kind, points in self.colliders.shapes_2d(i):
            if kind == "plane":
                fill = Polygon(points, closed=True, facecolor=(*COLLIDER_COLOR, 0.12), lw=0)
                (line,) = self.ax.plot(points[:2, 0], points[:2, 1], color=COLLIDER_COLOR, lw=1.2)
            else:
                fill = Polygon(points, closed=True, facecolor=(*COLLIDER_COLOR, 0.22), lw=0)
                (line,) = self.ax.plot(points[:, 0], points[:, 1], color=COLLIDER_COLOR, lw=1.2)
            self.ax.add_patch(fill)
            self.artists += [fill, line]

    def draw(self, i: int) -> np.ndarray:
        """(height, width, 3) uint8 the picture of frame ``i``."""
        for a in self.artists:
            a.remove()
        self.artists = []
        frame = self.bake[i]
        p = np.asarray(frame.positions, dtype=np.float64)
        rgb = colors(frame, self.color, self.span)
        d = diameters(frame)
        d = np.where(np.isfinite(d), d, 0.01 * 2 * self.half)  # no radius: 1% of the view
        # marker areas (points squared), at least 2 pixels across (as the page draws)
        sizes = np.maximum(d * self.points_per_m, 2 * 72 / self.dpi) ** 2
        if self.colliders:
            self._draw_colliders(i)
        if self.springs and frame.n:
            pairs = frame.springs
            if len(pairs):
                segments = np.stack([p[pairs[:, 0]], p[pairs[:, 1]]], axis=1)
                if self.dim == 3:
                    from mpl_toolkits.mplot3d.art3d import Line3DCollection

                    seg = segments[..., [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
                    lines: Any = Line3DCollection(seg, colors=(0.3, 0.3, 0.3, 0.25), linewidths=0.6)
                    self.ax.add_collection3d(lines)
                else:
                    from matplotlib.collections import LineCollection

                    lines = LineCollection(
                        list(segments), colors=(0.3, 0.3, 0.3, 0.25), linewidths=0.6
                    )
                    self.ax.add_collection(lines)
                self.artists.append(lines)
        if frame.n:
            self.artists.append(
                self.ax.scatter(*self._xyz(p), c=rgb, s=sizes, linewidths=0, depthshade=True)
                if self.dim == 3
                else self.ax.scatter(*self._xyz(p), c=rgb, s=sizes, linewidths=0)
            )
        self.title.set_text(f"t = {frame.time:.3f} s   frame {frame.index}   n = {frame.n}")
        canvas = self.figure.canvas
        if not hasattr(canvas, "buffer_rgba"):
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            canvas = FigureCanvasAgg(self.figure)
        canvas.draw()
        image = np.asarray(canvas.buffer_rgba())[..., :3]
        return np.ascontiguousarray(image)


def frame_png(frame: Frame, width: int = 640, height: int = 480) -> bytes | None:
    """PNG bytes of ``frame`` drawn as a static scatter (what a notebook
    shows for a bake's frame); None without matplotlib."""
    try:
        painter = Painter(frame.bake, Camera(), [frame.index], width=width, height=height)
    except RenderError:
        return None
    import io

    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(painter.draw(frame.index)).save(buffer, format="PNG")
    return buffer.getvalue()
