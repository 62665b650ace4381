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
         K2,4n+1 = -beta h0/(4n(4n+1)) B^-1 N'(A0) K1,2n+1          (docs/errata.md item 6)
    A2 = gamma1 A0 - 5 K25 - (2n+3) K2,2n+3 - (4n+1) K2,4n+1          (39)
    A0^T B A2 = 0  ->  gamma1                                          (40)-(41)

The series uses only B, K, N and N' of eq. (15): it integrates nothing. The first-order
solution is X0 + X1 with a^2 = h0; the second order adds X2 and a^2 = h0 (1 + gamma1). The
amplitude is X(tau = 1) (the pendulum and tank amplitudes, eqs. 42-43 at tau = 1).

Branches (docs/errata.md item 8): in-phase omega1 < Omega0 < nu (A02/A01 > 0); out-of-phase
Omega0 > omega2 (A02/A01 < 0). Elsewhere eq. (48) has no real root.

Where the series stops being meaningful it says so (``valid=False`` with a ``reason``)
instead of returning numbers: no root of (48) at that Omega0, a^2 <= 0 at second order, or a
second-order correction X2(1) not smaller than the first-order one X1(1) (the successive
approximations do not decrease).

``component_first_order`` restates eqs. (42)-(44), (47)-(48) component by component as an
independent check of the vector code.

The ``sttt`` engine (the series as a time history, orbit starts) is ``sloshval.engines.sttt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from sloshval.core.checks import finite
from sloshval.core.errors import InputError
from sloshval.inputs.orbit import BRANCHES, DEFAULT_ORDER
from sloshval.model.equations import jacobian_N, matrix_B, matrix_K, vector_N
from sloshval.model.modes import linear_modes
from sloshval.model.params import DimensionlessParams
from sloshval.model.sawtooth import e as sawtooth_e
from sloshval.model.sawtooth import tau as sawtooth_tau
from sloshval.model.trajectory import Trajectory, output_grid

__all__ = ["FreeSTTT", "free_sttt", "component_first_order", "branch_interval", "first_order_A0"]



def _check_branch(branch) -> str:
    if branch not in BRANCHES:
        raise InputError(f"`branch` must be 'in' (in-phase, omega1 < Omega0 < nu) or 'out' "
                         f"(out-of-phase, Omega0 > omega2), got {branch!r}")
    return branch


def _check_order(order) -> int:
    if isinstance(order, bool) or order not in (1, 2):
        raise InputError(f"`order` must be 1 or 2 (first or second STTT approximation), got {order!r}")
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
            raise InputError(f"the STTT series ({self.branch}-phase, order {self.order}) is not meaningful here: "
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
        return Trajectory(t=t, x=x, v=v, source="sttt", params=self.params,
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
              detuning: float | None = None, amplitude: float | None = None, order: int = DEFAULT_ORDER) -> FreeSTTT:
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
        raise InputError(f"give exactly one of `Omega0`, `detuning`, `amplitude`, got {sorted(given) or 'none'}")
    (name, value), = given.items()
    value = finite(f"`{name}`", value)
    if name == "Omega0":
        if not value > 0:
            raise InputError(f"`Omega0` must be > 0, got {value!r}")
        return _solve(params, branch, value * value, order)
    if name == "detuning":
        wsq = linear_modes(params).omega(branch) ** 2
        return _solve(params, branch, wsq + value, order)
    if not value > 0:
        raise InputError(f"`amplitude` (the pendulum amplitude x1hat) must be > 0, got {value!r}")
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
        raise InputError(f"`Omega0_sq` = {Omega0_sq!r}: eq. (48) gives beta A01^(2n-2) = {rhs!r} <= 0 (no real root)")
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
