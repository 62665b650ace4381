"""Stepped-sine sweeps and 2-D response maps over any scenario value, as a lab runs them.

A sweep varies scenario values named by a PATH (``excitation.omega``, ``excitation[1].omega``
for the second of several entries, ``params.delta1``, ...). The first ``vary`` is the swept
axis; every further one adds an outer axis whose values are independent sweeps (a 2-D map).

Stepped sine. Along the swept axis a *chain* runs its points one after another: each point
starts from the previous point's final state, runs ``settle`` whole forcing periods, then
``measure`` whole periods. The forcing restarts at its own phase at every point: a point lasts
whole periods, so the force at its end equals the force at the next point's start (for a
swept frequency or a fixed amplitude the force is continuous from point to point). Chains
run ``up`` (the swept values ascending) and ``down``. With ``start="scenario"`` every point
starts from the scenario's initial state (direction ``none``); non-periodic excitations
(random, table, pulse, chirp, none) take that mode, with settle/measure in t_bar.

What a point reports (over the measured window, from samples at most the scenario's dt_out
apart, an integer number per forcing period): ``x1_max``, ``x2_max`` (max |x|), ``x1_rms``,
``x2_rms``, ``impacts`` (outward crossings of |x1| = 1, the walls), ``poincare`` (x1 once per
forcing period), ``period`` (the smallest k <= 8 for which the section repeats every k periods
within PERIOD_TOL of the point's x1_max, its k points distinct, else None), ``diverged`` (a
non-finite state, an engine failure, or |x| beyond ``bound``; reported, never dropped: the
next point of the chain restarts from the scenario's initial state and says so in ``start``).

Jumps: between neighbouring points of a chain where ``x1_max`` changes by more than
JUMP_FACTOR times the local trend (the median step of the JUMP_WINDOW steps on either side)
and by more than the factor JUMP_MIN_RATIO (steps taken in log x1_max).

Engines: ``mujoco-tree`` (default), ``mujoco``, ``scipy``, ``scipy-eq14``. MuJoCo chains run in
lockstep, one ``simulate_mujoco_batch`` call per point step (threads); scipy chains run one
per process. Every point of every chain is computed the same way whatever the number of
threads, processes or Dask workers, so results do not depend on them (bit for bit; test).
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import numbers
import os
import re
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sloshval.core.errors import EngineError
from sloshval.inputs.excitation.analytic import excitation_period as forcing_period
from sloshval.inputs.excitation.base import NoExcitation, Sum
from sloshval.inputs.scenario import Scenario, load_scenario
from sloshval.model.params import DimensionlessParams

__all__ = ["Vary", "SweepPlan", "SweepResult", "sweep", "plan_sweep", "valid_paths", "parse_vary", "set_value",
           "forcing_period", "SWEEP_ENGINES", "DIRECTIONS", "PERIOD_TOL", "PERIOD_FLOOR", "PERIOD_DISTINCT",
           "PERIOD_MAX", "JUMP_FACTOR", "JUMP_MIN_RATIO", "DEFAULT_BOUND", "MAX_POINTS"]

SWEEP_ENGINES = ("mujoco-tree", "mujoco", "scipy", "scipy-eq14")
DIRECTIONS = ("up", "down", "both")
STARTS = ("previous", "scenario")

#: A point's Poincare section (x1 once per forcing period) repeats every k periods when every
#: pair k periods apart differs by at most PERIOD_TOL times the response's own scale, its x1_max
#: over the measured window (not the section's values: the section may sit near a zero crossing
#: of x1). Relative, because what is left of a transient after the settle periods is a fraction
#: of the change of the steady orbit from the previous point, which scales with the response:
#: measured on the shipped demo (damped, delta1 = delta2 = 0.01, 150 settle periods), the
#: period-1 low branch repeats to 3e-4 .. 2e-3 of its x1_max, while the period-2 and
#: non-periodic motions differ by 3e-2 .. 0.5 of it between neighbouring periods. The former
#: absolute 2e-3 in x1 was 2.5 % of the motion at x1_max = 0.08 and let a decaying transient
#: pass as period 3 (omega = 2.42). Below PERIOD_FLOOR (wall angles) the scale is the floor:
#: a response that small is roundoff around rest.
PERIOD_TOL = 2e-3
PERIOD_FLOOR = 1e-9
#: A period k > 1 also needs the k section points to be distinct: every pair j < k periods apart
#: differs by more than PERIOD_DISTINCT times the tolerance. A section that nearly repeats every
#: period but not within the tolerance is a period-1 orbit with a transient left (beating with a
#: free mode near a fraction of the forcing frequency makes every 3rd point close), reported as
#: not periodic, not as period k.
PERIOD_DISTINCT = 10.0
PERIOD_MAX = 8
#: A jump is a step of log x1_max larger than JUMP_FACTOR times the local trend (the median
#: |step| of the JUMP_WINDOW neighbouring steps on either side) and a change by more than the
#: factor JUMP_MIN_RATIO: a resonance curve's own slope between neighbouring grid values stays
#: within a few times that of its neighbours, while a jump to another branch does not. A jump is
#: also the largest step among those neighbours: the steep flank right after a jump is not a
#: second jump (two jumps closer than JUMP_WINDOW grid steps are reported as one).
JUMP_FACTOR = 4.0
JUMP_WINDOW = 3
JUMP_MIN_RATIO = 1.25
DEFAULT_BOUND = 100.0  #: |x| (x1 in wall angles, x2 in theta0) beyond which a point has diverged
MAX_POINTS = 100_000  #: points in one sweep at most (a typo in a range should not run for a week)
DEFAULT_SETTLE, DEFAULT_MEASURE = 150, 30

_INTEGER_PARAMS = ("n", "p")
_PATH_RE = re.compile(r"^(params|excitation|tank)(?:\[(\d+)\])?\.([A-Za-z_][A-Za-z0-9_]*)$")


# ---------------------------------------------------------------- paths
def _terms(scenario: Scenario):
    return scenario.excitation.terms()


def _numeric_fields(term) -> list[tuple[str, str]]:
    out = []
    for f in dataclasses.fields(term):
        check = f.metadata.get("check")
        if f.metadata.get("spec") and check in ("number", "positive", "nonnegative", "count", "seed"):
            out.append((f.name, check))
    return out


def valid_paths(scenario: Scenario) -> list[str]:
    """Every PATH a sweep may vary on this scenario."""
    paths = [f"params.{f.name}" for f in dataclasses.fields(DimensionlessParams)]
    terms = [t for t in _terms(scenario) if not isinstance(t, NoExcitation)]
    for i, term in enumerate(terms):
        for name, _check in _numeric_fields(term):
            if len(terms) == 1:
                paths.append(f"excitation.{name}")
            paths.append(f"excitation[{i}].{name}")
    if scenario.tank is not None:  # a [tank] scenario: the tank's values, the pendulum rebuilt (docs/tank.md)
        from sloshval.tank.geometry import tank_path_keys

        paths += [f"tank.{key}" for key in tank_path_keys(scenario)]
    return paths


def _resolve_path(scenario: Scenario, path) -> tuple[str, int | None, str, str]:
    """(table, entry index, field, check) of a PATH, or ValueError listing the valid ones."""
    valid = valid_paths(scenario)
    m = _PATH_RE.match(path) if isinstance(path, str) else None
    if m is None or path not in valid and not (m.group(1) == "excitation" and m.group(2) is None
                                                 and f"excitation[0].{m.group(3)}" in valid):
        close = difflib.get_close_matches(str(path), valid, n=1, cutoff=0.6)
        hint = f" (did you mean `{close[0]}`?)" if close else ""
        raise ValueError(f"--vary: unknown PATH {path!r}{hint}; valid for scenario {scenario.name!r}: "
                         f"{', '.join(valid)}")
    table, index, name = m.group(1), m.group(2), m.group(3)
    if table == "params":
        return table, None, name, "integer" if name in _INTEGER_PARAMS else "number"
    if table == "tank":
        return table, None, name, "number"
    idx = int(index) if index is not None else 0
    term = [t for t in _terms(scenario) if not isinstance(t, NoExcitation)][idx]
    check = dict(_numeric_fields(term))[name]
    return table, idx, name, "integer" if check in ("count", "seed") else "number"


def set_value(scenario: Scenario, path: str, value) -> Scenario:
    """``scenario`` with the value at PATH replaced (checked where the value is made)."""
    table, idx, name, check = _resolve_path(scenario, path)
    if check == "integer":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ValueError(f"--vary {path}: values must be integers, got {value!r}")
    try:
        if table == "params":
            return scenario.replace(params=scenario.params.replace(**{name: value}))
        if table == "tank":
            from sloshval.tank.geometry import with_tank_value

            return with_tank_value(scenario, name, value)
        terms = list(_terms(scenario))
        live = [i for i, t in enumerate(terms) if not isinstance(t, NoExcitation)]
        k = live[idx]
        terms[k] = dataclasses.replace(terms[k], **{name: value})
        return scenario.replace(excitation=terms[0] if len(terms) == 1 else Sum(tuple(terms)))
    except ValueError as exc:
        raise ValueError(f"--vary {path}={value!r}: {exc}") from None


# ---------------------------------------------------------------- ranges
@dataclass(frozen=True)
class Vary:
    """One varied PATH with its values (the grid as given)."""

    path: str
    values: tuple

    def __post_init__(self):
        if not self.values:
            raise ValueError(f"--vary {self.path}: needs at least one value")
        if len(set(self.values)) != len(self.values):
            raise ValueError(f"--vary {self.path}: a value is given twice: {list(self.values)!r}")


def _float(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{where}: {text!r} must be finite")
    return v


def parse_vary(text) -> Vary:
    """``PATH=START:STOP:STEP`` (STOP included when it lies on the grid) or ``PATH=v1,v2,...``."""
    if not isinstance(text, str) or "=" not in text:
        raise ValueError(f"--vary must read PATH=START:STOP:STEP or PATH=v1,v2,..., got {text!r}")
    path, _, spec = text.partition("=")
    path, spec = path.strip(), spec.strip()
    where = f"--vary {text}"
    if not path or not spec:
        raise ValueError(f"--vary must read PATH=START:STOP:STEP or PATH=v1,v2,..., got {text!r}")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise ValueError(f"{where}: a range is START:STOP:STEP (three numbers), got {spec!r}")
        start, stop, step = (_float(p, where) for p in parts)
        if step == 0 or (stop - start) * step < 0:
            raise ValueError(f"{where}: STEP must be nonzero and point from START to STOP, got {step!r}")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > MAX_POINTS:
            raise ValueError(f"{where}: {count} values; at most {MAX_POINTS} are allowed")
        # 12 significant digits: 1.6 + 3*0.05 is 1.75, not 1.7500000000000002
        values = tuple(float(f"{start + i * step:.12g}") for i in range(count))
    else:
        values = tuple(_float(p.strip(), where) for p in spec.split(","))
    return Vary(path, values)


def _as_vary(item) -> Vary:
    if isinstance(item, Vary):
        return item
    if isinstance(item, str):
        return parse_vary(item)
    if isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str):
        values = item[1]
        if isinstance(values, str):
            return parse_vary(f"{item[0]}={values}")
        try:
            values = tuple(float(v) for v in values)
        except (TypeError, ValueError):
            raise ValueError(f"`vary` {item[0]}: values must be numbers, got {values!r}") from None
        return Vary(item[0], values)
    raise ValueError(f"`vary` entries must be 'PATH=START:STOP:STEP', 'PATH=v1,v2' or (PATH, values), got {item!r}")


# ---------------------------------------------------------------- forcing period
# ---------------------------------------------------------------- the plan
@dataclass(frozen=True)
class ChainSpec:
    """Everything that determines one chain (its file is keyed by a hash of this)."""

    scenario: Scenario
    engine: str
    swept: str
    values: tuple
    outer: tuple  #: ((path, value), ...)
    direction: str  #: up, down or none
    start: str
    settle: int
    measure: int
    settle_time: float | None
    measure_time: float | None
    timestep: float | None
    bound: float
    tol: float | None = None  #: --tol: the chain's timestep is chosen on its first point (MuJoCo)

    def key_data(self) -> dict:
        s = self.scenario.summary()
        for k in ("name", "path", "t_end", "engines"):
            s.pop(k, None)
        return {"scenario": s, "engine": self.engine, "swept": self.swept, "values": [repr(v) for v in self.values],
                "outer": [[p, repr(v)] for p, v in self.outer], "direction": self.direction, "start": self.start,
                "settle": self.settle, "measure": self.measure, "settle_time": self.settle_time,
                "measure_time": self.measure_time, "timestep": self.timestep, "bound": self.bound, "tol": self.tol,
                "versions": _versions(self.engine)}

    @property
    def key(self) -> str:
        text = json.dumps(self.key_data(), sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:20]


def _versions(engine: str) -> dict:
    import scipy

    from sloshval import __version__

    out = {"sloshval": __version__, "numpy": np.__version__, "scipy": scipy.__version__,
           # the rules a chain file's metrics were computed by (a file made under other rules is not reused)
           "rules": {"period_tol": PERIOD_TOL, "period_floor": PERIOD_FLOOR, "period_distinct": PERIOD_DISTINCT,
                     "period_max": PERIOD_MAX}}
    if engine.startswith("mujoco"):
        import mujoco

        from sloshval.engines.mujoco import engine as me

        out["mujoco"] = mujoco.__version__
        # the default timestep follows the wall by this rule, checked by step doubling at this tolerance: a
        # chain run under another rule is another computation
        out["timestep_rule"] = {"default": me.DEFAULT_TIMESTEP, "wall_coef": me.WALL_STEP_COEF, "tol": me.DEFAULT_TOL,
                                "segment": [me.SEGMENT_STEPS, "binary rest"],
                                "tol_search": [TOL_TRIES, TOL_SAFETY, TOL_GROW_MARGIN, me.MAX_STEP_GROWTH]}
    return out


@dataclass(frozen=True)
class SweepPlan:
    """A checked sweep: the axes and the chains to run."""

    scenario: Scenario
    vary: tuple
    engine: str
    direction: str
    start: str
    settle: int
    measure: int
    settle_time: float | None
    measure_time: float | None
    timestep: float | None
    bound: float
    chains: tuple
    period: float | None  #: the forcing period at the scenario's own values (None: not periodic)
    tol: float | None = None  #: the accuracy asked in x1_max (None: the engine's default timestep)

    @property
    def npoints(self) -> int:
        return sum(len(c.values) for c in self.chains)


def _count(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < minimum:
        raise ValueError(f"--{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _positive(name: str, value) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (math.isfinite(value) and value > 0):
        raise ValueError(f"--{name} must be a finite number > 0, got {value!r}")
    return float(value)


def plan_sweep(scenario, vary, *, direction: str = "both", engine: str = "mujoco-tree", start: str = "previous",
               settle: int = DEFAULT_SETTLE, measure: int = DEFAULT_MEASURE, settle_time: float | None = None,
               measure_time: float | None = None, timestep: float | None = None,
               bound: float = DEFAULT_BOUND, tol: float | None = None) -> SweepPlan:
    """Check every input and lay out the chains (nothing runs)."""
    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise ValueError(f"`scenario` must be a Scenario or a scenario file, got {type(scenario).__name__}")
    if engine not in SWEEP_ENGINES:
        close = difflib.get_close_matches(str(engine), SWEEP_ENGINES, n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"--engine must be one of {', '.join(SWEEP_ENGINES)}, got {engine!r}{hint}")
    if direction not in DIRECTIONS:
        raise ValueError(f"--direction must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
    if start not in STARTS:
        raise ValueError(f"--start must be 'previous' (stepped sine: each point from the last one's final state) "
                         f"or 'scenario' (every point from the scenario's initial state), got {start!r}")
    settle = _count("settle", settle, 0)
    measure = _count("measure", measure, 1)
    settle_time = _positive("settle-time", settle_time)
    measure_time = _positive("measure-time", measure_time)
    timestep = _positive("timestep", timestep)
    bound = _positive("bound", bound)
    tol = _positive("tol", tol)
    if tol is not None and not engine.startswith("mujoco"):
        raise ValueError(f"--tol chooses the MuJoCo timestep (engines mujoco-tree, mujoco); the {engine} engine's "
                         f"accuracy is the scenario's [run] scipy_rtol, got --tol {tol!r} with --engine {engine}")
    if tol is not None and timestep is not None:
        raise ValueError(f"--tol chooses the timestep for the accuracy asked; give it or --timestep, not both "
                         f"(got --tol {tol!r} and --timestep {timestep!r})")
    if isinstance(vary, (str, Vary)) or (isinstance(vary, tuple) and len(vary) == 2 and isinstance(vary[0], str)):
        vary = [vary]
    if isinstance(vary, dict):
        vary = list(vary.items())
    axes = tuple(_as_vary(v) for v in (vary or ()))
    if not axes:
        raise ValueError("--vary is needed at least once: PATH=START:STOP:STEP or PATH=v1,v2,...")
    paths = [a.path for a in axes]
    if len(set(paths)) != len(paths):
        raise ValueError(f"--vary names a PATH twice: {paths!r}")
    for a in axes:
        _resolve_path(scenario, a.path)
    total = math.prod(len(a.values) for a in axes) * (2 if direction == "both" else 1)
    if total > MAX_POINTS:
        raise ValueError(f"--vary: the sweep has {total} points; at most {MAX_POINTS} are allowed")

    swept, outer_axes = axes[0], axes[1:]
    # every value is applied once here, so that a bad one fails before anything runs
    points = []
    for combo in _product([a.values for a in outer_axes]):
        sc = scenario
        for a, v in zip(outer_axes, combo):
            sc = set_value(sc, a.path, v)
        for v in swept.values:
            points.append(set_value(sc, swept.path, v))
    periods = [forcing_period(p.excitation) for p in points]
    periodic = all(p is not None for p in periods)
    if start == "previous" and not periodic:
        kind = ", ".join(sorted({t.kind for p, T in zip(points, periods) if T is None for t in p.excitation.terms()}))
        raise ValueError(f"--start previous (a stepped sine) needs a periodic excitation (harmonic, saw-tooth, sums "
                         f"of commensurate ones); this one ({kind}) is not: use --start scenario with "
                         f"--settle-time/--measure-time")
    if not periodic and measure_time is None:
        raise ValueError("a non-periodic excitation is measured in t_bar: give --measure-time (and --settle-time)")
    if periodic and (settle_time is not None or measure_time is not None):
        raise ValueError("--settle-time/--measure-time are for non-periodic excitations; a periodic one is settled "
                         "and measured in whole forcing periods (--settle, --measure)")

    if start == "scenario":
        dirs = ("none",)
    else:
        dirs = {"up": ("up",), "down": ("down",), "both": ("up", "down")}[direction]
    ordered = sorted(swept.values)
    chains = []
    for combo in _product([a.values for a in outer_axes]):
        outer = tuple((a.path, v) for a, v in zip(outer_axes, combo))
        for d in dirs:
            values = tuple(ordered if d in ("up", "none") else ordered[::-1])
            chains.append(ChainSpec(scenario=scenario, engine=engine, swept=swept.path, values=values, outer=outer,
                                    direction=d, start=start, settle=settle, measure=measure,
                                    settle_time=settle_time, measure_time=measure_time, timestep=timestep,
                                    bound=bound, tol=tol))
    return SweepPlan(scenario=scenario, vary=axes, engine=engine, direction=direction, start=start, settle=settle,
                     measure=measure, settle_time=settle_time, measure_time=measure_time, timestep=timestep,
                     bound=bound, chains=tuple(chains), period=forcing_period(scenario.excitation), tol=tol)


def _product(lists):
    if not lists:
        yield ()
        return
    head, *rest = lists
    for v in head:
        for tail in _product(rest):
            yield (v, *tail)


# ---------------------------------------------------------------- one point
@dataclass
class _PointJob:
    scenario: Scenario  #: the scenario at this point's values
    x0: tuple
    v0: tuple
    start: str  #: where the point started: "previous" point or "scenario"
    dt: float
    n_settle: int
    n_measure: int
    per_period: int | None  #: samples per forcing period (None: not periodic)

    @property
    def t_end(self) -> float:
        return (self.n_settle + self.n_measure) * self.dt


def _point_job(spec: ChainSpec, index: int, x0, v0, start: str) -> _PointJob:
    sc = spec.scenario
    for path, v in spec.outer:
        sc = set_value(sc, path, v)
    sc = set_value(sc, spec.swept, spec.values[index])
    T = forcing_period(sc.excitation)
    if T is not None and spec.measure_time is None:
        K = max(1, int(math.ceil(T / sc.dt_out - 1e-9)))
        dt, ns, nm, per = T / K, spec.settle * K, spec.measure * K, K
    else:
        dt = sc.dt_out
        ns = int(round((spec.settle_time or 0.0) / dt))
        nm = max(1, int(round(spec.measure_time / dt)))
        per = None
    job = _PointJob(scenario=sc, x0=tuple(x0), v0=tuple(v0), start=start, dt=dt, n_settle=ns, n_measure=nm,
                    per_period=per)
    return job


def _metrics(spec: ChainSpec, job: _PointJob, x: np.ndarray | None, error: str | None) -> dict:
    """Point metrics over the measured window x (n_measure + 1 samples, (x1, x2))."""
    out = {"x1_max": math.nan, "x2_max": math.nan, "x1_rms": math.nan, "x2_rms": math.nan, "impacts": 0,
           "poincare": [], "period": None, "diverged": True, "error": error or ""}
    if x is None:
        return out
    if not np.all(np.isfinite(x)):
        out["error"] = "non-finite state"
        return out
    peak = np.max(np.abs(x), axis=0)
    if np.any(peak > spec.bound):
        out["error"] = f"|x| reached {float(np.max(peak)):.4g} > bound {spec.bound:g}"
        return out
    a1 = np.abs(x[:, 0])
    out.update(x1_max=float(peak[0]), x2_max=float(peak[1]),
               x1_rms=float(np.sqrt(np.mean(x[:-1, 0] ** 2))), x2_rms=float(np.sqrt(np.mean(x[:-1, 1] ** 2))),
               impacts=int(np.count_nonzero((a1[:-1] < 1.0) & (a1[1:] >= 1.0))), diverged=False, error="")
    if job.per_period is not None:
        section = x[::job.per_period, 0]
        out["poincare"] = [float(s) for s in section]
        out["period"] = _section_period(section, float(peak[0]))
    return out


def _section_period(section: np.ndarray, scale: float) -> int | None:
    """The smallest k <= PERIOD_MAX for which the section repeats every k periods within
    PERIOD_TOL * max(scale, PERIOD_FLOOR), its k points distinct (PERIOD_DISTINCT); else None."""
    tol = PERIOD_TOL * max(float(scale), PERIOD_FLOOR)
    M = section.size - 1
    nearest = math.inf  # the smallest difference j < k periods apart seen so far
    for k in range(1, PERIOD_MAX + 1):
        if M < 2 * k:
            break
        d = float(np.max(np.abs(section[k:] - section[:-k])))
        if d <= tol:
            return k if nearest > PERIOD_DISTINCT * tol else None
        nearest = min(nearest, d)
    return None


# ---------------------------------------------------------------- engines
def _run_scipy_point(spec: ChainSpec, job: _PointJob):
    """(measured window x, final (x, v)) or raises EngineError."""
    from sloshval.engines.scipy import simulate_scipy

    sc = job.scenario
    params = sc.params
    if sc.option("scipy_inertia") != "paper":  # the small inertias of that MuJoCo rig (read from its model)
        from sloshval.engines.mujoco.engine import rig_physical_params

        params = rig_physical_params(sc.params, sc.scale, sc.option("scipy_inertia"))
    idx = np.arange(job.n_settle, job.n_settle + job.n_measure + 1)
    traj = simulate_scipy(params, job.x0, job.v0, job.t_end, dt_out=job.dt,
                    excitation=None if sc.excitation.is_zero else sc.excitation,
                    model="full" if spec.engine == "scipy" else "eq14", scale=sc.scale,
                    method=sc.option("scipy_method"), rtol=sc.option("scipy_rtol"), atol=sc.option("scipy_atol"),
                    t_eval=idx * job.dt)
    return traj.x, (tuple(traj.x[-1]), tuple(traj.v[-1]))


def _rig(engine: str) -> str:
    """The MuJoCo rig of a sweep engine."""
    return "tree" if engine == "mujoco-tree" else "parallelogram"


def _mujoco_job(spec: ChainSpec, job: _PointJob, timestep: float | None = None) -> dict:
    """The ``simulate_mujoco_batch`` job of one point; ``timestep``: the chain's chosen one (--tol)."""
    sc = job.scenario
    if timestep is None:
        timestep = spec.timestep if spec.timestep is not None else sc.mujoco_timestep
    out = {"params": sc.params, "x0": job.x0, "v0": job.v0, "t_end": job.t_end, "dt_out": job.dt,
           "excitation": None if sc.excitation.is_zero else sc.excitation, "scale": sc.scale,
           "rig": _rig(spec.engine), "timestep": timestep}
    if spec.tol is not None:
        out["tol"] = spec.tol  # each point still checks its own hardest stretch at the accuracy asked
    return out


