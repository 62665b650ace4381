"""Scenario files, the engine registry, and scipy against MuJoCo for every excitation kind."""

import glob
import math
import os
import textwrap

import numpy as np
import pytest
import scipy.linalg

from sloshval.engines.registry import ENGINE_NAMES, initial_state, run_engine, run_engines
from sloshval.engines.scipy import simulate_scipy
from sloshval.inputs.excitation.analytic import Chirp, Harmonic, Pulse, Random, Sawtooth
from sloshval.inputs.excitation.base import NoExcitation, Sum
from sloshval.inputs.excitation.python import Python
from sloshval.inputs.excitation.table import Table
from sloshval.inputs.orbit import OrbitSpec
from sloshval.inputs.scenario import Scenario, load_scenario
from sloshval.model.params import DimensionlessParams, PhysicalParams, Scale
from sloshval.model.trajectory import output_grid

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENARIOS = os.path.join(ROOT, "models", "scenarios")
FUNCS = os.path.join(ROOT, "tests", "data", "excitation_functions.py")
SHIPPED = sorted(glob.glob(os.path.join(SCENARIOS, "*.toml")))


def write(path, text):
    path.write_text(textwrap.dedent(text))
    return str(path)


MINIMAL = """
    name = "t"
    [params]
    nu = 0.5
    [initial]
    x = [0.0, 0.0]
    v = [0.1, 0.0]
    [run]
    t_end = 2.0
"""


# ---------------------------------------------------------------- shipped scenarios
def test_the_paper_cases_ship():
    names = {os.path.basename(p) for p in SHIPPED}
    for needed in ("fig08a-in-phase.toml", "fig08b-in-phase.toml", "fig09a-out-of-phase.toml",
                   "fig09b-out-of-phase.toml", "fig11a-parametric.toml", "fig11b-parametric.toml",
                   "fig12a-lateral-sawtooth.toml", "fig12b-lateral-sawtooth.toml", "free-vibration.toml",
                   "forced-harmonic.toml"):
        assert needed in names


@pytest.mark.parametrize("path", SHIPPED, ids=os.path.basename)
def test_shipped_scenarios_load(path):
    sc = load_scenario(path)
    assert sc.name == os.path.basename(path)[:-5]
    assert set(sc.engines) <= set(ENGINE_NAMES) and sc.excitation.is_bound
    assert sc.t_end > 0 and sc.dt_out == pytest.approx(sc.dt_out)


@pytest.mark.parametrize("fig,branch,detuning", [("fig08a-in-phase", "in", 0.001), ("fig08b-in-phase", "in", 0.005),
                                                  ("fig09a-out-of-phase", "out", 0.02),
                                                  ("fig09b-out-of-phase", "out", 30.0)])
def test_free_orbit_figures_carry_the_paper_detunings(fig, branch, detuning):
    sc = load_scenario(os.path.join(SCENARIOS, f"{fig}.toml"))
    assert sc.orbit == OrbitSpec(branch=branch, detuning=detuning)
    assert (sc.params.n, sc.params.beta, sc.params.lam, sc.params.mu, sc.params.nu) == (6, 1.0, 0.5, 0.5, 0.5)
    assert sc.x0 is None and "sttt" in sc.engines


@pytest.mark.parametrize("fig,mode", [("fig11a-parametric", 0), ("fig11b-parametric", 1)])
def test_fig11_excites_at_twice_the_parametric_frequency(fig, mode):
    sc = load_scenario(os.path.join(SCENARIOS, f"{fig}.toml"))
    P = sc.params
    exc = sc.excitation
    assert isinstance(exc, Harmonic) and exc.axis == "y" and exc.amplitude == 1.07
    p = -4 * exc.amplitude / math.pi**2  # p = 2 int_0^1 f_y(a z) z dz for p0 cos(pi tau)
    B = np.array([[P.lam, 1.0], [1.0, 1 / (P.lam * P.mu)]])
    K = np.array([[P.lam * (1 - p), 0.0], [0.0, P.nu**2 / (P.lam * P.mu) + p / P.mu]])
    # roots of det(K + pP - W^2 B) (docs/errata.md item 9)
    omega_p = np.sqrt(scipy.linalg.eigh(K, B, eigvals_only=True))
    # the file gives 2 omega_p to 8 significant digits
    assert exc.omega == pytest.approx(2 * omega_p[mode], rel=1e-7)


