"""motes' ``Turbulence`` flow, ported to Warp and Taichi for the fountain.

The air's velocity ``u(x, t) = (A / C) ∇ × N(x / L, t / τ)``: three seeded
4-D simplex-noise fields ``N`` with analytic gradients, corner gradients
chosen by SplitMix64's finaliser, ``C = RMS_3D`` — the same arithmetic as
``crates/motes-core/src/force/turbulence.rs`` operation for operation, in
float64 whatever the system's float type (as motes computes it), so that
the ports agree with motes' own field to the last bit (see
``tests/test_bench_fountain.py``). The simplex is found by ranking the
offsets (descending, ties by axis), which is the order motes' insertion
sort gives.

Warp users would more likely reach for the built-in ``wp.curlnoise``
(the curl of Perlin noise, float32): :data:`WP_CURLNOISE_RMS` is the RMS
of one of its components, measured here over 10⁶ points (see
:func:`measure_wp_curlnoise_rms`), so that ``(A / WP_CURLNOISE_RMS)
wp.curlnoise(…, (x / L, t / τ))`` has the same amplitude, length and time
scale as motes' flow (a different field: Perlin rather than simplex, its
own seed).
"""

# no `from __future__ import annotations`: Warp reads the functions' annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

MASK = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15
M1 = 0xBF58476D1CE4E5B9
M2 = 0x94D049BB133111EB
#: The RMS of one component of ∇ × N in 3-D (motes' RMS_3D).
RMS_3D = 0.02484
#: Skew and unskew factors of the 4-simplex lattice, as motes computes them.
SKEW = (math.sqrt(5.0) - 1.0) / 4.0
UNSKEW = (1.0 - 1.0 / math.sqrt(5.0)) / 4.0
#: The RMS of one component of ``wp.curlnoise(state, (x, y, z, t))``
#: (octaves 1), measured by :func:`measure_wp_curlnoise_rms` (10⁶ points
#: uniform in a cube of side 1000 in space and time; the three components
#: agreed to within 0.1 %: 0.5864, 0.5866, 0.5862).
WP_CURLNOISE_RMS = 0.5864


def mix(z: int) -> int:
    """SplitMix64's finaliser on Python ints (for the keys)."""
    z = ((z ^ (z >> 30)) * M1) & MASK
    z = ((z ^ (z >> 27)) * M2) & MASK
    return z ^ (z >> 31)


def turbulence_keys(seed: int) -> tuple[int, int, int]:
    """The keys, from motes' constant ``"turbulen"``."""
    base = mix(((seed + GOLDEN) & MASK) ^ 0x7475_7262_756C_656E)
    return mix(base ^ 1), mix(base ^ 2), mix(base ^ 3)


