"""NVIDIA Warp on its CPU device: @wp.kernel functions launched over arrays.

Written as Warp's documentation shows: generic kernels (``typing.Any``)
instantiated for float32 and float64 vectors, ``wp.atomic_add`` to sum
spring forces, and, for the many tiny launches of RK4, launches recorded
once with ``record_cmd=True`` and replayed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motes.bench.scenes import Case

name = "warp"
_wp = None


def quiet(wp: Any) -> None:
    """Turns Warp's start-up messages off: ``config.log_level`` from Warp
    1.20 on, ``config.quiet`` before it."""
    if hasattr(wp.config, "log_level"):
        wp.config.log_level = 30  # logging.WARNING
    else:
        wp.config.quiet = True


def _warp():
    global _wp
    if _wp is None:
        import warp as wp

        quiet(wp)
        wp.init()
        _wp = wp
        _define(wp)
    return _wp


def available() -> tuple[bool, str]:
    try:
        import warp  # noqa: F401
    except ImportError:
        return False, "not installed (pip install .[bench])"
    return True, ""


def version() -> str:
    import warp

    return str(warp.__version__)


def supports(case: Case) -> bool:
    return case.scene in ("rain", "cloth", "chain_rk4", "nbody")


K: dict[str, Any] = {}


def _define(wp):
    @wp.kernel
    def rain_step(
        x: wp.array(dtype=Any),
        v: wp.array(dtype=Any),
        g: Any,
        ey: Any,
        k: Any,
        m: Any,
        w: Any,
        dt: Any,
        kr: Any,
        eps: Any,
        zero: Any,
        three: Any,
        two: Any,
    ):
        i = wp.tid()
        xi = x[i]
        vi = v[i]
        f = m * g - k * vi
        a = f * w
        vi = vi + dt * a
        xi = xi + dt * vi
        d = xi[1]
        vn = vi[1]
        if d < eps and vn < zero:
            press = wp.max(-a[1], zero)
            depth = wp.max(-d, zero)
            approach = wp.sqrt(wp.max(vn * vn - two * press * depth, zero))
            vn_new = kr * approach
            if approach <= three * dt * press:
                vn_new = zero
            vi = vi + (vn_new - vn) * ey
        if d < zero:
            xi = xi - d * ey
        x[i] = xi
        v[i] = vi

    @wp.kernel
    def springs(
        x: wp.array(dtype=Any),
        v: wp.array(dtype=Any),
        pairs: wp.array(dtype=wp.vec2i),
        rest: wp.array(dtype=Any),
        ks: Any,
        kd: Any,
        zero: Any,
        one: Any,
        f: wp.array(dtype=Any),
    ):
        s = wp.tid()
        a = pairs[s][0]
        b = pairs[s][1]
        dx = x[a] - x[b]
        dv = v[a] - v[b]
        length = wp.length(dx)
        inv = zero
        if length > zero:
            inv = one / length
        scale = (ks * (length - rest[s]) + kd * wp.dot(dv, dx) * inv) * inv
        fa = -scale * dx
        wp.atomic_add(f, a, fa)
        wp.atomic_sub(f, b, fa)

    @wp.kernel
    def integrate(
        x: wp.array(dtype=Any),
        v: wp.array(dtype=Any),
        f: wp.array(dtype=Any),
        w: wp.array(dtype=Any),
        g: Any,
        m: Any,
        k: Any,
        dt: Any,
    ):
        i = wp.tid()
        vi = v[i] + dt * ((f[i] + m * g - k * v[i]) * w[i])
        v[i] = vi
        x[i] = x[i] + dt * vi

    @wp.kernel
    def accel(
        f: wp.array(dtype=Any),
        w: wp.array(dtype=Any),
        g: Any,
        m: Any,
        a: wp.array(dtype=Any),
    ):
        i = wp.tid()
        a[i] = (f[i] + m * g) * w[i]

    @wp.kernel
    def axpy(
        out: wp.array(dtype=Any),
        y: wp.array(dtype=Any),
        h: Any,
        k: wp.array(dtype=Any),
    ):
        i = wp.tid()
        out[i] = y[i] + h * k[i]

    @wp.kernel
    def rk4_combine(
        y: wp.array(dtype=Any),
        k1: wp.array(dtype=Any),
        k2: wp.array(dtype=Any),
        k3: wp.array(dtype=Any),
        k4: wp.array(dtype=Any),
        h6: Any,
        two: Any,
    ):
        i = wp.tid()
        y[i] = y[i] + h6 * (k1[i] + two * k2[i] + two * k3[i] + k4[i])

    @wp.kernel
    def nbody_accel(x: wp.array(dtype=Any), m: Any, G: Any, eps2: Any, a: wp.array(dtype=Any)):
        i = wp.tid()
        xi = x[i]
        acc = xi - xi
        for j in range(x.shape[0]):
            d = x[j] - xi
            r2 = wp.dot(d, d) + eps2
            acc = acc + (G * m / (r2 * wp.sqrt(r2))) * d
        a[i] = acc

    @wp.kernel
    def kick_drift(
        x: wp.array(dtype=Any), v: wp.array(dtype=Any), a: wp.array(dtype=Any), half: Any, dt: Any
    ):
        i = wp.tid()
        vi = v[i] + half * a[i]
        v[i] = vi
        x[i] = x[i] + dt * vi

    @wp.kernel
    def kick(v: wp.array(dtype=Any), a: wp.array(dtype=Any), half: Any):
        i = wp.tid()
        v[i] = v[i] + half * a[i]

    K.update(
        nbody_accel=nbody_accel,
        kick_drift=kick_drift,
        kick=kick,
        rain_step=rain_step,
        springs=springs,
        integrate=integrate,
        accel=accel,
        axpy=axpy,
        rk4_combine=rk4_combine,
    )


class Runner:
    _cmds: list[Any]  # the recorded launches of one RK4 step

    def __init__(self, case: Case) -> None:
        wp = _warp()
        self.wp = wp
        self.case = case
        f64 = case.dtype == "float64"
        self.vec = wp.vec3d if f64 else wp.vec3f
        self.real = wp.float64 if f64 else wp.float32
        self.np = np.float64 if f64 else np.float32
        self.reset()
        self.run(steps=1)  # compiles the kernels (warm-up)
        self.reset()

    def arr(self, a, dtype=None):
        return self.wp.array(a.astype(self.np), dtype=dtype or self.vec, device="cpu")

    def reset(self) -> None:
        a = self.case.arrays
        self.x = self.arr(a["x"])
        self.v = self.arr(a["v"])
        if self.case.scene in ("cloth", "chain_rk4"):
            n = self.case.n
            p = self.case.params
            w = np.full(n, 1.0 / p["mass"])
            w[a["pinned"]] = 0
            self.w = self.arr(w, self.real)
            self.f = self.wp.zeros(n, dtype=self.vec, device="cpu")
            self.pairs = self.wp.array(
                a["pairs"].astype(np.int32), dtype=self.wp.vec2i, device="cpu"
            )
            rest = a.get("rest")
            if rest is None:
                rest = np.full(len(a["pairs"]), p["rest"])
            self.rest = self.arr(rest, self.real)

    def run(self, steps: int | None = None) -> None:
        wp, c, p = self.wp, self.case, self.case.params
        steps = c.steps if steps is None else steps
        R, V = self.real, self.vec
        dt, g = R(c.dt), V(*p["g"])
        n = c.n
        if c.scene == "rain":
            args = [
                self.x,
                self.v,
                g,
                V(0.0, 1.0, 0.0),
                R(p["k"]),
                R(p["mass"]),
                R(1.0 / p["mass"]),
                dt,
                R(p["restitution"]),
                R(1e-9),
                R(0.0),
                R(3.0),
                R(2.0),
            ]
            for _ in range(steps):
                wp.launch(K["rain_step"], dim=n, inputs=args, device="cpu")
        elif c.scene == "cloth":
            m = len(self.case.arrays["pairs"])
            for _ in range(steps):
                self.f.zero_()
                wp.launch(
                    K["springs"],
                    dim=m,
                    inputs=[
                        self.x,
                        self.v,
                        self.pairs,
                        self.rest,
                        R(p["ks"]),
                        R(p["kd"]),
                        R(0.0),
                        R(1.0),
                        self.f,
                    ],
                    device="cpu",
                )
                wp.launch(
                    K["integrate"],
                    dim=n,
                    inputs=[self.x, self.v, self.f, self.w, g, R(p["mass"]), R(p["k"]), dt],
                    device="cpu",
                )
        elif c.scene == "nbody":
            a = wp.zeros(n, dtype=V, device="cpu")
            m, G, eps2 = R(p["mass"]), R(p["G"]), R(p["softening"] ** 2)
            half = R(0.5 * c.dt)
            wp.launch(K["nbody_accel"], dim=n, inputs=[self.x, m, G, eps2, a], device="cpu")
            for _ in range(steps):
                wp.launch(
                    K["kick_drift"], dim=n, inputs=[self.x, self.v, a, half, dt], device="cpu"
                )
                wp.launch(K["nbody_accel"], dim=n, inputs=[self.x, m, G, eps2, a], device="cpu")
                wp.launch(K["kick"], dim=n, inputs=[self.v, a, half], device="cpu")
        elif c.scene == "chain_rk4":
            cmds = self._rk4_commands(dt, g)
            for _ in range(steps):
                for cmd in cmds:
                    cmd()
        wp.synchronize_device("cpu")

    def _rk4_commands(self, dt, g):
        """The launches of one RK4 step, recorded once and replayed."""
        wp, p, R = self.wp, self.case.params, self.real
        n, m = self.case.n, len(self.case.arrays["pairs"])
        if getattr(self, "_cmds_for", None) is self.x:
            return self._cmds
        z = lambda: wp.zeros(n, dtype=self.vec, device="cpu")  # noqa: E731
        kx = [z() for _ in range(4)]
        kv = [z() for _ in range(4)]
        xs, vs = z(), z()
        cmds = []

        def rec(kernel, dim, inputs):
            cmds.append(
                wp.launch(kernel, dim=dim, inputs=inputs, device="cpu", record_cmd=True).launch
            )

        half, zero = R(0.5 * self.case.dt), R(0.0)
        for stage in range(4):
            if stage == 0:
                sx, sv = self.x, self.v
            else:
                h = half if stage < 3 else dt
                rec(K["axpy"], n, [xs, self.x, h, kx[stage - 1]])
                rec(K["axpy"], n, [vs, self.v, h, kv[stage - 1]])
                sx, sv = xs, vs
            cmds.append(self.f.zero_)
            rec(
                K["springs"],
                m,
                [sx, sv, self.pairs, self.rest, R(p["ks"]), R(p["kd"]), zero, R(1.0), self.f],
            )
            rec(K["accel"], n, [self.f, self.w, g, R(p["mass"]), kv[stage]])
            rec(K["axpy"], n, [kx[stage], sv, zero, sv])  # k_x = v (y + 0·k)
        h6 = R(self.case.dt / 6.0)
        rec(K["rk4_combine"], n, [self.x, kx[0], kx[1], kx[2], kx[3], h6, R(2.0)])
        rec(K["rk4_combine"], n, [self.v, kv[0], kv[1], kv[2], kv[3], h6, R(2.0)])
        self._cmds, self._cmds_for = cmds, self.x
        return cmds

    def positions(self) -> np.ndarray:
        x: np.ndarray = self.x.numpy().astype(np.float64)
        return x
