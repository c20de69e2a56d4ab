"""The motes command's options for people and programs, run as a real process:
--quiet, --json, --set, the progress bar on terminals only, a closed pipe,
Ctrl-C in a bake, resuming a complete bake, the default scene baked."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import numpy as np
import pytest

import motes
from motes import demo

ROOT = Path(__file__).resolve().parent.parent
CHAIN = ROOT / "scenes" / "chain.toml"


def motes_cli(*args, timeout=120, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "motes", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
    )


def sigint_as_at_a_terminal() -> None:
    """In the child: SIGINT back to its default, so that Python installs its
    Ctrl-C handler even when the tests run in the background."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def summary_rows(out: str) -> dict[str, str]:
    rows = {}
    for line in out.splitlines():
        m = re.fullmatch(r"  (\S(?:.*?\S)?)  +(\S.*)", line)
        if m:
            rows[m.group(1)] = m.group(2)
    return rows


def no_noise(err: str) -> None:
    for word in ("Traceback", "BrokenPipe", "Broken pipe", "Exception ignored"):
        assert word not in err, err


def steps_by_hand(scene: motes.Scene) -> int:
    """The steps of a run of ``scene`` frame by frame, through the public API."""
    ps = scene.build()
    sim = scene.simulation
    return sum(
        ps.advance(k / sim.fps - ps.time, sim.integrator, dt=sim.dt).steps_accepted
        for k in range(1, sim.frames)
    )


def edited(text: str, *changes: tuple[str, str]) -> str:
    """``text`` with each (old, new) replaced once, checked to be there."""
    for old, new in changes:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


# -- --quiet and --json ------------------------------------------------------


def test_quiet_prints_nothing_but_errors(tmp_path):
    r = motes_cli("run", "--duration", "0.1", "--quiet")
    assert r.returncode == 0 and r.stdout == "" and r.stderr == ""
    r = motes_cli(
        "run", CHAIN, "--out", tmp_path / "c.bake", "-q", "--set", "simulation.duration=0.1"
    )
    assert r.returncode == 0 and r.stdout == "" and r.stderr == ""
    assert len(motes.open_bake(tmp_path / "c.bake")) == 7  # frames 0 to 0.1 s at 60/s
    r = motes_cli("validate", CHAIN, "--quiet")
    assert r.returncode == 0 and r.stdout == "" and r.stderr == ""
    r = motes_cli(
        "export", tmp_path / "c.bake", "--format", "csv", "--out", tmp_path / "c.csv", "-q"
    )
    assert r.returncode == 0 and r.stdout == "" and r.stderr == ""
    assert (tmp_path / "c.csv").stat().st_size > 0
    # an error still says what is wrong, on stderr
    bad = tmp_path / "bad.toml"
    bad.write_text(CHAIN.read_text().replace("[simulation]", "[simulation]\nfrobs = 1", 1))
    r = motes_cli("validate", bad, "--quiet")
    assert r.returncode == 2 and r.stdout == "" and "unknown key `frobs`" in r.stderr


def test_quiet_and_json_exclude_each_other():
    r = motes_cli("run", "--quiet", "--json")
    assert r.returncode == 2 and "not allowed with" in r.stderr


def test_run_json_reports_the_steps_the_engine_took():
    r = motes_cli("run", CHAIN, "--json", "--set", "simulation.duration=0.5")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)  # one JSON document, nothing else
    scene = motes.Scene.from_toml(
        edited(CHAIN.read_text(), ("duration = 6.0", "duration = 0.5")), folder=ROOT / "scenes"
    )
    assert out["steps"] == steps_by_hand(scene)
    assert out["simulated_time"] == pytest.approx(0.5, abs=1e-12)
    assert out["frames"] == out["frames_planned"] == scene.simulation.frames
    assert out["particles"] == scene.n_particles and out["interrupted"] is False
    assert out["springs"] == len(scene.springs())