def warp_flow(wp: Any, seed: int, amplitude: float, length_scale: float, time_scale: float) -> Any:
    """``u(x, t)`` as a Warp function ``(vec3d, float64) -> vec3d``."""
    k0, k1, k2 = (wp.constant(wp.uint64(k)) for k in turbulence_keys(seed))
    golden, m1, m2 = (wp.constant(wp.uint64(c)) for c in (GOLDEN, M1, M2))
    f64 = wp.float64
    skew, unskew = wp.constant(f64(SKEW)), wp.constant(f64(UNSKEW))
    inv_l = wp.constant(f64(1.0 / length_scale))
    tau = wp.constant(f64(time_scale))
    scale = wp.constant(f64(amplitude / RMS_3D))
    zero, half, one, eight = (wp.constant(f64(c)) for c in (0.0, 0.5, 1.0, 8.0))
    vec4l = wp.types.vector(length=4, dtype=wp.int64)

    @wp.func
    def mix64(z: wp.uint64) -> wp.uint64:
        z = (z ^ (z >> wp.uint64(30))) * m1
        z = (z ^ (z >> wp.uint64(27))) * m2
        return z ^ (z >> wp.uint64(31))

    @wp.func
    def flow(x: wp.vec3d, t: wp.float64) -> wp.vec3d:
        p = wp.vec4d(x[0] * inv_l, x[1] * inv_l, x[2] * inv_l, t / tau)
        s = (((p[0] + p[1]) + p[2]) + p[3]) * skew
        cell = vec4l()
        cell_sum = wp.int64(0)
        for k in range(4):
            cell[k] = wp.int64(wp.floor(p[k] + s))
            cell_sum = cell_sum + cell[k]
        tt = f64(cell_sum) * unskew
        x0 = wp.vec4d()
        for k in range(4):
            x0[k] = p[k] - (f64(cell[k]) - tt)
        rank = wp.vec4i()
        for k in range(4):
            rk = int(0)  # noqa: UP018 (Warp: a variable the loop may change)
            for j in range(4):
                if x0[j] > x0[k] or (j < k and x0[j] == x0[k]):
                    rk = rk + 1
            rank[k] = rk
        g0 = wp.vec4d()
        g1 = wp.vec4d()
        g2 = wp.vec4d()
        corner = cell
        r = x0
        for step in range(5):
            if step > 0:
                for k in range(4):
                    if rank[k] == step - 1:
                        corner[k] = corner[k] + wp.int64(1)
                        r[k] = r[k] + (unskew - one)
                    else:
                        r[k] = r[k] + (unskew - zero)
            r2 = (((r[0] * r[0]) + r[1] * r[1]) + r[2] * r[2]) + r[3] * r[3]
            w = half - r2
            if w > zero:
                w2 = w * w
                w3 = w * w * w
                w4 = w2 * w2
                h = golden
                for k in range(4):
                    h = mix64((h + wp.uint64(corner[k])) * golden)
                for f in range(3):
                    key = k0
                    if f == 1:
                        key = k1
                    if f == 2:
                        key = k2
                    g = mix64(h ^ key)
                    zi = int(g % wp.uint64(4))
                    signs = g >> wp.uint64(32)
                    gr = wp.vec4d()
                    dot = zero
                    for k in range(4):
                        if k != zi:
                            if (signs & wp.uint64(1)) == wp.uint64(0):
                                gr[k] = one
                            else:
                                gr[k] = -one
                            signs = signs >> wp.uint64(1)
                            dot = dot + gr[k] * r[k]
                    for k in range(4):
                        d = w4 * gr[k] - eight * w3 * dot * r[k]
                        if f == 0:
                            g0[k] = g0[k] + d
                        elif f == 1:
                            g1[k] = g1[k] + d
                        else:
                            g2[k] = g2[k] + d
        return wp.vec3d(scale * (g2[1] - g1[2]), scale * (g0[2] - g2[0]), scale * (g1[0] - g0[1]))

    return flow


def warp_curlnoise_flow(
    wp: Any, seed: int, amplitude: float, length_scale: float, time_scale: float
) -> Any:
    """``(A / WP_CURLNOISE_RMS) wp.curlnoise(x / L, t / τ)`` as a Warp
    function ``(vec3f, float32) -> vec3f`` (Warp's noise is float32)."""
    inv_l = wp.constant(wp.float32(1.0 / length_scale))
    inv_tau = wp.constant(wp.float32(1.0 / time_scale))
    scale = wp.constant(wp.float32(amplitude / WP_CURLNOISE_RMS))
    state0 = wp.constant(wp.uint32(seed & 0xFFFFFFFF))

    @wp.func
    def flow(x: wp.vec3f, t: wp.float32) -> wp.vec3f:
        state = wp.rand_init(int(state0))
        q = wp.vec4f(x[0] * inv_l, x[1] * inv_l, x[2] * inv_l, t * inv_tau)
        return scale * wp.curlnoise(state, q)

    return flow


