"""The MuJoCo engine: rollouts of the MJCF rigs, returned as ``Trajectory`` in paper coordinates.

Engine names: ``mujoco`` (the parallelogram rig of Fig. 2, ``models/rig.xml``) and
``mujoco-tree`` (the reduced tree rig, ``models/rig_tree.xml``). MuJoCo knows the rig only
through its MJCF geometry and masses; the wall force, the localised damping and the
excitation field enter in the passive stage (``sloshval.engines.mujoco.passive``), through the
compiled plugin when it is built and the excitation is one it evaluates, else through the
Python callback. Integrator: any of MuJoCo's (``integrator``, default RK4; ``MUJOCO_INTEGRATORS``).
On a shake table (``simulate_mujoco_table``) the tree rig's tank is held still and the table's
acceleration enters as the excitation field F_x = -X''(t) (docs/liquid.md).

The entry points are here; a job is checked and compiled in ``sloshval.engines.mujoco.jobs``,
its timestep planned and its error estimated by the rules of ``sloshval.engines.mujoco.steps``,
and every run goes through the one lockstep path of ``sloshval.engines.mujoco.rollout``.

Accuracy of the default timesteps (measured against the scipy full equations given the
rig's own inertias, ``rig_physical_params``; paper default set, x1(0) = 1.1, 10 periods):
see ``sloshval.engines.mujoco.steps.DEFAULT_TIMESTEP``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sloshval.core.errors import InputError
from sloshval.engines.mujoco.jobs import Job, as_physical, prepare, to_trajectory, wall_joint
from sloshval.engines.mujoco.model import (
    SOURCES,
    build_model,
    check_rig,
    read_state,
    rig_physical_from_model,
    tank_tilt,
)
from sloshval.engines.mujoco.passive import python_passive
from sloshval.engines.mujoco.rollout import execute
from sloshval.engines.mujoco.steps import DEFAULT_TOL
from sloshval.model.params import DEFAULT_SCALE, PhysicalParams, Scale
from sloshval.model.table_record import table_record, table_trajectory
from sloshval.model.trajectory import Trajectory

#: Job is part of the interface: ``simulate_mujoco_batch`` takes a list of them
__all__ = ["simulate_mujoco", "simulate_mujoco_batch", "simulate_wall_only", "simulate_mujoco_table",
           "rig_physical_params", "Job"]


def rig_physical_params(params, scale: Scale = DEFAULT_SCALE, rig: str = "parallelogram") -> PhysicalParams:
    """The PhysicalParams the MJCF rig built for ``params`` actually has (J_rod, J_bob included),
    read back from the compiled model: scipy with these is the exact reference for that rig."""
    check_rig(rig)
    return rig_physical_from_model(build_model(as_physical(params, scale), rig))



def simulate_mujoco(params, x0, v0, t_end: float, dt_out: float = 0.05, excitation=None,
                    rig: str = "parallelogram", timestep: float | None = None, scale: Scale = DEFAULT_SCALE,
                    native: bool | None = None, tol: float | None = DEFAULT_TOL,
                    integrator: str = "RK4") -> Trajectory:
    """Roll the MJCF rig out from (x0, v0) and return a Trajectory in paper coordinates.

    params: DimensionlessParams (with ``scale``) or PhysicalParams (its J_rod, J_bob are the
    rig's extra inertias; 0 gives the small defaults of ``sloshval.engines.mujoco.model``). x0 = (x1, x2),
    v0 = (x1', x2') and outputs at t_bar = k dt_out. ``timestep`` [s] defaults to one that
    follows the wall (``wall_timestep``: from n, beta and the amplitude the run reaches) and is
    lowered to the nearest integer divisor of dt_out / sqrt(g/l). ``native``: None uses the
    compiled plugin where it can run the job, True demands it, False uses the Python callback.
    ``tol``: the run estimates its own error by step doubling over its first ``ERROR_STRETCH``
    t_bar and warns (``AccuracyWarning``, with a timestep that would do) when the estimate
    exceeds ``tol``; None skips the estimate. The trajectory's ``physical`` is what the rig
    actually has (``rig_physical_params``); ``meta`` holds the timestep, the passive path, the
    error estimate and, for the parallelogram, the largest tank tilt [rad] seen at the samples.
    ``integrator``: MuJoCo's integrator (RK4, Euler, implicitfast, implicit); the default
    timestep rule and the step-doubling check take its order (``steps.error_order``).
    Runs on ``mujoco.rollout``, as batches do. Raises EngineError on divergence.
    """
    return simulate_mujoco_batch([Job(params=params, x0=x0, v0=v0, t_end=t_end, dt_out=dt_out, excitation=excitation,
                                      scale=scale, rig=rig, timestep=timestep, tol=tol, integrator=integrator)],
                                 nthread=1, rig=rig, native=native, _single=True)[0]


def simulate_wall_only(params, x0_1: float, t_end: float, dt_out: float = 0.05, timestep: float | None = None,
                       scale: Scale = DEFAULT_SCALE, native: bool | None = None, v0_1: float = 0.0,
                       tol: float | None = DEFAULT_TOL, integrator: str = "RK4") -> Trajectory:
    """The pendulum against the walls alone: gravity off and the rod joint removed (tank fixed).

    Only the wall force and the localised damping act, so x1 obeys
    (l^2 m + J_bob) theta0 w^2 x1'' + b x1^(2n-1) = 0 (w = sqrt(g/l), time still t_bar): the
    oscillator whose period has a closed form (``sloshval.model.wall.wall_only_period``). Built from
    the tree rig; x2 stays 0. The trajectory's ``physical`` carries the bob's inertia J_bob.
    """
    if isinstance(x0_1, bool) or not (isinstance(x0_1, (int, float)) and math.isfinite(x0_1)):
        raise InputError(f"`x0_1` must be a finite number, got {x0_1!r}")
    job = prepare(params, (x0_1, 0.0), (v0_1, 0.0), t_end, dt_out, None, "tree", timestep, scale, native,
                   wall_only=True, tol=tol, integrator=integrator)
    job.rig = "wall"

    def again(_i, step):
        new = prepare(params, (x0_1, 0.0), (v0_1, 0.0), t_end, dt_out, None, "tree", step, scale, native,
                       wall_only=True, tol=tol, integrator=integrator)
        new.default_step = True
        new.rig = "wall"
        return new

    jobs = [job]
    (qpos, qvel), = execute(jobs, 1, "(wall only)", again)[0]
    job = jobs[0]
    m = job.model
    pend = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pendulum")
    inertia = float(m.body_mass[pend] * np.sum(m.body_ipos[pend] ** 2) + m.body_inertia[pend][1])
    physical = job.physical.replace(J_bob=inertia - job.physical.m * job.physical.l ** 2)
    job.physical = physical
    qa, da = wall_joint(m)
    y = np.zeros((job.grid.size, 4))
    y[:, 0], y[:, 2] = qpos[:, qa], qvel[:, da]
    traj = to_trajectory(job, y, None, job.meta.get("wall_s", 0.0), "mujoco-wall")
    meta = dict(traj.meta, rig="tree", pendulum_inertia=inertia, gravity=0.0, tank="fixed")
    return traj.replace(meta=meta)


def _table_accelerations(job, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta'', a_bob) at every sample, from MuJoCo's own dynamics: ``mj_forward`` at the sample's time and
    state (the passive stage adds the wall law and the field -X'' there, through the plugin or the callback),
    theta'' its qacc and a_bob the bob site's horizontal acceleration (``mj_objectAcceleration`` after
    ``mj_rnePostConstraint``; MuJoCo's gravity offset lies along z and leaves the x component alone)."""
    m = job.model
    d = mujoco.MjData(m)
    _, da = wall_joint(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "bob")
    res = np.zeros(6)
    ddth = np.empty(job.grid.size)
    a_bob = np.empty(job.grid.size)
    dt_sample = job.nsub * job.timestep

    def run():
        for k in range(job.grid.size):
            d.time = k * dt_sample
            d.qpos[:], d.qvel[:] = qpos[k], qvel[k]
            mujoco.mj_forward(m, d)
            mujoco.mj_rnePostConstraint(m, d)
            mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, site, res, 0)
            ddth[k], a_bob[k] = d.qacc[da], res[3]

    if job.passive == "python":
        with python_passive([m], [job.excitation], [job.physical]):
            run()
    else:
        run()
    return ddth, a_bob


