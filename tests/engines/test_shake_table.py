"""The pendulum engines on a shake table: eqs. (8t) and (14t), MuJoCo's held tank with the field -X'', the table's
motion (closed form and finite differences), the SI record, the registry and `sloshval run --out`."""

import dataclasses
import json
import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sloshval as sv
from sloshval.core.errors import InputError
from sloshval.engines.mujoco.engine import simulate_mujoco_table
from sloshval.engines.scipy import simulate_scipy_table
from sloshval.inputs.excitation.spec import parse_excitation
from sloshval.inputs.scenario import load_scenario, scenario_from_dict
from sloshval.inputs.shake_table import TABLE_ENGINES, TableAccelerationField, table_motion
from sloshval.model.equations import ShakeTableEq14, ShakeTableFull
from sloshval.model.params import resolve_params
from tests.conftest import SCENARIOS

TABLE = os.path.join(SCENARIOS, "shallow-tank-shake-table.toml")
SHIPPED = load_scenario(TABLE)
DIM, PHYS = resolve_params(SHIPPED.params, SHIPPED.scale)
M_LIQ = float(SHIPPED.tank["model"]["m_liquid"])
HARMONIC = "harmonic(axis=x, amplitude=0.005, omega=2.2003, phase=-1.5707963267948966, units=physical)"


def _motion(spec=HARMONIC, finite_differences=False):
    m = table_motion(parse_excitation(spec).bind(PHYS), PHYS)
    return dataclasses.replace(m, harmonics=None) if finite_differences else m


def _tables(**changes):
    data = {
        "name": "t",
        "tank": {"shape": "rectangular", "length": 1.0, "width": 1.0, "height": 0.2, "fill_depth": 0.05},
        "rig": {"M_empty": 50.0, "L": 1.0, "k": 1465.1},
        "liquid": {"cells": 40, "mounting": "shake-table"},
        "initial": {"x": [0.0, 0.0], "v": [0.0, 0.0]},
        "excitation": {"kind": "harmonic", "axis": "x", "amplitude": 0.005, "omega": 2.2, "units": "physical"},
        "run": {"t_end": 2.0, "engines": ["scipy"]},
    }
    data.update(changes)
    return scenario_from_dict(data)


# ---------------------------------------------------------------- bad input: one line each
BAD = [
    ("scipy", {"excitation": {"kind": "harmonic", "axis": "x", "amplitude": 0.1, "omega": 1.0}},
     r"on a shake table is the table's displacement X\(t\) in metres .* units = \"physical\""),
    ("mujoco-tree", {"excitation": {"kind": "harmonic", "axis": "y", "amplitude": 0.001, "omega": 1.0,
                                    "units": "physical"}}, r"acts on the y axis: the shake table moves the tank"),
    ("scipy-eq14", {"initial": {"x": [0.0, 0.5], "v": [0.0, 0.0]}}, r"\[initial\] x2 and v2 \(the rods\) must be 0, "
                                                                   r"got x2 = 0.5"),
    ("scipy", {"excitation": {"kind": "sawtooth", "axis": "x", "p0": 0.001, "a": 1.0, "units": "physical"}},
     r"piecewise linear, so the table's acceleration X'' is a train of impulses"),
    ("pinocchio", {}, r"engine `pinocchio` has no shake-table mounting: .*only `shallow-water`, `scipy`, "
                      r"`scipy-eq14`, `mujoco-tree` read as such"),
    ("mujoco", {}, r"engine `mujoco` has no shake-table mounting"),
]


@pytest.mark.parametrize("engine, changes, match", BAD, ids=[b[2][:30] for b in BAD])
def test_bad_input_one_line(engine, changes, match):
    with pytest.raises(InputError, match=match) as info:
        sv.run_engine(engine, _tables(**changes))
    assert "\n" not in str(info.value)


def test_a_table_needs_the_tank_and_refuses_an_orbit():
    settings = SHIPPED.liquid
    with pytest.raises(InputError, match=r"on a shake table needs the scenario's \[tank\]"):
        sv.simulate(SHIPPED.params, (0, 0), (0, 0), 1.0, engine="scipy", scale=SHIPPED.scale, liquid=settings,
                    excitation=SHIPPED.excitation)
    with pytest.raises(InputError, match=r"a periodic orbit \(`orbit`\) is one of the rig on its rods"):
        sv.simulate(SHIPPED.params, (0, 0), (0, 0), 1.0, engine="scipy", scale=SHIPPED.scale, liquid=settings,
                    tank=SHIPPED.tank, excitation=SHIPPED.excitation, orbit={"branch": "in", "amplitude": 1.1})


