"""What the viewer shows: a bake's frames (:class:`BakeSession`), or a
system running live on a thread of its own (:class:`LiveSession`) that the
page can pause, step, reset, change and pull on with the mouse spring.

The live simulation publishes each frame into a one-slot buffer; each
client's sender takes the newest frame when it is ready to send, so a slow
browser drops frames instead of slowing the simulation.
"""

from __future__ import annotations

import asyncio
import logging
import math
import queue
import re
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from pydantic import ValidationError

from motes._errors import BakeError, InputError, MotesError
from motes._kinds import MouseSpring
from motes._motes import FlowSystem, ParticleSystem
from motes.bakes.format import frame_dir
from motes.bakes.reader import Bake
from motes.ramps import Ramps
from motes.runner import Runner
from motes.scene import Scene
from motes.scene import compile as _compile
from motes.viewer.parameters import Param, scene_params, simulation_params
from motes.viewer.protocol import (
    DEFAULT_INCLUDE,
    MAX_WIDTH,
    CommandError,
    FrameError,
    Include,
    frame_bytes,
    topology_bytes,
)
from motes.viewer.verified import VerifiedArrays

__all__ = ["BakeSession", "LiveSession", "live_session_for_scene"]

log = logging.getLogger("motes.viewer")


# ---------------------------------------------------------------------------
# what is shown


def _colliders_of(scene: Scene | None) -> list[dict[str, Any]]:
    if scene is None:
        return []
    # what the page draws of each: its type and geometry (metres), none of
    # its response
    out = []
    for c in scene.model.colliders:
        given = c.model_dump()
        out.append({"type": c.type} | {k: given[k] for k in _GEOMETRY if given.get(k) is not None})
    return out


def _colliders_of_bake(bake: Bake) -> list[dict[str, Any]]:
    """What the page draws of the colliders a bake stores without a scene
    (a system built in Python, ``motes.bake(ps, ...)``): each one's type
    and geometry, and, for one that moves over the bake, its stored pose
    at every frame as the page's ``keys`` (its origin at ``center``,
    turned by ``rotation``), between which the page interpolates."""
    try:
        geometry = bake.colliders
        if not geometry:
            return []
        poses = [bake.collider_poses(i) for i in range(len(bake))]
    except MotesError as e:
        log.warning("%s: its colliders are not drawn: %s", bake.path, e)
        return []
    times = bake.times
    out = []
    for g in geometry:
        c: dict[str, Any] = {"type": g.type} | dict(g.shape)
        if g.name is not None:
            c["name"] = g.name
        if g.vertices is not None and g.triangles is not None:
            c["vertices"] = g.vertices.tolist()
            c["triangles"] = g.triangles.tolist()
        rows = [p.rows()[g.index] for p in poses if len(p) > g.index]
        if len(rows) == len(poses) and any(not np.array_equal(r, rows[0]) for r in rows):
            c["keys"] = [
                {"t": float(t), "center": r[:3].tolist(), "rotation": r[3:].tolist()}
                for t, r in zip(times, rows, strict=True)
            ]
        elif rows and not np.array_equal(rows[0], [*g.origin, 1.0, 0.0, 0.0, 0.0]):
            # at rest, but not where it is given: one key places it
            c["keys"] = [
                {"t": 0.0, "center": rows[0][:3].tolist(), "rotation": rows[0][3:].tolist()}
            ]
        out.append(c)
    return out


# the keys of the colliders' geometry the page reads (web/src/shapes.ts)
_GEOMETRY = (
    "name",
    "point",
    "normal",
    "center",
    "radius",
    "inside",
    "half_extents",
    "rotation",
    "a",
    "b",
    "vertices",
    "triangles",
    "velocity",
    "angular_velocity",
    "keys",
)


