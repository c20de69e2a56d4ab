"""Vectorised numpy: whole-array expressions, the way numpy is meant to be used."""

from __future__ import annotations

import numpy as np

from motes.bench.scenes import Case, ground_response

name = "numpy"


def available() -> tuple[bool, str]:
    return True, ""


def version() -> str:
    return np.__version__


def supports(case: Case) -> bool:
    return case.scene in ("rain", "cloth", "chain_rk4", "nbody")


def nbody_accelerations(
    x: np.ndarray, m: np.ndarray, G: float, eps: float, block: int = 256
) -> np.ndarray:
    """All-pairs gravity, in blocks of targets to bound the memory."""
    a = np.empty_like(x)
    for s in range(0, len(x), block):
        d = x[None, :, :] - x[s : s + block, None, :]
        r2 = np.einsum("ijk,ijk->ij", d, d) + eps * eps
        inv = r2**-1.5
        a[s : s + block] = G * np.einsum("ij,ijk->ik", m[None, :] * inv, d)
    return a


def spring_forces(
    x: np.ndarray,
    v: np.ndarray,
    pairs: np.ndarray,
    rest: np.ndarray,
    ks: float,
    kd: float,
    n: int,
) -> np.ndarray:
    """Witkin's damped springs, summed per particle with bincount."""
    a, b = pairs[:, 0], pairs[:, 1]
    dx = x[a] - x[b]
    dv = v[a] - v[b]
    length = np.sqrt(np.einsum("ij,ij->i", dx, dx))
    inv = np.where(length > 0, 1.0 / np.where(length > 0, length, 1.0), 0.0)
    scale = (ks * (length - rest) + kd * np.einsum("ij,ij->i", dv, dx) * inv) * inv
    fa = -scale[:, None] * dx
    f = np.empty_like(x)
    for c in range(3):
        f[:, c] = np.bincount(a, fa[:, c], minlength=n) - np.bincount(b, fa[:, c], minlength=n)
    out: np.ndarray = f.astype(x.dtype, copy=False)
    return out


class Runner:
    """The case in numpy, whole-array expressions per step."""

    def __init__(self, case: Case) -> None:
        self.case = case
        self.dtype = np.dtype(case.dtype)
        self.reset()
        self.run(steps=1)
        self.reset()

    def reset(self) -> None:
        a = self.case.arrays
        self.x = a["x"].astype(self.dtype)
        self.v = a["v"].astype(self.dtype)

    def run(self, steps: int | None = None) -> None:
        c, p, a = self.case, self.case.params, self.case.arrays
        steps = c.steps if steps is None else steps
        t = self.dtype.type
        dt, g = t(c.dt), np.asarray(p["g"], dtype=self.dtype)
        x, v = self.x, self.v
        if c.scene == "rain":
            k, m, kr = t(p["k"]), t(p["mass"]), t(p["restitution"])
            w = t(1) / m
            for _ in range(steps):
                f = m * g - k * v
                v += dt * (f * w)
                x += dt * v
                ground_response(x, v, f * w, dt, kr)
        elif c.scene == "cloth":
            n = c.n
            pairs, rest = a["pairs"], a["rest"].astype(self.dtype)
            m = t(p["mass"])
            w = np.full((n, 1), t(1) / m, dtype=self.dtype)
            w[a["pinned"]] = 0
            ks, kd, k = t(p["ks"]), t(p["kd"]), t(p["k"])
            for _ in range(steps):
                f = spring_forces(x, v, pairs, rest, ks, kd, n) + m * g - k * v
                v += dt * (f * w)
                x += dt * v
        elif c.scene == "nbody":
            m = np.full(c.n, p["mass"], dtype=self.dtype)
            G, eps = t(p["G"]), t(p["softening"])
            half = t(0.5) * dt
            acc = nbody_accelerations(x, m, G, eps)
            for _ in range(steps):
                v += half * acc
                x += dt * v
                acc = nbody_accelerations(x, m, G, eps)
                v += half * acc
        elif c.scene == "chain_rk4":
            n = c.n
            pairs = a["pairs"]
            rest = np.full(len(pairs), p["rest"])
            m = p["mass"]
            w = np.full((n, 1), 1.0 / m)
            w[a["pinned"]] = 0
            ks, kd = p["ks"], p["kd"]

            def deriv(x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                f = spring_forces(x, v, pairs, rest, ks, kd, n) + m * g
                return v, f * w

            for _ in range(steps):
                k1x, k1v = deriv(x, v)
                k2x, k2v = deriv(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v)
                k3x, k3v = deriv(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v)
                k4x, k4v = deriv(x + dt * k3x, v + dt * k3v)
                x = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
                v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            self.x, self.v = x, v

    def positions(self) -> np.ndarray:
        x: np.ndarray = self.x.astype(np.float64)
        return x
