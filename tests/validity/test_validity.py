"""`sloshval validity`: the map's files, its resumption, and its refusals."""

import json
import os

import numpy as np
import pandas as pd
import pytest

from sloshval.core.errors import InputError
from sloshval.validity.core import load_identification, validity_map
from tests.validity.conftest import SCENARIO


def test_map_writes_its_files_and_resumes(cli, small, tmp_path):
    out = tmp_path / "map"
    args = ["validity", small, "--fill-depths", "0.05", "--amplitudes", "0.02", "--omega", "1.5,1.9", "--settle", "2",
            "--measure", "2", "--workers", "1", "--out", str(out), "--json", "--quiet"]
    code, stdout, stderr = cli(args)
    assert code == 0, stderr
    first = json.loads(stdout)
    names = sorted(os.listdir(out))
    for name in ("validity.parquet", "validity.json", "map-fill-0.05.png", "curves-fill-0.05.png", "fill-0.05"):
        assert name in names
    df = pd.read_parquet(out / "validity.parquet")
    assert len(df) == 4 and set(df["direction"]) == {"up", "down"}  # 2 frequencies, up and down
    assert df["X_liquid_m"].gt(0).all() and df["force_liquid_N"].gt(0).all()
    assert set(df["regime"]) <= {"linear", "nonlinear", "bore"}
    assert {"amplitude_error", "force_error", "phase_error_rad", "holds_10", "holds_25"} <= set(df.columns)
    assert first["fills"][0]["chains"]["liquid"]["computed"] == 2
    # the same command again reuses every chain (resumable in --out) and gives the same map
    code, stdout, _ = cli(args)
    again = json.loads(stdout)
    assert again["fills"][0]["chains"]["liquid"] == {"reused": 2, "computed": 0}
    assert again["fills"][0]["chains"]["model"] == {"reused": 2, "computed": 0}
    pd.testing.assert_frame_equal(pd.read_parquet(out / "validity.parquet"), df)


@pytest.mark.parametrize("kwargs, match", [
    ({"fill_depths": [0.2]}, r"--fill-depths: 0\.2 m is h/a = 0\.2 of the tank's length, beyond the liquid engine's "
                             r"limit 0\.15"),
    ({"amplitudes": ""}, r"--amplitudes is empty"),
    ({"amplitudes": []}, r"--amplitudes is empty"),
    ({"omegas": "  "}, r"--omega is empty"),
    ({"engine": "shallow-water"}, r"--engine must be one of scipy"),
    ({"fill_depths": [-0.01]}, r"--fill-depths: -0\.01 is not a depth > 0 m"),
])
def test_bad_map_input_is_one_line(kwargs, match):
    args = {"scenario": SCENARIO, "fill_depths": [0.05], "amplitudes": [0.02], "omegas": [1.5]}
    args.update(kwargs)
    with pytest.raises(InputError, match=match) as info:
        validity_map(args.pop("scenario"), args.pop("fill_depths"), args.pop("amplitudes"), args.pop("omegas"), **args)
    assert "\n" not in str(info.value)


def test_identification_for_another_tank_is_refused(tmp_path):
    from sloshval.inputs.scenario import load_scenario

    path = tmp_path / "id.json"
    path.write_text(json.dumps({"tank": {"shape": "rectangular", "length": 2.0, "width": 1.0, "height": 0.2,
                                         "density": 1000.0},
                                "fills": [{"fill_depth": 0.05, "theta0": 0.3}]}))
    with pytest.raises(InputError, match=r"is for another tank: its \[tank\] length is 2\.0, the scenario's 1\.0"):
        load_identification(path, load_scenario(SCENARIO))


def test_identification_is_applied_per_fill(tmp_path):
    from sloshval.inputs.scenario import load_scenario
    from sloshval.validity.core import _at_fill

    sc = load_scenario(SCENARIO)
    path = tmp_path / "id.json"
    path.write_text(json.dumps({"tank": {"shape": "rectangular", "length": 1.0, "width": 1.0, "height": 0.2},
                                "fills": [{"fill_depth": 0.05, "theta0": 0.3, "beta": 2.0, "n": 4, "delta1": 0.1}]}))
    ident = load_identification(path, sc)
    model = _at_fill(sc, 0.05, ident[0.05])
    p = model.params
    # delta1 goes through d = 2 delta1 L m g/omega_l and back: rounding
    assert (p.theta0, p.beta, p.n) == (0.3, 2.0, 4) and p.delta1 == pytest.approx(0.1, rel=1e-14)
    # the tank's pendulum (m, l) is unchanged by the identification of the wall law
    assert p.lam == pytest.approx(_at_fill(sc, 0.05).params.lam)
    with pytest.raises(InputError, match="has no fill depth 0.06"):
        validity_map(sc, [0.06], [0.02], [1.5], identification=path)


def test_a_users_file_of_a_map_name_is_kept_unless_force(cli, small, tmp_path):
    out = tmp_path / "map"
    out.mkdir()
    (out / "validity.parquet").write_bytes(b"the user's own")
    (out / "notes.txt").write_text("mine")
    args = ["validity", small, "--fill-depths", "0.05", "--amplitudes", "0.02", "--omega", "1.5", "--settle", "1",
            "--measure", "1", "--workers", "1", "--out", str(out), "--quiet"]
    code, _, err = cli(args)
    assert code != 0 and "validity.parquet" in err and "--force" in err
    assert (out / "validity.parquet").read_bytes() == b"the user's own" and sorted(os.listdir(out)) == [
        "notes.txt", "validity.parquet"]  # refused before anything ran: nothing written
    code, _, err = cli([*args, "--force"])
    assert code == 0 and "replaced validity.parquet" in err
    assert (out / "notes.txt").read_text() == "mine"  # a file the map does not write stays


