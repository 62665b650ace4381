"""Validation of `sloshval fit` without the inverse crime.

Every record is made by the parallelogram MuJoCo rig (its connect constraint's softness
included) at a 0.1 ms timestep, sampled irregularly, with seeded Gaussian noise, and fitted
with the scipy full equations (eqs. 8-9, given the rig's own small inertias: masses and
inertias only, no dynamics shared). At 0.1 ms the rig agrees with those equations to ~1e-7
in x (the connect's error is second order in the timestep: 2e-6 at 0.5 ms), four decades below
the noise of any record here, so what the fit finds is the noise's doing, not the engines'.

Each regime has a single-record case (one seed: the verdicts and the truth inside the
intervals) and a coverage case over ``SEEDS`` noise seeds (slow): the truth must lie inside
the 95 % interval for at least ``COVERAGE_MIN`` of them, and the mean reported standard error
must agree with the scatter of the estimates over the seeds within ``WIDTH_FACTOR``.

A single-record case compares the estimates with the truth through their joint 99 % confidence
ellipsoid; a coverage case holds the lowest coverage against its binomial bound. The verdicts,
the chosen n, whether the record reaches the walls and the widths against the scatter are named
checks (``Check``), each with its bound and the reason for it.
"""

from __future__ import annotations

import math
import multiprocessing
import time

import numpy as np

from sloshval.core.processes import process_pool
from sloshval.fitting import fit
from sloshval.fitting.synth import synthetic_records
from sloshval.fitting.verdict import BIC_STRONG, NULL_RATIO, VERDICTS, WEAK_FRACTION
from sloshval.inputs.scenario import scenario_from_dict
from sloshval.validation.cases import Case, Check, Measurement, register

#: noise seeds of a coverage case
SEEDS = 20
#: a coverage below this would happen by chance with probability < 0.5 % at a true 95 %
#: (binomial): 16 of 20 seeds (P(< 16) = 0.3 %), 2 of 4 with --quick
FALSE_ALARM = 0.005


def coverage_min(seeds: int) -> float:
    from scipy.stats import binom  # noqa: PLC0415  (defers scipy)

    k = 0
    while binom.cdf(k, seeds, 0.95) < FALSE_ALARM:
        k += 1
    return k / seeds  # P(covered <= k - 1) < FALSE_ALARM


COVERAGE_MIN = coverage_min(20)
#: the sample standard deviation of 20 estimates has a relative scatter 1/sqrt(2*19) = 16 %:
#: a factor 1.6 either way is three of those
WIDTH_FACTOR = 1.6
TIMESTEP = 1e-4  #: s: the record's MuJoCo timestep

BASE = {"beta": 1.0, "lam": 0.5, "mu": 0.5, "nu": 1.0, "n": 6, "delta1": 0.05, "delta2": 0.02, "theta0": 0.1}


def _scenario(params: dict, x, v, t_end: float, excitation=None, name="fit-case"):
    data = {"name": name, "params": {**BASE, **params}, "initial": {"x": list(x), "v": list(v)},
            "run": {"t_end": t_end, "dt_out": 0.05, "scipy_inertia": "parallelogram"}}
    if excitation:
        data["excitation"] = excitation
    return scenario_from_dict(data)


