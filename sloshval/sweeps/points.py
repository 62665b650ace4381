"""One point of a sweep: its job (the scenario at the point's values, where it starts, the
settle and measured samples), what it reports (x1_max, rms, impacts, the Poincare section and
its period, diverged) and how each engine runs it (scipy one point at a time, MuJoCo in batches)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sloshval.core.errors import EngineError
from sloshval.inputs.excitation.analytic import excitation_period
from sloshval.inputs.scenario import Scenario
from sloshval.sweeps.paths import set_value
from sloshval.sweeps.plan import ChainSpec
from sloshval.sweeps.rules import PERIOD_DISTINCT, PERIOD_FLOOR, PERIOD_MAX, PERIOD_TOL

__all__ = ["PointJob", "point_job", "point_metrics", "section_period", "run_scipy_point", "run_mujoco_points",
           "chain_step", "run_liquid_point", "liquid_force"]


@dataclass
class PointJob:
    scenario: Scenario  #: the scenario at this point's values
    x0: tuple
    v0: tuple
    start: str  #: where the point started: "previous" point or "scenario"
    dt: float
    n_settle: int
    n_measure: int
    per_period: int | None  #: samples per forcing period (None: not periodic)
    timestep: float | None = None  #: MuJoCo: the step [s] this point runs on (None: the chain's default)
    #: the liquid engine: the previous point's final liquid and rods (``LiquidState``), where this one starts
    liquid_state: object | None = None

    @property
    def t_end(self) -> float:
        return (self.n_settle + self.n_measure) * self.dt


def point_job(spec: ChainSpec, index: int, x0, v0, start: str, step: tuple | None = None) -> PointJob:
    """The job of the chain's point ``index``. ``step``: (timestep [s], steps per sample) the chain
    keeps (--tol: chosen on its first point): a periodic point's sampling is then fitted to the
    step, K = ceil(T / (nsub h)) samples per period, and the point runs on T / (K nsub), within
    a factor K / (K + 1) of h, never above it, every sample on a step (samples off the steps
    would give RK4 a first-order error). Without ``step``: K = ceil(T / dt_out)."""
    sc = spec.scenario
    for path, v in spec.outer:
        sc = set_value(sc, path, v)
    sc = set_value(sc, spec.swept, spec.values[index])
    T = excitation_period(sc.excitation)
    timestep = None
    if T is not None and spec.measure_time is None:
        if step is None:
            K = max(1, int(math.ceil(T / sc.dt_out - 1e-9)))
        else:
            h, nsub = step
            w = sc.params.to_physical(sc.scale).time_scale
            # (nsub h is at most the first point's interval, so T / K stays within dt_out)
            K = max(1, int(math.ceil(T / (nsub * h * w) - 1e-9)))
            timestep = T / (K * nsub * w)
        dt, ns, nm, per = T / K, spec.settle * K, spec.measure * K, K
    else:
        dt = sc.dt_out
        ns = int(round((spec.settle_time or 0.0) / dt))
        nm = max(1, int(round(spec.measure_time / dt)))
        per = None
        if step is not None:
            timestep = step[0]  # (the sampling interval is the scenario's: the step was fitted to it)
    job = PointJob(scenario=sc, x0=tuple(x0), v0=tuple(v0), start=start, dt=dt, n_settle=ns, n_measure=nm,
                    per_period=per, timestep=timestep)
    return job


def liquid_force(job: PointJob, x: np.ndarray) -> np.ndarray | None:
    """The horizontal force [N] the liquid exerts on the tank over the measured window, from positions alone, the
    same for every engine of a [tank] scenario (None without a [tank]):

        F = m_liq F_x - m_liq d^2/dt^2 (x_c + x_cm),   x_c = L sin(theta0 x2),   m_liq x_cm = m l sin(theta0 x1)

    the momentum balance of the liquid (its centre of mass at x_c + x_cm; for the pendulum model m_liq x_cm is the
    pendulum's m l sin(theta), for the liquid engine the definition of its equivalent angle). Second differences
    of the samples (interior points, O(dt^2))."""
    sc = job.scenario
    if getattr(sc, "tank", None) is None or x.shape[0] < 3:
        return None
    p = sc.physical
    m_liq = float(sc.tank["model"]["m_liquid"])
    ts = p.time_scale
    dt = job.dt / ts  # s
    centre = p.L * np.sin(p.theta0 * x[:, 1]) + p.m * p.l / m_liq * np.sin(p.theta0 * x[:, 0])
    acc = (centre[2:] - 2.0 * centre[1:-1] + centre[:-2]) / dt**2
    t_bar = (job.n_settle + np.arange(1, x.shape[0] - 1)) * job.dt
    fx = 0.0 if sc.excitation.is_zero else sc.excitation.force_array(t_bar)[:, 0] * p.g * p.theta0
    return m_liq * (fx - acc)


def point_metrics(spec: ChainSpec, job: PointJob, x: np.ndarray | None, error: str | None) -> dict:
    """Point metrics over the measured window x (n_measure + 1 samples, (x1, x2)); ``x2_phase`` [rad] and
    ``x2_first_harmonic`` the phase (of cos) and amplitude of x2's component at the forcing frequency relative to
    the forcing's own phase (periodic points); ``force_max`` [N] the largest |liquid_force| ([tank] scenarios)."""
    out = {"x1_max": math.nan, "x2_max": math.nan, "x1_rms": math.nan, "x2_rms": math.nan, "impacts": 0,
           "poincare": [], "period": None, "diverged": True, "error": error or "", "x2_phase": math.nan,
           "x2_first_harmonic": math.nan, "force_max": math.nan}
    if x is None:
        return out
    if not np.all(np.isfinite(x)):
        out["error"] = "non-finite state"
        return out
    peak = np.max(np.abs(x), axis=0)
    if np.any(peak > spec.bound):
        out["error"] = f"|x| reached {float(np.max(peak)):.4g} > bound {spec.bound:g}"
        return out
    a1 = np.abs(x[:, 0])
    out.update(x1_max=float(peak[0]), x2_max=float(peak[1]),
               x1_rms=float(np.sqrt(np.mean(x[:-1, 0] ** 2))), x2_rms=float(np.sqrt(np.mean(x[:-1, 1] ** 2))),
               impacts=int(np.count_nonzero((a1[:-1] < 1.0) & (a1[1:] >= 1.0))), diverged=False, error="")
    if job.per_period is not None:
        section = x[::job.per_period, 0]
        out["poincare"] = [float(s) for s in section]
        out["period"] = section_period(section, float(peak[0]))
        # the window starts on a whole number of forcing periods: its first Fourier coefficient at the forcing
        K = job.per_period
        n = ((x.shape[0] - 1) // K) * K
        c = np.sum(x[:n, 1] * np.exp(-2j * np.pi * np.arange(n) / K)) * 2.0 / n
        out["x2_phase"], out["x2_first_harmonic"] = float(np.angle(c)), float(np.abs(c))
    force = liquid_force(job, x)
    if force is not None:
        out["force_max"] = float(np.max(np.abs(force)))
    return out


def section_period(section: np.ndarray, scale: float) -> int | None:
    """The smallest k <= PERIOD_MAX for which the section repeats every k periods within
    PERIOD_TOL * max(scale, PERIOD_FLOOR), its k points distinct (PERIOD_DISTINCT); else None."""
    tol = PERIOD_TOL * max(float(scale), PERIOD_FLOOR)
    M = section.size - 1
    nearest = math.inf  # the smallest difference j < k periods apart seen so far
    for k in range(1, PERIOD_MAX + 1):
        if M < 2 * k:
            break
        d = float(np.max(np.abs(section[k:] - section[:-k])))
        if d <= tol:
            return k if nearest > PERIOD_DISTINCT * tol else None
        nearest = min(nearest, d)
    return None


# ---------------------------------------------------------------- engines
def run_scipy_point(spec: ChainSpec, job: PointJob):
    """(measured window x, final (x, v)) or raises EngineError; the Pinocchio engines too (DOP853, one
    point at a time, as scipy)."""
    sc = job.scenario
    idx = np.arange(job.n_settle, job.n_settle + job.n_measure + 1)
    if spec.engine.startswith("pinocchio"):
        from sloshval.engines.pinocchio import simulate_pinocchio  # noqa: PLC0415  (defers pinocchio: sloshval.engines.pinocchio loads it)

        traj = simulate_pinocchio(sc.params, job.x0, job.v0, job.t_end, dt_out=job.dt,
                                  excitation=None if sc.excitation.is_zero else sc.excitation,
                                  rig="tree" if spec.engine == "pinocchio-tree" else "parallelogram", scale=sc.scale,
                                  rtol=sc.option("pinocchio_rtol"), atol=sc.option("pinocchio_atol"),
                                  t_eval=idx * job.dt)
        return traj.x, (tuple(traj.x[-1]), tuple(traj.v[-1]))
    from sloshval.engines.scipy import simulate_scipy  # noqa: PLC0415  (defers scipy: sloshval.engines.scipy loads it)

    params = sc.params
    if sc.option("scipy_inertia") != "paper":  # the small inertias of that MuJoCo rig (read from its model)
        from sloshval.engines.mujoco.engine import rig_physical_params  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

        params = rig_physical_params(sc.params, sc.scale, sc.option("scipy_inertia"))
    traj = simulate_scipy(params, job.x0, job.v0, job.t_end, dt_out=job.dt,
                    excitation=None if sc.excitation.is_zero else sc.excitation,
                    model="full" if spec.engine == "scipy" else "eq14", scale=sc.scale,
                    method=sc.option("scipy_method"), rtol=sc.option("scipy_rtol"), atol=sc.option("scipy_atol"),
                    t_eval=idx * job.dt)
    return traj.x, (tuple(traj.x[-1]), tuple(traj.v[-1]))


def run_liquid_point(spec: ChainSpec, job: PointJob):
    """(measured window x, final (x, v), the final ``LiquidState``, the liquid's own metrics: ``eta_max_over_h``
    and ``bore``) of the liquid engine: a point that starts from
    the previous one starts from its whole liquid (depths and velocities of every cell) and rods, not from the
    paper's coordinates alone."""
    from sloshval.engines.liquid.engine import simulate_shallow_water  # noqa: PLC0415  (defers Clawpack)

    sc = job.scenario
    idx = np.arange(job.n_settle, job.n_settle + job.n_measure + 1)
    traj = simulate_shallow_water(sc.physical, sc.params, sc.tank, sc.liquid, job.x0, job.v0, job.t_end,
                                  dt_out=job.dt, excitation=None if sc.excitation.is_zero else sc.excitation,
                                  initial_liquid=job.liquid_state)
    rec = traj.meta["liquid"]
    h = rec.surface[idx]
    extra = {"eta_max_over_h": float(np.max(np.abs(h - rec.depth)) / rec.depth),
             # a jump of 5 % of the depth between two neighbouring cells: a captured bore (a smooth wave's slope
             # over one cell is some 1e-3 of the depth at the engine's grids)
             "bore": bool(np.max(np.abs(np.diff(h, axis=1))) > 0.05 * rec.depth)}
    return traj.x[idx], (tuple(traj.x[-1]), tuple(traj.v[-1])), traj.meta["final_state"], extra


def engine_rig(engine: str) -> str:
    """The MuJoCo rig of a sweep engine."""
    return "tree" if engine == "mujoco-tree" else "parallelogram"


def mujoco_job(spec: ChainSpec, job: PointJob, timestep: float | None = None) -> dict:
    """The ``simulate_mujoco_batch`` job of one point; ``timestep``: the chain's chosen one (--tol)."""
    sc = job.scenario
    if timestep is None:
        timestep = job.timestep
    if timestep is None:
        timestep = spec.timestep if spec.timestep is not None else sc.mujoco_timestep
    out = {"params": sc.params, "x0": job.x0, "v0": job.v0, "t_end": job.t_end, "dt_out": job.dt,
           "excitation": None if sc.excitation.is_zero else sc.excitation, "scale": sc.scale,
           "rig": engine_rig(spec.engine), "timestep": timestep, "integrator": sc.options.mujoco_integrator}
    if spec.tol is not None:
        out["tol"] = spec.tol  # each point still checks its own hardest stretch at the accuracy asked
    return out


def chain_step(job: PointJob, h: float) -> tuple[float, int]:
    """(timestep [s], steps per sample) of a chain whose first point ``job`` runs on about ``h``:
    h lowered to the nearest divisor of that point's sampling interval (--tol's step already is
    one); the chain's later points fit their sampling to it (``point_job``)."""
    interval = job.dt / job.scenario.params.to_physical(job.scenario.scale).time_scale
    nsub = max(1, int(math.ceil(interval / h - 1e-9)))
    return interval / nsub, nsub


def mujoco_batch(batch: list[dict], nthread: int) -> list:
    """Trajectories of one batch; on a failure each job alone, to tell which (its EngineError)."""
    from sloshval.engines.mujoco.engine import simulate_mujoco_batch  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

    try:
        return simulate_mujoco_batch(batch, nthread=nthread)
    except EngineError:
        out = []
        for b in batch:
            try:
                out.append(simulate_mujoco_batch([b], nthread=1)[0])
            except EngineError as exc:
                out.append(exc)
        return out


def point_result(job: PointJob, tr):
    """(measured window x, final (x, v), meta) of a point's trajectory, or its EngineError."""
    if isinstance(tr, Exception):
        return tr
    n = job.n_measure + 1
    return tr.x[-n:], (tuple(tr.x[-1]), tuple(tr.v[-1])), tr.meta


def run_mujoco_points(specs: list[ChainSpec], jobs: list[PointJob], nthread: int, timesteps=None):
    """One lockstep step: every job in one batch (``timesteps``: each chain's chosen one, or None)."""
    timesteps = timesteps or [None] * len(jobs)
    batch = [mujoco_job(s, job, h) for s, job, h in zip(specs, jobs, timesteps)]
    return [point_result(job, tr) for job, tr in zip(jobs, mujoco_batch(batch, nthread))]
