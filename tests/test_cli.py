"""The motes command, run as a user would: a real process, exit codes, output."""

import subprocess
import sys

import pytest

import motes


def motes_cli(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "motes", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_help():
    r = motes_cli("--help")
    assert r.returncode == 0
    assert "run" in r.stdout and "usage: motes" in r.stdout


def test_version():
    r = motes_cli("--version")
    assert r.returncode == 0
    assert r.stdout.strip() == f"motes {motes.__version__}"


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
    assert "steps           200" in out


def test_run_shows_a_progress_bar_on_stderr():
    r = motes_cli("run", "--duration", "0.05")
    assert r.returncode == 0
    assert "step" in r.stderr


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
