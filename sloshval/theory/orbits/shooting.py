"""The damped Newton step of the shooting methods, shared by the paper's forced orbits
(``sloshval.theory.orbits.forced``) and the general forced periodic orbits
(``sloshval.theory.orbits.forced_periodic``).

Each iteration solves J du = -F for the shooting residual F and its Jacobian J at u, and takes
du shortened to at most half of max(1, |u|) (in the max norm): the wall law makes the shooting
map steep at large amplitude, and a full step there can throw Newton onto another orbit. It stops
when an undamped step is below ``tol`` relative to max(1, |u|).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from sloshval.core.errors import EngineError

__all__ = ["damped_newton"]


def damped_newton(residual: Callable[[np.ndarray], tuple], u0, *, tol: float, max_iter: int, what: str,
                  name: str = "u"):
    """Newton from ``u0`` on ``residual(u) -> (F, J)``. Returns (u, max|F| at the last iterate, iterations).

    Raises EngineError, its message led by ``what``, on a singular J (naming the iterate ``name``) or after
    ``max_iter`` iterations."""
    u = np.asarray(u0, dtype=float).copy()
    res = math.inf
    for it in range(1, max_iter + 1):
        F, J = residual(u)
        res = float(np.max(np.abs(F)))
        try:
            du = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            raise EngineError(f"{what}: singular shooting Jacobian at {name}={u!r}") from None
        scale = max(1.0, float(np.max(np.abs(du))) / (0.5 * max(1.0, float(np.max(np.abs(u))))))
        u = u + du / scale
        if scale == 1.0 and float(np.max(np.abs(du))) <= tol * max(1.0, float(np.max(np.abs(u)))):
            return u, res, it
    raise EngineError(f"{what}: Newton did not converge in {max_iter} iterations (residual {res:.3g})")
