"""The viewer's server against hostile pages and bad files: who is let in
(Host, Origin, the session's token), what a malformed request or command
gets (an error, the connection kept, no traceback), and what a bake file
changed under the running server gets (refused, never served).

Requests are made as an attacker would make them (httpx with a forged
Host or Origin, a raw WebSocket client), against a real server on
127.0.0.1; each test's server stops at its end.
"""

from __future__ import annotations

import json
import logging
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

import motes
from motes.viewer import server as vserver
from motes.viewer import session as vsession
from motes.viewer.protocol import CommandError, parse_command

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    not (ROOT / "python" / "motes" / "_web" / "index.html").exists(),
    reason="the viewer's page is not built (npm ci && npm run build in web/)",
)

FIELD = """
title = "a field of particles"
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
duration = 0.5
fps = 20
[[particles]]
name = "field"
shape = "grid"
origin = [-0.5, 0.0, -0.5]
counts = [4, 1, 4]
spacing = 0.2
mass = 0.1
[[forces]]
type = "drag"
k = 0.5
[[forces]]
type = "gravity"
g = [0.0, -9.81, 0.0]
"""


def token_of(server) -> str:
    """The server's token ("none" where it has none, as on a server without tokens)."""
    return getattr(server, "token", "none")


def http(server, path, *, host=None, token=True, headers=None, timeout=10.0):
    """GET ``path`` from ``server`` on 127.0.0.1, with the given ``Host``
    (default: the server's own), with its token as ``?token=`` unless
    ``token`` is False or a string (sent instead)."""
    h = {"Host": host or f"127.0.0.1:{server.port}", **(headers or {})}
    params = {}
    if token is True:
        params["token"] = token_of(server)
    elif isinstance(token, str):
        params["token"] = token
    url = f"http://127.0.0.1:{server.port}{path}"
    return httpx.get(url, headers=h, params=params, timeout=timeout)


def ws_connect(server, *, host=None, origin=None, token=True):
    """A WebSocket to ``server``'s /ws, through a socket to 127.0.0.1, with
    the given ``Host`` and ``Origin`` headers and token."""
    host = host or f"127.0.0.1:{server.port}"
    query = f"?token={token_of(server) if token is True else token}" if token else ""
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    return connect(
        f"ws://{host}/ws{query}",
        sock=sock,
        origin=origin,
        max_size=None,
        open_timeout=10,
    )


def next_text(ws, timeout=10.0):
    """The next JSON message of the server (frames skipped)."""
    deadline = time.monotonic() + timeout
    while True:
        m = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(m, str):
            return json.loads(m)


class Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def watch_logs() -> Records:
    """Everything the viewer and uvicorn log from now (uvicorn's tracebacks
    go to "uvicorn.error", which does not reach pytest's caplog)."""
    records = Records()
    for name in ("motes.viewer", "uvicorn.error", "uvicorn"):
        logging.getLogger(name).addHandler(records)
    return records


@pytest.fixture(scope="module")
def field_bake(tmp_path_factory):
    return motes.bake(
        motes.Scene.from_toml(FIELD, source="field.toml"),
        tmp_path_factory.mktemp("sec") / "field.bake",
    )


@pytest.fixture
def own_bake(field_bake, tmp_path):
    """A copy of the bake this test may damage."""
    return Path(shutil.copytree(field_bake.path, tmp_path / "field.bake"))


@pytest.fixture
def bake_server(own_bake):
    from motes.bakes.reader import open_bake

    server = vserver.Server(vsession.BakeSession(open_bake(own_bake))).start()
    records = watch_logs()
    server.records = records
    yield server
    server.stop()
    for name in ("motes.viewer", "uvicorn.error", "uvicorn"):
        logging.getLogger(name).removeHandler(records)


@pytest.fixture
def live_server():
    scene = motes.Scene.from_toml(FIELD, source="field.toml")
    server = vserver.Server(vsession.live_session_for_scene(scene)).start()
    records = watch_logs()
    server.records = records
    yield server
    server.stop()
    for name in ("motes.viewer", "uvicorn.error", "uvicorn"):
        logging.getLogger(name).removeHandler(records)


def no_tracebacks(server):
    bad = [r for r in server.records.records if r.exc_info or r.levelno >= logging.ERROR]
    assert not bad, [r.getMessage() for r in bad]


