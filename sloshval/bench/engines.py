"""`sloshval bench engines`: µs of wall time per simulated t_bar of every engine on the full rig.

One run: the paper's set with J_rod = 1e-6, J_bob = 1e-8 kg m^2 (the engine matrix's), free
impacting from x = (1.2, 0.3), v = (0, 0.5) over ``t_end`` t_bar. Each engine runs once to warm
its caches (model files parsed, rigs built), then the engines run interleaved (A B C ... A B C),
``repeats`` rounds, reported by min and median and as ratios to MuJoCo's parallelogram. Each
engine runs as ``simulate`` runs it: MuJoCo with ``integrator`` (default RK4) at that integrator's
default timestep (its wall rule) or a fixed ``timestep``, with its step-doubling error estimate,
Pinocchio and scipy DOP853 at rtol 1e-11, atol 1e-12.
"""

from __future__ import annotations

import statistics
import time

from sloshval.core.errors import InputError
from sloshval.core.options import RunOptions, check_integrator
from sloshval.engines.registry import simulate
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams

__all__ = ["ENGINES", "bench_engines", "engines_text"]

ENGINES = {
    "mujoco": {"engine": "mujoco"},
    "mujoco-tree": {"engine": "mujoco-tree"},
    "pinocchio": {"engine": "pinocchio"},
    "pinocchio-tree": {"engine": "pinocchio-tree"},
    "scipy (tree inertias)": {"engine": "scipy", "scipy_inertia": "tree"},
}


def _engine_options(integrator: str, timestep: float | None) -> dict:
    """Each row's ``simulate`` options: the MuJoCo rows at ``integrator`` and ``timestep``."""
    mj = {"mujoco_integrator": integrator, **({} if timestep is None else {"mujoco_timestep": timestep})}
    return {name: dict(kw, **mj) if kw["engine"].startswith("mujoco") else dict(kw) for name, kw in ENGINES.items()}


def bench_engines(params: DimensionlessParams | None = None, t_end: float = 20.0, repeats: int = 5,
                  integrator: str = "RK4", timestep: float | None = None) -> dict:
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise InputError(f"`repeats` must be an integer >= 1, got {repeats!r}")
    if not (isinstance(t_end, (int, float)) and t_end > 0):
        raise InputError(f"`t_end` must be > 0 (t_bar), got {t_end!r}")
    check_integrator("--integrator", integrator)
    if timestep is not None:
        try:
            RunOptions(mujoco_timestep=timestep)
        except ValueError as exc:
            raise InputError(f"--timestep: {exc}") from None
    physical = (params or DimensionlessParams()).to_physical(DEFAULT_SCALE, J_rod=1e-6, J_bob=1e-8)
    engines = _engine_options(integrator, timestep)

    used = {}  # the MuJoCo rows' timestep as run (a --timestep is lowered to a divisor of the sampling interval)

    def one(name, kw):
        start = time.perf_counter()
        tr = simulate(physical, (1.2, 0.3), (0.0, 0.5), t_end, **kw)
        wall = (time.perf_counter() - start) / t_end * 1e6
        if kw["engine"].startswith("mujoco") and tr.meta.get("timestep") is not None:
            used[name] = float(tr.meta["timestep"])
        return wall

    for name, kw in engines.items():
        one(name, kw)
    samples = {name: [] for name in engines}
    for _ in range(repeats):
        for name, kw in engines.items():
            samples[name].append(one(name, kw))
    rows = {name: {"min": min(v), "median": statistics.median(v)} for name, v in samples.items()}
    ref = rows["mujoco"]["median"]
    for row in rows.values():
        row["median_over_mujoco"] = row["median"] / ref
    return {"t_end": t_end, "repeats": repeats, "integrator": integrator,
            "step_rule": "the integrator's wall rule" if timestep is None else "fixed", "timestep_asked": timestep,
            "timestep": used, "us_per_t_bar": rows}


def engines_text(res: dict) -> str:
    ran = ", ".join(f"{name} {h:.4g} s" for name, h in (res.get("timestep") or {}).items()) or "-"
    step = (f"its wall rule (ran at {ran})" if res.get("timestep_asked") is None else
            f"--timestep {res['timestep_asked']:g} s asked, lowered to a divisor of the sampling interval: ran at "
            f"{ran}")
    lines = [f"µs of wall time per simulated t_bar ({res['t_end']:g} t_bar, free impacting, {res['repeats']} "
             f"interleaved rounds); MuJoCo {res.get('integrator', 'RK4')} at {step}",
             f"{'engine':<24}{'min':>10}{'median':>10}{'median / mujoco':>18}"]
    for name, row in res["us_per_t_bar"].items():
        lines.append(f"{name:<24}{row['min']:>10.0f}{row['median']:>10.0f}{row['median_over_mujoco']:>18.2f}")
    return "\n".join(lines)
