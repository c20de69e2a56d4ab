"""The scene format, defined once as pydantic models.

Every field states its meaning, its unit (``unit`` in the JSON Schema) and
its range here; the validator (:mod:`motes.scene`), the JSON Schema and the
key reference (:mod:`motes.scene.reference`) and the live viewer's parameter
panel (fields marked :class:`Tunable`) all come from these definitions.
Units are SI: m, s, kg, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, create_model

from motes import _motes
from motes._kinds import by_scene_type

# ---------------------------------------------------------------------------
# field helpers: every field states its unit and meaning once, here


def _f(default: Any = ..., doc: str = "", unit: str | None = None, **kw: Any) -> Any:
    extra: dict[str, Any] = {}
    if unit is not None:
        extra["unit"] = unit
    return Field(default, description=doc, json_schema_extra=extra or None, **kw)


Name = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_.-]*$", max_length=64)]
AttributeName = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{0,63}$")]
"""A per-particle attribute's name (``temperature``)."""
Number = Annotated[float, Field(allow_inf_nan=False)]
Vector = Annotated[list[Number], Field(min_length=2, max_length=3)]

Point3 = Annotated[list[Number], Field(min_length=3, max_length=3)]
"""A point of a mesh: three numbers (m)."""
Triangle = Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=3, max_length=3)]
"""A triangle: three vertex indices."""

MAX_COUNT = 2**40  # far beyond any machine; the memory check refuses sooner


@dataclass(frozen=True)
class Tunable:
    """Marks a field that the live viewer's panel may change while the scene
    runs (``Annotated[Number, Tunable()]``); the JSON Schema does not show it.

    The field's own range holds; ``min`` and ``max`` (in the field's unit)
    narrow it for the panel, where a value the format allows would stall or
    wreck a running simulation (a ``dt`` of 1e-300 s never finishes a frame).
    """

    min: float | None = None
    max: float | None = None


