"""The work-precision study of one scenario: every method's error against a stated reference and its cost.

::

    from sloshval.precision import study
    result = study("models/scenarios/precision-free-impact.toml", tol=1e-3)
    result.orders["mujoco RK4"]["order"], result.at_tol["mujoco Euler"]

The reference is scipy DOP853 at rtol 1e-12 (atol 1e-12) given the rig's own inertias
(``scipy_inertia`` = the rig), from the scenario's start: on a periodic-orbit scenario with
``start = "exact"`` that start is the exact orbit, so the reference is the exact orbit integrated.
Errors are on the output grid t = k dt_out: max |dx1| and the max state error (x1, x2, x1', x2',
paper coordinates). The cost is the wall time per simulated t_bar, min and median over
``repeats`` interleaved passes (pass r runs every column and rung once, A B C ... A B C ...),
and the CPU time of the run's thread, which a loaded machine does not inflate (``cpu_min``,
``cpu_median``; it includes compiling the MuJoCo model, a few ms),
and the work: steps and force evaluations (MuJoCo: 4 passive calls per RK4 step, 1 for the
others; scipy: nfev).

The MuJoCo columns run on ``mujoco.rollout`` with the engine's own passive path (the compiled
plugin where built), each run alone on one thread, with no step-doubling self-check (it would add
its own cost). The default ladder of a MuJoCo integrator starts at the first divisor of the output
interval at most 4 ms and halves the step until round-off (or the reference's own error) shows,
the error no longer falling, or a run would exceed ``MAX_RUN_STEPS``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import statistics
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from sloshval.core.errors import AccuracyWarning, EngineError, EngineUnavailable, InputError
from sloshval.engines.mujoco.steps import INTEGRATOR_ORDER
from sloshval.engines.registry import ENGINES, initial_state, simulate
from sloshval.inputs.limits import MAX_STEPS
from sloshval.inputs.scenario import Scenario, load_scenario
from sloshval.model.params import resolve_params
from sloshval.model.trajectory import Trajectory
from sloshval.precision.plan import (
    DEFAULT_RTOLS,
    DEFAULT_TOL,
    FORCE_CALLS,
    MAX_RUN_STEPS,
    MUJOCO_INTEGRATORS,
    RADAU_TIGHTEST,
    REFERENCE_RTOL,
    SCIPY_COLUMNS,
    Plan,
    check_integrators,
    check_methods,
    check_repeats,
    check_rtols,
    check_timesteps,
    check_tol,
    default_ladder,
)

__all__ = ["study", "PrecisionResult", "FIT_CEILING", "FIT_FLOOR", "FLOOR_FACTOR", "ROUNDOFF_FLOOR", "RIGS",
           "OPTIONAL_ENGINES"]

#: the rigs a study runs MuJoCo on: its engine name and the inertias the scipy reference is given
RIGS = {"tree": "mujoco-tree", "parallelogram": "mujoco"}
#: further engines that join as columns when the registry has them (an rtol ladder, like scipy's)
OPTIONAL_ENGINES = {"tree": "pinocchio-tree", "parallelogram": "pinocchio"}
#: orders are fitted on rungs whose max |dx1| lies in [floor, FIT_CEILING]: above the ceiling the
#: error is of the size of the motion (the phase is lost: no asymptotic range); the floor is
#: FLOOR_FACTOR times the reference's own error (``reference_error``: DOP853 at rtol 1e-12 against
#: 1e-11, an upper bound), at least FIT_FLOOR (round-off): an error within 10 times the reference's
#: is off by up to 10 %, which bends a fitted slope by about 0.1 over a factor 2 in the step
FIT_CEILING = 3e-2
FIT_FLOOR = 1e-11
FLOOR_FACTOR = 10.0
#: a default ladder stops after a rung whose error fell by less than this factor once below the
#: floor: round-off or the reference's own error shows (RK4 at order 4 falls 16-fold per halving)
ROUNDOFF_FLOOR = 1.5


@dataclass
class _Column:
    label: str  #: "mujoco RK4", "scipy DOP853", "sttt"
    family: str  #: "mujoco" | "scipy" | "pinocchio" | "sttt"
    method: str
    rungs: list  #: timesteps [s] (MuJoCo), rtols (scipy), orders (sttt)
    adaptive: bool = False  #: the ladder stops where round-off shows (first pass)
    rows: list = field(default_factory=list)


@dataclass(frozen=True)
class PrecisionResult:
    """A study's outcome: one row per (column, rung), the fitted orders, the steps meeting ``tol``."""

    scenario: str
    rig: str
    t_end: float
    dt_out: float
    interval_s: float  #: the output interval [s]: every MuJoCo timestep divides it
    tol: float
    repeats: int
    reference: dict  #: what the errors are measured against, and its cost
    rows: list  #: dicts: column, family, method, timestep_s, h_bar, rtol, order, steps, force_evals, ...
    orders: dict  #: column -> fitted order, the stretch it was fitted on, the local slopes
    at_tol: dict  #: column -> the largest step (loosest rtol) meeting tol, and its cost relative to the cheapest
    skipped: dict  #: column -> why it did not run
    wall_s: float
    trajectories: dict = field(default_factory=dict, repr=False, compare=False)  #: name -> Trajectory (for --rrd)

    def summary(self) -> dict:
        return {"scenario": self.scenario, "rig": self.rig, "t_end": self.t_end, "dt_out": self.dt_out,
                "interval_s": self.interval_s, "tol": self.tol, "repeats": self.repeats,
                "reference": self.reference, "orders": self.orders, "at_tol": self.at_tol,
                "skipped": self.skipped, "wall_s": self.wall_s, "rows": len(self.rows)}

    def to_dict(self) -> dict:
        return {**self.summary(), "rows": self.rows}

    def to_frame(self):
        import pandas as pd  # noqa: PLC0415  (pandas only when a table is asked for)

        return pd.DataFrame(self.rows)


