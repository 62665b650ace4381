"""`sloshval bench fit`: the README's fit example on the scipy engine and on MuJoCo's tree rig.

The shipped example (models/scenarios/fit-free-decay.toml on models/data/fit-free-decay.csv,
fitting beta, delta1, delta2 and n over 5..7 from 2 starts) is fitted by each engine in turn,
interleaved (scipy, mujoco-tree, scipy, ...), ``repeats`` rounds, in this process. Reported per
engine: the wall time of ``sloshval.fit`` (min and median) with the machine's 1-minute load
after each, the engine runs, the AccuracyWarnings raised, the fit's own accuracy check
(``sloshval.fitting.accuracy``) and the estimates; and whether the two engines' estimates agree to
4 significant digits.
"""

from __future__ import annotations

import math
import statistics
import warnings

from sloshval.bench.timing import load
from sloshval.core.errors import AccuracyWarning, InputError
from sloshval.core.resources import model_file
from sloshval.fitting import fit

__all__ = ["EXAMPLE", "FIT_ENGINES", "bench_fit", "fit_text"]

#: the README's fit example
EXAMPLE = {"scenario": model_file("scenarios", "fit-free-decay.toml"),
           "data": model_file("data", "fit-free-decay.csv"),
           "fit": ["beta", "delta1", "delta2", "n"], "n_range": (5, 7), "starts": 2}
FIT_ENGINES = ("scipy", "mujoco-tree")


def _digits(a: float, b: float, k: int = 4) -> bool:
    """Whether a and b round to the same k significant digits."""
    return float(f"{a:.{k - 1}e}") == float(f"{b:.{k - 1}e}") if math.isfinite(a) and math.isfinite(b) else False


def bench_fit(repeats: int = 3, engines=FIT_ENGINES, log=None) -> dict:
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise InputError(f"`repeats` must be an integer >= 1, got {repeats!r}")
    rows = {e: {"wall_s": [], "load": [], "warnings": [], "engine_runs": None, "estimates": None,
                "accuracy": None} for e in engines}
    for k in range(repeats):
        for engine in engines:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res = fit(EXAMPLE["scenario"], EXAMPLE["data"], EXAMPLE["fit"], n_range=EXAMPLE["n_range"],
                          starts=EXAMPLE["starts"], engine=engine)
            row = rows[engine]
            row["wall_s"].append(res.info["wall_s"])
            row["load"].append(load())
            row["warnings"].append(sum(issubclass(w.category, AccuracyWarning) for w in caught))
            row["engine_runs"], row["estimates"] = res.info["engine_runs"], dict(res.estimates)
            row["accuracy"] = res.info["accuracy"]
            if log:
                log(f"round {k + 1}/{repeats}: {engine} {res.info['wall_s']:.2f} s (load {row['load'][-1]:.2f})")
    for row in rows.values():
        row["min_s"], row["median_s"] = min(row["wall_s"]), statistics.median(row["wall_s"])
    out = {"example": {k: (list(v) if isinstance(v, tuple) else v) for k, v in EXAMPLE.items()},
           "repeats": repeats, "engines": rows}
    if "scipy" in rows and "mujoco-tree" in rows:
        a, b = rows["scipy"]["estimates"], rows["mujoco-tree"]["estimates"]
        out["same_4_digits"] = {k: _digits(a[k], b[k]) for k in a}
        out["mujoco_over_scipy"] = {"min": rows["mujoco-tree"]["min_s"] / rows["scipy"]["min_s"],
                                    "median": rows["mujoco-tree"]["median_s"] / rows["scipy"]["median_s"]}
    return out


def fit_text(res: dict) -> str:
    lines = [f"the README's fit example, {res['repeats']} interleaved rounds (wall s of sloshval.fit, min median; "
             f"the 1-minute load after each run)",
             f"{'engine':<14}{'min':>8}{'median':>8}  {'load':<18}{'runs':>6}{'AccuracyWarnings':>18}  accuracy check"]
    for name, row in res["engines"].items():
        ld = " ".join(f"{v:.1f}" for v in row["load"])
        acc = row["accuracy"]
        worst = max(acc.get("shift_over_stderr", {}).values(), default=float("nan"))
        lines.append(f"{name:<14}{row['min_s']:>8.2f}{row['median_s']:>8.2f}  {ld:<18}{row['engine_runs']:>6}"
                     f"{sum(row['warnings']):>18}  shift <= {worst:.2g} stderr ({'met' if acc['met'] else 'NOT met'})")
    if "mujoco_over_scipy" in res:
        r = res["mujoco_over_scipy"]
        lines.append(f"mujoco-tree / scipy wall: {r['min']:.2f} (min), {r['median']:.2f} (median)")
        same = res["same_4_digits"]
        lines.append("estimates to 4 significant digits: " + ", ".join(
            f"{k} {'same' if v else 'DIFFERENT'} ({res['engines']['scipy']['estimates'][k]:.6g} / "
            f"{res['engines']['mujoco-tree']['estimates'][k]:.6g})" for k, v in same.items()))
    return "\n".join(lines)
