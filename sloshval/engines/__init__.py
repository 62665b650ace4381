"""The engines that turn a scenario into a Trajectory: the registry and `simulate`, scipy, sttt, mujoco."""
