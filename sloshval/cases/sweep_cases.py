"""Stepped-sine sweeps with MuJoCo held against the exact forced orbits continued beside them.

``sweep.harmonic-hysteresis``: the shipped scenario ``sweep-lateral-harmonic`` (damped rig,
delta1 = delta2 = 0.01, lateral harmonic force of amplitude 0.5 near the out-of-phase resonance
omega2 = 1.848, where the impacting response bends over to higher frequencies), swept up and
down in the forcing frequency with the MuJoCo tree rig (``sloshval.sweep``), and the exact
period-T orbit of the full equations (8)-(9) continued over the same range with Floquet
stability and folds (``sloshval.forced_periodic``). Checked:

(a) on stable branches MuJoCo's steady amplitudes agree with the exact orbits: at every point
    whose Poincare section repeats every period, the exact orbit through MuJoCo's final state
    (Newton on y(T) = y(0) from it) is stable and its max |x1|, sampled at the sweep's own
    phases, matches the point's x1_max (the measured error);
(b) the up sweep jumps down, and the down sweep jumps up, between the two grid values that
    bracket the upper and the lower fold of the continuation;
(c) inside the hysteresis window (between the folds) the two directions settle on different
    motions: the down sweep on the stable low period-1 orbit (checked as in (a)), the up sweep on
    the impacting one, larger by more than DISTINCT. Measured: the impacting motion is not the
    period-1 orbit (whose upper branch is unstable all along the window): it is period 2 at the
    low end and not periodic (period > 8) above omega ~ 1.98; its period is in the details.
(a) is the case's error against its tolerance; the rest of (a), (b) and (c) are its named checks,
each with its bound and reason.

``SLOSHVAL_CASE_CACHE``: a folder where the sweep keeps its chain and continuation files (the
sweep's own resumable ``out``); unset, everything is computed afresh.
"""

from __future__ import annotations

import math
import os

import numpy as np

from . import Case, Check, Measurement, register

SCENARIO = os.path.join(os.path.dirname(__file__), "..", "..", "models", "scenarios", "sweep-lateral-harmonic.toml")
GRID = "excitation.omega=1.8:2.5:0.02"
GRID_QUICK = "excitation.omega=1.94:2.42:0.08"
#: two directions on different branches differ by far more than the amplitude tolerance: the
#: impacting branch has x1_max > 0.95 there, the low one < 0.6 (measured: 0.99 .. 1.13 against 0.06 .. 0.57)
DISTINCT = 0.1
#: the period-1 points (both directions) the amplitude comparison needs at least: on the full grid the
#: down sweep's low branch alone is period 1 from omega = 1.98 to 2.46 (measured: 24 points, and 1 of the up
#: sweep), so fewer than this would mean the comparison (a) was made on a handful of points
MIN_COMPARED = 10
MIN_COMPARED_QUICK = 3
TOL = 5e-3  #: the case's tolerance (a); see ``reason`` below


def _outside(value: float, a: float, b: float) -> float:
    """How far ``value`` lies outside [min(a, b), max(a, b)] (0 inside)."""
    lo, hi = min(a, b), max(a, b)
    return max(0.0, lo - value, value - hi)


def _jump(jumps: list, direction: str, kind: str):
    """The largest jump of ``kind`` ('up'/'down' in x1_max) in the ``direction`` chain, or None."""
    cand = [j for j in jumps if j["direction"] == direction and j["kind"] == kind]
    return max(cand, key=lambda j: j["factor"]) if cand else None


