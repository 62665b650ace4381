"""Write the shipped synthetic records of models/data/ (run: python models/data/make_records.py).

Each record is made by the parallelogram MuJoCo rig (with its connect constraint) at a fine
timestep, sampled irregularly, with seeded Gaussian noise: a record that the scipy engines,
which fit it, did not make themselves.
"""

from __future__ import annotations

import os

from sloshval.fitting.data import write_record
from sloshval.fitting.spec import load_fit_scenario
from sloshval.fitting.synth import synthetic_record

HERE = os.path.dirname(os.path.abspath(__file__))
SCENARIOS = os.path.join(HERE, "..", "scenarios")

#: record file -> (scenario, true parameter values, signals with their noise level, seed)
RECORDS = {
    "fit-free-decay.csv": ("fit-free-decay.toml", {"beta": 1.0, "delta1": 0.05, "delta2": 0.02, "n": 6},
                           {"x1": 0.02, "x2": 0.01}, 11),
}


def main() -> None:
    for out, (scenario_file, truth, signals, seed) in RECORDS.items():
        scenario, _ = load_fit_scenario(os.path.join(SCENARIOS, scenario_file))
        scenario = scenario.replace(params=scenario.params.replace(**truth))
        record = synthetic_record(scenario, signals, t_end=scenario.t_end, dt=0.1, seed=seed, jitter=0.5,
                                  engine="mujoco", timestep=1e-4)
        path = os.path.join(HERE, out)
        write_record(record, path)
        print(f"{path}: {len(record)} samples of {', '.join(signals)} from {scenario.name} with {truth}")


if __name__ == "__main__":
    main()
