"""Validation cases of the forced side: Figs. 10, 11 and 12.

Engines: ``sttt`` (the forced series; omega_p from the determinant), ``eigh``
(scipy.linalg.eigh of the averaged stiffness), ``analytic`` (the paper's closed form for
omega_p, rewritten regular at lam = 1), ``exact`` (forced periodic orbits by shooting),
``scipy-eq14``/``scipy`` (rollouts) and ``mujoco`` (the MJCF rig, imported lazily; skipped
with the reason when it cannot be imported).

Claim intervals were written from the paper's wording before anything was measured:
"curves for in-phase and anti-phase modes" means both resonance frequencies exist,
omega_p^2 > 0; "in-phase motion is always transformed to out-of-phase motion" means the
out-of-phase mode holds at least half of the modal energy late in the run, [0.5, 1];
"almost vertical ... the pendulum amplitude becomes almost fixed" means the large
out-of-phase amplitude varies by at most 10 % (relative to its largest value) over
Omega0 in [1.1 omega2, 2 omega2].

Fig. 11 (ERRATA 12). The construction has the excitation period 2a and the response period
4a: the drive is at twice the response frequency, omega_f = 2 omega_p (principal parametric
resonance), which is the text's reading; the caption's omega_f = omega_p/2 is taken as a
slip. The case measures both and reports them. The first-order STTT relation a = sqrt(2)/Omega0
would put the drive at pi omega_p/sqrt(2) = 2.22 omega_p (its near-linear bias); the case
drives at 2 omega_p. Damping: d1, d2 of the caption are read as delta1 = delta2 = 0.01, and the
exponent p of eq. (3), not given, is chosen p = 6 = n: localised at the walls as the paper
asks (p >> 1) and acting where the wall force acts. The run with p = 0 is reported beside it.
"""

from __future__ import annotations

import math

import numpy as np

from ..equations import matrix_B, matrix_K
from ..excitation import Harmonic
from ..forced import forced_orbit, lateral_sttt, omega_p_sq, omega_p_sq_paper, parametric_p, parametric_sttt
from ..modes import linear_modes
from ..params import DimensionlessParams
from ..reference import simulate
from ..trajectory import EngineError
from . import Case, Claim, Measurement, register
from . import mujoco_simulate as _mujoco

FIG10 = DimensionlessParams(beta=1.0, lam=1.0, mu=0.5, nu=0.5, n=6)
FIG10_P0 = 1.07
FIG11 = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=1.0, n=6, p=6, delta1=0.01, delta2=0.01, theta0=0.02)
FIG11_P0 = 1.07
FIG12 = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=0.5, n=6)
FIG12_P0 = 0.07


# ---------------------------------------------------------------- Fig. 10: omega_p
def _fig10_omega_p(quick: bool) -> Measurement:
    from scipy.linalg import eigh

    p = parametric_p(FIG10_P0)
    det = np.array(omega_p_sq(FIG10, p))
    gen = eigh(matrix_K(FIG10) + p * np.diag([-FIG10.lam, 1 / FIG10.mu]), matrix_B(FIG10), eigvals_only=True)
    paper = np.array(omega_p_sq_paper(FIG10, p))
    err = float(max(np.max(np.abs(det - gen)), np.max(np.abs(det - paper))))
    return Measurement(measured=det.tolist(), expected=gen.tolist(), error=err,
                       claim_values={"sttt": det[0], "eigh": gen[0], "analytic": paper[0]},
                       details={"p": p, "omega_p_sq_determinant": det.tolist(), "omega_p_sq_eigh": gen.tolist(),
                                "omega_p_sq_paper_regular": paper.tolist(),
                                "branch_exists": [bool(s > 0) for s in det]})


register(Case(
    id="fig10.omega-p", figure="Fig. 10",
    title="parametric resonance frequencies omega_p^2 (lam = 1): determinant, eigh and the paper's formula",
    engines=("sttt", "eigh", "analytic"),
    quantity="omega_p1^2, omega_p2^2 for p = -4 p0/pi^2, p0 = 1.07; the claim is on omega_p1^2",
    tolerance=1e-12,
    reason="three evaluations of the roots of one quadratic with O(1) coefficients: rounding only",
    run=_fig10_omega_p, quick=True,
    claim=Claim(text="Fig. 10: parametric resonance curves for the in-phase AND the anti-phase mode",
                lo=1e-300, hi=math.inf,
                wording="an in-phase resonance curve needs its linear resonance frequency: omega_p1^2 > 0"),
))


