"""What a work-precision study runs: the columns, their ladders and the checks of every input.

A column is one method: a MuJoCo integrator over a ladder of timesteps, a scipy ``solve_ivp``
method over a ladder of relative tolerances, or the STTT series over its orders. Every MuJoCo
timestep divides the output interval (``dt_out / sqrt(g/l)`` seconds) exactly, so that every
output sample falls on a step: a sample between steps would be the state of the step before,
an error of order h whatever the integrator (RK4 then shows a spurious first order).

Every check here runs before anything is integrated; each refusal is one line naming the field,
echoing the value and saying what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sloshval.core.checks import show
from sloshval.core.errors import InputError
from sloshval.core.options import MAX_RTOL, MUJOCO_INTEGRATORS

__all__ = ["MUJOCO_INTEGRATORS", "SCIPY_COLUMNS", "FORCE_CALLS", "MAX_RUNGS", "COARSEST_STEP",
           "MAX_RUN_STEPS", "DEFAULT_RTOLS", "RADAU_TIGHTEST", "DEFAULT_TOL", "REFERENCE_RTOL", "Plan",
           "check_integrators", "check_methods", "check_timesteps", "check_rtols", "check_tol", "check_repeats",
           "default_ladder"]

#: the scipy columns (``solve_ivp`` methods)
SCIPY_COLUMNS = ("RK45", "DOP853", "Radau", "LSODA")
#: passive-force evaluations per step: RK4 runs the passive stage at each of its 4 stages, the others once
FORCE_CALLS = {"RK4": 4, "Euler": 1, "implicitfast": 1, "implicit": 1}
#: at most this many rungs in one ladder (a longer one is refused: it would not finish in minutes)
MAX_RUNGS = 16
#: the coarsest default timestep [s]: about MuJoCo's 2 ms default, doubled
COARSEST_STEP = 4e-3
#: a default MuJoCo ladder stops before a run of more steps than this (Euler at 15 us over 40
#: t_bar: 0.6 M steps, about 2 s on one loaded core); a first-order integrator that has not met the
#: tolerance by then gets its step extrapolated from its fitted order, stated as such
MAX_RUN_STEPS = 700_000
#: the default rtol ladder of the scipy columns (atol = rtol: the state is of order 1 in paper coordinates)
DEFAULT_RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
#: Radau's default ladder stops here: at 1e-9 it costs 6 s over 40 t_bar of the shipped study
#: (76 000 evaluations), ten times DOP853 at the same error
RADAU_TIGHTEST = 1e-8
#: the default tolerance of ``--tol`` (max state error, paper coordinates)
DEFAULT_TOL = 1e-3
#: the reference: scipy DOP853 at this rtol (atol 1e-12) with the rig's own inertias
REFERENCE_RTOL = 1e-12


@dataclass(frozen=True)
class Plan:
    """The checked inputs of a study."""

    integrators: tuple[str, ...]
    methods: tuple[str, ...]
    timesteps: tuple[float, ...] | None  #: given MuJoCo timesteps [s] (None: the default adaptive ladder)
    rtols: tuple[float, ...] | None  #: given rtols (None: ``DEFAULT_RTOLS``)
    tol: float
    repeats: int
    rig: str


def _names(field: str, value, allowed: tuple[str, ...], what: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [v.strip() for v in value.split(",") if v.strip()]
    try:
        names = tuple(value)
    except TypeError:
        raise InputError(f"{field} must be a list of {what} ({', '.join(allowed)}), got {show(value)}",
                         field, value) from None
    if not names:
        raise InputError(f"{field} is empty: give at least one of {', '.join(allowed)}", field, value)
    for name in names:
        if name not in allowed:
            raise InputError(f"{field}: unknown {what} {show(name)} (known: {', '.join(allowed)})", field, name)
    if len(set(names)) != len(names):
        raise InputError(f"{field} names one {what} twice: {show(list(names))}", field, value)
    return names


def check_integrators(value) -> tuple[str, ...]:
    return _names("`integrators`", value, MUJOCO_INTEGRATORS, "MuJoCo integrator")


def check_methods(value) -> tuple[str, ...]:
    if isinstance(value, (list, tuple)) and not value:
        return ()
    return _names("`methods`", value, SCIPY_COLUMNS, "scipy method")


def _ladder(field: str, value, unit: str) -> tuple[float, ...]:
    if isinstance(value, str):
        try:
            value = [float(v) for v in value.split(",") if v.strip()]
        except ValueError:
            raise InputError(f"{field} must be comma-separated numbers{unit}, got {show(value)}", field,
                             value) from None
    try:
        rungs = [float(v) for v in value]
    except (TypeError, ValueError):
        raise InputError(f"{field} must be a list of numbers{unit}, got {show(value)}", field, value) from None
    if not rungs:
        raise InputError(f"{field} is empty: give 1 to {MAX_RUNGS} values{unit}", field, value)
    if len(rungs) > MAX_RUNGS:
        raise InputError(f"{field} has {len(rungs)} rungs: at most {MAX_RUNGS} (a longer ladder would not finish "
                         f"in minutes)", field, value)
    for r in rungs:
        if not (math.isfinite(r) and r > 0):
            raise InputError(f"{field} must hold finite numbers > 0{unit}, got {show(r)}", field, r)
    return tuple(sorted(set(rungs), reverse=True))


def check_timesteps(value, interval: float) -> tuple[float, ...]:
    """Timesteps [s], each an integer divisor of the output interval ``interval`` [s] (within 1e-9
    relative), coarsest first: refused otherwise, with the divisors either side."""
    steps = _ladder("`timesteps`", value, " (seconds)")
    out = []
    for h in steps:
        ratio = interval / h
        k = round(ratio)
        if k < 1 or abs(ratio - k) > 1e-9 * ratio:
            lo, hi = max(1, math.floor(ratio)), math.floor(ratio) + 1
            raise InputError(
                f"`timesteps`: {h!r} s does not divide the output interval {interval:.12g} s (dt_out / sqrt(g/l)): "
                f"samples would fall between steps; divisors either side: {interval / lo:.12g} s "
                f"({lo} steps) and {interval / hi:.12g} s ({hi} steps)", "`timesteps`", h)
        out.append(interval / k)
    return tuple(out)


def check_rtols(value) -> tuple[float, ...]:
    rtols = _ladder("`rtols`", value, "")
    for r in rtols:
        if r > MAX_RTOL:
            raise InputError(f"`rtols` must lie in (0, {MAX_RTOL:g}] (looser steps do not follow the wall), "
                             f"got {show(r)}", "`rtols`", r)
        if r < 1e-13:
            raise InputError(f"`rtols` must be >= 1e-13 (tighter than the reference's 1e-12 measures the "
                             f"reference), got {show(r)}", "`rtols`", r)
    return rtols


def check_tol(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise InputError(f"`tol` must be a finite number > 0 (the max state error allowed, paper coordinates), "
                         f"got {show(value)}", "`tol`", value)
    return float(value)


def check_repeats(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 50:
        raise InputError(f"`repeats` must be an integer in 1..50 (timed passes, interleaved), got {show(value)}",
                         "`repeats`", value)
    return value


def default_ladder(interval: float) -> tuple[int, ...]:
    """Steps per output interval of the default MuJoCo ladder: from the first divisor at most
    ``COARSEST_STEP``, doubling, ``MAX_RUNGS`` rungs at most (a run stops its ladder earlier where
    round-off shows or a run would exceed ``MAX_RUN_STEPS``)."""
    k0 = max(1, math.ceil(interval / COARSEST_STEP - 1e-9))
    return tuple(k0 * 2 ** j for j in range(MAX_RUNGS))
