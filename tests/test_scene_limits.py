"""What a valid scene promises: it builds, and its run can finish. Inputs
that used to end in an internal error are located problems (exit 2)."""

from __future__ import annotations

import time
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import pytest

import motes
from motes import _motes, cli
from motes.scene import Scene, SceneModel

ROOT = Path(__file__).resolve().parents[1]

HEAD = '[simulation]\ndim = 3\ndtype = "{dtype}"\nduration = 0.01\n\n[[particles]]\nname = "a"\n'
POINT = 'shape = "points"\npositions = [[0.0, 0.0, 0.0]]\n'

# name -> (dtype, the rest of the scene, line of the culprit, its key path)
REFUSED_BY_THE_BUILD = {
    "plane_normal_of_length_1e-200": (
        "float64",
        POINT + '[[colliders]]\ntype = "plane"\npoint = [0, 0, 0]\nnormal = [0, 1e-200, 0]\n',
        13,
        "colliders[0].normal",
    ),
    "float32_positions": (
        "float32",
        'shape = "points"\npositions = [[1e300, 0.0, 0.0]]\n',
        9,
        "particles[0].positions[0][0]",
    ),
    "float32_masses": (
        "float32",
        POINT + "masses = [1e300]\n",
        10,
        "particles[0].masses[0]",
    ),
    "float32_mass": ("float32", POINT + "mass = 1e300\n", 10, "particles[0].mass"),
    "float32_gravity": (
        "float32",
        POINT + '[[forces]]\ntype = "gravity"\ng = [0, -1e300, 0]\n',
        12,
        "forces[0].g",
    ),
    "float32_drag": (
        "float32",
        POINT + '[[forces]]\ntype = "drag"\nk = 1e300\n',
        12,
        "forces[0].k",
    ),
    "vortex_axis_1e-200": (
        "float64",
        POINT + '[[forces]]\ntype = "vortex"\ncenter = [0, 0, 0]\naxis = [0, 1e-200, 0]\n',
        13,
        "forces[0].axis",
    ),
    "vortex_axis_1e300": (
        "float64",
        POINT + '[[forces]]\ntype = "vortex"\ncenter = [0, 0, 0]\naxis = [0, 1e300, 1e300]\n',
        13,
        "forces[0].axis",
    ),
    "box_of_1e308": (
        "float64",
        'shape = "box"\nmin = [-1e308, 0, 0]\nmax = [1e308, 1, 1]\ncount = 3\n',
        10,
        "particles[0].max[0]",
    ),
    "jitter_overflowing_numpys_uniform": (
        "float64",
        'shape = "grid"\ncounts = [2, 2, 1]\nspacing = 1.0\njitter = 1e308\n',
        11,
        "particles[0].jitter",
    ),
    "float32_velocity": (
        "float32",
        POINT + "velocity = [1e300, 0, 0]\n",
        10,
        "particles[0].velocity[0]",
    ),
    "float32_grid_extent": (
        "float32",
        'shape = "grid"\ncounts = [2, 2, 1]\nspacing = 1e300\n',
        10,
        "particles[0].spacing",
    ),
    "disk_normal_of_length_1e-200": (
        "float64",
        'shape = "disk"\ncenter = [0, 0, 0]\nradius = 1.0\ncount = 3\nnormal = [0, 1e-200, 0]\n',
        12,
        "particles[0].normal",
    ),
    "line_span_overflowing": (
        "float64",
        'shape = "line"\nstart = [-1e308, 0, 0]\nend = [1e308, 0, 0]\ncount = 3\n',
        10,
        "particles[0].end[0]",
    ),
    "float32_attractor_center": (
        "float32",
        POINT + '[[forces]]\ntype = "attractor"\ncenter = [1e300, 0, 0]\n',
        12,
        "forces[0].center",
    ),
    "float32_spring_stiffness": (
        "float32",
        'shape = "line"\nstart = [0, 0, 0]\nend = [1, 0, 0]\ncount = 3\n'
        '[[springs]]\nkind = "chain"\nset = "a"\nstiffness = 1e300\n',
        15,
        "springs[0].stiffness",
    ),
}


def unchecked_build(text: str) -> None:
    """Builds a scene with only the types checked (as the build sees it)."""
    model = SceneModel.model_validate(tomllib.loads(text))
    Scene(model, text, "toml", "<unchecked>").build()


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the unchecked build overflows
@pytest.mark.parametrize("case", sorted(REFUSED_BY_THE_BUILD))
def test_validation_refuses_what_the_build_would_refuse_at_its_place(case):
    dtype, body, line, path = REFUSED_BY_THE_BUILD[case]
    text = HEAD.format(dtype=dtype) + body
    # the build itself refuses it (so the case is real) ...
    with pytest.raises((motes.MotesError, ValueError, OverflowError)):
        unchecked_build(text)
    # ... and validation says so first, at the culprit's line
    with pytest.raises(motes.SceneError) as e:
        Scene.from_toml(text, source="case.toml")
    first = e.value.problems[0]
    assert (first.line, first.path) == (line, path), str(e.value)


@pytest.mark.parametrize(
    ("body", "path"),
    [
        (POINT + "velocity_spread = 1e308\n", "particles[0].velocity_spread"),
        (
            'shape = "sphere"\ncenter = [1e308, 0, 0]\nradius = 1e308\ncount = 3\n',
            "particles[0].radius",
        ),
        (
            'shape = "disk"\ncenter = [0, 0, 0]\nradius = 1.0\ncount = 3\nnormal = [1e300, 1e300, 0]\n',
            "particles[0].normal",
        ),
    ],
)
def test_validation_refuses_random_placements_that_could_overflow(body, path):
    """Random draws that overflow only for some seeds are refused for all."""
    with pytest.raises(motes.SceneError) as e:
        Scene.from_toml(HEAD.format(dtype="float64") + body)
    assert e.value.problems[0].path == path, str(e.value)


