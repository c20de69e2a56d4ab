"""Scene files with emitters and kill rules: what they build, and the
located errors of bad ones (file:line:column, key path, exit 2)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
from killing import kill_at_frames

import motes

HERE = Path(__file__).resolve().parent / "scenes_living"


def test_a_reeves_firework_bursts_each_shell_into_its_sparks():
    scene = motes.Scene.load(HERE / "fireworks.toml")
    ps = scene.build()
    sparks_per_shell = scene.model.emitters[1].per_death
    tag = "emitter"
    ps.advance(3.0, "symplectic_euler", dt=scene.simulation.dt)
    # the shells' bursts: 3 at 0 s, 2 at 0.5 s, 3 at 1 s, 2 at 1.5 s (stop 1.9 s)
    assert int(ps.state().carry[1]) == 4
    born = int(ps.state().next_id)
    shells = 3 + 2 + 3 + 2
    # every shell was born, every one died (lifetime 1.0-1.4 s, last born at 1.5 s),
    # and each death made its sparks
    assert born == shells + shells * sparks_per_shell
    alive = ps.attributes[tag]
    assert set(np.unique(alive)) <= {1.0, 2.0}
    # sparks are coloured as their emitter says
    colours = ps.attributes["color"][alive == 2.0]
    np.testing.assert_allclose(colours, [[1.0, 0.3, 0.1]] * len(colours))
    # none is below the ground: the kill rule took them
    assert (ps.positions[:, 1] >= 0.0).all()


def test_sparks_die_on_their_third_bounce():
    scene = motes.Scene.load(HERE / "sparks.toml")
    ps = scene.build()
    hits_seen = set()
    for _ in range(60):
        ps.advance(1 / 30, "symplectic_euler", dt=scene.simulation.dt)
        hits_seen |= set(np.unique(ps.attributes["hits"]).tolist())
        assert (ps.attributes["hits"] < 3).all()
    assert {0.0, 1.0, 2.0} <= hits_seen
    assert int(ps.state().next_id) == 1000  # 2000/s for 0.5 s
    assert ps.n < 1000  # some have bounced thrice


def test_bad_emitters_are_refused_with_their_places():
    path = HERE / "bad_emitters.toml"
    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    for where in (
        "bad_emitters.toml:10:8: emitters[0].rate: must be >= 0.0",
        "bad_emitters.toml:13:12: emitters[1].lifetime: refused by the engine: Emitter lifetime spread must not exceed the mean",
        "bad_emitters.toml:19:15: emitters[2].on_death_of: no particle set or emitter is named `shels`; did you mean `shells`?",
        "bad_emitters.toml:20:22: emitters[2].attributes.age: `age` clashes with a built-in attribute",
        "kill[0].max: refused by the engine: Kill max is required",
        # the parameter the engine's message names first, not a later word
        # that is also a parameter's name (`normal`, a distribution here)
        "bad_emitters.toml:30:19: emitters[3].lifetime_spread: refused by the engine",
    ):
        assert where in r.stderr, r.stderr


def test_every_living_example_validates_and_runs():
    for path in sorted(HERE.glob("*.toml")):
        if path.name.startswith("bad"):
            continue
        scene = motes.Scene.load(path)
        ps = scene.build()
        for _ in range(10):
            ps.advance(
                1 / scene.simulation.fps, scene.simulation.integrator, dt=scene.simulation.dt
            )
        assert ps.n > 0, path.name
        assert np.isfinite(ps.positions).all()


def test_smoke_rises_by_buoyancy():
    scene = motes.Scene.load(HERE / "smoke.toml")
    ps = scene.build()
    ps.advance(1.0, "symplectic_euler", dt=scene.simulation.dt)
    # net upward force per particle: 0.05 (600 - 293) - 9.80665 > 0, so the mean height rises
    assert ps.positions[:, 1].mean() > 0.2
    np.testing.assert_array_equal(ps.attributes["temperature"], 600.0)


def test_a_set_dying_on_a_kill_plane_emits_where_it_dies():
    scene = motes.Scene.from_toml(
        """
[simulation]
dim = 2
dt = 0.001
[[particles]]
name = "drops"
shape = "points"
positions = [[0.0, 1.0], [1.0, 2.0]]
[[particles]]
name = "others"
shape = "points"
positions = [[5.0, 1.0]]
[[forces]]
type = "gravity"
[[colliders]]
type = "plane"
point = [0.0, 0.0]
normal = [0.0, 1.0]
response = "kill"
[[emitters]]
name = "splash"
per_death = 7
on_death_of = "drops"
position = [0.0, 0.05]
speed = 1.0
cone = 1.0
"""
    )
    ps = scene.build()
    # the drops die on the plane at sqrt(2 h / g): 0.45 s and 0.64 s; the
    # other set's particle too (at 0.45 s), but it is no drop: no splash
    ps.advance(0.66, "symplectic_euler", dt=1e-3)
    assert int(ps.state().next_id) == 3 + 2 * 7
    splash = ps.positions[ps.attributes["emitter"] == 1]
    # the second drop's splash, born 5 cm above where it died (x = 1)
    assert len(splash) >= 7
    assert np.all(np.abs(splash[-7:, 0] - 1.0) < 0.05)


def test_kill_9_in_the_middle_of_the_fireworks_then_resume_gives_the_same_bits(tmp_path):
    """A real ``motes run`` of the fireworks example (with 10x finer steps,
    so that it lasts long enough to kill) is killed with SIGKILL at frames
    where salvos and sparks are being born, resumed after each, and every
    frame file compared with a run never interrupted."""
    root = Path(__file__).resolve().parent.parent
    text = (root / "scenes" / "fireworks.toml").read_text()
    assert "dt = 1e-3" in text
    scene = tmp_path / "fireworks.toml"
    scene.write_text(text.replace("dt = 1e-3", "dt = 1e-4"))

    def motes_run(*args: object) -> list[str]:
        return [sys.executable, "-m", "motes", "run", *map(str, args), "--no-progress"]

    whole = tmp_path / "whole"
    r = subprocess.run(motes_run(scene, "--out", whole), capture_output=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "killed"
    # frame 15 (t = 0.5 s): the second salvo; 42 (1.4 s): the first shells
    # die into sparks; 75 (2.5 s): a salvo of the second period
    kills = kill_at_frames(
        motes_run, [scene, "--out", out], ["--resume", out], out, (15, 42, 75), wait=120
    )
    assert kills == 3, "the run ended before it could be killed"
    r = subprocess.run(motes_run("--resume", out), capture_output=True, timeout=600)
    assert r.returncode == 0, r.stderr
    frames = sorted(p.name for p in (whole / "frames").iterdir())
    assert frames == sorted(p.name for p in (out / "frames").iterdir())
    counts = {motes.open_bake(whole)[k].n for k in (10, 20, 50, 80)}
    assert len(counts) > 1, "the population changes"
    for name in frames:
        for f in sorted((whole / "frames" / name).iterdir()):
            assert f.read_bytes() == (out / "frames" / name / f.name).read_bytes(), (
                f"{name}/{f.name}"
            )
