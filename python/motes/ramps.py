"""Ramps over normalised age: a particle's drawn colour and size over its life.

A ramp is a piecewise-linear function of the normalised age
``a = age / lifetime`` in [0, 1], given by keys ``(position, value)``:
positions strictly increasing in [0, 1]; between two keys the value is
linear in ``a``; before the first key it is the first key's value and after
the last the last's (held, as Houdini's, Blender's and Niagara's ramps do).
An immortal particle (``lifetime = inf``) and one without an age draw the
value at 0; a particle past its lifetime the value at 1.

Two ramps are drawn (:class:`Ramps`), both for drawing only (the physics
never reads them):

- ``color``: RGB in [0, 1] (three numbers a key); where it is set, the
  viewer colours each particle by it (the colour mode "color over life"),
  either as it is (``color_blend = "replace"``, Houdini's and Blender's
  colour ramps) or times the particle's own ``color`` attribute
  (``"multiply"``, Niagara's "scale color": red and green sparks both fade);
- ``size``: a factor (>= 0, no unit) on each particle's drawn diameter
  (twice its ``radius``, or its set's ``particle_radius``).

They come from a scene's ``[ramps]`` table (``color = [[a, r, g, b],
...]``, ``size = [[a, s], ...]``), from Python (``motes.Ramps(color=[(0.0,
(1.0, 0.9, 0.5)), (1.0, (0.3, 0.0, 0.0))], size=[(0.0, 1.0), (1.0, 0.0)])``
given to ``motes.view``), and a bake records them in its manifest. The
numpy evaluator here (:meth:`Ramp.at`, :meth:`Ramp.over_life`) is the
viewer's rule, for plots of one's own.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from motes._errors import InputError

__all__ = ["BLENDS", "KINDS", "Ramp", "Ramps", "normalised_age", "row_problems"]

BLENDS = ("replace", "multiply")
"""How a colour ramp meets a particle's own ``color``: in its place, or times it."""

Kind = Literal["color", "size"]
KINDS: dict[str, tuple[int, float, float]] = {
    "color": (3, 0.0, 1.0),
    "size": (1, 0.0, math.inf),
}
"""Each ramp's width (numbers a key) and the range of its values."""
MAX_KEYS = 256
"""The most keys a ramp has (a scene's, a bake's, the page's)."""


