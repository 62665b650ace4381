"""Validation cases of the MuJoCo engine: the MJCF rigs against the scipy full equations given
the rigs' own inertias, the wall force alone against its closed-form period, energy drift,
the massless limit, and the native plugin against the Python callback."""

from __future__ import annotations

import numpy as np

from sloshval.engines.mujoco.native import native_status
from sloshval.inputs.excitation.analytic import Harmonic
from sloshval.inputs.excitation.base import Sum
from sloshval.model.equations import energy_drift
from sloshval.model.params import DimensionlessParams
from sloshval.model.wall import WallLaw, wall_only_period
from sloshval.validation.cases import Case, Check, Measurement, register


def _params():
    return DimensionlessParams()  # the paper's default set (beta 1, lam 0.5, mu 0.5, nu 1, n 6)


def _order(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def _vs_scipy(rig, t_end, timestep, x0=(1.1, 0.0), excitation=None):
    from sloshval.engines.mujoco.engine import rig_physical_params, simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)
    from sloshval.engines.scipy import simulate_scipy  # noqa: PLC0415  (defers scipy: sloshval.engines.scipy loads it)

    p = _params()
    P = rig_physical_params(p, rig=rig)
    ref = simulate_scipy(P, x0, (0.0, 0.0), t_end, excitation=excitation, rtol=1e-13, atol=1e-14)
    tr = simulate_mujoco(p, x0, (0.0, 0.0), t_end, rig=rig, timestep=timestep, excitation=excitation)
    return tr, ref


def _run_tree_exact(quick: bool) -> Measurement:
    t_end = 20.0 if quick else 82.0
    tr, ref = _vs_scipy("tree", t_end, 1e-4)
    err = tr.max_state_error(ref)
    return Measurement(measured=err, expected=0.0, error=err, details={"t_end": t_end, "timestep": tr.meta["timestep"]},
                       trajectories={"mujoco-tree": tr, "scipy": ref})


register(Case(
    id="mujoco-tree-vs-scipy", figure="eqs. (8)-(9)", title="Tree rig against the scipy full equations",
    engines=("mujoco-tree", "scipy"), quantity="max state error (paper coordinates), RK4 at 1e-4 s, x1(0)=1.1",
    tolerance=1e-9, reason="RK4 at order 4 on the unconstrained rig: 1e-10 measured over 10 periods at 1e-4 s",
    run=_run_tree_exact, quick=True, seconds=53))


def _sweep(rig, x0, excitation, t_end, dts):
    from sloshval.engines.mujoco.engine import rig_physical_params, simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)
    from sloshval.engines.scipy import simulate_scipy  # noqa: PLC0415  (defers scipy: sloshval.engines.scipy loads it)

    p = _params()
    P = rig_physical_params(p, rig=rig)
    ref = simulate_scipy(P, x0, (0.0, 0.0), t_end, excitation=excitation, rtol=1e-13, atol=1e-14)
    hs, errs = [], []
    for dt in dts:
        tr = simulate_mujoco(p, x0, (0.0, 0.0), t_end, rig=rig, timestep=dt, excitation=excitation)
        hs.append(tr.meta["timestep"])
        errs.append(tr.max_state_error(ref))
    return hs, errs


def _run_tree_order(quick: bool) -> Measurement:
    hs, errs = _sweep("tree", (1.0, 0.0), None, 20.0, (2e-3, 1e-3, 5e-4))
    q = _order(hs, errs)
    return Measurement(measured=q, expected=4.0, error=abs(q - 4.0), details={"timesteps": hs, "errors": errs},
                       curves={"error-vs-timestep": (np.array(hs), np.array(errs))},
                       axes=("timestep [s]", "max state error vs scipy", "loglog"))


register(Case(
    id="mujoco-tree-rk4-order", figure="cross-check", title="Tree rig: fitted RK4 order against scipy",
    engines=("mujoco-tree", "scipy"), quantity="slope of log max state error against log timestep (2, 1, 0.5 ms)",
    tolerance=0.3, reason="RK4 is 4th order; 0.3 covers the pre-asymptotic spread of a 3-point fit",
    run=_run_tree_order, seconds=10))


def _run_forced_order(quick: bool) -> Measurement:
    exc = Sum((Harmonic(axis="x", amplitude=0.3, omega=0.8), Harmonic(axis="y", amplitude=0.2, omega=1.7)))
    hs, errs = _sweep("tree", (0.5, 0.0), exc, 20.0, (1e-3, 5e-4, 2.5e-4))
    q = _order(hs, errs)
    return Measurement(measured=q, expected=4.0, error=abs(q - 4.0), details={"timesteps": hs, "errors": errs},
                       curves={"error-vs-timestep": (np.array(hs), np.array(errs))},
                       axes=("timestep [s]", "max state error vs scipy", "loglog"))


