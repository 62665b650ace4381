"""Timing on a loaded machine: calls sized so that their fixed overhead is a small share of
what they measure (``sized_nstep``), and the machine's load to report beside every figure (``load``)."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["OVERHEAD_MAX", "load", "sized_nstep"]

#: The largest share of a timed call its fixed overhead may take (``sized_nstep``).
OVERHEAD_MAX = 0.05


def load() -> float:
    """The machine's 1-minute load average (runnable processes; 2 cores are busy at 2)."""
    return float(os.getloadavg()[0])


def sized_nstep(call, nstep_min: int = 2000, tries: int = 3, nstep_max: int = 400_000) -> tuple[int, float]:
    """(steps per call, overhead share) for a timer ``call(nstep) -> seconds``: the fixed cost c
    of a call (min over ``tries`` one-step calls) and the cost s of a step (min over calls of
    ``nstep_min``) give the smallest nstep >= nstep_min with c / (c + nstep s) <= OVERHEAD_MAX /
    2 (half the allowance: the minima of a loaded machine scatter), at most ``nstep_max`` (the
    share returned then says what the overhead still is)."""
    one = min(call(1) for _ in range(tries))
    t = min(call(nstep_min) for _ in range(tries))
    s = max((t - one) / (nstep_min - 1), 1e-12)
    c = max(one - s, 0.0)  # (a one-step call: the overhead and one step)
    share = OVERHEAD_MAX / 2
    n = min(nstep_max, max(nstep_min, int(np.ceil(c * (1 - share) / (share * s)))))
    return n, c / (c + n * s)
