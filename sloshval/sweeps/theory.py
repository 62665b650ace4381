"""The exact forced period-T orbit continued over the swept range beside the sweep, per outer
value (Floquet stability, folds), in the equations the sweep's engine solves."""

from __future__ import annotations

import math
import time

from sloshval.core.errors import EngineError
from sloshval.inputs.excitation.analytic import excitation_period
from sloshval.sweeps.paths import resolve_path, set_value
from sloshval.sweeps.plan import SweepPlan, product

__all__ = ["continuation_model", "continue_theory", "bounded_stretch", "Budget", "MAX_SHOOTS", "MAX_WALL_S"]

#: shooting integrations (one forcing period each, plain or with the variational equations) that one branch may
#: use: ten times the 1848 of the README sweep demo (71 values, two folds); a branch that needs more is cut off
#: and reported unavailable, never left to run on
MAX_SHOOTS = 20_000
#: and the wall-clock seconds all branches of one sweep may take together: the README demo's continuation took
#: 21 s alone and 185 s on two cores shared with other work; beyond this a branch is cut off the same way
MAX_WALL_S = 900.0


class Budget(Exception):
    """A continuation over its budget (not a RuntimeError or ValueError: the shooting must not take it for a
    failed integration and try again)."""


class _Meter:
    """Counts the model evaluations of one branch against MAX_SHOOTS and the sweep's deadline."""

    def __init__(self, deadline: float, wall: float):
        self.deadline, self.wall = deadline, wall
        self.left = self.shoots = MAX_SHOOTS

    def tick(self) -> None:
        self.left -= 1
        if self.left < 0:
            raise Budget(f"the continuation was stopped after {self.shoots} shooting integrations (its budget)")
        if time.monotonic() > self.deadline:
            raise Budget(f"the continuation was stopped after {self.wall:g} s (its budget)")


def bounded_stretch(values, diverged) -> tuple[float, float] | None:
    """The longest run of consecutive swept ``values`` (sorted) none of which is in ``diverged`` (the first
    of equal runs), as (lo, hi); None where no two neighbouring values are bounded."""
    ordered = sorted(values)
    best, run = None, []
    for v in ordered + [None]:
        if v is not None and v not in diverged:
            run.append(v)
            continue
        if len(run) >= 2 and (best is None or len(run) > len(best)):
            best = run
        run = []
    return (best[0], best[-1]) if best else None


def _diverged_values(chains, swept: str, outer: tuple) -> set:
    want = [[p, v] for p, v in outer]
    out = set()
    for c in chains or ():
        if [list(o) for o in c.get("outer", [])] == want:
            out |= {p[swept] for p in c.get("points", []) if p.get("diverged")}
    return out


def continuation_model(engine: str) -> str:
    """The equations the exact orbits are continued in: eq. (14) beside its own engine, else the
    full geometric equations (8)-(9) (the MuJoCo rigs and `scipy` solve the full geometry)."""
    return "eq14" if engine == "scipy-eq14" else "full"


def continue_theory(plan: SweepPlan, chains=None) -> dict:
    """The exact period-T orbit continued over the swept range, per outer value (see
    ``sloshval.theory.orbits.forced_periodic``); {"available": False, "reason": ...} where it cannot be.

    ``chains``: the sweep's chain results; where some of its points diverged, each branch is continued over
    the longest stretch of swept values whose points stayed bounded, and a note says so (a diverging value,
    ``excitation.amplitude = 1e6``, makes every period's integration arbitrarily stiff). Each branch has a
    budget of MAX_SHOOTS integrations, all of them MAX_WALL_S seconds."""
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
    branches, folds, notes = [], [], []
    deadline = time.monotonic() + MAX_WALL_S
    for combo in product([a.values for a in plan.vary[1:]]):
        base = plan.scenario
        outer = tuple((a.path, v) for a, v in zip(plan.vary[1:], combo))
        for path, v in outer:
            base = set_value(base, path, v)

        entry = {p: v for p, v in outer}
        where = "".join(f" at {p} = {v:g}" for p, v in outer)
        span = (lo, hi)
        diverged = _diverged_values(chains, swept.path, outer)
        if diverged:
            span = bounded_stretch(swept.values, diverged)
            bad = ", ".join(f"{v:g}" for v in sorted(diverged))
            if span is None:
                reason = f"the sweep's points diverged at {swept.path} = {bad}: no two neighbouring values bounded"
                branches.append({**entry, "available": False, "reason": reason})
                notes.append(f"no continuation{where}: {reason}")
                continue
            if span != (lo, hi):
                notes.append(f"continuation{where} over {swept.path} = {span[0]:g}..{span[1]:g} only: the sweep's "
                             f"points diverged at {bad}")
        meter = _Meter(deadline, MAX_WALL_S)

        def system_at(value, base=base, meter=meter):
            meter.tick()
            sc = set_value(base, swept.path, value)
            exc = None if sc.excitation.is_zero else sc.excitation
            return sc.params, exc, excitation_period(sc.excitation), sc.scale

        def samples_at(value, base=base):
            sc = set_value(base, swept.path, value)
            return max(1, int(math.ceil(excitation_period(sc.excitation) / sc.dt_out - 1e-9)))

        a, b = span
        try:
            br = continue_periodic(system_at, (a, b), a, samples_at=samples_at, model=model,
                                   ds=0.02 * (b - a), ds_max=0.1 * (b - a))
        except Budget as exc:
            branches.append({**entry, "available": False, "reason": str(exc)})
            notes.append(f"no continuation{where}: {exc}")
            continue
        except (EngineError, RuntimeError, ValueError) as exc:
            branches.append({**entry, "available": False, "reason": str(exc).splitlines()[0]})
            continue
        branches.append({**entry, "available": True, "range": [a, b], **br.as_dict()})
        for f in br.folds:
            folds.append({**entry, "value": f["value"], "x1_max": f["x1_max"], "max_modulus": f["max_modulus"]})
    return {"available": any(b["available"] for b in branches), "model": model, "branches": branches,
            "folds": folds, "notes": notes}
