"""The model: parameters, the wall law, the equations of motion, linear modes, the saw-tooth functions,
the Trajectory result."""
