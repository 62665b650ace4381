"""From a real tank to the paper's pendulum: geometry and fill level to m, l and theta0.

The paper's pendulum (mass m, length l, walls at +-theta0) is the equivalent mechanical model of
the liquid's first lateral sloshing mode of linear potential theory. This module computes it for
three tank shapes, the excitation always horizontal:

* ``rectangular``: length ``a`` along the excitation, ``width`` across it, ``height``;
* ``upright-cylinder``: vertical axis, ``radius``, ``height``;
* ``horizontal-cylinder``: horizontal axis across the excitation (a road tanker in a lane change),
  ``radius``, ``length`` along the axis.

Closed forms (rectangular and upright cylinder; first antisymmetric mode, liquid depth h,
m_F the liquid mass): the natural frequencies of Ibrahim, *Liquid Sloshing Dynamics* (2005),
ch. 1, and the pendulum analogue of Abramson (ed.), NASA SP-106 (1966), ch. 6 (Graham &
Rodriguez's model of the rectangular tank; the cylinder's after Bauer)::

    rectangular:  omega1^2 = (g pi/a) tanh(pi h/a),
                  m1/m_F = 8 tanh(pi h/a) / (pi^3 h/a)
    upright:      omega1^2 = (g xi/R) tanh(xi h/R),  xi = 1.8412 (first zero of J1'),
                  m1/m_F = 2 tanh(xi h/R) / (xi (xi^2 - 1) h/R)

and in both l = g/omega1^2. The horizontal cylinder has no closed form: its circular segment is
solved by finite elements (``sloshval.tank.fem``), the sloshing mass from the same mode.

theta0 from the clearance (an approximation, stated with every result): the free surface is taken
as a plane that stays perpendicular to the pendulum, so that at pendulum angle theta it is tilted
by theta; the liquid volume is kept; theta0 is the tilt at which that plane first reaches the tank's
top (the roof of a rectangular or upright tank, the crown of a horizontal cylinder). For the
horizontal cylinder the tilted surface is the chord turned about the axis (exactly area-keeping),
so theta0 = arccos(2 r - 1) with r the fill ratio: it reaches the crown below pi/2 only when the tank
is more than half full.

Bad geometry raises ``ValueError`` with one line naming the field, echoing the value and saying
what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from dataclasses import dataclass

from sloshval.core.checks import refuse_unknown, show
from sloshval.core.errors import InputError
from sloshval.model.params import G_RANGE, LENGTH_RANGE, PhysicalParams

__all__ = ["Tank", "TankModel", "tank_model", "SHAPES", "XI_11", "TANK_KEYS", "RIG_KEYS", "TankTables",
           "tank_tables", "set_tank_value", "with_tank_value", "THETA0_APPROXIMATION"]

SHAPES = ("rectangular", "upright-cylinder", "horizontal-cylinder")
#: first zero of J1' (upright cylinder, first lateral mode; scipy.special.jnp_zeros(1, 1), held to it by a
#: test: written out so that `sloshval --help` does not load scipy)
XI_11 = 1.8411837813406593
WATER = 1000.0  #: kg/m^3
#: sizes each shape needs (all others are refused for it)
SIZES = {
    "rectangular": ("length", "width", "height"),
    "upright-cylinder": ("radius", "height"),
    "horizontal-cylinder": ("radius", "length"),
}
THETA0_APPROXIMATION = (
    "planar free surface tilted with the pendulum (perpendicular to it), liquid volume kept; theta0 is the "
    "tilt at which it first reaches the tank's top (roof; crown of a horizontal cylinder)")


#: the ranges a tank's inputs take [SI]: lengths and g as the rig's (sloshval.model.params), a density from a
#: thousandth of water's to a thousand times it; beyond them no tank, and every derived quantity (m_liquid ~
#: rho a^3, omega1^2 ~ g/a, l ~ a) stays a finite, normal float: 1e308 is refused, never turned into m = inf
SIZE_RANGE = LENGTH_RANGE
DENSITY_RANGE = (1e-3, 1e6)


def _within(name: str, value: float, bounds: tuple[float, float], unit: str, what: str, shown) -> float:
    lo, hi = bounds
    if not lo <= value <= hi:
        raise InputError(f"`{name}` must lie in [{lo:g}, {hi:g}] {unit} ({what}), got {shown!r}", name, shown)
    return value


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise InputError(f"`{name}` must be a finite number, got {value!r}")
    return float(value)


def _size(name: str, value, what: str = "a tank size") -> float:
    v = _real(name, value)
    if v <= 0.0:
        raise InputError(f"`{name}` must be > 0 m ({what}), got {value!r}")
    return _within(name, v, SIZE_RANGE, "m", what, value)


@dataclass(frozen=True)
class Tank:
    """A rigid tank partly filled with liquid (SI units). Give ``fill_ratio`` or ``fill_depth``.

    fill_ratio is depth over height (rectangular, upright cylinder) or over the diameter
    (horizontal cylinder). The excitation is along ``length`` for a rectangular tank and across the
    axis for a horizontal cylinder.
    """

    shape: str
    length: float | None = None  #: [m] rectangular: along the excitation; horizontal cylinder: its axis
    width: float | None = None  #: [m] rectangular: across the excitation
    height: float | None = None  #: [m] rectangular, upright cylinder
    radius: float | None = None  #: [m] cylinders
    fill_ratio: float | None = None  #: liquid depth over the tank's height (or diameter)
    fill_depth: float | None = None  #: [m] liquid depth
    density: float = WATER  #: [kg/m^3] of the liquid

    def __post_init__(self):
        s = object.__setattr__
        if self.shape not in SHAPES:
            raise InputError(f"`shape` must be one of {', '.join(SHAPES)}, got {self.shape!r}")
        need = SIZES[self.shape]
        for name in ("length", "width", "height", "radius"):
            value = getattr(self, name)
            if name in need:
                if value is None:
                    raise InputError(f"the {self.shape} tank needs `{name}` (it takes {', '.join(need)})")
                s(self, name, _size(name, value))
            elif value is not None:
                raise InputError(f"`{name}` does not describe a {self.shape} tank (it takes {', '.join(need)}), "
                                 f"got {name}={value!r}")
        d = _real("density", self.density)
        if d <= 0.0:
            raise InputError(f"`density` must be > 0 kg/m^3, got {self.density!r}")
        s(self, "density", _within("density", d, DENSITY_RANGE, "kg/m^3", "a liquid's density", self.density))
        if (self.fill_ratio is None) == (self.fill_depth is None):
            raise InputError("give one of `fill_ratio` (depth over the tank's height or diameter) or `fill_depth` "
                             f"[m], got fill_ratio={self.fill_ratio!r}, fill_depth={self.fill_depth!r}")
        top = self.top
        if self.fill_depth is not None:
            depth = _real("fill_depth", self.fill_depth)
            if not 0.0 < depth < top:
                raise InputError(f"`fill_depth` must lie in (0, {top:g}) m (empty to full; at {top:g} m the clearance "
                                 f"to the top is zero), got {self.fill_depth!r}")
            s(self, "fill_depth", depth)
            s(self, "fill_ratio", depth / top)
        else:
            ratio = _real("fill_ratio", self.fill_ratio)
            if not 0.0 < ratio < 1.0:
                raise InputError(f"`fill_ratio` must lie in (0, 1) (empty to full; at 1 the clearance to the top is "
                                 f"zero), got {self.fill_ratio!r}")
            s(self, "fill_ratio", ratio)
            s(self, "fill_depth", ratio * top)
        if self.shape == "horizontal-cylinder":
            from sloshval.tank.fem import SEGMENT_FILL_RANGE  # noqa: PLC0415  (defers scipy: sloshval.tank.fem loads it)

            lo, hi = SEGMENT_FILL_RANGE
            if not lo <= self.fill_ratio <= hi:
                raise InputError(f"`fill_ratio` of a horizontal cylinder must lie in [{lo}, {hi}] (the range of the "
                                 f"circular-segment solver), got {self.fill_ratio!r}")

    @property
    def top(self) -> float:
        """Inner height of the tank [m] (the diameter of a horizontal cylinder)."""
        return 2.0 * self.radius if self.shape == "horizontal-cylinder" else self.height

    @property
    def volume(self) -> float:
        """Liquid volume [m^3]."""
        h = self.fill_depth
        if self.shape == "rectangular":
            return self.length * self.width * h
        if self.shape == "upright-cylinder":
            return math.pi * self.radius**2 * h
        R = self.radius
        beta = math.acos(1.0 - h / R)  # half-angle of the wetted arc
        return self.length * R * R * (beta - math.sin(beta) * math.cos(beta))

    @property
    def m_liquid(self) -> float:
        return self.density * self.volume

    def replace(self, **changes) -> Tank:
        if "fill_ratio" in changes and "fill_depth" not in changes:
            changes["fill_depth"] = None
        if "fill_depth" in changes and "fill_ratio" not in changes:
            changes["fill_ratio"] = None
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclass(frozen=True)
class TankModel:
    """The first lateral sloshing mode as the paper's pendulum (SI units)."""

    tank: Tank
    m_liquid: float  #: liquid mass [kg]
    m: float  #: sloshing (pendulum) mass [kg]
    m_rigid: float  #: the liquid that moves rigidly with the tank, m_liquid - m [kg]
    omega1: float  #: first lateral sloshing frequency [rad/s]
    l: float  #: pendulum length g/omega1^2 [m]
    theta0: float  #: wall angle from the clearance [rad] (THETA0_APPROXIMATION)
    g: float  #: gravitational acceleration [m/s^2]
    method: str  #: closed form (with its source) or the finite-element solve
    details: dict  #: solver numbers (FEM: element size, nodes, error estimate)

    @property
    def theta0_usable(self) -> bool:
        """theta0 < pi/2: the wall angle the paper's model accepts."""
        return self.theta0 < math.pi / 2

    def as_dict(self) -> dict:
        return {
            "shape": self.tank.shape, "tank": self.tank.as_dict(), "fill_ratio": self.tank.fill_ratio,
            "fill_depth": self.tank.fill_depth, "m_liquid": self.m_liquid, "m": self.m, "m_rigid": self.m_rigid,
            "omega1": self.omega1, "l": self.l, "theta0": self.theta0, "theta0_usable": self.theta0_usable,
            "theta0_approximation": THETA0_APPROXIMATION, "g": self.g, "method": self.method,
            "details": dict(self.details),
        }


