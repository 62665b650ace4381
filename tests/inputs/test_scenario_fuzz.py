"""Property-based: generated scenario files, valid and mutated (keys dropped, added, misspelt; values of
the wrong type, non-finite, huge, negative), run through `sloshval run --out DIR`. Every example ends
either with exit 0 and the complete set of outputs, or with exit 2, one message line, nothing written
and no temporary file; never a traceback, never another status, in bounded time.

The default run draws a few dozen examples; `make test-slow` draws many more (the "slow" profile).
"""

import math
import os
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sloshval.cli import main
from sloshval.core import atomic
from sloshval.engines.scipy import output_grid

FAST_ENGINES = ("scipy-eq14", "scipy")


def _toml_value(v) -> str:
    if v is None:  # TOML has no null: an empty inline table stands for it (a wrong type all the same)
        return "{}"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f'"{k}" = {_toml_value(x)}' for k, x in v.items()) + " }"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    lines = [f'"{k}" = {_toml_value(v)}' for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f'["{k}"]')
            lines += [f'"{kk}" = {_toml_value(vv)}' for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


# a valid scenario, kept cheap: short runs of the scipy engines from moderate states
finite = st.floats(-1.3, 1.3, allow_nan=False)
valid_excitation = st.one_of(
    st.none(),
    st.fixed_dictionaries({"kind": st.just("harmonic"), "axis": st.sampled_from(["x", "y"]),
                           "amplitude": st.floats(-0.5, 0.5), "omega": st.floats(0.0, 3.0)}),
    st.fixed_dictionaries({"kind": st.just("sawtooth"), "axis": st.sampled_from(["x", "y"]),
                           "p0": st.floats(-0.2, 0.2), "a": st.floats(0.5, 4.0)}),
    st.fixed_dictionaries({"kind": st.just("pulse"), "amplitude": st.floats(-1.0, 1.0),
                           "duration": st.floats(0.2, 2.0)}),
    st.fixed_dictionaries({"kind": st.just("random"), "axis": st.sampled_from(["x", "y"]), "rms": st.floats(0.0, 0.2),
                           "omega_min": st.just(0.0), "omega_max": st.floats(0.5, 3.0),
                           "seed": st.integers(0, 100), "count": st.integers(1, 16)}),
)


@st.composite
def valid_scenarios(draw) -> dict:
    doc = {"name": draw(st.text("abcxyz-_", min_size=1, max_size=8))}
    doc["params"] = {k: v for k, v in {
        "beta": draw(st.floats(0.0, 2.0)), "nu": draw(st.floats(0.3, 2.0)), "mu": draw(st.floats(0.1, 0.9)),
        "lam": draw(st.floats(0.2, 2.0)), "n": draw(st.integers(1, 6)),
        "delta1": draw(st.floats(0.0, 0.1)), "theta0": draw(st.floats(0.01, 0.3)),
    }.items() if draw(st.booleans())}
    doc["initial"] = {"x": [draw(finite), draw(finite)], "v": [draw(finite), draw(finite)]}
    exc = draw(valid_excitation)
    if exc is not None:
        doc["excitation"] = exc
    t_end = draw(st.floats(0.1, 3.0))
    doc["run"] = {"t_end": t_end, "dt_out": min(t_end, draw(st.sampled_from([0.05, 0.1, 0.25, 0.5]))),
                  "engines": draw(st.lists(st.sampled_from(FAST_ENGINES), min_size=1, max_size=2, unique=True))}
    return doc


odd_values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.lists(st.floats(allow_nan=True), max_size=3), st.builds(dict),
    st.sampled_from([1e300, -1e300, 5e-324, 1e12, -1.0, 0.0, 2**63, "scipy", "x", "harmonic", [1, 2, 3]]),
)
KEYS = ["name", "params", "physical", "scale", "initial", "excitation", "run", "beta", "nu", "mu", "n", "p", "x",
        "v", "t_end", "dt_out", "engines", "kind", "axis", "omega", "amplitude", "count", "speed", "tend", "orbit",
        "scipy_rtol", "mujoco_timestep", "path", "target"]


