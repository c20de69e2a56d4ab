"""Compiles a validated scene into a ready system (``ParticleSystem`` or ``FlowSystem``).

Random placements and velocities come from ``numpy.random.default_rng``
keyed by ``(seed, index of the set)``: the same scene gives the same system
bit for bit, and adding a set does not change the others.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from motes import _kinds, _motes
from motes.scene import models

if TYPE_CHECKING:
    from motes.scene import Scene

System = _motes.ParticleSystem | _motes.FlowSystem


def _vec(v: list[float] | None, dim: int, default: float = 0.0) -> np.ndarray:
    return np.full(dim, default) if v is None else np.asarray(v, dtype=np.float64)


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _unit_ball(
    k: int, n: int, rng: np.random.Generator, placement: str, surface: bool
) -> np.ndarray:
    """n points in (or on) the k-dimensional unit ball."""
    if surface:
        if placement == "jittered":
            if k == 2:
                a = (np.arange(n) + rng.random()) * (2 * math.pi / n)
                return np.stack([np.cos(a), np.sin(a)], axis=1)
            # a Fibonacci lattice, turned by a random angle
            i = np.arange(n) + 0.5
            z = 1 - 2 * i / n
            a = math.pi * (1 + 5**0.5) * i + rng.random() * 2 * math.pi
            r = np.sqrt(np.maximum(0.0, 1 - z * z))
            return np.stack([r * np.cos(a), z, r * np.sin(a)], axis=1)
        d = rng.normal(size=(n, k))
        out: np.ndarray = d / np.linalg.norm(d, axis=1, keepdims=True)
        return out
    if placement == "jittered":
        m = max(1, math.ceil((n / (math.pi / 4 if k == 2 else math.pi / 6)) ** (1 / k)))
        while True:
            c = (np.indices((m,) * k).reshape(k, -1).T + 0.5) * (2 / m) - 1
            inside = c[np.einsum("ij,ij->i", c, c) <= 1]
            if len(inside) >= n:
                break
            m += 1
        chosen = np.sort(rng.choice(len(inside), size=n, replace=False))
        out = inside[chosen] + (rng.random((n, k)) - 0.5) * (2 / m)
        return out
    d = rng.normal(size=(n, k))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * rng.random((n, 1)) ** (1 / k)


def _positions(s: models.ParticleSet, dim: int, rng: np.random.Generator) -> np.ndarray:
    n = s.size(dim)
    if isinstance(s, models.PointsSet):
        return np.asarray(s.positions, dtype=np.float64)
    if isinstance(s, models.GridSet):
        ids = np.arange(n)
        coords = []
        for c in s.counts:
            coords.append(ids % c)
            ids = ids // c
        x = _vec(s.origin, dim) + s.spacing * np.stack(coords, axis=1).astype(np.float64)
        if s.jitter > 0:
            x += rng.uniform(-s.jitter, s.jitter, size=(n, dim))
        return x
    if isinstance(s, models.LineSet):
        t = np.linspace(0.0, 1.0, n)[:, None]
        a, b = np.asarray(s.start), np.asarray(s.end)
        out: np.ndarray = a + t * (b - a)
        return out
    if isinstance(s, models.BoxSet):
        lo, hi = np.asarray(s.min), np.asarray(s.max)
        if s.placement == "random":
            out = lo + (hi - lo) * rng.random((n, dim))
            return out
        m = max(1, math.ceil(n ** (1 / dim) - 1e-9))
        while m**dim < n:
            m += 1
        cells = np.sort(rng.choice(m**dim, size=n, replace=False))
        coords = []
        for _ in range(dim):
            coords.append(cells % m)
            cells = cells // m
        u = (np.stack(coords, axis=1) + rng.random((n, dim))) / m
        out = lo + (hi - lo) * u
        return out
    if isinstance(s, models.BallSet):
        center = np.asarray(s.center)
        if dim == 3 and s.shape == "disk":
            p = _unit_ball(2, n, rng, s.placement, s.surface) * s.radius
            e1, e2 = _plane_basis(_vec(s.normal, 3) if s.normal else np.array([0.0, 1.0, 0.0]))
            out = center + p[:, :1] * e1 + p[:, 1:] * e2
            return out
        return center + _unit_ball(dim, n, rng, s.placement, s.surface) * s.radius
    raise AssertionError(f"unknown set {type(s).__name__}")


def particle_arrays(scene: Scene) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(positions, velocities, masses) of each set, in the scene's order."""
    dim, seed = scene.dim, scene.simulation.seed
    out = []
    for i, s in enumerate(scene.model.particles):
        rng = np.random.default_rng([seed, i])
        x = _positions(s, dim, rng)
        n = len(x)
        if isinstance(s, models.PointsSet) and s.velocities is not None:
            v = np.asarray(s.velocities, dtype=np.float64)
        else:
            v = np.tile(_vec(s.velocity, dim), (n, 1))
        if s.velocity_spread > 0:
            v = v + rng.normal(0.0, s.velocity_spread, size=(n, dim))
        if isinstance(s, models.PointsSet) and s.masses is not None:
            m = np.asarray(s.masses, dtype=np.float64)
        else:
            m = np.full(n, s.mass)
        out.append((x, v, m))
    return out


