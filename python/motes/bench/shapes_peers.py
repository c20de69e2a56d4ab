"""The ``shapes`` scene in NVIDIA Warp (CPU device) and Taichi (``ti.cpu``).

The physics is :mod:`motes.bench.shapes`' with the lecture's discrete
detection, written as each tool's documentation writes a particle kernel:

- **Step**: symplectic Euler, ``v += dt g``, ``x += dt v`` (the force is
  ``m g``, so the acceleration is ``g``).
- **Shapes**, in the scene's order (sphere, box, sphere, box, …, then the
  ground), each by its signed distance from its definition: a sphere
  ``|x − C| − R``; a box, in its frame (``p = Rᵀ (x − C)``, R the
  quaternion's matrix), ``q = |p| − h``, ``|max(q, 0)| + min(max_i q_i, 0)``;
  the ground ``y``. Each in turn, from where the previous one left the
  particle.
- **Response** (motes' ``Response``, ``crates/motes-core/src/collide/mod.rs``):
  a particle within ε = 1e-9 m (``d < ε``) with the outward normal ``N`` at
  its point (a sphere: ``(x − C)/|x − C|``; a box: towards its nearest
  point outside, through its nearest face inside; the ground: +y), heading
  in (``v_N = N·v < 0``): the pressing acceleration ``press = max(−g·N, 0)``,
  the approach speed where it crossed ``a = √max(v_N² − 2 press max(−d, 0), 0)``;
  resting when ``a ≤ 3 dt press`` (``v_N' = 0``), else ``v_N' = k_r a``
  (``k_r`` = 0.5); the tangent ``v_T = v − v_N N`` is kept by the factor
  ``max(1 − μ (v_N' − v_N)/|v_T|, 0)`` (Coulomb, μ = 0.1 on the spheres and
  boxes, 0 on the ground); ``v' = keep v_T + v_N' N``. Then a particle
  inside (``d < 0``) is pushed out, ``x −= d N``.

The far side of each test is cut short the way a user who knows the shapes
does: a sphere compares ``|x − C|²`` with ``(R + ε)²`` before its square
root; a box skips a particle with any ``q_i ≥ ε`` (its distance is then at
least ε). Neither changes which particles respond.

Variants of each tool (each measured; the best is the tool's figure):

- **step**: one launch (Warp ``wp.launch``, Taichi a kernel call) per
  step over every particle, the state in arrays (Warp ``wp.array`` of
  ``vec3``, Taichi ``ti.Vector.field``);
- **fused**: the whole run in one launch: the particles are independent,
  so each loads its state once, makes every step in registers and stores
  it once (a fair ceiling: motes' own fused kernel makes its steps block by
  block for the same reason).

Warp's CPU device runs a launch on one thread; Taichi's uses its thread
pool (``cpu_max_num_threads`` from ``--threads``). Taichi runs with fast
math (its default, the ``*-fast`` variants) and without. Warp keeps the
shapes in small arrays read by the kernel (Warp's usual way to pass
parameters); Taichi folds them into the kernel as constants
(``ti.static`` loops over Python lists, Taichi's metaprogramming). Warp's
``wp.ScopedCapture`` (CUDA graphs, which take the per-launch cost away
on a GPU) is CUDA only: there is nothing of it to measure on the CPU.
"""

# no `from __future__ import annotations`: Warp reads the kernels' annotations,
# which name the float types of the closure

from typing import Any

import numpy as np

from motes.bench.scenes import Case

#: motes' default contact distance ε (m).
EPSILON = 1e-9


def scene_shapes(case: Case) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The scene's spheres and boxes, each box with its rotation matrix;
    checks that they alternate sphere, box, … as the peers' loops take them."""
    from motes.bench.shapes import _rotation

    colliders = case.params["colliders"]
    spheres = colliders[0::2]
    boxes = [dict(c, matrix=_rotation(c["rotation"])) for c in colliders[1::2]]
    if len(spheres) != len(boxes) or any(c["type"] != "sphere" for c in spheres):
        raise ValueError("the shapes scene alternates spheres and boxes")
    if any(c["type"] != "box" for c in boxes):
        raise ValueError("the shapes scene alternates spheres and boxes")
    return spheres, boxes


