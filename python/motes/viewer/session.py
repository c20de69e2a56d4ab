"""What the viewer shows: a bake's frames (:class:`BakeSession`), or a
system running live on a thread of its own (:class:`LiveSession`) that the
page can pause, step, reset, change and pull on with the mouse spring.

The live simulation publishes each frame into a one-slot buffer; each
client's sender takes the newest frame when it is ready to send, so a slow
browser drops frames instead of slowing the simulation.
"""

from __future__ import annotations

import asyncio
import math
import queue
import threading
import time
from typing import Any

import numpy as np
from pydantic import ValidationError

from motes._errors import BakeError, MotesError
from motes._kinds import MouseSpring
from motes._motes import FlowSystem, ParticleSystem
from motes.bakes.format import frame_dir
from motes.bakes.reader import Bake
from motes.runner import Runner
from motes.scene import Scene
from motes.scene import compile as _compile
from motes.viewer.parameters import Param, scene_params, simulation_params
from motes.viewer.protocol import CommandError, frame_bytes, topology_bytes
from motes.viewer.verified import VerifiedArrays

__all__ = ["BakeSession", "LiveSession", "live_session_for_scene"]


# ---------------------------------------------------------------------------
# what is shown


def _colliders_of(scene: Scene | None) -> list[dict[str, Any]]:
    if scene is None:
        return []
    return [{"type": c.type, "point": c.point, "normal": c.normal} for c in scene.model.colliders]


class BakeSession:
    """Serves the frames of one bake."""

    mode = "bake"

    def __init__(self, bake: Bake) -> None:
        self.bake = bake
        try:
            scene = bake.scene
        except MotesError:
            scene = None
        self.info = {
            "mode": "bake",
            "title": (scene.model.title if scene else None) or bake.path.name,
            "dim": bake.dim,
            "n": bake.n,
            "fps": bake.manifest["fps"],
            "frames": len(bake),
            "times": bake.times.tolist(),
            "sets": bake.sets,
            "springs": int(len(bake.springs)),
            "velocities": bake.manifest["system"] == "particles",
            "colliders": _colliders_of(scene),
        }
        self.topology = topology_bytes(bake.n, bake.springs)
        self.arrays = VerifiedArrays(bake.n, bake.dim)

    def frame(self, i: int) -> bytes | None:
        """Frame ``i`` as a frame message; None when the bake has no frame
        ``i``. Each file is checked against its sha256 before it is first
        served (``BakeError`` naming it when it does not match, is missing,
        truncated, or not a regular file)."""
        if not 0 <= i < len(self.bake):
            return None
        f = self.bake[i]
        folder = frame_dir(f.index)
        what = f"{self.bake.path}: frame {f.index} ({folder})"
        try:
            files = dict(f.record["files"])
            x_info = files["positions"]
            x_rel = f"{folder}/{x_info['file']}"
            v_info = files.get("velocities")
            v_rel = None if v_info is None else f"{folder}/{v_info['file']}"
        except (KeyError, TypeError):
            raise BakeError(f"{what}: frame.json does not name its files") from None
        root = self.bake.path
        x = self.arrays.read(root, x_rel, x_info, what)
        v = None if v_rel is None or v_info is None else self.arrays.read(root, v_rel, v_info, what)
        return frame_bytes(f.index, f.time, x, v)


