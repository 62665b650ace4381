"""The paper's two forcings, fixed by the STTT frequency parameter Omega0 (sections 3.4-3.5).

W = Omega0 is the STTT frequency parameter, Omega0^2 = 2/h0, not the drive frequency. It fixes
the first-order quarter period a = sqrt(2)/Omega0 (a^2 = h0), and through a the forcing:

* lateral (eq. 61):    f_x = p0 tau(t_bar/a), period 4a; the response has period 4a;
* parametric (eq. 52): f_y = p0 cos(pi t_bar/a), period 2a; the response has period 4a.

Shared by the forced STTT series (``sloshval.theory.sttt.forced``) and the exact forced orbits
(``sloshval.theory.orbits.forced``); the checks of kind, Omega0 and p0 live here once.
"""

from __future__ import annotations

import math

from sloshval.core.checks import finite, positive
from sloshval.core.errors import InputError
from sloshval.inputs.excitation.analytic import Harmonic, Sawtooth
from sloshval.model.params import DimensionlessParams

__all__ = ["FORCING_KINDS", "quarter_period", "forcing", "forcing_period", "forcing_omega", "parametric_p",
           "check_kind", "check_params", "check_omega0", "check_p0"]

FORCING_KINDS = ("lateral", "parametric")


def check_kind(kind) -> str:
    if kind not in FORCING_KINDS:
        raise InputError(f"`kind` must be 'lateral' (f_x = p0 tau(t/a)) or 'parametric' (f_y = p0 cos(pi t/a)), "
                         f"got {kind!r}")
    return kind


def check_params(params) -> DimensionlessParams:
    if not isinstance(params, DimensionlessParams):
        raise TypeError(f"`params` must be a DimensionlessParams, got {type(params).__name__}")
    return params


def check_omega0(Omega0) -> float:
    return positive("`Omega0`", Omega0, " (Omega0^2 = 2/h0)")


def check_p0(p0) -> float:
    return finite("`p0`", p0, " (the forcing amplitude)")


def quarter_period(Omega0: float) -> float:
    """a = sqrt(2)/Omega0: the first-order quarter period (a^2 = h0 = 2/Omega0^2)."""
    return math.sqrt(2.0) / check_omega0(Omega0)


def forcing(kind: str, p0: float, Omega0: float):
    """The excitation of ``kind`` fixed by Omega0: Sawtooth('x', p0, a) or Harmonic('y', p0, pi/a)."""
    check_kind(kind)
    p0 = check_p0(p0)
    a = quarter_period(Omega0)
    if kind == "lateral":
        return Sawtooth(axis="x", p0=p0, a=a)
    return Harmonic(axis="y", amplitude=p0, omega=math.pi / a)


def forcing_period(kind: str, Omega0: float) -> float:
    """4a (lateral) or 2a (parametric)."""
    a = quarter_period(Omega0)
    return 4.0 * a if check_kind(kind) == "lateral" else 2.0 * a


def forcing_omega(kind: str, Omega0: float) -> float:
    """Angular frequency of the forcing per unit t_bar: 2 pi / forcing_period."""
    return 2.0 * math.pi / forcing_period(kind, Omega0)


def parametric_p(p0: float) -> float:
    """p = 2 int_0^1 f_y(a z) z dz for f_y = p0 cos(pi t/a): -4 p0/pi^2."""
    return -4.0 * check_p0(p0) / math.pi**2