class Part(BaseModel):
    """A part of a scene: strict (no string becomes a number), closed (an
    unknown key is an error) and frozen."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)
    vector_fields: ClassVar[tuple[str, ...]] = ()
    """Fields that hold one point or direction: they need ``dim`` components."""


# ---------------------------------------------------------------------------
# the models

INTEGRATOR_NAMES = tuple(_motes.INTEGRATORS)
"""Every integrator, as the engine names them."""
FLOW_INTEGRATORS = tuple(_motes.FIRST_ORDER_INTEGRATORS)
"""The integrators of first-order (``flow``) systems."""


class Simulation(Part):
    """Settings of the whole run (the ``[simulation]`` table)."""

    system: Literal["particles", "flow"] = _f(
        "particles",
        "`particles`: Newton's second law with forces, springs and colliders; "
        "`flow`: massless particles carried by the `[flow]` field (x' = g(x, t))",
    )
    dim: Literal[2, 3] = _f(3, "spatial dimension")
    dtype: Literal["float64", "float32"] = _f("float64", "float type of the state")
    integrator: Annotated[Literal[INTEGRATOR_NAMES], Tunable()] = _f(  # type: ignore[valid-type]
        "symplectic_euler",
        "the solver; `flow` systems take euler, midpoint, rk4 or rk45",
    )
    dt: Annotated[Number, Tunable(min=1e-7, max=0.1)] = _f(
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
    seed: int = _f(
        0,
        "seed of every random placement and velocity, of the emitters' draws, and of "
        "each turbulence that gives no `seed` of its own",
        ge=0,
        lt=2**63,
    )
    max_particles: int | None = _f(
        None,
        "emitters stop emitting (with a warning) at this many particles "
        "(default: from the machine's memory)",
        ge=1,
        le=MAX_COUNT,
    )

    @property
    def frames(self) -> int:
        """Number of frames, the first at t = 0 and the last at or before ``duration``."""
        return math.floor(self.duration * self.fps * (1 + 1e-12)) + 1


class _Set(Part):
    name: Name = _f(doc="name of the set, unique; springs and pins refer to it")
    mass: Number = _f(1.0, "mass of each particle", "kg", gt=0)
    velocity: Vector | None = _f(None, "initial velocity of each particle (default zero)", "m/s")
    velocity_spread: Number = _f(
        0.0, "standard deviation of a normal random velocity added per component", "m/s", ge=0
    )
    particle_radius: Number | None = _f(
        None, "drawn size of each particle (the viewer uses it; no physics)", "m", ge=0
    )
    vector_fields: ClassVar[tuple[str, ...]] = ("velocity",)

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
    vector_fields = ("velocity", "origin")

    def size(self, dim: int) -> int:
        return math.prod(self.counts)


class LineSet(_Set):
    """Particles evenly spaced from ``start`` to ``end``, both included (``shape = "line"``)."""

    shape: Literal["line"]
    start: Vector = _f(doc="first particle", unit="m")
    end: Vector = _f(doc="last particle", unit="m")
    count: int = _f(doc="number of particles", ge=2, le=MAX_COUNT)
    vector_fields = ("velocity", "start", "end")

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
    vector_fields = ("velocity", "min", "max")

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
    vector_fields = ("velocity", "center", "normal")

    def size(self, dim: int) -> int:
        return self.count


ParticleSet = Annotated[
    PointsSet | GridSet | LineSet | BoxSet | BallSet, Field(discriminator="shape")
]


class _Springs(Part):
    name: Name | None = _f(None, "name of the group (default: springs + its index)")
    set: Name = _f(doc="the particle set the springs connect")
    stiffness: Annotated[Number, Tunable(max=1e9)] = _f(100.0, "spring constant k_s", "N/m", gt=0)
    damping: Annotated[Number, Tunable(max=1e9)] = _f(0.0, "damping constant k_d", "N s/m", ge=0)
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


class Pin(Part):
    """Particles held fixed (infinite mass)."""

    name: Name | None = _f(None, "name (default: pin + its index)")
    set: Name = _f(doc="the particle set")
    indices: list[int] = _f(
        doc="indices in the set (a negative index counts from the end)", min_length=1
    )


class ColliderKey(Part):
    """One key of a moving collider's ``keys``: where its reference point is
    at a time and how it is turned from where it is given (a key without
    `center` keeps the given place, one without `rotation` is not turned).
    Positions are linear between keys, rotations slerped (the shorter way);
    before the first key and after the last the collider holds still."""

    t: Number = _f(doc="the key's time (keys strictly ascending)", unit="s")
    center: Vector | None = _f(None, "where the collider's reference point is at `t`", "m")
    rotation: Annotated[list[Number], Field(min_length=4, max_length=4)] | None = _f(
        None,
        "the turn about the reference point from where the collider is given: a unit "
        "quaternion [w, x, y, z] (length 1 within 1e-6, normalised; about z in 2-D)",
    )
    vector_fields = ("center",)


# Forces and colliders: one model per declared kind that scenes list, made
# from the engine's declaration (motes._motes.KINDS): its parameters, their
# meaning, unit, default and limits are written once, in the Rust core.

PANEL_LIMIT = 1e9
"""The viewer's panel keeps a tunable number without declared limits within
±PANEL_LIMIT (in its unit): beyond, a running simulation stalls or blows up."""


def _kind_field(p: dict[str, Any]) -> tuple[Any, Any]:
    """The annotation and field of one declared parameter."""
    t: Any
    if p["kind"] == "number":
        t = Number
    elif p["kind"] == "vector":
        t = Vector
    elif p["kind"] == "choice":
        t = Literal[tuple(p["choices"])]
    elif p["kind"] == "name":
        t = AttributeName
    elif p["kind"] == "flag":
        t = bool
    elif p["kind"] == "quaternion":
        t = Annotated[list[Number], Field(min_length=4, max_length=4)]
    elif p["kind"] == "points":
        t = list[Point3]
    elif p["kind"] == "triangles":
        t = list[Triangle]
    elif p["kind"] == "triple":
        t = Annotated[list[Number], Field(min_length=3, max_length=3)]
    elif p["kind"] == "keys":
        t = Annotated[list[ColliderKey], Field(min_length=1)]
    elif p["kind"] == "per_item":
        # the limits hold for each value
        bounds = {k: v for k, v in (("ge", p["min"]), ("le", p["max"])) if v is not None}
        one = Annotated[float, Field(allow_inf_nan=False, **bounds)]
        t = one | list[one]
    else:
        raise AssertionError(f"a scene cannot hold a {p['kind']} parameter ({p['name']})")
    doc = p["doc"] + (f" (default: {p['derived']})" if p["derived"] else "")
    default: Any = ... if p["required"] else p["default"]
    if p["derived"]:
        t = t | None
    limits = {k: v for k, v in (("ge", p["min"]), ("le", p["max"])) if v is not None}
    if p["kind"] == "per_item":
        limits = {}
    if p["tunable"]:
        panel = Tunable(
            min=None if p["min"] is not None else -PANEL_LIMIT,
            max=None if p["max"] is not None else PANEL_LIMIT,
        )
        t = Annotated[t, panel]
    return t, _f(default, doc, p["unit"] or None, **limits)


def _kind_model(
    spec: dict[str, Any], suffix: str, typed: bool = True, **extra: tuple[Any, Any]
) -> type[Part]:
    """The model of a ``[[forces]]`` or ``[[colliders]]`` part of one kind
    (``typed``: with its ``type``), or of an ``[[emitters]]`` or ``[[kill]]``
    part (one kind each), with ``extra`` fields."""
    fields: dict[str, Any] = {}
    if typed:
        fields["type"] = (Literal[spec["scene_type"]], ...)
    fields["name"] = (Name | None, _f(None, "name (default: the type)" if typed else "name"))
    for p in spec["params"]:
        fields[p["name"]] = _kind_field(p)
    fields.update(extra)
    doc = spec["doc"].replace("`", "``").rstrip(".")
    doc += f' (``type = "{spec["scene_type"]}"``).' if typed else "."
    model: type[Part] = create_model(
        spec["name"] + suffix, __base__=Part, __doc__=doc, __module__=__name__, **fields
    )
    model.vector_fields = tuple(p["name"] for p in spec["params"] if p["kind"] == "vector")
    return model


MAX_NOISE_SEED = 2**53 - 1
"""The largest seed of a turbulence (a whole number a float holds exactly)."""


def _force_extras(scene_type: str) -> dict[str, tuple[Any, Any]]:
    """Fields whose scene meaning differs from the declaration's: a
    turbulence's ``seed``, when the scene does not give one, is the
    scene's ``[simulation] seed`` (see :func:`motes.scene.compile.noise_seed`)."""
    if scene_type != "turbulence":
        return {}
    seed = Annotated[float, Field(allow_inf_nan=False, ge=0, le=MAX_NOISE_SEED)]
    return {
        "seed": (
            seed | None,
            _f(
                None,
                "noise seed, a whole number in [0, 2^53 - 1] (default: the scene's "
                "`[simulation] seed`, modulo 2^53)",
            ),
        )
    }


