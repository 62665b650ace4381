"""The native plugin against the Python callback (the law written once in sloshval.model.wall), the one
rollout path (threads, segments), the plugin's checked reading of its model and the runs' own
error estimates; the massless limit of the rig against the paper's equations is the case
`mujoco-massless-limit`."""

import math
import warnings

import mujoco
import numpy as np
import pytest

from sloshval.core.errors import AccuracyWarning
from sloshval.engines.mujoco.engine import Job, simulate_mujoco, simulate_mujoco_batch, simulate_wall_only
from sloshval.engines.mujoco.model import build_model, build_spec, parse_number, wall_declaration
from sloshval.engines.mujoco.native import native_available
from sloshval.engines.mujoco.passive import native_config, python_passive
from sloshval.engines.mujoco.steps import ASYMPTOTIC_MAX
from sloshval.engines.scipy import simulate_scipy
from sloshval.inputs.excitation.analytic import Chirp, Harmonic, Pulse, Random, Sawtooth
from sloshval.inputs.excitation.base import NoExcitation, Sum
from sloshval.inputs.excitation.python import Python
from sloshval.inputs.excitation.table import Table
from sloshval.model.params import DimensionlessParams

P0 = DimensionlessParams(delta1=0.05, p=1)

needs_native = pytest.mark.skipif(not native_available(), reason="the native plugin was not built")

_T = np.linspace(0.0, 40.0, 161)
#: One of every kind the plugin evaluates, on both axes, and sums of them.
KINDS = {
    "none": NoExcitation(),
    "harmonic-y": Harmonic(axis="y", amplitude=0.4, omega=1.3, phase=0.4),
    "sawtooth-x": Sawtooth(axis="x", p0=0.2, a=2.0),
    "chirp-x": Chirp(axis="x", amplitude=0.3, omega_start=0.5, omega_end=2.0, duration=4.0, t_start=1.0, phase=0.3),
    "chirp-down-y": Chirp(axis="y", amplitude=0.2, omega_start=2.0, omega_end=0.5, duration=3.0),
    "pulse": Pulse(amplitude=0.6, duration=1.5, t_start=0.5),
    "lane-change-y": Pulse(amplitude=0.4, duration=1.0, t_start=0.2, form="lane-change", gap=0.7, axis="y"),
    "random-x": Random(axis="x", rms=0.2, omega_min=0.5, omega_max=2.0, seed=3, count=200),
    "random-y": Random(axis="y", rms=0.1, omega_min=0.1, omega_max=3.0, seed=7, count=5),
    "table": Table.from_arrays(_T, 0.2 * np.sin(_T), 0.1 * np.cos(2 * _T)),
    "table-physical": Table.from_arrays(_T / 4.0, 0.5 * np.sin(_T), 0.3 * np.cos(_T), units="physical"),
    "sum": Sum((Harmonic(axis="x", amplitude=0.1, omega=1.0), Random(axis="y", rms=0.1, omega_min=0.2,
                                                                      omega_max=1.0, seed=1, count=9),
                Pulse(amplitude=0.3, duration=2.0), NoExcitation())),
}


def _bound(exc, P):
    return exc.bind(P)


@needs_native
@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("rig", ["tree", "parallelogram"])
def test_native_passive_force_equals_python(rig, kind):
    P = P0.to_physical()
    exc = _bound(KINDS[kind], P)
    cfg = native_config(P, exc)
    assert cfg is not None, kind
    m_py = build_model(P, rig)
    m_c = build_model(P, rig, native=cfg)
    rng = np.random.default_rng(4)
    with python_passive([m_py], [exc], [P]):
        for _ in range(60):
            d_py, d_c = mujoco.MjData(m_py), mujoco.MjData(m_c)
            q = rng.normal(scale=0.15, size=m_py.nq)
            v = rng.normal(scale=0.5, size=m_py.nv)
            t = rng.uniform(0, 2.2)  # physical seconds: t_bar up to 9.8, inside every table
            for d in (d_py, d_c):
                d.qpos[:], d.qvel[:], d.time = q, v, t
                mujoco.mj_forward(m_py if d is d_py else m_c, d)
            # the same law and field, restated in C: equal to the last bit
            assert np.array_equal(d_py.qfrc_passive, d_c.qfrc_passive), (kind, t)


