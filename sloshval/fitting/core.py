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

What is reported (the statistics and verdicts: ``sloshval.fitting.verdict``)
------------------------------------------------------------------------
Estimates, 95 % intervals, correlations and singular values from the Jacobian at the optimum,
and per parameter (and n) whether the data determine it, with the reason.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from sloshval.core.errors import InputError
from sloshval.core.options import RunOptions
from sloshval.engines.registry import PYTHON_ENGINES, check_cost, simulate
from sloshval.fitting.accuracy import engine_accuracy
from sloshval.fitting.data import UNITS, Record, noise_level, read_record
from sloshval.fitting.liquid import is_liquid_record, read_liquid_record
from sloshval.fitting.model import JointModel, JointResiduals, Model, Residuals
from sloshval.fitting.space import Space, make_space
from sloshval.fitting.spec import (
    FIT_ENGINES,
    FitSpec,
    check_fit_values,
    check_names,
    load_fit_scenario,
    parse_bounds,
    parse_n_range,
)
from sloshval.fitting.verdict import (
    WEAK_FRACTION,
    at_bound,
    bic,
    goodness_of_fit,
    identifiability,
    joint_goodness_of_fit,
    joint_residual_structure,
    residual_structure,
    statistics,
)
from sloshval.inputs.excitation.base import Excitation
from sloshval.inputs.limits import MAX_FIT_PYTHON_STEPS, MAX_FIT_STEPS
from sloshval.inputs.scenario import Scenario
from sloshval.inputs.shake_table import table_motion
from sloshval.model.params import DimensionlessParams
from sloshval.model.trajectory import Trajectory
from sloshval.tank.geometry import TANK_DEFINED_PARAMS

__all__ = ["fit", "FitResult", "RecordFit"]

#: forward-difference step in the scaled variables (relative change of each parameter): large
#: against the adaptive solver's own noise (rtol 1e-8 gives ~1e-8/1e-4 = 1e-4 relative error in a
#: column) and small against the curvature of the model (its truncation error is ~1e-4 relative)
FD_STEP = 1e-4
#: iterations allowed to each start beyond the first on the first window
START_ITER = 12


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
    #: every record of the fit (``RecordFit``), in the order given; one for a single record
    records: tuple = ()

    def to_dict(self) -> dict:
        """Plain data (the object that `sloshval fit --json` prints and `fit.json` holds)."""
        return {
            "estimates": dict(self.estimates), "stderr": dict(self.stderr),
            "intervals": {k: list(v) for k, v in self.intervals.items()},
            "identifiability": dict(self.identifiability), "reasons": dict(self.reasons),
            "n": self.n, "n_profile": list(self.n_profile), "correlation": self.correlation,
            "singular_values": list(self.singular_values), "residual_rms": dict(self.residual_rms),
            "noise": dict(self.noise), "engine": self.engine, **self.info,
            "records": [r.to_dict() for r in self.records],
        }


@dataclass(frozen=True, eq=False)
class RecordFit:
    """One record of a fit at the optimum: its data (``record``, ``where`` its name in messages), the excitation it
    was made under, the model's ``fitted`` signals at its times, ``residual_rms`` and ``noise`` per signal, the fitted
    model's ``trajectory`` over it, its ``goodness_of_fit`` (chi2 per signal) and ``residual_structure`` (chi2 by
    phase of the cycle and by |x1|), so that a misfit of one record is not averaged away by the others."""

    record: Record
    where: str
    excitation: object
    fitted: dict
    residual_rms: dict
    noise: dict
    trajectory: Trajectory
    goodness_of_fit: dict
    residual_structure: dict
    max_abs_x1: float
    reading: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        exc = self.excitation
        return {
            "data": self.record.path if self.record.path is not None else self.where,
            "excitation": exc.describe(), "excitation_spec": exc.to_spec(), "samples": len(self.record),
            "signals": list(self.record.names), "residual_rms": dict(self.residual_rms), "noise": dict(self.noise),
            "chi2": dict(self.goodness_of_fit["chi2"]), "fits": self.goodness_of_fit["fits"],
            "goodness_of_fit": self.goodness_of_fit, "residual_structure": self.residual_structure,
            "max_abs_x1": self.max_abs_x1, **({"record": self.reading} if self.reading else {}),
        }


# ---------------------------------------------------------------- the fit
def _first_window(tbar: np.ndarray, params: DimensionlessParams) -> float:
    from sloshval.model.modes import linear_modes  # noqa: PLC0415  (defers scipy: sloshval.model.modes loads it)

    period = 2 * math.pi / linear_modes(params).omega1
    return period


