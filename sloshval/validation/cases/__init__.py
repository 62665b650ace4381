"""Validation cases: defined once as data, run by `sloshval validate` and by pytest.

A case names what it reproduces (a figure or an equation of the paper, or an engine
cross-check), the engines it compares, the quantity it measures, the tolerance WITH its
reason, and optionally a claim of the paper with the acceptance interval read from the
paper's wording BEFORE anything is measured. Its ``run(quick)`` returns a ``Measurement``.

The tolerance is one number, or one per engine pair (``{"scipy vs exact": 4e-2, ...}``) when
the compared pairs have different accuracies; the measurement's ``error`` then has the same
keys. Besides the comparison, a measurement carries named ``Check``s (name, value, bound,
reason): conditions the case's argument rests on (a constraint's tilt bound, a fitted slope,
a run that must have taken the native path), each of which fails the case when it does not
hold.

Verdicts are decided mechanically (``decide``):

* ``skipped``: the measurement says it could not be made (and why);
* ``fail``: the compared engines disagree by more than the tolerance (of any pair), or a
  named check does not hold;
* ``discrepancy``: they agree within the tolerance, a paper claim is attached, and every
  engine's value of the claimed quantity lies outside the claim's interval: a finding;
* ``pass``: they agree and the claim (if any) holds for every engine.
If the engines agree but the claim holds for some of them and not for others, the case
``fail``s: the tolerance is too coarse to decide the claim.
"""

from __future__ import annotations

import importlib
import math
import operator
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from sloshval.core.checks import did_you_mean
from sloshval.core.errors import InputError

__all__ = ["Check", "Claim", "CLAIM_RULE", "claim_tolerance", "Case", "Measurement", "Result", "register",
           "all_cases", "get_case", "decide", "run_case", "mujoco_simulate", "CASE_MODULES", "STATUSES"]

STATUSES = ("pass", "fail", "skipped", "discrepancy")

#: Modules that register cases on import, in report order.
CASE_MODULES = (
    "sloshval.validation.cases.engine_cases",
    "sloshval.validation.cases.engine_matrix_cases",
    "sloshval.validation.cases.sttt_cases",
    "sloshval.validation.cases.mujoco_cases",
    "sloshval.validation.cases.forced_cases",
    "sloshval.validation.cases.forced_mujoco_cases",
    "sloshval.validation.cases.fit_cases",
    "sloshval.validation.cases.sweep_cases",
    "sloshval.validation.cases.tank_cases",
    "sloshval.validation.cases.integrator_cases",
    "sloshval.validation.cases.liquid_cases",
    "sloshval.validation.cases.shake_table_cases",
    "sloshval.validation.cases.liquid_fit_cases",
    "sloshval.validation.cases.nsd_cases",
)


@dataclass(frozen=True)
class Claim:
    """A numerical statement of the paper, with the interval its wording allows.

    ``text`` quotes or paraphrases the paper; ``lo``/``hi`` bound the claimed quantity
    (e.g. "x2 ~ 0.2" read as 0.2 to one significant digit: [0.15, 0.25]); ``wording``
    says how the interval was read from the text.
    """

    text: str
    lo: float
    hi: float
    wording: str
    #: one unit in the last digit of the number the wording states ("~ 0.2", "10 %", "half": 0.1),
    #: for claims decided by two engines measuring the claimed quantity (``claim_tolerance``)
    unit: float | None = None
    #: the interval as the source states it ("> 0"), where [lo, hi] only stands in for it (lo = 1e-300 for a
    #: strict "> 0"); empty: ``shown`` writes it from lo and hi
    stated: str = ""
    #: whose claim it is, as the verdict names it: the paper's own, or a standard of the paper applied by
    #: the suite to something the paper never ran (MuJoCo's default integrator)
    source: str = "paper's claim"

    def holds(self, value: float) -> bool:
        return bool(self.lo <= value <= self.hi)

    def shown(self) -> str:
        """The interval as the claim states it: ``stated``, else ">= lo", "<= hi" or "[lo, hi]"."""
        if self.stated:
            return self.stated
        if math.isinf(self.hi) and self.hi > 0:
            return f">= {self.lo:g}"
        if math.isinf(self.lo) and self.lo < 0:
            return f"<= {self.hi:g}"
        return f"[{self.lo:g}, {self.hi:g}]"


