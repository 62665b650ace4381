"""Jumps of x1_max between neighbouring points of a chain: a step of log x1_max well above the
local trend and by more than a set factor (JUMP_FACTOR, JUMP_WINDOW, JUMP_MIN_RATIO in
``sloshval.sweeps.rules``)."""

from __future__ import annotations

import math

import numpy as np

from sloshval.sweeps.rules import JUMP_FACTOR, JUMP_MIN_RATIO, JUMP_WINDOW

__all__ = ["find_jumps"]


def find_jumps(points: list[dict], swept: str) -> list[dict]:
    """Jumps of x1_max between neighbouring points of one chain (see ``sloshval.sweeps.rules``).

    Steps are taken in log x1_max: a resonance curve falls off by a similar factor from grid
    value to grid value on its flanks, so a jump stands out against its neighbours there too."""
    y = np.array([p["x1_max"] for p in points], dtype=float)
    logs = np.log(np.maximum(y, 1e-300))
    steps = np.diff(logs)
    out = []
    for i, d in enumerate(steps):
        if not np.isfinite(d):
            continue
        lo, hi = max(0, i - JUMP_WINDOW), min(steps.size, i + JUMP_WINDOW + 1)
        near = np.abs(np.concatenate([steps[lo:i], steps[i + 1:hi]]))
        near = near[np.isfinite(near)]
        trend = float(np.median(near)) if near.size else 0.0
        biggest = near.size == 0 or abs(d) >= float(np.max(near))
        if biggest and abs(d) > JUMP_FACTOR * trend and abs(d) > math.log(JUMP_MIN_RATIO):
            out.append({"direction": points[i]["direction"], "from": points[i][swept], "to": points[i + 1][swept],
                        "x1_max_from": float(y[i]), "x1_max_to": float(y[i + 1]),
                        "kind": "up" if d > 0 else "down", "factor": float(math.exp(abs(d))),
                        "trend_factor": float(math.exp(trend))})
    return out
