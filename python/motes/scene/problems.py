"""Problems of a scene: what is wrong, and where (file, line, column, key path).

Pydantic's validation errors are translated here into messages for people
("unknown key `stifness`; did you mean `stiffness`?"), placed on the line and
column of the document where the culprit was written.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from motes.scene import models
from motes.scene.document import Document

__all__ = ["Problem", "Problems", "describe", "path_str", "pydantic_problems"]


@dataclass(frozen=True)
class Problem:
    """One problem of a scene: where, and what."""

    source: str
    line: int | None
    column: int | None
    path: str
    """The key path, as in ``forces[2].stiffness``."""
    message: str

    def __str__(self) -> str:
        where = self.source
        if self.line is not None:
            where += f":{self.line}:{self.column}"
        return f"{where}: {self.path + ': ' if self.path else ''}{self.message}"


def path_str(path: tuple[str | int, ...]) -> str:
    """A key path as written in messages: ``forces[2].stiffness``."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def describe(value: Any) -> str:
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    if isinstance(value, str):
        return f"the string {value!r}" if len(value) < 40 else "a string"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _suggest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.6)
    if close:
        return f"; did you mean `{close[0]}`?"
    return f" (valid keys: {', '.join(f'`{o}`' for o in options)})" if len(options) < 20 else ""


_TAGS = {
    "particles": "shape",
    "springs": "kind",
    "forces": "type",
    "colliders": "type",
    "flow": "type",
}
_TAG_NAMES = set(_TAGS.values())


def _model_for(data_path: tuple[str | int, ...], data: Any) -> type[BaseModel] | None:
    """The model class that validates the table at ``data_path``."""
    unions: dict[str, list[type[BaseModel]]] = {
        "particles": [
            models.PointsSet,
            models.GridSet,
            models.LineSet,
            models.BoxSet,
            models.BallSet,
        ],
        "springs": [models.PairSprings, models.ChainSprings, models.GridSprings],
        "forces": list(models.FORCE_MODELS.values()),
        "colliders": list(models.COLLIDER_MODELS.values()),
        "flow": [models.UniformFlowField, models.RotationFlowField],
    }
    if not data_path:
        return models.SceneModel
    if data_path == ("simulation",):
        return models.Simulation
    head = data_path[0]
    if head == "pins" and len(data_path) == 2:
        return models.Pin
    if isinstance(head, str) and head in unions and len(data_path) == (1 if head == "flow" else 2):
        tag = data.get(_TAGS[head]) if isinstance(data, dict) else None
        for cls in unions[head]:
            if tag in _tag_values(cls, _TAGS[head]):
                return cls
    return None


def _tag_values(cls: type[BaseModel], tag: str) -> tuple[Any, ...]:
    ann = cls.model_fields[tag].annotation
    return tuple(getattr(ann, "__args__", ()))


def _clean(data: Any, loc: tuple[str | int, ...]) -> tuple[tuple[str | int, ...], list[Any]]:
    """Drops the union tags pydantic puts into a location; returns the path
    in the document and the data along it."""
    path: list[str | int] = []
    trail = [data]
    node = data
    for part in loc:
        if isinstance(node, dict) and isinstance(part, str) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        elif isinstance(node, dict) and isinstance(part, str):
            # a tag of a union, or a key that is missing (the last part)
            if part == loc[-1] and part not in _TAG_NAMES:
                path.append(part)
            continue
        else:
            continue
        path.append(part)
        trail.append(node)
    return tuple(path), trail


