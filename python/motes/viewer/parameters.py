"""The live viewer's parameter panel, derived from the scene models.

Every field marked :class:`~motes.scene.models.Tunable` becomes a parameter
of each part that has it: its key (``forces.1.k``: the part's list, its
index, the field), label, unit (the field's ``unit``), kind (``number``,
``vector`` or ``choice``, from the field's type), choices, and range: the
field's own limits (``ge``, ``gt``, ``le``, ``lt``), narrowed by the
marker's ``min`` and ``max``. Nothing about a parameter is written twice.
"""

from __future__ import annotations

import math
import typing
from typing import Any, Literal, TypedDict

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from motes._motes import STANDARD_GRAVITY
from motes.scene.models import FLOW_INTEGRATORS, Simulation, Tunable

if typing.TYPE_CHECKING:
    from motes.scene import Scene

__all__ = [
    "Param",
    "describe_range",
    "field_param",
    "in_range",
    "scene_params",
    "simulation_params",
]


class Param(TypedDict, total=False):
    """One parameter of the panel, as ``/api/info`` lists it."""

    key: str
    label: str
    unit: str
    kind: Literal["number", "vector", "choice"]
    value: Any
    choices: list[str]
    min: float | None
    """Lower bound; included unless ``min_exclusive``."""
    max: float | None
    """Upper bound; included unless ``max_exclusive``."""
    min_exclusive: bool
    max_exclusive: bool


def _tunable(info: FieldInfo) -> Tunable | None:
    return next((m for m in info.metadata if isinstance(m, Tunable)), None)


def _base(annotation: Any) -> Any:
    """The type a field holds: ``Annotated[X, ...]`` and ``X | None`` give ``X``."""
    while True:
        if typing.get_origin(annotation) is typing.Annotated:
            annotation = typing.get_args(annotation)[0]
            continue
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if typing.get_origin(annotation) not in (Literal, list) and len(args) == 1:
            annotation = args[0]
            continue
        return annotation


def _kind(annotation: Any) -> tuple[Literal["number", "vector", "choice"], list[str]]:
    """The kind of a field's type, and its choices (for a ``Literal``)."""
    base = _base(annotation)
    if typing.get_origin(base) is Literal:
        return "choice", [str(a) for a in typing.get_args(base)]
    if typing.get_origin(base) is list:
        return "vector", []
    if base is float or base is int:
        return "number", []
    raise TypeError(f"a tunable field holds a number, a vector or a choice, not {annotation}")


def field_param(
    model: type[BaseModel], name: str, key: str, label: str, value: Any
) -> Param | None:
    """The parameter of field ``name`` of ``model`` (None if not tunable)."""
    info = model.model_fields[name]
    mark = _tunable(info)
    if mark is None:
        return None
    kind, choices = _kind(info.annotation)
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    p: Param = {
        "key": key,
        "label": label,
        "unit": str(extra.get("unit", "")),
        "kind": kind,
        "value": value,
    }
    if kind == "choice":
        p["choices"] = choices
    if kind == "number":
        lo: float | None = None
        hi: float | None = None
        lo_open = hi_open = False
        for m in info.metadata:
            if isinstance(m, annotated_types.Ge):
                lo, lo_open = float(m.ge), False  # type: ignore[arg-type]
            elif isinstance(m, annotated_types.Gt):
                lo, lo_open = float(m.gt), True  # type: ignore[arg-type]
            elif isinstance(m, annotated_types.Le):
                hi, hi_open = float(m.le), False  # type: ignore[arg-type]
            elif isinstance(m, annotated_types.Lt):
                hi, hi_open = float(m.lt), True  # type: ignore[arg-type]
        if mark.min is not None and (lo is None or mark.min >= lo):
            lo, lo_open = mark.min, lo_open and mark.min == lo
        if mark.max is not None and (hi is None or mark.max <= hi):
            hi, hi_open = mark.max, hi_open and mark.max == hi
        p["min"], p["max"] = lo, hi
        if lo_open:
            p["min_exclusive"] = True
        if hi_open:
            p["max_exclusive"] = True
    return p


def describe_range(p: Param) -> str:
    """The range of a number parameter in interval notation: ``[0.0, 1.0]``,
    ``(0.0, ∞)``."""
    lo, hi = p.get("min"), p.get("max")
    left = "(" if lo is None or p.get("min_exclusive") else "["
    right = ")" if hi is None or p.get("max_exclusive") else "]"
    return f"{left}{'-∞' if lo is None else lo}, {'∞' if hi is None else hi}{right}"


def in_range(p: Param, value: float) -> bool:
    """Whether ``value`` lies in the range of the number parameter ``p``."""
    lo, hi = p.get("min"), p.get("max")
    if lo is not None and (value < lo or (p.get("min_exclusive") and value == lo)):
        return False
    if hi is not None and (value > hi or (p.get("max_exclusive") and value == hi)):
        return False
    return math.isfinite(value)


def simulation_params(integrator: str, dt: float, *, particles: bool) -> dict[str, Param]:
    """The run's own parameters: the integrator (flow systems take the
    first-order ones) and ``dt``."""
    out: dict[str, Param] = {}
    for name, value in (("integrator", integrator), ("dt", dt)):
        p = field_param(Simulation, name, f"simulation.{name}", name, value)
        assert p is not None
        if name == "integrator" and not particles:
            p["choices"] = [c for c in p["choices"] if c in FLOW_INTEGRATORS]
        out[p["key"]] = p
    return out


def scene_params(scene: Scene) -> dict[str, Param]:
    """The parameters of the forces, spring groups and colliders of ``scene``."""
    out: dict[str, Param] = {}
    model, dim = scene.model, scene.dim
    groups: list[tuple[str, list[Any]]] = [
        ("forces", list(model.forces)),
        ("springs", list(model.springs)),
        ("colliders", list(model.colliders)),
    ]
    for head, parts in groups:
        for i, part in enumerate(parts):
            name = part.name or (f"springs {i}" if head == "springs" else part.type)
            for field in type(part).model_fields:
                value = getattr(part, field)
                if field == "g" and value is None:
                    value = [0.0, -STANDARD_GRAVITY, 0.0][:dim]
                p = field_param(type(part), field, f"{head}.{i}.{field}", f"{name}: {field}", value)
                if p is not None:
                    out[p["key"]] = p
    return out
