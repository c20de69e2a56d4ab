"""The viewer's wire protocol: the binary frame and topology messages the
server sends (documented in ``web/src/frame.ts`` and ``docs/viewer.md``),
checked before they are sent, and the JSON commands the page sends (and the
query of a bake's frame request), each checked before it is used.

A frame holds the particles alive in it: their count changes from frame to
frame, and their ids (uint64, ascending) come with them unless they are
0..n-1. What else a frame carries is what the page asked for
(:class:`Include`): velocities, speeds ``|v|``, and named per-particle
attributes of width 1 to :data:`MAX_WIDTH`.
"""

from __future__ import annotations

import json
import math
import re
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motes._errors import InputError
from motes.viewer.parameters import Param, describe_range, in_range

__all__ = [
    "ATTRIBUTE_NAME",
    "BLOCK_HEADER",
    "FRAME_HEADER",
    "FRAME_VERSION",
    "MAX_ATTRIBUTES",
    "MAX_ID",
    "MAX_MESSAGE",
    "MAX_PARTICLES",
    "MAX_SPRINGS",
    "MAX_WIDTH",
    "TOPOLOGY_HEADER",
    "DEFAULT_INCLUDE",
    "CommandError",
    "DecodedFrame",
    "FrameError",
    "Include",
    "decode_frame",
    "decode_topology",
    "frame_bytes",
    "parse_command",
    "parse_include_query",
    "topology_bytes",
]

MAX_MESSAGE = 4096  # bytes of one command from the page
FRAME_VERSION = 2
TOPOLOGY_VERSION = 2
FRAME_HEADER = struct.Struct("<4sIIIIIdII")  # 40 bytes
BLOCK_HEADER = struct.Struct("<II")  # an attribute block: width, name length
TOPOLOGY_HEADER = struct.Struct("<4sIII")  # 16 bytes
FLAG_VELOCITIES, FLAG_IDS, FLAG_SPEEDS = 1, 2, 4
MAX_PARTICLES = 1 << 24
"""The most particles one frame carries (16,777,216): the page's buffers for
them take about 0.5 GB; a system beyond it is refused with a message."""
MAX_SPRINGS = 1 << 24
"""The most springs the topology carries."""
MAX_ATTRIBUTES = 16
"""The most attributes one frame carries."""
MAX_WIDTH = 16
"""The widest attribute a frame carries (values per particle)."""
MAX_ID = (1 << 53) - 1
"""The largest particle id sent: the page holds ids as exact doubles."""
ATTRIBUTE_NAME = re.compile(r"[a-z][a-z0-9_]{0,63}")
"""An attribute's name (as the engine's)."""


class FrameError(InputError):
    """A frame or topology that cannot be sent or read: too many particles,
    ids that are not ascending, an attribute of a bad name or shape, a
    message of the wrong size."""


# ---------------------------------------------------------------------------
# what a frame carries


@dataclass(frozen=True)
class Include:
    """What a page asks its frames to carry besides positions and ids."""

    velocities: bool = False
    """(n, dim) velocities (m/s)."""
    speed: bool = False
    """(n,) speeds |v| (m/s), computed from the velocities."""
    attributes: tuple[str, ...] = field(default=())
    """Names of per-particle attributes (those a frame lacks are left out)."""

    def union(self, other: Include) -> Include:
        """What either asks for (attributes in first-asked order, at most
        :data:`MAX_ATTRIBUTES`)."""
        names = list(dict.fromkeys((*self.attributes, *other.attributes)))
        return Include(
            self.velocities or other.velocities,
            self.speed or other.speed,
            tuple(names[:MAX_ATTRIBUTES]),
        )


DEFAULT_INCLUDE = Include(velocities=True)
"""What a frame carries where nobody asked: positions, ids and velocities."""


def _attribute_names(names: Any, what: str) -> tuple[str, ...]:
    if not isinstance(names, list) or len(names) > MAX_ATTRIBUTES:
        raise CommandError(f"{what} must be a list of at most {MAX_ATTRIBUTES} attribute names")
    for name in names:
        if not isinstance(name, str) or not ATTRIBUTE_NAME.fullmatch(name):
            raise CommandError(
                f"{what}: {_shown(name)} is not an attribute name ([a-z][a-z0-9_]*, up to 64)"
            )
    if len(set(names)) != len(names):
        raise CommandError(f"{what}: an attribute is named twice")
    return tuple(names)


