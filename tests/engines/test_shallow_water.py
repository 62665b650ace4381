"""The liquid engine `shallow-water`: its door, its limits, its outputs, its excitation units."""

import json
import math
import os

import numpy as np
import pandas as pd
import pytest

import sloshval as sv
from sloshval.core.errors import EngineError, InputError
from sloshval.engines.liquid.coupled import LiquidTank, Rods, ShakeTable, integrate
from sloshval.inputs.excitation.base import physical_force
from sloshval.inputs.excitation.spec import parse_excitation
from sloshval.inputs.scenario import load_scenario, scenario_from_dict
from tests.conftest import SCENARIOS

RODS = os.path.join(SCENARIOS, "shallow-tank-rods.toml")
TABLE = os.path.join(SCENARIOS, "shallow-tank-shake-table.toml")


def _tables(**changes):
    """The tables of a small rods scenario (the shipped tank at 40 cells, 2 t_bar); ``changes`` by table."""
    data = {
        "name": "t",
        "tank": {"shape": "rectangular", "length": 1.0, "width": 1.0, "height": 0.2, "fill_depth": 0.05},
        "rig": {"M_empty": 50.0, "L": 1.0, "k": 1465.1},
        "liquid": {"cells": 40},
        "initial": {"x": [0.0, 0.0], "v": [0.0, 0.05]},
        "run": {"t_end": 2.0, "engines": ["shallow-water"]},
    }
    for table, value in changes.items():
        if value is None:
            data.pop(table, None)
        elif isinstance(value, dict) and isinstance(data.get(table), dict):  # merged; a key set to None goes
            data[table] = {k: v for k, v in {**data[table], **value}.items() if v is not None}
        else:
            data[table] = value
    return data


def _run(data):
    return sv.run_engine("shallow-water", scenario_from_dict(data))


def test_registry_runs_the_liquid_engine():
    tr = _run(_tables())
    assert tr.source == "shallow-water" and tr.meta["engine"] == "shallow-water"
    rec = tr.meta["liquid"]
    # the paper's coordinates on the output grid, and the SI record beside them
    assert tr.t[-1] == pytest.approx(2.0) and rec.t[-1] == pytest.approx(2.0 / tr.physical.time_scale)
    assert np.all(np.isfinite(tr.x)) and np.max(np.abs(tr.x[:, 1])) > 0
    # x2 = phi/theta0 and X = L sin(phi): the same motion in both records
    np.testing.assert_allclose(rec.columns["X"], np.sin(tr.x[:, 1] * tr.params.theta0), rtol=1e-12, atol=1e-15)
    # the liquid's mass is kept to rounding (finite volumes, closed walls)
    assert np.max(np.abs(rec.columns["mass"] - 50.0)) < 1e-12


def test_equivalent_angle_follows_the_centre_of_mass():
    tr = _run(_tables(initial={"x": [0.2, 0.0], "v": [0.0, 0.0]}))
    rec, p = tr.meta["liquid"], tr.physical
    # the initial first mode was scaled to the pendulum's angle: m_liq x_cm = m l sin(theta_eq)
    assert tr.x[0, 0] == pytest.approx(0.2, rel=1e-12)
    sin_eq = 50.0 * rec.columns["x_cm"] / (p.m * p.l)
    np.testing.assert_allclose(np.sin(tr.x[:, 0] * p.theta0), sin_eq, rtol=1e-12, atol=1e-15)


def test_run_writes_record_and_surface(cli, tmp_path):
    out = tmp_path / "out"
    code, stdout, _ = cli("run", TABLE, "--out", str(out), "--json", "--excitation",
                          "harmonic(axis=x, amplitude=0.005, omega=2.2, units=physical)")
    assert code == 0, stdout
    res = json.loads(stdout)
    liq = res["engines"]["shallow-water"]["liquid"]
    assert liq["mounting"] == "shake-table" and liq["mass_drift"] < 1e-13 and liq["max_abs_force_N"] > 0
    names = sorted(os.listdir(out))
    assert names == ["shallow-water.csv", "shallow-water.liquid.csv", "shallow-water.liquid.parquet",
                     "shallow-water.surface.parquet"]
    record = pd.read_csv(out / "shallow-water.liquid.csv")
    _same_as_csv(out)
    surface = pd.read_parquet(out / "shallow-water.surface.parquet")
    assert list(surface.columns) == ["t", "x", "h", "eta", "u"]
    assert len(surface) == len(record) * 400  # one row per output time and cell
    # the table's displacement is the excitation, in metres
    np.testing.assert_allclose(record["X"], 0.005 * np.cos(2.2 * record["t"]), atol=1e-15)
    assert {"probe_0.25", "probe_0.5", "force", "eta_left", "eta_right", "x_cm", "energy"} <= set(record.columns)


