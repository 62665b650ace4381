"""The pendulum engines on a shake table: scipy (eq. 8t) against MuJoCo's tree rig (the tank held, the table's
acceleration as the field -X''), and the pendulum's force on the tank against the liquid engine's.

Both cases run the tank of ``models/scenarios/shallow-tank-shake-table.toml`` (a = 1 m, h = 0.05 m, 50 kg of
water; its pendulum m = 40.2 kg, l = 2.043 m, theta0 = 0.3805 from the tank table), through
``sloshval.engines.scipy.simulate_scipy_table`` and ``sloshval.engines.mujoco.engine.simulate_mujoco_table``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np

from sloshval.core.errors import AccuracyWarning
from sloshval.core.resources import model_file
from sloshval.inputs.scenario import load_scenario
from sloshval.inputs.shake_table import table_motion
from sloshval.model.params import resolve_params
from sloshval.validation.cases import Case, Check, Measurement, register

SCENARIO = ("scenarios", "shallow-tank-shake-table.toml")
#: MuJoCo steps per output interval (0.05 t_bar = 22.8 ms) of the order fit: 11.4, 7.6, 3.8 ms (finer steps
#: reach scipy's own error at rtol 1e-13, some 1e-12)
ORDER_STEPS = (2, 3, 6)


def _scenario():
    sc = load_scenario(model_file(*SCENARIO))
    dim, phys = resolve_params(sc.params, sc.scale)
    motion = table_motion(sc.excitation.bind(phys), phys)
    return sc, phys, motion, float(sc.tank["model"]["m_liquid"])


def _mujoco(*args, **kwargs):
    """simulate_mujoco_table without its own accuracy warning: the case measures the error itself."""
    from sloshval.engines.mujoco.engine import simulate_mujoco_table  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        return simulate_mujoco_table(*args, **kwargs)


# ------------------------------------------------------------------------------ scipy against mujoco-tree
def _run_pair(quick: bool) -> Measurement:
    from sloshval.engines.mujoco.engine import rig_physical_params  # noqa: PLC0415  (defers mujoco)
    from sloshval.engines.registry import run_engine  # noqa: PLC0415  (defers the engines)
    from sloshval.engines.scipy import simulate_scipy_table  # noqa: PLC0415  (defers scipy)

    sc, phys, motion, m_liq = _scenario()
    rig = rig_physical_params(sc.params, sc.scale, "tree")  # the tree rig's own bob inertia, for scipy
    ref = simulate_scipy_table(rig, motion, m_liq, (0.0, 0.0), (0.0, 0.0), sc.t_end, dt_out=sc.dt_out, rtol=1e-13,
                               atol=1e-14)
    mj = _mujoco(sc.params, motion, m_liq, (0.0, 0.0), (0.0, 0.0), sc.t_end, dt_out=sc.dt_out, scale=sc.scale)
    err = float(np.max(np.abs(mj.x[:, 0] - ref.x[:, 0])))
    f_ref, f_mj = (tr.meta["shake_table"].columns["force"] for tr in (ref, mj))
    force_err = float(np.max(np.abs(f_mj - f_ref)) / np.max(np.abs(f_ref)))
    interval = sc.dt_out / phys.time_scale
    hs, errs = [], []
    for k in ORDER_STEPS:
        tr = _mujoco(sc.params, motion, m_liq, (0.0, 0.0), (0.0, 0.0), sc.t_end, dt_out=sc.dt_out, scale=sc.scale,
                     timestep=interval / k, tol=None)
        hs.append(float(tr.meta["timestep"]))
        errs.append(float(np.max(np.abs(tr.x[:, 0] - ref.x[:, 0]))))
    order = float(np.polyfit(np.log(hs), np.log(errs), 1)[0])
    # as `sloshval run` compares them: both engines at their defaults (scipy rtol 1e-11, the paper's point masses)
    run_scipy, run_mj = (run_engine(name, sc) for name in ("scipy", "mujoco-tree"))
    run_err = float(np.max(np.abs(run_scipy.x[:, 0] - run_mj.x[:, 0])))
    checks = (
        Check("observed order of MuJoCo's RK4 on the shake table", order, 3.7, "RK4 is 4th order and the field "
              "-X''(t) is evaluated at each stage's time; a field frozen over the step would give order 1",
              relation=">="),
        Check("the same order, upper side", order, 4.3, "4 + 0.3, the spread of a 3-point fit as in "
              "mujoco-tree-rk4-order"),
        Check("max |force difference| / max |force|", force_err, 1e-8, "the force is m_liq X'' plus the pendulum's "
              "acceleration, MuJoCo's from its own forward dynamics at the sample: it errs as x1 does, relative"),
        Check("passive path", 1.0 if mj.meta["passive"] == "native" else 0.0, 1.0, "a harmonic table's field is a "
              "dimensionless harmonic, which the native plugin evaluates", relation=">="),
    )
    return Measurement(
        measured=err, expected=0.0, error=err, checks=checks,
        details={"timestep": mj.meta["timestep"], "max_abs_x1": float(np.max(np.abs(ref.x[:, 0]))),
                 "force_rel_error": force_err, "order": order, "order_timesteps": hs, "order_errors": errs,
                 "run_defaults_max_dx1": run_err, "wall_s": {"scipy": ref.meta["wall_s"], "mujoco-tree":
                                                             mj.meta["wall_s"]}},
        curves={"error-vs-timestep": (np.array(hs), np.array(errs))},
        axes=("MuJoCo timestep [s]", "max |x1 - x1 scipy|", "loglog"),
        trajectories={"scipy": ref, "mujoco-tree": mj})


register(Case(
    id="shake-table.scipy-vs-mujoco-tree", figure="cross-check",
    title="the pendulum on a shake table: scipy (eq. 8t) against MuJoCo's tree rig (tank held, field -X'')",
    engines=("scipy", "mujoco-tree"),
    quantity="max |x1 difference| over shallow-tank-shake-table.toml (120 t_bar, X = 5 mm sin(2.2003 t)) at "
             "MuJoCo's default timestep, against scipy DOP853 rtol 1e-13 with the rig's bob inertia; the fitted "
             f"order of MuJoCo's error at {', '.join(map(str, ORDER_STEPS))} steps per output interval",
    tolerance=1e-9,
    reason="RK4's error falls as h^4: measured 4.3e-10 at 3.8 ms and 6.9e-9 at 7.6 ms, so at the default 0.99 ms "
           "it is some 2e-12, beside scipy's own 1e-12 at rtol 1e-13; 1e-9 is the error of a step four times the "
           "default, and a wrong field (frozen over the step, or -X'' at the wrong sign or scale) errs by 1e-4 "
           "or more",
    run=_run_pair, quick=True, seconds=8,
))


# ------------------------------------------------------------------- the force against the liquid engine's
FORCE_RATIO = 0.1  #: excitation frequency over the first shallow-water sloshing frequency
FORCE_AMPLITUDE = 0.002  #: m, the table's amplitude
FORCE_CELLS = 100  #: the liquid's grid (the forces move by 4e-4 of the rigid force from 100 to 400 cells)
FORCE_PERIODS = 3  #: periods of the excitation simulated
#: sum over the odd modes j >= 3 of 1/j^3 (= (7/8) zeta(3) - 1)
_ODD_CUBES = 0.875 * 1.2020569031595942 - 1.0


def force_bound(r: float) -> float:
    """The first-order bound on |F + m_liq X''| / (m_liq w^2 A) at w = r omega_1, for the liquid and its pendulum
    started on the first mode's steady motion: the steady sloshing of every mode, sum (m_j/m_liq) r_j^2/(1 -
    r_j^2) <= r^2/(1 - r^2) (the modal masses 8 m_liq/(pi j)^2 of shallow water add up to m_liq), plus the
    start-up of the liquid's higher modes, which begin at rest relative to the tank: (m_j/m_liq) r_j/(1 - r_j^2)
    each, r_j = r/j, in sum at most (8/pi^2) r sum_{j>=3 odd} j^-3 / (1 - r^2/9)."""
    return r * r / (1.0 - r * r) + 8.0 / math.pi**2 * r * _ODD_CUBES / (1.0 - r * r / 9.0)


def _amplitude_at(t, y, omega, others) -> complex:
    """The complex amplitude of y(t) at omega, least squares beside the frequencies ``others`` (the transients)."""
    cols = []
    for w in (omega, *others):
        cols += [np.cos(w * t), np.sin(w * t)]
    c, *_ = np.linalg.lstsq(np.column_stack(cols), y, rcond=None)
    return complex(c[0], c[1])


def _run_force(quick: bool) -> Measurement:
    from sloshval.engines.registry import simulate  # noqa: PLC0415  (defers the engines)

    sc, phys, _, m_liq = _scenario()
    h = float(sc.tank["model"]["fill_depth"])
    a = float(sc.tank["tables"]["tank"]["length"])
    omega1 = math.pi * math.sqrt(phys.g * h) / a
    om = FORCE_RATIO * omega1
    A = FORCE_AMPLITUDE
    sc = sc.with_excitation(f"harmonic(axis=x, amplitude={A!r}, omega={om!r}, phase={-0.5 * math.pi!r}, "
                            f"units=physical)")
    ts = phys.time_scale
    r0 = om / ts  # the pendulum's own frequency ratio (its omega0 = sqrt(g/l) is potential theory's)
    # the pendulum started on its steady solution theta_p = r0^2/(1 - r0^2) X/l (X = A sin w t): theta_p(0) = 0
    v1 = r0**2 / (1.0 - r0**2) * A * om / phys.l / (phys.theta0 * ts)
    params = sc.params.replace(delta1=0.0)  # undamped, as the liquid's linear limit
    t_end = FORCE_PERIODS * 2.0 * math.pi / om * ts
    kw = dict(excitation=sc.excitation, dt_out=sc.dt_out, scale=sc.scale, tank=sc.tank,
              liquid=dataclasses.replace(sc.liquid, cells=FORCE_CELLS))
    pend = simulate(params, (0.0, 0.0), (v1, 0.0), t_end, engine="scipy", **kw)
    liq = simulate(params, (0.0, 0.0), (v1, 0.0), t_end, engine="shallow-water", **kw)
    rec = pend.meta["shake_table"].columns
    t = rec["t"]
    rigid = -m_liq * rec["X_ddot"]
    R = m_liq * om * om * A
    f_p, f_l = rec["force"], liq.meta["liquid"].columns["force"]
    dev_p = float(np.max(np.abs(f_p - rigid)) / R)
    dev_l = float(np.max(np.abs(f_l - rigid)) / R)
    diff = float(np.max(np.abs(f_p - f_l)) / R)
    bound = force_bound(FORCE_RATIO)
    others = [j * omega1 for j in (1, 3, 5, 7, 9)] + [ts]
    steady_p = abs(_amplitude_at(t, (f_p - rigid) / R, om, others))
    steady_l = abs(_amplitude_at(t, (f_l - rigid) / R, om, others))
    # the liquid's force from its own momentum, F = -dP_rel/dt - m_liq X'' (central differences of its record)
    lc = liq.meta["liquid"].columns
    dt = float(t[1] - t[0])
    f_lp = -(lc["momentum"][2:] - lc["momentum"][:-2]) / (2.0 * dt) - m_liq * rec["X_ddot"][1:-1]
    steady_lp = abs(_amplitude_at(t[1:-1], (f_lp - rigid[1:-1]) / R, om, others))
    theory_p = phys.m / m_liq * r0**2 / (1.0 - r0**2)
    theory_l = sum(8.0 / (math.pi * j) ** 2 * (FORCE_RATIO / j) ** 2 / (1.0 - (FORCE_RATIO / j) ** 2)
                   for j in range(1, 200, 2))
    checks = (
        Check("pendulum: max |F + m_liq X''| / (m_liq w^2 A)", dev_p, bound, "the first-order bound (force_bound)"),
        Check("liquid: max |F + m_liq X''| / (m_liq w^2 A)", dev_l, bound, "the first-order bound (force_bound)"),
        Check("pendulum: steady sloshing part at w against linear theory (relative)", abs(steady_p / theory_p - 1.0),
              1e-6, "the undamped linear pendulum driven at r0 gives (m/m_liq) r0^2/(1 - r0^2) of the rigid force; "
              "theta ~ 1e-5 rad here, so sin(theta) departs from theta by 1e-11, and the fit beside the transients' "
              "frequencies over 3 periods errs by less than 1e-6 (measured 2.4e-10)"),
        Check("liquid: steady sloshing part at w from its momentum against modal theory (relative)",
              abs(steady_lp / theory_l - 1.0), 1e-3, "linear shallow water in the tank is the sum of its modes "
              "(masses 8 m_liq/(pi j)^2): the liquid's relative momentum at w must carry their steady part; the "
              "central difference over 22.8 ms errs by (w dt)^2/6 = 4e-6 and the grid's phase error at 100 cells "
              "by some 1e-4"),
    )
    return Measurement(
        measured=diff, expected=0.0, error=diff, checks=checks,
        details={"ratio": FORCE_RATIO, "omega": om, "amplitude_m": A, "cells": FORCE_CELLS, "rigid_force_N": R,
                 "bound": bound, "pendulum_deviation": dev_p, "liquid_deviation": dev_l,
                 "steady_sloshing_pendulum": steady_p, "steady_sloshing_pendulum_theory": theory_p,
                 "steady_sloshing_liquid_force_column": steady_l,
                 "steady_sloshing_liquid_from_momentum": steady_lp, "steady_sloshing_liquid_modal_theory": theory_l},
        curves={"pendulum force - rigid [N]": (t, f_p - rigid), "liquid force - rigid [N]": (t, f_l - rigid)},
        axes=("t [s]", "force on the tank minus the rigid force [N]"))


register(Case(
    id="shake-table.force-rigid-limit", figure="liquid: pendulum limit",
    title="far below resonance the pendulum's force on a shake table is the liquid engine's: both the rigid-body "
          "force -m_liq X'' to first order",
    engines=("scipy", "shallow-water"),
    quantity=f"max |F_pendulum - F_liquid| / (m_liq w^2 A) over {FORCE_PERIODS} periods of X = {FORCE_AMPLITUDE:g} m "
             f"sin(w t), w = {FORCE_RATIO:g} omega_1 (omega_1 = pi sqrt(g h)/a), the tank of "
             f"shallow-tank-shake-table.toml at {FORCE_CELLS} cells, the pendulum undamped and both started on the "
             "first mode's steady motion",
    tolerance=force_bound(FORCE_RATIO),
    reason="both forces are -m_liq X'' plus what the sloshing adds: to first order in w/omega_1 nothing, and at "
           "most the steady part of every mode, r^2/(1 - r^2), plus the start-up of the liquid's higher modes, "
           "(8/pi^2) r sum_{j>=3 odd} j^-3 / (1 - r^2/9) (force_bound): 0.0143 at r = 0.1",
    run=_run_force, quick=False, seconds=5,
))
