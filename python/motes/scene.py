"""Scenes: a simulation described in a TOML (or JSON) file.

The format is defined once, by the pydantic models below: they validate
scene files, generate the JSON Schema (``motes schema``) and the key
reference of ``docs/scenes.md`` (``motes schema --markdown``). A scene is
data: nothing in it can run code.

Example::

    scene = motes.Scene.load("scenes/cloth.toml")
    ps = scene.build()          # a ready ParticleSystem
    motes.bake(scene, "cloth.bake")
"""

from __future__ import annotations

import difflib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from motes import _document
from motes._errors import SceneError

__all__ = ["Problem", "Scene", "SetLayout"]

# ---------------------------------------------------------------------------
# field helpers: every field states its unit and meaning once, here


def _f(default: Any = ..., doc: str = "", unit: str | None = None, **kw: Any) -> Any:
    extra: dict[str, Any] = {}
    if unit is not None:
        extra["unit"] = unit
    return Field(default, description=doc, json_schema_extra=extra or None, **kw)


Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_.-]*$", max_length=64)]
Number = Annotated[float, Field(allow_inf_nan=False)]
Vector = Annotated[list[Number], Field(min_length=2, max_length=3)]

MAX_COUNT = 2**40  # far beyond any machine; the memory check refuses sooner


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)
    _vectors: ClassVar[tuple[str, ...]] = ()
    """Fields that hold one point or direction: they need ``dim`` components."""


# ---------------------------------------------------------------------------
# the models

INTEGRATOR_NAMES = ("euler", "midpoint", "rk4", "rk45", "symplectic_euler", "verlet")


class Simulation(_Model):
    """Settings of the whole run (the ``[simulation]`` table)."""

    system: Literal["particles", "flow"] = _f(
        "particles",
        "`particles`: Newton's second law with forces, springs and colliders; "
        "`flow`: massless particles carried by the `[flow]` field (x' = g(x, t))",
    )
    dim: Literal[2, 3] = _f(3, "spatial dimension")
    dtype: Literal["float64", "float32"] = _f("float64", "float type of the state")
    integrator: Literal[INTEGRATOR_NAMES] = _f(  # type: ignore[valid-type]
        "symplectic_euler",
        "the solver; `flow` systems take euler, midpoint, rk4 or rk45",
    )
    dt: Number = _f(
        1e-3,
        "largest time step of fixed-step integrators: each frame interval is cut "
        "into equal steps of at most `dt`; rk45 picks its own steps",
        "s",
        gt=0,
    )
    rtol: Number = _f(1e-6, "relative tolerance of rk45", gt=0, lt=1)
    atol: Number = _f(1e-9, "absolute tolerance of rk45", "m, m/s", gt=0)
    duration: Number = _f(1.0, "simulated time", "s", gt=0, le=1e9)
    fps: Number = _f(
        60.0, "output frames per simulated second (frame 0 is the start)", "1/s", gt=0, le=1e6
    )
    seed: int = _f(0, "seed of every random placement and velocity", ge=0, lt=2**63)

    @property
    def frames(self) -> int:
        """Number of frames, the first at t = 0 and the last at or before ``duration``."""
        return math.floor(self.duration * self.fps * (1 + 1e-12)) + 1


class _Set(_Model):
    name: Name = _f(doc="name of the set, unique; springs and pins refer to it")
    mass: Number = _f(1.0, "mass of each particle", "kg", gt=0)
    velocity: Vector | None = _f(None, "initial velocity of each particle (default zero)", "m/s")
    velocity_spread: Number = _f(
        0.0, "standard deviation of a normal random velocity added per component", "m/s", ge=0
    )
    particle_radius: Number | None = _f(
        None, "drawn size of each particle (the viewer uses it; no physics)", "m", ge=0
    )
    _vectors = ("velocity",)

    def size(self, dim: int) -> int:
        raise NotImplementedError


class PointsSet(_Set):
    """Particles given one by one (``shape = "points"``)."""

    shape: Literal["points"]
    positions: list[Vector] = _f(doc="one position per particle", unit="m", min_length=1)
    velocities: list[Vector] | None = _f(None, "one velocity per particle (else `velocity`)", "m/s")
    masses: list[Annotated[Number, Field(gt=0)]] | None = _f(
        None, "one mass per particle (else `mass`)", "kg"
    )

    def size(self, dim: int) -> int:
        return len(self.positions)


class GridSet(_Set):
    """A regular lattice (``shape = "grid"``); index = i + nx (j + ny k), x fastest."""

    shape: Literal["grid"]
    origin: Vector | None = _f(None, "position of particle (0, 0, 0) (default the origin)", "m")
    counts: list[Annotated[int, Field(ge=1, le=MAX_COUNT)]] = _f(
        doc="particles along each axis (`dim` numbers; 1 for a flat grid)",
        min_length=2,
        max_length=3,
    )
    spacing: Number = _f(doc="distance between neighbours", unit="m", gt=0)
    jitter: Number = _f(
        0.0, "random offset of each particle, uniform in ±jitter per axis", "m", ge=0
    )
    _vectors = ("velocity", "origin")

    def size(self, dim: int) -> int:
        return math.prod(self.counts)


