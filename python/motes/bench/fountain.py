"""The fountain: a living population in steady state, in motes and its peers.

A jet of particles born on a disc, falling under gravity and drag into a
ground plane where each dies on its third bounce, or of age. The scene, in
SI units (every implementation follows it):

- **Birth** (motes' rule, ``docs/architecture.md``): ``rate``
  particles/s from t = 0; the j-th (j = 1, 2, …) is born at
  ``t_j = j / rate``, so that a step ending at ``t1`` makes the births
  ``j ≤ ⌊rate · t1⌋`` not made yet. Position uniform on the disc of radius
  ``disc_radius`` about ``center`` in the plane y = 0.1; velocity
  ``speed`` (uniform in ``speed ± speed_spread``) in a direction uniform
  in the cone of half-angle ``cone`` about +y; mass ``mass``. Sub-step
  birth: born at ``t_j`` inside the step, a particle drifts ballistically
  over the rest of the step, ``x = x_b + τ v_b`` with ``τ = t1 − t_j``,
  keeps ``v_b``, and its age is ``τ``; the forces act on it from the next
  step on. Births come after the step's deaths.
- **Forces**: gravity ``g``, drag ``f = −k v`` and motes' turbulence
  ``f = k_t (u(x, t) − v)`` (``motes.Turbulence``: ``u`` the curl of seeded
  simplex noise, amplitude ``turb_amplitude``, length scale
  ``turb_length``, time scale ``turb_time``, seed ``turb_seed``; ported
  bit for bit in :mod:`motes.bench.curl`), evaluated at the step's start
  time ``t``; symplectic Euler with ``dt``.
- **Ground**: the plane y = 0 with motes' plane response (restitution
  ``restitution``, no friction); each impact that bounces counts (a
  resting contact does not), and the third kills at the end of the step.
- **Death**: of age (``lifetime``, the same for all), or on the third hit.
- **Steady state**: about ``rate × lifetime`` particles live at once
  (fewer: the third hit comes first for most). Each run starts from the
  state after ``warmup`` s and times ``steps`` steps; the work is the sum
  over the timed steps of the particles alive at each step's start.

The peers are written the two ways their documentation and users write a
changing population: **ring** — fixed-capacity arrays with an alive flag,
births written to the slots ``k mod capacity`` (every particle dies within
``lifetime``, so a slot is free again by the time it comes round), one
launch over the whole capacity per step; **compact** — live particles kept
contiguous, the step writes a keep flag, and survivors are moved down
(Warp: an exclusive scan, ``warp.utils.array_scan``, then a scatter;
Taichi: an atomic counter, which does not keep the order), births
appended at the end.

Warp has a third way to make the flow, its built-in ``wp.curlnoise``
(the curl of Perlin noise, float32), scaled to the same amplitude: the
``*-curlnoise`` variants (the same statistics, not the same field). Taichi
runs without fast math (``ti.init(fast_math=False)``) so that the port of
the noise is exact; the ``*-fast`` variants turn it on, as Taichi's default.

Random numbers differ between implementations (each uses its own
generator), so they agree in distribution, not bit for bit: the check
compares the number alive and the mean and spread of the positions.
"""

# no `from __future__ import annotations`: Warp reads the kernels' annotations,
# which name the float types of the closure

import math
from typing import Any

import numpy as np

from motes.bench.scenes import SEED, Case


def fountain(dtype: str, rate: float = 5.1e5, steps: int = 24) -> Case:
    """The fountain at ``rate`` births/s (5.1e5: about a million live)."""
    dt = 1.0 / 240.0
    lifetime = 2.0
    return Case(
        "fountain",
        dtype,
        int(rate * lifetime),
        steps,
        dt,
        params=dict(
            rate=rate,
            lifetime=lifetime,
            center=(0.0, 0.1, 0.0),
            disc_radius=0.05,
            cone=math.radians(20.0),
            speed=6.0,
            speed_spread=0.5,
            mass=1.0,
            g=(0.0, -9.81, 0.0),
            k=0.1,
            # turbulence: eddies of 0.5 m changing over 1 s, flow of RMS
            # 1 m/s per component, k_t / m = 0.05 /s (a light pull)
            turb_amplitude=1.0,
            turb_length=0.5,
            turb_time=1.0,
            turb_k=0.05,
            turb_seed=7,
            restitution=0.3,
            kill_hits=3,
            warmup=2.5,
            # the warm-up to the steady state in steps of 25 ms (every
            # implementation the same): 100 steps instead of 600
            warmup_dt=0.025,
            seed=SEED,
        ),
        work=0.0,  # counted per run: particles alive at each timed step
        tolerance=0.02,  # relative, on the count and the moments
    )


def births(rate: float, born: int, t1: float) -> tuple[int, int]:
    """motes' rule: the first new birth index and the count of the births
    due by ``t1`` (the j-th at ``j / rate``, j = 1, 2, …) beyond the
    ``born`` already made."""
    due = math.floor(rate * t1) if t1 > 0 else 0
    return born + 1, max(due - born, 0)


