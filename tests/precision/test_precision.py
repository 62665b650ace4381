"""The work-precision study: every output on a short span, the bad-input table, the fitted orders."""

from __future__ import annotations

import json
import os

import pytest

from sloshval.core.errors import InputError
from sloshval.precision import study, write_outputs
from sloshval.precision.output import OUTPUT_FILES
from sloshval.precision.plan import MAX_RUNGS

SHIPPED = os.path.join(os.path.dirname(__file__), "..", "..", "models", "scenarios", "precision-free-impact.toml")


def _interval() -> float:
    import sloshval as sv

    sc = sv.load_scenario(SHIPPED)
    return sc.dt_out / sc.params.to_physical(sc.scale).time_scale


@pytest.fixture(scope="module")
def smooth(tmp_path_factory) -> str:
    """The shipped study's rig and set, started at x1 = 0.6 at rest: it never reaches the wall
    (|x1| < 1 throughout), so every integrator is in its asymptotic range."""
    text = open(SHIPPED).read().replace("x = [1.2, 0.3]", "x = [0.6, 0.2]").replace("v = [0.0, 0.5]", "v = [0.0, 0.0]")
    path = tmp_path_factory.mktemp("smooth") / "smooth.toml"
    path.write_text(text)
    return str(path)


def test_short_study_writes_every_output(tmp_path):
    iv = _interval()
    result = study(SHIPPED, integrators=("RK4", "Euler"), timesteps=[iv / 3, iv / 6], methods=("DOP853",),
                   rtols=[1e-4, 1e-6], repeats=2, t_end=1.0, pinocchio=False)
    labels = {r["column"] for r in result.rows}
    assert labels == {"mujoco RK4", "mujoco Euler", "scipy DOP853"}
    assert all(r["status"] == "ok" and r["repeats"] == 2 for r in result.rows)
    assert all(r["wall_min"] <= r["wall_median"] for r in result.rows)
    rk4 = [r for r in result.rows if r["column"] == "mujoco RK4"]
    assert [r["force_evals"] for r in rk4] == [4 * r["steps"] for r in rk4]  # 4 passive calls per RK4 step
    assert rk4[0]["steps"] == 3 * 20  # 20 output intervals of 3 steps each, no step-doubling extra
    paths = write_outputs(result, str(tmp_path / "out"))
    assert sorted(os.listdir(tmp_path / "out")) == sorted(OUTPUT_FILES)
    import pandas as pd

    frame = pd.read_parquet(paths["precision.parquet"])
    assert len(frame) == len(result.rows) and {"err_x1", "err_state", "wall_median", "force_evals"} <= set(frame)
    summary = json.loads(open(paths["precision.json"]).read())
    assert summary["reference"]["method"] == "DOP853" and summary["reference"]["rtol"] == 1e-12
    for name in ("work-precision.png", "error-step.png"):
        assert open(tmp_path / "out" / name, "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_command_writes_outputs_rrd_and_json(tmp_path, capsys):
    from sloshval.cli import main

    iv = _interval()
    rrd = tmp_path / "p.rrd"
    status = main(["precision", SHIPPED, "--integrators", "RK4", "--timesteps", f"{iv / 3!r},{iv / 6!r}",
                   "--methods", "RK45", "--rtols", "1e-5", "--repeats", "1", "--t-end", "0.5", "--no-pinocchio",
                   "--out", str(tmp_path / "o"), "--rrd", str(rrd), "--json"])
    assert status == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["orders"]) == {"mujoco RK4", "scipy RK45"} and out["rrd"] == str(rrd)
    assert rrd.stat().st_size > 0 and sorted(os.listdir(tmp_path / "o")) == sorted(OUTPUT_FILES)


BAD = [
    (dict(integrators=("RK5",)), r"`integrators`: unknown MuJoCo integrator 'RK5' \(known: RK4, Euler"),
    (dict(integrators=(), methods=()), r"no column to study"),
    (dict(timesteps=[]), r"`timesteps` is empty"),
    (dict(timesteps=[1e-4 * (k + 1) for k in range(MAX_RUNGS + 1)]), rf"`timesteps` has {MAX_RUNGS + 1} rungs: at most"),
    (dict(timesteps=[1e-3]), r"`timesteps`: 0.001 s does not divide the output interval .* divisors either side"),
    (dict(timesteps=[-1e-3]), r"`timesteps` must hold finite numbers > 0"),
    (dict(rtols=[]), r"`rtols` is empty"),
    (dict(rtols=[1e-2]), r"`rtols` must lie in \(0, 0.001\]"),
    (dict(methods=("RK23",)), r"`methods`: unknown scipy method 'RK23'"),
    (dict(tol=0.0), r"`tol` must be a finite number > 0 .* got 0.0"),
    (dict(tol=-1e-3), r"`tol` must be a finite number > 0 .* got -0.001"),
    (dict(repeats=0), r"`repeats` must be an integer in 1..50"),
    (dict(rig="both"), r"`rig` must be one of tree, parallelogram, got 'both'"),
]