class LineSet(_Set):
    """Particles evenly spaced from ``start`` to ``end``, both included (``shape = "line"``)."""

    shape: Literal["line"]
    start: Vector = _f(doc="first particle", unit="m")
    end: Vector = _f(doc="last particle", unit="m")
    count: int = _f(doc="number of particles", ge=2, le=MAX_COUNT)
    _vectors = ("velocity", "start", "end")

    def size(self, dim: int) -> int:
        return self.count


class BoxSet(_Set):
    """Particles filling an axis-aligned box (``shape = "box"``)."""

    shape: Literal["box"]
    min: Vector = _f(doc="lowest corner", unit="m")
    max: Vector = _f(doc="highest corner", unit="m")
    count: int = _f(doc="number of particles", ge=1, le=MAX_COUNT)
    placement: Literal["random", "jittered"] = _f(
        "random",
        "`random`: uniform; `jittered`: one particle per cell of a grid, at a random place in it",
    )
    _vectors = ("velocity", "min", "max")

    def size(self, dim: int) -> int:
        return self.count


class BallSet(_Set):
    """Particles filling a sphere (3-D, ``shape = "sphere"``) or a disk (``shape = "disk"``)."""

    shape: Literal["sphere", "disk"]
    center: Vector = _f(doc="centre", unit="m")
    radius: Number = _f(doc="radius of the region", unit="m", gt=0)
    normal: Vector | None = _f(None, "3-D disks only: the disk's normal (default +y)")
    count: int = _f(doc="number of particles", ge=1, le=MAX_COUNT)
    placement: Literal["random", "jittered"] = _f(
        "random",
        "`random`: uniform in the region; `jittered`: one particle per grid cell inside it",
    )
    surface: bool = _f(False, "place the particles on the boundary (sphere surface, circle)")
    _vectors = ("velocity", "center", "normal")

    def size(self, dim: int) -> int:
        return self.count


ParticleSet = Annotated[
    PointsSet | GridSet | LineSet | BoxSet | BallSet, Field(discriminator="shape")
]


class _Springs(_Model):
    name: Name | None = _f(None, "name of the group (default: springs + its index)")
    set: Name = _f(doc="the particle set the springs connect")
    stiffness: Number = _f(100.0, "spring constant k_s", "N/m", gt=0)
    damping: Number = _f(0.0, "damping constant k_d", "N s/m", ge=0)
    rest_length: Number | None = _f(
        None, "rest length (default: the distance when the scene is built)", "m", gt=0
    )


class PairSprings(_Springs):
    """Springs between listed particle pairs (``kind = "pairs"``)."""

    kind: Literal["pairs"]
    pairs: list[Annotated[list[int], Field(min_length=2, max_length=2)]] = _f(
        doc="index pairs [a, b] in `set` (a negative index counts from the end)", min_length=1
    )
    to_set: Name | None = _f(None, "the set of each pair's second particle (default `set`)")


class ChainSprings(_Springs):
    """Springs between consecutive particles of a set (``kind = "chain"``)."""

    kind: Literal["chain"]
    closed: bool = _f(False, "also join the last particle to the first")


class GridSprings(_Springs):
    """The springs of a cloth or lattice on a grid set (``kind = "grid"``)."""

    kind: Literal["grid"]
    structural: bool = _f(True, "neighbours along each axis")
    shear: bool = _f(True, "diagonals of each cell face")
    bend: bool = _f(True, "second neighbours along each axis")


SpringGroup = Annotated[PairSprings | ChainSprings | GridSprings, Field(discriminator="kind")]


class Pin(_Model):
    """Particles held fixed (infinite mass)."""

    name: Name | None = _f(None, "name (default: pin + its index)")
    set: Name = _f(doc="the particle set")
    indices: list[int] = _f(
        doc="indices in the set (a negative index counts from the end)", min_length=1
    )


class GravityForce(_Model):
    """Uniform gravity ``f = m g`` (``type = "gravity"``)."""

    type: Literal["gravity"]
    name: Name | None = _f(None, "name (default: the type)")
    g: Vector | None = _f(None, "acceleration (default 9.80665 along −y)", "m/s²")
    _vectors = ("g",)


class DragForce(_Model):
    """Viscous drag ``f = −k v`` (``type = "drag"``)."""

    type: Literal["drag"]
    name: Name | None = _f(None, "name (default: the type)")
    k: Number = _f(0.1, "drag coefficient", "kg/s", ge=0)


class AttractorForce(_Model):
    """Radial field ``|f| = strength · d / (d² + s²)^((falloff+1)/2)`` (``type = "attractor"``)."""

    type: Literal["attractor"]
    name: Name | None = _f(None, "name (default: the type)")
    center: Vector = _f(doc="centre", unit="m")
    strength: Number = _f(1.0, "force at unit distance (negative repels)", "N")
    falloff: Number = _f(2.0, "exponent p (2: inverse square)", ge=0, le=16)
    softening: Number = _f(0.01, "softening length s", "m", ge=0)
    _vectors = ("center",)


