"""Equations of motion of the sloshing-impact model: the one source of truth for scipy and STTT.

Two forms (paper section 2):

* the full geometric equations (8)-(9) in physical units, state (theta, phi, dtheta/dt, dphi/dt)::

    (l^2 m + J_bob) th'' + l L m cos(th+ph) ph'' - l L m sin(th+ph) ph'^2 + l m (g - F_y) sin th
        + d (th/th0)^(2p) th' + b (th/th0)^(2n-1) = l m F_x cos th                        (8)
    l L m cos(th+ph) th'' + (L^2 M + J_rod) ph'' - l L m sin(th+ph) th'^2 + c ph' + k ph
        - L M (g - F_y) sin ph = L M F_x cos ph                                             (9)

* the linearised dimensionless equation (14), state (x1, x2, x1', x2') in t_bar::

    B x'' + 2 D(x) x' + [K + P(t)] x + beta N(x) = Q(t)                                  (14)

  with the matrices of eq. (15).

The MuJoCo engine must never import this module: it knows only the MJCF rig.
Excitations are objects with ``force(t_bar) -> (f_x, f_y)`` in the paper's dimensionless
units (eq. 13: f_x = F_x/(g theta0), f_y = F_y/g); ``None`` means no excitation.
"""

from __future__ import annotations

import math

import numpy as np

from sloshval.core.errors import InputError
from sloshval.model.params import DimensionlessParams, PhysicalParams
from sloshval.model.wall import WallLaw

__all__ = [
    "PaperFull", "energy", "energy_drift",
    "matrix_B", "matrix_K", "matrix_D", "matrix_P", "vector_Q", "vector_N", "jacobian_N",
    "wall_law_dimensionless", "wall_law_physical",
    "Eq14", "FullModel",
]


# ---------------------------------------------------------------- eq. (15)
def matrix_B(p: DimensionlessParams) -> np.ndarray:
    return np.array([[p.lam, 1.0], [1.0, 1.0 / (p.lam * p.mu)]])


def matrix_K(p: DimensionlessParams) -> np.ndarray:
    return np.array([[p.lam, 0.0], [0.0, p.nu**2 / (p.lam * p.mu)]])


def matrix_D(p: DimensionlessParams, x) -> np.ndarray:
    return np.array([[p.delta1 * x[0] ** (2 * p.p), 0.0], [0.0, p.delta2]])


def matrix_P(p: DimensionlessParams, fy: float) -> np.ndarray:
    return fy * np.array([[-p.lam, 0.0], [0.0, 1.0 / p.mu]])


def vector_Q(p: DimensionlessParams, fx: float) -> np.ndarray:
    return fx * np.array([p.lam, 1.0 / p.mu])


def wall_law_dimensionless(p: DimensionlessParams) -> WallLaw:
    """The wall law in the units of eq. (14): force beta x1^(2n-1), damping 2 delta1 x1^(2p) x1'."""
    return WallLaw(b=p.beta, n=p.n, theta0=1.0, d=2.0 * p.delta1, p=p.p)


def wall_law_physical(P: PhysicalParams) -> WallLaw:
    return WallLaw(b=P.b, n=P.n, theta0=P.theta0, d=P.d, p=P.p)


def vector_N(p: DimensionlessParams, x) -> np.ndarray:
    """N(x) = (x1^(2n-1), 0): the wall force of eq. (15) per unit beta."""
    return np.array([x[0] ** (2 * p.n - 1), 0.0])


def jacobian_N(p: DimensionlessParams, x) -> np.ndarray:
    """N'_x(x): the 2x2 matrix of partial derivatives of N."""
    return np.array([[(2 * p.n - 1) * x[0] ** (2 * p.n - 2), 0.0], [0.0, 0.0]])


def _forces(excitation, t_bar: float) -> tuple[float, float]:
    if excitation is None:
        return 0.0, 0.0
    fx, fy = excitation.force(t_bar)
    return float(fx), float(fy)