#: The one rule for the tolerance of a case that decides a claim of the paper by two engines
#: measuring the claimed quantity (Figs. 7, 11, 12): they must agree to half a unit in the last
#: digit of the number the paper states, the resolution at which the claim is made.
CLAIM_RULE = ("the engines measuring the claimed quantity must agree to half a unit in the last digit of the "
              "number the paper states (the resolution of its claim)")


def claim_tolerance(claim: Claim) -> float:
    """The tolerance ``CLAIM_RULE`` gives a claim: half its ``unit``."""
    if not (isinstance(claim.unit, (int, float)) and math.isfinite(claim.unit) and claim.unit > 0):
        raise InputError(f"claim {claim.text!r}: `unit` must be a finite number > 0, got {claim.unit!r}")
    return 0.5 * float(claim.unit)


_RELATIONS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt}


@dataclass(frozen=True)
class Check:
    """A named condition of a measurement: ``value <relation> bound``, with the reason for the bound.

    A value that is not a finite number never holds (the bound may be infinite).
    """

    name: str
    value: Any
    bound: float
    reason: str
    relation: str = "<="

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name.strip()):
            raise InputError(f"a check needs a name, got {self.name!r}")
        if not (isinstance(self.reason, str) and self.reason.strip()):
            raise InputError(f"check `{self.name}`: a bound needs its reason")
        if self.relation not in _RELATIONS:
            raise InputError(f"check `{self.name}`: `relation` must be one of {', '.join(_RELATIONS)}, "
                             f"got {self.relation!r}")
        if isinstance(self.bound, bool) or not isinstance(self.bound, (int, float)) or math.isnan(self.bound):
            raise InputError(f"check `{self.name}`: `bound` must be a number, got {self.bound!r}")

    def number(self) -> float:
        """The value as a float (NaN when it is not a number)."""
        if isinstance(self.value, bool):
            return float("nan")
        try:
            return float(self.value)
        except (TypeError, ValueError):
            return float("nan")

    def holds(self) -> bool:
        v = self.number()
        return bool(math.isfinite(v) and _RELATIONS[self.relation](v, float(self.bound)))

    def describe(self) -> str:
        return f"{self.name}: {self.number():.3g} {self.relation} {float(self.bound):.3g}"

    def as_dict(self) -> dict:
        return {"name": self.name, "value": self.value, "relation": self.relation, "bound": self.bound,
                "holds": self.holds(), "reason": self.reason}


#: the scales of a curves panel besides linear (``Measurement.axes``)
AXIS_SCALES = ("loglog", "logy")


@dataclass(frozen=True)
class Measurement:
    """What a case measured.

    measured/expected: the compared quantity (engine under test / reference or closed form);
    error: the comparison metric that is held against the tolerance (engine pair -> metric
    when the case has a tolerance per pair);
    not_measured: engine pair -> why that pair's error could not be measured (an engine that
    cannot be imported); the pair is then reported, not held against its tolerance;
    checks: the named conditions (``Check``) the verdict also requires;
    claim_values: engine -> value of the claimed quantity (checked against the case's claim);
    skipped: a reason when the measurement could not be made;
    details: further numbers for the report; curves: name -> (x, y) arrays for figures and
    recordings; trajectories: engine -> Trajectory for figures and recordings;
    axes: (x label, y label[, scale]) of the curves' figure panel, with units; scale "loglog" for an
    error against a step or a mesh size (an order reads as a slope), "logy", else linear. Curves need axes.
    """

    measured: Any = None
    expected: Any = None
    error: Any = float("nan")
    not_measured: dict = field(default_factory=dict)
    checks: tuple = ()
    claim_values: dict = field(default_factory=dict)
    skipped: str | None = None
    details: dict = field(default_factory=dict)
    curves: dict = field(default_factory=dict)
    trajectories: dict = field(default_factory=dict)
    axes: tuple = ()

    def __post_init__(self):
        if self.curves and not (isinstance(self.axes, tuple) and len(self.axes) in (2, 3)
                                and (len(self.axes) == 2 or self.axes[2] in AXIS_SCALES)):
            raise InputError(f"a Measurement with curves needs `axes` = (x label, y label[, one of {AXIS_SCALES}]), "
                             f"got {self.axes!r}")
        checks = tuple(self.checks)
        for c in checks:
            if not isinstance(c, Check):
                raise TypeError(f"`checks` must hold Check objects, got {type(c).__name__}")
        names = [c.name for c in checks]
        if len(set(names)) != len(names):
            raise InputError(f"`checks` names must be distinct, got {names}")
        object.__setattr__(self, "checks", checks)