def capacity(case: Case) -> int:
    """The peers' fixed capacity: every particle alive at once (a particle
    dies at the end of the step in which its age reaches the lifetime)."""
    p = case.params
    return int(math.ceil(p["rate"] * (p["lifetime"] + 2 * max(case.dt, p["warmup_dt"])))) + 2


def check(case: Case, final: dict[str, np.ndarray]) -> str:
    """Whether every implementation's live particles agree with motes' in
    distribution (random numbers differ between tools): the count within
    ``case.tolerance`` (relative); each component of the mean position within
    five standard errors plus ``case.tolerance`` × its spread; each spread
    within five standard errors plus ``case.tolerance`` (relative)."""
    ref = summary(final["motes"])
    bad = []
    for name, x in final.items():
        if name.split(" ")[0] == "motes":
            continue
        got = summary(x)
        n, sd = min(ref[0], got[0]), ref[4:]
        if not np.all(np.isfinite(got)) or n < 2:
            bad.append(f"{name} differs: {got[0]:.0f} live or not finite")
            continue
        se_mean = sd * math.sqrt(2.0 / n)
        se_sd = sd / math.sqrt(n)
        count = abs(got[0] / ref[0] - 1.0)
        dmean = np.abs(got[1:4] - ref[1:4])
        dsd = np.abs(got[4:] - ref[4:])
        if count > case.tolerance + 5.0 / math.sqrt(n):
            bad.append(f"{name} differs: {got[0]:.0f} live against {ref[0]:.0f}")
        elif np.any(dmean > 5 * se_mean + case.tolerance * sd):
            bad.append(f"{name} differs: mean position off by {dmean.max():.2e} m")
        elif np.any(dsd > 5 * se_sd + case.tolerance * sd):
            bad.append(f"{name} differs: spread off by {dsd.max():.2e} m")
    return "same statistics" if not bad else "; ".join(bad)


def summary(x: np.ndarray) -> np.ndarray:
    """What the check compares: the count, the mean and standard deviation
    of the positions (m)."""
    x = np.asarray(x, dtype=np.float64)
    return np.concatenate([[len(x)], x.mean(axis=0), x.std(axis=0)])


class _Clock:
    """The step loop every implementation shares: the time by repeated
    addition, and the births of each step."""

    def __init__(self, case: Case) -> None:
        self.case = case
        self.t = 0.0
        self.k = 0  # births so far

    def next_births(self, dt: float) -> tuple[int, int, float]:
        """Advances the clock by a step of ``dt``: (first index, count,
        step's end)."""
        self.t += dt
        first, count = births(self.case.params["rate"], self.k, self.t)
        self.k = first + count - 1
        return first, count, self.t


# --- NVIDIA Warp -------------------------------------------------------------

_wp: Any = None
_WK: dict[tuple[str, str], dict[str, Any]] = {}


def _warp(case: Case, noise: str) -> tuple[Any, dict[str, Any]]:
    """Warp, and the fountain's kernels for the case's float type and the
    flow ``noise`` ("motes": the exact port; "curlnoise": ``wp.curlnoise``)."""
    global _wp
    if _wp is None:
        import warp as wp

        from motes.bench.peer_warp import quiet

        quiet(wp)
        wp.init()
        _wp = wp
    key = (case.dtype, noise)
    if key not in _WK:
        _WK[key] = _warp_kernels(_wp, case, noise)
    return _wp, _WK[key]


