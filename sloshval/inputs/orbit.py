"""`OrbitSpec`: which periodic orbit a run starts on, checked once where it is made.

A scenario's ``[initial] orbit = {...}`` table, the ``sttt`` engine and the orbit starts of the
integrating engines all take this one value::

    OrbitSpec(branch="out", amplitude=0.9)                 # free series, out-of-phase mode
    OrbitSpec(branch="in", detuning=0.001, order=1)        # free, Omega0^2 = omega1^2 + 0.001
    OrbitSpec(branch="out", root="largest", start="exact") # forced: the excitation fixes Omega0

``branch`` is "in" (in-phase, A02/A01 > 0) or "out" (out-of-phase, A02/A01 < 0; docs/errata.md,
item 8). A free orbit is fixed by at most one of ``detuning`` (Omega0^2 - omega_i^2),
``amplitude`` (the pendulum amplitude x1hat) or ``Omega0``; ``order`` is the series order (1 or
2, default ``DEFAULT_ORDER``; the forced series is first order only). Under a forcing the
excitation fixes Omega0 and ``root`` picks one of the branch's forced roots: "largest" or
"smallest" by |A01|, or an index into the roots ordered by A01 ascending. ``start`` is where the
engines that integrate begin: "sttt" (the series' state at t_bar = 0) or "exact" (the exact
periodic orbit found from it by shooting).
"""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import dataclass

from sloshval.core.checks import finite, refuse_unknown
from sloshval.core.errors import InputError

__all__ = ["OrbitSpec", "BRANCHES", "ROOT_CHOICES", "START_CHOICES", "ORBIT_KEYS", "DEFAULT_ORDER"]

BRANCHES = ("in", "out")
ROOT_CHOICES = ("largest", "smallest")  #: or an index >= 0 into the branch's forced roots
START_CHOICES = ("sttt", "exact")
#: the free series' order when none is given (the highest the project implements, eqs. 38-41)
DEFAULT_ORDER = 2
ORBIT_KEYS = ("branch", "detuning", "amplitude", "Omega0", "order", "root", "start")


@dataclass(frozen=True)
class OrbitSpec:
    """A periodic orbit named by its branch and one free parameter, or by its forced root."""

    branch: str
    detuning: float | None = None
    amplitude: float | None = None
    Omega0: float | None = None
    order: int | None = None
    root: str | int | None = None
    start: str = "sttt"

    def __post_init__(self):
        s = object.__setattr__
        if self.branch not in BRANCHES:
            raise InputError(f"`branch` must be \"in\" (the in-phase mode) or \"out\" (the out-of-phase one), "
                             f"got {self.branch!r}")
        given = [k for k in ("detuning", "amplitude", "Omega0") if getattr(self, k) is not None]
        if len(given) > 1:
            raise InputError(f"give at most one of `detuning` (Omega0^2 - omega_i^2), `amplitude` (the pendulum "
                             f"amplitude) or `Omega0`, got {', '.join(given)}")
        for key in given:
            s(self, key, finite(key, getattr(self, key)))
        if self.order is not None:
            order = self.order
            if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order not in (1, 2):
                raise InputError(f"`order` must be 1 or 2 (the STTT series' order), got {order!r}")
            s(self, "order", int(order))
        root = self.root
        if root is not None and not (
                root in ROOT_CHOICES or (isinstance(root, numbers.Integral) and not isinstance(root, bool)
                                         and root >= 0)):
            raise InputError(f"`root` must be \"largest\", \"smallest\" (by |A01|) or an index >= 0 into the "
                             f"branch's forced roots, got {root!r}")
        if isinstance(root, numbers.Integral) and not isinstance(root, str):
            s(self, "root", int(root))
        if self.start not in START_CHOICES:
            raise InputError(f"`start` must be \"sttt\" (the series' state at t_bar = 0) or \"exact\" (the exact "
                             f"periodic orbit), got {self.start!r}")

    @classmethod
    def coerce(cls, value, where: str = "orbit") -> OrbitSpec:
        """An OrbitSpec from itself or a mapping of its fields; errors are prefixed by ``where``."""
        if isinstance(value, cls):
            return value
        if not isinstance(value, dict):
            raise InputError(f"{where} must be a table like {{ branch = \"in\", detuning = 0.001 }}, got {value!r} "
                             f"({type(value).__name__})")
        refuse_unknown(where, value, ORBIT_KEYS)
        if "branch" not in value:
            raise InputError(f"{where} needs `branch` (\"in\" for the in-phase mode, \"out\" for the out-of-phase one)")
        try:
            return cls(**value)
        except ValueError as exc:
            raise InputError(f"{where}: {exc}") from None

    @property
    def free_parameter(self) -> dict:
        """The one of detuning / amplitude / Omega0 that is given, as a keyword dict."""
        return {k: getattr(self, k) for k in ("detuning", "amplitude", "Omega0") if getattr(self, k) is not None}

    @property
    def free_order(self) -> int:
        return DEFAULT_ORDER if self.order is None else self.order

    def as_dict(self) -> dict:
        """The given fields only (what a scenario file would hold)."""
        out = {"branch": self.branch}
        for f in dataclasses.fields(self)[1:]:
            value = getattr(self, f.name)
            if value is not None and not (f.name == "start" and value == "sttt"):
                out[f.name] = value
        return out

    def replace(self, **changes) -> OrbitSpec:
        return dataclasses.replace(self, **changes)
