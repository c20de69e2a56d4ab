"""The viewer with populations that change: the wire format of frames of
changing n (round trip, layout, bounds, malformed messages), bakes of format
version 3 (a fixture written here with numpy and json in the layout of
docs/bakes.md, of a jet whose particles are born, age and die by a closed
form), live sessions whose systems gain and lose particles between frames,
and, end to end in Chromium, the drawn counts and the colours by age."""

from __future__ import annotations

import hashlib
import json
import queue
import struct
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from websockets.sync.client import connect

import motes
from motes.bakes.reader import open_bake
from motes.viewer import protocol
from motes.viewer import server as vserver
from motes.viewer import session as vsession
from motes.viewer.protocol import (
    MAX_PARTICLES,
    CommandError,
    FrameError,
    Include,
    decode_frame,
    decode_topology,
    frame_bytes,
    parse_command,
    parse_include_query,
)

ROOT = Path(__file__).resolve().parents[1]
PAGE_BUILT = (ROOT / "python" / "motes" / "_web" / "index.html").exists()
needs_page = pytest.mark.skipif(not PAGE_BUILT, reason="the viewer's page is not built")

# matplotlib 3.11: matplotlib.colormaps["viridis"](t)[:3]
VIRIDIS = {
    0.0: (0.267004, 0.004874, 0.329415),
    0.25: (0.229739, 0.322361, 0.545706),
    0.5: (0.127568, 0.566949, 0.550556),
    0.75: (0.369214, 0.788888, 0.382914),
    1.0: (0.993248, 0.906157, 0.143936),
}

# -- a jet, by a closed form -------------------------------------------------------
# Every 1/FPS s three particles are born, one from each source s (id 3j + s
# for the j-th birth); each falls freely, x = p0 + v0 a + g a^2 / 2 at age a,
# and dies when its age reaches its source's lifetime. A chain of springs
# joins the particles of source 0 born one after the other.

FPS = 10
FRAMES = 21
LIFETIME_TENTHS = (8, 4, 16)  # lifetime of each source, in tenths of a second
G = np.array([0.0, -9.81, 0.0])
JET = """
title = "a jet, baked in format version 3"
[simulation]
dt = 1e-3
duration = 2.0
fps = 10
[[particles]]
name = "jet"
shape = "line"
start = [0.0, 0.0, 0.0]
end = [0.2, 0.0, 0.0]
count = 3
particle_radius = 0.02
[[forces]]
type = "gravity"
[[colliders]]
type = "plane"
point = [0.0, -3.0, 0.0]
normal = [0.0, 1.0, 0.0]
"""


def jet_frame(k: int) -> dict[str, np.ndarray]:
    """The particles alive at frame k (t = k / FPS), by the closed form."""
    rows = [
        (j, s)
        for j in range(k + 1)
        for s in range(3)
        if k - j < LIFETIME_TENTHS[s]  # alive while age < lifetime
    ]
    rows.sort(key=lambda r: 3 * r[0] + r[1])
    j = np.array([r[0] for r in rows], dtype=np.int64)
    s = np.array([r[1] for r in rows], dtype=np.int64)
    age = (k - j) / FPS
    p0 = np.stack([0.1 * s, 0 * s, 0 * s], axis=1).astype(float)
    v0 = np.stack([0.3 * (s - 1), 2.0 + 0 * s, 0.1 * s], axis=1)
    a = age[:, None]
    return {
        "ids": (3 * j + s).astype(np.uint64),
        "positions": p0 + v0 * a + 0.5 * G * a**2,
        "velocities": v0 + G * a,
        "masses": np.ones(len(j)),
        "age": age,
        "lifetime": np.array(LIFETIME_TENTHS, dtype=float)[s] / FPS,
        "radius": 0.02 + 0.01 * s,
        "color": np.eye(3)[s],
    }


def jet_springs() -> np.ndarray:
    return np.array([[3 * j, 3 * (j + 1)] for j in range(FRAMES - 1)], dtype=np.uint64)


def springs_alive(k: int) -> int:
    ids = set(jet_frame(k)["ids"].tolist())
    return sum(int(a) in ids and int(b) in ids for a, b in jet_springs())


def _canonical_sha256(data: dict, leave_out: tuple[str, ...]) -> str:
    body = {k: v for k, v in data.items() if k not in leave_out}
    return hashlib.sha256(
        json.dumps(body, sort_keys=True, separators=(",", ":")).encode()
    ).hexdigest()


def _save(path: Path, array: np.ndarray) -> dict:
    np.save(path, array)
    return {
        "file": path.name,
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "shape": list(array.shape),
        "dtype": array.dtype.str,
    }


