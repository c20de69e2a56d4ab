"""The ``statue`` scene of ``motes bench``: rain on a closed triangle mesh.

- **The statue**: one closed, consistently oriented triangle mesh of two
  parts: a *head*, a cube-sphere (each face of a cube cut into ``k × k``
  cells along equal angles, two triangles a cell, every vertex pushed out
  along its direction) of radius 0.6 m about (0, 1.45, 0), displaced by a
  smooth function of the direction by up to ±15 %; and a *plinth*, the box
  [−0.55, 0.55] × [0, 0.7] × [−0.55, 0.55] m as 12 triangles, 6 cm below
  the head's lowest point. ``12 k² + 12`` triangles: ``k = 91`` gives
  99,384 (the scene), and :data:`SIZES` the same statue at about 1e3 to
  1e6 triangles (the scaling in the triangle count). Built from
  closed forms in numpy (no random numbers), so exactly reproducible;
  vertices shared by two faces of the cube are bitwise equal and welded.
- **Particles**: ``n`` uniform in [−0.9, 0.9] × [0.02, 2.3] × [−0.9, 0.9]
  m, those inside the statue (or within 10 µm of it) left out — the first
  ``n`` outside of a larger draw — falling at 3 m/s with N(0, 0.5) m/s on
  every component; mass 1 kg; gravity (0, −9.81, 0) m/s²; symplectic
  Euler, dt = 1 ms; the ground plane y = 0.
- **Response**: motes' bounce (restitution 0.5, friction 0.1 on the
  statue, restitution 0.5 and no friction on the ground; resting contact),
  the statue first, then the ground, each step.
- **Detection**: ``motes`` sweeps each step's segment against the mesh
  (continuous, the mesh's default); ``motes discrete`` tests where each
  step ends (the signed distance from the nearest point, its sign from
  the angle-weighted pseudo-normal). Their ratio is what continuous
  detection costs.

The peers are discrete, as their documentation writes mesh contact:
Warp queries a ``wp.Mesh`` (its BVH) with ``wp.mesh_query_point_sign_normal``
within ``REACH`` of the surface, once a step per particle (``warp``) or for
all the steps in one launch (``warp one-kernel``); Taichi has no mesh
query, so its variants bin the triangles into a uniform grid once (numpy)
and scan the triangles of a particle's cell in the kernel, signed by the
same pseudo-normals (``taichi grid``, and ``taichi grid-fast`` with fast
math). A particle found within ``REACH`` of the surface and closer than ε
responds as motes' does.

The checks: each peer ends where ``motes discrete`` does (the same
algorithm, written again): 99.9 % of the particles within the tolerance —
1e-9 m in float64, 1e-4 m in float32 and for Warp's float64 run (Warp's
meshes hold float32 points, so its nearest points are float32 whatever
the particles' type); threshold decisions (rest or bounce, a nearest
triangle among two at a rounding's distance) may go the other way for a
few. And the particles that end inside the statue by more than 1 µm,
counted for every implementation by a test independent of the engine: the
head is star-shaped about its centre and the cube-sphere's cells project
radially onto straight cells of the cube's faces, so the one triangle
that a point's direction crosses is found in closed form and the point
is inside when it lies behind that triangle's plane; the plinth and the
ground are closed forms. None for continuous detection.
"""

# no `from __future__ import annotations`: Warp reads the kernels' annotations,
# which name the float types of the closure

import math
from typing import Any

import numpy as np

from motes.bench.scenes import SEED, Case

#: Cells per cube edge of the head, for about 1e3, 1e4, 1e5 and 1e6 triangles.
SIZES: dict[str, int] = {"1e3": 9, "1e4": 29, "1e5": 91, "1e6": 289}
HEAD_CENTER = (0.0, 1.45, 0.0)
HEAD_RADIUS = 0.6
PLINTH_CENTER = (0.0, 0.35, 0.0)
PLINTH_HALF = (0.55, 0.35, 0.55)
#: How far from the surface the peers' queries look (m): past the deepest
#: a particle can go in one step (|v| dt < 6 mm here), so that one that
#: crossed the surface is found.
REACH = 0.01
EPSILON = 1e-9


def _grid(k: int) -> np.ndarray:
    """The gnomonic coordinates of the head's cells along one cube edge:
    equal angles, the ends exactly ±1."""
    u = np.tan(np.linspace(-1.0, 1.0, k + 1) * (math.pi / 4))
    u[0], u[-1] = -1.0, 1.0
    return u


