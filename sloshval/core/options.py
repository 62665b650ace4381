"""Engine names and engine options: one frozen value, checked once where it is made.

``RunOptions`` holds every engine option a scenario's ``[run]`` table or a call of
``sloshval.simulate(..., **options)`` may set; each engine reads the fields it knows and
ignores the others (so one scenario can run several engines)::

    RunOptions(scipy_rtol=1e-12, mujoco_timestep=2e-4)

This module imports nothing heavy: the scenario parser and the command line use it without
loading scipy or MuJoCo.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from sloshval.core.checks import choice, did_you_mean, positive, refuse_unknown, show
from sloshval.core.errors import InputError

__all__ = ["ENGINE_NAMES", "check_engine_name", "check_rtol", "MAX_RTOL", "RunOptions", "SCIPY_METHODS", "INERTIAS",
           "MUJOCO_INTEGRATORS", "check_integrator", "RUN_OPTION_DOCS"]

#: every engine ``sloshval.simulate`` runs (the registry is ``sloshval.engines.registry.ENGINES``)
ENGINE_NAMES = ("scipy", "scipy-eq14", "mujoco", "mujoco-tree", "pinocchio", "pinocchio-tree", "sttt", "shallow-water")
#: the ``solve_ivp`` methods of the scipy engines (Radau, BDF and LSODA get the analytic Jacobian)
SCIPY_METHODS = ("DOP853", "Radau", "RK45", "LSODA", "BDF")
#: MuJoCo's integrators the MuJoCo engines run (``mjtIntegrator``: mjINT_RK4, mjINT_EULER, ...). Euler is
#: MuJoCo's own default (semi-implicit: velocities first, then positions); implicitfast and implicit take
#: the derivatives of MuJoCo's own joint damping (and actuators) only, never of the wall force the
#: passive stage injects, so the wall stays explicit in every one of them.
MUJOCO_INTEGRATORS = ("RK4", "Euler", "implicitfast", "implicit")
#: the inertias the scipy full model is given: the paper's limit or those of a MuJoCo rig
INERTIAS = ("paper", "parallelogram", "tree")
#: the loosest relative tolerance accepted (scipy's own default): looser settings give no trajectory worth
#: the name. Measured on the paper's set, n = 6, from x1 = 1.2 over 50 t_bar, DOP853 with atol 1e-6 against
#: rtol 1e-12: max |x error| 0.69 at rtol 1e-3, 0.051 at 1e-4, 5.2e-3 at 1e-6.
MAX_RTOL = 1e-3

RUN_OPTION_DOCS = {
    "mujoco_timestep": "MuJoCo timestep [s] (default: chosen from the wall law by the MuJoCo engine); lowered to "
                       "the nearest integer divisor of the output interval (a given one too: samples off steps give "
                       "RK4 a spurious first-order error); the meta states both",
    "mujoco_integrator": f"MuJoCo integrator: {', '.join(MUJOCO_INTEGRATORS)} (default RK4; the timestep rule and "
                         f"the step-doubling check follow its order)",
    "scipy_method": f"solve_ivp method of the scipy engines: {', '.join(SCIPY_METHODS)}",
    "scipy_rtol": f"relative tolerance of the scipy engines, in (0, {MAX_RTOL:g}]",
    "scipy_atol": "absolute tolerance of the scipy engines (paper coordinates), > 0",
    "pinocchio_rtol": f"relative tolerance of the Pinocchio engines' DOP853, in (0, {MAX_RTOL:g}]",
    "pinocchio_atol": "absolute tolerance of the Pinocchio engines' DOP853 (joint angles / theta0, rates / (theta0 "
                      "sqrt(g/l))), > 0",
    "scipy_inertia": '"paper" (massless rods, point bob), or "parallelogram"/"tree": the small inertias of that '
                     "MuJoCo rig, for a tight comparison",
}


def check_rtol(name: str, value) -> float:
    """A relative tolerance in (0, MAX_RTOL]."""
    rtol = positive(name, value)
    if rtol > MAX_RTOL:
        raise InputError(f"{name} must lie in (0, {MAX_RTOL:g}] (looser steps do not follow the wall), got {rtol!r}")
    return rtol


def check_integrator(name: str, value) -> str:
    """One of MUJOCO_INTEGRATORS (spelled as MuJoCo spells them)."""
    if not isinstance(value, str) or value not in MUJOCO_INTEGRATORS:
        folded = [name for name in MUJOCO_INTEGRATORS if name.lower() == str(value).lower()]
        hint = f"; did you mean {folded[0]!r}?" if folded else did_you_mean(value, MUJOCO_INTEGRATORS, value=True,
                                                                             cutoff=0.5)
        raise InputError(f"{name} must be one of {', '.join(MUJOCO_INTEGRATORS)}, got {show(value)}{hint}", name, value)
    return value


def check_engine_name(name) -> str:
    if not isinstance(name, str) or name not in ENGINE_NAMES:
        hint = did_you_mean(name, ENGINE_NAMES, value=True, cutoff=0.5)
        raise InputError(f"unknown engine {name!r}{hint} (known: {', '.join(ENGINE_NAMES)})", "engine", name)
    return name


@dataclass(frozen=True)
class RunOptions:
    """Engine options (the ``[run]`` keys beside t_end, dt_out and engines)."""

    mujoco_timestep: float | None = None
    mujoco_integrator: str = "RK4"
    scipy_method: str = "DOP853"
    scipy_rtol: float = 1e-11
    scipy_atol: float = 1e-12
    scipy_inertia: str = "paper"
    pinocchio_rtol: float = 1e-11
    pinocchio_atol: float = 1e-12

    def __post_init__(self):
        s = object.__setattr__
        if self.mujoco_timestep is not None:
            s(self, "mujoco_timestep", positive("`mujoco_timestep`", self.mujoco_timestep, " (seconds)"))
        check_integrator("`mujoco_integrator`", self.mujoco_integrator)
        choice("`scipy_method`", self.scipy_method, SCIPY_METHODS)
        s(self, "scipy_rtol", check_rtol("`scipy_rtol`", self.scipy_rtol))
        s(self, "scipy_atol", positive("`scipy_atol`", self.scipy_atol))
        choice("`scipy_inertia`", self.scipy_inertia, INERTIAS)
        s(self, "pinocchio_rtol", check_rtol("`pinocchio_rtol`", self.pinocchio_rtol))
        s(self, "pinocchio_atol", positive("`pinocchio_atol`", self.pinocchio_atol))

    @classmethod
    def from_mapping(cls, options, where: str = "options") -> RunOptions:
        """From a dict of option names; an unknown name is refused with the allowed ones."""
        if isinstance(options, cls):
            return options
        names = [f.name for f in dataclasses.fields(cls)]
        refuse_unknown(where, options, names, what="option")
        try:
            return cls(**options)
        except ValueError as exc:
            raise InputError(f"{where}: {exc}") from None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)