def _scenario(value) -> Scenario:
    if isinstance(value, Scenario):
        return value
    if isinstance(value, (str, os.PathLike)):
        return load_scenario(value)
    raise InputError(f"`scenario` must be a Scenario or the path of a scenario file, got {type(value).__name__}",
                     "`scenario`", value)


def _errors(traj: Trajectory, ref: Trajectory) -> tuple[float, float]:
    if traj.t.shape != ref.t.shape or not np.allclose(traj.t, ref.t, rtol=0, atol=1e-9):
        raise EngineError(f"{traj.source}: output grid differs from the reference's")
    dx = np.abs(traj.x - ref.x)
    dv = np.abs(traj.v - ref.v)
    err = float(max(dx.max(), dv.max()))
    if not math.isfinite(err):
        raise EngineError(f"{traj.source}: non-finite state")
    return float(dx[:, 0].max()), err


def _check_ladder_steps(plan: Plan, seconds: float, span: float) -> None:
    """Refuse given MuJoCo timesteps whose runs cannot finish, before any run: each run is held to the step
    budget of one ``run --timestep`` (``MAX_STEPS``), and the ladder as a whole (every integrator at every
    given timestep, each pass of ``repeats``) to the same budget."""
    if not plan.integrators:
        return
    finest = min(plan.timesteps)
    per_run = seconds / finest
    total = sum(seconds / h for h in plan.timesteps) * len(plan.integrators) * plan.repeats
    if per_run > MAX_STEPS:
        raise InputError(f"`timesteps`: {finest!r} s over t_end = {span:g} t_bar ({seconds:.4g} s) is {per_run:.3g} "
                         f"steps in one run; at most {MAX_STEPS:.3g} are allowed, as for `run --timestep` (raise the "
                         f"timestep or shorten --t-end)", "`timesteps`", finest)
    if total > MAX_STEPS:
        raise InputError(f"`timesteps`: the ladder ({len(plan.timesteps)} timesteps down to {finest!r} s, "
                         f"{len(plan.integrators)} integrators, {plan.repeats} passes, over {span:g} t_bar) is "
                         f"{total:.3g} MuJoCo steps; at most {MAX_STEPS:.3g} are allowed (drop the finest timesteps, "
                         f"name fewer --integrators, lower --repeats or shorten --t-end)", "`timesteps`", finest)


