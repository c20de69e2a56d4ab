"""The viewer as artists use it: the camera (frame all, follow, the ground
grid and scale bar, pinned particles marked), the timeline and its keys,
hovering a particle, live sessions that wait for their first page, the
mouse spring on cloth, parameter sliders, the drawing of springs and the
legend, screenshots and recordings. End to end through Debian's Chromium
(marker ``browser``), plus the arithmetic on the server's side."""

from __future__ import annotations

import json
import time
from io import BytesIO
from pathlib import Path

import numpy as np
import pytest
from test_viewer import BROWSER_ARGS, CHROMIUM, FIELD, ROOT
from websockets.sync.client import connect

import motes
from motes.viewer import server as vserver
from motes.viewer import session as vsession

pytestmark = pytest.mark.skipif(
    not (ROOT / "python" / "motes" / "_web" / "index.html").exists(),
    reason="the viewer's page is not built (npm ci && npm run build in web/)",
)


def small_cloth(gravity: bool = True) -> str:
    """The cloth scene, 16 × 16 particles 6 cm apart (the same springs and masses)."""
    text = (ROOT / "scenes" / "cloth.toml").read_text()
    text = text.replace("counts = [48, 1, 48]", "counts = [16, 1, 16]").replace(
        "indices = [0, 47]", "indices = [0, 15]"
    )
    text = text.replace("spacing = 0.02", "spacing = 0.06").replace(
        "duration = 3.0", "duration = 1.0"
    )
    if not gravity:
        text = text.replace("g = [0.0, -9.81, 0.0]", "g = [0.0, 0.0, 0.0]")
    return text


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


@pytest.fixture(scope="module")
def cloth_bake(tmp_path_factory):
    return motes.bake(
        motes.Scene.from_toml(small_cloth()), tmp_path_factory.mktemp("art") / "cloth.bake"
    )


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


def _open(browser, url, wait_ready=True):
    page = browser.new_page(viewport={"width": 800, "height": 600})
    page.goto(url)
    if wait_ready:
        page.wait_for_function("window.__motes && window.__motes.ready", timeout=30_000)
    return page


ON_SCREEN = """(n) => {
  const r = document.getElementById('view').getBoundingClientRect();
  let inside = 0;
  for (let i = 0; i < n; i++) {
    const s = __motes.screen(i);
    if (s && s[0] >= 0 && s[0] <= r.width && s[1] >= 0 && s[1] <= r.height) inside++;
  }
  return inside;
}"""


def _wait(predicate, timeout=10.0, what="the condition"):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


# -- the camera ------------------------------------------------------------------


@pytest.mark.browser
def test_frame_all_brings_every_particle_back_into_view(browser, bake_server, cloth_bake):
    page = _open(browser, bake_server.url)
    n = cloth_bake.n
    assert page.evaluate(ON_SCREEN, n) == n, "the first frame is framed"
    # the user zooms far in: most of the cloth leaves the window
    page.mouse.move(400, 300)
    for _ in range(12):
        page.mouse.wheel(0, -400)
        time.sleep(0.03)
    _wait(
        lambda: page.evaluate(ON_SCREEN, n) < 0.8 * n,
        what=f"the zoom ({page.evaluate(ON_SCREEN, n)} on screen)",
    )
    page.keyboard.press("f")
    _wait(lambda: page.evaluate(ON_SCREEN, n) == n, what="F to frame every particle")
    # again with the button, on the last frame (the cloth has fallen and swung)
    for _ in range(12):
        page.mouse.wheel(0, -400)
        time.sleep(0.03)
    page.keyboard.press("End")
    last = len(cloth_bake) - 1
    page.wait_for_function(f"__motes.frameIndex === {last}", timeout=20_000)
    _wait(
        lambda: page.evaluate(ON_SCREEN, n) < 0.8 * n,
        what=f"the zoom ({page.evaluate(ON_SCREEN, n)} on screen)",
    )
    page.click("#frameall")
    _wait(lambda: page.evaluate(ON_SCREEN, n) == n, what="the button to frame every particle")
    assert page.evaluate("__motes.framed") == 2
    page.close()