# --- NVIDIA Warp -------------------------------------------------------------

_wp: Any = None
#: The module options of the Warp kernels (see :func:`_warp_kernels`).
OPTIONS: dict[str, Any] = {
    "enable_backward": False,
    "optimization_level": 3,
    "default_grid_stride": False,
}
_WK: dict[str, dict[str, Any]] = {}


def _warp(case: Case) -> tuple[Any, dict[str, Any]]:
    """Warp, and the scene's kernels for the case's float type."""
    global _wp
    if _wp is None:
        import warp as wp

        wp.config.log_level = wp.LOG_WARNING  # no banner
        wp.init()
        _wp = wp
    if case.dtype not in _WK:
        _WK[case.dtype] = _warp_kernels(_wp, case)
    return _wp, _WK[case.dtype]


def _warp_kernels(wp: Any, case: Case) -> dict[str, Any]:
    """The kernels, typed for the case's float type (a closure per float
    type), with the scene's constants captured."""
    p = case.params
    real = wp.float32 if case.dtype == "float32" else wp.float64
    vec = wp.vec3f if case.dtype == "float32" else wp.vec3d
    mat = wp.mat33f if case.dtype == "float32" else wp.mat33d
    zero, one, two = real(0.0), real(1.0), real(2.0)
    eps = real(EPSILON)
    kr, mu = real(p["restitution"]), real(p["friction"])
    pairs = len(scene_shapes(case)[0])
    # forward kernels only (no adjoints to generate); LLVM's -O3 for the CPU
    # (its default there is -O2); a launch without the grid-stride loop
    wp.set_module_options(OPTIONS)

    @wp.func
    def respond(
        x: vec,
        v: vec,
        d: real,
        n: vec,
        g: vec,
        rest_dt: real,
        k: real,
        friction: real,
    ):
        """motes' response of a particle within ε, normal ``n``."""
        vn = wp.dot(v, n)
        if vn < zero:
            press = wp.max(-wp.dot(g, n), zero)
            depth = wp.max(-d, zero)
            approach = wp.sqrt(wp.max(vn * vn - two * press * depth, zero))
            vn_new = k * approach
            if approach <= rest_dt * press:
                vn_new = zero  # resting contact
            vt = v - vn * n
            vt_len = wp.length(vt)
            keep = zero
            if vt_len > zero:
                keep = wp.max(one - friction * (vn_new - vn) / vt_len, zero)
            v = keep * vt + vn_new * n
        if d < zero:
            x = x - d * n
        return x, v

    @wp.func
    def sign(a: real):
        s = one
        if a < zero:
            s = -one
        return s

    @wp.func
    def collide(
        x: vec,
        v: vec,
        g: vec,
        rest_dt: real,
        sc: wp.array(dtype=vec),
        sr: wp.array(dtype=real),
        bc: wp.array(dtype=vec),
        bh: wp.array(dtype=vec),
        br: wp.array(dtype=mat),
    ):
        """Every shape in the scene's order, then the ground."""
        for k in range(pairs):
            # sphere k
            m = x - sc[k]
            big = sr[k] + eps
            if wp.dot(m, m) < big * big:
                ln = wp.length(m)
                d = ln - sr[k]
                if d < eps:
                    n = vec(zero, one, zero)
                    if ln > zero:
                        n = m / ln
                    x, v = respond(x, v, d, n, g, rest_dt, kr, mu)
            # box k, in its frame
            rot = br[k]
            pl = wp.transpose(rot) * (x - bc[k])
            h = bh[k]
            q = vec(wp.abs(pl[0]) - h[0], wp.abs(pl[1]) - h[1], wp.abs(pl[2]) - h[2])
            most = wp.max(q[0], wp.max(q[1], q[2]))
            if most < eps:
                o = vec(wp.max(q[0], zero), wp.max(q[1], zero), wp.max(q[2], zero))
                d = wp.length(o) + wp.min(most, zero)
                if d < eps:
                    # the axis of the largest q (the first of ties)
                    j = 0
                    if q[1] > q[j]:
                        j = 1
                    if q[2] > q[j]:
                        j = 2
                    nl = vec(zero, zero, zero)
                    if q[j] > zero:
                        # outside: towards the nearest point of the box
                        s = vec(o[0] * sign(pl[0]), o[1] * sign(pl[1]), o[2] * sign(pl[2]))
                        nl = vec(zero, one, zero)
                        ls = wp.length(s)
                        if ls > zero:
                            nl = s / ls
                    else:
                        nl[j] = sign(pl[j])
                    x, v = respond(x, v, d, rot * nl, g, rest_dt, kr, mu)
        # the ground y = 0, no friction
        d = x[1]
        if d < eps:
            x, v = respond(x, v, d, vec(zero, one, zero), g, rest_dt, kr, zero)
        return x, v

    @wp.kernel
    def step(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        dt: real,
        g: vec,
        sc: wp.array(dtype=vec),
        sr: wp.array(dtype=real),
        bc: wp.array(dtype=vec),
        bh: wp.array(dtype=vec),
        br: wp.array(dtype=mat),
    ):
        i = wp.tid()
        vi = v[i] + dt * g
        xi = x[i] + dt * vi
        xi, vi = collide(xi, vi, g, real(3.0) * dt, sc, sr, bc, bh, br)
        x[i] = xi
        v[i] = vi

    @wp.kernel
    def run(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        dt: real,
        g: vec,
        steps: int,
        sc: wp.array(dtype=vec),
        sr: wp.array(dtype=real),
        bc: wp.array(dtype=vec),
        bh: wp.array(dtype=vec),
        br: wp.array(dtype=mat),
    ):
        i = wp.tid()
        xi = x[i]
        vi = v[i]
        rest_dt = real(3.0) * dt
        for _s in range(steps):
            vi = vi + dt * g
            xi = xi + dt * vi
            xi, vi = collide(xi, vi, g, rest_dt, sc, sr, bc, bh, br)
        x[i] = xi
        v[i] = vi

    return dict(step=step, run=run)


