"""Bakes of a changing population (format version 3): each frame holds the
ids, masses and attributes of the particles alive in it, and resumes
bitwise from any frame, after a kill -9 too.

The population changes halfway through each frame by the rule of
``tests/living.py`` (deaths by a rule of the ids, births with closed-form
values). The frames are checked against that rule computed here without
motes (which ids are alive, the next id, each newborn's attributes, the
springs left), and against a plain run of the same system without a bake.
"""

from __future__ import annotations

import itertools
import json
import random
import shutil
import subprocess
import sys
from pathlib import Path

import living
import numpy as np
import pytest
from killing import kill_at_frames
from test_bake import same_frames, small

import motes
from motes.bakes import writer

TESTS = Path(__file__).resolve().parent
N0 = 306
"""Particles of the scene of ``small()``: 300 of the spray, 6 of the chain (ids 300..305)."""


@pytest.fixture
def living_bakes(monkeypatch):
    monkeypatch.setattr(writer, "Runner", living.LivingRunner)


def expected_ids(frames: int) -> list[list[int]]:
    """The ids alive in each frame by the rule alone, without motes."""
    alive = list(range(N0))
    next_id = N0
    out = [list(alive)]
    for k in range(1, frames):
        alive += list(range(next_id, next_id + living.BIRTHS))
        next_id += living.BIRTHS
        alive = [i for i in alive if (i * 2654435761 + k) % 20 != 0]
        out.append(list(alive))
    return out


def born(i: int) -> tuple[int, int]:
    """(frame, j) of the particle with id ``i`` >= N0: born before that
    frame, the j-th of its frame."""
    return (i - N0) // living.BIRTHS + 1, (i - N0) % living.BIRTHS


def test_each_frame_holds_the_ids_and_attributes_of_the_particles_alive_in_it(
    tmp_path, living_bakes
):
    bake = motes.bake(small(), tmp_path / "b")
    ids = expected_ids(len(bake))
    assert len(bake) == 21 and bake.version == 4
    root = tmp_path / "b"
    for k, frame in enumerate(bake):
        folder = root / "frames" / f"{k:06d}"
        record = json.loads((folder / "frame.json").read_text())
        n = len(ids[k])
        # read with numpy alone, as a reader without motes would
        assert np.load(folder / "ids.npy").tolist() == ids[k]
        assert record["particles"] == n == frame.n
        assert record["next_id"] == N0 + living.BIRTHS * k == frame.next_id
        assert np.load(folder / "positions.npy").shape == (n, 3)
        assert frame.ids.tolist() == ids[k] and frame.ids.dtype == np.uint64
        if k == 0:
            assert frame.attributes == {} and frame.ages is None
            continue
        names = {f"attribute.{a}.npy" for a in ("age", "temperature", "radius")}
        assert names <= {p.name for p in folder.iterdir()}
        t = frame.attributes["temperature"]
        assert t.shape == (n,) and t.dtype == np.float64
        for i, value in zip(ids[k], t.tolist(), strict=True):
            assert value == (living.temperature(*born(i)) if i >= N0 else 0.0)
        # the engine ages every particle from its birth (at 0), or, for those
        # of frame 0, from the change that gave them an age: halfway to frame
        # `first`
        first = np.array([born(i)[0] if i >= N0 else 1 for i in ids[k]])
        times = bake.times
        since = times[k] - (times[first - 1] + times[first]) / 2
        assert np.allclose(frame.ages, since, rtol=0, atol=1e-9)
        masses = frame.masses
        for i, m in zip(ids[k], masses.tolist(), strict=True):
            if i >= N0:
                assert m == 0.5 + 0.1 * born(i)[1]
            elif i == 300:
                assert m == np.inf  # the pinned end of the chain
        # the chain's springs whose ends both live, as index pairs into the frame
        index = {i: j for j, i in enumerate(ids[k])}
        pairs = [[index[a], index[a + 1]] for a in range(300, 305) if a in index and a + 1 in index]
        assert frame.springs.tolist() == pairs
    assert bake.spring_ids.tolist() == [[300 + i, 301 + i] for i in range(5)]
    assert {len(f.springs) for f in bake} > {5, 0}, "the rule kills some of the chain"
    assert any(f.next_id > f.ids[-1] + 1 for f in bake), "and sometimes the newest particle"


@pytest.mark.parametrize("integrator,dtype", [("symplectic_euler", "float64"), ("rk45", "float32")])
def test_living_frames_are_the_states_of_a_plain_run(tmp_path, living_bakes, integrator, dtype):
    scene = small(integrator, dtype)
    bake = motes.bake(scene, tmp_path / "b")
    ps = scene.build()
    runner = living.LivingRunner.for_simulation(ps, scene.simulation)
    for k in range(1, scene.simulation.frames):
        runner.to_frame(k)
        f = bake[k]
        assert f.time == ps.time
        assert np.array_equal(f.ids, ps.ids)
        assert np.array_equal(f.positions, ps.positions), f"frame {k}"
        assert np.array_equal(f.velocities, ps.velocities)
        assert np.array_equal(f.masses, np.where(ps.pinned, np.inf, ps.masses))
        assert sorted(f.attributes) == sorted(living.attribute_names(ps))
        for name, a in f.attributes.items():
            assert a.dtype == np.dtype(dtype)
            assert np.array_equal(a, ps.attribute(name))
        assert f.record["solver"]["rk45_step"] == ps.rk45_step
    assert bake[-1].n != N0


