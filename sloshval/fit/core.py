"""Identification of the model's parameters from a measured record (`sloshval fit`).

What is solved
--------------
Weighted nonlinear least squares on the observed signals::

    minimise  sum_s sum_k ((y_s(t_k; p) - d_s,k) / sigma_s)^2

with y_s the engine's signal s at the record's times, d the data and sigma_s the noise level
of signal s estimated from the data alone (``data.noise_level``): each signal counts by its
own noise, whatever its unit. The optimiser is MuJoCo's box-bounded Levenberg-Marquardt,
``mujoco.minimize.least_squares``, in scaled variables z = p / s (s the start's magnitudes,
so one finite-difference step means the same relative change for every parameter). Its
residual is vectorised: the finite-difference Jacobian asks for all p perturbed columns in
one call, which a MuJoCo engine runs as one ``simulate_mujoco_batch`` on threads.

* **n** (an integer) is found by profiling: the rest is fitted for each n of ``n_range`` and
  n is chosen by the Bayesian information criterion BIC = N ln(RSS/N) + k ln N (N weighted
  residuals, RSS their sum of squares, k fitted parameters plus n).
* **Starts**: ``starts`` seeded starting points (the scenario's values first, the others
  drawn log-uniformly inside the bounds, at most ``START_ITER`` iterations each) are fitted on
  the first window at the scenario's n; the best goes on through the growing windows, and its
  estimate on the whole record is where the other n of the profile start (on the whole record:
  its phase is locked already, and a neighbouring n shares it).
* **Growing window**: the first window covers two periods of the slowest linear mode or a
  quarter of the record, whichever is longer; each next window doubles it, started from the
  previous estimate, up to the whole record. A long record is then never fitted from a start
  whose phase has drifted by more than a fraction of a period.

What is reported
----------------
At the optimum, with r the weighted residuals (N of them), J their Jacobian (forward
differences, one batch) and p the number of fitted parameters:
s^2 = r.r/(N - p) (the residual variance: it rescales the noise estimates, so that a wrong
estimate does not make the intervals wrong), Cov = s^2 (J^T J)^-1, stderr = sqrt(diag Cov), and
the 95 % interval estimate +- t_(0.975, N-p) stderr. The half-widths and Cov come from
``mujoco.sysid.calculate_intervals``, which evaluates exactly this (an eigen-decomposition of
J^T J, numerically null eigen-directions giving infinite half-widths), applied to the
Jacobian scaled column by column to relative units for conditioning. The correlation matrix
is Cov normalised, the singular values those of that scaled Jacobian.

Verdicts (per parameter): ``not identifiable`` when the 95 % half-width exceeds the estimate
itself (the data cannot tell the value from zero or from twice it), ``weakly identified``
when it exceeds ``WEAK_FRACTION`` of it, ``identified`` otherwise; each with a reason. n is
judged by its BIC margin over the next best n (Kass and Raftery's scale: > 10 very strong,
2-10 positive, < 2 not worth more than a bare mention). A pair of parameters that the data
see only through one combination (a near-null singular direction and |correlation| near 1)
is reported with that combination, x_i x_j^e, e measured from the Jacobian, and its interval.
"""

from __future__ import annotations

import math
import os
import time
import tomllib
from dataclasses import dataclass, field

import numpy as np

from sloshval.core.errors import EngineError
from sloshval.fit.data import UNITS, Record, model_signals, noise_level, read_record
from sloshval.inputs.scenario import Scenario, scenario_from_dict
from sloshval.model.params import DimensionlessParams
from sloshval.model.trajectory import Trajectory

__all__ = ["fit", "FitResult", "FitSpec", "load_fit_scenario", "FIT_ENGINES", "DIMENSIONLESS_NAMES",
           "PHYSICAL_NAMES", "INITIAL_NAMES", "WEAK_FRACTION", "VERDICTS"]

DIMENSIONLESS_NAMES = ("beta", "delta1", "delta2", "theta0", "nu", "lam", "mu")
PHYSICAL_NAMES = ("b", "c", "d", "k", "theta0")
INITIAL_NAMES = ("x1_0", "x2_0", "v1_0", "v2_0")
FIT_ENGINES = ("scipy", "scipy-eq14", "mujoco-tree", "mujoco")
VERDICTS = ("identified", "weakly identified", "not identifiable")
#: a 95 % half-width above this fraction of the estimate makes a parameter `weakly identified`
WEAK_FRACTION = 0.2
#: BIC margins (Kass & Raftery 1995): above STRONG the chosen n is identified, below WEAK it is not
BIC_STRONG, BIC_WEAK = 10.0, 2.0
#: forward-difference step in the scaled variables (relative change of each parameter): large
#: against the adaptive solver's own noise (rtol 1e-8 gives ~1e-8/1e-4 = 1e-4 relative error in a
#: column) and small against the curvature of the model (its truncation error is ~1e-4 relative)
FD_STEP = 1e-4
#: iterations allowed to each start beyond the first on the first window
START_ITER = 12
#: residual vectors kept per fit (``recent``): a Jacobian's columns and a few trial steps
RECENT = 32
#: relative singular value below which a direction counts as unresolved by the data: there the
#: direction's own size is within a factor 10 of the finite-difference noise of the Jacobian's
#: columns (~1e-4 relative, FD_STEP), so the linearised interval along it measures that noise
NULL_RATIO = 1e-3
#: share of a parameter in such a direction (a component of the unit singular vector in
#: ln-parameters) above which the parameter is part of it: b/theta0^11 gives theta0 a share 1/sqrt(122) = 0.09
NULL_SHARE = 0.02
_FIT_KEYS = ("fit", "bounds", "starts", "seed", "n_range", "units", "engine", "rtol", "max_iter", "fit_initial")


