"""`sloshval sweep SCENARIO --vary PATH=START:STOP:STEP`: stepped-sine sweeps up and down, and 2-D maps.

Every input is checked (and, with --scheduler, the scheduler reached) before anything runs or
is written. With --out DIR each finished chain is written at once as its own file; running the
same command again reuses them.
"""

from __future__ import annotations

import argparse
import contextlib
import math

from sloshval.commands._common import (
    CommandError,
    add_allow_python_option,
    add_force_option,
    add_integrator_options,
    add_json_option,
    check_rrd,
    emit,
    positive_int,
    with_run_options,
)
from sloshval.core import atomic
from sloshval.inputs.scenario import load_scenario
from sloshval.sweeps.output import SUMMARY_FILES, earlier_sweep, lock_dir, prepare_dir, write_outputs
from sloshval.sweeps.plan import DEFAULT_BOUND, DEFAULT_MEASURE, DEFAULT_SETTLE, SWEEP_ENGINES, plan_sweep
from sloshval.sweeps.run import Progress, check_scheduler, connect, execute


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="stepped-sine sweeps up/down and 2-D response maps over any scenario value",
        description="Sweep a scenario value as a lab does: along the swept axis every point starts from the "
                    "previous point's final state, settles --settle whole forcing periods and is measured over "
                    "--measure periods (x1_max, x2_max, rms, impacts, Poincare section, period, diverged); jumps "
                    "between neighbouring points are reported. Further --vary options add outer axes (a map).",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    p.add_argument("--vary", action="append", metavar="PATH=RANGE", default=[],
                   help="PATH=START:STOP:STEP (STOP included when on the grid) or PATH=v1,v2,...; PATH is "
                        "excitation.omega, excitation[1].omega, params.delta1, ... The first is swept; each "
                        "further one is an outer axis")
    p.add_argument("--direction", default="both", help="up, down or both (default both)")
    p.add_argument("--start", default="previous",
                   help="'previous' (default: each point from the previous point's final state) or 'scenario' "
                        "(every point from the scenario's initial state; non-periodic excitations need it)")
    p.add_argument("--settle", default=str(DEFAULT_SETTLE),
                   help=f"whole forcing periods to settle (default {DEFAULT_SETTLE})")
    p.add_argument("--measure", default=str(DEFAULT_MEASURE),
                   help=f"whole forcing periods measured (default {DEFAULT_MEASURE})")
    p.add_argument("--settle-time", default=None, help="t_bar to settle (non-periodic excitations)")
    p.add_argument("--measure-time", default=None, help="t_bar measured (non-periodic excitations)")
    p.add_argument("--engine", default="mujoco-tree", help=f"one of {', '.join(SWEEP_ENGINES)} (default mujoco-tree)")
    p.add_argument("--timestep", default=None, help="MuJoCo timestep [s] (default: the scenario's, else the rig's)")
    add_integrator_options(p, timestep=False)
    p.add_argument("--tol", default=None,
                   help="MuJoCo: the accuracy asked in x1_max (wall angles); each chain's timestep is chosen for it "
                        "by step doubling on its first point and stated in the summary (instead of --timestep)")
    p.add_argument("--bound", default=str(DEFAULT_BOUND),
                   help=f"|x| beyond which a point counts as diverged (default {DEFAULT_BOUND:g})")
    p.add_argument("--workers", default=None,
                   help="threads (MuJoCo) or processes (scipy) on this machine (default: the CPU count)")
    p.add_argument("--scheduler", default="local",
                   help="'local' (default) or the address of a running Dask scheduler, tcp://HOST:PORT")
    p.add_argument("--out", metavar="DIR", help="write chain files, points.parquet, sweep.json and sweep.png (the "
                                                "chains of an earlier sweep there are reused and its summary files "
                                                "replaced; other files of those names only with --force)")
    p.add_argument("--rrd", metavar="FILE",
                   help="write a rerun recording: response curves and each point's steady orbit (x1, x2)")
    p.add_argument("--no-continuation", action="store_true",
                   help="skip the exact periodic orbits continued over the swept range (drawn under the points)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    add_force_option(p)
    add_allow_python_option(p)
    add_json_option(p)
    p.set_defaults(func=handle)


def _int(name: str, text):
    try:
        return int(text)
    except (TypeError, ValueError):
        raise CommandError(f"--{name} must be an integer, got {text!r}") from None


def _num(name: str, text):
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        raise CommandError(f"--{name} must be a number, got {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise CommandError(f"--{name} must be a finite number > 0, got {text!r}")
    return v


def handle(args) -> int:
    scenario = with_run_options(load_scenario(args.scenario, allow_python=args.allow_python), args, timestep=False)
    plan = plan_sweep(scenario, args.vary, direction=args.direction, engine=args.engine, start=args.start,
                      settle=_int("settle", args.settle), measure=_int("measure", args.measure),
                      settle_time=_num("settle-time", args.settle_time),
                      measure_time=_num("measure-time", args.measure_time), timestep=_num("timestep", args.timestep),
                      bound=_num("bound", args.bound), tol=_num("tol", args.tol), allow_python=args.allow_python)
    try:
        workers = None if args.workers is None else positive_int("--workers")(args.workers)
    except argparse.ArgumentTypeError as exc:
        raise CommandError(str(exc), field="--workers", value=args.workers) from None
    scheduler = check_scheduler(args.scheduler)
    if args.rrd is not None:
        check_rrd("--rrd", args.rrd, force=args.force)
    earlier = args.out is not None and earlier_sweep(args.out)  # its summary files are the sweep's to replace
    if args.out is not None:
        atomic.check_folder("--out", args.out, list(SUMMARY_FILES), force=args.force or earlier)
    client = connect(scheduler) if scheduler != "local" else None
    try:
        if args.out is not None:
            prepare_dir(args.out)
        with lock_dir(args.out) if args.out is not None else contextlib.nullcontext():
            bar = Progress(plan.npoints, enabled=not args.quiet)
            result = execute(plan, out_dir=args.out, scheduler=scheduler, workers=workers, progress=bar,
                             client=client, continuation=not args.no_continuation)
            paths = {} if args.out is None else write_outputs(result, args.out, force=args.force, earlier=earlier,
                                                              announce=True)
    finally:
        if client is not None:
            client.close()
    if args.rrd is not None:
        from sloshval.viz.sweep_recording import record_sweep  # noqa: PLC0415  (defers rerun, pyarrow: rerun only when a recording is asked for)

        record_sweep(args.rrd, result, option="--rrd", force=args.force)
        paths["recording"] = args.rrd
    summary = dict(result.summary, outputs=paths)
    obj = dict(summary, points=result.points.to_dict(orient="records"))
    emit(args, obj, _text(summary))
    return 0


def _text(s: dict) -> str:
    swept = s["axes"][0]["path"]
    lines = [f"sweep {s['scenario']}: {s['engine']}, {swept} over {len(s['axes'][0]['values'])} values"
             + "".join(f" x {a['path']} over {len(a['values'])}" for a in s["axes"][1:])
             + f", {s['chains']} chains, {s['point_count']} points ({s['reused_chains']} chains reused, "
               f"{s['computed_chains']} computed) in {s['meta']['wall_s']:.1f} s"]
    if s["diverged"]:
        lines.append(f"  diverged points: {s['diverged']}")
    if not s["jumps"]:
        lines.append("  no jumps")
    for j in s["jumps"]:
        outer = "".join(f", {a['path']}={j[a['path']]:g}" for a in s["axes"][1:])
        lines.append(f"  jump {j['kind']:<4} in the {j['direction']} sweep{outer}: "
                     f"{swept} {j['from']:g} -> {j['to']:g}, "
                     f"x1_max {j['x1_max_from']:.4g} -> {j['x1_max_to']:.4g}")
    if s.get("timestep"):
        ts = s["timestep"]
        hs = [c["timestep"] for c in ts["chains"] if c.get("timestep")]
        ran = [h for c in ts["chains"] if c.get("ran") for h in c["ran"]]
        est = max((c["error_estimate"] for c in ts["chains"] if c.get("error_estimate") is not None), default=None)
        missed = sum(1 for c in ts["chains"] if c.get("met") is False)
        if hs:
            lines.append(f"  timestep for --tol {ts['tol']:g} in x1_max (step doubling on each chain's first point): "
                         f"{min(hs) * 1e3:.4g}..{max(hs) * 1e3:.4g} ms, largest estimate {est:.2g}"
                         + (f"; {missed} chains did not meet it" if missed else "")
                         + (f"; the points ran on {min(ran) * 1e3:.4g}..{max(ran) * 1e3:.4g} ms" if ran else ""))
    for note in (s.get("continuation") or {}).get("notes", []):
        lines.append(f"  note: {note}")
    for f in s.get("folds", []):
        lines.append(f"  fold of the exact orbits at {swept} = {f['value']:.5g} (x1_max {f['x1_max']:.4g})")
    for name, path in s.get("outputs", {}).items():
        lines.append(f"  {name}: {path}")
    return "\n".join(lines)