def colliders_of_kinds(kinds: Any) -> list[dict[str, Any]]:
    """What the page draws of collider objects (``motes.Plane(...)`` and the
    rest, as given to ``add_collider``): each one's scene type and geometry,
    the same keys as :func:`_colliders_of` gives for a scene; objects of
    other kinds are left out. A live session of a system built in code
    takes them from the system's ``colliders`` where it has that list (the
    binding does not keep the objects given to ``add_collider`` yet, so
    such a system is drawn without its colliders)."""
    from motes import _kinds

    types = {spec["name"]: t for t, spec in _kinds.by_scene_type("collider").items()}
    out = []
    for k in kinds or ():
        kind = types.get(getattr(k, "kind", None))
        parameters = getattr(k, "parameters", None)
        if kind is None or not callable(parameters):
            continue
        given = parameters()
        geometry = {
            key: np.asarray(given[key]).tolist()
            if isinstance(given[key], np.ndarray)
            else given[key]
            for key in _GEOMETRY
            if given.get(key) is not None
        }
        out.append({"type": kind} | geometry)
    return out


def _pinned_of_scene(scene: Scene | None) -> list[int]:
    """The ids of the particles ``scene`` pins (those of its first frame:
    ids are the indices there)."""
    if scene is None:
        return []
    layout = {s.name: s for s in scene.layout()}
    out: set[int] = set()
    for p in scene.model.pins:
        s = layout.get(p.set)
        if s is not None and s.count:
            out.update(int(i) % s.count + s.start for i in p.indices)
    return sorted(out)


MOUSE_OMEGA = 2 * math.pi * 1.5
"""rad/s: the mouse spring's angular frequency on a particle no other force holds."""
MOUSE_STRENGTH: Param = {
    "key": "mouse.strength",
    "label": "mouse spring: strength",
    "unit": "×",
    "kind": "number",
    "value": 1.0,
    "min": 0.05,
    "max": 20.0,
}
"""The panel's factor on the mouse spring's stiffness (see :func:`mouse_spring_constants`)."""


def local_stiffness(system: ParticleSystem, k: int) -> float:
    """The stiffness (N/m) with which the forces hold particle ``k`` where it
    is: the largest of ``−∂f_k/∂x_k`` along each axis, by central differences
    of ``compute_forces`` (so springs, attractors and forces written in
    Python count alike); 0 where no force pulls it back. The system's
    positions are put back bit for bit."""
    x = system.positions
    extent = float(np.ptp(x, axis=0).max()) if len(x) > 1 else 1.0
    h = (1e-6 if system.dtype == np.float64 else 1e-3) * max(extent, 1e-3)
    best = 0.0
    try:
        for a in range(system.dim):
            df = []
            for sign in (1.0, -1.0):
                moved = x.copy()
                moved[k, a] += sign * h
                system.positions = moved
                df.append(float(system.compute_forces()[k, a]))
            best = max(best, -(df[0] - df[1]) / (2 * h))
    finally:
        system.positions = x
    return best if math.isfinite(best) else 0.0


def mouse_spring_constants(
    mass: float, stiffness: float, strength: float, dt: float
) -> tuple[float, float]:
    """The mouse spring's stiffness k_s (N/m) and damping k_d (N·s/m) on a
    particle of ``mass`` (kg) that the other forces hold with ``stiffness``
    K (N/m, :func:`local_stiffness`): ``k_s = strength · (m ω² + 2 K)``
    (ω = 2π · 1.5 Hz), so that at strength 1 the particle goes at least
    two thirds of the way to the cursor point when its neighbours stay put
    (k_s / (k_s + K) ≥ 2/3), and a free particle follows within a fraction
    of a second; ``k_d = √(m k_s)`` (damping ratio 1/2: ``m ω`` on a free
    particle). Both are kept
    below what an explicit step of ``dt`` s takes: ``(k_s + K) dt² ≤ m``
    and ``k_d dt ≤ m``."""
    ks = strength * (mass * MOUSE_OMEGA**2 + 2.0 * stiffness)
    ks = min(ks, max(mass / dt**2 - stiffness, strength * mass * MOUSE_OMEGA**2))
    kd = min(math.sqrt(mass * ks), mass / dt)
    return ks, kd


def _attribute_of(name: str) -> str | None:
    """The attribute an ``attribute.NAME.npy`` frame file holds, or None."""
    m = re.fullmatch(r"attribute\.([a-z][a-z0-9_]{0,63})\.npy", name)
    return m.group(1) if m else None