@needs_native
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_native_trajectory_equals_python_tree(kind):
    exc = _bound(KINDS[kind], P0.to_physical())
    a = simulate_mujoco(P0, (1.1, 0.1), (0.0, 0.2), 6.0, rig="tree", native=False, excitation=exc)
    b = simulate_mujoco(P0, (1.1, 0.1), (0.0, 0.2), 6.0, rig="tree", native=True, excitation=exc)
    assert a.meta["passive"] == "python" and b.meta["passive"] == "native"
    assert np.array_equal(a.state, b.state)
    assert a.meta["error_estimate"] == b.meta["error_estimate"]


@needs_native
@pytest.mark.parametrize("kind", ["none", "sawtooth-x", "random-x", "sum"])
def test_native_trajectory_equals_python_parallelogram(kind):
    exc = _bound(KINDS[kind], P0.to_physical())
    a = simulate_mujoco(P0, (1.1, 0.1), (0.0, 0.2), 5.0, native=False, excitation=exc)
    b = simulate_mujoco(P0, (1.1, 0.1), (0.0, 0.2), 5.0, native=True, excitation=exc)
    assert np.array_equal(a.state, b.state)


@needs_native
def test_python_excitation_uses_the_callback_on_one_thread_and_says_so():
    exc = Python.from_callable(lambda t: (0.1 * math.cos(t), 0.0))
    tr = simulate_mujoco(P0, (0.5, 0.0), (0.0, 0.0), 1.0, excitation=exc)
    assert tr.meta["passive"] == "python" and "not evaluated by the native plugin" in tr.meta["passive_note"]
    with pytest.raises(ValueError, match="native=True"):
        simulate_mujoco(P0, (0.5, 0.0), (0.0, 0.0), 1.0, excitation=exc, native=True)
    jobs = [dict(params=P0, x0=(0.5, 0.0), t_end=2.0, excitation=exc), dict(params=P0, x0=(0.7, 0.0), t_end=2.0)]
    py, nat = simulate_mujoco_batch(jobs, nthread=2, rig="tree")
    assert py.meta["threads"] == 1 and py.meta["passive"] == "python"
    assert nat.meta["passive"] == "native"


