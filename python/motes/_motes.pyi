"""Type stubs and reference documentation of the compiled core.

Units are SI throughout: m, s, kg, N. Arrays are numpy float64, or float32
for a system made with ``dtype="float32"``; vector quantities of n
particles have shape ``(n, dim)``. Properties that return the state's
arrays return read-only copies: a write to one raises (``ValueError:
assignment destination is read-only``) instead of changing nothing; assign
a whole array back, or use the indexed setters (``set_positions(indices,
values)``, ``set_velocities``, ``set_masses``).

Default integrators follow one rule: a call given a duration (``advance``,
``run``, ``frames``, ``motes.bake(ps, ...)``, ``motes.solve_ivp``) uses
rk45; a call given a step ``dt`` (``step``, ``integrate``) uses the
system's fixed-step default, ``symplectic_euler`` for a ParticleSystem (as
scenes) and ``rk4`` for first-order systems (``FlowSystem``, the objects of
``integrate``), which symplectic integrators cannot step.
"""

from collections.abc import Callable, Iterator, Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt
from typing_extensions import Self

__all__ = [
    "__version__",
    "INTEGRATORS",
    "FIRST_ORDER_INTEGRATORS",
    "ParticleSystem",
    "State",
    "Stats",
    "Attributes",
    "MotesError",
    "InputError",
    "InputTypeError",
    "OutOfMemoryError",
    "ParticleIndexError",
    "ForceError",
    "SolverError",
    "ForceField",
    "Kind",
    "KINDS",
    "STANDARD_GRAVITY",
    "FlowSystem",
    "UniformFlow",
    "RotationFlow",
    "integrate",
    "set_num_threads",
    "get_num_threads",
    "simd_level",
    "simd_levels",
    "set_simd_level",
    "simd_level_from_env",
    "memory_bandwidth",
    "_parse_toml",
]

__version__: str
INTEGRATORS: list[str]
"""Valid integrator names: euler, midpoint, rk4, rk45, symplectic_euler, verlet."""
FIRST_ORDER_INTEGRATORS: list[str]
"""The integrators that need no split into positions and velocities (all but
symplectic_euler and verlet): those of first-order systems (``FlowSystem``)."""

_ArrayLike = npt.ArrayLike
_Vector = Sequence[float] | npt.NDArray[np.float64]
_Forces = npt.NDArray[np.float64]

class MotesError(Exception):
    """Base class of every error motes raises on purpose."""

class InputError(MotesError, ValueError):
    """An argument with a wrong shape, range or value."""

class InputTypeError(InputError, TypeError):
    """An argument of the wrong type or dtype (also a TypeError)."""

class OutOfMemoryError(MotesError, MemoryError):
    """A size asked for (particles, a buffer) that memory cannot hold; nothing was changed."""

class ParticleIndexError(MotesError, IndexError):
    """An index that names no particle."""

class ForceError(MotesError):
    """A force object or user callback failed during a step."""

class SolverError(MotesError):
    """The integration could not go on (non-finite state, step underflow)."""

STANDARD_GRAVITY: float
"""Standard gravity (m/s²), what ``Gravity()`` pulls with along −y."""

KINDS: list[dict[str, Any]]
"""Every declared force and collider kind (forces first): name, scene type,
category, whether scenes list it, doc, and its parameters (name, kind,
choices, required, default, derived, min, max, unit, doc). The classes of
``motes._kinds`` are made from it."""

class Kind:
    """The base class of every force and collider class (``motes.Gravity``,
    ``motes.Plane``, …): a declared kind and its parameters, checked when it
    is made. Parameters read as attributes."""

    def __new__(cls, kind: str, params: dict[str, Any]) -> Self: ...
    @property
    def kind(self) -> str:
        """The kind's class name."""
    def parameters(self) -> dict[str, Any]:
        """Every parameter with its value (None: derived when added)."""
    def __len__(self) -> int: ...
    def __copy__(self) -> Self:
        """A kind never changes: a copy (or deep copy) is itself; pickle
        stores its class name and parameters."""
    def __deepcopy__(self, _memo: Any) -> Self: ...

