"""Validation cases of MuJoCo's integrators as a user runs them: the fitted orders, MuJoCo's own
default (Euler at about 2 ms) on the paper's impacting out-of-phase orbit against the paper's
standard of agreement, implicitfast against Euler on the wall, and the energy of a long free run.

Every timestep here divides the output interval (k steps per 0.05 t_bar), so the samples fall on
steps and nothing but the integrator's own error is measured."""

from __future__ import annotations

import warnings

import numpy as np

from sloshval.core.errors import AccuracyWarning
from sloshval.core.resources import model_file
from sloshval.engines.registry import initial_state
from sloshval.inputs.scenario import load_scenario
from sloshval.model.equations import energy
from sloshval.model.params import DimensionlessParams
from sloshval.validation.cases import CLAIM_RULE, Case, Check, Claim, Measurement, claim_tolerance, register

#: the output interval [t_bar] every run of these cases samples on
DT_OUT = 0.05


def _params():
    return DimensionlessParams()  # the paper's default set (beta 1, lam 0.5, mu 0.5, nu 1, n 6)


def _step(params, k: int) -> float:
    """The timestep [s] of k steps per output interval."""
    return DT_OUT / params.to_physical().time_scale / k


def _quiet_mujoco(*args, **kwargs):
    """simulate_mujoco without its own accuracy warning: these cases measure the error themselves."""
    from sloshval.engines.mujoco.engine import simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        return simulate_mujoco(*args, **kwargs)


def _slope(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


# ---------------------------------------------------------------- the fitted orders
#: steps per output interval of each integrator's three runs: Euler well inside its asymptotic
#: range (0.47, 0.24, 0.12 ms), RK4 where its error still stands far above round-off (3.8, 1.9, 0.94 ms)
ORDER_STEPS = {"Euler": (24, 48, 96), "RK4": (3, 6, 12)}
ORDER_EXPECTED = {"Euler": 1.0, "RK4": 4.0}


def _run_orders(quick: bool) -> Measurement:
    from sloshval.engines.mujoco.engine import rig_physical_params  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)
    from sloshval.engines.scipy import simulate_scipy  # noqa: PLC0415  (defers scipy: sloshval.engines.scipy loads it)

    p, t_end = _params(), 10.0
    ref = simulate_scipy(rig_physical_params(p, rig="tree"), (1.1, 0.0), (0.0, 0.0), t_end, rtol=1e-12, atol=1e-13)
    slopes, details, curves = {}, {}, {}
    for integ, ks in ORDER_STEPS.items():
        hs, errs = [], []
        for k in ks:
            tr = _quiet_mujoco(p, (1.1, 0.0), (0.0, 0.0), t_end, rig="tree", timestep=_step(p, k), integrator=integ,
                               tol=None)
            hs.append(tr.meta["timestep"])
            errs.append(tr.max_state_error(ref))
        slopes[integ] = _slope(hs, errs)
        details[integ] = {"timesteps": hs, "errors": errs, "order": slopes[integ]}
        curves[f"{integ} error-vs-timestep"] = (np.array(hs), np.array(errs))
    error = {integ: abs(slopes[integ] - ORDER_EXPECTED[integ]) for integ in slopes}
    return Measurement(measured=slopes, expected=ORDER_EXPECTED, error=error, details=details, curves=curves,
                       axes=("timestep [s]", "max state error vs scipy", "loglog"))


register(Case(
    id="integrator-orders", figure="cross-check", title="Tree rig: fitted order of Euler and RK4 against scipy",
    engines=("mujoco-tree", "scipy"),
    quantity="slope of log max state error (10 t_bar from x1 = 1.1, against scipy DOP853 rtol 1e-12 with the rig's "
             "inertias) against log timestep: Euler at 24, 48, 96 steps per 0.05 t_bar, RK4 at 3, 6, 12",
    tolerance={"Euler": 0.05, "RK4": 0.3},
    reason="Euler: first order, and these steps are deep in its asymptotic range (local slopes 1.007 and 1.003 "
           "measured), so 0.05 separates order 1 from anything else; RK4: 4th order, 0.3 covers the pre-asymptotic "
           "spread of a 3-point fit (local slopes 4.30 and 4.19 measured), as in mujoco-tree-rk4-order",
    run=_run_orders, quick=True, seconds=22))