# ---------------------------------------------------------------- Fig. 10: curves
FIG10_OMEGAS = (1.75, 2.0, 2.5)


def _fig10_curves(quick: bool) -> Measurement:
    curves, details, missing = {}, {}, 0
    for n in (2, 6):
        par = FIG10.replace(n=n)
        s1, s2 = omega_p_sq(par, parametric_p(FIG10_P0))
        W = np.linspace(0.05, 3.0, 300)
        A02 = np.array([max((r.A02 for r in parametric_sttt(par, FIG10_P0, w).roots), default=np.nan) for w in W])
        curves[f"sttt n={n} A02"] = (W, A02)
        rows = []
        for w in FIG10_OMEGAS[:2] if quick else FIG10_OMEGAS:
            s = parametric_sttt(par, FIG10_P0, w)
            if not s.roots:
                continue
            r = s.roots[0]
            try:
                o = forced_orbit(par, "parametric", FIG10_P0, w, guess=r)
                rows.append({"Omega0": w, "A0": r.A0.tolist(), "sttt_amplitude": r.amplitude.tolist(),
                             "exact_amplitude": o.amplitude.tolist(), "exact_stable": o.stable,
                             "max_modulus": o.floquet.max_modulus})
            except EngineError as exc:
                missing += 1
                rows.append({"Omega0": w, "A0": r.A0.tolist(), "exact": str(exc)})
        details[f"n={n}"] = {"omega_p_sq": [s1, s2], "orbits": rows,
                             "first_Omega0_with_root": float(W[np.argmax(np.isfinite(A02))]) if np.any(np.isfinite(A02)) else None}
    return Measurement(measured=missing, expected=0, error=float(missing), details=details, curves=curves)


register(Case(
    id="fig10.parametric-curves", figure="Fig. 10",
    title="parametric resonance curves A02(Omega0), n = 2 and 6: STTT roots and the exact orbits found from them",
    engines=("sttt", "exact"),
    quantity="number of Omega0 (1.75, 2.0, 2.5) whose first STTT root (the roots come in pairs +-A0, one orbit and "
             "its image one forcing period later) found no exact odd 4a-periodic orbit of its sign pattern",
    tolerance=0.0,
    reason="existence is structural: every STTT root on the existing branch must have its exact orbit nearby",
    run=_fig10_curves,
))


# ---------------------------------------------------------------- Fig. 11
def _modal_share(tr, params, t_from):
    H = linear_modes(params).H
    B = matrix_B(params)
    q = np.linalg.solve(H, tr.x.T).T
    m = tr.t >= t_from
    e = [float(np.mean(q[m, i] ** 2) * (H[:, i] @ B @ H[:, i])) for i in range(2)]
    return e[1] / (e[0] + e[1])


def _fig11(quick: bool) -> Measurement:
    t_end = 66.0
    p = parametric_p(FIG11_P0)
    s1, s2 = omega_p_sq(FIG11, p)
    cases = {"mode1": (math.sqrt(s1), 0.007), "mode2": (math.sqrt(s2), -0.003)}
    sim, why = _mujoco()
    shares = {"scipy-eq14": [], "scipy": [], "mujoco": []}
    details, trajs = {"omega_p_sq": [s1, s2], "p_damping_exponent": FIG11.p}, {}
    err = 0.0
    for name, (wp, v2) in cases.items():
        row = {}
        for lab, wf in (("2wp", 2 * wp), ("wp/2", wp / 2)):
            exc = Harmonic(axis="y", amplitude=FIG11_P0, omega=wf)
            tr = simulate(FIG11, [0, 0], [0.01, v2], t_end, 0.05, exc, model="eq14", rtol=1e-10, atol=1e-12)
            row[lab] = {"omega_f": wf, "max_x1": tr.amplitude(0), "max_x2": tr.amplitude(1),
                        "out_share_late": _modal_share(tr, FIG11, t_end / 2)}
            if lab == "2wp":
                shares["scipy-eq14"].append(row[lab]["out_share_late"])
                trajs[f"{name} scipy-eq14"] = tr
                full = simulate(FIG11, [0, 0], [0.01, v2], t_end, 0.05, exc, model="full", rtol=1e-10, atol=1e-12)
                shares["scipy"].append(_modal_share(full, FIG11, t_end / 2))
                if sim is not None:
                    mj = sim(FIG11, [0, 0], [0.01, v2], t_end, 0.05, exc, rig="parallelogram")
                    shares["mujoco"].append(_modal_share(mj, FIG11, t_end / 2))
                    trajs[f"{name} mujoco"] = mj
                    err = max(err, abs(shares["mujoco"][-1] - shares["scipy"][-1]))
                p0run = simulate(FIG11.replace(p=0), [0, 0], [0.01, v2], t_end, 0.05, exc, model="eq14", rtol=1e-10,
                                 atol=1e-12)
                row["2wp p=0"] = {"max_x1": p0run.amplitude(0), "out_share_late": _modal_share(p0run, FIG11, t_end / 2)}
        details[name] = row
    if sim is None:
        return Measurement(skipped=why, details=details, trajectories=trajs)
    claim_values = {k: min(v) for k, v in shares.items() if v}
    details["out_share_late"] = shares
    return Measurement(measured=shares["mujoco"], expected=shares["scipy"], error=err, claim_values=claim_values,
                       details=details, trajectories=trajs)


