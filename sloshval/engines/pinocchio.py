"""The Pinocchio engine: the same MJCF rigs, read and solved by a second rigid-body library.

Engine names: ``pinocchio-tree`` (``models/rig_tree.xml``) and ``pinocchio`` (the parallelogram,
``models/rig.xml``). Pinocchio's own MJCF parser reads the rig file: bodies, frames, joints,
masses, inertias and, for the parallelogram, the ``connect`` equality as a
``PointAnchorConstraintModel``. The run's parameter set is written into the shipped file first
(the numbers ``sloshval.engines.mujoco.model.build_spec`` sets: body positions, inertials, the
connect's anchor, gravity, the wall law), at full precision (``repr``), so both engines read one
model for every parameter set; for the paper's set on the default scale the numbers written are
the file's own.

What Pinocchio's parser does not model is read from the same file through MuJoCo's MJCF reader
(no dynamics): the ``<custom>`` wall law (``sloshval_wall``, ``sloshval_theta``), the joints'
springs and dampers (``stiffness``, ``springref``, ``damping``) and ``<option gravity>``. They
enter as generalized forces:

* the wall force and localised damping of ``sloshval.model.wall.WallLaw`` on the joints the file
  names, Q_j = -c_j [F_i(theta) + F_d(theta, dtheta)] for the wall angle theta = sum_j c_j q_j;
* the springs and dampers, Q_j = -k_j (q_j - q_spring_j) - c_j dq_j;
* the excitation field, a body force per unit mass (F_x, 0, F_y) on every body: it is added to
  Pinocchio's gravity field, so Pinocchio's own masses and kinematics turn it into joint
  torques inside ABA (``sloshval.inputs.excitation.base.physical_force``, at each stage's time).

Dynamics: ``pinocchio.aba`` for the tree rig; for the parallelogram ``pinocchio.constraintDynamics``
with the connect (converted by ``pinocchio.convertToRigidConstraintModel``) as a holonomic
constraint held at the acceleration level, with Baumgarte stabilisation against drift
(``BAUMGARTE``); its constraint Jacobian and right-hand side, with Pinocchio's mass matrix and
bias forces, are then solved as one dense system (``_System.refine``: the rods' tiny inertias make
the proximal solution noisy enough to stall DOP853 on a heavy tank).

Integration: scipy's DOP853 in t_bar on the joint state scaled by theta0 (the paper's units), at
``pinocchio_rtol`` / ``pinocchio_atol``; a trial stage whose wall force leaves the floating-point
range answers NaN and DOP853 rejects the step (as for the scipy engine), so a loose rtol runs and a
divergence ends as an EngineError. A run that its evaluations so far project beyond
``MAX_PINOCCHIO_EVALUATIONS`` (about an hour) is stopped with an EngineError, as the scipy engine's
are (the cost estimate before the run refuses most such runs; this catches the rest). No equation of
motion of the project enters: this module knows the MJCF file, the wall law and the excitation only.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from sloshval.core.checks import pair, positive
from sloshval.core.errors import EngineError, InputError
from sloshval.core.options import check_rtol
from sloshval.engines.mujoco.model import (
    build_spec,
    check_rig,
    model_path,
    rig_physical_from_model,
    wall_declaration,
)
from sloshval.inputs.excitation.base import physical_force
from sloshval.inputs.limits import check_pace
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams, PhysicalParams, Scale
from sloshval.model.trajectory import Trajectory, output_grid
from sloshval.model.wall import WallLaw

__all__ = ["simulate_pinocchio", "rig_mjcf", "PinocchioRig", "build_rig", "SOURCES", "BAUMGARTE",
           "DEFAULT_RTOL", "DEFAULT_ATOL", "PROXIMAL", "MAX_PINOCCHIO_EVALUATIONS"]

SOURCES = {"parallelogram": "pinocchio", "tree": "pinocchio-tree"}
DEFAULT_RTOL = 1e-11
DEFAULT_ATOL = 1e-12
#: Baumgarte gains of the parallelogram's connect, as multiples of the rig's time scale w = sqrt(g/l):
#: the constraint error e obeys e'' + 2 z w_c e' + w_c^2 e = 0 with w_c = 10 w, z = 1 (critically damped,
#: ten times faster than the pendulum, slow enough for DOP853 to take in its stride). Measured
#: drift: see docs/design.md ("The Pinocchio engines").
BAUMGARTE = {"omega_over_w": 10.0, "zeta": 1.0}
#: the right-hand-side evaluations one run may spend: 3e7 are about an hour (measured 122 us an evaluation of
#: the parallelogram, 50 to 90 us of the tree, on the loaded 2-core machine). A run that would need more,
#: projected from the evaluations it spent on the t_bar it has covered (checked every 4096 evaluations once it
#: has spent _PACE_AFTER), is stopped with an error; so is one that spends them all. Counted in evaluations,
#: not seconds: where it stops does not depend on the machine or its load.
MAX_PINOCCHIO_EVALUATIONS = 30_000_000
_PACE_AFTER = 1 << 16
#: proximal settings of constraintDynamics: the point anchor holds 3 rows on a planar rig, one of
#: them (along the hinge axes, y) identically zero, so the Delassus matrix is singular: the
#: proximal iterations with a small mu solve it to the absolute accuracy below.
PROXIMAL = {"accuracy": 1e-14, "mu": 1e-10, "max_iter": 50}


def _vec(values) -> str:
    return " ".join(repr(float(v)) for v in values)


_ORIENTATION = ("quat", "axisangle", "euler", "xyaxes", "zaxis")


def _one_root(world: ET.Element, path: str) -> None:
    """Pinocchio's MJCF parser reads the first body of ``<worldbody>`` only (and needs it to carry an
    inertial): the bodies after it are moved under it, which changes no placement when it is fixed
    at the world's origin, unrotated, as the rigs' ``base`` is. The shipped files keep their top-level
    bodies: in MuJoCo a body's root body sets the frame of its spatial quantities, and wrapping the
    parallelogram's rods under ``base`` moves its trajectories by 2e-13 (measured), not bit for bit."""
    bodies = world.findall("body")
    if len(bodies) < 2:
        return
    first = bodies[0]
    pos = [float(v) for v in first.get("pos", "0 0 0").split()]
    if first.find("joint") is not None or first.find("freejoint") is not None or any(pos) or any(
            first.get(a) is not None for a in _ORIENTATION):
        raise EngineError(f"{path}: the first body of <worldbody> ({first.get('name')!r}) must be fixed at the origin, "
                          f"unrotated, for the bodies after it to hang from it in Pinocchio's model")
    for body in bodies[1:]:
        world.remove(body)
        first.append(body)


