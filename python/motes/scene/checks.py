"""Checks that need the whole scene: vector lengths against ``dim``, names
and references between parts, index ranges, what a flow system may hold,
and the memory the scene would need, before anything is allocated.

They run on every part that passed the type checks (after type errors, on the
parts that are valid on their own, see :func:`valid_parts`), so one run
reports every problem.
"""

from __future__ import annotations

import difflib
import math
from types import SimpleNamespace
from typing import Any

from pydantic import TypeAdapter, ValidationError

from motes._sizes import human_bytes, memory_available
from motes.ramps import row_problems
from motes.scene import models
from motes.scene.document import Document
from motes.scene.limits import check_limits
from motes.scene.problems import Problems

BUILT_IN_ATTRIBUTES = (
    "age",
    "lifetime",
    "radius",
    "color",
    "hits",
    "emitter",
    "hit_time",
    "hit_position",
    "hit_normal",
)
"""The attributes the engine defines (their widths are fixed, or the scene's dim)."""

__all__ = ["check", "count_springs", "valid_parts"]


def count_springs(model: models.SceneModel) -> int:
    sets = {s.name: s for _, s in _live(model.particles)}
    total = 0
    for _, g in _live(model.springs):
        s = sets.get(g.set)
        if s is None:
            continue
        if isinstance(g, models.PairSprings):
            total += len(g.pairs)
        elif isinstance(g, models.ChainSprings):
            n = s.size(model.simulation.dim)
            total += n if g.closed and n > 2 else n - 1
        elif isinstance(g, models.GridSprings) and isinstance(s, models.GridSet):
            c = s.counts
            for a in range(len(c)):
                others = math.prod(c) // c[a]
                if g.structural:
                    total += max(c[a] - 1, 0) * others
                if g.bend:
                    total += max(c[a] - 2, 0) * others
            if g.shear:
                for a in range(len(c)):
                    for b in range(a + 1, len(c)):
                        rest = math.prod(c) // (c[a] * c[b])
                        total += 2 * max(c[a] - 1, 0) * max(c[b] - 1, 0) * rest
    return total


def _live(items: list[Any]) -> list[tuple[int, Any]]:
    """The parts that passed validation, with their indices in the document."""
    return [(i, x) for i, x in enumerate(items) if x is not None]


def memory_needed(particles: int, springs: int, dim: int, dtype: str) -> int:
    """Bytes a scene's build peaks at: per particle, eight arrays of `dim`
    values (state, forces, the integrators' buffers) and four of 8 bytes;
    per spring, the pairs, rest lengths and coefficients and the build's
    transient index tables (measured on cloth builds in float64: about 111
    bytes a spring; tests/test_core_limits.py checks the whole estimate
    against a build's measured peak)."""
    width = 4 if dtype == "float32" else 8
    return particles * (width * dim * 8 + 8 * 4) + springs * (8 * 11 + width * dim)


UNIT_TOLERANCE = 1e-6
"""How far from 1 a key's rotation quaternion's length may be (the engine's)."""


def motion(prefix: tuple[str | int, ...], c: Any, dim: int, out: Problems) -> None:
    """A collider's motion: velocities or keys, not both; an angular velocity
    about z in 2-D; keys with ``dim`` components, times strictly ascending,
    unit rotations (about z in 2-D)."""
    keys = getattr(c, "keys", None)
    spin = getattr(c, "angular_velocity", None)
    if keys is not None and (getattr(c, "velocity", None) is not None or spin is not None):
        out.add(
            (*prefix, "keys"),
            "give either velocity/angular_velocity or keys, not both (one motion or the other)",
        )
    if spin is not None and dim == 2 and (spin[0] != 0 or spin[1] != 0):
        out.add((*prefix, "angular_velocity"), "in 2-D a collider turns about z: [0, 0, wz]")
    keys = keys or []
    for j, k in enumerate(keys):
        here = (*prefix, "keys", j)
        if k.center is not None and len(k.center) != dim:
            out.add(
                (*here, "center"), f"expected {dim} components (dim = {dim}), got {len(k.center)}"
            )
        if j > 0 and not k.t > keys[j - 1].t:
            out.add((*here, "t"), f"key times must be strictly ascending (after {keys[j - 1].t})")
        if k.rotation is not None:
            length = math.sqrt(sum(q * q for q in k.rotation))
            if abs(length - 1.0) > UNIT_TOLERANCE:
                out.add(
                    (*here, "rotation"),
                    f"must be a unit quaternion [w, x, y, z] (length 1 within "
                    f"{UNIT_TOLERANCE:g}), got length {length:.9g}",
                )
            elif dim == 2 and (k.rotation[1] != 0 or k.rotation[2] != 0):
                out.add((*here, "rotation"), "in 2-D a collider turns about z: x = y = 0")