# ---------------------------------------------------------------- MuJoCo's default on the impacting orbit
#: the paper's standard of agreement, read as in the Fig. 8-9 time-history cases; the paper never ran MuJoCo:
#: the suite applies its standard to MuJoCo's default integrator, and the verdict says so
GOOD_AGREEMENT = Claim(text="Fig. 9(b): the out-of-phase mode shows good agreement between the numerical and "
                            "analytical solutions", lo=0.0, hi=0.10, unit=0.1,
                       wording="'good agreement': largest difference at most 10 % of the amplitude",
                       source="the paper's standard of agreement (Fig. 9(b)), applied to MuJoCo's default Euler,")
#: span [t_bar] of the run: about 40 periods of the Fig. 9(b) orbit (period about 1 t_bar)
DEFAULT_SPAN = 40.0
#: steps per output interval of MuJoCo's default: 6 of 0.05 t_bar is 1.88 ms, the divisor nearest 2 ms
DEFAULT_K = 6


def _run_default_euler(quick: bool) -> Measurement:
    from sloshval.engines.mujoco.engine import rig_physical_params  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)
    from sloshval.engines.scipy import simulate_scipy  # noqa: PLC0415  (defers scipy: sloshval.engines.scipy loads it)

    sc = load_scenario(model_file("scenarios", "fig09b-out-of-phase.toml"))
    p = sc.params
    x0, v0 = initial_state(sc)  # the STTT series' state of the out-of-phase orbit at t_bar = 0
    ref = simulate_scipy(rig_physical_params(p, rig="tree"), x0, v0, DEFAULT_SPAN, dt_out=DT_OUT, rtol=1e-11,
                         atol=1e-12)
    amp = float(np.max(np.abs(ref.x[:, 0])))
    h = _step(p, DEFAULT_K)
    runs = {}
    for label, integ, native in (("Euler (native)", "Euler", None), ("Euler (Python callback)", "Euler", False),
                                 ("RK4", "RK4", None)):
        runs[label] = _quiet_mujoco(p, x0, v0, DEFAULT_SPAN, dt_out=DT_OUT, rig="tree", timestep=h,
                                    integrator=integ, native=native)
    rel = {label: float(np.max(np.abs(tr.x[:, 0] - ref.x[:, 0]))) / amp for label, tr in runs.items()}
    period = int(round(1.0 / DT_OUT))
    first = {label: float(np.max(np.abs(tr.x[:period + 1, 0] - ref.x[:period + 1, 0]))) / amp
             for label, tr in runs.items()}
    euler = {k: v for k, v in rel.items() if k.startswith("Euler")}
    err = abs(euler["Euler (native)"] - euler["Euler (Python callback)"])
    checks = (Check("RK4 at the same step: max |dx1| / amplitude", rel["RK4"], GOOD_AGREEMENT.hi,
                    "the same timestep with RK4 meets the paper's standard: the finding is Euler's, not the step's"),)
    return Measurement(measured=euler, expected=GOOD_AGREEMENT.hi, error=err, checks=checks, claim_values=euler,
                       details={"timestep": runs["RK4"].meta["timestep"], "amplitude": amp, "span": DEFAULT_SPAN,
                                "relative_error": rel, "relative_error_first_period": first,
                                "error_estimate": {k: tr.meta.get("error_estimate") for k, tr in runs.items()}},
                       trajectories={**{f"mujoco-tree {k}": tr for k, tr in runs.items()}, "scipy": ref})


