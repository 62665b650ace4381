"""The scipy reference engine: grid, methods, errors, and agreement between DOP853 and Radau."""

import numpy as np
import pytest

from sloshval import DimensionlessParams, EngineError
from sloshval.engines.scipy import output_grid, simulate_scipy

P = DimensionlessParams()


def test_output_grid_contract():
    g = output_grid(1.0, 0.05)
    assert g.size == 21 and g[-1] == pytest.approx(1.0, abs=1e-12)
    assert output_grid(1.0 - 1e-10, 0.05).size == 21  # k dt_out <= t_end + 1e-9
    assert output_grid(0.99, 0.05).size == 20


@pytest.mark.parametrize("model", ["full", "eq14"])
def test_radau_agrees_with_dop853(model):
    """Steep walls: the implicit method with the analytic Jacobian gives the same orbit."""
    p = DimensionlessParams(n=12)
    a = simulate_scipy(p, [1.05, 0.0], [0.0, 0.0], 10.0, model=model)
    b = simulate_scipy(p, [1.05, 0.0], [0.0, 0.0], 10.0, model=model, method="Radau", rtol=1e-11, atol=1e-12)
    # both at rtol 1e-11 over ~5 impacts: global errors ~1e-9 each
    assert a.max_state_error(b) < 1e-7
    assert a.source == ("scipy" if model == "full" else "scipy-eq14")


def test_full_trajectory_has_physical_params():
    tr = simulate_scipy(P, [0.5, 0.0], [0.0, 0.0], 1.0)
    assert tr.physical is not None and tr.physical.l == 0.5
    assert np.allclose(tr.theta, tr.x1 * 0.1, rtol=0, atol=0)


BAD = [
    (dict(t_end=-1.0), r"`t_end` must be a finite number > 0, got -1.0"),
    (dict(dt_out=0.0), r"`dt_out` must be a finite number > 0, got 0.0"),
    (dict(x0=[1.0]), r"`x0` must be two finite numbers \[first, second\], got \[1.0\]"),
    (dict(v0=[np.nan, 0.0]), r"`v0`\[0\] must be a finite number, got nan"),
    (dict(model="linear"), r"`model` must be 'full' or 'eq14', got 'linear'"),
    (dict(method="Euler"), r"`method` must be one of DOP853, Radau"),
    (dict(rtol=0.0), r"`rtol` must be > 0, got 0.0"),
]


@pytest.mark.parametrize("kwargs, message", BAD)
def test_bad_inputs(kwargs, message):
    args = dict(params=P, x0=[0.5, 0.0], v0=[0.0, 0.0], t_end=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        simulate_scipy(**args)


def test_divergence_is_an_error():
    class Blowup:
        def force(self, t):
            return 1e30 * np.exp(50 * t), 0.0

    with pytest.raises(EngineError, match=r"scipy-eq14 .* failed"):
        simulate_scipy(P, [0.1, 0.0], [0.0, 0.0], 5.0, model="eq14", excitation=Blowup())


def test_loose_tolerances_are_refused():
    # rtol 0.5 or 10 once ran (or ended in a bare "math domain error"); the bound is stated in options.MAX_RTOL
    for bad in (0.5, 10.0, 2e-3):
        with pytest.raises(ValueError, match=r"`rtol` must lie in \(0, 0.001\]"):
            simulate_scipy(P, [0.5, 0.0], [0.0, 0.0], 1.0, rtol=bad)
