"""The variational integrations of the exact forced orbits, in plain floats.

One period of an orbit with its monodromy is a DOP853 integration of the 20 (or 24) component
augmented system

    y' = f(t, y),   Phi' = J(t, y) Phi,   q' = J(t, y) q + df/ds(t, y)

(the orbit, its monodromy Phi = dy(T)/dy(0) and, optionally, the column q = dy(T)/ds of a
scenario value s at fixed T). Written with numpy arrays, each evaluation of it costs about
30 µs of per-call array overhead; here it is written out in plain Python floats, on the
models' own scalar forms (``accel_jacobian`` and ``accelerations`` of ``Eq14`` and
``PaperFull`` in ``sloshval.model.equations``): rows 0-1 of J are (0, 0, 1, 0), (0, 0, 0, 1), so
Phi's first two rows move with its last two, and only rows 2-3 need products.

df/ds is a central difference at fixed (t, y) between s - h and s + h (any scenario value may be
swept, so it has no closed form here): of the excitation's forces times the model's force gain
where s moves only the excitation (the model is affine in its forces), else of the accelerations
of the two models. It is exact to ~1e-10 (h = 1e-6 relative): far below the 1e-9 of the
integration that carries it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from sloshval.core.errors import InputError

__all__ = ["plain_rhs", "augmented_rhs", "variational_period", "PARAM_STEP"]

#: relative step of the central difference df/ds at fixed (t, y)
PARAM_STEP = 1e-6


def plain_rhs(eq):
    """f(t, y) of ``eq`` (an Eq14 or PaperFull) as solve_ivp wants it, through the scalar form."""
    acc = eq.accelerations

    def fun(t, y):
        x1, x2, v1, v2 = y.tolist()
        a1, a2 = acc(t, x1, x2, v1, v2)
        return np.array((v1, v2, a1, a2))

    return fun


def _force(excitation):
    if excitation is None:
        return lambda t: (0.0, 0.0)
    return excitation.force


def augmented_rhs(eq, eq_minus=None, eq_plus=None, h: float | None = None, *, exc_minus=None, exc_plus=None):
    """The right-hand side of the augmented system of ``eq``: state (y, Phi row by row) and, when the
    models at s -+ h are given, the parameter column q after it. They are given either whole
    (``eq_minus``/``eq_plus``: df/ds by the accelerations of both) or, where s moves only the excitation,
    as its two excitations (``exc_minus``/``exc_plus``: df/ds = (da/df) df/ds, the model being affine in
    the excitation's forces, ``force_gain``), which costs two force calls instead of two models."""
    aj = eq.accel_jacobian
    if exc_minus is not None or exc_plus is not None:
        return _augmented_exc(eq, _force(exc_minus), _force(exc_plus), 1.0 / (2.0 * float(h)))
    if eq_minus is None:
        def fun(t, z):
            (x1, x2, v1, v2, p00, p01, p02, p03, p10, p11, p12, p13,
             p20, p21, p22, p23, p30, p31, p32, p33) = z.tolist()
            a1, a2, (j0, j1, j2, j3), (k0, k1, k2, k3) = aj(t, x1, x2, v1, v2)
            return np.array((
                v1, v2, a1, a2,
                p20, p21, p22, p23,
                p30, p31, p32, p33,
                j0 * p00 + j1 * p10 + j2 * p20 + j3 * p30, j0 * p01 + j1 * p11 + j2 * p21 + j3 * p31,
                j0 * p02 + j1 * p12 + j2 * p22 + j3 * p32, j0 * p03 + j1 * p13 + j2 * p23 + j3 * p33,
                k0 * p00 + k1 * p10 + k2 * p20 + k3 * p30, k0 * p01 + k1 * p11 + k2 * p21 + k3 * p31,
                k0 * p02 + k1 * p12 + k2 * p22 + k3 * p32, k0 * p03 + k1 * p13 + k2 * p23 + k3 * p33))
        return fun

    acc_m, acc_p = eq_minus.accelerations, eq_plus.accelerations
    inv2h = 1.0 / (2.0 * float(h))

    def fun_col(t, z):
        (x1, x2, v1, v2, p00, p01, p02, p03, p10, p11, p12, p13,
         p20, p21, p22, p23, p30, p31, p32, p33, q0, q1, q2, q3) = z.tolist()
        a1, a2, (j0, j1, j2, j3), (k0, k1, k2, k3) = aj(t, x1, x2, v1, v2)
        m1, m2 = acc_m(t, x1, x2, v1, v2)
        n1, n2 = acc_p(t, x1, x2, v1, v2)
        return np.array((
            v1, v2, a1, a2,
            p20, p21, p22, p23,
            p30, p31, p32, p33,
            j0 * p00 + j1 * p10 + j2 * p20 + j3 * p30, j0 * p01 + j1 * p11 + j2 * p21 + j3 * p31,
            j0 * p02 + j1 * p12 + j2 * p22 + j3 * p32, j0 * p03 + j1 * p13 + j2 * p23 + j3 * p33,
            k0 * p00 + k1 * p10 + k2 * p20 + k3 * p30, k0 * p01 + k1 * p11 + k2 * p21 + k3 * p31,
            k0 * p02 + k1 * p12 + k2 * p22 + k3 * p32, k0 * p03 + k1 * p13 + k2 * p23 + k3 * p33,
            q2, q3,
            j0 * q0 + j1 * q1 + j2 * q2 + j3 * q3 + (n1 - m1) * inv2h,
            k0 * q0 + k1 * q1 + k2 * q2 + k3 * q3 + (n2 - m2) * inv2h))
    return fun_col


def _augmented_exc(eq, force_m, force_p, inv2h):
    aj = eq.accel_jacobian

    def fun_exc(t, z):
        (x1, x2, v1, v2, p00, p01, p02, p03, p10, p11, p12, p13,
         p20, p21, p22, p23, p30, p31, p32, p33, q0, q1, q2, q3) = z.tolist()
        a1, a2, (j0, j1, j2, j3), (k0, k1, k2, k3), (gx1, gy1, gx2, gy2) = aj(t, x1, x2, v1, v2, True)
        mx, my = force_m(t)
        px, py = force_p(t)
        dfx, dfy = (px - mx) * inv2h, (py - my) * inv2h
        return np.array((
            v1, v2, a1, a2,
            p20, p21, p22, p23,
            p30, p31, p32, p33,
            j0 * p00 + j1 * p10 + j2 * p20 + j3 * p30, j0 * p01 + j1 * p11 + j2 * p21 + j3 * p31,
            j0 * p02 + j1 * p12 + j2 * p22 + j3 * p32, j0 * p03 + j1 * p13 + j2 * p23 + j3 * p33,
            k0 * p00 + k1 * p10 + k2 * p20 + k3 * p30, k0 * p01 + k1 * p11 + k2 * p21 + k3 * p31,
            k0 * p02 + k1 * p12 + k2 * p22 + k3 * p32, k0 * p03 + k1 * p13 + k2 * p23 + k3 * p33,
            q2, q3,
            j0 * q0 + j1 * q1 + j2 * q2 + j3 * q3 + gx1 * dfx + gy1 * dfy,
            k0 * q0 + k1 * q1 + k2 * q2 + k3 * q3 + gx2 * dfx + gy2 * dfy))
    return fun_exc


_EYE = np.eye(4).reshape(-1)


def variational_period(eq, y0, T: float, rtol: float, atol: float, *, eq_minus=None, eq_plus=None,
                       h: float | None = None, exc_minus=None, exc_plus=None, column: bool = False):
    """Integrate the orbit of ``eq`` from ``y0`` over [0, T] with its monodromy (and, with ``column``, the
    parameter column, given the models or the excitations at s -+ h: see ``augmented_rhs``). Returns
    (y(T), Phi, q or None). Raises RuntimeError when the integration fails (as
    ``sloshval.theory.orbits.stability.monodromy``)."""
    y0 = np.asarray(y0, dtype=float).reshape(4)
    if column and h is None:
        raise InputError("variational_period: the parameter column needs the step h")
    z0 = np.concatenate([y0, _EYE, np.zeros(4)] if column else [y0, _EYE])
    if not (math.isfinite(T) and T > 0.0) or not np.all(np.isfinite(y0)):
        raise InputError(f"variational_period: need a finite y0 and T > 0, got y0={y0!r}, T={T!r}")
    fun = augmented_rhs(eq, eq_minus, eq_plus, h, exc_minus=exc_minus, exc_plus=exc_plus) if column else \
        augmented_rhs(eq)
    sol = solve_ivp(fun, (0.0, float(T)), z0, method="DOP853", rtol=rtol,
                    atol=atol)
    if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
        raise RuntimeError(f"monodromy: the variational integration failed at t={sol.t[-1]!r}: {sol.message}")
    z = sol.y[:, -1]
    return z[:4].copy(), z[4:20].reshape(4, 4).copy(), (z[20:24].copy() if column else None)