def _message(err: ErrorDetails, path: tuple[str | int, ...], data: Any) -> str:
    kind = err["type"]
    value = err.get("input")
    ctx = err.get("ctx", {})
    got = describe(value)
    key = path[-1] if path else ""
    if kind == "extra_forbidden":
        parent = _model_for(path[:-1], _lookup(data, path[:-1]))
        options = list(parent.model_fields) if parent else []
        return f"unknown key `{key}`{_suggest(str(key), options)}"
    if kind == "missing":
        return f"missing required key `{key}`"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        tag = ctx.get("discriminator", "").strip("'")
        expected = ctx.get("expected_tags", "")
        options = [t.strip().strip("'") for t in expected.split(",") if t.strip()]
        if kind == "union_tag_not_found":
            return (
                f"missing key `{tag}` (one of {expected})" if expected else f"missing key `{tag}`"
            )
        found = ctx.get("tag", "")
        close = difflib.get_close_matches(str(found), options, n=1, cutoff=0.5)
        hint = f"; did you mean `{close[0]}`?" if close else ""
        return f"unknown {tag} `{found}`{hint} (expected one of {expected})"
    if kind in ("float_type", "float_parsing"):
        return f"expected a number, got {got}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return f"expected a whole number, got {got}"
    if kind == "bool_type":
        return f"expected true or false, got {got}"
    if kind == "string_type":
        return f"expected a string, got {got}"
    if kind == "list_type":
        return f"expected an array, got {got}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"expected a table, got {got}"
    if kind == "finite_number":
        return "expected a finite number"
    if kind == "literal_error":
        expected = ctx.get("expected", "")
        options = [t.strip().strip("'") for t in expected.replace(" or ", ",").split(",")]
        close = difflib.get_close_matches(str(value), [o for o in options if o], n=1, cutoff=0.5)
        hint = f"; did you mean `{close[0]}`?" if close else ""
        return f"expected {expected}, got {got}{hint}"
    if kind == "greater_than":
        return f"must be > {ctx['gt']}, got {value!r}"
    if kind == "greater_than_equal":
        return f"must be >= {ctx['ge']}, got {value!r}"
    if kind == "less_than":
        return f"must be < {ctx['lt']}, got {value!r}"
    if kind == "less_than_equal":
        return f"must be <= {ctx['le']}, got {value!r}"
    if kind in ("too_short", "too_long"):
        n = len(value) if isinstance(value, (list, str)) else "?"
        lo, hi = ctx.get("min_length"), ctx.get("max_length")
        if isinstance(value, str):
            return f"must be at most {hi} characters long"
        if lo is not None and hi is not None:
            want = f"{lo} to {hi}" if lo != hi else f"{lo}"
        elif lo is not None:
            want = f"at least {lo}"
        else:
            want = f"at most {hi}"
        return f"expected {want} items, got {n}"
    if kind == "string_pattern_mismatch":
        return (
            f"{got} is not a valid name: use letters, digits, `_`, `-` or `.`, "
            "starting with a letter or `_`"
        )
    return f"{err['msg']} (got {got})"


def _lookup(data: Any, path: tuple[str | int, ...]) -> Any:
    for p in path:
        try:
            data = data[p]
        except (KeyError, IndexError, TypeError):
            return None
    return data


class Problems:
    def __init__(self, doc: Document) -> None:
        self.doc = doc
        self.items: list[Problem] = []

    def add(self, path: tuple[str | int, ...], message: str, *, key: bool = False) -> None:
        place = self.doc.place(path, key=key)
        line, col = place if place else (None, None)
        self.items.append(Problem(self.doc.source, line, col, path_str(path), message))

    def sorted(self) -> list[Problem]:
        return sorted(self.items, key=lambda p: (p.line or 0, p.column or 0))


def pydantic_problems(e: ValidationError, doc: Document, out: Problems) -> None:
    seen = set()
    for err in e.errors():
        path, _ = _clean(doc.data, tuple(err["loc"]))
        message = _message(err, path, doc.data)
        if (path, message) in seen:
            continue
        seen.add((path, message))
        if err["type"] == "missing":
            out.add(path[:-1], message)
        elif err["type"] == "union_tag_invalid":
            tag = str(err.get("ctx", {}).get("discriminator", "")).strip("'")
            out.add((*path, tag), message)
        else:
            out.add(path, message, key=err["type"] == "extra_forbidden")
