"""The viewer's server: one Starlette app, served by uvicorn on a thread of
its own, on 127.0.0.1 (a free port unless told otherwise), with these routes
and nothing else:

- ``/`` and ``/assets/...``: the built page (``motes/_web``; no other file
  can be reached: a path that leaves the folder gets 404);
- ``/api/info``: JSON about what is shown (particles, sets, frames, planes,
  the live parameters);
- ``/api/topology``: the springs (binary "MOTT", see ``web/src/frame.ts``), read when
  the page opens and again when a live session says they changed;
- ``/api/frames/{i}``: frame i of the bake (binary "MOTF"), each file
  checked against its sha256 before it is first served;
- ``/ws``: live mode; the server sends frames (binary) and JSON messages,
  the page sends JSON commands, each validated before it is used.

Every request passes :class:`~motes.viewer.guard.Guard` first: the
``Host``, the ``Origin`` and the session's token.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import re
import socket
import sys
import threading
import time
import webbrowser
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from motes import _motes
from motes._errors import BakeError, InputError
from motes._motes import FlowSystem, ParticleSystem
from motes.ramps import Ramps
from motes.viewer.guard import WILDCARD, Guard, allowed_hosts, new_token
from motes.viewer.protocol import CommandError, parse_command, parse_include_query
from motes.viewer.session import BakeSession, LiveSession, live_session_for_scene

if TYPE_CHECKING:
    from motes.bakes.reader import Bake
    from motes.scene import Scene
    from motes.scene.overrides import Override

__all__ = ["CHROMIUM_ARGS", "Server", "make_app", "serve_bake", "serve_scene", "view"]

WEB = Path(__file__).resolve().parent.parent / "_web"
"""The page, built from ``web/`` by ``npm run build``."""
LOOPBACK = ("127.0.0.1", "localhost", "::1")
FRAME_INDEX = re.compile(r"[0-9]{1,10}")
"""A frame index in a URL: decimal digits, few enough to be an index (no 5,000-digit int())."""
TOKEN = re.compile(r"[A-Za-z0-9_-]{16,}")
"""A token given to ``Server`` (those it makes are 43 such characters)."""
log = logging.getLogger("motes.viewer")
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


# ---------------------------------------------------------------------------
# the app


def _page_missing() -> str | None:
    if not (WEB / "index.html").exists():
        return (
            f"the viewer's page is not built ({WEB / 'index.html'} is missing): "
            "run `npm ci && npm run build` in web/ (needs node), then try again"
        )
    return None


def make_app(
    session: BakeSession | LiveSession,
    *,
    token: str,
    hosts: frozenset[str] | None,
    port: int,
) -> Starlette:
    """The app that serves ``session`` and the page to requests with
    ``token`` and a ``Host`` in ``hosts`` (None: any; see
    :class:`~motes.viewer.guard.Guard`) on ``port``."""

    async def index(request: Request) -> Response:
        return FileResponse(
            WEB / "index.html",
            headers={"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"},
        )

    async def info(request: Request) -> Response:
        data = dict(session.info)
        if isinstance(session, LiveSession):
            data["running"] = session.running
            data["parameters"] = list(session.params.values())
        return JSONResponse(data)

    async def topology(request: Request) -> Response:
        return Response(session.topology, media_type="application/octet-stream")

    async def frame(request: Request) -> Response:
        if not isinstance(session, BakeSession):
            return Response("live sessions stream frames on /ws", status_code=404)
        text = request.path_params["index"]
        if not FRAME_INDEX.fullmatch(text):
            return Response("no such frame", status_code=404)
        try:
            include = parse_include_query(request.query_params)
        except CommandError as e:
            return Response(f"{e}\n", status_code=400)
        try:
            data = await run_in_threadpool(session.frame, int(text), include)
        except BakeError as e:
            log.warning("motes view: cannot serve frame %s: %s", text, e)
            return Response(f"cannot serve frame {text}: {e}\n", status_code=500)
        if data is None:
            return Response("no such frame", status_code=404)
        return Response(data, media_type="application/octet-stream")

    async def ws(websocket: WebSocket) -> None:
        if not isinstance(session, LiveSession):
            await websocket.close(code=1008)
            return
        live = session
        await websocket.accept()
        loop = asyncio.get_running_loop()
        event = asyncio.Event()
        send_lock = asyncio.Lock()
        with live.lock:
            live.listeners.append((loop, event))
            live.clients += 1
            seen_messages = live.message_count
        client = id(event)  # this page's, while it is connected
        live.ever_connected.set()
        event.set()

        async def send_json(m: dict[str, Any]) -> None:
            async with send_lock:
                await websocket.send_text(json.dumps(m))

        async def sender() -> None:
            nonlocal seen_messages
            sent = 0
            await send_json({"type": "state", "running": live.running})
            while True:
                await event.wait()
                event.clear()
                with live.lock:
                    version, data = live.version, live.latest
                    new = [m for k, m in live.messages if k > seen_messages]
                    seen_messages = live.message_count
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
                    c = parse_command(raw, live.dim, live.params)
                except CommandError as e:
                    await send_json({"type": "error", "message": str(e)} | _set_key(raw, live))
                    continue
                if c["type"] == "include":
                    c["client"] = client
                live.command(c)
        except WebSocketDisconnect:
            pass
        finally:
            task.cancel()
            live.command({"type": "leave", "client": client})
            with live.lock:
                live.listeners.remove((loop, event))
                live.clients -= 1

    routes = [
        Route("/", index),
        Route("/api/info", info),
        Route("/api/topology", topology),
        Route("/api/frames/{index}", frame),
        WebSocketRoute("/ws", ws),
        Mount("/assets", StaticFiles(directory=WEB / "assets")),
    ]
    guard = Middleware(Guard, token=token, hosts=hosts, port=port)
    return Starlette(routes=routes, middleware=[guard])


def _set_key(raw: str | bytes, live: LiveSession) -> dict[str, str]:
    """``{"key": KEY}`` when ``raw`` is a refused ``set`` of a known
    parameter (the page then shows that parameter's last good value), else
    nothing."""
    try:
        m = json.loads(raw) if isinstance(raw, str) and len(raw) <= 4096 else None
    except (ValueError, RecursionError):
        return {}
    key = m.get("key") if isinstance(m, dict) and m.get("type") == "set" else None
    return {"key": key} if isinstance(key, str) and key in live.params else {}


def _ws_protocol() -> type[asyncio.Protocol]:
    """uvicorn's sans-I/O WebSocket protocol, except that a text message
    that is not UTF-8 reaches the app (undecodable bytes as surrogate
    escapes) to be answered with an error, like any malformed command,
    and the connection kept; uvicorn's own raises an unhandled exception
    there. (RFC 6455 would have the connection closed; no browser sends
    such a message.)"""
    from uvicorn.protocols.websockets.websockets_sansio_impl import WebSocketsSansIOProtocol

    class Protocol(WebSocketsSansIOProtocol):
        def send_receive_event_to_app(self) -> None:
            if self.curr_msg_data_type == "text" and not self.close_sent:
                data = b"".join(self.frames)
                try:
                    data.decode()
                except UnicodeDecodeError:
                    self.frames = []
                    text = data.decode("utf-8", "surrogateescape")
                    self.queue.put_nowait({"type": "websocket.receive", "text": text})
                    if not self.read_paused:
                        self.read_paused = True
                        self.transport.pause_reading()
                    return
            super().send_receive_event_to_app()

    return Protocol


class Server:
    """A running viewer server (on a thread of its own)."""

    def __init__(
        self,
        session: BakeSession | LiveSession,
        host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
    ) -> None:
        """Listens on ``host``:``port`` (0: a free one) for ``session``.
        ``token`` (default: a fresh random one) is required on every
        request; ``url`` carries it, as ``?token=``."""
        import uvicorn

        problem = _page_missing()
        if problem:
            raise InputError(problem)
        if token is not None and not TOKEN.fullmatch(token):
            raise InputError("a viewer token is at least 16 characters of A-Z, a-z, 0-9, - and _")
        self.session = session
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.socket = socket.socket(family, socket.SOCK_STREAM)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.socket.bind((host, port))
        except OSError as e:
            raise InputError(f"cannot listen on {host}:{port}: {e.strerror}") from None
        self.port: int = self.socket.getsockname()[1]
        self.host = host
        self.token = token if token is not None else new_token()
        # a wildcard address listens on this machine too: its URL opens here
        shown = "127.0.0.1" if host in WILDCARD else f"[{host}]" if ":" in host else host
        self.base_url = f"http://{shown}:{self.port}/"
        """The server's address, without the token."""
        self.url = f"{self.base_url}?token={self.token}"
        """The page, with the token: what ``motes view`` prints and opens."""
        self.ws_url = f"ws://{shown}:{self.port}/ws?token={self.token}"
        """The live session's WebSocket, with the token."""
        config = uvicorn.Config(
            make_app(
                session, token=self.token, hosts=allowed_hosts(host, self.port), port=self.port
            ),
            log_level="warning",
            ws=_ws_protocol(),
            ws_per_message_deflate=False,
            ws_max_size=1 << 16,
            lifespan="off",
            # a page left open keeps its connections: stopping waits 2 s for
            # them, then closes them (without a limit uvicorn waits for them
            # for ever)
            timeout_graceful_shutdown=2,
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
    try:
        # before the URL is printed: whoever reads it may stop the server at
        # once
        if threading.current_thread() is threading.main_thread():
            import signal

            def stop(signum: int, frame: FrameType | None) -> None:
                raise KeyboardInterrupt

            signal.signal(signal.SIGTERM, stop)  # `kill` stops it as cleanly as Ctrl-C
            # a shell without job control starts `motes view &` with SIGINT
            # ignored, and Python then leaves it so: Ctrl-C (or `kill -INT`)
            # would not stop the server, as uvicorn's own server does not
            # let happen either
            signal.signal(signal.SIGINT, stop)
        # the URL holds the session's token: whoever has it can watch (and,
        # live, drive) the session, as with a Jupyter server's
        print(f"motes view: serving {server.url}  (Ctrl-C to stop)", flush=True)
        if server.host in WILDCARD:
            print(
                f"motes view: from another machine, use this machine's name or address "
                f"instead of 127.0.0.1, with the same port and ?token={server.token}",
                flush=True,
            )
        if open_browser:
            threading.Thread(target=webbrowser.open, args=(server.url,), daemon=True).start()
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
            "it and has the URL with its token can watch and change the simulation, and the "
            "traffic (token included) is not encrypted",
            file=sys.stderr,
        )


def serve_bake(path: str, host: str, port: int, open_browser: bool) -> None:
    from motes.bakes.reader import open_bake

    _warn_host(host)
    server = Server(BakeSession(open_bake(path)), host, port).start()
    _serve_until_done(server, open_browser, until_closed=False)


def serve_scene(
    path: str,
    host: str,
    port: int,
    open_browser: bool,
    overrides: Sequence[Override] = (),
) -> None:
    """Runs the scene at ``path`` live, with ``overrides`` (``--set``)
    applied and validated as the file's own keys, until Ctrl-C."""
    from motes.scene import Scene

    scene = Scene.load(path, overrides=overrides)
    _warn_host(host)
    server = Server(live_session_for_scene(scene), host, port).start()
    _serve_until_done(server, open_browser, until_closed=False)


def view(
    system: ParticleSystem | FlowSystem | Scene | Bake,
    *,
    title: str = "motes",
    integrator: str = "symplectic_euler",
    dt: float = 1e-3,
    fps: float = 60.0,
    host: str = "127.0.0.1",
    port: int = 0,
    open_browser: bool = True,
    block: bool = True,
    springs: npt.ArrayLike | None = None,
    on_frame: Callable[[ParticleSystem | FlowSystem], object] | None = None,
    ramps: Ramps | None = None,
    inline: bool | None = None,
    width: int | str = "100%",
    height: int = 520,
) -> Server | None:
    """Serves a live view of ``system`` (a ParticleSystem or FlowSystem, or a
    ``motes.Scene``), or plays a bake (a ``motes.bakes.Bake`` from
    ``motes.open_bake``), and opens it in the browser.

    In a Jupyter notebook (``inline`` None: detected; True or False to
    choose) the page is shown in the cell's output instead, as an IFrame of
    ``width`` x ``height`` (pixels, or a CSS width) to the server on this
    machine, and ``view`` returns the running server at once (``.stop()``
    ends it; the kernel's end does too).

    The simulation advances ``1/fps`` s per frame with ``integrator`` and
    steps of at most ``dt``, from the moment the first page connects (it
    waits at its start until then); the page can pause, step, reset it (to its state
    when ``view`` was called), change the integrator and ``dt``, and pull a
    particle with the mouse spring. With ``block`` (the default) ``view``
    returns when the page is closed or on Ctrl-C, leaving ``system`` in the
    state it reached; with ``block=False`` it returns the running server
    (``.url``, ``.stop()``). ``springs`` ((m, 2) index pairs) are drawn as
    lines. ``on_frame(system)``, if given, is called after each frame on
    the simulation's thread: it may add and remove particles (the page
    draws the particles of each frame, and a spring whose end died
    disappears; springs it adds are drawn from the next frame on).
    ``ramps`` (a ``motes.Ramps``: colour and size over normalised age)
    draw each particle by its age / lifetime; for a ``Scene`` they replace
    its ``[ramps]``.
    """
    from motes.bakes.reader import Bake
    from motes.scene import Scene

    if inline is None:
        inline = _in_notebook()
    if isinstance(system, Bake):
        _warn_host(host)
        server = Server(BakeSession(system), host, port).start()
        return _show(server, inline, width, height, open_browser, block, until_closed=False)
    if integrator not in _motes.INTEGRATORS:
        raise InputError(
            f"unknown integrator {integrator!r}; valid: {', '.join(_motes.INTEGRATORS)}"
        )
    if not (dt > 0 and math.isfinite(dt)) or not (fps > 0 and math.isfinite(fps)):
        raise InputError("dt and fps must be positive numbers")
    if ramps is not None and not isinstance(ramps, Ramps):
        raise InputError(f"ramps must be a motes.Ramps, got {type(ramps).__name__}")
    if isinstance(system, Scene):
        session = live_session_for_scene(system)
        session.on_frame = on_frame
        if ramps is not None:
            session.info["ramps"] = ramps.to_json()
    else:
        if not isinstance(system, (_motes.ParticleSystem, _motes.FlowSystem)):
            raise TypeError(
                f"view takes a ParticleSystem, FlowSystem, Scene or Bake, got {type(system).__name__}"
            )
        pairs = None if springs is None else np.asarray(springs, dtype=np.int64).reshape(-1, 2)
        if (
            isinstance(system, _motes.FlowSystem)
            and integrator not in _motes.FIRST_ORDER_INTEGRATORS
        ):
            integrator = "rk4"  # a flow system is first order
        session = LiveSession(
            system,
            title=title,
            fps=fps,
            integrator=integrator,
            dt=dt,
            springs=pairs,
            on_frame=on_frame,
            ramps=ramps,
        )
    _warn_host(host)
    server = Server(session, host, port).start()
    return _show(server, inline, width, height, open_browser, block, until_closed=True)


def _in_notebook() -> bool:
    """Whether this runs in a Jupyter kernel (IPython's ZMQ shell)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    return type(shell).__name__ == "ZMQInteractiveShell"


def _show(
    server: Server,
    inline: bool,
    width: int | str,
    height: int,
    open_browser: bool,
    block: bool,
    until_closed: bool,
) -> Server | None:
    """Shows ``server``'s page: in the notebook's output (``inline``: returns
    the server), or in the browser, until done (``block``), or not at all
    (returns the server)."""
    if inline:
        from IPython.display import IFrame, display

        display(IFrame(server.url, width=width, height=height))  # type: ignore[no-untyped-call]
        return server
    if not block:
        return server
    _serve_until_done(server, open_browser, until_closed=until_closed)
    return None
