"""`sloshval bench timestep`: the default timestep's error against scipy (DOP853, rtol 1e-12) over 60
t_bar from x1 = 1.1, per wall exponent n, beside the former fixed default, with MuJoCo's ``integrator``
(any of MuJoCo's; default RK4).
"""

from __future__ import annotations

import time
import warnings

__all__ = ["bench_timestep", "timestep_text"]


def bench_timestep(params, ns=(6, 12, 24), rigs=("tree", "parallelogram"), t_end=60.0,
                   integrator="RK4") -> list[dict]:
    """Error of the default timestep (and of the former fixed one) against scipy at rtol 1e-12."""
    from sloshval.engines.mujoco.engine import rig_physical_params, simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)
    from sloshval.engines.mujoco.steps import DEFAULT_TIMESTEP  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.steps loads it)
    from sloshval.engines.scipy import simulate_scipy as simulate  # noqa: PLC0415  (defers scipy: sloshval.engines.scipy loads it)

    rows = []
    for rig in rigs:
        for n in ns:
            p = params.replace(n=n)
            ref = simulate(rig_physical_params(p, rig=rig), (1.1, 0.0), (0.0, 0.0), t_end, rtol=1e-12, atol=1e-13)
            row = {"rig": rig, "n": n, "integrator": integrator}
            for label, step in (("fixed", DEFAULT_TIMESTEP[rig]), ("wall", None)):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    start = time.perf_counter()
                    tr = simulate_mujoco(p, (1.1, 0.0), (0.0, 0.0), t_end, rig=rig, timestep=step,
                                         integrator=integrator)
                    wall = time.perf_counter() - start
                row[label] = {"timestep": tr.meta["timestep"], "error": tr.max_state_error(ref),
                              "estimate": tr.meta.get("error_estimate"), "wall_s": wall}
            rows.append(row)
    return rows


def timestep_text(rows) -> str:
    lines = ["max state error against scipy DOP853 (rtol 1e-12) over 60 t_bar from x1 = 1.1, paper set but n",
             f"{'rig':<14}{'n':>3}{'fixed dt ms':>12}{'error':>10}{'wall dt ms':>12}{'error':>10}{'estimate':>10}"
             f"{'wall s':>8}"]
    for r in rows:
        f, w = r["fixed"], r["wall"]
        est = "-" if w["estimate"] is None else f"{w['estimate']:.2g}"
        lines.append(f"{r['rig']:<14}{r['n']:>3}{f['timestep'] * 1e3:>12.4g}{f['error']:>10.2g}"
                     f"{w['timestep'] * 1e3:>12.4g}{w['error']:>10.2g}{est:>10}{w['wall_s']:>8.2f}")
    return "\n".join(lines)
