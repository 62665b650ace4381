"""The fit's own accuracy check: how far the engine's integration error moves the estimates.

A fit needs its engine accurate enough that the estimates do not depend on the engine's
setting, not that every trajectory meets a fixed state tolerance. So instead of checking each
of its runs (a MuJoCo run's step doubling against ``DEFAULT_TOL``, a state error that says
nothing of the estimates), a fit checks once, at its optimum:

* the optimum is run again at a finer setting: half the timestep for MuJoCo (both divide the
  output interval), rtol / 100 for scipy;
* the error e of the fit's own run in the weighted residuals: Richardson's
  (r_h - r_h/2) 2^p / (2^p - 1) with p the rig's and integrator's order
  (``sloshval.engines.mujoco.steps.error_order``), or r_rtol - r_rtol/100 for scipy (the
  finer run's own error is about a hundredth of it);
* the shift of the estimates that this error causes (the fit's estimate minus the one an exact
  engine would give), to first order: minus the least-squares solution of J dz = e, J the
  scaled Jacobian at the optimum (the exact model's residual is r - e, and J^T r = 0 at the
  optimum);
* the check is met when no estimate moves by more than ``BIAS_FRACTION`` of its standard
  error. The change of the cost, and of the chosen n's BIC, is reported beside it.

When the check is not met, the fit warns (an ``AccuracyWarning``) with the setting that would
meet it.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from sloshval.core.errors import AccuracyWarning

__all__ = ["BIAS_FRACTION", "SCIPY_FINER", "engine_accuracy"]

#: the largest shift of an estimate that the engine's error may cause, as a fraction of the
#: estimate's standard error: the 95 % interval then moves by at most 0.05 / 1.96 = 2.6 % of its
#: half-width, and the estimate by a twentieth of its own uncertainty
BIAS_FRACTION = 0.05
#: the finer scipy run of the check: rtol divided by this (not below scipy's floor)
SCIPY_FINER = 100.0
#: scipy's solve_ivp raises any rtol below 100 machine epsilons to that
RTOL_FLOOR = 100 * np.finfo(float).eps


def engine_accuracy(model, residuals, x_hat: np.ndarray, r: np.ndarray, Jz: np.ndarray, scale: np.ndarray,
                    stderr: dict, names, n: int, m: int) -> dict:
    """The check at the optimum x_hat (weighted residuals r, Jacobian Jz in the variables scaled by
    ``scale``, on the first m record times at n): a dict for the fit's result; warns when it is
    not met."""
    if model.engine.startswith("mujoco"):
        from sloshval.engines.mujoco.steps import error_order  # noqa: PLC0415  (defers mujoco: its steps import it)

        meta = model.last[0].meta
        h, integrator = float(meta["timestep"]), meta.get("integrator", "RK4")
        order = error_order("parallelogram" if model.engine == "mujoco" else "tree", integrator)
        fine = model.evaluate([x_hat], m, n, timestep=h / 2.0)[0]
        factor = 2.0 ** order / (2.0 ** order - 1.0)
        setting = {"timestep": h, "check_timestep": h / 2.0, "integrator": integrator, "order": order}
        what = f"{model.engine} ({integrator}, order {order}) at timestep {h * 1e3:.4g} ms"
    else:
        finer = max(model.rtol / SCIPY_FINER, RTOL_FLOOR)
        fine = model.evaluate([x_hat], m, n, rtol=finer)[0]
        factor = 1.0
        setting = {"rtol": model.rtol, "check_rtol": finer}
        what = f"{model.engine} at rtol {model.rtol:.3g}"
    if fine is None:
        info = dict(setting, met=False, reason=f"{what}: the finer run of the accuracy check failed at the optimum")
        warnings.warn(f"fit on {info['reason']}", AccuracyWarning, stacklevel=3)
        return info
    e = (r - (residuals.weighted(fine, m) - residuals.target(m))) * factor
    dz = np.linalg.lstsq(Jz, e, rcond=None)[0]
    shift = {k: -float(v) for k, v in zip(names, dz * scale)}
    fraction = {k: abs(shift[k]) / stderr[k] for k in names
                if math.isfinite(stderr.get(k, math.nan)) and stderr[k] > 0}
    cost, cost_exact = float(r @ r), float((r - e) @ (r - e))
    worst = max(fraction, key=fraction.get) if fraction else None
    met = worst is None or fraction[worst] <= BIAS_FRACTION
    info = dict(setting, shift=shift, shift_over_stderr=fraction, bias_fraction=BIAS_FRACTION,
                cost=cost, cost_change=cost_exact - cost,
                bic_change=r.size * math.log(cost_exact / cost) if cost > 0 and cost_exact > 0 else math.nan,
                met=met)
    if worst is None:
        info["reason"] = f"{what}: no estimate has a finite standard error to compare its shift with"
    else:
        rel = "<=" if met else ">"
        info["reason"] = (f"{what}: the engine's error at the optimum moves the estimates by at most "
                          f"{fraction[worst]:.2g} of their standard errors ({worst}; {rel} {BIAS_FRACTION})")
    if not met:
        if "timestep" in setting:
            suggest = setting["timestep"] * 0.8 * (BIAS_FRACTION / fraction[worst]) ** (1.0 / setting["order"])
            advice = f"a timestep of {suggest:.3g} s or less would meet it (--timestep)"
        else:
            advice = "a tighter rtol ([fit] rtol) would meet it"
        info["suggested"] = advice
        warnings.warn(f"fit on {info['reason']}; {advice}", AccuracyWarning, stacklevel=3)
    return info
