"""The validation cases, run by pytest from the same registry as `sloshval validate`,
and the case machinery itself (a failing comparison fails; a discrepancy is not a pass)."""

import pytest

from sloshval.cases import Case, Claim, Measurement, all_cases, decide, run_case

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
]


@pytest.mark.parametrize("case, measurement, status", VERDICTS)
def test_verdicts(case, measurement, status):
    assert decide(case, measurement)[0] == status


def test_a_crashing_case_fails():
    from sloshval.cases import _REGISTRY, register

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


def test_every_case_states_reason_and_figure():
    assert CASES, "no validation case registered"
    for c in CASES:
        assert c.reason.strip() and c.figure.strip() and c.quantity.strip(), c.id
    assert any(c.quick for c in CASES), "validate --quick would run nothing"
