"""Cross-checks of the scipy reference engine itself and of the wall law against its closed form."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from sloshval.engines.scipy import simulate_scipy
from sloshval.model.equations import energy, energy_drift
from sloshval.model.params import DimensionlessParams
from sloshval.model.wall import WallLaw, unit_wall_period
from sloshval.validation.cases import Case, Measurement, register

PAPER = DimensionlessParams()


def _theta0_order(quick: bool) -> Measurement:
    thetas = np.array([0.01, 0.02, 0.04, 0.08])
    errors, trajs = [], {}
    for th0 in thetas:
        p = PAPER.replace(theta0=float(th0))
        full = simulate_scipy(p, [0.9, 0.1], [0.0, 0.0], 20.0, model="full", rtol=1e-12, atol=1e-13)
        lin = simulate_scipy(p, [0.9, 0.1], [0.0, 0.0], 20.0, model="eq14", rtol=1e-12, atol=1e-13)
        errors.append(float(full.max_error(lin).max()))
        if th0 == thetas[-1]:
            trajs = {"scipy": full, "scipy-eq14": lin}
    order = float(np.polyfit(np.log(thetas), np.log(errors), 1)[0])
    return Measurement(measured=order, expected=2.0, error=abs(order - 2.0),
                       details={"theta0": thetas.tolist(), "max_error": errors},
                       curves={"error_vs_theta0": (thetas, np.array(errors))}, trajectories=trajs,
                       axes=("theta0 [rad]", "max |x_full - x_eq14|", "loglog"))


register(Case(
    id="cross.full-vs-eq14.theta0-order", figure="eqs. (8)-(11)",
    title="full geometric equations tend to eq. (14) as theta0^2",
    engines=("scipy", "scipy-eq14"),
    quantity="fitted order of max |x_full - x_eq14| over 20 time units against theta0 in [0.01, 0.08]",
    tolerance=0.1,
    reason="the neglected geometric terms are O(theta0^2) relative; integration error (~1e-10) is "
           "three decades below the smallest difference, so the fit over a factor 8 is within 0.1 of 2",
    run=_theta0_order, quick=True, seconds=10,
))


def _energy(model: str):
    def run(quick: bool) -> Measurement:
        tr = simulate_scipy(PAPER, [1.2, 0.0], [0.0, 0.0], 50.0, model=model, rtol=1e-12, atol=1e-13)
        drift = energy_drift(tr, model)
        e = energy(tr, model)
        return Measurement(measured=drift, expected=0.0, error=drift,
                           details={"x1_max": tr.amplitude(0), "t_end": 50.0}, trajectories={tr.source: tr},
                           curves={f"{tr.source} (E - E(0))/E(0)": (tr.t, (e - e[0]) / abs(e[0]))},
                           axes=("t_bar = t sqrt(g/l)", "relative energy change (E - E(0))/E(0)"))
    return run


for _model, _engine in (("full", "scipy"), ("eq14", "scipy-eq14")):
    register(Case(
        id=f"energy.{_engine}", figure="eqs. (1), (8)-(9)" if _model == "full" else "eq. (14)",
        title=f"energy of the undamped, unforced {_model} model is conserved",
        engines=(_engine,),
        quantity="max |E(t) - E(0)|/E(0) over 50 time units, orbit from rest at x1 = 1.2 (inside the n = 6 wall)",
        tolerance=1e-8,
        reason="DOP853 at rtol 1e-12: the global error over ~20 wall impacts stays near 1e-10",
        run=_energy(_model), quick=True, seconds=10 if _model == "full" else 6,
    ))


def _wall_period(n: int, amplitude: float):
    def run(quick: bool) -> Measurement:
        law = WallLaw(b=1.0, n=n, theta0=1.0)  # dimensionless: x'' + x^(2n-1) = 0

        def rhs(t, y):
            return [y[1], -law.force(y[0])]

        def at_rest(t, y):
            return y[1]
        at_rest.direction = 1.0  # x' crosses 0 upward at x = -A: half a period
        closed = unit_wall_period(n, amplitude)
        sol = solve_ivp(rhs, (0, 1.5 * closed), [amplitude, 0.0], method="DOP853", rtol=1e-12, atol=1e-14,
                        events=at_rest)
        t_scipy = 2.0 * float(sol.t_events[0][0])
        return Measurement(measured=t_scipy, expected=closed, error=abs(t_scipy - closed) / closed,
                           claim_values={}, details={"n": n, "amplitude": amplitude})
    return run


for _n in (1, 2, 6, 12):
    register(Case(
        id=f"wall.period.n{_n}.scipy", figure="eqs. (1)-(2)",
        title=f"the wall alone, n = {_n}: period of x'' + x^{2 * _n - 1} = 0 against the gamma-function form",
        engines=("scipy", "analytic"),
        quantity="period from rest at x = 1 (DOP853, event at the half period) vs 4 sqrt(n) B(1/2n, 1/2)/(2n)",
        tolerance=1e-9,
        reason="DOP853 at rtol 1e-12 with the event located to rounding: relative period error ~1e-11",
        run=_wall_period(_n, 1.0), quick=(_n == 6), seconds=0.2,
    ))
