"""Exact forced periodic orbits under any periodic excitation of known period, continued over
a swept scenario value, with Floquet stability and the folds located.

The paper's forced orbits (``sloshval.theory.orbits.forced``) are tied to the saw-tooth and vertical-cosine
forcings through Omega0. Here the excitation is any periodic one (harmonic in x or y, a
saw-tooth, sums of commensurate ones: ``sloshval.inputs.excitation.analytic.excitation_period``) and the parameter is
any scenario value (the forcing frequency, its amplitude, a damping, ...). The orbit has the
forcing period T (a period-1 response):

    y(T; y0, s) = y0,   y = (x1, x2, x1', x2')         (four equations, unknowns y0 and s)

solved by Newton on the variational equations of the model's own right-hand side and
Jacobian (in plain floats, on the models' scalar forms: ``sloshval.theory.orbits.variational``), and
continued by pseudo-arclength in (y0, s) (``sloshval.theory.orbits.continuation``), which passes the
folds where a response curve bends over. The Jacobian's column in s is one more variational column,
integrated with the monodromy; each shooting evaluation is kept, so that a branch point's monodromy
is measured where it was corrected. Floquet multipliers are the eigenvalues
of the monodromy over T (the system is forced: no trivial pair); an orbit is stable when
every multiplier lies inside the unit circle by more than STABILITY_MARGIN.

Models: ``eq14`` (the linearised eq. 14) or ``full`` (the geometric eqs. 8-9 in paper
coordinates, the scipy engine's form). Only the equations of motion are used; nothing here
knows MuJoCo.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from sloshval.core.errors import EngineError, InputError
from sloshval.model.equations import Eq14, FullModel, PaperFull
from sloshval.theory.orbits.continuation import continue_branch
from sloshval.theory.orbits.shooting import damped_newton
from sloshval.theory.orbits.variational import PARAM_STEP, plain_rhs, variational_period

__all__ = ["orbit_system", "orbit_equations", "SETTLE_CHUNK", "PeriodicBranch",
           "periodic_orbit", "continue_periodic", "phase_grid", "STABILITY_MARGIN", "ORBIT_RTOL",
           "CONTINUATION_RTOL"]

ORBIT_RTOL = 1e-10  #: relative tolerance of the shooting integrations (DOP853)
#: relative tolerance along a continued branch: its points and folds are drawn under sweep points
#: and compared with them at the 1e-3 level; 1e-9 keeps the shooting residual and the Jacobian (the
#: variational equations, with the swept value's column) good to ~1e-7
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


def orbit_equations(model: str, params, excitation, scale=None):
    """The model the orbits solve, in paper coordinates: ``"eq14"`` (an ``Eq14``) or ``"full"`` (a
    ``PaperFull`` of eqs. 8-9 at ``scale``), under ``excitation``; each has rhs/jac and the scalar forms."""
    if model == "eq14":
        return Eq14(params, excitation)
    if model == "full":
        physical = params.to_physical(scale) if scale is not None else params.to_physical()
        return PaperFull(FullModel(physical, excitation))
    raise InputError(f"`model` must be 'eq14' or 'full', got {model!r}")


def orbit_system(model: str, params, excitation, scale=None):
    """(rhs, jac) in paper coordinates of the model the orbits solve: ``"eq14"`` (eq. 14) or ``"full"``
    (eqs. 8-9 at ``scale``), under ``excitation``."""
    eq = orbit_equations(model, params, excitation, scale)
    return eq.rhs, eq.jac


def _newton(eq, y0, T, rtol, tol=1e-10, max_iter=30):
    """(y0, residual, monodromy at the last iterate) of the period-T orbit by damped Newton from y0."""
    last = []

    def residual(y):
        yT, Phi, _ = variational_period(eq, y, T, rtol, rtol * 0.1)
        last[:] = [Phi]
        return yT - y, Phi - np.eye(4)

    y, res, _ = damped_newton(residual, y0, tol=tol, max_iter=max_iter, what="periodic orbit", name="y0")
    return y, res, last[0]


#: settling from rest goes by chunks, the first of this many periods, each next one as long as all before
#: it (10, 10, 20, 40, ...); after each, from the second on, Newton is tried from the state reached (at
#: most SETTLE_NEWTON iterations: near the orbit it converges in ~4), and its orbit is taken once it is
#: stable and the motion has come nearer to it over the last chunk: the orbit the motion from rest settles on
SETTLE_CHUNK = 10
SETTLE_NEWTON = 8


def _settled_orbit(eq, T: float, max_periods: int, rtol: float, tol: float):
    """(y0, residual) of the orbit the motion from rest settles on, settled only until Newton finds it
    (see SETTLE_CHUNK); after ``max_periods`` periods, Newton from the state reached."""
    fun = plain_rhs(eq)
    y, previous, periods = np.zeros(4), None, 0
    while periods < max_periods:
        n = min(max(SETTLE_CHUNK, periods), int(max_periods) - periods)
        sol = solve_ivp(fun, (0.0, n * T), y, method="DOP853", rtol=1e-8, atol=1e-9)
        if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
            raise EngineError(f"periodic orbit: settling from rest failed: {sol.message}")
        y, periods = sol.y[:, -1], periods + n
        if previous is not None and periods < max_periods:
            try:
                y0, res, Phi = _newton(eq, y, T, rtol, tol=tol, max_iter=SETTLE_NEWTON)
            except (EngineError, RuntimeError, ValueError):
                y0 = None
            if (y0 is not None and float(np.max(np.abs(np.linalg.eigvals(Phi)))) < 1.0
                    and np.linalg.norm(y - y0) < np.linalg.norm(previous - y0)):
                return y0, res
        previous = y
    y0, res, _ = _newton(eq, y, T, rtol, tol=tol)
    return y0, res


def periodic_orbit(params, excitation, period: float, guess=None, *, model: str = "eq14", scale=None,
                   rtol: float = ORBIT_RTOL, settle_periods: int = 200, tol: float = 1e-10):
    """(y0, residual): the period-T orbit near ``guess`` (a state), or, without one, the orbit the
    motion from rest settles on (settled by chunks until Newton finds it, SETTLE_CHUNK; at most
    ``settle_periods`` periods). Newton stops when its step is below ``tol`` (relative to max(1, |y|)).
    Raises EngineError."""
    eq = orbit_equations(model, params, excitation, scale)
    T = float(period)
    if guess is None:
        return _settled_orbit(eq, T, settle_periods, rtol, tol)
    y0, res, _ = _newton(eq, guess, T, rtol, tol=tol)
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
        raise InputError(f"`value_range` must be (lo, hi) with lo < hi, got {value_range!r}")

    def models_at(value):
        params, exc, T, scale = system_at(value)
        return orbit_equations(model, params, exc, scale), float(T), (params, scale), exc

    # every shooting evaluation, kept: a branch point's monodromy is measured where it was corrected
    cache: dict = {}

    def evaluate(u):
        key = u.tobytes()
        if key not in cache:
            s = float(u[-1])
            h = PARAM_STEP * max(1.0, abs(s))
            try:
                eq, T, rest, _ = models_at(s)
                eq_m, T_m, rest_m, exc_m = models_at(s - h)
                eq_p, T_p, rest_p, exc_p = models_at(s + h)
                if rest_m == rest == rest_p:  # s moves only the excitation
                    sides = {"exc_minus": exc_m, "exc_plus": exc_p}
                else:
                    sides = {"eq_minus": eq_m, "eq_plus": eq_p}
                yT, Phi, q = variational_period(eq, u[:4], T, rtol, rtol * 0.1, h=h, column=True, **sides)
                # F(u) = y(T(s); y0, s) - y0: the column at fixed T plus the end's motion as T moves with s
                column = q + plain_rhs(eq)(T, yT) * ((T_p - T_m) / (2.0 * h))
                cache[key] = (yT - u[:4], np.column_stack([Phi - np.eye(4), column]), Phi)
            except (RuntimeError, ValueError):
                cache[key] = (np.full(4, np.nan), np.full((4, 5), np.nan), None)
        return cache[key]

    def F(u):
        return evaluate(np.asarray(u, dtype=float))[0]

    def jac(u):
        return evaluate(np.asarray(u, dtype=float))[1]

    params, exc, T, scale = system_at(start_value)
    y0, _ = periodic_orbit(params, exc, T, guess, model=model, scale=scale, rtol=rtol)
    branch = continue_branch(F, np.concatenate([y0, [start_value]]), jac=jac, ds=ds, ds_max=ds_max,
                             max_steps=max_steps, param_index=-1, bounds={-1: (lo, hi)}, direction=direction,
                             tol=1e-9, max_newton=8,
                             stop=None if progress is None else (lambda u: progress(u) and False))

    def measure(u):
        s = float(u[-1])
        eq, T, _, _ = models_at(s)
        K = samples_at(s)
        sol = solve_ivp(plain_rhs(eq), (0.0, T), u[:4], method="DOP853", t_eval=phase_grid(T, K), rtol=rtol,
                        atol=rtol * 0.1)
        peak = np.max(np.abs(sol.y[:2]), axis=1)
        Phi = evaluate(np.asarray(u, dtype=float))[2]
        if Phi is None:
            Phi = variational_period(eq, u[:4], T, rtol, rtol * 0.1)[1]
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
