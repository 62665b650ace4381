"""The pendulum model identified from the liquid, fill by fill, on a shake table (``sloshval identify``).

The designer's protocol (docs/validity.md, "The model identified per fill"): for every fill depth h the tank of the
scenario is put on a shake table and driven by X(t) = A sin(omega t) at each amplitude A and each frequency
omega = r omega_1 (r among ``omega_ratios``, omega_1 = pi sqrt(g h)/a the liquid's own first shallow-water
frequency); the liquid engine (``shallow-water``, the scenario's [liquid] settings) gives the liquid's force on the
tank, read by a load cell with seeded Gaussian noise (``noise_force`` [N]); the pendulum of the same tank on the
same table (the scipy engine's table mounting, eq. 8t) is fitted to that force by ``sloshval.fitting.fit``:

* one fit per record (per fill, amplitude and frequency): how the identified theta0, beta, n and delta1 move with
  fill and amplitude;
* one joint fit per fill of all its records (one parameter set for every amplitude and frequency): the fill's
  identification, written to ``identification.json`` in the format ``sloshval validity --identification`` reads.

What is fitted: theta0, beta, delta1 and n (profiled over ``n_range``); m and l stay the tank table's (the
sloshing mass is not freed: freed on one record it leaves the liquid's mass, docs/fit.md). theta0 starts at
``THETA0_START`` times the largest equivalent angle the liquid reaches on the record (theta_eq, from its centre of
mass through the tank's pendulum: where the walls would begin to act), bounded a factor ``THETA0_SPAN`` either
side; a fill's joint fit starts from its records' largest theta_eq and reaches a factor ``THETA0_SPAN`` squared
below it (its smaller amplitudes' records reach smaller angles). Where theta0 and beta are seen only together,
the fit reports the combination it determines; this module reports for every fit the angle
theta_w = theta0 beta^(-1/(2n-2)) at which the wall's stiffness equals the pendulum's own restoring stiffness
(beta x1^(2n-1) = x1 at x1 = beta^(-1/(2n-2))), a property of the wall law that survives that trade-off.

Nothing here is a dynamics of its own: the liquid is the liquid engine's, the pendulum the scipy engine's.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from sloshval.core.errors import InputError
from sloshval.inputs.excitation.spec import parse_excitation
from sloshval.inputs.scenario import Scenario, load_scenario
from sloshval.validity.core import _at_fill, _check_fill, axis_text, fill_values

__all__ = ["identify_fills", "IdentificationResult", "axis_values", "identification_files", "record_name",
           "write_identification", "shake_table_scenario", "wall_angle", "first_frequency", "PROTOCOL",
           "THETA0_START", "THETA0_SPAN", "FIT_NAMES"]

#: the fitted names (n profiled)
FIT_NAMES = ("theta0", "beta", "delta1", "n")
#: theta0's start over the record's largest theta_eq, and its bounds' factor either side of the start
THETA0_START = 1.2
THETA0_SPAN = 5.0
#: the protocol's defaults: record length [s], output interval [t_bar], load-cell noise [N], n profiled,
#: starts, bounds of beta and delta1
PROTOCOL = {"duration": 30.0, "dt_out": 0.1, "noise_force": 0.1, "n_range": (2, 7), "starts": 3,
            "beta": (0.01, 100.0), "delta1": (1e-4, 0.5)}


def wall_angle(theta0: float, beta: float, n: int) -> float:
    """theta_w = theta0 beta^(-1/(2n-2)) [rad]: the angle where the wall's stiffness beta x1^(2n-1) equals the
    pendulum's restoring x1 (module docstring); inf for beta = 0 (no wall)."""
    if beta <= 0:
        return math.inf
    return theta0 * beta ** (-1.0 / (2 * n - 2))


def record_name(depth: float, k: int) -> str:
    """The file name of fill ``depth``'s k-th record (amplitudes outer, frequency ratios inner)."""
    return f"record-fill-{depth:g}-{k}.csv"


def identification_files(fills, n_records: int) -> list[str]:
    """The names ``sloshval identify --out`` writes for ``fills`` of ``n_records`` records each."""
    return ["identification.json", "identification.parquet", "identification.png"] + [record_name(d, k) for d in fills
                                                                  for k in range(n_records)]


def first_frequency(scenario: Scenario) -> float:
    """omega_1 = pi sqrt(g h)/a [rad/s] of the scenario's tank at its fill (shallow water, the liquid engine's own
    linear frequency: docs/liquid.md)."""
    depth, length = float(scenario.tank["model"]["fill_depth"]), float(scenario.tank["tables"]["tank"]["length"])
    return math.pi * math.sqrt(scenario.physical.g * depth) / length


