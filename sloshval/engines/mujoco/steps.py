"""How a MuJoCo run is stepped: the default timestep rules, the step plan and the step-doubling error estimate.

The default timestep follows the wall (``wall_timestep``: from n, beta and the amplitude the run
reaches, ``reach_amplitude``), at most what the rig's own linear dynamics allow
(``DEFAULT_TIMESTEP``); ``accuracy_timestep`` guesses the timestep for a given tolerance and
``step_plan`` lowers a timestep to an integer divisor of the output interval. Every run checks
its own error by step doubling (the first stretch, ``check_steps``, and a window around its
largest wall amplitude, ``LATE_WINDOW``) at the global order of the rig's error
(``error_order``): ``richardson`` turns the difference into the finer run's error and
``suggest_timestep`` gives a timestep that would meet the tolerance. Every rule takes the
integrator (``sloshval.core.options.MUJOCO_INTEGRATORS``, default RK4): its own order and its
own fitted timestep rule (``WALL_RULES``).
"""

from __future__ import annotations

import math

from sloshval.core.errors import InputError
from sloshval.core.options import check_integrator
from sloshval.engines.mujoco.model import check_rig
from sloshval.model.params import PhysicalParams

__all__ = ["DEFAULT_TIMESTEP", "DEFAULT_TOL", "ERROR_STRETCH", "ERROR_ORDER", "SEGMENT_STEPS", "LATE_WINDOW",
           "MAX_STEPS", "WALL_STEP_COEF", "WALL_RULE_ERROR", "MAX_STEP_GROWTH", "wall_beta", "reach_amplitude",
           "wall_timestep", "accuracy_timestep", "step_plan", "error_order", "check_steps", "richardson",
           "suggest_timestep", "rule_error", "FIRST_ORDER_STEP_COEF", "FIRST_ORDER_RULE_ERROR",
           "INTEGRATOR_ORDER", "WALL_RULES", "MJ_INTEGRATOR", "ASYMPTOTIC_MAX"]

#: MuJoCo's enum name of each integrator (``mujoco.mjtIntegrator``)
MJ_INTEGRATOR = {"RK4": "mjINT_RK4", "Euler": "mjINT_EULER", "implicitfast": "mjINT_IMPLICITFAST",
                 "implicit": "mjINT_IMPLICIT"}
#: Order of each integrator's global error in the timestep, on the tree rig (measured: see the
#: validation case ``integrator-orders``). Euler is semi-implicit Euler (first order); implicitfast
#: and implicit are first order too (one implicit Euler step in MuJoCo's damping only).
INTEGRATOR_ORDER = {"RK4": 4, "Euler": 1, "implicitfast": 1, "implicit": 1}

#: Largest default RK4 timestep [s] per rig: what the rig's own (linear) dynamics allow at the
#: stated accuracy. Measured on the paper's default set (n = 6, theta0 = 0.1, scale M = 2 kg,
#: L = 1 m), x1(0) = 1.1, t_bar = 0..60, against scipy DOP853 (rtol 1e-12) with the rig's
#: inertias: max state error in paper coordinates 1.0e-6 for the tree rig at 1 ms (RK4, order 4)
#: and 2.0e-6 for the parallelogram at 0.5 ms (its connect adds an error (1 - d) tc^2 with tc =
#: 2 timesteps: order 2 in the timestep). A steeper wall or a larger amplitude needs less: the
#: default is ``wall_timestep`` (at most this), see there.
DEFAULT_TIMESTEP = {"tree": 1e-3, "parallelogram": 5e-4}
#: Default tolerance on the run's own error estimate (max over the state in paper coordinates,
#: step doubling over the first stretch): a run whose estimate exceeds it warns.
DEFAULT_TOL = 1e-4
#: The first stretch [t_bar] of every run that is also integrated at twice the timestep (a
#: quarter of the run when that is shorter, at least LATE_WINDOW: at most 1/8 more steps).
ERROR_STRETCH = 10.0
#: Order of the global error in the timestep, per rig: RK4 on the tree rig; the parallelogram's
#: connect (solref time constant 2 timesteps) leaves an order-2 error (see DEFAULT_TIMESTEP).
ERROR_ORDER = {"tree": 4, "parallelogram": 2}
#: Steps per lockstep segment: every chain advances this many steps per ``mujoco.rollout`` call,
#: boundaries at fixed multiples of it in each chain's own step count (so a chain's result does
#: not depend on the others, nor on the thread count).
SEGMENT_STEPS = 4096
#: Length [t_bar] of the second step-doubling window, around a chain's largest wall amplitude
#: when that comes after the first stretch; its error counts ERROR_STRETCH / LATE_WINDOW times
#: (measured on a forced tree run over 20 t_bar: 1.3e-5 estimated for 7.4e-6 true at 0.94 ms,
#: 2.1e-4 for 1.4e-4 at 1.9 ms).
LATE_WINDOW = 1.0
#: No run plans more RK4 steps than this (a wall so steep, or a span so long, that it cannot finish).
MAX_STEPS = 2_000_000_000