class VortexForce(_Model):
    """Swirl about an axis (``type = "vortex"``)."""

    type: Literal["vortex"]
    name: Name | None = _f(None, "name (default: the type)")
    center: Vector = _f(doc="a point on the axis", unit="m")
    axis: Vector | None = _f(None, "3-D: the axis direction (default +y)")
    strength: Number = _f(1.0, "tangential force at unit distance", "N")
    falloff: Number = _f(1.0, "exponent p", ge=0, le=16)
    softening: Number = _f(0.01, "softening length s", "m", ge=0)
    _vectors = ("center", "axis")


class NBodyForce(_Model):
    """Mutual gravity between all particles (``type = "nbody"``)."""

    type: Literal["nbody"]
    name: Name | None = _f(None, "name (default: the type)")
    G: Number = _f(1.0, "gravitational constant", "m³/(kg s²)", ge=0)
    softening: Number = _f(0.01, "softening length ε", "m", ge=0)
    method: Literal["all_pairs", "barnes_hut"] = _f("all_pairs", "exact sum, or a tree (n log n)")
    theta: Number = _f(0.5, "Barnes–Hut opening angle", ge=0, le=2)


Force = Annotated[
    GravityForce | DragForce | AttractorForce | VortexForce | NBodyForce,
    Field(discriminator="type"),
]


class PlaneCollider(_Model):
    """A collision plane (``type = "plane"``); outside is where the normal points."""

    type: Literal["plane"]
    name: Name | None = _f(None, "name (default: the type)")
    point: Vector = _f(doc="a point on the plane", unit="m")
    normal: Vector = _f(doc="the normal (normalised; not zero)")
    restitution: Number = _f(0.5, "coefficient of restitution k_r", ge=0, le=1)
    friction: Number = _f(0.0, "Coulomb friction coefficient μ", ge=0, le=100)
    epsilon: Number = _f(1e-9, "contact distance", "m", ge=0)
    _vectors = ("point", "normal")


Collider = Annotated[PlaneCollider, Field(discriminator="type")]


class UniformFlowField(_Model):
    """The same velocity everywhere (``type = "uniform"``)."""

    type: Literal["uniform"]
    velocity: Vector = _f(doc="the velocity", unit="m/s")
    _vectors = ("velocity",)


class RotationFlowField(_Model):
    """Rigid rotation ``g = ω × (x − c)`` (``type = "rotation"``)."""

    type: Literal["rotation"]
    center: Vector = _f(doc="centre", unit="m")
    angular_velocity: Number | Vector = _f(
        1.0, "2-D: a number (counter-clockwise positive); 3-D: a vector", "rad/s"
    )
    _vectors = ("center",)


FlowField = Annotated[UniformFlowField | RotationFlowField, Field(discriminator="type")]


class SceneModel(_Model):
    """A motes scene."""

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        frozen=True,
        title="motes scene",
        json_schema_extra={"$schema": "https://json-schema.org/draft/2020-12/schema"},
    )
    title: str | None = _f(None, "a title, for people", max_length=200)
    description: str | None = _f(None, "a description, for people", max_length=10_000)
    simulation: Simulation = _f(Simulation(), "settings of the run")
    particles: list[ParticleSet] = _f(doc="the particle sets", min_length=1)
    springs: list[SpringGroup] = _f([], "groups of damped springs")
    pins: list[Pin] = _f([], "pinned particles")
    forces: list[Force] = _f([], "force objects; each acts on every particle")
    colliders: list[Collider] = _f([], "collision objects")
    flow: FlowField | None = _f(None, "the velocity field of a `flow` system")


# ---------------------------------------------------------------------------
# problems: what is wrong, and where


@dataclass(frozen=True)
class Problem:
    """One problem of a scene: where, and what."""

    source: str
    line: int | None
    column: int | None
    path: str
    """The key path, as in ``forces[2].stiffness``."""
    message: str

    def __str__(self) -> str:
        where = self.source
        if self.line is not None:
            where += f":{self.line}:{self.column}"
        return f"{where}: {self.path + ': ' if self.path else ''}{self.message}"


def _path_str(path: tuple[str | int, ...]) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    if isinstance(value, str):
        return f"the string {value!r}" if len(value) < 40 else "a string"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _suggest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.6)
    if close:
        return f"; did you mean `{close[0]}`?"
    return f" (valid keys: {', '.join(f'`{o}`' for o in options)})" if len(options) < 20 else ""


_TAGS = {
    "particles": "shape",
    "springs": "kind",
    "forces": "type",
    "colliders": "type",
    "flow": "type",
}
_TAG_NAMES = set(_TAGS.values())


