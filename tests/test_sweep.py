"""Sweeps on Dask (``motes sweep``, ``motes.sweep``): on a real
``LocalCluster`` of two worker processes bound to 127.0.0.1.

Each run's results are checked against the same scene run alone in this
process (its keys set with ``Scene.load(overrides=...)``, advanced by
``motes.runner.frames``): bitwise for the final state. Crash safety is
checked by killing things for real: a worker process (SIGKILL) during a
sweep, and the ``motes sweep`` client process, then ``--resume``. The
Latin hypercube is checked against its definition (each stratum once).
"""

from __future__ import annotations

import glob
import json
import os
import pickle
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import motes
import motes.sweeps
from motes.runner import Runner

pytest.importorskip("distributed")
pytest.importorskip("xarray")
pytest.importorskip("zarr")

from distributed import Client, LocalCluster  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

# a small spray close to the ground: it bounces within the run, so restitution matters
SPRAY = """
title = "small spray"
[simulation]
dim = 3
integrator = "symplectic_euler"
dt = 2e-3
duration = 0.3
fps = 20
seed = 7

[[particles]]
name = "spray"
shape = "sphere"
center = [0.0, 0.08, 0.0]
radius = 0.03
count = 40
mass = 0.01
velocity = [1.0, -1.0, 0.0]
velocity_spread = 0.3

[[forces]]
type = "gravity"
g = [0.0, -9.81, 0.0]

[[forces]]
type = "drag"
k = 0.002

[[colliders]]
name = "ground"
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
restitution = 0.6
friction = 0.3
"""

PARAMS = {
    "colliders.ground.restitution": "0.2,0.5,0.8",
    "forces.1.k": "0.001:0.01:2",
    "simulation.seed": 2,
}


def _state(ps: motes.ParticleSystem) -> np.ndarray:
    return np.concatenate([np.asarray(ps.positions), np.asarray(ps.velocities)], axis=1)


def final_state(ps: motes.ParticleSystem) -> np.ndarray:
    """A user metric: positions and velocities at the end."""
    return _state(ps)


@pytest.fixture(scope="module")
def client():
    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scene") / "spray.toml"
    path.write_text(SPRAY)
    return path