register(Case(
    id="integrator-mujoco-default-impacting-orbit", figure="Fig. 9(b)",
    title="MuJoCo's default (Euler, about 2 ms) on the paper's impacting out-of-phase orbit",
    engines=("mujoco-tree", "scipy"),
    quantity=f"max |x1 - x1_ref| / max |x1_ref| over {DEFAULT_SPAN:g} t_bar (about 40 periods) from the Fig. 9(b) "
             f"orbit (out-of-phase, Omega0^2 - omega2^2 = 30, impacting at amplitude 1.32), Euler at {DEFAULT_K} steps "
             "per 0.05 t_bar (1.88 ms), against scipy DOP853 rtol 1e-11 with the rig's inertias",
    tolerance=claim_tolerance(GOOD_AGREEMENT),
    reason=CLAIM_RULE + ": here the native plugin and the Python callback, the same law twice",
    claim=GOOD_AGREEMENT, run=_run_default_euler, quick=False, slow=True, seconds=17))


# ---------------------------------------------------------------- implicitfast against Euler
#: (label, delta1, delta2): no damping; the localised damping (a passive force, like the wall);
#: the rod's damping (MuJoCo joint damping)
DAMPINGS = (("no damping", 0.0, 0.0), ("localised damping delta1 = 0.05", 0.05, 0.0),
            ("rod damping delta2 = 0.05", 0.0, 0.05))


def _run_implicitfast(quick: bool) -> Measurement:
    p0 = _params()
    diffs, euler_err = {}, {}
    h = _step(p0, 24)
    for label, d1, d2 in DAMPINGS:
        p = p0.replace(delta1=d1, delta2=d2)
        a = _quiet_mujoco(p, (1.1, 0.0), (0.0, 0.0), 10.0, rig="tree", timestep=h, integrator="Euler", tol=None)
        b = _quiet_mujoco(p, (1.1, 0.0), (0.0, 0.0), 10.0, rig="tree", timestep=h, integrator="implicitfast",
                          tol=None)
        fine = _quiet_mujoco(p, (1.1, 0.0), (0.0, 0.0), 10.0, rig="tree", timestep=h / 4, integrator="RK4", tol=None)
        diffs[label] = float(np.max(np.abs(np.hstack([a.x - b.x, a.v - b.v]))))
        euler_err[label] = a.max_state_error(fine)
    eulerdamp = _eulerdamp_difference(p0.replace(delta2=0.05), h)
    checks = (Check("Euler's own error (no damping), so that equal is not trivially equal", euler_err["no damping"],
                    1e-3, ">= 1e-3 at 0.47 ms (1.9e-3 measured): both integrators err, identically", relation=">="),
              Check("Euler without MuJoCo's implicit joint damping (eulerdamp off) against implicitfast, rod damping",
                    eulerdamp, 0.0, "> 0: the joint damping is the one force the two treat differently once Euler "
                                    "treats it explicitly; implicitfast's equality with Euler rests on MuJoCo's "
                                    "Euler already integrating joint damping implicitly (5.4e-4 measured)",
                    relation=">"))
    err = max(diffs.values())
    return Measurement(measured=diffs, expected=0.0, error=err, checks=checks,
                       details={"timestep": h, "euler_error": euler_err, "eulerdamp_off_difference": eulerdamp})


def _eulerdamp_difference(p, h) -> float:
    """max |x| between implicitfast and Euler with eulerdamp disabled, on the tree rig with the wall
    by the Python callback (plain MuJoCo: the engine does not expose the flag)."""
    import mujoco  # noqa: PLC0415  (defers mujoco)

    from sloshval.engines.mujoco.model import build_model, read_state, set_state  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.model loads it)
    from sloshval.engines.mujoco.passive import python_passive  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.passive loads it)

    P = p.to_physical()
    out = []
    for integ, flag in (("mjINT_IMPLICITFAST", 0), ("mjINT_EULER", int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP))):
        m = build_model(P, "tree", h)
        m.opt.integrator = getattr(mujoco.mjtIntegrator, integ)
        m.opt.disableflags |= flag
        d = mujoco.MjData(m)
        set_state(m, d, "tree", 1.1 * P.theta0, 0.0, 0.0, 0.0)
        with python_passive([m], [None], [P]):
            states = []
            for _ in range(int(round(10.0 / DT_OUT))):
                mujoco.mj_step(m, d, nstep=24)
                states.append(read_state(m, "tree", d.qpos.copy(), d.qvel.copy()))
        out.append(np.array(states) / P.theta0)
    return float(np.max(np.abs(out[0][:, :2] - out[1][:, :2])))


