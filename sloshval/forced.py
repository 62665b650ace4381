"""Forced responses: the STTT series under parametric and lateral loading (paper 3.4-3.5)
and the exact forced periodic orbits by shooting, with Floquet stability and continuation.

Forcing (the paper's convention): W = Omega0 is the STTT frequency parameter, Omega0^2 = 2/h0,
not the drive frequency. It fixes the first-order quarter period a = sqrt(2)/Omega0 (a^2 = h0),
and through a the forcing:

* lateral (eq. 61):    f_x = p0 tau(t_bar/a), period 4a; the response has period 4a;
* parametric (eq. 52): f_y = p0 cos(pi t_bar/a), period 2a; the response has period 4a.

STTT, first order (X = X0 + X1, X0 = A0 tau, a^2 = h0 known), with q = (lam, 1/mu) and
P^ = diag(-lam, 1/mu):

    lateral (ERRATA 10-11):  X1 = K13 tau^3 + K1,2n+1 tau^(2n+1) + h0 p0 B^-1 q tau^3/6
                             (K - Omega0^2 B) A0 + beta/n N(A0) = p0 q                 (64)
                             A02 = (lam mu Omega0^2 A01 + lam p0)/(nu^2 - Omega0^2)    (65)
                             beta A01^(2n-1) = n c1 A01 - n c0                         (66)
    parametric:              X1 = K13 tau^3 + K1,2n+1 tau^(2n+1) - h0 p0 I(tau) B^-1 P^ A0
                             I(tau) = int_0^tau (tau - z) z cos(pi z) dz
                                    = -tau (1 + cos pi tau)/pi^2 + 2 sin(pi tau)/pi^3   (55)
                             (K + p P^ - Omega0^2 B) A0 + beta/n N(A0) = 0,  p = -4 p0/pi^2   (56)
                             beta A01^(2n-2) = n lam (1 - mu) (W2 - wp1^2)(W2 - wp2^2)/(W2 - nu^2 - lam p)  (60)

with K13 = -h0/6 B^-1 K A0, K1,2n+1 = -h0 beta/(2n(2n+1)) B^-1 N(A0) as in the free series.
omega_p1^2 <= omega_p2^2 are the roots of det(K + p P^ - s B) = 0 (ERRATA 9: the printed
closed form is singular at lam = 1; both roots are reported, even a negative one, which
means that branch does not exist). The series is undamped theory; it integrates nothing.

Exact orbits. The undamped forced systems are odd in x with odd (lateral) or even
(parametric) forcing, and both forcings are symmetric about t_bar = a. An odd response
symmetric about a starts at x = 0 and comes to rest at t_bar = a:

    x(0) = 0, x'(0) = v0,   x'(a) = 0        (two equations for v0)

and then has period 4a. With damping the response is neither odd nor reversible: general
periodic shooting over the response period, y(4a) = y(0) (four equations for y(0)).
Newton uses the variational equations of Eq14's own right-hand side and Jacobian. Floquet
multipliers come from the monodromy over the response period 4a (no trivial pair: the
system is not autonomous).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .continuation import continue_branch
from .equations import Eq14, matrix_B, matrix_K, vector_N
from .excitation import Harmonic, Sawtooth
from .floquet import FloquetResult, floquet, monodromy
from .params import DimensionlessParams
from .sawtooth import e as saw_e
from .sawtooth import tau as saw_tau
from .trajectory import EngineError, Trajectory, output_grid

__all__ = [
    "KINDS", "quarter_period", "forcing", "forcing_period", "forcing_omega", "parametric_p",
    "omega_p_sq", "omega_p_sq_paper",
    "ForcedRoot", "ForcedSTTT", "lateral_sttt", "parametric_sttt", "forced_sttt",
    "ForcedOrbit", "forced_orbit", "ForcedCurve", "forced_response_curve", "SHOOT_RTOL",
]

KINDS = ("lateral", "parametric")
SHOOT_RTOL = 1e-11  #: relative tolerance of the shooting integrations (DOP853)


# ---------------------------------------------------------------- checks and forcing
def _check_kind(kind) -> str:
    if kind not in KINDS:
        raise ValueError(f"`kind` must be 'lateral' (f_x = p0 tau(t/a)) or 'parametric' (f_y = p0 cos(pi t/a)), "
                         f"got {kind!r}")
    return kind


def _check_params(params) -> DimensionlessParams:
    if not isinstance(params, DimensionlessParams):
        raise TypeError(f"`params` must be a DimensionlessParams, got {type(params).__name__}")
    return params


def _check_omega0(Omega0) -> float:
    if isinstance(Omega0, bool):
        raise ValueError(f"`Omega0` must be a finite number > 0 (Omega0^2 = 2/h0), got {Omega0!r}")
    try:
        W = float(Omega0)
    except (TypeError, ValueError):
        raise ValueError(f"`Omega0` must be a finite number > 0 (Omega0^2 = 2/h0), got {Omega0!r}") from None
    if not (math.isfinite(W) and W > 0.0):
        raise ValueError(f"`Omega0` must be a finite number > 0 (Omega0^2 = 2/h0), got {Omega0!r}")
    return W


def _check_p0(p0) -> float:
    if isinstance(p0, bool):
        raise ValueError(f"`p0` must be a finite number (the forcing amplitude), got {p0!r}")
    try:
        v = float(p0)
    except (TypeError, ValueError):
        raise ValueError(f"`p0` must be a finite number (the forcing amplitude), got {p0!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"`p0` must be a finite number (the forcing amplitude), got {p0!r}")
    return v


def quarter_period(Omega0: float) -> float:
    """a = sqrt(2)/Omega0: the first-order quarter period (a^2 = h0 = 2/Omega0^2)."""
    return math.sqrt(2.0) / _check_omega0(Omega0)


def forcing(kind: str, p0: float, Omega0: float):
    """The excitation of ``kind`` fixed by Omega0: Sawtooth('x', p0, a) or Harmonic('y', p0, pi/a)."""
    _check_kind(kind)
    p0 = _check_p0(p0)
    a = quarter_period(Omega0)
    if kind == "lateral":
        return Sawtooth(axis="x", p0=p0, a=a)
    return Harmonic(axis="y", amplitude=p0, omega=math.pi / a)


def forcing_period(kind: str, Omega0: float) -> float:
    """4a (lateral) or 2a (parametric)."""
    a = quarter_period(Omega0)
    return 4.0 * a if _check_kind(kind) == "lateral" else 2.0 * a


def forcing_omega(kind: str, Omega0: float) -> float:
    """Angular frequency of the forcing per unit t_bar: 2 pi / forcing_period."""
    return 2.0 * math.pi / forcing_period(kind, Omega0)


def parametric_p(p0: float) -> float:
    """p = 2 int_0^1 f_y(a z) z dz for f_y = p0 cos(pi t/a): -4 p0/pi^2."""
    return -4.0 * _check_p0(p0) / math.pi**2


def _Phat(params: DimensionlessParams) -> np.ndarray:
    return np.diag([-params.lam, 1.0 / params.mu])


def omega_p_sq(params: DimensionlessParams, p: float) -> tuple[float, float]:
    """Roots s1 <= s2 of det(K + p P^ - s B) = 0 (ERRATA 9), both returned even when negative.

    The determinant is the quadratic det(B) s^2 - c1 s + det(K + p P^) with det B = 1/mu - 1 > 0.
    """
    _check_params(params)
    B = matrix_B(params)
    Kp = matrix_K(params) + p * _Phat(params)
    c2 = float(np.linalg.det(B))
    c1 = float(Kp[0, 0] * B[1, 1] + Kp[1, 1] * B[0, 0] - 2.0 * Kp[0, 1] * B[0, 1])
    c0 = float(np.linalg.det(Kp))
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        raise ValueError(f"det(K + p P - s B) = 0 has complex roots (discriminant {disc!r}) for p={p!r}")
    r = math.sqrt(disc)
    # stable pair: the larger-magnitude root from the sum, the other from the product
    big = (c1 + math.copysign(r, c1)) / (2.0 * c2)
    small = c0 / (c2 * big) if big != 0.0 else 0.0
    return tuple(sorted((small, big)))


def omega_p_sq_paper(params: DimensionlessParams, p: float) -> tuple[float, float]:
    """The paper's closed form after eq. (60), rewritten regular at lam = 1.

    The printed term p (1-lam)/(1-mu) * (nu^2-lam)/(1-lam) is p (nu^2-lam)/(1-mu): with it
    the formula has no singularity. An independent check of ``omega_p_sq``.
    """
    _check_params(params)
    from .modes import frequency_squares

    lam, mu, nu = params.lam, params.mu, params.nu
    w1, w2 = frequency_squares(nu, mu)
    S = 0.5 * (w1 + w2)
    D = 0.5 * (w1 - w2)
    g = (1.0 - lam) / (1.0 - mu)
    rad = D * D - p * g * S + p * (nu * nu - lam) / (1.0 - mu) + 0.25 * p * p * ((1 + lam) ** 2 - 4 * lam * mu) / (1 - mu) ** 2
    if rad < 0.0:
        raise ValueError(f"the closed form of omega_p has a negative radicand {rad!r} for p={p!r}")
    c = S - 0.5 * p * g
    return c - math.sqrt(rad), c + math.sqrt(rad)


# ---------------------------------------------------------------- STTT
def _I_par(t):
    """I(tau) = int_0^tau (tau - z) z cos(pi z) dz and its derivative int_0^tau z cos(pi z) dz."""
    t = np.asarray(t, dtype=float)
    pi = math.pi
    I = -t * (1.0 + np.cos(pi * t)) / pi**2 + 2.0 * np.sin(pi * t) / pi**3
    dI = t * np.sin(pi * t) / pi + (np.cos(pi * t) - 1.0) / pi**2
    return I, dI


@dataclass(frozen=True)
class ForcedRoot:
    """One real root A0 of the forced nonlinear eigenvector problem, with its first-order series.

    amplitude: X0(1) + X1(1) = [x1hat, x2hat], the response at t_bar = a; valid: the series
    means something there (the first-order correction is smaller than the generating term);
    reason: why not, when it does not.
    """

    kind: str
    params: DimensionlessParams
    p0: float
    Omega0: float
    A0: np.ndarray
    amplitude: np.ndarray
    valid: bool = True
    reason: str | None = None
    coefficients: dict = field(default_factory=dict, repr=False)

    @property
    def A01(self) -> float:
        return float(self.A0[0])

    @property
    def A02(self) -> float:
        return float(self.A0[1])

    @property
    def a(self) -> float:
        return quarter_period(self.Omega0)

    def X(self, tau) -> np.ndarray:
        """X0 + X1 at tau (array (..., 2))."""
        t = np.asarray(tau, dtype=float)[..., None]
        c = self.coefficients
        out = self.A0 * t + c["K13"] * t**3 + c["K1n"] * t ** (2 * self.params.n + 1)
        if self.kind == "lateral":
            out = out + c["F3"] * t**3
        else:
            I, _ = _I_par(t)
            out = out + c["FP"] * I
        return out

    def dX(self, tau) -> np.ndarray:
        t = np.asarray(tau, dtype=float)[..., None]
        c = self.coefficients
        n = self.params.n
        out = self.A0 + 3 * c["K13"] * t**2 + (2 * n + 1) * c["K1n"] * t ** (2 * n)
        if self.kind == "lateral":
            out = out + 3 * c["F3"] * t**2
        else:
            _, dI = _I_par(t)
            out = out + c["FP"] * dI
        return out

    def trajectory(self, t_end: float, dt_out: float) -> Trajectory:
        """x(t) = X(tau(t/a)), x'(t) = X'(tau) e(t/a)/a, source "sttt"."""
        t = output_grid(t_end, dt_out)
        a = self.a
        x = self.X(saw_tau(t / a))
        v = self.dX(saw_tau(t / a)) * (np.asarray(saw_e(t / a))[:, None] / a)
        return Trajectory(t=t, x=x, v=v, source="sttt", params=self.params,
                          excitation=forcing(self.kind, self.p0, self.Omega0),
                          meta={"order": 1, "A0": self.A0.tolist(), "Omega0": self.Omega0})

    def as_dict(self) -> dict:
        return {"A01": self.A01, "A02": self.A02, "amplitude": self.amplitude.tolist(), "valid": self.valid,
                "reason": self.reason}


@dataclass(frozen=True)
class ForcedSTTT:
    """The STTT answer at one (kind, p0, Omega0): every nontrivial real root.

    Iterating or indexing it goes over ``roots``. ``omega_p_sq`` (parametric only) holds both
    roots of the determinant; ``valid``/``reason`` say whether there is any root at all;
    ``note`` states that the theory is undamped when the parameters carry damping.
    """

    kind: str
    params: DimensionlessParams
    p0: float
    Omega0: float
    roots: tuple
    valid: bool
    reason: str | None = None
    omega_p_sq: tuple | None = None
    p: float | None = None
    note: str | None = None

    def __iter__(self):
        return iter(self.roots)

    def __len__(self) -> int:
        return len(self.roots)

    def __getitem__(self, i) -> ForcedRoot:
        return self.roots[i]

    @property
    def branch_exists(self) -> tuple | None:
        """(branch 1 exists, branch 2 exists) from the signs of omega_p^2 (parametric)."""
        if self.omega_p_sq is None:
            return None
        return tuple(bool(s > 0.0) for s in self.omega_p_sq)

    def as_dict(self) -> dict:
        out = {"kind": self.kind, "p0": self.p0, "Omega0": self.Omega0, "valid": self.valid, "reason": self.reason,
               "roots": [r.as_dict() for r in self.roots]}
        if self.omega_p_sq is not None:
            out["omega_p_sq"] = list(self.omega_p_sq)
            out["p"] = self.p
            out["branch_exists"] = list(self.branch_exists)
        if self.note:
            out["note"] = self.note
        return out


def _damping_note(params) -> str | None:
    if params.delta1 != 0.0 or params.delta2 != 0.0:
        return (f"the STTT theory is undamped: delta1={params.delta1!r}, delta2={params.delta2!r} are ignored by "
                f"the series; the exact response comes from general periodic shooting")
    return None


def _make_root(kind, params, p0, Omega0, A0) -> ForcedRoot:
    B = matrix_B(params)
    Binv = np.linalg.inv(B)
    K = matrix_K(params)
    n = params.n
    h0 = 2.0 / Omega0**2
    K13 = -h0 / 6.0 * Binv @ K @ A0
    K1n = -h0 * params.beta / (2 * n * (2 * n + 1)) * Binv @ vector_N(params, A0)
    coeffs = {"K13": K13, "K1n": K1n, "h0": h0}
    if kind == "lateral":
        coeffs["F3"] = h0 * p0 / 6.0 * Binv @ np.array([params.lam, 1.0 / params.mu])
        X1 = K13 + K1n + coeffs["F3"]
    else:
        coeffs["FP"] = -h0 * p0 * Binv @ _Phat(params) @ A0
        X1 = K13 + K1n + coeffs["FP"] * float(_I_par(1.0)[0])
    amp = A0 + X1
    ratio = float(np.linalg.norm(X1) / np.linalg.norm(A0))
    valid, reason = True, None
    if not ratio < 1.0:
        valid, reason = False, (f"the first-order correction |X1(1)| = {np.linalg.norm(X1):.3g} is not smaller than "
                                f"the generating term |A0| = {np.linalg.norm(A0):.3g}: the series does not decrease")
    coeffs["correction_ratio"] = ratio
    A0 = np.array(A0, dtype=float)
    A0.setflags(write=False)
    amp.setflags(write=False)
    return ForcedRoot(kind=kind, params=params, p0=p0, Omega0=Omega0, A0=A0, amplitude=amp, valid=valid,
                      reason=reason, coefficients=coeffs)


def _real_roots_trinomial(beta: float, n: int, c1: float, c0: float) -> list[float]:
    """Every real root of g(A) = beta A^(2n-1) - n c1 A + n c0 (eq. 66 times n)."""
    m = 2 * n - 1

    def g(A):
        return beta * A**m - n * c1 * A + n * c0

    if beta == 0.0 or m == 1:
        lin = (beta if m == 1 else 0.0) - n * c1
        if lin == 0.0:
            return []
        return [-n * c0 / lin]
    # Cauchy bound on the roots of beta A^m - n c1 A + n c0
    R = 1.0 + max(abs(n * c1), abs(n * c0)) / beta
    edges = [-R, R]
    if c1 > 0.0:
        Ac = (n * c1 / (m * beta)) ** (1.0 / (m - 1))
        edges = [-R, -Ac, Ac, R]
    roots = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        glo, ghi = g(lo), g(hi)
        if glo == 0.0:
            roots.append(lo)
        elif glo * ghi < 0.0:
            roots.append(brentq(g, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=500))
    if g(edges[-1]) == 0.0:
        roots.append(edges[-1])
    return sorted(set(roots))


def lateral_sttt(params: DimensionlessParams, p0: float, Omega0: float) -> ForcedSTTT:
    """Every real root of the lateral amplitude-frequency relation (64)-(66) at Omega0."""
    params = _check_params(params)
    p0 = _check_p0(p0)
    W = _check_omega0(Omega0)
    W2 = W * W
    lam, mu, nu2, n, beta = params.lam, params.mu, params.nu**2, params.n, params.beta
    note = _damping_note(params)
    A0s = []
    if abs(W2 - nu2) <= 1e-14 * max(1.0, nu2):
        # (65) is singular: its row reads 0 = lam mu W^2 A01 + lam p0, so A01 is fixed and A02 follows from (57)
        A1 = -p0 / (mu * W2)
        A2 = (lam * (1.0 - W2) * A1 + beta / n * A1 ** (2 * n - 1) - p0 * lam) / W2
        A0s.append(np.array([A1, A2]))
    else:
        from .modes import frequency_squares

        w1, w2 = frequency_squares(params.nu, mu)
        c1 = lam * (1.0 - mu) * (W2 - w1) * (W2 - w2) / (W2 - nu2)
        c0 = lam * nu2 * p0 / (W2 - nu2)
        for A1 in _real_roots_trinomial(beta, n, c1, c0):
            if p0 == 0.0 and A1 == 0.0:
                continue  # the rest state: trivial
            A2 = (lam * mu * W2 * A1 + lam * p0) / (nu2 - W2)
            A0s.append(np.array([A1, A2]))
    roots = tuple(_make_root("lateral", params, p0, W, A0) for A0 in A0s)
    if not roots:
        return ForcedSTTT(kind="lateral", params=params, p0=p0, Omega0=W, roots=(), valid=False,
                          reason=f"eq. (66) has no nontrivial real root at Omega0={W!r}", note=note)
    return ForcedSTTT(kind="lateral", params=params, p0=p0, Omega0=W, roots=roots, valid=True, note=note)


def parametric_sttt(params: DimensionlessParams, p0: float, Omega0: float) -> ForcedSTTT:
    """Every nontrivial real root of the parametric relation (56)-(60) at Omega0, with omega_p^2."""
    params = _check_params(params)
    p0 = _check_p0(p0)
    W = _check_omega0(Omega0)
    W2 = W * W
    lam, mu, nu2, n, beta = params.lam, params.mu, params.nu**2, params.n, params.beta
    p = parametric_p(p0)
    s1, s2 = omega_p_sq(params, p)
    note = _damping_note(params)
    missing = [f"omega_p{i + 1}^2 = {s:.6g} <= 0: branch {i + 1} does not exist" for i, s in enumerate((s1, s2))
               if s <= 0.0]
    den = W2 - nu2 - lam * p
    reason = None
    A0s = []
    if beta == 0.0:
        reason = "beta = 0: the problem is linear and its amplitude is indefinite (only at Omega0^2 = omega_p^2)"
    elif abs(den) <= 1e-14 * max(1.0, abs(nu2 + lam * p)):
        reason = f"Omega0^2 = nu^2 + lam p = {nu2 + lam * p:.6g}: eq. (58) forces A01 = 0 (no nontrivial root)"
    else:
        rhs = n * lam * (1.0 - mu) * (W2 - s1) * (W2 - s2) / den
        if n == 1:
            reason = "n = 1: eq. (60) does not involve A01 (linear wall), no amplitude relation"
        elif rhs <= 0.0:
            reason = (f"eq. (60) has no nontrivial real root at Omega0={W!r}: its right side "
                      f"{rhs / beta:.6g} is <= 0")
        else:
            A1 = (rhs / beta) ** (1.0 / (2 * n - 2))
            for s in (1.0, -1.0):
                A01 = s * A1
                A0s.append(np.array([A01, lam * mu * W2 / (nu2 + lam * p - W2) * A01]))
    if missing:
        reason = "; ".join(([reason] if reason else []) + missing)
    roots = tuple(_make_root("parametric", params, p0, W, A0) for A0 in A0s)
    return ForcedSTTT(kind="parametric", params=params, p0=p0, Omega0=W, roots=roots, valid=bool(roots),
                      reason=reason, omega_p_sq=(s1, s2), p=p, note=note)


def forced_sttt(params: DimensionlessParams, kind: str, p0: float, Omega0: float) -> ForcedSTTT:
    return (lateral_sttt if _check_kind(kind) == "lateral" else parametric_sttt)(params, p0, Omega0)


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
        from scipy.integrate import solve_ivp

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


def _odd_residual(params, kind, p0, W, v0, rtol):
    """v(a) and d v(a)/d v0 for the orbit from (0, 0, v0)."""
    eq = Eq14(params, forcing(kind, p0, W))
    a = quarter_period(W)
    yT, Phi = monodromy(eq.rhs, eq.jac, np.array([0.0, 0.0, v0[0], v0[1]]), a, rtol=rtol, atol=rtol * 0.1)
    return yT, Phi


def _general_residual(params, kind, p0, W, y0, rtol):
    eq = Eq14(params, forcing(kind, p0, W))
    T = 4.0 * quarter_period(W)
    yT, Phi = monodromy(eq.rhs, eq.jac, y0, T, rtol=rtol, atol=rtol * 0.1)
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
        raise ValueError(f"`guess` must be a ForcedRoot, v0 = (v1, v2) or y0 = (x1, x2, v1, v2) of finite numbers, "
                         f"got {guess!r}")
    return g


def _shoot(params, kind, p0, W, u, rtol, tol, max_iter):
    """Newton on the shooting residual from u; returns (u, residual, iterations) or raises EngineError."""
    damped = _damped(params)
    res = math.inf
    for it in range(1, max_iter + 1):
        if damped:
            yT, Phi = _general_residual(params, kind, p0, W, u, rtol)
            F = yT - u
            J = Phi - np.eye(4)
        else:
            yT, Phi = _odd_residual(params, kind, p0, W, u, rtol)
            F = yT[2:]
            J = Phi[2:, 2:]
        res = float(np.max(np.abs(F)))
        try:
            du = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            raise EngineError(f"forced orbit ({kind}, Omega0={W!r}): singular shooting Jacobian at u={u!r}") from None
        # damp long Newton steps: the wall law makes the shooting map steep at large amplitude
        scale = max(1.0, float(np.max(np.abs(du))) / (0.5 * max(1.0, float(np.max(np.abs(u))))))
        u = u + du / scale
        if scale == 1.0 and float(np.max(np.abs(du))) <= tol * max(1.0, float(np.max(np.abs(u)))):
            return u, res, it
    raise EngineError(f"forced orbit ({kind}, Omega0={W!r}): Newton did not converge in {max_iter} iterations "
                      f"(residual {res:.3g})")


def _finish(params, kind, p0, W, u, res, it, rtol, stability) -> ForcedOrbit:
    from scipy.integrate import solve_ivp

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
    peak = np.max(np.abs(sol.sol(np.linspace(0.0, 4.0 * a, 2001))[:2]), axis=1)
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
    params = _check_params(params)
    kind = _check_kind(kind)
    p0 = _check_p0(p0)
    W = _check_omega0(Omega0)
    if guess is None:
        sttt = forced_sttt(params, kind, p0, W)
        if not sttt.roots:
            raise ValueError(f"no guess given and the STTT has no root at Omega0={W!r}: {sttt.reason}")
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

    def as_dict(self) -> dict:
        return {"kind": self.kind, "p0": self.p0, "Omega0": self.Omega0.tolist(),
                "amplitude": self.amplitude.tolist(), "peak": self.peak.tolist(), "stable": self.stable.tolist(),
                "max_modulus": self.max_modulus.tolist(), "turning_points": self.turning_points.tolist(),
                "message": self.message, "converged": self.converged}


def forced_response_curve(params: DimensionlessParams, kind: str, p0: float, Omega0_range, start=None,
                          ds: float = 0.02, ds_max: float = 0.1, max_steps: int = 400, rtol: float = 1e-10,
                          stability: bool = True, direction: float = 1.0) -> ForcedCurve:
    """Pseudo-arclength continuation of the exact forced response over Omega0 in ``Omega0_range``.

    The branch starts at ``start`` (a ``ForcedOrbit``, or by default the orbit found by Newton
    from the STTT root of smallest |A01| at the end of the range it leaves from: the low end
    with ``direction`` > 0) and follows u = (shooting unknowns, Omega0) through turning points
    until it leaves the range. Undamped: unknowns v0 with v(a) = 0; damped: y0 with y(4a) = y0.
    """
    params = _check_params(params)
    kind = _check_kind(kind)
    p0 = _check_p0(p0)
    lo, hi = (float(v) for v in Omega0_range)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"`Omega0_range` must be (lo, hi) with 0 < lo < hi, got {Omega0_range!r}")
    damped = _damped(params)
    if start is None:
        W0 = lo if direction > 0 else hi
        sttt = forced_sttt(params, kind, p0, W0)
        if not sttt.roots:
            raise ValueError(f"no `start` given and the STTT has no root at Omega0={W0!r}: {sttt.reason}")
        small = min(sttt.roots, key=lambda r: abs(r.A01))
        # plain Newton from the smallest root: near-linear there, its orbit is the one nearby
        start = forced_orbit(params, kind, p0, W0, guess=np.concatenate([[0.0, 0.0], small.A0 / small.a]),
                             rtol=rtol, stability=False)
    elif not isinstance(start, ForcedOrbit):
        raise ValueError(f"`start` must be a ForcedOrbit or None, got {type(start).__name__}")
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
        from scipy.integrate import solve_ivp

        sol = solve_ivp(eq.rhs, (0.0, 4.0 * a), y0, method="DOP853", rtol=rtol, atol=rtol * 0.1, dense_output=True)
        amps.append(sol.sol(a)[:2])
        peaks.append(np.max(np.abs(sol.sol(np.linspace(0.0, 4.0 * a, 801))[:2]), axis=1))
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