@pytest.fixture(scope="module")
def grid(client, scene_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("grid") / "sweep"
    ds = motes.sweep(scene_file, PARAMS, metrics={"final": final_state}, client=client, out=out)
    return ds, out


def _alone(scene_file: Path, values: dict) -> motes.ParticleSystem:
    """The scene with ``values`` run on its own, frame by frame."""
    scene = motes.Scene.load(scene_file, overrides=values)
    sim = scene.simulation
    ps = scene.build()
    for _ in motes.runner.frames(ps, sim.duration, sim.fps, integrator=sim.integrator, dt=sim.dt):
        pass
    return ps


def test_a_3x2x2_sweep_has_those_coordinates_and_each_run_is_the_scene_run_alone(grid, scene_file):
    ds, _ = grid
    assert [d for d in ds["status"].dims] == list(PARAMS)
    assert ds["colliders.ground.restitution"].values.tolist() == [0.2, 0.5, 0.8]
    assert ds["forces.1.k"].values.tolist() == [0.001, 0.01]
    assert ds["simulation.seed"].values.tolist() == [0, 1]
    assert (ds["status"].values == 1).all() and (ds["error"].values == "").all()
    finals = {}
    for r in (0.2, 0.5, 0.8):
        for k in (0.001, 0.01):
            for seed in (0, 1):
                at = {"colliders.ground.restitution": r, "forces.1.k": k, "simulation.seed": seed}
                run = ds.sel(at)
                ps = _alone(
                    scene_file,
                    {"colliders[0].restitution": r, "forces[1].k": k, "simulation.seed": seed},
                )
                assert np.array_equal(run["final"].values, _state(ps))  # bitwise
                assert run["energy"].item() == ps.energy()
                assert run["particles"].item() == ps.n == 40
                x = np.asarray(ps.positions)
                assert np.array_equal(run["bbox_min"].values, x.min(axis=0))
                assert np.array_equal(run["bbox_max"].values, x.max(axis=0))
                np.testing.assert_allclose(run["momentum"].values, ps.momentum(), rtol=1e-12)
                np.testing.assert_allclose(run["center_of_mass"].values, x.mean(axis=0), rtol=1e-12)
                assert run["wall_time"].item() > 0
                finals[(r, k, seed)] = run["final"].values
    # every key took effect: changing any one of them changes the outcome
    assert not np.array_equal(finals[(0.2, 0.001, 0)], finals[(0.8, 0.001, 0)])
    assert not np.array_equal(finals[(0.2, 0.001, 0)], finals[(0.2, 0.01, 0)])
    assert not np.array_equal(finals[(0.2, 0.001, 0)], finals[(0.2, 0.001, 1)])


def test_the_same_sweep_again_runs_nothing_and_a_different_one_is_refused(grid, client, scene_file):
    ds, out = grid
    calls = []
    again = motes.sweep(
        scene_file,
        PARAMS,
        metrics={"final": final_state},
        client=client,
        out=out,
        progress=lambda *a: calls.append(a),
    )
    assert calls == []
    assert np.array_equal(again["wall_time"].values, ds["wall_time"].values)
    record = (out / "sweep.json").read_text()
    other = dict(PARAMS, **{"simulation.seed": 3})
    with pytest.raises(motes.InputError, match="holds a different sweep"):
        motes.sweep(scene_file, other, metrics={"final": final_state}, client=client, out=out)
    assert (out / "sweep.json").read_text() == record


def test_a_plot_of_a_metric_against_a_key_with_a_seed_band_and_a_heatmap(grid, tmp_path):
    import matplotlib.image

    ds, _ = grid
    line = motes.plot_sweep(ds, "energy", x="colliders.ground.restitution", out=tmp_path / "l.png")
    ax = line.axes[0]
    assert ax.get_xlabel() == "colliders.ground.restitution"
    assert ax.get_ylabel() == "energy (J)"
    assert "energy" in ax.get_title()
    assert len(ax.collections) == 1  # the band of the seeds
    # the line is the mean over the seeds (and over the drag, which is averaged)
    mean = ds["energy"].mean(dim=["forces.1.k", "simulation.seed"]).values
    assert np.allclose(ax.lines[0].get_ydata(), mean)
    # the band: the seeds' lowest and highest of the mean over the drag
    per_seed = ds["energy"].mean(dim="forces.1.k")
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    assert np.isclose(band.max(), per_seed.max().item())
    assert np.isclose(band.min(), per_seed.min().item())
    heat = motes.plot_sweep(ds, "center_of_mass.y", out=tmp_path / "h.png")
    hax = heat.axes[0]
    assert (hax.get_xlabel(), hax.get_ylabel()) == ("colliders.ground.restitution", "forces.1.k")
    assert "center_of_mass.y (m)" in heat.axes[1].get_ylabel()  # the colour bar
    for name in ("l.png", "h.png"):
        picture = matplotlib.image.imread(tmp_path / name)
        assert picture.shape[0] > 100 and picture.shape[1] > 100
    with pytest.raises(motes.InputError, match="a vector; name a component"):
        motes.plot_sweep(ds, "momentum")


def _workers(client) -> dict[str, int]:
    return client.run(os.getpid)


def test_a_worker_killed_during_a_sweep_leaves_every_run_done_exactly_once(
    client, scene_file, tmp_path
):
    client.wait_for_workers(2, timeout=60)
    seen: list[int] = []
    killed: list[tuple[int, list]] = []  # (pid, the runs it held)

    def progress(done, total, result):
        seen.append(result.index)
        if not killed:
            held = {w: list(keys) for w, keys in client.processing().items() if keys}
            pids = _workers(client)
            worker = next(iter(held), next(iter(pids)))
            os.kill(pids[worker], signal.SIGKILL)
            killed.append((pids[worker], held.get(worker, [])))

    # runs of some tens of ms, so that the worker dies with runs in hand
    heavier = tmp_path / "heavier.toml"
    heavier.write_text(
        SPRAY.replace("count = 40", "count = 3000").replace("duration = 0.3", "duration = 3.0")
    )
    params = {"colliders.ground.restitution": "0.1:0.9:8", "simulation.seed": 2}
    ds = motes.sweep(
        heavier,
        params,
        metrics={"final": final_state},
        client=client,
        out=tmp_path / "s",
        progress=progress,
    )
    client.wait_for_workers(2, timeout=60)  # the killed one, restarted by its nanny
    pid, held = killed[0]
    assert pid not in _workers(client).values()
    lost = {int(str(k).rsplit("-", 1)[1]) for k in held if str(k).rsplit("-", 1)[1].isdigit()}
    assert lost, "the worker killed held runs"
    assert sorted(seen) == list(range(16))  # each run recorded once
    assert (ds["status"].values == 1).all() and (ds["error"].values == "").all()
    for i in lost:  # run again elsewhere, to the same bits
        j, seed = divmod(i, 2)
        r = float(ds["colliders.ground.restitution"][j])
        ps = _alone(heavier, {"colliders[0].restitution": r, "simulation.seed": seed})
        at = ds.isel({"colliders.ground.restitution": j, "simulation.seed": seed})
        assert np.array_equal(at["final"].values, _state(ps))


def _sweep_cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "motes", "sweep", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _status(out: Path) -> np.ndarray:
    import zarr

    try:
        return np.asarray(zarr.open_group(out / "results.zarr", mode="r")["status"][...])
    except Exception:  # not made yet
        return np.zeros(0)


def test_resume_after_the_client_is_killed_runs_only_what_is_missing(client, scene_file, tmp_path):
    client.wait_for_workers(2, timeout=60)
    out = tmp_path / "s"
    address = client.scheduler.address
    # longer runs, so that the client is killed half way
    args = [str(scene_file), "--param", "colliders.ground.restitution=0.1:0.9:40",
            "--set", "simulation.duration=3", "--set", "particles.spray.count=5000",
            "--out", str(out), "--scheduler", address, "--no-progress"]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "motes", "sweep", *args])
    try:
        deadline = time.monotonic() + 120
        while (_status(out) == 1).sum() < 3 and proc.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    before = motes.open_sweep(out).load()
    done = before["status"].values == 1
    assert 3 <= done.sum() < 40, "the client should have been killed half way"
    r = _sweep_cli("--resume", str(out), "--scheduler", address, "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["ran"] == 40 - done.sum() and summary["recorded_before"] == done.sum()
    after = motes.open_sweep(out).load()
    assert (after["status"].values == 1).all()
    # the runs done before were not run again: their wall times are the same bits
    assert np.array_equal(after["wall_time"].values[done], before["wall_time"].values[done])


def test_a_run_that_blows_up_is_a_failed_run_with_its_error(client, scene_file, tmp_path):
    # a feather-light particle makes the drag far too stiff for the time step
    params = {"particles.spray.mass": "0.01,1e-300", "forces.0.g": "[0,-9.81,0],[0,-5,0]"}
    ds = motes.sweep(scene_file, params, client=client)  # no out: kept in memory
    assert ds["status"].values.tolist() == [[1, 1], [2, 2]]
    assert (ds["error"].values[0] == "").all()
    assert all("SolverError" in e and "non-finite" in e for e in ds["error"].values[1])
    assert np.isnan(ds["energy"].values[1]).all() and not np.isnan(ds["energy"].values[0]).any()
    # a vector value is a coordinate as its JSON
    assert ds["forces.0.g"].values.tolist() == ["[0, -9.81, 0]", "[0, -5, 0]"]
    # the command's summary lists the failed runs with their values; the sweep succeeded
    r = _sweep_cli(str(scene_file), "--param", "particles.spray.mass=0.01,1e-300",
                   "--out", str(tmp_path / "s"), "--scheduler", client.scheduler.address,
                   "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    failed = json.loads(r.stdout)["failed"]
    assert [f["run"] for f in failed] == [1]
    assert failed[0]["values"] == {"particles.spray.mass": 1e-300}
    assert "SolverError" in failed[0]["error"]


def test_motes_sweep_on_its_own_local_cluster_with_a_plot(scene_file, tmp_path):
    out = tmp_path / "s"
    r = _sweep_cli(str(scene_file), "--param", "colliders.ground.restitution=0.2,0.8",
                   "--param", "simulation.seed=2", "--out", str(out), "--workers", "2",
                   "--plot", "energy", "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["ran"] == 4 and summary["failed"] == [] and summary["done"] == 4
    assert summary["dashboard"].startswith("http://127.0.0.1:")
    assert (out / "plot-energy.png").stat().st_size > 1000
    ds = motes.open_sweep(out)
    ps = _alone(scene_file, {"colliders[0].restitution": 0.8, "simulation.seed": 1})
    assert ds["energy"].values[1, 1] == ps.energy()
    # complete: --resume has nothing to run, and starts no cluster for it
    r = _sweep_cli("--resume", str(out), "--json")
    assert r.returncode == 0, r.stderr
    again = json.loads(r.stdout)
    assert again["ran"] == 0 and again["recorded_before"] == 4 and "dashboard" not in again
    # a sweep of another motes is not continued: its runs would not give the same bits
    record = json.loads((out / "sweep.json").read_text())
    record["motes_version"] = "0.0.1"
    (out / "sweep.json").write_text(json.dumps(record))
    r = _sweep_cli("--resume", str(out))
    assert r.returncode == 2 and "a sweep of motes 0.0.1, this is" in r.stderr, r.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--param", "colliders.ground.restitutoin=0.2,0.5"], "did you mean `restitution`?"),
        (["--param", "colliders.grund.restitution=0.2"], "did you mean 'ground'?"),
        (["--param", "forces.1.k=0.1:1"], "needs a COUNT"),
        (["--param", "forces.1.k=1,2", "--param", "simulation.seed=3", "--zip"], "one length"),
        (["--param", "simulation.seed=0"], "a count of seeds must be >= 1"),
        (["--param", "forces.1.k=1", "--plot", "nope"], "no metric 'nope'"),
    ],
)
def test_bad_input_is_an_error_with_exit_code_2_and_nothing_written(
    scene_file, tmp_path, args, message
):
    out = tmp_path / "s"
    r = _sweep_cli(str(scene_file), *args, "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_every_invalid_run_is_listed_before_anything_runs(scene_file, tmp_path):
    out = tmp_path / "s"
    r = _sweep_cli(str(scene_file), "--param", "colliders.ground.restitution=0.5,1.5,2",
                   "--param", "simulation.seed=2", "--out", str(out))  # fmt: skip
    assert r.returncode == 2
    lines = [line for line in r.stderr.splitlines() if "must be <= 1" in line]
    assert len(lines) == 4  # runs 2, 3, 4, 5: restitution 1.5 and 2, each seed
    assert "4 of 6 runs are not valid scenes" in r.stderr
    assert "run 4 [colliders.ground.restitution=2, simulation.seed=0]" in r.stderr
    assert not out.exists()


def test_an_unreachable_scheduler_is_a_clear_error_within_the_timeout(scene_file, tmp_path):
    out = tmp_path / "s"
    start = time.monotonic()
    r = _sweep_cli(str(scene_file), "--param", "forces.1.k=1,2", "--out", str(out),
                   "--scheduler", f"tcp://127.0.0.1:{_free_port()}", "--timeout", "2")  # fmt: skip
    assert r.returncode == 2
    assert "cannot reach the Dask scheduler within 2 s" in r.stderr
    assert time.monotonic() - start < 30
    assert not out.exists()


def test_a_folder_holding_another_sweep_or_other_files_is_refused(grid, scene_file, tmp_path):
    _, out = grid
    r = _sweep_cli(str(scene_file), "--param", "forces.1.k=1,2", "--out", str(out))
    assert r.returncode == 2 and "holds a different sweep" in r.stderr
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    r = _sweep_cli(str(scene_file), "--param", "forces.1.k=1,2", "--out", str(other))
    assert r.returncode == 2 and "holds no sweep" in r.stderr
    assert [p.name for p in other.iterdir()] == ["notes.txt"]
    r = _sweep_cli("--resume", str(other))
    assert r.returncode == 2 and "holds no sweep" in r.stderr


def test_zip_and_latin_hypercube_designs(scene_file):
    from motes.sweeps import plan

    zipped = plan(scene_file, {"forces.1.k": [0.1, 0.2, 0.3], "simulation.seed": [5, 6, 7]},
                  design="zip")  # fmt: skip
    assert zipped.design.dims() == ("run",) and zipped.size == 3
    assert [zipped.design.values_of(i) for i in range(3)] == [
        {"forces.1.k": k, "simulation.seed": s} for k, s in [(0.1, 5), (0.2, 6), (0.3, 7)]
    ]
    n = 16
    lhs = plan(scene_file, {"colliders.ground.restitution": "0.2:0.6", "forces.1.k": "0.001:0.1:log"},
               samples=n, sample_seed=3)  # fmt: skip
    runs = [lhs.design.values_of(i) for i in range(n)]
    r = np.array([v["colliders.ground.restitution"] for v in runs])
    k = np.array([v["forces.1.k"] for v in runs])
    # a Latin hypercube: each of the n strata of each range holds exactly one run
    assert sorted(np.floor((r - 0.2) / 0.4 * n).astype(int)) == list(range(n))
    strata = np.floor((np.log(k) - np.log(0.001)) / (np.log(0.1) - np.log(0.001)) * n)
    assert sorted(strata.astype(int)) == list(range(n))
    # the same seed, the same design; each run's scene text holds its values
    again = plan(scene_file, {"colliders.ground.restitution": "0.2:0.6", "forces.1.k": "0.001:0.1:log"},
                 samples=n, sample_seed=3)  # fmt: skip
    assert again.texts == lhs.texts
    first = json.loads(lhs.texts[0])
    assert first["colliders"][0]["restitution"] == runs[0]["colliders.ground.restitution"]


@pytest.mark.parametrize("path", sorted(glob.glob(str(ROOT / "scenes" / "*.toml"))))
def test_every_example_scene_pickles_and_continues_bitwise(path):
    scene = motes.Scene.load(path)
    system = scene.build()
    runner = Runner.for_simulation(system, scene.simulation)
    for k in range(1, 4):
        runner.to_frame(k)
    twin = pickle.loads(pickle.dumps(system))
    twin_runner = Runner.for_simulation(twin, scene.simulation, frame=3)
    for k in range(4, 7):
        runner.to_frame(k)
        twin_runner.to_frame(k)
    assert twin.time == system.time
    assert np.array_equal(np.asarray(twin.positions), np.asarray(system.positions))
    if isinstance(system, motes.ParticleSystem):
        assert np.array_equal(np.asarray(twin.velocities), np.asarray(system.velocities))
        assert np.array_equal(np.asarray(twin.ids), np.asarray(system.ids))


def test_importing_motes_loads_no_dask_and_a_missing_extra_names_the_pip_command(monkeypatch):
    code = "import sys, motes, motes.cli; motes.cli._parser(); print(sorted(m for m in ('dask', 'distributed', 'xarray', 'zarr') if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "[]", r.stderr
    import importlib.util

    from motes.sweeps import task as sweeps

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "zarr" else real(name, *a)
    )
    with pytest.raises(motes.MotesError, match=r'pip install "motes\[sweep\]"'):
        sweeps.need()


def frames_baked(system, bake):
    """A user metric of the run's bake: its frame count."""
    return len(bake)


def test_bake_writes_each_run_and_a_metric_may_read_it(client, scene_file, tmp_path):
    out = tmp_path / "s"
    params = {"colliders.ground.restitution": "0.3,0.7"}
    with pytest.raises(motes.InputError, match="give bake=True"):
        motes.sweep(scene_file, params, metrics={"n": frames_baked}, client=client, out=out)
    ds = motes.sweep(
        scene_file,
        params,
        metrics={"n": frames_baked, "final": final_state},
        client=client,
        out=out,
        bake=True,
    )
    assert (ds["status"].values == 1).all()
    for i, r in enumerate((0.3, 0.7)):
        bake = motes.open_bake(out / "bakes" / f"run-{i:05d}")  # checksums verified
        assert len(bake) == ds["n"].values[i] == 7  # 0.3 s at 20 frames/s
        ps = _alone(scene_file, {"colliders[0].restitution": r})
        assert np.array_equal(np.asarray(bake[-1].positions), np.asarray(ps.positions))
        assert np.array_equal(ds["final"].values[i], _state(ps))


def test_the_example_sweep_file_is_valid_and_runs_small(client, tmp_path):
    from motes.sweeps.command import read_sweep_file

    example = ROOT / "scenes" / "sweeps" / "spray.toml"
    found = read_sweep_file(str(example))
    assert found is not None
    scene_path, fixed, swept = found
    assert Path(scene_path).resolve() == (ROOT / "scenes" / "spray.toml").resolve()
    scene = motes.Scene.load(scene_path, overrides=fixed)
    whole = motes.sweeps.plan(scene, swept)  # every one of its runs is a valid scene
    assert whole.design.shape == (8, 5, 3)
    assert whole.record["title"] == "Bouncing spray: restitution × drag"
    # the file with the command line's --param and --set on top, made small
    out = tmp_path / "s"
    r = _sweep_cli(str(example), "--param", "colliders.ground.restitution=0.2,0.9",
                   "--param", "simulation.seed=1", "--set", "particles.spray.count=30",
                   "--set", "simulation.duration=0.2", "--out", str(out),
                   "--scheduler", client.scheduler.address, "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    ds = motes.open_sweep(out)
    assert ds["status"].shape == (2, 5, 1) and (ds["status"].values == 1).all()
    assert (ds["particles"].values == 30).all()


def test_ctrl_c_stops_the_sweep_and_its_local_cluster_and_says_how_to_resume(scene_file, tmp_path):
    out = tmp_path / "s"
    args = [sys.executable, "-m", "motes", "sweep", str(scene_file),
            "--param", "colliders.ground.restitution=0.1:0.9:400",
            "--set", "particles.spray.count=2000", "--out", str(out), "--workers", "2"]  # fmt: skip
    # SIGINT as a terminal sends it (a shell's background jobs start with it ignored)
    proc = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 120
        while (_status(out) > 0).sum() < 1 and proc.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        children = subprocess.run(
            ["pgrep", "-P", str(proc.pid)], capture_output=True, text=True
        ).stdout.split()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert f"motes sweep --resume {out}" in err and "Traceback" not in err, err
    assert children, "the LocalCluster's processes"
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{c}").exists() for c in children):
        assert time.monotonic() < deadline, "the cluster's processes outlived the sweep"
        time.sleep(0.1)
    done = (_status(out) > 0).sum()
    assert 1 <= done < 400


def test_a_latin_hypercube_sweep_lies_along_run_and_plots_as_points(client, scene_file, tmp_path):
    params = {"colliders.ground.restitution": "0.2:0.8", "forces.1.k": "0.001:0.01:log"}
    ds = motes.sweep(scene_file, params, samples=6, client=client, out=tmp_path / "s")
    assert ds["status"].dims == ("run",) and ds.sizes["run"] == 6
    r = ds["colliders.ground.restitution"].values
    assert sorted(np.floor((r - 0.2) / 0.6 * 6).astype(int)) == list(range(6))
    for i in (0, 5):
        ps = _alone(
            scene_file,
            {"colliders[0].restitution": float(r[i]), "forces[1].k": float(ds["forces.1.k"][i])},
        )
        assert ds["energy"].values[i] == ps.energy()
    fig = motes.plot_sweep(tmp_path / "s", "energy", out=tmp_path / "p.png")
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("colliders.ground.restitution", "energy (J)")
    assert fig.axes[1].get_ylabel() == "forces.1.k"  # the points' colour
    assert (tmp_path / "p.png").stat().st_size > 1000