# ---------------------------------------------------------------- schema
def test_physical_table_converts_through_physical_params(tmp_path):
    path = write(tmp_path / "p.toml", """
        name = "si"
        [physical]
        M = 3.0
        m = 1.2
        L = 0.8
        l = 0.3
        k = 80.0
        b = 0.5
        theta0 = 0.12
        n = 4
        [initial]
        x = [0.5, 0.0]
        [run]
        t_end = 1.0
    """)
    sc = load_scenario(path)
    phys = PhysicalParams(M=3.0, m=1.2, L=0.8, l=0.3, k=80.0, b=0.5, theta0=0.12, n=4)
    assert sc.params == phys.to_dimensionless()
    assert sc.scale == Scale(M=3.0, L=0.8, g=9.81)
    assert sc.x0 == (0.5, 0.0) and sc.v0 == (0.0, 0.0)  # v defaults to rest
    assert sc.options.scipy_method == "DOP853" and sc.mujoco_timestep is None


def test_relative_table_path_resolves_against_the_scenario_folder(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "rec.csv").write_text("t,fx,fy\n0,0,0\n1,0.981,0\n3,0,0\n")
    path = write(tmp_path / "s.toml", MINIMAL.replace("t_end = 2.0", "t_end = 2.0\nengines = ['scipy']") + """
        [excitation]
        kind = "table"
        path = "data/rec.csv"
        units = "physical"
    """)
    monkeypatch.chdir(os.path.dirname(ROOT))  # any other working folder
    sc = load_scenario(path)
    assert sc.excitation.path == str(tmp_path / "data" / "rec.csv")
    w = math.sqrt(9.81 / 0.5)  # l = lam L = 0.5 m on the default scale
    # bound to the rig: t = 1 s is t_bar = sqrt(g/l); F_x = 0.981 m/s^2 is f_x = 1; rounding only
    assert sc.excitation.force(w) == (pytest.approx(1.0, abs=1e-15), 0.0)


def test_excitation_array_of_tables_adds_up(tmp_path):
    path = write(tmp_path / "s.toml", MINIMAL + """
        [[excitation]]
        kind = "harmonic"
        axis = "x"
        amplitude = 0.07
        omega = 1.3
        [[excitation]]
        kind = "sawtooth"
        axis = "x"
        p0 = 0.07
        a = 2.5
    """)
    sc = load_scenario(path)
    assert sc.excitation == Sum((Harmonic("x", 0.07, 1.3), Sawtooth("x", 0.07, 2.5)))


def test_with_excitation_replaces_and_binds():
    sc = load_scenario(os.path.join(SCENARIOS, "lateral-sawtooth.toml"))
    sc2 = sc.with_excitation("harmonic(axis=x, amplitude=0.07, omega=1.3)")
    assert sc2.excitation == Harmonic("x", 0.07, 1.3) and sc.excitation == Sawtooth("x", 0.07, 2.5)
    assert sc.with_excitation(None).excitation == NoExcitation()


