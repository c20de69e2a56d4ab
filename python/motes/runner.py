"""The frame driver: advances a system frame by frame, as a scene's
``[simulation]`` settings say.

Frame ``k`` is at time ``start + k / fps`` (s). Each frame is one
``advance`` call from the system's time to the frame's: rk45 picks its own
steps within ``rtol``/``atol``; the fixed-step integrators cut the interval
into equal steps of at most ``dt`` (s). The steps are counted from what
``advance`` returns, never estimated.

``motes run``, bakes (``motes.bake``, ``motes.resume``) and the live viewer
all advance their systems through a :class:`Runner`, so that a scene run,
baked or watched takes the same steps.

Example::

    runner = Runner.for_simulation(ps, scene.simulation)
    for k in range(1, scene.simulation.frames):
        runner.to_frame(k)
    print(runner.steps, "steps")
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from motes._motes import FlowSystem, ParticleSystem

if TYPE_CHECKING:
    from motes.scene.models import Simulation

__all__ = ["Frame", "Progress", "Runner", "frame_count", "frames", "run"]


@dataclass
class Progress:
    """What a run reports after each frame (to a progress bar)."""

    frame: int
    frames: int
    """Frames in the whole run."""
    time: float
    """Simulated time (s)."""
    particle_steps: int
    """Steps so far times the number of particles."""
    wall: float
    """Wall-clock time since the run began (s)."""


@dataclass
class Runner:
    """Advances ``system`` one output frame at a time.

    The settings may change between frames (the live viewer's panel changes
    ``integrator`` and ``dt``).
    """

    system: ParticleSystem | FlowSystem
    fps: float = 60.0
    """Output frames per simulated second (1/s)."""
    integrator: str = "symplectic_euler"
    dt: float = 1e-3
    """Largest step of the fixed-step integrators (s)."""
    rtol: float = 1e-6
    """Relative tolerance of rk45."""
    atol: float = 1e-9
    """Absolute tolerance of rk45 (m, m/s)."""
    start: float = 0.0
    """Time of frame 0 (s)."""
    frame: int = 0
    """The frame the system is at."""
    steps: int = 0
    """Steps taken so far, accepted and rejected (rk45 retries count)."""
    evaluations: int = 0
    """Derivative evaluations so far."""
    events: int = 0
    """Impacts rk45 stopped its steps at so far (continuous colliders)."""

    @classmethod
    def for_simulation(
        cls, system: ParticleSystem | FlowSystem, simulation: Simulation, *, frame: int = 0
    ) -> Runner:
        """A runner with the settings of a scene's ``[simulation]``, frame 0 at
        t = 0 and the system at frame ``frame``."""
        return cls(
            system,
            fps=simulation.fps,
            integrator=simulation.integrator,
            dt=simulation.dt,
            rtol=simulation.rtol,
            atol=simulation.atol,
            frame=frame,
        )

    def time_of(self, k: int) -> float:
        """The time of frame ``k`` (s)."""
        return self.start + k / self.fps

    def advance_to(self, t: float) -> int:
        """Advances the system to time ``t`` (s) in one ``advance`` call and
        returns the steps it took (0 when the system is at or past ``t``)."""
        duration = t - self.system.time
        if not duration > 0:
            return 0
        if self.integrator == "rk45":
            stats = self.system.advance(duration, "rk45", rtol=self.rtol, atol=self.atol)
        else:
            stats = self.system.advance(duration, self.integrator, dt=self.dt)
        taken = stats.steps_accepted + stats.steps_rejected
        self.steps += taken
        self.evaluations += stats.evaluations
        self.events += stats.events
        return taken

    def to_frame(self, k: int) -> int:
        """Advances to the time of frame ``k``; returns the steps it took."""
        taken = self.advance_to(self.time_of(k))
        self.frame = k
        return taken

    def next_frame(self) -> int:
        """Advances one frame; returns the steps it took."""
        return self.to_frame(self.frame + 1)

    def restart(self) -> None:
        """Makes the system's present time frame 0 (after a reset)."""
        self.start = self.system.time
        self.frame = 0


@dataclass(frozen=True)
class Frame:
    """A frame of :func:`frames` and :func:`run`: the system is at its time."""

    index: int
    """Frame number, 0 the first (the state it started from)."""
    time: float
    """Simulated time (s)."""
    steps: int
    """Steps taken since the previous frame (0 for frame 0)."""


def frame_count(duration: float, fps: float) -> int:
    """Frames of a run of ``duration`` (s) at ``fps``, the first at its start
    and the last at or before its end (as a scene's ``[simulation]``)."""
    return math.floor(duration * fps * (1 + 1e-12)) + 1


def _runner(
    system: ParticleSystem | FlowSystem,
    duration: float,
    fps: float,
    integrator: str,
    dt: float | None,
    rtol: float | None,
    atol: float | None,
) -> tuple[Runner, int]:
    """A runner from the system's present time, checked, and its frame count."""
    from motes import _motes
    from motes._errors import InputError

    if not (math.isfinite(duration) and duration >= 0):
        raise InputError(f"duration must be finite and >= 0 (s), got {duration!r}")
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be finite and > 0 (1/s), got {fps!r}")
    if integrator not in _motes.INTEGRATORS:
        raise InputError(
            f"unknown integrator {integrator!r}; valid: {', '.join(_motes.INTEGRATORS)}"
        )
    if integrator != "rk45" and dt is None:
        raise InputError(f"the fixed-step integrator {integrator!r} needs dt (s)")
    runner = Runner(
        system,
        fps=fps,
        integrator=integrator,
        dt=dt if dt is not None else 1e-3,
        rtol=rtol if rtol is not None else system.tolerances[0],
        atol=atol if atol is not None else system.tolerances[1],
        start=system.time,
    )
    return runner, frame_count(duration, fps)


def frames(
    system: ParticleSystem | FlowSystem,
    duration: float,
    fps: float = 60.0,
    *,
    integrator: str = "rk45",
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
) -> Iterator[Frame]:
    """Advances ``system`` frame by frame and yields each :class:`Frame`,
    the system at its time: frame 0 first (as it is now), then one every
    ``1/fps`` s up to ``duration`` (s) from now. Each frame is one
    ``advance`` call (rk45 by default, within ``rtol``/``atol``; a
    fixed-step integrator takes steps of at most ``dt``), the same steps a
    bake takes. The loop may change the system between frames (steer it);
    stopping the iteration stops the run."""
    runner, count = _runner(system, duration, fps, integrator, dt, rtol, atol)
    return _frames(runner, count)


def _frames(runner: Runner, count: int) -> Iterator[Frame]:
    system = runner.system
    yield Frame(0, system.time, 0)
    for k in range(1, count):
        taken = runner.to_frame(k)
        yield Frame(k, system.time, taken)


def run(
    system: ParticleSystem | FlowSystem,
    duration: float,
    fps: float = 60.0,
    *,
    callback: Callable[[Any, Frame], Any] | None = None,
    integrator: str = "rk45",
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
) -> list[Any]:
    """Runs :func:`frames` to the end, calling ``callback(system, frame)``
    at each frame (frame 0 included); returns what the callback returned,
    one item per frame (empty without a callback)."""
    out = []
    for frame in frames(system, duration, fps, integrator=integrator, dt=dt, rtol=rtol, atol=atol):
        if callback is not None:
            out.append(callback(system, frame))
    return out
