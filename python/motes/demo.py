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

from importlib import resources
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

    from motes._motes import ParticleSystem
    from motes.scene import Scene

__all__ = ["SOURCE", "build", "load", "path", "text"]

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


def build(seed: int = 0) -> ParticleSystem:
    """The default scene as a ready ``ParticleSystem`` at t = 0.

    Random placements and velocities come from ``seed``: the same seed gives
    the same system, bit for bit.
    """
    from motes._motes import ParticleSystem

    system = load(seed=seed).build()
    assert isinstance(system, ParticleSystem)
    return system
