"""Exact periodic orbits of the free system by shooting, their backbones and Floquet stability.

The free undamped eq. (14), B x'' + K x + beta N(x) = 0, is odd in x and reversible in time,
so the periodic orbits that the STTT series describes (odd in tau, eq. 30) start at x = 0
with velocity v0 and come to rest at the quarter period a = T/4:

    x(0) = 0,  x'(0) = v0,   x'(a) = 0            (quarter-period conditions)

Then x(2a - t) = x(t) and x(t + 2a) = -x(t): the orbit is T = 4a periodic. Two conditions
x'(a) = 0 for three unknowns (v01, v02, a) leave a one-parameter family (the backbone); it is
fixed by the pendulum amplitude x1(a) = A or by the period. Newton's method uses the
variational equations of Eq14's own right-hand side and Jacobian (scipy DOP853).

The branch is recognised by the sign of x2/x1 at T/4: positive in-phase, negative
out-of-phase (docs/errata.md item 8).

Floquet multipliers come from ``sloshval.theory.orbits.stability`` over the full period, with the trivial
pair of an autonomous conservative system removed; the verdict carries a margin and is
repeated at looser tolerances (``robust``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from sloshval.core.errors import EngineError, InputError
from sloshval.model.equations import Eq14
from sloshval.model.modes import linear_modes
from sloshval.model.params import DimensionlessParams
from sloshval.model.trajectory import Trajectory, output_grid
from sloshval.theory.orbits.continuation import continue_branch
from sloshval.theory.orbits.stability import SHOOT_RTOL, floquet, monodromy
from sloshval.theory.sttt.free import free_sttt

__all__ = ["FreeOrbit", "free_orbit", "backbone", "Backbone", "quarter_shoot", "amplitude_fold", "SHOOT_RTOL"]



def _check_branch(branch) -> str:
    if branch not in ("in", "out"):
        raise InputError(f"`branch` must be 'in' (in-phase) or 'out' (out-of-phase), got {branch!r}")
    return branch


def _free_params(params: DimensionlessParams) -> DimensionlessParams:
    if not isinstance(params, DimensionlessParams):
        raise TypeError(f"`params` must be a DimensionlessParams, got {type(params).__name__}")
    if params.delta1 != 0.0 or params.delta2 != 0.0:
        raise InputError(f"free periodic orbits need an undamped system: got delta1={params.delta1!r}, "
                         f"delta2={params.delta2!r} (both must be 0)")
    return params


def quarter_shoot(eq: Eq14, v0, a: float, rtol: float = SHOOT_RTOL):
    """Integrate from (0, 0, v0) over [0, a] with the variational equations.

    Returns (y(a), dy(a)/dv0 (4x2), f(y(a)) = dy(a)/da).
    """
    y0 = np.array([0.0, 0.0, float(v0[0]), float(v0[1])])
    yT, Phi = monodromy(eq.rhs, eq.jac, y0, a, rtol=rtol, atol=rtol * 1e-1)
    return yT, Phi[:, 2:4], eq.rhs(a, yT)


def _branch_of(x_quarter) -> str | None:
    x1, x2 = x_quarter
    if x1 == 0.0 or x2 == 0.0:
        return None
    return "in" if x1 * x2 > 0 else "out"


def _newton(eq, u, amplitude, period, rtol, tol=1e-13, max_iter=40, energy=None):
    """Newton on the quarter-period conditions; u = (v01, v02, a). Returns (u, residual, iterations).

    The third condition is x1(a) = amplitude, or v0^T B v0 / 2 = energy (x = 0 at t = 0, so this
    is the orbit's energy), or (period given) a held fixed.
    """
    u = np.array(u, dtype=float)
    last = math.inf
    for it in range(1, max_iter + 1):
        if not (u[2] > 0 and np.all(np.isfinite(u))):
            raise EngineError(f"shooting left the admissible region (a = {u[2]!r})")
        with np.errstate(over="ignore", invalid="ignore"):  # a wild Newton trial fails below, loudly
            yT, dv, f = quarter_shoot(eq, u[:2], u[2], rtol)
        if not np.all(np.isfinite(yT)) or not np.all(np.isfinite(dv)):
            raise EngineError(f"shooting trial (v0 = {u[:2]!r}, a = {u[2]!r}) overflowed")
        if energy is not None:
            Bv = eq.B @ u[:2]
            F = np.array([yT[2], yT[3], 0.5 * float(u[:2] @ Bv) - energy])
            J = np.vstack([np.column_stack([dv[[2, 3]], f[[2, 3]]]), [Bv[0], Bv[1], 0.0]])
            du = np.linalg.solve(J, -F)
        elif amplitude is not None:
            F = np.array([yT[2], yT[3], yT[0] - amplitude])
            J = np.column_stack([dv[[2, 3, 0]], f[[2, 3, 0]]])
            du = np.linalg.solve(J, -F)
        else:
            F = np.array([yT[2], yT[3]])
            du = np.concatenate([np.linalg.solve(dv[[2, 3]], -F), [0.0]])
        res = float(np.max(np.abs(F)))
        # limit the step: the wall's steep force makes long Newton steps unreliable
        scale = max(1.0, float(np.max(np.abs(du[:2]) / (0.5 * np.maximum(np.abs(u[:2]), 1e-3)))),
                    abs(du[2]) / (0.3 * u[2]))
        u = u + du / scale
        if scale == 1.0 and (float(np.max(np.abs(du) / np.maximum(np.abs(u), 1e-8))) < tol or res < 1e-14):
            return u, res, it
        if it > 8 and res > 1e3 * last and res > 1e-6:
            break
        last = min(last, res)
    raise EngineError(f"shooting did not converge (residual {res:.3g} after {it} Newton steps)")


@dataclass(frozen=True)
class FreeOrbit:
    """An exact odd periodic orbit of the free system.

    period = 4a; x0 = (0, 0) and v0 the state at t_bar = 0; amplitude = x(T/4) = [x1, x2];
    floquet: all four multipliers; nontrivial: the pair left after removing the trivial pair;
    stable/margin/robust: the verdict of ``sloshval.theory.orbits.stability`` (robust: same verdict at looser
    integration tolerances); residual: max |x'(T/4)| (and |x1(T/4) - A|) at convergence.
    """

    params: DimensionlessParams
    branch: str
    period: float
    x0: np.ndarray
    v0: np.ndarray
    amplitude: np.ndarray
    floquet: np.ndarray
    nontrivial: np.ndarray
    stable: bool
    margin: float
    robust: bool
    max_modulus: float
    residual: float
    rtol: float
    meta: dict = field(default_factory=dict)

    @property
    def a(self) -> float:
        return self.period / 4.0

    def trajectory(self, t_end: float, dt_out: float, t0: float = 0.0) -> Trajectory:
        """The orbit on t_bar = t0 + k dt_out (source "exact").

        One period is integrated with dense output (DOP853 at the orbit's tolerance) and
        repeated: the values are those of the periodic orbit itself, also for an unstable one.
        """
        eq = Eq14(self.params)
        y0 = np.concatenate([self.x0, self.v0])
        sol = solve_ivp(eq.rhs, (0.0, self.period), y0, method="DOP853", rtol=self.rtol, atol=self.rtol * 0.1,
                        dense_output=True)
        if sol.status != 0:
            raise EngineError(f"exact orbit: integration of one period failed: {sol.message}")
        t = t0 + output_grid(t_end, dt_out)
        y = sol.sol(np.mod(t, self.period)).T
        return Trajectory(t=t, x=y[:, :2], v=y[:, 2:], source="exact", params=self.params,
                          message=f"exact {self.branch}-phase periodic orbit, T = {self.period:.12g}",
                          meta={"period": self.period, "rtol": self.rtol, "branch": self.branch})

    def as_dict(self) -> dict:
        return {"period": self.period, "amplitude": self.amplitude, "x0": self.x0, "v0": self.v0,
                "floquet": [[float(z.real), float(z.imag)] for z in self.floquet],
                "nontrivial": [[float(z.real), float(z.imag)] for z in self.nontrivial],
                "max_modulus": self.max_modulus, "margin": self.margin, "stable": self.stable,
                "robust": self.robust}


def _linear_guess(params, branch, amplitude):
    m = linear_modes(params)
    w = m.omega(branch)
    r = m.ratio(branch)
    return np.array([amplitude * w, amplitude * w * r, math.pi / (2 * w)])


def _sttt_guess(params, branch, amplitude=None):
    for order in (2, 1):
        s = free_sttt(params, branch, amplitude=amplitude, order=order)
        if s.valid:
            v = s.dX(0.0) / s.a
            return np.array([v[0], v[1], s.a])
    return None


def _energy_point(eq, params, branch, energy, guess, rtol):
    """Natural continuation in the energy (geometric steps) from the near-linear orbit or ``guess``."""
    if guess is not None:
        try:
            return _newton(eq, guess, None, None, rtol, energy=energy)
        except (EngineError, np.linalg.LinAlgError, RuntimeError):
            pass
    g = _linear_guess(params, branch, 0.05)
    E = min(energy, 0.5 * float(g[:2] @ eq.B @ g[:2]))
    g[:2] *= math.sqrt(E / (0.5 * float(g[:2] @ eq.B @ g[:2])))
    u = _newton(eq, g, None, None, rtol, energy=E)[0]
    ratio = (energy / E) ** 0.1
    while E < energy:
        nxt = min(energy, E * ratio)
        try:
            u_new = _newton(eq, u, None, None, rtol, energy=nxt)[0]
        except (EngineError, np.linalg.LinAlgError, RuntimeError):
            ratio = math.sqrt(ratio)
            if ratio < 1 + 1e-6:
                raise EngineError(f"no {branch}-phase orbit of energy {energy!r}: continuation stalled at "
                                  f"{E:.6g}") from None
            continue
        u, E = u_new, nxt
        ratio = ratio**1.5
    return _newton(eq, u, None, None, rtol, energy=energy)


def _solve_family_point(params, branch, amplitude, period, guess, rtol, energy=None):
    eq = Eq14(params)
    if energy is not None:
        g = None if guess is None else np.asarray(guess, dtype=float).reshape(-1)
        u, res, it = _energy_point(eq, params, branch, energy, g, rtol)
        yT, _, _ = quarter_shoot(eq, u[:2], u[2], rtol)
        if _branch_of(yT[:2]) != branch:
            raise EngineError(f"the orbit of energy {energy!r} found is {_branch_of(yT[:2])}-phase, not {branch}")
        return u, yT, res, it, "energy continuation"
    tried = []
    guesses = []
    if guess is not None:
        g = np.asarray(guess, dtype=float).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)) or not g[2] > 0:
            raise InputError(f"`guess` must be (v01, v02, a) with a > 0, got {guess!r}")
        guesses.append(("given", g))
    if amplitude is not None:
        sg = _sttt_guess(params, branch, amplitude)
        if sg is not None:
            guesses.append(("sttt", sg))
    for name, g in guesses:
        if period is not None:
            g = np.array([g[0], g[1], period / 4.0])
        try:
            u, res, it = _newton(eq, g, amplitude, period, rtol)
        except (EngineError, np.linalg.LinAlgError, RuntimeError) as exc:
            tried.append(f"{name}: {exc}")
            continue
        yT, _, _ = quarter_shoot(eq, u[:2], u[2], rtol)
        if _branch_of(yT[:2]) == branch:
            return u, yT, res, it, name
        tried.append(f"{name}: converged onto the {_branch_of(yT[:2])}-phase family")
    if amplitude is None:
        raise EngineError(f"no {branch}-phase orbit of period {period!r} found from the guesses ({'; '.join(tried)}); "
                          "give a guess (v01, v02, a) or use the amplitude")
    # natural continuation in the amplitude from the near-linear orbit
    A = min(0.05, amplitude)
    u = _newton(eq, _linear_guess(params, branch, A), A, None, rtol)[0]
    step = (amplitude - A) / 8
    while A < amplitude:
        nxt = min(amplitude, A + step)
        try:
            u_new = _newton(eq, u, nxt, None, rtol)[0]
        except (EngineError, np.linalg.LinAlgError, RuntimeError):
            step *= 0.5
            if step < 1e-6 * amplitude:
                raise EngineError(f"no {branch}-phase orbit with x1(T/4) = {amplitude!r}: continuation in the "
                                  f"amplitude stalled at {A:.6g} ({'; '.join(tried)})") from None
            continue
        u, A = u_new, nxt
        step *= 1.5
    u, res, it = _newton(eq, u, amplitude, None, rtol)
    yT, _, _ = quarter_shoot(eq, u[:2], u[2], rtol)
    if _branch_of(yT[:2]) != branch:
        raise EngineError(f"continuation ended on the {_branch_of(yT[:2])}-phase family, not {branch}")
    return u, yT, res, it, "continuation"


def free_orbit(params: DimensionlessParams, branch: str, *, amplitude: float | None = None,
               period: float | None = None, guess=None, rtol: float = SHOOT_RTOL,
               stability: bool = True, energy: float | None = None) -> FreeOrbit:
    """The exact odd periodic orbit on ``branch`` with x1(T/4) = ``amplitude`` or period ``period``.

    Or, instead, the orbit of energy ``energy`` = x'^T B x'/2 at x = 0 (found by continuation
    in the energy). ``guess`` = (v01, v02, a) starts Newton; by default the STTT series gives it
    (and, if that fails, continuation in the amplitude from the near-linear orbit).
    ``stability=False`` skips the Floquet analysis (multipliers NaN).
    """
    params = _free_params(params)
    _check_branch(branch)
    given = [k for k, v in (("amplitude", amplitude), ("period", period), ("energy", energy)) if v is not None]
    if len(given) != 1:
        raise InputError(f"give exactly one of `amplitude`, `period` and `energy`, got {given or 'none'}")
    for name, val in (("amplitude", amplitude), ("period", period), ("energy", energy)):
        if val is not None and (isinstance(val, bool) or not isinstance(val, (int, float, np.floating))
                                or not math.isfinite(val) or not val > 0):
            raise InputError(f"`{name}` must be a finite number > 0, got {val!r}")
    if not (isinstance(rtol, float) and 1e-14 <= rtol <= 1e-6):
        raise InputError(f"`rtol` must be a float in [1e-14, 1e-6], got {rtol!r}")
    u, yT, res, it, how = _solve_family_point(params, branch, amplitude, period, guess, rtol, energy)
    return _finish(params, branch, u, yT, res, rtol, stability, {"newton_iterations": it, "guess": how})


def _finish(params, branch, u, yT, res, rtol, stability, meta) -> FreeOrbit:
    a = float(u[2])
    v0 = np.array(u[:2])
    nan = np.full(4, complex(math.nan, math.nan))
    if stability:
        eq = Eq14(params)
        # the monodromy needs a looser rtol than the shooting: its error is checked at 10x and 100x
        fr = floquet(eq.rhs, eq.jac, np.array([0.0, 0.0, v0[0], v0[1]]), 4 * a, rtol=max(rtol, 1e-11),
                     autonomous_conservative=True)
        mults, nontriv = fr.multipliers, fr.nontrivial
        stable, margin, robust, maxmod = fr.stable, fr.margin, fr.robust, fr.max_modulus
        meta = {**meta, "verdicts": {f"{k:.0e}": v for k, v in fr.verdicts.items()}}
    else:
        mults, nontriv = nan, nan[:2]
        stable, margin, robust, maxmod = False, math.nan, False, math.nan
    return FreeOrbit(params=params, branch=branch, period=4 * a, x0=np.zeros(2), v0=v0, amplitude=np.array(yT[:2]),
                     floquet=mults, nontrivial=nontriv, stable=bool(stable), margin=float(margin), robust=bool(robust),
                     max_modulus=float(maxmod), residual=res, rtol=rtol, meta=meta)


def _family_equations(eq: Eq14, rtol: float):
    """Quarter-period conditions of an odd orbit as F(w) = 0 for continuation, with their Jacobian.

    w = (v01, v02, a, A): velocities at x = 0, the quarter period and the amplitude x1(a) = A.
    """

    def F(w):
        yT, _, _ = quarter_shoot(eq, w[:2], w[2], rtol)
        return np.array([yT[2], yT[3], yT[0] - w[3]])

    def J(w):
        yT, dv, f = quarter_shoot(eq, w[:2], w[2], rtol)
        return np.column_stack([dv[[2, 3, 0]], f[[2, 3, 0]], [0.0, 0.0, -1.0]])

    return F, J


@dataclass(frozen=True)
class Backbone:
    """A family of free orbits: per point the amplitudes x(T/4), period, v0 and (optionally) stability."""

    params: DimensionlessParams
    branch: str
    amplitude: np.ndarray  #: (N, 2) x1, x2 at T/4
    period: np.ndarray  #: (N,)
    v0: np.ndarray  #: (N, 2)
    max_modulus: np.ndarray  #: (N,) of the nontrivial multipliers (NaN without stability)
    stable: np.ndarray  #: (N,) bool
    message: str = ""

    @property
    def frequency(self) -> np.ndarray:
        """2 pi / T."""
        return 2 * math.pi / self.period

    def __len__(self) -> int:
        return self.period.size


def backbone(params: DimensionlessParams, branch: str, amplitudes=None, *, amplitude_range=None,
             ds: float = 0.05, stability: bool = False, rtol: float = SHOOT_RTOL, max_steps: int = 400) -> Backbone:
    """The backbone curve (period against amplitude) of a branch.

    ``amplitudes``: the x1(T/4) values to solve at, each from the previous orbit (natural
    continuation); or ``amplitude_range`` = (lo, hi): pseudo-arclength continuation
    (``sloshval.theory.orbits.continuation``) of u = (v01, v02, a, A) from A = lo until A leaves [lo, hi].
    """
    params = _free_params(params)
    _check_branch(branch)
    if (amplitudes is None) == (amplitude_range is None):
        raise InputError("give exactly one of `amplitudes` (a list) and `amplitude_range` (lo, hi)")
    eq = Eq14(params)
    rows = []
    message = ""
    if amplitudes is not None:
        amps = np.asarray(amplitudes, dtype=float).reshape(-1)
        if amps.size == 0 or not np.all(np.isfinite(amps)) or not np.all(amps > 0):
            raise InputError(f"`amplitudes` must be finite numbers > 0, got {amplitudes!r}")
        first = free_orbit(params, branch, amplitude=float(amps[0]), rtol=rtol, stability=False)
        u = np.array([first.v0[0], first.v0[1], first.a])
        for A in amps:
            u, _, _ = _newton(eq, u, float(A), None, rtol)
            rows.append(u.copy())
        message = f"{amps.size} amplitudes by natural continuation"
    else:
        lo, hi = (float(x) for x in amplitude_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise InputError(f"`amplitude_range` must be (lo, hi) with 0 < lo < hi, got {amplitude_range!r}")
        first = free_orbit(params, branch, amplitude=lo, rtol=rtol, stability=False)

        F, J = _family_equations(eq, rtol)

        u0 = np.array([first.v0[0], first.v0[1], first.a, lo])
        br = continue_branch(F, u0, jac=J, ds=ds, ds_min=1e-6, ds_max=4 * ds, param_index=3,
                             bounds={3: (lo, hi), 2: (1e-6, 1e6)}, tol=1e-11, max_steps=max_steps)
        rows = [w[:3] for w in br.u]
        message = br.message
    amp, per, v0s, mm, st = [], [], [], [], []
    for u in rows:
        yT, _, _ = quarter_shoot(eq, u[:2], u[2], rtol)
        amp.append(yT[:2])
        per.append(4 * u[2])
        v0s.append(u[:2])
        if stability:
            o = _finish(params, branch, u, yT, 0.0, rtol, True, {})
            mm.append(o.max_modulus)
            st.append(o.stable)
        else:
            mm.append(math.nan)
            st.append(False)
    return Backbone(params=params, branch=branch, amplitude=np.array(amp), period=np.array(per), v0=np.array(v0s),
                    max_modulus=np.array(mm), stable=np.array(st, dtype=bool), message=message)


def amplitude_fold(params: DimensionlessParams, branch: str, *, start: float = 0.3, ds: float = 0.05,
                   rtol: float = SHOOT_RTOL, max_steps: int = 200, stability: bool = True) -> FreeOrbit | None:
    """The first turning point of x1(T/4) on the family continued from the near-linear orbit.

    Pseudo-arclength continuation (``sloshval.theory.orbits.continuation``) of u = (v01, v02, a, A) from the
    orbit with x1(T/4) = ``start`` in the direction of growing A, stopped once A has turned;
    the fold is located by bisection on the sign of dA/ds. None if A grows for all
    ``max_steps`` steps (no fold within them). Amplitudes above the fold belong to no orbit of
    this family before it: an orbit found there by shooting lies on a later part of the
    branch (or on another branch).
    """
    params = _free_params(params)
    _check_branch(branch)
    eq = Eq14(params)
    first = free_orbit(params, branch, amplitude=start, rtol=rtol, stability=False)

    F, J = _family_equations(eq, rtol)

    top = [start]

    def turned(w):
        top[0] = max(top[0], float(w[3]))
        return float(w[3]) < top[0]

    u0 = np.array([first.v0[0], first.v0[1], first.a, start])
    br = continue_branch(F, u0, jac=J, ds=ds, ds_min=1e-6, ds_max=4 * ds, param_index=3,
                         bounds={2: (1e-6, 1e6)}, tol=1e-11, max_steps=max_steps, stop=turned)
    if len(br.turning_points) == 0:
        if br.message == "stopped by the user criterion":  # turned, but the bisection failed
            raise EngineError("the amplitude turned but its fold could not be located")
        return None
    w = br.turning_points[0]
    yT, _, _ = quarter_shoot(eq, w[:2], w[2], rtol)
    res = float(np.max(np.abs(F(w))))
    return _finish(params, branch, w[:3], yT, res, rtol, stability,
                   {"guess": "pseudo-arclength continuation to the first fold of x1(T/4)",
                    "continuation": br.message})