def _grid_pairs(counts: list[int], g: models.GridSprings) -> np.ndarray:
    k = len(counts)
    ids = np.arange(math.prod(counts)).reshape(counts[::-1])  # ids[z, y, x], x fastest
    axes = [k - 1 - a for a in range(k)]  # array axis of grid axis a
    out = []

    def shift(arr: np.ndarray, axis: int, lo: int, hi: int | None) -> np.ndarray:
        sl = [slice(None)] * k
        sl[axis] = slice(lo, hi)
        return arr[tuple(sl)]

    if g.structural:
        for ax in axes:
            if ids.shape[ax] > 1:
                out.append(
                    np.stack([shift(ids, ax, 0, -1).ravel(), shift(ids, ax, 1, None).ravel()], 1)
                )
    if g.shear:
        for i, a in enumerate(axes):
            for b in axes[i + 1 :]:
                if ids.shape[a] > 1 and ids.shape[b] > 1:
                    p = shift(shift(ids, a, 0, -1), b, 0, -1)
                    q = shift(shift(ids, a, 1, None), b, 1, None)
                    r = shift(shift(ids, a, 1, None), b, 0, -1)
                    s = shift(shift(ids, a, 0, -1), b, 1, None)
                    out.append(np.stack([p.ravel(), q.ravel()], 1))
                    out.append(np.stack([r.ravel(), s.ravel()], 1))
    if g.bend:
        for ax in axes:
            if ids.shape[ax] > 2:
                out.append(
                    np.stack([shift(ids, ax, 0, -2).ravel(), shift(ids, ax, 2, None).ravel()], 1)
                )
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)


def spring_groups(scene: Scene) -> list[tuple[np.ndarray, models.SpringGroup]]:
    """(global index pairs, group) of each spring group."""
    layout = {s.name: s for s in scene.layout()}
    sets = {s.name: s for s in scene.model.particles}
    out = []
    for g in scene.model.springs:
        a = layout[g.set]
        if isinstance(g, models.PairSprings):
            b = layout[g.to_set] if g.to_set else a
            p = np.asarray(g.pairs, dtype=np.int64)
            pairs = np.stack([p[:, 0] % a.count + a.start, p[:, 1] % b.count + b.start], axis=1)
        elif isinstance(g, models.ChainSprings):
            i = np.arange(a.count - 1, dtype=np.int64)
            pairs = np.stack([i, i + 1], axis=1)
            if g.closed and a.count > 2:
                pairs = np.concatenate([pairs, [[a.count - 1, 0]]])
            pairs = pairs + a.start
        else:
            grid = sets[g.set]
            assert isinstance(grid, models.GridSet)
            pairs = _grid_pairs(grid.counts, g).astype(np.int64) + a.start
        out.append((pairs, g))
    return out


def _declared(part: Any, category: str) -> _motes.Kind:
    """The engine object of a scene part: the class of its declared kind
    (by its ``type``), given the part's values of the kind's parameters."""
    spec = _kinds.by_scene_type(category)[part.type]
    params = {p["name"]: getattr(part, p["name"]) for p in spec["params"]}
    for p in spec["params"]:
        if p["kind"] == "keys" and params[p["name"]] is not None:
            params[p["name"]] = [k.model_dump(exclude_none=True) for k in params[p["name"]]]
    kind: _motes.Kind = _kinds.CLASSES[spec["name"]](**params)
    return kind


def noise_seed(f: models.Force, scene_seed: int) -> float | None:
    """The seed of a ``[[forces]]`` part's noise: a turbulence's own
    ``seed`` where the scene gives one, else the scene's ``[simulation]
    seed`` modulo 2^53 (so that another scene seed stirs another flow, and a
    given seed keeps its field whatever the scene's); None for the other
    kinds."""
    if f.type != "turbulence":
        return None
    given: float | None = f.seed
    return given if given is not None else float(scene_seed % (models.MAX_NOISE_SEED + 1))


def force(f: models.Force, dim: int, scene_seed: int = 0) -> _motes.Kind:
    """The engine's force object for a ``[[forces]]`` part (a 2-D or 3-D
    system: ``dim`` is checked when it is added); a turbulence without a
    seed of its own is seeded from ``scene_seed`` (:func:`noise_seed`)."""
    seed = noise_seed(f, scene_seed)
    if seed is not None:
        f = f.model_copy(update={"seed": seed})
    return _declared(f, "force")


def springs(
    pairs: np.ndarray, group: models.SpringGroup, positions: np.ndarray | None = None
) -> _motes.Kind:
    """The engine's ``Springs`` for a spring group's ``pairs``. Where the
    group gives no ``rest_length``, the rest lengths are the distances in
    ``positions`` (m), or, without them, those when the springs are added."""
    rest: Any = group.rest_length
    if rest is None and positions is not None:
        x = np.asarray(positions, dtype=np.float64)
        rest = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    return _kinds.Springs(
        pairs, stiffness=group.stiffness, damping=group.damping, rest_lengths=rest
    )


