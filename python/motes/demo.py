"""The default scene of ``motes run``: the lecture's system in one picture.

A spray of particles under gravity and drag bounces on a ground plane, beside
a chain of damped springs that hangs from a pinned particle and swings.

The scene is a scene file like any other, shipped in the package as
``motes/scenes/default.toml`` (:func:`path` says where it is installed);
``motes run`` with no scene runs it. Units are SI (m, s, kg).

Example::

    from motes import demo
    ps = demo.build(seed=3)                       # a ready ParticleSystem
    scene = demo.load(duration=1.0, integrator="rk4")
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

    from motes._motes import ParticleSystem
    from motes.scene import Scene

__all__ = ["SOURCE", "DefaultScene", "build", "load", "path", "text"]

SOURCE = "motes/scenes/default.toml"
"""How messages name the default scene."""


def path() -> Traversable:
    """The default scene's file in the installed package."""
    return resources.files("motes") / "scenes" / "default.toml"


def text() -> str:
    """The default scene's TOML text."""
    return path().read_text(encoding="utf-8")


def load(
    *,
    duration: float | None = None,
    dt: float | None = None,
    integrator: str | None = None,
    seed: int | None = None,
) -> Scene:
    """The default scene, validated, with the ``[simulation]`` settings given
    here in place of its own: ``duration`` (s), ``dt`` (s), ``integrator``
    and ``seed``. A bad value raises ``SceneError`` naming it."""
    from motes._errors import SceneError
    from motes.scene import Problem, Scene
    from motes.scene.document import parse_toml

    changes: dict[str, Any] = {
        k: v
        for k, v in (("duration", duration), ("dt", dt), ("integrator", integrator), ("seed", seed))
        if v is not None
    }
    if not changes:
        return Scene.from_toml(text(), source=SOURCE)
    data = parse_toml(text(), SOURCE).data
    data["simulation"].update(changes)
    try:
        return Scene.from_dict(data, source=SOURCE)
    except SceneError as e:
        # the places would be those of a JSON text nobody wrote: name the settings
        given = ", ".join(f"{k} = {v!r}" for k, v in changes.items())
        where = f"the default scene with {given}"
        raise SceneError(
            [Problem(where, None, None, p.path, p.message) for p in e.problems]
        ) from None


def build(scene: DefaultScene | None = None, seed: int = 0) -> ParticleSystem:
    """The default scene as a ready ``ParticleSystem`` at t = 0.

    Random placements and velocities come from ``seed``: the same seed gives
    the same system, bit for bit. ``scene`` (a :class:`DefaultScene`) is
    deprecated: it builds the scene of earlier releases, written in code.
    """
    from motes._motes import ParticleSystem

    if scene is not None:
        return _build_in_code(scene, seed)
    system = load(seed=seed).build()
    assert isinstance(system, ParticleSystem)
    return system


@dataclass(frozen=True)
class DefaultScene:
    """Deprecated: the settings of the default scene of earlier releases
    (SI units), which ``build(DefaultScene(...))`` still builds. The default
    scene is now the file :func:`path`; edit a copy of it instead."""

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

    def __post_init__(self) -> None:
        warnings.warn(
            "motes.demo.DefaultScene is deprecated and will be removed in the next "
            "release: the default scene is the file motes.demo.path() (copy and edit it)",
            DeprecationWarning,
            stacklevel=3,
        )


def _build_in_code(scene: DefaultScene, seed: int) -> ParticleSystem:
    """The default scene of earlier releases, as they built it."""
    import numpy as np

    from motes._kinds import Drag, Gravity, Plane, Springs
    from motes._motes import ParticleSystem

    rng = np.random.default_rng(seed)
    ps = ParticleSystem(dim=3)
    n = scene.spray_particles
    x = np.tile(np.asarray(scene.spray_origin, dtype=np.float64), (n, 1))
    x += rng.normal(0.0, 0.02, size=(n, 3))
    v = np.asarray(scene.spray_velocity) + rng.normal(0.0, scene.spray_spread, size=(n, 3))
    ps.add_particles(x, v, masses=scene.spray_mass)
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
