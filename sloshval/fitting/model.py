"""The engine runs of a fit: the model's signals at the record's times for a batch of parameter
vectors (``Model``), and the weighted residuals the optimiser sees (``Residuals``); for several records
fitted with one parameter vector, each record's Model (its scenario under the record's own excitation)
run in turn (``JointModel``) and their residuals concatenated (``JointResiduals``)."""

from __future__ import annotations

import math

import numpy as np

from sloshval.core.errors import EngineError, InputError
from sloshval.fitting.data import Record, model_signals
from sloshval.fitting.space import Space
from sloshval.inputs.scenario import Scenario
from sloshval.model.trajectory import Trajectory

__all__ = ["Model", "Residuals", "JointModel", "JointResiduals", "RECENT"]

#: residual vectors kept per fit (``recent``): a Jacobian's columns and a few trial steps
RECENT = 32


class Model:
    """Signals of the model at the record's times, for a batch of parameter vectors."""

    def __init__(self, space: Space, record: Record, tbar: np.ndarray, engine: str, rtol: float):
        self.space, self.record, self.tbar, self.engine, self.rtol = space, record, tbar, engine, rtol
        self.names = record.names
        sc = space.scenario
        self.L = sc.scale.L
        self.units = record.units
        self.runs = 0
        #: integration steps spent so far (each run counted by ``steps``), held to ``budget``
        self.work = 0.0
        self.budget = math.inf
        self.steps = lambda t_end: 0.0  #: the steps of one run over [0, t_end] (set by ``sloshval.fitting.core``)
        self.why = ""  #: what to change, for the message when the budget is spent
        #: on a shake table the pendulum runs with the tank's motion prescribed (eq. 8t: the registry's
        #: table mounting), its signals the liquid's force on the tank and the pendulum's angle
        self.table = sc.liquid is not None and sc.liquid.mounting == "shake-table"
        #: the MuJoCo trajectories of the last ``evaluate`` (on the scenario's output grid):
        #: ``sloshval.fitting.core`` reads the optimum's
        self.last = []

    def _scenario(self, params, x0, v0, t_end) -> Scenario:
        return self.space.scenario.replace(params=params, x0=x0, v0=v0, orbit=None, t_end=t_end,
                                           dt_out=min(self.space.scenario.dt_out, t_end))

    def _signals(self, tr: Trajectory, tq: np.ndarray, acc) -> dict:
        p = tr.params
        w = math.sqrt(self.space.scenario.scale.g / (p.lam * self.space.scenario.scale.L))
        return model_signals(self.names, tr.x, tr.v, acc, p.theta0, self.units, self.L, w)

    def evaluate(self, vectors, m: int, n: int, *, timestep: float | None = None, rtol: float | None = None) -> list:
        """For each parameter vector: the signals (dict) at the first m record times, or None
        where the engine failed (diverged) at that point. timestep [s] / rtol: instead of the
        scenario's MuJoCo timestep / the fit's rtol (the accuracy check at the optimum)."""
        tq = self.tbar[:m]
        t_end = float(tq[-1])
        built = [self.space.build(vec, n) for vec in vectors]
        self.runs += len(built)
        self.work += len(built) * self.steps(t_end)
        if self.work > self.budget:
            raise InputError(f"the fit has spent {self.work:.3g} integration steps in {self.runs} engine runs and is "
                             f"not done; at most {self.budget:.3g} are allowed for a fit as a whole ({self.why})",
                             "--max-iter", None)
        if self.table:
            return [self._table(b, tq, t_end, rtol or self.rtol) for b in built]
        if self.engine.startswith("mujoco"):
            return self._mujoco(built, tq, t_end, timestep)
        return [self._scipy(b, tq, t_end, rtol or self.rtol) for b in built]

    def _table(self, built, tq, t_end, rtol):
        """The pendulum on the shake table (the registry's table mounting of the scipy engines) on the scenario's
        output grid, its force (``TableRecord``) and angle read at the record's times (the grid's own times for
        a record of the liquid engine at the same dt_out: the interpolation is exact there)."""
        from sloshval.engines.registry import simulate  # noqa: PLC0415  (defers the engines)

        params, x0, v0 = built
        sc = self.space.scenario
        dt = sc.dt_out
        span = dt * math.ceil(t_end / dt - 1e-9)
        opts = dict(sc.options.as_dict(), scipy_rtol=rtol, scipy_atol=rtol * 0.1)
        try:
            tr = simulate(params, x0, v0, span, engine=self.engine, excitation=sc.excitation, dt_out=dt,
                          scale=sc.scale, tank=sc.tank, liquid=sc.liquid, **opts)
        except EngineError:
            return None
        rec = tr.meta["shake_table"]
        out = {}
        for name in self.names:
            if name == "force":
                out[name] = np.interp(tq, tr.t, rec.columns["force"])
            elif name == "theta":
                out[name] = np.interp(tq, tr.t, params.theta0 * tr.x[:, 0])
            elif name == "x1":
                out[name] = np.interp(tq, tr.t, tr.x[:, 0])
            else:  # refused when the fit is set up (sloshval.fitting.core)
                raise EngineError(f"signal {name!r} on a shake table")
        return out

    def _scipy(self, built, tq, t_end, rtol):
        from sloshval.engines.scipy import simulate_scipy  # noqa: PLC0415  (defers scipy)

        params, x0, v0 = built
        sc = self._scenario(params, x0, v0, t_end)
        inertia = sc.option("scipy_inertia")
        if inertia == "paper":
            given = params
        else:  # the rig's own small rod and bob inertias: masses and inertias only, no dynamics
            from sloshval.engines.mujoco.engine import rig_physical_params  # noqa: PLC0415  (defers mujoco)

            given = rig_physical_params(sc.physical, sc.scale, inertia)
        acc_h = 1e-4
        t_eval = tq
        if "a_tank" in self.names:
            # x'' by central differences of the velocity at t +- h, one-sided at t = 0 (O(h^2) = 1e-8)
            lo, hi = np.maximum(tq - acc_h, 0.0), tq + acc_h
            t_eval = np.unique(np.concatenate([lo, tq, hi]))
        try:
            tr = simulate_scipy(given, x0, v0, float(t_eval[-1]),
                                excitation=None if sc.excitation.is_zero else sc.excitation,
                                model="eq14" if self.engine == "scipy-eq14" else "full", scale=sc.scale,
                                method=sc.option("scipy_method"), rtol=rtol, atol=rtol * 0.1,
                                t_eval=t_eval)
        except EngineError:
            return None
        acc = None
        if "a_tank" in self.names:
            def at(t):
                return np.searchsorted(tr.t, t)
            acc = (tr.v[at(hi)] - tr.v[at(lo)]) / (hi - lo)[:, None]
            tr = tr.replace(t=tr.t[at(tq)], x=tr.x[at(tq)], v=tr.v[at(tq)])
        return self._signals(tr, tq, acc)

    def _mujoco(self, built, tq, t_end, timestep):
        from sloshval.engines.mujoco.engine import Job, simulate_mujoco_batch  # noqa: PLC0415  (defers mujoco)

        sc0 = self.space.scenario
        dt = sc0.dt_out
        span = dt * math.ceil(t_end / dt - 1e-9)
        jobs = []
        for params, x0, v0 in built:
            sc = self._scenario(params, x0, v0, span)
            # tol=None: no step doubling in every run; the fit checks its own accuracy once, at the
            # optimum, by what the timestep does to the estimates (``sloshval.fitting.accuracy``)
            jobs.append(Job(params=params, x0=x0, v0=v0, t_end=span, dt_out=dt,
                            excitation=None if sc.excitation.is_zero else sc.excitation, scale=sc.scale,
                            rig="parallelogram" if self.engine == "mujoco" else "tree",
                            timestep=timestep or sc.mujoco_timestep, integrator=sc.options.mujoco_integrator,
                            tol=None))
        try:
            trajs = simulate_mujoco_batch(jobs)
        except EngineError:
            if len(jobs) == 1:
                return [None]
            out = []
            for job in jobs:  # find which job diverged: the others are still good
                try:
                    out.extend(simulate_mujoco_batch([job]))
                except EngineError:
                    out.append(None)
            trajs = out
        self.last = trajs
        res = []
        for tr in trajs:
            if tr is None:
                res.append(None)
                continue
            acc = None
            if "a_tank" in self.names:
                a = np.gradient(tr.v, tr.t, axis=0)  # second order in dt_out
                acc = np.column_stack([np.interp(tq, tr.t, a[:, 0]), np.interp(tq, tr.t, a[:, 1])])
            res.append(self._signals(tr.resample(tq), tq, acc))
        return res


