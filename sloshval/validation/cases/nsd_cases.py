"""The NSD side of the validity map (``sloshval.theory.equivalent_oscillator``) against an engine where both are
exact: the equivalent oscillator with its hardening and damping frozen is a linear pendulum on the rods.

With kappa = 1 (both branches, exponent 0), a fixed zeta and m_d the tank pendulum's m, the NSD oscillator's
frequency kappa omega_w is the tank pendulum's sqrt(g/l) (the tank table takes omega_w of eq. N2 for it,
docs/tank.md) and its equations (N4) are eqs. (8)-(9) of the pendulum without walls (beta = 0), linearised. The
case computes the map's NSD side (``sloshval.validity.core.nsd_side``: the field's amplitude read from the
scenario's excitation, the rig from its [rig] and [tank]) and holds it to the scipy engine's steady first harmonic
of X = L sin(phi) on the full nonlinear equations, from rest, after the slowest mode's transient has fallen below
1e-10 (its decay rate from the eigenvalues of the damped linear system).

What is left is the linearisation: sin, cos and the velocity-squared terms of (8)-(9) differ from their linear
parts by a relative eps <= 2 (theta_m + phi_m)^2 (theta_m, phi_m the closed form's amplitudes), so the steady
response differs by at most Q eps, Q = ||D^-1|| ||K + omega^2 |M||| the amplification of the dynamic stiffness D
at the point (first-order perturbation). That bound is the tolerance of each point; the error must also scale
as the square of the forcing (doubling F multiplies it by 4): an error of the closed form itself would not.

``python -m sloshval.validation.cases.nsd_cases`` prints the checks of the formula that can be made without the
paper's text (docs/validity.md): its two kappa branches at the break, its hardening and its damping against the
liquid engine on the shake table.
"""

from __future__ import annotations

import math

import numpy as np

from sloshval.validation.cases import Case, Check, Measurement, register

NSD_DEPTH = 0.05  #: m, the fill of the case (h/a = 0.05)
NSD_DELTA1 = 0.1  #: the pendulum's damping (zeta 0.049): the slowest transient decays at 0.094 /s
NSD_FORCING = 0.002  #: m/s^2, and twice it for the F^2 scaling (phi up to 2e-3 rad, theta up to 2e-3 rad)
NSD_OMEGAS = (1.5, 1.75, 2.2, 2.6)  #: rad/s: below, at the first coupled resonance (1.72 rad/s), between, above
NSD_QUICK_OMEGAS = (1.75, 2.6)
NSD_SAMPLES, NSD_MEASURED = 64, 4  #: samples per forcing period, periods measured
NSD_TRANSIENT = 1e-10  #: what the slowest free mode has decayed to when the measurement starts
RATIO_BAND = (3.6, 4.4)  #: err(2F)/err(F)