@final
class Stats:
    """Counts of an ``advance`` or ``integrate`` call."""

    steps_accepted: int
    """Steps taken (rk45: steps whose error met the tolerance)."""
    steps_rejected: int
    """Steps rk45 threw away and retried smaller (0 for fixed-step integrators)."""
    evaluations: int
    """Derivative evaluations (each sums every force once)."""
    events: int
    """Impacts rk45 stopped its steps at (colliders with continuous detection;
    0 for the fixed-step integrators)."""

@final
class ForceField:
    """A force given by a Python callable, evaluated on whole arrays.

    Args:
        func: ``func(positions, velocities, t) -> forces``; positions (m) and
            velocities (m/s) are fresh (n, dim) arrays, t the time (s); it
            returns forces (N) of shape (n, dim). Called once per derivative
            evaluation (four times per rk4 step). If it raises, the step is
            undone and ``ForceError`` is raised with its exception as cause.
    """

    def __new__(cls, func: Callable[[_Forces, _Forces, float], _ArrayLike]) -> Self: ...
    @property
    def func(self) -> Callable[..., Any]: ...

_Force = Kind | ForceField

@final
class ParticleSystem:
    """Particles with mass, position and velocity, their forces and colliders.

    Args:
        dim: 2 or 3.
        dtype: the float type of the state, ``"float64"`` (default) or
            ``"float32"`` (half the memory and bandwidth for large runs).
            Arrays in and out are of this type; force parameters are
            converted to it.
    """

    def __new__(cls, dim: int = 3, dtype: npt.DTypeLike | None = None) -> Self: ...
    @property
    def dim(self) -> int: ...
    @property
    def dtype(self) -> np.dtype[Any]:
        """The float type of the state, float64 or float32."""
    @property
    def n(self) -> int:
        """Number of particles."""
    def __len__(self) -> int: ...
    @property
    def n_springs(self) -> int:
        """Number of springs (those to removed particles are gone)."""
    @property
    def springs(self) -> npt.NDArray[np.int64]:
        """(m, 2) the springs now as particle index pairs: every spring
        force's, in the order of the forces (those to removed particles are gone)."""
    @property
    def ids(self) -> npt.NDArray[np.uint64]:
        """(n,) each particle's id: given when it is added, kept while others
        are added and removed, never reused; ascending."""
    def remove_particles(self, indices: int | _ArrayLike) -> npt.NDArray[np.int64]:
        """Removes particles; the others keep their order and ids, and springs
        to removed particles are dropped. Returns, for each particle before
        the call, its index after it (-1: removed)."""
    def add_attribute(self, name: str, default: float | Sequence[float] | None = None) -> None:
        """Adds a named per-particle column (new particles get ``default``,
        0 when None): a scalar default makes one value a particle, a
        sequence ``len(default)`` values (``color``: 3). Names match
        ``[a-z][a-z0-9_]{0,63}``; the built-in ``age``, ``lifetime``,
        ``radius``, ``color`` (width 3), ``hits`` and ``emitter`` keep their
        widths. ``"radius"`` (m) keeps particles that far from collider
        surfaces."""
    @property
    def attribute_names(self) -> list[str]:
        """The attributes' names, in the order they were added."""
    def attribute(self, name: str) -> npt.NDArray[np.float64]:
        """The values of attribute ``name``, a new (n,) array ((n, width) for a wider one)."""
    def set_attribute(
        self, name: str, values: float | _ArrayLike, indices: int | _ArrayLike | None = None
    ) -> None:
        """Replaces the values of attribute ``name`` (a scalar, one row of
        ``width`` values, or (n,) / (n, width)); with ``indices``, only
        those particles' ((k,) / (k, width), or one for all of them)."""
    @property
    def attributes(self) -> Attributes:
        """The attributes as a mapping, name -> a new array; assigning an item writes it."""
    @property
    def ages(self) -> npt.NDArray[np.float64]:
        """(n,) each particle's age (s); zeros when nothing ages."""
    @property
    def lifetimes(self) -> npt.NDArray[np.float64]:
        """(n,) each particle's lifetime (s; inf: immortal)."""
    def add_emitter(
        self,
        emitter: Kind,
        *,
        attributes: dict[str, float | Sequence[float]] | None = None,
        on_death_of: int | _ArrayLike | None = None,
        mesh_points: _ArrayLike | None = None,
        mesh_vertices: _ArrayLike | None = None,
        mesh_triangles: _ArrayLike | None = None,
        keyframe_times: _ArrayLike | None = None,
        keyframe_positions: _ArrayLike | None = None,
    ) -> int:
        """Adds an ``Emitter``; returns its index.

        Args:
            emitter: a ``motes.Emitter``.
            attributes: initial values of other attributes of its particles
                (name -> value or values); the attributes are made (zero
                for the other particles) when missing. Built-in names are refused.
            on_death_of: for an emitter with ``per_death > 0``: the index of
                the emitter whose particles' deaths it answers, or the ids
                of particles alive now (a set); default every death.
            mesh_points: (k, dim) points (m) of a ``source="points"`` emitter.
            mesh_vertices, mesh_triangles: (k, 3) vertices (m) and (m, 3)
                vertex indices of a ``source="triangles"`` emitter (3-D).
            keyframe_times, keyframe_positions: (k,) times (s, ascending) and
                (k, dim) offsets (m) of the source, linear between them and
                held outside; launches inherit their slope as the emitter's
                velocity.
        """
    @property
    def n_emitters(self) -> int:
        """Number of emitters."""
    def add_kill_rule(self, rule: Kind) -> int:
        """Adds a ``Kill`` rule; returns its index."""
    @property
    def n_kill_rules(self) -> int:
        """Number of kill rules."""
    seed: int
    """The seed of the emitters' random draws (each keyed by seed, emitter
    index, particle id and draw number: the same bits for any thread count)."""
    max_particles: int
    """Emitters stop at this many particles (a RuntimeWarning says how many
    births were refused); by default from the machine's memory."""
    @property
    def dropped(self) -> int:
        """Births refused at max_particles so far."""
    @property
    def events(self) -> int:
        """Impacts rk45 has stopped its steps at so far (colliders with
        continuous detection)."""
    @property
    def last_event_time(self) -> float | None:
        """The time (s) of the last impact rk45 stopped a step at, or None."""
    def state(self) -> State:
        """A complete checkpoint: positions, velocities, masses, pins, ids,
        attributes, time, rk45's next step size and the emitters' progress."""
    def set_state(self, state: State) -> None:
        """Restores a checkpoint (from ``state()`` or ``State.from_arrays``);
        the forces find their particles again by id. The system keeps the
        defaults of its attributes (``add_attribute``'s, given to particles
        added later) for those the checkpoint holds with the same width."""
    def add_particles(
        self,
        positions: _ArrayLike,
        velocities: _ArrayLike | None = None,
        masses: float | _ArrayLike | None = None,
    ) -> npt.NDArray[np.int64]:
        """Adds particles and returns their indices.

        Args:
            positions: (k, dim) positions (m).
            velocities: (k, dim) velocities (m/s); default zero.
            masses: kg, a scalar or (k,); default 1. Must be positive.
        """
    def pin(self, indices: int | _ArrayLike) -> None:
        """Pins particles: infinite mass, zero velocity; they never move."""
    def unpin(self, indices: int | _ArrayLike) -> None:
        """Gives pinned particles their mass back."""
    positions: npt.NDArray[np.float64]
    """(n, dim) positions (m); a read-only copy (writes raise); assign a
    whole array, or ``set_positions(indices, values)``, to change them."""
    velocities: npt.NDArray[np.float64]
    """(n, dim) velocities (m/s); a read-only copy. Pinned particles keep zero."""
    masses: npt.NDArray[np.float64]
    """(n,) masses (kg); a read-only copy."""
    def set_positions(self, indices: int | _ArrayLike, values: _ArrayLike) -> None:
        """Replaces the positions (m) of the particles at ``indices`` with
        ``values``, (k, dim) or one (dim,) row for all; an index given twice
        takes its last row. Nothing changes when anything is invalid."""
    def set_velocities(self, indices: int | _ArrayLike, values: _ArrayLike) -> None:
        """Replaces the velocities (m/s) of the particles at ``indices``, as
        ``set_positions``; pinned particles keep zero."""
    def set_masses(self, indices: int | _ArrayLike, values: float | _ArrayLike) -> None:
        """Replaces the masses (kg, > 0) of the particles at ``indices``, (k,)
        or one number for all."""
    tolerances: tuple[float, float]
    """rk45's (rtol, atol) for the next steps: the last given to ``step``
    or ``advance``, else (1e-6, 1e-9)."""
    def run(
        self,
        duration: float,
        fps: float = 60.0,
        *,
        callback: Callable[[ParticleSystem, Any], Any] | None = None,
        integrator: str = "rk45",
        dt: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> list[Any]:
        """Advances ``duration`` (s) frame by frame, ``fps`` frames a second,
        calling ``callback(system, frame)`` at each frame (frame 0, the
        state now, first; ``frame`` is a ``motes.runner.Frame``: ``index``,
        ``time``, ``steps``), to record, plot or steer. Returns what the
        callback returned, one item per frame. Each frame is one
        ``advance`` call, the steps a bake takes: rk45 by default, or a
        fixed-step integrator with steps of at most ``dt`` (s)."""
    def frames(
        self,
        duration: float,
        fps: float = 60.0,
        *,
        integrator: str = "rk45",
        dt: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> Iterator[Any]:
        """The frames of ``run`` as an iterator: each ``motes.runner.Frame``
        is yielded with the system at its time; the loop may change the
        system between frames, and leaving it stops the run."""
    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle and ``copy.deepcopy``: the objects given to the system, its
        settings and ``state()``; the copy continues bitwise like the
        original (its counters ``events``, ``dropped`` and
        ``last_event_time`` start from zero). Force callbacks must be
        picklable themselves (module-level functions) for pickle."""
    @property
    def pinned(self) -> npt.NDArray[np.bool_]:
        """(n,) whether each particle is pinned."""
    time: float
    """Simulation time (s)."""
    rk45_step: float | None
    """The step size (s) rk45 tries first on its next step; None until it has
    taken one. Saved with the state, it lets an interrupted run go on
    exactly as if it never stopped."""
    def add_force(self, force: _Force | Callable[[_Forces, _Forces, float], _ArrayLike]) -> int:
        """Adds a force object (or a callable, wrapped as ``ForceField``); returns its index."""
    def set_force(
        self, index: int, force: _Force | Callable[[_Forces, _Forces, float], _ArrayLike]
    ) -> None:
        """Replaces the force at ``index`` (for parameters changed while running)."""
    def remove_force(self, index: int) -> None:
        """Removes the force at ``index``; the forces after it move down one."""
    @property
    def n_forces(self) -> int:
        """Number of force objects."""
    @property
    def colliders(self) -> list[Kind]:
        """The collider objects given to the system (``add_collider``, as
        replaced by ``set_collider``), in the order they act: a new list of
        the same objects (what ``motes.view(ps)`` draws)."""
    def add_collider(self, collider: Kind) -> int:
        """Adds a collider; returns its index."""
    def set_collider(self, index: int, collider: Kind) -> None:
        """Replaces the collider at ``index``."""
    def collider_poses(
        self, time: float | None = None
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Where each collider is at ``time`` (s; default: the system's time),
        as the engine's contacts place it: ``origins`` (k, 3), the point its
        motion places and turns the shape about, as given (m); ``positions``
        (k, 3), where that point is (m); ``rotations`` (k, 4), unit
        quaternions (w, x, y, z) from the shape as given. A point y of the
        shape as given is at ``position + R (y - origin)``."""
    def step(
        self,
        dt: float,
        integrator: str = "symplectic_euler",
        steps: int = 1,
        *,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> None:
        """Advances by ``steps`` steps of ``dt`` (s); the default integrator is
        the fixed-step one of a second-order system, ``symplectic_euler``
        (the module's rule: a step ``dt`` takes the system's fixed-step
        default, a duration rk45).

        Colliders act after every step (for rk45, after every internal
        step; rk45 also stops its steps at the impacts with colliders whose
        detection is continuous, counted in ``events``). The GIL is
        released unless a Python force is present.

        Args:
            dt: time step (s), > 0.
            integrator: one of ``INTEGRATORS``.
            steps: number of steps, >= 0.
            rtol, atol: rk45 tolerances (default 1e-6 and 1e-9).

        Raises:
            InputError: a bad name, dt or tolerance.
            ForceError: a force failed; the step in flight is undone.
            SolverError: a particle became non-finite (named in the message).
        """
    def advance(
        self,
        duration: float,
        integrator: str = "rk45",
        *,
        dt: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> Stats:
        """Advances by ``duration`` (s), landing on the end time exactly.

        rk45 picks its own steps; fixed-step integrators take
        ``ceil(duration / dt)`` equal steps of at most ``dt``.
        """
    def compute_forces(self) -> npt.NDArray[np.float64]:
        """Total force (N) on each particle at the current state, (n, dim)."""
    def kinetic_energy(self) -> float:
        """Σ ½ m |v|² (J)."""
    def potential_energy(self, *, strict: bool = False) -> float:
        """Potential energy (J) of the forces that have one: gravity (−Σ m g·x),
        springs (Σ ½ k_s (|Δx| − r)²), attractors (Σ strength (d² + s²)^((1−p)/2)
        / (1 − p); p = 1: Σ strength ½ ln(d² + s²)), the mouse spring and n-body
        gravity. Forces without one (``forces_without_potential``: drag,
        wind, vortices, turbulence, buoyancy, callbacks) add nothing; with
        ``strict=True`` they raise ``InputError``."""
    @property
    def forces_without_potential(self) -> list[str]:
        """The forces without a potential, ``"Name (force i)"``: their work is
        not in ``energy()``, which is then not conserved (a vortex's field
        circles its axis, so no potential exists)."""
    def energy(self, *, strict: bool = False) -> float:
        """Kinetic plus potential energy (J); ``strict`` as ``potential_energy``."""
    def momentum(self) -> npt.NDArray[np.float64]:
        """Σ m v (kg·m/s), shape (dim,)."""

@final
class State:
    """A complete checkpoint of a ``ParticleSystem``'s evolving state.

    ``ParticleSystem.set_state(state)`` continues bitwise as if the run had
    never stopped. Arrays are read-only copies. It pickles as the arguments
    of ``from_arrays``, bit for bit.
    """

    def __copy__(self) -> Self:
        """A State never changes: a copy (or deep copy) is itself."""
    def __deepcopy__(self, _memo: Any) -> Self: ...
    @staticmethod
    def from_arrays(
        positions: _ArrayLike,
        velocities: _ArrayLike,
        masses: float | _ArrayLike,
        *,
        pinned: _ArrayLike | None = None,
        ids: Sequence[int] | None = None,
        next_id: int | None = None,
        time: float = 0.0,
        rk45_step: float | None = None,
        dtype: str = "float64",
        attributes: dict[str, _ArrayLike] | None = None,
        carry: _ArrayLike | None = None,
    ) -> State:
        """A checkpoint from its arrays (e.g. read back from a bake).

        Args:
            positions, velocities: (n, dim), m and m/s.
            masses: kg, a scalar or (n,).
            pinned: (n,) bool; default none.
            ids: ascending particle ids; default 0..n-1.
            next_id: the id the next particle added gets; default last + 1.
            time: s. rk45_step: s, or None.
            dtype: ``"float64"`` or ``"float32"``, as the system's.
            attributes: name -> (n,) or (n, width) array; replaces the
                attributes (default: none).
            carry: the emitters' progress, ``State.carry`` (two whole
                numbers per emitter); None: every birth due before
                ``time`` counts as made.
        """
    @property
    def n(self) -> int: ...
    def __len__(self) -> int: ...
    @property
    def positions(self) -> npt.NDArray[np.float64]: ...
    @property
    def velocities(self) -> npt.NDArray[np.float64]: ...
    @property
    def masses(self) -> npt.NDArray[np.float64]: ...
    @property
    def pinned(self) -> npt.NDArray[np.bool_]: ...
    @property
    def ids(self) -> npt.NDArray[np.uint64]: ...
    @property
    def next_id(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def rk45_step(self) -> float | None: ...
    @property
    def attributes(self) -> dict[str, npt.NDArray[np.float64]]:
        """Name -> a new (n,) or (n, width) array."""
    @property
    def carry(self) -> npt.NDArray[np.float64] | None:
        """The emitters' progress: two whole numbers per emitter (rate
        births made, bursts made), or None without emitters."""

@final
class Attributes:
    """``ParticleSystem.attributes``: name -> a new array; setting an item writes it."""

    def __getitem__(self, key: str, /) -> npt.NDArray[np.float64]: ...
    def __setitem__(self, key: str, value: float | _ArrayLike, /) -> None: ...
    def __contains__(self, key: object, /) -> bool: ...
    def __len__(self) -> int: ...
    def __iter__(self) -> Any: ...
    def keys(self) -> list[str]: ...
    def items(self) -> list[tuple[str, npt.NDArray[np.float64]]]: ...
    def values(self) -> list[npt.NDArray[np.float64]]: ...
    def get(self, name: str, default: Any = None) -> Any: ...

@final
class UniformFlow:
    """The same velocity everywhere (m/s)."""

    def __new__(cls, velocity: _Vector) -> Self: ...
    @property
    def velocity(self) -> list[float]:
        """The velocity (m/s), a new list."""
    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle and ``copy.deepcopy``: the velocity it was given."""

@final
class RotationFlow:
    """Rigid rotation ``g = ω × (x − c)``.

    Args:
        center: the centre (m).
        angular_velocity: rad/s; a number in 2-D (counter-clockwise
            positive), a 3-vector in 3-D. Default 1 rad/s (about +y in 3-D).
    """

    def __new__(cls, center: _Vector, angular_velocity: float | _Vector | None = None) -> Self: ...
    @property
    def center(self) -> list[float]:
        """The centre (m), a new list."""
    @property
    def angular_velocity(self) -> list[float]:
        """The angular velocity (rad/s): one number in 2-D, three in 3-D, a new list."""
    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle and ``copy.deepcopy``: the centre and angular velocity it was given."""

@final
class FlowSystem:
    """Massless particles carried by a velocity field: ``x' = g(x, t)``.

    Args:
        positions: (n, 2) or (n, 3) starting positions (m).
        field: ``UniformFlow``, ``RotationFlow`` or a callable
            ``field(positions, t) -> velocities`` on whole (n, dim) arrays.
        time: starting time (s).
    """

    def __new__(
        cls,
        positions: _ArrayLike,
        field: UniformFlow | RotationFlow | Callable[[_Forces, float], _ArrayLike],
        *,
        time: float = 0.0,
    ) -> Self: ...
    @property
    def dim(self) -> int: ...
    @property
    def n(self) -> int: ...
    def __len__(self) -> int: ...
    positions: npt.NDArray[np.float64]
    """(n, dim) positions (m); a read-only copy; assign a whole array to change them."""
    time: float
    rk45_step: float | None
    """The step size (s) rk45 tries first on its next step; None until it has taken one."""
    tolerances: tuple[float, float]
    """rk45's (rtol, atol) for the next steps: the last given to ``step``,
    ``advance``, ``run`` or ``frames``, else (1e-6, 1e-9)."""
    @property
    def field(self) -> UniformFlow | RotationFlow | Callable[[_Forces, float], _ArrayLike]:
        """The velocity field it was given."""
    def step(
        self,
        dt: float,
        integrator: str = "rk4",
        steps: int = 1,
        *,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> None:
        """Advances by ``steps`` steps of ``dt`` (s); euler, midpoint, rk4 (the
        default: the fixed-step one of a first-order system) or rk45."""
    def advance(
        self,
        duration: float,
        integrator: str = "rk45",
        *,
        dt: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> Stats: ...
    def run(
        self,
        duration: float,
        fps: float = 60.0,
        *,
        callback: Callable[[FlowSystem, Any], Any] | None = None,
        integrator: str = "rk45",
        dt: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> list[Any]:
        """Advances ``duration`` (s) frame by frame, ``fps`` frames a second,
        calling ``callback(system, frame)`` at each frame (frame 0, the
        state now, first; ``frame`` is a ``motes.runner.Frame``: ``index``,
        ``time``, ``steps``). Returns what the callback returned, one item
        per frame. Each frame is one ``advance`` call, the steps a bake
        takes: rk45 by default, or a fixed-step integrator (euler,
        midpoint, rk4) with steps of at most ``dt`` (s)."""
    def frames(
        self,
        duration: float,
        fps: float = 60.0,
        *,
        integrator: str = "rk45",
        dt: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
    ) -> Iterator[Any]:
        """The frames of ``run`` as an iterator: each ``motes.runner.Frame``
        is yielded with the system at its time; the loop may change the
        system between frames, and leaving it stops the run."""
    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle and ``copy.deepcopy``: the field it was given, the
        positions, time, rk45's next step and tolerances; the copy
        continues bitwise like the original. A callable field must be
        picklable itself (a module-level function) for pickle;
        ``copy.deepcopy`` shares it."""

def integrate(
    system: Any,
    dt: float,
    steps: int = 1,
    integrator: str = "rk4",
    *,
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> Stats:
    """Advances any object that follows Witkin's solver interface.

    The object provides ``dim() -> int``, ``get_state() -> array (dim,)``,
    ``set_state(y)``, ``derivative() -> array (dim,)`` (at the current state
    and time) and a read-write ``time`` attribute. First-order integrators
    only (euler, midpoint, rk4, rk45); the default, rk4, is the fixed-step
    one of a first-order system. If ``derivative`` raises, the step is
    undone and its exception propagates. ``motes.solve_ivp`` takes scipy's
    calling convention instead.
    """

def set_num_threads(threads: int) -> None:
    """Sets how many threads motes uses (>= 1).

    Results are bitwise the same for any count; large systems (thousands of
    particles and up) run faster on more. Systems below the parallel
    threshold always run on the calling thread.
    """

def get_num_threads() -> int:
    """How many threads motes uses.

    ``set_num_threads`` if it was called, else the ``MOTES_NUM_THREADS``
    environment variable, else every core.
    """

def simd_level() -> str:
    """The SIMD level motes' kernels run at: ``"baseline"``, ``"avx2"`` or ``"avx512"``.

    ``set_simd_level`` if it was called, else the ``MOTES_SIMD`` environment
    variable (read once), else the widest level this CPU has. Results are
    bitwise the same at every level.
    """

def simd_levels() -> list[str]:
    """The SIMD levels this CPU can run, narrowest first."""

def set_simd_level(level: str) -> None:
    """Makes motes' kernels run at ``level`` (one of ``simd_levels()``, or ``"auto"``).

    An unknown name or a level this CPU lacks raises ``motes.InputError``.
    Results are bitwise the same at every level; only the speed changes.
    """

def simd_level_from_env() -> str:
    """The level ``MOTES_SIMD`` asks for (``motes.InputError`` if it names none this CPU has)."""

def memory_bandwidth(n: int = 20_000_000, repeats: int = 5) -> float:
    """Measured memory bandwidth (bytes/s).

    The STREAM triad ``a = b + 3 c`` over three arrays of ``n`` float64 on
    motes' threads, best of ``repeats``, counting 24 bytes per element.
    """

def _parse_toml(
    text: str,
) -> tuple[
    dict[str, Any],
    dict[tuple[str | int, ...], tuple[int, int]],
    dict[tuple[str | int, ...], tuple[int, int]],
]:
    """Parses a TOML document (private; used by ``motes.scene``).

    Returns the document and, for the path of every value and of every key,
    its 1-based ``(line, column)``. A syntax error raises
    ``ValueError(message, line, column)``.
    """
