"""Linear modal analysis of the undamped system B x'' + K x = 0 (paper section 3.1, eqs. 16-23).

The frequency equation (19), det(K - w^2 B) = 0, reads

    w^4 - (1 + nu^2)/(1 - mu) w^2 + nu^2/(1 - mu) = 0

and its roots are (eq. 20 as corrected in docs/errata.md item 5: a MINUS before the root for w1)

    w1^2 = [1 + nu^2 - sqrt((1 - nu^2)^2 + 4 mu nu^2)] / (2 (1 - mu))     in-phase
    w2^2 = [1 + nu^2 + sqrt((1 - nu^2)^2 + 4 mu nu^2)] / (2 (1 - mu))     out-of-phase

with mode shapes h2/h1 = lam mu w^2 / (nu^2 - w^2) (row 2 of eq. 18). Since w1 < nu < w2
(eq. 22), h2/h1 > 0 on the low mode (the tank moves with the pendulum) and < 0 on the high one.
The frequencies do not depend on lam; the mode shapes do.

``eigh_check`` solves the same generalized eigenproblem K H = w^2 B H with
``scipy.linalg.eigh``, independently of the closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

from sloshval.core.errors import InputError
from sloshval.model.equations import matrix_B, matrix_K
from sloshval.model.params import DimensionlessParams

__all__ = ["LinearModes", "linear_modes", "eigh_check", "frequency_squares"]


def frequency_squares(nu: float, mu: float) -> tuple[float, float]:
    """(w1^2, w2^2) of eq. (20)-(21), corrected (docs/errata.md item 5)."""
    root = math.sqrt((1.0 - nu * nu) ** 2 + 4.0 * mu * nu * nu)
    s = 1.0 + nu * nu
    den = 2.0 * (1.0 - mu)
    # w1^2 w2^2 = nu^2/(1 - mu): take the small root from the product (no cancellation)
    w2sq = (s + root) / den
    w1sq = nu * nu / ((1.0 - mu) * w2sq)
    return w1sq, w2sq


@dataclass(frozen=True)
class LinearModes:
    """The two linear normal modes of eq. (16).

    omega1 < omega2 [per unit t_bar]; ``H`` is 2x2 with columns the mode shapes (h1 = 1);
    ``ratio_in_phase``/``ratio_out_of_phase`` are h2/h1 of the low (in-phase) and high
    (out-of-phase) mode.
    """

    params: DimensionlessParams
    omega1: float
    omega2: float
    H: np.ndarray
    ratio_in_phase: float
    ratio_out_of_phase: float

    @property
    def omega_sq(self) -> tuple[float, float]:
        return self.omega1**2, self.omega2**2

    def omega(self, branch: str) -> float:
        """omega1 for branch 'in', omega2 for branch 'out'."""
        return {"in": self.omega1, "out": self.omega2}[_branch(branch)]

    def ratio(self, branch: str) -> float:
        return {"in": self.ratio_in_phase, "out": self.ratio_out_of_phase}[_branch(branch)]

    def orthogonality(self) -> float:
        """|H1^T B H2| / sqrt(H1^T B H1 * H2^T B H2): zero for B-orthogonal modes (eq. 23)."""
        B = matrix_B(self.params)
        h1, h2 = self.H[:, 0], self.H[:, 1]
        return float(abs(h1 @ B @ h2) / math.sqrt((h1 @ B @ h1) * (h2 @ B @ h2)))

    def as_dict(self) -> dict:
        return {"omega1": self.omega1, "omega2": self.omega2, "ratio_in_phase": self.ratio_in_phase,
                "ratio_out_of_phase": self.ratio_out_of_phase}


def _branch(branch: str) -> str:
    if branch not in ("in", "out"):
        raise InputError(f"`branch` must be 'in' (in-phase, low mode) or 'out' (out-of-phase, high mode), "
                         f"got {branch!r}")
    return branch


def linear_modes(params: DimensionlessParams) -> LinearModes:
    """Linear natural frequencies and mode shapes from the corrected closed form (eqs. 19-21)."""
    if not isinstance(params, DimensionlessParams):
        raise TypeError(f"`params` must be a DimensionlessParams, got {type(params).__name__}")
    w1sq, w2sq = frequency_squares(params.nu, params.mu)
    lm = params.lam * params.mu
    nu2 = params.nu**2
    r1 = lm * w1sq / (nu2 - w1sq)
    r2 = lm * w2sq / (nu2 - w2sq)
    H = np.array([[1.0, 1.0], [r1, r2]])
    H.setflags(write=False)
    return LinearModes(params=params, omega1=math.sqrt(w1sq), omega2=math.sqrt(w2sq), H=H,
                       ratio_in_phase=r1, ratio_out_of_phase=r2)


def eigh_check(params: DimensionlessParams) -> LinearModes:
    """The same modes from ``scipy.linalg.eigh(K, B)`` (independent of the closed form)."""
    w2, vec = eigh(matrix_K(params), matrix_B(params))
    H = vec / vec[0]
    H.setflags(write=False)
    return LinearModes(params=params, omega1=math.sqrt(w2[0]), omega2=math.sqrt(w2[1]), H=H,
                       ratio_in_phase=float(H[1, 0]), ratio_out_of_phase=float(H[1, 1]))