class WarpShapes:
    """One launch a step over every particle."""

    variant = "step"

    def __init__(self, case: Case) -> None:
        wp, self.kernels = _warp(case)
        self.wp, self.case = wp, case
        dtype = np.float32 if case.dtype == "float32" else np.float64
        self.real = wp.float32 if case.dtype == "float32" else wp.float64
        self.vec = wp.vec3f if case.dtype == "float32" else wp.vec3d
        mat = wp.mat33f if case.dtype == "float32" else wp.mat33d
        spheres, boxes = scene_shapes(case)
        self.shapes = (
            wp.array(np.array([c["center"] for c in spheres], dtype), dtype=self.vec),
            wp.array(np.array([c["radius"] for c in spheres], dtype), dtype=self.real),
            wp.array(np.array([c["center"] for c in boxes], dtype), dtype=self.vec),
            wp.array(np.array([c["half_extents"] for c in boxes], dtype), dtype=self.vec),
            wp.array(np.array([c["matrix"] for c in boxes], dtype), dtype=mat),
        )
        self.x0 = case.arrays["x"].astype(dtype)
        self.v0 = case.arrays["v"].astype(dtype)
        self.x = wp.array(self.x0, dtype=self.vec)
        self.v = wp.array(self.v0, dtype=self.vec)
        self.dt = self.real(case.dt)
        self.g = self.vec(*case.params["g"])
        self.run()  # warm-up: compiles and loads the module
        self.reset()

    def reset(self) -> None:
        self.x.assign(self.x0)
        self.v.assign(self.v0)

    def run(self) -> None:
        wp = self.wp
        for _ in range(self.case.steps):
            wp.launch(
                self.kernels["step"],
                dim=self.case.n,
                inputs=[self.x, self.v, self.dt, self.g, *self.shapes],
            )
        wp.synchronize()

    def positions(self) -> np.ndarray:
        return np.asarray(self.x.numpy(), dtype=np.float64)


