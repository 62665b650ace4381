"""The one execution path of every MuJoCo run: prepared jobs rolled out with ``mujoco.rollout``.

All chains advance in lockstep segments of equal length (``SEGMENT_STEPS``, then the binary
digits of the rest), so that every thread is busy whatever the spans and a chain's result
depends on nothing but its own job. Each chain records its output samples, the largest wall
amplitude it reaches, and its own error by step doubling (``sloshval.engines.mujoco.steps``):
over its first stretch and, when the wall is met harder later, over a window around that.
``execute`` runs a list of prepared jobs and reruns a job on the default timestep whose
estimate exceeds its tolerance.
"""

from __future__ import annotations

import math
import os
import time
import warnings

import mujoco
import numpy as np
from mujoco import rollout as _rollout

from sloshval.core.errors import AccuracyWarning, EngineError
from sloshval.engines.mujoco.jobs import FIXED_TANK_RIGS, Prepared, wall_joint
from sloshval.engines.mujoco.model import read_state, set_state, wall_declaration
from sloshval.engines.mujoco.passive import python_passive
from sloshval.engines.mujoco.steps import LATE_WINDOW, SEGMENT_STEPS, error_order, richardson, suggest_timestep

__all__ = ["STATE_SPEC", "initial_state", "run_rollout", "execute"]

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


def initial_state(job: Prepared, d: mujoco.MjData | None = None) -> np.ndarray:
    """The job's initial full physics state; ``d``: a scratch MjData of a model of the same rig
    and passive path (reset from the job's own model first), or None for a new one."""
    m = job.model
    if d is None:
        d = mujoco.MjData(m)
    else:
        mujoco.mj_resetData(m, d)
    if job.rig in FIXED_TANK_RIGS:
        qa, da = wall_joint(m)
        d.qpos[qa], d.qvel[da] = job.y0[0], job.y0[2]
    else:
        set_state(m, d, job.rig, *job.y0)
    out = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
    mujoco.mj_getState(m, d, out, STATE_SPEC)
    return out


def _paper_state(job: Prepared, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """(..., 4) x1, x2, x1', x2' (paper coordinates) from qpos, qvel."""
    P = job.physical
    if job.rig in FIXED_TANK_RIGS:
        qa, da = wall_joint(job.model)
        y = np.zeros(qpos.shape[:-1] + (4,))
        y[..., 0], y[..., 2] = qpos[..., qa], qvel[..., da]
    else:
        y = read_state(job.model, job.rig, qpos, qvel)
    scale = np.array([1.0, 1.0, 1.0 / P.time_scale, 1.0 / P.time_scale]) / P.theta0
    return y * scale


class _Chain:
    """One job in the lockstep: its recorded samples, its position and its error estimate."""

    def __init__(self, index: int, job: Prepared, scratch: mujoco.MjData | None = None):
        self.index, self.job = index, job
        self.scratch = scratch
        m = job.model
        self.nq, self.nv = m.nq, m.nv
        nsamp = job.grid.size
        self.qpos = np.empty((nsamp, self.nq))
        self.qvel = np.empty((nsamp, self.nv))
        self.state = initial_state(job, scratch)
        self.qpos[0], self.qvel[0] = self.state[1:1 + self.nq], self.state[1 + self.nq:1 + self.nq + self.nv]
        self.done = 0  # steps taken
        self.steps_taken = 0  # every step run for this job: the run, its step-doubling partners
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
    out = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
    mujoco.mj_getState(m, d, out, STATE_SPEC)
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
    order = error_order(job.rig, job.integrator)
    est = richardson(chain.diff, order)  # the error of the finer of the two runs
    stretch = job.check_steps * job.timestep * job.physical.time_scale
    job.meta.update(error_estimate=est, error_stretch=stretch, tol=job.tol)
    where = f"over the first {stretch:.3g} t_bar"
    if chain.late_diff is not None:
        w0, wl = (v * job.timestep * job.physical.time_scale for v in chain.late_window)
        # the window's own error, counted over a stretch as long as the first one (errors of the
        # windows of a stretch add: each as large as the hardest one at most)
        late = richardson(chain.late_diff, order) * max(1.0, stretch / wl)
        job.meta.update(error_estimate_late=late, error_window=(w0, w0 + wl))
        if late > est:
            est, where = late, f"over t_bar {w0:.4g}..{w0 + wl:.4g}, around the largest wall amplitude"
            job.meta["error_estimate"] = est
    if est > job.tol:
        suggest = suggest_timestep(job.physical, job.rig, job.timestep, job.tol, est, order, chain.wall_max,
                                   job.integrator)
        job.meta["timestep_suggested"] = suggest
        if job.default_step and job.meta.get("timestep_reruns", 0) < 2:
            return  # run again at the suggested timestep (``execute``)
        warnings.warn(f"MuJoCo ({job.rig} rig, {job.integrator}, order {order}): estimated error {est:.2g} (step "
                      f"doubling {where}) exceeds the "
                      f"tolerance {job.tol:.2g} at timestep {job.timestep:.3g} s; a timestep of {suggest:.3g} s "
                      f"would meet it", AccuracyWarning, stacklevel=5)


def run_rollout(jobs: list[Prepared], nthread: int | None = None):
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



def execute(prepared: list[Prepared], nthread: int | None, what: str, reprepare=None):
    """Run prepared jobs. A job on the default timestep whose own error estimate exceeds its
    tolerance is run again (``reprepare``) at the timestep the estimate suggests, at most twice;
    a job on a given timestep warns instead (``_finish_estimate``)."""
    start = time.perf_counter()
    todo = list(range(len(prepared)))
    raw: list = [None] * len(prepared)
    for attempt in range(3):
        try:
            results = run_rollout([prepared[i] for i in todo], nthread)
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