def _check_length(record: Record, tbar: np.ndarray, params: DimensionlessParams, where: str) -> float:
    period = _first_window(tbar, params)
    span = float(tbar[-1] - tbar[0])
    if span < period:
        last = record.row(len(record) - 1)
        unit = "s" if record.units == "physical" else "t_bar"
        scale = (tbar[-1] / record.t[-1]) if record.t[-1] != 0 else 1.0
        raise InputError(f"{where}: {last}, column 't': the record spans {record.t[-1] - record.t[0]:.4g} {unit}, "
                         f"shorter than one period of the slowest linear mode ({period / scale:.4g} {unit}); "
                         f"the fit needs at least that")
    return period


def _windows(tbars: list, period: float) -> list[tuple]:
    """End indices of the growing windows, one per record (the last: every record whole). The windows are
    in time, common to all records: each record takes its samples with t_bar <= T."""
    total = max(float(tb[-1]) for tb in tbars)
    first = max(2.0 * period, total / 4.0)
    ends = []
    T = first
    while T < total * 0.999:
        ends.append(tuple(int(np.searchsorted(tb, T, side="right")) for tb in tbars))
        T *= 2.0
    ends.append(tuple(tb.size for tb in tbars))
    return ends


@dataclass(frozen=True)
class _Part:
    """One record of a fit: the scenario under the record's own excitation, the record, its name in messages."""

    scenario: Scenario
    record: Record
    where: str


@dataclass(frozen=True)
class _Setup:
    """The checked inputs of one fit (``_resolve``); ``parts`` the records (one, or several fitted jointly),
    ``record``/``where`` the first's, ``joint`` whether several records were asked for (a list)."""

    scenario: Scenario
    record: Record
    where: str
    engine: str
    names: tuple
    profile_n: bool
    n0: int
    n_values: list
    space: Space
    starts: int
    seed: int
    rtol: float
    max_iter: int
    parts: tuple = ()
    joint: bool = False


@dataclass(frozen=True)
class _Data:
    """One record's data, noise and model in a fit."""

    part: _Part
    tbar: np.ndarray
    noise: dict
    model: Model
    residuals: Residuals


def fit(scenario, data=None, fit=(), *, engine: str | None = None, units: str | None = None, bounds=None,
        starts: int | None = None, seed: int | None = None, n_range=None, fit_initial: bool | None = None,
        rtol: float | None = None, max_iter: int | None = None, growing: bool = True, progress=None,
        allow_python: bool = False, run_options: dict | None = None, signals=None, excitations=None) -> FitResult:
    """Fit the model's parameters ``fit`` (names) to the record ``data``, or jointly to several.

    scenario: a Scenario, or a path to a scenario file (its optional [fit] table gives defaults);
    data: a Record or a CSV or Parquet path (read with ``units``), or a list of records fitted jointly with one
    parameter vector, each item a record or a pair (record, excitation), the excitation an Excitation or a one-line spec
    (``sloshval run --excitation``; None: the scenario's) under which that record was made; None: the scenario
    file's ``[fit] records``; excitations: instead of pairs, the records' excitations in the order of the list
    ``data`` (one per record); engine: one of ``FIT_ENGINES``;
    bounds: {name: (lo, hi)} or ["NAME=LO:HI", ...]; starts/seed: the multi-start; n_range
    (lo, hi): the exponents profiled when "n" is among ``fit``; fit_initial: also fit the initial
    state (x1_0, x2_0, v1_0, v2_0, paper coordinates); rtol: the scipy engines' tolerance;
    progress: a callable taking one line of text; allow_python: let a scenario file's `python`
    excitation import its target; run_options: [run] options replacing the scenario's (``--integrator``,
    ``--timestep``); signals: the signals taken from a liquid engine's SI record (``sloshval.fitting.liquid``;
    default the tank's motion, x_tank). See the module docstring for the method.
    """
    t_start = time.perf_counter()
    setup = _resolve(scenario, _paired(data, excitations), fit, engine, units, bounds, starts, seed, n_range,
                     fit_initial, rtol, max_iter, allow_python, run_options, signals)
    space = setup.space
    scale = np.where(np.abs(space.start) > 0, np.abs(space.start), (space.hi - space.lo) / 10.0)
    datas = [_record_data(setup, part, scale) for part in setup.parts]
    period = min(_first_window(d.tbar, setup.scenario.params) for d in datas)
    ends = _windows([d.tbar for d in datas], period) if growing else [tuple(d.tbar.size for d in datas)]
    say = progress or (lambda line: None)
    model = JointModel([d.model for d in datas])
    residuals = JointResiduals(model, [d.residuals for d in datas], scale)
    starting = _starting_points(space, scale, setup.starts, setup.seed)
    _bound_work(setup, model, datas, ends)
    profile, best, iterations = _profile(setup, residuals, scale, starting, ends, datas, say)
    return _result(setup, datas, residuals, scale, ends, starting, profile, best, iterations, t_start)


