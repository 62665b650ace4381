"""The exact-orbit branch beside the README demo (`sloshval sweep models/scenarios/sweep-lateral-harmonic.toml
--vary excitation.omega=1.8:2.5:0.02 --tol 1e-3`), pinned to the numbers the continuation gave before it was
made fast (tests/data/continuation_pin.json, written by tests/data/make_continuation_pin.py at commit 3aaf024).
Only the continuation runs here, not MuJoCo."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sloshval.inputs.excitation.analytic import excitation_period
from sloshval.sweeps.paths import set_value
from sloshval.sweeps.plan import plan_sweep
from sloshval.sweeps.theory import continue_theory
from sloshval.theory.orbits import forced_periodic
from sloshval.theory.orbits.forced_periodic import continue_periodic

ROOT = Path(__file__).resolve().parents[2]
PIN = json.loads((ROOT / "tests" / "data" / "continuation_pin.json").read_text())
SCENARIO = ROOT / "models" / "scenarios" / "sweep-lateral-harmonic.toml"
#: points, folds and peaks agree with the pinned branch to 1e-8: the branch is solved to a corrector tolerance
#: of 1e-9 at integration rtol 1e-9, so two correct codes differ by a few 1e-9 (the pinned code's central-
#: difference parameter column and bisected folds, the new one's variational column and secant folds)
BRANCH_TOL = 1e-8
#: the largest Floquet modulus is an eigenvalue of a monodromy integrated at rtol 1e-9 (good to ~1e-7,
#: forced_periodic.STABILITY_MARGIN); the verdicts themselves must be identical
MODULUS_TOL = 1e-7


def _same_branch(got: dict, pin: dict):
    assert got["message"] == pin["message"] and got["converged"] == pin["converged"]
    assert len(got["values"]) == len(pin["values"]), "the step sequence changed"
    for key in ("values", "x1_max", "x2_max"):
        assert np.max(np.abs(np.subtract(got[key], pin[key]))) <= BRANCH_TOL, key
    assert np.max(np.abs(np.subtract(got["state0"], pin["state0"]))) <= BRANCH_TOL
    assert np.max(np.abs(np.subtract(got["max_modulus"], pin["max_modulus"]))) <= MODULUS_TOL
    assert list(got["stable"]) == list(pin["stable"])
    assert len(got["folds"]) == len(pin["folds"])
    for f, g in zip(got["folds"], pin["folds"]):
        assert abs(f["value"] - g["value"]) <= BRANCH_TOL and abs(f["x1_max"] - g["x1_max"]) <= BRANCH_TOL
        assert np.max(np.abs(np.subtract(f["state0"], g["state0"]))) <= BRANCH_TOL
        assert abs(f["max_modulus"] - g["max_modulus"]) <= MODULUS_TOL


def _system(plan):
    def system_at(value):
        sc = set_value(plan.scenario, "excitation.omega", value)
        return sc.params, sc.excitation, excitation_period(sc.excitation), sc.scale

    def samples_at(value):
        sc = set_value(plan.scenario, "excitation.omega", value)
        return max(1, int(math.ceil(excitation_period(sc.excitation) / sc.dt_out - 1e-9)))

    return system_at, samples_at


def test_branch_through_the_upper_fold_is_the_pinned_one():
    pin = PIN["fold"]
    plan = plan_sweep(SCENARIO, [PIN["demo"]["vary"]], tol=1e-3)
    system_at, samples_at = _system(plan)
    br = continue_periodic(system_at, tuple(pin["range"]), pin["start"], samples_at=samples_at, model="full",
                           guess=np.array(pin["guess"]), ds=pin["ds"], ds_max=pin["ds_max"])
    assert len(pin["folds"]) == 1  # the pinned piece holds the upper fold
    _same_branch({**br.as_dict(), "state0": br.state0}, pin)


@pytest.mark.slow
def test_demo_branch_is_the_pinned_one(monkeypatch):
    pin = PIN["demo"]
    plan = plan_sweep(SCENARIO, [pin["vary"]], tol=1e-3)
    # state0 is not in the sweep's JSON: keep the branch object the sweep's continuation returns
    captured = []
    monkeypatch.setattr(forced_periodic, "continue_periodic",
                        lambda *a, **k: captured.append(continue_periodic(*a, **k)) or captured[-1])
    (branch,) = continue_theory(plan)["branches"]
    assert branch["available"] and len(pin["folds"]) == 2
    _same_branch({**branch, "state0": captured[0].state0}, pin)