def write_v3_bake(path: Path) -> Path:
    """The jet as a bake of format version 3, file by file as docs/bakes.md
    lays it out (written here with numpy and json, not by motes)."""
    (path / "static").mkdir(parents=True)
    springs = _save(path / "static" / "springs.npy", jet_springs())
    records = []
    for k in range(FRAMES):
        folder = path / "frames" / f"{k:06d}"
        folder.mkdir(parents=True)
        f = jet_frame(k)
        files = {
            "positions": _save(folder / "positions.npy", f["positions"]),
            "velocities": _save(folder / "velocities.npy", f["velocities"]),
            "ids": _save(folder / "ids.npy", f["ids"]),
            "masses": _save(folder / "masses.npy", f["masses"]),
        }
        for name in ("age", "lifetime", "radius", "color"):
            files[f"attribute.{name}"] = _save(folder / f"attribute.{name}.npy", f[name])
        record = {
            "index": k,
            "time": k / FPS,
            "particles": len(f["ids"]),
            "next_id": 3 * (k + 1),
            "files": files,
            "solver": {"rk45_step": None},
        }
        record["sha256"] = _canonical_sha256(record, ("sha256",))
        (folder / "frame.json").write_text(json.dumps(record))
        records.append(record)
    manifest = {
        "format": "motes-bake",
        "format_version": 3,
        "motes_version": "test",
        "created": "2026-12-15T00:00:00+00:00",
        "scene": {"format": "toml", "source": "jet.toml", "text": JET},
        "system": "particles",
        "dim": 3,
        "dtype": "float64",
        "particles": records[0]["particles"],
        "sets": [{"name": "jet", "start": 0, "count": 3, "particle_radius": 0.02}],
        "fps": float(FPS),
        "frames_planned": FRAMES,
        "static": {"springs": springs},
        "status": "complete",
        "frames": records,
    }
    manifest["header_sha256"] = _canonical_sha256(
        manifest, ("status", "frames", "static", "header_sha256")
    )
    (path / "manifest.json").write_text(json.dumps(manifest))
    return path


@pytest.fixture
def jet_bake(tmp_path) -> Path:
    return write_v3_bake(tmp_path / "jet.bake")


def test_the_jet_changes_count_as_its_particles_are_born_and_die():
    counts = [len(jet_frame(k)["ids"]) for k in range(FRAMES)]
    assert counts[0] == 3 and counts[3] == 12
    assert counts[-1] == sum(LIFETIME_TENTHS)  # steady: one per tenth of each lifetime
    assert len(set(counts)) > 5


# -- the wire format ---------------------------------------------------------------


def test_a_frame_with_ids_speeds_and_attributes_follows_the_documented_layout():
    x = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    v = np.array([[0.0, 3.0, 4.0], [1.0, 0.0, 0.0]])
    ids = np.array([7, 2**40 + 5], dtype=np.uint64)
    color = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.25]])
    data = frame_bytes(
        3,
        0.5,
        x,
        v,
        ids=ids,
        speeds=np.array([5.0, 1.0]),
        attributes={"age": np.array([0.1, 0.2]), "color": color},
    )
    header = struct.unpack_from("<4sIIIIIdII", data)
    assert header == (b"MOTF", 2, 3, 2, 3, 1 | 2 | 4, 0.5, 2, 0)
    at = 40
    assert np.frombuffer(data, "<f4", 6, at).tolist() == x.ravel().tolist()
    assert np.frombuffer(data, "<f4", 6, at + 24).tolist() == v.ravel().tolist()
    assert struct.unpack_from("<QQ", data, at + 48) == (7, 2**40 + 5)
    assert np.frombuffer(data, "<f4", 2, at + 64).tolist() == [5.0, 1.0]
    at += 72
    assert struct.unpack_from("<II4s", data, at) == (1, 3, b"age\0")
    assert np.allclose(np.frombuffer(data, "<f4", 2, at + 12), [0.1, 0.2])
    at += 20
    assert struct.unpack_from("<II8s", data, at) == (3, 5, b"color\0\0\0")
    assert np.frombuffer(data, "<f4", 6, at + 16).tolist() == color.ravel().tolist()
    assert len(data) == at + 16 + 24


def test_ids_0_to_n_minus_1_are_left_out_of_the_frame():
    x = np.zeros((5, 2))
    with_ids = frame_bytes(0, 0.0, x, ids=np.arange(5, dtype=np.uint64))
    assert with_ids == frame_bytes(0, 0.0, x) and len(with_ids) == 40 + 40
    assert struct.unpack_from("<I", with_ids, 20) == (0,)
    assert decode_frame(with_ids).ids.tolist() == [0, 1, 2, 3, 4]


def test_frames_round_trip_through_decode_frame():
    hypothesis = pytest.importorskip("hypothesis")
    st = hypothesis.strategies

    @st.composite
    def frames(draw):
        n = draw(st.integers(0, 40))
        dim = draw(st.sampled_from([2, 3]))
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        gaps = rng.integers(1, 2**20, size=n)
        ids = (np.cumsum(gaps) + draw(st.integers(0, 2**30))).astype(np.uint64)
        widths = draw(st.lists(st.integers(1, protocol.MAX_WIDTH), max_size=4))
        attributes = {
            f"a{i}_x": rng.normal(size=(n,) if w == 1 else (n, w)) for i, w in enumerate(widths)
        }
        v = rng.normal(size=(n, dim)) if draw(st.booleans()) else None
        speeds = rng.random(n) if draw(st.booleans()) else None
        return rng.normal(size=(n, dim)), v, ids, speeds, attributes

    @hypothesis.settings(max_examples=150, deadline=None, derandomize=True, database=None)
    @hypothesis.given(frames(), st.integers(0, 2**32 - 1), st.floats(0, 1e6))
    def check(parts, index, t):
        x, v, ids, speeds, attributes = parts
        f = decode_frame(frame_bytes(index, t, x, v, ids=ids, speeds=speeds, attributes=attributes))
        assert (f.index, f.time, f.n) == (index, t, len(x))
        assert np.array_equal(f.positions, x.astype(np.float32))
        assert np.array_equal(f.ids, ids)
        assert (f.velocities is None) == (v is None) and (f.speeds is None) == (speeds is None)
        if v is not None:
            assert np.array_equal(f.velocities, v.astype(np.float32))
        assert list(f.attributes) == list(attributes)
        for name, a in attributes.items():
            assert np.array_equal(f.attributes[name], a.astype(np.float32))

    check()


