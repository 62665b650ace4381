"""Fig. 12 with damping: MuJoCo steady states under the lateral saw-tooth, swept up then down in
Omega0, against the damped exact forced orbits of eq. (14).

Set-up. The Fig. 12 rig (beta 1, lam 0.5, mu 0.5, nu 0.5, n 6) and forcing p0 = 0.07, with
light linear damping delta1 = delta2 = 0.01 and damping exponent p = 0 (2 delta1 x1' and
2 delta2 x2' act everywhere), theta0 = 0.02. The slowest transient is the in-phase mode's,
damped only through its share of delta: the damped orbits' largest Floquet modulus is
|m| = 0.990 per forcing period (about 4.1 t_bar), a decay rate of 2.5e-3 per t_bar. Omega0 fixes
the forcing f_x = p0 tau(t_bar/a), a = sqrt(2)/Omega0 (period 4a, drive
frequency pi Omega0/(2 sqrt 2)); the sweep crosses the out-of-phase linear resonance at
Omega0 = 2 sqrt(2) omega2/pi = 1.36.

Each MuJoCo run (tree rig, RK4 at the default 1 ms) lasts a whole number of forcing periods,
at least ``HORIZON`` = 1400 t_bar (|m|^k = exp(-3.5) = 0.03 of the step's start mismatch
left), so that its final state sits at
forcing phase 0 and starts the next frequency in phase; the first run starts on the damped
exact orbit of the first frequency. The steady amplitude is max |x1|, max |x2| over the last
forcing period, sampled 200 times a period; the exact orbit (general periodic shooting
y(4a) = y(0), Newton from MuJoCo's final state) is sampled on the same phase grid, so both
peaks carry the same sampling bias. The error is the largest amplitude difference over the
sweep, relative to the exact pendulum amplitude at that Omega0.

At this forcing the damped response stays near-linear (|x1| < 0.15, where the wall force
beta x1^11 is below 1e-9 of the linear spring), so the up and the down sweep find the same
steady state (no jump): the case reports both directions and the difference between them.
"""

from __future__ import annotations

import math

import numpy as np

from sloshval.core.errors import EngineError
from sloshval.inputs.excitation.analytic import Sawtooth
from sloshval.model.params import DimensionlessParams
from sloshval.theory.orbits.forced import forced_orbit
from sloshval.validation.cases import Case, Check, Measurement, mujoco_simulate, register

FIG12_DAMPED = DimensionlessParams(beta=1.0, lam=0.5, mu=0.5, nu=0.5, n=6, p=0, delta1=0.01, delta2=0.01,
                                   theta0=0.02)
P0 = 0.07
OMEGAS = (1.28, 1.32, 1.36, 1.40, 1.44)  #: the up sweep; the down sweep runs back through them
OMEGAS_QUICK = (1.32, 1.36)
HORIZON = 1400.0  #: t_bar per frequency: 0.990^(1400/4.1) = 0.03 of the transient left
SAMPLES = 200  #: output samples per forcing period
NEWTON_TOL = 1e-9  #: shooting rtol 1e-11 times the conditioning of Phi - I, ~1/(delta T) ~ 30 near resonance


def _exact(W, guess):
    o = forced_orbit(FIG12_DAMPED, "lateral", P0, W, guess=np.asarray(guess, dtype=float), tol=NEWTON_TOL,
                     max_iter=20)
    T = o.period
    tr = o.trajectory(T, T / SAMPLES)
    return o, np.max(np.abs(tr.x), axis=0)


