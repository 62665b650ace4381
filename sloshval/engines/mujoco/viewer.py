"""The rig in MuJoCo's own viewer, with the wall force active.

``python -m sloshval.engines.mujoco.viewer`` opens ``models/scene.xml`` (the parallelogram rig with the
paper's default set) in ``mujoco.viewer``, the wall force from the native plugin when it is
built (else the Python callback), the pendulum started against a wall. With ``--check PNG`` it
runs headless-friendly: ``launch_passive``, a few seconds of physics synchronised to the
viewer, then a frame of the scene camera written to PNG and a one-line JSON summary on stdout
(used by ``make viewer-check`` under Xvfb).
"""

from __future__ import annotations

import argparse
import json
import sys

import mujoco
import numpy as np

from sloshval.core import atomic
from sloshval.engines.mujoco.model import build_spec, read_state, set_state
from sloshval.engines.mujoco.passive import native_config, native_status, python_passive
from sloshval.model.params import DimensionlessParams


def _model(native: bool):
    P = DimensionlessParams().to_physical()
    cfg = native_config(P, None) if native else None
    m = build_spec(P, "parallelogram", None, cfg, scene=True).compile()
    d = mujoco.MjData(m)
    set_state(m, d, "parallelogram", 1.15 * P.theta0, 0.0, 0.0, 0.0)
    mujoco.mj_forward(m, d)
    return m, d, P


def check(png: str, seconds: float = 3.0) -> dict:
    import mujoco.viewer  # noqa: PLC0415  (defers mujoco)

    native, reason = native_status()
    m, d, P = _model(native)
    theta_min = theta_max = 0.0
    ctx = python_passive() if not native else None
    if ctx:
        ctx.__enter__()
    try:
        with mujoco.viewer.launch_passive(m, d, show_left_ui=False, show_right_ui=False) as viewer:
            viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            viewer.cam.fixedcamid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "side")
            steps = int(seconds / m.opt.timestep)
            for k in range(steps):
                mujoco.mj_step(m, d)
                th = read_state(m, "parallelogram", d.qpos, d.qvel)[0] / P.theta0
                theta_min, theta_max = min(theta_min, th), max(theta_max, th)
                if k % 20 == 0:
                    viewer.sync()
            running = viewer.is_running()
        with mujoco.Renderer(m, 480, 640) as r:
            r.update_scene(d, camera="side")
            img = r.render()
    finally:
        if ctx:
            ctx.__exit__(None, None, None)
    import matplotlib  # noqa: PLC0415  (defers matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (defers matplotlib)


    with atomic.temp_path(png) as tmp:  # the frame appears whole or not at all
        plt.imsave(tmp, img, format="png")
    return {"png": png, "native": native, "passive": "native" if native else "python", "note": reason,
            "viewer_running": bool(running), "x1_min": float(theta_min), "x1_max": float(theta_max),
            "sim_time_s": float(d.time), "image_mean": float(np.mean(img))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sloshval.engines.mujoco.viewer", description=__doc__)
    ap.add_argument("--check", metavar="PNG", help="run a short passive-viewer session and save a frame")
    ap.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args(argv)
    if args.check:
        print(json.dumps(check(args.check, args.seconds)))
        return 0
    import mujoco.viewer  # noqa: PLC0415  (defers mujoco)

    native, _ = native_status()
    m, d, _ = _model(native)
    if native:
        mujoco.viewer.launch(m, d)
    else:
        with python_passive():
            mujoco.viewer.launch(m, d)
    return 0


if __name__ == "__main__":
    sys.exit(main())
