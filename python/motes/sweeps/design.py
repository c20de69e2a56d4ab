"""The runs of a sweep: its parameters (``KEY=SPEC``) and the design that
combines them.

A parameter is a key path of the scene document, as ``motes run --set``
takes it (``colliders.ground.restitution``, ``forces[1].k`` or
``forces.1.k``, ``simulation.seed``; see :mod:`motes.scene.overrides`),
and a SPEC of its values:

- a list, ``0.2,0.5,0.8`` (each item a TOML value, so ``[0,-9.81,0],[0,-5,0]``
  is a list of two vectors and ``"rk4",verlet`` one of two names);
- a range, ``LOW:HIGH:COUNT``: ``COUNT`` values from ``LOW`` to ``HIGH``
  both included, evenly spaced, or spaced by equal ratios with ``:log``
  (``0.001:0.1:5:log``); whole numbers stay whole when every value is one;
- for a key named ``seed``, a count: ``simulation.seed=30`` is the seeds
  0 to 29;
- anything else, one value.

The design makes the runs: the ``product`` of the parameters (one
dimension each, by default), their ``zip`` (the i-th run takes the i-th
value of each; all lists of one length), or ``samples`` runs of a Latin
hypercube (each parameter's range, ``LOW:HIGH`` or ``LOW:HIGH:log``, cut
into as many strata as runs and each stratum used once; a list is
sampled the same way over its items), drawn from ``sample_seed``. Zip and
samples runs lie along one dimension, ``run``, with each parameter a
coordinate along it.

Example::

    params = [parse_param("colliders.ground.restitution=0.2:0.8:4"), parse_param("simulation.seed=3")]
    design = Design(tuple(params))
    for index, values in design.runs(): ...
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motes._errors import InputError
from motes.scene.overrides import KeyPath, parse_key, parse_value

__all__ = ["DESIGNS", "Design", "Param", "param", "parse_param", "split_list"]

DESIGNS = ("product", "zip", "samples")


@dataclass(frozen=True)
class Param:
    """One swept key and its values."""

    key: str
    """The key as written (the name of its dimension in the results)."""
    path: KeyPath
    values: tuple[Any, ...]
    """The values of a product or a zip; for a range, its points."""
    spec: str
    """The SPEC as written (for messages)."""
    low: float | None = None
    """A range's low end (a Latin hypercube draws within [low, high])."""
    high: float | None = None
    log: bool = False
    """Whether the range is spaced by equal ratios."""

    @property
    def origin(self) -> str:
        """How messages name it."""
        return f"--param {self.key}"

    def record(self) -> dict[str, Any]:
        """What a sweep's record keeps of it (JSON)."""
        return {
            "key": self.key,
            "spec": self.spec,
            "values": list(self.values),
            "low": self.low,
            "high": self.high,
            "log": self.log,
        }


def split_list(text: str) -> list[str]:
    """``text`` cut at the commas outside brackets, braces and quotes."""
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def _number(text: str, where: str, what: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"{where}: the range's {what} must be a number, got {text!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{where}: the range's {what} must be finite, got {text!r}")
    return x