def test_a_frame_of_more_particles_than_the_viewer_shows_is_refused_with_a_clear_message():
    huge = np.broadcast_to(np.zeros(3), (MAX_PARTICLES + 1, 3))  # no memory behind it
    with pytest.raises(FrameError, match=r"16,777,217 particles are more than the viewer shows"):
        frame_bytes(0, 0.0, huge)
    header = struct.pack("<4sIIIIIdII", b"MOTF", 2, 0, 2**32 - 1, 3, 0, 0.0, 0, 0)
    with pytest.raises(FrameError, match=r"4,294,967,295 particles, more than the viewer shows"):
        decode_frame(header)


@pytest.mark.parametrize(
    "ids, why",
    [
        ([3, 3], "strictly ascending"),
        ([4, 2], "strictly ascending"),
        ([-1, 2], r"in \[0, 2\^53\)"),
        ([0, 2**53], r"in \[0, 2\^53\)"),
        ([[0], [1]], r"must be \(2,\) integers"),
    ],
)
def test_ids_that_are_not_ascending_ids_are_not_sent(ids, why):
    with pytest.raises(FrameError, match=why):
        frame_bytes(0, 0.0, np.zeros((2, 3)), ids=np.array(ids, dtype=np.int64))


@pytest.mark.parametrize(
    "attributes, why",
    [
        ({"Age": np.zeros(2)}, "not an attribute name"),
        ({"a" * 65: np.zeros(2)}, "not an attribute name"),
        ({"age": np.zeros(3)}, r"must be \(2,\) or \(2, k\)"),
        ({"wide": np.zeros((2, 17))}, "k <= 16"),
        ({"deep": np.zeros((2, 2, 2))}, "must be"),
        ({f"a{i}": np.zeros(2) for i in range(17)}, "more than a frame carries"),
    ],
)
def test_attributes_of_bad_names_or_shapes_are_not_sent(attributes, why):
    with pytest.raises(FrameError, match=why):
        frame_bytes(0, 0.0, np.zeros((2, 3)), attributes=attributes)


def test_every_truncation_of_a_frame_is_refused_by_the_reader():
    data = frame_bytes(
        1,
        0.0,
        np.ones((3, 3)),
        np.ones((3, 3)),
        ids=np.array([1, 5, 9]),
        speeds=np.ones(3),
        attributes={"age": np.ones(3), "color": np.ones((3, 3))},
    )
    decode_frame(data)
    for cut in range(len(data)):
        with pytest.raises(FrameError):
            decode_frame(data[:cut])
    with pytest.raises(FrameError, match="expected"):
        decode_frame(data + b"\0\0\0\0")


def test_random_bytes_after_a_frame_header_are_refused_or_read_never_a_crash():
    hypothesis = pytest.importorskip("hypothesis")
    st = hypothesis.strategies
    head = st.builds(
        lambda n, dim, flags, k: struct.pack(
            "<4sIIIIIdII", b"MOTF", 2, 0, n, dim, flags, 0.0, k, 0
        ),
        st.integers(0, 2**32 - 1) | st.integers(0, 8),
        st.integers(0, 4),
        st.integers(0, 2**32 - 1) | st.integers(0, 7),
        st.integers(0, 2**32 - 1) | st.integers(0, 3),
    )

    @hypothesis.settings(max_examples=400, deadline=None, derandomize=True, database=None)
    @hypothesis.given(head, st.binary(max_size=300))
    def check(h, body):
        try:
            f = decode_frame(h + body)
        except FrameError as e:
            assert str(e) and len(str(e)) < 200
        else:
            assert f.positions.shape[0] == f.ids.shape[0]

    check()


def test_the_topology_is_read_back_and_bounded():
    pairs = np.array([[0, 1], [5, 2**52]], dtype=np.uint64)
    assert np.array_equal(decode_topology(protocol.topology_bytes(pairs)), pairs)
    with pytest.raises(FrameError, match="out of"):
        protocol.topology_bytes(np.array([[0, 2**53]], dtype=np.uint64))
    with pytest.raises(FrameError, match="bytes for"):
        decode_topology(protocol.topology_bytes(pairs)[:-1])


@pytest.mark.parametrize(
    "query, expected",
    [
        ({}, Include(velocities=True)),
        ({"velocities": "0", "speed": "1"}, Include(speed=True)),
        (
            {"velocities": "0", "attributes": "age,lifetime"},
            Include(attributes=("age", "lifetime")),
        ),
        ({"token": "x", "attributes": ""}, Include(velocities=True)),
    ],
)
def test_a_bake_frame_request_says_what_it_includes(query, expected):
    assert parse_include_query(query) == expected


@pytest.mark.parametrize(
    "query, why",
    [
        ({"speed": "2"}, "speed must be 0 or 1"),
        ({"velocities": "yes"}, "velocities must be 0 or 1"),
        ({"attributes": "Age"}, "not an attribute name"),
        ({"attributes": "age,age"}, "named twice"),
        ({"attributes": ",".join(f"a{i}" for i in range(17))}, "at most 16"),
        ({"attributes": "a" * 5000}, "more than 16"),
        ({"colour": "1"}, "unknown query parameter 'colour'"),
    ],
)
def test_a_bad_bake_frame_request_is_refused_with_a_reason(query, why):
    with pytest.raises(CommandError, match=why):
        parse_include_query(query)


def test_include_commands_from_the_page():
    c = parse_command(
        json.dumps(
            {"type": "include", "velocities": False, "speed": True, "attributes": ["age", "t2"]}
        ),
        3,
        {},
    )
    assert c == {"type": "include", "include": Include(False, True, ("age", "t2"))}
    both = Include(attributes=("a", "b")).union(Include(speed=True, attributes=("b", "c")))
    assert both == Include(False, True, ("a", "b", "c"))


