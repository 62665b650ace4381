"""The one error family of sloshval, and its one warning.

::

    SloshvalError
    ├── InputError (also a ValueError)      what the user gave is wrong: the command line exits 2
    │   └── OutputError                     an output target that cannot be written
    ├── EngineError (also a RuntimeError)   an engine could not produce a valid trajectory
    └── EngineUnavailable (a RuntimeError)  an engine that this installation cannot import

    AccuracyWarning (a UserWarning)         a run's own error estimate exceeds its tolerance

An ``InputError`` names the field as the user spelt it (``mu``, ``[run] t_end``, ``--tol``),
echoes the value and says what is allowed; ``field`` and ``value`` keep them apart for the
machine-readable errors of ``--json``. This module imports nothing, so that every layer (and a
user without MuJoCo) can import the family.
"""

from __future__ import annotations

__all__ = ["SloshvalError", "InputError", "OutputError", "EngineError", "EngineUnavailable", "AccuracyWarning",
           "field_name"]


class SloshvalError(Exception):
    """Base of every error sloshval raises on purpose."""


def field_name(name: str) -> str:
    """The field as data: ``[run] t_end`` or ``mu`` (without the backticks of a message)."""
    return name.replace("`", "")


class InputError(SloshvalError, ValueError):
    """A bad value: the message names the field, echoes the value and says what is allowed.

    A message prefixed on its way up (``raise InputError(f"{where}: {exc}") from None``) keeps the
    original as ``__context__``, where the command line finds ``field`` and ``value``.
    """

    def __init__(self, message: str, field: str | None = None, value=None):
        super().__init__(message)
        self.field = None if field is None else field_name(field)
        self.value = value


class OutputError(InputError):
    """An output target that cannot be written (one line: the option, the path, why)."""


class EngineError(SloshvalError, RuntimeError):
    """An engine could not produce a valid trajectory (diverged, NaN, solver failure)."""


class EngineUnavailable(SloshvalError, RuntimeError):
    """The engine's module (or a library it needs) cannot be imported in this installation."""


class AccuracyWarning(UserWarning):
    """A run's own error estimate exceeds its tolerance (the message says what timestep would do)."""