def _model_for(data_path: tuple[str | int, ...], data: Any) -> type[BaseModel] | None:
    """The model class that validates the table at ``data_path``."""
    unions: dict[str, Any] = {
        "particles": [PointsSet, GridSet, LineSet, BoxSet, BallSet],
        "springs": [PairSprings, ChainSprings, GridSprings],
        "forces": [GravityForce, DragForce, AttractorForce, VortexForce, NBodyForce],
        "colliders": [PlaneCollider],
        "flow": [UniformFlowField, RotationFlowField],
    }
    if not data_path:
        return SceneModel
    if data_path == ("simulation",):
        return Simulation
    head = data_path[0]
    if head == "pins" and len(data_path) == 2:
        return Pin
    if isinstance(head, str) and head in unions and len(data_path) == (1 if head == "flow" else 2):
        tag = data.get(_TAGS[head]) if isinstance(data, dict) else None
        for cls in unions[head]:
            if tag in _tag_values(cls, _TAGS[head]):
                return cls
    return None


def _tag_values(cls: type[BaseModel], tag: str) -> tuple[Any, ...]:
    ann = cls.model_fields[tag].annotation
    return getattr(ann, "__args__", ())


def _clean(data: Any, loc: tuple[str | int, ...]) -> tuple[tuple[str | int, ...], list[Any]]:
    """Drops the union tags pydantic puts into a location; returns the path
    in the document and the data along it."""
    path: list[str | int] = []
    trail = [data]
    node = data
    for part in loc:
        if isinstance(node, dict) and isinstance(part, str) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        elif isinstance(node, dict) and isinstance(part, str):
            # a tag of a union, or a key that is missing (the last part)
            if part == loc[-1] and part not in _TAG_NAMES:
                path.append(part)
            continue
        else:
            continue
        path.append(part)
        trail.append(node)
    return tuple(path), trail


def _message(err: dict[str, Any], path: tuple[str | int, ...], data: Any) -> str:
    kind = err["type"]
    value = err.get("input")
    ctx = err.get("ctx", {})
    got = _describe(value)
    key = path[-1] if path else ""
    if kind == "extra_forbidden":
        parent = _model_for(path[:-1], _lookup(data, path[:-1]))
        options = list(parent.model_fields) if parent else []
        return f"unknown key `{key}`{_suggest(str(key), options)}"
    if kind == "missing":
        return f"missing required key `{key}`"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        tag = ctx.get("discriminator", "").strip("'")
        expected = ctx.get("expected_tags", "")
        options = [t.strip().strip("'") for t in expected.split(",") if t.strip()]
        if kind == "union_tag_not_found":
            return (
                f"missing key `{tag}` (one of {expected})" if expected else f"missing key `{tag}`"
            )
        found = ctx.get("tag", "")
        close = difflib.get_close_matches(str(found), options, n=1, cutoff=0.5)
        hint = f"; did you mean `{close[0]}`?" if close else ""
        return f"unknown {tag} `{found}`{hint} (expected one of {expected})"
    if kind in ("float_type", "float_parsing"):
        return f"expected a number, got {got}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return f"expected a whole number, got {got}"
    if kind == "bool_type":
        return f"expected true or false, got {got}"
    if kind == "string_type":
        return f"expected a string, got {got}"
    if kind == "list_type":
        return f"expected an array, got {got}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"expected a table, got {got}"
    if kind == "finite_number":
        return "expected a finite number"
    if kind == "literal_error":
        expected = ctx.get("expected", "")
        options = [t.strip().strip("'") for t in expected.replace(" or ", ",").split(",")]
        close = difflib.get_close_matches(str(value), [o for o in options if o], n=1, cutoff=0.5)
        hint = f"; did you mean `{close[0]}`?" if close else ""
        return f"expected {expected}, got {got}{hint}"
    if kind == "greater_than":
        return f"must be > {ctx['gt']}, got {value!r}"
    if kind == "greater_than_equal":
        return f"must be >= {ctx['ge']}, got {value!r}"
    if kind == "less_than":
        return f"must be < {ctx['lt']}, got {value!r}"
    if kind == "less_than_equal":
        return f"must be <= {ctx['le']}, got {value!r}"
    if kind in ("too_short", "too_long"):
        n = len(value) if isinstance(value, (list, str)) else "?"
        lo, hi = ctx.get("min_length"), ctx.get("max_length")
        if isinstance(value, str):
            return f"must be at most {hi} characters long"
        if lo is not None and hi is not None:
            want = f"{lo} to {hi}" if lo != hi else f"{lo}"
        elif lo is not None:
            want = f"at least {lo}"
        else:
            want = f"at most {hi}"
        return f"expected {want} items, got {n}"
    if kind == "string_pattern_mismatch":
        return (
            f"{got} is not a valid name: use letters, digits, `_`, `-` or `.`, "
            "starting with a letter or `_`"
        )
    return f"{err['msg']} (got {got})"


def _lookup(data: Any, path: tuple[str | int, ...]) -> Any:
    for p in path:
        try:
            data = data[p]
        except (KeyError, IndexError, TypeError):
            return None
    return data


class _Problems:
    def __init__(self, doc: _document.Document) -> None:
        self.doc = doc
        self.items: list[Problem] = []

    def add(self, path: tuple[str | int, ...], message: str, *, key: bool = False) -> None:
        place = self.doc.place(path, key=key)
        line, col = place if place else (None, None)
        self.items.append(Problem(self.doc.source, line, col, _path_str(path), message))

    def sorted(self) -> list[Problem]:
        return sorted(self.items, key=lambda p: (p.line or 0, p.column or 0))