def _record_data(setup: _Setup, part: _Part, scale: np.ndarray) -> _Data:
    """One record's times in t_bar, noise estimates, weighted data, Model (on its own scenario) and Residuals."""
    record, where = part.record, part.where
    tbar, _ = _record_times(part.scenario, record, where)
    noise = {s: noise_level(record.t, y) for s, y in record.signals.items()}
    for s, y in record.signals.items():
        if noise[s] <= max(1e-12 * float(np.max(np.abs(y))), 1e-300):  # noise_level's floor: no noise seen
            raise InputError(f"{where}: column {s!r}: the signal is constant or piecewise exactly linear (most "
                             f"samples lie on the line through their neighbours), so its noise level cannot be "
                             f"estimated and a fit to it would weigh it without bound; a record must show its "
                             f"measurement noise")
    data_vec = np.concatenate([record.signals[s] / noise[s] for s in record.names])
    space = dataclasses.replace(setup.space, scenario=part.scenario)
    model = Model(space, record, tbar, setup.engine, setup.rtol)
    return _Data(part=part, tbar=tbar, noise=noise, model=model,
                 residuals=Residuals(model, record, noise, data_vec, scale))


def _t_end(datas: list, m) -> float:
    """The window's end in t_bar: the last time any record has in it (one end index per record)."""
    return max((float(d.tbar[mk - 1]) for d, mk in zip(datas, m) if mk > 0), default=0.0)


def _items(data, spec: FitSpec) -> tuple[list, bool]:
    """``data`` as [(record, excitation or None), ...] and whether several records were asked for (a list);
    None: the [fit] records."""
    if data is None:
        if not spec.records:
            raise InputError("--data: no record is given; give --data FILE (repeatable: several records fitted "
                             "jointly) or a [fit] records list in the scenario file", "--data", None)
        return list(spec.records), True
    if isinstance(data, (list, tuple)):
        if not data:
            raise InputError("--data: the list of records is empty; give at least one record", "--data", [])
        items = []
        for k, item in enumerate(data):
            if isinstance(item, (list, tuple)):
                if len(item) != 2:
                    raise InputError(f"data[{k}]: an item of a list of records is a record or a pair (record, "
                                     f"excitation), got {len(item)} elements", f"data[{k}]", None)
                items.append((item[0], item[1]))
            else:
                items.append((item, None))
        return items, True
    return [(data, None)], False


def _paired(data, excitations):
    """``data`` with ``excitations`` (one per record of the list ``data``) paired in: [(record, excitation), ...]."""
    if excitations is None:
        return data
    excitations = list(excitations)
    if not isinstance(data, (list, tuple)):
        raise InputError("`excitations` pairs with a list of records `data`; give data as a list (one excitation per "
                         "record)", "excitations", None)
    if len(excitations) != len(data):
        raise InputError(f"`excitations` has {len(excitations)} entries and `data` {len(data)} records: give one "
                         f"excitation per record, in order (None: the scenario's)", "excitations", len(excitations))
    if any(isinstance(item, (list, tuple)) for item in data):
        raise InputError("`excitations` is given and `data` holds (record, excitation) pairs: give the excitations "
                         "one way", "excitations", None)
    return list(zip(data, excitations))


def _kind(record: Record) -> str:
    """What kind of record this is: the records of one fit must agree."""
    return "a liquid engine's record (SI units)" if record.meta.get("liquid") else \
        f"a plain record in {record.units} units"