def shake_table_scenario(scenario: Scenario, depth: float, amplitude: float, omega: float, *, duration: float,
                         dt_out: float) -> Scenario:
    """``scenario``'s tank filled to ``depth`` [m] on a shake table, X(t) = amplitude sin(omega t) [m, rad/s], from
    rest, for ``duration`` seconds, sampled every ``dt_out`` t_bar."""
    sc = _at_fill(scenario, depth)
    ex = parse_excitation(f"harmonic(axis=x, amplitude={amplitude!r}, omega={omega!r}, phase={-math.pi / 2!r}, "
                          "units=physical)")
    liquid = dataclasses.replace(sc.liquid, mounting="shake-table")
    return sc.replace(liquid=liquid, excitation=ex, x0=(0.0, 0.0), v0=(0.0, 0.0), orbit=None,
                      t_end=duration * sc.physical.time_scale, dt_out=dt_out)


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """``rows``: a pandas DataFrame, one row per fit (``kind`` "record" or "joint"); ``fills``: the identification
    file's rows (fill_depth, theta0, beta, n, delta1, note); ``tank``: the tank table; ``records``: record file name
    -> its CSV text (the liquid's force as the fits saw it)."""

    rows: object
    fills: list
    tank: dict
    records: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)


def axis_values(name: str, text_or_values, lo: float = 0.0) -> tuple:
    """The values of the axis ``name`` (text 'v1,v2,...' or 'START:STOP:STEP', or numbers), each a number > lo; a
    refusal names ``name`` and echoes the text."""
    if isinstance(text_or_values, str):
        values = axis_text(name, text_or_values)
    else:
        values = tuple(float(v) for v in text_or_values)
    if not values:
        raise InputError(f"{name} is empty: give at least one value")
    for v in values:
        if not (math.isfinite(v) and v > lo):
            raise InputError(f"{name}: {v!r} is not a number > {lo:g}")
    return values


def _fit_row(res, depth: float, a_len: float, kind: str, amplitude, omega, theta_eq: float, wall: float) -> dict:
    est, se = res.estimates, res.stderr
    n = int(res.n)
    gof = res.info["goodness_of_fit"]
    chi2 = float(next(iter(gof["chi2"].values())))
    worst = {}
    for st in res.info["residual_structure"].values():  # the one fitted signal (the force)
        w = st.get("worst", {}).get("phase")
        if w:
            worst = {"worst_phase_bin_deg": f"{w['bin'][0]:.0f}-{w['bin'][1]:.0f}", "worst_phase_chi2": w["chi2"]}
        break
    return {"fill_depth": depth, "h_over_a": depth / a_len, "kind": kind,
            "amplitude": math.nan if amplitude is None else amplitude,
            "A_over_a": math.nan if amplitude is None else amplitude / a_len,
            "omega": math.nan if omega is None else omega,
            "theta0": float(est["theta0"]), "theta0_se": float(se.get("theta0", math.nan)),
            "beta": float(est["beta"]), "beta_se": float(se.get("beta", math.nan)), "n": n,
            "delta1": float(est["delta1"]), "delta1_se": float(se.get("delta1", math.nan)),
            "theta_w": wall_angle(float(est["theta0"]), float(est["beta"]), n),
            "max_theta_eq": theta_eq, "max_abs_x1_model": float(res.info["max_abs_x1"]),
            "chi2": chi2, "fits": bool(gof["fits"]), "misfit": _misfit(res),
            "verdicts": ", ".join(f"{k} {v}" for k, v in res.identifiability.items()),
            "at_bound": ", ".join(f"{k} {v['side']}" for k, v in res.info["at_bound"].items()),
            "samples": int(res.info["samples"]), "engine_runs": int(res.info["engine_runs"]),
            **({"worst_phase_bin_deg": "", "worst_phase_chi2": math.nan} | worst), "fit_s": wall}


def _misfit(res) -> float:
    """RMS of the force's residual over the RMS of the force fitted (every record of a joint fit together): the
    misfit free of the load cell's noise level and of the force's size, comparable across fills and amplitudes."""
    records = getattr(res, "records", None) or [res]
    num = den = 0.0
    for r in records:
        rec = r.record
        for s, y in rec.signals.items():
            resid = np.asarray(r.fitted[s]) - np.asarray(y)
            num += float(resid @ resid)
            den += float(np.asarray(y) @ np.asarray(y))
    return math.sqrt(num / den) if den > 0 else math.nan