def _pydantic_problems(e: ValidationError, doc: _document.Document, out: _Problems) -> None:
    seen = set()
    for err in e.errors():
        path, _ = _clean(doc.data, tuple(err["loc"]))
        message = _message(err, path, doc.data)
        if (path, message) in seen:
            continue
        seen.add((path, message))
        if err["type"] == "missing":
            out.add(path[:-1], message)
        elif err["type"] == "union_tag_invalid":
            tag = str(err.get("ctx", {}).get("discriminator", "")).strip("'")
            out.add((*path, tag), message)
        else:
            out.add(path, message, key=err["type"] == "extra_forbidden")


_ADAPTERS = {
    "particles": TypeAdapter(ParticleSet),
    "springs": TypeAdapter(SpringGroup),
    "pins": TypeAdapter(Pin),
    "forces": TypeAdapter(Force),
    "colliders": TypeAdapter(Collider),
}


def _partial(data: dict[str, Any]) -> Any:
    """The parts of a scene that are valid on their own (the others None),
    so that whole-scene checks can still report on them."""
    from types import SimpleNamespace

    def one(adapter: TypeAdapter[Any], value: Any) -> Any:
        try:
            return adapter.validate_python(value)
        except ValidationError:
            return None

    sim = one(TypeAdapter(Simulation), data.get("simulation", {}))
    if sim is None:
        raw = data.get("simulation")
        dim = raw.get("dim") if isinstance(raw, dict) else None
        sim = Simulation(dim=dim if dim in (2, 3) and not isinstance(dim, bool) else 3)
    parts = {}
    for key, adapter in _ADAPTERS.items():
        raw = data.get(key, [])
        parts[key] = [one(adapter, v) for v in raw] if isinstance(raw, list) else []
    flow = None
    if data.get("flow") is not None:
        flow = one(TypeAdapter(FlowField), data["flow"])
    return SimpleNamespace(simulation=sim, flow=flow, **parts)


# ---------------------------------------------------------------------------
# the scene


@dataclass(frozen=True)
class SetLayout:
    """Where a particle set lives in the system: particles ``start`` to ``start + count``."""

    name: str
    start: int
    count: int
    particle_radius: float | None


def _memory_available() -> int | None:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _bytes(n: float) -> str:
    for unit in ("bytes", "KB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"


class Scene:
    """A validated scene: its settings and parts, and the text it came from.

    Build one with :meth:`load`, :meth:`from_toml`, :meth:`from_json` or
    :meth:`from_dict`; every problem of the input is reported at once as a
    :class:`~motes.SceneError` whose ``problems`` name file, line, column and
    key path.
    """

    def __init__(self, model: SceneModel, text: str, fmt: str, source: str) -> None:
        self.model = model
        self.text = text
        """The scene as given (TOML or JSON text)."""
        self.format = fmt
        self.source = source
        self._groups: list[tuple[np.ndarray, Any]] | None = None

    # -- loading -----------------------------------------------------------

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Scene:
        """Reads and validates a scene file (``.toml``, or ``.json`` for JSON)."""
        p = Path(path)
        try:
            raw = p.read_bytes()
        except IsADirectoryError:
            raise SceneError(
                [Problem(str(p), None, None, "", "is a folder, not a scene file")]
            ) from None
        except OSError as e:
            raise SceneError(
                [Problem(str(p), None, None, "", f"cannot read: {e.strerror}")]
            ) from None
        fmt = "json" if p.suffix.lower() == ".json" else "toml"
        return cls._parse(raw, fmt, str(p))

    @classmethod
    def from_toml(cls, text: str, source: str = "<string>") -> Scene:
        """Validates a scene given as TOML text."""
        return cls._parse(text, "toml", source)

    @classmethod
    def from_json(cls, text: str, source: str = "<string>") -> Scene:
        """Validates a scene given as JSON text."""
        return cls._parse(text, "json", source)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> Scene:
        """Validates a scene given as a dict of the same schema."""
        import json

        return cls._parse(json.dumps(data, indent=2), "json", source)

    @classmethod
    def _parse(cls, raw: bytes | str, fmt: str, source: str) -> Scene:
        try:
            doc = _document.parse(raw, source, fmt)
        except _document.SyntaxProblem as e:
            raise SceneError([Problem(source, e.line, e.column, "", e.message)]) from None
        text = raw if isinstance(raw, str) else _document.decode(raw)
        problems = _Problems(doc)
        if not isinstance(doc.data, dict):
            problems.add((), f"a scene is a table of settings, got {_describe(doc.data)}")
            raise SceneError(problems.items)
        if not doc.data:
            problems.add((), "the scene is empty: it needs at least one [[particles]] set")
            raise SceneError(problems.items)
        try:
            model = SceneModel.model_validate(doc.data)
        except ValidationError as e:
            _pydantic_problems(e, doc, problems)
            _check(_partial(doc.data), doc, problems)
            raise SceneError(problems.sorted()) from None
        _check(model, doc, problems)
        if problems.items:
            raise SceneError(problems.sorted())
        return cls(model, text, fmt, source)

    # -- what it holds -----------------------------------------------------

    @property
    def simulation(self) -> Simulation:
        return self.model.simulation

    @property
    def dim(self) -> int:
        return self.model.simulation.dim

    def layout(self) -> list[SetLayout]:
        """The particle sets in the order they are added to the system."""
        out, start = [], 0
        for s in self.model.particles:
            n = s.size(self.dim)
            out.append(SetLayout(s.name, start, n, s.particle_radius))
            start += n
        return out

    @property
    def n_particles(self) -> int:
        return sum(s.size(self.dim) for s in self.model.particles)

    def __repr__(self) -> str:
        sim = self.simulation
        return (
            f"Scene({self.source!r}, dim={sim.dim}, particles={self.n_particles}, "
            f"integrator={sim.integrator!r}, frames={sim.frames})"
        )

    # -- building ----------------------------------------------------------

    def build(self) -> Any:
        """A ready system: a ``ParticleSystem`` (or a ``FlowSystem`` for
        ``system = "flow"``) at t = 0, the same bit for bit for the same scene."""
        from motes import _build

        return _build.build(self)

    def springs(self) -> np.ndarray:
        """The (m, 2) particle index pairs of every spring, in build order."""

        pairs = [p for p, _ in self.spring_groups()]
        return np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=np.int64)

    def spring_groups(self) -> list[tuple[np.ndarray, Any]]:
        """(global index pairs, group) of each spring group, made once (the
        scene does not change; do not modify the arrays)."""
        from motes import _build

        if self._groups is None:
            self._groups = _build.spring_groups(self)
        return self._groups


