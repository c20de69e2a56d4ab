"""The force and collider classes are made from the engine's declarations.

Checked against the declarations themselves (motes._motes.KINDS), against
the generated stubs, and against what the constructors refuse.
"""

import inspect
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motes
from motes import _kinds

ROOT = Path(__file__).resolve().parent.parent
SPECS = {s["name"]: s for s in motes._motes.KINDS}


def sample(spec):
    """Valid values for the required parameters of a 3-D kind."""
    values = {
        "vector": [0.5, 0.0, 0.0],
        "pairs": [[0, 1]],
        "points": [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        "triangles": [[0, 2, 1]],
        "index": 1,
        "number": 1.0,
        "choice": None,
    }
    out = {p["name"]: values[p["kind"]] for p in spec["params"] if p["required"]}
    if spec["name"] == "Plane":
        out["normal"] = [0.0, 1.0, 0.0]
    if spec["name"] == "Box":
        out["half_extents"] = [0.5, 0.5, 0.5]  # a box has volume
    if spec["name"] in ("Capsule", "Cylinder"):
        out["b"] = [0.5, 1.0, 0.0]  # the axis has two different ends
    if spec["name"] == "Kill":
        out.update(region="slower_than", speed=0.1)
    return out


def test_the_stubs_are_current():
    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "stubs.py"), "--check"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_declared_kind_is_a_class_of_motes_with_its_signature():
    assert set(SPECS) == set(_kinds.__all__)
    for name, spec in SPECS.items():
        cls = getattr(motes, name)
        assert issubclass(cls, motes._motes.Kind) and cls.__module__ == "motes"
        sig = inspect.signature(cls)
        assert list(sig.parameters) == [p["name"] for p in spec["params"]]
        for p in spec["params"]:
            default = sig.parameters[p["name"]].default
            if p["required"]:
                assert default is inspect.Parameter.empty
            else:
                assert default == p["default"]
        assert all(p["doc"] in cls.__doc__ for p in spec["params"])


@pytest.mark.parametrize("name", sorted(SPECS))
def test_each_kind_is_made_read_back_and_added(name):
    spec = SPECS[name]
    k = getattr(motes, name)(**sample(spec))
    assert k.kind == name
    again = type(k)(**k.parameters())
    assert repr(again) == repr(k)
    for p in spec["params"]:
        value = getattr(k, p["name"])
        if not p["required"] and p["default"] is not None:
            assert value == p["default"]
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]))
    if spec["category"] == "force":
        ps.add_force(k)
    elif spec["category"] == "collider":
        ps.add_collider(k)
    elif spec["category"] == "emitter":
        ps.add_emitter(k)
    else:
        ps.add_kill_rule(k)
    ps.step(1e-3, "rk4", steps=2)
    assert np.isfinite(ps.positions).all()


def test_the_declared_limits_are_what_the_classes_refuse():
    checked = 0
    for name, spec in SPECS.items():
        for p in spec["params"]:
            if p["kind"] not in ("number", "per_item"):
                continue
            for bad in ([p["min"] - 1] if p["min"] is not None else []) + (
                [p["max"] + 1] if p["max"] is not None else []
            ):
                with pytest.raises(motes.InputError, match=f"{name} {p['name']}"):
                    getattr(motes, name)(**{**sample(spec), p["name"]: bad})
                checked += 1
    assert checked >= 10


def test_wrong_types_and_names_are_type_errors_naming_the_parameter():
    with pytest.raises(TypeError, match="Drag k must be a number, got str"):
        motes.Drag(k="1")
    with pytest.raises(TypeError, match="unexpected keyword argument 'kk'"):
        motes.Drag(kk=1.0)
    with pytest.raises(TypeError, match="missing a required argument: 'normal'"):
        motes.Plane(point=(0, 0, 0))
    with pytest.raises(TypeError, match="NBodyGravity method must be a string"):
        motes.NBodyGravity(method=3)
    with pytest.raises(
        motes.InputError, match="NBodyGravity method must be 'all_pairs' or 'barnes_hut'"
    ):
        motes.NBodyGravity(method="direct")


def test_plane_distance_is_the_signed_distance():
    plane = motes.Plane(point=(0, 1, 0), normal=(0, 2, 0))
    d = plane.distance([[3.0, 4.0, -1.0], [0.0, 0.5, 0.0]])
    np.testing.assert_allclose(d, [3.0, -0.5])
