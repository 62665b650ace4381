"""Excitations: what shakes the rig (paper eq. 13 and DESIGN.md).

Contract: an excitation answers ``force(t_bar) -> (f_x, f_y)``, the paper's dimensionless
external force per unit mass on every body (f_x = F_x/(g theta0), f_y = F_y/g; +y upward,
so gravity becomes g - F_y). ``physical_force`` gives F_x, F_y [m/s^2] at physical time t
for MuJoCo. A base (vehicle) acceleration a_base enters as F = -a_base.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import ClassVar

__all__ = ["Excitation", "NoExcitation", "physical_force"]


class Excitation(abc.ABC):
    """Base of every excitation profile."""

    kind: ClassVar[str] = ""

    @abc.abstractmethod
    def force(self, t: float) -> tuple[float, float]:
        """Dimensionless (f_x, f_y) at dimensionless time t_bar."""


@dataclass(frozen=True)
class NoExcitation(Excitation):
    kind: ClassVar[str] = "none"

    def force(self, t: float) -> tuple[float, float]:
        return 0.0, 0.0


def physical_force(excitation, params, t: float) -> tuple[float, float]:
    """(F_x, F_y) [m/s^2] at physical time t [s] for a PhysicalParams ``params``."""
    if excitation is None:
        return 0.0, 0.0
    fx, fy = excitation.force(t * math.sqrt(params.g / params.l))
    return params.g * params.theta0 * fx, params.g * fy