class LiveSession:
    """Runs a system on a thread of its own and publishes its frames.

    The system advances ``1/fps`` s of simulated time per frame through a
    :class:`~motes.runner.Runner` (``integrator``, ``dt`` in s, rk45's
    ``rtol``/``atol``), no faster than real time. With a ``scene``, the panel
    also changes the scene's forces, spring groups and colliders: each change
    replaces that one engine object (``set_force``, ``set_collider``) and the
    state goes on.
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
        self.dim, self.n = system.dim, system.n
        self.particles = isinstance(system, ParticleSystem)
        self.initial = self._state()
        """(positions, velocities or None, time) when the session began; reset returns there."""
        self.lock = threading.Lock()
        self.commands: queue.Queue[dict[str, Any]] = queue.Queue()
        self.running = True
        self.latest = b""
        self._shown = self.initial[0]
        self.version = 0
        self.listeners: list[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = []
        self.mouse: int | None = None  # index of the mouse spring among the forces
        self.grabbed: int | None = None
        self.stopping = threading.Event()
        self.clients = 0
        # the last JSON messages for the pages, numbered: each sender sends
        # those numbered above the last it sent
        self.messages: list[tuple[int, dict[str, Any]]] = []
        self.message_count = 0
        self._mouse_point: list[float] = []
        self.ever_connected = threading.Event()
        self.params: dict[str, Param] = simulation_params(integrator, dt, particles=self.particles)
        if scene is not None:
            self.params.update(scene_params(scene))
        springs = springs if springs is not None else np.zeros((0, 2), dtype=np.int64)
        self.info = {
            "mode": "live",
            "title": title,
            "dim": self.dim,
            "n": self.n,
            "fps": fps,
            "sets": sets
            or [{"name": "particles", "start": 0, "count": self.n, "particle_radius": None}],
            "springs": int(len(springs)),
            "velocities": self.particles,
            "colliders": _colliders_of(scene),
            "parameters": list(self.params.values()),
            "running": True,
        }
        self.topology = topology_bytes(self.n, springs)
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

    @property
    def frame_index(self) -> int:
        """Frames since the start (or the last reset)."""
        return self.runner.frame

    # -- parameters ---------------------------------------------------------

    def _apply_set(self, key: str, value: Any) -> None:
        head, _, field = key.partition(".")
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
                system.set_force(where, _compile.force(new, self.dim))
            elif kind == "springs":
                pairs = scene.spring_groups()[i][0]
                system.set_force(where, _compile.springs(pairs, new, self.initial[0]))
            else:
                system.set_collider(where, _compile.collider(new))
        parts[i] = new
        self.scene = scene.with_model(scene.model.model_copy(update={kind: parts}))
        self.params[key]["value"] = value

    # -- the simulation -------------------------------------------------------

    def _state(self) -> tuple[np.ndarray, np.ndarray | None, float]:
        s = self.system
        return s.positions, (s.velocities if isinstance(s, ParticleSystem) else None), s.time

    def _publish(self) -> None:
        x, v, t = self._state()
        data = frame_bytes(self.frame_index, t, x, v)
        with self.lock:
            self.latest = data
            self._shown = x
            self.version += 1
            listeners = list(self.listeners)
        for loop, event in listeners:
            loop.call_soon_threadsafe(event.set)

    def _grab(self, particle: int, point: list[float]) -> None:
        system = self.system
        if not isinstance(system, ParticleSystem):
            raise CommandError("a flow system's particles have no mass to pull")
        if system.pinned[particle]:
            raise CommandError(f"particle {particle} is pinned")
        m = float(system.masses[particle])
        omega = 2 * math.pi * 1.5  # rad/s: the particle follows within a fraction of a second
        spring = MouseSpring(particle, point, stiffness=m * omega**2, damping=m * omega)
        if self.mouse is None:
            self.mouse = system.add_force(spring)
        else:
            system.set_force(self.mouse, spring)
        self.grabbed, self._mouse_point = particle, point

    def _release(self) -> None:
        system = self.system
        if self.mouse is not None and isinstance(system, ParticleSystem):
            system.remove_force(self.mouse)
        self.mouse = self.grabbed = None

    def handle(self, c: dict[str, Any]) -> None:
        """Applies one command (checked by ``parse_command``); the simulation
        thread calls it between frames. Raises ``CommandError`` (or a
        ``MotesError``) with a message for the page."""
        kind = c["type"]
        if kind in ("play", "pause"):
            self.running = kind == "play"
            self.notify({"type": "state", "running": self.running})
        elif kind == "step":
            self.running = False
            self.runner.next_frame()
            self._publish()
            self.notify({"type": "state", "running": False})
        elif kind == "reset":
            self._release()
            if self.scene is not None:
                self.runner.system = self.scene.build()
            else:
                x, v, t = self.initial
                self.system.positions, self.system.time = x, t
                if v is not None and isinstance(self.system, ParticleSystem):
                    self.system.velocities = v
            self.runner.restart()
            self._publish()
        elif kind == "grab":
            self._grab(c["particle"], c["point"])
        elif kind == "drag":
            if self.grabbed is None:
                raise CommandError("drag without a grabbed particle")
            self._grab(self.grabbed, c["point"])
        elif kind == "release":
            self._release()
        elif kind == "set":
            self._apply_set(c["key"], c["value"])

    def _loop(self) -> None:
        start = time.perf_counter()
        frames = 0
        while not self.stopping.is_set():
            try:
                c = self.commands.get(timeout=0 if self.running else 0.05)
            except queue.Empty:
                c = None
            if c is not None:
                try:
                    self.handle(c)
                except (CommandError, MotesError, ValueError) as e:
                    self.notify({"type": "error", "message": str(e)})
                continue  # take every waiting command before the next frame
            if not self.running:
                start, frames = time.perf_counter(), 0
                continue
            try:
                self.runner.next_frame()
            except MotesError as e:
                self.running = False
                self.notify({"type": "error", "message": f"the simulation stopped: {e}"})
                self.notify({"type": "state", "running": False})
                continue
            self._publish()
            frames += 1
            # keep to real time when the simulation is faster than that
            ahead = start + frames / self.fps - time.perf_counter()
            if ahead > 0:
                self.stopping.wait(ahead)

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
    )
