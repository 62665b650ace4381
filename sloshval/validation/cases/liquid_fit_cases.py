"""Identification cases for the pendulum of a tank (`sloshval fit` on a scenario with a [tank]).

* ``fit.tank.pendulum-record``: the identification recovers known parameters from a record of the pendulum
  model itself, the tank's pendulum on the rods of ``liquid-fit-rods-decay.toml`` with theta0 and delta1
  of its own (not the fit's start; beta given, since with p = 0 it and theta0 form one combination): the
  record from the parallelogram MuJoCo rig at a 0.1 ms timestep (its connect constraint's softness
  included) in SI (x_tank [m], 0.5 mm of noise, irregular sampling), the fit on the scipy full equations
  (DOP853 at the record's times): no inverse crime. The truth must lie inside the joint 99 % confidence
  ellipsoid of the estimates.
* ``fit.liquid.two-seeds``: one liquid engine run (the free decay of ``liquid-fit-rods-decay.toml``, 200 cells)
  read by two sensors (two noise seeds, 0.5 mm on X) and identified twice: the estimates that the data
  determine (95 % half-width below the estimate) must agree within their standard errors.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from sloshval.core.options import RunOptions
from sloshval.core.resources import models_dir
from sloshval.fitting import fit
from sloshval.fitting.liquid import liquid_fit_record
from sloshval.fitting.predict import WALL_FIT
from sloshval.fitting.spec import load_fit_scenario
from sloshval.fitting.synth import synthetic_records
from sloshval.validation.cases import Case, Check, Measurement, register

#: the record's MuJoCo timestep [s]
TIMESTEP = 1e-4
#: the known values of the pendulum record (the scenario's start is theta0 0.05, beta 1, delta1 0.02); beta is
#: known to the fit: with p = 0 the wall torque beta m g L theta^(2n-1)/theta0^(2n-2) sees beta and theta0 only
#: through one combination (the case fit.b-theta0-combination), so theta0 is fitted with beta given
TRUTH = {"theta0": 0.02, "delta1": 0.03}
BETA = 1.0
#: the start of the pendulum-record fit (the scenario's values are moved off the truth)
START = {"theta0": 0.023, "delta1": 0.025}
NOISE_X = 0.0005  #: m, the sensor noise of both cases


def _decay_scenario():
    return load_fit_scenario(os.path.join(models_dir(), "scenarios", "liquid-fit-rods-decay.toml"))


def _ellipsoid_bound(p: int) -> float:
    from scipy.stats import chi2  # noqa: PLC0415  (defers scipy)

    return float(chi2.ppf(0.99, p))


def _pendulum_record(quick: bool) -> Measurement:
    t0 = time.perf_counter()
    sc, _spec = _decay_scenario()
    # the parallelogram rig's own small rod and bob inertias in the scipy model too (masses and inertias only, no
    # dynamics shared): the record's rig is that rig
    sc = sc.replace(options=RunOptions.from_mapping(dict(sc.options.as_dict(), scipy_inertia="parallelogram"),
                                                    "case"))
    p0 = sc.params
    # the truth's physical initial angle is the scenario's (phi(0) = 0.04 rad): x2 = phi/theta0
    ratio = p0.theta0 / TRUTH["theta0"]
    truth_sc = sc.replace(params=p0.replace(beta=BETA, **TRUTH), x0=tuple(np.array(sc.x0) * ratio),
                          v0=tuple(np.array(sc.v0) * ratio), t_end=44.0)
    (record,) = synthetic_records(truth_sc, {"x_tank": NOISE_X}, seeds=[3], t_end=truth_sc.t_end, dt=0.1,
                                  units="physical", engine="mujoco", timestep=TIMESTEP, jitter=0.5)
    t_record = time.perf_counter() - t0
    # the start's x2 = phi(0)/theta0 of its own theta0 (the fit keeps the physical angle while theta0 moves)
    r0 = p0.theta0 / START["theta0"]
    start_sc = sc.replace(params=p0.replace(beta=BETA, **START), t_end=truth_sc.t_end,
                          x0=tuple(np.array(sc.x0) * r0), v0=tuple(np.array(sc.v0) * r0))
    names = list(TRUTH)
    res = fit(start_sc, record, names, engine="scipy", starts=1,
              bounds={"theta0": (0.01, 0.4), "delta1": (0.0001, 0.5)})
    cov = np.array([[res.info["covariance"][a][b] for b in names] for a in names])
    dx = np.array([res.estimates[k] - TRUTH[k] for k in names])
    d2 = float(dx @ np.linalg.solve(cov, dx))
    x1max = record.meta["max_abs_x1"]
    checks = [Check("max |x1| of the record", x1max, 1.0, "the wall law acts only past the wall, x1 = 1: a record "
                    "that must determine theta0 has to reach the walls", relation=">=")]
    for k in names:
        checks.append(Check(f"{k}: identified (1 = yes)", float(res.identifiability[k] == "identified"), 1.0,
                            "a record of the model itself, past the walls, with noise 1 % of the motion: the 95 % "
                            "half-width must be within 0.2 of the estimate", relation=">="))
    checks.append(Check("chi2 of x_tank (the model fits)", res.info["goodness_of_fit"]["chi2"]["x_tank"], 2.0,
                        "the record is the model's own: its residual is noise (CHI2_MAX of the fit's verdicts)"))
    return Measurement(measured={k: res.estimates[k] for k in names}, expected=dict(TRUTH), error=d2,
                       checks=tuple(checks),
                       details={"estimates": res.estimates, "stderr": res.stderr, "intervals": res.intervals,
                                "identifiability": res.identifiability, "correlation": res.correlation,
                                "max_abs_x1": x1max, "record_s": t_record, "fit_s": res.info["wall_s"],
                                "chi2": res.info["goodness_of_fit"]["chi2"]})


#: the names of the two-seed identification (n fixed at the scenario's profile winner, 5, to keep it short)
TWO_SEED_NAMES = ("theta0", "beta", "delta1", "mu")
TWO_SEED_N = 5
SEEDS = (101, 202)


def _two_seeds(quick: bool) -> Measurement:
    t0 = time.perf_counter()
    sc, _spec = _decay_scenario()
    sc = sc.replace(params=sc.params.replace(n=TWO_SEED_N))
    rec1, tr = liquid_fit_record(sc, noise_x=NOISE_X, seed=SEEDS[0])
    rec2, _ = liquid_fit_record(sc, noise_x=NOISE_X, seed=SEEDS[1], trajectory=tr)
    t_liquid = time.perf_counter() - t0
    fits = [fit(sc, rec, list(TWO_SEED_NAMES), engine="scipy", starts=1,
                bounds=WALL_FIT["bounds"]) for rec in (rec1, rec2)]
    # compared: what the data determine (95 % half-width below the estimate itself; a null direction's
    # members have half-widths far above it and agree trivially)
    compared = [k for k in TWO_SEED_NAMES
                if all(math.isfinite(f.stderr[k]) and 1.96 * f.stderr[k] < abs(f.estimates[k]) for f in fits)]
    z = {k: abs(fits[0].estimates[k] - fits[1].estimates[k]) / math.hypot(fits[0].stderr[k], fits[1].stderr[k])
         for k in compared}
    checks = [Check("parameters the data determine (compared)", len(compared), 1, "a comparison of nothing "
                    "would pass by default: at least one estimate must be determined", relation=">=")]
    err = max(z.values()) if z else math.inf
    return Measurement(measured={k: fits[0].estimates[k] for k in compared},
                       expected={k: fits[1].estimates[k] for k in compared}, error=err, checks=tuple(checks),
                       details={"z": z, "compared": compared,
                                "estimates": [f.estimates for f in fits], "stderr": [f.stderr for f in fits],
                                "chi2": [f.info["goodness_of_fit"]["chi2"] for f in fits],
                                "fits": [f.info["fits"] for f in fits], "liquid_s": t_liquid,
                                "fit_s": [f.info["wall_s"] for f in fits]})


register(Case(
    id="fit.tank.pendulum-record", figure="eq. (2)",
    title="fit: the tank's pendulum recovered from a record of the pendulum itself (MuJoCo, SI)",
    engines=("mujoco", "scipy"),
    quantity="theta0 and delta1 of the tank's pendulum on the rods (beta given) fitted (scipy) to a noisy x_tank "
             "record of the parallelogram MuJoCo rig at 0.1 ms: Mahalanobis distance^2 of the truth from the "
             "estimates under the reported covariance; checks: the record reaches the walls, each parameter "
             "identified, chi2 <= 2",
    tolerance=_ellipsoid_bound(2),
    reason="the truth inside the joint 99 % confidence ellipsoid of the 2 estimates: chi2_2(0.99); the record's "
           "engine error (~1e-7 of the motion) is four decades under its noise",
    run=_pendulum_record, slow=True, seconds=86,
))

register(Case(
    id="fit.liquid.two-seeds", figure="cross-check",
    title="fit: one liquid record read by two sensors (two noise seeds) identifies the same pendulum",
    engines=("shallow-water", "scipy"),
    quantity="the liquid free decay of liquid-fit-rods-decay.toml with two seeds of 0.5 mm noise on X, fitted "
             "twice (theta0, beta, delta1, mu; n = 5): the largest |difference| / sqrt(stderr1^2 + stderr2^2) "
             "over the parameters the data determine",
    tolerance=3.0,
    reason="two noise seeds on one record: the difference of the estimates has the standard deviation "
           "sqrt(se1^2 + se2^2) when the standard errors are right; 3 of those is a 0.3 % false alarm per "
           "parameter (normal)",
    run=_two_seeds, slow=True, seconds=232,
))
