"""`sloshval bench sweep`: the speed of a MuJoCo sweep, at a stated accuracy (a benchmark, never a test).

The map: the shipped lateral-harmonic scenario, the forcing frequency swept over 4 values for 4
amplitudes, up and down: 8 chains of 4 points (``settle`` + ``measure`` forcing periods each,
the sweep's defaults 150 + 30),
native plugin, MuJoCo's ``integrator`` (default RK4), the timestep chosen by ``--tol`` (step
doubling on each chain's first point, at that integrator's own order on the tree rig, as
``sloshval sweep --tol``) or fixed by ``--timestep`` (the two refused together, as by
``sloshval sweep``). The bare rollouts and the map run the same integrator.

Accuracy first, so that the comparison is at equal accuracy in x1_max:
- the reference: the scipy engine (DOP853) at rtol ``REFERENCE_RTOL`` with the tree rig's own
  inertias (the exact equations of the rig MuJoCo steps), point by point;
- MuJoCo's error: max over the points of |x1_max - reference|;
- the peer a researcher would write, the project's scipy engine point by point in one process:
  the loosest rtol of PEER_RTOLS whose error meets the same tolerance (--tol, or with a fixed
  --timestep MuJoCo's own measured error).

Then the timings, every variant once per round, ``repeats`` rounds, interleaved (A B C A B C ...),
each reported by its min and median:
- ``bare``: ``mujoco.rollout`` of the same tree rig at the same timestep without wall force or
  excitation (8 rollouts), on 1 and on 2 threads: the cost of a step and nothing else;
- ``map``: the sweep on 1 and on 2 threads (lockstep, ``simulate_mujoco_batch``), run afresh;
- ``dask``: the sweep through a real Dask cluster on this machine, two single-thread workers
  (``dask scheduler`` / ``dask worker`` processes, started once before the rounds);
- ``peer``: the scipy engine, one process.

Each bare call is sized so that its own overhead (a call of one step: waking the threads,
copying the states) is below ``OVERHEAD_MAX`` of the call (``sized_nstep``): short calls on a
loaded machine measure the overhead and the scheduler, not the step. Beside every figure: the
machine's 1-minute load (``os.getloadavg``) when it was taken, min and median.

    efficiency = MuJoCo steps taken (summary meta "steps": points, checks, --tol tries)
                 x bare us per step (1 thread, the same round) / (wall x threads)

The same with the bare step on as many threads as the map ("against bare at n threads") separates
the sweep's own overhead from how the machine scales a bare rollout to 2 threads.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import time
import warnings

import numpy as np

from sloshval.bench.dask_local import LocalDaskCluster
from sloshval.bench.timing import load, sized_nstep
from sloshval.core.errors import InputError
from sloshval.core.options import check_integrator
from sloshval.core.resources import model_file
from sloshval.engines.mujoco.native import native_status
from sloshval.inputs.scenario import Scenario, load_scenario
from sloshval.sweeps.core import sweep
from sloshval.sweeps.plan import plan_sweep

__all__ = ["bench_sweep", "sweep_text", "mujoco_map_setup", "MAP", "PEER_RTOLS", "REFERENCE_RTOL", "DEFAULT_TOL"]

SCENARIO = model_file("scenarios", "sweep-lateral-harmonic.toml")
MAP = ("excitation.omega=2.0,2.1,2.2,2.3", "excitation.amplitude=0.3,0.4,0.5,0.6")
#: The reference's rtol: four decades below the loosest peer setting that meets 1e-3.
REFERENCE_RTOL = 1e-10
PEER_RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
#: --tol when neither --tol nor --timestep is given
DEFAULT_TOL = 1e-3
TARGETS = {"efficiency_min": 0.8, "threads2_speedup_min": 1.7, "dask_ratio_max": 1.2, "peer_ratio_min": 2.0}


def _scipy_scenario(scenario, rtol: float):
    opts = dataclasses.replace(scenario.options, scipy_rtol=rtol, scipy_atol=rtol * 1e-2, scipy_inertia="tree")
    return dataclasses.replace(scenario, options=opts)


def _summary(values) -> dict:
    values = list(values)
    return {"min": min(values), "median": statistics.median(values)}


def mujoco_map_setup(scenario: Scenario, integrator: str = "RK4", tol: float | None = None,
                     timestep: float | None = None, settle: int = 150, measure: int = 30) -> tuple[Scenario, dict]:
    """(scenario, ``sweep`` keywords) of the bench's MuJoCo map: the scenario's [run] mujoco_integrator
    set to ``integrator``, every chain's step chosen by ``tol`` (at that integrator's order) or fixed
    at ``timestep``; checked as ``sloshval sweep`` checks them (``plan_sweep``, which refuses --tol and
    --timestep together), before anything runs."""
    check_integrator("--integrator", integrator)
    sc = scenario.replace(options=dataclasses.replace(scenario.options, mujoco_integrator=integrator))
    kw = dict(engine="mujoco-tree", tol=tol, timestep=timestep, settle=settle, measure=measure)
    plan_sweep(sc, list(MAP), **kw)
    return sc, dict(kw, continuation=False)


def _bare(physical, timestep: float, nthread: int, nstep: int | None = None, nroll: int = 8,
          integrator: str = "RK4"):
    """A timer of the bare tree rig with MuJoCo's ``integrator``: us per step per thread (wall x
    threads / steps), its calls sized by ``sized_nstep`` unless ``nstep`` is given; returns (timer,
    nstep, overhead share)."""
    import mujoco  # noqa: PLC0415  (defers mujoco)
    from mujoco import rollout  # noqa: PLC0415  (defers mujoco)

    from sloshval.engines.mujoco.model import build_spec  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.model loads it)
    from sloshval.engines.mujoco.steps import MJ_INTEGRATOR  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.steps loads it)

    spec = build_spec(physical, "tree", timestep)
    spec.option.integrator = getattr(mujoco.mjtIntegrator, MJ_INTEGRATOR[integrator])
    m = spec.compile()
    datas = [mujoco.MjData(m) for _ in range(nthread)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.zeros((nroll, mujoco.mj_stateSize(m, spec)))
    mujoco.mj_getState(m, datas[0], s0[0], spec)
    s0[:] = s0[0]
    pool = rollout.Rollout(nthread=nthread if nthread > 1 else 0)

    def call(n):
        start = time.perf_counter()
        pool.rollout([m] * nroll, datas, s0, nstep=n)
        return time.perf_counter() - start
    call(2000)  # warm-up
    share = None
    if nstep is None:
        nstep, share = sized_nstep(call, 20000)

    def once():
        return call(nstep) * 1e6 * nthread / (nstep * nroll)
    return once, nstep, share


def _x1_max(result) -> np.ndarray:
    return result.points["x1_max"].to_numpy(dtype=float)


def _ran(result) -> list:
    """The timesteps [s] the map's chains ran on: each chain's smallest and largest."""
    return [c["meta"]["timestep"] for c in result.chains if c.get("meta", {}).get("timestep")]


def bench_sweep(repeats: int = 3, tol: float | None = None, settle: int = 150, measure: int = 30, dask: bool = True,
                peer: bool = True, scenario: str | None = None, log=None, integrator: str = "RK4",
                timestep: float | None = None) -> dict:
    """Accuracy, then interleaved timings (see the module docstring); returns the whole record.
    ``tol`` None: DEFAULT_TOL unless a fixed ``timestep`` [s] is given (not both)."""

    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 2:
        raise InputError(f"`repeats` must be an integer >= 2 (min and median of interleaved rounds), got {repeats!r}")
    if tol is None and timestep is None:
        tol = DEFAULT_TOL
    sc = load_scenario(os.path.normpath(scenario or SCENARIO))
    sc_mj, mj_kw = mujoco_map_setup(sc, integrator, tol, timestep, settle, measure)  # checked before anything runs
    ok, reason = native_status()
    if not ok:
        raise InputError(f"`bench sweep` measures the native path: {reason}")
    say = log or (lambda text: None)
    kw = dict(settle=settle, measure=measure, continuation=False)
    from sloshval.engines.mujoco.steps import error_order  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.steps loads it)

    order = error_order("tree", integrator)
    rule = ({"rule": "tol", "tol": tol, "on": "x1_max", "check": "step doubling on each chain's first point",
             "order": order} if tol is not None else
            {"rule": "timestep", "timestep": timestep, "note": "fixed, lowered to a divisor of the sampling interval"})

    def mujoco_map(workers=None, scheduler="local"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return sweep(sc_mj, list(MAP), workers=workers, scheduler=scheduler, **mj_kw)

    def scipy_map(rtol):
        return sweep(_scipy_scenario(sc, rtol), list(MAP), engine="scipy", workers=1, **kw)

    # ---- accuracy
    t0 = time.perf_counter()
    ref = scipy_map(REFERENCE_RTOL)
    ref_x = _x1_max(ref)
    say(f"reference (scipy rtol {REFERENCE_RTOL:g}, tree inertias): {len(ref_x)} points in "
        f"{time.perf_counter() - t0:.1f} s")
    first = mujoco_map(workers=2)
    mj_err = float(np.max(np.abs(_x1_max(first) - ref_x)))
    if tol is not None:
        timesteps = [c["timestep"] for c in first.summary["timestep"]["chains"]]
    else:
        timesteps = [span[0] for span in _ran(first)]
    say(f"MuJoCo {integrator} {_rule_text(rule)}: timesteps {min(timesteps) * 1e3:.4g}..{max(timesteps) * 1e3:.4g} "
        f"ms, x1_max error {mj_err:.2g}")
    target = tol if tol is not None else mj_err  # equal accuracy: the tolerance asked, else MuJoCo's own error
    ladder, peer_rtol = [], None
    if peer:
        for rtol in PEER_RTOLS:
            t0 = time.perf_counter()
            err = float(np.max(np.abs(_x1_max(scipy_map(rtol)) - ref_x)))
            ladder.append({"rtol": rtol, "x1_max_error": err, "wall_s": time.perf_counter() - t0})
            say(f"peer scipy rtol {rtol:g}: x1_max error {err:.2g} ({ladder[-1]['wall_s']:.1f} s)")
            if err <= target:
                peer_rtol = rtol
                break

    # ---- timings, interleaved
    physical = sc.params.to_physical(sc.scale)
    bare1, n1, share1 = _bare(physical, timesteps[0], 1, integrator=integrator)
    bare2, n2, share2 = _bare(physical, timesteps[0], 2, integrator=integrator)
    nstep = max(n1, n2)  # both on the same calls: the larger of the two sizes
    bare1 = _bare(physical, timesteps[0], 1, nstep, integrator=integrator)[0]
    bare2 = _bare(physical, timesteps[0], 2, nstep, integrator=integrator)[0]
    say(f"bare calls: 8 rollouts x {nstep} steps (one-step overhead {share1:.1%} on 1 thread, {share2:.1%} on 2 "
        f"at the sizes found)")
    variants = {"bare 1 thread": bare1, "bare 2 threads": bare2}
    maps: dict = {}

    def timed(name, fn):
        def once():
            start = time.perf_counter()
            maps[name] = fn()
            return time.perf_counter() - start
        return once

    variants["map 1 thread"] = timed("map 1 thread", lambda: mujoco_map(workers=1))
    variants["map 2 threads"] = timed("map 2 threads", lambda: mujoco_map(workers=2))
    cluster = None
    try:
        if dask:

            cluster = LocalDaskCluster(workers=2, nthreads=1).start()
            variants["dask 2 workers"] = timed("dask 2 workers", lambda: mujoco_map(scheduler=cluster.address))
        if peer_rtol is not None:
            variants["peer scipy"] = timed("peer scipy", lambda: scipy_map(peer_rtol))
        samples = {name: [] for name in variants}
        loads = {name: [] for name in variants}
        for r in range(repeats):
            for name, fn in variants.items():
                samples[name].append(fn())
                loads[name].append(load())
            say(f"round {r + 1}/{repeats}: " + ", ".join(f"{k} {v[-1]:.3g} (load {loads[k][-1]:.1f})"
                                                        for k, v in samples.items()))
    finally:
        if cluster is not None:
            cluster.stop()

    steps = int(maps["map 1 thread"].summary["meta"]["steps"])
    same = {name: bool(_x1_max(maps[name]).tobytes() == _x1_max(maps["map 1 thread"]).tobytes())
            for name in maps if name != "peer scipy"}
    table = []
    for name, n in (("map 1 thread", 1), ("map 2 threads", 2), ("dask 2 workers", 2)):
        if name not in samples:
            continue
        walls = samples[name]
        bare_n = samples["bare 1 thread" if n == 1 else "bare 2 threads"]
        table.append({
            "variant": name, "threads": n, "chains": len(maps[name].chains), "points": len(maps[name].points),
            "steps": steps, "wall_s": _summary(walls),
            "us_per_step": _summary(w * 1e6 * n / steps for w in walls),
            "efficiency": _summary(steps * b * 1e-6 / (w * n) for w, b in zip(walls, samples["bare 1 thread"])),
            "efficiency_vs_bare_same_threads": _summary(steps * b * 1e-6 / (w * n) for w, b in zip(walls, bare_n)),
            "identical_to_1_thread": same[name], "load": _summary(loads[name])})
    ratio = lambda a, b: _summary(x / y for x, y in zip(samples[a], samples[b]))
    # what the chains themselves report having run (their meta), over every map timed
    ran_integrators = sorted({c["meta"]["integrator"] for r in (first, *maps.values()) if r is not None
                              and r.plan.engine.startswith("mujoco") for c in r.chains if "integrator" in c["meta"]})
    out = {
        "map": list(MAP), "settle": settle, "measure": measure, "integrator": integrator, "step_rule": rule,
        "tol": tol, "timestep": timestep, "peer_target": target, "repeats": repeats,
        "chains_integrator": ran_integrators, "timesteps_s": timesteps,
        "timesteps_ran_s": [min(s[0] for s in _ran(first)), max(s[1] for s in _ran(first))],
        "mujoco_x1_max_error": mj_err, "reference_rtol": REFERENCE_RTOL,
        "peer_ladder": ladder, "peer_rtol": peer_rtol,
        "bare_us_per_step": {k: _summary(samples[k]) for k in ("bare 1 thread", "bare 2 threads")},
        "bare_nstep": nstep, "bare_overhead_share": {"1 thread": share1, "2 threads": share2},
        "load": {k: _summary(v) for k, v in loads.items()}, "cpus": os.cpu_count(),
        # throughput of a bare rollout on 2 threads over 1: how far this machine scales at all
        "bare_threads2_scaling": _summary(2 * a / b for a, b in zip(samples["bare 1 thread"],
                                                                    samples["bare 2 threads"])),
        "table": table, "wall_s": {k: _summary(v) for k, v in samples.items()},
        "threads2_speedup": ratio("map 1 thread", "map 2 threads"), "targets": TARGETS,
    }
    if "dask 2 workers" in samples:
        out["dask_over_local"] = ratio("dask 2 workers", "map 2 threads")
    if "peer scipy" in samples:
        out["peer_over_mujoco_2_threads"] = ratio("peer scipy", "map 2 threads")
    return out


def _load(res: dict, name: str) -> str:
    lo = res.get("load", {}).get(name)
    return "" if lo is None else f" (load {lo['min']:.1f} / {lo['median']:.1f} on {res.get('cpus')} CPUs)"


def _rule_text(rule: dict) -> str:
    if rule["rule"] == "tol":
        return f"--tol {rule['tol']:g} (step doubling on each chain's first point, order {rule['order']})"
    return f"--timestep {rule['timestep']:g} s (fixed, lowered to a divisor of the sampling interval)"


def sweep_text(res: dict) -> str:
    """The benchmark's record as the table a reader checks against the targets."""
    T = res["targets"]
    b = res["bare_us_per_step"]
    integrator = res.get("integrator", "RK4")
    rule = res.get("step_rule") or {"rule": "tol", "tol": res["tol"], "order": 4}
    lines = [f"MuJoCo sweep of {' x '.join(res['map'])}, up and down (settle {res['settle']}, measure "
             f"{res['measure']} periods), tree rig, native plugin, integrator {integrator}, step {_rule_text(rule)}, "
             f"{res['repeats']} interleaved rounds (min / median)",
             f"accuracy in x1_max against scipy rtol {res['reference_rtol']:g} (tree inertias): MuJoCo {integrator} "
             f"(timesteps {min(res['timesteps_s']) * 1e3:.4g}..{max(res['timesteps_s']) * 1e3:.4g} ms)"
             f" {res['mujoco_x1_max_error']:.2g}"
             + ("" if not res["peer_ladder"] else "; peer scipy (to meet "
                + ("--tol" if rule["rule"] == "tol" else "MuJoCo's own error") + ") " + ", ".join(
                 f"rtol {r['rtol']:g} {r['x1_max_error']:.2g}" for r in res["peer_ladder"])),
             f"bare step ({res['bare_nstep']} steps a call, overhead {res['bare_overhead_share']['1 thread']:.1%} / "
             f"{res['bare_overhead_share']['2 threads']:.1%}): 1 thread {b['bare 1 thread']['min']:.2f} / "
             f"{b['bare 1 thread']['median']:.2f} us{_load(res, 'bare 1 thread')}, 2 threads "
             f"{b['bare 2 threads']['min']:.2f} / {b['bare 2 threads']['median']:.2f} us per step per thread"
             f"{_load(res, 'bare 2 threads')}; a bare rollout on 2 threads runs "
             f"{res['bare_threads2_scaling']['min']:.2f} / {res['bare_threads2_scaling']['median']:.2f}x one",
             f"{'variant':<16}{'chains':>7}{'points':>7}{'steps':>9}{'us/step':>15}{'efficiency':>13}"
             f"{'vs bare n thr':>15}{'wall s':>15}{'load':>13}",
             f"{'':<39}{'min':>7}{'med':>7}{'min':>7}{'med':>6}{'min':>8}{'med':>7}{'min':>7}{'med':>7}"
             f"{'min':>7}{'med':>6}"]
    for r in res["table"]:
        u, e, e2, w = r["us_per_step"], r["efficiency"], r["efficiency_vs_bare_same_threads"], r["wall_s"]
        lines.append(f"{r['variant']:<16}{r['chains']:>7}{r['points']:>7}{r['steps']:>9}{u['min']:>7.2f}"
                     f"{u['median']:>7.2f}{e['min']:>7.2f}{e['median']:>6.2f}{e2['min']:>8.2f}{e2['median']:>7.2f}"
                     f"{w['min']:>7.2f}{w['median']:>7.2f}{r['load']['min']:>7.1f}{r['load']['median']:>6.1f}"
                     + ("" if r["identical_to_1_thread"] else "  DIFFERS"))
    s = res["threads2_speedup"]
    lines.append(f"2 threads over 1: {s['min']:.2f} / {s['median']:.2f} (target >= {T['threads2_speedup_min']}); "
                 f"efficiency target >= {T['efficiency_min']}")
    if "dask_over_local" in res:
        d = res["dask_over_local"]
        lines.append(f"Dask (2 single-thread workers) over local 2 threads: {d['min']:.2f} / {d['median']:.2f} "
                     f"(target <= {T['dask_ratio_max']})")
    if "peer_over_mujoco_2_threads" in res:
        p, w = res["peer_over_mujoco_2_threads"], res["wall_s"]["peer scipy"]
        lines.append(f"peer (scipy rtol {res['peer_rtol']:g}, one process, {w['min']:.1f} / {w['median']:.1f} s"
                     f"{_load(res, 'peer scipy')}) "
                     f"over MuJoCo on 2 threads: {p['min']:.2f} / {p['median']:.2f} (target >= {T['peer_ratio_min']})")
    elif res["peer_ladder"]:
        lines.append(f"peer: no rtol of {[r['rtol'] for r in res['peer_ladder']]} met "
                     f"{res.get('peer_target', res['tol']):g}")
    return "\n".join(lines)
