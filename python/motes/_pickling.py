"""Making systems and states again from what pickle stored.

``ParticleSystem.__reduce__`` gives :func:`rebuild_system` the objects the
system was given (forces, colliders, emitters, kill rules, attributes), in
the order they hold now, each force or emitter that binds to particles with
a snapshot of the particles it was bound to, the settings, and the system's
``state()``. Replaying them on a new system makes the engine's objects the
same way as the first time, and restoring the state last gives a system
that continues bitwise like the original. ``copy.deepcopy`` goes the same
way (without serialising).

``FlowSystem.__reduce__`` gives :func:`rebuild_flow` its field (the object
it was given), positions, time, rk45's next step and tolerances: all of a
flow's state.
"""

from __future__ import annotations

from typing import Any

from motes._motes import FlowSystem, ParticleSystem, State

__all__ = ["rebuild_flow", "rebuild_state", "rebuild_system"]


def rebuild_state(arrays: dict[str, Any]) -> State:
    """A ``State`` from the arguments of ``State.from_arrays``."""
    arrays = dict(arrays)
    return State.from_arrays(
        arrays.pop("positions"), arrays.pop("velocities"), arrays.pop("masses"), **arrays
    )


def rebuild_system(recipe: dict[str, Any]) -> ParticleSystem:
    """The system ``recipe`` describes (see ``ParticleSystem.__reduce__``)."""
    ps = ParticleSystem(dim=recipe["dim"], dtype=recipe["dtype"])
    # forces and emitters that bind to particles are added to the particles
    # they were bound to; the others do not look at them
    for force, bound_to in recipe["forces"]:
        if bound_to is not None:
            ps.set_state(bound_to)
        ps.add_force(force)
    for emitter, kwargs, bound_to in recipe["emitters"]:
        if bound_to is not None:
            ps.set_state(bound_to)
        ps.add_emitter(emitter, **kwargs)
    for collider in recipe["colliders"]:
        ps.add_collider(collider)
    for rule in recipe["kills"]:
        ps.add_kill_rule(rule)
    # last, so that no snapshot above drops their defaults
    for name, default in recipe["attributes"]:
        ps.add_attribute(name, default)
    ps.seed = recipe["seed"]
    ps.max_particles = recipe["max_particles"]
    ps.tolerances = recipe["tolerances"]
    ps.set_state(recipe["state"])
    return ps


def rebuild_flow(recipe: dict[str, Any]) -> FlowSystem:
    """The flow ``recipe`` describes (see ``FlowSystem.__reduce__``)."""
    flow = FlowSystem(recipe["positions"], recipe["field"], time=recipe["time"])
    flow.tolerances = tuple(recipe["tolerances"])
    flow.rk45_step = recipe["rk45_step"]
    return flow
