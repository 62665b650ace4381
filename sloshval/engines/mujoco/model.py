"""The MJCF rigs and their parameters, applied through ``mujoco.MjSpec``.

Two rigs live in ``models/`` (the package data ``sloshval.models``; world frame: x lateral, z up; the rig
moves in the x-z plane):

* ``parallelogram`` (``rig.xml``): the Fig. 2 rig as built. Two rods on hinges with torsional
  springs (k/2 each) carry the tank; a ``connect`` equality closes the loop so the tank stays
  level. The pendulum hangs from a pivot in the tank.
* ``tree`` (``rig_tree.xml``): one rod, the tank a point mass at its tip, the pendulum hinged
  there: no constraint, so MuJoCo's RK4 solves the rig's ODE exactly to its own order.

MuJoCo learns the dynamics from geometry and masses only. The wall law (eqs. 2-3) is
declared in each file's ``<custom>`` section (``sloshval_wall`` = b, n, theta0, d, p and
``sloshval_theta`` = the joints whose weighted sum is the wall angle), so a model file
describes itself; the passive stage reads it from there (``sloshval.engines.mujoco.passive``).

Joint conventions (read by name, converted here and nowhere else):

* tree: phi = q_rod, theta = q_pendulum - q_rod (the pendulum hinge is relative to the rod);
* parallelogram: phi = q_rod_left, tank tilt psi = q_rod_left + q_tank, the wall angle is the
  pendulum's angle against the tank, q_pendulum, and the paper's absolute theta = q_pendulum - psi.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import mujoco
import numpy as np

from sloshval.core.errors import InputError
from sloshval.core.resources import model_file
from sloshval.model.params import N_MAX, P_MAX, PhysicalParams

__all__ = [
    "RIGS", "RIG_FILES", "SOURCES", "DEFAULT_ROD_INERTIA", "DEFAULT_BOB_INERTIA",
    "ROD_MASS", "WallDecl", "model_path", "check_rig", "build_spec", "build_model",
    "wall_declaration", "rig_physical_from_model", "set_state", "read_state", "tank_tilt",
    "CONNECT_SOLIMP", "MAX_WALL_JOINTS", "parse_number",
]

RIGS = ("parallelogram", "tree")
RIG_FILES = {"parallelogram": "rig.xml", "tree": "rig_tree.xml"}
SOURCES = {"parallelogram": "mujoco", "tree": "mujoco-tree"}

#: Extra inertia [kg m^2] a body must have where the paper has none. The same inertias go
#: into the scipy reference (``rig_physical_params``), so they cost nothing in the cross-check;
#: against the paper's massless equations the error grows in proportion to them (measured on
#: the tree rig, x1(0) = 1, 50 t_bar: 2.5e-4 per 1e-6 kg m^2), so the tree rig's are 1e-8
#: (2.5e-6). The parallelogram's rods keep 1e-6: the connect's error grows as the rod's
#: unconstrained acceleration, 1/J_rod (it holds a leak (1 - d) of it), and the rig is
#: compared with scipy given its inertias.
DEFAULT_ROD_INERTIA = {"tree": 1e-8, "parallelogram": 1e-6}
DEFAULT_BOB_INERTIA = 1e-8
#: Mass of each rod [kg]: it sits on the hinge axis, where it neither moves nor feels gravity.
ROD_MASS = 1e-3
#: solimp of the parallelogram's connect: impedance 0.9999 over the whole width (measured:
#: the default 0.9-0.95 leaves an error of 3e-4 in the state; docs/design.md).
CONNECT_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: solref time constant of the connect, in timesteps (critically damped): its error falls as
#: the time constant squared, and MuJoCo's own stability floor is 2 timesteps.
CONNECT_TIMECONST_STEPS = 2.0


def check_rig(rig) -> str:
    if rig not in RIGS:
        raise InputError(f"`rig` must be one of {', '.join(repr(r) for r in RIGS)}, got {rig!r}")
    return rig


def model_path(rig: str) -> str:
    return model_file(RIG_FILES[check_rig(rig)])


# ---------------------------------------------------------------- the wall declaration
@dataclass(frozen=True)
class WallDecl:
    """What a compiled model declares about its wall force (its ``<custom>`` section)."""

    b: float
    n: int
    theta0: float
    d: float
    p: int
    joints: tuple  #: joint names whose weighted sum is the wall angle
    coefs: tuple  #: their weights
    qpos_adr: tuple
    dof_adr: tuple
    rig: str


def _custom_text(m: mujoco.MjModel, name: str) -> str | None:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXT, name)
    if i < 0:
        return None
    adr, size = int(m.text_adr[i]), int(m.text_size[i])
    raw = bytes(m.text_data[adr:adr + size])
    return raw.split(b"\0", 1)[0].decode()


#: The most joints `sloshval_theta` may name (the compiled plugin holds them in a fixed array).
MAX_WALL_JOINTS = 8
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_SPACE = re.compile(r"[ \t\n\r\v\f]+")


def parse_number(text: str, what: str) -> float:
    """A finite decimal number from model text, by the grammar the compiled plugin reads too:
    ``[+-]? (digits [. digits?] | . digits) ([eE] [+-]? digits)?``. Python's ``float`` would also
    take ``inf``, ``nan``, ``1_0`` and non-ASCII digits, the plugin's ``strtod`` hexadecimal: both
    parsers refuse all of those, so a model loads on one passive path exactly when it loads on
    the other (test)."""
    if not _NUMBER.fullmatch(text) or not math.isfinite(float(text)):
        shown = text if len(text) <= 40 else text[:40] + "..."
        raise InputError(f"{what} must be a finite decimal number, got {shown!r}")
    return float(text)


def _whole(name: str, value: float, lo: int, hi: int) -> int:
    if not (math.isfinite(value) and value == math.floor(value) and lo <= value <= hi):
        raise InputError(f"custom numeric `sloshval_wall`: `{name}` must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def wall_declaration(m: mujoco.MjModel) -> WallDecl | None:
    """The wall law a model declares, or None if it declares none.

    Read and checked as the compiled plugin reads and checks it (``native/sloshval_wall.c``):
    n and p integers in [1, N_MAX] and [0, P_MAX], b, theta0, d finite with theta0 > 0, and
    ``sloshval_theta`` a list of at most MAX_WALL_JOINTS ``joint:weight`` entries.
    """
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "sloshval_wall")
    if i < 0:
        return None
    adr, size = int(m.numeric_adr[i]), int(m.numeric_size[i])
    data = np.array(m.numeric_data[adr:adr + size], dtype=float)
    if size != 5:
        raise InputError(f"custom numeric `sloshval_wall` must hold 5 numbers (b, n, theta0, d, p), got {size}")
    n = _whole("n", float(data[1]), 1, N_MAX)
    p = _whole("p", float(data[4]), 0, P_MAX)
    b, theta0, d = float(data[0]), float(data[2]), float(data[3])
    if not (math.isfinite(b) and math.isfinite(theta0) and theta0 > 0 and math.isfinite(d)):
        raise InputError(f"custom numeric `sloshval_wall`: b, theta0, d must be finite and theta0 > 0, "
                         f"got b={b!r}, theta0={theta0!r}, d={d!r}")
    text = _custom_text(m, "sloshval_theta")
    if text is None:
        raise InputError("a model that declares `sloshval_wall` must also declare the text `sloshval_theta`")
    joints, coefs, qadr, dadr = [], [], [], []
    for item in _SPACE.split(text):
        if not item:
            continue
        if len(joints) >= MAX_WALL_JOINTS:
            raise InputError(f"`sloshval_theta` names more than {MAX_WALL_JOINTS} joints")
        name, colon, coef = item.partition(":")
        if not colon:
            raise InputError(f"`sloshval_theta` entry {item[:40]!r} must read joint:weight")
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise InputError(f"`sloshval_theta` names joint {name!r}, which the model does not have")
        joints.append(name)
        coefs.append(parse_number(coef, f"`sloshval_theta` weight of joint {name!r}"))
        qadr.append(int(m.jnt_qposadr[j]))
        dadr.append(int(m.jnt_dofadr[j]))
    if not joints:
        raise InputError("`sloshval_theta` names no joint")
    rig = _custom_text(m, "sloshval_rig") or ""
    return WallDecl(b=b, n=n, theta0=theta0, d=d, p=p, joints=tuple(joints), coefs=tuple(coefs),
                    qpos_adr=tuple(qadr), dof_adr=tuple(dadr), rig=rig)


# ---------------------------------------------------------------- building
def _set_inertial(body, mass: float, pos, inertia: float) -> None:
    body.mass = float(mass)
    body.ipos = list(pos)
    body.inertia = [float(inertia)] * 3
    body.explicitinertial = True


_RIG_SPECS: dict = {}


def _rig_spec(rig: str) -> mujoco.MjSpec:
    """The rig file parsed once (a copy of it is what ``build_spec`` edits: parsing costs more)."""
    path = model_path(rig)
    stamp = os.stat(path).st_mtime_ns
    if _RIG_SPECS.get(rig, (None, None))[0] != stamp:
        _RIG_SPECS[rig] = (stamp, mujoco.MjSpec.from_file(path))
    return _RIG_SPECS[rig][1]


def build_spec(physical: PhysicalParams, rig: str = "parallelogram", timestep: float | None = None,
               native: dict | None = None, scene: bool = False) -> mujoco.MjSpec:
    """The rig's MjSpec with ``physical`` applied (masses, lengths, springs, wall law).

    ``physical.J_rod``/``J_bob`` are the inertias beyond the paper's point masses; 0 means the
    small defaults ``DEFAULT_ROD_INERTIA``/``DEFAULT_BOB_INERTIA`` (a MuJoCo body needs some).
    ``native``: plugin configuration (``sloshval.engines.mujoco.passive.native_config``: its text
    entries are the plugin's config, its ``excitation`` program the custom numeric
    ``sloshval_excitation``) to attach the compiled passive plugin; None keeps the model for the
    Python callback. ``scene``: load ``scene.xml`` (floor, light, camera around the
    parallelogram rig) instead of the bare rig.
    """
    check_rig(rig)
    if not isinstance(physical, PhysicalParams):
        raise TypeError(f"`physical` must be a PhysicalParams, got {type(physical).__name__}")
    P = physical
    if scene and rig != "parallelogram":
        raise InputError(f"`scene` includes the parallelogram rig only, got rig={rig!r}")
    spec = mujoco.MjSpec.from_file(model_file("scene.xml")) if scene else _rig_spec(rig).copy()
    j_rod = P.J_rod if P.J_rod > 0 else DEFAULT_ROD_INERTIA[rig]
    j_bob = P.J_bob if P.J_bob > 0 else DEFAULT_BOB_INERTIA
    L, l = P.L, P.l
    spec.option.gravity = [0.0, 0.0, -P.g]
    if timestep is not None:
        spec.option.timestep = float(timestep)
    spec.numeric("sloshval_wall").data = [P.b, float(P.n), P.theta0, P.d, float(P.p)]
    half_wall = max(0.02, 0.15 * l)
    wall_x = l * math.sin(P.theta0) + 0.006
    wall_z = -l * math.cos(P.theta0)

    if rig == "tree":
        rod = spec.body("rod")
        _set_inertial(rod, ROD_MASS, (0, 0, 0), j_rod / 2)
        spec.joint("rod").stiffness = [P.k, 0.0, 0.0]
        spec.joint("rod").damping = [P.c, 0.0, 0.0]
        spec.geom("rod").fromto = [0, 0, 0, 0, 0, L]
        tank = spec.body("tank")
        tank.pos = [0, 0, L]
        _set_inertial(tank, P.M - P.m, (0, 0, 0), j_rod / 2)
        pivot_z = 0.0
        wall_body_offset = 0.0
    else:
        width = max(0.6 * L, 2.5 * l * math.sin(P.theta0) + 0.1)
        height = 1.2 * l
        pivot_z = 1.1 * l
        for side, x in (("left", -width / 2), ("right", width / 2)):
            body = spec.body(f"rod_{side}")
            body.pos = [x, 0, 0]
            _set_inertial(body, ROD_MASS, (0, 0, 0), j_rod / 2)
            spec.joint(f"rod_{side}").stiffness = [P.k / 2, 0.0, 0.0]
            spec.joint(f"rod_{side}").damping = [P.c / 2, 0.0, 0.0]
            spec.geom(f"rod_{side}").fromto = [0, 0, 0, 0, 0, L]
        spec.site("rod_right_tip").pos = [0, 0, L]
        tank = spec.body("tank")
        tank.pos = [0, 0, L]
        # the tank's own inertia does not enter: it translates (solid box of its mass)
        _set_inertial(tank, P.M - P.m, (width / 2, 0, height / 2), (P.M - P.m) * (width**2 + height**2) / 12)
        spec.geom("tank_floor").pos = [width / 2, 0, 0.005]
        spec.geom("tank_floor").size = [width / 2, 0.1, 0.005]
        for side, x in (("left", 0.005), ("right", width - 0.005)):
            g = spec.geom(f"tank_side_{side}")
            g.pos = [x, 0, height / 2]
            g.size = [0.005, 0.1, height / 2]
        spec.site("tank_corner").pos = [width, 0, 0]
        spec.site("pivot").pos = [width / 2, 0, pivot_z]
        spec.body("pendulum").pos = [width / 2, 0, pivot_z]
        eq = spec.equality("parallelogram")
        data = np.array(eq.data, dtype=float)
        data[:3] = [0.0, 0.0, L]
        eq.data = data
        dt = spec.option.timestep
        eq.solref = [CONNECT_TIMECONST_STEPS * dt, 1.0]
        eq.solimp = list(CONNECT_SOLIMP)
        wall_body_offset = width / 2

    pend = spec.body("pendulum")
    _set_inertial(pend, P.m, (0, 0, -l), j_bob)
    spec.geom("pendulum_arm").fromto = [0, 0, 0, 0, 0, -l]
    spec.geom("bob").pos = [0, 0, -l]
    spec.site("bob").pos = [0, 0, -l]
    for side, sgn in (("left", -1.0), ("right", 1.0)):
        g = spec.geom(f"wall_{side}")
        g.pos = [wall_body_offset + sgn * wall_x, 0, pivot_z + wall_z]
        g.size = [0.005, 0.06, half_wall]

    if native is not None:
        # the caller (sloshval.engines.mujoco.passive.native_config) makes a config only once the plugin is loaded;
        # MuJoCo refuses an unknown plugin name here itself
        spec.activate_plugin(native["plugin"])
        plugin = spec.add_plugin()
        plugin.plugin_name = native["plugin"]
        plugin.name = "sloshval_wall"
        plugin.active = True
        plugin.config = {k: v for k, v in native.items() if isinstance(v, str) and k != "plugin"}
        program = native.get("excitation")
        if program is not None and len(program) > 2:
            spec.add_numeric(name="sloshval_excitation", data=[float(v) for v in program])
    return spec


def build_model(physical: PhysicalParams, rig: str = "parallelogram", timestep: float | None = None,
                native: dict | None = None) -> mujoco.MjModel:
    return build_spec(physical, rig, timestep, native).compile()


# ---------------------------------------------------------------- reading the rig back
def _axis_inertia(m: mujoco.MjModel, body: int, axis_world, point_world) -> float:
    """Rotational inertia of one body about a world axis through a world point, at qpos0."""
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    R = d.ximat[body].reshape(3, 3)
    Ib = R @ np.diag(m.body_inertia[body]) @ R.T
    a = np.asarray(axis_world, float) / np.linalg.norm(axis_world)
    r = d.xipos[body] - np.asarray(point_world, float)
    r_perp = r - a * (r @ a)
    return float(a @ Ib @ a + m.body_mass[body] * (r_perp @ r_perp))


def rig_physical_from_model(m: mujoco.MjModel) -> PhysicalParams:
    """The PhysicalParams a compiled rig actually has: read from its bodies, joints and custom data.

    J_rod: the rotational inertia about the rod hinges beyond the point mass M at distance L
    (the rods' own, and in the tree rig the tank's own, which turns with the rod); J_bob: the
    pendulum's own inertia about its centre of mass (it turns with theta).
    """
    decl = wall_declaration(m)
    if decl is None:
        raise InputError("the model declares no wall force (custom numeric `sloshval_wall`)")
    body = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
    joint = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    pend, tank = body("pendulum"), body("tank")
    mass_bob = float(m.body_mass[pend])
    mass_tank = float(m.body_mass[tank])
    l = float(np.linalg.norm(m.body_ipos[pend]))
    j_bob = _axis_inertia(m, pend, (0, 1, 0), d.xipos[pend])
    rods = ["rod"] if decl.rig == "tree" else ["rod_left", "rod_right"]
    k = c = j_rod = 0.0
    for name in rods:
        jid, bid = joint(name), body(name)
        k += float(m.jnt_stiffness[jid][0]) if np.ndim(m.jnt_stiffness[jid]) else float(m.jnt_stiffness[jid])
        c += float(m.dof_damping[m.jnt_dofadr[jid]])
        anchor = d.xanchor[jid]
        if float(np.linalg.norm(d.xipos[bid] - anchor)) > 1e-12:
            raise InputError(f"rod body `{name}` must have its mass on the hinge axis "
                             f"(eq. 9 has no rod gravity torque)")
        j_rod += _axis_inertia(m, bid, d.xaxis[jid], anchor)
    rod0 = joint(rods[0])
    L = float(np.linalg.norm(d.xpos[tank] - d.xanchor[rod0]))
    if decl.rig == "tree":
        # the tank turns with the rod: its own inertia adds to J_rod; its mass sits at distance L
        j_rod += _axis_inertia(m, tank, (0, 1, 0), d.xipos[tank])
        if float(np.linalg.norm(d.xipos[tank] - d.xpos[tank])) > 1e-12:
            raise InputError("the tree rig's tank must be a point mass at the rod tip")
    g = float(-m.opt.gravity[2])
    return PhysicalParams(M=mass_tank + mass_bob, m=mass_bob, L=L, l=l, k=k, b=decl.b, c=c, d=decl.d,
                          theta0=decl.theta0, g=g, n=decl.n, p=decl.p, J_rod=j_rod, J_bob=j_bob)


# ---------------------------------------------------------------- state in paper coordinates
def _jq(m, name):
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    return int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])


def joint_addresses(m: mujoco.MjModel, rig: str) -> dict:
    names = ("rod", "pendulum") if rig == "tree" else ("rod_left", "rod_right", "tank", "pendulum")
    return {n: _jq(m, n) for n in names}


def set_state(m: mujoco.MjModel, d: mujoco.MjData, rig: str, theta: float, phi: float, dtheta: float,
              dphi: float) -> None:
    """Set qpos/qvel from the paper's angles (theta absolute, phi rod angle) and rates [rad, rad/s]."""
    a = joint_addresses(m, rig)
    d.qpos[:] = 0.0
    d.qvel[:] = 0.0
    if rig == "tree":
        d.qpos[a["rod"][0]], d.qvel[a["rod"][1]] = phi, dphi
        d.qpos[a["pendulum"][0]], d.qvel[a["pendulum"][1]] = theta + phi, dtheta + dphi
    else:
        for name in ("rod_left", "rod_right"):
            d.qpos[a[name][0]], d.qvel[a[name][1]] = phi, dphi
        d.qpos[a["tank"][0]], d.qvel[a["tank"][1]] = -phi, -dphi
        d.qpos[a["pendulum"][0]], d.qvel[a["pendulum"][1]] = theta, dtheta