# -- Host: DNS rebinding ---------------------------------------------------------

FOREIGN_HOSTS = ["evil.example", "evil.example:{port}", "127.0.0.1.evil.example:{port}"]
ROUTES = ["/", "/api/info", "/api/topology", "/api/frames/0"]


@pytest.mark.parametrize("host", FOREIGN_HOSTS)
@pytest.mark.parametrize("path", ROUTES)
def test_a_foreign_host_header_is_refused_so_dns_rebinding_reads_nothing(bake_server, host, path):
    r = http(bake_server, path, host=host.format(port=bake_server.port))
    assert r.status_code == 400, (path, r.status_code, r.content[:80])
    assert b"MOTF" not in r.content and b'"frames"' not in r.content
    assert "not this server" in r.text


def test_the_port_is_part_of_the_allowed_host(bake_server):
    other = bake_server.port + 1 if bake_server.port < 65535 else bake_server.port - 1
    assert http(bake_server, "/api/info", host=f"127.0.0.1:{other}").status_code == 400
    assert http(bake_server, "/api/info", host="localhost").status_code == 400


@pytest.mark.parametrize("name", ["127.0.0.1", "localhost", "[::1]", "LOCALHOST"])
def test_loopback_host_names_with_the_port_are_let_in(bake_server, name):
    r = http(bake_server, "/api/info", host=f"{name}:{bake_server.port}")
    assert r.status_code == 200 and r.json()["mode"] == "bake"


def test_a_websocket_with_a_foreign_host_is_refused_and_obeys_nothing(live_server):
    with pytest.raises(InvalidStatus) as e:
        with ws_connect(live_server, host=f"evil.example:{live_server.port}") as ws:
            ws.send(json.dumps({"type": "pause"}))
            live_server.session.wait_idle()
    assert e.value.response.status_code == 400
    assert live_server.session.running is True


def test_the_host_given_with_host_is_let_in_and_others_still_refused(field_bake):
    # all of 127.0.0.0/8 is this machine on Linux: a stand-in for a LAN address
    try:
        server = vserver.Server(vsession.BakeSession(field_bake), host="127.0.0.2").start()
    except motes.InputError:
        pytest.skip("cannot listen on 127.0.0.2 here")
    try:
        url = f"http://127.0.0.2:{server.port}/api/info"
        ok = httpx.get(url, params={"token": token_of(server)}, timeout=10)
        assert ok.status_code == 200
        bad = httpx.get(
            url,
            params={"token": token_of(server)},
            headers={"Host": f"evil.example:{server.port}"},
            timeout=10,
        )
        assert bad.status_code == 400
        assert server.url.startswith(f"http://127.0.0.2:{server.port}/?token=")
    finally:
        server.stop()


# -- Origin: other pages driving a live session -----------------------------------

FOREIGN_ORIGINS = ["http://evil.example", "null", "http://127.0.0.1:{other}", "file://"]


@pytest.mark.parametrize("origin", FOREIGN_ORIGINS)
def test_a_websocket_from_a_foreign_origin_is_refused_and_obeys_nothing(live_server, origin):
    other = live_server.port + 1 if live_server.port < 65535 else live_server.port - 1
    origin = origin.format(other=other)
    session = live_server.session
    with pytest.raises(InvalidStatus) as e:
        with ws_connect(live_server, origin=origin) as ws:
            ws.send(json.dumps({"type": "pause"}))
            ws.send(json.dumps({"type": "grab", "id": 0, "point": [5.0, 5.0, 5.0]}))
            session.wait_idle()
    assert e.value.response.status_code == 403
    assert "not this server's page" in e.value.response.body.decode()
    session.wait_idle()
    assert session.running is True and session.grabbed is None, "no command was obeyed"


def test_a_foreign_origin_is_refused_on_http_requests_too(bake_server):
    r = http(bake_server, "/api/info", headers={"Origin": "http://evil.example"})
    assert r.status_code == 403


def test_a_websocket_from_the_page_s_own_origin_is_let_in(live_server):
    with ws_connect(live_server, origin=f"http://127.0.0.1:{live_server.port}") as ws:
        assert next_text(ws) == {"type": "state", "running": True}
        ws.send(json.dumps({"type": "pause"}))
        assert next_text(ws) == {"type": "state", "running": False}