def _mujoco_batch(batch: list[dict], nthread: int) -> list:
    """Trajectories of one batch; on a failure each job alone, to tell which (its EngineError)."""
    from sloshval.engines.mujoco.engine import simulate_mujoco_batch

    try:
        return simulate_mujoco_batch(batch, nthread=nthread)
    except EngineError:
        out = []
        for b in batch:
            try:
                out.append(simulate_mujoco_batch([b], nthread=1)[0])
            except EngineError as exc:
                out.append(exc)
        return out


def _point_result(job: _PointJob, tr):
    """(measured window x, final (x, v), meta) of a point's trajectory, or its EngineError."""
    if isinstance(tr, Exception):
        return tr
    n = job.n_measure + 1
    return tr.x[-n:], (tuple(tr.x[-1]), tuple(tr.v[-1])), tr.meta


def _run_mujoco_points(specs: list[ChainSpec], jobs: list[_PointJob], nthread: int, timesteps=None):
    """One lockstep step: every job in one batch (``timesteps``: each chain's chosen one, or None)."""
    timesteps = timesteps or [None] * len(jobs)
    batch = [_mujoco_job(s, job, h) for s, job, h in zip(specs, jobs, timesteps)]
    return [_point_result(job, tr) for job, tr in zip(jobs, _mujoco_batch(batch, nthread))]


