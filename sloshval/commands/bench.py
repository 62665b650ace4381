"""`sloshval bench`: speed and accuracy of the MuJoCo engine (benchmarks, outside the tests).

``bench`` (or ``bench step``): µs per MuJoCo step (``--integrator``, default RK4) in
``mujoco.rollout``: bare (the rig with no passive force beyond its springs), with the Python
callback, with the native plugin; one thread and two. ``bench sweep``: a stepped-sine map of 8
chains of 4 points of the shipped lateral-harmonic sweep at the accuracy asked (``--tol`` in
x1_max, each chain's step by step doubling at the order of ``--integrator``, default RK4) or at
a fixed ``--timestep``, on 1 and 2 threads, on a local Dask cluster of two single-thread
workers, and the scipy peer at equal accuracy (sloshval/bench/sweep.py): efficiency = steps
taken x bare µs per step (the same integrator, measured in the same run) / (wall x threads).
``bench timestep``: the default timestep's error against scipy (DOP853, rtol 1e-12) over 60
t_bar from x1 = 1.1, per wall exponent n, beside the former fixed default (``--integrator``: any
of MuJoCo's). ``bench stability``: the largest stable step of the explicit wall for Euler and
implicitfast, bisected on real runs, against the linear bound h omega_wall = 2
(sloshval/bench/stability.py). ``bench continuation``: the README demo's exact-orbit continuation
alone, per round, and where its time goes
(sloshval/bench/continuation.py). ``bench engines``: µs per simulated t_bar of MuJoCo (at
``--integrator``, ``--timestep``), Pinocchio and scipy on both rigs (sloshval/bench/engines.py).
``bench fit``: the README's fit example on the scipy engine and on MuJoCo's tree rig, wall time,
AccuracyWarnings and estimates (sloshval/bench/fit.py). ``bench liquid``: the liquid engine's cells x steps
per second against PyClaw's bare kernel on the same grid, and the wall time of 60 s at 400 cells
(sloshval/bench/liquid.py).

Variants are run interleaved (A B C A B C ...), each ``--repeats`` times, and reported by
their minimum and median: timings drift on a shared machine, and interleaving spreads the
drift over every variant alike.
"""

from __future__ import annotations

import math
import sys

from sloshval.bench.continuation import bench_continuation, continuation_text
from sloshval.bench.engines import bench_engines, engines_text
from sloshval.bench.fit import bench_fit, fit_text
from sloshval.bench.stability import STUDY_NS, stability_table, stability_text
from sloshval.bench.step import bench_step, step_text
from sloshval.bench.sweep import bench_sweep, sweep_text
from sloshval.bench.timestep import bench_timestep, timestep_text
from sloshval.commands._common import add_json_option, add_model_options, emit, params_from_args
from sloshval.core.errors import InputError
from sloshval.core.options import MUJOCO_INTEGRATORS


