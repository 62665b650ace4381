"""Exact forced periodic orbits by shooting, with Floquet stability and continuation.

Forcing convention: ``sloshval.inputs.excitation.paper``; the first-order series that gives the starting
guesses: ``sloshval.theory.sttt.forced``.

Exact orbits. The undamped forced systems are odd in x with odd (lateral) or even
(parametric) forcing, and both forcings are symmetric about t_bar = a. An odd response
symmetric about a starts at x = 0 and comes to rest at t_bar = a:

    x(0) = 0, x'(0) = v0,   x'(a) = 0        (two equations for v0)

and then has period 4a. With damping the response is neither odd nor reversible: general
periodic shooting over the response period, y(4a) = y(0) (four equations for y(0)).
Newton uses the variational equations of Eq14's own right-hand side and Jacobian. Floquet
multipliers come from the monodromy over the response period 4a (no trivial pair: the
system is not autonomous).

Any periodic excitation. ``forced_response_curve`` also takes, in place of the paper's kind, a
periodic ``Excitation`` (harmonic in x or y, a saw-tooth, sums of commensurate ones): its
curve is continued in the excitation's fundamental angular frequency 2 pi/T (every term's
frequency scaled together, so the sum stays commensurate), for the response of ``periods``
forcing periods, by ``sloshval.theory.orbits.forced_periodic`` (general shooting y(kT) = y(0) on eq. (14)).
"""

from __future__ import annotations

import contextvars
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from sloshval.core.errors import EngineError, InputError
from sloshval.inputs.excitation.analytic import Harmonic, Sawtooth, excitation_period
from sloshval.inputs.excitation.base import Excitation, NoExcitation, Sum
from sloshval.inputs.excitation.paper import (
    check_kind,
    check_omega0,
    check_p0,
    check_params,
    forcing,
    quarter_period,
)
from sloshval.model.equations import Eq14
from sloshval.model.params import DimensionlessParams
from sloshval.model.trajectory import Trajectory, output_grid
from sloshval.theory.orbits.continuation import continue_branch
from sloshval.theory.orbits.shooting import damped_newton
from sloshval.theory.orbits.stability import SHOOT_RTOL, FloquetResult, floquet, monodromy
from sloshval.theory.sttt.forced import ForcedRoot, forced_sttt

__all__ = ["ForcedOrbit", "forced_orbit", "ForcedCurve", "forced_response_curve", "scale_frequency", "SHOOT_RTOL"]

#: samples per response period where a peak max |x| is read off the dense solution
PEAK_SAMPLES = 2001



# ---------------------------------------------------------------- exact orbits
@dataclass(frozen=True)
class ForcedOrbit:
    """An exact periodic response of the forced eq. (14).

    x0, v0: the state at t_bar = 0; period: the response period 4a; amplitude: [x1, x2] at
    t_bar = a; peak: max |x1|, |x2| over one period; floquet: multipliers over the period;
    method: "odd" (quarter-period shooting, undamped) or "general" (y(T) = y(0), damped);
    residual: the final shooting residual.
    """

    params: DimensionlessParams
    kind: str
    p0: float
    Omega0: float
    x0: np.ndarray
    v0: np.ndarray
    period: float
    amplitude: np.ndarray
    peak: np.ndarray
    floquet: FloquetResult | None
    method: str
    residual: float
    iterations: int

    @property
    def a(self) -> float:
        return quarter_period(self.Omega0)

    @property
    def stable(self) -> bool | None:
        return None if self.floquet is None else self.floquet.stable

    @property
    def excitation(self):
        return forcing(self.kind, self.p0, self.Omega0)

    def trajectory(self, t_end: float, dt_out: float, rtol: float = SHOOT_RTOL) -> Trajectory:
        """The orbit integrated from (x0, v0) (source "exact")."""
        t = output_grid(t_end, dt_out)
        eq = Eq14(self.params, self.excitation)
        sol = solve_ivp(eq.rhs, (0.0, float(t[-1])), np.concatenate([self.x0, self.v0]), method="DOP853",
                        t_eval=t, rtol=rtol, atol=rtol * 1e-1)
        if sol.status != 0:
            raise EngineError(f"exact forced orbit: integration failed: {sol.message}")
        return Trajectory(t=sol.t, x=sol.y[:2].T, v=sol.y[2:].T, source="exact", params=self.params,
                          excitation=self.excitation,
                          meta={"period": self.period, "method": self.method, "Omega0": self.Omega0})

    def as_dict(self) -> dict:
        return {"x0": self.x0.tolist(), "v0": self.v0.tolist(), "period": self.period,
                "amplitude": self.amplitude.tolist(), "peak": self.peak.tolist(),
                "floquet": None if self.floquet is None else self.floquet.as_pairs(),
                "stable": self.stable, "floquet_margin": None if self.floquet is None else self.floquet.margin,
                "floquet_robust": None if self.floquet is None else self.floquet.robust,
                "method": self.method, "residual": self.residual}


