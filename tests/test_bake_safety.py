"""Bakes against data loss and bad bake folders: exports that replace only
exports, one writer at a time, a full disk, a checked manifest, checksums
over all that resume reads, and special files that hang nothing."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_bake import small

import motes

ROOT = Path(__file__).resolve().parents[1]


def cli(*args, timeout=60, **kw):
    return subprocess.run(
        [sys.executable, "-m", "motes", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        **kw,
    )


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` with its bytes."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def same_frames(a: Path, b: Path) -> None:
    fa = sorted(p.name for p in (a / "frames").iterdir())
    assert fa == sorted(p.name for p in (b / "frames").iterdir())
    for name in fa:
        for f in sorted((a / "frames" / name).iterdir()):
            assert f.read_bytes() == (b / "frames" / name / f.name).read_bytes(), f"{name}/{f.name}"


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """A small complete bake (11 frames), never changed: tests copy it."""
    out = tmp_path_factory.mktemp("safety") / "ref.bake"
    motes.bake(small(duration=0.2), out)
    return out


def cut(full: Path, to: Path, on_disk: int, listed: int) -> Path:
    """A copy of ``full`` as if killed: ``on_disk`` frames, of which the
    manifest lists ``listed``."""
    shutil.copytree(full, to)
    for folder in sorted((to / "frames").iterdir())[on_disk:]:
        shutil.rmtree(folder)
    manifest = json.loads((to / "manifest.json").read_text())
    manifest["frames"] = manifest["frames"][:listed]
    manifest["status"] = "running"
    (to / "manifest.json").write_text(json.dumps(manifest))
    return to


def edit_manifest(bake: Path, change) -> None:
    manifest = json.loads((bake / "manifest.json").read_text())
    change(manifest)
    (bake / "manifest.json").write_text(json.dumps(manifest))


def no_traceback(r) -> None:
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr


# -- 1. export --force ----------------------------------------------------


def test_export_force_never_deletes_the_source_bake(baked, tmp_path):
    bake = shutil.copytree(baked, tmp_path / "my.bake")
    before = snapshot(bake)
    for out in (bake, bake / "frames" / "x", bake / "frames", tmp_path, tmp_path / "link"):
        if out.name == "link":
            out.symlink_to(bake)
        for fmt in ("ply", "csv"):
            r = cli("export", bake, "--format", fmt, "--out", out, "--force")
            assert r.returncode == 2, (out, r.stderr)
            assert "the bake being exported" in r.stderr and str(out) in r.stderr
            no_traceback(r)
    assert snapshot(bake) == before
    motes.open_bake(bake)


def test_export_force_refuses_a_folder_or_file_that_is_not_an_export(baked, tmp_path):
    project = tmp_path / "project"
    (project / "src").mkdir(parents=True)
    (project / "src" / "main.py").write_text("print('mine')\n")
    notes = tmp_path / "notes.csv"
    notes.write_text("mine\n")
    other = shutil.copytree(baked, tmp_path / "other.bake")  # a bake is not an export
    cases = [(project, "ply"), (project, "vtk"), (notes, "csv"), (other, "vtk"), (project, "csv")]
    for out, fmt in cases:
        before = snapshot(tmp_path)
        r = cli("export", baked, "--format", fmt, "--out", out, "--force")
        assert r.returncode == 2, (out, fmt, r.stderr)
        assert str(out) in r.stderr and "motes: error:" in r.stderr
        no_traceback(r)
        assert snapshot(tmp_path) == before


def test_export_force_replaces_only_an_earlier_export_of_the_same_format(baked, tmp_path):
    ply = tmp_path / "ply"
    assert cli("export", baked, "--format", "ply", "--out", ply).returncode == 0
    first = snapshot(ply)
    (ply / "frame_000000.ply").write_bytes(b"stale")  # an export's own file: replaced
    r = cli("export", baked, "--format", "ply", "--out", ply, "--force")
    assert r.returncode == 0, r.stderr
    assert snapshot(ply) == first
    # another kind of export in the way, or a file of the user's inside it: kept
    r = cli("export", baked, "--format", "vtk", "--out", ply, "--force")
    assert r.returncode == 2 and "not an earlier vtk export" in r.stderr
    (ply / "render.blend").write_bytes(b"mine")
    r = cli("export", baked, "--format", "ply", "--out", ply, "--force")
    assert r.returncode == 2 and "render.blend" in r.stderr
    assert (ply / "render.blend").read_bytes() == b"mine"
    # a file export changed since it was written is not replaced either
    csv = tmp_path / "x.csv"
    motes.export(baked, "csv", csv)
    motes.export(baked, "csv", csv, force=True)
    csv.write_text(csv.read_text() + "edited\n")
    with pytest.raises(motes.InputError, match="has changed since"):
        motes.export(baked, "csv", csv, force=True)


# -- 2. concurrent writers --------------------------------------------------


def _slow_scene(tmp_path: Path) -> Path:
    """A scene whose bake takes long enough (about a third of a second,
    after a start of about as long) that two runs started together overlap."""
    text = small(duration=2.0).text.replace("count = 300", "count = 2000")
    scene = tmp_path / "slow.toml"
    scene.write_text(text)
    return scene


def _pair(args: list) -> list[subprocess.CompletedProcess]:
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "motes", *map(str, args), "--no-progress"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=120)
        results.append(subprocess.CompletedProcess(p.args, p.returncode, out, err))
    return results


def _one_winner(results, out: Path, replaces: bool = False) -> None:
    codes = sorted(r.returncode for r in results)
    if replaces and codes == [0, 0]:
        # --force and --resume: the second began after the first had finished,
        # and replaced the bake, or found it complete; as if run one after the other
        codes = [0, 2]
        results = [results[0], subprocess.CompletedProcess([], 2, "", "exists already")]
    assert codes == [0, 2], [r.stderr for r in results]
    loser = next(r for r in results if r.returncode == 2)
    # refused by the lock while the winner writes; or, if the loser was
    # scheduled so late that the winner had finished, by the finished bake
    assert (
        "another motes is writing this bake (pid " in loser.stderr
        or "exists already" in loser.stderr
    ), loser.stderr
    no_traceback(loser)
    assert not list((out / "frames").glob(".*")), "a .partial was left"
    assert not list(out.parent.glob(f".{out.name}.lock")), "the lock file was left"
    assert motes.open_bake(out).complete


def test_concurrent_writers_one_wins_the_other_is_refused_cleanly(tmp_path):
    scene = _slow_scene(tmp_path)
    reference = tmp_path / "reference"
    motes.bake(motes.Scene.load(scene), reference)
    for i in range(10):
        out = tmp_path / f"b{i}"
        _one_winner(_pair(["run", scene, "--out", out]), out)
        same_frames(reference, out)
    # --force over an existing bake, and --resume of a killed one, likewise
    for i in range(2):
        out = tmp_path / f"b{i}"
        _one_winner(_pair(["run", scene, "--out", out, "--force"]), out, replaces=True)
        same_frames(reference, out)
    for i in range(2):
        out = cut(reference, tmp_path / f"r{i}", on_disk=20, listed=10)
        _one_winner(_pair(["run", "--resume", out]), out, replaces=True)
        same_frames(reference, out)


def test_a_bake_being_written_is_refused_naming_the_holder(baked, tmp_path):
    from motes.bakes.lock import BakeLock

    scene = tmp_path / "s.toml"
    scene.write_text(motes.open_bake(baked).manifest["scene"]["text"])
    out = cut(baked, tmp_path / "b", on_disk=4, listed=2)
    before = snapshot(out)
    with BakeLock(out):  # this process writes it
        for args in (
            ["run", scene, "--out", tmp_path / "b"],
            ["run", scene, "--out", tmp_path / "b", "--force"],
            ["run", "--resume", tmp_path / "b"],
        ):
            r = cli(*args, "--no-progress")
            assert r.returncode == 2, r.stderr
            assert f"another motes is writing this bake (pid {os.getpid()} on " in r.stderr
            no_traceback(r)
        with pytest.raises(motes.BakeError, match="another motes is writing"):
            motes.resume(out)
        with pytest.raises(motes.BakeError, match="another motes is writing"):
            motes.bake(scene, out, force=True)
    assert snapshot(out) == before
    assert motes.resume(out).complete  # and once it is let go, it resumes


def test_a_killed_writer_leaves_no_lock_that_blocks(tmp_path):
    scene = _slow_scene(tmp_path)
    out = tmp_path / "b"
    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", "run", scene, "--out", out, "--no-progress"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 30
    while not (out / "frames" / "000002").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert (tmp_path / ".b.lock").exists()  # left behind, but the kernel let the lock go
    r = cli("run", "--resume", out, "--no-progress")
    assert r.returncode == 0, r.stderr
    assert motes.open_bake(out).complete and not (tmp_path / ".b.lock").exists()


# -- 3. full disk -------------------------------------------------------------


def _limited(limit: int):
    def preexec() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


def test_full_disk_names_the_file_and_leaves_a_bake_that_resumes(baked, tmp_path):
    """Runs `motes run` under every file size limit where a file of the bake
    changes from fitting to not, and checks what each leaves."""
    scene = tmp_path / "s.toml"
    scene.write_text(motes.open_bake(baked).manifest["scene"]["text"])
    sizes = sorted({p.stat().st_size for p in baked.rglob("*") if p.is_file()})
    limits = sorted({0, 1} | {s - 1 for s in sizes} | {s for s in sizes[:-1]})
    outcomes = set()
    for limit in limits:
        out = tmp_path / f"b{limit}"
        r = cli("run", scene, "--out", out, "--no-progress", preexec_fn=_limited(limit))
        if r.returncode == 0:  # everything fitted
            same_frames(baked, out)
            continue
        assert r.returncode == 1, (limit, r.returncode, r.stderr)
        no_traceback(r)
        assert "motes: error:" in r.stderr and "could not write" in r.stderr, r.stderr
        assert str(out) in r.stderr and "File too large" in r.stderr, r.stderr
        assert not list(tmp_path.glob(".*.lock"))
        if not out.exists():  # it failed before the manifest: nothing left
            outcomes.add("nothing")
            continue
        copy = shutil.copytree(out, tmp_path / f"f{limit}")
        resumed = motes.resume(out)  # --resume continues it...
        assert resumed.complete
        same_frames(baked, out)
        assert motes.bake(scene, copy, force=True).complete  # ...and --force replaces it
        outcomes.add("resumed")
    assert outcomes == {"nothing", "resumed"}, outcomes


# -- 4. the manifest is checked -------------------------------------------------


def _refused(bake: Path, match: str, tmp_path: Path) -> None:
    with pytest.raises(motes.BakeError, match=match):
        motes.open_bake(bake)
    for args in (
        ["run", "--resume", bake, "--no-progress"],
        ["export", bake, "--format", "csv", "--out", tmp_path / f"{bake.name}.csv"],
    ):
        r = cli(*args)
        assert r.returncode == 2, r.stderr
        assert "motes: error:" in r.stderr
        no_traceback(r)


@pytest.mark.parametrize(
    "name,change,match",
    [
        ("no-static", lambda m: m.pop("static"), "static"),
        ("frames-a-string", lambda m: m.update(frames="x"), "frames"),
        ("dim-2", lambda m: m.update(dim=2), "header_sha256"),
        ("sets-a-number", lambda m: m.update(sets=3), "sets"),
        ("status-unknown", lambda m: m.update(status="done"), "status"),
        ("time-a-string", lambda m: m["frames"][2].update(time="0.1"), r"frames\[2\]\.time"),
        ("extra-key", lambda m: m.update(colour="red"), "colour"),
    ],
)
def test_manifest_is_validated_against_the_schema_naming_the_key(
    baked, tmp_path, name, change, match
):
    bake = shutil.copytree(baked, tmp_path / name)
    edit_manifest(bake, change)
    _refused(bake, match, tmp_path)


def test_manifest_is_checked_against_the_arrays(baked, tmp_path):
    # a dim that the arrays do not have (with its checksum made to match)
    from motes.bakes.schema import header_sha256

    bake = shutil.copytree(baked, tmp_path / "dim")

    def dim2(m):
        m["dim"] = 2
        m["header_sha256"] = header_sha256(m)

    edit_manifest(bake, dim2)
    _refused(bake, r"frames\[0\].*shape.*particles and dim give \[306, 2\]", tmp_path)
    # a frame beyond those planned
    extra = shutil.copytree(baked, tmp_path / "extra")
    n = motes.open_bake(extra).manifest["frames_planned"]
    shutil.copytree(extra / "frames" / f"{n - 1:06d}", extra / "frames" / f"{n:06d}")
    _refused(extra, "frames_planned", tmp_path)


# -- 5. checksums over what resume reads ---------------------------------------


def test_resume_refuses_a_frame_record_that_no_manifest_lists_once_edited(baked, tmp_path):
    bake = cut(baked, tmp_path / "cut", on_disk=6, listed=2)
    record = json.loads((bake / "frames" / "000004" / "frame.json").read_text())
    record["time"] += 0.01
    (bake / "frames" / "000004" / "frame.json").write_text(json.dumps(record))
    _refused(bake, r"frame 4 .*changed", tmp_path)


def test_resume_refuses_an_edited_scene_text(baked, tmp_path):
    bake = cut(baked, tmp_path / "cut", on_disk=6, listed=2)
    edit_manifest(
        bake,
        lambda m: m["scene"].update(text=m["scene"]["text"].replace("k = 0.01", "k = 0.02")),
    )
    _refused(bake, "header_sha256", tmp_path)


def test_a_frame_missing_beyond_the_manifest_list_is_a_bake_error(baked, tmp_path):
    bake = cut(baked, tmp_path / "cut", on_disk=8, listed=2)
    shutil.rmtree(bake / "frames" / "000005")
    _refused(bake, r"frame 5 is missing .* frame 6 is there", tmp_path)


# -- 6. special files -------------------------------------------------------------


SPECIALS = ["dev-zero", "dev-urandom", "fifo", "link-outside", "folder"]


def make_special(path: Path, how: str, outside: Path) -> None:
    """Replaces the file ``path`` by a special one."""
    data = path.read_bytes()
    path.unlink()
    if how == "dev-zero":
        path.symlink_to("/dev/zero")
    elif how == "dev-urandom":
        path.symlink_to("/dev/urandom")
    elif how == "fifo":
        os.mkfifo(path)
    elif how == "link-outside":  # the very same bytes, but outside the bake
        outside.write_bytes(data)
        path.symlink_to(outside)
    elif how == "folder":
        path.mkdir()


@pytest.mark.parametrize("how", SPECIALS)
def test_special_files_in_a_bake_are_refused_without_hanging(baked, tmp_path, how):
    bake = shutil.copytree(baked, tmp_path / "b")
    make_special(bake / "frames" / "000003" / "positions.npy", how, tmp_path / "outside.npy")
    match = r"frame 3 .*positions.npy: is"
    with pytest.raises(motes.BakeError, match=match):
        motes.open_bake(bake)
    lazy = motes.open_bake(bake, verify=False)
    with pytest.raises(motes.BakeError, match=match):
        _ = lazy[3].positions
    for args in (
        ["run", "--resume", bake, "--no-progress"],
        ["export", bake, "--format", "ply", "--out", tmp_path / "ply"],
    ):
        r = cli(*args, timeout=30)  # hanging fails the test with TimeoutExpired
        assert r.returncode == 2 and "frame 3" in r.stderr, r.stderr
        no_traceback(r)


def test_a_linked_frame_folder_or_manifest_is_refused(baked, tmp_path):
    bake = shutil.copytree(baked, tmp_path / "b")
    shutil.move(bake / "frames" / "000004", tmp_path / "elsewhere")
    (bake / "frames" / "000004").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(motes.BakeError, match=r"frames/000004 is not a folder \(a link"):
        motes.open_bake(bake, verify=False)
    other = shutil.copytree(baked, tmp_path / "c")
    make_special(other / "manifest.json", "fifo", tmp_path / "x")
    with pytest.raises(motes.BakeError, match="manifest.json: is a device, a FIFO"):
        motes.open_bake(other)


def test_npy_size_is_checked_against_its_header_before_reading(baked, tmp_path):
    bake = shutil.copytree(baked, tmp_path / "b")
    f = bake / "frames" / "000003" / "velocities.npy"
    f.write_bytes(f.read_bytes()[:-8])
    lazy = motes.open_bake(bake, verify=False)
    with pytest.raises(
        motes.BakeError, match=r"velocities.npy: 7464 bytes, but its header gives 7472"
    ):
        _ = lazy[3].velocities
    np.testing.assert_array_equal(lazy[2].velocities, motes.open_bake(baked)[2].velocities)


@pytest.mark.parametrize("how", ["device", "fifo"])
def test_validate_refuses_devices_and_fifos_without_hanging(tmp_path, how):
    target = Path("/dev/zero")
    if how == "fifo":
        target = tmp_path / "scene.toml"
        os.mkfifo(target)
    r = cli("validate", target, timeout=20)
    assert r.returncode == 2 and f"{target}" in r.stderr and "not a regular file" in r.stderr
    no_traceback(r)
