"""Property-based fuzzing of the Python API (run by tests/test_api_properties.py
in a child process, so that a crash fails the test instead of killing pytest).

Hypothesis drives random sequences of calls with random arguments — systems
of either dimension and dtype, particles from arrays of any dtype and shape,
forces with random parameters, steps, advances and integrations with random
sizes, removals, setters — and checks that every call either succeeds or
raises a motes error (``motes.MotesError``); never another exception, a crash
or a hang (each example has a deadline). Arguments always have the Python
type the signature names (a float for ``dt``, an int for ``steps``): wrong
plain types are the built-in ``TypeError`` by design. Arrays are anything.

Run directly: ``python tests/fuzz_api.py`` (exit 0: every property held).
"""

from __future__ import annotations

import sys
from datetime import timedelta
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import motes

SETTINGS = settings(
    max_examples=300,
    deadline=timedelta(seconds=5),
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    print_blob=True,
)

# floats of every kind: ordinary, tiny, huge, subnormal, signed zeros, non-finite
FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1e-3, 1.0, 1e300, -1.0]),
)
# integers of every size, around the limits that matter
INTS = st.one_of(
    st.integers(-5, 12),
    st.sampled_from(
        [2**31, 2**32, 2**48, 2**48 + 1, 2**62, 2**63, 2**64, 2**70, -(2**63), -(2**70)]
    ),
)
DTYPES = st.sampled_from(
    [np.float64, np.float32, np.float16, np.int64, np.int8, np.uint64, bool, complex, object, "U3"]
)


@st.composite
def arrays(draw: Any, rows: int | None = None, dim: int | None = None) -> Any:
    """An array-like for a positions/velocities/masses argument: usually of
    the right shape, often not, of any dtype, sometimes a list, a scalar,
    None or a masked array."""
    if draw(st.booleans()) and rows is not None and dim is not None:
        shape: tuple[int, ...] = (rows, dim) if dim else (rows,)
    else:
        shape = draw(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5))
    dtype = draw(st.one_of(st.just(np.float64), DTYPES))
    if dtype in (object, "U3", complex, bool):
        a = np.zeros(shape, dtype=dtype)
    else:
        info = np.finfo(dtype) if np.dtype(dtype).kind == "f" else np.iinfo(dtype)
        elements = (
            st.floats(allow_nan=True, allow_infinity=True, width=8 * np.dtype(dtype).itemsize)
            if np.dtype(dtype).kind == "f"
            else st.integers(int(info.min), int(info.max))
        )
        a = draw(hnp.arrays(dtype, shape, elements=elements))
    form = draw(st.sampled_from(["array", "array", "array", "list", "masked", "none", "scalar"]))
    if form == "list":
        return a.tolist()
    if form == "masked":
        return np.ma.masked_array(a)
    if form == "none":
        return None
    if form == "scalar":
        return draw(FLOATS)
    return a


def vector(dim: int) -> Any:
    return st.one_of(
        st.lists(FLOATS, min_size=dim, max_size=dim),
        st.lists(FLOATS, min_size=0, max_size=4),
    )


@st.composite
def forces(draw: Any, dim: int, n: int) -> Any:
    kind = draw(
        st.sampled_from(
            [
                "gravity",
                "drag",
                "springs",
                "attractor",
                "vortex",
                "nbody",
                "wind",
                "mouse",
                "callback",
            ]
        )
    )
    if kind == "springs":
        pairs = draw(
            st.one_of(
                st.lists(st.lists(st.integers(-2, n + 1), min_size=2, max_size=2), max_size=6),
                arrays(),
            )
        )
        kw: dict[str, Any] = {"pairs": pairs, "stiffness": draw(FLOATS), "damping": draw(FLOATS)}
        return lambda: motes.Springs(**kw)
    if kind != "callback":
        cls, params = {
            "gravity": (motes.Gravity, {"g": vector(dim)}),
            "drag": (motes.Drag, {"k": FLOATS}),
            "attractor": (
                motes.Attractor,
                {"center": vector(dim), "strength": FLOATS, "falloff": FLOATS, "softening": FLOATS},
            ),
            "vortex": (motes.Vortex, {"center": vector(dim), "strength": FLOATS}),
            "nbody": (
                motes.NBodyGravity,
                {
                    "G": FLOATS,
                    "softening": FLOATS,
                    "method": st.sampled_from(["all_pairs", "barnes_hut", "x"]),
                    "theta": FLOATS,
                },
            ),
            "wind": (
                motes.Wind,
                {"velocity": vector(dim), "k": FLOATS, "gust": FLOATS, "period": FLOATS},
            ),
            "mouse": (
                motes.MouseSpring,
                {"particle": INTS, "point": vector(dim), "stiffness": FLOATS},
            ),
        }[kind]
        kw = {name: draw(strategy) for name, strategy in params.items()}
        return lambda: cls(**kw)
    shape = draw(st.sampled_from(["right", "wrong", "raise", "nan"]))

    def callback(x: Any, v: Any, t: float) -> Any:
        if shape == "raise":
            raise RuntimeError("callback failed")
        if shape == "wrong":
            return np.zeros((1, 1))
        if shape == "nan":
            return np.full_like(x, np.nan)
        return -x

    return lambda: callback


# durations and step sizes whose step count is small or far beyond the limit
DURATIONS = st.sampled_from([0.0, 1e-3, 0.01, -1.0, float("nan"), float("inf"), 1e300])
DTS = st.sampled_from([None, 1e-3, 2e-3, 0.0, -1e-3, 1e-300, float("nan"), float("inf"), 1e300])
STEPS = st.one_of(st.integers(-3, 20), st.sampled_from([2**48 + 1, 2**62, 2**63, 2**70, -(2**70)]))
TOLERANCE = st.sampled_from([None, 1e-6, 1e-3, 0.0, 1.0, 2.0, -1.0, float("nan"), float("inf")])
INTEGRATORS = st.sampled_from([*motes.INTEGRATORS, "leapfrog", ""])


