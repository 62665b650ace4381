"""`sloshval fit SCENARIO --data FILE [--data FILE --excitation SPEC ...] --fit NAMES`: identify model parameters
from a record, or from several records jointly (one parameter set, each record under its own excitation)."""

from __future__ import annotations

import sys

from sloshval.commands._common import (
    CommandError,
    add_allow_python_option,
    add_force_option,
    add_integrator_options,
    add_json_option,
    emit,
    run_option_changes,
)
from sloshval.core import atomic
from sloshval.core.errors import EngineError, EngineUnavailable
from sloshval.fitting import fit
from sloshval.fitting.data import SIGNALS
from sloshval.fitting.liquid import LIQUID_SIGNALS
from sloshval.fitting.report import REPORT_FILES, format_table, write_report
from sloshval.fitting.spec import DIMENSIONLESS_NAMES, FIT_ENGINES, INITIAL_NAMES, PHYSICAL_NAMES
from sloshval.fitting.verdict import structure_lines


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "fit", help="identify parameters from a measured record, with intervals and identifiability",
        description="Weighted nonlinear least squares of the model on a record (CSV with a `t` column and any of "
                    f"{', '.join(SIGNALS)}), each signal weighted by its estimated noise level. Reports estimates, "
                    "standard errors and 95 %% intervals (s^2 (J^T J)^-1, s^2 the residual variance), the "
                    "correlation matrix, the singular values of the scaled Jacobian and a verdict per parameter "
                    "(identified / weakly identified / not identifiable, with the reason). `n` among --fit "
                    "profiles the wall exponent over --n-range and picks it by BIC. Several --data (each paired "
                    "with its --excitation, or the scenario's [fit] records) are fitted jointly with one parameter "
                    "set, and each record's misfit is reported.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML); an optional [fit] table gives defaults")
    p.add_argument("--data", metavar="FILE", action="append", default=None,
                   help="the record (CSV or Parquet, told apart by content), or the liquid engine's SI record "
                        "(shallow-water.liquid.csv or .liquid.parquet of `sloshval run --out`) of a scenario with a "
                        "[tank]; repeatable: several records fitted jointly with one "
                        "parameter set (default: the scenario's [fit] records)")
    p.add_argument("--excitation", metavar="SPEC", action="append", default=None,
                   help="the excitation the record of the same rank among --data was made under (the one-line spec "
                        "of `sloshval run --excitation`, e.g. 'harmonic(axis=x, amplitude=0.003, omega=2.2003, "
                        "units=physical)'); repeatable: none (every record under the scenario's excitation) or "
                        "exactly one per --data, paired in order")
    p.add_argument("--signals", metavar="NAMES", default=None, help="the signals a liquid engine's record gives the "
                   f"fit: {', '.join(LIQUID_SIGNALS)} (default: the [fit] table's signals, else x_tank)")
    p.add_argument("--fit", metavar="NAMES", help="comma-separated parameters to fit: dimensionless "
                   f"{', '.join(DIMENSIONLESS_NAMES)}, or physical {', '.join(PHYSICAL_NAMES)}; n (profiled); "
                   f"initial state {', '.join(INITIAL_NAMES)} (default: the scenario's [fit] fit)")
    p.add_argument("--fit-initial", action="store_true", default=None, help="also fit the initial state")
    p.add_argument("--units", default=None, metavar="UNITS",
                   help="units of the record: dimensionless (default) or physical (t in s, x_tank in m, "
                        "a_tank in m/s^2)")
    p.add_argument("--engine", default=None, metavar="NAME",
                   help=f"engine of the model: {', '.join(FIT_ENGINES)} (default scipy)")
    p.add_argument("--bounds", action="append", metavar="NAME=LO:HI", help="box bounds of a fitted parameter "
                   "(repeatable); defaults: a factor 10 either side of the start")
    p.add_argument("--starts", type=int, default=None, metavar="K", help="seeded starting points (default 3)")
    p.add_argument("--seed", type=int, default=None, help="seed of the starting points (default 0)")
    p.add_argument("--n-range", metavar="LO:HI", default=None, help="exponents n profiled when n is fitted "
                   "(default: the scenario's n +- 2)")
    add_integrator_options(p)
    p.add_argument("--report", metavar="DIR", help="write DIR/fit.json, fit.md and figures (other files of DIR are "
                                                   "left alone)")
    add_force_option(p)
    add_allow_python_option(p)
    add_json_option(p)
    p.set_defaults(func=handle)


