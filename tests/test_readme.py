"""Every Python example of the README runs as written (its shell commands run in
``make docs-numbers``, sloshval/bench/readme.py)."""

import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = os.path.join(ROOT, "README.md")


def _python_blocks():
    text = open(README, encoding="utf-8").read()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_the_readme_has_python_examples():
    assert _python_blocks(), "no ```python block in README.md"


@pytest.mark.parametrize("index", range(len(_python_blocks())))
def test_readme_python_example_runs_as_written(index, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)  # the examples name repository paths (models/...) as a user in a clone would
    code = _python_blocks()[index]
    exec(compile(code, f"README.md python block {index + 1}", "exec"), {"__name__": "__readme__"})
