"""Load a scene file, bake it to a folder, and read the bake back.

    .venv/bin/python examples/bake_scene.py [SCENE] [OUT]

SCENE defaults to scenes/chain.toml of this repository, OUT to a new
temporary folder. The bake is a folder of .npy arrays and a JSON manifest
(see docs/bakes.md); positions are in m, times in s.
"""

import sys
import tempfile
from pathlib import Path

import motes

here = Path(__file__).resolve().parent
scene_path = Path(sys.argv[1]) if len(sys.argv) > 1 else here.parent / "scenes" / "chain.toml"
out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(tempfile.mkdtemp()) / "chain.bake"

scene = motes.Scene.load(scene_path)  # every problem at once, with line and column
print(f"{scene_path.name}: {scene.n_particles} particles, {scene.simulation.frames} frames")
bake = motes.bake(scene, out)  # one frame per 1/fps s, written as it runs

bake = motes.open_bake(out)  # checks every file's sha256
last = bake[-1]
print(f"baked {len(bake)} frames to {bake.path}, the last at t = {last.time:.3f} s")
print(
    f"particle 0 (pinned) at {last.positions[0].tolist()} m; particle {bake.n - 1} at "
    f"{[round(c, 4) for c in last.positions[-1].tolist()]} m"
)