def _displace(d: np.ndarray) -> np.ndarray:
    """The head's radius (m) along unit directions ``d`` (rows)."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    f = 0.1 * np.sin(4.0 * x + 0.5) * np.cos(3.0 * y) * np.sin(2.0 * z + 1.0)
    f += 0.05 * np.cos(6.0 * y)
    return HEAD_RADIUS * (1.0 + f)


def _faces() -> list[tuple[int, float, int, int]]:
    """The cube's faces: (axis, sign, the u axis, the v axis), u × v = axis."""
    return [(a, s, (a + 1) % 3, (a + 2) % 3) for a in range(3) for s in (1.0, -1.0)]


def statue_mesh(k: int = SIZES["1e5"]) -> tuple[np.ndarray, np.ndarray]:
    """The statue's vertices (m, float64) and triangles (int64, outward),
    welded: ``12 k² + 12`` triangles."""
    u = _grid(k)
    verts, tris = [], []
    base = 0
    for a, s, b, c in _faces():
        q = np.zeros((k + 1, k + 1, 3))
        q[..., a] = s
        q[..., b] = u[:, None]
        q[..., c] = u[None, :]
        rows = q.reshape(-1, 3)
        d = rows / np.sqrt(rows[:, 0] ** 2 + rows[:, 1] ** 2 + rows[:, 2] ** 2)[:, None]
        verts.append(np.asarray(HEAD_CENTER) + _displace(d)[:, None] * d)
        i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
        p00 = base + i * (k + 1) + j
        p10, p01, p11 = p00 + (k + 1), p00 + 1, p00 + k + 2
        if s > 0:
            t = [np.stack([p00, p10, p11], -1), np.stack([p00, p11, p01], -1)]
        else:
            t = [np.stack([p00, p11, p10], -1), np.stack([p00, p01, p11], -1)]
        tris.append(np.stack(t, axis=2).reshape(-1, 3))
        base += (k + 1) ** 2
    # the plinth: the unit cube's corners scaled, 12 outward triangles
    corner = np.array([[(i & 1), (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=float)
    verts.append(np.asarray(PLINTH_CENTER) + (2 * corner - 1) * PLINTH_HALF)
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    box = [[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads]
    tris.append(np.asarray(box) + base)
    v = np.concatenate(verts)
    every = np.concatenate(tris)
    # weld the head's seams (bitwise-equal vertices of two cube faces)
    v, inverse = np.unique(v, axis=0, return_inverse=True)
    return v, inverse.reshape(-1)[every].astype(np.int64)


def depth(x: np.ndarray, k: int = SIZES["1e5"]) -> np.ndarray:
    """How deep each point of ``x`` (m, rows) lies inside the statue or
    below the ground (m; negative outside): independent of the engine (see
    the module's docs). For the head, the distance behind the plane of the
    triangle its direction crosses."""
    x = np.asarray(x, dtype=np.float64)
    u = _grid(k)
    d = x - HEAD_CENTER
    a = np.argmax(np.abs(d), axis=1)
    rows = np.arange(len(x))
    da = d[rows, a]
    head = np.full(len(x), -np.inf)
    for axis, s, b, c in _faces():
        on = (a == axis) & (np.sign(da) == s)
        if not on.any():
            continue
        dd = d[on]
        # where the direction meets the cube's face: its cell, its triangle
        pu, pv = dd[:, b] / np.abs(dd[:, axis]), dd[:, c] / np.abs(dd[:, axis])
        i = np.clip(np.searchsorted(u, pu, side="right") - 1, 0, k - 1)
        j = np.clip(np.searchsorted(u, pv, side="right") - 1, 0, k - 1)
        # the cell's diagonal from (i, j) to (i + 1, j + 1): which side
        du, dv = u[i + 1] - u[i], u[j + 1] - u[j]
        below = (pu - u[i]) * dv >= (pv - u[j]) * du  # the (i+1, j) corner's side
        corners = np.stack(
            [
                np.c_[u[i], u[j]],
                np.where(below[:, None], np.c_[u[i + 1], u[j]], np.c_[u[i + 1], u[j + 1]]),
                np.where(below[:, None], np.c_[u[i + 1], u[j + 1]], np.c_[u[i], u[j + 1]]),
            ],
            axis=1,
        )
        q = np.zeros((len(dd), 3, 3))
        q[..., axis] = s
        q[..., b] = corners[..., 0]
        q[..., c] = corners[..., 1]
        flat = q.reshape(-1, 3)
        dirs = flat / np.sqrt(flat[:, 0] ** 2 + flat[:, 1] ** 2 + flat[:, 2] ** 2)[:, None]
        p = (np.asarray(HEAD_CENTER) + _displace(dirs)[:, None] * dirs).reshape(-1, 3, 3)
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        n /= np.linalg.norm(n, axis=1)[:, None]
        n *= np.sign(np.einsum("ij,ij->i", n, p[:, 0] - HEAD_CENTER))[:, None]  # outward
        head[on] = np.einsum("ij,ij->i", n, p[:, 0] - x[on])
    # the plinth (an axis-aligned box) and the ground
    plinth = np.min(np.asarray(PLINTH_HALF) - np.abs(x - PLINTH_CENTER), axis=1)
    out: np.ndarray = np.maximum(np.maximum(head, plinth), -x[:, 1])
    return out


def statue(dtype: str, n: int = 1_000_000, steps: int = 20, k: int = SIZES["1e5"]) -> Case:
    """The scene at ``n`` particles for ``steps`` steps, the head of ``k``
    cells per cube edge."""
    vertices, triangles = statue_mesh(k)
    rng = np.random.default_rng(SEED + 17)
    x = np.empty((0, 3))
    while len(x) < n:
        m = max(1000, int(1.5 * (n - len(x))))
        y = np.c_[rng.uniform(-0.9, 0.9, m), rng.uniform(0.02, 2.3, m), rng.uniform(-0.9, 0.9, m)]
        x = np.concatenate([x, y[depth(y, k) < -1e-5]])
    x = x[:n]
    v = rng.normal(0.0, 0.5, (n, 3)) + [0.0, -3.0, 0.0]
    return Case(
        "statue",
        dtype,
        n,
        steps,
        1e-3,
        params=dict(
            g=(0.0, -9.81, 0.0),
            mass=1.0,
            restitution=0.5,
            friction=0.1,
            ground_restitution=0.5,
            k=k,
            triangles=len(triangles),
        ),
        arrays=dict(x=x, v=v, vertices=vertices, triangles=triangles),
        work=float(n) * steps,
        tolerance=1e-4 if dtype == "float32" else 1e-9,
    )


def inside(case: Case, x: np.ndarray) -> int:
    """How many of the particles ``x`` lie inside the statue or below the
    ground by more than 1 µm."""
    return int((depth(x, case.params["k"]) > 1e-6).sum())


def check(case: Case, final: dict[str, np.ndarray]) -> str:
    """Every peer where ``motes discrete`` ended; none inside for ``motes``."""
    out, bad = [], []
    ref = final.get("motes discrete")
    for name, x in sorted(final.items()):
        k = inside(case, x)
        if name == "motes" and k:
            bad.append(f"motes: {k} particles end inside")
        if name != "motes":
            out.append(f"{name}: {k} inside")
        if ref is None or name.startswith("motes"):
            continue
        tol = case.tolerance
        if name.startswith("warp"):
            tol = max(tol, 1e-4)  # Warp's meshes are float32
        err = np.linalg.norm(x - ref, axis=1)
        q = float(np.quantile(err, 0.999))
        if q > tol or not np.all(np.isfinite(x)):
            bad.append(f"{name} differs from motes discrete by {q:.2e} m (99.9 %)")
    if bad:
        return "; ".join(bad)
    same = "; each peer where motes discrete ended" if ref is not None and len(final) > 2 else ""
    return "none inside" + (f" ({'; '.join(out)})" if out else "") + same


# --- motes -------------------------------------------------------------------


class MotesStatue:
    """The scene in motes with the mesh's continuous detection."""

    variant = ""
    detection = "continuous"

    def __init__(self, case: Case) -> None:
        import motes

        p, a = case.params, case.arrays
        ps = motes.ParticleSystem(dim=3, dtype=case.dtype)
        ps.add_particles(a["x"], a["v"], masses=p["mass"])
        ps.add_force(motes.Gravity(g=p["g"]))
        ps.add_collider(
            motes.TriangleMesh(
                vertices=a["vertices"],
                triangles=a["triangles"],
                restitution=p["restitution"],
                friction=p["friction"],
                detection=self.detection,
            )
        )
        ps.add_collider(
            motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=p["ground_restitution"])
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


class MotesStatueDiscrete(MotesStatue):
    """The same with the discrete test at the end of each step."""

    variant = "discrete"
    detection = "discrete"


MOTES_VARIANTS: tuple[type, ...] = (MotesStatue, MotesStatueDiscrete)


# --- Warp --------------------------------------------------------------------

_wp: Any = None
_WK: dict[str, Any] = {}


def _warp(dtype: str) -> tuple[Any, dict[str, Any]]:
    """Warp and the statue's kernels for ``dtype``."""
    global _wp
    if _wp is None:
        import warp as wp

        from motes.bench.peer_warp import quiet

        quiet(wp)
        wp.init()
        _wp = wp
    if dtype not in _WK:
        _WK[dtype] = _warp_kernels(_wp, dtype)
    return _wp, _WK[dtype]


def _warp_kernels(wp: Any, dtype: str) -> dict[str, Any]:
    """The step as a Warp function, typed for ``dtype`` (a closure per
    float type), and the two kernels that launch it."""
    real = wp.float32 if dtype == "float32" else wp.float64
    vec = wp.vec3f if dtype == "float32" else wp.vec3d
    zero, one, two, three = real(0.0), real(1.0), real(2.0), real(3.0)

    @wp.func
    def respond(vi: vec, n: vec, d: real, w_press: real, dt: real, kr: real, mu: real):
        """motes' bounce of a particle at signed distance d heading in."""
        vn = wp.dot(vi, n)
        if vn < zero:
            press = wp.max(w_press, zero)
            dep = wp.max(-d, zero)
            approach = wp.sqrt(wp.max(vn * vn - two * press * dep, zero))
            vn_new = kr * approach
            if approach <= three * dt * press:
                vn_new = zero
            dvn = vn_new - vn
            vt = vi - vn * n
            vt_len = wp.length(vt)
            keep = zero
            if vt_len > zero:
                keep = wp.max(one - mu * dvn / vt_len, zero)
            vi = keep * vt + vn_new * n
        return vi

    @wp.func
    def advance(
        xi: vec,
        vi: vec,
        mesh: wp.uint64,
        g: vec,
        dt: real,
        kr: real,
        mu: real,
        kg: real,
        eps: real,
        reach: wp.float32,
    ):
        vi = vi + dt * g
        xi = xi + dt * vi
        # the statue: the nearest point within reach, signed by pseudo-normals
        x32 = wp.vec3f(wp.float32(xi[0]), wp.float32(xi[1]), wp.float32(xi[2]))
        q = wp.mesh_query_point_sign_normal(mesh, x32, reach)
        if q.result:
            p32 = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
            p = vec(real(p32[0]), real(p32[1]), real(p32[2]))
            delta = xi - p
            dist = wp.length(delta)
            d = real(q.sign) * dist
            if d < eps:
                n = vec(zero, one, zero)
                if dist > zero:
                    n = (real(q.sign) / dist) * delta
                else:
                    n32 = wp.mesh_eval_face_normal(mesh, q.face)
                    n = vec(real(n32[0]), real(n32[1]), real(n32[2]))
                vi = respond(vi, n, d, -wp.dot(g, n), dt, kr, mu)
                if d < zero:
                    xi = xi - d * n
        # the ground
        d = xi[1]
        if d < eps:
            ey = vec(zero, one, zero)
            vi = respond(vi, ey, d, -g[1], dt, kg, zero)
            if d < zero:
                xi = xi - d * ey
        return xi, vi

    @wp.kernel
    def step(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        mesh: wp.uint64,
        g: vec,
        dt: real,
        kr: real,
        mu: real,
        kg: real,
        eps: real,
        reach: wp.float32,
    ):
        i = wp.tid()
        xi, vi = advance(x[i], v[i], mesh, g, dt, kr, mu, kg, eps, reach)
        x[i] = xi
        v[i] = vi

    @wp.kernel
    def run(
        x: wp.array(dtype=vec),
        v: wp.array(dtype=vec),
        mesh: wp.uint64,
        g: vec,
        dt: real,
        kr: real,
        mu: real,
        kg: real,
        eps: real,
        reach: wp.float32,
        steps: int,
    ):
        i = wp.tid()
        xi = vec(x[i])
        vi = vec(v[i])
        for _s in range(steps):
            xi, vi = advance(xi, vi, mesh, g, dt, kr, mu, kg, eps, reach)
        x[i] = xi
        v[i] = vi

    return dict(step=step, run=run)


class WarpStatue:
    """Warp: a ``wp.Mesh`` (its BVH, built once) queried in a kernel
    launched once a step."""

    variant = ""

    def __init__(self, case: Case) -> None:
        wp, self.kernels = _warp(case.dtype)
        self.wp, self.case = wp, case
        p, a = case.params, case.arrays
        real = wp.float32 if case.dtype == "float32" else wp.float64
        vec = wp.vec3f if case.dtype == "float32" else wp.vec3d
        self.mesh = wp.Mesh(
            points=wp.array(a["vertices"].astype(np.float32), dtype=wp.vec3f),
            indices=wp.array(a["triangles"].astype(np.int32).ravel(), dtype=wp.int32),
        )
        self.x = wp.zeros(case.n, dtype=vec)
        self.v = wp.zeros(case.n, dtype=vec)
        self.args = [
            self.mesh.id,
            vec(*p["g"]),
            real(case.dt),
            real(p["restitution"]),
            real(p["friction"]),
            real(p["ground_restitution"]),
            real(EPSILON),
            wp.float32(REACH),
        ]
        self.reset()
        self.run()  # compiles and warms up
        self.reset()

    def reset(self) -> None:
        self.x.assign(self.case.arrays["x"].astype(self.case.dtype))
        self.v.assign(self.case.arrays["v"].astype(self.case.dtype))
        self.wp.synchronize()

    def run(self) -> None:
        wp = self.wp
        for _ in range(self.case.steps):
            wp.launch(self.kernels["step"], dim=self.case.n, inputs=[self.x, self.v, *self.args])
        wp.synchronize()

    def positions(self) -> np.ndarray:
        return np.asarray(self.x.numpy(), dtype=np.float64)


class WarpStatueOneKernel(WarpStatue):
    """The same with every step in one launch (each particle loops over
    the steps): no launch per step, the state in registers."""

    variant = "one-kernel"

    def run(self) -> None:
        wp = self.wp
        wp.launch(
            self.kernels["run"],
            dim=self.case.n,
            inputs=[self.x, self.v, *self.args, self.case.steps],
        )
        wp.synchronize()


WARP_VARIANTS: tuple[type, ...] = (WarpStatue, WarpStatueOneKernel)


# --- Taichi ------------------------------------------------------------------


def pseudo_normals(v: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each triangle's unit normal, its edges' pseudo-normals (the mean of
    the two faces' normals; edge ``j`` from corner ``j`` to ``j + 1``) and
    its corners' angle-weighted pseudo-normals (Bærentzen and Aanæs 2005),
    for a closed mesh: ``(m, 3)``, ``(m, 3, 3)``, ``(m, 3, 3)``."""
    p = v[t]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    # the corners: the angle-weighted sums of the faces' normals
    vert = np.zeros_like(v)
    for j in range(3):
        e1 = p[:, (j + 1) % 3] - p[:, j]
        e2 = p[:, (j + 2) % 3] - p[:, j]
        e1 /= np.linalg.norm(e1, axis=1)[:, None]
        e2 /= np.linalg.norm(e2, axis=1)[:, None]
        angle = np.arccos(np.clip(np.einsum("ij,ij->i", e1, e2), -1.0, 1.0))
        np.add.at(vert, t[:, j], angle[:, None] * n)
    vert /= np.linalg.norm(vert, axis=1)[:, None]
    # the edges: the other face across each (its key: the sorted corners)
    m = len(t)
    a, b = t, np.roll(t, -1, axis=1)
    key = np.minimum(a, b) * len(v) + np.maximum(a, b)
    order = np.argsort(key.ravel(), kind="stable")
    pairs = order.reshape(-1, 2)  # a closed mesh: every edge twice
    other = np.empty(3 * m, dtype=np.int64)
    other[pairs[:, 0]] = pairs[:, 1] // 3
    other[pairs[:, 1]] = pairs[:, 0] // 3
    edge = n[:, None, :] + n[other.reshape(m, 3)]
    edge /= np.linalg.norm(edge, axis=2)[:, :, None]
    return n, edge, vert[t]


def triangle_grid(
    v: np.ndarray, t: np.ndarray, cell: float, reach: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A uniform grid of the triangles: each cell lists every triangle
    whose box, grown by ``reach``, overlaps it (so a cell's list holds
    every triangle within ``reach`` of any of its points). Returns the
    grid's origin and shape, each cell's start in the list (CSR, one more
    than the cells) and the list."""
    p = v[t]
    lo_all = p.min(axis=(0, 1)) - reach
    shape = np.floor((p.max(axis=(0, 1)) + reach - lo_all) / cell).astype(np.int64) + 1
    lo = np.floor((p.min(axis=1) - reach - lo_all) / cell).astype(np.int64)
    hi = np.floor((p.max(axis=1) + reach - lo_all) / cell).astype(np.int64)
    span = hi - lo + 1
    count = span.prod(axis=1)
    tri = np.repeat(np.arange(len(t)), count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    sz, sy = span[tri, 2], span[tri, 1]
    cz = lo[tri, 2] + k % sz
    cy = lo[tri, 1] + (k // sz) % sy
    cx = lo[tri, 0] + k // (sz * sy)
    cells = (cx * shape[1] + cy) * shape[2] + cz
    order = np.argsort(cells, kind="stable")
    start = np.searchsorted(cells[order], np.arange(shape.prod() + 1))
    return lo_all, shape, start.astype(np.int32), tri[order].astype(np.int32)


class TaichiStatue:
    """Taichi: the triangles binned in a uniform grid (numpy, once; cells
    of ``CELL``), each particle's cell scanned in the kernel for the
    nearest point within ``REACH``, one launch a step."""

    variant = "grid"
    fast_math = False
    CELL = 0.01

    def __init__(self, case: Case) -> None:
        from motes.bench.fountain import _taichi

        ti = _taichi(case.dtype, self.fast_math, case.threads)
        self.ti, self.case = ti, case
        p, a = case.params, case.arrays
        real = ti.f32 if case.dtype == "float32" else ti.f64
        v, t = a["vertices"], a["triangles"]
        n, edge_n, vert_n = pseudo_normals(v, t)
        origin, shape, start, items = triangle_grid(v, t, self.CELL, REACH)
        m = len(t)
        corners = ti.Vector.field(3, real, (m, 3))
        corners.from_numpy(v[t].astype(case.dtype))
        normals = ti.Vector.field(3, real, (m, 7))  # face, 3 edges, 3 corners
        normals.from_numpy(np.concatenate([n[:, None], edge_n, vert_n], axis=1).astype(case.dtype))
        cell_start = ti.field(ti.i32, len(start))
        cell_start.from_numpy(start)
        cell_items = ti.field(ti.i32, max(1, len(items)))
        cell_items.from_numpy(items if len(items) else np.zeros(1, np.int32))
        self.x = ti.Vector.field(3, real, case.n)
        self.v = ti.Vector.field(3, real, case.n)
        gx, gy, gz = (float(c) for c in p["g"])
        dt, kr, mu, kg = case.dt, p["restitution"], p["friction"], p["ground_restitution"]
        o0, o1, o2 = (float(c) for c in origin)
        s0, s1, s2 = (int(c) for c in shape)
        h, reach2, eps = self.CELL, REACH * REACH, EPSILON
        xf, vf = self.x, self.v

        @ti.func
        def respond(vi, nrm, d, press):
            vn = vi.dot(nrm)
            if vn < 0:
                pr = ti.max(press, 0.0)
                dep = ti.max(-d, 0.0)
                approach = ti.sqrt(ti.max(vn * vn - 2.0 * pr * dep, 0.0))
                vn_new = kr * approach
                if approach <= 3.0 * dt * pr:
                    vn_new = 0.0
                dvn = vn_new - vn
                vt = vi - vn * nrm
                vt_len = vt.norm()
                keep = 0.0
                if vt_len > 0:
                    keep = ti.max(1.0 - mu * dvn / vt_len, 0.0)
                vi = keep * vt + vn_new * nrm
            return vi

        @ti.func
        def closest(k, xi):
            """Ericson's closest point of triangle k to xi and the
            pseudo-normal of its feature."""
            a_, b_, c_ = corners[k, 0], corners[k, 1], corners[k, 2]
            ab, ac, ap = b_ - a_, c_ - a_, xi - a_
            d1, d2 = ab.dot(ap), ac.dot(ap)
            bp = xi - b_
            d3, d4 = ab.dot(bp), ac.dot(bp)
            cp = xi - c_
            d5, d6 = ab.dot(cp), ac.dot(cp)
            vc = d1 * d4 - d3 * d2
            vb = d5 * d2 - d1 * d6
            va = d3 * d6 - d5 * d4
            pt = a_
            feat = 4  # corner 0
            if d1 <= 0 and d2 <= 0:
                pt, feat = a_, 4
            elif d3 >= 0 and d4 <= d3:
                pt, feat = b_, 5
            elif vc <= 0 and d1 >= 0 and d3 <= 0:
                pt, feat = a_ + d1 / (d1 - d3) * ab, 1
            elif d6 >= 0 and d5 <= d6:
                pt, feat = c_, 6
            elif vb <= 0 and d2 >= 0 and d6 <= 0:
                pt, feat = a_ + d2 / (d2 - d6) * ac, 3
            elif va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
                pt, feat = b_ + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c_ - b_), 2
            else:
                denom = 1.0 / (va + vb + vc)
                pt, feat = a_ + (vb * denom) * ab + (vc * denom) * ac, 0
            return pt, normals[k, feat]

        @ti.kernel
        def step():
            for i in xf:
                vi = vf[i] + dt * ti.Vector([gx, gy, gz], real)
                xi = xf[i] + dt * vi
                cx = ti.floor((xi[0] - o0) / h, ti.i32)
                cy = ti.floor((xi[1] - o1) / h, ti.i32)
                cz = ti.floor((xi[2] - o2) / h, ti.i32)
                if cx >= 0 and cx < s0 and cy >= 0 and cy < s1 and cz >= 0 and cz < s2:
                    c = (cx * s1 + cy) * s2 + cz
                    best = ti.cast(reach2, real)
                    bp = xi
                    bn = ti.Vector([0.0, 1.0, 0.0], real)
                    found = 0
                    for j in range(cell_start[c], cell_start[c + 1]):
                        pt, pn = closest(cell_items[j], xi)
                        dd = (xi - pt).dot(xi - pt)
                        if dd < best:
                            best, bp, bn, found = dd, pt, pn, 1
                    if found:
                        delta = xi - bp
                        dist = ti.sqrt(best)
                        sign = 1.0
                        if delta.dot(bn) < 0:
                            sign = -1.0
                        d = sign * dist
                        if d < eps:
                            nrm = bn
                            if dist > 0:
                                nrm = (sign / dist) * delta
                            vi = respond(vi, nrm, d, -(gx * nrm[0] + gy * nrm[1] + gz * nrm[2]))
                            if d < 0:
                                xi = xi - d * nrm
                d = xi[1]
                if d < eps:
                    ey = ti.Vector([0.0, 1.0, 0.0], real)
                    vn = vi[1]
                    if vn < 0:
                        pr = ti.max(-gy, 0.0)
                        dep = ti.max(-d, 0.0)
                        approach = ti.sqrt(ti.max(vn * vn - 2.0 * pr * dep, 0.0))
                        vn_new = kg * approach
                        if approach <= 3.0 * dt * pr:
                            vn_new = 0.0
                        vi[1] = vn_new
                    if d < 0:
                        xi = xi - d * ey
                xf[i] = xi
                vf[i] = vi

        self.step = step
        self.reset()
        self.step()  # compiles
        self.reset()

    def reset(self) -> None:
        self.x.from_numpy(self.case.arrays["x"].astype(self.case.dtype))
        self.v.from_numpy(self.case.arrays["v"].astype(self.case.dtype))
        self.ti.sync()

    def run(self) -> None:
        for _ in range(self.case.steps):
            self.step()
        self.ti.sync()

    def positions(self) -> np.ndarray:
        return np.asarray(self.x.to_numpy(), dtype=np.float64)


class TaichiStatueFast(TaichiStatue):
    """The same with fast math (Taichi's default)."""

    variant = "grid-fast"
    fast_math = True


TAICHI_VARIANTS: tuple[type, ...] = (TaichiStatue, TaichiStatueFast)
