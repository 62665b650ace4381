"""Model parameters: the paper's dimensionless set and the physical set in SI units.

The two sets map onto each other through eqs. (12)-(13) of the paper; going from
dimensionless to physical needs a physical scale (total mass M, rod length L, gravity g).
Both maps are exact to rounding, both ways.

Every field is checked where the value is made: a non-physical value raises
``ValueError`` naming the field, echoing the value and stating what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

from sloshval.core.errors import InputError

__all__ = [
    "DimensionlessParams",
    "PhysicalParams",
    "Scale",
    "DEFAULT_SCALE",
    "N_MAX",
    "P_MAX",
    "resolve_params",
]

#: Largest wall exponent n and damping exponent p. The exponents 2n - 1 and 2p then stay below
#: 2^31: exact in a float64 (the model's custom numeric, the power in every engine) and in a
#: 32-bit int, and 2n - 1 stays odd (a float64 above 2^53 is always even, which would turn the
#: wall force's sign). The compiled plugin refuses anything outside [1, N_MAX] and [0, P_MAX]
#: too. A large n also needs a small timestep; the MuJoCo engine chooses it from n.
N_MAX = 2**30
P_MAX = 2**30


#: the mass ratio m/M kept this far from 0 and 1: 1 - mu and mu itself keep 7 digits or more
MU_MIN = 1e-9
#: the frequency ratio: nu^2 = 1e-8 still holds 8 digits next to 1 in 1 + nu^2
NU_RANGE = (1e-4, 1e4)


#: the SI ranges of a rig's masses, lengths and gravity: a milligram to a million tonnes, a micrometre to a
#: thousand kilometres; beyond them no rig, and the derived values (k ~ M L g, the engines' inertias ~ M L^2)
#: leave the range of a double or of its rounding (a scale of 1e-308 kg made the integration crawl for ever)
MASS_RANGE = (1e-6, 1e12)
LENGTH_RANGE = (1e-6, 1e6)
G_RANGE = (1e-6, 1e6)
_SI_RANGES = {"M": (MASS_RANGE, "kg"), "L": (LENGTH_RANGE, "m"), "l": (LENGTH_RANGE, "m"), "g": (G_RANGE, "m/s^2")}


def _si(name: str, value) -> float:
    """A positive SI value of ``_SI_RANGES``, within its range."""
    v = _positive(name, value)
    (lo, hi), unit = _SI_RANGES[name]
    if not lo <= v <= hi:
        raise InputError(f"`{name}` must lie in [{lo:g}, {hi:g}] {unit}, got {value!r}", name, value)
    return v


def _finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"`{name}` must be a finite real number, got {value!r} ({type(value).__name__})")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"`{name}` must be a finite real number, got {value!r}")
    return v


def _integer(name: str, value, minimum: int, maximum: int | None = None) -> int:
    allowed = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"`{name}` must be an integer {allowed}, got {value!r} ({type(value).__name__})")
    try:
        whole = math.isfinite(float(value)) and float(value) == int(value)
    except OverflowError:  # an int too large for a float
        whole = False
    if not whole or int(value) < minimum or (maximum is not None and int(value) > maximum):
        raise InputError(f"`{name}` must be an integer {allowed}, got {value!r}")
    return int(value)


def _positive(name: str, value) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise InputError(f"`{name}` must be > 0, got {value!r}")
    return v


def _nonnegative(name: str, value) -> float:
    v = _finite(name, value)
    if v < 0.0:
        raise InputError(f"`{name}` must be >= 0, got {value!r}")
    return v


def _theta0(value) -> float:
    v = _finite("theta0", value)
    if not 0.0 < v < math.pi / 2:
        raise InputError(f"`theta0` must lie in (0, pi/2) rad, got {value!r}")
    return v


@dataclass(frozen=True)
class Scale:
    """Physical scale that turns a dimensionless set into SI units (docs/design.md)."""

    M: float = 2.0  #: total mass of the tank with its liquid [kg]
    L: float = 1.0  #: rod length [m]
    g: float = 9.81  #: gravitational acceleration [m/s^2]

    def __post_init__(self):
        for name in ("M", "L", "g"):
            object.__setattr__(self, name, _si(name, getattr(self, name)))


DEFAULT_SCALE = Scale()


@dataclass(frozen=True)
class DimensionlessParams:
    """The paper's dimensionless parameters (eqs. 12-13).

    beta = b/(L m g theta0), lam = l/L, mu = m/M, nu = sqrt(lam (k/(M L g) - 1)),
    2 delta1 = d sqrt(g/l)/(L m g), 2 delta2 = c sqrt(g/l)/(L m g); n and p are the
    exponents of the wall force (2n - 1) and of the localised damping (2p).
    theta0 [rad] is the wall angle; it enters only the geometric (full) model.
    """

    beta: float = 1.0
    lam: float = 0.5
    mu: float = 0.5
    nu: float = 1.0
    n: int = 6
    p: int = 0
    delta1: float = 0.0
    delta2: float = 0.0
    theta0: float = 0.1

    def __post_init__(self):
        s = object.__setattr__
        s(self, "beta", _nonnegative("beta", self.beta))
        s(self, "lam", _positive("lam", self.lam))
        mu = _finite("mu", self.mu)
        if not 0.0 < mu < 1.0:
            raise InputError(f"`mu` must lie in (0, 1) (m/M: the sloshing mass is part of the total), got {self.mu!r}")
        if not MU_MIN <= mu <= 1.0 - MU_MIN:
            raise InputError(f"`mu` must lie in (0, 1) and within [{MU_MIN:g}, 1 - {MU_MIN:g}] (closer to 0 or 1 the "
                             f"pendulum's mass or the tank's is lost to rounding in 1 - mu), got {self.mu!r}")
        s(self, "mu", mu)
        nu = _finite("nu", self.nu)
        if nu <= 0.0:
            raise InputError(
                f"`nu` must be > 0 (nu^2 = lam (k/(M L g) - 1) > 0; otherwise k <= M L g and the rig "
                f"is an unstable inverted pendulum), got {self.nu!r}"
            )
        if not NU_RANGE[0] <= nu <= NU_RANGE[1]:
            raise InputError(f"`nu` must lie in [{NU_RANGE[0]:g}, {NU_RANGE[1]:g}] (the linear frequencies solve "
                             f"w^4 - (1 + nu^2)/(1 - mu) w^2 + nu^2/(1 - mu) = 0: beyond it nu^2 or 1/nu^2 is below "
                             f"the rounding of 1 + nu^2), got {self.nu!r}")
        s(self, "nu", nu)
        s(self, "n", _integer("n", self.n, 1, N_MAX))
        s(self, "p", _integer("p", self.p, 0, P_MAX))
        s(self, "delta1", _nonnegative("delta1", self.delta1))
        s(self, "delta2", _nonnegative("delta2", self.delta2))
        s(self, "theta0", _theta0(self.theta0))
        # The paper (after eq. 35) asks for m l != M L so that det B = 1/(lam mu) - 1 != 0. For B as
        # printed in eq. (15), det B = lam/(lam mu) - 1 = 1/mu - 1 > 0 whenever 0 < mu < 1, and the
        # mass matrix of eqs. (8)-(9) has det = l^2 L^2 m (M - m) > 0: that condition is spurious
        # (tests/model/test_params.py::test_det_B_is_positive_even_when_ml_equals_ML), so it is not imposed.

    def replace(self, **changes) -> DimensionlessParams:
        return dataclasses.replace(self, **changes)

    def to_physical(self, scale: Scale = DEFAULT_SCALE, J_rod: float = 0.0, J_bob: float = 0.0) -> PhysicalParams:
        """Physical parameters in SI for this set on the given scale (eqs. 12-13 inverted)."""
        M, L, g = scale.M, scale.L, scale.g
        m = self.mu * M
        l = self.lam * L
        k = M * L * g * (1.0 + self.nu**2 / self.lam)
        b = self.beta * L * m * g * self.theta0
        w = math.sqrt(g / l)
        d = 2.0 * self.delta1 * L * m * g / w
        c = 2.0 * self.delta2 * L * m * g / w
        try:
            return PhysicalParams(M=M, m=m, L=L, l=l, k=k, b=b, c=c, d=d, theta0=self.theta0, g=g,
                                  n=self.n, p=self.p, J_rod=J_rod, J_bob=J_bob)
        except InputError as exc:  # a derived SI value out of range: blamed on what the user gave
            raise _blamed(exc, _SI_FROM, "SI", lambda f: getattr(scale if f in ("M", "L", "g") else self, f)) from None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class PhysicalParams:
    """The rig of the paper's Fig. 2 in SI units.

    The paper's rods are massless and its bob a point mass. A MuJoCo body needs positive
    inertia, so two small inertias can be added: ``J_rod`` to the L^2 M term of eq. (9)
    and ``J_bob`` to the l^2 m term of eq. (8). Both are 0 in the paper's limit.
    """

    M: float = 2.0  #: total mass of tank and liquid [kg]
    m: float = 1.0  #: sloshing (pendulum) mass [kg]
    L: float = 1.0  #: rod length [m]
    l: float = 0.5  #: pendulum length [m]
    k: float = 58.86  #: total torsional stiffness of the rod springs [N m/rad]
    b: float = 0.981  #: wall-force coefficient of eq. (2) [N m]
    c: float = 0.0  #: linear viscous damping of the rods [N m s/rad]
    d: float = 0.0  #: localised pendulum damping coefficient of eq. (3) [N m s/rad]
    theta0: float = 0.1  #: wall angle [rad]
    g: float = 9.81  #: gravitational acceleration [m/s^2]
    n: int = 6  #: wall-force exponent: force ~ (theta/theta0)^(2n-1)
    p: int = 0  #: damping exponent: force ~ (theta/theta0)^(2p) dtheta/dt
    J_rod: float = 0.0  #: extra inertia about the rod hinges [kg m^2]
    J_bob: float = 0.0  #: extra inertia of the pendulum about its hinge [kg m^2]

    def __post_init__(self):
        s = object.__setattr__
        for name in ("m", "k"):
            s(self, name, _positive(name, getattr(self, name)))
        for name in ("M", "L", "l", "g"):
            s(self, name, _si(name, getattr(self, name)))
        for name in ("b", "c", "d", "J_rod", "J_bob"):
            s(self, name, _nonnegative(name, getattr(self, name)))
        s(self, "theta0", _theta0(self.theta0))
        s(self, "n", _integer("n", self.n, 1, N_MAX))
        s(self, "p", _integer("p", self.p, 0, P_MAX))
        if not self.m < self.M:
            raise InputError(f"`m` must be < `M` (M is the total mass, tank plus liquid), "
                             f"got m={self.m!r}, M={self.M!r}")
        if not self.k > self.M * self.L * self.g:
            raise InputError(
                f"`k` must be > M L g = {self.M * self.L * self.g!r} N m/rad (else the rig is an unstable "
                f"inverted pendulum: nu^2 <= 0), got {self.k!r}"
            )

    def replace(self, **changes) -> PhysicalParams:
        return dataclasses.replace(self, **changes)

    @property
    def scale(self) -> Scale:
        return Scale(M=self.M, L=self.L, g=self.g)

    @property
    def time_scale(self) -> float:
        """sqrt(g/l) [1/s]: t_bar = time_scale * t."""
        return math.sqrt(self.g / self.l)

    def to_dimensionless(self) -> DimensionlessParams:
        """The paper's dimensionless set (eqs. 12-13). J_rod and J_bob have no counterpart."""
        lam = self.l / self.L
        mu = self.m / self.M
        w = self.time_scale
        try:
            return DimensionlessParams(
                beta=self.b / (self.L * self.m * self.g * self.theta0),
                lam=lam,
                mu=mu,
                nu=math.sqrt(lam * (self.k / (self.M * self.L * self.g) - 1.0)),
                n=self.n,
                p=self.p,
                delta1=self.d * w / (2.0 * self.L * self.m * self.g),
                delta2=self.c * w / (2.0 * self.L * self.m * self.g),
                theta0=self.theta0,
            )
        except InputError as exc:  # a derived value out of range: blamed on the SI values the user wrote
            raise _blamed(exc, _DERIVED, "dimensionless", lambda f: getattr(self, f)) from None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


