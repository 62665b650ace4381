"""Measured records for `sloshval fit`: reading, checking, noise levels, and the model's view of them.

A record is a CSV file with a ``t`` column and any subset of the observed signals
(``SIGNALS``). Units are ``"dimensionless"`` (the paper's: t is t_bar, x_tank in units of
the rod length L, a_tank = d^2(x_tank/L)/dt_bar^2) or ``"physical"`` (t in s, x_tank in m,
a_tank in m/s^2). Angles theta, phi are in rad and x1 = theta/theta0, x2 = phi/theta0 are
dimensionless in both. Sampling may be irregular.

Bad data is refused with a message that names the file, the row (as the file's line number,
the header being line 1) and the column. The file is read by the one bounded reader of user
files (``sloshval.core.textfile.read_text``: regular files only, at most ``MAX_RECORD_BYTES``),
numbers follow its one syntax (``decimal``), and a message quotes at most a short sanitised
excerpt of a cell or column name, nothing when the header does not look like a record's.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field

import numpy as np

from sloshval.core.errors import InputError
from sloshval.core.textfile import MiB, decimal, excerpt, read_text

__all__ = ["SIGNALS", "UNITS", "Record", "read_record", "noise_level", "model_signals", "write_record"]

#: signal name -> (dimensionless unit, physical unit, what it is)
SIGNALS = {
    "x1": ("1", "1", "pendulum angle over the wall angle, theta/theta0"),
    "x2": ("1", "1", "rod angle over the wall angle, phi/theta0"),
    "theta": ("rad", "rad", "pendulum angle from the downward vertical"),
    "phi": ("rad", "rad", "rod angle from the upward vertical"),
    "x_tank": ("L", "m", "tank displacement L sin(phi)"),
    "a_tank": ("L per t_bar^2", "m/s^2", "tank acceleration d^2 x_tank/dt^2"),
    "force": ("N", "N", "the liquid's horizontal force on the tank (a shake-table scenario only)"),
}
UNITS = ("dimensionless", "physical")
#: a record of a million samples of t and four signals at full precision is about 90 MiB
MAX_RECORD_BYTES = 128 * MiB


@dataclass(frozen=True, eq=False)
class Record:
    """A checked record: times ``t`` (strictly increasing, in the record's units) and
    ``signals`` (name -> array of the same length), in the order of the file's columns."""

    t: np.ndarray
    signals: dict
    units: str = "dimensionless"
    path: str | None = None
    rows: np.ndarray | None = None  #: file line number of each sample (header = line 1)
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        where = self.path or "record"
        if self.units not in UNITS:
            raise InputError(f"{where}: `units` must be one of {', '.join(UNITS)}, got {self.units!r}")
        t = np.array(self.t, dtype=float).reshape(-1)
        if not self.signals:
            raise InputError(f"{where}: the record has no observed signal; give at least one of "
                             f"{', '.join(SIGNALS)} beside t")
        sig = {}
        for name, y in self.signals.items():
            if name not in SIGNALS:
                raise InputError(f"{where}: column {name!r} is not a known signal (known: t, {', '.join(SIGNALS)})")
            y = np.array(y, dtype=float).reshape(-1)
            if y.shape != t.shape:
                raise InputError(f"{where}: column {name!r} has {y.size} samples, t has {t.size}")
            bad = np.flatnonzero(~np.isfinite(y))
            if bad.size:
                raise InputError(f"{where}: {self._row(bad[0])}, column {name!r}: value is {float(y[bad[0]])!r}; "
                                 f"every sample must be a finite number")
            y.setflags(write=False)
            sig[name] = y
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise InputError(f"{where}: {self._row(bad[0])}, column 't': value is {float(t[bad[0]])!r}; "
                             f"times must be finite numbers")
        if t.size < 3:
            raise InputError(f"{where}: the record has {t.size} samples; at least 3 are needed")
        step = np.diff(t)
        if np.any(step <= 0):
            k = int(np.flatnonzero(step <= 0)[0]) + 1
            raise InputError(f"{where}: {self._row(k)}, column 't': t = {float(t[k])!r} does not increase "
                             f"(previous t = {float(t[k - 1])!r}); times must be strictly increasing")
        t.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "signals", sig)

    def _row(self, k: int) -> str:
        if self.rows is not None:
            return f"row {int(self.rows[k])}"
        return f"sample {int(k)}"

    def row(self, k: int) -> str:
        """'row N' (file line) or 'sample k' for sample index k."""
        return self._row(k)

    @property
    def names(self) -> tuple:
        return tuple(self.signals)

    def __len__(self) -> int:
        return self.t.size


