"""The amplitude-dependent equivalent oscillator of a tuned liquid damper (the NSD model) on the paper's rods.

Yu, Wakahara & Reed (1999), "A non-linear numerical model of the tuned liquid damper", Earthquake Engng.
Struct. Dyn. 28, 671-686, model the liquid of a rectangular tank as a tuned mass damper with non-linear
stiffness and damping (NSD): a mass m_d (the whole liquid, as they assume), a frequency and a damping ratio

    omega_d = kappa(Lambda) omega_w,          zeta_d = zeta(Lambda),          Lambda = A / a          (N1)

with a the tank's length along the excitation, A the amplitude of the tank's displacement, and omega_w the
first sloshing frequency of linear potential theory,

    omega_w^2 = (pi g / a) tanh(pi h / a)                                                            (N2)

(h the depth). The coefficient set as the literature gives it (``YU_1999``)::

    kappa = 1.075 Lambda^0.007  (Lambda <= 0.03),   kappa = 2.52 Lambda^0.25  (Lambda > 0.03),
    zeta  = 0.5 Lambda^0.35                                                                           (N3)

Every coefficient is an argument (``NSDCoefficients``): a user passes their own set, and the validation
case fixes kappa = 1 and zeta to compare with a linear pendulum.

On the rods (x_c = L sin phi, linearised as ``sloshval.theory.shallow_water``) the tank's displacement X
carries the oscillator's relative displacement z; the liquid not in m_d, m_liq - m_d, moves rigidly with
the tank. With M = M_empty + m_liq (the liquid's weight tips the rods: K_x = (k - M g L)/L^2), the rods'
damping c [N m s/rad] as c/L^2 on X, and the excitation a uniform lateral field F(t) [m/s^2] on every body::

    M X'' + m_d z'' + (c/L^2) X' + K_x X = M F
    m_d X'' + m_d z'' + 2 zeta_d m_d omega_d z' + m_d omega_d^2 z = m_d F                             (N4)

(the sum of the bodies' momentum balances, and the oscillator's own). For F = Re(F_hat e^{i omega t}) the
steady response is X = Re(X_hat e^{i omega t}), z likewise, from the 2 x 2 dynamic stiffness of (N4) in
closed form, and the force of the liquid on the tank, the oscillator's spring and dashpot plus the rigid
part's share of the field less its inertia,

    F_liq = m_liq F - m_liq X'' - m_d z'',   F_liq_hat = m_liq F_hat + omega^2 (m_liq X_hat + m_d z_hat)  (N5)

(the momentum balance of the liquid: the same definition as ``sloshval.sweeps.points.liquid_force``, with
m_liq x_cm = m_d z). The phase of X is arg(X_hat) against the forcing's cos(omega t).

Amplitude dependence: Lambda = |X_hat|/a is a fixed point of Lambda -> |X_hat(kappa(Lambda), zeta(Lambda))|/a,
found by a damped iteration on ln Lambda (its step halved each time it overshoots, so it settles where the map
falls steeply; where the map rises through the diagonal faster than 1, the physically unstable middle branch of a
jump, it does not converge there) from a start (along a sweep, the previous point's Lambda, so that up
and down sweeps can land on different solutions where the hardening gives several). A point that does not
converge is reported with ``converged = False`` and NaN values, never as a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sloshval.core.errors import InputError

__all__ = ["NSDCoefficients", "YU_1999", "TankOnRods", "NSDPoint", "sloshing_frequency", "harmonic_response",
           "steady_response", "sweep_response", "LAMBDA_START", "RELAX", "RELAX_MIN", "TOL", "MAX_ITER"]

#: the start of the fixed point where there is no previous point: the iteration's first step takes it to the
#: response at (nearly) the smallest kappa and zeta of the set
LAMBDA_START = 1e-6
#: the damping of the fixed-point iteration on ln Lambda (1 is the undamped iteration)
RELAX = 0.5
#: the smallest damping the iteration halves its step to when it overshoots (the sign of its step flips)
RELAX_MIN = 1e-3
#: converged when |ln G(Lambda) - ln Lambda| <= TOL (the relative change of Lambda over one undamped step)
TOL = 1e-10
#: the iterations allowed before a point is reported as not converged
MAX_ITER = 400


def _number(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"`{name}` must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"`{name}` must be finite, got {value!r}")
    if positive and not v > 0.0:
        raise InputError(f"`{name}` must be > 0, got {value!r}")
    if nonnegative and not v >= 0.0:
        raise InputError(f"`{name}` must be >= 0, got {value!r}")
    return v


@dataclass(frozen=True)
class NSDCoefficients:
    """kappa = kappa_low[0] Lambda^kappa_low[1] for Lambda <= kappa_break, kappa_high[0] Lambda^kappa_high[1]
    above; zeta = zeta[0] Lambda^zeta[1] (eq. N3). ``YU_1999`` is the literature's set."""

    kappa_low: tuple = (1.075, 0.007)
    kappa_high: tuple = (2.52, 0.25)
    kappa_break: float = 0.03
    zeta: tuple = (0.5, 0.35)

    def __post_init__(self):
        for name in ("kappa_low", "kappa_high", "zeta"):
            pair = getattr(self, name)
            if not isinstance(pair, (tuple, list)) or len(pair) != 2:
                raise InputError(f"`{name}` must be (coefficient, exponent), got {pair!r}")
            c = _number(f"{name}[0]", pair[0], positive=True)
            e = _number(f"{name}[1]", pair[1])
            object.__setattr__(self, name, (c, e))
        object.__setattr__(self, "kappa_break", _number("kappa_break", self.kappa_break, positive=True))

    def kappa(self, lam: float) -> float:
        """The stiffness-hardening ratio omega_d/omega_w at Lambda = A/a (eq. N3)."""
        c, e = self.kappa_low if lam <= self.kappa_break else self.kappa_high
        return c * lam**e

    def zeta_d(self, lam: float) -> float:
        """The oscillator's damping ratio at Lambda = A/a (eq. N3)."""
        return self.zeta[0] * lam ** self.zeta[1]

    def break_mismatch(self) -> float:
        """The relative difference of the two kappa branches at the break, (high - low)/low."""
        lo = self.kappa_low[0] * self.kappa_break ** self.kappa_low[1]
        hi = self.kappa_high[0] * self.kappa_break ** self.kappa_high[1]
        return (hi - lo) / lo


