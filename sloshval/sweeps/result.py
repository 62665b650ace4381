"""A finished sweep (``SweepResult``: the points as a pandas DataFrame, jumps, folds) and its
summary (axes, counts, jumps, the --tol timesteps, the tolerances it was judged by, meta)."""

from __future__ import annotations

from dataclasses import dataclass

from sloshval.sweeps.jumps import find_jumps
from sloshval.sweeps.output import plot_sweep
from sloshval.sweeps.plan import SweepPlan
from sloshval.sweeps.rules import (
    JUMP_FACTOR,
    JUMP_MIN_RATIO,
    JUMP_WINDOW,
    PERIOD_DISTINCT,
    PERIOD_FLOOR,
    PERIOD_MAX,
    PERIOD_TOL,
)

__all__ = ["SweepResult", "summarize"]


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
        import pandas as pd  # noqa: PLC0415  (defers pandas, pyarrow)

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
        return plot_sweep(self, path)


def summarize(plan: SweepPlan, chains: list[dict], reused: int, wall: float, scheduler: str, workers) -> dict:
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
