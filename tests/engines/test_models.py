"""Model sanity: every MJCF file compiles, steps one second with the wall force active and no
MuJoCo warning, names every element, gives identical results twice, and the rig files are the
models the engine builds for the paper's default set."""

import glob
import os

import mujoco
import numpy as np
import pytest

from sloshval.core.resources import models_dir
from sloshval.engines.mujoco.engine import rig_physical_params
from sloshval.engines.mujoco.model import (
    RIGS,
    build_model,
    model_path,
    rig_physical_from_model,
    set_state,
    wall_declaration,
)
from sloshval.engines.mujoco.passive import python_passive
from sloshval.engines.mujoco.steps import DEFAULT_TIMESTEP
from sloshval.model.params import DimensionlessParams

FILES = sorted(glob.glob(os.path.join(models_dir(), "*.xml")))


def test_model_files_exist():
    names = {os.path.basename(f) for f in FILES}
    assert {"rig.xml", "rig_tree.xml", "scene.xml"} <= names


def _run_one_second(path):
    m = mujoco.MjModel.from_xml_path(path)
    d = mujoco.MjData(m)
    # start against the wall: the pendulum joint at 1.05 theta0 (the wall force is active)
    decl = wall_declaration(m)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "pendulum")
    d.qpos[m.jnt_qposadr[j]] = 1.05 * decl.theta0
    with python_passive() as cb:
        mujoco.mj_step(m, d, int(round(1.0 / m.opt.timestep)))
    return m, d, cb


@pytest.mark.parametrize("path", FILES, ids=os.path.basename)
def test_compiles_steps_without_warning(path):
    m, d, cb = _run_one_second(path)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert cb.calls == 4 * int(round(1.0 / m.opt.timestep)), "RK4 calls the passive stage 4 times a step"
    warnings = {mujoco.mjtWarning(i).name: int(d.warning[i].number) for i in range(len(d.warning))}
    assert not any(warnings.values()), warnings
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


@pytest.mark.parametrize("path", FILES, ids=os.path.basename)
def test_every_element_named(path):
    m = mujoco.MjModel.from_xml_path(path)
    for objtype, count in ((mujoco.mjtObj.mjOBJ_BODY, m.nbody), (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
                           (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom), (mujoco.mjtObj.mjOBJ_SITE, m.nsite)):
        first = 1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0  # the world body is MuJoCo's own
        for i in range(first, count):
            assert mujoco.mj_id2name(m, objtype, i), f"{os.path.basename(path)}: unnamed {objtype.name} #{i}"


@pytest.mark.parametrize("path", FILES, ids=os.path.basename)
def test_deterministic(path):
    _, d1, _ = _run_one_second(path)
    _, d2, _ = _run_one_second(path)
    assert np.array_equal(d1.qpos, d2.qpos) and np.array_equal(d1.qvel, d2.qvel)


@pytest.mark.parametrize("path", FILES, ids=os.path.basename)
def test_walls_do_not_collide_and_angles_in_radians(path):
    m = mujoco.MjModel.from_xml_path(path)
    assert not np.any(m.geom_contype) or not np.any(m.geom_conaffinity)
    decl = wall_declaration(m)
    assert decl is not None and 0 < decl.theta0 < np.pi / 2


# ---------------------------------------------------------------- the files are the engine's models
#: compiled fields that fix the dynamics (and the drawn walls), compared exactly
FIELDS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos", "body_quat", "jnt_type", "jnt_axis",
          "jnt_pos", "jnt_stiffness", "dof_damping", "dof_armature", "dof_frictionloss", "eq_type", "eq_data",
          "eq_solref", "eq_solimp", "geom_pos", "geom_size")


@pytest.mark.parametrize("rig", RIGS)
def test_file_loaded_unchanged_is_the_model_the_engine_builds(rig):
    """The file opened on its own (MuJoCo's viewer, another engine) is the system the engine runs for
    the paper's default set: same masses, inertias, stiffness, timestep and wall law."""
    P = DimensionlessParams().to_physical()
    f = mujoco.MjModel.from_xml_path(model_path(rig))
    e = build_model(P, rig, timestep=DEFAULT_TIMESTEP[rig])
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(f, name), getattr(e, name), err_msg=f"{rig}: {name}")
    assert f.opt.timestep == e.opt.timestep and f.opt.integrator == e.opt.integrator
    np.testing.assert_array_equal(f.opt.gravity, e.opt.gravity)
    wf, we = wall_declaration(f), wall_declaration(e)
    # b is written 0.981 in the file; the engine computes b = beta L m g theta0 = 0.981 + 1 ulp
    assert wf.b == pytest.approx(we.b, rel=4e-16)
    assert (wf.n, wf.theta0, wf.d, wf.p, wf.joints, wf.coefs) == (we.n, we.theta0, we.d, we.p, we.joints, we.coefs)
    read = rig_physical_from_model(f)
    want = rig_physical_params(DimensionlessParams(), rig=rig)
    for name in ("M", "m", "L", "l", "k", "b", "c", "d", "theta0", "g", "n", "p", "J_rod", "J_bob"):
        assert getattr(read, name) == pytest.approx(getattr(want, name), rel=4e-16), name
    # and the two step alike from a wall impact (the 1-ulp b apart: rounding only)
    df, de = mujoco.MjData(f), mujoco.MjData(e)
    for m, d in ((f, df), (e, de)):
        set_state(m, d, rig, theta=0.11, phi=0.02, dtheta=0.0, dphi=0.1)
    with python_passive():
        mujoco.mj_step(f, df, 1000)
        mujoco.mj_step(e, de, 1000)
    np.testing.assert_allclose(df.qpos, de.qpos, rtol=0, atol=1e-12)