#: regime -> the record (truth, initial state, span, signals and noise, units), what is fitted,
#: where the fit starts, and the verdicts it must give
REGIMES = {
    "impacting-free-decay": dict(
        truth={}, x=(1.3, 0.0), v=(0.0, 0.0), t_end=25.0, signals={"x1": 0.02, "x2": 0.01},
        units="dimensionless", fit=("beta", "delta1", "delta2"), n_range=(5, 7),
        start={"beta": 1.5, "delta1": 0.07, "delta2": 0.03},
        verdicts={"beta": "identified", "delta1": "identified", "n": "identified"},
        covered=("beta", "delta1", "delta2"),
        title="impacting free decay: beta, n and delta1 identified",
        figure="eqs. (1)-(3), (8)-(9)"),
    "forced-sawtooth": dict(
        truth={"nu": 0.5}, x=(0.0, 0.0), v=(0.1, 0.0), t_end=30.0, signals={"x1": 0.02, "x2": 0.02},
        excitation={"kind": "sawtooth", "axis": "x", "p0": 0.35, "a": 3.5},
        units="dimensionless", fit=("beta", "delta1", "delta2"), n_range=None,
        start={"beta": 1.5, "delta1": 0.07, "delta2": 0.03},
        verdicts={"beta": "identified", "delta1": "identified"}, covered=("beta", "delta1", "delta2"),
        title="lateral saw-tooth forcing (p0 = 0.35, a = 3.5 near the first mode): beta and delta1 identified",
        figure="eqs. (8)-(9), saw-tooth forcing"),
    "non-impacting": dict(
        truth={"delta2": 0.05}, x=(0.3, 0.0), v=(0.0, 0.0), t_end=40.0, signals={"x1": 0.005, "x2": 0.005},
        units="dimensionless", fit=("beta", "delta2"), n_range=(5, 7),
        start={"beta": 1.5, "delta2": 0.07},
        verdicts={"beta": "not identifiable", "n": "not identifiable", "delta2": "identified"},
        covered=("delta2",),
        title="a record that never reaches the walls: beta and n not identifiable, delta2 identified",
        figure="eqs. (8)-(9)"),
    # a pluck test: the tank pulled aside by phi = 0.15 rad (150 mm at L = 1 m) with the liquid at rest
    # (theta = 0) and released; a laser displacement sensor with 0.5 mm white noise (conservative for a
    # triangulation sensor spanning the +-150 mm travel), 44 Hz, 6.8 s. Released from the pendulum side
    # instead (x = (1.3, 0), the tank at rest) the rod damping c dissipates 4 % of the energy over the
    # record (d the rest), c and d correlate at -0.97 and c's expected 95 % half-width is 31 % of it
    # (weakly identified; a longer record does not help: 26 % at t_bar 90, the motion has decayed).
    # Plucked, c dissipates 14 %, the correlation is -0.90 and the half-width 3.7 % (docs/fit.md)
    "physical-x-tank": dict(
        truth={}, x=(0.0, 1.5), v=(0.0, 0.0), t_end=30.0, signals={"x_tank": 5e-4},
        units="physical", fit=("b", "c", "d"), n_range=(5, 7),
        start={"b": 1.4, "c": 0.12, "d": 0.3},
        verdicts={"b": "identified", "c": "identified", "d": "identified", "n": "identified"},
        covered=("b", "c", "d"),
        title="physical units, only x_tank = L sin(phi) of a pluck test observed (tank released from "
              "phi = 0.15 rad): c, d and the wall law (b, n) recovered",
        figure="eqs. (2)-(3), (8)-(9)"),
}


def _truth_scenario(reg: dict):
    return _scenario(reg["truth"], reg["x"], reg["v"], reg["t_end"], reg.get("excitation"))


def _start_scenario(reg: dict, truth_sc):
    start = reg["start"]
    if reg["units"] == "physical":
        phys = truth_sc.physical.replace(**start)
        return truth_sc.replace(params=phys.to_dimensionless())
    return truth_sc.replace(params=truth_sc.params.replace(**start))


def _truth_values(reg: dict, truth_sc) -> dict:
    src = truth_sc.physical if reg["units"] == "physical" else truth_sc.params
    return {name: float(getattr(src, name)) for name in reg["fit"]}


def _records(reg: dict, seeds):
    truth_sc = _truth_scenario(reg)
    return truth_sc, synthetic_records(truth_sc, reg["signals"], seeds=seeds, t_end=reg["t_end"], dt=0.1,
                                       units=reg["units"], engine="mujoco", timestep=TIMESTEP, jitter=0.5)