# ---------------------------------------------------------------- the timestep for --tol
#: --tol: a chain's first point runs at a candidate timestep h and at 2h (step doubling, in one
#: batch); the error of x1_max at h is estimated as |x1_max(h) - x1_max(2h)| / (2^p - 1), p the
#: rig's order (ERROR_ORDER: RK4 on the tree rig, 2 on the parallelogram's soft connect). Above
#: tol, h shrinks by TOL_SAFETY (tol / estimate)^(1/p) (by 4 when a run diverged); below
#: tol / (TOL_GROW_MARGIN 2^p), where twice h should still meet tol with a margin of
#: TOL_GROW_MARGIN, h doubles (up to half the sampling interval: samples fall on steps of h and
#: 2h), and a doubled h that misses tol falls back to the last one that met it. At most TOL_TRIES
#: pairs; the accepted run is the chain's first point and its h every later point's.
TOL_TRIES = 6
TOL_SAFETY = 0.8
TOL_GROW_MARGIN = 2.0


def _even_step(job: _PointJob, physical, h: float) -> float:
    """h moved to the nearest step, at most 5 % larger and otherwise smaller, of which an even
    number fills each output interval (then 2h divides it too)."""
    interval = job.dt / physical.time_scale
    nsub = 2 * max(1, int(math.ceil(interval / (2.0 * h) - 0.05)))
    return interval / nsub