class _Runner:
    """Runs one rung of a column; the scenario's values bound once."""

    def __init__(self, sc: Scenario, rig: str, t_end: float):
        self.sc, self.rig, self.t_end = sc, rig, t_end
        self.x0, self.v0 = initial_state(sc)
        self.dim, self.physical = resolve_params(sc.params, sc.scale)
        exc = sc.excitation
        self.bound = None if exc is None or exc.is_zero else exc.bind(self.physical)
        self.interval = sc.dt_out / self.physical.time_scale

    def scipy(self, method: str, rtol: float, atol: float | None = None, engine: str = "scipy") -> Trajectory:
        sc = self.sc
        prefix = "scipy" if engine == "scipy" else "pinocchio"  # pinocchio's DOP853 has its own tolerances
        opts = {f"{prefix}_rtol": rtol, f"{prefix}_atol": rtol if atol is None else atol}
        if engine == "scipy":
            opts.update(scipy_method=method, scipy_inertia=self.rig)
        return simulate(sc.params, self.x0, self.v0, self.t_end, engine=engine, dt_out=sc.dt_out,
                        excitation=None if sc.excitation.is_zero else sc.excitation, scale=sc.scale, **opts)

    def mujoco(self, integrator: str, timestep: float) -> Trajectory:
        # MuJoCo loads here: a study without MuJoCo columns does not need it
        from sloshval.engines.mujoco.engine import Job, simulate_mujoco_batch  # noqa: PLC0415  (mujoco)

        fields = Job.__dataclass_fields__
        extra = {}
        if "integrator" in fields:
            extra["integrator"] = integrator
        elif integrator != "RK4":
            raise EngineUnavailable(f"this build's MuJoCo engine runs RK4 only (no `integrator` option): "
                                    f"{integrator} cannot run")
        sc = self.sc
        job = Job(params=sc.params, x0=self.x0, v0=self.v0, t_end=self.t_end, dt_out=sc.dt_out,
                  excitation=self.bound, scale=sc.scale, rig=self.rig, timestep=timestep, tol=None, **extra)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AccuracyWarning)  # the study measures the error itself
            traj, = simulate_mujoco_batch([job], nthread=1, rig=self.rig)
        return traj

    def sttt(self, order: int) -> Trajectory:
        sc = self.sc
        orbit = dataclasses.replace(sc.orbit, order=order)
        return simulate(sc.params, None, None, self.t_end, engine="sttt", dt_out=sc.dt_out,
                        excitation=None if sc.excitation.is_zero else sc.excitation, scale=sc.scale, orbit=orbit)


def _fit(xs, errs, floor: float) -> dict | None:
    """Least-squares slope of log(err) on log(x) over the rungs inside [floor, FIT_CEILING]."""
    pts = [(x, e) for x, e in zip(xs, errs) if e is not None and floor <= e <= FIT_CEILING]
    if len(pts) < 2:
        return None
    lx = np.log([p[0] for p in pts])
    le = np.log([p[1] for p in pts])
    slope, icept = np.polyfit(lx, le, 1)
    resid = le - (slope * lx + icept)
    return {"order": float(slope), "intercept": float(icept), "rungs": len(pts),
            "stretch": [float(min(p[0] for p in pts)), float(max(p[0] for p in pts))],
            "error_stretch": [float(min(p[1] for p in pts)), float(max(p[1] for p in pts))],
            "rms_log_residual": float(np.sqrt(np.mean(resid ** 2)))}


def _local_slopes(xs, errs) -> list:
    out = []
    for (x0, e0), (x1, e1) in zip(zip(xs, errs), zip(xs[1:], errs[1:])):
        if e0 and e1 and x0 != x1:
            out.append(float(math.log(e1 / e0) / math.log(x1 / x0)))
        else:
            out.append(None)
    return out