def _damped(params) -> bool:
    return params.delta1 != 0.0 or params.delta2 != 0.0


#: right-hand-side evaluations one ``forced_orbit`` call may spend on its shooting (every start and
#: Newton iteration together): the orbits of the paper's figures need about 4e3 (Fig. 12, p0 = 0.07);
#: a forcing so strong that the orbit slams the wall (p0 = 10 at Omega0 = 1.5 spends 1.6e5 and still
#: fails) is stopped with an error instead of running for many minutes
MAX_SHOOT_EVALUATIONS = 100_000
_WORK: contextvars.ContextVar = contextvars.ContextVar("sloshval_forced_work", default=None)


class _Work:
    """The evaluation budget of one forced_orbit call."""

    def __init__(self, what: str, limit: int):
        self.what, self.limit, self.count = what, limit, 0

    def rhs(self, fun):
        def counted(t, y):
            self.count += 1
            if self.count > self.limit:
                raise EngineError(f"{self.what}: the shooting spent {self.limit} evaluations of the equations without "
                                  f"converging (a forcing this strong drives the orbit deep into the wall; "
                                  f"lower p0)")
            return fun(t, y)
        return counted


def _rhs(eq):
    work = _WORK.get()
    return eq.rhs if work is None else work.rhs(eq.rhs)


def _odd_residual(params, kind, p0, W, v0, rtol):
    """v(a) and d v(a)/d v0 for the orbit from (0, 0, v0)."""
    eq = Eq14(params, forcing(kind, p0, W))
    a = quarter_period(W)
    yT, Phi = monodromy(_rhs(eq), eq.jac, np.array([0.0, 0.0, v0[0], v0[1]]), a, rtol=rtol, atol=rtol * 0.1)
    return yT, Phi


def _general_residual(params, kind, p0, W, y0, rtol):
    eq = Eq14(params, forcing(kind, p0, W))
    T = 4.0 * quarter_period(W)
    yT, Phi = monodromy(_rhs(eq), eq.jac, y0, T, rtol=rtol, atol=rtol * 0.1)
    return yT, Phi


def _initial_guess(params, kind, p0, W, guess):
    """The shooting unknowns from ``guess`` (``forced_orbit`` has replaced None by the STTT root already)."""
    damped = _damped(params)
    if isinstance(guess, ForcedRoot):
        v0 = guess.A0 / guess.a
        return np.array([0.0, 0.0, v0[0], v0[1]]) if damped else np.array(v0)
    g = np.asarray(guess, dtype=float).reshape(-1)
    want = 4 if damped else 2
    if g.size == 2 and damped:
        return np.array([0.0, 0.0, g[0], g[1]])
    if g.size == 4 and not damped:
        return g[2:]
    if g.size != want or not np.all(np.isfinite(g)):
        raise InputError(f"`guess` must be a ForcedRoot, v0 = (v1, v2) or y0 = (x1, x2, v1, v2) of finite numbers, "
                         f"got {guess!r}")
    return g


def _shoot(params, kind, p0, W, u, rtol, tol, max_iter):
    """Newton on the shooting residual from u; returns (u, residual, iterations) or raises EngineError."""
    damped = _damped(params)

    def residual(u):
        if damped:
            yT, Phi = _general_residual(params, kind, p0, W, u, rtol)
            return yT - u, Phi - np.eye(4)
        yT, Phi = _odd_residual(params, kind, p0, W, u, rtol)
        return yT[2:], Phi[2:, 2:]

    return damped_newton(residual, u, tol=tol, max_iter=max_iter, what=f"forced orbit ({kind}, Omega0={W!r})")