def _warp_kernels(wp: Any, case: Case, noise: str) -> dict[str, Any]:
    """The kernels, typed for the case's float type (a closure per float
    type, as Warp's documentation makes kernels of a type chosen at run
    time), with the flow ``noise``."""
    from motes.bench import curl

    p = case.params
    real = wp.float32 if case.dtype == "float32" else wp.float64
    vec = wp.vec3f if case.dtype == "float32" else wp.vec3d
    zero, one, two, three = real(0.0), real(1.0), real(2.0), real(3.0)
    tau_max = real(6.283185307179586)
    kt = real(p["turb_k"])
    turb = (p["turb_seed"], p["turb_amplitude"], p["turb_length"], p["turb_time"])

    if noise == "motes":
        flow64 = curl.warp_flow(wp, *turb)

        @wp.func
        def air(xi: vec, t: wp.float64):
            u = flow64(wp.vec3d(wp.float64(xi[0]), wp.float64(xi[1]), wp.float64(xi[2])), t)
            return vec(real(u[0]), real(u[1]), real(u[2]))

    else:
        flow32 = curl.warp_curlnoise_flow(wp, *turb)

        @wp.func
        def air(xi: vec, t: wp.float64):
            u = flow32(
                wp.vec3f(wp.float32(xi[0]), wp.float32(xi[1]), wp.float32(xi[2])), wp.float32(t)
            )
            return vec(real(u[0]), real(u[1]), real(u[2]))

    @wp.func
    def advance(
        xi: vec,
        vi: vec,
        hits: int,
        g: vec,
        k: real,
        w: real,
        m: real,
        dt: real,
        kr: real,
        t: wp.float64,
    ):
        ey = vec(zero, one, zero)
        a = (m * g - k * vi + kt * (air(xi, t) - vi)) * w
        vi = vi + dt * a
        xi = xi + dt * vi
        d = xi[1]
        vn = vi[1]
        if d < zero and vn < zero:
            press = wp.max(-a[1], zero)
            depth = wp.max(-d, zero)
            approach = wp.sqrt(wp.max(vn * vn - two * press * depth, zero))
            vn_new = kr * approach
            if approach <= three * dt * press:
                vn_new = zero  # a resting contact: no impact
            else:
                hits = hits + 1
            vi = vi + (vn_new - vn) * ey
        if d < zero:
            xi = xi - d * ey
        return xi, vi, hits

    @wp.func
    def born(
        kidx: int,
        seed: int,
        rate: wp.float64,
        t_end: wp.float64,
        center: vec,
        radius: real,
        cos_cone: real,
        speed: real,
        spread: real,
    ):
        state = wp.rand_init(seed, kidx)
        r = radius * wp.sqrt(real(wp.randf(state)))
        th = tau_max * real(wp.randf(state))
        xi = center + vec(r * wp.cos(th), zero, r * wp.sin(th))
        c = one - (one - cos_cone) * real(wp.randf(state))
        s = wp.sqrt(wp.max(one - c * c, zero))
        ph = tau_max * real(wp.randf(state))
        sp = speed + spread * (two * real(wp.randf(state)) - one)
        vi = sp * vec(s * wp.cos(ph), c, s * wp.sin(ph))
        tau = real(t_end - wp.float64(kidx) / rate)
        xi = xi + tau * vi  # the rest of the step, ballistically
        return xi, vi, tau

    @wp.kernel
    def ring_step(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        age: wp.array(dtype=real),
        hits: wp.array(dtype=int),
        alive: wp.array(dtype=int),
        g: vec,
        k: real,
        w: real,
        m: real,
        dt: real,
        kr: real,
        lifetime: real,
        kill_hits: int,
        t: wp.float64,
    ):
        i = wp.tid()
        if alive[i] == 0:
            return
        xi, vi, h = advance(x[i], v[i], hits[i], g, k, w, m, dt, kr, t)
        a = age[i] + dt
        x[i] = xi
        v[i] = vi
        age[i] = a
        hits[i] = h
        if a >= lifetime or h >= kill_hits:
            alive[i] = 0

    @wp.kernel
    def ring_emit(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        age: wp.array(dtype=real),
        hits: wp.array(dtype=int),
        alive: wp.array(dtype=int),
        first: int,
        capacity: int,
        seed: int,
        rate: wp.float64,
        t_end: wp.float64,
        center: vec,
        radius: real,
        cos_cone: real,
        speed: real,
        spread: real,
    ):
        j = wp.tid()
        kidx = first + j
        slot = kidx % capacity
        xi, vi, tau = born(kidx, seed, rate, t_end, center, radius, cos_cone, speed, spread)
        x[slot] = xi
        v[slot] = vi
        age[slot] = tau
        hits[slot] = 0
        alive[slot] = 1

    @wp.kernel
    def compact_step(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        age: wp.array(dtype=real),
        hits: wp.array(dtype=int),
        keep: wp.array(dtype=int),
        g: vec,
        k: real,
        w: real,
        m: real,
        dt: real,
        kr: real,
        lifetime: real,
        kill_hits: int,
        t: wp.float64,
    ):
        i = wp.tid()
        xi, vi, h = advance(x[i], v[i], hits[i], g, k, w, m, dt, kr, t)
        a = age[i] + dt
        x[i] = xi
        v[i] = vi
        age[i] = a
        hits[i] = h
        keep[i] = 1
        if a >= lifetime or h >= kill_hits:
            keep[i] = 0

    @wp.kernel
    def compact_scatter(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        age: wp.array(dtype=real),
        hits: wp.array(dtype=int),
        keep: wp.array(dtype=int),
        offset: wp.array(dtype=int),
        x2: wp.array(dtype=vec),
        v2: wp.array(dtype=vec),
        age2: wp.array(dtype=real),
        hits2: wp.array(dtype=int),
    ):
        i = wp.tid()
        if keep[i] == 1:
            o = offset[i]
            x2[o] = x[i]
            v2[o] = v[i]
            age2[o] = age[i]
            hits2[o] = hits[i]

    @wp.kernel
    def compact_emit(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        age: wp.array(dtype=real),
        hits: wp.array(dtype=int),
        start: int,
        first: int,
        seed: int,
        rate: wp.float64,
        t_end: wp.float64,
        center: vec,
        radius: real,
        cos_cone: real,
        speed: real,
        spread: real,
    ):
        j = wp.tid()
        xi, vi, tau = born(first + j, seed, rate, t_end, center, radius, cos_cone, speed, spread)
        x[start + j] = xi
        v[start + j] = vi
        age[start + j] = tau
        hits[start + j] = 0

    return dict(
        ring_step=ring_step,
        ring_emit=ring_emit,
        compact_step=compact_step,
        compact_scatter=compact_scatter,
        compact_emit=compact_emit,
    )