def test_validate_json_lists_each_file_and_each_problem_with_its_place(tmp_path):
    text = CHAIN.read_text()
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("dt")) + 1
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("\ndt = ", "\ndt = -", 1))
    r = motes_cli("validate", CHAIN, bad, "--json")
    assert r.returncode == 2
    out = json.loads(r.stdout)
    assert out["valid"] is False
    good, wrong = out["files"]
    assert good["valid"] and good["particles"] == motes.Scene.load(CHAIN).n_particles
    assert not wrong["valid"]
    (problem,) = wrong["problems"]
    assert problem["path"] == "simulation.dt" and problem["line"] == at
    assert problem["column"] == len("dt = ") + 1 and "must be > 0" in problem["message"]


def test_export_json_names_what_it_wrote(tmp_path):
    motes.bake(motes.Scene.load(CHAIN, overrides={"simulation.duration": 0.1}), tmp_path / "b")
    r = motes_cli("export", tmp_path / "b", "--format", "ply", "--out", tmp_path / "ply", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["frames"] == 7 and out["format"] == "ply"
    assert sorted(p.name for p in (tmp_path / "ply").glob("frame_*.ply")) == [
        f"frame_{k:06d}.ply" for k in range(7)
    ]
    assert Path(out["written"]) == tmp_path / "ply"


def test_an_error_in_json_mode_is_a_json_document_too():
    r = motes_cli("run", "--json", "--set", "simulation.dt=-1")
    assert r.returncode == 2
    out = json.loads(r.stdout)
    assert out["error"]["exit_code"] == 2
    (problem,) = out["error"]["problems"]
    assert problem["path"] == "simulation.dt" and problem["source"] == "--set simulation.dt=-1"


# -- --set -------------------------------------------------------------------


def test_set_changes_the_scene_as_an_edit_of_the_file_would(tmp_path):
    sets = ("simulation.duration=0.25", "springs[0].stiffness=50", "particles.chain.mass=0.2")
    r = motes_cli(
        "run",
        CHAIN,
        "--out",
        tmp_path / "b",
        "--no-progress",
        *sum((("--set", s) for s in sets), ()),
    )
    assert r.returncode == 0, r.stderr
    text = CHAIN.read_text()
    assert "stiffness = 400.0" in text and "mass = 0.05" in text
    by_hand = motes.Scene.from_toml(
        edited(
            text,
            ("duration = 6.0", "duration = 0.25"),
            ("stiffness = 400.0", "stiffness = 50"),
            ("mass = 0.05", "mass = 0.2"),
        ),
        folder=ROOT / "scenes",
    )
    motes.bake(by_hand, tmp_path / "by_hand")
    a, b = motes.open_bake(tmp_path / "b"), motes.open_bake(tmp_path / "by_hand")
    assert len(a) == len(b) == 16
    for k in (1, len(a) - 1):
        assert np.array_equal(a[k].positions, b[k].positions)
        assert np.array_equal(a[k].velocities, b[k].velocities)
    # the bake keeps the scene it ran (with the changes), which --resume rebuilds
    assert a.scene.model == by_hand.model


@pytest.mark.parametrize(
    "assignment, message",
    [
        ("simulation.dt=-1", "--set simulation.dt=-1: simulation.dt: must be > 0"),
        ("simulation.integrator=rk5", "--set simulation.integrator=rk5: simulation.integrator:"),
        ("simulation.dtt=1", "simulation.dtt: unknown key `dtt`; did you mean `dt`?"),
        ("springs[0].stiffness=stiff", "springs[0].stiffness: expected a number"),
        ("forces[7].strength=1", "--set forces[7].strength=1: forces has"),
        ("particles.nothing.count=3", "particles has no entry named 'nothing'"),
        ("simulation.dt.x=1", "simulation.dt is the number"),
        ("simulation", "expected KEY=VALUE"),
        ("[0]=1", "the key must start with a name"),
    ],
)
def test_a_bad_set_names_the_key_and_exits_2(assignment, message):
    for command in (("run", CHAIN), ("validate", CHAIN), ("run",)):
        r = motes_cli(*command, "--set", assignment, "--quiet")
        assert r.returncode == 2, (command, r.stdout, r.stderr)
        assert message in r.stderr, r.stderr
        no_noise(r.stderr)


def test_a_problem_the_set_does_not_cause_keeps_its_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(CHAIN.read_text().replace("[simulation]", "[simulation]\nfrobs = 1", 1))
    line = bad.read_text().splitlines().index("frobs = 1") + 1
    r = motes_cli("validate", bad, "--set", "simulation.dt=-1")
    assert r.returncode == 2
    assert f"bad.toml:{line}:1: simulation.frobs: unknown key" in r.stderr
    assert "--set simulation.dt=-1: simulation.dt: must be > 0" in r.stderr


# -- the progress bar ---------------------------------------------------------


def _run_with_terminal_stderr(*args: str) -> tuple[int, str, str]:
    """Runs motes with stderr on a pseudo-terminal; (status, stdout, terminal text)."""
    leader, follower = pty.openpty()
    # a terminal of 24 lines of 100 columns (a new one has no size, where tqdm draws nothing)
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", *args],
        stdout=subprocess.PIPE,
        stderr=follower,
        text=True,
    )
    os.close(follower)
    seen = b""
    while True:
        ready, _, _ = select.select([leader], [], [], 60)
        if not ready:
            break
        try:
            chunk = os.read(leader, 65536)
        except OSError:  # the child closed the terminal (EIO)
            break
        if not chunk:
            break
        seen += chunk
    out, _ = proc.communicate(timeout=60)
    os.close(leader)
    return proc.returncode, out, seen.decode(errors="replace")