def _orders(col: _Column, floor: float) -> dict:
    ok = [r for r in col.rows if r["status"] == "ok"]
    if col.family == "mujoco":
        xs = [r["h_bar"] for r in ok]
        what = "h_bar (timestep, t_bar)"
        nominal = INTEGRATOR_ORDER[col.method]
    elif col.family == "sttt":
        return {}
    else:
        ok = [r for r in ok if r["force_evals"]]
        xs = [1.0 / r["force_evals"] for r in ok]  # error against work: the order in evaluations
        what = "1 / force evaluations"
        nominal = None
    errs = [r["err_x1"] for r in ok]
    fit = _fit(xs, errs, floor)
    out = {"in": what, "nominal": nominal, "local_slopes": _local_slopes(xs, errs),
           "local_at": [[float(a), float(b)] for a, b in zip(xs, xs[1:])]}
    if fit is None:
        out.update(order=None, why=f"fewer than 2 rungs with max |dx1| in [{floor:.2g}, {FIT_CEILING:g}] (above "
                                   f"the reference's own error, below the size of the motion)")
    else:
        out.update(fit)
        if col.family == "mujoco":
            w = ok[0]["h_bar"] / ok[0]["timestep_s"]  # sqrt(g/l): t_bar per second
            out["stretch_s"] = [v / w for v in fit["stretch"]]
    return out


def _at_tol(col: _Column, tol: float, order: dict) -> dict | None:
    ok = [r for r in col.rows if r["status"] == "ok"]
    if not ok:
        return None
    meets = [r for r in ok if r["err_state"] <= tol]
    key = {"mujoco": "timestep_s", "sttt": "order"}.get(col.family, "rtol")
    if meets:
        best = max(meets, key=lambda r: r[key]) if col.family != "sttt" else min(meets, key=lambda r: r[key])
        return {"measured": True, key: best[key], "h_bar": best.get("h_bar"), "err_state": best["err_state"],
                "err_x1": best["err_x1"], "cost_s_per_tbar": best["wall_median"], "steps": best.get("steps"),
                "force_evals": best.get("force_evals")}
    if col.family == "mujoco" and order.get("order") and order["order"] > 0.3:
        last = min(ok, key=lambda r: r["timestep_s"])
        grow = (tol / last["err_state"]) ** (1.0 / order["order"])
        h = last["timestep_s"] * grow
        k = math.ceil(last["timestep_s"] * last["steps_per_sample"] / h)  # a divisor of the output interval
        h = last["timestep_s"] * last["steps_per_sample"] / k
        ratio = last["timestep_s"] / h
        return {"measured": False, "timestep_s": h, "h_bar": last["h_bar"] / ratio, "err_state": None,
                "err_x1": None, "cost_s_per_tbar": last["wall_median"] * ratio, "steps": int(last["steps"] * ratio),
                "force_evals": int(last["force_evals"] * ratio),
                "why": f"no rung met tol; extrapolated from the finest rung ({last['err_state']:.3g} at "
                       f"{last['timestep_s']:.4g} s) at the fitted order {order['order']:.2f}: an estimate"}
    return None


