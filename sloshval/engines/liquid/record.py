"""`LiquidRecord`: what the shallow-water engine measured, in SI units, beside its `Trajectory`.

A run's `Trajectory` (``meta["liquid"]``) carries the paper's coordinates; the record keeps the liquid's
own quantities at the same output times:

| column | unit | what |
|---|---|---|
| t | s | physical time (t_bar / sqrt(g/l)) |
| X, X_dot | m, m/s | the tank's displacement and velocity (on the rods X = L sin phi) |
| phi, phi_dot | rad, rad/s | the rods' angle and rate (0 on a shake table) |
| force | N | the liquid's horizontal force on the tank: the walls' momentum flux of the last step |
| force_peak | N | the largest |force| of any step since the previous sample (signed) |
| force_mean | N | the walls' impulse since the previous sample over that interval (a force averaged over dt_out) |
| eta_left, eta_right | m | free-surface elevation above the still level at x = 0 and x = a |
| probe_<x> | m | elevation at each probe (x in m from the left wall) |
| x_cm, v_cm | m, m/s | the liquid's centre of mass from the tank's centre, and its rate (relative) |
| mass | kg | the liquid's mass |
| momentum | kg m/s | the liquid's momentum relative to the tank |
| energy | J | mechanical energy (rods: of tank and liquid, from rest; shake table: the liquid's, relative) |
| input_work, rod_dissipation | J | the excitation field's work and the rods' damping loss so far |
| g_eff | m/s^2 | g - F_y + a_y, the gravity the liquid felt |

``to_csv`` and ``to_parquet`` write the time series (the same columns, in ``column_names`` order, to full
precision: 17 significant digits in the CSV, float64 in the Parquet). ``surface`` holds the depth h of every
cell at every output time; ``surface_frame`` gives it as a long table (t, x, h, eta, u), the surface Parquet
file of ``sloshval run --out``.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field

import numpy as np

from sloshval.core import atomic
from sloshval.core.textfile import csv_text

__all__ = ["LiquidRecord"]


@dataclass(frozen=True, eq=False)
class LiquidRecord:
    """The liquid engine's SI record of one run (see the module docstring for the columns)."""

    columns: dict  #: name -> (N,) array
    x: np.ndarray  #: (cells,) cell centres [m] from the left wall
    surface: np.ndarray  #: (N, cells) depth [m]
    velocity: np.ndarray  #: (N, cells) velocity relative to the tank [m/s]
    probes: tuple = ()  #: probe positions [m]
    probe_elevation: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))  #: (N, probes) [m]
    depth: float = 0.0  #: still depth [m]
    info: dict = field(default_factory=dict)  #: mounting, tank, settings, steps, CFL

    @property
    def t(self) -> np.ndarray:
        return self.columns["t"]

    def column_names(self) -> list[str]:
        return [*self.columns, *(f"probe_{p:g}" for p in self.probes)]

    def table(self) -> np.ndarray:
        """(N, columns) in ``column_names`` order."""
        cols = [self.columns[k] for k in self.columns]
        if self.probes:
            cols += [self.probe_elevation[:, j] for j in range(len(self.probes))]
        return np.column_stack(cols)

    def to_csv(self, path=None) -> str:
        """The time series as CSV (header first, 17 significant digits); with ``path`` written atomically."""
        text = csv_text(self.column_names(), self.table())
        if path is not None:
            atomic.write_text(path, text)
        return text

    def to_parquet(self) -> bytes:
        """The time series as Parquet bytes: the columns of ``to_csv``, in its order, float64 (pyarrow)."""
        import pyarrow as pa  # noqa: PLC0415  (defers pyarrow: only the Parquet output needs it)
        import pyarrow.parquet as pq  # noqa: PLC0415

        table = self.table()
        arrays = [pa.array(np.ascontiguousarray(table[:, j], dtype=np.float64)) for j in range(table.shape[1])]
        buf = io.BytesIO()
        pq.write_table(pa.Table.from_arrays(arrays, names=self.column_names()), buf)
        return buf.getvalue()

    def surface_frame(self):
        """The free surface as a pandas DataFrame, one row per output time and cell: t [s], x [m], h [m],
        eta = h - still depth [m], u [m/s] (relative to the tank)."""
        import pandas as pd  # noqa: PLC0415  (defers pandas: only the Parquet output needs it)

        n, cells = self.surface.shape
        return pd.DataFrame({
            "t": np.repeat(self.t, cells), "x": np.tile(self.x, n), "h": self.surface.reshape(-1),
            "eta": self.surface.reshape(-1) - self.depth, "u": self.velocity.reshape(-1),
        })

    def surface_parquet(self) -> bytes:
        """``surface_frame`` as Parquet bytes (pyarrow)."""
        buf = io.BytesIO()
        self.surface_frame().to_parquet(buf, index=False)
        return buf.getvalue()