register(Case(
    id="mujoco-forced-rk4-order", figure="eq. (14) P, Q", title="Forced tree rig (lateral + vertical): fitted order",
    engines=("mujoco-tree", "scipy"),
    quantity="fitted order of the max state error (1, 0.5, 0.25 ms), excitation field in the passive stage",
    tolerance=0.3, reason="the field is evaluated at each RK4 stage's time: order 4 (a frozen field gives 1)",
    run=_run_forced_order, seconds=58))


def _run_parallelogram(quick: bool) -> Measurement:
    from sloshval.engines.mujoco.model import CONNECT_SOLIMP, CONNECT_TIMECONST_STEPS  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.model loads it)

    t_end = 30.0 if quick else 60.0
    tr, ref = _vs_scipy("parallelogram", t_end, None)
    err = tr.max_state_error(ref)
    dt = tr.meta["timestep"]
    tilt = tr.meta["tank_tilt_max"]
    tc = CONNECT_TIMECONST_STEPS * dt
    bound = (1 - CONNECT_SOLIMP[0]) * tc ** 2 * tr.physical.g / (0.6 * tr.physical.L)
    tilt_check = Check("tank tilt max |psi| [rad]", tilt, bound,
                       "the connect holds a leak (1 - d) of the rod's acceleration with a spring of time constant "
                       "tc: the corner's violation is at most (1 - d) tc^2 g, over the tank width w = 0.6 L")
    return Measurement(measured=err, expected=0.0, error=err, checks=(tilt_check,),
                       details={"timestep": dt, "connect_time_constant": tc},
                       trajectories={"mujoco": tr, "scipy": ref})


register(Case(
    id="mujoco-parallelogram-vs-scipy", figure="Fig. 2", title="Parallelogram rig against the scipy full equations",
    engines=("mujoco", "scipy"), quantity="max state error at the default timestep (0.5 ms), x1(0)=1.1",
    tolerance=4e-6,
    reason="the connect leaks (1 - d) = 1e-4 of the rod's acceleration into a violation held by a spring of "
           "time constant tc = 2 dt: error ~ (1 - d) tc^2, measured 2.0e-6 at 0.5 ms and scaling as tc^2 "
           "(tests/engines/test_mujoco.py); tilt bounded by (1 - d) tc^2 g / w",
    run=_run_parallelogram, quick=True, seconds=26))


