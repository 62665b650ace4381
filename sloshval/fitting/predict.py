"""Prediction, not just fit: the pendulum model identified on one liquid record predicts the tank on the rods
at an excitation it was not fitted on, against the liquid engine, beside the linear equivalent model.

The model's measure is the error of that prediction on the tank's motion X(t) [m]:

* ``rms``: RMS(X_model - X_liquid) / RMS(X_liquid) over the whole target run;
* ``amplitude``: (max |X_model| - max |X_liquid|) / max |X_liquid| over the last third of the run (the
  response once the start-up has mostly passed).

Two models, both identified on the same record by ``sloshval fit``:

* the **pendulum-impact model**: the [fit] table's names of the identification scenario, else ``WALL_FIT``
  (theta0, beta, delta1, mu, n profiled over 5..7);
* the **linear equivalent model**: the pendulum without walls (beta = 0), its m (mu) and damping delta1
  identified on the same record, l the tank's. So the value of the wall term is measured against a model
  that had the same chance to fit, not against the tank table's nominal values alone; the tank table's own
  linear pendulum (beta = 0, the [rig] delta1, the tank's m) is reported too.

``python -m sloshval.fitting.predict ID_SCENARIO [ID_RECORD] TARGET_SCENARIO`` prints the three errors (without
ID_RECORD: the identification scenario's [fit] records, fitted jointly).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from sloshval.core.errors import InputError
from sloshval.engines.registry import run_engine, simulate
from sloshval.fitting.core import fit
from sloshval.fitting.spec import load_fit_scenario

__all__ = ["predict_model", "prediction_errors", "identify_and_predict", "LINEAR_NAMES", "WALL_FIT"]

#: the linear equivalent model's fitted names (beta = 0: no wall)
LINEAR_NAMES = ("delta1", "mu")
#: the pendulum-impact model's fit when the identification scenario has no [fit] table (that of the shipped
#: liquid protocols, docs/fit.md): theta0 from the scenario's [tank] theta0
WALL_FIT = {"fit": ("theta0", "beta", "delta1", "mu", "n"), "n_range": (5, 7), "starts": 3,
            "bounds": {"theta0": (0.01, 0.4), "beta": (0.01, 100.0), "delta1": (0.0001, 0.5)}}


def predict_model(target, estimates: dict, n: int):
    """The scipy full model on ``target`` with ``estimates`` (dimensionless names) and exponent ``n``; the
    target's physical initial angles are kept while theta0 moves (as in the fit). Returns its Trajectory."""
    vals = {k: v for k, v in estimates.items() if k != "n"}
    params = target.params.replace(n=n, **vals)
    ratio = target.params.theta0 / params.theta0
    x0 = tuple(np.array(target.x0, float) * ratio)
    v0 = tuple(np.array(target.v0, float) * ratio)
    return simulate(params, x0, v0, target.t_end, engine="scipy",
                    excitation=None if target.excitation.is_zero else target.excitation, dt_out=target.dt_out,
                    scale=target.scale, **target.options.as_dict())


def _x_tank(tr, tbar, L: float, theta0: float) -> np.ndarray:
    """X = L sin(theta0 x2) at ``tbar`` (the liquid's output times: the model's own grid, so the interpolation
    is exact but for rounding of the times)."""
    return L * np.sin(theta0 * np.interp(tbar, tr.t, tr.x[:, 1]))


