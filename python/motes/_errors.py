"""The exception tree of motes.

Every error motes raises on purpose is a :class:`MotesError`. Where a
built-in exception fits, the motes class derives from it too, so
``except ValueError`` keeps working:

- :class:`InputError` (also ``ValueError``): a bad argument — wrong dimension,
  array shape, non-positive mass, non-finite value, parameter out of range,
  unknown integrator name, ``dt <= 0``.
- :class:`InputTypeError` (an ``InputError`` and a ``TypeError``): an
  argument of the wrong type or dtype — ``None``, a bool, string, complex or
  object array, or a numpy masked array where real numbers belong.
- :class:`OutOfMemoryError` (also ``MemoryError``): a size asked for (particles,
  an integrator's buffers, ``memory_bandwidth``'s arrays) that memory or the
  address space cannot hold; the message names the bytes asked for, and
  nothing was changed.
- :class:`SceneError` (an ``InputError``): a scene file with problems; it
  holds every problem found, each with its file, line, column and key path.
- :class:`BakeError` (an ``InputError``): a bake folder that is missing,
  corrupted (a checksum that does not match names the frame) or in the way.
- :class:`BakeWriteError`: a bake could not be written to the end (a full
  disk, a file size limit, an I/O error); it names the file and what was
  being written. The frames written before it are kept.
- :class:`ParticleIndexError` (also ``IndexError``): an index that names no
  particle (a spring end, a pin).
- :class:`ForceError`: a force object or a user callback failed during a step,
  or returned the wrong shape. A callback's own exception is its ``__cause__``.
- :class:`SolverError`: the integration could not go on — a particle's state
  became non-finite, or the adaptive step size underflowed.

Wrong argument *types* of plain parameters (a string where a number belongs)
raise the built-in ``TypeError``; arrays of the wrong kind raise
``InputTypeError``, which is one too. Counts and indices of any size that
are out of range (``steps=2**63``, ``remove_force(-1)``) are ``InputError``,
never ``OverflowError``. A ``KeyboardInterrupt`` (Ctrl-C during a long call,
or raised inside a force callback) stays a ``KeyboardInterrupt``.

The classes the engine raises are made by the compiled module
(``motes._motes``) and re-exported here; the scene and bake errors, raised
by the Python layer only, derive from them.
"""

from motes._motes import (
    ForceError,
    InputError,
    InputTypeError,
    MotesError,
    OutOfMemoryError,
    ParticleIndexError,
    SolverError,
)


class SceneError(InputError):
    """A scene with problems; ``problems`` lists each one (see ``motes.scene``)."""

    def __init__(self, problems: list) -> None:  # list[motes.scene.Problem]
        self.problems = problems
        super().__init__("\n".join(str(p) for p in problems))


class BakeError(InputError):
    """A bake folder that cannot be used: missing, corrupted or in the way."""


class BakeWriteError(MotesError):
    """A bake that could not be written to the end (full disk, file size
    limit, I/O error); names the file. ``motes run --resume`` continues it."""


__all__ = [
    "MotesError",
    "InputError",
    "InputTypeError",
    "OutOfMemoryError",
    "SceneError",
    "BakeError",
    "BakeWriteError",
    "ParticleIndexError",
    "ForceError",
    "SolverError",
]