def _same_as_csv(out):
    """The Parquet record of ``out`` is its CSV's table: the columns in its order, float64, every value the same
    double (the CSV's 17 significant digits, parsed by Python's correctly rounded float(), give it back exactly)."""
    with open(out / "shallow-water.liquid.csv") as fh:
        names = fh.readline().strip().split(",")
        table = np.array([[float(c) for c in line.split(",")] for line in fh])
    same = pd.read_parquet(out / "shallow-water.liquid.parquet")
    assert list(same.columns) == names and set(same.dtypes) == {np.dtype("float64")}
    assert same.shape == table.shape and np.array_equal(same.to_numpy(), table)
    return same


def _short_table(tmp_path):
    """The shipped shake table at 40 cells over 2 t_bar: a liquid run of a fraction of a second."""
    text = open(TABLE).read().replace("cells = 400", "cells = 40").replace("t_end = 120.0", "t_end = 2.0")
    path = tmp_path / "short-table.toml"
    path.write_text(text)
    return str(path)


def test_run_out_keeps_a_liquid_parquet_unless_forced(cli, tmp_path):
    scenario = _short_table(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "shallow-water.liquid.parquet").write_bytes(b"mine")
    # refused before anything is computed, nothing written, the user's file kept
    code, _, err = cli("run", scenario, "--out", str(out))
    assert code != 0 and "shallow-water.liquid.parquet" in err and len(err.strip().splitlines()) == 1, err
    assert os.listdir(out) == ["shallow-water.liquid.parquet"]
    assert (out / "shallow-water.liquid.parquet").read_bytes() == b"mine"
    code, _, err = cli("run", scenario, "--out", str(out), "--force")
    assert code == 0, err
    assert len(_same_as_csv(out)) == 41  # 2 t_bar every 0.05


def test_run_out_leaves_nothing_when_the_parquet_cannot_be_written(cli, tmp_path, monkeypatch):
    # the record's Parquet fails after the CSVs are written: the run's set of files appears whole or not at all
    from sloshval.engines.liquid.record import LiquidRecord

    def broken(self):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(LiquidRecord, "to_parquet", broken)
    out = tmp_path / "out"
    code, _, err = cli("run", _short_table(tmp_path), "--out", str(out))
    assert code != 0 and len(err.strip().splitlines()) == 1, err
    assert not out.exists() and os.listdir(tmp_path) == ["short-table.toml"]


def test_shipped_scenarios_load():
    for path in (RODS, TABLE):
        sc = load_scenario(path)
        assert sc.liquid is not None and sc.tank["tables"]["tank"]["shape"] == "rectangular"


@pytest.mark.parametrize("changes, match", [
    ({"tank": {"shape": "upright-cylinder", "radius": 0.5, "height": 0.2, "length": None, "width": None}},
     "rectangular tank only"),
    ({"tank": {"fill_depth": 0.16, "height": 0.3, "width": 0.5}}, r"h/a = 0\.16 is above its limit 0\.15"),
    ({"liquid": {"cells": 0}}, r"\[liquid\] `cells` must be a whole number in \[4, 20000\].*got 0"),
    ({"liquid": {"cells": -5}}, r"`cells`.*got -5"),
    ({"liquid": {"cells": 2.5}}, r"`cells`.*got 2\.5"),
    ({"liquid": {"probes": [0.5, 1.2]}}, r"probe at 1\.2 m lies outside the tank.*\[0, 1\] m"),
    ({"liquid": {"cfl": 1.5}}, r"`cfl` must be a number in \(0, 1\].*got 1\.5"),
    ({"liquid": {"riemann": "exact"}}, r"`riemann` must be one of 'roe', 'hlle', got 'exact'"),
    ({"liquid": {"cells": 40, "grid": 3}}, r"\[liquid\].*grid"),
    ({"excitation": [{"kind": "harmonic", "axis": "x", "amplitude": 0.1, "omega": 1.0, "units": "physical"},
                     {"kind": "harmonic", "axis": "x", "amplitude": 0.1, "omega": 1.0}]}, "mixes units"),
    ({"excitation": {"kind": "harmonic", "axis": "x", "amplitude": 0.1, "omega": 1.0, "units": "SI"}},
     r"`units` must be one of 'dimensionless', 'physical', got 'SI'"),
])
def test_bad_liquid_input_is_one_line(changes, match):
    with pytest.raises(InputError, match=match) as info:
        _run(_tables(**changes))
    assert "\n" not in str(info.value)