BAD_SCENARIOS = [
    ("colour = 'red'\n", r"top level: unknown key `colour`"),
    ("[params]\nnu = 0.5\nlamda = 0.5\n", r"\[params\]: unknown key `lamda` \(did you mean `lam`\?\)"),
    ("[params]\nmu = 1.2\n", r"\[params\]: `mu` must lie in \(0, 1\).*got 1.2"),
    ("[params]\nn = 'six'\n", r"\[params\]: `n` must be an integer in \[1, 1073741824\], got 'six'"),
    ("[params]\nnu = 0.5\n[physical]\nM = 2.0\n", r"give \[params\] \(dimensionless\) or \[physical\] \(SI\), not both"),
    ("[physical]\nk = 10.0\n", r"\[physical\]: `k` must be > M L g"),
    ("[physical]\nJ_rod = 0.1\n", r"\[physical\]: unknown key `J_rod`"),
    ("[physical]\nM = 2.0\n[scale]\nM = 2.0\n", r"\[scale\] goes with \[params\] only"),
    ("[scale]\ng = -9.81\n", r"\[scale\]: `g` must be > 0, got -9.81"),
    ("[initial]\nx = [0.0]\n", r"\[initial\] x must be two finite numbers"),
    ("[initial]\nv = [0.0, 'a']\n", r"\[initial\] v\[1\] must be a finite number, got 'a'"),
    ("[initial]\nspeed = 1\n", r"\[initial\]: unknown key `speed`"),
    ("[initial]\norbit = { branch = 'sideways' }\n", r"orbit: `branch` must be \"in\" .* or \"out\" .*, got 'sideways'"),
    ("[initial]\norbit = { detuning = 0.1 }\n", r"orbit needs `branch`"),
    ("[initial]\norbit = { branch = 'in', detuning = 0.1, amplitude = 1.0 }\n", r"give at most one of `detuning`"),
    ("[initial]\norbit = { branch = 'in', phase = 1.0 }\n", r"orbit: unknown key `phase`"),
    ("[run]\nt_end = 2.0\nengines = ['scipy', 'mujoko']\n", r"unknown engine 'mujoko'; did you mean 'mujoco'"),
    ("[run]\nt_end = 2.0\nengines = 'scipy'\n", r"\[run\] engines must be a non-empty list"),
    ("[run]\nt_end = 2.0\nengines = ['scipy', 'scipy']\n", r"lists a name twice"),
    ("[run]\nt_end = 2.0\nmujoco_timestep = 0\n", r"\[run\]: `mujoco_timestep` must be > 0 \(seconds\), got 0"),
    ("[run]\nt_end = 2.0\nscipy_method = 'Euler'\n", r"\[run\]: `scipy_method` must be one of DOP853"),
    ("[run]\nt_end = 2.0\nscipy_inertia = 'heavy'\n", r"\[run\]: `scipy_inertia` must be one of paper"),
    ("[run]\nt_end = 2.0\ntimestep = 0.001\n", r"\[run\]: unknown key `timestep`"),
    ("[run]\nt_end = -1.0\n", r"\[run\] t_end must be > 0, got -1.0"),
    ("[run]\nt_end = 2.0\ndt_out = 3.0\n", r"\[run\] dt_out must be <= t_end"),
    ("[run]\ndt_out = 0.05\n", r"\[run\] t_end is missing"),
    ("[excitation]\nkind = 'harmonc'\n", r"\[excitation\]: unknown excitation kind 'harmonc'; did you mean 'harmonic'"),
    ("[excitation]\nkind = 'harmonic'\naxis = 'x'\namplitude = 1.0\n", r"`harmonic` needs field `omega`"),
    ("[excitation]\nkind = 'table'\npath = 'missing.csv'\n", r"missing.csv: no such table"),
]


def _scenario_text(fragment: str) -> str:
    """MINIMAL with the tables of ``fragment`` replacing (or joining) its own."""
    base = {"params": "[params]\nnu = 0.5\n", "initial": "[initial]\nx = [0.0, 0.0]\nv = [0.1, 0.0]\n",
            "run": "[run]\nt_end = 2.0\n"}
    if "[physical]" in fragment:
        base.pop("params")
    for key in list(base):
        if f"[{key}]" in fragment:
            base.pop(key)
    return 'name = "bad"\n' + fragment + "".join(base.values())