def _cut(full: Path, to: Path, keep: int) -> Path:
    """A copy of ``full`` as if killed after frame ``keep - 1``."""
    shutil.copytree(full, to)
    for folder in sorted((to / "frames").iterdir())[keep:]:
        shutil.rmtree(folder)
    manifest = json.loads((to / "manifest.json").read_text())
    manifest["frames"] = manifest["frames"][: max(0, keep - 2)]
    manifest["status"] = "running"
    (to / "manifest.json").write_text(json.dumps(manifest))
    return to


@pytest.mark.parametrize(
    "integrator,dtype",
    [("symplectic_euler", "float64"), ("rk45", "float64"), ("verlet", "float32")],
)
def test_a_living_bake_resumed_from_any_frame_gives_the_same_bits(
    tmp_path, living_bakes, integrator, dtype
):
    full = tmp_path / "full"
    motes.bake(small(integrator, dtype), full)
    for keep in (1, 2, 9, 16, 20):  # 16: from frame 15, whose newest particle died
        cut = _cut(full, tmp_path / f"cut{keep}", keep)
        assert motes.resume(cut).complete
        same_frames(full, cut)


def test_a_living_bake_gives_the_same_bits_with_one_and_two_threads(tmp_path, living_bakes):
    before = motes.get_num_threads()
    try:
        motes.set_num_threads(1)
        motes.bake(small(), tmp_path / "one")
        motes.set_num_threads(2)
        motes.bake(small(), tmp_path / "two")
    finally:
        motes.set_num_threads(before)
    same_frames(tmp_path / "one", tmp_path / "two")


def _living(*args: object) -> list[str]:
    return [sys.executable, str(TESTS / "living.py"), *map(str, args), "--no-progress"]


def test_kill_9_in_a_living_bake_then_resume_gives_the_same_bits(tmp_path):
    """Kills a real ``motes run`` of a changing population with SIGKILL at
    random frames, resuming after each, and compares every file with a run
    never interrupted."""
    text = small(duration=2.0).text.replace("count = 300", "count = 20000")
    scene = tmp_path / "living.toml"
    scene.write_text(text)
    whole = tmp_path / "whole"
    r = subprocess.run(_living("run", scene, "--out", whole), capture_output=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert motes.open_bake(whole)[-1].next_id == 20006 + living.BIRTHS * 100

    out = tmp_path / "killed"
    rng = random.Random(20261215)
    targets = list(itertools.accumulate(rng.randint(3, 20) for _ in range(3)))

    def check(killed: motes.Bake, target: int) -> None:
        assert len(killed) >= target
        assert all(len(f.ids) == f.n for f in killed)

    start = ["run", scene, "--out", out, "--force"]
    kills = kill_at_frames(_living, start, ["run", "--resume", out], out, targets, check=check)
    assert kills == 3, "the run ended before it could be killed"
    r = subprocess.run(_living("run", "--resume", out), capture_output=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert motes.open_bake(out).complete
    same_frames(whole, out)


def test_an_attribute_name_a_bake_cannot_store_is_refused_where_it_is_added():
    # bakes name files after attributes (attribute.NAME.npy): a name that is
    # not a plain lowercase word never gets as far as a bake
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.zeros((2, 3)))
    for bad in ("Heat Index", "a.b", "../x", "x" * 65, ""):
        with pytest.raises(motes.InputError, match="attribute"):
            ps.add_attribute(bad, 1.0)
    assert "heat_index" not in ps.attribute_names
    ps.add_attribute("heat_index", 1.0)
    assert ps.attribute("heat_index").tolist() == [1.0, 1.0]


def test_resuming_a_format_version_2_bake_is_refused_saying_why_and_what_to_do(tmp_path):
    v2 = Path(shutil.copytree(TESTS / "data" / "v2_bake", tmp_path / "v2"))
    manifest = json.loads((v2 / "manifest.json").read_text())
    manifest["frames"] = manifest["frames"][:3]
    manifest["status"] = "interrupted"
    for folder in sorted((v2 / "frames").iterdir())[3:]:
        shutil.rmtree(folder)
    (v2 / "manifest.json").write_text(json.dumps(manifest))
    r = subprocess.run(
        [sys.executable, "-m", "motes", "run", "--resume", str(v2), "--no-progress"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "format version 2" in r.stderr and "--force" in r.stderr
