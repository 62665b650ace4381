"""A checked sweep laid out before anything runs: the engines, directions and defaults, every
input checked (``plan_sweep``), and the chains (``ChainSpec``, keyed by a hash of all that
determines one, the rules of its metrics and timestep included)."""

from __future__ import annotations

import functools
import hashlib
import json
import math
import numbers
import os
import sys
from dataclasses import dataclass

import numpy as np

from sloshval import __version__
from sloshval.core.checks import did_you_mean
from sloshval.core.errors import InputError
from sloshval.engines.registry import check_cost
from sloshval.inputs.excitation.analytic import excitation_period
from sloshval.inputs.excitation.python import Python
from sloshval.inputs.excitation.table import Table
from sloshval.inputs.scenario import Scenario, load_scenario
from sloshval.sweeps import rules
from sloshval.sweeps.paths import MAX_POINTS, Vary, as_vary, canonical_path, set_value

__all__ = ["SweepPlan", "ChainSpec", "plan_sweep", "input_digests", "check_count", "product", "SWEEP_ENGINES",
           "DIRECTIONS", "STARTS", "DEFAULT_BOUND", "DEFAULT_SETTLE", "DEFAULT_MEASURE"]

SWEEP_ENGINES = ("mujoco-tree", "mujoco", "scipy", "scipy-eq14", "pinocchio-tree", "pinocchio", "shallow-water")
DIRECTIONS = ("up", "down", "both")
STARTS = ("previous", "scenario")
DEFAULT_BOUND = 100.0  #: |x| (x1 in wall angles, x2 in theta0) beyond which a point has diverged
DEFAULT_SETTLE, DEFAULT_MEASURE = 150, 30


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
        return {"scenario": s, "inputs": input_digests(self.scenario), "engine": self.engine,
                "swept": self.swept, "values": [repr(v) for v in self.values],
                "outer": [[p, repr(v)] for p, v in self.outer], "direction": self.direction, "start": self.start,
                "settle": self.settle, "measure": self.measure, "settle_time": self.settle_time,
                "measure_time": self.measure_time, "timestep": self.timestep, "bound": self.bound, "tol": self.tol,
                "versions": _versions(self.engine, self.scenario.options.mujoco_integrator)}

    @functools.cached_property
    def key(self) -> str:
        text = json.dumps(self.key_data(), sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:20]


#: the largest source file of a python excitation that is hashed into a chain key (a bigger one is keyed by its
#: size and modification time: a module of more than 16 MiB is not a hand-written force law)
_MAX_HASHED = 16 * 1024 * 1024


def _source_digest(fn) -> str:
    """The sha256 of the file that defines ``fn`` (a python excitation's function), or what stands for it."""
    path = getattr(fn, "__globals__", {}).get("__file__")
    if path is None:
        module = sys.modules.get(getattr(fn, "__module__", None) or "")
        path = getattr(module, "__file__", None)
    if not path:  # compiled into Python (a builtin): its version says what it computes
        return f"builtin {getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', '?')} {sys.version}"
    try:
        st = os.stat(path)
        if st.st_size > _MAX_HASHED:
            return f"{path} {st.st_size} bytes, modified {st.st_mtime_ns}"
        with open(path, "rb") as fh:
            return hashlib.sha256(fh.read()).hexdigest()
    except OSError as exc:
        return f"{path} unreadable ({exc.strerror or exc})"


def input_digests(scenario: Scenario) -> list:
    """What a chain computes from beyond the scenario's own values: the content of every file its excitation
    reads (a table's recorded data, the source file of a python excitation's function), one digest each, so
    that a chain file made before such a file changed is not reused."""
    out = []
    for term in scenario.excitation.terms():
        if isinstance(term, Table):
            digest = hashlib.sha256()
            for column in term.data:
                digest.update(np.ascontiguousarray(column, dtype=float).tobytes())
            out.append(["table", term.path, digest.hexdigest()])
        elif isinstance(term, Python):
            out.append(["python", term.target, _source_digest(term.function)])
    return out