# -- the token --------------------------------------------------------------------


@pytest.mark.parametrize("path", [*ROUTES, "/assets/x.js"])
@pytest.mark.parametrize("token", [False, "wrong", ""])
def test_http_requests_without_the_right_token_are_refused(bake_server, path, token):
    r = http(bake_server, path, token=token)
    assert r.status_code == 403, (path, token, r.status_code)
    assert "token" in r.text and b"MOTF" not in r.content


@pytest.mark.parametrize("token", [False, "wrong"])
def test_a_websocket_without_the_right_token_is_refused_and_obeys_nothing(live_server, token):
    with pytest.raises(InvalidStatus) as e:
        with ws_connect(live_server, token=token) as ws:
            ws.send(json.dumps({"type": "pause"}))
            live_server.session.wait_idle()
    assert e.value.response.status_code == 403
    assert live_server.session.running is True


def test_every_session_gets_its_own_random_token_in_its_url(field_bake):
    scene = motes.Scene.from_toml(FIELD, source="field.toml")
    sessions = [vsession.BakeSession(field_bake), vsession.live_session_for_scene(scene)]
    servers = [vserver.Server(s) for s in sessions]
    try:
        tokens = [token_of(s) for s in servers]
        assert len(set(tokens)) == 2 and all(len(t) >= 43 for t in tokens)  # 32 random bytes
        for s, t in zip(servers, tokens, strict=True):
            assert s.url.endswith(f"/?token={t}")
    finally:
        for s in servers:
            s.socket.close()


def test_the_token_in_a_header_or_in_the_cookie_of_the_first_load_is_accepted(bake_server):
    tok = token_of(bake_server)
    page = http(bake_server, "/")
    assert page.status_code == 200
    cookie = page.headers.get("set-cookie", "")
    name = f"motes-token-{bake_server.port}"
    assert cookie.startswith(f"{name}={tok};")
    attributes = {a.strip().lower() for a in cookie.split(";")[1:]}
    assert {"httponly", "samesite=strict", "path=/"} <= attributes
    assert page.headers.get("referrer-policy") == "no-referrer"
    by_cookie = http(bake_server, "/api/info", token=False, headers={"Cookie": f"{name}={tok}"})
    assert by_cookie.status_code == 200
    by_header = http(
        bake_server, "/api/info", token=False, headers={"Authorization": f"token {tok}"}
    )
    assert by_header.status_code == 200
    # another port's cookie is not this server's
    other = f"motes-token-{bake_server.port + 1}={tok}"
    assert http(bake_server, "/api/info", token=False, headers={"Cookie": other}).status_code == 403


def test_motes_view_prints_a_url_with_the_token_and_refuses_requests_without_it(field_bake):
    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", "view", str(field_bake.path), "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        assert line.startswith("motes view: serving http://127.0.0.1:"), line
        url = line.split()[3]
        assert "?token=" in url, line
        base = url.split("?")[0]
        assert httpx.get(base + "api/info", timeout=10).status_code == 403
        assert httpx.get(url, timeout=10).status_code == 200  # the URL opens by hand
        token = url.split("?token=")[1]
        r = httpx.get(base + "api/info", params={"token": token}, timeout=10)
        assert r.status_code == 200 and r.json()["mode"] == "bake"
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
    assert "Traceback" not in err
    assert "refused http '/api/info'" in err and err.count("\n") == 1, err


# -- bad requests and bad files ---------------------------------------------------


@pytest.mark.parametrize(
    "index", ["9" * 5000, "1" * 400, "0" * 5000, "99999999999", "-1", "1e3", "٣"]
)
def test_a_frame_index_that_is_no_index_is_404_not_a_server_error(bake_server, index):
    r = http(bake_server, f"/api/frames/{index}")
    assert r.status_code == 404, (index[:20], r.status_code)
    no_tracebacks(bake_server)


def frame_file(bake: Path, index: int, name: str = "positions") -> Path:
    record = json.loads((bake / "frames" / f"{index:06d}" / "frame.json").read_text())
    return bake / "frames" / f"{index:06d}" / record["files"][name]["file"]