FALLING = """
title = "a falling cloud"
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
duration = 2.0
fps = 30
[[particles]]
name = "cloud"
shape = "grid"
origin = [-0.1, 0.0, -0.1]
counts = [3, 3, 3]
spacing = 0.1
mass = 0.1
[[forces]]
type = "gravity"
"""


@pytest.mark.browser
def test_follow_keeps_a_falling_cloud_in_view_after_the_user_moved_the_camera(browser, tmp_path):
    bake = motes.bake(motes.Scene.from_toml(FALLING), tmp_path / "falling.bake")
    server = vserver.Server(vsession.BakeSession(bake)).start()
    try:
        page = _open(browser, server.url)
        n = bake.n
        # the user orbits a little: the view no longer widens by itself
        page.mouse.move(400, 300)
        page.mouse.down()
        page.mouse.move(420, 300, steps=4)
        page.mouse.up()
        last = len(bake) - 1  # 2 s: 19.6 m below the start
        page.keyboard.press("End")
        page.wait_for_function(f"__motes.frameIndex === {last}", timeout=20_000)
        time.sleep(0.2)
        assert page.evaluate(ON_SCREEN, n) == 0, "without follow, the cloud fell out of view"
        page.check("#follow")
        page.keyboard.press("Home")
        page.wait_for_function("__motes.frameIndex === 0", timeout=20_000)
        for i in range(1, last + 1, 6):
            page.evaluate(
                "(i) => { const t = document.getElementById('timeline'); t.value = String(i);"
                " t.dispatchEvent(new Event('input')); }",
                i,
            )
            page.wait_for_function(f"__motes.frameIndex === {i}", timeout=20_000)
            time.sleep(0.05)
            assert page.evaluate(ON_SCREEN, n) == n, f"frame {i}: followed"
        page.close()
    finally:
        server.stop()


@pytest.mark.browser
def test_the_ground_grid_scale_bar_and_pinned_marks(browser, bake_server):
    page = _open(browser, bake_server.url)
    cell = page.evaluate("__motes.gridCell")
    mantissa = cell / 10 ** np.floor(np.log10(cell))
    assert min(abs(mantissa - m) for m in (1, 2, 5)) < 1e-9, f"a round cell, {cell} m"
    # the cloth is 0.9 m across: a few cells, not one nor hundreds
    assert 0.9 / 20 < cell < 0.9
    label = page.text_content("#scalebar span")
    metres = page.evaluate("__motes.scaleMetres")
    assert label and metres > 0
    # the bar's length in pixels is its metres at the orbit centre's scale:
    # zooming in twice makes the same bar longer or a shorter length
    width = page.locator("#scalebar i").bounding_box()["width"]
    assert 20 <= width <= 121
    page.mouse.move(400, 300)
    for _ in range(6):
        page.mouse.wheel(0, -300)
        time.sleep(0.03)
    _wait(lambda: page.evaluate("__motes.scaleMetres") < metres, what="the bar to shorten")
    # the two pinned corners are marked (drawn over the cloth, in orange)
    assert page.evaluate("__motes.pinned") == 2
    page.keyboard.press("f")
    time.sleep(0.3)
    from PIL import Image

    img = np.asarray(Image.open(BytesIO(page.locator("#view").screenshot())).convert("RGB"))
    x, y = (int(round(v)) for v in page.evaluate("__motes.screen(0)"))
    ring = img[max(0, y - 8) : y + 9, max(0, x - 8) : x + 9].reshape(-1, 3).astype(int)
    orange = (ring[:, 0] > 200) & (ring[:, 1] > 100) & (ring[:, 1] < 180) & (ring[:, 2] < 80)
    assert orange.sum() >= 8, "an orange ring around the pinned particle"
    page.close()


# -- the timeline and its keys ------------------------------------------------------


