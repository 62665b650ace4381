"""`sloshval precision SCENARIO`: the work-precision study of one scenario (every MuJoCo integrator over
timesteps, the scipy methods over rtols, the STTT series by order), against a stated reference."""

from __future__ import annotations

import sys

from sloshval.commands import _common
from sloshval.commands._common import CommandError, add_json_option, emit
from sloshval.precision import study
from sloshval.precision.output import check_out, write_outputs
from sloshval.precision.plan import (
    COARSEST_STEP,
    DEFAULT_TOL,
    MAX_RUNGS,
    MUJOCO_INTEGRATORS,
    REFERENCE_RTOL,
    SCIPY_COLUMNS,
)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "precision", help="work-precision study: every MuJoCo integrator and scipy method, error against cost",
        description="Runs every MuJoCo integrator over a ladder of timesteps (divisors of the output interval, from "
                    f"about {COARSEST_STEP * 1e3:g} ms down to where round-off shows) and the scipy methods over an "
                    f"rtol ladder (on a periodic-orbit scenario also the STTT series by order), measures each against "
                    f"scipy DOP853 at rtol {REFERENCE_RTOL:g} with the rig's own inertias (max |dx1| and max state "
                    "error) and its cost (wall time per t_bar, min and median over interleaved repeats; steps and "
                    "force evaluations), fits each integrator's convergence order and finds the largest step that "
                    "meets --tol.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    p.add_argument("--rig", default="tree", choices=("tree", "parallelogram"),
                   help="the MuJoCo rig (default tree); the reference gets its inertias")
    p.add_argument("--integrators", default=None, metavar="NAMES",
                   help=f"comma-separated MuJoCo integrators (default all: {','.join(MUJOCO_INTEGRATORS)}); "
                        "'none' for no MuJoCo column")
    p.add_argument("--timesteps", default=None, metavar="H,H,...",
                   help=f"MuJoCo timesteps [s], each dividing the output interval, at most {MAX_RUNGS} "
                        "(default: the adaptive ladder)")
    p.add_argument("--methods", default=None, metavar="NAMES",
                   help=f"comma-separated scipy methods (default all: {','.join(SCIPY_COLUMNS)}); 'none' for none")
    p.add_argument("--rtols", default=None, metavar="R,R,...", help=f"scipy rtol ladder, at most {MAX_RUNGS}")
    p.add_argument("--tol", default=DEFAULT_TOL, type=float, metavar="TOL",
                   help=f"the max state error whose largest step is reported (default {DEFAULT_TOL:g})")
    p.add_argument("--repeats", default=3, type=int, metavar="K", help="interleaved timed passes (default 3)")
    p.add_argument("--t-end", default=None, type=float, metavar="T", help="a shorter span than the scenario's")
    p.add_argument("--no-sttt", action="store_true", help="leave out the STTT column of an orbit scenario")
    p.add_argument("--no-pinocchio", action="store_true", help="leave out the rig's Pinocchio engine column")
    p.add_argument("--out", metavar="DIR", help="write precision.parquet, precision.json and the two diagrams")
    p.add_argument("--rrd", metavar="FILE", help="a rerun recording of the reference and each column at its tol "
                                                 "step, side by side")
    _common.add_force_option(p)
    add_json_option(p)
    p.set_defaults(func=handle)


def _names(option: str, text, allowed=None):
    """The option's list as given; 'none' is the empty list; an empty text is refused (never taken as absent)."""
    if text is None:
        return None
    if not text.replace(",", "").strip():
        what = f"comma-separated names ({', '.join(allowed)}) or 'none' for no such column" if allowed else \
            "comma-separated numbers"
        raise CommandError(f"{option} {text!r} is empty: give {what}, or leave the option out for the default",
                           field=option, value=text)
    return () if allowed and text.strip().lower() == "none" else text