class _Peer:
    """What every peer variant's runner shares: the warm-up to the steady
    state, kept so that every run starts from it, and the timed run, which
    counts the particles alive at the start of each step."""

    case: Case
    work: float
    warmed: tuple[Any, ...] | None

    def step(self, dt: float | None = None) -> None:
        """One step of ``dt`` (the case's by default), then its births."""
        raise NotImplementedError

    def save(self) -> tuple[Any, ...]:
        """A copy of the state."""
        raise NotImplementedError

    def live(self) -> int:
        """Particles alive now."""
        raise NotImplementedError

    def sync(self) -> None:
        """Waits for the launched work to end."""
        raise NotImplementedError

    def warm(self) -> None:
        """Runs to the steady state once and keeps it, so every run starts
        from the same state."""
        p = self.case.params
        for _ in range(round(p["warmup"] / p["warmup_dt"])):
            self.step(p["warmup_dt"])
        self.warmed = self.save()

    def run(self) -> None:
        self.work = 0.0
        for _ in range(self.case.steps):
            self.work += self.live()
            self.step()
        self.sync()


class _WarpBase(_Peer):
    """What the Warp variants share: the typed constants and the births."""

    noise = "motes"

    def __init__(self, case: Case) -> None:
        wp, self.kernels = _warp(case, self.noise)
        self.wp, self.case = wp, case
        p = case.params
        self.real = wp.float32 if case.dtype == "float32" else wp.float64
        self.vec = wp.vec3f if case.dtype == "float32" else wp.vec3d
        r, vec = self.real, self.vec
        self.physics = (
            vec(*p["g"]),
            r(p["k"]),
            r(1.0 / p["mass"]),
            r(p["mass"]),
            r(case.dt),
            r(p["restitution"]),
            r(p["lifetime"]),
            int(p["kill_hits"]),
        )
        self.source = (
            vec(*p["center"]),
            r(p["disc_radius"]),
            r(math.cos(p["cone"])),
            r(p["speed"]),
            r(p["speed_spread"]),
        )
        warm = list(self.physics)
        warm[4] = r(p["warmup_dt"])
        self.physics_warm = tuple(warm)
        self.capacity = capacity(case)
        self.work = 0.0
        self.warmed: tuple[Any, ...] | None = None

    def sync(self) -> None:
        self.wp.synchronize()


class WarpRing(_WarpBase):
    """Fixed capacity, an alive flag, one launch over the capacity a step."""

    variant = "ring"

    def __init__(self, case: Case) -> None:
        super().__init__(case)
        wp, n = self.wp, self.capacity
        self.x = wp.zeros(n, dtype=self.vec)
        self.v = wp.zeros(n, dtype=self.vec)
        self.age = wp.zeros(n, dtype=self.real)
        self.hits = wp.zeros(n, dtype=int)
        self.alive = wp.zeros(n, dtype=int)
        self.clock = _Clock(case)
        self.warm()

    def step(self, dt: float | None = None) -> None:
        wp, p = self.wp, self.case.params
        physics = self.physics if dt is None else self.physics_warm
        arrays = (self.x, self.v, self.age, self.hits, self.alive)
        wp.launch(
            self.kernels["ring_step"],
            dim=self.capacity,
            inputs=[*arrays, *physics, self.clock.t],
        )
        first, count, t_end = self.clock.next_births(dt or self.case.dt)
        if count:
            wp.launch(
                self.kernels["ring_emit"],
                dim=count,
                inputs=[*arrays, first, self.capacity, p["seed"], p["rate"], t_end, *self.source],
            )

    def live(self) -> int:
        # counted outside the timing would be fairer; one pass over an int
        # array is what a user reading the count pays
        return int(self.alive.numpy().sum())

    def save(self) -> tuple[Any, ...]:
        arrays = (self.x, self.v, self.age, self.hits, self.alive)
        return (*(a.numpy().copy() for a in arrays), self.clock.t, self.clock.k)

    def reset(self) -> None:
        assert self.warmed is not None
        *arrays, t, k = self.warmed
        for dst, src in zip((self.x, self.v, self.age, self.hits, self.alive), arrays, strict=True):
            dst.assign(src)
        self.clock.t, self.clock.k = t, k

    def positions(self) -> np.ndarray:
        return np.asarray(self.x.numpy()[self.alive.numpy() == 1], dtype=np.float64)


