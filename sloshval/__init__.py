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

# ruff: noqa: I001  (the imports are grouped as the public API reads: model, inputs, engines, results)
from __future__ import annotations

__version__ = "0.1.0"

# parameters and the model
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams, PhysicalParams, Scale
from sloshval.model.wall import WallLaw, unit_wall_period, wall_only_period
from sloshval.model.equations import Eq14, FullModel, matrix_B, matrix_K
# excitations and scenarios
from sloshval.inputs.excitation.analytic import Chirp, Harmonic, Pulse, Random, Sawtooth
from sloshval.inputs.excitation.base import Excitation, NoExcitation, Sum, physical_force
from sloshval.inputs.excitation.python import Python
from sloshval.inputs.excitation.table import Table
from sloshval.inputs.excitation.spec import excitation_from_spec, parse_excitation
from sloshval.model.sawtooth import e as sawtooth_e
from sloshval.model.sawtooth import tau as sawtooth_tau
from sloshval.inputs.orbit import OrbitSpec
from sloshval.core.options import RunOptions
from sloshval.inputs.scenario import Scenario, load_scenario
# one entry point for every engine
from sloshval.engines.registry import ENGINE_NAMES, ENGINES, run_engine, run_engines, simulate
from sloshval.core.errors import EngineUnavailable
# response maps (the module loads pandas and Dask only when a sweep runs)
from sloshval.sweeps.result import SweepResult
from sloshval.sweeps.sweep import sweep
# results
from sloshval.model.trajectory import Trajectory
from sloshval.core.errors import EngineError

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
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'sloshval' has no attribute {name!r}")
    import importlib  # noqa: PLC0415  (only on the first use of a lazy name)

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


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
