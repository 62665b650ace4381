"""--integrator (and --timestep) on run, sweep, fit and bench: one line for a bad value, nothing written."""

from __future__ import annotations

import os

import pytest

from sloshval.cli import main
from sloshval.inputs.scenario import load_scenario

SCENARIOS = os.path.join(os.path.dirname(__file__), "..", "..", "models", "scenarios")
BAD = ("--integrator: `mujoco_integrator` must be one of RK4, Euler, implicitfast, implicit, got 'rk4'; "
       "did you mean 'RK4'?")


@pytest.mark.parametrize("command, argv", [
    ("run", ["run", os.path.join(SCENARIOS, "free-vibration.toml")]),
    ("sweep", ["sweep", os.path.join(SCENARIOS, "sweep-lateral-harmonic.toml"), "--vary",
               "excitation.omega=1.8:2.0:0.1"]),
    ("fit", ["fit", os.path.join(SCENARIOS, "fit-free-decay.toml"), "--data", "absent.csv"]),
])
def test_unknown_integrator_one_line(command, argv, tmp_path, capsys):
    out = tmp_path / "out"
    flag = "--report" if command == "fit" else "--out"
    status = main([*argv, "--integrator", "rk4", flag, str(out)])
    err = capsys.readouterr().err.strip()
    assert status == 2 and err == f"sloshval {command}: error: {BAD}"
    assert not out.exists()


@pytest.mark.parametrize("what", ["step", "sweep", "engines", "timestep"])
def test_bench_refuses_unknown_integrator(what, capsys):
    assert main(["bench", what, "--integrator", "rk4"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sloshval bench: error: argument --integrator: invalid choice: 'rk4'") and "\n" not in err


def test_scenario_run_table_takes_the_integrator(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\n[initial]\nx = [1.0, 0.0]\nv = [0.0, 0.0]\n[run]\nt_end = 1.0\n'
                    'mujoco_integrator = "implicitfast"\n')
    assert load_scenario(path).options.mujoco_integrator == "implicitfast"
    path.write_text('name = "s"\n[initial]\nx = [1.0, 0.0]\nv = [0.0, 0.0]\n[run]\nt_end = 1.0\n'
                    'mujoco_integrator = "Verlet"\n')
    with pytest.raises(ValueError, match=r"\[run\]: `mujoco_integrator` must be one of RK4, Euler, implicitfast, "
                                         r"implicit, got 'Verlet'"):
        load_scenario(path)
