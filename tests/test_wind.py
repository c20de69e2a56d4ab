"""Wind, the force added as proof that a kind is declared once: from Python,
from a scene file, and against a second implementation in numpy."""

import numpy as np
import pytest

import motes


def test_wind_matches_a_numpy_force_field():
    w0, k, gust, period = np.array([2.0, 0.5, -1.0]), 0.3, 0.5, 0.4

    def wind(x, v, t):
        return k * (w0 * (1.0 + gust * np.sin(2.0 * np.pi * t / period)) - v)

    x0 = np.random.default_rng(1).uniform(-1, 1, (20, 3))
    runs = []
    for force in (motes.Wind(velocity=w0, k=k, gust=gust, period=period), wind):
        ps = motes.ParticleSystem(dim=3)
        ps.add_particles(x0, masses=0.2)
        ps.add_force(force)
        ps.add_force(motes.Gravity())
        ps.step(1e-3, "rk4", steps=500)
        runs.append(ps.positions)
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-12)


def test_wind_from_a_scene_file(tmp_path):
    scene = tmp_path / "windy.toml"
    scene.write_text(
        "[simulation]\ndim = 2\ndt = 1e-3\nduration = 0.5\n"
        '[[particles]]\nname = "p"\nshape = "points"\npositions = [[0.0, 0.0]]\n'
        '[[forces]]\ntype = "wind"\nvelocity = [4.0, 0.0]\nk = 1.0\n'
    )
    ps = motes.Scene.load(scene).build()
    ps.advance(0.5, "rk45")
    # m = 1 kg, k = 1 kg/s: v = w (1 − e^{−t})
    assert ps.velocities[0, 0] == pytest.approx(4.0 * (1 - np.exp(-0.5)), rel=1e-6)
    bad = tmp_path / "bad.toml"
    bad.write_text(scene.read_text().replace("k = 1.0", "k = -1.0"))
    with pytest.raises(motes.SceneError, match=r"forces\[0\]\.k"):
        motes.Scene.load(bad)


def test_wind_refuses_what_it_cannot_be():
    with pytest.raises(motes.InputError, match="Wind period"):
        motes.Wind(velocity=(1, 0, 0), period=0.0)
    with pytest.raises(ValueError, match=r"Wind velocity must have shape \(3,\) to match"):
        ps = motes.ParticleSystem(dim=3)
        ps.add_force(motes.Wind(velocity=(1, 0)))


def test_the_viewer_offers_the_wind_parameters(tmp_path):
    from motes.viewer.parameters import scene_params

    scene = tmp_path / "windy.toml"
    scene.write_text(
        "[simulation]\ndim = 3\ndt = 1e-3\nduration = 0.1\n"
        '[[particles]]\nname = "p"\nshape = "points"\npositions = [[0.0, 0.0, 0.0]]\n'
        '[[forces]]\ntype = "wind"\nvelocity = [1.0, 0.0, 0.0]\n'
    )
    params = scene_params(motes.Scene.load(scene))
    assert {"forces.0.velocity", "forces.0.k", "forces.0.gust"} <= set(params)
    assert "forces.0.period" not in params  # not declared tunable
    assert params["forces.0.k"]["min"] == 0.0
