"""Taichi on ``ti.cpu``: @ti.kernel loops over numpy arrays (``ti.types.ndarray``).

Written as Taichi's documentation shows: the outermost loop of a kernel runs
in parallel, ``+=`` on shared data is atomic, and small systems serialize
their loops (``ti.loop_config(serialize=True)``) to avoid the parallel
launch cost. Kernels are made per float type, since Taichi types scalar
arguments statically.
"""

from typing import Any

import numpy as np

from motes.bench.scenes import Case

name = "taichi"
_ti = None
_kernels: dict[Any, Any] = {}


def _taichi(dtype: str = "float32"):
    """Taichi, initialised for ``dtype``: its default float type is what
    untyped temporaries (vector norms, literals) compute in, so a float64
    case needs ``default_fp=ti.f64``. The bench runs each case in a process
    of its own, so the first call decides. Fast math is off: with Taichi's
    default approximations the 20,000-step chain ends 0.2 m away from motes,
    numpy and Warp, which agree to 1e-6 m; without them it agrees exactly."""
    global _ti
    if _ti is None:
        import taichi as ti

        fp = ti.f64 if dtype == "float64" else ti.f32
        ti.init(arch=ti.cpu, log_level=ti.ERROR, default_fp=fp, fast_math=False)
        _ti = ti
    return _ti


def available() -> tuple[bool, str]:
    try:
        import taichi  # noqa: F401
    except ImportError:
        return False, "not installed (pip install .[bench])"
    return True, ""


def version() -> str:
    import taichi

    return ".".join(map(str, taichi.__version__))


def supports(case: Case) -> bool:
    return case.scene in ("rain", "cloth", "chain_rk4", "nbody")


def kernels(real):
    """The kernels for scalar type ``real`` (ti.f32 or ti.f64)."""
    if real in _kernels:
        return _kernels[real]
    ti = _taichi()

    @ti.kernel
    def rain_step(
        x: ti.types.ndarray(),
        v: ti.types.ndarray(),
        gy: real,
        k: real,
        w: real,
        m: real,
        dt: real,
        kr: real,
    ):
        for i in range(x.shape[0]):
            ay = (m * gy - k * v[i, 1]) * w  # the pressing force of this step
            for c in ti.static(range(3)):
                g = gy if c == 1 else real(0.0)
                a = (m * g - k * v[i, c]) * w
                v[i, c] += dt * a
                x[i, c] += dt * v[i, c]
            d = x[i, 1]
            vn = v[i, 1]
            if d < real(1e-9) and vn < 0:
                press = ti.max(-ay, real(0.0))
                depth = ti.max(-d, real(0.0))
                approach = ti.sqrt(ti.max(vn * vn - real(2.0) * press * depth, real(0.0)))
                vn_new = kr * approach
                if approach <= real(3.0) * dt * press:
                    vn_new = real(0.0)
                v[i, 1] = vn_new
            if d < 0:
                x[i, 1] = real(0.0)

    @ti.kernel
    def springs(
        x: ti.types.ndarray(),
        v: ti.types.ndarray(),
        pairs: ti.types.ndarray(),
        rest: ti.types.ndarray(),
        ks: real,
        kd: real,
        f: ti.types.ndarray(),
    ):
        for s in range(pairs.shape[0]):
            a, b = pairs[s, 0], pairs[s, 1]
            dx = ti.Vector([x[a, c] - x[b, c] for c in ti.static(range(3))])
            dv = ti.Vector([v[a, c] - v[b, c] for c in ti.static(range(3))])
            length = dx.norm()
            inv = real(0.0)
            if length > 0:
                inv = real(1.0) / length
            scale = (ks * (length - rest[s]) + kd * dv.dot(dx) * inv) * inv
            for c in ti.static(range(3)):
                f[a, c] += -scale * dx[c]
                f[b, c] -= -scale * dx[c]

    @ti.kernel
    def integrate(
        x: ti.types.ndarray(),
        v: ti.types.ndarray(),
        f: ti.types.ndarray(),
        w: ti.types.ndarray(),
        gy: real,
        m: real,
        k: real,
        dt: real,
    ):
        for i in range(x.shape[0]):
            for c in ti.static(range(3)):
                g = gy if c == 1 else real(0.0)
                v[i, c] += dt * ((f[i, c] + m * g - k * v[i, c]) * w[i])
                x[i, c] += dt * v[i, c]
                f[i, c] = 0

    @ti.kernel
    def rk4_step(
        x: ti.types.ndarray(),
        v: ti.types.ndarray(),
        x0: ti.types.ndarray(),
        v0: ti.types.ndarray(),
        sx: ti.types.ndarray(),
        sv: ti.types.ndarray(),
        ax: ti.types.ndarray(),
        av: ti.types.ndarray(),
        f: ti.types.ndarray(),
        pairs: ti.types.ndarray(),
        w: ti.types.ndarray(),
        rest: real,
        ks: real,
        kd: real,
        gy: real,
        m: real,
        dt: real,
    ):
        # a 64-particle chain: serial loops beat the parallel launch
        n = x.shape[0]
        ti.loop_config(serialize=True)
        for i in range(n):
            for c in ti.static(range(3)):
                x0[i, c] = x[i, c]
                v0[i, c] = v[i, c]
                sx[i, c] = x[i, c]
                sv[i, c] = v[i, c]
                ax[i, c] = 0
                av[i, c] = 0
        for stage in ti.static(range(4)):
            ti.loop_config(serialize=True)
            for i in range(n):
                for c in ti.static(range(3)):
                    f[i, c] = 0
            ti.loop_config(serialize=True)
            for s in range(pairs.shape[0]):
                a, b = pairs[s, 0], pairs[s, 1]
                dx = ti.Vector([sx[a, c] - sx[b, c] for c in ti.static(range(3))])
                dv = ti.Vector([sv[a, c] - sv[b, c] for c in ti.static(range(3))])
                length = dx.norm()
                inv = real(0.0)
                if length > 0:
                    inv = real(1.0) / length
                scale = (ks * (length - rest) + kd * dv.dot(dx) * inv) * inv
                for c in ti.static(range(3)):
                    f[a, c] += -scale * dx[c]
                    f[b, c] -= -scale * dx[c]
            weight = real(1.0) if ti.static(stage == 0 or stage == 3) else real(2.0)
            h = dt if ti.static(stage == 2) else dt * real(0.5)
            ti.loop_config(serialize=True)
            for i in range(n):
                for c in ti.static(range(3)):
                    g = gy if c == 1 else real(0.0)
                    kx = sv[i, c]
                    kv = (f[i, c] + m * g) * w[i]
                    ax[i, c] += weight * kx
                    av[i, c] += weight * kv
                    if ti.static(stage < 3):
                        sx[i, c] = x0[i, c] + h * kx
                        sv[i, c] = v0[i, c] + h * kv
        ti.loop_config(serialize=True)
        for i in range(n):
            for c in ti.static(range(3)):
                x[i, c] = x0[i, c] + dt / real(6.0) * ax[i, c]
                v[i, c] = v0[i, c] + dt / real(6.0) * av[i, c]

    @ti.kernel
    def nbody_accel(x: ti.types.ndarray(), m: real, G: real, eps2: real, a: ti.types.ndarray()):
        for i in range(x.shape[0]):
            xi = ti.Vector([x[i, c] for c in ti.static(range(3))])
            acc = ti.Vector([real(0.0), real(0.0), real(0.0)])
            for j in range(x.shape[0]):
                d = ti.Vector([x[j, c] for c in ti.static(range(3))]) - xi
                r2 = d.dot(d) + eps2
                acc += (G * m / (r2 * ti.sqrt(r2))) * d
            for c in ti.static(range(3)):
                a[i, c] = acc[c]

    @ti.kernel
    def kick_drift(
        x: ti.types.ndarray(), v: ti.types.ndarray(), a: ti.types.ndarray(), half: real, dt: real
    ):
        for i in range(x.shape[0]):
            for c in ti.static(range(3)):
                v[i, c] += half * a[i, c]
                x[i, c] += dt * v[i, c]

    @ti.kernel
    def kick(v: ti.types.ndarray(), a: ti.types.ndarray(), half: real):
        for i in range(v.shape[0]):
            for c in ti.static(range(3)):
                v[i, c] += half * a[i, c]

    _kernels[real] = dict(
        nbody_accel=nbody_accel,
        kick_drift=kick_drift,
        kick=kick,
        rain_step=rain_step,
        springs=springs,
        integrate=integrate,
        rk4_step=rk4_step,
    )
    return _kernels[real]


