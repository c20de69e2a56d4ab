"""Stubs of the classes made from the engine's declarations (written by
``python scripts/stubs.py``; tests/test_kinds.py checks they are current).
"""

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from typing_extensions import Self

from motes._motes import Kind

_ArrayLike = npt.ArrayLike
_Vector = Sequence[float] | npt.NDArray[np.float64]

__all__ = ['Gravity', 'Drag', 'Springs', 'Attractor', 'Vortex', 'NBodyGravity', 'MouseSpring', 'Wind', 'Turbulence', 'Plane']

KINDS: list[dict[str, Any]]
CLASSES: dict[str, type[Kind]]

def docstring(spec: dict[str, Any]) -> str: ...
def by_scene_type(category: str) -> dict[str, dict[str, Any]]: ...
def stub_text() -> str: ...


class Gravity(Kind):
    """Uniform gravity: every particle feels ``f = m g``.

    Args:
        g: acceleration of gravity (m/s²); default: standard gravity, 9.80665 m/s² along −y.
    """

    def __new__(cls, g: _Vector | None = None) -> Self: ...
    @property
    def g(self) -> Any | None: ...


class Drag(Kind):
    """Viscous drag: ``f = −k v`` on every particle.

    Args:
        k: drag coefficient (kg/s); >= 0.
    """

    def __new__(cls, k: float = 0.1) -> Self: ...
    @property
    def k(self) -> float: ...


class Springs(Kind):
    """Damped springs between particle pairs (Witkin's formula): ``f_a = −[k_s (|Δx| − r) + k_d (Δv·Δx)/|Δx|] Δx/|Δx|``, ``f_b = −f_a``.

    Args:
        pairs: the particle index pairs, (m, 2).
        stiffness: stiffness k_s, one or one per spring (N/m); >= 0.
        damping: damping k_d, one or one per spring (N·s/m); >= 0.
        rest_lengths: rest length r, one or one per spring (m); >= 0; default: the distance when the springs are added.
    """

    def __new__(cls, pairs: _ArrayLike, stiffness: float | _ArrayLike = 100.0, damping: float | _ArrayLike = 0.0, rest_lengths: float | _ArrayLike | None = None) -> Self: ...
    @property
    def pairs(self) -> Any: ...
    @property
    def stiffness(self) -> Any: ...
    @property
    def damping(self) -> Any: ...
    @property
    def rest_lengths(self) -> Any | None: ...


class Attractor(Kind):
    """A radial field toward a centre: ``|f| = strength · d / (d² + s²)^((falloff+1)/2)``.

    Args:
        center: centre (m).
        strength: force at unit distance (negative repels) (N).
        falloff: exponent p (2: inverse square); >= 0.
        softening: softening length s (m); >= 0.
    """

    def __new__(cls, center: _Vector, strength: float = 1.0, falloff: float = 2.0, softening: float = 0.01) -> Self: ...
    @property
    def center(self) -> Any: ...
    @property
    def strength(self) -> float: ...
    @property
    def falloff(self) -> float: ...
    @property
    def softening(self) -> float: ...


class Vortex(Kind):
    """A swirl about an axis: tangential ``|f| = strength · d / (d² + s²)^((falloff+1)/2)``, ``d`` the distance from the axis; right-handed for strength > 0 (counter-clockwise in 2-D).

    Args:
        center: a point on the axis (m).
        axis: the axis direction (3-D only); default: +y, the up direction; z in 2-D.
        strength: tangential force at unit distance (N).
        falloff: exponent p; >= 0.
        softening: softening length s (m); >= 0.
    """

    def __new__(cls, center: _Vector, axis: _Vector | None = None, strength: float = 1.0, falloff: float = 1.0, softening: float = 0.01) -> Self: ...
    @property
    def center(self) -> Any: ...
    @property
    def axis(self) -> Any | None: ...
    @property
    def strength(self) -> float: ...
    @property
    def falloff(self) -> float: ...
    @property
    def softening(self) -> float: ...