class WarpCompact(_WarpBase):
    """Live particles contiguous: keep flags, an exclusive scan, a scatter."""

    variant = "compact"

    def __init__(self, case: Case) -> None:
        super().__init__(case)
        wp, n = self.wp, self.capacity
        self.bufs = [
            (
                wp.zeros(n, dtype=self.vec),
                wp.zeros(n, dtype=self.vec),
                wp.zeros(n, dtype=self.real),
                wp.zeros(n, dtype=int),
            )
            for _ in range(2)
        ]
        self.keep = wp.zeros(n, dtype=int)
        self.offset = wp.zeros(n, dtype=int)
        self.n = 0
        self.clock = _Clock(case)
        self.warm()

    def step(self, dt: float | None = None) -> None:
        wp, p = self.wp, self.case.params
        physics = self.physics if dt is None else self.physics_warm
        cur, nxt = self.bufs
        n = self.n
        if n:
            wp.launch(
                self.kernels["compact_step"],
                dim=n,
                inputs=[*cur, self.keep, *physics, self.clock.t],
            )
            wp.utils.array_scan(self.keep[:n], self.offset[:n], inclusive=False)
            wp.launch(
                self.kernels["compact_scatter"], dim=n, inputs=[*cur, self.keep, self.offset, *nxt]
            )
            last = self.offset[n - 1 : n].numpy()[0] + self.keep[n - 1 : n].numpy()[0]
            self.bufs = [nxt, cur]
            n = int(last)
        first, count, t_end = self.clock.next_births(dt or self.case.dt)
        if count:
            wp.launch(
                self.kernels["compact_emit"],
                dim=count,
                inputs=[*self.bufs[0], n, first, p["seed"], p["rate"], t_end, *self.source],
            )
        self.n = n + count

    def live(self) -> int:
        return self.n

    def save(self) -> tuple[Any, ...]:
        return (
            *(a.numpy()[: self.n].copy() for a in self.bufs[0]),
            self.n,
            self.clock.t,
            self.clock.k,
        )

    def reset(self) -> None:
        assert self.warmed is not None
        *arrays, n, t, k = self.warmed
        for dst, src in zip(self.bufs[0], arrays, strict=True):
            dst[:n].assign(src)
        self.n, self.clock.t, self.clock.k = n, t, k

    def positions(self) -> np.ndarray:
        return np.asarray(self.bufs[0][0].numpy()[: self.n], dtype=np.float64)


class WarpRingCurlnoise(WarpRing):
    """The ring, with the flow from Warp's built-in ``wp.curlnoise``."""

    variant = "ring-curlnoise"
    noise = "curlnoise"


class WarpCompactCurlnoise(WarpCompact):
    """Compaction, with the flow from Warp's built-in ``wp.curlnoise``."""

    variant = "compact-curlnoise"
    noise = "curlnoise"


WARP_VARIANTS: tuple[type, ...] = (WarpRing, WarpCompact, WarpRingCurlnoise, WarpCompactCurlnoise)


# --- Taichi ------------------------------------------------------------------

_ti: Any = None


def _taichi(dtype: str, fast_math: bool, threads: int | None) -> Any:
    """Taichi on the CPU, initialised once per process for ``dtype``
    (its default float type is what untyped temporaries compute in)."""
    global _ti
    if _ti is None:
        import taichi as ti

        fp = ti.f64 if dtype == "float64" else ti.f32
        more = {} if threads is None else {"cpu_max_num_threads": threads}
        ti.init(arch=ti.cpu, log_level=ti.ERROR, default_fp=fp, fast_math=fast_math, **more)
        _ti = ti
    return _ti


class _TaichiBase(_Peer):
    """Fields of the capacity, the physics as kernel-time constants, and
    ``ti.random`` (Taichi's per-thread generator) for births."""

    fast_math = False  # exact noise; the *-fast variants turn it on

    def __init__(self, case: Case) -> None:
        ti = _taichi(case.dtype, self.fast_math, case.threads)
        self.ti, self.case = ti, case
        self.capacity = capacity(case)
        self.real = ti.f32 if case.dtype == "float32" else ti.f64
        self.work = 0.0
        self.clock = _Clock(case)
        self.warmed: tuple[Any, ...] | None = None

    def fields(self) -> tuple[Any, Any, Any, Any]:
        ti, n = self.ti, self.capacity
        return (
            ti.Vector.field(3, self.real, n),
            ti.Vector.field(3, self.real, n),
            ti.field(self.real, n),
            ti.field(ti.i32, n),
        )

    def physics(self) -> tuple[Any, Any]:
        """``advance`` and ``born`` as Taichi functions with the scene's
        constants folded in."""
        from motes.bench import curl

        ti, p, real = self.ti, self.case.params, self.real
        gy, k, w, m = p["g"][1], p["k"], 1.0 / p["mass"], p["mass"]
        kt = p["turb_k"]
        flow = curl.taichi_flow(
            ti, p["turb_seed"], p["turb_amplitude"], p["turb_length"], p["turb_time"]
        )
        kr = p["restitution"]
        cx, cy, cz = p["center"]
        radius, cos_cone = p["disc_radius"], math.cos(p["cone"])
        speed, spread, rate = p["speed"], p["speed_spread"], p["rate"]

        @ti.func
        def advance(xi, vi, hits, t: ti.f64, dt):
            u = ti.cast(flow(ti.cast(xi, ti.f64), t), real)
            a = (m * ti.Vector([0.0, gy, 0.0], real) - k * vi + kt * (u - vi)) * w
            vi += dt * a
            xi += dt * vi
            d, vn = xi[1], vi[1]
            if d < 0 and vn < 0:
                press = ti.max(-a[1], 0.0)
                depth = ti.max(-d, 0.0)
                approach = ti.sqrt(ti.max(vn * vn - 2.0 * press * depth, 0.0))
                vn_new = kr * approach
                if approach <= 3.0 * dt * press:
                    vn_new = 0.0  # a resting contact: no impact
                else:
                    hits += 1
                vi[1] = vn_new
            if d < 0:
                xi[1] = xi[1] - d
            return xi, vi, hits

        @ti.func
        def born(kidx: ti.i64, t_end: ti.f64):
            r = radius * ti.sqrt(ti.random(real))
            th = 6.283185307179586 * ti.random(real)
            xi = ti.Vector([cx + r * ti.cos(th), cy, cz + r * ti.sin(th)], real)
            c = 1.0 - (1.0 - cos_cone) * ti.random(real)
            s = ti.sqrt(ti.max(1.0 - c * c, 0.0))
            ph = 6.283185307179586 * ti.random(real)
            sp = speed + spread * (2.0 * ti.random(real) - 1.0)
            vi = sp * ti.Vector([s * ti.cos(ph), c, s * ti.sin(ph)], real)
            tau = ti.cast(t_end - ti.cast(kidx, ti.f64) / rate, real)
            xi += tau * vi  # the rest of the step, ballistically
            return xi, vi, tau

        return advance, born

    def sync(self) -> None:
        self.ti.sync()