class WarpShapesFused(WarpShapes):
    """The whole run in one launch: each particle makes every step in registers."""

    variant = "fused"

    def run(self) -> None:
        wp = self.wp
        wp.launch(
            self.kernels["run"],
            dim=self.case.n,
            inputs=[self.x, self.v, self.dt, self.g, self.case.steps, *self.shapes],
        )
        wp.synchronize()


WARP_VARIANTS: tuple[type, ...] = (WarpShapes, WarpShapesFused)


# --- Taichi ------------------------------------------------------------------

_ti: Any = None


def _taichi(dtype: str, fast_math: bool, threads: int | None) -> Any:
    """Taichi on the CPU, initialised once per process for ``dtype`` (its
    default float type, which the kernels' literals and temporaries take)."""
    global _ti
    if _ti is None:
        import taichi as ti

        fp = ti.f64 if dtype == "float64" else ti.f32
        more = {} if threads is None else {"cpu_max_num_threads": threads}
        ti.init(arch=ti.cpu, log_level=ti.ERROR, default_fp=fp, fast_math=fast_math, **more)
        _ti = ti
    return _ti


class TaichiShapes:
    """One kernel call a step, a parallel loop over the particles; the
    shapes folded into the kernel as constants."""

    variant = "step"
    fast_math = False

    def __init__(self, case: Case) -> None:
        ti = _taichi(case.dtype, self.fast_math, case.threads)
        self.ti, self.case = ti, case
        real = ti.f32 if case.dtype == "float32" else ti.f64
        dtype = np.float32 if case.dtype == "float32" else np.float64
        self.x = ti.Vector.field(3, real, case.n)
        self.v = ti.Vector.field(3, real, case.n)
        self.x0 = case.arrays["x"].astype(dtype)
        self.v0 = case.arrays["v"].astype(dtype)
        collide = self.collider(ti, real)
        x, v = self.x, self.v
        g = tuple(float(c) for c in case.params["g"])
        dt = float(case.dt)

        @ti.kernel
        def step_kernel():
            gv = ti.Vector(g, real)
            for i in x:
                vi = v[i] + dt * gv
                xi = x[i] + dt * vi
                xi, vi = collide(xi, vi, gv, 3.0 * dt)
                x[i], v[i] = xi, vi

        @ti.kernel
        def run_kernel(steps: ti.i32):
            gv = ti.Vector(g, real)
            for i in x:
                xi, vi = x[i], v[i]
                for _s in range(steps):
                    vi += dt * gv
                    xi += dt * vi
                    xi, vi = collide(xi, vi, gv, 3.0 * dt)
                x[i], v[i] = xi, vi

        self.step_kernel, self.run_kernel = step_kernel, run_kernel
        self.run()  # warm-up: compiles the kernel, starts the threads
        self.reset()

    def collider(self, ti: Any, real: Any) -> Any:
        """Every shape in the scene's order, then the ground, as a Taichi
        function with the shapes' numbers as constants."""
        p = self.case.params
        spheres, boxes = scene_shapes(self.case)
        sph = [(tuple(map(float, c["center"])), float(c["radius"])) for c in spheres]
        box = [
            (
                tuple(map(float, c["center"])),
                tuple(map(float, c["half_extents"])),
                tuple(tuple(map(float, r)) for r in c["matrix"]),
            )
            for c in boxes
        ]
        kr, mu, eps = float(p["restitution"]), float(p["friction"]), EPSILON

        @ti.func
        def respond(x, v, d, n, g, rest_dt, friction: ti.template()):
            vn = v.dot(n)
            if vn < 0.0:
                press = ti.max(-g.dot(n), 0.0)
                depth = ti.max(-d, 0.0)
                approach = ti.sqrt(ti.max(vn * vn - 2.0 * press * depth, 0.0))
                vn_new = kr * approach
                if approach <= rest_dt * press:
                    vn_new = 0.0  # resting contact
                vt = v - vn * n
                vt_len = vt.norm()
                keep = ti.cast(0.0, real)
                if vt_len > 0.0:
                    keep = ti.max(1.0 - friction * (vn_new - vn) / vt_len, 0.0)
                v = keep * vt + vn_new * n
            if d < 0.0:
                x = x - d * n
            return x, v

        @ti.func
        def sign(a):
            return ti.select(a < 0.0, -1.0, 1.0)

        @ti.func
        def collide(x, v, g, rest_dt):
            for k in ti.static(range(len(sph))):
                # sphere k
                c = ti.Vector(sph[k][0], real)
                radius = ti.static(sph[k][1])
                m = x - c
                if m.dot(m) < (radius + eps) ** 2:
                    ln = m.norm()
                    d = ln - radius
                    if d < eps:
                        n = ti.Vector([0.0, 1.0, 0.0], real)
                        if ln > 0.0:
                            n = m / ln
                        x, v = respond(x, v, d, n, g, rest_dt, mu)
                # box k, in its frame
                rot = ti.Matrix(box[k][2], real)
                h = ti.Vector(box[k][1], real)
                pl = rot.transpose() @ (x - ti.Vector(box[k][0], real))
                q = ti.abs(pl) - h
                most = q.max()
                if most < eps:
                    o = ti.max(q, 0.0)
                    d = o.norm() + ti.min(most, 0.0)
                    if d < eps:
                        j = 0
                        if q[1] > q[j]:
                            j = 1
                        if q[2] > q[j]:
                            j = 2
                        nl = ti.Vector([0.0, 0.0, 0.0], real)
                        if q[j] > 0.0:
                            s = ti.Vector(
                                [o[0] * sign(pl[0]), o[1] * sign(pl[1]), o[2] * sign(pl[2])], real
                            )
                            nl = ti.Vector([0.0, 1.0, 0.0], real)
                            ls = s.norm()
                            if ls > 0.0:
                                nl = s / ls
                        else:
                            nl[j] = sign(pl[j])
                        x, v = respond(x, v, d, rot @ nl, g, rest_dt, mu)
            # the ground y = 0, no friction
            if x[1] < eps:
                x, v = respond(x, v, x[1], ti.Vector([0.0, 1.0, 0.0], real), g, rest_dt, 0.0)
            return x, v

        return collide

    def reset(self) -> None:
        self.x.from_numpy(self.x0)
        self.v.from_numpy(self.v0)

    def run(self) -> None:
        for _ in range(self.case.steps):
            self.step_kernel()
        self.ti.sync()

    def positions(self) -> np.ndarray:
        return np.asarray(self.x.to_numpy(), dtype=np.float64)


class TaichiShapesFused(TaichiShapes):
    """The whole run in one kernel call: each particle makes every step in
    registers."""

    variant = "fused"

    def run(self) -> None:
        self.run_kernel(self.case.steps)
        self.ti.sync()


class TaichiShapesFast(TaichiShapes):
    """One call a step, with Taichi's default fast math."""

    variant = "step-fast"
    fast_math = True


class TaichiShapesFusedFast(TaichiShapesFused):
    """The whole run in one call, with Taichi's default fast math."""

    variant = "fused-fast"
    fast_math = True


TAICHI_VARIANTS: tuple[type, ...] = (
    TaichiShapes,
    TaichiShapesFused,
    TaichiShapesFast,
    TaichiShapesFusedFast,
)
