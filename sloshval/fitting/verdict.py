"""The verdicts of a fit: statistics at the optimum (covariance, intervals, correlation,
singular values), per-parameter identifiability with its reason, the combinations that a
near-null direction leaves determined, and n's verdict from its BIC margin.

What is reported
----------------
At the optimum, with r the weighted residuals (N of them), J their Jacobian (forward
differences, one batch) and p the number of fitted parameters:
s^2 = r.r/(N - p) (the residual variance: it rescales the noise estimates, so that a wrong
estimate does not make the intervals wrong), Cov = s^2 (J^T J)^-1, stderr = sqrt(diag Cov), and
the 95 % interval estimate +- t_(0.975, N-p) stderr. The half-widths and Cov come from
``mujoco.sysid.calculate_intervals``, which evaluates exactly this (an eigen-decomposition of
J^T J, numerically null eigen-directions giving infinite half-widths), applied to the
Jacobian scaled column by column to relative units for conditioning. The correlation matrix
is Cov normalised, the singular values those of that scaled Jacobian.

Verdicts (per parameter): ``not identifiable`` when the 95 % half-width exceeds the estimate
itself (the data cannot tell the value from zero or from twice it), ``weakly identified``
when it exceeds ``WEAK_FRACTION`` of it, ``identified`` otherwise; each with a reason. n is
judged by its BIC margin over the next best n (Kass and Raftery's scale: > 10 very strong,
2-10 positive, < 2 not worth more than a bare mention). A pair of parameters that the data
see only through one combination (a near-null singular direction and |correlation| near 1)
is reported with that combination, x_i x_j^e, e measured from the Jacobian, and its interval.

Goodness of fit first (``goodness_of_fit``): identifiability means something only for a model
that fits. For each signal s, chi2_s = (residual RMS_s / noise estimate_s)^2, the mean squared
weighted residual, is near 1 when the model explains the record down to its noise. Above
``CHI2_MAX`` the model does not fit: no parameter (nor n) is then ``identified``, every verdict
is ``not identifiable`` with the reason, and the result says so. An estimate on a bound of its
box (``at_bound``) is ``not identifiable`` too: the best fit lies at or beyond the bound, so the
linearised interval there is no measurement of it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["statistics", "identifiability", "bic", "goodness_of_fit", "joint_goodness_of_fit", "at_bound",
           "joint_residual_structure",
           "VERDICTS", "WEAK_FRACTION", "BIC_STRONG", "BIC_WEAK", "NULL_RATIO", "NULL_SHARE", "CHI2_MAX", "BOUND_TOL",
           "residual_structure", "structure_lines", "PHASE_BINS", "X1_EDGES"]

VERDICTS = ("identified", "weakly identified", "not identifiable")
#: a 95 % half-width above this fraction of the estimate makes a parameter `weakly identified`
WEAK_FRACTION = 0.2
#: BIC margins (Kass & Raftery 1995): above STRONG the chosen n is identified, below WEAK it is not
BIC_STRONG, BIC_WEAK = 10.0, 2.0
#: relative singular value below which a direction counts as unresolved by the data: there the
#: direction's own size is within a factor 10 of the finite-difference noise of the Jacobian's
#: columns (~1e-4 relative, ``core.FD_STEP``), so the linearised interval along it measures that noise
NULL_RATIO = 1e-3
#: share of a parameter in such a direction (a component of the unit singular vector in
#: ln-parameters) above which the parameter is part of it: b/theta0^11 gives theta0 a share 1/sqrt(122) = 0.09
NULL_SHARE = 0.02
#: the largest chi2_s = (residual RMS / noise estimate)^2 of a signal for a model that fits. When it
#: fits, chi2_s is 1 within the scatter of the noise estimate (a median of N second differences:
#: relative sd of sigma^2 about 1.2/sqrt(N), 0.15 at N = 60, the shortest record a fit accepts at
#: dt = 0.1) and of chi2 itself (sqrt(2/N), 0.18): 2 lies three of those combined above 1, and it
#: flags a systematic misfit as large as the noise (chi2 = 1 + (misfit RMS/noise)^2). Measured on
#: the fit validation records: 0.77-1.16 (docs/fit.md); beta left 1.5x wrong: 106
CHI2_MAX = 2.0
#: an estimate within this fraction of its box's width from a bound is on that bound (the
#: optimiser's steps end there: its xtol is 1e-6 in the scaled variables)
BOUND_TOL = 1e-6


def goodness_of_fit(residual_rms: dict, noise: dict) -> dict:
    """Whether the model fits the record: chi2_s = (residual RMS / noise)^2 per signal against
    ``CHI2_MAX`` (see the module docstring). {"chi2": {signal: value}, "threshold", "fits", "reason"}."""
    chi2 = {s: float((residual_rms[s] / noise[s]) ** 2) for s in residual_rms}
    bad = {s: v for s, v in chi2.items() if not v <= CHI2_MAX}
    shown = ", ".join(f"{s} {v:.3g}" for s, v in chi2.items())
    if bad:
        reason = (f"the model does not fit the record: (residual RMS / noise estimate)^2 is {shown} (above "
                  f"{CHI2_MAX:g} for {', '.join(bad)}); the residuals are not noise, so no interval or verdict "
                  f"of a parameter is a measurement (check the parameters that are not fitted, the initial state, "
                  f"the excitation and the units)")
    else:
        reason = f"the model fits the record: (residual RMS / noise estimate)^2 is {shown} (<= {CHI2_MAX:g})"
    return {"chi2": chi2, "threshold": CHI2_MAX, "fits": not bad, "reason": reason}


def joint_goodness_of_fit(records) -> dict:
    """Whether the model fits every record of a joint fit: ``records`` [(name, goodness_of_fit of that record,
    samples), ...]. ``chi2`` per signal over all records (the mean squared weighted residual, each record's chi2
    counted by its samples); the model fits only when it fits each record (every record's chi2_s <= ``CHI2_MAX``):
    one record missed is a misfit, not diluted by the records that fit. The reason names the records missed."""
    total, count = {}, {}
    for _, g, samples in records:
        for s, v in g["chi2"].items():
            total[s] = total.get(s, 0.0) + v * samples
            count[s] = count.get(s, 0) + samples
    chi2 = {s: total[s] / count[s] for s in total}
    shown = ", ".join(f"{s} {v:.3g}" for s, v in chi2.items())
    bad = [(name, s, v) for name, g, _ in records for s, v in g["chi2"].items() if not v <= CHI2_MAX]
    if bad:
        where = "; ".join(f"{name} ({s} {v:.3g})" for name, s, v in bad)
        reason = (f"the model does not fit the records: (residual RMS / noise estimate)^2 over all {len(records)} "
                  f"records is {shown}, and above {CHI2_MAX:g} on {where}; the residuals are not noise, so no "
                  f"interval or verdict of a parameter is a measurement (check the parameters that are not fitted, "
                  f"the initial state, each record's excitation and the units)")
    else:
        top = max(v for _, g, _ in records for v in g["chi2"].values())
        reason = (f"the model fits the records: (residual RMS / noise estimate)^2 over all {len(records)} records "
                  f"is {shown}, at most {top:.3g} on one record (<= {CHI2_MAX:g})")
    return {"chi2": chi2, "threshold": CHI2_MAX, "fits": not bad, "reason": reason,
            "records": [{"data": name, "chi2": dict(g["chi2"]), "fits": g["fits"]} for name, g, _ in records]}


def at_bound(names, x_hat, lo, hi) -> dict:
    """name -> "lower" or "upper" for each estimate on a bound of its box (``BOUND_TOL``)."""
    out = {}
    for name, x, a, b in zip(names, x_hat, lo, hi):
        tol = BOUND_TOL * (b - a)
        if x <= a + tol:
            out[name] = ("lower", float(a))
        elif x >= b - tol:
            out[name] = ("upper", float(b))
    return out


def statistics(names, x_hat, r, J, profile_n) -> dict:
    """At the optimum x_hat (r its weighted residuals, J their Jacobian in the parameters): the
    estimates, covariance, 95 % half-widths and intervals, correlation and singular values."""
    from mujoco import sysid  # noqa: PLC0415  (defers mujoco, scipy, matplotlib)

    p = len(names)
    N = r.size
    dof = N - p - (1 if profile_n else 0)
    d = np.where(np.abs(x_hat) > 0, np.abs(x_hat), 1.0)
    Js = J * d[None, :]  # relative units: column j is dr/d(ln x_j)
    # calculate_intervals takes N - p degrees of freedom itself; the profiled n removes one more,
    # which moves s^2 by 1/(N - p) relative (N is in the hundreds at least): not corrected
    Sigma_s, half_s = sysid.calculate_intervals([r], Js, alpha=0.05)
    s2 = float(r @ r / (N - p))
    cov = Sigma_s * np.outer(d, d)
    half = np.asarray(half_s) * d
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    sv = np.linalg.svd(Js, compute_uv=False)
    _, _, Vt = np.linalg.svd(Js, full_matrices=False)
    return {
        "estimates": dict(zip(names, x_hat.tolist())),
        "stderr": dict(zip(names, se.tolist())),
        "half": half, "se": se, "cov_arr": cov, "Js": Js, "Vt": Vt, "sv": sv, "s2": s2, "dof": dof,
        "intervals": {k: (float(x - h), float(x + h)) for k, x, h in zip(names, x_hat, half)},
        "correlation": {a: {b: float(corr[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)},
        "covariance": {a: {b: float(cov[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)},
        "singular_values": sv.tolist(),
    }


_WALL = {"beta", "b"}


def bic(cost: float, N: int, k: int) -> float:
    """The Bayesian information criterion N ln(RSS/N) + k ln N (RSS = cost, k fitted parameters)."""
    return N * math.log(max(cost, 1e-300) / N) + k * math.log(N)


def identifiability(names, x_hat, st, x1max, family, profile_n, profile, n, params, gof=None, bounded=None):
    """(verdicts, reasons, combinations): per parameter (and n when profiled), one of ``VERDICTS``
    with its reason, and the combinations x_i x_j^e that the near-null directions leave determined.
    ``gof`` (``goodness_of_fit``) and ``bounded`` (``at_bound``) overrule: a model that does not fit
    or an estimate on a bound is never identified."""
    from scipy import special  # noqa: PLC0415  (defers scipy)

    verdicts, reasons, combos = {}, {}, {}
    half, sv, Vt = st["half"], st["sv"], st["Vt"]
    corr = st["correlation"]
    rel_sv = sv / sv[0] if sv.size and sv[0] > 0 else sv
    null_dirs = [Vt[i] for i in range(len(sv)) if rel_sv[i] < NULL_RATIO]
    partners = {}
    for v in null_dirs:
        big = [names[j] for j in np.argsort(-np.abs(v)) if abs(v[j]) > NULL_SHARE]
        for a in big:
            partners.setdefault(a, set()).update(b for b in big if b != a)
    # the wall force at the record's largest |x1| against its value at the wall: below 1 % the
    # record stays off the walls and the wall law barely acts
    walls_missed = x1max ** (2 * n - 1) < 0.01
    wall_note = (f"the record stays off the walls (max |x1| = {x1max:.3g}), so the wall force "
                 f"{'beta' if family == 'dimensionless' else 'b'} x1^(2n-1) stays below {x1max ** (2 * n - 1):.2g} "
                 f"of its value at the wall and n barely acts")
    dof = max(st["dof"], 1)
    tq = float(special.stdtrit(dof, 0.975))
    for j, name in enumerate(names):
        x, h = float(x_hat[j]), float(half[j])
        rel = h / abs(x) if x != 0 else math.inf
        if rel > 1.0 or (name in partners and partners[name]):
            verdict = "not identifiable"
        elif rel > WEAK_FRACTION:
            verdict = "weakly identified"
        else:
            verdict = "identified"
        why = f"95 % half-width {h:.3g} is {rel:.3g} of the estimate" if math.isfinite(rel) else \
            "the 95 % interval is unbounded (a null direction of J^T J)"
        if verdict == "identified":
            why += f" (<= {WEAK_FRACTION:g})"
        elif verdict == "weakly identified":
            why += f" (> {WEAK_FRACTION:g}, <= 1)"
        else:
            why += " (> 1: the data cannot tell it from zero or from twice its value)"
        if name in partners and partners[name]:
            others = sorted(partners[name])
            why = why.split(" (")[0] + " (read off a null direction: not a measurement)"

            why += f"; the data see it only together with {', '.join(others)} (a singular value " \
                   f"{rel_sv[-1]:.2g} of the largest; correlation " \
                   f"{', '.join(f'{corr[name][o]:+.5f}' for o in others)})"
        if name in _WALL and walls_missed:
            why += "; " + wall_note
        verdicts[name] = verdict
        reasons[name] = why
    _combinations(names, x_hat, st, null_dirs, rel_sv, tq, reasons, combos)
    if profile_n:
        verdicts["n"], reasons["n"] = _n_verdict(profile, n, walls_missed, wall_note)
    for name, (side, value) in (bounded or {}).items():
        verdicts[name] = "not identifiable"
        reasons[name] = (f"the estimate is on its {side} bound {value:.6g}: the best fit lies at or beyond it, so "
                         f"its interval is no measurement (widen --bounds {name}=LO:HI); was: {reasons[name]}")
    if gof is not None and not gof["fits"]:
        for name in verdicts:
            verdicts[name] = "not identifiable"
            reasons[name] = f"{gof['reason'].split(':')[0]} (see chi2); was: {reasons[name]}"
    return verdicts, reasons, combos


def _combinations(names, x_hat, st, null_dirs, rel_sv, tq, reasons, combos) -> None:
    """The combination a pair is seen through: x_i x_j^e, with e from the pair's null direction
    (into ``combos``; each member's reason says so)."""
    seen = set()
    for v in null_dirs:
        big = [j for j in np.argsort(-np.abs(v)) if abs(v[j]) > NULL_SHARE]
        if len(big) != 2:
            continue
        i, j = sorted(big)
        key = (names[i], names[j])
        if key in seen:
            continue
        seen.add(key)
        e_measured = -v[i] / v[j]  # u = (1, e) is orthogonal to the null direction (v_i, v_j) in ln-space
        # the exponent is read off a finite-difference Jacobian (~1e-3 relative); within 1 % of an
        # integer it is taken as that integer, since an error of 1e-3 in it moves x_i x_j^e by
        # 1e-3 ln(x_j): more than the combination's own uncertainty when x_j is far from 1
        e = float(round(e_measured)) if abs(e_measured - round(e_measured)) <= 0.01 * abs(e_measured) else e_measured
        u = np.zeros(len(names))
        u[i], u[j] = 1.0, e
        # variance of u.ln(x) from the pseudo-inverse that leaves the null directions out
        Js = st["Js"]
        JtJ_pinv = np.linalg.pinv(Js.T @ Js, rcond=NULL_RATIO**2)
        var = st["s2"] * float(u @ JtJ_pinv @ u)
        lv = math.log(abs(x_hat[i])) + e * math.log(abs(x_hat[j]))
        sd = math.sqrt(max(var, 0.0))
        label = f"{names[i]}*{names[j]}^({e:.4g})"
        combos[label] = {"of": [names[i], names[j]], "exponent": e, "exponent_measured": float(e_measured),
                         "estimate": math.exp(lv), "stderr": math.exp(lv) * sd,
                         "interval": [math.exp(lv - tq * sd), math.exp(lv + tq * sd)],
                         "relative_singular_value": float(rel_sv[-1])}
        for nm in (names[i], names[j]):
            reasons[nm] += f"; the combination {label} = {math.exp(lv):.6g} is determined " \
                           f"(95 % [{math.exp(lv - tq * sd):.6g}, {math.exp(lv + tq * sd):.6g}])"


def _n_verdict(profile, n, walls_missed, wall_note) -> tuple[str, str]:
    """n's verdict and reason from its BIC margin over the next best n of the profile."""
    others = sorted(e["delta_bic"] for e in profile if e["n"] != n)
    margin = others[0] if others else 0.0
    if len(profile) < 2:
        verdict, why = "not identifiable", "only one n was tried"
    elif margin > BIC_STRONG:
        verdict, why = "identified", f"BIC margin {margin:.3g} over the next n (> {BIC_STRONG:g})"
    elif margin > BIC_WEAK:
        verdict, why = "weakly identified", f"BIC margin {margin:.3g} over the next n ({BIC_WEAK:g}-{BIC_STRONG:g})"
    else:
        verdict, why = "not identifiable", f"BIC margin {margin:.3g} over the next n (< {BIC_WEAK:g})"
    if walls_missed:
        why += "; " + wall_note
    return verdict, why


#: phase bins of the cycle (30 degrees each) and |x1| bins of the residual's structure
PHASE_BINS = 12
X1_EDGES = (0.0, 0.5, 0.8, 0.95, 1.05, math.inf)


def residual_structure(record, fitted: dict, noise: dict, x1) -> dict:
    """Where the model misses, not an average: per signal, the mean squared weighted residual
    chi2 = mean(((model - data)/sigma)^2) in bins

    * of the phase of the cycle: the phase of the fitted signal's analytic signal (its Hilbert transform about
      its mean; 0 at a positive maximum, pi/2 falling through the mean, so a bore striking at the turn of
      the motion shows near 0 and pi), ``PHASE_BINS`` bins;
    * of the fitted model's |x1| at the record's times (``X1_EDGES``): near and past the walls (|x1| >= 0.95)
      against the free flight between them.

    Each bin has its sample count; a bin with fewer than 3 samples gives no chi2 (None). ``worst`` names the
    bin of each kind with the largest chi2 and its ratio to the signal's chi2 over the whole record."""
    return _binned({s: [sample] for s, sample in _structure_samples(record, fitted, noise, x1).items()})


def joint_residual_structure(parts) -> dict:
    """``residual_structure`` over several records together: ``parts`` [(record, fitted, noise, x1), ...]; each
    sample is binned by its own record's phase and |x1| and weighted by its own record's noise, the bins pooled
    over the records (a signal over the records that have it). One record gives ``residual_structure``'s."""
    pooled = {}
    for record, fitted, noise, x1 in parts:
        for s, sample in _structure_samples(record, fitted, noise, x1).items():
            pooled.setdefault(s, []).append(sample)
    return _binned(pooled)


def _structure_samples(record, fitted: dict, noise: dict, x1) -> dict:
    """Per signal: (weighted residuals, phase bin index, |x1|) of each sample of one record."""
    from scipy.signal import hilbert  # noqa: PLC0415  (defers scipy)

    x1 = np.abs(np.asarray(x1, float))
    out = {}
    for s in record.names:
        w = (np.asarray(fitted[s], float) - record.signals[s]) / noise[s]
        y = np.asarray(fitted[s], float)
        phase = np.mod(np.angle(hilbert(y - np.mean(y))), 2 * math.pi)
        k = np.minimum((phase / (2 * math.pi) * PHASE_BINS).astype(int), PHASE_BINS - 1)
        out[s] = (w, k, x1)
    return out


def _binned(samples: dict) -> dict:
    out = {}
    for s, parts in samples.items():
        w, k, x1 = (np.concatenate([p[i] for p in parts]) for i in range(3))
        total = float(np.mean(w * w))
        phase_bins = []
        for b in range(PHASE_BINS):
            sel = k == b
            phase_bins.append({"deg": [b * 360 / PHASE_BINS, (b + 1) * 360 / PHASE_BINS], "samples": int(sel.sum()),
                               "chi2": float(np.mean(w[sel] ** 2)) if sel.sum() >= 3 else None})
        x1_bins = []
        for lo, hi in zip(X1_EDGES[:-1], X1_EDGES[1:]):
            sel = (x1 >= lo) & (x1 < hi)
            x1_bins.append({"abs_x1": [lo, hi], "samples": int(sel.sum()),
                            "chi2": float(np.mean(w[sel] ** 2)) if sel.sum() >= 3 else None})
        worst = {}
        for kind, bins in (("phase", phase_bins), ("abs_x1", x1_bins)):
            good = [b for b in bins if b["chi2"] is not None]
            if good:
                top = max(good, key=lambda b: b["chi2"])
                worst[kind] = {"bin": top["deg" if kind == "phase" else "abs_x1"], "chi2": top["chi2"],
                               "over_total": top["chi2"] / total if total > 0 else None}
        out[s] = {"chi2": total, "phase": phase_bins, "abs_x1": x1_bins, "worst": worst}
    return out


def structure_lines(structure: dict) -> list[str]:
    """The residual's structure (``residual_structure``) as text lines: chi2 by phase and by |x1|."""
    lines = []
    for s, d in structure.items():
        ph = " ".join("-" if b["chi2"] is None else f"{b['chi2']:.3g}" for b in d["phase"])
        lines.append(f"{s}: chi2 by phase of the cycle (30-degree bins from the positive maximum): {ph}")
        xs = ", ".join(f"[{b['abs_x1'][0]:g}, {b['abs_x1'][1]:g}) "
                       + ("-" if b["chi2"] is None else f"{b['chi2']:.3g}") + f" (n={b['samples']})"
                       for b in d["abs_x1"] if b["samples"])
        lines.append(f"{s}: chi2 by the model's |x1|: {xs}")
    return lines
