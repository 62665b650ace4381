"""Stepped-sine sweeps with MuJoCo held against the exact forced orbits continued beside them.

``sweep.harmonic-hysteresis``: the shipped scenario ``sweep-lateral-harmonic`` (damped rig,
delta1 = delta2 = 0.01, lateral harmonic force of amplitude 0.5 near the out-of-phase resonance
omega2 = 1.848, where the impacting response bends over to higher frequencies), swept up and
down in the forcing frequency with the MuJoCo tree rig (``sloshval.sweeps.core``), and the exact
period-T orbit of the full equations (8)-(9) continued over the same range with Floquet
stability and folds (``sloshval.theory.orbits.forced_periodic``). Checked:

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

``sweep.fig12-lateral``: Fig. 12's lateral saw-tooth (p0 = 0.07, n = 6) over the claim's whole range Omega0 in
[1.1 omega2, 2 omega2], a = sqrt(2)/Omega0, as a stepped-sine sweep of the MuJoCo tree rig (Omega0 ascending, the
chain started on the exact orbit of its first value) on the Fig. 12 rig with the light damping of
``fig12.mujoco-damped-sweep`` (a sweep needs damping to settle), with the exact period-4a orbit of the full
equations continued over the same range beside it. Checked: MuJoCo's steady x1_max against the exact orbit through
its final state at every point (relative, FIG12_SWEEP_TOL), every point period 1 and on a stable orbit, no jump and
no fold. The paper's claim "the pendulum amplitude becomes almost fixed" (``FIG12_CLAIM``, at most 10 % variation
over the range) is decided on what the sweep settles on, MuJoCo's points and the continued exact orbit. The large
out-of-phase orbits the claim is about (the ``fig12.lateral-out-of-phase`` case) are not what a sweep finds: the
damped rig settles on the small near-linear response that decays away from the resonance. Measured beside it:
those undamped large orbits (x1(a) = 0.96 .. 1.20) are Floquet-unstable at all five Omega0 of that case
(``exact_stable`` in its rows), and shooting for a damped orbit from them spends the whole evaluation budget
without converging, so no stable large orbit is there for a sweep to settle on.

``SLOSHVAL_CASE_CACHE``: a folder where the sweep keeps its chain and continuation files (the
sweep's own resumable ``out``); unset, everything is computed afresh.
"""

from __future__ import annotations

import math
import os

import numpy as np

from sloshval.core.resources import model_file
from sloshval.inputs.excitation.analytic import Sawtooth, excitation_period
from sloshval.inputs.scenario import Scenario
from sloshval.model.params import DimensionlessParams
from sloshval.sweeps.core import sweep
from sloshval.sweeps.paths import set_value
from sloshval.validation.cases import CLAIM_RULE, Case, Check, Measurement, claim_tolerance, register
from sloshval.validation.cases.forced_cases import FIG12_CLAIM