def one_line_log_naming(server, name):
    lines = [r.getMessage() for r in server.records.records if r.name == "motes.viewer"]
    assert len(lines) == 1 and name in lines[0] and "\n" not in lines[0], lines
    no_tracebacks(server)


def test_a_flipped_byte_in_a_frame_is_never_served(bake_server, own_bake):
    f = frame_file(own_bake, 3)
    data = bytearray(f.read_bytes())
    data[-5] ^= 0x10  # in the positions, past the header: still a valid .npy
    f.write_bytes(bytes(data))
    r = http(bake_server, "/api/frames/3")
    assert r.status_code == 500 and b"MOTF" not in r.content
    assert f"{f.name} is corrupted" in r.text
    one_line_log_naming(bake_server, f.name)


def test_a_frame_changed_after_it_was_served_is_checked_again(bake_server, own_bake):
    assert http(bake_server, "/api/frames/4").status_code == 200
    f = frame_file(own_bake, 4)
    data = bytearray(f.read_bytes())
    data[-1] ^= 0x01
    time.sleep(0.01)  # a new modification time, even on coarse clocks
    f.write_bytes(bytes(data))
    r = http(bake_server, "/api/frames/4")
    assert r.status_code == 500 and "corrupted" in r.text


def test_each_frame_file_is_hashed_once_while_it_is_unchanged(bake_server, monkeypatch):
    from motes.viewer import verified

    calls = []
    real = verified.hashlib.sha256

    def counting(data=b""):
        calls.append(len(data))
        return real(data)

    monkeypatch.setattr(verified.hashlib, "sha256", counting)
    first = [http(bake_server, "/api/frames/2").content for _ in range(3)]
    assert len(calls) == 3, "positions, velocities and ids, each hashed once"
    assert first[0] == first[1] == first[2]


def test_a_truncated_frame_file_is_a_clear_500_and_one_log_line(bake_server, own_bake):
    f = frame_file(own_bake, 5)
    f.write_bytes(f.read_bytes()[:100])
    r = http(bake_server, "/api/frames/5")
    assert r.status_code == 500 and f.name in r.text
    one_line_log_naming(bake_server, f.name)


def test_a_frame_file_replaced_by_another_frame_s_is_refused(bake_server, own_bake):
    shutil.copyfile(frame_file(own_bake, 7), frame_file(own_bake, 6))
    r = http(bake_server, "/api/frames/6")
    assert r.status_code == 500 and "corrupted" in r.text
    one_line_log_naming(bake_server, frame_file(own_bake, 6).name)


def test_a_missing_frame_file_is_a_clear_500(bake_server, own_bake):
    frame_file(own_bake, 8, "velocities").unlink()
    r = http(bake_server, "/api/frames/8")
    assert r.status_code == 500 and "is missing" in r.text
    one_line_log_naming(bake_server, "velocities")


@pytest.mark.parametrize("kind", ["fifo", "link to /dev/zero", "folder"])
def test_a_frame_file_that_is_not_a_regular_file_is_refused_without_hanging(
    bake_server, own_bake, kind
):
    f = frame_file(own_bake, 9)
    f.unlink()
    if kind == "fifo":
        os.mkfifo(f)
    elif kind == "folder":
        f.mkdir()
    else:
        f.symlink_to("/dev/zero")
    r = http(bake_server, "/api/frames/9", timeout=5.0)
    assert r.status_code == 500, r.text
    assert f.name in r.text
    no_tracebacks(bake_server)


def test_the_cli_logs_a_bad_frame_in_one_line_without_a_traceback(own_bake):
    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", "view", str(own_bake), "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        assert line.startswith("motes view: serving http://"), line
        url = line.split()[3]
        base, query = url.split("?")
        # damaged after the bake was checked at open, while it is served
        f = frame_file(own_bake, 2)
        f.write_bytes(f.read_bytes()[:-7])
        r = httpx.get(f"{base}api/frames/2?{query}", timeout=10)
        assert r.status_code == 500 and f.name in r.text
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
    assert "Traceback" not in err, err
    assert err.count("\n") == 1 and f.name in err, err


# -- WebSocket messages -------------------------------------------------------------