def test_the_nsd_side_is_in_the_map_and_matches_its_closed_form(small):
    from sloshval.inputs.scenario import load_scenario
    from sloshval.theory import equivalent_oscillator as eo
    from sloshval.validity.core import _at_fill

    res = validity_map(small, [0.05], [0.02], [1.5, 1.9], settle=2, measure=2, workers=1, linear=False)
    df = res.points
    assert {"X_nsd_m", "force_nsd_N", "phase_nsd", "amplitude_error_nsd", "force_error_nsd", "phase_error_nsd_rad",
            "nsd_holds_10", "nsd_holds_25", "nsd_converged"} <= set(df.columns)
    assert df["nsd_converged"].all()
    assert "fraction_nsd_holds_10" in res.summary["fills"][0] and res.summary["wall_s"]["nsd"] >= 0
    # the map's NSD point is the theory's: the whole liquid as m_d, F_x = 0.02 m/s^2, the rig of the scenario
    sc = _at_fill(load_scenario(small), 0.05)
    p, m_liq = sc.physical, float(sc.tank["model"]["m_liquid"])
    rig = eo.TankOnRods(p.M - m_liq, m_liq, p.k, p.c, p.L, p.g, 1.0, 0.05)
    up = eo.sweep_response(rig, [1.5, 1.9], 0.02)
    row = df[(df["direction"] == "up") & (df["omega"] == 1.9)].iloc[0]
    # the map's side runs this very closed form on the same inputs: equal but for rounding (rel 1e-12, phase 1e-12 rad)
    assert row["X_nsd_m"] == pytest.approx(up[1].X, rel=1e-12)
    assert row["phase_nsd"] == pytest.approx(up[1].phase, rel=0, abs=1e-12)
    # the error column is the stated formula of the row's own numbers (pytest's default rel 1e-6 covers rounding)
    assert row["amplitude_error_nsd"] == pytest.approx(abs(up[1].X - row["X_liquid_m"]) / row["X_liquid_m"])
    # --no-nsd leaves the side out
    res = validity_map(small, [0.05], [0.02], [1.5], settle=1, measure=1, workers=1, linear=False, nsd=False)
    assert not any("nsd" in c for c in res.points.columns)


@pytest.mark.parametrize("kwargs, match", [
    ({"nsd_mass": 80.0}, r"`nsd_mass` = 80\.0 kg must be at most the liquid's mass at fill depth 0\.05 m, 50\.0 kg"),
    ({"nsd_mass": -1.0}, r"`nsd_mass` must be a mass > 0 kg \(the NSD oscillator's m_d\), got -1\.0"),
    ({"nsd_coefficients": (1.075, 0.007)}, r"`nsd_coefficients` must be an NSDCoefficients, got tuple"),
])
def test_bad_nsd_input_is_one_line_before_anything_runs(kwargs, match, tmp_path):
    with pytest.raises(InputError, match=match) as info:
        validity_map(SCENARIO, [0.05], [0.02], [1.5], out=str(tmp_path / "map"), **kwargs)
    assert "\n" not in str(info.value) and not (tmp_path / "map").exists()


def test_the_nsd_side_needs_a_harmonic_on_x():
    from sloshval.inputs.scenario import load_scenario
    from sloshval.validity.core import harmonic_field

    sc = load_scenario(SCENARIO).with_excitation("sawtooth(axis=x, p0=0.1, a=2)")
    with pytest.raises(InputError, match=r"the nsd side needs one harmonic excitation on the x axis, got .*--no-nsd"):
        harmonic_field(sc)
    omega, F_hat = harmonic_field(load_scenario(SCENARIO))  # the shipped 0.02 m/s^2 cos(1.7 t)
    # read back from the scenario's numbers: exact but for unit conversion rounding
    assert omega == pytest.approx(1.7, rel=1e-12) and F_hat == pytest.approx(0.02, rel=1e-12, abs=1e-15)


def test_section_drift_measures_what_is_left_of_the_transient():
    from sloshval.validity.core import section_drift

    pts = pd.DataFrame({"poincare": [[0.5, 0.5, 0.5], [0.4, 0.45, 0.5], [], [0.1, 0.2]],
                        "x1_max": [0.8, 1.0, 0.3, float("nan")]})
    d = section_drift(pts)
    assert d[0] == 0.0  # a settled period-1 response repeats its section exactly
    assert d[1] == pytest.approx(0.1, rel=1e-12)  # (0.5 - 0.4)/1.0, to rounding
    assert np.isnan(d[2]) and np.isnan(d[3])  # no section, no amplitude: not a number, never 0


def test_the_map_reports_its_own_settling(small):
    res = validity_map(small, [0.05], [0.02], [1.5, 1.9], settle=2, measure=2, workers=1, linear=False, nsd=False)
    df, fill = res.points, res.summary["fills"][0]
    assert {"drift_liquid", "drift_model"} <= set(df.columns)
    assert df["drift_liquid"].ge(0).all() and df["drift_model"].ge(0).all()
    # after 2 periods from rest the lightly damped sloshing mode is far from settled: the check must see it
    assert fill["median_drift_model"] > 0.05 and fill["fraction_drift_above_5_model"] > 0
