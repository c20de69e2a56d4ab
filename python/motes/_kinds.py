"""The force and collider classes, made from the engine's declarations.

Every force and collider kind is declared once, in the Rust core next to
its code (``motes_core::kinds``): its name, its parameters with their
meaning, unit, default and limits. The compiled module lists them as
``motes._motes.KINDS``; this module makes one class per kind from that
list — ``motes.Gravity``, ``motes.Plane``, … — with the declared signature
and a docstring written from the declaration. Scene models
(:mod:`motes.scene`), the scene builder and the viewer's parameter panel are
made from the same list; ``_kinds.pyi`` (the classes' stubs) is written by
:func:`stub_text` and kept in sync by a test.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from motes import _motes

KINDS: list[dict[str, Any]] = _motes.KINDS
"""The declarations, forces first (see ``motes._motes.KINDS``)."""

_PY_TYPES = {
    "number": "float",
    "vector": "_Vector",
    "per_item": "float | _ArrayLike",
    "pairs": "_ArrayLike",
    "points": "_ArrayLike",
    "triangles": "_ArrayLike",
    "index": "int",
    "choice": "str",
    "name": "str",
    "flag": "bool",
    "quaternion": "_Vector",
    "triple": "_Vector",
    "keys": "list[dict[str, Any]]",
}


def _default(p: dict[str, Any]) -> Any:
    if p["required"]:
        return inspect.Parameter.empty
    return p["default"]  # None for a derived default


def _signature(spec: dict[str, Any]) -> inspect.Signature:
    return inspect.Signature(
        [
            inspect.Parameter(
                p["name"], inspect.Parameter.POSITIONAL_OR_KEYWORD, default=_default(p)
            )
            for p in spec["params"]
        ]
    )


def _param_line(p: dict[str, Any]) -> str:
    unit = f" ({p['unit']})" if p["unit"] else ""
    limits = []
    if p["min"] is not None:
        limits.append(f">= {p['min']:g}")
    if p["max"] is not None:
        limits.append(f"<= {p['max']:g}")
    extra = f"; {' and '.join(limits)}" if limits else ""
    if p["choices"]:
        extra += "; one of " + ", ".join(repr(c) for c in p["choices"])
    if p["derived"]:
        extra += f"; default: {p['derived']}"
    return f"{p['name']}: {p['doc']}{unit}{extra}."


def docstring(spec: dict[str, Any]) -> str:
    """The class docstring of a kind: its doc and one line per parameter."""
    lines = [spec["doc"].replace("`", "``"), "", "Args:"]
    lines += [f"    {_param_line(p)}" for p in spec["params"]]
    return "\n".join(lines)


def _plane_distance(self: Any, points: Any) -> np.ndarray:
    """Signed distance (m) of ``points`` ((n, dim), m) from the plane, (n,);
    negative behind it."""
    n = np.asarray(self.normal, dtype=np.float64)
    n = n / np.sqrt(n @ n)
    x = np.asarray(points, dtype=np.float64)
    return (x - np.asarray(self.point, dtype=np.float64)) @ n


def _mesh_from_file(cls: type, path: str | os.PathLike[str], **params: Any) -> Any:
    """The mesh of the file ``path`` (``.obj``, ``.ply`` or ``.stl``, read
    by :func:`motes.meshes.read`), with ``params`` (restitution, friction,
    ...) as the class takes them."""
    from motes import meshes

    vertices, triangles = meshes.read(path)
    try:
        return cls(vertices, triangles, **params)
    except _motes.InputError as e:
        raise type(e)(f"{path}: {e}") from None


# methods some kinds add to their declared parameters
_METHODS: dict[str, dict[str, Callable[..., Any]]] = {"Plane": {"distance": _plane_distance}}
# and class methods, with their stubs
_CLASS_METHODS: dict[str, dict[str, tuple[Callable[..., Any], str]]] = {
    "TriangleMesh": {
        "from_file": (
            _mesh_from_file,
            "def from_file(cls, path: str | os.PathLike[str], **params: Any) -> Self: ...",
        )
    }
}


def _make(spec: dict[str, Any]) -> type:
    name = spec["name"]
    sig = _signature(spec)

    def __new__(cls: type, *args: Any, **kwargs: Any) -> Any:
        try:
            bound = sig.bind(*args, **kwargs)
        except TypeError as e:
            raise TypeError(f"{name}(): {e}") from None
        return _motes.Kind.__new__(cls, name, dict(bound.arguments))

    # inspect.signature(cls) and help() read the declared parameters from here
    __new__.__signature__ = sig.replace(  # type: ignore[attr-defined]
        parameters=[
            inspect.Parameter("cls", inspect.Parameter.POSITIONAL_ONLY),
            *sig.parameters.values(),
        ]
    )

    def parameter(param: str) -> property:
        return property(
            lambda self: _motes.Kind.__getattr__(self, param),
            doc=_param_line(next(p for p in spec["params"] if p["name"] == param)),
        )

    namespace: dict[str, Any] = {
        **{p["name"]: parameter(p["name"]) for p in spec["params"]},
        "__new__": __new__,
        "__doc__": docstring(spec),
        "__module__": "motes",
        "__qualname__": name,
        "__slots__": (),
        **_METHODS.get(name, {}),
        **{k: classmethod(f) for k, (f, _) in _CLASS_METHODS.get(name, {}).items()},
    }
    return type(name, (_motes.Kind,), namespace)


CLASSES: dict[str, type] = {spec["name"]: _make(spec) for spec in KINDS}
"""One class per declared kind, by class name."""

globals().update(CLASSES)
__all__ = list(CLASSES)


def rebuild(name: str, params: dict[str, Any]) -> Any:
    """The kind ``name`` made again from its ``parameters()``: what pickle
    calls to unpickle a force, collider, emitter or kill rule."""
    return CLASSES[name](**params)


def by_scene_type(category: str) -> dict[str, dict[str, Any]]:
    """The declarations that scene files list, in ``category`` ("force",
    "collider", "emitter" or "kill"), by their scene ``type``."""
    return {s["scene_type"]: s for s in KINDS if s["category"] == category and s["in_scenes"]}


def stub_text() -> str:
    """The text of ``_kinds.pyi``: a typed class per declared kind."""
    out = [
        '"""Stubs of the classes made from the engine\'s declarations (written by',
        "``python scripts/stubs.py``; tests/test_kinds.py checks they are current).",
        '"""',
        "",
        "import os",
        "from collections.abc import Sequence",
        "from typing import Any",
        "",
        "import numpy as np",
        "import numpy.typing as npt",
        "from typing_extensions import Self",
        "",
        "from motes._motes import Kind",
        "",
        "_ArrayLike = npt.ArrayLike",
        "_Vector = Sequence[float] | npt.NDArray[np.float64]",
        "",
        f"__all__ = {[spec['name'] for spec in KINDS]!r}",
        "",
        "KINDS: list[dict[str, Any]]",
        "CLASSES: dict[str, type[Kind]]",
        "",
        "def docstring(spec: dict[str, Any]) -> str: ...",
        "def rebuild(name: str, params: dict[str, Any]) -> Kind: ...",
        "def by_scene_type(category: str) -> dict[str, dict[str, Any]]: ...",
        "def stub_text() -> str: ...",
    ]
    for spec in KINDS:
        args = []
        for p in spec["params"]:
            t = _PY_TYPES[p["kind"]]
            if p["required"]:
                args.append(f"{p['name']}: {t}")
            elif p["default"] is None:
                args.append(f"{p['name']}: {t} | None = None")
            else:
                args.append(f"{p['name']}: {t} = {p['default']!r}")
        doc = docstring(spec).replace("\\", "\\\\")
        out += ["", "", f"class {spec['name']}(Kind):"]
        out += [
            '    """' + doc.replace("\n", "\n    ").replace("\n    \n", "\n\n") + '\n    """',
            "",
        ]
        out.append(f"    def __new__(cls, {', '.join(args)}) -> Self: ...")
        for p in spec["params"]:
            t = _PY_TYPES[p["kind"]]
            if p["kind"] in (
                "vector",
                "per_item",
                "pairs",
                "quaternion",
                "points",
                "triangles",
                "triple",
            ):
                t = "Any"
            optional = " | None" if not p["required"] and p["default"] is None else ""
            out += ["    @property", f"    def {p['name']}(self) -> {t}{optional}: ..."]
        if spec["name"] in _METHODS:
            for method in _METHODS[spec["name"]]:
                out.append(
                    f"    def {method}(self, points: _ArrayLike) -> npt.NDArray[np.float64]: ..."
                )
        for _, stub in _CLASS_METHODS.get(spec["name"], {}).values():
            out += ["    @classmethod", f"    {stub}"]
    return "\n".join(out) + "\n"