class TaichiRing(_TaichiBase):
    """Fixed capacity, an alive flag, one parallel loop over the capacity."""

    variant = "ring"

    def __init__(self, case: Case) -> None:
        super().__init__(case)
        ti, cap = self.ti, self.capacity
        self.x, self.v, self.age, self.hits = self.fields()
        self.alive = ti.field(ti.i32, cap)
        self.count = ti.field(ti.i64, ())
        advance, born = self.physics()
        x, v, age, hits, alive = self.x, self.v, self.age, self.hits, self.alive
        lifetime, kill, real = case.params["lifetime"], case.params["kill_hits"], self.real

        @ti.kernel
        def step_kernel(t: ti.f64, dt64: ti.f64):
            dt = ti.cast(dt64, real)
            for i in range(cap):
                if alive[i]:
                    xi, vi, h = advance(x[i], v[i], hits[i], t, dt)
                    a = age[i] + dt
                    x[i], v[i], age[i], hits[i] = xi, vi, a, h
                    if a >= lifetime or h >= kill:
                        alive[i] = 0

        @ti.kernel
        def emit_kernel(first: ti.i64, count: ti.i32, t_end: ti.f64):
            for j in range(count):
                kidx = first + j
                slot = ti.cast(kidx % cap, ti.i32)
                xi, vi, tau = born(kidx, t_end)
                x[slot], v[slot], age[slot], hits[slot], alive[slot] = xi, vi, tau, 0, 1

        @ti.kernel
        def live_kernel() -> ti.i64:
            self_count = 0
            for i in range(cap):
                self_count += alive[i]
            return self_count

        self.step_kernel, self.emit_kernel, self.live_kernel = step_kernel, emit_kernel, live_kernel
        self.warm()

    def step(self, dt: float | None = None) -> None:
        dt = dt or self.case.dt
        self.step_kernel(self.clock.t, dt)
        first, count, t_end = self.clock.next_births(dt)
        if count:
            self.emit_kernel(first, count, t_end)

    def live(self) -> int:
        return int(self.live_kernel())

    def save(self) -> tuple[Any, ...]:
        arrays = (self.x, self.v, self.age, self.hits, self.alive)
        return (*(a.to_numpy() for a in arrays), self.clock.t, self.clock.k)

    def reset(self) -> None:
        assert self.warmed is not None
        *arrays, t, k = self.warmed
        for dst, src in zip((self.x, self.v, self.age, self.hits, self.alive), arrays, strict=True):
            dst.from_numpy(src)
        self.clock.t, self.clock.k = t, k

    def positions(self) -> np.ndarray:
        return np.asarray(self.x.to_numpy()[self.alive.to_numpy() == 1], dtype=np.float64)


