"""The liquid engine's SI record as a fit's record: ``shallow-water.liquid.csv`` (or the same table in Parquet,
``shallow-water.liquid.parquet``) of ``sloshval run --out``.

The shallow-water engine writes, beside its paper-coordinate trajectory, a record in SI units (t [s], X [m],
phi [rad], force [N], x_cm [m], ...; ``sloshval.engines.liquid.record``). A fit reads it through the tank of
its scenario (which must have a [tank] table): the record's time is physical (t_bar = t sqrt(g/l) with the
tank's pendulum length l), and its signals become the fit's physical signals

* ``x_tank`` [m]: the tank's displacement X (on the rods X = L sin phi);
* ``phi`` [rad]: the rods' angle;
* ``theta`` [rad]: the liquid's equivalent pendulum angle theta_eq, from m_liq x_cm = m l sin(theta_eq)
  with m, l the tank's first-mode pendulum (the definition of the engine's own x1).

By default only the tank's motion is fitted (``x_tank``). ``theta`` is offered but is not the tank's motion:
it is the liquid's centre of mass written through the very pendulum being identified (its m, l) and holds
the higher modes as well, which the pendulum does not have; fitting it asks the model to match a quantity
defined by the model. The record must be one of the rods (phi moving): on a shake table the tank's motion
is prescribed and the pendulum engines have no such mounting.

The header is recognised by the columns every liquid record has (``LIQUID_MARK``): a CSV's header line, or a
Parquet file's column names (a Parquet file known by its content, ``data.is_parquet``). Bad rows are refused
as a fit's record is (``sloshval.fitting.data``): the file, the row (a CSV's line, a Parquet row's 0-based
index) and the column named.
"""

from __future__ import annotations

import math
import os
import stat

import numpy as np

from sloshval.core.errors import InputError
from sloshval.core.textfile import decimal, excerpt, read_text
from sloshval.fitting.data import (
    LIQUID_MARK,
    MAX_RECORD_BYTES,
    Record,
    _rows,
    is_parquet,
    parquet_columns,
    parquet_names,
)

__all__ = ["LIQUID_MARK", "LIQUID_SIGNALS", "is_liquid_record", "read_liquid_record", "measured_columns",
           "liquid_csv", "liquid_fit_record", "SHIPPED_DIGITS", "DEFAULT_SIGNALS", "mounting_of"]

#: significant digits of a shipped record's numbers: the noise added is 1e-4 of the signal or more, so 10
#: digits lose nothing of it, and the file is some 40 % of the engine's 17-digit CSV
SHIPPED_DIGITS = 10

#: fit signal -> what it is read from
LIQUID_SIGNALS = {
    "x_tank": "the tank's displacement X [m]",
    "phi": "the rods' angle phi [rad]",
    "theta": "theta_eq = asin(m_liq x_cm / (m l)) [rad], the liquid's equivalent pendulum angle",
    "force": "the liquid's horizontal force on the tank [N] (the walls' momentum flux; a shake table)",
}
#: the default signals: the tank's motion on the rods, the liquid's force on the tank on a shake table
DEFAULT_SIGNALS = {"rods": ("x_tank",), "shake-table": ("force",)}


def _header(path: str) -> list[str] | None:
    """The first non-comment line's cells, read from at most 64 KiB of the file; None when it is not a regular
    file (a FIFO would block the open, /dev/zero never ends a line: the record's own reader refuses those with
    its message) or cannot be read."""
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return None
        with open(path, encoding="utf-8", errors="replace") as fh:
            head = fh.read(65536)
    except OSError:
        return None
    for line in head.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            return [c.strip() for c in line.split(",")]
    return None


def is_liquid_record(path) -> bool:
    """True when the CSV or Parquet file at ``path`` has a liquid engine's SI columns (``LIQUID_MARK``); a
    Parquet file's are read from its footer alone (pyarrow imported only then)."""
    path = os.fspath(path)
    header = parquet_names(path) if is_parquet(path) else _header(path)
    return header is not None and all(c in header for c in LIQUID_MARK)


def mounting_of(scenario) -> str:
    """"rods" or "shake-table": the [liquid] mounting of ``scenario`` (rods without a [liquid] table)."""
    liquid = getattr(scenario, "liquid", None)
    return "rods" if liquid is None else liquid.mounting