class Runner:
    def __init__(self, case: Case) -> None:
        ti = _taichi(case.dtype)
        self.case = case
        self.real = ti.f64 if case.dtype == "float64" else ti.f32
        self.np = np.float64 if case.dtype == "float64" else np.float32
        self.k = kernels(self.real)
        self.reset()
        self.run(steps=1)  # compiles (warm-up)
        self.reset()

    def reset(self) -> None:
        c, a, p = self.case, self.case.arrays, self.case.params
        self.x = np.array(a["x"], dtype=self.np, order="C")  # a copy: kernels write into it
        self.v = np.array(a["v"], dtype=self.np, order="C")
        if c.scene in ("cloth", "chain_rk4"):
            w = np.full(c.n, 1.0 / p["mass"], dtype=self.np)
            w[a["pinned"]] = 0
            self.w = w
            self.f = np.zeros_like(self.x)
            self.pairs = np.ascontiguousarray(a["pairs"], dtype=np.int32)
            if "rest" in a:
                self.rest = np.ascontiguousarray(a["rest"], dtype=self.np)
            self.scratch = [np.zeros_like(self.x) for _ in range(6)]

    def run(self, steps: int | None = None) -> None:
        c, p, k = self.case, self.case.params, self.k
        steps = c.steps if steps is None else steps
        gy = p["g"][1]
        if c.scene == "rain":
            for _ in range(steps):
                k["rain_step"](
                    self.x, self.v, gy, p["k"], 1.0 / p["mass"], p["mass"], c.dt, p["restitution"]
                )
        elif c.scene == "cloth":
            for _ in range(steps):
                k["springs"](self.x, self.v, self.pairs, self.rest, p["ks"], p["kd"], self.f)
                k["integrate"](self.x, self.v, self.f, self.w, gy, p["mass"], p["k"], c.dt)
        elif c.scene == "nbody":
            a = np.zeros_like(self.x)
            m, G, eps2, half = p["mass"], p["G"], p["softening"] ** 2, 0.5 * c.dt
            k["nbody_accel"](self.x, m, G, eps2, a)
            for _ in range(steps):
                k["kick_drift"](self.x, self.v, a, half, c.dt)
                k["nbody_accel"](self.x, m, G, eps2, a)
                k["kick"](self.v, a, half)
        elif c.scene == "chain_rk4":
            for _ in range(steps):
                k["rk4_step"](
                    self.x,
                    self.v,
                    *self.scratch,
                    self.f,
                    self.pairs,
                    self.w,
                    p["rest"],
                    p["ks"],
                    p["kd"],
                    gy,
                    p["mass"],
                    c.dt,
                )
        _taichi().sync()

    def positions(self) -> np.ndarray:
        return self.x.astype(np.float64)