def check(model: Any, doc: Document, out: Problems) -> None:
    """Checks that need the whole scene. ``model`` is a ``SceneModel``, or
    after type errors a stand-in whose failed parts are None."""
    sim = model.simulation
    raw = doc.data.get("particles") if isinstance(doc.data, dict) else None
    raw_names = (
        # only text names: a name that is a table or an array is reported by the type checks
        {p.get("name") for p in raw if isinstance(p, dict) and isinstance(p.get("name"), str)}
        if isinstance(raw, list)
        else set()
    )
    dim = sim.dim

    def vectors(prefix: tuple[str | int, ...], part: models.Part) -> None:
        for name in part.vector_fields:
            value = getattr(part, name)
            if value is not None and len(value) != dim:
                out.add(
                    (*prefix, name), f"expected {dim} components (dim = {dim}), got {len(value)}"
                )
        if isinstance(part, models.PointsSet):
            for key in ("positions", "velocities"):
                for i, v in enumerate(getattr(part, key) or []):
                    if len(v) != dim:
                        out.add(
                            (*prefix, key, i),
                            f"expected {dim} components (dim = {dim}), got {len(v)}",
                        )
        if isinstance(part, models.GridSet) and len(part.counts) != dim:
            out.add(
                (*prefix, "counts"), f"expected {dim} counts (dim = {dim}), got {len(part.counts)}"
            )

    def unique(kind: str, items: list[Any]) -> None:
        seen: dict[str, int] = {}
        for i, item in _live(items):
            name = item.name
            if name is None:
                continue
            if name in seen:
                out.add((kind, i, "name"), f"the name `{name}` is taken by {kind}[{seen[name]}]")
            seen[name] = i

    for i, s in _live(model.particles):
        vectors(("particles", i), s)
        n = s.size(dim)
        if isinstance(s, models.PointsSet):
            for key in ("velocities", "masses"):
                arr = getattr(s, key)
                if arr is not None and len(arr) != n:
                    out.add(
                        ("particles", i, key),
                        f"expected {n} items (one per position), got {len(arr)}",
                    )
        if isinstance(s, models.BallSet):
            if s.shape == "sphere" and dim != 3:
                out.add(("particles", i, "shape"), "a sphere needs dim = 3; use `disk` in 2-D")
            if s.normal is not None and dim == 2:
                out.add(("particles", i, "normal"), "only 3-D disks take a normal")
            if s.normal is not None and not any(s.normal):
                out.add(("particles", i, "normal"), "the normal must not be zero")
        if isinstance(s, models.BoxSet) and len(s.min) == len(s.max):
            if any(lo > hi for lo, hi in zip(s.min, s.max, strict=True)):
                out.add(("particles", i, "max"), "every component of `max` must be >= `min`")
    unique("particles", model.particles)
    sets = {s.name: (i, s) for i, s in _live(model.particles)}
    names = list(sets)

    def ref(path: tuple[str | int, ...], name: str | None) -> Any:
        if name is None or (name in raw_names and name not in sets):
            return None  # a set with problems of its own
        if name not in sets:
            close = difflib.get_close_matches(name, names, n=1, cutoff=0.5)
            hint = f"; did you mean `{close[0]}`?" if close else f" (sets: {', '.join(names)})"
            out.add(path, f"no particle set is named `{name}`{hint}")
            return None
        return sets[name][1]

    def index_ok(path: tuple[str | int, ...], index: int, set_: Any) -> None:
        n = set_.size(dim)
        if not -n <= index < n:
            out.add(path, f"index {index} is out of range for set `{set_.name}` of {n} particles")

    for i, g in _live(model.springs):
        s = ref(("springs", i, "set"), g.set)
        if isinstance(g, models.PairSprings):
            t = ref(("springs", i, "to_set"), g.to_set) if g.to_set else s
            if s is not None and t is not None:
                for j, (a, b) in enumerate(g.pairs):
                    index_ok(("springs", i, "pairs", j, 0), a, s)
                    index_ok(("springs", i, "pairs", j, 1), b, t)
                    if s is t and a % s.size(dim) == b % s.size(dim):
                        out.add(
                            ("springs", i, "pairs", j), "a spring needs two different particles"
                        )
        elif (
            isinstance(g, models.GridSprings)
            and s is not None
            and not isinstance(s, models.GridSet)
        ):
            out.add(
                ("springs", i, "set"), f"`grid` springs need a grid set; `{s.name}` is a {s.shape}"
            )
        elif isinstance(g, models.ChainSprings) and s is not None and s.size(dim) < 2:
            out.add(("springs", i, "set"), f"a chain needs at least 2 particles; `{s.name}` has 1")
    unique("springs", model.springs)
    for i, p in _live(model.pins):
        s = ref(("pins", i, "set"), p.set)
        if s is not None:
            for j, k in enumerate(p.indices):
                index_ok(("pins", i, "indices", j), k, s)
    unique("pins", model.pins)
    for key, items in (
        ("forces", model.forces),
        ("colliders", model.colliders),
        ("emitters", model.emitters),
        ("kill", model.kill),
    ):
        for i, part in _live(items):
            vectors((key, i), part)
        unique(key, items)
    for i, c in _live(model.colliders):
        motion(("colliders", i), c, dim, out)
    emitter_names = {e.name: i for i, e in _live(model.emitters) if e.name is not None}
    for i, e in _live(model.emitters):
        for j, row in enumerate(e.keyframes or []):
            if len(row) != dim + 1:
                out.add(
                    ("emitters", i, "keyframes", j),
                    f"expected a time and {dim} components (dim = {dim}), got {len(row)} numbers",
                )
            elif j > 0 and row[0] <= e.keyframes[j - 1][0]:
                out.add(("emitters", i, "keyframes", j, 0), "keyframe times must ascend")
        for j, row in enumerate(e.mesh_points or []):
            if len(row) != dim:
                out.add(
                    ("emitters", i, "mesh_points", j),
                    f"expected {dim} components (dim = {dim}), got {len(row)}",
                )
        if (e.mesh_vertices is None) != (e.mesh_triangles is None):
            out.add(("emitters", i), "`mesh_vertices` and `mesh_triangles` go together")
        elif e.mesh_vertices is not None:
            if dim != 3:
                out.add(("emitters", i, "mesh_vertices"), "a triangle mesh needs dim = 3")
            for j, tri in enumerate(e.mesh_triangles or []):
                for k, v in enumerate(tri):
                    if v >= len(e.mesh_vertices):
                        out.add(
                            ("emitters", i, "mesh_triangles", j, k),
                            f"vertex {v} is out of range for {len(e.mesh_vertices)} vertices",
                        )
        want = {"points": e.mesh_points is not None, "triangles": e.mesh_vertices is not None}
        if e.source in want and not want[e.source]:
            out.add(
                ("emitters", i, "source"),
                f"`{e.source}` needs "
                + (
                    "`mesh_points`"
                    if e.source == "points"
                    else "`mesh_vertices` and `mesh_triangles`"
                ),
            )
        for name in e.attributes:
            if name in BUILT_IN_ATTRIBUTES:
                out.add(
                    ("emitters", i, "attributes", name),
                    f"`{name}` clashes with a built-in attribute (the emitter's own "
                    "parameters set age, lifetime, radius and color; hits, emitter, "
                    "hit_time, hit_position and hit_normal are the engine's)",
                )
        src = e.on_death_of
        if src is None:
            continue
        if e.per_death == 0:
            out.add(("emitters", i, "on_death_of"), "answers deaths only with `per_death` > 0")
        elif src in emitter_names and emitter_names[src] > i:
            out.add(
                ("emitters", i, "on_death_of"),
                f"emitter `{src}` comes later: an emitter answers the deaths of itself or an earlier one",
            )
        elif src not in emitter_names and src not in sets and src not in raw_names:
            choices = names + list(emitter_names)
            close = difflib.get_close_matches(src, choices, n=1, cutoff=0.5)
            hint = f"; did you mean `{close[0]}`?" if close else ""
            out.add(
                ("emitters", i, "on_death_of"),
                f"no particle set or emitter is named `{src}`{hint}",
            )
    raw_sets = doc.data.get("particles") if isinstance(doc.data, dict) else None
    if not model.particles and not model.emitters and not raw_sets:
        out.add(("particles",), "a scene needs particle sets or emitters")
    for i, c in _live(model.colliders):
        normal = getattr(c, "normal", None)
        if normal is not None and len(normal) == dim and not any(normal):
            out.add(("colliders", i, "normal"), "the normal must not be zero")
    for i, f in _live(model.forces):
        axis = getattr(f, "axis", None) if isinstance(f, models.VortexForce) else None
        if axis is not None:
            if dim == 2:
                out.add(("forces", i, "axis"), "only 3-D vortices take an axis")
            elif not any(axis):
                out.add(("forces", i, "axis"), "the axis must not be zero")

    if sim.system == "flow":
        if model.flow is None:
            out.add(("simulation", "system"), "a `flow` system needs a [flow] table with its field")
        else:
            vectors(("flow",), model.flow)
            w = (
                model.flow.angular_velocity
                if isinstance(model.flow, models.RotationFlowField)
                else None
            )
            if isinstance(w, list) and dim == 2:
                out.add(("flow", "angular_velocity"), "in 2-D the angular velocity is a number")
            if isinstance(w, float) and dim == 3:
                pass  # about +y
        for key in ("springs", "pins", "forces", "colliders", "emitters", "kill"):
            if getattr(model, key):
                out.add(
                    (key,), f"a `flow` system has no {key}: its particles only follow the field"
                )
        if sim.integrator not in models.FLOW_INTEGRATORS:
            out.add(
                ("simulation", "integrator"),
                f"a `flow` system is first order: use euler, midpoint, rk4 or rk45, not `{sim.integrator}`",
            )
    elif model.flow is not None:
        out.add(("flow",), 'a [flow] field needs `system = "flow"` in [simulation]')

    ramps = getattr(model, "ramps", None)
    if ramps is not None:
        for kind in ("color", "size"):
            rows = getattr(ramps, kind)
            for where, message in row_problems(rows, kind) if rows is not None else []:
                out.add(("ramps", kind, *where), message)

    # the size of it all, before anything is allocated
    n = sum(s.size(dim) for _, s in _live(model.particles))
    springs = count_springs(model)
    need = memory_needed(n, springs, dim, sim.dtype)
    have = memory_available()
    too_big = have is not None and need > 0.8 * have
    if have is not None and too_big and _live(model.particles):
        path: tuple[str | int, ...] = ("particles",)
        biggest, big = max(_live(model.particles), key=lambda item: item[1].size(dim))
        key = "counts" if isinstance(big, models.GridSet) else "count"
        path = ("particles", biggest, key) if hasattr(big, key) else ("particles", biggest)
        out.add(
            path,
            f"the scene needs about {human_bytes(need)} of memory ({n:,} particles, {springs:,} springs); "
            f"this machine has {human_bytes(have)} available",
        )
    if sim.frames > 10_000_000:
        out.add(("simulation", "fps"), f"{sim.frames:,} frames is too many (at most 10,000,000)")
    # what the build does with every number, and whether the run could finish
    check_limits(model, out, n, dt_given=("simulation", "dt") in doc.values, sized=not too_big)