def _theta0(tank: Tank) -> float:
    """Tilt at which the volume-keeping planar free surface first reaches the tank's top."""
    h, H = tank.fill_depth, tank.top
    if tank.shape == "horizontal-cylinder":
        # the chord turned by theta about the axis keeps the segment's area; its raised end reaches the
        # crown when theta = pi - beta, beta = arccos(1 - 2 r) the wetted half-angle
        return math.acos(2.0 * tank.fill_ratio - 1.0)
    c = H - h  # clearance
    if tank.shape == "rectangular":
        a = tank.length
        if c <= h:  # turning about the centre line keeps the volume and wets no more than the bottom
            return math.atan(2.0 * c / a)
        # the surface reaches the bottom first: the liquid is a wedge of height H at the wall, area h a
        return math.atan(H * H / (2.0 * h * a))
    R = tank.radius
    if c <= h:  # turning about a diameter keeps the volume
        return math.atan(c / R)

    # the plane through the rim's top at x = R, z = H - (R - x) tan(theta), cut off by the bottom at
    # x0 = R - H/tan(theta): volume = int_x0^R 2 sqrt(R^2 - x^2) z(x) dx, in closed form
    def F0(x):  # int sqrt(R^2 - x^2) dx
        return 0.5 * (x * math.sqrt(max(R * R - x * x, 0.0)) + R * R * math.asin(max(-1.0, min(1.0, x / R))))

    def F1(x):  # int x sqrt(R^2 - x^2) dx
        return -max(R * R - x * x, 0.0) ** 1.5 / 3.0

    def volume(t: float) -> float:
        x0 = max(-R, R - H / t)
        return 2.0 * ((H - R * t) * (F0(R) - F0(x0)) + t * (F1(R) - F1(x0)))

    from scipy.optimize import brentq  # noqa: PLC0415  (defers scipy)

    target = math.pi * R * R * h
    return math.atan(brentq(lambda t: volume(t) - target, 1e-12, 1e12, xtol=1e-14, rtol=1e-13))