SCENARIO = model_file("scenarios", "sweep-lateral-harmonic.toml")
GRID = "excitation.omega=1.8:2.5:0.02"
#: No quick variant: measured, a coarser grid (1.94:2.42:0.08) leaves the down sweep's low-branch points unsettled
#: after 150 periods (1 of 7 period 1, the lower fold's jump not found) and fails (b) and (c); ``quick`` runs GRID.
#: two directions on different branches differ by far more than the amplitude tolerance: the
#: impacting branch has x1_max > 0.95 there, the low one < 0.6 (measured: 0.99 .. 1.13 against 0.06 .. 0.57)
DISTINCT = 0.1
#: the period-1 points (both directions) the amplitude comparison needs at least: on the full grid the
#: down sweep's low branch alone is period 1 from omega = 1.98 to 2.46 (measured: 24 points, and 1 of the up
#: sweep), so fewer than this would mean the comparison (a) was made on a handful of points
MIN_COMPARED = 10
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
        from sloshval.engines.mujoco.engine import simulate_mujoco_batch  # noqa: F401, PLC0415  (defers mujoco: the engine the sweep runs on)
    except ImportError as exc:
        return Measurement(skipped=f"MuJoCo engine not importable: {type(exc).__name__}: {exc}")
    from sloshval.theory.orbits.forced_periodic import STABILITY_MARGIN, orbit_system, periodic_orbit, phase_grid  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.forced_periodic loads it)
    from sloshval.theory.orbits.stability import monodromy  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.stability loads it)

    cache = os.environ.get("SLOSHVAL_CASE_CACHE")
    out = os.path.join(cache, "sweep.harmonic-hysteresis") if cache else None
    res = sweep(os.path.normpath(SCENARIO), GRID, engine="mujoco-tree", out=out)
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
            sc = set_value(res.plan.scenario, "excitation.omega", w)
            T = excitation_period(sc.excitation)
            y0, _ = periodic_orbit(sc.params, sc.excitation, T, np.asarray(state), model="full", scale=sc.scale)
            rhs, jac = orbit_system("full", sc.params, sc.excitation, sc.scale)
            K = max(1, int(math.ceil(T / sc.dt_out - 1e-9)))
            from scipy.integrate import solve_ivp  # noqa: PLC0415  (defers scipy)

            sol = solve_ivp(rhs, (0.0, T), y0, method="DOP853", t_eval=phase_grid(T, K), rtol=1e-10,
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
        Check("period-1 points compared with the exact orbits (both directions)", len(rows), MIN_COMPARED,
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
                       axes=("excitation.omega (per unit t_bar)", "x1_max = max |theta|/theta0"),
                       details={"rows": rows, "folds": folds, "jumps": res.jumps,
                                "up_jump": up_jump, "down_jump": down_jump,
                                "up_periods_inside_window": up_periods if len(folds) >= 2 else None,
                                "hysteresis_window": folds[:1] + folds[-1:] if len(folds) >= 2 else None,
                                "wall_s": res.summary["meta"]["wall_s"],
                                "continuation_wall_s": theory.get("compute_wall_s"), "grid": GRID})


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
           "(sloshval.sweeps.rules.PERIOD_TOL), so the transient left after 150 periods is of that order; "
           "both amplitudes are sampled at the same phases (no sampling bias between them); the tree rig against "
           "eqs. (8)-(9): its rod and bob inertias of 1e-8 kg m^2 and RK4 at 0.94 ms, below 1e-5",
    run=_run, slow=True, extended=True, seconds=730,
))


# ---------------------------------------------------------------- Fig. 12 over Omega0 > omega2
FIG12_SWEEP_P0 = 0.07
FIG12_SWEEP_POINTS = 8  #: Omega0 values from 1.1 omega2 to 2 omega2 (the claim's range), equally spaced
#: whole forcing periods each point settles: 4120 t_bar at the shortest period 4a = 1.87 (Omega0 = 2 omega2), more
#: at the others. The slowest transient, the in-phase mode's, decays by |m| = 0.9916 .. 0.9953 per period (2.5e-3
#: per t_bar, measured on the damped orbits), so exp(-10.3) = 3.4e-5 of a step's start mismatch is left. That
#: mismatch is the change of the orbit between neighbouring Omega0, and the slow in-phase share of it is mostly x2
#: (x2_max 3.1e-3 -> 2.7e-3 on the last step, against x1_max 2.9e-4): ~1.4 x1_max there, ~5e-5 of x1_max left.
#: (Measured with 1500 periods, 2810 t_bar: exp(-7.0) = 9e-4 left, relative x1_max error rising along the chain to
#: 1.9e-3 at the last point, with its section still changing by 1.6e-3 of x1_max from period to period.)
FIG12_SWEEP_SETTLE = 2200
FIG12_SWEEP_MEASURE = 30
#: relative amplitude tolerance of MuJoCo's steady x1_max against the exact orbit through its final state
FIG12_SWEEP_TOL = 1e-3
#: Newton step [state] at which the exact orbit through MuJoCo's final state is accepted: the shooting integrates
#: at rtol 1e-10 across the saw-tooth's kinks, and its step stalled at ~1e-10 (measured: residual 1.16e-10 after
#: 30 iterations at the default 1e-10); 1e-9 is 3e-6 of the smallest x1_max here (2.9e-4), far below FIG12_SWEEP_TOL
FIG12_NEWTON_TOL = 1e-9
FIG12_SWEEP_TOL_REASON = (
    "residual transient: 3.4e-5 of a step's start mismatch after >= 4120 t_bar, the mismatch's slow in-phase share "
    "up to ~1.4 x1_max: ~5e-5, an order-of-magnitude estimate given a 10x margin at 1e-3 (FIG12_SWEEP_SETTLE); the "
    "tree rig "
    "against eqs. (8)-(9) (rod and bob inertias 1e-8 kg m^2, RK4 at <= 1 ms): < 1e-5 relative on this near-linear "
    "response; both peaks sampled at the same phases")