def normalised_age(ages: npt.ArrayLike, lifetimes: npt.ArrayLike) -> np.ndarray:
    """``age / lifetime`` of each particle, clamped to [0, 1]: an immortal
    particle (``lifetime = inf``) is 0, a lifetime of 0 is 1, and 0 / 0 is 0
    (the viewer's rule)."""
    age = np.asarray(ages, dtype=np.float64)
    life = np.asarray(lifetimes, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = age / life
    a = np.where(np.isnan(a), 0.0, np.clip(a, 0.0, 1.0))
    out: np.ndarray = a
    return out


def row_problems(rows: Sequence[Sequence[float]], kind: str) -> list[tuple[tuple[int, ...], str]]:
    """What is wrong with the keys of a ``kind`` ramp given as rows
    ``[position, value...]`` (a scene's and a bake's form): a list of
    (path within the rows, message), empty when they are a ramp."""
    width, lo, hi = KINDS[kind]
    out: list[tuple[tuple[int, ...], str]] = []
    if not rows:
        return [((), "a ramp needs at least one key")]
    if len(rows) > MAX_KEYS:
        return [((), f"a ramp has at most {MAX_KEYS} keys, got {len(rows)}")]
    previous: float | None = None
    for j, row in enumerate(rows):
        if len(row) != 1 + width:
            what = "r, g, b" if kind == "color" else "the size factor"
            out.append(
                ((j,), f"expected {1 + width} numbers (a position, then {what}), got {len(row)}")
            )
            continue
        bad = [k for k, x in enumerate(row) if not math.isfinite(x)]
        for k in bad:
            out.append(((j, k), f"{row[k]} is not a finite number"))
        if bad:
            continue
        t = row[0]
        if not 0.0 <= t <= 1.0:
            out.append(((j, 0), f"position {t} is outside [0, 1] (positions are age / lifetime)"))
        elif previous is not None and t <= previous:
            out.append(
                (
                    (j, 0),
                    f"position {t} does not come after the previous key's {previous} "
                    "(positions increase strictly)",
                )
            )
        previous = t
        for k, x in enumerate(row[1:], start=1):
            if not lo <= x <= hi:
                what = "colour component" if kind == "color" else "size factor"
                span = "outside [0, 1]" if hi == 1.0 else "negative"
                out.append(((j, k), f"{what} {x} is {span}"))
    return out


class Ramp:
    """A piecewise-linear function of normalised age (see the module).

    Args:
        keys: ``(position, value)`` pairs, positions strictly increasing in
            [0, 1]; ``value`` a number (``size``) or three numbers (``color``).
        kind: ``"color"`` (RGB in [0, 1]) or ``"size"`` (a factor >= 0).

    Raises:
        InputError: keys out of [0, 1], not increasing, of the wrong width,
            non-finite, or values out of range; the message names the key.
    """

    def __init__(self, keys: Iterable[tuple[float, Any]], kind: Kind = "size") -> None:
        if kind not in KINDS:
            raise InputError(f"a ramp's kind is color or size, got {kind!r}")
        width = KINDS[kind][0]
        rows: list[list[float]] = []
        try:
            pairs = list(keys)
        except TypeError:
            raise InputError(f"{kind} ramp: keys are (position, value) pairs") from None
        for j, key in enumerate(pairs):
            try:
                position, value = key
                values = np.asarray(value, dtype=np.float64).reshape(-1)
                row = [float(position), *values.tolist()]
            except (TypeError, ValueError):
                raise InputError(
                    f"{kind} ramp: key {j}: {key!r} is not a (position, value) pair of numbers"
                ) from None
            if np.ndim(value) > 1 or values.size != width:
                want = "3 numbers (r, g, b)" if kind == "color" else "one number (the factor)"
                raise InputError(
                    f"{kind} ramp: key {j} value: is {want}, got shape {np.shape(value)}"
                )
            rows.append(row)
        self._set(rows, kind, lambda path: _key_path(kind, path, width))

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[float]], kind: Kind) -> Ramp:
        """The ramp of rows ``[position, value...]`` (a scene's ``[ramps]``
        and a bake's manifest hold them so); ``InputError`` naming the row."""
        ramp = cls.__new__(cls)
        if kind not in KINDS:
            raise InputError(f"a ramp's kind is color or size, got {kind!r}")
        try:
            clean = [[float(x) for x in row] for row in rows]
        except (TypeError, ValueError):
            raise InputError(f"{kind} ramp: rows are lists of numbers") from None
        ramp._set(clean, kind, lambda path: f"{kind}" + "".join(f"[{p}]" for p in path))
        return ramp

    def _set(self, rows: list[list[float]], kind: Kind, where: Any) -> None:
        problems = row_problems(rows, kind)
        if problems:
            path, message = problems[0]
            raise InputError(
                f"{kind} ramp: {where(path)}: {message}" if path else f"{kind} ramp: {message}"
            )
        self.kind: Kind = kind
        self.width = KINDS[kind][0]
        table = np.asarray(rows, dtype=np.float64).reshape(len(rows), 1 + self.width)
        self.positions: np.ndarray = table[:, 0].copy()
        """(k,) the keys' positions (normalised age), strictly increasing."""
        self.values: np.ndarray = table[:, 1:].copy() if self.width > 1 else table[:, 1].copy()
        """(k,) or (k, 3) the keys' values."""

    @property
    def rows(self) -> list[list[float]]:
        """The keys as rows ``[position, value...]`` (a scene's form)."""
        v = self.values.reshape(len(self.positions), self.width)
        return [[float(t), *map(float, r)] for t, r in zip(self.positions, v, strict=True)]

    def at(self, a: npt.ArrayLike) -> np.ndarray:
        """The ramp's value at normalised ages ``a``: shape ``a.shape`` for
        ``size``, ``a.shape + (3,)`` for ``color``; NaN is taken as 0."""
        t = np.asarray(a, dtype=np.float64)
        t = np.where(np.isnan(t), 0.0, t)
        if self.width == 1:
            out: np.ndarray = np.interp(t, self.positions, self.values)
            return out
        return np.stack(
            [np.interp(t, self.positions, self.values[:, c]) for c in range(self.width)], axis=-1
        )

    __call__ = at

    def over_life(self, ages: npt.ArrayLike, lifetimes: npt.ArrayLike) -> np.ndarray:
        """The ramp's value for particles of ``ages`` and ``lifetimes`` (s):
        ``at(normalised_age(ages, lifetimes))``."""
        return self.at(normalised_age(ages, lifetimes))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Ramp)
            and self.kind == other.kind
            and np.array_equal(self.positions, other.positions)
            and np.array_equal(self.values, other.values)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Ramp({self.kind}, {self.rows})"


