"""The liquid in the tank's frame (PyClaw) coupled to the tank's motion: on the rods or on a shake table.

The liquid (depth h(x, t), discharge q = h u with u relative to the tank, 0 <= x <= a, walls at 0 and
a) obeys the nonlinear shallow-water equations in the tank's frame::

    h_t + q_x = 0
    q_t + (q^2/h + g_e h^2/2)_x = h (F_x - a_x)          g_e = g - F_y + a_y

with (a_x, a_y) the tank's acceleration and (F_x, F_y) the excitation field per unit mass. The tank
stays level (the paper's parallelogram of rods, Fig. 2), so its frame only translates.

One step of length dt is split (``coupling = "strang"``)::

    S(dt/2)  K(J_pred)  H(dt)  K(J - J_pred)  S(dt/2)          ("godunov": the same without the first S,
                                                              S(dt) at the end)

* H: PyClaw's ClawSolver1D step of the homogeneous equations with reflecting walls (``BC.wall``),
  its Riemann solver and limiter, at g_e of the step's midpoint. The scheme is conservative, so the
  change of the liquid's momentum in H is exactly -dt times the solver's own momentum fluxes through
  the two walls: J = -rho W sum(dq) dx is the impulse the walls took from the liquid, the liquid's
  impulse on the tank.
* K: the tank takes J (on the rods: phi' += L cos(phi) J / I, I = (M_e + m_liq sin^2 phi) L^2) and the
  liquid's relative velocity is shifted by minus the tank's velocity change, so its inertial
  velocity is untouched. Half the impulse, J_pred, predicted from the last step's force, is given before H
  and the rest after it: a kick given only after H lets the walls move at the old velocity through the
  step and adds J^2/2 M_e of energy every step (measured: +20 % in 60 s of free decay). Over the two kicks
  and H the generalized momentum of tank plus liquid is conserved exactly.
* S: the rest, as an ODE: the rods' equation of the tank with the liquid's weight on its bottom,

      (M_e + m_liq sin^2 phi) L^2 phi'' = -c phi' - k phi + M g L sin(phi) + M_e L F_x cos(phi)
                                          - M L F_y sin(phi) - m_liq L^2 phi'^2 sin(phi) cos(phi)

  (M = M_e + m_liq; one explicit midpoint step, second order as the splitting), while every liquid
  column's inertial velocity changes by the field alone: u += int F_x dt - (change of the tank's x
  velocity). On a shake table the tank's motion is prescribed, X(t): S only shifts u by -(change of X').

The liquid's mass, the tank's parameters M_e, L, k, c, g and the tank's size are all the dynamics
knows: no pendulum quantity enters here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sloshval.core.errors import EngineError, InputError

__all__ = ["Rods", "ShakeTable", "LiquidTank", "integrate", "Samples"]


@dataclass(frozen=True)
class Rods:
    """The paper's rig carrying the tank (SI): the dry mass M_empty on rods of length L with spring k,
    damping c, gravity g. ``field(t)`` -> (F_x, F_y) [m/s^2] the uniform excitation field (or None)."""

    M_empty: float
    L: float
    k: float
    c: float
    g: float
    field: object = None


@dataclass(frozen=True)
class ShakeTable:
    """The tank's horizontal displacement X(t) [m] prescribed: ``position(t)`` -> X, and its velocity ``rate(t)``
    (a scenario's: ``sloshval.inputs.shake_table.TableMotion.velocity``) or, without one, the fourth-order central
    difference of ``position`` with step ``h`` [s]."""

    position: object
    rate: object = None
    h: float = 1e-5

    def velocity(self, t: float) -> float:
        if self.rate is not None:
            return self.rate(t)
        X, h = self.position, self.h
        return (8.0 * (X(t + h) - X(t - h)) - (X(t + 2 * h) - X(t - 2 * h))) / (12.0 * h)


def import_pyclaw():
    """(clawpack.pyclaw, clawpack.riemann). PyClaw's package import calls ``logging.config.fileConfig`` on its own
    log.config, which opens ``pyclaw.log`` in the current folder and a syslog socket and sets the root logger's
    handlers: a user's folder and logging are not PyClaw's. The call is skipped for that one import (PyClaw's
    loggers then stay unconfigured; its messages go nowhere below WARNING)."""
    import logging.config  # noqa: PLC0415  (only for the guard)

    real = logging.config.fileConfig
    logging.config.fileConfig = lambda *args, **kwargs: None
    try:
        from clawpack import pyclaw, riemann  # noqa: PLC0415  (defers Clawpack: only this engine loads it)
    finally:
        logging.config.fileConfig = real
    return pyclaw, riemann


class LiquidTank:
    """PyClaw's 1-D shallow-water solver on the tank's length, reflecting walls at both ends."""

    def __init__(self, length: float, width: float, depth: float, density: float, cells: int, riemann: str,
                 limiter: str, g: float):
        pyclaw, rp = import_pyclaw()
        from sloshval.inputs.liquid import RIEMANN_SOLVERS  # noqa: PLC0415  (a light table, kept beside its use)

        limiters = {"mc": pyclaw.limiters.tvd.MC, "vanleer": pyclaw.limiters.tvd.vanleer,
                    "superbee": pyclaw.limiters.tvd.superbee, "minmod": pyclaw.limiters.tvd.minmod, "none": 0}
        kernel = getattr(rp, RIEMANN_SOLVERS[riemann])
        solver = pyclaw.ClawSolver1D(kernel)
        solver.kernel_language = "Fortran"
        solver.num_eqn = 2
        solver.num_waves = 2
        solver.limiters = limiters[limiter]
        solver.bc_lower[0] = pyclaw.BC.wall
        solver.bc_upper[0] = pyclaw.BC.wall
        solver.order = 2
        solver.dt_variable = True
        solver.cfl_max = 1.0
        solver.cfl_desired = 0.9
        x = pyclaw.Dimension(0.0, length, cells, name="x")
        domain = pyclaw.Domain(x)
        state = pyclaw.State(domain, 2)
        state.problem_data["grav"] = g
        state.q[0, :] = depth
        state.q[1, :] = 0.0
        self.solution = pyclaw.Solution(state, domain)
        solver.setup(self.solution)
        self.solver = solver
        self.state = state
        self.rp = kernel
        self.length, self.width, self.depth, self.density = length, width, depth, density
        self.cells = cells
        self.dx = length / cells
        self.x = np.asarray(state.grid.x.centers, dtype=float).copy()
        self.xi = self.x - 0.5 * length  # from the tank's centre
        self.rhoW = density * width
        self.m_liquid = density * width * depth * length
        self.g = g
        self.dry_depth = 1e-3 * depth  #: a column this shallow counts as a dry bed

    def max_speed(self, g: float) -> float:
        h, hu = self.state.q[0], self.state.q[1]
        return float(np.max(np.abs(hu) / h + np.sqrt(g * h)))

    def hyperbolic(self, dt: float, g: float) -> tuple[float, float]:
        """One PyClaw step of the homogeneous equations at gravity ``g``; returns (impulse J [N s] the liquid gave
        the tank through the walls, the step's Courant number)."""
        self.rp.cparam.grav = g
        solver = self.solver
        solver.dt = dt
        solver.cfl.set_global_max(0.0)
        before = float(self.state.q[1].sum())
        solver.step_hyperbolic(self.solution)
        after = float(self.state.q[1].sum())
        return -self.rhoW * self.dx * (after - before), solver.cfl.get_cached_max()


#: the samples every run records at each output time (SI); ``probes`` adds one column per probe
SAMPLE_FIELDS = ("t", "phi", "phi_dot", "X", "X_dot", "force", "force_peak", "force_mean", "eta_left", "eta_right",
                 "x_cm", "v_cm", "mass", "momentum", "energy", "input_work", "rod_dissipation", "g_eff")


@dataclass
class Samples:
    """What ``integrate`` recorded at each output time (arrays, SI), the free surface h per cell, and counts."""

    columns: dict
    surface: np.ndarray  #: (samples, cells) depth h [m]
    velocity: np.ndarray  #: (samples, cells) u [m/s] relative to the tank
    probes: np.ndarray  #: (samples, probes) elevation [m]
    steps: int
    max_cfl: float


def _check_state(tank: LiquidTank, t: float, height: float) -> None:
    """Refuse a roof impact, a dry bed or a non-finite state (two reductions per step; the diagnosis only on
    failure)."""
    h = tank.state.q[0]
    lo, hi = h.min(), h.max()
    if lo > tank.dry_depth and hi < height:
        return
    if not np.all(np.isfinite(tank.state.q)):
        raise EngineError(f"shallow-water: the liquid's state is not finite at t = {t:.6g} s: the run diverged")
    if hi >= height:
        top = int(np.argmax(h))
        raise EngineError(f"shallow-water: the liquid reaches the tank's roof at t = {t:.6g} s, "
                          f"x = {tank.x[top]:.4g} m from the left wall (depth {hi:.4g} m >= height {height:g} m): a "
                          "roof impact is outside shallow-water theory")
    low = int(np.argmin(h))
    raise EngineError(f"shallow-water: the bed runs dry at t = {t:.6g} s, x = {tank.x[low]:.4g} m from the left "
                      f"wall (depth {lo:.3g} m, still depth {tank.depth:g} m): the Riemann solvers used here "
                      "are not run on dry states")


def integrate(tank: LiquidTank, mounting, t_out: np.ndarray, *, phi0: float = 0.0, phi_dot0: float = 0.0,
              cfl: float = 0.9, coupling: str = "strang", height: float = math.inf, probes=(),
              max_steps: int | None = None) -> Samples:
    """Advance tank and liquid from t = 0 and record at the times ``t_out`` [s] (t_out[0] = 0).

    ``mounting`` is ``Rods`` or ``ShakeTable``. A step's dt is the last one's scaled to the Courant number
    ``cfl`` (the first from max(|u| + sqrt(g_e h))), shortened to land on the next output time; a step whose
    Courant number exceeds 1 is taken again shorter. The velocity shifts of S and K commute with each other, so
    they are gathered and applied once, before the next H. Raises EngineError on a roof impact, a dry bed, a
    non-finite state or when ``max_steps`` would be exceeded."""
    rods = isinstance(mounting, Rods)
    if not rods and not isinstance(mounting, ShakeTable):
        raise InputError(f"`mounting` must be Rods or ShakeTable, got {type(mounting).__name__}")
    if coupling not in ("strang", "godunov"):
        raise InputError(f"`coupling` must be 'strang' or 'godunov', got {coupling!r}")
    m_liq = tank.m_liquid
    probes = np.asarray(probes, dtype=float)
    n = t_out.size
    cols = {name: np.empty(n) for name in SAMPLE_FIELDS}
    surface = np.empty((n, tank.cells))
    velocity = np.empty((n, tank.cells))
    probe_out = np.empty((n, probes.size))
    state = tank.state  # PyClaw rebinds state.q to the new interior after each step: read it there each time
    strang = coupling == "strang"
    g = tank.g

    if rods:
        M_e, L, k, c = mounting.M_empty, mounting.L, mounting.k, mounting.c
        M = M_e + m_liq
        field = mounting.field
        keep_energy = field is not None or c != 0.0

        def F(t):
            return (0.0, 0.0) if field is None else field(t)

        def accel(phi, w, fx, fy):
            s_, co = math.sin(phi), math.cos(phi)
            rhs = (-c * w - k * phi + M * g * L * s_ + M_e * L * fx * co - M * L * fy * s_
                   - m_liq * L * L * w * w * s_ * co)
            return rhs / ((M_e + m_liq * s_ * s_) * L * L)

        def g_eff(t, phi, w):
            fx, fy = F(t)
            a = accel(phi, w, fx, fy)
            return g - fy - L * (a * math.sin(phi) + w * w * math.cos(phi))
    else:
        X = mounting.position
        keep_energy = False

    # t, phi, phi', the velocity shift still to apply, input work, rod dissipation
    st = [0.0, float(phi0), float(phi_dot0), 0.0, 0.0, 0.0]

    def tank_velocity() -> float:
        return L * math.cos(st[1]) * st[2] if rods else mounting.velocity(st[0])

    def source(tau: float) -> None:
        """S(tau): the tank's ODE over tau (explicit midpoint, second order as the splitting) and the liquid's
        velocity shift."""
        t0 = st[0]
        if rods:
            phi, w = st[1], st[2]
            v0 = L * math.cos(phi) * w
            h2 = 0.5 * tau
            fx0, fy0 = F(t0)
            fxm, fym = F(t0 + h2)
            a0 = accel(phi, w, fx0, fy0)
            pm, wm = phi + h2 * w, w + h2 * a0
            am = accel(pm, wm, fxm, fym)
            phi1, w1 = phi + tau * wm, w + tau * am
            v1 = L * math.cos(phi1) * w1
            if keep_energy:  # the rods' damping loss and the field's power on tank and liquid (midpoint rule)
                vm, vym = L * math.cos(pm) * wm, -L * math.sin(pm) * wm
                p_liq = float(state.q[1].sum()) * tank.rhoW * tank.dx / m_liq + st[3]
                st[5] += tau * c * wm * wm
                st[4] += tau * (M * (fxm * vm + fym * vym) + m_liq * p_liq * fxm)
            st[1], st[2] = phi1, w1
            st[3] += tau * fxm - (v1 - v0)
        else:
            st[3] -= mounting.velocity(t0 + tau) - mounting.velocity(t0)
        st[0] = t0 + tau

    def kick(J: float) -> None:
        if rods and J != 0.0:
            phi = st[1]
            s_, co = math.sin(phi), math.cos(phi)
            dw = L * co * J / ((M_e + m_liq * s_ * s_) * L * L)
            st[2] += dw
            st[3] -= L * co * dw

    def flush() -> None:
        if st[3] != 0.0:
            q = state.q
            q[1] += q[0] * st[3]
            st[3] = 0.0

    rdx = tank.rhoW * tank.dx
    pot0 = 0.5 * g * tank.depth**2 * tank.cells

    def record(i: int, force: float, peak: float, mean: float) -> None:
        flush()
        t = st[0]
        h, hu = state.q[0], state.q[1]
        u = hu / h
        sum_h = float(h.sum())
        p = rdx * float(hu.sum())
        pot_liq = rdx * (0.5 * g * float(np.dot(h, h)) - pot0)
        cols["t"][i] = t
        if rods:
            phi, w = st[1], st[2]
            vx, vy = L * math.cos(phi) * w, -L * math.sin(phi) * w
            cols["phi"][i], cols["phi_dot"][i] = phi, w
            cols["X"][i], cols["X_dot"][i] = L * math.sin(phi), vx
            cols["g_eff"][i] = g_eff(t, phi, w)
            # the liquid's kinetic energy in the inertial frame: sum h (u + vx)^2 / 2, plus its rigid vertical motion
            kin_liq = 0.5 * rdx * (float(np.dot(hu, u)) + 2.0 * vx * float(hu.sum()) + vx * vx * sum_h) \
                + 0.5 * m_liq * vy * vy
            cols["energy"][i] = (0.5 * M_e * L * L * w * w + kin_liq + 0.5 * k * phi * phi
                                 + M * g * L * (math.cos(phi) - 1.0) + pot_liq)
        else:
            cols["phi"][i] = cols["phi_dot"][i] = 0.0
            cols["X"][i], cols["X_dot"][i] = X(t), tank_velocity()
            cols["g_eff"][i] = g
            cols["energy"][i] = 0.5 * rdx * float(np.dot(hu, u)) + pot_liq
        cols["force"][i] = force
        cols["force_peak"][i] = peak
        cols["force_mean"][i] = mean
        cols["eta_left"][i] = 1.5 * h[0] - 0.5 * h[1] - tank.depth
        cols["eta_right"][i] = 1.5 * h[-1] - 0.5 * h[-2] - tank.depth
        cols["x_cm"][i] = float(np.dot(h, tank.xi)) / sum_h
        cols["mass"][i] = rdx * sum_h
        cols["momentum"][i] = p
        cols["v_cm"][i] = p / m_liq
        cols["input_work"][i] = st[4]
        cols["rod_dissipation"][i] = st[5]
        surface[i] = h
        velocity[i] = u
        if probes.size:
            probe_out[i] = np.interp(probes, tank.x, h) - tank.depth

    record(0, 0.0, 0.0, 0.0)
    steps = 0
    max_cfl = 0.0
    last_force = 0.0
    ge0 = g_eff(0.0, st[1], st[2]) if rods else g
    dt_next = cfl * tank.dx / tank.max_speed(ge0)
    budget = math.inf if max_steps is None else max_steps
    for i in range(1, n):
        target = float(t_out[i])
        peak = 0.0
        impulse = 0.0
        t_prev = st[0]
        while st[0] < target - 1e-12 * max(1.0, target):
            if steps >= budget:
                raise EngineError(f"shallow-water: the step budget of {max_steps} steps is spent at t = "
                                  f"{st[0]:.6g} s of {float(t_out[-1]):.6g} s")
            dt = min(dt_next, target - st[0])
            saved = (state.q.copy(), list(st))
            for _attempt in range(4):
                if strang:
                    source(0.5 * dt)
                    t_mid = st[0]
                else:
                    t_mid = st[0] + 0.5 * dt
                ge = g_eff(t_mid, st[1], st[2]) if rods else g
                if not ge > 0:
                    raise EngineError(f"shallow-water: the effective gravity g - F_y + a_y is {ge:.4g} m/s^2 <= 0 "
                                      f"at t = {t_mid:.6g} s: the liquid leaves the bottom")
                J_pred = 0.5 * last_force * dt  # half the walls' impulse, predicted from the last step's force
                kick(J_pred)
                flush()
                J, courant = tank.hyperbolic(dt, ge)
                if courant <= 1.0:
                    break
                # the waves outran the step: take it again, shorter, from the step's start
                state.q[:] = saved[0]
                st[:] = saved[1]
                dt *= 0.9 / courant
            else:
                raise EngineError(f"shallow-water: no step meets the Courant limit at t = {st[0]:.6g} s")
            kick(J - J_pred)
            source(0.5 * dt if strang else dt)
            steps += 1
            if courant > max_cfl:
                max_cfl = courant
            last_force = J / dt
            impulse += J
            if abs(last_force) > abs(peak):
                peak = last_force
            dt_next = dt * cfl / courant if courant > 0 else dt
            _check_state(tank, st[0], height)
        st[0] = target  # land exactly on the sample (the loop stopped within 1e-12 of it)
        record(i, last_force, peak, impulse / (target - t_prev))
    return Samples(columns=cols, surface=surface, velocity=velocity, probes=probe_out, steps=steps, max_cfl=max_cfl)
