"""The liquid engine (`shallow-water`) against shallow-water theory, its own conservation, its grid, and the
pendulum model of the same tank.

Every case runs the engine's own integrator (``sloshval.engines.liquid.coupled.integrate`` on a PyClaw
``LiquidTank``), or the full engine through ``simulate`` where the pendulum engines are compared. The
tank of every case is that of ``models/scenarios/shallow-tank-rods.toml``: a = 1 m, W = 1 m, h = 0.05 m
(h/a = 0.05, 50 kg of water), on rods carrying M_empty = 50 kg, L = 1 m, k = 1465.1 N m/rad (the
rods' horizontal stiffness (k - M g L)/L^2 = 484 N/m).
"""

from __future__ import annotations

import math

import numpy as np

from sloshval.engines.liquid.coupled import LiquidTank, Rods, ShakeTable, integrate
from sloshval.theory import shallow_water as sw
from sloshval.validation.cases import Case, Check, Measurement, register

A, W, H, RHO, G = 1.0, 1.0, 0.05, 1000.0, 9.81  # tank length, width, still depth [m], density, gravity
HEIGHT = 0.2  #: the tank's height [m]
M_EMPTY, L_ROD = 50.0, 1.0
M_LIQ = RHO * A * W * H
K_ROD = 484.0 * L_ROD**2 + (M_EMPTY + M_LIQ) * G * L_ROD
OMEGA1 = math.pi * math.sqrt(G * H) / A  #: first shallow-water sloshing frequency [rad/s]
T1 = 2.0 * math.pi / OMEGA1


def _tank(cells: int, limiter: str = "mc", riemann: str = "roe") -> LiquidTank:
    return LiquidTank(A, W, H, RHO, cells, riemann, limiter, G)