#: Yu, Wakahara & Reed (1999): eq. (N3) as the literature quotes it
YU_1999 = NSDCoefficients()


def sloshing_frequency(length: float, depth: float, g: float = 9.81) -> float:
    """omega_w [rad/s], the first sloshing frequency of linear potential theory (eq. N2)."""
    a = _number("length", length, positive=True)
    h = _number("depth", depth, positive=True)
    return math.sqrt(math.pi * _number("g", g, positive=True) / a * math.tanh(math.pi * h / a))


@dataclass(frozen=True)
class TankOnRods:
    """The tank on the paper's rods (SI): dry mass M_empty [kg], liquid mass m_liquid [kg], rods of length L [m]
    with spring k [N m/rad] and damping c [N m s/rad], gravity g; the tank's length a [m] along the excitation
    and the depth h [m]."""

    M_empty: float
    m_liquid: float
    k: float
    c: float
    L: float
    g: float
    length: float
    depth: float

    def __post_init__(self):
        for name in ("M_empty", "m_liquid", "k", "L", "g", "length", "depth"):
            object.__setattr__(self, name, _number(name, getattr(self, name), positive=True))
        object.__setattr__(self, "c", _number("c", self.c, nonnegative=True))
        if self.k <= (self.M_empty + self.m_liquid) * self.g * self.L:
            raise InputError(f"`k` = {self.k!r} N m/rad must exceed M g L = "
                             f"{(self.M_empty + self.m_liquid) * self.g * self.L!r} (the rods are unstable)")

    @property
    def K_x(self) -> float:
        """(k - M g L)/L^2 [N/m], M = M_empty + m_liquid."""
        return (self.k - (self.M_empty + self.m_liquid) * self.g * self.L) / self.L**2


def _check_mass(rig: TankOnRods, m_d) -> float:
    if m_d is None:
        return rig.m_liquid
    m = _number("m_d", m_d, positive=True)
    if m > rig.m_liquid * (1 + 1e-12):
        raise InputError(f"`m_d` = {m_d!r} kg must be at most the liquid's mass {rig.m_liquid!r} kg")
    return min(m, rig.m_liquid)


