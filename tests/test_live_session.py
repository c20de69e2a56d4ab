"""The live viewer's session without a server or a page: its parameter panel
(derived from the scene models), parameter changes on the running system,
and the mouse spring's refusal to pull a pinned particle."""

from __future__ import annotations

import json

import numpy as np
import pytest

import motes
from motes.runner import Runner
from motes.viewer.parameters import describe_range
from motes.viewer.protocol import CommandError, parse_command
from motes.viewer.session import LiveSession, live_session_for_scene

SCENE = """
title = "a chain beside a field"
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
fps = 30
[[particles]]
name = "chain"
shape = "line"
start = [0.0, 2.0, 0.0]
end = [1.0, 2.0, 0.0]
count = 11
mass = 0.05
[[particles]]
name = "field"
shape = "box"
min = [-1.0, 0.5, -1.0]
max = [1.0, 1.5, 1.0]
count = 50
velocity_spread = 0.5
[[springs]]
kind = "chain"
set = "chain"
stiffness = 300.0
damping = 0.05
[[pins]]
set = "chain"
indices = [0]
[[forces]]
type = "gravity"
[[forces]]
type = "drag"
k = 0.2
[[forces]]
type = "attractor"
center = [0.0, 1.0, 0.0]
strength = 0.5
[[colliders]]
name = "ground"
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
restitution = 0.5
"""

# (key, the TOML line in SCENE, the new value written as TOML)
CHANGES = [
    ("forces.1.k", "k = 0.2", "k = 3.0"),
    ("forces.2.strength", "strength = 0.5", "strength = -2.0"),
    ("springs.0.stiffness", "stiffness = 300.0", "stiffness = 900.0"),
    ("springs.0.damping", "damping = 0.05", "damping = 0.5"),
    ("colliders.0.restitution", "restitution = 0.5", "restitution = 0.9"),
]


def _session() -> LiveSession:
    return live_session_for_scene(motes.Scene.from_toml(SCENE, source="chain.toml"))


def _set(session: LiveSession, key: str, value: object) -> None:
    raw = json.dumps({"type": "set", "key": key, "value": value})
    session.handle(parse_command(raw, session.dim, session.params))


def test_the_panel_lists_every_tunable_part_of_the_scene():
    keys = list(_session().params)
    assert keys == [
        "simulation.integrator",
        "simulation.dt",
        "forces.0.g",
        "forces.1.k",
        "forces.2.strength",
        "springs.0.stiffness",
        "springs.0.damping",
        "colliders.0.restitution",
        "colliders.0.friction",
        "mouse.strength",
    ]


def test_every_value_the_panel_takes_is_one_the_scene_format_takes():
    """The panel's ranges come from the models: at each end of a range, the
    panel and the scene validator agree on what is valid."""
    session = _session()
    base = json.loads(session.scene.with_model(session.scene.model).text)
    for key, p in session.params.items():
        if p["kind"] != "number":
            continue
        path = key.split(".")
        scene_key = path[0] != "mouse"  # the mouse spring's strength is the viewer's own
        for bound, side in ((p.get("min"), -1), (p.get("max"), 1)):
            if bound is None:
                continue
            exclusive = p.get("min_exclusive" if side < 0 else "max_exclusive", False)
            inside = bound - side * max(abs(bound), 1.0) * 1e-9 if exclusive else bound
            outside = bound + side * max(abs(bound), 1.0) * 1e-9 if not exclusive else bound
            parse_command(
                json.dumps({"type": "set", "key": key, "value": inside}), 3, session.params
            )
            with pytest.raises(CommandError, match="must be in"):
                parse_command(
                    json.dumps({"type": "set", "key": key, "value": outside}),
                    3,
                    session.params,
                )
            if not scene_key:
                continue
            data = json.loads(json.dumps(base))
            target = data["simulation"] if path[0] == "simulation" else data[path[0]][int(path[1])]
            target[path[-1]] = inside
            motes.Scene.from_dict(data)  # valid, or SceneError


def test_out_of_range_messages_give_the_range():
    session = _session()
    with pytest.raises(
        CommandError, match=r"springs 0: stiffness must be in \(0.0, 1000000000.0\]"
    ):
        _set(session, "springs.0.stiffness", 0.0)
    assert describe_range(session.params["forces.1.k"]) == "[0.0, 1000000000.0]"


