"""The viewer: its server (formats, commands, routes, WebSocket) and, end to
end, Debian's headless Chromium driven by Playwright against a real server."""

from __future__ import annotations

import http.client
import json
import math
import os
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from websockets.sync.client import connect

import motes
from motes.viewer import protocol
from motes.viewer import server as vserver
from motes.viewer import session as vsession
from motes.viewer.protocol import CommandError, parse_command

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("MOTES_CHROMIUM", "/usr/bin/chromium")
BROWSER_ARGS = vserver.CHROMIUM_ARGS
BACKGROUND = (0x15, 0x17, 0x1C)

pytestmark = pytest.mark.skipif(
    not (ROOT / "python" / "motes" / "_web" / "index.html").exists(),
    reason="the viewer's page is not built (npm ci && npm run build in web/)",
)

FIELD = """
title = "a field of particles"
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
duration = 1.0
fps = 30
[[particles]]
name = "field"
shape = "grid"
origin = [-0.5, 0.0, -0.5]
counts = [6, 1, 6]
spacing = 0.2
mass = 0.1
particle_radius = 0.03
[[forces]]
type = "drag"
k = 0.5
[[colliders]]
type = "plane"
point = [0, -0.5, 0]
normal = [0, 1, 0]
"""


@pytest.fixture(scope="module")
def cloth_bake(tmp_path_factory):
    text = (ROOT / "scenes" / "cloth.toml").read_text()
    text = text.replace("counts = [48, 1, 48]", "counts = [16, 1, 16]").replace(
        "indices = [0, 47]", "indices = [0, 15]"
    )
    text = text.replace("spacing = 0.02", "spacing = 0.06").replace(
        "duration = 3.0", "duration = 1.0"
    )
    return motes.bake(motes.Scene.from_toml(text), tmp_path_factory.mktemp("view") / "cloth.bake")


@pytest.fixture
def bake_server(cloth_bake):
    server = vserver.Server(vsession.BakeSession(cloth_bake)).start()
    yield server
    server.stop()


@pytest.fixture
def live_server():
    scene = motes.Scene.from_toml(FIELD, source="field.toml")
    server = vserver.Server(vsession.live_session_for_scene(scene)).start()
    yield server
    server.stop()


# -- formats -------------------------------------------------------------------


def test_frame_bytes_follow_the_documented_layout():
    x = np.arange(12, dtype=np.float64).reshape(4, 3) / 7
    v = -x
    data = protocol.frame_bytes(5, 0.25, x, v)
    magic, version, index, n, dim, flags, t, k, zero = struct.unpack_from("<4sIIIIIdII", data)
    assert (magic, version, index, n, dim, flags, t, k, zero) == (
        b"MOTF",
        2,
        5,
        4,
        3,
        1,
        0.25,
        0,
        0,
    )
    body = np.frombuffer(data, dtype="<f4", offset=40)
    assert np.array_equal(body[:12], x.ravel().astype(np.float32))
    assert np.array_equal(body[12:], v.ravel().astype(np.float32))
    assert len(protocol.frame_bytes(0, 0.0, x[:, :2], None)) == 40 + 4 * 8


def test_topology_bytes_carry_the_ids_of_the_ends():
    data = protocol.topology_bytes(np.array([[0, 1], [3, 2**40 + 4]], dtype=np.uint64))
    assert struct.unpack_from("<4sIII", data) == (b"MOTT", 2, 2, 0)
    assert np.frombuffer(data, dtype="<u8", offset=16).tolist() == [0, 1, 3, 2**40 + 4]
    assert len(data) == 16 + 2 * 16


# -- commands ------------------------------------------------------------------

PARAMS = {
    "forces.0.k": {"kind": "number", "label": "drag: k", "min": 0.0, "max": 10.0},
    "simulation.dt": {"kind": "number", "label": "dt", "min": 1e-7, "max": 0.1, "positive": True},
    "simulation.integrator": {
        "kind": "choice",
        "label": "integrator",
        "choices": ["rk4", "verlet"],
    },
    "forces.1.g": {"kind": "vector", "label": "g"},
}


