"""Regenerate tests/data/continuation_pin.json: the README demo's exact-orbit branch as the code of
commit 3aaf024 (before the fast continuation) computed it. Run from a checkout of that commit:

    python tests/data/make_continuation_pin.py OUT.json
"""

import json
import math
import sys
import time

import sloshval.theory.orbits.forced_periodic as fp

try:
    from sloshval.inputs.excitation.analytic import excitation_period
except ImportError:  # the layout of commit 3aaf024, where the pinned numbers come from
    from sloshval.inputs.excitation.analytic import excitation_period
from sloshval.sweeps.paths import set_value
from sloshval.sweeps.plan import plan_sweep
from sloshval.sweeps.theory import continue_theory

SCENARIO = "models/scenarios/sweep-lateral-harmonic.toml"
RANGES = {"demo": "excitation.omega=1.8:2.5:0.02"}

captured = []
_continue = fp.continue_periodic


def _capture(*args, **kwargs):
    captured.append(_continue(*args, **kwargs))
    return captured[-1]


fp.continue_periodic = _capture
out = {}
for name, vary in RANGES.items():
    plan = plan_sweep(SCENARIO, [vary], tol=1e-3)
    t0 = time.perf_counter()
    th = continue_theory(plan)
    br = th["branches"][0]
    out[name] = {"vary": vary, "seconds": time.perf_counter() - t0,
                 "values": br["values"], "x1_max": br["x1_max"], "x2_max": br["x2_max"],
                 "state0": captured[-1].state0.tolist(), "max_modulus": br["max_modulus"], "stable": br["stable"], "folds": br["folds"],
                 "message": br["message"], "converged": br["converged"], "model": br["model"]}
    print(name, len(br["values"]), "points", len(br["folds"]), "folds", f"{out[name]['seconds']:.1f} s")

# the fast variant: from the demo branch's point nearest omega = 2.378, over (2.37, 2.40), which holds the
# upper fold, with the demo's steps (ds = 0.02 * 0.7, ds_max = 0.1 * 0.7)
plan = plan_sweep(SCENARIO, [RANGES["demo"]], tol=1e-3)
demo = out["demo"]
k = min(range(len(demo["values"])), key=lambda i: abs(demo["values"][i] - 2.378))
guess, start = demo["state0"][k], demo["values"][k]


def system_at(value):
    sc = set_value(plan.scenario, "excitation.omega", value)
    return sc.params, sc.excitation, excitation_period(sc.excitation), sc.scale


def samples_at(value):
    sc = set_value(plan.scenario, "excitation.omega", value)
    return max(1, int(math.ceil(excitation_period(sc.excitation) / sc.dt_out - 1e-9)))


t0 = time.perf_counter()
br = fp.continue_periodic(system_at, (2.37, 2.40), start, samples_at=samples_at, model="full", guess=guess,
                          ds=0.014, ds_max=0.07)
d = br.as_dict()
out["fold"] = {"start": start, "guess": guess, "range": [2.37, 2.40], "ds": 0.014, "ds_max": 0.07,
               "seconds": time.perf_counter() - t0, "state0": br.state0.tolist(),
               **{key: d[key] for key in ("values", "x1_max", "x2_max", "max_modulus", "stable", "folds", "message",
                                          "converged", "model")}}
print("fold", len(br.values), "points", len(br.folds), "folds", f"{out['fold']['seconds']:.1f} s")
json.dump(out, open(sys.argv[1], "w"), indent=0)