#: c of ``wall_timestep``, and the largest error [state, paper coordinates] its rule gave in the
#: measurement that fixed it (tree rig, 60 t_bar from x1 = A at rest, against scipy rtol 1e-12):
#: the timestep for an error of 1e-6 at n = 6, 9, 12, 18, 24 (A = 1.1, beta = 1), at n = 12 with
#: A = 1.2 and with beta = 4 gives c = h_bar beta sqrt(2n - 1) A^(2n-2) = 0.036, 0.043, 0.050,
#: 0.041, 0.073, 0.052, 0.047: the smallest is taken.
WALL_STEP_COEF = 0.036
WALL_RULE_ERROR = 1.05e-6


def reach_amplitude(params, x0, v0) -> float:
    """The wall amplitude a free run from (x0, v0) reaches, from the wall's energy alone:
    beta A^(2n)/(2n) = beta |x1|^(2n)/(2n) + x1'^2/2 (unit inertia: the pendulum's share of the
    rig's inertia is below 1 for the paper's sets, so this errs high, towards a smaller step),
    at least 1 (the wall)."""
    n, beta = int(params.n), float(params.b / (params.L * params.m * params.g * params.theta0))
    x1, v1 = abs(float(x0[0])), abs(float(v0[0]))
    a = max(1.0, x1)
    if beta > 0 and v1 > 0:
        # (x1^(2n) + n v1^2 / beta)^(1/(2n)), in logs so that a large n does not overflow
        lx = 2 * n * math.log(x1) if x1 > 0 else -math.inf
        lv = math.log(n * v1 * v1 / beta)
        hi, lo = max(lx, lv), min(lx, lv)
        a = max(a, math.exp((hi + math.log1p(math.exp(lo - hi))) / (2 * n)))
    return a


#: Per integrator: (c of ``wall_timestep``, the largest error of its rule in the measurement that
#: fixed c, the largest default timestep [s] per rig). RK4: see WALL_STEP_COEF, WALL_RULE_ERROR and
#: DEFAULT_TIMESTEP. The first-order integrators: FIRST_ORDER_STEP_COEF, FIRST_ORDER_RULE_ERROR.
WALL_RULES: dict = {"RK4": (WALL_STEP_COEF, WALL_RULE_ERROR, DEFAULT_TIMESTEP)}

#: c of ``wall_timestep`` for Euler, implicitfast and implicit, and the error its rule was fitted to:
#: the same measurement as WALL_STEP_COEF's (tree rig, 60 t_bar from x1 = A at rest, max state error
#: against scipy DOP853 rtol 1e-12 with the rig's inertias), with Euler, for an error of 1e-3 (1e-6
#: would take steps of nanoseconds: a first-order error falls only as h). Euler at the RK4 rule's
#: form with c = 7.8e-4 gave, as c = h_bar beta sqrt(2n - 1) A^(2n-2) for 1e-3 (first order: the
#: error scales as h, measured at n = 6: 1.44e-3 at 29.4 us, 1.01e-4 at 2.05 us): n = 6, 9, 12 (A
#: 1.1, beta 1) 7.7e-4, 7.3e-4, 6.3e-4; n = 6, A = 1.2: 6.8e-5; n = 6, beta = 4: 4.3e-5. The form
#: fits first order poorly across beta and A (an 18-fold spread; across n at A = 1.1 it holds within
#: 20 %): the smallest, 4.3e-5, is taken, so the rule errs low, towards accuracy (its error at n =
#: 6, A = 1.1 is then about 6e-5). implicitfast and implicit give Euler's error on this rig to three
#: digits (integrator-implicitfast-vs-euler): one rule for the three. The largest step per rig is
#: RK4's (it binds only without a wall, beta = 0).
FIRST_ORDER_STEP_COEF = 4.3e-5
FIRST_ORDER_RULE_ERROR = 1e-3
WALL_RULES.update({name: (FIRST_ORDER_STEP_COEF, FIRST_ORDER_RULE_ERROR, DEFAULT_TIMESTEP)
                   for name in ("Euler", "implicitfast", "implicit")})