def parse_include_query(query: Mapping[str, str]) -> Include:
    """The :class:`Include` of a bake frame request's query
    (``?velocities=0&speed=1&attributes=age,lifetime``; ``velocities``
    defaults to 1, ``speed`` to 0, ``attributes`` to none; ``token`` is the
    guard's); ``CommandError`` for anything else."""
    flags = {}
    for key, default in (("velocities", "1"), ("speed", "0")):
        value = query.get(key, default)
        if value not in ("0", "1"):
            raise CommandError(f"{key} must be 0 or 1, got {value[:20]!r}")
        flags[key] = value == "1"
    unknown = set(query) - {"velocities", "speed", "attributes", "token"}
    if unknown:
        raise CommandError(f"unknown query parameter {sorted(unknown)[0][:40]!r}")
    text = query.get("attributes", "")
    if len(text) > MAX_ATTRIBUTES * 65:
        raise CommandError(f"attributes: more than {MAX_ATTRIBUTES} attribute names")
    names = _attribute_names(text.split(",") if text else [], "attributes")
    return Include(flags["velocities"], flags["speed"], names)


# ---------------------------------------------------------------------------
# the binary formats (documented in web/src/frame.ts and docs/viewer.md)


def _ids_or_none(ids: np.ndarray | None, n: int) -> np.ndarray | None:
    """``ids`` as little-endian uint64, or None when they are 0..n-1 (then
    left out of the frame); ``FrameError`` unless (n,), ascending, <= MAX_ID."""
    if ids is None:
        return None
    a = np.asarray(ids)
    if a.shape != (n,) or a.dtype.kind not in "ui":
        raise FrameError(f"ids must be ({n},) integers, got {a.dtype} of shape {a.shape}")
    if n == 0:
        return None
    if n > 1 and not bool(np.all(a[1:] > a[:-1])):
        raise FrameError("particle ids must be strictly ascending")
    if a[0] < 0 or a[-1] > MAX_ID:
        raise FrameError(f"particle ids must be in [0, 2^53), got {a[0]}..{a[-1]}")
    a = a.astype("<u8", copy=False)
    if a[0] == 0 and a[-1] == n - 1:
        return None  # ascending from 0 to n-1: they are 0..n-1
    return a


def frame_bytes(
    index: int,
    t: float,
    positions: np.ndarray,
    velocities: np.ndarray | None = None,
    *,
    ids: np.ndarray | None = None,
    speeds: np.ndarray | None = None,
    attributes: Mapping[str, np.ndarray] | None = None,
) -> bytes:
    """A frame message: the 40-byte header, float32 positions, then, each if
    given, float32 velocities, uint64 ids (left out when they are 0..n-1),
    float32 speeds, and one block per attribute (width, name, float32
    values). ``FrameError`` when it cannot be one (see the module's text)."""
    if positions.ndim != 2 or positions.shape[1] not in (2, 3):
        raise FrameError(f"positions must be (n, 2) or (n, 3), got shape {positions.shape}")
    n, dim = positions.shape
    if n > MAX_PARTICLES:
        raise FrameError(
            f"{n:,} particles are more than the viewer shows in one frame ({MAX_PARTICLES:,})"
        )
    attributes = attributes or {}
    if len(attributes) > MAX_ATTRIBUTES:
        raise FrameError(
            f"{len(attributes)} attributes, more than a frame carries ({MAX_ATTRIBUTES})"
        )
    id_words = _ids_or_none(ids, n)
    flags = (
        (FLAG_VELOCITIES if velocities is not None else 0)
        | (FLAG_IDS if id_words is not None else 0)
        | (FLAG_SPEEDS if speeds is not None else 0)
    )
    parts = [
        FRAME_HEADER.pack(
            b"MOTF", FRAME_VERSION, index, n, dim, flags, float(t), len(attributes), 0
        )
    ]
    parts.append(np.ascontiguousarray(positions, dtype="<f4").tobytes())
    if velocities is not None:
        if velocities.shape != (n, dim):
            raise FrameError(f"velocities must be ({n}, {dim}), got shape {velocities.shape}")
        parts.append(np.ascontiguousarray(velocities, dtype="<f4").tobytes())
    if id_words is not None:
        parts.append(id_words.tobytes())
    if speeds is not None:
        if speeds.shape != (n,):
            raise FrameError(f"speeds must be ({n},), got shape {speeds.shape}")
        parts.append(np.ascontiguousarray(speeds, dtype="<f4").tobytes())
    for name, values in attributes.items():
        if not ATTRIBUTE_NAME.fullmatch(name):
            raise FrameError(f"{name[:70]!r} is not an attribute name")
        a = np.asarray(values)
        width = 1 if a.ndim == 1 else (a.shape[1] if a.ndim == 2 else 0)
        if a.shape[:1] != (n,) or not 1 <= width <= MAX_WIDTH or a.dtype.kind not in "fiu":
            raise FrameError(
                f"attribute {name!r} must be ({n},) or ({n}, k) numbers with k <= {MAX_WIDTH}, "
                f"got {a.dtype} of shape {a.shape}"
            )
        encoded = name.encode()
        parts.append(BLOCK_HEADER.pack(width, len(encoded)))
        parts.append(encoded + b"\0" * (-len(encoded) % 4))
        parts.append(np.ascontiguousarray(a, dtype="<f4").tobytes())
    return b"".join(parts)


