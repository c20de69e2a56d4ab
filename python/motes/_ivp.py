"""``motes.solve_ivp``: motes' integrators with scipy's calling convention.

``scipy.integrate.solve_ivp(fun, t_span, y0, ...)`` users switch with one
line: the same arguments (``fun(t, y, *args)`` returning dy/dt, ``t_span``,
``y0``, ``method``, ``t_eval``, ``rtol``, ``atol``, ``max_step``, ``args``)
and a result with scipy's fields (``t``, ``y``, ``sol``, ``t_events``,
``y_events``, ``nfev``, ``njev``, ``nlu``, ``status``, ``message``,
``success``), read as attributes or keys. The integration itself is
:func:`motes.integrate` on an object that speaks Witkin's solver interface.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from motes import _motes
from motes._errors import InputError, SolverError

__all__ = ["OdeResult", "solve_ivp"]

# scipy's names of the methods motes has (its others have no counterpart here)
_SCIPY_NAMES = {"RK45": "rk45"}


class OdeResult(dict[str, Any]):
    """The result of :func:`solve_ivp`: a dict whose keys read as attributes
    too, as scipy's ``OdeResult``."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def __repr__(self) -> str:
        return "\n".join(f"{k:>9}: {v!r}" for k, v in self.items())


class _Problem:
    """``fun(t, y, *args)`` seen through the solver interface (``dim``,
    ``get_state``, ``set_state``, ``derivative``, ``time``), in the time
    ``s = sign · t`` so that a backward span runs forward."""

    def __init__(
        self, fun: Callable[..., Any], y0: np.ndarray, t0: float, sign: float, args: tuple[Any, ...]
    ) -> None:
        self.fun, self.y, self.sign, self.args = fun, y0.copy(), sign, args
        self.time = sign * t0
        self.nfev = 0

    def dim(self) -> int:
        return len(self.y)

    def get_state(self) -> np.ndarray:
        return self.y

    def set_state(self, y: np.ndarray) -> None:
        self.y = np.array(y, dtype=np.float64)

    def derivative(self) -> np.ndarray:
        self.nfev += 1
        dy = np.asarray(self.fun(self.sign * self.time, self.y.copy(), *self.args), dtype=float)
        if dy.shape != self.y.shape:
            raise InputError(
                f"fun(t, y) returned shape {dy.shape}, expected {self.y.shape} (one derivative "
                "per component of y)"
            )
        return self.sign * dy


def solve_ivp(
    fun: Callable[..., Any],
    t_span: Sequence[float],
    y0: npt.ArrayLike,
    method: str = "rk45",
    t_eval: npt.ArrayLike | None = None,
    dense_output: bool = False,
    events: Any = None,
    vectorized: bool = False,
    args: tuple[Any, ...] | None = None,
    *,
    rtol: float = 1e-3,
    atol: float = 1e-6,
    max_step: float = math.inf,
    first_step: float | None = None,
) -> OdeResult:
    """Solves ``dy/dt = fun(t, y, *args)`` from ``y(t_span[0]) = y0`` to
    ``t_span[1]``, with scipy's calling convention and result.

    ``method``: ``"rk45"`` (adaptive Dormand–Prince 5(4), scipy's
    ``"RK45"``; the default, as scipy's) within ``rtol`` and ``atol``
    (scipy's defaults, 1e-3 and 1e-6), or a fixed-step integrator of motes
    (``"rk4"``, ``"midpoint"``, ``"euler"``) with steps of ``max_step`` (s;
    needed then). ``t_eval``: the times to store the solution at (sorted,
    within ``t_span``); without it, the solution is stored at the ends of
    ``t_span`` only (motes' rk45 does not report its inner steps). A
    ``t_span`` that runs backward works as in scipy. ``dense_output`` and
    ``events`` are not offered (``InputError``). ``status`` is 0 on success
    and -1 when the integration failed (``message`` says why, ``t`` and
    ``y`` hold what was reached); ``njev`` and ``nlu`` are 0 (explicit
    methods).
    """
    if dense_output:
        raise InputError("solve_ivp: dense_output is not offered; pass t_eval instead")
    if events is not None:
        raise InputError("solve_ivp: events are not offered")
    del vectorized  # fun is called with one state at a time either way
    name = _SCIPY_NAMES.get(method, method)
    if name not in _motes.FIRST_ORDER_INTEGRATORS:
        raise InputError(
            f"solve_ivp: unknown method {method!r}; valid: "
            f"{', '.join(_motes.FIRST_ORDER_INTEGRATORS)} (or scipy's 'RK45')"
        )
    try:
        t0, tf = (float(t) for t in t_span)
    except (TypeError, ValueError):
        raise InputError(
            f"solve_ivp: t_span must be two numbers (t0, tf), got {t_span!r}"
        ) from None
    if not (math.isfinite(t0) and math.isfinite(tf)):
        raise InputError(f"solve_ivp: t_span must be finite, got {(t0, tf)}")
    y = np.asarray(y0)
    if y.dtype.kind not in "fiu":
        raise _motes.InputTypeError(f"solve_ivp: y0 must be real numbers, got {y.dtype}")
    if y.ndim != 1:
        raise InputError(f"solve_ivp: y0 must be 1-dimensional, got shape {y.shape}")
    y = y.astype(np.float64)
    if not (max_step > 0):
        raise InputError(f"solve_ivp: max_step must be > 0, got {max_step}")
    if name != "rk45" and not math.isfinite(max_step):
        raise InputError(f"solve_ivp: the fixed-step method {method!r} needs max_step (its step)")
    del first_step  # rk45 picks its first step itself
    sign = 1.0 if tf >= t0 else -1.0
    if t_eval is None:
        times = np.array([t0, tf] if tf != t0 else [t0])
    else:
        times = np.asarray(t_eval, dtype=np.float64).reshape(-1)
        lo, hi = min(t0, tf), max(t0, tf)
        if times.size and (times.min() < lo or times.max() > hi):
            raise InputError("solve_ivp: values in t_eval are not within t_span")
        if np.any(sign * np.diff(times) <= 0):
            raise InputError(
                "solve_ivp: values in t_eval must be sorted in the direction of t_span"
            )
    problem = _Problem(fun, y, t0, sign, tuple(args or ()))
    ts: list[float] = []
    ys: list[np.ndarray] = []
    status, message = 0, "The solver successfully reached the end of the integration interval."

    def advance_to(t: float) -> None:
        interval = sign * t - problem.time
        if interval > 0:
            if name == "rk45":
                _motes.integrate(problem, interval, 1, "rk45", rtol=rtol, atol=atol)
            else:
                steps = max(1, math.ceil(interval / max_step * (1 - 1e-12)))
                _motes.integrate(problem, interval / steps, steps, name)
            problem.time = sign * t  # the end, not the sum of the steps' rounding

    try:
        for t in times:
            advance_to(float(t))
            ts.append(float(t))
            ys.append(problem.y.copy())
        advance_to(tf)  # as scipy, to the end of t_span whatever t_eval holds
    except SolverError as e:
        status, message = -1, f"Required step size is less than spacing between numbers. ({e})"
    return OdeResult(
        t=np.array(ts, dtype=np.float64),
        y=np.array(ys, dtype=np.float64).T.reshape(len(y), len(ts)),
        sol=None,
        t_events=None,
        y_events=None,
        nfev=problem.nfev,
        njev=0,
        nlu=0,
        status=status,
        message=message,
        success=status >= 0,
    )
