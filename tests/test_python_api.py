"""The Python API without traps: baking and running systems built in code,
read-only state arrays and indexed setters, pickle and deepcopy, errors,
the default integrators' rule, potentials, and scipy's solve_ivp convention.

Each behaviour is checked against something independent: a closed form,
numpy's own indexing, a run of the original system, a finite-difference
gradient, or scipy itself.
"""

from __future__ import annotations

import copy
import inspect
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import motes
from motes.runner import Frame

ROOT = Path(__file__).resolve().parent.parent
G = 9.81


def _falling(n: int = 5) -> motes.ParticleSystem:
    ps = motes.ParticleSystem(dim=3)
    rng = np.random.default_rng(3)
    ps.add_particles(rng.normal(size=(n, 3)), rng.normal(size=(n, 3)))
    ps.add_force(motes.Gravity(g=(0.0, -G, 0.0)))
    return ps


def _busy(dtype: str = "float64") -> motes.ParticleSystem:
    """Springs with derived rest lengths, a pin, drag, a plane, an emitter
    with a kill rule, an attribute, and particles removed after the springs
    were made: everything a copy has to make again."""
    ps = motes.ParticleSystem(dim=3, dtype=dtype)
    rng = np.random.default_rng(7)
    ps.add_particles(rng.normal(size=(30, 3)), rng.normal(size=(30, 3)), rng.uniform(0.5, 2, 30))
    ps.add_attribute("heat", 2.5)
    ps.add_force(motes.Gravity())
    ps.add_force(motes.Springs(pairs=[[i, i + 1] for i in range(29)], stiffness=40.0))
    ps.add_force(motes.Drag(k=0.05))
    ps.add_collider(motes.Plane(point=(0, -2, 0), normal=(0, 1, 0), restitution=0.6))
    ps.add_emitter(
        motes.Emitter(position=(0, 1, 0), rate=200.0, lifetime=0.3, speed=1.0, cone=0.5),
        attributes={"heat": 7.0},
    )
    ps.add_kill_rule(motes.Kill(region="below_plane", point=(0, -1.5, 0), normal=(0, 1, 0)))
    ps.pin([0])
    ps.seed = 42
    ps.step(1e-3, steps=150)
    ps.remove_particles([4, 11])
    ps.step(1e-3, "rk45", steps=20, rtol=1e-7, atol=1e-10)
    return ps


def _same(a: motes.ParticleSystem, b: motes.ParticleSystem) -> bool:
    return (
        a.time == b.time
        and np.array_equal(a.ids, b.ids)
        and np.array_equal(a.positions, b.positions)
        and np.array_equal(a.velocities, b.velocities)
        and np.array_equal(a.masses, b.masses)
        and np.array_equal(a.pinned, b.pinned)
        and np.array_equal(a.springs, b.springs)
        and a.rk45_step == b.rk45_step
        and all(np.array_equal(a.attribute(k), b.attribute(k)) for k in a.attribute_names)
        and a.attribute_names == b.attribute_names
    )


# -- point 11: baking and running a system built in code ----------------------


def test_a_system_built_in_code_bakes_frames_that_follow_the_free_fall(tmp_path: Path) -> None:
    ps = _falling()
    x0, v0 = ps.positions.copy(), ps.velocities.copy()
    twin = copy.deepcopy(ps)
    bake = motes.bake(ps, tmp_path / "fall", 1.0, 30)
    assert bake.complete and len(bake) == 31
    assert bake.manifest["fps"] == 30 and bake.n == 5
    up = np.array([0.0, 1.0, 0.0])
    for frame in bake:
        t = frame.time
        assert t == pytest.approx(frame.index / 30, abs=1e-12)
        exact = x0 + v0 * t - 0.5 * G * t**2 * up
        np.testing.assert_allclose(frame.positions, exact, rtol=1e-9, atol=1e-9)
    # the same steps as the frame loop of run(): the same bits
    seen = twin.run(1.0, 30, callback=lambda s, f: s.positions.copy())
    assert len(seen) == 31
    for frame, x in zip(bake, seen, strict=True):
        assert np.array_equal(frame.positions, x)
    assert _same(ps, twin)


