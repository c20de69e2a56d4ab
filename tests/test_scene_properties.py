"""Property-based tests of the scene validator (Hypothesis): random
documents, random mutations of the example scenes and random bytes in their
text. ``motes validate`` (in-process) exits 0 or exits 2 with
file:line:column, never an internal error; a scene it accepts builds.

Bounded for CI: a fixed number of examples, a deadline, derandomized."""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import tempfile
from datetime import timedelta
from pathlib import Path
from typing import Any

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motes import cli
from motes.scene import Scene

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {p.name: p.read_text() for p in sorted((ROOT / "scenes").glob("*.toml"))}
DOCS = {name: tomllib.loads(text) for name, text in EXAMPLES.items()}
WORK = Path(tempfile.mkdtemp(prefix="motes-scene-properties-"))
BUILD_AT_MOST = 50_000
"""Accepted scenes up to this many particles and springs are built (larger
ones were sized by the validator's memory check, and take long to build)."""

BOUNDED = settings(
    max_examples=120,
    deadline=timedelta(seconds=10),
    derandomize=True,
    database=None,  # nothing written into the tree
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# -- values of every kind, extreme ones included ---------------------------

EXTREME_FLOATS = [
    0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e-200, 1e-46, 1e-38, 3.4e38, 3.5e38, 1e39,
    1e154, 1e200, 1e300, 1e308, -1e308, 1.7976931348623157e308, math.inf, -math.inf, math.nan,
]  # fmt: skip
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, 2, 3, -1, 2**31, 2**40, 2**63 - 1, 2**63, 2**64]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(EXTREME_FLOATS),
    st.text(max_size=12),
    st.sampled_from(["gravity", "plane", "points", "grid", "float32", "rk45", "a", "cloud"]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.text(max_size=8), inner, max_size=4),
    ),
    max_leaves=12,
)


def deep(depth: int, kind: str) -> Any:
    out: Any = 1.0
    for _ in range(depth):
        out = [out] if kind == "list" else {"a": out}
    return out


any_value = st.one_of(
    values,
    st.builds(deep, st.integers(1, 300), st.sampled_from(["list", "table"])),
)

# -- writing documents ------------------------------------------------------


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise AssertionError(type(v))


def toml_text(doc: dict[str, Any]) -> str:
    """A document as TOML: every top-level key on its own line, with an
    inline value (so any shape of data can be written)."""
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in doc.items())


def paths(v: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(v, dict):
        for k, x in v.items():
            out += paths(x, (*prefix, k))
    elif isinstance(v, list):
        for i, x in enumerate(v[:3]):  # the first few items of long arrays
            out += paths(x, (*prefix, i))
    return out


def mutate(doc: Any, path: tuple[Any, ...], action: str, new: Any) -> Any:
    doc = json.loads(json.dumps(doc))  # a copy
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    last = path[-1]
    if action == "replace":
        parent[last] = new
    elif action == "delete":
        del parent[last]
    elif action == "duplicate" and isinstance(parent, list):
        parent.insert(last, json.loads(json.dumps(parent[last])))
    elif action == "duplicate":
        parent[f"{last}"] = parent[last]
        parent[f"{last}_copy"] = new
    return doc


# -- the property -------------------------------------------------------------

_counter = iter(range(10**9))


def validate_in_process(data: bytes, suffix: str) -> None:
    """``motes validate`` on the bytes: exit 0, and then the scene builds,
    or exit 2 with every problem at file:line:column; never anything else."""
    f = WORK / f"case{next(_counter)}{suffix}"
    f.write_bytes(data)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(["validate", str(f)])
    text = err.getvalue()
    assert "internal error" not in text and "Traceback" not in text, text
    assert rc in (0, 2), (rc, text)
    if rc == 2:
        lines = text.splitlines()
        assert lines[-1].startswith(f"{f}: "), text  # the count of problems
        for line in lines[:-1]:
            if line.startswith(str(f)):
                assert re.match(rf"{re.escape(str(f))}:\d+:\d+: ", line), line
    else:
        scene = Scene.load(f)
        if (
            scene.n_particles + (len(scene.springs()) if scene.model.springs else 0)
            <= BUILD_AT_MOST
        ):
            scene.build()  # validate said yes: the build must say yes
    f.unlink()


@BOUNDED
@given(
    name=st.sampled_from(sorted(DOCS)),
    pick=st.integers(min_value=0),
    action=st.sampled_from(["replace", "replace", "replace", "delete", "duplicate"]),
    new=any_value,
    fmt=st.sampled_from(["toml", "json"]),
)
def test_a_mutated_example_scene_is_valid_and_builds_or_is_refused_with_places(
    name, pick, action, new, fmt
):
    doc = DOCS[name]
    all_paths = paths(doc)
    path = all_paths[pick % len(all_paths)]
    changed = mutate(doc, path, action, new)
    if fmt == "toml":
        validate_in_process(toml_text(changed).encode("utf-8", "surrogatepass"), ".toml")
    else:
        validate_in_process(json.dumps(changed).encode("utf-8", "surrogatepass"), ".json")


@BOUNDED
@given(doc=st.dictionaries(st.sampled_from(["simulation", "particles", "forces", "springs",
    "pins", "colliders", "flow", "title", "x"]), any_value, max_size=5),
    fmt=st.sampled_from(["toml", "json"]))  # fmt: skip
def test_a_random_document_is_valid_and_builds_or_is_refused_with_places(doc, fmt):
    text = toml_text(doc) if fmt == "toml" else json.dumps(doc)
    validate_in_process(text.encode("utf-8", "surrogatepass"), f".{fmt}")


@BOUNDED
@given(
    name=st.sampled_from(sorted(EXAMPLES)),
    copy=st.integers(min_value=0),
    edits=st.lists(st.tuples(st.integers(min_value=0), st.binary(max_size=4)), max_size=4),
)
def test_an_example_scene_with_random_bytes_is_valid_or_refused_with_places(name, copy, edits):
    lines = EXAMPLES[name].splitlines(keepends=True)
    k = copy % len(lines)
    lines.insert(k, lines[k])  # a key or table header written twice
    raw = bytearray("".join(lines).encode())
    for at, junk in edits:
        at %= len(raw)
        raw[at : at + len(junk)] = junk
    validate_in_process(bytes(raw), ".toml")


def test_the_example_scenes_themselves_pass_the_property():
    for name, text in EXAMPLES.items():
        validate_in_process(text.encode(), ".toml")
        validate_in_process(json.dumps(DOCS[name]).encode(), ".json")
