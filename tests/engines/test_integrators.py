"""MuJoCo's integrators as an engine option: `sloshval run --integrator I --timestep H` against a plain
MuJoCo run of the shipped tree rig written here (no project engine code: the file, opt.integrator,
opt.timestep and a Python passive callback with the wall law of sloshval.model.wall)."""

from __future__ import annotations

import os
import warnings

import mujoco
import numpy as np
import pytest

import sloshval as sv
from sloshval.cli import main
from sloshval.core.errors import AccuracyWarning
from sloshval.core.options import MUJOCO_INTEGRATORS, RunOptions
from sloshval.engines.mujoco.steps import error_order
from sloshval.model.wall import WallLaw

RIG = os.path.join(os.path.dirname(__file__), "..", "..", "models", "rig_tree.xml")
X0, V0, T_END, DT_OUT = (1.2, 0.3), (0.0, 0.5), 10.0, 0.05
#: steps per output interval: the timestep divides it, so that the samples fall on steps
K = 6

SCENARIO = f"""name = "integrators"
[params]
beta = 1.0
lam = 0.5
mu = 0.5
nu = 1.0
n = 6
theta0 = 0.1
[initial]
x = [{X0[0]}, {X0[1]}]
v = [{V0[0]}, {V0[1]}]
[run]
t_end = {T_END}
dt_out = {DT_OUT}
engines = ["scipy", "mujoco-tree"]
scipy_inertia = "tree"
scipy_rtol = 1e-12
scipy_atol = 1e-13
"""


def plain_mujoco(integrator: str, k: int) -> np.ndarray:
    """x1 on the output grid from the shipped file run by MuJoCo alone at k steps per output interval."""
    m = mujoco.MjModel.from_xml_path(RIG)
    b, n, theta0, d, p = (float(v) for v in m.numeric("sloshval_wall").data)
    law = WallLaw(b=b, n=int(n), theta0=theta0, d=d, p=int(p))
    m.opt.integrator = getattr(mujoco.mjtIntegrator, {"RK4": "mjINT_RK4", "Euler": "mjINT_EULER",
                                                       "implicitfast": "mjINT_IMPLICITFAST",
                                                       "implicit": "mjINT_IMPLICIT"}[integrator])
    time_scale = float(np.sqrt(9.81 / 0.5))  # sqrt(g/l) of the file: t = t_bar / sqrt(g/l)
    m.opt.timestep = DT_OUT / time_scale / k
    rod, pend = m.joint("rod").qposadr[0], m.joint("pendulum").qposadr[0]
    vrod, vpend = m.joint("rod").dofadr[0], m.joint("pendulum").dofadr[0]

    def passive(m_, d_):  # theta = q_pendulum - q_rod (the file's <custom> sloshval_theta)
        theta = d_.qpos[pend] - d_.qpos[rod]
        f = law.force(theta) + law.damping(theta, d_.qvel[vpend] - d_.qvel[vrod])
        d_.qfrc_passive[vpend] -= f
        d_.qfrc_passive[vrod] += f

    data = mujoco.MjData(m)
    phi, theta = X0[1] * theta0, X0[0] * theta0
    data.qpos[rod], data.qpos[pend] = phi, theta + phi
    data.qvel[vrod] = V0[1] * theta0 * time_scale
    data.qvel[vpend] = (V0[0] + V0[1]) * theta0 * time_scale
    samples = int(round(T_END / DT_OUT))
    out = np.empty(samples + 1)
    out[0] = X0[0]
    mujoco.set_mjcb_passive(passive)
    try:
        for i in range(1, samples + 1):
            mujoco.mj_step(m, data, nstep=k)
            out[i] = (data.qpos[pend] - data.qpos[rod]) / theta0
    finally:
        mujoco.set_mjcb_passive(None)
    return out


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    path = tmp_path_factory.mktemp("integrators") / "integrators.toml"
    path.write_text(SCENARIO)
    return path


@pytest.mark.parametrize("integrator", MUJOCO_INTEGRATORS)
def test_run_matches_plain_mujoco(integrator, scenario, tmp_path):
    time_scale = float(np.sqrt(9.81 / 0.5))
    h = DT_OUT / time_scale / K
    out = tmp_path / "out"
    with warnings.catch_warnings():  # first order at 1.9 ms: the step-doubling check warns, rightly
        warnings.simplefilter("ignore", AccuracyWarning)
        status = main(["run", str(scenario), "--engine", "scipy", "--engine", "mujoco-tree", "--integrator",
                       integrator, "--timestep", repr(h), "--out", str(out)])
    assert status == 0
    ref = np.loadtxt(out / "scipy.csv", delimiter=",", skiprows=1)[:, 1]
    ours = np.loadtxt(out / "mujoco-tree.csv", delimiter=",", skiprows=1)[:, 1]
    plain = plain_mujoco(integrator, K)
    e_ours, e_plain = np.max(np.abs(ours - ref)), np.max(np.abs(plain - ref))
    # the criterion: the engine's error is the plain run's within 5 % of it (both run the same
    # file at the same step; a difference would be the engine's own: a wrong integrator or step)
    assert abs(e_ours - e_plain) <= 0.05 * e_plain, (integrator, e_ours, e_plain)
    # and the integrators do differ: RK4's error far below the first-order ones' (measured 10 t_bar:
    # RK4 ~1e-5, Euler ~0.1), so a run that ignored the option would fail one of the two cases
    if integrator == "RK4":
        assert e_plain < 1e-3
    else:
        assert e_plain > 1e-2


def test_meta_states_the_integrator():
    for name in ("Euler", "implicit"):
        with warnings.catch_warnings():  # first order at 0.1 ms errs above the default tolerance: it warns
            warnings.simplefilter("ignore", AccuracyWarning)
            tr = sv.simulate(sv.DimensionlessParams(), (1.0, 0.0), (0.0, 0.0), 1.0, engine="mujoco-tree",
                             mujoco_integrator=name, mujoco_timestep=1e-4)
        assert tr.meta["integrator"] == name and tr.meta["timestep_given"] == 1e-4


def test_error_order_per_integrator():
    assert error_order("tree") == 4 and error_order("parallelogram") == 2
    for name in ("Euler", "implicitfast", "implicit"):
        assert error_order("tree", name) == 1 and error_order("parallelogram", name) == 1


@pytest.mark.parametrize("argv, message", [
    (["--integrator", "euler"], "--integrator: `mujoco_integrator` must be one of RK4, Euler, implicitfast, implicit, "
                                "got 'euler'; did you mean 'Euler'?"),
    (["--timestep=-1e-3"], "--timestep: `mujoco_timestep` must be > 0 (seconds), got -0.001"),
    (["--timestep", "fast"], "--timestep must be a number of seconds > 0, got 'fast'"),
])
def test_bad_input_one_line_nothing_written(argv, message, scenario, tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["run", str(scenario), "--engine", "mujoco-tree", "--out", str(out), *argv])
    err = capsys.readouterr().err.strip()
    assert status == 2 and err == f"sloshval run: error: {message}"
    assert not out.exists()


def test_run_options_refuse_unknown_integrator():
    with pytest.raises(ValueError, match=r"`mujoco_integrator` must be one of .* got 'RK45'"):
        RunOptions(mujoco_integrator="RK45")