def measure_wp_curlnoise_rms(n: int = 1_000_000, span: float = 1000.0) -> list[float]:
    """The RMS of each component of ``wp.curlnoise`` (octaves 1) over ``n``
    points uniform in a cube of side ``span`` in space and time."""
    import numpy as np
    import warp as wp

    wp.init()

    @wp.kernel
    def sample(q: wp.array(dtype=wp.vec4f), out: wp.array(dtype=wp.vec3f)):
        i = wp.tid()
        out[i] = wp.curlnoise(wp.rand_init(7), q[i])

    rng = np.random.default_rng(1)
    q = wp.array(rng.uniform(-span / 2, span / 2, (n, 4)).astype(np.float32), dtype=wp.vec4f)
    out = wp.zeros(n, dtype=wp.vec3f)
    wp.launch(sample, dim=n, inputs=[q, out])
    u = out.numpy().astype(np.float64)
    return [float(c) for c in np.sqrt((u * u).mean(axis=0))]


def taichi_flow(
    ti: Any, seed: int, amplitude: float, length_scale: float, time_scale: float
) -> Any:
    """``u(x, t)`` as a Taichi function of a 3-vector and a time (both
    float64; Taichi must run without fast math for the bits to agree)."""
    k0, k1, k2 = turbulence_keys(seed)
    inv_l, tau, scale = 1.0 / length_scale, time_scale, amplitude / RMS_3D
    u64, i64, f64 = ti.u64, ti.i64, ti.f64

    @ti.func
    def mix64(z):
        z = (z ^ (z >> 30)) * u64(M1)
        z = (z ^ (z >> 27)) * u64(M2)
        return z ^ (z >> 31)

    @ti.func
    def flow(x, t):
        p = ti.Vector([x[0] * f64(inv_l), x[1] * f64(inv_l), x[2] * f64(inv_l), t / f64(tau)], f64)
        s = (((p[0] + p[1]) + p[2]) + p[3]) * f64(SKEW)
        cell = ti.Vector([0, 0, 0, 0], i64)
        cell_sum = i64(0)
        for k in ti.static(range(4)):
            cell[k] = ti.cast(ti.floor(p[k] + s), i64)
            cell_sum += cell[k]
        tt = ti.cast(cell_sum, f64) * f64(UNSKEW)
        x0 = ti.Vector([0.0, 0.0, 0.0, 0.0], f64)
        for k in ti.static(range(4)):
            x0[k] = p[k] - (ti.cast(cell[k], f64) - tt)
        rank = ti.Vector([0, 0, 0, 0], ti.i32)
        for k in ti.static(range(4)):
            for j in ti.static(range(4)):
                if ti.static(j < k):
                    if x0[j] >= x0[k]:
                        rank[k] += 1
                elif ti.static(j > k):
                    if x0[j] > x0[k]:
                        rank[k] += 1
        g = ti.Matrix([[0.0] * 4 for _ in range(3)], f64)
        corner = cell
        r = x0
        for step in ti.static(range(5)):
            if ti.static(step > 0):
                for k in ti.static(range(4)):
                    if rank[k] == step - 1:
                        corner[k] += 1
                        r[k] = r[k] + (f64(UNSKEW) - f64(1.0))
                    else:
                        r[k] = r[k] + (f64(UNSKEW) - f64(0.0))
            r2 = (((r[0] * r[0]) + r[1] * r[1]) + r[2] * r[2]) + r[3] * r[3]
            w = f64(0.5) - r2
            if w > 0.0:
                w2 = w * w
                w3 = w * w * w
                w4 = w2 * w2
                h = u64(GOLDEN)
                for k in ti.static(range(4)):
                    h = mix64((h + ti.cast(corner[k], u64)) * u64(GOLDEN))
                for f in ti.static(range(3)):
                    gh = mix64(h ^ u64((k0, k1, k2)[f]))
                    zi = ti.cast(gh % u64(4), ti.i32)
                    signs = gh >> 32
                    gr = ti.Vector([0.0, 0.0, 0.0, 0.0], f64)
                    dot = f64(0.0)
                    for k in ti.static(range(4)):
                        if k != zi:
                            gr[k] = f64(1.0) if (signs & u64(1)) == u64(0) else f64(-1.0)
                            signs = signs >> 1
                            dot = dot + gr[k] * r[k]
                    for k in ti.static(range(4)):
                        g[f, k] = g[f, k] + (w4 * gr[k] - f64(8.0) * w3 * dot * r[k])
        return ti.Vector(
            [
                f64(scale) * (g[2, 1] - g[1, 2]),
                f64(scale) * (g[0, 2] - g[2, 0]),
                f64(scale) * (g[1, 0] - g[0, 1]),
            ],
            f64,
        )

    return flow


