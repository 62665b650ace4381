"""`sloshval.simulate`: one entry point for every engine, its registry and its option checks."""

import dataclasses

import numpy as np
import pytest

import sloshval as sv
from sloshval.core.options import ENGINE_NAMES, RunOptions
from sloshval.engines.registry import ENGINES
from sloshval.engines.scipy import simulate_scipy

P = sv.DimensionlessParams()


def test_registry_lists_every_engine_once():
    assert tuple(ENGINES) == ENGINE_NAMES
    assert all(e.name == name for name, e in ENGINES.items())


def test_scipy_through_simulate_is_the_engine_function():
    # the entry point adds checks and meta only: the trajectory is the engine's own, bit for bit
    a = sv.simulate(P, (1.1, 0.0), (0.0, 0.2), 5.0, engine="scipy-eq14", scipy_rtol=1e-10)
    b = simulate_scipy(P, (1.1, 0.0), (0.0, 0.2), 5.0, model="eq14", rtol=1e-10)
    assert np.array_equal(a.state, b.state) and a.meta["engine"] == "scipy-eq14" and a.meta["wall_s"] > 0


def test_two_engines_agree_through_one_call():
    # MuJoCo tree rig against the full equations with the tree rig's inertias (the README example):
    # RK4 at order 4 on the unconstrained rig, 1e-4 s: 1e-10 measured over 10 periods (validate case
    # mujoco-tree-vs-scipy), so 1e-9 as there
    mj = sv.simulate(P, (1.2, 0.0), (0.0, 0.0), 10.0, engine="mujoco-tree", mujoco_timestep=1e-4)
    ref = sv.simulate(P, (1.2, 0.0), (0.0, 0.0), 10.0, engine="scipy", scipy_inertia="tree", scipy_rtol=1e-12,
                      scipy_atol=1e-13)
    assert np.max(np.abs(mj.x - ref.x)) < 1e-9


def test_sttt_needs_an_orbit_and_others_start_on_it():
    orbit = sv.OrbitSpec(branch="out", amplitude=0.9)
    series = sv.simulate(P, None, None, 2.0, engine="sttt", orbit=orbit)
    run = sv.simulate(P, None, None, 2.0, engine="scipy-eq14", orbit={"branch": "out", "amplitude": 0.9})
    assert np.array_equal(series.state[0], run.state[0])
    with pytest.raises(ValueError, match=r"engine `sttt` needs a periodic orbit"):
        sv.simulate(P, (0.0, 0.0), (0.1, 0.0), 2.0, engine="sttt")


def test_string_excitation_is_parsed():
    a = sv.simulate(P, (0.0, 0.0), (0.0, 0.0), 3.0, engine="scipy-eq14",
                    excitation="harmonic(axis=x, amplitude=0.1, omega=1.5)")
    b = sv.simulate(P, (0.0, 0.0), (0.0, 0.0), 3.0, engine="scipy-eq14",
                    excitation=sv.Harmonic(axis="x", amplitude=0.1, omega=1.5))
    assert np.array_equal(a.state, b.state) and np.max(np.abs(a.x1)) > 0


@pytest.mark.parametrize("kwargs,match", [
    (dict(engine="scipy14"), r"unknown engine 'scipy14'; did you mean 'scipy'\? \(known: scipy, scipy-eq14"),
    (dict(rtol=1e-9), r"simulate: unknown option `rtol`.*allowed: mujoco_timestep, mujoco_integrator, scipy_method"),
    (dict(scipy_rtol=0.5), r"`scipy_rtol` must lie in \(0, 0.001\]"),
    (dict(scipy_method="Euler"), r"`scipy_method` must be one of DOP853"),
    (dict(mujoco_timestep=-1.0), r"`mujoco_timestep` must be > 0 \(seconds\), got -1.0"),
    (dict(t_end=float("nan")), r"`t_end` must be a finite number \(t_bar\), got nan"),
    (dict(dt_out=3.0), r"`dt_out` must be <= t_end = 2.0, got 3.0"),
    (dict(x0=None), r"`x0` and `v0` go together"),
    (dict(x0=(1.0, "a")), r"`x0`\[1\] must be a finite number, got 'a'"),
    (dict(orbit={"branch": "sideways"}), r"`orbit`: `branch` must be"),
    (dict(params="paper"), r"`params` must be DimensionlessParams or PhysicalParams, got str"),
])
def test_bad_calls_are_refused(kwargs, match):
    args = dict(params=P, x0=(0.5, 0.0), v0=(0.0, 0.0), t_end=2.0)
    args.update(kwargs)
    with pytest.raises((ValueError, TypeError), match=match):
        sv.simulate(**args)


def test_run_options_are_frozen_values():
    o = RunOptions(scipy_rtol=1e-9)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.scipy_rtol = 1.0
    assert RunOptions.from_mapping({"scipy_rtol": 1e-9}) == o