def _read(data, scenario, units, signals, spec) -> Record:
    """One record read (a Record as it is, a liquid engine's CSV through the scenario's [tank], a plain CSV)."""
    if not isinstance(data, Record) and is_liquid_record(data):
        # the liquid engine's SI record: physical by construction, converted through the scenario's [tank]
        if units is not None and units != "physical":
            raise InputError(f"--units {units!r}: {os.fspath(data)} is a liquid engine's record, in SI units; give "
                             f"--units physical or leave it out")
        return read_liquid_record(data, scenario, signals if signals is not None else spec.signals)
    if signals is not None:
        raise InputError(f"--signals {','.join(signals)!r}: it chooses the signals of a liquid engine's record; "
                         f"the record's own columns are its signals")
    units = units if units is not None else spec.units
    if units not in UNITS:
        raise InputError(f"--units must be one of {', '.join(UNITS)}, got {units!r}")
    return data if isinstance(data, Record) else read_record(data, units=units)


def _under(scenario: Scenario, excitation, where: str, allow_python: bool) -> Scenario:
    """The scenario with its excitation replaced by a record's own (None: as it is), checked against the mounting
    (a shake table takes the table's displacement in SI units, ``sloshval.inputs.shake_table``)."""
    if excitation is None:
        return scenario
    shown = excitation if isinstance(excitation, str) else getattr(excitation, "describe", lambda: repr(excitation))()
    try:
        if not isinstance(excitation, (str, Excitation)):
            raise InputError(f"an excitation is an Excitation or a one-line spec, got {type(excitation).__name__}")
        out = scenario.with_excitation(excitation, allow_python=allow_python)
        if out.liquid is not None and out.liquid.mounting == "shake-table":
            table_motion(None if out.excitation.is_zero else out.excitation, out.physical)
    except InputError as exc:
        raise InputError(f"the excitation of {where} ({shown}): {exc}", "--excitation", shown) from None
    return out


def _resolve(scenario, data, fit, engine, units, bounds, starts, seed, n_range, fit_initial, rtol,
             max_iter, allow_python=False, run_options=None, signals=None) -> _Setup:
    """The arguments of ``fit`` checked, with the [fit] table's defaults where an argument is None."""
    spec = FitSpec()
    if isinstance(scenario, (str, os.PathLike)):
        scenario, spec = load_fit_scenario(scenario, allow_python=allow_python)
    if not isinstance(scenario, Scenario):
        raise InputError(f"`scenario` must be a Scenario or a scenario file, got {type(scenario).__name__}")
    if run_options:
        scenario = scenario.replace(options=RunOptions.from_mapping(dict(scenario.options.as_dict(), **run_options),
                                                                    "run_options"))
    engine = engine if engine is not None else spec.engine
    if engine not in FIT_ENGINES:
        raise InputError(f"--engine {engine!r} cannot fit a record (engines that can: {', '.join(FIT_ENGINES)}; "
                         f"the STTT series describes periodic orbits only, not an arbitrary record)")
    items, joint = _items(data, spec)
    parts = []
    for k, (item, excitation) in enumerate(items):
        record = _read(item, scenario, units, signals, spec)
        where = record.path or (f"record {k + 1}" if joint else "record")
        if parts and _kind(record) != _kind(parts[0].record):
            raise InputError(f"{where}: {_kind(record)}, but {parts[0].where} is {_kind(parts[0].record)}; the "
                             f"records of one fit must be of one kind (all liquid engine records, or all plain "
                             f"records in the same units)", "--data", where)
        parts.append(_Part(scenario=_under(scenario, excitation, where, allow_python), record=record, where=where))
    record, where = parts[0].record, parts[0].where
    given = check_fit_values(**{k: v for k, v in (("starts", starts), ("seed", seed), ("rtol", rtol),
                                                   ("max_iter", max_iter)) if v is not None})
    starts, seed = given.get("starts", spec.starts), given.get("seed", spec.seed)
    rtol, max_iter = given.get("rtol", spec.rtol), given.get("max_iter", spec.max_iter)
    fit_initial = bool(fit_initial if fit_initial is not None else spec.fit_initial)
    names, profile_n = check_names(fit if fit else spec.fit, fit_initial)
    _check_tank_names(scenario, names)
    for part in parts:
        _check_table(part.scenario, part.record, engine, part.where)
    n_range_given = n_range is not None
    if n_range_given:
        n_range = parse_n_range(n_range, "--n-range")
    else:
        n_range = spec.n_range  # the [fit] table's: used only when n is profiled
    n0 = scenario.params.n
    if profile_n:
        lo_n, hi_n = n_range if n_range else (max(1, n0 - 2), n0 + 2)
        n_values = list(range(lo_n, hi_n + 1))
    else:
        if n_range_given:
            raise InputError("--n-range is given but `n` is not among --fit; add n to profile it")
        n_values = [n0]
    bounds = parse_bounds(bounds if bounds is not None else spec.bounds)
    space = make_space(scenario, list(names), bounds, n_values)
    if scenario.orbit is not None and scenario.x0 is None:
        raise InputError(f"{scenario.path or scenario.name}: a fit needs [initial] x and v (the state at t = 0)")
    return _Setup(scenario=scenario, record=record, where=where, engine=engine, names=names, profile_n=profile_n,
                  n0=n0, n_values=n_values, space=space, starts=starts, seed=seed, rtol=rtol, max_iter=max_iter,
                  parts=tuple(parts), joint=joint)


