"""Command-line contract: `--mu 1.2` is refused by every command with model options, `validate`
follows its JSON schema and exit status."""

import json
import os
import subprocess
import sys

import pytest

from sloshval.cli import build_parser, main

SCENARIOS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models", "scenarios")


def _commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices


def _with_model_options():
    out = []
    for name, p in _commands().items():
        if any("--mu" in a.option_strings for a in p._actions):
            out.append(name)
    return sorted(out)


# the smallest argument lists that reach parameter validation, by command
MINIMAL_ARGS = {
    "modes": [],
    "nnm": ["--branch", "out", "--detuning", "0.02"],
    "forced": ["--kind", "lateral", "--p0", "0.07", "--omega0", "1.5"],
    "run": [os.path.join(SCENARIOS, "fig09a-out-of-phase.toml")],
    "bench": [],
}


def test_model_options_exist_somewhere():
    assert "modes" in _with_model_options(), "`modes` must take the model options"


@pytest.mark.parametrize("command", _with_model_options())
def test_mu_out_of_range_is_refused(command, capsys):
    argv = [command, *MINIMAL_ARGS.get(command, []), "--mu", "1.2"]
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 2, err
    assert "`mu` must lie in (0, 1)" in err and "1.2" in err


def test_validate_json_schema(capsys):
    status = main(["validate", "--case", "energy.*", "--json", "--jobs", "1"])
    out = capsys.readouterr().out
    report = json.loads(out)
    assert status == 0
    assert set(report["versions"]) >= {"sloshval", "mujoco", "numpy", "scipy", "python"}
    assert report["summary"]["total"] == len(report["cases"]) >= 2
    for c in report["cases"]:
        assert set(c) >= {"id", "figure", "engines", "measured", "expected", "error", "tolerance", "reason", "status"}


def test_validate_exit_status_on_failure(monkeypatch):
    from sloshval.validation.cases import _REGISTRY, Case, Measurement, register

    case = Case(id="test.always-fails", figure="test", title="t", engines=("a", "b"), quantity="q",
                tolerance=1e-3, reason="test", run=lambda quick: Measurement(measured=1.0, expected=0.0, error=1.0))
    register(case)
    try:
        assert main(["validate", "--case", "test.always-fails", "--jobs", "1"]) == 1
    finally:
        _REGISTRY.pop("test.always-fails")


def test_console_script_entry():
    r = subprocess.run([sys.executable, "-m", "sloshval", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "validate" in r.stdout


def test_help_lists_every_command_without_loading_numerics():
    # `sloshval --help` lists the commands from cli.SUMMARY; each must say what the command's own parser says
    import argparse
    import subprocess
    import sys

    from sloshval.cli import SUMMARY, build_parser, command_names

    full = build_parser()
    sub = next(a for a in full._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    assert set(command_names()) == set(SUMMARY) == set(helps)
    assert SUMMARY == helps
    probe = ("import sys; from sloshval.cli import main\n"
             "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
             "print(sorted(m for m in ('numpy', 'scipy', 'mujoco', 'pandas') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.strip().endswith("[]"), out