def _choose_timesteps(specs: list[ChainSpec], jobs: list[_PointJob], nthread: int) -> list[tuple]:
    """Per chain (its first point ``job``): (timestep, choice record, the point's result at it)."""
    from sloshval.core.errors import AccuracyWarning
    from sloshval.engines.mujoco.engine import ERROR_ORDER, accuracy_timestep

    rig = _rig(specs[0].engine)
    order = ERROR_ORDER[rig]
    gain = 2.0 ** order - 1.0
    state = []
    for spec, job in zip(specs, jobs):
        physical = job.scenario.params.to_physical(job.scenario.scale)
        h = _even_step(job, physical, accuracy_timestep(physical, rig, spec.tol))
        state.append({"physical": physical, "h": h, "tries": [], "best": None, "last": None, "done": False,
                      "steps": 0})
    for _ in range(TOL_TRIES):
        todo = [k for k, st in enumerate(state) if not st["done"]]
        if not todo:
            break
        batch = []
        for k in todo:
            h = state[k]["h"]
            # (the pair is this point's own step-doubling check: the engine's is not needed on top)
            batch += [dict(_mujoco_job(specs[k], jobs[k], h), tol=None),
                      dict(_mujoco_job(specs[k], jobs[k], 2.0 * h), tol=None)]
        trajs = _mujoco_batch(batch, nthread)
        for i, k in enumerate(todo):
            st, spec, job = state[k], specs[k], jobs[k]
            pair = trajs[2 * i:2 * i + 2]
            st["steps"] += sum(int(t.meta.get("steps", 0)) for t in pair if not isinstance(t, Exception))
            fine, coarse = (_point_result(job, t) for t in pair)
            m = [math.nan if isinstance(r, Exception) or not np.all(np.isfinite(r[0])) else
                 float(np.max(np.abs(r[0][:, 0]))) for r in (fine, coarse)]
            est = abs(m[0] - m[1]) / gain if all(map(math.isfinite, m)) else math.inf
            h = st["h"]
            st["tries"].append({"timestep": h, "x1_max": m[0], "x1_max_2h": m[1], "estimate": est})
            st["last"] = (h, fine, est)
            if est <= spec.tol:
                st["best"] = (h, fine, est)
                bigger = _even_step(job, st["physical"], 2.0 * h)
                if bigger > 1.5 * h and est * TOL_GROW_MARGIN * 2.0 ** order <= spec.tol:
                    st["h"] = bigger
                else:
                    st["done"] = True
            elif st["best"] is not None:
                st["done"] = True  # a doubled h missed tol: keep the last one that met it
            else:
                factor = TOL_SAFETY * (spec.tol / est) ** (1.0 / order) if math.isfinite(est) else 0.25
                st["h"] = _even_step(job, st["physical"], h * min(factor, TOL_SAFETY))
    out = []
    for spec, st in zip(specs, state):
        h, result, est = st["best"] or st["last"]  # (a run that failed is reported as a diverged point)
        met = st["best"] is not None
        if not met:
            warnings.warn(f"sweep --tol {spec.tol:g}: after {TOL_TRIES} timesteps down to {h:.3g} s the x1_max "
                          f"error estimate is still {est:.2g} on the first point of the {spec.direction} chain"
                          f"{''.join(f' {p}={v:g}' for p, v in spec.outer)}", AccuracyWarning, stacklevel=3)
        choice = {"tol": spec.tol, "timestep": h, "error_estimate": est, "met": met, "order": order,
                  "tries": st["tries"], "steps": st["steps"]}
        out.append((h, choice, result))
    return out