# ---------------------------------------------------------------------------
# checks that need the whole scene


def _count_springs(model: SceneModel) -> int:
    sets = {s.name: s for _, s in _live(model.particles)}
    total = 0
    for _, g in _live(model.springs):
        s = sets.get(g.set)
        if s is None:
            continue
        if isinstance(g, PairSprings):
            total += len(g.pairs)
        elif isinstance(g, ChainSprings):
            n = s.size(model.simulation.dim)
            total += n if g.closed and n > 2 else n - 1
        elif isinstance(g, GridSprings) and isinstance(s, GridSet):
            c = s.counts
            for a in range(len(c)):
                others = math.prod(c) // c[a]
                if g.structural:
                    total += max(c[a] - 1, 0) * others
                if g.bend:
                    total += max(c[a] - 2, 0) * others
            if g.shear:
                for a in range(len(c)):
                    for b in range(a + 1, len(c)):
                        rest = math.prod(c) // (c[a] * c[b])
                        total += 2 * max(c[a] - 1, 0) * max(c[b] - 1, 0) * rest
    return total


def _live(items: list[Any]) -> list[tuple[int, Any]]:
    """The parts that passed validation, with their indices in the document."""
    return [(i, x) for i, x in enumerate(items) if x is not None]


def _check(model: Any, doc: _document.Document, out: _Problems) -> None:
    """Checks that need the whole scene. ``model`` is a ``SceneModel``, or
    after type errors a stand-in whose failed parts are None."""
    sim = model.simulation
    raw = doc.data.get("particles") if isinstance(doc.data, dict) else None
    raw_names = (
        {p.get("name") for p in raw if isinstance(p, dict)} if isinstance(raw, list) else set()
    )
    dim = sim.dim

    def vectors(prefix: tuple[str | int, ...], part: _Model) -> None:
        for name in part._vectors:
            value = getattr(part, name)
            if value is not None and len(value) != dim:
                out.add(
                    (*prefix, name), f"expected {dim} components (dim = {dim}), got {len(value)}"
                )
        if isinstance(part, PointsSet):
            for key in ("positions", "velocities"):
                for i, v in enumerate(getattr(part, key) or []):
                    if len(v) != dim:
                        out.add(
                            (*prefix, key, i),
                            f"expected {dim} components (dim = {dim}), got {len(v)}",
                        )
        if isinstance(part, GridSet) and len(part.counts) != dim:
            out.add(
                (*prefix, "counts"), f"expected {dim} counts (dim = {dim}), got {len(part.counts)}"
            )

    def unique(kind: str, items: list[Any]) -> None:
        seen: dict[str, int] = {}
        for i, item in _live(items):
            name = item.name
            if name is None:
                continue
            if name in seen:
                out.add((kind, i, "name"), f"the name `{name}` is taken by {kind}[{seen[name]}]")
            seen[name] = i

    for i, s in _live(model.particles):
        vectors(("particles", i), s)
        n = s.size(dim)
        if isinstance(s, PointsSet):
            for key in ("velocities", "masses"):
                arr = getattr(s, key)
                if arr is not None and len(arr) != n:
                    out.add(
                        ("particles", i, key),
                        f"expected {n} items (one per position), got {len(arr)}",
                    )
        if isinstance(s, BallSet):
            if s.shape == "sphere" and dim != 3:
                out.add(("particles", i, "shape"), "a sphere needs dim = 3; use `disk` in 2-D")
            if s.normal is not None and dim == 2:
                out.add(("particles", i, "normal"), "only 3-D disks take a normal")
            if s.normal is not None and not any(s.normal):
                out.add(("particles", i, "normal"), "the normal must not be zero")
        if isinstance(s, BoxSet) and len(s.min) == len(s.max):
            if any(lo > hi for lo, hi in zip(s.min, s.max, strict=True)):
                out.add(("particles", i, "max"), "every component of `max` must be >= `min`")
    unique("particles", model.particles)
    sets = {s.name: (i, s) for i, s in _live(model.particles)}
    names = list(sets)

    def ref(path: tuple[str | int, ...], name: str | None) -> Any:
        if name is None or (name in raw_names and name not in sets):
            return None  # a set with problems of its own
        if name not in sets:
            close = difflib.get_close_matches(name, names, n=1, cutoff=0.5)
            hint = f"; did you mean `{close[0]}`?" if close else f" (sets: {', '.join(names)})"
            out.add(path, f"no particle set is named `{name}`{hint}")
            return None
        return sets[name][1]

    def index_ok(path: tuple[str | int, ...], index: int, set_: Any) -> None:
        n = set_.size(dim)
        if not -n <= index < n:
            out.add(path, f"index {index} is out of range for set `{set_.name}` of {n} particles")

    for i, g in _live(model.springs):
        s = ref(("springs", i, "set"), g.set)
        if isinstance(g, PairSprings):
            t = ref(("springs", i, "to_set"), g.to_set) if g.to_set else s
            if s is not None and t is not None:
                for j, (a, b) in enumerate(g.pairs):
                    index_ok(("springs", i, "pairs", j, 0), a, s)
                    index_ok(("springs", i, "pairs", j, 1), b, t)
                    if s is t and a % s.size(dim) == b % s.size(dim):
                        out.add(
                            ("springs", i, "pairs", j), "a spring needs two different particles"
                        )
        elif isinstance(g, GridSprings) and s is not None and not isinstance(s, GridSet):
            out.add(
                ("springs", i, "set"), f"`grid` springs need a grid set; `{s.name}` is a {s.shape}"
            )
        elif isinstance(g, ChainSprings) and s is not None and s.size(dim) < 2:
            out.add(("springs", i, "set"), f"a chain needs at least 2 particles; `{s.name}` has 1")
    unique("springs", model.springs)
    for i, p in _live(model.pins):
        s = ref(("pins", i, "set"), p.set)
        if s is not None:
            for j, k in enumerate(p.indices):
                index_ok(("pins", i, "indices", j), k, s)
    unique("pins", model.pins)
    for key, items in (("forces", model.forces), ("colliders", model.colliders)):
        for i, part in _live(items):
            vectors((key, i), part)
        unique(key, items)
    for i, c in _live(model.colliders):
        if len(c.normal) == dim and not any(c.normal):
            out.add(("colliders", i, "normal"), "the normal must not be zero")
    for i, f in _live(model.forces):
        if isinstance(f, VortexForce) and f.axis is not None:
            if dim == 2:
                out.add(("forces", i, "axis"), "only 3-D vortices take an axis")
            elif not any(f.axis):
                out.add(("forces", i, "axis"), "the axis must not be zero")

    if sim.system == "flow":
        if model.flow is None:
            out.add(("simulation", "system"), "a `flow` system needs a [flow] table with its field")
        else:
            vectors(("flow",), model.flow)
            w = model.flow.angular_velocity if isinstance(model.flow, RotationFlowField) else None
            if isinstance(w, list) and dim == 2:
                out.add(("flow", "angular_velocity"), "in 2-D the angular velocity is a number")
            if isinstance(w, float) and dim == 3:
                pass  # about +y
        for key in ("springs", "pins", "forces", "colliders"):
            if getattr(model, key):
                out.add(
                    (key,), f"a `flow` system has no {key}: its particles only follow the field"
                )
        if sim.integrator not in ("euler", "midpoint", "rk4", "rk45"):
            out.add(
                ("simulation", "integrator"),
                f"a `flow` system is first order: use euler, midpoint, rk4 or rk45, not `{sim.integrator}`",
            )
    elif model.flow is not None:
        out.add(("flow",), 'a [flow] field needs `system = "flow"` in [simulation]')

    # the size of it all, before anything is allocated
    n = sum(s.size(dim) for _, s in _live(model.particles))
    springs = _count_springs(model)
    width = 4 if sim.dtype == "float32" else 8
    need = n * (width * dim * 8 + 8 * 4) + springs * (8 * 8 + width * dim)
    have = _memory_available()
    if have is not None and need > 0.8 * have:
        path: tuple[str | int, ...] = ("particles",)
        biggest, big = max(_live(model.particles), key=lambda item: item[1].size(dim))
        key = "counts" if isinstance(big, GridSet) else "count"
        path = ("particles", biggest, key) if hasattr(big, key) else ("particles", biggest)
        out.add(
            path,
            f"the scene needs about {_bytes(need)} of memory ({n:,} particles, {springs:,} springs); "
            f"this machine has {_bytes(have)} available",
        )
    if sim.frames > 10_000_000:
        out.add(("simulation", "fps"), f"{sim.frames:,} frames is too many (at most 10,000,000)")