class Residuals:
    """The weighted residuals (model - data) / sigma on the first m record times at exponent n, for
    a batch of scaled parameter vectors (columns); the last ``RECENT`` parameter points (per window
    and n) are kept, so that the optimiser's final point, and the optimum's residual for the
    statistics, are not run again."""

    def __init__(self, model: Model, record: Record, noise: dict, data_vec: np.ndarray, scale: np.ndarray):
        self.model, self.record, self.noise, self.data_vec, self.scale = model, record, noise, data_vec, scale
        self.size = model.tbar.size
        self.recent = {}

    #: engine runs per parameter point (one per record)
    per_point = 1

    def weighted(self, sig: dict, m: int) -> np.ndarray:
        return np.concatenate([sig[s] / self.noise[s] for s in self.record.names])

    def target(self, m: int) -> np.ndarray:
        """The weighted data on the first m record times, in the residuals' order."""
        idx = np.concatenate([np.arange(m) + k * self.size for k in range(len(self.record.names))])
        return self.data_vec[idx]

    def at(self, m: int, n: int):
        """The residual function Z (p x c, scaled) -> (residuals x c) on the window m at n;
        ``resid.runs`` counts the engine runs it made."""
        target = self.target(m)
        recent, scale, p = self.recent, self.scale, self.scale.size

        def resid(Z):
            Z = np.asarray(Z, float).reshape(p, -1)
            out = np.empty((target.size, Z.shape[1]))
            keys = [(m, n, Z[:, c].tobytes()) for c in range(Z.shape[1])]
            got = {key: recent[key] for key in keys if key in recent}  # copied before any eviction below
            todo = list(dict.fromkeys(key for key in keys if key not in got))  # (a column given twice runs once)
            cols = {key: c for c, key in reversed(list(enumerate(keys)))}
            sigs = self.model.evaluate([Z[:, cols[key]] * scale for key in todo], m, n) if todo else []
            resid.runs += len(todo) * self.per_point
            for key, sig in zip(todo, sigs):
                # a point where the engine diverged gets a residual far above any fit's, so the
                # optimiser steps back from it
                got[key] = recent[key] = np.full(target.size, 1e6) if sig is None else self.weighted(sig, m) - target
                while len(recent) > RECENT:
                    del recent[next(iter(recent))]
            for c, key in enumerate(keys):
                out[:, c] = got[key]
            return out
        resid.runs = 0
        return resid