def test_engine_functions_refuse_a_rod_state():
    for run in (simulate_scipy_table, simulate_mujoco_table):
        with pytest.raises(InputError, match=r"x2 and v2 \(the rods\) must be 0"):
            run(SHIPPED.params, _motion(), M_LIQ, (0.0, 0.0), (0.0, 0.1), 1.0, scale=SHIPPED.scale)


def test_table_engines_are_the_registrys():
    assert set(TABLE_ENGINES) <= set(sv.ENGINES)


# ---------------------------------------------------------------- the table's motion
def test_finite_differences_against_the_closed_form():
    exact, fd = _motion(), _motion(finite_differences=True)
    assert exact.analytic and not fd.analytic
    A, w = 0.005, 2.2003
    t = np.linspace(0.0, 55.0, 501)
    acc = max(abs(fd.acceleration(s) - exact.acceleration(s)) for s in t) / (A * w * w)
    vel = max(abs(fd.velocity(s) - exact.velocity(s)) for s in t) / (A * w)
    # the module's error statement: truncation 7e-12 and rounding 2.4e-11 (1 + w0 t), w0 t <= 120: 3e-9
    assert acc < 5e-9 and vel < 1e-10
    assert abs(exact.acceleration(0.7) + w * w * exact.position(0.7)) < 1e-15  # X'' = -w^2 X, in closed form


def test_acceleration_field_kinds():
    exact = _motion(HARMONIC + " + " + HARMONIC.replace("2.2003", "1.1"))
    field = exact.acceleration_field()
    assert field.kind == "sum" and all(t.kind == "harmonic" for t in field.terms())
    t = 3.3
    assert field.force(t * PHYS.time_scale)[0] * PHYS.g * PHYS.theta0 == pytest.approx(-exact.acceleration(t),
                                                                                        rel=1e-13)
    chirp = _motion("chirp(axis=x, amplitude=0.002, omega_start=1.0, omega_end=3.0, duration=20.0, units=physical)")
    field = chirp.acceleration_field()
    assert isinstance(field, TableAccelerationField) and not chirp.analytic
    assert field.force(t * PHYS.time_scale)[0] * PHYS.g * PHYS.theta0 == pytest.approx(-chirp.acceleration(t),
                                                                                        rel=1e-12)
    assert field.describe().startswith("-d2/dt2 of [chirp(") and field.to_spec()["of"]["kind"] == "chirp"
    assert table_motion(None, PHYS).acceleration_field() is None


# ---------------------------------------------------------------- the equations
def test_the_tables_acceleration_is_the_field_minus_x_ddot():
    """Eq. (8t) driven by X'' equals the fixed tank under the field F_x = -X'' (the translating frame)."""
    motion = _motion()
    driven = ShakeTableFull(PHYS, motion.acceleration)
    held = ShakeTableFull(PHYS, lambda t: 0.0, excitation=motion.acceleration_field())
    kw = dict(method="DOP853", rtol=1e-12, atol=1e-14, t_eval=np.linspace(0.0, 60.0, 121))
    a = solve_ivp(driven.rhs, (0.0, 60.0), [0.3, 0.0], **kw)
    b = solve_ivp(held.rhs, (0.0, 60.0), [0.3, 0.0], **kw)
    assert np.max(np.abs(a.y - b.y)) < 1e-10  # both at rtol 1e-12: the two forms are the same equation


@pytest.mark.parametrize("system", ["full", "eq14"])
def test_jacobians_are_the_derivatives_of_the_rhs(system):
    motion = _motion()
    model = ShakeTableFull(PHYS, motion.acceleration) if system == "full" else ShakeTableEq14(DIM, PHYS,
                                                                                               motion.acceleration)
    for y in ([0.4, 0.2], [1.05, -0.7]):
        J = model.jac(1.3, y)
        for j in range(2):
            e = np.zeros(2)
            e[j] = 1e-6
            col = (model.rhs(1.3, np.add(y, e)) - model.rhs(1.3, np.subtract(y, e))) / 2e-6
            assert np.allclose(J[:, j], col, rtol=1e-6, atol=1e-6)  # central difference: O(1e-12) error


def test_radau_with_the_jacobian_agrees_with_dop853():
    motion = _motion()
    for model in ("full", "eq14"):
        a = simulate_scipy_table(SHIPPED.params, motion, M_LIQ, (0.5, 0.0), (0.0, 0.0), 20.0, model=model,
                                 scale=SHIPPED.scale)
        b = simulate_scipy_table(SHIPPED.params, motion, M_LIQ, (0.5, 0.0), (0.0, 0.0), 20.0, model=model,
                                 scale=SHIPPED.scale, method="Radau", rtol=1e-10, atol=1e-12)
        assert np.max(np.abs(a.x - b.x)) < 1e-7  # Radau at rtol 1e-10 over 20 t_bar


