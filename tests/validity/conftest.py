"""The shipped map scenario and its small copy, for the map's and the identification's tests."""

import os

import pytest

from tests.conftest import SCENARIOS

SCENARIO = os.path.join(SCENARIOS, "validity-shallow-tank.toml")


@pytest.fixture
def small(tmp_path):
    """The shipped map scenario on 40 cells (a test's grid: the bookkeeping of a map or an identification, not the
    liquid's accuracy)."""
    text = open(SCENARIO).read().replace("cells = 100", "cells = 40")
    path = tmp_path / "small.toml"
    path.write_text(text)
    return str(path)
