"""A recorded excitation: ``table``, a CSV file of ``t,fx,fy`` interpolated linearly.

In dimensionless units the file gives t_bar and f_x, f_y directly; in physical units (seconds,
m/s^2) the profile must be bound to a rig (``bind``) before it is evaluated. Every error in the
file names the file and the line.
"""

from __future__ import annotations

import bisect
import csv
import dataclasses
import io
import math
from dataclasses import dataclass
from typing import ClassVar, final

import numpy as np

from sloshval.core.errors import InputError
from sloshval.core.textfile import MiB, decimal, excerpt, read_text, shorten
from sloshval.inputs.excitation.base import Excitation, internal_field, spec_field, validate_fields

__all__ = ["Table", "MAX_TABLE_BYTES"]


#: a recorded force of a million rows (t, fx, fy at full precision) is about 60 MiB
MAX_TABLE_BYTES = 64 * MiB


def _read_table(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a ``t,fx,fy`` CSV; every error names the file and line."""
    try:
        text = read_text(path, "table", MAX_TABLE_BYTES)
    except ValueError as exc:
        raise InputError(f"`table.path`: {exc}") from None
    rows: list[tuple[float, float, float]] = []
    header_seen = False
    reader = csv.reader(io.StringIO(text, newline=""))
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:  # a cell over csv's field limit (128 KiB), a NUL byte, a broken quote
            raise InputError(f"{path}:{reader.line_num}: not a CSV row: {shorten(str(exc), 60)}") from None
        lineno = reader.line_num
        if not cells or all(not c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            continue
        if not header_seen:
            names = [c.strip() for c in cells]
            if names != ["t", "fx", "fy"]:
                # a header naming none of t, fx, fy is no table's: quote nothing of that file
                got = f", got `{shorten(','.join(names))}`" if set(names) & {"t", "fx", "fy"} else \
                    "; this does not look like a table"
                raise InputError(f"{path}:{lineno}: the header must be `t,fx,fy`{got}")
            header_seen = True
            continue
        if len(cells) != 3:
            raise InputError(f"{path}:{lineno}: expected 3 cells (t, fx, fy), got {len(cells)}: "
                             f"{excerpt(','.join(cells))}")
        values = []
        for col, (name, cell) in enumerate(zip(("t", "fx", "fy"), cells), 1):
            try:
                v = decimal(cell)
            except ValueError as exc:
                if str(exc) == "is not finite":
                    raise InputError(f"{path}:{lineno}: `{name}` must be finite, got {excerpt(cell)} "
                                     f"(column {col})") from None
                why = "" if str(exc) == "is not a number" else f"it {exc}; "
                raise InputError(f"{path}:{lineno}: `{name}` is not a number: {excerpt(cell)} ({why}column {col}; "
                                 f"expected a number such as 0.25 or -1.5e-3)") from None
            if not math.isfinite(v):
                raise InputError(f"{path}:{lineno}: `{name}` must be finite, got {excerpt(cell)}")
            values.append(v)
        if rows and not values[0] > rows[-1][0]:
            raise InputError(f"{path}:{lineno}: times must increase strictly, got t={shorten(cells[0])} "
                             f"after t={rows[-1][0]!r}")
        rows.append(tuple(values))
    if not header_seen:
        raise InputError(f"{path}:1: the file is empty; expected the header `t,fx,fy` and at least two rows")
    if len(rows) < 2:
        raise InputError(f"{path}: at least two data rows are needed to interpolate, got {len(rows)}")
    data = np.array(rows)
    return data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy()


@final
@dataclass(frozen=True)
class Table(Excitation):
    """Recorded force from a CSV file with header ``t,fx,fy``, interpolated linearly.

    units = "dimensionless": t is t_bar and fx, fy are f_x, f_y (eq. 13).
    units = "physical": t in seconds and F_x, F_y in m/s^2 (force per unit mass); ``bind``
    converts with the rig's l, g, theta0. Outside the recorded time span ``force`` raises.
    """

    kind: ClassVar[str] = "table"
    path: str = spec_field("CSV file (relative paths resolve against the scenario's folder)", "string")
    units: str = spec_field('"dimensionless" (t_bar, f) or "physical" (s, m/s^2)', "choice",
                       default="dimensionless", choices=("dimensionless", "physical"))
    data: tuple | None = internal_field(default=None)
    bound_to: tuple | None = internal_field(default=None)  # (l, g, theta0) of the rig when physical

    def __post_init__(self):
        validate_fields(self)
        if self.data is None:
            object.__setattr__(self, "data", _read_table(self.path))
        t, fx, fy = (np.asarray(a, dtype=float) for a in self.data)
        if self.units == "physical" and self.bound_to is not None:
            l, g, theta0 = self.bound_to
            t, fx, fy = t * math.sqrt(g / l), fx / (g * theta0), fy / g
        for arr in (t, fx, fy):
            arr.setflags(write=False)
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_fx", fx)
        object.__setattr__(self, "_fy", fy)
        object.__setattr__(self, "_tlist", t.tolist())

    @classmethod
    def from_arrays(cls, t, fx, fy, units: str = "dimensionless", path: str = "<arrays>") -> Table:
        """A table from arrays (checked as a file would be)."""
        t, fx, fy = (np.asarray(a, dtype=float).reshape(-1) for a in (t, fx, fy))
        if not (t.size == fx.size == fy.size) or t.size < 2:
            raise InputError(f"`table`: t, fx, fy must have one equal length >= 2, got {t.size}, {fx.size}, {fy.size}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(fx)) and np.all(np.isfinite(fy))):
            raise InputError("`table`: t, fx, fy must be finite")
        if not np.all(np.diff(t) > 0):
            raise InputError("`table`: times must increase strictly")
        return cls(path=path, units=units, data=(t, fx, fy))

    @property
    def is_bound(self) -> bool:
        return self.units == "dimensionless" or self.bound_to is not None

    def bind(self, physical) -> Table:
        if self.units == "dimensionless":
            return self
        return dataclasses.replace(self, bound_to=(float(physical.l), float(physical.g), float(physical.theta0)))

    def _require_bound(self):
        if not self.is_bound:
            raise InputError(f"`table` {self.path!r} is in physical units: bind it to a rig "
                             f"(excitation.bind(physical_params)) before evaluating it")

    def span(self) -> tuple[float, float]:
        self._require_bound()
        return float(self._t[0]), float(self._t[-1])

    def _outside(self, t) -> ValueError:
        return ValueError(f"`table` {self.path!r}: t_bar={float(t)!r} lies outside the recorded span "
                          f"[{float(self._t[0])!r}, {float(self._t[-1])!r}]")

    def force(self, t: float) -> tuple[float, float]:
        self._require_bound()
        ts = self._tlist
        tol = 1e-12 * max(1.0, abs(ts[-1]))
        if t < ts[0] - tol or t > ts[-1] + tol:
            raise self._outside(t)
        k = min(max(bisect.bisect_right(ts, t) - 1, 0), len(ts) - 2)
        s = (t - ts[k]) / (ts[k + 1] - ts[k])
        fx, fy = self._fx, self._fy
        return (float(fx[k] + s * (fx[k + 1] - fx[k])), float(fy[k] + s * (fy[k + 1] - fy[k])))

    def force_array(self, t) -> np.ndarray:
        self._require_bound()
        t = np.asarray(t, dtype=float).reshape(-1)
        tol = 1e-12 * max(1.0, abs(self._t[-1]))
        bad = (t < self._t[0] - tol) | (t > self._t[-1] + tol)
        if np.any(bad):
            raise self._outside(float(t[np.argmax(bad)]))
        return np.column_stack([np.interp(t, self._t, self._fx), np.interp(t, self._t, self._fy)])
