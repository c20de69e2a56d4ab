"""Bakes: a simulation written to disk frame by frame, readable without motes.

- :mod:`~motes.bakes.format`: the folder's layout, the manifest, checksums;
- :mod:`~motes.bakes.writer`: :func:`bake` and :func:`resume`;
- :mod:`~motes.bakes.reader`: :func:`open_bake`, :class:`Bake`, :class:`Frame`;
- :mod:`~motes.bakes.colliders`: the colliders' geometry and poses a bake
  holds (:class:`ColliderGeometry`, :class:`ColliderPoses`).

The layout is described in ``docs/bakes.md`` and in :mod:`motes.bakes.format`.
(The package is ``bakes``, not ``bake``: ``motes.bake`` is the function.)
"""

from motes.bakes.colliders import ColliderGeometry, ColliderPoses
from motes.bakes.reader import Bake, Frame, open_bake
from motes.bakes.writer import Progress, bake, check_out, check_resumable, resume

__all__ = [
    "Bake",
    "ColliderGeometry",
    "ColliderPoses",
    "Frame",
    "Progress",
    "bake",
    "check_out",
    "check_resumable",
    "open_bake",
    "resume",
]
