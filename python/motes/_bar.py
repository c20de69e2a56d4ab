"""The command's progress bars: one tqdm bar on stderr, made the same way
by ``motes run``, ``motes render`` and ``motes sweep``."""

from __future__ import annotations

import sys
from typing import Any


def stderr_bar(total: int, unit: str, disable: bool, initial: int = 0) -> Any:
    """A tqdm bar of ``total`` items (``unit``) on stderr, from ``initial``
    done, that leaves no line behind; hidden when ``disable``."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit=unit,
        disable=disable,
        leave=False,
        dynamic_ncols=True,
        file=sys.stderr,
    )