# ---------------------------------------------------------------------------
# the format's own documentation


def json_schema() -> dict[str, Any]:
    """The JSON Schema of the scene format (draft 2020-12)."""
    schema = SceneModel.model_json_schema()
    return schema


def _type_of(prop: dict[str, Any], defs: dict[str, Any]) -> str:
    if "$ref" in prop or "oneOf" in prop:
        return "table"
    if "const" in prop:
        return f"`{prop['const']!r}`".replace("'", '"')
    if "enum" in prop:
        return " \\| ".join(
            f"`{e}`".replace("'", '"') if not isinstance(e, str) else f'`"{e}"`'
            for e in prop["enum"]
        )
    if "anyOf" in prop:
        parts = [_type_of(p, defs) for p in prop["anyOf"] if p.get("type") != "null"]
        return " or ".join(parts)
    t = prop.get("type")
    if t == "array":
        inner = _type_of(prop.get("items", {}), defs)
        lo, hi = prop.get("minItems"), prop.get("maxItems")
        size = f"{lo}" if lo == hi and lo is not None else (f"{lo}–{hi}" if hi else "")
        if inner in ("number", "integer") and size == "2–3":
            return "vector"
        inner = "tables" if inner == "table" else inner
        return f"array of {inner}" + (f" ({size})" if size else "")
    return {"number": "number", "integer": "integer", "string": "string", "boolean": "boolean"}.get(
        str(t), str(t)
    )