def identify_fills(scenario, fill_depths, amplitudes, omega_ratios=(1.0,), *, duration: float | None = None,
                   noise_force: float | None = None, seed: int = 0, n_range=None, starts: int | None = None,
                   joint: bool = True, progress=None, workers: int | None = None) -> IdentificationResult:
    """The pendulum model identified from the liquid on a shake table at every fill (module docstring).

    scenario: a Scenario or scenario file with a rectangular [tank] and a [liquid] table (e.g.
    models/scenarios/validity-shallow-tank.toml); fill_depths [m], amplitudes [m] (the table's displacement),
    omega_ratios (of omega_1): values or 'v1,v2,...' / 'START:STOP:STEP' text; duration [s] of each record;
    noise_force [N] the load cell's noise; seed: of the noise (record k of a fill gets seed + k); joint: also fit
    each fill's records jointly (the identification file's rows; without it, a fill of one record takes that
    record's fit); workers: processes, one fill each (default 1). Every input is checked before the first run."""

    say = progress or (lambda line: None)
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if scenario.tank is None or scenario.tank["tables"]["tank"].get("shape") != "rectangular":
        raise InputError(f"{scenario.path or scenario.name}: identification needs a rectangular [tank] (the liquid "
                         f"engine's tank)")
    if scenario.liquid is None:
        raise InputError(f"{scenario.path or scenario.name}: identification needs a [liquid] table (the liquid "
                         f"engine's settings)")
    fills = fill_values(fill_depths)
    for d in fills:
        _check_fill(scenario, d)
    amps = axis_values("--amplitudes", amplitudes)
    ratios = axis_values("--omega-ratios", omega_ratios)
    duration = PROTOCOL["duration"] if duration is None else float(duration)
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"--duration: {duration!r} is not a number of seconds > 0")
    noise_force = PROTOCOL["noise_force"] if noise_force is None else float(noise_force)
    if not (math.isfinite(noise_force) and noise_force > 0):
        raise InputError(f"--noise-force: {noise_force!r} is not a number of newtons > 0 (a record without noise "
                         f"cannot weigh its residuals: docs/fit.md)")
    n_range = PROTOCOL["n_range"] if n_range is None else tuple(n_range)
    starts = PROTOCOL["starts"] if starts is None else int(starts)
    tank = scenario.tank["tables"]["tank"]
    a_len = float(tank["length"])
    # the tables are built before anything runs, so that a fill the tank refuses ends here
    plan = []
    for d in fills:
        w1 = first_frequency(_at_fill(scenario, d))
        for a in amps:
            for r in ratios:
                plan.append((d, a, r * w1, shake_table_scenario(scenario, d, a, r * w1, duration=duration,
                                                                dt_out=PROTOCOL["dt_out"])))
    rows, records, id_rows = [], {}, []
    t_all = time.perf_counter()
    wall = {"liquid": 0.0, "fits": 0.0, "joint": 0.0}
    jobs = [([p for p in plan if p[0] == d], d, a_len, seed, noise_force, n_range, starts, joint) for d in fills]
    workers = max(1, min(int(workers or 1), len(jobs)))
    if workers == 1:
        done = [_one_fill(*job, say=say) for job in jobs]
    else:  # the fills are independent: one process each (their progress is said as each fill ends)
        from sloshval.core.processes import process_pool  # noqa: PLC0415

        with process_pool(workers) as pool:
            futures = [pool.submit(_one_fill, *job) for job in jobs]
            done = []
            for d, fut in zip(fills, futures):
                done.append(fut.result())
                say(f"fill {d:g} m: done ({len(done)} of {len(fills)} fills)")
    for f_rows, f_records, id_row, f_wall in done:
        rows += f_rows
        records.update(f_records)
        id_rows.append(id_row)
        for k in wall:
            wall[k] += f_wall[k]
    import pandas as pd  # noqa: PLC0415  (defers pandas)

    df = pd.DataFrame(rows)
    tank_id = {k: tank[k] for k in ("shape", "length", "width", "height") if k in tank}
    tank_id["density"] = tank.get("density", 1000.0)
    summary = {"scenario": scenario.path or scenario.name, "fills": list(fills), "amplitudes": list(amps),
               "omega_ratios": list(ratios), "duration_s": duration, "noise_force": noise_force, "seed": seed,
               "n_range": list(n_range), "starts": starts, "joint": joint, "fits": len(rows),
               "wall_s": {**wall, "all": time.perf_counter() - t_all}}
    return IdentificationResult(rows=df, fills=id_rows, tank=tank_id, records=records, summary=summary)