_ADAPTERS: dict[str, TypeAdapter[Any]] = {
    "particles": TypeAdapter(models.ParticleSet),
    "springs": TypeAdapter(models.SpringGroup),
    "pins": TypeAdapter(models.Pin),
    "forces": TypeAdapter(models.Force),
    "colliders": TypeAdapter(models.Collider),
    "emitters": TypeAdapter(models.Emitter),
    "kill": TypeAdapter(models.Kill),
}


def valid_parts(data: dict[str, Any]) -> Any:
    """The parts of a scene that are valid on their own (the others None),
    so that whole-scene checks can still report on them."""

    def one(adapter: TypeAdapter[Any], value: Any) -> Any:
        try:
            return adapter.validate_python(value)
        except ValidationError:
            return None

    sim = one(TypeAdapter(models.Simulation), data.get("simulation", {}))
    if sim is None:
        raw = data.get("simulation")
        dim = raw.get("dim") if isinstance(raw, dict) else None
        sim = models.Simulation(dim=dim if dim in (2, 3) and not isinstance(dim, bool) else 3)
    parts = {}
    for key, adapter in _ADAPTERS.items():
        raw = data.get(key, [])
        parts[key] = [one(adapter, v) for v in raw] if isinstance(raw, list) else []
    flow = None
    if data.get("flow") is not None:
        flow = one(TypeAdapter(models.FlowField), data["flow"])
    ramps = None
    if data.get("ramps") is not None:
        ramps = one(TypeAdapter(models.RampsTable), data["ramps"])
    return SimpleNamespace(simulation=sim, flow=flow, ramps=ramps, **parts)