def test_a_set_name_that_is_a_table_is_a_located_problem(tmp_path, capsys):
    f = tmp_path / "name.toml"
    f.write_text('[[particles]]\nname = { a = 1 }\nshape = "points"\npositions = [[0, 0, 0]]\n')
    assert cli.main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}:2:8: particles[0].name: expected a string, got a table" in err
    assert "internal error" not in err


def test_json_nested_a_thousand_deep_is_a_located_syntax_problem(tmp_path, capsys):
    f = tmp_path / "deep.json"
    f.write_text('{"particles": ' + "[" * 1000 + "]" * 1000 + "}")
    assert cli.main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    # the 65th bracket, counting the outer object's brace: column 14 + 64
    assert f"{f}:1:78: invalid JSON: arrays and objects nested" in err
    assert "internal error" not in err


@pytest.mark.parametrize("inner", ["[" * 5000 + "]" * 5000, "{b = " * 3000 + "1" + "}" * 3000])
def test_toml_nested_deep_is_a_located_syntax_problem(tmp_path, capsys, inner):
    f = tmp_path / "deep.toml"
    f.write_text("a = " + inner + "\n")
    assert cli.main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}:1:" in err and "invalid TOML" in err and "internal error" not in err


def test_a_step_count_that_could_not_finish_is_refused_at_dt():
    text = HEAD.format(dtype="float64").replace("duration = 0.01", "duration = 10.0\ndt = 1e-300")
    with pytest.raises(motes.SceneError) as e:
        Scene.from_toml(text + POINT)
    (p,) = e.value.problems
    assert (p.line, p.path) == (5, "simulation.dt")
    assert "1e+301 steps" in p.message and "more than could finish" in p.message


def test_particle_steps_that_could_not_finish_are_refused():
    # 2**21 particles (32 MB) for 2**38 steps: 2**59 particle-steps
    text = HEAD.format(dtype="float64").replace(
        "duration = 0.01", f"duration = {2.0**38 * 1e-6}\ndt = 1e-6\nfps = 1e-3"
    )
    body = 'shape = "grid"\ncounts = [128, 128, 128]\nspacing = 1.0\n'
    with pytest.raises(motes.SceneError) as e:
        Scene.from_toml(text + body)
    assert [p.path for p in e.value.problems] == ["simulation.dt"]
    assert "particle-steps for 2,097,152 particles" in e.value.problems[0].message
    # a quarter of it is allowed
    Scene.from_toml(text + body.replace("[128, 128, 128]", "[32, 32, 32]"))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--dt", "1e-300"], "--dt duration / dt"),
        (["--duration", "1e30"], "--duration must be <= 1000000000.0"),
        (["--seed", "-1"], "--seed must be >= 0"),
        (["--seed", str(2**70)], "--seed must be < 9223372036854775808"),
    ],
)
def test_run_options_out_of_range_exit_2_naming_the_option(capsys, args, message):
    start = time.perf_counter()
    assert cli.main(["run", "--no-progress", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "internal error" not in err, err
    assert time.perf_counter() - start < 30  # refused up front, not run


def _toml_points(n: int, one_line: bool) -> str:
    sep = ", " if one_line else ",\n"
    rows = sep.join(f"[{i}.0, 0.5, 0.25]" for i in range(n))
    return f'[[particles]]\nname = "a"\nshape = "points"\npositions = [{rows}]\n'


def _best_time(text: str) -> float:
    """The least CPU time of 3 parses (CPU, not wall: other work on the machine counts less)."""
    best = float("inf")
    for _ in range(3):
        start = time.process_time()
        _motes._parse_toml(text)
        best = min(best, time.process_time() - start)
    return best


def test_toml_places_take_the_same_time_on_one_line_as_on_many():
    """Finding a value's column counted from its line's start made a long
    line quadratic (200,000 positions on one line: 70 s, one per line: 3 s)."""
    # 40,000 positions: quadratic, one line took 11 times as long as many
    n = 40_000
    one, many = _best_time(_toml_points(n, True)), _best_time(_toml_points(n, False))
    assert one < 3 * many + 0.05, (one, many)


def test_toml_columns_count_characters_on_long_lines_with_wide_ones():
    """Columns count characters, not bytes, also far past the line's start."""
    wide = "é" * 100 + "😀" * 50  # 150 characters, 400 bytes
    line = f'x = ["{wide}", ' + ", ".join(str(i) for i in range(300)) + "]"
    _, values, _ = _motes._parse_toml(line + "\n")
    assert values[("x", 0)] == (1, 6)
    after = line.index('", ') + 3  # str indices count characters
    for i in (0, 7, 123, 299):
        col = line.index(f"{i}", after + len(", ".join(str(k) for k in range(i)))) + 1
        assert values[("x", i + 1)] == (1, col), i


FUZZ_CORPUS = sorted((ROOT / "fuzz" / "corpus" / "toml_document").iterdir())


@pytest.mark.parametrize("path", FUZZ_CORPUS, ids=[p.name for p in FUZZ_CORPUS])
def test_every_fuzz_corpus_file_parses_or_is_a_placed_syntax_error(path):
    """The fuzz target's corpus, through the same parser on stable Rust."""
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return
    n_lines = text.count("\n") + 1
    try:
        _, values, keys = _motes._parse_toml(text)
    except ValueError as e:
        message, line, col = e.args
        assert isinstance(message, str) and 1 <= line <= n_lines and col >= 1
        return
    for line, col in [*values.values(), *keys.values()]:
        assert 1 <= line <= n_lines and col >= 1