def test_eq14_is_the_linearisation_at_small_amplitude():
    motion = _motion("harmonic(axis=x, amplitude=0.0005, omega=1.0, units=physical)")
    full = simulate_scipy_table(SHIPPED.params, motion, M_LIQ, (0.0, 0.0), (0.0, 0.0), 40.0, scale=SHIPPED.scale)
    lin = simulate_scipy_table(SHIPPED.params, motion, M_LIQ, (0.0, 0.0), (0.0, 0.0), 40.0, model="eq14",
                               scale=SHIPPED.scale)
    amp = float(np.max(np.abs(full.x[:, 0])))
    # theta <= 0.01 rad: sin and cos depart from theta and 1 by theta^2/6 and theta^2/2 = 5e-5 of the terms
    assert np.max(np.abs(full.x[:, 0] - lin.x[:, 0])) < 1e-3 * amp
    assert lin.source == "scipy-eq14" and full.source == "scipy"


# ---------------------------------------------------------------- the engines and the record
@pytest.fixture(scope="module")
def pair():
    kw = dict(excitation=SHIPPED.excitation, dt_out=0.05, scale=SHIPPED.scale, tank=SHIPPED.tank,
              liquid=SHIPPED.liquid)
    return {e: sv.simulate(SHIPPED.params, (0.2, 0.0), (0.0, 0.0), 30.0, engine=e, **kw)
            for e in ("scipy", "mujoco-tree")}


def test_scipy_and_mujoco_tree_agree(pair):
    a, b = pair["scipy"], pair["mujoco-tree"]
    # 1e-9: RK4 at the default 0.99 ms errs by some 1e-11 here (case shake-table.scipy-vs-mujoco-tree), the
    # paper's point bob (scipy) against the rig's 1e-8 kg m^2 by some 1e-10
    assert np.max(np.abs(a.x - b.x)) < 1e-9 and np.max(np.abs(a.v - b.v)) < 1e-9
    assert b.meta["passive"] == "native" and a.meta["mounting"] == b.meta["mounting"] == "shake-table"


@pytest.mark.parametrize("engine", ["scipy", "mujoco-tree"])
def test_record_is_the_paper_coordinates_and_newton(pair, engine):
    tr = pair[engine]
    rec = tr.meta["shake_table"]
    c = rec.columns
    P = tr.physical
    assert np.allclose(c["t"] * P.time_scale, tr.t, rtol=1e-13, atol=1e-13)
    assert np.allclose(tr.x[:, 1], np.arcsin(c["X"] / P.L) / P.theta0, rtol=0, atol=1e-15)
    assert np.allclose(c["theta"], tr.x[:, 0] * P.theta0, rtol=0, atol=1e-15)
    # force = -dP/dt: the momentum's central difference over the samples (dt = 22.8 ms) errs by dt^2/6 P'''
    dt = c["t"][1] - c["t"][0]
    dP = (c["momentum"][2:] - c["momentum"][:-2]) / (2 * dt)
    assert np.max(np.abs(dP + c["force"][1:-1])) < 2e-3 * np.max(np.abs(c["force"]))
    # a_bob is the relative acceleration l (theta'' cos - theta'^2 sin): MuJoCo's from its own site, scipy's defined so
    l = P.l
    kin = l * (c["theta_ddot"] * np.cos(c["theta"]) - c["theta_dot"] ** 2 * np.sin(c["theta"]))
    assert np.max(np.abs(c["a_bob"] - kin)) < 1e-9 * np.max(np.abs(kin))
    assert rec.info["m_liquid"] == M_LIQ and rec.to_csv().splitlines()[0].startswith("t,X,X_dot,X_ddot")


def test_finite_difference_field_on_the_python_callback():
    exact = _motion()
    fd = _motion(finite_differences=True)
    a = simulate_mujoco_table(SHIPPED.params, exact, M_LIQ, (0.0, 0.0), (0.0, 0.0), 10.0, scale=SHIPPED.scale)
    b = simulate_mujoco_table(SHIPPED.params, fd, M_LIQ, (0.0, 0.0), (0.0, 0.0), 10.0, scale=SHIPPED.scale)
    assert a.meta["passive"] == "native" and b.meta["passive"] == "python"
    # X'' by differences errs by 3e-9 of its amplitude at most (module statement): x1 moves far less
    assert np.max(np.abs(a.x - b.x)) < 1e-10
    f_a, f_b = (t.meta["shake_table"].columns["force"] for t in (a, b))
    assert np.max(np.abs(f_a - f_b)) < 1e-8 * np.max(np.abs(f_a))
    assert b.meta["shake_table"].info["derivatives"] == "finite differences"