def _width(shape: Any, n: int) -> int | None:
    """The width k of an attribute of ``shape`` [n] or [n, k] (None if neither)."""
    if not isinstance(shape, list) or not shape or shape[0] != n or len(shape) > 2:
        return None
    k = 1 if len(shape) == 1 else shape[1]
    return k if isinstance(k, int) and 1 <= k <= MAX_WIDTH else None


class BakeSession:
    """Serves the frames of one bake: format versions 1 and 2 (a fixed set
    of particles, ids 0..n-1) and 3 (frames of changing n, each with its
    particles' ids and attributes; springs named by id)."""

    mode = "bake"

    def __init__(self, bake: Bake) -> None:
        self.bake = bake
        self.version = int(bake.manifest["format_version"])
        try:
            scene = bake.scene
        except MotesError:
            scene = None
        self.records = [bake[i].record for i in range(len(bake))]
        # v1, v2: index pairs, which are the ids there; v3: ids
        springs = bake.spring_ids if self.version >= 3 else bake.springs
        attributes: dict[str, int] = {}
        for r in self.records:
            for info in r["files"].values():
                name, width = _attribute_of(info["file"]), _width(info["shape"], self._n(r))
                if name is not None and width is not None:
                    attributes.setdefault(name, width)
        self.info = {
            "mode": "bake",
            "title": (scene.model.title if scene else None) or bake.path.name,
            "dim": bake.dim,
            "n": bake.n,
            "fps": bake.manifest["fps"],
            "frames": len(bake),
            "times": bake.times.tolist(),
            "particles": [self._n(r) for r in self.records],
            "sets": bake.sets,
            "springs": int(len(springs)),
            "velocities": bake.manifest["system"] == "particles",
            "attributes": [{"name": k, "width": w} for k, w in attributes.items()],
            "colliders": _colliders_of(scene) if scene is not None else _colliders_of_bake(bake),
            "pinned": _pinned_of_scene(scene),
            "ramps": bake.ramps.to_json(),
        }
        self.topology = self._topology(springs)
        self.arrays = VerifiedArrays()

    def _n(self, record: dict[str, Any]) -> int:
        """The particles of a frame: its own count in version 3, else the bake's."""
        return int(record["particles"]) if self.version >= 3 else self.bake.n

    def _topology(self, springs: np.ndarray) -> bytes:
        """The topology message of the springs (v1, v2: indices, which are
        the ids there; v3: ids)."""
        where = f"{self.bake.path}: static/springs.npy"
        if (
            self.version < 3
            and len(springs)
            and (springs.min() < 0 or springs.max() >= self.bake.n)
        ):
            # indices into the fixed set of particles, whose ids are 0..n-1
            raise BakeError(f"{where}: a spring names a particle out of [0, {self.bake.n})")
        try:
            return topology_bytes(springs)
        except FrameError as e:
            raise BakeError(f"{where}: {e}") from None

    def frame(self, i: int, include: Include | None = None) -> bytes | None:
        """Frame ``i`` as a frame message carrying what ``include`` asks for
        (default ``DEFAULT_INCLUDE``; attributes the frame lacks are left
        out); None when the bake has no frame ``i``. Each file is checked
        against its sha256 before it is first served (``BakeError`` naming
        it when it does not match, is missing, truncated, not a regular
        file, or of a shape other than the frame's particles give)."""
        if not 0 <= i < len(self.bake):
            return None
        if include is None:
            include = DEFAULT_INCLUDE
        f = self.bake[i]
        folder = frame_dir(f.index)
        what = f"{self.bake.path}: frame {f.index} ({folder})"
        try:
            n = self._n(f.record)
            files = {info["file"]: info for info in f.record["files"].values()}
        except (KeyError, TypeError, ValueError):
            raise BakeError(f"{what}: frame.json does not name its files") from None
        dim, root = self.bake.dim, self.bake.path

        def read(name: str, shape: tuple[int, ...], kind: str = "f") -> np.ndarray | None:
            info = files.get(name)
            if info is None:
                return None
            return self.arrays.read(root, f"{folder}/{name}", info, what, shape, kind)

        x = read("positions.npy", (n, dim))
        if x is None:
            raise BakeError(f"{what}: frame.json does not name its positions")
        v = read("velocities.npy", (n, dim)) if include.velocities or include.speed else None
        ids = None
        if self.version >= 3:
            ids = read("ids.npy", (n,), "u")
            if ids is None:
                raise BakeError(f"{what}: frame.json does not name its ids (ids.npy)")
        attributes = {}
        for name in include.attributes:
            info = files.get(f"attribute.{name}.npy")
            if info is None:
                continue
            width = _width(info["shape"], n)
            if width is None:
                raise BakeError(
                    f"{what}: attribute.{name}.npy: shape {info['shape']}, not [{n}] or "
                    f"[{n}, k] with k <= {MAX_WIDTH}"
                )
            shape = (n,) if len(info["shape"]) == 1 else (n, width)
            a = read(f"attribute.{name}.npy", shape)
            assert a is not None
            attributes[name] = a
        speeds = _speeds(v) if include.speed and v is not None else None
        try:
            return frame_bytes(
                f.index,
                f.time,
                x,
                v if include.velocities else None,
                ids=ids,
                speeds=speeds,
                attributes=attributes,
            )
        except FrameError as e:
            raise BakeError(f"{what}: {e}") from None