def _fit(reg: dict, truth_sc, record, profile: bool):
    names = list(reg["fit"]) + (["n"] if profile and reg["n_range"] else [])
    return fit(_start_scenario(reg, truth_sc), record, names, engine="scipy",
               n_range=reg["n_range"] if profile and reg["n_range"] else None, starts=1, seed=0)


#: a verdict as a number for a Check: its index in VERDICTS (0 identified, 1 weakly identified,
#: 2 not identifiable)
def _verdict_code(verdict) -> float:
    return float(VERDICTS.index(verdict)) if verdict in VERDICTS else math.nan


def _verdict_check(name: str, got, want: str, why: str, share=None):
    """A Check that ``name``'s verdict is ``want``: the verdict's code (``_verdict_code``) against want's, or,
    over seeds (``share`` given), the share of seeds with that verdict against 1."""

    if name == "n":
        rule = (f"n is identified when its BIC margin over the next n exceeds {BIC_STRONG:g} (Kass and Raftery: very "
                f"strong), not identifiable below 2")
    else:
        rule = (f"identified when the 95 % half-width is <= {WEAK_FRACTION:g} of the estimate, not identifiable when "
                f"it exceeds the estimate or the parameter is part of a null singular direction")
    if share is not None:
        return Check(f"share of seeds with verdict {name} = {want!r}", share, 1.0, f"{why}; {rule}", relation=">=")
    code = _verdict_code(want)
    return Check(f"verdict {name} (0 identified, 1 weakly identified, 2 not identifiable)",
                 _verdict_code(got), code, f"{why}; {rule}", relation="<=" if code == 0 else ">=")


def _why_verdict(reg: dict, name: str, want: str) -> str:
    if want == "not identifiable":
        return "the record never reaches the walls, so the wall law does not act and the data cannot determine it"
    return f"the regime's record must determine {name} (issue's item 5: {reg['title']})"


#: chi2_p(0.99), the joint 99 % ellipsoid of p correlated estimates
def _ellipsoid_bound(p: int) -> float:
    from scipy.stats import chi2  # noqa: PLC0415  (defers scipy)

    return float(chi2.ppf(0.99, p))


def _single(regime: str):
    reg = REGIMES[regime]

    def run(quick: bool) -> Measurement:
        t0 = time.perf_counter()
        truth_sc, (record,) = _records(reg, [0])
        t_record = time.perf_counter() - t0
        res = _fit(reg, truth_sc, record, profile=True)
        truth = _truth_values(reg, truth_sc)
        # one record, several correlated estimates: the comparison is the joint one, the truth inside the
        # 99 % confidence ellipsoid (x_hat - x)^T Cov^-1 (x_hat - x) <= chi2_p(0.99); the single 95 %
        # intervals of p parameters would raise a false alarm on 1 - 0.95^p of the seeds (14 % for 3)
        # and are what the coverage case checks over many seeds
        cov = np.array([[res.info["covariance"][a][b] for b in reg["covered"]] for a in reg["covered"]])
        dx = np.array([res.estimates[k] - truth[k] for k in reg["covered"]])
        d2 = float(dx @ np.linalg.solve(cov, dx))
        checks = [_verdict_check(k, res.identifiability.get(k), want, _why_verdict(reg, k, want))
                  for k, want in reg["verdicts"].items()]
        if reg["n_range"]:
            if reg["verdicts"].get("n") == "not identifiable":
                pass  # the BIC cannot choose: which n comes out is noise (the verdict check above)
            else:
                checks.append(Check(f"|chosen n - true n| (n profiled over {reg['n_range'][0]}..{reg['n_range'][1]} "
                                    f"by BIC)", abs(res.n - truth_sc.params.n), 0,
                                    "n is an integer: the profile must choose the record's own exponent"))
        want_walls = reg["verdicts"].get("beta", reg["verdicts"].get("b")) != "not identifiable"
        x1max = record.meta["max_abs_x1"]
        if want_walls:
            checks.append(Check("max |x1| of the record", x1max, 1.0, "the wall law acts only past the wall, "
                                "x1 = 1: a record that must determine it has to reach the walls", relation=">="))
        else:
            checks.append(Check("max |x1| of the record", x1max, 1.0, "the regime is a record that never reaches "
                                "the walls (x1 = 1)", relation="<"))
        inside = {k: bool(res.intervals[k][0] <= truth[k] <= res.intervals[k][1]) for k in reg["covered"]}
        details = {"truth": truth, "estimates": res.estimates, "intervals": res.intervals, "stderr": res.stderr,
                   "identifiability": res.identifiability, "reasons": res.reasons, "n": res.n,
                   "n_profile": [{k: e[k] for k in ("n", "bic", "delta_bic")} for e in res.n_profile],
                   "correlation": res.correlation, "singular_values": res.singular_values,
                   "mahalanobis_d2": d2, "record_s": t_record, "fit_s": res.info["wall_s"],
                   "engine_runs": res.info["engine_runs"], "residual_rms": res.residual_rms, "noise": res.noise,
                   "inside_95": inside}
        return Measurement(measured={k: res.estimates[k] for k in reg["covered"]},
                           expected={k: truth[k] for k in reg["covered"]}, error=d2, checks=tuple(checks),
                           details=details, trajectories={"mujoco-record": res.trajectory})
    return run


