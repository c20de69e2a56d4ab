import numpy as np
import pytest

import motes


@pytest.fixture
def oscillator():
    """A bob on a spring from a pinned anchor: ω = sqrt(k/m), amplitude 0.1 m."""

    def make(k=40.0, m=0.25, amplitude=0.1, dim=3):
        ps = motes.ParticleSystem(dim=dim)
        anchor = np.zeros(dim)
        bob = np.zeros(dim)
        bob[0] = 1.0
        ps.add_particles(np.array([anchor, bob]), masses=m)
        ps.pin(0)
        ps.add_force(motes.Springs([[0, 1]], stiffness=k, damping=0.0, rest_lengths=1.0))
        x = ps.positions.copy()  # the property is read-only
        x[1, 0] += amplitude
        ps.positions = x
        return ps, np.sqrt(k / m)

    return make


BROWSER_FIXTURES = {"browser", "playwright"}


def pytest_collection_modifyitems(config, items):
    """Every test that drives the browser carries the ``browser`` marker, so
    that ``pytest -m "not browser"`` leaves them all out."""
    for item in items:
        uses = BROWSER_FIXTURES & set(getattr(item, "fixturenames", ()))
        if uses and item.get_closest_marker("browser") is None:
            raise pytest.UsageError(f"{item.nodeid} uses {sorted(uses)} but is not marked browser")