def _speeds(v: np.ndarray) -> np.ndarray:
    """|v| of each row of ``v`` (m/s), float32."""
    w = np.asarray(v, dtype=np.float64)
    out: np.ndarray = np.sqrt(np.einsum("ij,ij->i", w, w)).astype(np.float32)
    return out


def _rows_within(rows: np.ndarray, table: np.ndarray) -> bool:
    """Whether every row of ``rows`` ((k, 2) uint64) is a row of ``table``."""
    if not len(rows):
        return True
    if not len(table):
        return False
    key = np.ascontiguousarray(table).view([("a", np.uint64), ("b", np.uint64)]).ravel()
    want = np.ascontiguousarray(rows).view([("a", np.uint64), ("b", np.uint64)]).ravel()
    return bool(np.isin(want, key).all())


def _attribute_names(system: ParticleSystem | FlowSystem) -> list[str]:
    """The names of ``system``'s attributes (a flow system has none)."""
    names = getattr(system, "attribute_names", None)
    if names is None:
        return []
    return list(names() if callable(names) else names)


def _attribute_arrays(
    system: ParticleSystem | FlowSystem, names: list[str]
) -> dict[str, np.ndarray]:
    """The values of the attributes ``names`` of ``system``, each (n,) or
    (n, k): from ``system.attributes`` (name -> array) where the system has
    that mapping, else one ``system.attribute(name)`` each."""
    if not names:
        return {}
    mapping = getattr(system, "attributes", None)
    if mapping is not None and not callable(mapping):
        return {k: np.asarray(mapping[k]) for k in names}
    return {k: np.asarray(system.attribute(k)) for k in names if isinstance(system, ParticleSystem)}