def prediction_errors(x_liquid: np.ndarray, x_model: np.ndarray) -> dict:
    """``rms`` and ``amplitude`` errors of x_model against x_liquid (same times; see the module docstring)."""
    x_liquid, x_model = np.asarray(x_liquid, float), np.asarray(x_model, float)
    rms = float(np.sqrt(np.mean((x_model - x_liquid) ** 2)) / np.sqrt(np.mean(x_liquid**2)))
    tail = slice(2 * x_liquid.size // 3, None)
    a_liq = float(np.max(np.abs(x_liquid[tail])))
    amp = (float(np.max(np.abs(x_model[tail]))) - a_liq) / a_liq
    return {"rms": rms, "amplitude": amp, "max_abs_X_liquid": a_liq}


def identify_and_predict(id_scenario, id_record, target_scenario, *, progress=None) -> dict:
    """Fit the pendulum-impact model (the [fit] table of ``id_scenario``) and the linear equivalent model on
    ``id_record`` (None: the [fit] records of ``id_scenario``, fitted jointly), run the liquid engine on
    ``target_scenario`` and both models on it: the errors and the estimates. The linear model fits those of
    delta1 and mu that the pendulum-impact model fits (both, without a [fit] table)."""
    say = progress or (lambda line: None)
    t0 = time.perf_counter()
    sc_id, spec = load_fit_scenario(id_scenario)
    target, _ = load_fit_scenario(target_scenario)
    if target.tank is None or sc_id.tank is None or target.tank["tables"]["tank"] != sc_id.tank["tables"]["tank"]:
        raise InputError(f"{target_scenario}: the target's [tank] must be the identification scenario's (the same "
                         f"tank and fill), got {None if target.tank is None else target.tank['tables']['tank']!r}")
    if id_record is None and not spec.records:
        raise InputError(f"{id_scenario}: no identification record is given and the scenario has no [fit] records")
    say("fitting the pendulum-impact model ...")
    wall = fit(id_scenario, id_record) if spec.fit else fit(id_scenario, id_record, **WALL_FIT)
    say("fitting the linear equivalent model (beta = 0) ...")
    lin_sc = sc_id.replace(params=sc_id.params.replace(beta=0.0))
    names = [n for n in LINEAR_NAMES if n in (spec.fit or WALL_FIT["fit"])] or list(LINEAR_NAMES)
    linear = fit(lin_sc, list(spec.records) if id_record is None else id_record, names, starts=2)
    say("running the liquid engine on the target ...")
    t1 = time.perf_counter()
    liq = run_engine("shallow-water", target)
    t_liquid = time.perf_counter() - t1
    L, th = target.physical.L, target.params.theta0
    x_liq = liq.meta["liquid"].columns["X"]
    t_s = liq.meta["liquid"].columns["t"]
    tbar = t_s * target.physical.time_scale
    records = [str(id_record)] if id_record is not None else [str(r[0]) for r in spec.records]
    out = {"target": target.path or target.name,
           "identification": {"scenario": sc_id.path, "record": ", ".join(records)}, "models": {}}
    nominal = {"beta": 0.0}
    for label, est, n, res in (("pendulum-impact", wall.estimates, wall.n, wall),
                               ("linear (identified)", {**linear.estimates, "beta": 0.0}, target.params.n, linear),
                               ("linear (tank table)", nominal, target.params.n, None)):
        tr = predict_model(target, est, n)
        theta0 = est.get("theta0", th)
        # the model's x2 = phi/theta0 of its own theta0; X = L sin(phi)
        err = prediction_errors(x_liq, _x_tank(tr, tbar, L, theta0))
        out["models"][label] = {"estimates": {k: float(v) for k, v in est.items()}, "n": int(n), **err,
                                **({"fit_chi2": res.info["goodness_of_fit"]["chi2"], "fits": res.info["fits"],
                                    "identifiability": dict(res.identifiability)} if res is not None else {})}
    out["liquid_s"] = t_liquid
    out["wall_s"] = time.perf_counter() - t0
    return out


def text(result: dict) -> str:
    lines = [f"prediction of {result['target']} (tank on the rods) from the fit to "
             f"{result['identification']['record']}",
             "", f"{'model':<22}{'RMS error of X':>16}{'amplitude error':>17}  estimates"]
    for label, m in result["models"].items():
        est = ", ".join(f"{k} {v:.5g}" for k, v in m["estimates"].items()) + f", n {m['n']}"
        lines.append(f"{label:<22}{m['rms']:>15.2%} {m['amplitude']:>+16.2%}  {est}")
    first = next(iter(result["models"].values()))
    lines += ["", f"liquid: max |X| over the last third {first['max_abs_X_liquid'] * 1e3:.2f} mm; liquid run "
              f"{result['liquid_s']:.1f} s, all {result['wall_s']:.1f} s"]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sloshval.fitting.predict", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="+", metavar="ID_SCENARIO [ID_RECORD] TARGET_SCENARIO",
                    help="the identification scenario, its record (left out: the scenario's [fit] records, fitted "
                         "jointly) and the target")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        if len(args.scenarios) not in (2, 3):
            raise InputError(f"give ID_SCENARIO [ID_RECORD] TARGET_SCENARIO, got {len(args.scenarios)} arguments")
        id_scenario, *rec, target = args.scenarios
        res = identify_and_predict(id_scenario, rec[0] if rec else None, target,
                                   progress=lambda s: sys.stderr.write(s + "\n"))
    except InputError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    if args.json:
        import json  # noqa: PLC0415

        print(json.dumps(res, indent=2, default=lambda o: None if isinstance(o, float) and math.isnan(o) else o))
    else:
        print(text(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