# ---------------------------------------------------------------- chains
class _Chain:
    """A chain's state between points: where the next point starts, and what has been measured."""

    def __init__(self, spec: ChainSpec):
        self.spec = spec
        self.points: list[dict] = []
        self.orbits: list[list] = []
        self.states: list[list] = []  #: each point's final state (x1, x2, v1, v2): where the next one starts
        self.state = None
        self.meta: dict = {}
        self.timestep = None  #: --tol: the timestep chosen on the first point
        self.choice = None  #: --tol: how it was chosen (``_choose_timesteps``)
        self.steps = 0  #: MuJoCo RK4 steps run for this chain (its points, their checks, the --tol tries)
        self.started = time.perf_counter()

    @property
    def done(self) -> bool:
        return len(self.points) == len(self.spec.values)

    def next_job(self) -> _PointJob:
        i = len(self.points)
        if self.spec.start == "previous" and self.state is not None:
            (x0, v0), start = self.state, "previous"
        else:
            (x0, v0), start = self.spec.scenario.initial_state(), "scenario"
        self.job = _point_job(self.spec, i, x0, v0, start)
        return self.job

    def finish(self, x, final, error: str | None = None, meta: dict | None = None) -> None:
        job, spec = self.job, self.spec
        m = _metrics(spec, job, x, error)
        i = len(self.points)
        point = {"direction": spec.direction, "index": i, **{p: v for p, v in spec.outer},
                 spec.swept: spec.values[i], **m, "start": job.start}
        self.points.append(point)
        if m["diverged"]:
            self.state = None
            self.orbits.append([])
            self.states.append([])
        else:
            self.state = final
            self.states.append([*final[0], *final[1]])
            per = job.per_period or min(x.shape[0] - 1, 200)
            self.orbits.append(x[-(per + 1):].tolist())
        if meta:
            self.meta = {k: meta[k] for k in ("timestep", "passive", "rig", "integrator") if k in meta}
            self.steps += int(meta.get("steps", 0))

    def result(self) -> dict:
        return {"key": self.spec.key, "direction": self.spec.direction, "outer": [list(o) for o in self.spec.outer],
                "swept": self.spec.swept, "values": list(self.spec.values), "points": self.points,
                "orbits": self.orbits, "states": self.states, "meta": self.meta, "timestep_choice": self.choice,
                "steps": self.steps, "wall_s": time.perf_counter() - self.started}