def test_a_bake_of_a_system_keeps_its_springs_and_says_it_has_no_scene(tmp_path: Path) -> None:
    ps = _busy()
    ids = ps.ids.copy()
    springs = ps.springs.copy()
    bake = motes.bake(ps, tmp_path / "b", 0.1, 50, integrator="symplectic_euler", dt=1e-3)
    assert np.array_equal(bake.spring_ids, ids[springs].astype(np.uint64))
    with pytest.raises(motes.BakeError, match="built in Python"):
        _ = bake.scene
    with pytest.raises(motes.BakeError, match="cannot be resumed"):
        motes.resume(tmp_path / "b")
    # the last frame is a checkpoint: the system continues from it
    assert np.array_equal(bake[-1].positions, ps.positions)


def test_a_bake_of_a_system_exports_and_views_like_any_other(tmp_path: Path) -> None:
    from plyfile import PlyData

    from motes.viewer.session import BakeSession

    ps = _busy()
    bake = motes.bake(ps, tmp_path / "b", 0.04, 50)
    assert not bake.has_scene
    out = motes.export(bake, "ply", tmp_path / "ply")
    files = sorted(out.glob("frame_*.ply"))
    assert len(files) == len(bake) == 3
    assert (out / "colliders.ply").is_file()  # the plane, which does not move
    last = PlyData.read(str(files[-1]))["vertex"]
    assert np.array_equal(np.c_[last["x"], last["y"], last["z"]], bake[-1].positions)
    session = BakeSession(motes.open_bake(tmp_path / "b"))
    assert session.info["frames"] == 3
    assert session.info["colliders"] == [
        {"type": "plane", "point": [0.0, -2.0, 0.0], "normal": [0.0, 1.0, 0.0]}
    ]
    assert session.info["springs"] == len(bake.spring_ids)


def test_bake_refuses_what_does_not_fit(tmp_path: Path) -> None:
    ps = _falling()
    with pytest.raises(motes.InputError, match="duration"):
        motes.bake(ps, tmp_path / "a")
    with pytest.raises(motes.InputError, match="needs dt"):
        motes.bake(ps, tmp_path / "a", 1.0, 10, integrator="rk4")
    with pytest.raises(motes.InputError, match="fps"):
        motes.bake(ps, tmp_path / "a", 1.0, 0)
    assert not (tmp_path / "a").exists()  # nothing written
    scene = motes.Scene.load(ROOT / "scenes" / "vortex.toml")
    with pytest.raises(motes.InputError, match=r"\[simulation\]"):
        motes.bake(scene, tmp_path / "s", 1.0, 30)


def test_run_calls_back_at_each_frame_and_the_callback_can_steer() -> None:
    ps = _falling(1)
    ps.velocities = np.zeros((1, 3))
    y0 = ps.positions[0, 1]

    def steer(system: motes.ParticleSystem, frame: Frame) -> tuple[int, float, float]:
        if frame.index == 5:  # stop and go up at 2 m/s from here
            system.set_velocities(0, (0.0, 2.0, 0.0))
        return frame.index, frame.time, float(system.positions[0, 1])

    out = ps.run(1.0, 10, callback=steer)
    assert [k for k, _, _ in out] == list(range(11))
    for k, t, y in out:
        assert t == pytest.approx(k / 10, abs=1e-12)
        if k <= 5:
            assert y == pytest.approx(y0 - 0.5 * G * t**2, abs=1e-9)
        else:
            s = t - 0.5
            assert y == pytest.approx(y0 - 0.5 * G * 0.25 + 2.0 * s - 0.5 * G * s**2, abs=1e-9)
    assert ps.time == pytest.approx(1.0)


def test_frames_is_an_iterator_that_stops_when_the_loop_does() -> None:
    ps = _falling()
    frames = ps.frames(2.0, 20, integrator="verlet", dt=1e-3)
    for frame in frames:
        assert frame.steps == (0 if frame.index == 0 else 50)
        if frame.index == 3:
            break
    assert ps.time == pytest.approx(3 / 20)
    with pytest.raises(motes.InputError, match="fps"):
        ps.frames(1.0, -1.0)


# -- point 12: read-only state arrays, indexed setters, pickle, deepcopy -------