def _is_whole(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _range(key: str, path: KeyPath, spec: str, where: str) -> Param:
    parts = [p.strip() for p in spec.split(":")]
    log = parts[-1].lower() == "log"
    if log:
        parts = parts[:-1]
    if len(parts) not in (2, 3):
        raise InputError(
            f"{where}: a range is LOW:HIGH:COUNT (or LOW:HIGH:COUNT:log), got {spec!r}"
        )
    low = _number(parts[0], where, "low end")
    high = _number(parts[1], where, "high end")
    if log and not (low > 0 and high > 0):
        raise InputError(f"{where}: a log range needs LOW and HIGH > 0, got {spec!r}")
    if len(parts) == 2:  # LOW:HIGH, for a Latin hypercube
        return Param(key, path, (), spec, low, high, log)
    try:
        count = int(parts[2])
    except ValueError:
        count = 0
    if count < 1:
        raise InputError(
            f"{where}: the range's COUNT must be a whole number >= 1, got {parts[2]!r}"
        )
    points = np.geomspace(low, high, count) if log else np.linspace(low, high, count)
    values: list[Any] = [float(v) for v in points]
    if not log and _is_whole(parts[0]) and _is_whole(parts[1]):
        if all(v == round(v) for v in values):
            values = [int(round(v)) for v in values]
    return Param(key, path, tuple(values), spec, low, high, log)


def _normal(path: KeyPath) -> KeyPath:
    """``path`` with digit names read as indices (``forces.1.k`` is ``forces[1].k``)."""
    return tuple(int(p) if isinstance(p, str) and p.isdigit() else p for p in path)


def parse_param(text: str) -> Param:
    """``KEY=SPEC`` (the argument of ``--param``) as a :class:`Param`."""
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise InputError(
            f"--param {text}: expected KEY=SPEC, as in colliders.ground.restitution=0.2,0.5,0.8 "
            "or forces.1.k=0.001:0.01:5"
        )
    return param(key, spec)


def param(key: str, values: Any) -> Param:
    """A parameter from Python: ``values`` a SPEC string, a count of seeds
    (an int, for a key named ``seed``), or a sequence of values."""
    where = f"--param {key}"
    path = parse_key(key, where)
    if isinstance(values, str):
        spec = values
        items = split_list(spec)
        if len(items) > 1:
            if any(not i for i in items):
                raise InputError(f"{where}={spec}: an empty item in the list")
            return Param(key, path, tuple(parse_value(i) for i in items), spec)
        if ":" in spec and not spec.startswith(("[", "{", '"', "'")):
            return _range(key, path, spec, f"{where}={spec}")
        value = parse_value(spec)
    elif isinstance(values, (Sequence, np.ndarray)) and not isinstance(values, (bytes, str)):
        items_ = [v.item() if isinstance(v, np.generic) else v for v in values]
        if not items_:
            raise InputError(f"{where}: no values")
        return Param(key, path, tuple(items_), repr(items_))
    else:
        spec = repr(values)
        value = values.item() if isinstance(values, np.generic) else values
    if path[-1] == "seed" and isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise InputError(f"{where}={value}: a count of seeds must be >= 1")
        return Param(key, path, tuple(range(value)), str(value))
    return Param(key, path, (value,), spec)


@dataclass(frozen=True)
class Design:
    """How the parameters combine into runs."""

    params: tuple[Param, ...]
    kind: str = "product"
    samples: int | None = None
    """The number of runs of a Latin hypercube (kind ``samples``)."""
    sample_seed: int = 0
    _values: tuple[tuple[Any, ...], ...] = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.params:
            raise InputError("a sweep needs at least one --param KEY=SPEC")
        if self.kind not in DESIGNS:
            raise InputError(f"unknown design {self.kind!r}; one of {', '.join(DESIGNS)}")
        seen: dict[KeyPath, str] = {}
        for p in self.params:
            if _normal(p.path) in seen:
                raise InputError(
                    f"{p.origin}: the key is swept twice (also {seen[_normal(p.path)]})"
                )
            seen[_normal(p.path)] = p.origin
        if self.kind == "samples":
            values = self._sampled()
        else:
            for p in self.params:
                if not p.values:
                    raise InputError(
                        f"{p.origin}={p.spec}: a range needs a COUNT (LOW:HIGH:COUNT) except "
                        "with --samples"
                    )
            values = tuple(p.values for p in self.params)
            if self.kind == "zip":
                lengths = {p.key: len(p.values) for p in self.params}
                if len(set(lengths.values())) > 1:
                    said = ", ".join(f"{k} has {n}" for k, n in lengths.items())
                    raise InputError(f"--zip needs lists of one length: {said}")
        object.__setattr__(self, "_values", values)

    def _sampled(self) -> tuple[tuple[Any, ...], ...]:
        n = self.samples
        if n is None or n < 1:
            raise InputError(f"--samples must be a whole number >= 1, got {n}")
        rng = np.random.default_rng(self.sample_seed)
        out = []
        for p in self.params:
            u = (rng.permutation(n) + rng.random(n)) / n
            if p.low is not None and p.high is not None:
                if p.log:
                    lo, hi = math.log(p.low), math.log(p.high)
                    out.append(tuple(float(math.exp(lo + x * (hi - lo))) for x in u))
                else:
                    out.append(tuple(float(p.low + x * (p.high - p.low)) for x in u))
            else:
                k = np.minimum((u * len(p.values)).astype(int), len(p.values) - 1)
                out.append(tuple(p.values[i] for i in k))
        return tuple(out)

    @property
    def along_runs(self) -> bool:
        """Whether the runs lie along one ``run`` dimension (zip, samples)."""
        return self.kind != "product"

    @property
    def shape(self) -> tuple[int, ...]:
        if self.along_runs:
            return (len(self._values[0]),)
        return tuple(len(v) for v in self._values)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def dims(self) -> tuple[str, ...]:
        """The results' dimensions of the runs."""
        return ("run",) if self.along_runs else tuple(p.key for p in self.params)

    def coords(self) -> dict[str, tuple[Any, ...]]:
        """Each parameter's values (along its dimension, or along ``run``)."""
        return {p.key: v for p, v in zip(self.params, self._values, strict=True)}

    def values_of(self, index: int) -> dict[str, Any]:
        """The parameters' values of run ``index`` (in C order of the dimensions)."""
        if self.along_runs:
            return {p.key: v[index] for p, v in zip(self.params, self._values, strict=True)}
        at = np.unravel_index(index, self.shape)
        return {p.key: v[int(i)] for p, v, i in zip(self.params, self._values, at, strict=True)}

    def place(self, index: int) -> tuple[int, ...]:
        """Run ``index``'s position in the results' arrays."""
        return tuple(int(i) for i in np.unravel_index(index, self.shape))

    def runs(self) -> Iterator[tuple[int, dict[str, Any]]]:
        for i in range(self.size):
            yield i, self.values_of(i)

    def record(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "kind": self.kind,
            "samples": self.samples,
            "sample_seed": self.sample_seed,
            "params": [p.record() for p in self.params],
        }
        if self.kind == "samples":
            # the draws themselves: a sweep continued with other draws (another
            # numpy) is another sweep (its record's hash differs)
            out["points"] = [list(v) for v in self._values]
        return out


def label(values: Mapping[str, Any]) -> str:
    """A run's parameters as messages write them."""
    return ", ".join(f"{k}={_text(v)}" for k, v in values.items())


def _text(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)
