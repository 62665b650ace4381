"""Shared pieces of the tests: the command line run in-process, and the repository's paths."""

import os

import pytest

from sloshval.cli import main

#: the repository root (models/, tests/data/ and the README sit under it)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "tests", "data")
SCENARIOS = os.path.join(ROOT, "models", "scenarios")


@pytest.fixture
def cli(capsys):
    """``cli("run", path, "--json")`` (or ``cli([...])``): `sloshval` run in this process, as
    (exit status, stdout, stderr)."""

    def run(*argv):
        args = list(argv[0]) if len(argv) == 1 and isinstance(argv[0], (list, tuple)) else list(argv)
        code = main(args)
        out, err = capsys.readouterr()
        return code, out, err

    return run
