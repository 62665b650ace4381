"""Excitations: what shakes the rig (paper eq. 13 and docs/design.md).

Contract: an excitation answers ``force(t_bar) -> (f_x, f_y)``, the paper's dimensionless
external force per unit mass on every body (f_x = F_x/(g theta0), f_y = F_y/g; +y upward,
so gravity becomes g - F_y). ``physical_force`` gives F_x, F_y [m/s^2] at physical time t
for MuJoCo. A base (vehicle) acceleration a_base enters as F = -a_base.

Concrete profiles are final frozen dataclasses registered by their ``kind`` name in
``KINDS``; a scenario file selects one with a table (``excitation_from_spec``), the command
line with a one-line spec (``parse_excitation``), e.g.::

    harmonic(axis=x, amplitude=0.07, omega=1.3) + sawtooth(axis=x, p0=0.07, a=2.5)

Several profiles add up (``Sum``, or ``a + b``). A profile given in physical units
(``table`` with ``units = "physical"``) must be bound to a rig with ``bind(physical)``
before an engine sees it; every other kind is dimensionless already and binds to itself.
"""

from __future__ import annotations

import abc
import bisect
import csv
import dataclasses
import importlib
import importlib.util
import io
import math
import numbers
import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import ClassVar, final

import numpy as np

from sloshval.core.checks import show
from sloshval.core.textfile import MiB, excerpt, read_text, shorten
from sloshval.model.sawtooth import tau as _tau

__all__ = [
    "Excitation", "NoExcitation", "Harmonic", "Sawtooth", "Chirp", "Pulse", "Random", "Table",
    "Python", "Sum", "KINDS", "physical_force", "force_array", "as_excitation", "excitation_period",
]

_MISSING = dataclasses.MISSING
#: the one-line spec grammar's number and bare word (``describe`` writes what ``parse_excitation`` reads)
_NUMBER_RE = re.compile(r"[+-]?(?:\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)")
_BARE_RE = re.compile(r"[A-Za-z0-9_./:\\~-]+")


def _quote(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'



# ---------------------------------------------------------------- field checks
def _spec(doc: str, check: str, default=_MISSING, choices: tuple = (), **kw):
    """A dataclass field that a scenario or the command line may set."""
    meta = {"doc": doc, "check": check, "choices": choices, "spec": True}
    if default is _MISSING:
        return field(metadata=meta, **kw)
    return field(default=default, metadata=meta, **kw)


def _internal(**kw):
    """A field that holds derived data; not part of the spec, not compared."""
    return field(compare=False, repr=False, metadata={"spec": False}, **kw)


def _check_value(kind: str, name: str, check: str, choices: tuple, value):
    where = f"`{kind}.{name}`"
    if check in ("number", "positive", "nonnegative"):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{where} must be a finite number, got {value!r} ({type(value).__name__})")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{where} must be a finite number, got {value!r}")
        if check == "positive" and not v > 0.0:
            raise ValueError(f"{where} must be > 0, got {value!r}")
        if check == "nonnegative" and v < 0.0:
            raise ValueError(f"{where} must be >= 0, got {value!r}")
        return v
    if check == "count":
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 1:
            raise ValueError(f"{where} must be an integer >= 1, got {value!r} ({type(value).__name__})")
        return int(value)
    if check == "seed":
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 0:
            raise ValueError(f"{where} must be an integer >= 0, got {value!r} ({type(value).__name__})")
        return int(value)
    if check in ("string", "choice"):
        if not isinstance(value, str):
            raise ValueError(f"{where} must be a string, got {value!r} ({type(value).__name__})")
        if check == "choice" and value not in choices:
            allowed = ", ".join(repr(c) for c in choices)
            raise ValueError(f"{where} must be one of {allowed}, got {value!r}")
        if check == "string" and not value.strip():
            raise ValueError(f"{where} must be a non-empty string, got {value!r}")
        return value
    raise AssertionError(f"unknown field check {check!r}")


def _validate_fields(obj) -> None:
    for f in dataclasses.fields(obj):
        if f.metadata.get("spec"):
            v = _check_value(obj.kind, f.name, f.metadata["check"], f.metadata["choices"], getattr(obj, f.name))
            object.__setattr__(obj, f.name, v)


def _axis_forces(axis: str, value):
    return (value, 0.0 * value) if axis == "x" else (0.0 * value, value)


