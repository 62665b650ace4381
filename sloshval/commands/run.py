"""`sloshval run SCENARIO`: run engines on a scenario, write their trajectories, compare them."""

from __future__ import annotations

import argparse
import itertools
import math
import shlex
import sys
import threading
import time

import numpy as np

from sloshval.commands import _common
from sloshval.commands._common import (
    CommandError,
    add_allow_python_option,
    add_integrator_options,
    add_json_option,
    emit,
    with_run_options,
)
from sloshval.core import atomic
from sloshval.core.errors import EngineError, EngineUnavailable
from sloshval.core.options import ENGINE_NAMES, check_engine_name
from sloshval.engines.registry import plan_run, run_engine
from sloshval.inputs.limits import MAX_STEPS
from sloshval.inputs.scenario import load_scenario


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run", help="run engines on a scenario file",
        description="Run the chosen engines on a scenario (TOML), write DIR/<engine>.csv (t,x1,x2,v1,v2 at "
                    "t_bar = k dt_out) and compare the engines pairwise. All engines are computed before "
                    "anything is written: on an error no output file is left behind, and the files of one run "
                    "appear together (written beside DIR, then moved in). Relative paths on the command line are "
                    "relative to the current folder; those inside the scenario (table.path, a file python.target) "
                    "to the scenario file's folder.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML, schema in docs/design.md)")
    p.add_argument("--engine", action="append", metavar="NAME", dest="engines",
                   help=f"engine to run, may be repeated ({', '.join(ENGINE_NAMES)}); default: the scenario's")
    p.add_argument("--excitation", metavar="SPEC",
                   help="replace the scenario's excitation, e.g. 'harmonic(axis=x, amplitude=0.07, omega=1.3) "
                        "+ sawtooth(axis=x, p0=0.07, a=2.5)' (see `sloshval excitations`)")
    add_integrator_options(p)
    p.add_argument("--out", metavar="DIR", help="write DIR/<engine>.csv")
    p.add_argument("--rrd", metavar="FILE", help="write a rerun recording of all engines side by side (FILE must end "
                                                 "in .rrd, its folder must exist)")
    p.add_argument("--tolerance", type=_tolerance, default=DEFAULT_TOLERANCE, metavar="DX",
                   help=f"warn when two engines of the same equations ({', '.join(SAME_MODEL)}) differ by more than "
                        f"DX in x1 or x2 (default {DEFAULT_TOLERANCE:g}, a thousandth of the wall distance)")
    p.add_argument("--strict", action="store_true",
                   help="treat such a disagreement as an error: exit status 1, nothing written")
    add_allow_python_option(p)
    add_json_option(p)
    p.set_defaults(func=handle)


#: a run estimated to take longer than this [s] is announced before it starts, with a faster choice
COST_WARNING_S = 60.0
#: progress on stderr once a run has taken this long [s] on a terminal (the line then redrawn every second), and
#: off a terminal (a log: a line at PROGRESS_LOG_AFTER_S, then every PROGRESS_EVERY_S)
PROGRESS_AFTER_S = 3.0
PROGRESS_LOG_AFTER_S = 10.0
PROGRESS_EVERY_S = 30.0


class _Ticker:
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


def _summary(trajs: dict) -> dict:
    engines = {}
    for name, tr in trajs.items():
        engines[name] = {
            "samples": len(tr),
            "max_abs_x1": float(np.max(np.abs(tr.x[:, 0]))),
            "max_abs_x2": float(np.max(np.abs(tr.x[:, 1]))),
            "wall_s": float(tr.meta.get("wall_s", math.nan)),
        }
    pairs = {}
    for a, b in itertools.combinations(trajs, 2):
        # positions x1, x2 on the common output grid
        pairs[f"{a}|{b}"] = {
            "max_abs": float(np.max(trajs[a].max_error(trajs[b]))),
            "rms": float(np.sqrt(np.mean(trajs[a].rms_error(trajs[b]) ** 2))),
        }
    return {"engines": engines, "pairs": pairs}


#: the engines that solve the same equations (the full geometric model, eqs. 8-9): held to --tolerance
SAME_MODEL = ("scipy", "mujoco", "mujoco-tree", "pinocchio", "pinocchio-tree")
#: max |x1|, |x2| difference allowed between two engines of SAME_MODEL (paper coordinates: the wall at
#: |x1| = 1). At their defaults they agree far closer: the MuJoCo rigs' default timesteps err by at
#: most 2.3e-4 against scipy at rtol 1e-12 over 60 t_bar for n <= 12, and the rigs' small rod and bob
#: inertias (1e-8 of the masses) move x by less than 1e-4. A difference above 1e-3 means one engine
#: is wrong for this run (a timestep too coarse for the wall, most often): it is never a rounding matter.
DEFAULT_TOLERANCE = 1e-3


def _tolerance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--tolerance must be a finite number > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"--tolerance must be a finite number > 0, got {text!r}")
    return value


def disagreements(pairs: dict, tolerance: float) -> list[dict]:
    """The judged pairs (both engines in SAME_MODEL) whose max |dx| exceeds ``tolerance``."""
    out = []
    for pair, row in pairs.items():
        a, b = pair.split("|")
        if a in SAME_MODEL and b in SAME_MODEL and not row["max_abs"] <= tolerance:
            out.append({"pair": pair, "max_abs": row["max_abs"], "tolerance": tolerance})
    return out


