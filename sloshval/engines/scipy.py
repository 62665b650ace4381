"""The scipy reference engine: ``solve_ivp`` of the paper's equations of motion.

Engine names: ``scipy`` (full geometric eqs. 8-9) and ``scipy-eq14`` (linearised eq. 14).
DOP853 at rtol 1e-11 by default; Radau (with the analytic Jacobian) for steep walls.
Both integrate in the paper's coordinates (t_bar, x, x') so that one absolute tolerance
means the same thing for both models. On a shake table (``simulate_scipy_table``) the tank's motion is
prescribed and the pendulum alone is integrated: eq. (8t) or eq. (14t) (``sloshval.model.equations``).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from sloshval.core.checks import choice, pair, positive
from sloshval.core.errors import EngineError, InputError
from sloshval.core.options import SCIPY_METHODS, check_rtol
from sloshval.inputs.limits import check_pace
from sloshval.model.equations import Eq14, FullModel, PaperFull, ShakeTableEq14, ShakeTableFull
from sloshval.model.params import (
    DEFAULT_SCALE,
    DimensionlessParams,
    PhysicalParams,
    Scale,
    resolve_params,
)
from sloshval.model.shake_record import table_record, table_trajectory
from sloshval.model.trajectory import Trajectory, output_grid

__all__ = ["simulate_scipy", "simulate_scipy_table", "MODELS"]

#: model -> engine name
MODELS = {"full": "scipy", "eq14": "scipy-eq14"}
#: the implicit methods, which take the analytic Jacobian
_JAC_METHODS = ("Radau", "BDF", "LSODA")
assert set(_JAC_METHODS) <= set(SCIPY_METHODS)


#: the right-hand-side evaluations one scipy run may spend. A run that would need more, projected from the
#: evaluations it spent on the t_bar it has covered (checked every 4096 evaluations once it has spent
#: _PACE_AFTER), is stopped with an error instead of running for hours; so is a run that spends them all.
#: 1.5e8 evaluations are about an hour (measured 18 us an evaluation of eq. 14, 26 us of the full model);
#: the budget counts work, not seconds, so that where it stops a run does not depend on the machine or its
#: load. The cost estimate before the run (``sloshval.inputs.limits.MAX_PYTHON_STEPS``) refuses most such
#: runs before they start: this catches the motions that grow beyond what that estimate foresees.
MAX_SCIPY_EVALUATIONS = 150_000_000
_PACE_AFTER = 1 << 18


class _FiniteRhs:
    """``rhs`` that answers NaN for a state that is no longer finite, instead of handing an inf to a math
    function that would answer only 'math domain error': the solver then rejects the step and retries
    a shorter one, and a run that truly diverges ends with scipy's own failure, which ``simulate_scipy``
    reports with the last state the equations saw."""

    def __init__(self, rhs, size: int, source: str, t_end: float):
        self.rhs = rhs
        self.nan = np.full(size, np.nan)
        self.last = None
        self.source, self.t_end = source, t_end
        self.calls = 0
        self.start = time.perf_counter()

    def __call__(self, t, y):
        s = y.sum()
        if s - s != 0.0:  # inf or nan somewhere in y
            return self.nan
        self.last = (t, y)
        self.calls += 1
        if not self.calls & 4095:
            self._pace(t)
        return self.rhs(t, y)

    def _pace(self, t) -> None:
        """Stop a run that, at its pace so far, would spend more than MAX_SCIPY_EVALUATIONS."""
        if self.calls < _PACE_AFTER:
            return
        check_pace(self.calls, t, self.t_end, MAX_SCIPY_EVALUATIONS, self.start, self.source, "the equations",
                   "the wall is too steep for this amplitude (lower n or the initial state, or shorten t_end)")

    def describe(self) -> str:
        if self.last is None:
            return ""
        t, y = self.last
        big = float(np.max(np.abs(y)))
        hint = " (the run diverges: a wall force or an excitation too large for the equations)" if big > 1e6 else ""
        if y.size == 2:  # the pendulum alone (a shake table): y = (x1, x1')
            return f"; last state reached at t_bar={float(t)!r}: x1 = {float(y[0])!r}, x1' = {float(y[1])!r}{hint}"
        return f"; last state reached at t_bar={float(t)!r}: x = {y[:2].tolist()}, x' = {y[2:].tolist()}{hint}"


def simulate_scipy(
    params: DimensionlessParams | PhysicalParams,
    x0,
    v0,
    t_end: float,
    dt_out: float = 0.05,
    excitation=None,
    model: str = "full",
    scale: Scale = DEFAULT_SCALE,
    method: str = "DOP853",
    rtol: float = 1e-11,
    atol: float = 1e-12,
    t_eval=None,
) -> Trajectory:
    """Integrate eqs. (8)-(9) (``model="full"``) or eq. (14) (``model="eq14"``).

    ``params`` is dimensionless (with ``scale`` giving the physical rig for the full model)
    or physical (its small inertias J_rod, J_bob then enter the full model). Initial state
    x0 = (x1, x2), v0 = (x1', x2') and outputs are in paper coordinates. Raises
    ``EngineError`` when the solver fails: no partial or NaN trajectory is returned.
    """
    if model not in MODELS:
        raise InputError(f"`model` must be 'full' or 'eq14', got {model!r}")
    choice("`method`", method, SCIPY_METHODS)
    rtol, atol = check_rtol("`rtol`", rtol), positive("`atol`", atol)
    dim, physical = resolve_params(params, scale)
    y0 = np.array([*pair("`x0`", x0), *pair("`v0`", v0)])
    if t_eval is None:
        grid = output_grid(t_end, dt_out)
    else:
        grid = np.asarray(t_eval, dtype=float).reshape(-1)
        if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(np.diff(grid) <= 0) or grid[0] < 0:
            raise InputError(f"`t_eval` must be a non-empty, strictly increasing array of finite times >= 0, "
                             f"got {t_eval!r}")
    t_span = (0.0, float(max(grid[-1], t_end)))

    if model == "full":
        system = PaperFull(FullModel(physical, excitation))
        source = "scipy"
    else:
        system = Eq14(dim, excitation)
        source = "scipy-eq14"
    kwargs = {"jac": system.jac} if method in _JAC_METHODS else {}
    rhs = _FiniteRhs(system.rhs, y0.size, source, t_span[1])
    start = time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below, as one error
        sol = solve_ivp(rhs, t_span, y0, method=method, t_eval=grid, rtol=rtol, atol=atol, **kwargs)
    wall = time.perf_counter() - start
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        reached = float(sol.t[-1]) if len(sol.t) else 0.0
        raise EngineError(f"{source} ({method}, rtol={rtol:g}) failed at t_bar={reached!r}: {sol.message}"
                          f"{rhs.describe()}")
    return Trajectory(
        t=sol.t, x=sol.y[:2].T, v=sol.y[2:].T, source=source, params=dim,
        physical=physical if model == "full" else None, excitation=excitation,
        message=sol.message,
        meta={"method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev), "wall_s": wall},
    )


def simulate_scipy_table(
    params: DimensionlessParams | PhysicalParams,
    motion,
    m_liquid: float,
    x0,
    v0,
    t_end: float,
    dt_out: float = 0.05,
    model: str = "full",
    scale: Scale = DEFAULT_SCALE,
    method: str = "DOP853",
    rtol: float = 1e-11,
    atol: float = 1e-12,
) -> Trajectory:
    """The pendulum in a tank on a shake table: eq. (8t) (``model="full"``) or eq. (14t) (``"eq14"``).

    ``motion``: the table's ``sloshval.inputs.shake_table.TableMotion`` (X, X', X'' of t [s]); ``m_liquid``
    [kg]: the tank's liquid (its rigid part m_liquid - m rides with the tank; only the force of the record
    needs it). x0 = (x1, x2), v0 = (x1', x2') in paper coordinates, x2 = v2 = 0 (the table prescribes the
    tank). Returns a `Trajectory` (``table_trajectory``) with ``meta["shake_table"]``, the `TableRecord`
    in SI (theta'' from the equation at each sample). Raises ``EngineError`` when the solver fails."""
    if model not in MODELS:
        raise InputError(f"`model` must be 'full' or 'eq14', got {model!r}")
    choice("`method`", method, SCIPY_METHODS)
    rtol, atol = check_rtol("`rtol`", rtol), positive("`atol`", atol)
    dim, physical = resolve_params(params, scale)
    x0, v0 = pair("`x0`", x0), pair("`v0`", v0)
    if x0[1] != 0.0 or v0[1] != 0.0:
        raise InputError(f"the shake table prescribes the tank's motion: [initial] x2 and v2 (the rods) must be 0, "
                         f"got x2 = {x0[1]!r}, v2 = {v0[1]!r}")
    grid = output_grid(t_end, dt_out)
    source = MODELS[model]
    if model == "full":
        system = ShakeTableFull(physical, motion.acceleration)
    else:
        system = ShakeTableEq14(dim, physical, motion.acceleration)
    kwargs = {"jac": system.jac} if method in _JAC_METHODS else {}
    y0 = np.array([x0[0], v0[0]])
    rhs = _FiniteRhs(system.rhs, 2, source, float(grid[-1]))
    start = time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore"):
        sol = solve_ivp(rhs, (0.0, float(grid[-1])), y0, method=method, t_eval=grid, rtol=rtol, atol=atol, **kwargs)
    wall = time.perf_counter() - start
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        reached = float(sol.t[-1]) if len(sol.t) else 0.0
        raise EngineError(f"{source} on a shake table ({method}, rtol={rtol:g}) failed at t_bar={reached!r}: "
                          f"{sol.message}{rhs.describe()}")
    P = physical
    w, th0 = P.time_scale, P.theta0
    x1, v1 = sol.y[0], sol.y[1]
    acc = np.array([system.rhs(tb, (a, b))[1] for tb, a, b in zip(sol.t, x1, v1)])
    record = table_record(sol.t / w, motion, x1 * th0, v1 * th0 * w, acc * th0 * w * w, m_liquid, P.m, P.l,
                          info={"engine": source})
    return table_trajectory(sol.t, x1, v1, physical, dim, source, motion.excitation, record, sol.message,
                            {"method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev), "wall_s": wall})
