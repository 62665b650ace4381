"""`sloshval identify SCENARIO`: the pendulum model identified from the liquid, per fill, on a shake table.

For every fill depth the scenario's tank is driven on a shake table, X = A sin(omega t), at each amplitude and
each frequency omega = r omega_1 (omega_1 = pi sqrt(g h)/a); the liquid engine's force on the tank (with seeded
load-cell noise) is fitted by the pendulum of the same tank on the same table, one fit per record and one joint
fit per fill (docs/validity.md, "The model identified per fill"). With --out DIR: DIR/identification.json (the
file `sloshval validity --identification` reads: the joint fit of each fill), DIR/identification.parquet (every
fit: theta0, beta, n, delta1 with standard errors, the wall angle theta_w, chi2 and where the model misses),
DIR/identification.png (the fits' wall angle, damping and misfit against the amplitude) and
DIR/record-fill-<h>-<k>.csv (the records fitted, readable by `sloshval fit`). Every input and the target files
are checked before anything runs; the files are written at the end, each whole.
"""

from __future__ import annotations

import argparse
import math

from sloshval.commands._common import CommandError, add_force_option, add_json_option, emit, positive_int
from sloshval.commands.validity import add_fill_depths_option
from sloshval.core import atomic
from sloshval.sweeps.output import prepare_dir
from sloshval.validity.core import fill_values
from sloshval.validity.identify import (
    PROTOCOL,
    axis_values,
    identification_files,
    identify_fills,
    write_identification,
)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "identify", help="the pendulum model identified from the liquid per fill, on a shake table",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", metavar="SCENARIO",
                   help="scenario with a rectangular [tank] and a [liquid] table (e.g. "
                        "models/scenarios/validity-shallow-tank.toml)")
    add_fill_depths_option(p)
    p.add_argument("--amplitudes", required=True, metavar="A1,A2,...",
                   help="the shake table's displacement amplitudes [m]")
    p.add_argument("--omega-ratios", default="1.0", metavar="R1,R2,...",
                   help="the table's frequencies over omega_1 = pi sqrt(g h)/a (default 1.0: resonance)")
    p.add_argument("--duration", default=None, metavar="S",
                   help=f"length of each record [s] (default {PROTOCOL['duration']:g})")
    p.add_argument("--noise-force", default=None, metavar="N",
                   help=f"the load cell's noise, standard deviation [N] (default {PROTOCOL['noise_force']:g})")
    p.add_argument("--seed", default="0", help="seed of the noise (default 0)")
    p.add_argument("--starts", default=None, metavar="K",
                   help=f"seeded starting points of each fit (default {PROTOCOL['starts']})")
    p.add_argument("--n-range", default=None, metavar="LO:HI",
                   help=f"the wall exponents n profiled (default {PROTOCOL['n_range'][0]}:{PROTOCOL['n_range'][1]})")
    p.add_argument("--no-joint", action="store_true",
                   help="fit each record alone only (the identification file then takes, per fill, the fit of the "
                        "largest amplitude at the frequency nearest resonance)")
    p.add_argument("--workers", default=None, help="processes, one fill each (default 1)")
    p.add_argument("--out", metavar="DIR",
                   help="write identification.json, identification.parquet, identification.png and the records")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    add_force_option(p)
    add_json_option(p)
    p.set_defaults(func=handle)


def _number(name: str, text):
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise CommandError(f"{name} must be a number, got {text!r}", field=name, value=text) from None


def _starts(text):
    if text is None:
        return None
    try:
        k = int(text)
    except ValueError:
        k = 0
    if k < 1:
        raise CommandError(f"--starts must be a whole number >= 1, got {text!r}", field="--starts", value=text)
    return k


def _workers(text):
    if text is None:
        return None
    try:
        return positive_int("--workers")(text)
    except argparse.ArgumentTypeError as exc:
        raise CommandError(str(exc), field="--workers", value=text) from None


def _n_range(text):
    if text is None:
        return None
    from sloshval.fitting.spec import parse_n_range  # noqa: PLC0415  (the fit's one syntax of it)

    return parse_n_range(text, "--n-range")


def handle(args) -> int:
    import sys  # noqa: PLC0415

    try:
        seed = int(args.seed)
    except ValueError:
        raise CommandError(f"--seed must be a whole number >= 0, got {args.seed!r}", field="--seed",
                           value=args.seed) from None
    if seed < 0:
        raise CommandError(f"--seed must be a whole number >= 0, got {args.seed!r}", field="--seed", value=args.seed)
    if args.out is not None:
        if not args.out.strip():
            raise CommandError("--out is empty: give a folder", field="--out", value=args.out)
        # the whole target set (the records' names follow from the axes' sizes) is checked before the run; the
        # folder itself is made only when there is something to write into it
        count = len(axis_values("--amplitudes", args.amplitudes)) * len(axis_values("--omega-ratios",
                                                                                  args.omega_ratios))
        atomic.check_folder("--out", args.out, identification_files(fill_values(args.fill_depths), count),
                            force=args.force)
    quiet = args.quiet or args.json or not sys.stderr.isatty()

    def progress(line: str) -> None:
        if not quiet:
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

    result = identify_fills(args.scenario, args.fill_depths, args.amplitudes, args.omega_ratios,
                            duration=_number("--duration", args.duration),
                            noise_force=_number("--noise-force", args.noise_force), seed=seed,
                            joint=not args.no_joint, progress=progress, starts=_starts(args.starts),
                            n_range=_n_range(args.n_range), workers=_workers(args.workers))
    files = []
    if args.out:
        prepare_dir(args.out)
        files = write_identification(result, args.out, force=args.force)
    rows = result.rows.to_dict("records")
    doc = {"tank": result.tank, "fills": result.fills, "fits": rows, "summary": result.summary, "files": files}
    emit(args, doc, _text(result, files))
    return 0


def _g(v, fmt=".4g") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def _text(result, files) -> str:
    s = result.summary
    lines = [f"the pendulum model identified from the liquid on a shake table, scenario {s['scenario']}: "
             f"{s['fits']} fits, records of {s['duration_s']:g} s with {s['noise_force']:g} N of load-cell noise; "
             f"wall time liquid {s['wall_s']['liquid']:.1f} s, record fits {s['wall_s']['fits']:.1f} s, joint "
             f"fits {s['wall_s']['joint']:.1f} s",
             f"{'fill h':>7} {'kind':>6} {'A [m]':>7} {'omega':>7} {'theta0':>8} {'beta':>8} {'n':>2} "
             f"{'delta1':>8} {'theta_w':>8} {'theta_eq':>8} {'chi2':>8}  worst phase"]
    for r in result.rows.to_dict("records"):
        lines.append(f"{r['fill_depth']:>7g} {r['kind']:>6} {_g(r['amplitude'], '.3g'):>7} {_g(r['omega']):>7} "
                     f"{_g(r['theta0']):>8} {_g(r['beta']):>8} {int(r['n']):>2} {_g(r['delta1']):>8} "
                     f"{_g(r['theta_w']):>8} {_g(r['max_theta_eq']):>8} {_g(r['chi2'], '.3g'):>8}  "
                     f"{r['worst_phase_bin_deg']}")
    for f in result.fills:
        lines.append(f"fill {f['fill_depth']:g} m: theta0 {f['theta0']:.4g}, beta {f['beta']:.4g}, n {f['n']}, "
                     f"delta1 {f['delta1']:.4g} ({f['note']})")
    lines += [f"wrote {p}" for p in files]
    return "\n".join(lines)