@pytest.mark.browser
def test_keys_move_through_the_bake_and_play_it(browser, bake_server, cloth_bake):
    page = _open(browser, bake_server.url)
    last = len(cloth_bake) - 1
    page.keyboard.press("End")
    page.wait_for_function(f"__motes.frameIndex === {last}", timeout=20_000)
    assert page.input_value("#timeline") == str(last)
    page.keyboard.press("ArrowLeft")
    page.wait_for_function(f"__motes.frameIndex === {last - 1}", timeout=20_000)
    page.keyboard.press("Home")
    page.wait_for_function("__motes.frameIndex === 0", timeout=20_000)
    page.keyboard.press("ArrowRight")
    page.keyboard.press("ArrowRight")
    page.wait_for_function("__motes.frameIndex === 2", timeout=20_000)
    assert page.evaluate("__motes.time") == pytest.approx(cloth_bake.times[2], abs=1e-9)
    page.keyboard.press(" ")
    page.wait_for_function("__motes.frameIndex > 4", timeout=20_000)
    assert page.text_content("#play") == "pause"
    page.keyboard.press(" ")
    assert page.text_content("#play") == "play"
    time.sleep(0.3)
    stopped = page.evaluate("__motes.frameIndex")
    time.sleep(0.5)
    assert page.evaluate("__motes.frameIndex") == stopped, "space paused it"
    page.close()


@pytest.mark.browser
def test_the_timeline_carries_time_labels_of_the_bake(browser, bake_server, cloth_bake):
    page = _open(browser, bake_server.url)
    labels = page.locator("#timeticks span").all_text_contents()
    assert labels, "labels under the slider"
    times = [float(t.removesuffix(" s")) for t in labels]
    assert times[0] == 0.0 and times == sorted(times)
    assert times[-1] <= cloth_bake.times[-1] + 1e-9
    assert len(times) >= 2
    # each label stands where its time is along the slider
    box = page.locator("#timeline").bounding_box()
    t1 = cloth_bake.times[-1]
    for span, t in zip(page.locator("#timeticks span").all(), times, strict=True):
        b = span.bounding_box()
        centre = (b["x"] + b["width"] / 2 - box["x"]) / box["width"]
        assert abs(centre - t / t1) < 0.05, f"label {t} s at {centre:.3f} of the slider"
    page.close()


@pytest.mark.browser
def test_the_live_space_key_pauses_and_the_right_arrow_steps(browser, live_server):
    session = live_server.session
    page = _open(browser, live_server.url)
    page.keyboard.press(" ")
    _wait(lambda: session.running is False, what="space to pause")
    frame = session.frame_index
    page.keyboard.press("ArrowRight")
    _wait(lambda: session.frame_index == frame + 1, what="the right arrow to step")
    page.close()


# -- hovering --------------------------------------------------------------------


@pytest.mark.browser
def test_hovering_a_particle_shows_its_index_id_speed_and_attributes(
    browser, bake_server, cloth_bake
):
    page = _open(browser, bake_server.url)
    k = len(cloth_bake) // 2
    page.evaluate(
        "(i) => { const t = document.getElementById('timeline'); t.value = String(i);"
        " t.dispatchEvent(new Event('input')); }",
        k,
    )
    page.wait_for_function(f"__motes.frameIndex === {k}", timeout=20_000)
    page.select_option("#colorby", "x")  # a mode that needs no speeds: hovering asks for them
    box = page.locator("#view").bounding_box()
    i = 200
    sx, sy = page.evaluate(f"__motes.screen({i})")
    page.mouse.move(box["x"] + sx, box["y"] + sy)
    page.wait_for_function(
        "__motes.hover.length >= 2 && !__motes.hover[1].includes('…')", timeout=20_000
    )
    lines = page.evaluate("__motes.hover")
    head = lines[0].split(" · ")
    shown = int(head[0].removeprefix("particle "))
    assert head[1] == f"id {shown}", "ids are the indices in this bake"
    # the particle named is the one under the cursor (within the pick radius)
    px, py = page.evaluate(f"__motes.screen({shown})")
    assert np.hypot(px - sx, py - sy) <= 8.5
    v = cloth_bake[k].velocities[shown]
    speed = float(lines[1].removeprefix("speed ").removesuffix(" m/s"))
    assert speed == pytest.approx(float(np.linalg.norm(v)), rel=2e-3, abs=1e-6)
    assert page.is_visible("#hover")
    assert page.text_content("#hover").startswith(f"particle {shown}")
    page.mouse.move(2, 2)
    page.wait_for_function("__motes.hover.length === 0", timeout=10_000)
    assert not page.is_visible("#hover")
    page.close()


