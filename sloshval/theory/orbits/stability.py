"""Floquet analysis of periodic orbits: monodromy matrix, multipliers, stability verdict.

For y' = f(t, y) with a T-periodic solution y(t), the monodromy matrix Phi = dy(T)/dy(0)
solves the variational equation Phi' = J(t, y(t)) Phi, Phi(0) = I, integrated here
together with the orbit (scipy ``solve_ivp``, DOP853, tight tolerances). Its
eigenvalues are the Floquet multipliers; the orbit is linearly stable when none lies
outside the unit circle.

The verdict carries a stated margin: a multiplier counts as outside the unit circle
only when |m| > 1 + margin. The margin is derived from the integration itself: the
monodromy is recomputed at looser tolerances (``check_factors`` times ``rtol``) and the
change of the multipliers estimates their error at each tolerance. The margin at the
working tolerance is the change measured between it and the next looser one (an upper
bound of its own error, by the ratio of the tolerances), never below ten times
``rtol`` times ||Phi||. The verdict is then repeated at each looser tolerance, each
with its own margin, and ``robust`` says whether every tolerance gives the same
verdict.

Autonomous conservative systems have a trivial pair of multipliers at 1: one from the
time shift along the orbit, one from the neighbouring orbit of the family (a Jordan
block when the period changes along the family). Such a pair is split by rounding into
1 +- O(sqrt(error)), which would read as a spurious instability. It is removed exactly,
by dividing the characteristic polynomial of Phi by (m - 1)^2, before deciding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import linear_sum_assignment

from sloshval.core.errors import InputError

__all__ = ["monodromy", "multipliers", "remove_trivial_pair", "FloquetResult", "floquet", "decide_stability"]


#: the relative tolerance of every shooting and variational integration (DOP853) of the exact orbits,
#: free (sloshval.theory.orbits.periodic) and forced (sloshval.theory.orbits.forced): Newton converges to about
#: 1e-10 in the
#: residual with it, well below every claim the orbits are held to (1e-6 and looser)
SHOOT_RTOL = 1e-11


def _check_tol(name: str, value) -> float:
    v = float(value)
    if not (math.isfinite(v) and 0.0 < v < 1.0):
        raise InputError(f"`{name}` must be a number in (0, 1), got {value!r}")
    return v


def monodromy(rhs, jac, y0, T: float, rtol: float = 1e-11, atol: float = 1e-12, t0: float = 0.0):
    """Integrate the orbit and its variational equation over one period.

    ``rhs(t, y)`` and ``jac(t, y)`` (the d x d matrix df/dy) define the system; ``y0`` the
    start of the orbit at time ``t0``; ``T`` the period. Returns ``(y(t0 + T), Phi)`` with
    Phi = dy(t0 + T)/dy(t0). Raises ``RuntimeError`` when the integration fails.
    """
    y0 = np.asarray(y0, dtype=float).reshape(-1)
    d = y0.size
    if d == 0 or not np.all(np.isfinite(y0)):
        raise InputError(f"`y0` must be a non-empty vector of finite numbers, got {y0!r}")
    T = float(T)
    if not (math.isfinite(T) and T > 0.0):
        raise InputError(f"`T` (the period) must be a finite number > 0, got {T!r}")
    rtol = _check_tol("rtol", rtol)
    atol = _check_tol("atol", atol)

    def aug(t, z):
        y = z[:d]
        P = z[d:].reshape(d, d)
        out = np.empty_like(z)
        out[:d] = rhs(t, y)
        out[d:] = (np.asarray(jac(t, y), dtype=float) @ P).reshape(-1)
        return out

    z0 = np.concatenate([y0, np.eye(d).reshape(-1)])
    sol = solve_ivp(aug, (t0, t0 + T), z0, method="DOP853", rtol=rtol, atol=atol)
    if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
        raise RuntimeError(f"monodromy: the variational integration failed at t={sol.t[-1]!r}: {sol.message}")
    z = sol.y[:, -1]
    return z[:d].copy(), z[d:].reshape(d, d).copy()


def multipliers(Phi) -> np.ndarray:
    """Eigenvalues of the monodromy matrix, largest modulus first."""
    Phi = np.asarray(Phi, dtype=float)
    if Phi.ndim != 2 or Phi.shape[0] != Phi.shape[1]:
        raise InputError(f"`Phi` must be a square matrix, got shape {Phi.shape}")
    m = np.linalg.eigvals(Phi)
    return m[np.argsort(-np.abs(m), kind="stable")]


def remove_trivial_pair(Phi) -> np.ndarray:
    """The multipliers left after dividing out the trivial pair (m - 1)^2.

    The characteristic polynomial's coefficients are well conditioned even where the
    eigenvalues at 1 form a Jordan block, so the quotient's roots are the nontrivial
    multipliers to the accuracy of Phi itself.
    """
    Phi = np.asarray(Phi, dtype=float)
    d = Phi.shape[0]
    if d < 2:
        raise InputError(f"a trivial pair needs a monodromy of size >= 2, got {Phi.shape}")
    coeffs = np.real(np.poly(Phi))
    quotient, _ = np.polydiv(coeffs, np.array([1.0, -2.0, 1.0]))
    if d == 2:
        return np.array([], dtype=complex)
    m = np.roots(quotient).astype(complex)
    return m[np.argsort(-np.abs(m), kind="stable")]


def _match_change(a: np.ndarray, b: np.ndarray) -> float:
    """max |a_i - b_pi(i)| under the pairing pi that minimises the total distance."""
    if a.size == 0:
        return 0.0
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    return float(np.max(cost[r, c]))


def decide_stability(mults, margin: float) -> bool:
    """Stable iff every multiplier satisfies |m| <= 1 + margin (an empty set is stable)."""
    mults = np.asarray(mults)
    return bool(mults.size == 0 or np.max(np.abs(mults)) <= 1.0 + margin)


@dataclass(frozen=True)
class FloquetResult:
    """Multipliers and stability verdict of a periodic orbit.

    multipliers: all eigenvalues of Phi (largest modulus first); nontrivial: those left
    after removing the trivial pair (equal to ``multipliers`` when none is removed);
    max_modulus: max |m| over ``nontrivial``; margin: the stated margin of the verdict;
    stable: max_modulus <= 1 + margin; verdicts: rtol -> (stable, max_modulus, margin) at
    each tolerance checked; robust: every tolerance gave the same verdict.
    """

    multipliers: np.ndarray
    nontrivial: np.ndarray
    max_modulus: float
    margin: float
    stable: bool
    rtol: float
    trivial_removed: int
    verdicts: dict = field(default_factory=dict)
    robust: bool = True
    y_end: np.ndarray | None = None
    monodromy: np.ndarray | None = None

    def as_pairs(self, which: str = "all") -> list:
        """Multipliers as [[re, im], ...] (JSON friendly); ``which`` is 'all' or 'nontrivial'."""
        m = self.multipliers if which == "all" else self.nontrivial
        return [[float(z.real), float(z.imag)] for z in m]

    def as_dict(self) -> dict:
        return {
            "multipliers": self.as_pairs("all"),
            "nontrivial": self.as_pairs("nontrivial"),
            "max_modulus": self.max_modulus,
            "margin": self.margin,
            "stable": self.stable,
            "rtol": self.rtol,
            "trivial_removed": self.trivial_removed,
            "robust": self.robust,
            "verdicts": {f"{k:.0e}": {"stable": v[0], "max_modulus": v[1], "margin": v[2]}
                         for k, v in self.verdicts.items()},
        }


def floquet(rhs, jac, y0, T: float, rtol: float = 1e-11, atol: float | None = None, t0: float = 0.0,
            autonomous_conservative: bool = False, check_factors=(10.0, 100.0)) -> FloquetResult:
    """Monodromy, multipliers and a stability verdict robust to the integration tolerance.

    ``autonomous_conservative``: remove the trivial pair at 1 before deciding (free,
    undamped orbits). ``check_factors``: the looser tolerances rtol*f at which the
    monodromy is recomputed to measure the multipliers' error (see the module docstring).
    ``atol`` defaults to rtol/10.
    """
    rtol = _check_tol("rtol", rtol)
    atol = rtol / 10.0 if atol is None else _check_tol("atol", atol)
    factors = sorted(float(f) for f in check_factors)
    if not factors or factors[0] <= 1.0:
        raise InputError(f"`check_factors` must be numbers > 1 (looser tolerances), got {check_factors!r}")
    rtols = [rtol] + [rtol * f for f in factors]
    if rtols[-1] >= 1.0:
        raise InputError(f"`rtol` * max(`check_factors`) must stay below 1, got {rtols[-1]!r}")
    runs = []
    for r in rtols:
        yT, Phi = monodromy(rhs, jac, y0, T, rtol=r, atol=atol * r / rtol, t0=t0)
        allm = multipliers(Phi)
        nontriv = remove_trivial_pair(Phi) if autonomous_conservative else allm
        runs.append((r, yT, Phi, allm, nontriv))
    verdicts = {}
    for i in range(len(runs) - 1):
        r, _, Phi, _, nt = runs[i]
        change = _match_change(nt, runs[i + 1][4])
        margin = max(change, 10.0 * r * max(1.0, float(np.linalg.norm(Phi, 2))))
        maxmod = float(np.max(np.abs(nt))) if nt.size else 0.0
        verdicts[r] = (decide_stability(nt, margin), maxmod, margin)
    r0, yT, Phi, allm, nt = runs[0]
    stable, maxmod, margin = verdicts[r0]
    robust = len({v[0] for v in verdicts.values()}) == 1
    return FloquetResult(multipliers=allm, nontrivial=nt, max_modulus=maxmod, margin=margin, stable=stable,
                         rtol=r0, trivial_removed=2 if autonomous_conservative else 0, verdicts=verdicts,
                         robust=robust, y_end=yT, monodromy=Phi)
