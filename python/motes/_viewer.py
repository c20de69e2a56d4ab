"""The viewer's server: plays a bake, or runs a live simulation you can poke.

One Starlette app, served by uvicorn on 127.0.0.1 (a free port unless told
otherwise), with these routes and nothing else:

- ``/`` and ``/assets/...``: the built page (``motes/_web``; no other file
  can be reached: a path that leaves the folder gets 404);
- ``/api/info``: JSON about what is shown (particles, sets, frames, planes,
  the live parameters);
- ``/api/topology``: the springs, once (binary "MOTT", see ``web/src/frame.ts``);
- ``/api/frames/{i}``: frame i of the bake (binary "MOTF");
- ``/ws``: live mode; the server sends frames (binary) and JSON messages,
  the page sends JSON commands, each validated before it is used.

The live simulation runs on a thread of its own and publishes each frame into
a one-slot buffer; each client's sender takes the newest frame when it is
ready to send, so a slow browser drops frames instead of slowing the
simulation.
"""

from __future__ import annotations

import asyncio
import json
import math
import queue
import socket
import struct
import sys
import threading
import time
import webbrowser
from pathlib import Path
from typing import Any

import numpy as np

from motes import _motes
from motes._errors import InputError, MotesError

WEB = Path(__file__).parent / "_web"
LOOPBACK = ("127.0.0.1", "localhost", "::1")
MAX_MESSAGE = 4096  # bytes of one command from the page
FRAME_HEADER = struct.Struct("<4sIIIIId")  # 32 bytes
# flags that give headless Chromium without a GPU a software WebGL2 (for the
# end-to-end tests and benches/viewer_fps.py)
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]
TOPOLOGY_HEADER = struct.Struct("<4sIII")  # 16 bytes

__all__ = ["frame_bytes", "parse_command", "topology_bytes", "view"]


# ---------------------------------------------------------------------------
# the binary formats (documented in web/src/frame.ts and docs/viewer.md)


def frame_bytes(
    index: int, t: float, positions: np.ndarray, velocities: np.ndarray | None
) -> bytes:
    """A frame message: 32-byte header, then float32 positions (and velocities)."""
    n, dim = positions.shape
    flags = 1 if velocities is not None else 0
    parts = [FRAME_HEADER.pack(b"MOTF", 1, index, n, dim, flags, float(t))]
    parts.append(np.ascontiguousarray(positions, dtype="<f4").tobytes())
    if velocities is not None:
        parts.append(np.ascontiguousarray(velocities, dtype="<f4").tobytes())
    return b"".join(parts)


def topology_bytes(n: int, springs: np.ndarray) -> bytes:
    """The topology message: 16-byte header, then uint32 spring pairs."""
    pairs = np.ascontiguousarray(springs, dtype="<u4").reshape(-1, 2)
    return TOPOLOGY_HEADER.pack(b"MOTT", 1, n, len(pairs)) + pairs.tobytes()


# ---------------------------------------------------------------------------
# commands from the page


class CommandError(ValueError):
    """A command from the page that cannot be used; its text goes back to the page."""


