"""The engine-to-engine matrix: one scenario set through every engine that solves the full rig.

Six engines: MuJoCo on the parallelogram and on the tree rig, Pinocchio on the same two files,
and the scipy full equations (8)-(9) given the inertias read back from each rig. Every engine
runs one PhysicalParams (the paper's set on the default scale with J_rod = 1e-6, J_bob = 1e-8
kg m^2), so the two rigs are the same system and all six solve one ODE: any pair may be held
to its engines' own errors. Four scenarios: a free impacting decay, a forced lateral harmonic,
a parametric vertical harmonic, and localised and rod damping on.

Each engine's own error is estimated in the run: MuJoCo by halving its timestep (Richardson
at the rig's order, 4 for the tree, 2 for the parallelogram whose connect's softness is
order 2), the DOP853 engines by a run at a ten times tighter rtol. A pair's tolerance is the
sum of its two engines' error budgets (``BUDGETS``): if each engine lies within its budget of
the true solution, the two lie within the sum of each other. A check holds each engine's
estimated error to its budget, so the pair tolerances rest on measured numbers.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from sloshval.engines.registry import simulate
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams
from sloshval.validation.cases import Case, Check, Measurement, register

__all__ = ["ENGINES", "SCENARIOS", "BUDGETS", "PAIRS", "run_matrix", "pair_name"]

#: label -> simulate() options
ENGINES = {
    "mujoco": {"engine": "mujoco"},
    "mujoco-tree": {"engine": "mujoco-tree"},
    "pinocchio": {"engine": "pinocchio"},
    "pinocchio-tree": {"engine": "pinocchio-tree"},
    "scipy[tree]": {"engine": "scipy", "scipy_inertia": "tree"},
    "scipy[parallelogram]": {"engine": "scipy", "scipy_inertia": "parallelogram"},
}
#: the inertias beyond the paper's point masses [kg m^2], the same for both rigs
J_ROD, J_BOB = 1e-6, 1e-8
PAPER = DimensionlessParams()
T_END = 10.0
#: name -> (params, x0, v0, excitation)
SCENARIOS = {
    "free impacting decay": (PAPER, (1.2, 0.3), (0.0, 0.5), None),
    "forced lateral harmonic": (PAPER, (0.5, 0.0), (0.0, 0.0), "harmonic(axis=x, amplitude=0.1, omega=1.5)"),
    "parametric vertical": (PAPER, (0.8, 0.2), (0.0, 0.0), "harmonic(axis=y, amplitude=0.3, omega=2.0)"),
    "damping on": (PAPER.replace(delta1=0.05, delta2=0.02, p=1), (1.2, 0.3), (0.0, 0.5), None),
}
#: Each engine's error budget (max state error, paper coordinates, over T_END) and its reason.
#: Measured own errors (``_own_error``, the largest of the four scenarios): MuJoCo parallelogram
#: 1.5e-7, tree 1.1e-7 (default timesteps), Pinocchio 8.0e-9 (parallelogram) and 1.1e-9 (tree),
#: scipy 2.2e-9 (DOP853 at rtol 1e-11). The budgets are two to five times these, for the
#: estimates' own uncertainty: over 20 t_bar the measured pair differences came within 1.07 times
#: the sum of the two estimates, and a DOP853 run's error does not scale exactly with its rtol.
BUDGETS = {
    "mujoco": (4e-7, "the connect's softness (solref time constant 2 timesteps, an order-2 error) and RK4 at "
                     "the default 0.5 ms: its step-halving estimate measured 1.5e-7"),
    "mujoco-tree": (3e-7, "RK4 at the wall-rule timestep (order 4): its step-halving estimate measured 1.1e-7"),
    "pinocchio": (2e-8, "DOP853 at rtol 1e-11 (Baumgarte keeps the connect's drift near 1e-11 m): "
                        "estimate against rtol 1e-12 measured 8.0e-9"),
    "pinocchio-tree": (5e-9, "DOP853 at rtol 1e-11: estimate against rtol 1e-12 measured 1.1e-9"),
    "scipy[tree]": (5e-9, "DOP853 at rtol 1e-11: estimate against rtol 1e-12 measured 2.2e-9"),
    "scipy[parallelogram]": (5e-9, "DOP853 at rtol 1e-11: estimate against rtol 1e-12 measured 2.2e-9"),
}
#: how much tighter the DOP853 check runs are (rtol and atol divided by it)
TIGHTER = 10.0
#: Richardson order per MuJoCo rig
MUJOCO_ORDER = {"mujoco": 2, "mujoco-tree": 4}


def pair_name(a: str, b: str) -> str:
    return f"{a} vs {b}"


PAIRS = [pair_name(a, b) for a, b in itertools.combinations(ENGINES, 2)]


def _own_error(label: str, base, physical, x0, v0, excitation) -> float:
    """The engine's own error on this run: step halving (MuJoCo) or a tighter DOP853 run."""
    kw = dict(ENGINES[label])
    if label in MUJOCO_ORDER:
        kw["mujoco_timestep"] = base.meta["timestep"] / 2.0
        p = MUJOCO_ORDER[label]
        fine = simulate(physical, x0, v0, T_END, excitation=excitation, **kw)
        return float(np.max(np.abs(base.state - fine.state))) * 2.0**p / (2.0**p - 1.0)
    prefix = "pinocchio" if label.startswith("pinocchio") else "scipy"
    kw[f"{prefix}_rtol"] = 1e-11 / TIGHTER
    kw[f"{prefix}_atol"] = 1e-12 / TIGHTER
    fine = simulate(physical, x0, v0, T_END, excitation=excitation, **kw)
    return float(np.max(np.abs(base.state - fine.state)))


