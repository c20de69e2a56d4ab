"""Stubs of the classes made from the engine's declarations (written by
``python scripts/stubs.py``; tests/test_kinds.py checks they are current).
"""

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from typing_extensions import Self

from motes._motes import Kind

_ArrayLike = npt.ArrayLike
_Vector = Sequence[float] | npt.NDArray[np.float64]

__all__ = ['Gravity', 'Drag', 'Springs', 'Attractor', 'Vortex', 'NBodyGravity', 'MouseSpring', 'Wind', 'Turbulence', 'Buoyancy', 'Plane', 'Sphere', 'Box', 'Capsule', 'Cylinder', 'TriangleMesh', 'Emitter', 'Kill']

KINDS: list[dict[str, Any]]
CLASSES: dict[str, type[Kind]]

def docstring(spec: dict[str, Any]) -> str: ...
def rebuild(name: str, params: dict[str, Any]) -> Kind: ...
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


class Buoyancy(Kind):
    """Buoyancy: f = strength (a − ambient) ê along direction ê, a the particle's attribute (temperature); particles without it feel nothing.

    Args:
        strength: force per unit of the attribute above ambient (N).
        ambient: the attribute's ambient value.
        attribute: the scalar attribute it reads.
        direction: the direction of the force; default: +y.
    """

    def __new__(cls, strength: float = 1.0, ambient: float = 0.0, attribute: str = 'temperature', direction: _Vector | None = None) -> Self: ...
    @property
    def strength(self) -> float: ...
    @property
    def ambient(self) -> float: ...
    @property
    def attribute(self) -> str: ...
    @property
    def direction(self) -> Any | None: ...


class Plane(Kind):
    """A collision plane through a point with a normal; outside is where the normal points. Witkin's response with resting contact and Coulomb friction; or particles stick to it, or die on it, or die on their kill_on_hit-th bounce.

    Args:
        point: a point on the plane (m).
        normal: the normal (normalised; not zero).
        restitution: coefficient of restitution k_r; >= 0 and <= 1.
        friction: Coulomb friction coefficient μ; >= 0.
        epsilon: contact distance (m); >= 0.
        response: what a particle in contact does: bounce, stick (stop on the surface), kill (die at the end of the step) or slide (lose the normal velocity, keep the tangential one less friction); one of 'bounce', 'stick', 'kill', 'slide'.
        kill_on_hit: the impact (bounce, counted over every collider) on which a particle dies: 3 = on its third bounce; 0 = never; >= 0 and <= 1e+09.
        detection: discrete (within ε at the end of each step) or continuous (each particle's motion over the step swept against the shape, so that nothing passes through; with rk45, the impacts located on the step's continuous extension); one of 'discrete', 'continuous'.
        record_hits: record each particle's last hit in the attributes hit_time (s: the time of impact within the step for continuous detection, the end of the step for discrete; -inf before any hit), hit_position (m) and hit_normal (the shape's outward unit normal), and count the hits in hits (Houdini's hittime, hitpos, hitnml, hitnum); the step is then not fused.
        velocity: the collider's linear velocity: from where it is given at t = 0 it moves at this velocity (the response then uses the velocity relative to its surface) (m/s); default: at rest.
        angular_velocity: the collider's angular velocity (wx, wy, wz) about its reference point (a sphere's or box's centre, the middle of a capsule's or cylinder's axis, a plane's point), three numbers whatever the dimension; in 2-D (0, 0, wz) (rad/s); default: none.
        keys: keyframed motion instead of velocities: a list of keys {t, center, rotation}, times strictly ascending; center (default: as given) is where the reference point is at t, rotation (default: none) a unit quaternion (w, x, y, z) turning the collider about it from where it is given; positions linear between keys, rotations slerped, held before the first key and after the last (s, m); default: none.
    """

    def __new__(cls, point: _Vector, normal: _Vector, restitution: float = 0.5, friction: float = 0.0, epsilon: float = 1e-09, response: str = 'bounce', kill_on_hit: float = 0.0, detection: str = 'discrete', record_hits: bool = False, velocity: _Vector | None = None, angular_velocity: _Vector | None = None, keys: list[dict[str, Any]] | None = None) -> Self: ...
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
    @property
    def response(self) -> str: ...
    @property
    def kill_on_hit(self) -> float: ...
    @property
    def detection(self) -> str: ...
    @property
    def record_hits(self) -> bool: ...
    @property
    def velocity(self) -> Any | None: ...
    @property
    def angular_velocity(self) -> Any | None: ...
    @property
    def keys(self) -> list[dict[str, Any]] | None: ...
    def distance(self, points: _ArrayLike) -> npt.NDArray[np.float64]: ...