def test_the_state_arrays_are_read_only_so_a_write_raises_instead_of_doing_nothing() -> None:
    ps = _busy()
    before = ps.positions.copy()
    with pytest.raises(ValueError, match="read-only"):
        ps.positions[0, 1] = 5.0
    assert np.array_equal(ps.positions, before)
    arrays = {
        "positions": ps.positions,
        "velocities": ps.velocities,
        "masses": ps.masses,
        "pinned": ps.pinned,
        "ids": ps.ids,
        "springs": ps.springs,
        "ages": ps.ages,
        "lifetimes": ps.lifetimes,
        "attribute": ps.attribute("heat"),
        "attributes[]": ps.attributes["heat"],
    }
    state = ps.state()
    arrays |= {f"state.{k}": getattr(state, k) for k in ("positions", "velocities", "masses")}
    arrays["flow.positions"] = motes.FlowSystem(
        np.zeros((2, 2)), motes.UniformFlow((1, 0))
    ).positions
    for name, a in arrays.items():
        assert not a.flags.writeable, name
    # what is computed, not held, stays writeable
    assert ps.compute_forces().flags.writeable and ps.momentum().flags.writeable


def test_indexed_setters_change_the_rows_numpy_indexing_names() -> None:
    ps = _busy()
    idx = np.array([3, 7, 3, 20])
    rows = np.arange(12, dtype=float).reshape(4, 3)
    x = ps.positions.copy()
    x[idx] = rows  # numpy's rule: a repeated index takes its last row
    ps.set_positions(idx, rows)
    assert np.array_equal(ps.positions, x)
    ps.set_positions(5, (1.0, 2.0, 3.0))
    assert np.array_equal(ps.positions[5], [1.0, 2.0, 3.0])
    # pinned particles keep zero velocity
    v = ps.velocities.copy()
    ps.set_velocities([0, 1], (4.0, 5.0, 6.0))
    v[1] = (4.0, 5.0, 6.0)
    assert np.array_equal(ps.velocities, v)
    m = ps.masses.copy()
    ps.set_masses([2, 9], [3.0, 4.0])
    m[[2, 9]] = [3.0, 4.0]
    assert np.array_equal(ps.masses, m)
    heat = np.array(ps.attribute("heat"))
    ps.set_attribute("heat", [1.5, 2.5], indices=[8, 1])
    heat[[8, 1]] = [1.5, 2.5]
    assert np.array_equal(ps.attribute("heat"), heat)
    ps.set_attribute("heat", 9.0, indices=np.array([0, 3]))
    heat[[0, 3]] = 9.0
    assert np.array_equal(ps.attribute("heat"), heat)
    with pytest.raises(motes.ParticleIndexError):
        ps.set_attribute("heat", 1.0, indices=[ps.n])
    with pytest.raises(motes.InputError, match=r"attribute \"heat\"\[2\] is not finite"):
        ps.set_attribute("heat", [1.0, np.nan], indices=[0, 2])
    assert np.array_equal(ps.attribute("heat"), heat)
    # nothing changes when anything is wrong
    before = ps.state()
    with pytest.raises(motes.ParticleIndexError):
        ps.set_positions([1, ps.n], np.zeros((2, 3)))
    with pytest.raises(motes.InputError, match="shape"):
        ps.set_velocities([1, 2], np.zeros((3, 3)))
    with pytest.raises(motes.InputError):
        ps.set_positions([1], [[np.nan, 0.0, 0.0]])
    with pytest.raises(motes.InputError):
        ps.set_masses([1, 2], [1.0, -1.0])
    for k in ("positions", "velocities", "masses"):
        assert np.array_equal(getattr(ps, k), getattr(before, k))


@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copy_continues_bitwise_like_the_original(how: str, dtype: str) -> None:
    ps = _busy(dtype)
    twin = pickle.loads(pickle.dumps(ps)) if how == "pickle" else copy.deepcopy(ps)
    assert _same(ps, twin)
    assert twin.n_forces == ps.n_forces and twin.n_emitters == 1 and twin.seed == 42
    assert twin.tolerances == ps.tolerances
    for integrator in ("symplectic_euler", "rk45", "verlet", "rk4"):
        ps.step(2e-3, integrator, steps=60)
        twin.step(2e-3, integrator, steps=60)
        assert _same(ps, twin), integrator
    # the copy is a copy: changing it leaves the original alone
    twin.set_positions(1, (9.0, 9.0, 9.0))
    assert not np.array_equal(ps.positions[1], twin.positions[1])
    # and a copy of a copy is the same again
    again = pickle.loads(pickle.dumps(twin))
    twin.step(1e-3, steps=10)
    again.step(1e-3, steps=10)
    assert _same(twin, again)