def _finite(x: Any, what: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise CommandError(f"{what} must be a finite number, got {json.dumps(x)[:40]}")
    return float(x)


def _point(x: Any, dim: int) -> list[float]:
    if not isinstance(x, list) or len(x) != dim:
        raise CommandError(f"point must be a list of {dim} numbers")
    return [_finite(c, "point") for c in x]


def parse_command(
    raw: str | bytes, n: int, dim: int, params: dict[str, dict[str, Any]]
) -> dict[str, Any]:
    """Checks one message from the page and returns the command it holds.

    Raises ``CommandError`` with a message for the page when the message is
    too long, not JSON, not an object, of an unknown type, or has a field
    of the wrong type or out of range.
    """
    if isinstance(raw, bytes):
        raise CommandError("commands are JSON text, not binary")
    if len(raw.encode()) > MAX_MESSAGE:
        raise CommandError(f"command of {len(raw.encode())} bytes is longer than {MAX_MESSAGE}")
    try:
        m = json.loads(raw)
    except ValueError:
        raise CommandError("command is not JSON") from None
    if not isinstance(m, dict) or not isinstance(m.get("type"), str):
        raise CommandError('a command is a JSON object with a "type"')
    kind = m["type"]
    allowed = {
        "play": set(),
        "pause": set(),
        "step": set(),
        "reset": set(),
        "release": set(),
        "grab": {"particle", "point"},
        "drag": {"point"},
        "set": {"key", "value"},
    }
    if kind not in allowed:
        raise CommandError(f"unknown command type {kind!r}; valid: {', '.join(sorted(allowed))}")
    extra = set(m) - allowed[kind] - {"type"}
    if extra:
        raise CommandError(f"{kind}: unknown field {sorted(extra)[0]!r}")
    missing = allowed[kind] - set(m)
    if missing:
        raise CommandError(f"{kind}: missing field {sorted(missing)[0]!r}")
    out: dict[str, Any] = {"type": kind}
    if kind == "grab":
        i = m["particle"]
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < n:
            raise CommandError(f"grab: particle must be an index in [0, {n})")
        out["particle"] = i
    if kind in ("grab", "drag"):
        out["point"] = _point(m["point"], dim)
    if kind == "set":
        key = m["key"]
        if not isinstance(key, str) or key not in params:
            raise CommandError(f"set: unknown parameter {str(key)[:60]!r}")
        p = params[key]
        value = m["value"]
        if p["kind"] == "choice":
            if value not in p["choices"]:
                raise CommandError(f"{p['label']}: expected one of {', '.join(p['choices'])}")
        elif p["kind"] == "vector":
            value = _point(value, dim)
        else:
            value = _finite(value, p["label"])
            lo, hi = p.get("min"), p.get("max")
            if (lo is not None and value < lo) or (hi is not None and value > hi):
                raise CommandError(f"{p['label']} must be in [{lo}, {hi}], got {value:g}")
            if p.get("positive") and not value > 0:
                raise CommandError(f"{p['label']} must be > 0, got {value:g}")
        out["key"], out["value"] = key, value
    return out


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


# ---------------------------------------------------------------------------
# the app


def _page_missing() -> str | None:
    if not (WEB / "index.html").exists():
        return (
            f"the viewer's page is not built ({WEB / 'index.html'} is missing): "
            "run `npm ci && npm run build` in web/ (needs node), then try again"
        )
    return None


def make_app(session: Any) -> Any:
    from starlette.applications import Starlette
    from starlette.responses import FileResponse, JSONResponse, Response
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles
    from starlette.websockets import WebSocket, WebSocketDisconnect

    async def index(request: Any) -> Any:
        return FileResponse(WEB / "index.html", headers={"Cache-Control": "no-store"})

    async def info(request: Any) -> Any:
        data = dict(session.info)
        if session.mode == "live":
            data["running"] = session.running
            data["parameters"] = list(session.params.values())
        return JSONResponse(data)

    async def topology(request: Any) -> Any:
        return Response(session.topology, media_type="application/octet-stream")

    async def frame(request: Any) -> Any:
        if session.mode != "bake":
            return Response("live sessions stream frames on /ws", status_code=404)
        data = session.frame(request.path_params["index"])
        if data is None:
            return Response("no such frame", status_code=404)
        return Response(data, media_type="application/octet-stream")

    async def ws(websocket: WebSocket) -> None:
        if session.mode != "live":
            await websocket.close(code=1008)
            return
        await websocket.accept()
        loop = asyncio.get_running_loop()
        event = asyncio.Event()
        send_lock = asyncio.Lock()
        with session.lock:
            session.listeners.append((loop, event))
            session.clients += 1
            seen_messages = session.message_count
        session.ever_connected.set()
        event.set()

        async def send_json(m: dict[str, Any]) -> None:
            async with send_lock:
                await websocket.send_text(json.dumps(m))

        async def sender() -> None:
            nonlocal seen_messages
            sent = 0
            await send_json({"type": "state", "running": session.running})
            while True:
                await event.wait()
                event.clear()
                with session.lock:
                    version, data = session.version, session.latest
                    new = [m for k, m in session.messages if k > seen_messages]
                    seen_messages = session.message_count
                for m in new:
                    await send_json(m)
                if version != sent:
                    sent = version
                    async with send_lock:
                        await websocket.send_bytes(data)

        task = asyncio.create_task(sender())
        try:
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                raw = message.get("text")
                if raw is None:
                    raw = message.get("bytes") or b""
                try:
                    session.command(parse_command(raw, session.n, session.dim, session.params))
                except CommandError as e:
                    await send_json({"type": "error", "message": str(e)})
        except WebSocketDisconnect:
            pass
        finally:
            task.cancel()
            with session.lock:
                session.listeners.remove((loop, event))
                session.clients -= 1

    routes = [
        Route("/", index),
        Route("/api/info", info),
        Route("/api/topology", topology),
        Route("/api/frames/{index:int}", frame),
        WebSocketRoute("/ws", ws),
        Mount("/assets", StaticFiles(directory=WEB / "assets")),
    ]
    return Starlette(routes=routes)


class Server:
    """A running viewer server (on a thread of its own)."""

    def __init__(self, session: Any, host: str = "127.0.0.1", port: int = 0) -> None:
        import uvicorn

        problem = _page_missing()
        if problem:
            raise InputError(problem)
        self.session = session
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.socket = socket.socket(family, socket.SOCK_STREAM)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.socket.bind((host, port))
        except OSError as e:
            raise InputError(f"cannot listen on {host}:{port}: {e.strerror}") from None
        self.port = self.socket.getsockname()[1]
        shown = f"[{host}]" if ":" in host else host
        self.url = f"http://{shown}:{self.port}/"
        config = uvicorn.Config(
            make_app(session),
            log_level="warning",
            ws="websockets-sansio",
            ws_per_message_deflate=False,
            ws_max_size=1 << 16,
            lifespan="off",
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(
            target=self.server.run,
            kwargs={"sockets": [self.socket]},
            name="motes-view",
            daemon=True,
        )

    def start(self) -> Server:
        if isinstance(self.session, LiveSession):
            self.session.thread.start()
        self.thread.start()
        deadline = time.monotonic() + 10
        while not self.server.started and time.monotonic() < deadline:
            time.sleep(0.01)
        return self

    def stop(self) -> None:
        if isinstance(self.session, LiveSession):
            self.session.stopping.set()
        self.server.should_exit = True
        self.thread.join(timeout=10)
        self.socket.close()


def _serve_until_done(server: Server, open_browser: bool, until_closed: bool) -> None:
    print(f"motes view: serving {server.url}  (Ctrl-C to stop)", flush=True)
    if threading.current_thread() is threading.main_thread():
        import signal

        def stop(signum: int, frame: Any) -> None:
            raise KeyboardInterrupt

        signal.signal(signal.SIGTERM, stop)  # `kill` stops it as cleanly as Ctrl-C
    if open_browser:
        threading.Thread(target=webbrowser.open, args=(server.url,), daemon=True).start()
    try:
        idle_since: float | None = None
        while server.thread.is_alive():
            time.sleep(0.2)
            if (
                until_closed
                and isinstance(server.session, LiveSession)
                and server.session.ever_connected.is_set()
            ):
                if server.session.clients == 0:
                    idle_since = idle_since or time.monotonic()
                    if time.monotonic() - idle_since > 2.0:
                        break
                else:
                    idle_since = None
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


def _warn_host(host: str) -> None:
    if host not in LOOPBACK:
        print(
            f"motes view: warning: listening on {host}, not only this machine: anyone who can reach "
            "it can watch and change the simulation",
            file=sys.stderr,
        )


def serve_bake(path: str, host: str, port: int, open_browser: bool) -> None:
    from motes.bakes.reader import open_bake

    _warn_host(host)
    server = Server(BakeSession(open_bake(path)), host, port).start()
    _serve_until_done(server, open_browser, until_closed=False)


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


def serve_scene(path: str, host: str, port: int, open_browser: bool) -> None:
    from motes.scene import Scene

    _warn_host(host)
    server = Server(live_session_for_scene(Scene.load(path)), host, port).start()
    _serve_until_done(server, open_browser, until_closed=False)


def view(
    system: Any,
    *,
    title: str = "motes",
    integrator: str = "symplectic_euler",
    dt: float = 1e-3,
    fps: float = 60.0,
    host: str = "127.0.0.1",
    port: int = 0,
    open_browser: bool = True,
    block: bool = True,
    springs: Any = None,
) -> Server | None:
    """Serves a live view of ``system`` (a ParticleSystem or FlowSystem, or a
    ``motes.Scene``) and opens it in the browser.

    The simulation advances ``1/fps`` s per frame with ``integrator`` and
    steps of at most ``dt``; the page can pause, step, reset it (to its state
    when ``view`` was called), change the integrator and ``dt``, and pull a
    particle with the mouse spring. With ``block`` (the default) ``view``
    returns when the page is closed or on Ctrl-C, leaving ``system`` in the
    state it reached; with ``block=False`` it returns the running server
    (``.url``, ``.stop()``). ``springs`` ((m, 2) index pairs) are drawn as
    lines.
    """
    from motes.scene import Scene

    if integrator not in _motes.INTEGRATORS:
        raise InputError(
            f"unknown integrator {integrator!r}; valid: {', '.join(_motes.INTEGRATORS)}"
        )
    if not (dt > 0 and math.isfinite(dt)) or not (fps > 0 and math.isfinite(fps)):
        raise InputError("dt and fps must be positive numbers")
    if isinstance(system, Scene):
        session = live_session_for_scene(system)
    else:
        if not isinstance(system, (_motes.ParticleSystem, _motes.FlowSystem)):
            raise TypeError(
                f"view takes a ParticleSystem, FlowSystem or Scene, got {type(system).__name__}"
            )
        pairs = None if springs is None else np.asarray(springs, dtype=np.int64).reshape(-1, 2)
        if isinstance(system, _motes.FlowSystem) and integrator in ("symplectic_euler", "verlet"):
            integrator = "rk4"  # a flow system is first order
        session = LiveSession(
            system, title=title, fps=fps, integrator=integrator, dt=dt, springs=pairs
        )
    _warn_host(host)
    server = Server(session, host, port).start()
    if not block:
        return server
    _serve_until_done(server, open_browser, until_closed=True)
    return None
