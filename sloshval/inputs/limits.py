"""What one run may cost: refused before anything is allocated or integrated.

A run whose cost cannot be met is refused up front with one line naming the input that sets
the cost, instead of exhausting memory or running for days:

- output samples: t_end/dt_out + 1 <= ``MAX_SAMPLES``. A trajectory holds 5 doubles per sample
  (200 MB at the bound) and its CSV about 90 bytes per sample (450 MB).
- integration steps: any integrator must resolve the fastest motion of the run. Its angular
  rate (per unit t_bar) is at least the largest of: the forcing frequency, the linear
  frequencies (about max(1, nu)), and the wall's local frequency sqrt(beta (2n-1)) A^(n-1) at
  the amplitude A the run reaches at least (the initial |x1|, the static deflection
  (F/beta)^(1/(2n-1)) under the largest force F the excitation can exert, or, for a start with a
  velocity, the amplitude where the wall alone holds the initial energy of eq. 14). For an explicit
  adaptive integrator the damping's stiffness bounds the steps too: h c <= ``EXPLICIT_STABLE`` for
  the largest rate c of B^-1 2D(x) at that amplitude (``damping_rate``). At ``STEPS_PER_CYCLE``
  steps per cycle (RK4 and DOP853 need more than 10 for any accuracy), the estimate is a LOWER
  bound of the step count; above ``MAX_STEPS`` the run is refused (above ``MAX_PYTHON_STEPS`` for
  the engines that integrate in Python: a step of theirs costs 40 to 110 times one of MuJoCo's;
  above ``MAX_PINOCCHIO_STEPS`` for Pinocchio's, costlier still). A fixed
  MuJoCo timestep gives the step count exactly: t_end sqrt(l/g) / timestep. A sweep checks each
  of its points so before any runs.
- the wall force beta x1^(2n-1) must be a double at the initial state (|x1|^(2n-1) beta < 1e300).

Bounds of single values (the random excitation's ``count``) sit with the value's check.

Counts the user gives that set the size of a computation other than one run (``check_size``, the caps
below, each with its reason), refused before anything is computed:

- ``fit --starts`` at most ``MAX_FIT_STARTS``; ``[fit] max_iter`` at most ``MAX_FIT_ITER``; a fit as a
  whole at most ``MAX_FIT_STEPS`` integration steps (``MAX_FIT_PYTHON_STEPS`` on a Python engine),
  checked by ``sloshval.fit`` before it starts and while it runs.
- ``bench step``: ``--nroll`` at most ``MAX_BENCH_ROLLOUTS``, and nroll x nstep x repeats x variants at
  most ``MAX_STEPS`` (the same step budget as one run).
"""

from __future__ import annotations

import math
import numbers
import time

from sloshval.core.checks import show
from sloshval.core.errors import EngineError, InputError
from sloshval.inputs.excitation.analytic import Chirp, Harmonic, Pulse, Random, Sawtooth

__all__ = ["check_pace",
           "MAX_SAMPLES", "MAX_STEPS", "MAX_PYTHON_STEPS", "STEPS_PER_CYCLE", "MAX_FIT_STARTS", "MAX_FIT_ITER",
           "MAX_FIT_STEPS", "MAX_FIT_PYTHON_STEPS", "MAX_PINOCCHIO_STEPS",
           "MAX_BENCH_ROLLOUTS", "EXPLICIT_STABLE", "check_samples", "check_run_cost", "damping_rate", "check_size",
           "check_work", "excitation_bounds"]