# -- bakes of format version 3 ---------------------------------------------------


def test_a_version_3_bake_opens_for_the_viewer_with_its_counts_and_attributes(jet_bake):
    bake = open_bake(jet_bake)
    assert bake.version == 3
    session = vsession.BakeSession(bake)
    info = session.info
    assert info["particles"] == [len(jet_frame(k)["ids"]) for k in range(FRAMES)]
    assert info["n"] == 3 and info["frames"] == FRAMES
    assert info["attributes"] == [
        {"name": "age", "width": 1},
        {"name": "lifetime", "width": 1},
        {"name": "radius", "width": 1},
        {"name": "color", "width": 3},
    ]
    assert info["title"] == "a jet, baked in format version 3"
    assert np.array_equal(decode_topology(session.topology), jet_springs())


@pytest.mark.parametrize("k", [0, 5, 12, FRAMES - 1])
def test_a_version_3_frame_carries_the_closed_form_s_particles(jet_bake, k):
    session = vsession.BakeSession(open_bake(jet_bake))
    want = Include(False, True, ("age", "lifetime", "radius", "color", "missing"))
    f = decode_frame(session.frame(k, want))
    expected = jet_frame(k)
    assert f.index == k and f.time == k / FPS
    assert np.array_equal(f.ids, expected["ids"])
    np.testing.assert_allclose(f.positions, expected["positions"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(
        f.speeds, np.linalg.norm(expected["velocities"], axis=1), rtol=1e-6, atol=1e-6
    )
    assert f.velocities is None
    assert list(f.attributes) == ["age", "lifetime", "radius", "color"]  # "missing" left out
    for name in ("age", "lifetime", "radius", "color"):
        np.testing.assert_allclose(f.attributes[name], expected[name], rtol=1e-6)


def test_frames_of_versions_1_and_2_keep_their_ids_0_to_n_minus_1(tmp_path):
    scene = motes.Scene.from_toml(JET)
    bake = motes.bake(scene, tmp_path / "v2.bake")
    session = vsession.BakeSession(open_bake(bake.path))
    f = decode_frame(session.frame(4))
    assert f.ids.tolist() == [0, 1, 2]
    assert np.array_equal(f.velocities, bake[4].velocities.astype(np.float32))


def _rewrite(bake: Path, k: int, name: str, array: np.ndarray, *, record_shape=None) -> None:
    """Replaces a frame file and its record (a consistent but wrong bake)."""
    folder = bake / "frames" / f"{k:06d}"
    info = _save(folder / name, array)
    if record_shape is not None:
        info["shape"] = record_shape
    record = json.loads((folder / "frame.json").read_text())
    key = next(key for key, v in record["files"].items() if v["file"] == name)
    record["files"][key] = info
    record["sha256"] = _canonical_sha256(record, ("sha256",))
    (folder / "frame.json").write_text(json.dumps(record))
    manifest = json.loads((bake / "manifest.json").read_text())
    manifest["frames"][k] = record
    (bake / "manifest.json").write_text(json.dumps(manifest))


def _served(bake: Path, k: int, include: Include | None = None) -> bytes | None:
    """Frame k of the bake as the viewer serves it: opened (every file and
    record checked by the bake reader), then read for the page."""
    return vsession.BakeSession(open_bake(bake)).frame(k, include)


def test_a_version_3_frame_with_ids_out_of_order_is_refused(jet_bake):
    ids = jet_frame(6)["ids"].copy()
    ids[[0, 1]] = ids[[1, 0]]
    _rewrite(jet_bake, 6, "ids.npy", ids)
    with pytest.raises(motes.BakeError, match=r"frame 6 .*ids\.npy.*not ascending"):
        _served(jet_bake, 6)


def test_a_version_3_attribute_of_the_wrong_length_is_refused(jet_bake):
    n = len(jet_frame(7)["ids"])
    _rewrite(jet_bake, 7, "attribute.age.npy", np.zeros(n + 1))
    with pytest.raises(motes.BakeError, match=r"attribute\.age\.npy.*shape \[\d+\]"):
        _served(jet_bake, 7, Include(attributes=("age",)))


def test_a_damaged_version_3_attribute_file_is_never_served(jet_bake):
    session = vsession.BakeSession(open_bake(jet_bake))
    f = jet_bake / "frames" / "000004" / "attribute.color.npy"
    data = bytearray(f.read_bytes())
    data[-3] ^= 0x40
    f.write_bytes(bytes(data))
    with pytest.raises(motes.BakeError, match=r"attribute\.color\.npy is corrupted"):
        session.frame(4, Include(attributes=("color",)))


def test_a_version_3_record_that_was_changed_is_refused_at_open(jet_bake):
    path = jet_bake / "frames" / "000002" / "frame.json"
    record = json.loads(path.read_text())
    record["particles"] += 1
    path.write_text(json.dumps(record))
    with pytest.raises(motes.BakeError, match="does not match its sha256"):
        open_bake(jet_bake)


def test_a_version_3_record_whose_count_is_not_its_files_is_refused(jet_bake):
    path = jet_bake / "frames" / "000003" / "frame.json"
    record = json.loads(path.read_text())
    record["particles"] -= 1
    record["sha256"] = _canonical_sha256(record, ("sha256",))
    path.write_text(json.dumps(record))
    manifest = json.loads((jet_bake / "manifest.json").read_text())
    manifest["frames"][3] = record
    (jet_bake / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(motes.BakeError, match=r"positions.*shape \[12, 3\].*\[11, 3\]"):
        _served(jet_bake, 3)


@needs_page
def test_the_bake_route_serves_what_the_page_asks_for(jet_bake):
    server = vserver.Server(vsession.BakeSession(open_bake(jet_bake))).start()
    try:

        def get(path, **params):
            return httpx.get(
                f"http://127.0.0.1:{server.port}{path}",
                params={"token": server.token, **params},
                timeout=10,
            )

        info = get("/api/info").json()
        assert info["particles"][9] == len(jet_frame(9)["ids"])
        r = get("/api/frames/9", velocities="0", attributes="age,radius")
        f = decode_frame(r.content)
        assert list(f.attributes) == ["age", "radius"] and f.velocities is None
        assert np.array_equal(f.ids, jet_frame(9)["ids"])
        bad = get("/api/frames/9", attributes="../../etc")
        assert bad.status_code == 400 and "not an attribute name" in bad.text
        assert get("/api/frames/9", speed="yes").status_code == 400
    finally:
        server.stop()


@needs_page
def test_motes_view_plays_a_version_3_bake(jet_bake):
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", "view", str(jet_bake), "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        assert line.startswith("motes view: serving http://127.0.0.1:"), line
        url = line.split()[3]
        base, query = url.split("?")
        info = httpx.get(f"{base}api/info?{query}", timeout=10).json()
        assert info["particles"] == [len(jet_frame(k)["ids"]) for k in range(FRAMES)]
        r = httpx.get(f"{base}api/frames/{FRAMES - 1}?{query}&velocities=0", timeout=10)
        assert np.array_equal(decode_frame(r.content).ids, jet_frame(FRAMES - 1)["ids"])
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
    assert "Traceback" not in err


# -- live sessions of changing populations -----------------------------------------


class Conveyor:
    """Between frames: two particles are added, and all but the newest six
    removed; so after frame k >= 1 the ids alive are 2k - 2 ... 2k + 3,
    each with an attribute ``birth`` = the frame it was added in."""

    def __init__(self) -> None:
        self.frame = 0

    def system(self) -> motes.ParticleSystem:
        ps = motes.ParticleSystem(dim=3)
        ps.add_particles(np.zeros((4, 3)), velocities=np.tile([0.0, 1.0, 0.0], (4, 1)))
        ps.add_attribute("birth", 0.0)
        ps.add_force(motes.Gravity(g=(0.0, -1.0, 0.0)))
        return ps

    def __call__(self, ps: motes.ParticleSystem) -> None:
        self.frame += 1
        new = ps.add_particles(np.full((2, 3), float(self.frame)))
        births = np.array(ps.attribute("birth"))  # a writable copy
        births[new] = self.frame
        ps.set_attribute("birth", births)
        ps.remove_particles(np.arange(max(0, ps.n - 6)))

    @staticmethod
    def ids_after(k: int) -> list[int]:
        return list(range(2 * k - 2, 2 * k + 4)) if k >= 1 else [0, 1, 2, 3]


def test_a_live_session_streams_each_frame_s_own_particles():
    conveyor = Conveyor()
    session = vsession.LiveSession(conveyor.system(), fps=30, on_frame=conveyor)
    session.handle(
        {"type": "include", "client": 1, "include": Include(False, True, ("birth", "nothing"))}
    )
    for k in range(1, 8):
        session.handle({"type": "step"})
        f = decode_frame(session.latest)
        assert f.index == k
        assert f.ids.tolist() == Conveyor.ids_after(k)
        births = [0 if i < 4 else (i - 4) // 2 + 1 for i in f.ids.tolist()]
        assert f.attributes["birth"].tolist() == births
        assert np.array_equal(f.positions, session.system.positions.astype(np.float32))
        assert np.allclose(f.speeds, np.linalg.norm(session.system.velocities, axis=1))
        assert session.shown_ids().tolist() == f.ids.tolist()


def test_the_frames_carry_the_union_of_what_the_pages_ask_for():
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles(np.zeros((3, 2)))
    ps.add_attribute("a", 1.0)
    ps.add_attribute("b", 2.0)
    session = vsession.LiveSession(ps)
    assert decode_frame(session.latest).velocities is not None  # nobody asked yet
    session.handle({"type": "include", "client": 1, "include": Include(attributes=("a",))})
    session.handle(
        {"type": "include", "client": 2, "include": Include(speed=True, attributes=("b",))}
    )
    f = decode_frame(session.latest)
    assert list(f.attributes) == ["a", "b"] and f.speeds is not None and f.velocities is None
    session.handle({"type": "leave", "client": 2})
    f = decode_frame(session.latest)
    assert list(f.attributes) == ["a"] and f.speeds is None


def test_a_new_attribute_is_announced_to_the_pages():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((2, 3)))

    def heat_up(s: motes.ParticleSystem) -> None:
        if "heat" not in s.attribute_names:
            s.add_attribute("heat", 3.0)

    session = vsession.LiveSession(ps, on_frame=heat_up)
    assert session.info["attributes"] == []
    session.handle({"type": "step"})
    announced = [m for _, m in session.messages if m["type"] == "attributes"]
    assert announced == [{"type": "attributes", "attributes": [{"name": "heat", "width": 1}]}]


def test_the_mouse_spring_holds_a_particle_by_id_and_lets_go_when_it_dies():
    conveyor = Conveyor()
    session = vsession.LiveSession(conveyor.system(), fps=30, on_frame=conveyor)
    for _ in range(3):
        session.handle({"type": "step"})
    assert session.shown_ids().tolist() == [4, 5, 6, 7, 8, 9]
    session.handle({"type": "grab", "id": 7, "point": [0.0, 5.0, 0.0]})
    assert session.grabbed == 7 and session.system.n_forces == 2
    session.handle({"type": "drag", "point": [0.0, 6.0, 0.0]})  # id 7 is now at index 3
    session.handle({"type": "step"})  # removes ids 4 and 5: 7 moves to index 1, still held
    assert session.grabbed == 7
    session.handle({"type": "drag", "point": [0.0, 7.0, 0.0]})
    session.handle({"type": "step"})  # removes 6 and 7
    assert session.grabbed is None and session.mouse is None and session.system.n_forces == 1
    released = [m for _, m in session.messages if m["type"] == "released"]
    assert released == [{"type": "released", "id": 7, "message": "particle 7 died: let go"}]
    with pytest.raises(vsession.CommandError, match="particle 7 is not alive"):
        session.handle({"type": "grab", "id": 7, "point": [0.0, 0.0, 0.0]})


def test_the_mouse_spring_pulls_the_particle_of_its_id_after_others_died():
    """The spring's pull on id 7 (at index 3, then 1) is the closed form
    f = -k_s (x - p) - k_d v of MouseSpring, on that particle alone."""
    conveyor = Conveyor()
    ps = conveyor.system()
    ps.remove_force(0)  # no gravity: the only force is the mouse spring
    session = vsession.LiveSession(ps, fps=30, on_frame=conveyor)
    for _ in range(3):
        session.handle({"type": "step"})
    p = [1.0, 2.0, 3.0]
    session.handle({"type": "grab", "id": 7, "point": p})
    session.handle({"type": "step"})
    system = session.system
    k = int(np.searchsorted(system.ids, 7))
    assert k == 1
    f = system.compute_forces()
    omega = 2 * np.pi * 1.5
    expected = -(omega**2) * (system.positions[k] - p) - omega * system.velocities[k]
    np.testing.assert_allclose(f[k], expected, rtol=1e-9, atol=1e-12)
    assert np.all(np.delete(f, k, axis=0) == 0)


def test_reset_of_a_system_built_in_code_brings_back_its_particles():
    conveyor = Conveyor()
    session = vsession.LiveSession(conveyor.system(), on_frame=conveyor)
    x0 = session.system.positions
    for _ in range(4):
        session.handle({"type": "step"})
    session.handle({"type": "reset"})
    assert session.system.ids.tolist() == [0, 1, 2, 3]
    assert np.array_equal(session.system.positions, x0) and session.frame_index == 0
    assert decode_frame(session.latest).ids.tolist() == [0, 1, 2, 3]


CHAIN = """
[simulation]
dt = 1e-3
fps = 30
[[particles]]
name = "chain"
shape = "line"
start = [0.0, 0.0, 0.0]
end = [1.0, 0.0, 0.0]
count = 6
[[springs]]
kind = "chain"
set = "chain"
stiffness = 50.0
damping = 0.1
"""


def test_a_spring_change_after_deaths_keeps_the_surviving_springs_and_their_rest_lengths():
    session = vsession.live_session_for_scene(motes.Scene.from_toml(CHAIN))
    system = session.system
    for _ in range(3):
        session.handle({"type": "step"})
    system.positions = system.positions * 1.3  # stretched: each spring pulls
    system.remove_particles([2])  # the springs 1-2 and 2-3 die with it
    assert system.n_springs == 3
    before = system.compute_forces()
    assert np.abs(before).max() > 0.1
    raw = json.dumps({"type": "set", "key": "springs.0.stiffness", "value": 50.0})
    session.handle(parse_command(raw, 3, session.params))
    assert system.n_springs == 3
    np.testing.assert_allclose(system.compute_forces(), before, rtol=1e-12, atol=1e-12)
    raw = json.dumps({"type": "set", "key": "springs.0.stiffness", "value": 100.0})
    session.handle(parse_command(raw, 3, session.params))
    # at rest before the stretch, so no damping: every force doubles with the stiffness
    np.testing.assert_allclose(system.compute_forces(), 2 * before, rtol=1e-9, atol=1e-12)


@needs_page
def test_over_the_websocket_each_frame_s_count_and_ids_are_those_of_its_frame():
    conveyor = Conveyor()
    session = vsession.LiveSession(conveyor.system(), fps=30, on_frame=conveyor)
    server = vserver.Server(session).start()
    try:
        with connect(server.ws_url, max_size=None) as ws:
            ws.send(
                json.dumps(
                    {
                        "type": "include",
                        "velocities": False,
                        "speed": False,
                        "attributes": ["birth"],
                    }
                )
            )
            seen = {}
            deadline = time.monotonic() + 20
            while len(seen) < 12 and time.monotonic() < deadline:
                m = ws.recv(timeout=10)
                if isinstance(m, bytes):
                    f = decode_frame(m)
                    seen[f.index] = f
        later = [f for k, f in seen.items() if k >= 1 and "birth" in f.attributes]
        assert len(later) >= 5
        for f in later:
            assert f.ids.tolist() == Conveyor.ids_after(f.index)
        assert {f.n for f in seen.values()} >= {6}
    finally:
        server.stop()


# -- end to end: the page in Chromium ----------------------------------------------

CHROMIUM = "/usr/bin/chromium"
BACKGROUND = (0x15, 0x17, 0x1C)


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM}")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=vserver.CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


def _open(browser, url):
    page = browser.new_page(viewport={"width": 800, "height": 600})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.wait_for_function("window.__motes && window.__motes.ready", timeout=30_000)
    page.errors = errors  # type: ignore[attr-defined]
    return page


def _scrub(page, k):
    page.evaluate(
        "(i) => { const t = document.getElementById('timeline'); t.value = String(i);"
        " t.dispatchEvent(new Event('input')); }",
        k,
    )
    page.wait_for_function(f"__motes.frameIndex === {k}", timeout=20_000)


@pytest.fixture
def jet_server(jet_bake):
    server = vserver.Server(vsession.BakeSession(open_bake(jet_bake))).start()
    yield server
    server.stop()


@needs_page
@pytest.mark.browser
def test_the_page_draws_each_frame_s_particles_of_a_version_3_bake(browser, jet_server):
    page = _open(browser, jet_server.url)
    for k in (0, 3, 10, FRAMES - 1, 2):
        _scrub(page, k)
        expected = jet_frame(k)
        n = len(expected["ids"])
        got = page.evaluate(
            "() => { const m = __motes; const ids = [], sizes = [];"
            " for (let i = 0; i < m.particles; i++) { ids.push(m.id(i)); sizes.push(m.size(i)); }"
            " return { n: m.particles, drawn: document.getElementById('view').dataset.particles,"
            " springs: m.springs, ids, sizes, readout: document.getElementById('readout').textContent }; }"
        )
        assert got["n"] == n and got["drawn"] == str(n), k
        assert got["ids"] == expected["ids"].tolist()
        assert got["springs"] == springs_alive(k)
        assert f"· {n} particles" in got["readout"]
        # sizes: a diameter of twice each particle's radius attribute
        np.testing.assert_allclose(got["sizes"], 2 * expected["radius"], rtol=1e-6)
    # 3 to 45 particles: the first buffers held them all
    assert page.evaluate("__motes.reallocations") == 1
    assert not page.errors and page.evaluate("__motes.error") == ""
    page.close()


def _pixels(page):
    from io import BytesIO

    from PIL import Image

    shot = page.locator("#view").screenshot()
    return np.asarray(Image.open(BytesIO(shot)).convert("RGB")).astype(int)


# at frame 8, particles whose age / lifetime is one of VIRIDIS's points
AGES_AT_8 = {
    6: 0.75,  # source 0, born at frame 2: 0.6 s of 0.8
    12: 0.5,
    18: 0.25,
    16: 0.75,  # source 1, born at frame 5: 0.3 s of 0.4
    19: 0.5,
    22: 0.25,
    25: 0.0,
    2: 0.5,  # source 2, born at frame 0: 0.8 s of 1.6
    14: 0.25,
}


@needs_page
@pytest.mark.browser
def test_colour_by_age_is_viridis_of_age_over_lifetime_on_screen(browser, jet_server):
    expected = jet_frame(8)
    for i, t in AGES_AT_8.items():  # the table above, checked against the closed form
        k = int(np.searchsorted(expected["ids"], i))
        assert expected["ids"][k] == i
        assert expected["age"][k] / expected["lifetime"][k] == pytest.approx(t)
    page = _open(browser, jet_server.url)
    _scrub(page, 8)
    page.select_option("#colorby", "age")
    page.wait_for_function(
        "__motes.colorBy === 'age' && document.getElementById('note').textContent === 'age / lifetime'",
        timeout=20_000,
    )
    time.sleep(0.3)  # the frame asked for again, now with ages, is drawn
    tints = page.evaluate(
        "(ids) => ids.map((id) => __motes.tint(__motes.indexOf(id)))", list(AGES_AT_8)
    )
    for (i, t), tint in zip(AGES_AT_8.items(), tints, strict=True):
        np.testing.assert_allclose(tint, VIRIDIS[t], atol=0.006, err_msg=f"particle {i}")
    # and on screen: at the centre of each particle that no other covers
    img = _pixels(page)
    where = page.evaluate(
        "() => Array.from({length: __motes.particles}, (_, i) => __motes.screen(i))"
    )
    xy = np.array(where, dtype=float)
    checked = 0
    for i, t in AGES_AT_8.items():
        k = int(np.searchsorted(expected["ids"], i))
        others = np.delete(xy, k, axis=0)
        if np.min(np.linalg.norm(others - xy[k], axis=1)) < 12:
            continue
        x, y = int(round(xy[k][0])), int(round(xy[k][1]))
        if not (0 <= x < img.shape[1] and 0 <= y < img.shape[0]):
            continue
        pixel = img[y, x] / 255
        np.testing.assert_allclose(pixel, VIRIDIS[t], atol=0.015, err_msg=f"pixel of {i}")
        checked += 1
    assert checked >= 3, "enough particles stand alone on screen to be checked"
    assert "0.00" in page.text_content("#lo") and "1.00" in page.text_content("#hi")
    page.close()


class Tide:
    """Between frames: 100 particles added in each of frames 1..15, then 100
    of the oldest removed in each of frames 16..30, and so on."""

    def __init__(self) -> None:
        self.frame = 0

    @staticmethod
    def count(k: int) -> int:
        up = sum(1 for j in range(1, k + 1) if (j - 1) // 15 % 2 == 0)
        return 4 + 100 * (up - (k - up))

    def __call__(self, ps: motes.ParticleSystem) -> None:
        self.frame += 1
        if (self.frame - 1) // 15 % 2 == 0:
            rng = np.random.default_rng(self.frame)
            ps.add_particles(rng.normal(size=(100, 3)))
        else:
            ps.remove_particles(np.arange(100))


@needs_page
@pytest.mark.browser
def test_a_live_population_rising_and_falling_is_drawn_frame_by_frame(browser):
    assert [Tide.count(k) for k in (0, 1, 15, 16, 30, 31)] == [4, 104, 1504, 1404, 4, 104]
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.random.default_rng(0).normal(size=(4, 3)))
    server = vserver.Server(vsession.LiveSession(ps, fps=30, on_frame=Tide())).start()
    try:
        page = _open(browser, server.url)
        samples = set()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and len({n for _, n in samples}) < 12:
            samples.add(tuple(page.evaluate("[__motes.frameIndex, __motes.particles]")))
            time.sleep(0.02)
        for k, n in samples:
            assert n == Tide.count(k), (k, n)
        counts = {n for _, n in samples}
        assert len(counts) >= 12 and max(counts) > 1024, sorted(counts)
        # from 1,024 to more than 1,504, doubling: at most two more buffers
        assert page.evaluate("__motes.reallocations") <= 3
        assert page.evaluate("__motes.capacity") >= max(counts)
        assert not page.errors
        page.close()
    finally:
        server.stop()


@needs_page
@pytest.mark.browser
def test_the_mouse_spring_follows_its_particle_by_id_and_lets_go_when_it_dies(browser):
    ps = motes.ParticleSystem(dim=3)
    grid = np.array([[x, y, 0.0] for y in (0.0, 0.5, 1.0) for x in (0.0, 0.5, 1.0)])
    ps.add_particles(grid)
    doomed: queue.Queue[list[int]] = queue.Queue()  # ids to remove, from the test's thread

    def kill(system: motes.ParticleSystem) -> None:
        while not doomed.empty():
            system.remove_particles(np.flatnonzero(np.isin(system.ids, doomed.get())))

    session = vsession.LiveSession(ps, fps=30, on_frame=kill)
    server = vserver.Server(session).start()
    try:
        page = _open(browser, server.url)
        held = 4  # the middle one
        sx, sy = page.evaluate(f"__motes.screen(__motes.indexOf({held}))")
        box = page.locator("#view").bounding_box()
        page.mouse.move(box["x"] + sx, box["y"] + sy)
        page.mouse.down()
        deadline = time.monotonic() + 10
        while session.grabbed is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert session.grabbed == held and page.evaluate("__motes.grabbed") == held
        doomed.put([0, 1])  # two die: the held particle moves from index 4 to 2
        for k in range(1, 11):
            page.mouse.move(box["x"] + sx + 10 * k, box["y"] + sy - 5 * k)
            time.sleep(0.05)
        time.sleep(1.0)
        ids = session.shown_ids().tolist()
        assert ids == [2, 3, 4, 5, 6, 7, 8]
        moved = session.positions()[ids.index(held)] - grid[held]
        assert moved[0] > 0.1 and moved[1] > 0.05, "pulled right and up, as the cursor went"
        still = [i for i in ids if i != held]
        assert np.allclose(session.positions()[[ids.index(i) for i in still]], grid[still])
        doomed.put([held])
        page.wait_for_function("__motes.grabbed === -1", timeout=10_000)
        deadline = time.monotonic() + 10
        while session.mouse is not None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert session.mouse is None and session.system.n_forces == 0
        assert "particle 4 died" in page.evaluate("__motes.error")
        page.mouse.up()
        frame = page.evaluate("__motes.frameIndex")
        page.wait_for_function(f"__motes.frameIndex > {frame}", timeout=10_000)
        assert page.evaluate("__motes.particles") == 6 and not page.errors
        page.close()
    finally:
        server.stop()


def _inject(session: vsession.LiveSession, data: bytes) -> None:
    """Publishes ``data`` as the newest frame, as a broken server would."""
    with session.lock:
        session.latest = data
        session.version += 1
        listeners = list(session.listeners)
    for loop, event in listeners:
        loop.call_soon_threadsafe(event.set)


@needs_page
@pytest.mark.browser
def test_a_broken_frame_from_the_server_is_refused_by_the_page_which_goes_on(browser):
    conveyor = Conveyor()
    session = vsession.LiveSession(conveyor.system(), fps=30, on_frame=conveyor)
    server = vserver.Server(session).start()
    good = frame_bytes(0, 0.0, np.zeros((2, 3)), ids=np.array([5, 9]))
    header = struct.pack("<4sIIIIIdII", b"MOTF", 2, 0, 4_000_000_000, 3, 0, 0.0, 0, 0)
    unordered = bytearray(good)
    unordered[40 + 24 : 40 + 32] = struct.pack("<Q", 99)  # the first id above the second
    cases = [
        (header, "4,000,000,000 particles: more than this viewer draws"),
        (bytes(unordered), "is not above the one before it"),
        (good[:-4], "ends inside its ids"),
        (b"MOTX" + good[4:], "bad magic"),
    ]
    try:
        page = _open(browser, server.url)
        session.command({"type": "pause"})
        session.wait_idle()
        # a frame published just before the pause may still be on its way
        page.wait_for_function(f"__motes.frameIndex === {session.frame_index}", timeout=10_000)
        for data, why in cases:
            shown = page.evaluate("__motes.particles")
            _inject(session, data)
            page.wait_for_function(f"__motes.error.includes({json.dumps(why)})", timeout=10_000)
            assert page.evaluate("__motes.particles") == shown
        frame = page.evaluate("__motes.frameIndex")
        session.command({"type": "step"})
        page.wait_for_function(f"__motes.frameIndex === {frame + 1}", timeout=10_000)
        assert page.evaluate("__motes.particles") == len(Conveyor.ids_after(frame + 1))
        assert not page.errors
        page.close()
    finally:
        server.stop()
