"""Linear theory of the liquid in a rectangular tank: what the shallow-water engine is held to.

Shallow water, flat bottom, depth h, tank length a along the excitation, liquid mass m_liq. The
linear modes of the free surface are eta_j = cos(j pi x/a) with

    omega_j = j pi sqrt(g h) / a                     (non-dispersive: shallow-water theory)

and only the odd ones move the centre of mass. Driven by the tank's acceleration X'' each is an
oscillator z_j'' + omega_j^2 z_j = -X'' carrying the sloshing mass

    m_j = 8 m_liq / (pi j)^2,   j odd,   sum over odd j of m_j = m_liq

(the shallow limit h/a -> 0 of the rectangular tank's 8 tanh(j pi h/a) m_liq / (j^3 pi^3 h/a), NASA
SP-106 ch. 6; Ibrahim 2005 ch. 1): in shallow water no liquid moves rigidly with the tank. Linear
potential theory keeps the dispersion, omega_j^2 = g k_j tanh(k_j h), k_j = j pi/a.

On the rods (x_c = L sin phi, the tank level) the small-angle rig is the tank mass M_empty with the
stiffness K_x = (k - M g L)/L^2, M = M_empty + m_liq (the liquid's weight on the tank's bottom tips the
rods as the tank's own does), and the sloshing masses hang on it: mass matrix
[[M, m_j], [m_j, m_j delta_jk]] and stiffness diag(K_x, m_j omega_j^2) in (X, z_j). Its eigenvalues are the
coupled frequencies (``coupled_frequencies``); ``modal_response`` integrates the same linear system
exactly (modal superposition) for a free decay of the tank.

None of this is the engine: the engine solves the nonlinear equations with PyClaw and knows no mode.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["shallow_period", "potential_period", "period_ratio", "modal_frequencies", "modal_masses", "rod_stiffness",
           "coupled_system", "coupled_frequencies", "modal_response"]


def shallow_period(length: float, depth: float, g: float = 9.81) -> float:
    """First sloshing period of shallow water, 2a/sqrt(g h) [s]."""
    return 2.0 * length / math.sqrt(g * depth)


def potential_period(length: float, depth: float, g: float = 9.81) -> float:
    """First sloshing period of linear potential theory, 2 pi/sqrt(g k tanh(k h)), k = pi/a [s]."""
    k = math.pi / length
    return 2.0 * math.pi / math.sqrt(g * k * math.tanh(k * depth))


def period_ratio(depth_ratio: float) -> float:
    """T_shallow / T_potential = sqrt(tanh(pi r)/(pi r)) at r = h/a (the dispersion shallow water leaves out)."""
    q = math.pi * depth_ratio
    return math.sqrt(math.tanh(q) / q)


def modal_frequencies(length: float, depth: float, g: float = 9.81, modes: int = 100) -> np.ndarray:
    """omega_j [rad/s] of the first ``modes`` odd shallow-water modes (j = 1, 3, 5, ...)."""
    j = 2 * np.arange(modes) + 1
    return j * math.pi * math.sqrt(g * depth) / length


def modal_masses(m_liquid: float, modes: int = 100) -> np.ndarray:
    """m_j = 8 m_liq/(pi j)^2 of the odd modes j = 1, 3, 5, ... [kg]."""
    j = 2 * np.arange(modes) + 1
    return 8.0 * m_liquid / (math.pi * j) ** 2


def rod_stiffness(k: float, M: float, L: float, g: float) -> float:
    """K_x = (k - M g L)/L^2 [N/m]: the rods' spring less the weight's tipping, in the tank's displacement."""
    return (k - M * g * L) / L**2


def coupled_system(M_empty: float, m_liquid: float, k: float, L: float, g: float, length: float, depth: float,
                   modes: int = 100, masses=None, omegas=None) -> tuple[np.ndarray, np.ndarray]:
    """(mass matrix, stiffness matrix) of the tank on the rods with the sloshing modes, in (X, z_1, z_3, ...).

    ``masses``/``omegas`` replace the shallow-water modes (e.g. one mode of the pendulum: m, sqrt(g/l))."""
    mj = modal_masses(m_liquid, modes) if masses is None else np.asarray(masses, dtype=float)
    wj = modal_frequencies(length, depth, g, modes) if omegas is None else np.asarray(omegas, dtype=float)
    n = mj.size
    Mm = np.zeros((n + 1, n + 1))
    Mm[0, 0] = M_empty + m_liquid
    Mm[0, 1:] = Mm[1:, 0] = mj
    Mm[1:, 1:] = np.diag(mj)
    Km = np.zeros((n + 1, n + 1))
    Km[0, 0] = rod_stiffness(k, M_empty + m_liquid, L, g)
    Km[1:, 1:] = np.diag(mj * wj**2)
    return Mm, Km


def coupled_frequencies(M_empty: float, m_liquid: float, k: float, L: float, g: float, length: float, depth: float,
                        modes: int = 100, **kw) -> np.ndarray:
    """The coupled natural frequencies [rad/s] of tank and liquid on the rods, ascending."""
    from scipy.linalg import eigh  # noqa: PLC0415  (defers scipy: the theory package loads without it)

    Mm, Km = coupled_system(M_empty, m_liquid, k, L, g, length, depth, modes, **kw)
    w2 = eigh(Km, Mm, eigvals_only=True)
    if w2[0] <= 0:
        raise ValueError(f"the rods are unstable: k = {k!r} N m/rad <= M g L = {(M_empty + m_liquid) * g * L!r}")
    return np.sqrt(w2)


def modal_response(t, X0: float, V0: float, M_empty: float, m_liquid: float, k: float, L: float, g: float,
                   length: float, depth: float, modes: int = 100, **kw) -> np.ndarray:
    """The tank's displacement X(t) [m] of the undamped linear system from X(0) = X0, X'(0) = V0, the liquid at
    rest in the tank (z_j = z_j' = 0): modal superposition of ``coupled_system``."""
    from scipy.linalg import eigh  # noqa: PLC0415  (defers scipy: the theory package loads without it)

    Mm, Km = coupled_system(M_empty, m_liquid, k, L, g, length, depth, modes, **kw)
    w2, V = eigh(Km, Mm)  # V^T M V = I
    q0 = np.zeros(Mm.shape[0])
    q0[0] = X0
    v0 = np.zeros(Mm.shape[0])
    v0[0] = V0
    a0 = V.T @ Mm @ q0
    b0 = V.T @ Mm @ v0
    w = np.sqrt(w2)
    t = np.asarray(t, dtype=float)
    modal = a0[:, None] * np.cos(w[:, None] * t) + (b0 / w)[:, None] * np.sin(w[:, None] * t)
    return V[0] @ modal