def collider(c: models.Collider) -> _motes.Kind:
    """The engine's collider for a ``[[colliders]]`` part."""
    return _declared(c, "collider")


def _declared_one(part: Any, category: str) -> _motes.Kind:
    """The engine object of an ``[[emitters]]`` or ``[[kill]]`` part (one kind each)."""
    (spec,) = _kinds.by_scene_type(category).values()
    params = {p["name"]: getattr(part, p["name"]) for p in spec["params"]}
    kind: _motes.Kind = _kinds.CLASSES[spec["name"]](**params)
    return kind


def emitter(e: models.Emitter) -> _motes.Kind:
    """The engine's ``Emitter`` for an ``[[emitters]]`` part (its
    ``attributes`` and ``on_death_of`` go to ``add_emitter``)."""
    return _declared_one(e, "emitter")


def emitter_extras(e: models.Emitter) -> dict[str, Any]:
    """The keyword arguments of ``add_emitter`` an ``[[emitters]]`` part
    gives besides the emitter: its attributes and its mesh."""
    out: dict[str, Any] = {"attributes": dict(e.attributes) or None}
    if e.mesh_points is not None:
        out["mesh_points"] = np.asarray(e.mesh_points, dtype=np.float64)
    if e.mesh_vertices is not None:
        out["mesh_vertices"] = np.asarray(e.mesh_vertices, dtype=np.float64)
        out["mesh_triangles"] = np.asarray(e.mesh_triangles or [], dtype=np.int64).reshape(-1, 3)
    if e.keyframes is not None:
        k = np.asarray(e.keyframes, dtype=np.float64)
        out["keyframe_times"] = k[:, 0]
        out["keyframe_positions"] = k[:, 1:]
    return out


def kill(k: models.Kill) -> _motes.Kind:
    """The engine's ``Kill`` rule for a ``[[kill]]`` part."""
    return _declared_one(k, "kill")


def engine_indices(scene: Scene) -> dict[tuple[str, int], int]:
    """Where the parts of ``scene`` are in the system :func:`build` makes:
    ``("forces", i)`` and ``("springs", j)`` map to force indices (a spring
    group without springs has none), ``("colliders", k)`` to collider indices."""
    out: dict[tuple[str, int], int] = {}
    model = scene.model
    for i in range(len(model.forces)):
        out[("forces", i)] = i
    index = len(model.forces)
    for j, (pairs, _) in enumerate(scene.spring_groups()):
        if len(pairs):
            out[("springs", j)] = index
            index += 1
    for k in range(len(model.colliders)):
        out[("colliders", k)] = k
    return out


def build(scene: Scene) -> System:
    """A ready system for ``scene`` at t = 0: forces in the scene's order,
    then one ``Springs`` per spring group, then the colliders (the order
    :func:`engine_indices` reports)."""
    model, dim = scene.model, scene.dim
    arrays = particle_arrays(scene)
    if model.simulation.system == "flow":
        x = np.concatenate([a[0] for a in arrays])
        fl = model.flow
        if isinstance(fl, models.UniformFlowField):
            field: _motes.UniformFlow | _motes.RotationFlow = _motes.UniformFlow(fl.velocity)
        else:
            assert isinstance(fl, models.RotationFlowField)
            field = _motes.RotationFlow(fl.center, fl.angular_velocity)
        return _motes.FlowSystem(x, field)
    ps = _motes.ParticleSystem(dim=dim, dtype=model.simulation.dtype)
    for x, v, m in arrays:
        ps.add_particles(x, v, masses=m)
    layout = {s.name: s for s in scene.layout()}
    for p in model.pins:
        s = layout[p.set]
        ps.pin(np.asarray(p.indices, dtype=np.int64) % s.count + s.start)
    for f in model.forces:
        ps.add_force(force(f, dim, model.simulation.seed))
    for pairs, g in scene.spring_groups():
        if len(pairs):
            ps.add_force(springs(pairs, g))
    for c in model.colliders:
        ps.add_collider(collider(c))
    ps.seed = model.simulation.seed
    if model.simulation.max_particles is not None:
        ps.max_particles = model.simulation.max_particles
    for k in model.kill:
        ps.add_kill_rule(kill(k))
    emitter_index = {e.name: i for i, e in enumerate(model.emitters) if e.name is not None}
    ids = ps.ids
    for e in model.emitters:
        source: Any = None
        if e.on_death_of is not None:
            if e.on_death_of in emitter_index:
                source = emitter_index[e.on_death_of]
            else:
                s = layout[e.on_death_of]
                source = ids[s.start : s.start + s.count]
        ps.add_emitter(emitter(e), on_death_of=source, **emitter_extras(e))
    return ps