@dataclass(frozen=True)
class Case:
    id: str
    figure: str  #: what it reproduces: "Fig. 4", "eq. (2)", "cross-check"
    title: str
    engines: tuple
    quantity: str  #: the measured quantity and how it is measured
    tolerance: Any  #: a number, or engine pair -> number (the error then has the same keys)
    reason: str  #: why the tolerance is what it is (each pair's, for a tolerance per pair)
    run: Callable[[bool], Measurement]
    claim: Claim | None = None
    quick: bool = False  #: part of `validate --quick`
    slow: bool = False  #: marked slow in pytest
    #: minutes long on a 2-core machine (identification over many noise seeds, a 72-point stepped-sine
    #: sweep): run by `validate --extended` (`make validate-all`), left out of a plain `validate`
    extended: bool = False
    #: wall time [s] of a full run, measured in one `validate` run (2 workers, a loaded 2-core
    #: machine: only the order matters); `validate` submits the cases longest first so that the
    #: longest does not start last. None: not measured yet (submitted first, in case it is long)
    seconds: float | None = None

    def __post_init__(self):
        if not self.reason.strip():
            raise InputError(f"case `{self.id}`: a tolerance needs its reason")
        tols = self.tolerance.items() if isinstance(self.tolerance, Mapping) else (("tolerance", self.tolerance),)
        if isinstance(self.tolerance, Mapping) and not self.tolerance:
            raise InputError(f"case `{self.id}`: a tolerance per engine pair needs at least one pair")
        for name, tol in tols:
            if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (tol >= 0 and math.isfinite(tol)):
                raise InputError(f"case `{self.id}`: {name} must be finite and >= 0, got {tol!r}")
        if self.seconds is not None and not (isinstance(self.seconds, (int, float)) and not isinstance(
                self.seconds, bool) and self.seconds > 0 and math.isfinite(self.seconds)):
            raise InputError(f"case `{self.id}`: `seconds` must be a finite number > 0 or None, got {self.seconds!r}")


@dataclass(frozen=True)
class Result:
    case: Case
    measurement: Measurement
    status: str
    note: str
    wall_s: float

    def as_dict(self) -> dict:
        c, m = self.case, self.measurement
        out = {
            "id": c.id, "figure": c.figure, "title": c.title, "engines": list(c.engines),
            "quantity": c.quantity, "measured": m.measured, "expected": m.expected, "error": m.error,
            "tolerance": c.tolerance, "reason": c.reason, "status": self.status, "note": self.note,
            "wall_s": self.wall_s, "checks": [ch.as_dict() for ch in m.checks], "details": m.details,
        }
        if m.not_measured:
            out["not_measured"] = dict(m.not_measured)
        if c.claim is not None:
            out["claim"] = {"text": c.claim.text, "interval": [c.claim.lo, c.claim.hi], "stated": c.claim.shown(),
                            "source": c.claim.source, "wording": c.claim.wording, "values": m.claim_values}
        if m.skipped:
            out["skipped"] = m.skipped
        return out


_REGISTRY: dict[str, Case] = {}


def register(case: Case) -> Case:
    if case.id in _REGISTRY and _REGISTRY[case.id] is not case:
        raise InputError(f"case id `{case.id}` is registered twice")
    _REGISTRY[case.id] = case
    return case


def _load() -> None:
    for name in CASE_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise


def all_cases() -> list[Case]:
    _load()
    return list(_REGISTRY.values())


def get_case(case_id: str) -> Case:
    _load()
    try:
        return _REGISTRY[case_id]
    except KeyError:
        hint = did_you_mean(case_id, _REGISTRY)
        raise InputError(f"no validation case `{case_id}`{hint}") from None


def _finite_error(err) -> float:
    if isinstance(err, bool):
        return float("nan")
    try:
        return float(err)
    except (TypeError, ValueError):
        return float("nan")