def _finish(params, kind, p0, W, u, res, it, rtol, stability) -> ForcedOrbit:
    damped = _damped(params)
    a = quarter_period(W)
    if damped:
        y0 = np.array(u)
        if kind == "parametric" and float(np.max(np.abs(y0))) < 1e-8:
            raise EngineError(f"forced orbit (parametric, Omega0={W!r}): shooting fell onto the rest state x = 0")
    else:
        y0 = np.array([0.0, 0.0, u[0], u[1]])
    eq = Eq14(params, forcing(kind, p0, W))
    fq = floquet(eq.rhs, eq.jac, y0, 4.0 * a, rtol=rtol) if stability else None
    sol = solve_ivp(eq.rhs, (0.0, 4.0 * a), y0, method="DOP853", rtol=rtol, atol=rtol * 0.1, dense_output=True)
    if sol.status != 0:
        raise EngineError(f"forced orbit ({kind}, Omega0={W!r}): integration failed: {sol.message}")
    amp = sol.sol(a)[:2]
    peak = np.max(np.abs(sol.sol(np.linspace(0.0, 4.0 * a, PEAK_SAMPLES))[:2]), axis=1)
    return ForcedOrbit(params=params, kind=kind, p0=p0, Omega0=W, x0=np.array(y0[:2]), v0=np.array(y0[2:]),
                       period=4.0 * a, amplitude=np.array(amp), peak=peak, floquet=fq,
                       method="general" if damped else "odd", residual=res, iterations=it)


#: multiples of the STTT starting velocity A0/a tried in turn: the exact orbit of a strongly
#: nonlinear root starts faster than the generating solution A0 tau suggests (the linear
#: springs slow it before the wall), and plain Newton from A0/a may fall onto another root
_START_SCALES = (1.0, 1.25, 1.5, 1.75, 2.0, 0.75)


def _matches(root: ForcedRoot, amp: np.ndarray) -> float:
    """Distance of an exact amplitude to a STTT root (inf when the sign pattern differs)."""
    if np.sign(amp[0]) != np.sign(root.A01):
        return math.inf
    if abs(root.A02) > 1e-3 * abs(root.A01) and np.sign(amp[1] * amp[0]) != np.sign(root.A02 * root.A01):
        return math.inf
    return float(min(np.linalg.norm(amp - root.A0), np.linalg.norm(amp - root.amplitude)))


def forced_orbit(params: DimensionlessParams, kind: str = "lateral", p0: float = 0.07, Omega0: float = 1.0,
                 guess=None, rtol: float = SHOOT_RTOL, stability: bool = True, tol: float = 1e-11,
                 max_iter: int = 40) -> ForcedOrbit:
    """The exact periodic response of period 4a by shooting (see the module docstring).

    ``guess``: a ``ForcedRoot``, a velocity v0, or a state y0; by default the STTT root of
    largest |A01|. From a ``ForcedRoot``, Newton starts from multiples of A0/a
    (``_START_SCALES``) and the converged orbit whose amplitude x(a) has the root's sign
    pattern and lies closest to it (to A0 or to the first-order amplitude) is returned.
    Raises ``EngineError`` when no start converges (or, damped and parametric, every start
    falls onto the rest state).
    """
    params = check_params(params)
    kind = check_kind(kind)
    p0 = check_p0(p0)
    W = check_omega0(Omega0)
    token = _WORK.set(_Work(f"forced orbit ({kind}, p0={p0!r}, Omega0={W!r})", MAX_SHOOT_EVALUATIONS))
    try:
        return _forced_orbit(params, kind, p0, W, guess, rtol, stability, tol, max_iter)
    finally:
        _WORK.reset(token)