def _run(quick: bool) -> Measurement:
    import pandas as pd  # noqa: PLC0415  (defers pandas: the map's point table)

    from sloshval.core.resources import model_file  # noqa: PLC0415  (kept beside its one use)
    from sloshval.engines.scipy import simulate_scipy  # noqa: PLC0415  (defers scipy)
    from sloshval.inputs.scenario import load_scenario  # noqa: PLC0415  (kept beside its one use)
    from sloshval.sweeps.paths import canonical_path, set_value  # noqa: PLC0415  (kept beside its one use)
    from sloshval.theory import equivalent_oscillator as eo  # noqa: PLC0415  (kept beside its one use)
    from sloshval.validity.core import _at_fill, nsd_side  # noqa: PLC0415  (the map loads the sweep machinery)

    base = load_scenario(model_file("scenarios", "validity-shallow-tank.toml"))
    sc = _at_fill(base, NSD_DEPTH, {"beta": 0.0, "delta1": NSD_DELTA1})
    p = sc.physical
    m_liq = float(sc.tank["model"]["m_liquid"])
    w_d = math.sqrt(p.g / p.l)
    zeta = p.d / (2.0 * p.m * p.l**2 * w_d)  # the bob's damping d theta' as 2 zeta m w_d z' in z = l theta
    frozen = eo.NSDCoefficients(kappa_low=(1.0, 0.0), kappa_high=(1.0, 0.0), zeta=(zeta, 0.0))
    Mm = np.array([[p.M, p.m], [p.m, p.m]])
    Km = np.diag([(p.k - p.M * p.g * p.L) / p.L**2, p.m * w_d**2])
    Cm = np.diag([p.c / p.L**2, 2.0 * zeta * p.m * w_d])
    state = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(Mm, Km), -np.linalg.solve(Mm, Cm)]])
    sigma = -float(np.max(np.linalg.eigvals(state).real))
    settle_s = math.log(1.0 / NSD_TRANSIENT) / sigma
    op, ap = canonical_path(sc, "excitation.omega"), canonical_path(sc, "excitation.amplitude")
    omegas = NSD_QUICK_OMEGAS if quick else NSD_OMEGAS
    rows = []
    for F in (NSD_FORCING, 2.0 * NSD_FORCING):
        grid = pd.DataFrame({"direction": ["up"] * len(omegas), op: list(omegas), ap: [F] * len(omegas)})
        closed = nsd_side(sc, NSD_DEPTH, grid, op, ap, frozen, p.m)
        for w in omegas:
            pt = closed[("up", w, F)]
            T = 2.0 * math.pi / w
            periods = math.ceil(settle_s / T)
            t = (periods * NSD_SAMPLES + np.arange(NSD_MEASURED * NSD_SAMPLES)) * T / NSD_SAMPLES
            point = set_value(set_value(sc, ap, F), op, w)
            ts = p.time_scale
            tr = simulate_scipy(point.params, (0.0, 0.0), (0.0, 0.0), float(t[-1]) * ts, excitation=point.excitation,
                                scale=point.scale, rtol=1e-11, atol=1e-14, t_eval=t * ts)
            X = p.L * np.sin(p.theta0 * tr.x[:, 1])
            c = complex(np.sum(X * np.exp(-1j * w * t)) * 2.0 / t.size)  # whole periods: the exact first harmonic
            D = Km - w * w * Mm + 1j * w * Cm
            Q = float(np.linalg.norm(np.linalg.inv(D), 2) * np.linalg.norm(Km + w * w * np.abs(Mm), 2))
            eps = 2.0 * (pt.X / p.L + pt.z / p.l) ** 2
            err = abs(abs(c) / pt.X - 1.0)
            dphase = abs((np.angle(c) - pt.phase + math.pi) % (2 * math.pi) - math.pi)
            rows.append({"F": F, "omega": w, "X_closed_m": pt.X, "X_scipy_m": abs(c), "rel_error": err,
                         "phase_error_rad": float(dphase), "bound": Q * eps, "Q": Q, "eps": eps,
                         "converged": pt.converged})
    small = [r for r in rows if r["F"] == NSD_FORCING]
    ratios = [next(s["rel_error"] for s in rows if s["F"] != NSD_FORCING and s["omega"] == r["omega"]) / r["rel_error"]
              for r in small]
    per_point = tuple(Check(f"max(amplitude, phase) error at omega {r['omega']:g} rad/s, F {r['F']:g} m/s^2",
                            max(r["rel_error"], r["phase_error_rad"]), r["bound"],
                            f"the linearisation's bound Q eps at this point (Q {r['Q']:.3g}, eps {r['eps']:.3g})")
                      for r in rows)
    checks = (Check("every closed-form point converged", float(sum(not r["converged"] for r in rows)), 0.0,
                    "kappa and zeta are constants here: the damped iteration closes in on the one fixed point "
                    "by the relaxation factor each step"),
              Check("smallest err(2F)/err(F)", min(ratios), RATIO_BAND[0], "the error is the linearisation's, "
                    "O(F^2): doubling F multiplies it by 4, to O(eps) ~ 1e-4 and the engine's 1e-11; an error of "
                    "the closed form itself does not grow with F and pulls the ratio towards 1", relation=">="),
              Check("largest err(2F)/err(F)", max(ratios), RATIO_BAND[1], "the same, from above"), *per_point)
    worst = max(max(r["rel_error"], r["phase_error_rad"]) for r in small)
    return Measurement(measured=max(r["rel_error"] for r in small), expected=0.0, error=worst, checks=checks,
                       details={"points": rows, "ratios": ratios, "zeta": zeta, "omega_d": w_d, "m_d": p.m,
                                "m_liquid": m_liq, "slowest_decay_per_s": sigma, "settle_s": settle_s})