# ---------------------------------------------------------------- eq. (14)
class Eq14:
    """Right-hand side, Jacobian and energy of the linearised dimensionless eq. (14)."""

    def __init__(self, params: DimensionlessParams, excitation=None):
        self.params = params
        self.excitation = excitation
        self.B = matrix_B(params)
        self.K = matrix_K(params)
        self.Binv = np.linalg.inv(self.B)
        self.wall = wall_law_dimensionless(params)
        self._Pdiag = np.array([-params.lam, 1.0 / params.mu])
        self._Qvec = np.array([params.lam, 1.0 / params.mu])

    def generalized_force(self, t: float, y) -> np.ndarray:
        """Q - 2 D x' - (K + P) x - beta N(x): the right-hand side of B x'' = ..."""
        p = self.params
        x1, x2, v1, v2 = y
        fx, fy = _forces(self.excitation, t)
        k = self.K
        return np.array([
            fx * self._Qvec[0] - self.wall.damping(x1, v1) - (k[0, 0] + fy * self._Pdiag[0]) * x1 - self.wall.force(x1),
            fx * self._Qvec[1] - 2.0 * p.delta2 * v2 - (k[1, 1] + fy * self._Pdiag[1]) * x2,
        ])

    def rhs(self, t: float, y) -> np.ndarray:
        acc = self.Binv @ self.generalized_force(t, y)
        return np.array([y[2], y[3], acc[0], acc[1]])

    def jac(self, t: float, y) -> np.ndarray:
        p = self.params
        x1, _, v1, _ = y
        _, fy = _forces(self.excitation, t)
        dfdx = -(self.K + matrix_P(p, fy))
        dfdx[0, 0] -= self.wall.force_slope(x1)
        dd_dx, dd_dv = self.wall.damping_slope(x1, v1)
        dfdx[0, 0] -= dd_dx
        dfdv = np.array([[-dd_dv, 0.0], [0.0, -2.0 * p.delta2]])
        J = np.zeros((4, 4))
        J[0, 2] = J[1, 3] = 1.0
        J[2:, :2] = self.Binv @ dfdx
        J[2:, 2:] = self.Binv @ dfdv
        return J

    def energy(self, y) -> np.ndarray:
        """x'^T B x'/2 + x^T K x/2 + beta x1^(2n)/(2n) (undamped, unforced; per L m g theta0^2)."""
        y = np.asarray(y, dtype=float)
        x1, x2, v1, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
        B, K = self.B, self.K
        kin = 0.5 * (B[0, 0] * v1**2 + 2 * B[0, 1] * v1 * v2 + B[1, 1] * v2**2)
        pot = 0.5 * (K[0, 0] * x1**2 + K[1, 1] * x2**2) + self.wall.potential(x1)
        return kin + pot


