"""motes' ``Turbulence`` flow, ported to Warp and Taichi for the fountain.

The air's velocity ``u(x, t) = (A / C) ∇ × N(x / L, t / τ)``: three seeded
4-D simplex-noise fields ``N`` with analytic gradients — one SplitMix64
hash a simplex corner (the key plus the corner's lattice coordinates times
per-axis multipliers), whose 16-bit lanes choose each field's gradient
among 32, and only the derivatives the curl needs — ``C = RMS_3D``: the
same arithmetic as ``crates/motes-core/src/force/turbulence.rs`` (branch
live-sample, 50b00f8 and after) operation for operation, in float64
whatever the system's float type (as motes computes it), so that the ports
agree with motes' own field to the last bit (see
``tests/test_bench_fountain.py``). The simplex is found by ranking the
offsets (descending, ties by axis), as motes does.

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


#: The lattice's per-axis hash multipliers (motes' P).
P = (0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9, 0xD6E8FEB86659FD93)


def turbulence_key(seed: int) -> int:
    """The noise key of motes' ``Turbulence(seed=seed)`` (from its constant
    ``"turbulen"``)."""
    return mix(mix((seed + GOLDEN) & MASK) ^ 0x7475_7262_756C_656E)


def grad4(i: int, k: int) -> float:
    """Component ``k`` of the 4-D corner gradient ``i`` (of 32: one zero
    component, ``i // 8``, the others ±1 by the bits of ``i``)."""
    zero = i // 8
    if k == zero:
        return 0.0
    bit = k if k < zero else k - 1
    return -1.0 if (i >> bit) & 1 else 1.0


def warp_flow(wp: Any, seed: int, amplitude: float, length_scale: float, time_scale: float) -> Any:
    """``u(x, t)`` as a Warp function ``(vec3d, float64) -> vec3d``."""
    key = wp.constant(wp.uint64(turbulence_key(seed)))
    p0, p1, p2, p3 = (wp.constant(wp.uint64(c)) for c in P)
    m1, m2 = (wp.constant(wp.uint64(c)) for c in (M1, M2))
    f64 = wp.float64
    skew, unskew = wp.constant(f64(SKEW)), wp.constant(f64(UNSKEW))
    inv_l = wp.constant(f64(1.0 / length_scale))
    tau = wp.constant(f64(time_scale))
    scale = wp.constant(f64(amplitude / RMS_3D))
    zero, half, one, eight = (wp.constant(f64(c)) for c in (0.0, 0.5, 1.0, 8.0))

    @wp.func
    def mix64(z: wp.uint64) -> wp.uint64:
        z = (z ^ (z >> wp.uint64(30))) * m1
        z = (z ^ (z >> wp.uint64(27))) * m2
        return z ^ (z >> wp.uint64(31))

    @wp.func
    def mult(k: int) -> wp.uint64:
        m = p0
        if k == 1:
            m = p1
        if k == 2:
            m = p2
        if k == 3:
            m = p3
        return m

    @wp.func
    def gradient(bits: wp.uint64, f: int) -> wp.vec4d:
        i = int(((bits >> wp.uint64(16 * f)) & wp.uint64(0xFFFF)) >> wp.uint64(11))
        zi = i // 8
        g = wp.vec4d()
        bit = int(0)  # noqa: UP018 (Warp: a variable the loop may change)
        for k in range(4):
            if k != zi:
                if ((i >> bit) & 1) == 0:
                    g[k] = one
                else:
                    g[k] = -one
                bit = bit + 1
        return g

    @wp.func
    def flow(x: wp.vec3d, t: wp.float64) -> wp.vec3d:
        p = wp.vec4d(x[0] * inv_l, x[1] * inv_l, x[2] * inv_l, t / tau)
        s = (((p[0] + p[1]) + p[2]) + p[3]) * skew
        cell = wp.vec4d()
        h = key
        for k in range(4):
            cell[k] = wp.floor(p[k] + s)
            h = h + wp.uint64(wp.int64(cell[k])) * mult(k)
        tt = (((cell[0] + cell[1]) + cell[2]) + cell[3]) * unskew
        r = wp.vec4d()
        for k in range(4):
            r[k] = p[k] - (cell[k] - tt)
        order = wp.vec4i()
        for k in range(4):
            rk = int(0)  # noqa: UP018 (Warp: a variable the loop may change)
            for j in range(4):
                if r[j] > r[k] or (r[j] == r[k] and j < k):
                    rk = rk + 1
            order[rk] = k
        c = wp.vec3d()
        for step in range(5):
            if step > 0:
                axis = order[step - 1]
                h = h + mult(axis)
                for k in range(4):
                    if k == axis:
                        r[k] = r[k] + (unskew - one)
                    else:
                        r[k] = r[k] + (unskew - zero)
            r2 = (((r[0] * r[0]) + r[1] * r[1]) + r[2] * r[2]) + r[3] * r[3]
            w = wp.max(half - r2, zero)
            bits = mix64(h)
            w3 = w * w * w
            w4 = w * w * w * w
            g0 = gradient(bits, 0)
            g1 = gradient(bits, 1)
            g2 = gradient(bits, 2)
            d0 = ((g0[0] * r[0] + g0[1] * r[1]) + g0[2] * r[2]) + g0[3] * r[3]
            d1 = ((g1[0] * r[0] + g1[1] * r[1]) + g1[2] * r[2]) + g1[3] * r[3]
            d2 = ((g2[0] * r[0] + g2[1] * r[1]) + g2[2] * r[2]) + g2[3] * r[3]
            e = eight * w3
            c0 = c[0] + (w4 * (g2[1] - g1[2]) - e * (d2 * r[1] - d1 * r[2]))
            c1 = c[1] + (w4 * (g0[2] - g2[0]) - e * (d0 * r[2] - d2 * r[0]))
            c2 = c[2] + (w4 * (g1[0] - g0[1]) - e * (d1 * r[0] - d0 * r[1]))
            c = wp.vec3d(c0, c1, c2)
        return wp.vec3d(scale * c[0], scale * c[1], scale * c[2])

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
    key = turbulence_key(seed)
    inv_l, tau, scale = 1.0 / length_scale, time_scale, amplitude / RMS_3D
    u64, i64, f64 = ti.u64, ti.i64, ti.f64

    @ti.func
    def mix64(z):
        z = (z ^ (z >> 30)) * u64(M1)
        z = (z ^ (z >> 27)) * u64(M2)
        return z ^ (z >> 31)

    @ti.func
    def gradient(bits, f: ti.template()):
        i = ti.cast(((bits >> (16 * f)) & u64(0xFFFF)) >> 11, ti.i32)
        zi = i // 8
        g = ti.Vector([0.0, 0.0, 0.0, 0.0], f64)
        bit = 0
        for k in ti.static(range(4)):
            if k != zi:
                g[k] = f64(1.0) if ((i >> bit) & 1) == 0 else f64(-1.0)
                bit += 1
        return g

    @ti.func
    def flow(x, t):
        p = ti.Vector([x[0] * f64(inv_l), x[1] * f64(inv_l), x[2] * f64(inv_l), t / f64(tau)], f64)
        s = (((p[0] + p[1]) + p[2]) + p[3]) * f64(SKEW)
        cell = ti.Vector([0.0, 0.0, 0.0, 0.0], f64)
        h = u64(key)
        for k in ti.static(range(4)):
            cell[k] = ti.floor(p[k] + s)
            h = h + ti.cast(ti.cast(cell[k], i64), u64) * u64(P[k])
        tt = (((cell[0] + cell[1]) + cell[2]) + cell[3]) * f64(UNSKEW)
        r = ti.Vector([0.0, 0.0, 0.0, 0.0], f64)
        for k in ti.static(range(4)):
            r[k] = p[k] - (cell[k] - tt)
        rank = ti.Vector([0, 0, 0, 0], ti.i32)
        for k in ti.static(range(4)):
            for j in ti.static(range(4)):
                if ti.static(j < k):
                    if r[j] >= r[k]:
                        rank[k] += 1
                elif ti.static(j > k):
                    if r[j] > r[k]:
                        rank[k] += 1
        c = ti.Vector([0.0, 0.0, 0.0], f64)
        for step in ti.static(range(5)):
            if ti.static(step > 0):
                for k in ti.static(range(4)):
                    if rank[k] == step - 1:
                        h = h + u64(P[k])
                        r[k] = r[k] + (f64(UNSKEW) - f64(1.0))
                    else:
                        r[k] = r[k] + (f64(UNSKEW) - f64(0.0))
            r2 = (((r[0] * r[0]) + r[1] * r[1]) + r[2] * r[2]) + r[3] * r[3]
            w = ti.max(f64(0.5) - r2, f64(0.0))
            bits = mix64(h)
            w3 = w * w * w
            w4 = w * w * w * w
            g0 = gradient(bits, 0)
            g1 = gradient(bits, 1)
            g2 = gradient(bits, 2)
            d0 = ((g0[0] * r[0] + g0[1] * r[1]) + g0[2] * r[2]) + g0[3] * r[3]
            d1 = ((g1[0] * r[0] + g1[1] * r[1]) + g1[2] * r[2]) + g1[3] * r[3]
            d2 = ((g2[0] * r[0] + g2[1] * r[1]) + g2[2] * r[2]) + g2[3] * r[3]
            e = f64(8.0) * w3
            c[0] = c[0] + (w4 * (g2[1] - g1[2]) - e * (d2 * r[1] - d1 * r[2]))
            c[1] = c[1] + (w4 * (g0[2] - g2[0]) - e * (d0 * r[2] - d2 * r[0]))
            c[2] = c[2] + (w4 * (g1[0] - g0[1]) - e * (d1 * r[0] - d0 * r[1]))
        return ti.Vector([f64(scale) * c[0], f64(scale) * c[1], f64(scale) * c[2]], f64)

    return flow


def numpy_flow(
    seed: int, amplitude: float, length_scale: float, time_scale: float
) -> "Callable[[np.ndarray, float], np.ndarray]":
    """``u(x, t)`` over numpy arrays: ``flow(x (n, 3), t) -> (n, 3)``,
    float64, the same operations as motes (numpy does not fuse them)."""
    import numpy as np

    key = np.uint64(turbulence_key(seed))
    mults = np.array(P, dtype=np.uint64)
    inv_l, tau, scale = 1.0 / length_scale, time_scale, amplitude / RMS_3D
    m1, m2 = np.uint64(M1), np.uint64(M2)
    table = np.array([[grad4(i, k) for k in range(4)] for i in range(32)])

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
        cell = np.floor(p + s[:, None])
        h = np.full(n, key)
        with np.errstate(over="ignore"):
            for k in range(4):
                h = h + cell[:, k].astype(np.int64).astype(np.uint64) * mults[k]
            tt = (((cell[:, 0] + cell[:, 1]) + cell[:, 2]) + cell[:, 3]) * UNSKEW
            r = p - (cell - tt[:, None])
            rank = np.zeros((n, 4), dtype=np.int64)
            for k in range(4):
                for j in range(4):
                    if j < k:
                        rank[:, k] += r[:, j] >= r[:, k]
                    elif j > k:
                        rank[:, k] += r[:, j] > r[:, k]
            c = np.zeros((n, 3))
            for step in range(5):
                if step > 0:
                    on = rank == step - 1
                    h = h + (mults[None, :] * on).sum(axis=1, dtype=np.uint64)
                    r = r + np.where(on, UNSKEW - 1.0, UNSKEW - 0.0)
                r0, r1, r2_, r3 = r[:, 0], r[:, 1], r[:, 2], r[:, 3]
                w = np.maximum(0.5 - ((((r0 * r0) + r1 * r1) + r2_ * r2_) + r3 * r3), 0.0)
                bits = mix64(h)
                w3 = w * w * w
                w4 = w * w * w * w
                g = [
                    table[((bits >> np.uint64(16 * f)) & np.uint64(0xFFFF)) >> np.uint64(11)]
                    for f in range(3)
                ]
                d = [((gf[:, 0] * r0 + gf[:, 1] * r1) + gf[:, 2] * r2_) + gf[:, 3] * r3 for gf in g]
                e = 8.0 * w3
                c[:, 0] += w4 * (g[2][:, 1] - g[1][:, 2]) - e * (d[2] * r1 - d[1] * r2_)
                c[:, 1] += w4 * (g[0][:, 2] - g[2][:, 0]) - e * (d[0] * r2_ - d[2] * r0)
                c[:, 2] += w4 * (g[1][:, 0] - g[0][:, 1]) - e * (d[1] * r0 - d[0] * r1)
        out: np.ndarray = scale * c
        return out

    return flow
