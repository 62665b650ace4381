"""The fit's own accuracy check (sloshval.fitting.accuracy) and fits on MuJoCo."""

import os
import warnings

import pytest

import sloshval as sv
import sloshval.fitting.accuracy as accuracy
from sloshval.core.errors import AccuracyWarning
from tests.conftest import ROOT, SCENARIOS

SCENARIO = os.path.join(SCENARIOS, "fit-free-decay.toml")
RECORD = os.path.join(ROOT, "models", "data", "fit-free-decay.csv")


@pytest.fixture(scope="module")
def half_record(tmp_path_factory):
    """The shipped record's first 15 t_bar (151 samples): a fit of two parameters on it takes 1-2 s."""
    lines = open(RECORD).read().splitlines()
    path = tmp_path_factory.mktemp("rec") / "half.csv"
    path.write_text("\n".join(lines[:152]) + "\n")
    return str(path)


def _fit(record, timestep, names=("beta", "delta1"), **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = sv.fit(SCENARIO, record, fit=list(names), starts=kw.pop("starts", 1), engine="mujoco-tree",
                     run_options={"mujoco_timestep": timestep}, **kw)
    return res, [w for w in caught if issubclass(w.category, AccuracyWarning)]


def test_the_check_predicts_how_far_the_timestep_moves_the_estimates(half_record, monkeypatch):
    # 4 ms (lowered to 3.76 ms, 3 steps per sample) against a quarter of it: RK4's error falls 256-fold,
    # so the estimates at 0.94 ms stand for the exact engine's to 0.4 % of the shift
    monkeypatch.setattr(accuracy, "BIAS_FRACTION", 0.005)  # below what 3.76 ms gives: the check must fail
    coarse, warned = _fit(half_record, 0.004)
    monkeypatch.undo()
    fine, fine_warned = _fit(half_record, 0.001)
    acc = coarse.info["accuracy"]
    assert acc["integrator"] == "RK4" and acc["order"] == 4
    assert acc["check_timestep"] == pytest.approx(acc["timestep"] / 2)
    for name in ("beta", "delta1"):
        actual = coarse.estimates[name] - fine.estimates[name]
        # the predicted shift is first order in the engine's error and Richardson's estimate is
        # asymptotic: measured ratios 1.02 (beta) and 0.99 (delta1) on the whole record
        assert acc["shift"][name] == pytest.approx(actual, rel=0.1)
    assert not acc["met"] and max(acc["shift_over_stderr"].values()) > 0.005
    assert len(warned) == 1 and "a timestep of" in str(warned[0].message) and "--timestep" in str(warned[0].message)
    assert fine.info["accuracy"]["met"] and not fine_warned


@pytest.mark.slow
def test_the_shipped_example_on_mujoco_matches_scipy_without_warnings():
    """The README's fit example on MuJoCo's tree rig: no AccuracyWarning, the fit's own check met,
    and the estimates of the scipy engine to 4 significant digits (about 25 s)."""
    kw = dict(fit=["beta", "delta1", "delta2", "n"], n_range=(5, 7), starts=2)
    scipy = sv.fit(SCENARIO, RECORD, engine="scipy", **kw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mj = sv.fit(SCENARIO, RECORD, engine="mujoco-tree", **kw)
    assert not [w for w in caught if issubclass(w.category, AccuracyWarning)]
    assert mj.info["accuracy"]["met"]
    for name, value in scipy.estimates.items():
        assert f"{mj.estimates[name]:.3e}" == f"{value:.3e}", name
