"""The same bits as recorded before the core's redesign.

tests/data/fingerprints.json holds the sha256 of the final state of every
bench scene (quick sizes here; ``scripts/fingerprints.py --check --full``
checks the full ones) and of every frame of every example scene's bake,
whole and resumed. A change that alters any of them must say why in
CHANGELOG.md and re-record them.
"""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load_script():
    spec = importlib.util.spec_from_file_location(
        "fingerprints", ROOT / "scripts" / "fingerprints.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_results_are_bitwise_those_recorded_before_the_redesign():
    fp = load_script()
    recorded = json.loads(fp.FILE.read_text())["entries"]
    now = fp.compute(full=False)
    assert set(now) <= set(recorded)
    assert fp.compare(recorded, now) == []


def test_a_resumed_bake_has_the_frames_of_the_whole_one():
    recorded = json.loads((ROOT / "tests" / "data" / "fingerprints.json").read_text())["entries"]
    resumed = [k for k in recorded if " resumed at " in k]
    assert len(resumed) == len(list((ROOT / "scenes").glob("*.toml")))
    for key in resumed:
        assert recorded[key] == recorded[key.split(" resumed at ")[0]], key


def test_the_fingerprint_changes_with_a_single_bit():
    import numpy as np

    fp = load_script()
    x = np.linspace(0.0, 1.0, 12).reshape(4, 3)
    y = x.copy()
    y.view(np.uint64)[2, 1] ^= 1  # one ulp
    assert fp.digest(x) != fp.digest(y)
    assert fp.digest(x) != fp.digest(x.astype(np.float32))