@st.composite
def operation(draw: Any, dim: int) -> Any:
    """One call on a system `ps` (returns a function of it)."""
    op = draw(
        st.sampled_from(
            [
                "add",
                "add",
                "remove",
                "force",
                "remove_force",
                "set_force",
                "step",
                "step",
                "advance",
                "set_positions",
                "set_velocities",
                "set_masses",
                "pin",
                "collider",
                "state",
                "attribute",
                "compute",
                "integrate",
                "threads",
            ]
        )
    )
    n_guess = draw(st.integers(0, 6))
    if op == "add":
        x, v, m = (
            draw(arrays(n_guess, dim)),
            draw(st.none() | arrays(n_guess, dim)),
            draw(st.none() | arrays(n_guess, 0)),
        )
        return lambda ps: ps.add_particles(x, v, m)
    if op == "remove":
        idx = draw(st.one_of(st.lists(INTS, max_size=4), arrays(), INTS))
        return lambda ps: ps.remove_particles(idx)
    if op == "force":
        f = draw(forces(dim, n_guess))
        return lambda ps: ps.add_force(f())
    if op == "remove_force":
        i = draw(INTS)
        return lambda ps: ps.remove_force(i)
    if op == "set_force":
        i, f = draw(INTS), draw(forces(dim, n_guess))
        return lambda ps: ps.set_force(i, f())
    if op == "step":
        dt, kind, steps = (
            draw(st.one_of(FLOATS, st.sampled_from([1e-3, 1e-2]))),
            draw(INTEGRATORS),
            draw(STEPS),
        )
        rtol, atol = draw(TOLERANCE), draw(TOLERANCE)
        return lambda ps: ps.step(dt, kind, steps, rtol=rtol, atol=atol)
    if op == "advance":
        duration, kind, dt = draw(DURATIONS), draw(INTEGRATORS), draw(DTS)
        rtol = draw(st.sampled_from([None, 1e-3, 2.0, -1.0]))
        if kind == "rk45" and duration == 1e300:
            duration = 0.01  # rk45 picks its own steps: a long run is a real run
        return lambda ps: ps.advance(duration, kind, dt=dt, rtol=rtol)
    if op in ("set_positions", "set_velocities", "set_masses"):
        a = draw(arrays(n_guess, 0 if op == "set_masses" else dim))
        return lambda ps: setattr(ps, op[4:], a)
    if op == "pin":
        idx = draw(st.one_of(st.lists(INTS, max_size=4), arrays()))
        return lambda ps: (ps.pin(idx), ps.unpin(idx))
    if op == "collider":
        kw = {
            "point": draw(vector(dim)),
            "normal": draw(vector(dim)),
            "restitution": draw(FLOATS),
            "friction": draw(FLOATS),
        }
        return lambda ps: ps.add_collider(motes.Plane(**kw))
    if op == "state":
        return lambda ps: ps.set_state(ps.state())
    if op == "attribute":
        name, default, values = (
            draw(st.sampled_from(["radius", "", "temp"])),
            draw(FLOATS),
            draw(arrays(n_guess, 0)),
        )
        return lambda ps: (ps.add_attribute(name, default), ps.set_attribute(name, values))
    if op == "compute":
        return lambda ps: (ps.compute_forces(), ps.energy(), ps.momentum())
    if op == "integrate":
        d, shape, dt, steps = draw(INTS), draw(st.integers(0, 4)), draw(FLOATS), draw(STEPS)
        kind, rtol = draw(INTEGRATORS), draw(st.sampled_from([1e-6, 2.0, 0.0, float("nan")]))

        class Obj:
            time = 0.0

            def dim(self) -> int:
                return d

            def get_state(self) -> Any:
                return np.zeros(shape)

            def set_state(self, y: Any) -> None:
                pass

            def derivative(self) -> Any:
                return np.ones(shape)

        return lambda ps: motes.integrate(
            Obj(), dt, steps if steps < 50 else steps, kind, rtol=rtol
        )
    t = draw(st.one_of(INTS, st.integers(1, 3)))
    return lambda ps: motes.set_num_threads(t)


@st.composite
def programs(draw: Any) -> Any:
    dim = draw(st.sampled_from([3, 2, 3, 2, 3, 0, 4, 2**70]))
    dtype = draw(st.sampled_from(["float64", "float32", "float64", "float32", "float16", "int64"]))
    ops = draw(st.lists(operation(dim if dim in (2, 3) else 3), min_size=1, max_size=8))
    return dim, dtype, ops


def attempt(f: Any, *args: Any) -> Any:
    """Calls f; a motes error is a fine answer, anything else fails."""
    try:
        return f(*args)
    except motes.MotesError:
        return None


@SETTINGS
@given(programs())
def test_random_api_calls_succeed_or_raise_motes_errors(program: Any) -> None:
    dim, dtype, ops = program
    before = motes.get_num_threads()
    ps = attempt(motes.ParticleSystem, dim, dtype)
    if ps is None:
        return
    try:
        for op in ops:
            attempt(op, ps)
            # the system stays readable and consistent whatever happened
            assert ps.positions.shape == (ps.n, ps.dim)
            assert ps.velocities.shape == (ps.n, ps.dim)
            assert ps.masses.shape == (ps.n,)
            assert len(ps.ids) == ps.n
    finally:
        motes.set_num_threads(before)


if __name__ == "__main__":
    test_random_api_calls_succeed_or_raise_motes_errors()
    print("ok")
    sys.exit(0)