# ---------------------------------------------------------------- eqs. (8)-(9)
class FullModel:
    """Right-hand side, Jacobian and energy of the full geometric eqs. (8)-(9), physical units.

    State y = (theta, phi, dtheta/dt, dphi/dt) [rad, rad/s], time t [s]. The excitation is
    given dimensionless and applied as F_x = g theta0 f_x(t_bar), F_y = g f_y(t_bar).
    """

    def __init__(self, params: PhysicalParams, excitation=None):
        P = params
        self.params = P
        self.excitation = excitation
        self.wall = wall_law_physical(P)
        self.I1 = P.l**2 * P.m + P.J_bob
        self.I2 = P.L**2 * P.M + P.J_rod
        self.C = P.l * P.L * P.m
        self.w = P.time_scale

    def _phys_forces(self, t: float) -> tuple[float, float]:
        fx, fy = _forces(self.excitation, t * self.w)
        P = self.params
        return P.g * P.theta0 * fx, P.g * fy

    def _terms(self, t, y):
        P = self.params
        th, ph, dth, dph = y
        Fx, Fy = self._phys_forces(t)
        s, c = math.sin(th + ph), math.cos(th + ph)
        f1 = (self.C * s * dph**2 - P.l * P.m * (P.g - Fy) * math.sin(th) - self.wall.damping(th, dth)
              - self.wall.force(th) + P.l * P.m * Fx * math.cos(th))
        f2 = (self.C * s * dth**2 - P.c * dph - P.k * ph + P.L * P.M * (P.g - Fy) * math.sin(ph)
              + P.L * P.M * Fx * math.cos(ph))
        m12 = self.C * c
        det = self.I1 * self.I2 - m12 * m12
        a1 = (self.I2 * f1 - m12 * f2) / det
        a2 = (self.I1 * f2 - m12 * f1) / det
        return s, c, m12, det, Fx, Fy, a1, a2

    def mass_matrix(self, y) -> np.ndarray:
        m12 = self.C * math.cos(y[0] + y[1])
        return np.array([[self.I1, m12], [m12, self.I2]])

    def rhs(self, t: float, y) -> np.ndarray:
        *_, a1, a2 = self._terms(t, y)
        return np.array([y[2], y[3], a1, a2])

    def jac(self, t: float, y) -> np.ndarray:
        P = self.params
        th, ph, dth, dph = y
        s, c, m12, det, Fx, Fy, a1, a2 = self._terms(t, y)
        lm, LM, C = P.l * P.m, P.L * P.M, self.C
        dd_dth, dd_ddth = self.wall.damping_slope(th, dth)
        # d f / d(theta, phi, dtheta, dphi)
        df = np.array([
            [C * c * dph**2 - lm * (P.g - Fy) * math.cos(th) - dd_dth - self.wall.force_slope(th)
             - lm * Fx * math.sin(th),
             C * c * dph**2, -dd_ddth, 2.0 * C * s * dph],
            [C * c * dth**2, C * c * dth**2 - P.k + LM * (P.g - Fy) * math.cos(ph) - LM * Fx * math.sin(ph),
             2.0 * C * s * dth, -P.c],
        ])
        # dM/dtheta = dM/dphi = [[0, -C s], [-C s, 0]]: subtract (dM/dq) q'' from df/dq
        dMa = np.array([-C * s * a2, -C * s * a1])
        df[:, 0] -= dMa
        df[:, 1] -= dMa
        Minv = np.array([[self.I2, -m12], [-m12, self.I1]]) / det
        J = np.zeros((4, 4))
        J[0, 2] = J[1, 3] = 1.0
        J[2:, :] = Minv @ df
        return J

    def energy(self, y) -> np.ndarray:
        """Kinetic + springs + gravity + wall potential [J], zero at the equilibrium."""
        P = self.params
        y = np.asarray(y, dtype=float)
        th, ph, dth, dph = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
        kin = 0.5 * (self.I1 * dth**2 + 2 * self.C * np.cos(th + ph) * dth * dph + self.I2 * dph**2)
        pot = (0.5 * P.k * ph**2 + P.M * P.g * P.L * (np.cos(ph) - 1.0) + P.m * P.g * P.l * (1.0 - np.cos(th))
               + self.wall.potential(th))
        return kin + pot

    # paper coordinates ------------------------------------------------
    def from_paper(self, t_bar, y_paper):
        P = self.params
        y = np.asarray(y_paper, dtype=float)
        scale = np.array([P.theta0, P.theta0, P.theta0 * self.w, P.theta0 * self.w])
        return np.asarray(t_bar) / self.w, y * scale


class PaperFull:
    """The full model (8)-(9) rewritten in t_bar and paper coordinates: ``rhs(t_bar, y)`` and ``jac(t_bar, y)``
    with y = (x1, x2, x1', x2') (eqs. 12-13), as the scipy engine and the forced orbits integrate it."""

    def __init__(self, model: FullModel):
        P = model.params
        self.model = model
        self.w = model.w
        self.s = np.array([P.theta0, P.theta0, P.theta0 * self.w, P.theta0 * self.w])

    def rhs(self, tb, yp):
        return self.model.rhs(tb / self.w, yp * self.s) / (self.s * self.w)

    def jac(self, tb, yp):
        J = self.model.jac(tb / self.w, yp * self.s)
        return J * self.s[None, :] / (self.s[:, None] * self.w)


def energy(trajectory, model: str = "eq14") -> np.ndarray:
    """Energy of the undamped, unforced system along a `Trajectory`.

    ``"eq14"``: dimensionless energy of eq. (14); ``"full"``: physical energy [J] of eqs. (8)-(9)
    (needs the trajectory's ``physical`` parameters). It lives here, not on `Trajectory`, so that the
    result type (which the MuJoCo engine builds) does not import the equations of motion.
    """
    if model == "eq14":
        return Eq14(trajectory.params).energy(trajectory.state)
    if model == "full":
        if trajectory.physical is None:
            raise InputError(f"Trajectory from `{trajectory.source}` has no physical parameters for the full energy",
                             "model", model)
        fm = FullModel(trajectory.physical)
        _, y = fm.from_paper(trajectory.t, trajectory.state)
        return fm.energy(y)
    raise InputError(f"`model` must be 'eq14' or 'full', got {model!r}", "model", model)


def energy_drift(trajectory, model: str = "eq14") -> float:
    """max |E(t) - E(0)| / |E(0)| along a `Trajectory`."""
    e = energy(trajectory, model)
    return float(np.max(np.abs(e - e[0])) / abs(e[0]))