MAX_SAMPLES = 5_000_000
#: 1e8 steps: about 10 minutes of MuJoCo's RK4 on the tree rig (5 us a step), hours of scipy
MAX_STEPS = 100_000_000
#: the step budget of the engines that integrate in Python with solve_ivp (scipy, scipy-eq14, pinocchio-tree,
#: pinocchio): a DOP853 step is 12 evaluations of the right-hand side, measured 18, 26, 33 and 46 us each
#: (200 t_bar of the paper's free impact), so 2e6 steps are 7 to 18 minutes, the order of MuJoCo's MAX_STEPS
MAX_PYTHON_STEPS = 2_000_000
#: the Pinocchio engines' step budgets, the same 10 minutes at their own cost per step: 12 evaluations of about
#: 60 us (tree, ABA) and 190 us (parallelogram: constrained dynamics and its dense solve), measured on the loaded
#: 2-core machine (road-tanker.toml at t_end = 5e4 on pinocchio-tree, 5.3e5 steps estimated, ran past 2 minutes)
MAX_PINOCCHIO_STEPS = {"pinocchio-tree": 800_000, "pinocchio": 250_000}
STEPS_PER_CYCLE = 20
#: fit starts: each is a whole Levenberg-Marquardt fit on the growing windows; the README example takes 77 s for
#: 2 starts at 3 values of n (about 13 s a fit), so 1000 starts are some 4 hours: more is a typo, not a plan
MAX_FIT_STARTS = 1000
#: Levenberg-Marquardt iterations per fit (each one integration per fitted parameter and one more); the fits
#: of the coverage cases converge in under 40 (the default): 1000 leaves room and bounds a fit that stalls
MAX_FIT_ITER = 1000
#: integration steps of a fit as a whole (``sloshval.fit``: every engine run it makes): ten runs' budget, some
#: 80 minutes of MuJoCo's RK4 on one thread; the README's fit examples spend 5.8e5 (mujoco-tree, 218 runs) and
#: 2.8e5 (scipy, 217 runs) estimated steps
MAX_FIT_STEPS = 10 * MAX_STEPS
#: the same for a fit on an engine that integrates in Python (ten of its runs' budget, estimated steps)
MAX_FIT_PYTHON_STEPS = 10 * MAX_PYTHON_STEPS
#: rollouts in one `bench step` batch: each is compiled into its own model (15 kB of buffers, measured for the
#: parallelogram rig) and the batch is timed as one call on 1 or 2 threads; 4096 are 60 MB and hundreds of
#: rollouts per thread, far past where the time per step stops changing with the batch size
MAX_BENCH_ROLLOUTS = 4096
#: the real stability interval of DOP853, h c <= 6.39 for y' = -c y (computed from its tableau); RK45's and
#: RK23's are shorter, so the steps an explicit method needs against a damping rate c are at least c t_end / 6.39
EXPLICIT_STABLE = 6.39
_HUGE = 1e300


def check_samples(t_end: float, dt_out: float, where: str = "") -> int:
    """The number of output samples, refused above MAX_SAMPLES (``where`` prefixes the field names)."""
    count = math.floor(t_end / dt_out + 1e-9) + 1
    if count > MAX_SAMPLES:
        raise InputError(f"{where}t_end / dt_out = {show(t_end)} / {show(dt_out)} asks for {count:.3g} output samples; "
                         f"at most {MAX_SAMPLES:.3g} are allowed (raise dt_out or shorten t_end)",
                         f"{where}dt_out", dt_out)
    return count


