"""Write the shipped liquid records of models/data/ (run: python models/data/make_liquid_records.py).

Each record is the liquid engine's run (`shallow-water`, the scenario's [liquid] table) of a scenario of
models/scenarios/, its tank's displacement X read by a sensor with seeded Gaussian noise (and phi = asin(X/L)
of it) on the rods, the liquid's force on the tank by a load cell with seeded noise on a shake table,
written as the columns a fit reads from a liquid record (sloshval.fitting.liquid.LIQUID_MARK) at 10
significant digits: a record that the pendulum engines, which fit it, did not make.
"""

from __future__ import annotations

import os
import time

from sloshval.core import atomic
from sloshval.engines.registry import run_engine
from sloshval.fitting.liquid import liquid_csv, measured_columns
from sloshval.fitting.spec import load_fit_scenario

HERE = os.path.dirname(os.path.abspath(__file__))
SCENARIOS = os.path.join(HERE, "..", "scenarios")

#: record file -> (scenario, noise on X [m] (on the rods), noise on the force [N], seed)
RECORDS = {
    "liquid-rods-decay.csv": ("liquid-fit-rods-decay.toml", 0.0005, 0.0, 21),
    "liquid-rods-forced.csv": ("liquid-fit-rods-forced.toml", 0.0005, 0.0, 22),
    "liquid-table-force.csv": ("liquid-fit-table.toml", 0.0, 0.1, 23),
}


def main() -> None:
    for out, (scenario_file, noise, noise_force, seed) in RECORDS.items():
        scenario, _ = load_fit_scenario(os.path.join(SCENARIOS, scenario_file))
        t0 = time.perf_counter()
        tr = run_engine("shallow-water", scenario)
        wall = time.perf_counter() - t0
        cols = measured_columns(tr.meta["liquid"], noise, seed, scenario.physical.L, noise_force)
        info = tr.meta["liquid"].info
        comment = (f"the liquid engine (shallow-water, {scenario.liquid.cells} cells) on {scenario_file}; X with "
                   f"Gaussian noise sd {noise:g} m, the force with sd {noise_force:g} N (seed {seed}), phi = asin(X/L) "
                   f"(0 on a shake table); "
                   f"made by models/data/make_liquid_records.py")
        path = os.path.join(HERE, out)
        atomic.write_text(path, liquid_csv(cols, comment=comment))
        print(f"{path}: {cols['t'].size} samples, {os.path.getsize(path)} bytes; liquid run {wall:.1f} s "
              f"({info.get('steps', '?')} steps)")


if __name__ == "__main__":
    main()
