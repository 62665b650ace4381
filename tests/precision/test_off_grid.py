"""The trap of docs/integrators.md: output samples that fall between steps give RK4 a first-order error.

Plain MuJoCo on the tree rig (the engine's compiled model, its timestep then set by hand), each
output sample taken as the state at the last step at or before its time, as a loop
``while d.time < t: mj_step`` gives. Why the study (and the engine) take only divisors of the
output interval.
"""

from __future__ import annotations

import math
import os

import numpy as np

SHIPPED = os.path.join(os.path.dirname(__file__), "..", "..", "models", "scenarios", "precision-free-impact.toml")


def _errors(k: int, off: bool, t_end: float = 2.0):
    import mujoco
    from mujoco import rollout

    import sloshval as sv
    from sloshval.engines.mujoco.jobs import prepare
    from sloshval.engines.mujoco.rollout import _paper_state, initial_state

    sc = sv.load_scenario(SHIPPED)
    ref = sv.simulate(sc.params, sc.x0, sc.v0, t_end, engine="scipy", dt_out=sc.dt_out, scale=sc.scale,
                      scipy_rtol=1e-12, scipy_inertia="tree")
    w = sc.params.to_physical(sc.scale).time_scale
    interval = sc.dt_out / w
    h = interval / (k + 0.5) if off else interval / k
    job = prepare(sc.params, sc.x0, sc.v0, t_end, sc.dt_out, None, "tree", interval / k, sc.scale, None, tol=None)
    m = job.model
    m.opt.timestep = h
    s0 = initial_state(job)
    t = ref.t / w
    n = int(math.floor(t[-1] / h + 1e-9))
    states, _ = rollout.rollout(m, mujoco.MjData(m), s0[None], nstep=n)
    states = np.vstack([s0[None], states[0]])
    idx = np.floor(t / h + 1e-9).astype(int)
    y = _paper_state(job, states[idx, 1:1 + m.nq], states[idx, 1 + m.nq:1 + m.nq + m.nv])
    return float(np.max(np.abs(y[:, 0] - ref.x[:, 0])))


def test_samples_off_the_steps_give_rk4_first_order():
    """Measured over 2 t_bar: on the steps 5.6e-7, 3.2e-8, 1.9e-9 at 6, 12, 24 steps per interval
    (slopes 4.13, 4.07); off them (h = interval / (k + 1/2)) 9.4e-3, 4.9e-3, 2.5e-3 (slopes 0.94,
    0.97). Tolerances: slope within 0.5 of 4 on the steps (its next term bends the coarse slope
    upward, 0.13 measured), within 0.15 of 1 off them (the delay of a sample behind its time is
    (k + 1/2)-periodic over the samples, not exactly h/2 at the largest error: 0.06 measured)."""
    on = [_errors(k, False) for k in (6, 12, 24)]
    off = [_errors(k, True) for k in (6, 12, 24)]
    slope = lambda e: [math.log2(a / b) for a, b in zip(e, e[1:])]
    assert all(abs(s - 4) < 0.5 for s in slope(on)), on
    assert all(abs(s - 1) < 0.15 for s in slope(off)), off
    assert off[-1] > 1e4 * on[-1]
