"""Model sanity: every MJCF file compiles, steps one second with the wall force active and no
MuJoCo warning, names every element, and gives identical results twice."""

import glob
import os

import mujoco
import numpy as np
import pytest

from sloshval.mujoco_model import MODELS_DIR, wall_declaration
from sloshval.mujoco_passive import python_passive

FILES = sorted(glob.glob(os.path.join(MODELS_DIR, "*.xml")))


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