def rig_mjcf(physical: PhysicalParams, rig: str = "parallelogram") -> str:
    """The rig's MJCF text for ``physical``: the shipped file with the numbers MuJoCo's engine sets
    (``build_spec``: body positions, inertials, joint springs and dampers, the connect anchor,
    gravity, the wall law) written in at full precision. Axes, frames, joints and the tree's shape
    stay the file's own."""
    check_rig(rig)
    spec = build_spec(physical, rig)
    root = ET.parse(model_path(rig)).getroot()
    option = root.find("option")
    if option is not None:
        option.set("gravity", _vec(spec.option.gravity))
    world = root.find("worldbody")
    _one_root(world, model_path(rig))
    for body in world.iter("body"):
        b = spec.body(body.get("name"))
        body.set("pos", _vec(b.pos))
        inertial = body.find("inertial")
        if inertial is not None:
            inertial.set("pos", _vec(b.ipos))
            inertial.set("mass", repr(float(b.mass)))
            inertial.set("diaginertia", _vec(b.inertia))
    for joint in world.iter("joint"):
        j = spec.joint(joint.get("name"))
        joint.set("stiffness", repr(float(j.stiffness[0])))
        joint.set("damping", repr(float(j.damping[0])))
    for connect in root.iter("connect"):
        eq = spec.equality(connect.get("name"))
        connect.set("anchor", _vec(eq.data[:3]))
    for numeric in root.iter("numeric"):
        if numeric.get("name") == "sloshval_wall":
            numeric.set("data", _vec(spec.numeric("sloshval_wall").data))
    return ET.tostring(root, encoding="unicode")


