"""Thread count: set and read back, bad values refused, the variable checked."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import motes


def test_set_and_get():
    before = motes.get_num_threads()
    try:
        motes.set_num_threads(1)
        assert motes.get_num_threads() == 1
        motes.set_num_threads(3)
        assert motes.get_num_threads() == 3
    finally:
        motes.set_num_threads(before)


@pytest.mark.parametrize("bad", [0, -3])
def test_bad_counts(bad):
    with pytest.raises(motes.InputError, match=f"threads must be >= 1, got {bad}"):
        motes.set_num_threads(bad)
    with pytest.raises(TypeError):
        motes.set_num_threads("two")


def run_with(value):
    env = dict(os.environ, MOTES_NUM_THREADS=value)
    code = "import motes; print(motes.get_num_threads())"
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )


def test_the_environment_variable_sets_the_count():
    r = run_with("1")
    assert r.returncode == 0 and r.stdout.strip() == "1"


def test_a_bad_environment_variable_warns_and_uses_one_thread():
    r = run_with("lots")
    assert r.returncode == 0
    assert "MOTES_NUM_THREADS='lots' is not a whole number >= 1" in r.stderr
    assert r.stdout.strip() == "1"


def test_a_bad_environment_variable_is_a_warning_line_from_the_command():
    """The command says ``motes: warning: ...``, not Python's warning with
    a line of its own source."""
    script = Path(sys.executable).with_name("motes")
    commands = [[sys.executable, "-m", "motes", "--version"]]
    if script.exists():
        commands.append([str(script), "--version"])
    for variable, value in [("MOTES_NUM_THREADS", "lots"), ("MOTES_SIMD", "sse9")]:
        env = dict(os.environ, **{variable: value})
        for command in commands:
            r = subprocess.run(command, env=env, capture_output=True, text=True, timeout=60)
            assert r.returncode == 0, r.stderr
            assert r.stderr.startswith(f"motes: warning: {variable}"), r.stderr
            assert "RuntimeWarning" not in r.stderr and "import" not in r.stderr, r.stderr


def test_memory_bandwidth_is_measured():
    assert motes.memory_bandwidth(n=200_000, repeats=2) > 1e8  # bytes/s