@pytest.mark.parametrize("kwargs, message", BAD, ids=[m[:28] for _, m in BAD])
def test_bad_input_is_refused_before_any_run(kwargs, message):
    with pytest.raises(InputError, match=message):
        study(SHIPPED, **kwargs)


@pytest.mark.parametrize("argv, message", [
    (["--integrators", "Verlet"], "unknown MuJoCo integrator 'Verlet'"),
    (["--timesteps", "0.001"], "does not divide the output interval"),
    (["--rtols", ""], "--rtols '' is empty"),  # the option as written, never taken as absent
    (["--timesteps", ""], "--timesteps '' is empty"),
    (["--timesteps", ",".join(f"{1e-4 * (k + 1):g}" for k in range(MAX_RUNGS + 1))],
     f"`timesteps` has {MAX_RUNGS + 1} rungs: at most"),
    (["--rtols", ",".join(f"{10.0 ** -(4 + k / 4):.3g}" for k in range(40))], "`rtols` has 40 rungs"),
    (["--tol", "-1"], "`tol` must be a finite number > 0"),
])
def test_command_bad_input_one_line_nothing_written(tmp_path, capsys, argv, message):
    from sloshval.cli import main

    out = tmp_path / "never"
    status = main(["precision", SHIPPED, *argv, "--out", str(out), "--rrd", str(tmp_path / "never.rrd")])
    err = capsys.readouterr().err.strip()
    assert status == 2 and message in err and len(err.splitlines()) == 1
    assert not out.exists() and not (tmp_path / "never.rrd").exists() and os.listdir(tmp_path) == []


def test_fitted_orders_on_a_smooth_stretch(smooth):
    """RK4 converges at 4, Euler at 1 where the wall is never met. Measured: 4.002 and 1.008 over
    h_bar = 0.0063..0.05 (10 t_bar). Tolerances: +-0.15 for RK4 (its next term, order 5, bends
    the slope by about h/T ~ 1 % at the coarsest rung; 0.15 leaves room for a different
    libm and still tells 4 from 3 or 5) and +-0.05 for Euler (its relative second-order term is
    of order h_bar ~ 0.05 at the coarsest rung, the measured bend 0.015)."""
    iv = _interval()
    result = study(smooth, integrators=("RK4", "Euler"), timesteps=[iv / k for k in (1, 2, 4, 8)], methods=(),
                   repeats=1, t_end=10.0, pinocchio=False)
    rk4, euler = result.orders["mujoco RK4"], result.orders["mujoco Euler"]
    assert rk4["rungs"] >= 3 and rk4["order"] == pytest.approx(4.0, abs=0.15)
    assert euler["rungs"] == 4 and euler["order"] == pytest.approx(1.0, abs=0.05)


def test_pinocchio_column_when_the_engine_is_there():
    """The rig's Pinocchio engine joins as a column over the rtol ladder; without it, the column is
    skipped with the reason (never a silent gap)."""
    from sloshval.engines.registry import ENGINES

    result = study(SHIPPED, integrators=("RK4",), timesteps=[_interval() / 6], methods=(), rtols=[1e-6, 1e-8],
                   repeats=1, t_end=1.0)
    if "pinocchio-tree" in result.skipped:
        assert result.skipped["pinocchio-tree"]
        pytest.skip(f"pinocchio-tree: {result.skipped['pinocchio-tree']}")
    assert "pinocchio-tree" in ENGINES
    rows = [r for r in result.rows if r["column"] == "pinocchio-tree"]
    assert [r["rtol"] for r in rows] == [1e-6, 1e-8] and all(r["status"] == "ok" for r in rows)
    # the same rig's equations by another library: at rtol 1e-8 its error is far below the motion (measured
    # 1e-8-ish over 1 t_bar); 1e-5 leaves room for the pre-asymptotic steps of its DOP853
    assert rows[-1]["err_state"] < 1e-5


def test_every_column_of_a_study_has_a_colour_of_its_own():
    """The work-precision diagram tells its columns apart by colour: the labels a study makes
    (study.py: "mujoco <integrator>", "scipy <method>", the rig's Pinocchio engine, "sttt")."""
    from sloshval.core.options import MUJOCO_INTEGRATORS
    from sloshval.precision.output import _style

    labels = [f"mujoco {i}" for i in MUJOCO_INTEGRATORS] + [f"scipy {m}" for m in ("RK45", "DOP853", "Radau", "LSODA")]
    for engine in ("pinocchio-tree", "pinocchio"):
        colours = [_style(label, i)[0] for i, label in enumerate([*labels, engine, "sttt"])]
        assert len(set(colours)) == len(colours), colours