def _one_fill(mine, d, a_len, seed, noise_force, n_range, starts, joint, say=None):
    """One fill's records, their fits and (``joint``) its joint fit: (rows, records, identification row, wall
    times). A top-level function, so that a process pool can run each fill."""
    from sloshval.fitting import fit  # noqa: PLC0415  (defers the fit's engines)
    from sloshval.fitting.liquid import liquid_csv, liquid_fit_record, measured_columns  # noqa: PLC0415

    say = say or (lambda line: None)
    rows, records = [], {}
    wall = {"liquid": 0.0, "fits": 0.0, "joint": 0.0}
    recs = []
    for k, (_, a, om, sc) in enumerate(mine):
        t0 = time.perf_counter()
        rec, tr = liquid_fit_record(sc, noise_x=0.0, seed=seed + k, noise_force=noise_force)
        wall["liquid"] += time.perf_counter() - t0
        cols = tr.meta["liquid"].columns
        model = sc.tank["model"]
        theta_eq = float(np.max(np.abs(np.arcsin(np.clip(
            rec.meta["m_liquid"] * np.asarray(cols["x_cm"]) / (model["m"] * model["l"]), -1.0, 1.0)))))
        name = record_name(d, k)
        records[name] = liquid_csv(measured_columns(tr.meta["liquid"], 0.0, seed + k, sc.physical.L,
                                                    noise_force),
                                   comment=f"the liquid engine (shallow-water, {sc.liquid.cells} cells) on a shake "
                                           f"table, X = {a:g} m sin({om:.6g} t), fill {d:g} m; force with "
                                           f"Gaussian noise sd {noise_force:g} N (seed {seed + k})")
        th0 = THETA0_START * theta_eq
        sc_fit = sc.replace(params=sc.params.replace(theta0=th0))
        bounds = {"theta0": (th0 / THETA0_SPAN, th0 * THETA0_SPAN), "beta": PROTOCOL["beta"],
                  "delta1": PROTOCOL["delta1"]}
        say(f"fill {d:g} m, A {a:g} m, omega {om:.4g} rad/s: fitting (theta_eq up to {theta_eq:.4g} rad) ...")
        t0 = time.perf_counter()
        res = fit(sc_fit, rec, list(FIT_NAMES), n_range=n_range, starts=starts, bounds=bounds, seed=seed)
        dt = time.perf_counter() - t0
        wall["fits"] += dt
        row = _fit_row(res, d, a_len, "record", a, om, theta_eq, dt) | {"record": name,
                                                                         "omega_ratio": om / first_frequency(sc)}
        rows.append(row)
        recs.append((sc_fit, rec, sc.excitation, theta_eq))
        say(f"  theta0 {row['theta0']:.4g}, beta {row['beta']:.4g}, n {row['n']}, delta1 {row['delta1']:.4g}, "
            f"theta_w {row['theta_w']:.4g}; chi2 {row['chi2']:.3g} ({dt:.0f} s)")
    chosen = rows[-1] if len(recs) == 1 else None
    if joint and len(recs) > 1:
        chosen = _joint(fit, recs, d, a_len, n_range, starts, seed, say, wall)
        rows.append(chosen)
    elif chosen is None:  # several records, no joint fit: the largest amplitude's record at resonance
        chosen = max(rows, key=lambda r: (r["amplitude"], -abs(r["omega_ratio"] - 1.0)))
    id_row = {"fill_depth": d, "theta0": chosen["theta0"], "beta": chosen["beta"], "n": int(chosen["n"]),
              "delta1": chosen["delta1"],
              "note": f"{chosen['kind']} shake-table fit of the liquid's force ({len(recs)} record"
                      f"{'s' if len(recs) > 1 else ''}), chi2 {chosen['chi2']:.3g}"}
    return rows, records, id_row, wall


