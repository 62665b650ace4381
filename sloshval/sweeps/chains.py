"""Chains: the points of one swept line run one after another, each from the previous one's final
state (stepped sine), alone (``run_chain``: a process or a Dask task) or MuJoCo chains side by
side (``run_lockstep``: each chain on its own thread, the threads kept busy)."""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable

from sloshval.core.errors import EngineError
from sloshval.engines.registry import initial_state
from sloshval.sweeps.plan import ChainSpec
from sloshval.sweeps.points import (
    PointJob,
    chain_step,
    point_job,
    point_metrics,
    run_liquid_point,
    run_mujoco_points,
    run_scipy_point,
)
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
        self.liquid_state = None  #: the liquid engine: the last point's whole liquid and rods (LiquidState)
        self.meta: dict = {}
        self.timestep = None  #: --tol: the timestep chosen on the first point
        self.step = None  #: (timestep [s], steps per sample) every later point keeps (--tol, --timestep)
        self.ran: list[float] = []  #: the timestep [s] each point ran on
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
        self.job = point_job(self.spec, i, x0, v0, start, self.step)
        if start == "previous":
            self.job.liquid_state = self.liquid_state
        return self.job

    def finish(self, x, final, error: str | None = None, meta: dict | None = None, extra: dict | None = None) -> None:
        job, spec = self.job, self.spec
        m = point_metrics(spec, job, x, error)
        if extra:
            m.update(extra)
        i = len(self.points)
        point = {"direction": spec.direction, "index": i, **{p: v for p, v in spec.outer},
                 spec.swept: spec.values[i], **m, "start": job.start}
        self.points.append(point)
        if m["diverged"]:
            self.state = None
            self.liquid_state = None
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
            if "timestep" in meta:
                self.ran.append(float(meta["timestep"]))
                # the steps that actually ran, over all the chain's points (not the last point's alone)
                self.meta["timestep"] = [min(self.ran), max(self.ran)]
        if self.step is None and self.spec.timestep is not None and self.spec.engine.startswith("mujoco"):
            self.step = chain_step(job, self.spec.timestep)  # --timestep: the first point's, kept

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
            chains[k].step = chain_step(jobs[k], h)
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
        elif spec.engine == "shallow-water":
            job = chain.next_job()
            try:
                x, final, chain.liquid_state, extra = run_liquid_point(spec, job)
                chain.finish(x, final, extra=extra)
            except EngineError as exc:
                chain.finish(None, None, error=str(exc))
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


def _run_mujoco_chain(chain: _Chain, nthread: int, report: Callable) -> None:
    while not chain.done:
        _advance_mujoco([chain], nthread)
        report("point", 1)
    report("done", chain.result())


def _all_native(specs: list[ChainSpec]) -> bool:
    """Whether every chain runs on the native plugin (the Python callback is one global hook that
    takes the GIL: chains on it run one after another)."""
    from sloshval.engines.mujoco.native import native_status  # noqa: PLC0415  (defers mujoco: the plugin library loads it)
    from sloshval.engines.mujoco.passive import native_config  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.passive loads it)

    if not native_status()[0]:
        return False
    for spec in specs:
        sc = spec.scenario
        if not sc.excitation.is_zero and native_config(sc.params.to_physical(sc.scale), sc.excitation) is None:
            return False
    return True


def run_lockstep(specs: list[ChainSpec], nthread: int, on_done: Callable[[dict], None],
                 progress: Callable[[int], None] | None = None) -> None:
    """MuJoCo chains side by side: each chain on one thread of its own, ``nthread`` threads taking
    the chains in turn (the longest first), so that both cores stay busy while any two chains
    are left, whatever their points' lengths (``mujoco.rollout`` releases the GIL). A chain's
    result depends on nothing but its own spec: the same on any thread count. A lone chain, or
    chains on the Python callback, run one after another (a lone chain's --tol pair on
    ``nthread`` threads). ``on_done`` and ``progress`` are called on the calling thread."""
    chains = [_Chain(s) for s in specs]
    workers = min(max(1, int(nthread)), len(chains))
    def report(kind, value):
        if kind == "done":
            on_done(value)
        elif progress is not None:
            progress(value)

    if workers <= 1 or not _all_native(specs):
        for c in chains:
            _run_mujoco_chain(c, nthread if len(chains) == 1 else 1, report)
        return
    events: queue.Queue = queue.Queue()
    todo = sorted(chains, key=lambda c: -len(c.spec.values))  # (a chain's cost: its points, about equal each)
    lock = threading.Lock()

    def worker():
        while True:
            with lock:
                if not todo:
                    return
                c = todo.pop(0)
            try:
                _run_mujoco_chain(c, 1, lambda kind, value: events.put((kind, value)))
            except BaseException as exc:  # handed to the calling thread, which raises it
                events.put(("error", exc))
                return

    threads = [threading.Thread(target=worker, name=f"sloshval-chain-{i}", daemon=True) for i in range(workers)]
    for t in threads:
        t.start()
    left = len(chains)
    try:
        while left:
            kind, value = events.get()
            if kind == "error":
                with lock:
                    todo.clear()
                raise value
            left -= kind == "done"
            report(kind, value)
    finally:
        for t in threads:
            t.join()
