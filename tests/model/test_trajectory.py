"""Trajectory: self-validation, resampling, comparison helpers, CSV export."""

import numpy as np
import pytest

from sloshval import DimensionlessParams, EngineError, Trajectory, simulate

P = DimensionlessParams()


def _traj(t, x=None, v=None, **kw):
    t = np.asarray(t, float)
    x = np.zeros((t.size, 2)) if x is None else x
    v = np.zeros((t.size, 2)) if v is None else v
    return Trajectory(t=t, x=x, v=v, source="test", params=P, **kw)


BAD = [
    (dict(t=[]), ValueError, r"empty"),
    (dict(t=[0.0, 1.0], x=np.zeros((3, 2))), ValueError, r"shape \(2, 2\) to match t, got x \(3, 2\)"),
    (dict(t=[0.0, 1.0, 1.0]), ValueError, r"strictly increasing, got t\[1\]=1.0 then t\[2\]=1.0"),
    (dict(t=[0.0, 1.0], x=np.array([[0.0, 0.0], [np.nan, 0.0]])), EngineError, r"non-finite x at sample 1"),
]


@pytest.mark.parametrize("kwargs, exc, message", BAD)
def test_bad_trajectories(kwargs, exc, message):
    with pytest.raises(exc, match=message):
        _traj(**kwargs)


def test_a_diverged_run_is_never_a_trajectory():
    with pytest.raises(EngineError, match=r"non-finite x at sample 1 \(t_bar=1.0\): the run diverged"):
        _traj([0.0, 1.0], x=np.array([[0.0, 0.0], [np.nan, 0.0]]), message="diverged")


def test_arrays_are_read_only():
    tr = _traj([0.0, 1.0])
    with pytest.raises(ValueError):
        tr.x[0, 0] = 1.0


def test_resample_harmonic_third_order():
    t = np.arange(0, 10.0001, 0.1)
    tr = _traj(t, x=np.column_stack([np.sin(t), np.cos(t)]), v=np.column_stack([np.cos(t), -np.sin(t)]))
    tt = np.linspace(0, 10, 777)
    r = tr.resample(tt)
    # cubic Hermite: error <= h^4/384 max|x''''| = 0.1^4/384 ~ 2.6e-7
    assert np.max(np.abs(r.x[:, 0] - np.sin(tt))) < 2.7e-7
    with pytest.raises(ValueError, match=r"resample: times must lie in"):
        tr.resample([11.0])


def test_period_amplitude_and_errors():
    t = np.arange(0, 50.0001, 0.05)
    w = 1.3
    tr = _traj(t, x=np.column_stack([0.7 * np.sin(w * t), 0 * t]), v=np.column_stack([0.7 * w * np.cos(w * t), 0 * t]))
    # Newton on the Hermite segment locates each crossing to ~h^4: the mean spacing to 1e-7
    assert tr.period() == pytest.approx(2 * np.pi / w, rel=1e-7)
    assert tr.amplitude() == pytest.approx(0.7, rel=1e-3)  # sampled maximum, dt_out 0.05: cos error ~ (w h)^2/8
    other = tr.replace(x=tr.x + [0.01, 0.0])
    assert tr.max_error(other) == pytest.approx([0.01, 0.0], abs=1e-15)
    assert tr.rms_error(other) == pytest.approx([0.01, 0.0], abs=1e-15)


def test_csv_export_round_trip(tmp_path):
    tr = simulate(P, [0.5, 0.0], [0.0, 0.1], 2.0, dt_out=0.05, engine="scipy-eq14")
    path = tmp_path / "a.csv"
    text = tr.to_csv(path)
    assert text.splitlines()[0] == "t,x1,x2,v1,v2"
    assert len(text.splitlines()) == 1 + 41  # t = 0, 0.05, ..., 2.0
    back = Trajectory.read_csv(path, "scipy-eq14", P)
    assert np.array_equal(back.state, tr.state)  # 17 significant digits: exact
    assert np.array_equal(back.t, tr.t)