def _forced_orbit(params, kind, p0, W, guess, rtol, stability, tol, max_iter) -> ForcedOrbit:
    if guess is None:
        sttt = forced_sttt(params, kind, p0, W)
        if not sttt.roots:
            raise InputError(f"no guess given and the STTT has no root at Omega0={W!r}: {sttt.reason}")
        guess = max(sttt.roots, key=lambda r: abs(r.A01))
    if not isinstance(guess, ForcedRoot):
        u, res, it = _shoot(params, kind, p0, W, _initial_guess(params, kind, p0, W, guess), rtol, tol, max_iter)
        return _finish(params, kind, p0, W, u, res, it, rtol, stability)
    best, errors = None, []
    base = _initial_guess(params, kind, p0, W, guess)
    for s in _START_SCALES:
        u0 = base * s
        try:
            u, res, it = _shoot(params, kind, p0, W, u0, rtol, tol, max_iter)
            orbit = _finish(params, kind, p0, W, u, res, it, rtol, stability=False)
        except EngineError as exc:
            errors.append(str(exc))
            continue
        d = _matches(guess, orbit.amplitude)
        if best is None or d < best[0]:
            best = (d, u, res, it)
        if d <= 0.5 * float(np.linalg.norm(guess.A0)):
            break
    if best is None or not math.isfinite(best[0]):
        raise EngineError(f"forced orbit ({kind}, Omega0={W!r}): no start from the STTT root A0={guess.A0.tolist()} "
                          f"converged to an orbit of its sign pattern" + (f" ({errors[-1]})" if errors else ""))
    _, u, res, it = best
    return _finish(params, kind, p0, W, u, res, it, rtol, stability)


# ---------------------------------------------------------------- continuation
@dataclass(frozen=True)
class ForcedCurve:
    """A forced-response curve continued in Omega0.

    Omega0: (N,); amplitude: (N, 2) [x1, x2] at t_bar = a; peak: (N, 2); state0: (N, 2 or 4)
    the shooting unknowns; stable: (N,) Floquet verdicts (None entries when not computed);
    max_modulus: (N,); turning_points: Omega0 of the folds; message: how the branch ended.
    For a general periodic excitation (``excitation`` set, ``kind`` its kind, ``p0`` NaN):
    Omega0 is its fundamental angular frequency 2 pi/T, amplitude x at a quarter of the
    response period (the paper's t_bar = a is a quarter of its 4a), state0 (N, 4) the state at
    t_bar = 0, and ``periods`` the response period in forcing periods.
    """

    params: DimensionlessParams
    kind: str
    p0: float
    Omega0: np.ndarray
    amplitude: np.ndarray
    peak: np.ndarray
    state0: np.ndarray
    stable: np.ndarray
    max_modulus: np.ndarray
    turning_points: np.ndarray
    message: str
    converged: bool
    excitation: Excitation | None = None
    periods: int = 1

    def as_dict(self) -> dict:
        out = {"kind": self.kind, "p0": self.p0, "Omega0": self.Omega0.tolist(),
               "amplitude": self.amplitude.tolist(), "peak": self.peak.tolist(), "stable": self.stable.tolist(),
               "max_modulus": self.max_modulus.tolist(), "turning_points": self.turning_points.tolist(),
               "message": self.message, "converged": self.converged}
        if self.excitation is not None:
            out.update(excitation=self.excitation.to_spec(), periods=self.periods)
        return out


def scale_frequency(excitation: Excitation, factor: float) -> Excitation:
    """``excitation`` run ``factor`` times faster, f(factor t_bar): every harmonic's omega times
    factor, every saw-tooth's a over it (a sum stays commensurate, its period T/factor)."""
    if isinstance(excitation, Sum):
        return Sum(tuple(scale_frequency(t, factor) for t in excitation.terms()))
    if isinstance(excitation, Harmonic):
        return dataclasses.replace(excitation, omega=excitation.omega * factor)
    if isinstance(excitation, Sawtooth):
        return dataclasses.replace(excitation, a=excitation.a / factor)
    if isinstance(excitation, NoExcitation):
        return excitation
    raise InputError(f"`kind`: the excitation {excitation.describe()!r} is not periodic with a known period "
                     f"(harmonic, saw-tooth or commensurate sums of them)")


