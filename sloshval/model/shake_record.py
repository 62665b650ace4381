"""`TableRecord`: what a pendulum engine on a shake table measured, in SI units, beside its `Trajectory`.

A pendulum engine run on a shake table (docs/liquid.md, "The pendulum engines on a shake table") puts one
in ``meta["shake_table"]``, the counterpart of the liquid engine's ``meta["liquid"]``; ``sloshval run
--out`` writes it as ``<engine>.table.csv``. The liquid of the tank is its rigid part m_rigid = m_liquid - m,
which moves with the tank, and the pendulum's mass m at l from the pivot, so the liquid's momentum is

    P = m_rigid X' + m (X' + l cos(theta) theta')

and the horizontal force the liquid exerts on the tank is (Newton on the liquid, the table's own field
being zero)

    force = -dP/dt = -m_liquid X'' - m a_bob,        a_bob = l (theta'' cos(theta) - theta'^2 sin(theta))

(a_bob: the pendulum mass's horizontal acceleration relative to the tank), the quantity the liquid
engine's ``force`` column measures from its wall fluxes. Columns:

| column | unit | what |
|---|---|---|
| t | s | physical time (t_bar / sqrt(g/l)) |
| X, X_dot, X_ddot | m, m/s, m/s^2 | the table's prescribed displacement, velocity, acceleration |
| theta, theta_dot, theta_ddot | rad, rad/s, rad/s^2 | the pendulum's angle and its rates (the engine's own) |
| a_bob | m/s^2 | the pendulum mass's horizontal acceleration relative to the tank (the engine's own) |
| momentum | kg m/s | P above |
| force | N | the liquid's horizontal force on the tank, -dP/dt |
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sloshval.core import atomic
from sloshval.core.errors import EngineError
from sloshval.core.textfile import csv_text
from sloshval.model.params import DimensionlessParams, PhysicalParams
from sloshval.model.trajectory import Trajectory

__all__ = ["TableRecord", "table_record", "table_trajectory", "COLUMNS"]

COLUMNS = ("t", "X", "X_dot", "X_ddot", "theta", "theta_dot", "theta_ddot", "a_bob", "momentum", "force")


@dataclass(frozen=True, eq=False)
class TableRecord:
    """A pendulum engine's SI record of one shake-table run (see the module docstring for the columns)."""

    columns: dict  #: name -> (N,) array, in COLUMNS order
    info: dict = field(default_factory=dict)  #: m_liquid, m, l, the derivative of X (analytic or differences)

    @property
    def t(self) -> np.ndarray:
        return self.columns["t"]

    def column_names(self) -> list[str]:
        return list(self.columns)

    def table(self) -> np.ndarray:
        return np.column_stack([self.columns[k] for k in self.columns])

    def to_csv(self, path=None) -> str:
        """The time series as CSV (header first, 17 significant digits); with ``path`` written atomically."""
        text = csv_text(self.column_names(), self.table())
        if path is not None:
            atomic.write_text(path, text)
        return text


def table_record(t, motion, theta, theta_dot, theta_ddot, m_liquid: float, m: float, l: float, a_bob=None,
                 info: dict | None = None) -> TableRecord:
    """The record from the samples: ``t`` [s], ``motion`` (X, X', X'' of t), the pendulum's angle and rates
    [rad, rad/s, rad/s^2]; ``a_bob`` [m/s^2] the engine's own relative acceleration of the pendulum mass, or
    None for l (theta'' cos theta - theta'^2 sin theta)."""
    t = np.asarray(t, dtype=float)
    X = np.array([motion.position(float(s)) for s in t])
    Xd = np.array([motion.velocity(float(s)) for s in t])
    Xdd = np.array([motion.acceleration(float(s)) for s in t])
    th, dth, ddth = (np.asarray(v, dtype=float) for v in (theta, theta_dot, theta_ddot))
    if a_bob is None:
        a_bob = l * (ddth * np.cos(th) - dth**2 * np.sin(th))
    a_bob = np.asarray(a_bob, dtype=float)
    m_rigid = m_liquid - m
    momentum = m_rigid * Xd + m * (Xd + l * np.cos(th) * dth)
    force = -m_liquid * Xdd - m * a_bob
    cols = dict(zip(COLUMNS, (t, X, Xd, Xdd, th, dth, ddth, a_bob, momentum, force)))
    return TableRecord(columns=cols, info={"m_liquid": float(m_liquid), "m": float(m), "l": float(l),
                                           "derivatives": "analytic" if motion.analytic else "finite differences",
                                           **(info or {})})


def table_trajectory(t_bar, x1, v1, physical: PhysicalParams, dim: DimensionlessParams, source: str, excitation,
                     record: TableRecord, message: str, meta: dict) -> Trajectory:
    """A shake-table run in paper coordinates: x1 = theta/theta0 and, as the liquid engine writes the table,
    x2 = asin(X/L)/theta0 (the rods' angle that would put the tank at X), v2 = X'/(L cos(asin(X/L)) theta0 w).
    Refuses a table that moves the tank L or more (no such angle)."""
    P = physical
    w, th0 = P.time_scale, P.theta0
    X, Xd = record.columns["X"], record.columns["X_dot"]
    ratio = X / P.L
    if np.max(np.abs(ratio)) >= 1.0:
        raise EngineError(f"{source}: the shake table moves the tank {float(np.max(np.abs(X))):.4g} m, beyond the "
                          f"rods' length L = {P.L:g} m that expresses it as x2")
    phi = np.arcsin(ratio)
    x = np.column_stack([x1, phi / th0])
    v = np.column_stack([v1, Xd / (P.L * np.cos(phi)) / (th0 * w)])
    return Trajectory(t=np.asarray(t_bar, dtype=float), x=x, v=v, source=source, params=dim, physical=P,
                      excitation=excitation, message=message, meta={**meta, "mounting": "shake-table",
                                                                     "shake_table": record})