def _run(quick: bool) -> Measurement:
    try:
        from ..mujoco_engine import simulate_mujoco_batch  # noqa: F401  (the engine the sweep runs on)
    except ImportError as exc:
        return Measurement(skipped=f"MuJoCo engine not importable: {type(exc).__name__}: {exc}")
    import importlib

    sw = importlib.import_module("sloshval.sweep")
    from ..floquet import monodromy
    from ..forced_periodic import STABILITY_MARGIN, _system, periodic_orbit

    cache = os.environ.get("SLOSHVAL_CASE_CACHE")
    out = os.path.join(cache, "sweep.harmonic-hysteresis" + ("-quick" if quick else "")) if cache else None
    res = sw.sweep(os.path.normpath(SCENARIO), GRID_QUICK if quick else GRID, engine="mujoco-tree", out=out)
    theory = res.continuation or {}
    if not theory.get("available"):
        raise RuntimeError(f"no continuation beside the sweep: {theory.get('reason') or theory.get('branches')}")
    folds = sorted(f["value"] for f in theory["folds"])
    rows = []
    for chain in res.chains:
        for p, state in zip(chain["points"], chain["states"]):
            if p["diverged"] or p["period"] != 1:
                continue
            w = p["excitation.omega"]
            sc = sw.set_value(res.plan.scenario, "excitation.omega", w)
            T = sw.forcing_period(sc.excitation)
            y0, _ = periodic_orbit(sc.params, sc.excitation, T, np.asarray(state), model="full", scale=sc.scale)
            rhs, jac = _system("full", sc.params, sc.excitation, sc.scale)
            K = max(1, int(math.ceil(T / sc.dt_out - 1e-9)))
            from scipy.integrate import solve_ivp

            sol = solve_ivp(rhs, (0.0, T), y0, method="DOP853", t_eval=np.arange(K + 1) * (T / K), rtol=1e-10,
                            atol=1e-11)
            exact = float(np.max(np.abs(sol.y[0])))
            mod = float(np.max(np.abs(np.linalg.eigvals(monodromy(rhs, jac, y0, T, rtol=1e-10, atol=1e-11)[1]))))
            err = abs(p["x1_max"] - exact)
            rows.append({"direction": p["direction"], "omega": w, "mujoco_x1_max": p["x1_max"], "exact_x1_max": exact,
                         "abs_error": err, "exact_max_modulus": mod, "exact_stable": mod <= 1.0 - STABILITY_MARGIN})
    step = abs(res.plan.vary[0].values[1] - res.plan.vary[0].values[0])
    lo_f, hi_f = (folds[0], folds[-1]) if len(folds) >= 2 else (math.nan, math.nan)
    up_jump, down_jump = _jump(res.jumps, "up", "down"), _jump(res.jumps, "down", "up")
    miss_up = _outside(hi_f, up_jump["from"], up_jump["to"]) / step if up_jump and len(folds) >= 2 else math.nan
    miss_down = (_outside(lo_f, down_jump["from"], down_jump["to"]) / step if down_jump and len(folds) >= 2
                 else math.nan)
    by = {(r["direction"], r["omega"]): r for r in rows}
    pts = {(p["direction"], p["excitation.omega"]): p for c in res.chains for p in c["points"]}
    inside = [w for w in res.plan.vary[0].values if lo_f < w < hi_f]
    up_periods, gaps, off_low = {}, [], 0
    for w in inside:
        low, up = by.get(("down", w)), pts[("up", w)]
        up_periods[w] = up["period"]
        on_low = bool(low and low["exact_stable"] and low["abs_error"] <= TOL)
        off_low += 0 if on_low else 1
        gaps.append(up["x1_max"] - pts[("down", w)]["x1_max"] if not up["diverged"] else math.nan)
    unstable = sum(1 for r in rows if not r["exact_stable"])
    checks = (
        Check("period-1 points compared with the exact orbits (both directions)", len(rows),
              MIN_COMPARED_QUICK if quick else MIN_COMPARED,
              "the low branch is period 1 over most of the grid in both directions; fewer compared points would "
              "make (a) a check of a handful of points", relation=">="),
        Check("period-1 MuJoCo points whose exact orbit through their final state is unstable", unstable, 0,
              "(a) is on stable branches: a steady state a sweep settles on is an attracting orbit, so an unstable "
              "exact orbit there means the MuJoCo point is not the orbit it is compared with"),
        Check("distance of the upper fold outside the up sweep's down jump [grid steps]", miss_up, 0.0,
              "(b): the up sweep leaves the upper branch where it ends; the fold is located to ~1e-7 in omega "
              "(continuation rtol 1e-9), and the tree rig's dynamics differ from eqs. (8)-(9) by < 1e-5, far less "
              "than the grid step 0.02, so the jump must lie between the two grid values around the fold (not a "
              "number when no down jump is found)"),
        Check("distance of the lower fold outside the down sweep's up jump [grid steps]", miss_down, 0.0,
              "(b): as for the upper fold, the down sweep leaves the low branch at the lower fold"),
        Check("inside the hysteresis window: down points not on the stable low period-1 orbit", off_low if inside
              else math.nan, 0,
              "(c): inside the window the down sweep stays on the low branch, a stable period-1 orbit matched as "
              "in (a) (period 1, exact orbit stable, within the tolerance); not a number when no grid value lies "
              "inside the window"),
        Check("inside the hysteresis window: smallest x1_max(up) - x1_max(down)", min(gaps) if gaps else math.nan,
              DISTINCT,
              "(c): the up sweep stays on the impacting motion (x1_max > 0.95) while the down sweep is on the low "
              "branch (< 0.6): two different motions differ by far more than DISTINCT = 0.1, which is 20 times the "
              "amplitude tolerance", relation=">"),
    )
    error = max((r["abs_error"] for r in rows if r["exact_stable"]), default=math.nan)
    points = res.points
    curves = {}
    for d in ("up", "down"):
        sel = points[points["direction"] == d]
        curves[f"mujoco {d} x1_max"] = (sel["excitation.omega"].to_numpy(), sel["x1_max"].to_numpy())
    for k, br in enumerate(b for b in theory["branches"] if b.get("available")):
        curves[f"exact x1_max (branch {k})"] = (np.asarray(br["values"]), np.asarray(br["x1_max"]))
    return Measurement(measured=[r["mujoco_x1_max"] for r in rows], expected=[r["exact_x1_max"] for r in rows],
                       error=error, curves=curves, checks=checks,
                       details={"rows": rows, "folds": folds, "jumps": res.jumps,
                                "up_jump": up_jump, "down_jump": down_jump,
                                "up_periods_inside_window": up_periods if len(folds) >= 2 else None,
                                "hysteresis_window": folds[:1] + folds[-1:] if len(folds) >= 2 else None,
                                "wall_s": res.summary["meta"]["wall_s"],
                                "continuation_wall_s": theory.get("wall_s"), "grid": GRID_QUICK if quick else GRID})


register(Case(
    id="sweep.harmonic-hysteresis", figure="sweep",
    title="damped lateral harmonic sweep near the out-of-phase resonance: MuJoCo up/down sweep against the "
          "continued exact orbits (stable branches, jumps at the folds, two motions in the hysteresis window)",
    engines=("mujoco-tree", "exact"),
    quantity="largest difference of x1_max (MuJoCo, measured periods; x1 in wall angles) from the stable exact orbit "
             "through MuJoCo's final state, over the period-1 points of both directions; the jumps at the folds and "
             "the two motions inside the window are named checks",
    tolerance=TOL,
    reason="residual transient: a point counts as period 1 when its section repeats within 2e-3 of its x1_max "
           "(sloshval.sweep.PERIOD_TOL), so the transient left after 150 periods is of that order; "
           "both amplitudes are sampled at the same phases (no sampling bias between them); the tree rig against "
           "eqs. (8)-(9): its rod and bob inertias of 1e-8 kg m^2 and RK4 at 0.94 ms, below 1e-5",
    run=_run, slow=True, extended=True,
))