def test_a_table_at_rest_is_a_fixed_tank():
    rest = table_motion(None, PHYS)
    a = simulate_scipy_table(SHIPPED.params, rest, M_LIQ, (0.5, 0.0), (0.0, 0.0), 10.0, scale=SHIPPED.scale)
    b = simulate_mujoco_table(SHIPPED.params, rest, M_LIQ, (0.5, 0.0), (0.0, 0.0), 10.0, scale=SHIPPED.scale)
    assert np.all(a.x[:, 1] == 0.0) and np.all(b.x[:, 1] == 0.0)
    assert np.max(np.abs(a.x - b.x)) < 1e-9  # as test_scipy_and_mujoco_tree_agree
    # the pendulum alone pushes the tank: force = -m a_bob
    c = a.meta["shake_table"].columns
    assert np.allclose(c["force"], -PHYS.m * c["a_bob"], rtol=1e-14, atol=0)


def test_a_table_moving_the_tank_beyond_the_rods_length_is_refused():
    far = _motion("harmonic(axis=x, amplitude=1.5, omega=0.1, units=physical)")
    with pytest.raises(sv.EngineError, match=r"moves the tank 1.5 m, beyond the rods' length L = 1 m"):
        simulate_scipy_table(SHIPPED.params, far, M_LIQ, (0.0, 0.0), (0.0, 0.0), 1.0, scale=SHIPPED.scale)


# ---------------------------------------------------------------- sloshval run --out
def test_run_out_writes_the_table_record(tmp_path, cli):
    out = tmp_path / "out"
    code, text, _ = cli("run", TABLE, "--engine", "scipy", "--engine", "mujoco-tree", "--out", str(out), "--json")
    assert code == 0
    assert sorted(os.listdir(out)) == ["mujoco-tree.csv", "mujoco-tree.table.csv", "scipy.csv", "scipy.table.csv"]
    summary = json.loads(text)
    assert summary["engines"]["scipy"]["shake_table"]["max_abs_force_N"] > 0
    assert summary["pairs"]["scipy|mujoco-tree"]["max_abs"] < 1e-9
    data = np.loadtxt(out / "scipy.table.csv", delimiter=",", skiprows=1)
    assert data.shape == (SHIPPED_SAMPLES, 10)


SHIPPED_SAMPLES = int(math.floor((SHIPPED.t_end + 1e-9) / SHIPPED.dt_out)) + 1


def test_run_refuses_an_engine_without_the_mounting_before_computing(tmp_path, cli):
    before = sorted(os.listdir(tmp_path))
    code, _, err = cli("run", TABLE, "--engine", "scipy", "--engine", "pinocchio-tree", "--out", str(tmp_path / "o"))
    assert code == 2 and "engine `pinocchio-tree` has no shake-table mounting" in err and err.count("\n") == 1
    assert sorted(os.listdir(tmp_path)) == before


def test_a_users_function_with_a_y_value_is_refused_where_it_appears():
    from sloshval.inputs.excitation.physical import Physical
    from sloshval.inputs.excitation.python import Python

    exc = Physical(profile=Python.from_callable(lambda t: (1e-3 * math.sin(t), 1e-4))).bind(PHYS)
    motion = table_motion(exc, PHYS)  # no axis to read: the y value shows when X is evaluated
    with pytest.raises(InputError, match=r"gives a y value 0.0001 at t = [0-9.e-]+ s: the shake table moves the tank "
                                         r"horizontally only"):
        simulate_scipy_table(SHIPPED.params, motion, M_LIQ, (0.0, 0.0), (0.0, 0.0), 1.0, scale=SHIPPED.scale)
    smooth = Physical(profile=Python.from_callable(lambda t: (1e-3 * math.sin(t), 0.0))).bind(PHYS)
    fd = table_motion(smooth, PHYS)
    assert not fd.analytic and fd.acceleration(0.4) == pytest.approx(-1e-3 * math.sin(0.4), rel=1e-7)


def test_a_sweep_of_a_pendulum_engine_on_a_shake_table_is_refused():
    from sloshval.sweeps.plan import plan_sweep

    with pytest.raises(InputError, match=r"--engine scipy: on a shake-table scenario a sweep runs the liquid engine "
                                         r"only"):
        plan_sweep(SHIPPED, {"excitation.omega": [2.0, 2.2]}, engine="scipy")



def test_a_failed_table_run_names_the_pendulums_last_state():
    from sloshval.engines.scipy import _FiniteRhs

    rhs = _FiniteRhs(lambda t, y: y, 2, "scipy", 10.0)
    rhs(1.5, np.array([0.25, -0.5]))
    assert rhs.describe() == "; last state reached at t_bar=1.5: x1 = 0.25, x1' = -0.5"
