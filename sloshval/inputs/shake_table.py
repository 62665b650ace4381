"""The shake table's prescribed motion for the pendulum engines: X(t), X'(t), X''(t) and the field -X''.

On a scenario with ``[liquid] mounting = "shake-table"`` the excitation is the table's horizontal
displacement X(t) [m] at t [s] (``units = "physical"``, the x axis; docs/liquid.md). The liquid engine
needs X and X'; the pendulum's equation needs the acceleration X'' as well (docs/liquid.md, "The pendulum
engines on a shake table")::

    (m l^2 + J_bob) theta'' + m l X'' cos(theta) + m l g sin(theta) + d (theta/theta0)^(2p) theta'
        + b (theta/theta0)^(2n-1) = 0

``TableMotion`` gives X'' in closed form where the profile has one (a harmonic term, X = A cos(w t + phase):
X'' = -w^2 X, exact) and otherwise by the fourth-order central difference

    X''(t) ~ (-X(t+2h) + 16 X(t+h) - 30 X(t) + 16 X(t-h) - X(t-2h)) / (12 h^2)

whose truncation error is h^4 X^(6)/90 and whose rounding error is about 64 eps |X| / (12 h^2), plus that
of the time itself (t + h rounds to eps t, and X moves by X' eps t). With h = ``FD_STEP`` / sqrt(g/l) (0.005
of the pendulum's time unit) a motion at the pendulum's own frequency w0 = sqrt(g/l) errs, relative to its
acceleration amplitude A w0^2, by (w0 h)^4/90 = 7e-12 (truncation) plus 5.3 eps (1 + w0 t)/(w0 h)^2 =
2.4e-11 (1 + w0 t) (rounding): measured 2.8e-9 over the 55 s of shallow-tank-shake-table.toml (w0 t up to
120). The truncation grows as (w/w0)^4 above w0 (7e-8 at w = 10 w0). The same step gives X' to 2e-11.

``acceleration_field`` is the same acceleration as the uniform excitation field F_x = -X''(t) of a tank
held fixed (the equivalence of a translating frame: a base acceleration a enters as F = -a,
docs/design.md): the dimensionless excitation the MuJoCo rig's passive stage evaluates at every RK4
stage's time. For a sum of harmonic terms it is a sum of dimensionless harmonics (the native plugin
evaluates it); otherwise an excitation that evaluates the finite difference (the Python callback).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, final

from sloshval.core.errors import InputError
from sloshval.inputs.excitation.analytic import Harmonic, Sawtooth
from sloshval.inputs.excitation.base import Excitation, NoExcitation, Sum, physical_force
from sloshval.inputs.excitation.physical import Physical, units_of

__all__ = ["TableMotion", "TableAccelerationField", "table_motion", "check_table_state", "refuse_engine", "FD_STEP",
           "TABLE_ENGINES"]

#: the finite-difference step of X' and X'' in the pendulum's time unit t_bar (h = FD_STEP / sqrt(g/l) s)
FD_STEP = 0.005
#: the engines that run on a shake table (the liquid, and the pendulum with its tank's motion prescribed)
TABLE_ENGINES = ("shallow-water", "scipy", "scipy-eq14", "mujoco-tree")


def _check_excitation(excitation, smooth: bool = True) -> None:
    """One line for each excitation a shake table cannot take (``smooth``: one whose X'' the pendulum needs)."""
    if excitation is None or excitation.is_zero:
        return
    if units_of(excitation) != "physical":
        raise InputError(f"[excitation] on a shake table is the table's displacement X(t) in metres at t in seconds: "
                         f"give it with units = \"physical\" (every term), got {excitation.describe()!r}")
    for term in excitation.terms():
        if term.kind == "none":
            continue
        profile = term.profile if isinstance(term, Physical) else term
        axis = getattr(profile, "axis", None)
        if smooth and (term.kind == "table" or isinstance(profile, Sawtooth)):
            raise InputError(f"[excitation] term {term.describe()!r} on a shake table: its displacement is "
                             f"piecewise linear, so the table's acceleration X'' is a train of impulses that the "
                             f"pendulum's equation cannot take; give the motion by a smooth kind (harmonic, chirp, "
                             f"pulse, random, python, or a sum of them)")
        if axis == "y":
            raise InputError(f"[excitation] term {term.describe()!r} acts on the y axis: the shake table moves the "
                             f"tank horizontally only (axis = \"x\")")


def refuse_engine(engine: str) -> None:
    """The one line for an engine without a shake-table mounting (none for those of TABLE_ENGINES)."""
    if engine not in TABLE_ENGINES:
        raise InputError(f"engine `{engine}` has no shake-table mounting: on this scenario the excitation is the "
                         f"table's displacement X(t) [m], which only {', '.join(f'`{e}`' for e in TABLE_ENGINES)} "
                         f"read as such; run those, or give [liquid] mounting = \"rods\"")


def check_table_state(x0, v0) -> None:
    """The table prescribes the tank's motion: the rods' initial angle and rate must be 0."""
    x2 = 0.0 if x0 is None else float(x0[1])
    v2 = 0.0 if v0 is None else float(v0[1])
    if x2 != 0.0 or v2 != 0.0:
        raise InputError(f"the shake table prescribes the tank's motion: [initial] x2 and v2 (the rods) must be 0, "
                         f"got x2 = {x2!r}, v2 = {v2!r}")


def _harmonic_terms(excitation) -> list | None:
    """The (A, w, phase) of every term when each is a harmonic in SI on x (X = A cos(w t + phase)), else None."""
    out = []
    for term in excitation.terms():
        if term.kind == "none":
            continue
        if not (isinstance(term, Physical) and isinstance(term.profile, Harmonic)):
            return None
        p = term.profile
        out.append((float(p.amplitude), float(p.omega), float(p.phase)))
    return out


@dataclass(frozen=True)
class TableMotion:
    """The table's displacement X(t) [m], velocity and acceleration at t [s] for a rig (l, g, theta0).

    ``excitation``: the scenario's excitation bound to the rig (or None: the table at rest); ``physical``:
    the rig's PhysicalParams (l, g, theta0 convert the bound excitation back to SI). ``analytic``: X' and
    X'' in closed form (every term harmonic), else the fourth-order central differences of step ``h``."""

    excitation: Excitation | None
    physical: object
    h: float
    harmonics: tuple | None  #: (A, w, phase) per term when every term is harmonic, else None

    @property
    def analytic(self) -> bool:
        return self.harmonics is not None

    def position(self, t: float) -> float:
        X, Y = physical_force(self.excitation, self.physical, t)
        if Y != 0.0:  # a user's function has no axis: its y value is caught where it appears
            raise InputError(f"[excitation] {self.excitation.describe()!r} gives a y value {float(Y)!r} at t = "
                             f"{float(t)!r} s: the shake table moves the tank horizontally only")
        return float(X)

    def velocity(self, t: float) -> float:
        if self.harmonics is not None:
            return -sum(a * w * math.sin(w * t + ph) for a, w, ph in self.harmonics)
        X, h = self.position, self.h
        return (8.0 * (X(t + h) - X(t - h)) - (X(t + 2 * h) - X(t - 2 * h))) / (12.0 * h)

    def acceleration(self, t: float) -> float:
        if self.harmonics is not None:
            return -sum(a * w * w * math.cos(w * t + ph) for a, w, ph in self.harmonics)
        X, h = self.position, self.h
        return (16.0 * (X(t + h) + X(t - h)) - (X(t + 2 * h) + X(t - 2 * h)) - 30.0 * X(t)) / (12.0 * h * h)

    def acceleration_field(self) -> Excitation | None:
        """The dimensionless excitation f_x(t_bar) = -X''(t)/(g theta0) of the tank held fixed (None at rest)."""
        P = self.physical
        if self.excitation is None:
            return None
        if self.harmonics is not None:
            ts = math.sqrt(P.l / P.g)  # t = ts t_bar
            terms = [Harmonic(axis="x", amplitude=a * w * w / (P.g * P.theta0), omega=w * ts, phase=ph)
                     for a, w, ph in self.harmonics]
            if not terms:
                return None
            return terms[0] if len(terms) == 1 else Sum(tuple(terms))
        return TableAccelerationField(motion=self)


@final
@dataclass(frozen=True)
class TableAccelerationField(Excitation):
    """f_x(t_bar) = -X''(t_bar / sqrt(g/l)) / (g theta0): a shake table's acceleration as the field on a fixed tank
    (``TableMotion.acceleration``, finite differences). Made by the engines, never read from a scenario."""

    kind: ClassVar[str] = "table-acceleration"
    motion: TableMotion = None

    def force(self, t: float) -> tuple[float, float]:
        P = self.motion.physical
        return -self.motion.acceleration(t / P.time_scale) / (P.g * P.theta0), 0.0

    def to_spec(self):
        return {"kind": self.kind, "of": self.motion.excitation.to_spec()}

    def describe(self) -> str:
        return f"-d2/dt2 of [{self.motion.excitation.describe()}]"


def table_motion(excitation, physical, smooth: bool = True) -> TableMotion:
    """The checked motion of a shake table: ``excitation`` bound to the rig ``physical`` (PhysicalParams), or None.
    Refuses (one line each) a dimensionless excitation, a y-axis term, and, where X'' is needed (``smooth``, the
    pendulum engines), a piecewise-linear profile; the liquid engine needs X' alone (``smooth=False``)."""
    if isinstance(excitation, NoExcitation) or (excitation is not None and excitation.is_zero):
        excitation = None
    _check_excitation(excitation, smooth)
    harmonics = None if excitation is None else _harmonic_terms(excitation)
    return TableMotion(excitation=excitation, physical=physical, h=FD_STEP / physical.time_scale,
                       harmonics=None if harmonics is None else tuple(harmonics))
