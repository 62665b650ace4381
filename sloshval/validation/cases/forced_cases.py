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

Fig. 11 (docs/errata.md item 12). The construction has the excitation period 2a and the response period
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

from sloshval.core.errors import EngineError
from sloshval.engines.scipy import simulate_scipy
from sloshval.inputs.excitation.analytic import Harmonic
from sloshval.inputs.excitation.paper import parametric_p
from sloshval.model.equations import Eq14, matrix_B, matrix_K
from sloshval.model.modes import linear_modes
from sloshval.model.params import DimensionlessParams
from sloshval.theory.orbits.forced import forced_orbit
from sloshval.theory.sttt.forced import lateral_sttt, omega_p_sq, omega_p_sq_paper, parametric_sttt
from sloshval.validation.cases import CLAIM_RULE, Case, Check, Claim, Measurement, claim_tolerance, register
from sloshval.validation.cases import mujoco_simulate as _mujoco

FIG10 = DimensionlessParams(beta=1.0, lam=1.0, mu=0.5, nu=0.5, n=6)
FIG10_P0 = 1.07
FIG11 = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=1.0, n=6, p=6, delta1=0.01, delta2=0.01, theta0=0.02)
FIG11_P0 = 1.07
FIG12 = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=0.5, n=6)
FIG12_P0 = 0.07


# ---------------------------------------------------------------- Fig. 10: omega_p
def _fig10_omega_p(quick: bool) -> Measurement:
    from scipy.linalg import eigh  # noqa: PLC0415  (defers scipy)

    p = parametric_p(FIG10_P0)
    det = np.array(omega_p_sq(FIG10, p))
    gen = eigh(matrix_K(FIG10) + p * np.diag([-FIG10.lam, 1 / FIG10.mu]), matrix_B(FIG10), eigvals_only=True)
    paper = np.array(omega_p_sq_paper(FIG10, p))
    err = float(max(np.max(np.abs(det - gen)), np.max(np.abs(det - paper))))
    out = Check("omega_p2^2 (determinant)", float(det[1]), 0.0,
                "the anti-phase curve of Fig. 10 needs its linear resonance frequency; the claim decides the "
                "in-phase one", relation=">")
    return Measurement(measured=det.tolist(), expected=gen.tolist(), error=err, checks=(out,),
                       claim_values={"sttt": det[0], "eigh": gen[0], "analytic": paper[0]},
                       details={"p": p, "omega_p_sq_determinant": det.tolist(), "omega_p_sq_eigh": gen.tolist(),
                                "omega_p_sq_paper_regular": paper.tolist()})


register(Case(
    id="fig10.omega-p", figure="Fig. 10",
    title="parametric resonance frequencies omega_p^2 (lam = 1): determinant, eigh and the paper's formula",
    engines=("sttt", "eigh", "analytic"),
    quantity="omega_p1^2, omega_p2^2 for p = -4 p0/pi^2, p0 = 1.07; the claim is on omega_p1^2",
    tolerance=1e-12,
    reason="three evaluations of the roots of one quadratic with O(1) coefficients: rounding only",
    run=_fig10_omega_p, quick=True,
    claim=Claim(text="Fig. 10: parametric resonance curves for the in-phase AND the anti-phase mode",
                lo=1e-300, hi=math.inf, stated="> 0",
                wording="an in-phase resonance curve needs its linear resonance frequency: omega_p1^2 > 0"),
    seconds=0.1,
))