def test_the_progress_bar_shows_on_a_terminal_only():
    status, _, terminal = _run_with_terminal_stderr("run", "--duration", "0.5")
    assert status == 0
    assert "frame" in terminal and "particle-steps/s" in terminal, terminal
    # stderr to a pipe or a file (a log, CI): no bar, nothing at all
    r = motes_cli("run", "--duration", "0.5")
    assert r.returncode == 0 and r.stderr == ""
    # asked not to, even on a terminal
    status, _, terminal = _run_with_terminal_stderr("run", "--duration", "0.5", "--no-progress")
    assert status == 0 and "frame" not in terminal


# -- a closed pipe -----------------------------------------------------------


def _first_line_then_close(*args: str, **kwargs) -> tuple[subprocess.Popen, str, str]:
    """Runs motes, reads the first line of its stdout and closes the pipe
    (as ``motes ... | head -1`` does); (process, that line, stderr)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read()
    proc.wait(timeout=120)
    return proc, first, err


def test_a_closed_pipe_is_not_an_error():
    # the summary comes after a second of simulation, when the reader is gone
    proc, first, err = _first_line_then_close("run", "--duration", "2")
    assert first.startswith("motes run: default scene")
    assert proc.returncode == 0 and err == "", err


def test_a_closed_pipe_does_not_stop_a_bake(tmp_path):
    proc, first, err = _first_line_then_close("run", CHAIN, "--out", tmp_path / "b")
    assert proc.returncode == 0 and err == "", err
    assert motes.open_bake(tmp_path / "b").complete


def test_a_closed_pipe_in_validate_still_checks_every_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[simulation]\ndt = -1\n")
    files = [CHAIN] * 200 + [bad]  # more lines than a pipe holds unread
    proc, first, err = _first_line_then_close("validate", *map(str, files))
    assert first.startswith(f"{CHAIN}: valid")
    assert proc.returncode == 2, "the last file is still checked"
    assert "bad.toml: " in err
    no_noise(err)


# -- Ctrl-C, --resume ----------------------------------------------------------

# the default scene, cheap to write but slow to step: about 20 ms a frame
SLOW = ("--set", "particles.spray.count=20", "--dt", "1e-6", "--duration", "2")


def test_ctrl_c_says_how_many_frames_were_kept_and_how_to_go_on(tmp_path):
    out = tmp_path / "slow bake"  # a name the printed command must quote
    proc = subprocess.Popen(
        [sys.executable, "-m", "motes", "run", "--out", str(out), *SLOW],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=sigint_as_at_a_terminal,
    )
    deadline = time.monotonic() + 60
    while not (out / "frames" / "000004").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGINT)
    stdout, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the bake ended before the signal arrived")
    assert proc.returncode == 130, err
    no_noise(err)
    m = re.search(
        r"interrupted; (\d+) of (\d+) frames kept in .*; continue the bake with: (.*)", err
    )
    assert m, err
    kept, total, command = int(m.group(1)), int(m.group(2)), m.group(3)
    bake = motes.open_bake(out)
    assert kept == len(bake) >= 5 and total == 121 == bake.manifest["frames_planned"]
    assert bake.manifest["status"] == "interrupted"
    # the printed command, run as a shell would, finishes the bake
    assert command == f"motes run --resume '{out}'"
    r = subprocess.run(
        command.replace("motes", f"{sys.executable} -m motes", 1),
        shell=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    bake = motes.open_bake(out)
    assert bake.complete and len(bake) == total
    # the same bits as a run that was never interrupted, stepped by hand from
    # the default scene's text with the same changes
    scene = motes.Scene.from_toml(
        edited(
            demo.text(),
            ("count = 2000", "count = 20"),
            ("dt = 1e-3", "dt = 1e-6"),
            ("duration = 4.0", "duration = 2"),
        )
    )
    ps = scene.build()
    sim = scene.simulation
    for k in range(1, sim.frames):
        ps.advance(k / sim.fps - ps.time, sim.integrator, dt=sim.dt)
        if k in (kept - 1, kept, sim.frames - 1):
            assert np.array_equal(bake[k].positions, ps.positions), k


def test_resuming_a_complete_bake_says_it_is_complete(tmp_path):
    out = tmp_path / "b"
    motes.bake(motes.Scene.load(CHAIN, overrides={"simulation.duration": 0.1}), out)
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    r = motes_cli("run", "--resume", out)
    assert r.returncode == 0, r.stderr
    assert f"{out} is complete (7 of 7 frames, checksums verified); nothing to resume" in r.stdout
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before, "nothing was written"
    r = motes_cli("run", "--resume", out, "--json")
    assert json.loads(r.stdout)["complete"] is True


# -- the default scene ---------------------------------------------------------


def test_the_default_scene_can_be_baked(tmp_path):
    r = motes_cli("run", "--out", tmp_path / "d", "--duration", "0.2", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "default scene" in r.stdout and "wrote 13 frames" in r.stdout
    bake = motes.open_bake(tmp_path / "d")
    assert bake.complete and len(bake) == 13
    # the frames of the default scene, stepped by hand
    ps = demo.load(duration=0.2).build()
    sim = demo.load().simulation
    for k in range(1, 13):
        ps.advance(k / sim.fps - ps.time, sim.integrator, dt=sim.dt)
    assert np.array_equal(bake[12].positions, ps.positions)
    # and --resume of it knows its scene
    r = motes_cli("run", "--resume", tmp_path / "d")
    assert r.returncode == 0 and "is complete" in r.stdout


def test_a_scene_run_prints_the_summary_of_the_default_scene():
    default = summary_rows(motes_cli("run", "--duration", "0.1").stdout)
    r = motes_cli("run", CHAIN, "--set", "simulation.duration=0.1")
    assert r.returncode == 0, r.stderr
    rows = summary_rows(r.stdout)
    assert (
        list(rows)
        == list(default)
        == [
            "particles",
            "springs",
            "integrator",
            "steps",
            "simulated time",
            "wall time",
            "energy",
        ]
    )
    scene = motes.Scene.load(CHAIN)
    assert rows["particles"] == f"{scene.n_particles} (1 pinned)"
    assert rows["springs"] == f"{len(scene.springs())}"
    assert rows["simulated time"] == "0.100 s"


def test_validate_reports_a_set_each_file_cannot_take_and_checks_the_rest():
    spray = ROOT / "scenes" / "spray.toml"
    assert "[[springs]]" not in spray.read_text()
    r = motes_cli("validate", spray, CHAIN, "--set", "springs[0].stiffness=3", "--json")
    assert r.returncode == 2
    first, second = json.loads(r.stdout)["files"]
    assert not first["valid"] and "the scene has no springs" in first["problems"][0]["message"]
    assert second["valid"], "the chain has a springs[0]"
    assert "spray.toml: --set springs[0].stiffness=3: the scene has no springs" in r.stderr