def _general_curve(params, excitation, p0, value_range, start, ds, ds_max, max_steps, rtol, stability, direction,
                   periods) -> ForcedCurve:
    """The curve of a general periodic excitation, continued by ``forced_periodic`` (see forced_response_curve)."""
    from sloshval.theory.orbits.forced_periodic import continue_periodic  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.forced_periodic loads it)

    if p0 is not None:
        raise InputError(f"`p0` must be None with an excitation as `kind` (its amplitude is the excitation's own), "
                         f"got {p0!r}")
    if isinstance(periods, bool) or not (isinstance(periods, int) and periods >= 1):
        raise InputError(f"`periods` must be an integer >= 1 (the response period in forcing periods), got {periods!r}")
    T_ref = excitation_period(excitation)
    if T_ref is None:
        raise InputError(f"`kind`: the excitation {excitation.describe()!r} is not periodic with a known period "
                         f"(harmonic, saw-tooth or commensurate sums of them)")
    lo, hi = (float(v) for v in value_range)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise InputError(f"`Omega0_range` must be (lo, hi) with 0 < lo < hi, got {value_range!r}")
    w_ref = 2.0 * math.pi / T_ref

    def excitation_at(w):
        return scale_frequency(excitation, w / w_ref)

    def system_at(w):
        return params, excitation_at(w), periods * 2.0 * math.pi / w, None

    guess = None
    if start is not None:
        guess = np.asarray(start, dtype=float).reshape(-1)
        if guess.size != 4 or not np.all(np.isfinite(guess)):
            raise InputError(f"`start` must be a state y0 = (x1, x2, v1, v2) of finite numbers or None with an "
                             f"excitation as `kind`, got {start!r}")
    w0 = lo if direction > 0 else hi
    branch = continue_periodic(system_at, (lo, hi), w0, samples_at=lambda w: PEAK_SAMPLES - 1, model="eq14",
                               guess=guess, ds=ds, ds_max=ds_max, max_steps=max_steps, rtol=rtol,
                               direction=direction)
    amps, stab, mods = [], [], []
    for w, y0 in zip(branch.values, branch.state0):
        eq = Eq14(params, excitation_at(float(w)))
        T = periods * 2.0 * math.pi / float(w)
        sol = solve_ivp(eq.rhs, (0.0, 0.25 * T), y0, method="DOP853", rtol=rtol, atol=rtol * 0.1)
        amps.append(sol.y[:2, -1])
        if stability:  # the verdict of the paper's curves (floquet), not the branch's plain |m| < 1
            fq = floquet(eq.rhs, eq.jac, y0, T, rtol=rtol)
            stab.append(fq.stable)
            mods.append(fq.max_modulus)
        else:
            stab.append(None)
            mods.append(math.nan)
    return ForcedCurve(params=params, kind=excitation.kind, p0=math.nan, Omega0=np.array(branch.values),
                       amplitude=np.array(amps), peak=np.column_stack([branch.x1_max, branch.x2_max]),
                       state0=np.array(branch.state0), stable=np.array(stab, dtype=object),
                       max_modulus=np.array(mods), turning_points=np.array([f["value"] for f in branch.folds]),
                       message=branch.message, converged=branch.converged, excitation=excitation, periods=periods)


