"""The ``shapes`` scene of ``motes bench``: rain among 16 spheres and boxes.

- **Particles**: ``n`` uniform in the box [−2, 2] × [0.5, 3] × [−2, 2] m,
  falling at 3 m/s with N(0, 0.5) m/s on every component, mass 1 kg;
  gravity (0, −9.81, 0) m/s²; symplectic Euler, dt = 1 ms.
- **Shapes**: 8 spheres (radius 0.2–0.4 m) and 8 boxes (half sides
  0.15–0.35 m, turned at random) on a jittered 4 × 4 grid over the x-z
  square, centres at heights 0.3–1.5 m; restitution 0.5, friction 0.1;
  and the ground plane y = 0 (restitution 0.5).
- **Detection**: ``motes`` sweeps each step's motion against every shape
  (continuous, the shapes' default); ``motes discrete`` tests only where
  each step ends, the lecture's test. Their ratio is what continuous
  detection costs.

The check: the number of particles that end the run inside a shape, from
a numpy distance to each shape written from its definition (not the
engine's): none for continuous detection; discrete detection may leave
some inside (a particle that crossed a face within one step) and is
reported, not failed. The peers (Warp, Taichi:
:mod:`motes.bench.shapes_peers`) detect discretely and must end where
``motes discrete`` does (:func:`agreement`); their counts inside are
reported too.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motes.bench.scenes import SEED, Case


def shapes(dtype: str, n: int = 1_000_000, steps: int = 20) -> Case:
    """The scene at ``n`` particles for ``steps`` steps."""
    rng = np.random.default_rng(SEED + 16)
    x = np.c_[rng.uniform(-2, 2, n), rng.uniform(0.5, 3.0, n), rng.uniform(-2, 2, n)]
    v = rng.normal(0.0, 0.5, (n, 3)) + [0.0, -3.0, 0.0]
    colliders: list[dict[str, Any]] = []
    cells = [(i, j) for i in range(4) for j in range(4)]
    for k, (i, j) in enumerate(cells):
        c = [-1.5 + i + rng.uniform(-0.2, 0.2), rng.uniform(0.3, 1.5), -1.5 + j]
        c[2] += rng.uniform(-0.2, 0.2)
        if k % 2 == 0:
            colliders.append(dict(type="sphere", center=c, radius=rng.uniform(0.2, 0.4)))
        else:
            q = rng.normal(size=4)
            colliders.append(
                dict(
                    type="box",
                    center=c,
                    half_extents=rng.uniform(0.15, 0.35, 3).tolist(),
                    rotation=(q / np.linalg.norm(q)).tolist(),
                )
            )
    return Case(
        "shapes",
        dtype,
        n,
        steps,
        1e-3,
        params=dict(
            g=(0.0, -9.81, 0.0), mass=1.0, restitution=0.5, friction=0.1, colliders=colliders
        ),
        arrays=dict(x=x, v=v),
        work=float(n) * steps,
        # the peers against motes' discrete run: rounding apart, f32 and f64
        tolerance=1e-4 if dtype == "float32" else 1e-9,
    )


def _rotation(q: list[float]) -> np.ndarray:
    w, a, b, c = np.asarray(q) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (b * b + c * c), 2 * (a * b - w * c), 2 * (a * c + w * b)],
            [2 * (a * b + w * c), 1 - 2 * (a * a + c * c), 2 * (b * c - w * a)],
            [2 * (a * c - w * b), 2 * (b * c + w * a), 1 - 2 * (a * a + b * b)],
        ]
    )


def inside(case: Case, x: np.ndarray) -> int:
    """How many of the particles ``x`` lie inside a shape (deeper than 1 µm)."""
    depth = 1e-6
    count = np.zeros(len(x), dtype=bool)
    for c in case.params["colliders"]:
        if c["type"] == "sphere":
            d = np.linalg.norm(x - c["center"], axis=1) - c["radius"]
        else:
            local = np.abs((x - c["center"]) @ _rotation(c["rotation"]))
            q = local - c["half_extents"]
            outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
            d = outside + np.minimum(q.max(axis=1), 0.0)
        count |= d < -depth
    count |= x[:, 1] < -depth
    return int(count.sum())


#: The share of particles a peer's final positions may leave farther than
#: the case's tolerance from motes' discrete run: those for which a test on
#: a threshold (within ε, resting or bouncing, the nearest face of a box)
#: went the other way in another order of rounding, and which then end a
#: step or more of motion apart.
FLIPPED = 1e-3


def agreement(case: Case, x: np.ndarray, ref: np.ndarray) -> tuple[bool, int, float]:
    """Whether the final positions ``x`` (a peer's, discrete detection) are
    motes' discrete run's ``ref``: all but a share :data:`FLIPPED` of the
    particles within ``case.tolerance`` (m), and all finite; with how many
    are farther apart than that and the largest distance (m)."""
    err = np.linalg.norm(np.asarray(x, np.float64) - ref, axis=1)
    apart = int(np.count_nonzero(~(err <= case.tolerance)))
    ok = apart <= FLIPPED * len(ref) and bool(np.all(np.isfinite(x)))
    return ok, apart, float(np.nanmax(err)) if len(err) else 0.0


def check(case: Case, final: dict[str, np.ndarray]) -> str:
    """Continuous detection leaves no particle inside a shape; each peer
    (discrete detection) ends where motes' discrete run does. Says how many
    particles each implementation leaves inside a shape."""
    counts, bad, worst, largest = [], [], 0, 0.0
    ref = final.get("motes discrete")
    for name, x in sorted(final.items()):
        k = inside(case, x)
        if name == "motes" and k:
            return f"motes: {k} particles end inside a shape"
        if name != "motes":
            counts.append(f"{name} {k}")
        if name.split(" ")[0] == "motes":
            continue
        if ref is None or len(ref) != len(x):
            bad.append(f"{name} differs: no motes discrete run to compare with")
            continue
        ok, apart, gap = agreement(case, x, ref)
        worst, largest = max(worst, apart), max(largest, gap)
        if not ok:
            bad.append(
                f"{name} differs from motes discrete: {apart} of {len(ref)} particles"
                f" farther than {case.tolerance:g} m (largest {gap:.2e} m)"
            )
    if bad:
        return "; ".join(bad)
    out = "none inside" + (f" (inside a shape: {', '.join(counts)})" if counts else "")
    if any(name.split(" ")[0] != "motes" for name in final) and ref is not None:
        out += (
            f"; every peer ends where motes discrete does: at most {worst} of {len(ref)}"
            f" particles farther than {case.tolerance:g} m (largest {largest:.2e} m)"
        )
    return out


class MotesShapes:
    """The scene in motes with the shapes' continuous detection."""

    variant = ""
    detection = "continuous"

    def __init__(self, case: Case) -> None:
        import motes

        p = case.params
        ps = motes.ParticleSystem(dim=3, dtype=case.dtype)
        ps.add_particles(case.arrays["x"], case.arrays["v"], masses=p["mass"])
        ps.add_force(motes.Gravity(g=p["g"]))
        response = dict(restitution=p["restitution"], friction=p["friction"])
        for c in p["colliders"]:
            if c["type"] == "sphere":
                shape: Any = motes.Sphere(
                    center=c["center"], radius=c["radius"], detection=self.detection, **response
                )
            else:
                shape = motes.Box(
                    center=c["center"],
                    half_extents=c["half_extents"],
                    rotation=c["rotation"],
                    detection=self.detection,
                    **response,
                )
            ps.add_collider(shape)
        ps.add_collider(
            motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=p["restitution"])
        )
        self.case, self.ps = case, ps
        self.start = ps.state()
        self.ps.step(case.dt)  # warm-up: threads, buffers
        self.reset()

    def reset(self) -> None:
        self.ps.set_state(self.start)

    def run(self) -> None:
        self.ps.step(self.case.dt, steps=self.case.steps)

    def positions(self) -> np.ndarray:
        x: np.ndarray = self.ps.positions.astype(np.float64)
        return x


class MotesShapesDiscrete(MotesShapes):
    """The same with the lecture's discrete test: what continuous costs."""

    variant = "discrete"
    detection = "discrete"


MOTES_VARIANTS: tuple[type, ...] = (MotesShapes, MotesShapesDiscrete)