# -- live sessions ------------------------------------------------------------------


def test_a_live_session_waits_at_its_start_for_the_first_page():
    scene = motes.Scene.from_toml(small_cloth(), source="cloth.toml")
    server = vserver.Server(vsession.live_session_for_scene(scene)).start()
    try:
        session = server.session
        x0 = session.positions()
        time.sleep(1.0)
        assert session.frame_index == 0, "nothing ran before anyone watched"
        assert np.array_equal(session.positions(), x0)
        with connect(server.ws_url, max_size=None) as ws:
            ws.recv(timeout=10)
            _wait(lambda: session.frame_index > 3, what="the first page to start it")
    finally:
        server.stop()


@pytest.mark.browser
def test_a_live_page_opened_late_sees_the_cloth_at_its_start(browser):
    scene = motes.Scene.from_toml(small_cloth(), source="cloth.toml")
    server = vserver.Server(vsession.live_session_for_scene(scene)).start()
    try:
        time.sleep(3.0)  # before, the cloth had fallen for 3 s by now
        page = browser.new_page(viewport={"width": 800, "height": 600})
        page.goto(server.url)
        page.wait_for_function("window.__motes && window.__motes.ready", timeout=30_000)
        first = page.evaluate("__motes.time")
        # the page draws a few frames after it connected (the run starts then):
        # far from the 3 s it would have run without waiting
        assert first < 1.5, f"the first frame shown is at t = {first} s"
        page.wait_for_function("__motes.time > 0.3", timeout=20_000)
        page.close()
    finally:
        server.stop()


def test_local_stiffness_is_the_sum_of_the_springs_along_an_axis():
    # three particles on the x axis at the springs' rest lengths: the middle
    # one is held along x by k1 + k2, and not at all across (no tension)
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles([[0.0, 0, 0], [0.5, 0, 0], [1.2, 0, 0]], masses=[1.0, 2.0, 1.0])
    ps.add_force(motes.Springs([[0, 1], [1, 2]], stiffness=[30.0, 70.0]))
    before = ps.positions
    assert vsession.local_stiffness(ps, 1) == pytest.approx(100.0, rel=1e-6)
    assert vsession.local_stiffness(ps, 0) == pytest.approx(30.0, rel=1e-6)
    assert np.array_equal(ps.positions, before), "positions put back bit for bit"
    free = motes.ParticleSystem(dim=2)
    free.add_particles([[0.0, 0.0]])
    free.add_force(motes.Gravity([0.0, -9.81]))
    assert vsession.local_stiffness(free, 0) == pytest.approx(0.0, abs=1e-6)


def test_the_mouse_spring_outweighs_the_springs_and_stays_stable():
    m, K, dt = 1e-3, 1200.0, 2.5e-4
    ks, kd = vsession.mouse_spring_constants(m, K, 1.0, dt)
    assert ks / (ks + K) >= 2 / 3 - 1e-12, "two thirds of the way with the neighbours held"
    assert (ks + K) * dt**2 <= m and kd * dt <= m, "an explicit step stays stable"
    strong, _ = vsession.mouse_spring_constants(m, K, 4.0, dt)
    assert strong > ks, "the strength control stiffens it"
    # a free particle: the old spring, m (2π 1.5 Hz)²
    free, _ = vsession.mouse_spring_constants(0.1, 0.0, 1.0, 1e-3)
    assert free == pytest.approx(0.1 * (2 * np.pi * 1.5) ** 2)
    # beyond what the step takes, it is capped
    capped, _ = vsession.mouse_spring_constants(m, K, 20.0, dt)
    assert (capped + K) * dt**2 <= m * (1 + 1e-12)