def _wall_period_case(n: int, quick_case: bool):
    def run(quick: bool) -> Measurement:
        from scipy.integrate import solve_ivp  # noqa: PLC0415  (defers scipy)

        from sloshval.engines.mujoco.engine import simulate_wall_only  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

        p = _params().replace(n=n)
        tr = simulate_wall_only(p, 1.0, 40.0, timestep=2.5e-4)
        P = tr.physical
        inertia = tr.meta["pendulum_inertia"]
        law = WallLaw(P.b, P.n, P.theta0)
        closed = wall_only_period(law, inertia, P.theta0) * P.time_scale
        w = P.time_scale

        def rhs(t, y):  # I theta'' = -F_i(theta), in t_bar
            return [y[1], -law.force(y[0]) / (inertia * w * w)]

        sol = solve_ivp(rhs, (0, 40.0), [P.theta0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14,
                        events=lambda t, y: y[0], dense_output=True)
        ev = sol.t_events[0]
        sci = float(2 * np.mean(np.diff(ev))) if ev.size > 2 else float("nan")
        mj = tr.period(0)
        err = max(abs(mj - closed), abs(sci - closed)) / closed
        held = Check("max |x2| (tank held)", float(np.max(np.abs(tr.x[:, 1]))), 0.0,
                     "the rod joint is held: the period is the wall's alone only if the tank does not move")
        return Measurement(measured={"mujoco": mj, "scipy": sci}, expected=closed, error=err, checks=(held,),
                           details={"n": n, "pendulum_inertia": inertia})

    register(Case(
        id=f"mujoco-wall-period-n{n}", figure="eqs. (1)-(2)", title=f"Wall force alone, n = {n}: period",
        engines=("mujoco-tree", "scipy", "analytic"),
        quantity="period of x1 (gravity off, tank held) against the gamma-function closed form, relative",
        tolerance=1e-6, reason="RK4 at 0.25 ms gives ~1e-9; zero crossings by Hermite interpolation of "
                               "0.05-spaced samples are good to ~1e-7",
        run=run, quick=quick_case, seconds=9 + (n - 2) / 2))


for _n, _q in ((2, False), (4, False), (6, True)):
    _wall_period_case(_n, _q)


def _run_energy(quick: bool) -> Measurement:
    from sloshval.engines.mujoco.engine import simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

    tr = simulate_mujoco(_params(), (1.1, 0.0), (0.0, 0.0), 60.0, rig="tree", timestep=2.5e-4)
    drift = energy_drift(tr, "full")
    return Measurement(measured=drift, expected=0.0, error=drift, trajectories={"mujoco-tree": tr})


register(Case(
    id="mujoco-energy-drift", figure="eq. (4)", title="Energy drift of the undamped, unforced tree rig",
    engines=("mujoco-tree",), quantity="max |E - E0| / E0 over 60 t_bar, RK4 at 0.25 ms",
    tolerance=1e-8, reason="RK4's energy error is O(dt^4): ~1e-10 measured", run=_run_energy, seconds=13))


def _run_massless(quick: bool) -> Measurement:
    from sloshval.engines.mujoco.engine import simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)
    from sloshval.engines.scipy import simulate_scipy  # noqa: PLC0415  (defers scipy: sloshval.engines.scipy loads it)

    p = _params()
    ref = simulate_scipy(p, (1.0, 0.0), (0.0, 0.0), 50.0, rtol=1e-12, atol=1e-13)
    errs = []
    Js = (1e-6, 1e-7, 1e-8)
    for J in Js:
        tr = simulate_mujoco(p.to_physical(J_rod=J, J_bob=J), (1.0, 0.0), (0.0, 0.0), 50.0, rig="tree",
                             timestep=2.5e-4)
        errs.append(float(np.max(tr.max_error(ref))))
    slope = _order(Js, errs)
    first_order = Check("|slope - 1| of log error against log inertia", abs(slope - 1.0), 0.1,
                        "the inertias perturb the mass matrix: the error is first order in them; RK4's own error "
                        "at 2.5e-4 s (1e-9) sits far below the smallest of them, so the 3-point fit is within 0.1")
    return Measurement(measured=errs[-1], expected=0.0, error=errs[-1], checks=(first_order,),
                       details={"inertias": Js, "errors": errs, "slope": slope},
                       curves={"error-vs-inertia": (np.array(Js), np.array(errs))},
                       axes=("J_rod = J_bob [kg m^2]", "max |x - x_scipy|", "loglog"))


register(Case(
    id="mujoco-massless-limit", figure="eqs. (8)-(9)", title="Tree rig against the paper's massless equations",
    engines=("mujoco-tree", "scipy"), quantity="max |x1, x2 error| over 50 t_bar at the default inertias (1e-8 kg m^2)",
    tolerance=1e-5, reason="the required massless-limit accuracy (1e-5 in x1, x2 over 50 t_bar); the error is first "
                           "order in the inertias (2.5e-4 per 1e-6 kg m^2)",
    run=_run_massless, slow=True, seconds=39))


def _run_native(quick: bool) -> Measurement:
    from sloshval.engines.mujoco.engine import simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

    ok, reason = native_status()
    if not ok:
        return Measurement(skipped=reason)
    p = _params().replace(delta1=0.05, p=1)
    diffs, paths = {}, []
    for rig in ("tree", "parallelogram"):
        for exc in (None, Harmonic(axis="x", amplitude=0.3, omega=0.9)):
            a = simulate_mujoco(p, (1.1, 0.1), (0.0, 0.2), 10.0, rig=rig, native=False, excitation=exc)
            b = simulate_mujoco(p, (1.1, 0.1), (0.0, 0.2), 10.0, rig=rig, native=True, excitation=exc)
            diffs[f"{rig}/{'harmonic' if exc else 'free'}"] = float(np.max(np.abs(a.state - b.state)))
            paths += [a.meta.get("passive") != "python", b.meta.get("passive") != "native"]
    err = max(diffs.values())
    path = Check("runs not on the passive path asked for", sum(paths), 0,
                 "a run that fell back to the other path would compare the Python callback with itself")
    return Measurement(measured=err, expected=0.0, error=err, checks=(path,), details=diffs)


register(Case(
    id="mujoco-native-equals-python", figure="eqs. (2)-(3)", title="Native plugin equals the Python callback",
    engines=("mujoco", "mujoco-tree"), quantity="max |state difference|, native plugin against Python callback",
    tolerance=0.0, reason="the same law and field restated in C with the same operations: bit-identical",
    run=_run_native, quick=True, seconds=21))
