"""`Trajectory`: the one result type of every engine (scipy, MuJoCo, STTT, exact orbits).

States are in the paper's coordinates (eq. 12): dimensionless time t_bar = t sqrt(g/l),
x1 = theta/theta0, x2 = phi/theta0 and their t_bar-derivatives v1 = x1', v2 = x2'.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sloshval.core import atomic
from sloshval.core.errors import EngineError, InputError
from sloshval.core.textfile import csv_text
from sloshval.model.params import DimensionlessParams, PhysicalParams

__all__ = ["Trajectory", "CSV_HEADER", "output_grid"]

CSV_HEADER = ("t", "x1", "x2", "v1", "v2")


def output_grid(t_end: float, dt_out: float) -> np.ndarray:
    """t_bar = k dt_out for k = 0, 1, ... while k dt_out <= t_end (+1e-9) (docs/design.md)."""
    if not (math.isfinite(t_end) and t_end > 0):
        raise InputError(f"`t_end` must be a finite number > 0, got {t_end!r}")
    if not (math.isfinite(dt_out) and dt_out > 0):
        raise InputError(f"`dt_out` must be a finite number > 0, got {dt_out!r}")
    count = int(math.floor((t_end + 1e-9) / dt_out)) + 1
    return np.arange(count) * dt_out


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A time history in paper coordinates.

    t: (N,) strictly increasing t_bar; x: (N, 2) = (x1, x2); v: (N, 2) = (x1', x2').
    ``source`` is the engine name; ``params`` the dimensionless set (theta0 included),
    ``physical`` the SI set where the engine had one; ``excitation`` what shook the rig;
    ``message`` the engine's own word on the run; ``meta`` engine settings (timestep, tolerances).
    Every sample is finite: an engine whose run diverged raises ``EngineError`` instead of
    returning a trajectory.
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    source: str
    params: DimensionlessParams
    physical: PhysicalParams | None = None
    excitation: Any = None
    message: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        t = np.array(self.t, dtype=float).reshape(-1)
        x = np.array(self.x, dtype=float)
        v = np.array(self.v, dtype=float)
        if t.size == 0:
            raise InputError(f"Trajectory from `{self.source}` is empty: at least one sample is needed")
        if x.shape != (t.size, 2) or v.shape != (t.size, 2):
            raise InputError(
                f"Trajectory from `{self.source}`: x and v must have shape ({t.size}, 2) to match t, "
                f"got x {x.shape}, v {v.shape}"
            )
        if t.size > 1 and not np.all(np.diff(t) > 0):
            k = int(np.argmin(np.diff(t)))
            raise InputError(
                f"Trajectory from `{self.source}`: times must be strictly increasing, got t[{k}]={float(t[k])!r} "
                f"then t[{k + 1}]={float(t[k + 1])!r}"
            )
        for name, arr in (("t", t), ("x", x), ("v", v)):
            if not np.all(np.isfinite(arr)):
                k = int(np.argmax(~np.isfinite(arr).reshape(arr.shape[0], -1).all(axis=1)))
                raise EngineError(
                    f"Trajectory from `{self.source}` has a non-finite {name} at sample {k} (t_bar={float(t[k])!r}): "
                    f"the run diverged; it is not returned as a trajectory"
                )
        if not isinstance(self.params, DimensionlessParams):
            raise TypeError(f"`params` must be a DimensionlessParams, got {type(self.params).__name__}")
        for arr in (t, x, v):
            arr.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "v", v)

    # ------------------------------------------------------------ views
    def __len__(self) -> int:
        return self.t.size

    @property
    def state(self) -> np.ndarray:
        """(N, 4) array x1, x2, v1, v2."""
        return np.hstack([self.x, self.v])

    @property
    def x1(self) -> np.ndarray:
        return self.x[:, 0]

    @property
    def x2(self) -> np.ndarray:
        return self.x[:, 1]

    @property
    def theta(self) -> np.ndarray:
        """Pendulum angle from the downward vertical [rad]."""
        return self.x[:, 0] * self.params.theta0

    @property
    def phi(self) -> np.ndarray:
        """Rod angle from the upward vertical [rad]."""
        return self.x[:, 1] * self.params.theta0

    def replace(self, **changes) -> Trajectory:
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------ resampling
    def resample(self, t_new) -> Trajectory:
        """Cubic Hermite interpolation of (x, v) on new times inside the recorded span.

        Positions use the recorded velocities as slopes (third order in the sample spacing);
        velocities are interpolated linearly between samples unless a time coincides with a sample.
        """
        t_new = np.asarray(t_new, dtype=float).reshape(-1)
        lo, hi = self.t[0], self.t[-1]
        tol = 1e-9 * max(1.0, abs(hi))
        if t_new.size and (t_new.min() < lo - tol or t_new.max() > hi + tol):
            raise InputError(
                f"resample: times must lie in [{lo!r}, {hi!r}] of `{self.source}`, "
                f"got [{t_new.min()!r}, {t_new.max()!r}]"
            )
        t_new = np.clip(t_new, lo, hi)
        if self.t.size == 1:
            return self.replace(t=t_new, x=np.repeat(self.x, t_new.size, 0), v=np.repeat(self.v, t_new.size, 0))
        k = np.clip(np.searchsorted(self.t, t_new, side="right") - 1, 0, self.t.size - 2)
        t0, t1 = self.t[k], self.t[k + 1]
        h = (t1 - t0)[:, None]
        s = ((t_new - t0) / (t1 - t0))[:, None]
        x0, x1 = self.x[k], self.x[k + 1]
        v0, v1 = self.v[k], self.v[k + 1]
        h00 = 2 * s**3 - 3 * s**2 + 1
        h10 = s**3 - 2 * s**2 + s
        h01 = -2 * s**3 + 3 * s**2
        h11 = s**3 - s**2
        x = h00 * x0 + h10 * h * v0 + h01 * x1 + h11 * h * v1
        v = (1 - s) * v0 + s * v1
        return self.replace(t=t_new, x=x, v=v)

    # ------------------------------------------------------------ comparison
    def _aligned(self, other: Trajectory) -> tuple[np.ndarray, np.ndarray]:
        if other.t.shape == self.t.shape and np.allclose(other.t, self.t, rtol=0, atol=1e-9):
            return self.state, other.state
        lo, hi = max(self.t[0], other.t[0]), min(self.t[-1], other.t[-1])
        grid = self.t[(self.t >= lo) & (self.t <= hi)]
        if grid.size == 0:
            raise InputError(f"`{self.source}` and `{other.source}` share no time span")
        return self.resample(grid).state, other.resample(grid).state

    def max_error(self, other: Trajectory, components=slice(0, 2)) -> np.ndarray:
        """Max |self - other| per component on a common grid (positions x1, x2 by default)."""
        a, b = self._aligned(other)
        return np.max(np.abs(a - b)[:, components], axis=0)

    def rms_error(self, other: Trajectory, components=slice(0, 2)) -> np.ndarray:
        a, b = self._aligned(other)
        return np.sqrt(np.mean((a - b)[:, components] ** 2, axis=0))

    def max_state_error(self, other: Trajectory) -> float:
        """Max over samples and all four components of |self - other|."""
        a, b = self._aligned(other)
        return float(np.max(np.abs(a - b)))

    def amplitude(self, component: int = 0, t_from: float | None = None) -> float:
        """max |x_component| over the run (or from ``t_from`` on)."""
        mask = slice(None) if t_from is None else self.t >= t_from
        return float(np.max(np.abs(self.x[mask, component])))

    def crossings(self, component: int = 0, upward: bool = True) -> np.ndarray:
        """Times where x_component crosses 0 (upward or downward), located by Hermite interpolation."""
        y, dy = self.x[:, component], self.v[:, component]
        if upward:
            idx = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
        else:
            idx = np.nonzero((y[:-1] > 0) & (y[1:] <= 0))[0]
        out = []
        for k in idx:
            t0, t1 = self.t[k], self.t[k + 1]
            h = t1 - t0
            # Newton on the cubic Hermite segment, started from the secant root
            s = y[k] / (y[k] - y[k + 1])
            for _ in range(30):
                h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
                f = h00 * y[k] + h10 * h * dy[k] + h01 * y[k + 1] + h11 * h * dy[k + 1]
                d = ((6 * s**2 - 6 * s) * y[k] + (3 * s**2 - 4 * s + 1) * h * dy[k]
                     + (-6 * s**2 + 6 * s) * y[k + 1] + (3 * s**2 - 2 * s) * h * dy[k + 1])
                if d == 0:
                    break
                step = f / d
                s = min(max(s - step, 0.0), 1.0)
                if abs(step) < 1e-15:
                    break
            out.append(t0 + s * h)
        return np.array(out)

    def period(self, component: int = 0, t_from: float | None = None) -> float:
        """Mean spacing of upward zero crossings of x_component (NaN if fewer than two)."""
        c = self.crossings(component, upward=True)
        if t_from is not None:
            c = c[c >= t_from]
        if c.size < 2:
            return float("nan")
        return float((c[-1] - c[0]) / (c.size - 1))

    # ------------------------------------------------------------ export
    def to_csv(self, path: str | os.PathLike | None = None) -> str:
        """CSV with header t,x1,x2,v1,v2 at full precision (17 significant digits).

        With a path, the file is written atomically (a temporary file renamed into place).
        Returns the text.
        """
        text = csv_text(CSV_HEADER, np.column_stack([self.t, self.x, self.v]))
        if path is not None:
            atomic.write_text(path, text)
        return text

    @staticmethod
    def read_csv(path, source: str, params: DimensionlessParams) -> Trajectory:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return Trajectory(t=data[:, 0], x=data[:, 1:3], v=data[:, 3:5], source=source, params=params)
