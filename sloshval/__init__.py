"""sloshval: cross-validation of a MuJoCo sloshing-impact model against theory.

The model (Fig. 2 of the paper in ``shared/paper``)::

        |<- x_c = L sin(phi) ->|
                  ___________
        wall -> |     o     | <- wall       tank (mass M - m), kept level
                |      \\    |                 pendulum: length l, bob m, angle theta
                |       \\   |                 walls at theta = +-theta0
                |________*__|
                  /        /
            rod  / phi    /  rod              rods: length L, angle phi from the upward
                /        /                    vertical, torsional springs k at the base
        ======o========o=====  base

Equations of motion (paper eq. 14, linearised, dimensionless)::

    B x'' + 2 D(x) x' + [K + P(t)] x + beta N(x) = Q(t),   x = (theta, phi)/theta0

and the full geometric eqs. (8)-(9) in ``sloshval.equations``.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .equations import Eq14, FullModel, matrix_B, matrix_K
from .excitation import Excitation, NoExcitation, physical_force
from .params import DEFAULT_SCALE, DimensionlessParams, PhysicalParams, Scale
from .reference import simulate
from .trajectory import EngineError, Trajectory
from .wall import WallLaw

__all__ = [
    "__version__",
    "DimensionlessParams", "PhysicalParams", "Scale", "DEFAULT_SCALE",
    "WallLaw", "Eq14", "FullModel", "matrix_B", "matrix_K",
    "Excitation", "NoExcitation", "physical_force",
    "simulate", "Trajectory", "EngineError",
]