# ---------------------------------------------------------------- Fig. 10: linear parametric stability
# B x'' + [K + f_y(t) P^] x = 0, f_y = p0 cos(omega_f t): the linearisation of eq. (14) about rest
# (beta, delta = 0). It is Hamiltonian, so its monodromy Phi over T = 2 pi/omega_f is symplectic:
# the multipliers come in pairs m, 1/m, and the characteristic polynomial is reciprocal,
# m^4 - a m^3 + b m^2 - a m + 1. With rho = m + 1/m each pair solves rho^2 - a rho + (b - 2) = 0,
# and the trivial solution is stable iff both rho are real in [-2, 2]. rho < -2: a negative real
# multiplier, the principal (period 2T) type that the STTT's response period 4a = 2T describes;
# rho > 2: a positive real multiplier (period T type); complex rho: a combination resonance.
LINEAR_RTOL = 1e-10  #: relative tolerance of the direct variational integrations (DOP853)
LINEAR_MARGIN = 1e-6  #: |m| > 1 + margin is unstable; see the case's reason


def _linear_parametric_monodromy(params: DimensionlessParams, p0: float, omega_f: float,
                                 rtol: float = LINEAR_RTOL) -> np.ndarray:
    """Phi(T), T = 2 pi/omega_f, of y' = A(t) y for B x'' + [K + p0 cos(omega_f t) P^] x = 0 (y = (x, x'))."""
    from scipy.integrate import solve_ivp  # noqa: PLC0415  (defers scipy)

    Binv = np.linalg.inv(matrix_B(params))
    S0 = -Binv @ matrix_K(params)
    S1 = -p0 * Binv @ np.diag([-params.lam, 1.0 / params.mu])
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0

    def f(t, z):
        A[2:, :2] = S0 + S1 * math.cos(omega_f * t)
        return (A @ z.reshape(4, 4)).reshape(-1)

    T = 2.0 * math.pi / omega_f
    sol = solve_ivp(f, (0.0, T), np.eye(4).reshape(-1), method="DOP853", rtol=rtol, atol=rtol * 1e-2)
    if sol.status != 0:
        raise EngineError(f"linear monodromy at omega_f={omega_f!r}: {sol.message}")
    return sol.y[:, -1].reshape(4, 4)


def _rho_pair(Phi: np.ndarray) -> np.ndarray:
    """rho = m + 1/m of the two multiplier pairs of a symplectic 4x4 monodromy (from its reciprocal polynomial)."""
    c = np.real(np.poly(Phi))
    return np.roots([1.0, c[1], c[2] - 2.0]).astype(complex)


def _rho_type(rho: np.ndarray) -> str:
    if np.any(np.abs(rho.imag) > 1e-9 * np.maximum(1.0, np.abs(rho.real))):
        return "combination (complex rho)"
    r = rho.real
    if np.any(r < -2.0) and np.any(r > 2.0):
        return "both (rho < -2 and rho > 2)"
    if np.any(r < -2.0):
        return "principal (negative real multiplier, period 2T)"
    if np.any(r > 2.0):
        return "period T (positive real multiplier)"
    return "stable"


def _max_modulus(Phi: np.ndarray) -> tuple[float, complex]:
    m = np.linalg.eigvals(Phi)
    i = int(np.argmax(np.abs(m)))
    return float(abs(m[i])), complex(m[i])


def _modal_share_2T(params: DimensionlessParams, p0: float, omega_f: float) -> float:
    """Out-of-phase share of the modal energy, averaged over 2T, of the 2T-periodic solution at a rho = -2 edge.

    The solution starts on the null vector of Phi + I (the multiplier -1); the modal energy of
    mode i is m_i (q_i'^2 + w_i^2 q_i^2)/2 with q = H^-1 x, m_i = H_i^T B H_i.
    """
    from scipy.integrate import solve_ivp  # noqa: PLC0415  (defers scipy)

    Phi = _linear_parametric_monodromy(params, p0, omega_f)
    _, _, vh = np.linalg.svd(Phi + np.eye(4))
    y0 = vh[-1]
    modes = linear_modes(params)
    H, B = modes.H, matrix_B(params)
    Hinv = np.linalg.inv(H)
    mass = np.array([H[:, i] @ B @ H[:, i] for i in range(2)])
    w2 = np.array(modes.omega_sq)
    Binv = np.linalg.inv(B)
    S0 = -Binv @ matrix_K(params)
    S1 = -p0 * Binv @ np.diag([-params.lam, 1.0 / params.mu])

    def f(t, y):
        return np.concatenate([y[2:], (S0 + S1 * math.cos(omega_f * t)) @ y[:2]])

    T = 2.0 * math.pi / omega_f
    t = np.linspace(0.0, 2.0 * T, 401)
    sol = solve_ivp(f, (0.0, 2.0 * T), y0, method="DOP853", rtol=LINEAR_RTOL, atol=LINEAR_RTOL * 1e-2, t_eval=t)
    q, dq = Hinv @ sol.y[:2], Hinv @ sol.y[2:]
    e = 0.5 * mass[:, None] * (dq**2 + w2[:, None] * q**2)
    e = e.mean(axis=1)
    return float(e[1] / e.sum())


