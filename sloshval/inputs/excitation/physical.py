"""Any excitation kind in SI units: ``units = "physical"`` on its table (or in its one-line spec).

The profile's own fields are then read in SI: its time argument is t [s] (an ``omega`` is in rad/s, a
saw-tooth's ``a`` in s, a pulse's ``duration`` and ``t_start`` in s) and its value is a force per unit
mass [m/s^2] (``axis = "x"``: F_x, ``"y"``: F_y). The liquid has no theta0: this is how a scenario
speaks to the liquid engine in its own units. ``bind`` converts to the paper's dimensionless form for
the pendulum engines with the rig's l, g and theta0 (eq. 13)::

    f_x(t_bar) = F_x(t_bar sqrt(l/g)) / (g theta0),    f_y(t_bar) = F_y(t_bar sqrt(l/g)) / g

so ``physical_force(bound, rig, t)`` gives back (F_x, F_y) at t to rounding. On the liquid engine's
shake table the same SI value of the x axis is the table's displacement X(t) [m] instead of a force
(docs/liquid.md). A ``table`` kind has its own ``units`` field and is not wrapped.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar, final

import numpy as np

from sloshval.core.errors import InputError
from sloshval.inputs.excitation.base import Excitation

__all__ = ["Physical", "UNITS", "units_of"]

#: the values of an excitation table's ``units`` key
UNITS = ("dimensionless", "physical")


@final
@dataclass(frozen=True)
class Physical(Excitation):
    """``profile`` read in SI units (t [s], value [m/s^2]); ``bind`` fixes the rig's (l, g, theta0)."""

    kind: ClassVar[str] = "physical"
    profile: Excitation = None
    bound_to: tuple | None = None  #: (l, g, theta0) of the rig, once bound

    def __post_init__(self):
        if not isinstance(self.profile, Excitation) or isinstance(self.profile, Physical):
            raise InputError(f"`units = \"physical\"` wraps one excitation profile, got {self.profile!r}")

    @property
    def is_bound(self) -> bool:
        return self.bound_to is not None

    def bind(self, physical) -> Physical:
        return dataclasses.replace(self, bound_to=(float(physical.l), float(physical.g), float(physical.theta0)))

    def _scales(self) -> tuple[float, float, float]:
        if self.bound_to is None:
            raise InputError(f"excitation {self.describe()!r} is in physical units: bind it to a rig "
                             f"(excitation.bind(physical_params)) before evaluating it")
        l, g, theta0 = self.bound_to
        return math.sqrt(l / g), 1.0 / (g * theta0), 1.0 / g

    def force(self, t: float) -> tuple[float, float]:
        ts, sx, sy = self._scales()
        fx, fy = self.profile.force(t * ts)
        return fx * sx, fy * sy

    def force_array(self, t) -> np.ndarray:
        ts, sx, sy = self._scales()
        out = np.array(self.profile.force_array(np.asarray(t, dtype=float) * ts), dtype=float)
        out[:, 0] *= sx
        out[:, 1] *= sy
        return out

    def span(self) -> tuple[float, float]:
        lo, hi = self.profile.span()
        ts = self._scales()[0]
        return lo / ts, hi / ts

    def to_spec(self):
        spec = self.profile.to_spec()
        return {**spec, "units": "physical"}

    def describe(self) -> str:
        text = self.profile.describe()
        if text.endswith(")"):
            return text[:-1] + ", units=physical)"
        return f"{text}(units=physical)"


def units_of(excitation) -> str:
    """"physical" when every term of ``excitation`` is in SI units, "dimensionless" when none is (no
    excitation counts as both: it is "dimensionless"); an excitation that mixes the two is refused."""
    terms = [t for t in excitation.terms() if t.kind != "none"]
    phys = [isinstance(t, Physical) or (t.kind == "table" and getattr(t, "units", "") == "physical") for t in terms]
    if phys and all(phys):
        return "physical"
    if any(phys):
        raise InputError(f"the excitation {excitation.describe()!r} mixes units: give every term in physical units "
                         f"(SI) or every term dimensionless (eq. 13)")
    return "dimensionless"