_AXIS = dict(doc='"x" (lateral, f_x = F_x/(g theta0)) or "y" (vertical, f_y = F_y/g)', check="choice",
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
                args.append(f"{key}={value}" if _BARE_RE.fullmatch(value) and not _NUMBER_RE.fullmatch(value)
                            else f"{key}={_quote(value)}")
            else:
                args.append(f"{key}={value!r}")
        return f"{spec['kind']}({', '.join(args)})" if args else spec["kind"]

    def __add__(self, other):
        if not isinstance(other, Excitation):
            return NotImplemented
        return Sum((self, other))


KINDS: dict[str, type[Excitation]] = {}


def _register(cls):
    KINDS[cls.kind] = cls
    return final(cls)


@_register
@dataclass(frozen=True)
class NoExcitation(Excitation):
    """No external force: f_x = f_y = 0."""

    kind: ClassVar[str] = "none"

    def force(self, t: float) -> tuple[float, float]:
        return 0.0, 0.0

    def force_array(self, t) -> np.ndarray:
        return np.zeros((np.asarray(t).size, 2))


@_register
@dataclass(frozen=True)
class Harmonic(Excitation):
    """amplitude * cos(omega t_bar + phase) on one axis (a vertical one is the paper's eq. 52)."""

    kind: ClassVar[str] = "harmonic"
    axis: str = _spec(**_AXIS)
    amplitude: float = _spec("dimensionless amplitude (f_x or f_y)", "number")
    omega: float = _spec("dimensionless angular frequency (per unit t_bar)", "nonnegative")
    phase: float = _spec("phase [rad]", "number", default=0.0)

    def __post_init__(self):
        _validate_fields(self)

    def force(self, t: float) -> tuple[float, float]:
        return _axis_forces(self.axis, self.amplitude * math.cos(self.omega * t + self.phase))

    def force_array(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        return np.column_stack(_axis_forces(self.axis, self.amplitude * np.cos(self.omega * t + self.phase)))


@_register
@dataclass(frozen=True)
class Sawtooth(Excitation):
    """p0 * tau(t_bar / a): the paper's saw-tooth force, eq. (61); period 4a."""

    kind: ClassVar[str] = "sawtooth"
    axis: str = _spec(**_AXIS)
    p0: float = _spec("dimensionless amplitude", "number")
    a: float = _spec("quarter period in t_bar (period 4a)", "positive")

    def __post_init__(self):
        _validate_fields(self)

    def force(self, t: float) -> tuple[float, float]:
        # tau inline (sloshval.model.sawtooth) for speed in the integrators' inner loop
        xi = t / self.a
        r = xi - 4.0 * round(xi / 4.0)
        s = 2.0 - r if r > 1.0 else (-2.0 - r if r < -1.0 else r)
        return _axis_forces(self.axis, self.p0 * s)

    def force_array(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        return np.column_stack(_axis_forces(self.axis, self.p0 * np.asarray(_tau(t / self.a), dtype=float)))


@_register
@dataclass(frozen=True)
class Chirp(Excitation):
    """amplitude * cos(psi(t_bar) + phase), a linear frequency sweep.

    The angular frequency psi' is omega_start until t_start, moves linearly to omega_end over
    ``duration`` and stays at omega_end afterwards, so the force has no jump anywhere. With
    omega_end < omega_start the sweep goes down.
    """

    kind: ClassVar[str] = "chirp"
    axis: str = _spec(**_AXIS)
    amplitude: float = _spec("dimensionless amplitude", "number")
    omega_start: float = _spec("angular frequency before and at the start of the sweep", "nonnegative")
    omega_end: float = _spec("angular frequency at the end of the sweep and after it", "nonnegative")
    duration: float = _spec("length of the sweep in t_bar", "positive")
    t_start: float = _spec("t_bar at which the sweep begins", "number", default=0.0)
    phase: float = _spec("phase [rad] at t_start", "number", default=0.0)

    def __post_init__(self):
        _validate_fields(self)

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
        return _axis_forces(self.axis, self.amplitude * math.cos(self.psi(t) + self.phase))


def _bump(s: float) -> float:
    """sin^4(pi s) on [0, 1], 0 elsewhere: a pulse whose first three derivatives vanish at its ends."""
    return math.sin(math.pi * s) ** 4 if 0.0 < s < 1.0 else 0.0


@_register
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
    amplitude: float = _spec("dimensionless peak force", "number")
    duration: float = _spec("length of one pulse in t_bar", "positive")
    t_start: float = _spec("t_bar at which the (first) pulse begins", "number", default=0.0)
    form: str = _spec('"single" or "lane-change" (a pulse, then the opposite one)', "choice",
                      default="single", choices=("single", "lane-change"))
    gap: float = _spec("t_bar between the two pulses of a lane change", "nonnegative", default=0.0)
    axis: str = _spec(**{**_AXIS, "default": "x"})

    def __post_init__(self):
        _validate_fields(self)

    def force(self, t: float) -> tuple[float, float]:
        # the one formula (the array form is the base class's loop over it)
        s = (t - self.t_start) / self.duration
        v = _bump(s)
        if self.form == "lane-change":
            v -= _bump(s - 1.0 - self.gap / self.duration)
        return _axis_forces(self.axis, self.amplitude * v)


#: every evaluation of a random force sums ``count`` cosines, inside the integrators' inner loop: 10^4 of them
#: cost about 0.2 ms a call, so a longer sum makes an ordinary run take hours (and 8 bytes each twice)
MAX_RANDOM_COUNT = 10_000


@_register
@dataclass(frozen=True)
class Random(Excitation):
    """Band-limited random excitation, reproducible from its seed.

    A sum of ``count`` cosines, one per equal slice of [omega_min, omega_max], each at a
    seeded random frequency inside its slice with a seeded random phase, all of amplitude
    rms*sqrt(2/count): its mean square over a long time is rms^2. It is a smooth
    deterministic function of time, so the integrators keep their order.
    """

    kind: ClassVar[str] = "random"
    axis: str = _spec(**_AXIS)
    rms: float = _spec("root mean square of the force (dimensionless)", "nonnegative")
    omega_min: float = _spec("lower edge of the band (angular frequency per unit t_bar)", "nonnegative")
    omega_max: float = _spec("upper edge of the band", "positive")
    seed: int = _spec("seed of the frequencies and phases", "seed")
    count: int = _spec("number of cosines", "count", default=64)
    omegas: np.ndarray = _internal(init=False)
    phases: np.ndarray = _internal(init=False)

    def __post_init__(self):
        _validate_fields(self)
        if self.count > MAX_RANDOM_COUNT:
            raise ValueError(f"`random.count` must be an integer in [1, {MAX_RANDOM_COUNT}] (every force evaluation "
                             f"sums `count` cosines), got {self.count}")
        if not self.omega_max > self.omega_min:
            raise ValueError(f"`random.omega_max` must be > `random.omega_min` = {self.omega_min!r}, "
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
        return _axis_forces(self.axis, self._amp * float(np.sum(np.cos(self.omegas * t + self.phases))))

    def force_array(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        value = np.empty(t.size)
        for start in range(0, t.size, 4096):  # bounded memory for long recordings
            chunk = t[start:start + 4096]
            value[start:start + chunk.size] = self._amp * np.cos(np.outer(chunk, self.omegas) + self.phases).sum(1)
        return np.column_stack(_axis_forces(self.axis, value))


#: a recorded force of a million rows (t, fx, fy at full precision) is about 60 MiB
MAX_TABLE_BYTES = 64 * MiB


def _read_table(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a ``t,fx,fy`` CSV; every error names the file and line."""
    try:
        text = read_text(path, "table", MAX_TABLE_BYTES)
    except ValueError as exc:
        raise ValueError(f"`table.path`: {exc}") from None
    rows: list[tuple[float, float, float]] = []
    header_seen = False
    reader = csv.reader(io.StringIO(text, newline=""))
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:  # a cell over csv's field limit (128 KiB), a NUL byte, a broken quote
            raise ValueError(f"{path}:{reader.line_num}: not a CSV row: {exc}") from None
        lineno = reader.line_num
        if not cells or all(not c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in cells]
        if not header_seen:
            if cells != ["t", "fx", "fy"]:
                raise ValueError(f"{path}:{lineno}: the header must be `t,fx,fy`, got `{shorten(','.join(cells))}`")
            header_seen = True
            continue
        if len(cells) != 3:
            raise ValueError(f"{path}:{lineno}: expected 3 cells (t, fx, fy), got {len(cells)}: "
                             f"{excerpt(','.join(cells))}")
        values = []
        for name, cell in zip(("t", "fx", "fy"), cells):
            try:
                v = float(cell)
            except ValueError:
                raise ValueError(f"{path}:{lineno}: `{name}` is not a number: {excerpt(cell)}") from None
            if not math.isfinite(v):
                raise ValueError(f"{path}:{lineno}: `{name}` must be finite, got {excerpt(cell)}")
            values.append(v)
        if rows and not values[0] > rows[-1][0]:
            raise ValueError(f"{path}:{lineno}: times must increase strictly, got t={shorten(cells[0])} "
                             f"after t={rows[-1][0]!r}")
        rows.append(tuple(values))
    if not header_seen:
        raise ValueError(f"{path}:1: the file is empty; expected the header `t,fx,fy` and at least two rows")
    if len(rows) < 2:
        raise ValueError(f"{path}: at least two data rows are needed to interpolate, got {len(rows)}")
    data = np.array(rows)
    return data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy()


@_register
@dataclass(frozen=True)
class Table(Excitation):
    """Recorded force from a CSV file with header ``t,fx,fy``, interpolated linearly.

    units = "dimensionless": t is t_bar and fx, fy are f_x, f_y (eq. 13).
    units = "physical": t in seconds and F_x, F_y in m/s^2 (force per unit mass); ``bind``
    converts with the rig's l, g, theta0. Outside the recorded time span ``force`` raises.
    """

    kind: ClassVar[str] = "table"
    path: str = _spec("CSV file (relative paths resolve against the scenario's folder)", "string")
    units: str = _spec('"dimensionless" (t_bar, f) or "physical" (s, m/s^2)', "choice",
                       default="dimensionless", choices=("dimensionless", "physical"))
    data: tuple | None = _internal(default=None)
    bound_to: tuple | None = _internal(default=None)  # (l, g, theta0) of the rig when physical

    def __post_init__(self):
        _validate_fields(self)
        if self.data is None:
            object.__setattr__(self, "data", _read_table(self.path))
        t, fx, fy = (np.asarray(a, dtype=float) for a in self.data)
        if self.units == "physical" and self.bound_to is not None:
            l, g, theta0 = self.bound_to
            t, fx, fy = t * math.sqrt(g / l), fx / (g * theta0), fy / g
        for arr in (t, fx, fy):
            arr.setflags(write=False)
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_fx", fx)
        object.__setattr__(self, "_fy", fy)
        object.__setattr__(self, "_tlist", t.tolist())

    @classmethod
    def from_arrays(cls, t, fx, fy, units: str = "dimensionless", path: str = "<arrays>") -> Table:
        """A table from arrays (checked as a file would be)."""
        t, fx, fy = (np.asarray(a, dtype=float).reshape(-1) for a in (t, fx, fy))
        if not (t.size == fx.size == fy.size) or t.size < 2:
            raise ValueError(f"`table`: t, fx, fy must have one equal length >= 2, got {t.size}, {fx.size}, {fy.size}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(fx)) and np.all(np.isfinite(fy))):
            raise ValueError("`table`: t, fx, fy must be finite")
        if not np.all(np.diff(t) > 0):
            raise ValueError("`table`: times must increase strictly")
        return cls(path=path, units=units, data=(t, fx, fy))

    @property
    def is_bound(self) -> bool:
        return self.units == "dimensionless" or self.bound_to is not None

    def bind(self, physical) -> Table:
        if self.units == "dimensionless":
            return self
        return dataclasses.replace(self, bound_to=(float(physical.l), float(physical.g), float(physical.theta0)))

    def _require_bound(self):
        if not self.is_bound:
            raise ValueError(f"`table` {self.path!r} is in physical units: bind it to a rig "
                             f"(excitation.bind(physical_params)) before evaluating it")

    def span(self) -> tuple[float, float]:
        self._require_bound()
        return float(self._t[0]), float(self._t[-1])

    def _outside(self, t) -> ValueError:
        return ValueError(f"`table` {self.path!r}: t_bar={float(t)!r} lies outside the recorded span "
                          f"[{float(self._t[0])!r}, {float(self._t[-1])!r}]")

    def force(self, t: float) -> tuple[float, float]:
        self._require_bound()
        ts = self._tlist
        tol = 1e-12 * max(1.0, abs(ts[-1]))
        if t < ts[0] - tol or t > ts[-1] + tol:
            raise self._outside(t)
        k = min(max(bisect.bisect_right(ts, t) - 1, 0), len(ts) - 2)
        s = (t - ts[k]) / (ts[k + 1] - ts[k])
        fx, fy = self._fx, self._fy
        return (float(fx[k] + s * (fx[k + 1] - fx[k])), float(fy[k] + s * (fy[k + 1] - fy[k])))

    def force_array(self, t) -> np.ndarray:
        self._require_bound()
        t = np.asarray(t, dtype=float).reshape(-1)
        tol = 1e-12 * max(1.0, abs(self._t[-1]))
        bad = (t < self._t[0] - tol) | (t > self._t[-1] + tol)
        if np.any(bad):
            raise self._outside(float(t[np.argmax(bad)]))
        return np.column_stack([np.interp(t, self._t, self._fx), np.interp(t, self._t, self._fy)])


def _load_target(target: str) -> Callable:
    module_name, sep, attr = target.rpartition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"`python.target` must read 'package.module:function' (or 'file.py:function'), got {target!r}")
    try:
        if module_name.endswith(".py"):
            spec = importlib.util.spec_from_file_location(f"_sloshval_target_{abs(hash(module_name))}", module_name)
            if spec is None or spec.loader is None or not os.path.isfile(module_name):
                raise ImportError(f"no file {module_name!r}")
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except (Exception, SystemExit) as exc:  # any failure while importing the user's module is a bad target
        raise ValueError(f"`python.target` {target!r}: module {module_name!r} does not import: "
                         f"{_failure(exc)}") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"`python.target` {target!r}: module {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"`python.target` {target!r} is not callable ({type(obj).__name__})")
    return obj


def _failure(exc: BaseException) -> str:
    """What went wrong in the user's code, in one line (a SystemExit says so: it is no crash of ours)."""
    if isinstance(exc, SystemExit):
        return f"it called sys.exit({exc.code!r})"
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:200]}" if text else type(exc).__name__


def _two_numbers(target: str, t, value) -> tuple[float, float]:
    try:
        fx, fy = value
        fx, fy = float(fx), float(fy)
    except (TypeError, ValueError):
        raise ValueError(f"`python.target` {target!r} must return two numbers (fx, fy), got {show(value)} "
                         f"at t_bar={float(t)!r}") from None
    if not (math.isfinite(fx) and math.isfinite(fy)):
        raise ValueError(f"`python.target` {target!r} returned non-finite ({fx!r}, {fy!r}) at t_bar={float(t)!r}")
    return fx, fy


@_register
@dataclass(frozen=True)
class Python(Excitation):
    """A user's own function of t_bar returning the dimensionless (f_x, f_y).

    ``target`` is 'package.module:function' (imported) or 'file.py:function' (loaded from the
    file; relative to the scenario's folder). The function is called once at t_bar = 0 on
    construction to check that it answers two finite numbers.
    """

    kind: ClassVar[str] = "python"
    target: str = _spec("'package.module:function' or 'file.py:function'", "string")
    function: Callable | None = _internal(default=None)

    def __post_init__(self):
        _validate_fields(self)
        fn = self.function if self.function is not None else _load_target(self.target)
        if not callable(fn):
            raise ValueError(f"`python.function` must be callable, got {fn!r}")
        object.__setattr__(self, "function", fn)
        self._call(0.0)

    @classmethod
    def from_callable(cls, fn: Callable) -> Python:
        name = f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
        return cls(target=name, function=fn)

    def _call(self, t: float) -> tuple[float, float]:
        try:
            value = self.function(t)
        except (Exception, SystemExit) as exc:  # sys.exit() in the user's function is the user's error too
            raise ValueError(f"`python.target` {self.target!r} failed at t_bar={float(t)!r}: "
                             f"{_failure(exc)}") from None
        return _two_numbers(self.target, t, value)

    def force(self, t: float) -> tuple[float, float]:
        return self._call(t)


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
                raise ValueError(f"`sum` terms must be excitations, got {term!r} ({type(term).__name__})")
            flat.extend(term.terms())
        if not flat:
            raise ValueError("`sum` needs at least one term")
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


# ---------------------------------------------------------------- helpers
def as_excitation(obj) -> Excitation:
    """None -> NoExcitation, an Excitation -> itself, a callable of t_bar -> a ``python`` profile."""
    if obj is None:
        return NoExcitation()
    if isinstance(obj, Excitation):
        return obj
    if callable(obj):
        return Python.from_callable(obj)
    raise ValueError(f"an excitation must be an Excitation, a callable of t_bar or None, got {obj!r} "
                     f"({type(obj).__name__})")


def force_array(excitation, t) -> np.ndarray:
    """(N, 2) array of (f_x, f_y) over t_bar; None is no excitation."""
    return as_excitation(excitation).force_array(t)


def physical_force(excitation, params, t: float) -> tuple[float, float]:
    """(F_x, F_y) [m/s^2] at physical time t [s] for a PhysicalParams ``params``."""
    if excitation is None:
        return 0.0, 0.0
    fx, fy = excitation.force(t * math.sqrt(params.g / params.l))
    return params.g * params.theta0 * fx, params.g * fy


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
        else:
            return None
    if not periods:
        return None
    return _rational_period(periods)
