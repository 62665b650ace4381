"""The liquid in the tank's frame (PyClaw) coupled to the tank's motion: on the rods or on a shake table.

The liquid (depth h(x, t), discharge q = h u with u relative to the tank, 0 <= x <= a, walls at 0 and
a) obeys the nonlinear shallow-water equations in the tank's frame::

    h_t + q_x = 0
    q_t + (q^2/h + g_e h^2/2)_x = h (F_x - a_x)          g_e = g - F_y + a_y

with (a_x, a_y) the tank's acceleration and (F_x, F_y) the excitation field per unit mass. The tank
stays level (the paper's parallelogram of rods, Fig. 2), so its frame only translates.

One step of length dt is split (``coupling = "strang"``)::

    S(dt/2)  H(dt)  K  S(dt/2)          ("godunov": H(dt) K S(dt))

* H: PyClaw's ClawSolver1D step of the homogeneous equations with reflecting walls (``BC.wall``),
  its Riemann solver and limiter, at g_e of the step's midpoint. The scheme is conservative, so the
  change of the liquid's momentum in H is exactly -dt times the solver's own momentum fluxes through
  the two walls: J = -rho W sum(dq) dx is the impulse the walls took from the liquid, the liquid's
  impulse on the tank.
* K: the tank takes J (on the rods: phi' += L cos(phi) J / I, I = (M_e + m_liq sin^2 phi) L^2) and the
  liquid's relative velocity is shifted by minus the tank's velocity change, so its inertial
  velocity is untouched. Over H K the generalized momentum of tank plus liquid is conserved exactly.
* S: the rest, as an ODE: the rods' equation of the tank with the liquid's weight on its bottom,

      (M_e + m_liq sin^2 phi) L^2 phi'' = -c phi' - k phi + M g L sin(phi) + M_e L F_x cos(phi)
                                          - M L F_y sin(phi) - m_liq L^2 phi'^2 sin(phi) cos(phi)

  (M = M_e + m_liq; one RK4 step), while every liquid column's inertial velocity changes by the field
  alone: u += int F_x dt - (change of the tank's x velocity). On a shake table the tank's motion is
  prescribed, X(t): S only shifts u by -(change of X').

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
    """The tank's horizontal displacement X(t) [m] prescribed: ``position(t)`` -> X. Its velocity is the
    fourth-order central difference with step ``h`` [s]."""

    position: object
    h: float = 1e-5

    def velocity(self, t: float) -> float:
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

    @property
    def q(self) -> np.ndarray:
        return self.state.q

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
        q = self.state.q
        before = float(np.sum(q[1]))
        solver.step_hyperbolic(self.solution)
        after = float(np.sum(self.state.q[1]))
        return -self.rhoW * self.dx * (after - before), solver.cfl.get_cached_max()

    def shift(self, du: float) -> None:
        """Add ``du`` [m/s] to every column's relative velocity (the frame's velocity changed by -du)."""
        q = self.state.q
        q[1] += q[0] * du

    # --------------------------------------------------------------- diagnostics (SI)
    def mass(self) -> float:
        return self.rhoW * self.dx * float(np.sum(self.state.q[0]))

    def momentum(self) -> float:
        """rho W int h u dx [kg m/s], relative to the tank."""
        return self.rhoW * self.dx * float(np.sum(self.state.q[1]))

    def centre(self) -> float:
        """The liquid's centre of mass from the tank's centre [m]."""
        h = self.state.q[0]
        return float(np.dot(h, self.xi) / np.sum(h))

    def wall_elevations(self) -> tuple[float, float]:
        """Free-surface elevation above the still level at x = 0 and x = a, linearly extrapolated from the two
        cells beside each wall [m]."""
        h = self.state.q[0]
        return 1.5 * h[0] - 0.5 * h[1] - self.depth, 1.5 * h[-1] - 0.5 * h[-2] - self.depth

    def elevation_at(self, positions) -> np.ndarray:
        h = self.state.q[0]
        return np.interp(np.asarray(positions, dtype=float), self.x, h) - self.depth

    def energy_relative(self, g: float) -> float:
        """Kinetic energy relative to the tank plus the potential energy of the columns above the still level [J]."""
        h, hu = self.state.q[0], self.state.q[1]
        return self.rhoW * self.dx * float(np.sum(0.5 * hu * hu / h + 0.5 * g * (h * h - self.depth**2)))


#: the samples every run records at each output time (SI); ``probes`` adds one column per probe
SAMPLE_FIELDS = ("t", "phi", "phi_dot", "X", "X_dot", "force", "force_peak", "eta_left", "eta_right", "x_cm",
                 "v_cm", "mass", "momentum", "energy", "input_work", "rod_dissipation", "g_eff")


@dataclass
class Samples:
    """What ``integrate`` recorded at each output time (arrays, SI), the free surface h per cell, and counts."""

    columns: dict
    surface: np.ndarray  #: (samples, cells) depth h [m]
    velocity: np.ndarray  #: (samples, cells) u [m/s] relative to the tank
    probes: np.ndarray  #: (samples, probes) elevation [m]
    steps: int
    max_cfl: float


def _refuse_state(tank: LiquidTank, t: float, height: float) -> None:
    h = tank.state.q[0]
    if not np.all(np.isfinite(tank.state.q)):
        raise EngineError(f"shallow-water: the liquid's state is not finite at t = {t:.6g} s: the run diverged")
    top = int(np.argmax(h))
    if h[top] >= height:
        raise EngineError(f"shallow-water: the liquid reaches the tank's roof at t = {t:.6g} s, "
                          f"x = {tank.x[top]:.4g} m "
                          f"from the left wall (depth {h[top]:.4g} m >= height {height:g} m): a roof impact is outside "
                          "shallow-water theory")
    low = int(np.argmin(h))
    if h[low] <= 1e-3 * tank.depth:
        raise EngineError(f"shallow-water: the bed runs dry at t = {t:.6g} s, x = {tank.x[low]:.4g} m from the left "
                          f"wall (depth {h[low]:.3g} m, still depth {tank.depth:g} m): the Riemann solvers used here "
                          "are not run on dry states")


def integrate(tank: LiquidTank, mounting, t_out: np.ndarray, *, phi0: float = 0.0, phi_dot0: float = 0.0,
              cfl: float = 0.9, coupling: str = "strang", height: float = math.inf, probes=(),
              max_steps: int | None = None) -> Samples:
    """Advance tank and liquid from t = 0 and record at the times ``t_out`` [s] (t_out[0] = 0).

    ``mounting`` is ``Rods`` or ``ShakeTable``. Each step's dt = cfl dx / max(|u| + sqrt(g_e h)), shortened
    to land on the next output time. Raises EngineError on a roof impact, a dry bed, a non-finite state
    or when ``max_steps`` would be exceeded."""
    rods = isinstance(mounting, Rods)
    if not rods and not isinstance(mounting, ShakeTable):
        raise InputError(f"`mounting` must be Rods or ShakeTable, got {type(mounting).__name__}")
    m_liq = tank.m_liquid
    probes = np.asarray(probes, dtype=float)
    n = t_out.size
    cols = {name: np.empty(n) for name in SAMPLE_FIELDS}
    surface = np.empty((n, tank.cells))
    velocity = np.empty((n, tank.cells))
    probe_out = np.empty((n, probes.size))

    if rods:
        M_e, L, k, c, g = mounting.M_empty, mounting.L, mounting.k, mounting.c, mounting.g
        M = M_e + m_liq
        field = mounting.field

        def F(t):
            return (0.0, 0.0) if field is None else field(t)

        def accel(t, phi, w):
            fx, fy = F(t)
            s, co = math.sin(phi), math.cos(phi)
            rhs = (-c * w - k * phi + M * g * L * s + M_e * L * fx * co - M * L * fy * s
                   - m_liq * L * L * w * w * s * co)
            return rhs / ((M_e + m_liq * s * s) * L * L)

        def g_eff(t, phi, w):
            a = accel(t, phi, w)
            ay = -L * (a * math.sin(phi) + w * w * math.cos(phi))
            return g - F(t)[1] + ay
    else:
        X = mounting.position

    state = {"t": 0.0, "phi": float(phi0), "w": float(phi_dot0), "work": 0.0, "diss": 0.0}

    def tank_velocity() -> float:
        if rods:
            return mounting.L * math.cos(state["phi"]) * state["w"]
        return mounting.velocity(state["t"])

    def source(tau: float) -> None:
        """S(tau): the tank's ODE over tau and the liquid's velocity shift."""
        t0 = state["t"]
        if rods:
            phi, w = state["phi"], state["w"]
            v0 = L * math.cos(phi) * w
            h2 = 0.5 * tau
            k1p, k1w = w, accel(t0, phi, w)
            k2p, k2w = w + h2 * k1w, accel(t0 + h2, phi + h2 * k1p, w + h2 * k1w)
            k3p, k3w = w + h2 * k2w, accel(t0 + h2, phi + h2 * k2p, w + h2 * k2w)
            k4p, k4w = w + tau * k3w, accel(t0 + tau, phi + tau * k3p, w + tau * k3w)
            phi1 = phi + tau / 6.0 * (k1p + 2 * k2p + 2 * k3p + k4p)
            w1 = w + tau / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w)
            v1 = L * math.cos(phi1) * w1
            fx0, fy0 = F(t0)
            fxm, fym = F(t0 + h2)
            fx1, fy1 = F(t0 + tau)
            impulse_x = tau / 6.0 * (fx0 + 4 * fxm + fx1)  # Simpson, on the RK4 stage times
            # energy bookkeeping (trapezoid): rod damping and the field's power on tank and liquid
            p0 = tank.momentum() / m_liq  # the liquid's mean relative velocity
            vy0, vy1 = -L * math.sin(phi) * w, -L * math.sin(phi1) * w1
            state["diss"] += 0.5 * tau * c * (w * w + w1 * w1)
            state["work"] += 0.5 * tau * (M * (fx0 * v0 + fy0 * vy0 + fx1 * v1 + fy1 * vy1) + m_liq * p0 * (fx0 + fx1))
            state["phi"], state["w"] = phi1, w1
            tank.shift(impulse_x - (v1 - v0))
        else:
            v0 = mounting.velocity(t0)
            v1 = mounting.velocity(t0 + tau)
            tank.shift(-(v1 - v0))
        state["t"] = t0 + tau

    def kick(J: float) -> None:
        if rods and J != 0.0:
            phi = state["phi"]
            s, co = math.sin(phi), math.cos(phi)
            dw = L * co * J / ((M_e + m_liq * s * s) * L * L)
            state["w"] += dw
            tank.shift(-L * co * dw)

    def current_g() -> float:
        if rods:
            return g_eff(state["t"], state["phi"], state["w"])
        return tank_g

    tank_g = tank.g  # the shake table moves horizontally only: the liquid feels g alone
    peak = 0.0
    last_force = 0.0

    def record(i: int) -> None:
        t = state["t"]
        cols["t"][i] = t
        if rods:
            cols["phi"][i], cols["phi_dot"][i] = state["phi"], state["w"]
            cols["X"][i] = mounting.L * math.sin(state["phi"])
            cols["X_dot"][i] = tank_velocity()
        else:
            cols["phi"][i] = cols["phi_dot"][i] = 0.0
            cols["X"][i], cols["X_dot"][i] = X(t), tank_velocity()
        ge = current_g()
        cols["g_eff"][i] = ge
        cols["force"][i] = last_force
        cols["force_peak"][i] = peak
        cols["eta_left"][i], cols["eta_right"][i] = tank.wall_elevations()
        cols["x_cm"][i] = tank.centre()
        cols["mass"][i] = tank.mass()
        p = tank.momentum()
        cols["momentum"][i] = p
        cols["v_cm"][i] = p / m_liq
        if rods:
            phi, w = state["phi"], state["w"]
            vx, vy = L * math.cos(phi) * w, -L * math.sin(phi) * w
            h, hu = tank.state.q[0], tank.state.q[1]
            kin_liq = 0.5 * tank.rhoW * tank.dx * float(np.sum((hu + h * vx) ** 2 / h)) + 0.5 * m_liq * vy * vy
            pot_liq = tank.rhoW * tank.dx * float(np.sum(0.5 * g * (h * h - tank.depth**2)))
            cols["energy"][i] = (0.5 * M_e * L * L * w * w + kin_liq + 0.5 * k * phi * phi
                                 + M * g * L * (math.cos(phi) - 1.0) + pot_liq)
        else:
            cols["energy"][i] = tank.energy_relative(tank_g)
        cols["input_work"][i] = state["work"]
        cols["rod_dissipation"][i] = state["diss"]
        surface[i] = tank.state.q[0]
        velocity[i] = tank.state.q[1] / tank.state.q[0]
        if probes.size:
            probe_out[i] = tank.elevation_at(probes)

    record(0)
    steps = 0
    max_cfl = 0.0
    strang = coupling == "strang"
    for i in range(1, n):
        target = float(t_out[i])
        peak = 0.0
        while state["t"] < target - 1e-12 * max(1.0, target):
            ge = current_g()
            if not ge > 0:
                raise EngineError(f"shallow-water: the effective gravity g - F_y + a_y is {ge:.4g} m/s^2 <= 0 at "
                                  f"t = {state['t']:.6g} s: the liquid leaves the bottom")
            dt = cfl * tank.dx / tank.max_speed(ge)
            dt = min(dt, target - state["t"])
            if max_steps is not None and steps >= max_steps:
                raise EngineError(f"shallow-water: the step budget of {max_steps} steps is spent at t = "
                                  f"{state['t']:.6g} s of {float(t_out[-1]):.6g} s")
            backup = (tank.state.q.copy(), dict(state))
            for _attempt in range(4):
                if strang:
                    source(0.5 * dt)
                    t_mid = state["t"]
                else:
                    t_mid = state["t"] + 0.5 * dt
                if rods:
                    ge_mid = g_eff(t_mid, state["phi"], state["w"])
                else:
                    ge_mid = tank_g
                J_pred = 0.5 * last_force * dt  # half the impulse the walls will give, from the last step's force
                kick(J_pred)
                J, courant = tank.hyperbolic(dt, ge_mid)
                if courant <= 1.0:
                    break
                tank.state.q[:] = backup[0]  # the wave speeds outran the estimate: redo the step shorter
                state.clear()
                state.update(backup[1])
                dt *= 0.8 / courant
            else:
                raise EngineError(f"shallow-water: no step meets the Courant limit at t = {state['t']:.6g} s")
            kick(J - J_pred)
            source(0.5 * dt if strang else dt)
            steps += 1
            max_cfl = max(max_cfl, courant)
            last_force = J / dt
            peak = last_force if abs(last_force) > abs(peak) else peak
            _refuse_state(tank, state["t"], height)
        state["t"] = target  # land exactly on the sample (the loop stopped within 1e-12 of it)
        record(i)
    return Samples(columns=cols, surface=surface, velocity=velocity, probes=probe_out, steps=steps, max_cfl=max_cfl)