def _crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Downward zero crossings of y(t), located by linear interpolation."""
    k = np.nonzero((y[:-1] > 0) & (y[1:] <= 0))[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def _order(h, err) -> float:
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


# ------------------------------------------------------------------------------------------------ free period
FREE_AMPLITUDE = 1e-4  #: m: 0.2 % of the depth, so the nonlinear period shift, O((A/h)^2), is some 1e-6
ORDER_CELLS = (8, 16, 32, 64)  #: grids of the convergence order: coarse enough that the error is the scheme's


def free_period(cells: int, periods: int = 6, limiter: str = "mc") -> float:
    """The first mode's period [s] in a fixed tank, from the left wall's elevation."""
    tank = _tank(cells, limiter)
    tank.state.q[0] = H + FREE_AMPLITUDE * np.cos(math.pi * tank.x / A)
    t_out = np.arange(0.0, periods * T1 + 1e-9, T1 / 200)
    s = integrate(tank, ShakeTable(lambda t: 0.0), t_out)
    c = _crossings(s.columns["t"], s.columns["eta_left"])
    return float(np.mean(np.diff(c)))


def _free_period(quick: bool) -> Measurement:
    theory = sw.shallow_period(A, H, G)
    period = free_period(400)
    err = abs(period - theory) / theory
    # grid convergence: the unlimited scheme (Lax-Wendroff) has the clean order; the default MC limiter's error
    # changes sign on coarse grids (it steepens the smooth extrema), so its order is reported, not judged
    runs = {lim: np.array([free_period(n, limiter=lim) for n in ORDER_CELLS]) for lim in ("none", "mc")}
    errs = {lim: np.abs(p - theory) / theory for lim, p in runs.items()}
    h = A / np.array(ORDER_CELLS)
    order = _order(h, errs["none"])
    checks = (Check("observed order of the unlimited scheme's period error in dx", order, 1.8, "Lax-Wendroff is "
                    "second order: its phase error is proportional to (k dx)^2 on a smooth wave", relation=">="),
              Check("the same order, upper side", order, 2.7, "a slope well above 2 would mean the errors are not yet "
                    "the scheme's (a measurement floor or a cancellation)"))
    return Measurement(measured=period, expected=theory, error=float(err), checks=checks,
                       details={"cells": 400, "period_s": period, "order_cells": list(ORDER_CELLS),
                                "rel_error_unlimited": errs["none"].tolist(), "rel_error_mc": errs["mc"].tolist(),
                                "order_unlimited": order, "order_mc": _order(h, errs["mc"]),
                                "potential_theory_period_s": sw.potential_period(A, H, G)},
                       curves={"period_error_vs_dx_unlimited": (h, errs["none"]),
                               "period_error_vs_dx_mc": (h, errs["mc"])},
                       axes=("cell size dx [m]", "relative period error", "loglog"))


register(Case(
    id="liquid.free-period", figure="liquid: shallow-water theory",
    title="free sloshing in a fixed tank: the first period against 2a/sqrt(g h), and its grid convergence",
    engines=("shallow-water", "analytic"),
    quantity="relative error of the period (mean spacing of the left wall's zero crossings over 6 periods) at "
             "400 cells, a = 1 m, h = 0.05 m, amplitude 0.1 mm; the observed order of the unlimited scheme over "
             f"{', '.join(map(str, ORDER_CELLS))} cells",
    tolerance=1e-3,
    reason="the issue's bound, 0.1 %: the scheme's phase error at 400 cells (k dx = pi/400) is of order 1e-5 and "
           "the nonlinear shift at A/h = 0.002 some 1e-6, so 1e-3 leaves room only for a wrong wave speed",
    run=_free_period, quick=True, seconds=3,
))


# ------------------------------------------------------------------------------------- coupled frequencies
COUPLED_CELLS = 200
COUPLED_SPAN = 40.0  #: s of free decay fitted
COUPLED_FIT_MODES = 4


def coupled_free_decay(cells: int = COUPLED_CELLS, span: float = COUPLED_SPAN, coupling: str = "strang",
                       cfl: float = 0.9, dt_out: float = 0.02):
    """Free decay of the tank on the rods from X' = 0.01 m/s, the liquid at rest: the engine's samples."""
    tank = _tank(cells)
    t_out = np.arange(0.0, span + 1e-9, dt_out)
    return integrate(tank, Rods(M_EMPTY, L_ROD, K_ROD, 0.0, G), t_out, phi_dot0=0.01 / L_ROD, coupling=coupling,
                     cfl=cfl, height=HEIGHT)


def fit_frequencies(t, X, guesses) -> tuple[np.ndarray, float]:
    """Least-squares fit of X(t) by a sum of damped cosines started at ``guesses`` [rad/s]: (frequencies, max
    residual over max |X|)."""
    from scipy.optimize import least_squares  # noqa: PLC0415  (defers scipy: loaded by the cases that fit)

    n = len(guesses)

    def model(p):
        out = np.zeros_like(t)
        for j in range(n):
            a, b, w, z = p[4 * j:4 * j + 4]
            out += np.exp(-z * t) * (a * np.cos(w * t) + b * np.sin(w * t))
        return out

    p0 = np.ravel([[0.0, 1e-3, w, 0.0] for w in guesses])
    res = least_squares(lambda p: model(p) - X, p0, x_scale="jac")
    return res.x[2::4], float(np.max(np.abs(res.fun)) / np.max(np.abs(X)))


def _coupled(quick: bool) -> Measurement:
    theory = sw.coupled_frequencies(M_EMPTY, M_LIQ, K_ROD, L_ROD, G, A, H)
    s = coupled_free_decay()
    w, resid = fit_frequencies(s.columns["t"], s.columns["X"], theory[:COUPLED_FIT_MODES])
    err = np.abs(w[:2] - theory[:2]) / theory[:2]
    checks = (Check("fit residual / max |X|", resid, 0.02, "four damped modes describe the free decay: a larger "
                    "residual would mean the fitted frequencies are not those of the record"),)
    return Measurement(measured=w[:2].tolist(), expected=theory[:2].tolist(), error=float(np.max(err)), checks=checks,
                       details={"fitted_rad_s": w.tolist(), "theory_rad_s": theory[:COUPLED_FIT_MODES].tolist(),
                                "cells": COUPLED_CELLS, "span_s": COUPLED_SPAN, "fit_residual": resid,
                                "steps": s.steps})


register(Case(
    id="liquid.rods.coupled-frequencies", figure="liquid: linear modal theory",
    title="the tank on the rods at small amplitude: the two lowest coupled frequencies against the 100-mode theory",
    engines=("shallow-water", "analytic"),
    quantity=f"max relative error of the two lowest frequencies fitted to {COUPLED_SPAN:g} s of free decay "
             f"({COUPLED_CELLS} cells, X'(0) = 0.01 m/s) against the eigenvalues of the tank with 100 odd "
             "shallow-water modes (m_j = 8 m_liq/(pi j)^2, omega_j = j pi sqrt(g h)/a)",
    tolerance=5e-3,
    reason="the issue's bound, 0.5 %: the modal theory is the linearisation of the same equations, the amplitude "
           "(X 4.6 mm, eta/h about 1 %) makes the nonlinear shift some 1e-4, and the scheme's phase error at 200 "
           "cells is below 1e-4 for these waves",
    run=_coupled, quick=True, seconds=4,
))


# ------------------------------------------------------------------------------------------ conservation
FREE_ROD = 1e12  #: m: rods so long that the tank moves as if free (restoring force M g X/L ~ 1e-11 of the wall force)


def _conservation(quick: bool) -> Measurement:
    # (1) a free tank: the rods' spring off and their tipping negligible, the liquid sloshing from its first mode
    tank = _tank(200)
    tank.state.q[0] = H + 0.01 * np.cos(math.pi * tank.x / A)
    t_out = np.arange(0.0, 20.0 + 1e-9, 0.05)
    s = integrate(tank, Rods(M_EMPTY, FREE_ROD, 0.0, 0.0, G), t_out, height=HEIGHT)
    c = s.columns
    p_total = M_EMPTY * c["X_dot"] + c["momentum"] + M_LIQ * c["X_dot"]
    p_scale = float(np.max(np.abs(c["momentum"])))
    momentum = float(np.max(np.abs(p_total - p_total[0])) / p_scale)
    mass = float(np.max(np.abs(c["mass"] - c["mass"][0])) / c["mass"][0])
    # (1b) the same free tank on a spring and a damper (K_x = k/L^2 = 484 N/m, C_x = 10 N s/m), the field
    # F_x = 0.02 m/s^2 cos(1.6 t) on tank and liquid: the momentum changes by their impulses alone
    from scipy.integrate import cumulative_simpson  # noqa: PLC0415  (defers scipy: this check alone uses it)

    tank = _tank(200)
    tank.state.q[0] = H + 0.01 * np.cos(math.pi * tank.x / A)
    kx, cx = 484.0, 10.0
    s2 = integrate(tank, Rods(M_EMPTY, FREE_ROD, kx * FREE_ROD**2, cx * FREE_ROD**2, G,
                              field=lambda t: (0.02 * math.cos(1.6 * t), 0.0)),
                   np.arange(0.0, 10.0 + 1e-9, 0.005), height=HEIGHT)
    c2 = s2.columns
    p2 = (M_EMPTY + M_LIQ) * c2["X_dot"] + c2["momentum"]
    push = -kx * c2["X"] - cx * c2["X_dot"] + (M_EMPTY + M_LIQ) * 0.02 * np.cos(1.6 * c2["t"])
    balance = float(np.max(np.abs(p2 - p2[0] - cumulative_simpson(push, x=c2["t"], initial=0.0)))
                    / np.max(np.abs(p2)))
    # (2) the energy of tank and liquid on the rods without damping or excitation: no rise, the loss measured
    rises, losses = {}, {}
    for cells in (200, 400):
        E = coupled_free_decay(cells=cells, span=40.0).columns["energy"]
        rises[cells] = float(np.max(E - np.minimum.accumulate(E)) / E[0])
        losses[cells] = float((E[0] - E[-1]) / E[0])
    rise, loss = rises[400], losses[400]
    ratio = rises[200] / rises[400]
    checks = (
        Check("liquid mass drift / mass", mass, 1e-13, "the finite-volume update conserves sum(h) exactly and the "
              "walls pass no mass: only rounding remains (measured some 1e-15)"),
        Check("free tank: change of tank + liquid momentum / max liquid momentum", momentum, 1e-9,
              "the wall impulse the tank takes is the solver's own wall flux, so over a step tank and liquid exchange "
              "equal and opposite impulses; rounding and the 1e12 m rods' restoring force (1e-11) remain"),
        Check("spring, damper and field: momentum change minus their impulses / max momentum", balance, 2e-5,
              "the impulses are integrated by Simpson's rule over the 5 ms samples (the force is smooth: error "
              "O(dt^4)) and the splitting's O(dt^2) remains: measured 4.6e-6"),
        Check("energy rise above its running minimum / E(0), 400 cells", rise, 3e-5, "no input and no damping: the "
              "exact energy can only fall; the energy of the cell averages is not an invariant of the scheme and "
              "swings by O(dx^2) as energy moves between modes (measured 4.4e-5 at 200 cells, 1.2e-5 at 400)"),
        Check("that rise at 200 cells over the rise at 400", ratio, 2.5, "a discretisation swing shrinks with the "
              "grid at second order (ratio 4); a real energy gain would not", relation=">="),
    )
    return Measurement(measured=[mass, momentum, rise], expected=0.0, error=max(mass, momentum), checks=checks,
                       details={"mass_drift": mass, "momentum_drift": momentum, "momentum_balance": balance,
                                "energy_rise": rises,
                                "energy_loss_40s": losses, "numerical_dissipation_per_s": loss / 40.0})


register(Case(
    id="liquid.conservation", figure="liquid: conservation",
    title="liquid mass to round-off, the momentum of a free tank with its liquid, no energy gain without input",
    engines=("shallow-water",),
    quantity="max relative drift of the liquid's mass and of the free tank's total momentum (20 s, 200 cells, "
             "a 1 cm first mode); the energy's largest rise over 40 s of free decay on the rods, and its loss",
    tolerance=1e-9,
    reason="mass and momentum are conserved by the discretisation itself (finite volumes, the wall impulse from "
           "the solver's own fluxes): only rounding and the 1e12 m rods' 1e-11 restoring force remain",
    run=_conservation, quick=True, seconds=3,
))


# ------------------------------------------------------------------------------------------ coupling order
ORDER_CFL = (0.8, 0.4, 0.2, 0.1)  #: Courant numbers of the time-step ladder (100 cells, dt halving)
ORDER_FIELD = (0.005, 1.75)  #: F_x = 0.005 m/s^2 cos(1.75 t): a smooth forced response (eta/h about 5 %)


def coupling_ladder(coupling: str, cfls=ORDER_CFL, cells: int = 100, span: float = 10.0) -> np.ndarray:
    """max |X| differences between successive halvings of the time step on one grid (unlimited scheme)."""
    amp, w = ORDER_FIELD
    runs = []
    for cfl in cfls:
        s = integrate(_tank(cells, "none"), Rods(M_EMPTY, L_ROD, K_ROD, 2.0, G,
                                                 field=lambda t: (amp * math.cos(w * t), 0.0)),
                      np.arange(0.0, span + 1e-9, 0.05), cfl=cfl, coupling=coupling, height=HEIGHT)
        runs.append(s.columns["X"])
    return np.array([np.max(np.abs(a - b)) for a, b in zip(runs[:-1], runs[1:])])


def _coupling_order(quick: bool) -> Measurement:
    out = {}
    for coupling in ("strang", "godunov"):
        d = coupling_ladder(coupling)
        out[coupling] = {"differences_m": d.tolist(), "orders": np.log2(d[:-1] / d[1:]).tolist()}
    order = out["strang"]["orders"][-1]
    checks = (Check("godunov splitting, observed order (finest pair)", out["godunov"]["orders"][-1], 0.8,
                    "first order at least; measured 2.0 as well: S is a uniform velocity shift, which commutes with "
                    "the shallow-water flow except through the walls", relation=">="),)
    return Measurement(measured=order, expected=2.0, error=abs(order - 2.0), checks=checks,
                       details={**out, "cfl": list(ORDER_CFL), "cells": 100, "limiter": "none",
                                "field": {"amplitude_m_s2": ORDER_FIELD[0], "omega_rad_s": ORDER_FIELD[1]}})


register(Case(
    id="liquid.rods.coupling-order", figure="liquid: coupling",
    title="the coupling of liquid and rods (S H K S, predicted kick): its observed order in the time step",
    engines=("shallow-water",),
    quantity="log2 of successive max |X| differences over 10 s as the Courant number halves 0.8, 0.4, 0.2, 0.1 "
             "(100 cells, unlimited Lax-Wendroff, c = 2 N m s/rad, F_x = 0.005 m/s^2 cos(1.75 t)); the finest pair",
    tolerance=0.3,
    reason="Strang splitting of second-order parts is second order; at fixed dx the unlimited scheme's own "
           "dt-dependent error is (a dx nu)^2/6 = O(dt^2) too, so the whole converges at 2 (measured 1.85, 1.99); "
           "a limiter would mix in its own nu-dependence, so the ladder runs without one",
    run=_coupling_order, quick=True, seconds=5,
))


# ------------------------------------------------------------------------------------------- bore on the rods
BORE_CELLS = (200, 400, 800)
BORE_FIELD = (0.05, 1.75)  #: F_x = 0.05 m/s^2 cos(1.75 t): just above the first coupled frequency, 1.719 rad/s
BORE_SPAN, BORE_FROM = 45.0, 30.0  #: s simulated, and where the measured window starts


def bore_run(cells: int):
    amp, w = BORE_FIELD
    tank = _tank(cells)
    t_out = np.arange(0.0, BORE_SPAN + 1e-9, 0.02)
    s = integrate(tank, Rods(M_EMPTY, L_ROD, K_ROD, 0.0, G, field=lambda t: (amp * math.cos(w * t), 0.0)), t_out,
                  height=HEIGHT)
    c = s.columns
    late = c["t"] >= BORE_FROM
    return float(np.max(np.abs(c["force_mean"][late]))), float(np.max(np.abs(c["X"][late]))), \
        float(np.max(np.abs(c["eta_left"][late]))), s


def _bore(quick: bool) -> Measurement:
    runs = [bore_run(n) for n in BORE_CELLS]
    force = np.array([r[0] for r in runs])
    amp = np.array([r[1] for r in runs])
    eta = np.array([r[2] for r in runs])
    out, checks = {}, []
    for name, q in (("wall force peak", force), ("tank amplitude", amp)):
        d1, d2 = abs(q[1] - q[0]), abs(q[2] - q[1])
        order = math.log2(d1 / d2) if d2 > 0 else math.inf
        est = float(d2 / (2.0 ** max(order, 0.5) - 1.0) / abs(q[2]))  # Richardson: the 800-cell value's own error
        out[name] = {"values": q.tolist(), "order": order, "error_estimate": est}
        checks.append(Check(f"{name}: observed order over {BORE_CELLS}", order, 0.5, "a bore is captured over two or "
                            "three cells, so its strength and the force it gives converge at first order; below 0.5 "
                            "the values would not be converging", relation=">="))
        checks.append(Check(f"{name}: estimated relative error at {BORE_CELLS[-1]} cells", est, 0.01, "Richardson's "
                            "estimate from the three grids: the 800-cell peak and amplitude are within 1 % of the "
                            "grid limit"))
    return Measurement(measured=[force[-1], amp[-1]], expected=None,
                       error=max(v["error_estimate"] for v in out.values()), checks=tuple(checks),
                       details={"cells": list(BORE_CELLS), **out, "eta_left_over_h": (eta / H).tolist(),
                                "field": {"amplitude_m_s2": BORE_FIELD[0], "omega_rad_s": BORE_FIELD[1]},
                                "window_s": [BORE_FROM, BORE_SPAN]},
                       curves={"force_peak_vs_cells": (np.array(BORE_CELLS, float), force),
                               "amplitude_vs_cells": (np.array(BORE_CELLS, float), amp)},
                       axes=("cells", "wall force peak [N], tank amplitude [m]", "loglog"))


register(Case(
    id="liquid.rods.bore-convergence", figure="liquid: grid convergence",
    title="a bore on the rods: the wall force peak and the tank's steady amplitude at 200, 400 and 800 cells",
    engines=("shallow-water",),
    quantity=f"Richardson's estimate of the relative error at 800 cells of the peak wall force (averaged over each "
             f"0.02 s output interval: a single step's force is an average over a step that halves with the cell, "
             f"so its maximum samples the reflection's start-up transient ever more finely) and of max |X| over "
             f"{BORE_FROM:g}-{BORE_SPAN:g} s, the rods forced by F_x = {BORE_FIELD[0]:g} m/s^2 "
             f"cos({BORE_FIELD[1]:g} t) "
             "(eta at the wall about 0.7 h: a bore runs wall to wall); the observed orders",
    tolerance=0.01,
    reason="1 %: a grid whose bore values are within 1 % of their limit is fine enough for the model comparisons "
           "the engine serves (the pendulum's own accuracy there is tens of percent)",
    run=_bore, slow=True, seconds=40,
))


# ------------------------------------------------------------------------------------------ pendulum limit
LIMIT_PERIODS = 2  #: the free decay compared spans this many periods of the first coupled mode (7.3 s)
LIMIT_V0 = 0.01  #: m/s, the tank's initial velocity (X 4.6 mm: the pendulum's x1 about 0.01 of its wall angle)

_LIMIT_SCENARIO = {
    "name": "shallow-tank-limit",
    "tank": {"shape": "rectangular", "length": A, "width": W, "height": HEIGHT, "fill_depth": H},
    "rig": {"M_empty": M_EMPTY, "L": L_ROD, "k": K_ROD, "beta": 1.0, "n": 6},
    "liquid": {"cells": 400},
    "run": {"t_end": 1.0},
}


def _limit(quick: bool) -> Measurement:
    from sloshval.engines.registry import simulate  # noqa: PLC0415  (the registry loads every engine lazily)
    from sloshval.inputs.scenario import scenario_from_dict  # noqa: PLC0415  (kept beside its one use)

    sc = scenario_from_dict(_LIMIT_SCENARIO, where="liquid.rods.pendulum-limit")
    model = sc.tank["model"]
    phys = sc.physical
    ts, theta0 = phys.time_scale, phys.theta0
    span = LIMIT_PERIODS * 2 * math.pi / sw.coupled_frequencies(M_EMPTY, M_LIQ, K_ROD, L_ROD, G, A, H)[0]
    t_end = span * ts
    v0 = (0.0, LIMIT_V0 / L_ROD / (theta0 * ts))
    liquid = simulate(sc.params, (0.0, 0.0), v0, t_end, engine="shallow-water", scale=sc.scale, tank=sc.tank,
                      liquid=sc.liquid, dt_out=0.02)
    pend = simulate(sc.params, (0.0, 0.0), v0, t_end, engine="scipy", scale=sc.scale, dt_out=0.02, scipy_rtol=1e-10)
    x2_liq, x2_pend = liquid.x[:, 1], pend.resample(liquid.t).x[:, 1]
    scale = float(np.max(np.abs(x2_liq)))
    measured = float(np.max(np.abs(x2_liq - x2_pend)) / scale)
    # what linear theory predicts for the same comparison: the 100 shallow-water modes against the pendulum's one
    # mode (its mass m1, its frequency sqrt(g/l) from potential theory, the rest of the liquid moving rigidly)
    t = liquid.t / ts
    many = sw.modal_response(t, 0.0, LIMIT_V0, M_EMPTY, M_LIQ, K_ROD, L_ROD, G, A, H)
    one = sw.modal_response(t, 0.0, LIMIT_V0, M_EMPTY, M_LIQ, K_ROD, L_ROD, G, A, H, masses=[model["m"]],
                            omegas=[model["omega1"]])
    linear = float(np.max(np.abs(many - one)) / np.max(np.abs(many)))
    liquid_vs_modes = float(np.max(np.abs(x2_liq * theta0 * L_ROD - many)) / np.max(np.abs(many)))
    checks = (Check("the liquid engine against the 100-mode linear theory, max |dX| / max |X|", liquid_vs_modes, 5e-3,
                    "at this amplitude the liquid is linear to some 1e-3 (eta/h about 1 %) and the 400-cell grid's "
                    "phase error is below 1e-4 over two periods"),)
    return Measurement(measured=measured, expected=linear, error=abs(measured / linear - 1.0), checks=checks,
                       details={"liquid_vs_pendulum": measured, "linear_theory_difference": linear,
                                "liquid_vs_modal_theory": liquid_vs_modes, "m1_over_m_liquid": model["m"] / M_LIQ,
                                "rest_to_higher_modes": 1.0 - model["m"] / M_LIQ, "span_s": span,
                                "pendulum_coupled_rad_s": sw.coupled_frequencies(
                                    M_EMPTY, M_LIQ, K_ROD, L_ROD, G, A, H, masses=[model["m"]],
                                    omegas=[model["omega1"]]).tolist(),
                                "liquid_coupled_rad_s": sw.coupled_frequencies(
                                    M_EMPTY, M_LIQ, K_ROD, L_ROD, G, A, H)[:2].tolist()},
                       trajectories={"shallow-water": liquid, "scipy": pend})


register(Case(
    id="liquid.rods.pendulum-limit", figure="liquid: the pendulum model",
    title="the pendulum limit: at small amplitude on the rods, the liquid's tank response against the pendulum of "
          "the same tank, and the difference linear theory predicts from the liquid the first mode leaves out",
    engines=("shallow-water", "scipy"),
    quantity=f"|D/D_lin - 1|, D = max |x2 liquid - x2 pendulum| / max |x2| over {LIMIT_PERIODS} periods of the "
             f"first coupled mode of free decay from X' = {LIMIT_V0:g} m/s, D_lin the same difference between the "
             "100-mode shallow-water theory and the pendulum's one mode (m1 = 0.804 m_liq, omega1 of potential theory)",
    tolerance=0.1,
    reason="the pendulum differs from the liquid by what it leaves out (a fifth of the liquid in higher modes, the "
           "dispersion in its frequency), which linear theory computes; the nonlinear terms at x1 ~ 0.01 and the "
           "engines' own errors (below 5e-3 of the response) move D by well under a tenth of D_lin (0.08)",
    run=_limit, quick=True, seconds=6,
))


# ------------------------------------------------------------------------------------------------ hardening
HARDENING_AMPLITUDES = (0.003, 0.02)  #: A/a of the shake table
HARDENING_RATIOS = (0.9, 0.94, 0.98, 1.02, 1.06, 1.1, 1.14, 1.18, 1.22, 1.26)  #: omega/omega1, swept up
HARDENING_PERIODS, HARDENING_LAST = 12, 4  #: periods per step, and the last ones measured
HARDENING_CELLS = 80


def stepped_sine(amplitude: float, ratios=HARDENING_RATIOS, cells: int = HARDENING_CELLS) -> np.ndarray:
    """Max |eta| at the left wall over the last periods of each step of a stepped-sine sweep of the shake table,
    X = A sin(phase(t)), the phase continuous from step to step (each step starts from the last one's state)."""
    omegas = np.array(ratios) * OMEGA1
    durations = HARDENING_PERIODS * 2 * math.pi / omegas
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    phases = np.concatenate([[0.0], np.cumsum(omegas * durations)])

    def position(t: float) -> float:
        k = min(max(int(np.searchsorted(starts, t, side="right")) - 1, 0), len(omegas) - 1)
        return amplitude * A * math.sin(phases[k] + omegas[k] * (t - starts[k]))

    t_out = np.concatenate([np.arange(s, s + d, d / (50 * HARDENING_PERIODS)) for s, d in zip(starts, durations)]
                           + [[starts[-1]]])
    s = integrate(_tank(cells), ShakeTable(position), t_out, height=HEIGHT)
    t, eta = s.columns["t"], s.columns["eta_left"]
    out = []
    for k in range(len(omegas)):
        window = (t >= starts[k + 1] - HARDENING_LAST * 2 * math.pi / omegas[k]) & (t <= starts[k + 1])
        out.append(float(np.max(np.abs(eta[window]))))
    return np.array(out)


def _peak(ratios, values) -> float:
    """The peak's position: the vertex of the parabola through the largest value and its two neighbours."""
    k = int(np.clip(np.argmax(values), 1, len(values) - 2))
    x, y = np.array(ratios[k - 1:k + 2]), np.array(values[k - 1:k + 2])
    a, b, _ = np.polyfit(x, y, 2)
    return float(-b / (2 * a)) if a < 0 else float(x[1])


def _hardening(quick: bool) -> Measurement:
    curves = {amp: stepped_sine(amp) for amp in HARDENING_AMPLITUDES}
    peaks = {amp: _peak(HARDENING_RATIOS, v) for amp, v in curves.items()}
    lo, hi = HARDENING_AMPLITUDES
    shift = peaks[hi] - peaks[lo]
    step = HARDENING_RATIOS[1] - HARDENING_RATIOS[0]
    checks = (Check("peak omega/omega1 at A/a = 0.02 minus at 0.003", shift, step, "hardening: the resonance moves "
                    "up with the amplitude (the issue's planning runs: 1.05 to 1.15); a shift of at least one "
                    "frequency step of the sweep is a shift the sweep resolves", relation=">="),
              Check("peak omega/omega1 at A/a = 0.003", peaks[lo], 1.0, "the small-amplitude peak sits at or above "
                    "the linear resonance (it hardens from there)", relation=">="))
    return Measurement(measured=[peaks[lo], peaks[hi]], expected=None, error=max(0.0, step - shift), checks=checks,
                       details={"ratios": list(HARDENING_RATIOS), "peak_ratio": {str(a): p for a, p in peaks.items()},
                                "eta_max_over_h": {str(a): (v / H).tolist() for a, v in curves.items()},
                                "cells": HARDENING_CELLS, "periods_per_step": HARDENING_PERIODS},
                       curves={f"eta_max_over_h_A{a:g}": (np.array(HARDENING_RATIOS), v / H)
                               for a, v in curves.items()},
                       axes=("omega / omega1", "max |eta| / h at the wall"))


register(Case(
    id="liquid.shake-table.hardening", figure="liquid: hardening",
    title="hardening on a shake table: the peak of the wall elevation moves up with the amplitude",
    engines=("shallow-water",),
    quantity=f"omega/omega1 of the peak of max |eta| at the left wall in stepped-sine sweeps up "
             f"({HARDENING_RATIOS[0]:g} to {HARDENING_RATIOS[-1]:g}), A/a = 0.003 and 0.02, {HARDENING_CELLS} cells",
    tolerance=0.0,
    reason="the error is how far the peak's shift falls short of one frequency step of the sweep (0 when it moves "
           "up by a step or more): hardening must show as a shift the sweep resolves",
    run=_hardening, quick=False, seconds=10,
))


# ------------------------------------------------------------------------------------ the map against itself
def _map_against_itself(quick: bool) -> Measurement:
    from sloshval.core.resources import model_file  # noqa: PLC0415  (kept beside its one use)
    from sloshval.validity.core import validity_map  # noqa: PLC0415  (the map loads the sweep machinery)

    res = validity_map(model_file("scenarios", "validity-shallow-tank.toml"), [H], [0.03], [1.4, 1.7, 2.0],
                       engine="scipy", reference="mujoco-tree", settle=4, measure=2, workers=1)
    df = res.points
    worst = {k: float(df[k].max()) for k in ("amplitude_error", "force_error", "phase_error_rad")}
    checks = (Check("max force error", worst["force_error"], 1e-5, "the force comes from second differences of the "
                    "positions, which divide the engines' 1e-9 disagreement by the squared sample interval"),
              Check("max phase error [rad]", worst["phase_error_rad"], 1e-6, "the phase of a first harmonic carries "
                    "the engines' disagreement unamplified"))
    return Measurement(measured=worst["amplitude_error"], expected=0.0, error=worst["amplitude_error"], checks=checks,
                       details={**worst, "points": int(len(df))})


register(Case(
    id="validity.model-against-itself", figure="validity: the map's own check",
    title="the validity map of the pendulum model against itself (MuJoCo's tree rig as the reference, scipy as the "
          "model) is zero to the engines' accuracy",
    engines=("mujoco-tree", "scipy"),
    quantity="the largest relative amplitude error of sloshval validity's map, h = 0.05 m, amplitude 0.03 m/s^2, "
             "omega 1.4, 1.7, 2.0 rad/s up and down (4 settling, 2 measured periods)",
    tolerance=1e-6,
    reason="the two engines solve the same equations (RK4 at the rig's default step, DOP853 at the scenario's rtol): "
           "they agree to some 1e-9 in x, measured 2e-10 in the amplitudes; anything near 1e-6 would be the map's "
           "own bookkeeping (a point joined to the wrong one, a scale applied twice)",
    run=_map_against_itself, quick=False, slow=True, seconds=40,
))
