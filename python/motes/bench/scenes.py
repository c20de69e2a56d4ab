"""The standard benchmark scenes: initial states and parameters.

Every scene is built from ``numpy.random.default_rng(seed)`` so that motes
and every peer start from bitwise the same arrays. The physics each peer
must implement is written next to each scene (SI units).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

SEED = 20261213


@dataclass
class Case:
    """One scene at one size and precision."""

    scene: str
    dtype: str  # "float32" or "float64"
    n: int  # particles
    steps: int
    dt: float
    params: dict[str, Any] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)  # initial state, float64
    unit: str = "particle-steps/s"  # what the throughput counts
    work: float = 0.0  # units per run
    tolerance: float = 0.0  # final-state agreement, metres
    threads: int | None = None  # worker threads (motes, Taichi); None: the default

    @property
    def label(self) -> str:
        return f"{self.scene} {'f32' if self.dtype == 'float32' else 'f64'}"


def rain(dtype: str, n: int = 1_000_000, steps: int = 200) -> Case:
    """Free particles under gravity and drag, bouncing on the ground.

    Positions uniform in the unit cube, velocities N(0, 0.1), mass 1;
    ``f = m g − k v`` with g = (0, −9.81, 0), k = 0.1; symplectic Euler
    (``v += dt f/m``, then ``x += dt v``), dt = 1e-3; then motes' plane
    response on the ground y = 0 with restitution 0.5 (see
    ``motes.Plane``): about a fifth of the particles hit it.
    """
    rng = np.random.default_rng(SEED)
    x = rng.uniform(0.0, 1.0, (n, 3))
    v = rng.normal(0.0, 0.1, (n, 3))
    return Case(
        "rain",
        dtype,
        n,
        steps,
        1e-3,
        params=dict(g=(0.0, -9.81, 0.0), k=0.1, restitution=0.5, mass=1.0),
        arrays=dict(x=x, v=v),
        work=float(n) * steps,
        tolerance=1e-4 if dtype == "float32" else 1e-9,
    )


def cloth_topology(side: int) -> np.ndarray:
    """Structural, shear and bend springs of a side × side grid, (m, 2)."""
    idx = np.arange(side * side).reshape(side, side)
    pairs = [
        np.c_[idx[:-1, :].ravel(), idx[1:, :].ravel()],  # structural
        np.c_[idx[:, :-1].ravel(), idx[:, 1:].ravel()],
        np.c_[idx[:-1, :-1].ravel(), idx[1:, 1:].ravel()],  # shear
        np.c_[idx[1:, :-1].ravel(), idx[:-1, 1:].ravel()],
        np.c_[idx[:-2, :].ravel(), idx[2:, :].ravel()],  # bend
        np.c_[idx[:, :-2].ravel(), idx[:, 2:].ravel()],
    ]
    return np.concatenate(pairs).astype(np.int64)


def cloth(dtype: str, side: int = 256, steps: int = 200) -> Case:
    """A square cloth of damped springs, pinned at two corners, falling.

    side × side particles in the x-z plane, spacing 0.01 m, mass 1e-3 kg;
    structural + shear + bend springs (ks = 200 N/m, kd = 0.01 N·s/m, rest
    lengths the initial distances; Witkin's formula); the two corners of the
    x = 0 edge pinned; gravity and drag 0.01 kg/s; symplectic Euler,
    dt = 2.5e-4 s.
    """
    h = 0.01
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    x = np.stack([i.ravel() * h, np.zeros(side * side), j.ravel() * h], axis=1)
    pairs = cloth_topology(side)
    rest = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    return Case(
        "cloth",
        dtype,
        side * side,
        steps,
        2.5e-4,
        params=dict(g=(0.0, -9.81, 0.0), k=0.01, ks=200.0, kd=0.01, mass=1e-3),
        arrays=dict(
            x=x,
            v=np.zeros_like(x),
            pairs=pairs,
            rest=rest,
            pinned=np.array([0, side - 1], dtype=np.int64),
        ),
        unit="steps/s",
        work=float(steps),
        tolerance=1e-4 if dtype == "float32" else 1e-9,
    )


def chain(n: int = 64, steps: int = 20_000) -> Case:
    """A hanging chain integrated with RK4.

    64 particles of 0.01 kg along x, rest length 0.05 m, springs ks =
    2000 N/m, kd = 0.05 N·s/m between neighbours, the first pinned, gravity;
    classical RK4, dt = 1e-3 s.
    """
    x = np.zeros((n, 3))
    x[:, 0] = np.arange(n) * 0.05
    pairs = np.c_[np.arange(n - 1), np.arange(1, n)].astype(np.int64)
    return Case(
        "chain_rk4",
        "float64",
        n,
        steps,
        1e-3,
        params=dict(g=(0.0, -9.81, 0.0), ks=2000.0, kd=0.05, mass=0.01, rest=0.05),
        arrays=dict(x=x, v=np.zeros_like(x), pairs=pairs, pinned=np.array([0], dtype=np.int64)),
        unit="steps/s",
        work=float(steps),
        tolerance=1e-6,
    )


def ground_response(
    x: np.ndarray, v: np.ndarray, f_over_m: np.ndarray, dt: float, restitution: float
) -> None:
    """motes' ground-plane response (normal +y, point 0, friction 0), numpy.

    The reference every peer implements: a particle within ε of the plane
    and heading in bounces with ``k_r`` times its crossing speed, or rests
    when that speed is below three steps of the pressing acceleration; a
    particle behind the plane is projected onto it.
    """
    eps = 1e-9
    d = x[:, 1]
    vn = v[:, 1]
    hit = (d < eps) & (vn < 0)
    press = np.maximum(-f_over_m[:, 1], 0.0)
    depth = np.maximum(-d, 0.0)
    approach = np.sqrt(np.maximum(vn * vn - 2.0 * press * depth, 0.0))
    rest = approach <= 3.0 * dt * press
    vn_new = np.where(rest, 0.0, restitution * approach)
    v[:, 1] = np.where(hit, vn_new, vn)
    x[:, 1] = np.where(d < 0, 0.0, d)


def unit_ball(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniform in the unit ball (rejection from the cube)."""
    out = np.empty((0, 3))
    while len(out) < n:
        x = rng.uniform(-1.0, 1.0, (2 * n, 3))
        out = np.concatenate([out, x[np.einsum("ij,ij->i", x, x) <= 1.0]])
    return out[:n]


def nbody(dtype: str, n: int = 8192, steps: int = 5) -> Case:
    """Self-gravitating particles, all pairs.

    ``n`` particles uniform in the unit ball, at rest, masses 1/n; G = 1,
    softening 1e-2 m; leapfrog (kick-drift-kick, velocity Verlet),
    dt = 1e-3 s. Throughput counts pair interactions: n² per evaluation of
    the forces, as many evaluations as each implementation makes.
    """
    rng = np.random.default_rng(SEED)
    x = unit_ball(n, rng)
    return Case(
        "nbody",
        dtype,
        n,
        steps,
        1e-3,
        params=dict(G=1.0, softening=1e-2, mass=1.0 / n, g=(0.0, 0.0, 0.0)),
        arrays=dict(x=x, v=np.zeros_like(x)),
        unit="interactions/s",
        work=float(n) * n * (steps + 1),  # leapfrog: one evaluation per step, plus the first
        tolerance=1e-5 if dtype == "float32" else 1e-10,
    )
