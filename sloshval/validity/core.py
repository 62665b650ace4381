"""The validity map of the pendulum-impact model against the liquid: fill x amplitude x frequency.

For every fill depth the scenario's tank is rebuilt at that depth and two stepped-sine sweeps run over the
same (frequency, amplitude) grid, up and down, with the sweep machinery (``sloshval.sweeps``: its chains,
its --out files and reuse, its process pool or Dask scheduler):

* the liquid: the engine ``shallow-water`` (the liquid, the tank and the rods, nothing of the pendulum);
* the model: a pendulum engine (``scipy`` by default) with the tank's pendulum at that fill (m, l and theta0
  of the tank table, the wall law and damping of [rig]) or with an identification from a file (theta0, beta,
  n, delta1 per fill: ``IDENTIFICATION_FORMAT``);
* the linear equivalent model: the same pendulum without its walls (beta = 0), a third sweep, so that what the
  wall term adds is measured, not assumed;
* the NSD oscillator: the amplitude-dependent equivalent tuned mass damper of the tuned-liquid-damper literature
  (``sloshval.theory.equivalent_oscillator``: Yu, Wakahara & Reed 1999) on the same linearised rods, in closed
  form per point (its steady harmonic response, the amplitude's fixed point started from the previous point's
  along each sweep, up and down as the others): no sweep machinery, nothing written to --out.

Each point of each sweep reports, over its measured window (whole forcing periods, after the settling ones):
the tank's largest |x2| (in SI: X = L sin(theta0 x2), each side with its own theta0), the phase of x2's first
harmonic against the forcing, and the largest force of the liquid on the tank (``liquid_force``: the same
formula, from positions, for both sides); the liquid's side also its largest elevation over the depth and
whether a bore ran (a jump of 5 % of the depth between neighbouring cells). Per point:

    amplitude_error = |X_model - X_liquid| / X_liquid,   force_error likewise,   phase_error = |wrap(dphi)| [rad]

and the regime of the liquid: ``linear`` (max |eta| < 0.1 h), ``nonlinear``, ``bore``, or ``roof`` (the liquid
reached the roof: refused by the engine, the point reported, not compared). The model holds at a point within
10 % (25 %) when both relative errors are within it.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from sloshval.core.errors import InputError
from sloshval.inputs.excitation.analytic import excitation_period
from sloshval.inputs.excitation.base import physical_force
from sloshval.inputs.liquid import DEPTH_LIMIT
from sloshval.inputs.scenario import Scenario, load_scenario
from sloshval.sweeps.core import sweep
from sloshval.sweeps.paths import Vary, canonical_path, parse_vary, set_value
from sloshval.tank.geometry import tank_tables
from sloshval.theory import equivalent_oscillator as eo

__all__ = ["validity_map", "ValidityResult", "MODEL_ENGINES", "SETTLE_PERIODS", "DRIFT_FLAG", "section_drift",
           "axis_text", "fill_values",
           "IDENTIFICATION_FORMAT",
           "load_identification",
           "point_errors", "LEVELS", "nsd_side", "harmonic_field"]

#: the pendulum engines a map may hold against the liquid
MODEL_ENGINES = ("scipy", "scipy-eq14", "mujoco-tree", "pinocchio-tree")
#: forcing periods each point settles from the previous one before it is measured. The sloshing mode is lightly
#: damped (the pendulum's delta1 = 0.02, the inviscid liquid's only losses its bores), so a step of the sweep leaves a
#: transient that decays over tens of periods: measured on the shipped map at h = 0.03 m, the tank's amplitudes at 10,
#: 30 and 40 periods differ from those at 80 by a median of 14.5 and 24.5 %, 4.7 and 5.1 %, 2.8 and 1.7 % (liquid and
#: model), and the share of
#: points within 10 % is 27 %, 47 %, 56 % against 64 % at 80 (docs/validity.md, Settling)
SETTLE_PERIODS = 40
#: a point whose Poincare section spreads by more than this share of its largest |x1| over the measured periods is
#: counted as not settled in the summary (``section_drift``): on the shipped map at h = 0.03 m the model's median
#: spread is 34 %, 4.0 % and 0.5 % after 10, 40 and 80 periods, the liquid's 30 %, 8.2 % and 2.4 %
DRIFT_FLAG = 0.05
#: the two error levels of the map
LEVELS = (0.10, 0.25)
#: the liquid's regime is "linear" below this largest elevation over the depth
LINEAR_ETA = 0.1
IDENTIFICATION_FORMAT = """{"tank": {"shape": "rectangular", "length": ..., "width": ..., "height": ...,
 "density": ...}, "fills": [{"fill_depth": 0.05, "theta0": ..., "beta": ..., "n": ..., "delta1": ...}, ...]}"""


@dataclass
class ValidityResult:
    """One map: its points (a pandas DataFrame), its summary, and what each fill ran."""

    points: object
    summary: dict
    fills: list = field(default_factory=list)


def axis_text(name: str, text: str) -> tuple:
    """The values of an axis given as text, 'v1,v2,...' or 'START:STOP:STEP' (the sweep's one syntax); a refusal
    names the option ``name`` and echoes the text."""
    if not text.strip():
        raise InputError(f"{name} is empty: give values 'v1,v2,...' or a range 'START:STOP:STEP'", name, text)
    try:
        return parse_vary(f"axis={text}").values
    except InputError as exc:
        why = str(exc).split(": ", 1)[1] if ": " in str(exc) else str(exc)
        raise InputError(f"{name} {text!r}: {why}", name, text) from None


def _values(name: str, text_or_values) -> tuple:
    if isinstance(text_or_values, str):
        return axis_text(name, text_or_values)
    values = tuple(float(v) for v in text_or_values)
    if not values:
        raise InputError(f"{name} is empty: give at least one value")
    return values


def fill_values(fill_depths) -> tuple:
    """The fill depths of ``--fill-depths`` (text or values), unchecked beyond being numbers."""
    return _values("--fill-depths", fill_depths)


def load_identification(path, scenario: Scenario) -> dict:
    """fill depth -> {theta0, beta, n, delta1} from an identification file (``IDENTIFICATION_FORMAT``), refused when
    it describes another tank than ``scenario``'s."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as exc:
        raise InputError(f"--identification {os.fspath(path)!r}: cannot read it: {exc.strerror or exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"--identification {os.fspath(path)!r}: not valid JSON: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("tank"), dict) or not isinstance(data.get("fills"), list):
        raise InputError(f"--identification {os.fspath(path)!r}: expected {IDENTIFICATION_FORMAT}")
    ours = scenario.tank["tables"]["tank"]
    for key in ("shape", "length", "width", "height", "density"):
        default = 1000.0 if key == "density" else None  # water, as the [tank] table's own default
        mine, theirs = ours.get(key, default), data["tank"].get(key, default)
        same = mine == theirs if isinstance(mine, str) else (
            isinstance(theirs, (int, float)) and mine is not None and math.isclose(float(mine), float(theirs),
                                                                                   rel_tol=1e-9))
        if not same:
            raise InputError(f"--identification {os.fspath(path)!r} is for another tank: its [tank] {key} is "
                             f"{theirs!r}, the scenario's {mine!r}")
    out = {}
    for row in data["fills"]:
        if not isinstance(row, dict) or "fill_depth" not in row:
            raise InputError(f"--identification {os.fspath(path)!r}: every fill needs `fill_depth`, got {row!r}")
        unknown = sorted(set(row) - {"fill_depth", "theta0", "beta", "n", "delta1", "note"})
        if unknown:
            raise InputError(f"--identification {os.fspath(path)!r}: unknown key {unknown[0]!r} (allowed: fill_depth, "
                             "theta0, beta, n, delta1, note)")
        out[float(row["fill_depth"])] = {k: v for k, v in row.items() if k in ("theta0", "beta", "n", "delta1")}
    return out


def _at_fill(scenario: Scenario, depth: float, overrides: dict | None = None) -> Scenario:
    """``scenario`` with its tank filled to ``depth`` [m] and the model's values ``overrides`` (theta0 in [tank];
    beta, n, delta1 in [rig])."""
    tables = copy.deepcopy(scenario.tank["tables"])
    tables["tank"].pop("fill_ratio", None)
    tables["tank"]["fill_depth"] = depth
    for key, value in (overrides or {}).items():
        if key == "theta0":
            tables["tank"]["theta0"] = value
        else:
            tables["rig"].pop({"beta": "b", "delta1": "d"}.get(key, ""), None)
            tables["rig"][key] = value
    try:
        t = tank_tables(tables)
    except ValueError as exc:
        raise InputError(f"fill depth {depth!r} m: {exc}") from None
    return scenario.replace(params=t.params, scale=t.scale, tank=t.summary())


def _check_fill(scenario: Scenario, depth: float) -> None:
    length = float(scenario.tank["tables"]["tank"]["length"])
    if not (isinstance(depth, float) and math.isfinite(depth) and depth > 0):
        raise InputError(f"--fill-depths: {depth!r} is not a depth > 0 m")
    if depth / length > DEPTH_LIMIT:
        raise InputError(f"--fill-depths: {depth:g} m is h/a = {depth / length:.4g} of the tank's length, beyond the "
                         f"liquid engine's limit {DEPTH_LIMIT:g} (shallow water without dispersion; docs/liquid.md)")


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def point_errors(liquid, model, L: float, theta0_liquid: float, theta0_model: float):
    """The per-point comparison of two joined point tables (pandas): amplitudes in SI, the errors and the regime."""
    X_l = L * np.sin(theta0_liquid * liquid["x2_max"].to_numpy(float))
    X_m = L * np.sin(theta0_model * model["x2_max"].to_numpy(float))
    F_l, F_m = liquid["force_max"].to_numpy(float), model["force_max"].to_numpy(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        amp = np.abs(X_m - X_l) / X_l
        force = np.abs(F_m - F_l) / F_l
    phase = np.abs(_wrap(model["x2_phase"].to_numpy(float) - liquid["x2_phase"].to_numpy(float)))
    regime = []
    for _, row in liquid.iterrows():
        if "eta_max_over_h" not in row:  # a pendulum engine as the reference: no liquid, no regime of its own
            regime.append("pendulum")
        elif row.get("diverged", False):
            regime.append("roof" if "roof" in str(row.get("error", "")) else "failed")
        elif bool(row.get("bore", False)):
            regime.append("bore")
        elif float(row.get("eta_max_over_h", math.nan)) < LINEAR_ETA:
            regime.append("linear")
        else:
            regime.append("nonlinear")
    return X_l, X_m, F_l, F_m, amp, force, phase, regime


def harmonic_field(scenario: Scenario) -> tuple[float, complex]:
    """(omega [rad/s], F_hat [m/s^2]) of the scenario's excitation, F_x(t) = Re(F_hat e^{i omega t}) in SI: its
    first Fourier coefficient over one forcing period (exact for a harmonic, in either units), refused unless the
    excitation is that one harmonic on the x axis (the NSD side's closed form needs it)."""
    p = scenario.physical
    T_bar = excitation_period(scenario.excitation)
    if scenario.excitation.is_zero or T_bar is None or T_bar <= 0:
        raise InputError(f"the nsd side needs one harmonic excitation on the x axis, got "
                         f"{scenario.excitation.describe()!r} (or leave it out: --no-nsd)")
    T = T_bar / p.time_scale
    omega = 2.0 * math.pi / T
    K = 64
    t = np.arange(K) * T / K
    f = np.array([physical_force(scenario.excitation, p, float(tk)) for tk in t])
    F_hat = complex(np.sum(f[:, 0] * np.exp(-1j * omega * t)) * 2.0 / K)
    rebuilt = np.real(F_hat * np.exp(1j * omega * t))
    scale = max(float(np.max(np.abs(f[:, 0]))), 1e-300)
    if np.max(np.abs(f[:, 1])) > 0 or np.max(np.abs(rebuilt - f[:, 0])) > 1e-9 * scale:
        raise InputError(f"the nsd side needs one harmonic excitation on the x axis, got "
                         f"{scenario.excitation.describe()!r} (or leave it out: --no-nsd)")
    return omega, F_hat


def nsd_side(sc_liquid: Scenario, depth: float, points, omega_path: str, amp_path: str,
             coefficients: eo.NSDCoefficients = eo.YU_1999, m_d: float | None = None) -> dict:
    """(direction, omega, amplitude) -> ``NSDPoint`` of the NSD oscillator on the rods of ``sc_liquid`` (the tank at
    ``depth``), for the map's points (a frame with those three columns): per direction and amplitude a stepped-sine
    sweep in the map's order (up: rising omega, down: falling; each point's fixed point from the previous one's
    Lambda), in closed form (``sloshval.theory.equivalent_oscillator``)."""
    p = sc_liquid.physical
    m_liq = float(sc_liquid.tank["model"]["m_liquid"])
    rig = eo.TankOnRods(M_empty=p.M - m_liq, m_liquid=m_liq, k=p.k, c=p.c, L=p.L, g=p.g,
                        length=float(sc_liquid.tank["tables"]["tank"]["length"]), depth=depth)
    out = {}
    for (direction, amp), grp in points.groupby(["direction", amp_path], sort=False):
        oms = sorted(set(float(w) for w in grp[omega_path]), reverse=(direction == "down"))
        lam = None
        for w in oms:
            sc = set_value(set_value(sc_liquid, amp_path, float(amp)), omega_path, w)
            omega, F_hat = harmonic_field(sc)
            pt = eo.steady_response(rig, omega, F_hat, coefficients, m_d,
                                    lam_start=None if direction == "none" else lam)
            if pt.converged:
                lam = pt.lam
            out[(direction, w, float(amp))] = pt
    return out


def validity_map(scenario, fill_depths, amplitudes, omegas, *, engine: str = "scipy", settle: int = SETTLE_PERIODS,
                 measure: int = 4, identification=None, scheduler: str = "local", workers: int | None = None,
                 out: str | None = None, progress: bool = False, reference: str = "shallow-water",
                 linear: bool = True, nsd: bool = True, nsd_coefficients: eo.NSDCoefficients = eo.YU_1999,
                 nsd_mass: float | None = None) -> ValidityResult:
    """The map (module docstring). ``scenario``: a scenario file or Scenario with [tank] (rectangular), [rig] and a
    harmonic excitation; ``fill_depths`` [m], ``amplitudes`` (the excitation's amplitude, in its own units) and
    ``omegas`` (its omega) as lists or 'v1,v2' / 'START:STOP:STEP' text. ``out``: the sweeps' chain files go to
    OUT/fill-<depth>/<side>/ (a rerun reuses every finished chain) and the map's files to OUT. ``reference``: the
    side the model is held to, the liquid engine; a pendulum engine there maps the model against itself (the
    engines' accuracy: a check of the map, not of the model). ``linear``: also hold the linear equivalent model (the
    same pendulum without walls, beta = 0) to the reference, so the value of the wall term shows. ``nsd``: also hold
    the NSD oscillator (``nsd_coefficients``, its mass ``nsd_mass`` [kg], default the whole liquid) to it."""
    import pandas as pd  # noqa: PLC0415  (defers pandas: the map's tables)

    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise InputError(f"`scenario` must be a Scenario or a scenario file, got {type(scenario).__name__}")
    if scenario.tank is None or scenario.tank["tables"]["tank"]["shape"] != "rectangular":
        raise InputError("validity needs a scenario with a rectangular [tank] and its [rig] (the liquid engine's tank)")
    if getattr(scenario.liquid, "mounting", "rods") != "rods":
        raise InputError("validity maps the tank on the rods: give [liquid] mounting = \"rods\" (the tank's steady "
                         "amplitude is what it compares)")
    if engine not in MODEL_ENGINES:
        raise InputError(f"--engine must be one of {', '.join(MODEL_ENGINES)} (the model's engine), got {engine!r}")
    if reference not in ("shallow-water", *MODEL_ENGINES):
        raise InputError(f"--reference must be shallow-water or one of {', '.join(MODEL_ENGINES)}, got {reference!r}")
    fills = fill_values(fill_depths)
    amps = _values("--amplitudes", amplitudes)
    oms = _values("--omega", omegas)
    for d in fills:
        _check_fill(scenario, d)
    if nsd:
        if not isinstance(nsd_coefficients, eo.NSDCoefficients):
            raise InputError(f"`nsd_coefficients` must be an NSDCoefficients, got {type(nsd_coefficients).__name__}")
        harmonic_field(scenario)  # refused before anything runs unless one harmonic on x
        if nsd_mass is not None:
            if isinstance(nsd_mass, bool) or not isinstance(nsd_mass, (int, float)) or not (
                    math.isfinite(nsd_mass) and nsd_mass > 0):
                raise InputError(f"`nsd_mass` must be a mass > 0 kg (the NSD oscillator's m_d), got {nsd_mass!r}")
            for d in fills:
                m_liq = float(_at_fill(scenario, d).tank["model"]["m_liquid"])
                if nsd_mass > m_liq:
                    raise InputError(f"`nsd_mass` = {nsd_mass!r} kg must be at most the liquid's mass at fill depth "
                                     f"{d!r} m, {m_liq!r} kg")
    ident = load_identification(identification, scenario) if identification is not None else None
    if ident is not None:
        missing = [d for d in fills if not any(math.isclose(d, k, rel_tol=1e-9) for k in ident)]
        if missing:
            raise InputError(f"--identification {os.fspath(identification)!r} has no fill depth {missing[0]!r} m "
                             f"(it has {sorted(ident)})")
    omega_path = canonical_path(scenario, "excitation.omega")
    amp_path = canonical_path(scenario, "excitation.amplitude")
    vary = [Vary(omega_path, oms), Vary(amp_path, amps)]
    rows, fill_info = [], []
    L = scenario.physical.L
    for depth in fills:
        overrides = None if ident is None else next(v for k, v in ident.items() if math.isclose(depth, k, rel_tol=1e-9))
        sc_liquid = _at_fill(scenario, depth)
        sc_model = _at_fill(scenario, depth, overrides)
        # the linear equivalent model: the same pendulum (m, l, damping) without walls, beta = 0
        sc_linear = _at_fill(scenario, depth, {**(overrides or {}), "beta": 0.0})
        walls, tables, reused = {}, {}, {}
        sides = [("liquid", sc_liquid, reference), ("model", sc_model, engine)]
        if linear:
            sides.append(("linear", sc_linear, engine))
        for side, sc, eng in sides:
            sub = None if out is None else os.path.join(out, f"fill-{depth:g}", side)
            start = time.perf_counter()
            res = sweep(sc, vary, engine=eng, settle=settle, measure=measure, scheduler=scheduler, workers=workers,
                        out=sub, progress=progress, continuation=False)
            walls[side] = time.perf_counter() - start
            tables[side] = res.points
            reused[side] = {"reused": res.summary.get("reused_chains"), "computed": res.summary.get("computed_chains")}
        key = ["direction", omega_path, amp_path]
        liq = tables["liquid"].set_index(key).sort_index()
        mod = tables["model"].set_index(key).reindex(liq.index)
        X_l, X_m, F_l, F_m, amp, force, phase, regime = point_errors(
            liq.reset_index(), mod.reset_index(), L, sc_liquid.params.theta0, sc_model.params.theta0)
        if linear:
            lin = tables["linear"].set_index(key).reindex(liq.index)
            _, X_n, _, F_n, amp_n, force_n, phase_n, _ = point_errors(
                liq.reset_index(), lin.reset_index(), L, sc_liquid.params.theta0, sc_linear.params.theta0)
        if nsd:
            start = time.perf_counter()
            pts = nsd_side(sc_liquid, depth, liq.index.to_frame(index=False), omega_path, amp_path,
                           nsd_coefficients, nsd_mass)
            walls["nsd"] = time.perf_counter() - start
        length = float(scenario.tank["tables"]["tank"]["length"])
        omega1 = math.pi * math.sqrt(scenario.physical.g * depth) / length
        idx = liq.index.to_frame(index=False)
        drift_l, drift_m = section_drift(liq), section_drift(mod)
        for i in range(len(idx)):
            rows.append({
                "fill_depth": depth, "h_over_a": depth / length, "direction": idx["direction"][i],
                "omega": float(idx[omega_path][i]), "amplitude": float(idx[amp_path][i]),
                "omega_over_omega_slosh": float(idx[omega_path][i]) / omega1 if scenario.excitation.terms()[0].kind
                == "physical" else math.nan,
                "X_liquid_m": float(X_l[i]), "X_model_m": float(X_m[i]), "force_liquid_N": float(F_l[i]),
                "force_model_N": float(F_m[i]), "phase_liquid": float(liq["x2_phase"].iloc[i]),
                "phase_model": float(mod["x2_phase"].iloc[i]), "amplitude_error": float(amp[i]),
                "force_error": float(force[i]), "phase_error_rad": float(phase[i]), "regime": regime[i],
                "eta_max_over_h": float(liq["eta_max_over_h"].iloc[i]) if "eta_max_over_h" in liq else math.nan,
                "drift_liquid": float(drift_l[i]), "drift_model": float(drift_m[i]),
                **{f"holds_{int(round(lev * 100))}": bool(max(amp[i], force[i]) <= lev) for lev in LEVELS},
                **({"X_linear_m": float(X_n[i]), "force_linear_N": float(F_n[i]),
                    "amplitude_error_linear": float(amp_n[i]), "force_error_linear": float(force_n[i]),
                    "phase_error_linear_rad": float(phase_n[i]),
                    **{f"linear_holds_{int(round(lev * 100))}": bool(max(amp_n[i], force_n[i]) <= lev)
                       for lev in LEVELS}} if linear else {}),
                **(_nsd_row(pts[(idx["direction"][i], float(idx[omega_path][i]), float(idx[amp_path][i]))],
                            float(X_l[i]), float(F_l[i]), float(liq["x2_phase"].iloc[i])) if nsd else {}),
            })
        fill_info.append({"fill_depth": depth, "h_over_a": depth / length,
                          "model": {k: getattr(sc_model.params, k) for k in ("theta0", "beta", "n", "delta1", "lam",
                                                                             "mu", "nu")},
                          "model_source": "identification file" if overrides is not None else "the tank's pendulum",
                          "wall_s": walls, "chains": reused, "points": len(idx),
                          **({"nsd": {"m_d": nsd_mass if nsd_mass is not None else
                                      float(sc_liquid.tank["model"]["m_liquid"]),
                                      "omega_w": eo.sloshing_frequency(length, depth, scenario.physical.g),
                                      "coefficients": {"kappa_low": list(nsd_coefficients.kappa_low),
                                                       "kappa_high": list(nsd_coefficients.kappa_high),
                                                       "kappa_break": nsd_coefficients.kappa_break,
                                                       "zeta": list(nsd_coefficients.zeta)},
                                      "not_converged": int(sum(not p.converged for p in pts.values()))}}
                             if nsd else {})})
    df = pd.DataFrame(rows)
    summary = _summary(df, fill_info, scenario, engine, reference, settle, measure)
    return ValidityResult(points=df, summary=summary, fills=fill_info)


def section_drift(points) -> np.ndarray:
    """Per point: the spread of the Poincare section (x1 at the start of each measured period) over the largest
    |x1|, (max - min)/x1_max: 0 on a settled period-1 response; what is left of the step's transient otherwise (or
    a response of longer period). NaN where the point has no section. The map's check of its own settling."""
    out = np.full(len(points), np.nan)
    for i, (sec, top) in enumerate(zip(points["poincare"], points["x1_max"])):
        sec = np.asarray(list(sec) if sec is not None else [], float)
        if sec.size >= 2 and np.isfinite(top) and top > 0:
            out[i] = float((sec.max() - sec.min()) / top)
    return out


def _nsd_row(pt, X_l: float, F_l: float, phase_l: float) -> dict:
    """The NSD side's columns of one point against the liquid's X_l [m], F_l [N] and phase (NaN unless converged)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        amp = abs(pt.X - X_l) / X_l if X_l else math.nan
        force = abs(pt.force - F_l) / F_l if F_l else math.nan
    return {"X_nsd_m": pt.X, "force_nsd_N": pt.force, "phase_nsd": pt.phase, "amplitude_error_nsd": float(amp),
            "force_error_nsd": float(force), "phase_error_nsd_rad": float(abs(_wrap(pt.phase - phase_l))),
            "nsd_lambda": pt.lam, "nsd_kappa": pt.kappa, "nsd_zeta": pt.zeta, "nsd_converged": pt.converged,
            **{f"nsd_holds_{int(round(lev * 100))}": bool(max(amp, force) <= lev) for lev in LEVELS}}


def _summary(df, fills, scenario, engine, reference, settle, measure) -> dict:
    per_fill = []
    for f in fills:
        sub = df[(df["fill_depth"] == f["fill_depth"]) & df["regime"].isin(["linear", "nonlinear", "bore",
                                                                              "pendulum"])]
        row = dict(f)
        row["compared"] = int(len(sub))
        for lev in LEVELS:
            for prefix in ("", "linear_", "nsd_"):
                k = f"{prefix}holds_{int(round(lev * 100))}"
                if k in sub:
                    row[f"fraction_{k}"] = float(sub[k].mean()) if len(sub) else math.nan
        counts = df[df["fill_depth"] == f["fill_depth"]]["regime"].value_counts()
        row["regimes"] = {r: int(n) for r, n in counts.items()}
        row["max_amplitude_error"] = float(sub["amplitude_error"].max()) if len(sub) else math.nan
        row["median_amplitude_error"] = float(sub["amplitude_error"].median()) if len(sub) else math.nan
        row["max_force_error"] = float(sub["force_error"].max()) if len(sub) else math.nan
        row["max_phase_error_rad"] = float(sub["phase_error_rad"].max()) if len(sub) else math.nan
        for side in ("liquid", "model"):  # the map's check of its own settling (section_drift)
            d = df[df["fill_depth"] == f["fill_depth"]][f"drift_{side}"]
            row[f"median_drift_{side}"] = float(d.median()) if d.notna().any() else math.nan
            row[f"fraction_drift_above_{int(DRIFT_FLAG * 100)}_{side}"] = float((d > DRIFT_FLAG).mean()) if len(d) \
                else math.nan
        for side in ("linear", "nsd"):
            if f"amplitude_error_{side}" in sub:
                row[f"median_amplitude_error_{side}"] = float(sub[f"amplitude_error_{side}"].median()) if len(sub) \
                    else math.nan
        per_fill.append(row)
    return {"scenario": scenario.name, "model_engine": engine, "reference_engine": reference,
            "settle_periods": settle, "measure_periods": measure,
            "points": int(len(df)), "levels": list(LEVELS), "fills": per_fill,
            "wall_s": {side: sum(f["wall_s"].get(side, 0.0) for f in fills)
                       for side in ("liquid", "model", "linear", "nsd")}}