def read_liquid_record(path, scenario, signals=None) -> Record:
    """A fit's Record (physical units) from a liquid engine's SI record, CSV or Parquet, through the [tank] of
    ``scenario``; ``signals`` None: ``DEFAULT_SIGNALS`` of the scenario's mounting."""
    path = os.fspath(path)
    signals = DEFAULT_SIGNALS[mounting_of(scenario)] if signals is None else tuple(signals)
    if not signals:
        raise InputError(f"{path}: --signals is empty; give one or more of {', '.join(LIQUID_SIGNALS)}")
    for s in signals:
        if s not in LIQUID_SIGNALS:
            raise InputError(f"--signals: {s!r} is not a signal of a liquid record; allowed: "
                             f"{', '.join(LIQUID_SIGNALS)}")
        if signals.count(s) > 1:
            raise InputError(f"--signals: {s!r} is given twice")
    tank = getattr(scenario, "tank", None)
    if tank is None:
        raise InputError(f"{path}: a liquid engine's record (SI: t [s], X [m], ...) needs a scenario with a [tank] "
                         f"table, whose pendulum (m, l, theta0) converts it; {scenario.path or scenario.name} has none")
    table = mounting_of(scenario) == "shake-table"
    for s in signals:
        if table and s in ("x_tank", "phi"):
            raise InputError(f"--signals {s}: on a shake table ({scenario.path or scenario.name}) the tank's motion is "
                             f"prescribed, not a response to fit; fit force (the liquid's force on the tank)")
        if not table and s == "force":
            raise InputError(f"--signals force: the liquid's force on the tank is fitted on a shake table; on the rods "
                             f"({scenario.path or scenario.name}) fit the tank's motion, x_tank")
    if is_parquet(path):
        _, values = parquet_columns(path, lambda names: _needed(path, names))
        rows = None  # a Parquet row is named by its index (``parquet_columns``), the Record's "sample k"
        if values["t"].size < 3:
            raise InputError(f"{path}: the record has {values['t'].size} samples; at least 3 are needed")
    else:
        values, rows = _csv_values(path)
    on_table = np.max(np.abs(values["phi"])) == 0.0 and np.max(np.abs(values["X"])) > 0.0
    if on_table != table:
        what = "a shake-table record (column 'phi' is 0 throughout while X moves)" if on_table else \
            "a record of the tank on the rods (column 'phi' moves)"
        raise InputError(f"{path}: {what}, but the scenario {scenario.path or scenario.name} has [liquid] mounting "
                         f"= {mounting_of(scenario)!r}; fit it with the scenario of its own mounting")
    return _to_record(values, scenario, signals, path, rows)


def _needed(where: str, names) -> list[str]:
    """The columns a fit reads of a liquid record (``LIQUID_MARK``), refused naming those ``names`` lacks."""
    missing = [c for c in LIQUID_MARK if c not in names]
    if missing:
        raise InputError(f"{where}: a liquid engine's record without column(s) {', '.join(map(repr, missing))}; "
                         f"its record has {', '.join(LIQUID_MARK)}")
    return list(LIQUID_MARK)


def _csv_values(path: str) -> tuple[dict, np.ndarray]:
    """({column: values} of ``LIQUID_MARK``, file line of each sample) of a liquid record's CSV."""
    text = read_text(path, "data file", MAX_RECORD_BYTES)
    numbered = _rows(path, text)
    if not numbered:
        raise InputError(f"{path}: the file is empty; expected a liquid engine's record (header "
                         f"{','.join(LIQUID_MARK)}, ...)")
    header_line, header = numbered[0]
    header = [h.strip() for h in header]
    for j, name in enumerate(header):
        if header.index(name) != j:
            raise InputError(f"{path}: row {header_line}, column {j + 1}: column {excerpt(name)} appears twice")
    need = _needed(f"{path}: row {header_line}", header)
    cols = [header.index(c) for c in need]
    data_rows = numbered[1:]
    if len(data_rows) < 3:
        raise InputError(f"{path}: the record has {len(data_rows)} samples; at least 3 are needed")
    values = {c: np.empty(len(data_rows)) for c in need}
    rows = np.empty(len(data_rows), dtype=int)
    for r, (line, row) in enumerate(data_rows):
        if len(row) != len(header):
            raise InputError(f"{path}: row {line}: {len(row)} fields, the header has {len(header)}")
        for j in cols:
            cell = row[j]
            try:
                v = decimal(cell)
            except ValueError as exc:
                if str(exc) != "is not finite":
                    raise InputError(
                        f"{path}: row {line}, column {header[j]!r}: {excerpt(cell)} is not a number "
                        f"(expected a number such as 0.25 or -1.5e-3)") from None
                v = math.nan
            if not math.isfinite(v):
                raise InputError(f"{path}: row {line}, column {header[j]!r}: value is {excerpt(cell)}; every "
                                 f"sample must be a finite number")
            values[header[j]][r] = v
        rows[r] = line
    return values, rows


