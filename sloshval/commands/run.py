"""`sloshval run SCENARIO`: run engines on a scenario, write their trajectories, compare them."""

from __future__ import annotations

import argparse
import itertools
import math
import sys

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
from sloshval.commands._run_report import (
    Ticker,
    angle_warnings,
    cost_warning,
    model_lines,
    model_summary,
    ran,
    ran_line,
)
from sloshval.core import atomic
from sloshval.core.errors import EngineError, EngineUnavailable
from sloshval.core.options import ENGINE_NAMES, check_engine_name
from sloshval.engines.registry import plan_run, run_engine
from sloshval.inputs.excitation.python import python_peaks
from sloshval.inputs.scenario import load_scenario
from sloshval.inputs.shake_table import TABLE_ENGINES, refuse_engine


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
    p.add_argument("--out", metavar="DIR", help="write DIR/<engine>.csv (other files of DIR are left alone)")
    p.add_argument("--rrd", metavar="FILE", help="write a rerun recording of all engines side by side (FILE must end "
                                                 "in .rrd, its folder must exist)")
    p.add_argument("--tolerance", type=_tolerance, default=DEFAULT_TOLERANCE, metavar="DX",
                   help=f"warn when two engines of the same equations ({', '.join(SAME_MODEL)}) differ by more than "
                        f"DX in x1 or x2 (default {DEFAULT_TOLERANCE:g}, a thousandth of the wall distance)")
    p.add_argument("--strict", action="store_true",
                   help="treat such a disagreement as an error: exit status 1, nothing written")
    _common.add_force_option(p)
    add_allow_python_option(p)
    add_json_option(p)
    p.set_defaults(func=handle)


def output_names(engine: str, mounting: str = "rods") -> list[str]:
    """The files ``run --out`` writes for ``engine``: its trajectory, and for the liquid engine its SI record (CSV,
    and the same table in Parquet) and its free-surface profile (Parquet, one row per output time and cell); for a
    pendulum engine on a shake table (``mounting = "shake-table"``) its SI record beside the trajectory
    (``<engine>.table.csv``: X, its rates, the pendulum's angle and rates, the liquid's force on the tank)."""
    if engine == "shallow-water":
        return [f"{engine}.csv", f"{engine}.liquid.csv", f"{engine}.liquid.parquet", f"{engine}.surface.parquet"]
    if mounting == "shake-table" and engine in TABLE_ENGINES:
        return [f"{engine}.csv", f"{engine}.table.csv"]
    return [f"{engine}.csv"]


def _table_summary(tr) -> dict:
    """A pendulum engine's own numbers on a shake table (SI)."""
    c = tr.meta["shake_table"].columns
    return {"max_abs_force_N": float(np.max(np.abs(c["force"]))), "max_abs_X_m": float(np.max(np.abs(c["X"]))),
            "max_abs_theta_rad": float(np.max(np.abs(c["theta"])))}


def _liquid_summary(tr) -> dict:
    """The liquid engine's own numbers (SI): what a reader of the run checks first."""
    rec = tr.meta["liquid"]
    c = rec.columns
    mass = c["mass"]
    return {
        "mounting": rec.info["mounting"], "cells": rec.info["settings"]["cells"], "steps": rec.info["steps"],
        "max_courant": rec.info["max_cfl"], "max_abs_force_N": float(np.max(np.abs(c["force_peak"]))),
        "max_abs_X_m": float(np.max(np.abs(c["X"]))),
        "max_eta_left_m": float(np.max(np.abs(c["eta_left"]))),
        "max_eta_right_m": float(np.max(np.abs(c["eta_right"]))),
        "mass_drift": float(np.max(np.abs(mass - mass[0])) / mass[0]),
    }