def _cloth_pull(url, session, i, offset, seconds=1.0):
    """Grabs particle ``i`` over the WebSocket, drags it ``offset`` (m) away,
    and returns (distance to the cursor point at the grab, after ``seconds``)."""
    with connect(url, max_size=None) as ws:
        session.wait_idle()
        ws.send(json.dumps({"type": "pause"}))
        session.wait_idle()
        x0 = session.positions()[i].copy()
        target = (x0 + offset).tolist()
        ws.send(json.dumps({"type": "grab", "id": i, "point": x0.tolist()}))
        ws.send(json.dumps({"type": "drag", "point": target}))
        session.wait_idle()
        ws.send(json.dumps({"type": "play"}))
        time.sleep(seconds)
        ws.send(json.dumps({"type": "pause"}))
        session.wait_idle()
        return float(np.linalg.norm(x0 - target)), float(
            np.linalg.norm(session.positions()[i] - target)
        )


def test_the_mouse_spring_pulls_a_cloth_particle_half_way_within_a_second():
    scene = motes.Scene.from_toml(small_cloth(), source="cloth.toml")
    server = vserver.Server(vsession.live_session_for_scene(scene)).start()
    try:
        # a particle in the middle of the cloth, pulled 31.6 cm up and aside
        i = 8 * 16 + 8
        start, now = _cloth_pull(server.ws_url, server.session, i, [0.1, 0.3, 0.0])
        assert now <= 0.5 * start, f"{now:.3f} m from the cursor point, {start:.3f} m at the grab"
    finally:
        server.stop()


@pytest.mark.browser
def test_the_mouse_spring_on_a_live_cloth_in_the_browser(browser):
    scene = motes.Scene.from_toml(small_cloth(gravity=False), source="cloth.toml")
    server = vserver.Server(vsession.live_session_for_scene(scene)).start()
    try:
        session = server.session
        page = _open(browser, server.url)
        i = 8 * 16 + 8
        sx, sy = page.evaluate(f"__motes.screen({i})")
        box = page.locator("#view").bounding_box()
        before = session.positions()
        page.mouse.move(box["x"] + sx, box["y"] + sy)
        page.mouse.down()
        page.mouse.move(box["x"] + sx + 60, box["y"] + sy - 60, steps=6)
        _wait(lambda: session.grabbed is not None, what="the grab")
        g = session.grabbed  # the particle under the cursor nearest the camera
        start = before[g]
        _wait(lambda: len(session._mouse_point) == 3, what="the drag")
        time.sleep(1.0)
        target = np.array(session._mouse_point)
        now = session.positions()[g]
        assert np.linalg.norm(now - target) <= 0.5 * np.linalg.norm(start - target)
        page.mouse.up()
        page.close()
    finally:
        server.stop()


@pytest.mark.browser
def test_a_flow_scene_is_not_grabbed(browser):
    scene = motes.Scene.load(ROOT / "scenes" / "flow.toml")
    server = vserver.Server(vsession.live_session_for_scene(scene)).start()
    try:
        session = server.session
        page = _open(browser, server.url)
        assert page.evaluate("__motes.mode") == "live"
        box = page.locator("#view").bounding_box()
        sx, sy = page.evaluate("__motes.screen(0)")
        page.mouse.move(box["x"] + sx, box["y"] + sy)
        page.mouse.down()
        page.mouse.move(box["x"] + sx + 40, box["y"] + sy + 40, steps=4)
        time.sleep(0.5)
        page.mouse.up()
        assert page.evaluate("__motes.grabbed") == -1
        assert session.grabbed is None
        assert page.evaluate("__motes.error") == "", "no error for a grab that cannot be"
        page.close()
    finally:
        server.stop()