class JointModel:
    """The Models of several records (each on the scenario under its record's own excitation) for one
    parameter vector: ``evaluate`` takes m as one window end per record and gives, per vector, the list of
    the records' signals (None where any record's run failed). The fit's step budget (``work``, ``budget``,
    ``steps``: one function of t_end per record) counts every record's runs."""

    def __init__(self, models: list):
        self.models = list(models)
        first = self.models[0]
        self.engine, self.rtol, self.space = first.engine, first.rtol, first.space
        self.runs = 0
        self.work = 0.0
        self.budget = math.inf
        self.steps = [lambda t_end: 0.0 for _ in self.models]  #: per record (set by ``sloshval.fitting.core``)
        self.why = ""

    @property
    def last(self) -> list:
        """The first record's MuJoCo trajectories of the last ``evaluate`` (the accuracy check reads its timestep)."""
        return self.models[0].last

    def evaluate(self, vectors, m, n: int, *, timestep: float | None = None, rtol: float | None = None) -> list:
        vectors = list(vectors)
        active = [(k, mod, int(mk)) for k, (mod, mk) in enumerate(zip(self.models, m)) if mk > 0]
        self.runs += len(vectors) * len(active)
        self.work += len(vectors) * sum(self.steps[k](float(mod.tbar[mk - 1])) for k, mod, mk in active)
        if self.work > self.budget:
            raise InputError(f"the fit has spent {self.work:.3g} integration steps in {self.runs} engine runs and is "
                             f"not done; at most {self.budget:.3g} are allowed for a fit as a whole ({self.why})",
                             "--max-iter", None)
        out = [[{s: np.empty(0) for s in mod.names} for mod in self.models] for _ in vectors]
        for k, mod, mk in active:
            for j, sig in enumerate(mod.evaluate(vectors, mk, n, timestep=timestep, rtol=rtol)):
                if out[j] is not None:
                    out[j][k] = sig
                if sig is None:
                    out[j] = None
        return out


class JointResiduals(Residuals):
    """The records' weighted residuals concatenated in the records' order (each weighted by its own noise
    estimates), on the window m (one end per record), for one parameter vector."""

    def __init__(self, model: JointModel, parts: list, scale: np.ndarray):
        self.model, self.parts, self.scale = model, list(parts), scale
        self.data_vec = np.concatenate([p.data_vec for p in self.parts])
        self.recent = {}
        self.per_point = len(self.parts)

    def weighted(self, sig: list, m) -> np.ndarray:
        return np.concatenate([p.weighted(s, mk) for p, s, mk in zip(self.parts, sig, m)])

    def target(self, m) -> np.ndarray:
        return np.concatenate([p.target(int(mk)) for p, mk in zip(self.parts, m)])
