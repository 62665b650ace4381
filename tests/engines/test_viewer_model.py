"""The model file for MuJoCo's own viewer: a fresh process that imports only mujoco finds the wall
plugin (entry point `mujoco.plugins`) and the plugin applies the wall law of eq. (2)."""

import json
import os
import subprocess
import sys

import pytest

from sloshval.engines.mujoco.native import native_available
from sloshval.model.wall import WallLaw

MODELS = os.path.join(os.path.dirname(__file__), "..", "..", "models")

PROBE = r"""
import json, sys
import mujoco
out = {}
for name in ("scene_native.xml", "scene.xml"):
    m = mujoco.MjModel.from_xml_path(sys.argv[1] + "/" + name)
    d = mujoco.MjData(m)
    d.joint("pendulum").qpos[0] = float(sys.argv[2])
    mujoco.mj_forward(m, d)
    out[name] = {"nplugin": int(m.nplugin), "passive": float(d.joint("pendulum").qfrc_passive[0]),
                 "wall": list(m.numeric("sloshval_wall").data)}
print(json.dumps(out))
"""


@pytest.mark.skipif(not native_available(), reason="the compiled wall plugin is not built")
@pytest.mark.parametrize("theta", [0.05, 0.1, 0.112])
def test_plain_mujoco_process_applies_the_wall_law(theta):
    r = subprocess.run([sys.executable, "-c", PROBE, MODELS, repr(theta)], capture_output=True, text=True,
                       cwd="/", timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["scene_native.xml"]["nplugin"] == 1 and out["scene.xml"]["nplugin"] == 0
    b, n, theta0, d, p = out["scene_native.xml"]["wall"]
    law = WallLaw(b=b, n=int(n), theta0=theta0, d=d, p=int(p))
    wall = out["scene_native.xml"]["passive"] - out["scene.xml"]["passive"]
    # the plugin's only contribution at rest is -F_i(theta) on the wall joint; the same double
    # arithmetic in C and Python: a few ulps of the force
    assert wall == pytest.approx(-law.force(theta), rel=1e-13, abs=1e-15)