class TaichiCompact(_TaichiBase):
    """Live particles contiguous: survivors claim their new slot with an
    atomic counter (in no fixed order), births appended."""

    variant = "compact"

    def __init__(self, case: Case) -> None:
        super().__init__(case)
        ti = self.ti
        self.bufs = [self.fields(), self.fields()]
        self.counter = ti.field(ti.i32, ())
        self.n = 0
        advance, born = self.physics()
        counter = self.counter
        lifetime, kill, real = case.params["lifetime"], case.params["kill_hits"], self.real

        @ti.kernel
        def step_kernel(
            t: ti.f64,
            dt64: ti.f64,
            n: ti.i32,
            x: ti.template(),
            v: ti.template(),
            age: ti.template(),
            hits: ti.template(),
            x2: ti.template(),
            v2: ti.template(),
            age2: ti.template(),
            hits2: ti.template(),
        ) -> ti.i32:
            counter[None] = 0
            dt = ti.cast(dt64, real)
            for i in range(n):
                xi, vi, h = advance(x[i], v[i], hits[i], t, dt)
                a = age[i] + dt
                if a < lifetime and h < kill:
                    o = ti.atomic_add(counter[None], 1)
                    x2[o], v2[o], age2[o], hits2[o] = xi, vi, a, h
            return counter[None]

        @ti.kernel
        def emit_kernel(
            start: ti.i32,
            first: ti.i64,
            count: ti.i32,
            t_end: ti.f64,
            x: ti.template(),
            v: ti.template(),
            age: ti.template(),
            hits: ti.template(),
        ):
            for j in range(count):
                xi, vi, tau = born(first + j, t_end)
                x[start + j], v[start + j], age[start + j], hits[start + j] = xi, vi, tau, 0

        self.step_kernel, self.emit_kernel = step_kernel, emit_kernel
        self.warm()

    def step(self, dt: float | None = None) -> None:
        dt = dt or self.case.dt
        cur, nxt = self.bufs
        n = int(self.step_kernel(self.clock.t, dt, self.n, *cur, *nxt)) if self.n else 0
        self.bufs = [nxt, cur]
        first, count, t_end = self.clock.next_births(dt)
        if count:
            self.emit_kernel(n, first, count, t_end, *self.bufs[0])
        self.n = n + count

    def live(self) -> int:
        return self.n

    def save(self) -> tuple[Any, ...]:
        return (
            *(a.to_numpy()[: self.n] for a in self.bufs[0]),
            self.n,
            self.clock.t,
            self.clock.k,
        )

    def reset(self) -> None:
        assert self.warmed is not None
        *arrays, n, t, k = self.warmed
        for dst, src in zip(self.bufs[0], arrays, strict=True):
            full = dst.to_numpy()
            full[:n] = src
            dst.from_numpy(full)
        self.n, self.clock.t, self.clock.k = n, t, k

    def positions(self) -> np.ndarray:
        return np.asarray(self.bufs[0][0].to_numpy()[: self.n], dtype=np.float64)


class TaichiRingFast(TaichiRing):
    """The ring with Taichi's default fast math (the noise then differs
    from motes' in the last bits)."""

    variant = "ring-fast"
    fast_math = True


class TaichiCompactFast(TaichiCompact):
    """Compaction with Taichi's default fast math."""

    variant = "compact-fast"
    fast_math = True


TAICHI_VARIANTS: tuple[type, ...] = (TaichiRing, TaichiCompact, TaichiRingFast, TaichiCompactFast)


# --- numpy -------------------------------------------------------------------


class NumpyFountain:
    """The fountain in numpy: live particles contiguous (a boolean mask
    keeps the survivors, births appended), ``numpy.random.default_rng``
    for births, the noise from :func:`motes.bench.curl.numpy_flow`."""

    variant = "compact"

    def __init__(self, case: Case) -> None:
        from motes.bench import curl

        self.case = case
        p = case.params
        self.dtype = np.dtype(case.dtype)
        self.flow = curl.numpy_flow(
            p["turb_seed"], p["turb_amplitude"], p["turb_length"], p["turb_time"]
        )
        self.rng = np.random.default_rng(p["seed"])
        z3 = np.zeros((0, 3), self.dtype)
        self.x, self.v = z3, z3.copy()
        self.age = np.zeros(0, self.dtype)
        self.hits = np.zeros(0, np.int64)
        self.clock = _Clock(case)
        self.work = 0.0
        for _ in range(round(p["warmup"] / p["warmup_dt"])):
            self.step(p["warmup_dt"])
        self.warmed = (self.x, self.v, self.age, self.hits, self.clock.t, self.clock.k)

    def step(self, dt_: float | None = None) -> None:
        p, dt = self.case.params, self.dtype.type(dt_ or self.case.dt)
        x, v = self.x, self.v
        r = self.dtype.type
        g = np.asarray(p["g"], self.dtype)
        u = self.flow(x, self.clock.t).astype(self.dtype)
        f = r(p["mass"]) * g - r(p["k"]) * v + r(p["turb_k"]) * (u - v)
        a = f * r(1.0 / p["mass"])
        v = v + dt * a
        x = x + dt * v
        d, vn = x[:, 1], v[:, 1]
        hit = (d < 0) & (vn < 0)
        press = np.maximum(-a[:, 1], 0)
        approach = np.sqrt(np.maximum(vn * vn - r(2) * press * np.maximum(-d, 0), 0))
        resting = approach <= r(3) * dt * press
        v[:, 1] = np.where(hit, np.where(resting, r(0), r(p["restitution"]) * approach), vn)
        x[:, 1] = np.where(d < 0, r(0), d)
        hits = self.hits + (hit & ~resting)
        age = self.age + dt
        keep = (age < r(p["lifetime"])) & (hits < p["kill_hits"])
        first, count, t1 = self.clock.next_births(float(dt_ or self.case.dt))
        bx, bv, tau = self.births(first, count, t1)
        self.x = np.concatenate([x[keep], bx])
        self.v = np.concatenate([v[keep], bv])
        self.age = np.concatenate([age[keep], tau])
        self.hits = np.concatenate([hits[keep], np.zeros(count, np.int64)])

    def births(self, first: int, count: int, t1: float) -> tuple[np.ndarray, ...]:
        p, rng = self.case.params, self.rng
        rr = p["disc_radius"] * np.sqrt(rng.random(count))
        th = 2 * np.pi * rng.random(count)
        x = np.asarray(p["center"]) + np.c_[rr * np.cos(th), np.zeros(count), rr * np.sin(th)]
        cz = 1 - (1 - math.cos(p["cone"])) * rng.random(count)
        s = np.sqrt(np.maximum(1 - cz * cz, 0))
        ph = 2 * np.pi * rng.random(count)
        sp = p["speed"] + p["speed_spread"] * (2 * rng.random(count) - 1)
        v = sp[:, None] * np.c_[s * np.cos(ph), cz, s * np.sin(ph)]
        tau = t1 - np.arange(first, first + count) / p["rate"]
        x = x + tau[:, None] * v
        return x.astype(self.dtype), v.astype(self.dtype), tau.astype(self.dtype)

    def reset(self) -> None:
        self.x, self.v, self.age, self.hits, self.clock.t, self.clock.k = self.warmed

    def live(self) -> int:
        return len(self.x)

    def run(self) -> None:
        self.work = 0.0
        for _ in range(self.case.steps):
            self.work += self.live()
            self.step()

    def positions(self) -> np.ndarray:
        return np.asarray(self.x, dtype=np.float64)