@dataclass
class DecodedFrame:
    """A frame message read back (by :func:`decode_frame`)."""

    index: int
    time: float
    positions: np.ndarray
    """(n, dim) float32 (m)."""
    ids: np.ndarray
    """(n,) uint64 (0..n-1 where the message left them out)."""
    velocities: np.ndarray | None = None
    speeds: np.ndarray | None = None
    attributes: dict[str, np.ndarray] = field(default_factory=dict)
    """name -> (n,) or (n, k) float32."""

    @property
    def n(self) -> int:
        return int(self.positions.shape[0])


def decode_frame(data: bytes) -> DecodedFrame:
    """Reads a frame message with every check the page makes (sizes, bounds,
    ascending ids, attribute names); ``FrameError`` saying what is wrong."""
    if len(data) < FRAME_HEADER.size:
        raise FrameError(f"frame message of {len(data)} bytes is shorter than its header")
    magic, version, index, n, dim, flags, t, k, _ = FRAME_HEADER.unpack_from(data)
    if magic != b"MOTF":
        raise FrameError("not a frame message (bad magic)")
    if version != FRAME_VERSION:
        raise FrameError(f"frame format version {version}, expected {FRAME_VERSION}")
    if dim not in (2, 3):
        raise FrameError(f"dim {dim} is neither 2 nor 3")
    if n > MAX_PARTICLES:
        raise FrameError(
            f"a frame of {n:,} particles, more than the viewer shows ({MAX_PARTICLES:,})"
        )
    if k > MAX_ATTRIBUTES or flags & ~7:
        raise FrameError(
            f"a frame of {k} attributes and flags {flags:#x}: not one this viewer reads"
        )
    at = FRAME_HEADER.size

    def take(count: int, dtype: str, what: str) -> np.ndarray:
        nonlocal at
        size = count * np.dtype(dtype).itemsize
        if at + size > len(data):
            raise FrameError(f"frame message of {len(data)} bytes ends inside its {what}")
        a = np.frombuffer(data, dtype=dtype, count=count, offset=at)
        at += size
        return a

    x = take(n * dim, "<f4", "positions").reshape(n, dim)
    v = take(n * dim, "<f4", "velocities").reshape(n, dim) if flags & FLAG_VELOCITIES else None
    if flags & FLAG_IDS:
        ids = take(n, "<u8", "ids")
        if n and (ids[-1] > MAX_ID or (n > 1 and not bool(np.all(ids[1:] > ids[:-1])))):
            raise FrameError("the frame's particle ids are not ascending ids below 2^53")
    else:
        ids = np.arange(n, dtype=np.uint64)
    s = take(n, "<f4", "speeds") if flags & FLAG_SPEEDS else None
    attributes: dict[str, np.ndarray] = {}
    for _ in range(k):
        width, length = (int(w) for w in take(2, "<u4", "attribute header"))
        if not 1 <= width <= MAX_WIDTH or not 1 <= length <= 64:
            raise FrameError(f"an attribute of width {width} and name length {length}")
        raw = take(length + (-length % 4), "u1", "attribute name").tobytes()[:length]
        name = raw.decode("ascii", "replace")
        if not ATTRIBUTE_NAME.fullmatch(name) or name in attributes:
            raise FrameError(f"attribute name {name!r} is not one, or named twice")
        values = take(n * width, "<f4", f"attribute {name!r}")
        attributes[name] = values if width == 1 else values.reshape(n, width)
    if at != len(data):
        raise FrameError(f"frame message of {len(data)} bytes, expected {at}")
    return DecodedFrame(int(index), float(t), x, ids, v, s, attributes)


