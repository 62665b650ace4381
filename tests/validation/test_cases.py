"""The validation cases, run by pytest from the same registry as `sloshval validate`,
and the case machinery itself (a failing comparison or check fails; a discrepancy is not a pass)."""

import json
import math

import pytest

from sloshval.validation.cases import (
    CLAIM_RULE,
    Case,
    Check,
    Claim,
    Measurement,
    all_cases,
    claim_tolerance,
    decide,
    get_case,
    run_case,
)

CASES = all_cases()


def _param(case):
    marks = [pytest.mark.slow] if case.slow else []
    return pytest.param(case.id, id=case.id, marks=marks)


@pytest.mark.parametrize("case_id", [_param(c) for c in CASES])
def test_case(case_id):
    result = run_case(case_id, quick=False)
    if result.status == "skipped":
        pytest.skip(result.note)
    # a discrepancy is a documented finding of the paper (engines agree, paper missed): not a failure
    assert result.status in ("pass", "discrepancy"), f"{case_id}: {result.note}"


def _case(tol=1e-3, claim=None):
    return Case(id="t", figure="test", title="t", engines=("a", "b"), quantity="q", tolerance=tol,
                reason="test", run=lambda quick: Measurement(), claim=claim)


CLAIM = Claim(text="x ~ 0.2", lo=0.15, hi=0.25, wording="one significant digit")
PAIRS = {"a vs exact": 1e-6, "b vs exact": 1e-2}
OK = Check("tilt", 1e-10, 2e-9, "constraint softness")
BAD = Check("tilt", 3e-9, 2e-9, "constraint softness")

VERDICTS = [
    (_case(), Measurement(measured=1.0, expected=1.0, error=0.0), "pass"),
    (_case(), Measurement(measured=1.1, expected=1.0, error=0.1), "fail"),
    (_case(), Measurement(error=float("nan")), "fail"),
    (_case(), Measurement(skipped="native path unavailable"), "skipped"),
    (_case(claim=CLAIM), Measurement(error=1e-4, claim_values={"a": 0.2, "b": 0.2001}), "pass"),
    (_case(claim=CLAIM), Measurement(error=1e-4, claim_values={"a": 0.30, "b": 0.3001}), "discrepancy"),
    (_case(claim=CLAIM), Measurement(error=1e-4, claim_values={"a": 0.30}), "fail"),  # one engine: no finding
    (_case(claim=CLAIM), Measurement(error=0.5, claim_values={"a": 0.30, "b": 0.8}), "fail"),  # engines disagree
    (_case(claim=CLAIM), Measurement(error=1e-4, claim_values={"a": 0.2499, "b": 0.2501}), "fail"),  # undecided
    (_case(claim=CLAIM), Measurement(error=1e-4), "fail"),  # a claim with nothing measured for it
    # named checks: any that does not hold fails the case, whatever the comparison and the claim say
    (_case(), Measurement(error=0.0, checks=(OK,)), "pass"),
    (_case(), Measurement(error=0.0, checks=(BAD,)), "fail"),
    (_case(), Measurement(error=0.0, checks=(Check("slope", float("nan"), 0.1, "fit"),)), "fail"),
    (_case(), Measurement(error=0.0, checks=(Check("unstable", 0, 0, "count", relation="<"),)), "fail"),
    (_case(), Measurement(error=0.0, checks=(Check("reaches the wall", 1.07, 1.0, "impact", relation=">="),)),
     "pass"),
    (_case(claim=CLAIM), Measurement(error=1e-4, checks=(OK, Check("b", 2.0, 1.0, "r")),
                                     claim_values={"a": 0.30, "b": 0.3001}), "fail"),
    # a tolerance per engine pair: each pair against its own
    (_case(tol=PAIRS), Measurement(error={"a vs exact": 1e-8, "b vs exact": 5e-3}), "pass"),
    (_case(tol=PAIRS), Measurement(error={"a vs exact": 1e-5, "b vs exact": 5e-3}), "fail"),  # 1e-5 fits b, not a
    (_case(tol=PAIRS), Measurement(error={"a vs exact": 1e-8}), "fail"),  # a pair missing without a reason
    (_case(tol=PAIRS), Measurement(error={"a vs exact": 1e-8}, not_measured={"b vs exact": "no MuJoCo"}), "pass"),
    (_case(tol=PAIRS), Measurement(error={"a vs exact": 1e-8, "b vs exact": 0.0, "c vs exact": 0.0}), "fail"),
    (_case(tol=PAIRS), Measurement(error=1e-8), "fail"),  # one number where each pair needs its own
    (_case(tol=PAIRS), Measurement(error={"a vs exact": 1e-8, "b vs exact": float("nan")}), "fail"),
]