def cmd(m):
    return parse_command(m if isinstance(m, (str, bytes)) else json.dumps(m), 3, PARAMS)


def test_valid_commands_pass():
    assert cmd({"type": "pause"}) == {"type": "pause"}
    assert cmd({"type": "grab", "id": 2**53 - 1, "point": [0, 1, 2.5]}) == {
        "type": "grab",
        "id": 2**53 - 1,
        "point": [0.0, 1.0, 2.5],
    }
    assert cmd({"type": "set", "key": "forces.0.k", "value": 2})["value"] == 2.0
    assert cmd({"type": "set", "key": "simulation.integrator", "value": "rk4"})["value"] == "rk4"
    assert cmd({"type": "set", "key": "forces.1.g", "value": [0, -1, 0]})["value"] == [
        0.0,
        -1.0,
        0.0,
    ]


@pytest.mark.parametrize(
    "message,why",
    [
        ("x" * 5000, "longer than"),
        ("{not json", "not JSON"),
        ("[1, 2]", "JSON object"),
        (b"\x00\x01", "not binary"),
        ({"type": "explode"}, "unknown command type"),
        ({"type": "pause", "now": True}, "unknown field"),
        ({"type": "grab", "point": [0, 0, 0]}, "missing field 'id'"),
        ({"type": "grab", "id": 2**53, "point": [0, 0, 0]}, "an integer in [0, 2"),
        ({"type": "grab", "id": -1, "point": [0, 0, 0]}, "particle id"),
        ({"type": "grab", "id": True, "point": [0, 0, 0]}, "particle id"),
        ({"type": "grab", "id": 1.5, "point": [0, 0, 0]}, "particle id"),
        ({"type": "grab", "particle": 1, "point": [0, 0, 0]}, "unknown field 'particle'"),
        ({"type": "drag", "point": [0, 0]}, "list of 3 numbers"),
        ({"type": "drag", "point": [0, "a", 0]}, "finite number"),
        ('{"type": "drag", "point": [0, NaN, 0]}', "finite number"),
        ({"type": "set", "key": "forces.7.k", "value": 1}, "unknown parameter"),
        ({"type": "set", "key": "forces.0.k", "value": -1}, "must be in [0.0, 10.0]"),
        ({"type": "set", "key": "forces.0.k", "value": "1"}, "finite number"),
        ({"type": "set", "key": "simulation.dt", "value": 0}, "must be in"),
        ({"type": "set", "key": "simulation.integrator", "value": "magic"}, "expected one of"),
    ],
)
def test_malformed_commands_are_refused_with_a_reason(message, why):
    with pytest.raises(
        CommandError, match=why.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")
    ):
        cmd(message)


# -- routes --------------------------------------------------------------------


def _get(server, path):
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    # sent as written: no client-side clean-up of ../; the token in a header
    conn.request("GET", path, headers={"Authorization": f"token {server.token}"})
    r = conn.getresponse()
    body = r.read()
    conn.close()
    return r.status, body


@pytest.mark.smoke
def test_bake_routes_serve_info_topology_and_frames(bake_server, cloth_bake):
    status, body = _get(bake_server, "/api/info")
    info = json.loads(body)
    assert status == 200 and info["mode"] == "bake" and info["frames"] == len(cloth_bake)
    assert info["colliders"][0]["normal"] == [0.0, 1.0, 0.0]
    status, body = _get(bake_server, "/api/topology")
    assert struct.unpack_from("<4sIII", body)[2] == len(cloth_bake.springs)
    status, body = _get(bake_server, "/api/frames/7")
    assert status == 200
    x = np.frombuffer(body, dtype="<f4", offset=40, count=cloth_bake.n * 3).reshape(-1, 3)
    assert np.array_equal(x, cloth_bake[7].positions.astype(np.float32))
    assert _get(bake_server, f"/api/frames/{len(cloth_bake)}")[0] == 404
    assert _get(bake_server, "/")[0] == 200