def simulate_mujoco_table(params, motion, m_liquid: float, x0, v0, t_end: float, dt_out: float = 0.05,
                          timestep: float | None = None, scale: Scale = DEFAULT_SCALE, native: bool | None = None,
                          tol: float | None = DEFAULT_TOL, integrator: str = "RK4") -> Trajectory:
    """The tree rig's pendulum in a tank on a shake table (``mujoco-tree`` on ``[liquid] mounting = "shake-table"``).

    MuJoCo knows only the MJCF: the tank is held still (the rod joint removed, gravity kept) and the table's
    acceleration enters the passive stage as the uniform field F_x = -X''(t) on the pendulum, evaluated at
    each RK4 stage's time as every excitation is (``motion.acceleration_field``: a harmonic's in closed form,
    on the native plugin; else finite differences, on the Python callback). For a translating tank this is
    the same motion as the tank driven along X(t), exactly: in the tank's frame the bob feels -m X'' and
    nothing else (eq. 8t). ``motion``: the table's ``TableMotion``; ``m_liquid`` [kg] the tank's liquid (for
    the record's force). x0, v0 in paper coordinates with x2 = v2 = 0. The `Trajectory` (x2 = asin(X/L)/theta0
    as the liquid engine writes it) has ``meta["shake_table"]``, the `TableRecord`, with theta'' and the bob's
    acceleration from MuJoCo at each sample (``_table_accelerations``)."""
    x0a, v0a = np.asarray(x0, dtype=float).reshape(-1), np.asarray(v0, dtype=float).reshape(-1)
    if x0a.shape != (2,) or v0a.shape != (2,) or x0a[1] != 0.0 or v0a[1] != 0.0:
        raise InputError(f"the shake table prescribes the tank's motion: [initial] x2 and v2 (the rods) must be 0, "
                         f"got x0 = {x0!r}, v0 = {v0!r}")
    field = motion.acceleration_field()

    def make(step):
        job = prepare(params, x0a, v0a, t_end, dt_out, field, "tree", step, scale, native, tol=tol,
                      integrator=integrator, fixed_tank=True)
        job.rig = "table"
        return job

    job = make(timestep)

    def again(_i, step):
        new = make(step)
        new.default_step = True
        return new

    jobs = [job]
    (qpos, qvel), = execute(jobs, 1, "(shake table)", again)[0]
    job = jobs[0]
    qa, da = wall_joint(job.model)
    y = np.zeros((job.grid.size, 4))
    y[:, 0], y[:, 2] = qpos[:, qa], qvel[:, da]
    traj = to_trajectory(job, y, None, job.meta.get("wall_s", 0.0), SOURCES["tree"])
    P = job.physical
    ddth, a_bob = _table_accelerations(job, qpos, qvel)
    record = table_record(job.grid / P.time_scale, motion, y[:, 0], y[:, 2], ddth, m_liquid, P.m, P.l, a_bob=a_bob,
                          info={"engine": "mujoco-tree", "field": field.describe() if field is not None else "none"})
    meta = dict(traj.meta, rig="tree", tank="held; the table's acceleration as the field F_x = -X''")
    return table_trajectory(traj.t, traj.x[:, 0], traj.v[:, 0], P, traj.params, SOURCES["tree"], motion.excitation,
                            record, "", meta)


