"""Checks that the build of a valid scene can succeed, and its run finish.

Every number of a scene is checked against what the build does with it:

- each position, velocity and mass, and each quantity derived from them (a
  grid's far corner, a box's size, a line's span, a ball's extent, random
  velocities), must be a finite number of the scene's ``dtype`` (a value
  finite in float64 may be infinite in float32);
- a direction (a 3-D disk's normal) must have a length whose square neither
  underflows nor overflows float64, so that normalising it gives a unit vector;
- every force, collider, spring group and flow field is made, as the build
  makes it, and added to an empty system of the scene's ``dim`` and
  ``dtype``: whatever the engine refuses there is reported at the part (and
  at the parameter its message names);
- the number of time steps must be one that could finish (see
  :data:`MAX_STEPS` and :data:`MAX_PARTICLE_STEPS`).

So a scene that validates also builds (``validate`` yes means ``run`` yes).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Any

import numpy as np

from motes import _kinds, _motes
from motes._errors import MotesError
from motes.scene import models
from motes.scene.problems import Problems, path_str

__all__ = [
    "MAX_PARTICLE_STEPS",
    "MAX_STEPS",
    "RANDOM_SIGMAS",
    "check_limits",
    "step_estimate",
]

MAX_STEPS = 2**40
"""At most this many time steps (about 1.1e12): at a generous 1e7 steps per
second of a one-particle scene, 30 hours."""
MAX_PARTICLE_STEPS = 2**58
"""At most this many particle-steps (particles × steps, about 2.9e17): about
a year at a generous 1e10 particle-steps per second."""
RANDOM_SIGMAS = 64.0
"""Random normal velocities (``velocity_spread``) are bounded at this many
standard deviations: beyond any draw numpy makes (its largest normal draws
are below 40)."""

Path = tuple[str | int, ...]
_REFUSALS = (MotesError, ValueError, OverflowError)
"""What the engine raises for a part it refuses (the build would raise the same)."""


def step_estimate(sim: models.Simulation) -> float:
    """The number of time steps of a fixed-step run (``duration / dt``,
    rounded up; ``inf`` where that overflows), or 0 for rk45 (it picks its
    own steps)."""
    if sim.integrator == "rk45":
        return 0.0
    q = sim.duration / sim.dt
    return float(math.ceil(q)) if math.isfinite(q) else math.inf


def _live(items: Iterable[Any]) -> list[tuple[int, Any]]:
    return [(i, x) for i, x in enumerate(items) if x is not None]


class _Limits:
    def __init__(self, model: Any, out: Problems) -> None:
        self.model, self.out = model, out
        self.dim: int = model.simulation.dim
        self.dtype: str = model.simulation.dtype
        info = np.finfo(self.dtype)
        self.big, self.tiny = float(info.max), float(info.tiny)

    def has_problem(self, path: Path) -> bool:
        """Whether a problem was reported at ``path`` or inside it already."""
        at = path_str(path)
        return any(p.path == at or p.path.startswith((at + ".", at + "[")) for p in self.out.items)

    def beyond(self, what: str) -> str:
        return f"{what} is beyond the largest {self.dtype} number ({self.big:.4g})"

    def fits(self, x: float) -> bool:
        return abs(x) <= self.big  # False for inf and NaN

    def vector(self, path: Path, v: list[float] | None) -> bool:
        for k, x in enumerate(v or []):
            if not self.fits(x):
                self.out.add((*path, k), self.beyond(f"{x:g}"))
                return False
        return True

    def rows(self, path: Path, rows: list[list[float]] | None, unit: str) -> None:
        """Each vector of a list (positions, velocities): the first culprit, with a count."""
        bad = [(j, k, x) for j, r in enumerate(rows or []) for k, x in enumerate(r)]
        bad = [b for b in bad if not self.fits(b[2])]
        if bad:
            j, k, x = bad[0]
            more = f" ({len(bad) - 1} more components like it)" if len(bad) > 1 else ""
            self.out.add((*path, j, k), self.beyond(f"{x:g} {unit}") + more)

    def mass(self, path: Path, m: float) -> bool:
        if self.tiny <= m <= self.big:
            return True
        self.out.add(
            path,
            f"a mass of {m:g} kg is outside the normal range of {self.dtype} "
            f"([{self.tiny:.4g}, {self.big:.4g}])",
        )
        return False

    def direction(self, path: Path, v: list[float]) -> None:
        """A direction the build normalises: its squared length must be a
        normal float64 number (a length of 1e-200 underflows to 0, 1e200 overflows)."""
        square = math.fsum(x * x for x in v)
        if not 2.2250738585072014e-308 <= square <= 1.7976931348623157e308:
            self.out.add(
                path,
                f"cannot be normalised: its squared length ({square:g}) underflows or "
                "overflows float64; write it with components nearer 1",
            )

    # -- the particle sets ------------------------------------------------

    def particle_set(self, i: int, s: Any) -> None:
        p: Path = ("particles", i)
        dim = self.dim
        self.mass((*p, "mass"), s.mass)
        v_max = 0.0
        if isinstance(s, models.PointsSet):
            self.rows((*p, "positions"), s.positions, "m")
            self.rows((*p, "velocities"), s.velocities, "m/s")
            for j, m in enumerate(s.masses or []):
                if not self.mass((*p, "masses", j), m):
                    break
            v_max = max((abs(x) for r in s.velocities or [] for x in r), default=0.0)
        if s.velocity is not None and self.vector((*p, "velocity"), s.velocity):
            v_max = max(v_max, max((abs(x) for x in s.velocity), default=0.0))
        if s.velocity_spread > 0 and not self.fits(v_max + RANDOM_SIGMAS * s.velocity_spread):
            self.out.add(
                (*p, "velocity_spread"),
                self.beyond(
                    f"a random velocity of {RANDOM_SIGMAS:g} standard deviations "
                    f"({RANDOM_SIGMAS:g} × {s.velocity_spread:g} m/s)"
                ),
            )
        if isinstance(s, models.GridSet):
            if not self.vector((*p, "origin"), s.origin):
                return
            origin = s.origin or [0.0] * dim
            if not math.isfinite(2 * s.jitter):  # numpy's uniform(-j, j) needs 2 j finite
                self.out.add((*p, "jitter"), f"{s.jitter:g} m is too large: 2 × jitter overflows")
                return
            for a, (o, c) in enumerate(zip(origin, s.counts, strict=False)):
                far = abs(o) + s.spacing * (c - 1) + s.jitter
                if not self.fits(far):
                    key = "jitter" if not self.fits(abs(o) + s.jitter) else "spacing"
                    self.out.add(
                        (*p, key),
                        self.beyond(f"the grid's extent along axis {a} ({far:g} m)"),
                    )
                    return
        elif isinstance(s, models.LineSet):
            if self.vector((*p, "start"), s.start) and self.vector((*p, "end"), s.end):
                for a, (x0, x1) in enumerate(zip(s.start, s.end, strict=False)):
                    if not math.isfinite(x1 - x0):
                        self.out.add(
                            (*p, "end", a),
                            f"end - start overflows float64 along axis {a} ({x1:g} - {x0:g})",
                        )
                        return
        elif isinstance(s, models.BoxSet):
            if self.vector((*p, "min"), s.min) and self.vector((*p, "max"), s.max):
                for a, (lo, hi) in enumerate(zip(s.min, s.max, strict=False)):
                    if not math.isfinite(hi - lo):
                        self.out.add(
                            (*p, "max", a),
                            f"the box's size max - min overflows float64 along axis {a} "
                            f"({hi:g} - {lo:g})",
                        )
                        return
        elif isinstance(s, models.BallSet):
            if self.vector((*p, "center"), s.center):
                # jittered placements reach a little beyond the unit ball: 2 radii bound them
                far = max((abs(c) for c in s.center), default=0.0) + 2 * s.radius
                if not self.fits(far):
                    self.out.add((*p, "radius"), self.beyond(f"the region's extent ({far:g} m)"))
            if s.normal is not None and len(s.normal) == 3 and any(s.normal):
                self.direction((*p, "normal"), s.normal)

    # -- the parts the engine makes ----------------------------------------

    def refused(self, path: Path, params: Iterable[str], e: Exception) -> None:
        """A part the engine refused: at the parameter its message names
        first (the engine names the parameter, then what it needs, which may
        mention others or values that are also parameters' names)."""
        message = str(e)
        named = []
        for name in params:
            m = re.search(rf"\b{re.escape(name)}\b", message)
            if m:
                named.append((m.start(), -len(name), name))
        if named:
            self.out.add((*path, min(named)[2]), f"refused by the engine: {message}")
            return
        self.out.add(path, f"refused by the engine: {message}")

    def empty_system(self, particles: int = 0) -> _motes.ParticleSystem:
        ps = _motes.ParticleSystem(dim=self.dim, dtype=self.dtype)
        if particles:
            x = np.zeros((particles, self.dim))
            x[1:, 0] = 1.0
            ps.add_particles(x, np.zeros_like(x), masses=np.ones(particles))
        return ps

    def kinds(self) -> None:
        from motes.scene import compile as _compile

        for key in ("forces", "colliders", "emitters", "kill"):
            for i, part in _live(getattr(self.model, key, [])):
                if self.has_problem((key, i)):
                    continue  # reported already (a vector's length, a 2-D axis)
                params = [n for n in type(part).model_fields if n not in ("type", "name")]
                try:
                    ps = self.empty_system()
                    if key == "forces":
                        ps.add_force(_compile.force(part, self.dim))
                    elif key == "colliders":
                        ps.add_collider(_compile.collider(part))
                    elif key == "emitters":
                        ps.add_emitter(_compile.emitter(part), **_compile.emitter_extras(part))
                    else:
                        ps.add_kill_rule(_compile.kill(part))
                except _REFUSALS as e:
                    self.refused((key, i), params, e)

    def springs(self) -> None:
        for i, g in _live(self.model.springs):
            if self.has_problem(("springs", i)):
                continue
            rest = g.rest_length if g.rest_length is not None else 1.0
            try:
                ps = self.empty_system(2)
                ps.add_force(
                    _kinds.Springs(
                        np.array([[0, 1]], dtype=np.int64),
                        stiffness=g.stiffness,
                        damping=g.damping,
                        rest_lengths=rest,
                    )
                )
            except _REFUSALS as e:
                self.refused(("springs", i), ("stiffness", "damping", "rest_length"), e)

    def flow(self) -> None:
        fl = self.model.flow
        if fl is None or self.has_problem(("flow",)):
            return
        w = getattr(fl, "angular_velocity", None)
        if isinstance(w, list) and len(w) != 3:
            return
        try:
            field: _motes.UniformFlow | _motes.RotationFlow
            if isinstance(fl, models.UniformFlowField):
                field = _motes.UniformFlow(fl.velocity)
            else:
                field = _motes.RotationFlow(fl.center, fl.angular_velocity)
            _motes.FlowSystem(np.zeros((1, self.dim)), field)
        except _REFUSALS as e:
            self.refused(("flow",), type(fl).model_fields, e)

    # -- the run -----------------------------------------------------------

    def steps(self, n: int, dt_given: bool) -> None:
        sim = self.model.simulation
        steps = step_estimate(sim)
        work = steps * max(n, 1)
        if steps <= MAX_STEPS and work <= MAX_PARTICLE_STEPS:
            return
        path: Path = ("simulation", "dt" if dt_given else "duration")
        self.out.add(
            path,
            f"duration / dt = {sim.duration:g} s / {sim.dt:g} s is {steps:.3g} steps "
            f"({work:.3g} particle-steps for {n:,} particles): more than could finish "
            "(at most 2**40 steps and 2**58 particle-steps, about a year at a generous "
            "1e10 particle-steps per second)",
        )


def check_limits(
    model: Any, out: Problems, n_particles: int, dt_given: bool, sized: bool = True
) -> None:
    """Adds a problem for each number of ``model`` (a ``SceneModel``, or a
    stand-in whose failed parts are None) that the build would refuse or
    that gives a run that could not finish. ``dt_given``: whether the
    document sets ``dt`` (the step count is reported there, else at
    ``duration``); ``sized``: false where the scene was refused for its
    memory already (its particle-steps are not reported again)."""
    limits = _Limits(model, out)
    for i, s in _live(model.particles):
        limits.particle_set(i, s)
    if model.simulation.system == "particles":
        limits.kinds()
        limits.springs()
    else:
        limits.flow()
    limits.steps(n_particles if sized else 0, dt_given)