def tank_model(tank: Tank, g: float = 9.81, n: int = 16) -> TankModel:
    """The pendulum of ``tank``'s first lateral sloshing mode. ``n`` sets the horizontal cylinder's
    finite-element size: min(depth, free-surface half-width)/n (then halved, and extrapolated)."""
    if not isinstance(tank, Tank):
        raise InputError(f"`tank` must be a Tank, got {type(tank).__name__}")
    g = _real("g", g)
    if g <= 0.0:
        raise InputError(f"`g` must be > 0 m/s^2, got {g!r}")
    _within("g", g, G_RANGE, "m/s^2", "a gravitational acceleration", g)
    h = tank.fill_depth
    mF = tank.m_liquid
    details: dict = {}
    if tank.shape == "rectangular":
        a = tank.length
        q = math.pi * h / a
        omega2 = g * math.pi / a * math.tanh(q)
        m = mF * 8.0 * math.tanh(q) / (math.pi**3 * h / a)
        method = ("closed form: omega1^2 = (g pi/a) tanh(pi h/a), m1/m_F = 8 tanh(pi h/a)/(pi^3 h/a) "
                  "(NASA SP-106 ch. 6; Ibrahim 2005 ch. 1)")
    elif tank.shape == "upright-cylinder":
        R = tank.radius
        q = XI_11 * h / R
        omega2 = g * XI_11 / R * math.tanh(q)
        m = mF * 2.0 * math.tanh(q) / (XI_11 * (XI_11**2 - 1.0) * h / R)
        method = ("closed form: omega1^2 = (g xi/R) tanh(xi h/R), m1/m_F = 2 tanh(xi h/R)/(xi (xi^2-1) h/R), "
                  "xi = 1.8412 (NASA SP-106 ch. 6; Ibrahim 2005 ch. 1)")
    else:
        from sloshval.tank.fem import segment_mode  # noqa: PLC0415  (defers scipy: sloshval.tank.fem loads it)

        R = tank.radius
        res = segment_mode(tank.fill_ratio, radius=1.0, n=n)  # unit radius: kappa in 1/R, mass in R^2
        omega2 = g * res.kappa / R
        m = tank.density * tank.length * R * R * res.mass_per_rho
        method = ("finite elements: P1 triangles on the circular segment, K psi = kappa M_F psi by eigsh "
                  "(shift-invert), meshes h and h/2 Richardson-extrapolated")
        details = {"kappa_R": res.kappa, "kappa_R_error_estimate": res.kappa_error, "h_over_R": res.h,
                   "nodes_fine": res.nodes}
    if not m > 1e-9 * mF:
        raise InputError(f"the first lateral mode of this {tank.shape} tank has no sloshing mass "
                         f"(m = {m!r} kg of m_liquid = {mF!r} kg)")
    omega1 = math.sqrt(omega2)
    model = TankModel(tank=tank, m_liquid=mF, m=m, m_rigid=mF - m, omega1=omega1, l=g / omega2,
                      theta0=_theta0(tank), g=g, method=method, details=details)
    for name in ("m_liquid", "m", "omega1", "l", "theta0"):  # inside the ranges above these hold; never printed if not
        value = getattr(model, name)
        if not (math.isfinite(value) and value > 0.0) or not model.m_rigid >= 0.0:
            raise InputError(f"this {tank.shape} tank gives {name} = {value!r}: its inputs ({tank.as_dict()}, "
                             f"g = {g!r}) lie where the model's numbers overflow or vanish")
    return model