@dataclass
class PinocchioRig:
    """One rig as Pinocchio holds it, with what the file declares beside the bodies."""

    rig: str
    model: pin.Model
    data: pin.Data
    constraints: list  #: RigidConstraintModel (empty for the tree)
    constraint_datas: list
    point_anchors: list  #: the parser's PointAnchorConstraintModel (the same constraint)
    physical: PhysicalParams  #: what the file holds (MuJoCo's read-back, for the Trajectory)
    law: WallLaw
    wall_v: np.ndarray  #: velocity indices of the joints of the wall angle
    wall_q: np.ndarray
    wall_c: np.ndarray  #: their weights
    spring_q: np.ndarray  #: configuration index per spring
    spring_v: np.ndarray
    spring_k: np.ndarray
    spring_ref: np.ndarray
    damper_v: np.ndarray
    damper_c: np.ndarray
    gravity: np.ndarray  #: the file's gravity [m/s^2]
    jq: dict  #: joint name -> (q index, v index)


def _joint_index(model: pin.Model, name: str) -> tuple[int, int]:
    if not model.existJointName(name):
        raise EngineError(f"Pinocchio's model of the rig has no joint {name!r}")
    j = model.getJointId(name)
    return int(model.joints[j].idx_q), int(model.joints[j].idx_v)


_RIGS: dict = {}


def build_rig(physical: PhysicalParams, rig: str = "parallelogram") -> PinocchioRig:
    """Pinocchio's model of the rig for ``physical`` (cached per parameter set and file version)."""
    check_rig(rig)
    key = (physical, rig, os.stat(model_path(rig)).st_mtime_ns, model_path(rig))
    if key in _RIGS:
        return _RIGS[key]
    text = rig_mjcf(physical, rig)
    with tempfile.TemporaryDirectory(prefix="sloshval-pin-") as tmp:
        path = os.path.join(tmp, os.path.basename(model_path(rig)))
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
        if rig == "tree":
            model, anchors = pin.buildModelFromMJCF(path), []
        else:
            model, anchors, frames = pin.buildModelAndConstraintsFromMJCF(path)
            anchors = list(anchors)
            if len(anchors) != 1 or len(frames) != 0:
                raise EngineError(f"the parallelogram rig must hold one connect, Pinocchio read {len(anchors)} point "
                                  f"and {len(frames)} frame constraints")
        m = mujoco.MjModel.from_xml_string(text)  # MuJoCo's reader: <custom>, springs, gravity (no dynamics)
    decl = wall_declaration(m)
    if decl is None:
        raise EngineError("the rig file declares no wall force (custom numeric `sloshval_wall`)")
    jq = {model.names[j]: _joint_index(model, model.names[j]) for j in range(1, model.njoints)}
    wall_q = np.array([jq[n][0] for n in decl.joints], dtype=int)
    wall_v = np.array([jq[n][1] for n in decl.joints], dtype=int)
    sq, sv, sk, sr, dv, dc = [], [], [], [], [], []
    for j in range(m.njnt):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        qa, va = jq[name]
        k = float(m.jnt_stiffness[j])
        if k != 0.0:
            sq.append(qa), sv.append(va), sk.append(k), sr.append(float(m.qpos_spring[m.jnt_qposadr[j]]))
        c = float(m.dof_damping[m.jnt_dofadr[j]])
        if c != 0.0:
            dv.append(va), dc.append(c)
    model.gravity.linear = np.array(m.opt.gravity, dtype=float)
    constraints = [pin.convertToRigidConstraintModel(model, a) for a in anchors]
    w = math.sqrt(float(-m.opt.gravity[2]) / physical.l) if physical.l > 0 else 1.0
    wc = BAUMGARTE["omega_over_w"] * w
    for c in constraints:
        bp = c.m_baumgarte_parameters
        bp.Kp = wc * wc
        bp.Kd = 2.0 * BAUMGARTE["zeta"] * wc
        c.m_baumgarte_parameters = bp
    datas = [c.createData() for c in constraints]
    data = model.createData()
    if constraints:
        pin.initConstraintDynamics(model, data, constraints, datas)
    out = PinocchioRig(
        rig=rig, model=model, data=data, constraints=constraints, constraint_datas=datas, point_anchors=anchors,
        physical=rig_physical_from_model(m), law=WallLaw(b=decl.b, n=decl.n, theta0=decl.theta0, d=decl.d, p=decl.p),
        wall_v=wall_v, wall_q=wall_q, wall_c=np.array(decl.coefs, dtype=float),
        spring_q=np.array(sq, dtype=int), spring_v=np.array(sv, dtype=int), spring_k=np.array(sk),
        spring_ref=np.array(sr), damper_v=np.array(dv, dtype=int), damper_c=np.array(dc),
        gravity=np.array(m.opt.gravity, dtype=float), jq=jq)
    if len(_RIGS) > 64:
        _RIGS.clear()
    _RIGS[key] = out
    return out


