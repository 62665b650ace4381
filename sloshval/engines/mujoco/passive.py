"""The wall force, the localised damping and the excitation field in MuJoCo's passive stage.

Two paths add the same generalized forces to ``qfrc_passive``:

* the Python callback (``mujoco.set_mjcb_passive``): it calls ``sloshval.model.wall.WallLaw``,
  the law written once. The callback is process-global, so ``python_passive()`` installs it
  only for the duration of a ``with`` block, restores the previous one on exit (also on
  error), acts only on models that declare the wall force in ``<custom>`` and carry no native
  plugin, and lets exceptions propagate (MuJoCo re-raises them from ``mj_step``);
* the native engine plugin ``sloshval.wall`` (``native/sloshval_wall.c``, built by the
  project's install as the extension module ``sloshval.engines.mujoco._native``): the same law restated in
  C, held to ``WallLaw`` at machine precision by a test; it runs in ``mujoco.rollout`` and
  ``mujoco.batch`` threads without the GIL and in MuJoCo's viewer.

Forces, for the wall angle theta = sum_j c_j q_j declared by the model (``sloshval_theta``):
Q_j = -c_j [F_i(theta) + F_d(theta, dtheta)] (eqs. 2-3 enter eq. 8 on the left), plus the
excitation field M_total J_subtreecom(world)^T a(t) with a = (F_x, 0, F_y) in MuJoCo's
world frame (x lateral, z up), evaluated at each RK4 stage's time ``d.time``: 4th order
(case ``mujoco-forced-rk4-order``).

Excitation on the native path: the plugin evaluates every built-in kind (none, harmonic,
sawtooth, chirp, pulse, random as its seeded cosines, table as its rows, and sums of them)
from a program of numbers that ``native_config`` writes from the excitation's public fields,
with the very operations of each kind's scalar ``force`` (tests hold native and Python
trajectories equal to the last bit). Only a user's ``python`` function needs the Python
callback; the engine then runs that job on one thread and says so in ``meta["passive"]``.
"""

from __future__ import annotations

import contextlib
import math
import threading

import mujoco
import numpy as np

from sloshval.core.errors import InputError
from sloshval.engines.mujoco.model import wall_declaration
from sloshval.engines.mujoco.native import PLUGIN_NAME, native_available, native_status
from sloshval.inputs.excitation.analytic import Chirp, Harmonic, Pulse, Random, Sawtooth
from sloshval.inputs.excitation.base import NoExcitation, Sum, physical_force
from sloshval.inputs.excitation.table import Table
from sloshval.model.params import PhysicalParams
from sloshval.model.wall import WallLaw

__all__ = ["PLUGIN_NAME", "PythonPassive", "python_passive", "native_available", "native_status",
           "native_config", "excitation_program", "model_has_native"]


# ---------------------------------------------------------------- the Python callback
class _Job:
    """Everything the callback needs for one model: joints, law, excitation, scales."""

    __slots__ = ("qadr", "dadr", "coefs", "law", "excitation", "physical", "mtotal", "jacp")

    def __init__(self, m, excitation=None, physical: PhysicalParams | None = None):
        decl = wall_declaration(m)
        self.qadr = decl.qpos_adr
        self.dadr = decl.dof_adr
        self.coefs = decl.coefs
        self.law = WallLaw(b=decl.b, n=decl.n, theta0=decl.theta0, d=decl.d, p=decl.p)
        self.excitation = excitation
        self.physical = physical
        self.mtotal = float(m.body_subtreemass[0])
        self.jacp = np.zeros((3, m.nv))
        if excitation is not None and physical is None:
            raise InputError("an excitation needs the rig's PhysicalParams (for g, l and theta0)")

    def apply(self, m, d) -> None:
        qpos, qvel, qfrc = d.qpos, d.qvel, d.qfrc_passive
        theta = 0.0
        dtheta = 0.0
        for c, qa, da in zip(self.coefs, self.qadr, self.dadr):
            theta += c * float(qpos[qa])
            dtheta += c * float(qvel[da])
        force = self.law.force(theta) + self.law.damping(theta, dtheta)
        for c, da in zip(self.coefs, self.dadr):
            qfrc[da] -= c * force
        if self.excitation is not None:
            fx, fy = physical_force(self.excitation, self.physical, d.time)
            if fx != 0.0 or fy != 0.0:
                mujoco.mj_jacSubtreeCom(m, d, self.jacp, 0)
                qfrc += self.mtotal * (self.jacp[0] * fx + self.jacp[2] * fy)


def model_has_native(m) -> bool:
    """Whether a compiled model carries an instance of the native plugin (named `sloshval_wall`)."""
    return m.nplugin > 0 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PLUGIN, "sloshval_wall") >= 0