# ----------------------------------------------------------------------------------------------
# The [tank] scenario table with the rig's own data ([rig])

#: keys of the [tank] table: the Tank's fields, and an optional theta0 [rad] that replaces the clearance estimate
TANK_KEYS = tuple(f.name for f in dataclasses.fields(Tank)) + ("theta0",)
#: keys of the [rig] table
RIG_KEYS = ("M_empty", "L", "k", "g", "beta", "b", "n", "p", "delta1", "delta2", "c", "d", "J_rod", "J_bob")
_RIG_HELP = {
    "M_empty": "mass carried by the rods besides the liquid: empty tank and structure [kg]",
    "L": "rod length [m]", "k": "total torsional stiffness of the rod springs [N m/rad]",
}


@dataclass(frozen=True)
class TankTables:
    """A scenario's [tank] and [rig] tables and what they give: the model's parameters."""

    model: TankModel
    params: object  #: DimensionlessParams
    scale: object  #: Scale
    physical: object  #: PhysicalParams
    tables: dict  #: {"tank": {...}, "rig": {...}} as given (a sweep changes a value here and rebuilds)

    def summary(self) -> dict:
        return {"tables": {k: dict(v) for k, v in self.tables.items()}, "model": self.model.as_dict()}


def _pick(rig: dict, physical: str, dimensionless: str):
    if physical in rig and dimensionless in rig:
        raise InputError(f"[rig]: give `{physical}` or `{dimensionless}`, not both")
    return rig.get(physical), rig.get(dimensionless)