@st.composite
def mutated_scenarios(draw) -> dict:
    doc = draw(valid_scenarios())
    for _ in range(draw(st.integers(1, 3))):
        tables = [k for k, v in doc.items() if isinstance(v, dict)]
        where = draw(st.sampled_from(["top", *tables])) if tables else "top"
        target = doc if where == "top" else doc[where]
        op = draw(st.sampled_from(["drop", "set", "add"]))
        if op == "drop" and target:
            target.pop(draw(st.sampled_from(sorted(target))))
        elif op == "set" and target:
            key = draw(st.sampled_from(sorted(target)))
            if key == "engines" and where == "run":
                target[key] = draw(st.one_of(odd_values, st.lists(st.sampled_from(["scipy", "scipy-eq14", "sttt",
                                                                                   "mujoko", ""]), max_size=3)))
            else:
                target[key] = draw(odd_values)
        else:
            target[draw(st.sampled_from(KEYS))] = draw(odd_values)
    # keep every example cheap: never a long run, never MuJoCo (its start-up dominates)
    run = doc.get("run")
    if isinstance(run, dict):
        if isinstance(run.get("t_end"), (int, float)) and not isinstance(run.get("t_end"), bool) \
                and 3.0 < run["t_end"] < 1e6:
            run["t_end"] = 3.0
        if isinstance(run.get("engines"), list):
            run["engines"] = [e for e in run["engines"] if not (isinstance(e, str) and e.startswith("mujoco"))] or \
                ["scipy-eq14"]
    return doc


def _check(tmp_path, doc, capsys):
    folder = tmp_path / f"ex{time.perf_counter_ns()}"
    folder.mkdir()
    path = folder / "s.toml"
    path.write_text(to_toml(doc))
    out = folder / "out"
    start = time.perf_counter()
    code = main(["run", str(path), "--out", str(out)])
    elapsed = time.perf_counter() - start
    stdout, err = capsys.readouterr()
    assert elapsed < 60, f"{elapsed:.1f} s"
    leftovers = [n for r, ds, fs in os.walk(folder) for n in ds + fs if atomic.is_temporary(n)]
    assert not leftovers
    if code == 0:
        run = doc["run"]
        engines = run.get("engines", ["scipy"])
        assert sorted(os.listdir(out)) == sorted(f"{e}.csv" for e in engines)
        rows = output_grid(float(run["t_end"]), float(run.get("dt_out", 0.05))).size
        for e in engines:
            lines = (out / f"{e}.csv").read_text().splitlines()
            assert lines[0] == "t,x1,x2,v1,v2" and len(lines) == rows + 1
            assert all(math.isfinite(float(c)) for line in lines[1:] for c in line.split(","))
    else:
        assert code == 2, err
        assert err.startswith("sloshval run: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
        assert not out.exists()


COMMON = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
              derandomize=True)
settings.register_profile("quick", max_examples=12, **COMMON)
settings.register_profile("slow", max_examples=300, **COMMON)


@settings(settings.get_profile("quick"))
@given(doc=valid_scenarios())
def test_valid_scenarios_run_and_write_every_file(tmp_path, capsys, doc):
    _check(tmp_path, doc, capsys)


@settings(settings.get_profile("quick"))
@given(doc=mutated_scenarios())
def test_mutated_scenarios_run_or_fail_with_one_line(tmp_path, capsys, doc):
    _check(tmp_path, doc, capsys)


@pytest.mark.slow
@settings(settings.get_profile("slow"))
@given(doc=st.one_of(valid_scenarios(), mutated_scenarios()))
def test_many_scenarios(tmp_path, capsys, doc):
    _check(tmp_path, doc, capsys)
