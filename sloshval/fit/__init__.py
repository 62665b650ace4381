"""Identification of the model from a measured record: ``fit`` returns a ``FitResult``.

``sloshval.fit(...)`` calls the function whichever way it was reached: the package attribute
is the function, and this module itself is callable (it forwards to ``fit``), so that an
earlier ``import sloshval.fit`` does not change what ``sloshval.fit(...)`` does. The parts live in
``sloshval.fit.data`` (records), ``sloshval.fit.spec`` (the inputs: FitSpec, the names, the
[fit] table), ``sloshval.fit.space`` (the parameter space), ``sloshval.fit.model`` (the engine runs
and residuals), ``sloshval.fit.core`` (the fit: starts, windows, n profile), ``sloshval.fit.verdict``
(intervals, identifiability, BIC), ``sloshval.fit.synth`` (synthetic records) and
``sloshval.fit.report`` (fit.json, fit.md, figures).
"""

import sys as _sys
import types as _types

from sloshval.fit.core import FitResult, fit
from sloshval.fit.data import SIGNALS, Record, read_record, write_record
from sloshval.fit.spec import FIT_ENGINES, FitSpec, load_fit_scenario

__all__ = ["fit", "FitResult", "FitSpec", "load_fit_scenario", "FIT_ENGINES", "Record", "read_record",
           "write_record", "SIGNALS"]


class _CallableModule(_types.ModuleType):
    def __call__(self, *args, **kwargs):
        return fit(*args, **kwargs)


_sys.modules[__name__].__class__ = _CallableModule
