"""The format's own documentation, generated from the models: the JSON
Schema (``motes schema``, ``docs/scene.schema.json``) and the key reference
of ``docs/scenes.md`` (``motes schema --markdown``)."""

from __future__ import annotations

from typing import Any

from motes.scene import models
from motes.scene.models import SceneModel

__all__ = ["json_schema", "reference_markdown"]


def json_schema() -> dict[str, Any]:
    """The JSON Schema of the scene format (draft 2020-12)."""
    schema = SceneModel.model_json_schema()
    return schema


def _type_of(prop: dict[str, Any], defs: dict[str, Any]) -> str:
    if "$ref" in prop or "oneOf" in prop:
        return "table"
    if "const" in prop:
        return f"`{prop['const']!r}`".replace("'", '"')
    if "enum" in prop:
        return " \\| ".join(
            f"`{e}`".replace("'", '"') if not isinstance(e, str) else f'`"{e}"`'
            for e in prop["enum"]
        )
    if "anyOf" in prop:
        parts = [_type_of(p, defs) for p in prop["anyOf"] if p.get("type") != "null"]
        return " or ".join(parts)
    t = prop.get("type")
    if t == "array":
        inner = _type_of(prop.get("items", {}), defs)
        lo, hi = prop.get("minItems"), prop.get("maxItems")
        size = f"{lo}" if lo == hi and lo is not None else (f"{lo}–{hi}" if hi else "")
        if inner in ("number", "integer") and size == "2–3":
            return "vector"
        inner = "tables" if inner == "table" else inner
        return f"array of {inner}" + (f" ({size})" if size else "")
    return {"number": "number", "integer": "integer", "string": "string", "boolean": "boolean"}.get(
        str(t), str(t)
    )


def _range_of(prop: dict[str, Any]) -> str:
    if "anyOf" in prop:
        for p in prop["anyOf"]:
            r = _range_of(p)
            if r:
                return r
        return ""
    parts = []
    for key, sym in (
        ("exclusiveMinimum", ">"),
        ("minimum", "≥"),
        ("exclusiveMaximum", "<"),
        ("maximum", "≤"),
    ):
        if key in prop:
            value = prop[key]
            shown = (
                "2⁶³"
                if value == 2**63
                else (f"{value:g}" if isinstance(value, float) else f"{value}")
            )
            parts.append(f"{sym} {shown}")
    return ", ".join(parts)


def reference_markdown() -> str:
    """The key reference of docs/scenes.md, generated from the models."""
    schema = json_schema()
    defs = schema.get("$defs", {})
    order = [
        ("Scene (top level)", schema),
        ("[simulation]", defs["Simulation"]),
        ('[[particles]] shape = "points"', defs["PointsSet"]),
        ('[[particles]] shape = "grid"', defs["GridSet"]),
        ('[[particles]] shape = "line"', defs["LineSet"]),
        ('[[particles]] shape = "box"', defs["BoxSet"]),
        ('[[particles]] shape = "sphere" or "disk"', defs["BallSet"]),
        ('[[springs]] kind = "pairs"', defs["PairSprings"]),
        ('[[springs]] kind = "chain"', defs["ChainSprings"]),
        ('[[springs]] kind = "grid"', defs["GridSprings"]),
        ("[[pins]]", defs["Pin"]),
        *[(f'[[forces]] type = "{t}"', defs[m.__name__]) for t, m in models.FORCE_MODELS.items()],
        *[
            (f'[[colliders]] type = "{t}"', defs[m.__name__])
            for t, m in models.COLLIDER_MODELS.items()
        ],
        ("[[colliders]] keys", defs["ColliderKey"]),
        ("[[emitters]]", defs[models.EmitterPart.__name__]),
        ("[[kill]]", defs[models.KillPart.__name__]),
        ('[flow] type = "uniform"', defs["UniformFlowField"]),
        ('[flow] type = "rotation"', defs["RotationFlowField"]),
        ("[ramps]", defs["RampsTable"]),
    ]
    lines = []
    for title, d in order:
        lines.append(f"### {title}")
        lines.append("")
        if d.get("description") and d is not schema:
            lines.append(" ".join(d["description"].replace("``", "`").split()))
            lines.append("")
        lines.append("| key | type | unit | default | range | meaning |")
        lines.append("|---|---|---|---|---|---|")
        required = set(d.get("required", []))
        for key, prop in d.get("properties", {}).items():
            if "default" in prop:
                default = prop["default"]
                shown = "—" if default is None else f"`{_toml(default)}`"
                if isinstance(default, dict):
                    shown = "(defaults)" if default else "`{}`"
            else:
                shown = "**required**" if key in required else "—"
            unit = prop.get("unit", "")
            meaning = " ".join(prop.get("description", "").split())
            if not meaning and "const" in prop:
                meaning = "selects this kind"
            lines.append(
                f"| `{key}` | {_type_of(prop, defs)} | {unit} | {shown} | {_range_of(prop)} | "
                f"{meaning} |"
            )
        lines.append("")
    return "\n".join(lines)


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)
