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

* on a shake table (docs/liquid.md): the tank's horizontal displacement X(t) is prescribed and the rods'
  equation (9) is gone. The tank is the pendulum's pivot; the bob sits at (X + l sin th, -l cos th), so
  the Lagrangian T - V with T = m ((X' + l cos(th) th')^2 + (l sin(th) th')^2)/2 + J_bob th'^2/2 and
  V = -m g l cos th, and the generalized forces of the wall law (eqs. 2-3) and of the field
  (m l F_x cos th + m l F_y sin th), give (``ShakeTableFull``)::

    (l^2 m + J_bob) th'' + l m X'' cos th + l m (g - F_y) sin th
        + d (th/th0)^(2p) th' + b (th/th0)^(2n-1) = l m F_x cos th                        (8t)

  (the term m l X' sin(th) th' of d/dt dT/dth' cancels dT/dth). Linearised as eq. (14) is, with
  x2 = X/(L th0) the tank's displacement in the rods' units, its first row with x2 prescribed
  (``ShakeTableEq14``)::

    lam x1'' + 2 delta1 x1^(2p) x1' + lam (1 - f_y) x1 + beta x1^(2n-1) = lam f_x - x2''(t_bar)     (14t)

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
    "Eq14", "FullModel", "ShakeTableFull", "ShakeTableEq14",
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


class _FirstOrder:
    """The state-space Jacobian of a second-order model, y = (q1, q2, q1', q2'), from its own
    ``accel_jacobian`` (the acceleration rows): d(q', q'')/dy has the identity in its velocity block."""

    def jac(self, t: float, y) -> np.ndarray:
        _, _, row2, row3 = self.accel_jacobian(t, *(float(v) for v in y))
        J = np.zeros((4, 4))
        J[0, 2] = J[1, 3] = 1.0
        J[2] = row2
        J[3] = row3
        return J


# ---------------------------------------------------------------- eq. (14)
class Eq14(_FirstOrder):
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
        # the same numbers as plain floats, for the scalar forms
        self._bi00, self._bi01 = (float(v) for v in self.Binv[0])
        self._bi10, self._bi11 = (float(v) for v in self.Binv[1])
        self._k0, self._k1 = float(self.K[0, 0]), float(self.K[1, 1])
        self._p0, self._p1 = (float(v) for v in self._Pdiag)
        self._q0, self._q1 = (float(v) for v in self._Qvec)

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

    def accelerations(self, t: float, x1: float, x2: float, v1: float, v2: float) -> tuple[float, float]:
        """(x1'', x2'') in plain floats: the right-hand side's last two entries without array overhead (the
        exact orbits' variational integrations call it a million times)."""
        p = self.params
        fx, fy = _forces(self.excitation, t)
        g1 = fx * self._q0 - self.wall.damping(x1, v1) - (self._k0 + fy * self._p0) * x1 - self.wall.force(x1)
        g2 = fx * self._q1 - 2.0 * p.delta2 * v2 - (self._k1 + fy * self._p1) * x2
        return self._bi00 * g1 + self._bi01 * g2, self._bi10 * g1 + self._bi11 * g2

    def accel_jacobian(self, t: float, x1: float, x2: float, v1: float, v2: float, gain: bool = False):
        """(a1, a2, row2, row3) in plain floats: the accelerations and the Jacobian's rows 2 and 3
        (rows 0 and 1 are (0, 0, 1, 0), (0, 0, 0, 1)). ``jac`` is built from it. With ``gain``, the
        ``force_gain`` tuple comes fifth."""
        p = self.params
        fx, fy = _forces(self.excitation, t)
        wall = self.wall
        g1 = fx * self._q0 - wall.damping(x1, v1) - (self._k0 + fy * self._p0) * x1 - wall.force(x1)
        g2 = fx * self._q1 - 2.0 * p.delta2 * v2 - (self._k1 + fy * self._p1) * x2
        dd_dx, dd_dv = wall.damping_slope(x1, v1)
        # d(g1, g2)/d(x1, x2, v1, v2)
        g1x1 = -(self._k0 + fy * self._p0) - wall.force_slope(x1) - dd_dx
        g2x2 = -(self._k1 + fy * self._p1)
        g1v1 = -dd_dv
        g2v2 = -2.0 * p.delta2
        b00, b01, b10, b11 = self._bi00, self._bi01, self._bi10, self._bi11
        rows = (b00 * g1 + b01 * g2, b10 * g1 + b11 * g2,
                (b00 * g1x1, b01 * g2x2, b00 * g1v1, b01 * g2v2),
                (b10 * g1x1, b11 * g2x2, b10 * g1v1, b11 * g2v2))
        if not gain:
            return rows
        return (*rows, self.force_gain(t, x1, x2, v1, v2))

    def force_gain(self, t: float, x1: float, x2: float, v1: float, v2: float):
        """(da1/dfx, da1/dfy, da2/dfx, da2/dfy): the accelerations are affine in the excitation's forces
        (f_x, f_y) at fixed state, and these are the coefficients (plain floats)."""
        b00, b01, b10, b11 = self._bi00, self._bi01, self._bi10, self._bi11
        gy1, gy2 = -self._p0 * x1, -self._p1 * x2
        return (b00 * self._q0 + b01 * self._q1, b00 * gy1 + b01 * gy2,
                b10 * self._q0 + b11 * self._q1, b10 * gy1 + b11 * gy2)

    def energy(self, y) -> np.ndarray:
        """x'^T B x'/2 + x^T K x/2 + beta x1^(2n)/(2n) (undamped, unforced; per L m g theta0^2)."""
        y = np.asarray(y, dtype=float)
        x1, x2, v1, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
        B, K = self.B, self.K
        kin = 0.5 * (B[0, 0] * v1**2 + 2 * B[0, 1] * v1 * v2 + B[1, 1] * v2**2)
        pot = 0.5 * (K[0, 0] * x1**2 + K[1, 1] * x2**2) + self.wall.potential(x1)
        return kin + pot


# ---------------------------------------------------------------- eqs. (8)-(9)
class FullModel(_FirstOrder):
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
        sth, cth, sph, cph = math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)
        f1 = (self.C * s * dph**2 - P.l * P.m * (P.g - Fy) * sth - self.wall.damping(th, dth)
              - self.wall.force(th) + P.l * P.m * Fx * cth)
        f2 = (self.C * s * dth**2 - P.c * dph - P.k * ph + P.L * P.M * (P.g - Fy) * sph
              + P.L * P.M * Fx * cph)
        m12 = self.C * c
        det = self.I1 * self.I2 - m12 * m12
        a1 = (self.I2 * f1 - m12 * f2) / det
        a2 = (self.I1 * f2 - m12 * f1) / det
        return s, c, m12, det, Fx, Fy, a1, a2, sth, cth, sph, cph

    def mass_matrix(self, y) -> np.ndarray:
        m12 = self.C * math.cos(y[0] + y[1])
        return np.array([[self.I1, m12], [m12, self.I2]])

    def rhs(self, t: float, y) -> np.ndarray:
        terms = self._terms(t, y)
        return np.array([y[2], y[3], terms[6], terms[7]])

    def accelerations(self, t: float, th: float, ph: float, dth: float, dph: float) -> tuple[float, float]:
        """(theta'', phi'') in plain floats (the right-hand side's last two entries without array overhead)."""
        terms = self._terms(t, (th, ph, dth, dph))
        return terms[6], terms[7]

    def accel_jacobian(self, t: float, th: float, ph: float, dth: float, dph: float, gain: bool = False):
        """(a1, a2, row2, row3) in plain floats: the accelerations and the Jacobian's rows 2 and 3
        (rows 0 and 1 are (0, 0, 1, 0), (0, 0, 0, 1)). ``jac`` is built from it. With ``gain``, the
        ``force_gain`` tuple comes fifth (computed with the rest, at no second call)."""
        P = self.params
        s, c, m12, det, Fx, Fy, a1, a2, sth, cth, sph, cph = self._terms(t, (th, ph, dth, dph))
        lm, LM, C = P.l * P.m, P.L * P.M, self.C
        dd_dth, dd_ddth = self.wall.damping_slope(th, dth)
        ccd2 = C * c * dph**2
        ccq2 = C * c * dth**2
        # d f / d(theta, phi, dtheta, dphi), less (dM/dq) q'' (dM/dtheta = dM/dphi = [[0, -C s], [-C s, 0]])
        d00 = (ccd2 - lm * (P.g - Fy) * cth - dd_dth - self.wall.force_slope(th) - lm * Fx * sth
               + C * s * a2)
        d01 = ccd2 + C * s * a2
        d02, d03 = -dd_ddth, 2.0 * C * s * dph
        d10 = ccq2 + C * s * a1
        d11 = ccq2 - P.k + LM * (P.g - Fy) * cph - LM * Fx * sph + C * s * a1
        d12, d13 = 2.0 * C * s * dth, -P.c
        i00, i01, i11 = self.I2 / det, -m12 / det, self.I1 / det
        rows = (a1, a2,
                (i00 * d00 + i01 * d10, i00 * d01 + i01 * d11, i00 * d02 + i01 * d12, i00 * d03 + i01 * d13),
                (i01 * d00 + i11 * d10, i01 * d01 + i11 * d11, i01 * d02 + i11 * d12, i01 * d03 + i11 * d13))
        if not gain:
            return rows
        return (*rows, self._gain(m12, det, sth, cth, sph, cph))

    def _gain(self, m12, det, sth, cth, sph, cph):
        P = self.params
        lm, LM = P.l * P.m, P.L * P.M
        # df/dF_x = (lm cos th, LM cos ph), df/dF_y = (lm sin th, -LM sin ph)
        x1, x2 = lm * cth * P.g * P.theta0, LM * cph * P.g * P.theta0
        y1, y2 = lm * sth * P.g, -LM * sph * P.g
        return ((self.I2 * x1 - m12 * x2) / det, (self.I2 * y1 - m12 * y2) / det,
                (self.I1 * x2 - m12 * x1) / det, (self.I1 * y2 - m12 * y1) / det)

    def force_gain(self, t: float, th: float, ph: float, dth: float, dph: float):
        """(da1/dfx, da1/dfy, da2/dfx, da2/dfy) per unit of the dimensionless forces (f_x, f_y): eqs. (8)-(9)
        are affine in F_x = g theta0 f_x and F_y = g f_y at fixed state (plain floats)."""
        m12 = self.C * math.cos(th + ph)
        det = self.I1 * self.I2 - m12 * m12
        return self._gain(m12, det, math.sin(th), math.cos(th), math.sin(ph), math.cos(ph))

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
        self._th0 = float(P.theta0)
        self._acc = float(P.theta0 * self.w * self.w)  # s_i w on the acceleration rows

    def rhs(self, tb, yp):
        return self.model.rhs(tb / self.w, yp * self.s) / (self.s * self.w)

    def jac(self, tb, yp):
        J = self.model.jac(tb / self.w, yp * self.s)
        return J * self.s[None, :] / (self.s[:, None] * self.w)

    def accelerations(self, tb: float, x1: float, x2: float, v1: float, v2: float) -> tuple[float, float]:
        """(x1'', x2'') in t_bar, plain floats (see FullModel.accelerations)."""
        th0, w = self._th0, self.w
        a1, a2 = self.model.accelerations(tb / w, x1 * th0, x2 * th0, v1 * th0 * w, v2 * th0 * w)
        return a1 / self._acc, a2 / self._acc

    def accel_jacobian(self, tb: float, x1: float, x2: float, v1: float, v2: float, gain: bool = False):
        """(a1, a2, row2, row3[, gain]) in t_bar and paper coordinates, plain floats (see
        FullModel.accel_jacobian)."""
        th0, w = self._th0, self.w
        out = self.model.accel_jacobian(tb / w, x1 * th0, x2 * th0, v1 * th0 * w, v2 * th0 * w, gain)
        a1, a2, r2, r3 = out[:4]
        # J_ij s_j / (s_i w): 1/w^2 on the position columns, 1/w on the velocity columns
        w2 = w * w
        acc = self._acc
        rows = (a1 / acc, a2 / acc, (r2[0] / w2, r2[1] / w2, r2[2] / w, r2[3] / w),
                (r3[0] / w2, r3[1] / w2, r3[2] / w, r3[3] / w))
        if not gain:
            return rows
        g = out[4]
        return (*rows, (g[0] / acc, g[1] / acc, g[2] / acc, g[3] / acc))

    def force_gain(self, tb: float, x1: float, x2: float, v1: float, v2: float):
        """(da1/dfx, da1/dfy, da2/dfx, da2/dfy) in t_bar and paper coordinates (see FullModel.force_gain)."""
        th0, w, acc = self._th0, self.w, self._acc
        g = self.model.force_gain(tb / w, x1 * th0, x2 * th0, v1 * th0 * w, v2 * th0 * w)
        return g[0] / acc, g[1] / acc, g[2] / acc, g[3] / acc


# ---------------------------------------------------------------- on a shake table: eqs. (8t), (14t)
class ShakeTableFull:
    """Eq. (8t): the pendulum of eq. (8) in a tank whose horizontal motion X(t) is prescribed (the rods' eq. 9
    gone). Integrated in paper coordinates, y = (x1, x1') in t_bar (x1 = theta/theta0).

    ``acceleration(t)`` -> X''(t) [m/s^2] at t [s]; ``excitation``: a uniform field (dimensionless, eq. 13) on
    top of the table's motion, or None. By the equivalence of a translating frame, X'' and a field
    F_x = -X'' give the same motion (test)."""

    def __init__(self, params: PhysicalParams, acceleration, excitation=None):
        P = params
        self.params = P
        self.acceleration = acceleration
        self.excitation = excitation
        self.wall = wall_law_physical(P)
        self.I1 = P.l**2 * P.m + P.J_bob
        self.lm = P.l * P.m
        self.w = P.time_scale
        self._acc = float(P.theta0 * self.w * self.w)  # theta'' per x1''

    def theta_accel(self, t: float, th: float, dth: float) -> float:
        """theta'' [rad/s^2] of eq. (8t) at t [s]."""
        P = self.params
        fx, fy = _forces(self.excitation, t * self.w)
        Fx, Fy = P.g * P.theta0 * fx, P.g * fy
        a = float(self.acceleration(t))
        c, s = math.cos(th), math.sin(th)
        return (self.lm * (Fx - a) * c - self.lm * (P.g - Fy) * s - self.wall.damping(th, dth)
                - self.wall.force(th)) / self.I1

    def rhs(self, tb, y) -> np.ndarray:
        th0 = self.params.theta0
        a = self.theta_accel(tb / self.w, float(y[0]) * th0, float(y[1]) * th0 * self.w)
        return np.array([y[1], a / self._acc])

    def jac(self, tb, y) -> np.ndarray:
        P = self.params
        th0, w = P.theta0, self.w
        t, th, dth = tb / w, float(y[0]) * th0, float(y[1]) * th0 * w
        fx, fy = _forces(self.excitation, tb)
        Fx, Fy = P.g * P.theta0 * fx, P.g * fy
        a = float(self.acceleration(t))
        dd_dth, dd_ddth = self.wall.damping_slope(th, dth)
        d_th = (-self.lm * (Fx - a) * math.sin(th) - self.lm * (P.g - Fy) * math.cos(th) - dd_dth
                - self.wall.force_slope(th)) / self.I1
        d_dth = -dd_ddth / self.I1
        # d(x1'')/d(x1) = d_th th0 / (th0 w^2), d(x1'')/d(x1') = d_dth th0 w / (th0 w^2)
        return np.array([[0.0, 1.0], [d_th / (w * w), d_dth / w]])


class ShakeTableEq14:
    """Eq. (14t): the first row of the linearised eq. (14) with the tank's displacement prescribed,
    x2 = X/(L theta0); y = (x1, x1') in t_bar. ``acceleration(t)`` -> X''(t) [m/s^2] at t [s] (physical time
    t = t_bar / sqrt(g/l)); ``scale``: the rig's (L, theta0, sqrt(g/l)) as a PhysicalParams."""

    def __init__(self, params: DimensionlessParams, physical: PhysicalParams, acceleration, excitation=None):
        self.params = params
        self.acceleration = acceleration
        self.excitation = excitation
        self.wall = wall_law_dimensionless(params)
        self.w = physical.time_scale
        self._x2 = 1.0 / (physical.L * physical.theta0 * self.w * self.w)  # x2'' per X''

    def rhs(self, tb, y) -> np.ndarray:
        p = self.params
        x1, v1 = float(y[0]), float(y[1])
        fx, fy = _forces(self.excitation, tb)
        a2 = float(self.acceleration(tb / self.w)) * self._x2
        g1 = p.lam * fx - a2 - self.wall.damping(x1, v1) - p.lam * (1.0 - fy) * x1 - self.wall.force(x1)
        return np.array([v1, g1 / p.lam])

    def jac(self, tb, y) -> np.ndarray:
        p = self.params
        x1, v1 = float(y[0]), float(y[1])
        _, fy = _forces(self.excitation, tb)
        dd_dx, dd_dv = self.wall.damping_slope(x1, v1)
        return np.array([[0.0, 1.0], [(-p.lam * (1.0 - fy) - self.wall.force_slope(x1) - dd_dx) / p.lam,
                                      -dd_dv / p.lam]])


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