@pytest.mark.browser
def test_parameters_have_sliders_and_a_refused_value_goes_back(browser, live_server):
    session = live_server.session
    page = _open(browser, live_server.url)
    slider = page.locator('#params input[data-slider="forces.0.k"]')
    text = page.locator('#params input[data-key="forces.0.k"]')
    assert slider.count() == 1
    # the mouse spring's strength is a parameter with a slider too
    assert page.locator('#params input[data-slider="mouse.strength"]').count() == 1
    hi = session.params["forces.0.k"]["max"]
    assert hi is not None, "drag's k has a range in the panel"
    slider.evaluate(
        "(s) => { s.value = '1000'; s.dispatchEvent(new Event('input'));"
        " s.dispatchEvent(new Event('change')); }"
    )
    _wait(
        lambda: session.scene.model.forces[0].k == pytest.approx(hi, rel=1e-3),
        what="the slider's value",
    )
    text.fill("0.75")
    text.dispatch_event("change")
    _wait(lambda: session.scene.model.forces[0].k == 0.75, what="the typed value")
    page.wait_for_function("__motes.params['forces.0.k'] === 0.75", timeout=10_000)
    text.fill("-3")
    text.dispatch_event("change")
    page.wait_for_function("__motes.error.includes('must be in')", timeout=10_000)
    assert text.input_value() == "0.75", "the refused value went back to the last good one"
    assert session.scene.model.forces[0].k == 0.75
    page.close()


def test_a_refused_set_names_its_key_and_a_taken_one_is_announced(live_server):
    with connect(live_server.ws_url, max_size=None) as ws:
        ws.send(json.dumps({"type": "set", "key": "forces.0.k", "value": -1.0}))
        ws.send(json.dumps({"type": "set", "key": "forces.0.k", "value": 0.25}))
        seen = []
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and len(seen) < 2:
            m = ws.recv(timeout=10)
            if isinstance(m, str):
                d = json.loads(m)
                if d["type"] in ("error", "param"):
                    seen.append(d)
        assert seen[0]["type"] == "error" and seen[0]["key"] == "forces.0.k"
        assert seen[1] == {"type": "param", "key": "forces.0.k", "value": 0.25}


# -- drawing ---------------------------------------------------------------------------


@pytest.mark.browser
def test_springs_are_faint_under_a_colour_map_and_the_legend_hides_stale_labels(
    browser, bake_server
):
    page = _open(browser, bake_server.url)
    page.select_option("#colorby", "speed")
    assert page.evaluate("__motes.springOpacity") < 0.2
    assert page.is_visible("#ticks")
    page.select_option("#colorby", "set")
    # the speed's labels go with its bar (#ticks' display:flex once kept them)
    assert not page.is_visible("#ticks") and not page.is_visible("#bar")
    page.select_option("#colorby", "constant")
    assert page.evaluate("__motes.springOpacity") >= 0.5
    page.close()


@pytest.mark.browser
def test_the_screenshot_button_saves_the_view_as_a_png(browser, bake_server):
    from PIL import Image

    page = _open(browser, bake_server.url)
    with page.expect_download(timeout=20_000) as d:
        page.click("#shot")
    download = d.value
    assert download.suggested_filename.endswith(".png")
    img = Image.open(download.path())
    assert img.size == (800, 600)
    pixels = np.asarray(img.convert("RGB")).astype(int)
    assert (np.abs(pixels - (0x15, 0x17, 0x1C)).sum(axis=2) > 30).mean() > 0.01, "not blank"
    page.close()


@pytest.mark.browser
def test_the_record_button_saves_a_webm(browser, bake_server):
    page = _open(browser, bake_server.url)
    page.click("#play")
    page.click("#record")
    page.wait_for_function("__motes.recording", timeout=5_000)
    time.sleep(1.5)
    with page.expect_download(timeout=20_000) as d:
        page.click("#record")
    download = d.value
    assert download.suggested_filename.endswith(".webm")
    data = Path(download.path()).read_bytes()
    assert data[:4] == b"\x1a\x45\xdf\xa3", "an EBML (WebM) file"
    assert len(data) > 1000
    assert not page.evaluate("__motes.recording")
    page.close()