def _wind(x: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
    return np.tile([0.5 * math.sin(t), 0.0, 0.0], (len(x), 1))


def test_a_module_level_callback_pickles_and_a_lambda_says_why_not() -> None:
    ps = _falling()
    ps.add_force(_wind)
    ps.add_force(motes.ForceField(_wind))
    twin = pickle.loads(pickle.dumps(ps))
    ps.step(1e-3, steps=50)
    twin.step(1e-3, steps=50)
    assert _same(ps, twin)
    ps.add_force(lambda x, v, t: np.zeros_like(x))
    with pytest.raises((pickle.PicklingError, AttributeError)):
        pickle.dumps(ps)
    deep = copy.deepcopy(ps)  # shares the lambda
    ps.step(1e-3, steps=5)
    deep.step(1e-3, steps=5)
    assert _same(ps, deep)


def test_a_copy_keeps_what_was_given_not_what_the_caller_changed_since() -> None:
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((3, 3)))
    given = {"heat": 1.0}
    ps.add_attribute("heat", 2.0)
    ps.add_emitter(motes.Emitter(position=(0, 0, 0), rate=50.0), attributes=given)
    given["heat"] = 5.0  # after the fact: the system's emitter keeps 1.0
    ps.step(1e-2, steps=10)
    twin = pickle.loads(pickle.dumps(ps))
    ps.step(1e-2, steps=10)
    twin.step(1e-2, steps=10)
    assert _same(ps, twin) and 5.0 not in ps.attribute("heat")


def test_forces_colliders_and_states_pickle_with_their_parameters() -> None:
    objects = [
        motes.Gravity(g=(0.0, -3.0, 1.0)),
        motes.Springs(pairs=[[0, 1], [1, 2]], stiffness=[5.0, 6.0], rest_lengths=[0.5, 0.25]),
        motes.Attractor(center=(1.0, 2.0, 3.0), strength=0.3, falloff=1.5),
        motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=0.25, friction=0.1),
        motes.Sphere(center=(0, 0, 0), radius=2.0, inside=True),
        motes.Emitter(position=(0, 1, 0), rate=10.0),
    ]
    for obj in objects:
        back = pickle.loads(pickle.dumps(obj))
        assert type(back) is type(obj) and repr(back) == repr(obj)
        assert copy.deepcopy(obj) is obj  # immutable
    state = _busy("float32").state()
    back = pickle.loads(pickle.dumps(state))
    for k in ("positions", "velocities", "masses", "pinned", "ids", "carry"):
        assert np.array_equal(getattr(back, k), getattr(state, k)), k
    assert back.time == state.time and back.rk45_step == state.rk45_step
    assert back.next_id == state.next_id


# -- point 13: errors and defaults ---------------------------------------------


@pytest.mark.parametrize(
    "call",
    [
        lambda ps: ps.add_particles(np.zeros((2, 2))),
        lambda ps: ps.add_particles(np.zeros((2, 3)), velocities=np.zeros((3, 3))),
        lambda ps: ps.add_particles(np.zeros((2, 3)), masses=np.ones(3)),
        lambda ps: ps.add_force(motes.Springs(pairs=np.zeros((3, 3), dtype=int))),
        lambda ps: setattr(ps, "positions", np.zeros((4, 3))),
        lambda ps: setattr(ps, "velocities", np.zeros((1, 2))),
        lambda ps: setattr(ps, "masses", np.ones(7)),
        lambda ps: ps.set_positions([0, 1], np.zeros((2, 2))),
    ],
)
def test_shape_errors_are_input_errors(call: object) -> None:
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((2, 3)))
    with pytest.raises(motes.InputError, match="shape") as e:
        call(ps)  # type: ignore[operator]
    assert isinstance(e.value, motes.MotesError) and isinstance(e.value, ValueError)


def _default(f: object, name: str = "integrator") -> object:
    text = getattr(f, "__text_signature__", None)
    if text:
        sig = inspect.Signature.from_callable(f)  # type: ignore[arg-type]
    else:
        sig = inspect.signature(f)  # type: ignore[arg-type]
    return sig.parameters[name].default


def test_the_default_integrators_follow_one_rule() -> None:
    """A call given a duration: rk45; a call given a step dt: the system's
    fixed-step default (symplectic_euler for a second-order system, rk4 for
    a first-order one)."""
    ps = _falling()
    flow = motes.FlowSystem(np.zeros((1, 2)), motes.UniformFlow((1.0, 0.0)))
    duration_calls = [ps.advance, flow.advance, ps.run, ps.frames]
    for call in duration_calls:
        assert _default(call) == "rk45", call
    assert _default(motes.solve_ivp, "method") == "rk45"
    assert _default(ps.step) == "symplectic_euler"
    assert _default(flow.step) == "rk4"
    assert _default(motes.integrate) == "rk4"
    assert "symplectic_euler" not in motes._motes.FIRST_ORDER_INTEGRATORS
    # and the rule is written where users read it
    for doc in (ROOT / "README.md", ROOT / "docs" / "python.md"):
        assert "default integrator" in doc.read_text().lower(), doc