@pytest.mark.parametrize("fragment,match", BAD_SCENARIOS)
def test_bad_scenarios_are_refused_with_the_file_and_key(tmp_path, fragment, match):
    path = tmp_path / "bad.toml"
    path.write_text(_scenario_text(fragment))
    with pytest.raises(ValueError, match=match) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_bad_files(tmp_path):
    with pytest.raises(ValueError, match=r"no such scenario file"):
        load_scenario(tmp_path / "none.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("name = \n")
    with pytest.raises(ValueError, match=r"broken.toml: not valid TOML"):
        load_scenario(bad)
    noname = tmp_path / "noname.toml"
    noname.write_text("[run]\nt_end = 1.0\n")
    with pytest.raises(ValueError, match=r"`name` is missing"):
        load_scenario(noname)


def test_excitation_must_cover_the_run(tmp_path):
    (tmp_path / "short.csv").write_text("t,fx,fy\n0,0,0\n1.5,0,0\n")
    path = write(tmp_path / "s.toml", MINIMAL + """
        [excitation]
        kind = "table"
        path = "short.csv"
    """)
    with pytest.raises(ValueError, match=r"defined on t_bar in \[0.0, 1.5\] only; the run needs \[0, 2.0\]"):
        load_scenario(path)


# ---------------------------------------------------------------- engines
def test_scipy_engine_is_the_reference_with_the_scenario_settings(tmp_path):
    path = write(tmp_path / "s.toml", MINIMAL.replace("t_end = 2.0", "t_end = 2.0\nscipy_rtol = 1e-9\n"
                                                                       "dt_out = 0.1") + """
        [excitation]
        kind = "harmonic"
        axis = "x"
        amplitude = 0.5
        omega = 1.3
    """)
    sc = load_scenario(path)
    got = run_engine("scipy", sc)
    ref = simulate_scipy(sc.params, (0.0, 0.0), (0.1, 0.0), 2.0, dt_out=0.1, excitation=sc.excitation, rtol=1e-9)
    np.testing.assert_array_equal(got.state, ref.state)  # the same call: identical
    np.testing.assert_array_equal(got.t, output_grid(2.0, 0.1))
    assert got.source == "scipy" and got.meta["wall_s"] > 0 and got.meta["rtol"] == 1e-9
    eq14 = run_engine("scipy-eq14", sc)
    assert eq14.source == "scipy-eq14" and np.max(np.abs(eq14.state - got.state)) > 0


def test_engines_get_none_for_no_excitation(monkeypatch):
    import sloshval.engines.scipy as reference

    seen = {}
    real = reference.simulate_scipy

    def spy(*args, **kw):
        seen["excitation"] = kw["excitation"]
        return real(*args, **kw)

    monkeypatch.setattr(reference, "simulate_scipy", spy)
    sc = Scenario(name="free", params=DimensionlessParams(), x0=(0.1, 0.0), v0=(0.0, 0.0), t_end=0.5)
    run_engine("scipy", sc)
    assert seen["excitation"] is None


def test_sttt_refuses_a_scenario_without_an_orbit():
    sc = load_scenario(os.path.join(SCENARIOS, "free-vibration.toml"))
    with pytest.raises(ValueError, match=r"engine `sttt` needs a periodic orbit.*'free-vibration' starts from an "
                                         r"arbitrary state"):
        run_engine("sttt", sc)


def test_unknown_engine_suggests_a_name():
    sc = Scenario(name="free", params=DimensionlessParams(), x0=(0.1, 0.0), v0=(0.0, 0.0), t_end=0.5)
    with pytest.raises(ValueError, match=r"unknown engine 'mujoco_tree'; did you mean 'mujoco-tree'"):
        run_engine("mujoco_tree", sc)
    with pytest.raises(ValueError, match=r"unknown engine 'sipy'"):
        run_engines(["scipy", "sipy"], sc)


def test_orbit_scenario_starts_other_engines_on_the_orbit():
    from sloshval.engines import (
        sttt as sttt_engine,  # part of the package: an import failure is a failure, not a skip
    )

    sc = load_scenario(os.path.join(SCENARIOS, "fig09a-out-of-phase.toml")).replace(t_end=1.0)
    series = sttt_engine.sttt_trajectory(sc.params, sc.orbit, 1.0, sc.dt_out)
    x0, v0 = initial_state(sc)
    assert x0 == tuple(series.x[0]) and v0 == tuple(series.v[0])
    num = run_engine("scipy", sc)
    np.testing.assert_array_equal(num.state[0], series.state[0])


# ---------------------------------------------------------------- scipy against MuJoCo, every kind
def _kind_examples(tmp_dir):
    h = 0.05
    t = np.arange(0.0, 6.0 + h / 2, h)
    rows = "\n".join(f"{x:.17g},{0.3 * math.sin(0.7 * x):.17g},{0.2 * math.cos(1.1 * x):.17g}" for x in t)
    csv = os.path.join(tmp_dir, "rec.csv")
    with open(csv, "w") as fh:
        fh.write("t,fx,fy\n" + rows + "\n")
    return {
        "none": NoExcitation(),
        "harmonic": Harmonic("x", 0.5, 1.3),
        "sawtooth": Sawtooth("x", 0.5, 1.2),
        "chirp": Chirp("y", 0.3, 0.5, 3.0, 8.0),
        "pulse": Pulse(1.5, 3.0, 0.5, form="lane-change"),
        "random": Random("x", 0.3, 0.5, 3.0, 4),
        "table": Table(csv),
        "python": Python(f"{FUNCS}:smooth"),
    }


KINDS = ["none", "harmonic", "sawtooth", "chirp", "pulse", "random", "table", "python"]

# (MuJoCo engine, rig whose inertias scipy gets, tolerance on the max state error, reason)
RIGS = [
    # The MuJoCo engine states about 1e-9 for the tree rig at 1e-4 s against scipy with the
    # same inertias; the excitation's slope jumps (saw-tooth corners, table samples) add RK4
    # errors of order h^3 |jump f'| ~ 1e-11 each. Measured (t_end 2): at most 3.1e-11 (pulse).
    ("mujoco-tree", "tree", 1e-9),
    # The parallelogram's connect constraint adds an error falling as the timestep squared,
    # 3e-7 at 5e-4 s (DEFAULT_TIMESTEP, engines.mujoco.steps), so about 1.2e-8 at 1e-4 s. Measured: at most 2.7e-10.
    ("mujoco", "parallelogram", 2e-8),
]


@pytest.mark.parametrize("engine,rig,tol", RIGS, ids=[r[0] for r in RIGS])
@pytest.mark.parametrize("kind", KINDS)
def test_scipy_and_mujoco_agree_for_every_excitation_kind(tmp_path, kind, engine, rig, tol):
    exc = _kind_examples(str(tmp_path))[kind]
    sc = Scenario(name=f"agree-{kind}", params=DimensionlessParams(delta1=0.01), x0=(0.3, 0.0), v0=(0.8, 0.1),
                  excitation=exc, t_end=2.0,
                  # scipy far tighter than MuJoCo (its default rtol 1e-11 leaves 1e-8 across the
                  # pulse's and table's non-smooth points), with the rig's own small inertias
                  options={"scipy_inertia": rig, "scipy_rtol": 1e-13, "scipy_atol": 1e-14,
                           "mujoco_timestep": 1e-4})
    ref = run_engine("scipy", sc)
    mj = run_engine(engine, sc)
    assert mj.source == engine and len(mj) == len(ref) == 41
    assert ref.amplitude() > 0.5  # the pendulum reaches the wall region: the test exercises the impacts
    assert ref.max_state_error(mj) <= tol