def handle(args) -> int:
    # every output target is checked before anything is computed
    if args.rrd is not None:
        _common.check_rrd("--rrd", args.rrd, force=args.force)
        try:
            from sloshval.viz.recording import record_run  # noqa: PLC0415  (defers rerun: the recording loads it)
        except ImportError as exc:
            raise CommandError(f"--rrd needs the viz package (rerun): {exc}") from None
    if args.out is not None:
        check_out(args.out, force=args.force)
    quiet = args.json or not sys.stderr.isatty()

    def progress(line: str) -> None:
        if not quiet:
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

    integrators = _names("--integrators", args.integrators, MUJOCO_INTEGRATORS)
    methods = _names("--methods", args.methods, SCIPY_COLUMNS)
    _names("--timesteps", args.timesteps)
    _names("--rtols", args.rtols)
    result = study(args.scenario, rig=args.rig,
                   integrators=MUJOCO_INTEGRATORS if integrators is None else integrators,
                   methods=SCIPY_COLUMNS if methods is None else methods, timesteps=args.timesteps,
                   rtols=args.rtols, tol=args.tol, repeats=args.repeats, sttt=not args.no_sttt,
                   pinocchio=not args.no_pinocchio, t_end=args.t_end,
                   progress=progress)
    files = {}
    if args.out is not None:
        files = write_outputs(result, args.out, force=args.force)
    if args.rrd is not None:
        record_run(args.rrd, type("S", (), {"name": f"{result.scenario} (precision)"})(), result.trajectories,
                   option="--rrd", force=args.force)
    summary = {**result.summary(), "files": files, "rrd": args.rrd}
    emit(args, summary, format_text(result, files, args.rrd))
    return 0


def format_text(result, files: dict, rrd) -> str:
    lines = [f"precision study of {result.scenario}: {result.rig} rig, {result.t_end:g} t_bar, output interval "
             f"{result.interval_s * 1e3:.4g} ms, {result.repeats} interleaved repeats, {result.wall_s:.1f} s",
             f"reference: scipy DOP853 rtol {result.reference['rtol']:g}, {result.rig} inertias, from "
             f"{result.reference['start']}", "",
             f"{'column':<22} {'setting':>12} {'max|dx1|':>10} {'max state':>10} {'s/t_bar min':>12} "
             f"{'median':>10} {'cpu med.':>10} {'steps':>9} {'force ev.':>10}"]
    for r in result.rows:
        setting = (f"{r['timestep_s'] * 1e3:.4g} ms" if r["timestep_s"] is not None else
                   f"order {r['order']}" if r["order"] is not None else f"rtol {r['rtol']:.0e}")
        if r["status"] != "ok":
            lines.append(f"{r['column']:<22} {setting:>12}  {r['status']}: {r['message'][:70]}")
            continue
        lines.append(f"{r['column']:<22} {setting:>12} {r['err_x1']:>10.3g} {r['err_state']:>10.3g} "
                     f"{r['wall_min']:>12.3g} {r['wall_median']:>10.3g} {r['cpu_median']:>10.3g} "
                     f"{r['steps'] or '-':>9} {r['force_evals'] or '-':>10}")
    lines += ["", "fitted orders (least squares of log error on log step, over the stretch named):"]
    for label, o in result.orders.items():
        if not o:
            continue
        if o.get("order") is None:
            lines.append(f"  {label}: none ({o.get('why')})")
            continue
        slopes = ", ".join("-" if s is None else f"{s:.2f}" for s in o["local_slopes"])
        lines.append(f"  {label}: {o['order']:.2f} in {o['in']} over {o['stretch'][0]:.3g}..{o['stretch'][1]:.3g} "
                     f"({o['rungs']} rungs; nominal {o['nominal'] or '-'}); rung-to-rung slopes {slopes}")
    lines += ["", f"largest step meeting tol {result.tol:g} (max state error), cost relative to the cheapest:"]
    if not result.reference.get("within_tol", True):
        lines.append(f"  NOT ESTABLISHED: the reference's own error {result.reference['own_error_state']:.3g} is above "
                     f"tol {result.tol:g}; the rows below are measured against it")
    for label, a in result.at_tol.items():
        key = "timestep_s" if "timestep_s" in a else ("order" if "order" in a else "rtol")
        setting = f"{a[key] * 1e3:.4g} ms" if key == "timestep_s" else f"{key} {a[key]:g}"
        rel = f"{a['cost_relative']:.3g}x" if a.get("cost_relative") else "-"
        lines.append(f"  {label}: {setting}, {a['cost_s_per_tbar']:.3g} s/t_bar ({rel})"
                     + ("" if a["measured"] else " [extrapolated, not run]"))
    for label, why in result.skipped.items():
        lines.append(f"skipped {label}: {why}")
    if files:
        lines.append("wrote " + ", ".join(files.values()))
    if rrd:
        lines.append(f"recording: {rrd}")
    return "\n".join(lines)