def _seed_fit(args):
    """One seed's fit of a coverage case (a process of its own when ``jobs`` > 1): the numbers only."""
    regime, truth_sc, rec = args
    reg = REGIMES[regime]
    res = _fit(reg, truth_sc, rec, profile=False)
    return {"estimates": {k: res.estimates[k] for k in reg["covered"]},
            "stderr": {k: res.stderr[k] for k in reg["covered"]},
            "intervals": {k: list(res.intervals[k]) for k in reg["covered"]},
            "identifiability": dict(res.identifiability), "engine_runs": res.info["engine_runs"],
            "wall_s": res.info["wall_s"]}


def coverage_measurement(regime: str, jobs: int = 1) -> Measurement:
    """The coverage case of ``regime`` over ``SEEDS`` noise seeds, its fits in ``jobs`` processes (the
    registered case uses 1: `validate` already runs cases side by side)."""

    reg = REGIMES[regime]
    seeds = list(range(SEEDS))
    t0 = time.perf_counter()
    truth_sc, records = _records(reg, seeds)
    t_record = time.perf_counter() - t0
    truth = _truth_values(reg, truth_sc)
    t1 = time.perf_counter()
    tasks = [(regime, truth_sc, rec) for rec in records]
    if jobs > 1:

        with process_pool(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            fits = list(pool.map(_seed_fit, tasks))
    else:
        fits = [_seed_fit(task) for task in tasks]
    t_fit = time.perf_counter() - t1
    checks, summary, coverage = [], {}, {}
    for k in reg["covered"]:
        est = [f["estimates"][k] for f in fits]
        se = [f["stderr"][k] for f in fits]
        inside = [f["intervals"][k][0] <= truth[k] <= f["intervals"][k][1] for f in fits]
        coverage[k] = float(np.mean(inside))
        scatter = float(np.std(est, ddof=1))
        mean_se = float(np.mean(se))
        ratio = mean_se / scatter if scatter > 0 else math.inf
        summary[k] = {"truth": truth[k], "mean_estimate": float(np.mean(est)), "scatter": scatter,
                      "mean_stderr": mean_se, "stderr_over_scatter": ratio, "coverage": coverage[k],
                      "estimates": est, "intervals": [f["intervals"][k] for f in fits]}
        checks.append(Check(f"{k}: coverage of the 95 % intervals over {len(seeds)} seeds", coverage[k],
                            COVERAGE_MIN, f"binomial: a true 95 % interval covers fewer than {COVERAGE_MIN:g} of "
                                          f"{len(seeds)} seeds with probability < {FALSE_ALARM:g}",
                            relation=">="))
        checks.append(Check(f"{k}: mean stderr / scatter of the estimates (upper)", ratio, WIDTH_FACTOR,
                            _WIDTH_REASON))
        checks.append(Check(f"{k}: mean stderr / scatter of the estimates (lower)", ratio, 1 / WIDTH_FACTOR,
                            _WIDTH_REASON, relation=">="))
    for k, want in reg["verdicts"].items():
        if k == "n":
            continue  # n is fixed in the coverage fits (profiled in the single-record case)
        share = float(np.mean([f["identifiability"][k] == want for f in fits]))
        checks.append(_verdict_check(k, None, want, _why_verdict(reg, k, want), share=share))
    worst = min(coverage.values())
    details = {"seeds": len(seeds), "summary": summary, "record_s": t_record, "fit_s": t_fit, "jobs": jobs,
               "engine_runs": sum(f["engine_runs"] for f in fits), "fit_s_each": [f["wall_s"] for f in fits],
               "verdicts": [f["identifiability"] for f in fits]}
    return Measurement(measured=coverage, expected=0.95, error=0.95 - worst, checks=tuple(checks), details=details)


def _coverage(regime: str):
    def run(quick: bool) -> Measurement:
        # no shorter form: a coverage over fewer seeds cannot be held to the 20-seed bounds; the
        # short case of a regime is its single-record case
        return coverage_measurement(regime)
    return run


_WIDTH_REASON = (f"the sample standard deviation of {SEEDS} estimates has a relative scatter 1/sqrt(2 ({SEEDS} - 1)) "
                 f"= {1 / math.sqrt(2 * (SEEDS - 1)):.0%}: a factor {WIDTH_FACTOR} either way is three of those")
_SINGLE_REASON = ("one record's estimates are correlated: the truth must lie inside their joint 99 % confidence "
                  "ellipsoid, (x_hat - x)^T Cov^-1 (x_hat - x) <= chi2_p(0.99) (p the compared parameters); the "
                  "single 95 % intervals are held over many seeds by the coverage case. The record's engine error "
                  "(~1e-7) is four decades under its noise")
_COVERAGE_REASON = (f"the error is 0.95 minus the lowest coverage of the 95 % intervals over {SEEDS} seeds: a true "
                    f"95 % interval covers fewer than {COVERAGE_MIN:g} of them with probability < {FALSE_ALARM:g} "
                    f"(binomial), so the tolerance is 0.95 - {COVERAGE_MIN:g}")


for _regime, _reg in REGIMES.items():
    _p = len(_reg["covered"])
    register(Case(
        id=f"fit.{_regime}", figure=_reg["figure"], title=f"fit: {_reg['title']}",
        engines=("mujoco", "scipy"),
        quantity=f"the scipy full model fitted to one noisy record of the parallelogram MuJoCo rig (0.1 ms, irregular "
                 f"sampling): Mahalanobis distance^2 of the true ({', '.join(_reg['covered'])}) from the estimates "
                 f"under the reported covariance; checks: the verdicts"
                 + (", n chosen by BIC" if _reg["n_range"] and _reg["verdicts"].get("n") != "not identifiable"
                    else "") + ", whether the record reaches the walls",
        tolerance=_ellipsoid_bound(_p), reason=f"{_SINGLE_REASON}; here p = {_p}: chi2_{_p}(0.99)",
        run=_single(_regime), slow=True, extended=True,
    ))
    register(Case(
        id=f"fit.{_regime}.coverage", figure=_reg["figure"], title=f"fit coverage over {SEEDS} seeds: {_reg['title']}",
        engines=("mujoco", "scipy"),
        quantity=f"0.95 minus the lowest coverage of the 95 % intervals of ({', '.join(_reg['covered'])}) over {SEEDS} "
                 f"noise seeds of one MuJoCo record (n fixed); checks: each coverage, mean stderr against the scatter "
                 f"of the estimates, the verdicts on every seed",
        tolerance=round(0.95 - COVERAGE_MIN, 12), reason=_COVERAGE_REASON, run=_coverage(_regime), slow=True,
        extended=True,
    ))


def _combination(quick: bool) -> Measurement:
    # with p = 0 the wall force b (theta/theta0)^(2n-1) depends on b and theta0 only through
    # b/theta0^(2n-1): asked for both, the fit must say so and give that combination

    t0 = time.perf_counter()
    truth_sc = _scenario({}, (1.3, 0.0), (0.0, 0.0), 20.0)
    (record,) = synthetic_records(truth_sc, {"theta": 0.002, "x_tank": 0.001}, seeds=[5], t_end=20.0, dt=0.1,
                                  units="physical", engine="mujoco", timestep=TIMESTEP, jitter=0.5)
    P = truth_sc.physical
    # the start's theta0 is off, its initial angle theta(0) = 0.13 rad is the record's (a physical
    # fit keeps theta(0) while theta0 moves): x1(0) = 0.13/0.11
    ratio = P.theta0 / 0.11
    start = truth_sc.replace(params=P.replace(b=1.3 * P.b, theta0=0.11).to_dimensionless(),
                             x0=tuple(np.array(truth_sc.x0) * ratio), v0=tuple(np.array(truth_sc.v0) * ratio))
    res = fit(start, record, ["b", "theta0"], engine="scipy", starts=1, growing=False)
    why = "with p = 0 the wall force depends on b and theta0 only through b/theta0^(2n-1)"
    checks = [_verdict_check(k, res.identifiability[k], "not identifiable", why) for k in ("b", "theta0")]
    corr = res.correlation["b"]["theta0"]
    checks.append(Check("|correlation(b, theta0)|", abs(corr), 0.999, f"{why}: one combination, so the two "
                        f"estimates move together", relation=">"))
    sv = res.singular_values
    checks.append(Check("smallest / largest singular value of the scaled Jacobian", sv[-1] / sv[0], NULL_RATIO,
                        f"{why}: a null direction; NULL_RATIO is where a direction is within a factor 10 of the "
                        f"finite-difference noise of the Jacobian", relation="<"))
    combos = res.info["combinations"]
    combo = next(iter(combos.values())) if combos else None
    true = P.b / P.theta0 ** (2 * P.n - 1)
    err, measured = math.nan, None
    if combo is not None:
        checks.append(Check("|measured exponent of theta0 + (2n - 1)| / (2n - 1)",
                            abs(combo["exponent_measured"] + (2 * P.n - 1)) / (2 * P.n - 1), 0.01,
                            "the exponent is read off a forward-difference Jacobian (relative error ~1e-3); 1 % is "
                            "ten of those"))
        measured = combo["estimate"]
        # distance of the truth from the estimate in standard errors of ln(combination) (its interval is
        # symmetric in ln): the z-score of the truth
        sd = combo["stderr"] / measured
        err = abs(math.log(measured) - math.log(true)) / sd if sd > 0 else math.inf
    return Measurement(measured=measured, expected=true, error=err, checks=tuple(checks),
                       details={"truth": {"b": P.b, "theta0": P.theta0, "b/theta0^11": true},
                                "estimates": res.estimates, "intervals": res.intervals,
                                "identifiability": res.identifiability, "correlation": corr,
                                "combinations": combos, "singular_values": sv,
                                "wall_s": time.perf_counter() - t0})


register(Case(
    id="fit.b-theta0-combination", figure="eq. (2)",
    title="fit: with p = 0, b and theta0 are seen only through b/theta0^(2n-1)",
    engines=("mujoco", "scipy"),
    quantity="fitting b and theta0 (physical units, theta and x_tank of a MuJoCo record): distance of the true "
             "b/theta0^11 from the reported combination in standard errors (ln scale); checks: "
             "both not identifiable, |correlation| > 0.999, a null singular direction, the combination's exponent "
             "-(2n - 1)",
    tolerance=1.96, reason="<= 1.96, the normal 97.5 % quantile: the true combination lies inside a 95 % interval "
                           "(the reported one uses t at N - p ~ 400 degrees of freedom, 1.966, a hair wider); the "
                           "record's engine error, ~1e-7, is four decades under its noise",
    run=_combination, quick=True,
))