def tank_tables(data: dict) -> TankTables | None:
    """The parameters from a scenario's [tank] and [rig] tables; None when it has no [tank].

    [tank] fixes the pendulum (m, l, theta0), so it refuses [params], [physical] and [scale]
    beside it, and l, m, lam, mu, theta0 in [rig]."""

    if "tank" not in data:
        if "rig" in data:
            raise InputError("[rig] goes with [tank] (the rig's data beside a tank's geometry)")
        return None
    for other in ("params", "physical", "scale"):
        if other in data:
            raise InputError(f"[tank] and [{other}] together: [tank] gives the pendulum (l, m, theta0) and [rig] the "
                             f"rest; give the rig's data in [rig], not [{other}]")
    tank_t = data["tank"]
    rig_t = data.get("rig", {})
    if not isinstance(tank_t, dict):
        raise InputError(f"[tank] must be a table, got {tank_t!r}")
    if not isinstance(rig_t, dict):
        raise InputError(f"[rig] must be a table, got {rig_t!r}")
    for key in ("l", "m", "lam", "mu", "theta0"):
        if key in rig_t:
            raise InputError(f"[rig] `{key}` together with [tank]: the tank gives the pendulum's l, m and theta0 "
                             "(an explicit theta0 goes in [tank])")
    refuse_unknown("[tank]", tank_t, TANK_KEYS)
    refuse_unknown("[rig]", rig_t, RIG_KEYS)
    try:
        tank = Tank(**{k: v for k, v in tank_t.items() if k != "theta0"})
    except (TypeError, ValueError) as exc:
        raise InputError(f"[tank]: {exc}") from None
    g = rig_t.get("g", 9.81)
    try:
        model = tank_model(tank, g=g)
    except ValueError as exc:
        raise InputError(f"[tank]: {exc}") from None
    theta0 = model.theta0
    if "theta0" in tank_t:
        theta0 = _real("[tank] theta0", tank_t["theta0"])
        if not 0.0 < theta0 < math.pi / 2:  # checked here: the [rig] conversion below would be blamed for it
            raise InputError(f"[tank] theta0 must lie in (0, pi/2) rad (the wall angle), got {show(tank_t['theta0'])}")
    elif not model.theta0_usable:
        raise InputError(f"[tank]: the clearance gives theta0 = {theta0:.6g} rad >= pi/2 ({THETA0_APPROXIMATION}; a "
                         f"horizontal cylinder reaches its crown below pi/2 only when more than half full, fill_ratio "
                         f"{tank.fill_ratio:g}); give [tank] theta0 explicitly")
    for key in ("M_empty", "L", "k"):
        if key not in rig_t:
            raise InputError(f"[rig] `{key}` is missing ({_RIG_HELP[key]})")
    M_empty = _real("[rig] M_empty", rig_t["M_empty"])
    if M_empty <= 0.0:
        raise InputError(f"[rig] `M_empty` must be > 0 kg ({_RIG_HELP['M_empty']}), got {rig_t['M_empty']!r}")
    L = rig_t["L"]
    m, l = model.m, model.l
    b, beta = _pick(rig_t, "b", "beta")
    d, delta1 = _pick(rig_t, "d", "delta1")
    c, delta2 = _pick(rig_t, "c", "delta2")
    try:
        L = _size("L", L, "the rod length")
        w = math.sqrt(model.g / l)
        if b is None:
            b = _real("beta", 1.0 if beta is None else beta) * L * m * model.g * theta0
        if d is None:
            d = 2.0 * _real("delta1", 0.0 if delta1 is None else delta1) * L * m * model.g / w
        if c is None:
            c = 2.0 * _real("delta2", 0.0 if delta2 is None else delta2) * L * m * model.g / w
        physical = PhysicalParams(M=M_empty + model.m_liquid, m=m, L=L, l=l, k=rig_t["k"], b=b, c=c, d=d,
                                  theta0=theta0, g=model.g, n=rig_t.get("n", 6), p=rig_t.get("p", 0),
                                  J_rod=rig_t.get("J_rod", 0.0), J_bob=rig_t.get("J_bob", 0.0))
        params = physical.to_dimensionless()
    except ValueError as exc:
        derived = re.search(r"`(m|M|l)`|\b(m|M|l) = ", str(exc))
        note = (" (m and l are the pendulum of the [tank], M is [rig] M_empty plus the liquid's mass)" if derived
                else "")
        raise InputError(f"[rig]: {exc}{note}") from None
    return TankTables(model=model, params=params, scale=physical.scale, physical=physical,
                      tables={"tank": dict(tank_t), "rig": dict(rig_t)})