@pytest.mark.parametrize("case, measurement, status", VERDICTS)
def test_verdicts(case, measurement, status):
    assert decide(case, measurement)[0] == status


def test_notes_name_the_failing_check_and_pair():
    status, note = decide(_case(), Measurement(error=0.0, checks=(Check("slope", 1.0, 2.0, "fit"), BAD)))
    assert status == "fail" and note == "check failed: tilt: 3e-09 <= 2e-09"
    status, note = decide(_case(tol=PAIRS), Measurement(error={"a vs exact": 1e-5, "b vs exact": 5e-3}))
    assert status == "fail" and "a vs exact 1e-05 > tolerance 1e-06" in note


def _printed_eq20(p):
    """Both frequencies from the printed eq. (20) (a plus sign where the minus belongs): omega1 = omega2."""
    from types import SimpleNamespace

    w = math.sqrt((1 + p.nu**2 + math.sqrt((1 - p.nu**2) ** 2 + 4 * p.mu * p.nu**2)) / (2 * (1 - p.mu)))
    return SimpleNamespace(omega1=w, omega2=w)


def test_a_case_fails_on_its_named_check(monkeypatch):
    """fig4.linear-frequencies with the printed eq. (20) in both engines: they agree (error 0), and the
    eq. (22) check fails the case."""
    import sloshval.validation.cases.sttt_cases as sc

    monkeypatch.setattr(sc, "linear_modes", _printed_eq20)
    monkeypatch.setattr(sc, "eigh_check", _printed_eq20)
    result = run_case("fig4.linear-frequencies")
    assert result.measurement.error == 0.0
    assert result.status == "fail" and "check failed: eq. (22)" in result.note, result.note
    shown = result.as_dict()["checks"]
    assert [c["holds"] for c in shown] == [False] and shown[0]["reason"]


def test_native_case_fails_when_a_run_falls_back(monkeypatch):
    """mujoco-native-equals-python compares the plugin with the callback: a run that silently took the
    Python path would agree to the bit, and the path check fails the case."""
    import sloshval.engines.mujoco.engine as me
    from sloshval.engines.mujoco.native import native_status

    ok, why = native_status()
    if not ok:
        pytest.skip(why)
    real = me.simulate_mujoco

    def python_only(params, x0, v0, t_end, *args, native=None, **kwargs):
        return real(params, x0, v0, 0.2, *args, native=False, **kwargs)

    monkeypatch.setattr(me, "simulate_mujoco", python_only)
    result = run_case("mujoco-native-equals-python")
    assert result.measurement.error == 0.0
    assert result.status == "fail" and "runs not on the passive path asked for: 4 <= 0" in result.note, result.note


def test_a_crashing_case_fails():
    from sloshval.validation.cases import _REGISTRY, register

    def boom(quick):
        raise RuntimeError("solver exploded")

    case = Case(id="test.crash", figure="test", title="t", engines=("a",), quantity="q", tolerance=1.0,
                reason="test", run=boom)
    register(case)
    try:
        r = run_case("test.crash")
        assert r.status == "fail" and "solver exploded" in r.note
    finally:
        _REGISTRY.pop("test.crash")


