"""Engine registry: run any engine on any scenario and get a `Trajectory`.

| name          | what it solves                                         | module                |
|---------------|--------------------------------------------------------|-----------------------|
| `scipy`       | the full geometric eqs. (8)-(9)                        | sloshval.reference    |
| `scipy-eq14`  | the linearised eq. (14)                                | sloshval.reference    |
| `mujoco`      | the MJCF parallelogram rig of Fig. 2                   | sloshval.mujoco_engine|
| `mujoco-tree` | the reduced tree rig (tank a point mass at the rod tip)| sloshval.mujoco_engine|
| `sttt`        | the paper's saw-tooth time transformation series       | sloshval.sttt         |

The MuJoCo and STTT modules are imported only when their engine is asked for. Each engine
gets the scenario's bound excitation (None when there is none) and only ever calls
``force(t_bar)``.
"""

from __future__ import annotations

import time
from typing import Callable

from .scenario import ENGINE_NAMES, Scenario, check_engine_name
from .trajectory import Trajectory

__all__ = ["ENGINE_NAMES", "run_engine", "run_engines", "scipy_params", "EngineUnavailable"]


class EngineUnavailable(RuntimeError):
    """The engine's module cannot be imported in this installation."""


def _excitation(scenario: Scenario):
    return None if scenario.excitation.is_zero else scenario.excitation


def _import(module: str, engine: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise EngineUnavailable(f"engine `{engine}` is not available: {module} does not import ({exc})") from exc


def scipy_params(scenario: Scenario):
    """The parameters the scipy engines get: dimensionless (paper limit) or, with
    ``scipy_inertia = "parallelogram" | "tree"``, the PhysicalParams of that MuJoCo rig with
    its small rod and bob inertias (only masses, lengths and inertias; no dynamics)."""
    inertia = scenario.option("scipy_inertia")
    if inertia == "paper":
        return scenario.params
    mj = _import("sloshval.mujoco_engine", f"scipy (scipy_inertia = {inertia!r})")
    return mj.rig_physical_params(scenario.params, scenario.scale, inertia)


def _run_scipy(scenario: Scenario, model: str) -> Trajectory:
    from .reference import simulate

    x0, v0 = scenario.initial_state()
    return simulate(
        scipy_params(scenario), x0, v0, scenario.t_end, dt_out=scenario.dt_out,
        excitation=_excitation(scenario), model=model, scale=scenario.scale,
        method=scenario.option("scipy_method"), rtol=scenario.option("scipy_rtol"),
        atol=scenario.option("scipy_atol"),
    )


def _run_mujoco(scenario: Scenario, rig: str) -> Trajectory:
    mj = _import("sloshval.mujoco_engine", "mujoco" if rig == "parallelogram" else "mujoco-tree")
    x0, v0 = scenario.initial_state()
    return mj.simulate_mujoco(
        scenario.params, x0, v0, scenario.t_end, dt_out=scenario.dt_out, excitation=_excitation(scenario),
        rig=rig, timestep=scenario.mujoco_timestep, scale=scenario.scale,
    )


def _run_sttt(scenario: Scenario) -> Trajectory:
    if scenario.orbit is None:
        raise ValueError(
            f"engine `sttt` needs a periodic orbit: the STTT series describes periodic regimes only, and "
            f"scenario {scenario.name!r} starts from an arbitrary state x={list(scenario.x0)}, v={list(scenario.v0)}; "
            f"give [initial] orbit = {{ branch = \"in\" or \"out\", detuning = ... or amplitude = ... }}"
        )
    sttt = _import("sloshval.sttt", "sttt")
    return sttt.sttt_trajectory(scenario.params, dict(scenario.orbit), scenario.t_end, scenario.dt_out,
                                excitation=_excitation(scenario))


_RUNNERS: dict[str, Callable[[Scenario], Trajectory]] = {
    "scipy": lambda sc: _run_scipy(sc, "full"),
    "scipy-eq14": lambda sc: _run_scipy(sc, "eq14"),
    "mujoco": lambda sc: _run_mujoco(sc, "parallelogram"),
    "mujoco-tree": lambda sc: _run_mujoco(sc, "tree"),
    "sttt": _run_sttt,
}
assert tuple(_RUNNERS) == ENGINE_NAMES


def run_engine(name: str, scenario: Scenario) -> Trajectory:
    """Run engine ``name`` on ``scenario``; the trajectory's meta gets ``wall_s`` (seconds)."""
    check_engine_name(name)
    if not isinstance(scenario, Scenario):
        raise ValueError(f"`scenario` must be a Scenario, got {type(scenario).__name__}")
    start = time.perf_counter()
    traj = _RUNNERS[name](scenario)
    wall = time.perf_counter() - start
    return traj.replace(meta={**traj.meta, "wall_s": wall, "engine": name})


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
