"""The MuJoCo engine against the scipy full equations (eqs. 8-9) given the rig's own inertias."""

import mujoco
import numpy as np
import pytest

from sloshval.core.errors import EngineError
from sloshval.engines.mujoco.engine import rig_physical_params, simulate_mujoco, simulate_mujoco_batch
from sloshval.engines.mujoco.model import CONNECT_SOLIMP, DEFAULT_BOB_INERTIA, DEFAULT_ROD_INERTIA, build_model
from sloshval.engines.mujoco.passive import python_passive
from sloshval.engines.mujoco.steps import step_plan
from sloshval.engines.scipy import simulate_scipy
from sloshval.inputs.excitation.analytic import Sawtooth
from sloshval.model.params import DimensionlessParams

P0 = DimensionlessParams()  # the paper's default set: beta 1, lam 0.5, mu 0.5, nu 1, n 6, theta0 0.1


def _order(hs, errs):
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def test_rig_physical_params_reads_the_model():
    for rig in ("tree", "parallelogram"):
        P = rig_physical_params(P0, rig=rig)
        want = P0.to_physical()
        for name in ("M", "m", "L", "l", "k", "b", "c", "d", "theta0", "g", "n", "p"):
            assert getattr(P, name) == pytest.approx(getattr(want, name), rel=1e-12), name
        # the small inertias the bodies need (DEFAULT_ROD_INERTIA, DEFAULT_BOB_INERTIA)
        assert P.J_rod == pytest.approx(DEFAULT_ROD_INERTIA[rig], rel=1e-9)
        assert P.J_bob == pytest.approx(DEFAULT_BOB_INERTIA, rel=1e-9)


def test_timestep_divides_output_interval():
    P = P0.to_physical()
    dt, nsub = step_plan(P, 0.05, 1e-3, "tree")
    assert dt <= 1e-3 and nsub * dt == pytest.approx(0.05 / P.time_scale, rel=1e-14)


def test_parallelogram_error_follows_constraint_softness():
    """The connect's error scales as (1 - d) tc^2; the default is held to the prediction
    extrapolated from the softest time constant, and the tank tilt to (1 - d) tc^2 g / w."""
    dt = 2.5e-4
    P = rig_physical_params(P0, rig="parallelogram")
    ref = simulate_scipy(P, (1.1, 0.0), (0.0, 0.0), 30.0, rtol=1e-13, atol=1e-14)
    import sloshval.engines.mujoco.model as mm

    errs, tilts, tcs = [], [], []
    saved = mm.CONNECT_TIMECONST_STEPS
    try:
        for steps in (8.0, 4.0, 2.0):
            mm.CONNECT_TIMECONST_STEPS = steps
            tr = simulate_mujoco(P0, (1.1, 0.0), (0.0, 0.0), 30.0, timestep=dt)
            tcs.append(steps * tr.meta["timestep"])
            errs.append(tr.max_state_error(ref))
            tilts.append(tr.meta["tank_tilt_max"])
    finally:
        mm.CONNECT_TIMECONST_STEPS = saved
    q = _order(tcs, errs)
    # error ~ tc^2 (a spring of stiffness 1/tc^2 holds a leak (1 - d) of the constraint force);
    # the fit over 2..8 steps gives 1.9: +-0.3 for the pre-asymptotic spread
    assert abs(q - 2.0) <= 0.3, (tcs, errs)
    predicted = errs[0] * (tcs[2] / tcs[0]) ** 2
    # within a factor 2 of the tc^2 extrapolation over a factor 4 in tc (exponent spread 0.3 -> 4^0.3 = 1.5)
    assert 0.5 * predicted <= errs[2] <= 2.0 * predicted, (predicted, errs[2])
    assert _order(tcs, tilts) == pytest.approx(2.0, abs=0.1)
    one_minus_d = 1.0 - CONNECT_SOLIMP[0]
    width = 0.6 * P.L
    bound = one_minus_d * tcs[2] ** 2 * P.g / width
    assert tilts[2] <= bound, (tilts[2], bound)


def test_batch_equals_single():
    jobs = [dict(params=P0, x0=(a, 0.0), v0=(0.0, 0.1), t_end=5.0) for a in (0.3, 0.9, 1.1)]
    jobs.append(dict(params=P0.replace(nu=0.5), x0=(1.0, 0.0), t_end=5.0,
                     excitation=Sawtooth(axis="x", p0=0.07, a=2.5)))
    for rig in ("tree", "parallelogram"):
        batch = simulate_mujoco_batch(jobs, nthread=2, rig=rig)
        for job, b in zip(jobs, batch):
            s = simulate_mujoco(job["params"], job["x0"], job.get("v0", (0.0, 0.0)), job["t_end"], rig=rig,
                                excitation=job.get("excitation"))
            assert np.array_equal(s.state, b.state) and np.array_equal(s.t, b.t)
            assert b.source == ("mujoco-tree" if rig == "tree" else "mujoco")


def test_physical_params_accepted_and_inertia_used():
    P = P0.to_physical(J_rod=1e-3, J_bob=1e-3)
    tr = simulate_mujoco(P, (1.0, 0.0), (0.0, 0.0), 10.0, rig="tree", timestep=5e-4)
    assert tr.physical.J_rod == pytest.approx(1e-3) and tr.physical.J_bob == pytest.approx(1e-3)
    ref = simulate_scipy(tr.physical, (1.0, 0.0), (0.0, 0.0), 10.0, rtol=1e-12, atol=1e-13)
    assert tr.max_state_error(ref) < 1e-7  # RK4 at 0.5 ms (measured 2e-9)


@pytest.mark.parametrize("kwargs, match", [
    (dict(rig="box"), "`rig` must be one of"),
    (dict(timestep=-1.0), "`timestep` must be"),
    (dict(native="yes"), "`native` must be"),
    (dict(x0=(1.0,)), "`x0` must be two finite numbers"),
    (dict(t_end=0.0), "`t_end` must be"),
    (dict(dt_out=float("nan")), "`dt_out` must be"),
])
def test_bad_input(kwargs, match):
    args = dict(params=P0, x0=(1.0, 0.0), v0=(0.0, 0.0), t_end=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        simulate_mujoco(**args)


def test_divergence_raises_engine_error():
    # a timestep far beyond RK4's stability limit at the wall (omega ~ 50 rad/s at x1 = 1.2)
    with pytest.raises(EngineError):
        simulate_mujoco(P0, (3.0, 0.0), (0.0, 0.0), 20.0, rig="tree", timestep=0.05, dt_out=0.5)


def test_callback_restored_and_exceptions_propagate():
    assert mujoco.get_mjcb_passive() is None
    m = build_model(P0.to_physical(), "tree")
    d = mujoco.MjData(m)

    class Boom(Exception):
        pass

    class BadExcitation:
        kind = "python"

        def force(self, t):
            raise Boom("excitation failed")

    with pytest.raises(Exception) as info:
        with python_passive([m], [BadExcitation()], [P0.to_physical()]):
            mujoco.mj_step(m, d)
    assert "excitation failed" in str(info.value)
    assert mujoco.get_mjcb_passive() is None


def test_callback_ignores_models_without_wall():
    m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><joint name="q"/><geom size="0.1" mass="1"/>'
                                       '</body></worldbody></mujoco>')
    d = mujoco.MjData(m)
    d.qpos[0] = 0.3
    with python_passive() as cb:
        mujoco.mj_step(m, d)
    assert cb.calls == 1 and d.qfrc_passive[0] == 0.0