def study(scenario, *, rig: str = "tree", integrators=MUJOCO_INTEGRATORS, methods=SCIPY_COLUMNS, timesteps=None,
          rtols=None, tol: float = DEFAULT_TOL, repeats: int = 3, sttt: bool = True, pinocchio: bool = True,
          t_end: float | None = None, progress=None) -> PrecisionResult:
    """The work-precision study of ``scenario`` (a Scenario or a scenario file).

    ``integrators``: MuJoCo integrators (RK4, Euler, implicitfast, implicit); ``timesteps``: their
    ladder [s], each an integer divisor of the output interval (default: from about 4 ms, halving
    until round-off shows); ``methods``: scipy columns (RK45, DOP853, Radau, LSODA) over ``rtols``
    (default ``DEFAULT_RTOLS``; Radau stops at ``RADAU_TIGHTEST``); ``sttt``: on a free periodic-orbit
    scenario, the STTT series at orders 1 and 2; ``pinocchio``: the rig's Pinocchio engine over the
    rtol ladder, when the registry has it (else skipped, with the reason). ``tol``: the max state
    error whose largest step each column reports. ``repeats``: interleaved timed passes. ``t_end``:
    a shorter span than the scenario's. ``progress(line)``: a line per run. Raises InputError on bad
    input before any run.
    """
    start = time.perf_counter()
    sc = _scenario(scenario)
    if rig not in RIGS:
        raise InputError(f"`rig` must be one of {', '.join(RIGS)}, got {rig!r}", "`rig`", rig)
    plan = Plan(integrators=check_integrators(integrators) if integrators else (),
                methods=check_methods(methods) if methods else (), timesteps=None, rtols=None, tol=check_tol(tol),
                repeats=check_repeats(repeats), rig=rig)
    span = sc.t_end
    if t_end is not None:
        if isinstance(t_end, bool) or not isinstance(t_end, (int, float)) or not (
                math.isfinite(t_end) and sc.dt_out <= t_end):
            raise InputError(f"`t_end` must be a number >= dt_out = {sc.dt_out!r} (t_bar), got {t_end!r}",
                             "`t_end`", t_end)
        span = float(t_end)
    run = _Runner(sc, rig, span)
    if timesteps is not None:
        plan = dataclasses.replace(plan, timesteps=check_timesteps(timesteps, run.interval))
        _check_ladder_steps(plan, span / run.physical.time_scale, span)
    if rtols is not None:
        plan = dataclasses.replace(plan, rtols=check_rtols(rtols))
    say = progress or (lambda line: None)
    if not plan.integrators and not plan.methods and not (sttt and sc.orbit is not None):
        raise InputError("no column to study: `integrators` and `methods` are both empty (and no STTT column: "
                         "the scenario has no periodic orbit)", "`integrators`", integrators)

    columns: list[_Column] = []
    skipped: dict = {}
    ladder = plan.timesteps or tuple(run.interval / k for k in default_ladder(run.interval))
    for name in plan.integrators:
        columns.append(_Column(f"mujoco {name}", "mujoco", name, list(ladder), adaptive=plan.timesteps is None))
    for name in plan.methods:
        rt = plan.rtols or tuple(r for r in DEFAULT_RTOLS if name != "Radau" or r >= RADAU_TIGHTEST)
        columns.append(_Column(f"scipy {name}", "scipy", name, list(rt)))
    extra = OPTIONAL_ENGINES[rig]
    if not pinocchio:
        pass
    elif extra in ENGINES:
        columns.append(_Column(extra, "pinocchio", extra, list(plan.rtols or DEFAULT_RTOLS)))
    else:
        skipped[extra] = f"engine `{extra}` is not in this build's registry"
    if sttt and sc.orbit is not None:
        columns.append(_Column("sttt", "sttt", "sttt", [1, 2]))
    elif sttt:
        skipped["sttt"] = "the scenario starts from a state, not a periodic orbit: the STTT series describes " \
                          "periodic orbits only"

    say(f"reference: scipy DOP853, rtol {REFERENCE_RTOL:g}, {rig} inertias, {span:g} t_bar")
    ref = run.scipy("DOP853", REFERENCE_RTOL, 1e-12)
    reference = {"engine": "scipy", "method": "DOP853", "rtol": REFERENCE_RTOL, "atol": 1e-12, "inertia": rig,
                 "start": "the exact periodic orbit" if sc.orbit is not None and sc.orbit.start == "exact"
                 else ("the STTT orbit's state" if sc.orbit is not None else "the scenario's state"),
                 "nfev": ref.meta.get("nfev"), "wall_s": ref.meta.get("wall_s")}
    check = run.scipy("DOP853", 10 * REFERENCE_RTOL, 1e-12)
    reference["own_error_x1"], reference["own_error_state"] = _errors(check, ref)
    reference["own_error_how"] = f"against the same at rtol {10 * REFERENCE_RTOL:g} (an upper bound)"
    floor = max(FIT_FLOOR, FLOOR_FACTOR * reference["own_error_x1"])
    reference["fit_floor"] = floor
    # an error below tol measured against a reference whose own error is above it establishes nothing
    reference["within_tol"] = bool(reference["own_error_state"] <= plan.tol)
    if not reference["within_tol"]:
        warnings.warn(f"the reference's own error (max state error {reference['own_error_state']:.3g}, "
                      f"{reference['own_error_how']}) is above tol = {plan.tol:g}: no step can be shown to meet tol "
                      f"against it; the steps reported as meeting tol are not established (a looser --tol, or a "
                      f"shorter --t-end, where the motion stays resolvable)", AccuracyWarning, stacklevel=2)
    trajs = {"reference (scipy DOP853 1e-12)": ref}

    def one(col: _Column, rung) -> tuple[dict | None, Trajectory | None]:
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            if col.family == "mujoco":
                traj = run.mujoco(col.method, rung)
            elif col.family == "scipy":
                traj = run.scipy(col.method, rung)
            elif col.family == "pinocchio":
                traj = run.scipy("DOP853", rung, engine=col.method)
            else:
                traj = run.sttt(rung)
        except EngineUnavailable:
            raise
        except InputError:
            raise
        except (EngineError, ValueError, ArithmeticError) as exc:  # a rung that diverges (an overflow of the
            # wall's x^(2n-1) at a loose rtol) or that the engine refuses: a failed row, the column goes on
            text = " ".join(str(exc).split())
            if isinstance(exc, ArithmeticError):
                text = f"numeric failure ({type(exc).__name__}: {text})"
            return {"status": "failed", "message": text}, None
        cpu = time.thread_time() - c0  # every run is on this thread: its CPU time, whatever the load
        wall = float(traj.meta.get("wall_s", time.perf_counter() - t0))
        return {"status": "ok", "wall": wall, "cpu": cpu}, traj

    def measure(col: _Column, rung) -> bool:
        """Run one rung in the first pass and record its row; False: the column cannot run here."""
        try:
            res, traj = one(col, rung)
        except EngineUnavailable as exc:
            skipped[col.label] = " ".join(str(exc).split())
            return False
        row = _row(col, rung, res, traj, ref, run, span)
        col.rows.append(row)
        col.rungs.append(rung)
        say(f"{col.label} {_rung_text(col, rung)}: " + (
            f"max |dx1| {row['err_x1']:.3g}, state {row['err_state']:.3g}, {row['walls'][0]:.3g} s"
            if row["status"] == "ok" else row["message"]))
        if traj is not None:
            trajs[f"{col.label} {_rung_text(col, rung)}"] = traj
        return True

    for rep in range(plan.repeats):
        for col in columns:
            if col.label in skipped:
                continue
            if rep == 0:
                rungs = list(col.rungs)
                col.rungs = []
                for rung in rungs:
                    if col.family == "mujoco":
                        k = round(run.interval / rung)
                        nsteps = k * round(span / sc.dt_out)
                        if col.adaptive and nsteps > MAX_RUN_STEPS and col.rows:
                            break
                    if not measure(col, rung):
                        break
                    if col.adaptive and _stalled(col, floor):
                        break
                if col.family == "mujoco" and col.label not in skipped:
                    _refine(col, run.interval, plan.tol, lambda rung, col=col: measure(col, rung))
            else:
                for row, rung in zip(col.rows, col.rungs):
                    if row["status"] != "ok":
                        continue
                    res, _traj = one(col, rung)
                    if res["status"] == "ok":
                        row["walls"].append(res["wall"])
                        row["cpus"].append(res["cpu"])
    rows = []
    orders, at_tol = {}, {}
    for col in columns:
        if col.label in skipped:
            continue
        for row in col.rows:
            walls, cpus = row.pop("walls", []), row.pop("cpus", [])
            if walls:
                row["wall_min"] = min(walls) / span
                row["wall_median"] = statistics.median(walls) / span
                row["cpu_min"] = min(cpus) / span
                row["cpu_median"] = statistics.median(cpus) / span
                row["repeats"] = len(walls)
            rows.append(row)
        orders[col.label] = _orders(col, floor)
        hit = _at_tol(col, plan.tol, orders[col.label])
        if hit is not None:
            at_tol[col.label] = hit
    measured = [v["cost_s_per_tbar"] for v in at_tol.values() if v["measured"]]
    cheapest = min(measured) if measured else None
    for v in at_tol.values():
        v["cost_relative"] = v["cost_s_per_tbar"] / cheapest if cheapest else None
    if cheapest:
        best = min((k for k, v in at_tol.items() if v["measured"]), key=lambda k: at_tol[k]["cost_s_per_tbar"])
        for v in at_tol.values():
            v["cheapest"] = best
    # the trajectories side by side: the reference, then each column at its tol rung (else its finest)
    side = {"reference (scipy DOP853 1e-12)": ref}
    for col in columns:
        names = [k for k in trajs if k.startswith(col.label + " ")]
        if not names:
            continue
        hit = at_tol.get(col.label)
        pick = names[-1]
        if hit and hit["measured"]:
            key = {"mujoco": "timestep_s", "sttt": "order"}.get(col.family, "rtol")
            pick = f"{col.label} {_rung_text(col, hit[key])}"
        side[pick] = trajs[pick]
    return PrecisionResult(scenario=sc.name, rig=rig, t_end=span, dt_out=sc.dt_out, interval_s=run.interval,
                           tol=plan.tol, repeats=plan.repeats, reference=reference, rows=rows, orders=orders,
                           at_tol=at_tol, skipped=skipped, wall_s=time.perf_counter() - start, trajectories=side)