def test_case_needs_reason():
    with pytest.raises(ValueError, match="a tolerance needs its reason"):
        Case(id="x", figure="f", title="t", engines=(), quantity="q", tolerance=1.0, reason=" ", run=None)


@pytest.mark.parametrize("tolerance, match", [
    ({}, "at least one pair"), ({"a vs b": -1.0}, "a vs b must be finite and >= 0"),
    (float("inf"), "tolerance must be finite"), (True, "tolerance must be finite"),
])
def test_case_tolerance_checked(tolerance, match):
    with pytest.raises(ValueError, match=match):
        Case(id="x", figure="f", title="t", engines=(), quantity="q", tolerance=tolerance, reason="r", run=None)


@pytest.mark.parametrize("kwargs, match", [
    (dict(reason=" "), "a bound needs its reason"), (dict(name=""), "a check needs a name"),
    (dict(relation="=="), "`relation` must be one of"), (dict(bound=float("nan")), "`bound` must be a number"),
])
def test_check_fields_checked(kwargs, match):
    args = dict(name="c", value=1.0, bound=2.0, reason="r")
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Check(**args)


def test_check_names_distinct():
    with pytest.raises(ValueError, match="names must be distinct"):
        Measurement(checks=(OK, BAD))


def test_every_case_states_reason_and_figure():
    assert CASES, "no validation case registered"
    for c in CASES:
        assert c.reason.strip() and c.figure.strip() and c.quantity.strip(), c.id
    assert any(c.quick for c in CASES), "validate --quick would run nothing"


def test_claim_tolerances_follow_one_rule():
    """Figs. 7, 11, 12 (and Fig. 9(b)'s "good agreement" under MuJoCo's default integrator) decide a claim by
    two engines measuring the claimed quantity: their tolerance is half a unit in the last digit of the
    number the paper states, and says so."""
    ruled = {c.id for c in CASES if c.claim is not None and c.claim.unit is not None}
    assert ruled == {"fig7.out-of-phase-tank-amplitude", "fig7.out-of-phase-straight", "fig7.in-phase-slope",
                     "fig11.parametric-histories", "fig12.lateral-out-of-phase", "sweep.fig12-lateral",
                     "integrator-mujoco-default-impacting-orbit"}
    for cid in ruled:
        c = get_case(cid)
        assert c.tolerance == claim_tolerance(c.claim) == 0.5 * c.claim.unit, cid
        assert c.reason.startswith(CLAIM_RULE), cid
    with pytest.raises(ValueError, match="`unit` must be"):
        claim_tolerance(CLAIM)


def test_no_case_hides_its_thresholds_behind_a_unit_tolerance():
    # a tolerance of 1 on a normalised error hides the real thresholds: those cases get one per engine pair
    for c in CASES:
        assert c.tolerance != 1.0, c.id


# ---------------------------------------------------------------- `sloshval validate` output
def _long_rows():
    rows = []
    for c in CASES:
        rows.append({"id": c.id + ".and-a-longer-suffix", "measured": [1.23456789e-5 * k for k in range(9)],
                     "expected": {"mujoco-tree": 0.123456789, "scipy": 0.987654321, "exact": 3.14159},
                     "error": {f"engine-{k} vs exact": 1.2345e-7 for k in range(4)}, "tolerance": c.tolerance,
                     "checks": [{"name": "tilt", "holds": True}], "status": "discrepancy",
                     "note": "paper's claim missed: " + ", ".join(["Euler (Python callback) 0.5378"] * 8)})
    return rows


