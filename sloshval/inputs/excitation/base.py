"""The excitation contract: what shakes the rig (paper eq. 13 and docs/design.md).

An excitation answers ``force(t_bar) -> (f_x, f_y)``, the paper's dimensionless external force
per unit mass on every body (f_x = F_x/(g theta0), f_y = F_y/g; +y upward, so gravity becomes
g - F_y). ``physical_force`` gives F_x, F_y [m/s^2] at physical time t for MuJoCo. A base
(vehicle) acceleration a_base enters as F = -a_base.

This module holds the ``Excitation`` base class, the two kinds every other one builds on
(``NoExcitation``, and ``Sum``: several profiles added up, or ``a + b``), the field helpers the
concrete kinds declare their spec fields with, and the one-line spec grammar's number
(``NUMBER_RE``: ``describe`` writes what ``parse_excitation`` reads). The concrete kinds live in
``analytic`` (closed forms of t_bar), ``table`` (a recorded force) and ``python`` (a user's
function); ``kinds.KINDS`` is their registry by ``kind`` name.

A profile given in physical units (``table`` with ``units = "physical"``) must be bound to a
rig with ``bind(physical)`` before an engine sees it; every other kind is dimensionless
already and binds to itself.
"""

from __future__ import annotations

import abc
import dataclasses
import math
import numbers
import re
from dataclasses import dataclass, field
from typing import ClassVar, final

import numpy as np

from sloshval.core.errors import InputError

__all__ = [
    "Excitation", "NoExcitation", "Sum", "physical_force", "MISSING", "NUMBER_RE",
    "spec_field", "internal_field", "validate_fields", "axis_forces", "AXIS_FIELD",
]

#: a spec field without a default (``dataclasses.MISSING``): the field is required
MISSING = dataclasses.MISSING
#: the one-line spec grammar's number and bare word (``describe`` writes what ``parse_excitation`` reads)
NUMBER_RE = re.compile(r"[+-]?(?:\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)")
_BARE_RE = re.compile(r"[A-Za-z0-9_./:\\~-]+")