@pytest.mark.parametrize(
    "path",
    [
        "/../manifest.json",
        "/assets/../../_bake.py",
        "/assets/../../../pyproject.toml",
        "/assets/%2e%2e/%2e%2e/_bake.py",
        "/assets/..%2f..%2f_bake.py",
        "/etc/passwd",
        "/assets//etc/passwd",
        "/api/frames/-1",
        "/api/frames/../../manifest.json",
    ],
)
def test_paths_out_of_the_page_get_404(bake_server, path):
    status, body = _get(bake_server, path)
    assert status == 404, (path, body[:80])


def test_websocket_survives_malformed_messages_and_applies_valid_ones(live_server):
    url = live_server.ws_url
    session = live_server.session
    with connect(url, max_size=None) as ws:
        assert json.loads(ws.recv(timeout=10)) == {"type": "state", "running": True}
        frame = ws.recv(timeout=10)
        assert isinstance(frame, bytes) and frame[:4] == b"MOTF"
        for bad in ["garbage", '{"type": "explode"}', "[]", b"\x00binary", "x" * 20000]:
            ws.send(bad)
            while isinstance(reply := ws.recv(timeout=10), bytes):
                pass  # frames keep coming meanwhile
            assert json.loads(reply)["type"] == "error"
        ws.send(json.dumps({"type": "set", "key": "forces.0.k", "value": 2.5}))
        ws.send(json.dumps({"type": "pause"}))
        session.wait_idle()
        assert session.params["forces.0.k"]["value"] == 2.5
        assert session.scene.model.forces[0].k == 2.5
        assert session.running is False
    assert _get(live_server, "/api/info")[0] == 200, "still serving"


def test_mouse_spring_over_the_websocket_pulls_the_particle(live_server):
    url = live_server.ws_url
    session = live_server.session
    i = 14
    x0 = session.positions()[i].copy()
    target = (x0 + [0.3, 0.4, 0.0]).tolist()
    with connect(url, max_size=None) as ws:
        ws.send(json.dumps({"type": "grab", "id": i, "point": x0.tolist()}))
        ws.send(json.dumps({"type": "drag", "point": target}))
        time.sleep(1.5)
        near = np.linalg.norm(session.positions()[i] - target)
        assert near < 0.1, f"particle {i} is {near:.3f} m from the cursor point"
        others = np.delete(session.positions(), i, axis=0)
        assert np.abs(others - np.delete(session.initial[0], i, axis=0)).max() < 1e-9
        ws.send(json.dumps({"type": "release"}))
        session.wait_idle()
        assert session.mouse is None and session.system.n_forces == 1


# -- the browser ---------------------------------------------------------------


@pytest.fixture(scope="module")
def playwright():
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def browser(playwright):
    b = playwright.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS, headless=True)
    yield b
    b.close()


def _open(browser, url):
    page = browser.new_page(viewport={"width": 800, "height": 600})
    page.goto(url)
    page.wait_for_function("window.__motes && window.__motes.ready", timeout=30_000)
    return page


def _pixels(page):
    from io import BytesIO

    from PIL import Image

    shot = page.locator("#view").screenshot()
    return np.asarray(Image.open(BytesIO(shot)).convert("RGB")).astype(int)


@pytest.mark.browser
def test_a_bake_loads_and_shows_particles(browser, bake_server, cloth_bake):
    page = _open(browser, bake_server.url)
    img = _pixels(page)
    differs = np.abs(img - BACKGROUND).sum(axis=2) > 30
    assert differs.mean() > 0.01, "something besides the background is drawn"
    # where particles are projected, pixels differ from the background
    hits = 0
    for i in range(0, cloth_bake.n, 17):
        s = page.evaluate(f"__motes.screen({i})")
        x, y = int(round(s[0])), int(round(s[1]))
        if 0 <= x < img.shape[1] and 0 <= y < img.shape[0]:
            hits += differs[max(0, y - 1) : y + 2, max(0, x - 1) : x + 2].any()
    assert hits >= 10
    assert "frame 0 / " in page.text_content("#readout")
    page.close()


