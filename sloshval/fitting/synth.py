"""Synthetic records for testing the fit without the inverse crime.

The record is made by one engine (by default the parallelogram MuJoCo rig, with its connect
constraint's softness, at a fine timestep) and fitted by another (scipy). Seeded Gaussian
noise of a stated level is added to each signal; sampling may be made irregular (seeded
jitter of the sample times).
"""

from __future__ import annotations

import numpy as np

from sloshval.engines.registry import initial_state, run_engine
from sloshval.fitting.data import Record, model_signals
from sloshval.inputs.scenario import Scenario

__all__ = ["synthetic_record", "synthetic_records"]


def synthetic_record(scenario: Scenario, signals: dict, *, seed: int = 0, **kw) -> Record:
    """One noisy record of ``scenario`` (``synthetic_records`` with one seed)."""
    return synthetic_records(scenario, signals, seeds=[seed], **kw)[0]


def synthetic_records(scenario: Scenario, signals: dict, *, seeds=(0,), t_end: float | None = None,
                      dt: float = 0.1, units: str = "dimensionless", engine: str = "mujoco",
                      timestep: float = 1e-4, jitter: float = 0.0, dt_fine: float = 0.01) -> list[Record]:
    """Noisy records of ``scenario``, one per seed, sharing one clean run.

    signals: name -> noise standard deviation (in the record's units); t_end, dt: span and mean
    sampling interval in t_bar (converted to s for ``units="physical"``); jitter: each sample
    time moves by a uniform fraction of dt in [-jitter/2, jitter/2] (irregular sampling);
    engine: "mujoco" (parallelogram rig) or "mujoco-tree" at ``timestep`` [s], or a scipy engine.
    The clean signals come from a run at ``dt_fine`` resampled at the record times (cubic
    Hermite: error ~ dt_fine^4 x'''' / 384, far below any noise used here).
    """
    t_end = float(t_end if t_end is not None else scenario.t_end)
    # the sample times depend on the first seed only, so that the records of one call differ by
    # their noise alone
    rng = np.random.default_rng(seeds[0])
    tb = np.arange(0.0, t_end + 1e-9, dt)
    if jitter:
        tb = tb + rng.uniform(-jitter / 2, jitter / 2, tb.size) * dt
        tb[0] = 0.0
        tb = np.sort(np.clip(tb, 0.0, t_end))
    span = dt_fine * np.ceil(t_end / dt_fine - 1e-9)
    sc = scenario.replace(t_end=float(span), dt_out=dt_fine)
    x0, v0 = initial_state(sc)
    exc = None if sc.excitation.is_zero else sc.excitation
    if engine.startswith("mujoco"):
        from sloshval.engines.mujoco.engine import simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

        tr = simulate_mujoco(sc.params, x0, v0, sc.t_end, dt_out=dt_fine, excitation=exc,
                             rig="parallelogram" if engine == "mujoco" else "tree", timestep=timestep,
                             scale=sc.scale)
    else:

        tr = run_engine(engine, sc)
    a = np.gradient(tr.v, tr.t, axis=0)
    acc = np.column_stack([np.interp(tb, tr.t, a[:, 0]), np.interp(tb, tr.t, a[:, 1])])
    q = tr.resample(tb)
    P = sc.physical
    clean = model_signals(list(signals), q.x, q.v, acc, sc.params.theta0, units, P.L, P.time_scale)
    t = tb / P.time_scale if units == "physical" else tb
    out = []
    for seed in seeds:
        noise = np.random.default_rng([int(seed), 1])
        noisy = {name: clean[name] + noise.normal(0.0, float(sd), tb.size) for name, sd in signals.items()}
        out.append(Record(t=t, signals=noisy, units=units,
                          meta={"engine": engine, "timestep": timestep, "seed": int(seed), "noise": dict(signals),
                                "clean": clean, "max_abs_x1": float(np.max(np.abs(q.x[:, 0])))}))
    return out
