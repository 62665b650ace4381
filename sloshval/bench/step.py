"""`sloshval bench` (``bench step``): µs per MuJoCo step by passive path in ``mujoco.rollout``, with
MuJoCo's ``integrator`` (default RK4): bare (the rig with no passive force beyond its springs), with the
Python callback, with the native plugin; one thread and two.

Variants are run interleaved (A B C A B C ...), each ``repeats`` times, and reported by their minimum and
median, with the machine's 1-minute load beside every figure: timings drift on a shared machine, and
interleaving spreads the drift over every variant alike.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from sloshval.bench.timing import load, sized_nstep
from sloshval.core.errors import InputError
from sloshval.engines.mujoco.native import native_status
from sloshval.inputs.limits import MAX_BENCH_ROLLOUTS, check_size, check_work

__all__ = ["TARGET_NATIVE_RATIO", "TARGET_SPEEDUP", "LONG_BENCH_STEPS", "bench_step", "step_text"]

TARGET_NATIVE_RATIO = 1.25
TARGET_SPEEDUP = 1.6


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


def bench_step(params, rig="parallelogram", nroll=8, nstep=None, repeats=5, log=None, integrator="RK4",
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


def step_text(res) -> str:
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