class PythonPassive:
    """The process-global passive callback, dispatching on the model it is called with.

    Models registered with ``add`` get their own excitation; any other model that declares the
    wall force gets the wall force alone; models without the declaration, or with the native
    plugin (which already adds the forces), are left alone.
    """

    def __init__(self):
        self._jobs: dict[int, _Job] = {}
        self._seen: dict[int, _Job | None] = {}
        self._lock = threading.Lock()
        self.calls = 0

    def add(self, m, excitation=None, physical: PhysicalParams | None = None) -> None:
        if wall_declaration(m) is None:
            raise InputError("the model declares no wall force (custom numeric `sloshval_wall`)")
        if model_has_native(m):
            raise InputError("the model carries the native plugin: the Python callback would add its forces twice")
        self._jobs[m._address] = _Job(m, excitation, physical)

    def _job(self, m):
        job = self._jobs.get(m._address)
        if job is not None:
            return job
        with self._lock:
            if m._address not in self._seen:
                decl = wall_declaration(m)
                self._seen[m._address] = None if decl is None or model_has_native(m) else _Job(m)
            return self._seen[m._address]

    def __call__(self, m, d) -> None:
        self.calls += 1
        job = self._job(m)
        if job is not None:
            job.apply(m, d)


@contextlib.contextmanager
def python_passive(models=(), excitations=None, physicals=None):
    """Install the Python passive callback for the duration of the block.

    ``models``: compiled models to register with their excitations/physical parameters
    (sequences of the same length, or None). Yields the ``PythonPassive`` object. The previous
    callback (None or a native function) is restored on exit, also when the block raises.
    """
    cb = PythonPassive()
    models = list(models)
    excitations = list(excitations) if excitations is not None else [None] * len(models)
    physicals = list(physicals) if physicals is not None else [None] * len(models)
    for m, e, p in zip(models, excitations, physicals):
        cb.add(m, e, p)
    previous = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(cb)
    try:
        yield cb
    finally:
        mujoco.set_mjcb_passive(previous)


# ---------------------------------------------------------------- the native plugin
_KIND_CODES = {"none": 0, "harmonic": 1, "sawtooth": 2, "chirp": 3, "pulse": 4, "random": 5, "table": 6}


def _term_program(term) -> list | None:
    """[kind, axis, npar, params...] for one profile, from its public fields; None if the plugin
    has no formula for it (a user's Python function, or a class it does not know)."""
    kind = type(term)
    if kind is NoExcitation:
        return [0, 0, 0]
    axis = 1 if getattr(term, "axis", "x") == "y" else 0
    if kind is Harmonic:
        par = [term.amplitude, term.omega, term.phase]
    elif kind is Sawtooth:
        par = [term.p0, term.a]
    elif kind is Chirp:
        par = [term.amplitude, term.omega_start, term.omega_end, term.duration, term.t_start, term.phase]
    elif kind is Pulse:
        par = [term.amplitude, term.duration, term.t_start, 1.0 if term.form == "lane-change" else 0.0, term.gap]
    elif kind is Random:
        # the amplitude of each cosine, computed as Random computes it
        amp = term.rms * math.sqrt(2.0 / term.count)
        par = [amp, float(term.count), *np.asarray(term.omegas, float).tolist(),
               *np.asarray(term.phases, float).tolist()]
    elif kind is Table:
        if not term.is_bound:
            return None
        t, fx, fy = (np.asarray(v, dtype=float) for v in term.data)
        if term.units == "physical":
            l, g, theta0 = term.bound_to  # the conversion Table applies on binding, operation for operation
            t, fx, fy = t * math.sqrt(g / l), fx / (g * theta0), fy / g
        par = [float(t.size), *t.tolist(), *fx.tolist(), *fy.tolist()]
        axis = 0
    else:
        return None
    return [_KIND_CODES[kind.kind], axis, len(par), *[float(v) for v in par]]


def excitation_program(excitation) -> list | None:
    """The plugin's excitation program (``native/sloshval_wall.c``) for an excitation, or None
    when some term has no native formula (then the job runs on the Python callback)."""
    if excitation is None:
        return [0.0, 0.0]
    if isinstance(excitation, Sum):
        terms, is_sum = excitation.terms(), 1
    else:
        terms, is_sum = (excitation,), 0
    program = [float(is_sum), float(len(terms))]
    for term in terms:
        code = _term_program(term)
        if code is None:
            return None
        program.extend(float(v) for v in code)
    return program


def native_config(physical: PhysicalParams, excitation=None) -> dict | None:
    """The plugin's configuration for this rig and excitation, or None if it cannot evaluate it.

    Text entries (the time and force scales, written with ``repr``: exact) become the plugin's
    config; ``excitation`` is the program ``build_spec`` stores as the custom numeric
    ``sloshval_excitation``. Every built-in kind but ``python`` is evaluated by the plugin,
    bit for bit as the excitation's own ``force`` (test).
    """
    program = excitation_program(excitation)
    if program is None:
        return None
    return {"plugin": PLUGIN_NAME, "tscale": repr(float(physical.time_scale)),
            "fx_scale": repr(float(physical.g * physical.theta0)), "fy_scale": repr(float(physical.g)),
            "excitation": program}
