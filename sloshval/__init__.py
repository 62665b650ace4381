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

#: The public API, the one table of it: name -> the module under sloshval that defines it, or
#: "module:attribute" where the module spells it otherwise. Every name is served on first use
#: (PEP 562), so that `import sloshval` (and `sloshval --help`) loads no numerics at all; ``__all__``
#: is this table's keys.
_EXPORTS = {
    # parameters and the model
    "DimensionlessParams": "model.params", "PhysicalParams": "model.params", "Scale": "model.params",
    "DEFAULT_SCALE": "model.params",
    "WallLaw": "model.wall", "unit_wall_period": "model.wall", "wall_only_period": "model.wall",
    "Eq14": "model.equations", "FullModel": "model.equations", "matrix_B": "model.equations",
    "matrix_K": "model.equations",
    # excitations and scenarios
    "Excitation": "inputs.excitation.base", "NoExcitation": "inputs.excitation.base",
    "Harmonic": "inputs.excitation.analytic", "Sawtooth": "inputs.excitation.analytic",
    "Chirp": "inputs.excitation.analytic", "Pulse": "inputs.excitation.analytic",
    "Random": "inputs.excitation.analytic", "Table": "inputs.excitation.table", "Python": "inputs.excitation.python",
    "Sum": "inputs.excitation.base", "excitation_from_spec": "inputs.excitation.spec",
    "parse_excitation": "inputs.excitation.spec", "physical_force": "inputs.excitation.base",
    "sawtooth_tau": "model.sawtooth:tau", "sawtooth_e": "model.sawtooth:e",
    "OrbitSpec": "inputs.orbit", "RunOptions": "core.options", "Scenario": "inputs.scenario",
    "load_scenario": "inputs.scenario",
    # one entry point for every engine
    "simulate": "engines.registry", "ENGINES": "engines.registry", "ENGINE_NAMES": "engines.registry",
    "run_engine": "engines.registry", "run_engines": "engines.registry",
    # the MuJoCo engine's own functions
    "simulate_mujoco": "engines.mujoco.engine", "simulate_mujoco_batch": "engines.mujoco.engine",
    "simulate_wall_only": "engines.mujoco.engine", "rig_physical_params": "engines.mujoco.engine",
    "native_available": "engines.mujoco.native",
    # analysis: modes, STTT, exact orbits, stability (scipy)
    "LinearModes": "model.modes", "linear_modes": "model.modes",
    "FreeSTTT": "theory.sttt.free", "free_sttt": "theory.sttt.free", "sttt_trajectory": "engines.sttt",
    "FreeOrbit": "theory.orbits.periodic", "free_orbit": "theory.orbits.periodic", "backbone": "theory.orbits.periodic",
    "ForcedSTTT": "theory.sttt.forced", "lateral_sttt": "theory.sttt.forced", "parametric_sttt": "theory.sttt.forced",
    "ForcedOrbit": "theory.orbits.forced", "forced_orbit": "theory.orbits.forced",
    "forced_response_curve": "theory.orbits.forced",
    "FloquetResult": "theory.orbits.stability", "floquet": "theory.orbits.stability",
    # identification from a record
    "fit": "fitting.core", "FitResult": "fitting.core", "read_record": "fitting.data",
    # work-precision studies
    "precision_study": "precision.core:study", "PrecisionResult": "precision.core",
    # response maps (the module loads pandas and Dask only when a sweep runs)
    "sweep": "sweeps.core", "SweepResult": "sweeps.result",
    # results
    "Trajectory": "model.trajectory",
    # the error family (sloshval.core.errors) and its warning
    "SloshvalError": "core.errors", "InputError": "core.errors", "OutputError": "core.errors",
    "EngineError": "core.errors", "EngineUnavailable": "core.errors", "AccuracyWarning": "core.errors",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name):
    where = _EXPORTS.get(name)
    if where is None:
        raise AttributeError(f"module 'sloshval' has no attribute {name!r}")
    module, _, attr = where.partition(":")
    value = getattr(importlib.import_module(f".{module}", __name__), attr or name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
