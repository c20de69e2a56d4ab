"""Curl-noise turbulence from Python and scene files: made from the kinds'
table, deterministic across thread counts, seeded, and refused clearly."""

import numpy as np
import pytest

import motes


def _scene(tmp_path, seed=4.0, extra=""):
    scene = tmp_path / "smoke.toml"
    scene.write_text(
        "[simulation]\ndim = 3\ndt = 1e-3\nduration = 0.05\n"
        '[[particles]]\nname = "p"\nshape = "box"\ncount = 10000\n'
        "min = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, 1.0]\nmass = 0.01\n"
        f'[[forces]]\ntype = "turbulence"\namplitude = 2.0\nlength_scale = 0.5\n'
        f"time_scale = 0.2\nk = 1.0\nseed = {seed}\n{extra}"
    )
    return scene


def _run(scene, threads):
    before = motes.get_num_threads()
    motes.set_num_threads(threads)
    try:
        ps = motes.Scene.load(scene).build()
        ps.step(1e-3, "symplectic_euler", steps=20)
        return ps.positions.copy(), ps.velocities.copy()
    finally:
        motes.set_num_threads(before)


def test_turbulence_is_bitwise_the_same_on_one_and_two_threads(tmp_path):
    scene = _scene(tmp_path)
    x1, v1 = _run(scene, 1)
    x2, v2 = _run(scene, 2)
    assert x1.tobytes() == x2.tobytes()
    assert v1.tobytes() == v2.tobytes()
    # particles starting at rest are set moving by the flow, not all alike
    assert np.std(v1, axis=0).min() > 0.1


def test_another_seed_gives_another_flow(tmp_path):
    a = _run(_scene(tmp_path, seed=4.0), 1)[1]
    b = _run(_scene(tmp_path, seed=5.0), 1)[1]
    assert np.abs(a - b).mean() > 0.1
    # and the two are uncorrelated
    assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < 0.2


def test_turbulence_is_a_kind_with_its_declared_signature():
    t = motes.Turbulence(amplitude=0.5, length_scale=2.0, seed=7)
    assert (t.amplitude, t.length_scale, t.time_scale, t.seed) == (0.5, 2.0, 1.0, 7.0)
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles(np.zeros((3, 2)), masses=1.0)
    ps.add_force(t)
    ps.step(1e-3, "rk4", steps=10)
    assert np.isfinite(ps.positions).all()


def test_bad_turbulence_is_refused_with_the_parameter_named(tmp_path):
    with pytest.raises(motes.InputError, match="Turbulence seed"):
        motes.Turbulence(seed=0.5)
    with pytest.raises(motes.InputError, match="Turbulence length_scale"):
        motes.Turbulence(length_scale=0.0)
    bad = _scene(tmp_path, seed=-1.0)
    with pytest.raises(motes.SceneError, match=r"forces\[0\]\.seed"):
        motes.Scene.load(bad)
