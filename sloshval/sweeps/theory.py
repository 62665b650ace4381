"""The exact forced period-T orbit continued over the swept range beside the sweep, per outer
value (Floquet stability, folds), in the equations the sweep's engine solves."""

from __future__ import annotations

import math

from sloshval.core.errors import EngineError
from sloshval.inputs.excitation.analytic import excitation_period
from sloshval.sweeps.paths import resolve_path, set_value
from sloshval.sweeps.plan import SweepPlan, product

__all__ = ["continuation_model", "continue_theory"]


def continuation_model(engine: str) -> str:
    """The equations the exact orbits are continued in: eq. (14) beside its own engine, else the
    full geometric equations (8)-(9) (the MuJoCo rigs and `scipy` solve the full geometry)."""
    return "eq14" if engine == "scipy-eq14" else "full"


def continue_theory(plan: SweepPlan) -> dict:
    """The exact period-T orbit continued over the swept range, per outer value (see
    ``sloshval.theory.orbits.forced_periodic``); {"available": False, "reason": ...} where it cannot be."""
    from sloshval.theory.orbits.forced_periodic import continue_periodic  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.forced_periodic loads it)

    if plan.measure_time is not None or plan.period is None:
        return {"available": False, "reason": "the excitation is not periodic: no forced periodic orbit to continue"}
    swept = plan.vary[0]
    lo, hi = min(swept.values), max(swept.values)
    if lo == hi:
        return {"available": False, "reason": "a single swept value: nothing to continue"}
    table, _, name, check = resolve_path(plan.scenario, swept.path)
    if check == "integer":
        return {"available": False, "reason": f"{swept.path} takes integer values: no continuation in it"}
    model = continuation_model(plan.engine)
    branches, folds = [], []
    for combo in product([a.values for a in plan.vary[1:]]):
        base = plan.scenario
        outer = tuple((a.path, v) for a, v in zip(plan.vary[1:], combo))
        for path, v in outer:
            base = set_value(base, path, v)

        def system_at(value, base=base):
            sc = set_value(base, swept.path, value)
            exc = None if sc.excitation.is_zero else sc.excitation
            return sc.params, exc, excitation_period(sc.excitation), sc.scale

        def samples_at(value, base=base):
            sc = set_value(base, swept.path, value)
            return max(1, int(math.ceil(excitation_period(sc.excitation) / sc.dt_out - 1e-9)))

        entry = {p: v for p, v in outer}
        try:
            br = continue_periodic(system_at, (lo, hi), lo, samples_at=samples_at, model=model,
                                   ds=0.02 * (hi - lo), ds_max=0.1 * (hi - lo))
        except (EngineError, RuntimeError, ValueError) as exc:
            branches.append({**entry, "available": False, "reason": str(exc).splitlines()[0]})
            continue
        branches.append({**entry, "available": True, **br.as_dict()})
        for f in br.folds:
            folds.append({**entry, "value": f["value"], "x1_max": f["x1_max"], "max_modulus": f["max_modulus"]})
    return {"available": any(b["available"] for b in branches), "model": model, "branches": branches,
            "folds": folds}