@pytest.mark.browser
def test_hovering_a_live_particle_shows_its_attributes(browser):
    ps = motes.ParticleSystem(dim=3)
    g = np.linspace(-0.5, 0.5, 4)
    ps.add_particles(np.array([[x, y, 0.0] for x in g for y in g]))
    ps.add_attribute("temperature")
    ps.set_attribute("temperature", 300.0 + 1.5 * np.arange(ps.n))
    ps.add_attribute("tint", [0.0, 0.0, 0.0])
    ps.set_attribute("tint", np.column_stack([np.arange(ps.n), -np.arange(ps.n), np.ones(ps.n)]))
    server = vserver.Server(vsession.LiveSession(ps, fps=30)).start()
    try:
        page = _open(browser, server.url)
        page.select_option("#colorby", "constant")  # nothing asked for: hovering asks
        box = page.locator("#view").bounding_box()
        i = 6
        sx, sy = page.evaluate(f"__motes.screen({i})")
        page.mouse.move(box["x"] + sx, box["y"] + sy)
        page.wait_for_function(
            "__motes.hover.some((l) => l.startsWith('temperature'))", timeout=20_000
        )
        lines = page.evaluate("__motes.hover")
        shown = int(lines[0].split(" · ")[0].removeprefix("particle "))
        assert shown == i, "the particles are well apart: the one under the cursor"
        assert f"temperature {300.0 + 1.5 * i:g}" in lines
        assert f"tint {i}, {-i}, 1" in lines
        assert lines[1] == "speed 0.000 m/s"
        page.close()
    finally:
        server.stop()


def test_collider_objects_give_the_page_what_the_same_scene_colliders_give():
    """Two routes to the page's collider list: a scene's models, and the
    engine's collider objects made from the same keys (what a system built
    in code is given)."""
    import tomllib
    from test_viewer import SHAPE_COLLIDERS, SHAPES

    from motes import _kinds

    scene = motes.Scene.from_toml(
        SHAPES + SHAPE_COLLIDERS + '[[colliders]]\ntype = "plane"\npoint = [0, -2, 0]\n'
        "normal = [0, 1, 0]\n"
    )
    classes = {t: spec["name"] for t, spec in _kinds.by_scene_type("collider").items()}
    objects = []
    for c in tomllib.loads(SHAPE_COLLIDERS)["colliders"] + [
        {"type": "plane", "point": [0, -2, 0], "normal": [0, 1, 0]}
    ]:
        keys = {k: v for k, v in c.items() if k != "type"}
        objects.append(getattr(motes, classes[c["type"]])(**keys))
    assert vsession.colliders_of_kinds(objects) == vsession._colliders_of(scene)
    assert vsession.colliders_of_kinds([motes.Gravity(), object()]) == [], "not colliders"


def test_a_system_built_in_code_shows_the_colliders_it_was_given():
    """``motes.view(ps)`` of a system built in code: the page's collider
    list is taken from ``ps.colliders`` (the objects given, a replaced one
    replaced); it was empty before the system listed them."""
    ball = motes.Sphere(center=(0, 1, 0), radius=0.5)
    ground = motes.Plane(point=(0, 0, 0), normal=(0, 1, 0))
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((2, 3)) + [0, 3, 0], np.zeros((2, 3)))
    ps.add_collider(motes.Box(center=(2, 0, 0), half_extents=(1, 1, 1)))
    ps.add_collider(ground)
    ps.set_collider(0, ball)
    assert ps.colliders == [ball, ground]
    session = vsession.LiveSession(ps)
    # the same list as those colliders written in a scene (the test above)
    assert session.info["colliders"] == vsession.colliders_of_kinds([ball, ground])
    assert [c["type"] for c in session.info["colliders"]] == ["sphere", "plane"]