@dataclass(frozen=True)
class FitSpec:
    """The [fit] table of a scenario file: defaults that the command line overrides."""

    fit: tuple = ()
    bounds: dict = field(default_factory=dict)
    starts: int = 3
    seed: int = 0
    n_range: tuple | None = None
    units: str = "dimensionless"
    engine: str = "scipy"
    rtol: float = 1e-8
    max_iter: int = 40
    fit_initial: bool = False


def load_fit_scenario(path) -> tuple[Scenario, FitSpec]:
    """A scenario file with an optional [fit] table (keys ``_FIT_KEYS``); the rest is an ordinary
    scenario (``sloshval.inputs.scenario``)."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such scenario file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    table = data.pop("fit", {})
    if not isinstance(table, dict):
        raise ValueError(f"{path}: [fit] must be a table, got {table!r}")
    for key in table:
        if key not in _FIT_KEYS:
            raise ValueError(f"{path}: [fit]: unknown key `{key}`; allowed: {', '.join(_FIT_KEYS)}")
    scenario = scenario_from_dict(data, base_dir=os.path.dirname(os.path.abspath(path)), where=path, path=path)
    kw = dict(table)
    if "fit" in kw:
        names = kw["fit"]
        if isinstance(names, str):
            names = [s.strip() for s in names.split(",") if s.strip()]
        kw["fit"] = tuple(names)
    if "bounds" in kw:
        b = kw["bounds"]
        if not isinstance(b, dict):
            raise ValueError(f"{path}: [fit] bounds must be a table NAME = [LO, HI], got {b!r}")
        kw["bounds"] = {k: _pair_bounds(f"{path}: [fit] bounds.{k}", v) for k, v in b.items()}
    if "n_range" in kw:
        kw["n_range"] = _n_range(kw["n_range"], f"{path}: [fit] n_range")
    try:
        return scenario, FitSpec(**kw)
    except TypeError as exc:
        raise ValueError(f"{path}: [fit]: {exc}") from None


def _pair_bounds(where, value) -> tuple[float, float]:
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise ValueError(f"{where} must be two finite numbers [LO, HI], got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi:
        raise ValueError(f"{where} must have LO < HI, got [{lo!r}, {hi!r}]")
    return lo, hi


def _n_range(value, where) -> tuple[int, int]:
    if isinstance(value, str):
        parts = value.split(":")
        try:
            value = [int(p) for p in parts]
        except ValueError:
            raise ValueError(f"{where} must be LO:HI (integers >= 1), got {value!r}") from None
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
            or not 1 <= value[0] <= value[1] <= 30):
        raise ValueError(f"{where} must be LO:HI with 1 <= LO <= HI <= 30, got {value!r}")
    return int(value[0]), int(value[1])


# ---------------------------------------------------------------- the parameter space
@dataclass(frozen=True)
class _Space:
    """The fitted names, their family and the map from a vector to (params, x0, v0)."""

    scenario: Scenario
    names: tuple
    family: str  #: "dimensionless" or "physical"
    start: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def build(self, values, n: int):
        vals = dict(zip(self.names, (float(v) for v in values)))
        sc = self.scenario
        x0, v0 = (np.array(a, float) for a in sc.initial_state())
        for j, key in enumerate(INITIAL_NAMES):
            if key in vals:
                (x0 if j < 2 else v0)[j % 2] = vals[key]
        model_vals = {k: v for k, v in vals.items() if k not in INITIAL_NAMES}
        if self.family == "physical":
            phys = sc.physical.replace(n=n, **model_vals)
            params = phys.to_dimensionless()
            # the physical initial angles stay what the scenario says while theta0 moves
            ratio = sc.params.theta0 / params.theta0
            x0, v0 = x0 * ratio, v0 * ratio
        else:
            params = sc.params.replace(n=n, **model_vals)
        return params, tuple(x0), tuple(v0)


def _family(names) -> str:
    phys = [n for n in names if n in PHYSICAL_NAMES and n not in DIMENSIONLESS_NAMES]
    dim = [n for n in names if n in DIMENSIONLESS_NAMES and n not in PHYSICAL_NAMES]
    if phys and dim:
        raise ValueError(f"--fit mixes physical ({', '.join(phys)}) and dimensionless ({', '.join(dim)}) "
                         f"parameters; give names of one set")
    return "physical" if phys else "dimensionless"


def _check_names(names, fit_initial: bool) -> tuple[tuple, bool]:
    if isinstance(names, str):
        names = [s.strip() for s in names.split(",") if s.strip()]
    names = list(names)
    if not names:
        raise ValueError("--fit needs at least one parameter name")
    allowed = ("n", *DIMENSIONLESS_NAMES, *[p for p in PHYSICAL_NAMES if p not in DIMENSIONLESS_NAMES],
               *INITIAL_NAMES)
    for name in names:
        if name not in allowed:
            import difflib

            close = difflib.get_close_matches(str(name), allowed, n=1, cutoff=0.6)
            hint = f" (did you mean `{close[0]}`?)" if close else ""
            raise ValueError(f"--fit: {name!r} is not a parameter that can be fitted{hint}; allowed: "
                             f"{', '.join(allowed)} (n is profiled over --n-range)")
        if names.count(name) > 1:
            raise ValueError(f"--fit: {name!r} is given twice")
    profile_n = "n" in names
    names = [n for n in names if n != "n"]
    if fit_initial:
        names += [k for k in INITIAL_NAMES if k not in names]
    if not names and not profile_n:
        raise ValueError("--fit needs at least one parameter name")
    return tuple(names), profile_n


def _value(scenario: Scenario, family: str, name: str) -> float:
    if name in INITIAL_NAMES:
        x0, v0 = scenario.initial_state()
        j = INITIAL_NAMES.index(name)
        return float((x0 if j < 2 else v0)[j % 2])
    src = scenario.physical if family == "physical" else scenario.params
    return float(getattr(src, name))


def _default_bounds(name: str, start: float, scenario: Scenario) -> tuple[float, float]:
    if name in INITIAL_NAMES:
        return start - max(2.0, 2 * abs(start)), start + max(2.0, 2 * abs(start))
    if name == "theta0":
        return start / 3.0, min(3.0 * start, 1.5)
    if name == "mu":
        return start / 3.0, min(1.0 - (1.0 - start) / 3.0, 3 * start)
    if name == "k":
        mlg = scenario.physical.M * scenario.physical.L * scenario.physical.g
        return mlg + (start - mlg) / 10.0, mlg + (start - mlg) * 10.0
    if start > 0:
        return start / 10.0, start * 10.0
    return 0.0, 1.0


def _parse_bounds(bounds) -> dict:
    """{name: (lo, hi)} from a dict or from 'NAME=LO:HI' strings."""
    out = {}
    if isinstance(bounds, dict):
        for k, v in bounds.items():
            out[k] = _pair_bounds(f"--bounds {k}", v)
        return out
    for item in bounds or ():
        if "=" not in item or ":" not in item.split("=", 1)[1]:
            raise ValueError(f"--bounds must be NAME=LO:HI, got {item!r}")
        name, rng = item.split("=", 1)
        lo, hi = rng.split(":", 1)
        try:
            out[name.strip()] = _pair_bounds(f"--bounds {item}", [float(lo), float(hi)])
        except ValueError as exc:
            if "must" in str(exc):
                raise
            raise ValueError(f"--bounds {item!r}: LO and HI must be numbers") from None
    return out


def _make_space(scenario, names, bounds, n_values) -> _Space:
    family = _family(names)
    start = np.array([_value(scenario, family, k) for k in names])
    lo, hi = np.empty(len(names)), np.empty(len(names))
    for j, name in enumerate(names):
        lo[j], hi[j] = _default_bounds(name, start[j], scenario)
    for name, (blo, bhi) in bounds.items():
        if name not in names:
            raise ValueError(f"--bounds {name}={blo:g}:{bhi:g}: {name!r} is not among the fitted parameters "
                             f"({', '.join(names)})")
        j = names.index(name)
        if not blo <= start[j] <= bhi:
            raise ValueError(f"--bounds {name}={blo:g}:{bhi:g} excludes the start {name} = {float(start[j])!r} "
                             f"(from the scenario); widen the bounds or change the scenario's value")
        lo[j], hi[j] = blo, bhi
    space = _Space(scenario, tuple(names), family, start, lo, hi)
    # every corner parameter of the box must be a valid model (positive, mu < 1, k > M L g ...)
    for j, name in enumerate(names):
        for edge in (lo[j], hi[j]):
            vals = start.copy()
            vals[j] = edge
            for n in n_values:
                try:
                    space.build(vals, n)
                except ValueError as exc:
                    raise ValueError(f"bounds of {name} = [{lo[j]:g}, {hi[j]:g}] leave the model's domain at "
                                     f"{name} = {edge:g}: {exc}; give --bounds {name}=LO:HI inside it") from None
    return space


# ---------------------------------------------------------------- the engines
class _Model:
    """Signals of the model at the record's times, for a batch of parameter vectors."""

    def __init__(self, space: _Space, record: Record, tbar: np.ndarray, engine: str, rtol: float):
        self.space, self.record, self.tbar, self.engine, self.rtol = space, record, tbar, engine, rtol
        self.names = record.names
        sc = space.scenario
        self.L = sc.scale.L
        self.units = record.units
        self.runs = 0

    def _scenario(self, params, x0, v0, t_end) -> Scenario:
        return self.space.scenario.replace(params=params, x0=x0, v0=v0, orbit=None, t_end=t_end,
                                           dt_out=min(self.space.scenario.dt_out, t_end))

    def _signals(self, tr: Trajectory, tq: np.ndarray, acc) -> dict:
        p = tr.params
        w = math.sqrt(self.space.scenario.scale.g / (p.lam * self.space.scenario.scale.L))
        return model_signals(self.names, tr.x, tr.v, acc, p.theta0, self.units, self.L, w)

    def evaluate(self, vectors, m: int, n: int) -> list:
        """For each parameter vector: the signals (dict) at the first m record times, or None
        where the engine failed (diverged) at that point."""
        tq = self.tbar[:m]
        t_end = float(tq[-1])
        built = [self.space.build(vec, n) for vec in vectors]
        self.runs += len(built)
        if self.engine.startswith("mujoco"):
            return self._mujoco(built, tq, t_end)
        return [self._scipy(b, tq, t_end) for b in built]

    def _scipy(self, built, tq, t_end):
        from sloshval.engines.scipy import simulate_scipy

        params, x0, v0 = built
        sc = self._scenario(params, x0, v0, t_end)
        inertia = sc.option("scipy_inertia")
        if inertia == "paper":
            given = params
        else:  # the rig's own small rod and bob inertias: masses and inertias only, no dynamics
            from sloshval.engines.mujoco.engine import rig_physical_params

            given = rig_physical_params(sc.physical, sc.scale, inertia)
        acc_h = 1e-4
        t_eval = tq
        if "a_tank" in self.names:
            # x'' by central differences of the velocity at t +- h, one-sided at t = 0 (O(h^2) = 1e-8)
            lo, hi = np.maximum(tq - acc_h, 0.0), tq + acc_h
            t_eval = np.unique(np.concatenate([lo, tq, hi]))
        try:
            tr = simulate_scipy(given, x0, v0, float(t_eval[-1]),
                                excitation=None if sc.excitation.is_zero else sc.excitation,
                                model="eq14" if self.engine == "scipy-eq14" else "full", scale=sc.scale,
                                method=sc.option("scipy_method"), rtol=self.rtol, atol=self.rtol * 0.1,
                                t_eval=t_eval)
        except EngineError:
            return None
        acc = None
        if "a_tank" in self.names:
            def at(t):
                return np.searchsorted(tr.t, t)
            acc = (tr.v[at(hi)] - tr.v[at(lo)]) / (hi - lo)[:, None]
            tr = tr.replace(t=tr.t[at(tq)], x=tr.x[at(tq)], v=tr.v[at(tq)])
        return self._signals(tr, tq, acc)

    def _mujoco(self, built, tq, t_end):
        from sloshval.engines.mujoco.engine import Job, simulate_mujoco_batch

        sc0 = self.space.scenario
        dt = sc0.dt_out
        span = dt * math.ceil(t_end / dt - 1e-9)
        jobs = []
        for params, x0, v0 in built:
            sc = self._scenario(params, x0, v0, span)
            jobs.append(Job(params=params, x0=x0, v0=v0, t_end=span, dt_out=dt,
                            excitation=None if sc.excitation.is_zero else sc.excitation, scale=sc.scale,
                            rig="parallelogram" if self.engine == "mujoco" else "tree",
                            timestep=sc.mujoco_timestep))
        try:
            trajs = simulate_mujoco_batch(jobs)
        except EngineError:
            if len(jobs) == 1:
                return [None]
            out = []
            for job in jobs:  # find which job diverged: the others are still good
                try:
                    out.extend(simulate_mujoco_batch([job]))
                except EngineError:
                    out.append(None)
            trajs = out
        res = []
        for tr in trajs:
            if tr is None:
                res.append(None)
                continue
            acc = None
            if "a_tank" in self.names:
                a = np.gradient(tr.v, tr.t, axis=0)  # second order in dt_out
                acc = np.column_stack([np.interp(tq, tr.t, a[:, 0]), np.interp(tq, tr.t, a[:, 1])])
            res.append(self._signals(tr.resample(tq), tq, acc))
        return res