#: the dimensionless values that PhysicalParams.to_dimensionless derives: the SI fields they come from, the formula
_DERIVED = {"beta": (("b", "L", "m", "g", "theta0"), "b/(L m g theta0)"), "lam": (("l", "L"), "l/L"),
            "mu": (("m", "M"), "m/M"), "nu": (("k", "M", "L", "g", "l"), "sqrt(l/L (k/(M L g) - 1))"),
            "delta1": (("d", "L", "m", "g", "l"), "d sqrt(g/l)/(2 L m g)"),
            "delta2": (("c", "L", "m", "g", "l"), "c sqrt(g/l)/(2 L m g)")}


def _blamed(exc: InputError, derived: dict, kind: str, value_of) -> InputError:
    """``exc`` about a derived value (a key of ``derived``: name -> (the fields it comes from, its formula)) said
    as the fields the user gave, ``value_of(field)``; ``exc`` itself when it names no derived value."""
    name = exc.field if exc.field in derived else next((k for k in derived if f"`{k}`" in str(exc)), None)
    if name is None:
        return exc
    fields, formula = derived[name]
    given = ", ".join(f"{f} = {value_of(f)!r}" for f in fields)
    text = str(exc).replace(f"`{name}`", f"the {kind} {name}", 1)
    return InputError(f"`{fields[0]}`: {given} give {name} = {formula}, out of range: {text}", fields[0],
                      value_of(fields[0]))


