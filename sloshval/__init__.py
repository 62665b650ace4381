"""sloshval: cross-validation of a MuJoCo sloshing-impact model against theory.

The model (Fig. 2 of the paper; docs/design.md)::

        |<- x_c = L sin(phi) ->|
                  ___________
        wall -> |     o     | <- wall       tank (mass M - m), kept level
                |      \\    |                 pendulum: length l, bob m, angle theta
                |       \\   |                 walls at theta = +-theta0
                |________*__|
                  /        /
            rod  / phi    /  rod              rods: length L, angle phi from the upward
                /        /                    vertical, torsional springs k at the base
        ======o========o=====  base

Equations of motion (paper eq. 14, linearised, dimensionless)::

    B x'' + 2 D(x) x' + [K + P(t)] x + beta N(x) = Q(t),   x = (theta, phi)/theta0

and the full geometric eqs. (8)-(9) in ``sloshval.model.equations``.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: The public API: name -> (module under sloshval, attribute). Every name is served on first use
#: (PEP 562), so that `import sloshval` (and `sloshval --help`) loads no numerics at all.
_API = {
    # parameters and the model
    "DEFAULT_SCALE": ("model.params", "DEFAULT_SCALE"),
    "DimensionlessParams": ("model.params", "DimensionlessParams"),
    "PhysicalParams": ("model.params", "PhysicalParams"), "Scale": ("model.params", "Scale"),
    "WallLaw": ("model.wall", "WallLaw"), "unit_wall_period": ("model.wall", "unit_wall_period"),
    "wall_only_period": ("model.wall", "wall_only_period"),
    "Eq14": ("model.equations", "Eq14"), "FullModel": ("model.equations", "FullModel"),
    "matrix_B": ("model.equations", "matrix_B"), "matrix_K": ("model.equations", "matrix_K"),
    # excitations and scenarios
    "Chirp": ("inputs.excitation.analytic", "Chirp"), "Harmonic": ("inputs.excitation.analytic", "Harmonic"),
    "Pulse": ("inputs.excitation.analytic", "Pulse"), "Random": ("inputs.excitation.analytic", "Random"),
    "Sawtooth": ("inputs.excitation.analytic", "Sawtooth"),
    "Excitation": ("inputs.excitation.base", "Excitation"),
    "NoExcitation": ("inputs.excitation.base", "NoExcitation"), "Sum": ("inputs.excitation.base", "Sum"),
    "physical_force": ("inputs.excitation.base", "physical_force"),
    "Python": ("inputs.excitation.python", "Python"),
    "Table": ("inputs.excitation.table", "Table"),
    "excitation_from_spec": ("inputs.excitation.spec", "excitation_from_spec"),
    "parse_excitation": ("inputs.excitation.spec", "parse_excitation"),
    "sawtooth_e": ("model.sawtooth", "e"),
    "sawtooth_tau": ("model.sawtooth", "tau"),
    "OrbitSpec": ("inputs.orbit", "OrbitSpec"),
    "RunOptions": ("core.options", "RunOptions"),
    "Scenario": ("inputs.scenario", "Scenario"), "load_scenario": ("inputs.scenario", "load_scenario"),
    # one entry point for every engine
    "ENGINE_NAMES": ("engines.registry", "ENGINE_NAMES"), "ENGINES": ("engines.registry", "ENGINES"),
    "run_engine": ("engines.registry", "run_engine"), "run_engines": ("engines.registry", "run_engines"),
    "simulate": ("engines.registry", "simulate"),
    "EngineUnavailable": ("core.errors", "EngineUnavailable"),
    # response maps (the module loads pandas and Dask only when a sweep runs)
    "SweepResult": ("sweeps.result", "SweepResult"),
    "sweep": ("sweeps.sweep", "sweep"),
    # results
    "Trajectory": ("model.trajectory", "Trajectory"),
    "EngineError": ("core.errors", "EngineError"),
}

#: Names served on first use (PEP 562), so that `import sloshval` (and `sloshval --help`) loads
#: neither scipy nor MuJoCo: name -> module.
_LAZY = {
    # analysis: modes, STTT, exact orbits, stability (scipy)
    "LinearModes": "model.modes", "linear_modes": "model.modes",
    "FreeSTTT": "theory.sttt.free", "free_sttt": "theory.sttt.free", "sttt_trajectory": "engines.sttt",
    "ForcedSTTT": "theory.sttt.forced", "lateral_sttt": "theory.sttt.forced",
    "parametric_sttt": "theory.sttt.forced",
    "FreeOrbit": "theory.orbits.periodic", "free_orbit": "theory.orbits.periodic", "backbone": "theory.orbits.periodic",
    "ForcedOrbit": "theory.orbits.forced", "forced_orbit": "theory.orbits.forced",
    "forced_response_curve": "theory.orbits.forced",
    "FloquetResult": "theory.orbits.floquet", "floquet": "theory.orbits.floquet",
    # identification from a record
    "fit": "fit", "FitResult": "fit", "read_record": "fit",
    # work-precision studies (``sloshval.precision.study``; the package itself is ``sloshval.precision``)
    "precision_study": "precision", "PrecisionResult": "precision",
    # the MuJoCo engine's own functions
    "simulate_mujoco": "engines.mujoco.engine", "simulate_mujoco_batch": "engines.mujoco.engine",
    "simulate_wall_only": "engines.mujoco.engine", "rig_physical_params": "engines.mujoco.engine",
    "native_available": "engines.mujoco.native",
}
_MUJOCO_NAMES = tuple(k for k, v in _LAZY.items() if v.startswith("engines.mujoco."))


def __getattr__(name):
    module, attr = _API.get(name) or (_LAZY.get(name), name)
    if module is None:
        raise AttributeError(f"module 'sloshval' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_API) | set(_LAZY))


__all__ = [
    "__version__",
    # parameters and the model
    "DimensionlessParams", "PhysicalParams", "Scale", "DEFAULT_SCALE",
    "WallLaw", "unit_wall_period", "wall_only_period", "Eq14", "FullModel", "matrix_B", "matrix_K",
    # excitations and scenarios
    "Excitation", "NoExcitation", "Harmonic", "Sawtooth", "Chirp", "Pulse", "Random", "Table", "Python", "Sum",
    "excitation_from_spec", "parse_excitation", "physical_force", "sawtooth_tau", "sawtooth_e",
    "OrbitSpec", "RunOptions", "Scenario", "load_scenario",
    # one entry point for every engine; the engines' own functions
    "simulate", "ENGINES", "ENGINE_NAMES", "run_engine", "run_engines", "EngineUnavailable", *_MUJOCO_NAMES,
    # analysis: modes, STTT, exact orbits, stability
    "LinearModes", "linear_modes", "FreeSTTT", "free_sttt", "sttt_trajectory", "FreeOrbit", "free_orbit",
    "backbone", "ForcedSTTT", "lateral_sttt", "parametric_sttt", "ForcedOrbit", "forced_orbit",
    "forced_response_curve", "FloquetResult", "floquet",
    # identification from a record
    "fit", "FitResult", "read_record",
    # work-precision studies
    "precision_study", "PrecisionResult",
    # response maps
    "sweep", "SweepResult",
    # results
    "Trajectory", "EngineError",
]