# --- motes -------------------------------------------------------------------


class MotesFountain:
    """The fountain in motes, through its public Python API: an emitter
    (rate, a disc source, a cone launch, a lifetime), gravity, drag,
    turbulence and a ground plane that kills on the third impact.

    motes is deterministic, so the work of a timed run (the particles alive
    at each step's start) is counted once, step by step, from the warmed
    state; the timed run then makes all its steps in one call."""

    variant = ""

    def __init__(self, case: Case) -> None:
        import motes

        self.case = case
        p = case.params
        ps = motes.ParticleSystem(dim=3, dtype=case.dtype)
        ps.seed = p["seed"]
        ps.add_emitter(
            motes.Emitter(
                rate=p["rate"],
                source="disc",
                position=p["center"],
                size=p["disc_radius"],
                normal=(0.0, 1.0, 0.0),
                direction=(0.0, 1.0, 0.0),
                cone=p["cone"],
                speed=p["speed"],
                speed_spread=p["speed_spread"],
                speed_distribution="uniform",
                mass=p["mass"],
                lifetime=p["lifetime"],
            )
        )
        ps.add_force(motes.Gravity(g=p["g"]))
        ps.add_force(motes.Drag(k=p["k"]))
        ps.add_force(
            motes.Turbulence(
                amplitude=p["turb_amplitude"],
                length_scale=p["turb_length"],
                time_scale=p["turb_time"],
                k=p["turb_k"],
                seed=p["turb_seed"],
            )
        )
        ps.add_collider(
            motes.Plane(
                point=(0.0, 0.0, 0.0),
                normal=(0.0, 1.0, 0.0),
                restitution=p["restitution"],
                kill_on_hit=p["kill_hits"],
            )
        )
        self.ps = ps
        ps.step(p["warmup_dt"], steps=round(p["warmup"] / p["warmup_dt"]))
        self.warmed = ps.state()
        self.work = 0.0
        for _ in range(case.steps):
            self.work += len(ps.positions)
            ps.step(case.dt)
        self.reset()

    def reset(self) -> None:
        self.ps.set_state(self.warmed)

    def run(self) -> None:
        self.ps.step(self.case.dt, steps=self.case.steps)

    def positions(self) -> np.ndarray:
        x: np.ndarray = self.ps.positions.astype(np.float64)
        return x


class MotesStatic:
    """What the fountain's step costs without its bookkeeping: the
    particles of the fountain's warmed state, with the same forces and
    plane, but no emitter, no ages and no kills, so that nothing is born
    and nothing dies (the count stays that of the warmed state). Its
    throughput against :class:`MotesFountain`'s gives the share of the
    step spent on emission and death."""

    variant = "static"

    def __init__(self, case: Case) -> None:
        import motes

        full = MotesFountain(case)
        full.reset()
        p = case.params
        ps = motes.ParticleSystem(dim=3, dtype=case.dtype)
        ps.add_particles(full.ps.positions, full.ps.velocities, masses=p["mass"])
        ps.time = full.ps.time
        for force in (
            motes.Gravity(g=p["g"]),
            motes.Drag(k=p["k"]),
            motes.Turbulence(
                amplitude=p["turb_amplitude"],
                length_scale=p["turb_length"],
                time_scale=p["turb_time"],
                k=p["turb_k"],
                seed=p["turb_seed"],
            ),
        ):
            ps.add_force(force)
        ps.add_collider(
            motes.Plane(point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), restitution=p["restitution"])
        )
        del full
        self.case, self.ps = case, ps
        self.warmed = ps.state()
        self.work = float(len(ps.positions)) * case.steps
        self.run()  # warm-up: threads, pages
        self.reset()

    def reset(self) -> None:
        self.ps.set_state(self.warmed)

    def run(self) -> None:
        self.ps.step(self.case.dt, steps=self.case.steps)

    def positions(self) -> np.ndarray:
        x: np.ndarray = self.ps.positions.astype(np.float64)
        return x


MOTES_VARIANTS: tuple[type, ...] = (MotesFountain, MotesStatic)
NUMPY_VARIANTS: tuple[type, ...] = (NumpyFountain,)