def _bound_work(setup: _Setup, model: JointModel, datas: list, ends: list) -> None:
    """Bound the fit as a whole, before it starts and while it runs.

    One run over a whole record is held to the budget of one run (``check_cost``: the exact step count of
    a MuJoCo run at a fixed timestep, else the estimate). The fit is held to ``MAX_FIT_STEPS`` (MuJoCo) or
    ``MAX_FIT_PYTHON_STEPS`` (the engines that integrate in Python) in all, every record's runs counted:
    refused before it starts where even its fewest runs exceed that (each solve at least one
    Levenberg-Marquardt iteration, one run of each record per fitted parameter and one more: every start on
    the first window, each further window, each other n of the profile on the whole records), and stopped
    where the runs it has made exceed it."""
    engine = setup.engine
    timestep = setup.scenario.mujoco_timestep if engine.startswith("mujoco") else None

    def counter(sc: Scenario):
        x0, v0 = sc.x0, sc.v0
        bound = None if sc.excitation.is_zero else sc.excitation.bind(sc.physical)

        def steps(t_end: float) -> float:
            if timestep is not None:
                return t_end / sc.physical.time_scale / timestep
            return check_cost(engine, sc.params, sc.physical, x0, t_end, bound, None, v0=v0,
                              scipy_method=sc.option("scipy_method")) or 0.0
        return steps, bound

    counters = []
    for d in datas:
        sc = d.part.scenario
        steps, bound = counter(sc)
        check_cost(engine, sc.params, sc.physical, sc.x0, float(d.tbar[-1]), bound, timestep, v0=sc.v0,
                   scipy_method=sc.option("scipy_method"))
        counters.append(steps)

    def runs(m) -> float:  # one run of every record on the window m
        return sum(steps(float(d.tbar[mk - 1])) for steps, d, mk in zip(counters, datas, m) if mk > 0)

    per_iteration = len(setup.names) + 1
    fewest = per_iteration * (setup.starts * runs(ends[0]) + sum(runs(m) for m in ends[1:]) +
                              (len(setup.n_values) - 1) * runs(ends[-1]))
    cap = MAX_FIT_PYTHON_STEPS if engine in PYTHON_ENGINES else MAX_FIT_STEPS
    change = ("raise --timestep, " if timestep is not None else "") + \
        "fit fewer parameters, give fewer --starts or a narrower --n-range, or a shorter record" + \
        (" or fewer records" if len(datas) > 1 else "")
    if fewest > cap:
        field, value = ("--timestep", timestep) if timestep is not None else ("--starts", setup.starts)
        whole = (f"a run over the whole record being {runs(ends[-1]):.3g} steps" if len(datas) == 1 else
                 f"one run of each of the {len(datas)} records being {runs(ends[-1]):.3g} steps in all")
        raise InputError(f"this fit needs at least {fewest:.3g} integration steps (its fewest runs: one iteration of "
                         f"{per_iteration} runs for each of {setup.starts} starts, {len(ends) - 1} further windows "
                         f"and {len(setup.n_values) - 1} other n, {whole} on `{engine}`); at most {cap:.3g} are "
                         f"allowed for a fit as a whole ({change})", field, value)
    model.steps, model.budget, model.why = counters, cap, change


def _check_tank_names(scenario: Scenario, names) -> None:
    """With a [tank], lam and nu are the tank's pendulum length (the record's time t_bar = t sqrt(g/l) and an SI
    excitation's conversion use it): a fit that moved them would rescale the record under itself. theta0 and mu
    (the sloshing mass m, with the liquid's total mass kept) may be fitted: they leave the time scale alone."""
    if getattr(scenario, "tank", None) is None:
        return
    for name in names:
        if name in ("lam", "nu"):
            raise InputError(f"--fit {name}: with a [tank] {TANK_DEFINED_PARAMS[name]}, and l sets the record's "
                             f"time t_bar = t sqrt(g/l); fit theta0, beta (b), delta1 (d), mu (m) and n, or change "
                             f"the tank's l through its geometry")


