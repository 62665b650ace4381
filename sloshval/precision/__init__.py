"""Work-precision studies: every method's error against a stated reference, and what it costs.

``study(scenario, ...)`` runs the columns (MuJoCo integrators over timesteps, scipy methods over
rtols, the STTT series by order) and returns a ``PrecisionResult``; ``write_outputs`` writes its
diagrams and tables. ``sloshval precision SCENARIO`` is the command-line form.
"""

from sloshval.precision.output import OUTPUT_FILES, write_outputs
from sloshval.precision.plan import MUJOCO_INTEGRATORS, SCIPY_COLUMNS
from sloshval.precision.study import PrecisionResult, study

#: the name ``sloshval.precision_study`` serves (the package itself is ``sloshval.precision``)
precision_study = study

__all__ = ["study", "precision_study", "PrecisionResult", "write_outputs", "OUTPUT_FILES", "MUJOCO_INTEGRATORS",
           "SCIPY_COLUMNS"]