class NBodyGravity(Kind):
    """Mutual gravity: ``f_i = Σ_j G m_i m_j (x_j − x_i) / (|x_j − x_i|² + ε²)^{3/2}``.

    Args:
        G: gravitational constant (m³/(kg·s²)); >= 0.
        softening: softening length ε (m); >= 0.
        method: exact sum, or a tree (n log n); one of 'all_pairs', 'barnes_hut'.
        theta: Barnes–Hut opening angle; >= 0.
    """

    def __new__(cls, G: float = 1.0, softening: float = 0.01, method: str = 'all_pairs', theta: float = 0.5) -> Self: ...
    @property
    def G(self) -> float: ...
    @property
    def softening(self) -> float: ...
    @property
    def method(self) -> str: ...
    @property
    def theta(self) -> float: ...


class MouseSpring(Kind):
    """The mouse spring: ``f = −k_s (x − p) − k_d v`` on one particle, toward a point p the user drags.

    Args:
        particle: the particle pulled.
        point: the point it is pulled toward (m).
        stiffness: spring stiffness k_s (N/m); >= 0.
        damping: damping k_d against the particle's velocity (N·s/m); >= 0.
    """

    def __new__(cls, particle: int, point: _Vector, stiffness: float = 10.0, damping: float = 0.1) -> Self: ...
    @property
    def particle(self) -> int: ...
    @property
    def point(self) -> Any: ...
    @property
    def stiffness(self) -> float: ...
    @property
    def damping(self) -> float: ...


class Wind(Kind):
    """Wind: drag toward moving air, ``f = k (w(t) − v)`` with ``w(t) = w₀ (1 + gust · sin(2π t / period))``.

    Args:
        velocity: wind velocity w₀ (m/s).
        k: drag coefficient (kg/s); >= 0.
        gust: relative gust amplitude (0: steady); >= 0.
        period: gust period (s); >= 1e-09.
    """

    def __new__(cls, velocity: _Vector, k: float = 0.1, gust: float = 0.0, period: float = 1.0) -> Self: ...
    @property
    def velocity(self) -> Any: ...
    @property
    def k(self) -> float: ...
    @property
    def gust(self) -> float: ...
    @property
    def period(self) -> float: ...


class Turbulence(Kind):
    """Turbulence: drag toward a divergence-free curl-noise flow, ``f = k (u(x, t) − v)``, ``u = ∇ × ψ`` with ``ψ`` seeded simplex noise of length scale ``length_scale`` and time scale ``time_scale``, each component of ``u`` of RMS ``amplitude`` (Bridson et al. 2007).

    Args:
        amplitude: RMS of each component of the flow velocity (m/s); >= 0.
        length_scale: size of the eddies (m); >= 1e-09.
        time_scale: how long the flow takes to change (s); >= 1e-09.
        k: drag coefficient (kg/s); >= 0.
        seed: noise seed, a whole number in [0, 2^53 - 1]; >= 0 and <= 9.0072e+15.
    """

    def __new__(cls, amplitude: float = 1.0, length_scale: float = 1.0, time_scale: float = 1.0, k: float = 0.1, seed: float = 0.0) -> Self: ...
    @property
    def amplitude(self) -> float: ...
    @property
    def length_scale(self) -> float: ...
    @property
    def time_scale(self) -> float: ...
    @property
    def k(self) -> float: ...
    @property
    def seed(self) -> float: ...


class Plane(Kind):
    """A collision plane through a point with a normal; outside is where the normal points. Witkin's response with resting contact and Coulomb friction.

    Args:
        point: a point on the plane (m).
        normal: the normal (normalised; not zero).
        restitution: coefficient of restitution k_r; >= 0 and <= 1.
        friction: Coulomb friction coefficient μ; >= 0.
        epsilon: contact distance (m); >= 0.
    """

    def __new__(cls, point: _Vector, normal: _Vector, restitution: float = 0.5, friction: float = 0.0, epsilon: float = 1e-09) -> Self: ...
    @property
    def point(self) -> Any: ...
    @property
    def normal(self) -> Any: ...
    @property
    def restitution(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def epsilon(self) -> float: ...
    def distance(self, points: _ArrayLike) -> npt.NDArray[np.float64]: ...
