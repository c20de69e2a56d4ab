"""Who may use the viewer's server: an ASGI middleware in front of every
route (HTTP and WebSocket) that refuses, before the app sees it,

- a ``Host`` that is not this server's (DNS rebinding: a page of
  ``evil.example`` whose name now points at 127.0.0.1): only the loopback
  names (``127.0.0.1``, ``localhost``, ``[::1]``) and the ``--host`` the
  user gave, with the port served, are let in (400);
- an ``Origin`` that is not this server's, ``null`` included (another web
  page, or another port of this machine, driving the session; 403);
- a request without the session's token, or with a wrong one (403). The
  token comes as ``?token=`` in the URL (the one ``motes view`` prints and
  opens), in an ``Authorization: token ...`` header, or in the cookie set
  on the first load of the page with it (``HttpOnly``, ``SameSite=Strict``,
  named after the port: cookies are shared by all the ports of a host).

Each refusal is one line on the ``motes.viewer`` logger. See
``docs/viewer.md`` (Security).
"""

from __future__ import annotations

import hmac
import logging
import math
import secrets
import time
from collections.abc import Iterable
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

from starlette.datastructures import Headers
from starlette.responses import PlainTextResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from starlette.websockets import WebSocket

__all__ = ["LOOPBACK_NAMES", "WILDCARD", "Guard", "allowed_hosts", "new_token"]

log = logging.getLogger("motes.viewer")

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
"""The names of this machine a browser sends in ``Host`` for a loopback URL."""
WILDCARD = ("0.0.0.0", "::", "")
"""Addresses that listen on every interface: then any ``Host`` is let in and
the token alone keeps others out (docs/viewer.md)."""


LOG_EVERY = 1.0
"""Seconds between two lines about refused requests (a hostile page may send thousands)."""


def new_token() -> str:
    """A fresh session token: 32 random bytes, URL-safe base64 (43 characters)."""
    return secrets.token_urlsafe(32)


def _netloc(host: str, port: int) -> str:
    shown = f"[{host}]" if ":" in host and not host.startswith("[") else host
    return f"{shown}:{port}".lower()


def allowed_hosts(host: str, port: int) -> frozenset[str] | None:
    """The ``Host`` values let in for a server listening on ``host``:``port``
    (lower case, with the port; without it too on port 80, where browsers
    leave it out); None (any) when ``host`` is a wildcard address."""
    if host in WILDCARD:
        return None
    names = {_netloc(h, port) for h in (*LOOPBACK_NAMES, host)}
    if port == 80:
        names |= {n.rsplit(":", 1)[0] for n in names}
    return frozenset(names)


def cookie_name(port: int) -> str:
    """The token cookie of the server on ``port``."""
    return f"motes-token-{port}"


class Guard:
    """Checks ``Host``, ``Origin`` and the token of every request before
    ``app`` sees it (see the module's text)."""

    def __init__(self, app: ASGIApp, *, token: str, hosts: Iterable[str] | None, port: int) -> None:
        self.app = app
        self.token = token.encode()
        self.hosts = None if hosts is None else frozenset(h.lower() for h in hosts)
        self.cookie = cookie_name(port)
        self._last_log = -math.inf
        self._unlogged = 0

    def _refusal(self, scope: Scope, headers: Headers) -> tuple[int, str] | None:
        host = headers.get("host", "").lower()
        if not host:
            return 400, "a request without a Host header"
        if self.hosts is not None and host not in self.hosts:
            return (
                400,
                f"Host {host[:100]!r} is not this server (allowed: {', '.join(sorted(self.hosts))})",
            )
        origin = headers.get("origin")
        if origin is not None:
            parts = urlsplit(origin.lower())
            if parts.scheme not in ("http", "https") or parts.netloc != host or parts.path:
                return 403, f"Origin {origin[:100]!r} is not this server's page"
        given = self._token_of(scope, headers)
        if given is None:
            return 403, "no token: open the URL that motes view printed (it ends in ?token=...)"
        if not hmac.compare_digest(given, self.token):
            return 403, "wrong token: open the URL that motes view printed"
        return None

    def _log_refusal(self, scope: Scope, why: str) -> None:
        """One line per refusal; a page that repeats them (in a loop) gets one
        line per ``LOG_EVERY`` s, with the count of those left out."""
        now = time.monotonic()
        if now - self._last_log < LOG_EVERY:
            self._unlogged += 1
            return
        more = f" (and {self._unlogged} more refused since the last line)" if self._unlogged else ""
        self._last_log, self._unlogged = now, 0
        client = scope.get("client") or ("?", 0)
        path = str(scope.get("path", ""))[:100]  # shown with repr: no line breaks in the log
        log.warning(
            "motes view: refused %s %r from %s: %s%s", scope["type"], path, client[0], why, more
        )

    def _token_of(self, scope: Scope, headers: Headers) -> bytes | None:
        raw: bytes = scope.get("query_string", b"")
        query = parse_qs(raw.decode("latin-1"))
        if "token" in query:
            given: str = query["token"][-1]
            return given.encode("utf-8", "replace")
        auth = headers.get("authorization", "")
        if auth[:6].lower() == "token ":
            return auth[6:].strip().encode("latin-1", "replace")
        cookies = SimpleCookie()
        try:
            cookies.load(headers.get("cookie", ""))
        except CookieError:
            return None
        morsel = cookies.get(self.cookie)
        return None if morsel is None else morsel.value.encode("latin-1", "replace")

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        refusal = self._refusal(scope, headers)
        if refusal is not None:
            status, why = refusal
            self._log_refusal(scope, why)
            response = PlainTextResponse(why + "\n", status_code=status)
            if scope["type"] == "http":
                await response(scope, receive, send)
                return
            ws = WebSocket(scope, receive, send)
            if "websocket.http.response" in scope.get("extensions", {}):
                await ws.send_denial_response(response)
            else:
                await ws.close(code=1008, reason=why[:120])
            return
        query_token = b"token=" in scope.get("query_string", b"")
        if scope["type"] == "http" and scope["path"] == "/" and query_token:
            # the first load, from the printed URL: later requests of the
            # page (scripts, its worker) carry the token in a cookie
            value = self.token.decode()

            async def send_with_cookie(message: Message) -> None:
                if message["type"] == "http.response.start":
                    extra = f"{self.cookie}={value}; Path=/; HttpOnly; SameSite=Strict".encode()
                    message = {
                        **message,
                        "headers": [*message.get("headers", []), (b"set-cookie", extra)],
                    }
                await send(message)

            await self.app(scope, receive, send_with_cookie)
            return
        await self.app(scope, receive, send)
