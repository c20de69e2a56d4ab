"""motes itself, through its public Python API."""

from __future__ import annotations

import numpy as np

import motes
from motes.bench.scenes import Case

name = "motes"


def available() -> tuple[bool, str]:
    return True, ""


def version() -> str:
    return motes.__version__


def supports(case: Case) -> bool:
    return case.scene in ("rain", "cloth", "chain_rk4", "nbody")


class Runner:
    """The case in motes: built by :meth:`reset`, advanced by :meth:`run`."""

    def __init__(self, case: Case) -> None:
        self.case = case
        self.reset()
        # warm-up: one step (sizes scratch buffers, wakes the thread pool)
        self.run(steps=1)
        self.reset()

    def reset(self) -> None:
        c, p, a = self.case, self.case.params, self.case.arrays
        ps = motes.ParticleSystem(dim=3, dtype=c.dtype)
        ps.add_particles(a["x"], a["v"], masses=p["mass"])
        if c.scene == "rain":
            ps.add_force(motes.Gravity(g=p["g"]))
            ps.add_force(motes.Drag(k=p["k"]))
            ps.add_collider(
                motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=p["restitution"])
            )
        elif c.scene == "cloth":
            ps.pin(a["pinned"])
            ps.add_force(
                motes.Springs(
                    a["pairs"], stiffness=p["ks"], damping=p["kd"], rest_lengths=a["rest"]
                )
            )
            ps.add_force(motes.Gravity(g=p["g"]))
            ps.add_force(motes.Drag(k=p["k"]))
        elif c.scene == "nbody":
            # velocity Verlet carries the acceleration over (gravity ignores
            # velocity): one evaluation a step, plus the first, as leapfrog
            ps.add_force(motes.NBodyGravity(G=p["G"], softening=p["softening"]))
        elif c.scene == "chain_rk4":
            ps.pin(a["pinned"])
            ps.add_force(
                motes.Springs(
                    a["pairs"], stiffness=p["ks"], damping=p["kd"], rest_lengths=p["rest"]
                )
            )
            ps.add_force(motes.Gravity(g=p["g"]))
        self.ps = ps

    def run(self, steps: int | None = None) -> None:
        c = self.case
        integrator = {"chain_rk4": "rk4", "nbody": "verlet"}.get(c.scene, "symplectic_euler")
        self.ps.step(c.dt, integrator=integrator, steps=c.steps if steps is None else steps)

    def positions(self) -> np.ndarray:
        x: np.ndarray = self.ps.positions.astype(np.float64)
        return x