def wall_timestep(n: int, beta: float, amplitude: float, rig: str, time_scale: float,
                  integrator: str = "RK4") -> float:
    """The default timestep [s] for a wall of exponent n and coefficient beta met at amplitude A.

    h_bar = c / (beta sqrt(2n - 1) A^(2n - 2)) in t_bar, at most the rig's largest default step
    (what the rig's linear dynamics allow), c and that step per integrator (``WALL_RULES``). The
    form is the measured one (RK4): at fixed n the step that keeps the error at 1e-6 falls as
    A^(2n-2) and as 1/beta (the square of the wall's frequency sqrt(beta (2n-1)) A^(n-1), not the
    frequency), across n as sqrt(2n - 1); c (``WALL_STEP_COEF``) is the smallest of the measured
    values, so the rule's error stays at about 1e-6 (``WALL_RULE_ERROR``) over n = 6..24.
    """
    check_integrator("`integrator`", integrator)
    coef, _err, largest = WALL_RULES[integrator]
    base = largest[check_rig(rig)]
    if not beta > 0:
        return base
    a = max(1.0, float(amplitude))
    log_k = math.log(beta) + 0.5 * math.log(2 * n - 1) + (2 * n - 2) * math.log(a)
    h_bar = coef * math.exp(-min(log_k, 700.0))
    return min(base, h_bar / time_scale)


def rule_error(integrator: str = "RK4") -> float:
    """The error [state, paper coordinates] the integrator's default timestep rule was fitted to."""
    check_integrator("`integrator`", integrator)
    return WALL_RULES[integrator][1]


#: ``accuracy_timestep`` grows the wall rule's timestep by at most this factor: beyond it RK4 leaves
#: its asymptotic range on the rigs' own linear modes, and a step-doubling estimate misleads.
MAX_STEP_GROWTH = 8.0


def accuracy_timestep(physical: PhysicalParams, rig: str, tol: float, amplitude: float = 1.0,
                      integrator: str = "RK4") -> float:
    """A first guess [s] of the timestep whose error is ``tol`` (paper coordinates): the default
    (``wall_timestep`` at ``amplitude``, error about WALL_RULE_ERROR) times
    (tol / WALL_RULE_ERROR)^(1/order), the order of the rig's global error (``error_order``), the
    factor kept within [1/MAX_STEP_GROWTH, MAX_STEP_GROWTH]. A guess only: a caller that needs
    the accuracy checks it (step doubling), as ``sloshval sweep --tol`` does."""
    beta = wall_beta(physical)
    base = wall_timestep(physical.n, beta, amplitude, rig, physical.time_scale, integrator)
    grow = (float(tol) / rule_error(integrator)) ** (1.0 / error_order(rig, integrator))
    return base * min(MAX_STEP_GROWTH, max(1.0 / MAX_STEP_GROWTH, grow))


def step_plan(physical: PhysicalParams, dt_out: float, timestep: float | None, rig: str,
              amplitude: float = 1.0, integrator: str = "RK4") -> tuple[float, int]:
    """(timestep [s], steps per output sample): the timestep (default ``wall_timestep`` at
    ``amplitude``) lowered to an integer divisor of the physical output interval
    dt_out / sqrt(g/l), so that samples fall on steps (a given timestep too: samples between
    steps would give RK4 a spurious first-order error; the trajectory's meta states both)."""
    if timestep is None:
        beta = wall_beta(physical)
        timestep = wall_timestep(physical.n, beta, amplitude, rig, physical.time_scale, integrator)
    if isinstance(timestep, bool) or not (isinstance(timestep, (int, float)) and math.isfinite(timestep)
                                          and timestep > 0):
        raise InputError(f"`timestep` must be a finite number of seconds > 0, got {timestep!r}")
    interval = dt_out / physical.time_scale
    ratio = interval / timestep - 1e-9
    if not ratio < MAX_STEPS:
        raise InputError(f"`timestep` {timestep!r} s is too small for `dt_out` {dt_out!r}: more than {MAX_STEPS} "
                         f"steps per output sample")
    nsub = max(1, int(math.ceil(ratio)))
    return interval / nsub, nsub



