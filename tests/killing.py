"""Kill -9 at chosen frames: the loop that the bake tests of resuming share.

:func:`kill_at_frames` starts a real ``motes run`` writing a bake, waits
until a given frame folder exists, kills the process with SIGKILL, checks
what it left, and goes on with ``--resume``; the caller then finishes the
bake and compares it with one never interrupted.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import motes

__all__ = ["kill_at_frames"]


def kill_at_frames(
    command: Callable[..., list[str]],
    start: Sequence[object],
    resume: Sequence[object],
    out: Path,
    targets: Iterable[int],
    *,
    wait: float = 60.0,
    check: Callable[[motes.Bake, int], None] | None = None,
) -> int:
    """For each frame index of ``targets`` (ascending): runs ``command(*start)``
    (the first time, while ``out`` has no manifest) or ``command(*resume)``,
    waits up to ``wait`` s for ``out/frames/NNNNNN`` of that index, and kills
    the process with SIGKILL if it still runs. After each, the bake left is
    opened (every frame whole and checked) and must not be complete;
    ``check(bake, target)`` may look further. Returns how many runs were
    killed (a run that ended first was not)."""
    kills = 0
    for target in targets:
        args = resume if (out / "manifest.json").exists() else start
        proc = subprocess.Popen(command(*args), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            deadline = time.monotonic() + wait
            while not (out / "frames" / f"{target:06d}").exists() and time.monotonic() < deadline:
                if proc.poll() is not None:
                    break
                time.sleep(0.002)
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGKILL)
                kills += 1
        finally:
            proc.wait(timeout=60)
            if proc.stderr is not None:
                proc.stderr.close()
        left = motes.open_bake(out)  # every frame left is whole and checked
        assert not left.complete
        if check is not None:
            check(left, target)
    return kills