def read_state(m: mujoco.MjModel, rig: str, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """(..., 4) theta, phi, dtheta, dphi [rad, rad/s] from qpos (..., nq) and qvel (..., nv)."""
    a = joint_addresses(m, rig)
    if rig == "tree":
        phi, dphi = qpos[..., a["rod"][0]], qvel[..., a["rod"][1]]
        th = qpos[..., a["pendulum"][0]] - phi
        dth = qvel[..., a["pendulum"][1]] - dphi
    else:
        phi, dphi = qpos[..., a["rod_left"][0]], qvel[..., a["rod_left"][1]]
        tilt = phi + qpos[..., a["tank"][0]]
        dtilt = dphi + qvel[..., a["tank"][1]]
        th = qpos[..., a["pendulum"][0]] - tilt
        dth = qvel[..., a["pendulum"][1]] - dtilt
    return np.stack([th, phi, dth, dphi], axis=-1)


def tank_tilt(m: mujoco.MjModel, rig: str, qpos: np.ndarray) -> np.ndarray:
    """The tank's angle against level [rad] (identically 0 for the tree rig, whose tank is a point)."""
    if rig == "tree":
        return np.zeros(np.shape(qpos)[:-1])
    a = joint_addresses(m, rig)
    return qpos[..., a["rod_left"][0]] + qpos[..., a["tank"][0]]
