"""One way in: ``simulate`` runs any engine and returns a `Trajectory`; ``ENGINES`` is the registry.

| name          | what it solves                                          | its own function                      |
|---------------|---------------------------------------------------------|---------------------------------------|
| `scipy`       | the full geometric eqs. (8)-(9)                         | engines.scipy.simulate_scipy          |
| `scipy-eq14`  | the linearised eq. (14)                                 | engines.scipy.simulate_scipy          |
| `mujoco`      | the MJCF parallelogram rig of Fig. 2                    | engines.mujoco.engine.simulate_mujoco |
| `mujoco-tree` | the reduced tree rig (tank a point mass at the rod tip) | engines.mujoco.engine.simulate_mujoco |
| `pinocchio`   | the same MJCF parallelogram, Pinocchio's constrained dynamics | engines.pinocchio.simulate_pinocchio |
| `pinocchio-tree` | the same MJCF tree rig, Pinocchio's ABA              | engines.pinocchio.simulate_pinocchio  |
| `sttt`        | the paper's saw-tooth time transformation series        | engines.sttt.sttt_trajectory          |
| `shallow-water` | the liquid itself, no pendulum: shallow water (PyClaw) | engines.liquid.engine |

On a scenario with ``[liquid] mounting = "shake-table"`` the excitation is the table's displacement X(t)
[m]; ``TABLE_ENGINES`` run there: the liquid engine, `scipy` and `scipy-eq14` (eqs. 8t and 14t, the tank's
motion prescribed: engines.scipy.simulate_scipy_table) and `mujoco-tree` (the tank held, the table's
acceleration as the field -X'': engines.mujoco.engine.simulate_mujoco_table); the others are refused.

::

    import sloshval as sv
    p = sv.DimensionlessParams()                        # the paper's set
    a = sv.simulate(p, (1.2, 0.0), (0.0, 0.0), 50.0, engine="scipy", scipy_rtol=1e-12)
    b = sv.simulate(p, (1.2, 0.0), (0.0, 0.0), 50.0, engine="mujoco-tree")

The engine modules are imported when their engine is first asked for (MuJoCo and scipy are
heavy; ``sloshval --help`` must not load them). Each engine gets the excitation bound to the
rig (None when there is none) and only ever calls ``force(t_bar)``.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass

from sloshval.core.checks import pair, positive
from sloshval.core.errors import EngineUnavailable, InputError
from sloshval.core.options import ENGINE_NAMES, RunOptions, check_engine_name
from sloshval.inputs.excitation.kinds import as_excitation
from sloshval.inputs.excitation.spec import parse_excitation
from sloshval.inputs.limits import MAX_PYTHON_STEPS, MAX_STEPS, check_run_cost, check_samples
from sloshval.inputs.orbit import OrbitSpec
from sloshval.inputs.scenario import Scenario
from sloshval.inputs.shake_table import TABLE_ENGINES, check_table_state, table_motion
from sloshval.model.params import (
    DEFAULT_SCALE,
    DimensionlessParams,
    PhysicalParams,
    Scale,
    resolve_params,
)
from sloshval.model.trajectory import Trajectory

__all__ = ["ENGINE_NAMES", "ENGINES", "Engine", "simulate", "initial_state", "run_engine", "run_engines", "check_cost",
           "PYTHON_ENGINES"]


def _import(module: str, engine: str):
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise EngineUnavailable(f"engine `{engine}` is not available: {module} does not import ({exc})") from exc


@dataclass(frozen=True)
class _Call:
    """What every engine is handed: checked values only."""

    dim: DimensionlessParams
    physical: PhysicalParams
    given: DimensionlessParams | PhysicalParams  # as the caller gave it (physical: its inertias count)
    x0: tuple[float, float] | None
    v0: tuple[float, float] | None
    t_end: float
    dt_out: float
    excitation: object | None
    scale: Scale
    orbit: OrbitSpec | None
    options: RunOptions
    tank: dict | None = None  #: the scenario's [tank] and [rig] (tables and model), for the liquid engine
    liquid: object | None = None  #: the scenario's [liquid] settings (LiquidSettings) or None
    table: object | None = None  #: on a shake table: its TableMotion (X, X', X''); None on the rods

    @property
    def m_liquid(self) -> float:
        return float(self.tank["model"]["m_liquid"])


def _scipy_params(call: _Call, engine: str):
    """Dimensionless (paper limit), the caller's PhysicalParams, or with ``scipy_inertia = "parallelogram" |
    "tree"`` the PhysicalParams of that MuJoCo rig with its small rod and bob inertias (only masses,
    lengths and inertias are read from the rig: no dynamics)."""
    inertia = call.options.scipy_inertia
    if inertia == "paper":
        return call.given
    mj = _import("sloshval.engines.mujoco.engine", f"{engine} (scipy_inertia = {inertia!r})")
    return mj.rig_physical_params(call.physical, call.scale, inertia)


def _scipy(model: str):
    def run(call: _Call) -> Trajectory:
        engine = "scipy" if model == "full" else "scipy-eq14"
        ref = _import("sloshval.engines.scipy", engine)
        o = call.options
        if call.table is not None:
            return ref.simulate_scipy_table(
                _scipy_params(call, engine), call.table, call.m_liquid, call.x0, call.v0, call.t_end,
                dt_out=call.dt_out, model=model, scale=call.scale, method=o.scipy_method, rtol=o.scipy_rtol,
                atol=o.scipy_atol)
        return ref.simulate_scipy(
            _scipy_params(call, engine), call.x0, call.v0, call.t_end, dt_out=call.dt_out, excitation=call.excitation,
            model=model, scale=call.scale, method=o.scipy_method, rtol=o.scipy_rtol, atol=o.scipy_atol)
    return run


def _mujoco(rig: str):
    def run(call: _Call) -> Trajectory:
        mj = _import("sloshval.engines.mujoco.engine", "mujoco" if rig == "parallelogram" else "mujoco-tree")
        if call.table is not None:
            return mj.simulate_mujoco_table(call.given, call.table, call.m_liquid, call.x0, call.v0, call.t_end,
                                            dt_out=call.dt_out, timestep=call.options.mujoco_timestep,
                                            scale=call.scale, integrator=call.options.mujoco_integrator)
        return mj.simulate_mujoco(call.given, call.x0, call.v0, call.t_end, dt_out=call.dt_out,
                                  excitation=call.excitation, rig=rig, timestep=call.options.mujoco_timestep,
                                  scale=call.scale, integrator=call.options.mujoco_integrator)
    return run


def _pinocchio(rig: str):
    def run(call: _Call) -> Trajectory:
        eng = _import("sloshval.engines.pinocchio", "pinocchio" if rig == "parallelogram" else "pinocchio-tree")
        o = call.options
        return eng.simulate_pinocchio(call.given, call.x0, call.v0, call.t_end, dt_out=call.dt_out,
                                      excitation=call.excitation, rig=rig, scale=call.scale, rtol=o.pinocchio_rtol,
                                      atol=o.pinocchio_atol)
    return run


def _sttt(call: _Call) -> Trajectory:
    eng = _import("sloshval.engines.sttt", "sttt")
    return eng.sttt_trajectory(call.dim, call.orbit, call.t_end, call.dt_out, excitation=call.excitation)


def _shallow_water(call: _Call) -> Trajectory:
    eng = _import("sloshval.engines.liquid.engine", "shallow-water")
    return eng.simulate_shallow_water(call.physical, call.dim, call.tank, call.liquid, call.x0, call.v0, call.t_end,
                                      dt_out=call.dt_out, excitation=call.excitation)


#: the engines that integrate in Python (solve_ivp's DOP853 or Radau calling a Python right-hand side): their
#: step budget is ``MAX_PYTHON_STEPS``
PYTHON_ENGINES = ("scipy", "scipy-eq14", "pinocchio", "pinocchio-tree")


def check_cost(engine: str, dim: DimensionlessParams, physical: PhysicalParams, x0, t_end: float, excitation=None,
               mujoco_timestep: float | None = None) -> float | None:
    """Refuse a run of ``engine`` whose integration cannot finish (``check_run_cost`` with the engine's step
    budget; ``excitation`` bound or None); returns the estimated steps (None for the series, which is
    evaluated, not integrated)."""
    if engine in ("sttt", "shallow-water"):  # the series is evaluated; the liquid engine checks its own budget
        return None
    return check_run_cost(dim, x0, t_end, excitation, time_scale=physical.time_scale,
                          timestep=mujoco_timestep if engine.startswith("mujoco") else None,
                          max_steps=MAX_PYTHON_STEPS if engine in PYTHON_ENGINES else MAX_STEPS)


@dataclass(frozen=True)
class Engine:
    """One registry entry: ``run`` gets the checked call; ``needs_orbit``: starts on an OrbitSpec only."""

    name: str
    solves: str
    run: Callable[[_Call], Trajectory]
    needs_orbit: bool = False


ENGINES: dict[str, Engine] = {
    "scipy": Engine("scipy", "the full geometric eqs. (8)-(9), solve_ivp", _scipy("full")),
    "scipy-eq14": Engine("scipy-eq14", "the linearised eq. (14), solve_ivp", _scipy("eq14")),
    "mujoco": Engine("mujoco", "the MJCF parallelogram rig (Fig. 2), any MuJoCo integrator", _mujoco("parallelogram")),
    "mujoco-tree": Engine("mujoco-tree", "the reduced MJCF tree rig, any MuJoCo integrator", _mujoco("tree")),
    "pinocchio": Engine("pinocchio", "the MJCF parallelogram rig read by Pinocchio, constrained dynamics, DOP853",
                        _pinocchio("parallelogram")),
    "pinocchio-tree": Engine("pinocchio-tree", "the MJCF tree rig read by Pinocchio, ABA, DOP853", _pinocchio("tree")),
    "sttt": Engine("sttt", "the STTT series (section 3)", _sttt, needs_orbit=True),
    "shallow-water": Engine("shallow-water", "no pendulum: nonlinear shallow water in the tank (PyClaw), on the rods "
                            "or a shake table", _shallow_water),
}
assert tuple(ENGINES) == ENGINE_NAMES
assert set(PYTHON_ENGINES) <= set(ENGINES)


def simulate(params, x0, v0, t_end: float, *, engine: str = "scipy", excitation=None, dt_out: float = 0.05,
             scale: Scale = DEFAULT_SCALE, orbit: OrbitSpec | dict | None = None, tank: dict | None = None,
             liquid=None, **options) -> Trajectory:
    """Run ``engine`` from (x0, v0) over [0, t_end] and return its `Trajectory`, sampled at k dt_out.

    params: DimensionlessParams (on ``scale``) or PhysicalParams (SI; its J_rod, J_bob count).
    x0 = (x1, x2), v0 = (x1', x2') in paper coordinates (x = angle/theta0, ' = d/dt_bar).
    ``orbit`` (an ``OrbitSpec`` or a dict of its fields) instead of x0 = v0 = None starts on a
    periodic orbit: the ``sttt`` engine needs one (the series describes periodic regimes only);
    the other engines then start on its state (``sloshval.engines.sttt.orbit_initial_state``).
    ``excitation``: an Excitation, a one-line spec (``"harmonic(axis=x, amplitude=0.1, omega=1.5)"``)
    or None. ``options``: the fields of ``RunOptions`` (``scipy_rtol``, ``mujoco_timestep``, ...).
    ``tank`` (a scenario's ``tank``: its [tank] and [rig] tables and their model) and ``liquid`` (its
    ``LiquidSettings``) are what the ``shallow-water`` engine solves; the pendulum engines read them only on a
    shake table (``liquid.mounting == "shake-table"``: the tank's liquid mass, ``TABLE_ENGINES``).
    The trajectory's meta gets ``engine`` and ``wall_s`` (seconds). Raises ValueError on bad
    input, ``EngineError`` when the engine fails (never a partial or NaN trajectory).
    """
    check_engine_name(engine)
    entry = ENGINES[engine]
    on_table = engine != "shallow-water" and getattr(liquid, "mounting", "rods") == "shake-table"
    if on_table and engine not in TABLE_ENGINES:
        raise InputError(f"engine `{engine}` has no shake-table mounting: on this scenario the excitation is the "
                         f"table's displacement X(t) [m], which only {', '.join(f'`{e}`' for e in TABLE_ENGINES)} "
                         f"read as such; run those, or give [liquid] mounting = \"rods\"")
    opts = RunOptions.from_mapping(options, "simulate")
    dim, physical = resolve_params(params, scale)
    t_end = positive("`t_end`", t_end, " (t_bar)")
    dt_out = positive("`dt_out`", dt_out, " (t_bar)")
    if dt_out > t_end:
        raise InputError(f"`dt_out` must be <= t_end = {t_end!r}, got {dt_out!r}")
    if isinstance(excitation, str):

        excitation = parse_excitation(excitation)
    bound = None
    if excitation is not None:
        bound = as_excitation(excitation).bind(physical)
        if bound.is_zero:
            bound = None
    if orbit is not None:
        orbit = OrbitSpec.coerce(orbit, "`orbit`")
    if (x0 is None) != (v0 is None):
        raise InputError("`x0` and `v0` go together: give both, or neither with an `orbit`")
    if entry.needs_orbit:
        if orbit is None:
            raise InputError(f"engine `{engine}` needs a periodic orbit (`orbit` = OrbitSpec(branch=..., ...)): the "
                             f"STTT series describes periodic regimes only, not a start from x0={x0!r}, v0={v0!r}")
    elif x0 is None:
        if orbit is None:
            raise InputError("the initial state needs `x0` and `v0`, or an `orbit`")
        eng = _import("sloshval.engines.sttt", f"{engine} (orbit start)")
        x0, v0 = eng.orbit_initial_state(dim, orbit, excitation=bound)
    if x0 is not None:
        x0, v0 = pair("`x0`", x0), pair("`v0`", v0)
    check_samples(t_end, dt_out)
    table = None
    if on_table:
        if tank is None:
            raise InputError(f"engine `{engine}` on a shake table needs the scenario's [tank] (its liquid mass gives "
                             f"the force on the tank)")
        if orbit is not None:
            raise InputError(f"engine `{engine}` on a shake table starts from [initial] x, v: a periodic orbit "
                             f"(`orbit`) is one of the rig on its rods")
        check_table_state(x0, v0)
        table = table_motion(bound, physical)
    check_cost(engine, dim, physical, x0, t_end, bound if table is None else table.acceleration_field(),
               opts.mujoco_timestep)
    call = _Call(dim=dim, physical=physical, given=params, x0=x0, v0=v0, t_end=t_end, dt_out=dt_out,
                 excitation=bound, scale=scale, orbit=orbit, options=opts, tank=tank, liquid=liquid, table=table)
    start = time.perf_counter()
    traj = entry.run(call)
    wall = time.perf_counter() - start
    return traj.replace(meta={**traj.meta, "wall_s": wall, "engine": engine})


def initial_state(scenario: Scenario) -> tuple[tuple[float, float], tuple[float, float]]:
    """(x0, v0) of a scenario: its given state, or its orbit's state at t_bar = 0: of the STTT series, or
    of the exact orbit with ``start = "exact"`` (``sloshval.engines.sttt.orbit_initial_state``). It lives
    with the engines, not on `Scenario`, because an orbit start runs the theory."""
    if scenario.x0 is not None:
        return scenario.x0, scenario.v0
    eng = _import("sloshval.engines.sttt", "sttt (orbit start)")
    return eng.orbit_initial_state(scenario.params, scenario.orbit,
                                   excitation=None if scenario.excitation.is_zero else scenario.excitation)


def run_engine(name: str, scenario: Scenario) -> Trajectory:
    """Run engine ``name`` on ``scenario`` (``simulate`` with the scenario's values)."""
    if not isinstance(scenario, Scenario):
        raise InputError(f"`scenario` must be a Scenario, got {type(scenario).__name__}")
    check_engine_name(name)
    x0, v0 = (None, None) if ENGINES[name].needs_orbit or scenario.x0 is None else (scenario.x0, scenario.v0)
    if ENGINES[name].needs_orbit and scenario.orbit is None:
        raise InputError(
            f"engine `sttt` needs a periodic orbit: the STTT series describes periodic regimes only, and "
            f"scenario {scenario.name!r} starts from an arbitrary state x={list(scenario.x0)}, v={list(scenario.v0)}; "
            f"give [initial] orbit = {{ branch = \"in\" or \"out\", detuning = ... or amplitude = ... }}")
    return simulate(scenario.params, x0, v0, scenario.t_end, engine=name, excitation=scenario.excitation,
                    dt_out=scenario.dt_out, scale=scenario.scale, orbit=scenario.orbit, tank=scenario.tank,
                    liquid=scenario.liquid, **scenario.options.as_dict())


def run_engines(names, scenario: Scenario, progress: Callable[[int, int, str], None] | None = None
                ) -> dict[str, Trajectory]:
    """Run several engines (all of them before returning); ``progress(i, count, name)`` before each."""
    names = list(names)
    for name in names:
        check_engine_name(name)
    out = {}
    for i, name in enumerate(names):
        if progress is not None:
            progress(i, len(names), name)
        out[name] = run_engine(name, scenario)
    if progress is not None:
        progress(len(names), len(names), "")
    return out
