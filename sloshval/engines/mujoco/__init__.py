"""The MuJoCo engine: the MJCF rigs, the passive-stage forces (Python and native), rollouts, the viewer."""

# MuJoCo's warnings become Python warnings and its MUJOCO_LOG.TXT is never written (logs.py)
from sloshval.engines.mujoco import logs as _logs  # noqa: F401
