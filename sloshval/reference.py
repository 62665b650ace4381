"""The scipy reference engine: ``solve_ivp`` of the paper's equations of motion.

Engine names: ``scipy`` (full geometric eqs. 8-9) and ``scipy-eq14`` (linearised eq. 14).
DOP853 at rtol 1e-11 by default; Radau (with the analytic Jacobian) for steep walls.
Both integrate in the paper's coordinates (t_bar, x, x') so that one absolute tolerance
means the same thing for both models.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from .equations import Eq14, FullModel
from .params import DEFAULT_SCALE, DimensionlessParams, PhysicalParams, Scale
from .trajectory import EngineError, Trajectory, output_grid

__all__ = ["simulate", "output_grid", "ENGINES", "METHODS"]

ENGINES = {"scipy": "full", "scipy-eq14": "eq14"}
METHODS = ("DOP853", "Radau", "RK45", "LSODA", "BDF")


def _check_state(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be two finite numbers (x1, x2), got {value!r}")
    return arr


class _PaperFull:
    """The full model (8)-(9) rewritten in t_bar and paper coordinates."""

    def __init__(self, model: FullModel):
        P = model.params
        self.model = model
        self.w = model.w
        self.s = np.array([P.theta0, P.theta0, P.theta0 * self.w, P.theta0 * self.w])

    def rhs(self, tb, yp):
        return self.model.rhs(tb / self.w, yp * self.s) / (self.s * self.w)

    def jac(self, tb, yp):
        J = self.model.jac(tb / self.w, yp * self.s)
        return J * self.s[None, :] / (self.s[:, None] * self.w)


def simulate(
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
    if model not in ("full", "eq14"):
        raise ValueError(f"`model` must be 'full' or 'eq14', got {model!r}")
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not (math.isfinite(tol) and tol > 0):
            raise ValueError(f"`{name}` must be a finite number > 0, got {tol!r}")
    if isinstance(params, PhysicalParams):
        physical = params
        dim = params.to_dimensionless()
    elif isinstance(params, DimensionlessParams):
        dim = params
        physical = params.to_physical(scale)
    else:
        raise TypeError(f"`params` must be DimensionlessParams or PhysicalParams, got {type(params).__name__}")
    y0 = np.concatenate([_check_state("x0", x0), _check_state("v0", v0)])
    grid = output_grid(t_end, dt_out) if t_eval is None else np.asarray(t_eval, dtype=float)
    t_span = (0.0, float(max(grid[-1], t_end)))

    if model == "full":
        system = _PaperFull(FullModel(physical, excitation))
        source = "scipy"
    else:
        system = Eq14(dim, excitation)
        source = "scipy-eq14"
    kwargs = {"jac": system.jac} if method in ("Radau", "BDF", "LSODA") else {}
    start = time.perf_counter()
    sol = solve_ivp(system.rhs, t_span, y0, method=method, t_eval=grid, rtol=rtol, atol=atol,
                    dense_output=True, **kwargs)
    wall = time.perf_counter() - start
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        raise EngineError(f"{source} ({method}, rtol={rtol:g}) failed at t_bar={float(sol.t[-1]) if sol.t.size else 0.0!r}: "
                          f"{sol.message}")
    return Trajectory(
        t=sol.t, x=sol.y[:2].T, v=sol.y[2:].T, source=source, params=dim,
        physical=physical if model == "full" else None, excitation=excitation,
        success=True, message=sol.message,
        meta={"method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev), "wall_s": wall,
              "dense": sol.sol},
    )
