"""The saw-tooth sine tau(xi) and the rectangular cosine e(xi) of the paper (Fig. 5).

    tau(xi) = xi        on [-1, 1]
    tau(xi) = 2 - xi    on [1, 3]          period 4, odd, |tau| <= 1
    e(xi)   = d tau / d xi = +1 on (-1, 1), -1 on (1, 3)

They play for the motion of a particle between two rigid barriers the part that
sin and cos play for a mass on a spring; e is the generalized derivative of tau and
e^2 = 1. At the corners xi = 1 + 2j, where e jumps, this module returns the value of the
interval that starts there (e(1) = -1, e(-1) = +1).
"""

from __future__ import annotations

import numpy as np

__all__ = ["tau", "e", "PERIOD"]

PERIOD = 4.0


def _reduce(xi):
    # r = xi - 4j in [-2, 2]: on [-1, 1] r is xi itself, with no rounding
    x = np.asarray(xi, dtype=float)
    return x - PERIOD * np.round(x / PERIOD)


def tau(xi):
    """Saw-tooth sine: tau(xi) = xi on [-1, 1], 2 - xi on [1, 3], period 4 (numpy-vectorised)."""
    r = _reduce(xi)
    out = np.where(r > 1.0, 2.0 - r, np.where(r < -1.0, -2.0 - r, r))
    return float(out) if out.ndim == 0 else out


def e(xi):
    """Rectangular cosine e(xi) = d tau/d xi: +1 on [-1, 1), -1 on [1, 3) (numpy-vectorised)."""
    r = _reduce(xi)
    out = np.where((r >= -1.0) & (r < 1.0), 1.0, -1.0)
    return float(out) if out.ndim == 0 else out