class LiveSession:
    """Runs a system on a thread of its own and publishes its frames.

    The system advances ``1/fps`` s of simulated time per frame through a
    :class:`~motes.runner.Runner` (``integrator``, ``dt`` in s, rk45's
    ``rtol``/``atol``), no faster than real time; ``on_frame(system)``, if
    given, is called on that thread after each frame (to add and remove
    particles, say). ``ramps`` (colour and size over normalised age) go to
    the page, which draws with them. ``springs`` ((m, 2) index pairs now)
    are the lines drawn; without them, the system's own springs. With
    ``follow_springs`` (the default without ``springs``), springs that
    ``on_frame`` adds are drawn too: the pages are told to fetch the
    topology again. With a ``scene``, the panel also changes the scene's
    forces, spring groups and colliders: each change replaces that one
    engine object (``set_force``, ``set_collider``) and the state goes on.

    The particles may change from frame to frame: each frame carries their
    ids, and what the pages ask for (the union of every page's ``include``).
    The mouse spring holds a particle by id and lets go when it dies; its
    stiffness follows the particle's mass and how stiffly the other forces
    hold it (:func:`mouse_spring_constants`), times the panel's strength.

    The simulation waits at its start (t as given) until the first page
    connects, so that nothing happened before anyone watches; then it runs
    (or stays paused when a page paused it).
    """

    mode = "live"

    def __init__(
        self,
        system: ParticleSystem | FlowSystem,
        *,
        scene: Scene | None = None,
        title: str = "live",
        fps: float = 60.0,
        integrator: str = "symplectic_euler",
        dt: float = 1e-3,
        rtol: float = 1e-6,
        atol: float = 1e-9,
        sets: list[dict[str, Any]] | None = None,
        springs: np.ndarray | None = None,
        on_frame: Callable[[ParticleSystem | FlowSystem], object] | None = None,
        ramps: Ramps | None = None,
        follow_springs: bool | None = None,
    ) -> None:
        self.runner = Runner(
            system,
            fps=fps,
            integrator=integrator,
            dt=dt,
            rtol=rtol,
            atol=atol,
            start=system.time,
        )
        self.scene = scene
        self.fps = fps
        self.on_frame = on_frame
        self.dim = system.dim
        self.particles = isinstance(system, ParticleSystem)
        self.initial = self._state()
        """(positions, velocities or None, time) when the session began."""
        self._initial_state = system.state() if isinstance(system, ParticleSystem) else None
        """The whole checkpoint a reset of a system built in code returns to (ids, attributes)."""
        self.initial_ids = self._ids()
        self.lock = threading.Lock()
        self.commands: queue.Queue[dict[str, Any]] = queue.Queue()
        self.running = True
        self.latest = b""
        self._shown = self.initial[0]
        self._shown_ids = self.initial_ids
        self.version = 0
        self.listeners: list[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = []
        self.mouse: int | None = None  # index of the mouse spring among the forces
        self.grabbed: int | None = None
        """The id of the particle the mouse spring holds."""
        self.stopping = threading.Event()
        self.clients = 0
        self.includes: dict[int, Include] = {}
        """What each page asked its frames to carry (by client)."""
        self.include = DEFAULT_INCLUDE
        """The union of ``includes`` (``DEFAULT_INCLUDE`` while there are
        none): what every frame carries."""
        # the last JSON messages for the pages, numbered: each sender sends
        # those numbered above the last it sent
        self.messages: list[tuple[int, dict[str, Any]]] = []
        self.message_count = 0
        self._mouse_point: list[float] = []
        self.ever_connected = threading.Event()
        self.params: dict[str, Param] = simulation_params(integrator, dt, particles=self.particles)
        self._held: tuple[int, float, float] | None = None
        """(id, mass kg, local stiffness N/m) of the particle the mouse spring holds."""
        if scene is not None:
            self.params.update(scene_params(scene))
        if self.particles:
            # the viewer's own: not a key of the scene
            self.params[MOUSE_STRENGTH["key"]] = dict(MOUSE_STRENGTH)  # type: ignore[assignment]
        # without springs given, the page draws the system's own; following
        # them (the default then), also those that user code (on_frame)
        # adds while it runs
        if follow_springs is None:
            follow_springs = springs is None
        self.follow_springs = follow_springs and isinstance(system, ParticleSystem)
        if springs is None:
            springs = self._system_springs()
        n = system.n
        last = int(self.initial_ids[-1]) + 1 if n else 0
        self.attributes = self._attribute_list()
        self.info = {
            "mode": "live",
            "title": title,
            "dim": self.dim,
            "n": n,
            "fps": fps,
            # a set is a range of the ids of the particles when the session began
            "sets": sets
            or [{"name": "particles", "start": 0, "count": last, "particle_radius": None}],
            "springs": int(len(springs)),
            "velocities": self.particles,
            "attributes": self.attributes,
            "colliders": _colliders_of(scene)
            if scene is not None
            else colliders_of_kinds(getattr(system, "colliders", None)),
            "parameters": list(self.params.values()),
            "running": True,
            # a flow system's particles have no mass: nothing to pull
            "grab": self.particles,
            "pinned": self._pinned_ids(),
            "ramps": (ramps or Ramps()).to_json(),
        }
        # springs arrive as indices of the particles now; the page gets their ids
        springs = np.asarray(springs, dtype=np.int64).reshape(-1, 2)
        if len(springs) and (springs.min() < 0 or springs.max() >= n):
            raise InputError(f"springs: a spring names a particle out of [0, {n})")
        self.spring_ids = self.initial_ids[springs]
        """(m, 2) uint64 the ids of the ends of the springs the page draws."""
        self.topology = topology_bytes(self.spring_ids)
        self._publish()
        self.thread = threading.Thread(target=self._loop, name="motes-live", daemon=True)

    @property
    def system(self) -> ParticleSystem | FlowSystem:
        """The system shown (a reset of a scene replaces it)."""
        return self.runner.system

    def positions(self) -> np.ndarray:
        """The positions (m) of the frame published last: safe to read from
        any thread, while the simulation thread steps the system (which holds
        it: reading ``system`` then fails)."""
        with self.lock:
            return self._shown.copy()

    def shown_ids(self) -> np.ndarray:
        """The ids of the particles of the frame published last (any thread)."""
        with self.lock:
            return self._shown_ids.copy()

    @property
    def frame_index(self) -> int:
        """Frames since the start (or the last reset)."""
        return self.runner.frame

    # -- parameters ---------------------------------------------------------

    def _springs_now(self, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The index pairs now of the springs ``pairs`` (indices of the
        particles when the session began) whose ends are both alive, and
        positions from which their rest lengths are measured (those of the
        start, each at its particle's index now)."""
        ids = self._ids()
        x0 = self.initial[0]
        if np.array_equal(ids, self.initial_ids):
            return pairs, x0
        wanted = self.initial_ids[pairs]
        at = np.minimum(np.searchsorted(ids, wanted), max(len(ids) - 1, 0))
        alive = (ids[at] == wanted).all(axis=1) if len(ids) else np.zeros(len(pairs), bool)
        x = np.zeros((len(ids), self.dim))
        x[at[alive]] = x0[pairs[alive]]
        return at[alive], x

    def _pinned_ids(self) -> list[int]:
        """The ids of the pinned particles now."""
        s = self.system
        if not isinstance(s, ParticleSystem):
            return []
        return [int(i) for i in s.ids[s.pinned]]

    def _apply_set(self, key: str, value: Any) -> None:
        head, _, field = key.partition(".")
        if head == "mouse":
            self.params[key]["value"] = value
            if self.grabbed is not None:
                self._grab(self.grabbed, self._mouse_point)
            return
        if head == "simulation":
            setattr(self.runner, field, value)
            self.params[key]["value"] = value
            return
        scene, system = self.scene, self.system
        assert scene is not None and isinstance(system, ParticleSystem)
        kind, index, field = key.split(".")
        i = int(index)
        parts = list(getattr(scene.model, kind))
        old = parts[i]
        try:
            new = type(old).model_validate({**old.model_dump(), field: value})
        except ValidationError as e:
            raise CommandError(f"{self.params[key]['label']}: {e.errors()[0]['msg']}") from None
        where = _compile.engine_indices(scene).get((kind, i))
        if where is not None:
            if kind == "forces":
                system.set_force(where, _compile.force(new, self.dim, scene.simulation.seed))
            elif kind == "springs":
                pairs, x = self._springs_now(scene.spring_groups()[i][0])
                system.set_force(where, _compile.springs(pairs, new, x))
            else:
                system.set_collider(where, _compile.collider(new))
        parts[i] = new
        self.scene = scene.with_model(scene.model.model_copy(update={kind: parts}))
        self.params[key]["value"] = value

    # -- the simulation -------------------------------------------------------

    def _state(self) -> tuple[np.ndarray, np.ndarray | None, float]:
        s = self.system
        return s.positions, (s.velocities if isinstance(s, ParticleSystem) else None), s.time

    def _system_springs(self) -> np.ndarray:
        """The system's springs now, (m, 2) index pairs (none for a flow system)."""
        s = self.system
        if not isinstance(s, ParticleSystem):
            return np.zeros((0, 2), dtype=np.int64)
        return np.asarray(s.springs, dtype=np.int64).reshape(-1, 2)

    def _follow_springs(self) -> None:
        """When the system's springs are no longer those the page draws
        (user code added or replaced some), sends the pages a new topology:
        they fetch ``/api/topology`` again. Springs that lost an end need no
        new one (the page drops them), so only a spring the page lacks
        counts."""
        if not self.follow_springs:
            return
        ids = self._ids()[self._system_springs()]
        if len(ids) <= len(self.spring_ids) and _rows_within(ids, self.spring_ids):
            return
        topology = topology_bytes(ids)
        with self.lock:
            self.spring_ids, self.topology = ids, topology
        self.info["springs"] = int(len(ids))
        self.notify({"type": "topology", "springs": int(len(ids))})

    def _ids(self) -> np.ndarray:
        s = self.system
        return s.ids if isinstance(s, ParticleSystem) else np.arange(s.n, dtype=np.uint64)

    def _attribute_list(self) -> list[dict[str, Any]]:
        """Each attribute of the system now: name and width."""
        names = _attribute_names(self.system)
        arrays = _attribute_arrays(self.system, names)
        return [
            {"name": k, "width": 1 if a.ndim == 1 else int(a.shape[1])} for k, a in arrays.items()
        ]

    def _publish(self) -> None:
        """Publishes the system's state now as the newest frame, with what
        the pages asked for; ``FrameError`` when it cannot be a frame."""
        s = self.system
        x, t = s.positions, s.time
        ids = self._ids()
        include = self.include
        v = None
        if isinstance(s, ParticleSystem) and (include.velocities or include.speed):
            v = s.velocities
        names = _attribute_names(s)
        if [a["name"] for a in self.attributes] != names:
            self.attributes = self._attribute_list()
            self.notify({"type": "attributes", "attributes": self.attributes})
        wanted = [k for k in include.attributes if k in names]
        data = frame_bytes(
            self.frame_index,
            t,
            x,
            v if include.velocities else None,
            ids=ids,
            speeds=_speeds(v) if include.speed and v is not None else None,
            attributes=_attribute_arrays(s, wanted),
        )
        with self.lock:
            self.latest = data
            self._shown = x
            self._shown_ids = ids
            self.version += 1
            listeners = list(self.listeners)
        for loop, event in listeners:
            loop.call_soon_threadsafe(event.set)

    def _index_of(self, particle: int) -> int | None:
        """The index now of the particle of id ``particle``; None if it is not alive."""
        ids = self._ids()
        k = int(np.searchsorted(ids, np.uint64(particle)))
        return k if k < len(ids) and int(ids[k]) == particle else None

    def _grab(self, particle: int, point: list[float]) -> None:
        system = self.system
        if not isinstance(system, ParticleSystem):
            raise CommandError("a flow system's particles have no mass to pull")
        k = self._index_of(particle)
        if k is None:
            raise CommandError(f"particle {particle} is not alive")
        if system.pinned[k]:
            raise CommandError(f"particle {particle} is pinned")
        if self._held is None or self._held[0] != particle:
            self._held = (particle, float(system.masses[k]), local_stiffness(system, k))
        _, m, stiffness = self._held
        strength = float(self.params[MOUSE_STRENGTH["key"]]["value"])
        ks, kd = mouse_spring_constants(m, stiffness, strength, float(self.runner.dt))
        spring = MouseSpring(k, point, stiffness=ks, damping=kd)
        if self.mouse is None:
            self.mouse = system.add_force(spring)
        else:
            system.set_force(self.mouse, spring)
        self.grabbed, self._mouse_point = particle, point

    def _release(self) -> None:
        system = self.system
        if self.mouse is not None and isinstance(system, ParticleSystem):
            system.remove_force(self.mouse)
        self.mouse = self.grabbed = self._held = None

    def _let_go_of_the_dead(self) -> None:
        """Releases the mouse spring if the particle it holds died."""
        held = self.grabbed
        if held is not None and self._index_of(held) is None:
            self._release()
            self.notify(
                {"type": "released", "id": held, "message": f"particle {held} died: let go"}
            )

    def _next_frame(self) -> None:
        self.runner.next_frame()
        if self.on_frame is not None:
            self.on_frame(self.system)
            self._follow_springs()
        self._let_go_of_the_dead()
        self._publish()

    def _set_include(self, client: int, include: Include | None) -> None:
        if include is None:
            self.includes.pop(client, None)
        else:
            self.includes[client] = include
        union = DEFAULT_INCLUDE if not self.includes else Include()
        for one in self.includes.values():
            union = union.union(one)
        if union != self.include:
            self.include = union
            self._publish()

    def handle(self, c: dict[str, Any]) -> None:
        """Applies one command (checked by ``parse_command``; ``include``
        and ``leave`` carry the ``client`` the server gave the page); the
        simulation thread calls it between frames. Raises ``CommandError``
        (or a ``MotesError``) with a message for the page."""
        kind = c["type"]
        if kind in ("play", "pause"):
            self.running = kind == "play"
            self.notify({"type": "state", "running": self.running})
        elif kind == "step":
            self.running = False
            self._next_frame()
            self.notify({"type": "state", "running": False})
        elif kind == "reset":
            self._release()
            system = self.system
            if self.scene is not None:
                self.runner.system = self.scene.build()
            elif self._initial_state is not None and isinstance(system, ParticleSystem):
                system.set_state(self._initial_state)
            else:
                x, _, t = self.initial
                system.positions, system.time = x, t
            self.runner.restart()
            self._follow_springs()
            self._publish()
        elif kind == "grab":
            self._grab(c["id"], c["point"])
        elif kind == "drag":
            if self.grabbed is None:
                raise CommandError("drag without a grabbed particle")
            self._grab(self.grabbed, c["point"])
        elif kind == "release":
            self._release()
        elif kind == "set":
            self._apply_set(c["key"], c["value"])
            # every page shows the value taken (and keeps it as the last good one)
            self.notify({"type": "param", "key": c["key"], "value": c["value"]})
        elif kind == "include":
            self._set_include(c.get("client", 0), c["include"])
        elif kind == "leave":
            self._set_include(c["client"], None)

    def _loop(self) -> None:
        start = time.perf_counter()
        frames = 0
        while not self.stopping.is_set():
            idle = not self.running or not self.ever_connected.is_set()
            try:
                c = self.commands.get(timeout=0.05 if idle else 0)
            except queue.Empty:
                c = None
            if c is not None:
                try:
                    self.handle(c)
                except (CommandError, MotesError, ValueError) as e:
                    error: dict[str, Any] = {"type": "error", "message": str(e)}
                    if c["type"] == "set":
                        error["key"] = c["key"]  # the page shows its last good value again
                    self.notify(error)
                continue  # take every waiting command before the next frame
            if not self.running or not self.ever_connected.is_set():
                # paused, or no page has connected yet: the simulation
                # waits at its start for someone to watch it
                start, frames = time.perf_counter(), 0
                continue
            try:
                self._next_frame()
            except MotesError as e:
                self._stop_with(f"the simulation stopped: {e}")
                continue
            except Exception as e:  # from on_frame, the user's code
                log.warning("motes view: on_frame failed: %r", e)
                self._stop_with(f"on_frame failed: {type(e).__name__}: {e}")
                continue
            frames += 1
            # keep to real time when the simulation is faster than that
            ahead = start + frames / self.fps - time.perf_counter()
            if ahead > 0:
                self.stopping.wait(ahead)

    def _stop_with(self, message: str) -> None:
        self.running = False
        self.notify({"type": "error", "message": message})
        self.notify({"type": "state", "running": False})

    def notify(self, message: dict[str, Any]) -> None:
        """Sends a JSON message to every page (from any thread)."""
        with self.lock:
            listeners = list(self.listeners)
            self.message_count += 1
            self.messages.append((self.message_count, message))
            del self.messages[:-20]
        for loop, event in listeners:
            loop.call_soon_threadsafe(event.set)

    def command(self, c: dict[str, Any]) -> None:
        """Queues a checked command for the simulation thread (from any thread)."""
        self.commands.put(c)

    def wait_idle(self, timeout: float = 5.0) -> None:
        """Waits until every command sent so far was handled (for tests)."""
        deadline = time.monotonic() + timeout
        while not self.commands.empty() and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(2.5 / self.fps)


def live_session_for_scene(scene: Scene) -> LiveSession:
    """A live session of ``scene``, built afresh, at most 60 frames per second."""
    sim = scene.simulation
    return LiveSession(
        scene.build(),
        scene=scene,
        title=scene.model.title or scene.source,
        fps=min(sim.fps, 60.0),
        integrator=sim.integrator,
        dt=sim.dt,
        rtol=sim.rtol,
        atol=sim.atol,
        sets=[vars(s) for s in scene.layout()],
        springs=scene.springs() if sim.system == "particles" else None,
        follow_springs=True,
        ramps=scene.ramps,
    )
