"""What `sloshval run` says about its runs: the cost announced before a long one (``cost_warning``), the
progress while one runs (``Ticker``), what each ran (``ran``, ``ran_line``), the model solved
(``model_summary``, ``model_lines``) and the angles that leave the model's range (``angle_warnings``)."""

from __future__ import annotations

import math
import shlex
import sys
import threading
import time

import numpy as np

from sloshval.inputs.limits import MAX_STEPS

__all__ = ["COST_WARNING_S", "PROGRESS_AFTER_S", "PROGRESS_LOG_AFTER_S", "PROGRESS_EVERY_S", "Ticker", "cost_warning",
           "ran", "ran_line", "SMALL_ANGLE", "PHYSICAL_ANGLE", "angle_warnings", "model_summary", "model_lines"]


#: a run estimated to take longer than this [s] is announced before it starts, with a faster choice
COST_WARNING_S = 60.0
#: progress on stderr once a run has taken this long [s] on a terminal (the line then redrawn every second), and
#: off a terminal (a log: a line at PROGRESS_LOG_AFTER_S, then every PROGRESS_EVERY_S)
PROGRESS_AFTER_S = 3.0
PROGRESS_LOG_AFTER_S = 10.0
PROGRESS_EVERY_S = 30.0


class Ticker:
    """Progress of one engine's run on stderr, for a run longer than ``PROGRESS_AFTER_S``: the elapsed
    time against the estimate (``plan_run``) where there is one. A thread of its own: the engine is not
    asked to report."""

    def __init__(self, label: str, estimate: float | None, tty: bool):
        self.label, self.estimate, self.tty = label, estimate, tty
        self.stop = threading.Event()
        self.shown = False

    def _line(self, elapsed: float) -> str:
        about = f" of about {_duration(self.estimate)} estimated" if self.estimate else ""
        return f"sloshval run: running {self.label}: {elapsed:.0f} s{about}"

    def _loop(self) -> None:
        start = time.perf_counter()
        if self.stop.wait(PROGRESS_AFTER_S if self.tty else PROGRESS_LOG_AFTER_S):
            return
        while True:
            text = self._line(time.perf_counter() - start)
            sys.stderr.write(f"\r{text:<78}" if self.tty else text + "\n")
            sys.stderr.flush()
            self.shown = True
            if self.stop.wait(1.0 if self.tty else PROGRESS_EVERY_S):
                return

    def __enter__(self):
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join()
        if self.shown and self.tty:
            sys.stderr.write("\n")
            sys.stderr.flush()
        return False


def _duration(seconds: float) -> str:
    if seconds < 1:
        return f"{seconds:.1g} s"
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def _count(steps: int) -> str:
    return f"{steps:,}" if steps < 1e6 else f"{steps:.3g}"


def cost_warning(plan: dict | None) -> str | None:
    """The warning printed before a MuJoCo run estimated (``plan_run``) to take more than ``COST_WARNING_S``:
    the integrator, timestep and steps it will take, and the timesteps that would meet its tolerance (with
    its own integrator and with RK4), each with its cost. None for a run that is not that long."""
    if plan is None or not plan["seconds"] > COST_WARNING_S:
        return None
    rule = "the wall rule's" if plan["timestep_rule"] == "wall" else "the given"
    text = (f"engine `{plan['engine']}` will take at least {_duration(plan['seconds'])}: {plan['integrator']} at "
            f"{rule} timestep {plan['timestep']:.3g} s, {plan['steps_per_sample']} steps per output sample, "
            f"{_count(plan['steps'])} steps (about {plan['seconds'] / plan['steps'] * 1e6:.2g} us each)")
    faster = []
    for name, alt in (plan.get("for_tol") or {}).items():
        over = f", more than the {MAX_STEPS:.3g} a run may take" if alt["steps"] > MAX_STEPS else ""
        faster.append(f"{name} at {alt['timestep']:.3g} s ({_count(alt['steps'])} steps, about "
                      f"{_duration(alt['seconds'])}{over})")
    if faster:
        text += (f"; the timestep for its tolerance {plan['tol']:g} (max state error, paper coordinates) is about "
                 + ", ".join(faster))
        if "RK4" in plan["for_tol"] and plan["integrator"] != "RK4":
            text += ": --integrator RK4 is the fast way"
    if plan["timestep_rule"] == "wall" and plan.get("rule_error", 0.0) > (plan["tol"] or math.inf):
        text += (f"; {plan['integrator']}'s rule was fitted to an error of {plan['rule_error']:g}, above the "
                 f"tolerance: when its own check finds the error above the tolerance, it runs again at a smaller "
                 f"step (up to twice), each time at a higher cost than the estimate")
    return text + " (--timestep sets a step)"