# ---------------------------------------------------------------- the result
@dataclass(frozen=True, eq=False)
class FitResult:
    """The outcome of ``fit``: estimates, their uncertainty and whether the data determine them.

    ``estimates``/``stderr``: name -> value; ``intervals``: name -> (lo, hi) at 95 %;
    ``correlation``: name -> name -> value; ``identifiability``: name -> one of ``VERDICTS``
    (``reasons`` says why); ``n`` the exponent used (profiled when asked, ``n_profile``);
    ``trajectory`` the fitted model over the record (a Trajectory on the scenario's grid);
    ``fitted``: signal -> model values at the record's times; ``record`` the data.
    """

    names: tuple
    estimates: dict
    stderr: dict
    intervals: dict
    correlation: dict
    identifiability: dict
    reasons: dict
    n: int
    n_profile: list
    singular_values: list
    residual_rms: dict
    noise: dict
    engine: str
    trajectory: Trajectory
    fitted: dict
    record: Record
    info: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Plain data (the object that `sloshval fit --json` prints and `fit.json` holds)."""
        return {
            "estimates": dict(self.estimates), "stderr": dict(self.stderr),
            "intervals": {k: list(v) for k, v in self.intervals.items()},
            "identifiability": dict(self.identifiability), "reasons": dict(self.reasons),
            "n": self.n, "n_profile": list(self.n_profile), "correlation": self.correlation,
            "singular_values": list(self.singular_values), "residual_rms": dict(self.residual_rms),
            "noise": dict(self.noise), "engine": self.engine, **self.info,
        }


# ---------------------------------------------------------------- the fit
def _first_window(tbar: np.ndarray, params: DimensionlessParams) -> float:
    from sloshval.model.modes import linear_modes

    period = 2 * math.pi / linear_modes(params).omega1
    return period


def _check_length(record: Record, tbar: np.ndarray, params: DimensionlessParams, where: str) -> float:
    period = _first_window(tbar, params)
    span = float(tbar[-1] - tbar[0])
    if span < period:
        last = record.row(len(record) - 1)
        unit = "s" if record.units == "physical" else "t_bar"
        scale = (tbar[-1] / record.t[-1]) if record.t[-1] != 0 else 1.0
        raise ValueError(f"{where}: {last}, column 't': the record spans {record.t[-1] - record.t[0]:.4g} {unit}, "
                         f"shorter than one period of the slowest linear mode ({period / scale:.4g} {unit}); "
                         f"the fit needs at least that")
    return period


def _windows(tbar: np.ndarray, period: float) -> list[int]:
    """End indices of the growing windows (the last is the whole record)."""
    total = float(tbar[-1])
    first = max(2.0 * period, total / 4.0)
    ends = []
    T = first
    while T < total * 0.999:
        ends.append(int(np.searchsorted(tbar, T, side="right")))
        T *= 2.0
    ends.append(tbar.size)
    return ends


def fit(scenario, data, fit=(), *, engine: str | None = None, units: str | None = None, bounds=None,
        starts: int | None = None, seed: int | None = None, n_range=None, fit_initial: bool | None = None,
        rtol: float | None = None, max_iter: int | None = None, growing: bool = True, progress=None) -> FitResult:
    """Fit the model's parameters ``fit`` (names) to the record ``data``.

    scenario: a Scenario, or a path to a scenario file (its optional [fit] table gives defaults);
    data: a Record or a CSV path (read with ``units``); engine: one of ``FIT_ENGINES``;
    bounds: {name: (lo, hi)} or ["NAME=LO:HI", ...]; starts/seed: the multi-start; n_range
    (lo, hi): the exponents profiled when "n" is among ``fit``; fit_initial: also fit the initial
    state (x1_0, x2_0, v1_0, v2_0, paper coordinates); rtol: the scipy engines' tolerance;
    progress: a callable taking one line of text. See the module docstring for the method.
    """
    t_start = time.perf_counter()
    spec = FitSpec()
    if isinstance(scenario, (str, os.PathLike)):
        scenario, spec = load_fit_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise ValueError(f"`scenario` must be a Scenario or a scenario file, got {type(scenario).__name__}")
    engine = engine if engine is not None else spec.engine
    if engine not in FIT_ENGINES:
        raise ValueError(f"--engine {engine!r} cannot fit a record (engines that can: {', '.join(FIT_ENGINES)}; "
                         f"the STTT series describes periodic orbits only, not an arbitrary record)")
    units = units if units is not None else spec.units
    if units not in UNITS:
        raise ValueError(f"--units must be one of {', '.join(UNITS)}, got {units!r}")
    record = data if isinstance(data, Record) else read_record(data, units=units)
    where = record.path or "record"
    starts = int(starts if starts is not None else spec.starts)
    if starts < 1:
        raise ValueError(f"--starts must be an integer >= 1, got {starts!r}")
    seed = int(seed if seed is not None else spec.seed)
    rtol = float(rtol if rtol is not None else spec.rtol)
    max_iter = int(max_iter if max_iter is not None else spec.max_iter)
    fit_initial = bool(fit_initial if fit_initial is not None else spec.fit_initial)
    names, profile_n = _check_names(fit if fit else spec.fit, fit_initial)
    n_range_given = n_range is not None
    if n_range_given:
        n_range = _n_range(n_range, "--n-range")
    else:
        n_range = spec.n_range  # the [fit] table's: used only when n is profiled
    n0 = scenario.params.n
    if profile_n:
        lo_n, hi_n = n_range if n_range else (max(1, n0 - 2), n0 + 2)
        n_values = list(range(lo_n, hi_n + 1))
    else:
        if n_range_given:
            raise ValueError("--n-range is given but `n` is not among --fit; add n to profile it")
        n_values = [n0]
    bounds = _parse_bounds(bounds if bounds is not None else spec.bounds)
    space = _make_space(scenario, list(names), bounds, n_values)
    if scenario.orbit is not None and scenario.x0 is None:
        raise ValueError(f"{scenario.path or scenario.name}: a fit needs [initial] x and v (the state at t = 0)")

    # the record's times in t_bar (the model's time; l and g are not fitted)
    w = scenario.physical.time_scale
    tbar = record.t * w if record.units == "physical" else record.t
    if tbar[0] < -1e-12:
        raise ValueError(f"{where}: {record.row(0)}, column 't': t = {record.t[0]!r} lies before the scenario's "
                         f"initial state at t = 0")
    period = _check_length(record, tbar, scenario.params, where)
    noise = {s: noise_level(record.t, y) for s, y in record.signals.items()}
    data_vec = np.concatenate([record.signals[s] / noise[s] for s in record.names])
    model = _Model(space, record, tbar, engine, rtol)
    scale = np.where(np.abs(space.start) > 0, np.abs(space.start), (space.hi - space.lo) / 10.0)
    ends = _windows(tbar, period) if growing else [tbar.size]
    say = progress or (lambda line: None)

    # the residuals of the last RECENT parameter points (per window and n): the optimiser's final
    # point, and the optimum's residual for the statistics, are not run again
    recent = {}

    def weighted(sig: dict, m: int) -> np.ndarray:
        return np.concatenate([sig[s] / noise[s] for s in record.names])

    def resid_fn(m: int, n: int):
        idx = np.concatenate([np.arange(m) + k * tbar.size for k in range(len(record.names))])
        target = data_vec[idx]

        def resid(Z):
            Z = np.asarray(Z, float).reshape(len(names), -1)
            out = np.empty((target.size, Z.shape[1]))
            keys = [(m, n, Z[:, c].tobytes()) for c in range(Z.shape[1])]
            todo = [c for c, key in enumerate(keys) if key not in recent]
            sigs = model.evaluate([Z[:, c] * scale for c in todo], m, n) if todo else []
            for c, sig in zip(todo, sigs):
                # a point where the engine diverged gets a residual far above any fit's, so the
                # optimiser steps back from it
                recent[keys[c]] = np.full(target.size, 1e6) if sig is None else weighted(sig, m) - target
                while len(recent) > RECENT:
                    del recent[next(iter(recent))]
            for c, key in enumerate(keys):
                out[:, c] = recent[key]
            return out
        return resid

    def solve(z0, m, n, its_max):
        from mujoco import minimize

        resid = resid_fn(m, n)
        z, trace = minimize.least_squares(np.asarray(z0, float), resid, bounds=[space.lo / scale, space.hi / scale],
                                          eps=FD_STEP, max_iter=its_max, verbose=0, xtol=1e-6, gtol=1e-10,
                                          x_scale="jac", mu_factor=10.0 ** 0.5)
        r = resid(z.reshape(-1, 1))[:, 0]  # the optimiser's last point: from ``recent``, not run again
        return z.reshape(-1), float(r @ r), len(trace), r

    rng = np.random.default_rng(seed)
    starting = [space.start / scale]
    for _ in range(starts - 1):
        lo, hi = space.lo, space.hi
        positive = lo > 0
        draw = np.where(positive, np.exp(rng.uniform(np.log(np.where(positive, lo, 1.0)),
                                                     np.log(np.where(positive, hi, 2.0)))),
                        rng.uniform(lo, hi))
        starting.append(draw / scale)

    profile = []
    best = None
    iterations = 0
    # the starts are tried at the scenario's n (or the middle of the range) on the growing windows;
    # every other n of the profile starts from the estimate found there on the whole record (the
    # minima that impacts create are a matter of phase, which a neighbouring n shares, and that
    # estimate has its phase locked over the whole record already)
    n_first = n0 if n0 in n_values else n_values[len(n_values) // 2]
    order = [n_first] + sorted((v for v in n_values if v != n_first), key=lambda v: (abs(v - n_first), v))
    warm = None
    for n in order:
        runs = []
        if warm is None:
            found = []
            for k, z0 in enumerate(starting):
                # an extra start only has to show that it beats the others on the first window
                its_max = max_iter if k == 0 else min(max_iter, START_ITER)
                z, cost, its, r = solve(z0, ends[0], n, its_max)
                iterations += its
                found.append((z, cost, r))
                runs.append({"start": dict(zip(names, (z0 * scale).tolist())), "cost": cost,
                             "estimate": dict(zip(names, (z * scale).tolist()))})
                say(f"n = {n}: start {k + 1}/{len(starting)} on t_bar <= {tbar[ends[0] - 1]:.4g}: cost {cost:.6g} "
                    f"({its} iterations, {model.runs} engine runs so far)")
            z, cost, r = found[int(np.argmin([f[1] for f in found]))]
            for m in ends[1:]:
                z, cost, its, r = solve(z, m, n, max_iter)
                iterations += its
                say(f"n = {n}: window t_bar <= {tbar[m - 1]:.4g}: cost {cost:.6g} ({its} iterations, "
                    f"{model.runs} engine runs so far)")
            warm = z.copy()
        else:
            z, cost, its, r = solve(warm, tbar.size, n, max_iter)
            iterations += its
            runs.append({"start": dict(zip(names, (warm * scale).tolist())), "cost": cost,
                         "estimate": dict(zip(names, (z * scale).tolist()))})
            say(f"n = {n}: from the n = {n_first} estimate on t_bar <= {tbar[-1]:.4g}: cost {cost:.6g} "
                f"({its} iterations, {model.runs} engine runs so far)")
        N = data_vec.size
        k_par = len(names) + (1 if profile_n else 0)
        bic = N * math.log(max(cost, 1e-300) / N) + k_par * math.log(N)
        entry = {"n": n, "cost": cost, "bic": bic, "estimates": dict(zip(names, (z * scale).tolist())),
                 "starts": runs}
        profile.append(entry)
        if best is None or bic < best[0]["bic"]:
            best = (entry, z, r)
    profile.sort(key=lambda e: e["n"])
    bics = np.array([e["bic"] for e in profile])
    for e in profile:
        e["delta_bic"] = float(e["bic"] - bics.min())
    entry, z, r = best
    n = entry["n"]

    # statistics at the optimum (r: its residuals), on the whole record
    m = tbar.size
    resid = resid_fn(m, n)
    from mujoco import minimize

    lo_z, hi_z = (space.lo / scale).reshape(-1, 1), (space.hi / scale).reshape(-1, 1)
    Jz, _ = minimize.jacobian_fd(resid, z.reshape(-1, 1), r.reshape(-1, 1), FD_STEP, 0, [lo_z, hi_z])
    x_hat = z * scale
    stats = _statistics(names, x_hat, r, Jz / scale[None, :], profile_n)

    sigs = model.evaluate([x_hat], m, n)[0]
    fitted = {s: sigs[s] for s in record.names}
    residual_rms = {s: float(np.sqrt(np.mean((fitted[s] - record.signals[s]) ** 2))) for s in record.names}
    params, x0, v0 = space.build(x_hat, n)
    from sloshval.engines.registry import simulate

    trajectory = simulate(params, x0, v0, float(tbar[-1]), engine=engine,
                          excitation=None if scenario.excitation.is_zero else scenario.excitation,
                          dt_out=min(scenario.dt_out, float(tbar[-1])), scale=scenario.scale,
                          **scenario.options.as_dict())
    x1max = float(np.max(np.abs(trajectory.x1)))
    verdicts, reasons, combos = _verdicts(names, x_hat, stats, x1max, space.family, profile_n, profile, n, params)
    info = {
        "fit": list(names) + (["n"] if profile_n else []), "units": record.units, "data": record.path,
        "scenario": scenario.path or scenario.name, "family": space.family,
        "start": dict(zip(names, space.start.tolist())),
        "bounds": {k: [float(a), float(b)] for k, a, b in zip(names, space.lo, space.hi)},
        "combinations": combos, "covariance": stats["covariance"],
        "chi2_reduced": stats["s2"], "dof": stats["dof"], "samples": int(m), "residuals": int(r.size),
        "windows_t_end": [float(tbar[e - 1]) for e in ends], "starts": len(starting), "seed": seed,
        "max_abs_x1": x1max, "engine_runs": model.runs, "iterations": iterations,
        "wall_s": time.perf_counter() - t_start,
        "interval_formula": "s^2 = r.r/(N - p); Cov = s^2 (J^T J)^-1; estimate +- t(0.975, N - p) sqrt(Cov_jj) "
                            "(mujoco.sysid.calculate_intervals), r the residuals weighted by the noise estimates",
        "weak_fraction": WEAK_FRACTION,
    }
    if profile_n:
        stats["estimates"]["n"] = n
    return FitResult(
        names=tuple(info["fit"]), estimates=stats["estimates"], stderr=stats["stderr"],
        intervals=stats["intervals"], correlation=stats["correlation"], identifiability=verdicts,
        reasons=reasons, n=n, n_profile=[{k: v for k, v in e.items() if k != "starts"} | {"starts": e["starts"]}
                                         for e in profile],
        singular_values=stats["singular_values"], residual_rms=residual_rms, noise=noise, engine=engine,
        trajectory=trajectory, fitted=fitted, record=record, info=info,
    )


def _statistics(names, x_hat, r, J, profile_n) -> dict:
    from mujoco import sysid

    p = len(names)
    N = r.size
    dof = N - p - (1 if profile_n else 0)
    d = np.where(np.abs(x_hat) > 0, np.abs(x_hat), 1.0)
    Js = J * d[None, :]  # relative units: column j is dr/d(ln x_j)
    # calculate_intervals takes N - p degrees of freedom itself; the profiled n removes one more,
    # which moves s^2 by 1/(N - p) relative (N is in the hundreds at least): not corrected
    Sigma_s, half_s = sysid.calculate_intervals([r], Js, alpha=0.05)
    s2 = float(r @ r / (N - p))
    cov = Sigma_s * np.outer(d, d)
    half = np.asarray(half_s) * d
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    sv = np.linalg.svd(Js, compute_uv=False)
    _, _, Vt = np.linalg.svd(Js, full_matrices=False)
    return {
        "estimates": dict(zip(names, x_hat.tolist())),
        "stderr": dict(zip(names, se.tolist())),
        "half": half, "se": se, "cov_arr": cov, "Js": Js, "Vt": Vt, "sv": sv, "s2": s2, "dof": dof,
        "intervals": {k: (float(x - h), float(x + h)) for k, x, h in zip(names, x_hat, half)},
        "correlation": {a: {b: float(corr[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)},
        "covariance": {a: {b: float(cov[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)},
        "singular_values": sv.tolist(),
    }


_WALL = {"beta", "b"}


def _verdicts(names, x_hat, st, x1max, family, profile_n, profile, n, params):
    from scipy import special

    verdicts, reasons, combos = {}, {}, {}
    half, sv, Vt = st["half"], st["sv"], st["Vt"]
    corr = st["correlation"]
    rel_sv = sv / sv[0] if sv.size and sv[0] > 0 else sv
    null_dirs = [Vt[i] for i in range(len(sv)) if rel_sv[i] < NULL_RATIO]
    partners = {}
    for v in null_dirs:
        big = [names[j] for j in np.argsort(-np.abs(v)) if abs(v[j]) > NULL_SHARE]
        for a in big:
            partners.setdefault(a, set()).update(b for b in big if b != a)
    # the wall force at the record's largest |x1| against its value at the wall: below 1 % the
    # record stays off the walls and the wall law barely acts
    walls_missed = x1max ** (2 * n - 1) < 0.01
    wall_note = (f"the record stays off the walls (max |x1| = {x1max:.3g}), so the wall force "
                 f"{'beta' if family == 'dimensionless' else 'b'} x1^(2n-1) stays below {x1max ** (2 * n - 1):.2g} "
                 f"of its value at the wall and n barely acts")
    dof = max(st["dof"], 1)
    tq = float(special.stdtrit(dof, 0.975))
    for j, name in enumerate(names):
        x, h = float(x_hat[j]), float(half[j])
        rel = h / abs(x) if x != 0 else math.inf
        if rel > 1.0 or (name in partners and partners[name]):
            verdict = "not identifiable"
        elif rel > WEAK_FRACTION:
            verdict = "weakly identified"
        else:
            verdict = "identified"
        why = f"95 % half-width {h:.3g} is {rel:.3g} of the estimate" if math.isfinite(rel) else \
            "the 95 % interval is unbounded (a null direction of J^T J)"
        if verdict == "identified":
            why += f" (<= {WEAK_FRACTION:g})"
        elif verdict == "weakly identified":
            why += f" (> {WEAK_FRACTION:g}, <= 1)"
        else:
            why += " (> 1: the data cannot tell it from zero or from twice its value)"
        if name in partners and partners[name]:
            others = sorted(partners[name])
            why = why.split(" (")[0] + " (read off a null direction: not a measurement)"

            why += f"; the data see it only together with {', '.join(others)} (a singular value " \
                   f"{rel_sv[-1]:.2g} of the largest; correlation " \
                   f"{', '.join(f'{corr[name][o]:+.5f}' for o in others)})"
        if name in _WALL and walls_missed:
            why += "; " + wall_note
        verdicts[name] = verdict
        reasons[name] = why
    # the combination a pair is seen through: x_i x_j^e, with e from the pair's null direction
    seen = set()
    for v in null_dirs:
        big = [j for j in np.argsort(-np.abs(v)) if abs(v[j]) > NULL_SHARE]
        if len(big) != 2:
            continue
        i, j = sorted(big)
        key = (names[i], names[j])
        if key in seen:
            continue
        seen.add(key)
        e_measured = -v[i] / v[j]  # u = (1, e) is orthogonal to the null direction (v_i, v_j) in ln-space
        # the exponent is read off a finite-difference Jacobian (~1e-3 relative); within 1 % of an
        # integer it is taken as that integer, since an error of 1e-3 in it moves x_i x_j^e by
        # 1e-3 ln(x_j): more than the combination's own uncertainty when x_j is far from 1
        e = float(round(e_measured)) if abs(e_measured - round(e_measured)) <= 0.01 * abs(e_measured) else e_measured
        u = np.zeros(len(names))
        u[i], u[j] = 1.0, e
        # variance of u.ln(x) from the pseudo-inverse that leaves the null directions out
        Js = st["Js"]
        JtJ_pinv = np.linalg.pinv(Js.T @ Js, rcond=NULL_RATIO**2)
        var = st["s2"] * float(u @ JtJ_pinv @ u)
        lv = math.log(abs(x_hat[i])) + e * math.log(abs(x_hat[j]))
        sd = math.sqrt(max(var, 0.0))
        label = f"{names[i]}*{names[j]}^({e:.4g})"
        combos[label] = {"of": [names[i], names[j]], "exponent": e, "exponent_measured": float(e_measured),
                         "estimate": math.exp(lv), "stderr": math.exp(lv) * sd,
                         "interval": [math.exp(lv - tq * sd), math.exp(lv + tq * sd)],
                         "relative_singular_value": float(rel_sv[-1])}
        for nm in (names[i], names[j]):
            reasons[nm] += f"; the combination {label} = {math.exp(lv):.6g} is determined " \
                           f"(95 % [{math.exp(lv - tq * sd):.6g}, {math.exp(lv + tq * sd):.6g}])"
    if profile_n:
        others = sorted(e["delta_bic"] for e in profile if e["n"] != n)
        margin = others[0] if others else 0.0
        if len(profile) < 2:
            verdict, why = "not identifiable", "only one n was tried"
        elif margin > BIC_STRONG:
            verdict, why = "identified", f"BIC margin {margin:.3g} over the next n (> {BIC_STRONG:g})"
        elif margin > BIC_WEAK:
            verdict, why = "weakly identified", f"BIC margin {margin:.3g} over the next n ({BIC_WEAK:g}-{BIC_STRONG:g})"
        else:
            verdict, why = "not identifiable", f"BIC margin {margin:.3g} over the next n (< {BIC_WEAK:g})"
        if walls_missed:
            why += "; " + wall_note
        verdicts["n"], reasons["n"] = verdict, why
    return verdicts, reasons, combos