def _joint(fit, recs, depth, a_len, n_range, starts, seed, say, wall) -> dict:
    """One parameter set for every record of a fill: ``fit`` of the records together, each under its own
    excitation; theta0 started at ``THETA0_START`` times the records' largest theta_eq, bounded from a factor
    ``THETA0_SPAN`` squared below it to ``THETA0_SPAN`` above (the module docstring)."""
    theta_eq = max(r[3] for r in recs)
    th0 = THETA0_START * theta_eq
    sc0 = recs[0][0].replace(params=recs[0][0].params.replace(theta0=th0))
    bounds = {"theta0": (th0 / THETA0_SPAN ** 2, th0 * THETA0_SPAN), "beta": PROTOCOL["beta"],
              "delta1": PROTOCOL["delta1"]}
    say(f"fill {depth:g} m: joint fit of {len(recs)} records ...")
    t0 = time.perf_counter()
    res = fit(sc0, [r[1] for r in recs], list(FIT_NAMES), excitations=[r[2] for r in recs], n_range=n_range,
              starts=starts, bounds=bounds, seed=seed)
    dt = time.perf_counter() - t0
    wall["joint"] += dt
    row = _fit_row(res, depth, a_len, "joint", None, None, theta_eq, dt) | {"record": "", "omega_ratio": math.nan}
    say(f"  joint: theta0 {row['theta0']:.4g}, beta {row['beta']:.4g}, n {row['n']}, delta1 {row['delta1']:.4g}, "
        f"theta_w {row['theta_w']:.4g}; chi2 {row['chi2']:.3g} ({dt:.0f} s)")
    return row


def write_identification(result: IdentificationResult, out_dir: str, force: bool = False) -> list[str]:
    """identification.json (the ``sloshval validity --identification`` format, with the protocol's summary),
    identification.parquet (every fit) and the records into ``out_dir``, each file whole; returns their paths."""
    import io  # noqa: PLC0415
    import json  # noqa: PLC0415
    import os  # noqa: PLC0415

    from sloshval.core import atomic  # noqa: PLC0415

    buf = io.BytesIO()
    result.rows.to_parquet(buf, index=False)
    doc = {"tank": result.tank, "fills": result.fills, "protocol": _plain(result.summary)}
    files = {"identification.json": json.dumps(doc, indent=1, allow_nan=False).encode(),
             "identification.parquet": buf.getvalue(), "identification.png": identification_figure(result.rows)}
    files.update({name: text.encode() for name, text in result.records.items()})
    written = []
    for name, data in files.items():
        path = os.path.join(out_dir, name)
        atomic.write_bytes(path, data, option="--out", force=force)
        written.append(path)
    return written


def identification_figure(rows) -> bytes:
    """How the record fits' wall and damping move with the amplitude, one line per fill: the wall angle theta_w
    beside the liquid's largest equivalent angle, delta1, and chi2 (the joint fits as horizontal dashes)."""
    import io  # noqa: PLC0415

    import matplotlib  # noqa: PLC0415  (defers matplotlib: only the figure needs it)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
    rec = rows[rows["kind"] == "record"]
    joint = rows[rows["kind"] == "joint"]
    for k, depth in enumerate(sorted(set(rows["fill_depth"]))):
        color = f"C{k}"
        sub = rec[rec["fill_depth"] == depth].sort_values("A_over_a")
        for omega in sorted(set(sub["omega"])):
            one = sub[sub["omega"] == omega]
            label = f"h = {depth:g} m, omega = {omega:.3g} rad/s"
            axes[0].plot(one["A_over_a"], one["theta_w"], "o-", color=color, label=label)
            axes[0].plot(one["A_over_a"], one["max_theta_eq"], "x:", color=color)
            axes[1].plot(one["A_over_a"], one["delta1"], "o-", color=color, label=label)
            axes[2].plot(one["A_over_a"], one["misfit"], "o-", color=color, label=label)
        for _, j in joint[joint["fill_depth"] == depth].iterrows():
            span = (sub["A_over_a"].min(), sub["A_over_a"].max())
            axes[0].hlines(j["theta_w"], *span, colors=color, linestyles="--")
            axes[1].hlines(j["delta1"], *span, colors=color, linestyles="--")
            axes[2].hlines(j["misfit"], *span, colors=color, linestyles="--")
    axes[0].set_ylabel("theta_w (o), liquid's max theta_eq (x) [rad]")
    axes[1].set_ylabel("delta1 (pendulum damping, dimensionless)")
    axes[2].set_ylabel("misfit: RMS(force residual) / RMS(force)")
    ticks = sorted(set(rec["A_over_a"]))
    for ax in axes:
        ax.set_xlabel("table amplitude A/a")
        ax.set_xscale("log")
        ax.set_xticks(ticks, [f"{t:.3g}" for t in ticks])
        ax.minorticks_off()
        ax.grid(True, alpha=0.3)
    axes[1].legend(fontsize=7)
    fig.suptitle("the pendulum identified from the liquid's force on a shake table: record fits (o), joint fit per "
                 "fill (dashed)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=85)
    plt.close(fig)
    return buf.getvalue()


def _plain(obj):
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
