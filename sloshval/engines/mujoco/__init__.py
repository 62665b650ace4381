"""The MuJoCo engine: the MJCF rigs, the passive-stage forces (Python and native), rollouts, the viewer."""