def register(subparsers) -> None:
    p = subparsers.add_parser("bench", help="speed and accuracy of the MuJoCo engine", description=__doc__,
                              formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("what", nargs="?", choices=("step", "sweep", "timestep", "continuation", "engines", "stability",
                                                  "fit", "liquid"),
                   default="step",
                   help="step: us per step by passive path; sweep: efficiency of a batched map; "
                        "timestep: accuracy of the default timestep; continuation: the demo's exact-orbit "
                        "continuation; engines: us per t_bar of every rig engine; stability: the largest stable "
                        "step of the wall for Euler and implicitfast against the linear bound; fit: the README's "
                        "fit example on scipy and on MuJoCo's tree rig; liquid: the liquid engine against PyClaw's "
                        "bare kernel (default step)")
    add_model_options(p)
    p.add_argument("--rig", choices=("parallelogram", "tree"), default=None,
                   help="rig (default parallelogram for step, tree for sweep; timestep does both)")
    p.add_argument("--integrator", default="RK4", choices=MUJOCO_INTEGRATORS,
                   help="step, timestep, sweep, engines: MuJoCo integrator (default RK4; sweep: --tol then picks "
                        "each chain's step at this integrator's order)")
    p.add_argument("--timestep", type=float, default=None, metavar="H",
                   help="step, engines: MuJoCo timestep [s] (default: the integrator's wall rule); sweep: a fixed "
                        "step for every chain instead of --tol (not both)")
    p.add_argument("--nroll", type=int, default=8, help="step: rollouts in a batch (default 8)")
    p.add_argument("--nstep", type=int, default=None,
                   help="step: steps per rollout (default: sized so that a call's overhead is below 5 %%, at least "
                        "2000)")
    p.add_argument("--ns", default=None, help="timestep: wall exponents, comma-separated (default 6,12,24; "
                                              "stability: 2,4,6,12)")
    p.add_argument("--amplitudes", default="1.0,1.1,1.3",
                   help="stability: start amplitudes x1, comma-separated (default 1.0,1.1,1.3)")
    p.add_argument("--repeats", type=int, default=None,
                   help="repeats of each variant, interleaved (default 5; sweep, continuation and fit 3)")
    p.add_argument("--tol", type=float, default=None,
                   help="sweep: the accuracy asked in x1_max (default 1e-3 unless --timestep is given)")
    p.add_argument("--settle", type=int, default=150, help="sweep: forcing periods settled per point (default 150)")
    p.add_argument("--measure", type=int, default=30, help="sweep: forcing periods measured per point (default 30)")
    p.add_argument("--no-dask", action="store_true", help="sweep: leave out the run on a local Dask cluster")
    p.add_argument("--no-peer", action="store_true", help="sweep: leave out the scipy peer")
    add_json_option(p)
    p.set_defaults(func=run)


def _ints(name: str, text: str) -> tuple:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"`{name}` must be comma-separated integers, got {text!r}") from None
    if not all(v >= 1 for v in values):
        raise InputError(f"`{name}` must be integers >= 1, got {text!r}")
    return values


def run(args) -> int:
    params = params_from_args(args)
    if args.what == "sweep":
        if args.tol is not None and not (args.tol > 0 and args.tol < 1):
            raise InputError(f"`--tol` must lie in (0, 1) (wall angles in x1_max), got {args.tol!r}")
        res = bench_sweep(repeats=3 if args.repeats is None else args.repeats, tol=args.tol,
                          settle=args.settle, measure=args.measure, dask=not args.no_dask, peer=not args.no_peer,
                          log=lambda text: print(text, file=sys.stderr, flush=True), integrator=args.integrator,
                          timestep=args.timestep)
        emit(args, res, sweep_text(res))
    elif args.what == "stability":
        ns = _ints("--ns", args.ns) if args.ns else STUDY_NS
        try:
            amps = tuple(float(v) for v in args.amplitudes.split(","))
        except ValueError:
            raise InputError(f"`--amplitudes` must be comma-separated numbers, got {args.amplitudes!r}") from None
        if not all(math.isfinite(a) and a > 0 for a in amps):
            raise InputError(f"`--amplitudes` must be numbers > 0, got {args.amplitudes!r}")
        res = stability_table(params, ns, amps)
        emit(args, res, stability_text(res))
    elif args.what == "continuation":
        res = bench_continuation(repeats=3 if args.repeats is None else args.repeats)
        emit(args, res, continuation_text(res))
    elif args.what == "fit":
        res = bench_fit(repeats=3 if args.repeats is None else args.repeats,
                        log=lambda text: print(text, file=sys.stderr, flush=True))
        emit(args, res, fit_text(res))
    elif args.what == "liquid":
        from sloshval.bench.liquid import bench_liquid, liquid_text  # noqa: PLC0415  (defers Clawpack)

        res = bench_liquid(repeats=5 if args.repeats is None else args.repeats,
                           log=lambda text: print(text, file=sys.stderr, flush=True))
        emit(args, res, liquid_text(res))
    elif args.what == "engines":
        res = bench_engines(params, repeats=5 if args.repeats is None else args.repeats, integrator=args.integrator,
                            timestep=args.timestep)
        emit(args, res, engines_text(res))
    elif args.what == "timestep":
        ns = _ints("--ns", args.ns or "6,12,24")
        rigs = (args.rig,) if args.rig else ("tree", "parallelogram")
        rows = bench_timestep(params, ns, rigs, integrator=args.integrator)
        emit(args, {"rows": rows}, timestep_text(rows))
    else:
        res = bench_step(params, args.rig or "parallelogram", args.nroll, args.nstep,
                      5 if args.repeats is None else args.repeats,
                      log=lambda text: print(text, file=sys.stderr, flush=True), integrator=args.integrator,
                      timestep=args.timestep)
        emit(args, res, step_text(res))
    return 0