def _check_table(scenario: Scenario, record: Record, engine: str, where: str) -> None:
    """A shake-table scenario is fitted by the scipy engines on the table (force, theta, x1); the force is a
    shake-table signal only."""
    table = scenario.liquid is not None and scenario.liquid.mounting == "shake-table"
    if not table:
        if "force" in record.names:
            raise InputError(f"{where}: column 'force' (the liquid's force on the tank) is fitted on a shake table; "
                             f"{scenario.path or scenario.name} has the tank on the rods")
        return
    if engine not in ("scipy", "scipy-eq14"):
        raise InputError(f"--engine {engine}: a fit on a shake table runs the scipy engines' table mounting "
                         f"(eq. 8t or 14t); give --engine scipy or scipy-eq14")
    bad = [s for s in record.names if s not in ("force", "theta", "x1")]
    if bad:
        raise InputError(f"{where}: column {bad[0]!r} on a shake table: the tank's motion is prescribed; fit force, "
                         f"theta or x1")


def _record_times(scenario: Scenario, record: Record, where: str) -> tuple[np.ndarray, float]:
    """The record's times in t_bar (the model's time; l and g are not fitted), checked, and the
    period of the slowest linear mode."""
    w = scenario.physical.time_scale
    tbar = record.t * w if record.units == "physical" else record.t
    if tbar[0] < -1e-12:
        raise InputError(f"{where}: {record.row(0)}, column 't': t = {record.t[0]!r} lies before the scenario's "
                         f"initial state at t = 0")
    period = _check_length(record, tbar, scenario.params, where)
    return tbar, period


def _starting_points(space: Space, scale: np.ndarray, starts: int, seed: int) -> list:
    """The scaled starting points: the scenario's values, then ``starts - 1`` seeded draws,
    log-uniform inside positive bounds (uniform otherwise)."""
    rng = np.random.default_rng(seed)
    starting = [space.start / scale]
    for _ in range(starts - 1):
        lo, hi = space.lo, space.hi
        positive = lo > 0
        draw = np.where(positive, np.exp(rng.uniform(np.log(np.where(positive, lo, 1.0)),
                                                     np.log(np.where(positive, hi, 2.0)))),
                        rng.uniform(lo, hi))
        starting.append(draw / scale)
    return starting


def _solve(residuals: JointResiduals, space: Space, scale: np.ndarray, z0, m: tuple, n: int, its_max: int):
    """One box-bounded Levenberg-Marquardt fit on the window m (the first m_k times of record k) at n:
    (z, cost, iterations, residuals, engine runs)."""
    from mujoco import minimize  # noqa: PLC0415  (defers mujoco)

    resid = residuals.at(m, n)
    z, trace = minimize.least_squares(np.asarray(z0, float), resid, bounds=[space.lo / scale, space.hi / scale],
                                      eps=FD_STEP, max_iter=its_max, verbose=0, xtol=1e-6, gtol=1e-10,
                                      x_scale="jac", mu_factor=10.0 ** 0.5)
    r = resid(z.reshape(-1, 1))[:, 0]  # the optimiser's last point: from ``recent``, not run again
    return z.reshape(-1), float(r @ r), len(trace), r, resid.runs


def _profile(setup: _Setup, residuals: JointResiduals, scale: np.ndarray, starting: list, ends: list, datas: list,
             say) -> tuple[list, tuple, int]:
    """The fit at every n of the profile: (the entries sorted by n, each with its BIC and
    delta_bic; (best entry, its z, its residuals); iterations in all)."""
    names, space, max_iter = setup.names, setup.space, setup.max_iter
    n_values, n0 = setup.n_values, setup.n0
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
        if warm is None:
            z, cost, r, runs, its = _fit_from_starts(setup, residuals, scale, starting, ends, datas, n, say)
            iterations += its
            warm = z.copy()
        else:
            z, cost, its, r, nruns = _solve(residuals, space, scale, warm, ends[-1], n, max_iter)
            iterations += its
            runs = [{"start": dict(zip(names, (warm * scale).tolist())), "cost": cost,
                     "estimate": dict(zip(names, (z * scale).tolist()))}]
            say(f"n = {n}: from the n = {n_first} estimate on t_bar <= {_t_end(datas, ends[-1]):.4g}: cost {cost:.6g} "
                f"({its} iterations, {nruns} engine runs)")
        N = residuals.data_vec.size
        k_par = len(names) + (1 if setup.profile_n else 0)
        entry = {"n": n, "cost": cost, "bic": bic(cost, N, k_par), "estimates": dict(zip(names, (z * scale).tolist())),
                 "starts": runs}
        profile.append(entry)
        if best is None or entry["bic"] < best[0]["bic"]:
            best = (entry, z, r)
    profile.sort(key=lambda e: e["n"])
    bics = np.array([e["bic"] for e in profile])
    for e in profile:
        e["delta_bic"] = float(e["bic"] - bics.min())
    return profile, best, iterations


