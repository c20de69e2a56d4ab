"""Ramps over normalised age (colour and size over life, for drawing):
the numpy evaluator against values worked by hand, bad ramps refused with
their places (Python, scene files, bakes; exit 2), bakes that record them
and give them back, and the page drawing each particle by its age.

Also the loose ends met on the way, each guarded by a test named after it:
an attribute's default kept through a checkpoint, springs added to a live
system drawn, the scene's seed seeding a turbulence without its own.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_viewer_living import _open, _scrub, browser, needs_page  # noqa: F401 (a fixture)

import motes
from motes.bakes.format import seal_header
from motes.bakes.reader import open_bake
from motes.viewer import server as vserver
from motes.viewer import session as vsession

ROOT = Path(__file__).resolve().parent.parent

COLOR = [(0.0, (1.0, 1.0, 0.6)), (0.5, (1.0, 0.5, 0.0)), (1.0, (0.2, 0.0, 0.0))]
SIZE = [(0.25, 1.0), (1.0, 0.0)]

# -- the evaluator -------------------------------------------------------------


def test_a_ramp_is_linear_between_keys_and_holds_its_ends():
    color = motes.Ramp(COLOR, "color")
    size = motes.Ramp(SIZE, "size")
    # worked by hand: a = 0.25 is halfway from key 0 to key 1, a = 0.75
    # halfway from key 1 to key 2; outside the keys the end values hold
    np.testing.assert_allclose(
        color.at([0.0, 0.25, 0.5, 0.75, 1.0, -1.0, 2.0]),
        [
            [1.0, 1.0, 0.6],
            [1.0, 0.75, 0.3],
            [1.0, 0.5, 0.0],
            [0.6, 0.25, 0.0],
            [0.2, 0.0, 0.0],
            [1.0, 1.0, 0.6],
            [0.2, 0.0, 0.0],
        ],
        rtol=0,
        atol=1e-15,
    )
    # 1 - (a - 0.25) / 0.75 between the keys, 1 before the first
    np.testing.assert_allclose(
        size.at([0.0, 0.1, 0.25, 0.4, 0.85, 1.0]),
        [1.0, 1.0, 1.0, 0.8, 0.2, 0.0],
        rtol=0,
        atol=1e-15,
    )
    assert size.at(0.4).shape == () and color.at([[0.1, 0.2]]).shape == (1, 2, 3)
    assert size.rows == [[0.25, 1.0], [1.0, 0.0]]
    assert motes.Ramp.from_rows(color.rows, "color") == color


def test_over_life_is_the_ramp_at_age_over_lifetime_and_immortals_take_its_value_at_0():
    size = motes.Ramp(SIZE, "size")
    ages = [0.0, 1.0, 2.5, 4.0, 9.0, 3.0, 0.0]
    lifetimes = [4.0, 4.0, 4.0, 4.0, 4.0, np.inf, 0.0]
    # a = 0, 0.25, 0.625, 1, 1 (past its lifetime), 0 (immortal), 0/0 -> 0
    np.testing.assert_allclose(
        motes.ramps.normalised_age(ages, lifetimes), [0, 0.25, 0.625, 1, 1, 0, 0]
    )
    np.testing.assert_allclose(
        size.over_life(ages, lifetimes), [1.0, 1.0, 0.5, 0.0, 0.0, 1.0, 1.0], atol=1e-15
    )
    ramps = motes.Ramps(color=COLOR, color_blend="multiply")
    own = np.array([[1.0, 0.2, 0.1], [0.3, 1.0, 0.4]])
    np.testing.assert_allclose(
        ramps.color_of([1.0, 3.0], [4.0, 4.0], own),
        [[1.0 * 1.0, 0.75 * 0.2, 0.3 * 0.1], [0.6 * 0.3, 0.25 * 1.0, 0.0]],
        atol=1e-15,
    )


@pytest.mark.parametrize(
    ("keys", "kind", "message"),
    [
        ([(0.5, 1.0), (0.5, 2.0)], "size", "key 1 position: position 0.5 does not come after"),
        ([(0.6, 1.0), (0.4, 2.0)], "size", "key 1 position: position 0.4 does not come after"),
        ([(-0.1, 1.0)], "size", "key 0 position: position -0.1 is outside [0, 1]"),
        ([(0.0, 1.0), (1.5, 1.0)], "size", "key 1 position: position 1.5 is outside [0, 1]"),
        ([(0.0, (1.0, 0.5))], "color", "key 0 value: is 3 numbers (r, g, b), got shape (2,)"),
        ([(0.0, (1.0, 0.5))], "size", "key 0 value: is one number (the factor)"),
        ([(0.0, (1.0, 2.0, 0.0))], "color", "key 0 value[1]: colour component 2.0 is outside"),
        ([(0.0, -1.0)], "size", "key 0 value: size factor -1.0 is negative"),
        ([(0.0, float("nan"))], "size", "key 0 value: nan is not a finite number"),
        ([(float("inf"), 1.0)], "size", "key 0 position: inf is not a finite number"),
        ([], "size", "a ramp needs at least one key"),
        ([0.5], "size", "key 0: 0.5 is not a (position, value) pair"),
    ],
)
def test_bad_ramps_from_python_are_refused_naming_the_key(keys, kind, message):
    with pytest.raises(motes.InputError) as e:
        motes.Ramp(keys, kind)
    assert str(e.value).startswith(f"{kind} ramp: ") and message in str(e.value)


def test_bad_ramps_arguments_are_refused():
    with pytest.raises(motes.InputError, match="color_blend: 'add'"):
        motes.Ramps(color=COLOR, color_blend="add")
    with pytest.raises(motes.InputError, match="Ramps size: got a color ramp"):
        motes.Ramps(size=motes.Ramp(COLOR, "color"))
    with pytest.raises(motes.InputError, match="kind is color or size"):
        motes.Ramp(SIZE, "alpha")  # type: ignore[arg-type]
    with pytest.raises(motes.InputError, match="ramps must be a motes.Ramps"):
        motes.view(motes.ParticleSystem(), ramps={"size": SIZE}, block=False)  # type: ignore[arg-type]


# -- scene files -----------------------------------------------------------------

SCENE = """\
title = "a jet drawn with ramps"
[simulation]
dim = 3
dt = 0.01
duration = 1.0
fps = 10
seed = 5