def test_validate_table_fits_120_columns():
    from sloshval.commands.validate import STAR, format_value, notes, table

    rows = _long_rows()
    text = table(rows)
    lines = text.splitlines() + notes(rows)
    assert max(len(line) for line in lines) <= 120
    # every note whole: wrapped, never shortened
    flat_notes = " ".join(line.strip() for line in notes(rows))
    for r in rows:
        assert f"{r['id']}: {r['note']}" in flat_notes
    # every id whole, on a line of its own when the ids leave the values too little room
    assert "~" not in text
    for r in rows:
        assert any(line == r["id"] or line.startswith(r["id"] + " ") for line in text.splitlines()), r["id"]
    # no value is hidden: a list shows its leading elements in its cell, a dict that fits no cell is
    # referenced and written whole below, a per-pair error shows its worst pair, starred
    flat = " ".join(line.strip() for line in text.splitlines())
    assert all("[0, " in line for line in text.splitlines()[2:2 + len(rows)] if line.endswith("DISCREPANCY"))
    assert format_value(rows[0]["expected"]) in flat
    assert "1.23e-07*" in text and STAR in text


def test_validate_table_puts_values_in_their_cells():
    from sloshval.commands.validate import table

    rows = [{"id": c.id, "measured": 0.000538022, "expected": 2, "error": 0.000538022, "tolerance": 0.1,
             "checks": [], "status": "pass"} for c in CASES]
    text = table(rows)
    assert max(len(line) for line in text.splitlines()) <= 120
    assert "[1]" not in text and "~" not in text  # scalars fit: no reference, no cut
    for c in CASES:
        row = next(line for line in text.splitlines() if line.startswith(c.id + " "))
        assert "0.000538022" in row and "0.000538" in row.replace("0.000538022", "", 1)


def test_claims_read_as_stated():
    fig10 = get_case("fig10.omega-p").claim
    assert fig10.shown() == "> 0"
    assert Claim(text="t", lo=0.1, hi=math.inf, wording="w").shown() == ">= 0.1"
    assert CLAIM.shown() == "[0.15, 0.25]"
    # the default integrator's case applies the paper's standard to MuJoCo: its verdict says so
    euler = get_case("integrator-mujoco-default-impacting-orbit").claim
    assert "applied to MuJoCo" in euler.source and not euler.source.startswith("paper's claim")
    case = _case(claim=CLAIM)
    status, note = decide(case, Measurement(error=1e-4, claim_values={"a": 0.30, "b": 0.3001}))
    assert status == "discrepancy" and note == "paper's claim missed: a 0.3, b 0.3001, against [0.15, 0.25]"


