"""Chains: the points of one swept line run one after another, each from the previous one's final
state (stepped sine), alone (``run_chain``: a process or a Dask task) or MuJoCo chains in
lockstep (``run_lockstep``: one batch per point step)."""

from __future__ import annotations

import time
from collections.abc import Callable

from sloshval.core.errors import EngineError
from sloshval.engines.registry import initial_state
from sloshval.sweeps.plan import ChainSpec
from sloshval.sweeps.points import PointJob, point_job, point_metrics, run_mujoco_points, run_scipy_point
from sloshval.sweeps.timestep import choose_timesteps

__all__ = ["run_chain", "run_lockstep"]


class _Chain:
    """A chain's state between points: where the next point starts, and what has been measured."""

    def __init__(self, spec: ChainSpec):
        self.spec = spec
        self.points: list[dict] = []
        self.orbits: list[list] = []
        self.states: list[list] = []  #: each point's final state (x1, x2, v1, v2): where the next one starts
        self.state = None
        self.meta: dict = {}
        self.timestep = None  #: --tol: the timestep chosen on the first point
        self.choice = None  #: --tol: how it was chosen (``choose_timesteps``)
        self.steps = 0  #: MuJoCo RK4 steps run for this chain (its points, their checks, the --tol tries)
        self.started = time.perf_counter()

    @property
    def done(self) -> bool:
        return len(self.points) == len(self.spec.values)

    def next_job(self) -> PointJob:
        i = len(self.points)
        if self.spec.start == "previous" and self.state is not None:
            (x0, v0), start = self.state, "previous"
        else:
            (x0, v0), start = initial_state(self.spec.scenario), "scenario"
        self.job = point_job(self.spec, i, x0, v0, start)
        return self.job

    def finish(self, x, final, error: str | None = None, meta: dict | None = None) -> None:
        job, spec = self.job, self.spec
        m = point_metrics(spec, job, x, error)
        i = len(self.points)
        point = {"direction": spec.direction, "index": i, **{p: v for p, v in spec.outer},
                 spec.swept: spec.values[i], **m, "start": job.start}
        self.points.append(point)
        if m["diverged"]:
            self.state = None
            self.orbits.append([])
            self.states.append([])
        else:
            self.state = final
            self.states.append([*final[0], *final[1]])
            per = job.per_period or min(x.shape[0] - 1, 200)
            self.orbits.append(x[-(per + 1):].tolist())
        if meta:
            self.meta = {k: meta[k] for k in ("timestep", "passive", "rig", "integrator") if k in meta}
            self.steps += int(meta.get("steps", 0))

    def result(self) -> dict:
        return {"key": self.spec.key, "direction": self.spec.direction, "outer": [list(o) for o in self.spec.outer],
                "swept": self.spec.swept, "values": list(self.spec.values), "points": self.points,
                "orbits": self.orbits, "states": self.states, "meta": self.meta, "timestep_choice": self.choice,
                "steps": self.steps, "wall_s": time.perf_counter() - self.started}


def _advance_mujoco(chains: list[_Chain], nthread: int) -> None:
    """One lockstep step of MuJoCo chains: each active chain's next point, in one batch (a chain
    with --tol and no timestep yet has it chosen on this, its first, point)."""
    jobs = [c.next_job() for c in chains]
    results: list = [None] * len(chains)
    pending = [k for k, c in enumerate(chains) if c.spec.tol is not None and c.timestep is None]
    if pending:
        chosen = choose_timesteps([chains[k].spec for k in pending], [jobs[k] for k in pending], nthread)
        for k, (h, choice, r) in zip(pending, chosen):
            chains[k].timestep, chains[k].choice = h, choice
            # finish() counts a point's steps from its meta: here every run of the --tol pairs
            results[k] = r if isinstance(r, Exception) else (r[0], r[1], dict(r[2], steps=choice["steps"]))
    rest = [k for k in range(len(chains)) if results[k] is None]
    if rest:
        got = run_mujoco_points([chains[k].spec for k in rest], [jobs[k] for k in rest], nthread,
                                 [chains[k].timestep for k in rest])
        for k, r in zip(rest, got):
            results[k] = r
    for c, r in zip(chains, results):
        if isinstance(r, Exception):
            c.finish(None, None, error=str(r))
        else:
            c.finish(r[0], r[1], meta=r[2])


def run_chain(spec: ChainSpec, progress: Callable[[int], None] | None = None) -> dict:
    """Run one chain alone (a process or a Dask task); MuJoCo on one thread."""
    chain = _Chain(spec)
    while not chain.done:
        if spec.engine.startswith("mujoco"):
            _advance_mujoco([chain], 1)
        else:
            job = chain.next_job()
            try:
                x, final = run_scipy_point(spec, job)
                chain.finish(x, final)
            except EngineError as exc:
                chain.finish(None, None, error=str(exc))
        if progress is not None:
            progress(1)
    return chain.result()


def run_lockstep(specs: list[ChainSpec], nthread: int, on_done: Callable[[dict], None],
                 progress: Callable[[int], None] | None = None) -> None:
    """MuJoCo chains in lockstep: one batch per point step, every active chain's point in it."""
    chains = [_Chain(s) for s in specs]
    while True:
        active = [c for c in chains if not c.done]
        if not active:
            break
        _advance_mujoco(active, nthread)
        for c in active:
            if c.done:
                on_done(c.result())
        if progress is not None:
            progress(len(active))