def test_liquid_table_needs_a_tank():
    data = {"name": "t", "params": {}, "liquid": {"cells": 40}, "run": {"t_end": 1.0}}
    with pytest.raises(InputError, match=r"\[liquid\] goes with \[tank\]"):
        scenario_from_dict(data)
    with pytest.raises(InputError, match="needs a \\[tank\\] table"):
        sv.simulate(sv.DimensionlessParams(), (0, 0), (0, 0), 1.0, engine="shallow-water")


@pytest.mark.parametrize("excitation, match", [
    ({"kind": "harmonic", "axis": "x", "amplitude": 0.1, "omega": 1.0}, "give it with units = \"physical\""),
    ({"kind": "harmonic", "axis": "y", "amplitude": 0.001, "omega": 1.0, "units": "physical"},
     "moves the tank horizontally only"),
])
def test_shake_table_excitation_is_a_displacement(excitation, match):
    data = _tables(liquid={"cells": 40, "mounting": "shake-table"}, initial={"x": [0.0, 0.0], "v": [0.0, 0.0]},
                   excitation=excitation)
    with pytest.raises(InputError, match=match):
        _run(data)


def test_shake_table_refuses_a_rod_state():
    data = _tables(liquid={"cells": 40, "mounting": "shake-table"})
    with pytest.raises(InputError, match="x2 and v2 must be 0"):
        _run(data)


def test_roof_impact_ends_with_time_and_place():
    # 1 cm of clearance above a 5 cm fill, shaken hard at resonance: the bore reaches the roof
    data = _tables(tank={"height": 0.06}, liquid={"cells": 40, "mounting": "shake-table"},
                   initial={"x": [0.0, 0.0], "v": [0.0, 0.0]},
                   excitation={"kind": "harmonic", "axis": "x", "amplitude": 0.05, "omega": 2.2, "units": "physical"},
                   run={"t_end": 60.0})
    with pytest.raises(EngineError, match=r"reaches the tank's roof at t = [0-9.]+ s, x = [0-9.]+ m from the left wall"):
        _run(data)


def test_dry_bed_is_refused():
    tank = LiquidTank(1.0, 1.0, 0.05, 1000.0, 40, "roe", "mc", 9.81)
    tank.state.q[0] = np.where(tank.x < 0.5, 1e-5, 0.05)  # a dam break onto a nearly dry bed
    with pytest.raises(EngineError, match=r"bed runs dry at t = .* s, x = .* m"):
        integrate(tank, ShakeTable(lambda t: 0.0), np.array([0.0, 1.0]))


def test_initial_mode_that_bares_the_bed_is_refused():
    with pytest.raises(InputError, match="bares the bed"):
        _run(_tables(initial={"x": [0.9, 0.0], "v": [0.0, 0.0]}))


def test_step_budget_is_checked_before_the_run():
    with pytest.raises(InputError, match=r"needs about .* steps, above the budget"):
        _run(_tables(liquid={"cells": 20000}, run={"t_end": 2000.0}))


def test_physical_units_round_trip():
    exc = parse_excitation("harmonic(axis=x, amplitude=0.3, omega=2.0, units=physical)")
    sc = scenario_from_dict(_tables())
    bound = exc.bind(sc.physical)
    for t in (0.0, 0.7, 3.1):
        assert physical_force(bound, sc.physical, t)[0] == pytest.approx(0.3 * math.cos(2.0 * t), rel=1e-13)
    assert exc.describe() == "harmonic(axis=x, amplitude=0.3, omega=2.0, phase=0.0, units=physical)"
    assert parse_excitation(exc.describe()).describe() == exc.describe()
    with pytest.raises(InputError, match="physical units: bind it"):
        exc.force(0.0)


def test_free_tank_momentum_is_conserved_by_the_coupling():
    # rods of 1e12 m without spring: the tank is free; tank and liquid only trade the walls' impulses
    tank = LiquidTank(1.0, 1.0, 0.05, 1000.0, 40, "roe", "mc", 9.81)
    tank.state.q[0] = 0.05 + 0.01 * np.cos(math.pi * tank.x)
    s = integrate(tank, Rods(50.0, 1e12, 0.0, 0.0, 9.81), np.arange(0.0, 5.0, 0.1))
    c = s.columns
    p = 100.0 * c["X_dot"] + c["momentum"]
    # bound: rounding of sums of 40 cells over some 1000 steps, and the rods' 1e-11 restoring force
    assert np.max(np.abs(p - p[0])) < 1e-9 * np.max(np.abs(c["momentum"]))
    assert np.max(np.abs(c["momentum"])) > 1e-2  # the liquid did slosh


def test_pyclaw_writes_nothing_into_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _run(_tables(run={"t_end": 0.5}))
    assert os.listdir(tmp_path) == []