def check_size(field: str, value, cap: int, minimum: int = 1, why: str = "") -> int:
    """An integer the user gives that sets the size of a computation: an integer in [minimum, cap], else one
    InputError naming ``field`` (``why`` says what the cap bounds)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{field} must be an integer in [{minimum}, {cap}], got {show(value)}", field, value)
    if not minimum <= int(value) <= cap:
        reason = f" ({why})" if why else ""
        shown = str(int(value)) if abs(int(value)) < 10**15 else f"{float(value):.3g}"
        raise InputError(f"{field} must be an integer in [{minimum}, {cap}]{reason}, got {shown}", field, value)
    return int(value)


def check_work(steps: float, fields: str, cap: float = MAX_STEPS) -> float:
    """Refuse a computation of ``steps`` integration steps above ``cap``; ``fields`` names what sets it."""
    if steps > cap:
        raise InputError(f"{fields} asks for {steps:.3g} integration steps; at most {cap:.3g} are allowed "
                         f"(about 10 minutes at 5 us a step)", fields.split()[0], None)
    return steps


def excitation_bounds(excitation) -> tuple[float, float, str]:
    """(largest |force|, largest angular frequency, what sets the frequency) of an excitation, as far as
    its kind tells (a user function or a recorded table reports what its parameters allow)."""
    force, omega, what = 0.0, 0.0, ""
    if excitation is None:
        return force, omega, what
    for term in excitation.terms():
        f = w = 0.0
        if isinstance(term, Harmonic):
            f, w = abs(term.amplitude), term.omega
        elif isinstance(term, Chirp):
            f, w = abs(term.amplitude), max(term.omega_start, term.omega_end)
        elif isinstance(term, Random):
            f, w = term.rms * math.sqrt(2.0 * term.count), term.omega_max
        elif isinstance(term, Sawtooth):
            f, w = abs(term.p0), 0.5 * math.pi / term.a
        elif isinstance(term, Pulse):
            f, w = abs(term.amplitude), 2.0 * math.pi / term.duration
        force += f
        if w > omega:
            omega, what = w, term.describe()
    return force, omega, what


def _log10_energy(dim, x0, v0) -> float:
    """log10 of the initial energy of eq. (14)'s conservative part, E = x'^T B x'/2 + x^T K x/2 +
    beta x1^(2n)/(2n) (eq. 15's B and K), in logarithms (a velocity of 1e200 has no square)."""
    lam, mu, nu, beta, n = dim.lam, dim.mu, dim.nu, dim.beta, dim.n
    x1, x2 = (float(x0[0]), float(x0[1])) if x0 is not None else (0.0, 0.0)
    v1, v2 = (float(v0[0]), float(v0[1])) if v0 is not None else (0.0, 0.0)
    size = max(abs(x1), abs(x2), abs(v1), abs(v2))
    if size == 0.0:
        return -math.inf
    a1, a2, w1, w2 = x1 / size, x2 / size, v1 / size, v2 / size  # B and K are positive definite: q > 0
    q = 0.5 * (lam * w1 * w1 + 2.0 * w1 * w2 + w2 * w2 / (lam * mu) + lam * a1 * a1 + nu * nu * a2 * a2 / (lam * mu))
    terms = [math.log10(q) + 2.0 * math.log10(size)] if q > 0.0 else []
    if x1 != 0.0 and beta > 0.0:
        terms.append(math.log10(beta / (2 * n)) + 2 * n * math.log10(abs(x1)))
    if not terms:
        return -math.inf
    top = max(terms)
    return top + math.log10(sum(10.0 ** (t - top) for t in terms))


def check_run_cost(dim, x0, t_end: float, excitation=None, engine: str = "", time_scale: float | None = None,
                   timestep: float | None = None, max_steps: float = MAX_STEPS, v0=None,
                   explicit: bool = False) -> float:
    """Refuse a run whose integration cannot finish (see the module docstring); returns the estimated steps.

    ``dim``: DimensionlessParams; ``x0``, ``v0``: (x1, x2), (x1', x2') or None; ``excitation``: bound or None;
    ``time_scale`` sqrt(g/l) and ``timestep`` [s] for a MuJoCo run at a fixed step; ``max_steps``: the
    engine's budget of estimated steps (``MAX_PYTHON_STEPS`` for the engines that integrate in Python);
    ``explicit``: an adaptive explicit integrator (DOP853, RK45, RK23), whose steps the damping's
    stability also bounds.
    """
    prefix = f"engine `{engine}`: " if engine else ""
    beta, n = dim.beta, dim.n
    x1 = abs(x0[0]) if x0 is not None else 0.0
    if x1 > 1.0 and beta > 0.0:
        log_force = math.log10(beta) + (2 * n - 1) * math.log10(x1)
        if log_force > math.log10(_HUGE):
            raise InputError(f"{prefix}the initial x1 = {show(x0[0])} puts the wall force beta x1^(2n-1) at "
                             f"1e{log_force:.0f} (n = {n}): beyond a double's range; |x1| must stay below "
                             f"{(_HUGE / beta) ** (1.0 / (2 * n - 1)):.4g}", "x0", list(x0))
    force, omega_f, what = excitation_bounds(excitation)
    amplitude, source = max(1.0, x1), "x0"
    if force > 0.0 and beta > 0.0 and (force / beta) ** (1.0 / (2 * n - 1)) > amplitude:
        amplitude, source = (force / beta) ** (1.0 / (2 * n - 1)), "excitation"
    moving = v0 is not None and any(float(v) != 0.0 for v in v0)
    if moving and beta > 0.0:
        # the amplitude at which the wall alone holds the initial energy: where a fast start is stopped
        log_amp = (math.log10(2 * n / beta) + _log10_energy(dim, x0, v0)) / (2 * n)
        if log_amp > math.log10(amplitude):
            amplitude, source = 10.0 ** min(log_amp, 300.0), "v0"
    log_wall = 0.5 * math.log10(max(beta * (2 * n - 1), 1e-300)) + (n - 1) * math.log10(amplitude)
    omega_wall = 10.0 ** min(log_wall, 300.0)
    why = {"x0": "", "excitation": f", the static deflection under the excitation of size {force:.3g}",
           "v0": f", where the wall holds the initial energy of v0 = {list(v0) if v0 is not None else None}"}[source]
    rates = {"the linear modes": max(1.0, dim.nu, 1.0 / math.sqrt(dim.lam)),
             f"the wall at amplitude |x1| ~ {amplitude:.3g} (n = {n}, beta = {beta:g}{why})": omega_wall}
    if omega_f > 0.0:
        rates[f"the forcing {what}"] = omega_f
    cause, rate = max(rates.items(), key=lambda kv: kv[1])
    steps = t_end * rate / (2.0 * math.pi) * STEPS_PER_CYCLE
    field = "excitation" if cause.startswith("the forcing") else (source if "wall" in cause else "t_end")
    if explicit:
        damp, damp_field = damping_rate(dim, amplitude)
        if t_end * damp / EXPLICIT_STABLE > steps:
            steps = t_end * damp / EXPLICIT_STABLE
            cause, rate, field = (f"the damping's stiffness: an explicit step h must keep h c <= {EXPLICIT_STABLE} "
                                  f"(DOP853's real stability bound) for the damping rate c = {damp:.3g} per unit "
                                  f"t_bar (delta1 = {dim.delta1:g}, p = {dim.p}, delta2 = {dim.delta2:g}, at "
                                  f"|x1| ~ {amplitude:.3g})"), damp, damp_field
    if timestep is not None and time_scale is not None:
        exact = t_end / time_scale / timestep
        if exact > MAX_STEPS:
            raise InputError(f"{prefix}t_end = {show(t_end)} at mujoco_timestep = {show(timestep)} s is "
                             f"{exact:.3g} steps; at most {MAX_STEPS:.3g} are allowed (shorten t_end or raise the "
                             f"timestep)", "mujoco_timestep", timestep)
    if steps > max_steps:
        python = (" for an engine that integrates in Python (some 10 minutes of it)"
                  if max_steps < MAX_STEPS else "")
        if cause.startswith("the damping"):
            raise InputError(f"{prefix}this run needs at least {steps:.3g} integration steps ({cause}, over t_end = "
                             f"{show(t_end)}); at most {max_steps:.3g} are allowed{python} (lower the damping, shorten "
                             f"t_end, or take an implicit method: scipy_method = \"Radau\")", field, None)
        raise InputError(f"{prefix}this run needs at least {steps:.3g} integration steps ({STEPS_PER_CYCLE} a cycle of "
                         f"{cause}, rate {rate:.3g} per unit t_bar, over t_end = {show(t_end)}); at most "
                         f"{max_steps:.3g} are allowed{python}", field, None)
    return steps


def damping_rate(dim, amplitude: float) -> tuple[float, str]:
    """(the largest decay rate of the damping per unit t_bar, the field that sets it): the eigenvalues of
    B^-1 2 D(x) of eq. (14) with D = diag(delta1 |x1|^(2p), delta2) at |x1| = ``amplitude`` (the damping of
    eq. 3 grows with the amplitude for p > 0). An explicit method's step must keep h c within its real
    stability interval."""
    lam, mu = dim.lam, dim.mu
    d1 = 2.0 * dim.delta1 * 10.0 ** min(2 * dim.p * math.log10(max(amplitude, 1e-300)), 300.0)
    d2 = 2.0 * dim.delta2
    det = lam / (lam * mu) - 1.0  # det B = 1/mu - 1
    if d1 == 0.0 and d2 == 0.0 or det <= 0.0:
        return 0.0, "params"
    # B^-1 2D = (1/det) [[b22 d1, -d2], [-d1, lam d2]] with b22 = 1/(lam mu)
    a, b, c, e = d1 / (lam * mu) / det, -d2 / det, -d1 / det, lam * d2 / det
    tr, dt = a + e, a * e - b * c
    disc = max(tr * tr / 4.0 - dt, 0.0)
    rate = tr / 2.0 + math.sqrt(disc)
    return rate, ("delta1" if d1 / (lam * mu) >= lam * d2 else "delta2")


def check_pace(calls: int, t: float, t_end: float, limit: float, started: float, source: str, what: str,
               advice: str) -> None:
    """Stop an adaptive integration that, at its pace so far (``calls`` evaluations to reach t_bar ``t`` of
    ``t_end``, begun at ``perf_counter`` time ``started``), would spend more than ``limit`` evaluations of
    ``what``: an EngineError naming ``source`` and saying what to change (``advice``)."""
    projected = calls * t_end / float(t) if t > 0.0 else math.inf
    if projected > limit or calls >= limit:
        elapsed = time.perf_counter() - started
        raise EngineError(f"{source}: at its pace so far (t_bar={float(t):.4g} of {t_end:g} after {calls} "
                          f"evaluations, {elapsed:.0f} s) the run would need about {projected:.2g} evaluations of "
                          f"{what}, more than the {limit:.3g} allowed (about an hour): {advice}")