# ---------------------------------------------------------------- state in paper coordinates
def _set_state(r: PinocchioRig, theta: float, phi: float, dtheta: float, dphi: float) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) from the paper's angles (theta absolute, phi the rod angle) by the file's joint
    conventions (``sloshval.engines.mujoco.model``): tree q_rod = phi, q_pendulum = theta + phi;
    parallelogram q_rod_left = q_rod_right = phi, q_tank = -phi (level), q_pendulum = theta."""
    q, v = np.zeros(r.model.nq), np.zeros(r.model.nv)
    a = r.jq
    if r.rig == "tree":
        q[a["rod"][0]], v[a["rod"][1]] = phi, dphi
        q[a["pendulum"][0]], v[a["pendulum"][1]] = theta + phi, dtheta + dphi
    else:
        for name in ("rod_left", "rod_right"):
            q[a[name][0]], v[a[name][1]] = phi, dphi
        q[a["tank"][0]], v[a["tank"][1]] = -phi, -dphi
        q[a["pendulum"][0]], v[a["pendulum"][1]] = theta, dtheta
    return q, v


def _read_state(r: PinocchioRig, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((N, 4) theta, phi, dtheta, dphi, (N,) tank tilt) from q (N, nq), v (N, nv)."""
    a = r.jq
    if r.rig == "tree":
        phi, dphi = q[:, a["rod"][0]], v[:, a["rod"][1]]
        th, dth = q[:, a["pendulum"][0]] - phi, v[:, a["pendulum"][1]] - dphi
        tilt = np.zeros(q.shape[0])
    else:
        phi, dphi = q[:, a["rod_left"][0]], v[:, a["rod_left"][1]]
        tilt = phi + q[:, a["tank"][0]]
        dtilt = dphi + v[:, a["tank"][1]]
        th, dth = q[:, a["pendulum"][0]] - tilt, v[:, a["pendulum"][1]] - dtilt
    return np.stack([th, phi, dth, dphi], axis=-1), tilt


