"""The Pinocchio engines: the same MJCF files as MuJoCo, Pinocchio's dynamics, DOP853.

Held here: the agreements the engines were built for (tree rig against the scipy equations
with the tree's inertias, the parallelogram against scipy with its inertias and against MuJoCo
within MuJoCo's own measured error), the rig files' MuJoCo behaviour unchanged bit for bit by
the inertial their base bodies gained for Pinocchio's parser, a skip when `pin` is missing, and
deliberate mistakes in a copy of a model file, flagged by the pairs that can see them.
"""

import json
import os
import shutil
import sys
import textwrap

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="the Pinocchio engines need `pin` (make install)")

import sloshval.core.resources as resources  # noqa: E402
import sloshval.engines.mujoco.engine as mj_engine  # noqa: E402
import sloshval.engines.mujoco.jobs as mj_jobs  # noqa: E402
import sloshval.engines.mujoco.model as mj_model  # noqa: E402
import sloshval.engines.pinocchio as pin_engine  # noqa: E402
from sloshval.cli import main  # noqa: E402
from sloshval.core.errors import EngineError, EngineUnavailable  # noqa: E402
from sloshval.engines.registry import simulate  # noqa: E402
from sloshval.inputs.excitation.spec import parse_excitation  # noqa: E402
from sloshval.model.params import DEFAULT_SCALE, DimensionlessParams  # noqa: E402
from sloshval.validation.cases import engine_matrix_cases as matrix  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = DimensionlessParams()
X0, V0 = (1.2, 0.3), (0.0, 0.5)


def _clear_caches():
    mj_model._RIG_SPECS.clear()
    mj_jobs._RIG_PHYSICAL.clear()
    pin_engine._RIGS.clear()


@pytest.fixture
def models_copy(tmp_path, monkeypatch):
    """A copy of models/ that the engines read instead (MuJoCo's model_path, hence Pinocchio's too)."""
    folder = tmp_path / "models"
    shutil.copytree(resources.models_dir(), folder)
    _clear_caches()
    monkeypatch.setattr(resources, "models_dir", lambda: str(folder))
    yield folder
    _clear_caches()


def test_tree_against_scipy_with_the_tree_inertias_over_40_t_bar():
    a = simulate(PAPER, X0, V0, 40.0, engine="pinocchio-tree")
    b = simulate(PAPER, X0, V0, 40.0, engine="scipy", scipy_inertia="tree")
    # both DOP853 at rtol 1e-11 on one ODE: the measured global error is 1.6e-8 (issue's bound 1e-7)
    assert np.max(np.abs(a.state - b.state)) <= 1e-7
    assert a.meta["dynamics"] == "aba" and a.source == "pinocchio-tree"


def test_parallelogram_against_scipy_with_its_inertias_and_its_drift():
    a = simulate(PAPER, X0, V0, 40.0, engine="pinocchio")
    b = simulate(PAPER, X0, V0, 40.0, engine="scipy", scipy_inertia="parallelogram")
    # DOP853 at rtol 1e-11 for both; measured 3.5e-8 (the bound 1e-6)
    assert np.max(np.abs(a.state - b.state)) <= 1e-6
    # Baumgarte at 10 w: the connect's residual measured 9e-12 m (1.2e-9 m without it); 1e-10 m is
    # ten times the measured value and ten times below the drift Baumgarte removes
    assert a.meta["connect_residual_max"] <= 1e-10
    assert a.meta["tank_tilt_max"] <= 1e-10


def test_parallelogram_against_mujoco_within_mujocos_measured_error():
    ref = simulate(PAPER, X0, V0, 40.0, engine="mujoco")
    half = simulate(PAPER, X0, V0, 40.0, engine="mujoco", mujoco_timestep=ref.meta["timestep"] / 2)
    # MuJoCo's own error by step halving: the connect's softness is order 2 in the timestep
    mujoco_error = np.max(np.abs(ref.state - half.state)) * 4.0 / 3.0
    a = simulate(PAPER, X0, V0, 40.0, engine="pinocchio")
    diff = np.max(np.abs(a.state - ref.state))
    # within twice MuJoCo's estimated error (Pinocchio's own, 3.5e-8 against scipy, is below a tenth of it;
    # the factor 2 covers the estimate: the difference measured 1.07 times the estimate on four scenarios)
    assert mujoco_error > 10 * 3.5e-8
    assert diff <= 2.0 * mujoco_error