def run_matrix(scenarios=None, engines=None, own_errors: bool = True) -> dict:
    """Run every engine on every scenario: the pairwise max state errors (max over scenarios), per
    scenario, each engine's own error estimate and its wall time per simulated t_bar."""
    scenarios = SCENARIOS if scenarios is None else scenarios
    labels = [k for k in ENGINES if engines is None or k in engines]  # pairs named in the order of ENGINES
    worst = {pair_name(a, b): 0.0 for a, b in itertools.combinations(labels, 2)}
    per = {}
    own = dict.fromkeys(labels, 0.0)
    us = {k: [] for k in labels}
    trajs = {}
    for name, (params, x0, v0, exc) in scenarios.items():
        physical = params.to_physical(DEFAULT_SCALE, J_rod=J_ROD, J_bob=J_BOB)
        runs = {}
        for label in labels:
            start = time.perf_counter()
            runs[label] = simulate(physical, x0, v0, T_END, excitation=exc, **ENGINES[label])
            us[label].append((time.perf_counter() - start) / T_END * 1e6)
            if own_errors:
                own[label] = max(own[label], _own_error(label, runs[label], physical, x0, v0, exc))
        row = {}
        for a, b in itertools.combinations(labels, 2):
            err = float(np.max(np.abs(runs[a].state - runs[b].state)))
            row[pair_name(a, b)] = err
            worst[pair_name(a, b)] = max(worst[pair_name(a, b)], err)
        per[name] = row
        if name == next(iter(scenarios)):
            trajs = {lab: runs[lab] for lab in labels}
    matrix = [[0.0 if a == b else worst[pair_name(*sorted((a, b), key=labels.index))] for b in labels]
              for a in labels]
    return {"engines": labels, "max_error": matrix, "pairs": worst, "per_scenario": per, "own_error": own,
            "us_per_t_bar": {k: float(np.median(v)) for k, v in us.items()}, "trajectories": trajs}


def tolerances() -> dict:
    return {pair_name(a, b): BUDGETS[a][0] + BUDGETS[b][0] for a, b in itertools.combinations(ENGINES, 2)}


def _run(quick: bool) -> Measurement:
    try:
        import sloshval.engines.pinocchio  # noqa: F401, PLC0415  (defers pinocchio: only to learn whether it imports)
    except ImportError as exc:
        return Measurement(skipped=f"the Pinocchio engine does not import ({type(exc).__name__}: {exc}); "
                                   f"install `pin` (make install)")
    res = run_matrix()
    tol = tolerances()
    labels = res["engines"]
    checks = [Check(f"own error of {k}", res["own_error"][k], BUDGETS[k][0], BUDGETS[k][1]) for k in labels]
    details = {
        "matrix": {"engines": labels, "max_error": res["max_error"],
                   "tolerance": [[0.0 if a == b else tol[pair_name(*sorted((a, b), key=labels.index))]
                                  for b in labels] for a in labels]},
        "per_scenario": res["per_scenario"], "own_error": res["own_error"], "us_per_t_bar": res["us_per_t_bar"],
        "scenarios": {k: {"x0": list(v[1]), "v0": list(v[2]), "excitation": v[3], "params": str(v[0])}
                      for k, v in SCENARIOS.items()},
        "t_end": T_END, "J_rod": J_ROD, "J_bob": J_BOB,
    }
    worst = max(res["pairs"], key=lambda k: res["pairs"][k] / tol[k])
    return Measurement(measured=res["pairs"][worst], expected=0.0, error=res["pairs"], checks=tuple(checks),
                       details=details, trajectories={f"{k}": v for k, v in res["trajectories"].items()})


register(Case(
    id="cross.engine-matrix", figure="cross-check",
    title="six engines on one scenario set: MuJoCo and Pinocchio on both MJCF rigs, scipy with each rig's inertias",
    engines=tuple(e for e in ENGINES if e != "shallow-water"),
    quantity=f"max |state difference| (paper coordinates) over {T_END:g} t_bar, max over four scenarios (free "
             f"impacting, lateral harmonic, vertical parametric, damped), for every engine pair",
    tolerance=tolerances(),
    reason="each pair: the sum of its engines' error budgets (an engine within its budget of the true solution "
           "puts any two within the sum); " + "; ".join(f"{k} {v[0]:g}: {v[1]}" for k, v in BUDGETS.items()),
    run=_run, quick=False, seconds=24,
))