def ran(name: str, traj) -> dict:
    """What a run ran, from its trajectory's meta: the engine, its integrator (MuJoCo) or method (solve_ivp,
    series), the timestep [s] and how it was chosen, steps per output sample and in all, the run's own error
    estimate where it made one, and the wall time [s]."""
    meta = traj.meta
    row = {"engine": name, "wall_s": float(meta.get("wall_s", math.nan))}
    if "integrator" in meta:
        row.update(integrator=meta["integrator"], timestep=meta["timestep"], timestep_rule=meta.get("timestep_rule"),
                   steps_per_sample=meta["steps_per_sample"], steps=meta.get("steps"), passive=meta.get("passive"),
                   error_estimate=meta.get("error_estimate"), tol=meta.get("tol"),
                   reruns=int(meta.get("timestep_reruns", 0)))
    elif "riemann" in meta:  # the liquid engine: finite volumes on an adaptive step held to a Courant number
        row.update(integrator="PyClaw finite volumes", riemann=meta["riemann"], limiter=meta.get("limiter"),
                   cells=meta.get("cells"), cfl=meta.get("cfl"), max_cfl=meta.get("max_cfl"), steps=meta.get("steps"),
                   timestep="adaptive")
    elif "method" in meta:
        row.update(integrator=meta["method"], rtol=meta.get("rtol"), atol=meta.get("atol"),
                   evaluations=meta.get("nfev"), timestep="adaptive")
    else:
        row.update(integrator="series")
    return row


def ran_line(row: dict) -> str:
    """One line of ``ran``'s row."""
    head = f"{row['engine']}: "
    if row.get("steps_per_sample") is not None:
        rule = {"wall": "the wall rule", "given": "given"}.get(row.get("timestep_rule"), row.get("timestep_rule"))
        if row.get("reruns"):
            rule += (f"; run {row['reruns'] + 1} times, at the step its own error check asked for after the first"
                     if row["reruns"] > 1 else "; run again at the step its own error check asked for")
        text = (f"{row['integrator']} at {row['timestep']:.3g} s ({rule}), {row['steps_per_sample']} steps per output "
                f"sample, {row['steps']} steps")
        if row.get("error_estimate") is not None:
            text += f", error estimate {row['error_estimate']:.2g} (tol {row['tol']:g})"
    elif row["integrator"] == "PyClaw finite volumes":
        text = (f"PyClaw finite volumes ({row['riemann']} solver, limiter {row['limiter']}), {row['cells']} cells, "
                f"adaptive step at Courant {row['cfl']:g} (largest {row['max_cfl']:.3g}), {row['steps']} steps")
    elif row["integrator"] == "series":
        text = "the STTT series (evaluated, not integrated)"
    else:
        text = (f"{row['integrator']} (adaptive step) rtol {row['rtol']:g} atol {row['atol']:g}, "
                f"{row['evaluations']} evaluations")
    return f"{head}{text}, {row['wall_s']:.3g} s"


