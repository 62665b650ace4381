"""--tol: each MuJoCo chain's timestep chosen on its first point by step doubling, for the
accuracy asked in x1_max (the search and its constants: ``sloshval.sweeps.rules``)."""

from __future__ import annotations

import math
import warnings

import numpy as np

from sloshval.core.checks import apart
from sloshval.core.errors import AccuracyWarning
from sloshval.sweeps.plan import ChainSpec
from sloshval.sweeps.points import PointJob, engine_rig, mujoco_batch, mujoco_job, point_result
from sloshval.sweeps.rules import TOL_GROW_MARGIN, TOL_SAFETY, TOL_TRIES

__all__ = ["choose_timesteps"]


def _even_step(job: PointJob, physical, h: float) -> float:
    """h moved to the nearest step, at most 5 % larger and otherwise smaller, of which an even
    number fills each output interval (then 2h divides it too)."""
    interval = job.dt / physical.time_scale
    nsub = 2 * max(1, int(math.ceil(interval / (2.0 * h) - 0.05)))
    return interval / nsub


def choose_timesteps(specs: list[ChainSpec], jobs: list[PointJob], nthread: int) -> list[tuple]:
    """Per chain (its first point ``job``): (timestep, choice record, the point's result at it)."""
    from sloshval.engines.mujoco.steps import accuracy_timestep, error_order  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.steps loads it)

    rig = engine_rig(specs[0].engine)
    integrator = jobs[0].scenario.options.mujoco_integrator  # one scenario: one integrator for every chain
    order = error_order(rig, integrator)
    gain = 2.0 ** order - 1.0
    state = []
    for spec, job in zip(specs, jobs):
        physical = job.scenario.params.to_physical(job.scenario.scale)
        h = _even_step(job, physical, accuracy_timestep(physical, rig, spec.tol, integrator=integrator))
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
            batch += [dict(mujoco_job(specs[k], jobs[k], h), tol=None),
                      dict(mujoco_job(specs[k], jobs[k], 2.0 * h), tol=None)]
        trajs = mujoco_batch(batch, nthread)
        for i, k in enumerate(todo):
            st, spec, job = state[k], specs[k], jobs[k]
            pair = trajs[2 * i:2 * i + 2]
            st["steps"] += sum(int(t.meta.get("steps", 0)) for t in pair if not isinstance(t, Exception))
            fine, coarse = (point_result(job, t) for t in pair)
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
            shown, tol = apart(est, spec.tol)
            warnings.warn(f"sweep --tol {tol}: after {TOL_TRIES} timesteps down to {h:.3g} s the x1_max "
                          f"error estimate is still {shown} on the first point of the {spec.direction} chain"
                          f"{''.join(f' {p}={v:g}' for p, v in spec.outer)}", AccuracyWarning, stacklevel=3)
        choice = {"tol": spec.tol, "timestep": h, "error_estimate": est, "met": met, "order": order,
                  "tries": st["tries"], "steps": st["steps"]}
        out.append((h, choice, result))
    return out
