"""`sloshval validity SCENARIO`: the validity map of the pendulum-impact model against the liquid (docs/validity.md).

Every input is checked before anything runs. With --out DIR the sweeps' chain files go to DIR/fill-<h>/liquid/,
DIR/fill-<h>/model/ and DIR/fill-<h>/linear/ as each chain finishes (the NSD oscillator is closed form: computed
each time, nothing of it stored), so running the same command again reuses them
(an interrupted map resumes), and the map's own files (validity.parquet, validity.json, map-fill-<h>.png,
curves-fill-<h>.png) are written last, each whole. An earlier map's files there are replaced (and said); files of
those names that are not an earlier map's are refused unless --force.
"""

from __future__ import annotations

import argparse
import math

from sloshval.commands._common import CommandError, add_force_option, add_json_option, emit, positive_int
from sloshval.core import atomic
from sloshval.inputs.liquid import DEPTH_LIMIT
from sloshval.sweeps.output import prepare_dir
from sloshval.sweeps.run import check_scheduler
from sloshval.validity.core import MODEL_ENGINES, SETTLE_PERIODS, fill_values, validity_map
from sloshval.validity.output import earlier_map, validity_files, write_validity


def add_fill_depths_option(p) -> None:
    """--fill-depths, as the map and the identification take it."""
    p.add_argument("--fill-depths", required=True, metavar="H1,H2,...",
                   help=f"the fill depths [m] (values, or START:STOP:STEP); each at most {DEPTH_LIMIT:g} of the "
                        "tank's length")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "validity", help="where the pendulum model stands in for the liquid: a map over fill, amplitude and frequency",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", metavar="SCENARIO",
                   help="scenario with a rectangular [tank], [rig], [liquid] and a harmonic excitation (e.g. "
                        "models/scenarios/validity-shallow-tank.toml)")
    add_fill_depths_option(p)
    p.add_argument("--amplitudes", required=True, metavar="A1,A2,...",
                   help="the excitation's amplitude (in the excitation's own units)")
    p.add_argument("--omega", required=True, metavar="START:STOP:STEP",
                   help="the excitation's frequency (rad/s for an excitation in physical units), swept up and down")
    p.add_argument("--engine", default="scipy", help=f"the model's engine: {', '.join(MODEL_ENGINES)} (default scipy)")
    p.add_argument("--reference", default="shallow-water",
                   help="the side the model is held to (default the liquid, shallow-water); a pendulum engine there "
                        "maps the model against itself, a check of the map")
    p.add_argument("--identification", metavar="FILE",
                   help="the model per fill (theta0, beta, n, delta1) from a JSON file; default: the tank's pendulum")
    p.add_argument("--no-linear", action="store_true",
                   help="leave out the linear equivalent model (the pendulum without walls) beside the model")
    p.add_argument("--no-nsd", action="store_true",
                   help="leave out the NSD oscillator (the amplitude-dependent equivalent tuned mass damper of Yu, "
                        "Wakahara & Reed 1999, in closed form) beside the model")
    p.add_argument("--settle", default=str(SETTLE_PERIODS),
                   help=f"forcing periods settled at each point (default {SETTLE_PERIODS}: docs/validity.md, "
                        "Settling)")
    p.add_argument("--measure", default="4", help="forcing periods measured at each point (default 4)")
    p.add_argument("--workers", default=None, help="local worker processes (default: one per CPU)")
    p.add_argument("--scheduler", default="local", help="'local' or a Dask scheduler address (tcp://HOST:PORT)")
    p.add_argument("--out", metavar="DIR", help="write the sweeps' chains and the map's files (resumable)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    add_force_option(p)
    add_json_option(p)
    p.set_defaults(func=handle)


def _count(name: str, text, lo: int) -> int:
    try:
        v = int(text)
    except (TypeError, ValueError):
        raise CommandError(f"--{name} must be a whole number >= {lo}, got {text!r}") from None
    if v < lo:
        raise CommandError(f"--{name} must be a whole number >= {lo}, got {text!r}")
    return v


def handle(args) -> int:
    settle, measure = _count("settle", args.settle, 0), _count("measure", args.measure, 1)
    try:
        workers = None if args.workers is None else positive_int("--workers")(args.workers)
    except argparse.ArgumentTypeError as exc:
        raise CommandError(str(exc), field="--workers", value=args.workers) from None
    scheduler = check_scheduler(args.scheduler)
    earlier = False
    if args.out is not None:
        if not args.out.strip():
            raise CommandError("--out is empty: give a folder", field="--out", value=args.out)
        # the folder is the map's store: an earlier map's files are its own to replace; others only with --force
        earlier = earlier_map(args.out)
        atomic.check_folder("--out", args.out, validity_files(fill_values(args.fill_depths)),
                            force=args.force or earlier)
        prepare_dir(args.out)
    result = validity_map(args.scenario, args.fill_depths, args.amplitudes, args.omega, engine=args.engine,
                          settle=settle, measure=measure, identification=args.identification, scheduler=scheduler,
                          workers=workers, out=args.out, progress=not args.quiet and not args.json,
                          reference=args.reference, linear=not args.no_linear, nsd=not args.no_nsd)
    files = write_validity(result, args.out, force=args.force, announce=True) if args.out else []
    summary = dict(result.summary, files=files)
    emit(args, summary, _text(summary))
    return 0


def _pct(v) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.0f} %"


def _text(s: dict) -> str:
    lines = [f"validity of the pendulum model ({s['model_engine']}) against the liquid, scenario {s['scenario']}: "
             f"{s['points']} points, settle {s['settle_periods']} and measure {s['measure_periods']} periods; wall "
             f"time liquid {s['wall_s']['liquid']:.1f} s, model {s['wall_s']['model']:.1f} s, linear model "
             f"{s['wall_s']['linear']:.1f} s, NSD oscillator {s['wall_s']['nsd']:.1f} s (within 10 %/25 %: both the "
             "relative errors of the tank's amplitude and of the liquid's peak force within it; median and max: of the "
             "amplitude's error)"]
    lines.append(f"{'fill h [m]':>10} {'h/a':>6} {'compared':>8} {'within 10 %':>11} {'within 25 %':>11} "
                 f"{'median err':>10} {'max err':>8} {'linear: 10 %':>12} {'25 %':>5} {'median':>7} "
                 f"{'nsd: 10 %':>9} {'25 %':>5} {'median':>7}  regimes")
    for f in s["fills"]:
        regimes = ", ".join(f"{k} {v}" for k, v in sorted(f["regimes"].items()))
        lines.append(f"{f['fill_depth']:>10g} {f['h_over_a']:>6.3f} {f['compared']:>8d} "
                     f"{_pct(f['fraction_holds_10']):>11} {_pct(f['fraction_holds_25']):>11} "
                     f"{_pct(f['median_amplitude_error']):>10} {_pct(f['max_amplitude_error']):>8} "
                     f"{_pct(f.get('fraction_linear_holds_10')):>12} {_pct(f.get('fraction_linear_holds_25')):>5} "
                     f"{_pct(f.get('median_amplitude_error_linear')):>7} "
                     f"{_pct(f.get('fraction_nsd_holds_10')):>9} {_pct(f.get('fraction_nsd_holds_25')):>5} "
                     f"{_pct(f.get('median_amplitude_error_nsd')):>7}  {regimes}")
    for path in s.get("files", []):
        lines.append(f"wrote {path}")
    return "\n".join(lines)