def _range_of(prop: dict[str, Any]) -> str:
    if "anyOf" in prop:
        for p in prop["anyOf"]:
            r = _range_of(p)
            if r:
                return r
        return ""
    parts = []
    for key, sym in (
        ("exclusiveMinimum", ">"),
        ("minimum", "≥"),
        ("exclusiveMaximum", "<"),
        ("maximum", "≤"),
    ):
        if key in prop:
            value = prop[key]
            shown = (
                "2⁶³"
                if value == 2**63
                else (f"{value:g}" if isinstance(value, float) else f"{value}")
            )
            parts.append(f"{sym} {shown}")
    return ", ".join(parts)


def reference_markdown() -> str:
    """The key reference of docs/scenes.md, generated from the models."""
    schema = json_schema()
    defs = schema.get("$defs", {})
    order = [
        ("Scene (top level)", schema),
        ("[simulation]", defs["Simulation"]),
        ('[[particles]] shape = "points"', defs["PointsSet"]),
        ('[[particles]] shape = "grid"', defs["GridSet"]),
        ('[[particles]] shape = "line"', defs["LineSet"]),
        ('[[particles]] shape = "box"', defs["BoxSet"]),
        ('[[particles]] shape = "sphere" or "disk"', defs["BallSet"]),
        ('[[springs]] kind = "pairs"', defs["PairSprings"]),
        ('[[springs]] kind = "chain"', defs["ChainSprings"]),
        ('[[springs]] kind = "grid"', defs["GridSprings"]),
        ("[[pins]]", defs["Pin"]),
        ('[[forces]] type = "gravity"', defs["GravityForce"]),
        ('[[forces]] type = "drag"', defs["DragForce"]),
        ('[[forces]] type = "attractor"', defs["AttractorForce"]),
        ('[[forces]] type = "vortex"', defs["VortexForce"]),
        ('[[forces]] type = "nbody"', defs["NBodyForce"]),
        ('[[colliders]] type = "plane"', defs["PlaneCollider"]),
        ('[flow] type = "uniform"', defs["UniformFlowField"]),
        ('[flow] type = "rotation"', defs["RotationFlowField"]),
    ]
    lines = []
    for title, d in order:
        lines.append(f"### {title}")
        lines.append("")
        if d.get("description") and d is not schema:
            lines.append(" ".join(d["description"].replace("``", "`").split()))
            lines.append("")
        lines.append("| key | type | unit | default | range | meaning |")
        lines.append("|---|---|---|---|---|---|")
        required = set(d.get("required", []))
        for key, prop in d.get("properties", {}).items():
            if "default" in prop:
                default = prop["default"]
                shown = "—" if default is None else f"`{_toml(default)}`"
                if isinstance(default, dict):
                    shown = "(defaults)"
            else:
                shown = "**required**" if key in required else "—"
            unit = prop.get("unit", "")
            meaning = " ".join(prop.get("description", "").split())
            if not meaning and "const" in prop:
                meaning = "selects this kind"
            lines.append(
                f"| `{key}` | {_type_of(prop, defs)} | {unit} | {shown} | {_range_of(prop)} | "
                f"{meaning} |"
            )
        lines.append("")
    return "\n".join(lines)


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)
