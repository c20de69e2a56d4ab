"""The README's examples run as written."""

import os
import pathlib
import re
import shutil
import subprocess
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _blocks(lang: str) -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def _main_example() -> list[str]:
    """The Python examples of "In Python" (the living system's is apart)."""
    return [b for b in _blocks("python") if "ParticleSystem" in b and "add_emitter" not in b]


def test_readme_python_example_runs(capsys):
    blocks = _main_example()
    assert blocks, "the README has a Python example"
    assert len(blocks[0].strip().splitlines()) <= 20
    exec(compile(blocks[0], "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "t = 3.0 s" in out and "Stats(" in out


def test_readme_bake_example_runs(tmp_path, monkeypatch, capsys):
    (command,) = [b for b in _blocks("bash") if "--out cloth.bake" in b]
    shutil.copytree(ROOT / "scenes", tmp_path / "scenes")
    argv = command.strip().split()
    assert argv[:2] == [".venv/bin/motes", "run"]
    r = subprocess.run(
        [sys.executable, "-m", "motes", *argv[1:], "--no-progress"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert r.returncode == 0, r.stderr
    (code,) = [b for b in _blocks("python") if "open_bake" in b]
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert out.strip() == "91 3.0"


def test_readme_checkpoint_example_runs_after_the_first(capsys):
    first = _main_example()[0]
    (code,) = [b for b in _blocks("python") if "ps.state()" in b]
    scope: dict = {}
    exec(compile(first, "README.md", "exec"), scope)
    n, springs = scope["ps"].n, scope["ps"].n_springs
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["ps"].n == n - 1 and scope["ps"].n_springs == springs


def test_readme_living_example_runs_and_prints_what_it_says(capsys):
    (code,) = [b for b in _blocks("python") if "add_emitter" in b]
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    jet = scope["jet"]
    ids = jet.ids
    # the j-th particle is born at j / (1000/s): j = 0..1499 within 1.5 s;
    # the first fell below the ground and are gone
    assert ids[-1] == 1499 and ids[0] > 0 and (ids[1:] > ids[:-1]).all()
    assert 0 < jet.n < 1500 and 1.0 < jet.ages.max() <= 1.5
    assert capsys.readouterr().out.split()[0] == str(jet.n)
    # the colour ramp: linear from its first key to its last in age / lifetime
    a = jet.ages / jet.lifetimes
    first, last = np.array([1.0, 0.9, 0.6]), np.array([0.3, 0.0, 0.0])
    np.testing.assert_allclose(scope["rgb"], first + a[:, None] * (last - first), atol=1e-12)