def harmonic_response(rig: TankOnRods, omega: float, F_hat: complex, kappa: float, zeta: float,
                      m_d: float | None = None, omega_w: float | None = None) -> tuple[complex, complex, complex]:
    """(X_hat [m], z_hat [m], F_liq_hat [N]) of (N4)-(N5) at fixed kappa and zeta: the linear steady response to the
    field Re(F_hat e^{i omega t}) [m/s^2]. ``m_d`` defaults to the whole liquid, ``omega_w`` to eq. (N2)."""
    md = _check_mass(rig, m_d)
    ww = sloshing_frequency(rig.length, rig.depth, rig.g) if omega_w is None else _number("omega_w", omega_w,
                                                                                           positive=True)
    M = rig.M_empty + rig.m_liquid
    wd = kappa * ww
    w = float(omega)
    d11 = rig.K_x - w * w * M + 1j * w * rig.c / rig.L**2
    d12 = -w * w * md
    d22 = md * (wd * wd - w * w + 2j * zeta * wd * w)
    det = d11 * d22 - d12 * d12
    f1, f2 = M * F_hat, md * F_hat
    X = (f1 * d22 - d12 * f2) / det
    z = (d11 * f2 - d12 * f1) / det
    force = rig.m_liquid * F_hat + w * w * (rig.m_liquid * X + md * z)
    return complex(X), complex(z), complex(force)


@dataclass(frozen=True)
class NSDPoint:
    """One steady point of the NSD oscillator on the rods: X, z, force amplitudes (NaN unless converged)."""

    omega: float
    X: float  #: |X_hat| [m]
    z: float  #: |z_hat| [m]
    force: float  #: |F_liq_hat| [N]
    phase: float  #: arg X_hat against the forcing's cos(omega t) [rad]
    lam: float  #: Lambda = |X_hat|/a
    kappa: float
    zeta: float
    iterations: int
    converged: bool


def steady_response(rig: TankOnRods, omega: float, F_hat: complex, coefficients: NSDCoefficients = YU_1999,
                    m_d: float | None = None, omega_w: float | None = None, lam_start: float | None = None,
                    relax: float = RELAX, tol: float = TOL, max_iter: int = MAX_ITER) -> NSDPoint:
    """The steady NSD point at omega [rad/s] for the field amplitude F_hat [m/s^2]: the fixed point
    Lambda = |X_hat(kappa(Lambda), zeta(Lambda))|/a (module docstring), from ``lam_start`` (default
    ``LAMBDA_START``). Not converged within ``max_iter`` (or a non-finite response): ``converged = False``, values
    NaN."""
    w = _number("omega", omega, positive=True)
    F = complex(F_hat)
    if not (math.isfinite(F.real) and math.isfinite(F.imag)):
        raise InputError(f"`F_hat` must be finite, got {F_hat!r}")
    relax = _number("relax", relax, positive=True)
    if relax > 1.0:
        raise InputError(f"`relax` must be in (0, 1], got {relax!r}")
    tol = _number("tol", tol, positive=True)
    if not isinstance(max_iter, int) or max_iter < 1:
        raise InputError(f"`max_iter` must be a whole number >= 1, got {max_iter!r}")
    nan = math.nan
    if F == 0:
        return NSDPoint(w, 0.0, 0.0, 0.0, nan, 0.0, nan, nan, 0, True)
    lam = LAMBDA_START if lam_start is None or not (math.isfinite(lam_start) and lam_start > 0) else float(lam_start)
    u = math.log(lam)
    r, last = relax, 0.0
    for it in range(1, max_iter + 1):
        kap, zet = coefficients.kappa(lam), coefficients.zeta_d(lam)
        X, z, force = harmonic_response(rig, w, F, kap, zet, m_d, omega_w)
        g_lam = abs(X) / rig.length
        if not (math.isfinite(g_lam) and g_lam > 0):
            break
        step = math.log(g_lam) - u
        if abs(step) <= tol:
            return NSDPoint(w, abs(X), abs(z), abs(force), float(np.angle(X)), lam, kap, zet, it, True)
        if step * last < 0.0:  # overshot the fixed point: a steeper falling map needs a smaller step to settle
            r = max(0.5 * r, RELAX_MIN)
        last = step
        u += r * step
        lam = math.exp(u)
    return NSDPoint(w, nan, nan, nan, nan, nan, nan, nan, max_iter, False)


def sweep_response(rig: TankOnRods, omegas, F_hat: complex, coefficients: NSDCoefficients = YU_1999,
                   m_d: float | None = None, omega_w: float | None = None, lam_start: float | None = None,
                   **kw) -> list[NSDPoint]:
    """``steady_response`` at each of ``omegas`` in the order given (a stepped-sine sweep), each point's fixed point
    started from the previous converged point's Lambda (the first from ``lam_start``)."""
    out, lam = [], lam_start
    for w in omegas:
        p = steady_response(rig, w, F_hat, coefficients, m_d, omega_w, lam, **kw)
        out.append(p)
        if p.converged and p.lam > 0:
            lam = p.lam
    return out
