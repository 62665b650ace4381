"""MuJoCo jobs: what one rollout is asked (``Job``), and the same checked and compiled (``Prepared``).

``prepare`` checks a job's inputs (each refusal names the field and echoes the value), plans its
steps (``sloshval.engines.mujoco.steps``), chooses the passive path (the compiled plugin where
it can run the job, else the Python callback) and compiles the rig at the timestep and, for
the step-doubling check, at twice it. ``to_trajectory`` turns a prepared job's recorded state
into a ``Trajectory`` in paper coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sloshval.core.errors import InputError
from sloshval.core.options import check_integrator
from sloshval.engines.mujoco.model import build_spec, check_rig, rig_physical_from_model
from sloshval.engines.mujoco.native import native_status
from sloshval.engines.mujoco.passive import native_config
from sloshval.engines.mujoco.steps import DEFAULT_TOL, MAX_STEPS, MJ_INTEGRATOR, check_steps, reach_amplitude, step_plan
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams, PhysicalParams, Scale
from sloshval.model.trajectory import Trajectory, output_grid

__all__ = ["Job", "Prepared", "prepare", "as_physical", "to_trajectory", "wall_joint", "FIXED_TANK_RIGS"]

#: the runs whose tank is held (the rod joint removed, the pendulum's joint alone): the wall alone, and the
#: shake table (its acceleration the excitation field)
FIXED_TANK_RIGS = ("wall", "table")


def as_physical(params, scale: Scale) -> PhysicalParams:
    if isinstance(params, PhysicalParams):
        return params
    if isinstance(params, DimensionlessParams):
        if not isinstance(scale, Scale):
            raise TypeError(f"`scale` must be a Scale, got {type(scale).__name__}")
        return params.to_physical(scale)
    raise TypeError(f"`params` must be DimensionlessParams or PhysicalParams, got {type(params).__name__}")



def _check_pair(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise InputError(f"`{name}` must be two finite numbers (x1, x2), got {value!r}")
    return arr


def _check_native(native):
    if native not in (None, True, False):
        raise InputError(f"`native` must be None (native if available), True or False, got {native!r}")


@dataclass
class Job:
    """One rollout: parameters, initial state (paper coordinates), span and excitation."""

    params: object
    x0: tuple = (0.0, 0.0)
    v0: tuple = (0.0, 0.0)
    t_end: float = 10.0
    dt_out: float = 0.05
    excitation: object = None
    scale: Scale = DEFAULT_SCALE
    rig: str | None = None
    timestep: float | None = None
    tol: float | None = DEFAULT_TOL
    integrator: str = "RK4"  #: one of ``sloshval.core.options.MUJOCO_INTEGRATORS``


@dataclass
class Prepared:
    model: mujoco.MjModel
    rig: str
    physical: PhysicalParams  #: what the rig has (read back from the model)
    excitation: object
    grid: np.ndarray
    timestep: float
    nsub: int
    passive: str  #: "native" or "python"
    passive_note: str
    y0: np.ndarray  #: theta, phi, dtheta, dphi
    tol: float | None = None  #: None: no error estimate
    coarse: mujoco.MjModel | None = None  #: the same rig at twice the timestep (step doubling)
    default_step: bool = False  #: the timestep follows the wall (``wall_timestep``)
    amplitude: float = 1.0  #: the wall amplitude the timestep was chosen for
    integrator: str = "RK4"  #: MuJoCo's integrator (``MUJOCO_INTEGRATORS``)
    timestep_given: float | None = None  #: the timestep asked for, before it was lowered to a divisor
    meta: dict = field(default_factory=dict)

    @property
    def nsteps(self) -> int:
        return (self.grid.size - 1) * self.nsub

    @property
    def check_steps(self) -> int:
        """Steps of the first stretch that step doubling checks (even; 0: none)."""
        if self.coarse is None:
            return 0
        return check_steps(self.timestep * self.physical.time_scale, float(self.grid[-1]), self.nsteps)


def _check_tol(tol):
    if tol is None or tol is False:
        return None
    if isinstance(tol, bool) or not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise InputError(f"`tol` must be a finite number > 0 (the error allowed in the state, paper coordinates) or "
                         f"None (no estimate), got {tol!r}")
    return float(tol)


def _check_span(excitation, t_end: float) -> None:
    """An excitation defined on a finite span (a table) must cover the run: refused before it starts."""
    span = getattr(excitation, "span", None)
    if excitation is None or span is None:
        return
    lo, hi = span()
    if math.isfinite(lo) or math.isfinite(hi):
        excitation.force(0.0)  # each raises the excitation's own message when outside its span
        excitation.force(float(t_end))


def prepare(params, x0, v0, t_end, dt_out, excitation, rig, timestep, scale, native, wall_only=False,
             tol=DEFAULT_TOL, amplitude=None, integrator="RK4", fixed_tank=False) -> Prepared:
    """Check and compile one job. ``wall_only``: gravity off and the rod joint removed (the wall alone);
    ``fixed_tank``: the rod joint removed, gravity kept: the tank held still, as on a shake table whose
    acceleration comes in as the excitation field (``simulate_mujoco_table``)."""
    check_rig(rig)
    check_integrator("`integrator`", integrator)
    _check_native(native)
    tol = _check_tol(tol)
    physical = as_physical(params, scale)
    x0a, v0a = _check_pair("x0", x0), _check_pair("v0", v0)
    grid = output_grid(t_end, dt_out)
    _check_span(excitation, t_end)
    if amplitude is None:
        amplitude = reach_amplitude(physical, x0a, v0a)
    dt, nsub = step_plan(physical, dt_out, timestep, rig, amplitude, integrator)
    if (grid.size - 1) * nsub > MAX_STEPS:
        raise InputError(f"the run needs {(grid.size - 1) * nsub} {integrator} steps of {dt:.3g} s (t_end {t_end!r}, n "
                         f"{physical.n}): more than {MAX_STEPS}; shorten `t_end` or give a larger `timestep`")
    cfg, note = None, ""
    if native is not False:
        ok, reason = native_status()
        if ok:
            cfg = native_config(physical, excitation)
            if cfg is None:
                note = (f"excitation kind {getattr(excitation, 'kind', type(excitation).__name__)!r} is not evaluated "
                        f"by the native plugin: Python callback, one thread")
        else:
            note = reason
        if native is True and cfg is None:
            raise InputError(f"`native=True` but the native path cannot run this job: {note}")

    def compile_at(step):
        spec = build_spec(physical, rig, step, cfg)
        spec.option.integrator = getattr(mujoco.mjtIntegrator, MJ_INTEGRATOR[integrator])
        if wall_only or fixed_tank:
            if wall_only:
                spec.option.gravity = [0.0, 0.0, 0.0]
            spec.delete(spec.joint("rod"))
            spec.text("sloshval_theta").data = "pendulum:1"
        return spec.compile()

    model = compile_at(dt)
    coarse = compile_at(2.0 * dt) if tol is not None else None
    if fixed_tank:  # what the rig's bodies are, read back from the rig with its rod joint
        rig_phys = _rig_physical(build_spec(physical, rig, dt, None).compile(), physical, rig)
    else:
        rig_phys = _rig_physical(model, physical, rig) if not wall_only else physical
    w = physical.time_scale
    th0 = physical.theta0
    y0 = np.array([x0a[0] * th0, x0a[1] * th0, v0a[0] * th0 * w, v0a[1] * th0 * w])
    return Prepared(model=model, rig=rig, physical=rig_phys, excitation=excitation, grid=grid, timestep=dt,
                     nsub=nsub, passive="native" if cfg is not None else "python", passive_note=note, y0=y0,
                     tol=tol, coarse=coarse, default_step=timestep is None, amplitude=float(amplitude),
                     integrator=integrator, timestep_given=None if timestep is None else float(timestep))


#: rig_physical_from_model per (PhysicalParams, rig): a rig's bodies depend on those alone (not on
#: the timestep or the excitation), and reading them back costs a few MjData (milliseconds each).
_RIG_PHYSICAL: dict = {}


def _rig_physical(model: mujoco.MjModel, physical: PhysicalParams, rig: str) -> PhysicalParams:
    key = (physical, rig)
    if key not in _RIG_PHYSICAL:
        if len(_RIG_PHYSICAL) > 512:
            _RIG_PHYSICAL.clear()
        _RIG_PHYSICAL[key] = rig_physical_from_model(model)
    return _RIG_PHYSICAL[key]


def to_trajectory(job: Prepared, y: np.ndarray, tilt: np.ndarray | None, wall_s: float, source: str) -> Trajectory:
    P = job.physical
    w, th0 = P.time_scale, P.theta0
    meta = {"timestep": job.timestep, "steps_per_sample": job.nsub, "integrator": job.integrator, "rig": job.rig,
            "passive": job.passive, "wall_s": wall_s, "timestep_rule": "wall" if job.default_step else "given",
            "wall_amplitude": job.amplitude}
    if job.timestep_given is not None and not job.default_step:
        meta["timestep_given"] = job.timestep_given
    meta.update(job.meta)
    if job.passive_note:
        meta["passive_note"] = job.passive_note
    if tilt is not None:
        meta["tank_tilt_max"] = float(np.max(np.abs(tilt)))
    return Trajectory(t=job.grid, x=y[:, :2] / th0, v=y[:, 2:] / (th0 * w), source=source, params=P.to_dimensionless(),
                      physical=P, excitation=job.excitation, message="", meta=meta)



def wall_joint(m):
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "pendulum")
    return int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])
