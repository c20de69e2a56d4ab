"""Particles that come and go: ids, removal with their springs, checkpoints.

Each result is checked against a second system built without the change,
or a closed form.
"""

import numpy as np
import pytest

import motes


def chain(n=4, dtype="float64"):
    ps = motes.ParticleSystem(dim=3, dtype=dtype)
    x = np.zeros((n, 3))
    x[:, 0] = 0.5 * np.arange(n)
    x[:, 1] = 1.0
    ps.add_particles(x, masses=0.1)
    pairs = np.c_[np.arange(n - 1), np.arange(1, n)]
    ps.add_force(motes.Springs(pairs, stiffness=50.0, damping=0.3))
    ps.add_force(motes.Gravity(g=(0, -9.81, 0)))
    return ps


def test_particles_can_be_added_after_springs():
    alone, grown = chain(), chain()
    alone.step(1e-3, steps=20)
    grown.step(1e-3, steps=20)
    assert list(grown.add_particles([[5.0, 2.0, 0.0]])) == [4]
    alone.step(1e-3, "rk4", steps=100)
    grown.step(1e-3, "rk4", steps=100)
    np.testing.assert_array_equal(grown.positions[:4], alone.positions)
    # the newcomer falls freely for 0.1 s (rk4 is exact on a parabola)
    assert grown.positions[4, 1] == pytest.approx(2.0 - 0.5 * 9.81 * 0.1**2, abs=1e-12)


def test_removed_particles_take_their_springs_with_them():
    ps = chain(4)
    ps.step(1e-3, "rk4", steps=10)
    x, v, t = ps.positions, ps.velocities, ps.time
    assert ps.n_springs == 3
    new = ps.remove_particles([1])
    assert list(new) == [0, -1, 1, 2]
    assert ps.n == 3 and ps.n_springs == 1
    assert list(ps.ids) == [0, 2, 3]
    # the survivors built afresh with the one spring left between them
    fresh = motes.ParticleSystem(dim=3)
    fresh.add_particles(x[[0, 2, 3]], v[[0, 2, 3]], masses=0.1)
    fresh.time = t
    fresh.add_force(motes.Springs([[1, 2]], stiffness=50.0, damping=0.3, rest_lengths=0.5))
    fresh.add_force(motes.Gravity(g=(0, -9.81, 0)))
    ps.step(1e-3, "rk4", steps=50)
    fresh.step(1e-3, "rk4", steps=50)
    np.testing.assert_array_equal(ps.positions, fresh.positions)


def test_a_bad_removal_removes_nothing():
    ps = chain(3)
    with pytest.raises(motes.ParticleIndexError, match="remove_particles"):
        ps.remove_particles([0, 7])
    assert ps.n == 3 and ps.n_springs == 2


def test_ids_are_stable_and_never_reused():
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles(np.zeros((3, 2)))
    ps.remove_particles(2)
    ps.add_particles(np.zeros((2, 2)))
    assert ps.ids.dtype == np.uint64
    assert list(ps.ids) == [0, 1, 3, 4]


@pytest.mark.parametrize("integrator", motes.INTEGRATORS)
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_a_state_checkpoint_continues_bitwise(integrator, dtype):
    def run(ps):
        if integrator == "rk45":
            ps.advance(0.05, "rk45")
        else:
            ps.step(1e-3, integrator, steps=50)

    whole = chain(5, dtype)
    whole.pin(0)
    whole.add_collider(motes.Plane(point=(0, 0.9, 0), normal=(0, 1, 0), restitution=0.3))
    run(whole)
    saved = whole.state()
    run(whole)
    # from the live object, and from its arrays (as a bake stores them)
    for state in (
        saved,
        motes.State.from_arrays(
            saved.positions,
            saved.velocities,
            saved.masses,
            pinned=saved.pinned,
            ids=saved.ids.tolist(),
            next_id=saved.next_id,
            time=saved.time,
            rk45_step=saved.rk45_step,
            dtype=dtype,
        ),
    ):
        again = chain(5, dtype)
        again.add_collider(motes.Plane(point=(0, 0.9, 0), normal=(0, 1, 0), restitution=0.3))
        again.set_state(state)
        assert list(again.pinned) == [True, False, False, False, False]
        run(again)
        np.testing.assert_array_equal(again.positions, whole.positions)
        np.testing.assert_array_equal(again.velocities, whole.velocities)
        assert again.time == whole.time and again.rk45_step == whole.rk45_step