def _key_path(kind: str, path: tuple[int, ...], width: int) -> str:
    """A problem's place among (position, value) pairs, from its place in rows."""
    if not path:
        return "keys"
    if len(path) == 1:
        return f"key {path[0]}"
    j, k = path
    if k == 0:
        return f"key {j} position"
    return f"key {j} value" + (f"[{k - 1}]" if width > 1 else "")


def _ramp(value: Ramp | Iterable[tuple[float, Any]] | None, kind: Kind) -> Ramp | None:
    if value is None or isinstance(value, Ramp):
        if isinstance(value, Ramp) and value.kind != kind:
            raise InputError(f"Ramps {kind}: got a {value.kind} ramp")
        return value
    return Ramp(value, kind)


class Ramps:
    """The ramps a system is drawn with: ``color`` and ``size`` over life.

    Args:
        color: a ``Ramp`` of kind ``color``, or its keys ``(position, (r, g,
            b))``; None: the viewer's colour modes as usual.
        size: a ``Ramp`` of kind ``size``, or its keys ``(position,
            factor)``; None: sizes as usual (factor 1).
        color_blend: ``"replace"`` (the ramp's colour is drawn) or
            ``"multiply"`` (the ramp's colour times the particle's ``color``
            attribute, white where it has none).
    """

    def __init__(
        self,
        color: Ramp | Iterable[tuple[float, Any]] | None = None,
        size: Ramp | Iterable[tuple[float, Any]] | None = None,
        color_blend: str = "replace",
    ) -> None:
        self.color = _ramp(color, "color")
        self.size = _ramp(size, "size")
        if color_blend not in BLENDS:
            raise InputError(f"Ramps color_blend: {color_blend!r}, not replace or multiply")
        self.color_blend = color_blend

    def color_of(
        self, ages: npt.ArrayLike, lifetimes: npt.ArrayLike, color: npt.ArrayLike | None = None
    ) -> np.ndarray:
        """The (n, 3) colours the viewer draws particles of ``ages`` and
        ``lifetimes`` (s) with, whose ``color`` attribute ((n, 3), or None)
        a ``multiply`` blend scales; ``InputError`` without a colour ramp."""
        if self.color is None:
            raise InputError("Ramps: no colour ramp is set")
        rgb = self.color.over_life(ages, lifetimes).reshape(-1, 3)
        if self.color_blend == "multiply" and color is not None:
            own = np.clip(np.asarray(color, dtype=np.float64).reshape(-1, 3), 0.0, 1.0)
            rgb = rgb * own
        return rgb

    def __bool__(self) -> bool:
        return self.color is not None or self.size is not None

    def to_json(self) -> dict[str, Any]:
        """The ramps that are set, as rows (what a bake's manifest and the
        viewer's ``/api/info`` hold): ``{"color": [[a, r, g, b], ...],
        "color_blend": "replace", "size": [[a, s], ...]}``."""
        out: dict[str, Any] = {}
        for kind in ("color", "size"):
            ramp = getattr(self, kind)
            if ramp is not None:
                out[kind] = ramp.rows
        if self.color is not None:
            out["color_blend"] = self.color_blend
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any] | None) -> Ramps:
        """The ramps of :meth:`to_json`'s form (``InputError`` naming the row)."""
        data = data or {}
        unknown = set(data) - {*KINDS, "color_blend"}
        if unknown:
            raise InputError(
                f"ramps: unknown {', '.join(sorted(unknown))} (color, color_blend, size)"
            )
        made: dict[str, Ramp | None] = {
            k: (Ramp.from_rows(data[k], k) if data.get(k) is not None else None)  # type: ignore[arg-type]
            for k in KINDS
        }
        blend = data.get("color_blend") or "replace"
        return cls(color=made["color"], size=made["size"], color_blend=blend)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Ramps) and (self.color, self.size, self.color_blend) == (
            other.color,
            other.size,
            other.color_blend,
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Ramps(color={self.color!r}, size={self.size!r}, color_blend={self.color_blend!r})"