def _unstable(params, p0, w) -> bool:
    return _max_modulus(_linear_parametric_monodromy(params, p0, w))[0] > 1.0 + LINEAR_MARGIN


def _bisect_edge(params, p0, lo, hi, unstable_lo, xtol=1e-7):
    while hi - lo > xtol:
        mid = 0.5 * (lo + hi)
        if _unstable(params, p0, mid) == unstable_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def linear_parametric_scan(params: DimensionlessParams, p0: float, omegas) -> dict:
    """Floquet scan of the rest state of B x'' + [K + p0 cos(omega_f t) P^] x = 0 over the drive frequencies.

    Returns the grid's max |m| and rho pairs, the unstable intervals (edges refined by
    bisection on the verdict |m| > 1 + LINEAR_MARGIN, interior ends of the grid left as they
    are), each with its largest multiplier on the grid and the multiplier types it contains,
    and the rho = -2 crossings (edges of principal-type tongues) refined by brentq.
    """
    from scipy.optimize import brentq  # noqa: PLC0415  (defers scipy)

    omegas = np.asarray(omegas, dtype=float)
    mods, mults, rhos = [], [], []
    for w in omegas:
        Phi = _linear_parametric_monodromy(params, p0, float(w))
        mod, m = _max_modulus(Phi)
        mods.append(mod)
        mults.append(m)
        rhos.append(np.sort_complex(_rho_pair(Phi)))
    mods = np.array(mods)
    rhos = np.array(rhos)
    unst = mods > 1.0 + LINEAR_MARGIN
    intervals = []
    i = 0
    while i < len(omegas):
        if not unst[i]:
            i += 1
            continue
        j = i
        while j + 1 < len(omegas) and unst[j + 1]:
            j += 1
        lo = _bisect_edge(params, p0, omegas[i - 1], omegas[i], False) if i > 0 else float(omegas[i])
        hi = _bisect_edge(params, p0, omegas[j], omegas[j + 1], True) if j + 1 < len(omegas) else float(omegas[j])
        k = i + int(np.argmax(mods[i:j + 1]))
        types = sorted({_rho_type(rhos[n]) for n in range(i, j + 1)})
        intervals.append({"omega_f": [float(lo), float(hi)], "open_below": i == 0, "open_above": j + 1 == len(omegas),
                          "max_modulus": float(mods[k]), "at_omega_f": float(omegas[k]),
                          "multiplier": [mults[k].real, mults[k].imag], "types": types})
        i = j + 1

    def rho_plus_2(w, branch):
        r = np.sort(_rho_pair(_linear_parametric_monodromy(params, p0, w)).real)
        return r[branch] + 2.0

    crossings = []
    real = np.all(np.abs(rhos.imag) <= 1e-9 * np.maximum(1.0, np.abs(rhos.real)), axis=1)
    r_sorted = np.sort(rhos.real, axis=1)
    for n in range(len(omegas) - 1):
        if not (real[n] and real[n + 1]):
            continue
        for b in range(2):
            g0, g1 = r_sorted[n, b] + 2.0, r_sorted[n + 1, b] + 2.0
            if g0 * g1 < 0.0:
                crossings.append(float(brentq(rho_plus_2, omegas[n], omegas[n + 1], args=(b,), xtol=1e-12)))
    return {"omega_f": omegas, "max_modulus": mods, "rho": rhos, "intervals": intervals,
            "rho_minus2_crossings": sorted(crossings)}


