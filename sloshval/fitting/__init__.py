"""Identification of the model from a measured record: ``fit`` returns a ``FitResult``
(``sloshval.fit(...)`` at the top level; the package is ``sloshval.fitting``, so that importing it
never changes what the name ``sloshval.fit`` is).

The parts live in ``sloshval.fitting.data`` (records), ``sloshval.fitting.spec`` (the inputs:
FitSpec, the names, the [fit] table), ``sloshval.fitting.space`` (the parameter space),
``sloshval.fitting.model`` (the engine runs and residuals), ``sloshval.fitting.core`` (the fit:
starts, windows, n profile), ``sloshval.fitting.verdict`` (intervals, identifiability, BIC),
``sloshval.fitting.synth`` (synthetic records) and ``sloshval.fitting.report`` (fit.json, fit.md,
figures).
"""

from sloshval.fitting.core import FitResult, fit
from sloshval.fitting.data import SIGNALS, Record, read_record, write_record
from sloshval.fitting.spec import FIT_ENGINES, FitSpec, load_fit_scenario

__all__ = ["fit", "FitResult", "FitSpec", "load_fit_scenario", "FIT_ENGINES", "Record", "read_record",
           "write_record", "SIGNALS"]
