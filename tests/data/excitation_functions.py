"""Functions of t_bar used as `python` excitation targets by tests/inputs/test_excitation.py."""

import math


def smooth(t):
    """A smooth force: f_x = 0.3 sin(0.7 t), f_y = 0.2 cos(1.1 t) (|f_x''| <= 0.147, |f_y''| <= 0.242)."""
    return 0.3 * math.sin(0.7 * t), 0.2 * math.cos(1.1 * t)


def one_number(t):
    return 0.5 * t


def words(t):
    return "a", "b"


def raises(t):
    raise RuntimeError("sensor offline")


def not_finite(t):
    return math.inf, 0.0


NOT_CALLABLE = 3.0


def exits_late(t):
    """Answers zero until t_bar = 1, then calls sys.exit(0): a mid-run SystemExit."""
    import sys

    if t > 1.0:
        sys.exit(0)
    return 0.0, 0.0


def extrapolated(t):
    """A recorded force of one t_bar, held at its last value beyond the record, with a warning that says so:
    a user's function that warns in the middle of a run (in a sweep, inside its pool worker)."""
    import warnings

    if t > 1.0:
        warnings.warn("extrapolated: the record ends at t_bar = 1, its last value held", UserWarning, stacklevel=2)
        return 0.05, 0.0
    return 0.05 * t, 0.0


def endless(t):
    """Answers zero until t_bar = 0.5, then never returns: a user's function stuck in a loop mid-run. With
    ENDLESS_MARKER set, it first creates that file (a test waits for it before sending a signal)."""
    import os

    if t > 0.5 and os.environ.get("ENDLESS_MARKER"):
        open(os.environ["ENDLESS_MARKER"], "a").close()
    while t > 0.5:
        pass
    return 0.0, 0.0