def _advance_mujoco(chains: list[_Chain], nthread: int) -> None:
    """One lockstep step of MuJoCo chains: each active chain's next point, in one batch (a chain
    with --tol and no timestep yet has it chosen on this, its first, point)."""
    jobs = [c.next_job() for c in chains]
    results: list = [None] * len(chains)
    pending = [k for k, c in enumerate(chains) if c.spec.tol is not None and c.timestep is None]
    if pending:
        chosen = _choose_timesteps([chains[k].spec for k in pending], [jobs[k] for k in pending], nthread)
        for k, (h, choice, r) in zip(pending, chosen):
            chains[k].timestep, chains[k].choice = h, choice
            # finish() counts a point's steps from its meta: here every run of the --tol pairs
            results[k] = r if isinstance(r, Exception) else (r[0], r[1], dict(r[2], steps=choice["steps"]))
    rest = [k for k in range(len(chains)) if results[k] is None]
    if rest:
        got = _run_mujoco_points([chains[k].spec for k in rest], [jobs[k] for k in rest], nthread,
                                 [chains[k].timestep for k in rest])
        for k, r in zip(rest, got):
            results[k] = r
    for c, r in zip(chains, results):
        if isinstance(r, Exception):
            c.finish(None, None, error=str(r))
        else:
            c.finish(r[0], r[1], meta=r[2])


def run_chain(spec: ChainSpec, progress: Callable[[int], None] | None = None) -> dict:
    """Run one chain alone (a process or a Dask task); MuJoCo on one thread."""
    chain = _Chain(spec)
    while not chain.done:
        if spec.engine.startswith("mujoco"):
            _advance_mujoco([chain], 1)
        else:
            job = chain.next_job()
            try:
                x, final = _run_scipy_point(spec, job)
                chain.finish(x, final)
            except EngineError as exc:
                chain.finish(None, None, error=str(exc))
        if progress is not None:
            progress(1)
    return chain.result()


def run_lockstep(specs: list[ChainSpec], nthread: int, on_done: Callable[[dict], None],
                 progress: Callable[[int], None] | None = None) -> None:
    """MuJoCo chains in lockstep: one batch per point step, every active chain's point in it."""
    chains = [_Chain(s) for s in specs]
    while True:
        active = [c for c in chains if not c.done]
        if not active:
            break
        _advance_mujoco(active, nthread)
        for c in active:
            if c.done:
                on_done(c.result())
        if progress is not None:
            progress(len(active))


# ---------------------------------------------------------------- jumps
def find_jumps(points: list[dict], swept: str) -> list[dict]:
    """Jumps of x1_max between neighbouring points of one chain (see the module docstring).

    Steps are taken in log x1_max: a resonance curve falls off by a similar factor from grid
    value to grid value on its flanks, so a jump stands out against its neighbours there too."""
    y = np.array([p["x1_max"] for p in points], dtype=float)
    logs = np.log(np.maximum(y, 1e-300))
    steps = np.diff(logs)
    out = []
    for i, d in enumerate(steps):
        if not np.isfinite(d):
            continue
        lo, hi = max(0, i - JUMP_WINDOW), min(steps.size, i + JUMP_WINDOW + 1)
        near = np.abs(np.concatenate([steps[lo:i], steps[i + 1:hi]]))
        near = near[np.isfinite(near)]
        trend = float(np.median(near)) if near.size else 0.0
        biggest = near.size == 0 or abs(d) >= float(np.max(near))
        if biggest and abs(d) > JUMP_FACTOR * trend and abs(d) > math.log(JUMP_MIN_RATIO):
            out.append({"direction": points[i]["direction"], "from": points[i][swept], "to": points[i + 1][swept],
                        "x1_max_from": float(y[i]), "x1_max_to": float(y[i + 1]),
                        "kind": "up" if d > 0 else "down", "factor": float(math.exp(abs(d))),
                        "trend_factor": float(math.exp(trend))})
    return out


# ---------------------------------------------------------------- the result
@dataclass
class SweepResult:
    """A finished sweep: one row per point (``points``, a pandas DataFrame), the jumps of every
    chain, the continuation's folds (where the theory could be computed) and the summary."""

    plan: SweepPlan
    chains: list  #: chain results in the plan's order
    summary: dict
    continuation: dict | None = None  #: the exact orbits continued beside the sweep (None: not asked)

    @property
    def points(self):
        import pandas as pd

        rows = [dict(p, chain=i) for i, c in enumerate(self.chains) for p in c["points"]]
        df = pd.DataFrame(rows)
        df["period"] = df["period"].astype("Int64")
        return df

    @property
    def jumps(self) -> list[dict]:
        return self.summary["jumps"]

    @property
    def folds(self) -> list[dict]:
        return self.summary.get("folds", [])

    def plot(self, path=None):
        from sloshval.sweeps.output import plot_sweep

        return plot_sweep(self, path)


