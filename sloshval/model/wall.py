"""The wall law: the model's input, written once (paper eqs. 1-3).

The pendulum meets the tank walls at theta = +-theta0 through the potential

    Pi(theta) = b theta0 / (2n) * (theta/theta0)^(2n)                  (1, docs/errata.md item 1)

whose derivative is the wall force

    F_i(theta) = dPi/dtheta = b (theta/theta0)^(2n-1)                   (2)

and the energy leaves through the localised damping

    F_d(theta, dtheta) = d (theta/theta0)^(2p) dtheta/dt                (3)

Every engine uses this one law: the scipy equations call it, the MuJoCo Python
callback calls it, and the compiled plugin that restates it in C is held to it by a test.
The dimensionless form of the paper (beta x1^(2n-1), 2 delta1 x1^(2p) x1') is the same law
with b = beta, theta0 = 1 and d = 2 delta1.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gamma, pi, sqrt

from sloshval.core.errors import InputError

__all__ = ["WallLaw", "unit_wall_period", "wall_only_period"]


@dataclass(frozen=True)
class WallLaw:
    """Wall potential, force and localised damping of eqs. (1)-(3)."""

    b: float
    n: int
    theta0: float
    d: float = 0.0
    p: int = 0

    def potential(self, theta):
        """Pi(theta) of eq. (1) [J]."""
        return self.b * self.theta0 / (2 * self.n) * (theta / self.theta0) ** (2 * self.n)

    def force(self, theta):
        """F_i(theta) = dPi/dtheta of eq. (2) [N m]; it enters the equation of theta with a plus."""
        return self.b * (theta / self.theta0) ** (2 * self.n - 1)

    def force_slope(self, theta):
        """dF_i/dtheta [N m/rad], for Jacobians."""
        return self.b * (2 * self.n - 1) / self.theta0 * (theta / self.theta0) ** (2 * self.n - 2)

    def damping(self, theta, dtheta):
        """F_d of eq. (3) [N m]."""
        if self.d == 0.0:
            return 0.0 * theta
        return self.d * (theta / self.theta0) ** (2 * self.p) * dtheta

    def damping_slope(self, theta, dtheta):
        """(dF_d/dtheta, dF_d/ddtheta), for Jacobians."""
        if self.d == 0.0:
            return 0.0 * theta, 0.0 * theta
        x = theta / self.theta0
        dth = 2 * self.p * self.d / self.theta0 * x ** (2 * self.p - 1) * dtheta if self.p > 0 else 0.0 * theta
        return dth, self.d * x ** (2 * self.p)


def unit_wall_period(n: int, amplitude: float) -> float:
    """Period of x'' + x^(2n-1) = 0 started at rest from x = amplitude, in closed form.

    Energy x'^2/2 + x^(2n)/(2n) = A^(2n)/(2n) gives a quarter period
    sqrt(n) A^(1-n) * integral_0^1 (1 - u^(2n))^(-1/2) du, and that integral is
    B(1/(2n), 1/2)/(2n) = Gamma(1/(2n)) Gamma(1/2) / (2n Gamma(1/(2n) + 1/2)).
    For n = 1 this is 2 pi, the linear oscillator.
    """
    if n < 1 or int(n) != n:
        raise InputError(f"`n` must be an integer >= 1, got {n!r}")
    if not amplitude > 0:
        raise InputError(f"`amplitude` must be > 0, got {amplitude!r}")
    m = 2 * n
    integral = gamma(1.0 / m) * sqrt(pi) / (m * gamma(1.0 / m + 0.5))
    return 4.0 * sqrt(n) * amplitude ** (1 - n) * integral


def wall_only_period(law: WallLaw, inertia: float, amplitude: float) -> float:
    """Period [s] of I theta'' + F_i(theta) = 0 from rest at theta = amplitude [rad].

    With x = theta/theta0 the equation is x'' + (b/(I theta0)) x^(2n-1) = 0.
    """
    if not inertia > 0:
        raise InputError(f"`inertia` must be > 0, got {inertia!r}")
    omega = (law.b / (inertia * law.theta0)) ** 0.5
    return unit_wall_period(law.n, amplitude / law.theta0) / omega