def _refine(col: _Column, interval: float, tol: float, measure) -> None:
    """Between the coarsest rung that meets ``tol`` (k steps per output interval) and the next
    coarser one that does not (k' < k), bisect on the integer divisors k' < j < k, so that the
    largest divisor step meeting ``tol`` is measured, not only the ladder's rung (the error taken
    as monotone in the step between the two). Rows stay ordered coarsest first."""
    def k_of(rung):
        return round(interval / rung)

    def meets(row):
        return row["status"] == "ok" and row["err_state"] <= tol

    pairs = sorted(zip(col.rungs, col.rows), key=lambda p: -p[0])
    good = [i for i, (_r, row) in enumerate(pairs) if meets(row)]
    if not good or good[0] == 0:
        return
    lo, hi = k_of(pairs[good[0] - 1][0]), k_of(pairs[good[0]][0])  # lo fails, hi meets
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if not measure(interval / mid):
            return
        if meets(col.rows[-1]):
            hi = mid
        else:
            lo = mid
    pairs = sorted(zip(col.rungs, col.rows), key=lambda p: -p[0])
    col.rungs[:] = [p[0] for p in pairs]
    col.rows[:] = [p[1] for p in pairs]


def _rung_text(col: _Column, rung) -> str:
    if col.family == "mujoco":
        return f"h={rung * 1e3:.4g}ms"
    if col.family == "sttt":
        return f"order {rung}"
    return f"rtol={rung:.0e}"