@pytest.mark.parametrize("falloff", [0.0, 0.5, 1.0, 2.0])
def test_the_attractor_potential_is_minus_the_integral_of_its_force(falloff: float) -> None:
    ps = motes.ParticleSystem(dim=3)
    rng = np.random.default_rng(int(falloff * 10))
    ps.add_particles(rng.normal(size=(4, 3)))
    ps.add_force(
        motes.Attractor(center=(0.2, -0.1, 0.3), strength=0.7, falloff=falloff, softening=0.2)
    )
    assert ps.forces_without_potential == []
    f = ps.compute_forces()
    x = ps.positions.copy()
    h = 1e-6
    for i in range(4):
        for c in range(3):
            up, down = x.copy(), x.copy()
            up[i, c] += h
            down[i, c] -= h
            ps.positions = up
            e_up = ps.potential_energy()
            ps.positions = down
            e_down = ps.potential_energy()
            assert -(e_up - e_down) / (2 * h) == pytest.approx(f[i, c], rel=1e-6, abs=1e-8)
    ps.positions = x
    if falloff > 1:  # zero at infinity
        far = motes.ParticleSystem(dim=3)
        far.add_particles([[1e9, 0.0, 0.0]])
        far.add_force(motes.Attractor(center=(0, 0, 0), strength=0.7, falloff=falloff))
        assert abs(far.potential_energy()) < 1e-6


def test_an_orbit_about_an_attractor_conserves_energy() -> None:
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles([[1.0, 0.0]], [[0.0, 0.8]], masses=0.5)
    ps.add_force(motes.Attractor(center=(0.0, 0.0), strength=0.4, falloff=2.0, softening=0.05))
    e0 = ps.energy(strict=True)
    assert e0 != pytest.approx(ps.kinetic_energy())  # the potential is counted
    energies = []
    for _ in range(40):
        ps.advance(0.1, rtol=1e-10, atol=1e-12)
        energies.append(ps.energy(strict=True))
    assert np.allclose(energies, e0, rtol=1e-7, atol=0)


def test_energy_says_which_forces_have_no_potential() -> None:
    ps = _falling()
    ps.add_force(motes.Drag(k=0.1))
    ps.add_force(motes.Vortex(center=(0.0, 0.0, 0.0), strength=0.2))
    assert ps.forces_without_potential == ["Drag (force 1)", "Vortex (force 2)"]
    ps.energy()  # the conservative part, as documented
    with pytest.raises(motes.InputError, match=r"Drag \(force 1\), Vortex \(force 2\) have no"):
        ps.energy(strict=True)
    # the vortex's work around the axis is not zero: no potential exists
    ring = motes.ParticleSystem(dim=2)
    angles = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring.add_particles(np.c_[np.cos(angles), np.sin(angles)])
    ring.add_force(motes.Vortex(center=(0.0, 0.0), strength=0.2, falloff=1.0, softening=0.0))
    f = ring.compute_forces()
    tangent = np.c_[-np.sin(angles), np.cos(angles)]
    work = np.sum(f * tangent) * (2 * np.pi / len(angles))
    assert work == pytest.approx(2 * np.pi * 0.2, rel=1e-9)


def test_the_vortex_scene_spirals_out_to_the_radius_its_forces_balance_at() -> None:
    scene = motes.Scene.load(ROOT / "scenes" / "vortex.toml")
    assert "spirals out" in (scene.model.description or "")
    forces = {f.name or f.type: f for f in scene.model.forces}
    m = scene.model.particles[0].mass
    k = forces["drag"].k
    vortex, pull = forces["swirl"].strength, forces["pull"].strength
    # on a circle of radius d: drag holds v = vortex / (k d); the pull is m v² / d
    d = (m * vortex**2 / (k**2 * pull)) ** (1 / 3)
    ps = scene.build()

    def radius() -> float:
        x = ps.positions
        return float(np.median(np.hypot(x[:, 0], x[:, 2])))

    start = radius()
    ps.step(1e-3, "verlet", steps=5000)
    assert radius() > 2 * start
    assert radius() == pytest.approx(d, rel=0.1)


