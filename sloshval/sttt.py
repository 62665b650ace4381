"""The saw-tooth time transformation (STTT) series for the free system (paper section 3.2-3.3).

The free undamped system B x'' + K x + beta N(x) = 0 (eq. 24) is sought as x = X(tau(t/a))
with the saw-tooth sine tau of Fig. 5 and quarter period a (eq. 25). The boundary value
problem (29)-(30),

    B X'' = -a^2 [K X + beta N(X)],   X'(1) = 0,   X(-tau) = -X(tau),

is solved by successive approximations (eq. 31): X = X0 + X1 + X2, a^2 = h0 (1 + gamma1):

    X0 = A0 tau                                                           (34)
    X1 = K13 tau^3 + K1,2n+1 tau^(2n+1)                                   (35)
         K13 = -h0/6 B^-1 K A0,   K1,2n+1 = -h0 beta/(2n(2n+1)) B^-1 N(A0)
    (K - Omega0^2 B) A0 + beta/n N(A0) = 0,   Omega0^2 = 2/h0            (36)
    X2 = A2 tau + gamma1 X1 + K25 tau^5 + K2,2n+3 tau^(2n+3) + K2,4n+1 tau^(4n+1)       (38)
         K25 = -h0/20 B^-1 K K13
         K2,2n+3 = -h0/((2n+2)(2n+3)) B^-1 [beta N'(A0) K13 + K K1,2n+1]
         K2,4n+1 = -beta h0/(4n(4n+1)) B^-1 N'(A0) K1,2n+1          (ERRATA item 6)
    A2 = gamma1 A0 - 5 K25 - (2n+3) K2,2n+3 - (4n+1) K2,4n+1          (39)
    A0^T B A2 = 0  ->  gamma1                                          (40)-(41)

The series uses only B, K, N and N' of eq. (15): it integrates nothing. The first-order
solution is X0 + X1 with a^2 = h0; the second order adds X2 and a^2 = h0 (1 + gamma1). The
amplitude is X(tau = 1) (the pendulum and tank amplitudes, eqs. 42-43 at tau = 1).

Branches (ERRATA item 8): in-phase omega1 < Omega0 < nu (A02/A01 > 0); out-of-phase
Omega0 > omega2 (A02/A01 < 0). Elsewhere eq. (48) has no real root.

Where the series stops being meaningful it says so (``valid=False`` with a ``reason``)
instead of returning numbers: no root of (48) at that Omega0, a^2 <= 0 at second order, or a
second-order correction X2(1) not smaller than the first-order one X1(1) (the successive
approximations do not decrease).

``component_first_order`` restates eqs. (42)-(44), (47)-(48) component by component as an
independent check of the vector code.

The ``sttt`` engine (``sttt_trajectory``) runs this free series, or under a forcing the
theory covers the first-order forced series of ``sloshval.forced``: a lateral saw-tooth
(eq. 61) or a vertical cosine (eq. 52), undamped; the orbit spec picks the forced root by
branch (sign of A02/A01) and "root". ``orbit_initial_state`` gives the other engines their
start: the series' state, or with "start" = "exact" the exact periodic orbit found from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .equations import jacobian_N, matrix_B, matrix_K, vector_N
from .modes import linear_modes
from .params import DimensionlessParams
from .sawtooth import e as sawtooth_e
from .sawtooth import tau as sawtooth_tau
from .trajectory import Trajectory, output_grid

__all__ = ["FreeSTTT", "free_sttt", "sttt_trajectory", "component_first_order", "branch_interval",
           "first_order_A0", "forced_route", "forced_root", "orbit_initial_state", "ROOT_CHOICES", "START_CHOICES"]

BRANCHES = ("in", "out")


def _check_branch(branch) -> str:
    if branch not in BRANCHES:
        raise ValueError(f"`branch` must be 'in' (in-phase, omega1 < Omega0 < nu) or 'out' "
                         f"(out-of-phase, Omega0 > omega2), got {branch!r}")
    return branch


def _check_order(order) -> int:
    if isinstance(order, bool) or order not in (1, 2):
        raise ValueError(f"`order` must be 1 or 2 (first or second STTT approximation), got {order!r}")
    return int(order)


def branch_interval(params: DimensionlessParams, branch: str) -> tuple[float, float]:
    """The open interval of Omega0^2 where eq. (48) has a real nonzero root on ``branch``."""
    _check_branch(branch)
    w1sq, w2sq = linear_modes(params).omega_sq
    if branch == "in":
        return w1sq, params.nu**2
    return w2sq, math.inf


def first_order_A0(params: DimensionlessParams, Omega0_sq: float):
    """A0 of the nonlinear eigenvector problem (36) at Omega0^2, from the vector form.

    Row 2 of (36) has no wall term (N = (x1^(2n-1), 0)), so it fixes A02/A01; row 1 then
    gives A01^(2n-2). Returns (A0, None) or (None, reason) when there is no real root.
    """
    B, K = matrix_B(params), matrix_K(params)
    M = K - Omega0_sq * B
    if M[1, 1] == 0.0:
        return None, f"Omega0^2 = {Omega0_sq!r} equals nu^2: row 2 of (36) forces A01 = 0"
    r = -M[1, 0] / M[1, 1]
    rhs = -params.n * (M[0, 0] + M[0, 1] * r)
    if params.beta == 0.0:
        return None, "beta = 0: eq. (36) is linear and leaves the length of A0 undetermined"
    pw = rhs / params.beta
    if not pw > 0.0:
        return None, (f"no real root of eq. (48) at Omega0^2 = {Omega0_sq:.10g}: beta A01^(2n-2) would be "
                      f"{rhs:.6g} <= 0 (real roots need omega1 < Omega0 < nu or Omega0 > omega2)")
    if params.n == 1:
        return None, "n = 1: the wall force is linear and eq. (36) leaves the length of A0 undetermined"
    A01 = pw ** (1.0 / (2 * params.n - 2))
    return np.array([A01, r * A01]), None


@dataclass(frozen=True)
class FreeSTTT:
    """A free STTT solution on one branch at one order.

    Omega0 (Omega0^2 = 2/h0), A0, h0, gamma1 (NaN at order 1), a (quarter period),
    period = 4a, amplitude = X(tau=1) = [x1hat, x2hat]; ``terms`` maps each power of tau to its
    vector coefficient in X(tau). ``valid``/``reason`` say whether the numbers mean anything.
    """

    params: DimensionlessParams
    branch: str
    order: int
    Omega0: float
    A0: np.ndarray
    h0: float
    gamma1: float
    a: float
    period: float
    amplitude: np.ndarray
    valid: bool
    reason: str = ""
    terms: dict = field(default_factory=dict)
    corrections: dict = field(default_factory=dict)

    @property
    def detuning(self) -> float:
        """Omega0^2 - omega_i^2 of this branch."""
        m = linear_modes(self.params)
        return self.Omega0**2 - m.omega(self.branch) ** 2

    def X(self, tau) -> np.ndarray:
        """X(tau) for tau in [-1, 1], shape (..., 2)."""
        t = np.asarray(tau, dtype=float)
        out = np.zeros(t.shape + (2,))
        for k, c in self.terms.items():
            out = out + (t**k)[..., None] * c
        return out

    def dX(self, tau) -> np.ndarray:
        """dX/dtau, shape (..., 2)."""
        t = np.asarray(tau, dtype=float)
        out = np.zeros(t.shape + (2,))
        for k, c in self.terms.items():
            out = out + (k * t ** (k - 1))[..., None] * c
        return out

    def _require_valid(self):
        if not self.valid:
            raise ValueError(f"the STTT series ({self.branch}-phase, order {self.order}) is not meaningful here: "
                             f"{self.reason}")

    def trajectory(self, t_end: float, dt_out: float, t0: float = 0.0) -> Trajectory:
        """x(t) = X(tau(t/a)), x'(t) = X'(tau) e(t/a) / a on t_bar = t0 + k dt_out (source "sttt")."""
        self._require_valid()
        t = t0 + output_grid(t_end, dt_out)
        xi = t / self.a
        tau = np.asarray(sawtooth_tau(xi), dtype=float)
        ee = np.asarray(sawtooth_e(xi), dtype=float)
        x = self.X(tau)
        v = self.dX(tau) * (ee / self.a)[:, None]
        return Trajectory(t=t, x=x, v=v, source="sttt", params=self.params, success=True,
                          message=f"STTT order {self.order}, {self.branch}-phase",
                          meta={"order": self.order, "branch": self.branch, "Omega0": self.Omega0,
                                "a": self.a, "gamma1": self.gamma1})

    def as_dict(self) -> dict:
        out = {"Omega0": self.Omega0, "A0": self.A0, "period": self.period, "amplitude": self.amplitude,
               "valid": self.valid}
        if self.order == 2:
            out["gamma1"] = self.gamma1
        if not self.valid:
            out["reason"] = self.reason
        return out


def _invalid(params, branch, order, Omega0, reason, A0=None, h0=math.nan, gamma1=math.nan):
    nan2 = np.array([math.nan, math.nan])
    return FreeSTTT(params=params, branch=branch, order=order, Omega0=Omega0,
                    A0=nan2 if A0 is None else A0, h0=h0, gamma1=gamma1, a=math.nan, period=math.nan,
                    amplitude=nan2, valid=False, reason=reason)


def _solve(params: DimensionlessParams, branch: str, Omega0_sq: float, order: int) -> FreeSTTT:
    Omega0 = math.sqrt(Omega0_sq) if Omega0_sq > 0 else math.nan
    lo, hi = branch_interval(params, branch)
    if not lo < Omega0_sq < hi:
        side = f"({lo:.10g}, {hi:.10g})" if math.isfinite(hi) else f"({lo:.10g}, inf)"
        return _invalid(params, branch, order, Omega0,
                        f"Omega0^2 = {Omega0_sq:.10g} lies outside the {branch}-phase branch {side}: "
                        f"eq. (48) has no real root for this branch there")
    A0, why = first_order_A0(params, Omega0_sq)
    if A0 is None:
        return _invalid(params, branch, order, Omega0, why)
    n, beta = params.n, params.beta
    B, K = matrix_B(params), matrix_K(params)
    Binv = np.linalg.inv(B)
    h0 = 2.0 / Omega0_sq
    NA = vector_N(params, A0)
    K13 = -h0 / 6.0 * Binv @ K @ A0
    K1n = -h0 * beta / (2 * n * (2 * n + 1)) * Binv @ NA
    terms = {1: A0.copy(), 3: K13, 2 * n + 1: K1n}
    X1_at_1 = K13 + K1n
    if order == 1:
        amp = A0 + X1_at_1
        a = math.sqrt(h0)
        return FreeSTTT(params=params, branch=branch, order=1, Omega0=Omega0, A0=A0, h0=h0, gamma1=math.nan,
                        a=a, period=4 * a, amplitude=amp, valid=True, terms=_merge(terms),
                        corrections={"X1(1)": X1_at_1})
    J = jacobian_N(params, A0)
    K25 = -h0 / 20.0 * Binv @ K @ K13
    K2n3 = -h0 / ((2 * n + 2) * (2 * n + 3)) * Binv @ (beta * J @ K13 + K @ K1n)
    K24n = -beta * h0 / (4 * n * (4 * n + 1)) * Binv @ J @ K1n
    rest = 5 * K25 + (2 * n + 3) * K2n3 + (4 * n + 1) * K24n
    BA0 = B @ A0
    gamma1 = float(BA0 @ rest / (BA0 @ A0))
    A2 = gamma1 * A0 - rest
    a_sq = h0 * (1.0 + gamma1)
    if not a_sq > 0.0:
        return _invalid(params, branch, 2, Omega0, f"a^2 = h0 (1 + gamma1) = {a_sq:.6g} <= 0 (gamma1 = {gamma1:.6g}): "
                        "the second-order period does not exist", A0=A0, h0=h0, gamma1=gamma1)
    second = {1: A2, 3: gamma1 * K13, 2 * n + 1: gamma1 * K1n, 5: K25, 2 * n + 3: K2n3, 4 * n + 1: K24n}
    X2_at_1 = sum(second.values())
    size1, size2 = float(np.max(np.abs(X1_at_1))), float(np.max(np.abs(X2_at_1)))
    if not size2 < size1:
        return _invalid(params, branch, 2, Omega0,
                        f"second-order amplitudes diverge: |X2(1)| = {size2:.6g} is not smaller than "
                        f"|X1(1)| = {size1:.6g}", A0=A0, h0=h0, gamma1=gamma1)
    all_terms = dict(terms)
    for k, c in second.items():
        all_terms[k] = all_terms.get(k, 0.0) + c
    a = math.sqrt(a_sq)
    return FreeSTTT(params=params, branch=branch, order=2, Omega0=Omega0, A0=A0, h0=h0, gamma1=gamma1,
                    a=a, period=4 * a, amplitude=A0 + X1_at_1 + X2_at_1, valid=True, terms=_merge(all_terms),
                    corrections={"X1(1)": X1_at_1, "X2(1)": X2_at_1, "A2": A2})


def _merge(terms: dict) -> dict:
    out = {}
    for k in sorted(terms):
        c = np.array(terms[k], dtype=float)
        c.setflags(write=False)
        out[int(k)] = c
    return out


def _omega_grid(params, branch, count=400):
    """Omega0^2 samples inside the branch, dense near both ends (log-spaced detunings)."""
    lo, hi = branch_interval(params, branch)
    if math.isfinite(hi):
        width = hi - lo
        s = np.concatenate([np.geomspace(1e-13, 0.5, count // 2), 1.0 - np.geomspace(0.5, 1e-13, count // 2)[1:]])
        return lo + s * width
    return lo + np.geomspace(1e-13 * max(lo, 1.0), 1e9 * max(lo, 1.0), count)


def _solve_amplitude(params, branch, amplitude, order):
    from scipy.optimize import brentq

    grid = _omega_grid(params, branch)
    vals = []
    for w in grid:
        s = _solve(params, branch, w, order)
        vals.append(s.amplitude[0] - amplitude if s.valid else math.nan)
    vals = np.array(vals)
    roots = []
    for k in range(len(grid) - 1):
        f0, f1 = vals[k], vals[k + 1]
        if math.isfinite(f0) and math.isfinite(f1) and f0 * f1 <= 0.0:
            if f0 == 0.0:
                roots.append(grid[k])
                continue
            roots.append(brentq(lambda w: _solve(params, branch, w, order).amplitude[0] - amplitude,
                                grid[k], grid[k + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))
    if not roots:
        finite = vals[np.isfinite(vals)] + amplitude
        reach = (f"; valid solutions reach x1hat in [{finite.min():.6g}, {finite.max():.6g}]" if finite.size
                 else "; the series is not valid anywhere on the branch")
        return _invalid(params, branch, order, math.nan,
                        f"no {branch}-phase order-{order} STTT solution has x1hat = {amplitude!r}{reach}")
    sol = _solve(params, branch, roots[0], order)
    if len(roots) > 1:
        object.__setattr__(sol, "corrections", {**sol.corrections, "other_Omega0": [math.sqrt(r) for r in roots[1:]]})
    return sol


def free_sttt(params: DimensionlessParams, branch: str = "in", *, Omega0: float | None = None,
              detuning: float | None = None, amplitude: float | None = None, order: int = 1) -> FreeSTTT:
    """The free STTT solution on ``branch`` ('in' or 'out') at ``order`` (1 or 2).

    Give exactly one of: ``Omega0`` (Omega0^2 = 2/h0), ``detuning`` (Omega0^2 - omega_i^2 of
    the branch's linear mode), or ``amplitude`` (the pendulum amplitude x1hat = X1(tau=1) of
    this order; the order solves for its own Omega0, the lowest one on the branch if several).
    """
    if not isinstance(params, DimensionlessParams):
        raise TypeError(f"`params` must be a DimensionlessParams, got {type(params).__name__}")
    _check_branch(branch)
    order = _check_order(order)
    given = {k: v for k, v in (("Omega0", Omega0), ("detuning", detuning), ("amplitude", amplitude)) if v is not None}
    if len(given) != 1:
        raise ValueError(f"give exactly one of `Omega0`, `detuning`, `amplitude`, got {sorted(given) or 'none'}")
    (name, value), = given.items()
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
        raise ValueError(f"`{name}` must be a finite number, got {value!r}")
    value = float(value)
    if name == "Omega0":
        if not value > 0:
            raise ValueError(f"`Omega0` must be > 0, got {value!r}")
        return _solve(params, branch, value * value, order)
    if name == "detuning":
        wsq = linear_modes(params).omega(branch) ** 2
        return _solve(params, branch, wsq + value, order)
    if not value > 0:
        raise ValueError(f"`amplitude` (the pendulum amplitude x1hat) must be > 0, got {value!r}")
    return _solve_amplitude(params, branch, value, order)


def component_first_order(params: DimensionlessParams, Omega0_sq: float) -> dict:
    """Eqs. (47)-(48) and (42)-(44) component by component (an independent check of the vector code).

    Returns A01, A02, the first-order amplitudes x1hat, x2hat at tau = 1 (eqs. 42-43) and gamma1
    of eq. (44); raises ValueError where (48) has no positive right-hand side.
    """
    lam, mu, nu, n, beta = params.lam, params.mu, params.nu, params.n, params.beta
    w1sq, w2sq = linear_modes(params).omega_sq
    W = Omega0_sq
    rhs = n * lam * (1 - mu) * (W - w1sq) * (W - w2sq) / (W - nu**2)  # eq. (48)
    if not rhs / beta > 0:
        raise ValueError(f"`Omega0_sq` = {Omega0_sq!r}: eq. (48) gives beta A01^(2n-2) = {rhs!r} <= 0 (no real root)")
    A01 = (rhs / beta) ** (1.0 / (2 * n - 2))
    A02 = lam * mu * W / (nu**2 - W) * A01  # eq. (47)
    h0 = 2.0 / W
    d = lam * (1 - mu)
    x1 = (A01 - h0 * (lam * A01 - nu**2 * A02) / d / 6
          - beta * h0 * A01 ** (2 * n - 1) / d / (2 * n * (2 * n + 1)))  # eq. (42), tau = 1
    x2 = (A02 + h0 * (lam * mu * A01 - nu**2 * A02) / (1 - mu) / 6
          + mu * beta * h0 * A01 ** (2 * n - 1) / (1 - mu) / (2 * n * (2 * n + 1)))  # eq. (43), tau = 1
    num = (-beta**2 * h0**2 * (1 - 2 * n) * A01 ** (4 * n - 2) / (8 * d * n**2 * (1 + 2 * n))
           + beta * h0**2 * (3 - 4 * n + 4 * n**2) * (lam * A01 - nu**2 * A02) * A01 ** (2 * n - 1)
           / (12 * d * n * (1 + 2 * n))
           + h0**2 * (lam**2 * mu * A01**2 - 2 * lam * mu * nu**2 * A01 * A02 + nu**4 * A02**2) / (24 * d * mu))
    gamma1 = num / (2 * A01 * A02 + lam * A01**2 + A02**2 / (lam * mu))  # eq. (44)
    return {"A01": A01, "A02": A02, "x1hat": x1, "x2hat": x2, "gamma1": gamma1, "h0": h0}


# ---------------------------------------------------------------- the `sttt` engine
#: how the orbit spec picks a forced root (beside an integer index)
ROOT_CHOICES = ("largest", "smallest")
#: where the other engines of an orbit scenario start: the series' state or the exact orbit's
START_CHOICES = ("sttt", "exact")
ORBIT_SPEC_KEYS = ("branch", "order", "detuning", "amplitude", "Omega0", "root", "start")

_COVERED = ("the STTT engine covers no excitation (the free series, for unforced runs only), one lateral "
            "saw-tooth `sawtooth(axis=x, p0=..., a=...)` (eq. 61: sloshval.forced.lateral_sttt with "
            "Omega0 = sqrt(2)/a) and one vertical cosine `harmonic(axis=y, amplitude=p0, omega=pi/a, phase=0)` "
            "(eq. 52: sloshval.forced.parametric_sttt with Omega0 = sqrt(2) omega/pi), on undamped parameters")


def _not_covered(excitation, why: str) -> ValueError:
    desc = excitation.describe() if hasattr(excitation, "describe") else repr(excitation)
    return ValueError(f"`excitation` {desc} is not covered: {why}; {_COVERED}")


def forced_route(excitation):
    """What the STTT theory makes of ``excitation``: None (free) or (kind, p0, Omega0).

    * None, 'none' or a sum of `none` terms: free (None);
    * `sawtooth` on axis "x" (p0, a): ("lateral", p0, sqrt(2)/a), eq. (61) with a^2 = h0;
    * `harmonic` on axis "y" with phase 0 (amplitude p0, omega): ("parametric", p0,
      sqrt(2) omega/pi), eq. (52) f_y = p0 cos(pi t_bar/a) with a = pi/omega.

    Anything else (a sum of two forcings, the other axis, another kind, a phase, omega = 0,
    an object that is not an Excitation) raises ValueError naming what is covered.
    """
    from .excitation import Excitation, Harmonic, NoExcitation, Sawtooth

    if excitation is None or (isinstance(excitation, str) and excitation == "none"):
        return None
    if not isinstance(excitation, Excitation):
        raise _not_covered(excitation, f"it is a {type(excitation).__name__}, not a sloshval Excitation")
    terms = [t for t in excitation.terms() if not isinstance(t, NoExcitation)]
    if not terms:
        return None
    if len(terms) > 1:
        raise _not_covered(excitation, f"it adds {len(terms)} forcings and the forced series covers a single one")
    (term,) = terms
    if isinstance(term, Sawtooth):
        if term.axis != "x":
            raise _not_covered(excitation, "a vertical saw-tooth has no STTT theory (the saw-tooth load of "
                                           "section 3.5 is lateral)")
        return "lateral", float(term.p0), math.sqrt(2.0) / float(term.a)
    if isinstance(term, Harmonic):
        if term.axis != "y":
            raise _not_covered(excitation, "a lateral cosine has no STTT theory (the lateral load of section 3.5 "
                                           "is the saw-tooth p0 tau(t_bar/a))")
        if term.phase != 0.0:
            raise _not_covered(excitation, f"eq. (52) is p0 cos(pi t_bar/a) with phase 0, got phase={term.phase!r} "
                                           "(for a phase of pi give a negative amplitude)")
        if not term.omega > 0.0:
            raise _not_covered(excitation, f"omega={term.omega!r}: a constant vertical force is not the "
                                           "parametric drive of eq. (52)")
        return "parametric", float(term.amplitude), math.sqrt(2.0) * float(term.omega) / math.pi
    raise _not_covered(excitation, f"kind `{term.kind}` has no STTT theory")


def _check_spec(orbit_spec) -> dict:
    if not isinstance(orbit_spec, dict):
        raise ValueError(f"`orbit_spec` must be a dict like {{'branch': 'in', 'detuning': 0.001}}, got {orbit_spec!r}")
    unknown = sorted(set(orbit_spec) - set(ORBIT_SPEC_KEYS))
    if unknown:
        raise ValueError(f"`orbit_spec` has unknown keys {unknown}; allowed: {sorted(ORBIT_SPEC_KEYS)}")
    if "branch" not in orbit_spec:
        raise ValueError(f"`orbit_spec` needs a 'branch' ('in' or 'out'), got {orbit_spec!r}")
    start = orbit_spec.get("start", "sttt")
    if start not in START_CHOICES:
        raise ValueError(f"`orbit_spec['start']` must be 'sttt' (the series' state at t_bar = 0) or 'exact' (the "
                         f"exact periodic orbit found from it), got {start!r}")
    return orbit_spec


def _root_branch(root) -> str:
    """'in' when A02/A01 > 0, 'out' when < 0 (ERRATA 8); None-like '0' when A02 = 0."""
    s = root.A01 * root.A02
    return "in" if s > 0.0 else ("out" if s < 0.0 else "0")


def _root_list(roots) -> str:
    return "; ".join(f"[{i}] A0 = ({r.A01:.6g}, {r.A02:.6g}) {_root_branch(r)}-phase" for i, r in enumerate(roots))


def _select_root(sttt, spec: dict):
    """The root the spec picks: by branch (sign of A02/A01), then ``root``.

    The branch's roots are ordered by A01 ascending; ``root`` is "largest" or "smallest"
    (by |A01|) or an index into that order. ``root`` may be left out only when the branch
    has a single root; a tie in |A01| (the parametric pair +-A0) needs an index.
    """
    branch = _check_branch(spec["branch"])
    where = f"{sttt.kind} STTT at p0={sttt.p0!r}, Omega0={sttt.Omega0!r}"
    every = sorted(sttt.roots, key=lambda r: r.A01)
    roots = [r for r in every if _root_branch(r) == branch]
    if not roots:
        found = f"its roots are: {_root_list(every)}" if every else f"it has no nontrivial real root ({sttt.reason})"
        raise ValueError(f"`orbit_spec['branch']` = {branch!r}: the {where} has no {branch}-phase root "
                         f"(in-phase: A02/A01 > 0, out-of-phase: A02/A01 < 0, ERRATA 8); {found}")
    listing = (f"the {branch}-phase roots of the {where}, A01 ascending: {_root_list(roots)}; choose one with "
               f"'root': 'largest' | 'smallest' (by |A01|) or an index")
    if "root" not in spec:
        if len(roots) == 1:
            return roots[0], 0
        raise ValueError(f"`orbit_spec` needs 'root': {listing}")
    choice = spec["root"]
    if isinstance(choice, str) and choice in ROOT_CHOICES:
        size = [abs(r.A01) for r in roots]
        k = int(np.argmax(size) if choice == "largest" else np.argmin(size))
        ties = [i for i, s in enumerate(size) if i != k and abs(s - size[k]) <= 1e-9 * size[k]]
        if ties:
            raise ValueError(f"`orbit_spec['root']` = {choice!r} is ambiguous: roots {[k] + ties} have the same "
                             f"|A01| = {size[k]:.6g}; {listing}")
        return roots[k], k
    if isinstance(choice, bool) or not isinstance(choice, (int, np.integer)) or not 0 <= choice < len(roots):
        raise ValueError(f"`orbit_spec['root']` must be 'largest', 'smallest' or an index 0..{len(roots) - 1}, "
                         f"got {choice!r}; {listing}")
    return roots[int(choice)], int(choice)


def _pick(params, spec: dict, excitation):
    """(ForcedSTTT, chosen root, its index, kind) for a forcing ``excitation``."""
    from . import forced

    spec = _check_spec(spec)
    route = forced_route(excitation)
    if route is None:
        raise ValueError("`excitation` is none: a forced root needs a forcing (use free_sttt for the free series)")
    kind, p0, W = route
    for key in ("detuning", "amplitude"):
        if key in spec:
            raise ValueError(f"`orbit_spec['{key}']` = {spec[key]!r} does not apply to a forced response: the "
                             f"{kind} forcing fixes Omega0 = {W!r}; choose the root with 'branch' and 'root'")
    if "Omega0" in spec and not abs(float(spec["Omega0"]) - W) <= 1e-12 * W:
        raise ValueError(f"`orbit_spec['Omega0']` = {spec['Omega0']!r} disagrees with the forcing, whose quarter "
                         f"period a gives Omega0 = sqrt(2)/a = {W!r}")
    if spec.get("order", 1) != 1:
        raise ValueError(f"`orbit_spec['order']` = {spec['order']!r}: the forced STTT series (sections 3.4-3.5) "
                         f"is first order only; give order = 1 or leave it out")
    sttt = (forced.lateral_sttt if kind == "lateral" else forced.parametric_sttt)(params, p0, W)
    root, index = _select_root(sttt, spec)
    return sttt, root, index, kind


def forced_root(params: DimensionlessParams, orbit_spec: dict, excitation):
    """The ForcedRoot that ``orbit_spec`` picks for the forcing ``excitation``.

    The excitation fixes kind, p0 and Omega0 (``forced_route``); the spec keeps 'branch',
    'root' (see ``_select_root``), optionally 'Omega0' (must equal the forcing's, 1e-12
    relative), 'order' (only 1: the forced series is first order) and 'start'; 'detuning'
    and 'amplitude' are refused (the forcing fixes Omega0).
    """
    return _pick(params, orbit_spec, excitation)[1]


def _forced_trajectory(params, spec, excitation, t_end, dt_out) -> Trajectory:
    _, root, index, kind = _pick(params, spec, excitation)
    if params.delta1 != 0.0 or params.delta2 != 0.0:
        raise ValueError(f"`params` carry damping (delta1={params.delta1!r}, delta2={params.delta2!r}) and the forced "
                         f"STTT series is undamped theory; {_COVERED}. Damped forced responses: "
                         f"sloshval.forced.forced_orbit (general periodic shooting)")
    if not root.valid:
        raise ValueError(f"the {kind} STTT root A0 = ({root.A01:.6g}, {root.A02:.6g}) is not meaningful: {root.reason}")
    tr = root.trajectory(t_end, dt_out)
    return tr.replace(excitation=excitation,
                      message=f"forced STTT order 1, {kind}, {spec['branch']}-phase root {index}",
                      meta={**tr.meta, "kind": kind, "p0": root.p0, "branch": spec["branch"], "root": index,
                            "a": root.a})


def sttt_trajectory(params: DimensionlessParams, orbit_spec: dict, t_end: float, dt_out: float,
                    excitation=None) -> Trajectory:
    """An STTT time history for ``sloshval run --engine sttt``.

    Free (``excitation`` None or none): ``orbit_spec`` = {"branch": "in"|"out", and one of
    "detuning", "amplitude", "Omega0"; optional "order" (1 or 2, default 2)}.

    Forced (``forced_route``): a lateral saw-tooth sawtooth(axis=x, p0, a) goes to
    ``forced.lateral_sttt(params, p0, sqrt(2)/a)``, a vertical cosine harmonic(axis=y,
    amplitude=p0, omega, phase=0) to ``forced.parametric_sttt(params, p0, sqrt(2) omega/pi)``
    (eq. 52 with a = pi/omega). The spec picks one root: "branch" by the sign of A02/A01
    (ERRATA 8: in-phase > 0, out-of-phase < 0), then "root": "largest" | "smallest" (by
    |A01|) or an index into the branch's roots ordered by A01 ascending; it may be left out
    only when the branch has one root. The series is first order and undamped: damped
    parameters, "order" 2, "detuning" and "amplitude" are refused. Any other excitation is
    refused with a message that names what is covered.

    "start" ("sttt" | "exact") is for the other engines (``orbit_initial_state``); the series
    itself ignores it.
    """
    spec = _check_spec(orbit_spec)
    if forced_route(excitation) is not None:
        return _forced_trajectory(params, spec, excitation, t_end, dt_out)
    if "root" in spec:
        raise ValueError(f"`orbit_spec['root']` = {spec['root']!r} chooses among forced roots; the free series has one "
                         f"solution per branch and Omega0 (leave 'root' out)")
    free = {k: spec[k] for k in ("detuning", "amplitude", "Omega0") if k in spec}
    sol = free_sttt(params, spec["branch"], order=spec.get("order", 2), **free)
    return sol.trajectory(t_end, dt_out)


def orbit_initial_state(params: DimensionlessParams, orbit_spec: dict, excitation=None):
    """(x0, v0) at t_bar = 0 of the orbit ``orbit_spec`` names, for the engines that integrate.

    "start" = "sttt" (default): the series' own state, the first sample of ``sttt_trajectory``
    (forced: of the chosen root; with damping the undamped root still gives the state).
    "start" = "exact": the exact periodic orbit found from the series. Free: the orbit of
    ``periodic.free_orbit`` whose x1(T/4) equals the series' x1hat (as ``sloshval nnm``).
    Forced: ``forced.forced_orbit`` started from the chosen root (undamped: odd orbit by
    quarter-period shooting; damped: general periodic shooting y(4a) = y(0)); refused when
    shooting lands on the orbit of another root.
    """
    spec = _check_spec(orbit_spec)
    start = spec.get("start", "sttt")

    def pair(v):
        return (float(v[0]), float(v[1]))

    if forced_route(excitation) is None:
        traj = sttt_trajectory(params, spec, t_end=1.0, dt_out=1.0, excitation=None)  # checks the spec
        if start == "sttt":
            return pair(traj.x[0]), pair(traj.v[0])
        from .periodic import free_orbit

        sol = free_sttt(params, spec["branch"], order=spec.get("order", 2),
                        **{k: spec[k] for k in ("detuning", "amplitude", "Omega0") if k in spec})
        orbit = free_orbit(params, spec["branch"], amplitude=float(sol.amplitude[0]), stability=False)
        return pair(orbit.x0), pair(orbit.v0)
    sttt, root, index, kind = _pick(params, spec, excitation)
    if start == "sttt":
        s = root.trajectory(1.0, 1.0).state[0]
        return pair(s[:2]), pair(s[2:])
    from .forced import forced_orbit
    from .trajectory import EngineError

    # the wall law makes the shooting map steep: Newton from one root can converge onto another
    undamped = params.replace(delta1=0.0, delta2=0.0)
    orbit = forced_orbit(undamped, kind, root.p0, root.Omega0, guess=root, stability=False)
    if undamped != params:
        # damped: general shooting y(4a) = y(0) from the undamped orbit of the same root
        y0 = np.concatenate([orbit.x0, orbit.v0])
        try:
            orbit = forced_orbit(params, kind, root.p0, root.Omega0, guess=y0, stability=False, max_iter=20)
        except EngineError as exc:
            raise EngineError(f"orbit start 'exact': no damped periodic orbit (delta1={params.delta1!r}, "
                              f"delta2={params.delta2!r}) found from the undamped orbit of the {kind} root "
                              f"A0 = ({root.A01:.6g}, {root.A02:.6g}): {exc}; the damping may leave no response "
                              f"of this amplitude (use start = 'sttt')") from None
    nearest = min(sttt.roots, key=lambda r: min(np.linalg.norm(orbit.amplitude - r.A0),
                                                np.linalg.norm(orbit.amplitude - r.amplitude)))
    if not np.array_equal(nearest.A0, root.A0):
        raise EngineError(f"orbit start 'exact': shooting from the {kind} root A0 = ({root.A01:.6g}, {root.A02:.6g}) "
                          f"landed on the orbit of the root A0 = ({nearest.A01:.6g}, {nearest.A02:.6g}) "
                          f"(x(a) = {orbit.amplitude.tolist()}); use start = 'sttt'")
    return pair(orbit.x0), pair(orbit.v0)

