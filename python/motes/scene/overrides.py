"""Overrides: scene keys replaced from outside the file (``motes run --set
KEY=VALUE``, ``Scene.load(path, overrides={...})``), validated with the rest.

A key is a path as messages write it: ``simulation.duration``,
``forces[1].strength`` (or ``forces.1.strength``); an entry of an array of
tables may also be named by its ``name`` (``particles.spray.count``). A value is a TOML value (``2``,
``1e-3``, ``[0, -9.81, 0]``, ``true``, ``"rk4"``); text that is not one is
taken as a string, so that ``integrator=rk4`` needs no quotes. Tables on the
way that the scene lacks are made (``ramps.color=...``); array entries must
exist.

The scene is validated as a whole after the changes: a problem at a key an
override set names the override (``--set simulation.dt=-1: simulation.dt:
must be > 0, got -1``) instead of a line of the file; every other problem
keeps its line and column.

Example::

    scene = motes.Scene.load("scenes/cloth.toml", overrides={"simulation.duration": 0.5})
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from motes import _motes
from motes._errors import InputError
from motes.scene.problems import Problem, describe, path_str

__all__ = ["Override", "apply", "from_mapping", "parse_assignment", "parse_key", "relabel"]

KeyPath = tuple[str | int, ...]

_KEY = re.compile(r"[A-Za-z0-9_-]+")
_SEGMENT = re.compile(r"\.([A-Za-z0-9_-]+)|\[(\d+)\]")


@dataclass(frozen=True)
class Override:
    """One key of a scene set from outside its file."""

    path: KeyPath
    """The key path (names of tables and keys, indices into arrays)."""
    value: Any
    origin: str
    """How messages name it (``--set simulation.dt=1e-3``, ``--dt``)."""

    @property
    def key(self) -> str:
        """The key path as messages write it (``forces[1].strength``)."""
        return path_str(self.path)


def parse_key(key: str, origin: str | None = None) -> KeyPath:
    """The path of ``key`` (``simulation.dt``, ``forces[1].strength``);
    ``InputError`` naming ``origin`` if it is not one."""
    where = origin or key
    m = _KEY.match(key)
    if m is None:
        raise InputError(
            f"{where}: the key must start with a name (as in simulation.duration or "
            "forces[0].strength)"
        )
    path: list[str | int] = [m.group()]
    rest = key[m.end() :]
    while rest:
        s = _SEGMENT.match(rest)
        if s is None:
            raise InputError(
                f"{where}: cannot read the key from {rest!r}: write names joined by `.` and "
                "array indices in brackets (forces[0].strength)"
            )
        path.append(s.group(1) if s.group(1) is not None else int(s.group(2)))
        rest = rest[s.end() :]
    return tuple(path)


def parse_value(text: str) -> Any:
    """A TOML value (a number, a boolean, an array, an inline table, a quoted
    string), or ``text`` itself where it is not one."""
    try:
        data = _motes._parse_toml(f"value = {text}\n")[0]
    except ValueError:
        return text
    if not isinstance(data, dict) or set(data) != {"value"}:
        return text  # more than a value, as in "1\nother = 2"
    return data["value"]


def parse_assignment(text: str) -> Override:
    """``KEY=VALUE`` (the argument of ``--set``) as an :class:`Override`."""
    origin = f"--set {text}"
    key, sep, value = text.partition("=")
    if not sep:
        raise InputError(f"{origin}: expected KEY=VALUE, as in simulation.duration=2")
    key = key.strip()
    return Override(parse_key(key, origin), parse_value(value.strip()), origin)


def from_mapping(overrides: Mapping[str, Any] | Sequence[Override]) -> list[Override]:
    """Overrides given as a mapping of key to value (or already made)."""
    if isinstance(overrides, Mapping):
        return [
            Override(parse_key(str(k), f"overrides[{k!r}]"), v, f"overrides[{k!r}]")
            for k, v in overrides.items()
        ]
    return list(overrides)


def _entry(node: list[Any], part: str | int, done: KeyPath, o: Override) -> int:
    """The index into the array ``node`` that ``part`` names."""
    where = path_str(done)
    if isinstance(part, int):
        if part >= len(node):
            has = f"{len(node)} entr{'y' if len(node) == 1 else 'ies'}"
            raise InputError(f"{o.origin}: {where} has {has}, no [{part}]")
        return part
    names = [e.get("name") if isinstance(e, dict) else None for e in node]
    if part in names:
        return names.index(part)
    if part.isdigit():  # forces.1.k: an index written with a dot
        return _entry(node, int(part), done, o)
    known = ", ".join(repr(n) for n in names if isinstance(n, str))
    close = difflib.get_close_matches(part, [n for n in names if isinstance(n, str)], n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise InputError(
        f"{o.origin}: {where} has no entry named {part!r}{hint}"
        + (f" (its entries: {known}); or give an index, as in {where}[0]" if known else "")
    )


def apply(data: dict[str, Any], overrides: Sequence[Override]) -> list[Override]:
    """Sets each override's key in the scene's ``data`` (changed in place);
    ``InputError`` naming the override where its path cannot be followed.
    Returns the overrides with the paths found (an entry named by its name
    becomes its index)."""
    found = []
    for o in overrides:
        node: Any = data
        done: KeyPath = ()
        for depth, part in enumerate(o.path):
            last = depth == len(o.path) - 1
            if isinstance(node, list):
                part = _entry(node, part, done, o)
            elif isinstance(node, dict):
                if isinstance(part, int):
                    raise InputError(
                        f"{o.origin}: {path_str(done) or 'the scene'} is a table, not an array "
                        f"(no [{part}])"
                    )
                if not last and part not in node:
                    if not isinstance(o.path[depth + 1], str):
                        raise InputError(
                            f"{o.origin}: the scene has no {path_str((*done, part))} "
                            f"(no entry [{o.path[depth + 1]}] to set)"
                        )
                    node[part] = {}
            else:
                raise InputError(
                    f"{o.origin}: {path_str(done)} is {describe(node)}, not a table or an array"
                )
            done = (*done, part)
            if last:
                node[part] = o.value
            else:
                node = node[part]
        found.append(Override(done, o.value, o.origin))
    return found


def _under(path: str, key: str) -> bool:
    return path == key or path.startswith((key + ".", key + "["))


def relabel(problems: Sequence[Problem], overrides: Sequence[Override]) -> list[Problem]:
    """The problems, those at (or under) a key an override set named by the
    override instead of a place in the file (the last override of a key wins)."""
    out = []
    for p in problems:
        by = [o for o in overrides if _under(p.path, o.key)]
        if by:
            out.append(Problem(by[-1].origin, None, None, p.path, p.message))
        else:
            out.append(p)
    return out
