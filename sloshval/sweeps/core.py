"""Stepped-sine sweeps and 2-D response maps over any scenario value, as a lab runs them.

A sweep varies scenario values named by a PATH (``excitation.omega``, ``excitation[1].omega``
for the second of several entries, ``params.delta1``, ...). The first ``vary`` is the swept
axis; every further one adds an outer axis whose values are independent sweeps (a 2-D map).

Stepped sine. Along the swept axis a *chain* runs its points one after another: each point
starts from the previous point's final state, runs ``settle`` whole forcing periods, then
``measure`` whole periods. The forcing restarts at its own phase at every point: a point lasts
whole periods, so the force at its end equals the force at the next point's start (for a
swept frequency or a fixed amplitude the force is continuous from point to point). Chains
run ``up`` (the swept values ascending) and ``down``. With ``start="scenario"`` every point
starts from the scenario's initial state (direction ``none``); non-periodic excitations
(random, table, pulse, chirp, none) take that mode, with settle/measure in t_bar.

What a point reports (over the measured window, from samples at most the scenario's dt_out
apart, an integer number per forcing period): ``x1_max``, ``x2_max`` (max |x|), ``x1_rms``,
``x2_rms``, ``impacts`` (outward crossings of |x1| = 1, the walls), ``poincare`` (x1 once per
forcing period), ``period`` (the smallest k <= 8 for which the section repeats every k periods
within PERIOD_TOL of the point's x1_max, its k points distinct, else None), ``diverged`` (a
non-finite state, an engine failure, or |x| beyond ``bound``; reported, never dropped: the
next point of the chain restarts from the scenario's initial state and says so in ``start``).

Jumps: between neighbouring points of a chain where ``x1_max`` changes by more than
JUMP_FACTOR times the local trend (the median step of the JUMP_WINDOW steps on either side)
and by more than the factor JUMP_MIN_RATIO (steps taken in log x1_max).

Engines: ``mujoco-tree`` (default), ``mujoco``, ``scipy``, ``scipy-eq14``. MuJoCo chains run side
by side, each on a thread of its own (one ``simulate_mujoco_batch`` call per point, the GIL
released inside ``mujoco.rollout``); scipy chains run one per process. Every point of every
chain is computed the same way whatever the number of threads, processes or Dask workers,
so results do not depend on them (bit for bit; test).

This module holds ``sweep()``; the parts are modules of ``sloshval.sweeps``: ``paths`` (PATHs
and ranges), ``plan`` (the checked plan and its chains), ``rules`` (the period, jump and --tol
rules), ``points`` (one point, its metrics, the engines), ``timestep`` (--tol), ``chains``,
``jumps``, ``result``, ``theory`` (the continuation beside the sweep), ``run`` (chain files,
progress, schedulers) and ``output`` (what --out holds).
"""

from __future__ import annotations

import contextlib

from sloshval.sweeps.output import lock_dir, prepare_dir, write_outputs
from sloshval.sweeps.plan import DEFAULT_BOUND, DEFAULT_MEASURE, DEFAULT_SETTLE, check_count, plan_sweep
from sloshval.sweeps.result import SweepResult
from sloshval.sweeps.run import Progress, check_scheduler, connect, execute

__all__ = ["sweep"]


def sweep(scenario, vary, *, direction: str = "both", engine: str = "mujoco-tree", scheduler: str = "local",
          start: str = "previous", settle: int = DEFAULT_SETTLE, measure: int = DEFAULT_MEASURE,
          settle_time: float | None = None, measure_time: float | None = None, timestep: float | None = None,
          bound: float = DEFAULT_BOUND, workers: int | None = None, out: str | None = None,
          progress: bool = False, continuation: bool = True, tol: float | None = None) -> SweepResult:
    """Stepped-sine sweep (or 2-D map) of ``scenario`` over ``vary``; see the module docstring.

    ``vary``: 'PATH=START:STOP:STEP', 'PATH=v1,v2,...', (PATH, values) or a list of them (the
    first is swept, the rest are outer axes). ``scheduler``: 'local' (threads for MuJoCo,
    processes for scipy; ``workers`` of them) or a Dask scheduler address. ``out``: a folder of
    chain files, points.parquet, sweep.json and sweep.png (finished chains there are reused).
    ``continuation``: also continue the exact period-T orbit over the swept range (Floquet
    stability, folds) where the excitation is periodic; it is drawn under the points.
    ``tol`` (MuJoCo engines): the accuracy asked in x1_max; each chain's timestep is chosen for it
    by step doubling on the chain's first point (see TOL_TRIES) and stated in the summary.
    """

    plan = plan_sweep(scenario, vary, direction=direction, engine=engine, start=start, settle=settle,
                      measure=measure, settle_time=settle_time, measure_time=measure_time, timestep=timestep,
                      bound=bound, tol=tol)
    scheduler = check_scheduler(scheduler)
    if workers is not None:
        check_count("workers", workers, 1)
    client = connect(scheduler) if scheduler != "local" else None
    try:
        if out is not None:
            prepare_dir(out)
        with lock_dir(out) if out is not None else contextlib.nullcontext():
            bar = Progress(plan.npoints) if progress else None
            result = execute(plan, out_dir=out, scheduler=scheduler, workers=workers, progress=bar, client=client,
                             continuation=continuation)
            if out is not None:
                write_outputs(result, out)
    finally:
        if client is not None:
            client.close()
    return result