HUGE = "1" * 400
HOSTILE = [
    (f'{{"type": "grab", "id": {HUGE}, "point": [0, 0, 0]}}', "id must be a particle id"),
    (f'{{"type": "drag", "point": [{HUGE}, 0, 0]}}', "finite number"),
    (f'{{"type": "set", "key": "simulation.dt", "value": {HUGE}}}', "finite number"),
    (f'{{"type": "set", "key": "simulation.dt", "value": -{HUGE}}}', "finite number"),
    ('{"type": "set", "key": "forces.0.k", "value": 1e999}', "finite number"),
    ("[" * 2000 + "]" * 2000, "nested too deep"),
    ('[{"":' * 580 + "1" + "}]" * 580, "nested too deep"),  # 1,160 deep in 4,061 bytes
    ('{"type": 5}', 'with a "type"'),
    ('{"type": ["pause"]}', 'with a "type"'),
    ('{"type": "grab", "id": "0", "point": null}', "id must be a particle id"),
    ('{"type": "grab", "id": 0, "point": {"x": 1}}', "list of 3 numbers"),
    ('{"type": "include", "velocities": 1, "speed": true, "attributes": []}', "true or false"),
    ('{"type": "include", "velocities": false, "speed": true, "attributes": "age"}', "a list"),
    (
        '{"type": "include", "velocities": false, "speed": true, "attributes": ["Age"]}',
        "not an attribute name",
    ),
    (
        '{"type": "include", "velocities": false, "speed": true, "attributes": ["a", "a"]}',
        "named twice",
    ),
    (
        '{"type": "include", "velocities": false, "speed": true, "attributes": '
        + json.dumps(["a" + str(i) for i in range(17)])
        + "}",
        "at most 16",
    ),
    ('{"type": "set", "key": ["a"], "value": {}}', "unknown parameter"),
    ('{"type": "set", "key": {"a": [[[]]]}, "value": 1}', "unknown parameter"),
    ('{"type": "set", "key": "simulation.integrator", "value": {"a": 1}}', "expected one of"),
    ('{"type": "\\ud800"}', "unknown command type"),
    ("null", 'with a "type"'),
    ('"pause"', 'with a "type"'),
    ("", "not JSON"),
]


def _hostile_id(case):
    return case[0][:30]


@pytest.mark.parametrize("message,why", HOSTILE, ids=[_hostile_id(c) for c in HOSTILE])
def test_a_hostile_command_gets_only_a_command_error(message, why):
    params = vsession.live_session_for_scene(motes.Scene.from_toml(FIELD)).params
    with pytest.raises(CommandError, match=why.replace("[", r"\[")):
        parse_command(message, 3, params)


@pytest.mark.parametrize("message,why", HOSTILE, ids=[_hostile_id(c) for c in HOSTILE])
def test_a_hostile_websocket_message_is_answered_and_the_connection_kept(live_server, message, why):
    with ws_connect(live_server) as ws:
        assert next_text(ws)["type"] == "state"
        ws.send(message)
        reply = next_text(ws)
        assert reply["type"] == "error" and why in reply["message"], reply
        assert len(reply["message"]) < 200
        ws.send(json.dumps({"type": "pause"}))
        assert next_text(ws) == {"type": "state", "running": False}, "the connection was kept"
    no_tracebacks(live_server)


@pytest.mark.parametrize("data", [b"\xff\xfe", b'{"type": "pause\xc3"}', b"\xed\xa0\x80"])
def test_a_text_message_that_is_not_utf8_is_answered_and_the_connection_kept(live_server, data):
    with ws_connect(live_server) as ws:
        assert next_text(ws)["type"] == "state"
        ws.send(data, text=True)  # a Text frame of bytes that are not UTF-8
        reply = next_text(ws)
        assert reply == {"type": "error", "message": "command is not UTF-8 text"}
        ws.send(json.dumps({"type": "pause"}))
        assert next_text(ws) == {"type": "state", "running": False}
    no_tracebacks(live_server)


