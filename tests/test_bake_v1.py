"""Bakes of format versions 1 and 2, as earlier releases wrote them: they
open, read, export and show in the viewer, checked as far as their version
allows (version 1: the schema, every array's sha256); resuming one is
refused, saying why.

``tests/data/v1_bake/`` is a real version-1 bake, made by an earlier
release (motes 0.1.0 before format version 2) from ``tests/data/v1_chain.toml``
(``scenes/chain.toml`` cut to 0.1 s, 7 frames)::

    cd tests/data && motes run v1_chain.toml --out v1_bake

``tests/data/v2_bake/`` is the same, made by the release that wrote format
version 2 (the last before version 3).

Their frames are compared with a bake of the same scene file made now
(format version 3): the engine gives the same bits, so they must be equal,
and so must what is read of them through version 3's accessors (ids,
masses, springs).
"""

from __future__ import annotations

import copy
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

import motes
from motes.viewer import server as vserver
from motes.viewer import session as vsession

DATA = Path(__file__).resolve().parent / "data"
V1 = DATA / "v1_bake"
V2 = DATA / "v2_bake"
"""A version-2 bake of the same scene, made by the release that wrote version 2."""
OLD = [V1, V2]
SCENE = DATA / "v1_chain.toml"
FRAMES = 7


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "motes", *args], capture_output=True, text=True, timeout=60
    )


@pytest.fixture(scope="module")
def now(tmp_path_factory) -> motes.Bake:
    """The same scene file baked now, in the format version this motes writes."""
    return motes.bake(SCENE, tmp_path_factory.mktemp("now") / "chain.bake")


@pytest.fixture
def v1(tmp_path) -> Path:
    """A copy of the version-1 bake that the test may change."""
    return Path(shutil.copytree(V1, tmp_path / "v1_bake"))


