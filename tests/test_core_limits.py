"""What the core refuses instead of aborting, hanging or raising a foreign
exception: sizes memory cannot hold, step and thread counts that could never
finish, Ctrl-C during long calls, and malformed arguments (docs/security.md).

Anything that could abort the process runs in a child, so that an abort
fails the test (exit 134) instead of killing pytest.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import motes


def sigint_as_at_a_terminal() -> None:
    """In the child, before exec: SIGINT back to its default disposition, so
    that Python installs its Ctrl-C handler even when this test run was
    started in the background (where the shell ignores SIGINT, and children
    inherit that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# sets an address-space limit of `headroom` bytes above the child's current size
LIMIT = """
import resource
def limit(headroom):
    with open("/proc/self/status") as f:
        size = next(int(l.split()[1]) * 1024 for l in f if l.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (size + headroom, resource.RLIM_INFINITY))
"""


REPORT = """
def report(f):
    try:
        f()
        print("no error")
    except BaseException as e:
        print(type(e).__module__, type(e).__name__, isinstance(e, MemoryError),
              isinstance(e, motes.MotesError), "|", e)
"""


def child(code: str, timeout: float = 60, **kw) -> subprocess.CompletedProcess[str]:
    """Runs `code` in a fresh interpreter; returns the finished process."""
    return subprocess.run(
        [sys.executable, "-c", LIMIT + REPORT + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
        **kw,
    )


def outcome(code: str) -> str:
    """The child's last line of output, after checking it exited cleanly."""
    r = child(code)
    assert r.returncode == 0, f"exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r.stdout.strip().splitlines()[-1]


# -- 9: failed allocations ---------------------------------------------------


@pytest.mark.parametrize("n", [10**12, 2**62])
def test_memory_bandwidth_beyond_memory_raises_out_of_memory_error_not_abort(n):
    line = outcome(
        f"""
        import motes
        limit(1 << 30)
        report(lambda: motes.memory_bandwidth({n}, 1))
        """
    )
    assert line.startswith("motes OutOfMemoryError True True"), line
    assert f"n = {n}" in line and "bytes" in line


def test_integrate_on_a_huge_dim_raises_out_of_memory_error_not_abort():
    line = outcome(
        """
        import numpy as np, motes
        class Huge:
            time = 0.0
            def dim(self): return 2**40
            def get_state(self): return np.zeros(1)
            def set_state(self, y): pass
            def derivative(self): return np.zeros(1)
        limit(1 << 30)
        report(lambda: motes.integrate(Huge(), 0.1, steps=1, integrator="rk4"))
        """
    )
    assert line.startswith("motes OutOfMemoryError True True"), line
    # 2^40 values of 8 bytes, the first buffer asked for
    assert str(2**40 * 8) in line


def test_adding_particles_beyond_memory_raises_out_of_memory_error_and_keeps_the_system():
    # the positions exist (720 MB); the limit leaves room for less than one copy
    line = outcome(
        """
        import numpy as np, motes
        ps = motes.ParticleSystem()
        ps.add_particles(np.ones((3, 3)))
        x = np.zeros((30_000_000, 3))
        limit(400 << 20)
        report(lambda: ps.add_particles(x))
        print(ps.n)
        report(lambda: ps.add_particles(np.ones((2, 3))))
        print(ps.n)
        """
    )
    assert line == "5"


def test_a_failed_add_names_the_size_asked_for():
    r = child(
        """
        import numpy as np, motes
        ps = motes.ParticleSystem()
        x = np.zeros((30_000_000, 3))
        limit(400 << 20)
        report(lambda: ps.add_particles(x))
        """
    )
    assert r.returncode == 0, r.stderr
    assert "OutOfMemoryError" in r.stdout
    assert str(30_000_000 * 3 * 8) in r.stdout  # the bytes of one copy of the positions


def test_validate_refuses_a_scene_larger_than_the_address_space_limit(tmp_path):
    # the 9-million-particle cloth of the issue, under a 2 GiB limit
    text = open(os.path.join(os.path.dirname(__file__), "..", "scenes", "cloth.toml")).read()
    scene = tmp_path / "big.toml"
    scene.write_text(text.replace("counts = [48, 1, 48]", "counts = [3000, 1, 3000]"))

    def cap() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, resource.RLIM_INFINITY))

    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(scene)],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=cap,
    )
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    out = r.stdout + r.stderr
    assert "needs about" in out and "9,000,000 particles" in out
    assert f"{scene}:" in out  # located