def _versions(engine: str, integrator: str = "RK4") -> dict:
    import scipy  # noqa: PLC0415  (defers scipy)


    out = {"sloshval": __version__, "numpy": np.__version__, "scipy": scipy.__version__,
           # the rules a chain file's metrics were computed by (a file made under other rules is not reused)
           "rules": {"period_tol": rules.PERIOD_TOL, "period_floor": rules.PERIOD_FLOOR,
                     "period_distinct": rules.PERIOD_DISTINCT, "period_max": rules.PERIOD_MAX}}
    if engine.startswith("pinocchio"):
        import pinocchio  # noqa: PLC0415  (defers pinocchio)

        out["pinocchio"] = pinocchio.__version__
    if engine.startswith("mujoco"):
        import mujoco  # noqa: PLC0415  (defers mujoco)

        from sloshval.engines.mujoco import steps as me  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco loads it)

        out["mujoco"] = mujoco.__version__
        # the default timestep follows the wall by the rule of the integrator the chain runs (its coefficient, the
        # error it was fitted to, the largest step per rig: what ``wall_timestep`` and ``accuracy_timestep`` read),
        # checked by step doubling at this tolerance and at that integrator's order on this rig: a chain run under
        # another rule, or another integrator's, is another computation
        coef, fitted, largest = me.WALL_RULES[integrator]
        rig = "parallelogram" if engine == "mujoco" else "tree"
        out["timestep_rule"] = {"integrator": integrator, "default": largest, "wall_coef": coef,
                                "rule_error": fitted, "order": me.error_order(rig, integrator), "tol": me.DEFAULT_TOL,
                                "segment": [me.SEGMENT_STEPS, "binary rest"],
                                "tol_search": [rules.TOL_TRIES, rules.TOL_SAFETY, rules.TOL_GROW_MARGIN,
                                               me.MAX_STEP_GROWTH]}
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


#: the smallest --tol: RK4 in double precision accumulates about 1e-16 per step, and a chain of
#: 1e6 steps then carries ~1e-10 of rounding whatever the timestep
TOL_MIN = 1e-10


