"""The shapes bench's Warp and Taichi variants against motes' discrete run,
a second implementation of the same physics (each peer is skipped when its
tool is not installed). No test here asserts a time (docs/performance.md
holds the figures)."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from motes.bench import shapes

N, STEPS = 5_000, 100  # 0.1 s: most particles fall 0.3-0.5 m, many onto a shape

_RUN = textwrap.dedent(
    """
    import sys
    import numpy as np
    from motes.bench import shapes, shapes_peers

    tool, dtype, n, steps, out, *variants = sys.argv[1:]
    group = shapes_peers.WARP_VARIANTS if tool == "warp" else shapes_peers.TAICHI_VARIANTS
    found = {v.variant: v for v in group}
    case = shapes.shapes(dtype, int(n), int(steps))
    result = {}
    for name in variants:
        runner = found[name](case)
        runner.reset()
        runner.run()
        result[name] = runner.positions()
    np.savez(out, **result)
    """
)

# Taichi's fast math is set once per process: the exact and fast variants apart
GROUPS = [
    ("warp", ("step", "fused")),
    ("taichi", ("step", "fused")),
    ("taichi", ("step-fast", "fused-fast")),
]


def _free_fall(case: shapes.Case) -> np.ndarray:
    """Where symplectic Euler takes a particle that meets nothing:
    ``x_n = x_0 + n dt v_0 + dt² g n (n + 1) / 2``."""
    n, dt = case.steps, case.dt
    g = np.asarray(case.params["g"])
    return case.arrays["x"] + n * dt * case.arrays["v"] + dt * dt * g * n * (n + 1) / 2


def _motes_discrete(dtype: str) -> tuple[shapes.Case, np.ndarray]:
    case = shapes.shapes(dtype, N, STEPS)
    runner = shapes.MotesShapesDiscrete(case)
    runner.reset()
    runner.run()
    return case, runner.positions()


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("tool, variants", GROUPS)
def test_each_peer_variant_ends_where_motes_discrete_run_does(tool, variants, dtype, tmp_path):
    pytest.importorskip(tool)
    out = tmp_path / "x.npz"
    r = subprocess.run(
        [sys.executable, "-c", _RUN, tool, dtype, str(N), str(STEPS), str(out), *variants],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    case, ref = _motes_discrete(dtype)
    # the case is one of collisions: a good share of the particles met a shape
    met = np.linalg.norm(ref - _free_fall(case), axis=1) > 1e-3
    assert met.mean() > 0.05, met.mean()
    got = np.load(out)
    for name in variants:
        x = got[name]
        ok, apart, gap = shapes.agreement(case, x, ref)
        assert ok, f"{tool} {name}: {apart} particles apart, largest {gap:.2e} m"
        # and the bench's own check says so
        verdict = shapes.check(case, {"motes discrete": ref, f"{tool} {name}": x})
        assert "differs" not in verdict, verdict


def test_the_check_fails_a_peer_that_misses_the_shapes():
    """Free fall (no collisions at all) is told apart from the scene."""
    case, ref = _motes_discrete("float64")
    verdict = shapes.check(case, {"motes discrete": ref, "warp step": _free_fall(case)})
    assert "warp step differs from motes discrete" in verdict, verdict
    # and the same run passes against itself, with its count inside
    assert shapes.check(case, {"motes discrete": ref, "warp step": ref.copy()}).startswith(
        "none inside"
    )
