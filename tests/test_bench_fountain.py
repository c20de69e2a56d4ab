"""The fountain bench: its ports of motes' turbulence, its check, its quick run.

No test here asserts a time (docs/performance.md holds the figures).
"""

import json
import math
import statistics
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import motes
from motes.bench import curl, fountain


def _points() -> tuple[np.ndarray, np.ndarray]:
    """Positions (m) and times (s): near the origin, far out, on lattice
    planes (quarters: the skewed lattice's ties), at negative and late times."""
    rng = np.random.default_rng(5)
    xs = np.concatenate(
        [
            rng.uniform(-3, 3, (600, 3)),
            rng.uniform(-500, 500, (200, 3)),
            np.round(rng.uniform(-4, 4, (100, 3)) * 4) / 4,
        ]
    )
    ts = np.concatenate([rng.uniform(-3, 3, 6), rng.uniform(-1e3, 1e3, 3), [0.0, 1.0, 2.5e5]])
    return xs, ts


def _motes_field(xs: np.ndarray, ts: np.ndarray, a: float, length: float, tau: float, seed: int):
    """motes' own flow: the force on particles at rest with k = 1 is u."""
    ps = motes.ParticleSystem(dim=3, dtype="float64")
    ps.add_particles(xs, np.zeros_like(xs), masses=1.0)
    ps.add_force(
        motes.Turbulence(amplitude=a, length_scale=length, time_scale=tau, k=1.0, seed=seed)
    )
    out = []
    for t in ts:
        ps.time = float(t)
        out.append(ps.compute_forces())
    return np.concatenate(out)


@pytest.mark.parametrize("a, length, tau, seed", [(1.0, 0.5, 1.0, 7), (2.5, 3.0, 0.25, 123456789)])
def test_the_numpy_port_of_turbulence_is_motes_field_bit_for_bit(a, length, tau, seed):
    xs, ts = _points()
    flow = curl.numpy_flow(seed, a, length, tau)
    mine = np.concatenate([flow(xs, float(t)) for t in ts])
    ref = _motes_field(xs, ts, a, length, tau, seed)
    assert np.array_equal(mine, ref), np.abs(mine - ref).max()
    # and the field is not trivially zero: each component's RMS is about a
    rms = np.sqrt((ref[: len(xs) * 6] ** 2).mean(axis=0))
    assert np.all(np.abs(rms / a - 1.0) < 0.15), rms


_PORT = textwrap.dedent(
    """
    import sys, numpy as np
    from motes.bench import curl
    tool = sys.argv[1]
    data = np.load(sys.argv[2])
    pts, (a, length, tau, seed) = data["pts"], data["params"]
    seed = int(seed)
    if tool == "warp":
        import warp as wp
        wp.config.quiet = True
        wp.init()
        flow = curl.warp_flow(wp, seed, a, length, tau)

        @wp.kernel
        def k(q: wp.array(dtype=wp.vec4d), out: wp.array(dtype=wp.vec3d)):
            i = wp.tid()
            out[i] = flow(wp.vec3d(q[i][0], q[i][1], q[i][2]), q[i][3])

        q = wp.array(pts, dtype=wp.vec4d)
        out = wp.zeros(len(pts), dtype=wp.vec3d)
        wp.launch(k, dim=len(pts), inputs=[q, out])
        u = out.numpy()
    else:
        import taichi as ti
        ti.init(arch=ti.cpu, default_fp=ti.f32, fast_math=False, log_level=ti.ERROR)
        flow = curl.taichi_flow(ti, seed, a, length, tau)
        q = ti.Vector.field(4, ti.f64, len(pts))
        out = ti.Vector.field(3, ti.f64, len(pts))
        q.from_numpy(pts)

        @ti.kernel
        def k():
            for i in q:
                out[i] = flow(ti.Vector([q[i][0], q[i][1], q[i][2]], ti.f64), q[i][3])

        k()
        u = out.to_numpy()
    np.save(sys.argv[3], u)
    """
)


@pytest.mark.parametrize("tool", ["warp", "taichi"])
def test_the_warp_and_taichi_ports_of_turbulence_are_motes_field_bit_for_bit(tool, tmp_path):
    """Each in a process of its own (Taichi's runtime is per process);
    Taichi with float32 as its default type, to show the port stays float64."""
    pytest.importorskip(tool)
    xs, ts = _points()
    params = (1.0, 0.5, 1.0, 7)
    pts = np.concatenate([np.c_[xs, np.full(len(xs), t)] for t in ts])
    np.savez(tmp_path / "in.npz", pts=pts, params=np.array(params, dtype=np.float64))
    script = tmp_path / "port.py"  # Warp reads its kernels' source from a file
    script.write_text(_PORT)
    r = subprocess.run(
        [sys.executable, str(script), tool, str(tmp_path / "in.npz"), str(tmp_path / "u.npy")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    mine = np.load(tmp_path / "u.npy")
    ref = _motes_field(xs, ts, *params)
    assert np.array_equal(mine, ref), np.abs(mine - ref).max()


def test_births_follow_motes_rule_rate_times_time_exactly():
    """The j-th birth at j / rate: by the end of any step, floor(rate t)
    have been born, whatever the step."""
    rate, dt = 5.1e5, 1.0 / 240.0
    born, t = 0, 0.0
    for step in range(1000):
        t += dt
        first, count = fountain.births(rate, born, t)
        assert first == born + 1
        born += count
        assert born == math.floor(rate * t)
        if step == 0:
            assert count == 2125  # floor(510000 / 240)


def test_the_fountain_check_passes_samples_of_one_law_and_fails_shifted_ones():
    case = fountain.fountain("float64", rate=2000.0, steps=20)
    rng = np.random.default_rng(1)

    def sample(n: int, shift: float = 0.0, scale: float = 1.0) -> np.ndarray:
        return rng.normal([0.0, 0.8, 0.0], 0.9 * scale, (n, 3)) + [0.0, shift, 0.0]

    assert fountain.check(case, {"motes": sample(3000), "p": sample(3010)}) == "same statistics"
    assert "differs" in fountain.check(case, {"motes": sample(3000), "p": sample(3000, 0.2)})
    assert "differs" in fountain.check(case, {"motes": sample(3000), "p": sample(3000, 0, 1.2)})
    assert "differs" in fountain.check(case, {"motes": sample(3000), "p": sample(2500)})


def test_quick_fountain_bench_with_numpy_agrees_and_measures_every_variant():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "motes",
            "bench",
            "--quick",
            "--repeats",
            "1",
            "--json",
            "--peers",
            "numpy",
            "--scenes",
            "fountain",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    rows = json.loads(r.stdout)["rows"]
    assert {row["precision"] for row in rows} == {"f32", "f64"}
    for row in rows:
        assert row["check"] == "same statistics", row
        assert set(row["results"]) == {"motes", "motes static", "numpy compact"}
        assert row["extra"]["best numpy"].startswith("numpy compact")
        # steady state: rate 2000/s, most die on the third bounce, about 1.7 s
        live = row["extra"]["live particles (motes, end)"]
        assert 2000 < live < 4000, live
        # the bookkeeping share pairs the two runs of each round
        living, static = row["results"]["motes"]["runs"], row["results"]["motes static"]["runs"]
        shares = [1 - a / b for a, b in zip(living, static, strict=True)]
        assert row["extra"]["bookkeeping share of motes' step"] == statistics.median(shares)
        assert len(row["extra"]["bookkeeping share, each round"].split(", ")) == len(shares)