def _to_record(values: dict, scenario, signals, path, rows) -> Record:
    model = scenario.tank["model"]
    m_liq = float(np.median(values["mass"]))
    out = {}
    for s in signals:
        if s == "x_tank":
            out[s] = values["X"]
        elif s == "phi":
            out[s] = values["phi"]
        elif s == "force":
            out[s] = values["force"]
        else:
            out[s] = np.arcsin(np.clip(m_liq * values["x_cm"] / (model["m"] * model["l"]), -1.0, 1.0))
    return Record(t=values["t"], signals=out, units="physical", path=path, rows=rows,
                  meta={"liquid": True, "m_liquid": m_liq, "signals_from": {s: LIQUID_SIGNALS[s] for s in signals}})


def measured_columns(rec, noise_x: float, seed: int, L: float, noise_force: float = 0.0) -> dict:
    """The columns ``LIQUID_MARK`` of a LiquidRecord ``rec`` as a sensor would give them: seeded Gaussian noise of
    standard deviation ``noise_x`` [m] on the tank's displacement X, and phi = asin(X/L) of the noisy X (one
    displacement sensor on the tank; on a shake table, whose X is prescribed, X and phi = 0 as written);
    ``noise_force`` [N] on the force (a load cell under the tank); x_cm, mass as the engine wrote them."""
    rng = np.random.default_rng(seed)
    c = rec.columns
    table = rec.info.get("mounting") == "shake-table"
    X = np.asarray(c["X"], float) + (0.0 if table else rng.normal(0.0, noise_x, len(c["X"])))
    F = np.asarray(c["force"], float) + (rng.normal(0.0, noise_force, len(c["force"])) if noise_force else 0.0)
    phi = np.zeros_like(X) if table else np.arcsin(X / L)
    return {"t": np.asarray(c["t"], float), "X": X, "phi": phi, "force": F,
            "x_cm": np.asarray(c["x_cm"], float), "mass": np.asarray(c["mass"], float)}


def liquid_csv(columns: dict, digits: int = SHIPPED_DIGITS, comment: str = "") -> str:
    """``columns`` (``measured_columns``) as the CSV a fit reads (header ``LIQUID_MARK``; ``comment`` as # lines)."""
    lines = [f"# {line}" for line in comment.splitlines()] + [",".join(LIQUID_MARK)]
    table = np.column_stack([columns[k] for k in LIQUID_MARK])
    lines += [",".join(f"{v:.{digits}g}" for v in row) for row in table]
    return "\n".join(lines) + "\n"


def liquid_fit_record(scenario, *, noise_x: float, seed: int, signals=None, trajectory=None,
                      noise_force: float = 0.0):
    """(Record, Trajectory): the liquid engine's run of ``scenario`` (or the given ``trajectory`` of it) as a
    fit's record, with the noise of ``measured_columns``."""
    if trajectory is None:
        from sloshval.engines.registry import run_engine  # noqa: PLC0415  (defers the engines)

        trajectory = run_engine("shallow-water", scenario)
    cols = measured_columns(trajectory.meta["liquid"], noise_x, seed, scenario.physical.L, noise_force)
    signals = DEFAULT_SIGNALS[mounting_of(scenario)] if signals is None else tuple(signals)
    rec = _to_record(cols, scenario, signals, None, None)
    return Record(t=rec.t, signals=rec.signals, units="physical",
                  meta={**rec.meta, "noise_x": noise_x, "seed": int(seed)}), trajectory
