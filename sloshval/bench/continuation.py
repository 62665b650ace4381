"""`sloshval bench continuation`: the time of the exact-orbit continuation beside the README demo
(``sloshval sweep models/scenarios/sweep-lateral-harmonic.toml --vary excitation.omega=1.8:2.5:0.02
--tol 1e-3``), the continuation only, not MuJoCo (a benchmark, never a test).

Each round continues the branch afresh (``sloshval.sweeps.theory.continue_theory``); the rounds are
reported by their minimum and median. One more, instrumented round says where the time goes: the
wall time inside the start orbit (settling from rest and its Newton), the branch's correctors, the
fold location, and the measurement of each point (peaks and moduli), with the count of variational
period integrations and of evaluations of the augmented right-hand side. The instrumented round
is timed apart from the others (its wrappers cost a little). Last, one variational period beside its
right-hand side alone: the share of a period that is the right-hand side (the most a compiled
kernel could take away) against the integrator's own work per step.
"""

from __future__ import annotations

import contextlib
import os
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from sloshval.core.errors import InputError
from sloshval.core.resources import model_file
from sloshval.inputs.excitation.analytic import excitation_period
from sloshval.sweeps.paths import set_value
from sloshval.sweeps.plan import plan_sweep
from sloshval.sweeps.theory import continue_theory
from sloshval.theory.orbits import continuation, forced_periodic, variational

__all__ = ["DEMO_SCENARIO", "DEMO_VARY", "bench_continuation", "continuation_text"]

DEMO_SCENARIO = model_file("scenarios", "sweep-lateral-harmonic.toml")
DEMO_VARY = "excitation.omega=1.8:2.5:0.02"


def _demo_plan(scenario=None, vary=None):
    return plan_sweep(scenario or DEMO_SCENARIO, [vary or DEMO_VARY], tol=1e-3)


