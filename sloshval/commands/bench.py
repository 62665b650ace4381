"""`sloshval bench`: speed of the MuJoCo engine with and without the wall force.

µs per RK4 step of the parallelogram rig in ``mujoco.rollout`` (median of repeats): bare (the
rig with no passive force beyond its springs), with the Python callback, with the native
plugin; one thread and two on a batch of rollouts.
"""

from __future__ import annotations

import statistics
import time

from ._common import add_json_option, add_model_options, emit, params_from_args

TARGET_NATIVE_RATIO = 1.25
TARGET_SPEEDUP = 1.6


def register(subparsers) -> None:
    p = subparsers.add_parser("bench", help="speed of the MuJoCo engine with and without the wall force",
                              description=__doc__)
    add_model_options(p)
    p.add_argument("--rig", choices=("parallelogram", "tree"), default="parallelogram")
    p.add_argument("--nroll", type=int, default=8, help="rollouts in a batch (default 8)")
    p.add_argument("--nstep", type=int, default=2000, help="steps per rollout (default 2000)")
    p.add_argument("--repeats", type=int, default=5, help="repeats; the median is reported (default 5)")
    add_json_option(p)
    p.set_defaults(func=run)


def _time_rollout(models, nthread, initial, nstep, repeats) -> float:
    import mujoco
    from mujoco import rollout

    datas = [mujoco.MjData(models[0]) for _ in range(nthread)]
    rollout.rollout(models, datas, initial, nstep=10)  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        rollout.rollout(models, datas, initial, nstep=nstep)
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e6 / (len(models) * nstep)


def measure(params, rig="parallelogram", nroll=8, nstep=2000, repeats=5) -> dict:
    import mujoco
    import numpy as np

    from ..mujoco_engine import step_plan
    from ..mujoco_model import build_model, set_state
    from ..mujoco_passive import native_config, native_status, python_passive

    for name, v, lo in (("nroll", nroll, 1), ("nstep", nstep, 1), ("repeats", repeats, 5)):
        if not isinstance(v, int) or v < lo:
            raise ValueError(f"`{name}` must be an integer >= {lo}, got {v!r}")
    P = params.to_physical()
    dt, _ = step_plan(P, 0.05, None, rig)
    spec_state = mujoco.mjtState.mjSTATE_FULLPHYSICS

    def batch(native):
        models = [build_model(P, rig, dt, native) for _ in range(nroll)]
        d = mujoco.MjData(models[0])
        init = np.empty((nroll, mujoco.mj_stateSize(models[0], spec_state)))
        for i in range(nroll):
            set_state(models[0], d, rig, P.theta0 * (0.6 + 0.08 * i), 0.0, 0.0, 0.0)
            mujoco.mj_getState(models[0], d, init[i], spec_state)
        return models, init

    models, init = batch(None)
    bare = _time_rollout(models, 1, init, nstep, repeats)
    bare2 = _time_rollout(models, 2, init, nstep, repeats)
    with python_passive():
        py = _time_rollout(models, 1, init, nstep, repeats)
        py2 = _time_rollout(models, 2, init, nstep, repeats)
    ok, reason = native_status()
    out = {"rig": rig, "timestep": dt, "nroll": nroll, "nstep": nstep, "repeats": repeats,
           "bare_us": bare, "python_us": py, "native_us": None, "bare_2threads_us": bare2,
           "python_2threads_us": py2, "native_2threads_us": None, "threads2_speedup": None,
           "native": ok, "native_note": reason}
    if ok:
        nmodels, ninit = batch(native_config(P, None))
        nat = _time_rollout(nmodels, 1, ninit, nstep, repeats)
        nat2 = _time_rollout(nmodels, 2, ninit, nstep, repeats)
        out.update(native_us=nat, native_2threads_us=nat2, threads2_speedup=nat / nat2,
                   native_ratio=nat / bare)
    out["python_ratio"] = py / bare
    out["targets"] = {"native_ratio_max": TARGET_NATIVE_RATIO, "threads2_speedup_min": TARGET_SPEEDUP}
    return out


def run(args) -> int:
    res = measure(params_from_args(args), args.rig, args.nroll, args.nstep, args.repeats)
    fmt = lambda v: "-" if v is None else f"{v:8.2f}"  # noqa: E731
    lines = [
        f"MuJoCo {res['rig']} rig, RK4 timestep {res['timestep'] * 1e3:.4g} ms, mujoco.rollout of "
        f"{res['nroll']} x {res['nstep']} steps, median of {res['repeats']} (us per step)",
        f"{'path':<16}{'1 thread':>10}{'2 threads':>11}{'ratio to bare':>15}",
        f"{'bare':<16}{fmt(res['bare_us']):>10}{fmt(res['bare_2threads_us']):>11}{1.0:>15.2f}",
        f"{'python callback':<16}{fmt(res['python_us']):>10}{fmt(res['python_2threads_us']):>11}"
        f"{res['python_ratio']:>15.2f}",
    ]
    if res["native"]:
        lines.append(f"{'native plugin':<16}{fmt(res['native_us']):>10}{fmt(res['native_2threads_us']):>11}"
                     f"{res['native_ratio']:>15.2f}")
        lines.append(f"native: 2 threads {res['threads2_speedup']:.2f}x one thread (target >= {TARGET_SPEEDUP}); "
                     f"{res['native_ratio']:.2f}x the bare step (target <= {TARGET_NATIVE_RATIO})")
    else:
        lines.append(f"native plugin: not available ({res['native_note']})")
    emit(args, res, "\n".join(lines))
    return 0