def _run(quick: bool) -> Measurement:
    simulate_mujoco, why = mujoco_simulate()
    if simulate_mujoco is None:
        return Measurement(skipped=why)
    up = OMEGAS_QUICK if quick else OMEGAS
    sweep = [(W, "up") for W in up] + [(W, "down") for W in up[-2::-1]]
    # the first run starts on the damped orbit (Newton from rest: near-linear there)
    first, _ = _exact(up[0], np.zeros(4))
    y = np.concatenate([first.x0, first.v0])
    rows, errs, exact_peaks = [], [], {}
    for W, direction in sweep:
        a = math.sqrt(2.0) / W
        T = 4.0 * a
        periods = math.ceil(HORIZON / T)
        tr = simulate_mujoco(FIG12_DAMPED, tuple(y[:2]), tuple(y[2:]), periods * T, dt_out=T / SAMPLES,
                             excitation=Sawtooth(axis="x", p0=P0, a=a), rig="tree")
        if tr.t.size != periods * SAMPLES + 1:
            raise EngineError(f"MuJoCo sweep at Omega0={W!r}: {tr.t.size} samples, expected {periods * SAMPLES + 1}")
        y = tr.state[-1].copy()
        last = np.max(np.abs(tr.x[-SAMPLES - 1:]), axis=0)
        before = np.max(np.abs(tr.x[-2 * SAMPLES - 1:-SAMPLES]), axis=0)
        try:
            orbit, peak = _exact(W, y)
        except EngineError as exc:  # the comparison could not be made: a failed case, not a skipped one
            raise EngineError(f"no damped exact orbit at Omega0={W!r} from the MuJoCo state: {exc}") from exc
        exact_peaks[W] = peak
        err = float(np.max(np.abs(last - peak)) / peak[0])
        errs.append(err)
        rows.append({"Omega0": W, "direction": direction, "periods": periods, "t_bar": periods * T,
                     "mujoco_peak": last.tolist(), "exact_peak": peak.tolist(), "rel_error": err,
                     "drift_last_period": float(np.max(np.abs(last - before)) / peak[0]),
                     "state_error_phase0": float(np.max(np.abs(y - np.concatenate([orbit.x0, orbit.v0]))) / peak[0]),
                     "transient_left": float(orbit.floquet.max_modulus ** periods),
                     "exact_stable": orbit.stable, "exact_max_modulus": orbit.floquet.max_modulus,
                     "timestep": tr.meta.get("timestep"), "passive": tr.meta.get("passive")})
    by = {(r["Omega0"], r["direction"]): r for r in rows}
    hysteresis = max((abs(by[(W, "up")]["mujoco_peak"][0] - by[(W, "down")]["mujoco_peak"][0])
                      / by[(W, "up")]["exact_peak"][0] for W in up[:-1]), default=0.0)
    err = max(errs)
    Ws = np.array(up, dtype=float)
    curves = {
        "exact |x1|": (Ws, np.array([exact_peaks[W][0] for W in up])),
        "mujoco up |x1|": (Ws, np.array([by[(W, "up")]["mujoco_peak"][0] for W in up])),
        "mujoco down |x1|": (Ws[:-1], np.array([by[(W, "down")]["mujoco_peak"][0] for W in up[:-1]])),
    }
    same = Check("up/down difference of the MuJoCo |x1| (relative to the exact amplitude)", hysteresis, 2e-3,
                 "near-linear response (|x1| < 0.15, no jump): the up and the down sweep reach the same steady "
                 "state, to the residual transient allowed for the error (2e-3)")
    return Measurement(measured=[r["mujoco_peak"][0] for r in rows], expected=[r["exact_peak"][0] for r in rows],
                       error=err, checks=(same,),
                       details={"rows": rows, "up_down_difference": hysteresis, "p0": P0,
                                           "params": FIG12_DAMPED.as_dict(), "horizon_t_bar": HORIZON},
                       curves=curves, axes=("Omega0 (per unit t_bar)", "steady peak |x1| (x1 = theta/theta0)"))


register(Case(
    id="fig12.mujoco-damped-sweep", figure="Fig. 12",
    title="lateral saw-tooth, n = 6, delta1 = delta2 = 0.01 (p = 0): MuJoCo steady states swept up and down in "
          "Omega0 against damped exact forced orbits",
    engines=("mujoco-tree", "exact"),
    quantity="largest steady-amplitude difference (max |x1|, |x2| over the last forcing period) relative to the "
             "exact pendulum amplitude, over Omega0 = 1.28..1.44 up then down (theta0 = 0.02, >= 1400 t_bar per step)",
    tolerance=2e-3,
    reason="residual transient: the slowest Floquet modulus 0.990 per period leaves 0.03 of a step's start mismatch "
           "(a few % of the amplitude between neighbouring Omega0) after 1400 t_bar: ~1e-3; geometry of the full rig "
           "against eq. (14): O(theta0^2 x^2) = 1e-5, amplified near resonance by Q ~ 1/(2 delta) = 50; RK4 at "
           "1 ms: 1e-6 (the first step, started on the exact orbit, measures these two: 5e-6)",
    run=_run, slow=True, seconds=450,
))
