"""The default scene of ``motes run``: the lecture's system in one picture.

A spray of particles under gravity and drag bounces on a ground plane, beside
a chain of damped springs that hangs from a pinned particle and swings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motes._kinds import Drag, Gravity, Plane, Springs
from motes._motes import ParticleSystem


@dataclass(frozen=True)
class DefaultScene:
    """Settings of the default scene (SI units)."""

    spray_particles: int = 2000
    spray_mass: float = 0.01  # kg
    spray_origin: tuple[float, float, float] = (-1.0, 0.3, 0.0)  # m
    spray_velocity: tuple[float, float, float] = (1.6, 3.5, 0.0)  # m/s, mean
    spray_spread: float = 0.35  # m/s, standard deviation per component
    chain_links: int = 20
    chain_mass: float = 0.05  # kg per particle
    chain_anchor: tuple[float, float, float] = (0.8, 2.0, 0.0)  # m, pinned
    chain_spacing: float = 0.05  # m
    chain_stiffness: float = 200.0  # N/m
    chain_damping: float = 0.05  # N s/m
    gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)  # m/s^2
    drag: float = 0.002  # kg/s
    restitution: float = 0.6
    friction: float = 0.3
    dt: float = 1e-3  # s
    duration: float = 4.0  # s
    integrator: str = "symplectic_euler"


def build(scene: DefaultScene = DefaultScene(), seed: int = 0) -> ParticleSystem:
    """Builds the default scene as a ready ``ParticleSystem``.

    The spray's velocities are drawn from ``numpy.random.default_rng(seed)``,
    so the same seed gives the same scene, bit for bit.
    """
    rng = np.random.default_rng(seed)
    ps = ParticleSystem(dim=3)

    # the spray: a jet from a nozzle, velocities scattered about the mean
    n = scene.spray_particles
    x = np.tile(np.asarray(scene.spray_origin, dtype=np.float64), (n, 1))
    x += rng.normal(0.0, 0.02, size=(n, 3))
    v = np.asarray(scene.spray_velocity) + rng.normal(0.0, scene.spray_spread, size=(n, 3))
    ps.add_particles(x, v, masses=scene.spray_mass)

    # the chain: laid out horizontally from its pinned anchor, so it swings
    k = scene.chain_links
    offsets = np.arange(k + 1, dtype=np.float64)[:, None] * np.array([scene.chain_spacing, 0, 0])
    chain = ps.add_particles(np.asarray(scene.chain_anchor) + offsets, masses=scene.chain_mass)
    ps.pin(chain[0])
    pairs = np.stack([chain[:-1], chain[1:]], axis=1)
    ps.add_force(Springs(pairs, stiffness=scene.chain_stiffness, damping=scene.chain_damping))

    ps.add_force(Gravity(g=scene.gravity))
    ps.add_force(Drag(k=scene.drag))
    ps.add_collider(
        Plane(
            point=(0, 0, 0),
            normal=(0, 1, 0),
            restitution=scene.restitution,
            friction=scene.friction,
        )
    )
    return ps