@needs_native
def test_table_outside_its_span_is_refused_before_the_run():
    short = Table.from_arrays([0.0, 1.0, 2.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="outside the recorded span"):
        simulate_mujoco(P0, (0.5, 0.0), (0.0, 0.0), 3.0, excitation=short)


def _mixed_jobs():
    """Chains of different spans, output intervals, rigs and passive paths."""
    exc = Random(axis="x", rms=0.1, omega_min=0.5, omega_max=1.5, seed=2, count=16)
    jobs = [Job(params=P0, x0=(a, 0.0), v0=(0.0, 0.1), t_end=t_end, dt_out=dt_out, rig="tree",
                excitation=exc if a > 0.8 else None)
            for a, t_end, dt_out in ((0.4, 7.0, 0.05), (0.9, 23.0, 0.1), (1.1, 12.5, 0.05), (1.2, 31.0, 0.02))]
    jobs.append(Job(params=P0, x0=(1.0, 0.0), t_end=9.0, rig="parallelogram"))
    jobs.append(Job(params=P0, x0=(1.0, 0.0), t_end=4.0, rig="tree",
                    excitation=Python.from_callable(lambda t: (0.05 * math.sin(t), 0.0))))
    return jobs


def test_results_do_not_depend_on_the_thread_count_or_the_batch():
    jobs = _mixed_jobs()
    runs = {n: simulate_mujoco_batch(jobs, nthread=n) for n in (1, 2, 3)}
    for a, b, c in zip(runs[1], runs[2], runs[3]):
        assert np.array_equal(a.state, b.state) and np.array_equal(a.state, c.state)
    # and a chain alone gives the same as inside the batch
    for job, b in zip(jobs, runs[2]):
        s = simulate_mujoco(job.params, job.x0, job.v0, job.t_end, dt_out=job.dt_out, rig=job.rig,
                            excitation=job.excitation)
        assert np.array_equal(s.state, b.state) and np.array_equal(s.t, b.t)


def test_chains_longer_than_a_segment_match_a_plain_step_loop():
    """The segmented rollout equals MuJoCo's own mj_step loop on the tree rig (no solver warmstart)."""
    from sloshval.engines.mujoco.jobs import prepare, to_trajectory
    from sloshval.engines.mujoco.model import read_state
    from sloshval.engines.mujoco.rollout import STATE_SPEC, initial_state
    from sloshval.engines.mujoco.steps import SEGMENT_STEPS
    from sloshval.model.params import DEFAULT_SCALE

    tr = simulate_mujoco(P0, (1.1, 0.0), (0.0, 0.3), 25.0, rig="tree", timestep=5e-4, tol=None)
    assert (tr.t.size - 1) * tr.meta["steps_per_sample"] > 2 * SEGMENT_STEPS
    job = prepare(P0, (1.1, 0.0), (0.0, 0.3), 25.0, 0.05, None, "tree", 5e-4, DEFAULT_SCALE, None, tol=None)
    m, d = job.model, mujoco.MjData(job.model)
    mujoco.mj_setState(m, d, initial_state(job), STATE_SPEC)
    qpos, qvel = [d.qpos.copy()], [d.qvel.copy()]
    for _ in range(tr.t.size - 1):
        mujoco.mj_step(m, d, job.nsub)
        qpos.append(d.qpos.copy())
        qvel.append(d.qvel.copy())
    loop = to_trajectory(job, read_state(m, "tree", np.array(qpos), np.array(qvel)), None, 0.0, "loop")
    assert np.array_equal(loop.state, tr.state)


# ---------------------------------------------------------------- the plugin reads its model as Python does
_BAD_NUMBERS = ["", "inf", "-inf", "nan", "1_0", "0x10", "1e", "e3", "--1", "1.2.3", "1e999", "+", ".", "1 0",
                "\u0661", "1,5", "1d0", "infinity", "0x1p3"]
_GOOD_NUMBERS = ["1", "-1", "+0.5", ".5", "5.", "1e-3", "2E+2", "-0", "1e-999", "000.25"]


def _model_with_theta(text: str, native: bool):
    P = P0.to_physical()
    spec = build_spec(P, "tree", None, native_config(P, None) if native else None)
    spec.text("sloshval_theta").data = text
    return spec.compile()


@needs_native
@pytest.mark.parametrize("text", _BAD_NUMBERS + _GOOD_NUMBERS)
def test_plugin_and_python_agree_on_malformed_weights(text):
    theta = f"pendulum:{text} rod:-1"
    try:
        _model_with_theta(theta, native=False)
        decl = wall_declaration(_model_with_theta(theta, native=False))
        python_ok = True
    except ValueError:
        python_ok = False
    try:
        _model_with_theta(theta, native=True)
        native_ok = True
    except ValueError:  # the plugin's init refuses: the model does not compile
        native_ok = False
    assert python_ok == native_ok == (text in _GOOD_NUMBERS), text
    if python_ok:
        assert decl.coefs[0] == float(text)
    if text in _BAD_NUMBERS:
        with pytest.raises(ValueError, match="finite decimal number"):
            parse_number(text, "weight")


@needs_native
def test_long_configuration_is_read_whole_and_too_many_joints_refused():
    # 2000 characters of padding: the plugin used to copy 512 of them and cut the rest
    P = P0.to_physical()
    long = " " * 2000 + "pendulum:1 rod:-1"
    m_c = _model_with_theta(long, native=True)
    m_py = _model_with_theta(long, native=False)
    assert wall_declaration(m_py).joints == ("pendulum", "rod")
    d_c, d_py = mujoco.MjData(m_c), mujoco.MjData(m_py)
    with python_passive([m_py], [None], [P]):
        for m, d in ((m_c, d_c), (m_py, d_py)):
            d.qpos[:] = (0.02, 0.13)
            mujoco.mj_forward(m, d)
    assert np.array_equal(d_c.qfrc_passive, d_py.qfrc_passive) and np.any(d_c.qfrc_passive != 0)
    nine = " ".join(["pendulum:0.1"] * 9)
    with pytest.raises(ValueError, match="more than 8 joints"):
        wall_declaration(_model_with_theta(nine, native=False))
    with pytest.raises(ValueError):
        _model_with_theta(nine, native=True)


@needs_native
@pytest.mark.parametrize("n, p", [(4294967302, 1), (2**30 + 1, 0), (6.5, 0), (0, 0), (6, 2**32), (6, -1)])
def test_plugin_refuses_exponents_it_cannot_represent(n, p):
    P = P0.to_physical()
    for native in (True, False):
        spec = build_spec(P, "tree", None, native_config(P, None) if native else None)
        spec.numeric("sloshval_wall").data = [P.b, float(n), P.theta0, P.d, float(p)]
        if native:
            with pytest.raises(ValueError):  # no 32-bit truncation: n = 2^32 + 6 used to run as n = 6
                spec.compile()
        else:
            m = spec.compile()
            with pytest.raises(ValueError, match="must be an integer in"):
                wall_declaration(m)
            # the Python callback refuses it with the same message instead of failing mid-step
            with pytest.raises(ValueError, match="must be an integer in"):
                with python_passive([m]):
                    pass


def test_params_bound_the_exponents():
    for bad in (dict(n=4294967302), dict(n=2**30 + 1), dict(p=2**32), dict(n=10**400)):
        with pytest.raises(ValueError, match="must be an integer in"):
            DimensionlessParams(**bad)
    assert DimensionlessParams(n=2**30, p=2**30).n == 2**30


# ---------------------------------------------------------------- accuracy: every run checks itself
def test_coarse_timestep_on_a_steep_wall_warns_with_a_timestep_that_would_do():
    p = DimensionlessParams(n=24)
    with pytest.warns(AccuracyWarning, match=r"estimated error .* a timestep of .* s would meet it") as rec:
        tr = simulate_mujoco(p, (0.0, 0.0), (5.0, 0.0), 6.0, rig="tree", timestep=0.002)
    assert tr.meta["error_estimate"] > tr.meta["tol"]
    suggested = tr.meta["timestep_suggested"]
    assert suggested < 0.002 and str(rec[0].message).count("s would meet it") == 1
    # the suggested timestep does meet the tolerance (its own estimate, and against scipy)
    with warnings.catch_warnings():
        warnings.simplefilter("error", AccuracyWarning)
        fine = simulate_mujoco(p, (0.0, 0.0), (5.0, 0.0), 6.0, rig="tree", timestep=suggested)
    assert fine.meta["error_estimate"] <= fine.meta["tol"]


def test_an_estimate_in_the_asymptotic_range_suggests_richardsons_step_and_it_meets_the_tolerance():
    # n = 6 from rest at x1 = 1.3 at 2 ms: an estimate of ~1e-3, well inside the asymptotic range
    p = DimensionlessParams(n=6)
    with pytest.warns(AccuracyWarning, match="would meet it"):
        tr = simulate_mujoco(p, (1.3, 0.0), (0.0, 0.0), 20.0, rig="tree", timestep=0.002)
    est, tol = tr.meta["error_estimate"], tr.meta["tol"]
    assert tol < est <= ASYMPTOTIC_MAX
    assert tr.meta["timestep_suggested"] == pytest.approx(tr.meta["timestep"] * 0.8 * (tol / est) ** 0.25)
    with warnings.catch_warnings():
        warnings.simplefilter("error", AccuracyWarning)
        fine = simulate_mujoco(p, (1.3, 0.0), (0.0, 0.0), 20.0, rig="tree", timestep=tr.meta["timestep_suggested"])
    assert fine.meta["error_estimate"] <= tol


def test_step_doubling_estimate_brackets_the_true_error():
    P = P0.replace(delta1=0.0, p=0)
    from sloshval.engines.mujoco.engine import rig_physical_params

    ref = simulate_scipy(rig_physical_params(P, rig="tree"), (1.1, 0.0), (0.0, 0.0), 40.0, rtol=1e-12, atol=1e-13)
    tr = simulate_mujoco(P, (1.1, 0.0), (0.0, 0.0), 40.0, rig="tree", timestep=2e-3)
    stretch = tr.meta["error_stretch"]
    assert stretch == pytest.approx(10.0, abs=0.01)
    inside = tr.t <= stretch
    err = float(np.max(np.abs(tr.state[inside] - ref.state[inside])))
    # Richardson at order 4 estimates the finer run's error over the stretch it checks: within a
    # factor 3 of the truth (the stretch is pre-asymptotic at 2 ms)
    assert err / 3 <= tr.meta["error_estimate"] <= 3 * err, (err, tr.meta["error_estimate"])


def test_default_timestep_follows_the_wall():
    from sloshval.engines.mujoco.steps import wall_timestep

    steps = [wall_timestep(n, 1.0, 1.1, "tree", 4.43) for n in (6, 12, 24)]
    assert steps[0] > steps[1] > steps[2]
    tr = simulate_mujoco(DimensionlessParams(n=24), (0.0, 0.0), (5.0, 0.0), 1.0, rig="tree")
    assert tr.meta["timestep_rule"] == "wall" and tr.meta["timestep"] < 1e-4


@needs_native
def test_wall_only_runs_on_the_same_path():
    a = simulate_wall_only(P0, 1.0, 5.0, native=True)
    b = simulate_wall_only(P0, 1.0, 5.0, native=False)
    assert np.array_equal(a.state, b.state) and a.meta["passive"] == "native"