register(Case(
    id="validity.nsd-harmonic-balance", figure="validity: the NSD side",
    title="the NSD side of the validity map with kappa = 1 and a fixed zeta is the linear pendulum on the rods: its "
          "closed-form steady amplitude and phase against the scipy engine's (beta = 0), small amplitude",
    engines=("scipy",),
    quantity=f"max over omega of max(|X_closed/X_scipy - 1|, |phase difference| [rad]), h = {NSD_DEPTH:g} m, "
             f"delta1 = {NSD_DELTA1:g}, F = {NSD_FORCING:g} m/s^2, omega {', '.join(f'{w:g}' for w in NSD_OMEGAS)} "
             f"rad/s; each point at F and {2 * NSD_FORCING:g} m/s^2 also held to its own bound Q eps (the checks)",
    tolerance=1.4e-3,
    reason="the two differ by the linearisation alone, at most Q eps, eps = 2 (theta_m + phi_m)^2 the relative size "
           "of the neglected terms and Q the amplification of the dynamic stiffness at the point: 1.35e-3 at the "
           "resonance (1.75 rad/s: Q 25.8, eps 5.2e-5), the largest of the points' bounds at this F (the smallest "
           "3.2e-6, at 2.6 rad/s: those are the checks); the transient is 1e-10 of its start when the measurement "
           "begins",
    run=_run, quick=True, seconds=20,
))


# ------------------------------------------------------------------ the formula against the liquid engine's table
CHECK_AMPLITUDES = (0.003, 0.01, 0.02)  #: A/a of the shake table (the hardening case's two and one between)
CHECK_RATIOS = (0.95, 1.04, 1.11)  #: omega/omega1: below, at the small-amplitude peak, at the large-amplitude one
CHECK_PERIODS, CHECK_LAST, CHECK_SAMPLES = 60, 10, 200  #: periods run, the last ones measured, samples a period


def nsd_peak_ratio(lam: float, coefficients=None, depth: float = 0.05, length: float = 1.0, g: float = 9.81) -> float:
    """omega/omega1 (omega1 = pi sqrt(g h)/a, shallow water's, as the liquid's hardening case) of the peak of the
    NSD oscillator's relative displacement |z| on a shake table X = A sin(omega t), A = lam a: the maximum over
    omega of omega^2 A / |omega_d^2 - omega^2 + 2 i zeta omega_d omega| (z'' + 2 zeta omega_d z' + omega_d^2 z =
    -X''; the first mode's wall elevation is proportional to z)."""
    from sloshval.theory import equivalent_oscillator as eo  # noqa: PLC0415  (kept beside its one use)

    c = eo.YU_1999 if coefficients is None else coefficients
    omega1 = math.pi * math.sqrt(g * depth) / length
    wd = c.kappa(lam) * eo.sloshing_frequency(length, depth, g)
    zeta = c.zeta_d(lam)
    r = np.linspace(0.8, 1.4, 60001)
    w = r * omega1
    return float(r[np.argmax(w**2 / np.abs(wd**2 - w**2 + 2j * zeta * wd * w))])