@pytest.mark.browser
def test_scrubbing_changes_the_frame_shown(browser, bake_server, cloth_bake):
    page = _open(browser, bake_server.url)
    before = _pixels(page)
    last = len(cloth_bake) - 1
    page.evaluate(
        "(i) => { const t = document.getElementById('timeline'); t.value = String(i);"
        " t.dispatchEvent(new Event('input')); }",
        last,
    )
    page.wait_for_function(f"__motes.frameIndex === {last}", timeout=20_000)
    assert page.evaluate("__motes.time") == pytest.approx(cloth_bake.times[last], abs=1e-9)
    time.sleep(0.3)
    after = _pixels(page)
    assert np.abs(after - before).sum(axis=2).astype(bool).mean() > 0.005, "the picture changed"
    assert f"frame {last} / {last}" in page.text_content("#readout")
    page.close()


@pytest.mark.browser
def test_live_drag_moves_the_particle_toward_the_cursor(browser, live_server):
    session = live_server.session
    page = _open(browser, live_server.url)
    i = 21
    sx, sy = page.evaluate(f"__motes.screen({i})")
    box = page.locator("#view").bounding_box()
    start = session.positions()[i].copy()
    page.mouse.move(box["x"] + sx, box["y"] + sy)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(box["x"] + sx + 12 * k, box["y"] + sy - 6 * k)
        time.sleep(0.05)
    deadline = time.monotonic() + 10
    while session.grabbed is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session.grabbed == i, "the click grabbed the particle under the cursor"
    time.sleep(1.5)
    target = np.array(session._mouse_point)
    now = session.positions()[i]
    assert np.linalg.norm(now - target) < 0.5 * np.linalg.norm(start - target), (
        "pulled toward the cursor"
    )
    # on screen, the particle went right and up, as the cursor did
    nx, ny = page.evaluate(f"__motes.screen({i})")
    assert nx > sx + 40 and ny < sy - 20
    page.mouse.up()
    deadline = time.monotonic() + 10
    while session.mouse is not None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session.mouse is None, "released"
    page.close()


@pytest.mark.browser
def test_a_malformed_message_from_the_page_leaves_the_server_running(browser, live_server):
    page = _open(browser, live_server.url)
    reply = page.evaluate(
        """() => new Promise((resolve) => {
            const ws = new WebSocket(
              new URL('ws' + location.search, location.href).href.replace('http', 'ws'));
            ws.onopen = () => ws.send('{"type": "grab", "id": 1e99, "point": "here"}');
            ws.onmessage = (e) => {
              if (typeof e.data === 'string') {
                const m = JSON.parse(e.data);
                if (m.type === 'error') { ws.close(); resolve(m.message); }
              }
            };
        })"""
    )
    assert "grab: id must be a particle id" in reply
    frame = page.evaluate("__motes.frameIndex")
    page.wait_for_function(f"__motes.frameIndex > {frame}", timeout=10_000)
    assert _get(live_server, "/api/info")[0] == 200
    page.close()


@pytest.mark.browser
def test_without_webgl2_the_page_says_so(playwright, bake_server):
    b = playwright.chromium.launch(
        executable_path=CHROMIUM, args=[*BROWSER_ARGS, "--disable-webgl"], headless=True
    )
    page = b.new_page()
    page.goto(bake_server.url)
    page.wait_for_selector("#nowebgl:not([hidden])", timeout=20_000)
    assert "needs WebGL2" in page.text_content("#nowebgl")
    b.close()