[[emitters]]
name = "jet"
rate = 40.0
source = "point"
position = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
cone = 0.6
speed = 2.0
speed_spread = 1.0
lifetime = 0.8
particle_radius = 0.05
{ramps}
"""

RAMPS = """
[ramps]
color = [[0.0, 1.0, 1.0, 0.6],
         [0.5, 1.0, 0.5, 0.0],
         [1.0, 0.2, 0.0, 0.0]]
size = [[0.25, 1.0], [1.0, 0.0]]
"""


def test_a_scene_s_ramps_are_those_of_its_table():
    scene = motes.Scene.from_toml(SCENE.format(ramps=RAMPS))
    assert scene.ramps == motes.Ramps(color=COLOR, size=SIZE)
    assert scene.ramps.color_blend == "replace"
    assert not motes.Scene.from_toml(SCENE.format(ramps="")).ramps


def test_bad_ramps_in_a_scene_give_their_places_and_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        SCENE.format(
            ramps="""
[ramps]
color = [[0.0, 1.0, 1.0, 0.6],
         [0.5, 1.0, 0.5],
         [0.0, 1.0, 0.5, 2.0],
         [1.2, 0.2, 0.0, 0.0]]
size = [[0.0, -1.0], [1.0, 1.0]]
color_blend = "add"
"""
        )
    )
    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(bad)], capture_output=True, text=True
    )
    assert r.returncode == 2
    lines = r.stderr.splitlines()
    assert any("bad.toml:27:15: ramps.color_blend" in line for line in lines), r.stderr
    # the type error hides the table's other problems until it is fixed
    bad.write_text(bad.read_text().replace('color_blend = "add"\n', ""))
    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(bad)], capture_output=True, text=True
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    want = [
        "bad.toml:23:10: ramps.color[1]: expected 4 numbers (a position, then r, g, b), got 3",
        "bad.toml:24:11: ramps.color[2][0]: position 0.0 does not come after the previous "
        "key's 0.0 (positions increase strictly)",
        "bad.toml:24:26: ramps.color[2][3]: colour component 2.0 is outside [0, 1]",
        "bad.toml:25:11: ramps.color[3][0]: position 1.2 is outside [0, 1]",
        "bad.toml:26:15: ramps.size[0][1]: size factor -1.0 is negative",
    ]
    for w in want:
        assert any(w in line for line in r.stderr.splitlines()), (w, r.stderr)


# -- bakes -------------------------------------------------------------------------


def test_a_bake_records_its_ramps_and_gives_them_back(tmp_path):
    scene = motes.Scene.from_toml(SCENE.format(ramps=RAMPS), source="jet.toml")
    motes.bake(scene, tmp_path / "jet.bake")
    # read back with json alone: the manifest's rows are the scene's
    manifest = json.loads((tmp_path / "jet.bake" / "manifest.json").read_text())
    assert manifest["ramps"] == {
        "color": [[0.0, 1.0, 1.0, 0.6], [0.5, 1.0, 0.5, 0.0], [1.0, 0.2, 0.0, 0.0]],
        "color_blend": "replace",
        "size": [[0.25, 1.0], [1.0, 0.0]],
    }
    bake = open_bake(tmp_path / "jet.bake")
    assert bake.ramps == motes.Ramps(color=COLOR, size=SIZE)
    assert vsession.BakeSession(bake).info["ramps"] == manifest["ramps"]
    # cut short and resumed, it still has them (resume checks the scene gives them)
    whole = len(bake)
    records = manifest["frames"][:4]
    for k in range(4, whole):
        for p in sorted((tmp_path / "jet.bake" / "frames" / f"{k:06d}").iterdir()):
            p.unlink()
        (tmp_path / "jet.bake" / "frames" / f"{k:06d}").rmdir()
    manifest.update(frames=records, status="interrupted")
    (tmp_path / "jet.bake" / "manifest.json").write_text(json.dumps(manifest))
    motes.resume(tmp_path / "jet.bake")
    again = open_bake(tmp_path / "jet.bake")
    assert len(again) == whole and again.ramps == bake.ramps


def test_a_bake_without_ramps_keeps_the_manifest_keys_of_before(tmp_path):
    motes.bake(motes.Scene.from_toml(SCENE.format(ramps="")), tmp_path / "plain.bake")
    manifest = json.loads((tmp_path / "plain.bake" / "manifest.json").read_text())
    assert "ramps" not in manifest  # so that a motes before ramps opens it
    assert not open_bake(tmp_path / "plain.bake").ramps
    assert vsession.BakeSession(open_bake(tmp_path / "plain.bake")).info["ramps"] == {}
    # and bakes of format version 1 and 2 have none
    for old in ("v1_bake", "v2_bake"):
        assert not open_bake(ROOT / "tests" / "data" / old).ramps


def test_a_bake_s_ramps_are_covered_by_its_checksum_and_checked(tmp_path):
    motes.bake(motes.Scene.from_toml(SCENE.format(ramps=RAMPS)), tmp_path / "b")
    path = tmp_path / "b" / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest["ramps"]["size"][0][1] = 0.5
    path.write_text(json.dumps(manifest))
    with pytest.raises(motes.BakeError, match="header_sha256: does not match"):
        open_bake(tmp_path / "b")
    # resealed by hand, a ramp that is none is still refused, naming the key
    manifest["ramps"]["size"] = [[0.5, 1.0], [0.2, 0.0]]
    seal_header(manifest)
    path.write_text(json.dumps(manifest))
    with pytest.raises(motes.BakeError, match=r"ramps\.size\[1\]\[0\]: position 0.2 does not"):
        open_bake(tmp_path / "b")
    r = subprocess.run(
        [sys.executable, "-m", "motes", "view", str(tmp_path / "b"), "--no-browser"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "ramps.size[1][0]" in r.stderr


# -- the viewer ----------------------------------------------------------------------


def test_view_and_scene_sessions_send_their_ramps_to_the_page():
    scene = motes.Scene.from_toml(SCENE.format(ramps=RAMPS))
    live = vsession.live_session_for_scene(scene)
    assert live.info["ramps"] == scene.ramps.to_json()
    ps = motes.ParticleSystem()
    ps.add_particles(np.zeros((2, 3)))
    server = motes.view(ps, ramps=motes.Ramps(size=SIZE), block=False, open_browser=False)
    assert server is not None
    try:
        assert server.session.info["ramps"] == {"size": [[0.25, 1.0], [1.0, 0.0]]}
    finally:
        server.stop()


@pytest.fixture
def jet_bake_with_ramps(tmp_path):
    scene = motes.Scene.from_toml(SCENE.format(ramps=RAMPS), source="jet.toml")
    motes.bake(scene, tmp_path / "jet.bake")
    server = vserver.Server(vsession.BakeSession(open_bake(tmp_path / "jet.bake"))).start()
    yield server, open_bake(tmp_path / "jet.bake")
    server.stop()


@needs_page
@pytest.mark.browser
def test_the_page_colours_and_sizes_each_particle_by_the_ramps_at_its_age(
    browser,  # noqa: F811 (the fixture)
    jet_bake_with_ramps,
):
    server, bake = jet_bake_with_ramps
    page = _open(browser, server.url)
    page.wait_for_function("__motes.colorBy === 'ramp'", timeout=20_000)  # chosen first
    ramps = bake.ramps
    assert ramps.color is not None and ramps.size is not None
    for k in (3, 8):
        _scrub(page, k)
        frame = bake[k]
        age, life = frame.attributes["age"], frame.attributes["lifetime"]
        want_rgb = ramps.color.over_life(age, life)
        want_size = 2 * frame.attributes["radius"] * ramps.size.over_life(age, life)
        deadline = time.monotonic() + 10
        while True:  # the frame asked for again with its ages
            got = page.evaluate(
                "() => Array.from({length: __motes.particles},"
                " (_, i) => [__motes.id(i), __motes.tint(i), __motes.size(i)])"
            )
            rgb = np.array([g[1] for g in got])
            if np.allclose(rgb, want_rgb, atol=1e-5) or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert [g[0] for g in got] == frame.ids.tolist()
        np.testing.assert_allclose(rgb, want_rgb, atol=1e-5)
        np.testing.assert_allclose([g[2] for g in got], want_size, rtol=1e-5, atol=1e-7)
    # the colours change with age: at frame 8 the newest and the oldest differ
    a = age / life
    young, old = int(np.argmin(a)), int(np.argmax(a))
    assert a[old] - a[young] > 0.5 and np.abs(rgb[old] - rgb[young]).max() > 0.3
    assert "color over life" in page.text_content("#note")
    assert not page.errors and page.evaluate("__motes.error") == ""
    page.close()


# -- loose ends ------------------------------------------------------------------------


def test_an_attribute_default_given_in_python_survives_a_checkpoint():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((2, 3)))
    ps.add_attribute("temperature", 300.0)
    ps.add_attribute("tint", (0.1, 0.2, 0.3))
    s = ps.state()
    rebuilt = motes.State.from_arrays(
        s.positions,
        s.velocities,
        s.masses,
        ids=s.ids.tolist(),
        next_id=s.next_id,
        attributes=s.attributes,
    )
    for state in (rebuilt, s):  # from arrays (a bake's frame), and state() itself
        ps.set_state(state)
        ps.add_particles(np.ones((1, 3)))
        assert ps.attributes["temperature"][-1] == 300.0
        np.testing.assert_array_equal(ps.attributes["tint"][-1], [0.1, 0.2, 0.3])
    # a system restored from another's checkpoint keeps its own defaults
    other = motes.ParticleSystem(dim=3)
    other.add_attribute("temperature", 5.0)
    other.set_state(rebuilt)
    other.add_particles(np.ones((1, 3)))
    assert other.attributes["temperature"].tolist() == [300.0, 300.0, 5.0]
    np.testing.assert_array_equal(other.attributes["tint"][-1], [0.0, 0.0, 0.0])


def test_springs_added_to_a_live_system_after_the_viewer_started_are_drawn():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]))
    ps.remove_particles([0])  # ids 1, 2, 3 at indices 0, 1, 2

    def add_springs(system: motes.ParticleSystem) -> None:
        if system.n_springs == 0 and session.frame_index >= 2:
            system.add_force(motes.Springs([[0, 1], [1, 2]], stiffness=10.0))

    session = vsession.LiveSession(ps, fps=30, on_frame=add_springs)
    assert session.spring_ids.shape == (0, 2)
    for _ in range(3):
        session._next_frame()
    # the topology now names the new springs' ends by id
    body = np.frombuffer(session.topology[16:], dtype="<u8").reshape(-1, 2)
    assert body.tolist() == [[1, 2], [2, 3]] and session.info["springs"] == 2
    assert {"type": "topology", "springs": 2} in [m for _, m in session.messages]
    # a spring that loses an end needs no new topology (the page drops it)
    count = session.message_count
    ps.remove_particles([0])
    session._next_frame()
    assert session.message_count == count and ps.n_springs == 1


@needs_page
@pytest.mark.browser
def test_the_page_draws_springs_added_while_it_shows_a_live_system(browser):  # noqa: F811
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]))
    added = []

    def add_springs(system: motes.ParticleSystem) -> None:
        if not added and system.time > 0.5:
            system.add_force(motes.Springs([[0, 1], [1, 2]], stiffness=1.0))
            added.append(True)

    server = vserver.Server(vsession.LiveSession(ps, fps=30, on_frame=add_springs)).start()
    try:
        page = _open(browser, server.url)
        page.wait_for_function("__motes.springs === 2", timeout=20_000)
        assert not page.errors
        page.close()
    finally:
        server.stop()


TURBULENT = """\
[simulation]
dim = 3
seed = {scene_seed}
[[particles]]
name = "p"
shape = "box"
count = 200
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
[[forces]]
type = "turbulence"
amplitude = 2.0
length_scale = 0.5
k = 1.0
{seed}
"""


def _turbulent(scene_seed: int, seed: str = "") -> np.ndarray:
    scene = motes.Scene.from_toml(TURBULENT.format(scene_seed=scene_seed, seed=seed))
    ps = scene.build()
    forces = ps.compute_forces()
    return np.asarray(forces)


def _by_hand(scene_seed: int, noise_seed: float) -> np.ndarray:
    """The same particles (the scene's placement) with ``motes.Turbulence``
    made in Python with ``noise_seed``."""
    scene = motes.Scene.from_toml(TURBULENT.format(scene_seed=scene_seed, seed=""))
    x = scene.build().positions
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(x)
    ps.add_force(motes.Turbulence(amplitude=2.0, length_scale=0.5, k=1.0, seed=noise_seed))
    return np.asarray(ps.compute_forces())


def test_the_scene_seed_seeds_a_turbulence_that_gives_none_and_keeps_a_given_one():
    # without its own seed: the scene's, the same field as Turbulence(seed=scene seed)
    for scene_seed in (0, 9):
        np.testing.assert_array_equal(_turbulent(scene_seed), _by_hand(scene_seed, scene_seed))
    assert not np.array_equal(_by_hand(9, 9), _by_hand(9, 0)), "another seed, another flow"
    # its own seed is kept whatever the scene's
    np.testing.assert_array_equal(_turbulent(9, "seed = 4"), _by_hand(9, 4))
    # a scene seed beyond a turbulence's range is taken modulo 2^53
    big = 2**53 + 7
    np.testing.assert_array_equal(_turbulent(big), _by_hand(big, 7))


def test_a_panel_change_of_a_turbulence_keeps_the_seed_it_took_from_the_scene():
    scene = motes.Scene.from_toml(TURBULENT.format(scene_seed=9, seed=""))
    session = vsession.live_session_for_scene(scene)
    session._apply_set("forces.0.k", 2.0)
    # the same flow (seed 9), dragging twice as hard
    np.testing.assert_array_equal(np.asarray(session.system.compute_forces()), 2.0 * _by_hand(9, 9))


def test_the_scene_seed_keys_the_emitters_draws():
    def births(seed: int) -> np.ndarray:
        text = SCENE.format(ramps="").replace("seed = 5", f"seed = {seed}")
        ps = motes.Scene.from_toml(text).build()
        ps.advance(0.5, "symplectic_euler", dt=0.01)
        return np.asarray(ps.velocities)

    a, b = births(5), births(6)
    assert a.shape == b.shape  # a rate gives the same count whatever the seed
    np.testing.assert_array_equal(a, births(5))
    assert not np.array_equal(a, b)