def _manifest(bake: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((bake / "manifest.json").read_text())
    return data


def _tree(bake: Path) -> dict[str, bytes]:
    return {str(p.relative_to(bake)): p.read_bytes() for p in bake.rglob("*") if p.is_file()}


def test_the_committed_bake_is_of_format_version_1_without_its_checksums():
    manifest = _manifest(V1)
    assert manifest["format_version"] == 1
    assert "header_sha256" not in manifest
    record = json.loads((V1 / "frames" / "000003" / "frame.json").read_text())
    assert set(record) == {"index", "time", "files", "solver"}
    assert manifest["scene"]["text"] == SCENE.read_text()


def test_the_committed_version_2_bake_is_of_format_version_2():
    manifest = _manifest(V2)
    assert manifest["format_version"] == 2 and "header_sha256" in manifest
    assert sorted(manifest["static"]) == ["masses", "springs"]
    record = json.loads((V2 / "frames" / "000003" / "frame.json").read_text())
    assert set(record) == {"index", "time", "files", "solver", "sha256"}
    assert sorted(record["files"]) == ["positions", "velocities"]
    assert manifest["scene"]["text"] == SCENE.read_text()


@pytest.mark.parametrize("old", OLD, ids=["v1", "v2"])
@pytest.mark.parametrize("verify", [True, False])
def test_bakes_of_format_versions_1_and_2_still_open(verify, old):
    bake = motes.open_bake(old, verify=verify)
    assert len(bake) == FRAMES and bake.complete and bake.version == int(old.name[1])
    assert bake.n == 21 and bake.dim == 3
    assert bake.scene.simulation.frames == FRAMES
    masses = np.load(old / "static" / "masses.npy")
    springs = np.load(old / "static" / "springs.npy")
    for frame in bake:
        # numpy's own reader of the file the record names
        raw = np.load(old / "frames" / f"{frame.index:06d}" / "positions.npy")
        assert np.array_equal(frame.positions, raw)
        assert frame.velocities is not None and frame.velocities.shape == (21, 3)
        # what version 3 frames hold, as these bakes imply it: n fixed, ids 0..n-1
        assert frame.n == 21 and frame.ids.tolist() == list(range(21))
        assert frame.ids.dtype == np.uint64 and frame.next_id == 21
        assert np.array_equal(frame.masses, masses)
        assert frame.attributes == {} and frame.ages is None and frame.carry is None
        assert np.array_equal(frame.springs, springs)
    assert np.array_equal(bake.masses, masses)
    assert np.array_equal(bake.springs, springs)
    assert np.array_equal(bake.spring_ids, springs.astype(np.uint64))


@pytest.mark.parametrize("where", OLD, ids=["v1", "v2"])
def test_frames_of_format_version_1_and_2_bakes_equal_those_baked_now(now, where):
    old = motes.open_bake(where)
    assert now.manifest["format_version"] == 4
    assert len(old) == len(now) == FRAMES
    assert old.times.tolist() == now.times.tolist()
    for a, b in zip(old, now, strict=True):
        assert a.time == b.time
        assert np.array_equal(a.positions, b.positions)
        assert np.array_equal(a.velocities, b.velocities)
        assert a.positions.dtype == b.positions.dtype
        assert a.record["solver"] == b.record["solver"]
        assert np.array_equal(a.ids, b.ids) and np.array_equal(a.masses, b.masses)
        assert np.array_equal(a.springs, b.springs)
    assert np.array_equal(old.masses, now.masses)
    assert np.array_equal(old.springs, now.springs)
    assert np.array_equal(old.spring_ids, now.spring_ids)


@pytest.mark.parametrize("where", OLD, ids=["v1", "v2"])
@pytest.mark.parametrize(
    "fmt, name", [("vtk", "vtk"), ("ply", "ply"), ("csv", "c.csv"), ("usd", "c.usda")]
)
def test_format_version_1_and_2_bakes_export_in_every_format(now, tmp_path, fmt, name, where):
    """``motes export`` of the version-1 or -2 bake writes what it writes for
    the same frames baked now, byte for byte (the export's marker, which
    names its source, aside)."""
    out1, out2 = tmp_path / "1" / name, tmp_path / "2" / name
    for bake, out in ((where, out1), (now.path, out2)):
        out.parent.mkdir()
        r = _cli("export", str(bake), "--format", fmt, "--out", str(out))
        assert r.returncode == 0, r.stderr
    got1, got2 = _tree(out1.parent), _tree(out2.parent)
    mine = {k for k in got1 if k.rsplit("/", 1)[-1].endswith("motes-export.json")}
    assert mine and set(got1) == set(got2)
    assert len(got1) > len(mine)
    for k in set(got1) - mine:
        assert got1[k] == got2[k], k


def test_the_viewer_serves_and_checks_the_frames_of_a_format_version_1_bake(v1, now):
    old = vsession.BakeSession(motes.open_bake(v1))
    new = vsession.BakeSession(now)
    assert old.info["frames"] == FRAMES and old.info["times"] == new.info["times"]
    for i in range(FRAMES):
        assert old.frame(i) == new.frame(i)
    # a frame file damaged after the bake was opened: the viewer's own check
    f = v1 / "frames" / "000004" / "velocities.npy"
    data = bytearray(f.read_bytes())
    data[-3] ^= 0x04
    f.write_bytes(bytes(data))
    with pytest.raises(motes.BakeError, match=r"frame 4 .*velocities\.npy is corrupted"):
        old.frame(4)


@pytest.mark.skipif(
    not (vserver.WEB / "index.html").exists(),
    reason="the viewer's page is not built (npm ci && npm run build in web/)",
)
def test_motes_view_serves_a_format_version_1_bake_and_refuses_a_damaged_frame(v1, now):
    server = vserver.Server(vsession.BakeSession(motes.open_bake(v1))).start()
    try:

        def get(path: str) -> httpx.Response:
            return httpx.get(
                f"http://127.0.0.1:{server.port}{path}",
                params={"token": server.token},
                timeout=10.0,
            )

        r = get("/api/frames/2")
        assert r.status_code == 200
        assert r.content == vsession.BakeSession(now).frame(2)
        f = v1 / "frames" / "000005" / "positions.npy"
        data = bytearray(f.read_bytes())
        data[-8] ^= 0x20
        f.write_bytes(bytes(data))
        r = get("/api/frames/5")
        assert r.status_code == 500 and b"MOTF" not in r.content
        assert "positions.npy is corrupted" in r.text
    finally:
        server.stop()


def _cut(bake: Path, keep: int) -> None:
    """Makes ``bake`` look like a version-1 run killed after ``keep`` frames."""
    for folder in sorted((bake / "frames").iterdir())[keep:]:
        shutil.rmtree(folder)
    manifest = _manifest(bake)
    manifest["frames"] = manifest["frames"][:keep]
    manifest["status"] = "interrupted"
    (bake / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")


def test_resuming_a_format_version_1_bake_is_refused_saying_why_and_what_to_do(v1, now):
    _cut(v1, 3)
    before = _tree(v1)
    r = _cli("run", "--resume", str(v1), "--no-progress")
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr
    assert str(v1) in r.stderr and "format version 1" in r.stderr
    assert "not covered by checksums" in r.stderr and "--force" in r.stderr
    assert "resuming" not in r.stdout  # refused before it starts
    with pytest.raises(motes.BakeError, match="format version 1.*--force"):
        motes.resume(v1)
    assert _tree(v1) == before  # nothing touched, no lock file left inside
    assert not any(p.name.endswith(".lock") for p in v1.parent.iterdir())
    # what the message says to do works: the scene baked again over it
    r = _cli("run", str(SCENE), "--out", str(v1), "--force", "--no-progress")
    assert r.returncode == 0, r.stderr
    again = motes.open_bake(v1)
    assert again.manifest["format_version"] == 4 and len(again) == FRAMES
    assert all(np.array_equal(a.positions, b.positions) for a, b in zip(again, now, strict=True))


# -- a damaged version-1 bake ------------------------------------------------------


def _flip(path: Path, at: int) -> None:
    data = bytearray(path.read_bytes())
    data[at] ^= 0x01
    path.write_bytes(bytes(data))


@pytest.mark.parametrize(
    "rel",
    [
        "frames/000000/positions.npy",
        "frames/000003/velocities.npy",
        "frames/000006/positions.npy",
        "static/masses.npy",
        "static/springs.npy",
    ],
)
def test_a_flipped_byte_in_an_array_of_a_format_version_1_bake_is_a_bake_error(v1, tmp_path, rel):
    _flip(v1 / rel, -2)  # in the data, past the header: still a valid .npy
    name = rel.rsplit("/", 1)[-1]
    with pytest.raises(motes.BakeError, match=rf"{name}: is corrupted"):
        motes.open_bake(v1)
    r = _cli("export", str(v1), "--format", "csv", "--out", str(tmp_path / "x.csv"))
    assert r.returncode == 2 and f"{name}: is corrupted" in r.stderr
    assert not (tmp_path / "x.csv").exists()


def _key_paths(data: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key of a JSON document, as found in the file (lists: every element)."""
    found = []
    if isinstance(data, dict):
        for k, v in data.items():
            found.append((*path, k))
            found += _key_paths(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            found.append((*path, i))
            found += _key_paths(v, (*path, i))
    return found


def _without(doc: Any, path: tuple[Any, ...]) -> Any:
    doc = copy.deepcopy(doc)
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    del parent[path[-1]]
    return doc


@pytest.mark.parametrize("rel", ["manifest.json", "frames/000002/frame.json"])
def test_every_key_removed_from_a_format_version_1_bake_is_a_bake_error_naming_it(v1, rel):
    """Each key of the manifest and of a frame record, removed in turn (the
    keys as the previous release wrote them, not as motes' schema lists them):
    ``BakeError`` from ``open_bake`` even unverified, naming the key or its
    place — or, for the last frame record of the manifest's list (which may
    lag behind the frames on disk), the bake's own frames, read from disk."""
    doc = json.loads((v1 / rel).read_text())
    original = (v1 / rel).read_text()
    whole = [(np.array(f.positions), np.array(f.velocities), f.time) for f in motes.open_bake(v1)]
    paths = [p for p in _key_paths(doc) if "text" not in p or p[-1] == "text"]
    assert len(paths) >= 15
    failures = []
    for path in paths:
        (v1 / rel).write_text(json.dumps(_without(doc, path), indent=1))
        try:
            got = [(f.positions, f.velocities, f.time) for f in motes.open_bake(v1)]
        except motes.BakeError as e:
            # a removed key is named; a removed list element shifts the next into its place
            key = path[-1] if isinstance(path[-1], str) else path[-2]
            if str(key) not in str(e):
                failures.append(f"{path}: the error does not name {key!r}: {e}")
        else:
            same = len(got) == len(whole) and all(
                np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]
                for a, b in zip(got, whole, strict=True)
            )
            if not same or path != ("frames", FRAMES - 1):
                failures.append(f"{path}: removed, and the bake still opened")
    (v1 / rel).write_text(original)
    motes.open_bake(v1)  # the copy itself was whole
    assert not failures, "\n".join(failures)


def test_a_format_version_1_manifest_with_a_key_it_never_had_is_a_bake_error(v1):
    manifest = _manifest(v1)
    manifest["header_sha256"] = "0" * 64  # a version-2 key: version 1 is no way round its checks
    (v1 / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(motes.BakeError, match="header_sha256: Extra inputs are not permitted"):
        motes.open_bake(v1)


def test_a_format_version_2_bake_relabelled_version_1_is_a_bake_error(tmp_path):
    """Turning a version-2 bake into a version 1 (to skip its checksums)
    takes more than its version number: its checksum keys are refused, in
    the manifest and in each frame.json."""
    bake = Path(shutil.copytree(DATA / "v2_bake", tmp_path / "relabelled"))
    manifest = _manifest(bake)
    manifest["format_version"] = 1
    (bake / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(motes.BakeError, match=r"sha256: Extra inputs are not permitted") as e:
        motes.open_bake(bake)
    assert "frames[0].sha256" in str(e.value)
    del manifest["header_sha256"]
    for record in manifest["frames"]:
        del record["sha256"]
    (bake / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(motes.BakeError, match=r"frame 0 .*frame\.json: sha256: Extra inputs"):
        motes.open_bake(bake)


@pytest.mark.parametrize("version", [0, 5, "1", True, None, 1.0])
def test_a_bake_of_a_format_version_this_motes_does_not_read_is_refused_naming_it(v1, version):
    manifest = _manifest(v1)
    manifest["format_version"] = version
    (v1 / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(
        motes.BakeError, match=r"format_version: .*reads bake format versions 1, 2, 3, 4"
    ):
        motes.open_bake(v1)
