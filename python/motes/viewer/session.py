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

from motes import _motes
from motes._errors import MotesError
from motes.viewer.protocol import CommandError, frame_bytes, topology_bytes

__all__ = ["BakeSession", "LiveSession", "live_session_for_scene"]


# ---------------------------------------------------------------------------
# what is shown


def _colliders_of(scene: Any) -> list[dict[str, Any]]:
    if scene is None:
        return []
    return [{"type": c.type, "point": c.point, "normal": c.normal} for c in scene.model.colliders]


class BakeSession:
    """Serves the frames of one bake."""

    mode = "bake"

    def __init__(self, bake: Any) -> None:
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

    def frame(self, i: int) -> bytes | None:
        if not 0 <= i < len(self.bake):
            return None
        f = self.bake[i]
        return frame_bytes(f.index, f.time, np.asarray(f.positions), f.velocities)


class LiveSession:
    """Runs a system on a thread of its own and publishes its frames."""

    mode = "live"

    def __init__(
        self,
        system: Any,
        *,
        scene: Any = None,
        title: str = "live",
        fps: float = 60.0,
        integrator: str = "symplectic_euler",
        dt: float = 1e-3,
        rtol: float = 1e-6,
        atol: float = 1e-9,
        sets: list[dict[str, Any]] | None = None,
        springs: np.ndarray | None = None,
    ) -> None:
        self.system = system
        self.scene = scene
        self.fps = fps
        self.settings = {"integrator": integrator, "dt": dt, "rtol": rtol, "atol": atol}
        self.dim, self.n = system.dim, system.n
        self.particles = isinstance(system, _motes.ParticleSystem)
        self.initial = self._state()
        self.lock = threading.Lock()
        self.commands: queue.Queue[dict[str, Any]] = queue.Queue()
        self.running = True
        self.frame_index = 0
        self.latest = b""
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
        self.params = self._parameters()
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

    # -- parameters ---------------------------------------------------------

    def _parameters(self) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {}

        def add(key: str, label: str, unit: str, kind: str, value: Any, **kw: Any) -> None:
            out[key] = {
                "key": key,
                "label": label,
                "unit": unit,
                "kind": kind,
                "value": value,
                **kw,
            }

        s = self.settings
        choices = ["euler", "midpoint", "rk4", "rk45"]
        if self.particles:
            choices += ["symplectic_euler", "verlet"]
        add("simulation.integrator", "integrator", "", "choice", s["integrator"], choices=choices)
        add("simulation.dt", "dt", "s", "number", s["dt"], min=1e-7, max=0.1, positive=True)
        if self.scene is None:
            return out
        m = self.scene.model
        for i, f in enumerate(m.forces):
            name = f.name or f.type
            if f.type == "gravity":
                g = f.g if f.g is not None else [0.0, -9.80665, 0.0][: self.dim]
                add(f"forces.{i}.g", f"{name}: g", "m/s²", "vector", g)
            elif f.type == "drag":
                add(f"forces.{i}.k", f"{name}: k", "kg/s", "number", f.k, min=0.0, max=1e6)
            elif f.type in ("attractor", "vortex"):
                add(
                    f"forces.{i}.strength",
                    f"{name}: strength",
                    "N",
                    "number",
                    f.strength,
                    min=-1e9,
                    max=1e9,
                )
        for i, g in enumerate(m.springs):
            name = g.name or f"springs {i}"
            add(
                f"springs.{i}.stiffness",
                f"{name}: stiffness",
                "N/m",
                "number",
                g.stiffness,
                min=0.0,
                max=1e9,
                positive=True,
            )
            add(
                f"springs.{i}.damping",
                f"{name}: damping",
                "N s/m",
                "number",
                g.damping,
                min=0.0,
                max=1e9,
            )
        for i, c in enumerate(m.colliders):
            name = c.name or c.type
            add(
                f"colliders.{i}.restitution",
                f"{name}: restitution",
                "",
                "number",
                c.restitution,
                min=0.0,
                max=1.0,
            )
            add(
                f"colliders.{i}.friction",
                f"{name}: friction",
                "",
                "number",
                c.friction,
                min=0.0,
                max=100.0,
            )
        return out

    def _apply_set(self, key: str, value: Any) -> None:
        head, _, rest = key.partition(".")
        if head == "simulation":
            self.settings[rest] = value
            self.params[key]["value"] = value
            return
        from motes.scene import Scene

        data = self.scene.model.model_dump(mode="json", exclude_none=True)
        part, index, field = key.split(".")
        data[part][int(index)][field] = value
        scene = Scene.from_dict(data, source=self.scene.source)  # checks it again
        system = scene.build()
        x, v, t = self._state()
        system.positions, system.time = x, t
        if v is not None:
            system.velocities = v
        self.scene, self.system = scene, system
        self.params[key]["value"] = value
        if self.grabbed is not None and self.mouse is not None:
            self.mouse = None
            self._grab(self.grabbed, self._mouse_point)

    # -- the simulation -------------------------------------------------------

    def _state(self) -> tuple[np.ndarray, np.ndarray | None, float]:
        s = self.system
        return s.positions, (s.velocities if isinstance(s, _motes.ParticleSystem) else None), s.time

    def _publish(self) -> None:
        x, v, t = self._state()
        data = frame_bytes(self.frame_index, t, x, v)
        with self.lock:
            self.latest = data
            self.version += 1
            listeners = list(self.listeners)
        for loop, event in listeners:
            loop.call_soon_threadsafe(event.set)

    def _advance(self) -> None:
        s = self.settings
        if s["integrator"] == "rk45":
            self.system.advance(1.0 / self.fps, "rk45", rtol=s["rtol"], atol=s["atol"])
        else:
            self.system.advance(1.0 / self.fps, s["integrator"], dt=s["dt"])
        self.frame_index += 1

    def _grab(self, particle: int, point: list[float]) -> None:
        if not self.particles:
            raise CommandError("a flow system's particles have no mass to pull")
        m = float(self.system.masses[particle])
        if not math.isfinite(m):
            raise CommandError(f"particle {particle} is pinned")
        omega = 2 * math.pi * 1.5  # rad/s: the particle follows within a fraction of a second
        spring = _motes.MouseSpring(particle, point, stiffness=m * omega**2, damping=m * omega)
        if self.mouse is None:
            self.mouse = self.system.add_force(spring)
        else:
            self.system.set_force(self.mouse, spring)
        self.grabbed, self._mouse_point = particle, point

    def _handle(self, c: dict[str, Any]) -> None:
        kind = c["type"]
        if kind in ("play", "pause"):
            self.running = kind == "play"
            self.notify({"type": "state", "running": self.running})
        elif kind == "step":
            self.running = False
            self._advance()
            self._publish()
            self.notify({"type": "state", "running": False})
        elif kind == "reset":
            if self.mouse is not None:
                self.system.remove_force(self.mouse)
                self.mouse = self.grabbed = None
            if self.scene is not None:
                self.system = self.scene.build()
            else:
                x, v, t = self.initial
                self.system.positions, self.system.time = x, t
                if v is not None:
                    self.system.velocities = v
            self.frame_index = 0
            self._publish()
        elif kind == "grab":
            self._grab(c["particle"], c["point"])
        elif kind == "drag":
            if self.grabbed is None:
                raise CommandError("drag without a grabbed particle")
            self._grab(self.grabbed, c["point"])
        elif kind == "release":
            if self.mouse is not None:
                self.system.remove_force(self.mouse)
            self.mouse = self.grabbed = None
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
                    self._handle(c)
                except (CommandError, MotesError, ValueError) as e:
                    self.notify({"type": "error", "message": str(e)})
                continue  # take every waiting command before the next frame
            if not self.running:
                start, frames = time.perf_counter(), 0
                continue
            try:
                self._advance()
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
        self.commands.put(c)

    def wait_idle(self, timeout: float = 5.0) -> None:
        """Waits until every command sent so far was handled (for tests)."""
        deadline = time.monotonic() + timeout
        while not self.commands.empty() and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(2.5 / self.fps)


def live_session_for_scene(scene: Any) -> LiveSession:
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
