"""Scene files: validation with places, the generators, the schema and the docs."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import motes
from motes import scene as sc
from motes.scene.checks import count_springs

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "scenes_bad"
EXAMPLES = sorted((ROOT / "scenes").glob("*.toml"))

# file -> (line of the first problem, text the message must hold)
CORPUS = {
    "bad_dtype.toml": (2, "expected 'float64' or 'float32'"),
    "bad_integrator.toml": (2, "did you mean `rk45`?"),
    "bad_name.toml": (2, "is not a valid name"),
    "binary_garbage.toml": (1, "not UTF-8 text"),
    "duplicate_name.toml": (9, "the name `dots` is taken by particles[0]"),
    "empty.toml": (1, "the scene is empty"),
    "flow_with_springs.toml": (16, "a `flow` system has no springs"),
    "flow_without_field.toml": (2, "needs a [flow] table"),
    "grid_springs_on_line.toml": (10, "`grid` springs need a grid set"),
    "huge_count.toml": (6, "of memory (1,000,000,000,000 particles"),
    "huge_grid.toml": (4, "of memory (1,000,000,000,000,000 particles"),
    "inf_dt.toml": (2, "simulation.dt: expected a finite number"),
    "json_duplicate_key.json": (1, "duplicate key 'dt'"),
    "json_nan.json": (2, "NaN is not valid JSON"),
    "json_syntax.json": (4, "invalid JSON"),
    "json_top_array.json": (1, "a scene is a table of settings"),
    "json_unknown_key.json": (2, "unknown key `durration`; did you mean `duration`?"),
    "missing_reference.toml": (10, "no particle set is named `dot`; did you mean `dots`?"),
    "missing_required.toml": (1, "particles[0]: missing required key `end`"),
    "missing_shape.toml": (1, "particles[0]: missing key `shape`"),
    "misspelt_stiffness.toml": (11, "unknown key `stifness`; did you mean `stiffness`?"),
    "nan_drag.toml": (10, "forces[0].k: expected a finite number"),
    "negative_mass.toml": (7, "particles[0].mass: must be > 0"),
    "no_particles.toml": (1, "a scene needs particle sets or emitters"),
    "nul_byte.toml": (2, "NUL byte"),
    "only_comments.toml": (1, "the scene is empty"),
    "pair_out_of_range.toml": (11, "springs[0].pairs[1][1]: index -11 is out of range"),
    "pin_out_of_range.toml": (10, "pins[0].indices[1]: index 10 is out of range"),
    "restitution_range.toml": (12, "colliders[0].restitution: must be <= 1"),
    "sphere_in_2d.toml": (6, "a sphere needs dim = 3"),
    "syntax_duplicate_key.toml": (3, "invalid TOML: duplicate key"),
    "syntax_float_overflow.toml": (2, "out of range"),
    "syntax_header.toml": (1, "invalid TOML"),
    "syntax_integer_overflow.toml": (6, "integer out of range"),
    "syntax_missing_equals.toml": (2, "invalid TOML"),
    "syntax_unquoted_string.toml": (2, "string values must be quoted"),
    "unknown_force.toml": (9, "unknown type `gravty`; did you mean `gravity`?"),
    "unknown_shape.toml": (3, "unknown shape `cube`"),
    "unknown_simulation_key.toml": (2, "unknown key `integrater`; did you mean `integrator`?"),
    "unknown_top_key.toml": (1, "unknown key `partcles`; did you mean `particles`?"),
    "vector_length.toml": (10, "forces[0].g: expected 3 components (dim = 3), got 2"),
    "wrong_type_bool.toml": (11, "springs[0].closed: expected true or false"),
    "wrong_type_count.toml": (6, "particles[0].count: expected a whole number"),
    "wrong_type_dt.toml": (2, "simulation.dt: expected a number, got the string 'fast'"),
    "wrong_type_particles.toml": (1, "particles: expected an array"),
    "wrong_type_table.toml": (2, "simulation.dt: expected a number, got a table"),
    "wrong_type_vector.toml": (4, "particles[0].start[1]: expected a number"),
    "zero_fps.toml": (2, "simulation.fps: must be > 0"),
    "zero_normal.toml": (11, "colliders[0].normal: the normal must not be zero"),
}


def test_the_corpus_is_whole():
    files = {p.name for p in BAD.iterdir()}
    assert files == set(CORPUS), "every malformed scene has its expectation, and back"
    assert len(files) >= 30


@pytest.mark.parametrize("name", sorted(CORPUS))
def test_malformed_scene_is_refused_with_its_place(name):
    line, text = CORPUS[name]
    path = BAD / name
    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and "panicked" not in r.stderr
    assert text in r.stderr
    places = re.findall(rf"^{re.escape(str(path))}:(\d+):(\d+): ", r.stderr, re.M)
    assert places, f"no file:line:column in {r.stderr!r}"
    assert int(places[0][0]) == line, r.stderr


def test_every_problem_is_reported_at_once():
    text = (BAD.parent / "scenes_bad" / "misspelt_stiffness.toml").read_text()
    text = text.replace("count = 10", "count = -3") + '\n[[forces]]\ntype = "drag"\nk = "a lot"\n'
    with pytest.raises(motes.SceneError) as e:
        motes.Scene.from_toml(text, source="many.toml")
    paths = [p.path for p in e.value.problems]
    assert paths == ["particles[0].count", "springs[0].stifness", "forces[0].k"]
    assert [p.line for p in e.value.problems] == [6, 11, 15]
    assert all(p.source == "many.toml" for p in e.value.problems)


def test_problem_columns_point_at_the_value():
    text = (
        '[[particles]]\nname = "a"\nshape = "line"\nstart = [0, 0, 0]\nend = [1, 0, 0]\ncount = 1\n'
    )
    with pytest.raises(motes.SceneError) as e:
        motes.Scene.from_toml(text)
    (p,) = e.value.problems
    assert (p.line, p.column, p.path) == (6, 9, "particles[0].count")
    assert "must be >= 2" in p.message


def test_scene_errors_are_value_errors():
    with pytest.raises(ValueError):
        motes.Scene.from_toml("particles = 1")


def test_missing_file_is_a_scene_error(tmp_path):
    with pytest.raises(motes.SceneError, match="cannot read"):
        motes.Scene.load(tmp_path / "nope.toml")
    r = subprocess.run(
        [sys.executable, "-m", "motes", "run", str(tmp_path / "nope.toml")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "cannot read" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_scene_validates_and_runs(path, tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "motes", "validate", str(path)], capture_output=True, text=True
    )
    assert r.returncode == 0 and "valid" in r.stdout, r.stderr
    # a few frames of it, baked
    text = re.sub(r"(?m)^duration = .*$", "duration = 0.1", path.read_text())
    scene = motes.Scene.from_toml(text, source=str(path), folder=path.parent)
    bake = motes.bake(scene, tmp_path / "out")
    assert len(bake) == scene.simulation.frames >= 3
    assert np.all(np.isfinite(bake[-1].positions))
    assert not np.array_equal(bake[0].positions, bake[-1].positions), "nothing moved"


def test_toml_and_json_give_the_same_system():
    path = ROOT / "scenes" / "cloth.toml"
    a = motes.Scene.load(path).build()
    data = tomllib.loads(path.read_text())
    b = motes.Scene.from_json(json.dumps(data)).build()
    c = motes.Scene.from_dict(data).build()
    for other in (b, c):
        assert np.array_equal(a.positions, other.positions)
        assert np.array_equal(a.masses, other.masses)
        assert a.n_springs == other.n_springs
        assert np.array_equal(a.compute_forces(), other.compute_forces())


def _scene(particles: str, extra: str = "", dim: int = 3, seed: int = 0) -> sc.Scene:
    return motes.Scene.from_toml(
        f"[simulation]\ndim = {dim}\nseed = {seed}\n\n[[particles]]\n{particles}\n{extra}"
    )


def test_the_same_seed_gives_the_same_bits_and_another_does_not():
    body = 'name = "a"\nshape = "box"\nmin = [0, 0, 0]\nmax = [1, 2, 3]\ncount = 500\nvelocity_spread = 0.1'
    a, b, c = (_scene(body, seed=s).build() for s in (1, 1, 2))
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
    assert not np.array_equal(a.positions, c.positions)
    x = a.positions
    assert x.min(axis=0).min() >= 0 and np.all(x.max(axis=0) <= [1, 2, 3])
    # velocities: N(0, 0.1) per component
    assert abs(a.velocities.std() - 0.1) < 0.01


def test_cloth_of_the_issue_has_its_spring_count_and_lengths():
    # 256 x 256 grid: structural + shear + bend = 390,658 springs (issue 3)
    s = _scene(
        'name = "cloth"\nshape = "grid"\ncounts = [256, 1, 256]\nspacing = 0.01',
        '[[springs]]\nkind = "grid"\nset = "cloth"\n',
    )
    pairs = s.springs()
    assert len(pairs) == 390_658 == count_springs(s.model)
    assert len({(min(a, b), max(a, b)) for a, b in pairs.tolist()}) == len(pairs), "no duplicates"
    x = s.build().positions
    lengths = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    values, counts = np.unique(np.round(lengths / 0.01, 9), return_counts=True)
    assert dict(zip(values.tolist(), counts.tolist(), strict=True)) == {
        1.0: 2 * 256 * 255,
        round(math.sqrt(2), 9): 2 * 255 * 255,
        2.0: 2 * 256 * 254,
    }


def test_grid_index_order_is_x_fastest():
    s = _scene('name = "g"\nshape = "grid"\norigin = [1, 2, 3]\ncounts = [3, 2, 4]\nspacing = 0.5')
    x = s.build().positions
    i, j, k = 2, 1, 3
    assert np.array_equal(x[i + 3 * (j + 2 * k)], [1 + 0.5 * i, 2 + 0.5 * j, 3 + 0.5 * k])


def test_line_chain_and_pins():
    s = _scene(
        'name = "c"\nshape = "line"\nstart = [0, 1, 0]\nend = [2, 1, 0]\ncount = 5',
        '[[springs]]\nkind = "chain"\nset = "c"\nclosed = true\n\n[[pins]]\nset = "c"\nindices = [0, -1]\n',
    )
    ps = s.build()
    assert np.array_equal(ps.positions[:, 0], [0, 0.5, 1, 1.5, 2])
    assert s.springs().tolist() == [[0, 1], [1, 2], [2, 3], [3, 4], [4, 0]]
    assert ps.pinned.tolist() == [True, False, False, False, True]


def test_sets_follow_each_other_and_pairs_cross_sets():
    s = _scene(
        'name = "a"\nshape = "points"\npositions = [[0, 0, 0], [1, 0, 0]]\nmasses = [1, 2]\n\n'
        '[[particles]]\nname = "b"\nshape = "line"\nstart = [0, 1, 0]\nend = [0, 2, 0]\ncount = 3',
        '[[springs]]\nkind = "pairs"\nset = "a"\nto_set = "b"\npairs = [[0, 0], [1, -1]]\n',
    )
    assert [(x.name, x.start, x.count) for x in s.layout()] == [("a", 0, 2), ("b", 2, 3)]
    assert s.springs().tolist() == [[0, 2], [1, 4]]
    assert s.build().masses.tolist() == [1, 2, 1, 1, 1]


@pytest.mark.parametrize("placement", ["random", "jittered"])
@pytest.mark.parametrize("surface", [False, True])
def test_sphere_and_disk_placements(placement, surface):
    flag = "true" if surface else "false"
    s = _scene(
        f'name = "s"\nshape = "sphere"\ncenter = [1, 2, 3]\nradius = 0.5\ncount = 700\n'
        f'placement = "{placement}"\nsurface = {flag}'
    )
    r = np.linalg.norm(s.build().positions - [1, 2, 3], axis=1)
    assert len(r) == 700
    if surface:
        assert np.allclose(r, 0.5)
    else:
        # uniform in a ball: P(r < R/2) = 1/8; jittered cells may poke out by half a cell
        slack = 0.5 * 2 / 9 * math.sqrt(3) if placement == "jittered" else 1e-12
        assert r.max() <= 0.5 + slack
        assert abs(np.mean(r < 0.25) - 1 / 8) < 0.04
    d = _scene(
        'name = "d"\nshape = "disk"\ncenter = [0, 0, 0]\nradius = 1\ncount = 300\nnormal = [0, 0, 2]\n'
        f'placement = "{placement}"\nsurface = {flag}'
    ).build()
    assert np.allclose(d.positions[:, 2], 0, atol=1e-12), "in the plane normal to z"
    d2 = _scene(
        f'name = "d"\nshape = "disk"\ncenter = [0, 0]\nradius = 1\ncount = 300\nplacement = "{placement}"',
        dim=2,
    ).build()
    assert d2.positions.shape == (300, 2)


def test_jittered_box_puts_one_particle_per_cell():
    s = _scene(
        'name = "b"\nshape = "box"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\ncount = 64\nplacement = "jittered"'
    )
    cells = np.floor(s.build().positions * 4).astype(int)
    assert len({tuple(c) for c in cells.tolist()}) == 64


def test_flow_scene_builds_a_flow_system_that_keeps_radii():
    s = motes.Scene.load(ROOT / "scenes" / "flow.toml")
    fs = s.build()
    assert isinstance(fs, motes.FlowSystem)
    r0 = np.linalg.norm(fs.positions, axis=1)
    fs.advance(math.pi, "rk45", rtol=1e-10, atol=1e-12)
    assert np.allclose(np.linalg.norm(fs.positions, axis=1), r0, rtol=0, atol=1e-7)


def test_json_schema_is_generated_and_checked_in():
    schema = sc.json_schema()
    on_disk = json.loads((ROOT / "docs" / "scene.schema.json").read_text())
    assert on_disk == schema, "regenerate docs/scene.schema.json with `motes schema`"
    jsonschema.Draft202012Validator.check_schema(schema)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_satisfy_the_json_schema(path):
    # an independent validator of the same rules
    jsonschema.validate(tomllib.loads(path.read_text()), sc.json_schema())


def test_json_schema_rejects_what_the_validator_rejects():
    schema = sc.json_schema()
    for name in (
        "misspelt_stiffness.toml",
        "negative_mass.toml",
        "unknown_shape.toml",
        "wrong_type_dt.toml",
    ):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(tomllib.loads((BAD / name).read_text()), schema)


def test_docs_reference_is_generated_from_the_models():
    doc = (ROOT / "docs" / "scenes.md").read_text()
    assert sc.reference_markdown() in doc, "regenerate with `motes schema --markdown`"


def test_integrator_names_match_the_core():
    assert list(sc.INTEGRATOR_NAMES) == motes.INTEGRATORS
