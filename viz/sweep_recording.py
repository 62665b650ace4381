"""A sweep as a rerun recording: the response curves (x1_max over the swept value, one line strip
per chain, the continued exact orbits beside them) and each point's steady orbit in the
configuration plane (x1, x2) over its last forcing period."""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from sloshval.viz.recording import AtomicRecording

__all__ = ["record_sweep"]

_COLOURS = {"up": (214, 39, 40), "down": (31, 119, 180), "none": (44, 160, 44)}


def _name(chain) -> str:
    outer = "_".join(f"{p.replace('.', '-').replace('[', '').replace(']', '')}={v:g}" for p, v in chain["outer"])
    return chain["direction"] + (f"/{outer}" if outer else "")


def record_sweep(path, result, option: str | None = None, force: bool = True) -> None:
    """Write ``result`` (a SweepResult) to the .rrd file ``path`` (renamed into place when complete;
    ``option``, ``force``: as for ``AtomicRecording``)."""
    swept = result.plan.vary[0].path
    with AtomicRecording(path, lambda: None, option=option, force=force) as rec:
        rec.send_recording_name(f"sweep {result.plan.scenario.name}")
        for chain in result.chains:
            name = _name(chain)
            pts = [(p[swept], p["x1_max"]) for p in chain["points"] if not p["diverged"]]
            if len(pts) >= 2:
                rec.log(f"/sweep/curves/{name}", rr.LineStrips2D([np.array(pts)],
                                                                 colors=[_COLOURS.get(chain["direction"])]),
                        static=True)
            for p, orbit in zip(chain["points"], chain["orbits"]):
                if len(orbit) >= 2:
                    rec.log(f"/sweep/orbits/{name}/{p['index']:04d}",
                            rr.LineStrips2D([np.asarray(orbit, dtype=float)], colors=[_COLOURS.get(chain["direction"])],
                                            labels=[f"{swept} = {p[swept]:g}"]), static=True)
        theory = result.continuation or {}
        for k, br in enumerate(b for b in theory.get("branches", []) if b.get("available")):
            x = np.asarray(br["values"], dtype=float)
            y = np.asarray(br["x1_max"], dtype=float)
            st = np.asarray(br["stable"], dtype=bool)
            strips, flags, start = [], [], 0
            for i in range(1, x.size + 1):
                if i == x.size or st[i] != st[start]:
                    strips.append(np.column_stack([x[start:i + 1], y[start:i + 1]]) if i < x.size
                                  else np.column_stack([x[start:i], y[start:i]]))
                    flags.append(bool(st[start]))
                    start = i
            for j, (s, f) in enumerate(zip(strips, flags)):
                if s.shape[0] >= 2 and all(math.isfinite(v) for v in s.ravel()):
                    rec.log(f"/sweep/curves/exact/{k}/{j:03d}_{'stable' if f else 'unstable'}",
                            rr.LineStrips2D([s], colors=[(60, 60, 60) if f else (160, 160, 160)]), static=True)
        folds = [(f["value"], f["x1_max"]) for f in theory.get("folds", [])]
        if folds:
            rec.log("/sweep/curves/folds", rr.Points2D(np.array(folds), radii=0.01, colors=[(0, 0, 0)]), static=True)
