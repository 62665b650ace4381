"""Exact forced periodic orbits under any periodic excitation of known period, continued over
a swept scenario value, with Floquet stability and the folds located.

The paper's forced orbits (``sloshval.theory.orbits.forced``) are tied to the saw-tooth and vertical-cosine
forcings through Omega0. Here the excitation is any periodic one (harmonic in x or y, a
saw-tooth, sums of commensurate ones: ``sloshval.inputs.excitation.analytic.excitation_period``) and the parameter is
any scenario value (the forcing frequency, its amplitude, a damping, ...). The orbit has the
forcing period T (a period-1 response):

    y(T; y0, s) = y0,   y = (x1, x2, x1', x2')         (four equations, unknowns y0 and s)

solved by Newton on the variational equations of the model's own right-hand side and
Jacobian, and continued by pseudo-arclength in (y0, s) (``sloshval.theory.orbits.continuation``), which
passes the folds where a response curve bends over. Floquet multipliers are the eigenvalues
of the monodromy over T (the system is forced: no trivial pair); an orbit is stable when
every multiplier lies inside the unit circle by more than STABILITY_MARGIN.

Models: ``eq14`` (the linearised eq. 14) or ``full`` (the geometric eqs. 8-9 in paper
coordinates, the scipy engine's form). Only the equations of motion are used; nothing here
knows MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from sloshval.core.errors import EngineError
from sloshval.model.equations import Eq14, FullModel, PaperFull
from sloshval.theory.orbits.continuation import continue_branch
from sloshval.theory.orbits.floquet import monodromy

__all__ = ["orbit_system", "PeriodicBranch",
           "periodic_orbit", "continue_periodic", "phase_grid", "STABILITY_MARGIN", "ORBIT_RTOL",
           "CONTINUATION_RTOL"]

ORBIT_RTOL = 1e-10  #: relative tolerance of the shooting integrations (DOP853)
#: relative tolerance along a continued branch: its points and folds are drawn under sweep points
#: and compared with them at the 1e-3 level; 1e-9 keeps the shooting residual and the parameter
#: column of the Jacobian (central differences, h = 1e-6) good to ~1e-7
CONTINUATION_RTOL = 1e-9
#: |m| <= 1 - margin: stable; the monodromy at rtol 1e-9 over one period is good to ~1e-7,
#: so a verdict within 1e-6 of the unit circle is a fold or a flip, not a decided stability
STABILITY_MARGIN = 1e-6


def phase_grid(period: float, samples: int) -> np.ndarray:
    """``samples`` + 1 times k T/samples over one period, the last exactly T (as t_eval for solve_ivp: the
    product k * (T/samples) can overshoot T by one rounding, which solve_ivp refuses)."""
    t = np.linspace(0.0, float(period), int(samples) + 1)
    t[-1] = float(period)
    return t


def orbit_system(model: str, params, excitation, scale=None):
    """(rhs, jac) in paper coordinates of the model the orbits solve: ``"eq14"`` (eq. 14) or ``"full"``
    (eqs. 8-9 at ``scale``), under ``excitation``."""
    if model == "eq14":
        eq = Eq14(params, excitation)
        return eq.rhs, eq.jac
    if model == "full":
        physical = params.to_physical(scale) if scale is not None else params.to_physical()
        sys_ = PaperFull(FullModel(physical, excitation))
        return sys_.rhs, sys_.jac
    raise ValueError(f"`model` must be 'eq14' or 'full', got {model!r}")


def _newton(rhs, jac, y0, T, rtol, tol=1e-10, max_iter=30):
    y = np.asarray(y0, dtype=float).copy()
    res = math.inf
    for it in range(1, max_iter + 1):
        yT, Phi = monodromy(rhs, jac, y, T, rtol=rtol, atol=rtol * 0.1)
        F = yT - y
        res = float(np.max(np.abs(F)))
        try:
            dy = np.linalg.solve(Phi - np.eye(4), -F)
        except np.linalg.LinAlgError:
            raise EngineError(f"periodic orbit: singular shooting Jacobian at y0={y!r}") from None
        # damp long steps: the wall law makes the shooting map steep at large amplitude
        scale = max(1.0, float(np.max(np.abs(dy))) / (0.5 * max(1.0, float(np.max(np.abs(y))))))
        y = y + dy / scale
        if scale == 1.0 and float(np.max(np.abs(dy))) <= tol * max(1.0, float(np.max(np.abs(y)))):
            return y, res, it
    raise EngineError(f"periodic orbit: Newton did not converge in {max_iter} iterations (residual {res:.3g})")


def periodic_orbit(params, excitation, period: float, guess=None, *, model: str = "eq14", scale=None,
                   rtol: float = ORBIT_RTOL, settle_periods: int = 200, tol: float = 1e-10):
    """(y0, residual): the period-T orbit near ``guess`` (a state), or, without one, the orbit the
    motion from rest settles on after ``settle_periods`` periods. Newton stops when its step is
    below ``tol`` (relative to max(1, |y|)). Raises EngineError."""
    rhs, jac = orbit_system(model, params, excitation, scale)
    T = float(period)
    if guess is None:
        sol = solve_ivp(rhs, (0.0, settle_periods * T), np.zeros(4), method="DOP853", rtol=1e-8, atol=1e-9)
        if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
            raise EngineError(f"periodic orbit: settling from rest failed: {sol.message}")
        guess = sol.y[:, -1]
    y0, res, _ = _newton(rhs, jac, guess, T, rtol, tol=tol)
    return y0, res


@dataclass(frozen=True)
class PeriodicBranch:
    """A continued branch of period-T forced orbits.

    values: (N,) the swept value; state0: (N, 4) the orbit's state at t_bar = 0 (forcing
    phase 0); x1_max, x2_max: (N,) max |x| over the orbit sampled at ``samples`` points per
    period (the sweep's own sampling, so that both are compared alike); max_modulus: (N,)
    largest Floquet multiplier modulus; stable: (N,) bool; folds: [{value, x1_max, state0}]
    where the value turns back; message: how the branch ended.
    """

    values: np.ndarray
    state0: np.ndarray
    x1_max: np.ndarray
    x2_max: np.ndarray
    max_modulus: np.ndarray
    stable: np.ndarray
    folds: list
    message: str
    converged: bool
    model: str

    def as_dict(self) -> dict:
        return {"values": self.values.tolist(), "x1_max": self.x1_max.tolist(), "x2_max": self.x2_max.tolist(),
                "max_modulus": self.max_modulus.tolist(), "stable": [bool(s) for s in self.stable],
                "folds": [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.items()}
                          for f in self.folds],
                "message": self.message, "converged": self.converged, "model": self.model}


def continue_periodic(system_at: Callable[[float], tuple], value_range, start_value: float, *,
                      samples_at: Callable[[float], int], model: str = "eq14", guess=None, ds: float = 0.02,
                      ds_max: float = 0.05, max_steps: int = 600, rtol: float = CONTINUATION_RTOL,
                      direction: float = 1.0, progress: Callable[[np.ndarray], None] | None = None) -> PeriodicBranch:
    """Continue the period-T orbit over the swept value s in ``value_range``.

    ``system_at(s) -> (params, excitation, period, scale)``: the model at value s;
    ``samples_at(s)``: samples per period at which x_max is measured. The branch starts at
    ``start_value`` from ``guess`` (a state) or from the orbit the motion from rest settles on.
    """
    lo, hi = (float(v) for v in value_range)
    if not lo < hi:
        raise ValueError(f"`value_range` must be (lo, hi) with lo < hi, got {value_range!r}")

    def shoot(u):
        params, exc, T, scale = system_at(float(u[-1]))
        rhs, jac = orbit_system(model, params, exc, scale)
        return monodromy(rhs, jac, u[:4], T, rtol=rtol, atol=rtol * 0.1)

    cache: dict = {}

    def evaluate(u):
        key = u.tobytes()
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            try:
                yT, Phi = shoot(u)
                cache[key] = (yT - u[:4], Phi - np.eye(4), Phi)
            except (RuntimeError, ValueError):
                cache[key] = (np.full(4, np.nan), np.full((4, 4), np.nan), None)
        return cache[key]

    def F(u):
        return evaluate(np.asarray(u, dtype=float))[0]

    def end_state(u):
        params, exc, T, scale = system_at(float(u[-1]))
        rhs, _ = orbit_system(model, params, exc, scale)
        sol = solve_ivp(rhs, (0.0, T), u[:4], method="DOP853", rtol=rtol, atol=rtol * 0.1)
        return sol.y[:, -1] - u[:4]

    def jac(u):
        u = np.asarray(u, dtype=float)
        _, Ju, _ = evaluate(u)
        # the parameter column by central differences of the plain orbit (no variational equations needed)
        h = 1e-6 * max(1.0, abs(u[-1]))
        up, um = u.copy(), u.copy()
        up[-1] += h
        um[-1] -= h
        return np.column_stack([Ju, (end_state(up) - end_state(um)) / (2.0 * h)])

    params, exc, T, scale = system_at(start_value)
    y0, _ = periodic_orbit(params, exc, T, guess, model=model, scale=scale, rtol=rtol)
    branch = continue_branch(F, np.concatenate([y0, [start_value]]), jac=jac, ds=ds, ds_max=ds_max,
                             max_steps=max_steps, param_index=-1, bounds={-1: (lo, hi)}, direction=direction,
                             tol=1e-9, max_newton=8,
                             stop=None if progress is None else (lambda u: progress(u) and False))

    def measure(u):
        s = float(u[-1])
        params, exc, T, scale = system_at(s)
        rhs, jac_ = orbit_system(model, params, exc, scale)
        K = samples_at(s)
        sol = solve_ivp(rhs, (0.0, T), u[:4], method="DOP853", t_eval=phase_grid(T, K), rtol=rtol, atol=rtol * 0.1)
        peak = np.max(np.abs(sol.y[:2]), axis=1)
        Phi = evaluate(np.asarray(u, dtype=float))[2]
        if Phi is None:
            Phi = shoot(u)[1]
        mod = float(np.max(np.abs(np.linalg.eigvals(Phi))))
        return peak, mod

    x1, x2, mods = [], [], []
    for u in branch.u:
        peak, mod = measure(u)
        x1.append(peak[0])
        x2.append(peak[1])
        mods.append(mod)
    folds = []
    for u in branch.turning_points:
        peak, mod = measure(u)
        folds.append({"value": float(u[-1]), "x1_max": float(peak[0]), "state0": np.array(u[:4]),
                      "max_modulus": mod})
    mods = np.array(mods)
    return PeriodicBranch(values=branch.u[:, -1].copy(), state0=branch.u[:, :4].copy(), x1_max=np.array(x1),
                          x2_max=np.array(x2), max_modulus=mods, stable=mods <= 1.0 - STABILITY_MARGIN,
                          folds=folds, message=branch.message, converged=branch.converged, model=model)