# -- point 14: scipy's calling convention --------------------------------------


def test_solve_ivp_matches_scipy() -> None:
    scipy = pytest.importorskip("scipy.integrate")

    def oscillator(t: float, y: np.ndarray, w: float) -> np.ndarray:
        return np.array([y[1], -(w**2) * y[0]])

    t_eval = np.linspace(0.0, 10.0, 41)
    kw = dict(t_eval=t_eval, args=(1.5,), rtol=1e-9, atol=1e-12)
    ours = motes.solve_ivp(oscillator, (0.0, 10.0), [1.0, 0.0], method="RK45", **kw)
    theirs = scipy.solve_ivp(oscillator, (0.0, 10.0), [1.0, 0.0], method="RK45", **kw)
    assert set(ours) == set(theirs)
    assert ours.success and ours.status == theirs.status == 0
    assert np.array_equal(ours.t, theirs.t)
    assert ours.y.shape == theirs.y.shape == (2, 41)
    np.testing.assert_allclose(ours.y, theirs.y, atol=1e-7)
    np.testing.assert_allclose(ours.y[0], np.cos(1.5 * t_eval), atol=1e-7)
    assert ours.nfev > 0 and ours.njev == ours.nlu == 0
    assert ours.sol is None and ours.t_events is None
    assert ours["y"] is ours.y


def test_solve_ivp_defaults_backward_spans_and_fixed_steps() -> None:
    scipy = pytest.importorskip("scipy.integrate")

    def decay(t: float, y: np.ndarray) -> np.ndarray:
        return -0.5 * y

    ours = motes.solve_ivp(decay, (0.0, 4.0), [2.0, 1.0])
    theirs = scipy.solve_ivp(decay, (0.0, 4.0), [2.0, 1.0])  # the same defaults
    assert ours.t[0] == 0.0 and ours.t[-1] == 4.0
    np.testing.assert_allclose(ours.y[:, -1], theirs.y[:, -1], rtol=1e-3)
    np.testing.assert_allclose(ours.y[:, -1], [2 * math.exp(-2), math.exp(-2)], rtol=1e-3)
    back = motes.solve_ivp(decay, (4.0, 0.0), [1.0], t_eval=[4.0, 2.0, 0.0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(back.y[0], [1.0, math.e, math.e**2], rtol=1e-8)
    rk4 = motes.solve_ivp(decay, (0.0, 1.0), [1.0], method="rk4", max_step=0.01, t_eval=[1.0])
    assert rk4.y[0, 0] == pytest.approx(math.exp(-0.5), rel=1e-10)


def test_solve_ivp_refuses_bad_input() -> None:
    def f(t: float, y: np.ndarray) -> np.ndarray:
        return y

    with pytest.raises(motes.InputError, match="1-dimensional"):
        motes.solve_ivp(f, (0, 1), [[1.0]])
    with pytest.raises(motes.InputError, match="t_span"):
        motes.solve_ivp(f, (0, 1), [1.0], t_eval=[2.0])
    with pytest.raises(motes.InputError, match="method"):
        motes.solve_ivp(f, (0, 1), [1.0], method="Radau")
    with pytest.raises(motes.InputError, match="max_step"):
        motes.solve_ivp(f, (0, 1), [1.0], method="rk4")
    with pytest.raises(motes.InputError, match="dense_output"):
        motes.solve_ivp(f, (0, 1), [1.0], dense_output=True)
    with pytest.raises(motes.InputError, match="shape"):
        motes.solve_ivp(lambda t, y: np.zeros(3), (0, 1), [1.0])


def test_the_readme_api_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import re

    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    first = next(b for b in blocks if "ParticleSystem" in b and "add_emitter" not in b)
    (code,) = [b for b in blocks if "motes.solve_ivp" in b]
    monkeypatch.chdir(tmp_path)
    scope: dict[str, object] = {}
    exec(compile(first, "README.md", "exec"), scope)
    exec(compile(code, "README.md", "exec"), scope)
    assert len(scope["ends"]) == len(scope["bake"]) == 31  # type: ignore[arg-type]
    assert scope["sol"].y[0, -1] == pytest.approx(math.exp(-1), rel=1e-3)  # type: ignore[attr-defined]
    assert motes.open_bake(tmp_path / "chain.bake").complete