def _collider_extras(scene_type: str) -> dict[str, tuple[Any, Any]]:
    """Fields whose scene meaning differs from the declaration's: a
    triangle mesh's ``vertices`` and ``triangles`` may instead come from a
    mesh file, ``path`` (see :mod:`motes.scene.meshes`)."""
    if scene_type != "triangle_mesh":
        return {}
    return {
        "path": (
            str | None,
            _f(
                None,
                "a mesh file (.obj, .ply or .stl) in the scene's folder or below, relative to "
                "it, instead of `vertices` and `triangles`",
                min_length=1,
                max_length=4096,
            ),
        ),
        "vertices": (
            list[Point3] | None,
            _f(None, "the vertices, rows [x, y, z] (or `path`)", "m"),
        ),
        "triangles": (
            list[Triangle] | None,
            _f(
                None,
                "the triangles: three indices into `vertices` each, corners counter-clockwise "
                "seen from outside (or `path`)",
            ),
        ),
    }


FORCE_MODELS: dict[str, type[Part]] = {
    t: _kind_model(spec, "Force", True, **_force_extras(t))
    for t, spec in by_scene_type("force").items()
}
"""The model of each force kind scenes list, by its ``type``."""
COLLIDER_MODELS: dict[str, type[Part]] = {
    t: _kind_model(spec, "Collider", True, **_collider_extras(t))
    for t, spec in by_scene_type("collider").items()
}
"""The model of each collider kind, by its ``type``."""

VortexForce = FORCE_MODELS["vortex"]  # the scene checks look at its axis

