"""`bench sweep` and `bench engines` at the integrator asked: the map's chains built with it (the bench
itself takes minutes even at its smallest settings, so its job builder is tested, and one chain of
it run), the step rule (--tol at the integrator's order, or a fixed --timestep, not both), bad input."""

from __future__ import annotations

import json
import os

import pytest

from sloshval.bench import engines as bench_engines_module
from sloshval.bench.engines import bench_engines
from sloshval.bench.sweep import MAP, SCENARIO, mujoco_map_setup
from sloshval.cli import main
from sloshval.core.errors import InputError
from sloshval.inputs.scenario import load_scenario
from sloshval.sweeps.chains import run_chain
from sloshval.sweeps.plan import plan_sweep
from sloshval.sweeps.points import mujoco_job, point_job


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(os.path.normpath(SCENARIO))


def _plan(sc, kw):
    return plan_sweep(sc, list(MAP), **{k: v for k, v in kw.items() if k != "continuation"})


def test_the_maps_chains_run_the_integrator_asked_with_tol_at_its_order(scenario):
    sc, kw = mujoco_map_setup(scenario, "Euler", tol=1e-3, settle=0, measure=1)
    assert scenario.options.mujoco_integrator == "RK4"  # the shipped scenario's, replaced for the bench only
    assert kw["tol"] == 1e-3 and kw["timestep"] is None and kw["engine"] == "mujoco-tree"
    plan = _plan(sc, kw)
    assert len(plan.chains) == 8 and {c.scenario.options.mujoco_integrator for c in plan.chains} == {"Euler"}
    spec = plan.chains[0]
    assert mujoco_job(spec, point_job(spec, 0, (0.0, 0.0), (0.0, 0.0), "scenario", None))["integrator"] == "Euler"
    # one chain of the map, run as the bench runs it (4 points of one forcing period each)
    chain = run_chain(spec)
    assert chain["meta"]["integrator"] == "Euler"
    choice = chain["timestep_choice"]
    assert choice["order"] == 1  # Euler's own order picked the step, not RK4's 4
    assert choice["met"] and choice["error_estimate"] <= 1e-3
    rk4 = run_chain(_plan(*mujoco_map_setup(scenario, "RK4", tol=1e-3, settle=0, measure=1)).chains[0])
    assert rk4["meta"]["integrator"] == "RK4" and rk4["timestep_choice"]["order"] == 4
    # a first-order step for the same tolerance is far smaller than RK4's (measured on this chain: 0.092 against 5.6 ms)
    assert choice["timestep"] < 0.5 * rk4["timestep_choice"]["timestep"]


# (Euler at a fixed 0.1 ms is above the engine's default error tolerance 1e-4 and says so: what is tested here is
# which integrator and step ran, not the accuracy of a step chosen by hand)
@pytest.mark.filterwarnings("ignore::sloshval.core.errors.AccuracyWarning")
def test_a_fixed_timestep_replaces_tol(scenario):
    sc, kw = mujoco_map_setup(scenario, "Euler", timestep=1e-4, settle=0, measure=1)
    assert kw["tol"] is None and kw["timestep"] == 1e-4
    chain = run_chain(_plan(sc, kw).chains[0])
    lo, hi = chain["meta"]["timestep"]
    # the step given, lowered to a divisor of the sampling interval (dt_out 0.05 t_bar: at most a few % lower)
    assert chain["meta"]["integrator"] == "Euler" and chain["timestep_choice"] is None
    assert 0.9e-4 < lo <= hi <= 1e-4


def test_tol_and_timestep_are_refused_together_as_sweep_refuses_them(scenario, tmp_path, capsys):
    with pytest.raises(InputError, match="give it or --timestep, not both"):
        mujoco_map_setup(scenario, "Euler", tol=1e-3, timestep=1e-4)
    assert main(["bench", "sweep", "--integrator", "Euler", "--tol", "1e-3", "--timestep", "1e-4"]) == 2
    bench_err = capsys.readouterr().err.strip()
    assert main(["sweep", SCENARIO, "--vary", MAP[0], "--tol", "1e-3", "--timestep", "1e-4",
                 "--out", str(tmp_path / "sweep")]) == 2
    sweep_err = capsys.readouterr().err.strip()
    assert "\n" not in bench_err and bench_err.startswith("sloshval bench: error: --tol chooses the timestep")
    assert bench_err.split("error: ", 1)[1] == sweep_err.split("error: ", 1)[1]
    assert not (tmp_path / "sweep").exists()
    with pytest.raises(InputError, match="--integrator must be one of RK4, Euler, implicitfast, implicit, got 'rk4'"):
        mujoco_map_setup(scenario, "rk4", tol=1e-3)


@pytest.mark.filterwarnings("ignore::sloshval.core.errors.AccuracyWarning")  # (as above: a step given by hand)
def test_bench_engines_runs_its_mujoco_rows_at_the_integrator_asked(monkeypatch):
    seen = []
    real = bench_engines_module.simulate

    def spy(*args, **kw):
        traj = real(*args, **kw)
        seen.append((kw["engine"], traj.meta.get("integrator"), traj.meta.get("timestep")))
        return traj

    monkeypatch.setattr(bench_engines_module, "simulate", spy)
    res = bench_engines(t_end=0.2, repeats=1, integrator="Euler", timestep=2e-5)
    mj = [s for s in seen if s[0].startswith("mujoco")]
    # the record states the step asked and the steps the rows ran at (what the spy saw), never only the one asked
    assert res["integrator"] == "Euler" and res["timestep_asked"] == 2e-5
    assert set(res["timestep"]) == {"mujoco", "mujoco-tree"} and set(res["timestep"].values()) == {s[2] for s in mj}
    assert len(mj) == 4 and {s[1] for s in mj} == {"Euler"}  # 2 rows, warm-up and one round
    assert all(s[2] <= 2e-5 for s in mj)
    assert all(s[1] is None for s in seen if not s[0].startswith("mujoco"))  # the other engines: untouched
    with pytest.raises(InputError, match="--integrator must be one of"):
        bench_engines(integrator="euler")
    with pytest.raises(InputError, match="--timestep: `mujoco_timestep`"):
        bench_engines(timestep=-1.0)


@pytest.mark.slow
def test_bench_sweep_euler_at_its_smallest_settings(tmp_path, capsys):
    # the bench itself (about 100 s on a 2-core machine): its record states Euler and its chains ran Euler
    assert main(["bench", "sweep", "--repeats", "2", "--settle", "0", "--measure", "1", "--no-dask", "--no-peer",
                 "--integrator", "Euler", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["integrator"] == "Euler" and res["chains_integrator"] == ["Euler"]
    assert res["step_rule"]["rule"] == "tol" and res["step_rule"]["order"] == 1