def _stalled(col: _Column, floor: float) -> bool:
    """Round-off (or the reference's own error) shows: the last rung's error fell by less than
    ROUNDOFF_FLOOR while below the fit's floor."""
    ok = [r for r in col.rows if r["status"] == "ok"]
    if len(ok) < 2:
        return False
    a, b = ok[-2]["err_x1"], ok[-1]["err_x1"]
    return b < floor and b > a / ROUNDOFF_FLOOR


def _row(col: _Column, rung, res: dict, traj, ref, run: _Runner, span: float) -> dict:
    row = {"column": col.label, "family": col.family, "method": col.method, "timestep_s": None, "h_bar": None,
           "steps_per_sample": None, "rtol": None, "order": None, "steps": None, "force_evals": None,
           "err_x1": None, "err_state": None, "status": res["status"], "message": res.get("message", "")}
    if col.family == "mujoco":
        k = round(run.interval / rung)
        row.update(timestep_s=float(rung), h_bar=float(rung * run.physical.time_scale), steps_per_sample=k)
    elif col.family == "sttt":
        row["order"] = int(rung)
    else:
        row["rtol"] = float(rung)
    if traj is None:
        row["walls"], row["cpus"] = [], []
        return row
    try:
        row["err_x1"], row["err_state"] = _errors(traj, ref)
    except EngineError as exc:
        row.update(status="failed", message=str(exc), walls=[], cpus=[])
        return row
    if col.family == "mujoco":
        steps = int(traj.meta.get("steps", row["steps_per_sample"] * round(span / run.sc.dt_out)))
        row.update(steps=steps, force_evals=steps * FORCE_CALLS[col.method], passive=traj.meta.get("passive"),
                   integrator=traj.meta.get("integrator"))
        if row["integrator"] not in (None, col.method):
            raise EngineError(f"asked MuJoCo for {col.method}, its run states {row['integrator']}")
    elif col.family in ("scipy", "pinocchio"):
        nfev = traj.meta.get("nfev")
        row.update(force_evals=int(nfev) if nfev is not None else None)
    row["walls"], row["cpus"] = [res["wall"]], [res["cpu"]]
    return row