def _comparison(case: Case, m: Measurement) -> tuple[bool, str]:
    """(agree, note) of the measured error(s) against the case's tolerance(s)."""
    if not isinstance(case.tolerance, Mapping):
        err = _finite_error(m.error)
        if not math.isfinite(err):
            return False, f"error is not a finite number ({m.error!r})"
        if err > case.tolerance:
            return False, f"error {err:.3g} > tolerance {case.tolerance:.3g}"
        return True, f"error {err:.3g} <= tolerance {case.tolerance:.3g}"
    errors = m.error if isinstance(m.error, Mapping) else {}
    unknown = sorted(set(errors) - set(case.tolerance))
    if unknown:
        return False, f"error measured for pairs without a tolerance: {', '.join(unknown)}"
    worst = None
    for pair, tol in case.tolerance.items():
        if pair in m.not_measured and pair not in errors:
            continue
        err = _finite_error(errors.get(pair))
        if not math.isfinite(err):
            return False, f"error of {pair} is not a finite number ({errors.get(pair)!r})"
        if err > tol:
            return False, f"error of {pair} {err:.3g} > tolerance {tol:.3g}"
        ratio = err / tol if tol > 0 else 0.0
        if worst is None or ratio > worst[0]:
            worst = (ratio, pair, err, tol)
    if worst is None:
        return False, "no engine pair was measured"
    note = f"every pair within its tolerance (closest: {worst[1]} {worst[2]:.3g} <= {worst[3]:.3g})"
    if m.not_measured:
        note += "; not measured: " + ", ".join(sorted(m.not_measured))
    return True, note


def decide(case: Case, m: Measurement) -> tuple[str, str]:
    """The verdict and a one-line note, from the measurement alone (see module docstring)."""
    if m.skipped:
        return "skipped", m.skipped
    agree, note = _comparison(case, m)
    if not agree:
        return "fail", note
    failed = [c for c in m.checks if not c.holds()]
    if failed:
        return "fail", "check failed: " + "; ".join(c.describe() for c in failed)
    if m.checks:
        note += f"; {len(m.checks)} check{'s' if len(m.checks) > 1 else ''} hold"
    if case.claim is None:
        return "pass", note
    if not m.claim_values:
        return "fail", "the case has a claim but measured no value for it"
    vals = {k: float(v) for k, v in m.claim_values.items()}
    holds = {k: case.claim.holds(v) for k, v in vals.items()}
    shown = ", ".join(f"{k} {v:.4g}" for k, v in vals.items())
    interval = case.claim.shown()
    if all(holds.values()):
        where = f", each {interval}" if interval[0] in "<>" else f" in {interval}"
        return "pass", f"{case.claim.source} confirmed: {shown}{where}"
    if not any(holds.values()):
        if len(vals) < 2:
            return "fail", f"{case.claim.source} missed ({shown}, against {interval}) but only one engine measured it"
        return "discrepancy", f"{case.claim.source} missed: {shown}, against {interval}"
    return "fail", f"{case.claim.source} undecided within tolerance: {shown} against {interval}"


def run_case(case_id: str, quick: bool = False) -> Result:
    """Run one case (by id) and decide its verdict. An exception in the case is a fail."""
    case = get_case(case_id)
    start = time.perf_counter()
    try:
        m = case.run(quick)
        if not isinstance(m, Measurement):
            raise TypeError(f"case `{case_id}` returned {type(m).__name__}, not a Measurement")
        status, note = decide(case, m)
    except Exception as exc:  # a crash is a failed case, reported with its cause
        m = Measurement(details={"traceback": traceback.format_exc(limit=8)})
        status, note = "fail", f"{type(exc).__name__}: {exc}"
    return Result(case=case, measurement=m, status=status, note=note, wall_s=time.perf_counter() - start)


def mujoco_simulate():
    """(``simulate_mujoco``, None), or (None, reason) when the MuJoCo engine cannot be imported.

    Only an import failure makes a case ``skipped``; any other error raised while importing
    the engine is a bug and propagates (``run_case`` reports it as a fail).
    """
    try:
        from sloshval.engines.mujoco.engine import simulate_mujoco  # noqa: PLC0415  (defers mujoco: sloshval.engines.mujoco.engine loads it)
    except ImportError as exc:
        return None, f"MuJoCo engine not importable: {type(exc).__name__}: {exc}"
    return simulate_mujoco, None