def test_validate_terminal_short_json_whole(capsys):
    from sloshval.cli import main

    assert main(["validate", "--case", "fig4.linear-frequencies", "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert max(len(line) for line in out.splitlines()) <= 120
    assert "1/1" in out  # the checks column: held/total
    assert main(["validate", "--case", "fig4.linear-frequencies", "--jobs", "1", "--json"]) == 0
    case = json.loads(capsys.readouterr().out)["cases"][0]
    assert len(case["measured"]) == 2 and len(case["measured"][0]) == 60  # whole, not shortened
    assert case["checks"][0]["name"].startswith("eq. (22)") and case["checks"][0]["holds"] is True


def test_validate_submits_longest_first(monkeypatch):
    from sloshval.commands.validate import run_cases, submission_order
    from sloshval.validation.cases import _REGISTRY, register

    order = submission_order(CASES)
    timed = [c.seconds for c in order if c.seconds is not None]
    assert timed == sorted(timed, reverse=True)
    assert all(c.seconds is None for c in order[:len(order) - len(timed)])  # not measured yet: first
    ran = []

    def make(cid):
        def run(quick):
            ran.append(cid)
            return Measurement(error=0.0)
        return run

    fakes = [Case(id=f"test.order.{k}", figure="test", title="t", engines=("a",), quantity="q", tolerance=0.0,
                  reason="test", run=make(f"test.order.{k}"), seconds=s)
             for k, s in enumerate((1.0, 30.0, 5.0, None))]
    for f in fakes:
        register(f)
    try:
        rows, _ = run_cases(fakes, quick=False, jobs=1, keep_data=False, progress=False)
    finally:
        for f in fakes:
            _REGISTRY.pop(f.id)
    assert ran == ["test.order.3", "test.order.1", "test.order.2", "test.order.0"]  # unmeasured, then longest first
    assert [r["id"] for r in rows] == [f.id for f in fakes]  # reported in registry order


def test_report_shows_the_checks(tmp_path):
    from sloshval.validation.cases import Result
    from sloshval.validation.report import write_report

    case = Case(id="test.report", figure="test", title="t", engines=("a", "b"), quantity="q", tolerance=PAIRS,
                reason="per pair", run=None)
    m = Measurement(error={"a vs exact": 1e-8}, not_measured={"b vs exact": "no MuJoCo"},
                    checks=(Check("slope", 0.05, 0.1, "fit spread"), BAD))
    status, note = decide(case, m)
    row = Result(case=case, measurement=m, status=status, note=note, wall_s=0.0).as_dict()
    report = {"versions": {"sloshval": "test"}, "cases": [row], "wall_s": 0.0,
              "summary": {"total": 1, "pass": 0, "discrepancy": 0, "skipped": 0, "fail": 1}}
    write_report(str(tmp_path), report, {})
    md = (tmp_path / "report.md").read_text()
    assert "| 1/2 | fail |" in md  # the table: checks held / checks
    assert "  - slope: 0.05 <= 0.1 (holds): fit spread" in md and "  - tilt: 3e-09 <= 2e-09 (FAILS)" in md
    assert "- not measured: b vs exact: no MuJoCo" in md
    shown = json.loads((tmp_path / "report.json").read_text())["cases"][0]
    assert [c["holds"] for c in shown["checks"]] == [True, False]
    assert shown["not_measured"] == {"b vs exact": "no MuJoCo"}


def test_plain_validate_leaves_out_only_the_extended_cases():
    from sloshval.commands.validate import select_cases

    every = all_cases()
    plain = select_cases(None, quick=False)
    extended = [c for c in every if c.extended]
    assert extended and all(c.slow for c in extended)  # minutes long: never in the default test run either
    assert [c.id for c in plain] == [c.id for c in every if not c.extended]
    assert [c.id for c in select_cases(None, quick=False, extended=True)] == [c.id for c in every]
    assert not any(c.extended for c in select_cases(None, quick=True))


def test_curves_need_axes_and_the_figure_uses_them(tmp_path):
    """A case's curves come with their axes (labels with units, the scale); the report's figure sets them:
    a log-log panel for an error against a step."""
    with pytest.raises(ValueError, match="needs `axes`"):
        Measurement(curves={"e": ([1, 2], [3, 4])})
    with pytest.raises(ValueError, match="needs `axes`"):
        Measurement(curves={"e": ([1, 2], [3, 4])}, axes=("h [s]", "error", "semilog"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sloshval.validation import report

    shown = {}
    real = plt.Figure.savefig

    def keep(fig, *args, **kwargs):
        ax = fig.axes[-1]
        shown.update(x=ax.get_xlabel(), y=ax.get_ylabel(), scales=(ax.get_xscale(), ax.get_yscale()))
        return real(fig, *args, **kwargs)

    plt.Figure.savefig = keep
    try:
        m = Measurement(curves={"RK4": ([1e-3, 2e-3], [1e-7, 1.6e-6])}, axes=("timestep [s]", "max error", "loglog"))
        assert report.figure_for_case({"id": "c", "figure": "f", "status": "pass"},
                                      {"curves": m.curves, "axes": m.axes}, str(tmp_path / "c.png"))
    finally:
        plt.Figure.savefig = real
    assert shown == {"x": "timestep [s]", "y": "max error", "scales": ("log", "log")}
    assert (tmp_path / "c.png").stat().st_size > 0
