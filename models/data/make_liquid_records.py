"""Write the shipped liquid records of models/data/ (run: python models/data/make_liquid_records.py [FILE ...]).

Each record is the liquid engine's run (`shallow-water`, the scenario's [liquid] table) of a scenario of
models/scenarios/, its tank's displacement X read by a sensor with seeded Gaussian noise (and phi = asin(X/L)
of it) on the rods, the liquid's force on the tank by a load cell with seeded noise on a shake table,
written as the columns a fit reads from a liquid record (sloshval.fitting.liquid.LIQUID_MARK) at 10
significant digits: a record that the pendulum engines, which fit it, did not make.

The shake-table records beyond the first are the designer's protocol (models/scenarios/liquid-fit-table-joint.toml):
the same tank on the same table, its prescribed motion X = A sin(omega t) at other amplitudes and frequencies
around the first sloshing frequency (the scenario's [excitation] replaced by the record's own). Named FILEs
are written alone (default: every record); the others are left as they are.
"""

from __future__ import annotations

import os
import sys
import time

from sloshval.core import atomic
from sloshval.engines.registry import run_engine
from sloshval.fitting.liquid import liquid_csv, measured_columns
from sloshval.fitting.spec import load_fit_scenario

HERE = os.path.dirname(os.path.abspath(__file__))
SCENARIOS = os.path.join(HERE, "..", "scenarios")

#: the shake table's prescribed motion X = A sin(omega t) [m, rad/s] (the table starts at rest at X = 0)
TABLE_MOTION = "harmonic(axis=x, amplitude={A}, omega={w}, phase=-1.5707963267948966, units=physical)"
#: the first sloshing frequency of the tank of liquid-fit-table.toml [rad/s]
OMEGA_1 = 2.2003

#: record file -> (scenario, noise on X [m] (on the rods), noise on the force [N], seed, excitation spec or None:
#: the scenario's own)
RECORDS = {
    "liquid-rods-decay.csv": ("liquid-fit-rods-decay.toml", 0.0005, 0.0, 21, None),
    "liquid-rods-forced.csv": ("liquid-fit-rods-forced.toml", 0.0005, 0.0, 22, None),
    "liquid-table-force.csv": ("liquid-fit-table.toml", 0.0, 0.1, 23, None),
    "liquid-table-force-3mm.csv": ("liquid-fit-table.toml", 0.0, 0.1, 24, TABLE_MOTION.format(A=0.003, w=OMEGA_1)),
    "liquid-table-force-8mm.csv": ("liquid-fit-table.toml", 0.0, 0.1, 25, TABLE_MOTION.format(A=0.008, w=OMEGA_1)),
    "liquid-table-force-0.9w.csv": ("liquid-fit-table.toml", 0.0, 0.1, 26,
                                    TABLE_MOTION.format(A=0.005, w=round(0.9 * OMEGA_1, 6))),
}


def main(names=None) -> None:
    names = list(names) if names else list(RECORDS)
    for out in names:
        if out not in RECORDS:
            raise SystemExit(f"{out!r} is not a record this script writes (it writes: {', '.join(RECORDS)})")
    for out in names:
        scenario_file, noise, noise_force, seed, excitation = RECORDS[out]
        scenario, _ = load_fit_scenario(os.path.join(SCENARIOS, scenario_file))
        if excitation is not None:
            scenario = scenario.with_excitation(excitation)
        t0 = time.perf_counter()
        tr = run_engine("shallow-water", scenario)
        wall = time.perf_counter() - t0
        cols = measured_columns(tr.meta["liquid"], noise, seed, scenario.physical.L, noise_force)
        info = tr.meta["liquid"].info
        shaken = "" if excitation is None else f" under {scenario.excitation.describe()}"
        comment = (f"the liquid engine (shallow-water, {scenario.liquid.cells} cells) on {scenario_file}{shaken}; "
                   f"X with Gaussian noise sd {noise:g} m, the force with sd {noise_force:g} N (seed {seed}), "
                   f"phi = asin(X/L) (0 on a shake table); "
                   f"made by models/data/make_liquid_records.py")
        path = os.path.join(HERE, out)
        atomic.write_text(path, liquid_csv(cols, comment=comment))
        print(f"{path}: {cols['t'].size} samples, {os.path.getsize(path)} bytes; liquid run {wall:.1f} s "
              f"({info.get('steps', '?')} steps)")


if __name__ == "__main__":
    main(sys.argv[1:])