def _data(args):
    """The records of --data paired in order with --excitation: one record (a path) when one --data and no
    --excitation is given, a list of (path, spec or None) otherwise, None when --data is not given (the
    scenario's [fit] records)."""
    data, excitations = args.data, args.excitation
    if data is None:
        if excitations:
            raise CommandError(f"--excitation is given {len(excitations)} time(s) without --data: each --excitation "
                               f"is the excitation of the --data of the same rank (the scenario's [fit] records "
                               f"name their own)", "--excitation", excitations[0])
        return None
    if excitations is None:
        return data[0] if len(data) == 1 else [(path, None) for path in data]
    if len(excitations) != len(data):
        raise CommandError(f"--excitation is given {len(excitations)} time(s) and --data {len(data)} time(s): give "
                           f"no --excitation (every record under the scenario's excitation) or exactly one per "
                           f"--data, paired in order", "--excitation", excitations)
    return list(zip(data, excitations))


def handle(args) -> int:
    quiet = args.json or not sys.stderr.isatty()

    def progress(line: str) -> None:
        if not quiet:
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

    data = _data(args)
    if args.report is not None:  # checked before the fit, not after it
        atomic.check_folder("--report", args.report, list(REPORT_FILES), force=args.force)
    try:
        result = fit(args.scenario, data, args.fit.split(",") if args.fit else (), engine=args.engine,
                     units=args.units, bounds=args.bounds, starts=args.starts, seed=args.seed,
                     n_range=args.n_range, fit_initial=args.fit_initial, progress=progress,
                     allow_python=args.allow_python, run_options=run_option_changes(args) or None,
                     signals=[s.strip() for s in args.signals.split(",") if s.strip()] if args.signals is not None
                     else None)
    except EngineUnavailable as exc:
        raise CommandError(f"--engine {args.engine}: {exc}") from None
    except EngineError as exc:
        raise CommandError(f"the engine failed at the start values: {exc}") from None
    if args.report is not None:
        write_report(result, args.report, force=args.force, option="--report")

    d = result.to_dict()
    data = d["data"] if not isinstance(d["data"], list) else \
        d["data"][0] if len(d["data"]) == 1 else f"{len(d['data'])} records"
    lines = [f"fit of {d['scenario']} to {data} ({result.engine}, {d['samples']} samples, "
             f"{d['wall_s']:.1f} s)", "", d["goodness_of_fit"]["reason"], d["accuracy"]["reason"], "",
             format_table(result), ""]
    for name, why in result.reasons.items():
        lines.append(f"{name}: {why}")
    for label, c in d["combinations"].items():
        lines.append(f"determined combination {label} = {c['estimate']:.6g} "
                     f"(95 % [{c['interval'][0]:.6g}, {c['interval'][1]:.6g}])")
    lines.append("")
    if len(d["records"]) == 1:
        lines.append("residual RMS / noise estimate: " + ", ".join(
            f"{s} {v:.3g}/{result.noise[s]:.3g}" for s, v in result.residual_rms.items()))
        lines += structure_lines(d["residual_structure"])
    else:
        for k, rec in enumerate(d["records"]):
            lines.append(f"record {k + 1}: {rec['data']} under {rec['excitation']}: residual RMS / noise estimate "
                         + ", ".join(f"{s} {v:.3g}/{rec['noise'][s]:.3g} (chi2 {rec['chi2'][s]:.3g})"
                                     for s, v in rec["residual_rms"].items()))
            lines += [f"record {k + 1}: {line}" for line in structure_lines(rec["residual_structure"])]
    if args.report is not None:
        lines.append(f"report: {args.report}/fit.md")
    emit(args, d, "\n".join(lines))
    return 0