def wall_beta(physical: PhysicalParams) -> float:
    """beta = b / (L m g theta0) (eq. 13): the wall's coefficient in paper coordinates."""
    return physical.b / (physical.L * physical.m * physical.g * physical.theta0)


def error_order(rig: str, integrator: str = "RK4") -> int:
    """The order of a rig's global error in the timestep: RK4's per rig (``ERROR_ORDER``; 4 for a rig
    it does not list, the wall-only run), else the integrator's own (``INTEGRATOR_ORDER``: 1), the
    lower of the two (the parallelogram's connect gives 2 with RK4, 1 with a first-order integrator).
    Measured, 10 t_bar from x1 = 1.1 against scipy with the rig's inertias, slope over three steps:
    parallelogram, Euler at 0.47, 0.24, 0.12 ms: 2.02e-3, 1.00e-3, 5.01e-4, order 1.005 (the tree
    rig's errors to three digits: the connect's order-2 error is far below Euler's); RK4 at 0.94,
    0.47, 0.24 ms: order 1.92."""
    check_integrator("`integrator`", integrator)
    if integrator == "RK4":
        return ERROR_ORDER.get(rig, 4)
    return min(INTEGRATOR_ORDER[integrator], ERROR_ORDER.get(rig, 4))


def check_steps(h_bar: float, span: float, nsteps: int) -> int:
    """Steps of a run's first stretch that step doubling checks (even): ``ERROR_STRETCH`` t_bar, a
    quarter of a shorter run (``span`` t_bar) but at least ``LATE_WINDOW``, at most the run's
    ``nsteps``; ``h_bar``: the timestep in t_bar."""
    stretch = min(ERROR_STRETCH, max(LATE_WINDOW, 0.25 * span))  # the check costs at most 1/8 of a run
    steps = min(nsteps, int(math.ceil(stretch / h_bar)))
    return steps - steps % 2


def richardson(diff: float, order: int) -> float:
    """The error of the finer of two runs at h and 2h whose states differ by ``diff``, for a
    global error of this order in the timestep."""
    return diff / (2.0 ** order - 1.0)


#: above this estimate (a state error of a tenth of the wall clearance) a run is taken to be
#: outside the asymptotic range of its step doubling, whose estimate then understates the step
#: needed. Measured on the tree rig with RK4 from rest at x1 = 1.3 (n = 6) and x1 = 1.2 (n = 12),
#: and at v1 = 5 (n = 24), 20 t_bar: estimates 1.5e-3 and 3.3e-2 (n = 6 at 2 and 4 ms) give a
#: Richardson step that meets 1e-4 (3.0e-5 and 1.7e-5 there), while the wall rule asks 4.6 and
#: 4.2 times less; an estimate of 0.69 (n = 24 at 2 ms) gives one that misses it 24-fold (2.4e-3).
#: The bound is on the safe side: n = 12 at 2 ms estimates 0.65, and its Richardson step would
#: have met 1e-4 (2.6e-5) where the rule, which applies there, asks 5.8 times less
ASYMPTOTIC_MAX = 0.1


def suggest_timestep(physical: PhysicalParams, rig: str, timestep: float, tol: float, estimate: float,
                     order: int, amplitude: float, integrator: str = "RK4") -> float:
    """The timestep [s] that would meet ``tol`` after a run at ``timestep`` estimated ``estimate``:
    Richardson's step (0.8 (tol / estimate)^(1/order) times the timestep). Above
    ``ASYMPTOTIC_MAX`` the estimate is not in the asymptotic range and understates the step
    needed: then the wall rule at the amplitude reached caps it. ``rig``: "wall" (the wall-only
    run) and "table" (the shake table) follow the tree rig's rule."""
    step = timestep * 0.8 * (tol / estimate) ** (1.0 / order)
    if estimate <= ASYMPTOTIC_MAX:
        return step
    rule = wall_timestep(physical.n, wall_beta(physical), amplitude, "tree" if rig in ("wall", "table") else rig,
                         physical.time_scale, integrator)
    rule *= min(1.0, (tol / rule_error(integrator)) ** (1.0 / order))
    return min(step, rule)