def _fit_from_starts(setup: _Setup, residuals: JointResiduals, scale: np.ndarray, starting: list, ends: list,
                     datas: list, n: int, say) -> tuple:
    """Every start on the first window at n, then the best one on through the growing windows:
    (z, cost, residuals, the starts' runs, iterations)."""
    names, space, max_iter = setup.names, setup.space, setup.max_iter
    runs, found, iterations = [], [], 0
    for k, z0 in enumerate(starting):
        # an extra start only has to show that it beats the others on the first window
        its_max = max_iter if k == 0 else min(max_iter, START_ITER)
        z, cost, its, r, nruns = _solve(residuals, space, scale, z0, ends[0], n, its_max)
        iterations += its
        found.append((z, cost, r))
        runs.append({"start": dict(zip(names, (z0 * scale).tolist())), "cost": cost,
                     "estimate": dict(zip(names, (z * scale).tolist()))})
        say(f"n = {n}: start {k + 1}/{len(starting)} on t_bar <= {_t_end(datas, ends[0]):.4g}: cost {cost:.6g} "
            f"({its} iterations, {nruns} engine runs)")
    z, cost, r = found[int(np.argmin([f[1] for f in found]))]
    for m in ends[1:]:
        z, cost, its, r, nruns = _solve(residuals, space, scale, z, m, n, max_iter)
        iterations += its
        say(f"n = {n}: window t_bar <= {_t_end(datas, m):.4g}: cost {cost:.6g} ({its} iterations, {nruns} engine "
            f"runs)")
    return z, cost, r, runs, iterations


