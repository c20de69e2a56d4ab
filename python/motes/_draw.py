"""Drawing a bake's frames with matplotlib (for ``motes render`` and the
picture of a frame in a notebook): the viewer's colours, sizes and camera.
See :mod:`motes.render`. Reads frames through their own attributes only (no
import of :mod:`motes.bakes`, so a bake's ``Frame`` may draw itself).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from motes._errors import InputError

if TYPE_CHECKING:
    from motes.bakes.reader import Bake, Frame

__all__ = [
    "COLOR_MODES",
    "Camera",
    "Painter",
    "RenderError",
    "bounds",
    "categorical",
    "colors",
    "diameters",
    "frame_png",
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
        # points per metre, roughly: the view's width (2 half) across the axes
        self.points_per_m = 0.75 * width / dpi * 72 / (2 * self.half)

    def _xyz(self, p: np.ndarray) -> tuple[np.ndarray, ...]:
        if self.dim == 3:
            return p[:, 0], -p[:, 2], p[:, 1]
        return p[:, 0], p[:, 1]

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