#: the SI values that DimensionlessParams.to_physical derives on a scale: what they come from, the formula
_SI_FROM = {"m": (("mu", "M"), "mu M"), "l": (("lam", "L"), "lam L"),
            "k": (("nu", "lam", "M", "L", "g"), "M L g (1 + nu^2/lam)"),
            "b": (("beta", "L", "g", "theta0"), "beta L m g theta0"),
            "d": (("delta1", "L", "g"), "2 delta1 L m g sqrt(l/g)"),
            "c": (("delta2", "L", "g"), "2 delta2 L m g sqrt(l/g)")}


def resolve_params(params, scale: Scale = DEFAULT_SCALE) -> tuple[DimensionlessParams, PhysicalParams]:
    """(dimensionless, physical) for ``params`` given either way: the one unit conversion of every engine.

    DimensionlessParams go to SI on ``scale`` (paper limit: no rod or bob inertia); PhysicalParams
    keep their own scale and inertias (``scale`` is then not used).
    """
    if isinstance(params, PhysicalParams):
        return params.to_dimensionless(), params
    if isinstance(params, DimensionlessParams):
        if not isinstance(scale, Scale):
            raise TypeError(f"`scale` must be a Scale, got {type(scale).__name__}")
        return params, params.to_physical(scale)
    raise TypeError(f"`params` must be DimensionlessParams or PhysicalParams, got {type(params).__name__}")
