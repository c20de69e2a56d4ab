"""NBodyGravity from Python: against a numpy direct sum, Barnes–Hut against all pairs."""

import numpy as np
import pytest

import motes


def ball(n, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (3 * n, 3))
    return x[np.einsum("ij,ij->i", x, x) <= 1][:n]


def direct(x, m, eps, G=1.0):
    d = x[None, :, :] - x[:, None, :]
    r2 = np.einsum("ijk,ijk->ij", d, d) + eps * eps
    np.fill_diagonal(r2, np.inf)
    return G * m[:, None] * np.einsum("ij,ijk->ik", m[None, :] / r2**1.5, d)


def forces(x, m, dtype="float64", **kw):
    ps = motes.ParticleSystem(dim=3, dtype=dtype)
    ps.add_particles(x, masses=m)
    ps.add_force(motes.NBodyGravity(**kw))
    return ps.compute_forces().astype(np.float64)


def test_all_pairs_matches_numpy():
    x = ball(400)
    m = np.random.default_rng(1).uniform(0.5, 1.5, len(x)) / len(x)
    np.testing.assert_allclose(
        forces(x, m, G=2.0, softening=0.02), direct(x, m, 0.02, G=2.0), rtol=1e-11, atol=1e-14
    )
    np.testing.assert_allclose(
        forces(x, m, "float32", G=2.0, softening=0.02),
        direct(x, m, 0.02, G=2.0),
        rtol=2e-4,
        atol=1e-6,
    )


def test_barnes_hut_error_against_all_pairs():
    x = ball(4000)
    m = np.full(len(x), 1 / len(x))
    exact = forces(x, m)
    errors = {}
    for theta in (0.8, 0.5, 0.3):
        approx = forces(x, m, method="barnes_hut", theta=theta)
        rel = np.linalg.norm(approx - exact, axis=1) / np.linalg.norm(exact, axis=1)
        errors[theta] = (np.median(rel), np.quantile(rel, 0.99))
    # monopole cells: about 0.5% median force error at θ = 0.5
    assert errors[0.5][0] < 1e-2 and errors[0.5][1] < 5e-2, errors
    assert errors[0.3][0] < errors[0.5][0] < errors[0.8][0], errors


def test_bad_nbody_parameters():
    with pytest.raises(motes.InputError, match="method must be 'all_pairs' or 'barnes_hut'"):
        motes.NBodyGravity(method="fmm")
    with pytest.raises(motes.InputError, match="softening must be finite and >= 0"):
        motes.NBodyGravity(softening=-1)
    with pytest.raises(motes.InputError, match="theta must be finite and >= 0"):
        motes.NBodyGravity(method="barnes_hut", theta=float("nan"))