_PEAK = """
import resource, sys
import motes
from motes.scene import Scene
from motes.scene.checks import count_springs

scene = Scene.load(sys.argv[1])
# what is resident now (not the peak so far, which loading may have raised)
with open("/proc/self/statm") as f:
    before = int(f.read().split()[1]) * resource.getpagesize()
ps = scene.build()
# this process's own peak (VmHWM): ru_maxrss would keep the peak of the
# process that spawned it (Linux carries it across exec), a test runner
# grown past the build
with open("/proc/self/status") as f:
    after = next(int(line.split()[1]) for line in f if line.startswith("VmHWM:")) * 1024
print(len(ps.positions), count_springs(scene.model), after - before)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/statm")
@pytest.mark.parametrize("counts", [(700, 700), (1000, 1000)])
def test_the_validators_memory_estimate_is_within_20_percent_of_a_builds_peak(tmp_path, counts):
    # the memory the validator checks against what is free must be what a
    # build takes: measured as the growth of the peak resident size of a
    # process over what it holds before the build (Linux: /proc/self/statm)
    from motes.scene.checks import memory_needed

    text = open(os.path.join(os.path.dirname(__file__), "..", "scenes", "cloth.toml")).read()
    scene = tmp_path / "big.toml"
    scene.write_text(
        text.replace("counts = [48, 1, 48]", f"counts = [{counts[0]}, 1, {counts[1]}]")
    )
    r = subprocess.run(
        [sys.executable, "-c", _PEAK, str(scene)], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    n, springs, peak = (int(v) for v in r.stdout.split())
    assert n == counts[0] * counts[1]
    estimate = memory_needed(n, springs, 3, "float64")
    assert 0.8 <= estimate / peak <= 1.2, (estimate, peak, estimate / peak)


# -- 10: long calls stop on Ctrl-C, endless ones are refused --------------------

SETUP = {
    "fused step": "ps = motes.ParticleSystem(); ps.add_particles(np.zeros((10, 3)));"
    " ps.add_force(motes.Gravity())",
    "springs step": "ps = motes.ParticleSystem(); ps.add_particles(np.arange(30.0).reshape(10, 3));"
    " ps.add_force(motes.Springs(pairs=[[i, i + 1] for i in range(9)], stiffness=100.0,"
    " rest_lengths=1.0))",
}

CALLS = [
    ("fused step", "ps.step(1e-3, steps=10**13)"),
    ("springs step", "ps.step(1e-3, steps=10**13)"),
    ("springs step", "ps.step(1e-3, 'rk4', steps=10**13)"),
    ("fused step", "ps.advance(1e10, 'symplectic_euler', dt=1e-3)"),
    ("springs step", "ps.advance(1e9, 'rk45', atol=1e-12, rtol=1e-12)"),
    (
        "integrate",
        "motes.integrate(Decay(), 1e-3, steps=10**13, integrator='euler')",
    ),
    (
        "flow",
        "fs.step(1e-3, 'euler', steps=10**13)",
    ),
]

PRELUDE = """
import sys, time, numpy as np, motes
class Decay:
    time = 0.0
    y = np.ones(1)
    def dim(self): return 1
    def get_state(self): return self.y
    def set_state(self, y): self.y = np.array(y)
    def derivative(self): return -self.y
