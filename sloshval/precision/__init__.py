"""Work-precision studies: every method's error against a stated reference, and what it costs.

``study(scenario, ...)`` (in ``sloshval.precision.core``; ``sloshval.precision_study`` at the top
level) runs the columns (MuJoCo integrators over timesteps, scipy methods over rtols, the STTT series
by order) and returns a ``PrecisionResult``; ``write_outputs`` writes its diagrams and tables.
``sloshval precision SCENARIO`` is the command-line form.
"""

from sloshval.precision.core import PrecisionResult, study
from sloshval.precision.output import OUTPUT_FILES, write_outputs
from sloshval.precision.plan import MUJOCO_INTEGRATORS, SCIPY_COLUMNS

__all__ = ["study", "PrecisionResult", "write_outputs", "OUTPUT_FILES", "MUJOCO_INTEGRATORS",
           "SCIPY_COLUMNS"]
