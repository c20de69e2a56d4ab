"""The viewer's wire protocol: the binary frame and topology messages the
server sends (documented in ``web/src/frame.ts`` and ``docs/viewer.md``) and
the JSON commands the page sends, each checked before it is used.
"""

from __future__ import annotations

import json
import math
import struct
from typing import Any

import numpy as np

from motes.viewer.parameters import Param, describe_range, in_range

__all__ = [
    "FRAME_HEADER",
    "MAX_MESSAGE",
    "TOPOLOGY_HEADER",
    "CommandError",
    "frame_bytes",
    "parse_command",
    "topology_bytes",
]

MAX_MESSAGE = 4096  # bytes of one command from the page
FRAME_HEADER = struct.Struct("<4sIIIIId")  # 32 bytes
TOPOLOGY_HEADER = struct.Struct("<4sIII")  # 16 bytes


# ---------------------------------------------------------------------------
# the binary formats (documented in web/src/frame.ts and docs/viewer.md)


def frame_bytes(
    index: int, t: float, positions: np.ndarray, velocities: np.ndarray | None
) -> bytes:
    """A frame message: 32-byte header, then float32 positions (and velocities)."""
    n, dim = positions.shape
    flags = 1 if velocities is not None else 0
    parts = [FRAME_HEADER.pack(b"MOTF", 1, index, n, dim, flags, float(t))]
    parts.append(np.ascontiguousarray(positions, dtype="<f4").tobytes())
    if velocities is not None:
        parts.append(np.ascontiguousarray(velocities, dtype="<f4").tobytes())
    return b"".join(parts)


def topology_bytes(n: int, springs: np.ndarray) -> bytes:
    """The topology message: 16-byte header, then uint32 spring pairs."""
    pairs = np.ascontiguousarray(springs, dtype="<u4").reshape(-1, 2)
    return TOPOLOGY_HEADER.pack(b"MOTT", 1, n, len(pairs)) + pairs.tobytes()


# ---------------------------------------------------------------------------
# commands from the page


class CommandError(ValueError):
    """A command from the page that cannot be used; its text goes back to the page."""


def _shown(x: Any) -> str:
    """A short text of a JSON value for a message (no 400-digit numbers, no deep nesting)."""
    if isinstance(x, (dict, list)):
        return type(x).__name__ if not x else ("{...}" if isinstance(x, dict) else "[...]")
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) >= 10**40:
        return "a number of more than 40 digits"
    return json.dumps(x)[:40]


def _finite(x: Any, what: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise CommandError(f"{what} must be a finite number, got {_shown(x)}")
    try:
        value = float(x)
    except OverflowError:  # an integer beyond the float range
        value = math.inf
    if not math.isfinite(value):
        raise CommandError(f"{what} must be a finite number, got {_shown(x)}")
    return value


def _point(x: Any, dim: int) -> list[float]:
    if not isinstance(x, list) or len(x) != dim:
        raise CommandError(f"point must be a list of {dim} numbers")
    return [_finite(c, "point") for c in x]


def parse_command(raw: str | bytes, n: int, dim: int, params: dict[str, Param]) -> dict[str, Any]:
    """Checks one message from the page and returns the command it holds.

    Raises ``CommandError`` with a message for the page when the message is
    too long, not UTF-8 (the server passes undecodable bytes on as
    surrogate escapes), not JSON (or nested too deep to be a command), not
    an object, of an unknown type, or has a field of the wrong type or out
    of range; never another exception.
    """
    if isinstance(raw, bytes):
        raise CommandError("commands are JSON text, not binary")
    try:
        size = len(raw.encode())
    except UnicodeEncodeError:
        raise CommandError("command is not UTF-8 text") from None
    if size > MAX_MESSAGE:
        raise CommandError(f"command of {size} bytes is longer than {MAX_MESSAGE}")
    try:
        m = json.loads(raw)
    except RecursionError:
        raise CommandError("command is nested too deep to be a command") from None
    except ValueError:
        raise CommandError("command is not JSON") from None
    if not isinstance(m, dict) or not isinstance(m.get("type"), str):
        raise CommandError('a command is a JSON object with a "type"')
    kind = m["type"]
    allowed = {
        "play": set(),
        "pause": set(),
        "step": set(),
        "reset": set(),
        "release": set(),
        "grab": {"particle", "point"},
        "drag": {"point"},
        "set": {"key", "value"},
    }
    if kind not in allowed:
        raise CommandError(
            f"unknown command type {kind[:40]!r}; valid: {', '.join(sorted(allowed))}"
        )
    extra = set(m) - allowed[kind] - {"type"}
    if extra:
        raise CommandError(f"{kind}: unknown field {sorted(extra)[0][:40]!r}")
    missing = allowed[kind] - set(m)
    if missing:
        raise CommandError(f"{kind}: missing field {sorted(missing)[0]!r}")
    out: dict[str, Any] = {"type": kind}
    if kind == "grab":
        i = m["particle"]
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < n:  # any size of int
            raise CommandError(f"grab: particle must be an index in [0, {n})")
        out["particle"] = i
    if kind in ("grab", "drag"):
        out["point"] = _point(m["point"], dim)
    if kind == "set":
        key = m["key"]
        if not isinstance(key, str) or key not in params:
            raise CommandError(f"set: unknown parameter {_shown(key)}")
        p = params[key]
        value = m["value"]
        if p["kind"] == "choice":
            if value not in p["choices"]:
                raise CommandError(f"{p['label']}: expected one of {', '.join(p['choices'])}")
        elif p["kind"] == "vector":
            value = _point(value, dim)
        else:
            value = _finite(value, p["label"])
            if not in_range(p, value):
                raise CommandError(f"{p['label']} must be in {describe_range(p)}, got {value:g}")
        out["key"], out["value"] = key, value
    return out
