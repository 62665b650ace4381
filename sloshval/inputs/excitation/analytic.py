"""Excitations in closed form: harmonic, saw-tooth, chirp, pulse and band-limited random.

Each is a smooth (or, for the saw-tooth, the paper's piecewise-linear) function of t_bar given
by its parameters alone, dimensionless already, so it binds to itself. ``excitation_period``
gives the forcing period of the periodic ones (harmonic, saw-tooth, and sums of commensurate
ones).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import ClassVar, final

import numpy as np

from sloshval.core.errors import InputError
from sloshval.inputs.excitation.base import (
    AXIS_FIELD,
    Excitation,
    NoExcitation,
    axis_forces,
    internal_field,
    spec_field,
    validate_fields,
)
from sloshval.model.sawtooth import tau as _tau

__all__ = ["Harmonic", "Sawtooth", "Chirp", "Pulse", "Random", "MAX_RANDOM_COUNT", "excitation_period"]


@final
@dataclass(frozen=True)
class Harmonic(Excitation):
    """amplitude * cos(omega t_bar + phase) on one axis (a vertical one is the paper's eq. 52)."""

    kind: ClassVar[str] = "harmonic"
    axis: str = spec_field(**AXIS_FIELD)
    amplitude: float = spec_field("dimensionless amplitude (f_x or f_y)", "number")
    omega: float = spec_field("dimensionless angular frequency (per unit t_bar)", "nonnegative")
    phase: float = spec_field("phase [rad]", "number", default=0.0)

    def __post_init__(self):
        validate_fields(self)

    def force(self, t: float) -> tuple[float, float]:
        return axis_forces(self.axis, self.amplitude * math.cos(self.omega * t + self.phase))

    def force_array(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        return np.column_stack(axis_forces(self.axis, self.amplitude * np.cos(self.omega * t + self.phase)))


@final
@dataclass(frozen=True)
class Sawtooth(Excitation):
    """p0 * tau(t_bar / a): the paper's saw-tooth force, eq. (61); period 4a."""

    kind: ClassVar[str] = "sawtooth"
    axis: str = spec_field(**AXIS_FIELD)
    p0: float = spec_field("dimensionless amplitude", "number")
    a: float = spec_field("quarter period in t_bar (period 4a)", "positive")

    def __post_init__(self):
        validate_fields(self)

    def force(self, t: float) -> tuple[float, float]:
        # tau inline (sloshval.model.sawtooth) for speed in the integrators' inner loop
        xi = t / self.a
        r = xi - 4.0 * round(xi / 4.0)
        s = 2.0 - r if r > 1.0 else (-2.0 - r if r < -1.0 else r)
        return axis_forces(self.axis, self.p0 * s)

    def force_array(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        return np.column_stack(axis_forces(self.axis, self.p0 * np.asarray(_tau(t / self.a), dtype=float)))


@final
@dataclass(frozen=True)
class Chirp(Excitation):
    """amplitude * cos(psi(t_bar) + phase), a linear frequency sweep.

    The angular frequency psi' is omega_start until t_start, moves linearly to omega_end over
    ``duration`` and stays at omega_end afterwards, so the force has no jump anywhere. With
    omega_end < omega_start the sweep goes down.
    """

    kind: ClassVar[str] = "chirp"
    axis: str = spec_field(**AXIS_FIELD)
    amplitude: float = spec_field("dimensionless amplitude", "number")
    omega_start: float = spec_field("angular frequency before and at the start of the sweep", "nonnegative")
    omega_end: float = spec_field("angular frequency at the end of the sweep and after it", "nonnegative")
    duration: float = spec_field("length of the sweep in t_bar", "positive")
    t_start: float = spec_field("t_bar at which the sweep begins", "number", default=0.0)
    phase: float = spec_field("phase [rad] at t_start", "number", default=0.0)

    def __post_init__(self):
        validate_fields(self)

    def frequency(self, t):
        """Instantaneous angular frequency psi'(t_bar)."""
        s = np.asarray(t, dtype=float) - self.t_start
        w0, w1, T = self.omega_start, self.omega_end, self.duration
        return np.where(s <= 0.0, w0, np.where(s >= T, w1, w0 + (w1 - w0) * s / T))

    def psi(self, t: float) -> float:
        """The phase psi(t_bar) - phase: omega_start s before the sweep, quadratic in it, linear after."""
        s = t - self.t_start
        w0, w1, T = self.omega_start, self.omega_end, self.duration
        if s <= 0.0:
            return w0 * s
        if s >= T:
            return 0.5 * (w0 + w1) * T + w1 * (s - T)
        return w0 * s + 0.5 * (w1 - w0) / T * s * s

    def force(self, t: float) -> tuple[float, float]:
        # the one formula (the array form is the base class's loop over it: the compiled plugin
        # restates this scalar form bit for bit)
        return axis_forces(self.axis, self.amplitude * math.cos(self.psi(t) + self.phase))


def _bump(s: float) -> float:
    """sin^4(pi s) on [0, 1], 0 elsewhere: a pulse whose first three derivatives vanish at its ends."""
    return math.sin(math.pi * s) ** 4 if 0.0 < s < 1.0 else 0.0


@final
@dataclass(frozen=True)
class Pulse(Excitation):
    """A smooth acceleration pulse, or a lane change made of two opposite pulses.

    single:      amplitude * b((t_bar - t_start)/duration)
    lane-change: amplitude * [b(s) - b(s - 1 - gap/duration)], s = (t_bar - t_start)/duration

    with b(s) = sin^4(pi s) on [0, 1] (peak 1 at s = 1/2, three continuous derivatives at the
    ends, so the integrators keep their order). A vehicle acceleration a_base is entered as
    its force on the load, amplitude = -a_base/(g theta0) laterally.
    """

    kind: ClassVar[str] = "pulse"
    amplitude: float = spec_field("dimensionless peak force", "number")
    duration: float = spec_field("length of one pulse in t_bar", "positive")
    t_start: float = spec_field("t_bar at which the (first) pulse begins", "number", default=0.0)
    form: str = spec_field('"single" or "lane-change" (a pulse, then the opposite one)', "choice",
                      default="single", choices=("single", "lane-change"))
    gap: float = spec_field("t_bar between the two pulses of a lane change", "nonnegative", default=0.0)
    axis: str = spec_field(**{**AXIS_FIELD, "default": "x"})

    def __post_init__(self):
        validate_fields(self)

    def force(self, t: float) -> tuple[float, float]:
        # the one formula (the array form is the base class's loop over it)
        s = (t - self.t_start) / self.duration
        v = _bump(s)
        if self.form == "lane-change":
            v -= _bump(s - 1.0 - self.gap / self.duration)
        return axis_forces(self.axis, self.amplitude * v)


#: every evaluation of a random force sums ``count`` cosines, inside the integrators' inner loop: 10^4 of them
#: cost about 0.2 ms a call, so a longer sum makes an ordinary run take hours (and 8 bytes each twice)
MAX_RANDOM_COUNT = 10_000


@final
@dataclass(frozen=True)
class Random(Excitation):
    """Band-limited random excitation, reproducible from its seed.

    A sum of ``count`` cosines, one per equal slice of [omega_min, omega_max], each at a
    seeded random frequency inside its slice with a seeded random phase, all of amplitude
    rms*sqrt(2/count): its mean square over a long time is rms^2. It is a smooth
    deterministic function of time, so the integrators keep their order.
    """

    kind: ClassVar[str] = "random"
    axis: str = spec_field(**AXIS_FIELD)
    rms: float = spec_field("root mean square of the force (dimensionless)", "nonnegative")
    omega_min: float = spec_field("lower edge of the band (angular frequency per unit t_bar)", "nonnegative")
    omega_max: float = spec_field("upper edge of the band", "positive")
    seed: int = spec_field("seed of the frequencies and phases", "seed")
    count: int = spec_field("number of cosines", "count", default=64)
    omegas: np.ndarray = internal_field(init=False)
    phases: np.ndarray = internal_field(init=False)

    def __post_init__(self):
        validate_fields(self)
        if self.count > MAX_RANDOM_COUNT:
            raise InputError(f"`random.count` must be an integer in [1, {MAX_RANDOM_COUNT}] (every force evaluation "
                             f"sums `count` cosines), got {self.count}")
        if not self.omega_max > self.omega_min:
            raise InputError(f"`random.omega_max` must be > `random.omega_min` = {self.omega_min!r}, "
                             f"got {self.omega_max!r}")
        rng = np.random.default_rng(self.seed)
        width = (self.omega_max - self.omega_min) / self.count
        omegas = self.omega_min + width * (np.arange(self.count) + rng.random(self.count))
        phases = 2.0 * np.pi * rng.random(self.count)
        for arr in (omegas, phases):
            arr.setflags(write=False)
        object.__setattr__(self, "omegas", omegas)
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "_amp", self.rms * math.sqrt(2.0 / self.count))

    def force(self, t: float) -> tuple[float, float]:
        return axis_forces(self.axis, self._amp * float(np.sum(np.cos(self.omegas * t + self.phases))))

    def force_array(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        value = np.empty(t.size)
        for start in range(0, t.size, 4096):  # bounded memory for long recordings
            chunk = t[start:start + 4096]
            value[start:start + chunk.size] = self._amp * np.cos(np.outer(chunk, self.omegas) + self.phases).sum(1)
        return np.column_stack(axis_forces(self.axis, value))


# ---------------------------------------------------------------- the period
def _rational_period(periods: list[float]) -> float | None:
    """The common period of commensurate periods (ratios rational with denominators <= 64)."""
    base = periods[0]
    num = []
    for p in periods:
        r = Fraction(p / base).limit_denominator(64)
        if abs(float(r) - p / base) > 1e-9 * (p / base):
            return None
        num.append(r)
    lcm_den = math.lcm(*(r.denominator for r in num))
    ints = [int(r * lcm_den) for r in num]
    return base / lcm_den * math.lcm(*ints)


def excitation_period(excitation) -> float | None:
    """The forcing period in t_bar of a periodic excitation (harmonic, saw-tooth, sums of
    commensurate ones); None for anything else (not periodic, or not known to be)."""
    periods = []
    for term in excitation.terms():
        if isinstance(term, NoExcitation):
            continue
        if isinstance(term, Harmonic) and term.omega > 0:
            periods.append(2.0 * math.pi / term.omega)
        elif isinstance(term, Harmonic) and term.omega == 0:
            continue  # a constant force: any period
        elif isinstance(term, Sawtooth):
            periods.append(4.0 * term.a)
        elif term.kind == "physical" and term.is_bound:  # a profile in SI: its period in s, in t_bar
            inner = excitation_period(term.profile)
            if inner is None:
                return None
            l, g, _theta0 = term.bound_to
            periods.append(inner * math.sqrt(g / l))
        else:
            return None
    if not periods:
        return None
    return _rational_period(periods)
