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
import os
import statistics
import sys
import time
import warnings

import numpy as np

from sloshval.bench.continuation import bench_continuation, continuation_text
from sloshval.bench.engines import bench_engines, engines_text
from sloshval.bench.fit import bench_fit, fit_text
from sloshval.bench.stability import STUDY_NS, stability_table, stability_text
from sloshval.bench.sweep import bench_sweep, sweep_text
from sloshval.bench.timing import load, sized_nstep
from sloshval.commands._common import add_json_option, add_model_options, emit, params_from_args
from sloshval.core.errors import InputError
from sloshval.core.options import MUJOCO_INTEGRATORS
from sloshval.engines.mujoco.native import native_status
from sloshval.inputs.limits import MAX_BENCH_ROLLOUTS, check_size, check_work

TARGET_NATIVE_RATIO = 1.25
TARGET_SPEEDUP = 1.6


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


def _check_count(name, v, lo):
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise InputError(f"`{name}` must be an integer >= {lo}, got {v!r}")


def _summary(samples: list[float]) -> dict:
    return {"min": min(samples), "median": statistics.median(samples)}


#: steps (all variants, all rounds) above which `bench step` reports each round on stderr: about 10 s at 5 us
LONG_BENCH_STEPS = 2_000_000


def _interleaved(variants: dict, repeats: int, log=None) -> tuple[dict, dict]:
    """({name: [seconds ...]}, {name: [1-minute load after each ...]}): every variant once per
    round, ``repeats`` rounds (``log``: a line per round)."""
    out = {name: [] for name in variants}
    loads = {name: [] for name in variants}
    t0 = time.perf_counter()
    for k in range(repeats):
        for name, fn in variants.items():
            out[name].append(fn())
            loads[name].append(load())
        if log is not None:
            el = time.perf_counter() - t0
            log(f"bench step: round {k + 1}/{repeats} done, {el:.0f} s, about {el / (k + 1) * (repeats - k - 1):.0f} "
                f"s left")
    return out, loads


# ---------------------------------------------------------------- step
def measure(params, rig="parallelogram", nroll=8, nstep=None, repeats=5, log=None, integrator="RK4",
            timestep=None) -> dict:
    """us per step by passive path on 1 and 2 threads, interleaved, with MuJoCo's ``integrator``;
    ``nstep`` None: each call sized (``sized_nstep``, on the 2-thread native or bare pool) so that its
    overhead stays below 5 %; the machine's load beside every figure."""
    import mujoco  # noqa: PLC0415  (defers mujoco)
    from mujoco import rollout  # noqa: PLC0415  (defers mujoco)

    from sloshval.engines.mujoco.model import build_spec, set_state  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.model loads it)
    from sloshval.engines.mujoco.passive import native_config, python_passive  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.passive loads it)
    from sloshval.engines.mujoco.steps import MJ_INTEGRATOR, step_plan  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.steps loads it)

    for name, v, lo in (("nroll", nroll, 1), ("repeats", repeats, 3)):
        _check_count(name, v, lo)
    if nstep is not None:
        _check_count("nstep", nstep, 1)
    check_size("--nroll", nroll, MAX_BENCH_ROLLOUTS, why="rollouts in one timed batch")
    # every variant (bare, python and native, 1 and 2 threads) runs the batch once per round and once to warm up
    check_work(float(nroll) * (nstep or 2000) * (repeats + 1) * 6, "--nroll x --nstep x (--repeats + 1) x 6 variants")
    P = params.to_physical()
    dt, _ = step_plan(P, 0.05, timestep, rig, integrator=integrator)
    spec_state = mujoco.mjtState.mjSTATE_FULLPHYSICS

    def batch(native):
        spec = build_spec(P, rig, dt, native)
        spec.option.integrator = getattr(mujoco.mjtIntegrator, MJ_INTEGRATOR[integrator])
        models = [spec.compile() for _ in range(nroll)]
        d = mujoco.MjData(models[0])
        init = np.empty((nroll, mujoco.mj_stateSize(models[0], spec_state)))
        for i in range(nroll):
            set_state(models[0], d, rig, P.theta0 * (0.6 + 0.08 * i), 0.0, 0.0, 0.0)
            mujoco.mj_getState(models[0], d, init[i], spec_state)
        return models, init

    def timer(models, init, nthread, python=False):
        datas = [mujoco.MjData(models[0]) for _ in range(nthread)]
        pool = rollout.Rollout(nthread=nthread if nthread > 1 else 0)

        def call(n):
            with python_passive() if python else _nothing():
                start = time.perf_counter()
                pool.rollout(models, datas, init, nstep=n)
                return time.perf_counter() - start

        def once():
            return call(size[0]) * 1e6 / (nroll * size[0])
        call(200)  # warm-up
        once.call = call
        return once

    size = [nstep or 2000]
    share = None
    models, init = batch(None)
    variants = {"bare": timer(models, init, 1), "bare_2threads": timer(models, init, 2),
                "python": timer(models, init, 1, True), "python_2threads": timer(models, init, 2, True)}
    ok, reason = native_status()
    if ok:
        nmodels, ninit = batch(native_config(P, None))
        variants["native"] = timer(nmodels, ninit, 1)
        variants["native_2threads"] = timer(nmodels, ninit, 2)
    if nstep is None:
        size[0], share = sized_nstep(variants["native_2threads" if ok else "bare_2threads"].call, 2000)
    steps = float(nroll) * size[0] * (repeats + 1) * 6
    samples, loads = _interleaved(variants, repeats, log if steps > LONG_BENCH_STEPS else None)
    res = {name: _summary(v) for name, v in samples.items()}
    out = {"rig": rig, "integrator": integrator, "timestep": dt, "nroll": nroll, "nstep": size[0],
           "overhead_share": share, "load": {name: _summary(v) for name, v in loads.items()}, "repeats": repeats,
           "us_per_step": res,
           "native": ok, "native_note": reason,
           "targets": {"native_ratio_max": TARGET_NATIVE_RATIO, "threads2_speedup_min": TARGET_SPEEDUP}}
    # ratios round by round (the same round's variants ran within seconds of each other)
    ratio = lambda a, b: _summary([x / y for x, y in zip(samples[a], samples[b])])
    out["python_ratio"] = ratio("python", "bare")
    if ok:
        out["native_ratio"] = ratio("native", "bare")
        out["threads2_speedup"] = ratio("native", "native_2threads")
    return out