def _fig12_params():
    # the Fig. 12 rig with the light linear damping of fig12.mujoco-damped-sweep (delta1 = delta2 = 0.01, p = 0),
    # theta0 = 0.02: a sweep needs damping to reach steady states
    return DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=0.5, n=6, p=0, delta1=0.01, delta2=0.01, theta0=0.02)


def _fig12_sweep(quick: bool) -> Measurement:
    try:
        from sloshval.engines.mujoco.engine import simulate_mujoco_batch  # noqa: F401, PLC0415  (defers mujoco: the engine the sweep runs on)
    except ImportError as exc:
        return Measurement(skipped=f"MuJoCo engine not importable: {type(exc).__name__}: {exc}")
    from scipy.integrate import solve_ivp  # noqa: PLC0415  (defers scipy)

    from sloshval.model.modes import linear_modes  # noqa: PLC0415  (defers scipy: sloshval.model.modes loads it)
    from sloshval.theory.orbits.forced_periodic import STABILITY_MARGIN, orbit_system, periodic_orbit, phase_grid  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.forced_periodic loads it)
    from sloshval.theory.orbits.stability import monodromy  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.stability loads it)

    params = _fig12_params()
    w2 = linear_modes(params).omega2
    # no quick variant: fewer points make bigger steps, and the transient left grows with the step (measured with 3
    # points and 750 settle periods: 5.6 % and 26 % of x1_max left); ``quick`` runs the full sweep
    Ws = np.linspace(1.1 * w2, 2.0 * w2, FIG12_SWEEP_POINTS)
    a_values = [round(math.sqrt(2.0) / W, 12) for W in Ws]  # a = sqrt(2)/Omega0; Omega0 ascending = a descending
    dt_out = 0.02
    # the chain starts on the damped exact orbit of its first Omega0 (from rest it would start 100 % off)
    exc0 = Sawtooth(axis="x", p0=FIG12_SWEEP_P0, a=a_values[0])
    y0, _ = periodic_orbit(params, exc0, 4.0 * a_values[0], model="full", settle_periods=100)
    scenario = Scenario(name="fig12-damped-sweep", params=params, x0=(float(y0[0]), float(y0[1])),
                        v0=(float(y0[2]), float(y0[3])),
                        excitation=exc0, t_end=4.0 * a_values[0], dt_out=dt_out, engines=("mujoco-tree",))
    cache = os.environ.get("SLOSHVAL_CASE_CACHE")
    out = os.path.join(cache, "sweep.fig12-lateral") if cache else None
    res = sweep(scenario, ("excitation.a", a_values), direction="down", engine="mujoco-tree",
                   settle=FIG12_SWEEP_SETTLE, measure=FIG12_SWEEP_MEASURE, out=out)
    theory = res.continuation or {}
    rows = []
    for p, state in zip(res.chains[0]["points"], res.chains[0]["states"]):
        a = p["excitation.a"]
        sc = set_value(scenario, "excitation.a", a)
        T = excitation_period(sc.excitation)
        row = {"Omega0": math.sqrt(2.0) / a, "a": a, "mujoco_x1_max": p["x1_max"], "mujoco_x2_max": p["x2_max"],
               "period": p["period"], "impacts": p["impacts"], "diverged": p["diverged"]}
        if not p["diverged"]:
            y, _ = periodic_orbit(sc.params, sc.excitation, T, np.asarray(state), model="full", scale=sc.scale,
                                  tol=FIG12_NEWTON_TOL)
            rhs, jac = orbit_system("full", sc.params, sc.excitation, sc.scale)
            K = max(1, int(math.ceil(T / sc.dt_out - 1e-9)))
            sol = solve_ivp(rhs, (0.0, T), y, method="DOP853", t_eval=phase_grid(T, K), rtol=1e-10,
                            atol=1e-11)
            peak = np.max(np.abs(sol.y[:2]), axis=1)
            mod = float(np.max(np.abs(np.linalg.eigvals(monodromy(rhs, jac, y, T, rtol=1e-10, atol=1e-11)[1]))))
            row.update(exact_x1_max=float(peak[0]), exact_x2_max=float(peak[1]), exact_max_modulus=mod,
                       exact_stable=mod <= 1.0 - STABILITY_MARGIN,
                       rel_error=abs(p["x1_max"] - peak[0]) / peak[0])
        rows.append(row)
    rows.sort(key=lambda r: r["Omega0"])
    compared = [r for r in rows if "rel_error" in r]
    var = lambda v: (max(v) - min(v)) / max(v) if v else math.nan
    v_mujoco = var([r["mujoco_x1_max"] for r in rows if not r["diverged"]])
    branch = next((b for b in theory.get("branches", []) if b.get("available")), None)
    v_exact = var(list(branch["x1_max"])) if branch else math.nan
    checks = (
        Check("largest |x1_max(MuJoCo) - x1_max(exact)| / x1_max(exact) over the sweep",
              max((r["rel_error"] for r in compared), default=math.nan), FIG12_SWEEP_TOL, FIG12_SWEEP_TOL_REASON),
        Check("points not period 1 or diverged", sum(1 for r in rows if r["diverged"] or r["period"] != 1), 0,
              "a damped, near-linear response (|x1| < 0.01, where the wall force beta x1^11 is below 1e-20 of the "
              "linear spring) settles on the forcing period"),
        Check("points whose exact orbit through MuJoCo's final state is unstable",
              sum(1 for r in compared if not r["exact_stable"]) + len(rows) - len(compared), 0,
              "a steady state the sweep settles on is an attracting orbit; an unstable one would mean MuJoCo is "
              "not on the orbit it is compared with"),
        Check("jumps in the sweep", len(res.jumps), 0,
              "near-linear response: one steady state per Omega0, no jump"),
        Check("folds of the continued exact orbit over the range", len(theory.get("folds", [])) if branch
              else math.nan, 0,
              "near-linear damped response: the orbit is single-valued in Omega0 (not a number when the "
              "continuation could not be made)"),
    )
    curves = {"mujoco x1_max": (np.array([r["Omega0"] for r in rows]), np.array([r["mujoco_x1_max"] for r in rows]))}
    if branch:
        curves["exact x1_max (continued)"] = (math.sqrt(2.0) / np.asarray(branch["values"]),
                                              np.asarray(branch["x1_max"]))
    return Measurement(measured=v_mujoco, expected=v_exact, error=abs(v_mujoco - v_exact),
                       claim_values={"mujoco-tree": v_mujoco, "exact": v_exact}, checks=checks, curves=curves,
                       axes=("Omega0 (per unit t_bar)", "x1_max = max |theta|/theta0"),
                       details={"omega2": w2, "Omega0_range": [float(Ws[0]), float(Ws[-1])], "rows": rows,
                                "p0": FIG12_SWEEP_P0, "params": params.as_dict(), "settle_periods": FIG12_SWEEP_SETTLE,
                                "measure_periods": FIG12_SWEEP_MEASURE, "jumps": res.jumps,
                                "continuation_points": len(branch["values"]) if branch else 0,
                                "continuation_wall_s": theory.get("compute_wall_s"),
                                "wall_s": res.summary["meta"]["wall_s"],
                                "timestep": res.summary["meta"].get("timestep")})


register(Case(
    id="sweep.fig12-lateral", figure="Fig. 12",
    title="lateral saw-tooth, n = 6, Omega0 from 1.1 omega2 to 2 omega2: a MuJoCo stepped-sine sweep (damped rig) "
          "against the continued exact orbits, and the paper's 'almost fixed amplitude' over the whole range",
    engines=("mujoco-tree", "exact"),
    quantity="relative variation (max - min)/max of the steady pendulum amplitude x1_max over Omega0 in [1.1, 2] "
             "omega2: MuJoCo's swept points against the exact orbit continued over the range (full eqs. 8-9, "
             "delta1 = delta2 = 0.01, p0 = 0.07); the point-by-point amplitude match is a named check",
    tolerance=claim_tolerance(FIG12_CLAIM),
    reason=f"{CLAIM_RULE}: the threshold, a 10 % variation, is stated to 0.1",
    run=_fig12_sweep, slow=True, extended=True, seconds=380,
    claim=FIG12_CLAIM,
))