def _result(setup: _Setup, datas: list, residuals: JointResiduals, scale: np.ndarray, ends: list, starting: list,
            profile: list, best: tuple, iterations: int, t_start: float) -> FitResult:
    """Statistics and verdicts at the best n's optimum on the whole records, the fitted model's
    trajectory of each record, and the FitResult that holds them."""
    scenario, space, names, engine = setup.scenario, setup.space, setup.names, setup.engine
    profile_n, seed, model = setup.profile_n, setup.seed, residuals.model
    entry, z, r = best
    n = entry["n"]

    # statistics at the optimum (r: its residuals), on the whole records (the joint Jacobian)
    m = ends[-1]
    resid = residuals.at(m, n)
    from mujoco import minimize  # noqa: PLC0415  (defers mujoco)

    lo_z, hi_z = (space.lo / scale).reshape(-1, 1), (space.hi / scale).reshape(-1, 1)
    Jz, _ = minimize.jacobian_fd(resid, z.reshape(-1, 1), r.reshape(-1, 1), FD_STEP, 0, [lo_z, hi_z])
    x_hat = z * scale
    stats = statistics(names, x_hat, r, Jz / scale[None, :], profile_n)

    sigs = model.evaluate([x_hat], m, n)[0]
    params, x0, v0 = space.build(x_hat, n)
    fits = [_record_fit(d, sig, params, x0, v0, engine) for d, sig in zip(datas, sigs)]
    accuracy = engine_accuracy(model, residuals, x_hat, r, Jz, scale, stats["stderr"], names, n, m)
    x1max = max(f.max_abs_x1 for f in fits)
    first = fits[0]
    gof = first.goodness_of_fit if len(fits) == 1 else \
        joint_goodness_of_fit([(f.where, f.goodness_of_fit, len(f.record)) for f in fits])
    bounded = at_bound(names, x_hat, space.lo, space.hi)
    verdicts, reasons, combos = identifiability(names, x_hat, stats, x1max, space.family, profile_n, profile, n, params,
                                                gof=gof, bounded=bounded)
    info = {
        "fit": list(names) + (["n"] if profile_n else []), "units": first.record.units,
        "data": [f.record.path for f in fits] if setup.joint else first.record.path,
        "scenario": scenario.path or scenario.name, "family": space.family,
        "start": dict(zip(names, space.start.tolist())),
        "bounds": {k: [float(a), float(b)] for k, a, b in zip(names, space.lo, space.hi)},
        "combinations": combos, "covariance": stats["covariance"],
        "chi2_reduced": stats["s2"], "dof": stats["dof"], "samples": int(sum(m)), "residuals": int(r.size),
        "windows_t_end": [_t_end(datas, e) for e in ends], "starts": len(starting), "seed": seed,
        "max_abs_x1": x1max, "engine_runs": model.runs, "iterations": iterations,
        "wall_s": time.perf_counter() - t_start,
        "interval_formula": "s^2 = r.r/(N - p); Cov = s^2 (J^T J)^-1; estimate +- t(0.975, N - p) sqrt(Cov_jj) "
                            "(mujoco.sysid.calculate_intervals), r the residuals weighted by the noise estimates",
        "weak_fraction": WEAK_FRACTION, "fits": gof["fits"], "goodness_of_fit": gof,
        "at_bound": {k: {"side": s, "bound": v} for k, (s, v) in bounded.items()},
        "accuracy": accuracy,
        # one record: its structure; several: pooled over them, and each record's in ``records`` (a misfit
        # shown on the record where it is)
        "residual_structure": first.residual_structure if len(fits) == 1 else joint_residual_structure(
            [(f.record, f.fitted, f.noise, np.interp(d.tbar, f.trajectory.t, f.trajectory.x[:, 0]))
             for f, d in zip(fits, datas)]),
        **({"record": first.reading} if first.reading else {}),
    }
    if profile_n:
        stats["estimates"]["n"] = n
    return FitResult(
        names=tuple(info["fit"]), estimates=stats["estimates"], stderr=stats["stderr"],
        intervals=stats["intervals"], correlation=stats["correlation"], identifiability=verdicts,
        reasons=reasons, n=n, n_profile=[{k: v for k, v in e.items() if k != "starts"} | {"starts": e["starts"]}
                                         for e in profile],
        singular_values=stats["singular_values"], residual_rms=first.residual_rms, noise=first.noise, engine=engine,
        trajectory=first.trajectory, fitted=first.fitted, record=first.record, info=info, records=tuple(fits),
    )


def _record_fit(d: _Data, sigs: dict, params, x0, v0, engine: str) -> RecordFit:
    """One record at the optimum: the fitted signals, their residual RMS against the noise, chi2, the fitted
    model's trajectory over the record (on the scenario's grid, under the record's excitation) and where in the
    cycle the model misses."""
    record, scenario = d.part.record, d.part.scenario
    fitted = {s: sigs[s] for s in record.names}
    residual_rms = {s: float(np.sqrt(np.mean((fitted[s] - record.signals[s]) ** 2))) for s in record.names}
    if engine.startswith("mujoco"):
        # the optimum's run as the fit made it, on the scenario's output grid (its accuracy: the
        # check below, not the run's own step doubling)
        trajectory = d.model.last[0]
    else:
        t_end = float(d.tbar[-1])
        trajectory = simulate(params, x0, v0, t_end, engine=engine,
                              excitation=None if scenario.excitation.is_zero else scenario.excitation,
                              dt_out=min(scenario.dt_out, t_end), scale=scenario.scale,
                              tank=scenario.tank, liquid=scenario.liquid, **scenario.options.as_dict())
    gof = goodness_of_fit(residual_rms, d.noise)
    # the model's x1 at the record's times (linear between the trajectory's samples: it only bins the residuals)
    structure = residual_structure(record, fitted, d.noise, np.interp(d.tbar, trajectory.t, trajectory.x[:, 0]))
    # a liquid record's reading (plain numbers and names; a synthetic record's meta holds arrays)
    reading = ({k: v for k, v in record.meta.items() if k in ("liquid", "m_liquid", "signals_from", "noise_x", "seed")}
               if record.meta.get("liquid") else {})
    return RecordFit(record=record, where=d.part.where, excitation=scenario.excitation, fitted=fitted,
                     residual_rms=residual_rms, noise=dict(d.noise), trajectory=trajectory, goodness_of_fit=gof,
                     residual_structure=structure, max_abs_x1=float(np.max(np.abs(trajectory.x1))), reading=reading)