# ---------------------------------------------------------------- batches
def _as_job(item, defaults: dict) -> Job:
    if isinstance(item, Job):
        job = item
    elif isinstance(item, dict):
        unknown = set(item) - set(Job.__dataclass_fields__)
        if unknown:
            raise InputError(f"batch job has unknown keys {sorted(unknown)}; "
                             f"allowed: {sorted(Job.__dataclass_fields__)}")
        job = Job(**{**defaults, **item})
    else:
        raise TypeError(f"a batch job must be a Job or a dict, got {type(item).__name__}")
    return job


def simulate_mujoco_batch(jobs, nthread: int | None = None, rig: str = "parallelogram",
                          timestep: float | None = None, native: bool | None = None, scale: Scale = DEFAULT_SCALE,
                          dt_out: float = 0.05, t_end: float | None = None, tol: float | None = DEFAULT_TOL,
                          integrator: str = "RK4", _single: bool = False) -> list[Trajectory]:
    """Many rollouts (parameter sets or initial conditions) on threads with ``mujoco.rollout``.

    ``jobs``: a list of ``Job`` or dicts with Job's fields (params, x0, v0, t_end, dt_out,
    excitation, scale, rig, timestep, tol, integrator); the keyword arguments are the defaults for fields a
    dict leaves out. Each job gets its own compiled model. All chains advance in lockstep
    segments of ``SEGMENT_STEPS`` steps on ``nthread`` threads (default one per job up to the
    CPU count), so that every thread is busy whatever the spans; a job's result does not depend
    on the other jobs or on the thread count, bit for bit (test), and equals ``simulate_mujoco``
    (which runs on this same path). Jobs that need the Python callback run on one thread.
    """
    defaults = {"rig": rig, "timestep": timestep, "scale": scale, "dt_out": dt_out, "tol": tol,
                "integrator": integrator}
    if t_end is not None:
        defaults["t_end"] = t_end
    if nthread is not None and (isinstance(nthread, bool) or not (isinstance(nthread, int) and nthread >= 1)):
        raise InputError(f"`nthread` must be an integer >= 1 or None, got {nthread!r}")
    spelled = [_as_job(j, defaults) for j in jobs]
    if not spelled:
        return []
    prepared = [prepare(j.params, j.x0, j.v0, j.t_end, j.dt_out, j.excitation, j.rig or rig,
                         j.timestep if j.timestep is not None else timestep, j.scale, native, tol=j.tol,
                         integrator=j.integrator)
                for j in spelled]

    def again(i, step):
        j = spelled[i]
        new = prepare(j.params, j.x0, j.v0, j.t_end, j.dt_out, j.excitation, j.rig or rig, step, j.scale, native,
                       tol=j.tol, integrator=j.integrator)
        new.default_step = True
        return new

    raw, wall = execute(prepared, nthread, "(rig)" if _single else "batch", again)
    out = []
    for job, (qpos, qvel) in zip(prepared, raw):
        y = read_state(job.model, job.rig, qpos, qvel)
        tilt = tank_tilt(job.model, job.rig, qpos) if job.rig == "parallelogram" else None
        traj = to_trajectory(job, y, tilt, job.meta.get("wall_s", wall), SOURCES[job.rig])
        if not _single:
            traj = traj.replace(meta=dict(traj.meta, batch=len(prepared), nthread=nthread))
        out.append(traj)
    return out