fs = motes.FlowSystem(np.zeros((4, 3)), motes.UniformFlow([1.0, 0.0, 0.0]))
"""


@pytest.mark.parametrize("setup,call", CALLS, ids=[f"{s}: {c}" for s, c in CALLS])
def test_long_calls_stop_on_sigint_with_a_valid_state(setup, call):
    code = (
        PRELUDE
        + SETUP.get(setup, "ps = None")
        + textwrap.dedent(f"""
        x0 = None if ps is None else ps.positions.copy()
        print("ready", flush=True)
        try:
            {call}
            print("finished")
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            if ps is not None:
                if {setup.startswith("fused")!r}:
                    # a stopped fused call puts the state back as it was
                    assert ps.time == 0 and (ps.positions == x0).all()
                else:
                    # others stop between steps, at the last completed one
                    assert ps.time > 0 and np.isfinite(ps.positions).all()
                t = ps.time
                ps.step(1e-3)  # the system goes on
                assert ps.time > t
            print("valid", flush=True)
        """)
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=sigint_as_at_a_terminal,
    )
    try:
        assert p.stdout is not None
        assert p.stdout.readline().strip() == "ready"
        time.sleep(0.5)
        sent = time.monotonic()
        p.send_signal(signal.SIGINT)
        # a call that ignores SIGINT would block readline() for ever
        answered, _, _ = select.select([p.stdout], [], [], 10.0)
        assert answered, "no answer to SIGINT within 10 s"
        line = p.stdout.readline().strip()
        took = time.monotonic() - sent
        # read on from the same buffered stream (communicate() would miss
        # what readline() has already buffered)
        rest = p.stdout.read()
        assert p.stderr is not None
        err = p.stderr.read()
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert line == "interrupted", (line, err)
    assert "valid" in rest, (rest, err, p.returncode)
    # obeyed well within CI noise (the design polls every 25-50 ms)
    assert took < 2.0, took


@pytest.mark.parametrize(
    "call",
    [
        "ps.step(1e-3, steps=2**62)",
        "ps.step(1e-3, steps=2**48 + 1)",
        "ps.advance(1e300, 'euler', dt=1e-3)",
        "ps.advance(1, 'euler', dt=1e-300)",
        "motes.integrate(Decay(), 1e-3, steps=2**62)",
        "fs.step(1e-3, 'euler', steps=2**62)",
        "fs.advance(1, 'euler', dt=1e-300)",
    ],
)
def test_step_counts_that_could_never_finish_are_refused_up_front(call):
    r = child(
        PRELUDE
        + SETUP["fused step"]
        + textwrap.dedent(f"""
        start = time.monotonic()
        try:
            {call}
            print("ran")
        except motes.InputError as e:
            print("refused", time.monotonic() - start, "|", e)
        """),
        timeout=30,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("refused"), r.stdout
    assert float(r.stdout.split()[1]) < 1.0
    assert "2^48" in r.stdout


def test_set_num_threads_beyond_the_bound_is_refused_before_any_thread_starts():
    r = child(
        """
        import os, time, motes
        before = len(os.listdir("/proc/self/task"))
        start = time.monotonic()
        try:
            motes.set_num_threads(10**9)
            print("accepted")
        except motes.InputError as e:
            print("refused", time.monotonic() - start, len(os.listdir("/proc/self/task")) - before, "|", e)
        """
    )
    assert r.returncode == 0, r.stderr
    word, took, new_threads, *_ = r.stdout.split()
    assert word == "refused"
    assert float(took) < 0.5 and int(new_threads) == 0
    assert f"<= {4 * os.cpu_count()}" in r.stdout or "<= 1024" in r.stdout or "<= 4" in r.stdout


def test_the_thread_bound_still_allows_every_core():
    before = motes.get_num_threads()
    try:
        motes.set_num_threads(os.cpu_count() or 1)
        assert motes.get_num_threads() == (os.cpu_count() or 1)
    finally:
        motes.set_num_threads(before)


# -- 13: malformed arguments are motes errors ----------------------------------


@pytest.fixture
def ps():
    s = motes.ParticleSystem()
    s.add_particles(np.zeros((4, 3)))
    return s


@pytest.mark.parametrize(
    "call",
    [
        lambda s: s.add_particles(np.zeros((2, 2))),
        lambda s: s.add_particles(np.zeros((2, 3)), velocities=np.zeros((3, 3))),
        lambda s: s.add_particles(np.zeros((2, 3)), masses=np.ones(3)),
        lambda s: setattr(s, "positions", np.zeros((3, 3))),
        lambda s: setattr(s, "velocities", np.zeros(12)),
        lambda s: setattr(s, "masses", np.ones((2, 2))),
        lambda s: s.add_force(motes.Springs(pairs=[0, 1, 2], stiffness=1.0)),
        lambda s: s.add_force(motes.Springs(pairs=[[0, 1]], stiffness=1.0, damping=[1.0, 2.0])),
        lambda s: motes.integrate(BadShape(), 0.1),
    ],
)
def test_shape_errors_are_input_errors_and_still_value_errors(ps, call):
    with pytest.raises(motes.InputError, match="shape") as e:
        call(ps)
    assert isinstance(e.value, ValueError)


class BadShape:
    time = 0.0

    def dim(self):
        return 2

    def get_state(self):
        return np.zeros(3)

    def set_state(self, y):
        pass

    def derivative(self):
        return np.zeros(2)


@pytest.mark.parametrize(
    "call",
    [
        lambda s: s.remove_force(-1),
        lambda s: s.remove_force(2**70),
        lambda s: s.set_force(-1, motes.Gravity()),
        lambda s: s.set_collider(2**64, motes.Plane(point=[0, 0, 0], normal=[0, 1, 0])),
        lambda s: s.step(1e-3, steps=2**63),
        lambda s: s.step(1e-3, steps=-(2**70)),
        lambda s: motes.set_num_threads(2**64),
        lambda s: motes.memory_bandwidth(-1, 1),
        lambda s: motes.memory_bandwidth(10, 2**80),
        lambda s: motes.ParticleSystem(dim=2**70),
        lambda s: motes.integrate(BadShape(), 0.1, steps=2**63),
    ],
)
def test_negative_or_huge_integers_raise_input_error_not_overflow_error(ps, call):
    ps.add_force(motes.Gravity())
    with pytest.raises(motes.InputError):
        call(ps)


def test_a_keyboard_interrupt_in_a_force_callback_stays_a_keyboard_interrupt(ps):
    def callback(x, v, t):
        raise KeyboardInterrupt

    ps.add_force(callback)
    with pytest.raises(KeyboardInterrupt):
        ps.step(1e-3)
    # an ordinary exception is still a ForceError with its cause
    ps.set_force(0, lambda x, v, t: 1 / 0)
    with pytest.raises(motes.ForceError) as e:
        ps.step(1e-3)
    assert isinstance(e.value.__cause__, ZeroDivisionError)


@pytest.mark.parametrize(
    "ids,next_id",
    [([0, -1], None), ([0, 2**64], None), ([0, 1], -1), ([0, 1], 2**70)],
)
def test_state_from_arrays_refuses_negative_or_huge_ids_with_input_error(ids, next_id):
    x = np.zeros((2, 3))
    with pytest.raises(motes.InputError, match="ids|next_id"):
        motes.State.from_arrays(x, x, 1.0, ids=ids, next_id=next_id)


def test_state_from_arrays_takes_ids_as_a_numpy_array():
    x = np.arange(6.0).reshape(2, 3)
    s = motes.State.from_arrays(x, x, 1.0, ids=np.array([3, 7], dtype=np.uint64), next_id=8)
    assert s.ids.tolist() == [3, 7] and s.next_id == 8


@pytest.mark.parametrize("theta", [-1.0, float("nan"), float("inf")])
@pytest.mark.parametrize("method", [None, "all_pairs", "barnes_hut"])
def test_nbody_theta_negative_or_nan_is_refused_whatever_the_method(theta, method):
    # the release before accepted theta = -1 or NaN when the method was all
    # pairs (the default), where theta is not used, and kept it
    kwargs = {} if method is None else {"method": method}
    with pytest.raises(motes.InputError, match="theta"):
        motes.NBodyGravity(theta=theta, **kwargs)


@pytest.mark.parametrize("rtol", [1.0, 2.0, float("inf")])
def test_rk45_relative_tolerances_of_one_or_more_are_refused(ps, rtol):
    with pytest.raises(motes.InputError, match="rtol below 1"):
        ps.advance(0.1, "rk45", rtol=rtol)
    with pytest.raises(motes.InputError, match="rtol below 1"):
        motes.integrate(BadShape(), 0.1, integrator="rk45", rtol=rtol)
    ps.advance(0.01, "rk45", rtol=0.5)  # below 1 is fine


@pytest.mark.parametrize(
    "positions",
    [
        np.ones((2, 3), dtype=bool),
        np.array([["1", "2", "3"]]),
        np.array([[1, 2, 3]], dtype=object),
        np.ones((2, 3), dtype=complex),
        [[True, False, True]],
        np.ma.masked_array(np.ones((2, 3)), mask=[[1, 0, 0], [0, 0, 0]]),
    ],
    ids=["bool", "str", "object", "complex", "bool list", "masked"],
)
def test_non_numeric_and_masked_arrays_are_refused_as_positions(ps, positions):
    with pytest.raises(motes.InputTypeError, match="positions must be an array of real numbers"):
        ps.add_particles(positions)
    assert ps.n == 4
    with pytest.raises(TypeError):  # still a TypeError, as wrong types were
        ps.positions = positions
    ps.add_particles(np.ones((2, 3), dtype=np.int32))  # integers are real numbers


@pytest.mark.parametrize(
    "dtype,mass",
    [("float64", 5e-324), ("float64", 2.2e-308), ("float32", 1e-40)],
)
def test_subnormal_masses_are_refused(dtype, mass):
    s = motes.ParticleSystem(dtype=dtype)
    with pytest.raises(motes.InputError, match="not subnormal"):
        s.add_particles(np.zeros((1, 3)), masses=mass)
    s.add_particles(np.zeros((1, 3)), masses=float(np.finfo(dtype).tiny))
    with pytest.raises(motes.InputError, match="not subnormal"):
        s.masses = mass
    assert np.isfinite(1 / s.masses).all()