def test_sloshval_run_pinocchio_tree_against_scipy(tmp_path, capsys):
    path = tmp_path / "free.toml"
    path.write_text(textwrap.dedent("""
        name = "free-impacting"
        [initial]
        x = [1.2, 0.3]
        v = [0.0, 0.5]
        [run]
        t_end = 40.0
        dt_out = 0.05
        engines = ["scipy"]
        scipy_inertia = "tree"
    """))
    code = main(["run", str(path), "--engine", "pinocchio-tree", "--engine", "scipy", "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    summary = json.loads(out)
    # the bound (measured 1.6e-8 in the state)
    assert summary["pairs"]["pinocchio-tree|scipy"]["max_abs"] <= 1e-7


@pytest.mark.parametrize("rig", ["tree", "parallelogram"])
@pytest.mark.parametrize("native", [True, False])
def test_mujoco_bit_identical_with_the_files_before_the_base_inertial(rig, native, models_copy):
    """The base bodies gained `<inertial mass="0">` (Pinocchio's parser needs one): MuJoCo's runs are
    the same to the last bit as on the files before (kept in tests/engines/data), passive path,
    excitation field and damping included."""
    p = PAPER.replace(delta1=0.05, delta2=0.02)
    exc = parse_excitation("harmonic(axis=x, amplitude=0.1, omega=1.5)").bind(p.to_physical(DEFAULT_SCALE))

    def run():
        _clear_caches()
        return mj_engine.simulate_mujoco(p, X0, V0, 3.0, rig=rig, excitation=exc, native=native)

    now = run()
    name = mj_model.RIG_FILES[rig]
    shutil.copy(os.path.join(HERE, "data", name.replace(".xml", "_before_base_inertial.xml")), models_copy / name)
    before = run()
    assert np.array_equal(now.state, before.state)
    assert now.meta["passive"] == ("native" if native else "python")


def test_missing_pin_is_unavailable_and_the_matrix_skipped(monkeypatch):
    monkeypatch.setitem(sys.modules, "pinocchio", None)  # `import pinocchio` raises ImportError
    monkeypatch.delitem(sys.modules, "sloshval.engines.pinocchio")
    with pytest.raises(EngineUnavailable, match="pinocchio"):
        simulate(PAPER, X0, V0, 1.0, engine="pinocchio-tree")
    m = matrix._run(False)
    assert m.skipped and "pin" in m.skipped
    monkeypatch.undo()
    assert "sloshval.engines.pinocchio" in sys.modules


def _flagged(scenarios, engines):
    res = matrix.run_matrix(scenarios, engines, own_errors=False)
    tol = matrix.tolerances()
    return {pair for pair, err in res["pairs"].items() if err > tol[pair]}, res


ONE = {"free impacting decay": (PAPER, (1.2, 0.3), (0.0, 0.5), None)}
LABELS = ["mujoco-tree", "pinocchio-tree", "scipy[tree]", "pinocchio"]


def test_matrix_of_the_shipped_files_flags_nothing():
    flagged, _ = _flagged(ONE, LABELS)
    assert flagged == set()


def test_an_axis_sign_mistake_is_flagged_against_the_derivation_not_engine_against_engine(models_copy):
    path = models_copy / "rig_tree.xml"
    text = path.read_text()
    assert text.count('<joint name="pendulum" type="hinge" axis="0 -1 0"/>') == 1
    path.write_text(text.replace('<joint name="pendulum" type="hinge" axis="0 -1 0"/>',
                                 '<joint name="pendulum" type="hinge" axis="0 1 0"/>'))
    flagged, res = _flagged(ONE, LABELS)
    # both engines read the same wrong file and agree; the derivation and the other rig's file do not
    assert flagged == {"mujoco-tree vs scipy[tree]", "mujoco-tree vs pinocchio", "pinocchio-tree vs scipy[tree]",
                       "pinocchio vs pinocchio-tree"}
    assert res["pairs"]["mujoco-tree vs pinocchio-tree"] <= 1e-6


@pytest.mark.filterwarnings("ignore:compiler attribute 'settotalmass' is deprecated:UserWarning")  # the mistake
def test_masses_applied_beyond_those_declared_are_flagged_engine_against_engine(models_copy):
    """`settotalmass` makes MuJoCo's compiler scale every mass and inertia (here to a total of 4 kg, twice
    the declared): MuJoCo and the scipy equations (given the masses and inertias read back from MuJoCo's
    compiled model) agree, and Pinocchio, whose parser applies what the bodies declare, differs from both.
    (`boundinertia` would not do: both parsers apply it, measured.)"""
    path = models_copy / "rig_tree.xml"
    text = path.read_text()
    old = '<compiler angle="radian" autolimits="true" inertiafromgeom="false"/>'
    assert text.count(old) == 1
    path.write_text(text.replace(old, old[:-2] + ' settotalmass="4"/>'))
    flagged, res = _flagged(ONE, LABELS[:3])
    assert flagged == {"mujoco-tree vs pinocchio-tree", "pinocchio-tree vs scipy[tree]"}
    assert res["pairs"]["mujoco-tree vs scipy[tree]"] <= matrix.tolerances()["mujoco-tree vs scipy[tree]"]


def test_a_sweep_on_pinocchio_tree_follows_scipy_with_the_tree_inertias(tmp_path):
    from sloshval.sweeps.core import sweep

    path = tmp_path / "lateral.toml"
    path.write_text(textwrap.dedent("""
        name = "lateral"
        [initial]
        x = [0.5, 0.0]
        v = [0.0, 0.0]
        [excitation]
        kind = "harmonic"
        axis = "x"
        amplitude = 0.1
        omega = 1.9
        [run]
        t_end = 10.0
        dt_out = 0.05
        scipy_inertia = "tree"
    """))
    kw = dict(settle=2, measure=2, direction="up", continuation=False, workers=1)
    a = sweep(str(path), "excitation.omega=1.9,2.1", engine="pinocchio-tree", **kw)
    b = sweep(str(path), "excitation.omega=1.9,2.1", engine="scipy", **kw)
    pa, pb = a.chains[0]["points"], b.chains[0]["points"]
    assert len(pa) == len(pb) == 2
    # one ODE, both DOP853 at rtol 1e-11 over four forcing periods per point (measured differences ~1e-10)
    for p, q in zip(pa, pb):
        assert p["x1_max"] == pytest.approx(q["x1_max"], abs=1e-8)


@pytest.mark.parametrize("kwargs, match", [
    ({"rtol": 0.1}, "`rtol` must lie in"),
    ({"atol": -1.0}, "`atol` must be > 0"),
    ({"x0": (1.0,)}, "`x0`"),
    ({"v0": (float("nan"), 0.0)}, "`v0`"),
    ({"t_eval": [0.0, 0.0]}, "`t_eval` must be"),
    ({"rig": "loop"}, "`rig` must be one of"),
])
def test_bad_input_is_one_line_naming_the_field(kwargs, match):
    args = {"x0": X0, "v0": V0, **kwargs}
    x0, v0 = args.pop("x0"), args.pop("v0")
    with pytest.raises(ValueError, match=match):
        pin_engine.simulate_pinocchio(PAPER, x0, v0, 1.0, **args)


@pytest.mark.parametrize("engine, rtol", [("pinocchio-tree", 1e-3), ("pinocchio", 1e-4)])
def test_a_trial_step_beyond_the_float_range_is_rejected_not_raised(engine, rtol):
    """At a loose rtol DOP853 tries a step whose stage lands so far in the wall that the wall force
    (theta/theta0)^11 overflows a Python float: the stage answers NaN, the step is rejected and the run
    goes on (it raised a bare OverflowError before). Both settings met such a trial (measured: 2 each)."""
    tr = simulate(PAPER, X0, V0, 40.0, engine=engine, pinocchio_rtol=rtol)
    assert tr.meta["overflow_trials"] >= 1
    assert np.all(np.isfinite(tr.state)) and len(tr.t) == 801
    ref = simulate(PAPER, X0, V0, 40.0, engine="scipy", scipy_inertia="tree" if engine == "pinocchio-tree"
                   else "parallelogram")
    # the loose run still follows the motion: measured max |dx1| 0.10 (tree, rtol 1e-3) and 0.02
    # (parallelogram, rtol 1e-4) against the reference, on a motion of amplitude 1.2; 0.3 bounds both
    # and fails for a run that lost the motion
    assert np.max(np.abs(tr.x[:, 0] - ref.x[:, 0])) <= 0.3


def test_dynamics_that_overflow_from_some_time_on_end_as_an_engine_error(monkeypatch):
    """Where no further step can be taken (every evaluation past t_bar = 0.5 overflows) the run ends as
    the scipy engine's does: an EngineError naming the engine, the solver's failure and where, no bare
    OverflowError (and no endless loop of rejected steps)."""
    accel = pin_engine._System.accel

    def overflow_late(self, t, q, v):
        if t * self.w > 0.5:
            raise OverflowError(34, "Numerical result out of range")
        return accel(self, t, q, v)

    monkeypatch.setattr(pin_engine._System, "accel", overflow_late)
    with pytest.raises(EngineError, match=r"^pinocchio-tree \(DOP853, rtol=1e-11\) failed at t_bar=0\.[45]\d*: "
                                          r"Required step size"):
        pin_engine.simulate_pinocchio(PAPER, X0, V0, 1.0, rig="tree")


def test_dynamics_that_overflow_at_the_initial_state_end_as_an_engine_error(monkeypatch):
    def overflow(self, t, q, v):
        raise OverflowError(34, "Numerical result out of range")

    monkeypatch.setattr(pin_engine._System, "accel", overflow)
    with pytest.raises(EngineError, match="pinocchio-tree: the dynamics cannot be evaluated at the initial state"):
        pin_engine.simulate_pinocchio(PAPER, X0, V0, 1.0, rig="tree")


def test_sloshval_run_at_a_loose_pinocchio_rtol_finishes(tmp_path, capsys):
    scenario = resources.model_file("scenarios", "precision-free-impact.toml")
    text = open(scenario, encoding="utf-8").read().replace("scipy_rtol = 1e-12", "scipy_rtol = 1e-12\npinocchio_rtol = 1e-3")
    path = tmp_path / "loose.toml"
    path.write_text(text)
    code = main(["run", str(path), "--engine", "pinocchio-tree", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["engines"]["pinocchio-tree"]["samples"] == 801


def test_the_parallelogram_on_a_heavy_tank_takes_steps_of_its_motion_not_of_rounding_noise():
    # road-tanker.toml (28 t on rods of 1 g): the proximal solution's noise (J a missed by 5e-8) made DOP853 take
    # 1.9e6 evaluations over the first 8 t_bar (measured: 174 s; the whole run never ended). With the dense
    # solve the same 8 t_bar take 521 (scipy's own run of the same equations: about 80 per t_bar); 3000 leaves
    # room for a machine's rounding, three orders below the noise-driven count
    from sloshval.engines.registry import run_engine
    from sloshval.inputs.scenario import load_scenario

    sc = load_scenario(os.path.join(HERE, "..", "..", "models", "scenarios", "road-tanker.toml"))
    tr = run_engine("pinocchio", sc.replace(t_end=8.0))
    assert tr.meta["nfev"] <= 3000, tr.meta["nfev"]
    ref = run_engine("scipy", sc.replace(t_end=8.0, options=sc.options.__class__.from_mapping(
        {**sc.options.as_dict(), "scipy_inertia": "parallelogram"})))
    # the same rig, two codes, DOP853 at rtol 1e-11 each on one ODE (measured 3.8e-11): the tree's bound above
    assert np.max(np.abs(tr.state - ref.state)) <= 1e-7


def test_the_dense_solve_meets_the_constraint_and_the_dynamics():
    r = pin_engine.build_rig(PAPER.to_physical(DEFAULT_SCALE), "parallelogram")
    s = pin_engine._System(r, None, r.physical)
    q, v = pin_engine._set_state(r, 0.09, 0.05, 0.3, -0.2)
    q[r.jq["rod_right"][0]] += 1e-4  # off the constraint manifold: the Baumgarte terms count
    a = s.accel(0.0, q, v)
    J = pin.getConstraintsJacobian(r.model, r.data, r.constraints, r.constraint_datas)
    M = pin.crba(r.model, r.data, q)
    assert np.array_equal(M, M.T)  # the binding returns M whole, as the solve assumes
    f = s.tau - pin.nonLinearEffects(r.model, r.data, q, v)
    lam = np.linalg.lstsq(J.T, M @ a - f, rcond=None)[0]
    # rounding only (|a| ~ 1, |M| ~ 3, cond(M) 6.6e6 leaves the proximal solution 1.6e-10 off J a = gamma)
    assert np.max(np.abs(J @ a - r.data.primal_rhs_contact)) <= 1e-13
    assert np.max(np.abs(M @ a - f - J.T @ lam)) <= 1e-12


def test_a_pinocchio_run_too_slow_for_its_budget_is_stopped_at_its_first_check(monkeypatch):
    # the engine's own guard, its budget made small: stopped at the first check after _PACE_AFTER evaluations
    monkeypatch.setattr(pin_engine, "_PACE_AFTER", 8192)
    monkeypatch.setattr(pin_engine, "MAX_PINOCCHIO_EVALUATIONS", 100_000)
    with pytest.raises(EngineError, match=r"^pinocchio-tree: at its pace so far \(t_bar=[\d.e-]+ of 20 after 8192 "
                                          r"evaluations, .* more than the 1e\+05 allowed"):
        pin_engine.simulate_pinocchio(DimensionlessParams(n=24), (1.5, 0.0), (0.0, 0.0), 20.0, rig="tree")