EmitterPart: type[Part] = _kind_model(
    by_scene_type("emitter")["emitter"],
    "Part",
    typed=False,
    attributes=(
        dict[AttributeName, Number | list[Number]],
        _f({}, "initial values of other attributes of its particles (name = value or values)"),
    ),
    mesh_points=(
        list[Vector] | None,
        _f(None, 'the points of a `source = "points"` emitter', "m"),
    ),
    mesh_vertices=(
        list[Annotated[list[Number], Field(min_length=3, max_length=3)]] | None,
        _f(None, 'the vertices of a `source = "triangles"` emitter (3-D)', "m"),
    ),
    mesh_triangles=(
        list[Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=3, max_length=3)]]
        | None,
        _f(None, "the triangles of the mesh: three indices into `mesh_vertices` each"),
    ),
    keyframes=(
        list[Annotated[list[Number], Field(min_length=3, max_length=4)]] | None,
        _f(
            None,
            "the source's offset over time: rows [time, x, y(, z)], times ascending; "
            "linear between them, held outside",
            "s, m",
        ),
    ),
    on_death_of=(
        Name | None,
        _f(
            None,
            "with `per_death` > 0: the particle set or the emitter (this one or an earlier one) "
            "whose particles' deaths it answers (default: every death)",
        ),
    ),
)
"""An ``[[emitters]]`` part, from the engine's declaration of ``Emitter``."""
KillPart: type[Part] = _kind_model(by_scene_type("kill")["kill"], "Part", typed=False)
"""A ``[[kill]]`` part, from the engine's declaration of ``Kill``."""

if TYPE_CHECKING:  # the parts of the declared kinds: fields made at import
    Force = Any
    Collider = Any
    Emitter = Any
    Kill = Any
else:
    Emitter = EmitterPart
    Kill = KillPart
    Force = Annotated[Union[tuple(FORCE_MODELS.values())], Field(discriminator="type")]  # noqa: UP007
    Collider = Annotated[Union[tuple(COLLIDER_MODELS.values())], Field(discriminator="type")]  # noqa: UP007


class UniformFlowField(Part):
    """The same velocity everywhere (``type = "uniform"``)."""

    type: Literal["uniform"]
    velocity: Vector = _f(doc="the velocity", unit="m/s")
    vector_fields = ("velocity",)


class RotationFlowField(Part):
    """Rigid rotation ``g = ω × (x − c)`` (``type = "rotation"``)."""

    type: Literal["rotation"]
    center: Vector = _f(doc="centre", unit="m")
    angular_velocity: Number | Vector = _f(
        1.0, "2-D: a number (counter-clockwise positive); 3-D: a vector", "rad/s"
    )
    vector_fields = ("center",)


FlowField = Annotated[UniformFlowField | RotationFlowField, Field(discriminator="type")]


class RampsTable(Part):
    """Ramps over normalised age (age / lifetime, in [0, 1]) for drawing:
    each particle's colour and size over its life (the ``[ramps]`` table).
    Keys are rows ``[position, value...]``, positions strictly increasing in
    [0, 1]; linear between keys, the end keys' values held outside them. An
    immortal particle (``lifetime = inf``) takes the value at 0. Drawing
    only: the physics never reads them; a bake records them."""

    color: list[Annotated[list[Number], Field(min_length=1)]] | None = _f(
        None,
        "the colour over life: rows [position, r, g, b], RGB in [0, 1]; the viewer "
        "colours by it (colour mode `color over life`)",
    )
    size: list[Annotated[list[Number], Field(min_length=1)]] | None = _f(
        None,
        "the drawn size over life: rows [position, factor], a factor >= 0 on each "
        "particle's drawn diameter (twice its `radius`)",
    )
    color_blend: Literal["replace", "multiply"] = _f(
        "replace",
        "`replace`: particles are drawn in the ramp's colour; `multiply`: in the ramp's "
        "colour times their own `color` (red and green sparks both fade)",
    )


class SceneModel(Part):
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
    particles: list[ParticleSet] = _f([], "the particle sets (a scene needs sets or emitters)")
    springs: list[SpringGroup] = _f([], "groups of damped springs")
    pins: list[Pin] = _f([], "pinned particles")
    forces: list[Force] = _f([], "force objects; each acts on every particle")
    colliders: list[Collider] = _f([], "collision objects")
    emitters: list[Emitter] = _f([], "sources of particles born during the run")
    kill: list[Kill] = _f([], "rules that kill particles at the end of every step")
    flow: FlowField | None = _f(None, "the velocity field of a `flow` system")
    ramps: RampsTable | None = _f(
        None, "colour and size over normalised age, for drawing (the viewer, bakes)"
    )
