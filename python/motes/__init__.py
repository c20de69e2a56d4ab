"""motes: a physically based particle-system engine.

Witkin's particle system ("Particle System Dynamics", SIGGRAPH '97 course
notes) as a Rust core with a Python front: particles with mass, position and
velocity; force objects that act on whole arrays; a solver interface that
lets any integrator advance any system; collisions with planes.

Example::

    import numpy as np, motes
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.array([[0.0, 1.0, 0.0]]))
    ps.add_force(motes.Gravity(g=(0, -9.81, 0)))
    ps.add_collider(motes.Plane(point=(0, 0, 0), normal=(0, 1, 0), restitution=0.5))
    ps.step(1e-3, integrator="symplectic_euler", steps=1000)

Units are SI throughout: metres, seconds, kilograms, newtons.
"""

from motes import _kinds
from motes._errors import (
    BakeError,
    BakeWriteError,
    ForceError,
    InputError,
    InputTypeError,
    MotesError,
    OutOfMemoryError,
    ParticleIndexError,
    SceneError,
    SolverError,
)
from motes._kinds import *  # noqa: F403 (one class per declared force and collider kind)
from motes._motes import (
    INTEGRATORS,
    FlowSystem,
    ForceField,
    ParticleSystem,
    RotationFlow,
    State,
    Stats,
    UniformFlow,
    __version__,
    get_num_threads,
    integrate,
    memory_bandwidth,
    set_num_threads,
    set_simd_level,
    simd_level,
    simd_levels,
)
from motes.ramps import Ramp, Ramps


def _running_the_command() -> bool:
    """Whether this process is the ``motes`` command (or ``python -m
    motes``), whose warnings read ``motes: warning: ...``."""
    import os
    import sys

    name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    if name in ("motes", "motes.exe"):
        return True
    # python -m motes: argv[0] is still "-m" while the package imports
    argv = list(getattr(sys, "orig_argv", []))
    return "-m" in argv[:-1] and argv[argv.index("-m") + 1] == "motes"


def _environment_warning(text: str) -> None:
    """A bad environment variable, said once at import: a RuntimeWarning
    for a program that imports motes, a line on stderr from the command."""
    import sys
    import warnings

    if _running_the_command():
        print(f"motes: warning: {text}", file=sys.stderr)
    else:
        warnings.warn(text, RuntimeWarning, stacklevel=4)


def _check_thread_variable() -> None:
    """Warns once, at import, when MOTES_NUM_THREADS is not a thread count."""
    import os

    value = os.environ.get("MOTES_NUM_THREADS")
    if value is None:
        return
    try:
        ok = int(value.strip()) >= 1
    except ValueError:
        ok = False
    if not ok:
        _environment_warning(
            f"MOTES_NUM_THREADS={value!r} is not a whole number >= 1; motes uses one thread"
        )


_check_thread_variable()


def _check_simd_variable() -> None:
    """Warns once, at import, when MOTES_SIMD names no level this CPU has."""
    from motes import _motes

    try:
        _motes.simd_level_from_env()
    except MotesError as e:
        _environment_warning(f"{e}; motes uses the widest level this CPU has ({simd_level()})")


_check_simd_variable()


def _register_attributes() -> None:
    """``ParticleSystem.attributes`` is a mutable mapping (name -> array)."""
    from collections.abc import MutableMapping

    from motes import _motes

    MutableMapping.register(_motes.Attributes)


_register_attributes()

# scenes and bakes import pydantic; load them on first use
_LAZY = {
    "Scene": ("motes.scene", "Scene"),
    "bake": ("motes.bakes.systems", "bake"),
    "solve_ivp": ("motes._ivp", "solve_ivp"),
    "resume": ("motes.bakes.writer", "resume"),
    "open_bake": ("motes.bakes.reader", "open_bake"),
    "Bake": ("motes.bakes.reader", "Bake"),
    "export": ("motes._export", "export"),
    "view": ("motes.viewer.server", "view"),
    # sweeps import Dask, xarray and Zarr (the sweep extra) only when they run
    "sweep": ("motes.sweeps", "sweep"),
    "open_sweep": ("motes.sweeps", "open_sweep"),
    "plot_sweep": ("motes.sweeps", "plot_sweep"),
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'motes' has no attribute {name!r}")


__all__ = [
    "INTEGRATORS",
    "Bake",
    "BakeError",
    "BakeWriteError",
    "Scene",
    "SceneError",
    "bake",
    "export",
    "solve_ivp",
    "open_bake",
    "open_sweep",
    "plot_sweep",
    "sweep",
    "resume",
    "view",
    "FlowSystem",
    "ForceError",
    "ForceField",
    "InputError",
    "InputTypeError",
    "MotesError",
    "OutOfMemoryError",
    "ParticleIndexError",
    "ParticleSystem",
    "Ramp",
    "Ramps",
    "State",
    "RotationFlow",
    "SolverError",
    "Stats",
    "UniformFlow",
    "__version__",
    "get_num_threads",
    "integrate",
    "memory_bandwidth",
    "set_num_threads",
    "set_simd_level",
    "simd_level",
    "simd_levels",
    *_kinds.__all__,
]
