"""Benchmark (not a test): how fast a long run goes into a recording.

    python -m sloshval.viz.bench_logging [--samples 100000] [--repeat 5]

Times (best of ``repeat``) for: one scalar series of N samples sent with ``send_columns``;
the same series logged row by row (on a tenth of the samples, scaled up, for contrast);
and ``record_run`` of two engines of N samples each to a file (every series, the 3-D rig,
the planes, the text, the blueprint). The trajectories are smooth two-mode motions made
here: logging cost depends on the sample count, not on which engine made the numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np
import rerun as rr

from sloshval.model.params import DimensionlessParams
from sloshval.model.trajectory import Trajectory
from sloshval.viz.recording import record_run


def _trajectory(n: int, source: str, phase: float) -> Trajectory:
    t = np.arange(n) * 0.05
    w1, w2 = 0.8, 1.7
    x = np.column_stack([0.9 * np.sin(w1 * t + phase) + 0.1 * np.sin(w2 * t), 0.3 * np.sin(w2 * t + phase)])
    v = np.column_stack([0.9 * w1 * np.cos(w1 * t + phase) + 0.1 * w2 * np.cos(w2 * t),
                         0.3 * w2 * np.cos(w2 * t + phase)])
    p = DimensionlessParams()
    return Trajectory(t=t, x=x, v=v, source=source, params=p, physical=p.to_physical())


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    if args.samples < 2 or args.repeat < 1:
        ap.error(f"--samples must be >= 2 and --repeat >= 1, got {args.samples} and {args.repeat}")
    n = args.samples
    a, b = _trajectory(n, "scipy", 0.0), _trajectory(n, "scipy-eq14", 1e-3)

    def columns():
        rec = rr.RecordingStream("bench", recording_id="columns")
        sink = rec.memory_recording()
        rec.send_columns("/series/x1", indexes=[rr.TimeColumn("t_bar", duration=a.t)],
                         columns=rr.Scalars.columns(scalars=a.x1))
        rec.flush()
        sink.drain_as_bytes()

    rows_n = max(2, n // 10)

    def rows():
        rec = rr.RecordingStream("bench", recording_id="rows")
        sink = rec.memory_recording()
        for k in range(rows_n):
            rec.set_time("t_bar", duration=float(a.t[k]))
            rec.log("/series/x1", rr.Scalars(float(a.x1[k])))
        rec.flush()
        sink.drain_as_bytes()

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.rrd")

        def full():
            record_run(path, None, {"scipy": a, "scipy-eq14": b})

        t_cols = _best(columns, args.repeat)
        t_rows = _best(rows, max(1, min(args.repeat, 2))) * (n / rows_n)
        t_full = _best(full, args.repeat)
        size = os.path.getsize(path)
    series_per_engine = 4 + 2 + 3 + 3 + 3  # scalars, differences, planes' /now markers, rig transforms
    out = {
        "samples_per_series": n,
        "send_columns_one_series_s": t_cols,
        "row_by_row_one_series_s (extrapolated)": t_rows,
        "record_run_two_engines_s": t_full,
        "record_run_series_per_engine": series_per_engine,
        "record_run_file_bytes": size,
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