def numpy_flow(
    seed: int, amplitude: float, length_scale: float, time_scale: float
) -> "Callable[[np.ndarray, float], np.ndarray]":
    """``u(x, t)`` over numpy arrays: ``flow(x (n, 3), t) -> (n, 3)``,
    float64, the same operations as motes (numpy does not fuse them)."""
    import numpy as np

    k = np.array(turbulence_keys(seed), dtype=np.uint64)
    inv_l, tau, scale = 1.0 / length_scale, time_scale, amplitude / RMS_3D
    golden, m1, m2 = np.uint64(GOLDEN), np.uint64(M1), np.uint64(M2)

    def mix64(z: np.ndarray) -> np.ndarray:
        z = (z ^ (z >> np.uint64(30))) * m1
        z = (z ^ (z >> np.uint64(27))) * m2
        out: np.ndarray = z ^ (z >> np.uint64(31))
        return out

    def flow(x: np.ndarray, t: float) -> np.ndarray:
        n = len(x)
        p = np.empty((n, 4))
        p[:, :3] = np.asarray(x, dtype=np.float64) * inv_l
        p[:, 3] = t / tau
        s = (((p[:, 0] + p[:, 1]) + p[:, 2]) + p[:, 3]) * SKEW
        cell = np.floor(p + s[:, None]).astype(np.int64)
        tt = cell.sum(axis=1).astype(np.float64) * UNSKEW
        x0 = p - (cell.astype(np.float64) - tt[:, None])
        rank = np.zeros((n, 4), dtype=np.int64)
        for kk in range(4):
            for j in range(4):
                if j < kk:
                    rank[:, kk] += x0[:, j] >= x0[:, kk]
                elif j > kk:
                    rank[:, kk] += x0[:, j] > x0[:, kk]
        g = np.zeros((3, n, 4))
        corner = cell.copy()
        r = x0.copy()
        with np.errstate(over="ignore"):
            for step in range(5):
                if step > 0:
                    on = rank == step - 1
                    corner += on
                    r = r + np.where(on, UNSKEW - 1.0, UNSKEW - 0.0)
                r0, r1, r2_, r3 = r[:, 0], r[:, 1], r[:, 2], r[:, 3]
                r2 = (((r0 * r0) + r1 * r1) + r2_ * r2_) + r3 * r3
                w = 0.5 - r2
                live = w > 0.0
                w = np.where(live, w, 0.0)
                w3 = w * w * w
                w2 = w * w
                w4 = w2 * w2
                h = np.full(n, golden)
                for kk in range(4):
                    h = mix64((h + corner[:, kk].astype(np.uint64)) * golden)
                for f in range(3):
                    gh = mix64(h ^ k[f])
                    zi = (gh % np.uint64(4)).astype(np.int64)
                    signs = gh >> np.uint64(32)
                    gr = np.zeros((n, 4))
                    dot = np.zeros(n)
                    for kk in range(4):
                        use = zi != kk
                        val = np.where((signs & np.uint64(1)) == 0, 1.0, -1.0)
                        gr[:, kk] = np.where(use, val, 0.0)
                        signs = np.where(use, signs >> np.uint64(1), signs)
                        dot = np.where(use, dot + gr[:, kk] * r[:, kk], dot)
                    d = w4[:, None] * gr - ((8.0 * w3 * dot)[:, None]) * r
                    g[f] += np.where(live[:, None], d, 0.0)
        return np.stack(
            [
                scale * (g[2][:, 1] - g[1][:, 2]),
                scale * (g[0][:, 2] - g[2][:, 0]),
                scale * (g[1][:, 0] - g[0][:, 1]),
            ],
            axis=1,
        )

    return flow