def handle(args) -> int:
    # every output target is checked before anything is computed
    if args.rrd:
        _common.check_rrd("--rrd", args.rrd)
    scenario = with_run_options(load_scenario(args.scenario, allow_python=args.allow_python), args)
    if args.excitation is not None:
        try:
            scenario = scenario.with_excitation(args.excitation, allow_python=args.allow_python)
        except ValueError as exc:
            raise CommandError(f"--excitation: {exc}") from None
    names = list(args.engines) if args.engines else list(scenario.engines)
    for name in names:
        check_engine_name(name)
    if len(set(names)) != len(names):
        raise CommandError(f"--engine lists a name twice: {names!r}")
    if args.out:
        atomic.check_folder("--out", args.out, [f"{name}.csv" for name in names])
    if args.rrd:
        try:  # fail before the long computation, not after it
            from sloshval.viz.recording import record_run  # noqa: PLC0415  (defers rerun, pyarrow: sloshval.viz.recording loads it)
        except ImportError as exc:
            raise CommandError(f"--rrd needs the viz package (rerun): {exc}") from None

    tty = sys.stderr.isatty()
    plans = {}
    for name in names:  # every long run is announced before the first one starts
        try:
            plans[name] = plan_run(name, scenario)
        except (EngineError, EngineUnavailable, ValueError, ArithmeticError):
            plans[name] = None  # the run itself reports what is wrong
        text = cost_warning(plans[name])
        if text is not None:
            print(f"sloshval run: warning: {text}", file=sys.stderr, flush=True)
    trajs = {}
    for i, name in enumerate(names):
        label = f"{name} ({i + 1}/{len(names)})" if len(names) > 1 else name
        try:
            with _Ticker(label, (plans[name] or {}).get("seconds"), tty):
                trajs[name] = run_engine(name, scenario)
        except (EngineError, EngineUnavailable, ValueError, ArithmeticError) as exc:
            text = " ".join(str(exc).split())
            if isinstance(exc, ArithmeticError):
                text = _common.numeric_failure(exc)
            raise CommandError(f"scenario {scenario.name!r}: engine `{name}`: {text}") from exc

    summary = _summary(trajs)
    angles = angle_warnings(trajs, scenario)
    for text in angles:
        print(f"sloshval run: warning: {text}", file=sys.stderr)
    bad = disagreements(summary["pairs"], args.tolerance)
    for d in bad:
        print(f"sloshval run: warning: engines {d['pair'].replace('|', ' and ')} disagree: max |dx| "
              f"{d['max_abs']:.3g} > tolerance {d['tolerance']:g} (they solve the same equations: one of them is "
              f"wrong for this run; a MuJoCo timestep too coarse for the wall most often)", file=sys.stderr)
    if bad and args.strict:
        return _common.report_error("run", CommandError(
            f"--strict: {len(bad)} engine pair(s) disagree beyond --tolerance {args.tolerance:g} "
            f"({', '.join(d['pair'] for d in bad)}); nothing written", field="--tolerance", value=args.tolerance),
            args.json, status=1)

    written = []
    if args.out:
        owned = [f"{e}.csv" for e in ENGINE_NAMES]
        with atomic.OutputFolder(args.out, owned=owned) as out:
            for name, tr in trajs.items():
                written.append(out.write_text(f"{name}.csv", tr.to_csv()))
    if args.rrd:
        record_run(args.rrd, scenario, trajs)

    model = model_summary(scenario, args.scenario)
    result = {"scenario": scenario.name, "excitation": scenario.excitation.describe(),
              "t_end": scenario.t_end, "dt_out": scenario.dt_out, "model": model,
              "ran": {name: ran(name, tr) for name, tr in trajs.items()}, **summary,
              "tolerance": args.tolerance, "disagreements": bad, "angle_warnings": angles,
              "files": written, "rrd": args.rrd}
    lines = [f"scenario {scenario.name}: t_end={scenario.t_end:g}, dt_out={scenario.dt_out:g}, "
             f"excitation {scenario.excitation.describe()}", *model_lines(model)]
    lines += [ran_line(row) for row in result["ran"].values()]
    w = max([12, *(len(name) for name in result["engines"])])  # pinocchio-tree is 14 wide
    lines.append(f"{'engine':<{w}} {'samples':>8} {'max|x1|':>12} {'max|x2|':>12} {'wall [s]':>9}")
    for name, row in result["engines"].items():
        lines.append(f"{name:<{w}} {row['samples']:>8d} {row['max_abs_x1']:>12.6g} {row['max_abs_x2']:>12.6g} "
                     f"{row['wall_s']:>9.3f}")
    for pair, row in result["pairs"].items():
        lines.append(f"{pair:<26} max |dx| {row['max_abs']:.3e}   rms {row['rms']:.3e}")
    for path in written:
        lines.append(f"wrote {path}")
    if args.rrd:
        lines.append(f"wrote {args.rrd}")
    emit(args, result, "\n".join(lines))
    return 0
