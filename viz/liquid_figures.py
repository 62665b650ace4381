"""The pictures of docs/liquid.md, from real runs of the liquid engine: ``python -m sloshval.viz.liquid_figures DIR``
(``make docs-liquid`` writes them into docs/).

* ``liquid-shake-table.png``: the shipped shake-table scenario at resonance: wall elevations, the force on the
  tank, and the free surface at four instants of one period (the bore running wall to wall);
* ``liquid-pendulum-limit.png``: free decay of the tank on the rods, the liquid engine against the pendulum of
  the same tank (scipy) and the 100-mode linear theory (the validation case ``liquid.rods.pendulum-limit``);
* ``liquid-hardening.png``: stepped-sine sweeps on the shake table at two amplitudes (the case
  ``liquid.shake-table.hardening``).
"""

from __future__ import annotations

import argparse
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sloshval.core import atomic
from sloshval.core.resources import model_file
from sloshval.engines.registry import run_engine, simulate
from sloshval.inputs.scenario import load_scenario, scenario_from_dict
from sloshval.theory import shallow_water as sw

__all__ = ["shake_table_figure", "pendulum_limit_figure", "hardening_figure", "main"]



def _save(fig, path: str) -> str:
    with atomic.temp_path(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
    return path


def shake_table_figure(path: str, scenario_path: str | None = None) -> str:
    sc = load_scenario(scenario_path or model_file("scenarios", "shallow-tank-shake-table.toml"))
    tr = run_engine("shallow-water", sc)
    rec = tr.meta["liquid"]
    c, t = rec.columns, rec.t
    fig, ax = plt.subplots(3, 1, figsize=(9, 9))
    ax[0].plot(t, c["eta_left"] * 1e3, label="left wall (x = 0)")
    ax[0].plot(t, c["eta_right"] * 1e3, label="right wall (x = a)")
    ax[0].set_ylabel("free-surface elevation [mm]")
    ax[0].set_xlabel("t [s]")
    ax[0].legend(loc="upper left")
    ax[0].set_title(f"{sc.name}: X = 5 mm sin(2.2 t), a = 1 m, h = 50 mm, {rec.info['settings']['cells']} cells")
    ax[1].plot(t, c["force"], lw=0.8, label="force of the liquid on the tank")
    ax[1].set_ylabel("force [N]")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(loc="upper left")
    period = 2 * math.pi / 2.2003
    t0 = t[-1] - period
    for k in range(4):
        i = int(np.argmin(np.abs(t - (t0 + k * period / 4))))
        ax[2].plot(rec.x, (rec.surface[i] - rec.depth) * 1e3, label=f"t = {t[i]:.2f} s")
    ax[2].set_xlabel("x from the left wall [m]")
    ax[2].set_ylabel("elevation [mm]")
    ax[2].legend(loc="upper right", fontsize=8)
    ax[2].set_title("the free surface over the last period: a bore runs from wall to wall")
    fig.tight_layout()
    return _save(fig, path)


def pendulum_limit_figure(path: str) -> str:
    from sloshval.validation.cases import liquid_cases as lc  # noqa: PLC0415  (the case's own tank and settings)

    sc = scenario_from_dict(lc._LIMIT_SCENARIO)
    phys, model = sc.physical, sc.tank["model"]
    ts, theta0 = phys.time_scale, phys.theta0
    span = 30.0
    v0 = (0.0, lc.LIMIT_V0 / lc.L_ROD / (theta0 * ts))
    liq = simulate(sc.params, (0.0, 0.0), v0, span * ts, engine="shallow-water", scale=sc.scale, tank=sc.tank,
                   liquid=sc.liquid, dt_out=0.02)
    pend = simulate(sc.params, (0.0, 0.0), v0, span * ts, engine="scipy", scale=sc.scale, dt_out=0.02,
                    scipy_rtol=1e-10)
    t = liq.t / ts
    many = sw.modal_response(t, 0.0, lc.LIMIT_V0, lc.M_EMPTY, lc.M_LIQ, lc.K_ROD, lc.L_ROD, lc.G, lc.A, lc.H)
    fig, ax = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    ax[0].plot(t, liq.x[:, 1] * theta0 * lc.L_ROD * 1e3, label="liquid engine (shallow water, 400 cells)")
    ax[0].plot(t, many * 1e3, "--", label="linear theory, 100 shallow-water modes")
    ax[0].plot(pend.t / ts, pend.x[:, 1] * theta0 * lc.L_ROD * 1e3, label="pendulum of the tank (scipy)")
    ax[0].set_ylabel("tank displacement X [mm]")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[0].set_title("free decay on the rods from X' = 10 mm/s: the pendulum drifts off the liquid")
    ax[1].plot(t, (liq.x[:, 1] - pend.resample(liq.t).x[:, 1]) * theta0 * lc.L_ROD * 1e3,
               label="liquid - pendulum")
    ax[1].plot(t, (liq.x[:, 1] * theta0 * lc.L_ROD - many) * 1e3, label="liquid - linear theory")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("difference [mm]")
    ax[1].legend(loc="upper left", fontsize=8)
    ax[1].set_title(f"the pendulum: m1 = {model['m'] / lc.M_LIQ:.3f} m_liq at potential theory's frequency; "
                    "the rest sloshes in higher modes", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def hardening_figure(path: str) -> str:
    from sloshval.validation.cases import liquid_cases as lc  # noqa: PLC0415  (the case's own sweep)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for amp in lc.HARDENING_AMPLITUDES:
        v = lc.stepped_sine(amp)
        peak = lc._peak(lc.HARDENING_RATIOS, v)
        ax.plot(lc.HARDENING_RATIOS, v / lc.H, "o-", label=f"A/a = {amp:g} (peak at {peak:.3f})")
    ax.axvline(1.0, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("shake-table frequency omega / omega1 (omega1 = pi sqrt(g h)/a)")
    ax.set_ylabel("max |eta| at the left wall / h")
    ax.set_title(f"stepped-sine sweeps up, {lc.HARDENING_CELLS} cells: the resonance hardens with the amplitude")
    ax.legend()
    fig.tight_layout()
    return _save(fig, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sloshval.viz.liquid_figures", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", help="folder to write the PNG files into (it must exist)")
    args = ap.parse_args(argv)
    if not os.path.isdir(args.folder):
        ap.error(f"folder {args.folder!r} does not exist")
    for name, fn in (("liquid-shake-table.png", shake_table_figure), ("liquid-pendulum-limit.png",
                                                                       pendulum_limit_figure),
                     ("liquid-hardening.png", hardening_figure)):
        print(f"wrote {fn(os.path.join(args.folder, name))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