register(Case(
    id="integrator-implicitfast-vs-euler", figure="cross-check", title="implicitfast against Euler on the wall",
    engines=("mujoco-tree",),
    quantity="max |state difference| (paper coordinates) between implicitfast and Euler at 0.47 ms over 10 t_bar from "
             "x1 = 1.1: without damping, with the localised damping delta1 (a passive force) and with the rod's "
             "joint damping delta2",
    tolerance=0.0,
    reason="equal to the last bit: MuJoCo's implicitfast takes the derivatives of its own joint damping and actuator "
           "forces only, never of a passive force injected by a callback or a plugin (the wall, delta1), and its "
           "Euler already integrates joint damping implicitly (eulerdamp): with nothing else velocity-dependent "
           "the two take the same step (0 measured in all three)",
    run=_run_implicitfast, quick=True, seconds=10))


# ---------------------------------------------------------------- energy over a long free run
ENERGY_SPAN = 200.0  #: t_bar: 30 periods of the rig's slow mode


def _run_energy(quick: bool) -> Measurement:
    p = _params()
    res, traj = {}, {}
    for label, integ, k in (("Euler k=6", "Euler", 6), ("Euler k=24", "Euler", 24), ("RK4 k=6", "RK4", 6)):
        tr = _quiet_mujoco(p, (1.1, 0.0), (0.0, 0.0), ENERGY_SPAN, rig="tree", timestep=_step(p, k), integrator=integ,
                           tol=None)
        e = energy(tr, "full")
        rel = (e - e[0]) / abs(e[0])
        q = rel.size // 4
        res[label] = {"timestep": tr.meta["timestep"], "max_abs": float(np.max(np.abs(rel))),
                      "mean_first_quarter": float(np.mean(rel[:q])), "mean_last_quarter": float(np.mean(rel[-q:]))}
        traj[f"mujoco-tree {label}"] = tr
    drift = {k: v["mean_last_quarter"] - v["mean_first_quarter"] for k, v in res.items()}
    ratio = drift["Euler k=6"] / drift["Euler k=24"]
    checks = (Check("Euler drift (mean of the last quarter minus the first), k = 6", -drift["Euler k=6"], 1e-3,
                    "a secular loss, not a bounded oscillation: MuJoCo's Euler is not symplectic on this rig (its "
                    "mass matrix depends on the configuration); > 1e-3 (3.8e-3 measured)", relation=">"),
              Check("Euler drift ratio k = 6 over k = 24", ratio, 2.0,
                    "first order: a 4 times smaller step cuts the drift about 4 times (3.98 measured); > 2 says it "
                    "is the integrator's", relation=">"),
              Check("RK4 drift at k = 6 against Euler's", abs(drift["RK4 k=6"]) / abs(drift["Euler k=6"]), 1e-2,
                    "RK4 at the same step drifts by orders of magnitude less (5.7e-7 against 3.8e-3 measured)"))
    return Measurement(measured=drift, expected=0.0, error=abs(drift["RK4 k=6"]), checks=checks,
                       details=res, trajectories=traj)


register(Case(
    id="integrator-energy-long-run", figure="eq. (4)", title="Energy over a long free run: Euler against RK4",
    engines=("mujoco-tree",),
    quantity=f"relative energy error over {ENERGY_SPAN:g} t_bar of the undamped, unforced tree rig from x1 = 1.1: "
             "the drift (mean over the last quarter minus the first) of Euler at 6 and 24 steps per 0.05 t_bar and of "
             "RK4 at 6",
    tolerance=1e-5,
    reason="RK4's drift at 1.88 ms: O(h^4), 5.7e-7 measured; 1e-5 holds it well below Euler's 3.8e-3",
    run=_run_energy, quick=False, seconds=8))