@pytest.mark.parametrize("key, old, new", CHANGES)
def test_a_change_acts_on_the_running_system_as_the_scene_with_that_value(key, old, new):
    session = _session()
    system = session.system
    for _ in range(10):
        session.handle({"type": "step"})
    x, v, t = system.positions, system.velocities, system.time
    value = float(new.split("=")[1])
    _set(session, key, value)
    assert session.system is system, "the same system goes on: nothing was rebuilt"
    assert np.array_equal(system.positions, x) and system.time == t
    assert session.params[key]["value"] == value
    head, index, field = key.split(".")
    assert getattr(getattr(session.scene.model, head)[int(index)], field) == value
    session.handle({"type": "step"})

    # the same frame from the same state, by the scene file with the new value
    assert SCENE.count(old) == 1
    reference = motes.Scene.from_toml(SCENE.replace(old, new)).build()
    reference.positions, reference.velocities, reference.time = x, v, t
    Runner(reference, fps=30.0, frame=10).to_frame(11)
    np.testing.assert_allclose(system.positions, reference.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(system.velocities, reference.velocities, rtol=0, atol=1e-10)
    # and the change made a difference
    unchanged = motes.Scene.from_toml(SCENE).build()
    unchanged.positions, unchanged.velocities, unchanged.time = x, v, t
    Runner(unchanged, fps=30.0, frame=10).to_frame(11)
    assert not np.array_equal(unchanged.velocities, reference.velocities)


def test_gravity_and_the_integrator_change_too():
    session = _session()
    _set(session, "forces.0.g", [0.0, 0.0, 0.0])
    _set(session, "simulation.integrator", "rk4")
    assert session.runner.integrator == "rk4"
    field = slice(11, None)
    v0 = session.system.velocities[field]
    session.handle({"type": "step"})
    # no gravity: only drag, the attractor and the plane act on the field
    reference = motes.Scene.from_toml(
        SCENE.replace('type = "gravity"', 'type = "gravity"\ng = [0.0, 0.0, 0.0]').replace(
            'integrator = "symplectic_euler"', 'integrator = "rk4"'
        )
    ).build()
    Runner(reference, fps=30.0, integrator="rk4").to_frame(1)
    np.testing.assert_allclose(session.system.velocities, reference.velocities, atol=1e-12)
    assert not np.allclose(session.system.velocities[field], v0)


def test_reset_after_a_change_starts_the_changed_scene_again():
    session = _session()
    _set(session, "forces.1.k", 5.0)
    for _ in range(5):
        session.handle({"type": "step"})
    session.handle({"type": "reset"})
    assert session.system.time == 0.0 and session.frame_index == 0
    assert session.scene.model.forces[1].k == 5.0
    fresh = motes.Scene.from_toml(SCENE.replace("k = 0.2", "k = 5.0")).build()
    assert np.array_equal(session.system.positions, fresh.positions)


def test_the_mouse_spring_refuses_a_pinned_particle():
    session = _session()
    assert session.system.pinned[0]
    with pytest.raises(CommandError, match="particle 0 is pinned"):
        session.handle({"type": "grab", "id": 0, "point": [0.0, 2.5, 0.0]})
    assert session.mouse is None and session.system.n_forces == 4
    session.handle({"type": "grab", "id": 5, "point": [0.5, 2.5, 0.0]})
    assert session.mouse == 4 and session.grabbed == 5


def test_a_system_built_in_code_gets_the_run_parameters_only():
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[0.0, 1.0]])
    session = LiveSession(ps, integrator="verlet", dt=2e-3)
    assert list(session.params) == ["simulation.integrator", "simulation.dt", "mouse.strength"]
    assert session.params["simulation.integrator"]["choices"] == motes.INTEGRATORS
    flow = motes.FlowSystem([[1.0, 0.0]], motes.RotationFlow((0.0, 0.0)))
    flow_session = LiveSession(flow, integrator="rk4")
    assert "mouse.strength" not in flow_session.params, "nothing to pull in a flow"
    assert flow_session.params["simulation.integrator"]["choices"] == [
        "euler",
        "midpoint",
        "rk4",
        "rk45",
    ]


def test_the_changed_scene_keeps_its_spring_pairs_and_carries_the_new_constants():
    session = _session()
    before = session.scene.springs()
    _set(session, "springs.0.stiffness", 900.0)
    ((pairs, group),) = session.scene.spring_groups()
    assert group.stiffness == 900.0
    assert np.array_equal(pairs, before)
    assert np.array_equal(pairs, motes.Scene.from_toml(SCENE).springs())
    # the scene as text is the changed scene: loading it gives the same model
    assert motes.Scene.from_json(session.scene.text).model == session.scene.model
