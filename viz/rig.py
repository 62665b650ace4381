"""Geometry and kinematics of the Fig. 2 rig for drawing it in 3-D.

Pure numpy: no rerun here, so the kinematics can be tested on their own.

World frame of the drawing (right-handed, z up)::

    x: the paper's horizontal x (the direction the rig sways)
    y: depth (the four rods stand at y = +-rod_y; engines are placed side by side along y)
    z: the paper's vertical y (upward)

Paper coordinates (Fig. 2 and eq. 5): tank centre x_c = L sin(phi), y_c = L cos(phi); pendulum
pivot at height H above the tank centre; bob x_p = x_c + l sin(theta), y_p = y_c + H - l cos(theta).
The rods form a parallelogram, so the tank stays level; the walls stand where the bob meets them
at theta = +-theta0.

The paper gives no value of H (it drops out of the linearised model); ``H = 0.6 l`` puts the
pivot above the tank centre and the bob below it, which reads like a liquid's centre of mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sloshval.core.errors import InputError
from sloshval.model.params import DEFAULT_SCALE, PhysicalParams

__all__ = ["RigGeometry", "RigMotion", "rig_geometry", "rig_motion", "physical_of", "axis_angle_quaternions"]


@dataclass(frozen=True)
class RigGeometry:
    """Sizes of the drawn rig [m]. Built by ``rig_geometry`` from a PhysicalParams."""

    L: float  #: rod length
    l: float  #: pendulum length
    theta0: float  #: wall angle [rad]
    H: float  #: height of the pendulum pivot above the tank centre
    bob_radius: float
    tank_half_width: float  #: inner half-width: the bob touches a wall exactly at theta = +-theta0
    tank_half_depth: float
    tank_bottom: float  #: z of the tank floor relative to the tank centre
    tank_top: float  #: z of the tank lid relative to the tank centre
    rod_x: float  #: the rods are hinged at x = +-rod_x (at the base and at the tank centre height)
    rod_y: float  #: ... and at y = +-rod_y
    rod_radius: float
    base_half_size: tuple  #: (hx, hy, hz) of the base plate, centred at z = -hz

    def __post_init__(self):
        for name in ("L", "l", "theta0", "H", "bob_radius", "tank_half_width", "tank_half_depth", "rod_radius"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"RigGeometry: `{name}` must be a finite number > 0, got {v!r}")

    @property
    def wall_contact(self) -> np.ndarray:
        """(2, 3) centres of the two wall stops in the tank frame: where the bob meets the walls."""
        z = self.H - self.l * math.cos(self.theta0)
        return np.array([[-self.tank_half_width, 0.0, z], [self.tank_half_width, 0.0, z]])

    @property
    def rod_pairs(self) -> dict[str, tuple[float, np.ndarray]]:
        """The rods in two pairs, each turning about one hinge line y-parallel at x = -+rod_x:
        name -> (x of the hinge line, (2,) y of its two rods)."""
        ys = np.array([-self.rod_y, self.rod_y])
        return {"left": (-self.rod_x, ys), "right": (self.rod_x, ys)}


def physical_of(trajectory) -> PhysicalParams:
    """The trajectory's physical set, or its dimensionless set on the default scale (STTT, eq. 14)."""
    if trajectory.physical is not None:
        return trajectory.physical
    return trajectory.params.to_physical(DEFAULT_SCALE)


def rig_geometry(physical: PhysicalParams, H: float | None = None) -> RigGeometry:
    """Drawing sizes for a physical rig; ``H`` defaults to 0.6 l (see the module docstring)."""
    if not isinstance(physical, PhysicalParams):
        raise TypeError(f"rig_geometry: `physical` must be a PhysicalParams, got {type(physical).__name__}")
    L, l, th0 = physical.L, physical.l, physical.theta0
    H = 0.6 * l if H is None else float(H)
    if not (math.isfinite(H) and 0 < H < l):
        raise InputError(f"rig_geometry: `H` must lie in (0, l) = (0, {l!r}) so the bob hangs below the pivot, "
                         f"got {H!r}")
    r = 0.08 * l
    half_w = l * math.sin(th0) + r
    half_d = 0.3 * l
    bottom = H - l - r - 0.05 * l
    top = H + 0.1 * l
    rod_x = half_w
    rod_y = 0.8 * half_d
    base = (rod_x + 0.3 * l, rod_y + 0.2 * l, 0.02 * L)
    return RigGeometry(L=L, l=l, theta0=th0, H=H, bob_radius=r, tank_half_width=half_w, tank_half_depth=half_d,
                       tank_bottom=bottom, tank_top=top, rod_x=rod_x, rod_y=rod_y, rod_radius=0.01 * L,
                       base_half_size=base)


@dataclass(frozen=True)
class RigMotion:
    """Positions of the moving parts along a trajectory, in the base frame [m] (N rows each).

    tank: tank centre (x_c, 0, y_c); pivot: pendulum hinge; bob: bob centre;
    rod_angle: phi [rad] (rotation of the rods about +y); pendulum_angle: theta [rad]
    (the pendulum turns about -y by theta, so that +theta moves the bob towards +x).
    """

    tank: np.ndarray
    pivot: np.ndarray
    bob: np.ndarray
    rod_angle: np.ndarray
    pendulum_angle: np.ndarray


def rig_motion(trajectory, geometry: RigGeometry) -> RigMotion:
    """Kinematics of the rig along ``trajectory`` (paper eq. 5, with y drawn as z)."""
    theta = np.asarray(trajectory.theta, dtype=float)
    phi = np.asarray(trajectory.phi, dtype=float)
    n = theta.size
    zeros = np.zeros(n)
    tank = np.column_stack([geometry.L * np.sin(phi), zeros, geometry.L * np.cos(phi)])
    pivot = tank + np.array([0.0, 0.0, geometry.H])
    bob = pivot + np.column_stack([geometry.l * np.sin(theta), zeros, -geometry.l * np.cos(theta)])
    return RigMotion(tank=tank, pivot=pivot, bob=bob, rod_angle=phi, pendulum_angle=theta)


def axis_angle_quaternions(axis, angles) -> np.ndarray:
    """(N, 4) unit quaternions (x, y, z, w) of rotations by ``angles`` [rad] about ``axis``."""
    axis = np.asarray(axis, dtype=float).reshape(3)
    norm = float(np.linalg.norm(axis))
    if not (math.isfinite(norm) and norm > 0):
        raise InputError(f"axis_angle_quaternions: `axis` must be a non-zero finite 3-vector, got {axis.tolist()!r}")
    half = 0.5 * np.asarray(angles, dtype=float).reshape(-1)
    s = np.sin(half)
    return np.column_stack([s * axis[0] / norm, s * axis[1] / norm, s * axis[2] / norm, np.cos(half)])