def _summary(trajs: dict) -> dict:
    engines = {}
    for name, tr in trajs.items():
        engines[name] = {
            "samples": len(tr),
            "max_abs_x1": float(np.max(np.abs(tr.x[:, 0]))),
            "max_abs_x2": float(np.max(np.abs(tr.x[:, 1]))),
            "wall_s": float(tr.meta.get("wall_s", math.nan)),
        }
        if "liquid" in tr.meta:
            engines[name]["liquid"] = _liquid_summary(tr)
        if "shake_table" in tr.meta:
            engines[name]["shake_table"] = _table_summary(tr)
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
    if args.rrd is not None:
        _common.check_rrd("--rrd", args.rrd, force=args.force)
    scenario = with_run_options(load_scenario(args.scenario, allow_python=args.allow_python), args)
    if args.excitation is not None:
        try:
            scenario = scenario.with_excitation(args.excitation, allow_python=args.allow_python)
        except ValueError as exc:
            raise CommandError(f"--excitation: {exc}") from None
    mounting = scenario.liquid.mounting if scenario.liquid is not None else "rods"
    names = list(args.engines) if args.engines else list(scenario.engines)
    for name in names:
        check_engine_name(name)
    if len(set(names)) != len(names):
        raise CommandError(f"--engine lists a name twice: {names!r}")
    if mounting == "shake-table":
        for name in names:  # before anything is computed
            try:
                refuse_engine(name)
            except ValueError as exc:
                raise CommandError(f"scenario {scenario.name!r}: {exc}") from None
    if args.out is not None:
        atomic.check_folder("--out", args.out, [name for e in names for name in output_names(e, mounting)],
                            force=args.force)
    if args.rrd is not None:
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
            with Ticker(label, (plans[name] or {}).get("seconds"), tty):
                trajs[name] = run_engine(name, scenario)
        except (EngineError, EngineUnavailable, ValueError, ArithmeticError) as exc:
            text = " ".join(str(exc).split())
            if isinstance(exc, ArithmeticError):
                text = _common.numeric_failure(exc)
            if "`python.target`" not in text:  # a user's function behind a failed run is named in its message
                text += "".join(f"; the excitation `python.target` {target!r} returned forces up to |f| = {peak:.3g}"
                                for target, peak in python_peaks(scenario.excitation))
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
    if args.out is not None:
        with atomic.OutputFolder(args.out, option="--out", force=args.force) as out:
            for name, tr in trajs.items():
                written.append(out.write_text(f"{name}.csv", tr.to_csv()))
                record = tr.meta.get("liquid")
                if record is not None:
                    written.append(out.write_text(f"{name}.liquid.csv", record.to_csv()))
                    written.append(out.write_bytes(f"{name}.liquid.parquet", record.to_parquet()))
                    written.append(out.write_bytes(f"{name}.surface.parquet", record.surface_parquet()))
                table = tr.meta.get("shake_table")
                if table is not None:
                    written.append(out.write_text(f"{name}.table.csv", table.to_csv()))
    if args.rrd is not None:
        record_run(args.rrd, scenario, trajs, option="--rrd", force=args.force)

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
    for name, row in result["engines"].items():
        if "liquid" in row:
            q = row["liquid"]
            lines.append(f"{name}: {q['mounting']}, {q['cells']} cells, {q['steps']} steps (Courant <= "
                         f"{q['max_courant']:.3f}); max |force| on the tank {q['max_abs_force_N']:.4g} N, max |X| "
                         f"{q['max_abs_X_m']:.4g} m, max |eta| at the walls {q['max_eta_left_m']:.4g} / "
                         f"{q['max_eta_right_m']:.4g} m, mass drift {q['mass_drift']:.1e}")
        if "shake_table" in row:
            q = row["shake_table"]
            lines.append(f"{name}: shake table, max |force| on the tank {q['max_abs_force_N']:.4g} N, max |X| "
                         f"{q['max_abs_X_m']:.4g} m, max |theta| {q['max_abs_theta_rad']:.4g} rad")
    for pair, row in result["pairs"].items():
        lines.append(f"{pair:<26} max |dx| {row['max_abs']:.3e}   rms {row['rms']:.3e}")
    for path in written:
        lines.append(f"wrote {path}")
    if args.rrd:
        lines.append(f"wrote {args.rrd}")
    emit(args, result, "\n".join(lines))
    return 0