def test_motes_view_cli_serves_a_bake_and_refuses_a_scene_without_live(tmp_path, cloth_bake):
    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", "view", str(cloth_bake.path), "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        assert line.startswith("motes view: serving http://127.0.0.1:")
        port = int(line.split("127.0.0.1:")[1].split("/")[0])
        token = line.split("?token=")[1].split()[0]
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", f"/api/info?token={token}")
        assert json.loads(conn.getresponse().read())["mode"] == "bake"
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "motes",
            "view",
            str(ROOT / "scenes" / "chain.toml"),
            "--no-browser",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "--live" in r.stderr
    r = subprocess.run(
        [sys.executable, "-m", "motes", "view", str(tmp_path / "none"), "--no-browser"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "no such bake folder" in r.stderr


def test_motes_view_stops_on_sigint_even_when_started_with_sigint_ignored(cloth_bake):
    # a shell without job control starts background commands with SIGINT
    # ignored (CI scripts, `motes view ... &`); the server must still stop
    # on Ctrl-C / `kill -INT`, as it does on SIGTERM
    import signal

    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", "view", str(cloth_bake.path), "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        assert line.startswith("motes view: serving http://127.0.0.1:")
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=20)


def test_motes_view_live_applies_set_to_the_session(tmp_path):
    chain = ROOT / "scenes" / "chain.toml"
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "motes", "view", str(chain), "--live", "--no-browser"),
            *("--set", "springs[0].stiffness=900", "--set", "particles.chain.count=11"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        assert line.startswith("motes view: serving http://127.0.0.1:"), line
        port = int(line.split("127.0.0.1:")[1].split("/")[0])
        token = line.split("?token=")[1].split()[0]
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", f"/api/info?token={token}")
        info = json.loads(conn.getresponse().read())
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
    assert "Traceback" not in err
    # the session runs the scene with the keys replaced: 11 particles (the
    # file has 21), joined by 10 springs of the stiffness given
    assert info["mode"] == "live" and info["n"] == 11 and info["springs"] == 10
    stiffness = {p["key"]: p["value"] for p in info["parameters"]}["springs.0.stiffness"]
    assert stiffness == 900.0
    # a key the scene cannot take, and --set on a bake: exit 2, saying why
    r = subprocess.run(
        [sys.executable, "-m", "motes", "view", str(chain), "--live", "--no-browser",
         "--set", "springs[0].stiffness=-1"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2 and "springs[0].stiffness" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    r = subprocess.run(
        [sys.executable, "-m", "motes", "view", str(tmp_path), "--no-browser",
         "--set", "springs[0].stiffness=900"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2 and "--live" in r.stderr, r.stderr


def test_view_warns_when_listening_beyond_this_machine(capsys):
    vserver._warn_host("0.0.0.0")
    assert "warning: listening on 0.0.0.0" in capsys.readouterr().err
    vserver._warn_host("127.0.0.1")
    assert capsys.readouterr().err == ""


@pytest.mark.browser
def test_view_of_a_particle_system_returns_when_the_page_closes(browser, monkeypatch):
    import threading

    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[0.0, 1.0], [0.5, 1.0]], velocities=[[0.1, 0.0], [0.0, 0.0]])
    ps.add_force(motes.Gravity(g=(0, -1)))
    started = []
    real_server = vserver.Server

    def spy(*args, **kwargs):
        server = real_server(*args, **kwargs)
        started.append(server)
        return server

    monkeypatch.setattr(vserver, "Server", spy)
    done = threading.Event()
    thread = threading.Thread(
        target=lambda: (motes.view(ps, open_browser=False), done.set()), daemon=True
    )
    thread.start()
    deadline = time.monotonic() + 20
    while not (started and started[0].server.started) and time.monotonic() < deadline:
        time.sleep(0.05)
    page = _open(browser, started[0].url)
    assert page.evaluate("__motes.mode") == "live"
    assert not done.is_set(), "view blocks while the page is open"
    page.close()
    assert done.wait(20), "view returned after the page closed"
    assert ps.time > 0 and math.isfinite(ps.positions.sum()), "the system was advanced in place"


@pytest.mark.browser
def test_the_parameter_panel_changes_the_running_simulation(browser, live_server):
    session = live_server.session
    page = _open(browser, live_server.url)
    box = page.locator('#params input[data-key="forces.0.k"]')
    assert box.input_value() == "0.5"
    box.fill("1.25")
    box.dispatch_event("change")
    deadline = time.monotonic() + 10
    while session.scene.model.forces[0].k != 1.25 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session.scene.model.forces[0].k == 1.25, "the drag of the running scene changed"
    # a value out of range comes back as a message on the page
    box.fill("-3")
    box.dispatch_event("change")
    page.wait_for_function("__motes.error.includes('must be in')", timeout=10_000)
    assert session.scene.model.forces[0].k == 1.25
    page.close()


@pytest.mark.browser
def test_the_page_without_the_token_is_refused_with_a_reason(browser, bake_server):
    page = browser.new_page()
    response = page.goto(bake_server.base_url)
    assert response is not None and response.status == 403
    assert "open the URL that motes view printed" in page.text_content("body")
    page.close()


@pytest.mark.browser
def test_after_the_first_load_the_cookie_carries_the_token_for_page_worker_and_socket(
    browser, live_server
):
    context = browser.new_context(viewport={"width": 800, "height": 600})
    page = context.new_page()
    page.goto(live_server.url)
    page.wait_for_function("window.__motes && window.__motes.ready", timeout=30_000)
    # reloaded at / without ?token=: scripts, worker and WebSocket by the cookie
    page.goto(live_server.base_url)
    page.wait_for_function("window.__motes && window.__motes.ready", timeout=30_000)
    frame = page.evaluate("__motes.frameIndex")
    page.wait_for_function(f"__motes.frameIndex > {frame}", timeout=10_000)
    # another browser (no cookie) with a wrong token gets nothing
    other = browser.new_page()
    response = other.goto(live_server.base_url + "?token=wrong")
    assert response is not None and response.status == 403
    other.close()
    context.close()


# -- the colliders' shapes -------------------------------------------------------

SHAPES = """
title = "shapes among particles"
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
duration = 1.0
fps = 30
[[particles]]
name = "corners"
shape = "grid"
origin = [-1.5, -0.5, -1.5]
counts = [2, 2, 2]
spacing = 3.0
mass = 0.1
[[forces]]
type = "drag"
k = 0.5
"""

SHAPE_COLLIDERS = """
[[colliders]]
type = "sphere"
center = [-0.8, 0.4, 0.0]
radius = 0.5
[[colliders]]
type = "box"
center = [0.8, 0.0, 0.0]
half_extents = [0.4, 0.3, 0.5]
rotation = [0.9238795325112867, 0.0, 0.3826834323650898, 0.0]
[[colliders]]
type = "capsule"
a = [-0.8, -0.9, 0.0]
b = [0.8, -0.9, 0.0]
radius = 0.2
[[colliders]]
type = "cylinder"
a = [0.0, 0.6, -0.5]
b = [0.0, 1.2, -0.5]
radius = 0.25
[[colliders]]
type = "triangle_mesh"
vertices = [[-1.2, -1.4, -0.6], [-0.4, -1.4, -0.6], [-0.8, -0.7, -0.6], [-0.8, -1.1, 0.2]]
triangles = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]]
"""


def test_the_page_is_sent_each_collider_s_type_and_geometry_as_the_scene_gives_it():
    import tomllib

    scene = motes.Scene.from_toml(SHAPES + SHAPE_COLLIDERS)
    sent = vsession._colliders_of(scene)
    given = tomllib.loads(SHAPE_COLLIDERS)["colliders"]
    assert [c["type"] for c in sent] == [c["type"] for c in given]
    for s, g in zip(sent, given, strict=True):
        for key, value in g.items():
            assert np.array_equal(np.asarray(s[key]), np.asarray(value)), (s["type"], key)
        # nothing of the response: the page draws only the shape
        assert not {"restitution", "friction", "response"} & set(s)


@pytest.mark.browser
def test_spheres_boxes_capsules_cylinders_and_meshes_are_drawn(browser):
    def shot(text):
        server = vserver.Server(
            vsession.live_session_for_scene(motes.Scene.from_toml(text, source="shapes.toml"))
        ).start()
        try:
            page = _open(browser, server.url)
            drawn = page.evaluate("__motes.colliders")
            img = _pixels(page)
            page.close()
            return drawn, img
        finally:
            server.stop()

    drawn, with_shapes = shot(SHAPES + SHAPE_COLLIDERS)
    assert drawn == ["sphere", "box", "capsule", "cylinder", "triangle_mesh"]
    none, without = shot(SHAPES)
    assert none == []
    # the same particles and camera: what differs is the shapes, drawn in
    # the colliders' blue over a good part of the view
    differs = np.abs(with_shapes - without).sum(axis=2) > 30
    assert differs.mean() > 0.03, differs.mean()
    blue = with_shapes[differs]
    assert (blue[:, 2] > blue[:, 0]).mean() > 0.9