def test_bad_checkpoints_are_refused_with_what_is_wrong():
    with pytest.raises(motes.InputError, match="ids"):
        motes.State.from_arrays(np.zeros((2, 3)), np.zeros((2, 3)), 1.0, ids=[3, 1])
    with pytest.raises(motes.InputError, match="next id"):
        motes.State.from_arrays(np.zeros((2, 3)), np.zeros((2, 3)), 1.0, ids=[0, 5], next_id=5)
    with pytest.raises(motes.InputError, match="masses"):
        motes.State.from_arrays(np.zeros((2, 3)), np.zeros((2, 3)), -1.0)
    with pytest.raises(motes.InputError, match="dtype"):
        chain(2).set_state(
            motes.State.from_arrays(np.zeros((1, 3)), np.zeros((1, 3)), 1.0, dtype="float32")
        )
    with pytest.raises(motes.InputError, match="3-D"):
        chain(2).set_state(motes.ParticleSystem(dim=2).state())


def test_the_vortex_axis_is_the_same_from_rust_python_and_scenes(tmp_path):
    x = np.random.default_rng(3).uniform(-1, 1, (50, 3))

    def forces(vortex):
        ps = motes.ParticleSystem(dim=3)
        ps.add_particles(x)
        ps.add_force(vortex)
        return ps.compute_forces()

    up = forces(motes.Vortex(center=(0, 0, 0), axis=(0, 1, 0)))
    np.testing.assert_array_equal(forces(motes.Vortex(center=(0, 0, 0))), up)
    assert np.abs(up[:, 1]).max() == 0.0  # tangential about +y: no y component
    scene = tmp_path / "v.toml"
    scene.write_text(
        "[simulation]\ndim = 3\ndt = 1e-3\nduration = 0.01\n"
        '[[particles]]\nname = "p"\nshape = "box"\nmin = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, 1.0]\ncount = 20\n'
        '[[forces]]\ntype = "vortex"\ncenter = [0.0, 0.0, 0.0]\n'
    )
    ps = motes.Scene.load(scene).build()
    f = ps.compute_forces()
    assert np.abs(f[:, 1]).max() == 0.0 and np.abs(f).max() > 0.0


def test_errors_are_the_compiled_modules_classes():
    assert motes.InputError is motes._motes.InputError
    assert issubclass(motes.InputError, ValueError)
    assert issubclass(motes.ParticleIndexError, IndexError)
    assert issubclass(motes.SceneError, motes.InputError)
    assert motes.MotesError.__module__ == "motes"
    with pytest.raises(motes.InputError) as e:
        motes.ParticleSystem(dim=5)
    import pickle

    again = pickle.loads(pickle.dumps(e.value))
    assert type(again) is motes.InputError and str(again) == str(e.value)


def test_the_in_code_default_scene_is_a_deprecated_alias():
    from motes import demo

    with pytest.warns(DeprecationWarning, match="DefaultScene is deprecated"):
        settings = demo.DefaultScene(spray_particles=10, chain_links=3)
    ps = demo.build(settings, seed=1)
    assert ps.n == 10 + 4 and list(ps.pinned).count(True) == 1
    assert demo.build(seed=1).n == demo.load(seed=1).build().n


def test_attributes_follow_their_particles_and_radius_meets_the_plane():
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles([[0.0, 0.5, 0.0], [1.0, 0.5, 0.0], [2.0, 0.5, 0.0]])
    ps.add_attribute("radius", 0.0)
    ps.set_attribute("radius", [0.05, 0.0, 0.2])
    ps.remove_particles([1])
    ps.add_particles([[3.0, 0.5, 0.0]])
    np.testing.assert_array_equal(ps.attribute("radius"), [0.05, 0.2, 0.0])
    assert ps.attribute_names == ["radius"]
    ps.add_force(motes.Gravity())
    ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=0.0))
    ps.step(1e-3, steps=3000)
    # each comes to rest its radius above the ground
    np.testing.assert_allclose(ps.positions[:, 1], [0.05, 0.2, 0.0], atol=1e-12)
    with pytest.raises(motes.InputError, match='no attribute "age"; the attributes are: radius'):
        ps.attribute("age")
    with pytest.raises(motes.InputError, match="not finite"):
        ps.set_attribute("radius", [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match=r"must have shape \(3,\) or a scalar"):
        ps.set_attribute("radius", [0.0, 1.0])
