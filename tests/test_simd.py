"""Bitwise the same results at every SIMD level this CPU has.

The hot kernels are compiled once per level and one copy is chosen at run
time (``MOTES_SIMD`` forces it). Each level runs in its own process, with
the variable set, the bench scenes (quick sizes: rain, cloth, chain, nbody,
rk45, Barnes–Hut, scaling; and shapes, fountain and statue, which the
recorded fingerprints do not hold) and a bake of every example scene;
every level must give the fingerprints recorded in
``tests/data/fingerprints.json`` and the same digests as the others.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import motes

ROOT = Path(__file__).resolve().parent.parent

SCRIPT = """
import importlib.util, json, sys
import motes, motes.bench

spec = importlib.util.spec_from_file_location("fingerprints", sys.argv[1])
fp = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fp)
out = {"level": motes.simd_level()}
out.update(fp.bench_cases(quick=True))
for scene in ("shapes", "fountain", "statue"):
    for case in motes.bench.cases(scene, True):
        for variant in motes.bench.VARIANTS[scene]["motes"]:
            r = variant(case)
            r.run()
            out[f"bench/quick/{case.label} {variant.variant}"] = fp.state_digest(r.ps)
out.update(fp.bakes())
print(json.dumps(out))
"""


def run_at(level: str) -> dict[str, object]:
    env = dict(os.environ, MOTES_SIMD=level, MOTES_NUM_THREADS="1")
    r = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(ROOT / "scripts" / "fingerprints.py")],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_every_simd_level_gives_the_recorded_bits():
    levels = motes.simd_levels()
    assert levels[0] == "baseline"
    recorded = json.loads((ROOT / "tests" / "data" / "fingerprints.json").read_text())["entries"]
    results = {}
    for level in levels:
        out = run_at(level)
        assert out.pop("level") == level
        results[level] = out
        differ = [k for k, v in out.items() if k in recorded and recorded[k] != v]
        assert differ == [], f"{level}: {differ}"
    first = results[levels[0]]
    for level in levels[1:]:
        differ = [k for k in first if results[level].get(k) != first[k]]
        assert differ == [], f"{level} against {levels[0]}: {differ}"


def test_the_variable_forces_a_level_and_a_bad_one_warns():
    code = "import motes; print(motes.simd_level())"
    for level in motes.simd_levels():
        env = dict(os.environ, MOTES_SIMD=level)
        r = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
        )
        assert r.returncode == 0 and r.stdout.strip() == level, r.stderr
    best = motes.simd_levels()[-1]
    env = dict(os.environ, MOTES_SIMD="auto")
    r = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    assert r.stdout.strip() == best
    for bad in [
        "sse9",
        *(level for level in ("avx2", "avx512") if level not in motes.simd_levels()),
    ]:
        env = dict(os.environ, MOTES_SIMD=bad)
        r = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
        )
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip() == best
        assert "MOTES_SIMD" in r.stderr and repr(bad).replace("'", '"') in r.stderr, r.stderr


def test_set_simd_level_refuses_what_the_cpu_lacks():
    before = motes.simd_level()
    try:
        for level in motes.simd_levels():
            motes.set_simd_level(level)
            assert motes.simd_level() == level
        with pytest.raises(motes.InputError, match="must be one of auto, baseline"):
            motes.set_simd_level("sse9")
        for level in ("avx2", "avx512"):
            if level not in motes.simd_levels():
                with pytest.raises(motes.InputError, match="not available on this CPU"):
                    motes.set_simd_level(level)
    finally:
        motes.set_simd_level(before)
