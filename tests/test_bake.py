"""Bakes: the layout read without motes, checksums, refusals, kill and resume."""

from __future__ import annotations

import hashlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import motes


def sigint_as_at_a_terminal() -> None:
    """In the child, before exec: SIGINT back to its default disposition, so
    that Python installs its Ctrl-C handler even when this test run was
    started in the background (where the shell ignores SIGINT, and children
    inherit that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


ROOT = Path(__file__).resolve().parents[1]

SMALL = """
[simulation]
integrator = "{integrator}"
dtype = "{dtype}"
dt = 1e-3
duration = {duration}
fps = 50
seed = 4

[[particles]]
name = "spray"
shape = "sphere"
center = [0.0, 0.5, 0.0]
radius = 0.1
count = 300
velocity = [0.5, 2.0, 0.0]
velocity_spread = 0.3

[[particles]]
name = "chain"
shape = "line"
start = [0.0, 1.0, 0.0]
end = [0.5, 1.0, 0.0]
count = 6
mass = 0.05

[[springs]]
kind = "chain"
set = "chain"
stiffness = 200.0
damping = 0.05

[[pins]]
set = "chain"
indices = [0]

[[forces]]
type = "gravity"

[[forces]]
type = "drag"
k = 0.01

[[colliders]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
restitution = 0.5
friction = 0.2
"""


def small(integrator="symplectic_euler", dtype="float64", duration=0.4) -> motes.Scene:
    return motes.Scene.from_toml(
        SMALL.format(integrator=integrator, dtype=dtype, duration=duration), source="small.toml"
    )


def cli(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "motes", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def same_frames(a: Path, b: Path) -> None:
    fa = sorted(p.name for p in (a / "frames").iterdir())
    fb = sorted(p.name for p in (b / "frames").iterdir())
    assert fa == fb
    for name in fa:
        for f in sorted((a / "frames" / name).iterdir()):
            assert f.read_bytes() == (b / "frames" / name / f.name).read_bytes(), f"{name}/{f.name}"


def test_layout_is_readable_with_numpy_and_json_alone(tmp_path):
    scene = small()
    motes.bake(scene, tmp_path / "b")
    root = tmp_path / "b"
    manifest = json.loads((root / "manifest.json").read_text())
    assert manifest["format"] == "motes-bake" and manifest["status"] == "complete"
    assert manifest["motes_version"] == motes.__version__
    assert manifest["scene"]["text"] == scene.text
    assert manifest["frames_planned"] == 21 == len(manifest["frames"])
    assert manifest["format_version"] == 4 and manifest["particles"] == 306
    shapes = {"positions": [306, 3], "velocities": [306, 3], "ids": [306], "masses": [306]}
    dtypes = {"positions": "<f8", "velocities": "<f8", "ids": "<u8", "masses": "<f8"}
    # the plane's pose: where its point is, not turned (format version 4)
    shapes["colliders"], dtypes["colliders"] = [1, 7], "<f8"
    for record in manifest["frames"]:
        folder = root / "frames" / f"{record['index']:06d}"
        assert json.loads((folder / "frame.json").read_text()) == record
        assert record["particles"] == 306 and record["next_id"] == 306
        assert sorted(record["files"]) == sorted(shapes)
        assert sorted(p.name for p in folder.iterdir()) == sorted(
            [f"{name}.npy" for name in shapes] + ["frame.json"]
        )
        for name, info in record["files"].items():
            data = (folder / info["file"]).read_bytes()
            assert hashlib.sha256(data).hexdigest() == info["sha256"]
            a = np.load(folder / info["file"])
            assert list(a.shape) == info["shape"] == shapes[name]
            assert a.dtype.str == info["dtype"] == dtypes[name]
        # the scene's particles, numbered in the order the scene lists them
        assert np.load(folder / "ids.npy").tolist() == list(range(306))
        masses = np.load(folder / "masses.npy")
        assert masses[300] == np.inf and masses[301] == 0.05 and masses[0] == 1.0
    times = [r["time"] for r in manifest["frames"]]
    assert np.allclose(times, np.arange(21) / 50, rtol=0, atol=1e-12)
    assert sorted(p.name for p in (root / "static").iterdir()) == ["springs.npy"]
    springs = np.load(root / "static" / "springs.npy")
    assert springs.dtype == np.uint64
    assert springs.tolist() == [[300 + i, 301 + i] for i in range(5)]


@pytest.mark.parametrize(
    "integrator,dtype",
    [
        ("symplectic_euler", "float64"),
        ("symplectic_euler", "float32"),
        ("rk45", "float64"),
        ("verlet", "float64"),
    ],
)
def test_frames_are_the_states_of_a_plain_run(tmp_path, integrator, dtype):
    scene = small(integrator, dtype)
    bake = motes.bake(scene, tmp_path / "b")
    ps = scene.build()
    sim = scene.simulation
    for k in range(1, sim.frames):
        if integrator == "rk45":
            ps.advance(k / sim.fps - ps.time, "rk45", rtol=sim.rtol, atol=sim.atol)
        else:
            ps.advance(k / sim.fps - ps.time, integrator, dt=sim.dt)
        f = bake[k]
        assert f.time == ps.time
        assert np.array_equal(f.positions, ps.positions), f"frame {k}"
        assert np.array_equal(f.velocities, ps.velocities)
    assert bake[-1].positions.dtype == np.dtype(dtype)


def test_open_bake_reads_lazily(tmp_path):
    motes.bake(small(), tmp_path / "b")
    b = motes.open_bake(tmp_path / "b")
    assert len(b) == 21 and b.complete and b.n == 306 and b.dim == 3
    assert isinstance(b[3].positions, np.memmap)
    assert b[-1].index == 20
    assert [s["name"] for s in b.sets] == ["spray", "chain"]
    with pytest.raises(IndexError, match="out of range"):
        b[21]
    with pytest.raises(TypeError):
        b["3"]  # type: ignore[index]
    assert b.scene.n_particles == 306
    assert repr(b).startswith("Bake(")


def test_progress_is_reported_per_frame(tmp_path):
    seen = []
    motes.bake(small(duration=0.1), tmp_path / "b", progress=seen.append)
    assert [p.frame for p in seen] == list(range(6))
    assert seen[-1].particle_steps > 0 and seen[-1].time == pytest.approx(0.1)


def test_flow_bake_has_positions_only(tmp_path):
    scene = motes.Scene.load(ROOT / "scenes" / "flow.toml")
    text = scene.text.replace("duration = 12.566370614359172", "duration = 0.5")
    b = motes.bake(motes.Scene.from_toml(text), tmp_path / "f")
    assert b[3].velocities is None and b[3].positions.shape == (2000, 2)


def test_existing_folder_is_refused_unless_forced(tmp_path):
    out = tmp_path / "b"
    motes.bake(small(duration=0.05), out)
    with pytest.raises(motes.BakeError, match="exists already"):
        motes.bake(small(duration=0.05), out)
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(small(duration=0.05).text)
    r = cli("run", scene_file, "--out", out, "--no-progress")
    assert r.returncode == 2 and "--force" in r.stderr and "Traceback" not in r.stderr
    r = cli("run", scene_file, "--out", out, "--no-progress", "--force")
    assert r.returncode == 0, r.stderr
    # --force replaces bakes only
    other = tmp_path / "photos"
    other.mkdir()
    (other / "cat.jpg").write_bytes(b"x")
    r = cli("run", scene_file, "--out", other, "--force", "--no-progress")
    assert r.returncode == 2 and "not a bake" in r.stderr
    assert (other / "cat.jpg").exists()


def test_unwritable_bake_folder_is_refused_before_any_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("in the way")
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(small().text)
    r = cli("run", scene_file, "--out", blocker / "b", "--no-progress")
    assert r.returncode == 2 and "cannot be written" in r.stderr and "Traceback" not in r.stderr


def _corrupt(path: Path, how: str) -> None:
    data = bytearray(path.read_bytes())
    if how == "flip":
        data[-5] ^= 0x40
        path.write_bytes(bytes(data))
    else:
        path.write_bytes(bytes(data[: len(data) // 2]))


@pytest.mark.parametrize("how", ["flip", "truncate"])
def test_corruption_is_detected_on_open_and_resume_naming_the_frame(tmp_path, how):
    out = tmp_path / "b"
    motes.bake(small(duration=0.1), out)
    _corrupt(out / "frames" / "000003" / "velocities.npy", how)
    with pytest.raises(motes.BakeError, match=r"frame 3 .*velocities.npy"):
        motes.open_bake(out)
    motes.open_bake(out, verify=False)  # still openable on purpose
    r = cli("run", "--resume", out, "--no-progress")
    assert r.returncode == 2 and "frame 3" in r.stderr and "Traceback" not in r.stderr
    r = cli("export", out, "--format", "csv", "--out", tmp_path / "x.csv")
    assert r.returncode == 2 and "frame 3" in r.stderr


def test_corrupted_manifest_is_reported(tmp_path):
    out = tmp_path / "b"
    motes.bake(small(duration=0.05), out)
    (out / "manifest.json").write_text('{"format": "motes-bake", "frames": [')
    with pytest.raises(motes.BakeError, match="manifest.json: unreadable or corrupted"):
        motes.open_bake(out)


@pytest.mark.parametrize(
    "integrator,dtype",
    [("rk45", "float64"), ("symplectic_euler", "float32"), ("verlet", "float64")],
)
def test_resume_from_any_frame_gives_the_same_bits(tmp_path, integrator, dtype):
    full = tmp_path / "full"
    motes.bake(small(integrator, dtype), full)
    for keep in (1, 7):
        cut = tmp_path / f"cut{keep}"
        shutil.copytree(full, cut)
        # as if killed after frame keep-1: later frames gone, manifest behind
        for folder in sorted((cut / "frames").iterdir())[keep:]:
            shutil.rmtree(folder)
        manifest = json.loads((cut / "manifest.json").read_text())
        manifest["frames"] = manifest["frames"][: max(0, keep - 3)]
        manifest["status"] = "running"
        (cut / "manifest.json").write_text(json.dumps(manifest))
        (cut / "frames" / f".{keep:06d}.partial").mkdir()  # a frame in flight
        b = motes.resume(cut)
        assert b.complete
        same_frames(full, cut)
        assert not list((cut / "frames").glob(".*"))


def test_a_bake_killed_before_its_first_frame_resumes(tmp_path):
    full = tmp_path / "full"
    motes.bake(small(), full)
    cut = tmp_path / "cut"
    shutil.copytree(full, cut)
    for sub in ("frames", "static"):
        shutil.rmtree(cut / sub)
    manifest = json.loads((cut / "manifest.json").read_text())
    manifest.update(status="starting", frames=[], static={})
    (cut / "manifest.json").write_text(json.dumps(manifest))
    assert motes.resume(cut).complete
    same_frames(full, cut)


def test_kill_at_random_moments_then_resume_gives_the_same_bits(tmp_path):
    """Kills a real `motes run` with SIGKILL several times, resuming after
    each, and compares the result with a run never interrupted."""
    text = (ROOT / "scenes" / "vortex.toml").read_text().replace("duration = 5.0", "duration = 4.0")
    scene_file = tmp_path / "vortex.toml"
    scene_file.write_text(text)
    whole = tmp_path / "whole"
    start = time.perf_counter()
    r = cli("run", scene_file, "--out", whole, "--no-progress", timeout=600)
    assert r.returncode == 0, r.stderr
    uninterrupted = time.perf_counter() - start

    out = tmp_path / "killed"
    rng = random.Random(20261213)
    kills = 0
    for _ in range(3):
        args = (
            ["run", "--resume", out]
            if (out / "manifest.json").exists()
            else ["run", scene_file, "--out", out, "--force"]
        )
        proc = subprocess.Popen(
            [sys.executable, "-m", "motes", *map(str, args), "--no-progress"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        time.sleep(rng.uniform(0.1, 0.3) * uninterrupted)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            kills += 1
        proc.wait(timeout=60)
        proc.stderr.close()  # type: ignore[union-attr]
        if (out / "manifest.json").exists():
            # every frame on disk after a kill is whole and passes its checksum
            partial = motes.open_bake(out)
            assert all(np.isfinite(f.positions).all() for f in partial)
    assert kills >= 2, "the run ended before it could be killed"
    if (out / "manifest.json").exists():
        r = cli("run", "--resume", out, "--no-progress", timeout=600)
    else:
        r = cli("run", scene_file, "--out", out, "--force", "--no-progress", timeout=600)
    assert r.returncode == 0, r.stderr
    assert motes.open_bake(out).complete
    same_frames(whole, out)


def test_cli_bake_then_open(tmp_path):
    r = cli(
        "run", ROOT / "scenes" / "chain.toml", "--out", tmp_path / "chain.bake", "--no-progress"
    )
    assert r.returncode == 0, r.stderr
    assert "wrote 361 frames" in r.stdout
    b = motes.open_bake(tmp_path / "chain.bake")
    # the chain hangs from its pinned end: that particle never moves
    assert np.array_equal(b[-1].positions[0], [0.0, 2.0, 0.0])
    assert b[-1].positions[:, 1].min() < 1.5


def test_resume_takes_no_scene(tmp_path):
    r = cli("run", ROOT / "scenes" / "chain.toml", "--resume", tmp_path)
    assert r.returncode == 2 and "--resume DIR takes no scene" in r.stderr
    r = cli("run", "--resume", tmp_path / "nothing")
    assert r.returncode == 2 and "no such bake folder" in r.stderr


def test_ctrl_c_keeps_the_frames_and_marks_the_bake_interrupted(tmp_path):
    out = tmp_path / "b"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "motes",
            "run",
            ROOT / "scenes" / "vortex.toml",
            "--out",
            out,
            "--no-progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=sigint_as_at_a_terminal,
    )
    deadline = time.monotonic() + 60
    while not (out / "frames" / "000005").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the run ended before the signal arrived")
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err
    b = motes.open_bake(out)
    assert b.manifest["status"] == "interrupted" and 5 <= len(b) < 151
    assert len(b.manifest["frames"]) == len(b), "the manifest lists every frame written"
    assert motes.resume(out).complete


def test_run_without_out_runs_and_writes_nothing(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "motes",
            "run",
            str(ROOT / "scenes" / "chain.toml"),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert "nothing is written" in r.stdout and "simulated time  6.000 s" in r.stdout
    assert list(tmp_path.iterdir()) == []