#: |angle| [rad] beyond which a run leaves the small-angle range: sin a departs from a by 1 % at 0.245 rad
#: ((a - sin a)/a ~ a^2/6); there the linearised eq. (14) (scipy-eq14, the STTT series) no longer holds, and a
#: tank's pendulum, the equivalent of its first LINEAR sloshing mode, no longer stands for the liquid (the full
#: equations and the rigs stay exact for the mechanism itself)
SMALL_ANGLE = 0.25
#: |angle| [rad] beyond which a run leaves the physical range: the pendulum above the horizontal (a liquid's
#: surface past vertical, where no pendulum represents it) or the rods lying flat (the tank at the height of
#: their pivots: the rig of Fig. 2 cannot get there)
PHYSICAL_ANGLE = math.pi / 2


def angle_warnings(trajs: dict, scenario) -> list[str]:
    """Warnings for the pendulum angle theta = x1 theta0 and the rod angle phi = x2 theta0 of the runs
    beyond ``SMALL_ANGLE`` or ``PHYSICAL_ANGLE``: the largest over the engines, with the engine that reached it."""
    theta0 = scenario.params.theta0
    out = []
    for comp, what, sym in ((0, "pendulum angle", "theta"), (1, "rod angle", "phi")):
        name, peak = max(((n, float(np.max(np.abs(tr.x[:, comp])))) for n, tr in trajs.items()), key=lambda kv: kv[1])
        angle = peak * theta0
        reached = f"{what} {sym} reached {angle:.3g} rad ({math.degrees(angle):.0f} deg, {name})"
        if angle > PHYSICAL_ANGLE:
            out.append(f"{reached}: beyond the physical range |{sym}| <= pi/2 (the pendulum above the horizontal, or "
                       f"the rods lying flat): the model stands for no tank there")
        elif angle > SMALL_ANGLE:
            out.append(f"{reached}: beyond the small-angle range |{sym}| <= {SMALL_ANGLE:g} rad (sin departs from the "
                       f"angle by 1 %): the linearised eq. (14) does not hold there"
                       + (", nor does the tank's pendulum (a linear sloshing mode) stand for the liquid"
                          if scenario.tank is not None else ""))
    return out


def model_summary(scenario, path: str) -> dict:
    """The model a run solves: the dimensionless set (lam, mu, nu, beta, n, ...), and for a scenario built from
    a tank the pendulum it gave (m [kg], l [m], theta0 [rad]); with the two command lines that pass the set on
    to ``sloshval modes``."""
    p = scenario.params
    out = {"params": p.as_dict(),
           "modes_command": f"sloshval modes {shlex.quote(path)}",
           "modes_options": f"sloshval modes --lam {p.lam:.6g} --mu {p.mu:.6g} --nu {p.nu:.6g}"}
    if scenario.tank is not None:
        model = scenario.tank["model"]
        out["tank"] = {"shape": model["shape"], "m": model["m"], "l": model["l"], "theta0": model["theta0"],
                       "m_liquid": model["m_liquid"], "omega1": model["omega1"]}
    return out


def model_lines(model: dict) -> list[str]:
    p = model["params"]
    lines = []
    if "tank" in model:
        t = model["tank"]
        lines.append(f"tank ({t['shape']}): pendulum m = {t['m']:.6g} kg, l = {t['l']:.6g} m, theta0 = "
                     f"{t['theta0']:.6g} rad (of m_liquid {t['m_liquid']:.6g} kg, omega1 {t['omega1']:.6g} rad/s)")
    lines.append(f"model: lam = {p['lam']:.6g}, mu = {p['mu']:.6g}, nu = {p['nu']:.6g}, beta = {p['beta']:g}, "
                 f"n = {p['n']}, delta1 = {p['delta1']:g}, delta2 = {p['delta2']:g}, theta0 = {p['theta0']:.6g}")
    if "tank" in model:
        lines.append(f"its linear modes: {model['modes_command']}  (or: {model['modes_options']})")
    return lines