def _summary(plan: SweepPlan, chains: list[dict], reused: int, wall: float, scheduler: str, workers) -> dict:
    jumps = []
    for c in chains:
        for j in find_jumps(c["points"], plan.vary[0].path):
            jumps.append({**j, **{p: v for p, v in c["outer"]}})
    meta = {}
    for c in chains:
        meta.update(c.get("meta", {}))
    if plan.engine.startswith("mujoco"):
        meta["steps"] = sum(int(c.get("steps", 0)) for c in chains)
    npts = sum(len(c["points"]) for c in chains)
    timestep = None
    if plan.tol is not None:
        picked = [c.get("timestep_choice") or {} for c in chains]
        timestep = {"tol": plan.tol, "on": "x1_max", "check": "step doubling on the first point of each chain",
                    "chains": [{"direction": c["direction"], **{p: v for p, v in c["outer"]},
                                **{k: ch.get(k) for k in ("timestep", "error_estimate", "met")},
                                "tries": len(ch.get("tries", []))} for c, ch in zip(chains, picked)]}
    return {
        "scenario": plan.scenario.name,
        "engine": plan.engine,
        "axes": [{"path": a.path, "values": list(a.values), "role": "swept" if i == 0 else "outer"}
                 for i, a in enumerate(plan.vary)],
        "direction": plan.direction, "start": plan.start,
        "settle": plan.settle if plan.measure_time is None else None,
        "measure": plan.measure if plan.measure_time is None else None,
        "settle_time": plan.settle_time, "measure_time": plan.measure_time,
        "forcing_period": plan.period,
        "chains": len(chains), "point_count": npts,
        "diverged": sum(1 for c in chains for p in c["points"] if p["diverged"]),
        "reused_chains": reused, "computed_chains": len(chains) - reused,
        "jumps": jumps,
        "timestep": timestep,
        "tolerances": {"period": PERIOD_TOL, "period_relative_to": "x1_max", "period_floor": PERIOD_FLOOR,
                       "period_distinct": PERIOD_DISTINCT, "period_max": PERIOD_MAX, "jump_factor": JUMP_FACTOR,
                       "jump_window": JUMP_WINDOW, "jump_min_ratio": JUMP_MIN_RATIO, "bound": plan.bound},
        "meta": {"wall_s": wall, "scheduler": scheduler, "workers": workers, **meta},
    }


# ---------------------------------------------------------------- theory beside the sweep
def continuation_model(engine: str) -> str:
    """The equations the exact orbits are continued in: eq. (14) beside its own engine, else the
    full geometric equations (8)-(9) (the MuJoCo rigs and `scipy` solve the full geometry)."""
    return "eq14" if engine == "scipy-eq14" else "full"


def _continue_theory(plan: SweepPlan) -> dict:
    """The exact period-T orbit continued over the swept range, per outer value (see
    ``sloshval.theory.orbits.forced_periodic``); {"available": False, "reason": ...} where it cannot be."""
    from sloshval.theory.orbits.forced_periodic import continue_periodic

    if plan.measure_time is not None or plan.period is None:
        return {"available": False, "reason": "the excitation is not periodic: no forced periodic orbit to continue"}
    swept = plan.vary[0]
    lo, hi = min(swept.values), max(swept.values)
    if lo == hi:
        return {"available": False, "reason": "a single swept value: nothing to continue"}
    table, _, name, check = _resolve_path(plan.scenario, swept.path)
    if check == "integer":
        return {"available": False, "reason": f"{swept.path} takes integer values: no continuation in it"}
    model = continuation_model(plan.engine)
    branches, folds = [], []
    for combo in _product([a.values for a in plan.vary[1:]]):
        base = plan.scenario
        outer = tuple((a.path, v) for a, v in zip(plan.vary[1:], combo))
        for path, v in outer:
            base = set_value(base, path, v)

        def system_at(value, base=base):
            sc = set_value(base, swept.path, value)
            exc = None if sc.excitation.is_zero else sc.excitation
            return sc.params, exc, forcing_period(sc.excitation), sc.scale

        def samples_at(value, base=base):
            sc = set_value(base, swept.path, value)
            return max(1, int(math.ceil(forcing_period(sc.excitation) / sc.dt_out - 1e-9)))

        entry = {p: v for p, v in outer}
        try:
            br = continue_periodic(system_at, (lo, hi), lo, samples_at=samples_at, model=model,
                                   ds=0.02 * (hi - lo), ds_max=0.1 * (hi - lo))
        except (EngineError, RuntimeError, ValueError) as exc:
            branches.append({**entry, "available": False, "reason": str(exc).splitlines()[0]})
            continue
        branches.append({**entry, "available": True, **br.as_dict()})
        for f in br.folds:
            folds.append({**entry, "value": f["value"], "x1_max": f["x1_max"], "max_modulus": f["max_modulus"]})
    return {"available": any(b["available"] for b in branches), "model": model, "branches": branches,
            "folds": folds}


# ---------------------------------------------------------------- running
class _Store:
    """Chain files in DIR: chain-<key>.json, each written whole and renamed into place."""

    def __init__(self, out_dir: str | None):
        self.dir = out_dir

    def path(self, spec: ChainSpec) -> str:
        return os.path.join(self.dir, f"chain-{spec.key}.json")

    def load(self, spec: ChainSpec) -> dict | None:
        if self.dir is None:
            return None
        try:
            with open(self.path(spec)) as fh:
                data = json.load(fh)
        except (OSError, ValueError):
            return None
        return data if data.get("key") == spec.key and len(data.get("points", [])) == len(spec.values) else None

    def _theory_path(self, plan: SweepPlan) -> str:
        data = dict(plan.chains[0].key_data(), direction=None, outer=[[a.path, list(a.values)] for a in plan.vary[1:]],
                    values=[repr(v) for v in plan.vary[0].values], model=continuation_model(plan.engine))
        key = hashlib.sha256(json.dumps(data, sort_keys=True, default=repr).encode()).hexdigest()[:20]
        return os.path.join(self.dir, f"continuation-{key}.json")

    def load_theory(self, plan: SweepPlan) -> dict | None:
        if self.dir is None:
            return None
        try:
            with open(self._theory_path(plan)) as fh:
                return json.load(fh)
        except (OSError, ValueError):
            return None

    def save_theory(self, plan: SweepPlan, theory: dict) -> None:
        if self.dir is not None:
            _atomic_write(self._theory_path(plan), json.dumps(theory, allow_nan=True).encode())

    def save(self, spec: ChainSpec, result: dict) -> None:
        if self.dir is None:
            return
        _atomic_write(self.path(spec), json.dumps(result, allow_nan=True).encode())


def _atomic_write(path: str, data: bytes) -> None:
    from sloshval.sweeps.output import atomic_write

    atomic_write(path, data)


