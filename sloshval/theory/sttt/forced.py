"""The forced STTT series under parametric and lateral loading (paper sections 3.4-3.5).

Forcing convention: ``sloshval.inputs.excitation.paper`` (Omega0 fixes the quarter period a = sqrt(2)/Omega0).

STTT, first order (X = X0 + X1, X0 = A0 tau, a^2 = h0 known), with q = (lam, 1/mu) and
P^ = diag(-lam, 1/mu):

    lateral (docs/errata.md items 10-11):  X1 = K13 tau^3 + K1,2n+1 tau^(2n+1) + h0 p0 B^-1 q tau^3/6
                             (K - Omega0^2 B) A0 + beta/n N(A0) = p0 q                 (64)
                             A02 = (lam mu Omega0^2 A01 + lam p0)/(nu^2 - Omega0^2)    (65)
                             beta A01^(2n-1) = n c1 A01 - n c0                         (66)
    parametric:              X1 = K13 tau^3 + K1,2n+1 tau^(2n+1) - h0 p0 I(tau) B^-1 P^ A0
                             I(tau) = int_0^tau (tau - z) z cos(pi z) dz
                                    = -tau (1 + cos pi tau)/pi^2 + 2 sin(pi tau)/pi^3   (55)
                             (K + p P^ - Omega0^2 B) A0 + beta/n N(A0) = 0,  p = -4 p0/pi^2   (56)
                             beta A01^(2n-2) = n lam (1 - mu) (W2 - wp1^2)(W2 - wp2^2)/(W2 - nu^2 - lam p)  (60)

with K13 = -h0/6 B^-1 K A0, K1,2n+1 = -h0 beta/(2n(2n+1)) B^-1 N(A0) as in the free series.
omega_p1^2 <= omega_p2^2 are the roots of det(K + p P^ - s B) = 0 (docs/errata.md item 9: the printed
closed form is singular at lam = 1; both roots are reported, even a negative one, which
means that branch does not exist). The series is undamped theory; it integrates nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from sloshval.core.errors import InputError
from sloshval.inputs.excitation.paper import (
    check_kind,
    check_omega0,
    check_p0,
    check_params,
    forcing,
    parametric_p,
    quarter_period,
)
from sloshval.model.equations import matrix_B, matrix_K, vector_N
from sloshval.model.modes import frequency_squares
from sloshval.model.params import DimensionlessParams
from sloshval.model.sawtooth import e as saw_e
from sloshval.model.sawtooth import tau as saw_tau
from sloshval.model.trajectory import Trajectory, output_grid

__all__ = ["omega_p_sq", "omega_p_sq_paper", "ForcedRoot", "ForcedSTTT", "lateral_sttt", "parametric_sttt",
           "forced_sttt"]



def _Phat(params: DimensionlessParams) -> np.ndarray:
    return np.diag([-params.lam, 1.0 / params.mu])


def omega_p_sq(params: DimensionlessParams, p: float) -> tuple[float, float]:
    """Roots s1 <= s2 of det(K + p P^ - s B) = 0 (docs/errata.md item 9), both returned even when negative.

    The determinant is the quadratic det(B) s^2 - c1 s + det(K + p P^) with det B = 1/mu - 1 > 0.
    """
    check_params(params)
    B = matrix_B(params)
    Kp = matrix_K(params) + p * _Phat(params)
    c2 = float(np.linalg.det(B))
    c1 = float(Kp[0, 0] * B[1, 1] + Kp[1, 1] * B[0, 0] - 2.0 * Kp[0, 1] * B[0, 1])
    c0 = float(np.linalg.det(Kp))
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        raise InputError(f"det(K + p P - s B) = 0 has complex roots (discriminant {disc!r}) for p={p!r}")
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
    check_params(params)
    lam, mu, nu = params.lam, params.mu, params.nu
    w1, w2 = frequency_squares(nu, mu)
    S = 0.5 * (w1 + w2)
    D = 0.5 * (w1 - w2)
    g = (1.0 - lam) / (1.0 - mu)
    rad = (D * D - p * g * S + p * (nu * nu - lam) / (1.0 - mu)
           + 0.25 * p * p * ((1 + lam) ** 2 - 4 * lam * mu) / (1 - mu) ** 2)
    if rad < 0.0:
        raise InputError(f"the closed form of omega_p has a negative radicand {rad!r} for p={p!r}")
    c = S - 0.5 * p * g
    return c - math.sqrt(rad), c + math.sqrt(rad)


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
    params = check_params(params)
    p0 = check_p0(p0)
    W = check_omega0(Omega0)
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
    params = check_params(params)
    p0 = check_p0(p0)
    W = check_omega0(Omega0)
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
    return (lateral_sttt if check_kind(kind) == "lateral" else parametric_sttt)(params, p0, Omega0)