def topology_bytes(springs: np.ndarray) -> bytes:
    """The topology message: 16-byte header, then each spring's two ends as
    uint64 particle ids; ``FrameError`` for ids out of [0, 2^53) or too many."""
    pairs = np.asarray(springs)
    if pairs.size == 0:
        pairs = np.zeros((0, 2), dtype=np.uint64)
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.dtype.kind not in "ui":
        raise FrameError(f"springs must be (m, 2) particle ids, got {pairs.dtype} {pairs.shape}")
    if len(pairs) > MAX_SPRINGS:
        raise FrameError(f"{len(pairs):,} springs, more than the viewer draws ({MAX_SPRINGS:,})")
    if len(pairs) and (pairs.min() < 0 or pairs.max() > MAX_ID):
        raise FrameError("a spring names a particle id out of [0, 2^53)")
    words = np.ascontiguousarray(pairs, dtype="<u8")
    return TOPOLOGY_HEADER.pack(b"MOTT", TOPOLOGY_VERSION, len(words), 0) + words.tobytes()


def decode_topology(data: bytes) -> np.ndarray:
    """The (m, 2) uint64 spring ends of a topology message; ``FrameError``."""
    if len(data) < TOPOLOGY_HEADER.size:
        raise FrameError("topology message shorter than its header")
    magic, version, m, _ = TOPOLOGY_HEADER.unpack_from(data)
    if magic != b"MOTT" or version != TOPOLOGY_VERSION:
        raise FrameError("not a topology message of version 2")
    if m > MAX_SPRINGS or len(data) != TOPOLOGY_HEADER.size + 16 * m:
        raise FrameError(f"topology message of {len(data)} bytes for {m} springs")
    pairs = np.frombuffer(data, dtype="<u8", offset=TOPOLOGY_HEADER.size).reshape(m, 2)
    if m and pairs.max() > MAX_ID:
        raise FrameError("a spring names a particle id beyond 2^53")
    return pairs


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


COMMANDS: dict[str, set[str]] = {
    "play": set(),
    "pause": set(),
    "step": set(),
    "reset": set(),
    "release": set(),
    "grab": {"id", "point"},
    "drag": {"point"},
    "set": {"key", "value"},
    "include": {"velocities", "speed", "attributes"},
}
"""Each command the page may send, with its fields (all required)."""


def parse_command(raw: str | bytes, dim: int, params: dict[str, Param]) -> dict[str, Any]:
    """Checks one message from the page and returns the command it holds.

    Raises ``CommandError`` with a message for the page when the message is
    too long, not UTF-8 (the server passes undecodable bytes on as
    surrogate escapes), not JSON (or nested too deep to be a command), not
    an object, of an unknown type, or has a field of the wrong type or out
    of range; never another exception. A grab names its particle by id
    (whether it is alive is the session's to check); an ``include``
    becomes ``{"type": "include", "include": Include(...)}``.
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
    if kind not in COMMANDS:
        raise CommandError(
            f"unknown command type {kind[:40]!r}; valid: {', '.join(sorted(COMMANDS))}"
        )
    extra = set(m) - COMMANDS[kind] - {"type"}
    if extra:
        raise CommandError(f"{kind}: unknown field {sorted(extra)[0][:40]!r}")
    missing = COMMANDS[kind] - set(m)
    if missing:
        raise CommandError(f"{kind}: missing field {sorted(missing)[0]!r}")
    out: dict[str, Any] = {"type": kind}
    if kind == "grab":
        i = m["id"]
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i <= MAX_ID:  # any size
            raise CommandError("grab: id must be a particle id, an integer in [0, 2^53)")
        out["id"] = i
    if kind in ("grab", "drag"):
        out["point"] = _point(m["point"], dim)
    if kind == "include":
        for key in ("velocities", "speed"):
            if not isinstance(m[key], bool):
                raise CommandError(f"include: {key} must be true or false")
        names = _attribute_names(m["attributes"], "include: attributes")
        out["include"] = Include(m["velocities"], m["speed"], names)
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
