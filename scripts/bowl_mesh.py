"""Writes scenes/bowl.obj, the bowl of scenes/bowl.toml: the lower half of a
sphere (centre (0, 0.6, 0) m, radius 0.5 m), open at the top, as a UV mesh
of 8 bands by 32 sectors (a point at the bottom), its normals pointing into
the bowl. The coordinates are float32 values written exactly, so the same
mesh written as PLY or STL (float32) holds the same numbers.

    python scripts/bowl_mesh.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

FILE = Path(__file__).resolve().parent.parent / "scenes" / "bowl.obj"
CENTER = (0.0, 0.6, 0.0)
RADIUS = 0.5
BANDS, SECTORS = 8, 32


def bowl() -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3), triangles (m, 3)) of the bowl."""
    cx, cy, cz = CENTER
    v = [(cx, cy - RADIUS, cz)]  # the bottom
    for i in range(1, BANDS + 1):
        polar = math.pi / 2 * i / BANDS  # from the bottom up to the rim
        for j in range(SECTORS):
            a = 2 * math.pi * j / SECTORS
            v.append(
                (
                    cx + RADIUS * math.sin(polar) * math.cos(a),
                    cy - RADIUS * math.cos(polar),
                    cz + RADIUS * math.sin(polar) * math.sin(a),
                )
            )

    def ring(i: int, j: int) -> int:
        return 1 + (i - 1) * SECTORS + j % SECTORS

    t = [(0, ring(1, j + 1), ring(1, j)) for j in range(SECTORS)]
    for i in range(1, BANDS):
        for j in range(SECTORS):
            t.append((ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)))
            t.append((ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)))
    vertices = np.asarray(v, dtype=np.float32).astype(np.float64)
    return vertices, np.asarray(t, dtype=np.int64)


def obj_text(vertices: np.ndarray, triangles: np.ndarray, comment: str) -> str:
    """An OBJ file of the mesh (each coordinate as its shortest exact repr)."""
    lines = [f"# {comment}"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles.tolist()]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    v, t = bowl()
    FILE.write_text(obj_text(v, t, "the bowl of scenes/bowl.toml (python scripts/bowl_mesh.py)"))
    print(f"wrote {FILE}: {len(v)} vertices, {len(t)} triangles")
