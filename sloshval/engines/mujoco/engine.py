"""The MuJoCo engine: rollouts of the MJCF rigs, returned as ``Trajectory`` in paper coordinates.

Engine names: ``mujoco`` (the parallelogram rig of Fig. 2, ``models/rig.xml``) and
``mujoco-tree`` (the reduced tree rig, ``models/rig_tree.xml``). MuJoCo knows the rig only
through its MJCF geometry and masses; the wall force, the localised damping and the
excitation field enter in the passive stage (``sloshval.engines.mujoco.passive``), through the
compiled plugin when it is built and the excitation is one it evaluates, else through the
Python callback. Integrator RK4.

Accuracy of the default timesteps (measured against the scipy full equations given the
rig's own inertias, ``rig_physical_params``; paper default set, x1(0) = 1.1, 10 periods):
see ``DEFAULT_TIMESTEP``.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco import rollout as _rollout

from sloshval.core.errors import AccuracyWarning, EngineError
from sloshval.engines.mujoco.model import (
    SOURCES,
    build_model,
    build_spec,
    check_rig,
    read_state,
    rig_physical_from_model,
    set_state,
    tank_tilt,
    wall_declaration,
)
from sloshval.engines.mujoco.native import native_available, native_status
from sloshval.engines.mujoco.passive import native_config, python_passive
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams, PhysicalParams, Scale
from sloshval.model.trajectory import Trajectory, output_grid

__all__ = ["simulate_mujoco", "simulate_mujoco_batch", "simulate_wall_only", "rig_physical_params",
           "native_available", "native_status", "DEFAULT_TIMESTEP", "DEFAULT_TOL", "Job",
           "output_grid", "step_plan", "wall_timestep", "accuracy_timestep", "reach_amplitude"]

#: Largest default RK4 timestep [s] per rig: what the rig's own (linear) dynamics allow at the
#: stated accuracy. Measured on the paper's default set (n = 6, theta0 = 0.1, scale M = 2 kg,
#: L = 1 m), x1(0) = 1.1, t_bar = 0..60, against scipy DOP853 (rtol 1e-12) with the rig's
#: inertias: max state error in paper coordinates 1.0e-6 for the tree rig at 1 ms (RK4, order 4)
#: and 2.0e-6 for the parallelogram at 0.5 ms (its connect adds an error (1 - d) tc^2 with tc =
#: 2 timesteps: order 2 in the timestep). A steeper wall or a larger amplitude needs less: the
#: default is ``wall_timestep`` (at most this), see there.
DEFAULT_TIMESTEP = {"tree": 1e-3, "parallelogram": 5e-4}
#: Default tolerance on the run's own error estimate (max over the state in paper coordinates,
#: step doubling over the first stretch): a run whose estimate exceeds it warns.
DEFAULT_TOL = 1e-4
#: The first stretch [t_bar] of every run that is also integrated at twice the timestep (a
#: quarter of the run when that is shorter, at least LATE_WINDOW: at most 1/8 more steps).
ERROR_STRETCH = 10.0
#: Order of the global error in the timestep, per rig: RK4 on the tree rig; the parallelogram's
#: connect (solref time constant 2 timesteps) leaves an order-2 error (see DEFAULT_TIMESTEP).
ERROR_ORDER = {"tree": 4, "parallelogram": 2}
#: Steps per lockstep segment: every chain advances this many steps per ``mujoco.rollout`` call,
#: boundaries at fixed multiples of it in each chain's own step count (so a chain's result does
#: not depend on the others, nor on the thread count).
SEGMENT_STEPS = 4096
#: Length [t_bar] of the second step-doubling window, around a chain's largest wall amplitude
#: when that comes after the first stretch; its error counts ERROR_STRETCH / LATE_WINDOW times
#: (measured on a forced tree run over 20 t_bar: 1.3e-5 estimated for 7.4e-6 true at 0.94 ms,
#: 2.1e-4 for 1.4e-4 at 1.9 ms).
LATE_WINDOW = 1.0
#: No run plans more RK4 steps than this (a wall so steep, or a span so long, that it cannot finish).
MAX_STEPS = 2_000_000_000


#: c of ``wall_timestep``, and the largest error [state, paper coordinates] its rule gave in the
#: measurement that fixed it (tree rig, 60 t_bar from x1 = A at rest, against scipy rtol 1e-12):
#: the timestep for an error of 1e-6 at n = 6, 9, 12, 18, 24 (A = 1.1, beta = 1), at n = 12 with
#: A = 1.2 and with beta = 4 gives c = h_bar beta sqrt(2n - 1) A^(2n-2) = 0.036, 0.043, 0.050,
#: 0.041, 0.073, 0.052, 0.047: the smallest is taken.
WALL_STEP_COEF = 0.036
WALL_RULE_ERROR = 1.05e-6


def reach_amplitude(params, x0, v0) -> float:
    """The wall amplitude a free run from (x0, v0) reaches, from the wall's energy alone:
    beta A^(2n)/(2n) = beta |x1|^(2n)/(2n) + x1'^2/2 (unit inertia: the pendulum's share of the
    rig's inertia is below 1 for the paper's sets, so this errs high, towards a smaller step),
    at least 1 (the wall)."""
    n, beta = int(params.n), float(params.b / (params.L * params.m * params.g * params.theta0))
    x1, v1 = abs(float(x0[0])), abs(float(v0[0]))
    a = max(1.0, x1)
    if beta > 0 and v1 > 0:
        # (x1^(2n) + n v1^2 / beta)^(1/(2n)), in logs so that a large n does not overflow
        lx = 2 * n * math.log(x1) if x1 > 0 else -math.inf
        lv = math.log(n * v1 * v1 / beta)
        hi, lo = max(lx, lv), min(lx, lv)
        a = max(a, math.exp((hi + math.log1p(math.exp(lo - hi))) / (2 * n)))
    return a


def wall_timestep(n: int, beta: float, amplitude: float, rig: str, time_scale: float) -> float:
    """The default RK4 timestep [s] for a wall of exponent n and coefficient beta met at amplitude A.

    h_bar = c / (beta sqrt(2n - 1) A^(2n - 2)) in t_bar, at most ``DEFAULT_TIMESTEP[rig]`` (what the
    rig's linear dynamics allow). The form is the measured one: at fixed n the step that keeps
    the error at 1e-6 falls as A^(2n-2) and as 1/beta (the square of the wall's frequency
    sqrt(beta (2n-1)) A^(n-1), not the frequency), across n as sqrt(2n - 1); c (``WALL_STEP_COEF``)
    is the smallest of the measured values, so the rule's error stays at about 1e-6
    (``WALL_RULE_ERROR``) over n = 6..24.
    """
    base = DEFAULT_TIMESTEP[check_rig(rig)]
    if not beta > 0:
        return base
    a = max(1.0, float(amplitude))
    log_k = math.log(beta) + 0.5 * math.log(2 * n - 1) + (2 * n - 2) * math.log(a)
    h_bar = WALL_STEP_COEF * math.exp(-min(log_k, 700.0))
    return min(base, h_bar / time_scale)


#: ``accuracy_timestep`` grows the wall rule's timestep by at most this factor: beyond it RK4 leaves
#: its asymptotic range on the rigs' own linear modes, and a step-doubling estimate misleads.
MAX_STEP_GROWTH = 8.0


def accuracy_timestep(physical: PhysicalParams, rig: str, tol: float, amplitude: float = 1.0) -> float:
    """A first guess [s] of the timestep whose error is ``tol`` (paper coordinates): the default
    (``wall_timestep`` at ``amplitude``, error about WALL_RULE_ERROR) times
    (tol / WALL_RULE_ERROR)^(1/order), the order of the rig's global error (ERROR_ORDER), the
    factor kept within [1/MAX_STEP_GROWTH, MAX_STEP_GROWTH]. A guess only: a caller that needs
    the accuracy checks it (step doubling), as ``sloshval sweep --tol`` does."""
    beta = physical.b / (physical.L * physical.m * physical.g * physical.theta0)  # eq. (13)
    base = wall_timestep(physical.n, beta, amplitude, rig, physical.time_scale)
    grow = (float(tol) / WALL_RULE_ERROR) ** (1.0 / ERROR_ORDER.get(rig, 4))
    return base * min(MAX_STEP_GROWTH, max(1.0 / MAX_STEP_GROWTH, grow))


def step_plan(physical: PhysicalParams, dt_out: float, timestep: float | None, rig: str,
              amplitude: float = 1.0) -> tuple[float, int]:
    """(timestep [s], steps per output sample): the timestep (default ``wall_timestep`` at
    ``amplitude``) lowered to an integer divisor of the physical output interval
    dt_out / sqrt(g/l), so that samples fall on steps."""
    if timestep is None:
        beta = physical.b / (physical.L * physical.m * physical.g * physical.theta0)  # eq. (13)
        timestep = wall_timestep(physical.n, beta, amplitude, rig, physical.time_scale)
    if isinstance(timestep, bool) or not (isinstance(timestep, (int, float)) and math.isfinite(timestep)
                                          and timestep > 0):
        raise ValueError(f"`timestep` must be a finite number of seconds > 0, got {timestep!r}")
    interval = dt_out / physical.time_scale
    ratio = interval / timestep - 1e-9
    if not ratio < MAX_STEPS:
        raise ValueError(f"`timestep` {timestep!r} s is too small for `dt_out` {dt_out!r}: more than {MAX_STEPS} "
                         f"steps per output sample")
    nsub = max(1, int(math.ceil(ratio)))
    return interval / nsub, nsub


def _physical(params, scale: Scale) -> PhysicalParams:
    if isinstance(params, PhysicalParams):
        return params
    if isinstance(params, DimensionlessParams):
        if not isinstance(scale, Scale):
            raise TypeError(f"`scale` must be a Scale, got {type(scale).__name__}")
        return params.to_physical(scale)
    raise TypeError(f"`params` must be DimensionlessParams or PhysicalParams, got {type(params).__name__}")


def rig_physical_params(params, scale: Scale = DEFAULT_SCALE, rig: str = "parallelogram") -> PhysicalParams:
    """The PhysicalParams the MJCF rig built for ``params`` actually has (J_rod, J_bob included),
    read back from the compiled model: scipy with these is the exact reference for that rig."""
    check_rig(rig)
    return rig_physical_from_model(build_model(_physical(params, scale), rig))


def _check_pair(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be two finite numbers (x1, x2), got {value!r}")
    return arr


def _check_native(native):
    if native not in (None, True, False):
        raise ValueError(f"`native` must be None (native if available), True or False, got {native!r}")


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


@dataclass
class _Prepared:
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
    meta: dict = field(default_factory=dict)

    @property
    def nsteps(self) -> int:
        return (self.grid.size - 1) * self.nsub

    @property
    def check_steps(self) -> int:
        """Steps of the first stretch that step doubling checks (even; 0: none)."""
        if self.coarse is None:
            return 0
        h_bar = self.timestep * self.physical.time_scale
        span = float(self.grid[-1])
        stretch = min(ERROR_STRETCH, max(LATE_WINDOW, 0.25 * span))  # the check costs at most 1/8 of a run
        steps = min(self.nsteps, int(math.ceil(stretch / h_bar)))
        return steps - steps % 2


def _check_tol(tol):
    if tol is None or tol is False:
        return None
    if isinstance(tol, bool) or not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"`tol` must be a finite number > 0 (the error allowed in the state, paper coordinates) or "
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


def _prepare(params, x0, v0, t_end, dt_out, excitation, rig, timestep, scale, native, wall_only=False,
             tol=DEFAULT_TOL, amplitude=None) -> _Prepared:
    check_rig(rig)
    _check_native(native)
    tol = _check_tol(tol)
    physical = _physical(params, scale)
    x0a, v0a = _check_pair("x0", x0), _check_pair("v0", v0)
    grid = output_grid(t_end, dt_out)
    _check_span(excitation, t_end)
    if amplitude is None:
        amplitude = reach_amplitude(physical, x0a, v0a)
    dt, nsub = step_plan(physical, dt_out, timestep, rig, amplitude)
    if (grid.size - 1) * nsub > MAX_STEPS:
        raise ValueError(f"the run needs {(grid.size - 1) * nsub} RK4 steps of {dt:.3g} s (t_end {t_end!r}, n "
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
            raise ValueError(f"`native=True` but the native path cannot run this job: {note}")

    def compile_at(step):
        spec = build_spec(physical, rig, step, cfg)
        if wall_only:
            spec.option.gravity = [0.0, 0.0, 0.0]
            spec.delete(spec.joint("rod"))
            spec.text("sloshval_theta").data = "pendulum:1"
        return spec.compile()

    model = compile_at(dt)
    coarse = compile_at(2.0 * dt) if tol is not None else None
    rig_phys = _rig_physical(model, physical, rig) if not wall_only else physical
    w = physical.time_scale
    th0 = physical.theta0
    y0 = np.array([x0a[0] * th0, x0a[1] * th0, v0a[0] * th0 * w, v0a[1] * th0 * w])
    return _Prepared(model=model, rig=rig, physical=rig_phys, excitation=excitation, grid=grid, timestep=dt,
                     nsub=nsub, passive="native" if cfg is not None else "python", passive_note=note, y0=y0,
                     tol=tol, coarse=coarse, default_step=timestep is None, amplitude=float(amplitude))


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


def _to_trajectory(job: _Prepared, y: np.ndarray, tilt: np.ndarray | None, wall_s: float, source: str) -> Trajectory:
    P = job.physical
    w, th0 = P.time_scale, P.theta0
    meta = {"timestep": job.timestep, "steps_per_sample": job.nsub, "integrator": "RK4", "rig": job.rig,
            "passive": job.passive, "wall_s": wall_s, "timestep_rule": "wall" if job.default_step else "given",
            "wall_amplitude": job.amplitude}
    meta.update(job.meta)
    if job.passive_note:
        meta["passive_note"] = job.passive_note
    if tilt is not None:
        meta["tank_tilt_max"] = float(np.max(np.abs(tilt)))
    return Trajectory(t=job.grid, x=y[:, :2] / th0, v=y[:, 2:] / (th0 * w), source=source, params=P.to_dimensionless(),
                      physical=P, excitation=job.excitation, message="", meta=meta)


# ---------------------------------------------------------------- the one execution path
_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


def _initial_state(job: _Prepared, d: mujoco.MjData | None = None) -> np.ndarray:
    """The job's initial full physics state; ``d``: a scratch MjData of a model of the same rig
    and passive path (reset from the job's own model first), or None for a new one."""
    m = job.model
    if d is None:
        d = mujoco.MjData(m)
    else:
        mujoco.mj_resetData(m, d)
    if job.rig == "wall":
        qa, da = _wall_joint(m)
        d.qpos[qa], d.qvel[da] = job.y0[0], job.y0[2]
    else:
        set_state(m, d, job.rig, *job.y0)
    out = np.empty(mujoco.mj_stateSize(m, _STATE_SPEC))
    mujoco.mj_getState(m, d, out, _STATE_SPEC)
    return out


def _paper_state(job: _Prepared, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """(..., 4) x1, x2, x1', x2' (paper coordinates) from qpos, qvel."""
    P = job.physical
    if job.rig == "wall":
        qa, da = _wall_joint(job.model)
        y = np.zeros(qpos.shape[:-1] + (4,))
        y[..., 0], y[..., 2] = qpos[..., qa], qvel[..., da]
    else:
        y = read_state(job.model, job.rig, qpos, qvel)
    scale = np.array([1.0, 1.0, 1.0 / P.time_scale, 1.0 / P.time_scale]) / P.theta0
    return y * scale


class _Chain:
    """One job in the lockstep: its recorded samples, its position and its error estimate."""

    def __init__(self, index: int, job: _Prepared, scratch: mujoco.MjData | None = None):
        self.index, self.job = index, job
        self.scratch = scratch
        m = job.model
        self.nq, self.nv = m.nq, m.nv
        nsamp = job.grid.size
        self.qpos = np.empty((nsamp, self.nq))
        self.qvel = np.empty((nsamp, self.nv))
        self.state = _initial_state(job, scratch)
        self.qpos[0], self.qvel[0] = self.state[1:1 + self.nq], self.state[1 + self.nq:1 + self.nq + self.nv]
        self.done = 0  # steps taken
        self.steps_taken = 0  # every RK4 step run for this job: the run, its step-doubling partners
        self.coarse_states = None  # (check_steps/2, nstate) when the error is estimated
        self.diff = 0.0
        decl = wall_declaration(m)
        self.wall_qadr = np.array(decl.qpos_adr, dtype=int)
        self.wall_coefs = np.array(decl.coefs, dtype=float)
        self.wall_max = abs(float(self.qpos[0][self.wall_qadr] @ self.wall_coefs)) / job.physical.theta0
        self.wall_max_step = 0
        self.late_diff = None  # step doubling around the largest wall amplitude, when past the first stretch
        self.late_window = None

    @property
    def remaining(self) -> int:
        return self.job.nsteps - self.done

    def take(self, states: np.ndarray) -> None:
        """Record a segment of states (L, nstate): the steps done+1 .. done+L."""
        job, L, nq, nv = self.job, states.shape[0], self.nq, self.nv
        counts = self.done + 1 + np.arange(L)
        # mujoco.rollout stops a chain whose accelerations blow up (MuJoCo resets it, time restarts)
        bad = ~(np.all(np.isfinite(states[:, 1:1 + nq + nv]), axis=1)
                & (np.abs(states[:, 0] - counts * job.timestep) <= 1e-9 * np.maximum(1.0, counts * job.timestep)))
        if np.any(bad):
            k = int(np.argmax(bad))
            t_bar = float(counts[k] * job.timestep * job.physical.time_scale)
            raise EngineError(f"MuJoCo ({job.rig} rig, timestep {job.timestep:.3g} s) diverged near t_bar={t_bar:.6g}: "
                              f"non-finite or huge accelerations; a smaller `timestep` may help")
        wall = np.abs(states[:, 1 + self.wall_qadr] @ self.wall_coefs) / job.physical.theta0
        k = int(np.argmax(wall))
        if wall[k] > self.wall_max:
            self.wall_max, self.wall_max_step = float(wall[k]), self.done + 1 + k
        nsub = job.nsub
        first = self.done // nsub + 1
        last_k = (self.done + L) // nsub
        if last_k >= first:
            picked = states[np.arange(first, last_k + 1) * nsub - self.done - 1]
            self.qpos[first:last_k + 1] = picked[:, 1:1 + nq]
            self.qvel[first:last_k + 1] = picked[:, 1 + nq:1 + nq + nv]
        if self.coarse_states is not None:
            lo = self.done + 2 - self.done % 2  # the first even step count in this segment
            hi = min(self.done + L, job.check_steps)
            if hi >= lo:
                even = np.arange(lo, hi + 1, 2)
                fine = states[even - self.done - 1]
                coarse = self.coarse_states[even // 2 - 1]
                a = _paper_state(job, fine[:, 1:1 + nq], fine[:, 1 + nq:1 + nq + nv])
                b = _paper_state(job, coarse[:, 1:1 + nq], coarse[:, 1 + nq:1 + nq + nv])
                self.diff = max(self.diff, float(np.max(np.abs(a - b))))
        self.state = np.ascontiguousarray(states[-1])
        self.done += L


def _segment(remaining: int) -> int:
    """The next segment of a chain with ``remaining`` steps left: SEGMENT_STEPS while that many
    are left, then the binary digits of the rest, the largest first. A chain's boundaries follow
    from its own step count alone, and chains whose rests share a digit advance together."""
    return SEGMENT_STEPS if remaining >= SEGMENT_STEPS else 1 << (remaining.bit_length() - 1)


def _rollout_calls(pool, chains: list[_Chain], datas: list, models_of, steps_of, sink) -> None:
    """Advance chains in lockstep calls of equal length, every thread busy: all chains with a full
    segment left advance together; then, digit by digit of their rests (``_segment``), every
    chain with that digit (rests of 3000 and 1000 steps share the calls of 512, 256, 128, 32 and 8).
    ``datas``: the threads' MjData, one per thread (the group's models are of one size)."""
    active = [c for c in chains if steps_of(c) > 0]
    while active:
        length = max(_segment(steps_of(c)) for c in active)
        group = [c for c in active if _segment(steps_of(c)) == length]
        state0 = np.array([c.state if sink is None else c.coarse_state for c in group])
        out, _ = pool.rollout([models_of(c) for c in group], datas, state0, nstep=length, initial_warmstart=None)
        for c, states in zip(group, out):
            c.steps_taken += length
            if sink is None:
                c.take(states)
            else:
                sink(c, states)
        active = [c for c in active if steps_of(c) > 0]


def _estimate_coarse(pool, chains: list[_Chain], datas: list) -> None:
    """Integrate each chain's first stretch at twice its timestep (the step-doubling partner)."""
    todo = [c for c in chains if c.job.check_steps >= 2]
    for c in todo:
        c.coarse_state = c.state.copy()
        c.coarse_done = 0
        c.coarse_states = np.empty((c.job.check_steps // 2, c.state.size))

    def sink(c, states):
        L = states.shape[0]
        c.coarse_states[c.coarse_done:c.coarse_done + L] = states
        c.coarse_done += L
        c.coarse_state = np.ascontiguousarray(states[-1])

    _rollout_calls(pool, todo, datas, lambda c: c.job.coarse, lambda c: c.job.check_steps // 2 - c.coarse_done,
                   sink)


def _sample_state(c: _Chain, k: int) -> np.ndarray:
    """The full physics state at output sample k (time, qpos, qvel)."""
    m = c.job.model
    d = c.scratch if c.scratch is not None else mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.time = k * c.job.nsub * c.job.timestep
    d.qpos[:], d.qvel[:] = c.qpos[k], c.qvel[k]
    out = np.empty(mujoco.mj_stateSize(m, _STATE_SPEC))
    mujoco.mj_getState(m, d, out, _STATE_SPEC)
    return out


def _estimate_late(pool, chains: list[_Chain], datas: list) -> None:
    """Step doubling over LATE_WINDOW t_bar around the largest wall amplitude of each chain whose
    peak came after its first stretch (a forced run may reach the wall harder later on): the
    window restarts from the recorded sample before the peak at the timestep and at twice it."""
    todo = []
    for c in chains:
        job = c.job
        if job.coarse is None or c.wall_max_step <= job.check_steps:
            continue
        h_bar = job.timestep * job.physical.time_scale
        half = int(math.ceil(0.5 * LATE_WINDOW / h_bar))
        k0 = max(0, (c.wall_max_step - half) // job.nsub)
        length = min(2 * half, job.nsteps - k0 * job.nsub)
        length -= length % 2
        if length < 2:
            continue
        c.late_window = (k0 * job.nsub, length)
        c.late_start = _sample_state(c, k0)
        c.coarse_state, c.coarse_done = c.late_start.copy(), 0
        c.coarse_states = np.empty((length // 2, c.late_start.size))
        c.fine_state, c.fine_done, c.late_diff = c.late_start.copy(), 0, 0.0
        todo.append(c)
    if not todo:
        return

    def coarse_sink(c, states):
        L = states.shape[0]
        c.coarse_states[c.coarse_done:c.coarse_done + L] = states
        c.coarse_done += L
        c.coarse_state = np.ascontiguousarray(states[-1])

    def fine_sink(c, states):
        L, nq, nv = states.shape[0], c.nq, c.nv
        lo = c.fine_done + 2 - c.fine_done % 2
        even = np.arange(lo, c.fine_done + L + 1, 2)
        if even.size:
            fine, coarse = states[even - c.fine_done - 1], c.coarse_states[even // 2 - 1]
            a = _paper_state(c.job, fine[:, 1:1 + nq], fine[:, 1 + nq:1 + nq + nv])
            b = _paper_state(c.job, coarse[:, 1:1 + nq], coarse[:, 1 + nq:1 + nq + nv])
            c.late_diff = max(c.late_diff, float(np.max(np.abs(a - b))))
        c.fine_done += L
        c.coarse_state = np.ascontiguousarray(states[-1])  # _rollout_calls starts a sink's chain here

    _rollout_calls(pool, todo, datas, lambda c: c.job.coarse, lambda c: c.late_window[1] // 2 - c.coarse_done,
                   coarse_sink)
    for c in todo:
        c.coarse_state = c.late_start.copy()
    _rollout_calls(pool, todo, datas, lambda c: c.job.model, lambda c: c.late_window[1] - c.fine_done, fine_sink)


def _run_group(chains: list[_Chain], nthread: int) -> None:
    with _rollout.Rollout(nthread=nthread if nthread > 1 else 0) as pool:
        # the threads' MjData, made once for the group: its models (fine and coarse) are of one size
        datas = [mujoco.MjData(chains[0].job.model) for _ in range(max(1, nthread))]
        _estimate_coarse(pool, chains, datas)
        _rollout_calls(pool, chains, datas, lambda c: c.job.model, lambda c: c.remaining, None)
        _estimate_late(pool, chains, datas)


def _finish_estimate(chain: _Chain) -> None:
    job = chain.job
    if chain.coarse_states is None:
        return
    order = ERROR_ORDER.get(job.rig, 4)
    est = chain.diff / (2.0 ** order - 1.0)  # Richardson: the error of the finer of the two runs
    stretch = job.check_steps * job.timestep * job.physical.time_scale
    job.meta.update(error_estimate=est, error_stretch=stretch, tol=job.tol)
    where = f"over the first {stretch:.3g} t_bar"
    if chain.late_diff is not None:
        w0, wl = (v * job.timestep * job.physical.time_scale for v in chain.late_window)
        # the window's own error, counted over a stretch as long as the first one (errors of the
        # windows of a stretch add: each as large as the hardest one at most)
        late = chain.late_diff / (2.0 ** order - 1.0) * max(1.0, stretch / wl)
        job.meta.update(error_estimate_late=late, error_window=(w0, w0 + wl))
        if late > est:
            est, where = late, f"over t_bar {w0:.4g}..{w0 + wl:.4g}, around the largest wall amplitude"
            job.meta["error_estimate"] = est
    if est > job.tol:
        # Richardson's step, unless the wall rule at the amplitude reached asks for less (a coarse
        # run's estimate is not in the asymptotic range, and then understates the step needed)
        P = job.physical
        rule = wall_timestep(P.n, P.b / (P.L * P.m * P.g * P.theta0), chain.wall_max,
                             "tree" if job.rig == "wall" else job.rig, P.time_scale)
        rule *= min(1.0, (job.tol / WALL_RULE_ERROR) ** (1.0 / order))
        suggest = min(job.timestep * 0.8 * (job.tol / est) ** (1.0 / order), rule)
        job.meta["timestep_suggested"] = suggest
        if job.default_step and job.meta.get("timestep_reruns", 0) < 2:
            return  # run again at the suggested timestep (``_execute``)
        warnings.warn(f"MuJoCo ({job.rig} rig): estimated error {est:.2g} (step doubling {where}) exceeds the "
                      f"tolerance {job.tol:.2g} at timestep {job.timestep:.3g} s; a timestep of {suggest:.3g} s "
                      f"would meet it", AccuracyWarning, stacklevel=5)


def _run_rollout(jobs: list[_Prepared], nthread: int | None = None):
    """Run prepared jobs on the one path: ``mujoco.rollout`` in lockstep segments of equal length.

    Jobs on the native plugin run on ``nthread`` threads (default: one per job up to the CPU
    count) without the GIL; jobs that need the Python callback run on one thread (the callback
    takes the GIL on every call: more threads only wait for it), with the callback installed
    for them alone. Each rig runs in its own group (a rollout needs models of one size). Returns
    (qpos, qvel) per job, in order. A chain's result depends on nothing but its own job.
    """
    if nthread is None:
        nthread = min(len(jobs), os.cpu_count() or 1)
    nthread = max(1, int(nthread))
    scratch: dict = {}  # one scratch MjData per rig and passive path (initial states, restarts)
    chains = []
    for i, j in enumerate(jobs):
        key = (j.rig, j.passive)
        if key not in scratch:
            scratch[key] = mujoco.MjData(j.model)
        chains.append(_Chain(i, j, scratch[key]))
    groups: dict = {}
    for c in chains:
        groups.setdefault((c.job.passive, c.job.rig), []).append(c)
    for (passive, _rig), group in groups.items():
        if passive == "python":
            with python_passive([c.job.model for c in group] + [c.job.coarse for c in group if c.job.coarse],
                                [c.job.excitation for c in group] + [c.job.excitation for c in group if c.job.coarse],
                                [c.job.physical for c in group] + [c.job.physical for c in group if c.job.coarse]):
                _run_group(group, 1)
        else:
            _run_group(group, min(nthread, len(group)))
        for c in group:
            c.job.meta["threads"] = 1 if passive == "python" else min(nthread, len(group))
    for c in chains:
        c.job.meta["steps"] = c.steps_taken
        _finish_estimate(c)
    return [(c.qpos, c.qvel, c.wall_max) for c in chains]


def _wall_joint(m):
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "pendulum")
    return int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])


def _execute(prepared: list[_Prepared], nthread: int | None, what: str, reprepare=None):
    """Run prepared jobs. A job on the default timestep whose own error estimate exceeds its
    tolerance is run again (``reprepare``) at the timestep the estimate suggests, at most twice;
    a job on a given timestep warns instead (``_finish_estimate``)."""
    start = time.perf_counter()
    todo = list(range(len(prepared)))
    raw: list = [None] * len(prepared)
    for attempt in range(3):
        try:
            results = _run_rollout([prepared[i] for i in todo], nthread)
        except RuntimeError as exc:
            if isinstance(exc, EngineError):
                raise
            raise EngineError(f"MuJoCo {what} failed: {exc}") from exc
        again = []
        for i, (qpos, qvel, reached) in zip(todo, results):
            raw[i] = (qpos, qvel)
            job = prepared[i]
            job.meta["wall_reached"] = reached
            suggest = job.meta.get("timestep_suggested")
            if job.default_step and suggest is not None and reprepare is not None and attempt < 2:
                prepared[i] = reprepare(i, suggest)
                prepared[i].meta["timestep_reruns"] = attempt + 1
                again.append(i)
        if not again:
            break
        todo = again
    wall = time.perf_counter() - start
    for job in prepared:
        job.meta.setdefault("wall_s", wall)
    return raw, wall


def simulate_mujoco(params, x0, v0, t_end: float, dt_out: float = 0.05, excitation=None,
                    rig: str = "parallelogram", timestep: float | None = None, scale: Scale = DEFAULT_SCALE,
                    native: bool | None = None, tol: float | None = DEFAULT_TOL) -> Trajectory:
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
    Runs on ``mujoco.rollout``, as batches do. Raises EngineError on divergence.
    """
    return simulate_mujoco_batch([Job(params=params, x0=x0, v0=v0, t_end=t_end, dt_out=dt_out, excitation=excitation,
                                      scale=scale, rig=rig, timestep=timestep, tol=tol)],
                                 nthread=1, rig=rig, native=native, _single=True)[0]


def simulate_wall_only(params, x0_1: float, t_end: float, dt_out: float = 0.05, timestep: float | None = None,
                       scale: Scale = DEFAULT_SCALE, native: bool | None = None, v0_1: float = 0.0,
                       tol: float | None = DEFAULT_TOL) -> Trajectory:
    """The pendulum against the walls alone: gravity off and the rod joint removed (tank fixed).

    Only the wall force and the localised damping act, so x1 obeys
    (l^2 m + J_bob) theta0 w^2 x1'' + b x1^(2n-1) = 0 (w = sqrt(g/l), time still t_bar): the
    oscillator whose period has a closed form (``sloshval.model.wall.wall_only_period``). Built from
    the tree rig; x2 stays 0. The trajectory's ``physical`` carries the bob's inertia J_bob.
    """
    if isinstance(x0_1, bool) or not (isinstance(x0_1, (int, float)) and math.isfinite(x0_1)):
        raise ValueError(f"`x0_1` must be a finite number, got {x0_1!r}")
    job = _prepare(params, (x0_1, 0.0), (v0_1, 0.0), t_end, dt_out, None, "tree", timestep, scale, native,
                   wall_only=True, tol=tol)
    job.rig = "wall"

    def again(_i, step):
        new = _prepare(params, (x0_1, 0.0), (v0_1, 0.0), t_end, dt_out, None, "tree", step, scale, native,
                       wall_only=True, tol=tol)
        new.default_step = True
        new.rig = "wall"
        return new

    jobs = [job]
    (qpos, qvel), = _execute(jobs, 1, "(wall only)", again)[0]
    job = jobs[0]
    m = job.model
    pend = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pendulum")
    inertia = float(m.body_mass[pend] * np.sum(m.body_ipos[pend] ** 2) + m.body_inertia[pend][1])
    physical = job.physical.replace(J_bob=inertia - job.physical.m * job.physical.l ** 2)
    job.physical = physical
    qa, da = _wall_joint(m)
    y = np.zeros((job.grid.size, 4))
    y[:, 0], y[:, 2] = qpos[:, qa], qvel[:, da]
    traj = _to_trajectory(job, y, None, job.meta.get("wall_s", 0.0), "mujoco-wall")
    meta = dict(traj.meta, rig="tree", pendulum_inertia=inertia, gravity=0.0, tank="fixed")
    return traj.replace(meta=meta)


# ---------------------------------------------------------------- batches
def _as_job(item, defaults: dict) -> Job:
    if isinstance(item, Job):
        job = item
    elif isinstance(item, dict):
        unknown = set(item) - set(Job.__dataclass_fields__)
        if unknown:
            raise ValueError(f"batch job has unknown keys {sorted(unknown)}; "
                             f"allowed: {sorted(Job.__dataclass_fields__)}")
        job = Job(**{**defaults, **item})
    else:
        raise TypeError(f"a batch job must be a Job or a dict, got {type(item).__name__}")
    return job


def simulate_mujoco_batch(jobs, nthread: int | None = None, rig: str = "parallelogram",
                          timestep: float | None = None, native: bool | None = None, scale: Scale = DEFAULT_SCALE,
                          dt_out: float = 0.05, t_end: float | None = None, tol: float | None = DEFAULT_TOL,
                          _single: bool = False) -> list[Trajectory]:
    """Many rollouts (parameter sets or initial conditions) on threads with ``mujoco.rollout``.

    ``jobs``: a list of ``Job`` or dicts with Job's fields (params, x0, v0, t_end, dt_out,
    excitation, scale, rig, timestep, tol); the keyword arguments are the defaults for fields a
    dict leaves out. Each job gets its own compiled model. All chains advance in lockstep
    segments of ``SEGMENT_STEPS`` steps on ``nthread`` threads (default one per job up to the
    CPU count), so that every thread is busy whatever the spans; a job's result does not depend
    on the other jobs or on the thread count, bit for bit (test), and equals ``simulate_mujoco``
    (which runs on this same path). Jobs that need the Python callback run on one thread.
    """
    defaults = {"rig": rig, "timestep": timestep, "scale": scale, "dt_out": dt_out, "tol": tol}
    if t_end is not None:
        defaults["t_end"] = t_end
    if nthread is not None and (isinstance(nthread, bool) or not (isinstance(nthread, int) and nthread >= 1)):
        raise ValueError(f"`nthread` must be an integer >= 1 or None, got {nthread!r}")
    spelled = [_as_job(j, defaults) for j in jobs]
    if not spelled:
        return []
    prepared = [_prepare(j.params, j.x0, j.v0, j.t_end, j.dt_out, j.excitation, j.rig or rig,
                         j.timestep if j.timestep is not None else timestep, j.scale, native, tol=j.tol)
                for j in spelled]

    def again(i, step):
        j = spelled[i]
        new = _prepare(j.params, j.x0, j.v0, j.t_end, j.dt_out, j.excitation, j.rig or rig, step, j.scale, native,
                       tol=j.tol)
        new.default_step = True
        return new

    raw, wall = _execute(prepared, nthread, "(rig)" if _single else "batch", again)
    out = []
    for job, (qpos, qvel) in zip(prepared, raw):
        y = read_state(job.model, job.rig, qpos, qvel)
        tilt = tank_tilt(job.model, job.rig, qpos) if job.rig == "parallelogram" else None
        traj = _to_trajectory(job, y, tilt, job.meta.get("wall_s", wall), SOURCES[job.rig])
        if not _single:
            traj = traj.replace(meta=dict(traj.meta, batch=len(prepared), nthread=nthread))
        out.append(traj)
    return out