@contextlib.contextmanager
def _timed(module, name: str, totals: dict, key: str):
    """Wrap ``module.name`` to add its wall time and calls to totals[key]."""
    original = getattr(module, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[key][0] += time.perf_counter() - t0
            totals[key][1] += 1

    setattr(module, name, wrapper)
    try:
        yield
    finally:
        setattr(module, name, original)


def _breakdown(plan) -> dict:
    totals = {k: [0.0, 0] for k in ("start orbit", "correctors", "fold location", "measurement",
                                    "variational periods", "augmented rhs")}
    rhs_calls = [0]
    original_aug = variational.augmented_rhs

    def counted_aug(*args, **kwargs):
        fun = original_aug(*args, **kwargs)

        def f(t, z):
            rhs_calls[0] += 1
            return fun(t, z)

        return f

    with contextlib.ExitStack() as stack:
        stack.enter_context(_timed(forced_periodic, "periodic_orbit", totals, "start orbit"))
        stack.enter_context(_timed(continuation, "_locate_fold", totals, "fold location"))
        stack.enter_context(_timed(variational, "solve_ivp", totals, "variational periods"))
        variational.augmented_rhs = counted_aug
        stack.callback(setattr, variational, "augmented_rhs", original_aug)
        t_branch = [0.0]
        original_branch = forced_periodic.continue_branch

        def branch(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return original_branch(*args, **kwargs)
            finally:
                t_branch[0] += time.perf_counter() - t0

        forced_periodic.continue_branch = branch
        stack.callback(setattr, forced_periodic, "continue_branch", original_branch)
        t0 = time.perf_counter()
        theory = continue_theory(plan)
        wall = time.perf_counter() - t0
    start, folds = totals["start orbit"][0], totals["fold location"][0]
    rest = wall - start - t_branch[0]
    (br,) = theory["branches"]
    return {"wall_s": wall, "points": len(br["values"]), "folds": len(br["folds"]),
            "seconds": {"start orbit": start, "correctors": t_branch[0] - folds, "fold location": folds,
                        "measurement and set-up": rest},
            "variational_periods": totals["variational periods"][1],
            "variational_seconds": totals["variational periods"][0],
            "augmented_rhs_calls": rhs_calls[0]}


def _kernel_share(plan) -> dict:
    """One variational period (with the column) at the demo's start value, and its right-hand side alone:
    how much of a period is the right-hand side (what a compiled kernel could remove) and how much is
    the integrator's own per-step work."""
    swept = plan.vary[0]
    s = min(swept.values)
    h = variational.PARAM_STEP * max(1.0, abs(s))
    scs = [set_value(plan.scenario, swept.path, v) for v in (s, s - h, s + h)]
    eq = forced_periodic.orbit_equations("full", scs[0].params, scs[0].excitation, scs[0].scale)
    T = excitation_period(scs[0].excitation)
    fun = variational.augmented_rhs(eq, h=h, exc_minus=scs[1].excitation, exc_plus=scs[2].excitation)
    # on the start orbit, as the branch's first corrections integrate it
    y0, _ = forced_periodic.periodic_orbit(scs[0].params, scs[0].excitation, T, model="full", scale=scs[0].scale,
                                           rtol=forced_periodic.CONTINUATION_RTOL)
    z0 = np.concatenate([y0, np.eye(4).reshape(-1), np.zeros(4)])
    periods, calls = [], []
    for _ in range(7):  # interleaved, so that both see the same load
        t0 = time.perf_counter()
        sol = solve_ivp(fun, (0.0, T), z0, method="DOP853", rtol=forced_periodic.CONTINUATION_RTOL,
                        atol=forced_periodic.CONTINUATION_RTOL * 0.1)
        periods.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for k in range(sol.nfev):
            fun(sol.t[k % sol.t.size], z0)
        calls.append((time.perf_counter() - t0) / sol.nfev)
    period, call = min(periods), min(calls)
    return {"period_ms": 1e3 * period, "rhs_calls_per_period": int(sol.nfev), "rhs_us": 1e6 * call,
            "rhs_share": sol.nfev * call / period}


def bench_continuation(repeats: int = 3, scenario=None, vary=None, breakdown: bool = True) -> dict:
    """{"rounds": [s ...], "min", "median", "cpu_rounds", "cpu_min", "cpu_median", "load": os.getloadavg(),
    "breakdown": {...}, "kernel": {...}} for the demo's continuation (wall and process CPU seconds: on a
    loaded machine the CPU time is the steadier of the two)."""
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise InputError(f"`repeats` must be an integer >= 1, got {repeats!r}")
    plan = _demo_plan(scenario, vary)
    rounds, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        continue_theory(plan)
        rounds.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    out = {"rounds": rounds, "min": min(rounds), "median": statistics.median(rounds), "cpu_rounds": cpu,
           "cpu_min": min(cpu), "cpu_median": statistics.median(cpu),
           "load": list(os.getloadavg()), "vary": vary or DEMO_VARY}
    if breakdown:
        out["breakdown"] = _breakdown(plan)
        out["kernel"] = _kernel_share(plan)
    return out


def continuation_text(res: dict) -> str:
    lines = [f"continuation of the demo branch ({res['vary']}): min {res['min']:.2f} s, median "
             f"{res['median']:.2f} s over {len(res['rounds'])} rounds (process CPU min {res['cpu_min']:.2f} s, "
             f"median {res['cpu_median']:.2f} s; load {res['load'][0]:.1f})"]
    b = res.get("breakdown")
    if b:
        lines.append(f"instrumented round: {b['wall_s']:.2f} s, {b['points']} points, {b['folds']} folds, "
                     f"{b['variational_periods']} variational periods ({b['variational_seconds']:.2f} s), "
                     f"{b['augmented_rhs_calls']} augmented rhs calls")
        for k, v in b["seconds"].items():
            lines.append(f"  {k:24s} {v:6.2f} s  {100 * v / b['wall_s']:5.1f} %")
    k = res.get("kernel")
    if k:
        lines.append(f"one variational period: {k['period_ms']:.1f} ms, {k['rhs_calls_per_period']} rhs calls of "
                     f"{k['rhs_us']:.1f} us = {100 * k['rhs_share']:.0f} % of it (the rest is the integrator's own)")
    return "\n".join(lines)