def read_record(path, units: str = "dimensionless") -> Record:
    """Read and check a CSV record (see the module docstring). Every refusal names the file,
    the row and the column."""
    path = os.fspath(path)
    if units not in UNITS:
        raise InputError(f"--units must be one of {', '.join(UNITS)}, got {units!r}")
    text = read_text(path, "data file", MAX_RECORD_BYTES)
    numbered = _rows(path, text)
    if not numbered:
        raise InputError(f"{path}: the file is empty; expected a header line with `t` and signal columns")
    header_line, header = numbered[0]
    header = [h.strip() for h in header]
    known = ("t", *SIGNALS)
    if not any(name in known for name in header):  # not a record at all: quote nothing of it
        raise InputError(f"{path}: row {header_line}: this does not look like a record; expected a CSV header "
                         f"line naming `t` and signal columns ({', '.join(SIGNALS)})")
    for j, name in enumerate(header):
        if name not in known:
            raise InputError(f"{path}: row {header_line}, column {j + 1}: unknown column {excerpt(name)} "
                             f"(known: t, {', '.join(SIGNALS)})")
        if header.index(name) != j:
            raise InputError(f"{path}: row {header_line}, column {j + 1}: column {name!r} appears twice")
    if "t" not in header:
        raise InputError(f"{path}: row {header_line}: no `t` column (the header is {','.join(header)})")
    data_rows = numbered[1:]
    values = np.empty((len(data_rows), len(header)))
    rows = np.empty(len(data_rows), dtype=int)
    for r, (line, row) in enumerate(data_rows):
        if len(row) != len(header):
            raise InputError(f"{path}: row {line}: {len(row)} fields, the header has {len(header)} "
                             f"({','.join(header)})")
        for j, cell in enumerate(row):
            try:
                v = decimal(cell)
            except ValueError as exc:
                if str(exc) == "is not finite":
                    v = math.nan
                else:
                    why = "" if str(exc) == "is not a number" else f"it {exc}; "
                    raise InputError(f"{path}: row {line}, column {header[j]!r}: {excerpt(cell)} is not a number "
                                     f"({why}expected a number such as 0.25 or -1.5e-3)") from None
            if not math.isfinite(v):
                raise InputError(f"{path}: row {line}, column {header[j]!r}: value is {excerpt(cell)}; every "
                                 f"sample must be a finite number (a gap is refused, not interpolated)")
            values[r, j] = v
        rows[r] = line
    jt = header.index("t")
    signals = {name: values[:, j] for j, name in enumerate(header) if name != "t"}
    return Record(t=values[:, jt], signals=signals, units=units, path=path, rows=rows)


def _rows(path: str, text: str) -> list:
    """(line number, cells) of the non-blank, non-comment (#) lines of ``text``."""
    reader = csv.reader(io.StringIO(text, newline=""))
    out = []
    while True:
        try:
            row = next(reader)
        except StopIteration:
            return out
        except csv.Error:  # a cell over csv's field limit, a NUL byte, a broken quote: not a record's line
            raise InputError(f"{path}: row {reader.line_num}: not a CSV line (a NUL byte, a broken quote or a "
                             f"cell over 128 KiB); expected a record (header `t,...`, then numbers)") from None
        if row and not row[0].lstrip().startswith("#") and any(cell.strip() for cell in row):
            out.append((reader.line_num, row))


def write_record(record: Record, path) -> None:
    """Write ``record`` as CSV (t first, 17 significant digits), atomically."""
    path = os.fspath(path)
    names = list(record.signals)
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["t", *names])
        cols = [record.t, *(record.signals[n] for n in names)]
        for row in zip(*cols):
            w.writerow([f"{v:.17g}" for v in row])
    os.replace(tmp, path)


def noise_level(t, y) -> float:
    """Noise standard deviation of a sampled signal, estimated from the data alone.

    Each interior sample is compared with the straight line through its two neighbours,
    d_k = y_k - ((1 - w) y_(k-1) + w y_(k+1)), w = (t_k - t_(k-1))/(t_(k+1) - t_(k-1)); for
    white noise of level s, var d_k = s^2 (1 + (1 - w)^2 + w^2). The level is the normalised
    median absolute d_k (1.4826 median |d_k|/sqrt(1 + (1 - w)^2 + w^2)): the median ignores the
    few samples where the signal itself bends sharply (wall impacts), and the smooth part of the
    signal adds only its curvature times the spacing squared.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    w = (t[1:-1] - t[:-2]) / (t[2:] - t[:-2])
    d = y[1:-1] - ((1.0 - w) * y[:-2] + w * y[2:])
    f = np.sqrt(1.0 + (1.0 - w) ** 2 + w**2)
    s = 1.4826 * float(np.median(np.abs(d) / f))
    # an exactly smooth (noise-free) record would give weights without bound; floor the level at
    # rounding of the signal's size so that weighting stays finite
    return max(s, 1e-12 * float(np.max(np.abs(y))), 1e-300)


def model_signals(names, x, v, a, theta0: float, units: str, L: float, w: float) -> dict:
    """The observed signals of a model state, in the record's units.

    x, v, a: (N, 2) positions, t_bar-velocities and t_bar-accelerations in paper coordinates;
    theta0 [rad]; L [m] rod length; w = sqrt(g/l) [1/s] (t_bar = w t). ``a`` may be None when
    ``a_tank`` is not asked for.
    """
    out = {}
    phi = theta0 * x[:, 1]
    for name in names:
        if name == "x1":
            out[name] = x[:, 0]
        elif name == "x2":
            out[name] = x[:, 1]
        elif name == "theta":
            out[name] = theta0 * x[:, 0]
        elif name == "phi":
            out[name] = phi
        elif name == "x_tank":
            out[name] = np.sin(phi) * (L if units == "physical" else 1.0)
        elif name == "a_tank":
            dphi, ddphi = theta0 * v[:, 1], theta0 * a[:, 1]
            acc = np.cos(phi) * ddphi - np.sin(phi) * dphi**2  # d^2 sin(phi)/dt_bar^2
            out[name] = acc * (L * w * w if units == "physical" else 1.0)
        else:
            raise InputError(f"unknown signal {name!r}")
    return out