def _quasi_static_exponent(params: DimensionlessParams, p0: float, n: int = 4000) -> float:
    """int_0^2pi sqrt(max(0, -s_min(theta))) dtheta, s_min the least eigenvalue of B^-1 (K + p0 cos(theta) P^).

    For a slow drive the rest state grows like exp(kappa t) where the frozen stiffness is
    negative, kappa = sqrt(-s_min), so omega_f ln max|m| tends to this integral as omega_f -> 0.
    """
    from scipy.linalg import eigh  # noqa: PLC0415  (defers scipy)

    K, B, Ph = matrix_K(params), matrix_B(params), np.diag([-params.lam, 1.0 / params.mu])
    th = (np.arange(n) + 0.5) * 2.0 * math.pi / n
    s = np.array([eigh(K + p0 * math.cos(x) * Ph, B, eigvals_only=True)[0] for x in th])
    return float(np.sum(np.sqrt(np.maximum(0.0, -s))) * 2.0 * math.pi / n)


def _fig10_linear_stability(quick: bool) -> Measurement:
    from sloshval.theory.orbits.stability import floquet  # noqa: PLC0415  (defers scipy: sloshval.theory.orbits.stability loads it)

    modes = linear_modes(FIG10)
    w1, w2 = modes.omega1, modes.omega2
    p = parametric_p(FIG10_P0)
    s1, s2 = omega_p_sq(FIG10, p)
    wp2 = math.sqrt(s2)
    grid = np.linspace(0.3, 4.5, 421)
    scan = linear_parametric_scan(FIG10, FIG10_P0, grid)
    high = [float(w) for w in (6.0, 10.0)]
    high_mod = [_max_modulus(_linear_parametric_monodromy(FIG10, FIG10_P0, w))[0] for w in high]

    # engine cross-check: the same monodromy from floquet() on Eq14's rhs and Jacobian (beta = 0, Harmonic drive)
    lin = FIG10.replace(beta=0.0)
    checks = {"2 omega1": 2 * w1, "omega1 + omega2": w1 + w2, "2 omega2": 2 * w2, "2 omega_p2": 2 * wp2, "4.0": 4.0}
    rows, err = {}, 0.0
    for name, w in checks.items():
        direct = _max_modulus(_linear_parametric_monodromy(FIG10, FIG10_P0, w))[0]
        eq = Eq14(lin, Harmonic(axis="y", amplitude=FIG10_P0, omega=w))
        fq = floquet(eq.rhs, eq.jac, np.zeros(4), 2.0 * math.pi / w, rtol=1e-11)
        rows[name] = {"omega_f": w, "max_modulus_variational": direct, "max_modulus_floquet_eq14": fq.max_modulus,
                      "floquet_margin": fq.margin, "floquet_stable": fq.stable,
                      "rho": [[complex(r).real, complex(r).imag] for r in
                              _rho_pair(_linear_parametric_monodromy(FIG10, FIG10_P0, w))]}
        err = max(err, abs(direct - fq.max_modulus) / fq.max_modulus)

    # the out-of-phase principal tongue: the unstable interval around 2 omega2
    out = next((iv for iv in scan["intervals"] if iv["omega_f"][0] <= 2 * w2 <= iv["omega_f"][1]), None)
    crossings = scan["rho_minus2_crossings"]
    edge_rows = [{"omega_f": w, "out_of_phase_energy_share": _modal_share_2T(FIG10, FIG10_P0, w)} for w in crossings]
    # first-order harmonic balance x = c sin(omega_f t/2) or c cos(omega_f t/2): det(K -+ p0/2 P^ - (omega_f/2)^2 B) = 0
    hb = {"sin (p = -p0/2)": omega_p_sq(FIG10, -0.5 * FIG10_P0), "cos (p = +p0/2)": omega_p_sq(FIG10, 0.5 * FIG10_P0)}
    hb_edges = {k: [2.0 * math.sqrt(s) if s > 0 else None for s in v] for k, v in hb.items()}
    sttt_drive = {"2 omega_p2": 2 * wp2,
                  "pi/sqrt(2) omega_p2 (first-order a = sqrt(2)/Omega0)": math.pi / math.sqrt(2) * wp2}
    sttt_inside = {k: (min(v - out["omega_f"][0], out["omega_f"][1] - v) / v if out is not None else None)
                   for k, v in sttt_drive.items()}

    # in-phase: is there a principal-type (rho < -2) sub-band near 2 omega1 whose 2T solution is in-phase?
    near = (grid > 0.6 * w1 * 2) & (grid < 1.4 * w1 * 2)
    types_near = sorted({_rho_type(scan["rho"][n]) for n in np.flatnonzero(near)})
    in_phase_edges = [r for r in edge_rows if r["out_of_phase_energy_share"] < 0.5]
    at2w1 = _linear_parametric_monodromy(FIG10, FIG10_P0, 2 * w1)

    # quasi-static limit: omega_f ln max|m| -> the frozen-stiffness exponent as omega_f -> 0
    qs = _quasi_static_exponent(FIG10, FIG10_P0)
    slow = [0.1, 0.15, 0.2]
    slow_growth = [w * math.log(_max_modulus(_linear_parametric_monodromy(FIG10, FIG10_P0, w))[0]) for w in slow]
    K = matrix_K(FIG10)
    frozen = {"K11 - p0 lam": float(K[0, 0] - FIG10_P0 * FIG10.lam),
              "K22 - p0/mu": float(K[1, 1] - FIG10_P0 / FIG10.mu)}

    details = {
        "omega1": w1, "omega2": w2, "2 omega1": 2 * w1, "2 omega2": 2 * w2, "omega1 + omega2": w1 + w2,
        "omega_p_sq (STTT, p = -4 p0/pi^2)": [s1, s2], "STTT drive estimates": sttt_drive,
        "STTT drive estimates: distance inside the out-of-phase tongue / omega_f (< 0: outside)": sttt_inside,
        "unstable_intervals (grid 0.3..4.5, step 0.01)": scan["intervals"],
        "stable_at": dict(zip(map(str, high), high_mod)),
        "rho=-2 crossings (edges of principal tongues)": edge_rows,
        "out_of_phase_tongue": out,
        "harmonic_balance_tongue_edges (2 sqrt of the roots)": hb_edges,
        "near 2 omega1 (0.6..1.4 x): multiplier types on the grid": types_near,
        "at 2 omega1": {"max_modulus": _max_modulus(at2w1)[0], "rho": [[complex(r).real, complex(r).imag]
                                                                       for r in _rho_pair(at2w1)],
                        "type": _rho_type(_rho_pair(at2w1))},
        "principal edges with an in-phase 2T solution": in_phase_edges,
        "frozen stiffness at the peak drive (indefinite)": frozen,
        "quasi-static: omega_f ln max|m| at omega_f = 0.1, 0.15, 0.2": slow_growth,
        "quasi-static: frozen-stiffness exponent int sqrt(-s_min) dtheta": qs,
        "engine_check": rows,
    }
    inside = sttt_inside["2 omega_p2"] if out is not None else math.nan
    in_phase_near = sum(1 for r in in_phase_edges if 0.6 * 2 * w1 < r["omega_f"] < 1.4 * 2 * w1)
    checks = (
        Check("2 omega_p2 inside the out-of-phase principal tongue (distance to its nearer edge / 2 omega_p2)",
              inside, 0.0, "the STTT's out-of-phase parametric resonance (omega_f = 2 omega_p2) must be one of the "
                           "rest state's: the drive lies inside the Floquet tongue around 2 omega2", relation=">"),
        Check("principal tongue edges with an in-phase 2T solution near 2 omega1 (0.6..1.4 x)", in_phase_near, 0,
              "the STTT has no in-phase parametric branch here (omega_p1^2 < 0, case fig10.omega-p): the Floquet map "
              "must show no principal tongue of in-phase motion near 2 omega1 either"),
    )
    return Measurement(measured=[r["max_modulus_variational"] for r in rows.values()],
                       expected=[r["max_modulus_floquet_eq14"] for r in rows.values()], error=err, details=details,
                       checks=checks,
                       curves={"max|m| (variational)": (grid, scan["max_modulus"])},
                       axes=("omega_f (per unit t_bar)", "largest Floquet multiplier modulus |m|", "logy"))


