"""The motes command, run as a user would: a real process, exit codes, output."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motes
from motes import demo

ROOT = Path(__file__).resolve().parent.parent


def motes_cli(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "motes", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def summary_rows(out: str) -> dict[str, str]:
    """The rows of a run's summary (two spaces, a key, two or more spaces, a value)."""
    rows = {}
    for line in out.splitlines():
        m = re.fullmatch(r"  (\S(?:.*?\S)?)  +(\S.*)", line)
        if m:
            rows[m.group(1)] = m.group(2)
    return rows


def test_help():
    r = motes_cli("--help")
    assert r.returncode == 0
    assert "run" in r.stdout and "usage: motes" in r.stdout


def test_version():
    r = motes_cli("--version")
    assert r.returncode == 0
    levels = ", ".join(motes.simd_levels())
    assert r.stdout.strip() == (
        f"motes {motes.__version__}, SIMD {motes.simd_level()} (this CPU: {levels})"
    )


def test_run_help():
    r = motes_cli("run", "--help")
    assert r.returncode == 0
    assert "--integrator" in r.stdout


def test_run_default_scene_prints_a_summary():
    r = motes_cli("run", "--duration", "0.2", "--no-progress")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    for key in ("particles", "springs", "steps", "simulated time", "wall time", "energy"):
        assert key in out, out
    assert "2021 (1 pinned)" in out
    assert "0.200 s" in out
    # the steps are those the engine took: the same run by hand through the
    # public API, one advance per frame of the default scene
    steps = int(re.search(r"steps +(\d+)", out).group(1))
    sim = demo.load().simulation
    ps = demo.load(duration=0.2).build()
    taken = 0
    for k in range(1, round(0.2 * sim.fps) + 1):
        taken += ps.advance(k / sim.fps - ps.time, sim.integrator, dt=sim.dt).steps_accepted
    assert ps.time == pytest.approx(0.2, abs=1e-15)
    assert steps == taken and 200 <= steps < 200 + round(0.2 * sim.fps)


@pytest.mark.parametrize(
    "args, message",
    [
        (("run", "--integrator", "rk5"), "unknown integrator 'rk5'"),
        (("run", "--dt", "-1"), "--dt must be a positive number"),
        (("run", "--duration", "nan"), "--duration must be a positive number"),
        (("run", "--dt", "abc"), "invalid float value"),
        (("frobnicate",), "invalid choice"),
    ],
)
def test_bad_arguments_exit_2_without_a_traceback(args, message):
    r = motes_cli(*args)
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr


def test_a_run_that_blows_up_exits_1_with_a_message():
    r = motes_cli(
        "run", "--integrator", "euler", "--dt", "0.5", "--duration", "200", "--no-progress"
    )
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert "non-finite" in r.stderr and "Traceback" not in r.stderr


def test_no_command_prints_help_and_exits_2():
    r = motes_cli()
    assert r.returncode == 2
    assert "usage: motes" in r.stdout


def test_the_default_scene_is_the_file_shipped_in_the_package():
    r = motes_cli("validate", str(demo.path()))
    assert r.returncode == 0, r.stderr
    assert "2021 particles, 20 springs" in r.stdout
    scene = demo.load()
    assert scene.text == demo.text() and scene.simulation.seed == 0
    assert [s.name for s in scene.layout()] == ["spray", "chain"]
    # the settings of the command line replace the file's
    changed = demo.load(duration=1.5, dt=5e-4, integrator="rk4", seed=9).simulation
    assert (changed.duration, changed.dt, changed.integrator, changed.seed) == (1.5, 5e-4, "rk4", 9)
    assert np.array_equal(demo.build(seed=9).positions, demo.load(seed=9).build().positions)
    assert not np.array_equal(demo.build(seed=9).positions, demo.build().positions)


def test_a_setting_the_default_scene_refuses_names_the_option():
    r = motes_cli("run", "--seed", "-1")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--seed must be >= 0, got -1" in r.stderr


def test_run_without_out_runs_the_scene_frame_by_frame_to_its_end():
    r = motes_cli("run", str(ROOT / "scenes" / "chain.toml"), "--no-progress")
    assert r.returncode == 0, r.stderr
    scene = motes.Scene.load(ROOT / "scenes" / "chain.toml")
    ps = scene.build()
    sim = scene.simulation
    taken = sum(
        ps.advance(k / sim.fps - ps.time, sim.integrator, dt=sim.dt).steps_accepted
        for k in range(1, sim.frames)
    )
    rows = summary_rows(r.stdout)
    assert rows["simulated time"] == f"{sim.duration:.3f} s"
    assert rows["steps"] == f"{taken}"


def test_only_motes_bench_loads_the_bench_package():
    code = (
        "import sys, motes.cli\n"
        "motes.cli._parser()\n"
        f"assert motes.cli.main(['validate', {str(ROOT / 'scenes' / 'spray.toml')!r}]) == 0\n"
        "assert motes.cli.main(['schema']) == 0\n"
        "assert 'motes.bench' not in sys.modules, sorted(m for m in sys.modules if 'bench' in m)\n"
        "print('not loaded')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().endswith("not loaded")
    r = motes_cli("bench", "--help")
    assert r.returncode == 0 and "usage: motes bench" in r.stdout and "--quick" in r.stdout
    r = motes_cli("validate", "--quick", str(ROOT / "scenes" / "spray.toml"))
    assert r.returncode == 2 and "unrecognized arguments: --quick" in r.stderr