class Sphere(Kind):
    """A sphere (a circle in 2-D) of a centre and a radius; particles stay outside it, or inside it with inside = true. The plane's responses; continuous detection by default (the segment of each step against the ball grown by the particle's radius: ray-sphere).

    Args:
        center: the centre (m).
        radius: the radius (> 0) (m); >= 0.
        inside: keep the particles inside the sphere (a container) instead of outside.
        restitution: coefficient of restitution k_r; >= 0 and <= 1.
        friction: Coulomb friction coefficient μ; >= 0.
        epsilon: contact distance (m); >= 0.
        response: what a particle in contact does: bounce, stick (stop on the surface), kill (die at the end of the step) or slide (lose the normal velocity, keep the tangential one less friction); one of 'bounce', 'stick', 'kill', 'slide'.
        kill_on_hit: the impact (bounce, counted over every collider) on which a particle dies: 3 = on its third bounce; 0 = never; >= 0 and <= 1e+09.
        detection: discrete (within ε at the end of each step) or continuous (each particle's motion over the step swept against the shape, so that nothing passes through; with rk45, the impacts located on the step's continuous extension); one of 'discrete', 'continuous'.
        record_hits: record each particle's last hit in the attributes hit_time (s: the time of impact within the step for continuous detection, the end of the step for discrete; -inf before any hit), hit_position (m) and hit_normal (the shape's outward unit normal), and count the hits in hits (Houdini's hittime, hitpos, hitnml, hitnum); the step is then not fused.
        velocity: the collider's linear velocity: from where it is given at t = 0 it moves at this velocity (the response then uses the velocity relative to its surface) (m/s); default: at rest.
        angular_velocity: the collider's angular velocity (wx, wy, wz) about its reference point (a sphere's or box's centre, the middle of a capsule's or cylinder's axis, a plane's point), three numbers whatever the dimension; in 2-D (0, 0, wz) (rad/s); default: none.
        keys: keyframed motion instead of velocities: a list of keys {t, center, rotation}, times strictly ascending; center (default: as given) is where the reference point is at t, rotation (default: none) a unit quaternion (w, x, y, z) turning the collider about it from where it is given; positions linear between keys, rotations slerped, held before the first key and after the last (s, m); default: none.
    """

    def __new__(cls, center: _Vector, radius: float, inside: bool = False, restitution: float = 0.5, friction: float = 0.0, epsilon: float = 1e-09, response: str = 'bounce', kill_on_hit: float = 0.0, detection: str = 'continuous', record_hits: bool = False, velocity: _Vector | None = None, angular_velocity: _Vector | None = None, keys: list[dict[str, Any]] | None = None) -> Self: ...
    @property
    def center(self) -> Any: ...
    @property
    def radius(self) -> float: ...
    @property
    def inside(self) -> bool: ...
    @property
    def restitution(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def epsilon(self) -> float: ...
    @property
    def response(self) -> str: ...
    @property
    def kill_on_hit(self) -> float: ...
    @property
    def detection(self) -> str: ...
    @property
    def record_hits(self) -> bool: ...
    @property
    def velocity(self) -> Any | None: ...
    @property
    def angular_velocity(self) -> Any | None: ...
    @property
    def keys(self) -> list[dict[str, Any]] | None: ...


class Box(Kind):
    """A box (a rectangle in 2-D) of a centre and half sides along its own axes, turned by a unit quaternion (w, x, y, z); particles stay outside it. The plane's responses; continuous detection by default (the slab test in the box's frame, the box grown by the particle's radius).

    Args:
        center: the centre (m).
        half_extents: half the sides, along the box's axes (each > 0) (m).
        rotation: the box's orientation: a unit quaternion (w, x, y, z), rotating the box's axes from the world's; in 2-D about z only; default: (1, 0, 0, 0): axis-aligned.
        restitution: coefficient of restitution k_r; >= 0 and <= 1.
        friction: Coulomb friction coefficient μ; >= 0.
        epsilon: contact distance (m); >= 0.
        response: what a particle in contact does: bounce, stick (stop on the surface), kill (die at the end of the step) or slide (lose the normal velocity, keep the tangential one less friction); one of 'bounce', 'stick', 'kill', 'slide'.
        kill_on_hit: the impact (bounce, counted over every collider) on which a particle dies: 3 = on its third bounce; 0 = never; >= 0 and <= 1e+09.
        detection: discrete (within ε at the end of each step) or continuous (each particle's motion over the step swept against the shape, so that nothing passes through; with rk45, the impacts located on the step's continuous extension); one of 'discrete', 'continuous'.
        record_hits: record each particle's last hit in the attributes hit_time (s: the time of impact within the step for continuous detection, the end of the step for discrete; -inf before any hit), hit_position (m) and hit_normal (the shape's outward unit normal), and count the hits in hits (Houdini's hittime, hitpos, hitnml, hitnum); the step is then not fused.
        velocity: the collider's linear velocity: from where it is given at t = 0 it moves at this velocity (the response then uses the velocity relative to its surface) (m/s); default: at rest.
        angular_velocity: the collider's angular velocity (wx, wy, wz) about its reference point (a sphere's or box's centre, the middle of a capsule's or cylinder's axis, a plane's point), three numbers whatever the dimension; in 2-D (0, 0, wz) (rad/s); default: none.
        keys: keyframed motion instead of velocities: a list of keys {t, center, rotation}, times strictly ascending; center (default: as given) is where the reference point is at t, rotation (default: none) a unit quaternion (w, x, y, z) turning the collider about it from where it is given; positions linear between keys, rotations slerped, held before the first key and after the last (s, m); default: none.
    """

    def __new__(cls, center: _Vector, half_extents: _Vector, rotation: _Vector | None = None, restitution: float = 0.5, friction: float = 0.0, epsilon: float = 1e-09, response: str = 'bounce', kill_on_hit: float = 0.0, detection: str = 'continuous', record_hits: bool = False, velocity: _Vector | None = None, angular_velocity: _Vector | None = None, keys: list[dict[str, Any]] | None = None) -> Self: ...
    @property
    def center(self) -> Any: ...
    @property
    def half_extents(self) -> Any: ...
    @property
    def rotation(self) -> Any | None: ...
    @property
    def restitution(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def epsilon(self) -> float: ...
    @property
    def response(self) -> str: ...
    @property
    def kill_on_hit(self) -> float: ...
    @property
    def detection(self) -> str: ...
    @property
    def record_hits(self) -> bool: ...
    @property
    def velocity(self) -> Any | None: ...
    @property
    def angular_velocity(self) -> Any | None: ...
    @property
    def keys(self) -> list[dict[str, Any]] | None: ...


class Capsule(Kind):
    """A capsule (a stadium in 2-D): the points within a radius of the segment from a to b; particles stay outside it. The plane's responses; continuous detection by default (the segment of each step against the capsule grown by the particle's radius: two ray-sphere tests and a ray-cylinder one).

    Args:
        a: one end of the axis (m).
        b: the other end of the axis (not a) (m).
        radius: the radius (> 0) (m); >= 0.
        restitution: coefficient of restitution k_r; >= 0 and <= 1.
        friction: Coulomb friction coefficient μ; >= 0.
        epsilon: contact distance (m); >= 0.
        response: what a particle in contact does: bounce, stick (stop on the surface), kill (die at the end of the step) or slide (lose the normal velocity, keep the tangential one less friction); one of 'bounce', 'stick', 'kill', 'slide'.
        kill_on_hit: the impact (bounce, counted over every collider) on which a particle dies: 3 = on its third bounce; 0 = never; >= 0 and <= 1e+09.
        detection: discrete (within ε at the end of each step) or continuous (each particle's motion over the step swept against the shape, so that nothing passes through; with rk45, the impacts located on the step's continuous extension); one of 'discrete', 'continuous'.
        record_hits: record each particle's last hit in the attributes hit_time (s: the time of impact within the step for continuous detection, the end of the step for discrete; -inf before any hit), hit_position (m) and hit_normal (the shape's outward unit normal), and count the hits in hits (Houdini's hittime, hitpos, hitnml, hitnum); the step is then not fused.
        velocity: the collider's linear velocity: from where it is given at t = 0 it moves at this velocity (the response then uses the velocity relative to its surface) (m/s); default: at rest.
        angular_velocity: the collider's angular velocity (wx, wy, wz) about its reference point (a sphere's or box's centre, the middle of a capsule's or cylinder's axis, a plane's point), three numbers whatever the dimension; in 2-D (0, 0, wz) (rad/s); default: none.
        keys: keyframed motion instead of velocities: a list of keys {t, center, rotation}, times strictly ascending; center (default: as given) is where the reference point is at t, rotation (default: none) a unit quaternion (w, x, y, z) turning the collider about it from where it is given; positions linear between keys, rotations slerped, held before the first key and after the last (s, m); default: none.
    """

    def __new__(cls, a: _Vector, b: _Vector, radius: float, restitution: float = 0.5, friction: float = 0.0, epsilon: float = 1e-09, response: str = 'bounce', kill_on_hit: float = 0.0, detection: str = 'continuous', record_hits: bool = False, velocity: _Vector | None = None, angular_velocity: _Vector | None = None, keys: list[dict[str, Any]] | None = None) -> Self: ...
    @property
    def a(self) -> Any: ...
    @property
    def b(self) -> Any: ...
    @property
    def radius(self) -> float: ...
    @property
    def restitution(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def epsilon(self) -> float: ...
    @property
    def response(self) -> str: ...
    @property
    def kill_on_hit(self) -> float: ...
    @property
    def detection(self) -> str: ...
    @property
    def record_hits(self) -> bool: ...
    @property
    def velocity(self) -> Any | None: ...
    @property
    def angular_velocity(self) -> Any | None: ...
    @property
    def keys(self) -> list[dict[str, Any]] | None: ...


class Cylinder(Kind):
    """A capped cylinder of axis from a to b and a radius (in 2-D, the rectangle of length |b - a| and width 2 radius along the axis); particles stay outside it. The plane's responses; continuous detection by default (ray-cylinder and the slab of the caps, grown by the particle's radius).

    Args:
        a: the centre of one cap (m).
        b: the centre of the other cap (not a) (m).
        radius: the radius (> 0) (m); >= 0.
        restitution: coefficient of restitution k_r; >= 0 and <= 1.
        friction: Coulomb friction coefficient μ; >= 0.
        epsilon: contact distance (m); >= 0.
        response: what a particle in contact does: bounce, stick (stop on the surface), kill (die at the end of the step) or slide (lose the normal velocity, keep the tangential one less friction); one of 'bounce', 'stick', 'kill', 'slide'.
        kill_on_hit: the impact (bounce, counted over every collider) on which a particle dies: 3 = on its third bounce; 0 = never; >= 0 and <= 1e+09.
        detection: discrete (within ε at the end of each step) or continuous (each particle's motion over the step swept against the shape, so that nothing passes through; with rk45, the impacts located on the step's continuous extension); one of 'discrete', 'continuous'.
        record_hits: record each particle's last hit in the attributes hit_time (s: the time of impact within the step for continuous detection, the end of the step for discrete; -inf before any hit), hit_position (m) and hit_normal (the shape's outward unit normal), and count the hits in hits (Houdini's hittime, hitpos, hitnml, hitnum); the step is then not fused.
        velocity: the collider's linear velocity: from where it is given at t = 0 it moves at this velocity (the response then uses the velocity relative to its surface) (m/s); default: at rest.
        angular_velocity: the collider's angular velocity (wx, wy, wz) about its reference point (a sphere's or box's centre, the middle of a capsule's or cylinder's axis, a plane's point), three numbers whatever the dimension; in 2-D (0, 0, wz) (rad/s); default: none.
        keys: keyframed motion instead of velocities: a list of keys {t, center, rotation}, times strictly ascending; center (default: as given) is where the reference point is at t, rotation (default: none) a unit quaternion (w, x, y, z) turning the collider about it from where it is given; positions linear between keys, rotations slerped, held before the first key and after the last (s, m); default: none.
    """

    def __new__(cls, a: _Vector, b: _Vector, radius: float, restitution: float = 0.5, friction: float = 0.0, epsilon: float = 1e-09, response: str = 'bounce', kill_on_hit: float = 0.0, detection: str = 'continuous', record_hits: bool = False, velocity: _Vector | None = None, angular_velocity: _Vector | None = None, keys: list[dict[str, Any]] | None = None) -> Self: ...
    @property
    def a(self) -> Any: ...
    @property
    def b(self) -> Any: ...
    @property
    def radius(self) -> float: ...
    @property
    def restitution(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def epsilon(self) -> float: ...
    @property
    def response(self) -> str: ...
    @property
    def kill_on_hit(self) -> float: ...
    @property
    def detection(self) -> str: ...
    @property
    def record_hits(self) -> bool: ...
    @property
    def velocity(self) -> Any | None: ...
    @property
    def angular_velocity(self) -> Any | None: ...
    @property
    def keys(self) -> list[dict[str, Any]] | None: ...


class TriangleMesh(Kind):
    """A triangle mesh (3-D): vertices and triangles of three vertex indices each. A watertight, consistently oriented mesh is a solid (outside where the normals (v1 - v0) x (v2 - v0) point; inside by the angle-weighted pseudo-normal of the nearest feature); any other is an open sheet that keeps particles on the side they come from. The plane's responses; continuous detection by default (the segment of each step swept against the triangles grown by the particle's radius, through a bounding-volume hierarchy).

    Args:
        vertices: the vertices, (n, 3), finite (m).
        triangles: the triangles, (m, 3): indices into the vertices, corners counter-clockwise seen from outside; none degenerate.
        restitution: coefficient of restitution k_r; >= 0 and <= 1.
        friction: Coulomb friction coefficient μ; >= 0.
        epsilon: contact distance (m); >= 0.
        response: what a particle in contact does: bounce, stick (stop on the surface), kill (die at the end of the step) or slide (lose the normal velocity, keep the tangential one less friction); one of 'bounce', 'stick', 'kill', 'slide'.
        kill_on_hit: the impact (bounce, counted over every collider) on which a particle dies: 3 = on its third bounce; 0 = never; >= 0 and <= 1e+09.
        detection: discrete (within ε at the end of each step) or continuous (each particle's motion over the step swept against the shape, so that nothing passes through; with rk45, the impacts located on the step's continuous extension); one of 'discrete', 'continuous'.
        record_hits: record each particle's last hit in the attributes hit_time (s: the time of impact within the step for continuous detection, the end of the step for discrete; -inf before any hit), hit_position (m) and hit_normal (the shape's outward unit normal), and count the hits in hits (Houdini's hittime, hitpos, hitnml, hitnum); the step is then not fused.
        velocity: the collider's linear velocity: from where it is given at t = 0 it moves at this velocity (the response then uses the velocity relative to its surface) (m/s); default: at rest.
        angular_velocity: the collider's angular velocity (wx, wy, wz) about its reference point (a sphere's or box's centre, the middle of a capsule's or cylinder's axis, a plane's point), three numbers whatever the dimension; in 2-D (0, 0, wz) (rad/s); default: none.
        keys: keyframed motion instead of velocities: a list of keys {t, center, rotation}, times strictly ascending; center (default: as given) is where the reference point is at t, rotation (default: none) a unit quaternion (w, x, y, z) turning the collider about it from where it is given; positions linear between keys, rotations slerped, held before the first key and after the last (s, m); default: none.
    """

    def __new__(cls, vertices: _ArrayLike, triangles: _ArrayLike, restitution: float = 0.5, friction: float = 0.0, epsilon: float = 1e-09, response: str = 'bounce', kill_on_hit: float = 0.0, detection: str = 'continuous', record_hits: bool = False, velocity: _Vector | None = None, angular_velocity: _Vector | None = None, keys: list[dict[str, Any]] | None = None) -> Self: ...
    @property
    def vertices(self) -> Any: ...
    @property
    def triangles(self) -> Any: ...
    @property
    def restitution(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def epsilon(self) -> float: ...
    @property
    def response(self) -> str: ...
    @property
    def kill_on_hit(self) -> float: ...
    @property
    def detection(self) -> str: ...
    @property
    def record_hits(self) -> bool: ...
    @property
    def velocity(self) -> Any | None: ...
    @property
    def angular_velocity(self) -> Any | None: ...
    @property
    def keys(self) -> list[dict[str, Any]] | None: ...
    @classmethod
    def from_file(cls, path: str | os.PathLike[str], **params: Any) -> Self: ...


class Emitter(Kind):
    """A source of particles: a rate (the j-th born at start + j/rate, never drifting) and bursts, from a point, sphere, box, disc or segment that may move, launched in a cone at a speed; with a mass, radius, lifetime, colour and attributes. With per_death > 0 it emits where the particles it answers die, inheriting their velocity.

    Args:
        rate: particles born per second (1/s); >= 0.
        start: when emission starts (s).
        stop: when emission stops (s); default: never.
        burst_times: times of bursts after start, ascending, within one period (s); >= 0; default: no bursts.
        burst_counts: particles of each burst (one for all, or one per time); >= 0.
        burst_period: bursts repeat with this period (0: once) (s); >= 0.
        source: where particles are born: at position, in (or on) a sphere or disc of radius size, in a box of half_extents, on the segment from position to end, at a mesh's points or on its triangles (area-weighted; the mesh is given to add_emitter, or as mesh_points / mesh_vertices and mesh_triangles in scenes); one of 'point', 'sphere', 'box', 'disc', 'segment', 'points', 'triangles'.
        position: the point, the centre of the sphere, box or disc, or the segment's start (for emission on death: the offset from the dead particle) (m); default: the origin.
        end: the segment's end (m); default: required for a segment.
        size: radius of the sphere or disc (m); >= 0.
        half_extents: half the box's sides (m); default: required for a box.
        surface: a sphere's volume or surface; one of 'volume', 'surface'.
        normal: the disc's normal; default: +y.
        direction: the launch direction; default: +y.
        cone: half-angle of the cone of launch directions (π: every direction) (rad); >= 0 and <= 3.14159.
        speed: mean launch speed (m/s); >= 0.
        speed_spread: spread of the launch speed (m/s); >= 0.
        speed_distribution: of the speed: constant, uniform (mean ± spread) or normal (standard deviation spread); one of 'constant', 'uniform', 'normal'.
        launch: launch about direction, or about the source's surface normal; one of 'direction', 'normal'.
        inherit: fraction of the emitter's velocity (or the dead particle's) added to the launch.
        velocity: the emitter's own velocity: the source moves with it from start (m/s); default: at rest.
        mass: mass of each particle (kg); >= 0.
        particle_radius: radius of each particle (m); >= 0; default: none.
        lifetime: mean lifetime (s); >= 0; default: immortal.
        lifetime_spread: spread of the lifetime (s); >= 0.
        lifetime_distribution: of the lifetime: constant, uniform (mean ± spread) or normal (standard deviation spread, at most the mean); one of 'constant', 'uniform', 'normal'.
        color: RGB colour of each particle, in [0, 1]; >= 0 and <= 1; default: none.
        per_death: particles born where each particle it answers dies (0: emits by rate and bursts); >= 0.
    """

    def __new__(cls, rate: float = 0.0, start: float = 0.0, stop: float | None = None, burst_times: float | _ArrayLike | None = None, burst_counts: float | _ArrayLike = 1.0, burst_period: float = 0.0, source: str = 'point', position: _Vector | None = None, end: _Vector | None = None, size: float = 0.0, half_extents: _Vector | None = None, surface: str = 'volume', normal: _Vector | None = None, direction: _Vector | None = None, cone: float = 0.0, speed: float = 0.0, speed_spread: float = 0.0, speed_distribution: str = 'uniform', launch: str = 'direction', inherit: float = 0.0, velocity: _Vector | None = None, mass: float = 1.0, particle_radius: float | None = None, lifetime: float | None = None, lifetime_spread: float = 0.0, lifetime_distribution: str = 'constant', color: float | _ArrayLike | None = None, per_death: float = 0.0) -> Self: ...
    @property
    def rate(self) -> float: ...
    @property
    def start(self) -> float: ...
    @property
    def stop(self) -> float | None: ...
    @property
    def burst_times(self) -> Any | None: ...
    @property
    def burst_counts(self) -> Any: ...
    @property
    def burst_period(self) -> float: ...
    @property
    def source(self) -> str: ...
    @property
    def position(self) -> Any | None: ...
    @property
    def end(self) -> Any | None: ...
    @property
    def size(self) -> float: ...
    @property
    def half_extents(self) -> Any | None: ...
    @property
    def surface(self) -> str: ...
    @property
    def normal(self) -> Any | None: ...
    @property
    def direction(self) -> Any | None: ...
    @property
    def cone(self) -> float: ...
    @property
    def speed(self) -> float: ...
    @property
    def speed_spread(self) -> float: ...
    @property
    def speed_distribution(self) -> str: ...
    @property
    def launch(self) -> str: ...
    @property
    def inherit(self) -> float: ...
    @property
    def velocity(self) -> Any | None: ...
    @property
    def mass(self) -> float: ...
    @property
    def particle_radius(self) -> float | None: ...
    @property
    def lifetime(self) -> float | None: ...
    @property
    def lifetime_spread(self) -> float: ...
    @property
    def lifetime_distribution(self) -> str: ...
    @property
    def color(self) -> Any | None: ...
    @property
    def per_death(self) -> float: ...


class Kill(Kind):
    """A kill rule: at the end of every step, the particles inside or outside a box (min, max) or a sphere (center, radius), behind a plane (point, normal), or slower than speed die.

    Args:
        region: which particles die; one of 'inside_box', 'outside_box', 'inside_sphere', 'outside_sphere', 'below_plane', 'slower_than'.
        min: the box's lowest corner (m); default: required for a box.
        max: the box's highest corner (m); default: required for a box.
        center: the sphere's centre (m); default: required for a sphere.
        radius: the sphere's radius (m); >= 0; default: required for a sphere.
        point: a point on the plane (m); default: required for a plane.
        normal: the plane's normal, pointing to where particles live; default: required for a plane.
        speed: particles slower than this die (m/s); >= 0; default: required for slower_than.
    """

    def __new__(cls, region: str, min: _Vector | None = None, max: _Vector | None = None, center: _Vector | None = None, radius: float | None = None, point: _Vector | None = None, normal: _Vector | None = None, speed: float | None = None) -> Self: ...
    @property
    def region(self) -> str: ...
    @property
    def min(self) -> Any | None: ...
    @property
    def max(self) -> Any | None: ...
    @property
    def center(self) -> Any | None: ...
    @property
    def radius(self) -> float | None: ...
    @property
    def point(self) -> Any | None: ...
    @property
    def normal(self) -> Any | None: ...
    @property
    def speed(self) -> float | None: ...
