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

A record may also be a Parquet file (recognised by its content: Parquet's magic bytes ``PAR1``, whatever its
name): the same columns, the same checks, its rows named by their 0-based index (pandas' index) where a
CSV's are named by their line. Its cells are numbers already (float or integer columns; a null, NaN or
infinity is refused as a gap); the file is bounded by ``MAX_RECORD_BYTES`` and so are its decoded columns
(float64). pyarrow is imported only when a Parquet file is read.
"""

from __future__ import annotations

import csv
import io
import math
import os
import stat
from dataclasses import dataclass, field

import numpy as np

from sloshval.core.errors import InputError
from sloshval.core.textfile import MiB, decimal, excerpt, read_bytes, read_text, shorten

__all__ = ["SIGNALS", "UNITS", "Record", "read_record", "noise_level", "model_signals", "write_record", "LIQUID_MARK",
           "PARQUET_MAGIC", "is_parquet", "parquet_names", "parquet_columns"]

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
#: columns that mark a liquid engine's SI record (``LiquidRecord.column_names``; ``sloshval.fitting.liquid``)
LIQUID_MARK = ("t", "X", "phi", "force", "x_cm", "mass")
#: the four bytes every Parquet file starts and ends with
PARQUET_MAGIC = b"PAR1"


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
    if is_parquet(path):
        return _read_parquet_record(path, units)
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
    _refuse_partial_liquid(f"{path}: row {header_line}", header)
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


def _refuse_partial_liquid(where: str, header) -> None:
    """A header with a liquid record's own columns (X, x_cm, mass: no plain record has them) that lacks some of
    ``LIQUID_MARK``: refused naming what is missing, rather than as an unknown column."""
    if any(name in LIQUID_MARK and name not in SIGNALS and name != "t" for name in header):
        missing = [c for c in LIQUID_MARK if c not in header]
        raise InputError(f"{where}: a liquid engine's record without column(s) {', '.join(map(repr, missing))}; "
                         f"its record has {', '.join(LIQUID_MARK)}")


def is_parquet(path) -> bool:
    """True when ``path`` is a regular file whose first bytes are Parquet's magic ``PAR1``: the content decides,
    not the name (a Parquet file cut short is still one, refused by its reader)."""
    try:
        fd = os.open(os.fspath(path), os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except (OSError, TypeError, ValueError):
        return False
    try:
        return stat.S_ISREG(os.fstat(fd).st_mode) and os.read(fd, len(PARQUET_MAGIC)) == PARQUET_MAGIC
    except OSError:
        return False
    finally:
        os.close(fd)


def _parquet_file(path: str, data: bytes):
    """(pyarrow ParquetFile, its column names without pandas' stored index) of the Parquet bytes ``data``."""
    import pyarrow as pa  # noqa: PLC0415  (defers pyarrow: only a Parquet record needs it)
    import pyarrow.parquet as pq  # noqa: PLC0415

    if len(data) < 12 or not data.endswith(PARQUET_MAGIC):
        raise InputError(f"{path}: starts as a Parquet file (bytes PAR1) but does not end as one: cut short or "
                         f"not Parquet; expected a record (a CSV, or a Parquet table of t and signal columns)")
    try:
        pf = pq.ParquetFile(pa.BufferReader(data))
        schema = pf.schema_arrow
        index = (schema.pandas_metadata or {}).get("index_columns", [])
    except (pa.ArrowException, OSError, ValueError, TypeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a readable Parquet file ({shorten(str(exc), 60)}); expected a record "
                         f"(a CSV, or a Parquet table of t and signal columns)") from None
    names = [n for n in schema.names if n not in index]
    for j, name in enumerate(names):
        if names.index(name) != j:
            raise InputError(f"{path}: column {j + 1}: column {excerpt(name)} appears twice")
    return pf, names


def parquet_names(path) -> list[str] | None:
    """The column names of the Parquet file at ``path`` (pandas' stored index left out), read from its footer
    alone; None when it cannot be read (its reader then says why)."""
    import pyarrow as pa  # noqa: PLC0415  (defers pyarrow)
    import pyarrow.parquet as pq  # noqa: PLC0415

    try:
        schema = pq.read_schema(os.fspath(path))
        index = (schema.pandas_metadata or {}).get("index_columns", [])
    except (pa.ArrowException, OSError, ValueError, TypeError, UnicodeDecodeError):
        return None
    return [n for n in schema.names if n not in index]


def parquet_columns(path, pick) -> tuple[list[str], dict]:
    """(all column names, {name: float64 array}) of the Parquet record at ``path``: ``pick(names)`` checks the
    names (refusing a table that is not the expected kind) and returns those to read. Bounded as a CSV record
    (the file by ``MAX_RECORD_BYTES``, the columns read by as many float64 bytes); every cell read is a finite
    number and ``t`` (when read) increases, or the row is refused naming its index (0-based) and the column."""
    import pyarrow as pa  # noqa: PLC0415  (defers pyarrow)

    path = os.fspath(path)
    data = read_bytes(path, "data file", MAX_RECORD_BYTES)
    pf, names = _parquet_file(path, data)
    wanted = list(pick(names))
    rows = pf.metadata.num_rows
    if rows * max(len(wanted), 1) * 8 > MAX_RECORD_BYTES:
        raise InputError(f"{path}: the data file holds {rows} rows of {len(wanted)} columns, "
                         f"{rows * len(wanted) * 8 / MiB:.3g} MiB as numbers, more than the "
                         f"{MAX_RECORD_BYTES / MiB:.3g} MiB allowed")
    for name in wanted:
        kind = pf.schema_arrow.field(name).type
        if not (pa.types.is_floating(kind) or pa.types.is_integer(kind)):
            raise InputError(f"{path}: column {name!r} holds {shorten(str(kind), 24)}, not numbers; a record's "
                             f"columns are float or integer")
    try:
        table = pf.read(columns=wanted)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable Parquet file ({shorten(str(exc), 60)}); expected a record "
                         f"(a CSV, or a Parquet table of t and signal columns)") from None
    out = {}
    for name in wanted:
        col = table.column(name)
        if col.null_count:
            k = int(np.flatnonzero(np.asarray(col.is_null()))[0])
            raise InputError(f"{path}: row index {k}, column {name!r}: value is null (missing, or a NaN as "
                             f"pandas writes it); every sample must be a finite number (a gap is refused, not "
                             f"interpolated)")
        y = np.asarray(col.to_numpy(), dtype=np.float64)
        bad = np.flatnonzero(~np.isfinite(y))
        if bad.size:
            k = int(bad[0])
            raise InputError(f"{path}: row index {k}, column {name!r}: value is {float(y[k])!r}; every sample must "
                             f"be a finite number (a gap is refused, not interpolated)")
        out[name] = y
    if "t" in out:  # the Record's own check, with the row named as a Parquet row is
        step = np.diff(out["t"])
        if np.any(step <= 0):
            k = int(np.flatnonzero(step <= 0)[0]) + 1
            raise InputError(f"{path}: row index {k}, column 't': t = {float(out['t'][k])!r} does not increase "
                             f"(previous t = {float(out['t'][k - 1])!r}); times must be strictly increasing")
    return names, out


def _read_parquet_record(path: str, units: str) -> Record:
    """``read_record`` of a Parquet file: the CSV's header checks on its column names."""
    known = ("t", *SIGNALS)

    def pick(names):
        if not any(name in known for name in names):  # not a record at all: quote nothing of it
            raise InputError(f"{path}: a Parquet table that does not look like a record; expected columns `t` and "
                             f"signals ({', '.join(SIGNALS)}), or a liquid engine's record ({', '.join(LIQUID_MARK)})")
        _refuse_partial_liquid(path, names)
        for j, name in enumerate(names):
            if name not in known:
                raise InputError(f"{path}: column {j + 1}: unknown column {excerpt(name)} "
                                 f"(known: t, {', '.join(SIGNALS)})")
        if "t" not in names:
            raise InputError(f"{path}: no `t` column (the columns are {','.join(names)})")
        return names

    names, values = parquet_columns(path, pick)
    return Record(t=values["t"], signals={n: values[n] for n in names if n != "t"}, units=units, path=path)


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