class Progress:
    """Points done, rate and time left, on stderr: a bar redrawn in place on a terminal, else a
    line every few seconds."""

    def __init__(self, total: int, enabled: bool = True, stream=None):
        self.total, self.done, self.enabled = total, 0, enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.tty = getattr(self.stream, "isatty", lambda: False)()

    def __call__(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        now = time.perf_counter()
        if not self.tty and now - self.last < 5.0 and self.done < self.total:
            return
        self.last = now
        el = now - self.t0
        rate = self.done / el if el > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 24
        fill = int(round(width * self.done / max(self.total, 1)))
        eta = f"{left:.0f} s left" if math.isfinite(left) else "-- s left"
        line = f"[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} points, {rate:.2f}/s, {eta}"
        self.stream.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def check_scheduler(address) -> str:
    """'local' or a Dask scheduler address ``[tcp://]HOST:PORT``."""
    if address == "local":
        return address
    m = re.fullmatch(r"(tcp://)?([A-Za-z0-9.\-]+|\[[0-9a-fA-F:]+\]):(\d{1,5})", str(address))
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise ValueError(f"--scheduler must be 'local' or a Dask scheduler address tcp://HOST:PORT, got {address!r}")
    return address if address.startswith("tcp://") else f"tcp://{address}"


def connect(address: str, timeout: float = 5.0):
    """A dask.distributed Client on a running scheduler, or one-line ValueError."""
    from distributed import Client

    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"--scheduler {address}: cannot connect to a Dask scheduler there "
                         f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None


def _default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def execute(plan: SweepPlan, *, out_dir: str | None = None, scheduler: str = "local", workers: int | None = None,
            progress: Callable[[int], None] | None = None, client=None, continuation: bool = True) -> SweepResult:
    """Run the chains of ``plan`` that ``out_dir`` does not already hold; return the whole result."""
    if workers is not None:
        workers = _count("workers", workers, 1)
    store = _Store(out_dir)
    results: dict[int, dict] = {}
    for i, spec in enumerate(plan.chains):
        old = store.load(spec)
        if old is not None:
            results[i] = old
    reused = len(results)
    if progress is not None and reused:
        progress(sum(len(plan.chains[i].values) for i in results))
    todo = [i for i in range(len(plan.chains)) if i not in results]
    start = time.perf_counter()

    def done(i, res):
        store.save(plan.chains[i], res)
        results[i] = res

    if todo and scheduler != "local":
        own = client is None
        client = client or connect(scheduler)
        try:
            _run_dask(client, plan, todo, done, progress)
        finally:
            if own:
                client.close()
    elif todo and plan.engine.startswith("mujoco"):
        order = {plan.chains[i].key: i for i in todo}
        run_lockstep([plan.chains[i] for i in todo], workers or _default_workers(),
                     lambda res: done(order[res["key"]], res), progress)
    elif todo:
        _run_processes(plan, todo, workers or _default_workers(), done, progress)
    wall = time.perf_counter() - start
    chains = [results[i] for i in range(len(plan.chains))]
    summary = _summary(plan, chains, reused, wall, scheduler, workers or _default_workers())
    theory = None
    if continuation:
        t0 = time.perf_counter()
        theory = store.load_theory(plan)
        if theory is None:
            theory = _continue_theory(plan)
            theory["compute_wall_s"] = time.perf_counter() - t0
            # a branch that failed is not kept: a rerun (perhaps under fixed code, the same key) tries it again
            if theory.get("branches") and all(b.get("available") for b in theory["branches"]):
                store.save_theory(plan, theory)
        theory["wall_s"] = time.perf_counter() - t0  # this call's: loading a kept continuation, or computing it
        summary["folds"] = theory.get("folds", [])
        summary["continuation"] = {k: v for k, v in theory.items() if k != "branches"}
    return SweepResult(plan=plan, chains=chains, summary=summary, continuation=theory)


def _run_processes(plan, todo, workers, done, progress):
    if workers == 1 or len(todo) == 1:
        for i in todo:
            done(i, run_chain(plan.chains[i]))
            if progress is not None:
                progress(len(plan.chains[i].values))
        return
    import concurrent.futures as cf

    with cf.ProcessPoolExecutor(max_workers=min(workers, len(todo))) as pool:
        futures = {pool.submit(run_chain, plan.chains[i]): i for i in todo}
        for fut in cf.as_completed(futures):
            i = futures[fut]
            done(i, fut.result())
            if progress is not None:
                progress(len(plan.chains[i].values))


def _run_dask(client, plan, todo, done, progress):
    from distributed import as_completed

    # a chain is one task: a worker lost mid-map has its chains rerun elsewhere by the scheduler
    # (each from the chain's start, so the result is the same); retries cover a task that raised
    with client.as_current():
        futures = {client.submit(run_chain, plan.chains[i], key=f"sloshval-chain-{plan.chains[i].key}",
                                 pure=False, retries=2): i for i in todo}
        for fut in as_completed(list(futures)):
            i = futures[fut]
            done(i, fut.result())
            if progress is not None:
                progress(len(plan.chains[i].values))


def sweep(scenario, vary, *, direction: str = "both", engine: str = "mujoco-tree", scheduler: str = "local",
          start: str = "previous", settle: int = DEFAULT_SETTLE, measure: int = DEFAULT_MEASURE,
          settle_time: float | None = None, measure_time: float | None = None, timestep: float | None = None,
          bound: float = DEFAULT_BOUND, workers: int | None = None, out: str | None = None,
          progress: bool = False, continuation: bool = True, tol: float | None = None) -> SweepResult:
    """Stepped-sine sweep (or 2-D map) of ``scenario`` over ``vary``; see the module docstring.

    ``vary``: 'PATH=START:STOP:STEP', 'PATH=v1,v2,...', (PATH, values) or a list of them (the
    first is swept, the rest are outer axes). ``scheduler``: 'local' (threads for MuJoCo,
    processes for scipy; ``workers`` of them) or a Dask scheduler address. ``out``: a folder of
    chain files, points.parquet, sweep.json and sweep.png (finished chains there are reused).
    ``continuation``: also continue the exact period-T orbit over the swept range (Floquet
    stability, folds) where the excitation is periodic; it is drawn under the points.
    ``tol`` (MuJoCo engines): the accuracy asked in x1_max; each chain's timestep is chosen for it
    by step doubling on the chain's first point (see TOL_TRIES) and stated in the summary.
    """
    from sloshval.sweeps.output import write_outputs

    plan = plan_sweep(scenario, vary, direction=direction, engine=engine, start=start, settle=settle,
                      measure=measure, settle_time=settle_time, measure_time=measure_time, timestep=timestep,
                      bound=bound, tol=tol)
    scheduler = check_scheduler(scheduler)
    if workers is not None:
        _count("workers", workers, 1)
    client = connect(scheduler) if scheduler != "local" else None
    try:
        if out is not None:
            from sloshval.sweeps.output import prepare_dir

            prepare_dir(out)
        bar = Progress(plan.npoints) if progress else None
        result = execute(plan, out_dir=out, scheduler=scheduler, workers=workers, progress=bar, client=client,
                         continuation=continuation)
    finally:
        if client is not None:
            client.close()
    if out is not None:
        write_outputs(result, out)
    return result