def _quote(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


# ---------------------------------------------------------------- field checks
def spec_field(doc: str, check: str, default=MISSING, choices: tuple = (), **kw):
    """A dataclass field that a scenario or the command line may set."""
    meta = {"doc": doc, "check": check, "choices": choices, "spec": True}
    if default is MISSING:
        return field(metadata=meta, **kw)
    return field(default=default, metadata=meta, **kw)


def internal_field(**kw):
    """A field that holds derived data; not part of the spec, not compared."""
    return field(compare=False, repr=False, metadata={"spec": False}, **kw)


def _check_value(kind: str, name: str, check: str, choices: tuple, value):
    where = f"`{kind}.{name}`"
    if check in ("number", "positive", "nonnegative"):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise InputError(f"{where} must be a finite number, got {value!r} ({type(value).__name__})")
        v = float(value)
        if not math.isfinite(v):
            raise InputError(f"{where} must be a finite number, got {value!r}")
        if check == "positive" and not v > 0.0:
            raise InputError(f"{where} must be > 0, got {value!r}")
        if check == "nonnegative" and v < 0.0:
            raise InputError(f"{where} must be >= 0, got {value!r}")
        return v
    if check == "count":
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 1:
            raise InputError(f"{where} must be an integer >= 1, got {value!r} ({type(value).__name__})")
        return int(value)
    if check == "seed":
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 0:
            raise InputError(f"{where} must be an integer >= 0, got {value!r} ({type(value).__name__})")
        return int(value)
    if check in ("string", "choice"):
        if not isinstance(value, str):
            raise InputError(f"{where} must be a string, got {value!r} ({type(value).__name__})")
        if check == "choice" and value not in choices:
            allowed = ", ".join(repr(c) for c in choices)
            raise InputError(f"{where} must be one of {allowed}, got {value!r}")
        if check == "string" and not value.strip():
            raise InputError(f"{where} must be a non-empty string, got {value!r}")
        return value
    raise AssertionError(f"unknown field check {check!r}")


def validate_fields(obj) -> None:
    for f in dataclasses.fields(obj):
        if f.metadata.get("spec"):
            v = _check_value(obj.kind, f.name, f.metadata["check"], f.metadata["choices"], getattr(obj, f.name))
            object.__setattr__(obj, f.name, v)


def axis_forces(axis: str, value):
    """(value, 0) on the x axis, (0, value) on y; ``value`` a number or an array."""
    return (value, 0.0 * value) if axis == "x" else (0.0 * value, value)


#: the ``axis`` field of the one-axis kinds
AXIS_FIELD = dict(doc='"x" (lateral, f_x = F_x/(g theta0)) or "y" (vertical, f_y = F_y/g)', check="choice",
                  choices=("x", "y"))


# ---------------------------------------------------------------- the contract
class Excitation(abc.ABC):
    """Base of every excitation profile: dimensionless (f_x, f_y) at dimensionless time t_bar."""

    kind: ClassVar[str] = ""

    @abc.abstractmethod
    def force(self, t: float) -> tuple[float, float]:
        """Dimensionless (f_x, f_y) at dimensionless time t_bar."""

    def force_array(self, t) -> np.ndarray:
        """(N, 2) array of (f_x, f_y) over an array of t_bar (for recordings and plots)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        out = np.empty((t.size, 2))
        for i, ti in enumerate(t):
            out[i] = self.force(float(ti))
        return out

    def bind(self, physical) -> Excitation:
        """This excitation for the rig ``physical`` (a PhysicalParams); dimensionless kinds are unchanged."""
        return self

    @property
    def is_bound(self) -> bool:
        """False while the profile still needs ``bind`` (physical units) before ``force`` works."""
        return True

    def span(self) -> tuple[float, float]:
        """The t_bar interval on which the profile is defined."""
        return (-math.inf, math.inf)

    def terms(self) -> tuple[Excitation, ...]:
        """The profiles that add up to this one (itself for a single profile)."""
        return (self,)

    @property
    def is_zero(self) -> bool:
        return all(isinstance(term, NoExcitation) for term in self.terms())

    def to_spec(self):
        """The profile as a scenario table (a list of tables for a sum)."""
        out = {"kind": self.kind}
        for f in dataclasses.fields(self):
            if f.metadata.get("spec"):
                out[f.name] = getattr(self, f.name)
        return out

    def describe(self) -> str:
        """The one-line spec that ``parse_excitation`` reads back."""
        spec = self.to_spec()
        args = []
        for key, value in spec.items():
            if key == "kind":
                continue
            if isinstance(value, str):
                args.append(f"{key}={value}" if _BARE_RE.fullmatch(value) and not NUMBER_RE.fullmatch(value)
                            else f"{key}={_quote(value)}")
            else:
                args.append(f"{key}={value!r}")
        return f"{spec['kind']}({', '.join(args)})" if args else spec["kind"]

    def __add__(self, other):
        if not isinstance(other, Excitation):
            return NotImplemented
        return Sum((self, other))


@final
@dataclass(frozen=True)
class NoExcitation(Excitation):
    """No external force: f_x = f_y = 0."""

    kind: ClassVar[str] = "none"

    def force(self, t: float) -> tuple[float, float]:
        return 0.0, 0.0

    def force_array(self, t) -> np.ndarray:
        return np.zeros((np.asarray(t).size, 2))


@final
@dataclass(frozen=True)
class Sum(Excitation):
    """Several profiles added up (nested sums are flattened)."""

    kind: ClassVar[str] = "sum"
    parts: tuple = ()

    def __post_init__(self):
        flat = []
        for term in self.parts:
            if not isinstance(term, Excitation):
                raise InputError(f"`sum` terms must be excitations, got {term!r} ({type(term).__name__})")
            flat.extend(term.terms())
        if not flat:
            raise InputError("`sum` needs at least one term")
        object.__setattr__(self, "parts", tuple(flat))

    def terms(self) -> tuple[Excitation, ...]:
        return self.parts

    def force(self, t: float) -> tuple[float, float]:
        fx = fy = 0.0
        for term in self.parts:
            a, b = term.force(t)
            fx += a
            fy += b
        return fx, fy

    def force_array(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        out = np.zeros((t.size, 2))
        for term in self.parts:
            out += term.force_array(t)
        return out

    def bind(self, physical) -> Sum:
        return Sum(tuple(term.bind(physical) for term in self.parts))

    @property
    def is_bound(self) -> bool:
        return all(term.is_bound for term in self.parts)

    def span(self) -> tuple[float, float]:
        spans = [term.span() for term in self.parts]
        return max(s[0] for s in spans), min(s[1] for s in spans)

    def to_spec(self):
        return [term.to_spec() for term in self.parts]

    def describe(self) -> str:
        return " + ".join(term.describe() for term in self.parts)


def physical_force(excitation, params, t: float) -> tuple[float, float]:
    """(F_x, F_y) [m/s^2] at physical time t [s] for a PhysicalParams ``params``."""
    if excitation is None:
        return 0.0, 0.0
    fx, fy = excitation.force(t * math.sqrt(params.g / params.l))
    return params.g * params.theta0 * fx, params.g * fy
