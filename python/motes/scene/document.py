"""Scene documents (TOML or JSON) with the line and column of every key and value.

TOML is parsed by the ``toml`` Rust crate (through ``_motes._parse_toml``),
JSON by the standard library; for JSON the places are found by a second walk
over the text that lets ``json`` itself decode every scalar and string.
"""

from __future__ import annotations

import bisect
import json
import re
from dataclasses import dataclass, field
from typing import Any

from motes import _motes

Path = tuple[str | int, ...]
Place = tuple[int, int]


@dataclass
class Document:
    """A parsed document: its data and where each part of it was written."""

    data: Any
    source: str
    """The file name (or ``<string>``) for messages."""
    values: dict[Path, Place] = field(default_factory=dict)
    keys: dict[Path, Place] = field(default_factory=dict)

    def place(self, path: Path, *, key: bool = False) -> Place | None:
        """The (line, column) of the value at ``path`` (or of its key), else of
        the nearest enclosing value that has one."""
        if key and path in self.keys:
            return self.keys[path]
        for end in range(len(path), 0, -1):
            if path[:end] in self.values:
                return self.values[path[:end]]
        return (1, 1)  # the document as a whole


class SyntaxProblem(Exception):
    """A document that is not valid TOML or JSON (or not text)."""

    def __init__(self, message: str, line: int, column: int) -> None:
        super().__init__(message)
        self.message, self.line, self.column = message, line, column


def _line_col(text: str, offset: int) -> Place:
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


def decode(raw: bytes) -> str:
    """UTF-8 text of a file, or a ``SyntaxProblem`` naming the first bad byte."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line, col = _line_col(raw[: e.start].decode("utf-8", "replace"), e.start)
        raise SyntaxProblem(
            f"not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}); a scene is a "
            "TOML or JSON text file",
            line,
            col,
        ) from None
    if "\x00" in text:
        line, col = _line_col(text, text.index("\x00"))
        raise SyntaxProblem("a NUL byte: this is not a text file", line, col)
    return text.removeprefix("\ufeff")


def parse_toml(text: str, source: str) -> Document:
    try:
        data, values, keys = _motes._parse_toml(text)
    except ValueError as e:
        message, line, col = e.args
        raise SyntaxProblem(f"invalid TOML: {message}", line, col) from None
    return Document(data, source, values, keys)


_WS = re.compile(r"[ \t\n\r]*")

MAX_DEPTH = 64
"""Arrays and tables nest at most this deep in a JSON scene (a scene needs 4;
the TOML parser has a limit of its own): deeper nesting would exhaust
Python's recursion limit in the decoder."""

_JSON_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def _json_too_deep(text: str) -> int | None:
    """The offset of the first ``[`` or ``{`` nested deeper than MAX_DEPTH, else None."""
    depth = 0
    for m in _JSON_TOKENS.finditer(text):
        c = m.group()
        if c in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                return m.start()
        elif c in "]}":
            depth -= 1
    return None


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON (write a finite number)")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def parse_json(text: str, source: str) -> Document:
    deep = _json_too_deep(text)
    if deep is not None:
        line, col = _line_col(text, deep)
        raise SyntaxProblem(
            f"invalid JSON: arrays and objects nested more than {MAX_DEPTH} deep", line, col
        )
    try:
        data = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as e:
        raise SyntaxProblem(f"invalid JSON: {e.msg}", e.lineno, e.colno) from None
    except ValueError as e:
        # raised by a hook, which knows no place: point at the culprit's text
        message = str(e)
        m = re.search(r"\b(NaN|-?Infinity)\b", text) if "not valid JSON" in message else None
        if m is None and message.startswith("duplicate key "):
            key = json.dumps(message.removeprefix("duplicate key ")[1:-1])
            first = text.find(key)
            m = re.compile(re.escape(key)).search(text, first + 1) if first >= 0 else None
        line, col = _line_col(text, m.start()) if m else (1, 1)
        raise SyntaxProblem(f"invalid JSON: {message}", line, col) from None
    doc = Document(data, source)
    decoder = json.JSONDecoder()
    starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def place(offset: int) -> Place:
        line = bisect.bisect_right(starts, offset) - 1
        return line + 1, offset - starts[line] + 1

    def skip(i: int) -> int:
        m = _WS.match(text, i)
        return m.end() if m else i

    def walk(i: int, path: Path) -> int:
        i = skip(i)
        if path:
            doc.values[path] = place(i)
        c = text[i]
        if c == "{":
            i = skip(i + 1)
            if text[i] == "}":
                return i + 1
            while True:
                i = skip(i)
                key, j = json.decoder.scanstring(text, i + 1)  # type: ignore[attr-defined]
                doc.keys[(*path, key)] = place(i)
                i = skip(j) + 1  # the ':'
                i = skip(walk(i, (*path, key)))
                if text[i] == ",":
                    i += 1
                    continue
                return i + 1
        if c == "[":
            i = skip(i + 1)
            if text[i] == "]":
                return i + 1
            k = 0
            while True:
                i = skip(walk(i, (*path, k)))
                k += 1
                if text[i] == ",":
                    i += 1
                    continue
                return i + 1
        _, end = decoder.raw_decode(text, i)
        return end

    walk(0, ())
    return doc


def parse(raw: bytes | str, source: str, fmt: str) -> Document:
    """Parses ``raw`` as ``fmt`` ("toml" or "json")."""
    text = decode(raw) if isinstance(raw, bytes) else raw
    return parse_json(text, source) if fmt == "json" else parse_toml(text, source)