def test_random_messages_get_a_command_error_or_a_command():
    hypothesis = pytest.importorskip("hypothesis")
    st = hypothesis.strategies
    params = vsession.live_session_for_scene(motes.Scene.from_toml(FIELD)).params
    keys = [*params, "type", "id", "point", "key", "value", "attributes", "speed"]
    json_values = st.recursive(
        st.none()
        | st.booleans()
        | st.integers(min_value=-(10**500), max_value=10**500)
        | st.floats(allow_nan=True, allow_infinity=True)
        | st.sampled_from(["play", "pause", "grab", "drag", "set", "include", "age", *params])
        | st.text(max_size=20),
        lambda inner: (
            st.lists(inner, max_size=4) | st.dictionaries(st.sampled_from(keys), inner, max_size=4)
        ),
        max_leaves=20,
    )
    commands = st.fixed_dictionaries(
        {"type": st.sampled_from(["play", "grab", "drag", "set", "step", "include"])},
        optional={
            k: json_values
            for k in ("id", "point", "key", "value", "velocities", "speed", "attributes")
        },
    )

    def text_of(x):
        try:
            return json.dumps(x)
        except ValueError:
            return "{"

    messages = (
        st.text(max_size=200)
        | st.binary(max_size=50).map(lambda b: b.decode("utf-8", "surrogateescape"))
        | json_values.map(text_of)
        | commands.map(text_of)
    )

    @hypothesis.settings(max_examples=400, deadline=None, derandomize=True, database=None)
    @hypothesis.given(messages)
    def check(raw):
        try:
            c = parse_command(raw, 3, params)
        except CommandError as e:
            assert str(e) and len(str(e)) < 300
        else:
            assert c["type"] in {
                "play",
                "pause",
                "step",
                "reset",
                "release",
                "grab",
                "drag",
                "set",
                "include",
            }

    check()


# -- listening beyond this machine, the log, given tokens ---------------------------


def test_listening_on_every_interface_lets_any_host_in_but_needs_the_token_and_own_origin(
    field_bake,
):
    # the app as a server on 0.0.0.0 has it, driven in-process (no port opened)
    import asyncio

    from motes.viewer.guard import allowed_hosts

    assert allowed_hosts("0.0.0.0", 8000) is None and allowed_hosts("::", 8000) is None
    token = "t" * 43
    app = vserver.make_app(vsession.BakeSession(field_bake), token=token, hosts=None, port=8000)

    async def statuses():
        transport = httpx.ASGITransport(app=app)
        base = "http://lab-machine.example:8000"
        async with httpx.AsyncClient(transport=transport, base_url=base) as client:
            with_token = {"token": token}
            return [
                (await client.get("/api/info", params=with_token)).status_code,
                (await client.get("/api/info")).status_code,
                (
                    await client.get(
                        "/api/info", params=with_token, headers={"Origin": "http://evil.example"}
                    )
                ).status_code,
                (
                    await client.get("/api/info", params=with_token, headers={"Origin": base})
                ).status_code,
            ]

    assert asyncio.run(statuses()) == [200, 403, 403, 200]


def test_a_page_refused_in_a_loop_gets_one_log_line_a_second(bake_server):
    start = time.monotonic()
    with httpx.Client(base_url=f"http://127.0.0.1:{bake_server.port}", timeout=10) as client:
        for _ in range(50):
            assert client.get("/api/info").status_code == 403
        elapsed = time.monotonic() - start
        time.sleep(1.1)
        assert client.get("/api/info").status_code == 403
    lines = [r.getMessage() for r in bake_server.records.records if r.name == "motes.viewer"]
    assert 2 <= len(lines) <= elapsed + 2, (elapsed, lines)
    # every refusal is counted: a line for each, or in the next line's count
    left_out = [int(m.group(1)) for m in map(re.compile(r"and (\d+) more").search, lines) if m]
    assert len(lines) + sum(left_out) == 51, lines


def test_a_refused_path_cannot_write_lines_of_its_own_into_the_log(bake_server):
    http(bake_server, "/api/%0Amotes view: serving http://evil.example/", token=False)
    (line,) = [r.getMessage() for r in bake_server.records.records if r.name == "motes.viewer"]
    assert "\n" not in line and "\\n" in line


@pytest.mark.parametrize("token", ["", "short", "x" * 15, "a b" * 10, "é" * 20, "a&b=c" * 5])
def test_a_token_given_to_the_server_must_be_long_and_url_safe(field_bake, token):
    with pytest.raises(motes.InputError, match="at least 16 characters"):
        vserver.Server(vsession.BakeSession(field_bake), token=token)
