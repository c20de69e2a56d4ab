"""Property-based tests of the Python API: random calls with random
arguments succeed or raise a motes error, never another exception, a crash
or a hang. Hypothesis runs in a child process (tests/fuzz_api.py) so that a
crash (an abort, a segfault) fails this test instead of killing pytest;
the budget is bounded (300 derandomized examples, 5 s each at most).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytest.importorskip("hypothesis")

HERE = os.path.dirname(os.path.abspath(__file__))


def test_random_api_calls_succeed_or_raise_motes_errors():
    r = subprocess.run(
        [sys.executable, "-W", "ignore", os.path.join(HERE, "fuzz_api.py")],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, f"exit {r.returncode}\n{r.stdout[-4000:]}\n{r.stderr[-8000:]}"
    assert r.stdout.strip().endswith("ok")