def set_tank_value(data: dict, key: str, value) -> dict:
    """A copy of the scenario tables ``data`` with [tank] ``key`` set to ``value`` (the path
    ``tank.<key>`` of a sweep). Setting fill_ratio drops a fill_depth and the reverse, so that a
    sweep over either works on a table that gave the other."""
    if "tank" not in data:
        raise InputError(f"`tank.{key}`: the scenario has no [tank] table")
    if key not in TANK_KEYS:
        raise InputError(f"`tank.{key}`: unknown [tank] key; allowed: {', '.join(TANK_KEYS)}")
    out = dict(data)
    tank = dict(data["tank"])
    tank[key] = value
    if key == "fill_ratio":
        tank.pop("fill_depth", None)
    elif key == "fill_depth":
        tank.pop("fill_ratio", None)
    out["tank"] = tank
    return out


def with_tank_value(scenario, key: str, value):
    """``scenario`` (built from [tank] and [rig]) with [tank] ``key`` set to ``value`` and the model's
    parameters rebuilt from the tank: the path ``tank.<key>`` of a sweep (``tank.fill_ratio``)."""
    if getattr(scenario, "tank", None) is None:
        raise InputError(f"`tank.{key}`: scenario {getattr(scenario, 'name', scenario)!r} has no [tank] table")
    tables = tank_tables(set_tank_value(scenario.tank["tables"], key, value))
    return scenario.replace(params=tables.params, scale=tables.scale, tank=tables.summary())


#: the dimensionless parameters that a [tank] fixes through its pendulum (m, l, theta0), each with
#: how: a sweep or fit that set one of them directly would silently replace the tank's pendulum
TANK_DEFINED_PARAMS = {
    "lam": "lam = l/L with l the tank's pendulum length",
    "mu": "mu = m/M with m the tank's moving liquid mass and M = M_empty + the liquid",
    "nu": "nu = omega_L/omega_l with omega_l = sqrt(g/l) of the tank's pendulum and M including the liquid",
    "theta0": "theta0 from the tank's clearance (or [tank] theta0)",
}


def tank_defined_param(scenario, name: str) -> str | None:
    """How the [tank] of ``scenario`` fixes the parameter ``name``, or None (no [tank], or a
    parameter the [rig] gives)."""
    if getattr(scenario, "tank", None) is None:
        return None
    return TANK_DEFINED_PARAMS.get(name)


def tank_path_keys(scenario) -> list[str]:
    """The [tank] values a sweep may vary on ``scenario`` (``tank.<key>``): the shape's sizes, the fill,
    the density, and theta0."""
    shape = scenario.tank["tables"]["tank"]["shape"]
    return [*SIZES.get(shape, ()), "fill_ratio", "fill_depth", "density", "theta0"]