register(Case(
    id="fig11.parametric-histories", figure="Fig. 11",
    title="parametric excitation from rest, first and second mode (omega_f = 2 omega_p, p = 6): modal content",
    engines=("mujoco", "scipy", "scipy-eq14"),
    quantity="out-of-phase share of the modal energy over t in [33, 66], MuJoCo against scipy full equations "
             "(theta0 = 0.02); claim value: the smaller share of the two excitations",
    tolerance=0.1,
    reason="the runs saturate at the walls and turn irregular, so only window statistics are comparable; 0.1 is a "
           "fifth of the claim interval's width",
    run=_fig11,
    claim=Claim(text="in both cases in-phase motion is always transformed to out-of-phase motion", lo=0.5, hi=1.0,
                wording="out-of-phase mode holds at least half of the modal energy late in the run"),
))


# ---------------------------------------------------------------- Fig. 12
def _fig12(quick: bool) -> Measurement:
    w2 = linear_modes(FIG12).omega2
    Ws = np.linspace(1.1 * w2, 2.0 * w2, 3 if quick else 5)
    sttt_big, exact_big, rows, first_order = [], [], [], []
    for W in Ws:
        s = lateral_sttt(FIG12, FIG12_P0, float(W))
        big = [r for r in s.roots if abs(r.A01) > 0.5]
        r = max(big, key=lambda r: r.A01) if big else None
        if r is None:
            rows.append({"Omega0": float(W), "roots": 0})
            continue
        o = forced_orbit(FIG12, "lateral", FIG12_P0, float(W), guess=r)
        sttt_big.append(abs(r.A01))
        first_order.append(abs(r.amplitude[0]))
        exact_big.append(abs(o.amplitude[0]))
        rows.append({"Omega0": float(W), "A0": r.A0.tolist(), "sttt_amplitude": r.amplitude.tolist(),
                     "exact_amplitude": o.amplitude.tolist(), "exact_stable": o.stable})
    var = lambda v: (max(v) - min(v)) / max(v)  # noqa: E731
    vs, ve = var(sttt_big), var(exact_big)
    curves = {"sttt A01": (Ws, np.array(sttt_big)), "exact x1(a)": (Ws, np.array(exact_big)),
              "sttt x1hat": (Ws, np.array(first_order))}
    return Measurement(measured=vs, expected=ve, error=abs(vs - ve), claim_values={"sttt": vs, "exact": ve},
                       details={"omega2": w2, "rows": rows, "variation_first_order_amplitude": var(first_order)},
                       curves=curves)


register(Case(
    id="fig12.lateral-out-of-phase", figure="Fig. 12",
    title="lateral saw-tooth forcing, n = 6: the large out-of-phase amplitude for Omega0 in [1.1, 2] omega2",
    engines=("sttt", "exact"),
    quantity="relative variation (max - min)/max of the large out-of-phase pendulum amplitude over the range: "
             "STTT A01 against the exact undamped orbits' x1(a)",
    tolerance=0.1,
    reason="the first-order series and the exact orbits need only agree to the resolution of the claim they "
           "decide: 0.1 is the claim interval's width",
    run=_fig12, quick=True,
    claim=Claim(text="n = 6 gives an almost vertical out-of-phase curve for Omega0 > omega2: the pendulum amplitude "
                     "becomes almost fixed", lo=0.0, hi=0.10,
                wording="'almost fixed': varies by at most 10 % over Omega0 in [1.1 omega2, 2 omega2]"),
))