def connect_residual(r: PinocchioRig, q: np.ndarray) -> float:
    """|distance| [m] between the two points the connect holds together, at configuration q."""
    if not r.point_anchors:
        return 0.0
    pin.forwardKinematics(r.model, r.data, q)
    worst = 0.0
    for c in r.point_anchors:
        p1 = r.data.oMi[c.joint1_id].act(c.joint1_placement).translation
        p2 = r.data.oMi[c.joint2_id].act(c.joint2_placement).translation
        worst = max(worst, float(np.linalg.norm(p1 - p2)))
    return worst


# ---------------------------------------------------------------- the right-hand side
class _System:
    """dy/dt_bar for y = (q / theta0, v / (theta0 w)): Pinocchio's forward dynamics of the rig under
    the file's springs and dampers, the wall law and the excitation field."""

    def __init__(self, r: PinocchioRig, excitation, physical: PhysicalParams):
        self.r = r
        self.nq, self.nv = r.model.nq, r.model.nv
        self.th0 = physical.theta0
        self.w = physical.time_scale
        self.excitation = excitation
        self.physical = physical
        self.gravity = r.gravity.copy()
        self.prox = pin.ProximalSettings(PROXIMAL["accuracy"], PROXIMAL["mu"], PROXIMAL["max_iter"])
        self.tau = np.zeros(self.nv)
        self.nan = np.full(self.nq + self.nv, np.nan)
        self.calls = 0
        self.t_end = math.inf  #: the run's span (t_bar), for the evaluation budget
        self.start = time.perf_counter()
        self.overflows = 0  #: trial states whose wall force is beyond the floating-point range
        self.last = None  #: (t_bar, y) of the last state the dynamics saw

    def accel(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r = self.r
        tau = self.tau
        tau[:] = 0.0
        if r.spring_k.size:
            tau[r.spring_v] -= r.spring_k * (q[r.spring_q] - r.spring_ref)
        if r.damper_c.size:
            tau[r.damper_v] -= r.damper_c * v[r.damper_v]
        theta = float(r.wall_c @ q[r.wall_q])
        dtheta = float(r.wall_c @ v[r.wall_v])
        tau[r.wall_v] -= r.wall_c * (r.law.force(theta) + r.law.damping(theta, dtheta))
        g = self.gravity
        if self.excitation is not None:
            fx, fy = physical_force(self.excitation, self.physical, t)
            g = g + np.array([fx, 0.0, fy])
        r.model.gravity.linear = g
        if r.constraints:
            a = pin.constraintDynamics(r.model, r.data, q, v, tau, r.constraints, r.constraint_datas, self.prox)
            return self.refine(q, v, a)
        return pin.aba(r.model, r.data, q, v, tau)

    def refine(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The constrained acceleration solved densely from ``constraintDynamics``' own terms; ``a``, its
        proximal solution, where that system is singular.

        The rig's rods carry 1 g and 5e-7 kg m^2 whatever the tank weighs, so the mass matrix M is
        ill-conditioned (condition 6.6e6 on the paper's set, 1.4e11 for ``road-tanker.toml``'s 28 t), and
        the proximal solve's sparse factorisation leaves the loop's free rod an acceleration error of
        about cond(M) eps: the constraint J a = gamma is missed by 1.6e-10 (paper) to 5e-8 (road tanker),
        a noise of 3e-10 to 6e-9 in the right-hand side (2e-6 of it for the road tanker) that DOP853's
        error control at atol 1e-12 can only answer with steps of 1e-4 t_bar and below (measured 2.4e5
        evaluations per t_bar of the road tanker's lane change, against 65 with this solve). The
        constrained problem itself is well conditioned. With J the constraint's Jacobian (its rows that
        are not identically zero: a planar rig's anchor row along the hinge axes is), gamma its
        right-hand side (``primal_rhs_contact``: the drift and Baumgarte terms), f = tau - nle(q, v)
        (gravity and the excitation field included) and lambda the constraint force,

            [M  -J^T] [a     ]   [f    ]
            [J    0 ] [lambda] = [gamma]

        solved by LU with partial pivoting (numpy) has a noise of 2e-14 (road tanker) and 6e-15
        (paper), and differs from ``a`` by ``a``'s noise alone (2.8e-10 on the paper's set off the
        constraint manifold, where gamma is 0.46)."""
        r = self.r
        J = pin.getConstraintsJacobian(r.model, r.data, r.constraints, r.constraint_datas)
        rows = J.any(axis=1)
        J = J[rows]
        n = self.nv
        K = np.zeros((n + J.shape[0],) * 2)
        K[:n, :n] = pin.crba(r.model, r.data, q)  # the binding returns M whole (both triangles)
        K[:n, n:], K[n:, :n] = -J.T, J
        b = np.concatenate([self.tau - pin.nonLinearEffects(r.model, r.data, q, v), r.data.primal_rhs_contact[rows]])
        try:
            return np.linalg.solve(K, b)[:n]
        except np.linalg.LinAlgError:  # J has lost rank (a singular configuration): the proximal solution
            return a

    def rhs(self, tb: float, y: np.ndarray) -> np.ndarray:
        """The derivative, or NaN at a trial state the dynamics cannot evaluate: a state no longer
        finite, or one so far into the wall that the force (theta/theta0)^(2n-1) leaves the range of
        floating-point numbers (Python's ``**`` raises OverflowError where numpy's would answer inf).
        DOP853 rejects a step whose stages are NaN and retries a shorter one, as it does for the scipy
        engine's equations; a run that truly diverges ends with the solver's own failure, which
        ``simulate_pinocchio`` reports as an EngineError with the last state reached."""
        s = y.sum()
        if s - s != 0.0:  # inf or nan somewhere in y
            return self.nan
        self.calls += 1
        if not self.calls & 4095:
            self._pace(tb)
        self.last = (tb, y)
        th0, w, nq = self.th0, self.w, self.nq
        q = y[:nq] * th0
        v = y[nq:] * (th0 * w)
        try:
            a = self.accel(tb / w, q, v)
        except OverflowError:
            self.overflows += 1
            return self.nan
        return np.concatenate([v / (th0 * w), a / (th0 * w * w)])

    def _pace(self, tb: float) -> None:
        """Stop a run that, at its pace so far, would spend more than MAX_PINOCCHIO_EVALUATIONS."""
        if self.calls < _PACE_AFTER:
            return
        check_pace(self.calls, tb, self.t_end, MAX_PINOCCHIO_EVALUATIONS, self.start, SOURCES[self.r.rig],
                   "the dynamics", "the wall or the damping is too stiff for this amplitude (lower n, the damping or "
                   "the initial state, shorten t_end, or loosen pinocchio_rtol)")

    def describe(self) -> str:
        """The last state the dynamics saw, in the paper's coordinates, for an error message."""
        if self.last is None:
            return ""
        tb, y = self.last
        big = float(np.max(np.abs(y)))
        hint = " (the run diverges: a wall force or an excitation too large for the dynamics)" if big > 1e6 else ""
        return f"; last state reached at t_bar={float(tb)!r}: max |q/theta0, v/(theta0 w)| = {big:.3g}{hint}"


def _physical(params, scale: Scale) -> PhysicalParams:
    if isinstance(params, PhysicalParams):
        return params
    if isinstance(params, DimensionlessParams):
        return params.to_physical(scale)
    raise TypeError(f"`params` must be DimensionlessParams or PhysicalParams, got {type(params).__name__}")


def simulate_pinocchio(params, x0, v0, t_end: float, dt_out: float = 0.05, excitation=None,
                       rig: str = "parallelogram", scale: Scale = DEFAULT_SCALE, rtol: float = DEFAULT_RTOL,
                       atol: float = DEFAULT_ATOL, t_eval=None) -> Trajectory:
    """Integrate Pinocchio's dynamics of the MJCF rig from (x0, v0) (paper coordinates) and return
    a Trajectory sampled at t_bar = k dt_out. ``params``: DimensionlessParams (with ``scale``) or
    PhysicalParams (its J_rod, J_bob are the rig's extra inertias, 0 the MuJoCo engine's small
    defaults: the same file, the same bodies). ``meta`` holds the tolerances, the evaluations and,
    for the parallelogram, the connect's largest residual [m] and tank tilt [rad] at the samples.
    The trajectory's ``physical`` is what the file holds (masses, lengths, inertias read back from
    the same text by MuJoCo's reader, as the MuJoCo engine reports it); the dynamics use what
    Pinocchio's parser read. ``t_eval``: sample there instead (increasing t_bar >= 0; a sweep's measured window).
    Raises EngineError when the integration fails (no partial or NaN trajectory)."""
    check_rig(rig)
    rtol, atol = check_rtol("`rtol`", rtol), positive("`atol`", atol)
    x0, v0 = np.array(pair("`x0`", x0)), np.array(pair("`v0`", v0))
    t_end, dt_out = positive("`t_end`", t_end, " (t_bar)"), positive("`dt_out`", dt_out, " (t_bar)")
    physical = _physical(params, scale)
    r = build_rig(physical, rig)
    P = r.physical
    th0, w = P.theta0, P.time_scale
    q0, qd0 = _set_state(r, x0[0] * th0, x0[1] * th0, v0[0] * th0 * w, v0[1] * th0 * w)
    system = _System(r, excitation, P)
    y0 = np.concatenate([q0 / th0, qd0 / (th0 * w)])
    if t_eval is None:
        grid = output_grid(t_end, dt_out)
    else:
        grid = np.asarray(t_eval, dtype=float).reshape(-1)
        if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(np.diff(grid) <= 0) or grid[0] < 0:
            raise InputError(f"`t_eval` must be a non-empty, strictly increasing array of finite times >= 0, "
                             f"got {t_eval!r}")
    source = SOURCES[rig]
    if not np.all(np.isfinite(system.rhs(0.0, y0))):  # DOP853 would take a NaN first step size and never end
        raise EngineError(f"{source}: the dynamics cannot be evaluated at the initial state (the wall force "
                          f"leaves the range of floating-point numbers): start nearer the wall")
    start = system.start = time.perf_counter()
    system.t_end = float(max(grid[-1], t_end))
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            sol = solve_ivp(system.rhs, (0.0, system.t_end), y0, method="DOP853", t_eval=grid,
                            rtol=rtol, atol=atol)
    except EngineError:
        raise
    except (RuntimeError, ValueError) as exc:
        raise EngineError(f"{source}: Pinocchio's dynamics failed: {exc}") from exc
    wall = time.perf_counter() - start
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        reached = float(sol.t[-1]) if len(sol.t) else 0.0
        raise EngineError(f"{source} (DOP853, rtol={rtol:g}) failed at t_bar={reached!r}: {sol.message}"
                          f"{system.describe()}")
    q = sol.y[:r.model.nq].T * th0
    v = sol.y[r.model.nq:].T * (th0 * w)
    y, tilt = _read_state(r, q, v)
    meta = {"method": "DOP853", "rtol": rtol, "atol": atol, "nfev": int(sol.nfev), "wall_s": wall, "rig": rig,
            "overflow_trials": system.overflows,
            "dynamics": "constraintDynamics (Baumgarte)" if r.constraints else "aba"}
    if r.constraints:
        meta["connect_residual_max"] = max(connect_residual(r, qi) for qi in q)
        meta["tank_tilt_max"] = float(np.max(np.abs(tilt)))
        meta["baumgarte"] = dict(BAUMGARTE)
    return Trajectory(t=sol.t, x=y[:, :2] / th0, v=y[:, 2:] / (th0 * w), source=source, params=P.to_dimensionless(),
                      physical=P, excitation=excitation, message=sol.message, meta=meta)