def shake_table_dissipation(lam: float, ratio: float, cells: int = 80) -> tuple[float, float, float]:
    """(the liquid's dissipation per cycle over the last CHECK_LAST periods [J], the same over the CHECK_LAST before
    (its steadiness), the NSD oscillator's at the same A/a and omega) on the shake table X = A sin(omega t) of the
    liquid cases' tank (a = 1 m, h = 0.05 m, 50 kg). The liquid's: the table's work -int F X' dt (F the liquid's
    force on the tank, each output interval's mean) less the change of the liquid's energy in the laboratory frame
    (the tank-frame energy plus X' times the change of the relative momentum, X' equal at both ends). The
    oscillator's: pi c_d omega |z|^2, c_d = 2 zeta m_d omega_d, m_d the whole liquid."""
    from sloshval.engines.liquid.coupled import LiquidTank, ShakeTable, integrate  # noqa: PLC0415  (the liquid)
    from sloshval.theory import equivalent_oscillator as eo  # noqa: PLC0415  (kept beside its one use)

    a, width, h, rho, g, height = 1.0, 1.0, 0.05, 1000.0, 9.81, 0.2
    m_liq = rho * a * width * h
    w = ratio * math.pi * math.sqrt(g * h) / a
    T, X0 = 2 * math.pi / w, lam * a
    t_out = np.arange(CHECK_PERIODS * CHECK_SAMPLES + 1) * T / CHECK_SAMPLES
    s = integrate(LiquidTank(a, width, h, rho, cells, "roe", "mc", g),
                  ShakeTable(lambda t: X0 * math.sin(w * t), rate=lambda t: X0 * w * math.cos(w * t)), t_out,
                  height=height)
    col = s.columns
    per = []
    for k0 in (CHECK_PERIODS - 2 * CHECK_LAST, CHECK_PERIODS - CHECK_LAST):
        i0, i1 = k0 * CHECK_SAMPLES, (k0 + CHECK_LAST) * CHECK_SAMPLES
        work = -float(np.sum(col["force_mean"][i0 + 1:i1 + 1] * np.diff(col["X"][i0:i1 + 1])))
        d_energy = float(col["energy"][i1] - col["energy"][i0]
                         + col["X_dot"][i1] * (col["momentum"][i1] - col["momentum"][i0]))
        per.append((work - d_energy) / CHECK_LAST)
    c = eo.YU_1999
    wd, zeta = c.kappa(lam) * eo.sloshing_frequency(a, h, g), c.zeta_d(lam)
    z = w * w * X0 / abs(wd * wd - w * w + 2j * zeta * wd * w)
    return per[1], per[0], math.pi * 2.0 * zeta * m_liq * wd * w * z * z


def main() -> None:
    """The numbers of docs/validity.md's NSD paragraph: the branches at the break, the hardening, the dissipation."""
    from sloshval.theory import equivalent_oscillator as eo  # noqa: PLC0415  (kept beside its one use)

    c = eo.YU_1999
    print(f"kappa at the break Lambda = {c.kappa_break:g}: low branch {c.kappa(c.kappa_break):.6f}, high branch "
          f"{c.kappa_high[0] * c.kappa_break ** c.kappa_high[1]:.6f}, relative difference {c.break_mismatch():.3e}")
    for lam in (0.003, 0.02):
        print(f"A/a = {lam:g}: kappa {c.kappa(lam):.4f}, zeta {c.zeta_d(lam):.4f}, NSD peak of |z| at omega/omega1 "
              f"= {nsd_peak_ratio(lam):.4f}")
    for lam in CHECK_AMPLITUDES:
        for ratio in CHECK_RATIOS:
            liq, before, nsd = shake_table_dissipation(lam, ratio)
            print(f"A/a = {lam:g}, omega/omega1 = {ratio:g}: liquid {liq:.4g} J a cycle (the 10 periods before: "
                  f"{before:.4g}), NSD {nsd:.4g} J, NSD/liquid {nsd / liq:.3g}")
    liq, _, nsd = shake_table_dissipation(0.003, 1.04, cells=160)
    print(f"A/a = 0.003, omega/omega1 = 1.04 on 160 cells: liquid {liq:.4g} J a cycle, NSD/liquid {nsd / liq:.3g}")


if __name__ == "__main__":
    main()