def check_count(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < minimum:
        raise InputError(f"--{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _positive(name: str, value) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (math.isfinite(value) and value > 0):
        raise InputError(f"--{name} must be a finite number > 0, got {value!r}")
    return float(value)


def _check_point_cost(sc: Scenario, engine: str, period, label: tuple, settle: int, measure: int, settle_time,
                      measure_time, timestep) -> None:
    """Refuse, before anything runs, a point whose integration cannot finish (the cost estimate of one run,
    ``sloshval.engines.registry.check_cost``, over the point's settled and measured span, from the scenario's
    initial state: a point that starts from the previous one's state reaches at least the amplitude its
    excitation forces). The message names the point's values."""
    span = (settle + measure) * period if period is not None else (settle_time or 0.0) + measure_time
    bound = None if sc.excitation.is_zero else sc.excitation.bind(sc.physical)
    try:
        check_cost(engine, sc.params, sc.physical, sc.x0, span, bound, timestep or sc.mujoco_timestep, v0=sc.v0,
                   scipy_method=sc.option("scipy_method"))
        return
    except InputError as exc:
        why = str(exc)
    # raised outside the handler: the field is the swept value (the estimate's own names the model's input)
    (path, value), *_ = label
    where = ", ".join(f"{p}={v!r}" for p, v in label)
    raise InputError(f"--vary {where}: engine `{engine}`: {why} (t_end: the point's --settle and --measure); "
                     f"leave this value out of --vary, or shorten --settle/--measure", f"--vary {path}", value)


def plan_sweep(scenario, vary, *, direction: str = "both", engine: str = "mujoco-tree", start: str = "previous",
               settle: int = DEFAULT_SETTLE, measure: int = DEFAULT_MEASURE, settle_time: float | None = None,
               measure_time: float | None = None, timestep: float | None = None,
               bound: float = DEFAULT_BOUND, tol: float | None = None, allow_python: bool = False) -> SweepPlan:
    """Check every input and lay out the chains (nothing runs); a scenario file with a `python`
    excitation needs ``allow_python``."""
    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(scenario, allow_python=allow_python)
    if not isinstance(scenario, Scenario):
        raise InputError(f"`scenario` must be a Scenario or a scenario file, got {type(scenario).__name__}")
    if engine not in SWEEP_ENGINES:
        hint = did_you_mean(engine, SWEEP_ENGINES, value=True, cutoff=0.5)
        raise InputError(f"--engine must be one of {', '.join(SWEEP_ENGINES)}, got {engine!r}{hint}")
    if engine != "shallow-water" and getattr(scenario.liquid, "mounting", "rods") == "shake-table":
        raise InputError(f"--engine {engine}: on a shake-table scenario a sweep runs the liquid engine only "
                         f"(shallow-water): its excitation is the table's displacement X(t) [m], which the sweep's "
                         f"pendulum paths would read as a force; the pendulum engines run it through `sloshval run`")
    if direction not in DIRECTIONS:
        raise InputError(f"--direction must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
    if start not in STARTS:
        raise InputError(f"--start must be 'previous' (stepped sine: each point from the last one's final state) "
                         f"or 'scenario' (every point from the scenario's initial state), got {start!r}")
    settle = check_count("settle", settle, 0)
    measure = check_count("measure", measure, 1)
    settle_time = _positive("settle-time", settle_time)
    measure_time = _positive("measure-time", measure_time)
    timestep = _positive("timestep", timestep)
    bound = _positive("bound", bound)
    tol = _positive("tol", tol)
    if tol is not None and not TOL_MIN <= tol <= 1.0:
        raise InputError(f"--tol must lie in [{TOL_MIN:g}, 1] (the error asked in x1_max, x1 = 1 at the wall), got "
                         f"{tol!r}: below {TOL_MIN:g} the rounding of double precision over a chain's steps is larger "
                         f"than the error asked, so no timestep meets it")
    if tol is not None and not engine.startswith("mujoco"):
        raise InputError(f"--tol chooses the MuJoCo timestep (engines mujoco-tree, mujoco); the {engine} engine's "
                         f"accuracy is the scenario's [run] scipy_rtol (pinocchio_rtol for Pinocchio), got --tol "
                         f"{tol!r} with --engine {engine}")
    if tol is not None and timestep is not None:
        raise InputError(f"--tol chooses the timestep for the accuracy asked; give it or --timestep, not both "
                         f"(got --tol {tol!r} and --timestep {timestep!r})")
    if isinstance(vary, (str, Vary)) or (isinstance(vary, tuple) and len(vary) == 2 and isinstance(vary[0], str)):
        vary = [vary]
    if isinstance(vary, dict):
        vary = list(vary.items())
    axes = tuple(as_vary(v) for v in (vary or ()))
    if not axes:
        raise InputError("--vary is needed at least once: PATH=START:STOP:STEP or PATH=v1,v2,...")
    seen: dict[str, str] = {}
    for a in axes:
        same = canonical_path(scenario, a.path)  # checks the PATH (ValueError listing the valid ones)
        if same in seen:
            twice = a.path if seen[same] == a.path else f"{seen[same]!r} and {a.path!r} (one value, two spellings)"
            raise InputError(f"--vary names a PATH twice: {twice}; each value may be varied once")
        seen[same] = a.path
    total = math.prod(len(a.values) for a in axes) * (2 if direction == "both" else 1)
    if total > MAX_POINTS:
        raise InputError(f"--vary: the sweep has {total} points; at most {MAX_POINTS} are allowed")

    swept, outer_axes = axes[0], axes[1:]
    # every value is applied once here, so that a bad one fails before anything runs
    points, labels = [], []
    for combo in product([a.values for a in outer_axes]):
        sc = scenario
        for a, v in zip(outer_axes, combo):
            sc = set_value(sc, a.path, v)
        for v in swept.values:
            points.append(set_value(sc, swept.path, v))
            labels.append(((swept.path, v), *zip((a.path for a in outer_axes), combo)))
    periods = [excitation_period(p.excitation) for p in points]
    periodic = all(p is not None for p in periods)
    if start == "previous" and not periodic:
        kind = ", ".join(sorted({t.kind for p, T in zip(points, periods) if T is None for t in p.excitation.terms()}))
        raise InputError(f"--start previous (a stepped sine) needs a periodic excitation (harmonic, saw-tooth, sums "
                         f"of commensurate ones); this one ({kind}) is not: use --start scenario with "
                         f"--settle-time/--measure-time")
    if not periodic and measure_time is None:
        raise InputError("a non-periodic excitation is measured in t_bar: give --measure-time (and --settle-time)")
    if periodic and (settle_time is not None or measure_time is not None):
        raise InputError("--settle-time/--measure-time are for non-periodic excitations; a periodic one is settled "
                         "and measured in whole forcing periods (--settle, --measure)")

    for p, T, label in zip(points, periods, labels):
        _check_point_cost(p, engine, T, label, settle, measure, settle_time, measure_time, timestep)

    if start == "scenario":
        dirs = ("none",)
    else:
        dirs = {"up": ("up",), "down": ("down",), "both": ("up", "down")}[direction]
    ordered = sorted(swept.values)
    chains = []
    for combo in product([a.values for a in outer_axes]):
        outer = tuple((a.path, v) for a, v in zip(outer_axes, combo))
        for d in dirs:
            values = tuple(ordered if d in ("up", "none") else ordered[::-1])
            chains.append(ChainSpec(scenario=scenario, engine=engine, swept=swept.path, values=values, outer=outer,
                                    direction=d, start=start, settle=settle, measure=measure,
                                    settle_time=settle_time, measure_time=measure_time, timestep=timestep,
                                    bound=bound, tol=tol))
    return SweepPlan(scenario=scenario, vary=axes, engine=engine, direction=direction, start=start, settle=settle,
                     measure=measure, settle_time=settle_time, measure_time=measure_time, timestep=timestep,
                     bound=bound, chains=tuple(chains), period=excitation_period(scenario.excitation), tol=tol)


def product(lists):
    if not lists:
        yield ()
        return
    head, *rest = lists
    for v in head:
        for tail in product(rest):
            yield (v, *tail)