def forced_response_curve(params: DimensionlessParams, kind, p0: float | None, Omega0_range, start=None,
                          ds: float = 0.02, ds_max: float = 0.1, max_steps: int = 400, rtol: float = SHOOT_RTOL,
                          stability: bool = True, direction: float = 1.0, periods: int = 1) -> ForcedCurve:
    """Pseudo-arclength continuation of the exact forced response over Omega0 in ``Omega0_range``.

    The paper's forcings (``kind`` 'lateral' or 'parametric', amplitude ``p0``): the branch
    starts at ``start`` (a ``ForcedOrbit``, or by default the orbit found by Newton from the
    STTT root of smallest |A01| at the end of the range it leaves from: the low end with
    ``direction`` > 0) and follows u = (shooting unknowns, Omega0) through turning points until
    it leaves the range. Undamped: unknowns v0 with v(a) = 0; damped: y0 with y(4a) = y0.

    Any periodic excitation (``kind`` an ``Excitation``: harmonic in x or y, saw-tooth, sums of
    commensurate ones; ``p0`` None): Omega0 is its fundamental angular frequency 2 pi/T, the
    excitation given is the one at 2 pi/T and is scaled in time along the range
    (``scale_frequency``); the orbit has ``periods`` forcing periods (2 for the principal
    parametric response of a vertical harmonic). ``start``: a state y0 at t_bar = 0, or None
    (the orbit the motion from rest settles on at the end the branch leaves from). The
    continuation is ``sloshval.theory.orbits.forced_periodic.continue_periodic`` on eq. (14); stability is
    ``floquet``'s verdict, as for the paper's forcings.
    """
    if isinstance(kind, Excitation):
        params = check_params(params)
        return _general_curve(params, kind, p0, Omega0_range, start, ds, ds_max, max_steps, rtol, stability,
                              direction, periods)
    if periods != 1:
        raise InputError(f"`periods` is for an excitation as `kind`; the paper's forcings fix their response period "
                         f"4a, got {periods!r}")
    params = check_params(params)
    kind = check_kind(kind)
    p0 = check_p0(p0)
    lo, hi = (float(v) for v in Omega0_range)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise InputError(f"`Omega0_range` must be (lo, hi) with 0 < lo < hi, got {Omega0_range!r}")
    damped = _damped(params)
    if start is None:
        W0 = lo if direction > 0 else hi
        sttt = forced_sttt(params, kind, p0, W0)
        if not sttt.roots:
            raise InputError(f"no `start` given and the STTT has no root at Omega0={W0!r}: {sttt.reason}")
        small = min(sttt.roots, key=lambda r: abs(r.A01))
        # plain Newton from the smallest root: near-linear there, its orbit is the one nearby
        start = forced_orbit(params, kind, p0, W0, guess=np.concatenate([[0.0, 0.0], small.A0 / small.a]),
                             rtol=rtol, stability=False)
    elif not isinstance(start, ForcedOrbit):
        raise InputError(f"`start` must be a ForcedOrbit or None, got {type(start).__name__}")
    k = 4 if damped else 2
    s0 = np.concatenate([start.x0, start.v0]) if damped else np.array(start.v0)
    u0 = np.concatenate([s0, [start.Omega0]])
    cache = {}

    def evaluate(u):
        key = u.tobytes()
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            W = float(u[-1])
            if not W > 0.0:
                cache[key] = (np.full(k, np.nan), None)
            elif damped:
                yT, Phi = _general_residual(params, kind, p0, W, u[:4], rtol)
                cache[key] = (yT - u[:4], Phi - np.eye(4))
            else:
                yT, Phi = _odd_residual(params, kind, p0, W, u[:2], rtol)
                cache[key] = (yT[2:], Phi[2:, 2:])
        return cache[key]

    def F(u):
        return evaluate(np.asarray(u, dtype=float))[0]

    def jac(u):
        u = np.asarray(u, dtype=float)
        _, Ju = evaluate(u)
        h = 1e-6 * max(1.0, abs(u[-1]))
        up, um = u.copy(), u.copy()
        up[-1] += h
        um[-1] -= h
        col = (F(up) - F(um)) / (2.0 * h)
        return np.column_stack([Ju, col])

    branch = continue_branch(F, u0, jac=jac, ds=ds, ds_max=ds_max, max_steps=max_steps, param_index=-1,
                             bounds={-1: (lo, hi)}, direction=direction, tol=1e-9, max_newton=8)
    Ws, amps, peaks, stab, mods = [], [], [], [], []
    for u in branch.u:
        W = float(u[-1])
        y0 = u[:4] if damped else np.array([0.0, 0.0, u[0], u[1]])
        eq = Eq14(params, forcing(kind, p0, W))
        a = quarter_period(W)
        sol = solve_ivp(eq.rhs, (0.0, 4.0 * a), y0, method="DOP853", rtol=rtol, atol=rtol * 0.1, dense_output=True)
        amps.append(sol.sol(a)[:2])
        peaks.append(np.max(np.abs(sol.sol(np.linspace(0.0, 4.0 * a, PEAK_SAMPLES))[:2]), axis=1))
        if stability:
            fq = floquet(eq.rhs, eq.jac, y0, 4.0 * a, rtol=rtol)
            stab.append(fq.stable)
            mods.append(fq.max_modulus)
        else:
            stab.append(None)
            mods.append(math.nan)
        Ws.append(W)
    return ForcedCurve(params=params, kind=kind, p0=p0, Omega0=np.array(Ws), amplitude=np.array(amps),
                       peak=np.array(peaks), state0=branch.u[:, :-1], stable=np.array(stab, dtype=object),
                       max_modulus=np.array(mods), turning_points=branch.turning_points[:, -1].copy(),
                       message=branch.message, converged=branch.converged)