register(Case(
    id="fig10.linear-parametric-stability", figure="Fig. 10",
    title="Floquet stability of the rest state under f_y = 1.07 cos(omega_f t) (beta = 0): instability tongues "
          "against the STTT's omega_p",
    engines=("floquet-variational", "floquet-eq14", "sttt", "harmonic-balance", "quasi-static"),
    quantity="largest Floquet multiplier modulus over one drive period at omega_f = 2 omega1, omega1 + omega2, "
             "2 omega2, 2 omega_p2, 4: a direct integration of Phi' = A(t) Phi against floquet() on Eq14's own "
             "rhs and Jacobian (relative difference); the tongue map, its multipliers and the STTT, harmonic-"
             "balance and quasi-static comparisons are in the details",
    tolerance=1e-6,
    reason="two DOP853 integrations of one linear system at rtol 1e-10 and 1e-11 over a single period whose "
           "largest multiplier is at most ~15 at the check frequencies: their multipliers differ by ~1e-9 relative or "
           "less; "
           "1e-6 equals the instability margin LINEAR_MARGIN, so an agreement within it cannot change a verdict",
    run=_fig10_linear_stability, seconds=90,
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
                             "first_Omega0_with_root": (float(W[np.argmax(np.isfinite(A02))])
                                                        if np.any(np.isfinite(A02)) else None)}
    return Measurement(measured=missing, expected=0, error=float(missing), details=details, curves=curves,
                       axes=("Omega0 (per unit t_bar)", "A02 (STTT, paper coordinates)"))


register(Case(
    id="fig10.parametric-curves", figure="Fig. 10",
    title="parametric resonance curves A02(Omega0), n = 2 and 6: STTT roots and the exact orbits found from them",
    engines=("sttt", "exact"),
    quantity="number of Omega0 (1.75, 2.0, 2.5) whose first STTT root (the roots come in pairs +-A0, one orbit and "
             "its image one forcing period later) found no exact odd 4a-periodic orbit of its sign pattern",
    tolerance=0.0,
    reason="existence is structural: every STTT root on the existing branch must have its exact orbit nearby",
    run=_fig10_curves, seconds=28,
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
            tr = simulate_scipy(FIG11, [0, 0], [0.01, v2], t_end, 0.05, exc, model="eq14", rtol=1e-10, atol=1e-12)
            row[lab] = {"omega_f": wf, "max_x1": tr.amplitude(0), "max_x2": tr.amplitude(1),
                        "out_share_late": _modal_share(tr, FIG11, t_end / 2)}
            if lab == "2wp":
                shares["scipy-eq14"].append(row[lab]["out_share_late"])
                trajs[f"{name} scipy-eq14"] = tr
                full = simulate_scipy(FIG11, [0, 0], [0.01, v2], t_end, 0.05, exc, model="full", rtol=1e-10, atol=1e-12)
                shares["scipy"].append(_modal_share(full, FIG11, t_end / 2))
                if sim is not None:
                    mj = sim(FIG11, [0, 0], [0.01, v2], t_end, 0.05, exc, rig="parallelogram")
                    shares["mujoco"].append(_modal_share(mj, FIG11, t_end / 2))
                    trajs[f"{name} mujoco"] = mj
                    err = max(err, abs(shares["mujoco"][-1] - shares["scipy"][-1]))
                p0run = simulate_scipy(FIG11.replace(p=0), [0, 0], [0.01, v2], t_end, 0.05, exc, model="eq14",
                                       rtol=1e-10,
                                 atol=1e-12)
                row["2wp p=0"] = {"max_x1": p0run.amplitude(0), "out_share_late": _modal_share(p0run, FIG11, t_end / 2)}
        details[name] = row
    if sim is None:
        return Measurement(skipped=why, details=details, trajectories=trajs)
    claim_values = {k: min(v) for k, v in shares.items() if v}
    details["out_share_late"] = shares
    return Measurement(measured=shares["mujoco"], expected=shares["scipy"], error=err, claim_values=claim_values,
                       details=details, trajectories=trajs)


FIG11_CLAIM = Claim(text="in both cases in-phase motion is always transformed to out-of-phase motion", lo=0.5,
                     hi=1.0, unit=0.1,
                     wording="out-of-phase mode holds at least half of the modal energy late in the run")
register(Case(
    id="fig11.parametric-histories", figure="Fig. 11",
    title="parametric excitation from rest, first and second mode (omega_f = 2 omega_p, p = 6): modal content",
    engines=("mujoco", "scipy", "scipy-eq14"),
    quantity="out-of-phase share of the modal energy over t in [33, 66], MuJoCo against scipy full equations "
             "(theta0 = 0.02); claim value: the smaller share of the two excitations",
    tolerance=claim_tolerance(FIG11_CLAIM),
    reason=f"{CLAIM_RULE}: the threshold, one half of the modal energy, is stated to 0.1 (the runs saturate at "
           "the walls and turn irregular, so only window statistics are comparable)",
    run=_fig11,
    claim=FIG11_CLAIM, seconds=54,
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
    var = lambda v: (max(v) - min(v)) / max(v)
    vs, ve = var(sttt_big), var(exact_big)
    curves = {"sttt A01": (Ws, np.array(sttt_big)), "exact x1(a)": (Ws, np.array(exact_big)),
              "sttt x1hat": (Ws, np.array(first_order))}
    return Measurement(measured=vs, expected=ve, error=abs(vs - ve), claim_values={"sttt": vs, "exact": ve},
                       details={"omega2": w2, "rows": rows, "variation_first_order_amplitude": var(first_order)},
                       curves=curves, axes=("Omega0 (per unit t_bar)", "pendulum amplitude (x1 = theta/theta0)"))


FIG12_CLAIM = Claim(text="n = 6 gives an almost vertical out-of-phase curve for Omega0 > omega2: the pendulum "
                          "amplitude becomes almost fixed", lo=0.0, hi=0.10, unit=0.1,
                     wording="'almost fixed': varies by at most 10 % over Omega0 in [1.1 omega2, 2 omega2]")
register(Case(
    id="fig12.lateral-out-of-phase", figure="Fig. 12",
    title="lateral saw-tooth forcing, n = 6: the large out-of-phase amplitude for Omega0 in [1.1, 2] omega2",
    engines=("sttt", "exact"),
    quantity="relative variation (max - min)/max of the large out-of-phase pendulum amplitude over the range: "
             "STTT A01 against the exact undamped orbits' x1(a)",
    tolerance=claim_tolerance(FIG12_CLAIM),
    reason=f"{CLAIM_RULE}: the threshold, a 10 % variation, is stated to 0.1",
    run=_fig12, quick=True,
    claim=FIG12_CLAIM, seconds=48,
))
