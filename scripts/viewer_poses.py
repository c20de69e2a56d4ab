"""Writes ``web/tests/poses.json``: moving colliders as the viewer's server
sends them to the page (``motes.viewer.session``), and the poses a bake
stores for them at each frame (computed by the engine while it ran), for
``web/tests/shapes.test.ts`` to check that the page's ``poseAt`` puts each
collider where the bake has it. ``tests/test_bake_colliders.py`` checks
that the committed file is what this script writes now.

    python scripts/viewer_poses.py          # writes web/tests/poses.json
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "web" / "tests" / "poses.json"

SCENE = """
title = "moving colliders, for the viewer's poses"
[simulation]
integrator = "symplectic_euler"
dt = 1e-2
duration = 2.0
fps = 5
[[particles]]
name = "p"
shape = "points"
positions = [[0.0, 9.0, 0.0]]
[[colliders]]
name = "paddle"
type = "box"
center = [0.0, 1.0, 0.0]
half_extents = [0.7, 0.03, 0.2]
angular_velocity = [0.0, 0.0, -4.0]
[[colliders]]
name = "drifter"
type = "capsule"
a = [-1.0, 0.5, 0.0]
b = [1.0, 0.7, 0.5]
radius = 0.1
velocity = [0.3, 0.0, -0.2]
angular_velocity = [0.5, 1.0, -0.25]
[[colliders]]
name = "keyed"
type = "sphere"
center = [0.0, 2.0, 0.0]
radius = 0.3
keys = [
  { t = 0.2, center = [0.0, 2.0, 0.0] },
  { t = 1.0, center = [1.0, 2.5, -1.0], rotation = [0.7071067811865476, 0.0, 0.7071067811865476, 0.0] },
  { t = 1.6, rotation = [0.0, 0.0, 0.0, 1.0] },
]
[[colliders]]
name = "floor"
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
"""


def fixture() -> dict[str, Any]:
    """The colliders as the page gets them, and the bake's poses per frame."""
    sys.path.insert(0, str(ROOT / "python"))
    import motes
    from motes.viewer.session import _colliders_of

    with tempfile.TemporaryDirectory() as tmp:
        bake = motes.bake(motes.Scene.from_toml(SCENE), Path(tmp) / "poses.bake")
        frames = []
        for f in bake:
            poses = f.collider_poses
            frames.append(
                {
                    "t": f.time,
                    "positions": poses.positions.tolist(),
                    "rotations": poses.rotations.tolist(),
                }
            )
        return {"colliders": _colliders_of(bake.scene), "frames": frames}


def main() -> None:
    OUT.write_text(json.dumps(fixture(), indent=1) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
