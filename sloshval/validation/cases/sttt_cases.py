"""Validation cases of the free analytic side: Figs. 4, 6, 7, 8, 9 and the stability claims.

Engines: ``analytic`` (closed forms), ``eigh`` (scipy.linalg.eigh), ``sttt`` (the series),
``exact`` (periodic orbits by shooting), ``scipy-eq14``/``scipy`` (reference rollouts) and
``mujoco``/``mujoco-tree`` (the MJCF rigs, imported lazily; a case says ``skipped`` when the
MuJoCo engine cannot be imported).

Claim intervals were written from the paper's wording before anything was measured:
"x2 ~ 0.2" is 0.2 to one significant digit, [0.15, 0.25]; "almost straight" is a slope
x2hat/x1hat that varies by at most 10 %, "slope not constant" one that varies by more;
"good agreement" of two time histories is a largest difference of at most 10 % of the
amplitude, "relatively poor" one of more than 10 %.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sloshval.core.errors import EngineError
from sloshval.engines.scipy import simulate_scipy
from sloshval.model.equations import Eq14, matrix_B
from sloshval.model.modes import eigh_check, linear_modes
from sloshval.model.params import DimensionlessParams
from sloshval.theory.orbits.periodic import amplitude_fold, backbone, free_orbit
from sloshval.theory.sttt.free import component_first_order, free_sttt
from sloshval.validation.cases import CLAIM_RULE, Case, Check, Claim, Measurement, claim_tolerance, register
from sloshval.validation.cases import mujoco_simulate as _mujoco

FIG4 = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5)
FIG6 = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=1.0)
FIG7 = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=0.5, n=6)  # also Figs. 8 and 9
THETA0_FULL = 0.02  #: wall angle of the geometric rollouts: eq. (14) holds to O(theta0^2) = 4e-4


# ---------------------------------------------------------------- Fig. 4
NU_GRID = np.linspace(0.05, 3.0, 60)


def _fig4_formula(quick: bool) -> Measurement:
    w1, w2, e1, e2 = [], [], [], []
    for nu in NU_GRID:
        p = FIG4.replace(nu=float(nu))
        m, e = linear_modes(p), eigh_check(p)
        w1.append(m.omega1)
        w2.append(m.omega2)
        e1.append(e.omega1)
        e2.append(e.omega2)
    w = np.array([w1, w2])
    e = np.array([e1, e2])
    err = float(np.max(np.abs(w - e) / e))
    # eq. (22): omega1 < nu < omega2; the largest of omega1 - nu and nu - omega2 over the grid is negative
    eq22 = Check("eq. (22) omega1 < nu < omega2: max(omega1 - nu, nu - omega2)",
                 float(np.max(np.maximum(w[0] - NU_GRID, NU_GRID - w[1]))), 0.0,
                 "eq. (22) is strict for mu > 0 (here 0.5): the in-phase frequency lies below nu, the "
                 "out-of-phase one above it", relation="<")
    return Measurement(measured=w.tolist(), expected=e.tolist(), error=err, checks=(eq22,),
                       details={"nu": NU_GRID.tolist()},
                       curves={"omega1": (NU_GRID, w[0]), "omega2": (NU_GRID, w[1]), "nu": (NU_GRID, NU_GRID)},
                       axes=("nu = omega_L/omega_l", "linear frequency (per unit t_bar)"))


register(Case(
    id="fig4.linear-frequencies", figure="Fig. 4",
    title="linear natural frequencies against nu (mu = 0.5): corrected eq. (20) against eigh(K, B)",
    engines=("analytic", "eigh"),
    quantity="max relative difference of omega1, omega2 over nu in [0.05, 3] (60 values)",
    tolerance=1e-10,
    reason="two evaluations of the roots of the same quadratic: rounding (1e-15) amplified by the "
           "conditioning of B; 1e-10 leaves five decades and still catches the printed plus sign (omega1 = omega2)",
    run=_fig4_formula, quick=True, seconds=0.1,
))


def _fig4_mujoco(quick: bool) -> Measurement:
    sim, why = _mujoco()
    if sim is None:
        return Measurement(skipped=why)
    nus = [0.5, 1.0] if quick else [0.5, 1.0, 2.0]
    measured, expected, rows = [], [], []
    for nu in nus:
        p = FIG4.replace(nu=nu, theta0=THETA0_FULL)
        m = linear_modes(p)
        for branch in ("in", "out"):
            w = m.omega(branch)
            T = 2 * math.pi / w
            # start in the linear mode shape at x = 0: amplitude 0.01 keeps the wall (x1^11 ~ 1e-22)
            # and the geometric terms ((0.01 theta0)^2 ~ 4e-8) out of the frequency
            v0 = 0.01 * w * np.array([1.0, m.ratio(branch)])
            tr = sim(p, [0.0, 0.0], v0, 20 * T, T / 200, rig="tree")
            Tm = tr.period(component=0)
            measured.append(2 * math.pi / Tm)
            expected.append(w)
            rows.append({"nu": nu, "branch": branch, "omega_mujoco": 2 * math.pi / Tm, "omega_eq20": w})
    err = float(np.max(np.abs(np.array(measured) - expected) / np.array(expected)))
    return Measurement(measured=measured, expected=expected, error=err, details={"runs": rows})


register(Case(
    id="fig4.mujoco-linear-frequencies", figure="Fig. 4",
    title="linear frequencies measured in MuJoCo small-amplitude rollouts against eq. (20)",
    engines=("mujoco-tree", "analytic"),
    quantity="relative difference of 2 pi / (mean spacing of upward zero crossings of x1 over 20 periods, "
             "Hermite-interpolated at 200 samples per period) from omega_i",
    tolerance=1e-4,
    reason="zero crossings located by cubic Hermite interpolation at 200 samples per period are exact to "
           "~(2 pi/200)^4 ~ 1e-6 of a period; the rig's small rod and bob inertias and RK4 at the default "
           "timestep shift the frequency by less than ~1e-5; 1e-4 is the resolution claimed for the method",
    run=_fig4_mujoco, quick=False, seconds=14,
))


# ---------------------------------------------------------------- Fig. 6
def _fig6(quick: bool) -> Measurement:
    worst, lin_dev, curves = 0.0, 0.0, {}
    for n in (2, 6):
        p = FIG6.replace(n=n)
        m = linear_modes(p)
        for branch in ("in", "out"):
            w2 = m.omega(branch) ** 2
            hi = p.nu**2 if branch == "in" else 40.0
            W = w2 + (hi - w2) * np.geomspace(1e-8, 0.999, 80)
            A = []
            for Wk in W:
                s = free_sttt(p, branch, Omega0=math.sqrt(Wk), order=1)
                c = component_first_order(p, Wk)
                worst = max(worst, abs(s.A0[0] - c["A01"]) / abs(c["A01"]), abs(s.A0[1] - c["A02"]) / abs(c["A02"]))
                A.append(s.A0)
            A = np.array(A)
            curves[f"n{n}.{branch}"] = (A[:, 0], A[:, 1])
            # near omega_i the curve is the linear normal mode's straight line (text after eq. 51)
            lin_dev = max(lin_dev, abs(A[0, 1] / A[0, 0] / m.ratio(branch) - 1))
    slope = Check("slope A02/A01 at 1e-8 detuning against h2/h1 (relative)", lin_dev, 1e-6,
                  "near omega_i the curve is the linear normal mode's straight line (text after eq. 51): the "
                  "slope differs from h2/h1 by O(detuning) = 1e-8 relative; 1e-6 leaves margin")
    return Measurement(measured=worst, expected=0.0, error=worst, checks=(slope,),
                       details={"vector_vs_component_rel": worst, "near_linear_slope_rel_dev": lin_dev},
                       curves=curves, axes=("A01 (pendulum, paper coordinates)", "A02 (rod, paper coordinates)"))


register(Case(
    id="fig6.nonlinear-eigenvectors", figure="Fig. 6",
    title="nonlinear eigenvectors A0(Omega0) of eq. (36), n = 2 and 6, both branches",
    engines=("sttt", "analytic"),
    quantity="max relative difference of the vector-form A0 against eqs. (47)-(48); checked: the slope "
             "A02/A01 at Omega0^2 - omega_i^2 = 1e-8 (width) against the linear mode h2/h1",
    tolerance=1e-6,
    reason="the two forms are the same algebra; near omega_i (Omega0^2 - omega_i^2 down to 1e-8) both divide by "
           "the detuning, which amplifies rounding (1e-16) to ~1e-8 (measured 1.3e-8); 1e-6 leaves margin",
    run=_fig6, quick=True, seconds=0.1,
))


# ---------------------------------------------------------------- Fig. 7
def _amplitude_curves(branch, x1_values):
    p = FIG7
    st, ex = [], []
    for A in x1_values:
        st.append(free_sttt(p, branch, amplitude=float(A), order=1).amplitude[1])
        ex.append(free_orbit(p, branch, amplitude=float(A), stability=False).amplitude[1])
    return np.array(st), np.array(ex)


def _fig7_tank_at_unit_pendulum(quick: bool) -> Measurement:
    s = free_sttt(FIG7, "out", amplitude=1.0, order=1)
    o = free_orbit(FIG7, "out", amplitude=1.0, stability=False)
    vals = {"sttt": abs(float(s.amplitude[1])), "exact": abs(float(o.amplitude[1]))}
    return Measurement(measured=vals["sttt"], expected=vals["exact"], error=abs(vals["sttt"] - vals["exact"]),
                       claim_values=vals,
                       details={"sttt_order1_amplitude": s.amplitude.tolist(), "exact_amplitude": o.amplitude.tolist()})


FIG7_TANK_CLAIM = Claim(text="for the out-of-phase mode, when the pendulum amplitude is x1hat ~ 1, the tank amplitude "
                              "is relatively small, at x2hat ~ 0.2", lo=0.15, hi=0.25,
                         wording="'~ 0.2': 0.2 to one significant digit", unit=0.1)
register(Case(
    id="fig7.out-of-phase-tank-amplitude", figure="Fig. 7",
    title="out-of-phase mode: tank amplitude when the pendulum amplitude is 1",
    engines=("sttt", "exact"),
    quantity="|x2hat| at x1hat = 1 on the out-of-phase branch (first-order STTT, eqs. 42-43 at tau = 1) "
             "and |x2(T/4)| of the exact orbit with x1(T/4) = 1",
    tolerance=claim_tolerance(FIG7_TANK_CLAIM),
    reason=f"{CLAIM_RULE}: '~ 0.2' is stated to 0.1",
    claim=FIG7_TANK_CLAIM,
    run=_fig7_tank_at_unit_pendulum, quick=True, seconds=1.2,
))


#: the Fig. 7 amplitude relationship
_FIG7_AXES = ("pendulum amplitude x1hat (x1 = theta/theta0)", "tank amplitude x2hat (x2 = phi/theta0)")


def _slope_variation(x1, x2):
    r = x2 / x1
    return float((r.max() - r.min()) / abs(r).mean())


def _fig7_straight(quick: bool) -> Measurement:
    x1 = np.linspace(0.1, 1.5, 8 if quick else 15)
    st, ex = _amplitude_curves("out", x1)
    vals = {"sttt": _slope_variation(x1, st), "exact": _slope_variation(x1, ex)}
    return Measurement(measured=vals["sttt"], expected=vals["exact"], error=abs(vals["sttt"] - vals["exact"]),
                       claim_values=vals, curves={"sttt": (x1, st), "exact": (x1, ex)}, axes=_FIG7_AXES)


FIG7_STRAIGHT_CLAIM = Claim(text="for the out-of-phase mode the relationship is represented by an almost straight line "
                                  "for both small and large amplitudes", lo=0.0, hi=0.10,
                             wording="'almost straight': the slope varies by at most 10 %", unit=0.1)
register(Case(
    id="fig7.out-of-phase-straight", figure="Fig. 7",
    title="out-of-phase amplitude relationship is an almost straight line",
    engines=("sttt", "exact"),
    quantity="spread (max - min)/|mean| of the slope x2hat/x1hat for x1hat in [0.1, 1.5]",
    tolerance=claim_tolerance(FIG7_STRAIGHT_CLAIM),
    reason=f"{CLAIM_RULE}: the threshold, a 10 % spread, is stated to 0.1",
    claim=FIG7_STRAIGHT_CLAIM,
    run=_fig7_straight, quick=False, seconds=15,
))


def _fig7_in_phase(quick: bool) -> Measurement:
    # the exact in-phase family reaches x1(T/4) ~ 0.73 at a fold; stay below it
    x1 = np.linspace(0.1, 0.7, 6 if quick else 13)
    st, ex = _amplitude_curves("in", x1)
    vals = {"sttt": _slope_variation(x1, st), "exact": _slope_variation(x1, ex)}
    return Measurement(measured=vals["sttt"], expected=vals["exact"], error=abs(vals["sttt"] - vals["exact"]),
                       claim_values=vals, curves={"sttt": (x1, st), "exact": (x1, ex)}, axes=_FIG7_AXES,
                       details={"x1hat": x1.tolist(), "x2hat_sttt": st.tolist(), "x2_exact": ex.tolist()})


FIG7_IN_PHASE_CLAIM = Claim(text="in the in-phase mode the curve slope is not constant in the non-linear region",
                             lo=0.10, hi=math.inf, unit=0.1,
                             wording="'not constant': the slope varies by more than 10 % (the complement of "
                                     "'almost straight')")
register(Case(
    id="fig7.in-phase-slope", figure="Fig. 7",
    title="in-phase: tank amplitude large against the pendulum's, slope not constant in the nonlinear region",
    engines=("sttt", "exact"),
    quantity="spread (max - min)/|mean| of the slope x2hat/x1hat for x1hat in [0.1, 0.7] (below the fold of "
             "the exact in-phase family)",
    tolerance=claim_tolerance(FIG7_IN_PHASE_CLAIM),
    reason=f"{CLAIM_RULE}: the threshold, a 10 % spread, is stated to 0.1",
    claim=FIG7_IN_PHASE_CLAIM,
    run=_fig7_in_phase, quick=False, seconds=10,
))


# ---------------------------------------------------------------- Figs. 8 and 9
def _normalised_error(a, b):
    """max over components of max |a - b| / max |b| (b the reference)."""
    return float(np.max(np.max(np.abs(a.x - b.x), axis=0) / np.max(np.abs(b.x), axis=0)))


def _orbit_row(o) -> dict:
    B = matrix_B(o.params)
    return {"x_T4": o.amplitude.tolist(), "period": o.period, "energy": 0.5 * float(o.v0 @ B @ o.v0),
            "v0": o.v0.tolist(), "floquet_max_modulus": o.max_modulus, "stable": o.stable}


def _reference_orbit(p, branch: str, s):
    """The exact orbit a first-order STTT solution ``s`` is compared with, and why.

    The orbit of the family continued from the linear mode with x1(T/4) = x1hat, if x1hat is
    below that family's first fold of x1(T/4); otherwise the orbit of that family with the
    STTT's energy. Measured at the Fig. 7-9 parameters: the in-phase family folds at
    x1(T/4) = 0.728 (x2 = 1.82, E = 1.79); Fig. 8(b)'s x1hat = 1.067 lies above it, and the
    orbit shooting finds there (x2 = 3.46, E = 6.44, |m| = 1.98) is reached from the linear
    mode only past the fold, through orbits with x1(T/4) x2(T/4) < 0 and extra zero crossings
    of x1 (periods near 3 out-of-phase periods): at five times the STTT's energy (1.20) it is
    not the orbit the series describes. Along the family the energy grows monotonically
    through the fold, so the energy picks one orbit of it. The out-of-phase backbone has no
    fold (Fig. 7: almost straight), so the amplitude match is kept there.
    """
    B = matrix_B(p)
    v = s.dX(0.0) / s.a
    energy = 0.5 * float(v @ B @ v)
    x1hat = float(s.amplitude[0])
    info = {"sttt_order1": {"x_T4": s.amplitude.tolist(), "period": s.period, "energy": energy}}
    fold = amplitude_fold(p, branch) if branch == "in" else None
    if fold is not None:
        info["family_fold"] = _orbit_row(fold)
    if fold is None or x1hat <= fold.amplitude[0]:
        o = free_orbit(p, branch, amplitude=x1hat)
        info["choice"] = "amplitude: the linear-mode family's orbit with x1(T/4) = x1hat (below any fold)"
        return o, info
    far = free_orbit(p, branch, amplitude=x1hat)
    info["amplitude_matched_orbit_not_used"] = {
        **_orbit_row(far), "why": f"x1hat = {x1hat:.4g} is above the linear-mode family's fold at x1(T/4) = "
                                  f"{fold.amplitude[0]:.4g}: this orbit lies on the branch far past the fold"}
    o = free_orbit(p, branch, energy=energy)
    info["choice"] = ("energy: the linear-mode family's orbit with the STTT's energy (x1hat lies above the "
                      "family's fold of x1(T/4))")
    try:
        per = free_orbit(p, branch, period=s.period, guess=np.array([*o.v0, o.a]))
        info["period_matched_orbit"] = _orbit_row(per)
    except EngineError as exc:  # reported: the STTT period may not be a period of the family
        info["period_matched_orbit"] = f"none found from the energy-matched orbit: {type(exc).__name__}: {exc}"
    return o, info


def _time_history_case(branch: str, detuning: float, claim_good: bool | None):
    def run(quick: bool) -> Measurement:
        p = FIG7
        s = free_sttt(p, branch, detuning=detuning, order=1)
        if not s.valid:  # the series the case compares does not exist here: a failed case, with the cause
            raise EngineError(f"first-order STTT at Omega0^2 - omega_i^2 = {detuning!r}: {s.reason}")
        o, reference = _reference_orbit(p, branch, s)
        T = o.period
        dt = T / 400
        ex = o.trajectory(T, dt)
        # The paper's analytic solution of Figs. 8-9 is eqs. (42)-(43), X0 + X1, with the period from
        # eq. (44): a^2 = h0 (1 + gamma1). gamma1 exists even where the full second-order amplitudes
        # diverge (Fig. 8(b)); the pure first order (a^2 = h0) and the full second order are reported too.
        s2 = free_sttt(p, branch, detuning=detuning, order=2)
        g1 = s2.gamma1
        if not (math.isfinite(g1) and 1.0 + g1 > 0.0):
            raise EngineError(f"eq. (44): a^2 = h0 (1 + gamma1) is not positive (gamma1 = {g1!r})")
        a_paper = math.sqrt(s.h0 * (1.0 + g1))
        paper = dataclasses.replace(s, a=a_paper, period=4.0 * a_paper, gamma1=g1)
        st = paper.trajectory(T, dt)
        st1 = s.trajectory(T, dt)
        order_errors = {"order1 (a^2 = h0)": _normalised_error(st1, ex)}
        if s2.valid:
            order_errors["order2 (X0+X1+X2)"] = _normalised_error(s2.trajectory(T, dt), ex)
        else:
            order_errors["order2 (X0+X1+X2)"] = s2.reason
        # the paper's "numerical solution" read as eq. (14) rolled out from the STTT's own initial
        # state (x = 0, v = dX/dtau(0)/a), against the STTT (reported, not a claim engine)
        v_sttt = paper.dX(0.0) / paper.a
        from_sttt = simulate_scipy(p, np.zeros(2), v_sttt, T, dt_out=dt, model="eq14", rtol=1e-12, atol=1e-13)
        reference["sttt_vs_eq14_from_sttt_initial_state"] = _normalised_error(st, from_sttt)
        reference["eq14_from_sttt_initial_state_vs_exact"] = _normalised_error(from_sttt, ex)
        eq14 = simulate_scipy(p, o.x0, o.v0, T, dt_out=dt, model="eq14", rtol=1e-12, atol=1e-13)
        pf = p.replace(theta0=THETA0_FULL)
        full = simulate_scipy(pf, o.x0, o.v0, T, dt_out=dt, model="full", rtol=1e-12, atol=1e-13)
        errs = {"scipy-eq14": _normalised_error(eq14, ex), "scipy": _normalised_error(full, ex)}
        trajs = {"sttt": st, "exact": ex, "scipy-eq14": eq14, "scipy": full}
        not_measured = {}
        sim, why = _mujoco()
        for rig, name in (("tree", "mujoco-tree"), ("parallelogram", "mujoco")):
            if sim is None:
                not_measured[f"{name} vs exact"] = why
                continue
            tr = sim(pf, o.x0, o.v0, T, dt, rig=rig)
            errs[name] = _normalised_error(tr, ex)
            trajs[name] = tr
        # engines vs the exact orbit, each pair against its own tolerance (TIME_HISTORY_TOLERANCE)
        error = {f"{k} vs exact": v for k, v in errs.items()}
        # claim values from independent engines: the eq. (14) rollout is the exact orbit's own
        # integration again (same equations, integrator and start: they differ by ~1e-13), so it
        # is reported but not counted as a second engine; the geometric rollouts are independent
        sttt_vs = {"exact": _normalised_error(st, ex)}
        for name in ("scipy", "mujoco-tree", "mujoco"):
            if name in trajs:
                sttt_vs[name] = _normalised_error(st, trajs[name])
        sttt_vs_eq14 = _normalised_error(st, eq14)
        # shape error: each history on its own period (phase normalised), for the report
        st_own = paper.trajectory(paper.period, paper.period / 400)
        shape = float(np.max(np.max(np.abs(st_own.x - ex.x[: len(st_own)]), axis=0) / np.max(np.abs(ex.x), axis=0)))
        return Measurement(
            measured=sttt_vs["exact"], expected=0.0, error=error, not_measured=not_measured,
            claim_values=sttt_vs if claim_good is not None else {},
            details={"orbit_vs_engines_normalised": errs, "sttt_vs": sttt_vs, "sttt_vs_scipy-eq14": sttt_vs_eq14,
                     "sttt_vs_exact_own_period_normalised": shape,
                     "sttt_vs_exact_by_order": order_errors,
                     "period": {"sttt_eq44": paper.period, "sttt_order1": s.period, "exact": T,
                                "rel_eq44": (paper.period - T) / T, "rel_order1": (s.period - T) / T},
                     "amplitude": {"sttt_order1": s.amplitude.tolist(), "exact": o.amplitude.tolist()},
                     "floquet_max_modulus": o.max_modulus, "stable": o.stable, "reference_orbit": reference,
                     "mujoco": "ran" if sim is not None else why,
                     "theta0_full": THETA0_FULL},
            trajectories=trajs)
    return run


#: The rollouts started on the exact orbit, against it, over one period (max |x - x_exact| / max |x_exact|).
TIME_HISTORY_TOLERANCE = {"scipy-eq14 vs exact": 1e-6, "scipy vs exact": 4e-2, "mujoco-tree vs exact": 4e-2,
                          "mujoco vs exact": 4e-2}
_TH_REASON = ("scipy-eq14 vs exact 1e-6: eq. (14) rolled out from the exact orbit stays on it to integration "
              "error over one period (1e-6 allows for the growth |m| ~ 2 of an unstable orbit); scipy (full "
              "equations), mujoco-tree and mujoco vs exact 4e-2: at theta0 = 0.02 the full geometry differs from "
              "eq. (14) by O(theta0^2) = 4e-4 relative, allowed 100 times for the phase it accumulates over one "
              "period (the rigs' small rod and bob inertias add ~1e-5)")

for fig, branch, D, good, seconds in (("Fig. 8(a)", "in", 0.001, None, 77), ("Fig. 8(b)", "in", 0.005, False, 110),
                                      ("Fig. 9(a)", "out", 0.02, True, 3), ("Fig. 9(b)", "out", 30.0, True, 6)):
    claim = None
    if good is True:
        claim = Claim(text=f"{fig}: the out-of-phase mode shows good agreement between the numerical and "
                           f"analytical solutions (Omega0^2 - omega2^2 = {D:g})", lo=0.0, hi=0.10,
                      wording="'good agreement': largest difference at most 10 % of the amplitude")
    elif good is False:
        claim = Claim(text=f"{fig}: for a large difference between the nonlinear and the linear natural frequency "
                           f"(Omega0^2 - omega1^2 = {D:g}) the matching is relatively poor", lo=0.10, hi=math.inf,
                      wording="'relatively poor': largest difference more than 10 % of the amplitude")
    tag = fig.replace("Fig. ", "fig").replace("(", "").replace(")", "")
    register(Case(
        id=f"{tag}.{branch}-phase-time-history", figure=fig,
        title=f"{branch}-phase time history, Omega0^2 - omega_i^2 = {D:g}: the paper's analytic solution "
              "(eqs. 42-44) against the exact orbit and rollouts started on it",
        engines=("sttt", "exact", "scipy-eq14", "scipy", "mujoco", "mujoco-tree"),
        quantity="measured: max |x_sttt - x_exact| / max |x_exact| over one exact period at equal t_bar "
                 "(claim value, also against the independent rollouts started on the orbit: scipy full, MuJoCo); "
                 "error, per engine pair: each rollout started on the exact orbit against it, max |x - x_exact| / "
                 "max |x_exact|",
        tolerance=TIME_HISTORY_TOLERANCE, reason=_TH_REASON, claim=claim,
        run=_time_history_case(branch, D, good), quick=(D == 0.02), seconds=seconds,
        # the in-phase orbits lie far past the family's fold (20-26 s each on 2 cores): validate runs them,
        # pytest's default run leaves them to `make test-slow`
        slow=(branch == "in"),
    ))


# ---------------------------------------------------------------- stability (section 3.3, conclusions)
PERTURBATION = 1e-6  #: size (state norm, paper units) of the initial perturbation along the leading Floquet direction
#: periods of the perturbed runs (10 was sized for an unstable in-phase orbit: |m|^10 ~ 900 stays linear)
HORIZON = {"in": 10, "out": 30}
THETA0_STAB = 5e-4  #: MuJoCo wall angle: the eq. (14) orbit is then an orbit of the rig to theta0^2 = 2.5e-7


def _growth(a, b, T, periods):
    """(max |delta| over the last period / max |delta| over the first)^(1/(periods - 1))."""
    d = np.linalg.norm(b.state - a.state, axis=1)
    first = d[a.t <= T + 1e-9].max()
    last = d[a.t >= (periods - 1) * T - 1e-9].max()
    return float((last / first) ** (1.0 / (periods - 1)))


def _stability(quick: bool) -> Measurement:
    from sloshval.theory.orbits.stability import monodromy  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.stability loads it)

    p = FIG7
    rows, claim_vals = {}, {}
    sim, why = _mujoco()
    per_engine = {"exact": {}, "scipy-eq14": {}}
    if sim is not None:
        per_engine["mujoco-tree"] = {}
    for branch in ("in", "out"):
        if branch == "in":
            # The claim is about the impact regime ("due to impact non-linearity the in-phase periodic
            # regime is not stable"), so the in-phase orbit must reach the walls (max |x1| >= 1). The
            # Fig. 8(b) time-history reference (``_reference_orbit``: the linear-mode family's orbit at the
            # STTT energy 1.20) has x1(T/4) = 0.70 and does not impact; it is reported in the details. The
            # orbit used is the in-phase orbit at the STTT amplitude x1(T/4) = x1hat = 1.067: on the same
            # family, far past its fold (energy 6.44), and impacting.
            s8b = free_sttt(p, "in", detuning=0.005, order=1)
            low, ref_info = _reference_orbit(p, "in", s8b)
            o = free_orbit(p, "in", amplitude=float(s8b.amplitude[0]))
            non_impacting = {"amplitude": low.amplitude.tolist(), "period": low.period,
                             "max_modulus": low.max_modulus, "stable": low.stable,
                             "note": "the linear-mode family's orbit at the STTT energy of Fig. 8(b): x1 < 1, "
                                     "no impact"}
        else:
            o = free_orbit(p, branch, amplitude=1.0)
        m = o.nontrivial[np.argmax(np.abs(o.nontrivial))]
        eq = Eq14(p)
        y0 = np.concatenate([o.x0, o.v0])
        _, Phi = monodromy(eq.rhs, eq.jac, y0, o.period, rtol=1e-12, atol=1e-13)
        w, V = np.linalg.eig(Phi)
        vec = np.real(V[:, np.argmin(np.abs(w - m))])
        vec = vec / np.linalg.norm(vec) * PERTURBATION
        K = HORIZON[branch]
        dt = o.period / 50
        per_engine["exact"][branch] = float(abs(m))
        runs = [simulate_scipy(p, y0[:2] + s * vec[:2], y0[2:] + s * vec[2:], K * o.period, dt_out=dt, model="eq14",
                         rtol=1e-13, atol=1e-15) for s in (0.0, 1.0)]
        per_engine["scipy-eq14"][branch] = _growth(*runs, o.period, K)
        if sim is not None:
            pf = p.replace(theta0=THETA0_STAB)
            runs = [sim(pf, y0[:2] + s * vec[:2], y0[2:] + s * vec[2:], K * o.period, dt, rig="tree")
                    for s in (0.0, 1.0)]
            per_engine["mujoco-tree"][branch] = _growth(*runs, o.period, K)
        rows[branch] = {"family": "in-phase family, impacting orbit at x1(T/4) = x1hat of Fig. 8(b) (past the fold)"
                        if branch == "in" else "linear-mode out-of-phase family, x1(T/4) = 1",
                        "amplitude": o.amplitude.tolist(), "period": o.period, "multipliers":
                        [[float(z.real), float(z.imag)] for z in o.floquet], "max_modulus": o.max_modulus,
                        "margin": o.margin, "stable": o.stable, "robust": o.robust, "horizon_periods": K}
    for eng, d in per_engine.items():
        claim_vals[eng] = d["in"] - d["out"]
    ref = per_engine["exact"]
    err = max(abs(per_engine[e][b] - ref[b]) for e in per_engine for b in ("in", "out"))
    # stability of the linear-mode in-phase family up to its fold (natural continuation below it)
    fold_x1 = ref_info["family_fold"]["x_T4"][0]
    bb = backbone(p, "in", np.linspace(0.1, 0.99 * fold_x1, 8), stability=True)
    family = {"family": "in-phase family continued from the linear mode (the Fig. 8(b) reference orbit)",
              "x1_T4_sampled": bb.amplitude[:, 0].tolist(), "max_modulus": bb.max_modulus.tolist(),
              "fold": ref_info["family_fold"],
              "amplitude_matched_orbit_not_used": ref_info.get("amplitude_matched_orbit_not_used")}
    unstable_below_fold = int(np.count_nonzero(~np.asarray(bb.stable, dtype=bool))) + int(
        not ref_info["family_fold"]["stable"])
    checks = (
        Check("unstable orbits of the in-phase family up to its fold (8 sampled and the fold)", unstable_below_fold,
              0, "the claim is read in the impact regime: the family's non-impacting orbits below the fold (x1 < 1) "
                 "must be stable (Floquet verdict with its margin), so that the in-phase instability measured here "
                 "is the impact's, found only far past the fold", relation="<="),
        Check("|x1(T/4)| of the in-phase orbit (impact regime)", abs(float(rows["in"]["amplitude"][0])), 1.0,
              "the orbit must reach the walls at x1 = 1 for the claim about the impact regime to apply",
              relation=">="),
    )
    return Measurement(measured={e: d for e, d in per_engine.items()}, expected=ref, error=err,
                       checks=checks, claim_values=claim_vals,
                       details={"orbits": rows, "perturbation": PERTURBATION, "in_phase_family": family,
                                "in_phase_non_impacting_orbit": non_impacting,
                                "mujoco": f"ran (tree rig, theta0 = {THETA0_STAB})" if sim is not None else why})


register(Case(
    id="stability.in-vs-out-of-phase", figure="section 3.3, conclusions",
    title="the out-of-phase mode is more stable than the in-phase one in the impact regime (Floquet multipliers "
          "and perturbed runs; in-phase: the impacting orbit at the Fig. 8(b) STTT amplitude x1(T/4) = 1.07)",
    engines=("exact", "scipy-eq14", "mujoco-tree"),
    quantity="largest nontrivial Floquet modulus |m| of the impacting in-phase orbit at x1(T/4) = 1.07 (the "
             "Fig. 8(b) STTT amplitude; x2 = 3.46, energy 6.44, on the linear-mode family far past its fold at 0.728; "
             "the family's non-impacting orbit at the STTT energy is in the details) and of the out-of-phase orbit "
             "at x1 = 1; the same measured from runs perturbed by 1e-6 "
             "along the leading Floquet direction, (max|delta| over the last period / over the first)^(1/(K-1)), "
             "K = 10 (in) and 30 (out) periods; claim value |m|_in - |m|_out",
    tolerance=0.05,
    reason="for the unstable orbit the leading component dominates by |m|^9 ~ 500 after the first period; for the "
           "stable (elliptic) one the perturbation's size over a period varies within a bounded factor c ~ 2-3, "
           "which moves the 29th root by c^(1/29) - 1 <= 0.04; nonlinear effects are ~1e-3 at the largest delta; the "
           "MuJoCo rig (theta0 = 5e-4) has small finite rod and bob inertias, so its orbit is a slightly different "
           "one with a multiplier of its own, which the same 0.05 must cover",
    claim=Claim(text="the out-of-phase mode is more stable than the in-phase oscillation mode under small "
                     "perturbations (abstract, section 3.3, conclusions)", lo=1e-6, hi=math.inf,
                wording="'more stable': the in-phase largest multiplier modulus exceeds the out-of-phase one"),
    run=_stability, quick=False, seconds=390, slow=True,  # 64 s on 2 cores: validate and `make test-slow`
))