class _nothing:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


def _step_text(res) -> str:
    u = res["us_per_step"]
    ld = res.get("load", {})
    cell = lambda name: "-" if name not in u else (
        f"{u[name]['min']:7.2f} {u[name]['median']:7.2f} ({ld[name]['min']:.1f} {ld[name]['median']:.1f})")
    share = res.get("overhead_share")
    lines = [f"MuJoCo {res['rig']} rig, {res.get('integrator', 'RK4')} timestep {res['timestep'] * 1e3:.4g} ms, "
             f"mujoco.rollout of {res['nroll']} x {res['nstep']} steps"
             + ("" if share is None else f" (a call's overhead {share:.1%})")
             + f", {res['repeats']} interleaved rounds (us per step, min median; the 1-minute load beside each, "
               f"min median, {os.cpu_count()} CPUs)",
             f"{'path':<16}{'1 thread':>28}{'2 threads':>28}"]
    for label, key in (("bare", "bare"), ("python callback", "python"), ("native plugin", "native")):
        lines.append(f"{label:<16}{cell(key):>28}{cell(key + '_2threads'):>28}")
    r = res["python_ratio"]
    lines.append(f"python / bare (1 thread): min {r['min']:.2f}, median {r['median']:.2f}")
    if res["native"]:
        r, s = res["native_ratio"], res["threads2_speedup"]
        lines.append(f"native / bare (1 thread): min {r['min']:.2f}, median {r['median']:.2f} "
                     f"(target <= {TARGET_NATIVE_RATIO}); 2 threads over 1: min {s['min']:.2f}, median "
                     f"{s['median']:.2f} (target >= {TARGET_SPEEDUP})")
    else:
        lines.append(f"native plugin: not available ({res['native_note']})")
    return "\n".join(lines)


# ---------------------------------------------------------------- timestep
def measure_timestep(params, ns=(6, 12, 24), rigs=("tree", "parallelogram"), t_end=60.0,
                     integrator="RK4") -> list[dict]:
    """Error of the default timestep (and of the former fixed one) against scipy at rtol 1e-12."""
    from sloshval.engines.mujoco.engine import rig_physical_params, simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)
    from sloshval.engines.mujoco.steps import DEFAULT_TIMESTEP  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.steps loads it)
    from sloshval.engines.scipy import simulate_scipy as simulate  # noqa: PLC0415  (defers scipy: sloshval.engines.scipy loads it)

    rows = []
    for rig in rigs:
        for n in ns:
            p = params.replace(n=n)
            ref = simulate(rig_physical_params(p, rig=rig), (1.1, 0.0), (0.0, 0.0), t_end, rtol=1e-12, atol=1e-13)
            row = {"rig": rig, "n": n, "integrator": integrator}
            for label, step in (("fixed", DEFAULT_TIMESTEP[rig]), ("wall", None)):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    start = time.perf_counter()
                    tr = simulate_mujoco(p, (1.1, 0.0), (0.0, 0.0), t_end, rig=rig, timestep=step,
                                         integrator=integrator)
                    wall = time.perf_counter() - start
                row[label] = {"timestep": tr.meta["timestep"], "error": tr.max_state_error(ref),
                              "estimate": tr.meta.get("error_estimate"), "wall_s": wall}
            rows.append(row)
    return rows


def _timestep_text(rows) -> str:
    lines = ["max state error against scipy DOP853 (rtol 1e-12) over 60 t_bar from x1 = 1.1, paper set but n",
             f"{'rig':<14}{'n':>3}{'fixed dt ms':>12}{'error':>10}{'wall dt ms':>12}{'error':>10}{'estimate':>10}"
             f"{'wall s':>8}"]
    for r in rows:
        f, w = r["fixed"], r["wall"]
        est = "-" if w["estimate"] is None else f"{w['estimate']:.2g}"
        lines.append(f"{r['rig']:<14}{r['n']:>3}{f['timestep'] * 1e3:>12.4g}{f['error']:>10.2g}"
                     f"{w['timestep'] * 1e3:>12.4g}{w['error']:>10.2g}{est:>10}{w['wall_s']:>8.2f}")
    return "\n".join(lines)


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
        rows = measure_timestep(params, ns, rigs, integrator=args.integrator)
        emit(args, {"rows": rows}, _timestep_text(rows))
    else:
        res = measure(params, args.rig or "parallelogram", args.nroll, args.nstep,
                      5 if args.repeats is None else args.repeats,
                      log=lambda text: print(text, file=sys.stderr, flush=True), integrator=args.integrator,
                      timestep=args.timestep)
        emit(args, res, _step_text(res))
    return 0
